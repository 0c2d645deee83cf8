"""Computed paths as data: :class:`~elastica_nlp.drivers.paths.Path` and
:class:`~elastica_nlp.drivers.paths.MaxInsertion` to JSON-ready records and back, every state re-verified.

A path record (format ``elastica_nlp.path/1``) holds what the path's files are written from::

    {"format": "elastica_nlp.path/1", "kind": "load_unload", "control": "force",
     "channel": {"kind": "circular", "psi_deg": 150.0, "eta": 0.8},
     "friction": {"mu_wall": 0.5, "mu_clamp": 1.0},
     "results": [STATE, STATE, ...],
     "events": [{"kind": "contact_outer", "input": 0.2059..., "before": "...", "after": "...",
                 "result": 3}, ...],
     "meta": {"F_max": 2.33..., "dl_max": 0.174..., ...}}

``STATE`` is a state of :mod:`elastica_nlp.mechanics.state` (the primal-dual solution of one equilibrium
and what it belongs to); an event's ``"result"`` is the index of its equilibrium in
``"results"``, and an entry of ``"results"`` that is an integer repeats an earlier entry (the
same equilibrium twice in the path). A ``meta["final_state"]`` (the stepper state a
displacement history ends in) is recorded as the index of its equilibrium. Floats are written
by ``json`` with ``repr`` and read back exactly, so a path rebuilt from its record writes the
same files as the path itself.

A maximal-insertion record (format ``elastica_nlp.max_insertion/1``) holds the fields of
:class:`~elastica_nlp.drivers.paths.MaxInsertion` and its path's record under ``"path"``.

Rebuilding trusts nothing: every field is checked (type, range, index), the channel and
friction are rebuilt through their own checks, and every state is checked against them and
verified again as an equilibrium (:func:`elastica_nlp.mechanics.state.result_from_state`); a
``ValueError`` names the first thing that is wrong.
"""

from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING

from .._validate import check_enum, describe
from ..channels import channel_from_dict
from ..mechanics.patterns import Contact, Control
from ..mechanics.state import result_from_state, result_to_state
from ..model.inputs import Friction, SolverOptions

if TYPE_CHECKING:
    from ..mechanics.equilibrium import StepResult
    from .paths import MaxInsertion, Path

__all__ = [
    "PATH_FORMAT",
    "MAX_INSERTION_FORMAT",
    "OUTCOMES",
    "path_to_record",
    "path_from_record",
    "max_insertion_to_record",
    "max_insertion_from_record",
]

PATH_FORMAT = "elastica_nlp.path/1"
MAX_INSERTION_FORMAT = "elastica_nlp.max_insertion/1"
#: the outcomes of a maximal insertion (:attr:`~elastica_nlp.drivers.paths.MaxInsertion.outcome`)
OUTCOMES = ("slips", "slips_at_once", "holds")

_PATH_KEYS = ("format", "kind", "control", "channel", "friction", "results", "events", "meta")
_EVENT_KEYS = ("kind", "input", "before", "after", "result")
_MAX_KEYS = (
    "format", "dl_max", "F_max", "contact_at_protrusion", "direction", "outcome", "reason", "path",
)  # fmt: skip


def _fields(what: str, d: object, keys: tuple[str, ...]) -> dict:
    """``d`` if it is an object with exactly ``keys``, else ValueError naming what differs."""
    if not isinstance(d, dict):
        raise ValueError(f"{what} must be an object, got {describe(d)}")
    missing = [k for k in keys if k not in d]
    extra = [k for k in d if k not in keys]
    if missing or extra:
        parts = ([f"lacks {', '.join(missing)}"] if missing else []) + (
            [f"has unknown field(s) {', '.join(map(str, extra[:5]))}"] if extra else []
        )
        raise ValueError(f"{what} {' and '.join(parts)}")
    return d


def _number(what: str, v: object) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{what} must be a finite number, got {describe(v)}")
    return float(v)


def _text(what: str, v: object) -> str:
    if not isinstance(v, str):
        raise ValueError(f"{what} must be text, got {describe(v)}")
    return v


