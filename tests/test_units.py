"""Tests of elastica_nlp.model.units against hand-computed values of the paper's bench (Section 5)."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from elastica_nlp.model.inputs import CircularChannel
from elastica_nlp.model.units import PAPER_BENCH, PhysicalSetup

# Section 5: r_i = 8 cm, r_o = 10 cm, E = 205 GPa, strip 46 mm x 0.1 mm.
BENCH_EI = 205e9 * 0.046 * (1e-4) ** 3 / 12  # N·m²
BENCH_R_O = 0.10  # m

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


def test_bench_geometry_and_stiffness() -> None:
    assert PAPER_BENCH.r_o == BENCH_R_O
    assert PAPER_BENCH.r_i == 0.08
    assert PAPER_BENCH.eta == pytest.approx(0.8, rel=1e-15)
    assert PAPER_BENCH.EI == pytest.approx(BENCH_EI, rel=1e-15)
    assert PAPER_BENCH.EI == pytest.approx(7.858333e-4, rel=1e-6)


def test_bench_scales() -> None:
    assert PAPER_BENCH.length_scale == BENCH_R_O
    assert PAPER_BENCH.force_scale == pytest.approx(BENCH_EI / 0.01, rel=1e-15)
    assert PAPER_BENCH.moment_scale == pytest.approx(BENCH_EI / 0.1, rel=1e-15)
    assert PAPER_BENCH.distributed_scale == pytest.approx(BENCH_EI / 1e-3, rel=1e-15)


def test_paper_amplitude_is_30_mm() -> None:
    # Section 4 drives the input with amplitude 0.3; Section 5's bench moved it by 3 cm.
    assert PAPER_BENCH.length_to_mm(0.3) == pytest.approx(30.0, rel=1e-12)
    assert PAPER_BENCH.length_from_mm(30.0) == pytest.approx(0.3, rel=1e-12)


def test_conversions_match_scales() -> None:
    assert PAPER_BENCH.force_to_newton(1.0) == pytest.approx(BENCH_EI / 0.01, rel=1e-15)
    assert PAPER_BENCH.force_from_newton(BENCH_EI / 0.01) == pytest.approx(1.0, rel=1e-15)
    assert PAPER_BENCH.moment_to_newton_metre(2.0) == pytest.approx(2.0 * BENCH_EI / 0.1, rel=1e-15)
    assert PAPER_BENCH.moment_from_newton_metre(BENCH_EI / 0.1) == pytest.approx(1.0, rel=1e-15)
    assert PAPER_BENCH.distributed_to_newton_per_metre(1.0) == pytest.approx(BENCH_EI / 1e-3, rel=1e-15)


@given(finite)
def test_length_round_trip(x: float) -> None:
    assert PAPER_BENCH.length_from_mm(PAPER_BENCH.length_to_mm(x)) == pytest.approx(x, rel=1e-12, abs=1e-12)
    assert PAPER_BENCH.length_to_mm(PAPER_BENCH.length_from_mm(x)) == pytest.approx(x, rel=1e-12, abs=1e-12)


@given(finite)
def test_force_round_trip(f: float) -> None:
    there_and_back = PAPER_BENCH.force_from_newton(PAPER_BENCH.force_to_newton(f))
    back_and_there = PAPER_BENCH.force_to_newton(PAPER_BENCH.force_from_newton(f))
    assert there_and_back == pytest.approx(f, rel=1e-12, abs=1e-12)
    assert back_and_there == pytest.approx(f, rel=1e-12, abs=1e-12)


@given(finite)
def test_moment_round_trip(m: float) -> None:
    back = PAPER_BENCH.moment_from_newton_metre(PAPER_BENCH.moment_to_newton_metre(m))
    assert back == pytest.approx(m, rel=1e-12, abs=1e-12)


def test_conversions_accept_arrays() -> None:
    x = np.array([0.0, 0.165, 0.3])
    mm = PAPER_BENCH.length_to_mm(x)
    assert isinstance(mm, np.ndarray)
    np.testing.assert_allclose(mm, [0.0, 16.5, 30.0], rtol=1e-12)
    np.testing.assert_allclose(PAPER_BENCH.length_from_mm(mm), x, rtol=1e-12)
    newtons = PAPER_BENCH.force_to_newton([1.0, -2.0])
    np.testing.assert_allclose(newtons, [0.0785833333, -0.1571666667], rtol=1e-9)


def test_scalar_conversions_return_float() -> None:
    assert type(PAPER_BENCH.length_to_mm(np.float64(0.3))) is float
    assert type(PAPER_BENCH.force_to_newton(1)) is float


def test_channel(paper_channel: CircularChannel) -> None:
    channel = PAPER_BENCH.channel(150.0)
    assert isinstance(channel, CircularChannel)
    assert channel.psi == pytest.approx(math.radians(150.0), rel=1e-15)
    assert channel.eta == pytest.approx(paper_channel.eta, rel=1e-15)
    assert channel.psi == pytest.approx(paper_channel.psi, rel=1e-15)


def test_from_rectangular_section_equals_direct() -> None:
    direct = PhysicalSetup(r_o=0.10, r_i=0.08, EI=BENCH_EI)
    assert direct.EI == pytest.approx(PAPER_BENCH.EI, rel=1e-15)
    assert direct.eta == PAPER_BENCH.eta


def test_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        PAPER_BENCH.r_o = 1.0  # type: ignore[misc]


def test_int_inputs_are_stored_as_float() -> None:
    setup = PhysicalSetup(r_o=1, r_i=np.float64(0.5), EI=2)
    assert all(type(v) is float for v in (setup.r_o, setup.r_i, setup.EI))


BAD_SETUPS = [
    # (kwargs, parameter named in the message, unit in the message)
    (dict(r_o=0.0, r_i=0.08, EI=1e-3), "r_o", "[m]"),
    (dict(r_o=-0.1, r_i=0.08, EI=1e-3), "r_o", "[m]"),
    (dict(r_o=math.nan, r_i=0.08, EI=1e-3), "r_o", "[m]"),
    (dict(r_o=math.inf, r_i=0.08, EI=1e-3), "r_o", "[m]"),
    (dict(r_o="0.1", r_i=0.08, EI=1e-3), "r_o", "[m]"),
    (dict(r_o=None, r_i=0.08, EI=1e-3), "r_o", "[m]"),
    (dict(r_o=True, r_i=0.08, EI=1e-3), "r_o", "[m]"),
    (dict(r_o=0.1, r_i=0.0, EI=1e-3), "r_i", "[m]"),
    (dict(r_o=0.1, r_i=-0.08, EI=1e-3), "r_i", "[m]"),
    (dict(r_o=0.1, r_i=0.1, EI=1e-3), "r_i", "[m]"),
    (dict(r_o=0.1, r_i=0.12, EI=1e-3), "r_i", "[m]"),
    (dict(r_o=0.1, r_i=math.nan, EI=1e-3), "r_i", "[m]"),
    (dict(r_o=0.1, r_i=0.08, EI=0.0), "EI", "[N·m²]"),
    (dict(r_o=0.1, r_i=0.08, EI=-1e-3), "EI", "[N·m²]"),
    (dict(r_o=0.1, r_i=0.08, EI=math.inf), "EI", "[N·m²]"),
    (dict(r_o=0.1, r_i=0.08, EI="stiff"), "EI", "[N·m²]"),
]


@pytest.mark.parametrize(("kwargs", "name", "unit"), BAD_SETUPS)
def test_bad_setup_raises(kwargs: dict[str, object], name: str, unit: str) -> None:
    with pytest.raises(ValueError, match=rf"^{name} .*{re.escape(unit)}"):
        PhysicalSetup(**kwargs)  # type: ignore[arg-type]


BENCH_SECTION = dict(r_o=0.10, r_i=0.08, E=205e9, b=0.046, h=0.1e-3)
BAD_SECTIONS = [
    ("r_o", 0.0, "[m]"),
    ("r_i", 0.10, "[m]"),
    ("E", 0.0, "[Pa]"),
    ("E", -205e9, "[Pa]"),
    ("E", math.nan, "[Pa]"),
    ("E", "205 GPa", "[Pa]"),
    ("b", 0.0, "[m]"),
    ("b", math.inf, "[m]"),
    ("h", 0.0, "[m]"),
    ("h", None, "[m]"),
    ("h", 0.05, "[m]"),  # thicker than wide: would bend about the other axis
    ("h", 0.03, "[m]"),  # thinner than b but thicker than the 2 cm gap
]


@pytest.mark.parametrize(("name", "value", "unit"), BAD_SECTIONS)
def test_bad_section_raises(name: str, value: object, unit: str) -> None:
    kwargs = {**BENCH_SECTION, name: value}
    with pytest.raises(ValueError, match=rf"^{name} .*{re.escape(unit)}"):
        PhysicalSetup.from_rectangular_section(**kwargs)  # type: ignore[arg-type]


def test_strip_thicker_than_gap_raises() -> None:
    with pytest.raises(ValueError, match=r"^h must be < r_o - r_i = 0\.02 \[m\]"):
        PhysicalSetup.from_rectangular_section(r_o=0.10, r_i=0.08, E=205e9, b=0.05, h=0.025)


@pytest.mark.parametrize(
    ("method", "value", "unit"),
    [
        ("length_to_mm", math.nan, "dimensionless"),
        ("length_from_mm", math.inf, "[mm]"),
        ("length_from_mm", "30 mm", "[mm]"),
        ("force_to_newton", None, "dimensionless"),
        ("force_from_newton", [1.0, math.nan], "[N]"),
        ("moment_to_newton_metre", ["a"], "dimensionless"),
    ],
)
def test_bad_conversion_input_raises(method: str, value: object, unit: str) -> None:
    with pytest.raises(ValueError, match=re.escape(unit)):
        getattr(PAPER_BENCH, method)(value)


def test_bad_channel_angle_raises() -> None:
    with pytest.raises(ValueError, match=r"psi_deg .*\[deg\]"):
        PAPER_BENCH.channel(360.0)
