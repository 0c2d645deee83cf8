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
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import Enum

import casadi as ca
import numpy as np

from .._rk4 import rk4
from .._validate import check_finite, describe
from .splines import PiecewisePolynomial, bind

__all__ = [
    "Wall",
    "WallGeometry",
    "WallCurve",
    "CurveWall",
    "ArcWall",
    "GL_NODES",
    "side_normal",
    "unwrap_to",
]


class Wall(str, Enum):
    """Channel wall, by its side of the rod's running direction A -> B. ``eps`` is the sign of the
    wall's push along the rod's right normal.

    ``LEFT`` and ``RIGHT`` are aliases of ``OUTER`` and ``INNER`` (the same members: on the paper's
    circle the left wall is the outer one), so that a general channel's walls can be named by side
    while saved states keep the values "outer" and "inner" (:meth:`from_name` reads either name).
    :meth:`Channel.wall_name <elastica_nlp.channels.Channel.wall_name>` gives the name a channel's
    outputs use.
    """

    OUTER = "outer"
    INNER = "inner"
    LEFT = "outer"
    RIGHT = "inner"

    @property
    def eps(self) -> int:
        return 1 if self is Wall.OUTER else -1

    @property
    def side(self) -> str:
        """The side of the running direction: "left" (the outer wall) or "right" (the inner wall)."""
        return "left" if self is Wall.OUTER else "right"

    @classmethod
    def from_name(cls, name: object) -> Wall:
        """The wall called ``name``: "left" or "outer", "right" or "inner" (a :class:`Wall` as itself).
        ``Wall(name)`` takes only the stored values "outer" and "inner".

        Raises
        ------
        ValueError
            ``name`` is none of these (one line naming what was received).
        """
        if isinstance(name, Wall):
            return name
        wall = _WALL_NAMES.get(name) if isinstance(name, str) else None
        if wall is None:
            raise ValueError(f"wall must be 'left', 'right', 'outer' or 'inner', got {describe(name)}")
        return wall


_WALL_NAMES = {"outer": Wall.OUTER, "left": Wall.OUTER, "inner": Wall.INNER, "right": Wall.INNER}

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


