"""Each script in scripts/ runs small and writes its figures with CSV and JSON beside them.

The scripts are loaded from their files (they are programs, not a package) and their
``main(argv)`` is called in-process with settings that make them fast; the values they check
against the paper do not depend on those settings (transitions are located exactly).
"""

from __future__ import annotations

import json
import runpy
from pathlib import Path

import pytest

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def script_main(name: str):
    """``main`` of scripts/<name>.py, loaded without running it as __main__."""
    return runpy.run_path(str(SCRIPTS / f"{name}.py"), run_name=f"script_{name}")["main"]


def assert_written(folder: Path, *names: str) -> None:
    for n in names:
        f = folder / n
        assert f.is_file() and f.stat().st_size > 0, f"{f} missing or empty"
        if n.endswith(".png"):
            assert f.read_bytes()[:8] == PNG_MAGIC
        if n.endswith(".json"):
            json.loads(f.read_text())


def test_fig5_fig6(tmp_path, capsys) -> None:
    rc = script_main("fig5_fig6_load_unload")(
        ["--out", str(tmp_path), "--dF", "1.0", "--mu-wall", "0.5", "-q"]
    )
    out = capsys.readouterr().out
    assert rc == 0, out
    assert_written(
        tmp_path, *(f"{s}.{e}" for s in ("fig5_push", "fig6_pull") for e in ("png", "csv", "json"))
    )
    assert_written(tmp_path, "fig5_fig6_table.txt", "fig5_fig6_table.csv", "fig5_fig6_table.json")
    seq = json.loads((tmp_path / "fig5_fig6_table.json").read_text())["sequences"]
    assert (seq["cycle_push_mu0.5"]["loading"], seq["cycle_push_mu0.5"]["unloading"]) == (
        "a-b-c-d",
        "d-e-f-a",
    )
    assert (seq["cycle_pull_mu0.5"]["loading"], seq["cycle_pull_mu0.5"]["unloading"]) == ("i-j-k", "k-l-m-i")
    assert "paper" in out and "ours" in out


@pytest.mark.slow
def test_fig7(tmp_path, capsys) -> None:
    argv = [
        "--out",
        str(tmp_path),
        "--cycles",
        "0.5",
        "--steps-per-quarter",
        "3",
        "--bracket",
        "0.16",
        "0.18",
    ]
    rc = script_main("fig7_sinusoid")([*argv, "--threshold-tol", "0.05", "-q"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert_written(tmp_path, "fig7_sinusoid.png", "fig7_sinusoid.csv", "fig7_sinusoid.json")
    assert_written(tmp_path, "fig7_threshold.json", "fig7_threshold.csv", "fig7_table.json", "fig7_table.txt")
    th = json.loads((tmp_path / "fig7_threshold.json").read_text())
    assert 0.16 <= th["threshold"] <= 0.18
    assert "amplitude below which the output never moves" in out


@pytest.mark.slow
def test_paper_table(tmp_path, capsys) -> None:
    rc = script_main("paper_table")(
        ["--out", str(tmp_path), "--dF", "1.0", "--no-sinusoid", "--no-threshold", "-q"]
    )
    out = capsys.readouterr().out
    assert rc == 0, out
    assert_written(
        tmp_path, "paper_table.txt", "paper_table.csv", "paper_table.json", "fig5_push.png", "fig6_pull.png"
    )
    assert_written(tmp_path, "max_insertion_psi165_muB0.3.json", "max_insertion_psi120_muB0.3.json")
    table = json.loads((tmp_path / "paper_table.json").read_text())
    assert table["all_ok"] is True
    assert "| paper" in out and "| difference" in out


def test_benchmark(tmp_path, capsys) -> None:
    """The benchmark's JSON has the issue's keys, and its NLP and shooting answers agree (exit 0)."""
    rc = script_main("benchmark")(["--quick", "--json", "-q", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert_written(tmp_path, "benchmark.json", "benchmark_steps.csv")
    d = json.loads(out)
    assert d == json.loads((tmp_path / "benchmark.json").read_text())
    steps = d["steps"]
    assert steps["states"] == 40 and steps["nlp_failures"] == 0 and steps["shooting_failures"] == 0
    assert steps["max_abs_dl_A_nlp_minus_shooting"] < 1e-6
    for p in ("none", "point", "line"):
        b = steps["per_pattern"][p]
        assert b["speedup_vs_shooting"] > 0 and b["solve_speedup_vs_shooting"] >= b["speedup_vs_shooting"]
    c = d["cycles"]["fig5_push_mu0.5"]
    assert c["located_events"] == 8 and c["solves_per_accepted_step"] >= 1.0
    assert c["newton_solves"] + c["ipopt_solves"] >= c["solves"]  # a fallback is a second solve
    assert d["peak_memory_mb"] > 0


def test_explore_parameter_space(tmp_path, capsys) -> None:
    """One case (seed 7: psi = 117.5 deg, mu_B = 0.145 below cot(psi/2) = 0.607): three runs,
    counted by outcome, with the maximal-insertion outcome and its reason in every row."""
    main = script_main("explore_parameter_space")
    rc = main(["--cases", "1", "--seed", "7", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert_written(tmp_path, "explore.json")
    d = json.loads((tmp_path / "explore.json").read_text())
    assert d["summary"]["runs"] == 3 and d["summary"]["verified"] == 3
    assert [r["run"] for r in d["rows"]] == ["sinusoid", "push", "pull"]
    for r in d["rows"][1:]:
        assert r["result"] == "slips_at_once" and "cot(psi/2)" in r["reason"]
    assert "3 runs: 3 verified" in out


def test_sweep_benchmark(tmp_path, capsys) -> None:
    """The sweep benchmark runs serially, on a pool and (with Dask) on a cluster; rows agree (exit 0)."""
    rc = script_main("sweep_benchmark")(["--points", "3", "--workers", "2", "--json", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0, out
    d = json.loads(out)
    assert d == json.loads((tmp_path / "sweep_benchmark.json").read_text())
    assert d["cases"] == 3 and sum(d["outcomes"].values()) == 3
    assert all(r["rows_equal_serial"] and r["seconds"] > 0 for r in d["runs"].values())
    assert set(d["runs"]) >= {"serial", "process_pool"}


def test_doc_figures(tmp_path, capsys) -> None:
    """The README's picture, on a coarse grid: the rod as B slips, with the data beside it; the state
    written is at the clamp's friction limit, P_B = mu_B |Q_B|, and slides on the wall at both
    ends of the contact, T = mu_l R (Liu & Chen 2012, eq. 20-21)."""
    rc = script_main("doc_figures")(["--out", str(tmp_path), "--nodes", "8", "-q"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert_written(tmp_path, "rod_max_insertion.png", "rod_max_insertion.csv", "rod_max_insertion.json")
    d = json.loads((tmp_path / "rod_max_insertion.json").read_text())
    s = d["state"]
    assert d["verified"] and d["pattern"].startswith("sliding line contact")
    assert s["P_B"] == pytest.approx(d["case"]["mu_clamp"] * abs(s["Q_B"]), rel=1e-8)
    for end in ("C", "D"):
        assert s[f"T_{end}"] == pytest.approx(d["case"]["mu_wall"] * s[f"R_{end}"], rel=1e-8)
    assert s["s_C"] < s["s_D"] < s["s_B"] and min(d["line_load"]["q"]) > 0
