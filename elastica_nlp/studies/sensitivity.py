"""Parametric sensitivities of computed paths: Delta_l_max, the sinusoid's output amplitudes, any history.

Every equilibrium of a path is the root of a **square system**: with its contact pattern and friction
modes fixed, the NLP's equality constraints g(x, p) = 0 in the variables not fixed by bounds
(:mod:`elastica_nlp.mechanics.newton`). The implicit function theorem gives its sensitivity to the
parameters p
(friction coefficients, the channel's own parameters, and the references S_ref and Delta_l_B(b) that
the path carries from step to step) with the input u held::

    J dx = -(dg/dp) dp,   J = dg/dx over the free variables,   dx/du = -J^-1 dg/du (the branch tangent).

Three things make a path's answer depend on the parameters beyond that (docs/model.md,
"Sensitivities"):

1. **Located events.** A transition, and the slip of clamp B that ends a maximal insertion, happens at
   an input u* where an event function e(x, p) vanishes. Its location moves with the parameters,
   du*/dtheta = -(de/dtheta)/(de/du), and every quantity there moves by its tangent times du*/dtheta:
   the bordered ("augmented") system of the equations and e = 0 in (x, u).
2. **References.** A rolling contact keeps the slip S = S_ref it had when it started rolling; a stuck
   clamp keeps Delta_l_B = Delta_l_B(b) from when it stuck. These references are the previous
   equilibrium's values, so their derivatives are carried forward along the path. A reference that the
   branch does not hold (sliding: S free; B slipping: Delta_l_B free) does not affect the physical state.
3. **Contact onset.** A new contact starts rolling with the slip of the touching configuration: the point
   contact at R_C = 0 (sliding mode) at its own located input.

The derivatives are those of the discretised model (the same grid and equations as the solves), so they
agree with central differences of re-solved paths to the accuracy of those re-solves
(tests/test_sensitivity.py).

Parameters (``theta``): ``mu_wall`` (mu_l), ``mu_clamp`` (mu_B), and the channel's own parameters that
the NLP takes: ``psi`` [rad] (or ``psi_deg`` [deg]), ``eta`` and, for the ellipse, ``aspect``.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
import scipy.sparse.linalg as spla

from .._validate import check_instance
from ..channels import Channel
from ..drivers.paths import MaxInsertion, Path, sinusoid_input
from ..mechanics.equilibrium import Reference, StepResult, _bounds, parameter_vector
from ..mechanics.newton import square_system
from ..mechanics.nlp import OUTPUTS, EquilibriumProblem, get_problem
from ..mechanics.patterns import ClampMode, Contact, Control, WallMode
from ..stepping.events import EventKey, EventKind

__all__ = [
    "DEFAULT_PARAMETERS",
    "PARAMETER_UNITS",
    "MaxInsertionSensitivity",
    "PathSensitivity",
    "SensitivityError",
    "SinusoidSensitivity",
    "available_parameters",
    "load_unload_sensitivities",
    "max_insertion_sensitivities",
    "path_sensitivities",
    "sensitivity_column_names",
    "sensitivity_columns",
    "sinusoid_sensitivities",
]

#: The parameters of :func:`max_insertion_sensitivities` and :func:`sinusoid_sensitivities` by default.
DEFAULT_PARAMETERS = ("mu_wall", "mu_clamp", "eta", "psi")

#: Unit of each parameter a derivative is taken with respect to.
PARAMETER_UNITS = {
    "mu_wall": "dimensionless",
    "mu_clamp": "dimensionless",
    "psi": "rad",
    "psi_deg": "deg",
    "eta": "dimensionless",
    "aspect": "dimensionless",
}

#: parameter -> (NLP parameter name, factor d(NLP parameter)/d(parameter))
_P_ENTRY = {
    "mu_wall": ("mu_l", 1.0),
    "mu_clamp": ("mu_B", 1.0),
    "psi": ("psi", 1.0),
    "psi_deg": ("psi", math.pi / 180.0),
    "eta": ("eta", 1.0),
    "aspect": ("aspect", 1.0),
}

#: The scalar results whose derivatives are columns (:func:`sensitivity_column_names`).
_SCALARS = ("dl_max", "F_max", "output_top", "output_valley")

#: Quantities whose derivatives :class:`PathSensitivity` reports for every equilibrium.
QUANTITIES = ("F_A", "dl_A", "dl_B", "dl")

_IY = {k: i for i, k in enumerate(OUTPUTS)}
#: accepted residual of a result's equations at its stored solution (solver tolerance 1e-12)
_RESIDUAL_TOL = 1e-8
#: accepted mismatch between a result's reference and the value it was taken from
_REF_TOL = 1e-8


class SensitivityError(RuntimeError):
    """The derivative asked for cannot be computed for this path (the message says why)."""


def available_parameters(channel) -> tuple[str, ...]:
    """The parameter names derivatives can be taken with respect to on ``channel``."""
    check_instance("channel", channel, Channel, "e.g. CircularChannel.from_degrees(150, 0.8)")
    own = tuple(n for n in ("psi", "psi_deg", "eta", "aspect") if _P_ENTRY[n][0] in channel.parameter_names)
    return ("mu_wall", "mu_clamp") + own


def _check_parameters(channel, parameters) -> tuple[str, ...]:
    if isinstance(parameters, str) or not isinstance(parameters, Sequence):
        raise TypeError(
            f"parameters must be a sequence of names such as ('mu_wall', 'mu_clamp'), got {parameters!r}"
        )
    names = tuple(parameters)
    ok = available_parameters(channel)
    if not names:
        raise ValueError(f"parameters must name at least one of {', '.join(ok)}")
    for n in names:
        if n not in ok:
            raise ValueError(
                f"cannot differentiate with respect to {n!r} on the channel '{channel.label}': "
                f"expected one of {', '.join(ok)}"
            )
    if len(set(names)) != len(names):
        raise ValueError(f"parameters must not repeat a name, got {names!r}")
    return names


def _theta_matrix(prob, names: tuple[str, ...]) -> np.ndarray:
    """dp/dtheta (NLP parameters x theta), without the reference rows."""
    P = np.zeros((prob.np, len(names)))
    for j, n in enumerate(names):
        entry, factor = _P_ENTRY[n]
        P[prob.parameter_names.index(entry), j] = factor
    return P


# -- per-problem derivative functions ----------------------------------------------------------------------
_FUNCS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _functions(prob) -> tuple[ca.Function, ca.Function]:
    """(g, dg/dx, dg/dp) from the MX equalities and (y, dy/dx, dy/dp) from the outputs, built once."""
    f = _FUNCS.get(prob)
    if f is None:
        x, p, g = prob.equalities_mx()
        fg = ca.Function("sens_g", [x, p], [g, ca.jacobian(g, x), ca.jacobian(g, p)])
        xs, ps = ca.SX.sym("x", prob.nx), ca.SX.sym("p", prob.np)
        y = prob.outputs(xs, ps)
        fy = ca.Function("sens_y", [xs, ps], [y, ca.jacobian(y, xs), ca.jacobian(y, ps)])
        f = _FUNCS[prob] = (fg, fy)
    return f


def _input_name(control: Control) -> str:
    return "F_A" if control is Control.FORCE else "dl_A"


@dataclass
class _Point:
    """One equilibrium as the root of its square system, factorised: the IFT's linear algebra."""

    prob: EquilibriumProblem
    x: np.ndarray
    p: np.ndarray
    free: np.ndarray
    input_index: int
    lu: Any  # scipy.sparse.linalg.SuperLU of the free columns
    Jx: object  # dg/dx, all variables (sparse)
    Jp: np.ndarray
    y: np.ndarray
    Yx: np.ndarray
    Yp: np.ndarray
    tangent: np.ndarray

    @property
    def ty(self) -> np.ndarray:
        """dy/du along the branch."""
        return self.Yx @ self.tangent

    def hold_input(self, dp: np.ndarray) -> np.ndarray:
        """dx/dtheta with the input held, for parameter derivatives ``dp`` (NLP parameters x theta)."""
        rhs = self.Jp @ dp
        D = np.zeros((self.x.size, dp.shape[1]))
        D[self.free] = -self.lu.solve(np.asarray(rhs, dtype=float))
        return D


