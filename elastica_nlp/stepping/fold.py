"""One force-controlled step, through a fold of the force-controlled path if it fails there.

A force step that fails may be a limit point of the force-controlled path (a fold: F_A passes
a maximum along the branch and the rod would snap through). The branch is then followed in
displacement control (Delta_l_A as input, B stuck until its slip event) from the last verified
state: if F_A is seen to pass a maximum the fold is located and recorded as a ``fold`` event,
and force control resumes where F_A regains the fold's value (a ``fold_landing`` event, the
state the snap-through lands on); a slip of B on the way ends the loading as under force
control. If F_A does not pass a maximum the displacement-controlled steps only bridge a
numerical difficulty and force control resumes at the target force. docs/model.md, "Folds".
"""

from __future__ import annotations

import math
from collections.abc import Callable

from scipy.optimize import brentq, minimize_scalar

from ..mechanics.equilibrium import StepResult
from ..mechanics.patterns import ClampMode, Control
from .events import FOLD, FOLD_LANDING, MAX_FORCE, Event, EventKey, EventKind
from .stepper import StepOutcome, Stepper, StepperError, StepperState

__all__ = ["follow_force", "MAX_FOLD_STEPS", "MAX_FOLD_STEP"]

Progress = Callable[[str], None]

#: displacement-controlled steps tried through one fold, and the largest step [r_o]
MAX_FOLD_STEPS, MAX_FOLD_STEP = 400, 0.02


def follow_force(
    st: Stepper,
    state: StepperState,
    target: float,
    results: list[StepResult],
    events: list[Event],
    progress: Progress | None,
) -> tuple[StepperState, bool]:
    """One force-controlled step to ``target`` (appended to ``results``/``events``), through a
    fold or a numerical difficulty in displacement control if the force step fails.

    Returns the state reached (force control, at ``target`` unless B slipped) and whether B
    slipped. A failure carries the whole path.
    """
    try:
        out = st.step(state, target)
    except StepperError as exc:
        if exc.kind == "chatter":
            # transitions back and forth at one force (e.g. separation and contact again at a
            # corner of the path): a limit point where the path meets the wall. Keep none of it
            # and follow the branch from the start of the step.
            return _FoldPass(st, state, target, results, events, progress, exc).run()
        results += exc.results
        events += exc.events
        if exc.kind == "unmodelled" or _grid_limited(st, exc):
            exc.results, exc.events = list(results), list(events)
            raise
        return _FoldPass(st, exc.state, target, results, events, progress, exc).run()
    results += out.results
    events += out.events
    if progress:
        r = out.state.result
        progress(f"F_A = {out.state.input:+.4f}  dl = {r['dl']:+.6f}  {r.label}")
    return out.state, out.stopped


def _grid_limited(st: Stepper, exc: StepperError) -> bool:
    """The step failed only on verification residuals with the grid already at its finest: the
    boundary layers of a very large force are not resolved, which the other control does not
    change (no fold behind it)."""
    r = exc.failed
    if not (st.ladder.is_finest(st.disc) and exc.kind == "no_convergence" and r is not None):
        return False
    # converged (an unconverged solve has no residuals) with an equation's residual beyond the
    # verification's tolerance
    ver = r.verification
    return any(not math.isfinite(v) or v > ver.tol for v in ver.residuals.values())


