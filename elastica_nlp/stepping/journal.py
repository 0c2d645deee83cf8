"""The stepper's checkpoint journal: every finished start and step recorded, and replayed.

With a :class:`~elastica_nlp.files.checkpoint.Journal` (path drivers given ``checkpoint=``), every
finished :meth:`Stepper.init` and :meth:`Stepper.step` is recorded as one line; on a resume the
recorded ones are replayed instead of solved, after :mod:`elastica_nlp.stepping.replay` has checked
that this stepper could have made them from where it stands, and every recorded equilibrium has been
rebuilt and verified again (:mod:`elastica_nlp.mechanics.state`). Events keep their string names
in the file (:attr:`~elastica_nlp.stepping.events.EventKey.name`).
"""

from __future__ import annotations

from ..files.checkpoint import Journal
from ..mechanics.equilibrium import StepResult
from ..mechanics.state import result_from_state, result_to_state
from ..model.inputs import Discretisation
from . import replay
from .events import Event, EventKey
from .outcome import StepOutcome, StepperState

__all__ = ["StepJournal"]


class StepJournal:
    """Records the operations of ``stepper`` in ``journal`` and replays the recorded ones."""

    def __init__(self, journal: Journal, stepper: replay.Stepper) -> None:
        self.journal, self.stepper = journal, stepper

    # -- the start --------------------------------------------------------------------------------
    def replay_init(self, value: float) -> StepperState | None:
        """The recorded start at input ``value``, checked, or None when nothing remains to replay."""
        st = self.stepper
        rec = self.journal.replay("init", control=st.control.value, value=value)
        if rec is None:
            return None
        r = self._load(rec["result"], "the start")
        grid = self._recorded_grid(rec["grid"])
        replay.check_init(st, r, value, grid, self.journal.refuse)
        st.disc = grid
        return StepperState(r)

    def record_init(self, value: float, r: StepResult) -> None:
        st = self.stepper
        self.journal.record(
            {
                "record": "init",
                "control": st.control.value,
                "value": value,
                "grid": st.disc.to_dict(),
                "result": result_to_state(r),
            }
        )

    # -- steps ------------------------------------------------------------------------------------
    def replay_step(self, state: StepperState, target: float) -> StepOutcome | None:
        """The outcome of the recorded step from ``state`` to ``target``, after checking that this
        stepper could have made it from ``state`` (:mod:`elastica_nlp.stepping.replay`); every
        equilibrium is verified again on load. None when nothing remains to replay."""
        st = self.stepper
        rec = self.journal.replay("step", control=st.control.value, **{"from": state.input}, target=target)
        if rec is None:
            return None
        # the record's fields and their types were checked when the file was read (checkpoint.py)
        results = [self._load(d, f"result {k}") for k, d in enumerate(rec["results"])]
        grid = self._recorded_grid(rec["grid"])
        replay.check_step(st, rec, state.result, results, grid, self.journal.refuse)
        # the names were checked against the branch's events (replay.check_step)
        events = [
            Event(EventKey.parse(e["kind"]), e["input"], e["before"], e["after"], results[e["result"]])
            for e in rec["events"]
        ]
        new = state if rec["state"] is None else StepperState(results[rec["state"]])
        st.disc = grid
        return StepOutcome(new, events, results, rec["stopped"])

    def record_step(self, state: StepperState, target: float, out: StepOutcome) -> None:
        st = self.stepper
        index = {id(r): i for i, r in enumerate(out.results)}
        self.journal.record(
            {
                "record": "step",
                "control": st.control.value,
                "from": state.input,
                "target": target,
                "grid": st.disc.to_dict(),
                "results": [result_to_state(r) for r in out.results],
                "events": [
                    {
                        "kind": e.key.name,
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

    # -- reading ----------------------------------------------------------------------------------
    def _load(self, data: dict, what: str) -> StepResult:
        """A recorded equilibrium, rebuilt, checked and verified again; the checkpoint's error naming
        its line otherwise."""
        st = self.stepper
        try:
            r = result_from_state(data, st.channel, st.friction, st.opts, control=st.control)
        except (ValueError, TypeError) as exc:
            self.journal.refuse(f"{what}: {exc}")
        return r

    def _recorded_grid(self, data: dict) -> Discretisation:
        try:
            grid = Discretisation(**data)
        except (ValueError, TypeError) as exc:
            self.journal.refuse(f"grid: {exc}")
        return grid
