"""Validated, frozen input objects: channel, friction, discretisation, solver options.

Every constructor checks its values and raises :class:`ValueError` naming the value received,
the range expected and the unit (house style point 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from ._validate import check_count, check_finite

__all__ = [
    "CircularChannel",
    "Friction",
    "Discretisation",
    "SolverOptions",
    "Wall",
    "check_finite",
    "MAX_NODES",
    "MAX_SUBSTEPS",
    "PSI_RANGE_REASON",
]

#: Why the span angle must stay below 180 deg (the message of a rejected psi).
PSI_RANGE_REASON = (
    "the clamps hold the rod at tangent angles +-psi/2 to the chord AB; at psi = 180 deg both are "
    "perpendicular to it, so an axial force at A has no component along AB and the symmetric free rod "
    "would need an infinite force along the chord (F_A / cos(psi/2)); beyond 180 deg its sign and that "
    "of the clamp-friction threshold cot(psi/2) reverse. The model (Liu & Chen 2012) holds for "
    "0 < psi < 180 deg"
)

#: Largest shooting intervals per segment. The default 32 x 4 grid is accurate to ~1e-9 at the
#: paper's forces and the error falls like (nodes * substeps)^-4: at 128 nodes it is ~3e-12 and
#: from ~256 on the verification sees only round-off (~1e-10), while one cold solve of a point
#: contact takes ~20 s at 512 nodes and ~50 s at 1024 (measured on one core). 512 leaves room
#: for the stepper's refinement under large forces (it refines up to 4 x the requested nodes,
#: never beyond this bound).
MAX_NODES = 512
#: Largest RK4 steps per shooting interval: 32 x 32 is already ~1e-13 accurate; the symbolic
#: interval grows linearly with substeps (one cold solve ~20 s at 32 x 64).
MAX_SUBSTEPS = 32


def _check_range(
    name: str,
    value: object,
    lo: float,
    hi: float,
    unit: str,
    *,
    lo_open: bool = True,
    hi_open: bool = True,
    why: str = "",
) -> float:
    v = check_finite(name, value, unit)
    below = v <= lo if lo_open else v < lo
    above = v >= hi if hi_open else v > hi
    if below or above:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        tail = f": {why}" if why and above else ""
        raise ValueError(f"{name} must lie in {lb}{lo:g}, {hi:g}{rb} [{unit}], got {v!r}{tail}")
    return v


class Wall(str, Enum):
    """Channel wall. ``eps`` is the sign of the wall's push along the rod's right normal."""

    OUTER = "outer"
    INNER = "inner"

    @property
    def eps(self) -> int:
        return 1 if self is Wall.OUTER else -1


@dataclass(frozen=True)
class CircularChannel:
    """The paper's circular channel (Liu & Chen 2012, Fig. 1), dimensionless (outer radius 1).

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

    @property
    def psi_deg(self) -> float:
        """Span angle [deg]: the value given to :meth:`from_degrees`, else degrees(psi)."""
        given = self.__dict__.get("_psi_deg")
        return given if given is not None else math.degrees(self.psi)

    def to_dict(self) -> dict:
        """What identifies the channel, with its ``kind`` (other channel shapes may follow)."""
        return {"kind": "circular", "psi": self.psi, "eta": self.eta}

    def radius(self, wall: Wall) -> float:
        """Wall radius rho [-]: 1 for the outer wall, eta for the inner wall."""
        return 1.0 if Wall(wall) is Wall.OUTER else self.eta

    @property
    def centre(self) -> tuple[float, float]:
        """Channel centre O."""
        h = 0.5 * (1.0 + self.eta)
        return (h * math.sin(self.psi / 2), -h * math.cos(self.psi / 2))

    @property
    def clamp_b(self) -> tuple[float, float]:
        """Position of clamp B (eq. 13-14)."""
        return ((1.0 + self.eta) * math.sin(self.psi / 2), 0.0)

    @property
    def s_b0(self) -> float:
        """Length of the initial mid-radius arc, psi (1+eta)/2 [-]."""
        return 0.5 * self.psi * (1.0 + self.eta)

    @property
    def m0(self) -> float:
        """Moment of the initial mid-radius arc, -2/(1+eta) [-]."""
        return -2.0 / (1.0 + self.eta)

    def wall_point(self, phi: float, wall: Wall) -> tuple[float, float]:
        """Point of ``wall`` at angular position ``phi`` [rad] (eq. 16-17)."""
        ox, oy = self.centre
        rho = self.radius(wall)
        return (ox - rho * math.sin(phi), oy + rho * math.cos(phi))


