"""One quasi-static equilibrium step: :func:`solve_equilibrium` and :class:`StepResult`.

The deciding solve relaxes the complementarity of slip and friction (Scholtes, d*a <= tau)
and so lets Ipopt choose rolling or sliding at the wall and stick or slip at clamp B. The
active set it found is then fixed through variable bounds and the same NLP is re-solved
exactly (the "polish"), warm-started. Every returned step is verified independently
(:mod:`elastica_nlp.mechanics.verify`); a step that fails is never returned as a success.
"""

from __future__ import annotations

import collections
import math
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .._validate import check_bool, check_enum, check_instance, check_optional
from ..channels import Channel
from ..model.inputs import Discretisation, Friction, SolverOptions, check_finite
from ..runtime.interrupt import deferring
from .newton import square_system
from .nlp import EquilibriumProblem, get_problem
from .patterns import ClampMode, Contact, Control, Pattern, WallMode
from .verify import Shape, Verification, verify

__all__ = [
    "Reference",
    "Guess",
    "StepResult",
    "EquilibriumError",
    "solve_equilibrium",
    "arc_guess",
    "PROFILE",
]

#: Diagnostics for benchmarks, in memory only (never in result files): over every
#: :func:`solve_equilibrium` call of this process, "calls", "seconds" (the whole call),
#: "verify_seconds" (the independent verification), "newton_solves"/"newton_iterations" and
#: "ipopt_solves"/"ipopt_iterations". ``PROFILE.clear()`` starts a new count.
PROFILE: collections.Counter = collections.Counter()

_INF = math.inf
#: Ipopt iterations of the fallback after a failed Newton solve from a primal-dual warm start
WARM_FALLBACK_ITER = 30


@dataclass(frozen=True)
class Reference:
    """Values of the previous step that path-dependent conditions refer to.

    Parameters
    ----------
    slip : float
        Accumulated forward slip S_(b) = Delta_l_A - s_C - rho theta_C at the wall contact [-]
        (rolling keeps S equal to it; docs/model.md, corrected eq. 18).
    dl_B : float
        Delta_l_B at the previous step [-] (B stuck keeps it).
    """

    slip: float = 0.0
    dl_B: float = 0.0

    @classmethod
    def handed_on(cls, r: StepResult) -> Reference:
        """The references the next step on ``r``'s branch starts from: its slip S (0 without a
        wall contact) and its Delta_l_B."""
        s = r.values.get("S", math.nan)
        return cls(slip=s if math.isfinite(s) else 0.0, dl_B=r.values["dl_B"])

    def __post_init__(self) -> None:
        object.__setattr__(self, "slip", check_finite("reference slip", self.slip))
        object.__setattr__(self, "dl_B", check_finite("reference dl_B", self.dl_B))


@dataclass(frozen=True)
class Guess:
    """An initial guess: scalar unknowns and a shape s -> (theta, x, y, M)."""

    values: dict[str, float]
    shape: Callable[[np.ndarray], np.ndarray]


def arc_guess(channel: Channel) -> Guess:
    """The channel's reference state (the force-free arc through A and B, or the admissible
    reference rod where the clamps do not mirror each other) as a guess."""
    check_instance("channel", channel, Channel, "e.g. CircularChannel.from_degrees(150, 0.8)")
    m0 = channel.m0
    if not math.isfinite(m0):  # no closed form (Channel.force_free_reference): the reference rod's M at A
        m0 = float(channel.reference_shape(np.zeros(1))[3, 0])
    vals = {"M_A": m0, "Q_A": 0.0, "F_A": 0.0, "dl_A": 0.0, "dl_B": 0.0, "s_B": channel.s_b0}
    return Guess(vals, channel.reference_shape)


