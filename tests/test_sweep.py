"""Sweeps (issue 10, item 2): cases, rows, executors, the JSON Lines file, resume, the command.

References: the paper's Section 6 (psi = 120 deg, mu_B = 0.3 has no Delta_l_max; psi = 165 deg
has 0.159; the threshold mu_B is cot(psi/2)), a serial run of the same cases (every executor must
give its rows bit for bit), and an uninterrupted run (a killed and resumed one must write the
same files).
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import json
import math
import signal
import subprocess
import sys

import pytest
from processes import cli, lines_in, run_and_stop

from elastica_nlp.cli.app import main
from elastica_nlp.model.units import PAPER_BENCH
from elastica_nlp.studies.sweep import (
    SweepRun,
    columns,
    grid_cases,
    normalise_cases,
    sweep,
    sweep_info,
    zip_cases,
)
from elastica_nlp.studies.sweep_file import SweepFile, read_sweep

#: Fig. 9's quoted cases and the paper's own (mu_l = 0.5, eta = 0.8): slips at once, point, line
FIG9 = [
    {"psi_deg": 120.0, "mu_clamp": 0.3},
    {"psi_deg": 165.0, "mu_clamp": 0.3},
    {"psi_deg": 150.0, "mu_clamp": 1.0},
]


def _plain(v: object) -> bool:
    return v is None or type(v) in (bool, int, float, str)


# -- cases ---------------------------------------------------------------------------------------------
def test_grid_is_the_cartesian_product_in_key_order():
    cases = grid_cases(mu_clamp=(0.3, 1.0), psi_deg=(120, 150, 165))
    assert len(cases) == 6
    # keys in CASE_KEYS order (psi_deg before mu_clamp), the last one varying fastest
    assert [(c["psi_deg"], c["mu_clamp"]) for c in cases[:3]] == [(120, 0.3), (120, 1.0), (150, 0.3)]
    assert grid_cases() == [{}]  # no key: one case, all defaults
    assert grid_cases(eta=None, mu_wall=(0.5,)) == [{"mu_wall": 0.5}]


def test_zip_pairs_lists_and_broadcasts_single_values():
    cases = zip_cases(psi_deg=(120, 150, 165), mu_clamp=(0.3, 0.5, 1.0), eta=(0.7,))
    assert cases == [
        {"psi_deg": 120, "eta": 0.7, "mu_clamp": 0.3},
        {"psi_deg": 150, "eta": 0.7, "mu_clamp": 0.5},
        {"psi_deg": 165, "eta": 0.7, "mu_clamp": 1.0},
    ]
    with pytest.raises(ValueError, match=r"must all have 3 values \(or one\), got psi_deg: 2"):
        zip_cases(psi_deg=(120, 150), mu_clamp=(0.3, 0.5, 1.0))


@pytest.mark.parametrize(
    "call, error, match",
    [
        (lambda: grid_cases(psi_deg=150), TypeError, "psi_deg must be an iterable"),
        (lambda: grid_cases(psi_deg="150"), TypeError, "psi_deg must be an iterable"),
        (lambda: grid_cases(psi=(150,)), TypeError, "unknown case key"),
        (lambda: grid_cases(eta=()), ValueError, "at least one value"),
    ],
)
def test_bad_value_lists(call, error, match):
    with pytest.raises(error, match=match):
        call()


def test_cases_are_made_canonical_with_the_defaults(tmp_path):
    toml = tmp_path / "ellipse.toml"
    toml.write_text('kind = "elliptic"\npsi_deg = 150\neta = 0.8\naspect = 1.1\n')
    canon = normalise_cases(
        [{}, {"psi_deg": 120, "aspect": 0.9}, {"channel": str(toml)}, {"channel": {"kind": "circular",
         "psi_deg": 135, "eta": 0.7}, "direction": "pull"}],
        "max-insertion",
    )  # fmt: skip
    assert canon[0] == {
        "channel": {"kind": "circular", "psi_deg": 150.0, "eta": 0.8},
        "channel_file": None,
        "mu_wall": 0.5,
        "mu_clamp": 1.0,
        "direction": "push",
    }
    assert canon[1]["channel"] == {"kind": "elliptic", "psi_deg": 120.0, "eta": 0.8, "aspect": 0.9}
    assert canon[2]["channel"]["aspect"] == 1.1 and canon[2]["channel_file"] == str(toml)
    assert canon[3]["channel"]["psi_deg"] == 135.0 and canon[3]["direction"] == "pull"
    assert type(canon[1]["channel"]["psi_deg"]) is float  # the int 120 made a float
    assert normalise_cases([{}], "sinusoid")[0]["amplitude"] == 0.3


@pytest.mark.parametrize(
    "case, kind, match",
    [
        ({"eta": 1.2}, "max-insertion", "eta must lie in"),
        ({"psi_deg": 180}, "cycle", "psi_deg must lie in"),
        ({"mu_clamp": -1}, "max-insertion", "mu_clamp"),
        ({"aspect": 9.0}, "max-insertion", "aspect must lie in"),
        ({"direction": "sideways"}, "cycle", r"cases\[0\]: direction must be 'push' or 'pull'"),
        ({"direction": "push"}, "sinusoid", "direction does not apply to a sinusoid sweep"),
        ({"amplitude": 0.3}, "max-insertion", "amplitude does not apply to a max-insertion sweep"),
        ({"amplitude": -0.3}, "sinusoid", "amplitude must be > 0"),
        ({"channel": {"kind": "circular", "psi_deg": 150, "eta": 0.8}, "eta": 0.7}, "cycle", "not both"),
        ({"channel": "absent.toml"}, "cycle", r"cases\[0\]: channel file 'absent.toml' does not exist"),
        ({"psi": 150}, "cycle", r"unknown key\(s\) psi"),
    ],
)
def test_bad_cases_are_refused_before_any_computation(case, kind, match):
    with pytest.raises(ValueError, match=match):
        sweep([case], run=kind, workers=1)


def test_run_options_are_checked():
    with pytest.raises(ValueError, match="run kind must be one of"):
        SweepRun(kind="fig9")
    with pytest.raises(ValueError, match=r"dF must be > 0 \[EI/r_o\^2\]"):
        SweepRun(dF=0.0)
    with pytest.raises(ValueError, match="cycles must be > 0"):
        SweepRun(kind="sinusoid", cycles=0.0)
    with pytest.raises(ValueError, match="give at most one of workers, executor and client"):
        sweep([], workers=2, executor=cf.ThreadPoolExecutor(1))
    with pytest.raises(TypeError, match="client must be a dask.distributed.Client"):
        sweep([], client="tcp://localhost:8786")


# -- rows ----------------------------------------------------------------------------------------------
def test_rows_answer_section_6_with_plain_values():
    rows = sweep(FIG9, workers=1)
    assert [r["index"] for r in rows] == [0, 1, 2]
    for r in rows:
        assert list(r) == columns("max-insertion")
        assert all(_plain(v) for v in r.values()), r
        assert r["status"] == "ok" and r["error_kind"] is None and r["message"] is None
        # the clamp threshold is cot(psi/2) on the circle (Figs 9-11)
        assert r["threshold_mu_clamp"] == pytest.approx(
            1 / math.tan(math.radians(r["psi_deg"]) / 2), rel=1e-12
        )
    json.dumps(rows, allow_nan=False)
    r120, r165, r150 = rows
    assert (r120["outcome"], r120["dl_max"], r120["contact"]) == ("slips_at_once", None, "none")
    assert r165["dl_max"] == pytest.approx(0.159, abs=5e-4) and r165["contact"] == "point"
    assert r150["dl_max"] == pytest.approx(0.174, abs=5e-4) and r150["contact"] == "line"


def test_a_failed_case_is_a_row_that_says_why():
    rows = sweep([{"psi_deg": 150.0}], run=SweepRun(F_limit=0.25), workers=1)
    (r,) = rows
    assert r["status"] == "error" and r["error_kind"] == "force_limit"
    assert "F_limit = 0.25" in r["message"] and r["dl_max"] is None and r["outcome"] is None


def test_units_add_si_columns_from_r_o_and_EI():
    (r,) = sweep([{"psi_deg": 150.0}], workers=1, units=PAPER_BENCH)
    assert r["dl_max_mm"] == pytest.approx(100.0 * r["dl_max"], rel=1e-14)  # r_o = 100 mm
    assert r["F_max_N"] == pytest.approx(PAPER_BENCH.force_scale * r["F_max"], rel=1e-14)
    assert list(r)[: len(columns("max-insertion"))] == columns("max-insertion")


# -- executors -----------------------------------------------------------------------------------------
CASES = [
    *FIG9,
    {"psi_deg": 150.0, "aspect": 1.1, "mu_clamp": 1.0},
    {"channel": {"kind": "circular", "psi_deg": 135.0, "eta": 0.7}, "mu_wall": 0.0, "direction": "pull"},
]


@pytest.fixture(scope="module")
def serial_rows():
    return sweep(CASES, workers=1)


@pytest.mark.slow
def test_process_pool_and_threads_give_the_serial_rows_bit_for_bit(serial_rows, tmp_path):
    assert sweep(CASES, workers=2) == serial_rows
    with cf.ProcessPoolExecutor(2) as pool:
        assert sweep(CASES, executor=pool, out=tmp_path / "pool.jsonl") == serial_rows
        assert pool.submit(sum, [1, 2]).result() == 3  # the caller's executor is not shut down
    # threads of one process share the solvers: the cases take turns, and still agree
    with cf.ThreadPoolExecutor(2) as threads:
        assert sweep(CASES, executor=threads) == serial_rows
    header, rows = read_sweep(tmp_path / "pool.jsonl")
    assert sorted(r["index"] for r in rows) == list(range(len(CASES)))
    assert [r["row"] for r in sorted(rows, key=lambda r: r["index"])] == serial_rows


@pytest.mark.slow
def test_dask_local_cluster_gives_the_serial_rows_bit_for_bit(serial_rows):
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        assert sweep(CASES, client=client) == serial_rows


def test_sinusoid_rows_serial_equal_pool():
    cases = grid_cases(amplitude=(0.2, 0.3))
    run = SweepRun(kind="sinusoid", cycles=1.0, steps_per_quarter=3)
    a = sweep(cases, run=run, workers=1)
    assert sweep(cases, run=run, workers=2) == a
    assert list(a[0]) == columns("sinusoid")
    # Fig. 7: amplitude 0.3 gives the output amplitudes 0.126 (top) and 0.132 (valley)
    assert a[1]["output_top"] == pytest.approx(0.126, abs=5e-4)
    assert a[1]["output_valley"] == pytest.approx(0.132, abs=5e-4)
    assert a[0]["output_top"] < a[1]["output_top"]


# -- the file ------------------------------------------------------------------------------------------
def test_every_row_is_on_disk_and_a_torn_line_is_recomputed(serial_rows, tmp_path):
    out = tmp_path / "s.jsonl"
    assert sweep(CASES, workers=1, out=out) == serial_rows
    whole = out.read_bytes()
    lines = whole.splitlines(keepends=True)
    assert len(lines) == 1 + len(CASES) and sweep_info(out) == {"cases": 5, "rows": 5, "complete": True}
    # a stop after two rows, in the middle of writing the third
    out.write_bytes(b"".join(lines[:3]) + lines[3][:40])
    assert sweep_info(out) == {"cases": 5, "rows": 2, "complete": False}
    seen: list[str] = []
    assert sweep(CASES, workers=1, out=out, resume=True, progress=seen.append) == serial_rows
    assert seen[0] == f"resuming {out}: 2 of 5 cases on disk" and len(seen) == 1 + 3
    assert out.read_bytes() == whole  # the same bytes as the uninterrupted run


def test_resume_with_other_cases_keeps_the_rows_that_still_belong(serial_rows, tmp_path):
    out = tmp_path / "s.jsonl"
    sweep(CASES[:3], workers=1, out=out)
    seen: list[str] = []
    rows = sweep(CASES[1:], workers=1, out=out, resume=True, progress=seen.append)
    assert seen[0].startswith(f"resuming {out}: 2 of 4") and len(seen) == 1 + 2
    assert [{**r, "index": r["index"] + 1} for r in rows] == serial_rows[1:]
    header, lines = read_sweep(out)
    assert len(header["cases"]) == 4 and [x["index"] for x in lines] == [0, 1, 2, 3]


def test_resume_refuses_another_run_and_a_damaged_file(tmp_path):
    out = tmp_path / "s.jsonl"
    sweep(FIG9[:1], workers=1, out=out)
    with pytest.raises(ValueError, match="other settings"):
        sweep(FIG9[:1], run=SweepRun(dF=0.2), workers=1, out=out, resume=True)
    lines = out.read_text().splitlines(keepends=True)
    out.write_text(lines[0] + "{not json}\n" + lines[1])
    with pytest.raises(ValueError, match=r"s\.jsonl', line 2: not valid JSON"):
        sweep(FIG9[:1], workers=1, out=out, resume=True)
    out.write_text('{"a": 1}\n')
    with pytest.raises(ValueError, match="not an elastica_nlp sweep file"):
        sweep(FIG9[:1], workers=1, out=out, resume=True)
    assert sweep_info(out) is None
    with pytest.raises(ValueError, match="resume=True needs out"):
        sweep(FIG9[:1], resume=True)


def test_two_sweeps_cannot_write_one_folder(tmp_path):
    """The sweep file's writer holds its folder (tests/test_integrity.py races two real processes)."""
    out = tmp_path / "s.jsonl"
    with SweepFile(out, {}, [{"a": 1}], resume=False):
        other = subprocess.run(
            [sys.executable, "-c", SECOND_SWEEP_FILE, str(out)], capture_output=True, text=True, timeout=120
        )
        assert other.returncode == 3, other.stderr
        assert "sweep folder" in other.stdout and "in use by another run" in other.stdout
    SweepFile(out, {}, [{"a": 1}], resume=True).close()  # free again once closed


