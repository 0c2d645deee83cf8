"""The command-line interface, run in-process through ``elastica_nlp.cli.main``.

Reference values are the paper's (Liu & Chen 2012, Sections 4 and 6), printed to three
decimals: Delta_l_max^(C) = 0.174 for mu_l = 0.5 (Fig. 5), no Delta_l_max for psi = 120 deg
and mu_B = 0.3 (Section 6), Fig. 7 output amplitudes 0.126 (top) and 0.132 (valley).
"""

from __future__ import annotations

import csv
import json

import pytest

from elastica_nlp.cli import main
from elastica_nlp.paths import ROW_COLUMNS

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
    without --quiet the load steps are reported on stderr first."""
    rc, out, err = run(capsys, "max-insertion", "--F-limit", "0.25", "--dF", "0.1")
    assert rc == 1
    assert out == ""
    lines = err.strip().splitlines()
    assert lines[-1].startswith(
        "elastica-nlp: error: maximal insertion: the force cap |F_A| = F_limit = 0.25"
    )
    assert sum(line.startswith("F_A = ") for line in lines[:-1]) >= 2
    assert "Traceback" not in err
    rc, out, err = run(capsys, "max-insertion", "--F-limit", "0.25", "--quiet")
    assert rc == 1 and len(err.strip().splitlines()) == 1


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