def _point(prob, x: np.ndarray, p: np.ndarray, lbx: np.ndarray, ubx: np.ndarray, control: Control) -> _Point:
    fg, fy = _functions(prob)
    g, Jx, Jp = fg(x, p)
    res = float(np.max(np.abs(np.asarray(g)))) if g.numel() else 0.0
    if not res <= _RESIDUAL_TOL:
        raise SensitivityError(f"an equilibrium does not satisfy its equations (residual {res:.3g})")
    free = np.flatnonzero(lbx != ubx)
    Jx = Jx.sparse()
    if Jx.shape[0] != free.size:
        raise SensitivityError(f"not a square system: {Jx.shape[0]} equations in {free.size} free variables")
    try:
        lu = spla.splu(Jx[:, free].tocsc())
    except RuntimeError as exc:  # exactly singular: a limit point of the branch
        raise SensitivityError(f"the Jacobian of the equilibrium equations is singular ({exc})") from None
    i_in = prob.index(_input_name(control)).start
    t = np.zeros(prob.nx)
    t[free] = -lu.solve(np.asarray(Jx[:, i_in].toarray()).ravel())
    t[i_in] = 1.0
    if not np.all(np.isfinite(t)):
        raise SensitivityError("the Jacobian of the equilibrium equations is numerically singular")
    y, Yx, Yp = fy(x, p)
    return _Point(
        prob, x, p, free, i_in, lu, Jx, np.asarray(Jp.sparse().toarray()), np.asarray(y).ravel(),
        np.asarray(Yx.sparse().toarray()), np.asarray(Yp.sparse().toarray()), t,
    )  # fmt: skip


def _p_vector(prob, r: StepResult, slip: float, dl_B: float, sgnQB: float) -> np.ndarray:
    # tau = 1e6 enters only the complementarity inequalities, not the equalities
    ref = Reference(slips=(slip, *r.reference.slips[1:]), dl_B=dl_B)
    return parameter_vector(prob, r.channel, r.friction, ref, sgn_q_b=sgnQB)


