"""Local worker processes that die with their parent and leave Ctrl-C to it.

A process pool's workers outlived a killed ``reproduce`` (kill -9, SIGTERM): orphaned, blocked on a
pipe of the pool that nobody would write to again, holding copies of the parent's descriptors.
The workers of :func:`process_pool`:

- ask the kernel to kill them when their parent dies (``prctl(PR_SET_PDEATHSIG, SIGKILL)`` on
  Linux, through ``ctypes``), and check once that the parent has not died already; elsewhere,
  and as a second line, a watchdog thread exits the worker when its parent changes;
- ignore SIGINT: a Ctrl-C at a terminal reaches every process of the foreground group, and the
  parent decides what to do about it (it stops the pool with :func:`stop_pool`); a worker hit
  by it in the middle of a CasADi call could otherwise report a spurious failure of its job;
- are forked (on Linux) when the first job is submitted, so a file the parent opens afterwards
  (the ``reproduce`` journal) is never inherited; the lock of a results folder is dropped in
  forked children by :mod:`elastica_nlp.files.folder_lock`.

:func:`stop_pool` cancels the jobs not started and kills the running workers at once, so that
a stop does not wait for the jobs in progress (their results would be thrown away anyway).
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor

__all__ = ["process_pool", "stop_pool", "worker_pids"]

_PR_SET_PDEATHSIG = 1


def _die_with_parent(parent: int) -> None:
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent:  # the parent died before the kernel was told to watch it
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="elastica_nlp-parent-watch", daemon=True).start()


def _init_worker(parent: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent(parent)


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes set up as the module's docstring says."""
    ctx = multiprocessing.get_context("fork") if sys.platform.startswith("linux") else None
    return ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_init_worker, initargs=(os.getpid(),)
    )


def worker_pids(pool: ProcessPoolExecutor) -> list[int]:
    """The process ids of the pool's workers now running."""
    procs = getattr(pool, "_processes", None) or {}
    return [p.pid for p in list(procs.values()) if p.pid is not None]


def stop_pool(pool: ProcessPoolExecutor, *, kill: bool) -> None:
    """Shut the pool down: with ``kill``, cancel what has not started and kill the workers now
    (SIGKILL); otherwise wait for them to finish (after the last job, nothing is running)."""
    if kill:
        # ProcessPoolExecutor has no public way to stop a running job: its processes are in
        # ``_processes`` (a stable attribute since Python 3.2)
        procs = list((getattr(pool, "_processes", None) or {}).values())
        for p in procs:
            with contextlib.suppress(OSError, ValueError, AttributeError):
                p.kill()
        for p in procs:
            with contextlib.suppress(OSError, ValueError, AttributeError):
                p.join(5.0)
    pool.shutdown(wait=True, cancel_futures=True)
