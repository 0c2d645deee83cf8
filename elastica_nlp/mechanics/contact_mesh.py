r"""The contact detector's mesh problem: the rod between the clamps with a candidate contact at every node.

:mod:`.detector` drives it; this module holds the problem, its solutions and how a sequence of
contact regions is read from one (docs/model.md, "General walls"; Liu & Chen 2012, eq. (6)-(9)).

The problem
-----------
A uniform mesh of n elements along the rod of length L, h = L/n, nodes s_i = i h with the angle
theta_i and the position r_i = (x_i, y_i) (dimensionless, EI = 1). The discrete bending energy and
the trapezoidal inextensibility are

    E_h = sum_i (theta_{i+1} - theta_i)^2 / (2 h),
    c_i = r_{i+1} - r_i - h (t(theta_i) + t(theta_{i+1})) / 2 = 0,

with the clamps theta_0 = theta_A, r_0 = A, theta_n = theta_B, r_n = B. Every node has a foot point
on each wall, its wall parameter u_i^w an unknown with the orthogonality (r_i - r_w(u_i^w)) .
t_w(u_i^w) = 0, and the gap g_i^w = (r_i - r_w(u_i^w)) . n_w >= 0 (n_w the wall's normal into the
channel). No contact pattern is assumed: both walls may push at every node.

    minimise  E_h - sum_i f_i . r_i   subject to  c = 0, the clamps, the orthogonality, g >= 0,

with dead loads f_i at the nodes (zero without friction; the detector's friction stage sets them),
is solved by Ipopt, an interior-point method: it keeps every product N_i g_i at its barrier
parameter and so decides the complementarity gap >= 0 _|_ N >= 0 itself. The multipliers are the
forces. With the Lagrangian E_h - f . r + lambda . c + lambda_cl . clamps - sum N_i^w g_i^w, the
multiplier lambda_i of c_i is the internal force n on element i (the force of the part beyond on the
part before), N_i^w the wall's normal force at node i, and the clamps' multipliers give

    F_A = -lambda_A . t(theta_A),   Q_A = -lambda_A . nu(theta_A),   M_A = lambda_theta_A,
    P_B = lambda_B . t(theta_B),    Q_B = -lambda_B . nu(theta_B),   M_B = -lambda_theta_B,

second order in h, with the signs of docs/model.md, "Equilibrium (eq. 6-9)" (t the tangent, nu the
right normal). The orthogonality's multipliers vanish (the gap is stationary in u at the foot point).

Reading the sequence
--------------------
A node is on a wall where its force exceeds its gap: the interior point leaves each pair (N, g) on
either side of the square root of its barrier parameter. Runs of on-nodes of one wall are regions;
runs a few nodes apart are one region where the rod conforms to the wall over the bridge (the
mesh lifts off by ~1e-6 inside a line whose distributed load is small, and next to a concentrated
force at its end). A run over which the rod conforms to the wall (|M - kappa_w| small) is a line;
else it is a point, where the rod curves more than the wall, by its curvature margin
sw (kappa_w - M) > 0 (docs/model.md, "Point contact on a general wall"): contiguity alone does not
decide, since the mesh holds the neighbours of a point of small margin on the wall too, within the
barrier's gap. A point's position is refined between the nodes by a parabola through the gaps.

The verdict
-----------
Each quantity that vanishes at an event is an :class:`Indicator`: a region's normal force
(lift-off), a point's curvature margin (it opens into a line), the span of a line's force (it
closes into a point), a free span's smallest gap, refined between the nodes by a parabola (a new
contact, or a rod that penetrates a wall between two nodes). On one mesh an indicator below its
screen is a doubt; :func:`judge` compares it with the same input on a mesh twice as coarse and
keeps the doubt only where the indicator lies within three times its change between the meshes of
zero (the error is second order in h, so the finer mesh's error is about a third of that change),
or where the sequence differs between the meshes.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..channels import Channel, Wall
from ..channels.base import parabola_vertex
from .patterns import Contact

__all__ = [
    "ContactMesh",
    "DetectedRegion",
    "DetectionError",
    "MeshSolution",
    "Indicator",
    "Reading",
    "Solves",
    "Verdict",
    "friction_loads",
    "judge",
    "read",
]

#: runs of on-wall nodes at most this many nodes apart may be one region (see :func:`_merge`):
#: measured, the S-bend's new left line at Delta_l = 0.28 on 192 elements hovers 5e-6 above the wall
#: over 3 nodes between its concentrated end forces
MERGE_NODES = 4
#: the rod conforms to the wall over a bridge where |M - kappa_w| stays below this [1/r_o] (the
#: mesh's own scatter next to a concentrated force is ~1e-2 at the default spacing; a free span
#: between two contacts on one wall curves differently from the wall by O(1))
CONFORM_TOL = 0.05
#: a run of on-wall nodes is a line where the median |M - kappa_w| of its inner elements is below
#: this [1/r_o] (measured inside lines: 5e-6 to 5e-4 on 192-384 elements; a point contact's margin
#: falls to 0 only where it opens into a line)
LINE_TOL = 5e-3
#: a run whose total normal force is below this fraction of the force scale is dropped
DROP_FORCE = 1e-7
#: screens of the indicators (:func:`judge`): on one mesh an indicator below its screen is suspect,
#: and the detector compares it with a mesh twice as fine. A region's force below SCREEN_FORCE times
#: the force scale (measured: a first contact 3e-5 too early in Delta_l on 192 elements carries
#: 6e-3 of the circle's forces); a point's curvature margin below SCREEN_MARGIN [1/r_o] (its error,
#: M extrapolated to the contact from both sides, is ~1e-3 at the default spacing, ~1e-2 where the
#: wall's curvature varies fast); a line whose force spans at most SCREEN_SPAN elements; a free
#: gap below SCREEN_GAP h^2 [1/r_o] (the mesh holds a contact at a node: between two nodes the rod
#: may come closer to the wall by margin h^2 / 8)
SCREEN_FORCE = 1e-2
SCREEN_MARGIN = 0.05
SCREEN_SPAN = 2.5
SCREEN_GAP = 1.0


class DetectionError(RuntimeError):
    """The detector's optimiser found no equilibrium; ``.solves`` lists what was tried."""

    def __init__(self, message: str, solves: tuple = ()) -> None:
        super().__init__(message)
        self.solves = solves


