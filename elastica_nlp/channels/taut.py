"""The taut string from A to B: the limit of the rod under unbounded tension.

As |F_A| -> oo under a pull the rod becomes a taut string with bending boundary layers of width
~|F_A|^(-1/2) at the clamps and at the ends of the wall contact (docs/model.md, "No maximal
insertion: the clamp ratio at large force"). The string leaves B along the tangent to the inner
wall when the chord AB passes inside it, else along the chord; the internal force at B lies along
the string, so the clamp ratio |P_B|/|Q_B| tends to cot(alpha), alpha the angle between the string
and clamp B's axis. :func:`taut_string` computes it from any channel's walls;
:meth:`~elastica_nlp.channels.circular.CircularChannel.taut_string` has the circle's closed form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .walls import Wall, WallCurve

__all__ = ["TensionLimit", "taut_string"]


class Channel(Protocol):
    """What the taut string reads of a channel (:class:`~elastica_nlp.channels.base.Channel`, which
    calls :func:`taut_string`: this module sits below it)."""

    @property
    def clamp_a(self): ...
    @property
    def clamp_b(self): ...
    @property
    def p(self) -> np.ndarray: ...
    @property
    def s_b0(self) -> float: ...
    def wall(self, side: Wall) -> WallCurve: ...


@dataclass(frozen=True)
class TensionLimit:
    """The taut-string limit of the clamp ratio under tension.

    Attributes
    ----------
    ratio : float
        lim |P_B|/|Q_B| as F_A -> -oo, cot(alpha) [-].
    angle : float
        alpha, the angle between the string leaving B and the clamp axis [rad].
    route : str
        'inner wall' (the string wraps the inner wall) or 'chord' (the chord AB clears it).
    length : float
        Length of the taut string from A to B [r_o]: with B stuck the rod is longer, so
        Delta_l > length - s_B0 (:meth:`dl_limit`).
    """

    ratio: float
    angle: float
    route: str
    length: float = math.nan

    def dl_limit(self, channel: Channel) -> float:
        """The smallest Delta_l with B stuck, length - s_B0 [r_o] (approached as F_A -> -oo)."""
        return self.length - channel.s_b0


def taut_string(channel: Channel) -> TensionLimit:
    """The taut string from A to B around the inner wall of a general channel.

    The inner wall's points seen from a clamp: the string leaves the clamp along the extreme
    direction towards the wall (the supporting tangent), found on 4001 wall samples and refined by
    a parabola; if no wall point lies beyond the chord AB the string is the chord. The ratio limit is
    cot of the angle between the string and clamp B's axis; the length is the two tangents plus the
    wall arc between the tangent points.
    """
    a, b = channel.clamp_a, channel.clamp_b
    A, B = np.array([a.x, a.y]), np.array([b.x, b.y])
    wall = channel.wall(Wall.INNER)
    g = wall.sample(channel.p, 4001)
    pts = g.point
    chord = (A - B) / np.linalg.norm(A - B)
    tB = np.array([math.cos(b.theta), math.sin(b.theta)])

    def side(P, Q):  # signed angle of the wall points seen from P, measured from the direction to Q
        d = pts - P[:, None]
        ref = (Q - P) / np.linalg.norm(Q - P)
        return np.arctan2(ref[0] * d[1] - ref[1] * d[0], ref @ d)

    # the rod runs clockwise-like from A to B with the inner wall on its right: a wall point beyond
    # the chord lies to the left of A -> B, i.e. to the right (negative angle) seen from B towards A
    bulge = -side(B, A)
    if np.max(bulge) <= 0:
        alpha = abs(math.remainder(math.atan2(chord[1], chord[0]) - math.atan2(-tB[1], -tB[0]), 2 * math.pi))
        return TensionLimit(1.0 / math.tan(alpha), alpha, "chord", float(np.linalg.norm(A - B)))
    kB = int(np.argmax(bulge))
    kA = int(np.argmax(side(A, B)))  # seen from A the bulge lies to the left of A -> B
    TB, TA = pts[:, kB], pts[:, kA]
    string = (TB - B) / np.linalg.norm(TB - B)  # from B towards its tangent point
    alpha = abs(math.remainder(math.atan2(string[1], string[0]) - math.atan2(-tB[1], -tB[0]), 2 * math.pi))
    uA, uB = sorted((float(g.u[kA]), float(g.u[kB])))
    arc = float(np.diff(wall.arc(np.array([uA, uB]), channel.p))[0])
    length = float(np.linalg.norm(TA - A) + abs(arc) + np.linalg.norm(TB - B))
    return TensionLimit(1.0 / math.tan(alpha), alpha, "inner wall", length)
