"""What every ``elastica-nlp`` subcommand shares: the program's name, the numerics options, the
``--out`` folder (checked, created and locked before any computation) and JSON printing.

Below :mod:`elastica_nlp.cli.app` and the subcommand modules (``reproduce``, ``sweep``,
``calibrate``), which all import it.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path as FsPath

from ..files.folder_lock import folder_lock
from ..files.io import clean
from ..model.inputs import MAX_NODES, MAX_SUBSTEPS, Discretisation

PROG = "elastica-nlp"


def _out_dir(text: str) -> FsPath:
    """``--out``: a folder name; the empty string is refused (it would mean the current folder)."""
    if text.strip() == "":
        raise argparse.ArgumentTypeError("must name a folder, got '' (write --out . for the current folder)")
    return FsPath(text)


# -- parser ----------------------------------------------------------------------------------
def _add_numerics(p: argparse.ArgumentParser, line: str = "equilibrium") -> None:
    """Add ``--nodes``, ``--substeps``, ``--quiet`` and ``--verbose`` (a line per ``line`` on stderr)."""
    g = p.add_argument_group("numerics and output")
    g.add_argument(
        "--nodes",
        type=int,
        default=None,
        help=f"shooting intervals per rod segment, 2..{MAX_NODES} (default {Discretisation().nodes})",
    )
    g.add_argument(
        "--substeps",
        type=int,
        default=None,
        help=f"RK4 steps per shooting interval, 1..{MAX_SUBSTEPS} (default {Discretisation().substeps})",
    )
    g.add_argument("--quiet", "-q", action="store_true", help="nothing on stderr but errors")
    g.add_argument(
        "--verbose",
        action="store_true",
        help=f"a line per {line} on stderr instead of the progress bar (shown on a terminal only)",
    )


# -- helpers ---------------------------------------------------------------------------------
def _disc(args) -> Discretisation | None:
    kw = {k: getattr(args, k) for k in ("nodes", "substeps") if getattr(args, k) is not None}
    return Discretisation(**kw) if kw else None


#: Folders of the operating system that ``--out`` refuses (with everything inside them), besides the
#: root of a file system: results written there would mix with the system's files (and as root, or
#: on a system without permissions, nothing else stops it).
SYSTEM_FOLDERS = ("/bin", "/boot", "/dev", "/etc", "/lib", "/lib32", "/lib64", "/libx32", "/proc", "/sbin",
                  "/sys", "/usr")  # fmt: skip


def _system_folder(out: FsPath) -> str | None:
    """What ``out`` is if it is the root of a file system or inside a system folder, else None."""
    real = FsPath(os.path.realpath(out))  # symbolic links followed: a link to / is /
    if real == FsPath(real.anchor):
        return "the root of the file system"
    for folder in SYSTEM_FOLDERS:
        if real == FsPath(folder):
            return f"the system folder {folder}"
        if FsPath(folder) in real.parents:
            return f"inside the system folder {folder}"
    return None


def _make_out(out: FsPath) -> None:
    """Create ``--out`` (refusing the root of a file system, a system folder (:data:`SYSTEM_FOLDERS`)
    and a file)."""
    system = _system_folder(out)
    if system is not None:
        raise ValueError(f"--out {str(out)!r} is {system}: give a folder of your own for the results")
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r} is a file, not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"--out {str(out)!r} is not a writable folder: {exc.strerror or exc}") from None


def _probe_out(out: FsPath) -> None:
    try:
        fd, probe = tempfile.mkstemp(prefix=".elastica-nlp-probe-", dir=out)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ValueError(f"--out {str(out)!r} is not a writable folder: {exc.strerror or exc}") from None


def _prepare_out(out: FsPath | None) -> None:
    """Check before any computation that results can be written to ``out`` (create it)."""
    if out is None:
        return
    _make_out(out)
    _probe_out(out)


@contextlib.contextmanager
def _out_folder(out: FsPath | None) -> Iterator[None]:
    """Hold ``--out`` for this run: create it, take its lock (one writer per folder,
    :func:`~elastica_nlp.files.folder_lock.folder_lock`), then check that it is writable, all before any
    computation. A second run into the same folder is refused here, having changed nothing."""
    if out is None:
        yield
        return
    _make_out(out)
    with folder_lock(out, "--out"):
        _probe_out(out)
        yield


def _print_json(obj) -> None:
    print(json.dumps(clean(obj), indent=2, allow_nan=False))
