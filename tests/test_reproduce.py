"""``elastica-nlp reproduce`` (issue 10, item 1): every figure, data file and the report from a quick
run, the report's verdicts, serial = parallel bit for bit, and the checks failing on wrong data.

The paper's values (Liu & Chen 2012, Sections 4 and 6) are printed to three decimals; the rows
check them to half a unit of the last digit (elastica_nlp.paper.values.PRINTED). The quick run differs
from the default only in resolution (transitions are located exactly), so its verdicts are the
default run's.
"""

from __future__ import annotations

import contextlib
import copy
import csv
import io
import json
import re

import pytest

from elastica_nlp.cli.app import main
from elastica_nlp.paper.parameter_study import curve_key
from elastica_nlp.paper.reproduce import FIGURE_FILES, ReproduceRun, ReproduceSettings, reproduce
from elastica_nlp.paper.section6 import study_rows
from elastica_nlp.paper.values import Row

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

#: The six figures, each with its CSV and JSON.
FIGURE_STEMS = [
    "fig5_push",
    "fig6_pull",
    "fig7_sinusoid",
    "fig9_span_angle",
    "fig10_gap_ratio",
    "fig11_wall_friction",
]
OTHER_FILES = [
    "fig7_threshold.json",
    "fig7_threshold.csv",
    "sinusoid_muB0.5.png",
    "sinusoid_muB0.5.csv",
    "sinusoid_muB0.5.json",
    "max_insertion_psi165_muB0.3.json",
    "max_insertion_psi165_muB0.3.csv",
    "max_insertion_psi120_muB0.3.json",
    "max_insertion_psi120_muB0.3.csv",
    "report.md",
    "report.json",
]

#: Rows that must be checked and agree (the paper's printed values and statements).
CHECKED = [
    "Delta_l_max^(C), mu_l = 0",
    "Delta_l_max^(C), mu_l = 0.5",
    "Delta_l_max^(T), mu_l = 0",
    "Delta_l_max^(T), mu_l = 0.5",
    "Fig. 5 mu_l = 0.5: loading",
    "Fig. 5 mu_l = 0.5: unloading",
    "Fig. 6 mu_l = 0.5: loading",
    "Fig. 6 mu_l = 0.5: unloading",
    "Fig. 5 mu_l = 0: energy dissipated per cycle",
    "Fig. 5 mu_l = 0.5: energy dissipated per cycle",
    "Fig. 7: output amplitude, top",
    "Fig. 7: output amplitude, valley",
    "Fig. 7: output end stuck (ST) / rigid body (RB) up to R2",
    "Fig. 7 settings: amplitude below which the output never moves",
    "Fig. 7 settings with mu_B = 0.5: line contact on the walls",
    "psi = 165 deg, mu_B = 0.3, mu_l = 0.5: Delta_l_max^(C)",
    "psi = 165 deg, mu_B = 0.3, mu_l = 0.5: contact at protrusion",
    "psi = 120 deg, mu_B = 0.3: Delta_l_max^(C)",
    "Delta_l_max^(C) within [psi(1-eta)/4, psi(1-eta)/2]",
    "Fig. 9: threshold mu_B (●) = cot(psi/2)",
    "Fig. 10: threshold mu_B (●) independent of eta, = cot(psi/2)",
    "Fig. 11: threshold mu_B (●) independent of mu_l, = cot(psi/2)",
    "Fig. 11: Delta_l_max^(C) at ● independent of mu_l",
    "Fig. 9: Delta_l_max^(C) against psi, same mu_B",
    "Fig. 10: Delta_l_max^(C) against eta, same mu_B",
    "Fig. 11: Delta_l_max^(C) against mu_l, same mu_B",
    "Section 6: Delta_l_max^(C) grows with mu_B (every curve)",
    "Figs 9-11: point contact at protrusion between ● and ■, line contact beyond ■",
    "Figs 9-11: Delta_l_max^(C) within [psi(1-eta)/4, psi(1-eta)/2]",
]
#: Rows reported without a verdict (the paper states nothing to check, or nothing unambiguous).
REPORTED = ["Fig. 6 mu_l = 0: unloading", "Fig. 7 settings with mu_B = 0.5: output amplitude, top / valley"]


