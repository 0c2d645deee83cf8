"""What a stepper checks of each operation it replays from a checkpoint
(:mod:`elastica_nlp.files.checkpoint`).

A replayed operation is taken instead of being solved, so it must be one the stepper could have
made from where it stands. The file's checksums find accidental damage; these checks find a line
edited with care (its checksum computed again), wherever the edit contradicts something the
library can recompute or derive without solving:

- every equilibrium is rebuilt and verified again (:func:`elastica_nlp.mechanics.state.result_from_state`:
  its inputs, its values recomputed from its solution vector, the independent re-integration);
- the grids are on the stepper's refinement ladder from its grid now, never coarser later;
- an equilibrium without an event continues the one before it: the same pattern and friction modes
  and the references (slip S, Delta_l_B) that equilibrium hands on, its input between the one before
  and the step's target;
- an event is one the branch before it has (its event functions and slip rates,
  :meth:`~elastica_nlp.stepping.locate.EventLocator.events` and ``rates``), leads to the pattern
  its kind leads to (:meth:`Pattern.after`), has the labels of the states before and after it and
  the input of the equilibrium it points at; a slip event is not followed by a slip the other way;
- a step ends at its target, unless it stopped at the slip of B (force control, ``max_force``).

What cannot be rebuilt without solving again is not checked beyond its type and range: the
transition point of an event (on the branch before it, not recorded) and so the references of
the equilibrium after it; a friction event's kind where the state after it settled back to rolling
or stuck; the solver's multipliers, tangents and iteration counts; the grid after the last step
(a refinement reached there without an equilibrium kept on it cannot be told from an edit).
"""

from __future__ import annotations

from typing import Protocol

from ..channels import Channel
from ..mechanics.equilibrium import Reference, StepResult, result_label
from ..mechanics.patterns import ClampMode, Contact, Control, WallMode
from ..model.inputs import Discretisation, Friction, SolverOptions
from .events import CLAMP_IN, CLAMP_OUT, MAX_FORCE, EventKey, EventKind
from .grid import GridLadder


class Events(Protocol):
    """The event functions and slip rates of a branch
    (:class:`~elastica_nlp.stepping.locate.EventLocator`)."""

    def events(self, r: StepResult) -> dict[EventKey, float]: ...
    def rates(self, r: StepResult) -> dict[EventKey, tuple[str, float]]: ...


class Stepper(Protocol):
    """What the checks (and :mod:`elastica_nlp.stepping.journal`) read of the stepper that replays
    (:class:`~elastica_nlp.stepping.stepper.Stepper`, which calls them: this module sits below it)."""

    channel: Channel
    friction: Friction
    control: Control
    opts: SolverOptions
    disc: Discretisation

    @property
    def ladder(self) -> GridLadder: ...
    @property
    def locator(self) -> Events: ...


__all__ = ["check_init", "check_step", "possible_kinds"]


def _grid(d: Discretisation) -> str:
    return f"{d.nodes} x {d.substeps}"


def _ladder(st: Stepper) -> list[Discretisation]:
    """The grids the stepper may refine to from its grid now, in order (:class:`GridLadder`)."""
    return st.ladder.from_grid(st.disc)


def check_grids(st: Stepper, results: list[StepResult], grid: Discretisation, refuse) -> None:
    """The results' grids and the grid after the step: on the ladder, in its order."""
    ladder = _ladder(st)
    rank = {d: i for i, d in enumerate(ladder)}
    at = 0
    for k, r in enumerate(results):
        i = rank.get(r.discretisation, -1)
        if i < at:
            refuse(
                f"result {k} was computed on a {_grid(r.discretisation)} grid, which the stepper does not "
                f"reach from {_grid(ladder[at])} (its refinement: {', '.join(map(_grid, ladder))})"
            )
        at = i
    if rank.get(grid, -1) < at:
        refuse(
            f"the grid after the step, {_grid(grid)}, is not one the stepper reaches from "
            f"{_grid(ladder[at])} (its refinement: {', '.join(map(_grid, ladder))})"
        )


def _labels(st: Stepper, r: StepResult) -> set[str]:
    """The labels an equilibrium on ``r``'s branch may have: its own and, where the wall or the clamp
    has no friction, those of the other slip direction (the solver labels a frictionless slip by
    its direction, one problem for both)."""
    walls = {r.wall_mode}
    if r.pattern.contact is not Contact.NONE and st.friction.mu_wall == 0.0:
        walls = {WallMode.SLIDE_FWD, WallMode.SLIDE_BWD}
    clamps = {r.clamp_mode}
    if r.clamp_mode is not ClampMode.STICK and st.friction.mu_clamp == 0.0:
        clamps = {ClampMode.SLIP_OUT, ClampMode.SLIP_IN}
    return {result_label(r.pattern, w, c) for w in walls for c in clamps}


def _changes_modes(key: EventKey) -> bool:
    """A transition that changes a friction mode and keeps the pattern."""
    return key.kind.wall_mode is not None or key.kind.clamp_mode is not None


