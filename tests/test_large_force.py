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