@dataclass
class StepResult:
    """One verified (or failed) equilibrium.

    Attributes
    ----------
    values : dict
        All unknowns by name: M_A, F_A, Q_A, R_C, T_C, R_D, T_D, theta_C, theta_D, s_C, s_D,
        s_B, P_B, Q_B, mu (friction ratio T/R at the wall), S (accumulated wall slip), dl_A,
        dl_B, dl, and internal slacks. Dimensionless (eq. 4-5); nan where not applicable.
    wall_mode, clamp_mode
        Rolling/sliding at the wall (None without contact) and stick/slip at B.
    shape : Shape
        The rod on a fine grid, from the independent re-integration.
    verification : Verification
        Residuals, friction-cone margins and wall clearances.
    """

    channel: Channel
    friction: Friction
    pattern: Pattern
    control: Control
    value: float
    wall_mode: WallMode | None
    clamp_mode: ClampMode
    reference: Reference
    values: dict[str, float]
    shape: Shape
    verification: Verification
    success: bool
    status: str
    message: str
    iterations: int
    solves: list[tuple[str, int, str]] = field(default_factory=list)
    discretisation: Discretisation = field(default_factory=Discretisation)
    _x: np.ndarray | None = field(default=None, repr=False)
    _lam_x: np.ndarray | None = field(default=None, repr=False)
    _lam_g: np.ndarray | None = field(default=None, repr=False)
    #: d(x)/d(input) along the branch at this solution (from the Newton system) and the fixed set it
    #: belongs to: the predictor of the next step on the same branch
    _tangent: np.ndarray | None = field(default=None, repr=False)
    _tangent_key: bytes | None = field(default=None, repr=False)
    #: whether _tangent was taken with the Jacobian at this solution (see NewtonResult)
    _tangent_exact: bool = field(default=True, repr=False)

    def __getitem__(self, key: str) -> float:
        return self.values[key]

    def _make_tangent_exact(self) -> bool:
        """Replace an approximate Newton tangent by the one with the Jacobian at this solution (one
        evaluation of the square system, no solve); False if there is no tangent."""
        if self._tangent is None or self._x is None:
            return False
        if self._tangent_exact:
            return True
        prob = get_problem(self.pattern, self.discretisation, self.channel)
        name = "F_A" if self.control is Control.FORCE else "dl_A"
        sq = prob.__dict__.get("_square", {}).get((self._tangent_key, name))
        if sq is None:
            return False
        p = _parameters(prob, self.channel, self.friction, self.reference, self.values.get("Q_B", 1.0))
        t = sq.tangent(self._x, p)
        if t is None:
            return False
        self._tangent, self._tangent_exact = t, True
        self.__dict__.pop("_slopes_cache", None)
        return True

    def predicted(self, du: float) -> tuple[dict[str, float], list[tuple[np.ndarray, np.ndarray]]] | None:
        """The branch's first-order prediction at input ``value + du``: (values, free-segment nodes
        as (s, states)) from x + du dx/du, without a solve (None without a Newton tangent).

        A screening of the event functions along the step (their slopes, a dip between the ends);
        never an equilibrium that is returned.
        """
        if self._tangent is None or self._x is None:
            return None
        prob = get_problem(self.pattern, self.discretisation, self.channel)
        x = self._x + du * self._tangent
        p = _parameters(prob, self.channel, self.friction, self.reference, self.values.get("Q_B", 1.0))
        v = prob.evaluate(x, p)
        v["dl"] = v["dl_A"] - v["dl_B"]
        if self.pattern.contact is Contact.POINT:
            v["mu"] = v["T_C"] / v["R_C"] if v["R_C"] != 0 else math.nan
        blocks = prob.unpack(x)
        spans = self.pattern.spans(v)
        N = self.discretisation.nodes
        nodes = [(np.linspace(a, b, N + 1), blocks[f"X{k + 1}"]) for k, (a, b) in enumerate(spans)]
        return v, nodes

    @property
    def label(self) -> str:
        """Human-readable pattern label, e.g. 'sliding point contact (slide+), outer wall; B stuck'."""
        return result_label(self.pattern, self.wall_mode, self.clamp_mode)

    def to_guess(self) -> Guess:
        return Guess(dict(self.values), self.shape)

    def solve_again(self, **overrides) -> StepResult:
        """:func:`solve_equilibrium` of this result's own problem (channel, friction, pattern,
        control, input value, references, friction modes and grid), with ``overrides`` for any of
        its keyword arguments (``guess``, ``discretisation``, ``options``, ...)."""
        kw = dict(
            pattern=self.pattern,
            control=self.control,
            value=self.value,
            reference=self.reference,
            wall_mode=self.wall_mode,
            clamp_mode=self.clamp_mode,
            discretisation=self.discretisation,
        )
        kw.update(overrides)
        return solve_equilibrium(self.channel, self.friction, **kw)

    def to_dict(self) -> dict:
        """A JSON-ready summary (no arrays but the shape)."""
        return {
            "pattern": self.pattern.contact.value,
            "wall": None if self.pattern.wall is None else self.pattern.wall.value,
            "wall_mode": None if self.wall_mode is None else self.wall_mode.value,
            "clamp_mode": self.clamp_mode.value,
            "control": self.control.value,
            "value": self.value,
            "label": self.label,
            "success": self.success,
            "status": self.status,
            "message": self.message,
            "iterations": self.iterations,
            "values": {k: (None if not math.isfinite(v) else v) for k, v in self.values.items()},
            "verification": self.verification.to_dict(),
        }