# -- fast: settings and the command line ---------------------------------------------------------------
@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"points": 1}, "points must be an integer >= 2"),
        ({"mu_max": 0.5}, "mu_max must exceed cot(60 deg) = 0.57735"),
        ({"threshold_tol": 0.0}, "threshold_tol must be > 0 [r_o]"),
        ({"nodes": 1}, "nodes"),
    ],
)
def test_settings_are_checked(kw, needle) -> None:
    with pytest.raises(ValueError, match=re.escape(needle)):
        ReproduceSettings(**kw)


def test_settings_command_line() -> None:
    assert ReproduceSettings().command() == "elastica-nlp reproduce"
    assert ReproduceSettings.quick().command() == "elastica-nlp reproduce --quick"
    assert ReproduceSettings.quick(points=5).command() == "elastica-nlp reproduce --quick --points 5"
    assert ReproduceSettings(mu_max=2.0, nodes=64).command() == "elastica-nlp reproduce --mu-max 2 --nodes 64"
    assert ReproduceSettings(onset_tol=1e-6).command().startswith("elastica_nlp.paper.reproduce.reproduce(")


def _no_computation(monkeypatch):
    import elastica_nlp.cli.reproduce as cr

    def boom(*a, **k):
        raise AssertionError("the computation started")

    monkeypatch.setattr(cr, "reproduce", boom)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--points", "1"], "points must be an integer >= 2 [count], got 1 (option --points)"),
        (["--mu-max", "0.3"], "(option --mu-max)"),
        (["--workers", "0"], "workers must be an integer >= 1 [count], got 0 (option --workers)"),
        (["--point", "3"], "unrecognized arguments: --point 3"),
    ],
)
def test_bad_input_is_refused_before_computing(tmp_path, capsys, monkeypatch, argv, needle) -> None:
    _no_computation(monkeypatch)
    rc = main(["reproduce", "--out", str(tmp_path / "r"), "-q", *argv])
    err = capsys.readouterr().err
    assert rc == 2 and needle in err and len(err.strip().splitlines()) == 1


def test_out_that_is_a_file_is_refused(tmp_path, capsys, monkeypatch) -> None:
    _no_computation(monkeypatch)
    f = tmp_path / "afile"
    f.write_text("x")
    assert main(["reproduce", "--out", str(f), "-q"]) == 2
    assert "is a file" in capsys.readouterr().err


def _fake_reproduce(monkeypatch, rows: list[Row], seen: dict | None = None) -> None:
    """Replace the computation by a run with these rows, reporting one job on ``progress``."""
    import elastica_nlp.cli.reproduce as cr

    def fake(out, *, settings, workers, progress, resume=False):
        if seen is not None:
            seen["mode"] = progress.mode
        progress.set_total(1)
        progress("[1/1] a job (0.0 s)")
        progress.advance()
        return ReproduceRun(
            rows=rows,
            files=[],
            settings=settings,
            workers=1,
            jobs=1,
            timings={"wall": 0.0, "compute": 0.0, "write": 0.0, "cpu": 0.0},
        )

    monkeypatch.setattr(cr, "reproduce", fake)


@pytest.mark.parametrize(
    "flags, mode", [(["--quiet"], "quiet"), (["-q"], "quiet"), (["--verbose"], "log"), ([], "notes")]
)
def test_progress_options(tmp_path, capsys, monkeypatch, flags, mode) -> None:
    """--quiet and --verbose as in the other commands; only notes when stderr is not a terminal."""
    seen: dict = {}
    _fake_reproduce(monkeypatch, [Row.text("a sequence", "a-b", "a-b")], seen)
    assert main(["reproduce", "--quick", "--out", str(tmp_path), *flags]) == 0
    err = capsys.readouterr().err
    assert seen["mode"] == mode
    assert err == ("[1/1] a job (0.0 s)\n" if mode == "log" else "")


def test_a_disagreement_exits_with_status_1(tmp_path, capsys, monkeypatch) -> None:
    _fake_reproduce(
        monkeypatch, [Row.number("a value", 0.165, 0.170, 0.0005), Row.text("a sequence", "a-b", "a-b")]
    )
    rc = main(["reproduce", "--out", str(tmp_path), "-q"])
    cap = capsys.readouterr()
    assert rc == 1
    assert "differs from the paper: a value" in cap.err and "1 of 2 checked values agree" in cap.out


def _square(x: float) -> float:
    return x * x


def _fail() -> None:
    raise RuntimeError("synthetic failure")


