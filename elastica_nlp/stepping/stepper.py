"""Path-dependent quasi-static stepping with exact location of pattern transitions.

The stepper carries an explicit state, so that a path can be resumed, bisected at a transition or
replayed: the last verified equilibrium with its primal-dual solution, contact pattern, friction
modes and the rolling references (accumulated wall slip S and Delta_l_B). A step to a new input
value is solved with the friction modes held fixed; the admissibility conditions of those modes
are continuous *event functions* along that branch (normal forces, cone slacks, curvature margin,
clearance, contact length). When one changes sign the crossing is located by Brent's method to
``event_xtol`` in the input, the pattern or mode is switched there and the step continues. Slip
reversals (sliding -> rolling at the wall, slipping -> stuck at B) are located where the slip rate
along the sliding branch vanishes.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from .._validate import check_count, check_enum, check_instance, check_optional, check_positive
from ..channels import Channel
from ..files.checkpoint import Journal
from ..mechanics.equilibrium import Guess, Reference, StepResult, check_inputs, solve_equilibrium
from ..mechanics.patterns import ClampMode, Contact, Control, Pattern, WallMode
from ..mechanics.state import CONVERGED, result_from_state, result_to_state
from ..model.inputs import (
    MAX_NODES,
    MAX_SUBSTEPS,
    Discretisation,
    Friction,
    SolverOptions,
    Wall,
    check_finite,
)
from ..runtime.interrupt import check_interrupt
from . import replay

__all__ = ["Event", "StepperState", "Stepper", "StepperError", "StepOutcome", "SOLVE_COUNTS"]

#: Diagnostics for benchmarks: NLP solves of every stepper in this process by purpose ("trial": the
#: step itself and its retries, "event": locating transitions, "transition": the new pattern and
#: friction state), accepted steps ("accepted") and located events ("events"). Never in result files.
SOLVE_COUNTS: collections.Counter = collections.Counter()


@dataclass(frozen=True)
class Event:
    """A located transition: ``kind`` at input value ``input``, from one label to another."""

    kind: str
    input: float
    before: str
    after: str
    result: StepResult = field(repr=False)

    def to_dict(self) -> dict:
        v = self.result.values
        return {
            "kind": self.kind,
            "input": self.input,
            "before": self.before,
            "after": self.after,
            "F_A": v["F_A"],
            "dl": v["dl"],
            "dl_A": v["dl_A"],
            "dl_B": v["dl_B"],
        }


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
    ):
        super().__init__(message)
        self.state = state
        self.results = results
        self.events = events
        #: "failure", "no_convergence", "fold" (limit point of the input), "unmodelled", "chatter",
        #: "force_limit" (the user's force cap reached undecided), "no_equilibrium" (an input the
        #: rod cannot reach, e.g. pulled shorter than the taut string with B holding)
        self.kind = kind


#: Ipopt statuses accepted when the independent verification also passes
_CONVERGED = CONVERGED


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
        then the nodes again up to :data:`~elastica_nlp.model.inputs.MAX_NODES`.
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
        self.disc = discretisation or Discretisation()
        #: the grid asked for; ``disc`` is the grid in use (refined where needed)
        self.requested_disc = self.disc
        self.opts = options or SolverOptions()
        self.event_xtol = event_xtol
        self.max_halvings = max_halvings
        self.max_events = max_events_per_step
        self.max_refinements = 2
        #: bound on the NLP solves one call of :meth:`step` may spend (retries, event location)
        self.max_solves_per_step = 400
        self._solves = 0
        #: the grid is refined first to four times the requested nodes,
        self.nodes_before_substeps = min(4 * self.disc.nodes, MAX_NODES)
        #: then the RK4 substeps per interval, up to four times the requested ones,
        self.max_substeps = min(4 * self.disc.substeps, MAX_SUBSTEPS)
        #: then the nodes again, up to MAX_NODES (the boundary layers of width |F_A|^(-1/2) under
        #: very large tension: 128 x 16 reaches |F_A| ~ 1.2e4, 512 x 16 about 1e5)
        self.max_nodes = max(self.disc.nodes, MAX_NODES)
        self.probe = 1e-6
        #: displacement control: halvings tried past ``max_halvings`` (near the taut-string bound a
        #: step of the sample spacing / 2^6 can change |F_A| by more than the grid reaches)
        self.extra_halvings = 16
        #: the step of the last trial that needed them (None: none in this call of :meth:`step`);
        #: the next trial then starts at twice it instead of at the target
        self._h_extra: float | None = None
        #: solves without the Ipopt fallback (the cheap first pass of a trial step)
        self._newton_only = False
        self._phase = "trial"

    # -- state -------------------------------------------------------------------------
    def init(self, value: float = 0.0) -> StepperState:
        """The free state at input ``value`` (default: the unloaded mid-radius arc)."""
        value = check_finite("input", value)
        if self.journal is not None:
            rec = self.journal.replay("init", control=self.control.value, value=value)
            if rec is not None:
                r = self._load(rec["result"], "the start")
                grid = self._recorded_grid(rec["grid"])
                replay.check_init(self, r, value, grid, self.journal.refuse)
                self.disc = grid
                return StepperState(r)
        r = self._solve(Pattern.free(), None, ClampMode.STICK, value, Reference(), None)
        if not r.success:
            raise StepperError(
                f"no free equilibrium at input {value:g}: {r.message}", StepperState(r), [], []
            )
        if self.journal is not None:
            self.journal.record(
                {
                    "record": "init",
                    "control": self.control.value,
                    "value": value,
                    "grid": self.disc.to_dict(),
                    "result": result_to_state(r),
                }
            )
        return StepperState(r)

    def resume(self, data: dict) -> StepperState:
        """Rebuild a state saved with :meth:`StepperState.to_dict`, after checking it.

        The state must belong to this stepper's channel, friction and control, be complete and
        finite, and verify again as an equilibrium (:mod:`elastica_nlp.mechanics.state`). Its grid must be
        this stepper's or one the stepper's refinement reaches (nodes doubled, at most
        ``max_nodes``); the stepper continues on that grid, as it would have without the stop.

        Raises
        ------
        TypeError
            ``data`` is not a dictionary.
        ValueError
            Naming what differs or is wrong.
        """
        r = result_from_state(data, self.channel, self.friction, self.opts, control=self.control)
        self._adopt_grid(r.discretisation)
        return StepperState(r)

    def _adopt_grid(self, disc: Discretisation) -> None:
        """Continue on ``disc``: the requested grid or a refinement of it (nodes, then substeps,
        doubled as :meth:`_finer` does)."""

        def reached(k: int, k0: int, kmax: int) -> bool:
            return k0 <= k <= kmax and k % k0 == 0 and ((k // k0) & (k // k0 - 1)) == 0

        n0, s0 = self.requested_disc.nodes, self.requested_disc.substeps
        n1 = self.nodes_before_substeps
        ok = reached(disc.nodes, n0, self.max_nodes) and reached(disc.substeps, s0, self.max_substeps)
        if ok and disc.substeps != s0:
            ok = disc.nodes >= n1  # the substeps are refined only from n1 intervals on,
        if ok and disc.nodes > n1:
            ok = disc.substeps == self.max_substeps  # and the nodes beyond n1 only at the finest substeps
        if not ok:
            raise ValueError(
                f"state was computed on a {disc.nodes} x {disc.substeps} grid, which this stepper "
                f"({n0} x {s0}, refined up to {n1} nodes, then {self.max_substeps} substeps, then "
                f"{self.max_nodes} nodes) does not reach: use the discretisation of the run that saved it"
            )
        self.disc = disc

    def adopt(self, state: StepperState) -> StepperState:
        """The equilibrium of ``state`` as a state of this stepper (its control and input).

        A state reached under force control continues under displacement control (input
        Delta_l_A) or the other way round: the same pattern, friction modes and references are
        re-solved at the state's own Delta_l_A or F_A, warm-started from it, and verified.
        The finer of the two discretisations is kept.
        """
        check_instance("state", state, StepperState, "from Stepper.init, Stepper.resume or a previous step")
        r = state.result
        if r.control is self.control:
            return state
        if self.control is Control.FORCE and r.clamp_mode is not ClampMode.STICK:
            raise StepperError(
                f"a state with B slipping ({r.label}) has no force-controlled equilibrium", state, [], []
            )
        if r.discretisation.nodes > self.disc.nodes:
            self.disc = r.discretisation
            self.max_nodes = max(self.max_nodes, self.disc.nodes)
        u = r.values["F_A"] if self.control is Control.FORCE else r.values["dl_A"]
        new = self.on_branch(state, u)
        return StepperState(new)

    def on_branch(self, state: StepperState, u: float) -> StepResult:
        """The verified equilibrium at input ``u`` on the branch of ``state`` (same pattern and
        friction modes, no transition handling); :class:`StepperError` if there is none nearby."""
        check_instance("state", state, StepperState, "from Stepper.init, Stepper.resume or a previous step")
        u = check_finite("input", u)
        self._solves = 0
        try:
            r = self._branch(state, u)
        except _BudgetExhausted:
            r = None
        if r is None or not (r.success and r.status in _CONVERGED):
            raise StepperError(
                f"no verified '{state.result.label}' equilibrium at input {u:.10g} "
                f"({'budget exhausted' if r is None else r.message})",
                state,
                [],
                [],
                kind="no_convergence",
            )
        return r

    # -- one solve -----------------------------------------------------------------------
    def _solve(self, pattern, wall_mode, clamp_mode, u, reference, guess) -> StepResult:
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
                fallback=not self._newton_only,
            )

        self._solves += 1
        SOLVE_COUNTS[self._phase] += 1
        if self._solves > self.max_solves_per_step:
            raise _BudgetExhausted()
        r = run(self.disc, guess)
        # Converged but the independent re-integration disagrees beyond verify_tol: the grid is
        # too coarse for this shape (large forces make boundary layers). Refine, and keep the
        # finer grid for the rest of the path.
        refinements = 0
        while (
            r.status in _CONVERGED
            and not r.verification.accurate
            and refinements < self.max_refinements
            and (finer := self._finer()) is not None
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

    def _finer(self) -> Discretisation | None:
        """The next finer grid: twice the intervals up to ``max_nodes``, then twice the RK4
        substeps up to ``max_substeps`` (the boundary layers of width |F_A|^(-1/2) under large
        tension need a finer integrator, not more unknowns), or None."""
        return self._finer_than(self.disc)

    def _finer_than(self, disc: Discretisation) -> Discretisation | None:
        """The grid :meth:`_finer` refines ``disc`` to, or None."""
        if disc.nodes < self.nodes_before_substeps:
            return Discretisation(nodes=2 * disc.nodes, substeps=disc.substeps)
        if disc.substeps < self.max_substeps:
            return Discretisation(nodes=disc.nodes, substeps=2 * disc.substeps)
        if disc.nodes < self.max_nodes:
            return Discretisation(nodes=min(2 * disc.nodes, self.max_nodes), substeps=disc.substeps)
        return None

    def _branch(self, cur: StepperState, u: float, guess: StepResult | None = None) -> StepResult:
        """Solution at input ``u`` on the branch of ``cur`` (same pattern and modes)."""
        r = cur.result
        return self._solve(r.pattern, r.wall_mode, r.clamp_mode, u, cur.reference, guess or r)

    # -- event functions ---------------------------------------------------------------
    def _events(self, r: StepResult) -> dict[str, float]:
        """Continuous event functions of ``r``'s branch; each is >= 0 while the branch holds."""
        return self._events_of(r, r.values, r.verification)

    def _events_of(self, r: StepResult, v: dict, ver) -> dict[str, float]:
        e = r.pattern.events(v, ver, r.wall_mode, self.friction.mu_wall, self.channel)
        if r.clamp_mode is ClampMode.STICK:
            # scaled by the clamp load so that the unloaded clamp (c+- = 0 at F = 0) is no event
            # (|Q_B| itself, not the NLP's slack, whose sign of Q_B is a parameter)
            load = abs(v["P_B"]) + abs(v["Q_B"])
            cap = self.friction.mu_clamp * abs(v["Q_B"])
            # Re-armed just beyond the limit (docs/model.md, "Clamp B friction"): after a reversal B
            # stays exactly at its friction limit (a rolling line contact freezes D-B), which is
            # stuck, not slipping.
            arm = 1e-10
            e["clamp_out"] = (cap - v["P_B"]) / load + arm if load > 1e-9 else 1.0
            e["clamp_in"] = (cap + v["P_B"]) / load + arm if load > 1e-9 else 1.0
        return e

    def _slopes(self, r: StepResult) -> dict[str, float]:
        """d(event function)/d(input) along ``r``'s branch, from its Newton tangent: a central
        difference of the first-order prediction x +- h dx/du (no solve; the clearances from the
        predicted nodes). Empty when ``r`` has no tangent (an Ipopt solve). A screening: it guides the
        event search, which then solves and verifies every point it uses."""
        cache = r.__dict__.setdefault("_slopes_cache", {})
        if "slopes" in cache:
            return cache["slopes"]
        h = 1e-6 * max(1.0, abs(r.value))
        out: dict[str, float] = {}
        pa, pb = r.predicted(h), r.predicted(-h)
        if pa is not None and pb is not None:
            ea, eb = (self._events_of(r, v, _NodeClearance(self.channel, nodes)) for v, nodes in (pa, pb))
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

    def _value_slopes(self, r: StepResult) -> dict[str, float]:
        """d(value)/d(input) along ``r``'s branch for S, Delta_l_B, Q_B and R_C, from its Newton tangent
        (exact for the discretised system; a linear map of the tangent); empty without one."""
        self._slopes(r)
        return {k: v for k, v in r.__dict__["_slopes_cache"]["values"].items() if math.isfinite(v)}

    def _rates(self, r: StepResult) -> dict[str, tuple[str, float]]:
        """Quantities whose sliding direction must persist: name -> (value key, sign)."""
        out = {}
        if r.pattern.contact is not Contact.NONE and r.wall_mode in (WallMode.SLIDE_FWD, WallMode.SLIDE_BWD):
            if self.friction.mu_wall > 0:
                out["slide_to_roll"] = ("S", r.wall_mode.sign)
        if r.clamp_mode in (ClampMode.SLIP_OUT, ClampMode.SLIP_IN) and self.friction.mu_clamp > 0:
            out["clamp_stick"] = ("dl_B", r.clamp_mode.sign)
        return out

    # -- stepping ------------------------------------------------------------------------
    def step(self, state: StepperState, target: float) -> StepOutcome:
        """Advance from ``state`` to input ``target``, locating every transition on the way."""
        check_instance("state", state, StepperState, "from Stepper.init, Stepper.resume or a previous step")
        target = check_finite("input target", target)
        if self.journal is not None:
            rec = self.journal.replay(
                "step", control=self.control.value, **{"from": state.input}, target=target
            )
            if rec is not None:
                return self._replayed(rec, state)
        self._solves = 0
        try:
            out = self._step(state, target)
        except _BudgetExhausted:
            raise StepperError(
                f"gave up between inputs {state.input:.10g} and {target:.10g} after "
                f"{self.max_solves_per_step} solves (retries and transition location); last state kept",
                state,
                [],
                [],
                kind="no_convergence",
            ) from None
        if self.journal is not None:
            self._record(state, target, out)
        check_interrupt()  # a Ctrl-C during the step stops here, after its checkpoint line
        return out

    # -- checkpoint ---------------------------------------------------------------------
    def _record(self, state: StepperState, target: float, out: StepOutcome) -> None:
        index = {id(r): i for i, r in enumerate(out.results)}
        self.journal.record(  # type: ignore[union-attr]
            {
                "record": "step",
                "control": self.control.value,
                "from": state.input,
                "target": target,
                "grid": self.disc.to_dict(),
                "results": [result_to_state(r) for r in out.results],
                "events": [
                    {
                        "kind": e.kind,
                        "input": e.input,
                        "before": e.before,
                        "after": e.after,
                        "result": index[id(e.result)],
                    }
                    for e in out.events
                ],  # fmt: skip
                "state": index.get(id(out.state.result)),
                "stopped": out.stopped,
            }
        )

    def _load(self, data: dict, what: str) -> StepResult:
        """A recorded equilibrium, rebuilt, checked and verified again (:mod:`elastica_nlp.mechanics.state`);
        the checkpoint's error naming its line otherwise."""
        try:
            r = result_from_state(data, self.channel, self.friction, self.opts, control=self.control)
        except (ValueError, TypeError) as exc:
            self.journal.refuse(f"{what}: {exc}")  # type: ignore[union-attr]
        return r

    def _recorded_grid(self, data: dict) -> Discretisation:
        try:
            grid = Discretisation(**data)
        except (ValueError, TypeError) as exc:
            self.journal.refuse(f"grid: {exc}")  # type: ignore[union-attr]
        return grid

    def _replayed(self, rec: dict, state: StepperState) -> StepOutcome:
        """The outcome of a recorded step, after checking that this stepper could have made it from
        ``state`` (:mod:`elastica_nlp.stepping.replay`); every equilibrium is verified again on load."""
        # the record's fields and their types were checked when the file was read (checkpoint.py)
        results = [self._load(d, f"result {k}") for k, d in enumerate(rec["results"])]
        grid = self._recorded_grid(rec["grid"])
        replay.check_step(self, rec, state.result, results, grid, self.journal.refuse)  # type: ignore[union-attr]
        events = [
            Event(e["kind"], e["input"], e["before"], e["after"], results[e["result"]]) for e in rec["events"]
        ]
        new = state if rec["state"] is None else StepperState(results[rec["state"]])
        self.disc = grid
        return StepOutcome(new, events, results, rec["stopped"])

    def _step(self, state: StepperState, target: float) -> StepOutcome:
        cur = state
        events: list[Event] = []
        results: list[StepResult] = []
        n_events = 0
        self._h_extra = None
        while cur.input != target:
            u0 = cur.input
            goal = target
            if self._h_extra is not None and abs(2 * self._h_extra) < abs(target - u0):
                goal = u0 + math.copysign(2 * abs(self._h_extra), target - u0)
            for _ in range(self.max_halvings + 1):
                self._phase = "trial"
                trial, u1 = self._trial(cur, goal, results, events)
                if self._h_extra is not None:
                    self._h_extra = u1 - u0  # the step that worked: the next one tries twice it
                self._phase = "event"
                try:
                    found = self._first_event(cur, trial, u0, u1)
                    break
                except _BranchLost as exc:
                    goal = u0 + 0.5 * (exc.u - u0)
            else:
                raise StepperError(
                    f"branch '{cur.result.label}' is lost between inputs {u0:.10g} and {goal:.10g} while "
                    "locating a transition",
                    cur,
                    results,
                    events,
                )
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
                SOLVE_COUNTS["accepted"] += 1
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
            kind, u_star, at = found
            self._phase = "transition"
            new, stop = self._transition(cur, kind, u_star, at, target, results, events)
            SOLVE_COUNTS["events"] += 1
            SOLVE_COUNTS["accepted"] += 1
            # the input of the equilibrium after the transition: a contact's onset is refined on the
            # contact branch (R_C = 0), beyond the free branch's clearance root u_star
            events.append(Event(kind if not stop else "max_force", new.value, at.label, new.label, new))
            results.append(new)
            cur = StepperState(new)
            if stop:
                return StepOutcome(cur, events, results, stopped=True)
        return StepOutcome(cur, events, results)

    def _trial(self, cur, target, results, events) -> tuple[StepResult, float]:
        u0 = cur.input
        # First Newton alone from the branch predictor, down to an eighth of the step: a failed
        # Newton solve costs a millisecond, an Ipopt fallback that finds nothing a quarter second
        # (the step is then shortened anyway).
        u1 = target
        if self.opts.newton and cur.result._tangent is not None:
            self._newton_only = True
            try:
                for _ in range(4):
                    r = self._branch(cur, u1, cur.result)
                    if r.verification.accurate and r.status in _CONVERGED:
                        return r, u1
                    u1 = u0 + 0.5 * (u1 - u0)
            finally:
                self._newton_only = False
        u1 = target
        tried = []
        for k in range(self.max_halvings + 1):
            # retries: the primal-dual warm start; at the first two step sizes also a cold start
            # from the shape alone; then shorter steps
            guesses = (cur.result, cur.result.to_guess()) if k < 2 else (cur.result,)
            for guess in guesses:
                r = self._branch(cur, u1, guess)
                if r.verification.accurate and r.status in _CONVERGED:
                    return r, u1
            tried.append(u1)
            u1 = u0 + 0.5 * (u1 - u0)
        if self.control is Control.DISPLACEMENT:
            # only where the regular halvings have failed (paths that never get here are unchanged):
            # shorter steps still, growing again by doubling from the one that succeeds
            for _ in range(self.extra_halvings):
                if abs(u1 - u0) < self.event_xtol:
                    break
                r = self._branch(cur, u1, cur.result)
                if r.verification.accurate and r.status in _CONVERGED:
                    self._h_extra = u1 - u0
                    return r, u1
                tried.append(u1)
                u1 = u0 + 0.5 * (u1 - u0)
        kind = "fold" if self._looks_like_fold(cur, results) else "no_convergence"
        what = (
            "the input passes a limit point (fold / snap-through): no nearby equilibrium on this branch"
            if kind == "fold"
            else "no converged equilibrium"
        )
        raise StepperError(
            f"{what} on branch '{cur.result.label}' beyond input {u0:.10g} "
            f"(tried {len(tried)} steps down to {tried[-1] - u0:.3g} past it): {r.message}",
            cur,
            results,
            events,
            kind=kind,
        )

    def _looks_like_fold(self, cur: StepperState, results: list[StepResult]) -> bool:
        """A limit point of the input: d(input)/d(Delta_l) has collapsed along the last steps."""
        pts = [r for r in results if r.pattern == cur.result.pattern][-3:]
        if len(pts) < 3:
            return False
        (a, b, c) = pts
        s1 = (b.value - a.value) / ((b.values["dl"] - a.values["dl"]) or math.inf)
        s2 = (c.value - b.value) / ((c.values["dl"] - b.values["dl"]) or math.inf)
        return abs(s2) < 0.2 * abs(s1)

    def _first_event(self, cur: StepperState, trial: StepResult, u0: float, u1: float):
        """Earliest event between u0 and u1 on the branch of ``cur``: (kind, u*, result at u*)."""
        e0 = self._events(cur.result)
        e1 = self._events(trial)
        cache: dict[float, StepResult] = {u0: cur.result, u1: trial}

        def at(u: float) -> StepResult:
            if u not in cache:
                near = min(cache, key=lambda w: abs(w - u))
                r = self._branch(cur, u, cache[near])
                if not (r.verification.accurate and r.status in _CONVERGED):
                    raise _BranchLost(u, r)
                cache[u] = r
            return cache[u]

        thresh = 1e-12
        d = math.copysign(1.0, u1 - u0)

        def earlier(a: float, b: float) -> bool:
            return d * (a - u0) < d * (b - u0)

        def crossings(
            u_end: float, e_end: dict[str, float], names=None
        ) -> list[tuple[float, str, StepResult]]:
            """The earliest zero crossing in (u0, u_end] of the event functions negative at u_end.

            Located one at a time in the order of their estimated roots (secant of the end values);
            a function that is admissible at the earliest crossing found so far, with no dip before
            it (Hermite check on values and slopes, no solve), crosses later and is not located."""
            todo = []
            for name, val in e_end.items():
                if val >= -thresh or (names is not None and name not in names):
                    continue
                v0 = e0.get(name, math.nan)
                est = u0 + (u_end - u0) * v0 / (v0 - val) if math.isfinite(v0) and v0 > thresh else u0
                todo.append((d * (est - u0), name))
            best: tuple[float, str, StepResult] | None = None
            for _, name in sorted(todo):
                hi = u_end
                if best is not None:
                    if best[0] == u0:
                        break  # nothing is earlier than the start
                    eb = self._events(best[2])
                    hi = best[0]
                    if eb.get(name, -1.0) >= -thresh:
                        # admissible at the best crossing: only a dip before it could be earlier,
                        # bracketed at the dip's minimum
                        dips = self._dip(cur.result, best[2], e0, eb, u0, best[0], thresh, names={name})
                        if not dips or self._events(at(dips[0]))[name] >= -thresh:
                            continue
                        hi = dips[0]
                v0 = e0.get(name, math.nan)
                lo = u0
                if not math.isfinite(v0) or v0 <= thresh:
                    # the branch starts on this event's boundary (e.g. just after a transition, where
                    # a contact force or cone slack is zero): look just past the start before deciding
                    lo = u0 + self.probe * d
                    if abs(lo - u0) >= abs(hi - u0) or self._events(at(lo))[name] <= thresh:
                        best = (u0, name, cur.result)
                        continue
                # a branch lost inside the bracket propagates (_BranchLost): the step is then
                # retried shorter, never taken as the event location
                us = self._locate(name, lo, hi, at)
                if best is None or earlier(us, best[0]):
                    best = (us, name, at(us))
            return [] if best is None else [best]

        # an event function may dip below zero and come back within a long step: the cubic through
        # its values and slopes at both ends (Hermite) shows where; the branch is solved there and
        # the first part searched if something is negative. Without slopes (an Ipopt solve at an
        # end) the midpoint is probed instead.
        u_end, e_end = u1, e1
        if abs(u1 - u0) > 8 * self.probe:
            # nearest the start first: at the first point where a function is negative, every
            # earlier candidate has been looked at
            for um in self._dip(cur.result, trial, e0, e1, u0, u1, thresh):
                em = self._events(at(um))
                if any(val < -thresh for val in em.values()):
                    u_end, e_end = um, em
                    break
        cands = crossings(u_end, e_end)
        # the slip checks need only look up to the earliest crossing
        u_hi = cands[0][0] if cands else u1
        r_hi = cands[0][2] if cands else trial
        if u_hi != u0:
            cands += self._shear_reversal(cur, r_hi, u0, u_hi, at, crossings)
        # the earliest crossing must leave every other event function admissible where it is;
        # one that is negative there crossed earlier still
        for _ in range(6):
            if not cands:
                break
            us, name, r = min(cands, key=lambda c: d * (c[0] - u0))
            late = {k for k, val in self._events(r).items() if val < -thresh and k != name}
            late -= {c[1] for c in cands if d * (c[0] - u0) <= d * (us - u0)}
            if not late or us == u0:
                break
            cands += crossings(us, self._events(r), late)
        if cands:
            u_hi, _, r_hi = min(cands, key=lambda c: d * (c[0] - u0))
        for name, (key, sgn) in self._rates(cur.result).items():
            if u_hi == u0:
                break
            base = cur.result.values[key]
            h = self.probe * d
            if sgn * (r_hi.values[key] - base) >= -thresh:
                continue

            def rate(u: float, key=key, sgn=sgn, h=h) -> float:
                # d(key)/d(input) along the branch: from the Newton tangent where the solve has one,
                # else a forward difference over one probe step
                a = at(u)
                # the rate vanishes at the root: an approximate tangent's error is not relative to it
                a._make_tangent_exact()
                sl = self._value_slopes(a).get(key)
                if sl is not None:
                    return sgn * sl * d
                return sgn * (at(u + h).values[key] - a.values[key]) / abs(h)

            if rate(u0) <= 0:
                cands.append((u0, name, cur.result))
                continue
            if rate(u_hi) <= 0:
                us = brentq(rate, u0, u_hi, xtol=self.event_xtol)
            else:
                # the slip reversed and resumed inside the step: find where its rate vanishes
                grid = np.linspace(u0, u_hi - h, 9)
                rates = [rate(u) for u in grid]
                k = next((i for i, r in enumerate(rates) if r <= 0), len(grid) - 1)
                us = brentq(rate, grid[max(k - 1, 0)], grid[k], xtol=self.event_xtol) if k > 0 else u0
            cands.append((us, name, at(us)))
        if not cands:
            return None
        us, name, r = min(cands, key=lambda c: d * (c[0] - u0))
        return name, us, r

    def _dip(
        self,
        r0: StepResult,
        r1: StepResult,
        e0: dict,
        e1: dict,
        u0: float,
        u1: float,
        thresh: float,
        names: set[str] | None = None,
    ):
        """Inputs inside (u0, u1), nearest u0 first, where an event function positive at both ends
        may be negative: the minima of the cubic Hermite interpolants of their values and slopes
        that are negative (the midpoint when slopes are missing); empty if there are none."""
        s0, s1 = self._slopes(r0), self._slopes(r1)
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

    def _locate(self, name: str, lo: float, hi: float, at) -> float:
        """Root of the event function ``name`` in the bracket [lo, hi] (>= 0 at lo, < 0 at hi).

        Each new point is the root of the cubic Hermite interpolant of the values and slopes (from
        each solve's Newton tangent) at the ends of the bracket, else of its secant, kept away from
        the ends; converged when the Newton correction at a point is below ``event_xtol`` or the
        bracket is that narrow. Brent's method on what is left of the bracket if that takes more
        than a few solves."""

        def f(u: float) -> float:
            return self._events(at(u))[name]

        def slope(u: float) -> float | None:
            r = at(u)
            r._make_tangent_exact()  # one evaluation: the iteration then converges as Newton's
            sl = self._slopes(r).get(name)
            return sl if sl is not None and math.isfinite(sl) and sl != 0 else None

        a, b = lo, hi
        fa, fb = f(a), f(b)
        for _ in range(6):
            w = b - a
            if abs(w) <= self.event_xtol:
                return b
            sa, sb = slope(a), slope(b)
            cand = None
            if sa is not None and sb is not None:
                t = _hermite_root(fa, sa * w, fb, sb * w)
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
            if sl is not None and abs(fc / sl) <= self.event_xtol:
                # one Newton correction from here is below the tolerance: the root is within it;
                # the point solved (on the admissible side or within the tolerance) is returned
                return cand
            if fc >= 0:
                a, fa = cand, fc
            else:
                b, fb = cand, fc
        return brentq(f, a, b, xtol=self.event_xtol, rtol=1e-15)

    def _shear_reversal(self, cur, trial, u0, u1, at, crossings) -> list:
        """Clamp slips hidden by a sign change of Q_B within the step.

        The clamp holds while |P_B| <= mu_B |Q_B|. Where Q_B changes sign with the axial load
        P_B not zero (under large compression the clamp ratio |P_B|/|Q_B| has a pole there),
        the clamp cannot hold at all: it slipped before, at the first root of the clamp test
        between the start of the step and the zero of Q_B. The test, with |Q_B|, may be positive
        again at both ends of the step, so it is searched up to that zero. Where the whole clamp
        load passes through zero (P_B and Q_B together, e.g. the free rod reversing from
        compression to tension) B holds throughout and nothing is returned.
        """
        if cur.result.clamp_mode is not ClampMode.STICK:
            return []
        q0, q1 = cur.result.values["Q_B"], trial.values["Q_B"]
        load = max(abs(cur.result.values["P_B"]) + abs(q0), abs(trial.values["P_B"]) + abs(q1))
        if not (q0 * q1 < 0 and min(abs(q0), abs(q1)) > 1e-9 * load):
            return []
        u_q = brentq(lambda u: at(u).values["Q_B"], u0, u1, xtol=self.event_xtol, rtol=1e-15)
        r_q = at(u_q)
        if abs(r_q.values["P_B"]) <= 1e-6 * load:
            return []
        e_q = self._events(r_q)
        # at the zero of Q_B the test is -|P_B|/|P_B| + 1e-10 < 0 for the direction of P_B
        return crossings(u_q, e_q, {k for k in ("clamp_out", "clamp_in") if e_q.get(k, 1.0) < 0})

    # -- transitions ---------------------------------------------------------------------
    def _transition(self, cur, kind, u, at: StepResult, target, results, events) -> tuple[StepResult, bool]:
        """New pattern and modes at the transition point ``u``; True if the path must stop."""
        pat, wm, cm = at.pattern, at.wall_mode, at.clamp_mode
        v = at.values
        ref = Reference(slip=v["S"] if math.isfinite(v.get("S", math.nan)) else 0.0, dl_B=v["dl_B"])
        guess: StepResult | Guess = at
        nxt = pat.after(kind)
        if kind in ("contact_outer", "contact_inner") and nxt is None:
            raise StepperError(
                f"at input {u:.10g} the rod in '{at.label}' touches the other wall too: contact with both "
                "walls is not modelled",
                StepperState(at),
                results,
                events,
                kind="unmodelled",
            )
        if kind in ("contact_outer", "contact_inner"):
            wall = nxt.wall
            pat, wm = nxt, WallMode.ROLL
            # the touching configuration, without the rolling condition (T = mu R = 0 there),
            # fixes the material point that touches and so the slip reference S of the new contact
            touch = self._solve(pat, WallMode.SLIDE_FWD, cm, u, ref, _touch_guess(self.channel, at, wall))
            if touch.verification.accurate:
                # the free and the point-contact discretisations touch at inputs a few 1e-9 apart:
                # take the onset where the contact branch itself has R_C = 0
                u, touch = self._zero_of(touch, "R_C", u, target)
            if not touch.verification.accurate:
                raise StepperError(
                    f"contact with the {wall.value} wall at input {u:.10g}: {touch.message}",
                    cur,
                    results,
                    events,
                )
            guess = touch
            ref = Reference(slip=touch.values["S"], dl_B=v["dl_B"])
        elif nxt is not None:
            # a change of the geometric pattern (separation, point <-> line): start from the shape
            pat = nxt
            g = at.to_guess()
            if kind == "line_to_point":
                g.values["R_C"] = v["R_C"] + v["R_D"]
                g.values["T_C"] = v["T_C"] + v["T_D"]
            if nxt.contact is Contact.NONE:
                wm = None
            guess = g
        elif kind == "slide_fwd":
            wm = WallMode.SLIDE_FWD
        elif kind == "slide_bwd":
            wm = WallMode.SLIDE_BWD
        elif kind == "slide_to_roll":
            wm = WallMode.ROLL
        elif kind in ("clamp_out", "clamp_in"):
            if self.control is Control.FORCE:
                if not at.success:
                    # the located slip point is the answer (Delta_l_max): never returned unverified
                    raise StepperError(
                        f"clamp B slips at input {u:.10g}, but that equilibrium does not verify: "
                        + at.message,
                        cur,
                        results,
                        events,
                    )
                return at, True
            cm = ClampMode.SLIP_OUT if kind == "clamp_out" else ClampMode.SLIP_IN
        elif kind == "clamp_stick":
            cm = ClampMode.STICK
        else:
            raise StepperError(
                f"transition '{kind}' at input {u:.10g} from '{at.label}' is not modelled "
                "(e.g. contact with both walls, or a line contact releasing at one end)",
                StepperState(at),
                results,
                events,
                kind="unmodelled",
            )
        new = self._solve(pat, wm, cm, u, ref, guess)
        if not new.success:
            raise StepperError(
                f"after '{kind}' at input {u:.10g}: no verified '{pat.label}' equilibrium: {new.message}",
                cur,
                results,
                events,
            )
        # friction state just past the transition: stick first, slide if the cone says so
        new = self._settle_modes(new, u, target)
        return new, False

    def _zero_of(self, r: StepResult, key: str, u: float, target: float) -> tuple[float, StepResult]:
        """Newton (slope from each solve's tangent) or secant iterations for ``r.values[key] = 0`` on
        ``r``'s branch near input ``u``."""
        st = StepperState(r)
        h = math.copysign(self.probe, target - u)
        best = (abs(r.values[key]), u, r)
        u0, f0 = u, r.values[key]
        sl = self._value_slopes(r).get(key)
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
            sl = self._value_slopes(r1).get(key)
            u0, f0, u1 = u1, f1, (u1 - f1 / sl if sl else u1 - f1 * (u1 - u0) / (f1 - f0))
            r1 = self._solve(r.pattern, r.wall_mode, r.clamp_mode, u1, st.reference, r1)
        return best[1], best[2]

    def _settle_modes(self, new: StepResult, u: float, target: float) -> StepResult:
        d = math.copysign(self.probe, target - u)
        st = StepperState(new)
        for _ in range(4):
            r = st.result
            # the branch just past u: its first-order prediction where every test it decides is
            # clear of its threshold by far more than the prediction's error, else a solve
            modes = self._predicted_modes(r, d)
            if modes is None:
                probe = self._branch(st, u + d)
                modes = self._modes_past(r, probe.values, probe.verification, d)[:2]
            wm, cm = modes
            if (wm, cm) == (r.wall_mode, r.clamp_mode):
                return r
            nr = self._solve(r.pattern, wm, cm, u, st.reference, r)
            if not nr.success:
                return r
            st = StepperState(nr)
        return st.result

    def _modes_past(self, r: StepResult, v: dict, ver, d: float) -> tuple:
        """(wall mode, clamp mode, tests) just past a transition from ``r``, with ``v`` (and the
        clearances ``ver``) the values a probe step ``d`` further; tests maps each deciding quantity
        to (its value, its threshold)."""
        wm, cm = r.wall_mode, r.clamp_mode
        v0 = r.values
        tests: dict[str, tuple[float, float]] = {}
        mu_l = self.friction.mu_wall
        if r.pattern.contact is not Contact.NONE and mu_l > 0:
            ratio = v["mu"]
            if wm is WallMode.ROLL:
                tests["ratio"] = (abs(ratio), mu_l)
                if abs(ratio) > mu_l:
                    wm = WallMode.SLIDE_FWD if ratio > 0 else WallMode.SLIDE_BWD
            elif wm in (WallMode.SLIDE_FWD, WallMode.SLIDE_BWD):
                tests["slip_rate"] = ((v["S"] - v0["S"]) / abs(d), 0.0)
                if wm.sign * (v["S"] - v0["S"]) < 0:
                    wm = WallMode.ROLL
        if r.clamp_mode is ClampMode.STICK and self.control is Control.DISPLACEMENT:
            e = self._events_of(r, v, ver)  # re-armed just beyond the limit, as on the branch
            tests["clamp_out"] = (e["clamp_out"], 0.0)
            tests["clamp_in"] = (e["clamp_in"], 0.0)
            if e["clamp_out"] < 0:
                cm = ClampMode.SLIP_OUT
            elif e["clamp_in"] < 0:
                cm = ClampMode.SLIP_IN
        elif r.clamp_mode is not ClampMode.STICK and self.friction.mu_clamp > 0:
            # a frictionless clamp holds no axial load; else when the output no longer follows the
            # input (rigid-body rate 1), B sticks again
            rate = r.clamp_mode.sign * (v["dl_B"] - v0["dl_B"]) / abs(d)
            tests["output_rate"] = (rate, 0.5)
            if rate < 0.5:
                cm = ClampMode.STICK
        return wm, cm, tests

    def _predicted_modes(self, r: StepResult, d: float) -> tuple | None:
        """The modes of :meth:`_modes_past` from the branch's first-order prediction, or None where a
        solve must decide: no tangent, or a test not clear of its threshold by 1e-9 plus ten times
        the prediction's nonlinearity along the tangent (the second difference of the quantity over
        +-d; near a singular Jacobian a long tangent makes the linear prediction poor)."""
        pp, pm = r.predicted(d), r.predicted(-d)
        if pp is None or pm is None:
            return None
        wm, cm, tp = self._modes_past(r, pp[0], _NodeClearance(self.channel, pp[1]), d)
        _, _, tm = self._modes_past(r, pm[0], _NodeClearance(self.channel, pm[1]), d)
        _, _, t0 = self._modes_past(r, r.values, r.verification, d)
        for k, (val, thr) in tp.items():
            if k not in tm or k not in t0:
                return None
            zero = 0.0 if k in ("slip_rate", "output_rate") else t0[k][0]
            err = abs(val + tm[k][0] - 2 * zero)
            if not abs(val - thr) > 1e-9 + 10 * err:
                return None
        return wm, cm