class _FoldPass:
    """Following the branch of ``state`` in displacement control until F_A reaches ``target``, or
    regains the value of a fold passed on the way, or B slips (see the module docstring).

    Its state: the displacement-controlled equilibria in the order of Delta_l_A (``trail``) and
    the events among them (``tev``), the limit point once located (``fold``: F_A there and its
    equilibrium), the index in ``trail`` of the largest sense * F_A so far (``best``) and of the
    first equilibrium not yet scanned (``scan``).
    """

    def __init__(
        self,
        st: Stepper,
        state: StepperState,
        target: float,
        results: list[StepResult],
        events: list[Event],
        progress: Progress | None,
        failure: StepperError,
    ) -> None:
        self.st, self.state, self.target = st, state, target
        self.results, self.events, self.progress, self.failure = results, events, progress, failure
        self.F0 = state.result.values["F_A"]
        self.sense = math.copysign(1.0, target - self.F0)
        self.trail: list[StepResult] = [state.result]
        self.tev: list[Event] = []
        self.fold: tuple[float, StepResult] | None = None
        self.best, self.scan = 0, 1
        self.sd: Stepper | None = None  # the displacement-controlled stepper, once the pass runs

    def give_up(self, why: str, at: StepperState) -> StepperError:
        folds = [e for e in self.tev if e.key.kind is EventKind.FOLD]
        if folds:
            v = folds[0].result.values
            why += (
                f"; the force-controlled path has a limit point (fold) at F_A = {v['F_A']:.10g}, "
                f"Delta_l = {v['dl']:.6g}, where the rod snaps through, and its branch, followed in "
                "displacement control, regains neither that force nor a slip of B before it ends: "
                "where the snap-through lands is not modelled"
            )
        trail = self.trail
        # a path ordered in Delta_l_A, the fold point in its place
        trail_events = sorted(
            self.tev, key=lambda e: next((i for i, r in enumerate(trail) if r is e.result), 0)
        )
        return StepperError(
            f"{self.failure}; followed in displacement control from F_A = {self.F0:.10g}: {why}",
            at,
            self.results + trail[1:],
            self.events + trail_events,
            kind="fold" if folds else self.failure.kind,
        )

    def run(self) -> tuple[StepperState, bool]:
        try:
            self.sd = self.st.sibling(Control.DISPLACEMENT)
            cur = self.sd.adopt(self.state)
        except (StepperError, ValueError):
            raise self.give_up("the state does not continue in displacement control", self.state) from None
        # On a branch that is stable under force control Delta_l_A grows with F_A (B stuck: positive
        # stiffness), so the motion in Delta_l_A that continues the loading has the force's sense.
        direction = self.sense
        step = _first_step(self.results)
        self.trail = [cur.result]
        for _ in range(MAX_FOLD_STEPS):
            u0 = cur.input
            try:
                out = self.sd.step(cur, u0 + direction * step)
            except StepperError as exc:
                if step > 1e-6:
                    step *= 0.25
                    continue
                raise self.give_up(
                    f"no verified equilibrium beyond Delta_l_A = {u0:.10g} ({exc})", cur
                ) from None
            stuck = self.take(out, cur)
            landed = self.scan_trail()
            if landed is not None:
                if self.fold is not None and landed.input != self.target:
                    return follow_force(
                        self.st, landed, self.target, self.results, self.events, self.progress
                    )
                return landed, False
            if stuck is not None:
                return self.finish(len(self.trail) - 1, stuck, MAX_FORCE), True
            cur = out.state
            step = min(1.5 * step, MAX_FOLD_STEP)
        goal = self.target if self.fold is None else self.fold[0]
        raise self.give_up(f"F_A did not regain {goal:.10g} within {MAX_FOLD_STEPS} steps", cur)

    def take(self, out: StepOutcome, cur: StepperState) -> StepResult | None:
        """Add a displacement step's equilibria up to a slip of B to ``trail`` (and its events to
        ``tev``); the slip point with B still stuck (also added), or None without a slip."""
        slip = next((e for e in out.events if e.key.kind.slips_clamp), None)
        k_slip = next(i for i, r in enumerate(out.results) if r is slip.result) if slip else len(out.results)
        self.trail += out.results[:k_slip]
        self.tev += [
            e for e in out.events if e is not slip and any(e.result is r for r in out.results[:k_slip])
        ]
        if slip is None:
            return None
        # the slip point with B still stuck: the force may regain the fold's value before it
        try:
            stuck = _stuck_at(self.sd, self.trail[-1], slip)
        except StepperError as exc:
            raise self.give_up(
                f"B slips at Delta_l_A = {slip.input:.10g}, not verified with B stuck ({exc})", cur
            ) from None
        self.trail.append(stuck)
        return stuck

    def finish(self, upto: int, last: StepResult, kind: EventKey | None) -> StepperState:
        """Keep ``trail[1:upto]``, then ``last`` as a force-controlled state (event ``kind``)."""
        trail = self.trail
        kept = trail[1:upto]
        self.results.extend(kept)
        # events in path order, their input the force as everywhere on a force-controlled path
        where = {id(r): i for i, r in enumerate(trail)}
        passed = sorted(
            (e for e in self.tev if where.get(id(e.result), upto) < upto), key=lambda e: where[id(e.result)]
        )
        self.events.extend(Event(e.key, e.result.values["F_A"], e.before, e.after, e.result) for e in passed)
        back = self.st.adopt(StepperState(last))
        self.results.append(back.result)
        if kind is not None:
            self.events.append(Event(kind, back.input, last.label, back.result.label, back.result))
        if self.progress:
            v = back.result.values
            self.progress(
                f"F_A = {back.input:+.4f}  dl = {v['dl']:+.6f}  {back.result.label} (force control again)"
            )
        return back

    def scan_trail(self) -> StepperState | None:
        """Scan the new part of ``trail`` for the limit point and for where F_A regains the
        fold's value (or reaches ``target``); the force-controlled state there, if reached."""
        trail, sense = self.trail, self.sense
        while self.scan < len(trail):
            r = trail[self.scan]
            f = sense * r.values["F_A"]
            if self.fold is None and f >= sense * trail[self.best].values["F_A"]:
                self.best = self.scan
            elif self.fold is None:
                # F_A turned back: a limit point of the force-controlled path at or near trail[best]
                fold = self.fold = _locate_fold(self.sd, trail, self.best, sense)
                at = _insert(trail, fold[1], sense)
                self.tev.append(Event(FOLD, fold[0], fold[1].label, fold[1].label, fold[1]))
                if self.progress:
                    self.progress(
                        f"fold (limit point) at F_A = {fold[0]:+.6f}, dl = {fold[1].values['dl']:+.6f}: "
                        "followed in displacement control"
                    )
                self.scan = at + 1
                continue
            goal = self.target if self.fold is None else self.fold[0]
            if sense * (r.values["F_A"] - goal) >= 0:
                land = _land(self.sd, trail[self.scan - 1], r, goal)
                return self.finish(self.scan, land, FOLD_LANDING if self.fold is not None else None)
            self.scan += 1
        return None