@pytest.mark.parametrize("workers", [1, 2])
def test_job_results_by_key_and_a_failing_job_stops_the_run(workers) -> None:
    from elastica_nlp.paper.reproduce import _compute, _Job

    jobs = [_Job(("sq", i), _square, {"x": float(i)}, float(i), f"square {i}") for i in range(5)]
    results, seconds = _compute(jobs, workers, None)
    assert results == {("sq", i): float(i * i) for i in range(5)}
    assert set(seconds) == set(results) and all(w >= 0 and c >= 0 for w, c in seconds.values())
    failed: list[str] = []
    with pytest.raises(RuntimeError, match="synthetic failure"):
        _compute(
            [*jobs, _Job(("bad",), _fail, {}, 10.0, "fails")],
            workers,
            None,
            on_failure=lambda: failed.append(1),
        )
    assert failed == [1]  # reproduce() then removes the journal: the job would fail again


# -- slow: a quick run, in two worker processes, through the command line ---------------------------
@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """(exit status, output folder, stderr) of the quick run with --verbose."""
    out = tmp_path_factory.mktemp("reproduce_quick")
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = main(["reproduce", "--quick", "--out", str(out), "--workers", "2", "--verbose", "--json"])
    return rc, out, err.getvalue()


def _job_lines(lines: list[str], workers: int) -> None:
    """A line before the jobs, then one per finished job, counted ``[k/n]``."""
    n = int(re.fullmatch(rf"reproduce: (\d+) jobs on {workers} worker\(s\)", lines[0]).group(1))
    assert len(lines) == n + 1
    for k, line in enumerate(lines[1:], 1):
        assert re.fullmatch(rf"\[{k}/{n}\] .+ \(\d+\.\d s\)", line), line


@pytest.mark.slow
def test_quick_run_verbose_logs_a_line_per_job(quick_run) -> None:
    _job_lines(quick_run[2].splitlines(), workers=2)


@pytest.mark.slow
def test_quick_run_writes_every_figure_data_file_and_the_report(quick_run) -> None:
    rc, out, _ = quick_run
    assert rc == 0
    for stem in FIGURE_STEMS:
        assert (out / f"{stem}.png").read_bytes()[:8] == PNG_MAGIC
        json.loads((out / f"{stem}.json").read_text())
        with open(out / f"{stem}.csv", newline="") as fh:
            assert len(list(csv.DictReader(fh))) > 0, stem
    for name in OTHER_FILES:
        f = out / name
        assert f.is_file() and f.stat().st_size > 0, name
    assert sorted(FIGURE_FILES.values()) == sorted(f"{s}.png" for s in FIGURE_STEMS)
    report = (out / "report.md").read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report)
    assert sorted(links) == sorted(f"{s}.png" for s in FIGURE_STEMS)  # embedded, relative
    for target in re.findall(r"\]\(([^)]+)\)", report):
        assert (out / target).is_file(), target
    for word in (
        "| # | quantity | paper | ours | difference | check |",
        "## Settings",
        "## Software",
        "casadi",
        "numpy",
        "scipy",
        "matplotlib",
        "elastica_nlp",
        "python",
        "`elastica-nlp reproduce --quick`",
    ):
        assert word in report, word
    assert "wall time" not in report  # the report holds no timings: the same run writes the same bytes


@pytest.mark.slow
def test_quick_run_verdicts(quick_run) -> None:
    rc, out, _ = quick_run
    d = json.loads((out / "report.json").read_text())
    rows = {r["quantity"]: r for r in d["rows"]}
    for q in CHECKED:
        assert rows[q]["ok"] is True, (q, rows[q])
    for q in REPORTED:
        assert rows[q]["ok"] is None, (q, rows[q])
    assert d["all_ok"] is True and d["failed"] == [] and d["checked"] >= len(CHECKED)
    # the four maximal insertions and the Section 6 case, to the paper's printed digits
    for q, paper in (
        ("Delta_l_max^(C), mu_l = 0", 0.165),
        ("Delta_l_max^(C), mu_l = 0.5", 0.174),
        ("Delta_l_max^(T), mu_l = 0", 0.164),
        ("Delta_l_max^(T), mu_l = 0.5", 0.168),
        ("psi = 165 deg, mu_B = 0.3, mu_l = 0.5: Delta_l_max^(C)", 0.159),
    ):
        assert rows[q]["ours_value"] == pytest.approx(paper, abs=5e-4)
    # the table in report.md has the same verdicts
    report = (out / "report.md").read_text()
    for i, r in enumerate(d["rows"], 1):
        line = next(x for x in report.splitlines() if x.startswith(f"| {i} | "))
        assert line.endswith({True: "| ok |", False: "| **FAIL** |", None: "| - |"}[r["ok"]]), line


