"""What the stepper hands back: its state, the outcome of a step, its error and its counters."""

from __future__ import annotations

from dataclasses import dataclass, fields

from ..mechanics.equilibrium import Reference, StepResult
from ..mechanics.state import result_to_state
from .events import Event

__all__ = ["StepperState", "StepOutcome", "StepperError", "StepperStats"]


@dataclass(frozen=True)
class StepperState:
    """Everything needed to continue a path: the last verified equilibrium."""

    result: StepResult

    @property
    def input(self) -> float:
        return self.result.value

    @property
    def reference(self) -> Reference:
        return Reference.handed_on(self.result)

    def to_dict(self) -> dict:
        """JSON-ready dictionary (floats round-trip exactly) for :meth:`Stepper.resume`."""
        return result_to_state(self.result)


@dataclass
class StepOutcome:
    """Result of :meth:`Stepper.step`: new state, located events, equilibria in input order."""

    state: StepperState
    events: list[Event]
    results: list[StepResult]
    stopped: bool = False


class StepperError(RuntimeError):
    """The stepper could not continue; carries the last verified state and the path so far."""

    def __init__(
        self,
        message: str,
        state: StepperState,
        results: list[StepResult],
        events: list[Event],
        *,
        kind: str = "failure",
        failed: StepResult | None = None,
    ):
        super().__init__(message)
        self.state = state
        self.results = results
        self.events = events
        #: the last failed solve where one decided the error (a step that found no equilibrium)
        self.failed = failed
        #: "failure", "no_convergence", "fold" (limit point of the input), "unmodelled", "chatter",
        #: "force_limit" (the user's force cap reached undecided), "no_equilibrium" (an input the
        #: rod cannot reach, e.g. pulled shorter than the taut string with B holding),
        #: "start_slips" (clamp B cannot hold the rod where the path starts)
        self.kind = kind


@dataclass
class StepperStats:
    """Counters of a stepper (and of the stepper it hands a fold to), for benchmarks; never in
    result files.

    NLP solves by purpose: ``start`` (the state a path starts from), ``trial`` (a step and its
    retries), ``event`` (locating transitions), ``transition`` (the new pattern and friction state),
    ``branch`` (:meth:`Stepper.on_branch` and :meth:`Stepper.adopt`); ``accepted`` steps and located
    ``events``. The solves the grid refinement repeats on a finer grid are not counted.
    """

    start: int = 0
    trial: int = 0
    event: int = 0
    transition: int = 0
    branch: int = 0
    accepted: int = 0
    events: int = 0

    @property
    def solves(self) -> int:
        """NLP solves of every purpose."""
        return self.start + self.trial + self.event + self.transition + self.branch

    def count_solve(self, purpose: str) -> None:
        setattr(self, purpose, getattr(self, purpose) + 1)

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}
