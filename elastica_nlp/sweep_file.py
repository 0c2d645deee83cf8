"""The file of a sweep: JSON Lines, one line per finished case, written as each case finishes.

Format ``elastica_nlp.sweep/2`` (UTF-8, one JSON object per line)::

    {"record": "header", "format": "elastica_nlp.sweep/2", "package_version": "0.1.0",
     "libraries": {"casadi": ..., "numpy": ..., "scipy": ...},
     "settings": {"run": {"kind": "max-insertion", "dF": 0.1, ...}, "driver_defaults": {...}},
     "cases": [{"channel": {"kind": "circular", "psi_deg": 150.0, "eta": 0.8}, "channel_file": null,
                "mu_wall": 0.5, "mu_clamp": 1.0, "direction": "push"}, ...]}
    {"record": "row", "index": 3, "row": {"index": 3, "psi_deg": 150.0, ..., "dl_max": 0.17395...}}
    ...

The header is written atomically; every row line is written with one ``write`` and flushed to
disk (``fsync``) before the sweep goes on, so after a stop (kill -9, Ctrl-C, a crash, a lost
cluster) the file holds every finished case. Rows are in the order the cases finished (parallel
workers finish in any order); ``index`` is the case's position in ``cases``. A last line cut off
by a stop (no newline) is dropped on resume. Numbers are plain JSON numbers (no NaN: a value that
does not apply is null); floats read back exactly.

On resume the header must match (format, package and library versions, settings); the rows of
the cases still asked for are kept and the file is rewritten atomically with the new header and
those rows in case order, before the remaining cases are computed and appended. A sweep run
again without interruption in one process thus writes the same bytes as one resumed after a stop.
"""

from __future__ import annotations

import json
import os
import weakref
from pathlib import Path

from ._version import __version__
from .checkpoint import check_libraries, libraries
from .io import atomic_write_text, clean

try:  # advisory lock: two sweeps must not append to one file
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

__all__ = ["SWEEP_FORMAT", "SweepFile", "case_key", "read_sweep", "sweep_info"]

SWEEP_FORMAT = "elastica_nlp.sweep/2"

#: the open sweep files of this process
_OPEN: weakref.WeakSet[SweepFile] = weakref.WeakSet()


def _close_in_child() -> None:
    """In a forked child (a worker of a fork-based process pool), drop the copies of the open
    sweep files' descriptors: the lock belongs to the open file, so a worker still holding a copy
    after the sweep's process is killed would keep the file locked against the resume."""
    for f in list(_OPEN):
        if f._fd is not None:
            os.close(f._fd)
            f._fd = None


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_close_in_child)


def _dumps(obj: object) -> str:
    return json.dumps(clean(obj), allow_nan=False, separators=(",", ":"))


def case_key(case: dict) -> str:
    """The identity of a canonical case (its JSON with sorted keys): equal cases, equal keys."""
    return json.dumps(case, sort_keys=True, allow_nan=False)


def read_sweep(path: str | os.PathLike) -> tuple[dict, list[dict]]:
    """The header and the complete row records of the sweep file ``path``.

    Raises
    ------
    ValueError
        Not a sweep file (no header of this format), or a damaged line before the last one.
    """
    path = Path(path)
    where = f"sweep file {str(path)!r}"
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ValueError(f"{where} cannot be read: {exc.strerror or exc}") from None
    end = data.rfind(b"\n") + 1  # after the last newline: a line torn by a stop
    lines = data[:end].split(b"\n")[:-1]
    records = []
    for i, line in enumerate(lines, start=1):
        try:
            rec = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            if i == 1:
                raise ValueError(f"{where} is not an elastica_nlp sweep file (no header line)") from None
            raise ValueError(f"{where} is damaged at line {i}: {exc}") from None
        records.append(rec)
    if not records or not isinstance(records[0], dict) or records[0].get("record") != "header":
        raise ValueError(f"{where} is not an elastica_nlp sweep file (no header line)")
    header = records[0]
    if header.get("format") != SWEEP_FORMAT:
        raise ValueError(
            f"{where} has format {header.get('format')!r}, expected {SWEEP_FORMAT!r}: it cannot be resumed"
        )
    cases = header.get("cases")
    if not isinstance(cases, list):
        raise ValueError(f"{where} is damaged: its header has no list of cases")
    rows = []
    for i, rec in enumerate(records[1:], start=2):
        ok = (
            isinstance(rec, dict)
            and rec.get("record") == "row"
            and isinstance(rec.get("index"), int)
            and 0 <= rec["index"] < len(cases)
            and isinstance(rec.get("row"), dict)
        )
        if not ok:
            raise ValueError(f"{where} is damaged at line {i}: not a row of one of its {len(cases)} cases")
        rows.append(rec)
    return header, rows