def _index(what: str, v: object, n: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < n:
        raise ValueError(f"{what} must be an index 0..{n - 1}, got {describe(v)}")
    return v


def _json_exact(what: str, value: object) -> object:
    """``value`` if it reads back from JSON as itself (plain numbers, text, lists, objects)."""
    try:
        back = json.loads(json.dumps(value, allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} cannot be recorded as JSON: {exc}") from None
    if back != value:
        raise ValueError(f"{what} does not read back from JSON as itself (a tuple or a non-str key?)")
    return value


# -- Path ------------------------------------------------------------------------------------------
def path_to_record(path: Path) -> dict:
    """The record of ``path`` (JSON-ready; floats round-trip exactly). ValueError for a path that
    cannot be rebuilt from a record: a channel of Python callables, an event whose equilibrium is
    not in the path, ``meta`` that is not plain JSON."""
    channel = path.channel.to_dict()  # ValueError for a channel of callables
    if channel_from_dict(channel).identity() != path.channel.identity():
        raise ValueError(f"the channel {path.channel.label} does not read back exactly from {channel!r}")
    first: dict[int, int] = {}
    results: list[dict | int] = []
    for i, r in enumerate(path.results):
        if id(r) in first:
            results.append(first[id(r)])
        else:
            first[id(r)] = i
            results.append(result_to_state(r))
    events = []
    for k, e in enumerate(path.events):
        if id(e.result) not in first:
            raise ValueError(f"event {k} ({e.kind}) of the path has an equilibrium that is not in the path")
        events.append(
            {
                "kind": e.kind,
                "input": e.input,
                "before": e.before,
                "after": e.after,
                "result": first[id(e.result)],
            }
        )
    meta = dict(path.meta)
    if "final_state" in meta:
        final = meta["final_state"]
        at = next((i for i in reversed(first.values()) if results[i] == final), None)
        if at is None:
            raise ValueError("meta['final_state'] of the path is not the state of one of its equilibria")
        meta["final_state"] = at
    return {
        "format": PATH_FORMAT,
        "kind": path.kind,
        "control": path.control.value,
        "channel": channel,
        "friction": path.friction.to_dict(),
        "results": results,
        "events": events,
        "meta": _json_exact("the path's meta", meta),
    }


def path_from_record(d: object, options: SolverOptions | None = None) -> Path:
    """The path of :func:`path_to_record`, every state checked and verified again.

    Parameters
    ----------
    d : dict
        The record.
    options : SolverOptions, optional
        Verification tolerance of the re-verification (default :class:`SolverOptions()`, as the
        path drivers).

    Raises
    ------
    ValueError
        A field is missing, unknown or malformed, a state belongs to another channel, friction,
        control or package version, or does not verify as an equilibrium (the message says which).
    """
    from ..stepping.events import Event, EventKey
    from .paths import Path

    d = _fields("path record", d, _PATH_KEYS)
    if d["format"] != PATH_FORMAT:
        raise ValueError(f"path record has format {d['format']!r}, expected {PATH_FORMAT!r}")
    kind = _text("path kind", d["kind"])
    control = check_enum("path control", d["control"], Control)
    channel = channel_from_dict(d["channel"])
    friction = Friction(**_fields("path friction", d["friction"], ("mu_wall", "mu_clamp")))
    raw = d["results"]
    if not isinstance(raw, list) or not raw:
        raise ValueError(f"path results must be a non-empty list of states, got {describe(raw)}")
    results: list[StepResult] = []
    for i, s in enumerate(raw):
        if isinstance(s, int) and not isinstance(s, bool):
            results.append(results[_index(f"path result {i} (a repeat)", s, i)])
            continue
        try:
            results.append(result_from_state(s, channel, friction, options, control=control))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"path result {i}: {exc}") from None
    events_raw = d["events"]
    if not isinstance(events_raw, list):
        raise ValueError(f"path events must be a list, got {describe(events_raw)}")
    events = []
    for k, e in enumerate(events_raw):
        e = _fields(f"path event {k}", e, _EVENT_KEYS)
        try:
            key = EventKey.parse(_text(f"path event {k} kind", e["kind"]))
        except ValueError as exc:
            raise ValueError(f"path event {k} kind: {exc}") from None
        events.append(
            Event(
                key,
                _number(f"path event {k} input", e["input"]),
                _text(f"path event {k} before", e["before"]),
                _text(f"path event {k} after", e["after"]),
                results[_index(f"path event {k} result", e["result"], len(results))],
            )
        )
    meta = d["meta"]
    if not isinstance(meta, dict):
        raise ValueError(f"path meta must be an object, got {describe(meta)}")
    meta = dict(meta)
    if "final_state" in meta:
        meta["final_state"] = result_to_state(
            results[_index("path meta final_state", meta["final_state"], len(results))]
        )
    return Path(channel, friction, control, results, events, kind=kind, meta=meta)


# -- MaxInsertion ----------------------------------------------------------------------------------
def max_insertion_to_record(m: MaxInsertion) -> dict:
    """The record of a maximal insertion: its fields and its path's record."""
    return {
        "format": MAX_INSERTION_FORMAT,
        "dl_max": m.dl_max,
        "F_max": m.F_max,
        "contact_at_protrusion": m.contact_at_protrusion,
        "direction": m.direction,
        "outcome": m.outcome,
        "reason": m.reason,
        "path": path_to_record(m.path),
    }


def max_insertion_from_record(d: object, options: SolverOptions | None = None) -> MaxInsertion:
    """The maximal insertion of :func:`max_insertion_to_record` (its path re-verified); ValueError
    naming what is wrong otherwise."""
    from .paths import MaxInsertion

    d = _fields("maximal-insertion record", d, _MAX_KEYS)
    if d["format"] != MAX_INSERTION_FORMAT:
        raise ValueError(
            f"maximal-insertion record has format {d['format']!r}, expected {MAX_INSERTION_FORMAT!r}"
        )
    outcome = _text("outcome", d["outcome"])
    if outcome not in OUTCOMES:
        raise ValueError(f"outcome must be one of {', '.join(OUTCOMES)}, got {outcome!r}")
    dl_max = None if d["dl_max"] is None else _number("dl_max", d["dl_max"])
    if (dl_max is None) != (outcome != "slips"):
        raise ValueError(f"dl_max must be a number exactly when the outcome is 'slips', got {d['dl_max']!r}")
    contact = check_enum("contact_at_protrusion", d["contact_at_protrusion"], Contact)
    direction = _text("direction", d["direction"])
    if direction not in ("push", "pull"):
        raise ValueError(f"direction must be 'push' or 'pull', got {direction!r}")
    return MaxInsertion(
        dl_max=dl_max,
        F_max=_number("F_max", d["F_max"]),
        contact_at_protrusion=contact.value,
        direction=direction,
        path=path_from_record(d["path"], options),
        outcome=outcome,
        reason=_text("reason", d["reason"]),
    )
