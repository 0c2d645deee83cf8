"""Checkpoints and sweep files that cannot be fooled, and one writer per folder (issue 20).

A resumed run must give the uninterrupted answer or refuse. The red team's edits of real files
(their checksums computed again, as a careful hand edit would) must each be refused with one line
naming the file, the line and what is inconsistent, and a refusal must leave the file and its
folder byte for byte as they were. References: the files of real runs, the library's own event
functions and refinement ladder (a record must be one the stepper could have made), and the
physical invariants of a row (Delta_l_max >= 0, output amplitudes >= 0).
"""

from __future__ import annotations

import copy
import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from processes import cli

from elastica_nlp import CircularChannel, Friction, load_unload, sinusoid
from elastica_nlp.cli.app import main
from elastica_nlp.files.checkpoint import CheckpointError, checkpoint_info
from elastica_nlp.files.datafile import with_checksum
from elastica_nlp.files.folder_lock import FolderInUseError
from elastica_nlp.mechanics.nlp import get_problem
from elastica_nlp.mechanics.patterns import Pattern
from elastica_nlp.model.inputs import Discretisation, Wall
from elastica_nlp.studies.sweep import grid_cases, sweep
from elastica_nlp.studies.sweep_file import read_sweep

CH = CircularChannel.from_degrees(150.0, 0.8)
FR = Friction(0.5, 1.0)
CYCLE = dict(dF=0.5)  # force control: contact, slides, point <-> line, the slip of B (max_force)
SINE = dict(amplitude=0.3, cycles=0.5, steps_per_quarter=2)  # displacement control: B slips out


def fingerprint(path) -> str:
    """Every number of a path as JSON text: equal text means bit-identical floats."""
    return json.dumps(
        {"rows": path.rows(), "events": [e.to_dict() for e in path.events], "meta": path.meta}, default=str
    )


def records(path: Path) -> list[dict]:
    """The records of a file without their checksums."""
    out = []
    for line in path.read_text().splitlines():
        rec = json.loads(line)
        rec.pop("checksum")
        out.append(rec)
    return out


def write_sealed(path: Path, recs: list[dict]) -> None:
    """The records as lines with their checksums computed again (a careful hand edit)."""
    path.write_text("".join(json.dumps(with_checksum(r)) + "\n" for r in recs))


