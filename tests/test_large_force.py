"""Large input forces: verification under strong tension, the clamp slip at a sign change of Q_B
under strong compression, and the no-ceiling criterion for clamp B (issue 7, item 1).

References: closed forms (the clamp's position, the mid-radius gap, the taut-string limit of
:mod:`elastica_nlp.clamp_limit`), the friction law at B, and paths computed independently under
displacement control.
"""

from __future__ import annotations

import pytest

from elastica_nlp import CircularChannel, Friction, Stepper

TOL = 1e-6  # SolverOptions.verify_tol


def _force_path(channel, friction, forces):
    st = Stepper(channel, friction, control="force")
    s = st.init()
    for F in forces:
        s = st.step(s, F).state
    return s.result


@pytest.mark.slow
def test_line_contact_under_large_tension_is_verified():
    """psi = 150 deg, eta = 0.7, mu_l = 0.5, pulled to F_A = -300 in a sliding line contact on the
    inner wall. The one-pass re-integration from A is ill-conditioned there (round-off grows like
    exp(sqrt(|F|) s)); the clamp forces of the line contact must then come from the verified node
    trajectory (theta_C enters the force chain), not from the one-pass value. Before that, this
    step failed with 'residual Q_B = 1.01e-06' (issue 7)."""
    r = _force_path(CircularChannel.from_degrees(150.0, 0.7), Friction(0.5, 10.0), [-10, -50, -150, -300])
    assert r.success, r.message
    assert r.pattern.contact.value == "line"
    ver = r.verification
    assert "ode_defect" in ver.residuals  # the node-trajectory verification was needed and used
    assert ver.residuals["Q_B"] < TOL and ver.residuals["P_B"] < TOL


def test_shape_and_clearance_under_large_tension_come_from_the_rod():
    """psi = 90 deg, eta = 0.5, free rod pulled to F_A = -200: the rod moves inwards, so its
    smallest clearance to the outer wall is the gap at the clamps, (1 - eta)/2 = 0.25, and the
    returned shape ends at clamp B. (The one-pass integration from A had drifted to theta = 1.29
    at B here and gave a clearance of 0.1725 from that wrong shape.)"""
    ch = CircularChannel.from_degrees(90.0, 0.5)
    r = _force_path(ch, Friction(0.5, 10.0), [-1, -5, -20, -50, -100, -200])
    assert r.success, r.message
    assert "ode_defect" in r.verification.residuals
    assert r.verification.clearance_outer == pytest.approx((1 - ch.eta) / 2, abs=TOL)
    xB, yB = ch.clamp_b
    assert r.shape.x[-1] == pytest.approx(xB, abs=TOL) and r.shape.y[-1] == pytest.approx(yB, abs=TOL)
    assert r.shape.theta[-1] == pytest.approx(-ch.psi / 2, abs=TOL)


def test_clamp_slip_before_the_shear_at_B_reverses():
    """Under large compression the clamp's lateral reaction Q_B changes sign while P_B grows
    (psi = 150 deg, eta = 0.8, mu_l = 0: near F_A = 155), so |P_B|/|Q_B| has a pole and B slips
    before it for any mu_B. With mu_B = 1000 the clamp test mu_B |Q_B| - P_B is positive at both
    ends of the step 130 -> 170 and negative only in a narrow band before the pole: the slip must
    still be found there, with B exactly at its friction limit."""
    ch, fr = CircularChannel.from_degrees(150.0, 0.8), Friction(0.0, 1000.0)
    st = Stepper(ch, fr, control="force")
    s = st.init()
    for F in (2.0, 10.0, 40.0, 100.0, 130.0):
        out = st.step(s, F)
        assert not out.stopped
        s = out.state
    q130 = s.result["Q_B"]
    # the pole, located independently on the B-stuck branch (which does not depend on mu_B:
    # solved with mu_B = 1e12 so that the clamp never limits it): Q_B = 0
    from scipy.optimize import brentq

    ref = Stepper(ch, Friction(0.0, 1e12), control="force")
    s_ref = ref.adopt(s)
    F_pole = brentq(lambda F: ref.on_branch(s_ref, F)["Q_B"], 130.0, 170.0, xtol=1e-8)
    out = st.step(s, 170.0)
    assert out.stopped
    r = out.state.result
    assert 130.0 < r["F_A"] < F_pole
    assert r["Q_B"] * q130 > 0
    assert abs(r["P_B"]) == pytest.approx(1000.0 * abs(r["Q_B"]), rel=1e-8)
