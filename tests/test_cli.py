"""The command-line interface, run in-process through ``elastica_nlp.cli.app.main``.

Reference values are the paper's (Liu & Chen 2012, Sections 4 and 6), printed to three
decimals: Delta_l_max^(C) = 0.174 for mu_l = 0.5 (Fig. 5), no Delta_l_max for psi = 120 deg
and mu_B = 0.3 (Section 6), Fig. 7 output amplitudes 0.126 (top) and 0.132 (valley).
"""

from __future__ import annotations

import csv
import json

import pytest

from elastica_nlp.cli.app import main
from elastica_nlp.drivers.paths import ROW_COLUMNS

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_max_insertion_push_json(capsys) -> None:
    rc, out, err = run(
        capsys,
        "max-insertion", "--psi-deg", "150", "--eta", "0.8", "--mu-wall", "0.5", "--mu-clamp", "1.0",
        "--direction", "push", "--json", "--quiet",
    )  # fmt: skip
    assert (rc, err) == (0, "")
    d = json.loads(out)  # exactly one JSON object on stdout
    assert d["dl_max"] == pytest.approx(0.174, abs=1e-3)  # paper, Fig. 5, three decimals
    assert d["contact_at_protrusion"] == "line"
    assert d["F_max"] > 0
    assert [e["letter"] for e in d["events"] if e["letter"]] == ["a", "b", "c", "d"]


def test_max_insertion_does_not_exist(capsys) -> None:
    """psi = 120 deg, mu_B = 0.3 < cot(60 deg): B slips at once (Section 6)."""
    rc, out, err = run(capsys, "max-insertion", "--psi-deg", "120", "--mu-clamp", "0.3", "--json", "-q")
    assert rc == 0
    d = json.loads(out)
    assert d["dl_max"] is None
    assert d["contact_at_protrusion"] == "none"


def test_max_insertion_text_and_bench(capsys) -> None:
    rc, out, err = run(capsys, "max-insertion", "--psi-deg", "120", "--mu-clamp", "0.3", "--bench", "-q")
    assert rc == 0
    assert "does not exist" in out


@pytest.mark.parametrize(
    ("argv", "names"),
    [
        (["max-insertion", "--eta", "1.5"], ["eta", "--eta", "1.5"]),
        (["max-insertion", "--mu-wall", "-1"], ["mu_wall", "--mu-wall"]),
        (["max-insertion", "--psi-deg", "nan"], ["psi_deg", "--psi-deg", "nan"]),
        (["max-insertion", "--nodes", "1"], ["nodes", "--nodes"]),
        (["max-insertion", "--eta", "abc"], ["--eta", "abc"]),
        (["max-insertion", "--direction", "sideways"], ["--direction"]),
        (["cycle", "--dF", "0"], ["dF", "--dF"]),
        (["cycle", "--mu-clamp", "inf"], ["mu_clamp"]),
        (["sinusoid", "--amplitude", "-0.3"], ["amplitude", "--amplitude"]),
        (["sinusoid", "--cycles", "0"], ["cycles"]),
        (["paper", "--dF", "-1"], ["dF"]),
        (["max-insertion", "--bench", "--eta", "0.7"], ["eta", "bench"]),
        ([], ["COMMAND"]),
    ],
)
def test_bad_input_one_line(capsys, argv, names) -> None:
    rc, out, err = run(capsys, *argv)
    assert rc == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("elastica-nlp: error: ")
    for n in names:
        assert n in lines[0]
    assert "Traceback" not in err


def test_value_error_message_is_the_input_objects(capsys) -> None:
    """The CLI passes on the validation message of CircularChannel, only adding the option."""
    with pytest.raises(ValueError) as exc:
        from elastica_nlp import CircularChannel

        CircularChannel.from_degrees(150.0, 1.5)
    rc, _, err = run(capsys, "max-insertion", "--eta", "1.5")
    assert str(exc.value) in err


def test_stepper_error_one_line_and_progress(capsys) -> None:
    """B still holds at the user's force cap: a StepperError, reported in one line, exit status 1;
    with --verbose the load steps are reported on stderr first (a line each), without it (stderr
    is no terminal here, so no bar) and with --quiet only the error."""
    rc, out, err = run(capsys, "max-insertion", "--F-limit", "0.25", "--dF", "0.1", "--verbose")
    assert rc == 1
    assert out == ""
    lines = err.strip().splitlines()
    assert lines[-1].startswith(
        "elastica-nlp: error: maximal insertion: the force cap |F_A| = F_limit = 0.25"
    )
    assert sum(line.startswith("F_A = ") for line in lines[:-1]) >= 2
    assert "Traceback" not in err
    for quiet in ([], ["--quiet"]):
        rc, out, err = run(capsys, "max-insertion", "--F-limit", "0.25", *quiet)
        assert rc == 1 and len(err.strip().splitlines()) == 1, err


