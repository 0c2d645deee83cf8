"""A centreline of circular arcs and straight lines joined with a common tangent, and its exact walls.

The geometry of :meth:`CentrelineChannel.from_segments
<elastica_nlp.channels.CentrelineChannel.from_segments>` (issue 16, item 2). The centreline c(u)
is parametrised by its arc length u from clamp A (u in [0, L_c]); segment i starts at u_i with
heading phi_i and has the signed curvature k_i (+ counter-clockwise, - clockwise, 0 straight):

    c(u) = c_i + ((sin(phi_i + k_i d) - sin phi_i) / k_i, -(cos(phi_i + k_i d) - cos phi_i) / k_i),
    phi(u) = phi_i + k_i d,      d = u - u_i           (a straight line: c_i + d (cos phi_i, sin phi_i)).

The walls are its offsets by the half-width h(u) along the left normal nu_l = (-sin phi, cos phi),

    r(u) = c(u) + sw h(u) nu_l(phi(u)),      sw = +1 the left wall, -1 the right wall,

written per segment (a ``casadi.if_else`` on the segments): with a constant half-width an arc's
offset is the arc of radius 1/|k_i| - sw h sign(k_i) about the same centre and a line's a parallel
line, exactly, with speed |r'| = 1 - sw h k_i and curvature k_i / (1 - sw h k_i); no spline is
involved. The walls share the parameter u with the centreline, so the clamps sit at u = 0 and
u = L_c and a wall point and the centreline point it is offset from have the same u. Where two
segments of different curvature meet, the walls' curvature jumps: :meth:`SegmentWall.junctions`
gives those u (a line contact cannot cross them: docs/model.md, "Line contact on a general wall").

The half-width is a number, or a profile [[t, h], ...] with t the fraction of L_c (from 0 to 1,
increasing; a cubic spline through the pairs), optionally times a Gaussian narrowing
1 - depth exp(-((u / L_c - at) / length)^2), with ``at`` and ``length`` fractions of L_c.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import casadi as ca
import numpy as np

from .base import ChannelError, ClampPose, _cross_pairs
from .fields import MAX_SEGMENTS, number, pairs, segment_list, start_pose, table
from .reference import extend_straight
from .walls import _OMEGA, _XI, CurveWall, Wall

__all__ = ["MAX_SEGMENTS", "SegmentPath", "SegmentWall"]

#: the unit of each entry of a narrowing on a segment centreline
NARROWING_UNITS = {
    "at": "fraction of the centreline's length",
    "depth": "fraction of the half-width",
    "length": "fraction of the centreline's length",
}


def parse_narrowing(value: object) -> dict[str, float]:
    """A narrowing {at, depth, length} of numbers in their ranges (fractions; depth below 1)."""
    n = table("narrowing", value, ("at", "depth", "length"))
    at, depth, length = (number(f"narrowing.{k}", n[k], u) for k, u in NARROWING_UNITS.items())
    if not 0.0 <= at <= 1.0:
        raise ChannelError(f"narrowing.at must lie in [0, 1] [{NARROWING_UNITS['at']}], got {at!r}")
    if not 0.0 <= depth < 1.0:
        raise ChannelError(f"narrowing.depth must lie in [0, 1) [{NARROWING_UNITS['depth']}], got {depth!r}")
    if not length > 0.0:
        raise ChannelError(f"narrowing.length must be > 0 [{NARROWING_UNITS['length']}], got {length!r}")
    return {"at": at, "depth": depth, "length": length}


class _Piece:
    """One segment: start u0, length, signed curvature k, start point (x0, y0) and heading phi0."""

    __slots__ = ("u0", "length", "k", "x0", "y0", "phi0")

    def __init__(self, u0: float, length: float, k: float, x0: float, y0: float, phi0: float) -> None:
        self.u0, self.length, self.k, self.x0, self.y0, self.phi0 = u0, length, k, x0, y0, phi0

    def centre(self, u, lib):
        """(x, y, phi) of the centreline at ``u`` on this segment's arc or line (``lib``: math,
        numpy or casadi), extended beyond its ends."""
        d = u - self.u0
        if self.k == 0.0:
            return self.x0 + d * math.cos(self.phi0), self.y0 + d * math.sin(self.phi0), self.phi0 + 0 * d
        a = self.phi0 + self.k * d
        return (
            self.x0 + (lib.sin(a) - math.sin(self.phi0)) / self.k,
            self.y0 - (lib.cos(a) - math.cos(self.phi0)) / self.k,
            a,
        )


class SegmentPath:
    """The centreline of segments, its half-width and its walls (see the module docstring).

    Parameters
    ----------
    start : (x, y, heading_deg)
        Clamp A: the centreline's start [-, -] and its heading [deg].
    segments : sequence of dict
        ``{"radius": R, "turn_deg": t}`` (an arc of radius R [-] turning by t [deg], t > 0
        counter-clockwise, 0 < |t| < 360) or ``{"length": L}`` (a straight line of length L [-]).
    half_width : float or sequence of (t, h)
        The half-width [-], or a profile: pairs (t, h) with t the fraction of the centreline's
        length, from 0 to 1, increasing, and h > 0 (a cubic spline through them).
    narrowing : dict, optional
        ``{"at", "depth", "length"}``: h times 1 - depth exp(-((u / L_c - at) / length)^2), ``at``
        in [0, 1] and ``length`` > 0 fractions of the centreline's length L_c, ``depth`` in [0, 1).

    Raises
    ------
    ChannelError
        A value out of range, or walls that fold (half-width x curvature >= 1) or cross, with one
        line naming the segment.
    """

    description = "the centreline"

    def __init__(self, start, segments, half_width, *, narrowing: Mapping | None = None) -> None:
        x, y, heading_deg = start_pose(start)
        self.segments = segment_list(segments)
        self._pieces: list[_Piece] = []
        u, phi = 0.0, math.radians(heading_deg)
        for k, seg in enumerate(self.segments):
            length, curv = _length_and_curvature(k, seg)
            piece = _Piece(u, length, curv, x, y, phi)
            self._pieces.append(piece)
            x, y, phi = piece.centre(u + length, math)
            u += length
        self.length = u
        self.start = {"x": self._pieces[0].x0, "y": self._pieces[0].y0, "heading_deg": heading_deg}
        self.narrowing = None if narrowing is None else parse_narrowing(narrowing)
        self._profile = self._parse_half_width(half_width)
        p0 = self._pieces[0]
        self.clamp_a = ClampPose(p0.x0, p0.y0, p0.phi0)
        # B's heading continuous with A's along the centreline: the sum of the turns
        self.clamp_b = ClampPose(x, y, phi)
        self.theta_b = phi
        self._breaks = self._smooth_breaks()
        self._check_folds()
        self._walls = {w: SegmentWall(self, w) for w in (Wall.LEFT, Wall.RIGHT)}
        self._check_crossings()

    # -- the half-width ------------------------------------------------------------------------------
    def _parse_half_width(self, half_width) -> object:
        if isinstance(half_width, (str, bytes, Mapping)) or not isinstance(
            half_width, (Sequence, np.ndarray)
        ):
            h = number("half_width", half_width, "dimensionless")
            if not h > 0:
                raise ChannelError(f"half_width must be > 0 [dimensionless], got {h!r}")
            self.half_width: float | list[list[float]] = h
            return None
        from scipy.interpolate import PPoly, make_interp_spline

        along = "fraction of the centreline's length, dimensionless"
        prof = pairs("half_width", half_width, "t, h", along, least=2)
        t, h = prof[:, 0], prof[:, 1]
        if t[0] != 0.0 or t[-1] != 1.0 or not np.all(np.diff(t) > 0):
            raise ChannelError(
                "a half_width profile must be (t, h) pairs with t increasing from 0 to 1 (the fraction of "
                f"the centreline's length), got t from {float(t[0])!r} to {float(t[-1])!r}"
            )
        if not np.all(h > 0):
            k = int(np.argmin(h))
            raise ChannelError(f"half_width[{k}][1] must be > 0 [dimensionless], got {float(h[k])!r}")
        self.half_width = prof.tolist()
        return PPoly.from_spline(make_interp_spline(t, h, k=min(3, t.size - 1)))

    @property
    def constant_width(self) -> bool:
        """True when the half-width is one number without a narrowing (the walls are arcs and lines)."""
        return self._profile is None and self.narrowing is None

    def half_width_at(self, u, lib=np):
        """The half-width h(u) [-] at centreline arc lengths ``u`` (``lib``: numpy or casadi)."""
        t = u / self.length
        if self._profile is None:
            h = self.half_width + 0 * u
        elif lib is np:
            h = self._profile(t)
        else:
            h = _ppoly_sx(self._profile, t)
        if self.narrowing is not None:
            n = self.narrowing
            h = h * (1 - n["depth"] * lib.exp(-(((t - n["at"]) / n["length"]) ** 2)))
        return h

    # -- pieces --------------------------------------------------------------------------------------
    def piece_index(self, u) -> np.ndarray:
        """Index of the segment holding each ``u`` (the later one at a junction)."""
        starts = np.array([p.u0 for p in self._pieces])
        return np.clip(np.searchsorted(starts, np.asarray(u, float), side="right") - 1, 0, len(starts) - 1)

    def centre(self, u) -> np.ndarray:
        """The centreline (x, y, phi, k) at arc lengths ``u`` [-] (numpy), shape (4, len(u))."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        out = np.empty((4, u.size))
        idx = self.piece_index(u)
        for i in np.unique(idx):
            m = idx == i
            piece = self._pieces[i]
            out[:3, m] = piece.centre(u[m], np)
            out[3, m] = piece.k
        return out

    def centre_sx(self, u):
        """(x, y, phi) of the centreline at ``u`` (an SX expression: one branch per segment)."""
        x, y, phi = self._pieces[0].centre(u, ca)
        for piece in self._pieces[1:]:
            px, py, pphi = piece.centre(u, ca)
            inside = u >= piece.u0
            x, y, phi = ca.if_else(inside, px, x), ca.if_else(inside, py, y), ca.if_else(inside, pphi, phi)
        return x, y, phi

    def centreline_sx(self, u):
        """c(u) = (x, y), the form :class:`~elastica_nlp.channels.CentrelineChannel` takes."""
        x, y, _ = self.centre_sx(u)
        return (x, y)

    def half_width_sx(self, u):
        return self.half_width_at(u, ca)

    def wall_point(self, u, side: Wall) -> np.ndarray:
        """Points of ``side`` at wall parameters (= centreline arc lengths) ``u`` (numpy), (2, len(u))."""
        x, y, phi, _ = self.centre(u)
        sh = Wall(side).eps * self.half_width_at(np.atleast_1d(np.asarray(u, float)))
        return np.stack([x - sh * np.sin(phi), y + sh * np.cos(phi)])

    def wall_sx(self, u, side: Wall):
        x, y, phi = self.centre_sx(u)
        sh = Wall(side).eps * self.half_width_at(u, ca)
        return (x - sh * ca.sin(phi), y + sh * ca.cos(phi))

    def junctions(self) -> tuple[float, ...]:
        """Centreline arc lengths where the curvature jumps (two segments of different curvature meet)."""
        return tuple(b.u0 for a, b in zip(self._pieces[:-1], self._pieces[1:], strict=True) if a.k != b.k)

    def wall(self, side: Wall) -> SegmentWall:
        return self._walls[Wall(side)]

    def _smooth_breaks(self) -> np.ndarray:
        """Parameters bounding intervals on which the walls are smooth and, for a varying half-width,
        short enough for 24-point Gauss-Legendre quadrature of their speed to round-off: the
        junctions, the knots of a profile and steps of at most one narrowing length."""
        pts = [p.u0 for p in self._pieces] + [self.length]
        if self._profile is not None:
            pts += list(np.asarray(self._profile.x) * self.length)
        if self.narrowing is not None:
            n = max(1, math.ceil(1.0 / self.narrowing["length"]))
            pts += list(np.linspace(0.0, self.length, n + 1))
        b = np.unique(np.clip(pts, 0.0, self.length))
        return b[np.concatenate([[True], np.diff(b) > 1e-12 * self.length])]

    # -- checks --------------------------------------------------------------------------------------
    def _check_folds(self) -> None:
        """The offset wall on the concave side of an arc folds where h |k| >= 1."""
        for k, piece in enumerate(self._pieces):
            if piece.k == 0.0:
                continue
            u = np.linspace(piece.u0, piece.u0 + piece.length, 401 if not self.constant_width else 2)
            h = self.half_width_at(u)
            j = int(np.argmax(h))
            if h[j] * abs(piece.k) >= 1.0:
                side = "left" if piece.k > 0 else "right"
                where = "" if self.constant_width else f" at u = {u[j]:.6g}"
                raise ChannelError(
                    f"segments[{k}] folds the {side} wall: half-width x curvature = "
                    f"{h[j] * abs(piece.k):.6g} >= 1{where} "
                    f"(half-width {h[j]:.6g}, radius {1 / abs(piece.k):.6g})"
                )

    def _polylines(self, side: Wall) -> list[np.ndarray]:
        """Each segment's wall as a polyline: steps of at most 0.02 rad of turning and, for a varying
        half-width, 1/40 of the smooth intervals."""
        out = []
        for piece in self._pieces:
            n = max(16, math.ceil(abs(piece.k) * piece.length / 0.02))
            if not self.constant_width:
                inside = np.sum((self._breaks > piece.u0) & (self._breaks < piece.u0 + piece.length))
                n = max(n, 40 * (inside + 1))
            u = np.linspace(piece.u0, piece.u0 + piece.length, min(n, 4000) + 1)
            out.append(self.wall_point(u, side))
        return out

    def _check_crossings(self) -> None:
        """Refuse walls that cross each other or themselves (segment polylines, pairs whose bounding
        boxes overlap)."""
        lines = {w: self._polylines(w) for w in (Wall.LEFT, Wall.RIGHT)}
        boxes = {w: [(q.min(axis=1), q.max(axis=1)) for q in lines[w]] for w in lines}
        cases = [(Wall.LEFT, Wall.RIGHT), (Wall.LEFT, Wall.LEFT), (Wall.RIGHT, Wall.RIGHT)]
        n = len(self._pieces)
        for wa, wb in cases:
            same = wa is wb
            for i in range(n):
                for j in range(i if same else 0, n):
                    (lo_a, hi_a), (lo_b, hi_b) = boxes[wa][i], boxes[wb][j]
                    if np.any(lo_a > hi_b) or np.any(lo_b > hi_a):
                        continue
                    a, b = lines[wa][i], lines[wb][j]
                    if _crosses(a, b, same=same and i == j, adjacent=same and j == i + 1):
                        what = (
                            f"the {wa.side} wall of segments[{j}] crosses that of segments[{i}]"
                            if same
                            else f"the left wall of segments[{i}] crosses the right wall of segments[{j}]"
                        )
                        raise ChannelError(
                            f"the walls cross: {what} (the channel comes back across itself, or is wider "
                            "than its bends allow)"
                        )

    # -- the reference rod and the description -------------------------------------------------------
    def shape(self, s) -> np.ndarray:
        """The centreline as the reference rod: (theta, x, y, M) at arc lengths ``s`` (= u), M the
        segment's curvature; straight along the clamps' directions beyond the ends."""

        def inside(s):
            x, y, phi, k = self.centre(s)
            return np.stack([phi, x, y, k])

        return extend_straight(s, self.length, inside, self.clamp_a, self.clamp_b)

    def to_dict(self) -> dict:
        """The description :meth:`CentrelineChannel.from_dict` reads (kind "centreline")."""
        d: dict = {"kind": "centreline", "half_width": self.half_width, "start": dict(self.start)}
        d["segments"] = [dict(s) for s in self.segments]
        if self.narrowing is not None:
            d["narrowing"] = dict(self.narrowing)
        return d


