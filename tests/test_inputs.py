"""Validation of the frozen input objects in elastica_nlp.model.inputs."""

from __future__ import annotations

import dataclasses
import math
import re
from contextlib import AbstractContextManager

import numpy as np
import pytest

from elastica_nlp.model.inputs import CircularChannel, Discretisation, Friction, SolverOptions, Wall

NON_FINITE_OR_NOT_NUMBERS = [math.nan, math.inf, -math.inf, "0.5", None, True, [0.5]]


def _raises_naming(name: str, unit: str) -> AbstractContextManager[pytest.ExceptionInfo[ValueError]]:
    """Expect a ValueError whose message starts with the parameter and contains the unit."""
    return pytest.raises(ValueError, match=rf"^{re.escape(name)} .*{re.escape(unit)}")


# --- CircularChannel -------------------------------------------------------------------------


@pytest.mark.parametrize("eta", [0.0, 1.0, -0.1, 1.5, *NON_FINITE_OR_NOT_NUMBERS])
def test_channel_bad_eta(eta: object) -> None:
    with _raises_naming("eta", "[dimensionless, r_i/r_o]"):
        CircularChannel(psi=math.radians(150.0), eta=eta)  # type: ignore[arg-type]


@pytest.mark.parametrize("psi", [0.0, 2 * math.pi, -1.0, 7.0, *NON_FINITE_OR_NOT_NUMBERS])
def test_channel_bad_psi(psi: object) -> None:
    with _raises_naming("psi", "[rad]"):
        CircularChannel(psi=psi, eta=0.8)  # type: ignore[arg-type]


@pytest.mark.parametrize("psi_deg", [0.0, 360.0, -10.0, 400.0, *NON_FINITE_OR_NOT_NUMBERS])
def test_channel_bad_psi_deg(psi_deg: object) -> None:
    with _raises_naming("psi_deg", "[deg]"):
        CircularChannel.from_degrees(psi_deg, 0.8)  # type: ignore[arg-type]


def test_channel_range_message_gives_range() -> None:
    expected = "eta must lie in (0, 1) [dimensionless, r_i/r_o], got 1.2"
    with pytest.raises(ValueError, match=re.escape(expected)):
        CircularChannel(psi=1.0, eta=1.2)


def test_channel_good(paper_channel: CircularChannel) -> None:
    assert paper_channel.psi == pytest.approx(5 * math.pi / 6, rel=1e-15)
    assert paper_channel.psi_deg == pytest.approx(150.0, rel=1e-15)
    assert paper_channel.eta == 0.8
    assert paper_channel.radius(Wall.OUTER) == 1.0
    assert paper_channel.radius(Wall.INNER) == 0.8
    # eq. (13): clamp B at ((1+eta) sin(psi/2), 0); initial arc length psi (1+eta)/2
    # (the pose of B also carries its tangent angle -psi/2, eq. 15)
    b = (1.8 * math.sin(5 * math.pi / 12), 0.0, -5 * math.pi / 12)
    assert paper_channel.clamp_b == pytest.approx(b, rel=1e-15)
    assert paper_channel.s_b0 == pytest.approx(0.9 * 5 * math.pi / 6, rel=1e-15)


def test_channel_coerces_to_float() -> None:
    channel = CircularChannel(psi=np.float64(2.0), eta=np.float32(0.5))
    assert type(channel.psi) is float
    assert type(channel.eta) is float
    assert type(CircularChannel.from_degrees(90, 0.5).psi) is float


def test_channel_frozen(paper_channel: CircularChannel) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper_channel.eta = 0.5  # type: ignore[misc]


# --- Friction --------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["mu_wall", "mu_clamp"])
@pytest.mark.parametrize("value", [-0.1, -1e-12, *NON_FINITE_OR_NOT_NUMBERS])
def test_friction_bad(name: str, value: object) -> None:
    with _raises_naming(name, "[dimensionless]"):
        Friction(**{name: value})  # type: ignore[arg-type]


def test_friction_good(paper_friction: Friction, frictionless: Friction) -> None:
    assert (paper_friction.mu_wall, paper_friction.mu_clamp) == (0.5, 1.0)
    assert (frictionless.mu_wall, frictionless.mu_clamp) == (0.0, 1.0)
    assert Friction() == frictionless
    assert type(Friction(mu_wall=0, mu_clamp=1).mu_wall) is float


def test_friction_frozen(paper_friction: Friction) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper_friction.mu_wall = 0.0  # type: ignore[misc]


