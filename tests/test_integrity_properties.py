"""Property tests of the checkpoint and sweep-file readers (issue 20): whatever a file holds, a
resume refuses it with the library's own one-line error naming the file and changes nothing, or
takes it and gives the uninterrupted answer.

Two kinds of input: arbitrary JSON values as the file's records (sealed with their checksums or
not, behind a real header or not), and random mutations of the lines of real files (a value
replaced, a number nudged, a field dropped or added, a list shortened or reordered, a line dropped,
repeated or cut), with and without the checksum computed again. A resume that would start to
compute is stopped there (a real computation is not what is tested; nothing is written before
it). Every example must finish within DEADLINE (the replay of these small files takes well under
a second).
"""

from __future__ import annotations

import contextlib
import copy
import datetime
import json
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import elastica_nlp.studies.sweep as sweep_module
from elastica_nlp import CircularChannel, Friction, load_unload
from elastica_nlp.files.checkpoint import CheckpointError
from elastica_nlp.files.datafile import with_checksum
from elastica_nlp.stepping.solver import BranchSolver
from elastica_nlp.studies.sweep import SweepRun, grid_cases, row_problem, sweep
from elastica_nlp.studies.sweep_file import SweepFileError

CH = CircularChannel.from_degrees(150.0, 0.8)
FR = Friction(0.5, 1.0)
RUN = dict(dF=1.0)
CASES = grid_cases(psi_deg=(120.0, 165.0), mu_clamp=(0.3,))
#: the time one example may take (a resume of these files replays in well under a second)
DEADLINE = datetime.timedelta(seconds=20)
SETTINGS = dict(
    deadline=DEADLINE,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    derandomize=True,
)


class WouldCompute(BaseException):
    """A resume that took the file got past its records (not an Exception: nothing is recorded)."""


def _compute(*args, **kwargs):
    raise WouldCompute


@pytest.fixture(scope="module")
def real(tmp_path_factory):
    """A complete checkpoint of a short cycle and a complete sweep file, with their answers."""
    d = tmp_path_factory.mktemp("real")
    path = load_unload(CH, FR, **RUN, checkpoint=d / "c.jsonl")
    rows = sweep(CASES, workers=1, out=d / "s.jsonl")
    return {
        "checkpoint": ((d / "c.jsonl").read_bytes(), _answer(path)),
        "sweep": ((d / "s.jsonl").read_bytes(), rows),
    }


def _answer(path) -> str:
    """Every number of a path but the solvers' iteration counts (which a checkpoint records and the
    library cannot recompute without solving again)."""
    rows = [{k: v for k, v in r.items() if k != "iterations"} for r in path.rows()]
    return json.dumps(
        {"rows": rows, "events": [e.to_dict() for e in path.events], "meta": path.meta}, default=str
    )


@contextlib.contextmanager
def scratch():
    d = Path(tempfile.mkdtemp(prefix="i20-prop-"))
    try:
        yield d
    finally:
        shutil.rmtree(d, ignore_errors=True)


def _refused(exc: BaseException, path: Path, kind: type) -> None:
    assert isinstance(exc, kind), f"{type(exc).__name__}: {exc}"
    msg = str(exc)
    assert "\n" not in msg and repr(str(path)) in msg, msg


def resume_checkpoint(data: bytes, reference: str) -> None:
    """Resume the cycle from a file holding ``data``: refused as above, or the uninterrupted answer."""
    with scratch() as d, pytest.MonkeyPatch.context() as mp:
        mp.setattr(BranchSolver, "solve", _compute)
        path = d / "c.jsonl"
        path.write_bytes(data)
        try:
            got = load_unload(CH, FR, **RUN, checkpoint=path, resume=True)
        except WouldCompute:
            pass
        except Exception as exc:  # noqa: BLE001 - what is raised is what is tested
            _refused(exc, path, CheckpointError)
        else:
            assert _answer(got) == reference
            after = path.read_bytes()
            if after != data:  # a file that lost its last record is a stopped run: it is marked done
                assert after.startswith(data[: data.rfind(b"\n") + 1])
                assert json.loads(after[len(data) :])["record"] == "done"
            return
        assert path.read_bytes() == data
        assert [p.name for p in d.iterdir()] == ["c.jsonl"]


def resume_sweep(data: bytes, rows: list[dict]) -> None:
    """Resume the sweep from a file holding ``data``: refused with the file unchanged, or rows that are
    rows of their cases (their results' numbers cannot be recomputed without computing)."""
    with scratch() as d, pytest.MonkeyPatch.context() as mp:
        mp.setattr(sweep_module, "run_case", _compute)
        path = d / "s.jsonl"
        path.write_bytes(data)
        try:
            got = sweep(CASES, workers=1, out=path, resume=True)
        except WouldCompute:
            return  # a row of no case asked for was left out: that case is computed again
        except Exception as exc:  # noqa: BLE001
            _refused(exc, path, SweepFileError)
            assert path.read_bytes() == data
            return
        canon = sweep_module.normalise_cases(CASES, "max-insertion")
        for row, want, case in zip(got, rows, canon, strict=True):
            assert row_problem(row, case, SweepRun()) is None
            assert row["psi_deg"] == want["psi_deg"] and row["mu_clamp"] == want["mu_clamp"]


