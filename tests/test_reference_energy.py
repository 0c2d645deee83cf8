"""The independent energy reference (tests/reference, issue 16 "Tests") against the library and physics.

The reference shares no code with elastica_nlp: it minimises the bending energy with the contact
points as unknowns (see the package docstring of ``reference``). Checked here:

- the paper's circle against the library's own values (computed by its NLP, verified against its
  shooting baseline; grid error ~1e-9): every event to 1e-8 in Delta_l and F_A to 1e-7;
- the convergence in N (LGL intervals per free piece) is exponential, and the uniform mesh of
  stage 1 converges to the same energy at second order;
- invariants of every state: no penetration on a fine uniform sampling and no missed contact,
  normal forces >= 0, H = M^2/2 - P the same along the rod, dE/dDelta_l = F_A - M_A^2/2, the
  free spans integrated independently (DOP853) from the multipliers' forces, frictionless forces
  normal and no concentrated couple;
- issue 16's statement of the S-bend's push sequence.
"""

from __future__ import annotations

import json
import math
import runpy
from pathlib import Path

import numpy as np
import pytest
from reference import (
    LEFT,
    RIGHT,
    EventKind,
    Narrowing,
    Pose,
    Segment,
    follow,
    solve,
    solve_uniform,
    vessel_circle,
    vessel_s_bend,
    vessel_stenosis,
)
from reference.solve import continue_to, solve_set
from reference.transitions import placements_of

CIRCLE = vessel_circle(150.0, 0.8)

#: the library's values on the paper's circle (psi = 150 deg, eta = 0.8, frictionless, mu_B = 1):
#: (direction, event, bracket of Delta_l to follow, Delta_l, F_A)
LIBRARY = [
    ("push", EventKind.CONTACT, (0.142, 0.145), 0.14367971828619847, 0.20595747634714678),
    ("push", EventKind.POINT_TO_LINE, (0.163, 0.164), 0.1635117386667154, 1.6688160558869027),
    ("push", EventKind.CLAMP_SLIP, (0.1645, 0.1655), 0.16501091383915914, 1.7697461516922954),
    ("pull", EventKind.CONTACT, (-0.129, -0.132), -0.13055668436732226, -0.36306398825918196),
    ("pull", EventKind.POINT_TO_LINE, (-0.147, -0.149), -0.14839784016774699, -2.9064353825153786),
    ("pull", EventKind.CLAMP_SLIP, (-0.163, -0.1645), -0.1637895072222114, -7.691261789697188),
]
#: the library's discretisation error on its default 32 x 4 grid (docs/model.md, "Numerical method",
#: Verification: ~2e-9), taken as its error in Delta_l at an event
LIBRARY_DL_ERROR = 2e-9


@pytest.mark.parametrize(("direction", "kind", "bracket", "dl_lib", "f_lib"), LIBRARY, ids=lambda v: str(v))
def test_circle_events_match_the_library(direction, kind, bracket, dl_lib, f_lib) -> None:
    path = follow(CIRCLE, bracket[1], dl_from=bracket[0], mu_b=(1.0,), step=0.002)
    ev = [e for e in path.events if e.kind is kind]
    assert len(ev) == 1, [(e.kind, e.dl) for e in path.events]
    e = ev[0]
    assert abs(e.dl - dl_lib) < 1e-8, (e.dl, dl_lib)
    # F_A at the library's Delta_l, to 1e-7 plus what the library's own error in Delta_l makes of
    # it: on the pull's tensioned line contact dF_A/dDelta_l ~ 450, so 2e-9 there is 9e-7 in F_A
    f_here = continue_to(e.equilibrium, dl_lib).f_a
    h = 1e-6
    slope = (continue_to(e.equilibrium, dl_lib + h).f_a - continue_to(e.equilibrium, dl_lib - h).f_a) / (
        2 * h
    )
    assert abs(f_here - f_lib) < 1e-7 + abs(slope) * LIBRARY_DL_ERROR, (f_here, f_lib, slope)
    expected_side = LEFT if direction == "push" else RIGHT
    if kind is not EventKind.CLAMP_SLIP:
        assert e.side == expected_side
    else:
        assert abs(e.equilibrium.clamp_ratio - 1.0) < 1e-12
        assert e.equilibrium.contacts[0].line


def test_circle_start_state_is_the_free_arc() -> None:
    """Delta_l = 0: the mid-radius arc, M = -2/(1 + eta), no force, H = M^2/2 (the sign check)."""
    eq = solve(CIRCLE, 0.0)
    m = -2 / 1.8
    assert eq.contacts == ()
    assert abs(eq.f_a) < 1e-12 and abs(eq.q_a) < 1e-12 and abs(eq.p_b) < 1e-12
    assert abs(eq.m_a - m) < 1e-12 and abs(eq.m_b - m) < 1e-12
    assert abs(eq.energy - CIRCLE.l_ref * m**2 / 2) < 1e-12
    assert abs(eq.hamiltonian - m**2 / 2) < 1e-12