# --- Discretisation --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(nodes=0), "nodes"),
        (dict(nodes=1), "nodes"),
        (dict(nodes=-4), "nodes"),
        (dict(nodes=24.0), "nodes"),
        (dict(nodes=2.5), "nodes"),
        (dict(nodes="24"), "nodes"),
        (dict(nodes=None), "nodes"),
        (dict(nodes=True), "nodes"),
        (dict(substeps=0), "substeps"),
        (dict(substeps=3.0), "substeps"),
        (dict(substeps=math.nan), "substeps"),
    ],
)
def test_discretisation_bad(kwargs: dict[str, object], name: str) -> None:
    with _raises_naming(name, "[count]"):
        Discretisation(**kwargs)  # type: ignore[arg-type]


def test_discretisation_good() -> None:
    d = Discretisation(nodes=2, substeps=1)
    assert (d.nodes, d.substeps, d.order) == (2, 1, 4)
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.nodes = 10  # type: ignore[misc]


# --- SolverOptions ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "name", "unit"),
    [
        (dict(tol=0.0), "tol", "[dimensionless]"),
        (dict(tol=-1e-8), "tol", "[dimensionless]"),
        (dict(tol=0.1), "tol", "[dimensionless]"),
        (dict(tol=math.nan), "tol", "[dimensionless]"),
        (dict(tol="1e-8"), "tol", "[dimensionless]"),
        (dict(verify_tol=0.0), "verify_tol", "[dimensionless]"),
        (dict(verify_tol=1.0), "verify_tol", "[dimensionless]"),
        (dict(verify_tol=math.inf), "verify_tol", "[dimensionless]"),
        (dict(complementarity_relax=0.0), "complementarity_relax", "[dimensionless]"),
        (dict(complementarity_relax=0.5), "complementarity_relax", "[dimensionless]"),
        (dict(complementarity_relax=None), "complementarity_relax", "[dimensionless]"),
        (dict(max_iter=0), "max_iter", "[count]"),
        (dict(max_iter=300.0), "max_iter", "[count]"),
        (dict(max_iter=True), "max_iter", "[count]"),
        (dict(print_level=-1), "print_level", "[count]"),
        (dict(print_level=5.0), "print_level", "[count]"),
    ],
)
def test_solver_options_bad(kwargs: dict[str, object], name: str, unit: str) -> None:
    with _raises_naming(name, unit):
        SolverOptions(**kwargs)  # type: ignore[arg-type]


def test_solver_options_good() -> None:
    opts = SolverOptions(tol=1e-2, max_iter=1, verify_tol=0.5, complementarity_relax=1e-2, print_level=0)
    assert opts.tol == 1e-2
    SolverOptions()  # the defaults are valid
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.tol = 1e-8  # type: ignore[misc]


# --- Wall ------------------------------------------------------------------------------------


def test_wall_signs() -> None:
    assert Wall.OUTER.eps == 1
    assert Wall.INNER.eps == -1
    assert Wall("outer") is Wall.OUTER


# --- issue 7: ranges that say why -------------------------------------------------------------


@pytest.mark.parametrize("psi_deg", [180.0, 181.0, 300.0])
def test_span_angle_from_180_deg_is_refused_with_the_reason(psi_deg: float) -> None:
    with pytest.raises(ValueError, match=r"^psi_deg must lie in \(0, 180\) \[deg\], got .*: the clamps hold"):
        CircularChannel.from_degrees(psi_deg, 0.8)
    with pytest.raises(ValueError, match=r"^psi must lie in \(0, 3\.14159\) \[rad\].*perpendicular"):
        CircularChannel(psi=math.radians(psi_deg), eta=0.8)


def test_channel_keeps_the_degrees_it_was_built_from() -> None:
    ch = CircularChannel.from_degrees(120.0, 0.8)
    assert ch.psi_deg == 120.0 and math.degrees(ch.psi) != 120.0  # 119.99999999999999
    assert ch == CircularChannel(psi=math.radians(120.0), eta=0.8)  # equality by psi alone
    assert CircularChannel(psi=1.0, eta=0.5).psi_deg == math.degrees(1.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(nodes=513), r"^nodes must be an integer in \[2, 512\] \[count\], got 513: finer grids"),
        (dict(nodes=10**20), r"^nodes must be an integer in \[2, 512\]"),
        (dict(substeps=33), r"^substeps must be an integer in \[1, 32\] \[count\], got 33"),
    ],
)
def test_grid_has_a_practical_maximum(kwargs: dict[str, int], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        Discretisation(**kwargs)
    assert Discretisation(nodes=512, substeps=32).nodes == 512


def test_solver_options_print_level_is_ipopts() -> None:
    with pytest.raises(ValueError, match=r"^print_level must be an integer in \[0, 12\]"):
        SolverOptions(print_level=13)