def _first_step(results: list[StepResult]) -> float:
    """Initial Delta_l_A step: the last force step's change in Delta_l_A, within [1e-4, 0.01]."""
    if len(results) >= 2:
        d = abs(results[-1].values["dl_A"] - results[-2].values["dl_A"])
        if math.isfinite(d) and d > 0:
            return min(max(d, 1e-4), 0.01)
    return 1e-3


def _insert(trail: list[StepResult], r: StepResult, direction: float) -> int:
    """Put the located fold point ``r`` into the Delta_l_A-ordered ``trail``; its index."""
    for i, x in enumerate(trail):
        if x is r:
            return i
    i = sum(1 for x in trail if direction * (x.values["dl_A"] - r.values["dl_A"]) < 0)
    trail.insert(i, r)
    return i


def _same_branch(a: StepResult, b: StepResult) -> bool:
    return a.pattern == b.pattern and a.wall_mode == b.wall_mode and a.clamp_mode == b.clamp_mode


def _stuck_at(sd: Stepper, before: StepResult, slip: Event) -> StepResult:
    """The equilibrium at the slip point with B still stuck (at its friction limit)."""
    if before.clamp_mode is not ClampMode.STICK:
        raise StepperError(
            f"B slips at Delta_l_A = {slip.input:.10g} from a slipping state", StepperState(before), [], []
        )
    return sd.on_branch(StepperState(before), slip.input)


def _locate_fold(sd: Stepper, trail: list[StepResult], b: int, sense: float) -> tuple[float, StepResult]:
    """The maximum of sense * F_A along the displacement branch around ``trail[b]``.

    Bounded scalar maximisation between the neighbours on the same branch; where the extreme sits
    at a transition (a corner of the path, e.g. the onset of a contact) the sample is the limit
    point.
    """
    r = trail[b]
    nb = [trail[i] for i in (b - 1, b + 1) if 0 <= i < len(trail) and _same_branch(trail[i], r)]
    if not nb:
        return r.values["F_A"], r
    lo = min([r] + nb, key=lambda x: x.values["dl_A"]).values["dl_A"]
    hi = max([r] + nb, key=lambda x: x.values["dl_A"]).values["dl_A"]
    st = StepperState(r)
    cache: dict[float, StepResult] = {}

    def f(u: float) -> float:
        if u not in cache:
            cache[u] = sd.on_branch(st, u)
        return -sense * cache[u].values["F_A"]

    try:
        m = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
    except StepperError:
        return r.values["F_A"], r
    if -m.fun <= sense * r.values["F_A"]:
        return r.values["F_A"], r
    best = cache[float(m.x)]
    return best.values["F_A"], best


def _land(sd: Stepper, a: StepResult, b: StepResult, goal: float) -> StepResult:
    """The equilibrium between ``a`` and ``b`` along the displacement path with F_A = ``goal``."""
    if b.values["F_A"] == goal:
        return b
    # the branch of b (a may precede a transition, b starts the new branch)
    st = StepperState(b if not _same_branch(a, b) else a)
    cache: dict[float, StepResult] = {}

    def f(u: float) -> float:
        if u not in cache:
            cache[u] = sd.on_branch(st, u)
        return cache[u].values["F_A"] - goal

    try:
        u = brentq(f, a.values["dl_A"], b.values["dl_A"], xtol=1e-12, rtol=1e-15)
    except (StepperError, ValueError):
        return b
    return cache[u]
