"""One verified solve on a branch: the grid in use, its refinement, and the budget of a step.

Every equilibrium the stepper computes goes through :meth:`BranchSolver.solve`: the exact pattern
NLP (:func:`~elastica_nlp.mechanics.equilibrium.solve_equilibrium`) on the grid in use, refined
along the :class:`~elastica_nlp.stepping.grid.GridLadder` where the solve converged but the
independent verification finds residuals of the grid (large forces make boundary layers); the finer
grid is kept for the rest of the path. Each solve is counted, by purpose, in the stepper's
:class:`~elastica_nlp.stepping.outcome.StepperStats`, and against the budget of the step that asked
for it.
"""

from __future__ import annotations

from ..channels import Channel
from ..mechanics.equilibrium import Reference, StepResult, solve_equilibrium
from ..mechanics.patterns import ClampMode, Control, Pattern, WallMode
from ..mechanics.state import CONVERGED
from ..model.inputs import Discretisation, Friction, SolverOptions
from .grid import GridLadder
from .outcome import StepperState, StepperStats

__all__ = ["BranchSolver", "BudgetExhausted", "CONVERGED", "verified"]


class BudgetExhausted(Exception):
    """The solves one call of :meth:`Stepper.step` may spend are spent."""


class BranchSolver:
    """Solves the equilibrium of one pattern and friction state at one input (see the module
    docstring).

    Attributes
    ----------
    disc : Discretisation
        The grid in use (refined by :meth:`solve` where needed).
    ladder : GridLadder
        Its refinement.
    max_refinements : int
        Grid refinements one solve may take.
    max_solves : int
        Bound on the solves of one budget (:meth:`new_budget`: retries, event location).
    """

    def __init__(
        self,
        channel: Channel,
        friction: Friction,
        control: Control,
        options: SolverOptions,
        grid: Discretisation,
        stats: StepperStats,
    ) -> None:
        self.channel, self.friction, self.control, self.opts = channel, friction, control, options
        self.disc = grid
        self.ladder = GridLadder.from_requested(grid)
        self.stats = stats
        self.max_refinements = 2
        self.max_solves = 400
        self._used = 0

    def new_budget(self) -> None:
        """Start counting the solves of a new step against :attr:`max_solves`."""
        self._used = 0

    def solve(
        self,
        pattern: Pattern,
        wall_mode: WallMode | None,
        clamp_mode: ClampMode,
        u: float,
        reference: Reference,
        guess,
        *,
        purpose: str,
        fallback: bool = True,
    ) -> StepResult:
        """The equilibrium at input ``u``, counted under ``purpose`` (a field of
        :class:`StepperStats`); ``fallback=False`` tries Newton alone (no Ipopt after it fails).

        Raises :class:`BudgetExhausted` when the budget is spent."""

        def run(disc, guess):
            return solve_equilibrium(
                self.channel,
                self.friction,
                pattern=pattern,
                control=self.control,
                value=u,
                reference=reference,
                wall_mode=wall_mode,
                clamp_mode=clamp_mode,
                guess=guess,
                discretisation=disc,
                options=self.opts,
                raise_on_failure=False,
                fallback=fallback,
            )

        self._used += 1
        self.stats.count_solve(purpose)
        if self._used > self.max_solves:
            raise BudgetExhausted()
        r = run(self.disc, guess)
        # Converged but the independent re-integration disagrees beyond verify_tol: the grid is
        # too coarse for this shape (large forces make boundary layers). Refine, and keep the
        # finer grid for the rest of the path.
        refinements = 0
        while (
            r.status in CONVERGED
            and not r.verification.accurate
            and refinements < self.max_refinements
            and (finer := self.ladder.finer_than(self.disc)) is not None
            and all(p.startswith("residual") for p in r.verification.problems)
            # a grid effect is a residual near the tolerance, not a wrong solution
            and r.verification.max_residual < 1e3 * self.opts.verify_tol
        ):
            refinements += 1
            r2 = run(finer, r.to_guess())
            if not r2.verification.accurate:
                break
            self.disc, r = finer, r2
        return r

    def branch(
        self,
        cur: StepperState,
        u: float,
        guess: StepResult | None = None,
        *,
        purpose: str,
        fallback: bool = True,
    ) -> StepResult:
        """The solution at input ``u`` on the branch of ``cur`` (same pattern and modes, the
        references it hands on), warm-started from ``guess`` (default: ``cur``'s equilibrium)."""
        r = cur.result
        return self.solve(
            r.pattern,
            r.wall_mode,
            r.clamp_mode,
            u,
            cur.reference,
            guess or r,
            purpose=purpose,
            fallback=fallback,
        )


def verified(r: StepResult | None) -> bool:
    """A converged solve whose independent verification passes."""
    return r is not None and r.verification.accurate and r.status in CONVERGED
