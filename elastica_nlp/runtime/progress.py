"""Progress of long runs on stderr: one bar with the current state, a line log, or nothing.

Every long job (a sweep, a load-unload cycle, a sinusoid, the paper's reproduction, a
calibration) reports through a :class:`Progress`, which is also a plain callable and so fits the
``progress=`` argument of every path driver (:func:`~elastica_nlp.max_insertion`,
:func:`~elastica_nlp.load_unload`, :func:`~elastica_nlp.sinusoid`, ...). What it shows depends on
its mode:

``"bar"``
    one `tqdm <https://tqdm.github.io>`_ bar: units done (of ``total``, when known), rate, and the
    current state (the last driver line, e.g. ``F_A = +1.2000  dl = +0.123456  point_outer``);
``"log"``
    a line per driver message, as the commands printed before the bar (``--verbose``);
``"notes"``
    no bar and no step lines, only one-off notes (a resumed checkpoint, a warning): what a run
    whose stderr is a file or a pipe gets;
``"quiet"``
    nothing (``--quiet``).

:func:`resolve_mode` picks the mode from the command-line flags and whether stderr is a terminal.

Examples
--------
>>> from elastica_nlp.runtime.progress import progress_bar
>>> with progress_bar("sinusoid", total=96, unit="sample", mode="quiet") as progress:
...     progress("dl_A = +0.0250  dl_B = +0.000000  point_outer")  # a driver's line
...     progress.advance()                                          # one sample done
...     progress.note("resuming the stopped run")                   # shown unless quiet
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import IO, Any

from .._validate import check_callable, check_count, describe
from .interrupt import check_interrupt

__all__ = ["MODES", "Progress", "as_progress", "progress_bar", "resolve_mode"]

#: the display modes of :class:`Progress`
MODES = ("bar", "log", "notes", "quiet")


def resolve_mode(*, quiet: bool = False, verbose: bool = False, stream: IO[str] | None = None) -> str:
    """The mode for the command-line flags: ``--quiet`` wins, then ``--verbose``; otherwise a bar
    if ``stream`` (default ``sys.stderr``) is a terminal, else notes only.

    Parameters
    ----------
    quiet, verbose : bool
        The flags ``--quiet`` and ``--verbose``.
    stream : file, optional
        Where the progress goes (default ``sys.stderr``).
    """
    if quiet:
        return "quiet"
    if verbose:
        return "log"
    stream = sys.stderr if stream is None else stream
    try:
        tty = stream.isatty()
    except (AttributeError, ValueError):  # a closed or exotic stream is not a terminal
        tty = False
    return "bar" if tty else "notes"


def _size(stream: IO[str]) -> tuple[int, int]:
    """(columns, lines) of the terminal ``stream`` writes to ((0, 0) if it reports none)."""
    try:
        size = os.get_terminal_size(stream.fileno())
    except (AttributeError, OSError, ValueError):
        return 0, 0
    return size.columns, size.lines


class Progress:
    """The progress of one job: call it with a driver's line, :meth:`advance` it by finished units.

    Parameters
    ----------
    desc : str
        What runs, shown before the bar (``"sweep max-insertion"``, ``"cycle push"``).
    total : int, optional
        Units in the job (cases, samples); None when not known in advance (a force ramp stops
        where clamp B slips).
    unit : str
        Name of a unit on the bar (``"case"``, ``"sample"``, ``"eq"``).
    mode : str
        One of :data:`MODES`; ``"auto"`` asks :func:`resolve_mode` (bar on a terminal).
    count_calls : bool
        Count every call (every driver line) as one unit done: for jobs whose unit is the
        equilibrium the driver reports (force-controlled cycles). Otherwise only :meth:`advance`
        counts.
    stream : file, optional
        Where to write (default ``sys.stderr``).

    Notes
    -----
    A call never raises on display problems it can avoid, and never changes the computation: the
    drivers call it between steps and ignore what it does.
    """

    def __init__(
        self,
        desc: str = "",
        *,
        total: int | None = None,
        unit: str = "step",
        mode: str = "auto",
        count_calls: bool = False,
        stream: IO[str] | None = None,
    ) -> None:
        if not isinstance(desc, str):
            raise TypeError(f"desc must be a str, got {describe(desc)}")
        if not isinstance(unit, str):
            raise TypeError(f"unit must be a str (what the bar counts, e.g. 'step'), got {describe(unit)}")
        if mode == "auto":
            mode = resolve_mode(stream=stream)
        if mode not in MODES:
            raise ValueError(f"mode must be 'auto' or one of {', '.join(map(repr, MODES))}, got {mode!r}")
        self.mode = mode
        self.desc = desc
        self.total = None if total is None else check_count("total", total, 0)
        self.count_calls = bool(count_calls)
        self.done = 0
        self._stream = stream
        self._bar: Any = None
        if mode == "bar":
            from tqdm import tqdm

            width, height = _size(self.stream)
            self._bar = tqdm(
                desc=desc,
                total=self.total,
                unit=unit,
                file=self.stream,
                # follow the window's size; a terminal that reports none (0 x 0, e.g. a bare
                # pseudo-terminal) gets 80 x 24, or tqdm would hide the bar as off-screen
                dynamic_ncols=width > 0,
                ncols=None if width > 0 else 80,
                nrows=None if height > 0 else 24,
                leave=True,
                # the state text changes on every equilibrium: redraw at most 10 times a second
                mininterval=0.1,
            )

    @property
    def stream(self) -> IO[str]:
        return sys.stderr if self._stream is None else self._stream

    # -- the drivers' hook -----------------------------------------------------------------------
    def __call__(self, msg: str) -> None:
        """A driver's line: printed in ``"log"`` mode, the bar's current state in ``"bar"`` mode.

        A Ctrl-C noted by :func:`~elastica_nlp.runtime.interrupt.deferred_interrupts` is raised here.
        """
        check_interrupt()
        if self.mode == "log":
            self._print(msg)
        elif self._bar is not None:
            self._bar.set_postfix_str(msg, refresh=False)
            self._bar.update(1 if self.count_calls else 0)
        if self.count_calls:
            self.done += 1

    def advance(self, n: int = 1, *, state: str | None = None) -> None:
        """``n`` more units done; ``state`` (optional) becomes the bar's current state.

        In ``"log"`` mode nothing is printed: the line log is the drivers' lines (and the
        sweep's line per finished case, which it passes to the call).
        """
        check_interrupt()
        n = check_count("n", n, 0)
        self.done += n
        if self._bar is not None:
            if state is not None:
                self._bar.set_postfix_str(state, refresh=False)
            self._bar.update(n)

    def set_total(self, total: int | None) -> None:
        """Set (or change) the number of units of the job, e.g. once the cases are known."""
        self.total = None if total is None else check_count("total", total, 0)
        if self._bar is not None:
            self._bar.total = self.total
            self._bar.refresh()

    def note(self, msg: str) -> None:
        """A one-off message (a resumed file, a warning): shown in every mode but ``"quiet"``."""
        if self.mode == "quiet":
            return
        if self._bar is not None:
            self._bar.write(msg, file=self.stream)  # above the bar, which is redrawn below it
        else:
            self._print(msg)

    def tagged(self, tag: str) -> Callable[[str], None]:
        """A driver hook that prefixes every line with ``[tag]`` (one job of several)."""
        return lambda msg: self(f"[{tag}] {msg}")

    def close(self) -> None:
        """End the bar (it stays on screen with its last state)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def _print(self, msg: str) -> None:
        print(msg, file=self.stream, flush=True)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@contextmanager
