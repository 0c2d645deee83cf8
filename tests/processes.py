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
