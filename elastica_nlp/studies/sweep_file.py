"""The file of a sweep: JSON Lines, one line per finished case, written as each case finishes.

Format ``elastica_nlp.sweep/3`` (UTF-8, one JSON object per line); every line carries
``"checksum": "sha256:<hex>"``, the SHA-256 of the line's canonical JSON without that field
(:func:`elastica_nlp.files.datafile.with_checksum`)::

    {"record": "header", "format": "elastica_nlp.sweep/3", "package_version": "0.1.0",
     "libraries": {"casadi": ..., "numpy": ..., "scipy": ...},
     "settings": {"run": {"kind": "max-insertion", "dF": 0.1, ...}, "driver_defaults": {...}},
     "cases": [{"channel": {"kind": "circular", "psi_deg": 150.0, "eta": 0.8}, "channel_file": null,
                "mu_wall": 0.5, "mu_clamp": 1.0, "direction": "push"}, ...], "checksum": ...}
    {"record": "row", "index": 3, "row": {"index": 3, "psi_deg": 150.0, ..., "dl_max": 0.17395...},
     "checksum": ...}
    ...

The header is written atomically; every row line is written with one ``write`` and flushed to
disk (``fsync``) before the sweep goes on, so after a stop (kill -9, Ctrl-C, a crash, a lost
cluster) the file holds every finished case. Rows are in the order the cases finished (parallel
workers finish in any order); ``index`` is the case's position in ``cases``. A last line cut off
by a stop (no newline) is dropped on resume. Numbers are plain JSON numbers (no NaN: a value that
does not apply is null); floats read back exactly. While the file is open its writer holds the
lock of its folder (:func:`elastica_nlp.files.folder_lock.folder_lock`): a second sweep writing there is
refused.

On resume, before anything is computed, every line must parse strictly
(:func:`elastica_nlp.files.datafile.read_jsonl`) and carry its right checksum, the header must match
(format, package and library versions, settings), every row must be a row of one of the header's
cases, each case at most once, and every row that is kept must pass the sweep's own check of a row
against its case (:func:`elastica_nlp.studies.sweep.row_problem`: the case's fields, the types and ranges
of the results); a bad line is a one-line ``ValueError`` naming the file and the line, and the
file is left as it was. Then the rows of the cases still asked for are kept and the file is
rewritten atomically with the new header and those rows in case order, before the remaining cases
are computed and appended. A sweep run again without interruption in one process thus writes the
same bytes as one resumed after a stop.
"""

from __future__ import annotations

import contextlib
import json
import os
import stat
import weakref
from collections.abc import Callable
from pathlib import Path

from .._version import __version__
from ..files.checkpoint import check_libraries, libraries
from ..files.datafile import DataFileError, check_checksum, key_difference, read_jsonl, with_checksum
from ..files.folder_lock import folder_lock
from ..files.io import atomic_write_text, clean

__all__ = ["SWEEP_FORMAT", "SweepFile", "SweepFileError", "case_key", "read_sweep", "sweep_info"]

SWEEP_FORMAT = "elastica_nlp.sweep/3"

#: the open sweep files of this process
_OPEN: weakref.WeakSet[SweepFile] = weakref.WeakSet()


class SweepFileError(DataFileError):
    """A sweep file that cannot be resumed: the message (one line) names the file, the line and what
    is wrong. Raised before anything is written or computed."""

    def __init__(self, message: str) -> None:
        # one line, whatever the file put into the message
        super().__init__(" ".join(str(message).splitlines()))


def _close_in_child() -> None:
    """In a forked child (a worker of a fork-based process pool), drop the copies of the open
    sweep files' descriptors: only the sweep's own process writes its file."""
    for f in list(_OPEN):
        if f._fd is not None:
            os.close(f._fd)
            f._fd = None


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_close_in_child)


def _dumps(obj: object) -> str:
    return json.dumps(with_checksum(clean(obj)), allow_nan=False, separators=(",", ":"))


def case_key(case: dict) -> str:
    """The identity of a canonical case (its JSON with sorted keys): equal cases, equal keys."""
    return json.dumps(case, sort_keys=True, allow_nan=False)


_HEADER = {"format", "package_version", "libraries", "settings", "cases"}


def _is_folder(path: Path) -> bool:
    try:
        return stat.S_ISDIR(os.stat(path).st_mode)
    except OSError:
        return False


def _unsealed(record: object, where: str) -> dict:
    try:
        return check_checksum(record, where)
    except DataFileError as exc:
        raise SweepFileError(str(exc)) from None