_CLAMP_LABEL = {
    ClampMode.STICK: "B stuck",
    ClampMode.SLIP_OUT: "B slipping out",
    ClampMode.SLIP_IN: "B slipping in",
}


def result_label(pattern: Pattern, wall_mode: WallMode | None, clamp_mode: ClampMode) -> str:
    """The label of an equilibrium of ``pattern`` in these friction modes (:attr:`StepResult.label`)."""
    return f"{pattern.describe(wall_mode)}; {_CLAMP_LABEL[clamp_mode]}"


class EquilibriumError(RuntimeError):
    """No verified equilibrium was found; ``.result`` holds the state the solver reached."""

    def __init__(self, message: str, result: StepResult) -> None:
        super().__init__(message)
        self.result = result


def _nodes_from_shape(
    prob: EquilibriumProblem, vals: dict[str, float], shape: Callable
) -> dict[str, np.ndarray]:
    N = prob.disc.nodes
    blocks: dict[str, np.ndarray] = {}
    for k, (a, b) in enumerate(prob.pattern.spans(vals)):
        blocks[f"X{k + 1}"] = np.asarray(shape(np.linspace(a, b, N + 1)))
        blocks[f"L{k + 1}"] = np.array([b - a])
    return blocks


def _seed_values(
    pattern: Pattern, channel: Channel, vals: dict[str, float], shape: Callable
) -> dict[str, float]:
    """Fill the unknowns a pattern needs but the guess may lack (e.g. after a transition)."""
    v = dict(vals)
    s_B = v.get("s_B", channel.s_b0)
    if not math.isfinite(v.get("s_B", math.nan)):
        v["s_B"] = s_B
    return pattern.seed(v, shape, channel)


def _primal_from_guess(prob: EquilibriumProblem, channel: Channel, guess: Guess) -> np.ndarray:
    v = _seed_values(prob.pattern, channel, guess.values, guess.shape)
    blocks: dict[str, np.ndarray | float] = {k: v[k] for k in ("M_A", "Q_A", "F_A", "dl_A") if k in v}
    blocks.update(_nodes_from_shape(prob, v, guess.shape))
    blocks.update(prob.pattern.guess_blocks(v, guess.shape, channel, prob.disc.nodes))
    return prob.pack(blocks)


def _bounds(
    prob: EquilibriumProblem,
    channel: Channel,
    friction: Friction,
    control: Control,
    value: float,
    wall_mode: WallMode | None,
    clamp_mode: ClampMode | None,
) -> tuple[np.ndarray, np.ndarray]:
    lbx = np.full(prob.nx, -_INF)
    ubx = np.full(prob.nx, _INF)
    ix = prob.index

    def fix(name: str, val: float = 0.0) -> None:
        lbx[ix(name)] = val
        ubx[ix(name)] = val

    def pos(name: str) -> None:
        lbx[ix(name)] = 0.0

    fix("F_A" if control is Control.FORCE else "dl_A", value)
    # Clamp B: complementarity pair (b+, c+), (b-, c-) (docs/model.md). Stuck (always in force
    # control): b+- = 0 and the slacks c+- are free, so that they can serve as event functions.
    if control is Control.FORCE or clamp_mode is ClampMode.STICK:
        fix("b_p"), fix("b_m")
    elif friction.mu_clamp == 0.0:
        # c+ + c- = 2 mu_B |Q_B| = 0: fixing c+ fixes c- too (fixing both is redundant)
        fix("c_p"), fix("b_m")
    elif clamp_mode is None:
        for k in ("b_p", "b_m", "c_p", "c_m"):
            pos(k)
    elif clamp_mode is ClampMode.SLIP_OUT:
        fix("c_p"), fix("b_m")
    else:
        fix("c_m"), fix("b_p")
    prob.pattern.fix_friction(fix, pos, friction, wall_mode, lbx, ubx, ix, channel)
    return lbx, ubx


