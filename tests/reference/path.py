"""Following Delta_l: the events of the path (contact-set changes, clamp slips, folds), located.

The path is followed in Delta_l (displacement control, B stuck): along a stable branch Delta_l is
monotone even where F_A turns back (a fold of the force-controlled path), so the branch is a
function of Delta_l between events. Each step is one Newton solve of the same contact set from a
secant predictor. After a step every indicator of :mod:`reference.transitions` is compared with its
value before; one that changed sign is located by Brent's method on Delta_l (each evaluation a
solve of the old set, which stays solvable a little past its end), to 1e-12 in Delta_l. The step
is halved wherever an indicator lost more than half of its value, so a brief dip is not stepped
over.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from ._blas import one_blas_thread
from .equilibrium import Equilibrium, side_name
from .refine import SolveError
from .solve import DEFAULT_N, continue_to, solve, switch, vector
from .transitions import EventKind, Indicator, indicators, violated
from .uniform import solve_uniform
from .vessel import Vessel

__all__ = ["Event", "Path", "follow", "events", "DlMax", "dl_max"]

#: Delta_l beyond an event where the next contact set is first solved [r_o]
SWITCH_OFFSET = 1e-7
#: location tolerance of the events in Delta_l [r_o]
XTOL = 1e-12


@dataclass(frozen=True)
class Event:
    """One event of a path.

    Attributes
    ----------
    kind : EventKind
    dl : float
        Delta_l where it happens [r_o].
    before, after : str
        The contact set before and after.
    s : float
        Arc length on the rod where it happens (nan for clamp events) [r_o].
    side : int
        The wall concerned (0 for clamp events).
    equilibrium : Equilibrium
        The state at the event (on the branch before it).
    mu_b : float
        For a clamp slip: the friction coefficient of B.
    note : str
    """

    kind: EventKind
    dl: float
    before: str
    after: str
    s: float
    side: int
    equilibrium: Equilibrium = field(repr=False)
    mu_b: float = math.nan
    note: str = ""

    def row(self) -> dict:
        e = self.equilibrium
        return {
            "event": self.kind.value,
            "dl": self.dl,
            "before": self.before,
            "after": self.after,
            "side": {1: "left", -1: "right", 0: ""}[self.side],
            "s": self.s,
            "mu_B": self.mu_b,
            "F_A": e.f_a,
            "M_A": e.m_a,
            "M_B": e.m_b,
            "P_B": e.p_b,
            "Q_B": e.q_b,
            "ratio_B": e.clamp_ratio,
            "energy": e.energy,
            "note": self.note,
        }


@dataclass(frozen=True)
class Path:
    """A followed path: the equilibria at the steps and the events in order."""

    vessel: Vessel
    samples: tuple[Equilibrium, ...]
    events: tuple[Event, ...]
    stopped: str

    def contact_events(self) -> list[Event]:
        return [e for e in self.events if e.kind.changes_contacts]

    def slip(self, mu_b: float) -> Event | None:
        for e in self.events:
            if e.kind is EventKind.CLAMP_SLIP and e.mu_b == mu_b:
                return e
        return None


def _value(eq: Equilibrium, ind: Indicator) -> float:
    """One indicator of ``eq`` (inf if the set has no such indicator)."""
    if ind.kind is EventKind.CONTACT:
        vals = [g for side, _, g in eq.piece_gap_minima(ind.index) if side == ind.side]
        return min(vals) if vals else math.inf
    c = eq.contacts[ind.index]
    if ind.kind is EventKind.LINE_TO_POINT:
        return c.margin
    if ind.kind is EventKind.LINE_END_RELEASE:
        return c.r_c if ind.end == 0 else c.r_d
    if ind.kind is EventKind.LINE_LOAD:
        return c.q_min
    if ind.kind is EventKind.LIFT_OFF:
        return c.force
    if ind.kind is EventKind.POINT_TO_LINE:
        return c.margin
    raise ValueError(f"_value: {ind!r} is not a contact-set indicator")


class _Branch:
    """Solves of one contact set between two equilibria, nearest warm start first (for root finding)."""

    def __init__(self, *eqs: Equilibrium) -> None:
        self.known = list(eqs)

    def at(self, dl: float) -> Equilibrium:
        near = min(self.known, key=lambda e: abs(e.dl - dl))
        if near.dl == dl:
            return near
        try:
            eq = continue_to(near, dl)
            if not _continuous(near, eq):
                raise SolveError("jumped to another KKT point")
        except SolveError:
            # walk there in smaller steps (a singular point of the set may lie in between)
            eq = near
            for d in np.linspace(near.dl, dl, 9)[1:]:
                e = continue_to(eq, float(d))
                if not _continuous(eq, e):
                    raise SolveError(
                        f"no continuous solution of {eq.pattern()!r} at Delta_l = {d!r}"
                    ) from None
                eq = e
        self.known.append(eq)
        return eq

    def root(self, fun, a: float, b: float) -> float:
        fa, fb = fun(self.at(a)), fun(self.at(b))
        if fa == 0:
            return a
        if fb == 0:
            return b
        return brentq(lambda d: fun(self.at(d)), a, b, xtol=XTOL, rtol=4 * np.finfo(float).eps, maxiter=200)


@one_blas_thread
def follow(
    vessel: Vessel,
    dl_to: float,
    *,
    dl_from: float = 0.0,
    step: float = 0.004,
    n: int = DEFAULT_N,
    mu_b: tuple[float, ...] = (),
    stop_after_slips: bool = False,
    max_force: float = 1e3,
    start: Equilibrium | None = None,
) -> Path:
    """Follow the equilibrium from ``dl_from`` to ``dl_to`` and locate every event.

    Parameters
    ----------
    vessel : Vessel
    dl_to : float
        Where to stop [r_o].
    dl_from : float
        Start (solved by :func:`reference.solve.solve`, stage 1 then stage 2) [r_o].
    step : float
        Largest step in Delta_l [r_o].
    n : int
        LGL intervals per free piece.
    mu_b : tuple of float
        Friction coefficients of clamp B whose first slip (|P_B| = mu_B |Q_B|) is located.
    stop_after_slips : bool
        Stop once B has slipped for every mu_B.
    max_force : float
        Stop where |F_A| exceeds this [EI/r_o^2].
    start : Equilibrium, optional
        The equilibrium at ``dl_from`` (skips its solve).

    Returns
    -------
    Path
    """
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"step = {step!r}: expected a finite Delta_l step > 0 [r_o]")
    eq = start if start is not None else solve(vessel, dl_from, n=n)
    direction = 1.0 if dl_to >= eq.dl else -1.0
    samples, found = [eq], []
    pending = list(mu_b)
    for m in list(pending):
        if not _holds(eq, m):
            found.append(
                Event(
                    EventKind.CLAMP_SLIP,
                    eq.dl,
                    eq.pattern(),
                    eq.pattern(),
                    math.nan,
                    0,
                    eq,
                    m,
                    f"B cannot hold the start state: |P_B|/|Q_B| = {eq.clamp_ratio:.6g} > mu_B",
                )
            )
            pending.remove(m)
    h = step
    prev: Equilibrium | None = None
    stopped = "reached dl_to"
    while (dl_to - eq.dl) * direction > 1e-15:
        if stop_after_slips and mu_b and not pending:
            stopped = "B slipped for every mu_B"
            break
        if abs(eq.f_a) > max_force:
            stopped = f"|F_A| = {abs(eq.f_a):.4g} above max_force"
            break
        dl1 = eq.dl + direction * h
        if (dl_to - dl1) * direction < 0:
            dl1 = dl_to
        pred = None
        if prev is not None and prev.regions == eq.regions and prev.dl != eq.dl:
            pred = vector(eq) + (vector(eq) - vector(prev)) * (dl1 - eq.dl) / (eq.dl - prev.dl)
        try:
            eq1 = continue_to(eq, dl1, pred)
            if not _continuous(eq, eq1, pred):
                raise SolveError("jumped to another KKT point")
        except SolveError:
            h /= 2
            if h < 1e-10:
                found.append(_branch_end(eq, direction))
                stopped = f"no solution of {eq.pattern()!r} beyond Delta_l = {eq.dl!r}"
                break
            continue
        ind0, ind1 = indicators(eq), indicators(eq1)
        crossing = [i for i, (v, _) in ind1.items() if v < 0 and ind0.get(i, (math.inf, 0))[0] >= 0]
        branch = _Branch(eq, eq1)
        if crossing:
            located = _earliest(branch, crossing, eq, eq1)
            dl_star, ind, at, nxt = located[0]
            _clamp_events(branch, eq, branch.at(dl_star) if nxt is not None else at, pending, found)
            _fold_events(samples, at, found)
            s = at.contacts[ind.index].s_from if nxt is not None else indicators(at)[ind][1]
            try:
                if nxt is not None:
                    new, note = continue_to(nxt, dl_star + direction * SWITCH_OFFSET), ""
                    if violated(new, tol=1e-9):
                        new, note = _next_set(at, ind, s, dl_star + direction * SWITCH_OFFSET, n)
                else:
                    new, note = _next_set(at, ind, s, dl_star + direction * SWITCH_OFFSET, n)
            except SolveError as exc:
                found.append(Event(ind.kind, dl_star, eq.pattern(), "?", s, ind.side, at, note=str(exc)))
                samples.append(at)
                stopped = f"no contact set found after the {ind.kind.value} at Delta_l = {dl_star!r}"
                break
            also = [o.describe() for d2, o, _, _ in located[1:] if abs(d2 - dl_star) < 1e-9]
            if also:
                note = "; ".join([note] * bool(note) + [f"together with {a}" for a in also])
            found.append(Event(ind.kind, dl_star, eq.pattern(), new.pattern(), s, ind.side, at, note=note))
            samples += [at, new]
            prev, eq, h = None, new, step / 4
            continue
        _clamp_events(branch, eq, eq1, pending, found)
        _fold_events(samples, eq1, found)
        if (eq.min_eig >= 0) != (eq1.min_eig >= 0):
            dl_s = branch.root(lambda e: e.min_eig, eq.dl, eq1.dl)
            at = branch.at(dl_s)
            found.append(Event(EventKind.STABILITY, dl_s, at.pattern(), at.pattern(), math.nan, 0, at))
        prev, eq = eq, eq1
        samples.append(eq)
        h = _next_step(ind0, ind1, abs(eq1.dl - samples[-2].dl), step)
    return Path(vessel, tuple(samples), tuple(found), stopped)


#: largest change of the primal unknowns (theta [rad], lengths and wall parameters [r_o]) in one
#: step without a secant predictor; with one, the corrector must stay below a quarter of the
#: predicted change
JUMP = 0.05


def _continuous(e0: Equilibrium, e1: Equilibrium, pred: np.ndarray | None = None) -> bool:
    """Whether e1 continues e0's branch (Newton can converge to another KKT point of the set)."""
    x0, x1 = e0.state[1], e1.state[1]
    if pred is None:
        return float(np.abs(x1 - x0).max()) <= JUMP
    xp = pred[: x0.size]
    return float(np.abs(x1 - xp).max()) <= 0.25 * float(np.abs(xp - x0).max()) + 1e-9


