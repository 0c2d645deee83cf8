"""Run the command line in a real process and stop it from outside (kill -9, Ctrl-C): the
tests of checkpoints, sweep files and the reproduce journal share these."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable


def cli(*argv: str) -> list[str]:
    """``elastica-nlp ARGV`` as a command for this interpreter."""
    return [sys.executable, "-m", "elastica_nlp.cli", *argv]


def run_and_stop(
    cmd: list[str], ready: Callable[[], bool], sig: int, timeout: float = 300.0
) -> tuple[int, str]:
    """Start ``cmd``, wait until ``ready()`` (a file the run writes has enough in it), send ``sig``;
    (exit status, stderr). Fails if the run ends first or nothing is ready within ``timeout``."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    t0 = time.monotonic()
    try:
        while not ready():
            if proc.poll() is not None:
                raise AssertionError(f"the run ended before it could be stopped: {proc.communicate()}")
            if time.monotonic() - t0 > timeout:
                raise AssertionError(f"nothing to stop at after {timeout:g} s")
            time.sleep(0.02)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, err.decode()


def lines_in(path, n: int) -> Callable[[], bool]:
    """``ready`` for :func:`run_and_stop`: ``path`` exists and holds at least ``n`` complete lines."""
    return lambda: path.exists() and path.read_bytes().count(b"\n") >= n


def children(pid: int) -> list[int]:
    """The process ids whose parent is ``pid`` (from /proc: Linux)."""
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    stat = fh.read()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d))
    return out


def alive(pid: int) -> bool:
    """Whether process ``pid`` is running (a zombie, dead but not yet reaped, is not)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def open_files(pid: int) -> list[str]:
    """What the descriptors of process ``pid`` refer to (files and folders by path)."""
    out = []
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            out.append(os.readlink(f"/proc/{pid}/fd/{fd}"))
        except OSError:
            continue
    return out


def stop_run(
    cmd: list[str],
    ready: Callable[[], bool],
    sig: int,
    *,
    group: bool = False,
    timeout: float = 300.0,
    at_signal: Callable[[subprocess.Popen], None] | None = None,
) -> tuple[int, str, float]:
    """As :func:`run_and_stop`, in a new session; with ``group`` the signal goes to the whole process
    group (as a terminal's Ctrl-C does), and ``at_signal(proc)`` is called just before it is sent.
    (exit status, stderr, seconds from the signal to the end of the run)."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, start_new_session=True
    )
    t0 = time.monotonic()
    try:
        while not ready():
            if proc.poll() is not None:
                raise AssertionError(f"the run ended before it could be stopped: {proc.communicate()}")
            if time.monotonic() - t0 > timeout:
                raise AssertionError(f"nothing to stop at after {timeout:g} s")
            time.sleep(0.02)
        if at_signal is not None:
            at_signal(proc)
        t_signal = time.monotonic()
        if group:
            os.killpg(proc.pid, sig)
        else:
            proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
        stopped = time.monotonic() - t_signal
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, err.decode(), stopped
