"""The transition decision: the successor pattern and friction modes at a located event.

What an event leads to is asked of the objects that own the mechanics: the pattern it happens on
(:meth:`~elastica_nlp.mechanics.patterns.Pattern.after`: a new contact, a separation, a point
opening into a line or a line shrinking to a point) or the event itself (the friction mode of the
region or of clamp B it switches, :class:`~elastica_nlp.stepping.events.EventKind`). Where neither
decides (a second contact where the pattern has no successor, a line contact releasing at one
end), :meth:`Transitions.undecided` is the one place that says so. Just past the event the friction
tests (the cone of the contact, its slip rate, clamp B's test and the output's rate) settle the
modes of the new branch (:meth:`Transitions.settle_modes`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..channels import Channel
from ..mechanics.equilibrium import Guess, Reference, StepResult
from ..mechanics.patterns import ClampMode, Contact, Control, Pattern, WallMode
from ..model.inputs import Friction, Wall
from .events import CLAMP_IN, CLAMP_OUT, Event, EventKey, EventKind
from .locate import EventLocator, NodeClearance
from .outcome import StepperError, StepperState
from .solver import BranchSolver

__all__ = ["Transitions", "FrictionTest"]


class FrictionTest(NamedTuple):
    """A quantity that decides a friction mode just past a transition: its value, the threshold it
    is compared with, and whether it is a rate (zero on the branch itself) or a level."""

    value: float
    threshold: float
    rate: bool = False


def _merge_line_ends(key: EventKey, guess: Guess, v: dict) -> None:
    """A line shrinking to a point: the point's wall force is the line's two end forces together."""
    for name, end in (("R_C", "R_D"), ("T_C", "T_D")):
        guess.values[key.output(name)] = v[key.output(name)] + v[key.output(end)]


#: how the guess of the successor pattern is made from the equilibrium at the event, by kind
#: (default: its shape and values as they are)
_GUESS_AFTER = {EventKind.LINE_TO_POINT: _merge_line_ends}


class Transitions:
    """The successor of an equilibrium at a located event (see the module docstring).

    Parameters
    ----------
    channel, friction, control
        The stepper's.
    solver : BranchSolver
        Solves the new branch (counted as ``transition`` solves).
    locator : EventLocator
        The event functions and slopes of a branch.
    probe : float
        The input step of the look past the transition [input units].
    """

    def __init__(
        self,
        channel: Channel,
        friction: Friction,
        control: Control,
        solver: BranchSolver,
        locator: EventLocator,
        *,
        probe: float,
    ) -> None:
        self.channel, self.friction, self.control = channel, friction, control
        self.solver, self.locator, self.probe = solver, locator, probe

    def _solve(self, pattern, wall_mode, clamp_mode, u, reference, guess) -> StepResult:
        return self.solver.solve(pattern, wall_mode, clamp_mode, u, reference, guess, purpose="transition")

    # -- the decision -------------------------------------------------------------------------------
    def decide(
        self,
        cur: StepperState,
        key: EventKey,
        u: float,
        at: StepResult,
        target: float,
        results: list[StepResult],
        events: list[Event],
    ) -> tuple[StepResult, bool]:
        """The equilibrium just past the event ``key`` located at input ``u`` (``at``: the branch's
        equilibrium there) on the way to ``target``, and True if the path stops there (force
        control: B slips, the force cannot rise further)."""
        pat, wm, cm = at.pattern, at.wall_mode, at.clamp_mode
        v = at.values
        ref = Reference(slip=v["S"] if math.isfinite(v.get("S", math.nan)) else 0.0, dl_B=v["dl_B"])
        guess: StepResult | Guess = at
        nxt = pat.after(key.name)
        mode = key.kind.wall_mode is not None or key.kind.clamp_mode is not None
        if nxt is None and not mode:
            nxt = self.undecided(cur, key, u, at, results, events)
        if key.kind is EventKind.CONTACT:
            u, guess, ref = self._onset(cur, nxt, u, at, cm, ref, target, results, events)
            pat, wm = nxt, WallMode.ROLL
        elif nxt is not None:
            # a change of the geometric pattern (separation, point <-> line): start from the shape
            pat, guess = nxt, self._guess_after(key, at)
            if nxt.contact is Contact.NONE:
                wm = None
        elif key.kind.wall_mode is not None:
            wm = key.kind.wall_mode
        else:
            if key.kind.slips_clamp and self.control is Control.FORCE:
                return self._stop_at_slip(cur, u, at, results, events), True
            cm = key.kind.clamp_mode
        new = self._solve(pat, wm, cm, u, ref, guess)
        if not new.success:
            raise StepperError(
                f"after '{key}' at input {u:.10g}: no verified '{pat.label}' equilibrium: {new.message}",
                cur,
                results,
                events,
            )
        # friction state just past the transition: stick first, slide if the cone says so
        return self.settle_modes(new, u, target), False

    def undecided(
        self,
        cur: StepperState,
        key: EventKey,
        u: float,
        at: StepResult,
        results: list[StepResult],
        events: list[Event],
    ) -> Pattern:
        """The successor pattern where neither the pattern nor the event decides it (the place for a
        pattern-free detector); today there is none: :class:`StepperError` with ``kind='unmodelled'``."""
        if key.kind is EventKind.CONTACT:
            raise StepperError(
                f"at input {u:.10g} the rod in '{at.label}' touches the other wall too: contact with both "
                "walls is not modelled",
                StepperState(at),
                results,
                events,
                kind="unmodelled",
            )
        raise StepperError(
            f"transition '{key}' at input {u:.10g} from '{at.label}' is not modelled "
            "(e.g. contact with both walls, or a line contact releasing at one end)",
            StepperState(at),
            results,
            events,
            kind="unmodelled",
        )

    def _onset(self, cur, nxt: Pattern, u, at: StepResult, cm, ref, target, results, events):
        """A new contact: (its onset input, the touching equilibrium as the guess, the references
        with the slip S of the new contact)."""
        wall = nxt.wall
        # the touching configuration, without the rolling condition (T = mu R = 0 there),
        # fixes the material point that touches and so the slip reference S of the new contact
        touch = self._solve(nxt, WallMode.SLIDE_FWD, cm, u, ref, touch_guess(self.channel, at, wall))
        if touch.verification.accurate:
            # the free and the point-contact discretisations touch at inputs a few 1e-9 apart:
            # take the onset where the contact branch itself has R_C = 0
            u, touch = self.zero_of(touch, "R_C", u, target)
        if not touch.verification.accurate:
            raise StepperError(
                f"contact with the {wall.value} wall at input {u:.10g}: {touch.message}",
                cur,
                results,
                events,
            )
        return u, touch, Reference(slip=touch.values["S"], dl_B=at.values["dl_B"])

    def _guess_after(self, key: EventKey, at: StepResult) -> Guess:
        g = at.to_guess()
        adjust = _GUESS_AFTER.get(key.kind)
        if adjust is not None:
            adjust(key, g, at.values)
        return g

    def _stop_at_slip(self, cur, u, at: StepResult, results, events) -> StepResult:
        """Force control: the located slip point of B is the answer (Delta_l_max)."""
        if not at.success:
            # never returned unverified
            raise StepperError(
                f"clamp B slips at input {u:.10g}, but that equilibrium does not verify: " + at.message,
                cur,
                results,
                events,
            )
        return at

    def zero_of(self, r: StepResult, key: str, u: float, target: float) -> tuple[float, StepResult]:
        """Newton (slope from each solve's tangent) or secant iterations for ``r.values[key] = 0`` on
        ``r``'s branch near input ``u``."""
        st = StepperState(r)
        h = math.copysign(self.probe, target - u)
        best = (abs(r.values[key]), u, r)
        u0, f0 = u, r.values[key]
        sl = self.locator.value_slopes(r).get(key)
        u1 = u - f0 / sl if sl else u + h
        if sl and abs(f0 / sl) > 100 * self.probe:
            u1 = u + h  # a tangent step that long is no local correction
        r1 = self._solve(r.pattern, r.wall_mode, r.clamp_mode, u1, st.reference, r)
        for _ in range(8):
            if not r1.verification.accurate:
                break
            f1 = r1.values[key]
            if abs(f1) < best[0]:
                best = (abs(f1), u1, r1)
            if abs(f1) < 1e-13 or f1 == f0:
                break
            sl = self.locator.value_slopes(r1).get(key)
            u0, f0, u1 = u1, f1, (u1 - f1 / sl if sl else u1 - f1 * (u1 - u0) / (f1 - f0))
            r1 = self._solve(r.pattern, r.wall_mode, r.clamp_mode, u1, st.reference, r1)
        return best[1], best[2]

    # -- the friction state just past a transition ---------------------------------------------------
    def settle_modes(self, new: StepResult, u: float, target: float) -> StepResult:
        """The equilibrium at ``u`` in the friction modes the branch takes just past it (towards
        ``target``): stuck and rolling first, slipping where the friction tests say so."""
        d = math.copysign(self.probe, target - u)
        st = StepperState(new)
        for _ in range(4):
            r = st.result
            # the branch just past u: its first-order prediction where every test it decides is
            # clear of its threshold by far more than the prediction's error, else a solve
            modes = self.predicted_modes(r, d)
            if modes is None:
                probe = self.solver.branch(st, u + d, purpose="transition")
                modes = self.modes_past(r, probe.values, probe.verification, d)[:2]
            wm, cm = modes
            if (wm, cm) == (r.wall_mode, r.clamp_mode):
                return r
            nr = self._solve(r.pattern, wm, cm, u, st.reference, r)
            if not nr.success:
                return r
            st = StepperState(nr)
        return st.result

    def modes_past(self, r: StepResult, v: dict, ver, d: float) -> tuple:
        """(wall mode, clamp mode, tests) just past a transition from ``r``, with ``v`` (and the
        clearances ``ver``) the values a probe step ``d`` further; tests maps each deciding quantity
        to its :class:`FrictionTest`."""
        wm, cm = r.wall_mode, r.clamp_mode
        v0 = r.values
        tests: dict[str, FrictionTest] = {}
        mu_l = self.friction.mu_wall
        if r.pattern.contact is not Contact.NONE and mu_l > 0:
            ratio = v["mu"]
            if wm is WallMode.ROLL:
                tests["ratio"] = FrictionTest(abs(ratio), mu_l)
                if abs(ratio) > mu_l:
                    wm = WallMode.SLIDE_FWD if ratio > 0 else WallMode.SLIDE_BWD
            elif wm in (WallMode.SLIDE_FWD, WallMode.SLIDE_BWD):
                tests["slip_rate"] = FrictionTest((v["S"] - v0["S"]) / abs(d), 0.0, rate=True)
                if wm.sign * (v["S"] - v0["S"]) < 0:
                    wm = WallMode.ROLL
        if r.clamp_mode is ClampMode.STICK and self.control is Control.DISPLACEMENT:
            e = self.locator.events_of(r, v, ver)  # re-armed just beyond the limit, as on the branch
            tests["clamp_out"] = FrictionTest(e[CLAMP_OUT], 0.0)
            tests["clamp_in"] = FrictionTest(e[CLAMP_IN], 0.0)
            if e[CLAMP_OUT] < 0:
                cm = ClampMode.SLIP_OUT
            elif e[CLAMP_IN] < 0:
                cm = ClampMode.SLIP_IN
        elif r.clamp_mode is not ClampMode.STICK and self.friction.mu_clamp > 0:
            # a frictionless clamp holds no axial load; else when the output no longer follows the
            # input (rigid-body rate 1), B sticks again
            rate = r.clamp_mode.sign * (v["dl_B"] - v0["dl_B"]) / abs(d)
            tests["output_rate"] = FrictionTest(rate, 0.5, rate=True)
            if rate < 0.5:
                cm = ClampMode.STICK
        return wm, cm, tests

    def predicted_modes(self, r: StepResult, d: float) -> tuple | None:
        """The modes of :meth:`modes_past` from the branch's first-order prediction, or None where a
        solve must decide: no tangent, or a test not clear of its threshold by 1e-9 plus ten times
        the prediction's nonlinearity along the tangent (the second difference of the quantity over
        +-d; near a singular Jacobian a long tangent makes the linear prediction poor)."""
        pp, pm = r.predicted(d), r.predicted(-d)
        if pp is None or pm is None:
            return None
        wm, cm, tp = self.modes_past(r, pp[0], NodeClearance(self.channel, pp[1]), d)
        _, _, tm = self.modes_past(r, pm[0], NodeClearance(self.channel, pm[1]), d)
        _, _, t0 = self.modes_past(r, r.values, r.verification, d)
        for k, test in tp.items():
            if k not in tm or k not in t0:
                return None
            zero = 0.0 if test.rate else t0[k].value
            err = abs(test.value + tm[k].value - 2 * zero)
            if not abs(test.value - test.threshold) > 1e-9 + 10 * err:
                return None
        return wm, cm


def touch_guess(channel: Channel, free: StepResult, wall: Wall) -> Guess:
    """Guess for a point contact at first touch: the free shape, contact at its closest approach."""
    sh = free.shape
    s_c = channel.touch_point(sh, wall)
    st = sh(np.array([s_c]))
    th_c = float(st[0, 0])
    w = channel.wall(wall)
    u_c = th_c if w.tangent_parametrised else float(channel.project(st[1, 0], st[2, 0], wall)[0][0])
    vals = dict(free.values)
    vals.update(s_C=s_c, theta_C=th_c, u_C=u_c, R_C=0.0, T_C=0.0, mu=0.0)
    vals["S"] = vals["dl_A"] - s_c + float(w.arc(np.array([u_c]), channel.p)[0])
    return Guess(vals, sh)
