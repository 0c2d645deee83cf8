"""Where every path starts (issue 16, item 1): :meth:`Stepper.start`.

On today's channels the clamps mirror each other and the rod at Delta_l = 0 is the force-free
reference arc: the start is exactly ``init(0.0)``. On issue 16's S-bend it is loaded: the start is
the clamped elastica of the centreline's length, solved with B stuck, against the independent
energy reference (tests/reference, docs/validation.md "Independent energy reference for contacts
anywhere"); force control continues from its F_A, and a clamp that cannot hold it is an error
naming |P_B|/|Q_B| and mu_B.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference import follow, solve, vessel_s_bend

from elastica_nlp import (
    CircularChannel,
    Discretisation,
    EventKey,
    Friction,
    Stepper,
    StepperError,
    displacement_history,
)
from elastica_nlp.channels import CentrelineChannel, EllipticChannel
from elastica_nlp.stepping.loading import load

FRICTIONLESS = Friction(0.0, 1.0)


def _s_bend() -> CentrelineChannel:
    """Issue 16's S: from (0, 0) at 60 deg, an arc of radius 1.5 turning by -60 deg, then one of
    radius 1.2 turning by +120 deg; half-width 0.1 (L_ref: the centreline's length)."""
    return CentrelineChannel.from_segments(
        start=(0.0, 0.0, 60.0),
        segments=[{"radius": 1.5, "turn_deg": -60.0}, {"radius": 1.2, "turn_deg": 120.0}],
        half_width=0.1,
    )


def _bits(values: dict) -> dict:
    """The values bit for bit (NaN, not applicable, equal to itself)."""
    return {k: float(v).hex() for k, v in values.items()}


@pytest.fixture(scope="module")
def s_bend() -> CentrelineChannel:
    return _s_bend()


@pytest.fixture(scope="module")
def s_bend_reference():
    """The independent reference's start state of the same S (frictionless, B stuck)."""
    return solve(vessel_s_bend(), 0.0)


@pytest.mark.parametrize(
    "channel",
    [
        CircularChannel.from_degrees(150.0, 0.8),
        EllipticChannel(150.0, 0.8, 1.1),
        CentrelineChannel.arc(140.0, 0.9, 0.12, narrowing={"at": 0.3, "depth": 0.5, "length": 0.2}),
    ],
    ids=["circle", "ellipse", "centreline"],
)
@pytest.mark.parametrize("control", ["force", "displacement"])
def test_start_is_the_unloaded_init_on_todays_channels(channel, control) -> None:
    """Mirrored clamps: the start is init(0.0), bit for bit, the rod unloaded."""
    assert channel.reference_is_force_free
    fr = Friction(0.5, 1.0)
    a = Stepper(channel, fr, control=control).start().result
    b = Stepper(channel, fr, control=control).init(0.0).result
    assert _bits(a.values) == _bits(b.values)
    assert (a.pattern, a.value, a.reference) == (b.pattern, b.value, b.reference)
    assert abs(a.values["F_A"]) < 1e-8 and a.value == 0.0  # unloaded, to the solver tolerance


def test_start_keeps_the_sign_of_a_zero_and_refuses_another_input() -> None:
    st = Stepper(CircularChannel.from_degrees(150.0, 0.8), FRICTIONLESS, control="displacement")
    assert math.copysign(1.0, st.start(-0.0).input) == -1.0
    with pytest.raises(ValueError, match=r"a path starts at input 0 .* got 0\.1"):
        st.start(0.1)


def test_loaded_start_agrees_with_the_energy_reference(s_bend, s_bend_reference) -> None:
    """The S's rod at Delta_l = 0 (free of the walls, loaded): F_A, M_A and |P_B|/|Q_B| converge to
    the reference at the RK4 grid's fourth order (32 -> 64 intervals: error / 16)."""
    assert not s_bend.reference_is_force_free
    ref = s_bend_reference
    assert ref.contacts == ()
    errors = []
    for nodes in (32, 64):
        st = Stepper(s_bend, FRICTIONLESS, control="displacement", discretisation=Discretisation(nodes, 4))
        r = st.start().result
        v = r.values
        assert r.pattern.contact.value == "none" and r.clamp_mode.value == "stick"
        assert (v["dl_A"], v["dl_B"], v["dl"]) == (0.0, 0.0, 0.0) and r.success
        err = [v["F_A"] - ref.f_a, v["M_A"] - ref.m_a, abs(v["P_B"]) / abs(v["Q_B"]) - ref.clamp_ratio]
        errors.append(max(abs(e) for e in err))
    assert errors[0] < 1e-7, errors
    assert errors[0] / errors[1] > 8, errors  # fourth order: 16


def test_force_control_starts_at_the_start_force_and_ramps_from_it(s_bend) -> None:
    """Force control: the same state, re-solved at its own F_A; the ramp of a force-controlled
    loading adds to it (F_limit caps the ramp: three steps, B holding)."""
    disp = Stepper(s_bend, FRICTIONLESS, control="displacement").start().result
    st = Stepper(s_bend, FRICTIONLESS, control="force")
    state = st.start()
    f0 = disp.values["F_A"]
    assert state.input == f0 and abs(state.result.values["dl_A"]) < 1e-12
    grid = iter([0.02, 0.04, 0.06])
    loaded = load(st, state, 1.0, grid, 0.05, None)
    assert loaded.outcome == "cap"
    assert [r.value for r in loaded.results] == [f0, f0 + 0.02, f0 + 0.04, f0 + 0.05]
    dl = [r.values["dl"] for r in loaded.results]
    assert dl[0] == pytest.approx(0.0, abs=1e-12) and all(b > a for a, b in zip(dl, dl[1:], strict=False))


def test_a_clamp_that_cannot_hold_the_start_is_an_error_naming_both(s_bend, s_bend_reference) -> None:
    """mu_B below the start's |P_B|/|Q_B| (0.875 on the S): B cannot hold the rod at Delta_l = 0."""
    ratio = s_bend_reference.clamp_ratio
    for control in ("force", "displacement"):
        with pytest.raises(StepperError) as exc:
            Stepper(s_bend, Friction(0.0, ratio - 0.05), control=control).start()
        assert exc.value.kind == "start_slips"
        msg = str(exc.value)
        assert f"|P_B|/|Q_B| = {ratio:.6g} > mu_B = {ratio - 0.05:.6g}" in msg, msg
    # just above the ratio it holds
    assert Stepper(s_bend, Friction(0.0, ratio + 1e-3), control="force").start().result.success


def test_history_from_the_loaded_start_finds_the_first_contact_of_the_reference(s_bend) -> None:
    """Pushed in displacement control from the loaded start, the first contact (a point on the right,
    inner wall) appears at the reference's Delta_l."""
    ref = follow(vessel_s_bend(), 0.065, dl_from=0.0, mu_b=(), step=0.01).events
    p = displacement_history(s_bend, FRICTIONLESS, np.linspace(0.0, 0.065, 5))
    assert p.results[0].values["F_A"] > 1.0  # loaded at the start
    assert [e.key for e in p.events] == [EventKey.contact("inner")] and len(ref) == 1
    # the library's 32 x 4 grid error on this rod, ~4e-8 in F_A at the start (above)
    assert abs(p.events[0].result.values["dl"] - ref[0].dl) < 1e-7, (
        p.events[0].result.values["dl"],
        ref[0].dl,
    )
