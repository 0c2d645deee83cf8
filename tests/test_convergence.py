"""Convergence of the NLP with the number of shooting nodes, against the shooting baseline.

The NLP integrates eq. (6)-(9) with classical RK4 on ``nodes`` equal intervals per free
segment. With one RK4 step per interval (substeps = 1) the error of every unknown should fall
as nodes^-4 (``Discretisation().order``). The exact solution is the independent shooting
baseline (:mod:`elastica_nlp.mechanics.shooting`, DOP853 at rtol 1e-12, Newton to ~1e-11); Ipopt runs at
tol 1e-13. At the finest grid, N = 64, the errors are still ~2e-9 or more, far above both, so
the fitted slope measures the discretisation alone.

The states (free, point and line contact on each wall, one rolling line contact with wall
friction) come from the paper-channel paths and are re-solved at each N with their own
friction modes and references.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastica_nlp import Discretisation, SolverOptions
from elastica_nlp.mechanics.shooting import VALUE_KEYS
from elastica_nlp.mechanics.state import CONVERGED

NODES = (8, 16, 32, 64)
#: Ipopt tolerance; the verification tolerance is loosened because the coarse grids are
#: deliberately inaccurate (their RK4 error is what is measured).
OPTIONS = SolverOptions(tol=1e-13, verify_tol=1e-2)
#: The error at the finest grid must exceed this (solver and baseline accuracy ~1e-11).
FLOOR = 1e-10
ORDER_TOL = 0.5

# (id, paper path, F_A, contact, wall, wall modes allowed)
STATES = [
    ("free-F0.1-mu0", "push-mu0", 0.1, "none", None, (None,)),
    ("point-outer-F1.0-mu0", "push-mu0", 1.0, "point", "outer", ("slide+", "slide-")),
    ("point-inner-F-1.5-mu0", "pull-mu0", -1.5, "point", "inner", ("slide+", "slide-")),
    ("line-outer-F1.7-mu0", "push-mu0", 1.7, "line", "outer", ("slide+", "slide-")),
    ("line-inner-F-5.0-mu0", "pull-mu0", -5.0, "line", "inner", ("slide+", "slide-")),
    ("line-outer-roll-F2.5-mu0.5", "fig5-push-mu0.5", 2.5, "line", "outer", ("roll",)),
]


def _state(paper_paths, source: str, value: float, contact: str, wall: str | None, modes: tuple):
    for r in paper_paths(source).results:
        wall_r = None if r.pattern.wall is None else r.pattern.wall.value
        mode_r = None if r.wall_mode is None else r.wall_mode.value
        if abs(r.value - value) < 1e-9 and (r.pattern.contact.value, wall_r) == (contact, wall):
            if mode_r in modes:
                return r
    pytest.fail(f"no {contact} contact ({wall}, {modes}) at F_A = {value} on {source}")


def observed_order(nodes, errors) -> float:
    """Least-squares slope of -log(error) against log(nodes)."""
    return -float(np.polyfit(np.log(nodes), np.log(errors), 1)[0])


@pytest.mark.parametrize("state", STATES, ids=[s[0] for s in STATES])
def test_nlp_converges_at_rk4_order(state, paper_paths, shoot_like) -> None:
    """Error in s_B (the rod length between the clamps, fixed by every boundary, contact and
    friction condition) against the shooting solution falls as N^-4."""
    r = _state(paper_paths, *state[1:])
    exact = shoot_like(r, {k: r.values[k] for k in VALUE_KEYS if math.isfinite(r.values[k])})
    assert exact.success, exact.message
    errors = {"s_B": [], "M_A": []}
    for n in NODES:
        rn = r.solve_again(guess=r, discretisation=Discretisation(nodes=n, substeps=1), options=OPTIONS)
        assert rn.status in CONVERGED, f"N = {n}: {rn.status}"
        for key, errs in errors.items():
            errs.append(abs(rn.values[key] - exact.values[key]))
    order = Discretisation().order
    err = errors["s_B"]
    table = "; ".join(
        f"N={n}: s_B {e:.3e}, M_A {m:.3e}" for n, e, m in zip(NODES, err, errors["M_A"], strict=True)
    )
    assert err[-1] > FLOOR, f"finest error {err[-1]:.2e} is at the accuracy floor; {table}"
    assert all(a > b for a, b in zip(err, err[1:], strict=False)), table
    p = observed_order(NODES, err)
    assert abs(p - order) <= ORDER_TOL, f"observed order {p:.3f}, expected {order} +- {ORDER_TOL}; {table}"