class _NodeClearance:
    """Clearances of a predicted rod to both walls at its nodes (a screening for event slopes)."""

    def __init__(self, channel: Channel, nodes: list) -> None:
        X = np.concatenate([st for _s, st in nodes], axis=1)
        self.clearance_outer = float(np.min(channel.clearance(X[1], X[2], Wall.OUTER)))
        self.clearance_inner = float(np.min(channel.clearance(X[1], X[2], Wall.INNER)))


class _BudgetExhausted(Exception):
    pass


class _BranchLost(Exception):
    def __init__(self, u: float, r: StepResult) -> None:
        self.u, self.r = u, r


def _touch_guess(channel: Channel, free: StepResult, wall: Wall) -> Guess:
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


def _hermite_root(f0: float, m0: float, f1: float, m1: float) -> float | None:
    """First root in (0, 1) of the cubic Hermite interpolant with values f0, f1 and (scaled) slopes
    m0, m1 at 0 and 1, or None."""
    # p(t) = f0 h00 + m0 h10 + f1 h01 + m1 h11 in powers of t
    c3 = 2 * f0 + m0 - 2 * f1 + m1
    c2 = -3 * f0 - 2 * m0 + 3 * f1 - m1
    roots = np.roots([c3, c2, m0, f0]) if abs(c3) + abs(c2) > 0 else np.roots([m0, f0])
    real = sorted(float(t.real) for t in roots if abs(t.imag) <= 1e-12 and 0.0 < t.real < 1.0)
    return real[0] if real else None
