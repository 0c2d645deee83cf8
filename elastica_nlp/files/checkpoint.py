"""Checkpoints: long runs that survive a stop (kill -9, Ctrl-C, a crash) and resume bit for bit.

A path driver (:func:`~elastica_nlp.load_unload`, :func:`~elastica_nlp.max_insertion`,
:func:`~elastica_nlp.displacement_history`, :func:`~elastica_nlp.sinusoid`) given
``checkpoint=FILE`` records every operation of its stepper as it completes: the start
(``init``) and each step to a new input value, with the verified equilibria of the step, the
transitions located in it and the stepper's grid after it. With ``resume=True`` the driver runs
again from the start, and every operation already in the file is *replayed* from it instead of
being solved: the driver takes the same decisions on the same numbers, so the resumed result is
the uninterrupted one, bit for bit. Operations past the end of the file are solved and appended.

The file is JSON Lines (one JSON object per line, UTF-8), format ``elastica_nlp.checkpoint/2``;
every line carries ``"checksum": "sha256:<hex>"``, the SHA-256 of the line's canonical JSON without
that field (:func:`elastica_nlp.files.datafile.with_checksum`)::

    {"record": "header", "format": "elastica_nlp.checkpoint/2", "package_version": "0.1.0",
     "libraries": {"casadi": "3.8.2", "numpy": "2.3.5", "scipy": "1.16.3"},
     "run": {"driver": "load_unload", "arguments": {"channel": {...}, "direction": "push", ...}},
     "checksum": "sha256:..."}
    {"record": "init", "control": "force", "value": 0.0, "grid": {"nodes": 32, "substeps": 4},
     "result": STATE, "checksum": ...}
    {"record": "step", "control": "force", "from": 0.0, "target": 0.1, "grid": {...},
     "results": [STATE, ...], "events": [{"kind": "contact_outer", "input": 0.083, "before": "...",
     "after": "...", "result": 0}, ...], "state": 1, "stopped": false, "checksum": ...}
    ...
    {"record": "done", "checksum": ...}   (or {"record": "failed", "error": ..., "message": ...})

A run whose computation fails (no verified equilibrium, a bad input found late) records
``failed``: it is finished, and a resume would only replay its steps and meet the same error.
A run that is refused (a bad argument, or on resume a file that does not belong to it, is damaged
or inconsistent) writes nothing: the file and its folder are left as they were.
``STATE`` is a state of :mod:`elastica_nlp.mechanics.state` (the primal-dual solution and what it belongs
to); ``"result"`` in an event and ``"state"`` index the step's ``results`` (``state`` null: the
step did not move). The path so far is the results of all records in order; the stepper state
is the last one. A record is written with one ``write`` and flushed to disk (``fsync``) before
the run goes on, so after a stop the file holds every finished operation; a last line cut off
by the stop is recognised (no newline) and cut off before the resumed run appends. The header is
written atomically, with the first operation. The writer holds the lock of the file's folder
(:func:`elastica_nlp.files.folder_lock.folder_lock`) while the file is open: a second run writing into
that folder is refused.

On resume, before anything is replayed, every line must parse strictly
(:func:`elastica_nlp.files.datafile.read_jsonl`), carry its right checksum and have the fields of its
record with their types, and the header must match the run (format, package and library
versions, and every argument that determines the numbers: channel, friction, direction,
increments, grid, options, input history...). As each operation is replayed, the stepper checks
that it is one it could have made (:mod:`elastica_nlp.stepping.replay`): every state is verified again on
load (:func:`elastica_nlp.mechanics.state.result_from_state`, which also recomputes its derived values
from its solution vector), the events agree with the states around them, the grids with the
stepper's refinement. Anything else is a :class:`CheckpointError` naming the file, the line and
what is wrong.
"""

from __future__ import annotations

import contextlib
import functools
import inspect
import json
import os
import stat
from collections.abc import Callable
from contextvars import ContextVar
from dataclasses import fields, is_dataclass
from enum import Enum
from pathlib import Path
from typing import Any, NoReturn, TypeVar

import numpy as np