def test_help_and_version(capsys) -> None:
    assert main(["--help"]) == 0
    assert "max-insertion" in capsys.readouterr().out
    assert main(["--version"]) == 0
    assert "elastica-nlp" in capsys.readouterr().out


def test_cycle_writes_csv_json_png(capsys, tmp_path) -> None:
    # dF only sets the force grid; B's slip point (Delta_l_max) is located exactly
    rc, out, err = run(capsys, "cycle", "--direction", "push", "--dF", "0.5", "--out", str(tmp_path), "-q")
    assert rc == 0, err
    for ext in ("csv", "json", "png"):
        assert (tmp_path / f"cycle_push.{ext}").stat().st_size > 0
    assert (tmp_path / "cycle_push.png").read_bytes()[:8] == PNG_MAGIC
    with open(tmp_path / "cycle_push.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ROW_COLUMNS
    d = json.loads((tmp_path / "cycle_push.json").read_text())
    assert d["dl_max"] == pytest.approx(0.174, abs=1e-3)
    assert d["contact_at_protrusion"] == "line"
    assert d["energy_dissipated"] > 0  # hysteresis with wall friction (Fig. 5)
    assert [e["kind"] for e in d["events"]][0] == "contact_outer"
    assert "dl_max" in out and "energy dissipated" in out and "max_force" in out


@pytest.mark.slow
def test_sinusoid_fig7(capsys, tmp_path) -> None:
    rc, out, err = run(
        capsys, "sinusoid", "--amplitude", "0.3", "--cycles", "2", "--json", "--out", str(tmp_path), "-q"
    )
    assert rc == 0, err
    d = json.loads(out)
    assert d["output_top"] == pytest.approx(0.126, abs=2e-3)  # paper, Fig. 7
    assert d["output_valley"] == pytest.approx(0.132, abs=2e-3)
    assert len(d["lost_motion"]) == 4  # four reversals R1..R4
    assert {p["phase"] for p in d["phases"]} == {"ST", "RB"}
    for ext in ("csv", "json", "png"):
        assert (tmp_path / f"sinusoid.{ext}").stat().st_size > 0
    with open(tmp_path / "sinusoid.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert float(rows[-1]["t"]) == pytest.approx(2.0)
    assert json.loads((tmp_path / "sinusoid.json").read_text())["output_top"] == d["output_top"]


# -- issue 7, item 5: options that mean what they say ------------------------------------------
def _no_computation(monkeypatch):
    """Make any computation fail loudly: input problems must be found before it starts."""
    import elastica_nlp.cli.app as cli
    import elastica_nlp.cli.commands as commands

    def boom(*a, **k):
        raise AssertionError("the computation started")

    for name in ("max_insertion", "load_unload", "sinusoid"):
        monkeypatch.setattr(commands, name, boom)
    monkeypatch.setattr(cli, "run_paper", boom)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["max-insertion", "--psi", "160"], "unrecognized arguments: --psi 160"),
        (["max-insertion", "--mu-w", "0.1"], "unrecognized arguments: --mu-w"),
        (["cycle", "--dir", "pull"], "unrecognized arguments: --dir"),
        (["sinusoid", "--amp", "0.2"], "unrecognized arguments: --amp"),
        (["paper", "--no-sin"], "unrecognized arguments: --no-sin"),
    ],
)
def test_abbreviated_options_are_errors(capsys, monkeypatch, argv, needle):
    """With abbreviations '--psi 160' was taken for --psi-deg and then silently overridden by
    --config; now it is an error."""
    _no_computation(monkeypatch)
    rc, out, err = run(capsys, *argv)
    assert rc == 2 and needle in err and len(err.strip().splitlines()) == 1


def test_abbreviation_with_config_is_an_error(tmp_path, capsys, monkeypatch):
    _no_computation(monkeypatch)
    cfg = tmp_path / "run.json"
    cfg.write_text(json.dumps({"psi_deg": 120}))
    rc, _, err = run(capsys, "max-insertion", "--config", str(cfg), "--psi", "160")
    assert rc == 2 and "--psi 160" in err