def progress_bar(
    desc: str = "",
    *,
    total: int | None = None,
    unit: str = "step",
    mode: str = "auto",
    count_calls: bool = False,
    stream: IO[str] | None = None,
) -> Iterator[Progress]:
    """A :class:`Progress` for the duration of a ``with`` block (the bar is closed at its end,
    also when the job stops with an error or Ctrl-C). Parameters as :class:`Progress`."""
    p = Progress(desc, total=total, unit=unit, mode=mode, count_calls=count_calls, stream=stream)
    try:
        yield p
    finally:
        p.close()


class _Lines:
    """A plain callable seen as a :class:`Progress` in ``"log"`` mode (for :func:`as_progress`)."""

    def __init__(self, fn: Callable[[str], None]) -> None:
        self._fn = fn

    def __call__(self, msg: str) -> None:
        self._fn(msg)

    def advance(self, n: int = 1, *, state: str | None = None) -> None:
        pass

    def set_total(self, total: int | None) -> None:
        pass

    def note(self, msg: str) -> None:
        self._fn(msg)

    def tagged(self, tag: str) -> Callable[[str], None]:
        return lambda msg: self._fn(f"[{tag}] {msg}")


def as_progress(progress: Callable[[str], None] | Progress | None) -> Progress | _Lines | None:
    """``progress`` with the :class:`Progress` methods: itself if it is one, a plain callable
    (one line of text per call, as the drivers take) wrapped so that ``advance`` and
    ``set_total`` do nothing and ``note`` calls it (an already wrapped one as it is), None for
    None."""
    check_callable("progress", progress)
    if progress is None or isinstance(progress, (Progress, _Lines)):
        return progress
    return _Lines(progress)