@dataclass(frozen=True)
class Friction:
    """Coulomb friction coefficients.

    Parameters
    ----------
    mu_wall : float
        Wall friction coefficient mu_l [-], >= 0.
    mu_clamp : float
        Static friction coefficient of the output clamp B, mu_B [-], >= 0.
    """

    mu_wall: float = 0.0
    mu_clamp: float = 1.0

    def __post_init__(self) -> None:
        for name in ("mu_wall", "mu_clamp"):
            v = check_finite(name, getattr(self, name), "dimensionless")
            if v < 0:
                raise ValueError(f"{name} must be >= 0 [dimensionless], got {v!r}")
            object.__setattr__(self, name, v)

    def to_dict(self) -> dict:
        return {"mu_wall": self.mu_wall, "mu_clamp": self.mu_clamp}


@dataclass(frozen=True)
class Discretisation:
    """Multiple-shooting discretisation.

    Parameters
    ----------
    nodes : int
        Shooting intervals per free rod segment, in [2, :data:`MAX_NODES`] = [2, 512].
    substeps : int
        Classical Runge-Kutta (order 4) steps inside each shooting interval, in
        [1, :data:`MAX_SUBSTEPS`] = [1, 32].

    Notes
    -----
    Python or numpy integers are accepted. The upper bounds are where a finer grid stops
    paying: see :data:`MAX_NODES` for the measured accuracy and cost.
    """

    nodes: int = 32
    substeps: int = 4

    def __post_init__(self) -> None:
        why = "finer grids gain nothing over the solver's round-off and take minutes per solve"
        object.__setattr__(self, "nodes", check_count("nodes", self.nodes, 2, MAX_NODES, why=why))
        object.__setattr__(self, "substeps", check_count("substeps", self.substeps, 1, MAX_SUBSTEPS, why=why))

    def to_dict(self) -> dict:
        return {"nodes": self.nodes, "substeps": self.substeps}

    @property
    def order(self) -> int:
        """Order of the fixed-step integrator (classical RK4)."""
        return 4


@dataclass(frozen=True)
class SolverOptions:
    """Ipopt and verification settings.

    Parameters
    ----------
    tol : float
        Ipopt convergence tolerance, in (0, 1e-2].
    max_iter : int
        Ipopt iteration limit per solve.
    verify_tol : float
        Largest accepted residual in the independent verification [-] (lengths, angles and
        dimensionless forces alike).
    complementarity_relax : float
        Relaxation tau of the complementarity products d*a <= tau in the deciding solve.
    print_level : int
        Ipopt print level (0 silent ... 12).
    """

    tol: float = 1e-12
    max_iter: int = 100
    verify_tol: float = 1e-6
    complementarity_relax: float = 1e-11
    print_level: int = 0

    def __post_init__(self) -> None:
        for name, hi in (("tol", 1e-2), ("verify_tol", 1.0), ("complementarity_relax", 1e-2)):
            v = _check_range(
                name, getattr(self, name), 0.0, hi, "dimensionless", hi_open=name == "verify_tol"
            )
            object.__setattr__(self, name, v)
        object.__setattr__(self, "max_iter", check_count("max_iter", self.max_iter, 1))
        object.__setattr__(self, "print_level", check_count("print_level", self.print_level, 0, 12))

    def to_dict(self) -> dict:
        return {
            "tol": self.tol,
            "max_iter": self.max_iter,
            "verify_tol": self.verify_tol,
            "complementarity_relax": self.complementarity_relax,
            "print_level": self.print_level,
        }
