"""Runs that survive a stop (issue 7, item 3): checkpoints, resume, and sweeps that skip the
points on disk. A resumed run must give the uninterrupted run's numbers bit for bit; the
subprocess tests kill a real run with SIGKILL (or SIGINT, as Ctrl-C) once its checkpoint has
a few steps, resume it, and compare the files byte for byte."""

from __future__ import annotations

import hashlib
import json
import shutil
import signal
import subprocess
from pathlib import Path

import pytest
from processes import cli, lines_in, run_and_stop

from elastica_nlp import CircularChannel, Friction, load_unload, max_insertion, sinusoid
from elastica_nlp.files.checkpoint import CHECKPOINT_FORMAT, checkpoint_info
from elastica_nlp.files.datafile import with_checksum
from elastica_nlp.stepping.solver import BranchSolver
from elastica_nlp.studies.sweep import grid_cases, sweep_max_insertion

CH = CircularChannel.from_degrees(150.0, 0.8)
FR = Friction(0.5, 1.0)


class Stop(Exception):
    """Stands for a stop in the middle of a run (raised from a callback)."""


def stop_after(n: int):
    calls = [0]

    def callback(*_):
        calls[0] += 1
        if calls[0] == n:
            raise Stop

    return callback


def fingerprint(path) -> str:
    """Every number of a path as JSON text: equal text means bit-identical floats."""
    return json.dumps(
        {"rows": path.rows(), "events": [e.to_dict() for e in path.events], "meta": path.meta}, default=str
    )


def sealed(rec: dict) -> str:
    """A record's line with its checksum computed again (as a careful hand edit would)."""
    return json.dumps(with_checksum(rec)) + "\n"


# -- in process ---------------------------------------------------------------------------------
def test_cycle_resumed_after_a_stop_is_bit_identical(tmp_path):
    ref = load_unload(CH, FR, dF=0.5)
    ck = tmp_path / "cycle.checkpoint.jsonl"
    with pytest.raises(Stop):
        load_unload(CH, FR, dF=0.5, checkpoint=ck, progress=stop_after(6))
    info = checkpoint_info(ck)
    assert info["operations"] == 7 and not info["complete"]  # init + 6 steps finished
    resumed = load_unload(CH, FR, dF=0.5, checkpoint=ck, resume=True)
    assert fingerprint(resumed) == fingerprint(ref)
    assert checkpoint_info(ck)["complete"]


def test_complete_checkpoint_replays_without_solving(tmp_path, monkeypatch):
    ck = tmp_path / "mi.jsonl"
    ref = max_insertion(CH, FR, checkpoint=ck)

    def no_solve(*a, **k):
        raise AssertionError("a replayed step was solved again")

    monkeypatch.setattr(BranchSolver, "solve", no_solve)
    again = max_insertion(CH, FR, checkpoint=ck, resume=True)
    assert (again.dl_max, again.F_max) == (ref.dl_max, ref.F_max)
    assert fingerprint(again.path) == fingerprint(ref.path)


def test_sinusoid_resumed_after_a_stop_is_bit_identical(tmp_path):
    kw = dict(amplitude=0.3, cycles=0.5, steps_per_quarter=3)
    ref = sinusoid(CH, FR, **kw)
    ck = tmp_path / "sin.jsonl"
    with pytest.raises(Stop):
        sinusoid(CH, FR, **kw, checkpoint=ck, on_step=stop_after(4))
    assert not checkpoint_info(ck)["complete"]
    resumed = sinusoid(CH, FR, **kw, checkpoint=ck, resume=True)
    assert fingerprint(resumed) == fingerprint(ref)


def test_torn_last_record_is_dropped_on_resume(tmp_path):
    """A stop in the middle of a write leaves a last line without newline: it is ignored and
    the step it held is computed again."""
    ck = tmp_path / "c.jsonl"
    with pytest.raises(Stop):
        load_unload(CH, FR, dF=1.0, checkpoint=ck, progress=stop_after(3))
    whole = ck.read_bytes()
    # the exception that stands for the stop was recorded as a failure, on the last line: the
    # resumed run continues after the last operation
    assert b'"record":"failed","error":"Stop"' in whole.splitlines()[-1]
    operations = whole[: whole.rstrip(b"\n").rfind(b"\n") + 1]
    with open(ck, "ab") as fh:
        fh.write(b'{"record": "step", "control": "force", "fr')
    resumed = load_unload(CH, FR, dF=1.0, checkpoint=ck, resume=True)
    assert fingerprint(resumed) == fingerprint(load_unload(CH, FR, dF=1.0))
    assert ck.read_bytes().startswith(operations) and checkpoint_info(ck)["complete"]


