"""Force-controlled loading until clamp B slips, through folds, without a fixed force ceiling.

:func:`load` raises |F_A| on a force grid until one of:

- clamp B slips (located exactly; the paper's Delta_l_max, Figs 5-6 and 9-11);
- B is shown to hold at every larger force (:func:`~elastica_nlp.stepping.clamp_limit.judge_clamp`:
  no maximal insertion);
- the user's own cap ``F_limit`` is reached without a decision (an error saying so).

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
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from scipy.optimize import brentq, minimize_scalar

from ..channels import Channel
from ..mechanics.equilibrium import StepResult
from ..mechanics.patterns import ClampMode, Contact, Control, WallMode
from .clamp_limit import RatioSample, Verdict, judge_clamp, tension_limit
from .events import FOLD, FOLD_LANDING, MAX_FORCE, Event, EventKey, EventKind
from .stepper import Stepper, StepperError, StepperState

__all__ = ["Loaded", "load", "force_grid", "follow_force", "clamp_ratio"]

Progress = Callable[[str], None]

#: displacement-controlled steps tried through one fold, and the largest step [r_o]
MAX_FOLD_STEPS, MAX_FOLD_STEP = 400, 0.02


def clamp_ratio(r: StepResult) -> float:
    """g = |P_B|/|Q_B| of one equilibrium [-] (inf where Q_B = 0)."""
    q = abs(r.values["Q_B"])
    return abs(r.values["P_B"]) / q if q > 0 else math.inf


def force_grid(dF: float, growth: float, uniform_until: float = math.inf) -> Iterator[float]:
    """|F_A| targets: steps ``dF`` up to ``uniform_until``, beyond it the larger of ``dF`` and
    ``growth`` |F_A| (transitions are located exactly whatever the grid)."""
    k, F = 0, 0.0
    while True:
        if F < uniform_until - 1e-12 * uniform_until:
            k += 1
            F = k * dF
        else:
            F = F + max(dF, growth * F)
        yield F


@dataclass
class Loaded:
    """What :func:`load` reached: the last state, the path, and how the loading ended."""

    state: StepperState
    results: list[StepResult]
    events: list[Event]
    #: "slip" (B slips: Delta_l_max), "holds" (no maximal insertion), or "cap" (F_limit reached)
    outcome: str
    verdict: Verdict | None = None
    samples: list[RatioSample] = field(default_factory=list)
    #: where the clamp ratio stands at the end, in words (for messages)
    status: str = ""


def _regime(r: StepResult) -> str:
    return r.label


def _status(samples: list[RatioSample], mu_B: float, tension: bool, channel: Channel) -> str:
    """Where the clamp ratio stands, for messages: last value, trend and (pull) the limit."""
    if not samples:
        return ""
    last = samples[-1]
    text = (
        f"clamp B holds, |P_B|/|Q_B| = {last.ratio:.6g} < mu_B = {mu_B:.6g} at |F_A| = {abs(last.force):.6g}"
    )
    if tension:
        lim = tension_limit(channel)
        text += f"; under tension it tends to cot(alpha) = {lim.ratio:.6g} ({lim.route}), " + (
            "mu_B is below it (so B slips at a larger force)"
            if mu_B < lim.ratio
            else "mu_B is above it (B holds at every force once the path is shown to follow that "
            "limit: not yet, short of the asymptotic regime or within the margin)"
        )
    else:
        text += (
            "; under compression it has no finite limit (it runs into a pole where Q_B reverses), "
            "so B slips at a larger force if the path can be continued"
        )
    return text


def load(
    st: Stepper,
    state: StepperState,
    sgn: float,
    grid: Iterator[float],
    F_limit: float | None,
    progress: Progress | None,
) -> Loaded:
    """Raise |F_A| along ``grid`` (times ``sgn``) until B slips, holds for good, or ``F_limit``.

    Raises :class:`StepperError` when the path cannot be followed further; its message then
    says where the clamp ratio stands.
    """
    results: list[StepResult] = [state.result]
    events: list[Event] = []
    samples: list[RatioSample] = []
    mu_B = st.friction.mu_clamp
    tension = sgn < 0
    for F in grid:
        if F_limit is not None:
            F = min(F, F_limit)
        try:
            state, stopped = follow_force(st, state, sgn * F, results, events, progress)
        except StepperError as exc:
            status = _status(samples, mu_B, tension, st.channel)
            if status:
                exc.args = (f"{exc}; {status}",)
            raise
        if stopped:
            return Loaded(state, results, events, "slip", samples=samples)
        r = state.result
        samples.append(
            RatioSample(
                r.values["F_A"],
                clamp_ratio(r),
                _regime(r),
                frozen=r.wall_mode is WallMode.ROLL,
                contact=r.pattern.contact is not Contact.NONE,
            )
        )
        verdict = judge_clamp(samples, mu_B, tension=tension, channel=st.channel)
        if verdict is not None and verdict.holds:
            return Loaded(state, results, events, "holds", verdict, samples)
        if F_limit is not None and F >= F_limit:
            status = _status(samples, mu_B, tension, st.channel)
            return Loaded(state, results, events, "cap", samples=samples, status=status)
    raise AssertionError("the force grid is endless")  # pragma: no cover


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
            return _through_fold(st, state, target, results, events, progress, exc)
        results += exc.results
        events += exc.events
        if exc.kind == "unmodelled" or _grid_limited(st, exc):
            exc.results, exc.events = list(results), list(events)
            raise
        return _through_fold(st, exc.state, target, results, events, progress, exc)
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
    finest = st.ladder.is_finest(st.disc)
    return finest and exc.kind == "no_convergence" and "residual" in str(exc) and "Ipopt" not in str(exc)


def _through_fold(
    st: Stepper,
    state: StepperState,
    target: float,
    results: list[StepResult],
    events: list[Event],
    progress: Progress | None,
    failure: StepperError,
) -> tuple[StepperState, bool]:
    """Follow the branch of ``state`` in displacement control until F_A reaches ``target``, or
    regains the value of a fold passed on the way, or B slips (see the module docstring)."""
    F0 = state.result.values["F_A"]
    sense = math.copysign(1.0, target - F0)

    def give_up(why: str, at: StepperState, trail: list[StepResult], tev: list[Event]) -> StepperError:
        folds = [e for e in tev if e.key.kind is EventKind.FOLD]
        if folds:
            v = folds[0].result.values
            why += (
                f"; the force-controlled path has a limit point (fold) at F_A = {v['F_A']:.10g}, "
                f"Delta_l = {v['dl']:.6g}, where the rod snaps through, and its branch, followed in "
                "displacement control, regains neither that force nor a slip of B before it ends: "
                "where the snap-through lands is not modelled"
            )
        # a path ordered in Delta_l_A, the fold point in its place
        trail_events = sorted(tev, key=lambda e: next((i for i, r in enumerate(trail) if r is e.result), 0))
        return StepperError(
            f"{failure}; followed in displacement control from F_A = {F0:.10g}: {why}",
            at,
            results + trail[1:],
            events + trail_events,
            kind="fold" if folds else failure.kind,
        )

    try:
        sd = st.sibling(Control.DISPLACEMENT)
        cur = sd.adopt(state)
    except (StepperError, ValueError):
        raise give_up(
            "the state does not continue in displacement control", state, [state.result], []
        ) from None
    # On a branch that is stable under force control Delta_l_A grows with F_A (B stuck: positive
    # stiffness), so the motion in Delta_l_A that continues the loading has the force's sense.
    direction = sense
    step = _first_step(results)
    trail: list[StepResult] = [cur.result]  # the displacement-controlled equilibria, in order
    tev: list[Event] = []
    fold: tuple[float, StepResult] | None = None  # F_A at the limit point, and its equilibrium
    best = 0  # index in ``trail`` of the largest sense * F_A so far
    scan = 1

    def finish(upto: int, last: StepResult, kind: EventKey | None) -> StepperState:
        """Keep ``trail[1:upto]``, then ``last`` as a force-controlled state (event ``kind``)."""
        kept = trail[1:upto]
        results.extend(kept)
        # events in path order, their input the force as everywhere on a force-controlled path
        where = {id(r): i for i, r in enumerate(trail)}
        passed = sorted(
            (e for e in tev if where.get(id(e.result), upto) < upto), key=lambda e: where[id(e.result)]
        )
        events.extend(Event(e.key, e.result.values["F_A"], e.before, e.after, e.result) for e in passed)
        back = st.adopt(StepperState(last))
        results.append(back.result)
        if kind is not None:
            events.append(Event(kind, back.input, last.label, back.result.label, back.result))
        if progress:
            v = back.result.values
            progress(
                f"F_A = {back.input:+.4f}  dl = {v['dl']:+.6f}  {back.result.label} (force control again)"
            )
        return back

    def scan_trail() -> StepperState | None:
        """Scan the new part of ``trail`` for the limit point and for where F_A regains the
        fold's value (or reaches ``target``); the force-controlled state there, if reached."""
        nonlocal fold, best, scan
        while scan < len(trail):
            r = trail[scan]
            f = sense * r.values["F_A"]
            if fold is None and f >= sense * trail[best].values["F_A"]:
                best = scan
            elif fold is None:
                # F_A turned back: a limit point of the force-controlled path at or near trail[best]
                fold = _locate_fold(sd, trail, best, sense)
                at = _insert(trail, fold[1], direction)
                tev.append(Event(FOLD, fold[0], fold[1].label, fold[1].label, fold[1]))
                if progress:
                    progress(
                        f"fold (limit point) at F_A = {fold[0]:+.6f}, dl = {fold[1].values['dl']:+.6f}: "
                        "followed in displacement control"
                    )
                scan = at + 1
                continue
            goal = target if fold is None else fold[0]
            if sense * (r.values["F_A"] - goal) >= 0:
                land = _land(sd, trail[scan - 1], r, goal)
                return finish(scan, land, FOLD_LANDING if fold is not None else None)
            scan += 1
        return None

    for _ in range(MAX_FOLD_STEPS):
        u0 = cur.input
        try:
            out = sd.step(cur, u0 + direction * step)
        except StepperError as exc:
            if step > 1e-6:
                step *= 0.25
                continue
            raise give_up(
                f"no verified equilibrium beyond Delta_l_A = {u0:.10g} ({exc})", cur, trail, tev
            ) from None
        slip = next((e for e in out.events if e.key.kind.slips_clamp), None)
        k_slip = next(i for i, r in enumerate(out.results) if r is slip.result) if slip else len(out.results)
        trail += out.results[:k_slip]
        tev += [e for e in out.events if e is not slip and any(e.result is r for r in out.results[:k_slip])]
        stuck = None
        if slip is not None:
            # the slip point with B still stuck: the force may regain the fold's value before it
            try:
                stuck = _stuck_at(sd, trail[-1], slip)
            except StepperError as exc:
                raise give_up(
                    f"B slips at Delta_l_A = {slip.input:.10g}, not verified with B stuck ({exc})",
                    cur,
                    trail,
                    tev,
                ) from None
            trail.append(stuck)
        landed = scan_trail()
        if landed is not None:
            back = landed
            if fold is not None and back.input != target:
                return follow_force(st, back, target, results, events, progress)
            return back, False
        if stuck is not None:
            return finish(len(trail) - 1, stuck, MAX_FORCE), True
        cur = out.state
        step = min(1.5 * step, MAX_FOLD_STEP)
    goal = target if fold is None else fold[0]
    raise give_up(f"F_A did not regain {goal:.10g} within {MAX_FOLD_STEPS} steps", cur, trail, tev)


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
