"""Citations that resolve (issue 15, item 4): what the code and the documentation cite, a reader can open.

Static checks of the sources, with one dynamic cross-check:

- nothing cites the design notes or the style guide kept outside the repository;
- every constraint that the NLP builders add (``Builder.eq``, ``Builder.le``, ``Builder.shoot``
  with the constraint's name) cites the paper's equation (``eq.``/``Eq.``) or docs/model.md, on
  its own lines or in the comment block right above it; a comment block above a run of
  consecutive constraints covers the run. The constraint names found so are checked against the
  names of the problems actually built, so that a constraint added another way is not missed;
- every docs/*.md file the code cites exists, and so does every section it names by heading (the
  page, a comma and the heading in double quotes);
- every relative link of README.md and docs/*.md (figures included) points at a file that exists
  and, with an anchor, at a heading of that file (GitHub's anchors).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "elastica_nlp"
CODE_FOLDERS = ("elastica_nlp", "scripts", "tests")
MARKDOWN = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

#: the files that are not in the repository (written so that this file does not match itself)
FORBIDDEN = re.compile("DESIGN" + r"\.md|house\s+" + "style", re.IGNORECASE)
#: a citation of a constraint: the paper's equation number or the repository's derivation
CITATION = re.compile(r"\b[Ee]q\.|docs/model\.md")
#: a cited documentation file, with an optional anchor and an optional quoted section heading
DOC_CITATION = re.compile(r'(docs/[\w./-]+?\.md)(?:#([\w-]+))?(?:,?\s*"([^"]+)")?')
#: Builder methods that add constraints, and the position of the constraint's name among the arguments
BUILDER_METHODS = {"eq": 0, "le": 0, "shoot": 3}
MARKDOWN_LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def _code_files() -> list[Path]:
    return sorted(p for folder in CODE_FOLDERS for p in (ROOT / folder).rglob("*.py"))


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def headings(text: str) -> list[str]:
    """The Markdown headings of ``text`` (ATX style), outside fenced code blocks."""
    out, fenced = [], False
    for line in text.splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
        elif not fenced and (m := re.match(r"#{1,6}\s+(.*?)\s*#*\s*$", line)):
            out.append(m.group(1))
    return out


def anchors(text: str) -> set[str]:
    """GitHub's anchors of the headings of ``text``: lower case, punctuation dropped, spaces to
    hyphens, ``-1``, ``-2``, ... on repeats."""
    seen: dict[str, int] = {}
    out = set()
    for h in headings(text):
        slug = re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def constraint_calls(path: Path) -> list[tuple[str, int, str]]:
    """(name, line, text that may cite) of every constraint added in ``path``: a call
    ``X.eq/le/shoot(...)`` whose name argument is a string literal."""
    source = path.read_text()
    lines = source.splitlines()
    calls = []
    for node in ast.walk(ast.parse(source)):
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr in BUILDER_METHODS
            and len(node.args) > BUILDER_METHODS[node.func.attr]
        ):
            arg = node.args[BUILDER_METHODS[node.func.attr]]
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                calls.append((arg.value, node.lineno, node.end_lineno or node.lineno))
            elif isinstance(arg, ast.JoinedStr):  # f"ode_{k + 2}": a name pattern
                parts = [re.escape(v.value) if isinstance(v, ast.Constant) else ".+" for v in arg.values]
                calls.append(("re:" + "".join(parts), node.lineno, node.end_lineno or node.lineno))
    starts = {first: last for _, first, last in calls}
    ends = {last: first for _, first, last in calls}
    out = []
    for name, first, _ in sorted(calls, key=lambda c: c[1]):
        top = first
        while top - 1 in ends:  # a run of consecutive constraints shares the comment above it
            top = ends[top - 1]
        above = []
        k = top - 1
        while k >= 1 and lines[k - 1].lstrip().startswith("#"):
            above.append(lines[k - 1])
            k -= 1
        own = lines[first - 1 : starts[first]]
        out.append((name, first, "\n".join([*reversed(above), *own])))
    return out


def _joined(text: str) -> str:
    """``text`` with its line breaks, indentation and comment markers folded into single spaces, so
    that a citation broken over lines of a docstring or a comment reads as one."""
    return re.sub(r"\n[ \t]*(?:#:?[ \t]*)?", " ", text)


def test_nothing_cites_files_outside_the_repository():
    files = [*_code_files(), *MARKDOWN, ROOT / "pyproject.toml"]
    found = [
        f"{_rel(p)}:{i}: {line.strip()}"
        for p in files
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if FORBIDDEN.search(line)
    ]
    assert not found, "cite docs/ or the paper instead:\n" + "\n".join(found)


def test_every_constraint_of_the_nlp_builders_cites_its_equation():
    uncited, names = [], set()
    for path in sorted(PACKAGE.rglob("*.py")):
        for name, line, text in constraint_calls(path):
            names.add(name)
            if not CITATION.search(text):
                uncited.append(f"{_rel(path)}:{line}: constraint {name!r}")
    assert not uncited, "constraints without eq. (N) or docs/model.md on or above their line:\n" + "\n".join(
        uncited
    )
    literal = {n for n in names if not n.startswith("re:")}
    patterns = [re.compile(n[3:] + r"\Z") for n in names if n.startswith("re:")]
    unnamed = {n for n in built_constraint_names() - literal if not any(p.match(n) for p in patterns)}
    assert not unnamed, f"constraints added without a literal name or an f-string pattern: {sorted(unnamed)}"


def built_constraint_names() -> set[str]:
    """The constraint names of every pattern's NLP on the circle and on a general wall."""
    from elastica_nlp import Discretisation, Pattern
    from elastica_nlp.channels import CircularChannel, EllipticChannel
    from elastica_nlp.mechanics.nlp import EquilibriumProblem

    disc = Discretisation(nodes=2, substeps=1)
    patterns = [Pattern.free()] + [f(w) for f in (Pattern.point, Pattern.line) for w in ("outer", "inner")]
    names: set[str] = set()
    for channel in (CircularChannel.from_degrees(150.0, 0.8), EllipticChannel(150.0, 0.8, 1.1)):
        for pattern in patterns:
            names.update(EquilibriumProblem(pattern, disc, channel).g_names)
    return names


