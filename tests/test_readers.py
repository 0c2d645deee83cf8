"""The files a user gives are data (issue 15 item 1, issue 20 items 6-8): the channel TOML, the run
configuration JSON, the sweep cases JSON and the calibration CSV. Each bad file found by the red team
is one line naming the file and what is wrong (exit status 2 on the command line), never a traceback,
and nothing is computed or written."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import elastica_nlp.cli.app as cli
import elastica_nlp.cli.calibrate as cli_calibrate
import elastica_nlp.cli.commands as commands
import elastica_nlp.cli.sweep as cli_sweep
from elastica_nlp.channels import CentrelineChannel, ChannelError, load_channel
from elastica_nlp.cli.app import main
from elastica_nlp.cli.config import load_config
from elastica_nlp.files.datafile import DataFileError
from elastica_nlp.model.inputs import Discretisation, Friction
from elastica_nlp.studies.measurements import (
    MAX_MAGNITUDE,
    Measurements,
    MeasurementsError,
    read_measurements,
)

POINTS = "[[0.0, 0.0], [0.2, 0.02], [0.4, 0.06], [0.6, 0.12], [0.8, 0.2], [1.0, 0.3]]"
POINTS_CELL_TABLE = POINTS.replace("0.06]", "{x = 1}]")
POINTS_RAGGED = POINTS.replace("[0.4, 0.06]", "[0.4, 0.06, 1]")


@pytest.fixture
def no_computation(monkeypatch):
    """Any computation fails the test: a bad file must be refused before one starts."""

    def boom(*a, **k):
        raise AssertionError("the computation started")

    for name in ("max_insertion", "load_unload", "sinusoid"):
        monkeypatch.setattr(commands, name, boom)
    monkeypatch.setattr(cli_sweep, "run_sweep", boom)
    monkeypatch.setattr(cli_calibrate, "calibrate", boom)
    monkeypatch.setattr(cli, "run_paper", boom)


def one_error(capsys, *argv: str) -> str:
    """Run the command line; it must fail with exit status 2 and one line on stderr: that line."""
    rc = main(list(argv))
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert rc == 2 and out == "" and len(lines) == 1, err
    assert lines[0].startswith("elastica-nlp: error: ") and "Traceback" not in err
    return lines[0]


def files(folder) -> dict:
    return {p.name: p.read_bytes() for p in folder.rglob("*") if p.is_file()}


# -- channel TOML ----------------------------------------------------------------------------------
BAD_TOML = {
    "kind-list": ('kind = ["elliptic"]\npsi_deg = 150\neta = 0.8\n', "the channel kind must be a string"),
    "kind-table": ('[kind]\nname = "elliptic"\n', "the channel kind must be a string"),
    "400-digits": (
        f'kind = "elliptic"\npsi_deg = {"1" * 400}\neta = 0.8\n',
        "an integer of more than 20 digits at psi_deg",
    ),
    "5000-digits": (f'kind = "elliptic"\npsi_deg = {"1" * 5000}\neta = 0.8\n', "an integer of more than 20"),
    "points-cell-table": (
        f'kind = "centreline"\nhalf_width = 0.1\npoints = {POINTS_CELL_TABLE}\n',
        r"points\[2\]\[1\] must be a finite real number \[dimensionless\], got dict",
    ),
    "points-row-table": (
        'kind = "centreline"\nhalf_width = 0.1\n'
        "points = [{x = 0, y = 0}, [1, 0], [2, 0], [3, 0], [4, 0], [5, 0]]\n",
        r"points\[0\] must be a pair \[x, y\] of numbers",
    ),
    "points-table": (
        'kind = "centreline"\nhalf_width = 0.1\n[points]\nx = [0, 1]\n',
        r"points must be a list of \[x, y\] pairs of numbers \[dimensionless\], got dict",
    ),
    "ragged-points": (
        f'kind = "centreline"\nhalf_width = 0.1\npoints = {POINTS_RAGGED}\n',
        r"points\[2\] must be a pair \[x, y\] of numbers \[dimensionless\], got list \[0.4, 0.06, 1\]",
    ),
    "half-width-cell-table": (
        f'kind = "centreline"\npoints = {POINTS}\nhalf_width = [[0, {{h = 1}}], [1, 0.1]]\n',
        r"half_width\[0\]\[1\] must be a finite real number",
    ),
    "half-width-row-table": (
        f'kind = "centreline"\npoints = {POINTS}\nhalf_width = [{{t = 0, h = 0.1}}, [1, 0.1]]\n',
        r"half_width\[0\] must be a pair \[t, h\]",
    ),
    "smoothing-string": (
        f'kind = "centreline"\npoints = {POINTS}\nhalf_width = 0.1\nsmoothing = "a lot"\n',
        "smoothing must be a finite real number .*, got str 'a lot'",
    ),
    "arc-list": ('kind = "centreline"\narc = [150, 0.9]\nhalf_width = 0.1\n', "'arc' must be a table"),
    "narrowing-string": (
        'kind = "centreline"\nhalf_width = 0.1\narc = {psi_deg = 150, radius = 0.9}\n'
        'narrowing = {at = "middle", depth = 0.5, length = 0.2}\n',
        "narrowing.at must be a finite real number",
    ),
    "psi-boolean": ('kind = "circular"\npsi_deg = true\neta = 0.8\n', "psi_deg must be a finite real number"),
    "eta-date": ('kind = "circular"\npsi_deg = 150\neta = 1979-05-27\n', "eta must be a finite real number"),
    "deep": ("kind = " + "[" * 500 + "]" * 500 + "\n", "nested more than 32 levels deep"),
}


@pytest.mark.parametrize("name", list(BAD_TOML))
def test_bad_channel_file_is_one_line_naming_it(tmp_path, name):
    text, match = BAD_TOML[name]
    path = tmp_path / "c.toml"
    path.write_text(text)
    with pytest.raises(ChannelError, match=match) as exc:
        load_channel(path)
    msg = str(exc.value)
    assert msg.startswith(f"channel file {str(path)!r}") and len(msg.splitlines()) == 1
    assert files(tmp_path) == {"c.toml": text.encode()}


@pytest.mark.parametrize("name", ["kind-list", "5000-digits", "ragged-points", "smoothing-string"])
def test_bad_channel_file_on_the_command_line(tmp_path, capsys, no_computation, name):
    text, match = BAD_TOML[name]
    path = tmp_path / "c.toml"
    path.write_text(text)
    line = one_error(capsys, "cycle", "--channel", str(path), "-q")
    assert f"channel file {str(path)!r}" in line and "Exceeds the limit" not in line


# -- run configuration JSON ---------------------------------------------------------------------------
BAD_CONFIG = {
    "400-digits": ('{"eta": ' + "1" * 400 + "}", r"an integer of 400 digits \(at most 20\) at eta"),
    "5000-digits": ('{"nodes": ' + "1" * 5000 + "}", r"an integer of 5000 digits \(at most 20\) at nodes"),
    "50000-deep": ('{"eta": ' + "[" * 50_000 + "]" * 50_000 + "}", "nested more than 32 levels deep"),
    "duplicate-key": ('{"eta": 0.5, "mu_wall": 0.2, "eta": 0.7}', "the key 'eta' appears twice"),
    "NaN": ('{"eta": NaN}', "NaN is not a number JSON allows"),
    "overflow": ('{"eta": 1e999}', "a number out of range"),
    "array": ('{"eta": [0.5, 0.6]}', r"eta must be a number \[dimensionless, r_i/r_o\], got an array"),
}


@pytest.mark.parametrize("name", list(BAD_CONFIG))
def test_bad_config_is_one_line_naming_it(tmp_path, capsys, no_computation, name):
    text, match = BAD_CONFIG[name]
    path = tmp_path / "run.json"
    path.write_text(text)
    with pytest.raises(DataFileError, match=match) as exc:
        load_config(path)
    assert str(exc.value).startswith(f"config file {str(path)!r}")
    line = one_error(capsys, "cycle", "--config", str(path), "-q")
    assert str(exc.value) in line and files(tmp_path) == {"run.json": text.encode()}


# -- sweep cases JSON ---------------------------------------------------------------------------------
BAD_CASES = {
    "channel-number": ('[{"channel": 3}]', r"cases\[0\]: channel must be a channel file path"),
    "psi-string": ('[{"psi_deg": 150}, {"psi_deg": "150"}]', r"cases\[1\]: psi_deg must be a number \[deg\]"),
    "psi-range": ('[{}, {}, {"psi_deg": 200}]', r"cases\[2\]: psi_deg must lie in \(0, 180\) \[deg\]"),
    "eta-range": ('[{"eta": 1.2, "mu_wall": 0.1}]', r"cases\[0\]: eta must lie in \(0, 1\)"),
    "400-digits": ('[{"psi_deg": ' + "1" * 400 + "}]", r"an integer of 400 digits \(at most 20\) at \[0\]"),
    "duplicate-key": ('[{"eta": 0.5, "eta": 0.7}]', "the key 'eta' appears twice"),
    "not-a-list": ('{"psi_deg": 150}', "must hold a non-empty JSON list of objects"),
    "case-not-object": ("[[150, 0.8]]", r"cases\[0\] must be an object"),
    "unknown-key": ('[{"psi": 150}]', r"cases\[0\]: unknown key\(s\) psi"),
    "bad-channel-file": (
        '[{"channel": "c.toml"}]',
        r"cases\[0\]: channel file '.*c.toml': unknown channel kind",
    ),
    "channel-object": (
        '[{"channel": {"kind": "elliptic", "psi_deg": 150, "eta": "0.8"}}]',
        r"cases\[0\]: eta must be a finite real number",
    ),
}


@pytest.mark.parametrize("name", list(BAD_CASES))
def test_bad_cases_file_names_the_file_and_the_case(tmp_path, capsys, no_computation, name):
    text, match = BAD_CASES[name]
    path = tmp_path / "cases.json"
    path.write_text(text)
    (tmp_path / "c.toml").write_text('kind = "oval"\n')  # a channel file a case may name
    before = files(tmp_path)
    line = one_error(capsys, "sweep", "cycle", "--cases", str(path), "-q", "--out", str(tmp_path / "out"))
    assert line.startswith(f"elastica-nlp: error: cases file {str(path)!r}")
    assert re.search(match, line), line
    assert "(option --" not in line  # the file is to blame, not an option
    assert files(tmp_path) == before and not (tmp_path / "out").exists()


# -- calibration CSV ----------------------------------------------------------------------------------
BAD_CSV = {
    "underscores": (
        "dl_A,F_A\n0,0\n1_2_4.7e-3,0.1\n",
        r"line 3, column 'dl_A': '1_2_4.7e-3' is not a number",
    ),
    "arabic-indic": ("dl_A,F_A\n0,0\n0.1,\u0660.\u0665\n", r"line 3, column 'F_A': '٠.٥' is not a number"),
    "quoted-newline": (
        'dl_A,F_A\n0,0\n0.1,"0.5\n0.6"\n',
        "line 3: a quoted cell is not closed on its line",
    ),
    "F-1e308": (
        "dl_A,F_A\n0,0\n0.1,1e308\n",
        r"line 3, column 'F_A': '1e308' is larger in magnitude than the 1e\+06 \[EI/r_o\^2\]",
    ),
    "F-N-2e6": (
        "dl_A_m,F_A_N\n0,0\n0.01,-2e6\n",
        r"line 3, column 'F_A_N': '-2e6' is larger in magnitude than the 1e\+06 \[N\]",
    ),
    "dl-overflow": ("dl_A,dl_B\n0,0\n1e999,0\n", "'1e999' is not a finite number"),
    "form-feed-line": (
        "dl_A,dl_B\n0,0\n0.1\x0c0.2,0\n",
        r"line 3, column 'dl_A': '0.1\\x0c0.2' is not a number",
    ),
}


@pytest.mark.parametrize("name", list(BAD_CSV))
def test_bad_csv_is_one_line_naming_file_line_and_column(tmp_path, capsys, no_computation, name):
    text, match = BAD_CSV[name]
    path = tmp_path / "bench.csv"
    path.write_bytes(text.encode())
    with pytest.raises(MeasurementsError, match=match) as exc:
        read_measurements(path)
    assert str(exc.value).startswith(repr(str(path))) and len(str(exc.value).splitlines()) == 1
    line = one_error(capsys, "calibrate", str(path), "-q")
    assert str(exc.value) in line and files(tmp_path) == {"bench.csv": text.encode()}


def test_magnitude_limit_holds_for_measurements_built_in_python():
    with pytest.raises(MeasurementsError, match=r"F_A\[1\] = 1e\+308 is larger in magnitude than the 1e\+06"):
        Measurements(dl_A=[0.0, 0.1], F_A=[0.0, 1e308])
    ok = Measurements(dl_A=[0.0, 0.1], F_A=[0.0, MAX_MAGNITUDE])  # the limit itself is allowed
    assert ok.F_A[1] == MAX_MAGNITUDE


# -- plain numbers in messages --------------------------------------------------------------------
@pytest.mark.parametrize(
    "call, shown",
    [
        (lambda: Discretisation(nodes=np.float64(24.0)), "got 24.0"),
        (lambda: Friction(np.str_("high"), 1.0), "got 'high'"),
        (
            lambda: CentrelineChannel(lambda u: (u, 0 * u), 0.1, (np.float64(1.0), np.float64(0.0))),
            "u_range must be increasing, got (1.0, 0.0)",
        ),
        (
            lambda: Measurements(dl_A=[0.0, 0.1, 0.2], dl_B=np.zeros(3), t=np.array([0.0, 2.0, 1.0])),
            "t = 1.0 follows t = 2.0",
        ),
    ],
)
def test_messages_show_plain_numbers(call, shown):
    with pytest.raises(ValueError) as exc:
        call()
    msg = str(exc.value)
    assert shown in msg and "np." not in msg and "float64" not in msg and len(msg.splitlines()) == 1


def test_a_huge_integer_is_refused_not_overflowed():
    """float(10**400) overflows: the check says what it got instead of raising OverflowError."""
    with pytest.raises(
        ValueError, match="psi must be a finite real number .*, got an integer of about 401 digits"
    ):
        from elastica_nlp.channels import CircularChannel

        CircularChannel(psi=10**400, eta=0.8)
    with pytest.raises(ValueError, match="nodes must be an integer in"):
        Discretisation(nodes=10**5000)  # its repr would exceed Python's 4300-digit limit


def test_good_files_still_read(tmp_path):
    """The strict readers take every well-formed file of the formats (with a BOM, CRLF, comments)."""
    (tmp_path / "run.json").write_text(
        json.dumps({"psi_deg": 150, "eta": 0.8, "nodes": 24, "direction": "pull"})
    )
    assert load_config(tmp_path / "run.json") == {
        "psi_deg": 150.0,
        "eta": 0.8,
        "nodes": 24,
        "direction": "pull",
    }
    (tmp_path / "c.toml").write_text('kind = "elliptic"\npsi_deg = 150\neta = 0.8\naspect = 1.1\n')
    assert load_channel(tmp_path / "c.toml").to_dict() == {
        "kind": "elliptic",
        "psi_deg": 150.0,
        "eta": 0.8,
        "aspect": 1.1,
    }
    (tmp_path / "m.csv").write_bytes("\ufeff# run 1\r\nt,dl_A,F_A\r\n0,0,0\r\n1,1.5e-2,+.5\r\n".encode())
    m = read_measurements(tmp_path / "m.csv")
    assert list(m.dl_A) == [0.0, 0.015] and list(m.F_A) == [0.0, 0.5] and list(m.t) == [0.0, 1.0]


@pytest.mark.parametrize(
    "text",
    [
        'kind = "circular"\npsi_deg = 150\neta = 0.8\n"x\\u2028y" = 1\n',
        'kind = "elliptic"\npsi_deg = 150\neta = 0.8\n"a\\nb" = 1\n',
        '"a\\nb" = 1\n',
        f'kind = "circular"\npsi_deg = 150\neta = 0.8\n"a\\nb" = {"1" * 25}\n',
    ],
    ids=["line-separator-key", "newline-key", "kind-missing", "integer-path"],
)
def test_keys_in_channel_messages_stay_on_one_line(tmp_path, text):
    """A key holding a line break (U+2028 counts for str.splitlines) is quoted and escaped."""
    path = tmp_path / "c.toml"
    path.write_text(text)
    with pytest.raises(ChannelError) as exc:
        load_channel(path)
    assert len(str(exc.value).splitlines()) == 1 and ("\\u2028" in str(exc.value) or "\\n" in str(exc.value))


def test_keys_in_case_messages_stay_on_one_line():
    from elastica_nlp.studies.sweep import normalise_cases

    with pytest.raises(ValueError, match=r"unknown key\(s\) 'x\\u2028y'") as exc:
        normalise_cases([{"x\u2028y": 1}], "cycle")
    assert len(str(exc.value).splitlines()) == 1


def test_a_points_channel_file_builds_the_channel_it_describes(tmp_path):
    """The reader hands from_points the file's values unchanged: the same description, the same
    clamps and reference length, bit for bit."""
    u = np.linspace(-1.2, 1.2, 8)
    ch = CentrelineChannel.from_points(
        np.c_[0.9 * np.sin(u), 0.9 * np.cos(u)], [[0, 0.1], [0.5, 0.08], [1, 0.1]]
    )
    ch.save_toml(tmp_path / "c.toml")
    again = load_channel(tmp_path / "c.toml")
    assert again.to_dict() == ch.to_dict() and again.clamp_b == ch.clamp_b and again.s_b0 == ch.s_b0