def _detect(
    v: dict[str, float], pattern: Pattern, friction: Friction, control: Control
) -> tuple[WallMode | None, ClampMode]:
    """Active set of the relaxed solution: which member of each complementarity pair vanished."""
    wall_mode = pattern.detect_wall_mode(v, friction)
    clamp_mode = ClampMode.STICK
    if control is Control.DISPLACEMENT:
        if friction.mu_clamp == 0.0:
            clamp_mode = ClampMode.SLIP_OUT if v["b_p"] >= 0 else ClampMode.SLIP_IN
        elif v["b_p"] > v["c_p"]:
            clamp_mode = ClampMode.SLIP_OUT
        elif v["b_m"] > v["c_m"]:
            clamp_mode = ClampMode.SLIP_IN
    return wall_mode, clamp_mode


def _interruptible(solver, args: dict):
    """Call a CasADi solver so that Ctrl-C stops the program.

    CasADi polls for Ctrl-C during a solve and, when it sees one, consumes Python's pending
    KeyboardInterrupt and returns a failed solve (``NonIpopt_Exception_Thrown``). The stepper
    would take that for a hard step and retry, so a run could not be stopped at all. The SIGINT
    handler is wrapped for the duration of the call to notice the interrupt, which is raised
    again once the solver has returned. Inside :func:`~elastica_nlp.runtime.interrupt.deferred_interrupts`
    (every command line run) the interrupt is only noted and CasADi never sees it.
    """
    if threading.current_thread() is not threading.main_thread() or deferring():
        # signal handlers live in the main thread only; a deferred Ctrl-C is raised between steps
        return solver(**args)
    previous = signal.getsignal(signal.SIGINT)
    if not callable(previous):
        return solver(**args)  # SIGINT ignored or default: nothing of Python's to wrap
    seen: list[bool] = []

    def note(signum, frame):
        seen.append(True)
        previous(signum, frame)

    signal.signal(signal.SIGINT, note)
    try:
        sol = solver(**args)
    finally:
        signal.signal(signal.SIGINT, previous)
    if seen:
        raise KeyboardInterrupt
    return sol


def check_inputs(channel: object, friction: object) -> tuple[Channel, Friction]:
    """The channel and friction objects every entry point takes, type-checked."""
    check_instance("channel", channel, Channel, "e.g. CircularChannel.from_degrees(150, 0.8)")
    check_instance("friction", friction, Friction, "e.g. Friction(mu_wall=0.5, mu_clamp=1.0)")
    return channel, friction  # type: ignore[return-value]