def _branch_end(eq: Equilibrium, direction: float) -> Event:
    """The contact set has no solution beyond eq (steps of 1e-10 fail): a fold in Delta_l.

    Reported with the smallest singular value of the KKT matrix there (-> 0 at a fold) and the
    contact set that stage 1 finds a little beyond; where the rod lands is not followed.
    """
    pr, x, lam = eq.state
    _, jac = pr._kkt(np.r_[x, lam], eq.length)
    smin = float(np.linalg.svd(np.asarray(jac), compute_uv=False)[-1])
    beyond = eq.dl + direction * 1e-4
    try:
        us = solve_uniform(eq.vessel, beyond, n=800)
        landed = (
            ", ".join(f"{side_name(p.side)} {'line' if p.line else 'point'}" for p in us.placements())
            or "free"
        )
    except SolveError as exc:
        landed = f"stage 1 failed ({exc})"
    note = (
        f"smallest singular value of the KKT matrix {smin:.2e}; stage 1 at Delta_l = {beyond:.6g} "
        f"finds: {landed}"
    )
    return Event(EventKind.END, eq.dl, eq.pattern(), "?", math.nan, 0, eq, note=note)


def _next_step(ind0: dict, ind1: dict, h: float, step: float) -> float:
    """The next step: at most ``step``, at most twice the last, and at most 1.3 times the distance
    to the nearest zero predicted by the secant of a falling indicator (so a crossing is
    bracketed by a short step and a dip that does not reach zero is walked through in short steps).
    """
    h_new = min(step, 2 * h)
    for i, (v1, _) in ind1.items():
        v0 = ind0.get(i, (math.nan, 0))[0]
        if v1 < v0 and math.isfinite(v0):
            h_new = min(h_new, max(1.3 * h * v1 / (v0 - v1), 1e-4 * step))
    return h_new