def _result_point(r: StepResult) -> _Point:
    """The square system of a stored result at its solution (the sign of Q_B in the clamp slacks is a
    discrete parameter of the solve: the one its equations hold with)."""
    if r._x is None:
        raise SensitivityError(f"the equilibrium at input {r.value:.10g} carries no solution vector")
    prob = get_problem(r.pattern, r.discretisation, r.channel)
    lbx, ubx = _bounds(prob, r.channel, r.friction, r.control, r.value, r.wall_modes, r.clamp_mode)
    qb = r.values.get("Q_B", 0.0)
    first = 1.0 if not (math.isfinite(qb) and qb < 0) else -1.0
    err: SensitivityError | None = None
    for s in (first, -first):
        p = _p_vector(prob, r, r.reference.slip, r.reference.dl_B, s)
        try:
            return _point(prob, np.asarray(r._x, dtype=float), p, lbx, ubx, r.control)
        except SensitivityError as exc:
            err = exc
    raise SensitivityError(f"equilibrium at input {r.value:.10g} ({r.label}): {err}")


def _wall_holds(r: StepResult) -> bool:
    """Rolling keeps S = S_ref (with mu_l = 0 the contact always slides)."""
    return r.pattern.contact is not Contact.NONE and r.wall_mode is WallMode.ROLL and r.friction.mu_wall > 0


def _clamp_holds(r: StepResult) -> bool:
    """B stuck keeps Delta_l_B = Delta_l_B(b)."""
    return r.clamp_mode is ClampMode.STICK


@dataclass
class _State:
    """A point of the path with its parameter derivatives."""

    result: StepResult
    point: _Point
    dp: np.ndarray  # total dp/dtheta, references included
    D_loc: np.ndarray  # dx/dtheta with the input held
    du: np.ndarray | None  # d(input)/dtheta; None where unknown
    wall_holds: bool  # this branch keeps S = S_ref
    clamp_holds: bool  # this branch keeps Delta_l_B = Delta_l_B(b)
    rate_zero: str | None = None  # "S" or "dl_B": stationary in the input here (a slip reversal)
    dy_loc: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.dy_loc = self.point.Yx @ self.D_loc + self.point.Yp @ self.dp

    @property
    def ref_derivative(self) -> np.ndarray:
        i = [self.point.prob.parameter_names.index(k) for k in ("S_ref", "dlB_ref")]
        return self.dp[i]

    @property
    def dy(self) -> np.ndarray | None:
        if self.du is None:
            return None
        return self.dy_loc + np.outer(self.point.ty, self.du)

    @property
    def D(self) -> np.ndarray | None:
        return None if self.du is None else self.D_loc + np.outer(self.point.tangent, self.du)


def _carried(src: _State, quantity: str, value: float) -> np.ndarray:
    """d(quantity at ``src``)/dtheta, for a reference taken from it (``value`` is the reference)."""
    r = src.result
    y = src.point.y[_IY[quantity]]
    if quantity == "S" and not math.isfinite(y):
        y = 0.0  # no contact: the stepper's reference slip is 0
    if not abs(y - value) <= _REF_TOL * max(1.0, abs(y)):
        raise SensitivityError(
            f"the reference {quantity} = {value:.12g} of an equilibrium does not match the value "
            f"{y:.12g} of the state it should come from (input {r.value:.10g}, {r.label})"
        )
    if src.wall_holds if quantity == "S" else src.clamp_holds:
        # constant along src's branch: S = S_ref (rolling) or Delta_l_B = Delta_l_B(b) (stuck)
        return src.ref_derivative[0 if quantity == "S" else 1]
    dy = src.dy
    if dy is not None:
        return dy[_IY[quantity]]
    if src.rate_zero == quantity:
        # located where its rate in the input vanishes: the location does not move it (first order)
        return src.dy_loc[_IY[quantity]]
    raise SensitivityError(
        f"{quantity} at input {r.value:.10g} ({r.label}) depends on where that input lies, which is not "
        "known for this equilibrium"
    )


def _make_state(result, point, P, dref, du, *, wall_holds=None, clamp_holds=None) -> _State:
    """A state on ``result``'s branch (or on the branch with the given modes)."""
    prob = point.prob
    dp = P.copy()
    dp[prob.parameter_names.index("S_ref")] = dref[0]
    dp[prob.parameter_names.index("dlB_ref")] = dref[1]
    wall = _wall_holds(result) if wall_holds is None else wall_holds
    clamp = _clamp_holds(result) if clamp_holds is None else clamp_holds
    return _State(result, point, dp, point.hold_input(dp), du, wall, clamp)


def _refs_from(src: _State, r: StepResult) -> np.ndarray:
    """Derivatives of the references ``r`` holds, taken from ``src`` (zero where ``r``'s branch
    does not hold them: its physical state does not depend on them)."""
    n = src.dp.shape[1]
    out = np.zeros((2, n))
    if _wall_holds(r):
        out[0] = _carried(src, "S", r.reference.slip)
    if _clamp_holds(r):
        out[1] = _carried(src, "dl_B", r.reference.dl_B)
    return out