def test_checkpoint_records_are_json_lines(tmp_path):
    ck = tmp_path / "c.jsonl"
    load_unload(CH, FR, dF=2.0, checkpoint=ck)
    records = [json.loads(line) for line in ck.read_text().splitlines()]
    # every line is sealed with the SHA-256 of its canonical JSON without the checksum
    for rec in records:
        body = {k: v for k, v in rec.items() if k != "checksum"}
        text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
        assert rec.pop("checksum") == "sha256:" + hashlib.sha256(text.encode()).hexdigest()
    assert records[0]["record"] == "header" and records[0]["format"] == CHECKPOINT_FORMAT
    assert records[0]["run"]["driver"] == "load_unload"
    assert records[0]["run"]["arguments"]["channel"] == {"kind": "circular", "psi": CH.psi, "eta": 0.8}
    assert records[1]["record"] == "init" and records[-1] == {"record": "done"}
    steps = [r for r in records if r["record"] == "step"]
    assert steps and all(s["results"] and s["results"][-1]["format"] == "elastica_nlp.state/2" for s in steps)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"dF": 0.5}, r"belongs to another run: arguments\.dF = 1\.0 in the checkpoint, 0\.5 here"),
        ({"friction": Friction(0.4, 1.0)}, r"arguments\.friction\.mu_wall = 0\.5 in the checkpoint, 0\.4"),
        ({"direction": "pull"}, r"arguments\.direction"),
    ],
)
def test_resume_refuses_the_checkpoint_of_another_run(tmp_path, kwargs, match):
    ck = tmp_path / "c.jsonl"
    with pytest.raises(Stop):
        load_unload(CH, FR, dF=1.0, checkpoint=ck, progress=stop_after(2))
    args = {"friction": FR, "dF": 1.0, **kwargs}
    fr = args.pop("friction")
    with pytest.raises(ValueError, match=match):
        load_unload(CH, fr, checkpoint=ck, resume=True, **args)


def test_resume_refuses_damaged_or_foreign_files(tmp_path):
    ck = tmp_path / "c.jsonl"
    with pytest.raises(Stop):
        load_unload(CH, FR, dF=1.0, checkpoint=ck, progress=stop_after(3))
    lines = ck.read_text().splitlines(keepends=True)
    bad = tmp_path / "bad.jsonl"
    bad.write_text(lines[0] + "{not json\n" + "".join(lines[1:]))
    with pytest.raises(ValueError, match=r"bad\.jsonl', line 2: not valid JSON"):
        load_unload(CH, FR, dF=1.0, checkpoint=bad, resume=True)
    # a recorded step that is not the one this run asks for (its checksum computed again)
    rec = json.loads(lines[2])
    rec["target"] = 0.123
    (tmp_path / "other.jsonl").write_text(lines[0] + lines[1] + sealed(rec))
    with pytest.raises(ValueError, match="line 3: does not match this run at operation 2"):
        load_unload(CH, FR, dF=1.0, checkpoint=tmp_path / "other.jsonl", resume=True)
    # a recorded state changed by hand: its checksum no longer matches
    rec = json.loads(lines[2])
    rec["results"][-1]["values"]["M_A"] += 1e-3
    (tmp_path / "forged.jsonl").write_text(lines[0] + lines[1] + json.dumps(rec) + "\n")
    with pytest.raises(ValueError, match="line 3: the checksum does not match"):
        load_unload(CH, FR, dF=1.0, checkpoint=tmp_path / "forged.jsonl", resume=True)
    # written under other library versions: a resumed run need not match an uninterrupted one
    head = json.loads(lines[0])
    head["libraries"]["numpy"] = "1.0.0"
    (tmp_path / "libs.jsonl").write_text(sealed(head) + "".join(lines[1:]))
    with pytest.raises(ValueError, match=r"other library versions \(numpy '1\.0\.0' there"):
        load_unload(CH, FR, dF=1.0, checkpoint=tmp_path / "libs.jsonl", resume=True)
    (tmp_path / "plain.json").write_text('{"a": 1}\n')
    with pytest.raises(ValueError, match="not an elastica_nlp checkpoint"):
        load_unload(CH, FR, dF=1.0, checkpoint=tmp_path / "plain.json", resume=True)
    with pytest.raises(ValueError, match="resume=True needs checkpoint"):
        load_unload(CH, FR, resume=True)


def _sweep_lines(path: Path) -> list[dict]:
    return [json.loads(x) for x in path.read_text().splitlines()]


