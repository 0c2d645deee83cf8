"""Ctrl-C inside deferred_interrupts is held until the next check point; a second one is not."""

from __future__ import annotations

import os
import signal
import time

import pytest

from elastica_nlp import CircularChannel, Friction
from elastica_nlp.drivers.paths import load_unload
from elastica_nlp.runtime.interrupt import check_interrupt, deferred_interrupts, deferring
from elastica_nlp.runtime.progress import progress_bar


def _ctrl_c() -> None:
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(0.05)  # the handler runs in the main thread at the next bytecode


def test_first_ctrl_c_waits_for_the_check_point():
    reached = []
    with pytest.raises(KeyboardInterrupt), deferred_interrupts():
        assert deferring()
        _ctrl_c()
        reached.append("after the signal")  # not interrupted here
        check_interrupt()
        reached.append("after the check")  # but here
    assert reached == ["after the signal"]
    assert not deferring() and signal.getsignal(signal.SIGINT) is signal.default_int_handler
    check_interrupt()  # nothing pending any more


def test_second_ctrl_c_raises_at_once():
    reached = []
    with pytest.raises(KeyboardInterrupt), deferred_interrupts():
        _ctrl_c()
        reached.append(1)
        _ctrl_c()
        reached.append(2)
    assert reached == [1]


def test_pending_ctrl_c_is_raised_on_leaving_the_block():
    with pytest.raises(KeyboardInterrupt), deferred_interrupts():
        _ctrl_c()


def test_a_cycle_stops_at_the_first_step_after_the_signal():
    """The stepper checks after every operation: the cycle stops at the first step after Ctrl-C,
    and the solver in the step that was running never saw it (it finished normally)."""
    calls = []

    def on_line(msg: str) -> None:
        calls.append(msg)
        if len(calls) == 5:
            _ctrl_c()

    with pytest.raises(KeyboardInterrupt), deferred_interrupts():
        load_unload(CircularChannel.from_degrees(150, 0.8), Friction(0.5, 1.0), dF=0.5, progress=on_line)
    assert 5 <= len(calls) <= 7


def test_progress_is_a_check_point():
    with pytest.raises(KeyboardInterrupt), deferred_interrupts():
        with progress_bar("job", total=3, mode="quiet") as progress:
            _ctrl_c()
            progress.advance()
