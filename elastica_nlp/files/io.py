"""Safe result files: atomic writes, CSV and JSON with plain numbers and no NaN.

Every result file (CSV, JSON, PNG) is written through :func:`atomic_write_bytes`: to a
temporary file beside the target, flushed to disk, then renamed over it, so a reader (or a
run killed half-way) sees the old file or the new one, never half of one. The file gets the
permissions any other program of the user would give it: ``0666`` minus the umask (``0644``
under the usual umask ``022``), not the private ``0600`` of :func:`tempfile.mkstemp`.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import secrets
from pathlib import Path

import numpy as np

from .._validate import check_file_path, plain

__all__ = ["atomic_write_bytes", "atomic_write_text", "write_csv", "write_json", "clean", "plain"]


def _create_beside(path: Path) -> tuple[int, Path]:
    """A new, empty temporary file in ``path``'s folder, opened for writing.

    Created with ``os.open(..., 0o666)`` so that the kernel applies the process umask exactly as
    for any ordinary file; ``O_EXCL`` and a random name keep concurrent writers apart.
    """
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    for _ in range(100):
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")
        try:
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"cannot create a temporary file beside {str(path)!r}")


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically: readers see the old file or the new one, never half.

    The folder is created if needed; the file's mode is 0666 minus the umask.
    """
    path = Path(check_file_path("path", path))
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _create_beside(path)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically, as :func:`atomic_write_bytes`."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def clean(obj):
    """JSON-ready copy: non-finite floats as None (JSON null), numpy scalars and arrays as Python
    numbers and lists, recursively."""
    obj = plain(obj)
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [clean(v) for v in obj]
    return obj


def write_json(path: str | os.PathLike, obj) -> Path:
    """Atomic JSON (non-finite numbers written as null)."""
    return atomic_write_text(path, json.dumps(clean(obj), indent=2, allow_nan=False) + "\n")


def _cell(v) -> object:
    """One CSV cell: a number as its shortest round-trip decimal (``repr(float)``, never the
    ``np.float64(...)`` repr of a numpy scalar), non-finite numbers as an empty cell."""
    v = plain(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    return v


def write_csv(path: str | os.PathLike, rows: list[dict], columns: list[str] | None = None) -> Path:
    """Atomic CSV with a header; numbers as plain decimals, non-finite numbers as empty cells."""
    columns = columns or (list(rows[0]) if rows else [])
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: _cell(v) for k, v in r.items()})
    return atomic_write_text(path, buf.getvalue())
