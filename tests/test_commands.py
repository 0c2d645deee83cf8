"""The commands' computations without the command line (elastica_nlp.cli.commands): the summaries the
CLI prints with --json, the files they list, and no output on stdout or stderr.

Paper's channel and friction (Liu & Chen 2012, Section 4): psi = 150 deg, eta = 0.8, mu_l = 0.5,
mu_B = 1; Delta_l_max^(C) = 0.174 (Fig. 5).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from elastica_nlp import CircularChannel, Friction, PhysicalSetup
from elastica_nlp.cli.app import main
from elastica_nlp.cli.commands import CommandResult, run_cycle, run_max_insertion, run_sweep
from elastica_nlp.files.io import clean
from elastica_nlp.studies.sweep import SweepRun

CHANNEL = CircularChannel.from_degrees(150.0, 0.8)
FRICTION = Friction(mu_wall=0.5, mu_clamp=1.0)
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _as_printed(d: dict) -> dict:
    """``d`` as ``--json`` prints it (plain JSON values)."""
    return json.loads(json.dumps(clean(d), allow_nan=False))


def test_max_insertion_is_what_the_cli_prints_and_writes_the_files_it_lists(tmp_path, capsys) -> None:
    lib, cli = tmp_path / "lib", tmp_path / "cli"
    lib.mkdir()
    r = run_max_insertion(CHANNEL, FRICTION, direction="push", out=lib)
    assert isinstance(r, CommandResult) and capsys.readouterr() == ("", "")  # computes, never prints
    assert r.summary["dl_max"] == pytest.approx(0.174, abs=1e-3) and r.si == {}
    assert r.path.events and [e["kind"] for e in r.summary["events"]] == [e.kind for e in r.path.events]

    assert main(["max-insertion", "--json", "--quiet", "--out", str(cli)]) == 0
    printed = json.loads(capsys.readouterr().out)
    # the same summary; the files relative to the folder, the CLI's checkpoint after the CSV
    files = printed.pop("files")
    assert files[2] == "max_insertion_push.checkpoint.jsonl"
    assert files[:2] + files[3:] == r.summary["files"]
    assert printed == _as_printed({k: v for k, v in r.summary.items() if k != "files"})

    json_file, csv_file, *rods = r.summary["files"]
    assert (
        json.loads((lib / json_file).read_text()) == printed
    )  # the JSON file: the summary without the files
    assert (lib / csv_file).read_text().startswith("step,")
    assert len(rods) == len(r.path.events) and all((lib / f).read_bytes()[:8] == PNG_MAGIC for f in rods)
    assert all(f.startswith("rods/") for f in rods)
    assert sorted(p.relative_to(lib).as_posix() for p in lib.rglob("*") if p.is_file()) == sorted(
        r.summary["files"]
    )


def test_cycle_in_si_and_without_files(capsys) -> None:
    setup = PhysicalSetup(r_o=0.1, r_i=0.08, EI=7.858e-4)
    r = run_cycle(CHANNEL, FRICTION, dF=0.5, setup=setup, setup_source="bench")
    assert capsys.readouterr() == ("", "")
    assert "files" not in r.summary and r.si["physical"]["source"] == "bench"
    assert r.summary["dl_max_mm"] == pytest.approx(1e2 * r.summary["dl_max"])
    assert {k: r.summary[k] for k in r.si} == r.si


def test_sweep_summary_and_files(tmp_path, capsys) -> None:
    cases = [{"psi_deg": 150.0, "mu_clamp": 0.1}, {"psi_deg": 150.0}]
    s = run_sweep(cases, SweepRun(kind="max-insertion"), workers=1, stem=tmp_path / "sw")
    assert capsys.readouterr() == ("", "")
    assert (s["cases"], s["errors"]) == (2, 0)
    assert [r["outcome"] for r in s["rows"]] == ["slips_at_once", "slips"]
    assert s["files"] == [f"sw.{x}" for x in ("jsonl", "csv", "json")]  # beside each other
    written = json.loads((tmp_path / "sw.json").read_text())
    assert written == _as_printed({k: v for k, v in s.items() if k != "files"})


def _snapshot(folder: Path) -> dict:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def test_the_same_run_into_two_folders_writes_the_same_bytes(tmp_path, capsys) -> None:
    """Portable results (issue 15, item 2): a cycle (with its checkpoint and rods) and a sweep into
    folders of different names give byte-identical files, none of which names the folder; the
    terminal lines name the files in full."""
    folders = [tmp_path / "first_run", tmp_path / "elsewhere" / "second"]
    for out in folders:
        assert main(["cycle", "--dF", "0.5", "--out", str(out), "-q"]) == 0
        assert str(out / "cycle_push.csv") in capsys.readouterr().out
        assert main(["sweep", "max-insertion", "--mu-clamp", "0.1", "0.2", "--out", str(out), "-q"]) == 0
        assert str(out / "sweep_max_insertion.json") in capsys.readouterr().out
    a, b = (_snapshot(f) for f in folders)
    # the sweep file holds its rows in the order the worker processes finished them (the .json and
    # .csv hold them in case order): the same lines, perhaps in another order
    key = "sweep_max_insertion.jsonl"
    assert sorted(a.pop(key).splitlines()) == sorted(b.pop(key).splitlines())
    assert a == b and any(k.startswith("rods/") for k in a) and "cycle_push.checkpoint.jsonl" in a
    for out in folders:
        for name, data in _snapshot(out).items():
            for word in (str(out), str(out.resolve()), out.name):
                assert word.encode() not in data, (name, word)
    files = json.loads(a["cycle_push.json"])["files"]
    assert sorted(files) == sorted(k for k in a if k.startswith(("cycle_push", "rods/")))