def test_scripts_refuse_abbreviations(capsys):
    import runpy
    from pathlib import Path

    main_ = runpy.run_path(str(Path(__file__).parents[1] / "scripts" / "fig9_11_parameter_study.py"),
                           run_name="x")["main"]  # fmt: skip
    with pytest.raises(SystemExit) as exc:
        main_(["--work", "1"])
    assert exc.value.code == 2 and "--work" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--nodes", "100000"], "nodes must be an integer in [2, 512] [count], got 100000"),
        (["--nodes", "100000000000000000000"], "nodes must be an integer in [2, 512]"),
        (["--nodes", "1e20"], "invalid int value: '1e20'"),
        (["--substeps", "65"], "substeps must be an integer in [1, 32]"),
        (["--substeps", "0"], "substeps must be an integer in [1, 32]"),
    ],
)
def test_grid_is_bounded_with_a_clear_message(capsys, monkeypatch, argv, needle):
    _no_computation(monkeypatch)
    rc, _, err = run(capsys, "max-insertion", *argv)
    assert rc == 2 and needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


@pytest.mark.parametrize("psi", ["180", "300", "359"])
def test_span_angle_of_180_deg_or_more_is_refused_with_the_reason(capsys, monkeypatch, psi):
    _no_computation(monkeypatch)
    rc, _, err = run(capsys, "max-insertion", "--psi-deg", psi)
    assert rc == 2
    assert (
        "psi_deg must lie in (0, 180) [deg]" in err and "perpendicular" in err and "(option --psi-deg)" in err
    )


def test_span_angle_range_in_the_library():
    import math

    from elastica_nlp import CircularChannel

    for bad in (math.pi, 4.0):
        with pytest.raises(ValueError, match=r"psi must lie in \(0, 3\.14159\) \[rad\].*180 deg"):
            CircularChannel(psi=bad, eta=0.8)
    assert CircularChannel.from_degrees(179.9, 0.8).psi < math.pi


def test_span_angle_echoed_as_given(capsys):
    """120 deg is written as 120, not as degrees(radians(120)) = 119.99999999999999."""
    rc, out, _ = run(capsys, "max-insertion", "--psi-deg", "120", "--mu-clamp", "0.3", "--json", "-q")
    assert rc == 0
    assert '"psi_deg": 120.0' in out and json.loads(out)["psi_deg"] == 120.0


def test_sinusoid_samples_include_every_reversal_and_the_end():
    import numpy as np

    from elastica_nlp.drivers.paths import sinusoid_input, sinusoid_samples

    t = sinusoid_samples(1.1, 12)
    assert {0.25, 0.75} <= set(t.tolist()) and t[-1] == 1.1 and np.all(np.diff(t) > 0)
    assert np.max(np.diff(t)) <= 1 / 48 + 1e-15  # never coarser than the requested sampling
    x = sinusoid_input(0.3, 1.1, 12)
    assert x[t.tolist().index(0.25)] == 0.3 and x[t.tolist().index(0.75)] == -0.3
    assert x[-1] == pytest.approx(0.3 * np.sin(2 * np.pi * 1.1), abs=1e-15)
    short = sinusoid_samples(0.01, 12)
    assert short.tolist() == [0.0, 0.01]  # the end point is a sample, however short the run
    assert len(sinusoid_samples(2.0, 12)) == 97  # the paper's 2 cycles: 48 per period, as before


