"""Multiple-shooting equilibrium NLP in CasADi, one per (pattern, discretisation).

The rod state (theta, x, y, M) lives on the shooting nodes of every free segment; segment
lengths are unknowns; the channel, friction coefficients, rolling references and the
complementarity relaxation are parameters; control mode and friction modes are set through
variable bounds. Each problem is built once (:func:`get_problem` caches it) and re-solved
with new parameters, bounds and a primal-dual warm start (house style points 4-6).

Sign conventions: ``docs/model.md``. Equation numbers: Liu & Chen (2012).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .inputs import Discretisation, Wall
from .patterns import Contact, Pattern

__all__ = ["EquilibriumProblem", "get_problem", "PARAMETERS", "OUTPUTS"]

#: Names of the parameter vector entries, in order.
PARAMETERS = ("psi", "eta", "mu_l", "mu_B", "S_ref", "dlB_ref", "tau", "sgnQB")

#: Names of the scalar outputs evaluated from a solution (nan where not applicable).
OUTPUTS = (
    "M_A",
    "Q_A",
    "F_A",
    "dl_A",
    "dl_B",
    "s_B",
    "P_B",
    "Q_B",
    "s_C",
    "theta_C",
    "R_C",
    "T_C",
    "M_C",
    "s_D",
    "theta_D",
    "R_D",
    "T_D",
    "mu",
    "S",
    "d_p",
    "d_m",
    "a_p",
    "a_m",
    "b_p",
    "b_m",
    "c_p",
    "c_m",
)


def _t(th):
    return ca.vertcat(ca.cos(th), ca.sin(th))


def _nr(th):
    return ca.vertcat(ca.sin(th), -ca.cos(th))


def make_interval(substeps: int) -> ca.Function:
    """One shooting interval: ``substeps`` classical RK4 steps of eq. (6)-(9), as a named Function.

    Inputs: state X = (theta, x, y, M), internal force n = (Fx, Fy), interval length h.
    """
    X = ca.SX.sym("X", 4)
    n = ca.SX.sym("n", 2)
    h = ca.SX.sym("h")

    def f(z):
        return ca.vertcat(z[3], ca.cos(z[0]), ca.sin(z[0]), n[0] * ca.sin(z[0]) - n[1] * ca.cos(z[0]))

    z = X
    dt = h / substeps
    for _ in range(substeps):
        k1 = f(z)
        k2 = f(z + dt / 2 * k1)
        k3 = f(z + dt / 2 * k2)
        k4 = f(z + dt * k3)
        z = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("rk4_interval", [X, n, h], [z], ["X", "n", "h"], ["X_next"])


@dataclass
class _Vars:
    """Named blocks of the decision vector (no stride slicing)."""

    names: list[str] = field(default_factory=list)
    syms: list[ca.SX] = field(default_factory=list)
    slices: dict[str, slice] = field(default_factory=dict)
    size: int = 0

    def add(self, name: str, rows: int = 1, cols: int = 1) -> ca.SX:
        s = ca.SX.sym(name, rows, cols)
        self.names.append(name)
        self.syms.append(s)
        self.slices[name] = slice(self.size, self.size + rows * cols)
        self.size += rows * cols
        return s

    def vector(self) -> ca.SX:
        return ca.vertcat(*[ca.vec(s) for s in self.syms])


class EquilibriumProblem:
    """The equilibrium NLP of one contact pattern and discretisation.

    Parameters
    ----------
    pattern : Pattern
        Geometric contact pattern (none / point / line, and the wall).
    disc : Discretisation
        Shooting intervals per free segment and RK4 substeps per interval.
    """

    def __init__(self, pattern: Pattern, disc: Discretisation) -> None:
        self.pattern = pattern
        self.disc = disc
        N = disc.nodes
        V = _Vars()
        p = ca.SX.sym("p", len(PARAMETERS))
        P = dict(zip(PARAMETERS, ca.vertsplit(p), strict=True))
        psi, eta = P["psi"], P["eta"]
        interval = make_interval(disc.substeps)

        M_A, Q_A, F_A, dl_A = V.add("M_A"), V.add("Q_A"), V.add("F_A"), V.add("dl_A")
        b_p, b_m, c_p, c_m = V.add("b_p"), V.add("b_m"), V.add("c_p"), V.add("c_m")
        n_seg = 1 if pattern.contact is Contact.NONE else 2
        Ls = [V.add(f"L{k + 1}") for k in range(n_seg)]
        Xs = [V.add(f"X{k + 1}", 4, N + 1) for k in range(n_seg)]

        g: list[ca.SX] = []
        lbg: list[float] = []
        ubg: list[float] = []
        self.g_names: list[str] = []

        def eq(name: str, expr: ca.SX) -> None:
            g.append(ca.vec(expr))
            k = expr.numel()
            lbg.extend([0.0] * k)
            ubg.extend([0.0] * k)
            self.g_names.extend([name] * k)

        def le(name: str, expr: ca.SX, ub: ca.SX | float) -> None:
            # expr - ub <= 0 with a parametric right-hand side
            g.append(expr - ub)
            lbg.append(-ca.inf)
            ubg.append(0.0)
            self.g_names.append(name)

        def shoot(X: ca.SX, n: ca.SX, L: ca.SX, name: str) -> None:
            h = L / N
            for i in range(N):
                eq(name, X[:, i + 1] - interval(X[:, i], n, h))

        ox = 0.5 * (1 + eta) * ca.sin(psi / 2)
        oy = -0.5 * (1 + eta) * ca.cos(psi / 2)

        # Clamp A (eq. 10-12); internal force on the first segment is -f_A (docs/model.md).
        eq("bc_A", Xs[0][:, 0] - ca.vertcat(psi / 2, 0, 0, M_A))
        n1 = -(F_A * _t(psi / 2) + Q_A * _nr(psi / 2))
        shoot(Xs[0], n1, Ls[0], "ode_1")
        nan = ca.SX(np.nan)
        out = {k: nan for k in OUTPUTS}
        out.update(M_A=M_A, Q_A=Q_A, F_A=F_A, dl_A=dl_A)
        total = Ls[0]
        n_last = n1
        if pattern.contact is not Contact.NONE:
            wall = pattern.wall
            rho = 1.0 if wall is Wall.OUTER else eta
            eps = float(wall.eps)
            d_p, d_m, a_p, a_m = V.add("d_p"), V.add("d_m"), V.add("a_p"), V.add("a_m")
            XC = Xs[0][:, N]
            thC = XC[0]
            # Contact position on the wall (eq. 16-17, 39-40 generalised).
            eq("contact_C", XC[1:3] - ca.vertcat(ox - rho * ca.sin(thC), oy + rho * ca.cos(thC)))
            s_C = Ls[0]
            S = dl_A - s_C - rho * thC  # accumulated forward slip (docs/model.md, corrected eq. 18)
            eq("slip", S - P["S_ref"] - (d_p - d_m))
            out.update(s_C=s_C, theta_C=thC, M_C=XC[3], S=S, d_p=d_p, d_m=d_m, a_p=a_p, a_m=a_m)
            if pattern.contact is Contact.POINT:
                R, T = V.add("R_C"), V.add("T_C")
                fC = eps * R * _nr(thC) - T * _t(thC)
                n2 = n1 - fC
                eq("cont_C", Xs[1][:, 0] - XC)
                eq("cone_p", a_p - (P["mu_l"] * R - T))
                eq("cone_m", a_m - (P["mu_l"] * R + T))
                total = total + Ls[1]
                out.update(R_C=R, T_C=T, mu=T / R)
            else:
                dth, R_D, mu = V.add("dtheta_CD"), V.add("R_D"), V.add("mu")
                eq("curv_C", XC[3] + 1 / rho)  # eq. (41)
                Q_L = -ca.dot(n1, _nr(thC))
                P_L = -ca.dot(n1, _t(thC))
                R_C = -eps * Q_L  # eq. (27): shear vanishes on the contact
                T_C = mu * R_C
                P_CR = P_L - T_C  # eq. (28)
                thD = thC - dth
                P_DL = P_CR * ca.exp(-eps * mu * dth)  # capstan law, eq. (33)-(35)
                T_D = mu * R_D
                P_DR = P_DL - T_D  # eq. (36)
                n2 = -P_DR * _t(thD) - eps * R_D * _nr(thD)  # eq. (37)-(38)
                eq(
                    "start_D",
                    Xs[1][:, 0] - ca.vertcat(thD, ox - rho * ca.sin(thD), oy + rho * ca.cos(thD), -1 / rho),
                )
                eq("cone_p", a_p - (P["mu_l"] - mu))
                eq("cone_m", a_m - (P["mu_l"] + mu))
                total = total + rho * dth + Ls[1]
                out.update(R_C=R_C, T_C=T_C, s_D=s_C + rho * dth, theta_D=thD, R_D=R_D, T_D=T_D, mu=mu)
            le("compl_wall_p", d_p * a_p, P["tau"])
            le("compl_wall_m", d_m * a_m, P["tau"])
            shoot(Xs[1], n2, Ls[1], "ode_2")
            n_last = n2

        XB = Xs[-1][:, N]
        eq("bc_B", ca.vertcat(XB[0] + psi / 2, XB[1] - (1 + eta) * ca.sin(psi / 2), XB[2]))  # eq. (13)-(15)
        dl_B = P["dlB_ref"] + b_p - b_m
        s_B0 = 0.5 * psi * (1 + eta)
        eq("length", total - (s_B0 + dl_A - dl_B))
        P_B = -ca.dot(n_last, _t(-psi / 2))
        Q_B = ca.dot(n_last, _nr(-psi / 2))
        eq("clamp_p", c_p - (P["mu_B"] * P["sgnQB"] * Q_B - P_B))
        eq("clamp_m", c_m - (P["mu_B"] * P["sgnQB"] * Q_B + P_B))
        le("compl_clamp_p", b_p * c_p, P["tau"])
        le("compl_clamp_m", b_m * c_m, P["tau"])
        out.update(dl_B=dl_B, s_B=s_B0 + dl_A - dl_B, P_B=P_B, Q_B=Q_B, b_p=b_p, b_m=b_m, c_p=c_p, c_m=c_m)

        x = V.vector()
        self.vars = V
        self.nx = V.size
        self.np = p.numel()
        self.lbg = np.array(lbg)
        self.ubg = np.array(ubg)
        self.nlp = {"x": x, "p": p, "f": ca.SX(0), "g": ca.vertcat(*g)}
        self.outputs = ca.Function(
            "outputs", [x, p], [ca.vertcat(*[out[k] for k in OUTPUTS])], ["x", "p"], ["y"]
        )
        self._solvers: dict[tuple, ca.Function] = {}

    # -- solver instances -------------------------------------------------------------
    def solver(self, *, warm: bool, tol: float, max_iter: int, print_level: int) -> ca.Function:
        """An Ipopt instance for this NLP (cached per option set)."""
        key = (warm, tol, max_iter, print_level)
        if key not in self._solvers:
            ipopt = {
                "tol": tol,
                "constr_viol_tol": tol,
                "max_iter": max_iter,
                "print_level": print_level,
                "sb": "yes",
                "hessian_approximation": "exact",
                "mu_strategy": "adaptive",
                "bound_relax_factor": 0.0,
            }
            if warm:
                ipopt.update(
                    warm_start_init_point="yes",
                    mu_init=1e-9,
                    warm_start_bound_push=1e-12,
                    warm_start_slack_bound_push=1e-12,
                    warm_start_mult_bound_push=1e-12,
                    mu_strategy="monotone",
                )
            # evaluation warnings (NaN on a trial point) are Ipopt's business: it backtracks
            opts = {"ipopt": ipopt, "print_time": False, "error_on_fail": False, "show_eval_warnings": False}
            self._solvers[key] = ca.nlpsol(self._name(warm), "ipopt", self.nlp, opts)
        return self._solvers[key]

    def _name(self, warm: bool) -> str:
        wall = "" if self.pattern.wall is None else "_" + self.pattern.wall.value
        return f"eq_{self.pattern.contact.value}{wall}_{'warm' if warm else 'cold'}"

    # -- packing ------------------------------------------------------------------------
    def index(self, name: str) -> slice:
        return self.vars.slices[name]

    def pack(self, values: dict[str, float | np.ndarray]) -> np.ndarray:
        """Decision vector from named blocks (missing blocks are zero)."""
        x = np.zeros(self.nx)
        for name, v in values.items():
            if name in self.vars.slices:
                # CasADi vec() is column-major: transpose the (4, N+1) node array accordingly.
                x[self.vars.slices[name]] = np.asarray(v, dtype=float).reshape(-1, order="F")
        return x

    def unpack(self, x: np.ndarray) -> dict[str, np.ndarray]:
        out = {}
        for name, sym in zip(self.vars.names, self.vars.syms, strict=True):
            out[name] = np.asarray(x[self.vars.slices[name]]).reshape(sym.shape, order="F")
        return out

    def evaluate(self, x: np.ndarray, p: np.ndarray) -> dict[str, float]:
        y = np.asarray(self.outputs(x, p)).ravel()
        return dict(zip(OUTPUTS, (float(v) for v in y), strict=True))


@functools.lru_cache(maxsize=64)
def get_problem(pattern: Pattern, disc: Discretisation) -> EquilibriumProblem:
    """The cached :class:`EquilibriumProblem` for ``(pattern, disc)``: built once per process."""
    return EquilibriumProblem(pattern, disc)
