"""Reliability (issue 4): configuration files, determinism, safe output, failures that keep the path."""

from __future__ import annotations

import json
import math
import os

import pytest

from elastica_nlp import CircularChannel, Friction, Stepper, StepperError, max_insertion
from elastica_nlp.cli.app import main
from elastica_nlp.cli.config import load_config
from elastica_nlp.drivers.paths import displacement_history
from elastica_nlp.files.datafile import DataFileError
from elastica_nlp.files.io import atomic_write_text, write_csv, write_json
from elastica_nlp.studies.sweep import grid_cases, sweep_max_insertion

PSI150 = CircularChannel.from_degrees(150.0, 0.8)
FR = Friction(0.5, 1.0)


# -- configuration files ------------------------------------------------------------------------
def test_config_file_feeds_the_cli(tmp_path, capsys):
    cfg = tmp_path / "run.json"
    cfg.write_text(json.dumps({"psi_deg": 165, "eta": 0.8, "mu_wall": 0.5, "mu_clamp": 0.3}))
    assert main(["max-insertion", "--config", str(cfg), "--json", "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["dl_max"] == pytest.approx(0.159, abs=1e-3)  # Section 6, psi = 165 deg, mu_B = 0.3
    assert out["contact_at_protrusion"] == "point"


def test_command_line_beats_config(tmp_path, capsys):
    cfg = tmp_path / "run.json"
    cfg.write_text(json.dumps({"psi_deg": 120, "mu_clamp": 0.3}))
    assert main(["max-insertion", "--config", str(cfg), "--psi-deg", "150", "--json", "-q"]) == 0
    assert json.loads(capsys.readouterr().out)["dl_max"] is not None  # psi = 150: cot(75) < 0.3


@pytest.mark.parametrize(
    "content, match",
    [
        ('{"eta": 1.5}', "eta must lie in"),
        ('{"etta": 0.5}', "unknown key 'etta'"),
        ('{"eta": "0.5"}', "eta must be a number"),
        ('{"nodes": 2.5}', "nodes must be an integer"),
        ('{"direction": "sideways"}', "direction must be 'push' or 'pull'"),
        ("[1, 2]", "must hold a JSON object"),
        ("{eta: 0.5", "not valid JSON"),
        ('{"amplitude": 0.3}', "does not apply to 'max-insertion'"),
    ],
)
def test_bad_config_is_one_clear_line(tmp_path, capsys, content, match):
    cfg = tmp_path / "run.json"
    cfg.write_text(content)
    assert main(["max-insertion", "--config", str(cfg), "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match in err[0] and "Traceback" not in err[0]


def test_missing_config(tmp_path):
    with pytest.raises(DataFileError, match="absent.json' does not exist"):
        load_config(tmp_path / "absent.json")


# -- determinism -----------------------------------------------------------------------------
@pytest.mark.slow
def test_sweep_serial_and_parallel_bit_identical(tmp_path):
    """The same inputs give the same numbers bit for bit, run twice, serially or in 2 processes;
    and the sweep file is there after the run (saved as it went)."""
    cases = grid_cases(psi_deg=(120.0, 165.0), mu_clamp=(0.3, 1.0))
    a = sweep_max_insertion(cases, workers=1, out=tmp_path / "a.jsonl")
    b = sweep_max_insertion(cases, workers=2, out=tmp_path / "b.jsonl")
    c = sweep_max_insertion(cases, workers=1)
    assert a == b == c
    saved = [json.loads(x) for x in (tmp_path / "b.jsonl").read_text().splitlines()[1:]]
    assert sorted((x["row"] for x in saved), key=lambda r: r["index"]) == json.loads(json.dumps(a))
    # Fig. 9: psi = 120 deg, mu_B = 0.3 has no maximal insertion; psi = 165 deg has 0.159
    by = {(r["psi_deg"], r["mu_clamp"]): r for r in a}
    assert by[(120.0, 0.3)]["dl_max"] is None
    assert by[(165.0, 0.3)]["dl_max"] == pytest.approx(0.159, abs=1e-3)


def test_sweep_rejects_bad_cases():
    with pytest.raises(ValueError, match="eta"):
        sweep_max_insertion(
            [{"psi_deg": 150, "eta": 1.2, "mu_wall": 0.5, "mu_clamp": 1, "direction": "push"}]
        )
    with pytest.raises(ValueError, match=r"cases\[0\]: unknown key\(s\) psi"):
        sweep_max_insertion([{"psi": 150}])  # a key left out takes its default, a misspelt one is refused
    with pytest.raises(ValueError, match="workers"):
        sweep_max_insertion([], workers=0)


# -- safe output --------------------------------------------------------------------------------
def test_atomic_write_keeps_old_file_on_crash(tmp_path, monkeypatch):
    target = tmp_path / "r.json"
    write_json(target, {"old": 1})

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError):
        atomic_write_text(target, "half")
    assert json.loads(target.read_text()) == {"old": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]  # no temporary left behind


def test_no_nan_reaches_result_files(tmp_path):
    write_csv(tmp_path / "r.csv", [{"a": math.nan, "b": 1.5, "c": math.inf}], ["a", "b", "c"])
    assert (tmp_path / "r.csv").read_text().splitlines() == ["a,b,c", ",1.5,"]
    write_json(tmp_path / "r.json", {"a": math.nan, "b": [math.inf, 2.0]})
    assert json.loads((tmp_path / "r.json").read_text()) == {"a": None, "b": [None, 2.0]}


def test_partial_path_saved_as_it_goes(tmp_path):
    seen = []
    displacement_history(PSI150, FR, [0.05, 0.1, 0.12], on_step=lambda p: seen.append(len(p.results)))
    assert seen == sorted(seen) and len(seen) == 3


# -- failures keep what they had -----------------------------------------------------------------
def test_failure_carries_verified_path_and_resumable_state():
    """The user's force cap reached before B slips raises, saying so, with the last verified
    state and the path so far, which resumes."""
    with pytest.raises(StepperError) as exc:
        max_insertion(PSI150, FR, F_limit=1.0)
    e = exc.value
    assert e.kind == "force_limit" and "force cap" in str(e)
    assert e.results and all(r.success for r in e.results)
    assert e.state.result.success
    st = Stepper(PSI150, FR, control="force")
    again = st.resume(json.loads(json.dumps(e.state.to_dict())))
    a, b = again.result.values, e.state.result.values
    assert a.keys() == b.keys()
    assert all(a[k] == b[k] or (math.isnan(a[k]) and math.isnan(b[k])) for k in a)
    out = st.step(again, e.state.input + 0.1)
    assert out.state.result.success


@pytest.mark.parametrize(
    "kwargs, match",
    [({"dF": -0.1}, "dF"), ({"F_limit": float("nan")}, "F_limit"), ({"direction": "sideways"}, "direction")],
)
def test_driver_arguments_validated(kwargs, match):
    with pytest.raises(ValueError, match=match):
        max_insertion(PSI150, FR, **kwargs)


def test_degenerate_clamp_friction_is_a_clear_error():
    """mu_B = cot(psi/2) exactly (psi = 90 deg, mu_B = 1): the free rod sits at the clamp's limit
    at every load, Delta_l_B is undetermined in displacement control."""
    with pytest.raises(ValueError, match="degenerate"):
        Stepper(CircularChannel.from_degrees(90.0, 0.8), Friction(0.5, 1.0), control="displacement")
