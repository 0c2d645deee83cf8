"""Progress on stderr (issue 10, item 2): one bar with the current state on a terminal, nothing but
notes off a terminal, a line per equilibrium with --verbose, nothing with --quiet."""

from __future__ import annotations

import io
import os
import pty
import subprocess
import sys

import pytest

from elastica_nlp import CircularChannel, Friction, load_unload
from elastica_nlp.runtime.progress import Progress, as_progress, progress_bar, resolve_mode
from elastica_nlp.studies.sweep import sweep


class Terminal(io.StringIO):
    """A stream that says it is a terminal (and reports no size, as a bare pseudo-terminal)."""

    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize(
    "quiet, verbose, stream, mode",
    [
        (True, True, Terminal(), "quiet"),
        (False, True, io.StringIO(), "log"),
        (False, False, Terminal(), "bar"),
        (False, False, io.StringIO(), "notes"),
    ],
)
def test_mode_from_the_flags_and_the_stream(quiet, verbose, stream, mode):
    assert resolve_mode(quiet=quiet, verbose=verbose, stream=stream) == mode


@pytest.mark.parametrize(
    "mode, shown",
    [("log", ["a driver line", "a note"]), ("notes", ["a note"]), ("quiet", [])],
)
def test_what_each_mode_writes(mode, shown):
    stream = io.StringIO()
    with progress_bar("job", total=2, mode=mode, stream=stream) as p:
        p("a driver line")
        p.advance(state="not a line")
        p.note("a note")
    assert stream.getvalue().splitlines() == shown
    assert p.done == 1


def test_the_bar_shows_count_total_and_state():
    stream = Terminal()
    with progress_bar("sinusoid", total=3, unit="sample", mode="auto", stream=stream) as p:
        assert p.mode == "bar"
        for k in range(3):
            p.advance(state=f"dl_A = +0.{k}000")
        p.note("resumed")
    text = stream.getvalue()
    assert "sinusoid" in text and "3/3" in text and "dl_A = +0.2000" in text and "resumed\n" in text
    assert "\r" in text  # redrawn in place, not a line per step


def test_counting_calls_for_a_force_ramp():
    stream = Terminal()
    fr = Friction(0.5, 1.0)
    with progress_bar("cycle", unit="eq", count_calls=True, mode="bar", stream=stream) as p:
        path = load_unload(CircularChannel.from_degrees(150.0, 0.8), fr, dF=1.0, progress=p)
    assert p.done > 0 and p.done <= len(path.results)  # one per reported equilibrium
    assert "F_A = " in stream.getvalue()


def test_a_plain_callable_is_a_line_log():
    lines: list[str] = []
    p = as_progress(lines.append)
    p("x")
    p.advance(3)
    p.set_total(5)
    p.note("y")
    p.tagged("t")("z")
    assert lines == ["x", "y", "[t] z"]
    assert as_progress(None) is None
    with pytest.raises(TypeError, match="progress must be callable"):
        as_progress("stderr")
    with pytest.raises(ValueError, match="mode must be 'auto' or one of"):
        Progress(mode="loud")


def test_a_sweep_counts_its_cases_on_the_bar():
    stream = Terminal()
    with progress_bar("sweep", mode="bar", unit="case", stream=stream) as p:
        sweep(
            [{"psi_deg": 120.0, "mu_clamp": 0.3}, {"psi_deg": 135.0, "mu_clamp": 0.3}], workers=1, progress=p
        )
    assert p.total == 2 and p.done == 2 and "2/2" in stream.getvalue()


# -- the command line ---------------------------------------------------------------------------------
ARGV = ["sinusoid", "--cycles", "0.25", "--steps-per-quarter", "3"]


def _cli(*argv: str) -> list[str]:
    return [sys.executable, "-m", "elastica_nlp.cli", *argv]


def test_off_a_terminal_stderr_is_empty_and_verbose_gives_the_lines():
    quiet = subprocess.run(_cli(*ARGV), capture_output=True, text=True)
    assert quiet.returncode == 0 and quiet.stderr == ""
    verbose = subprocess.run(_cli(*ARGV, "--verbose"), capture_output=True, text=True)
    assert verbose.returncode == 0
    lines = verbose.stderr.splitlines()
    assert lines and all(line.startswith("[") and "dl_A =" in line for line in lines), verbose.stderr
    assert "\r" not in verbose.stderr

    def results(text: str) -> list[str]:  # stdout but the run time
        return [line for line in text.splitlines() if "equilibria" not in line]

    assert results(verbose.stdout) == results(quiet.stdout)  # progress never goes to stdout


def test_on_a_terminal_one_bar_with_the_state():
    main, child = pty.openpty()
    proc = subprocess.Popen(_cli(*ARGV), stdout=subprocess.DEVNULL, stderr=child)
    os.close(child)
    out = b""
    while True:
        try:
            chunk = os.read(main, 4096)
        except OSError:  # the terminal closes with the process
            break
        if not chunk:
            break
        out += chunk
    os.close(main)
    assert proc.wait(timeout=120) == 0
    text = out.decode()
    assert "sinusoid" in text and "3/3" in text and "dl_A = " in text, text
    assert text.count("\n") <= 2  # one bar redrawn in place, not a line per step
    quiet = subprocess.run(_cli(*ARGV, "--quiet"), capture_output=True, text=True)
    assert quiet.stderr == ""