def _locate(branch: _Branch, ind: Indicator, e0: Equilibrium, e1: Equilibrium):
    """Delta_l of the event ``ind`` between e0 and e1: (dl, ind, state there, next set's state or None).

    A point contact's system is singular where its curvature margin vanishes (moving the contact
    along the wall then keeps position, tangency and curvature to first order), so point -> line
    is located on the line branch, regular through zero length, where the length vanishes. That
    branch is started at e1 (past the event) from the lowest-energy admissible line solution.
    """
    if ind.kind is EventKind.POINT_TO_LINE:
        line = _best_switch(e1, ind, e1.contacts[ind.index].s_from, e1.dl)
        if line is not None:
            lb = _Branch(line)
            try:
                d = lb.root(lambda e: e.contacts[ind.index].margin, e0.dl, e1.dl)
                at = lb.at(d)
                return d, ind, at, at
            except (SolveError, ValueError):
                pass
    d = branch.root(lambda e: _value(e, ind), e0.dl, e1.dl)
    return d, ind, branch.at(d), None


#: half-lengths [r_o] tried for a line contact opening from a point
SPREADS = (1e-4, 1e-3, 1e-2, 3e-2)


def _best_switch(at: Equilibrium, ind: Indicator, s: float, dl: float) -> Equilibrium | None:
    """The next contact set solved at ``dl`` from several guesses; the admissible one of least energy.

    The line structure near zero length has more than one KKT point (a spurious one with a
    shorter line and a higher energy was met on the circle), so the minimiser is chosen by energy.
    """
    spreads = SPREADS if ind.kind is EventKind.POINT_TO_LINE else SPREADS[:1]
    found = []
    for spread in spreads:
        try:
            new = switch(at, ind, s, dl, spread)
        except SolveError:
            continue
        if not violated(new, tol=1e-9):
            found.append(new)
    return min(found, key=lambda e: e.energy) if found else None