from .._validate import check_bool, check_callable, check_file_path, describe
from .._version import __version__
from .datafile import DataFileError, check_checksum, key_difference, read_jsonl_lines, with_checksum
from .folder_lock import folder_lock
from .io import atomic_write_text

__all__ = [
    "CHECKPOINT_FORMAT",
    "CheckpointError",
    "Journal",
    "checkpointable",
    "active_journal",
    "checkpoint_info",
]

CHECKPOINT_FORMAT = "elastica_nlp.checkpoint/2"
#: arguments of a driver that do not change its numbers (left out of the run's identity)
_NOT_IDENTITY = ("progress", "on_step")

R = TypeVar("R")
_ACTIVE: ContextVar[Journal | None] = ContextVar("elastica_nlp_journal", default=None)


class CheckpointError(DataFileError):
    """A checkpoint that cannot be used: the message (one line) names the file, the line where it
    matters, and what is wrong. Raised before anything is written: a refused resume leaves the
    file as it was."""

    def __init__(self, message: str) -> None:
        # one line, whatever the file put into the message
        super().__init__(" ".join(str(message).splitlines()))


def libraries() -> dict[str, str]:
    """Versions of the numerical libraries the numbers depend on (recorded with every checkpoint
    and sweep file: a run resumed under other versions need not match an uninterrupted one)."""
    import casadi
    import scipy

    return {"casadi": casadi.__version__, "numpy": np.__version__, "scipy": scipy.__version__}


def check_libraries(where: str, saved: object) -> None:
    """Refuse to resume ``where`` (a file description) under other library versions."""
    here = libraries()
    if saved != here:
        old = saved if isinstance(saved, dict) else {}
        diff = ", ".join(f"{k} {old.get(k)!r} there, {v!r} here" for k, v in here.items() if old.get(k) != v)
        raise ValueError(
            f"{where} was computed with other library versions ({diff}): a run resumed with them could "
            "differ from an uninterrupted one; start it afresh"
        )


def active_journal() -> Journal | None:
    """The journal of the checkpointed driver now running in this context, if any."""
    return _ACTIVE.get()


