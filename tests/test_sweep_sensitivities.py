"""Sensitivities in sweeps (issue 10, item 4): SweepRun(sensitivities=...), the derivative columns.

References: the direct calls of elastica_nlp.studies.sensitivity on the same case (a row must hold their
values exactly: the worker runs the same code on the same path), a serial run (a process pool must
give its rows bit for bit), the maximal insertion's own derivatives for a cycle's loading (the same
located slip of B, reached on another force grid), and the physics of the paper's push case
(psi = 150 deg, eta = 0.8, mu_l = 0.5, mu_B = 1: a stronger clamp holds longer, d(Delta_l_max)/d(mu_B)
> 0).
"""

from __future__ import annotations

import csv
import json

import pytest

import elastica_nlp.studies.sweep as sweep_module
from elastica_nlp import CircularChannel, Friction, load_unload, max_insertion, sinusoid
from elastica_nlp.channels import EllipticChannel
from elastica_nlp.cli.app import main
from elastica_nlp.model.units import PAPER_BENCH
from elastica_nlp.studies.sensitivity import (
    DEFAULT_PARAMETERS,
    SensitivityError,
    load_unload_sensitivities,
    max_insertion_sensitivities,
    sinusoid_sensitivities,
)
from elastica_nlp.studies.sweep import SweepRun, columns, sweep
from elastica_nlp.studies.sweep_file import read_sweep

PAPER = {"psi_deg": 150.0, "eta": 0.8, "mu_wall": 0.5, "mu_clamp": 1.0}
#: the paper's push and pull cases, a slip at once (Section 6: psi = 120 deg, mu_B = 0.3), an ellipse
CASES = [
    PAPER,
    {**PAPER, "direction": "pull"},
    {"psi_deg": 120.0, "mu_clamp": 0.3},
    {"psi_deg": 150.0, "aspect": 1.1},
]
DERIVED = [f"d_dl_max_d_{p}" for p in DEFAULT_PARAMETERS] + [f"d_F_max_d_{p}" for p in DEFAULT_PARAMETERS]
ON = SweepRun(sensitivities=True)


@pytest.fixture(scope="module")
def serial_rows():
    return sweep(CASES, run=ON, workers=1)


def test_columns_with_sensitivities_in_a_fixed_order():
    base = columns("max-insertion")
    on = columns("max-insertion", True)
    assert on == [*base[:-2], *DERIVED, "sensitivity_error", "error_kind", "message"]
    assert columns("cycle", ("mu_clamp", "aspect"))[-7:-2] == [
        "d_dl_max_d_mu_clamp", "d_dl_max_d_aspect", "d_F_max_d_mu_clamp", "d_F_max_d_aspect",
        "sensitivity_error",
    ]  # fmt: skip
    assert columns("sinusoid", ("mu_wall", "psi_deg"))[-7:-2] == [
        "d_output_top_d_mu_wall", "d_output_top_d_psi_deg", "d_output_valley_d_mu_wall",
        "d_output_valley_d_psi_deg", "sensitivity_error",
    ]  # fmt: skip
    assert columns("max-insertion", False) == columns("max-insertion", ()) == base
    assert SweepRun(sensitivities=True).sensitivities == DEFAULT_PARAMETERS
    assert SweepRun(sensitivities=["eta"]).sensitivities == ("eta",) and SweepRun().sensitivities == ()


def test_max_insertion_rows_hold_the_direct_derivatives_exactly(serial_rows):
    for r in serial_rows:
        assert list(r) == columns("max-insertion", True)
        assert r["status"] == "ok" and r["sensitivity_error"] is None
    push, pull, at_once, ellipse = serial_rows
    for row, channel, direction in (
        (push, CircularChannel.from_degrees(150.0, 0.8), "push"),
        (pull, CircularChannel.from_degrees(150.0, 0.8), "pull"),
        (ellipse, EllipticChannel(150.0, 0.8, 1.1), "push"),
    ):
        m = max_insertion(channel, Friction(0.5, 1.0), direction=direction)
        direct = max_insertion_sensitivities(m, DEFAULT_PARAMETERS).columns()
        assert {k: row[k] for k in DERIVED} == direct
        assert row["dl_max"] == m.dl_max
    # no maximal insertion: nothing to differentiate
    assert at_once["outcome"] == "slips_at_once"
    assert all(at_once[k] is None for k in DERIVED) and at_once["sensitivity_error"] is None
    # the paper's push case: a stronger clamp holds longer, a wider gap (smaller eta) lets in more
    assert push["d_dl_max_d_mu_clamp"] > 0 and push["d_F_max_d_mu_clamp"] > 0
    assert push["d_dl_max_d_eta"] < 0


