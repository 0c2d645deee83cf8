"""Checkpoints: long runs that survive a stop (kill -9, Ctrl-C, a crash) and resume bit for bit.

A path driver (:func:`~elastica_nlp.load_unload`, :func:`~elastica_nlp.max_insertion`,
:func:`~elastica_nlp.displacement_history`, :func:`~elastica_nlp.sinusoid`) given
``checkpoint=FILE`` records every operation of its stepper as it completes: the start
(``init``) and each step to a new input value, with the verified equilibria of the step, the
transitions located in it and the stepper's grid after it. With ``resume=True`` the driver runs
again from the start, and every operation already in the file is *replayed* from it instead of
being solved: the driver takes the same decisions on the same numbers, so the resumed result is
the uninterrupted one, bit for bit. Operations past the end of the file are solved and appended.

The file is JSON Lines (one JSON object per line, UTF-8), format ``elastica_nlp.checkpoint/1``::

    {"record": "header", "format": "elastica_nlp.checkpoint/1", "package_version": "0.1.0",
     "libraries": {"casadi": "3.8.2", "numpy": "2.3.5", "scipy": "1.16.3"},
     "run": {"driver": "load_unload", "arguments": {"channel": {...}, "direction": "push", ...}}}
    {"record": "init", "control": "force", "value": 0.0, "grid": {"nodes": 32, "substeps": 4},
     "result": STATE}
    {"record": "step", "control": "force", "from": 0.0, "target": 0.1, "grid": {...},
     "results": [STATE, ...], "events": [{"kind": "contact_outer", "input": 0.083, "before": "...",
     "after": "...", "result": 0}, ...], "state": 1, "stopped": false}
    ...
    {"record": "done"}        (or {"record": "failed", "error": ..., "message": ...})

A run that ends with an error (no verified equilibrium, a bad input found late) records
``failed``: it is finished, and a resume would only replay its steps and meet the same error.
``STATE`` is a state of :mod:`elastica_nlp.state` (the primal-dual solution and what it belongs
to); ``"result"`` in an event and ``"state"`` index the step's ``results`` (``state`` null: the
step did not move). The path so far is the results of all records in order; the stepper state
is the last one. A record is written with one ``write`` and flushed to disk (``fsync``) before
the run goes on, so after a stop the file holds every finished operation; a last line cut off
by the stop is recognised (no newline) and dropped on resume. The header is written atomically.

On resume the header must match the run (format, package and library versions, and every argument that
determines the numbers: channel, friction, direction, increments, grid, options, input
history...); otherwise a ``ValueError`` names what differs. Every replayed state is checked and
verified again on load (:func:`elastica_nlp.state.result_from_state`).
"""

from __future__ import annotations

import functools
import inspect
import json
import os
from collections.abc import Callable
from contextvars import ContextVar
from dataclasses import fields, is_dataclass
from enum import Enum
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from ._validate import check_bool, check_callable, check_file_path, describe
from ._version import __version__
from .io import atomic_write_text

try:  # advisory lock: two runs must not append to one checkpoint
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

__all__ = ["CHECKPOINT_FORMAT", "Journal", "checkpointable", "active_journal", "checkpoint_info"]

CHECKPOINT_FORMAT = "elastica_nlp.checkpoint/1"
#: arguments of a driver that do not change its numbers (left out of the run's identity)
_NOT_IDENTITY = ("progress", "on_step")

R = TypeVar("R")
_ACTIVE: ContextVar[Journal | None] = ContextVar("elastica_nlp_journal", default=None)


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
    """A JSON-ready value that identifies ``value`` for a checkpoint's header."""
    from .channels import Channel
    from .stepper import StepperState

    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, (int, float, np.integer, np.floating, np.bool_)):
        return value.item() if isinstance(value, np.generic) else value
    if isinstance(value, StepperState):
        return value.to_dict()
    if isinstance(value, Channel):
        return value.identity()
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


def _read_lines(path: Path) -> tuple[list[dict], int]:
    """The complete records of a checkpoint and the byte length they take (a torn last line,
    cut off by a stop in the middle of its write, is not counted)."""
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1  # everything after the last newline is a torn record
    records = []
    for i, line in enumerate(data[:end].split(b"\n")[:-1], start=1):
        try:
            rec = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            rec, why = None, str(exc)
        else:
            why = "not a checkpoint record"
        if not isinstance(rec, dict) or "record" not in rec or (i == 1) != (rec["record"] == "header"):
            if i == 1:
                raise ValueError(f"{str(path)!r} is not an elastica_nlp checkpoint (no header line)")
            raise ValueError(f"checkpoint {str(path)!r} is damaged at line {i}: {why}")
        records.append(rec)
    if not records:
        raise ValueError(f"{str(path)!r} is not an elastica_nlp checkpoint (no header line)")
    return records, end