def folder_bytes(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Complete checkpoints of a cycle and a sinusoid, and their uninterrupted paths (made once)."""
    d = tmp_path_factory.mktemp("runs")
    cycle = load_unload(CH, FR, **CYCLE, checkpoint=d / "cycle.jsonl")
    sine = sinusoid(CH, FR, **SINE, checkpoint=d / "sine.jsonl")
    return {"cycle": (d / "cycle.jsonl", cycle), "sine": (d / "sine.jsonl", sine)}


def resume(kind: str, path: Path):
    if kind == "cycle":
        return load_unload(CH, FR, **CYCLE, checkpoint=path, resume=True)
    return sinusoid(CH, FR, **SINE, checkpoint=path, resume=True)


# -- finding the records an edit is about ----------------------------------------------------------
def event(recs: list[dict], kind: str) -> tuple[int, int]:
    """(record index, event index) of the first event of ``kind``."""
    return next(
        (i, k) for i, r in enumerate(recs) for k, e in enumerate(r.get("events", [])) if e["kind"] == kind
    )


def step_with(recs: list[dict], test) -> int:
    return next(i for i, r in enumerate(recs) if r["record"] == "step" and test(r))


def plain_step(recs: list[dict]) -> int:
    """The first step with one equilibrium and no event (a plain step on a branch)."""
    return step_with(recs, lambda r: len(r["results"]) == 1 and not r["events"])


# Each edit changes the records and returns the 1-based line where the refusal must point.
def kind_to(old: str, new: str):
    def edit(recs):
        i, k = event(recs, old)
        recs[i]["events"][k]["kind"] = new
        return i + 1

    return edit


def shift_event_input(recs):
    i, k = event(recs, "contact_outer")
    recs[i]["events"][k]["input"] += 1e-6
    return i + 1


def shift_value(key: str, by: float):
    def edit(recs):
        i = plain_step(recs)
        recs[i]["results"][0]["values"][key] += by
        return i + 1

    return edit


def remove_last_result(recs):
    i = step_with(recs, lambda r: len(r["results"]) > 1 and not r["stopped"])
    recs[i]["results"].pop()
    recs[i]["state"] -= 1
    return i + 1


def remove_event_result(recs):
    """An event and its equilibrium removed, the indices after it renumbered."""
    i = step_with(recs, lambda r: len(r["events"]) >= 2)
    r = recs[i]
    gone = r["events"].pop(0)["result"]
    r["results"].pop(gone)
    for e in r["events"]:
        e["result"] -= 1 if e["result"] > gone else 0
    r["state"] -= 1
    return i + 1


def remove_event(recs):
    i, k = event(recs, "slide_fwd")
    recs[i]["events"].pop(k)
    return i + 1


def set_state(value):
    def edit(recs):
        i = step_with(recs, lambda r: len(r["results"]) > 1)
        recs[i]["state"] = value(recs[i])
        return i + 1

    return edit


def set_grid(nodes: int, where: str):
    """The grid after a step in the middle (refused at the next step, whose equilibria are on the old
    grid) or off the refinement ladder (refused at once)."""

    def edit(recs):
        i = plain_step(recs)
        recs[i]["grid"] = {"nodes": nodes, "substeps": 4}
        return i + 1 + (where == "next")

    return edit


def set_label(field: str, text: str):
    def edit(recs):
        i, k = event(recs, "slide_fwd")
        recs[i]["events"][k][field] = text
        return i + 1

    return edit


def unstop(recs):
    i = step_with(recs, lambda r: r["stopped"])
    recs[i]["stopped"] = False
    return i + 1


def move_input(recs):
    i = plain_step(recs)
    recs[i]["results"][0]["value"] += 0.01
    return i + 1


def move_reference(recs):
    i = plain_step(recs)
    recs[i]["results"][0]["reference"]["dl_B"] += 1e-3
    return i + 1


def repeat_step(recs):
    i = plain_step(recs)
    recs.insert(i + 1, copy.deepcopy(recs[i]))
    return i + 2


def say_failed(recs):
    recs[-1] = {"record": "failed", "error": "StepperError", "message": "no verified equilibrium"}
    return len(recs)


def reverse_results(recs):
    i = step_with(recs, lambda r: len(r["results"]) > 1 and not r["stopped"])
    recs[i]["results"].reverse()
    return i + 1


def multipliers(recs):
    i = plain_step(recs)
    recs[i]["results"][0]["lam_g"][0] = 0.5
    return i + 1


def other_start(recs):
    """The start replaced by an equilibrium of the path (itself sound and verified)."""
    recs[1]["result"] = copy.deepcopy(recs[plain_step(recs)]["results"][0])
    return 2


def extra_field(recs):
    recs[2]["note"] = "checked by hand"
    return 3


def integer_target(recs):
    i = step_with(recs, lambda r: r["target"] == 1.0)
    recs[i]["target"] = 1
    return i + 1


RED_TEAM = {
    # an event's kind
    "kind slide_fwd->slide_bwd": (
        "cycle",
        kind_to("slide_fwd", "slide_bwd"),
        r"event \d \('slide_bwd'.* is followed by a slip the other way",
    ),
    "kind contact_outer->inner": (
        "cycle",
        kind_to("contact_outer", "contact_inner"),
        r"leads from 'free; B stuck' to a Pattern\('point', 'inner'\)",
    ),
    "kind slide_to_roll->slide_fwd": (
        "cycle",
        kind_to("slide_to_roll", "slide_fwd"),
        r"'slide_fwd'.* cannot happen on 'sliding line contact",
    ),
    "kind separation->point_to_line": (
        "cycle",
        kind_to("separation", "point_to_line"),
        r"to a Pattern\('line', 'outer'\), its equilibrium is 'free",
    ),
    "kind point_to_line->line_to_point": (
        "cycle",
        kind_to("point_to_line", "line_to_point"),
        r"'line_to_point'.* cannot happen on 'sliding point",
    ),
    "kind max_force->clamp_out": (
        "cycle",
        kind_to("max_force", "clamp_out"),
        r"must end with its one 'max_force' event",
    ),
    "kind clamp_out->clamp_in": (
        "sine",
        kind_to("clamp_out", "clamp_in"),
        r"'clamp_in'.* is followed by a slip the other way",
    ),
    "kind clamp_out->clamp_stick": (
        "sine",
        kind_to("clamp_out", "clamp_stick"),
        r"'clamp_stick'.* cannot happen on .*B stuck",
    ),
    # an event's input, derived values, the input and references of an equilibrium
    "event input": ("cycle", shift_event_input, r"'contact_outer'.* is at input .*, its equilibrium at"),
    "dl shifted": (
        "cycle",
        shift_value("dl", 1e-9),
        r"'values\.dl' = .* is not the .* its solution vector x gives \(dl = dl_A",
    ),
    "F_A shifted": (
        "sine",
        shift_value("F_A", 1e-9),
        r"'values\.F_A' = .* is not the .* its solution vector x gives",
    ),
    "input of an equilibrium": ("cycle", move_input, r"state input value .* differs from its F_A"),
    "reference dl_B": ("sine", move_reference, r"'values\.dl_B' = .* is not the"),
    "multipliers": ("cycle", multipliers, r"state of a Newton solve has multipliers"),
    # results removed or reordered, the state index, the stop
    "last result removed": ("cycle", remove_last_result, r"the step to .* ends at input .* without stopping"),
    "event and its result removed": (
        "cycle",
        remove_event_result,
        r"says it comes after '.*', the state the step starts from is 'free",
    ),
    "event removed": (
        "sine",
        remove_event,
        r"result \d \('sliding .*'\) follows 'rolling .*' \(result \d\) without an event",
    ),
    "results reversed": ("cycle", reverse_results, r"ends at input .* without stopping"),
    "state index": (
        "cycle",
        set_state(lambda r: 0),
        r"the step's state must be its last result \(index \d\), got 0",
    ),
    "state null": (
        "sine",
        set_state(lambda r: None),
        r"the step's state must be its last result \(index \d\), got None",
    ),
    "stop undone": ("cycle", unstop, r"a step stopped \(stopped = false\) must end with its one 'max_force'"),
    # the grid
    "grid refined in the middle": (
        "cycle",
        set_grid(64, "next"),
        r"result 0 was computed on a 32 x 4 grid, which the stepper does not reach",
    ),
    "grid off the ladder": (
        "sine",
        set_grid(48, "here"),
        r"the grid after the step, 48 x 4, is not one the stepper reaches from 32 x 4",
    ),
    "grid coarser": (
        "cycle",
        set_grid(16, "here"),
        r"the grid after the step, 16 x 4, is not one the stepper reaches",
    ),
    # labels, the start, the order of operations, the end, the fields
    "before label": (
        "cycle",
        set_label("before", "free; B stuck"),
        r"says it comes after 'free; B stuck', result \d is 'rolling",
    ),
    "after label": (
        "cycle",
        set_label("after", "free; B stuck"),
        r"says it leads to 'free; B stuck', its equilibrium is 'sliding",
    ),
    "another start": ("cycle", other_start, r"the start must be the free rod, B stuck, .* at input 0\.0"),
    "a step twice": ("sine", repeat_step, r"does not match this run at operation \d+"),
    "failed instead of done": (
        "cycle",
        say_failed,
        r"the file says the run failed, but its operations replay to the end",
    ),
    "a field added": ("cycle", extra_field, r"a step record with the wrong fields \(unexpected note\)"),
    "an integer target": ("cycle", integer_target, r"step field 'target' must be a decimal number"),
}


@pytest.mark.parametrize("name", list(RED_TEAM))
def test_the_red_teams_edits_are_refused_and_change_nothing(runs, tmp_path, name):
    """Before, these resumed with exit 0 and an answer that differs from the uninterrupted run's. Now
    each is refused at its line, before anything is computed, and nothing on disk changes."""
    kind, edit, match = RED_TEAM[name]
    src, _ = runs[kind]
    recs = records(src)
    line = edit(recs)
    # the run stopped there: a resume that took the edit would go on from it (and not meet a later
    # record that no longer fits)
    path = tmp_path / f"{kind}.jsonl"
    write_sealed(path, recs[:line])
    before = folder_bytes(tmp_path)
    with pytest.raises(CheckpointError, match=match) as err:
        resume(kind, path)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"checkpoint {str(path)!r}, line {line}: "), msg
    assert folder_bytes(tmp_path) == before


@pytest.mark.parametrize("kind", ["cycle", "sine"])
def test_an_unedited_resume_is_bit_identical_and_writes_nothing(runs, tmp_path, kind):
    src, ref = runs[kind]
    path = tmp_path / "copy.jsonl"
    path.write_bytes(src.read_bytes())
    assert fingerprint(resume(kind, path)) == fingerprint(ref)
    assert path.read_bytes() == src.read_bytes()


def test_a_line_changed_without_its_checksum_is_damage(runs, tmp_path):
    src, _ = runs["cycle"]
    lines = src.read_text().splitlines(keepends=True)
    i = next(k for k, x in enumerate(lines) if '"record":"step"' in x)
    lines[i] = lines[i].replace('"stopped":false', '"stopped":true', 1)
    path = tmp_path / "c.jsonl"
    path.write_text("".join(lines))
    with pytest.raises(CheckpointError, match=rf"line {i + 1}: the checksum does not match the record"):
        resume("cycle", path)


@pytest.mark.parametrize("pattern", [Pattern.free(), Pattern.point(Wall.OUTER), Pattern.line(Wall.INNER)])
def test_the_values_of_a_state_depend_only_on_what_it_records(pattern):
    """state.derived_values recomputes a state's values from its x with the sign of Q_B and the
    relaxation of a solve it does not record: that is exact because the NLP's outputs depend on
    x, the channel's parameters and the reference Delta_l_B only (structurally, every pattern)."""
    prob = get_problem(pattern, Discretisation(), CH)
    x = ca.MX.sym("x", prob.outputs.size1_in(0))
    p = ca.MX.sym("p", prob.outputs.size1_in(1))
    used = {prob.parameter_names[j] for j in ca.jacobian(prob.outputs(x, p), p).sparsity().get_col()}
    assert used == {*CH.parameter_names, "dlB_ref"}


# -- a refused resume changes nothing (issue 20, item 4) --------------------------------------------
@pytest.fixture
def stopped(tmp_path):
    """A cycle stopped (as by Ctrl-C) after 5 steps, in the --out folder of `elastica-nlp cycle`,
    its checkpoint ending with a line torn by the stop."""
    out = tmp_path / "out"
    out.mkdir()
    ck = out / "cycle_push.checkpoint.jsonl"
    calls = [0]

    def stop(_line):
        calls[0] += 1
        if calls[0] == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        load_unload(CH, FR, **CYCLE, checkpoint=ck, progress=stop)
    with open(ck, "ab") as fh:
        fh.write(b'{"record":"step","control":"for')
    info = checkpoint_info(ck)
    assert not info["complete"] and not info["failed"] and info["operations"] >= 3
    return out, ck


def _edit_line(ck: Path, n: int, change) -> None:
    lines = ck.read_bytes().split(b"\n")
    rec = json.loads(lines[n - 1])
    rec.pop("checksum")
    change(rec)
    lines[n - 1] = json.dumps(with_checksum(rec), separators=(",", ":")).encode()
    ck.write_bytes(b"\n".join(lines))


def _shift_M_A(rec: dict) -> None:
    rec["results"][-1]["values"]["M_A"] += 1e-3


def _replace(old: bytes, new: bytes):
    return lambda ck: ck.write_bytes(ck.read_bytes().replace(old, new, 1))


REFUSALS = {
    "damaged line": (_replace(b'"from"', b'"fro'), r"line 3: not valid JSON"),
    "changed line": (
        _replace(b'"stopped":false', b'"stopped":true '),
        r"line 3: the checksum does not match",
    ),
    "other format": (
        lambda ck: _edit_line(ck, 1, lambda r: r.update(format="elastica_nlp.checkpoint/1")),
        r"has format 'elastica_nlp\.checkpoint/1', expected",
    ),
    "other version": (
        lambda ck: _edit_line(ck, 1, lambda r: r.update(package_version="0.0.1")),
        r"line 1: written by elastica_nlp '0\.0\.1'",
    ),
    "other run": (
        lambda ck: _edit_line(ck, 1, lambda r: r["run"]["arguments"].update(dF=1.0)),
        r"belongs to another run: arguments\.dF = 1\.0 in the checkpoint",
    ),
    "inconsistent": (
        lambda ck: _edit_line(ck, 3, lambda r: r["events"][0].update(kind="contact_inner")),
        r"line 3: event 0 \('contact_inner'",
    ),
    # refused at the last operation on record: where a refusal used to append 'failed'
    "inconsistent last step": (
        lambda ck: _edit_line(ck, ck.read_bytes().count(b"\n"), _shift_M_A),
        r"line \d+: result \d: state field 'values\.M_A' = .* is not the",
    ),
}


@pytest.mark.parametrize("what", list(REFUSALS))
def test_a_refused_resume_changes_nothing(stopped, capsys, what):
    """Before: a refused resume appended 'failed', and the next plain run replaced the checkpoint as a
    failed one (its steps lost). Now the folder stays byte for byte as it was, the checkpoint is still
    an unfinished run that a plain run does not replace, and the resume works once the file is right."""
    out, ck = stopped
    good = ck.read_bytes()
    change, match = REFUSALS[what]
    change(ck)
    before = folder_bytes(out)
    argv = ["cycle", "--dF", "0.5", "--out", str(out), "-q"]
    assert main([*argv, "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(ck) in err, err
    assert re.search(match, err), err
    assert folder_bytes(out) == before
    ck.write_bytes(good)
    assert main(argv) == 2 and "holds the checkpoint of an unfinished run" in capsys.readouterr().err
    assert folder_bytes(out)[ck.name] == good


def test_a_run_refused_on_its_arguments_writes_nothing(stopped):
    """A ValueError before the first operation (here the stepper's degenerate clamp friction) is a
    refusal: before, the fresh run replaced the checkpoint there by its header and 'failed'."""
    out, ck = stopped
    before = folder_bytes(out)
    with pytest.raises(ValueError, match="equals the clamp threshold"):
        sinusoid(CircularChannel.from_degrees(90.0, 0.8), Friction(0.5, 1.0), checkpoint=ck)
    assert folder_bytes(out) == before


def test_a_computation_that_fails_is_recorded(tmp_path):
    """Only a genuine failure of the computation records 'failed' (a resume would meet it again)."""
    ck = tmp_path / "c.jsonl"
    with pytest.raises(Exception, match="force cap"):
        load_unload(CH, FR, **CYCLE, F_limit=1.2, checkpoint=ck)
    assert checkpoint_info(ck)["failed"]
    before = ck.read_bytes()
    with pytest.raises(Exception, match="force cap"):
        load_unload(CH, FR, **CYCLE, F_limit=1.2, checkpoint=ck, resume=True)
    assert ck.read_bytes() == before  # met again on resume: the file says so already


# -- messages (issue 20, item 8) ---------------------------------------------------------------------
def test_a_folder_where_the_checkpoint_should_be_is_named(tmp_path, capsys):
    out = tmp_path / "out"
    (out / "cycle_push.checkpoint.jsonl").mkdir(parents=True)
    for extra in ([], ["--resume"]):
        assert main(["cycle", "--out", str(out), "-q", *extra]) == 2
        err = capsys.readouterr().err.strip()
        where = str(out / "cycle_push.checkpoint.jsonl")
        assert err == f"elastica-nlp: error: {where!r} is a folder, not a checkpoint file"


def test_an_unreadable_checkpoint_is_named(stopped, capsys, monkeypatch):
    """chmod 000 (as root, which reads anyway, the refusal of the read is simulated)."""
    out, ck = stopped
    real_open = os.open

    def refusing_open(path, flags, *args, **kwargs):
        if os.fspath(path) == str(ck):
            raise PermissionError(13, "Permission denied", str(ck))
        return real_open(path, flags, *args, **kwargs)

    monkeypatch.setattr(os, "open", refusing_open)
    assert main(["cycle", "--dF", "0.5", "--out", str(out), "-q", "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"elastica-nlp: error: checkpoint {str(ck)!r} cannot be read: Permission denied"


@pytest.mark.skipif(getattr(os, "geteuid", lambda: 0)() == 0, reason="root reads anything")
def test_an_unreadable_checkpoint_is_named_for_real(stopped, capsys):
    out, ck = stopped
    os.chmod(ck, 0)
    try:
        assert main(["cycle", "--dF", "0.5", "--out", str(out), "-q", "--resume"]) == 2
    finally:
        os.chmod(ck, 0o644)
    assert f"checkpoint {str(ck)!r} cannot be read: Permission denied" in capsys.readouterr().err


# -- sweep files (issue 20, items 6 and 7) -----------------------------------------------------------
SWEEP_CASES = grid_cases(psi_deg=(120.0, 165.0), mu_clamp=(0.3,))  # slips at once; slips (point contact)


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "s.jsonl"
    rows = sweep(SWEEP_CASES, workers=1, out=out)
    return out, rows


def _row(i: int, change):
    def edit(recs):
        change(recs[i + 1]["row"])
        return i + 2

    return edit


def _rec(change, line: int):
    def edit(recs):
        change(recs)
        return line

    return edit


SWEEP_EDITS = [
    (_row(0, lambda r: r.clear()), r"not the columns of a max-insertion row \(no F_max, .*"),
    (_row(1, lambda r: r.update(dl_max="abc")), r'dl_max = "abc" is not a max-insertion result'),
    (_row(1, lambda r: r.update(psi_deg=150.0)), r"psi_deg = 150\.0, but its case has 165\.0"),
    (_row(1, lambda r: r.update(mu_clamp=0.5)), r"mu_clamp = 0\.5, but its case has 0\.3"),
    (_row(1, lambda r: r.update(threshold_mu_clamp=0.2)), r"threshold_mu_clamp = 0\.2, but its case has"),
    (_row(1, lambda r: r.update(dl_max=-0.1)), r"dl_max = -0\.1 is not a max-insertion result"),
    # B slips at once: no Delta_l_max
    (_row(0, lambda r: r.update(dl_max=0.1)), r"dl_max = 0\.1 is not a max-insertion result"),
    # an integer, which the CSV would print differently
    (_row(1, lambda r: r.update(dl_max=1)), r"dl_max = 1 is not a max-insertion result"),
    (_row(1, lambda r: r.update(contact="edge")), r'contact = "edge" is not a max-insertion result'),
    (_row(1, lambda r: r.update(status="maybe")), r'status "maybe", expected'),
    (
        _row(1, lambda r: r.update(status="error")),
        r"a row with status 'error' holds results \(outcome, dl_max",
    ),
    (_row(1, lambda r: r.update(message="x")), r"a row with status 'ok' has an error_kind or message"),
    (_row(1, lambda r: r.update(index=0)), r"the row says it is case 0, its record 1"),
    (
        _row(1, lambda r: r.update({"extra": 1})),
        r"not the columns of a max-insertion row \(unexpected extra\)",
    ),
    (_row(1, lambda r: r.update(list({"status": r.pop("status")}.items()))), r"in another order"),
    (_rec(lambda recs: recs[2].update(index=5), 3), r"index 5 is not one of its 2 cases"),
    (
        _rec(lambda recs: recs.append(copy.deepcopy(recs[1])), 4),
        r"a second row of case 0 \(the first is on line 2\)",
    ),
    (_rec(lambda recs: recs[1].update(record="step"), 2), r"not a row record"),
    (_rec(lambda recs: recs[0]["cases"].append(5), 1), r"its cases must be a list of objects"),
]


@pytest.mark.parametrize("edit, match", SWEEP_EDITS, ids=[m[:40] for _, m in SWEEP_EDITS])
def test_a_bad_sweep_row_is_refused_before_anything_is_computed(swept, tmp_path, monkeypatch, edit, match):
    """Before: a row {} gave a KeyError after every case was computed, on every later resume; a
    wrong psi or dl_max "abc" went into the CSV. Now each is one line naming the file and the line."""
    import elastica_nlp.studies.sweep as sweep_module

    src, _ = swept
    recs = records(src)
    line = edit(recs)
    path = tmp_path / "s.jsonl"
    write_sealed(path, recs)
    before = folder_bytes(tmp_path)

    def no_case(task):
        raise AssertionError("a case was computed")

    monkeypatch.setattr(sweep_module, "run_case", no_case)
    with pytest.raises(ValueError, match=match) as err:
        sweep(SWEEP_CASES, workers=1, out=path, resume=True)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"sweep file {str(path)!r}, line {line}: "), msg
    assert folder_bytes(tmp_path) == before


def test_a_sweep_row_changed_without_its_checksum_is_damage(swept, tmp_path):
    src, _ = swept
    path = tmp_path / "s.jsonl"
    lines = src.read_text().splitlines(keepends=True)
    lines[2] = lines[2].replace('"psi_deg":165.0', '"psi_deg":150.0')
    path.write_text("".join(lines))
    with pytest.raises(ValueError, match=r"s\.jsonl', line 3: the checksum does not match the record"):
        sweep(SWEEP_CASES, workers=1, out=path, resume=True)


def test_an_unedited_sweep_file_resumes_to_the_same_rows(swept, tmp_path, monkeypatch):
    import elastica_nlp.studies.sweep as sweep_module

    src, rows = swept
    path = tmp_path / "s.jsonl"
    path.write_bytes(src.read_bytes())
    monkeypatch.setattr(sweep_module, "run_case", lambda task: pytest.fail("a case was computed"))
    assert sweep(SWEEP_CASES, workers=1, out=path, resume=True) == rows
    assert path.read_bytes() == src.read_bytes()
    header, kept = read_sweep(path)
    assert [r["line"] for r in kept] == [2, 3] and header["format"] == "elastica_nlp.sweep/3"


# -- two writers, one folder (issue 20, item 2) ------------------------------------------------------
#: another process that holds a folder's lock until its stdin is closed
HOLDER = """
import sys
from elastica_nlp.files.folder_lock import folder_lock
with folder_lock(sys.argv[1]):
    print("held", flush=True)
    sys.stdin.read()
"""


@pytest.fixture
def held(tmp_path):
    """A folder whose lock another process holds (as a run writing there would)."""
    out = tmp_path / "out"
    out.mkdir()
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(out)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout.readline() == "held\n"
        yield out
    finally:
        proc.stdin.close()
        proc.wait(timeout=60)


def _calibration_data(folder: Path) -> str:
    from elastica_nlp import Measurements
    from elastica_nlp.drivers.paths import sinusoid_input

    u = sinusoid_input(0.12, 0.5, 2)
    f = folder / "data.csv"
    Measurements(dl_A=u, dl_B=1e-4 * np.cos(np.arange(u.size))).to_csv(f)
    return str(f)


COMMANDS = {
    "max-insertion": lambda t: ["max-insertion"],
    "cycle": lambda t: ["cycle"],
    "sinusoid": lambda t: ["sinusoid", "--cycles", "0.1"],
    "sweep": lambda t: ["sweep", "max-insertion", "--psi-deg", "120", "--mu-clamp", "0.3", "--workers", "1"],
    "calibrate": lambda t: ["calibrate", _calibration_data(t)],
    "paper": lambda t: ["paper", "--no-sinusoid", "--no-threshold"],
}


@pytest.mark.parametrize("command", list(COMMANDS))
def test_every_writer_is_refused_while_another_holds_the_folder(held, tmp_path, capsys, command, monkeypatch):
    """Refused at once (exit 2, one line), before anything is computed or written."""
    from elastica_nlp.stepping.solver import BranchSolver

    monkeypatch.setattr(BranchSolver, "solve", lambda *a, **k: pytest.fail("computed"))
    argv = [*COMMANDS[command](tmp_path), "--out", str(held), "-q"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"elastica-nlp: error: --out {str(held)!r} is in use by another run (it holds the folder's lock): "
        "wait for it to finish, or write into another folder"
    )
    assert list(held.iterdir()) == []


def test_the_drivers_hold_the_folder_of_their_files(held):
    """Python users: a checkpointed driver and a sweep with out= take the lock of their file's folder."""
    with pytest.raises(FolderInUseError, match=r"checkpoint folder .* is in use by another run"):
        load_unload(CH, FR, checkpoint=held / "c.jsonl")
    with pytest.raises(FolderInUseError, match=r"sweep folder .* is in use by another run"):
        sweep(SWEEP_CASES, workers=1, out=held / "s.jsonl")
    assert list(held.iterdir()) == []


def _race(*argvs: list[str]) -> list[tuple[int, str, str]]:
    """Start the commands at once; (exit status, stdout, stderr) of each."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    procs = [
        subprocess.Popen(cli(*a), stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env) for a in argvs
    ]
    out = []
    try:
        for p in procs:
            stdout, stderr = p.communicate(timeout=600)
            out.append((p.returncode, stdout.decode(), stderr.decode()))
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGKILL)
                p.wait()
    return out


def _one_winner(results: list[tuple[int, str, str]], folder: Path) -> int:
    """The index of the one run that finished; the other was refused at once, in one line."""
    codes = [rc for rc, _, _ in results]
    assert sorted(codes) == [0, 2], results
    err = results[codes.index(2)][2].strip()
    assert err == (
        f"elastica-nlp: error: --out {str(folder)!r} is in use by another run (it holds the folder's lock): "
        "wait for it to finish, or write into another folder"
    )
    return codes.index(0)


@pytest.mark.slow
def test_two_path_commands_into_one_folder(tmp_path):
    """Before: both exited 0, the folder held one run's CSV and plots and, in 2 of 3 tries, the other
    run's checkpoint. Now one is refused at once, and the folder holds the winner's files only: the
    files its summary lists, its checkpoint with its own dF, which resumes to the same bytes."""
    out = tmp_path / "out"
    runs = [["max-insertion", "--dF", dF, "--out", str(out), "-q", "--json"] for dF in ("0.5", "0.25")]
    results = _race(*runs)
    winner = _one_winner(results, out)
    listed = json.loads(results[winner][1])["files"]
    files = folder_bytes(out)
    assert set(files) == set(listed)  # listed relative to the folder (portable results)
    info = checkpoint_info(out / "max_insertion_push.checkpoint.jsonl")
    assert info["complete"] and info["run"]["arguments"]["dF"] == float(runs[winner][2])
    again = subprocess.run(cli(*runs[winner], "--resume"), capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    assert folder_bytes(out) == files  # the winner's checkpoint replays to the winner's files


@pytest.mark.slow
def test_two_sweeps_into_one_folder(tmp_path):
    out = tmp_path / "out"
    base = ["sweep", "max-insertion", "--mu-clamp", "0.3", "--workers", "1", "--out", str(out), "-q"]
    runs = [[*base, "--psi-deg", *psis] for psis in (("120", "165"), ("130", "160"))]
    winner = _one_winner(_race(*runs), out)
    psis = [float(p) for p in runs[winner][len(base) + 1 :]]
    summary = json.loads((out / "sweep_max_insertion.json").read_text())
    assert [r["psi_deg"] for r in summary["rows"]] == psis
    header, rows = read_sweep(out / "sweep_max_insertion.jsonl")
    assert [c["channel"]["psi_deg"] for c in header["cases"]] == psis and len(rows) == 2
    assert set(folder_bytes(out)) == {f"sweep_max_insertion{x}" for x in (".jsonl", ".csv", ".json")}
