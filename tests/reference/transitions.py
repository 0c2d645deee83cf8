"""Changes of the contact set: the continuous indicators of one contact set and what follows each.

Along a branch of fixed contact set every indicator below is a continuous function of Delta_l,
>= 0 while the set is admissible; a change of the set is a zero of one of them:

============================  ===========================================  ======================
kind                          indicator (>= 0 while valid)                 next contact set
============================  ===========================================  ======================
new contact                   smallest interior gap of a free piece to a    a point contact there
                              wall (an end touching that wall excluded)
lift-off                      R of a point contact                          the point removed
point -> line                 sw (kappa_w - M) at a point contact           a line contact there
line -> point                 the length of a line contact                  a point contact there
line end releases             R_C or R_D of a line contact                  (reported; the line
                                                                            is kept as a point)
line load vanishes            the smallest distributed load q on a line     the line removed
============================  ===========================================  ======================

Clamp B's slip (mu_B |Q_B| - |P_B|), a fold of the force-controlled path (dF_A/dDelta_l = 0) and
a loss of stability (the second variation's smallest eigenvalue) are located on the path too, but
do not change the contact set; the end of a branch (no solution of the set beyond a Delta_l: a fold
of the displacement-controlled path) stops it.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from .equilibrium import Equilibrium, Region, side_name
from .uniform import Placement

__all__ = ["EventKind", "Indicator", "indicators", "placements_of", "after"]


class EventKind(enum.Enum):
    """What happens at an event of the path."""

    CONTACT = "new contact"
    LIFT_OFF = "lift-off"
    POINT_TO_LINE = "point -> line"
    LINE_TO_POINT = "line -> point"
    LINE_END_RELEASE = "line end releases"
    LINE_LOAD = "line load vanishes"
    CLAMP_SLIP = "clamp B slips"
    FOLD = "fold of the force-controlled path"
    STABILITY = "loss of stability"
    END = "end of the branch"

    @property
    def changes_contacts(self) -> bool:
        return self not in (EventKind.CLAMP_SLIP, EventKind.FOLD, EventKind.STABILITY, EventKind.END)


@dataclass(frozen=True)
class Indicator:
    """One indicator of a contact set: its kind, the region (or free piece) it belongs to, a wall side.

    ``index`` is the contact's position in the set (the free piece's for :attr:`EventKind.CONTACT`);
    ``end`` tells R_C (0) from R_D (1) for a line end.
    """

    kind: EventKind
    index: int
    side: int = 0
    end: int = 0

    def describe(self) -> str:
        where = "piece" if self.kind is EventKind.CONTACT else "contact"
        return f"{self.kind.value} ({side_name(self.side)} wall, {where} {self.index})"


def indicators(eq: Equilibrium) -> dict[Indicator, tuple[float, float]]:
    """Every contact-set indicator of ``eq``: value and the arc length s where it is measured."""
    out: dict[Indicator, tuple[float, float]] = {}
    for j, c in enumerate(eq.contacts):
        if c.line:
            out[Indicator(EventKind.LINE_TO_POINT, j, c.side)] = (c.margin, c.s_from)
            out[Indicator(EventKind.LINE_END_RELEASE, j, c.side, 0)] = (c.r_c, c.s_from)
            out[Indicator(EventKind.LINE_END_RELEASE, j, c.side, 1)] = (c.r_d, c.s_to)
            out[Indicator(EventKind.LINE_LOAD, j, c.side)] = (c.q_min, c.s_from)
        else:
            out[Indicator(EventKind.LIFT_OFF, j, c.side)] = (c.force, c.s_from)
            out[Indicator(EventKind.POINT_TO_LINE, j, c.side)] = (c.margin, c.s_from)
    for k in range(len(eq.pieces)):
        best: dict[int, tuple[float, float]] = {}
        for side, s, g in eq.piece_gap_minima(k):
            if side not in best or g < best[side][0]:
                best[side] = (g, s)
        for side, (g, s) in best.items():
            out[Indicator(EventKind.CONTACT, k, side)] = (g, s)
    return out


def placements_of(eq: Equilibrium) -> list[Placement]:
    """The contact regions of ``eq`` as placements (guesses for another contact set)."""
    return [Placement(c.side, c.line, c.s_from, c.s_to, c.u_from, c.u_to) for c in eq.contacts]


def after(
    eq: Equilibrium, ind: Indicator, s: float, spread: float = 1e-4
) -> tuple[tuple[Region, ...], list[Placement]]:
    """The contact set after the event ``ind`` (at arc length ``s``) and placements to start from.

    ``spread`` [r_o] is the half-length given to a line contact that opens from a point.
    """
    pl = placements_of(eq)
    ch = eq.vessel.channel
    k = ind.kind
    if k is EventKind.CONTACT:
        u = float(ch.coords(eq.shape([s])[:, :2])[0, 0])
        pl.insert(ind.index, Placement(ind.side, False, s, s, u, u))
    elif k is EventKind.LIFT_OFF or k is EventKind.LINE_LOAD:
        del pl[ind.index]
    elif k is EventKind.POINT_TO_LINE:
        p = pl[ind.index]
        sigma = float(ch.wall([p.u_from], p.side)[0, 7])
        pl[ind.index] = Placement(
            p.side,
            True,
            p.s_from - spread,
            p.s_from + spread,
            p.u_from - spread / sigma,
            p.u_from + spread / sigma,
        )
    elif k is EventKind.LINE_TO_POINT or k is EventKind.LINE_END_RELEASE:
        p = pl[ind.index]
        sm, um = (p.s_from + p.s_to) / 2, (p.u_from + p.u_to) / 2
        pl[ind.index] = Placement(p.side, False, sm, sm, um, um)
    else:
        raise ValueError(f"after: {k!r} does not change the contact set")
    return tuple(Region(p.side, p.line) for p in pl), pl


def violated(eq: Equilibrium, tol: float = 1e-10) -> list[tuple[Indicator, float, float]]:
    """The indicators of ``eq`` below -tol, the most negative first: (indicator, value, s)."""
    bad = [(i, v, s) for i, (v, s) in indicators(eq).items() if v < -tol]
    return sorted(bad, key=lambda t: t[1])


def as_array(values: dict[Indicator, tuple[float, float]]) -> np.ndarray:
    return np.array([v for v, _ in values.values()])