def _event_du(state_at: _State, expr: dict[str, float]) -> np.ndarray:
    """du*/dtheta of the event e = sum(c * y[name]) = 0 on ``state_at``'s branch."""
    pt = state_at.point
    w = np.zeros(len(OUTPUTS))
    for k, c in expr.items():
        w[_IY[k]] = c
    de = w @ state_at.dy_loc
    du = float(w @ pt.ty)
    if not (math.isfinite(du) and abs(du) > 1e-12 * max(1.0, float(np.max(np.abs(de))) if de.size else 1.0)):
        raise SensitivityError(
            f"the event at input {state_at.result.value:.10g} is met tangentially (de/du = {du:.3g}): its "
            "location is not differentiable"
        )
    return -de / du


def _clamp_slack_at_zero(key: EventKey, r: StepResult, y: np.ndarray) -> dict[str, float]:
    """Force control, B slips (``max_force``): the clamp slack that reached zero."""
    return {"c_p": 1.0} if abs(y[_IY["c_p"]]) <= abs(y[_IY["c_m"]]) else {"c_m": 1.0}


def _curvature_margin(key: EventKey, r: StepResult, y: np.ndarray) -> dict[str, float]:
    """``point_to_line``: sw (kappa_w - M) at C."""
    eps = float(r.pattern.wall.eps)  # type: ignore[union-attr]
    return {key.output("kappa_C"): eps, key.output("M_C"): -eps}


def _line_extent(key: EventKey, r: StepResult, y: np.ndarray) -> dict[str, float]:
    """``line_to_point``: the contact angle theta_C - theta_D on the circle, else the length L_CD."""
    wall = r.channel.wall(r.pattern.wall)  # type: ignore[arg-type]  # a line contact has a wall
    if wall.tangent_parametrised:
        return {key.output("theta_C"): 1.0, key.output("theta_D"): -1.0}
    return {key.output("L_CD"): 1.0}


def _output(name: str, scale: float = 1.0):
    return lambda key, r, y: {key.output(name): scale}


def _rate(name: str):
    return lambda key, r, y: key.output(name)


#: the event function of each kind as a combination of outputs (the stepper's event functions,
#: :meth:`elastica_nlp.mechanics.patterns.Pattern.events`), or the name of the quantity whose rate
#: vanishes there (a slip that stops)
_EXPRESSIONS = {
    EventKind.CLAMP_OUT: lambda key, r, y: {"c_p": 1.0},
    EventKind.CLAMP_IN: lambda key, r, y: {"c_m": 1.0},
    EventKind.MAX_FORCE: _clamp_slack_at_zero,
    EventKind.SLIDE_FWD: _output("a_p"),
    EventKind.SLIDE_BWD: _output("a_m"),
    EventKind.SEPARATION: _output("R_C"),
    EventKind.RELEASE_C: _output("R_C"),
    EventKind.RELEASE_D: _output("R_D"),
    EventKind.POINT_TO_LINE: _curvature_margin,
    EventKind.LINE_TO_POINT: _line_extent,
    EventKind.SLIDE_TO_ROLL: _rate("S"),
    EventKind.CLAMP_STICK: lambda key, r, y: "dl_B",
}


def _event_expression(key: EventKey, r: StepResult, y: np.ndarray) -> dict[str, float] | str:
    """The event function of ``key`` on the branch of ``r`` as a combination of outputs, or the name
    of the quantity whose rate vanishes there (:data:`_EXPRESSIONS`)."""
    expr = _EXPRESSIONS.get(key.kind)
    if expr is None:
        raise SensitivityError(f"no sensitivity of the location of a '{key}' event")
    return expr(key, r, y)


def _on_branch(src: _State, u: float) -> _Point:
    """The equilibrium on ``src``'s branch (same pattern, modes, references) at input ``u``."""
    r = src.result
    prob = src.point.prob
    lbx, ubx = _bounds(prob, r.channel, r.friction, r.control, u, r.wall_modes, r.clamp_mode)
    sq = square_system(prob, lbx, ubx, _input_name(r.control))
    if sq is None:
        raise SensitivityError(f"the branch '{r.label}' is not a square system")
    x0 = np.clip(src.point.x + (u - r.value) * src.point.tangent, lbx, ubx)
    res = sq.solve(x0, src.point.p, lbx=lbx, ubx=ubx, tol=1e-12)
    if not res.converged:
        raise SensitivityError(f"the branch '{r.label}' cannot be re-solved at input {u:.10g}: {res.message}")
    return _point(prob, res.x, src.point.p, lbx, ubx, r.control)


