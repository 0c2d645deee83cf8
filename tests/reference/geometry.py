"""Exact channel geometry: a centreline of arcs and straight lines, walls offset along its normal.

The centreline c(u) is parametrised by its arc length u (u = 0 at clamp A). A wall is the curve

    r_w(u) = c(u) + sw h(u) nu_l(u),      nu_l = (-sin phi, cos phi) the left normal,

with sw = +1 for the left wall and -1 for the right wall (left and right of the running direction
A -> B) and h(u) the half-width. For a constant h this is the exact parallel curve: an arc of
radius R - sw h / sign(k) about the same centre, or a line. With a Gaussian narrowing it is the
offset curve of the centreline by h(u) along the normal, evaluated exactly (no spline).

The channel is the set of points whose normal coordinates (u, d) (r = c(u) + d nu_l(u)) satisfy
-h(u) <= d <= h(u). The gaps of a point r are therefore taken as

    gap_left = h(u) - d,      gap_right = h(u) + d,

exact zero-level functions of the two walls (the Euclidean distance when h is constant). The
normal coordinates are closed forms on each segment (the angle about an arc's centre, the
projection on a line); a point is assigned to a segment by the half-planes of the normals at the
junctions, which is exact for a channel that does not come back within its own width of itself.

Everything is written once as CasADi SX expressions: the same formulas serve the optimiser
(symbolic) and the numerical checks (the compiled :class:`casadi.Function` objects below).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

__all__ = ["Segment", "Narrowing", "Channel", "LEFT", "RIGHT"]

#: wall sides: +1 the left wall (it pushes the rod to its right), -1 the right wall
LEFT = 1
RIGHT = -1


@dataclass(frozen=True)
class Segment:
    """One piece of the centreline.

    Parameters
    ----------
    length : float
        Arc length of the piece [r_o], > 0.
    curvature : float
        Signed curvature [1/r_o]: + counter-clockwise, - clockwise, 0 for a straight line.
    """

    length: float
    curvature: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.length) and self.length > 0):
            raise ValueError(f"Segment length = {self.length!r}: expected a finite length > 0 [r_o]")
        if not math.isfinite(self.curvature):
            raise ValueError(f"Segment curvature = {self.curvature!r}: expected a finite value [1/r_o]")

    @classmethod
    def arc(cls, radius: float, turn_deg: float) -> Segment:
        """An arc of ``radius`` [r_o] turning by ``turn_deg`` [deg] (+ counter-clockwise)."""
        if not (math.isfinite(radius) and radius > 0):
            raise ValueError(f"arc radius = {radius!r}: expected a finite radius > 0 [r_o]")
        if not (math.isfinite(turn_deg) and turn_deg != 0):
            raise ValueError(f"arc turn = {turn_deg!r}: expected a finite nonzero angle [deg]")
        turn = math.radians(turn_deg)
        return cls(radius * abs(turn), math.copysign(1.0 / radius, turn))


@dataclass(frozen=True)
class Narrowing:
    """A Gaussian narrowing of the half-width, h(u) = h0 (1 - depth exp(-((u - at)/length)^2)).

    Parameters
    ----------
    at : float
        Centre of the narrowing, centreline arc length from A [r_o].
    depth : float
        Fraction of the half-width removed at the centre, 0 <= depth < 1.
    length : float
        Width of the Gaussian, centreline arc length [r_o], > 0.
    """

    at: float
    depth: float
    length: float

    def __post_init__(self) -> None:
        if not math.isfinite(self.at):
            raise ValueError(f"Narrowing at = {self.at!r}: expected a finite arc length [r_o]")
        if not (math.isfinite(self.depth) and 0 <= self.depth < 1):
            raise ValueError(f"Narrowing depth = {self.depth!r}: expected 0 <= depth < 1 (a fraction)")
        if not (math.isfinite(self.length) and self.length > 0):
            raise ValueError(f"Narrowing length = {self.length!r}: expected a finite length > 0 [r_o]")


@dataclass(frozen=True)
class Channel:
    """A channel: centreline from ``start`` with ``heading``, half-width ``half_width`` and narrowings.

    Parameters
    ----------
    start : tuple of float
        Centreline start (clamp A's position) [r_o].
    heading : float
        Centreline tangent angle at the start [rad].
    segments : tuple of Segment
        The centreline, joined with common tangents.
    half_width : float
        Half-width h0 [r_o]; below the radius of every arc.
    narrowings : tuple of Narrowing
        Gaussian narrowings of the half-width (each multiplies h by its factor).
    """

    start: tuple[float, float]
    heading: float
    segments: tuple[Segment, ...]
    half_width: float
    narrowings: tuple[Narrowing, ...] = ()

    def __post_init__(self) -> None:
        if len(self.start) != 2 or not all(math.isfinite(v) for v in self.start):
            raise ValueError(f"Channel start = {self.start!r}: expected two finite coordinates [r_o]")
        if not math.isfinite(self.heading):
            raise ValueError(f"Channel heading = {self.heading!r}: expected a finite angle [rad]")
        if not self.segments:
            raise ValueError("Channel segments = (): expected at least one Segment")
        if not (math.isfinite(self.half_width) and self.half_width > 0):
            raise ValueError(f"Channel half_width = {self.half_width!r}: expected a finite value > 0 [r_o]")
        for seg in self.segments:
            if abs(seg.curvature) * self.half_width >= 1:
                raise ValueError(
                    f"Channel half_width = {self.half_width!r}: expected below the arc radius "
                    f"{1 / abs(seg.curvature)!r} [r_o] (the wall would fold)"
                )

    # -- the centreline, segment by segment ------------------------------------------------
    @cached_property
    def _starts(self) -> list[tuple[float, float, float, float]]:
        """(U_i, x_i, y_i, phi_i) at the start of each segment."""
        out = []
        u, (x, y), phi = 0.0, self.start, self.heading
        for seg in self.segments:
            out.append((u, x, y, phi))
            px, py, pphi = _segment_point(x, y, phi, seg.curvature, seg.length, math)
            u, x, y, phi = u + seg.length, px, py, pphi
        out.append((u, x, y, phi))
        return out

    @property
    def length(self) -> float:
        """Centreline length [r_o]."""
        return self._starts[-1][0]

    def end(self) -> tuple[float, float, float]:
        """Centreline end pose (x, y, phi) [r_o, r_o, rad]."""
        _, x, y, phi = self._starts[-1]
        return x, y, phi

    def _centre_sx(self, u: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        """Centreline point, heading and curvature at arc length u (segments extended at the ends)."""
        x = y = phi = k = None
        for i, seg in enumerate(self.segments):
            ui, xi, yi, phii = self._starts[i]
            px, py, pphi = _segment_point(xi, yi, phii, seg.curvature, u - ui, ca)
            if x is None:
                x, y, phi, k = px, py, pphi, ca.SX(seg.curvature)
            else:
                inside = u >= ui
                x = ca.if_else(inside, px, x)
                y = ca.if_else(inside, py, y)
                phi = ca.if_else(inside, pphi, phi)
                k = ca.if_else(inside, seg.curvature, k)
        return x, y, phi, k

    def _half_width_sx(self, u: ca.SX) -> ca.SX:
        h = ca.SX(self.half_width)
        for nw in self.narrowings:
            h = h * (1 - nw.depth * ca.exp(-(((u - nw.at) / nw.length) ** 2)))
        return h

    def _coords_sx(self, x: ca.SX, y: ca.SX) -> tuple[ca.SX, ca.SX]:
        """Normal coordinates (u, d) of the point (x, y): r = c(u) + d nu_l(u)."""
        u_out = d_out = None
        for i, seg in enumerate(self.segments):
            ui, xi, yi, phii = self._starts[i]
            k = seg.curvature
            tx, ty = math.cos(phii), math.sin(phii)
            if k == 0:
                u_i = ui + (x - xi) * tx + (y - yi) * ty
                d_i = -(x - xi) * ty + (y - yi) * tx
            else:
                # centre of curvature: C = P_i + nu_l(phi_i) / k; the heading at the point's
                # projection is measured from the segment's middle so that atan2 never wraps
                cx, cy = xi - ty / k, yi + tx / k
                rx, ry = x - cx, y - cy
                phim = phii + 0.5 * k * seg.length
                # for k > 0 the vector C -> c(u) is (sin phi, -cos phi), for k < 0 its opposite;
                # rotating it by -(phim - pi/2) (k > 0) gives the heading difference phi - phim
                sgn = 1.0 if k > 0 else -1.0
                ex, ey = sgn * rx, sgn * ry
                a = phim - math.pi / 2
                dphi = ca.atan2(-math.sin(a) * ex + math.cos(a) * ey, math.cos(a) * ex + math.sin(a) * ey)
                u_i = ui + (phim - phii + dphi) / k
                d_i = 1.0 / k - sgn * ca.sqrt(rx**2 + ry**2)
            if u_out is None:
                u_out, d_out = u_i, d_i
            else:
                # beyond the normal line at the junction the point belongs to this segment
                past = (x - xi) * tx + (y - yi) * ty >= 0
                u_out = ca.if_else(past, u_i, u_out)
                d_out = ca.if_else(past, d_i, d_out)
        return u_out, d_out

    # -- compiled functions ----------------------------------------------------------------
    @cached_property
    def wall_sx(self) -> ca.Function:
        """``(u, sw) -> [x, y, tx, ty, kappa, kappa_w', kappa_w'', sigma]`` of a wall.

        ``sw`` = +1 (left) or -1 (right); (tx, ty) is the unit tangent in the running direction,
        kappa the signed curvature [1/r_o] (+ counter-clockwise, the sign of the rod's theta'),
        kappa_w' and kappa_w'' its derivatives along the wall's arc length, sigma = |dr_w/du|.
        """
        u = ca.SX.sym("u")
        sw = ca.SX.sym("sw")
        cx, cy, phi, _ = self._centre_sx(u)
        h = self._half_width_sx(u)
        x = cx - sw * h * ca.sin(phi)
        y = cy + sw * h * ca.cos(phi)
        dx, dy = ca.jacobian(x, u), ca.jacobian(y, u)
        ddx, ddy = ca.jacobian(dx, u), ca.jacobian(dy, u)
        sigma = ca.sqrt(dx**2 + dy**2)
        kappa = (dx * ddy - dy * ddx) / sigma**3
        dkappa = ca.jacobian(kappa, u) / sigma
        ddkappa = ca.jacobian(dkappa, u) / sigma
        out = ca.vertcat(x, y, dx / sigma, dy / sigma, kappa, dkappa, ddkappa, sigma)
        return ca.Function("wall", [u, sw], [out], ["u", "sw"], ["geometry"])

    @cached_property
    def coords_sx(self) -> ca.Function:
        """``(x, y) -> [u, d, gap_left, gap_right]``: normal coordinates and both gaps."""
        x, y = ca.SX.sym("x"), ca.SX.sym("y")
        u, d = self._coords_sx(x, y)
        h = self._half_width_sx(u)
        return ca.Function("coords", [x, y], [ca.vertcat(u, d, h - d, h + d)], ["x", "y"], ["coords"])

    @cached_property
    def gap_derivs_sx(self) -> ca.Function:
        """``(x, y, theta, M) -> [g_l, g_l', g_l'', g_r, g_r', g_r'']``: gaps and s-derivatives along a rod.

        For a rod point moving with tangent t = (cos theta, sin theta) and dt/ds = M (-sin theta,
        cos theta): g' = grad g . t, g'' = t^T Hess g t + grad g . dt/ds.
        """
        x, y, th, m = (ca.SX.sym(n) for n in ("x", "y", "theta", "M"))
        u, d = self._coords_sx(x, y)
        h = self._half_width_sx(u)
        r = ca.vertcat(x, y)
        t = ca.vertcat(ca.cos(th), ca.sin(th))
        dt = m * ca.vertcat(-ca.sin(th), ca.cos(th))
        out = []
        for g in (h - d, h + d):
            grad = ca.gradient(g, r)
            hes = ca.hessian(g, r)[0]
            out += [g, ca.dot(grad, t), ca.mtimes([t.T, hes, t]) + ca.dot(grad, dt)]
        return ca.Function("gap_derivs", [x, y, th, m], [ca.vertcat(*out)])

    def gap_derivs(self, x: np.ndarray, y: np.ndarray, theta: np.ndarray, m: np.ndarray) -> np.ndarray:
        """Gaps and their derivatives along the rod (columns as :attr:`gap_derivs_sx`), shape (n, 6)."""
        args = [np.atleast_1d(np.asarray(a, float)).reshape(1, -1) for a in (x, y, theta, m)]
        return np.asarray(self._mapped("gap_derivs_sx", args[0].size)(*args)).T

    def centre(self, u: np.ndarray) -> np.ndarray:
        """Centreline (x, y, phi) at arc lengths ``u`` [r_o], shape (n, 3)."""
        us = ca.SX.sym("u")
        x, y, phi, _ = self._centre_sx(us)
        f = ca.Function("c", [us], [ca.vertcat(x, y, phi)])
        u = np.atleast_1d(np.asarray(u, float))
        return np.asarray(f.map(u.size)(u.reshape(1, -1))).T

    def _mapped(self, name: str, size: int) -> ca.Function:
        # one map per (function, size): building a map costs as much as evaluating it
        cache = self.__dict__.setdefault("_maps", {})
        key = (name, size)
        if key not in cache:
            cache[key] = getattr(self, name).map(size)
        return cache[key]

    def wall(self, u: np.ndarray, sw: int) -> np.ndarray:
        """Wall geometry (columns as :attr:`wall_sx`) at parameters ``u``, shape (n, 8)."""
        u = np.atleast_1d(np.asarray(u, float))
        return np.asarray(self._mapped("wall_sx", u.size)(u.reshape(1, -1), float(sw))).T

    def coords(self, xy: np.ndarray) -> np.ndarray:
        """Normal coordinates and gaps (columns u, d, gap_left, gap_right) of points, shape (n, 4)."""
        xy = np.atleast_2d(np.asarray(xy, float))
        f = self._mapped("coords_sx", xy.shape[0])
        return np.asarray(f(xy[:, 0].reshape(1, -1), xy[:, 1].reshape(1, -1))).T

    def half_width_at(self, u: np.ndarray) -> np.ndarray:
        """Half-width h(u) [r_o]."""
        u = np.asarray(u, float)
        h = np.full_like(u, self.half_width)
        for nw in self.narrowings:
            h = h * (1 - nw.depth * np.exp(-(((u - nw.at) / nw.length) ** 2)))
        return h

    def junctions(self) -> list[float]:
        """Centreline arc lengths of the junctions between segments [r_o]."""
        return [s[0] for s in self._starts[1:-1]]


def _segment_point(x, y, phi, k, d, lib):
    """Point and heading at arc length d along a segment of curvature k from (x, y, phi)."""
    if k == 0:
        return x + d * lib.cos(phi), y + d * lib.sin(phi), phi + 0 * d
    return (
        x + (lib.sin(phi + k * d) - lib.sin(phi)) / k,
        y - (lib.cos(phi + k * d) - lib.cos(phi)) / k,
        phi + k * d,
    )