#: a second process opening the sweep file above (exit status 3: refused)
SECOND_SWEEP_FILE = """
import sys
from elastica_nlp.files.folder_lock import FolderInUseError
from elastica_nlp.studies.sweep_file import SweepFile
try:
    SweepFile(sys.argv[1], {}, [{"a": 1}], resume=True)
except FolderInUseError as exc:
    print(exc)
    sys.exit(3)
"""


# -- the command -----------------------------------------------------------------------------------------
def run(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_command_writes_jsonl_csv_json_in_case_order(tmp_path, capsys):
    argv = ["sweep", "max-insertion", "--psi-deg", "120", "165", "--mu-clamp", "0.3", "--workers", "1"]
    rc, out, err = run(capsys, *argv, "--out", str(tmp_path), "-q")
    assert rc == 0 and err == ""
    assert out.startswith("sweep max-insertion: 2 cases on 1 process(es)")
    assert "slips_at_once" in out and "0.159" in out
    summary = json.loads((tmp_path / "sweep_max_insertion.json").read_text())
    assert summary["cases"] == 2 and summary["errors"] == 0 and summary["columns"] == columns("max-insertion")
    with open(tmp_path / "sweep_max_insertion.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["psi_deg"] for r in rows] == ["120.0", "165.0"] and rows[0]["dl_max"] == ""
    assert float(rows[1]["dl_max"]) == summary["rows"][1]["dl_max"]  # shortest round-trip decimals
    assert sweep_info(tmp_path / "sweep_max_insertion.jsonl")["complete"]
    rc, out, _ = run(capsys, *argv, "--json", "-q")
    assert rc == 0 and json.loads(out)["rows"] == summary["rows"]


def test_command_in_si_units(tmp_path, capsys):
    rc, out, err = run(
        capsys, "sweep", "max-insertion", "--psi-deg", "165", "--mu-clamp", "0.3", "--r-outer", "0.1",
        "--r-inner", "0.08", "0.07", "--EI", "7.858e-4", "--workers", "1", "--json", "-q",
    )  # fmt: skip
    assert rc == 0, err
    d = json.loads(out)
    assert [r["eta"] for r in d["rows"]] == [0.8, 0.7]  # eta = r_i / r_o, one case per inner radius
    assert d["physical"]["EI_N_m2"] == 7.858e-4
    for r in d["rows"]:
        assert r["dl_max_mm"] == pytest.approx(100.0 * r["dl_max"], rel=1e-14)
        assert r["F_max_N"] == pytest.approx(7.858e-4 / 0.1**2 * r["F_max"], rel=1e-14)


@pytest.mark.parametrize(
    "argv, match",
    [
        (["max-insertion", "--amplitude", "0.3"], "amplitude does not apply to a max-insertion sweep"),
        (["sinusoid", "--direction", "pull"], "direction does not apply to a sinusoid sweep"),
        (
            ["max-insertion", "--zip", "--psi-deg", "120", "150", "--eta", "0.6", "0.7", "0.8"],
            "must all have 3",
        ),
        (["max-insertion", "--eta", "0.8", "1.5"], "eta must lie in (0, 1)"),
        (["max-insertion", "--resume"], "--resume needs --out"),
        (
            ["max-insertion", "--workers", "0"],
            "workers must be an integer >= 1 [count], got 0 (option --workers)",
        ),
        (["max-insertion", "--dask", "local", "--workers", "0"], "(option --workers)"),
        (
            ["max-insertion", "--dask", "tcp://127.0.0.1:9", "--workers", "2"],
            "the cluster has its own workers",
        ),
        (["sinusoid", "--amplitude-mm", "30"], "--amplitude-mm needs a physical set-up"),
        (["max-insertion", "--bench", "--eta", "0.7"], "--bench needs the paper's eta = 0.8"),
        (["max-insertion", "--psi"], "unrecognized arguments"),
        (["max-insertion", "--cases", "absent.json"], "cases file 'absent.json' does not exist"),
    ],
)
def test_command_bad_input_is_one_line_and_status_2(capsys, argv, match):
    rc, out, err = run(capsys, "sweep", *argv)
    lines = err.strip().splitlines()
    assert rc == 2 and out == "" and len(lines) == 1 and lines[0].startswith("elastica-nlp: error: "), err
    assert match in lines[0], lines[0]


def test_command_cases_file(tmp_path, capsys):
    (tmp_path / "c.toml").write_text('kind = "circular"\npsi_deg = 165\neta = 0.8\n')
    (tmp_path / "cases.json").write_text(
        json.dumps([{"channel": "c.toml", "mu_clamp": 0.3}, {"psi_deg": 120}])
    )
    rc, out, err = run(capsys, "sweep", "max-insertion", "--cases", str(tmp_path / "cases.json"), "--json",
                       "--workers", "1", "-q")  # fmt: skip
    assert rc == 0, err
    a, b = json.loads(out)["rows"]
    assert a["channel_file"] == str(tmp_path / "c.toml") and a["dl_max"] == pytest.approx(0.159, abs=5e-4)
    assert b["psi_deg"] == 120.0 and b["mu_clamp"] == 1.0
    rc, _, err = run(
        capsys, "sweep", "max-insertion", "--cases", str(tmp_path / "cases.json"), "--eta", "0.7"
    )
    assert rc == 2 and "either with --cases" in err


def test_command_failed_case_exits_1_with_the_files_written(tmp_path, capsys):
    rc, out, err = run(capsys, "sweep", "max-insertion", "--psi-deg", "150", "--F-limit", "0.25",
                       "--workers", "1", "--out", str(tmp_path))  # fmt: skip
    assert rc == 1 and "1 without an answer" in out
    assert (
        err.strip()
        .splitlines()[-1]
        .startswith("elastica-nlp: 1 of 1 cases have no answer (first: case 0, force_limit")
    )
    assert json.loads((tmp_path / "sweep_max_insertion.json").read_text())["errors"] == 1


@pytest.mark.slow
def test_command_on_a_dask_local_cluster(tmp_path, capsys):
    pytest.importorskip("distributed")
    argv = ["sweep", "max-insertion", "--psi-deg", "120", "165", "--mu-clamp", "0.3", "-q", "--json"]
    rc, out, err = run(capsys, *argv, "--dask", "local", "--workers", "2")
    assert rc == 0, err
    rc, ref, _ = run(capsys, *argv, "--workers", "1")
    assert json.loads(out)["rows"] == json.loads(ref)["rows"]


# -- a real process, killed ------------------------------------------------------------------------------
KILL_ARGV = [
    "sweep",
    "max-insertion",
    "--psi-deg",
    "120",
    "135",
    "150",
    "165",
    "--mu-clamp",
    "0.3",
    "0.6",
    "1.0",
]


@pytest.mark.slow
@pytest.mark.parametrize("workers", ["1", "2"])
def test_killed_sweep_resumes_and_loses_nothing(tmp_path, workers):
    ref_dir, out = tmp_path / "ref", tmp_path / "out"
    done = subprocess.run(cli(*KILL_ARGV, "--workers", "1", "--out", str(ref_dir), "-q"), capture_output=True)
    assert done.returncode == 0, done.stderr
    jsonl = out / "sweep_max_insertion.jsonl"
    rc, _ = run_and_stop(
        cli(*KILL_ARGV, "--workers", workers, "--out", str(out), "-q"),
        lines_in(jsonl, 1 + 3),  # the header and 3 rows
        signal.SIGKILL,
    )
    assert rc == -signal.SIGKILL
    info = sweep_info(jsonl)
    assert info is not None and 3 <= info["rows"] < 12 and not info["complete"]
    before = {x["index"]: x["row"] for x in read_sweep(jsonl)[1]}
    again = subprocess.run(cli(*KILL_ARGV, "--out", str(out), "-q"), capture_output=True, text=True)
    assert again.returncode == 2 and "unfinished sweep" in again.stderr and "--resume" in again.stderr
    resumed = subprocess.run(cli(*KILL_ARGV, "--workers", workers, "--out", str(out), "--resume"),
                             capture_output=True, text=True)  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming {jsonl}: {info['rows']} of 12 cases on disk" in resumed.stderr
    after = {x["index"]: x["row"] for x in read_sweep(jsonl)[1]}
    assert {i: after[i] for i in before} == before  # nothing on disk was lost or recomputed differently
    ref = ref_dir / "sweep_max_insertion"
    got = out / "sweep_max_insertion"
    for ext in (".csv", ".json"):  # the results in case order: the uninterrupted run's bytes
        assert got.with_suffix(ext).read_bytes() == ref.with_suffix(ext).read_bytes(), ext
    ref_lines = ref.with_suffix(".jsonl").read_bytes().splitlines()
    got_lines = got.with_suffix(".jsonl").read_bytes().splitlines()
    assert got_lines[0] == ref_lines[0] and sorted(got_lines[1:]) == sorted(ref_lines[1:])
    if workers == "1":  # serially the rows are written in case order: the same file, byte for byte
        assert got_lines == ref_lines
