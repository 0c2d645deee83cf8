"""Step control: the trial step on the current branch, its halvings and their ladder.

A trial step to the next input first tries Newton alone from the branch predictor, down to an
eighth of the step (a failed Newton solve costs a millisecond, an Ipopt fallback that finds nothing
a quarter second); then the primal-dual warm start with the Ipopt fallback, at the first two step
sizes also a cold start from the shape alone, halving the step up to ``max_halvings`` times; in
displacement control then shorter steps still (:attr:`StepControl.extra_halvings`), after which
the next trials of the same :meth:`Stepper.step` grow again by doubling from the step that
worked (:class:`StepSize`). A step that finds nothing is a fold (the input passes a limit point)
or a failure to converge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..mechanics.equilibrium import StepResult
from ..mechanics.patterns import Control
from ..model.inputs import SolverOptions
from .events import Event
from .outcome import StepperError, StepperState
from .solver import BranchSolver, verified

__all__ = ["StepControl", "StepSize"]


@dataclass
class StepSize:
    """The step control's state within one call of :meth:`Stepper.step`.

    ``reduced`` is None until a trial needed the extra halvings; from then on it is the step of the
    last trial, and the next trial starts at twice it instead of at the target.
    """

    reduced: float | None = None

    def goal(self, u0: float, target: float) -> float:
        """Where the next trial from ``u0`` aims."""
        if self.reduced is not None and abs(2 * self.reduced) < abs(target - u0):
            return u0 + math.copysign(2 * abs(self.reduced), target - u0)
        return target

    def took(self, u0: float, u1: float) -> None:
        """A trial from ``u0`` reached ``u1``: the next one tries twice that step."""
        if self.reduced is not None:
            self.reduced = u1 - u0


class StepControl:
    """Trial steps along the branch of a state (see the module docstring).

    Parameters
    ----------
    solver : BranchSolver
        Solves the trials (counted as ``trial`` solves).
    control : Control
        The stepper's; only displacement control takes the extra halvings.
    options : SolverOptions
        Whether Newton is tried first (``newton``).
    max_halvings : int
        Step halvings tried before giving up.
    xtol : float
        The shortest extra halving [input units].
    """

    def __init__(
        self,
        solver: BranchSolver,
        control: Control,
        options: SolverOptions,
        *,
        max_halvings: int,
        xtol: float,
    ) -> None:
        self.solver, self.control, self.opts = solver, control, options
        self.max_halvings, self.xtol = max_halvings, xtol
        #: displacement control: halvings tried past ``max_halvings`` (near the taut-string bound a
        #: step of the sample spacing / 2^6 can change |F_A| by more than the grid reaches)
        self.extra_halvings = 16

    def _branch(self, cur: StepperState, u: float, guess, *, fallback: bool = True) -> StepResult:
        return self.solver.branch(cur, u, guess, purpose="trial", fallback=fallback)

    def trial(
        self,
        cur: StepperState,
        target: float,
        size: StepSize,
        results: list[StepResult],
        events: list[Event],
    ) -> tuple[StepResult, float]:
        """A verified equilibrium on the branch of ``cur`` towards ``target`` and its input: at
        ``target`` or at a step halved from it. :class:`StepperError` (``kind`` 'fold' or
        'no_convergence', with the path so far ``results``, ``events``) if there is none."""
        u0 = cur.input
        found = self._newton_first(cur, target)
        if found is not None:
            return found
        tried: list[float] = []
        r, u1 = self._halvings(cur, target, tried)
        if verified(r):
            return r, u1
        if self.control is Control.DISPLACEMENT:
            # only where the regular halvings have failed (paths that never get here are unchanged):
            # shorter steps still, growing again by doubling from the one that succeeds
            for _ in range(self.extra_halvings):
                if abs(u1 - u0) < self.xtol:
                    break
                r = self._branch(cur, u1, cur.result)
                if verified(r):
                    size.reduced = u1 - u0
                    return r, u1
                tried.append(u1)
                u1 = u0 + 0.5 * (u1 - u0)
        raise self._no_step(cur, r, tried, results, events)

    def _newton_first(self, cur: StepperState, target: float) -> tuple[StepResult, float] | None:
        """Newton alone from the branch predictor, down to an eighth of the step."""
        if not (self.opts.newton and cur.result._tangent is not None):
            return None
        u0, u1 = cur.input, target
        for _ in range(4):
            r = self._branch(cur, u1, cur.result, fallback=False)
            if verified(r):
                return r, u1
            u1 = u0 + 0.5 * (u1 - u0)
        return None

    def _halvings(self, cur: StepperState, target: float, tried: list[float]) -> tuple[StepResult, float]:
        """The warm (and at the first two sizes cold) starts, halving the step: the first verified
        equilibrium and its input, else the last failed solve and the next shorter input."""
        u0, u1 = cur.input, target
        for k in range(self.max_halvings + 1):
            # retries: the primal-dual warm start; at the first two step sizes also a cold start
            # from the shape alone; then shorter steps
            guesses = (cur.result, cur.result.to_guess()) if k < 2 else (cur.result,)
            for guess in guesses:
                r = self._branch(cur, u1, guess)
                if verified(r):
                    return r, u1
            tried.append(u1)
            u1 = u0 + 0.5 * (u1 - u0)
        return r, u1

    def _no_step(self, cur, r: StepResult, tried, results, events) -> StepperError:
        u0 = cur.input
        kind = "fold" if looks_like_fold(cur, results) else "no_convergence"
        what = (
            "the input passes a limit point (fold / snap-through): no nearby equilibrium on this branch"
            if kind == "fold"
            else "no converged equilibrium"
        )
        return StepperError(
            f"{what} on branch '{cur.result.label}' beyond input {u0:.10g} "
            f"(tried {len(tried)} steps down to {tried[-1] - u0:.3g} past it): {r.message}",
            cur,
            results,
            events,
            kind=kind,
            failed=r,
        )


def looks_like_fold(cur: StepperState, results: list[StepResult]) -> bool:
    """A limit point of the input: d(input)/d(Delta_l) has collapsed along the last steps."""
    pts = [r for r in results if r.pattern == cur.result.pattern][-3:]
    if len(pts) < 3:
        return False
    (a, b, c) = pts
    s1 = (b.value - a.value) / ((b.values["dl"] - a.values["dl"]) or math.inf)
    s2 = (c.value - b.value) / ((c.values["dl"] - b.values["dl"]) or math.inf)
    return abs(s2) < 0.2 * abs(s1)