def _touch(prev: _State, r: StepResult, P: np.ndarray) -> _State:
    """The touching configuration of a new contact: ``r``'s point contact at R_C = 0, sliding (the
    stepper's slip reference of the new contact), with its located input."""
    if r.pattern.contact is not Contact.POINT or prev.result.pattern.contact is not Contact.NONE:
        raise SensitivityError(f"a contact onset from '{prev.result.label}' to '{r.label}' is not modelled")
    cm = prev.result.clamp_mode
    if r.clamp_mode is not cm:
        raise SensitivityError(f"clamp B changes its mode at the contact onset at input {r.value:.10g}")
    prob = get_problem(r.pattern, r.discretisation, r.channel)
    lbx, ubx = _bounds(prob, r.channel, r.friction, r.control, r.value, WallMode.SLIDE_FWD, cm)
    x = np.asarray(r._x, dtype=float).copy()
    # the stepper solved the touch sliding forwards from the free state's reference slip 0: d+ = S
    ix = prob.index
    x[ix("d_p")], x[ix("d_m")], x[ix("a_p")] = r.values["S"], 0.0, 0.0
    sgn = 1.0 if r.values["Q_B"] >= 0 else -1.0
    p = _p_vector(prob, r, 0.0, r.reference.dl_B, sgn)
    sq = square_system(prob, lbx, ubx, _input_name(r.control))
    if sq is None:
        raise SensitivityError("the touching configuration is not a square system")
    res = sq.solve(np.clip(x, lbx, ubx), p, lbx=lbx, ubx=ubx, tol=1e-12)
    if not res.converged:
        raise SensitivityError(
            f"the touching configuration at input {r.value:.10g} does not solve: {res.message}"
        )
    pt = _point(prob, res.x, p, lbx, ubx, r.control)
    n = P.shape[1]
    dref = np.zeros((2, n))
    if cm is ClampMode.STICK:
        dref[1] = _carried(prev, "dl_B", r.reference.dl_B)
    touch = _make_state(r, pt, P, dref, None, wall_holds=False, clamp_holds=cm is ClampMode.STICK)
    touch.du = _event_du(touch, {"R_C": 1.0})  # the onset: R_C = 0 on the contact branch
    return touch


def _propagate(path: Path, names: tuple[str, ...], prescribed: set[float]) -> list[_State]:
    """Forward sensitivities along the path, one :class:`_State` per result (docs/model.md)."""
    results = path.results
    kinds = {id(e.result): e.key for e in path.events}
    states: list[_State] = []
    for k, r in enumerate(results):
        if r.control is not path.control:
            raise SensitivityError(
                f"the path changes to {r.control.value} control at input {r.value:.10g} (a fold passed in "
                "displacement control): sensitivities across a control change are not computed"
            )
        pt = _result_point(r)
        P = _theta_matrix(pt.prob, names)
        zero = np.zeros(len(names))
        if k == 0:
            if r.pattern.contact is not Contact.NONE or r.reference.slip != 0.0 or r.reference.dl_B != 0.0:
                raise SensitivityError("a path must start from the unloaded free rod for its sensitivities")
            states.append(_make_state(r, pt, P, np.zeros((2, len(names))), zero))
            continue
        prev = states[-1]
        kind = kinds.get(id(r))
        if kind is None:
            # a step: the references are the previous equilibrium's, the input one of the driver's
            states.append(_make_state(r, pt, P, _refs_from(prev, r), zero if r.value in prescribed else None))
            continue
        if kind.kind is EventKind.CONTACT:
            touch = _touch(prev, r, P)
            if touch.result.value != r.value:
                raise SensitivityError(
                    "the contact onset and its touching configuration are at different inputs"
                )
            states.append(_make_state(r, pt, P, _refs_from(touch, r), touch.du))
            continue
        same_branch = (r.pattern, r.wall_mode, r.clamp_mode) == (
            prev.result.pattern,
            prev.result.wall_mode,
            prev.result.clamp_mode,
        )
        if same_branch:
            # force control: the slip of B ends the path on the old branch, at the located input
            st = _make_state(r, pt, P, _refs_from(prev, r), None)
            expr = _event_expression(kind, r, pt.y)
            if isinstance(expr, str):
                raise SensitivityError(f"a '{kind}' event without a change of mode at input {r.value:.10g}")
            st.du = _event_du(st, expr)
            states.append(st)
            continue
        # a transition: the old branch at the located input ("at"), then the new branch from there
        if r.value == prev.result.value:
            at = prev  # located at the start of the step (a reversal of the input): no location of its own
        else:
            at_pt = _on_branch(prev, r.value)
            at = _make_state(prev.result, at_pt, _theta_matrix(at_pt.prob, names), prev.ref_derivative, None)
            expr = _event_expression(kind, prev.result, at_pt.y)
            if isinstance(expr, str):
                at.rate_zero = expr
            else:
                at.du = _event_du(at, expr)
        # the transition point is one configuration, seen from both branches: same input
        st = _make_state(r, pt, P, _refs_from(at, r), None if at.du is None else at.du.copy())
        states.append(st)
    return states


# -- public results ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PathSensitivity:
    """Derivatives of every equilibrium of a path with respect to the parameters.

    Attributes
    ----------
    parameters : tuple of str
        The parameters theta, in the column order of the derivative arrays (units in
        :data:`PARAMETER_UNITS`).
    inputs : numpy.ndarray
        Each equilibrium's input: F_A [EI/r_o^2] or Delta_l_A [r_o].
    located : numpy.ndarray of bool
        True where the input is a located event (its derivative is then included).
    values : dict of str to numpy.ndarray
        F_A, dl_A, dl_B and dl (= dl_A - dl_B) of each equilibrium (dimensionless, eq. 4-5).
    derivatives : dict of str to numpy.ndarray
        d(quantity)/d(theta), shape (equilibria, parameters); NaN where not available (an equilibrium at
        an input that is neither prescribed nor a located event, e.g. a halved step after a transition;
        Delta_l_B with B stuck is always available: it is the reference carried from when B stuck).
    """

    parameters: tuple[str, ...]
    inputs: np.ndarray
    located: np.ndarray
    values: dict[str, np.ndarray]
    derivatives: dict[str, np.ndarray]

    def derivative(self, quantity: str, parameter: str) -> np.ndarray:
        """d(quantity)/d(parameter) at every equilibrium (``quantity`` one of F_A, dl_A, dl_B, dl)."""
        if quantity not in self.derivatives:
            raise ValueError(f"quantity must be one of {', '.join(QUANTITIES)}, got {quantity!r}")
        if parameter not in self.parameters:
            raise ValueError(f"parameter must be one of {', '.join(self.parameters)}, got {parameter!r}")
        return self.derivatives[quantity][:, self.parameters.index(parameter)]