# -- the symbolic problem -------------------------------------------------------------------------------
def _wall_xyt(wall, u, p) -> tuple:
    """Position and unit tangent (x, y, tx, ty) of ``wall`` at the SX parameter ``u``.

    A general wall's geometry is one CasADi Function call (kept as a call node, so that the
    library's NLPs stay small). Its curvature derivatives take up to five derivatives of the
    position and cost ten times what this problem needs at every node, the position and the tangent:
    the call is replaced by those alone, inlined (``Function.slice``; measured, a stage-1 solve on
    the S-bend fell from 3-10 s to 0.1-0.3 s).
    """
    W = wall.sx(u, p)
    x = W["x"]
    if isinstance(x, ca.SX) and x.is_scalar() and x.is_output() and x.dep(0).is_call():
        f = x.dep(0).which_function()
        idx = [f.index_out(k) for k in ("x", "y", "tx", "ty")]
        part = f.slice(f"{f.name()}_position", list(range(f.n_in())), idx)
        return tuple(part.call([u, p], True, False))
    return W["x"], W["y"], W["tx"], W["ty"]


class ContactMesh:
    """The mesh problem for one channel family and ``n`` elements, built once and re-solved with the
    parameters (L, the channel's parameters, the dead loads f_x, f_y at the nodes).

    Parameters
    ----------
    channel : Channel
        Any channel of the family the problem serves.
    n : int
        Elements.
    ipopt : dict
        Ipopt options (``ipopt.tol``, ...).
    """

    def __init__(self, channel: Channel, n: int, ipopt: dict) -> None:
        self.n = n
        m = n + 1
        self.npc = len(channel.parameter_names)
        th, x, y = ca.SX.sym("theta", m), ca.SX.sym("x", m), ca.SX.sym("y", m)
        u = [ca.SX.sym("u_outer", m), ca.SX.sym("u_inner", m)]
        L, pc = ca.SX.sym("L"), ca.SX.sym("pc", self.npc)
        fx, fy = ca.SX.sym("f_x", m), ca.SX.sym("f_y", m)
        h = L / n
        c, s = ca.cos(th), ca.sin(th)
        # the trapezoidal rule for r' = t(theta), eq. (7)-(8)
        kin = ca.vertcat(ca.diff(x) - h * (c[:-1] + c[1:]) / 2, ca.diff(y) - h * (s[:-1] + s[1:]) / 2)
        xa, ya, ta, xb, yb, tb = channel.clamps_sx(pc)
        clamp = ca.vertcat(th[0] - ta, x[0] - xa, y[0] - ya, th[n] - tb, x[n] - xb, y[n] - yb)
        orth, gap = [], []
        for k, side in enumerate((Wall.OUTER, Wall.INNER)):
            wall = channel.wall(side)
            for i in range(m):
                wx, wy, tx, ty = _wall_xyt(wall, u[k][i], pc)
                dx, dy = x[i] - wx, y[i] - wy
                orth.append(dx * tx + dy * ty)
                # n_w: the right normal of the running tangent on the outer (left) wall, the left
                # normal on the inner (right) wall (channels.walls.side_normal)
                gap.append(side.eps * (dx * ty - dy * tx))
        self._nlp = {
            "x": ca.vertcat(th, x, y, u[0], u[1]),
            "p": ca.vertcat(L, pc, fx, fy),
            "f": ca.sumsqr(ca.diff(th)) / (2 * h) - ca.dot(fx, x) - ca.dot(fy, y),
            "g": ca.vertcat(kin, clamp, ca.vertcat(*orth), ca.vertcat(*gap)),
        }
        self._ipopt = dict(ipopt)
        self._solvers: dict[bool, ca.Function] = {}
        #: equalities before the gaps: kinematics, clamps, orthogonality
        self.n_eq = 2 * n + 6 + 2 * m

    def solver(self, warm: bool) -> ca.Function:
        """Ipopt on the problem (built on first use); ``warm`` starts from given multipliers with a
        small barrier parameter."""
        if warm not in self._solvers:
            opts = dict(self._ipopt)
            if warm:
                opts.update(
                    {
                        "ipopt.warm_start_init_point": "yes",
                        "ipopt.mu_init": 1e-8,
                        "ipopt.warm_start_bound_push": 1e-10,
                        "ipopt.warm_start_mult_bound_push": 1e-10,
                    }
                )
            name = f"detector_{self.n}{'_warm' if warm else ''}"
            self._solvers[warm] = ca.nlpsol(name, "ipopt", self._nlp, opts)
        return self._solvers[warm]