def solve_equilibrium(
    channel: Channel,
    friction: Friction,
    *,
    pattern: Pattern,
    control: Control | str,
    value: float,
    reference: Reference | None = None,
    wall_mode: WallMode | str | None = None,
    clamp_mode: ClampMode | str | None = None,
    guess: StepResult | Guess | None = None,
    discretisation: Discretisation | None = None,
    options: SolverOptions | None = None,
    raise_on_failure: bool = True,
    fallback: bool = True,
) -> StepResult:
    """Solve for one quasi-static equilibrium of the constrained elastica.

    Parameters
    ----------
    channel, friction
        Geometry and Coulomb friction coefficients.
    pattern : Pattern
        Geometric contact pattern to solve for.
    control : {'force', 'displacement'}
        Force control fixes F_A = ``value`` (and B stuck); displacement control fixes the
        length fed in at A, Delta_l_A = ``value``, and lets B stick or slip.
    value : float
        F_A [EI/r_o^2] or Delta_l_A [r_o].
    reference : Reference, optional
        Previous step's slip and Delta_l_B for the rolling and sticking conditions.
    wall_mode, clamp_mode : optional
        Fix the friction state (rolling/sliding, stick/slip). ``None`` lets the
        complementarity NLP decide it.
    guess : StepResult or Guess, optional
        Previous solution (primal-dual warm start when it has the same pattern and
        discretisation) or any shape guess; default the mid-radius arc.
    raise_on_failure : bool
        Raise :class:`EquilibriumError` (default) when no verified equilibrium is found;
        with False the failed state is returned with ``success=False``.
    fallback : bool
        With the friction modes fixed, Ipopt solves when Newton fails (default); False returns the
        failed Newton state instead (a cheap first attempt, e.g. of a trial step).
    """
    t_call = time.perf_counter()
    channel, friction = check_inputs(channel, friction)
    check_instance("pattern", pattern, Pattern, "e.g. Pattern.free(), Pattern.point('outer')")
    control = check_enum("control", control, Control)
    value = check_finite(
        "F_A" if control is Control.FORCE else "dl_A",
        value,
        "EI/r_o^2" if control is Control.FORCE else "r_o",
    )
    reference = check_optional("reference", reference, Reference) or Reference()
    disc = check_optional("discretisation", discretisation, Discretisation) or Discretisation()
    opts = (
        check_optional("options", options, SolverOptions, "e.g. SolverOptions(tol=1e-10)") or SolverOptions()
    )
    wall_mode = None if wall_mode is None else check_enum("wall_mode", wall_mode, WallMode)
    clamp_mode = None if clamp_mode is None else check_enum("clamp_mode", clamp_mode, ClampMode)
    if guess is not None:
        check_instance("guess", guess, (StepResult, Guess))
    raise_on_failure = check_bool("raise_on_failure", raise_on_failure)
    if control is Control.FORCE:
        if clamp_mode not in (None, ClampMode.STICK):
            raise ValueError(f"force control needs clamp B stuck, got clamp_mode={clamp_mode.value!r}")
        clamp_mode = ClampMode.STICK
    if pattern.contact is Contact.NONE:
        wall_mode = None
    prob = get_problem(pattern, disc, channel)

    warm = (
        isinstance(guess, StepResult)
        and guess.pattern == pattern
        and guess.discretisation == disc
        and guess._x is not None
    )
    if warm:
        x0, lam_x0, lam_g0 = guess._x.copy(), guess._lam_x, guess._lam_g  # type: ignore[union-attr]
    else:
        g = guess.to_guess() if isinstance(guess, StepResult) else (guess or arc_guess(channel))
        x0, lam_x0, lam_g0 = _primal_from_guess(prob, channel, g), None, None
    gvals = guess.values if guess is not None else {}
    qb = gvals.get("Q_B", math.nan)
    if math.isfinite(qb) and abs(qb) > 1e-9:
        sgnQB = math.copysign(1.0, qb)
    else:
        # the free symmetric rod has Q_B = F_A tan|theta_B - chord| (docs/model.md, "Clamp B friction");
        # without that closed form (clamps that do not mirror each other) the sign of F_A
        threshold = channel.clamp_threshold
        f_a = value if control is Control.FORCE else gvals.get("F_A", 1.0)
        sgnQB = math.copysign(1.0, (f_a / threshold if math.isfinite(threshold) else f_a) or 1.0)

    pvals = {
        "mu_l": friction.mu_wall,
        "mu_B": friction.mu_clamp,
        "S_ref": reference.slip,
        "dlB_ref": reference.dl_B,
        "tau": opts.complementarity_relax,
        "sgnQB": sgnQB,
    }
    pvals.update(zip(channel.parameter_names, channel.parameters(), strict=True))
    p = np.array([pvals[k] for k in prob.parameter_names])
    i_tau = prob.parameter_names.index("tau")
    # fixed input value must be in the primal guess too
    x0[prob.index("F_A" if control is Control.FORCE else "dl_A")] = value

    solves: list[tuple[str, int, str]] = []

    def run(x0, lam_x0, lam_g0, wmode, cmode, tau, phase, max_iter=opts.max_iter):
        lbx, ubx = _bounds(prob, channel, friction, control, value, wmode, cmode)
        x0 = np.clip(x0, lbx, ubx)
        pp = p.copy()
        pp[i_tau] = tau
        use_warm = lam_x0 is not None
        solver = prob.solver(warm=use_warm, tol=opts.tol, max_iter=max_iter, print_level=opts.print_level)
        args = dict(x0=x0, p=pp, lbx=lbx, ubx=ubx, lbg=prob.lbg, ubg=prob.ubg)
        if use_warm:
            args.update(lam_x0=lam_x0, lam_g0=lam_g0)
        sol = _interruptible(solver, args)
        st = solver.stats()
        status = st.get("return_status", "unknown")
        solves.append((phase, int(st.get("iter_count", -1)), status))
        return sol, bool(st.get("success", False)), status, pp

    need_decide = (
        pattern.contact is not Contact.NONE and wall_mode is None and friction.mu_wall > 0
    ) or clamp_mode is None
    if need_decide:
        sol, ok, status, pp = run(x0, lam_x0, lam_g0, None, clamp_mode, opts.complementarity_relax, "decide")
        v = prob.evaluate(np.asarray(sol["x"]).ravel(), pp)
        wm, cm = _detect(v, pattern, friction, control)
        wall_mode = wall_mode if wall_mode is not None else wm
        clamp_mode = clamp_mode if clamp_mode is not None else cm
        x0 = np.asarray(sol["x"]).ravel()
        lam_x0, lam_g0 = np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel()
    elif pattern.contact is not Contact.NONE and wall_mode is None:
        wall_mode = WallMode.SLIDE_FWD  # mu_l = 0: frictionless, labelled by the slip direction below
    # the polish: active set fixed by bounds, complementarity constraints switched off (tau large).
    # With every mode fixed the equalities are a square system: Newton first, Ipopt as the fallback.
    newton = _newton(
        prob, channel, friction, control, value, wall_mode, clamp_mode, x0, p, i_tau, guess, opts
    )

    def finish(x, lam_x, lam_g, ok, status, pp, wmode):
        v = prob.evaluate(x, pp)
        v["dl"] = v["dl_A"] - v["dl_B"]
        cmode = clamp_mode
        if pattern.contact is not Contact.NONE and friction.mu_wall == 0.0:
            wmode = WallMode.SLIDE_FWD if v["d_p"] >= 0 else WallMode.SLIDE_BWD
        if cmode is not ClampMode.STICK and friction.mu_clamp == 0.0:
            # frictionless clamp: both slip modes are one problem (P_B = 0); label by the motion
            cmode = ClampMode.SLIP_OUT if v["b_p"] - v["b_m"] >= 0 else ClampMode.SLIP_IN
        if pattern.contact is Contact.POINT:
            v["mu"] = v["T_C"] / v["R_C"] if v["R_C"] != 0 else math.nan
        return _assemble(
            prob, channel, friction, control, value, wmode, cmode, reference, v, x, lam_x, lam_g, ok,
            status, solves, opts,
        )  # fmt: skip

    res = None
    if newton is not None:
        nres, key = newton
        solves.append(("newton", nres.iterations, "Newton_Converged" if nres.converged else "Newton_Failed"))
        if nres.converged:
            pp = p.copy()
            pp[i_tau] = 1e6
            # the square system's multipliers vanish (zero objective, nonsingular Jacobian)
            zeros = (np.zeros(prob.nx), np.zeros(prob.lbg.size))
            res = finish(nres.x, *zeros, True, "Newton_Converged", pp, wall_mode)
            if res.verification.accurate:
                res._tangent, res._tangent_key = nres.tangent, key
                res._tangent_exact = nres.tangent_exact
            else:
                # a root the independent verification does not confirm is not used: Ipopt decides
                solves[-1] = ("newton", nres.iterations, "Newton_Unverified")
                res = None
    if res is None and not fallback and newton is not None:
        res = finish(nres.x, np.zeros(prob.nx), np.zeros(prob.lbg.size), False, "Newton_Failed", p, wall_mode)
    if res is None:
        # after a failed Newton from a warm start there is rarely a root nearby: the fallback gets
        # fewer iterations (a converging warm Ipopt solve here takes 1-10; the stepper shortens the
        # step next), a cold start the full budget
        cap = (
            min(opts.max_iter, WARM_FALLBACK_ITER)
            if newton is not None and lam_x0 is not None
            else opts.max_iter
        )
        sol, ok, status, pp = run(x0, lam_x0, lam_g0, wall_mode, clamp_mode, 1e6, "polish", cap)
        lam = (np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel())
        res = finish(np.asarray(sol["x"]).ravel(), *lam, ok, status, pp, wall_mode)
    PROFILE["calls"] += 1
    PROFILE["seconds"] += time.perf_counter() - t_call
    for phase, iters, _ in solves:
        kind = "newton" if phase == "newton" else "ipopt"
        PROFILE[f"{kind}_solves"] += 1
        PROFILE[f"{kind}_iterations"] += max(iters, 0)
    if not res.success and raise_on_failure:
        raise EquilibriumError(
            f"no verified equilibrium for {pattern.label}, {control.value} control "
            f"at {value:g}: {res.message}",
            res,
        )
    return res


