"""Property tests of the readers of the files a user gives (issue 20, "What to deliver"): the channel
TOML (:func:`load_channel`), the run configuration JSON (:func:`load_config`), the sweep cases JSON
(:func:`read_cases` and :func:`normalise_cases`) and the calibration CSV (:func:`read_measurements`).

Whatever a file holds — arbitrary bytes, arbitrary text, arbitrary JSON/TOML structures and values,
or near-valid files with one value changed — reading it either gives the documented result or raises
the library's own error (:class:`ChannelError`, :class:`DataFileError`, :class:`MeasurementsError`)
with a one-line message naming the file; on the command line, exit status 2 with one line on stderr.
No file is changed, and every example takes less than :data:`BOUND` seconds (reading and, for a
channel file that parses, building the channel; typically well under 0.5 s). No path is computed:
the computations are replaced by a stand-in that stops the command when it would start one.

Building a :class:`CentrelineChannel` from points takes seconds (its spline is turned into CasADi
expressions), so :meth:`CentrelineChannel.from_points` is replaced here by a check of what it
receives: the reader must hand it only an (n, 2) float array of finite points with 6 <= n <= MAX_ROWS,
a float or a list of 2 to MAX_ROWS [t, h] pairs of finite floats, and a float smoothing (the values
are the constructor's to check).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import elastica_nlp.cli.app as cli
import elastica_nlp.cli.calibrate as cli_calibrate
import elastica_nlp.cli.commands as commands
import elastica_nlp.cli.sweep as cli_sweep
from elastica_nlp.channels import Channel, ChannelError, load_channel
from elastica_nlp.channels.curves import CentrelineChannel
from elastica_nlp.channels.fields import MAX_ROWS
from elastica_nlp.cli.config import CONFIG_KEYS, load_config
from elastica_nlp.files.datafile import DataFileError
from elastica_nlp.studies.cases_file import read_cases, source_of
from elastica_nlp.studies.measurements import (
    COLUMNS,
    MAX_MAGNITUDE,
    Measurements,
    MeasurementsError,
    read_measurements,
)
from elastica_nlp.studies.sweep import CASE_KEYS, normalise_cases

#: the bound on one example [s]: reading the file, building a channel that parses (an elliptic one
#: takes 0.1 s, a centreline arc 0.4 s) and, on the command line, parsing the options
BOUND = 5.0

#: CI runs a bounded, derandomised number of examples; a longer, random run on demand:
#: ``ELASTICA_HYPOTHESIS_PROFILE=long python -m pytest tests/test_reader_properties.py``
LONG = os.environ.get("ELASTICA_HYPOTHESIS_PROFILE") == "long"


def examples(n: int) -> settings:
    return settings(
        max_examples=50 * n if LONG else n,
        deadline=None,
        derandomize=not LONG,
        suppress_health_check=[
            HealthCheck.too_slow,
            HealthCheck.data_too_large,
            HealthCheck.function_scoped_fixture,
        ],
    )


class Started(Exception):
    """Raised by the stand-in of a computation: the command accepted its input."""


class NotBuilt(ChannelError):
    """Raised by the stand-in of CentrelineChannel.from_points after checking its arguments."""


def _from_points(points, half_width, *, smoothing=0.0):
    assert isinstance(points, np.ndarray) and points.dtype == float and points.ndim == 2
    assert points.shape[1] == 2 and 6 <= points.shape[0] <= MAX_ROWS and np.all(np.isfinite(points))
    if isinstance(half_width, list):
        assert all(len(r) == 2 and all(type(v) is float and math.isfinite(v) for v in r) for r in half_width)
        assert 2 <= len(half_width) <= MAX_ROWS
    else:
        assert type(half_width) is float and math.isfinite(half_width)
    assert type(smoothing) is float and math.isfinite(smoothing)
    raise NotBuilt("a centreline from points is not built in this test")


@pytest.fixture(scope="module", autouse=True)
def stand_ins():
    """No computation and no spline (module-wide: hypothesis runs many examples per test)."""

    def started(*a, **k):
        raise Started

    mp = pytest.MonkeyPatch()
    for name in ("max_insertion", "load_unload", "sinusoid"):
        mp.setattr(commands, name, started)
    mp.setattr(cli_sweep, "run_sweep", started)
    mp.setattr(cli_calibrate, "calibrate", started)
    mp.setattr(cli, "run_paper", started)
    mp.setattr(CentrelineChannel, "from_points", classmethod(lambda cls, *a, **k: _from_points(*a, **k)))
    yield
    mp.undo()


def _snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _one_line(msg: str) -> None:
    assert msg and len(msg.splitlines()) == 1 and msg == msg.strip(), repr(msg)


def _check_read(read, write, error, name: str):
    """Write a file (``write(path)``) in a fresh folder, read it with ``read(path)``: the result, or
    the error of class ``error``, one line naming the file; nothing changed; within the bound."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path = folder / name
        write(path)
        before = _snapshot(folder)
        t0 = time.perf_counter()
        try:
            result = read(path)
        except error as exc:
            result = exc
            _one_line(str(exc))
            assert str(path) in str(exc), str(exc)
        elapsed = time.perf_counter() - t0
        assert elapsed < BOUND, f"{elapsed:.2f} s"
        assert _snapshot(folder) == before
    return result