def test_process_pool_gives_the_serial_rows_bit_for_bit(serial_rows):
    assert sweep(CASES, run=ON, workers=2) == serial_rows


def test_cycle_rows_hold_the_loading_part_derivatives():
    run = SweepRun(kind="cycle", dF=0.5, sensitivities=("mu_wall", "mu_clamp", "psi_deg"))
    (row,) = sweep([PAPER], run=run, workers=1)
    ch, fr = CircularChannel.from_degrees(150.0, 0.8), Friction(0.5, 1.0)
    direct = load_unload_sensitivities(load_unload(ch, fr, dF=0.5), run.sensitivities)
    assert {k: row[k] for k in direct.columns()} == direct.columns() and row["dl_max"] == direct.dl_max
    # the loading of a cycle ends at the maximal insertion's located slip of B (other force grid)
    m = max_insertion_sensitivities(max_insertion(ch, fr), run.sensitivities)
    for k, v in m.columns().items():
        assert row[k] == pytest.approx(v, rel=1e-8, abs=1e-12), k
    with pytest.raises(ValueError, match="load-unload cycle"):
        load_unload_sensitivities(max_insertion(ch, fr).path)


def test_sinusoid_rows_hold_the_output_amplitude_derivatives():
    run = SweepRun(kind="sinusoid", cycles=1.0, steps_per_quarter=3, sensitivities=("mu_wall", "mu_clamp"))
    (row,) = sweep([{"amplitude": 0.3}], run=run, workers=1)
    assert list(row) == columns("sinusoid", run.sensitivities)
    p = sinusoid(CircularChannel.from_degrees(150.0, 0.8), Friction(0.5, 1.0), amplitude=0.3, cycles=1.0,
                 steps_per_quarter=3)  # fmt: skip
    direct = sinusoid_sensitivities(p, run.sensitivities).columns()
    assert {k: row[k] for k in direct} == direct
    assert row["d_output_top_d_mu_clamp"] < 0  # the rigid-body phase: top = amplitude - Delta_l_max


def test_failed_case_and_undifferentiable_path_have_no_derivatives(monkeypatch):
    (failed,) = sweep([PAPER], run=SweepRun(F_limit=0.25, sensitivities=True), workers=1)
    assert failed["status"] == "error" and all(failed[k] is None for k in DERIVED)
    assert failed["sensitivity_error"] is None

    def undifferentiable(m, parameters):
        raise SensitivityError("the path changes to displacement control at input 1.5 (a fold)")

    monkeypatch.setattr(sweep_module, "max_insertion_sensitivities", undifferentiable)
    (row,) = sweep([PAPER], run=ON, workers=1)
    assert row["status"] == "ok" and row["dl_max"] == pytest.approx(0.174, abs=5e-4)  # the answer stands
    assert all(row[k] is None for k in DERIVED)
    assert row["sensitivity_error"] == "the path changes to displacement control at input 1.5 (a fold)"


@pytest.mark.parametrize(
    "value, error, match",
    [
        (("mu_l",), ValueError, r"among mu_wall, mu_clamp, psi, psi_deg, eta, aspect, got 'mu_l'"),
        (("eta", "eta"), ValueError, "must not repeat"),
        ("eta", TypeError, "sensitivities must be True, False or a sequence"),
        (1, TypeError, "sensitivities must be True, False or a sequence"),
    ],
)
def test_bad_parameter_names_are_refused(value, error, match):
    with pytest.raises(error, match=match):
        SweepRun(sensitivities=value)


