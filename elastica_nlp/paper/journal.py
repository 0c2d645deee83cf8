"""The job journal of ``elastica-nlp reproduce``: every finished job as data, read back with checks.

:func:`elastica_nlp.paper.reproduce.reproduce` records every job in ``DIR/reproduce_jobs.jsonl`` as soon
as it finishes, so that a stopped run (Ctrl-C, SIGTERM, kill -9, a crash) is continued with
``--resume`` without computing those jobs again. The file is JSON Lines (UTF-8), format
``elastica_nlp.reproduce_journal/1``, written as the path checkpoints are
(:mod:`elastica_nlp.files.checkpoint`)::

    {"record":"header","format":"elastica_nlp.reproduce_journal/1","package_version":"0.1.0",
     "libraries":{"casadi":"3.6.7","numpy":"2.1.3","scipy":"1.14.1"},"settings":{"points":4,...}}
    {"record":"job","key":["cycle","push",0.5],"result":RESULT,"seconds":[2.1,2.0],"sha256":"9f3c..."}
    ...

The header is written atomically; each job line with one ``write`` and flushed to disk
(``fsync``) before the job is reported. A last line cut off by a stop (no newline) is dropped on
reading and cut from the file before the resumed run appends to it. ``key`` names the job (the
same for every run with the same settings); ``seconds`` are its wall and CPU time [s]; ``sha256``
is the SHA-256 of the canonical JSON of ``[key, result, seconds]``, so that a line changed after
it was written (an edit, a damaged disk) is refused rather than giving a figure no run computed.

``RESULT`` is the job's result as data (:func:`encode`): a load-unload cycle or a sinusoid as a
path record and a Section 6 case as a maximal-insertion record (:mod:`elastica_nlp.drivers.records`,
every equilibrium a state of :mod:`elastica_nlp.mechanics.state`), the threshold-amplitude bisection, a ●,
a ■ and a Figs 9-11 case as the plain objects their functions return. Floats are written with
``repr`` and read back exactly, so a resumed run writes the same bytes as an uninterrupted one.

Reading (:meth:`JobJournal.read`) trusts nothing and changes nothing: the file is read by
:func:`elastica_nlp.files.datafile.read_jsonl` (strict JSON, bounded size, integers and depth); the
header must have this format, package and library versions and settings; every job line must
have exactly its fields, a key among the run's jobs (once), two non-negative seconds, a
matching checksum and a result of the job's type whose fields all have their types and belong
to the job (its channel, friction, curve...); every state is verified again as an equilibrium.
The first problem is a :class:`JournalError`, one line naming the file, the line and what is
wrong. Nothing read is unpickled or evaluated.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._validate import describe
from .._version import __version__
from ..drivers.records import (
    OUTCOMES,
    max_insertion_from_record,
    max_insertion_to_record,
    path_from_record,
    path_to_record,
)
from ..files.checkpoint import check_libraries, libraries
from ..files.datafile import DataFileError, read_jsonl
from ..files.io import atomic_write_text
from ..mechanics.patterns import Contact, Control

__all__ = [
    "JOURNAL",
    "OLD_JOURNAL",
    "JOURNAL_FORMAT",
    "MAX_JOURNAL_BYTES",
    "JournalError",
    "JobSpec",
    "JobJournal",
    "encode",
    "decode",
]

#: the journal's name in the output folder
JOURNAL = "reproduce_jobs.jsonl"
#: the journal of elastica_nlp before the JSON journal (pickles): never read
OLD_JOURNAL = "reproduce_jobs.pickle"
JOURNAL_FORMAT = "elastica_nlp.reproduce_journal/1"
#: the largest journal read [bytes]; the default run's is about 10 MB, the --quick run's 4 MB
MAX_JOURNAL_BYTES = 256 * 2**20

_JOB_KEYS = ("record", "key", "result", "seconds", "sha256")
_HEADER_KEYS = ("record", "format", "package_version", "libraries", "settings")


class JournalError(DataFileError):
    """A job journal that cannot be resumed: the message names the file, the line and what is wrong."""


@dataclass(frozen=True)
class JobSpec:
    """What the journal knows of a job: its ``key`` (its first entry, the kind, selects the result's
    type), a ``label`` for messages, and ``expect``, the values its result must have (the channel,
    friction and meta of a path, the curve and settings of a ● or ■, the case of a row)."""

    key: tuple
    label: str = ""
    expect: dict = field(default_factory=dict)


def _canonical(value: object) -> str:
    return json.dumps(value, separators=(",", ":"), allow_nan=False)


def _digest(key: object, result: object, seconds: object) -> str:
    return hashlib.sha256(_canonical([key, result, seconds]).encode("utf-8")).hexdigest()


# -- result records by job kind -----------------------------------------------------------------------
class _Type:
    """A check of one field: ``ok(value)`` and what it expects, for the message; ``item``: the schema
    of the objects of a list field."""

    def __init__(self, ok: Callable[[object], bool], text: str, item: dict | None = None) -> None:
        self.ok, self.text, self.item = ok, text, item


def _is_num(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


NUM = _Type(_is_num, "a number")
OPT_NUM = _Type(lambda v: v is None or _is_num(v), "a number or null")
INT = _Type(lambda v: isinstance(v, int) and not isinstance(v, bool), "an integer")
BOOL = _Type(lambda v: isinstance(v, bool), "true or false")
STR = _Type(lambda v: isinstance(v, str), "text")
OPT_STR = _Type(lambda v: v is None or isinstance(v, str), "text or null")
NULL = _Type(lambda v: v is None, "null")
TRUE = _Type(lambda v: v is True, "true")
FALSE = _Type(lambda v: v is False, "false")


def _one_of(values: Iterable[object], null: bool = False) -> _Type:
    vals = tuple(values)
    text = "one of " + ", ".join(repr(v) for v in vals) + (" or null" if null else "")
    return _Type(lambda v: (v is None and null) or (isinstance(v, str) and v in vals), text)


OUTCOME = _one_of(OUTCOMES)
CONTACT = _one_of(c.value for c in Contact)


def _list_of(item: _Type | dict) -> _Type:
    if isinstance(item, dict):  # a list of objects: each checked by _check_object
        return _Type(lambda v: isinstance(v, list), "a list of objects", item)
    return _Type(lambda v: isinstance(v, list) and all(item.ok(x) for x in v), f"a list of {item.text}")


def _check_object(what: str, d: object, schema: dict) -> dict:
    """``d`` if it is an object with exactly the fields of ``schema``, each of its type (``what``
    names it in messages: "" for the result itself, "meta", "below", "evaluations[2]")."""
    if not isinstance(d, dict):
        raise ValueError(f"{what or 'the result'} must be an object, got {describe(d)}")
    missing = [k for k in schema if k not in d]
    extra = [k for k in d if k not in schema]
    if missing or extra:
        why = f"lacks {', '.join(missing)}" if missing else f"has unknown field(s) {', '.join(extra[:5])}"
        raise ValueError(f"{what or 'the result'} {why}")
    for k, t in schema.items():
        name = f"{what}.{k}" if what else k
        if isinstance(t, dict):
            _check_object(name, d[k], t)
        elif not t.ok(d[k]):
            raise ValueError(f"{name} must be {t.text}, got {describe(d[k])}")
        elif t.item is not None:
            for i, x in enumerate(d[k]):  # type: ignore[arg-type]
                _check_object(f"{name}[{i}]", x, t.item)
    return d


_CURVE = {"psi_deg": NUM, "eta": NUM, "mu_wall": NUM}
_THRESHOLD = {
    "threshold": NUM, "lo": NUM, "hi": NUM, "tol": NUM, "first_slip": STR,
    "evaluations": _list_of({"amplitude": NUM, "output_moves": BOOL, "first_slip": OPT_STR}),
}  # fmt: skip
_ONSET_BASE = {**_CURVE, "cot_psi_2": NUM, "tol": NUM, "evaluations": INT}
_ONSET = {
    False: {**_ONSET_BASE, "found": FALSE, "lo": NULL, "hi": NULL, "threshold": NULL},
    True: {
        **_ONSET_BASE, "found": TRUE, "lo": NUM, "hi": NUM, "threshold": NUM, "outcome": OUTCOME,
        "dl_max": OPT_NUM, "F_max": NUM, "contact": CONTACT, "dl_contact": OPT_NUM,
    },
}  # fmt: skip
_LINE_BASE = {
    **_CURVE, "mu_top": NUM, "delta": NUM, "top_outcome": OUTCOME, "top_contact": CONTACT,
    "top_dl_max": OPT_NUM,
}  # fmt: skip
_SIDE = {"mu_clamp": NUM, "dl_max": OPT_NUM, "contact": CONTACT, "want": CONTACT}
_LINE = {
    False: {**_LINE_BASE, "found": FALSE, "confirmed": NULL},
    True: {
        **_LINE_BASE, "found": TRUE, "mu_clamp": NUM, "dl": NUM, "F_A": NUM, "ratio_monotone": BOOL,
        "below": _SIDE, "above": _SIDE, "confirmed": BOOL,
    },
}  # fmt: skip
_CASE = {
    **_CURVE, "mu_clamp": NUM, "status": _one_of(("ok", "error")), "outcome": _one_of(OUTCOMES, null=True),
    "dl_max": OPT_NUM, "F_max": OPT_NUM, "contact": _one_of((c.value for c in Contact), null=True),
    "kind": STR, "message": STR,
}  # fmt: skip
#: the meta of the paths of the jobs (as recorded: a final state is the index of its equilibrium)
_CYCLE_META = {"F_max": NUM, "dl_max": OPT_NUM, "B_slipped": BOOL, "direction": STR, "outcome": OUTCOME,
               "reason": STR}  # fmt: skip
_SINUSOID_META = {"final_state": INT, "amplitude": NUM, "cycles": NUM, "steps_per_quarter": INT,
                  "t": _list_of(NUM), "stuck_fraction": NUM}  # fmt: skip
_INSERTION_META = {"outcome": OUTCOME, "reason": STR}


def _same(a: object, b: object) -> bool:
    """Equal and of the same JSON type (0.5 is not the integer 0, true is not 1)."""
    return _canonical(a) == _canonical(b)


def _expect(what: str, got: dict, expect: dict) -> None:
    for k, want in expect.items():
        if not _same(got.get(k), want):
            raise ValueError(f"{what}{k} is {got.get(k)!r}, this job has {want!r}")


def _check_path(record: object, kind: str, control: Control, meta: dict, expect: dict) -> None:
    """The parts of a path record that belong to the job, before its states are verified."""
    if not isinstance(record, dict):
        raise ValueError(f"the result must be a path record, got {describe(record)}")
    if record.get("kind") != kind or record.get("control") != control.value:
        raise ValueError(
            f"the path is a {record.get('kind')!r} path in {record.get('control')!r} control, this job's is "
            f"a {kind!r} path in {control.value!r} control"
        )
    for name in ("channel", "friction"):
        if name in expect and not _same(record.get(name), expect[name].to_dict()):
            raise ValueError(
                f"the path's {name} is {record.get(name)!r}, this job's is {expect[name].to_dict()!r}"
            )
    _check_object("meta", record.get("meta"), meta)
    _expect("meta.", record["meta"], expect.get("meta", {}))


@dataclass(frozen=True)
class _Codec:
    """How the result of one kind of job is recorded (``encode``) and read back (``decode(record,
    expect)``, checked field by field and against the job's :attr:`JobSpec.expect`)."""

    encode: Callable[[Any], object]
    decode: Callable[[object, dict], Any]


def _path_codec(kind: str, control: Control, meta: dict) -> _Codec:
    def decode(record: object, expect: dict) -> Any:
        _check_path(record, kind, control, meta, expect)
        return path_from_record(record)

    return _Codec(path_to_record, decode)


def _decode_insertion(record: object, expect: dict) -> Any:
    if not isinstance(record, dict):
        raise ValueError(f"the result must be a maximal-insertion record, got {describe(record)}")
    direction = expect.get("direction", "push")
    if record.get("direction") != direction:
        raise ValueError(f"direction is {record.get('direction')!r}, this job has {direction!r}")
    _check_path(record.get("path"), "max_insertion", Control.FORCE, _INSERTION_META, expect)
    return max_insertion_from_record(record)


def _plain_codec(schemas: dict, found: bool = False) -> _Codec:
    """A plain object (``found``: one schema per value of its field "found")."""

    def decode(record: object, expect: dict) -> Any:
        schema = schemas[isinstance(record, dict) and record.get("found") is True] if found else schemas
        _check_object("", record, schema)
        _expect("", record, expect)  # type: ignore[arg-type]
        return record

    return _Codec(lambda d: d, decode)


#: per job kind (the first entry of a job's key): how its result is recorded
_CODECS = {
    "cycle": _path_codec("load_unload", Control.FORCE, _CYCLE_META),
    "sinusoid": _path_codec("sinusoid", Control.DISPLACEMENT, _SINUSOID_META),
    "text": _Codec(max_insertion_to_record, _decode_insertion),
    "threshold": _plain_codec(_THRESHOLD),
    "case": _plain_codec(_CASE),
    "onset": _plain_codec(_ONSET, found=True),
    "line": _plain_codec(_LINE, found=True),
}
#: the job kinds
KINDS = tuple(_CODECS)


def _codec(kind: object) -> _Codec:
    if not isinstance(kind, str) or kind not in _CODECS:
        raise ValueError(f"unknown job kind {kind!r} (expected one of {', '.join(KINDS)})")
    return _CODECS[kind]


def encode(kind: str, result: Any) -> object:
    """The JSON-ready record of a job's result (``kind``: the first entry of its key)."""
    return _codec(kind).encode(result)


def decode(kind: str, record: object, expect: dict) -> Any:
    """The result of a job of ``kind`` from its record, checked field by field against the type
    of that kind's result and against ``expect`` (:class:`JobSpec`); ValueError naming what is
    wrong. The states of paths are verified again."""
    return _codec(kind).decode(record, expect)


# -- the file ----------------------------------------------------------------------------------------
class JobJournal:
    """The journal of one run of :func:`~elastica_nlp.paper.reproduce.reproduce` (the module's docstring).

    Parameters
    ----------
    path : path-like
        The file (``DIR/reproduce_jobs.jsonl``).
    settings : dict
        The run's settings (:meth:`~elastica_nlp.paper.reproduce.ReproduceSettings.to_dict`), written in
        the header and compared with a header read.
    """

    def __init__(self, path: str | os.PathLike, settings: dict) -> None:
        self.path = Path(path)
        self.settings = json.loads(_canonical(settings))
        #: the jobs in the file: read by :meth:`read`, and recorded since
        self.jobs = 0
        self._fd: int | None = None

    @property
    def where(self) -> str:
        return f"reproduce journal {str(self.path)!r}"

    def header(self) -> dict:
        return {
            "record": "header",
            "format": JOURNAL_FORMAT,
            "package_version": __version__,
            "libraries": libraries(),
            "settings": self.settings,
        }

    # -- reading ---------------------------------------------------------------------------------
    def read(self, jobs: Iterable[JobSpec]) -> tuple[dict[tuple, tuple[Any, tuple[float, float]]], int]:
        """The jobs already done, ``{key: (result, (wall, cpu))}`` (keys as in ``jobs``), and the length
        [bytes] of the file's complete lines (a torn last line after them is left for :meth:`resume`
        to cut off). Changes nothing; :class:`JournalError` for a journal that cannot be resumed."""
        specs = {_canonical(list(j.key)): j for j in jobs}
        values, end, _ = read_jsonl(self.path, "reproduce journal", max_bytes=MAX_JOURNAL_BYTES)
        if not values:
            raise JournalError(f"{self.where} is not a reproduce job journal: it has no header line")
        self._check_header(values[0])
        done: dict[tuple, tuple[Any, tuple[float, float]]] = {}
        at: dict[str, int] = {}
        for i, rec in enumerate(values[1:], start=2):
            where = f"{self.where}, line {i}"
            if not isinstance(rec, dict) or rec.get("record") != "job":
                raise JournalError(f"{where}: not a job record ({describe(rec, 50)})")
            try:
                _check_object("the job record", rec, dict.fromkeys(_JOB_KEYS, _Type(lambda v: True, "")))
            except ValueError as exc:
                raise JournalError(f"{where}: {exc}") from None
            key_text = _canonical(rec["key"])
            spec = specs.get(key_text)
            if spec is None:
                raise JournalError(f"{where}: {key_text[:80]} is not a job of this run")
            if key_text in at:
                raise JournalError(
                    f"{where}: job {key_text[:80]} is recorded twice (also on line {at[key_text]})"
                )
            at[key_text] = i
            sec = rec["seconds"]
            if not (isinstance(sec, list) and len(sec) == 2 and all(_is_num(s) and s >= 0 for s in sec)):
                raise JournalError(
                    f"{where}: seconds must be [wall, cpu], two numbers >= 0 [s], got {describe(sec)}"
                )
            if rec["sha256"] != _digest(rec["key"], rec["result"], sec):
                raise JournalError(
                    f"{where}: its checksum does not match its content: the line was changed after it "
                    "was written"
                )
            try:
                result = decode(spec.key[0], rec["result"], spec.expect)
            except (ValueError, TypeError, KeyError, IndexError, AttributeError) as exc:
                # defence in depth: whatever a malformed record trips over is this file's fault
                raise JournalError(
                    f"{where} ({spec.label or key_text[:60]}): {' '.join(str(exc).split())}"
                ) from None
            done[spec.key] = (result, (float(sec[0]), float(sec[1])))
        self.jobs = len(done)
        return done, end

    def _check_header(self, head: object) -> None:
        if (
            not isinstance(head, dict)
            or head.get("record") != "header"
            or head.get("format") != JOURNAL_FORMAT
        ):
            got = head.get("format") if isinstance(head, dict) else None
            raise JournalError(
                f"{self.where} is not a reproduce job journal (its first line is no "
                f"{JOURNAL_FORMAT} header{f', format {got!r}' if got else ''})"
            )
        try:
            _check_object("the header", head, dict.fromkeys(_HEADER_KEYS, _Type(lambda v: True, "")))
        except ValueError as exc:
            raise JournalError(f"{self.where}, line 1: {exc}") from None
        if head["package_version"] != __version__:
            raise JournalError(
                f"{self.where} was written by elastica_nlp {head['package_version']!r}, this is "
                f"{__version__!r}: its results could differ from this version's; delete the file to start "
                "afresh"
            )
        try:
            check_libraries(self.where, head["libraries"])
        except ValueError as exc:
            raise JournalError(str(exc)) from None
        if head["settings"] != self.settings:
            saved = head["settings"] if isinstance(head["settings"], dict) else {}
            diff = ", ".join(
                f"{k} {saved.get(k)!r} there, {v!r} here"
                for k, v in self.settings.items()
                if saved.get(k) != v
            )
            raise JournalError(
                f"{self.where} belongs to a run with other settings ({diff or 'different fields'}): cannot "
                "resume it; run with its settings, or delete the file to start again"
            )

    # -- writing ---------------------------------------------------------------------------------
    def start(self) -> None:
        """A new journal: the header, atomically (replacing any file there), then open to append."""
        atomic_write_text(self.path, _canonical(self.header()) + "\n")
        self._open()

    def resume(self, end: int) -> None:
        """Continue the journal read by :meth:`read`: cut off what follows its ``end`` complete
        bytes (a line torn by a stop), then open to append."""
        self._open()
        os.ftruncate(self._fd, end)  # type: ignore[arg-type]
        os.fsync(self._fd)  # type: ignore[arg-type]

    def _open(self) -> None:
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | getattr(os, "O_CLOEXEC", 0))

    def record(self, key: tuple, result: Any, seconds: tuple[float, float]) -> None:
        """Append one finished job (one ``write``, then ``fsync``)."""
        if self._fd is None:
            raise ValueError(f"{self.where} is not open")
        rec = encode(key[0], result)
        sec = [float(seconds[0]), float(seconds[1])]
        line = {
            "record": "job",
            "key": list(key),
            "result": rec,
            "seconds": sec,
            "sha256": _digest(list(key), rec, sec),
        }
        view = memoryview((_canonical(line) + "\n").encode("utf-8"))
        while view:
            view = view[os.write(self._fd, view) :]
        os.fsync(self._fd)
        self.jobs += 1

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