def _quantity_rows(st: _State) -> dict[str, np.ndarray]:
    n = st.dp.shape[1]
    dy = st.dy
    out = {}
    for q in ("F_A", "dl_A", "dl_B"):
        out[q] = dy[_IY[q]] if dy is not None else np.full(n, np.nan)
    if dy is None and st.clamp_holds:
        out["dl_B"] = st.ref_derivative[1]  # Delta_l_B = Delta_l_B(b): independent of the input's location
    out["dl"] = out["dl_A"] - out["dl_B"]
    return out


def path_sensitivities(
    path: Path,
    parameters: Sequence[str] = DEFAULT_PARAMETERS,
    *,
    inputs: Sequence[float] | np.ndarray | None = None,
) -> PathSensitivity:
    """Derivatives of every equilibrium of ``path`` with respect to ``parameters``.

    Parameters
    ----------
    path : Path
        A computed path (:func:`~elastica_nlp.drivers.paths.sinusoid`,
        :func:`~elastica_nlp.drivers.paths.displacement_history`,
        ``max_insertion(...).path``, ...) that starts from the unloaded free rod.
    parameters : sequence of str
        Names among ``mu_wall``, ``mu_clamp``, ``psi`` [rad], ``psi_deg`` [deg], ``eta`` and (ellipse)
        ``aspect``: :func:`available_parameters`.
    inputs : sequence of float, optional
        The inputs the driver was asked for (Delta_l_A [r_o] or F_A [EI/r_o^2]): equilibria there get
        derivatives at that fixed input. Default: for a sinusoid its own samples, otherwise none (only
        the start and the located events are then at known inputs).

    Raises
    ------
    SensitivityError
        The path passes a control change (a fold) or an equilibrium whose system is singular.
    """
    if not isinstance(path, Path):
        raise TypeError(
            f"path must be a Path (from sinusoid, displacement_history, ...), got {type(path).__name__}"
        )
    names = _check_parameters(path.channel, parameters)
    if inputs is None:
        if path.kind == "sinusoid":
            m = path.meta
            inputs = sinusoid_input(m["amplitude"], m["cycles"], m["steps_per_quarter"])
        else:
            inputs = ()
    prescribed = {float(u) for u in np.asarray(inputs, dtype=float).ravel()}
    states = _propagate(path, names, prescribed)
    rows = [_quantity_rows(s) for s in states]
    kinds = {id(e.result) for e in path.events}
    return PathSensitivity(
        parameters=names,
        inputs=np.array([s.result.value for s in states]),
        located=np.array([id(s.result) in kinds for s in states]),
        values={q: np.array([s.result.values[q] for s in states]) for q in QUANTITIES},
        derivatives={
            q: np.array([row[q] for row in rows]).reshape(len(rows), len(names)) for q in QUANTITIES
        },
    )


@dataclass(frozen=True)
class MaxInsertionSensitivity:
    """Derivatives of the maximal insertion (or extraction) with respect to the parameters.

    Attributes
    ----------
    parameters : tuple of str
        theta, with units in :data:`PARAMETER_UNITS` (``psi`` in rad, ``psi_deg`` in deg).
    dl_max, F_max : float
        Delta_l_max [r_o] and the force where B slips [EI/r_o^2] (signed: < 0 when pulling).
    d_dl_max, d_F_max : dict of str to float
        d(Delta_l_max)/d(theta) [r_o per unit of theta] and d(F_max)/d(theta) [EI/r_o^2 per unit].
    direction, contact_at_protrusion : str
        As :class:`~elastica_nlp.drivers.paths.MaxInsertion`.
    """

    parameters: tuple[str, ...]
    direction: str
    dl_max: float
    F_max: float
    d_dl_max: dict[str, float]
    d_F_max: dict[str, float]
    contact_at_protrusion: str

    def columns(self) -> dict[str, float]:
        """``d_dl_max_d_<theta>`` and ``d_F_max_d_<theta>`` for every parameter (one row of a sweep)."""
        out = {_column("dl_max", n): self.d_dl_max[n] for n in self.parameters}
        out.update({_column("F_max", n): self.d_F_max[n] for n in self.parameters})
        return out

    def to_dict(self) -> dict:
        return {
            "direction": self.direction,
            "dl_max": self.dl_max,
            "F_max": self.F_max,
            "contact_at_protrusion": self.contact_at_protrusion,
            "parameters": list(self.parameters),
            "units": {n: PARAMETER_UNITS[n] for n in self.parameters},
            **self.columns(),
        }