def _check_cli(argv_of, write, name: str, capsys):
    """The command line on such a file: exit status 2 and one line on stderr, or a computation that
    would start (the input accepted); nothing changed; within the bound."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path = folder / name
        write(path)
        before = _snapshot(folder)
        t0 = time.perf_counter()
        try:
            rc = cli.main(argv_of(path))
        except Started:
            rc = None
        out, err = capsys.readouterr()
        assert time.perf_counter() - t0 < BOUND
        if rc is not None:
            lines = err.splitlines()
            assert rc == 2 and len(lines) == 1 and lines[0].startswith("elastica-nlp: error: "), err
            assert "Traceback" not in err
        assert _snapshot(folder) == before


# -- strategies ---------------------------------------------------------------------------------------
finite = st.floats(allow_nan=False, allow_infinity=False)
numbers = st.one_of(
    st.integers(),
    st.integers(-(10**25), 10**25),
    st.floats(),
    finite,
    st.sampled_from([0, 1, -1, 150, 180, 0.8, 1e6, 1e308, -1e308, 5e-324, 2**63, 10**21]),
)
#: text with the characters that break lines or files: str.splitlines also splits at \x0b-\x0d,
#: \x1c-\x1e, \x85, \u2028 and \u2029
awkward = st.text(
    st.sampled_from(list("ab_-. ,;\"'#=[]{}\\\t\n\r\x00\x0b\x0c\x1c\x85\u2028\u0660\ufeff")), max_size=8
)
texts = st.one_of(st.text(max_size=12), awkward)
leaves = st.one_of(st.none(), st.booleans(), numbers, texts)


def values(leaf=leaves):
    """Any JSON value."""
    return st.recursive(
        leaf,
        lambda c: st.lists(c, max_size=6) | st.dictionaries(texts, c, max_size=5),
        max_leaves=20,
    )


def damaged(valid: st.SearchStrategy) -> st.SearchStrategy:
    """A valid table, or one with a key dropped, a value replaced by anything, or a key added."""

    def apply(table: dict, edit) -> dict:
        table = dict(table)
        if edit is None or not table:
            return table
        op, i, value, key = edit
        k = sorted(table)[i % len(table)]
        if op == "drop":
            del table[k]
        elif op == "set":
            table[k] = value
        else:
            table[key] = value
        return table

    edit = st.none() | st.tuples(
        st.sampled_from(["drop", "set", "set", "add"]), st.integers(0, 99), values(), texts
    )
    return st.builds(apply, valid, edit)


COORD = st.floats(-2.0, 2.0)


def pairs(x=COORD, y=COORD, lo=6, hi=12):
    return st.lists(st.tuples(x, y).map(list), min_size=lo, max_size=hi)


angle = st.one_of(st.floats(1.0, 179.0), st.integers(1, 179), st.floats(-400.0, 400.0))
fraction = st.one_of(st.floats(0.05, 0.95), st.floats(-2.0, 2.0))
channel_tables = st.one_of(
    damaged(st.fixed_dictionaries({"kind": st.just("circular"), "psi_deg": angle, "eta": fraction})),
    damaged(
        st.fixed_dictionaries(
            {"kind": st.just("elliptic"), "psi_deg": angle, "eta": fraction},
            optional={"aspect": st.one_of(st.floats(0.3, 3.0), st.floats(-10.0, 10.0))},
        )
    ),
    damaged(
        st.fixed_dictionaries(
            {
                "kind": st.just("centreline"),
                "arc": damaged(
                    st.fixed_dictionaries(
                        {"psi_deg": angle, "radius": st.floats(0.2, 2.0) | st.floats(-3.0, 3.0)}
                    )
                ),
                "half_width": st.floats(0.01, 0.3) | st.floats(-1.0, 3.0),
            },
            optional={
                "narrowing": damaged(
                    st.fixed_dictionaries(
                        {
                            "at": st.floats(-1.5, 1.5),
                            "depth": st.floats(-0.5, 1.5),
                            "length": st.floats(-1.0, 1.0),
                        }
                    )
                )
            },
        )
    ),
    damaged(
        st.fixed_dictionaries(
            {
                "kind": st.just("centreline"),
                "points": st.one_of(
                    pairs(), pairs(lo=0, hi=8), st.lists(st.lists(numbers, max_size=3), max_size=8)
                ),
                "half_width": st.one_of(
                    st.floats(0.01, 0.3), pairs(st.floats(0.0, 1.0), st.floats(0.0, 0.3), 0, 5)
                ),
            },
            optional={"smoothing": st.floats(0.0, 1.0) | numbers},
        )
    ),
    st.fixed_dictionaries({"kind": st.sampled_from(["parametric", "oval", ""]) | values()}),
    st.dictionaries(texts, values(), max_size=4),
)


def _no_none(v):
    """TOML has no null: leave it out (tomli_w refuses it)."""
    if isinstance(v, dict):
        return {k: _no_none(x) for k, x in v.items() if x is not None}
    if isinstance(v, list):
        return [_no_none(x) for x in v if x is not None]
    return v


def _toml(table: dict) -> str | None:
    try:
        return tomli_w.dumps(_no_none(table))
    except (TypeError, ValueError):  # a value TOML cannot hold
        return None


def mutated(texts: st.SearchStrategy) -> st.SearchStrategy:
    """A text with a few characters inserted, replaced or deleted (a damaged file)."""

    def damage(text: str, edits: list[tuple[int, int, str]]) -> str:
        for kind, pos, ch in edits:
            i = pos % (len(text) + 1)
            text = text[:i] + ch + text[i + (kind != 0) :] if kind < 2 else text[:i] + text[i + 1 :]
        return text

    chars = st.sampled_from(list('"[]{}=,.#\\-_ 0e\n\r\x00\x0c\u2028\u0660'))
    return st.builds(
        damage, texts, st.lists(st.tuples(st.integers(0, 2), st.integers(0, 10**6), chars), max_size=3)
    )


def files(texts: st.SearchStrategy) -> st.SearchStrategy:
    """File contents: the texts, damaged texts, any text, any bytes."""
    return st.one_of(
        texts.map(str.encode),
        texts.map(str.encode),
        texts.map(str.encode),
        mutated(texts).map(str.encode),
        st.text().map(str.encode),
        st.binary(max_size=64),
    )


def _write(data: bytes):
    return lambda path: path.write_bytes(data)


# -- channel TOML -------------------------------------------------------------------------------------
toml_files = files(channel_tables.map(_toml).filter(lambda t: t is not None))


@examples(60)
@given(data=toml_files)
def test_any_channel_file_gives_a_channel_or_one_line(data):
    result = _check_read(load_channel, _write(data), ChannelError, "c.toml")
    assert isinstance(result, (Channel, ChannelError))
    if isinstance(result, ChannelError):
        assert str(result).startswith("channel file ")


@examples(20)
@given(data=toml_files)
def test_any_channel_file_on_the_command_line(data, capsys):
    _check_cli(lambda p: ["max-insertion", "--channel", str(p), "-q"], _write(data), "c.toml", capsys)


# -- run configuration JSON ---------------------------------------------------------------------------
def _typed(key: str) -> st.SearchStrategy:
    """A value of the type CONFIG_KEYS gives ``key``, often a sensible one."""
    kind = CONFIG_KEYS[key][0]
    if key == "direction":
        return st.sampled_from(["push", "pull", "sideways"])
    if kind is str:
        return texts
    if kind is int:
        return st.integers(1, 40) | st.integers()
    return st.floats(0.01, 2.0) | numbers


config_objects = damaged(
    st.fixed_dictionaries(
        {},
        optional={k: _typed(k) for k in CONFIG_KEYS if k != "channel"},  # a path: see the cases
    )
)


def _json_text(value, pairs) -> str:
    """JSON text of ``value`` (NaN and Infinity as Python writes them), or of an object written from
    ``pairs``, where a key may repeat."""
    if pairs:
        return "{" + ", ".join(f"{json.dumps(k)}: {json.dumps(v)}" for k, v in pairs) + "}"
    return json.dumps(value)


json_files = st.one_of(
    files(
        st.builds(
            _json_text,
            st.one_of(config_objects, config_objects, values()),
            st.none() | st.lists(st.tuples(st.sampled_from(sorted(CONFIG_KEYS)), numbers), max_size=3),
        )
    ),
    st.integers(1, 3000).map(lambda n: ("[" * n + "]" * n).encode()),
)


@examples(60)
@given(data=json_files)
def test_any_config_file_gives_typed_options_or_one_line(data):
    result = _check_read(load_config, _write(data), DataFileError, "run.json")
    if isinstance(result, DataFileError):
        assert str(result).startswith("config file ")
        return
    for key, value in result.items():
        kind = CONFIG_KEYS[key][0]
        assert type(value) is kind and (kind is not float or math.isfinite(value))


@examples(25)
@given(data=json_files, command=st.sampled_from(["max-insertion", "cycle", "sinusoid"]))
def test_any_config_file_on_the_command_line(data, command, capsys):
    _check_cli(lambda p: [command, "--config", str(p), "-q"], _write(data), "run.json", capsys)


# -- sweep cases JSON ---------------------------------------------------------------------------------
case_objects = damaged(
    st.fixed_dictionaries(
        {},
        optional={
            "psi_deg": angle,
            "eta": fraction,
            "aspect": st.none() | st.floats(0.3, 3.0),
            "channel": st.sampled_from(["c.toml", "absent.toml", "", "/", "c.toml\x00"]) | channel_tables,
            "mu_wall": st.floats(0.0, 1.0) | numbers,
            "mu_clamp": st.floats(0.0, 2.0) | numbers,
            "direction": st.sampled_from(["push", "pull", "sideways"]),
            "amplitude": st.floats(0.01, 0.5) | numbers,
        },
    )
)
cases_files = files(st.one_of(st.lists(case_objects, max_size=4), values()).map(json.dumps))


def _cases_writer(data: bytes):
    def write(path: Path) -> None:
        path.write_bytes(data)
        (path.parent / "c.toml").write_text('kind = "elliptic"\npsi_deg = 150\neta = 0.8\naspect = 1.1\n')

    return write


@examples(60)
@given(data=cases_files, kind=st.sampled_from(["max-insertion", "cycle", "sinusoid"]))
def test_any_cases_file_gives_cases_or_one_line(data, kind):
    def read(path):
        return normalise_cases(read_cases(path), kind, source=source_of(path))

    result = _check_read(read, _cases_writer(data), DataFileError, "cases.json")
    if isinstance(result, DataFileError):
        assert str(result).startswith("cases file ")
        return
    assert result and all(set(c) <= {"channel", "channel_file", *CASE_KEYS} for c in result)


@examples(25)
@given(data=cases_files, kind=st.sampled_from(["max-insertion", "cycle", "sinusoid"]))
def test_any_cases_file_on_the_command_line(data, kind, capsys):
    _check_cli(lambda p: ["sweep", kind, "--cases", str(p), "-q"], _cases_writer(data), "cases.json", capsys)


# -- calibration CSV ----------------------------------------------------------------------------------
cells = st.one_of(
    finite.map(repr),
    st.floats().map(str),
    st.integers().map(str),
    st.sampled_from(
        ["", " ", "1_2_4.7e-3", "\u0660.\u0665", "1e308", "-1e999", "nan", '"0.5', '"1,2"', "0x10"]
    ),
    texts,
)


def _csv(columns, rows, damage, sep: str, end: str, bom: bool, comment: bool) -> str:
    """A history with the columns ``columns`` (t increasing), perhaps one cell or the header damaged."""
    rows = [[repr(v) for v in r[: len(columns)]] for r in rows]
    if "t" in columns:
        k = columns.index("t")
        for i, r in enumerate(rows):
            r[k] = repr(float(i))
    header = list(columns)
    if damage is not None and rows:
        i, j, cell = damage
        if i % 5 == 0:
            header[j % len(header)] = cell
        else:
            row = rows[i % len(rows)]
            row[j % len(row)] = cell
    lines = (["# bench, run 3"] if comment else []) + [sep.join(header)] + [sep.join(r) for r in rows]
    return ("\ufeff" if bom else "") + end.join(lines) + end


def _columns(system: str) -> st.SearchStrategy:
    cols = COLUMNS[system]
    outputs = st.lists(st.sampled_from([cols["dl_B"], cols["F_A"]]), min_size=1, max_size=2, unique=True)
    return st.builds(
        lambda t, out, order: sorted(
            ["dl_A" if system == "dimensionless" else "dl_A_m", *out, *t], key=order.index
        ),
        st.sampled_from([[], ["t"]]),
        outputs,
        st.permutations(["t", cols["dl_A"], cols["dl_B"], cols["F_A"]]),
    )


csv_files = files(
    st.builds(
        _csv,
        st.sampled_from(["dimensionless", "SI"]).flatmap(_columns),
        st.lists(st.lists(st.floats(-0.5, 0.5), min_size=4, max_size=4), max_size=6),
        st.none() | st.tuples(st.integers(0, 99), st.integers(0, 99), cells),
        st.sampled_from([",", ",", ",", ";"]),
        st.sampled_from(["\n", "\r\n", "\r", "\n\n"]),
        st.booleans(),
        st.booleans(),
    )
)


@examples(60)
@given(data=csv_files)
def test_any_measurements_file_gives_a_history_or_one_line(data):
    result = _check_read(read_measurements, _write(data), MeasurementsError, "bench.csv")
    if isinstance(result, Measurements):
        assert result.n >= 1 and result.outputs and np.all(np.isfinite(result.dl_A))
        for q in ("dl_A", "dl_B", "F_A"):
            v = getattr(result, q)
            assert v is None or not np.any(np.abs(v) > MAX_MAGNITUDE)


@examples(25)
@given(data=csv_files)
def test_any_measurements_file_on_the_command_line(data, capsys):
    si = ["--r-outer", "0.1", "--r-inner", "0.08", "--EI", "7.9e-4"]

    def argv(path: Path) -> list[str]:
        text = path.read_bytes()
        return ["calibrate", str(path), "-q", *(si if b"_m" in text or b"_N" in text else [])]

    _check_cli(argv, _write(data), "bench.csv", capsys)


def test_the_stand_in_of_from_points_is_reached(tmp_path):
    """The stand-in is not a check that cannot fail: a well-formed points file reaches it."""
    path = tmp_path / "c.toml"
    path.write_text(
        'kind = "centreline"\nhalf_width = 0.1\npoints = [[0, 0], [1, 0], [2, 0], [3, 0], [4, 0], [5, 0]]\n'
    )
    with pytest.raises(NotBuilt):
        CentrelineChannel.from_points(np.zeros((6, 2)), 0.1)
    with pytest.raises(ChannelError, match="not built in this test"):
        load_channel(path)
    assert os.listdir(tmp_path) == ["c.toml"]
