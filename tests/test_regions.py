"""Patterns as sequences of contact regions (issue 16, items 4, 5 and 7).

Two coexisting contacts on the stenosis of docs/validation.md are compared with the independent
energy reference (tests/reference): two left points and a left line with a left point, frictionless,
B stuck, displacement control. With wall friction the same states are compared with the shooting
baseline over the same sequence, and the friction laws of every region are checked.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from reference import solve, vessel_stenosis

from elastica_nlp import Discretisation, Friction, Guess, Reference, Wall, solve_equilibrium
from elastica_nlp.channels import CentrelineChannel
from elastica_nlp.mechanics.builder import output_names, parameter_names
from elastica_nlp.mechanics.patterns import Contact, LineContact, Pattern, PointContact, Region, WallMode
from elastica_nlp.mechanics.shooting import shoot_sequence

OUTER, INNER = Wall.OUTER, Wall.INNER
POINT, LINE = Contact.POINT, Contact.LINE
STENOSIS = {"at": 0.5, "depth": 0.3, "length": 0.3}
#: grid of the comparisons with the reference: the NLP's RK4 error is ~1e-7 in F_A at 32 x 4
FINE = Discretisation(nodes=64, substeps=4)
#: B stuck (displacement control with a clamp that holds)
FRICTIONLESS = Friction(0.0, 10.0)


@pytest.fixture(scope="module")
def channel() -> CentrelineChannel:
    return CentrelineChannel.arc(150, radius=0.9, half_width=0.1, narrowing=STENOSIS)


def test_stenosis_is_the_references(channel) -> None:
    """The library's stenosis and the reference's vessel_stenosis() are one vessel: clamps, length,
    and the walls (the narrowed half-width) at the same points."""
    ves = vessel_stenosis()
    a, b = channel.clamp_a, channel.clamp_b
    assert (a.x, a.y) == pytest.approx((ves.clamp_a.x, ves.clamp_a.y), abs=1e-14)
    assert (b.x, b.y) == pytest.approx((ves.clamp_b.x, ves.clamp_b.y), abs=1e-14)
    assert a.theta == pytest.approx(ves.clamp_a.theta, abs=1e-14)
    assert b.theta == pytest.approx(ves.clamp_b.theta, abs=1e-14)
    assert channel.s_b0 == pytest.approx(ves.l_ref, abs=1e-13)
    for side, wall in ((1, OUTER), (-1, INNER)):
        w = np.asarray(ves.channel.wall(np.linspace(0.1, 2.2, 9), side))
        gaps = channel.clearance(w[:, 0], w[:, 1], wall)
        assert np.max(np.abs(gaps)) < 1e-10


# -- the pattern values ---------------------------------------------------------------------------------
def test_region_sequences_of_length_0_and_1_are_todays_patterns() -> None:
    assert Pattern.of([]) == Pattern.free()
    assert Pattern.of([Region(OUTER, POINT)]) == Pattern.point("outer")
    assert isinstance(Pattern.of([("inner", "line")]), LineContact)
    assert isinstance(Pattern.of([("inner", "point")]), PointContact)
    two = Pattern.of([Region("outer", "line"), Region("inner", "point")])
    assert two.regions == (Region(OUTER, LINE), Region(INNER, POINT))
    assert (two.contact, two.wall, two.n_segments) == (LINE, OUTER, 3)
    assert pickle.loads(pickle.dumps(two)) == two
    assert hash(two) == hash(Pattern.of(two.regions)) and two != Pattern.line("outer")


@pytest.mark.parametrize(("kind", "message"), [("none", "'point' or a 'line'"), ("arc", "region kind")])
def test_region_refuses_other_kinds(kind: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Region(OUTER, kind)


def test_names_of_regions_after_the_first(channel) -> None:
    """Region k >= 1 names its outputs and rolling reference with the suffix _{k+1}, after today's."""
    three = Pattern.of([Region(OUTER, POINT)] * 3)
    names = output_names(three)
    assert names[: len(output_names(None))] == output_names(Pattern.point("outer"))
    assert {"R_C_2", "s_C_3", "S_3", "L_CD_2"} <= set(names)
    params = parameter_names(channel, three)
    assert params[-2:] == ("S_ref_2", "S_ref_3")
    assert params[:-2] == parameter_names(channel)


