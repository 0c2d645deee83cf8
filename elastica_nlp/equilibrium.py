"""One quasi-static equilibrium step: :func:`solve_equilibrium` and :class:`StepResult`.

The deciding solve relaxes the complementarity of slip and friction (Scholtes, d*a <= tau)
and so lets Ipopt choose rolling or sliding at the wall and stick or slip at clamp B. The
active set it found is then fixed through variable bounds and the same NLP is re-solved
exactly (the "polish"), warm-started. Every returned step is verified independently
(:mod:`elastica_nlp.verify`); a step that fails is never returned as a success.
"""

from __future__ import annotations

import math
import signal
import threading
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ._validate import check_bool, check_enum, check_instance, check_optional
from .inputs import CircularChannel, Discretisation, Friction, SolverOptions, check_finite
from .nlp import PARAMETERS, EquilibriumProblem, get_problem
from .patterns import ClampMode, Contact, Control, Pattern, WallMode
from .verify import Shape, Verification, verify

__all__ = ["Reference", "Guess", "StepResult", "EquilibriumError", "solve_equilibrium", "arc_guess"]

_INF = math.inf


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

    def __post_init__(self) -> None:
        object.__setattr__(self, "slip", check_finite("reference slip", self.slip))
        object.__setattr__(self, "dl_B", check_finite("reference dl_B", self.dl_B))


@dataclass(frozen=True)
class Guess:
    """An initial guess: scalar unknowns and a shape s -> (theta, x, y, M)."""

    values: dict[str, float]
    shape: Callable[[np.ndarray], np.ndarray]


def arc_guess(channel: CircularChannel) -> Guess:
    """The initial mid-radius arc (zero force) as a guess."""
    r0 = 0.5 * (1 + channel.eta)
    ox, oy = channel.centre

    def shape(s: np.ndarray) -> np.ndarray:
        th = channel.psi / 2 - np.asarray(s) / r0
        return np.stack([th, ox - r0 * np.sin(th), oy + r0 * np.cos(th), np.full_like(th, -1 / r0)])

    vals = {"M_A": -1 / r0, "Q_A": 0.0, "F_A": 0.0, "dl_A": 0.0, "dl_B": 0.0, "s_B": channel.s_b0}
    return Guess(vals, shape)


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

    channel: CircularChannel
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

    def __getitem__(self, key: str) -> float:
        return self.values[key]

    @property
    def label(self) -> str:
        """Human-readable pattern label, e.g. 'sliding point contact (slide+), outer wall; B stuck'."""
        if self.pattern.contact is Contact.NONE:
            wall = "free"
        else:
            kind = "rolling" if self.wall_mode is WallMode.ROLL else "sliding"
            extra = "" if self.wall_mode is WallMode.ROLL else f" ({self.wall_mode.value})"  # type: ignore[union-attr]
            wall = f"{kind} {self.pattern.contact.value} contact{extra}, {self.pattern.wall.value} wall"  # type: ignore[union-attr]
        clamp = {
            ClampMode.STICK: "B stuck",
            ClampMode.SLIP_OUT: "B slipping out",
            ClampMode.SLIP_IN: "B slipping in",
        }
        return f"{wall}; {clamp[self.clamp_mode]}"

    def to_guess(self) -> Guess:
        return Guess(dict(self.values), self.shape)

    def to_state_dict(self) -> dict:
        """Everything needed to rebuild this result exactly, and what it belongs to (JSON-ready;
        floats round-trip). Format and fields: :mod:`elastica_nlp.state`."""
        from .state import result_to_state

        return result_to_state(self)

    @classmethod
    def from_state_dict(
        cls,
        d: dict,
        channel: CircularChannel,
        friction: Friction,
        options: SolverOptions | None = None,
        *,
        control: Control | None = None,
    ) -> StepResult:
        """Inverse of :meth:`to_state_dict`: checks that the state belongs to ``channel`` and
        ``friction`` (and ``control`` if given), that it is complete and finite, and verifies the
        equilibrium again; raises ``ValueError`` naming what is wrong (:mod:`elastica_nlp.state`)."""
        from .state import result_from_state

        channel, friction = check_inputs(channel, friction)
        return result_from_state(d, channel, friction, options, control=control)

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


class EquilibriumError(RuntimeError):
    """No verified equilibrium was found; ``.result`` holds the state the solver reached."""

    def __init__(self, message: str, result: StepResult) -> None:
        super().__init__(message)
        self.result = result


