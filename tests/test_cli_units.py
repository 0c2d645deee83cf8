"""Physical units end to end (issue 10, item 3): SI options in, mm / N / mJ out, checked against
:class:`elastica_nlp.model.units.PhysicalSetup` (itself checked against hand-computed bench values in
tests/test_units.py); inconsistent sets of options are one-line errors."""

from __future__ import annotations

import csv
import json
import runpy
from pathlib import Path

import pytest

from elastica_nlp.cli.app import main
from elastica_nlp.model.units import PAPER_BENCH, SI_QUANTITIES, PhysicalSetup

#: the paper's bench written out in SI (Section 5)
BENCH_SI = ["--r-outer", "0.1", "--r-inner", "0.08", "--youngs-modulus", "205e9", "--width", "0.046",
            "--thickness", "1e-4"]  # fmt: skip
SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def run(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_si_fields_convert_by_the_scales():
    s = PhysicalSetup(r_o=0.02, r_i=0.015, EI=2e-3)
    got = s.si_fields({"dl_max": 0.1, "F_max": 2.0, "energy_dissipated": 0.5, "M_A": -1.0, "outcome": "x",
                       "output_top": None})  # fmt: skip
    assert got == {
        "dl_max_mm": pytest.approx(0.1 * 20.0, rel=1e-15),  # r_o = 20 mm
        "F_max_N": pytest.approx(2.0 * 2e-3 / 0.02**2, rel=1e-15),  # EI / r_o^2 = 5 N
        "energy_dissipated_mJ": pytest.approx(0.5 * 2e-3 / 0.02 * 1e3, rel=1e-15),  # EI / r_o = 0.1 J
        "M_A_Nmm": pytest.approx(-1.0 * 2e-3 / 0.02 * 1e3, rel=1e-15),
        "output_top_mm": None,
    }
    assert s.with_eta(0.5).r_i == pytest.approx(0.01) and s.with_eta(0.5).EI == s.EI
    assert set(SI_QUANTITIES.values()) == {"mm", "N", "mJ", "Nmm"}


def test_si_options_give_the_physical_setup_of_the_bench(capsys):
    argv = ["max-insertion", "--psi-deg", "150", "--json", "-q"]
    rc, out, err = run(capsys, *argv, *BENCH_SI)
    assert rc == 0, err
    d = json.loads(out)
    want = PhysicalSetup.from_rectangular_section(r_o=0.1, r_i=0.08, E=205e9, b=0.046, h=1e-4)
    assert d["physical"] == {**want.to_dict(), "source": "options"}
    assert d["eta"] == 0.8  # 0.08 / 0.1 echoed as written, not 0.7999999999999999
    assert d["dl_max_mm"] == want.length_to_mm(d["dl_max"])
    assert d["F_max_N"] == want.force_to_newton(d["F_max"])
    assert d["dF_N"] == want.force_to_newton(0.1)
    # --bench is the same set-up; --EI instead of the strip section gives the same numbers
    rc, out, _ = run(capsys, *argv, "--bench")
    bench = json.loads(out)
    assert bench["physical"]["source"] == "bench" and bench["dl_max_mm"] == pytest.approx(
        d["dl_max_mm"], rel=1e-12
    )
    rc, out, _ = run(capsys, *argv, "--r-outer", "0.1", "--eta", "0.8", "--EI", repr(PAPER_BENCH.EI))
    assert json.loads(out)["F_max_N"] == pytest.approx(d["F_max_N"], rel=1e-12)


def test_inputs_in_physical_units_are_converted(capsys, tmp_path):
    rc, out, err = run(capsys, "cycle", "--bench", "--dF-N", "0.05", "--json", "-q", "--out", str(tmp_path))
    assert rc == 0, err
    d = json.loads(out)
    assert d["dF"] == PAPER_BENCH.force_from_newton(0.05) and d["dF_N"] == pytest.approx(0.05, rel=1e-15)
    assert d["energy_dissipated_mJ"] == pytest.approx(
        PAPER_BENCH.energy_to_millijoule(d["energy_dissipated"])
    )
    with open(tmp_path / "cycle_push.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:  # the SI columns are the dimensionless ones converted
        assert float(r["F_A_N"]) == PAPER_BENCH.force_to_newton(float(r["F_A"]))
        assert float(r["dl_mm"]) == PAPER_BENCH.length_to_mm(float(r["dl"]))
    rc, out, err = run(capsys, "sinusoid", "--bench", "--amplitude-mm", "30", "--cycles", "0.25",
                       "--steps-per-quarter", "2", "--json", "-q")  # fmt: skip
    assert rc == 0, err
    d = json.loads(out)
    assert d["amplitude"] == pytest.approx(0.3, rel=1e-15) and d["amplitude_mm"] == pytest.approx(30.0)
    assert d["output_top_mm"] == pytest.approx(100.0 * d["output_top"], rel=1e-14)


def test_text_output_names_the_units(capsys):
    rc, out, _ = run(capsys, "max-insertion", "--bench", "-q")
    assert rc == 0
    line = next(x for x in out.splitlines() if x.strip().startswith("in SI"))
    assert "r_o = 100 mm" in line and "dl_max = 17.4 mm" in line and "F_max = 0.2851 N" in line


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--r-inner", "0.08"], "--r-inner needs --r-outer"),
        (["--EI", "1e-3"], "--EI need(s) --r-outer"),
        (["--r-outer", "0.1", "--eta", "0.8"], "SI options need the stiffness"),
        (["--r-outer", "0.1", "--r-inner", "0.08", "--eta", "0.8", "--EI", "1"], "not both"),
        (["--r-outer", "0.1", "--r-inner", "0.12", "--EI", "1"], "r_inner must lie in (0, r_outer)"),
        (["--r-outer", "-0.1", "--r-inner", "0.08", "--EI", "1"], "(option --r-outer)"),
        (["--r-outer", "0.1", "--eta", "0.8", "--EI", "0"], "EI must be > 0 [N m^2], got 0.0 (option --EI)"),
        (["--r-outer", "0.1", "--eta", "0.8", "--EI", "1", "--width", "0.01"], "--EI [N m^2] or as --youngs"),
        (["--r-outer", "0.1", "--eta", "0.8", "--youngs-modulus", "2e11"], "missing --width, --thickness"),
        ([*BENCH_SI[:8], "--thickness", "0.05"], "thickness must be <= width"),
        ([*BENCH_SI[:6], "--width", "0.1", "--thickness", "0.03"], "thickness must be < r_o - r_i"),
        (["--bench", "--r-outer", "0.1"], "give either --bench or your own (--r-outer)"),
        (["--dF-N", "0.05"], "--dF-N needs a physical set-up"),
        (["--bench", "--dF", "0.1", "--dF-N", "0.05"], "give --dF [dimensionless] or --dF-N [N], not both"),
    ],
)
def test_inconsistent_si_options_are_one_line_errors(capsys, argv, match):
    rc, out, err = run(capsys, "cycle", *argv)
    lines = err.strip().splitlines()
    assert rc == 2 and out == "" and len(lines) == 1 and lines[0].startswith("elastica-nlp: error: ")
    assert match in lines[0], lines[0]


