"""Force-controlled loading until clamp B slips, through folds, without a fixed force ceiling.

:func:`load` raises |F_A| on a force grid until one of:

- clamp B slips (located exactly; the paper's Delta_l_max, Figs 5-6 and 9-11);
- B is shown to hold at every larger force (:func:`~elastica_nlp.stepping.clamp_limit.judge_clamp`:
  no maximal insertion);
- the user's own cap ``F_limit`` is reached without a decision (an error saying so).

Each force step passes a fold of the force-controlled path in displacement control where it
fails there (:func:`~elastica_nlp.stepping.fold.follow_force`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from ..channels import Channel
from ..mechanics.equilibrium import StepResult
from ..mechanics.patterns import Contact, WallMode
from .clamp_limit import RatioSample, Verdict, judge_clamp, tension_limit
from .events import Event
from .fold import follow_force
from .stepper import Stepper, StepperError, StepperState

__all__ = ["Loaded", "load", "force_grid", "follow_force", "clamp_ratio"]

Progress = Callable[[str], None]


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
    """Raise |F_A| along ``grid`` (times ``sgn``, from the F_A of ``state``: zero where the rod
    starts unloaded, :meth:`Stepper.start`) until B slips, holds for good, or ``F_limit`` (a cap
    on that ramp).

    Raises :class:`StepperError` when the path cannot be followed further; its message then
    says where the clamp ratio stands.
    """
    results: list[StepResult] = [state.result]
    events: list[Event] = []
    samples: list[RatioSample] = []
    mu_B = st.friction.mu_clamp
    tension = sgn < 0
    F0 = state.input
    for F in grid:
        if F_limit is not None:
            F = min(F, F_limit)
        try:
            state, stopped = follow_force(st, state, F0 + sgn * F, results, events, progress)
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
