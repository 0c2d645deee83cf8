"""Calibration (elastica_nlp.studies.calibrate, elastica_nlp.studies.measurements, ``elastica-nlp
calibrate``).

The fits use synthetic histories the model itself generates at known (mu_l, mu_B) on the paper's
channel (psi = 150 deg, eta = 0.8), with seeded independent Gaussian noise of a stated size, one input
cycle sampled 3 times per quarter (13 samples): each re-solve of the history takes a few seconds.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from elastica_nlp import (
    PAPER_BENCH,
    CircularChannel,
    Friction,
    Measurements,
    MeasurementsError,
    NonIdentifiableWarning,
    calibrate,
    read_measurements,
    sinusoid_input,
)
from elastica_nlp.cli.app import main
from elastica_nlp.drivers.paths import sinusoid_samples
from elastica_nlp.studies.calibrate import model_history, synthetic_measurements

CH = CircularChannel.from_degrees(150.0, 0.8)
TRUTH = Friction(mu_wall=0.5, mu_clamp=1.0)


def _inside(cal, name: str, truth: float) -> bool:
    lo, hi = cal.ci[name]
    return lo <= truth <= hi


@pytest.mark.slow
def test_synthetic_history_is_fitted_back_within_the_intervals(tmp_path):
    # amplitude 0.3 (Fig. 7): B slips both ways. Noise: 1e-3 r_o on Delta_l_B (0.1 mm on the paper's
    # bench, about 1 % of the output amplitude) and 0.05 EI/r_o^2 on F_A (4 mN on the bench).
    u = sinusoid_input(0.3, 1.0, 3)
    data = synthetic_measurements(
        CH, TRUTH, u, noise={"dl_B": 1e-3, "F_A": 0.05}, seed=1, t=sinusoid_samples(1.0, 3)
    )
    csv = tmp_path / "bench.csv"
    data.to_csv(csv)
    with warnings.catch_warnings():
        warnings.simplefilter("error", NonIdentifiableWarning)
        cal = calibrate(csv, CH, initial=Friction(mu_wall=0.3, mu_clamp=0.7))
    assert cal.identifiable == {"mu_wall": True, "mu_clamp": True} and not cal.warnings
    for name, truth in (("mu_wall", 0.5), ("mu_clamp", 1.0)):
        assert _inside(cal, name, truth), (name, cal.estimate[name], cal.ci[name])
        half = 0.5 * (cal.ci[name][1] - cal.ci[name][0])
        assert 0 < half < 0.05, (name, half)  # the data do pin the parameter down
    # the weights estimated from the residuals are the noise levels, to the scatter of 13 samples
    assert 0.3e-3 < cal.sigma["dl_B"] < 2e-3 and 0.02 < cal.sigma["F_A"] < 0.1
    assert cal.residual_variance == pytest.approx(1.0, abs=0.5)
    files = cal.write(tmp_path / "out")
    summary = json.loads((tmp_path / "out" / "calibration.json").read_text())
    assert summary["estimate"]["mu_clamp"] == cal.estimate["mu_clamp"] and summary["clamp_B_slips"]
    assert (tmp_path / "out" / "calibration.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    header = (tmp_path / "out" / "calibration.csv").read_text().splitlines()[0]
    assert (
        header == "sample,t,dl_A,dl_B_measured,dl_B_fitted,dl_B_residual,F_A_measured,F_A_fitted,F_A_residual"
    )
    assert len(files) == 3


@pytest.mark.slow
def test_stroke_too_short_to_make_b_slip_warns_about_mu_clamp():
    # amplitude 0.15 < Delta_l_max^(C) = 0.174 and ^(T) = 0.168: the output end never moves. The force
    # still says something about mu_l (the rod slides on both walls), nothing about mu_B.
    u = sinusoid_input(0.15, 1.0, 3)
    data = synthetic_measurements(CH, TRUTH, u, noise={"dl_B": 1e-3, "F_A": 0.02}, seed=2)
    with pytest.warns(NonIdentifiableWarning, match="mu_clamp is not identifiable.*never slips"):
        cal = calibrate(data, CH, initial=Friction(0.3, 1.2), sigma={"dl_B": 1e-3, "F_A": 0.02})
    assert cal.identifiable == {"mu_wall": True, "mu_clamp": False}
    assert cal.ci["mu_clamp"] is None and cal.std_error["mu_clamp"] is None
    assert _inside(cal, "mu_wall", 0.5)
    assert cal.singular_values[-1] == 0.0  # mu_B's column of the Jacobian is exactly zero


def test_output_only_short_stroke_warns_about_both():
    # Delta_l_B alone, B never slips: the output stays 0 whatever the friction
    u = sinusoid_input(0.12, 0.5, 2)
    data = Measurements(dl_A=u, dl_B=np.zeros(u.size) + 1e-4 * np.sin(np.arange(u.size)))
    with pytest.warns(NonIdentifiableWarning) as rec:
        cal = calibrate(data, CH)
    text = " ".join(str(w.message) for w in rec)
    assert "mu_wall is not identifiable" in text and "mu_clamp is not identifiable" in text
    assert "Delta_l_B = 0" in text
    assert cal.identifiable == {"mu_wall": False, "mu_clamp": False}


def test_si_forces_fit_ei():
    # the paper's bench: a 3 cm stroke (0.3 r_o), forces in N with 5 mN noise; EI started 20 % low
    u = sinusoid_input(0.3, 0.5, 2) * PAPER_BENCH.r_o
    data = synthetic_measurements(
        CH, TRUTH, u, outputs=("F_A",), noise={"F_A": 5e-3}, seed=3, setup=PAPER_BENCH
    )
    assert data.units == "SI"
    start = type(PAPER_BENCH)(r_o=PAPER_BENCH.r_o, r_i=PAPER_BENCH.r_i, EI=0.8 * PAPER_BENCH.EI)
    cal = calibrate(data, CH, setup=start, initial=TRUTH, fit=("EI",))
    assert _inside(cal, "EI", PAPER_BENCH.EI), (cal.estimate, cal.ci)
    assert cal.std_error["EI"] < 0.02 * PAPER_BENCH.EI
    assert cal.units["EI"] == "N m^2"
    assert cal.histories_solved == 1  # EI only scales the forces: the history is solved once


def test_model_history_maps_every_sample():
    u = np.array([0.0, 0.1, 0.1, 0.2, 0.1, 0.0, 0.0])
    path, idx = model_history(CH, TRUTH, u)
    assert [path.results[i].value for i in idx] == list(u)
    assert idx[1] == idx[2] and idx[5] == idx[6]


# -- the CSV format ---------------------------------------------------------------------------------
def _write(tmp_path, text: str, name: str = "data.csv"):
    f = tmp_path / name
    f.write_text(text, encoding="utf-8")
    return f


def test_csv_round_trip_comments_and_missing_cells(tmp_path):
    f = _write(
        tmp_path,
        "\ufeff# bench run 3\n\nt, dl_A_m ,dl_B_m,F_A_N\n0,0,0,0\n1,0.01,,0.05\n# pause\n2,0.02,0.001,0.07\n",
    )
    m = read_measurements(f)
    assert m.units == "SI" and m.n == 3 and m.outputs == ("dl_B", "F_A")
    assert np.isnan(m.dl_B[1]) and m.F_A[2] == 0.07 and list(m.t) == [0, 1, 2]
    m.to_csv(tmp_path / "again.csv")
    again = read_measurements(tmp_path / "again.csv")
    assert np.array_equal(again.dl_A, m.dl_A) and np.array_equal(again.dl_B, m.dl_B, equal_nan=True)


BAD = {
    "unknown column": ("dl_A,dlB\n0,0\n", "unknown column 'dlB'; the columns are"),
    "both systems": ("dl_A,dl_B_m\n0,0\n", "both unit systems"),
    "no input": ("dl_B,F_A\n0,0\n", "no input column 'dl_A'"),
    "no output": ("t,dl_A\n0,0\n1,0.1\n", "no measured output"),
    "not a number": ("dl_A,dl_B\n0,0\n0.1,abc\n", "line 3, column 'dl_B': 'abc' is not a number"),
    "infinite": ("dl_A,dl_B\n0,0\n0.1,inf\n", "'inf' is not a finite number"),
    "cells": ("dl_A,dl_B\n0,0\n0.1\n", "line 3: 1 cells, the header has 2"),
    "empty input": ("dl_A,dl_B\n0,0\n,0.1\n", "column 'dl_A' is empty"),
    "twice": ("dl_A,dl_B,dl_B\n0,0,0\n", "column 'dl_B' appears twice"),
    "time backwards": ("t,dl_A,dl_B\n0,0,0\n2,0.1,0\n1,0.2,0\n", "t must not decrease"),
    "header only": ("dl_A,dl_B\n", "has a header but no samples"),
    "empty": ("# nothing\n\n", "is empty"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_csv_is_refused_with_a_clear_message(tmp_path, case):
    text, message = BAD[case]
    f = _write(tmp_path, text)
    with pytest.raises(MeasurementsError, match=message.replace("(", r"\(").replace(")", r"\)")) as exc:
        read_measurements(f)
    assert "data.csv" in str(exc.value) or case in ("no output", "time backwards")
    assert isinstance(exc.value, ValueError)


def test_unreadable_files(tmp_path):
    with pytest.raises(MeasurementsError, match="missing.csv' does not exist"):
        read_measurements(tmp_path / "missing.csv")
    f = tmp_path / "binary.csv"
    f.write_bytes(b"\xff\xfe\x00bad")
    with pytest.raises(MeasurementsError, match=r"not UTF-8 text \(byte 0xff at 0\)"):
        read_measurements(f)


def test_arguments_are_checked(tmp_path):
    dimless = Measurements(dl_A=[0.0, 0.1, 0.2], dl_B=[0.0, 0.0, 0.0], F_A=[0.0, 0.1, 0.2])
    si = Measurements(dl_A=[0.0, 0.01, 0.02], dl_B=[0.0, 0.0, 0.0], units="SI")
    with pytest.raises(MeasurementsError, match="SI units"):
        calibrate(si, CH)
    with pytest.raises(ValueError, match="applies to SI data"):
        calibrate(dimless, CH, setup=PAPER_BENCH)
    with pytest.raises(ValueError, match="EI can be fitted only from SI"):
        calibrate(dimless, CH, fit=("mu_wall", "EI"))
    with pytest.raises(ValueError, match="EI can be fitted only when forces"):
        calibrate(si, CH, setup=PAPER_BENCH, fit=("EI",))
    with pytest.raises(ValueError, match="cannot fit 'mu_l'"):
        calibrate(dimless, CH, fit=("mu_l",))
    with pytest.raises(ValueError, match="eta"):
        calibrate(si, CircularChannel.from_degrees(150.0, 0.7), setup=PAPER_BENCH)
    with pytest.raises(ValueError, match="sigma given for 'F_A'"):
        calibrate(si, CH, setup=PAPER_BENCH, sigma={"F_A": 0.1})
    with pytest.raises(TypeError, match="channel"):
        calibrate(dimless, {"psi_deg": 150})


# -- the command ------------------------------------------------------------------------------------
def test_cli_bad_csv_exits_2_with_one_line(tmp_path, capsys):
    f = _write(tmp_path, "dl_A,dlB\n0,0\n")
    assert main(["calibrate", str(f), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("elastica-nlp: error: ") and "unknown column 'dlB'" in err and "\n" not in err


def test_cli_si_data_need_scales(tmp_path, capsys):
    f = _write(tmp_path, "dl_A_m,dl_B_m\n0,0\n0.01,0\n")
    assert main(["calibrate", str(f), "--quiet"]) == 2
    assert "--r-outer" in capsys.readouterr().err
    args = ["calibrate", str(f), "--quiet", "--r-outer", "0.1", "--r-inner", "0.08"]
    assert main(args) == 2
    assert "bending stiffness" in capsys.readouterr().err
    assert main([*args, "--EI", "7.9e-4", "--eta", "0.7"]) == 2
    assert "differs from r_i/r_o" in capsys.readouterr().err


@pytest.mark.parametrize("flags", [["--quiet"], ["--verbose"], []])
def test_cli_writes_results_and_warns(tmp_path, capsys, flags):
    """The warnings in every mode; a line per model evaluation with --verbose only (stderr is no terminal)."""
    u = sinusoid_input(0.12, 0.5, 2)
    Measurements(dl_A=u, dl_B=1e-4 * np.cos(np.arange(u.size))).to_csv(tmp_path / "short.csv")
    out = tmp_path / "res"
    assert main(["calibrate", str(tmp_path / "short.csv"), "--out", str(out), "--json", *flags]) == 0
    captured = capsys.readouterr()
    d = json.loads(captured.out)
    assert d["identifiable"] == {"mu_wall": False, "mu_clamp": False} and not d["clamp_B_slips"]
    assert captured.err.count("elastica-nlp: warning: ") == 2
    log = [line for line in captured.err.splitlines() if line.startswith("calibration: history ")]
    if flags == ["--verbose"]:
        assert log[0] == "calibration: history 1: mu_wall = 0.5, mu_clamp = 1 (ok)"
        assert len(log) == d["histories_solved"]
    else:
        assert log == [] and len(captured.err.splitlines()) == 2
    assert sorted(p.name for p in out.iterdir()) == ["calibration.csv", "calibration.json", "calibration.png"]
    assert math.isfinite(d["rss"])
