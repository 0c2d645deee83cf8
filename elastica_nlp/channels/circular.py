"""The paper's circular channel (Liu & Chen 2012, Fig. 1) through the channel interface.

Everything specific to the circle lives here: the closed forms of the walls (parametrised by the
tangent angle, eq. 16-17, 39-40), the clamps at +-psi/2 (eq. 10-15), the mid-radius reference arc
(s_B0 = psi (1+eta)/2), the clearance as a distance from the centre O, the clamp threshold
cot(psi/2), the taut string under unbounded tension and the paper's parameters in summaries. The
expressions are written exactly as before the channel refactor, so that the circle stays
bit-identical (tests/test_circle_guard.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .._validate import check_range as _check_range
from .base import Channel, ClampPose, parabola_vertex, register
from .fields import check_keys, number
from .taut import TensionLimit
from .walls import ArcWall, Wall

__all__ = ["CircularChannel", "PSI_RANGE_REASON"]

#: Why the span angle must stay below 180 deg (the message of a rejected psi).
PSI_RANGE_REASON = (
    "the clamps hold the rod at tangent angles +-psi/2 to the chord AB; at psi = 180 deg both are "
    "perpendicular to it, so an axial force at A has no component along AB and the symmetric free rod "
    "would need an infinite force along the chord (F_A / cos(psi/2)); beyond 180 deg its sign and that "
    "of the clamp-friction threshold cot(psi/2) reverse. The model (Liu & Chen 2012) holds for "
    "0 < psi < 180 deg"
)


def _centre(p):
    psi, eta = p[0], p[1]
    return 0.5 * (1 + eta) * ca.sin(psi / 2), -0.5 * (1 + eta) * ca.cos(psi / 2)


def _span(p):
    """The wall between the clamps' angular positions (the parameter is the tangent angle, which
    decreases along the running direction)."""
    return (-0.5 * float(p[0]), 0.5 * float(p[0]))


_OUTER = ArcWall(_centre, lambda p: 1.0, Wall.OUTER, _span)
_INNER = ArcWall(_centre, lambda p: p[1], Wall.INNER, _span)


@register
@dataclass(frozen=True)
class CircularChannel(Channel):
    """The paper's circular channel, dimensionless (outer radius 1).

    Parameters
    ----------
    psi : float
        Span angle [rad], in (0, pi), i.e. (0, 180) deg: see :data:`PSI_RANGE_REASON`. Use
        :meth:`from_degrees` to give degrees.
    eta : float
        Radius ratio r_i/r_o [-], in (0, 1).
    """

    psi: float
    eta: float

    kind = "circular"
    parameter_names = ("psi", "eta")

    def __post_init__(self) -> None:
        psi = _check_range("psi", self.psi, 0.0, math.pi, "rad", why=PSI_RANGE_REASON)
        eta = _check_range("eta", self.eta, 0.0, 1.0, "dimensionless, r_i/r_o")
        object.__setattr__(self, "psi", psi)
        object.__setattr__(self, "eta", eta)

    @classmethod
    def from_degrees(cls, psi_deg: float, eta: float) -> CircularChannel:
        """Build from a span angle in degrees [deg], in (0, 180).

        The channel remembers ``psi_deg`` as given, so that results echo the user's 120 rather
        than ``math.degrees(math.radians(120)) = 119.99999999999999``.
        """
        psi_deg = _check_range("psi_deg", psi_deg, 0.0, 180.0, "deg", why=PSI_RANGE_REASON)
        channel = cls(psi=math.radians(psi_deg), eta=eta)
        # not a dataclass field: equality, hashing and the state files depend on psi alone
        object.__setattr__(channel, "_psi_deg", psi_deg)
        return channel

    # -- channel interface -------------------------------------------------------------------------
    def parameters(self) -> tuple[float, ...]:
        return (self.psi, self.eta)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "psi_deg": self.psi_deg, "eta": self.eta}

    def identity(self) -> dict:
        """What a saved state compares: the exact span angle in radians and eta."""
        return {"kind": self.kind, "psi": self.psi, "eta": self.eta}

    @classmethod
    def from_dict(cls, d: dict) -> CircularChannel:
        """Build from ``{"kind": "circular", "psi_deg": [deg], "eta": [-]}`` (:meth:`to_dict`)."""
        check_keys(d, "circular", required={"psi_deg", "eta"})
        return cls.from_degrees(
            number("psi_deg", d["psi_deg"], "deg"), number("eta", d["eta"], "dimensionless, r_i/r_o")
        )

    @property
    def label(self) -> str:
        return f"circular, psi = {self.psi_deg:g} deg, eta = {self.eta:g}"

    def wall(self, side: Wall):
        return _OUTER if Wall(side) is Wall.OUTER else _INNER

    def wall_name(self, wall: Wall) -> str:
        """The paper's names, "outer" or "inner" (its left wall is the outer one)."""
        return Wall(wall).value

    def clamps_sx(self, p) -> tuple:
        psi, eta = p[0], p[1]
        return (0, 0, psi / 2, (1 + eta) * ca.sin(psi / 2), 0, -psi / 2)

    def s_b0_sx(self, p):
        return 0.5 * p[0] * (1 + p[1])

    # -- closed forms (numeric) ----------------------------------------------------------------------
    @property
    def psi_deg(self) -> float:
        """Span angle [deg]: the value given to :meth:`from_degrees`, else degrees(psi)."""
        given = self.__dict__.get("_psi_deg")
        return given if given is not None else math.degrees(self.psi)

    def radius(self, wall: Wall) -> float:
        """Wall radius rho [-]: 1 for the outer wall, eta for the inner wall."""
        return 1.0 if Wall(wall) is Wall.OUTER else self.eta

    @property
    def centre(self) -> tuple[float, float]:
        """Channel centre O."""
        h = 0.5 * (1.0 + self.eta)
        return (h * math.sin(self.psi / 2), -h * math.cos(self.psi / 2))

    @property
    def clamp_a(self) -> ClampPose:
        return ClampPose(0.0, 0.0, self.psi / 2)

    @property
    def clamp_b(self) -> ClampPose:
        """Pose of clamp B (eq. 13-15)."""
        return ClampPose((1.0 + self.eta) * math.sin(self.psi / 2), 0.0, -self.psi / 2)

    @property
    def s_b0(self) -> float:
        """Length of the initial mid-radius arc, psi (1+eta)/2 [-]."""
        return 0.5 * self.psi * (1.0 + self.eta)

    @property
    def m0(self) -> float:
        """Moment of the initial mid-radius arc, -2/(1+eta) [-]."""
        return -2.0 / (1.0 + self.eta)

    @property
    def clamp_threshold(self) -> float:
        """cot(psi/2): the free rod's |P_B|/|Q_B| (docs/model.md, "Clamp B friction"; Figs 9-11)."""
        return 1.0 / math.tan(self.psi / 2)

    def wall_point(self, phi: float, wall: Wall) -> tuple[float, float]:
        """Point of ``wall`` at angular position ``phi`` [rad] (eq. 16-17)."""
        ox, oy = self.centre
        rho = self.radius(wall)
        return (ox - rho * math.sin(phi), oy + rho * math.cos(phi))

    def reference_shape(self, s) -> np.ndarray:
        """The mid-radius arc: theta = psi/2 - s/r0, r = O + r0 (-sin theta, cos theta)."""
        r0 = 0.5 * (1 + self.eta)
        ox, oy = self.centre
        th = self.psi / 2 - np.asarray(s) / r0
        return np.stack([th, ox - r0 * np.sin(th), oy + r0 * np.cos(th), np.full_like(th, -1 / r0)])

    def project(self, x, y, side: Wall) -> tuple[np.ndarray, np.ndarray]:
        """Tangent angle of the closest wall point and the clearance |r - O| distance form."""
        x = np.atleast_1d(np.asarray(x, float))
        y = np.atleast_1d(np.asarray(y, float))
        ox, oy = self.centre
        # W(phi) = O + rho(-sin phi, cos phi): the closest point has (-sin phi, cos phi) along r - O
        phi = np.arctan2(-(x - ox), y - oy)
        return phi, self.clearance(x, y, side)

    def clearance(self, x, y, side: Wall):
        """1 - |r - O| (outer wall) or |r - O| - eta (inner wall)."""
        ox, oy = self.centre
        if np.ndim(x) == 0:
            d = math.hypot(float(x) - ox, float(y) - oy)
        else:
            d = np.hypot(np.asarray(x, float) - ox, np.asarray(y, float) - oy)
        return (1.0 - d) if Wall(side) is Wall.OUTER else (d - self.eta)

    def clearance_minima(self, x, y, side: Wall, ends) -> np.ndarray:
        """:meth:`clearance` at every point (the closed form costs less than a screen)."""
        return np.asarray(self.clearance(np.asarray(x, float), np.asarray(y, float), side), dtype=float)

    def closest_approach(self, shape, side: Wall, s_B: float) -> tuple[float, float]:
        """Farthest from O (outer wall) or nearest (inner) of 401 samples; the wall parameter is the
        rod's tangent angle there."""
        ox, oy = self.centre
        s = np.linspace(0.0, s_B, 401)
        st = np.asarray(shape(s))
        d = np.hypot(st[1] - ox, st[2] - oy)
        k = int(np.argmax(d)) if Wall(side) is Wall.OUTER else int(np.argmin(d))
        return float(s[k]), float(st[0, k])

    def touch_point(self, sh, side: Wall) -> float:
        """Distance from O on the fine grid, refined by a parabola through the neighbours."""
        ox, oy = self.centre
        d = np.hypot(sh.x - ox, sh.y - oy)
        k = int(np.argmax(d)) if Wall(side) is Wall.OUTER else int(np.argmin(d))
        return parabola_vertex(sh.s, d, k)

    @property
    def clamp_threshold_formula(self) -> str:
        return "cot(psi/2)"

    @property
    def paper_fields(self) -> dict:
        return {"psi_deg": self.psi_deg, "eta": self.eta}

    def taut_string(self) -> TensionLimit:
        """The taut string in closed form: the tangent from each clamp to the inner circle of radius
        eta when the chord AB passes inside it, d = (1+eta)/2 cos(psi/2) < eta, at the angle
        alpha = arccos(2 eta/(1+eta)) to the clamp axis, else the chord, alpha = psi/2
        (docs/model.md, "No maximal insertion: the clamp ratio at large force")."""
        psi, eta = self.psi, self.eta
        r = 0.5 * (1.0 + eta)
        d = r * math.cos(psi / 2)
        if d < eta:
            alpha = math.acos(eta / r)
            # two tangents from the clamps and the wrap between the tangent points (angle
            # arccos(eta / r) = alpha from each clamp's radius)
            length = 2.0 * math.sqrt(r * r - eta * eta) + eta * (psi - 2.0 * alpha)
            return TensionLimit(1.0 / math.tan(alpha), alpha, "inner wall", length)
        return TensionLimit(1.0 / math.tan(psi / 2), psi / 2, "chord", 2.0 * r * math.sin(psi / 2))

    def check(self) -> None:
        """The circle is valid by construction (psi and eta checked in ``__post_init__``)."""

    def check_discretisation(self, nodes: int) -> None:
        """Any grid of >= 2 nodes follows the circle (constant curvature, closed-form line contact)."""