class Solves:
    """The Ipopt calls of one detection, as (stage, iterations, status, seconds)."""

    def __init__(self) -> None:
        self.records: list[tuple[str, int, str, float]] = []

    def call(self, stage: str, solver: ca.Function, **args) -> tuple[dict, bool, str]:
        t = time.perf_counter()
        sol = solver(**args)
        st = solver.stats()
        status = str(st.get("return_status", "unknown"))
        self.records.append((stage, int(st.get("iter_count", -1)), status, time.perf_counter() - t))
        return sol, bool(st.get("success", False)), status


@dataclass(frozen=True)
class MeshSolution:
    """One solve: the nodes, the foot points, the forces and the gaps.

    ``lam`` holds the internal force n on each element (rows x, y), ``lam_cl`` the clamps'
    multipliers (theta_A, x_A, y_A, theta_B, x_B, y_B), ``N`` and ``gap`` one row per wall (outer,
    inner), ``loads`` the dead loads (rows x, y) and ``friction`` sigma mu_l of the friction stage
    (0 without friction). ``lam_g`` is Ipopt's multiplier vector (a warm start).
    """

    L: float
    theta: np.ndarray
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    lam: np.ndarray
    lam_cl: np.ndarray
    N: np.ndarray
    gap: np.ndarray
    loads: np.ndarray
    lam_g: np.ndarray
    friction: float = 0.0

    @property
    def n(self) -> int:
        return self.theta.size - 1

    @property
    def h(self) -> float:
        return self.L / self.n

    @property
    def s(self) -> np.ndarray:
        return np.linspace(0.0, self.L, self.n + 1)

    @property
    def w(self) -> np.ndarray:
        """The primal vector (a starting point)."""
        return np.r_[self.theta, self.x, self.y, self.u[0], self.u[1]]

    def clamp_values(self, channel: Channel) -> dict[str, float]:
        """F_A, Q_A, M_A, P_B, Q_B, M_B from the clamps' multipliers (module docstring)."""
        ta, tb = channel.clamp_a.theta, channel.clamp_b.theta
        la, lb = self.lam_cl[1:3], self.lam_cl[4:6]
        t_a, nu_a = np.array([math.cos(ta), math.sin(ta)]), np.array([math.sin(ta), -math.cos(ta)])
        t_b, nu_b = np.array([math.cos(tb), math.sin(tb)]), np.array([math.sin(tb), -math.cos(tb)])
        return {
            "F_A": float(-la @ t_a),
            "Q_A": float(-la @ nu_a),
            "M_A": float(self.lam_cl[0]),
            "P_B": float(lb @ t_b),
            "Q_B": float(-lb @ nu_b),
            "M_B": float(-self.lam_cl[3]),
        }

    def moments(self, channel: Channel) -> np.ndarray:
        """M at the nodes: central differences inside, the clamps' multipliers at the ends."""
        M = np.empty(self.n + 1)
        M[1:-1] = (self.theta[2:] - self.theta[:-2]) / (2 * self.h)
        cv = self.clamp_values(channel)
        M[0], M[-1] = cv["M_A"], cv["M_B"]
        return M