def _parameters(prob, channel, friction, reference, q_b: float, tau: float = 1e6) -> np.ndarray:
    """The NLP parameter vector of a solve (the polish's tau; sgnQB the sign of ``q_b``)."""
    pv = {
        "mu_l": friction.mu_wall,
        "mu_B": friction.mu_clamp,
        "S_ref": reference.slip,
        "dlB_ref": reference.dl_B,
        "tau": tau,
        "sgnQB": math.copysign(1.0, q_b) if math.isfinite(q_b) and q_b != 0 else 1.0,
    }
    pv.update(zip(channel.parameter_names, channel.parameters(), strict=True))
    return np.array([pv[k] for k in prob.parameter_names])


def _newton(prob, channel, friction, control, value, wall_mode, clamp_mode, x0, p, i_tau, guess, opts):
    """Newton on the square system of the fixed modes, from the branch predictor where the guess
    carries a tangent of the same system; (NewtonResult, system key) or None if not applicable."""
    if not opts.newton:
        return None
    lbx, ubx = _bounds(prob, channel, friction, control, value, wall_mode, clamp_mode)
    name = "F_A" if control is Control.FORCE else "dl_A"
    sq = square_system(prob, lbx, ubx, name)
    if sq is None:
        return None
    key = (lbx == ubx).tobytes()
    start = np.clip(x0, lbx, ubx)
    if (
        isinstance(guess, StepResult)
        and guess._tangent is not None
        and guess._tangent_key == key
        and guess.pattern == prob.pattern
        and guess.discretisation == prob.disc
    ):
        start = np.clip(guess._x + (value - guess.value) * guess._tangent, lbx, ubx)
    pp = p.copy()
    pp[i_tau] = 1e6
    return sq.solve(start, pp, lbx=lbx, ubx=ubx, tol=opts.tol), key