# -- strategies ----------------------------------------------------------------------------------
scalars = (
    st.none()
    | st.booleans()
    | st.integers(-(10**6), 10**6)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8)
)
values = st.recursive(
    scalars,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)
RECORD_KINDS = ("header", "init", "step", "done", "failed", "row", "x")
records = st.one_of(
    values,
    st.fixed_dictionaries({"record": st.sampled_from(RECORD_KINDS)}, optional={"index": values, "row": values,
                          "results": values, "events": values, "state": values, "grid": values}),
)  # fmt: skip


def _lines(head: bytes, recs: list, seal: bool) -> bytes:
    body = [json.dumps(with_checksum(r) if seal and isinstance(r, dict) else r) for r in recs]
    return head + "".join(x + "\n" for x in body).encode()


@settings(max_examples=40, **SETTINGS)
@given(recs=st.lists(records, max_size=5), seal=st.booleans(), keep_header=st.booleans())
def test_checkpoint_reader_on_arbitrary_records(real, recs, seal, keep_header):
    data, reference = real["checkpoint"]
    head = data.split(b"\n", 1)[0] + b"\n" if keep_header else b""
    resume_checkpoint(_lines(head, recs, seal), reference)


@settings(max_examples=40, **SETTINGS)
@given(recs=st.lists(records, max_size=5), seal=st.booleans(), keep_header=st.booleans())
def test_sweep_reader_on_arbitrary_records(real, recs, seal, keep_header):
    data, rows = real["sweep"]
    head = data.split(b"\n", 1)[0] + b"\n" if keep_header else b""
    resume_sweep(_lines(head, recs, seal), rows)


class File(bytes):
    """A file's bytes, shown by what was done to them (Hypothesis prints what it drew)."""

    what = ""

    def __repr__(self) -> str:
        return f"<{len(self)} bytes: {self.what}>"


LINE_EDITS = ["value", "value", "value", "drop line", "repeat line", "swap lines", "cut line"]


@st.composite
def mutated(draw, data: bytes) -> File:
    """``data`` (a real file) with one of its lines changed, and its checksum computed again or not."""
    lines = data.decode().splitlines()
    i = draw(st.integers(0, len(lines) - 1))
    how = draw(st.sampled_from(LINE_EDITS))
    what = f"line {i + 1}: {how}"
    if how == "drop line":
        del lines[i]
    elif how == "repeat line":
        lines.insert(i, lines[i])
    elif how == "swap lines" and i + 1 < len(lines):
        lines[i], lines[i + 1] = lines[i + 1], lines[i]
    elif how == "cut line":
        lines[i] = lines[i][: draw(st.integers(0, max(len(lines[i]) - 1, 0)))]
    else:
        rec = json.loads(lines[i])
        rec.pop("checksum")
        what += " " + _mutate(draw, rec)
        if draw(st.booleans()):  # a careful edit: the checksum computed again
            rec = with_checksum(rec)
            what += ", sealed again"
        else:
            rec["checksum"] = json.loads(lines[i])["checksum"]
        lines[i] = json.dumps(rec, separators=(",", ":"))
    out = File("".join(x + "\n" for x in lines).encode())
    out.what = what
    return out


def _mutate(draw, rec: dict) -> str:
    """Change one value somewhere inside ``rec`` (a random path down its objects and lists); say what."""
    parent, key = None, None
    node: object = rec
    path = []
    for _ in range(draw(st.integers(1, 6))):
        if isinstance(node, dict) and node:
            k = draw(st.sampled_from(sorted(node)))
        elif isinstance(node, list) and node:
            k = draw(st.integers(0, len(node) - 1))
        else:
            break
        parent, key, node = node, k, node[k]  # type: ignore[index]
        path.append(str(k))
    if parent is None:
        rec[draw(st.text(max_size=6))] = draw(values)
        return "a field added"
    op = draw(st.sampled_from(["replace", "nudge", "drop", "add", "reverse", "shorten", "repeat"]))
    if op == "nudge" and isinstance(node, float):
        parent[key] = draw(st.sampled_from([node * (1 + 1e-12), node + 1.0, -node, node + 1e-300]))
    elif op == "drop" and isinstance(parent, dict):
        del parent[key]
        return f"drop {'.'.join(path)}"
    elif op == "add" and isinstance(node, dict):
        node[draw(st.text(max_size=6))] = draw(values)
    elif op in ("reverse", "shorten", "repeat") and isinstance(node, list) and node:
        parent[key] = node[::-1] if op == "reverse" else (node[:-1] if op == "shorten" else node + node[-1:])
    else:
        op = "replace"
        parent[key] = copy.deepcopy(draw(values))
    return f"{op} {'.'.join(path)} -> {json.dumps(parent[key])[:60]}"  # type: ignore[index]


@settings(max_examples=60, **SETTINGS)
@given(st.data())
def test_checkpoint_reader_on_mutations_of_a_real_file(real, data):
    original, reference = real["checkpoint"]
    resume_checkpoint(data.draw(mutated(original)), reference)


@settings(max_examples=60, **SETTINGS)
@given(st.data())
def test_sweep_reader_on_mutations_of_a_real_file(real, data):
    original, rows = real["sweep"]
    resume_sweep(data.draw(mutated(original)), rows)