def solve(
    mesh: ContactMesh,
    channel: Channel,
    L: float,
    start: np.ndarray | MeshSolution,
    solves: Solves,
    *,
    loads: np.ndarray | None = None,
    stage: str = "frictionless",
) -> MeshSolution:
    """Minimise the energy of the rod of length ``L`` on ``mesh`` from ``start`` (a primal vector, or a
    solution to warm-start from, primal and dual) under the dead ``loads`` (2, n + 1)."""
    n, m = mesh.n, mesh.n + 1
    neq = mesh.n_eq
    f = np.zeros((2, m)) if loads is None else loads
    args = dict(
        p=np.r_[L, channel.p, f[0], f[1]],
        lbg=np.zeros(neq + 2 * m),
        ubg=np.r_[np.zeros(neq), np.full(2 * m, np.inf)],
    )
    warm = isinstance(start, MeshSolution)
    if warm:
        args.update(x0=start.w, lam_g0=start.lam_g, lam_x0=np.zeros(5 * m))  # type: ignore[union-attr]
    else:
        args.update(x0=start)
    sol, ok, status = solves.call(stage, mesh.solver(warm), **args)
    if not ok and warm:  # a warm start that fails is retried cold from the same point
        cold = {k: v for k, v in args.items() if k not in ("lam_g0", "lam_x0")}
        sol, ok, status = solves.call(stage, mesh.solver(False), **cold)
    if not ok:
        raise DetectionError(
            f"the detector found no equilibrium of the rod of length {L:.9g} on {n} elements: Ipopt {status}",
            tuple(solves.records),
        )
    w = np.asarray(sol["x"]).ravel()
    lam_g = np.asarray(sol["lam_g"]).ravel()
    g = np.asarray(sol["g"]).ravel()
    return MeshSolution(
        L=L,
        theta=w[:m],
        x=w[m : 2 * m],
        y=w[2 * m : 3 * m],
        u=w[3 * m :].reshape(2, m),
        lam=lam_g[: 2 * n].reshape(2, n),
        lam_cl=lam_g[2 * n : 2 * n + 6],
        # Ipopt's multiplier of an active lower bound g >= 0 is <= 0: N = -lambda_g
        N=np.maximum(-lam_g[neq:], 0.0).reshape(2, m),
        gap=g[neq:].reshape(2, m),
        loads=f,
        lam_g=lam_g,
    )


def friction_loads(sol: MeshSolution, channel: Channel, sigma_mu: float) -> np.ndarray:
    """The friction forces -sigma mu_l N_i^w t_w(u_i^w) of ``sol``'s normal forces, summed over both
    walls per node, rows x, y (T = sigma mu_l N > 0 points backwards, towards A, for forward
    sliding: docs/model.md, "Equilibrium (eq. 6-9)" and "Coulomb friction as complementarity")."""
    f = np.zeros((2, sol.n + 1))
    for k, side in enumerate((Wall.OUTER, Wall.INNER)):
        g = channel.wall(side).geometry(sol.u[k], channel.p, derivatives=False)
        f -= sigma_mu * sol.N[k] * np.stack([g.tx, g.ty])
    return f


