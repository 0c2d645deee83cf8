"""Multiple-shooting equilibrium NLP in CasADi, one per (pattern, discretisation, channel family).

The rod state (theta, x, y, M) lives on the shooting nodes of every free segment; segment
lengths are unknowns; the channel's parameters, friction coefficients, rolling references and the
complementarity relaxation are parameters; control mode and friction modes are set through
variable bounds. Each problem is built once (:func:`get_problem` caches it) and re-solved
with new parameters, bounds and a primal-dual warm start (docs/model.md, "Numerical method").

:class:`Builder` links the segments: clamp A, the first free segment, the pattern's own unknowns
and constraints (:meth:`elastica_nlp.mechanics.patterns.Pattern.build`), the last free segment, clamp B and
the length and friction conditions. The channel supplies the clamps, the reference length and the
walls (:mod:`elastica_nlp.channels`).

Sign conventions: ``docs/model.md``. Equation numbers: Liu & Chen (2012).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..channels import Channel
from ..model.inputs import Discretisation
from .builder import (
    COMMON_PARAMETERS,
    OUTPUTS,
    Builder,
    _nr,
    _t,
    make_interval,
    output_names,
    parameter_names,
)
from .patterns import Pattern

__all__ = [
    "EquilibriumProblem",
    "ProblemCache",
    "Builder",
    "get_problem",
    "COMMON_PARAMETERS",
    "OUTPUTS",
    "output_names",
    "parameter_names",
    "make_interval",
]


class EquilibriumProblem:
    """The equilibrium NLP of one contact pattern, discretisation and channel family.

    Parameters
    ----------
    pattern : Pattern
        Geometric contact pattern (the sequence of contact regions: wall and point or line).
    disc : Discretisation
        Shooting intervals per free segment and RK4 substeps per interval.
    channel : Channel
        Any channel of the family the problem serves (its parameters are NLP parameters).
    """

    def __init__(self, pattern: Pattern, disc: Discretisation, channel: Channel) -> None:
        self.pattern = pattern
        self.disc = disc
        self.family = channel.family()
        self.parameter_names = parameter_names(channel, pattern)
        self.output_names = output_names(pattern)
        self._channel = channel
        b = _build(pattern, disc, channel, ca.SX)
        x = b.V.vector()
        self.vars = b.V
        self.nx = b.V.size
        self.np = b.p.numel()
        self.g_names = b.g_names
        self.lbg = np.array(b.lbg)
        self.ubg = np.array(b.ubg)
        self.nlp = {"x": x, "p": b.p, "f": ca.SX(0), "g": ca.vertcat(*b.g)}
        self.outputs = ca.Function(
            "outputs", [x, b.p], [ca.vertcat(*[b.out[k] for k in self.output_names])], ["x", "p"], ["y"]
        )
        self._solvers: dict[tuple, ca.Function] = {}
        self._mx = None

    def equalities_mx(self):
        """(x, p, g) in MX: the equality constraints (rows with lbg = ubg, in order), each segment's
        shooting intervals one mapped call of the (compiled where a compiler is present) interval."""
        if self._mx is None:
            from .compiled import interval_function

            b = _build(self.pattern, self.disc, self._channel, ca.MX, interval_function(self.disc.substeps))
            rows = [i for i, (lo, hi) in enumerate(zip(b.lbg, b.ubg, strict=True)) if lo == hi]
            g = ca.vertcat(*b.g)
            self._mx = (b.V.vector(), b.p, g[rows])
        return self._mx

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
        regions = "".join(f"_{r.kind.value}_{r.wall.value}" for r in self.pattern.regions) or "_none"
        return f"eq{regions}_{'warm' if warm else 'cold'}"

    # -- packing ------------------------------------------------------------------------
    def index(self, name: str) -> slice:
        return self.vars.slices[name]

    def has(self, name: str) -> bool:
        return name in self.vars.slices

    def pack(self, values: dict[str, float | np.ndarray]) -> np.ndarray:
        """Decision vector from named blocks (missing blocks are zero)."""
        x = np.zeros(self.nx)
        for name, v in values.items():
            if name in self.vars.slices:
                # CasADi vec() is column-major: transpose the (rows, N+1) node arrays accordingly.
                x[self.vars.slices[name]] = np.asarray(v, dtype=float).reshape(-1, order="F")
        return x

    def unpack(self, x: np.ndarray) -> dict[str, np.ndarray]:
        out = {}
        for name, sym in zip(self.vars.names, self.vars.syms, strict=True):
            out[name] = np.asarray(x[self.vars.slices[name]]).reshape(sym.shape, order="F")
        return out

    def evaluate(self, x: np.ndarray, p: np.ndarray) -> dict[str, float]:
        y = np.asarray(self.outputs(x, p)).ravel()
        return dict(zip(self.output_names, (float(v) for v in y), strict=True))


def _build(pattern: Pattern, disc: Discretisation, channel: Channel, sym: type, interval=None) -> Builder:
    """Link clamp A, the segments, the pattern's own part and clamp B (eq. 10-15, 44) in ``sym``."""
    b = Builder(pattern, disc, channel, sym=sym, interval=interval)
    N = disc.nodes
    V = b.V
    xA, yA, thA, xB, yB, thB = channel.clamps_sx(b.pc_vec)

    M_A, Q_A, F_A, dl_A = V.add("M_A"), V.add("Q_A"), V.add("F_A"), V.add("dl_A")
    b_p, b_m, c_p, c_m = V.add("b_p"), V.add("b_m"), V.add("c_p"), V.add("c_m")
    b.Ls = [V.add(f"L{k + 1}") for k in range(pattern.n_segments)]
    b.Xs = [V.add(f"X{k + 1}", 4, N + 1) for k in range(pattern.n_segments)]
    b.dl_A = dl_A

    # Clamp A (eq. 10-12); internal force on the first segment is -f_A (docs/model.md).
    b.eq("bc_A", b.Xs[0][:, 0] - ca.vertcat(thA, xA, yA, M_A))
    b.n1 = -(F_A * _t(thA) + Q_A * _nr(thA))
    b.shoot(b.Xs[0], b.n1, b.Ls[0], "ode_1")  # eq. (6)-(9) with the force of eq. (2)-(3) before C
    nan = ca.SX(np.nan)
    b.out = {k: nan for k in output_names(pattern)}
    b.out.update(M_A=M_A, Q_A=Q_A, F_A=F_A, dl_A=dl_A)
    # the regions and the free segments beyond the first (each shot after the region before it)
    n_last, total = pattern.build(b)

    XB = b.Xs[-1][:, N]
    b.eq("bc_B", ca.vertcat(XB[0] - thB, XB[1] - xB, XB[2] - yB))  # eq. (13)-(15)
    dl_B = b.P["dlB_ref"] + b_p - b_m
    s_B0 = channel.s_b0_sx(b.pc_vec)
    # s_B = s_B0 + Delta_l with Delta_l = Delta_l_A - Delta_l_B, eq. (44)
    b.eq("length", total - (s_B0 + dl_A - dl_B))
    P_B = -ca.dot(n_last, _t(thB))
    Q_B = ca.dot(n_last, _nr(thB))
    # Coulomb friction at B, c+- = mu_B |Q_B| -+ P_B >= 0 with the sign of Q_B a parameter
    # (docs/model.md, "Coulomb friction as complementarity")
    b.eq("clamp_p", c_p - (b.P["mu_B"] * b.P["sgnQB"] * Q_B - P_B))
    b.eq("clamp_m", c_m - (b.P["mu_B"] * b.P["sgnQB"] * Q_B + P_B))
    # B slips out only at c+ = 0, in only at c- = 0 (docs/model.md, "Coulomb friction as complementarity")
    b.le("compl_clamp_p", b_p * c_p, b.P["tau"])
    b.le("compl_clamp_m", b_m * c_m, b.P["tau"])
    b.out.update(dl_B=dl_B, s_B=s_B0 + dl_A - dl_B, P_B=P_B, Q_B=Q_B, b_p=b_p, b_m=b_m, c_p=c_p, c_m=c_m)
    return b