def _nodes_from_shape(
    prob: EquilibriumProblem, vals: dict[str, float], shape: Callable
) -> dict[str, np.ndarray]:
    N = prob.disc.nodes
    pat = prob.pattern
    s_B = vals["s_B"]
    blocks: dict[str, np.ndarray] = {}
    if pat.contact is Contact.NONE:
        spans = [(0.0, s_B)]
    elif pat.contact is Contact.POINT:
        spans = [(0.0, vals["s_C"]), (vals["s_C"], s_B)]
    else:
        spans = [(0.0, vals["s_C"]), (vals["s_D"], s_B)]
    for k, (a, b) in enumerate(spans):
        blocks[f"X{k + 1}"] = np.asarray(shape(np.linspace(a, b, N + 1)))
        blocks[f"L{k + 1}"] = np.array([b - a])
    return blocks


def _seed_values(
    pattern: Pattern, channel: CircularChannel, vals: dict[str, float], shape: Callable
) -> dict[str, float]:
    """Fill the contact unknowns a pattern needs but the guess may lack (e.g. after a transition)."""
    v = dict(vals)
    s_B = v.get("s_B", channel.s_b0)
    if not math.isfinite(v.get("s_B", math.nan)):
        v["s_B"] = s_B
    if pattern.contact is Contact.NONE:
        return v
    rho = channel.radius(pattern.wall)  # type: ignore[arg-type]
    ox, oy = channel.centre
    if not math.isfinite(v.get("s_C", math.nan)):
        # closest approach to the wall along the guessed shape
        s = np.linspace(0.0, s_B, 401)
        st = np.asarray(shape(s))
        d = np.hypot(st[1] - ox, st[2] - oy)
        k = int(np.argmax(d)) if rho == 1.0 else int(np.argmin(d))
        v["s_C"] = float(s[k])
    thC = float(np.asarray(shape(np.array([v["s_C"]])))[0, 0])
    if not math.isfinite(v.get("theta_C", math.nan)):
        v["theta_C"] = thC
    for k in ("R_C", "T_C", "R_D", "mu"):
        if not math.isfinite(v.get(k, math.nan)):
            v[k] = 0.0
    if pattern.contact is Contact.LINE:
        if not math.isfinite(v.get("theta_D", math.nan)) or v["theta_D"] >= v["theta_C"]:
            v["theta_D"] = v["theta_C"] - 1e-3 / rho
            v["s_C"] = v["s_C"] - 0.5e-3
        v["s_D"] = v["s_C"] + rho * (v["theta_C"] - v["theta_D"])
        if abs(v["R_D"]) < 1e-12 and math.isfinite(vals.get("R_C", math.nan)):
            v["R_D"] = 0.5 * vals["R_C"]
    return v


def _primal_from_guess(prob: EquilibriumProblem, channel: CircularChannel, guess: Guess) -> np.ndarray:
    v = _seed_values(prob.pattern, channel, guess.values, guess.shape)
    blocks: dict[str, np.ndarray | float] = {k: v[k] for k in ("M_A", "Q_A", "F_A", "dl_A") if k in v}
    blocks.update(_nodes_from_shape(prob, v, guess.shape))
    if prob.pattern.contact is Contact.POINT:
        blocks.update(R_C=v["R_C"], T_C=v["T_C"])
    elif prob.pattern.contact is Contact.LINE:
        blocks.update(dtheta_CD=v["theta_C"] - v["theta_D"], R_D=v["R_D"], mu=v["mu"])
    return prob.pack(blocks)


