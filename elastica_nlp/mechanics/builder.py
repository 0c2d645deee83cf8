"""The building blocks of the equilibrium NLP: the named decision vector, the shooting interval and
:class:`Builder`, which contact patterns and walls add their unknowns and constraints to.

Below :mod:`elastica_nlp.mechanics.patterns` (which builds through it) and
:mod:`elastica_nlp.mechanics.nlp` (which links clamp A, the segments, the pattern and clamp B into
one problem). Sign conventions: docs/model.md, "Equilibrium (eq. 6-9)"; equation numbers: Liu & Chen (2012).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca

from .._rk4 import rk4
from ..model.inputs import Discretisation

__all__ = ["Builder", "COMMON_PARAMETERS", "OUTPUTS", "parameter_names", "make_interval"]

#: Names of the parameter entries after the channel's own (:attr:`Channel.parameter_names`).
COMMON_PARAMETERS = ("mu_l", "mu_B", "S_ref", "dlB_ref", "tau", "sgnQB")

#: Names of the scalar outputs evaluated from a solution (nan where not applicable).
OUTPUTS = (
    "M_A", "Q_A", "F_A", "dl_A", "dl_B", "s_B", "P_B", "Q_B",
    "s_C", "theta_C", "R_C", "T_C", "M_C", "s_D", "theta_D", "R_D", "T_D", "mu", "S",
    "d_p", "d_m", "a_p", "a_m", "b_p", "b_m", "c_p", "c_m",
    "u_C", "u_D", "kappa_C", "kappa_D", "L_CD", "q_min",
)  # fmt: skip


def parameter_names(channel) -> tuple[str, ...]:
    """The NLP parameter vector's entry names for ``channel``."""
    return tuple(channel.parameter_names) + COMMON_PARAMETERS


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

    return ca.Function("rk4_interval", [X, n, h], [rk4(f, X, h, substeps)], ["X", "n", "h"], ["X_next"])


@dataclass
class _Vars:
    """Named blocks of the decision vector (no stride slicing)."""

    names: list[str] = field(default_factory=list)
    syms: list = field(default_factory=list)
    slices: dict[str, slice] = field(default_factory=dict)
    size: int = 0
    sym: type = ca.SX

    def add(self, name: str, rows: int = 1, cols: int = 1):
        s = self.sym.sym(name, rows, cols)
        self.names.append(name)
        self.syms.append(s)
        self.slices[name] = slice(self.size, self.size + rows * cols)
        self.size += rows * cols
        return s

    def vector(self) -> ca.SX:
        return ca.vertcat(*[ca.vec(s) for s in self.syms])


class Builder:
    """Decision variables, constraints and outputs of one NLP while it is built.

    Patterns and walls add to it through :meth:`eq`, :meth:`le` and ``V.add``; ``pc_vec`` are the
    channel's parameters, ``P`` the common ones by name, ``Xs``/``Ls`` the free segments' nodes and
    lengths, ``n1`` the internal force on the first segment, ``dl_A`` the length fed in at A.
    """

    def __init__(self, pattern, disc: Discretisation, channel, *, sym: type = ca.SX, interval=None) -> None:
        self.pattern, self.disc, self.channel = pattern, disc, channel
        self.N = disc.nodes
        self.sym = sym
        self.V = _Vars(sym=sym)
        nch = len(channel.parameter_names)
        self.p = sym.sym("p", nch + len(COMMON_PARAMETERS))
        split = ca.vertsplit(self.p)
        self.pc_vec = self.p[:nch] if nch else sym(0, 1)
        self.P = dict(zip(COMMON_PARAMETERS, split[nch:], strict=True))
        self.g: list[ca.SX] = []
        self.lbg: list[float] = []
        self.ubg: list[float] = []
        self.g_names: list[str] = []
        # SX (the Ipopt NLP): every interval inlined; MX (the Newton system): one mapped call per
        # segment of ``interval`` (possibly compiled, elastica_nlp.mechanics.compiled)
        self.interval = interval or make_interval(disc.substeps)
        self.out: dict = {}

    def eq(self, name: str, expr) -> None:
        self.g.append(ca.vec(expr))
        k = expr.numel()
        self.lbg.extend([0.0] * k)
        self.ubg.extend([0.0] * k)
        self.g_names.extend([name] * k)

    def le(self, name: str, expr, ub) -> None:
        # expr - ub <= 0 with a parametric right-hand side
        self.g.append(expr - ub)
        self.lbg.append(-ca.inf)
        self.ubg.append(0.0)
        self.g_names.append(name)

    def shoot(self, X, n, L, name: str) -> None:
        h = L / self.N
        if self.sym is ca.MX:
            nxt = self.interval.map(self.N)(X[:, : self.N], ca.repmat(n, 1, self.N), ca.repmat(h, 1, self.N))
            # the same rows in the same order as the SX version's interval-by-interval constraints
            self.eq(name, X[:, 1:] - nxt)
            return
        for i in range(self.N):
            self.eq(name, X[:, i + 1] - self.interval(X[:, i], n, h))