def test_the_constraint_check_sees_an_uncited_constraint(tmp_path):
    """The scan finds constraints and judges their citations (the check above can fail)."""
    src = tmp_path / "builder.py"
    src.write_text(
        "def build(b):\n"
        "    # clamp A, eq. (10)-(12)\n"
        '    b.eq("bc_A", x)\n'
        '    b.eq("bc_A2", y)\n'
        "    z = 1\n"
        '    b.le("loose", z, 0)\n'
        '    b.shoot(X, n, L, "ode")  # eq. (6)-(9)\n'
    )
    cited = {name: bool(CITATION.search(text)) for name, _, text in constraint_calls(src)}
    assert cited == {"bc_A": True, "bc_A2": True, "loose": False, "ode": True}


def test_cited_docs_and_sections_exist():
    missing = []
    cited = 0
    for path in _code_files():
        for m in DOC_CITATION.finditer(_joined(path.read_text())):
            doc, anchor, heading = m.groups()
            cited += 1
            target = ROOT / doc
            if not target.is_file():
                missing.append(f"{_rel(path)}: {doc} does not exist")
                continue
            text = target.read_text()
            if heading is not None and heading not in headings(text):
                missing.append(f'{_rel(path)}: {doc} has no section "{heading}"')
            if anchor is not None and anchor not in anchors(text):
                missing.append(f"{_rel(path)}: {doc} has no anchor #{anchor}")
    assert cited > 0
    assert not missing, "\n".join(missing)


@pytest.mark.parametrize("page", MARKDOWN, ids=_rel)
def test_links_of_the_documentation_resolve(page):
    broken = []
    for target in MARKDOWN_LINK.findall(page.read_text()):
        if re.match(r"[a-z]+:", target):  # https:, mailto:
            continue
        file, _, anchor = target.partition("#")
        dest = (page.parent / file).resolve() if file else page
        if not dest.exists():
            broken.append(f"{target}: no such file")
        elif anchor and anchor not in anchors(dest.read_text()):
            broken.append(f"{target}: no heading with that anchor in {_rel(dest)}")
    assert not broken, f"{_rel(page)}:\n" + "\n".join(broken)


def test_anchors_follow_github():
    text = "# Sensitivities (issue 10)\n```\n# not a heading\n```\n" + "## Equilibrium (eq. 6-9)\n" * 2
    assert headings(text) == ["Sensitivities (issue 10)", "Equilibrium (eq. 6-9)", "Equilibrium (eq. 6-9)"]
    assert anchors(text) == {"sensitivities-issue-10", "equilibrium-eq-6-9", "equilibrium-eq-6-9-1"}


def test_the_readme_shows_the_library_picture_small():
    """The README's one picture is the committed output of scripts/doc_figures.py, small enough for
    every clone (under 150 KB)."""
    pictures = [t for t in MARKDOWN_LINK.findall((ROOT / "README.md").read_text()) if t.endswith(".png")]
    assert pictures == ["docs/images/rod_max_insertion.png"]
    assert (ROOT / pictures[0]).stat().st_size < 150 * 1024
