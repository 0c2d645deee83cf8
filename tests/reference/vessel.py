"""Vessels: a channel, the two clamps and the reference length L_ref.

Dimensionless as the library (docs/model.md, "Dimensionless variables (eq. 4-5)"): lengths in r_o, EI = 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .geometry import Channel, Narrowing, Segment

__all__ = ["Pose", "Vessel", "vessel_circle", "vessel_s_bend", "vessel_stenosis", "reference_length"]


@dataclass(frozen=True)
class Pose:
    """A clamp: position (x, y) [r_o] and tangent angle theta [rad] in the running direction A -> B."""

    x: float
    y: float
    theta: float

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.x, self.y, self.theta)):
            raise ValueError(
                f"Pose = ({self.x!r}, {self.y!r}, {self.theta!r}): expected finite x, y [r_o], theta [rad]"
            )


@dataclass(frozen=True)
class Vessel:
    """What the reference needs: the walls, the clamps and the reference length.

    Parameters
    ----------
    channel : Channel
        Centreline and half-width; its left and right walls bound the rod's centreline.
    clamp_a, clamp_b : Pose
        Clamp A (input) and clamp B (output).
    l_ref : float
        Rod length at Delta_l = 0 [r_o]; the rod length is L = l_ref + Delta_l.
    name : str
        A label for tables.
    """

    channel: Channel
    clamp_a: Pose
    clamp_b: Pose
    l_ref: float
    name: str = "vessel"

    def __post_init__(self) -> None:
        chord = math.hypot(self.clamp_b.x - self.clamp_a.x, self.clamp_b.y - self.clamp_a.y)
        if not (math.isfinite(self.l_ref) and self.l_ref > chord):
            raise ValueError(
                f"Vessel l_ref = {self.l_ref!r}: expected a length above the chord AB = {chord!r} [r_o]"
            )

    def length(self, dl: float) -> float:
        """Rod length L = l_ref + Delta_l [r_o]."""
        return self.l_ref + dl


def reference_length(channel: Channel, a: Pose, b: Pose) -> float:
    """L_ref: the force-free arc's length where the clamps mirror each other about AB, else the centreline's.

    The arc through A and B tangent to A's direction turns by -2 beta, beta = theta_A - theta_AB;
    it is tangent to B's direction iff theta_B - theta_AB = -beta (the mirror image), and then its
    length is beta |AB| / sin(beta) (the paper's circle: psi (1 + eta) / 2).
    """
    dx, dy = b.x - a.x, b.y - a.y
    chord = math.hypot(dx, dy)
    t_ab = math.atan2(dy, dx)
    beta = _wrap(a.theta - t_ab)
    if abs(_wrap(b.theta - t_ab) + beta) < 1e-12:
        return chord if beta == 0 else beta * chord / math.sin(beta)
    return channel.length


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _vessel(channel: Channel, name: str) -> Vessel:
    xb, yb, tb = channel.end()
    a = Pose(channel.start[0], channel.start[1], channel.heading)
    b = Pose(xb, yb, tb)
    return Vessel(channel, a, b, reference_length(channel, a, b), name)


def vessel_circle(psi_deg: float = 150.0, eta: float = 0.8) -> Vessel:
    """The paper's circular channel (Liu & Chen 2012, eq. 10-17; docs/model.md, "Geometry").

    Walls of radius 1 (outer = left) and eta (inner = right) about
    O = ((1 + eta)/2 sin(psi/2), -(1 + eta)/2 cos(psi/2)); A = (0, 0) with theta_A = psi/2,
    B = ((1 + eta) sin(psi/2), 0) with theta_B = -psi/2; L_ref = psi (1 + eta)/2.
    """
    if not (math.isfinite(psi_deg) and 0 < psi_deg < 180):
        raise ValueError(f"psi_deg = {psi_deg!r}: expected 0 < psi < 180 [deg]")
    if not (math.isfinite(eta) and 0 < eta < 1):
        raise ValueError(f"eta = {eta!r}: expected 0 < eta < 1 (inner over outer radius)")
    psi = math.radians(psi_deg)
    radius = (1 + eta) / 2
    channel = Channel((0.0, 0.0), psi / 2, (Segment(radius * psi, -1 / radius),), (1 - eta) / 2)
    return _vessel(channel, f"circle psi={psi_deg:g} eta={eta:g}")


def vessel_s_bend(
    radii: tuple[float, float] = (1.5, 1.2),
    turns_deg: tuple[float, float] = (-60.0, 120.0),
    heading_deg: float = 60.0,
    half_width: float = 0.1,
) -> Vessel:
    """Issue 16's S-bend: arcs of ``radii`` turning by ``turns_deg`` from (0, 0), joined tangentially.

    Clamps at the two ends of the centreline, tangent to it; L_ref = the centreline's length
    (the clamps do not mirror each other, so the rod is loaded at Delta_l = 0).
    """
    if len(radii) != len(turns_deg) or not radii:
        raise ValueError(
            f"radii = {radii!r}, turns_deg = {turns_deg!r}: expected two sequences of one length"
        )
    segments = tuple(Segment.arc(r, t) for r, t in zip(radii, turns_deg, strict=True))
    channel = Channel((0.0, 0.0), math.radians(heading_deg), segments, half_width)
    return _vessel(channel, "s-bend")


def vessel_stenosis(
    psi_deg: float = 150.0,
    radius: float = 0.9,
    half_width: float = 0.1,
    at: float = 0.5,
    depth: float = 0.3,
    length: float = 0.3,
) -> Vessel:
    """A bend of centreline ``radius`` and span ``psi_deg`` with a Gaussian narrowing.

    The centreline is O + R (sin u, cos u), u from -psi/2 (A) to +psi/2 (B),
    O = (R sin(psi/2), -R cos(psi/2)); the half-width is
    h(u) = h0 (1 - depth exp(-((u - u_l)/length)^2)) with u_l = at psi/2 and ``length`` in rad of u.
    (In arc length: centre R (u_l + psi/2), width R length.)
    """
    if not (math.isfinite(psi_deg) and 0 < psi_deg < 180):
        raise ValueError(f"psi_deg = {psi_deg!r}: expected 0 < psi < 180 [deg]")
    if not (math.isfinite(at) and -1 <= at <= 1):
        raise ValueError(f"at = {at!r}: expected a fraction of psi/2 in [-1, 1]")
    if not (math.isfinite(length) and length > 0):
        raise ValueError(f"length = {length!r}: expected a width > 0 [rad of the centreline angle]")
    psi = math.radians(psi_deg)
    narrowing = Narrowing(radius * (at * psi / 2 + psi / 2), depth, radius * length)
    channel = Channel((0.0, 0.0), psi / 2, (Segment(radius * psi, -1 / radius),), half_width, (narrowing,))
    return _vessel(channel, f"stenosis at={at:g} depth={depth:g} length={length:g}")