class ProblemCache:
    """Built problems by ``(pattern, disc, channel.family())``: each built once and re-solved warm.

    Parameters
    ----------
    size : int
        Most problems kept (the oldest is dropped first): bounds the memory of a long session with
        many channel families and contact sequences.
    """

    def __init__(self, size: int = 128) -> None:
        if isinstance(size, bool) or not isinstance(size, int) or size < 1:
            raise ValueError(f"a problem cache holds at least 1 problem, got size={size!r}")
        self.size = size
        self._problems: dict[tuple, EquilibriumProblem] = {}

    def get(self, pattern: Pattern, disc: Discretisation, channel: Channel) -> EquilibriumProblem:
        """The problem of ``pattern`` and ``disc`` for ``channel``'s family (built on first use)."""
        key = (pattern, disc, channel.family())
        if key not in self._problems:
            if len(self._problems) >= self.size:
                self._problems.pop(next(iter(self._problems)))
            self._problems[key] = EquilibriumProblem(pattern, disc, channel)
        return self._problems[key]

    def __len__(self) -> int:
        return len(self._problems)

    def clear(self) -> None:
        self._problems.clear()


#: the process's cache, used by :func:`get_problem`
CACHE = ProblemCache()


def get_problem(pattern: Pattern, disc: Discretisation, channel: Channel) -> EquilibriumProblem:
    """The cached :class:`EquilibriumProblem` for ``(pattern, disc, channel.family())`` in the
    process's :data:`CACHE`: built once per process and family (e.g. every circular channel shares
    one problem per pattern and grid)."""
    return CACHE.get(pattern, disc, channel)
