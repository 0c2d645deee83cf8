"""Event location: the event functions of a branch, and the earliest crossing within a step.

Along a branch (one pattern, its friction modes held fixed) the admissibility conditions are
continuous *event functions*, each >= 0 while the branch holds (:meth:`EventLocator.events`): the
pattern's (normal forces, cone slacks, curvature margin, clearance, contact length,
:meth:`~elastica_nlp.mechanics.patterns.Pattern.events`) and clamp B's friction test while it sticks.
Slip reversals (sliding -> rolling at the wall, slipping -> stuck at B) are where a slip rate along
the sliding branch vanishes (:meth:`EventLocator.rates`).

:meth:`EventLocator.first_event` finds the earliest event between the two ends of a step: the
functions negative at the end of the step, or negative inside it where the cubic Hermite
interpolant of their values and slopes (from each solve's Newton tangent) dips below zero, each
located by a Hermite/secant root finder with Brent's method as the fallback, to ``xtol`` in the
input; then the clamp slips hidden by a sign change of Q_B, the functions that crossed earlier
still, and the slip reversals.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from ..channels import Channel
from ..mechanics.equilibrium import StepResult
from ..mechanics.patterns import ClampMode, Contact, WallMode
from ..model.inputs import Friction, Wall
from .events import CLAMP_IN, CLAMP_OUT, CLAMP_STICK, EventKey, EventKind
from .outcome import StepperState
from .solver import BranchSolver, verified

__all__ = ["EventLocator", "BranchLost", "NodeClearance"]

#: an event function below -THRESH has crossed; one within THRESH of zero is on its boundary
THRESH = 1e-12


class BranchLost(Exception):
    """The branch has no verified equilibrium at input ``u`` (``r``: the failed solve)."""

    def __init__(self, u: float, r: StepResult) -> None:
        self.u, self.r = u, r


class NodeClearance:
    """Clearances of a predicted rod to both walls at its nodes (a screening for event slopes)."""

    def __init__(self, channel: Channel, nodes: list) -> None:
        X = np.concatenate([st for _s, st in nodes], axis=1)
        self.clearance_outer = float(np.min(channel.clearance(X[1], X[2], Wall.OUTER)))
        self.clearance_inner = float(np.min(channel.clearance(X[1], X[2], Wall.INNER)))


class EventLocator:
    """The event functions of a branch and the search for its earliest event (module docstring).

    Parameters
    ----------
    channel, friction
        The stepper's.
    solver : BranchSolver
        Solves the branch where the search needs a point (counted as ``event`` solves).
    xtol : float
        Tolerance on the input to which events are located.
    probe : float
        The input step of a look just past the start of a step [input units].
    """

    def __init__(
        self, channel: Channel, friction: Friction, solver: BranchSolver, *, xtol: float, probe: float
    ) -> None:
        self.channel, self.friction, self.solver = channel, friction, solver
        self.xtol, self.probe = xtol, probe

    # -- event functions ---------------------------------------------------------------------------
    def events(self, r: StepResult) -> dict[EventKey, float]:
        """Continuous event functions of ``r``'s branch; each is >= 0 while the branch holds."""
        return self.events_of(r, r.values, r.verification)

    def events_of(self, r: StepResult, v: dict, ver) -> dict[EventKey, float]:
        """The event functions of ``r``'s branch at the values ``v`` (clearances from ``ver``)."""
        # the pattern names its event functions; their keys are parsed here, at this one boundary
        named = r.pattern.events(v, ver, r.wall_mode, self.friction.mu_wall, self.channel)
        e = {EventKey.parse(name): val for name, val in named.items()}
        if r.clamp_mode is ClampMode.STICK:
            # scaled by the clamp load so that the unloaded clamp (c+- = 0 at F = 0) is no event
            # (|Q_B| itself, not the NLP's slack, whose sign of Q_B is a parameter)
            load = abs(v["P_B"]) + abs(v["Q_B"])
            cap = self.friction.mu_clamp * abs(v["Q_B"])
            # Re-armed just beyond the limit (docs/model.md, "Clamp B friction"): after a reversal B
            # stays exactly at its friction limit (a rolling line contact freezes D-B), which is
            # stuck, not slipping.
            arm = 1e-10
            e[CLAMP_OUT] = (cap - v["P_B"]) / load + arm if load > 1e-9 else 1.0
            e[CLAMP_IN] = (cap + v["P_B"]) / load + arm if load > 1e-9 else 1.0
        return e

    def slopes(self, r: StepResult) -> dict[EventKey, float]:
        """d(event function)/d(input) along ``r``'s branch, from its Newton tangent: a central
        difference of the first-order prediction x +- h dx/du (no solve; the clearances from the
        predicted nodes). Empty when ``r`` has no tangent (an Ipopt solve). A screening: it guides the
        event search, which then solves and verifies every point it uses."""
        cache = r.__dict__.setdefault("_slopes_cache", {})
        if "slopes" in cache:
            return cache["slopes"]
        h = 1e-6 * max(1.0, abs(r.value))
        out: dict[EventKey, float] = {}
        pa, pb = r.predicted(h), r.predicted(-h)
        if pa is not None and pb is not None:
            ea, eb = (self.events_of(r, v, NodeClearance(self.channel, nodes)) for v, nodes in (pa, pb))
            out = {k: (ea[k] - eb[k]) / (2 * h) for k in ea if k in eb and math.isfinite(ea[k] - eb[k])}
        cache["slopes"] = out
        cache["values"] = (
            {
                k: (pa[0][k] - pb[0][k]) / (2 * h)
                for k in ("S", "dl_B", "Q_B", "R_C")
                if k in pa[0] and k in pb[0]
            }
            if pa is not None and pb is not None
            else {}
        )
        return out

    def value_slopes(self, r: StepResult) -> dict[str, float]:
        """d(value)/d(input) along ``r``'s branch for S, Delta_l_B, Q_B and R_C, from its Newton tangent
        (exact for the discretised system; a linear map of the tangent); empty without one."""
        self.slopes(r)
        return {k: v for k, v in r.__dict__["_slopes_cache"]["values"].items() if math.isfinite(v)}

    def rates(self, r: StepResult) -> dict[EventKey, tuple[str, float]]:
        """Quantities whose sliding direction must persist: event -> (value key, sign)."""
        out = {}
        if r.pattern.contact is not Contact.NONE and r.wall_mode in (WallMode.SLIDE_FWD, WallMode.SLIDE_BWD):
            if self.friction.mu_wall > 0:
                key = EventKey(EventKind.SLIDE_TO_ROLL, region=0)
                out[key] = (key.output("S"), r.wall_mode.sign)
        if r.clamp_mode in (ClampMode.SLIP_OUT, ClampMode.SLIP_IN) and self.friction.mu_clamp > 0:
            out[CLAMP_STICK] = ("dl_B", r.clamp_mode.sign)
        return out

    # -- the search --------------------------------------------------------------------------------
    def first_event(self, cur: StepperState, trial: StepResult, u0: float, u1: float):
        """Earliest event between u0 and u1 on the branch of ``cur``: (key, u*, result at u*), or
        None. :class:`BranchLost` where the branch has no verified equilibrium inside the step
        (the step is then retried shorter, never taken as the event location)."""
        return _Search(self, cur, trial, u0, u1).run()

    def dip(
        self,
        r0: StepResult,
        r1: StepResult,
        e0: dict,
        e1: dict,
        u0: float,
        u1: float,
        thresh: float,
        names: set | None = None,
    ) -> list[float]:
        """Inputs inside (u0, u1), nearest u0 first, where an event function positive at both ends
        may be negative: the minima of the cubic Hermite interpolants of their values and slopes
        that are negative (the midpoint when slopes are missing); empty if there are none."""
        s0, s1 = self.slopes(r0), self.slopes(r1)
        du = u1 - u0
        t = np.linspace(0.0, 1.0, 65)[1:-1]
        h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
        found: set[int] = set()
        for name, f1 in e1.items():
            if names is not None and name not in names:
                continue
            f0 = e0.get(name, math.nan)
            if not (f0 > thresh and f1 > -thresh):
                continue  # a sign change at the ends is found anyway; a start on the boundary too
            if name not in s0 or name not in s1:
                return [u0 + 0.5 * du]  # no slopes: probe the midpoint
            H = h00 * f0 + h10 * du * s0[name] + h01 * f1 + h11 * du * s1[name]
            k = int(np.argmin(H))
            if H[k] < -thresh:
                found.add(k)
        return [u0 + t[k] * du for k in sorted(found)]