@pytest.mark.slow
def test_figs_9_11_markers(quick_run) -> None:
    """● at cot(psi/2) to the bisection bracket; ■ confirmed; point contact at protrusion from ●
    to ■ and line contact beyond, in the figure's data."""
    _, out, _ = quick_run
    for stem in ("fig9_span_angle", "fig10_gap_ratio", "fig11_wall_friction"):
        d = json.loads((out / f"{stem}.json").read_text())
        for c in d["curves"]:
            on, ln = c["onset"], c["line_onset"]
            assert on["found"] and on["lo"] < on["cot_psi_2"] < on["hi"] and on["hi"] - on["lo"] <= 1e-7
            assert ln["found"] and ln["confirmed"] and ln["ratio_monotone"]
            assert ln["below"]["contact"] == "point" and ln["above"]["contact"] == "line"
            for p in c["points"]:
                if p["role"] == "case":
                    assert p["contact"] == ("point" if p["mu_clamp"] < ln["mu_clamp"] else "line"), (stem, p)


@pytest.mark.slow
def test_serial_and_parallel_runs_write_the_same_bytes(quick_run, tmp_path) -> None:
    _, parallel, _ = quick_run
    lines: list[str] = []
    run = reproduce(tmp_path, settings=ReproduceSettings.quick(), workers=1, progress=lines.append)
    assert run.ok and run.workers == 1
    _job_lines(lines, workers=1)  # a plain callable gets the same lines as --verbose
    names = sorted(p.name for p in parallel.iterdir())
    assert names == sorted(p.name for p in tmp_path.iterdir())
    differ = [n for n in names if (parallel / n).read_bytes() != (tmp_path / n).read_bytes()]
    assert differ == []
    # the checks can fail: wrong data gives FAIL rows
    study = copy.deepcopy(run.study)
    key = curve_key({"psi_deg": 150.0, "eta": 0.8, "mu_wall": 0.5})  # on all three figures
    study.onsets[key]["threshold"] += 1e-4  # a ● away from cot(psi/2)
    case = next(k for k, r in study.cases.items() if k[:3] == key and r["contact"] == "line")
    study.cases[case]["contact"] = "point"  # point contact beyond ■
    study.cases[case]["dl_max"] = 0.0  # and a Delta_l_max that falls with mu_B
    failed = {r.quantity for r in study_rows(study) if r.ok is False}
    assert {
        "Fig. 9: threshold mu_B (●) = cot(psi/2)",
        "Fig. 10: threshold mu_B (●) independent of eta, = cot(psi/2)",
        "Fig. 11: threshold mu_B (●) independent of mu_l, = cot(psi/2)",
        "Figs 9-11: point contact at protrusion between ● and ■, line contact beyond ■",
        "Section 6: Delta_l_max^(C) grows with mu_B (every curve)",
        "Figs 9-11: Delta_l_max^(C) within [psi(1-eta)/4, psi(1-eta)/2]",
    } <= failed


# -- stopped runs: the job journal (issue 7, item 3; issues 15 and 20) ---------------------------------
def _records(journal) -> int:
    """Complete job lines in a job journal (after its header)."""
    return max(0, journal.read_bytes().count(b"\n") - 1) if journal.exists() else 0


def _gone(pids: list[int], within: float = 10.0) -> bool:
    """Whether every process of ``pids`` has ended within ``within`` seconds."""
    import time

    from processes import alive

    t0 = time.monotonic()
    while any(alive(p) for p in pids):
        if time.monotonic() - t0 > within:
            return False
        time.sleep(0.1)
    return True


