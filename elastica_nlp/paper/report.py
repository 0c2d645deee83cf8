"""``report.md`` of :func:`elastica_nlp.paper.reproduce.reproduce`: the paper against ours, the figures,
the run's settings and the software versions (and ``report.json``, the same in machine form).

The report holds no wall-clock times: the same run writes the same bytes (the command prints its
timings instead).
"""

from __future__ import annotations

import os
import platform
from collections.abc import Sequence
from pathlib import Path as FsPath
from typing import TYPE_CHECKING

from .._version import __version__
from ..files.io import atomic_write_text, write_json
from ..model.inputs import Discretisation
from .parameter_study import Study
from .values import UNITS, Row

if TYPE_CHECKING:
    from .run import ReproduceRun

__all__ = ["markdown_table", "render_report", "software_versions", "write_report"]

_CHECK = {True: "ok", False: "**FAIL**", None: "-"}

#: Captions of the figures: (title, what it shows), by the PNG's stem.
_CAPTIONS = {
    "fig5_push": (
        "Fig. 5: load-unload cycle under a compressive input force",
        "F_A against Delta_l = Delta_l_A - Delta_l_B for mu_l = 0 (dashed, crosses) and 0.5 "
        "(solid, dots), mu_B = 1, psi = 150 deg, eta = 0.8; the paper's letters at the located "
        "transitions.",
    ),
    "fig6_pull": ("Fig. 6: load-unload cycle under a tensile input force", "as Fig. 5, pulling (F_A < 0)."),
    "fig7_sinusoid": (
        "Fig. 7: sinusoidal input Delta_l_A = 0.3 sin(2 pi t), mu_l = 0.5, mu_B = 1",
        "(a) input and output end motion with the stuck (ST) and rigid-body (RB) phases, "
        "(b) the input force F_A; the bench data (crosses in the paper) are not reproduced.",
    ),
    "fig9_span_angle": (
        "Fig. 9: Delta_l_max^(C) against mu_B for span angles psi = 120, 135, 150, 165 deg",
        "eta = 0.8, mu_l = 0.5; the Section 6 cases psi = 120 / 165 deg at mu_B = 0.3 annotated.",
    ),
    "fig10_gap_ratio": (
        "Fig. 10: Delta_l_max^(C) against mu_B for gap ratios eta = 0.7, 0.8, 0.9",
        "psi = 150 deg, mu_l = 0.5.",
    ),
    "fig11_wall_friction": (
        "Fig. 11: Delta_l_max^(C) against mu_B for wall frictions mu_l = 0, 0.25, 0.5, 0.75",
        "psi = 150 deg, eta = 0.8.",
    ),
}


