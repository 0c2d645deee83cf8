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

__all__ = [
    "Builder",
    "COMMON_PARAMETERS",
    "OUTPUTS",
    "REGION_OUTPUTS",
    "parameter_names",
    "output_names",
    "region_suffix",
    "make_interval",
]

#: Names of the parameter entries after the channel's own (:attr:`Channel.parameter_names`).
COMMON_PARAMETERS = ("mu_l", "mu_B", "S_ref", "dlB_ref", "tau", "sgnQB")

#: Names of the scalar outputs evaluated from a solution (nan where not applicable).
OUTPUTS = (
    "M_A", "Q_A", "F_A", "dl_A", "dl_B", "s_B", "P_B", "Q_B",
    "s_C", "theta_C", "R_C", "T_C", "M_C", "s_D", "theta_D", "R_D", "T_D", "mu", "S",
    "d_p", "d_m", "a_p", "a_m", "b_p", "b_m", "c_p", "c_m",
    "u_C", "u_D", "kappa_C", "kappa_D", "L_CD", "q_min",
)  # fmt: skip


#: The outputs every contact region has: region 0 under these names (in :data:`OUTPUTS`), region k >= 1
#: with the suffix ``_{k+1}`` (:func:`region_suffix`), appended after :data:`OUTPUTS`.
REGION_OUTPUTS = (
    "s_C", "theta_C", "R_C", "T_C", "M_C", "s_D", "theta_D", "R_D", "T_D", "mu", "S",
    "d_p", "d_m", "a_p", "a_m", "u_C", "u_D", "kappa_C", "kappa_D", "L_CD", "q_min",
)  # fmt: skip


def region_suffix(k: int) -> str:
    """The name suffix of contact region ``k`` (0-based): '' for the first, '_{k+1}' after it."""
    return "" if k == 0 else f"_{k + 1}"


def _regions(pattern) -> int:
    return 0 if pattern is None else len(pattern.regions)


def parameter_names(channel, pattern=None) -> tuple[str, ...]:
    """The NLP parameter vector's entry names for ``channel`` (and ``pattern``: the rolling references
    ``S_ref_2``, ``S_ref_3``, ... of its regions after the first, after today's entries)."""
    extra = tuple(f"S_ref{region_suffix(k)}" for k in range(1, _regions(pattern)))
    return tuple(channel.parameter_names) + COMMON_PARAMETERS + extra


def output_names(pattern=None) -> tuple[str, ...]:
    """The names of the outputs of ``pattern``'s NLP: :data:`OUTPUTS`, then :data:`REGION_OUTPUTS`
    of each region after the first with its suffix."""
    extra = tuple(f"{n}{region_suffix(k)}" for k in range(1, _regions(pattern)) for n in REGION_OUTPUTS)
    return OUTPUTS + extra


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
    channel's parameters, ``P`` the others by name (:func:`parameter_names`), ``Xs``/``Ls`` the free
    segments' nodes and lengths, ``n1`` the internal force on the first segment, ``dl_A`` the length
    fed in at A. A contact region adds its part through :meth:`scope`, which names it.
    """

    def __init__(self, pattern, disc: Discretisation, channel, *, sym: type = ca.SX, interval=None) -> None:
        self.pattern, self.disc, self.channel = pattern, disc, channel
        self.N = disc.nodes
        self.sym = sym
        self.V = _Vars(sym=sym)
        nch = len(channel.parameter_names)
        names = parameter_names(channel, pattern)[nch:]
        self.p = sym.sym("p", nch + len(names))
        split = ca.vertsplit(self.p)
        self.pc_vec = self.p[:nch] if nch else sym(0, 1)
        self.P = dict(zip(names, split[nch:], strict=True))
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

    def scope(self, k: int) -> _Scope:
        """Contact region ``k``'s view of the builder: its unknowns, constraints and rolling
        reference under the names of region ``k`` (:func:`region_suffix`)."""
        return _Scope(self, region_suffix(k))

    def shoot(self, X, n, L, name: str) -> None:
        h = L / self.N
        if self.sym is ca.MX:
            nxt = self.interval.map(self.N)(X[:, : self.N], ca.repmat(n, 1, self.N), ca.repmat(h, 1, self.N))
            # the same rows in the same order as the SX version's interval-by-interval constraints
            self.eq(name, X[:, 1:] - nxt)
            return
        for i in range(self.N):
            self.eq(name, X[:, i + 1] - self.interval(X[:, i], n, h))


class _ScopedVars:
    """``V.add`` of one region: the block is named with the region's suffix."""

    def __init__(self, V: _Vars, sfx: str) -> None:
        self._V, self._sfx = V, sfx

    def add(self, name: str, rows: int = 1, cols: int = 1):
        return self._V.add(name + self._sfx, rows, cols)


class _Scope:
    """What a region (and its wall's line-contact law) builds through: :meth:`Builder.eq`,
    :meth:`Builder.le` and ``V.add`` with the region's names; the grid and the parameters as the
    builder's; ``S_ref`` the region's own rolling reference. Region 0's scope has the names of a
    single contact, so its NLP is the one of a one-region pattern."""

    def __init__(self, b: Builder, sfx: str) -> None:
        self.b, self.sfx = b, sfx
        self.V = _ScopedVars(b.V, sfx)
        self.N, self.disc, self.channel, self.sym = b.N, b.disc, b.channel, b.sym
        self.pc_vec, self.P = b.pc_vec, b.P
        self.S_ref = b.P["S_ref" + sfx]

    def eq(self, name: str, expr) -> None:
        self.b.eq(name + self.sfx, expr)

    def le(self, name: str, expr, ub) -> None:
        self.b.le(name + self.sfx, expr, ub)