class _Search:
    """One search of :meth:`EventLocator.first_event`: the branch of ``cur`` between u0 and u1, the
    equilibria solved on it so far (``cache``), and the event functions at the start."""

    def __init__(self, loc: EventLocator, cur: StepperState, trial: StepResult, u0: float, u1: float):
        self.loc, self.cur, self.trial, self.u0, self.u1 = loc, cur, trial, u0, u1
        self.e0 = loc.events(cur.result)
        self.e1 = loc.events(trial)
        self.cache: dict[float, StepResult] = {u0: cur.result, u1: trial}
        self.d = math.copysign(1.0, u1 - u0)

    def at(self, u: float) -> StepResult:
        """The verified equilibrium of the branch at ``u``, warm-started from the nearest solved."""
        if u not in self.cache:
            near = min(self.cache, key=lambda w: abs(w - u))
            r = self.loc.solver.branch(self.cur, u, self.cache[near], purpose="event")
            if not verified(r):
                raise BranchLost(u, r)
            self.cache[u] = r
        return self.cache[u]

    def earlier(self, a: float, b: float) -> bool:
        return self.d * (a - self.u0) < self.d * (b - self.u0)

    def key(self, c: tuple) -> float:
        """The distance of a candidate (u, key, result) from the start of the step."""
        return self.d * (c[0] - self.u0)

    def run(self):
        loc, u0, u1, trial = self.loc, self.u0, self.u1, self.trial
        # an event function may dip below zero and come back within a long step: the cubic through
        # its values and slopes at both ends (Hermite) shows where; the branch is solved there and
        # the first part searched if something is negative. Without slopes (an Ipopt solve at an
        # end) the midpoint is probed instead.
        u_end, e_end = u1, self.e1
        if abs(u1 - u0) > 8 * loc.probe:
            # nearest the start first: at the first point where a function is negative, every
            # earlier candidate has been looked at
            for um in loc.dip(self.cur.result, trial, self.e0, self.e1, u0, u1, THRESH):
                em = loc.events(self.at(um))
                if any(val < -THRESH for val in em.values()):
                    u_end, e_end = um, em
                    break
        cands = self.crossings(u_end, e_end)
        # the slip checks need only look up to the earliest crossing
        u_hi = cands[0][0] if cands else u1
        r_hi = cands[0][2] if cands else trial
        if u_hi != u0:
            cands += self.shear_reversal(r_hi, u_hi)
        self.earlier_still(cands)
        if cands:
            u_hi, _, r_hi = min(cands, key=self.key)
        self.slip_reversals(cands, u_hi, r_hi)
        if not cands:
            return None
        us, name, r = min(cands, key=self.key)
        return name, us, r

    def crossings(self, u_end: float, e_end: dict, names=None) -> list[tuple[float, EventKey, StepResult]]:
        """The earliest zero crossing in (u0, u_end] of the event functions negative at u_end.

        Located one at a time in the order of their estimated roots (secant of the end values);
        a function that is admissible at the earliest crossing found so far, with no dip before
        it (Hermite check on values and slopes, no solve), crosses later and is not located."""
        u0, d, e0 = self.u0, self.d, self.e0
        todo = []
        for name, val in e_end.items():
            if val >= -THRESH or (names is not None and name not in names):
                continue
            v0 = e0.get(name, math.nan)
            est = u0 + (u_end - u0) * v0 / (v0 - val) if math.isfinite(v0) and v0 > THRESH else u0
            todo.append((d * (est - u0), name))
        best: tuple[float, EventKey, StepResult] | None = None
        # ties in the estimate are taken in the order of the events' names
        for _, name in sorted(todo, key=lambda t: (t[0], str(t[1]))):
            hi = u_end
            if best is not None:
                if best[0] == u0:
                    break  # nothing is earlier than the start
                eb = self.loc.events(best[2])
                hi = best[0]
                if eb.get(name, -1.0) >= -THRESH:
                    # admissible at the best crossing: only a dip before it could be earlier,
                    # bracketed at the dip's minimum
                    dips = self.loc.dip(self.cur.result, best[2], e0, eb, u0, best[0], THRESH, names={name})
                    if not dips or self.loc.events(self.at(dips[0]))[name] >= -THRESH:
                        continue
                    hi = dips[0]
            v0 = e0.get(name, math.nan)
            lo = u0
            if not math.isfinite(v0) or v0 <= THRESH:
                # the branch starts on this event's boundary (e.g. just after a transition, where
                # a contact force or cone slack is zero): look just past the start before deciding
                lo = u0 + self.loc.probe * d
                if abs(lo - u0) >= abs(hi - u0) or self.loc.events(self.at(lo))[name] <= THRESH:
                    best = (u0, name, self.cur.result)
                    continue
            # a branch lost inside the bracket propagates (BranchLost): the step is then
            # retried shorter, never taken as the event location
            us = self.root(name, lo, hi)
            if best is None or self.earlier(us, best[0]):
                best = (us, name, self.at(us))
        return [] if best is None else [best]

    def earlier_still(self, cands: list) -> None:
        """The earliest crossing must leave every other event function admissible where it is;
        one that is negative there crossed earlier still (added to ``cands``)."""
        u0 = self.u0
        for _ in range(6):
            if not cands:
                break
            us, name, r = min(cands, key=self.key)
            late = {k for k, val in self.loc.events(r).items() if val < -THRESH and k != name}
            late -= {c[1] for c in cands if self.key(c) <= self.d * (us - u0)}
            if not late or us == u0:
                break
            cands += self.crossings(us, self.loc.events(r), late)

    def root(self, name, lo: float, hi: float) -> float:
        """Root of the event function ``name`` in the bracket [lo, hi] (>= 0 at lo, < 0 at hi).

        Each new point is the root of the cubic Hermite interpolant of the values and slopes (from
        each solve's Newton tangent) at the ends of the bracket, else of its secant, kept away from
        the ends; converged when the Newton correction at a point is below ``xtol`` or the
        bracket is that narrow. Brent's method on what is left of the bracket if that takes more
        than a few solves."""
        loc, xtol = self.loc, self.loc.xtol

        def f(u: float) -> float:
            return loc.events(self.at(u))[name]

        def slope(u: float) -> float | None:
            r = self.at(u)
            r._make_tangent_exact()  # one evaluation: the iteration then converges as Newton's
            sl = loc.slopes(r).get(name)
            return sl if sl is not None and math.isfinite(sl) and sl != 0 else None

        a, b = lo, hi
        fa, fb = f(a), f(b)
        for _ in range(6):
            w = b - a
            if abs(w) <= xtol:
                return b
            sa, sb = slope(a), slope(b)
            cand = None
            if sa is not None and sb is not None:
                t = hermite_root(fa, sa * w, fb, sb * w)
                if t is not None:
                    cand = a + t * w
            if cand is None:
                cand = a - fa * w / (fb - fa) if fb != fa else a + 0.5 * w
            # keep a point off the ends (a root at an end needs no second visit)
            guard = 1e-3 * abs(w)
            lo_, hi_ = min(a, b) + guard, max(a, b) - guard
            cand = min(max(cand, lo_), hi_)
            fc = f(cand)
            sl = slope(cand)
            if sl is not None and abs(fc / sl) <= xtol:
                # one Newton correction from here is below the tolerance: the root is within it;
                # the point solved (on the admissible side or within the tolerance) is returned
                return cand
            if fc >= 0:
                a, fa = cand, fc
            else:
                b, fb = cand, fc
        return brentq(f, a, b, xtol=xtol, rtol=1e-15)

    def shear_reversal(self, trial: StepResult, u1: float) -> list:
        """Clamp slips hidden by a sign change of Q_B between the start of the step and ``u1``.

        The clamp holds while |P_B| <= mu_B |Q_B|. Where Q_B changes sign with the axial load
        P_B not zero (under large compression the clamp ratio |P_B|/|Q_B| has a pole there),
        the clamp cannot hold at all: it slipped before, at the first root of the clamp test
        between the start of the step and the zero of Q_B. The test, with |Q_B|, may be positive
        again at both ends of the step, so it is searched up to that zero. Where the whole clamp
        load passes through zero (P_B and Q_B together, e.g. the free rod reversing from
        compression to tension) B holds throughout and nothing is returned.
        """
        cur, u0 = self.cur, self.u0
        if cur.result.clamp_mode is not ClampMode.STICK:
            return []
        q0, q1 = cur.result.values["Q_B"], trial.values["Q_B"]
        load = max(abs(cur.result.values["P_B"]) + abs(q0), abs(trial.values["P_B"]) + abs(q1))
        if not (q0 * q1 < 0 and min(abs(q0), abs(q1)) > 1e-9 * load):
            return []
        u_q = brentq(lambda u: self.at(u).values["Q_B"], u0, u1, xtol=self.loc.xtol, rtol=1e-15)
        r_q = self.at(u_q)
        if abs(r_q.values["P_B"]) <= 1e-6 * load:
            return []
        e_q = self.loc.events(r_q)
        # at the zero of Q_B the test is -|P_B|/|P_B| + 1e-10 < 0 for the direction of P_B
        return self.crossings(u_q, e_q, {k for k in (CLAMP_OUT, CLAMP_IN) if e_q.get(k, 1.0) < 0})

    def slip_reversals(self, cands: list, u_hi: float, r_hi: StepResult) -> None:
        """Where a slip rate of the branch vanishes before ``u_hi`` (added to ``cands``)."""
        u0, d = self.u0, self.d
        for name, (key, sgn) in self.loc.rates(self.cur.result).items():
            if u_hi == u0:
                break
            base = self.cur.result.values[key]
            h = self.loc.probe * d
            if sgn * (r_hi.values[key] - base) >= -THRESH:
                continue
            rate = self._rate(key, sgn, h)
            if rate(u0) <= 0:
                cands.append((u0, name, self.cur.result))
                continue
            if rate(u_hi) <= 0:
                us = brentq(rate, u0, u_hi, xtol=self.loc.xtol)
            else:
                # the slip reversed and resumed inside the step: find where its rate vanishes
                grid = np.linspace(u0, u_hi - h, 9)
                rates = [rate(u) for u in grid]
                k = next((i for i, r in enumerate(rates) if r <= 0), len(grid) - 1)
                us = brentq(rate, grid[max(k - 1, 0)], grid[k], xtol=self.loc.xtol) if k > 0 else u0
            cands.append((us, name, self.at(us)))

    def _rate(self, key: str, sgn: float, h: float):
        d = self.d

        def rate(u: float) -> float:
            # d(key)/d(input) along the branch: from the Newton tangent where the solve has one,
            # else a forward difference over one probe step
            a = self.at(u)
            # the rate vanishes at the root: an approximate tangent's error is not relative to it
            a._make_tangent_exact()
            sl = self.loc.value_slopes(a).get(key)
            if sl is not None:
                return sgn * sl * d
            return sgn * (self.at(u + h).values[key] - a.values[key]) / abs(h)

        return rate


def hermite_root(f0: float, m0: float, f1: float, m1: float) -> float | None:
    """First root in (0, 1) of the cubic Hermite interpolant with values f0, f1 and (scaled) slopes
    m0, m1 at 0 and 1, or None."""
    # p(t) = f0 h00 + m0 h10 + f1 h01 + m1 h11 in powers of t
    c3 = 2 * f0 + m0 - 2 * f1 + m1
    c2 = -3 * f0 - 2 * m0 + 3 * f1 - m1
    roots = np.roots([c3, c2, m0, f0]) if abs(c3) + abs(c2) > 0 else np.roots([m0, f0])
    real = sorted(float(t.real) for t in roots if abs(t.imag) <= 1e-12 and 0.0 < t.real < 1.0)
    return real[0] if real else None
