"""Path-dependent quasi-static stepping with exact location of pattern transitions.

The stepper carries an explicit state, so that a path can be resumed, bisected at a transition or
replayed: the last verified equilibrium with its primal-dual solution, contact pattern, friction
modes and the rolling references (accumulated wall slip S and Delta_l_B). A step to a new input
value is solved with the friction modes held fixed; the admissibility conditions of those modes
are continuous *event functions* along that branch (normal forces, cone slacks, curvature margin,
clearance, contact length). When one changes sign the crossing is located to ``event_xtol`` in the
input, the pattern or mode is switched there and the step continues. Slip reversals (sliding ->
rolling at the wall, slipping -> stuck at B) are located where the slip rate along the sliding
branch vanishes.

:class:`Stepper` puts together the pieces, each with its own state:

- :class:`~elastica_nlp.stepping.solver.BranchSolver`: one verified solve, the grid in use and its
  refinement (:class:`~elastica_nlp.stepping.grid.GridLadder`), the budget of a step, the counters
  (:class:`~elastica_nlp.stepping.outcome.StepperStats`);
- :class:`~elastica_nlp.stepping.control.StepControl`: the trial steps and their halvings;
- :class:`~elastica_nlp.stepping.locate.EventLocator`: the event functions and the earliest crossing;
- :class:`~elastica_nlp.stepping.transition.Transitions`: the successor pattern and modes at an event;
- :class:`~elastica_nlp.stepping.journal.StepJournal`: the checkpoint's records and their replay.
"""

from __future__ import annotations

import math

from .._validate import check_count, check_enum, check_instance, check_optional, check_positive
from ..channels import Channel
from ..files.checkpoint import Journal
from ..mechanics.equilibrium import Reference, StepResult, check_inputs
from ..mechanics.patterns import ClampMode, Control, Pattern
from ..mechanics.state import result_from_state
from ..model.inputs import Discretisation, Friction, SolverOptions, check_finite
from ..runtime.interrupt import check_interrupt
from .control import StepControl, StepSize
from .events import CLAMP_IN, CLAMP_OUT, MAX_FORCE, Event, EventKey, EventKind
from .grid import GridLadder
from .journal import StepJournal
from .locate import BranchLost, EventLocator
from .outcome import StepOutcome, StepperError, StepperState, StepperStats
from .solver import CONVERGED, BranchSolver, BudgetExhausted, verified
from .transition import Transitions

__all__ = [
    "Event",
    "EventKey",
    "EventKind",
    "StepperState",
    "Stepper",
    "StepperError",
    "StepperStats",
    "StepOutcome",
]

_STATE_HINT = "from Stepper.init, Stepper.resume or a previous step"