def max_insertion_sensitivities(
    m: MaxInsertion, parameters: Sequence[str] = DEFAULT_PARAMETERS
) -> MaxInsertionSensitivity:
    """d(Delta_l_max)/d(theta) and d(F_max)/d(theta) at the located slip of clamp B.

    The slip point solves the equilibrium equations together with the event c = 0 (c+ = mu_B sgn(Q_B)
    Q_B - P_B when pushing, c- when pulling) with F_A unknown: the implicit function theorem on that
    augmented system gives the derivatives including the moving slip point; where the contact there
    rolls, the slip it keeps is carried from the contact onset along the path (docs/model.md,
    "Sensitivities").

    Parameters
    ----------
    m : MaxInsertion
        From :func:`~elastica_nlp.drivers.paths.max_insertion`, with ``outcome == 'slips'``.
    parameters : sequence of str
        Among :func:`available_parameters` of the channel: ``mu_wall``, ``mu_clamp``, ``psi`` [rad]
        or ``psi_deg`` [deg], ``eta``, ``aspect`` (ellipse). Default ``DEFAULT_PARAMETERS``.

    Raises
    ------
    ValueError
        ``m`` has no Delta_l_max (B slips at once or holds at every force).
    SensitivityError
        The path cannot be differentiated (a fold followed in displacement control, a singular system).
    """
    if not isinstance(m, MaxInsertion):
        raise TypeError(f"m must be a MaxInsertion (from max_insertion), got {type(m).__name__}")
    names = _check_parameters(m.path.channel, parameters)
    if m.outcome != "slips" or m.dl_max is None:
        raise ValueError(f"there is no Delta_l_max to differentiate: outcome {m.outcome!r} ({m.reason})")
    return _at_slip(m.path, names, m.direction, m.dl_max, m.F_max, m.contact_at_protrusion)


def _at_slip(
    path: Path, names: tuple[str, ...], direction: str, dl_max: float, F_max: float, contact: str
) -> MaxInsertionSensitivity:
    """The derivatives at the located slip of B that ends ``path`` (a loading in force control)."""
    states = _propagate(path, names, set())
    last = states[-1]
    kind = next((e.key.kind for e in path.events if e.result is last.result), None)
    if kind is not EventKind.MAX_FORCE:
        raise SensitivityError("the maximal insertion's path does not end at the located slip of clamp B")
    dy = last.dy
    assert dy is not None  # the slip point's location is always computed
    d_dl = dy[_IY["dl_A"]] - dy[_IY["dl_B"]]
    sign = 1.0 if last.result.values["dl"] >= 0 else -1.0  # Delta_l_max = |Delta_l|
    return MaxInsertionSensitivity(
        parameters=names,
        direction=direction,
        dl_max=dl_max,
        F_max=F_max,
        d_dl_max={n: float(sign * d_dl[j]) for j, n in enumerate(names)},
        d_F_max={n: float(dy[_IY["F_A"], j]) for j, n in enumerate(names)},
        contact_at_protrusion=contact,
    )


def load_unload_sensitivities(
    path: Path, parameters: Sequence[str] = DEFAULT_PARAMETERS
) -> MaxInsertionSensitivity:
    """d(Delta_l_max)/d(theta) and d(F_max)/d(theta) of a load-unload cycle, from its loading part.

    The loading of a cycle is a maximal insertion on another force grid: it ends at the same located
    slip of clamp B, with every transition on the way located too, so its Delta_l_max and F_max are
    :func:`~elastica_nlp.drivers.paths.max_insertion`'s (to the solver's tolerances) and so are their
    derivatives, which are :func:`max_insertion_sensitivities`' on the path up to that slip. The
    unloading comes after the slip and does not enter.

    Parameters
    ----------
    path : Path
        From :func:`~elastica_nlp.drivers.paths.load_unload`, with ``meta["outcome"] == 'slips'``.
    parameters : sequence of str
        As :func:`max_insertion_sensitivities`.

    Raises
    ------
    ValueError
        The cycle has no Delta_l_max (B slips at once or holds at every force).
    SensitivityError
        The loading cannot be differentiated (a fold followed in displacement control, a singular
        system).
    """
    if not isinstance(path, Path):
        raise TypeError(f"path must be a Path (from load_unload), got {type(path).__name__}")
    if path.kind != "load_unload":
        raise ValueError(f"path must be a load-unload cycle (from load_unload), got a {path.kind!r} path")
    names = _check_parameters(path.channel, parameters)
    meta = path.meta
    if meta["outcome"] != "slips":
        raise ValueError(
            f"there is no Delta_l_max to differentiate: outcome {meta['outcome']!r} ({meta['reason']})"
        )
    slip = next(e.result for e in path.events if e.key.kind is EventKind.MAX_FORCE)
    k = next(i for i, r in enumerate(path.results) if r is slip)
    loading = path.results[: k + 1]
    kept = {id(r) for r in loading}
    part = Path(
        path.channel,
        path.friction,
        path.control,
        loading,
        [e for e in path.events if id(e.result) in kept],
        kind="load_unload_loading",
    )
    return _at_slip(
        part, names, meta["direction"], abs(meta["dl_max"]), meta["F_max"], slip.pattern.contact.value
    )


def _column(quantity: str, parameter: str) -> str:
    return f"d_{quantity}_d_{parameter}"


