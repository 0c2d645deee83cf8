"""Channel walls as plane curves, in numpy and as CasADi SX expressions.

A wall is a curve r(u) whose parameter u increases in the rod's running direction (from clamp A
towards clamp B). From r the geometry the contact mechanics needs is derived once, symbolically
(CasADi automatic differentiation, so one formula serves the NLP and the numpy evaluation):

- unit tangent t_w = r'/|r'| and tangent angle theta_w (continuous, matched to the rod's angle);
- signed curvature kappa_w = d(theta_w)/dw, with the sign of the rod's theta' = M (a wall that
  turns clockwise along the running direction, like the paper's outer wall, has kappa_w < 0);
- its derivatives along the wall's arc length, kappa_w' and kappa_w'';
- the wall's arc length w(u) in the running direction, from the wall's own origin.

:class:`CurveWall` is the general case (any CasADi-compatible ``position(u, p)``); the circular
walls of the paper are :class:`ArcWall`, parametrised by the tangent angle itself, with every
quantity in closed form (docs/model.md, "General walls").
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..inputs import Wall

__all__ = ["WallGeometry", "WallCurve", "CurveWall", "ArcWall", "GL_NODES", "side_normal", "unwrap_to"]

#: Gauss-Legendre nodes of the wall arc-length quadrature (exponentially accurate for analytic walls).
GL_NODES = 24
_XI, _OMEGA = np.polynomial.legendre.leggauss(GL_NODES)


@dataclass(frozen=True)
class WallGeometry:
    """Geometry of a wall at parameter values u (numpy arrays of one shape)."""

    u: np.ndarray
    x: np.ndarray
    y: np.ndarray
    tx: np.ndarray
    ty: np.ndarray
    kappa: np.ndarray
    dkappa: np.ndarray
    ddkappa: np.ndarray
    speed: np.ndarray

    @property
    def point(self) -> np.ndarray:
        return np.stack([self.x, self.y])


def side_normal(g: WallGeometry, side: Wall) -> np.ndarray:
    """Unit normal pointing from the wall into the channel: right of travel for the outer (left)
    wall, left of travel for the inner (right) wall."""
    nr = np.stack([g.ty, -g.tx])  # right normal of the running direction
    return nr if Wall(side) is Wall.OUTER else -nr


class WallCurve(ABC):
    """What every wall offers: symbolic and numeric geometry, arc length, sampling.

    ``sx`` returns a dict of SX expressions with the keys of :class:`WallGeometry` (x, y, tx, ty,
    kappa, dkappa, ddkappa, speed); ``geometry`` the same quantities as numpy arrays.
    """

    side: Wall
    #: True when the parameter u is the rod's tangent angle at the contact (no extra unknown)
    tangent_parametrised: bool = False

    @abstractmethod
    def u_range_for(self, p) -> tuple[float, float]:
        """Parameter interval of the wall for channel parameters ``p`` (numeric)."""

    @abstractmethod
    def sx(self, u, p) -> dict:
        """Symbolic geometry at parameter ``u`` (SX) for channel parameters ``p`` (SX)."""

    @abstractmethod
    def arc_sx(self, u, p):
        """Symbolic wall arc length w(u) in the running direction."""

    @abstractmethod
    def geometry(self, u, p) -> WallGeometry:
        """Numeric geometry at the parameter values ``u``."""

    @abstractmethod
    def arc(self, u, p) -> np.ndarray:
        """Numeric wall arc length w(u) in the running direction."""

    def sample(self, p, n: int = 801) -> WallGeometry:
        """The wall on ``n`` parameter values spanning its range."""
        return self.geometry(np.linspace(*self.u_range_for(p), n), p)


class CurveWall(WallCurve):
    """A wall given by a parametric curve ``position(u, p) -> (x, y)`` in CasADi-compatible math.

    Parameters
    ----------
    position : callable
        ``(u, p) -> (x, y)`` built from CasADi operations (``casadi.sin``, ``+``, ``*``, ...) so that
        it accepts SX symbols; ``p`` is the channel's parameter vector (may be unused).
    u_range : (float, float)
        Parameter interval of the wall; u increases from the A end towards the B end.
    side : Wall
        ``Wall.OUTER`` (left of the running direction) or ``Wall.INNER`` (right).
    n_params : int
        Length of the channel parameter vector ``p``.
    arc_origin : float, optional
        Parameter at which the arc length w is zero (default ``u_range[0]``).
    """

    def __init__(
        self,
        position: Callable,
        u_range: tuple[float, float],
        side: Wall,
        *,
        n_params: int = 0,
        arc_origin: float | None = None,
    ) -> None:
        self.side = Wall(side)
        self.u_range = (float(u_range[0]), float(u_range[1]))
        if not self.u_range[0] < self.u_range[1]:
            raise ValueError(f"a wall's u_range must be increasing, got {u_range!r}")
        self.arc_origin = self.u_range[0] if arc_origin is None else float(arc_origin)
        self.n_params = int(n_params)
        u = ca.SX.sym("u")
        p = ca.SX.sym("p", self.n_params)
        try:
            xy = position(u, p)
            r = ca.vertcat(*[ca.SX(c) if not isinstance(c, ca.SX) else c for c in xy])
        except Exception as exc:  # a callable that does not accept CasADi symbols
            raise ValueError(
                f"the {self.side.value} wall's position(u, p) must be written with CasADi-compatible math "
                f"(casadi.sin, casadi.cos, +, *, ...) and return (x, y); calling it on symbols failed: {exc}"
            ) from None
        if r.numel() != 2:
            raise ValueError(
                f"the {self.side.value} wall's position(u, p) must return (x, y), got {r.numel()} values"
            )
        r1 = ca.jacobian(r, u)
        r2 = ca.jacobian(r1, u)
        speed = ca.sqrt(r1[0] ** 2 + r1[1] ** 2)
        kappa = (r1[0] * r2[1] - r1[1] * r2[0]) / speed**3
        dkappa = ca.jacobian(kappa, u) / speed
        ddkappa = ca.jacobian(dkappa, u) / speed
        self._f = ca.Function(
            f"wall_{self.side.value}",
            [u, p],
            [r[0], r[1], r1[0] / speed, r1[1] / speed, kappa, dkappa, ddkappa, speed],
            ["u", "p"],
            ["x", "y", "tx", "ty", "kappa", "dkappa", "ddkappa", "speed"],
        )

    def u_range_for(self, p) -> tuple[float, float]:
        return self.u_range

    # -- symbolic --------------------------------------------------------------------------------
    def sx(self, u, p) -> dict:
        out = self._f(u, p)
        return dict(zip(self._f.name_out(), out, strict=True))

    def arc_sx(self, u, p):
        """w(u) = integral of |r'| from the arc origin: Gauss-Legendre quadrature (GL_NODES nodes)."""
        a = self.arc_origin
        half = 0.5 * (u - a)
        total = 0
        for xi, om in zip(_XI, _OMEGA, strict=True):
            total = total + float(om) * self._f(a + half * (1.0 + float(xi)), p)[7]
        return half * total

    # -- numeric ---------------------------------------------------------------------------------
    @functools.lru_cache(maxsize=32)  # noqa: B019 - walls are long-lived; one map per array length
    def _mapped(self, n: int) -> ca.Function:
        return self._f.map(n)

    def geometry(self, u, p) -> WallGeometry:
        u = np.atleast_1d(np.asarray(u, dtype=float))
        shape = u.shape
        flat = u.ravel()
        pv = np.asarray(p, dtype=float).reshape(-1)
        out = self._mapped(flat.size)(flat[None, :], pv)
        vals = [np.asarray(o).reshape(shape) for o in out]
        return WallGeometry(u, *vals)

    def arc(self, u, p) -> np.ndarray:
        """w(u) by the same quadrature as :meth:`arc_sx` (vectorised)."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        a = self.arc_origin
        half = 0.5 * (u - a)
        nodes = a + half[..., None] * (1.0 + _XI)
        sp = self.geometry(nodes, p).speed
        return half * (sp @ _OMEGA)


class ArcWall(WallCurve):
    """A circular wall of radius ``rho`` about a centre O, parametrised by the tangent angle.

    Unlike :class:`CurveWall` the parameter decreases along the running direction (clockwise);
    ``tx, ty`` are still the running tangent, ``speed`` is rho and ``arc`` runs forward.

    On the paper's channel the wall point whose tangent (in the running, clockwise direction) has
    angle phi is W(phi) = O + rho (-sin phi, cos phi) (eq. 16-17, 39-40); so at a tangential contact
    the wall parameter *is* the rod's angle theta_C (eq. 42) and no extra unknown is needed. The
    curvature is -1/rho (clockwise), its derivatives vanish, and the forward arc length is
    w = -rho phi (docs/model.md).

    ``centre(p)``, ``rho(p)`` give the centre and radius from the channel parameters (SX or float).
    """

    tangent_parametrised = True

    def __init__(self, centre: Callable, rho: Callable, side: Wall, u_range: Callable) -> None:
        self.side = Wall(side)
        self._centre = centre
        self._rho = rho
        self._u_range = u_range

    def u_range_for(self, p) -> tuple[float, float]:
        return self._u_range(p)

    def sx(self, u, p) -> dict:
        ox, oy = self._centre(p)
        rho = self._rho(p)
        return {
            "x": ox - rho * ca.sin(u),
            "y": oy + rho * ca.cos(u),
            "tx": ca.cos(u),
            "ty": ca.sin(u),
            "kappa": -1 / rho,
            "dkappa": ca.SX(0),
            "ddkappa": ca.SX(0),
            "speed": rho,
        }

    def arc_sx(self, u, p):
        return -self._rho(p) * u

    def geometry(self, u, p) -> WallGeometry:
        u = np.atleast_1d(np.asarray(u, dtype=float))
        ox, oy = self._centre(p)
        rho = float(self._rho(p))
        z = np.zeros_like(u)
        return WallGeometry(
            u, ox - rho * np.sin(u), oy + rho * np.cos(u), np.cos(u), np.sin(u), z - 1 / rho, z, z, z + rho
        )

    def arc(self, u, p) -> np.ndarray:
        return -float(self._rho(p)) * np.atleast_1d(np.asarray(u, dtype=float))


def unwrap_to(angle: np.ndarray | float, reference: float) -> np.ndarray | float:
    """``angle`` shifted by a multiple of 2 pi to lie within pi of ``reference``."""
    return angle - 2 * math.pi * np.round((np.asarray(angle) - reference) / (2 * math.pi))
