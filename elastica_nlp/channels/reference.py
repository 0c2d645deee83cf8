"""Reference rods other than the force-free arc: a centreline by arc length, a curve between the clamps.

The rod at Delta_l = 0 has the reference length L_ref (Delta_l = s_B - L_ref, Liu & Chen 2012,
eq. 44). Where the clamp directions mirror each other about the chord AB it is the force-free
circular arc through A and B tangent to both clamps (:class:`~elastica_nlp.channels.base.Channel`
computes it in closed form, as the paper does). Where they do not, no force-free rod joins the
clamps, and the reference is a kinematically admissible shape of the rod, not an equilibrium: it
passes through A and B, is tangent to both clamps and has length L_ref. It serves as the rod's
length at Delta_l = 0 and as a first guess of the start state, which is computed (docs/model.md,
"Reference state and clamp threshold").

- :class:`CentrelineReference`: a channel's centreline, parametrised by its arc length from A
  (L_ref is the centreline's length);
- :class:`ClampedCurve`: for a channel without a centreline (a user's own walls), the curve of a
  given length whose tangent angle is a cubic in the arc length.

Both give ``shape(s) -> (theta, x, y, M)`` (M the curve's curvature, the moment of a rod bent to
it) on [0, L_ref] and continue straight along the clamp's direction beyond its ends (a guess for
a longer rod).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import casadi as ca
import numpy as np

from .base import ChannelError, ClampPose
from .splines import bind

__all__ = [
    "ReferenceCurve",
    "CentrelineReference",
    "ClampedCurve",
    "centreline_derivatives",
    "extend_straight",
]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)


class ReferenceCurve(Protocol):
    """What a channel needs of a reference rod that is not the force-free arc."""

    #: L_ref, the rod's length at Delta_l = 0 [-]
    length: float
    #: clamp B's tangent angle [rad], continuous with A's along the curve
    theta_b: float
    #: what the curve is, for messages ("the centreline")
    description: str

    def shape(self, s) -> np.ndarray:
        """(theta, x, y, M) at arc lengths ``s`` [-], shape (4, len(s))."""
        ...


def centreline_derivatives(centreline, pieces: Sequence = ()) -> ca.Function:
    """``u -> (x, y, x', y', x'', y'')`` of a centreline ``c(u) -> (x, y)`` in CasADi-compatible math,
    by CasADi's differentiation (a spline centreline's ``pieces`` bound by their lookup:
    :func:`elastica_nlp.channels.splines.bind`)."""
    u = ca.SX.sym("u")
    c = ca.vertcat(*centreline(u))
    c1 = ca.jacobian(c, u)
    return ca.Function(
        "centreline_derivatives", [u], bind([ca.vertcat(c, c1, ca.jacobian(c1, u))], u, pieces)
    )


def extend_straight(s: np.ndarray, length: float, inside, a: ClampPose, b: ClampPose) -> np.ndarray:
    """``inside(s)`` on [0, length], continued by straight lines along the clamps' directions beyond
    the ends (moment 0), for arc lengths ``s`` of any sign."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    out = np.empty((4, s.size))
    lo, hi = s < 0.0, s > length
    mid = ~(lo | hi)
    if mid.any():
        out[:, mid] = inside(s[mid])
    for mask, pose, d in ((lo, a, s[lo]), (hi, b, s[hi] - length)):
        if mask.any():
            out[:, mask] = [np.full(d.size, pose.theta), pose.x + d * math.cos(pose.theta),
                            pose.y + d * math.sin(pose.theta), np.zeros(d.size)]  # fmt: skip
    return out


