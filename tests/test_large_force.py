"""Large input forces: verification under strong tension, the clamp slip at a sign change of Q_B
under strong compression, and the no-ceiling criterion for clamp B (issue 7, item 1).

References: closed forms (the clamp's position, the mid-radius gap, the taut-string limit of
:mod:`elastica_nlp.stepping.clamp_limit`), the friction law at B, and paths computed independently under
displacement control.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastica_nlp import (
    CircularChannel,
    Friction,
    Stepper,
    StepperError,
    StepperState,
    displacement_history,
    max_insertion,
    sinusoid,
    solve_equilibrium,
)
from elastica_nlp.stepping.clamp_limit import tension_limit
from elastica_nlp.stepping.loading import clamp_ratio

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
    xB, yB = ch.clamp_b[:2]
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

    def q_b(F: float) -> float:
        # at the pole itself Q_B = 0, so even mu_B = 1e12 cannot hold there: read Q_B from an
        # accurate (verified-equations) solve without asking for admissibility
        b = s_ref.result
        r = solve_equilibrium(
            ch, ref.friction, pattern=b.pattern, control="force", value=F, reference=s_ref.reference,
            wall_mode=b.wall_mode, clamp_mode="stick", guess=b, discretisation=b.discretisation,
            raise_on_failure=False,
        )  # fmt: skip
        assert r.verification.accurate, r.message
        return r["Q_B"]

    F_pole = brentq(q_b, 130.0, 170.0, xtol=1e-8)
    out = st.step(s, 170.0)
    assert out.stopped
    r = out.state.result
    assert 130.0 < r["F_A"] < F_pole
    assert r["Q_B"] * q130 > 0
    assert abs(r["P_B"]) == pytest.approx(1000.0 * abs(r["Q_B"]), rel=1e-8)


# -- no fixed force ceiling: does clamp B still slip as the force grows? ---------------------------
PSI150_07 = CircularChannel.from_degrees(150.0, 0.7)


def test_slip_beyond_the_old_ceiling_is_found():
    """Issue 7: psi = 150 deg, eta = 0.7, mu_l = 0.5, mu_B = 1, pull: B slips at |F_A| = 54.16 with
    Delta_l_max = 0.24743 in line contact (found with the old code and F_limit = 200); the old
    fixed ceiling |F_A| = 50 refused it."""
    m = max_insertion(PSI150_07, Friction(0.5, 1.0), direction="pull")
    assert m.outcome == "slips"
    assert m.F_max == pytest.approx(-54.16, abs=0.01)
    assert m.dl_max == pytest.approx(0.24743, abs=1e-5)
    assert m.contact_at_protrusion == "line"


def _stuck_ratio(m, factor):
    """|P_B|/|Q_B| further along the B-stuck path than ``m`` went, at ``factor`` times its force,
    computed with mu_B = 100 (the B-stuck path does not depend on mu_B; g stays far below 100)."""
    ch, fr = m.path.channel, m.path.friction
    ref = Stepper(ch, Friction(fr.mu_wall, 100.0), control="force")
    s = ref.adopt(StepperState(m.path.results[-1]))
    F = m.F_max
    while abs(F) < factor * abs(m.F_max):
        F *= 1.25
        s = ref.step(s, F).state
    return clamp_ratio(s.result)


@pytest.mark.slow
def test_pull_just_above_the_taut_string_limit_holds():
    """mu_B = 1.55, 0.10 above the limit cot(alpha) = 1.4517 of |P_B|/|Q_B| under tension
    (alpha = arccos(2 eta/(1+eta))): B holds at every force — reported as no maximal insertion,
    with the reason. Checked further along the path: at 4 times the force where that was
    decided the ratio is still below both the limit and mu_B."""
    m = max_insertion(PSI150_07, Friction(0.5, 1.55), direction="pull")
    assert m.outcome == "holds" and m.dl_max is None
    assert "taut-string limit" in m.reason and "1.45173" in m.reason
    g_far = _stuck_ratio(m, 4.0)
    assert clamp_ratio(m.path.results[-1]) < g_far < tension_limit(PSI150_07).ratio < 1.55


@pytest.mark.slow
def test_pull_just_below_the_taut_string_limit_slips():
    """mu_B = 1.30, 0.15 below the limit 1.4517: B slips, at a force far beyond the old ceiling
    (near |F_A| = 790), with B exactly at its friction limit there."""
    m = max_insertion(PSI150_07, Friction(0.5, 1.30), direction="pull")
    assert m.outcome == "slips"
    assert -1000.0 < m.F_max < -500.0
    r = m.path.results[-1]
    assert clamp_ratio(r) == pytest.approx(1.30, rel=1e-8)
    assert all(x.success for x in m.path.results)


@pytest.mark.parametrize("mu_B, outcome", [(1.02, "holds"), (0.98, "slips_at_once")])
def test_pull_where_the_chord_clears_the_inner_wall(mu_B, outcome):
    """psi = 90 deg, eta = 0.5: the chord AB clears the inner wall, the free rod stays free and by
    symmetry |P_B|/|Q_B| = cot(psi/2) = 1 at every force. Just above, B holds at every force; just
    below, B slips at once."""
    m = max_insertion(CircularChannel.from_degrees(90.0, 0.5), Friction(0.5, mu_B), direction="pull")
    assert m.outcome == outcome and m.dl_max is None
    if outcome == "holds":
        assert "chord" in m.reason
        assert all(r.pattern.contact.value == "none" for r in m.path.results)


def test_push_with_a_huge_clamp_friction_still_slips():
    """Compression has no finite limit: |P_B|/|Q_B| has a pole where Q_B reverses (near
    F_A = 155 for psi = 150 deg, eta = 0.8, mu_l = 0), so B slips before it for any mu_B."""
    m = max_insertion(CircularChannel.from_degrees(150.0, 0.8), Friction(0.0, 1000.0))
    assert m.outcome == "slips"
    assert 130.0 < m.F_max < 160.0
    assert clamp_ratio(m.path.results[-1]) == pytest.approx(1000.0, rel=1e-8)


def test_user_force_cap_reached_is_a_clear_error():
    with pytest.raises(StepperError) as exc:
        max_insertion(PSI150_07, Friction(0.5, 1.0), direction="pull", F_limit=20.0)
    e = exc.value
    assert e.kind == "force_limit"
    assert "F_limit = 20" in str(e) and "tends to cot(alpha) = 1.45173" in str(e)
    assert e.results and all(r.success for r in e.results)


@pytest.mark.parametrize(
    "psi, eta, mu_l, mu_B",
    [(130.63278329049, 0.5803347732519081, 0.7891354310202764, 0.6650343997292198)],
)
def test_slip_point_under_tension_is_verified(psi, eta, mu_l, mu_B):
    """From the exploration (seed 7): a pull whose slip of B lies where the one-pass
    re-integration is already ill-conditioned (|F_A| = 23.7, wide gap). Before, max_insertion
    returned that slip point unverified (the clamp forces, from the drifted one-pass theta_C, put
    B 4.8e-6 outside its cone); every returned step must verify, B at its limit there."""
    m = max_insertion(CircularChannel.from_degrees(psi, eta), Friction(mu_l, mu_B), direction="pull")
    assert m.outcome == "slips"
    assert all(r.success for r in m.path.results)
    r = m.path.results[-1]
    assert r.verification.margins["clamp_cone"] == pytest.approx(0.0, abs=1e-8)


def test_pull_shorter_than_the_taut_string_has_no_equilibrium():
    """psi = 90 deg, eta = 0.5, mu_B = 1.5: B holds at every tension (|P_B|/|Q_B| = cot(psi/2) = 1
    < mu_B), and the rod is never shorter than the chord AB, so Delta_l > 2 r sin(psi/2) - psi r
    = -0.11744 (r = (1+eta)/2). An input asking for Delta_l = -0.13 has no equilibrium: the error
    says so (kind 'no_equilibrium') and keeps the verified path up to Delta_l_A = -0.1."""
    ch = CircularChannel.from_degrees(90.0, 0.5)
    r0 = 0.75
    floor = 2 * r0 * math.sin(ch.psi / 2) - ch.psi * r0
    with pytest.raises(StepperError) as exc:
        displacement_history(ch, Friction(0.5, 1.5), [0.0, -0.05, -0.1, -0.13])
    e = exc.value
    assert e.kind == "no_equilibrium"
    assert f"Delta_l > {floor:.6g}" in str(e) and "no equilibrium exists" in str(e)
    assert e.state.result.success and e.state.result["dl_A"] == -0.1
    assert all(r.success for r in e.results)


@pytest.mark.slow
def test_slip_at_a_very_large_tension_is_reached():
    """From the exploration (seed 7, case 14): psi = 95.16 deg, eta = 0.816, mu_l = 0.647,
    mu_B = 1.986, just below the limit cot(alpha) = 2.0466: B slips near F_A = -12885. Reaching
    it needs finer RK4 substeps once the intervals are at their finest (the grid stopped at
    |F_A| = 4844 before), and the slip point must verify with the clamp cone judged relative to
    the clamp load (|P_B| = 8022 there; the cone's absolute error is ~1e-6 of it)."""
    ch = CircularChannel.from_degrees(95.15690134576367, 0.8156714095869908)
    m = max_insertion(ch, Friction(0.6471288545276688, 1.9861918789332682), direction="pull")
    assert m.outcome == "slips"
    assert m.F_max == pytest.approx(-12885.0, rel=1e-3)
    assert clamp_ratio(m.path.results[-1]) == pytest.approx(1.9861918789332682, rel=1e-8)
    assert all(r.success for r in m.path.results)


def test_retraction_after_an_exit_shorter_than_the_taut_string_has_no_equilibrium():
    """Hypothesis found it: psi = 90 deg, eta = 0.5, mu_l = 0, mu_B = 2, sinusoid of amplitude 0.5.
    Pushed to 0.5, B lets 0.25 out; retracting the input to 0 would need Delta_l = -0.25 below
    the taut-string bound -0.11744 while B (mu_B = 2 > cot(psi/2) = 1) holds at every tension:
    no equilibrium, said from a state still in compression."""
    with pytest.raises(StepperError) as exc:
        sinusoid(
            CircularChannel.from_degrees(90.0, 0.5),
            Friction(0.0, 2.0),
            amplitude=0.5,
            cycles=1,
            steps_per_quarter=3,
        )
    e = exc.value
    assert e.kind == "no_equilibrium" and "no equilibrium exists" in str(e)
    assert e.state.result["F_A"] > 0 and e.state.result.clamp_mode.value == "stick"


# -- the grid's reach (refinement to MAX_NODES), and the rod behind a clamp ------------------------
def test_refinement_order_and_the_grids_a_resume_accepts():
    """4 x the nodes, then 4 x the substeps, then the nodes up to MAX_NODES; a resume accepts
    exactly the grids on that ladder."""
    from elastica_nlp import Discretisation
    from elastica_nlp.model.inputs import MAX_NODES

    st = Stepper(CircularChannel.from_degrees(150.0, 0.8), Friction(0.5, 1.0), control="force")
    ladder = []
    while (finer := st.ladder.finer_than(st.disc)) is not None:
        ladder.append((finer.nodes, finer.substeps))
        st.disc = finer
    assert ladder == [(64, 4), (128, 4), (128, 8), (128, 16), (256, 16), (MAX_NODES, 16)]
    fresh = Stepper(CircularChannel.from_degrees(150.0, 0.8), Friction(0.5, 1.0), control="force")
    for n, k in [(32, 4), *ladder]:
        fresh.ladder.check_reaches(Discretisation(n, k))
    for n, k in [(256, 4), (256, 8), (64, 8), (128, 32)]:
        with pytest.raises(ValueError, match="does not reach"):
            fresh.ladder.check_reaches(Discretisation(n, k))


@pytest.mark.slow
def test_pull_beyond_the_old_grid_reach_is_decided():
    """mu_B = 1.654 far above cot(alpha) = 0.986: B holds at every force, shown only past
    |F_A| = 1.2e4, where the 128 x 16 grid stopped (exploration case 2, before: no_convergence)."""
    m = max_insertion(
        CircularChannel.from_degrees(95.93771100384261, 0.5408208560047393),
        Friction(0.42451918914251396, 1.6537042493440761),
        direction="pull",
    )
    assert m.outcome == "holds" and m.dl_max is None
    assert abs(m.F_max) > 1.2e4 and "cot(alpha)" in m.reason
    assert all(r.success for r in m.path.results)
    assert max(r.discretisation.nodes for r in m.path.results) > 128


def test_a_rod_behind_a_clamp_is_not_verified():
    from elastica_nlp.mechanics.verify import Shape, _behind_clamps

    ch = CircularChannel.from_degrees(133.5, 0.53)
    s = np.linspace(0.0, ch.s_b0, 201)
    th, x, y, M = ch.reference_shape(s)
    inside = Shape(s=s, theta=th, x=x, y=y, M=M)
    assert [name for name, d in _behind_clamps(inside, ch)] == ["A", "B"]
    assert max(d for _, d in _behind_clamps(inside, ch)) < 1e-12
    # a loop behind A: points 0.01 behind the line through A across its direction
    a = ch.clamp_a
    bx, by = a.x - 0.01 * math.cos(a.theta), a.y - 0.01 * math.sin(a.theta)
    loop = Shape(s=s, theta=th, x=np.r_[x[:5], bx, x[6:]], y=np.r_[y[:5], by, y[6:]], M=M)
    (_, da), (_, db) = _behind_clamps(loop, ch)
    assert da == pytest.approx(0.01, abs=1e-12) and db < 1e-12


@pytest.mark.slow
def test_after_a_fold_the_branch_ends_where_the_rod_leaves_the_channel():
    """Exploration case 65: the displacement-controlled branch past the fold pressed the piece A-C
    into a loop behind clamp A and was returned as verified up to Delta_l_A = 0.98759 (where Ipopt
    found it infeasible); it now ends at 0.74038, the first step that leaves the channel."""
    ch = CircularChannel.from_degrees(133.5422941793937, 0.5289308566658384)
    with pytest.raises(StepperError) as exc:
        max_insertion(ch, Friction(0.9850832441340993, 1.5767261121951617), direction="push")
    e = exc.value
    assert e.kind == "fold" and "rod leaves the channel behind clamp A" in str(e)
    assert "fold" in [ev.kind for ev in e.events]
    last = e.results[-1]
    assert 0.70 < last["dl_A"] < 0.75 and all(r.success for r in e.results)
    a = ch.clamp_a
    for r in e.results:  # every returned rod in front of clamp A
        d = (r.shape.x - a.x) * math.cos(a.theta) + (r.shape.y - a.y) * math.sin(a.theta)
        assert d.min() > -TOL


@pytest.mark.slow
def test_sinusoid_near_the_taut_string_bound_is_followed():
    """Exploration case 14 (sinusoid): B slips in at |F_A| = 12885 on the pull stroke; at the
    reversal the rod sticks in a rolling line contact, and on the way back the first step of
    the regular ladder (down to the sample spacing / 2^6) changes |F_A| beyond what Ipopt reaches
    from the warm start (before: Maximum_Iterations_Exceeded). The extra halvings of
    displacement control take steps short enough, growing again by doubling."""
    ch = CircularChannel.from_degrees(95.15690134576367, 0.8156714095869908)
    fr = Friction(0.6471288545276688, 1.9861918789332682)
    p = sinusoid(ch, fr, amplitude=0.4127431454387603, cycles=1, steps_per_quarter=3)
    assert all(r.success for r in p.results)
    assert min(r["F_A"] for r in p.results) < -1.2e4
    kinds = [e.kind for e in p.events]
    assert kinds.count("clamp_in") == 1 and kinds.count("clamp_out") >= 1
    assert p.results[-1].value == pytest.approx(0.0, abs=1e-12)  # the cycle is complete


@pytest.mark.parametrize(("force", "limited"), [(-50.0, True), (-200.0, False)])
def test_a_grid_limited_step_is_told_by_its_failed_solve(force: float, limited: bool) -> None:
    """A force step that fails only on the verification's residuals with the grid at its finest is
    not taken for a fold (the other control does not resolve boundary layers either); an Ipopt
    failure is. Decided on the failed solve the error carries, not on the error's text (which says
    the same: 'residual ... exceeds' without 'Ipopt')."""
    from elastica_nlp import Discretisation, Pattern, Reference, StepperState
    from elastica_nlp.stepping.fold import _grid_limited

    ch, fr, grid = CircularChannel.from_degrees(90.0, 0.5), Friction(0.5, 10.0), Discretisation(8, 1)
    r = solve_equilibrium(
        ch, fr, pattern=Pattern.free(), control="force", value=force, reference=Reference(),
        wall_mode=None, clamp_mode="stick", discretisation=grid, raise_on_failure=False,
    )  # fmt: skip
    assert not r.success
    st = Stepper(ch, fr, control="force", discretisation=grid)
    exc = StepperError(r.message, StepperState(r), [], [], kind="no_convergence", failed=r)
    assert not _grid_limited(st, exc)  # not yet at the finest grid
    st.disc = Discretisation(st.ladder.max_nodes, st.ladder.max_substeps)
    assert _grid_limited(st, exc) is limited
    assert limited == ("residual" in r.message and "Ipopt" not in r.message)