def _cell(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def markdown_table(head: Sequence[str], body: Sequence[Sequence[object]]) -> str:
    """A GitHub-flavoured Markdown table (``|`` in cells escaped)."""
    lines = ["| " + " | ".join(_cell(h) for h in head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in body]
    return "\n".join(lines)


def _rows_table(rows: Sequence[Row]) -> str:
    body = []
    for i, r in enumerate(rows, 1):
        quantity = r.quantity + (f" [{i}]" if r.note else "")
        body.append((i, quantity, r.paper, r.ours, r.difference, _CHECK[r.ok]))
    return markdown_table(("#", "quantity", "paper", "ours", "difference", "check"), body)


def _fmt(x: float | None, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def _markers_table(study: Study) -> str:
    body = []
    for fig in study.figures:
        for v in fig.values:
            on, ln = study.onset(fig, v), study.line(fig, v)
            par = {"psi_deg": f"psi = {v:g} deg", "eta": f"eta = {v:g}", "mu_wall": f"mu_l = {v:g}"}[fig.vary]
            bracket = "not found" if not on["found"] else f"[{on['lo']:.8f}, {on['hi']:.8f}]"
            if ln["found"]:
                conf = "yes" if ln["confirmed"] else "**no**"
                sq = (_fmt(ln["mu_clamp"], ".4f"), _fmt(ln["dl"], ".5f"), _fmt(ln["F_A"], ".3f"), conf)
            else:
                sq = (f"beyond {ln['mu_top']:g}", "-", "-", "-")
            body.append(
                (
                    fig.name.replace("fig", "Fig. "),
                    par,
                    f"{on['cot_psi_2']:.7f}",
                    _fmt(on["threshold"], ".7f"),
                    bracket,
                    _fmt(on.get("dl_max"), ".5f"),
                    *sq,
                )
            )
    head = (
        "figure",
        "curve",
        "cot(psi/2)",
        "threshold mu_B (●)",
        "bracket",
        "Delta_l_max at ●",
        "mu_B at ■",
        "Delta_l at ■",
        "F_A at ■",
        "■ confirmed",
    )
    return markdown_table(head, body)


def render_report(run: ReproduceRun, study: Study, versions: dict[str, str]) -> str:
    """The text of ``report.md``."""
    checked = [r for r in run.rows if r.ok is not None]
    failed = run.failed
    s = run.settings
    disc = s.discretisation() or Discretisation()
    lines = [
        "# Liu & Chen (2012) reproduced with elastica_nlp",
        "",
        "C.-W. Liu and J.-S. Chen (2012), *Effect of friction on the planar elastica constrained inside a "
        "circular channel with clearance*, Int. J. Solids Struct.: a planar elastica pushed and pulled "
        "through a circular channel (span angle psi, gap ratio eta = r_i/r_o) with Coulomb friction on the "
        "walls (mu_l) and at the output clamp B (mu_B).",
        "",
        f"Written by `{s.command()}` (the settings below). All quantities are dimensionless "
        f"(lengths / {UNITS['length']}, forces / {UNITS['force']}, work / {UNITS['work']}); "
        "psi = 150 deg, eta = 0.8, mu_B = 1 unless stated. The paper prints three decimals: a printed value "
        "is checked to half a unit of its last digit (0.0005) unless the row's note says otherwise. "
        "*check* is `ok` or **FAIL** for the values checked, `-` for those only reported.",
        "",
        (
            f"**All {len(checked)} checked values agree with the paper.**"
            if not failed
            else f"**{len(failed)} of {len(checked)} checked values disagree with the paper:** "
            + "; ".join(r.quantity for r in failed)
            + "."
        ),
        "",
        "## The paper against ours",
        "",
        _rows_table(run.rows),
        "",
    ]
    notes = [(i, r) for i, r in enumerate(run.rows, 1) if r.note]
    if notes:
        lines += ["Notes:", ""]
        lines += [f"{i}. {r.quantity}: {r.note}" for i, r in notes]
        lines.append("")
    lines += ["## Figures", ""]
    for stem, (title, what) in _CAPTIONS.items():
        lines += [
            f"### {title}",
            "",
            f"![{title}]({stem}.png)",
            "",
            f"{what} Data: [{stem}.csv]({stem}.csv), [{stem}.json]({stem}.json).",
            "",
        ]
        if stem == "fig7_sinusoid":
            lines += [
                "The threshold-amplitude bisection: [fig7_threshold.json](fig7_threshold.json), "
                "[fig7_threshold.csv](fig7_threshold.csv); the Section 4.3 run with mu_B = 0.5: "
                "[sinusoid_muB0.5.png](sinusoid_muB0.5.png) with its CSV and JSON.",
                "",
            ]
    lines += [
        "### Figs 9-11: the markers ● and ■",
        "",
        'The paper: "For a point between symbols ● and ■, the elastica is in point contact with the outer '
        'wall when protrusion occurs. For a point beyond symbol ■, the elastica is in line contact". '
        "● is the threshold mu_B below which B slips at once (no Delta_l_max^(C)), located by bisection of "
        "the driver's own slip decision and shown next to cot(psi/2), the clamp ratio |P_B|/|Q_B| of the "
        "free rod; its height is Delta_l_max^(C) just above the threshold (where the rod first touches the "
        "outer wall). ■ is the clamp ratio |P_B|/|Q_B| at the located point -> line transition of the "
        f"loading at mu_B = {s.mu_max:g} (with B stuck, mu_B enters the path only through the slip test, so "
        "a run at that mu_B slips at the transition itself), confirmed by two independent runs at "
        f"mu_B -/+ {s.line_delta:g} that end in point and line contact.",
        "",
        _markers_table(study),
        "",
        "## Settings",
        "",
        markdown_table(
            ("setting", "value", "meaning"),
            [
                ("points", s.points, "mu_B values per curve of Figs 9-11, evenly from 0 to mu_max"),
                ("mu_max", f"{s.mu_max:g}", "largest mu_B of Figs 9-11 [-]"),
                (
                    "dF",
                    f"{s.dF:g}",
                    "force increment of Figs 5-6 [EI/r_o^2] (the maximal insertions: steps of "
                    "0.1 growing by 25 % of F_A)",
                ),
                ("steps_per_quarter", s.steps_per_quarter, "Fig. 7 samples per quarter period (2 periods)"),
                ("threshold_tol", f"{s.threshold_tol:g}", "final bracket of the threshold amplitude [r_o]"),
                (
                    "threshold_steps_per_quarter",
                    s.threshold_steps_per_quarter,
                    "samples per quarter period in that bisection",
                ),
                ("onset_tol", f"{s.onset_tol:g}", "final bracket of the threshold mu_B (●) [-]"),
                ("line_delta", f"{s.line_delta:g}", "offset of the runs that confirm ■ [-]"),
                ("nodes", disc.nodes, "shooting intervals per rod segment"),
                ("substeps", disc.substeps, "RK4 steps per shooting interval"),
                (
                    "jobs",
                    run.jobs,
                    "independent computations (the number of worker processes changes no "
                    "number: each job starts from scratch)",
                ),
            ],
        ),
        "",
        "Transitions of the contact pattern and the slip of B are located exactly whatever the "
        "increments; the increments set how finely the curves are drawn. Run times are printed by the "
        "command, not written here, so that the same command writes the same bytes.",
        "",
        "## Software",
        "",
        markdown_table(("package", "version"), list(versions.items())),
        "",
    ]
    return "\n".join(lines)


def software_versions() -> dict[str, str]:
    """Versions of Python and of the libraries that fix the numbers and figures."""
    import casadi
    import matplotlib
    import numpy
    import scipy

    return {
        "python": platform.python_version(),
        "casadi": casadi.__version__,
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "matplotlib": matplotlib.__version__,
        "elastica_nlp": __version__,
    }


def write_report(out: str | os.PathLike, run: ReproduceRun, study: Study) -> list[str]:
    """Write ``report.md`` and then ``report.json`` to ``out`` (its presence marks the folder complete,
    so it comes last); returns the two files.

    ``report.json`` lists under ``"files"`` every file of the run but itself, by its path relative
    to ``out`` (``run.files`` and ``report.md``): the folder can be moved, renamed or zipped.
    """
    out = FsPath(out)
    versions = software_versions()
    atomic_write_text(out / "report.md", render_report(run, study, versions))
    write_json(
        out / "report.json",
        {
            "rows": [r.to_dict() for r in run.rows],
            "all_ok": run.ok,
            "checked": sum(r.ok is not None for r in run.rows),
            "failed": [r.quantity for r in run.failed],
            "settings": run.settings.to_dict(),
            "software": versions,
            "figures": {title.split(":")[0]: f"{stem}.png" for stem, (title, _) in _CAPTIONS.items()},
            "files": [*run.files, "report.md"],
            "units": UNITS,
        },
    )
    return [str(out / "report.md"), str(out / "report.json")]