def _assemble(
    prob,
    channel,
    friction,
    control,
    value,
    wall_mode,
    clamp_mode,
    reference,
    v,
    x,
    lam_x,
    lam_g,
    ok,
    status,
    solves,
    opts,
) -> StepResult:
    """Verify a solution independently and wrap it in a :class:`StepResult`."""
    pattern, disc = prob.pattern, prob.disc
    nodes = {}
    blocks = prob.unpack(x)
    for k, (a, b) in enumerate(pattern.spans(v)):
        nodes[f"X{k + 1}"] = (np.linspace(a, b, disc.nodes + 1), blocks[f"X{k + 1}"])
    if ok:
        t_verify = time.perf_counter()
        ver, shape = verify(
            channel,
            friction,
            pattern,
            v,
            wall_mode=wall_mode,
            clamp_mode=clamp_mode,
            slip_ref=reference.slip,
            dl_B_ref=reference.dl_B,
            nodes=nodes,
            tol=opts.verify_tol,
        )
        PROFILE["verify_seconds"] += time.perf_counter() - t_verify
    else:
        # an unconverged iterate is no equilibrium: do not spend a (possibly very long)
        # re-integration of arbitrary values on it; the nodes serve as its shape
        ver = Verification(tol=opts.verify_tol, problems=[f"Ipopt did not converge: {status}"])
        s_all = np.concatenate([sn for sn, _ in nodes.values()])
        X_all = np.concatenate([X for _, X in nodes.values()], axis=1)
        shape = Shape(s_all, *X_all)
    success = ok and ver.ok
    msg = "verified equilibrium" if success else "; ".join(ver.problems + ver.violations)
    return StepResult(
        channel=channel,
        friction=friction,
        pattern=pattern,
        control=control,
        value=value,
        wall_mode=wall_mode,
        clamp_mode=clamp_mode,
        reference=reference,
        values=v,
        shape=shape,
        verification=ver,
        success=success,
        status=status,
        message=msg,
        iterations=sum(s[1] for s in solves),
        solves=solves,
        discretisation=disc,
        _x=x,
        _lam_x=lam_x,
        _lam_g=lam_g,
    )
