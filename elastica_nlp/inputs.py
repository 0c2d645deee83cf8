"""Validated, frozen input objects: channel, friction, discretisation, solver options.

Every constructor checks its values and raises :class:`ValueError` naming the value received,
the range expected and the unit (house style point 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

__all__ = [
    "CircularChannel",
    "Friction",
    "Discretisation",
    "SolverOptions",
    "Wall",
    "check_finite",
]


def check_finite(name: str, value: object, unit: str = "dimensionless") -> float:
    """Return ``value`` as a float, or raise ``ValueError`` if it is not a finite real number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(value, "__float__"):
        raise ValueError(f"{name} must be a finite real number [{unit}], got {value!r}")
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite real number [{unit}], got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite real number [{unit}], got {v!r}")
    return v


def _check_range(
    name: str, value: object, lo: float, hi: float, unit: str, *, lo_open: bool = True, hi_open: bool = True
) -> float:
    v = check_finite(name, value, unit)
    below = v <= lo if lo_open else v < lo
    above = v >= hi if hi_open else v > hi
    if below or above:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise ValueError(f"{name} must lie in {lb}{lo:g}, {hi:g}{rb} [{unit}], got {v!r}")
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
        Span angle [rad], in (0, 2*pi). Use :meth:`from_degrees` to give degrees.
    eta : float
        Radius ratio r_i/r_o [-], in (0, 1).
    """

    psi: float
    eta: float

    def __post_init__(self) -> None:
        psi = _check_range("psi", self.psi, 0.0, 2 * math.pi, "rad")
        eta = _check_range("eta", self.eta, 0.0, 1.0, "dimensionless, r_i/r_o")
        object.__setattr__(self, "psi", psi)
        object.__setattr__(self, "eta", eta)

    @classmethod
    def from_degrees(cls, psi_deg: float, eta: float) -> CircularChannel:
        """Build from a span angle in degrees [deg], in (0, 360)."""
        psi_deg = _check_range("psi_deg", psi_deg, 0.0, 360.0, "deg")
        return cls(psi=math.radians(psi_deg), eta=eta)

    @property
    def psi_deg(self) -> float:
        return math.degrees(self.psi)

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


@dataclass(frozen=True)
class Discretisation:
    """Multiple-shooting discretisation.

    Parameters
    ----------
    nodes : int
        Shooting intervals per free rod segment (>= 2).
    substeps : int
        Classical Runge-Kutta (order 4) steps inside each shooting interval (>= 1).
    """

    nodes: int = 32
    substeps: int = 4

    def __post_init__(self) -> None:
        for name, lo in (("nodes", 2), ("substeps", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise ValueError(f"{name} must be an integer >= {lo} [count], got {v!r}")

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
        _check_range("tol", self.tol, 0.0, 1e-2, "dimensionless", hi_open=False)
        _check_range("verify_tol", self.verify_tol, 0.0, 1.0, "dimensionless")
        _check_range(
            "complementarity_relax", self.complementarity_relax, 0.0, 1e-2, "dimensionless", hi_open=False
        )
        for name, lo in (("max_iter", 1), ("print_level", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise ValueError(f"{name} must be an integer >= {lo} [count], got {v!r}")
