"""Reading a computed path: the paper's letters for its transitions, and the analysis of a
sinusoidal displacement history (Liu & Chen 2012, Figs 5-7).

The letters (a, b, c, ... of Section 4) belong to the paper's circular channel: on any other channel
:func:`event_letter` returns None. The sinusoid analysis recovers the time axis of the equilibria of
Delta_l_A = a sin(2 pi t) and the phases in which the output end is stuck (ST) or moves with the
input as a rigid body (RB). Used by :mod:`elastica_nlp.paper.values` (the comparison with the paper) and
:mod:`elastica_nlp.plots.plotting` (the figures), which import nothing from each other's side.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .._validate import check_finite
from ..stepping.events import Event, EventKind
from .paths import Path

__all__ = [
    "LETTER_KEY",
    "PAPER_SEQUENCES",
    "event_letter",
    "event_sequence",
    "output_phases",
    "significant_events",
    "sinusoid_times",
]

#: Pattern sequences of Figs 5-6 as the paper tells them: (loading, unloading); None: not stated.
PAPER_SEQUENCES: dict[tuple[str, float], tuple[str, str | None]] = {
    ("push", 0.0): ("a-g-h", "h-g-a"),  # "traces the same path from h, g, a, and back"
    ("push", 0.5): ("a-b-c-d", "d-e-f-a"),
    ("pull", 0.0): ("i-n-o", None),  # the paper does not describe this unloading
    ("pull", 0.5): ("i-j-k", "k-l-m-i"),
}

# Meaning of the paper's letters (Section 4.1-4.3), by (transition kind, wall, wall friction > 0).
# The letters of the mu_l = 0 curves differ (g, h on the outer wall; n, o on the inner wall). The
# slip of B is one letter whether the loading stops there (max_force) or B slips (clamp_out/in).
_K = EventKind
_LETTERS: dict[tuple[EventKind, str, bool], str] = {
    (_K.CONTACT, "outer", True): "a",  # first point contact, middle of the outer wall
    (_K.CONTACT, "outer", False): "a",
    (_K.SLIDE_FWD, "outer", True): "b",  # rolling point -> sliding point contact (loading)
    (_K.POINT_TO_LINE, "outer", True): "c",
    (_K.POINT_TO_LINE, "outer", False): "g",
    (_K.MAX_FORCE, "outer", True): "d",  # B slips: the force cannot rise further
    (_K.MAX_FORCE, "outer", False): "h",
    (_K.LINE_TO_POINT, "outer", True): "e",  # rolling line -> rolling point contact (unloading)
    (_K.LINE_TO_POINT, "outer", False): "g",
    (_K.SLIDE_BWD, "outer", True): "f",  # rolling point -> sliding point contact (unloading)
    (_K.SEPARATION, "outer", True): "a",
    (_K.SEPARATION, "outer", False): "a",
    (_K.CONTACT, "inner", True): "i",
    (_K.CONTACT, "inner", False): "i",
    (_K.POINT_TO_LINE, "inner", True): "j",
    (_K.POINT_TO_LINE, "inner", False): "n",
    (_K.MAX_FORCE, "inner", True): "k",
    (_K.MAX_FORCE, "inner", False): "o",
    (_K.SLIDE_FWD, "inner", True): "l",  # rolling line -> sliding line contact (unloading)
    (_K.LINE_TO_POINT, "inner", True): "m",
    (_K.LINE_TO_POINT, "inner", False): "n",
    (_K.SEPARATION, "inner", True): "i",
    (_K.SEPARATION, "inner", False): "i",
}
_SAME_LETTER = {_K.CLAMP_OUT: _K.MAX_FORCE, _K.CLAMP_IN: _K.MAX_FORCE}

#: What the paper's letters mean (Section 4).
LETTER_KEY = {
    "a": "contact / separation, outer wall",
    "b": "rolling -> sliding point contact",
    "c": "point -> line contact",
    "d": "B slips (loading stops)",
    "e": "line -> point contact",
    "f": "rolling -> sliding point contact",
    "g": "point <-> line contact",
    "h": "B slips (loading stops)",
    "i": "contact / separation, inner wall",
    "j": "point -> line contact",
    "k": "B slips (loading stops)",
    "l": "rolling -> sliding line contact",
    "m": "line -> point contact",
    "n": "point <-> line contact",
    "o": "B slips (loading stops)",
}


# -- event letters -------------------------------------------------------------------------
def _event_wall(e: Event) -> str | None:
    if e.key.wall is not None:  # a new contact: the wall it touches
        return e.key.wall.value
    w = e.result.pattern.wall
    if w is not None:
        return w.value
    for label in (e.before, e.after):
        for name in ("outer", "inner"):
            if f"{name} wall" in label:
                return name
    return None


def event_letter(e: Event, mu_wall: float) -> str | None:
    """The paper's letter for a located transition (Figs 5-7), or None if the paper names none.

    Parameters
    ----------
    e : Event
        A transition from :attr:`Path.events`.
    mu_wall : float
        Wall friction mu_l [-]; the frictionless curves use other letters (g, h, n, o).

    The letters belong to the paper's circular channel; on any other channel there are none.
    """
    if not e.result.channel.paper_fields:
        return None
    wall = _event_wall(e)
    if wall is None:
        return None
    kind = e.key.kind
    return _LETTERS.get((_SAME_LETTER.get(kind, kind), wall, mu_wall > 0))


def significant_events(events: Sequence[Event]) -> list[Event]:
    """Events that mark a point of their own: the slide -> roll switch that follows B's slip at
    the same input (the unloading starts rolling at d and k) is part of that point."""
    out: list[Event] = []
    for e in events:
        if e.key.kind is EventKind.SLIDE_TO_ROLL and out and out[-1].input == e.input:
            continue
        out.append(e)
    return out


def event_sequence(path: Path) -> tuple[str, str]:
    """Letters of a load-unload cycle's transitions: ("a-b-c-d", "d-e-f-a") for Fig. 5.

    Transitions the paper gives no letter are shown by their kind in brackets. The unloading
    sequence starts at the point where B slipped, as the paper writes it.
    """
    mu = path.friction.mu_wall
    load: list[str] = []
    unload: list[str] = []
    target = load
    for e in significant_events(path.events):
        name = event_letter(e, mu) or f"({e.kind})"
        target.append(name)
        if e.key.kind is EventKind.MAX_FORCE:
            target = unload
            unload.append(name)
    return "-".join(load), "-".join(unload)


# -- sinusoid helpers ----------------------------------------------------------------------
def sinusoid_times(path: Path, amplitude: float) -> np.ndarray:
    """Time t [input periods] of every equilibrium of a sinusoidal history
    Delta_l_A = amplitude sin(2 pi t) starting at t = 0 (events included).

    The input is monotone between its extremes +-amplitude, which are samples; so the run an
    equilibrium belongs to (counted by the extremes passed) fixes the branch of arcsin.
    """
    amplitude = check_finite("amplitude", amplitude, "r_o")
    t = np.empty(len(path.results))
    runs = 0  # extremes reached so far
    ext = -1
    prev_at_ext = False
    for i, r in enumerate(path.results):
        x = r.value
        at_ext = math.isclose(abs(x), amplitude, rel_tol=1e-12, abs_tol=0.0)
        if at_ext:
            if not prev_at_ext:
                ext, runs = runs, runs + 1
            t[i] = 0.25 + 0.5 * ext
        else:
            s = math.asin(max(-1.0, min(1.0, x / amplitude))) / (2 * math.pi)
            t[i] = runs / 2 + (s if runs % 2 == 0 else -s)
        prev_at_ext = at_ext
    return t


def output_phases(path: Path, t: np.ndarray | None = None, *, tol: float = 1e-9) -> list[dict]:
    """Intervals in which the output end B is stuck ("ST") or moves with A as a rigid body ("RB").

    Decided by whether Delta_l_B changes between consecutive equilibria (by more than ``tol``
    [r_o]), not by the clamp mode: just after a reversal in rolling line contact B stays at its
    friction limit but does not move, and the paper counts that as stuck (Fig. 7: "From R_1 to
    k, the output end ceases to move").
    """
    x = np.arange(len(path.results), dtype=float) if t is None else np.asarray(t, dtype=float)
    b = path.column("dl_B")
    out: list[dict] = []
    for i in range(len(b) - 1):
        if x[i + 1] == x[i]:
            continue
        phase = "RB" if abs(b[i + 1] - b[i]) > tol else "ST"
        if out and out[-1]["phase"] == phase:
            out[-1]["end"] = float(x[i + 1])
        else:
            out.append({"phase": phase, "start": float(x[i]), "end": float(x[i + 1])})
    return out