def test_sinusoid_short_run_computes_its_end_point(capsys, tmp_path):
    """--cycles 0.01 used to compute only the start (t = 0) and exit 0."""
    rc, out, err = run(capsys, "sinusoid", "--cycles", "0.01", "--json", "--out", str(tmp_path), "-q")
    assert rc == 0, err
    with open(tmp_path / "sinusoid.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 and float(rows[-1]["t"]) == 0.01
    assert float(rows[-1]["dl_A"]) == pytest.approx(
        0.3 * __import__("math").sin(2 * __import__("math").pi * 0.01)
    )


def test_sinusoid_reversal_inside_a_fractional_cycle(capsys):
    rc, out, err = run(capsys, "sinusoid", "--cycles", "0.3", "--steps-per-quarter", "2", "--json", "-q")
    assert rc == 0, err
    d = json.loads(out)
    # the reversal at t = 1/4 is a sample (it was skipped: samples t = 0, 0.15, 0.3)
    assert [lm["reversal_input"] for lm in d["lost_motion"]] == [0.3]
    assert d["phases"][-1]["end"] == pytest.approx(0.3, abs=1e-12)  # t recovered by arcsin


@pytest.mark.parametrize("what", ["file", "under_file", "empty"])
def test_out_problems_are_found_before_the_computation(tmp_path, capsys, monkeypatch, what):
    _no_computation(monkeypatch)
    afile = tmp_path / "afile"
    afile.write_text("x")
    out = {"file": str(afile), "under_file": str(afile / "sub"), "empty": ""}[what]
    for cmd in ("max-insertion", "cycle", "sinusoid", "paper"):
        rc, _, err = run(capsys, cmd, "--out", out, "-q")
        assert rc == 2, (cmd, err)
        line = err.strip()
        assert len(line.splitlines()) == 1
        if what == "empty":
            assert "argument --out: must name a folder, got ''" in line
        else:
            assert f"--out {out!r}" in line and ("is a file" in line or "not a writable folder" in line)


@pytest.mark.skipif(getattr(__import__("os"), "geteuid", lambda: 0)() == 0, reason="root writes anywhere")
def test_out_not_writable_is_found_first(tmp_path, capsys, monkeypatch):
    import os

    _no_computation(monkeypatch)
    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(ro, 0o500)
    try:
        rc, _, err = run(capsys, "cycle", "--out", str(ro), "-q")
    finally:
        os.chmod(ro, 0o700)
    assert rc == 2 and "not a writable folder" in err


def test_binary_config_is_named(tmp_path, capsys, monkeypatch):
    _no_computation(monkeypatch)
    cfg = tmp_path / "weights.bin"
    cfg.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff")
    rc, _, err = run(capsys, "cycle", "--config", str(cfg), "-q")
    assert rc == 2
    want = f"config file {str(cfg)!r}: not UTF-8 text (byte 0x89 at 0)"
    assert err.strip() == f"elastica-nlp: error: {want}"


def test_config_range_error_names_the_file_and_key(tmp_path, capsys, monkeypatch):
    _no_computation(monkeypatch)
    cfg = tmp_path / "run.json"
    cfg.write_text(json.dumps({"eta": 1.5, "nodes": 4096}))
    rc, _, err = run(capsys, "max-insertion", "--config", str(cfg), "-q")
    assert rc == 2
    assert f"(key 'eta' in config file {str(cfg)!r})" in err and "option --eta" not in err
    # the same value on the command line is blamed on the option
    rc, _, err = run(capsys, "max-insertion", "--config", str(cfg), "--eta", "1.2", "-q")
    assert "got 1.2 (option --eta)" in err


def test_guide_says_which_commands_take_which_options(capsys):
    """docs/guide.md: the channel options and --config belong to the three path commands, not paper."""
    from pathlib import Path

    for cmd in ("max-insertion", "cycle", "sinusoid", "paper"):
        assert main([cmd, "--help"]) == 0
        text = capsys.readouterr().out
        has = all(opt in text for opt in ("--psi-deg", "--eta", "--mu-wall", "--mu-clamp", "--config"))
        assert has == (cmd != "paper"), cmd
        assert all(opt in text for opt in ("--nodes", "--substeps", "--quiet"))
        assert ("--resume" in text) == (cmd != "paper")
    guide = (Path(__file__).parents[1] / "docs" / "guide.md").read_text()
    assert "every command takes `--psi-deg`" not in guide
    assert "`max-insertion`, `cycle` and `sinusoid` take `--psi-deg`" in guide


@pytest.mark.parametrize(
    "psi, eta, mu_clamp, outcome",
    [
        ("90", "0.5", "1.02", "holds"),
        ("90", "0.5", "0.98", "slips_at_once"),
        pytest.param("150", "0.7", "1.0", "slips", marks=pytest.mark.slow),
    ],
)
def test_max_insertion_and_cycle_agree(capsys, psi, eta, mu_clamp, outcome) -> None:
    """Pull: B holds at every force (psi = 90 deg, eta = 0.5, mu_B above the limit cot(psi/2) = 1
    of |P_B|/|Q_B|), slips at once (below it), or slips after a deformation (psi = 150 deg,
    eta = 0.7, beyond the old fixed ceiling |F_A| = 50); both commands report the same outcome
    with exit status 0."""
    common = ["--psi-deg", psi, "--eta", eta, "--mu-clamp", mu_clamp, "--direction", "pull", "--json", "-q"]
    rc, out, err = run(capsys, "max-insertion", *common)
    assert rc == 0, err
    m = json.loads(out)
    rc, out, err = run(capsys, "cycle", *common)
    assert rc == 0, err
    c = json.loads(out)
    assert m["outcome"] == c["outcome"] == outcome
    if outcome == "slips":
        assert m["dl_max"] == pytest.approx(c["dl_max"], abs=1e-8)
    else:
        assert m["dl_max"] is None and c["dl_max"] is None
    assert m["reason"] and c["reason"]