def _bounds(
    prob: EquilibriumProblem,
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
    if prob.pattern.contact is not Contact.NONE:
        if friction.mu_wall == 0.0:
            fix("a_p"), fix("d_m")  # a+ + a- = 2 mu_l R = 0: a- follows
        elif wall_mode is None:
            for k in ("d_p", "d_m", "a_p", "a_m"):
                pos(k)
        elif wall_mode is WallMode.ROLL:
            fix("d_p"), fix("d_m")
        elif wall_mode is WallMode.SLIDE_FWD:
            fix("a_p"), fix("d_m")
        else:
            fix("a_m"), fix("d_p")
    return lbx, ubx


def _detect(
    v: dict[str, float], pattern: Pattern, friction: Friction, control: Control
) -> tuple[WallMode | None, ClampMode]:
    """Active set of the relaxed solution: which member of each complementarity pair vanished."""
    wall_mode = None
    if pattern.contact is not Contact.NONE:
        if friction.mu_wall == 0.0:
            wall_mode = WallMode.SLIDE_FWD if v["d_p"] >= 0 else WallMode.SLIDE_BWD
        elif v["d_p"] > v["a_p"]:
            wall_mode = WallMode.SLIDE_FWD
        elif v["d_m"] > v["a_m"]:
            wall_mode = WallMode.SLIDE_BWD
        else:
            wall_mode = WallMode.ROLL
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
    again once the solver has returned.
    """
    if threading.current_thread() is not threading.main_thread():
        return solver(**args)  # signal handlers live in the main thread only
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


def check_inputs(channel: object, friction: object) -> tuple[CircularChannel, Friction]:
    """The channel and friction objects every entry point takes, type-checked."""
    check_instance("channel", channel, CircularChannel, "e.g. CircularChannel.from_degrees(150, 0.8)")
    check_instance("friction", friction, Friction, "e.g. Friction(mu_wall=0.5, mu_clamp=1.0)")
    return channel, friction  # type: ignore[return-value]


def solve_equilibrium(
    channel: CircularChannel,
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
    """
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
    prob = get_problem(pattern, disc)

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
        sgnQB = math.copysign(
            1.0,
            (value if control is Control.FORCE else gvals.get("F_A", 1.0)) * math.tan(channel.psi / 2) or 1.0,
        )

    pvals = {
        "psi": channel.psi,
        "eta": channel.eta,
        "mu_l": friction.mu_wall,
        "mu_B": friction.mu_clamp,
        "S_ref": reference.slip,
        "dlB_ref": reference.dl_B,
        "tau": opts.complementarity_relax,
        "sgnQB": sgnQB,
    }
    p = np.array([pvals[k] for k in PARAMETERS])
    # fixed input value must be in the primal guess too
    x0[prob.index("F_A" if control is Control.FORCE else "dl_A")] = value

    solves: list[tuple[str, int, str]] = []

    def run(x0, lam_x0, lam_g0, wmode, cmode, tau, phase):
        lbx, ubx = _bounds(prob, friction, control, value, wmode, cmode)
        x0 = np.clip(x0, lbx, ubx)
        pp = p.copy()
        pp[PARAMETERS.index("tau")] = tau
        use_warm = lam_x0 is not None
        solver = prob.solver(
            warm=use_warm, tol=opts.tol, max_iter=opts.max_iter, print_level=opts.print_level
        )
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
    # the polish: active set fixed by bounds, complementarity constraints switched off (tau large)
    sol, ok, status, pp = run(x0, lam_x0, lam_g0, wall_mode, clamp_mode, 1e6, "polish")
    x = np.asarray(sol["x"]).ravel()
    v = prob.evaluate(x, pp)
    v["dl"] = v["dl_A"] - v["dl_B"]
    if pattern.contact is not Contact.NONE and friction.mu_wall == 0.0:
        wall_mode = WallMode.SLIDE_FWD if v["d_p"] >= 0 else WallMode.SLIDE_BWD
    if clamp_mode is not ClampMode.STICK and friction.mu_clamp == 0.0:
        # frictionless clamp: both slip modes are one problem (P_B = 0); label by the motion
        clamp_mode = ClampMode.SLIP_OUT if v["b_p"] - v["b_m"] >= 0 else ClampMode.SLIP_IN
    if pattern.contact is not Contact.NONE and pattern.contact is Contact.POINT:
        v["mu"] = v["T_C"] / v["R_C"] if v["R_C"] != 0 else math.nan

    res = _assemble(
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
        np.asarray(sol["lam_x"]).ravel(),
        np.asarray(sol["lam_g"]).ravel(),
        ok,
        status,
        solves,
        opts,
    )
    if not res.success and raise_on_failure:
        raise EquilibriumError(
            f"no verified equilibrium for {pattern.label}, {control.value} control "
            f"at {value:g}: {res.message}",
            res,
        )
    return res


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
    if pattern.contact is Contact.NONE:
        spans = [(0.0, v["s_B"])]
    elif pattern.contact is Contact.POINT:
        spans = [(0.0, v["s_C"]), (v["s_C"], v["s_B"])]
    else:
        spans = [(0.0, v["s_C"]), (v["s_D"], v["s_B"])]
    for k, (a, b) in enumerate(spans):
        nodes[f"X{k + 1}"] = (np.linspace(a, b, disc.nodes + 1), blocks[f"X{k + 1}"])
    if ok:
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