@pytest.mark.parametrize(
    ("event", "after"),
    [
        ("separation", [Region(INNER, LINE)]),
        ("separation@1", [Region(OUTER, POINT)]),
        ("point_to_line", [Region(OUTER, LINE), Region(INNER, LINE)]),
        ("line_to_point@1", [Region(OUTER, POINT), Region(INNER, POINT)]),
        ("contact_inner@span1", [Region(OUTER, POINT), Region(INNER, POINT), Region(INNER, LINE)]),
        ("contact_outer@span0", [Region(OUTER, POINT), Region(OUTER, POINT), Region(INNER, LINE)]),
        ("release_C@1", None),
        ("merge@span1", None),
        ("slide_fwd", None),
    ],
)
def test_successors_geometry_decides(event: str, after) -> None:
    pat = Pattern.of([Region(OUTER, POINT), Region(INNER, LINE)])
    assert pat.after(event) == (None if after is None else Pattern.of(after))


def test_reference_slips() -> None:
    assert Reference() == Reference(0.0, 0.0) and Reference().slips == (0.0,)
    r = Reference(slips=(0.25, -0.5), dl_B=0.1)
    assert (r.slip, r.slip_of(1), r.slip_of(2)) == (0.25, -0.5, 0.0)
    with pytest.raises(ValueError, match="differs from slips"):
        Reference(slip=0.1, slips=(0.2, 0.3))


# -- against the independent reference ---------------------------------------------------------------
def _guess(eq) -> tuple[Guess, Pattern]:
    """A guess from the reference's equilibrium: its shape, clamp loads, contact positions and forces."""
    s = np.linspace(0.0, eq.length, 4001)
    xyth = eq.shape(s)
    M = np.gradient(xyth[:, 2], s)

    def shape(q):
        q = np.asarray(q, float)
        return np.stack([np.interp(q, s, c) for c in (xyth[:, 2], xyth[:, 0], xyth[:, 1], M)])

    vals = {"M_A": eq.m_a, "Q_A": eq.q_a, "F_A": eq.f_a, "dl_A": eq.dl, "dl_B": 0.0, "s_B": eq.length}
    regions = []
    for k, c in enumerate(eq.contacts):
        sfx = "" if k == 0 else f"_{k + 1}"
        vals.update({"s_C" + sfx: c.s_from, "T_C" + sfx: 0.0, "mu" + sfx: 0.0})
        if c.line:
            vals.update({"s_D" + sfx: c.s_to, "L_CD" + sfx: c.s_to - c.s_from, "R_C" + sfx: c.r_c})
            vals.update({"R_D" + sfx: c.r_d, "P_CR" + sfx: c.axial})
        else:
            vals["R_C" + sfx] = c.force
        regions.append(Region(OUTER if c.side == 1 else INNER, LINE if c.line else POINT))
    return Guess(vals, shape), Pattern.of(regions)


@pytest.fixture(scope="module", params=[0.158, 0.18], ids=["two_points", "line_and_point"])
def state(request, channel):
    """(reference equilibrium, NLP result) at Delta_l = 0.158 (two left points, between 0.1553 and
    0.1612) and 0.18 (a left line and a left point, between 0.1613 and 0.1958)."""
    eq = solve(vessel_stenosis(), request.param)
    guess, pat = _guess(eq)
    r = solve_equilibrium(
        channel, FRICTIONLESS, pattern=pat, control="displacement", value=request.param,
        clamp_mode="stick", guess=guess, discretisation=FINE,
    )  # fmt: skip
    return eq, r