def _earliest(branch: _Branch, crossing: list[Indicator], e0: Equilibrium, e1: Equilibrium) -> list:
    """The crossings located, earliest first; one still >= 0 at the earliest root so far crosses
    later and is not located (so the consequences of an event, such as the gap next to a point
    contact whose margin went negative, cost nothing)."""
    located = []
    for ind in sorted(crossing, key=_priority):
        if located:
            best = min(located, key=lambda t: abs(t[0] - e0.dl))[0]
            try:
                if _value(branch.at(best), ind) >= 0:
                    continue
            except SolveError:
                pass
        located.append(_locate(branch, ind, e0, e1))
    return sorted(located, key=lambda t: (abs(t[0] - e0.dl), _priority(t[1])))


def _priority(ind: Indicator) -> int:
    # a point contact whose margin vanishes also lets the gap next to it touch zero at the same
    # Delta_l: the curvature event is the cause
    order = [EventKind.POINT_TO_LINE, EventKind.LINE_TO_POINT, EventKind.LIFT_OFF, EventKind.CONTACT]
    return order.index(ind.kind) if ind.kind in order else len(order)


def _next_set(at: Equilibrium, ind: Indicator, s: float, dl: float, n: int) -> tuple[Equilibrium, str]:
    """The contact set after an event, solved just past it; stage 1 decides if the rule's set fails."""
    new = _best_switch(at, ind, s, dl)
    if new is not None:
        return new, ""
    errors = []
    for factor in (1e2, 1e3, 1e4):
        d = at.dl + (dl - at.dl) * factor
        try:
            return solve(
                at.vessel, d, n=n
            ), f"contact set after the event found by stage 1 at Delta_l = {d:.9g}"
        except SolveError as exc:
            errors.append(str(exc))
    raise SolveError("; ".join(errors))


def _holds(eq: Equilibrium, mu_b: float) -> bool:
    """B holds: mu_B |Q_B| >= |P_B|, or B carries no load (a force-free start, where the ratio is
    round-off over round-off; whether B slips at once shows on the first step)."""
    return eq.clamp_margin(mu_b) >= 0 or abs(eq.p_b) + abs(eq.q_b) < 1e-9