def test_si_options_on_channel_files(capsys, tmp_path):
    ellipse = tmp_path / "e.toml"
    ellipse.write_text('kind = "elliptic"\npsi_deg = 150\neta = 0.8\naspect = 1.1\n')
    rc, out, err = run(capsys, "max-insertion", "--channel", str(ellipse), "--r-outer", "0.1", "--EI", "1e-3",
                       "--json", "-q")  # fmt: skip
    assert rc == 0, err
    d = json.loads(out)
    assert d["physical"]["r_inner_m"] == pytest.approx(0.08) and d["dl_max_mm"] == pytest.approx(
        100 * d["dl_max"]
    )
    rc, _, err = run(
        capsys, "max-insertion", "--channel", str(ellipse), "--r-outer", "0.1", "--r-inner", "0.08"
    )
    assert rc == 2 and "the channel file fixes the inner wall" in err
    line = tmp_path / "c.toml"
    line.write_text('kind = "centreline"\nhalf_width = 0.1\n[arc]\npsi_deg = 150\nradius = 0.9\n')
    rc, _, err = run(capsys, "max-insertion", "--channel", str(line), "--r-outer", "0.1", "--EI", "1e-3")
    assert rc == 2 and "SI options need a channel with a radius ratio eta" in err


def test_bench_experiment_script_runs_small_and_checks_itself(tmp_path, capsys):
    main_ = runpy.run_path(str(SCRIPTS / "bench_experiment.py"), run_name="script_bench")["main"]
    rc = main_(["--out", str(tmp_path), "--cycles", "1", "--steps-per-quarter", "3", "-q"])
    out = capsys.readouterr().out
    assert rc == 0, out
    d = json.loads((tmp_path / "bench_experiment.json").read_text())
    assert d["all_ok"] and [c["ok"] for c in d["checks"]] == [True, True]
    assert d["physical"]["EI_N_m2"] == pytest.approx(205e9 * 0.046 * 1e-4**3 / 12, rel=1e-15)
    assert d["amplitude"] == pytest.approx(0.3, rel=1e-15)  # 30 mm on r_o = 100 mm
    top, valley = d["checks"]
    assert top["paper_mm"] == pytest.approx(12.6) and valley["paper_mm"] == pytest.approx(13.2)
    assert abs(top["ours_mm"] - 12.6) <= 0.05 and abs(valley["ours_mm"] - 13.2) <= 0.05
    assert "12.6 mm" in out and "13.2 mm" in out and "ok" in out
    assert (tmp_path / "bench_experiment.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with open(tmp_path / "bench_experiment.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert float(rows[-1]["t"]) == 1.0 and {"dl_A_mm", "dl_B_mm", "F_A_N"} <= set(rows[0])
    assert max(float(r["dl_A_mm"]) for r in rows) == pytest.approx(30.0, rel=1e-14)
