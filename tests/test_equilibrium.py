"""The equilibrium NLP alone: closed forms, warm start, complementarity, failures.

References are closed-form limits and physical invariants, never the code's own output; the
comparison with the independent shooting baseline is in test_nlp_vs_shooting.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastica_nlp import (
    CircularChannel,
    Control,
    EquilibriumError,
    Friction,
    Pattern,
    Reference,
    Stepper,
    WallMode,
    load_unload,
    solve_equilibrium,
)

PSI150 = CircularChannel.from_degrees(150.0, 0.8)
MU0 = Friction(mu_wall=0.0, mu_clamp=1.0)
MU05 = Friction(mu_wall=0.5, mu_clamp=1.0)
#: discretisation error of the default Discretisation (RK4, 24 x 3 steps per segment), measured
#: in test_convergence.py; closed forms are checked to this level
DISC_TOL = 1e-7


@pytest.mark.parametrize("ctrl", ["force", "displacement"])
def test_zero_input_is_mid_radius_arc(ctrl):
    """F_A = 0 (or Delta_l_A = 0): the mid-radius arc, M = -2/(1+eta), zero force (docs/model.md,
    "Geometry")."""
    r = solve_equilibrium(PSI150, MU05, pattern=Pattern.free(), control=ctrl, value=0.0)
    assert r.success
    assert r["M_A"] == pytest.approx(-2 / 1.8, abs=DISC_TOL)
    assert abs(r["Q_A"]) < 1e-10 and abs(r["F_A"]) < 1e-9
    assert abs(r["dl"]) < DISC_TOL
    ox, oy = PSI150.centre
    radius = np.hypot(r.shape.x - ox, r.shape.y - oy)
    np.testing.assert_allclose(radius, 0.9, atol=DISC_TOL)
    np.testing.assert_allclose(r.shape.M, -2 / 1.8, atol=DISC_TOL)


@pytest.mark.parametrize("F", [-0.3, -0.1, 0.1, 0.2])
def test_free_rod_force_parallel_to_AB(F):
    """No wall contact: the internal force is parallel to AB, so P_B/Q_B = cot(psi/2) to 1e-8,
    and the deformation is symmetric (Q_B = Q_A, P_B = F_A)."""
    r = solve_equilibrium(PSI150, MU05, pattern=Pattern.free(), control="force", value=F)
    assert r.success
    assert r["P_B"] / r["Q_B"] == pytest.approx(1 / math.tan(PSI150.psi / 2), abs=1e-8)
    assert r["Q_B"] == pytest.approx(r["Q_A"], abs=1e-8)
    assert r["P_B"] == pytest.approx(F, abs=1e-8)
    assert r["Q_A"] == pytest.approx(F * math.tan(PSI150.psi / 2), abs=1e-8)


@pytest.fixture(scope="module")
def frictionless_cycle():
    return load_unload(PSI150, MU0, direction="push")


@pytest.fixture(scope="module")
def friction_cycle():
    return load_unload(PSI150, MU05, direction="push")


def test_frictionless_point_contact_symmetric(frictionless_cycle):
    """A frictionless point contact sits at the wall midpoint and the shape is mirror-symmetric."""
    pts = [r for r in frictionless_cycle.results if r.pattern == Pattern.point("outer") and r["R_C"] > 0.1]
    assert len(pts) >= 3
    for r in pts:
        assert abs(r["theta_C"]) < 1e-8
        assert r["s_C"] == pytest.approx(r["s_B"] / 2, abs=1e-8)
        assert abs(r["T_C"]) < 1e-12
        assert r["Q_B"] == pytest.approx(r["Q_A"], abs=1e-8)
        # mirror symmetry about the bisector x = x_B / 2: theta(s_B - s) = -theta(s)
        s = np.linspace(0, r["s_B"], 41)
        th = r.shape(s)[0]
        np.testing.assert_allclose(th, -th[::-1], atol=1e-7)


def test_frictionless_line_contact_symmetric(frictionless_cycle):
    """Frictionless line contact: theta_D = -theta_C, R_C = R_D, M = -1 on the contact (eq. 41)."""
    lines = [
        r for r in frictionless_cycle.results if r.pattern == Pattern.line("outer") and r["theta_C"] > 1e-3
    ]
    assert lines
    for r in lines:
        assert r["theta_D"] == pytest.approx(-r["theta_C"], abs=1e-8)
        assert r["R_C"] == pytest.approx(r["R_D"], abs=1e-7)
        assert r["M_C"] == pytest.approx(-1.0, abs=1e-9)


@pytest.mark.parametrize("wall_mode", ["roll", "slide+"])
def test_warm_start_at_converged_point_takes_at_most_one_iteration(friction_cycle, wall_mode):
    """Warm start (docs/model.md, "Numerical method"): re-solving at a converged point with its
    primal-dual solution."""
    r = next(
        x
        for x in friction_cycle.results
        if x.pattern.contact.value == "point" and x.wall_mode.value == wall_mode
    )
    again = solve_equilibrium(
        PSI150,
        MU05,
        pattern=r.pattern,
        control=r.control,
        value=r.value,
        reference=r.reference,
        wall_mode=r.wall_mode,
        clamp_mode=r.clamp_mode,
        guess=r,
    )
    assert again.success
    assert again.iterations <= 1
    for k in ("M_A", "Q_A", "dl_A", "R_C", "T_C", "s_C"):
        assert again[k] == pytest.approx(r[k], abs=1e-10)


def test_small_step_takes_few_iterations(friction_cycle):
    r = next(
        x
        for x in friction_cycle.results
        if x.pattern.contact.value == "line" and x.wall_mode is WallMode.SLIDE_FWD
    )
    nxt = solve_equilibrium(
        PSI150,
        MU05,
        pattern=r.pattern,
        control="force",
        value=r.value + 1e-3,
        reference=Reference(r["S"], r["dl_B"]),
        wall_mode=r.wall_mode,
        guess=r,
    )
    assert nxt.success and nxt.iterations <= 4


def test_complementarity_decides_rolling_and_sliding(friction_cycle):
    """With no friction mode given, the relaxed complementarity NLP picks the same rolling or
    sliding state as the stepper's event-located path, and the polished values agree."""
    res = friction_cycle.results
    ev = {id(e.result) for e in friction_cycle.events}
    checked = set()
    for prev, r in zip(res, res[1:], strict=False):
        if r.pattern.contact.value == "none" or id(r) in ev or prev.pattern != r.pattern or id(prev) in ev:
            continue
        d = solve_equilibrium(
            PSI150,
            MU05,
            pattern=r.pattern,
            control="force",
            value=r.value,
            reference=r.reference,
            guess=prev,
        )
        assert d.success
        assert d.wall_mode is r.wall_mode, (r.value, r.label, d.label)
        assert any(s[0] == "decide" for s in d.solves)
        for k in ("M_A", "Q_A", "dl_A", "R_C", "T_C", "theta_C"):
            assert d[k] == pytest.approx(r[k], abs=1e-8)
        checked.add((r.pattern.contact.value, r.wall_mode.value))
    assert {
        ("point", "roll"),
        ("point", "slide+"),
        ("line", "slide+"),
        ("line", "roll"),
        ("point", "slide-"),
    } <= checked