def test_two_contacts_against_the_reference(state) -> None:
    eq, r = state
    assert r.success and len(r.pattern.regions) == 2
    assert r.pattern.regions == tuple(Region(OUTER, LINE if c.line else POINT) for c in eq.contacts)
    v = r.values
    assert v["F_A"] == pytest.approx(eq.f_a, abs=1e-7)
    assert v["M_A"] == pytest.approx(eq.m_a, abs=1e-7)
    for k, c in enumerate(eq.contacts):
        sfx = "" if k == 0 else f"_{k + 1}"
        assert v["s_C" + sfx] == pytest.approx(c.s_from, abs=1e-7)
        if c.line:
            assert v["s_D" + sfx] == pytest.approx(c.s_to, abs=1e-7)
            assert v["R_C" + sfx] == pytest.approx(c.r_c, abs=1e-7)
            assert v["R_D" + sfx] == pytest.approx(c.r_d, abs=1e-7)
        else:
            assert v["R_C" + sfx] == pytest.approx(c.force, abs=1e-7)


def test_frictionless_invariants(state) -> None:
    """H = M^2/2 - P is one constant along the whole rod without friction (residuals per span and
    across each region), the regions are in order, and both walls are clear in every span."""
    _, r = state
    ver = r.verification
    assert {"energy@span0", "energy@span1", "energy@span2", "energy_jump", "energy_jump_2"} <= set(
        ver.residuals
    )
    assert max(v for k, v in ver.residuals.items() if k.startswith("energy")) < 1e-9
    assert min(v for k, v in ver.margins.items() if k.startswith("span_length")) > 0
    assert len(ver.span_clearances) == 6 and min(ver.span_clearances.values()) > 0


def test_events_name_every_region_and_span(state, channel) -> None:
    _, r = state
    e = r.pattern.events(r.values, r.verification, r.wall_modes, 0.0, channel)
    assert {"separation@1", "contact_outer@span1", "contact_inner@span2", "merge@span1"} <= set(e)
    first = "line_to_point" if r.pattern.regions[0].kind is LINE else "point_to_line"
    assert first in e
    assert all(val >= 0 for val in e.values()), e
    assert e["separation@1"] == r.values["R_C_2"]


def test_warm_resolve_takes_no_iterations(state, channel) -> None:
    """Re-solving at the converged point from its own primal-dual solution converges at once."""
    _, r = state
    again = r.solve_again(guess=r)
    assert again.success and again.iterations <= 1
    assert again.values["F_A"] == pytest.approx(r.values["F_A"], abs=1e-12)


# -- friction ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def rolling(state, channel):
    """The state with wall friction mu_l = 0.3, both regions rolling on references 1e-3 apart from
    their frictionless slips (a small step in the material labels)."""
    _, r0 = state
    slips = tuple(r0.values[f"S{'' if k == 0 else f'_{k + 1}'}"] - 1e-3 for k in range(2))
    return solve_equilibrium(
        channel, Friction(0.3, 10.0), pattern=r0.pattern, control="displacement", value=r0.value,
        clamp_mode="stick", wall_modes=(WallMode.ROLL, WallMode.ROLL), reference=Reference(slips=slips),
        guess=r0.to_guess(), discretisation=FINE, raise_on_failure=False,
    )  # fmt: skip


def test_rolling_keeps_each_regions_slip(rolling) -> None:
    r = rolling
    assert r.wall_modes == (WallMode.ROLL, WallMode.ROLL)
    assert r.values["S"] == pytest.approx(r.reference.slips[0], abs=1e-10)
    assert r.values["S_2"] == pytest.approx(r.reference.slips[1], abs=1e-10)
    if r.success:
        assert r.verification.margins["wall_cone"] >= 0 and r.verification.margins["wall_cone_2"] >= 0


def test_friction_against_shooting(rolling, channel) -> None:
    """The NLP with friction against the shooting baseline over the same sequence and modes."""
    r = rolling
    sh = shoot_sequence(
        channel, r.friction, regions=r.pattern.regions, wall_modes=r.wall_modes, control="displacement",
        value=r.value, slip_refs=r.reference.slips, guess=dict(r.values),
    )  # fmt: skip
    assert sh.success, sh.message
    for k in ("F_A", "M_A", "Q_A", "s_C", "R_C", "T_C", "s_C_2", "R_C_2", "T_C_2", "P_B", "Q_B"):
        assert r.values[k] == pytest.approx(sh.values[k], abs=1e-7), k