def _clamp_events(branch: _Branch, e0: Equilibrium, e1: Equilibrium, pending: list, found: list) -> None:
    for m in list(pending):
        if not _holds(e1, m) and _holds(e0, m):
            if e0.clamp_margin(m) < 0:
                # e0 is force-free: B slips as soon as it is loaded
                note = f"B slips at once: |P_B|/|Q_B| = {e1.clamp_ratio:.6g} > mu_B at Delta_l = {e1.dl:.3g}"
                found.append(
                    Event(EventKind.CLAMP_SLIP, e0.dl, e0.pattern(), e0.pattern(), math.nan, 0, e0, m, note)
                )
                pending.remove(m)
                continue
            d = branch.root(lambda e, m=m: e.clamp_margin(m), e0.dl, e1.dl)
            at = branch.at(d)
            found.append(Event(EventKind.CLAMP_SLIP, d, at.pattern(), at.pattern(), math.nan, 0, at, m))
            pending.remove(m)


def _fold_events(samples: list, e1: Equilibrium, found: list) -> None:
    """A turning point of F_A along Delta_l between the last samples (a fold under force control)."""
    if len(samples) < 2:
        return
    e_m, e0 = samples[-2], samples[-1]
    d0 = (e0.f_a - e_m.f_a) * (e0.dl - e_m.dl)
    d1 = (e1.f_a - e0.f_a) * (e1.dl - e0.dl)
    if d0 == 0 or d1 == 0 or (d0 > 0) == (d1 > 0):
        return
    if e_m.regions == e0.regions == e1.regions:
        br = _Branch(e_m, e0, e1)
        sign = 1.0 if d0 > 0 else -1.0
        lo, hi = sorted((e_m.dl, e1.dl))
        r = minimize_scalar(
            lambda d: -sign * br.at(d).f_a, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10}
        )
        at, note = br.at(float(r.x)), ""
    else:
        at, note = e0, "at a change of the contact set (a corner of F_A)"
    found.append(Event(EventKind.FOLD, at.dl, at.pattern(), at.pattern(), math.nan, 0, at, note=note))


def events(vessel: Vessel, dl_from: float, dl_to: float, **options) -> list[Event]:
    """The events of the path from ``dl_from`` to ``dl_to`` (see :func:`follow` for the options)."""
    return list(follow(vessel, dl_to, dl_from=dl_from, **options).events)


@dataclass(frozen=True)
class DlMax:
    """Delta_l_max for one mu_B and direction.

    Attributes
    ----------
    mu_b : float
    direction : str
        "push" (Delta_l_max^(C)) or "pull" (Delta_l_max^(T)).
    dl_max : float or None
        |Delta_l| where B first slips [r_o]; 0 if it cannot hold the start state; None if it
        holds over the whole path followed.
    equilibrium : Equilibrium
        The state there (or the last one followed).
    note : str
    """

    mu_b: float
    direction: str
    dl_max: float | None
    equilibrium: Equilibrium
    note: str = ""


def dl_max(vessel: Vessel, mu_b: float, direction: str, *, limit: float = 1.0, **options) -> DlMax:
    """Delta_l_max^(C) (``direction="push"``) or ^(T) (``"pull"``): the first |Delta_l| from 0 where B slips.

    Follows the path from Delta_l = 0 up to ``limit`` in |Delta_l| (see :func:`follow`).
    """
    if direction not in ("push", "pull"):
        raise ValueError(f"direction = {direction!r}: expected 'push' or 'pull'")
    if not (math.isfinite(mu_b) and mu_b >= 0):
        raise ValueError(f"mu_b = {mu_b!r}: expected a friction coefficient >= 0")
    sign = 1.0 if direction == "push" else -1.0
    p = follow(vessel, sign * limit, mu_b=(mu_b,), stop_after_slips=True, **options)
    ev = p.slip(mu_b)
    if ev is None:
        return DlMax(
            mu_b,
            direction,
            None,
            p.samples[-1],
            f"B holds up to Delta_l = {p.samples[-1].dl:.6g} ({p.stopped})",
        )
    return DlMax(mu_b, direction, abs(ev.dl), ev.equilibrium, ev.note)