class SegmentWall(CurveWall):
    """A wall of a :class:`SegmentPath`: its parameter is the centreline's arc length u in [0, L_c].

    The geometry (point, tangent, curvature and its derivatives) is CasADi's differentiation of
    the per-segment offset curve; the wall's own arc length w(u) is exact per segment: for a constant
    half-width w = W_i + (1 - sw h k_i)(u - u_i), otherwise W_j plus 24-point Gauss-Legendre
    quadrature of the speed from the start u_j of the smooth interval holding u (the intervals of
    :meth:`SegmentPath._smooth_breaks`, on which the speed is smooth).
    """

    def __init__(self, path: SegmentPath, side: Wall) -> None:
        self._path = path
        super().__init__(lambda u, p: path.wall_sx(u, side), (0.0, path.length), side)
        sw = self.side.eps
        if path.constant_width:
            self._starts = np.array([p.u0 for p in path._pieces])
            self._speeds = np.array([1.0 - sw * path.half_width * p.k for p in path._pieces])
            self._w = np.concatenate([[0.0], np.cumsum(self._speeds * [p.length for p in path._pieces])])[:-1]
        else:
            self._starts = path._breaks[:-1]
            self._speeds = None
            self._w = np.concatenate([[0.0], np.cumsum(self._quad(self._starts, path._breaks[1:]))])[:-1]

    def junctions(self) -> tuple[float, ...]:
        return self._path.junctions()

    def _quad(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        half = 0.5 * (np.asarray(b, float) - np.asarray(a, float))
        nodes = np.asarray(a, float)[..., None] + half[..., None] * (1.0 + _XI)
        return half * (super().geometry(nodes, np.zeros(0), derivatives=False).speed @ _OMEGA)

    def _select(self, u, values: np.ndarray):
        """The entry of ``values`` of the interval holding ``u``: a chain of if_else on constants, in
        the symbol type of ``u`` (SX in the Ipopt NLP, MX in the Newton system)."""

        def const(c: float):
            return 0 * u + float(c)  # a constant of u's symbol type

        out = const(values[0])
        for start, v in zip(self._starts[1:], values[1:], strict=True):
            out = ca.if_else(u >= float(start), const(v), out)
        return out

    def arc_sx(self, u, p):
        u0 = self._select(u, self._starts)
        w0 = self._select(u, self._w)
        if self._speeds is not None:
            return w0 + self._select(u, self._speeds) * (u - u0)
        half = 0.5 * (u - u0)
        total = 0
        for xi, om in zip(_XI, _OMEGA, strict=True):
            total = total + float(om) * self._f(u0 + half * (1.0 + float(xi)), p)[7]
        return w0 + half * total

    def arc(self, u, p) -> np.ndarray:
        u = np.atleast_1d(np.asarray(u, dtype=float))
        k = np.clip(np.searchsorted(self._starts, u, side="right") - 1, 0, self._starts.size - 1)
        if self._speeds is not None:
            return self._w[k] + self._speeds[k] * (u - self._starts[k])
        return self._w[k] + self._quad(self._starts[k], u)


def _crosses(a: np.ndarray, b: np.ndarray, *, same: bool, adjacent: bool) -> bool:
    """Whether polyline ``a`` properly crosses polyline ``b`` (blocks of 256 segments of ``a``, so
    that memory stays bounded). On one polyline (``same``) neighbouring segments share an end and
    do not count, nor, for consecutive pieces (``adjacent``), the two segments at their junction."""
    a0, a1, b0, b1 = a[:, :-1].T, a[:, 1:].T, b[:, :-1].T, b[:, 1:].T
    kb = np.arange(len(b0))[None, :]
    for lo in range(0, len(a0), 256):
        hit = _cross_pairs(a0[lo : lo + 256], a1[lo : lo + 256], b0, b1)
        ka = np.arange(lo, lo + hit.shape[0])[:, None]
        if same:
            hit &= np.abs(ka - kb) > 1
        if adjacent:
            hit &= ~((ka == len(a0) - 1) & (kb == 0))
        if hit.any():
            return True
    return False


def _length_and_curvature(k: int, seg: dict) -> tuple[float, float]:
    """(length, signed curvature) of segment ``k`` ({"radius", "turn_deg"} or {"length"}), values checked."""
    if "length" in seg:
        length = seg["length"]
        if not length > 0:
            raise ChannelError(f"segments[{k}].length must be > 0 [dimensionless], got {length!r}")
        return length, 0.0
    radius, turn_deg = seg["radius"], seg["turn_deg"]
    if not radius > 0:
        raise ChannelError(f"segments[{k}].radius must be > 0 [dimensionless], got {radius!r}")
    if not 0 < abs(turn_deg) < 360:
        raise ChannelError(
            f"segments[{k}].turn_deg must be nonzero and below 360 in magnitude "
            f"[deg, > 0 counter-clockwise], got {turn_deg!r}"
        )
    turn = math.radians(turn_deg)
    return radius * abs(turn), math.copysign(1.0 / radius, turn)


def _ppoly_sx(pp, t):
    """A scipy PPoly as an SX expression of ``t`` (one branch per piece; the end pieces extended)."""
    x, c = pp.x, pp.c

    def piece(i):
        d = t - float(x[i])
        v = 0
        for m in range(c.shape[0]):
            v = v * d + float(c[m, i])
        return v

    expr = piece(0)
    for i in range(1, c.shape[1]):
        expr = ca.if_else(t >= float(x[i]), piece(i), expr)
    return expr
