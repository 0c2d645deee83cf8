"""One equilibrium: stage 1 finds the contact set, stage 2 computes it; and continuation on one set."""

from __future__ import annotations

import numpy as np

from ._blas import one_blas_thread
from .equilibrium import Equilibrium, Region
from .refine import SolveError, problem
from .transitions import after, placements_of, violated
from .uniform import Placement, solve_uniform
from .vessel import Vessel

__all__ = ["solve", "solve_set", "continue_to", "DEFAULT_N", "UNIFORM_N"]

#: LGL intervals per free piece (N = 24 and 32 agree to ~1e-13 on the circle's line contacts)
DEFAULT_N = 32
#: elements of the stage-1 mesh
UNIFORM_N = 400


def solve_set(
    vessel: Vessel,
    dl: float,
    regions: tuple[Region, ...],
    theta_of_s,
    placements: list[Placement] | tuple[Placement, ...],
    *,
    n: int = DEFAULT_N,
) -> Equilibrium:
    """Stage 2 for a given contact set from a guess (theta(s) and the regions' placements)."""
    pr = problem(vessel, tuple(regions), n)
    length = vessel.length(dl)
    x0 = pr.pack(theta_of_s, tuple(placements), length)
    x, lam, it = pr.solve(length, x0)
    return pr.equilibrium(dl, x, lam, it)


@one_blas_thread
def solve(
    vessel: Vessel, dl: float, *, n: int = DEFAULT_N, uniform_n: int = UNIFORM_N, guess=None
) -> Equilibrium:
    """The equilibrium at Delta_l = ``dl`` with B stuck and frictionless walls.

    Stage 1 (:func:`reference.uniform.solve_uniform`) finds the contact set as the active set of
    the uniform-mesh minimiser; stage 2 (:mod:`reference.refine`) refines it with the contact
    points as unknowns. If the refined state violates an indicator (a penetration the coarse mesh
    missed, a point contact whose curvature margin is negative, ...), the set is corrected as the
    indicator says (:func:`reference.transitions.after`) and solved again, at most 6 times.

    Parameters
    ----------
    vessel : Vessel
    dl : float
        Delta_l [r_o] (> 0 pushed in).
    n : int
        LGL intervals per free piece.
    uniform_n : int
        Elements of the stage-1 mesh.
    guess : callable, optional
        ``guess(s) -> (theta, x, y)`` for stage 1.

    Returns
    -------
    Equilibrium
    """
    us = solve_uniform(vessel, dl, n=uniform_n, guess=guess)
    if not us.success:
        raise SolveError(f"stage 1 at Delta_l = {dl!r}: Ipopt {us.message}")
    placements = list(us.placements())
    theta = us.theta_at
    tried = []
    for attempt in range(7):
        regions = tuple(Region(p.side, p.line) for p in placements)
        tried.append(regions)
        try:
            eq = solve_set(vessel, dl, regions, theta, placements, n=n)
        except SolveError:
            if attempt:
                raise
            # the discrete rod can lift off over several nodes inside a line contact's end under
            # a large R_C: read stage 1 with runs up to 3 % of the rod apart as one region
            placements, theta = list(us.placements(merge=0.03)), us.theta_at
            continue
        bad = violated(eq)
        if not bad:
            return eq
        ind, _, s = bad[0]
        regions, placements = after(eq, ind, s)
        theta = _theta(eq)
    raise SolveError(f"no admissible contact set at Delta_l = {dl!r} after trying {tried}")


def continue_to(eq: Equilibrium, dl: float, predictor: np.ndarray | None = None) -> Equilibrium:
    """The same contact set at another Delta_l, warm-started (primal and dual) from ``eq``.

    ``predictor`` is an optional guess of the primal-dual vector at ``dl`` (a secant step).
    """
    pr, x, lam = eq.state
    length = eq.vessel.length(dl)
    if predictor is not None:
        x, lam = predictor[: pr.nx], predictor[pr.nx :]
    try:
        x1, lam1, it = pr.newton(length, x, lam)
    except SolveError:
        x1, lam1, it = pr.solve(length, x)
    return pr.equilibrium(dl, x1, lam1, it)


def switch(eq: Equilibrium, ind, s: float, dl: float, spread: float = 1e-4) -> Equilibrium:
    """Solve the contact set that follows the event ``ind`` of ``eq`` at ``dl``."""
    regions, placements = after(eq, ind, s, spread)
    return solve_set(eq.vessel, dl, regions, _theta(eq), placements, n=eq.n)


def _theta(eq: Equilibrium):
    def theta(s):
        # the guess may be asked slightly beyond the old length (a new Delta_l)
        return eq.shape(np.clip(np.asarray(s, float), 0.0, eq.length))[:, 2]

    return theta


def vector(eq: Equilibrium) -> np.ndarray:
    """The primal-dual vector of ``eq`` (for secant predictors)."""
    _, x, lam = eq.state
    return np.r_[x, lam]


__all__ += ["switch", "vector", "placements_of"]