# -- reading the sequence -------------------------------------------------------------------------------
@dataclass(frozen=True)
class DetectedRegion:
    """One contact region found by the detector.

    Attributes
    ----------
    wall : Wall
        The wall touched (``Wall.OUTER`` is the left of the running direction A -> B, ``Wall.INNER``
        the right).
    kind : Contact
        ``Contact.POINT`` or ``Contact.LINE``.
    s_from, s_to : float
        Arc length along the rod [r_o] (equal for a point, refined between the nodes).
    u_from, u_to : float
        Wall parameters of the two ends (equal for a point).
    force : float
        Total normal force [EI/r_o^2] (a line: its end forces and its distributed load).
    tangential : float
        Total friction force, positive backwards (towards A) [EI/r_o^2]; 0 when frictionless.
    nodes : tuple of int
        First and last mesh node of the region.
    margin : float
        A point: the rod's curvature margin sw (kappa_w - M) at it [1/r_o] (0 where it opens into a
        line); a line: its largest |M - kappa_w| inside [1/r_o].
    """

    wall: Wall
    kind: Contact
    s_from: float
    s_to: float
    u_from: float
    u_to: float
    force: float
    tangential: float
    nodes: tuple[int, int]
    margin: float

    @property
    def side(self) -> str:
        """'left' or 'right' of the running direction."""
        return "left" if self.wall is Wall.OUTER else "right"

    @property
    def s(self) -> float:
        """Arc length of a point contact, the middle of a line [r_o]."""
        return 0.5 * (self.s_from + self.s_to)

    def describe(self) -> str:
        where = f"{self.s_from:.5f}" if self.kind is Contact.POINT else f"{self.s_from:.5f}..{self.s_to:.5f}"
        return f"{self.side} {self.kind.value} at s = {where}, normal force {self.force:.6g}"

    def to_dict(self) -> dict:
        """``{"wall": "left"|"right", "kind": "point"|"line", "s"`` (a point) or ``"s_from", "s_to"``
        (a line), ``"normal_force", "tangential_force", "nodes"}``."""
        d: dict = {"wall": self.side, "kind": self.kind.value}
        if self.kind is Contact.POINT:
            d["s"] = self.s_from
        else:
            d.update(s_from=self.s_from, s_to=self.s_to)
        d.update(normal_force=self.force, tangential_force=self.tangential, nodes=list(self.nodes))
        return d


@dataclass(frozen=True)
class Verdict:
    """How clear an identification is.

    Attributes
    ----------
    clear : bool
        No reason to doubt the sequence (``reasons`` is empty).
    min_force_kept : float
        Smallest total normal force of a region kept [EI/r_o^2] (inf without a region).
    max_force_dropped : float
        Largest normal force not counted as a contact: of a node off the walls, or of a run too weak
        to keep [EI/r_o^2].
    min_free_gap : float
        Smallest gap of a free span, at a local minimum refined between the nodes [r_o] (< 0: the rod
        penetrates a wall between two nodes); inf where no free span has a minimum.
    reasons : tuple of str
        Why the detection is ambiguous, one sentence each.
    """

    clear: bool
    min_force_kept: float
    max_force_dropped: float
    min_free_gap: float
    reasons: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        def num(v: float) -> float | None:
            return v if math.isfinite(v) else None

        return {
            "clear": self.clear,
            "min_force_kept": num(self.min_force_kept),
            "max_force_dropped": num(self.max_force_dropped),
            "min_free_gap": num(self.min_free_gap),
            "reasons": list(self.reasons),
        }


@dataclass(frozen=True)
class Indicator:
    """A quantity that crosses zero at an event: a region's normal force (lift-off), a point's
    curvature margin (it opens into a line), the span of a line's force (it shrinks to a point), a
    free span's smallest gap (a new contact). ``key`` matches it between two meshes."""

    key: tuple
    value: float
    what: str
    #: below this the indicator is suspect on one mesh: its event may lie within the mesh's error
    screen: float


@dataclass(frozen=True)
class Reading:
    """What one mesh solution says: the regions in order from A, their indicators, reasons for doubt
    that need no comparison (``notes``), and the verdict's extremes."""

    regions: tuple[DetectedRegion, ...]
    indicators: tuple[Indicator, ...]
    notes: tuple[str, ...]
    min_force_kept: float
    max_force_dropped: float
    min_free_gap: float
    h: float

    @property
    def sequence(self) -> tuple[tuple[Wall, Contact], ...]:
        return tuple((r.wall, r.kind) for r in self.regions)