def test_displacement_control_decides_clamp_slip():
    """Past Delta_l_max the clamp complementarity makes B slip: Delta_l stays at the limit and
    |P_B| = mu_B |Q_B|."""
    st = Stepper(PSI150, MU05, control="displacement")
    state = st.init()
    out = st.step(state, 0.2)
    r = out.state.result
    assert r.clamp_mode.value == "slip+"
    assert r["dl"] == pytest.approx(0.17395, abs=1e-4)
    assert r["P_B"] == pytest.approx(abs(r["Q_B"]), abs=1e-8)
    # and the deciding NLP, from the state just before, finds the same slip
    prev = next(x for x in reversed(out.results) if x.clamp_mode.value == "stick")
    d = solve_equilibrium(
        PSI150,
        MU05,
        pattern=r.pattern,
        control="displacement",
        value=0.2,
        reference=r.reference,
        wall_mode=r.wall_mode,
        guess=r,
    )
    assert d.clamp_mode.value == "slip+" and d["dl_B"] == pytest.approx(r["dl_B"], abs=1e-8)
    assert prev["dl_B"] == 0.0


def test_wrong_mode_fails_verification(friction_cycle):
    """The verification can fail: forcing rolling where the path slides violates the friction cone."""
    r = next(
        x
        for x in friction_cycle.results
        if x.pattern.contact.value == "line" and x.wall_mode is WallMode.SLIDE_FWD and x.value > 3.0
    )
    bad = solve_equilibrium(
        PSI150,
        MU05,
        pattern=r.pattern,
        control="force",
        value=r.value,
        reference=Reference(r["S"] - 0.01, 0.0),
        wall_mode="roll",
        guess=r,
        raise_on_failure=False,
    )
    assert not bad.success
    assert any("friction cone" in v for v in bad.verification.violations)
    with pytest.raises(EquilibriumError) as exc:
        solve_equilibrium(
            PSI150,
            MU05,
            pattern=r.pattern,
            control="force",
            value=r.value,
            reference=Reference(r["S"] - 0.01, 0.0),
            wall_mode="roll",
            guess=r,
        )
    assert exc.value.result is not None and not exc.value.result.success


def test_force_beyond_clamp_capacity_is_a_failure(frictionless_cycle):
    """Force control beyond the slip of B has no equilibrium: reported, never returned as one."""
    r = frictionless_cycle.results[-1]
    top = max(frictionless_cycle.results, key=lambda x: x["F_A"])
    with pytest.raises(EquilibriumError, match="clamp B cannot hold"):
        solve_equilibrium(
            PSI150, MU0, pattern=top.pattern, control="force", value=top["F_A"] + 0.3, guess=top
        )
    assert r.success


def test_infeasible_length_is_reported():
    """A length the channel cannot hold without wall contact is a failure, not an equilibrium."""
    res = solve_equilibrium(
        PSI150,
        MU05,
        pattern=Pattern.free(),
        control="displacement",
        value=0.6,
        clamp_mode="stick",
        raise_on_failure=False,
    )
    assert not res.success
    assert res.message != "verified equilibrium"
    with pytest.raises(EquilibriumError):
        solve_equilibrium(
            PSI150, MU05, pattern=Pattern.free(), control="displacement", value=0.6, clamp_mode="stick"
        )


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"value": float("nan")}, "F_A"),
        ({"value": float("inf")}, "F_A"),
        ({"value": "1"}, "F_A"),
        ({"value": 0.1, "clamp_mode": "slip+"}, "force control needs clamp B stuck"),
        ({"value": 0.1, "wall_mode": "sideways"}, "sideways"),
        ({"value": 0.1, "control": "torque"}, "torque"),
    ],
)
def test_bad_arguments_raise(kwargs, match):
    args = {"pattern": Pattern.free(), "control": "force"}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        solve_equilibrium(PSI150, MU05, **args)


def test_pattern_validation():
    with pytest.raises(ValueError, match="needs a wall"):
        Pattern("point")
    with pytest.raises(ValueError, match="takes no wall"):
        Pattern("none", "outer")
    with pytest.raises(ValueError):
        Pattern.line("sideways")


def test_control_enum_roundtrip():
    assert Control("force") is Control.FORCE
