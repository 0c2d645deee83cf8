"""The event search (issue 9) against brute force: a fine scan of the branch, and the same path
stepped finely and coarsely.

The search estimates where an event function crosses zero from the values and the Newton-tangent
slopes at the ends of a step (no solve), solves only where it needs to, and must still find an
event function that dips below zero and comes back within one step.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from elastica_nlp import CircularChannel, EventKey, Friction, Stepper, load_unload
from elastica_nlp.stepping.locate import EventLocator

PSI150 = CircularChannel.from_degrees(150.0, 0.8)
FRICTION = Friction(0.5, 1.0)
CONTACT_OUTER = EventKey.parse("contact_outer")


def _branch(st: Stepper, cur, u: float):
    """The equilibrium at input ``u`` on the branch of ``cur``, verified or not."""
    return st.solver.branch(cur, u, purpose="branch")


def _with_dip(monkeypatch, c: float, w: float) -> None:
    """An extra event function on every branch, ((dl_A - c)/w)^2 - 1: negative only while the rod's
    input end is within w of c, so positive at both ends of a step that spans that window."""
    orig = EventLocator.events_of

    def events_of(self, r, v, ver):
        e = orig(self, r, v, ver)
        e["dip"] = ((v["dl_A"] - c) / w) ** 2 - 1.0
        return e

    monkeypatch.setattr(EventLocator, "events_of", events_of)


def test_dip_inside_one_step_matches_a_fine_scan(monkeypatch) -> None:
    st = Stepper(PSI150, FRICTION, control="force")
    cur = st.init(0.0)
    u1 = 0.2  # free rod up to F_A = 0.2 (first contact at 0.206)
    dl = {u: _branch(st, cur, u).values["dl_A"] for u in (0.09, 0.11)}
    c, w = 0.5 * (dl[0.09] + dl[0.11]), 0.5 * (dl[0.11] - dl[0.09])
    _with_dip(monkeypatch, c, w)
    trial = _branch(st, cur, u1)
    e0, e1 = st.locator.events(cur.result), st.locator.events(trial)
    assert e0["dip"] > 0 and e1["dip"] > 0  # no sign change at the ends of the step

    # brute force: the event function on a fine grid of solves, the first sign change refined
    grid = np.linspace(0.0, u1, 201)
    vals = [st.locator.events(_branch(st, cur, u))["dip"] for u in grid]
    k = next(i for i, v in enumerate(vals) if v < 0)
    ref = brentq(lambda u: st.locator.events(_branch(st, cur, u))["dip"], grid[k - 1], grid[k], xtol=1e-13)

    found = st.locator.first_event(cur, trial, 0.0, u1)
    assert found is not None, "the dip inside the step was missed"
    name, u_star, at = found
    assert name == "dip"
    assert abs(u_star - ref) <= 1e-9, (u_star, ref)
    assert at.success and abs(at.value - u_star) == 0.0


def test_earliest_of_a_crossing_and_a_later_dip(monkeypatch) -> None:
    """A real crossing (first contact, near F_A = 0.206) before a dip: the crossing is returned, where
    the free branch's clearance changes sign."""
    st = Stepper(PSI150, FRICTION, control="force")
    cur = st.init(0.0)
    dl = {u: _branch(st, cur, u).values["dl_A"] for u in (0.24, 0.26)}
    _with_dip(monkeypatch, 0.5 * (dl[0.24] + dl[0.26]), 0.5 * (dl[0.26] - dl[0.24]))
    u1 = 0.3
    trial = _branch(st, cur, u1)
    ref = brentq(lambda u: st.locator.events(_branch(st, cur, u))[CONTACT_OUTER], 0.1, 0.24, xtol=1e-13)
    name, u_star, _ = st.locator.first_event(cur, trial, 0.0, u1)
    assert name == CONTACT_OUTER
    assert abs(u_star - ref) <= 1e-9, (u_star, ref)


@pytest.mark.slow
@pytest.mark.parametrize("direction", ["push", "pull"])
def test_events_do_not_depend_on_the_step(direction: str) -> None:
    """Several transitions inside one long step are located where fine steps find them."""
    fine = load_unload(PSI150, FRICTION, direction=direction, dF=0.05)
    coarse = load_unload(PSI150, FRICTION, direction=direction, dF=1.0)
    assert [e.kind for e in coarse.events] == [e.kind for e in fine.events]
    for a, b in zip(coarse.events, fine.events, strict=True):
        assert abs(a.input - b.input) <= 1e-8 * max(1.0, abs(b.input)), (a.kind, a.input, b.input)
    assert abs(coarse.meta["dl_max"] - fine.meta["dl_max"]) <= 1e-8