def test_sliding_regions(state, channel) -> None:
    """Both regions sliding forwards: the sliding law of every region (T = mu_l R at a point, mu = mu_l
    along a line), the capstan law along the line checked by the verification's own integration,
    and the NLP against shooting."""
    _, r0 = state
    modes = (WallMode.SLIDE_FWD, WallMode.SLIDE_FWD)
    fr = Friction(0.3, 10.0)
    r = solve_equilibrium(
        channel, fr, pattern=r0.pattern, control="displacement", value=r0.value, clamp_mode="stick",
        wall_modes=modes, reference=Reference.handed_on(r0), guess=r0.to_guess(), discretisation=FINE,
        raise_on_failure=False,
    )  # fmt: skip
    assert r.verification.accurate, r.message
    for k in range(2):
        sfx = "" if k == 0 else f"_{k + 1}"
        assert r.verification.residuals["sliding_law" + sfx] < 1e-12
        if r.pattern.regions[k].kind is LINE:
            assert r.values["mu" + sfx] == pytest.approx(0.3, abs=1e-12)
            assert r.verification.residuals["line_end_u" + sfx] < 1e-8  # the capstan law integrated
    sh = shoot_sequence(
        channel, fr, regions=r.pattern.regions, wall_modes=modes, control="displacement", value=r.value,
        guess=dict(r.values),
    )  # fmt: skip
    assert sh.success, sh.message
    for key in ("F_A", "M_A", "R_C", "R_C_2", "s_C_2"):
        assert r.values[key] == pytest.approx(sh.values[key], abs=1e-7), key


def test_mesh_convergence_order_four(channel) -> None:
    """The NLP's error against the shooting baseline falls as (nodes x substeps)^-4 (RK4)."""
    eq = solve(vessel_stenosis(), 0.18)
    guess, pat = _guess(eq)
    errs = []
    grids = [(12, 2), (24, 2), (48, 2)]
    for nodes, sub in grids:
        r = solve_equilibrium(
            channel, FRICTIONLESS, pattern=pat, control="displacement", value=0.18, clamp_mode="stick",
            guess=guess, discretisation=Discretisation(nodes=nodes, substeps=sub), raise_on_failure=False,
        )  # fmt: skip
        assert r.status in ("Newton_Converged", "Solve_Succeeded"), r.message  # coarse: verified or not
        errs.append(abs(r.values["F_A"] - eq.f_a))
    slopes = np.diff(np.log(errs)) / np.diff(np.log([n * m for n, m in grids]))
    assert np.all(slopes < -3.5), (errs, slopes)
    assert math.isfinite(errs[-1])


# -- saved states --------------------------------------------------------------------------------------
def test_sequence_state_round_trip(state, channel) -> None:
    """A two-region state is written as state/3 and read back bit for bit (and verified again)."""
    import json

    from elastica_nlp.mechanics.state import SEQUENCE_FORMAT, result_from_state, result_to_state

    _, r = state
    d = json.loads(json.dumps(result_to_state(r)))
    assert d["format"] == SEQUENCE_FORMAT and "pattern" not in d
    assert d["regions"] == [x.to_dict() for x in r.pattern.regions]
    back = result_from_state(d, channel, FRICTIONLESS)
    assert back.pattern == r.pattern and back.wall_modes == r.wall_modes and back.reference == r.reference
    assert all(
        back.values[k] == v or (math.isnan(v) and math.isnan(back.values[k])) for k, v in r.values.items()
    )
    bad = dict(d, wall_modes=d["wall_modes"][:1])
    with pytest.raises(ValueError, match="one mode per region"):
        result_from_state(bad, channel, FRICTIONLESS)
    bad = dict(d, reference={"slip": 0.0, "dl_B": 0.0})
    with pytest.raises(ValueError, match="slips"):
        result_from_state(bad, channel, FRICTIONLESS)