def test_circle_clamp_threshold_is_cot_half_psi() -> None:
    """The free symmetric rod has |P_B|/|Q_B| = cot(psi/2) at every load (docs/model.md, "Reference
    state and clamp threshold"): B slips at once just below it and holds just above."""
    cot = 1 / math.tan(math.radians(75.0))
    path = follow(CIRCLE, 0.02, mu_b=(cot - 2e-3, cot + 2e-3))
    assert all(abs(e.clamp_ratio - cot) < 1e-10 for e in path.samples[1:])
    slips = [e.mu_b for e in path.events if e.kind is EventKind.CLAMP_SLIP]
    assert slips == [cot - 2e-3]
    assert path.slip(cot - 2e-3).dl == 0.0


def _refined(vessel, dl, n):
    ref = solve(vessel, dl, n=24)

    def theta(s):
        return ref.shape(np.clip(s, 0, ref.length))[:, 2]

    return ref, solve_set(vessel, dl, ref.regions, theta, placements_of(ref), n=n)


@pytest.mark.parametrize(("dl", "pattern"), [(0.15, "left point"), (-0.16, "right line")])
def test_convergence_in_n_is_exponential(dl, pattern) -> None:
    """F_A and the contact's end against N = 24 fall by 0.4 decades or more per added node.

    An algebraic order p gains about 0.43 p / N decades per node: at N = 6-12 that would take an
    order above 7. (A line contact's end converges more slowly than F_A: ~0.6 decades per node.)
    """
    ns = (6, 8, 10, 12)
    errs = []
    for n in ns:
        ref, eq = _refined(CIRCLE, dl, n)
        assert eq.pattern() == ref.pattern() == pattern
        errs.append(abs(eq.f_a - ref.f_a) + abs(eq.contacts[0].s_to - ref.contacts[0].s_to))
    slope = np.polyfit(ns, np.log10(errs), 1)[0]
    assert slope < -0.4, (errs, slope)
    assert errs[-1] < 1e-7


def test_uniform_mesh_converges_to_the_refined_energy_at_second_order() -> None:
    """Stage 1 on a free state (no contact to snap): order 2, Richardson limit = stage 2's energy."""
    vessel = vessel_s_bend()
    ref = solve(vessel, 0.0)
    assert ref.contacts == ()
    e = [solve_uniform(vessel, 0.0, n=n).energy for n in (100, 200, 400)]
    order = math.log2((e[1] - e[0]) / (e[2] - e[1]))
    assert abs(order - 2) < 0.05, order
    richardson = e[2] + (e[2] - e[1]) / 3
    assert abs(richardson - ref.energy) < 1e-7 * abs(ref.energy)
    assert abs(e[2] - ref.energy) > 1e-7  # the raw value is visibly off: the limit is what agrees


STATES = [
    ("circle point", CIRCLE, 0.15),
    ("circle line", CIRCLE, 0.17),
    ("circle pull line", CIRCLE, -0.16),
    ("s-bend two points", vessel_s_bend(), 0.085),
    ("s-bend point and line", vessel_s_bend(), 0.11),
]


@pytest.fixture(scope="module", params=STATES, ids=[s[0] for s in STATES])
def state(request):
    _, vessel, dl = request.param
    return solve(vessel, dl)


def test_no_penetration_and_no_missed_contact(state) -> None:
    """A uniform sampling of 20001 points: every gap >= 0, and every local minimum of a gap more than
    two samples away from the contact regions is clear of the wall (no contact was missed)."""
    lowest, away = state.sampled_check(20001)
    assert lowest > -1e-12
    assert away > 1e-6


def test_forces_are_admissible_and_frictionless(state) -> None:
    for c in state.contacts:
        if c.line:
            assert min(c.r_c, c.r_d, c.q_min) > 0 and c.margin > 0
        else:
            assert c.force > 0 and c.margin > 0
        assert abs(c.tangential) < 1e-9  # a frictionless wall force is normal (P continuous)
        assert abs(c.couple) < 1e-9  # no concentrated couple: M continuous
    assert state.min_eig > 0


