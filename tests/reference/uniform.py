"""Stage 1: the contact set from a uniform mesh with the gap >= 0 at every node.

The rod of length L is cut into n equal elements of length h = L/n; theta_i and the positions
(x_i, y_i) live on the n + 1 nodes. The discrete bending energy

    E_h = sum_i (theta_{i+1} - theta_i)^2 / (2 h)

is minimised subject to the trapezoidal inextensibility x_{i+1} = x_i + h (cos theta_i +
cos theta_{i+1})/2 (and the same for y), the clamps theta_0 = theta_A, theta_n = theta_B,
(x, y)_0 = A, (x, y)_n = B, and gap_left(x_i, y_i) >= 0, gap_right(x_i, y_i) >= 0 at every node
(Ipopt, exact Hessian). The optimiser's active set is the contact set: no contact pattern is
assumed. Its values are second order in h but a point contact snaps onto a node, which makes them
off by ~1e-4 at any practical h; stage 2 (:mod:`reference.refine`) computes the values.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np
from scipy.interpolate import CubicSpline

from .geometry import LEFT, RIGHT
from .vessel import Vessel

__all__ = ["UniformSolution", "Placement", "solve_uniform"]

#: a node counts as touching a wall when its gap is below this [r_o] and its multiplier positive
GAP_TOL = 1e-7


@dataclass(frozen=True)
class Placement:
    """Where a contact region lies: wall side, arc lengths on the rod and wall parameters.

    ``s_from == s_to`` and ``u_from == u_to`` for a point contact.
    """

    side: int
    line: bool
    s_from: float
    s_to: float
    u_from: float
    u_to: float


@dataclass(frozen=True)
class UniformSolution:
    """A stage-1 minimiser.

    Attributes
    ----------
    s, theta, x, y : ndarray
        Nodes [r_o], tangent angle [rad] and positions [r_o].
    u : ndarray
        The centreline parameter of each node (its normal coordinate) [r_o].
    gap : ndarray
        Gaps to the left and right walls at the nodes, shape (n + 1, 2) [r_o].
    force : ndarray
        The multipliers of the gap constraints (node forces, ~ q h on a line contact) [EI/r_o^2].
    energy : float
        Discrete bending energy [EI/r_o].
    success : bool
        Ipopt's verdict.
    """

    s: np.ndarray
    theta: np.ndarray
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    gap: np.ndarray
    force: np.ndarray
    energy: float
    success: bool
    message: str

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def theta_at(self, s: np.ndarray) -> np.ndarray:
        """theta between the nodes (cubic spline) [rad]."""
        return CubicSpline(self.s, self.theta)(s)

    def placements(self, line_nodes: int = 3, merge: float = 0.01) -> tuple[Placement, ...]:
        """The contact regions in order from A: runs of touching nodes on one wall.

        Touching nodes less than ``merge`` L apart (at least 3 nodes) form one run; a run spanning at least
        ``line_nodes`` nodes is a line contact, a shorter one a point contact (placed at the node
        with the largest force).
        """
        out = []
        u = self.u
        for col, side in ((0, LEFT), (1, RIGHT)):
            touching = (self.gap[:, col] < GAP_TOL) & (self.force[:, col] > 1e-9 * max(1.0, self.force.max()))
            idx = np.flatnonzero(touching)
            if idx.size == 0:
                continue
            # runs closer than merge L are one region: the discrete rod lifts off over a few
            # nodes just inside a line contact's end, where the concentrated force R_C acts
            gap_nodes = max(3, int(merge * (self.s.size - 1)))
            runs = np.split(idx, np.flatnonzero(np.diff(idx) > gap_nodes) + 1)
            for run in runs:
                if run[-1] - run[0] + 1 >= line_nodes:
                    i, j = run[0], run[-1]
                    out.append(Placement(side, True, self.s[i], self.s[j], u[i], u[j]))
                else:
                    i = run[np.argmax(self.force[run, col])]
                    out.append(Placement(side, False, self.s[i], self.s[i], u[i], u[i]))
        return tuple(sorted(out, key=lambda p: p.s_from))


@lru_cache(maxsize=8)
def _problem(vessel: Vessel, n: int) -> ca.Function:
    th = ca.SX.sym("theta", n + 1)
    x = ca.SX.sym("x", n + 1)
    y = ca.SX.sym("y", n + 1)
    length = ca.SX.sym("L")
    h = length / n
    energy = ca.sumsqr(ca.diff(th)) / (2 * h)
    cth, sth = ca.cos(th), ca.sin(th)
    rec_x = ca.diff(x) - h * (cth[:-1] + cth[1:]) / 2
    rec_y = ca.diff(y) - h * (sth[:-1] + sth[1:]) / 2
    coords = vessel.channel.coords_sx.map(n + 1)(x.T, y.T)
    a, b = vessel.clamp_a, vessel.clamp_b
    g = ca.vertcat(
        rec_x,
        rec_y,
        th[0] - a.theta,
        th[n] - b.theta,
        x[0] - a.x,
        y[0] - a.y,
        x[n] - b.x,
        y[n] - b.y,
        coords[2, :].T,
        coords[3, :].T,
    )
    nlp = {"x": ca.vertcat(th, x, y), "p": length, "f": energy, "g": g}
    opts = {
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.tol": 1e-11,
        "ipopt.max_iter": 3000,
        "ipopt.sb": "yes",
    }
    return ca.nlpsol("uniform", "ipopt", nlp, opts)


def solve_uniform(
    vessel: Vessel,
    dl: float,
    *,
    n: int = 400,
    guess: callable | None = None,
) -> UniformSolution:
    """Minimise the discrete bending energy with the gap >= 0 at every node (stage 1).

    Parameters
    ----------
    vessel : Vessel
        Walls, clamps and L_ref.
    dl : float
        Delta_l [r_o]; the rod length is L_ref + dl.
    n : int
        Number of elements.
    guess : callable, optional
        ``guess(s) -> (theta, x, y)`` on the nodes; default: the centreline stretched to length L.

    Returns
    -------
    UniformSolution
    """
    if not (isinstance(n, int) and n >= 8):
        raise ValueError(f"n = {n!r}: expected an integer number of elements >= 8")
    length = vessel.length(dl)
    s = np.linspace(0.0, length, n + 1)
    if guess is None:
        c = vessel.channel.centre(s * vessel.channel.length / length)
        th0, x0, y0 = c[:, 2], c[:, 0], c[:, 1]
    else:
        th0, x0, y0 = guess(s)
    solver = _problem(vessel, n)
    m = n + 1
    lbg = np.r_[np.zeros(2 * n + 6), np.zeros(2 * m)]
    ubg = np.r_[np.zeros(2 * n + 6), np.full(2 * m, np.inf)]
    sol = solver(x0=np.r_[th0, x0, y0], p=length, lbg=lbg, ubg=ubg)
    z = np.asarray(sol["x"]).ravel()
    lam = -np.asarray(sol["lam_g"]).ravel()[2 * n + 6 :]
    stats = solver.stats()
    x, y = z[m : 2 * m], z[2 * m :]
    coords = vessel.channel.coords(np.c_[x, y])
    return UniformSolution(
        s=s,
        theta=z[:m],
        x=x,
        y=y,
        u=coords[:, 0],
        gap=coords[:, 2:],
        force=np.c_[lam[:m], lam[m:]],
        energy=float(sol["f"]),
        success=bool(stats["success"]),
        message=str(stats["return_status"]),
    )