def _runs(on: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs of True, as (first, last) node indices."""
    idx = np.flatnonzero(on)
    if idx.size == 0:
        return []
    cuts = np.flatnonzero(np.diff(idx) > 1)
    return [
        (int(a), int(b)) for a, b in zip(np.r_[idx[0], idx[cuts + 1]], np.r_[idx[cuts], idx[-1]], strict=True)
    ]


def _merge(
    runs: list[tuple[int, int]], mismatch: np.ndarray, gap: np.ndarray, h: float
) -> list[tuple[int, int]]:
    """Runs at most :data:`MERGE_NODES` nodes apart are one region where the rod conforms to the wall
    over the bridge: |M - kappa_w| (``mismatch``, per element) within :data:`CONFORM_TOL`, and so
    every gap there within CONFORM_TOL l^2 / 8 (l the bridge's length)."""
    out: list[tuple[int, int]] = []
    for a, b in runs:
        if out and a - out[-1][1] - 1 <= MERGE_NODES:
            c = out[-1][1]
            conforms = float(np.max(mismatch[c:a])) <= CONFORM_TOL
            if conforms and float(np.max(gap[c : a + 1])) <= CONFORM_TOL * ((a - c) * h) ** 2 / 8:
                out[-1] = (out[-1][0], b)
                continue
        out.append((a, b))
    return out


def _vertex(g: np.ndarray, i: int) -> float:
    """Smallest value of the parabola through g[i-1], g[i], g[i+1] (uniform nodes)."""
    den = g[i - 1] - 2 * g[i] + g[i + 1]
    if den <= 0:
        return float(g[i])
    return float(g[i] - (g[i + 1] - g[i - 1]) ** 2 / (8 * den))


def _free_minima(g: np.ndarray, kept: np.ndarray) -> list[tuple[int, float]]:
    """(node, parabola minimum) of every local minimum of the gap ``g`` inside a free span (its
    neighbours free too: the end of a region is not a minimum of its span)."""
    free = ~kept
    is_min = (g[1:-1] <= g[:-2]) & (g[1:-1] <= g[2:]) & free[1:-1] & free[:-2] & free[2:]
    return [(int(i), _vertex(g, int(i))) for i in np.flatnonzero(is_min) + 1]


def _carriers(N: np.ndarray, a: int, b: int) -> tuple[int, int]:
    """The node of a run that carries most of its force, with the neighbour that shares it (more than
    a tenth of it) where one does: the contact lies between them."""
    top = a + int(np.argmax(N[a : b + 1]))
    nxt = top + 1 if top < b and (top == a or N[top + 1] >= N[top - 1]) else top - 1
    if a <= nxt <= b and N[nxt] > 0.1 * N[top]:
        return min(top, nxt), max(top, nxt)
    return top, top


def _point_position(s: np.ndarray, g: np.ndarray, i: int, j: int) -> float:
    """Arc length of a point contact carried by the nodes i..j (j <= i + 1): where the rod's gap,
    ~ margin (s - s_C)^2 / 2 on both sides of the contact, is lowest."""
    if j > i:
        # two nodes share the force: a parabola c (s - s_C)^2 through the gaps of the nodes beyond them
        lo, hi = max(i - 1, 0), min(j + 1, s.size - 1)
        r = math.sqrt(g[lo] / g[hi]) if g[hi] > 0 and g[lo] > 0 else 1.0
        return min(max(float((s[lo] + r * s[hi]) / (1 + r)), s[i]), s[j])
    # one node carries it: the vertex of the parabola through its gap and its neighbours'
    return min(max(parabola_vertex(s, g, i), s[max(i - 1, 0)]), s[min(i + 1, s.size - 1)])


def _point_margin(side: Wall, sol: MeshSolution, kappa: np.ndarray, i: int, j: int, s_c: float) -> float:
    """The curvature margin sw (kappa_w - M) at a point contact carried by the nodes i..j, at ``s_c``.

    M has a kink at the contact (M' = -Q jumps by the normal force R), so a difference across it is
    off by ~R h / 4. The margin per element is extrapolated instead, linearly through the two
    elements before the contact and the two after it: the two lines meet at the kink, whose margin
    is the contact's; where they meet farther than h/2 from the carriers (nearly parallel lines, a
    small force), both are taken at ``s_c``.
    """
    h = sol.h
    y = side.eps * (0.5 * (kappa[:-1] + kappa[1:]) - np.diff(sol.theta) / h)  # margin per element
    if i < 2 or j > sol.n - 2:
        return float(0.5 * (y[max(i - 1, 0)] + y[min(j, sol.n - 1)]))
    b_l, b_r = (y[i - 1] - y[i - 2]) / h, (y[j + 1] - y[j]) / h
    x_l, x_r = (i - 0.5) * h, (j + 0.5) * h

    def left(x: float) -> float:
        return float(y[i - 1] + b_l * (x - x_l))

    if b_l != b_r:
        kink = (y[j] - y[i - 1] + b_l * x_l - b_r * x_r) / (b_l - b_r)
        if (i - 0.5) * h <= kink <= (j + 0.5) * h:
            return left(kink)
    return 0.5 * (left(s_c) + float(y[j] + b_r * (s_c - x_r)))


def _region(side: Wall, run: tuple[int, int], sol: MeshSolution, kappa: np.ndarray) -> DetectedRegion:
    """The region of the on-wall nodes ``run`` of wall ``side``: a line where the rod conforms to the
    wall over it (the median |M - kappa_w| of its inner elements within :data:`LINE_TOL`), else a
    point (the mesh may hold a point's neighbours on the wall too, within the barrier's gap)."""
    k = 0 if side is Wall.OUTER else 1
    a, b = run
    s, g, N, u = sol.s, sol.gap[k], sol.N[k], sol.u[k]
    force = float(N[a : b + 1].sum())
    m_el = np.diff(sol.theta) / sol.h
    mismatch = np.abs(0.5 * (kappa[a:b] + kappa[a + 1 : b + 1]) - m_el[a:b])  # per element of the run
    inner = mismatch[1:-1] if mismatch.size >= 3 else mismatch
    if mismatch.size and float(np.median(inner)) <= LINE_TOL:
        worst = float(np.max(inner))
        return DetectedRegion(
            side, Contact.LINE, s[a], s[b], u[a], u[b], force, sol.friction * force, run, worst
        )
    i, j = _carriers(N, a, b)
    s_c = _point_position(s, g, i, j)
    u_c = float(np.interp(s_c, s, u))
    margin = _point_margin(side, sol, kappa, i, j, s_c)
    return DetectedRegion(side, Contact.POINT, s_c, s_c, u_c, u_c, force, sol.friction * force, run, margin)


def _force_span(r: DetectedRegion, sol: MeshSolution) -> float:
    """Arc length between the first and the last node of a line that carry a hundredth of its largest
    node force or more: a line just opened from a point (or about to close into one) carries its
    force over two nodes, whatever the run of nodes on the wall next to it."""
    N = sol.N[0 if r.wall is Wall.OUTER else 1][r.nodes[0] : r.nodes[1] + 1]
    idx = np.flatnonzero(N >= 0.01 * float(np.max(N)))
    return float((idx[-1] - idx[0]) * sol.h)


def read(sol: MeshSolution, channel: Channel, notes: tuple[str, ...] = ()) -> Reading:
    """The contact sequence of a mesh solution and its indicators (module docstring); ``notes`` are
    reasons for doubt from the detector's stages."""
    m_el = np.diff(sol.theta) / sol.h
    cv = sol.clamp_values(channel)
    scale = max(1.0, abs(cv["F_A"]), abs(cv["P_B"]), abs(cv["Q_B"]))
    found: list[DetectedRegion] = []
    dropped, minima = [0.0], []
    for k, side in enumerate((Wall.OUTER, Wall.INNER)):
        kappa = channel.wall(side).geometry(sol.u[k], channel.p, derivatives=False).kappa
        on = sol.N[k] > sol.gap[k]
        dropped.append(float(np.max(sol.N[k][~on], initial=0.0)))
        mismatch = np.abs(m_el - 0.5 * (kappa[:-1] + kappa[1:]))
        kept = np.zeros(sol.n + 1, dtype=bool)
        for run in _merge(_runs(on), mismatch, sol.gap[k], sol.h):
            r = _region(side, run, sol, kappa)
            if r.force < DROP_FORCE * scale:
                dropped.append(r.force)
                continue
            found.append(r)
            kept[run[0] : run[1] + 1] = True
        minima += [(side, float(sol.s[i]), v) for i, v in _free_minima(sol.gap[k], kept)]
    found.sort(key=lambda r: r.s_from)
    scale = max([scale, *(r.force for r in found)])
    indicators = _indicators(found, minima, sol, scale)
    extra = [
        f"the rod penetrates the {'left' if side is Wall.OUTER else 'right'} wall by {-v:.3g} between the "
        f"nodes at s = {s:.4f}"
        for side, s, v in minima
        if v < 0
    ]
    return Reading(
        regions=tuple(found),
        indicators=indicators,
        notes=tuple(notes) + tuple(extra),
        min_force_kept=min((r.force for r in found), default=math.inf),
        max_force_dropped=max(dropped),
        min_free_gap=min((v for _, _, v in minima), default=math.inf),
        h=sol.h,
    )


def _indicators(found: list[DetectedRegion], minima: list, sol: MeshSolution, scale: float) -> tuple:
    """The indicators of a reading, each with its screen (see the constants)."""
    out = []
    for i, r in enumerate(found):
        what = f"the {r.side} {r.kind.value} at s = {r.s:.4f}"
        out.append(Indicator(("force", i), r.force, f"the normal force of {what}", SCREEN_FORCE * scale))
        if r.kind is Contact.POINT:
            out.append(Indicator(("margin", i), r.margin, f"the curvature margin of {what}", SCREEN_MARGIN))
        else:
            span = _force_span(r, sol)
            out.append(Indicator(("span", i), span, f"the span of the force of {what}", SCREEN_SPAN * sol.h))
    for side, s, v in minima:
        wall = "left" if side is Wall.OUTER else "right"
        out.append(
            Indicator(
                ("gap", side, s), v, f"the gap to the {wall} wall at s = {s:.4f}", SCREEN_GAP * sol.h**2
            )
        )
    return tuple(out)


def judge(fine: Reading, coarse: Reading | None = None) -> Verdict:
    """The verdict on ``fine``: alone, every indicator below its screen is a doubt; with the reading
    of the same input on a mesh twice as coarse, an indicator below its screen is doubted only where
    it lies within three times its change between the meshes of zero (the mesh error is second
    order, so the finer mesh's error is about a third of the change), and a sequence that differs
    between the meshes is a doubt."""
    reasons = list(fine.notes)
    if coarse is not None and coarse.sequence != fine.sequence:
        labels = [", ".join(f"{r.side} {r.kind.value}" for r in x.regions) or "free" for x in (coarse, fine)]
        reasons.append(
            f"the sequence changes with the mesh ({labels[0]} on h = {coarse.h:.3g}, "
            f"{labels[1]} on h = {fine.h:.3g})"
        )
    for ind in fine.indicators:
        if ind.value >= ind.screen:
            continue
        if coarse is None or coarse.sequence != fine.sequence:
            reasons.append(f"{ind.what} is {ind.value:.3g} (below {ind.screen:.3g}: an event may be near)")
            continue
        other = _counterpart(ind, coarse, fine.h)
        err = abs(ind.value - other) if other is not None else math.inf
        if ind.value <= 3 * err:
            reasons.append(f"{ind.what} is {ind.value:.3g}, within the mesh's error ({err:.2g}) of an event")
    return Verdict(
        clear=not reasons,
        min_force_kept=fine.min_force_kept,
        max_force_dropped=fine.max_force_dropped,
        min_free_gap=fine.min_free_gap,
        reasons=tuple(reasons),
    )


def _counterpart(ind: Indicator, coarse: Reading, h: float) -> float | None:
    """The value of ``ind`` on the coarse reading: the same key, or for a gap the minimum on the same
    wall within 8 elements of the fine mesh."""
    if ind.key[0] != "gap":
        return next((c.value for c in coarse.indicators if c.key == ind.key), None)
    near = [
        c
        for c in coarse.indicators
        if c.key[0] == "gap" and c.key[1] is ind.key[1] and abs(c.key[2] - ind.key[2]) <= 8 * h
    ]
    return min(near, key=lambda c: abs(c.key[2] - ind.key[2])).value if near else None