def test_sweep_resume_skips_the_points_on_disk(tmp_path):
    cases = grid_cases(psi_deg=(120.0, 150.0, 165.0), mu_clamp=(0.3,))
    ref = sweep_max_insertion(cases)
    out = tmp_path / "sweep.jsonl"
    with pytest.raises(Stop):
        sweep_max_insertion(cases, out=out, progress=stop_after(2))
    assert [x["record"] for x in _sweep_lines(out)] == ["header", "row", "row"]  # on disk before the stop
    seen = []
    rows = sweep_max_insertion(cases, out=out, resume=True, progress=seen.append)
    assert rows == ref
    assert seen[0].startswith(f"resuming {out}: 2 of 3 cases on disk") and len(seen) == 2  # one computed
    lines = _sweep_lines(out)
    assert [x["row"] for x in lines[1:]] == json.loads(json.dumps(ref))
    with pytest.raises(ValueError, match="resume=True needs out"):
        sweep_max_insertion(cases, resume=True)
    lines[0]["libraries"]["scipy"] = "0.1"
    out.write_text("".join(sealed(x) for x in lines))
    with pytest.raises(ValueError, match=r"other library versions \(scipy '0\.1' there"):
        sweep_max_insertion(cases, out=out, resume=True)


# -- a real process, killed ------------------------------------------------------------------------
def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.slow
@pytest.mark.parametrize(
    "argv, stem",
    [
        (["cycle", "--dF", "0.5"], "cycle_push"),
        (["max-insertion", "--direction", "pull", "--dF", "0.5"], "max_insertion_pull"),
        (["sinusoid", "--cycles", "0.5", "--steps-per-quarter", "3"], "sinusoid"),
    ],
)
def test_killed_command_resumes_to_the_same_files(tmp_path, argv, stem):
    out = tmp_path / "out"
    done = subprocess.run(cli(*argv, "--out", str(out), "-q"), capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    want = _files(out)
    shutil.rmtree(out)
    ck = out / f"{stem}.checkpoint.jsonl"
    rc, _ = run_and_stop(cli(*argv, "--out", str(out), "-q"), lines_in(ck, 4), signal.SIGKILL)
    assert rc == -signal.SIGKILL
    info = checkpoint_info(ck)
    assert info is not None and not info["complete"] and info["operations"] >= 3
    # without --resume the unfinished run is not thrown away
    again = subprocess.run(cli(*argv, "--out", str(out), "-q"), capture_output=True, text=True)
    assert again.returncode == 2 and "unfinished run" in again.stderr and "--resume" in again.stderr
    resumed = subprocess.run(cli(*argv, "--out", str(out), "--resume"), capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    assert "resuming the stopped run" in resumed.stderr
    got = _files(out)
    assert set(got) == set(want)
    for name in want:
        assert got[name] == want[name], name


@pytest.mark.slow
def test_ctrl_c_keeps_the_steps_and_says_how_to_resume(tmp_path):
    out = tmp_path / "out"
    argv = ["cycle", "--dF", "0.5", "--out", str(out)]
    ck = out / "cycle_push.checkpoint.jsonl"
    rc, err = run_and_stop(cli(*argv, "-q"), lines_in(ck, 3), signal.SIGINT)
    assert rc == 130
    assert err.strip().splitlines()[-1] == (
        f"elastica-nlp: error: interrupted; the steps finished so far are in {ck}: continue with --resume"
    )
    assert subprocess.run(cli(*argv, "-q", "--resume"), capture_output=True).returncode == 0
    assert checkpoint_info(ck)["complete"]


def test_a_failed_run_is_marked_and_does_not_block_the_next(tmp_path, capsys):
    """A run that ends with an error is finished (a resume would meet the same error): its
    checkpoint says so and the next run may replace it; a stopped run's may not."""
    from elastica_nlp.cli.app import main

    out = tmp_path / "out"
    ck = out / "max_insertion_push.checkpoint.jsonl"
    assert main(["max-insertion", "--F-limit", "0.25", "--out", str(out), "-q"]) == 1
    info = checkpoint_info(ck)
    assert info["failed"] and not info["complete"] and info["operations"] >= 2
    last = json.loads(ck.read_text().splitlines()[-1])
    assert last["record"] == "failed" and last["error"] == "StepperError" and "force cap" in last["message"]
    assert main(["max-insertion", "--F-limit", "0.25", "--out", str(out), "-q"]) == 1  # not refused
    assert main(["max-insertion", "--F-limit", "0.25", "--out", str(out), "--resume", "-q"]) == 1
    assert "force cap" in capsys.readouterr().err.strip().splitlines()[-1]
    # a degenerate input found when the stepper is made: a refusal, nothing computed, nothing written
    out2 = tmp_path / "out2"
    assert (
        main(["sinusoid", "--psi-deg", "90", "--mu-clamp", "1", "--cycles", "0.1", "--out", str(out2), "-q"])
        == 2
    )
    assert not (out2 / "sinusoid.checkpoint.jsonl").exists()
    assert (
        main(
            ["sinusoid", "--psi-deg", "90", "--mu-clamp", "1.2", "--cycles", "0.05", "--out", str(out2), "-q"]
        )
        == 0
    )