def test_a_parameter_the_channel_lacks_is_refused_before_computing(monkeypatch, tmp_path):
    def boom(task):
        raise AssertionError("a case was computed")

    monkeypatch.setattr(sweep_module, "run_case", boom)
    out = tmp_path / "s.jsonl"
    match = (
        r"cases\[1\] \(circular, psi = 150 deg, eta = 0.8\) has no 'aspect'; it takes mu_wall, mu_clamp, psi,"
    )
    with pytest.raises(ValueError, match=match):
        sweep([{"aspect": 1.1}, PAPER], run=SweepRun(sensitivities=("aspect",)), workers=1, out=out)
    assert not out.exists()


def test_si_columns_of_the_derivatives():
    run = SweepRun(sensitivities=("mu_clamp", "psi"))
    (r,) = sweep([PAPER], run=run, workers=1, units=PAPER_BENCH)
    assert r["d_dl_max_d_mu_clamp_mm"] == pytest.approx(100.0 * r["d_dl_max_d_mu_clamp"], rel=1e-14)
    assert r["d_F_max_d_psi_N"] == pytest.approx(PAPER_BENCH.force_scale * r["d_F_max_d_psi"], rel=1e-14)
    assert list(r)[-4:] == ["d_dl_max_d_mu_clamp_mm", "d_dl_max_d_psi_mm", "d_F_max_d_mu_clamp_N",
                            "d_F_max_d_psi_N"]  # fmt: skip


def test_resume_with_another_sensitivities_setting_is_refused(tmp_path):
    out = tmp_path / "s.jsonl"
    plain = sweep([PAPER], workers=1, out=out)
    assert "sensitivities" not in read_sweep(out)[0]["settings"]["run"]  # older files stay resumable
    with pytest.raises(ValueError, match="other settings"):
        sweep([PAPER], run=ON, workers=1, out=out, resume=True)
    assert sweep([PAPER], workers=1, out=out, resume=True) == plain
    on = sweep([PAPER], run=ON, workers=1, out=out)
    assert read_sweep(out)[0]["settings"]["run"]["sensitivities"] == list(DEFAULT_PARAMETERS)
    with pytest.raises(ValueError, match="other settings"):
        sweep([PAPER], run=SweepRun(sensitivities=("mu_clamp",)), workers=1, out=out, resume=True)
    assert sweep([PAPER], run=ON, workers=1, out=out, resume=True) == on


def test_command_writes_the_derivative_columns(tmp_path, capsys):
    argv = ["sweep", "max-insertion", "--psi-deg", "120", "150", "--mu-clamp", "0.3", "1.0", "--workers", "1"]
    rc = main([*argv, "--sensitivities", "mu_clamp", "psi_deg", "--out", str(tmp_path), "-q"])
    out, err = capsys.readouterr()
    assert rc == 0 and err == "", err
    assert "derivatives [r_o or EI/r_o^2 per unit of the parameter; psi per rad]:" in out
    names = ("mu_clamp", "psi_deg")
    summary = json.loads((tmp_path / "sweep_max_insertion.json").read_text())
    assert summary["columns"] == columns("max-insertion", names)
    with open(tmp_path / "sweep_max_insertion.csv", newline="") as fh:
        reader = csv.DictReader(fh)
        assert reader.fieldnames == columns("max-insertion", names)
        rows = list(reader)
    assert rows[0]["outcome"] == "slips_at_once" and rows[0]["d_dl_max_d_mu_clamp"] == ""
    for csv_row, json_row in zip(rows[1:], summary["rows"][1:], strict=True):
        for k in ("d_dl_max_d_mu_clamp", "d_dl_max_d_psi_deg", "d_F_max_d_mu_clamp", "d_F_max_d_psi_deg"):
            assert float(csv_row[k]) == json_row[k]  # shortest round-trip decimals
    # no NAME: the default parameters; bad names: one line, status 2, before any computation
    assert main([*argv[:4], "--sensitivities", "--json", "--workers", "1", "-q"]) == 0
    assert list(json.loads(capsys.readouterr()[0])["rows"][0]) == columns("max-insertion", True)
    assert main([*argv[:4], "--sensitivities", "mu_l"]) == 2
    err = capsys.readouterr()[1]
    assert err.startswith("elastica-nlp: error: sensitivities must be parameter names among") and (
        err.strip().endswith("got 'mu_l' (option --sensitivities)")
    )