def sensitivity_column_names(
    parameters: Sequence[str] = DEFAULT_PARAMETERS, quantities: Sequence[str] = ("dl_max", "F_max")
) -> list[str]:
    """Column names ``d_<quantity>_d_<parameter>``, quantity by quantity, the parameters varying fastest.

    The default quantities are the columns of :func:`sensitivity_columns` and
    :meth:`MaxInsertionSensitivity.columns`; ``("output_top", "output_valley")`` gives those of
    :meth:`SinusoidSensitivity.columns`.
    """
    bad = [q for q in quantities if q not in _SCALARS]
    if bad:
        raise ValueError(f"quantities must be among {', '.join(_SCALARS)}, got {quantities!r}")
    return [_column(q, n) for q in quantities for n in parameters]


def sensitivity_columns(
    m: MaxInsertion, parameters: Sequence[str] = DEFAULT_PARAMETERS, *, errors: str = "raise"
) -> dict[str, float | None]:
    """Sweep columns ``d_dl_max_d_<theta>`` and ``d_F_max_d_<theta>`` of one maximal insertion.

    Parameters
    ----------
    m : MaxInsertion
        One point of a sweep.
    parameters : sequence of str
        As :func:`max_insertion_sensitivities`.
    errors : {'raise', 'none'}
        Where the path cannot be differentiated (:class:`SensitivityError`): raise, or return None cells.
        Without a Delta_l_max (B slips at once or holds) the cells are None either way.

    Returns
    -------
    dict
        Column name -> value (None where not applicable), keys as :func:`sensitivity_column_names`.
    """
    if not isinstance(m, MaxInsertion):
        raise TypeError(f"m must be a MaxInsertion (from max_insertion), got {type(m).__name__}")
    if errors not in ("raise", "none"):
        raise ValueError(f"errors must be 'raise' or 'none', got {errors!r}")
    cols = sensitivity_column_names(parameters)
    if m.outcome != "slips":
        _check_parameters(m.path.channel, parameters)
        return dict.fromkeys(cols)
    try:
        return dict(max_insertion_sensitivities(m, parameters).columns())
    except SensitivityError:
        if errors == "raise":
            raise
        return dict.fromkeys(cols)


@dataclass(frozen=True)
class SinusoidSensitivity:
    """Derivatives of a sinusoid's output amplitudes (Fig. 7) with respect to the parameters.

    Attributes
    ----------
    output_top, output_valley : float
        max Delta_l_B and -min Delta_l_B over the path [r_o] (as ``Path.summary()``).
    d_output_top, d_output_valley : dict of str to float
        Their derivatives [r_o per unit of theta]; 0 where B never slips that way (the output end
        does not move whatever the parameters, to first order).
    history : PathSensitivity
        The derivatives of every equilibrium of the path.
    """

    parameters: tuple[str, ...]
    output_top: float
    output_valley: float
    d_output_top: dict[str, float]
    d_output_valley: dict[str, float]
    history: PathSensitivity

    def columns(self) -> dict[str, float]:
        """``d_output_top_d_<theta>`` and ``d_output_valley_d_<theta>`` for every parameter (a sweep row)."""
        out = {_column("output_top", n): self.d_output_top[n] for n in self.parameters}
        out.update({_column("output_valley", n): self.d_output_valley[n] for n in self.parameters})
        return out


def sinusoid_sensitivities(
    path: Path,
    parameters: Sequence[str] = DEFAULT_PARAMETERS,
    *,
    inputs: Sequence[float] | np.ndarray | None = None,
) -> SinusoidSensitivity:
    """d(output_top)/d(theta) and d(output_valley)/d(theta) of a sinusoid (or any displacement history).

    The output end moves only while B slips; the amplitude is Delta_l_B where that slip ends (at a
    reversal of the input). Its derivative there includes what the path carried to that point: the
    slip of a rolling contact and Delta_l_B of a stuck clamp, and the located transitions on the way
    (docs/model.md, "Sensitivities").

    Parameters
    ----------
    path : Path
        From :func:`~elastica_nlp.drivers.paths.sinusoid` (its samples are known) or a displacement history.
    parameters : sequence of str
        As :func:`max_insertion_sensitivities`.
    inputs : sequence of float, optional
        The input samples Delta_l_A [r_o] of a displacement history (a sinusoid's own are known).
    """
    if not isinstance(path, Path):
        raise TypeError(f"path must be a Path (from sinusoid), got {type(path).__name__}")
    if path.control is not Control.DISPLACEMENT:
        raise ValueError(
            "output amplitudes exist in displacement control only (B never slips under force control)"
        )
    hist = path_sensitivities(path, parameters, inputs=inputs)
    dlB = hist.values["dl_B"]
    d = hist.derivatives["dl_B"]
    i_top, i_val = int(np.argmax(dlB)), int(np.argmin(dlB))
    for i, what in ((i_top, "top"), (i_val, "valley")):
        if not np.all(np.isfinite(d[i])):
            raise SensitivityError(
                f"the output {what} is reached at input {hist.inputs[i]:.10g}, whose location is not known"
            )
    names = hist.parameters
    return SinusoidSensitivity(
        parameters=names,
        output_top=float(dlB[i_top]),
        output_valley=float(-dlB[i_val]),
        d_output_top={n: float(d[i_top, j]) for j, n in enumerate(names)},
        d_output_valley={n: float(-d[i_val, j]) for j, n in enumerate(names)},
        history=hist,
    )
