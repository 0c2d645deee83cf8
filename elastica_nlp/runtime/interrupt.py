"""Ctrl-C between steps: a stop that never lands inside the solver or the verification.

CasADi calls back into Python during a solve and during the verification's integrations. A
KeyboardInterrupt raised inside such a callback is not always passed on: seen in practice, it
was swallowed by a SUNDIALS right-hand side ("rhs failed: KeyboardInterrupt", the run went on and
exited 0) or came out of ``DM.__array__`` as a ``SystemError``. Inside :func:`deferred_interrupts`
the first Ctrl-C is only noted; :func:`check_interrupt`, called by the stepper after every
finished operation (after its checkpoint line is written) and by
:class:`~elastica_nlp.runtime.progress.Progress`
on every report, raises it there, where Python code alone is running. A second Ctrl-C raises at
once (for a user who does not want to wait for the step to finish).

The command line runs every command inside :func:`deferred_interrupts`; in a script, use it the
same way::

    from elastica_nlp.runtime.interrupt import deferred_interrupts
    with deferred_interrupts():
        path = sinusoid(channel, friction, amplitude=0.3, checkpoint="sin.jsonl")
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["check_interrupt", "deferred_interrupts", "deferring", "terminate_as_interrupt", "terminated"]

_pending = threading.Event()
_active = threading.Event()
_terminated = threading.Event()


def _note(signum, frame) -> None:
    if _pending.is_set():  # the second Ctrl-C: stop now
        raise KeyboardInterrupt
    _pending.set()


@contextmanager
def deferred_interrupts() -> Iterator[None]:
    """Within the block a Ctrl-C is raised at the next :func:`check_interrupt`, a second one at once.

    Outside the main thread (where Python has no signal handlers), or when SIGINT is not handled
    by Python's default handler (ignored, or a handler of the caller's), nothing changes.
    A Ctrl-C noted but not yet raised when the block ends is raised on leaving it.
    """
    if (
        threading.current_thread() is not threading.main_thread()
        or _active.is_set()
        or signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        yield
        return
    _pending.clear()
    _active.set()
    previous = signal.signal(signal.SIGINT, _note)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        _active.clear()
    check_interrupt()


def check_interrupt() -> None:
    """Raise KeyboardInterrupt if a Ctrl-C was noted by :func:`deferred_interrupts` (and forget it)."""
    if _pending.is_set():
        _pending.clear()
        raise KeyboardInterrupt


def deferring() -> bool:
    """Whether a Ctrl-C is being deferred now (inside :func:`deferred_interrupts`, in its thread)."""
    return _active.is_set() and signal.getsignal(signal.SIGINT) is _note


@contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """Within the block SIGTERM (``kill PID``, a batch system's stop) stops the program as Ctrl-C
    does: through the SIGINT handler in force, so inside :func:`deferred_interrupts` it is raised
    at the next :func:`check_interrupt` as a ``KeyboardInterrupt``; :func:`terminated` then says
    that it was SIGTERM. A program that stops this way can leave its files in order and say how to
    continue, where the default action of SIGTERM ends it at once.

    Outside the main thread, or when SIGTERM already has a handler other than the default, nothing
    changes.
    """
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
    ):
        yield
        return

    def on_term(signum, frame) -> None:
        _terminated.set()
        handler = signal.getsignal(signal.SIGINT)
        if callable(handler):
            handler(signal.SIGINT, frame)
        else:  # SIGINT ignored (a background job): SIGTERM still stops
            raise KeyboardInterrupt

    _terminated.clear()
    previous = signal.signal(signal.SIGTERM, on_term)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def terminated() -> bool:
    """Whether the last stop inside :func:`terminate_as_interrupt` came from SIGTERM (not Ctrl-C)."""
    return _terminated.is_set()