def possible_kinds(st: Stepper, r: StepResult) -> set[EventKey]:
    """The events the stepper can record on ``r``'s branch: its event functions and slip rates that
    lead somewhere (a release of a line contact's end, a contact with the other wall are not
    modelled and stop the path); in force control the slip of B is ``max_force``."""
    out = set()
    for k in set(st.locator.events(r)) | set(st.locator.rates(r)):
        if r.pattern.after(k.name) is not None or _changes_modes(k):
            out.add(k)
    if st.control is Control.FORCE and out & {CLAMP_OUT, CLAMP_IN}:
        out = (out - {CLAMP_OUT, CLAMP_IN}) | {MAX_FORCE}
    return out


def check_init(st: Stepper, r: StepResult, value: float, grid: Discretisation, refuse) -> None:
    """The free, unloaded start at ``value`` (:meth:`Stepper.init`) on a grid of the ladder."""
    from ..mechanics.equilibrium import Reference
    from ..mechanics.patterns import Pattern

    want = (Pattern.free(), None, ClampMode.STICK, Reference(), value)
    got = (r.pattern, r.wall_mode, r.clamp_mode, r.reference, r.value)
    if got != want:
        refuse(
            f"the start must be the free rod, B stuck, with no slip or output motion before it, at input "
            f"{value!r}; the record holds '{r.label}' at {r.value!r} with references {r.reference}"
        )
    check_grids(st, [r], grid, refuse)


def check_step(
    st: Stepper, rec: dict, start: StepResult, results: list[StepResult], grid: Discretisation, refuse
) -> None:
    """Everything :mod:`elastica_nlp.stepping.replay` says of a step from the equilibrium ``start``
    (see there).

    ``rec`` has passed the checks of its fields in :mod:`elastica_nlp.files.checkpoint`; ``results`` are
    its equilibria, rebuilt and verified; ``refuse(message)`` raises the checkpoint's error.
    """
    check_grids(st, results, grid, refuse)
    u0, target = rec["from"], rec["target"]
    if (u0 == target) != (not results):
        refuse(f"a step from {u0!r} to {target!r} with {len(results)} equilibria")
    if results and not rec["stopped"] and results[-1].value != target:
        refuse(f"the step to {target!r} ends at input {results[-1].value!r} without stopping")
    events = {e["result"]: e for e in rec["events"]}
    prev = start
    for k, r in enumerate(results):
        e = events.get(k)
        where = "the state the step starts from" if k == 0 else f"result {k - 1}"
        if e is None:
            _continues(st, prev, r, k, where, target, refuse)
        else:
            _event(st, prev, r, e, k, where, refuse)
        prev = r


def _handed_on(r: StepResult):
    """The references (slip S, Delta_l_B) the next step on ``r``'s branch starts from."""
    return Reference.handed_on(r)


def _same_modes(st: Stepper, a: StepResult, b: StepResult) -> bool:
    return result_label(b.pattern, b.wall_mode, b.clamp_mode) in _labels(st, a) and a.pattern == b.pattern


def _continues(st, prev: StepResult, r: StepResult, k: int, where: str, target: float, refuse) -> None:
    """A step on the branch of ``prev``: same pattern and modes, the references ``prev`` hands on,
    an input from ``prev``'s towards the target."""

    if not _same_modes(st, prev, r):
        refuse(f"result {k} ('{r.label}') follows '{prev.label}' ({where}) without an event")
    ref = _handed_on(prev)
    if r.reference != ref:
        refuse(
            f"result {k} continues {where} from the references {r.reference}, not the {ref} that "
            "equilibrium hands on"
        )
    if not min(prev.value, target) <= r.value <= max(prev.value, target):
        refuse(f"result {k} at input {r.value!r} is not between {where} ({prev.value!r}) and the target")


def _event(st, prev: StepResult, r: StepResult, e: dict, k: int, where: str, refuse) -> None:
    kind = e["kind"]
    head = f"event {k} ({kind!r}, result {k})"
    if e["input"] != r.value:
        refuse(f"{head} is at input {e['input']!r}, its equilibrium at {r.value!r}")
    if e["after"] != r.label:
        refuse(f"{head} says it leads to '{e['after']}', its equilibrium is '{r.label}'")
    if e["before"] not in _labels(st, prev):
        refuse(f"{head} says it comes after '{e['before']}', {where} is '{prev.label}'")
    kinds = possible_kinds(st, prev)
    try:
        key = EventKey.parse(kind)
    except (TypeError, ValueError):
        key = None
    if key not in kinds:
        names = ", ".join(sorted(k.name for k in kinds))
        refuse(f"{head} cannot happen on '{prev.label}' ({where}); its events: {names}")
    if key.kind is EventKind.MAX_FORCE:  # type: ignore[union-attr]
        # the located slip of B is the answer itself: an equilibrium of the branch before it
        # (or the state before it itself, where the slip is found at the start of the step)
        refs = (prev.reference, _handed_on(prev))
        if not _same_modes(st, prev, r) or r.reference not in refs:
            refuse(f"{head} is '{r.label}', not an equilibrium of the branch '{prev.label}' before it")
        return
    want = prev.pattern.after(kind) or prev.pattern
    if r.pattern != want:
        refuse(f"{head} leads from '{prev.label}' to a {want!r}, its equilibrium is '{r.label}'")
    wrong = key.kind.not_followed_by  # type: ignore[union-attr]
    mu = st.friction.mu_wall if isinstance(wrong, WallMode) else st.friction.mu_clamp
    if wrong is not None and mu > 0 and wrong in (r.wall_mode, r.clamp_mode):
        refuse(f"{head} is followed by a slip the other way ('{r.label}')")