def read_sweep(path: str | os.PathLike) -> tuple[dict, list[dict]]:
    """The header and the complete row records of the sweep file ``path`` (checksums checked and
    removed), with the line number of each row record under ``"line"``.

    Raises
    ------
    SweepFileError
        Not a sweep file (no header of this format), a damaged line, a line changed since it was
        written (its checksum), a row of no case of the header or a second row of a case.
    """
    path = Path(path)
    where = f"sweep file {str(path)!r}"
    if _is_folder(path):
        raise SweepFileError(f"{str(path)!r} is a folder, not a sweep file")
    try:
        values, _, _ = read_jsonl(path, "sweep file")
    except DataFileError as exc:
        raise SweepFileError(str(exc)) from None
    head = values[0] if values else None
    if not isinstance(head, dict) or head.get("record") != "header":
        raise SweepFileError(f"{where} is not an elastica_nlp sweep file (no header line)")
    if head.get("format") != SWEEP_FORMAT:
        raise SweepFileError(
            f"{where} has format {head.get('format')!r}, expected {SWEEP_FORMAT!r}: it cannot be resumed"
        )
    header = _unsealed(head, f"{where}, line 1")
    if set(header) != {"record", *_HEADER}:
        raise SweepFileError(
            f"{where}, line 1: a header with the wrong fields ({key_difference(header, _HEADER)})"
        )
    cases = header["cases"]
    if not isinstance(cases, list) or not all(isinstance(c, dict) for c in cases):
        raise SweepFileError(f"{where}, line 1: its cases must be a list of objects")
    rows: list[dict] = []
    seen: dict[int, int] = {}
    for i, value in enumerate(values[1:], start=2):
        line = f"{where}, line {i}"
        rec = _unsealed(value, line)
        if set(rec) != {"record", "index", "row"} or rec["record"] != "row":
            raise SweepFileError(
                f"{line}: not a row record ({{'record': 'row', 'index': ..., 'row': {{...}}}})"
            )
        index = rec["index"]
        if type(index) is not int or not 0 <= index < len(cases):
            raise SweepFileError(
                f"{line}: index {json.dumps(index)[:40]} is not one of its {len(cases)} cases"
            )
        if not isinstance(rec["row"], dict):
            raise SweepFileError(f"{line}: the row must be an object, got {json.dumps(rec['row'])[:40]}")
        if index in seen:
            raise SweepFileError(f"{line}: a second row of case {index} (the first is on line {seen[index]})")
        seen[index] = i
        rows.append({**rec, "line": i})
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
    """The open sweep file of a running sweep (its folder held; rows appended as they finish).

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
    check_row : callable, optional
        ``check_row(row, index)`` is why the row found on disk cannot be the row of case ``index``
        of ``cases``, or None (:func:`elastica_nlp.studies.sweep.row_problem`); every row kept on resume
        must pass it.

    Attributes
    ----------
    kept : dict
        Case index -> row found on disk (resume), already in the rewritten file.

    Raises
    ------
    FolderInUseError
        Another process holds the file's folder.
    SweepFileError
        On resume, a file that is not this sweep's or not sound (nothing is changed on disk).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        settings: dict,
        cases: list[dict],
        *,
        resume: bool,
        check_row: Callable[[dict, int], str | None] | None = None,
    ) -> None:
        self.path = Path(path)
        self.header = {
            "record": "header",
            "format": SWEEP_FORMAT,
            "package_version": __version__,
            "libraries": libraries(),
            "settings": json.loads(json.dumps(clean(settings), allow_nan=False)),
            "cases": json.loads(json.dumps(clean(cases), allow_nan=False)),
        }
        self.kept: dict[int, dict] = {}
        self._fd: int | None = None
        self._stack = contextlib.ExitStack()
        try:
            self._stack.enter_context(folder_lock(self.path.parent, "sweep folder"))
            if _is_folder(self.path):
                raise SweepFileError(f"{str(self.path)!r} is a folder, not a sweep file")
            if resume and self.path.exists():
                self.kept = self._rows_on_disk(check_row)
            text = _dumps(self.header) + "\n"
            for i in sorted(self.kept):
                text += _dumps({"record": "row", "index": i, "row": self.kept[i]}) + "\n"
            atomic_write_text(self.path, text)
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        except BaseException:
            self._stack.close()
            raise
        _OPEN.add(self)

    def _rows_on_disk(self, check_row) -> dict[int, dict]:
        where = f"sweep file {str(self.path)!r}"
        header, rows = read_sweep(self.path)
        if header["package_version"] != __version__:
            raise SweepFileError(
                f"{where} was written by elastica_nlp {header['package_version']!r}, this is "
                f"{__version__!r}: its rows could differ from this version's; start the sweep afresh"
            )
        try:
            check_libraries(where, header["libraries"])
        except ValueError as exc:
            raise SweepFileError(str(exc)) from None
        if header["settings"] != self.header["settings"]:
            raise SweepFileError(
                f"{where} was computed with other settings ({json.dumps(header['settings'])[:200]}), "
                f"this sweep has {json.dumps(self.header['settings'])[:200]}; start it afresh"
            )
        by_key = {case_key(c): i for i, c in enumerate(self.header["cases"])}
        kept = {}
        for rec in rows:
            i = by_key.get(case_key(header["cases"][rec["index"]]))
            if i is None:
                continue  # a case this sweep does not ask for: its row is left out
            row = {**rec["row"], "index": i}
            problem = None if check_row is None else check_row(row, i)
            if problem is None and rec["row"].get("index") != rec["index"]:
                said = json.dumps(rec["row"].get("index"))[:40]
                problem = f"the row says it is case {said}, its record {rec['index']}"
            if problem:
                raise SweepFileError(f"{where}, line {rec['line']}: {' '.join(problem.split())}")
            kept[i] = row
        return kept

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
            os.close(self._fd)
            self._fd = None
        self._stack.close()  # releases the folder's lock

    def __enter__(self) -> SweepFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
