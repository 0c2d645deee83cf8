"""One writer per output folder: an advisory lock on the folder itself, taken before anything is written.

Two runs writing into one ``--out`` folder would interleave their files (one run's CSV beside the
other's checkpoint). Every writer of a results folder (the path commands and drivers with a
checkpoint, ``sweep``, ``reproduce``, ``calibrate``) first takes :func:`folder_lock` on the folder;
a second run finds it held and is refused at once with a one-line error, before it has changed
anything.

The lock is ``flock`` on a descriptor of the folder (a directory can be locked on Linux and the
BSDs): it leaves no file behind, it is released when the process ends however it ends (kill -9
included), and it is on the folder's inode, which no writer ever replaces (files inside are
replaced by rename; the folder is not). It is re-entrant within a process: a command that holds
its ``--out`` folder may call a driver that locks the folder of its checkpoint in it. Where
``fcntl`` is missing (not POSIX) there is no lock.
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Iterator
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

__all__ = ["FolderInUseError", "folder_lock"]


class FolderInUseError(ValueError):
    """Another run holds the folder's lock (it is writing there now)."""


_HELD: dict[tuple[int, int], list] = {}  # (st_dev, st_ino) -> [descriptor, depth]
_GUARD = threading.Lock()


def _forget_in_child() -> None:
    """A forked child (a worker process) must not keep the parent's locks alive: flock belongs to
    the open file, which the child shares, so a worker outliving its parent would hold the folder."""
    global _GUARD
    _GUARD = threading.Lock()
    for fd, _ in _HELD.values():
        with contextlib.suppress(OSError):
            os.close(fd)
    _HELD.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_in_child)


@contextlib.contextmanager
def folder_lock(folder: str | os.PathLike, what: str = "results folder") -> Iterator[Path]:
    """Hold the lock of ``folder`` (created if missing) for the ``with`` block.

    Raises
    ------
    FolderInUseError
        Another process holds it: the message names the folder and says what to do.
    """
    path = Path(folder)
    path.mkdir(parents=True, exist_ok=True)
    if fcntl is None:  # pragma: no cover - not POSIX
        yield path
        return
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_CLOEXEC", 0))
    st = os.fstat(fd)
    key = (st.st_dev, st.st_ino)
    with _GUARD:
        held = _HELD.get(key)
        if held is not None:  # this process holds it already: re-enter
            os.close(fd)
            held[1] += 1
        else:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                raise FolderInUseError(
                    f"{what} {str(path)!r} is in use by another run (it holds the folder's lock): "
                    "wait for it to finish, or write into another folder"
                ) from None
            _HELD[key] = [fd, 1]
    try:
        yield path
    finally:
        with _GUARD:
            entry = _HELD[key]
            entry[1] -= 1
            if entry[1] == 0:
                del _HELD[key]
                os.close(entry[0])  # releases the lock