class Stepper:
    """Quasi-static stepper in force or displacement control.

    Parameters
    ----------
    channel, friction
        Geometry and friction coefficients.
    control : {'force', 'displacement'}
        The input is F_A [EI/r_o^2] or Delta_l_A [r_o].
    discretisation : Discretisation, optional
        The grid to start on (default 32 x 4); refined where the verification asks for it: the
        nodes doubled up to four times the requested ones, then the RK4 substeps up to four times,
        then the nodes again up to :data:`~elastica_nlp.model.inputs.MAX_NODES`
        (:class:`~elastica_nlp.stepping.grid.GridLadder`).
    options : SolverOptions, optional
        Ipopt and verification settings.
    event_xtol : float
        Tolerance on the input at which transitions are located.
    max_halvings : int
        Step halvings tried when a step does not converge before giving up.
    max_events_per_step : int
        Transitions one step may pass before it is reported as chattering.
    journal : Journal, optional
        Record every finished :meth:`init` and :meth:`step` in this checkpoint, and replay the
        ones it already holds (:mod:`elastica_nlp.files.checkpoint`); path drivers given
        ``checkpoint=`` pass theirs.

    Attributes
    ----------
    stats : StepperStats
        Its solves by purpose, accepted steps and located events (for benchmarks).
    solver : BranchSolver
        One verified solve on a branch; the grid in use (:attr:`disc`) and its :attr:`ladder`.
    step_control : StepControl
        The trial steps and their halvings.
    locator : EventLocator
        The event functions of a branch and the earliest event within a step.
    transitions : Transitions
        The successor pattern and friction modes at an event.
    """

    def __init__(
        self,
        channel: Channel,
        friction: Friction,
        *,
        control: Control | str,
        discretisation: Discretisation | None = None,
        options: SolverOptions | None = None,
        event_xtol: float = 1e-10,
        max_halvings: int = 6,
        max_events_per_step: int = 16,
        journal: Journal | None = None,
    ) -> None:
        self.channel, self.friction = check_inputs(channel, friction)
        self.journal = check_optional("journal", journal, Journal)
        self.control = check_enum("control", control, Control)
        discretisation = check_optional("discretisation", discretisation, Discretisation)
        options = check_optional("options", options, SolverOptions, "e.g. SolverOptions(tol=1e-10)")
        event_xtol = check_positive("event_xtol", event_xtol, "input units")
        max_halvings = check_count("max_halvings", max_halvings, 0)
        max_events_per_step = check_count("max_events_per_step", max_events_per_step, 1)
        if (
            self.control is Control.DISPLACEMENT
            # a threshold not known in closed form (NaN: clamps that do not mirror each other) is no check
            and math.isfinite(channel.clamp_threshold)
            and abs(friction.mu_clamp / channel.clamp_threshold - 1.0) < 1e-9
        ):
            raise ValueError(
                f"mu_clamp = {friction.mu_clamp!r} equals the clamp threshold {channel.clamp_threshold:.12g} "
                "(the free rod's |P_B|/|Q_B|, cot(psi/2) on the circle): "
                "the free rod is exactly at the clamp's friction limit at every load, so Delta_l_B is "
                "not determined (degenerate); use a mu_clamp that differs from it by more "
                "than 1e-9 [dimensionless]"
            )
        self.opts = options or SolverOptions()
        self.event_xtol = event_xtol
        self.max_halvings = max_halvings
        self.max_events = max_events_per_step
        probe = 1e-6
        self.stats = StepperStats()
        grid = discretisation or Discretisation()
        self.solver = BranchSolver(self.channel, self.friction, self.control, self.opts, grid, self.stats)
        self.step_control = StepControl(
            self.solver, self.control, self.opts, max_halvings=max_halvings, xtol=event_xtol
        )
        self.locator = EventLocator(self.channel, self.friction, self.solver, xtol=event_xtol, probe=probe)
        self.transitions = Transitions(
            self.channel, self.friction, self.control, self.solver, self.locator, probe=probe
        )
        self._journal = None if self.journal is None else StepJournal(self.journal, self)

    # -- the grid ----------------------------------------------------------------------------------
    @property
    def disc(self) -> Discretisation:
        """The grid in use (the requested one, or a refinement of it)."""
        return self.solver.disc

    @disc.setter
    def disc(self, grid: Discretisation) -> None:
        self.solver.disc = grid

    @property
    def ladder(self) -> GridLadder:
        """The grids :attr:`disc` is refined to."""
        return self.solver.ladder

    def sibling(self, control: Control) -> Stepper:
        """A stepper of the same channel, friction and settings in ``control``, continuing on this
        one's grid and ladder and counting into its :attr:`stats` (no journal: what it computes is
        recorded, where at all, through this stepper)."""
        other = Stepper(
            self.channel,
            self.friction,
            control=control,
            discretisation=self.disc,
            options=self.opts,
            event_xtol=self.event_xtol,
            max_halvings=self.max_halvings,
            max_events_per_step=self.max_events,
        )
        other.solver.ladder = self.ladder
        other.solver.stats = other.stats = self.stats
        return other

    # -- state -------------------------------------------------------------------------------------
    def start(self, value: float = 0.0) -> StepperState:
        """The state every path starts from: the equilibrium at Delta_l_A = 0 with B stuck.

        Where the clamps mirror each other
        (:attr:`~elastica_nlp.channels.base.Channel.reference_is_force_free`: the paper's circle,
        the ellipse, the centrelines of today) the rod there is the force-free reference arc, and
        this is :meth:`init` at ``value``. Otherwise the rod of length s_B0 is loaded between the
        clamps: it is solved in displacement control at Delta_l_A = ``value`` with B stuck, clamp B
        is checked to hold it (|P_B| <= mu_B |Q_B|, the test along every path), and under force
        control it is re-solved at its own F_A, where a force ramp then starts. (A checkpoint
        records the start of an unloaded rod only; a resume computes a loaded start again.)

        Parameters
        ----------
        value : float
            0.0, or -0.0 (the signed zero of a history's first sample) [input units].

        Raises
        ------
        ValueError
            ``value`` is not zero.
        StepperError
            ``kind='start_slips'``: clamp B cannot hold the start state (the message gives
            |P_B|/|Q_B| and mu_B); ``'unmodelled'`` or ``'no_convergence'``: there is no verified
            equilibrium of the free rod there (a start in contact with a wall is not found yet).
        """
        value = check_finite("start input", value)
        if value != 0.0:
            raise ValueError(f"a path starts at input 0 (Delta_l_A = 0, or F_A at rest), got {value!r}")
        if self.channel.reference_is_force_free:
            return self.init(value)
        return self._loaded_start(value)

    def _loaded_start(self, value: float) -> StepperState:
        """The start where the rod is loaded at Delta_l = 0 (see :meth:`start`)."""
        # not recorded in a checkpoint: a resume computes it again, as it was (one solve, no path)
        disp = self if self.control is Control.DISPLACEMENT else self.sibling(Control.DISPLACEMENT)
        disp.solver.new_budget()
        pattern = self.start_pattern()
        r = disp.solver.solve(pattern, None, ClampMode.STICK, value, Reference(), None, purpose="start")
        e = disp.locator.events(r) if verified(r) else {}
        # the clamp's test along every path (with B stuck, |P_B| <= mu_B |Q_B|)
        if e.get(CLAMP_OUT, 1.0) < 0 or e.get(CLAMP_IN, 1.0) < 0:
            v = r.values
            ratio = abs(v["P_B"]) / abs(v["Q_B"]) if v["Q_B"] != 0 else float("inf")
            raise StepperError(
                f"clamp B cannot hold the start state (Delta_l = 0: the rod of length "
                f"{self.channel.s_b0:.6g} between clamps that do not mirror each other, F_A = "
                f"{v['F_A']:.6g}): |P_B|/|Q_B| = {ratio:.6g} > mu_B = {self.friction.mu_clamp:.6g}; "
                f"a mu_clamp above {ratio:.6g} holds it",
                StepperState(r),
                [],
                [],
                kind="start_slips",
            )
        if not r.success:
            raise StepperError(
                f"no verified '{r.label}' equilibrium at the start (Delta_l_A = 0, B stuck): {r.message}",
                StepperState(r),
                [],
                [],
                kind="unmodelled" if verified(r) else "no_convergence",
            )
        return self.adopt(StepperState(r))

    def start_pattern(self) -> Pattern:
        """The contact pattern of the start where the rod is loaded at Delta_l = 0: the free rod
        (the place for a pattern-free detector of the start's contacts)."""
        return Pattern.free()

    def init(self, value: float = 0.0) -> StepperState:
        """The free state at input ``value`` (default: the unloaded mid-radius arc)."""
        value = check_finite("input", value)
        if self._journal is not None:
            replayed = self._journal.replay_init(value)
            if replayed is not None:
                return replayed
        r = self.solver.solve(
            Pattern.free(), None, ClampMode.STICK, value, Reference(), None, purpose="start"
        )
        if not r.success:
            raise StepperError(
                f"no free equilibrium at input {value:g}: {r.message}", StepperState(r), [], []
            )
        if self._journal is not None:
            self._journal.record_init(value, r)
        return StepperState(r)

    def resume(self, data: dict) -> StepperState:
        """Rebuild a state saved with :meth:`StepperState.to_dict`, after checking it.

        The state must belong to this stepper's channel, friction and control, be complete and
        finite, and verify again as an equilibrium (:mod:`elastica_nlp.mechanics.state`). Its grid
        must be this stepper's or one the stepper's refinement reaches (:attr:`ladder`); the stepper
        continues on that grid, as it would have without the stop.

        Raises
        ------
        TypeError
            ``data`` is not a dictionary.
        ValueError
            Naming what differs or is wrong.
        """
        r = result_from_state(data, self.channel, self.friction, self.opts, control=self.control)
        self.ladder.check_reaches(r.discretisation)
        self.disc = r.discretisation
        return StepperState(r)

    def adopt(self, state: StepperState) -> StepperState:
        """The equilibrium of ``state`` as a state of this stepper (its control and input).

        A state reached under force control continues under displacement control (input
        Delta_l_A) or the other way round: the same pattern, friction modes and references are
        re-solved at the state's own Delta_l_A or F_A, warm-started from it, and verified.
        The finer of the two discretisations is kept.
        """
        check_instance("state", state, StepperState, _STATE_HINT)
        r = state.result
        if r.control is self.control:
            return state
        if self.control is Control.FORCE and r.clamp_mode is not ClampMode.STICK:
            raise StepperError(
                f"a state with B slipping ({r.label}) has no force-controlled equilibrium", state, [], []
            )
        if r.discretisation.nodes > self.disc.nodes:
            self.disc = r.discretisation
            self.solver.ladder = self.ladder.reaching(self.disc.nodes)
        u = r.values["F_A"] if self.control is Control.FORCE else r.values["dl_A"]
        new = self.on_branch(state, u)
        return StepperState(new)

    def on_branch(self, state: StepperState, u: float) -> StepResult:
        """The verified equilibrium at input ``u`` on the branch of ``state`` (same pattern and
        friction modes, no transition handling); :class:`StepperError` if there is none nearby."""
        check_instance("state", state, StepperState, _STATE_HINT)
        u = check_finite("input", u)
        self.solver.new_budget()
        try:
            r = self.solver.branch(state, u, purpose="branch")
        except BudgetExhausted:
            r = None
        if r is None or not (r.success and r.status in CONVERGED):
            raise StepperError(
                f"no verified '{state.result.label}' equilibrium at input {u:.10g} "
                f"({'budget exhausted' if r is None else r.message})",
                state,
                [],
                [],
                kind="no_convergence",
            )
        return r

    # -- stepping ----------------------------------------------------------------------------------
    def step(self, state: StepperState, target: float) -> StepOutcome:
        """Advance from ``state`` to input ``target``, locating every transition on the way."""
        check_instance("state", state, StepperState, _STATE_HINT)
        target = check_finite("input target", target)
        if self._journal is not None:
            replayed = self._journal.replay_step(state, target)
            if replayed is not None:
                return replayed
        self.solver.new_budget()
        try:
            out = self._advance(state, target)
        except BudgetExhausted:
            raise StepperError(
                f"gave up between inputs {state.input:.10g} and {target:.10g} after "
                f"{self.solver.max_solves} solves (retries and transition location); last state kept",
                state,
                [],
                [],
                kind="no_convergence",
            ) from None
        if self._journal is not None:
            self._journal.record_step(state, target, out)
        check_interrupt()  # a Ctrl-C during the step stops here, after its checkpoint line
        return out

    def _advance(self, state: StepperState, target: float) -> StepOutcome:
        """The step itself: trial steps along the branch, the earliest event in each, the
        transition there, until ``target`` (or the slip of B in force control)."""
        cur = state
        events: list[Event] = []
        results: list[StepResult] = []
        size = StepSize()
        n_events = 0
        while cur.input != target:
            trial, u1, found = self._trial_and_search(cur, target, size, results, events)
            if found is None:
                if not trial.success:
                    # a violation no event function watches (e.g. a second contact on the same
                    # wall): never returned as an equilibrium
                    raise StepperError(
                        f"at input {u1:.10g} the '{trial.label}' equilibrium is not admissible and no "
                        f"modelled transition explains it: {trial.message}",
                        cur,
                        results,
                        events,
                        kind="unmodelled",
                    )
                cur = StepperState(trial)
                results.append(trial)
                self.stats.accepted += 1
                continue
            n_events += 1
            if n_events > self.max_events:
                raise StepperError(
                    f"more than {self.max_events} transitions between inputs {state.input:g} and {target:g}"
                    " (chattering); last state kept",
                    cur,
                    results,
                    events,
                    kind="chatter",
                )
            key, u_star, at = found
            new, stop = self.transitions.decide(cur, key, u_star, at, target, results, events)
            self.stats.events += 1
            self.stats.accepted += 1
            # the input of the equilibrium after the transition: a contact's onset is refined on the
            # contact branch (R_C = 0), beyond the free branch's clearance root u_star
            events.append(Event(MAX_FORCE if stop else key, new.value, at.label, new.label, new))
            results.append(new)
            cur = StepperState(new)
            if stop:
                return StepOutcome(cur, events, results, stopped=True)
        return StepOutcome(cur, events, results)

    def _trial_and_search(self, cur: StepperState, target: float, size: StepSize, results, events):
        """A trial step from ``cur`` and the earliest event in it: (trial, its input, (key, u*,
        result at u*) or None); shortened where the branch is lost inside it."""
        u0 = cur.input
        goal = size.goal(u0, target)
        for _ in range(self.max_halvings + 1):
            trial, u1 = self.step_control.trial(cur, goal, size, results, events)
            size.took(u0, u1)
            try:
                return trial, u1, self.locator.first_event(cur, trial, u0, u1)
            except BranchLost as exc:
                goal = u0 + 0.5 * (exc.u - u0)
        raise StepperError(
            f"branch '{cur.result.label}' is lost between inputs {u0:.10g} and {goal:.10g} while "
            "locating a transition",
            cur,
            results,
            events,
        )