def identity(value: object) -> object:
    """A JSON-ready value that identifies ``value`` for a checkpoint's header.

    Objects of the layers above say who they are themselves: a channel by its ``identity()``, a
    stepper state or an input dataclass by its ``to_dict()`` (this module sits below them and does
    not import them)."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, (int, float, np.integer, np.floating, np.bool_)):
        return value.item() if isinstance(value, np.generic) else value
    if callable(getattr(value, "identity", None)) and not isinstance(value, type):
        return value.identity()  # a channel
    if hasattr(value, "to_dict") and is_dataclass(value):
        return value.to_dict()  # type: ignore[union-attr]
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: identity(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, dict):
        return {str(k): identity(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [identity(v) for v in value]
    raise TypeError(f"cannot record {describe(value)} in a checkpoint")


def _normalised(obj: object) -> object:
    """As the value reads back from JSON (tuples become lists; floats are exact)."""
    return json.loads(json.dumps(obj, allow_nan=False))


def _diff(saved: dict, here: dict, prefix: str = "") -> list[str]:
    out = []
    for k in sorted(set(saved) | set(here)):
        a, b = saved.get(k, "<absent>"), here.get(k, "<absent>")
        if isinstance(a, dict) and isinstance(b, dict):
            out += _diff(a, b, f"{prefix}{k}.")
        elif a != b:
            sa, sb = (json.dumps(x)[:60] for x in (a, b))
            out.append(f"{prefix}{k} = {sa} in the checkpoint, {sb} here")
    return out


# -- reading ----------------------------------------------------------------------------------
def _name(path: Path) -> str:
    return f"checkpoint {str(path)!r}"


def _line(rec: dict) -> bytes:
    return (json.dumps(with_checksum(rec), allow_nan=False, separators=(",", ":")) + "\n").encode("utf-8")


def _exists(path: Path) -> bool:
    """Whether there is something at ``path``: a folder there, or one that cannot be looked into, is
    a :class:`CheckpointError` (not "no checkpoint")."""
    try:
        st = os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        return False
    except OSError as exc:
        raise CheckpointError(f"{_name(path)} cannot be read: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        what = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise CheckpointError(f"{str(path)!r} is {what}, not a checkpoint file")
    return True


_TERMINAL = ("done", "failed")
#: the fields of each record, and what each must hold
_FIELDS: dict[str, dict[str, str]] = {
    "header": {"format": "text", "package_version": "text", "libraries": "object", "run": "object"},
    "init": {"control": "text", "value": "float", "grid": "grid", "result": "object"},
    "step": {
        "control": "text", "from": "float", "target": "float", "grid": "grid", "results": "objects",
        "events": "events", "state": "index?", "stopped": "bool",
    },
    "done": {},
    "failed": {"error": "text", "message": "text"},
}  # fmt: skip
_EVENT_FIELDS = {"kind": "text", "input": "float", "before": "text", "after": "text", "result": "index"}


def _kind_problem(value: object, kind: str) -> str | None:
    """Why ``value`` is not of ``kind`` (see :data:`_FIELDS`), or None."""
    if kind == "text":
        ok = isinstance(value, str)
    elif kind == "float":
        # the stepper writes its inputs as floats: an integer would print differently
        ok = type(value) is float
    elif kind == "bool":
        ok = isinstance(value, bool)
    elif kind in ("index", "index?"):
        ok = (value is None and kind == "index?") or (type(value) is int and value >= 0)
    elif kind == "object":
        ok = isinstance(value, dict)
    elif kind == "objects":
        ok = isinstance(value, list) and all(isinstance(v, dict) for v in value)
    elif kind == "grid":
        grid = value if isinstance(value, dict) else {}
        ok = set(grid) == {"nodes", "substeps"} and all(type(v) is int for v in grid.values())
    elif kind == "events":
        events = value if isinstance(value, list) else None
        ok = events is not None and all(isinstance(v, dict) for v in events)
        if ok:
            for e in events:  # type: ignore[union-attr]
                if set(e) != set(_EVENT_FIELDS):
                    return f"holds an event with the wrong fields ({key_difference(e, _EVENT_FIELDS)})"
                bad = next(((k, p) for k, t in _EVENT_FIELDS.items() if (p := _kind_problem(e[k], t))), None)
                if bad:
                    return f"event field {bad[0]!r}: {bad[1]}"
    else:  # pragma: no cover - a kind of this table
        raise AssertionError(kind)
    if ok:
        return None
    want = {
        "text": "a text", "float": "a decimal number (e.g. 1.0)", "bool": "true or false",
        "index": "an index (integer >= 0)", "index?": "an index or null", "object": "an object",
        "objects": "a list of objects", "grid": 'an object {"nodes": int, "substeps": int}',
        "events": "a list of events",
    }[kind]  # fmt: skip
    return f"must be {want}, got {json.dumps(value)[:60]}"


def _check_record(rec: dict, where: str, first: bool, last: bool) -> None:
    """The record's fields and their types, and what a step's fields say of each other."""
    kind = rec.get("record")
    if not isinstance(kind, str) or kind not in _FIELDS:
        raise CheckpointError(f"{where}: not a checkpoint record (record = {json.dumps(kind)[:40]})")
    if (kind == "header") != first:
        raise CheckpointError(
            f"{where}: " + ("the first line must be the header" if first else "a second header")
        )
    if kind in _TERMINAL and not last:
        raise CheckpointError(f"{where}: a {kind!r} record before the last line")
    want = _FIELDS[kind]
    if set(rec) != {"record", *want}:
        what = key_difference(rec, {"record", *want})
        raise CheckpointError(f"{where}: a {kind} record with the wrong fields ({what})")
    for key, t in want.items():
        problem = _kind_problem(rec[key], t)
        if problem:
            raise CheckpointError(f"{where}: {kind} field {key!r} {problem}")
    if kind != "step":
        return
    n = len(rec["results"])
    # a step that moved ends at its last equilibrium; one that did not (from = target) has none
    if (rec["state"] is None) != (n == 0) or (n and rec["state"] != n - 1):
        raise CheckpointError(
            f"{where}: the step's state must be its last result (index {n - 1 if n else None}), "
            f"got {rec['state']}"
        )
    idx = [e["result"] for e in rec["events"]]
    if any(i >= n for i in idx) or idx != sorted(set(idx)):
        raise CheckpointError(
            f"{where}: the events must point at {n} result(s) of the step, each at its own, in order; "
            f"they point at {idx}"
        )
    stops = [k for k, e in enumerate(rec["events"]) if e["kind"] == "max_force"]
    # the path stops at the located slip of B in force control: its last event and equilibrium
    stop_ok = stops == ([len(idx) - 1] if rec["stopped"] else []) and (not stops or idx[-1] == n - 1)
    if not stop_ok:
        raise CheckpointError(
            f"{where}: a step stopped (stopped = {json.dumps(rec['stopped'])}) must end with its one "
            f"'max_force' event at its last result, and only then; its events are "
            f"{[e['kind'] for e in rec['events']]}"
        )


def _read(path: Path) -> tuple[list[dict], list[int], int]:
    """The complete records of a checkpoint (checksums checked and removed; record ``k`` is on line
    ``k + 1``), the byte offset of each line, and the bytes the complete lines take (a torn last
    line, cut off by a stop in the middle of its write, is not counted)."""
    where = _name(path)
    try:
        values, offsets, end, _torn = read_jsonl_lines(path, "checkpoint")
    except DataFileError as exc:
        raise CheckpointError(str(exc)) from None
    head = values[0] if values else None
    if not isinstance(head, dict) or head.get("record") != "header":
        raise CheckpointError(f"{str(path)!r} is not an elastica_nlp checkpoint (no header line)")
    if head.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(
            f"{where} has format {head.get('format')!r}, expected {CHECKPOINT_FORMAT!r}: it cannot be "
            "resumed; start the run afresh"
        )
    records = []
    for i, value in enumerate(values, start=1):
        line = f"{where}, line {i}"
        try:
            rec = check_checksum(value, line)
        except DataFileError as exc:
            raise CheckpointError(str(exc)) from None
        _check_record(rec, line, i == 1, i == len(values))
        records.append(rec)
    return records, offsets, end


def checkpoint_info(path: str | os.PathLike) -> dict | None:
    """What a checkpoint file holds: ``{"operations": n, "complete": bool, "failed": bool, "run":
    {...}, "format": ...}``, or None if there is no such file. Raises :class:`CheckpointError` for
    a file that is no readable, undamaged checkpoint (or a folder where the file should be)."""
    path = Path(path)
    if not _exists(path):
        return None
    records, _, _ = _read(path)
    return {
        "operations": sum(r["record"] in ("init", "step") for r in records),
        "complete": records[-1]["record"] == "done",
        "failed": records[-1]["record"] == "failed",
        "run": records[0].get("run"),
        "format": records[0].get("format"),
    }


class Journal:
    """The operations of one run, appended to a checkpoint file as they complete.

    Parameters
    ----------
    path : path-like
        The checkpoint file (JSON Lines).
    run : dict
        JSON-ready identity of the run (driver and arguments); written in the header and, on
        resume, compared with the header found.
    resume : bool
        Continue the file at ``path`` if it exists (replaying its operations); else start afresh,
        replacing any file there when the first operation is recorded.

    Notes
    -----
    The journal holds the lock of the file's folder from its creation to :meth:`close`
    (:class:`~elastica_nlp.files.folder_lock.FolderInUseError` if another run holds it). It writes
    nothing before the first new record: a run refused on its arguments or on the file changes
    nothing on disk.
    """

    def __init__(self, path: str | os.PathLike, run: dict, *, resume: bool) -> None:
        self.path = Path(check_file_path("checkpoint", path))
        self.run = _normalised(run)
        self._ops: list[dict] = []
        self._lines: list[int] = []
        self._pos = 0
        self._done = False
        self._failed = False
        self._fd: int | None = None
        #: None: the header is still to be written (a fresh run); else where new records go
        self._append_at: int | None = None
        self._appended = False
        self._stack = contextlib.ExitStack()
        try:
            self._stack.enter_context(folder_lock(self.path.parent, "checkpoint folder"))
            there = _exists(self.path)  # a folder there, or one that cannot be read, is refused here
            if resume and there:
                records, offsets, end = _read(self.path)
                self._check_header(records[0])
                last = records[-1]["record"]
                self._done, self._failed = last == "done", last == "failed"
                for line, rec in enumerate(records, start=1):
                    if rec["record"] in ("init", "step"):
                        self._ops.append(rec)
                        self._lines.append(line)
                # new records follow the last operation: a final done/failed record (or a torn line)
                # is cut off when the first one is written, never before
                self._append_at = offsets[-1] if last in _TERMINAL else end
        except BaseException:
            self._stack.close()
            raise

    @property
    def where(self) -> str:
        """The file, as messages name it."""
        return _name(self.path)

    # -- file ---------------------------------------------------------------------------
    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        self._stack.close()  # releases the folder's lock

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _check_header(self, header: dict) -> None:
        where = f"{self.where}, line 1"
        if header.get("package_version") != __version__:
            raise CheckpointError(
                f"{where}: written by elastica_nlp {header.get('package_version')!r}, this is "
                f"{__version__!r}: a run resumed with another version could differ from an uninterrupted "
                "one; start it afresh"
            )
        try:
            check_libraries(self.where, header.get("libraries"))
        except ValueError as exc:
            raise CheckpointError(str(exc)) from None
        saved = header.get("run")
        if saved != self.run:
            diff = _diff(saved if isinstance(saved, dict) else {}, self.run)  # type: ignore[arg-type]
            raise CheckpointError(
                f"{self.where} belongs to another run: {'; '.join(diff[:4]) or 'header differs'}"
            )

    def _append(self, rec: dict) -> None:
        if self._fd is None:
            if self._append_at is None:  # a fresh run: the header first, atomically
                header = {
                    "record": "header",
                    "format": CHECKPOINT_FORMAT,
                    "package_version": __version__,
                    "libraries": libraries(),
                    "run": self.run,
                }
                atomic_write_text(self.path, _line(header).decode("utf-8"))
                self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
            else:
                self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
                os.ftruncate(self._fd, self._append_at)
        view = memoryview(_line(rec))
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
        os.fsync(self._fd)
        self._appended = True

    # -- operations ---------------------------------------------------------------------
    @property
    def replaying(self) -> bool:
        """True while recorded operations remain to be replayed."""
        return self._pos < len(self._ops)

    def refuse(self, message: str) -> NoReturn:
        """Raise :class:`CheckpointError` for the operation last replayed (its file and line)."""
        line = self._lines[self._pos - 1] if self._pos else 1
        raise CheckpointError(f"{self.where}, line {line}: {' '.join(message.split())}")

    def replay(self, record: str, **expect: object) -> dict | None:
        """The next recorded operation if one remains (checked against ``expect``), else None."""
        if not self.replaying:
            return None
        rec = self._ops[self._pos]
        got = {k: rec.get(k) for k in expect}
        self._pos += 1
        if rec["record"] != record or got != _normalised(expect):
            self.refuse(
                f"does not match this run at operation {self._pos}: recorded {rec['record']} {got}, "
                f"this run asks for {record} {expect}"
            )
        return rec

    def record(self, rec: dict) -> None:
        """Append one finished operation (``rec["record"]`` is "init" or "step")."""
        if self.replaying:
            raise ValueError("a new operation cannot be recorded while recorded ones remain")
        self._append(rec)

    def fail(self, exc: BaseException) -> None:
        """Note that the computation ended with an error (a resume would replay up to it and meet it
        again); nothing is written for a refusal.

        Nothing is written while operations remain to be replayed (the error is a refusal of the
        file, or the recorded failure met again), for a ``ValueError`` before this run wrote
        anything (a bad argument), or when the file already ends with the failure and this run added
        nothing to it.
        """
        if self.replaying:
            return
        if not self._appended and (isinstance(exc, ValueError) or self._failed):
            return
        self._append({"record": "failed", "error": type(exc).__name__, "message": str(exc)[:2000]})
        self._failed = True

    def finish(self) -> None:
        """Mark the run complete (after its driver returned)."""
        if self.replaying:
            raise CheckpointError(
                f"{self.where} holds {len(self._ops) - self._pos} operation(s) more than this run made: "
                "it belongs to another run"
            )
        if self._failed and not self._appended:
            # a failed computation fails again when replayed (it is deterministic)
            raise CheckpointError(
                f"{self.where}, line {len(self._ops) + 2}: the file says the run failed, but its "
                "operations replay to the end of the run: the file was changed"
            )
        if not self._done:
            self._append({"record": "done"})
            self._done = True


def checkpointable(func: Callable[..., R]) -> Callable[..., R]:
    """Give a path driver the keyword arguments ``checkpoint`` (file) and ``resume`` (bool).

    The driver's own arguments, but for its callbacks, form the run's identity in the header.
    The wrapper's ``__signature__`` shows the two keywords (``help()``, IDEs); for static type
    checkers it is ``Callable[..., R]``, since a decorator cannot add keyword-only parameters to
    a typed signature.
    Every :class:`~elastica_nlp.Stepper` the driver creates through ``paths._stepper`` records
    into (and replays from) the checkpoint. Callbacks ``progress`` and ``on_step`` are checked
    to be callable. Checkpoints do not nest: a checkpointed driver that calls another driver
    records the inner driver's operations in its own file.
    """
    sig = inspect.signature(func)

    @functools.wraps(func)
    def wrapper(*args: Any, checkpoint: str | os.PathLike | None = None, resume: bool = False, **kwargs: Any):
        resume = check_bool("resume", resume)
        bound = sig.bind(*args, **kwargs)
        bound.apply_defaults()
        for name in _NOT_IDENTITY:
            if name in bound.arguments:
                check_callable(name, bound.arguments[name])
        if checkpoint is None:
            if resume:
                raise ValueError("resume=True needs checkpoint=FILE, the file of the run to continue")
            return func(*args, **kwargs)
        if _ACTIVE.get() is not None:
            raise ValueError("checkpoints do not nest: this driver already records into one")
        args_id = {k: identity(v) for k, v in bound.arguments.items() if k not in _NOT_IDENTITY}
        run = {"driver": func.__name__, "arguments": args_id}
        with Journal(checkpoint, run, resume=resume) as journal:
            token = _ACTIVE.set(journal)
            try:
                out = func(*args, **kwargs)
            except Exception as exc:
                # A computation that failed fails again on resume (it is deterministic): say so in
                # the file; a refusal (a bad argument, a file that does not fit) writes nothing.
                # A stop (KeyboardInterrupt, kill) leaves the run open to resume.
                journal.fail(exc)
                raise
            finally:
                _ACTIVE.reset(token)
            journal.finish()
        return out

    params = list(sig.parameters.values())
    extra = [
        inspect.Parameter("checkpoint", inspect.Parameter.KEYWORD_ONLY, default=None),
        inspect.Parameter("resume", inspect.Parameter.KEYWORD_ONLY, default=False),
    ]
    wrapper.__signature__ = sig.replace(parameters=params + extra)  # type: ignore[attr-defined]
    wrapper.__doc__ = (func.__doc__ or "") + _CHECKPOINT_DOC
    return wrapper


_CHECKPOINT_DOC = """

    Checkpoint keywords (all path drivers)
    --------------------------------------
    checkpoint : path-like, optional
        Record every finished step in this JSON Lines file (:mod:`elastica_nlp.files.checkpoint`), so
        that a run stopped by kill, Ctrl-C or a crash can be resumed.
    resume : bool
        Continue the run recorded in ``checkpoint`` (if the file exists): the recorded steps are
        replayed from the file, the rest are computed; the result is that of an uninterrupted
        run, bit for bit. The file must belong to the same arguments, be undamaged and consistent
        (:class:`~elastica_nlp.files.checkpoint.CheckpointError`, a ``ValueError``, otherwise; the file is
        then left as it was). While the run goes, it holds the lock of the file's folder: another
        run writing there is refused (:class:`~elastica_nlp.files.folder_lock.FolderInUseError`).
"""
