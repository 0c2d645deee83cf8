"""Validated, frozen input objects: channel, friction, discretisation, solver options.

Every constructor checks its values and raises :class:`ValueError` naming the value received,
the range expected and the unit (house style point 2).
"""

from __future__ import annotations

from dataclasses import dataclass

from .validation import check_finite
from .validation import check_range as _check_range

__all__ = [
    "CircularChannel",
    "Friction",
    "Discretisation",
    "SolverOptions",
    "Wall",
    "check_finite",
]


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


# The channel classes live in elastica_nlp.channels; the circle and the wall sides are re-exported
# here, where they were first defined.
from .channels import CircularChannel, Wall  # noqa: E402