def sweep_info(path: str | os.PathLike) -> dict | None:
    """``{"cases": n, "rows": k, "complete": bool}`` of the sweep file ``path``, or None if there is
    no readable sweep file there (e.g. to refuse replacing an unfinished sweep without resume)."""
    if not Path(path).is_file():
        return None
    try:
        header, rows = read_sweep(path)
    except ValueError:
        return None
    n = len(header["cases"])
    k = len({r["index"] for r in rows})
    return {"cases": n, "rows": k, "complete": k == n}


class SweepFile:
    """The open sweep file of a running sweep (locked; rows appended as they finish).

    Parameters
    ----------
    path : path-like
        The JSON Lines file.
    settings : dict
        What, beyond the cases, fixes the rows' numbers (the run and the driver's defaults).
    cases : list of dict
        The canonical cases, in order.
    resume : bool
        Keep the rows of these cases found in ``path`` (same format, versions and settings);
        else start afresh, replacing any file there.

    Attributes
    ----------
    kept : dict
        Case index -> row found on disk (resume), already in the rewritten file.
    """

    def __init__(self, path: str | os.PathLike, settings: dict, cases: list[dict], *, resume: bool) -> None:
        self.path = Path(path)
        self.header = {
            "record": "header",
            "format": SWEEP_FORMAT,
            "package_version": __version__,
            "libraries": libraries(),
            "settings": json.loads(_dumps(settings)),
            "cases": json.loads(_dumps(cases)),
        }
        self.kept: dict[int, dict] = {}
        self._fd: int | None = None
        if resume and self.path.exists():
            self.kept = self._rows_on_disk()
        text = _dumps(self.header) + "\n"
        for i in sorted(self.kept):
            text += _dumps({"record": "row", "index": i, "row": self.kept[i]}) + "\n"
        self._lock_existing()
        try:
            atomic_write_text(self.path, text)
        finally:
            self._release()
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        self._lock(self._fd)
        _OPEN.add(self)

    def _rows_on_disk(self) -> dict[int, dict]:
        where = f"sweep file {str(self.path)!r}"
        header, rows = read_sweep(self.path)
        if header.get("package_version") != __version__:
            raise ValueError(
                f"{where} was written by elastica_nlp {header.get('package_version')!r}, this is "
                f"{__version__!r}: its rows could differ from this version's; start the sweep afresh"
            )
        check_libraries(where, header.get("libraries"))
        if header.get("settings") != self.header["settings"]:
            raise ValueError(
                f"{where} was computed with other settings ({json.dumps(header.get('settings'))[:200]}), "
                f"this sweep has {json.dumps(self.header['settings'])[:200]}; start it afresh"
            )
        by_key = {case_key(c): i for i, c in enumerate(self.header["cases"])}
        kept = {}
        for rec in rows:
            i = by_key.get(case_key(header["cases"][rec["index"]]))
            if i is not None:
                kept[i] = {**rec["row"], "index": i}
        return kept

    # -- locking -----------------------------------------------------------------------------------
    def _lock(self, fd: int) -> None:
        if fcntl is None:
            return
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            if fd == self._fd:
                self._fd = None
            raise ValueError(
                f"sweep file {str(self.path)!r} is in use by another sweep (it holds the lock)"
            ) from None

    def _lock_existing(self) -> None:
        """Refuse to replace a file another sweep is appending to."""
        self._probe: int | None = None
        if self.path.exists():
            fd = os.open(self.path, os.O_RDONLY)
            self._lock(fd)
            self._probe = fd

    def _release(self) -> None:
        if self._probe is not None:
            os.close(self._probe)
            self._probe = None

    # -- rows --------------------------------------------------------------------------------------
    def append(self, index: int, row: dict) -> None:
        """Write one finished case's row, in one ``write``, and flush it to disk."""
        if self._fd is None:
            raise ValueError(f"sweep file {str(self.path)!r} is closed")
        data = (_dumps({"record": "row", "index": index, "row": row}) + "\n").encode("utf-8")
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
        os.fsync(self._fd)

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # also releases the lock
            self._fd = None

    def __enter__(self) -> SweepFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