def _u_range(name: str, value: object) -> tuple[float, float]:
    """A wall's parameter interval: two finite, increasing numbers."""
    if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__") or len(value) != 2:
        raise TypeError(f"{name} must be a pair (u_start, u_end) of numbers, got {describe(value)}")
    lo, hi = (check_finite(f"{name}[{i}]", v) for i, v in enumerate(value))
    if not lo < hi:
        raise ValueError(f"{name} must be increasing, got ({lo!r}, {hi!r})")
    return lo, hi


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
    def geometry(self, u, p, *, derivatives: bool = True) -> WallGeometry:
        """Numeric geometry at the parameter values ``u`` (``derivatives=False``: kappa' and kappa''
        may be left out, as NaN, where that is cheaper)."""

    @abstractmethod
    def arc(self, u, p) -> np.ndarray:
        """Numeric wall arc length w(u) in the running direction."""

    def sample(self, p, n: int = 801) -> WallGeometry:
        """The wall on ``n`` parameter values spanning its range."""
        return self.geometry(np.linspace(*self.u_range_for(p), n), p)

    def junctions(self) -> tuple[float, ...]:
        """Wall parameters inside the wall's range where its curvature jumps (in increasing order).

        A line contact cannot cross them: the rod's moment M is continuous, the wall's curvature
        is not, so the rod leaves the wall there. None on a smooth wall (this default).
        """
        return ()

    # -- a line contact on this wall (used by elastica_nlp.mechanics.patterns.LineContact) ------------------
    @abstractmethod
    def line_unknowns(self, b) -> dict:
        """Add the unknowns that describe the contact segment C-D to the NLP builder ``b``."""

    @abstractmethod
    def line_law(self, b, seg: dict, *, sw: float, n1, thC, u_C, W_C: dict, mu, R_D) -> dict:
        """The contact segment from C to D (docs/model.md, "Line contact on a general wall").

        ``n1`` is the internal force before C, ``mu`` the friction ratio over the contact, ``R_D``
        the concentrated normal force at D. Returns SX expressions: R_C, T_C, T_D, theta_D, u_D,
        kappa_D, the contact length, the smallest normal load q_min, the force ``n2`` beyond D and
        ``start_D``, the rod state (theta, x, y, M) at D.
        """

    @abstractmethod
    def seed_line(self, v: dict, shape, channel) -> dict:
        """Fill the line-contact unknowns a guess lacks (a short contact after a point contact)."""

    @abstractmethod
    def line_guess(self, v: dict, shape, channel, nodes: int) -> dict:
        """Decision-vector blocks of :meth:`line_unknowns` from seeded values ``v``."""

    @abstractmethod
    def line_extent(self, v: dict) -> float:
        """Extent of a line contact in the solution values ``v`` (>= 0; 0 where it becomes a point)."""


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
    pieces : sequence of PiecewisePolynomial, optional
        The splines ``position`` evaluates (:mod:`elastica_nlp.channels.splines`): the geometry is
        differentiated on each spline's piece and the piece is then looked up at u.
    """

    def __init__(
        self,
        position: Callable,
        u_range: tuple[float, float],
        side: Wall,
        *,
        n_params: int = 0,
        arc_origin: float | None = None,
        pieces: Sequence[PiecewisePolynomial] = (),
    ) -> None:
        self.side = Wall(side)
        self.u_range = _u_range(f"the {self.side.value} wall's u_range", u_range)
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
        outs = bind(
            [r[0], r[1], r1[0] / speed, r1[1] / speed, kappa, dkappa, ddkappa, speed], u, tuple(pieces)
        )
        # the same expressions without kappa' and kappa'': the projections' half of the work
        self._f_first = ca.Function(f"wall_{self.side.value}_first", [u, p], [ca.vertcat(*outs[:5], outs[7])])
        self._f = ca.Function(
            f"wall_{self.side.value}",
            [u, p],
            outs,
            ["u", "p"],
            ["x", "y", "tx", "ty", "kappa", "dkappa", "ddkappa", "speed"],
            # a call node in the NLP graph instead of thousands of inlined instructions: Ipopt's
            # exact Hessian is then built from the derivatives of this small function (seconds,
            # not tens of seconds, for a spline or offset-curve wall)
            {"never_inline": True},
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
        """All eight quantities stacked, evaluated at n parameter values at once."""
        u = ca.SX.sym("u")
        p = ca.SX.sym("p", self.n_params)
        stacked = ca.Function("wall_all", [u, p], [ca.vertcat(*self._f(u, p))])
        return stacked.map(n)

    @functools.lru_cache(maxsize=32)  # noqa: B019 - as _mapped
    def _mapped_first(self, n: int) -> ca.Function:
        """x, y, tx, ty, kappa and speed (no curvature derivatives) at n parameter values at once."""
        return self._f_first.map(n)

    def geometry(self, u, p, *, derivatives: bool = True) -> WallGeometry:
        """Numeric geometry at ``u``; ``derivatives=False`` skips kappa' and kappa'' (NaN), about
        half the cost, for projections."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        shape = u.shape
        flat = u.ravel()
        pv = np.asarray(p, dtype=float).reshape(-1)
        n = 1 << max(0, (flat.size - 1).bit_length())  # maps for powers of two, padded
        padded = np.concatenate([flat, np.full(n - flat.size, flat[0] if flat.size else 0.0)])
        if derivatives:
            out = np.asarray(self._mapped(n)(padded[None, :], pv))[:, : flat.size]
            return WallGeometry(u, *(row.reshape(shape) for row in out))
        out = np.asarray(self._mapped_first(n)(padded[None, :], pv))[:, : flat.size]
        x, y, tx, ty, k, sp = (row.reshape(shape) for row in out)
        nan = np.full(shape, np.nan)
        return WallGeometry(u, x, y, tx, ty, k, nan, nan, sp)

    # -- line contact: the equations along the contact, integrated (multiple shooting) ---------------
    def line_unknowns(self, b) -> dict:
        L = b.V.add("L_CD")
        Z = b.V.add("Z_CD", 3, b.N + 1)
        return {"L": L, "Z": Z}

    def line_law(self, b, seg: dict, *, sw: float, n1, thC, u_C, W_C: dict, mu, R_D) -> dict:
        # Along the contact (s from C): du/ds = 1/|r'|, theta' = kappa_w, and from n' = -f with
        # M = kappa_w, Q = -kappa_w': q = -sw (kappa_w'' + P kappa_w) and
        # dP/ds = mu sw (kappa_w'' + P kappa_w) + kappa_w kappa_w' (docs/model.md, "Line contact on a
        # general wall").
        L, Z = seg["L"], seg["Z"]
        N = b.N
        Q_L = -ca.dot(n1, _nr(thC))
        P_L = -ca.dot(n1, _t(thC))
        R_C = sw * (-W_C["dkappa"] - Q_L)  # the shear jumps from Q_L to -kappa_w'(C)
        T_C = mu * R_C
        P_CR = P_L - T_C
        # the contact starts at C with P(C+) = P(C-) - mu R_C (eq. 27-28 on any wall; docs/model.md,
        # "Line contact on a general wall")
        b.eq("line_C", Z[:, 0] - ca.vertcat(u_C, thC, P_CR))
        step = self._contact_interval(b.disc.substeps)
        for i in range(N):
            # the law along the contact, eq. (29)-(33) on any wall (docs/model.md, "Line contact on a
            # general wall"), by RK4 multiple shooting
            b.eq("ode_CD", Z[:, i + 1] - step(Z[:, i], b.pc_vec, mu, sw, L / N))
        u_D, thD, P_DL = Z[0, N], Z[1, N], Z[2, N]
        WD = self.sx(u_D, b.pc_vec)
        T_D = mu * R_D
        P_DR = P_DL - T_D
        Q_DR = -WD["dkappa"] + sw * R_D
        n2 = -P_DR * _t(thD) - Q_DR * _nr(thD)
        q = []
        for i in range(N + 1):
            Wi = self.sx(Z[0, i], b.pc_vec)
            q.append(-sw * (Wi["ddkappa"] + Z[2, i] * Wi["kappa"]))
        return {
            "R_C": R_C,
            "T_C": T_C,
            "T_D": T_D,
            "theta_D": thD,
            "u_D": u_D,
            "kappa_D": WD["kappa"],
            "length": L,
            "q_min": ca.mmin(ca.vertcat(*q)),
            "n2": n2,
            "start_D": ca.vertcat(thD, WD["x"], WD["y"], WD["kappa"]),
        }

    @functools.lru_cache(maxsize=8)  # noqa: B019 - one integrator per substep count
    def _contact_interval(self, substeps: int) -> ca.Function:
        """RK4 over one interval of the contact segment: z = (u, theta, P)."""
        z = ca.SX.sym("z", 3)
        p = ca.SX.sym("p", self.n_params)
        mu, sw, h = ca.SX.sym("mu"), ca.SX.sym("sw"), ca.SX.sym("h")

        def f(zz):
            W = self.sx(zz[0], p)
            load = W["ddkappa"] + zz[2] * W["kappa"]
            return ca.vertcat(1 / W["speed"], W["kappa"], mu * sw * load + W["kappa"] * W["dkappa"])

        return ca.Function("rk4_contact", [z, p, mu, sw, h], [rk4(f, z, h, substeps)])

    def seed_line(self, v: dict, shape, channel) -> dict:
        v = dict(v)
        if not math.isfinite(v.get("L_CD", math.nan)) or v["L_CD"] <= 0:
            v["L_CD"] = 1e-3
            v["s_C"] = v["s_C"] - 0.5e-3
        if not math.isfinite(v.get("u_D", math.nan)):
            v["u_D"] = v["u_C"] + v["L_CD"] / float(self.geometry(np.array([v["u_C"]]), channel.p).speed[0])
        v["s_D"] = v["s_C"] + v["L_CD"]
        if abs(v["R_D"]) < 1e-12 and math.isfinite(v.get("R_C", math.nan)):
            v["R_D"] = 0.5 * v["R_C"]
        return v

    def line_guess(self, v: dict, shape, channel, nodes: int) -> dict:
        frac = np.linspace(0.0, 1.0, nodes + 1)
        u = v["u_C"] + frac * (v["u_D"] - v["u_C"])
        th = np.asarray(shape(v["s_C"] + frac * v["L_CD"]))[0]
        P0 = v.get("P_CR", math.nan)
        P = np.full(nodes + 1, P0 if math.isfinite(P0) else 0.0)
        return {"u_C": v["u_C"], "L_CD": v["L_CD"], "Z_CD": np.stack([u, th, P])}

    def line_extent(self, v: dict) -> float:
        return v["L_CD"]

    def arc(self, u, p) -> np.ndarray:
        """w(u) by the same quadrature as :meth:`arc_sx` (vectorised)."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        a = self.arc_origin
        half = 0.5 * (u - a)
        nodes = a + half[..., None] * (1.0 + _XI)
        sp = self.geometry(nodes, p, derivatives=False).speed
        return half * (sp @ _OMEGA)


class ArcWall(WallCurve):
    """A circular wall of radius ``rho`` about a centre O, parametrised by the tangent angle.

    Unlike :class:`CurveWall` the parameter decreases along the running direction (clockwise);
    ``tx, ty`` are still the running tangent, ``speed`` is rho and ``arc`` runs forward.

    On the paper's channel the wall point whose tangent (in the running, clockwise direction) has
    angle phi is W(phi) = O + rho (-sin phi, cos phi) (eq. 16-17, 39-40); so at a tangential contact
    the wall parameter *is* the rod's angle theta_C (eq. 42) and no extra unknown is needed. The
    curvature is -1/rho (clockwise), its derivatives vanish, and the forward arc length is
    w = -rho phi (docs/model.md, "Geometry").

    ``centre(p)``, ``rho(p)`` give the centre and radius from the channel parameters (SX or float).
    """

    tangent_parametrised = True

    def __init__(
        self, centre: Callable, rho: Callable, side: Wall, u_range: Callable, n_params: int = 2
    ) -> None:
        self.side = Wall(side)
        self.n_params = n_params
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
            "dkappa": 0.0,
            "ddkappa": 0.0,
            "speed": rho,
        }

    def arc_sx(self, u, p):
        return -self._rho(p) * u

    def geometry(self, u, p, *, derivatives: bool = True) -> WallGeometry:
        u = np.atleast_1d(np.asarray(u, dtype=float))
        ox, oy = self._centre(p)
        rho = float(self._rho(p))
        z = np.zeros_like(u)
        return WallGeometry(
            u, ox - rho * np.sin(u), oy + rho * np.cos(u), np.cos(u), np.sin(u), z - 1 / rho, z, z, z + rho
        )

    def arc(self, u, p) -> np.ndarray:
        return -float(self._rho(p)) * np.atleast_1d(np.asarray(u, dtype=float))

    # -- line contact: the capstan closed form (eq. 25-43, generalised to the inner wall) ------------
    def line_unknowns(self, b) -> dict:
        return {"dth": b.V.add("dtheta_CD")}

    def line_law(self, b, seg: dict, *, sw: float, n1, thC, u_C, W_C: dict, mu, R_D) -> dict:
        eps = sw
        dth = seg["dth"]
        rho = self._rho(b.pc_vec)
        Q_L = -ca.dot(n1, _nr(thC))
        P_L = -ca.dot(n1, _t(thC))
        R_C = -eps * Q_L  # eq. (27): shear vanishes on the contact
        T_C = mu * R_C
        P_CR = P_L - T_C  # eq. (28)
        thD = thC - dth
        P_DL = P_CR * ca.exp(-eps * mu * dth)  # capstan law, eq. (33)-(35)
        T_D = mu * R_D
        P_DR = P_DL - T_D  # eq. (36)
        n2 = -P_DR * _t(thD) - eps * R_D * _nr(thD)  # eq. (37)-(38)
        WD = self.sx(thD, b.pc_vec)
        return {
            "R_C": R_C,
            "T_C": T_C,
            "T_D": T_D,
            "theta_D": thD,
            "u_D": thD,
            "kappa_D": WD["kappa"],
            "length": rho * dth,  # eq. (43)
            "q_min": ca.fmin(eps * P_CR, eps * P_DL) / rho,  # q = eps P / rho, monotone along C-D
            "n2": n2,
            "start_D": ca.vertcat(thD, WD["x"], WD["y"], WD["kappa"]),
        }

    def seed_line(self, v: dict, shape, channel) -> dict:
        v = dict(v)
        rho = float(self._rho(channel.p))
        if not math.isfinite(v.get("theta_D", math.nan)) or v["theta_D"] >= v["theta_C"]:
            v["theta_D"] = v["theta_C"] - 1e-3 / rho
            v["s_C"] = v["s_C"] - 0.5e-3
        v["s_D"] = v["s_C"] + rho * (v["theta_C"] - v["theta_D"])
        if abs(v["R_D"]) < 1e-12 and math.isfinite(v.get("R_C", math.nan)):
            v["R_D"] = 0.5 * v["R_C"]
        return v

    def line_guess(self, v: dict, shape, channel, nodes: int) -> dict:
        return {"dtheta_CD": v["theta_C"] - v["theta_D"]}

    def line_extent(self, v: dict) -> float:
        return v["theta_C"] - v["theta_D"]


def _t(th):
    return ca.vertcat(ca.cos(th), ca.sin(th))


def _nr(th):
    return ca.vertcat(ca.sin(th), -ca.cos(th))


def unwrap_to(angle: np.ndarray | float, reference: float) -> np.ndarray | float:
    """``angle`` shifted by a multiple of 2 pi to lie within pi of ``reference``."""
    return angle - 2 * math.pi * np.round((np.asarray(angle) - reference) / (2 * math.pi))
