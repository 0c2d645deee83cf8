"""Path-dependent stepping against the paper (Liu & Chen 2012, Figs 5-7) and physical invariants.

psi = 150 deg, eta = 0.8, mu_B = 1 unless stated. Printed paper values carry three decimals:
the tolerance 0.001 (Delta_l_max) and 0.002 (Fig. 7 amplitudes) are the issue's.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from elastica_nlp import (
    CircularChannel,
    EventKey,
    Friction,
    Stepper,
    WallMode,
    load_unload,
    max_insertion,
    sinusoid,
)
from elastica_nlp.mechanics.verify import reintegrate

PSI150 = CircularChannel.from_degrees(150.0, 0.8)


@pytest.fixture(scope="module")
def cycles():
    """The four load-unload cycles of Figs 5-6, computed once."""
    return {
        (mu, d): load_unload(PSI150, Friction(mu, 1.0), direction=d)
        for mu in (0.0, 0.5)
        for d in ("push", "pull")
    }


@pytest.mark.slow
@pytest.mark.parametrize(
    "mu_l, direction, paper",
    [(0.0, "push", 0.165), (0.5, "push", 0.174), (0.0, "pull", 0.164), (0.5, "pull", 0.168)],
)
def test_max_insertion_matches_paper(mu_l, direction, paper):
    """Delta_l_max^(C) and ^(T) (Section 4.1-4.2) within 0.001 of the printed value."""
    m = max_insertion(PSI150, Friction(mu_l, 1.0), direction=direction)
    assert m.dl_max == pytest.approx(paper, abs=1e-3)
    assert m.contact_at_protrusion == "line"
    # at the located protrusion B is exactly at its friction limit
    r = m.path.results[-1]
    # (to the re-arming margin of the clamp event, 1e-10 of the clamp load, and the location tolerance)
    assert abs(r["P_B"]) == pytest.approx(abs(r["Q_B"]), abs=1e-9 * (abs(r["P_B"]) + abs(r["Q_B"])))


def test_no_max_insertion_below_clamp_threshold():
    """psi = 120 deg, mu_B = 0.3 < cot(60 deg): the rod exits at once, Delta_l_max does not exist."""
    m = max_insertion(CircularChannel.from_degrees(120.0, 0.8), Friction(0.5, 0.3))
    assert m.dl_max is None
    assert m.contact_at_protrusion == "none"
    assert abs(m.F_max) < 1e-6


def _kinds(path, after_max: bool):
    ev = path.events
    k = next(i for i, e in enumerate(ev) if e.kind == "max_force")
    return [e.kind for e in (ev[k + 1 :] if after_max else ev[: k + 1])]


@pytest.mark.slow
def test_fig5_pattern_sequence(cycles):
    """Fig. 5, mu_l = 0.5: loading a-b-c-d (rolling point, sliding point, sliding line, slip at B),
    unloading d-e-f-a (rolling line, rolling point, sliding point, separation)."""
    p = cycles[(0.5, "push")]
    assert _kinds(p, False) == ["contact_outer", "slide_fwd", "point_to_line", "max_force"]
    assert _kinds(p, True) == ["slide_to_roll", "line_to_point", "slide_bwd", "separation"]
    after = [e.after for e in p.events]
    assert after[0].startswith("rolling point contact, outer wall")
    assert after[1].startswith("sliding point contact (slide+)")
    assert after[2].startswith("sliding line contact (slide+)")
    assert after[4].startswith("rolling line contact")
    assert after[5].startswith("rolling point contact")
    assert after[6].startswith("sliding point contact (slide-)")
    assert after[7].startswith("free")


@pytest.mark.slow
def test_fig6_pattern_sequence(cycles):
    """Fig. 6, tension: i-j-k (point contact on the inner wall sliding at once, sliding line,
    retraction at B), then k-l-m-i (rolling line, sliding line, sliding point, separation)."""
    p = cycles[(0.5, "pull")]
    assert _kinds(p, False) == ["contact_inner", "point_to_line", "max_force"]
    assert _kinds(p, True) == ["slide_to_roll", "slide_fwd", "line_to_point", "separation"]
    after = [e.after for e in p.events]
    assert after[0].startswith("sliding point contact (slide-), inner wall")
    assert after[1].startswith("sliding line contact (slide-), inner wall")
    assert after[3].startswith("rolling line contact, inner wall")
    assert after[4].startswith("sliding line contact (slide+), inner wall")
    assert after[5].startswith("sliding point contact (slide+), inner wall")


@pytest.mark.slow
@pytest.mark.parametrize("direction", ["push", "pull"])
def test_no_hysteresis_without_wall_friction(cycles, direction):
    """mu_l = 0: loading and unloading at the same F_A give the same Delta_l (to 1e-6)."""
    p = cycles[(0.0, direction)]
    k = max(range(len(p.results)), key=lambda i: abs(p.results[i]["F_A"]))
    load = {round(r["F_A"], 9): r["dl"] for r in p.results[:k]}
    unload = {round(r["F_A"], 9): r["dl"] for r in p.results[k + 1 :]}
    common = sorted(set(load) & set(unload))
    assert len(common) >= 10
    for F in common:
        assert unload[F] == pytest.approx(load[F], abs=1e-6)
    assert abs(p.input_work) < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("direction", ["push", "pull"])
def test_hysteresis_with_wall_friction(cycles, direction):
    """mu_l = 0.5: the load-unload loop encloses a positive area (energy dissipated)."""
    p = cycles[(0.5, direction)]
    assert p.input_work > 1e-3
    k = max(range(len(p.results)), key=lambda i: abs(p.results[i]["F_A"]))
    load = {round(r["F_A"], 9): r["dl"] for r in p.results[:k]}
    unload = {round(r["F_A"], 9): r["dl"] for r in p.results[k + 1 :]}
    gaps = [abs(unload[F] - load[F]) for F in set(load) & set(unload) if abs(F) > 0.5]
    assert max(gaps) > 1e-3


@pytest.mark.slow
def test_every_returned_step_is_verified(cycles):
    for p in cycles.values():
        for r in p.results:
            assert r.success, r.message
            ver = r.verification
            # bounds: the discretisation error of the default grid (~2e-8, test_convergence.py)
            assert ver.clearance_outer >= -1e-7 and ver.clearance_inner >= -1e-7
            assert ver.margins["clamp_cone"] >= -1e-7
            if "wall_cone" in ver.margins:
                assert ver.margins["wall_cone"] >= -1e-7


@pytest.mark.slow
def test_events_located_to_1e8(cycles):
    """Each transition is located to 1e-8 in the input: the old branch's event function changes
    sign within +-1e-8 of the reported input."""
    p = cycles[(0.5, "push")]
    st = Stepper(PSI150, Friction(0.5, 1.0), control="force")
    res = p.results
    for e in p.events[:4]:
        i = next(j for j, r in enumerate(res) if r is e.result)
        before = res[i - 1]
        from elastica_nlp.stepping.stepper import StepperState

        cur = StepperState(before)
        name = {
            "contact_outer": "contact_outer",
            "slide_fwd": "slide_fwd",
            "point_to_line": "point_to_line",
            "max_force": "clamp_out",
        }[e.kind]
        key = EventKey.parse(name)
        lo = st.locator.events(st.solver.branch(cur, e.input - 1e-8, purpose="branch"))[key]
        hi = st.locator.events(st.solver.branch(cur, e.input + 1e-8, purpose="branch"))[key]
        assert lo > 0 > hi, (e.kind, lo, hi)


@pytest.fixture(scope="module")
def fig7():
    return sinusoid(PSI150, Friction(0.5, 1.0), amplitude=0.3, cycles=2)


@pytest.mark.slow
def test_fig7_output_amplitudes(fig7):
    """Fig. 7: output amplitude 0.126 at the top and 0.132 in the valley (within 0.002)."""
    s = fig7.summary()
    assert s["output_top"] == pytest.approx(0.126, abs=2e-3)
    assert s["output_valley"] == pytest.approx(0.132, abs=2e-3)


@pytest.mark.slow
def test_fig7_output_still_or_follows_input(fig7):
    """In every phase the output end is either still (B stuck) or follows the input exactly."""
    res = fig7.results
    for a, b in zip(res, res[1:], strict=False):
        # modes change only at event points, so the mode at the start of a step governs it;
        # an event point is solved in the new mode (dl_B there agrees to the solver tolerance)
        dA = b["dl_A"] - a["dl_A"]
        dB = b["dl_B"] - a["dl_B"]
        if a.clamp_mode.value == "stick":
            assert abs(dB) < 1e-10
        else:
            assert dB == pytest.approx(dA, abs=1e-9)
        assert b["dl"] == pytest.approx(b["dl_A"] - b["dl_B"], abs=1e-12)
    modes = {r.clamp_mode.value for r in res}
    assert modes == {"stick", "slip+", "slip-"}


@pytest.mark.slow
def test_output_threshold_amplitude():
    """Below a threshold amplitude the output never moves (paper: about 0.16). In displacement
    control B first slips when Delta_l reaches Delta_l_max^(C) or -Delta_l_max^(T), so the
    threshold of a sinusoid starting upwards is the smaller of the two maximal insertions
    (computed independently in force control); test both sides of it."""
    fr = Friction(0.5, 1.0)
    thr = min(max_insertion(PSI150, fr).dl_max, max_insertion(PSI150, fr, direction="pull").dl_max)
    assert 0.15 < thr < 0.175
    below = sinusoid(PSI150, fr, amplitude=thr - 2e-3, cycles=1, steps_per_quarter=6)
    above = sinusoid(PSI150, fr, amplitude=thr + 2e-3, cycles=1, steps_per_quarter=6)
    assert np.max(np.abs(below.column("dl_B"))) == 0.0
    assert np.max(np.abs(above.column("dl_B"))) > 1e-3


def _material_displacement(r0, r1):
    """Tangential displacement (along the wall) of the material point that touched the wall in r0."""
    lam = r0["s_C"] - r0["dl_A"]  # material label (docs/model.md)
    s1 = lam + r1["dl_A"]
    ch = reintegrate(PSI150, r1.pattern, r1.values)
    sol = next(sol for (a, b, sol, _n) in ch.sols if sol is not None and a <= s1 <= b)
    z = sol(s1)
    x0, y0 = PSI150.wall_point(r0["theta_C"], r0.pattern.wall)
    t = np.array([math.cos(r0["theta_C"]), math.sin(r0["theta_C"])])
    return abs(float(np.dot([z[1] - x0, z[2] - y0], t)))


@pytest.mark.slow
def test_rolling_leaves_contact_material_at_rest():
    """During rolling the material point in contact is at rest on the wall: its tangential
    displacement over a step is of higher order than the step (velocity zero); with the
    sliding law it is of first order. (This is the test that rejects the printed sign of eq. 18.)"""
    fr = Friction(0.5, 1.0)
    st = Stepper(PSI150, fr, control="force")
    out = st.step(st.init(), 0.22)
    s0 = out.state
    assert s0.result.wall_mode is WallMode.ROLL
    steps = [0.008, 0.004, 0.002]
    roll = [
        _material_displacement(s0.result, st.solver.branch(s0, 0.22 + h, purpose="branch")) for h in steps
    ]
    # third order in the step, below the discretisation floor (~5e-10) at these steps
    assert max(roll) < 1e-8, roll
    # on the sliding branch the same measure is of first order in the step
    s1 = st.step(s0, 0.5).state
    assert s1.result.wall_mode is WallMode.SLIDE_FWD
    slide = [
        _material_displacement(s1.result, st.solver.branch(s1, 0.5 + h, purpose="branch")) for h in steps
    ]
    slope = np.diff(np.log(slide)) / np.diff(np.log(steps))
    assert np.all(np.abs(slope - 1.0) < 0.2), slide
    assert min(slide) > 1000 * max(roll)


def test_resume_reproduces_path_exactly():
    """A path resumed from a saved (JSON) state reproduces the rest of the path bit for bit."""
    fr = Friction(0.5, 1.0)
    inputs = [0.05, 0.1, 0.15, 0.17, 0.19, 0.15, 0.1]
    st = Stepper(PSI150, fr, control="displacement")
    state = st.init()
    full = []
    saved = None
    for k, u in enumerate(inputs):
        state = st.step(state, u).state
        full.append(state.result.values)
        if k == 2:
            saved = json.dumps(state.to_dict())
    st2 = Stepper(PSI150, fr, control="displacement")
    state2 = st2.resume(json.loads(saved))
    assert state2.result.success
    rest = []
    for u in inputs[3:]:
        state2 = st2.step(state2, u).state
        rest.append(state2.result.values)
    for a, b in zip(full[3:], rest, strict=True):
        assert a.keys() == b.keys()
        for k in a:
            assert (a[k] == b[k]) or (math.isnan(a[k]) and math.isnan(b[k])), k


# -- folds: limit points of the force-controlled path (issue 7) -----------------------------------
PSI90_05 = CircularChannel.from_degrees(90.0, 0.5)
FOLD_FR = Friction(0.5, 1.5)


@pytest.fixture(scope="module")
def fold_reference():
    """Independent reference for the fold case (psi = 90 deg, eta = 0.5, mu_B = 1.5), computed in
    displacement control: F_A on a fine grid of Delta_l_A across the free branch's maximum, and
    the Delta_l_A at which B starts to slip."""
    st = Stepper(PSI90_05, FOLD_FR, control="displacement")
    s = st.step(st.init(), 0.28).state
    F = {}
    for u in np.arange(0.282, 0.2985, 0.0005):
        s = st.step(s, float(u)).state
        F[float(u)] = s.result["F_A"]
    out = st.step(s, 0.31)
    slip = next(e for e in out.events if e.kind == "clamp_out")
    return F, slip.input


def test_fold_max_insertion_continues_in_displacement_control(fold_reference):
    """Issue 7: max-insertion --psi-deg 90 --eta 0.5 --mu-clamp 1.5 stopped with Ipopt's
    Infeasible_Problem_Detected at F_A = 7.36: a limit point of the force-controlled free branch.
    It is reported as a fold (F_A at its maximum along the branch), the path continues in
    displacement control and lands back on force control where F_A regains that value; Delta_l_max
    is where B slips, as in displacement control."""
    F_ref, dl_slip = fold_reference
    m = max_insertion(PSI90_05, FOLD_FR)
    kinds = [e.kind for e in m.path.events]
    assert kinds == ["fold", "contact_outer", "fold_landing", "max_force"]
    fold, _, land, _ = m.path.events
    # the located maximum is at least every sampled value, and close to the best of them
    assert fold.input >= max(F_ref.values()) - 1e-9
    assert fold.input - max(F_ref.values()) < 1e-5
    assert fold.result["dl"] == pytest.approx(max(F_ref, key=F_ref.get), abs=5e-4)
    assert land.input == pytest.approx(fold.input, abs=1e-9)
    assert land.result["dl"] > fold.result["dl"]  # the snap-through lands further in
    assert m.outcome == "slips" and m.dl_max == pytest.approx(dl_slip, abs=1e-8)
    assert all(r.success for r in m.path.results)


@pytest.mark.slow
def test_fold_cycle_closes_and_agrees_with_max_insertion(fold_reference):
    """The load-unload cycle passes the fold on loading and the corner where the rod leaves the
    wall on unloading (F_A has a minimum there along the branch) in displacement control; the
    loop closes at the unloaded state and gives the same Delta_l_max as max_insertion."""
    _, dl_slip = fold_reference
    p = load_unload(PSI90_05, FOLD_FR)
    kinds = [e.kind for e in p.events]
    assert kinds.count("fold") == 2 and kinds.count("fold_landing") == 2
    assert p.meta["outcome"] == "slips" and p.meta["dl_max"] == pytest.approx(dl_slip, abs=1e-8)
    last = p.results[-1]
    assert last["F_A"] == 0.0 and abs(last["dl"]) < 1e-8
    assert all(r.success for r in p.results)


def test_frictionless_clamp_output_follows_input():
    """Liu & Chen, Section 2: with mu_B = 0 the elastica stays circular and the length let out at
    B equals the length fed in at A, Delta_l_B = Delta_l_A, through the reversals of a sinusoid
    too (before, the first reversal stopped with 'B slips against its friction force')."""
    p = sinusoid(PSI150, Friction(0.5, 0.0), amplitude=0.3, cycles=1, steps_per_quarter=3)
    for r in p.results:
        assert r.success
        assert r["dl_B"] == pytest.approx(r["dl_A"], abs=1e-9)
        assert abs(r["F_A"]) < 1e-8
        assert r.pattern.contact.value == "none"
    assert {r.clamp_mode.value for r in p.results} >= {"slip+", "slip-"}