class CentrelineReference:
    """A centreline ``c(u)``, u in [u0, u1] from A to B, as a curve of its arc length s.

    The arc length s(u) is tabulated on 1024 intervals of u by 10-point Gauss-Legendre quadrature of
    |c'(u)| (round-off accurate for a smooth centreline); s -> u by interpolation in that table and
    Newton's method on s(u) - s = 0 (ds/du = |c'|), the tangent angle from c' (continuous along the
    centreline), M = (c' x c'') / |c'|^3.

    Parameters
    ----------
    derivatives : casadi.Function
        ``u -> (x, y, x', y', x'', y'')``: the centreline and its first two derivatives in u
        (:func:`centreline_derivatives`).
    u_range : (float, float)
        The parameter interval, A at its start.
    """

    description = "the centreline"

    def __init__(self, derivatives: ca.Function, u_range: tuple[float, float]) -> None:
        self._f = derivatives
        self.u0, self.u1 = (float(v) for v in u_range)
        grid = np.linspace(self.u0, self.u1, 1025)
        ds = self._integral(grid[:-1], grid[1:])
        self._u_tab = grid
        self._s_tab = np.concatenate([[0.0], np.cumsum(ds)])
        d = self._eval(grid)
        self._th_tab = np.unwrap(np.arctan2(d[3], d[2]))
        self.length = float(self._s_tab[-1])
        self.theta_b = float(self._th_tab[-1])
        self._a = ClampPose(float(d[0, 0]), float(d[1, 0]), float(self._th_tab[0]))
        self._b = ClampPose(float(d[0, -1]), float(d[1, -1]), self.theta_b)

    def _eval(self, u: np.ndarray) -> np.ndarray:
        u = np.atleast_1d(np.asarray(u, dtype=float))
        return np.asarray(self._f.map(u.size)(u[None, :])).reshape(6, u.size)

    def _integral(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The arc length between parameters a and b (elementwise), by Gauss-Legendre quadrature."""
        half = 0.5 * (b - a)
        nodes = (0.5 * (a + b))[:, None] + half[:, None] * _GL_X[None, :]
        d = self._eval(nodes.ravel())
        speed = np.hypot(d[2], d[3]).reshape(nodes.shape)
        return half * (speed @ _GL_W)

    def parameter(self, s) -> np.ndarray:
        """The centreline parameter u at arc lengths ``s`` in [0, length]."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        k = np.clip(np.searchsorted(self._s_tab, s, side="right") - 1, 0, self._s_tab.size - 2)
        u = np.interp(s, self._s_tab, self._u_tab)
        for _ in range(6):
            err = self._s_tab[k] + self._integral(self._u_tab[k], u) - s
            d = self._eval(u)
            step = err / np.hypot(d[2], d[3])
            u = u - step
            if float(np.max(np.abs(step), initial=0.0)) <= 1e-15 * (self.u1 - self.u0):
                break  # Newton converges quadratically: the next step is below round-off
        return u

    def shape(self, s) -> np.ndarray:
        return extend_straight(s, self.length, self._inside, self._a, self._b)

    def _inside(self, s: np.ndarray) -> np.ndarray:
        u = self.parameter(s)
        d = self._eval(u)
        th = np.arctan2(d[3], d[2])
        th = th + 2 * math.pi * np.round((np.interp(u, self._u_tab, self._th_tab) - th) / (2 * math.pi))
        m = (d[2] * d[5] - d[3] * d[4]) / np.hypot(d[2], d[3]) ** 3
        return np.stack([th, d[0], d[1], m])


class ClampedCurve:
    """The curve of length ``length`` from clamp A to clamp B, tangent to both, whose tangent angle
    is a cubic in the arc length: theta = theta_A + Dtheta sigma + sigma (1 - sigma) (b0 + b1 sigma),
    sigma = s / length, with (b0, b1) such that it ends at B. The two end conditions may have
    several solutions: this is the one of least bending energy (integral of M^2 / 2) among those
    found from a grid of starting points (Powell's hybrid method, :func:`scipy.optimize.root`).

    Parameters
    ----------
    a, b : ClampPose
        The clamps; B's angle is the one the curve ends with (Dtheta = theta_B - theta_A).
    length : float
        The curve's length [-], above the chord |AB|.

    Raises
    ------
    ChannelError
        ``length`` is not above the chord, or no such curve is found.
    """

    description = "the curve tangent to both clamps whose tangent angle is a cubic in s"

    def __init__(self, a: ClampPose, b: ClampPose, length: float) -> None:
        from scipy.optimize import root

        chord = math.hypot(b.x - a.x, b.y - a.y)
        if not (math.isfinite(length) and length > chord):
            raise ChannelError(
                f"reference_length must be a length above the chord |AB| = {chord:.6g} [-], got {length!r}"
            )
        self.length, self.theta_b, self._a, self._b = float(length), float(b.theta), a, b
        self._dth = b.theta - a.theta
        self._x, self._w = np.polynomial.legendre.leggauss(40)
        self._x, self._w = 0.5 * (self._x + 1.0), 0.5 * self._w  # on [0, 1]
        target = np.array([b.x - a.x, b.y - a.y]) / self.length
        best, energy = None, math.inf
        for b0 in np.linspace(-12.0, 12.0, 7):
            for b1 in np.linspace(-24.0, 24.0, 7):
                sol = root(lambda c: self._end(c) - target, [b0, b1], jac=self._jacobian, method="hybr")
                if float(np.max(np.abs(self._end(sol.x) - target))) > 1e-13:
                    continue
                e = self._energy(sol.x)
                if e < energy:
                    best, energy = sol.x, e
        if best is None:
            raise ChannelError(
                f"no curve of length {length:.6g} from clamp A to clamp B tangent to both was found (its "
                "tangent angle a cubic in the arc length); give a reference_length closer to the distance "
                "between the clamps along the channel"
            )
        self._coef = best

    def _dtheta(self, sigma: np.ndarray, coef: np.ndarray) -> np.ndarray:
        """d theta / d sigma."""
        return self._dth + coef[0] * (1 - 2 * sigma) + coef[1] * (2 * sigma - 3 * sigma**2)

    def _energy(self, coef: np.ndarray) -> float:
        return float(self._dtheta(self._x, coef) ** 2 @ self._w) / (2 * self.length)

    def _theta(self, sigma: np.ndarray, coef: np.ndarray) -> np.ndarray:
        return self._a.theta + self._dth * sigma + sigma * (1.0 - sigma) * (coef[0] + coef[1] * sigma)

    def _end(self, coef: np.ndarray) -> np.ndarray:
        """(x_B - x_A, y_B - y_A) / length of the curve with coefficients ``coef``."""
        th = self._theta(self._x, coef)
        return np.array([np.cos(th) @ self._w, np.sin(th) @ self._w])

    def _jacobian(self, coef: np.ndarray) -> np.ndarray:
        th = self._theta(self._x, coef)
        basis = np.stack([self._x * (1 - self._x), self._x**2 * (1 - self._x)])
        return np.stack([-(np.sin(th) * self._w) @ basis.T, (np.cos(th) * self._w) @ basis.T])

    def shape(self, s) -> np.ndarray:
        return extend_straight(s, self.length, self._inside, self._a, self._b)

    def _inside(self, s: np.ndarray) -> np.ndarray:
        sigma = s / self.length
        th = self._theta(sigma, self._coef)
        dth = self._dtheta(sigma, self._coef)
        # x(s) = x_A + integral_0^s cos(theta): Gauss-Legendre on [0, s] (theta is a polynomial)
        nodes = sigma[:, None] * self._x[None, :]
        tn = self._theta(nodes, self._coef)
        x = self._a.x + s * (np.cos(tn) @ self._w)
        y = self._a.y + s * (np.sin(tn) @ self._w)
        return np.stack([th, x, y, dth / self.length])