def test_hamiltonian_is_conserved_and_is_minus_the_hand_force(state) -> None:
    """H = M^2/2 - P is one constant along the rod, and dE/dDelta_l = -H = F_A - M_A^2/2."""
    assert state.h_spread < 1e-9
    assert abs(state.hamiltonian + state.hand_force) < 1e-9
    h = 1e-5
    e_plus, e_minus = continue_to(state, state.dl + h).energy, continue_to(state, state.dl - h).energy
    assert abs((e_plus - e_minus) / (2 * h) - state.hand_force) < 1e-6 * max(1.0, abs(state.hand_force))


def test_free_spans_satisfy_the_elastica_equations(state) -> None:
    """Each free span integrated from its start with the multipliers' force ends where stage 2 put it."""
    assert state.kkt < 1e-11
    assert state.ode_residual() < 1e-9


def test_uniform_active_set_is_the_refined_contact_set(state) -> None:
    """Stage 1 alone (no pattern assumed) finds the same contact regions, within its mesh spacing."""
    us = solve_uniform(state.vessel, state.dl, n=800)
    placed = us.placements()
    assert [(p.side, p.line) for p in placed] == [(c.side, c.line) for c in state.contacts]
    h = state.length / 800
    for p, c in zip(placed, state.contacts, strict=True):
        assert abs(p.s_from - c.s_from) < 2 * h and abs(p.s_to - c.s_to) < 2 * h


@pytest.mark.slow
def test_s_bend_push_sequence_of_issue_16() -> None:
    """Issue 16: under push the contacts go from one point, to two points on the same wall, to a point
    and a line, to a line and a contact on the other wall (here with a lift-off in between)."""
    path = follow(vessel_s_bend(), 0.25)
    sets = [path.samples[0].regions] + [
        tuple((r.side, r.line) for r in e.equilibrium.regions) for e in path.contact_events()
    ]
    patterns = [path.samples[0].pattern()] + [e.after for e in path.contact_events()]
    assert patterns[:6] == [
        "free",
        "right point",
        "right point, right point",
        "right point, right line",
        "right line",
        "left point, right line",
    ], patterns
    assert sets  # the regions of every event were built
    for e in path.contact_events():
        assert not e.note, e.note  # each next contact set followed from the mechanics


def test_inputs_are_validated() -> None:
    with pytest.raises(ValueError, match="psi_deg = 180"):
        vessel_circle(180.0, 0.8)
    with pytest.raises(ValueError, match=r"depth = 1\.0.*fraction"):
        Narrowing(0.0, 1.0, 0.3)
    with pytest.raises(ValueError, match="arc radius = -1"):
        Segment.arc(-1.0, 30.0)
    with pytest.raises(ValueError, match="Pose"):
        Pose(0.0, math.nan, 0.0)
    with pytest.raises(ValueError, match="direction = 'up'"):
        from reference import dl_max

        dl_max(CIRCLE, 1.0, "up")


def test_stenosis_walls_are_the_offset_curves() -> None:
    """The narrowed walls are c(u) + sw h(u) nu(u) exactly: zero gap, and h is least at u_l."""
    v = vessel_stenosis()
    ch = v.channel
    u = np.linspace(0.0, ch.length, 201)
    for sw in (LEFT, RIGHT):
        w = ch.wall(u, sw)
        coords = ch.coords(w[:, :2])
        assert np.abs(coords[:, 0] - u).max() < 1e-12
        assert np.abs(coords[:, 2 if sw == LEFT else 3]).max() < 1e-13
    h = ch.half_width_at(u)
    psi = math.radians(150.0)
    assert abs(u[np.argmin(h)] - 0.9 * (0.5 * psi / 2 + psi / 2)) <= u[1] - u[0]
    assert abs(h.min() - 0.07) < 1e-3


def test_script_writes_tables(tmp_path) -> None:
    main = runpy.run_path(str(Path(__file__).resolve().parents[1] / "scripts" / "reference_vessels.py"))[
        "main"
    ]
    argv = ["--out", str(tmp_path), "--vessels", "circle", "--push", "0.146", "--pull", "-0.131"]
    rc = main([*argv, "--check-n", "16", "--uniform-n", "400", "-q"])
    assert rc == 0
    for name in ("circle_events.csv", "circle_events.json", "circle_dl_max.csv", "circle_checks.json"):
        assert (tmp_path / name).stat().st_size > 0
    rows = json.loads((tmp_path / "circle_events.json").read_text())["rows"]
    firsts = {r["direction"]: r for r in rows if r["event"] == "new contact"}
    assert abs(firsts["push"]["dl"] - LIBRARY[0][3]) < 1e-8 and firsts["push"]["side"] == "left"
    assert abs(firsts["pull"]["dl"] - LIBRARY[3][3]) < 1e-8 and firsts["pull"]["side"] == "right"
    checks = json.loads((tmp_path / "circle_checks.json").read_text())["rows"]
    assert checks and all(r["ok"] for r in checks)