@pytest.mark.slow
def test_stopped_reproduce_keeps_its_jobs_and_resumes_to_the_same_files(quick_run, tmp_path) -> None:
    """A real ``reproduce --quick`` with 2 workers, stopped four times and resumed (issue 20, items
    1 and 8): Ctrl-C to the process group, SIGTERM and kill -9 while computing, a torn last line, and
    SIGTERM while writing the files. Each stop ends the run within seconds (not at its end), every
    job finished before the signal stays in the journal (the message counts them), no worker
    outlives the parent or holds the journal or the folder, and the run resumed to the end writes
    the bytes of the uninterrupted run in another folder, none of which names its folder."""
    import signal
    import subprocess

    from processes import children, cli, open_files, stop_run

    from elastica_nlp.paper.reproduce import JOURNAL

    _, want, _ = quick_run
    out = tmp_path / "stopped_and_resumed"
    journal = out / JOURNAL
    base = cli("reproduce", "--quick", "--out", str(out), "--workers", "2")
    cmd = [*base, "-q"]
    seen: dict = {}

    def note_workers(proc) -> None:
        seen["records"] = _records(journal)
        seen["workers"] = kids = children(proc.pid)
        assert len(kids) == 2, kids
        for pid in kids:
            held = open_files(pid)
            assert str(journal) not in held and str(out) not in held, held

    def stop(sig: int, more: int, *, resume: bool, group: bool = False) -> str:
        before = _records(journal)
        rc, err, seconds = stop_run(
            [*cmd, *(["--resume"] if resume else [])],
            lambda: _records(journal) >= before + more,
            sig,
            group=group,
            at_signal=note_workers,
        )
        assert rc == {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGKILL: -signal.SIGKILL}[sig], err
        assert seconds < 15.0, seconds  # stopped, not run to the end
        assert _gone(seen["workers"]), "a worker outlived its parent"
        assert _records(journal) >= seen["records"]  # every job finished before the signal is kept
        return err

    err = stop(signal.SIGINT, 3, resume=False, group=True)  # Ctrl-C at a terminal: to every process
    m = re.fullmatch(r"elastica-nlp: error: interrupted: (\d+) of (\d+) jobs are done and kept in (.+); "
                     r"continue with --resume\n", err)  # fmt: skip
    assert m and int(m[1]) == _records(journal) and m[3] == repr(str(journal)), err
    total = int(m[2])
    again = subprocess.run([*cmd], capture_output=True, text=True)
    assert again.returncode == 2 and "stopped run" in again.stderr

    err = stop(signal.SIGTERM, 3, resume=True)
    assert re.fullmatch(rf"elastica-nlp: error: terminated \(SIGTERM\): {_records(journal)} of {total} jobs "
                        r"are done and kept in .+; continue with --resume\n", err), err  # fmt: skip
    stop(signal.SIGKILL, 3, resume=True)
    kept = _records(journal)
    with open(journal, "ab") as fh:  # a line torn by the kill
        fh.write(b'{"record":"job","key":["case",120.0,0.8,0.5,0.0],"result":{"psi_deg":12')
    rc, err, _ = stop_run(
        [*base, "--resume", "--verbose"], lambda: (out / "fig5_push.png").exists(), signal.SIGTERM
    )
    assert rc == 143 and f"resumed: {kept} of {total} jobs done before" in err, err
    assert err.splitlines()[-1] == (
        f"elastica-nlp: error: terminated (SIGTERM) while writing the files: all {total} jobs are done and "
        f"kept in {str(journal)!r}, but the folder is incomplete (no report.json); --resume writes the "
        "files again without computing"
    )
    assert not (out / "report.json").exists() and _records(journal) == total  # the torn line cut off

    resumed = subprocess.run([*cmd, "--resume"], capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    assert not journal.exists() and (out / "report.json").exists()
    names = sorted(p.name for p in want.iterdir())
    assert names == sorted(p.name for p in out.iterdir())
    assert [n for n in names if (want / n).read_bytes() != (out / n).read_bytes()] == []
    for n in names:  # portable: the files name no folder
        data = (out / n).read_bytes()
        assert str(out).encode() not in data and out.name.encode() not in data, n
    listed = json.loads((out / "report.json").read_text())["files"]
    assert sorted([*listed, "report.json"]) == names


def test_a_second_run_into_the_folder_is_refused_at_once(tmp_path) -> None:
    """Another process holds the folder (here this test): the run is refused before it writes."""
    import subprocess

    from processes import cli

    from elastica_nlp.files.folder_lock import folder_lock

    (tmp_path / "notes.txt").write_text("kept\n")
    with folder_lock(tmp_path):
        r = subprocess.run(
            cli("reproduce", "--quick", "--out", str(tmp_path)), capture_output=True, text=True
        )
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "is in use by another run" in r.stderr and str(tmp_path) in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]