def checkpoint_info(path: str | os.PathLike) -> dict | None:
    """What a checkpoint file holds: ``{"operations": n, "complete": bool, "run": {...}}``, or
    None if there is no such file. Raises ``ValueError`` for a file that is no checkpoint."""
    path = Path(path)
    if not path.exists():
        return None
    records, _ = _read_lines(path)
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
        replacing any file there.
    """

    def __init__(self, path: str | os.PathLike, run: dict, *, resume: bool) -> None:
        self.path = Path(check_file_path("checkpoint", path))
        self.run = _normalised(run)
        self._ops: list[dict] = []
        self._pos = 0
        self._done = False
        self._fd: int | None = None
        if resume and self.path.exists():
            records, end = _read_lines(self.path)
            self._check_header(records[0])
            self._done = records[-1]["record"] == "done"
            self._ops = [r for r in records[1:] if r["record"] in ("init", "step")]
            self._open()
            os.ftruncate(self._fd, end)  # type: ignore[arg-type]
        else:
            header = {
                "record": "header",
                "format": CHECKPOINT_FORMAT,
                "package_version": __version__,
                "libraries": libraries(),
                "run": self.run,
            }
            atomic_write_text(self.path, json.dumps(header, allow_nan=False) + "\n")
            self._open()

    # -- file ---------------------------------------------------------------------------
    def _open(self) -> None:
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        if fcntl is not None:
            try:
                fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(self._fd)
                self._fd = None
                raise ValueError(
                    f"checkpoint {str(self.path)!r} is in use by another run (it holds the lock)"
                ) from None

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # also releases the lock
            self._fd = None

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _check_header(self, header: dict) -> None:
        where = f"checkpoint {str(self.path)!r}"
        if header.get("format") != CHECKPOINT_FORMAT:
            raise ValueError(f"{where} has format {header.get('format')!r}, expected {CHECKPOINT_FORMAT!r}")
        if header.get("package_version") != __version__:
            raise ValueError(
                f"{where} was written by elastica_nlp {header.get('package_version')!r}, this is "
                f"{__version__!r}: a run resumed with another version could differ from an uninterrupted "
                "one; start it afresh"
            )
        check_libraries(where, header.get("libraries"))
        saved = header.get("run")
        if saved != self.run:
            diff = _diff(saved if isinstance(saved, dict) else {}, self.run)  # type: ignore[arg-type]
            raise ValueError(f"{where} belongs to another run: {'; '.join(diff[:4]) or 'header differs'}")

    def _append(self, rec: dict) -> None:
        if self._fd is None:
            raise ValueError(f"checkpoint {str(self.path)!r} is closed")
        data = (json.dumps(rec, allow_nan=False, separators=(",", ":")) + "\n").encode("utf-8")
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
        os.fsync(self._fd)

    # -- operations ---------------------------------------------------------------------
    @property
    def replaying(self) -> bool:
        """True while recorded operations remain to be replayed."""
        return self._pos < len(self._ops)

    def replay(self, record: str, **expect: object) -> dict | None:
        """The next recorded operation if one remains (checked against ``expect``), else None."""
        if not self.replaying:
            return None
        rec = self._ops[self._pos]
        got = {k: rec.get(k) for k in expect}
        if rec["record"] != record or got != _normalised(expect):
            raise ValueError(
                f"checkpoint {str(self.path)!r} does not match this run at operation {self._pos + 1}: "
                f"recorded {rec['record']} {got}, this run asks for {record} {expect}"
            )
        self._pos += 1
        return rec

    def record(self, rec: dict) -> None:
        """Append one finished operation (``rec["record"]`` is "init" or "step")."""
        if self.replaying:
            raise ValueError("a new operation cannot be recorded while recorded ones remain")
        self._append(rec)

    def fail(self, exc: BaseException) -> None:
        """Note that the run ended with an error (a resume would replay up to it and meet it again)."""
        if not self.replaying:
            self._append({"record": "failed", "error": type(exc).__name__, "message": str(exc)[:2000]})

    def finish(self) -> None:
        """Mark the run complete (after its driver returned)."""
        if self.replaying:
            raise ValueError(
                f"checkpoint {str(self.path)!r} holds {len(self._ops) - self._pos} operation(s) more than "
                "this run made: it belongs to another run"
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
                # the file. A stop (KeyboardInterrupt, kill) leaves the run open to resume.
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
        Record every finished step in this JSON Lines file (:mod:`elastica_nlp.checkpoint`), so
        that a run stopped by kill, Ctrl-C or a crash can be resumed.
    resume : bool
        Continue the run recorded in ``checkpoint`` (if the file exists): the recorded steps are
        replayed from the file, the rest are computed; the result is that of an uninterrupted
        run, bit for bit. The file must belong to the same arguments (``ValueError`` otherwise).
"""
