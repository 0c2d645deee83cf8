"""Validated, frozen input objects: channel, friction, discretisation, solver options.

Every constructor checks its values and raises :class:`ValueError` naming the value received,
the range expected and the unit.
"""

from __future__ import annotations

from dataclasses import dataclass

from .._validate import check_bool, check_count, check_finite
from .._validate import check_range as _check_range

__all__ = [
    "CircularChannel",
    "Friction",
    "Discretisation",
    "SolverOptions",
    "Wall",
    "check_finite",
    "MAX_NODES",
    "MAX_SUBSTEPS",
    "MAX_MU_WALL",
    "MAX_MU_CLAMP",
    "PSI_RANGE_REASON",
]

#: Largest shooting intervals per segment. The default 32 x 4 grid is accurate to ~1e-9 at the
#: paper's forces and the error falls like (nodes * substeps)^-4: at 128 nodes it is ~3e-12 and
#: from ~256 on the verification sees only round-off (~1e-10), while one cold solve of a point
#: contact takes ~20 s at 512 nodes and ~50 s at 1024 (measured on one core). 512 leaves room
#: for the stepper's refinement under large forces (4 x the requested nodes, then 4 x the
#: substeps, then nodes up to this bound).
MAX_NODES = 512
#: Largest RK4 steps per shooting interval: 32 x 32 is already ~1e-13 accurate; the symbolic
#: interval grows linearly with substeps (one cold solve ~20 s at 32 x 64).
MAX_SUBSTEPS = 32
#: Largest wall friction coefficient mu_l [-]. Guidewire and catheter materials on vessel walls or
#: tubing have mu_l < 1; along a sliding line contact the axial force changes by the capstan factor
#: exp(mu_l dtheta) (Liu & Chen 2012, eq. 33-35), 4e13 at mu_l = 10 over a bend of pi rad: beyond the
#: solver's relative tolerance of 1e-12 the smaller force is round-off.
MAX_MU_WALL = 10.0
#: Largest clamp friction coefficient mu_B [-]: a clamp that never slips. 1e12 exceeds the free rod's
#: |P_B|/|Q_B| = cot(psi/2) for any psi above 1e-10 deg and the |P_B|/|Q_B| every path reaches before
#: it ends (155 on the paper's circle, where the path ends at F_A = 789); at mu_B = 1e16 Ipopt no
#: longer converged, and at 1e308 the clamp's friction condition mu_B |Q_B| - |P_B| overflowed and
#: Ipopt stalled.
MAX_MU_CLAMP = 1e12


@dataclass(frozen=True)
class Friction:
    """Coulomb friction coefficients.

    Parameters
    ----------
    mu_wall : float
        Wall friction coefficient mu_l [-], in [0, :data:`MAX_MU_WALL`] = [0, 10].
    mu_clamp : float
        Static friction coefficient of the output clamp B, mu_B [-], in
        [0, :data:`MAX_MU_CLAMP`] = [0, 1e12] (1e12: B never slips).
    """

    mu_wall: float = 0.0
    mu_clamp: float = 1.0

    def __post_init__(self) -> None:
        for name, hi, why in (
            ("mu_wall", MAX_MU_WALL, "the capstan factor exp(mu_wall dtheta) of a sliding contact would be "
             "beyond the solver's resolution"),
            ("mu_clamp", MAX_MU_CLAMP, f"mu_clamp = {MAX_MU_CLAMP:g} already means that clamp B never slips"),
        ):  # fmt: skip
            v = check_finite(name, getattr(self, name), "dimensionless")
            if v < 0:
                raise ValueError(f"{name} must be >= 0 [dimensionless], got {v!r}")
            if v > hi:
                raise ValueError(f"{name} must be <= {hi:g} [dimensionless], got {v!r}: {why}")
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
    newton : bool
        Solve the square system of a fixed active set by Newton's method first (Ipopt remains the
        fallback and decides undetermined friction modes); False: Ipopt only.
    """

    tol: float = 1e-12
    max_iter: int = 100
    verify_tol: float = 1e-6
    complementarity_relax: float = 1e-11
    print_level: int = 0
    newton: bool = True

    def __post_init__(self) -> None:
        for name, hi in (("tol", 1e-2), ("verify_tol", 1.0), ("complementarity_relax", 1e-2)):
            v = _check_range(
                name, getattr(self, name), 0.0, hi, "dimensionless", hi_open=name == "verify_tol"
            )
            object.__setattr__(self, name, v)
        object.__setattr__(self, "max_iter", check_count("max_iter", self.max_iter, 1))
        object.__setattr__(self, "print_level", check_count("print_level", self.print_level, 0, 12))
        object.__setattr__(self, "newton", check_bool("newton", self.newton))

    def to_dict(self) -> dict:
        return {
            "tol": self.tol,
            "max_iter": self.max_iter,
            "verify_tol": self.verify_tol,
            "complementarity_relax": self.complementarity_relax,
            "print_level": self.print_level,
            "newton": self.newton,
        }


# The channel classes live in elastica_nlp.channels; the circle, the wall sides and the span-angle
# rule are re-exported here, where they were first defined.
from ..channels import CircularChannel, Wall  # noqa: E402
from ..channels.circular import PSI_RANGE_REASON  # noqa: E402
