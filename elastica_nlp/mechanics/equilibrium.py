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
from .builder import region_suffix
from .newton import square_system
from .nlp import EquilibriumProblem, get_problem
from .patterns import ClampMode, Control, Pattern, WallMode
from .verify import Shape, Verification, verify

__all__ = [
    "Reference",
    "Guess",
    "StepResult",
    "EquilibriumError",
    "solve_equilibrium",
    "arc_guess",
    "parameter_vector",
    "clamp_sign",
    "Profile",
    "PROFILE",
]


class Profile(collections.Counter):
    """Diagnostics for benchmarks, in memory only (never in result files): over the
    :func:`solve_equilibrium` calls it is given to, "calls", "seconds" (the whole call),
    "verify_seconds" (the independent verification), "newton_solves"/"newton_iterations" and
    "ipopt_solves"/"ipopt_iterations". ``clear()`` starts a new count."""

    def record(self, seconds: float, solves: list[tuple[str, int, str]]) -> None:
        """Count one call of ``seconds`` with its solver phases ``solves``."""
        self["calls"] += 1
        self["seconds"] += seconds
        for phase, iters, _ in solves:
            kind = "newton" if phase == "newton" else "ipopt"
            self[f"{kind}_solves"] += 1
            self[f"{kind}_iterations"] += max(iters, 0)


#: The process's default :class:`Profile` (every call of :func:`solve_equilibrium` not given its own).
PROFILE = Profile()

_INF = math.inf
#: Ipopt iterations of the fallback after a failed Newton solve from a primal-dual warm start
WARM_FALLBACK_ITER = 30


@dataclass(frozen=True)
class Reference:
    """Values of the previous step that path-dependent conditions refer to.

    Parameters
    ----------
    slip : float, optional
        Accumulated forward slip S_(b) = Delta_l_A - s_C + w(u_C) at the first wall contact [-]
        (rolling keeps S equal to it; docs/model.md, corrected eq. 18). Default ``slips[0]``, or 0.
    dl_B : float
        Delta_l_B at the previous step [-] (B stuck keeps it).
    slips : tuple of float, optional
        The rolling reference of every contact region, in order along the rod (``slip`` the
        first); default ``(slip,)``. A region without an entry has the reference 0.
    """

    slip: float | None = None
    dl_B: float = 0.0
    slips: tuple[float, ...] = ()

    @classmethod
    def handed_on(cls, r: StepResult) -> Reference:
        """The references the next step on ``r``'s branch starts from: the slip S of every region
        (0 without a wall contact) and its Delta_l_B."""
        slips = tuple(_finite_or_zero(r.values.get(f"S{region_suffix(k)}", math.nan))
                      for k in range(max(1, len(r.pattern.regions))))  # fmt: skip
        return cls(slip=slips[0], dl_B=r.values["dl_B"], slips=slips)

    def __post_init__(self) -> None:
        slips = self.slips
        if isinstance(slips, (str, bytes)) or not isinstance(slips, (tuple, list)):
            raise TypeError(f"reference slips must be a tuple of numbers [-], got {slips!r:.80}")
        slips = tuple(check_finite(f"reference slips[{k}]", v) for k, v in enumerate(slips))
        if self.slip is None:
            slip = slips[0] if slips else 0.0
        else:
            slip = check_finite("reference slip", self.slip)
        if not slips:
            slips = (slip,)
        elif slips[0] != slip:
            raise ValueError(f"reference slip {slip!r} differs from slips[0] = {slips[0]!r} [-]")
        object.__setattr__(self, "slip", slip)
        object.__setattr__(self, "slips", slips)
        object.__setattr__(self, "dl_B", check_finite("reference dl_B", self.dl_B))

    def slip_of(self, k: int) -> float:
        """The rolling reference of region ``k`` (0 where none was given)."""
        return self.slips[k] if k < len(self.slips) else 0.0


def _finite_or_zero(v: float) -> float:
    return v if math.isfinite(v) else 0.0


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
        Rolling/sliding at the first wall contact (None without contact) and stick/slip at B.
    wall_modes : tuple of WallMode
        Rolling/sliding at every contact region, in order along the rod (``wall_mode`` the first).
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
    wall_modes: tuple[WallMode, ...] = ()

    def __post_init__(self) -> None:
        if not self.wall_modes and self.pattern.regions:
            self.wall_modes = (self.wall_mode,) * len(self.pattern.regions)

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
        p = self._parameters(prob)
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
        v = prob.evaluate(x, self._parameters(prob))
        v["dl"] = v["dl_A"] - v["dl_B"]
        self.pattern.finish_values(v)
        blocks = prob.unpack(x)
        spans = self.pattern.spans(v)
        N = self.discretisation.nodes
        nodes = [(np.linspace(a, b, N + 1), blocks[f"X{k + 1}"]) for k, (a, b) in enumerate(spans)]
        return v, nodes

    def _parameters(self, prob: EquilibriumProblem) -> np.ndarray:
        """The NLP parameters at this result (the polish's tau, sgnQB the sign of its Q_B)."""
        sgn = clamp_sign(self.values.get("Q_B", 1.0), 1.0)
        return parameter_vector(prob, self.channel, self.friction, self.reference, sgn_q_b=sgn)

    @property
    def label(self) -> str:
        """Human-readable pattern label, e.g. 'sliding point contact (slide+), outer wall; B stuck'."""
        return result_label(self.pattern, self.wall_modes or self.wall_mode, self.clamp_mode)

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
        if len(self.pattern.regions) > 1:
            kw["wall_modes"] = self.wall_modes
        kw.update(overrides)
        if "wall_mode" in overrides and "wall_modes" not in overrides:
            kw.pop("wall_modes", None)
        return solve_equilibrium(self.channel, self.friction, **kw)

    def to_dict(self) -> dict:
        """A JSON-ready summary (no arrays but the shape); a sequence of two or more regions adds
        its ``regions`` and ``wall_modes``."""
        d = {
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
        if len(self.pattern.regions) > 1:
            d["regions"] = [r.to_dict() for r in self.pattern.regions]
            d["wall_modes"] = [m.value for m in self.wall_modes]
        return d


_CLAMP_LABEL = {
    ClampMode.STICK: "B stuck",
    ClampMode.SLIP_OUT: "B slipping out",
    ClampMode.SLIP_IN: "B slipping in",
}


def result_label(pattern: Pattern, wall_mode, clamp_mode: ClampMode) -> str:
    """The label of an equilibrium of ``pattern`` in these friction modes (:attr:`StepResult.label`;
    ``wall_mode`` one mode, or a tuple of one per region)."""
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
    wall_mode,
    clamp_mode: ClampMode | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Variable bounds: the input fixed, and the friction modes (``wall_mode`` one mode, or a tuple
    of one per region; None: decided by the relaxed complementarity) as fixed slacks."""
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
) -> tuple[tuple[WallMode, ...], ClampMode]:
    """Active set of the relaxed solution: which member of each complementarity pair vanished, at
    every region and at clamp B."""
    wall_modes = pattern.detect_wall_modes(v, friction)
    clamp_mode = ClampMode.STICK
    if control is Control.DISPLACEMENT:
        if friction.mu_clamp == 0.0:
            clamp_mode = ClampMode.SLIP_OUT if v["b_p"] >= 0 else ClampMode.SLIP_IN
        elif v["b_p"] > v["c_p"]:
            clamp_mode = ClampMode.SLIP_OUT
        elif v["b_m"] > v["c_m"]:
            clamp_mode = ClampMode.SLIP_IN
    return wall_modes, clamp_mode


def clamp_sign(q_b: float, fallback: float) -> float:
    """sgnQB, the sign of Q_B in the clamp's friction law mu_B |Q_B| = mu_B sgnQB Q_B (an NLP
    parameter, docs/model.md, "Coulomb friction as complementarity"): the sign of ``q_b`` where it
    is finite and above 1e-9 in size, else ``fallback``."""
    if math.isfinite(q_b) and abs(q_b) > 1e-9:
        return math.copysign(1.0, q_b)
    return fallback


def parameter_vector(
    prob: EquilibriumProblem,
    channel: Channel,
    friction: Friction,
    reference: Reference,
    *,
    sgn_q_b: float,
    tau: float = 1e6,
) -> np.ndarray:
    """The NLP parameter vector of ``prob`` (the one place it is built): the channel's parameters,
    the friction coefficients, every region's rolling reference, Delta_l_B's, the complementarity
    relaxation ``tau`` (1e6: switched off, the polish) and sgnQB (:func:`clamp_sign`)."""
    pv = {
        "mu_l": friction.mu_wall,
        "mu_B": friction.mu_clamp,
        "dlB_ref": reference.dl_B,
        "tau": tau,
        "sgnQB": sgn_q_b,
    }
    for k in range(max(1, len(prob.pattern.regions))):
        pv[f"S_ref{region_suffix(k)}"] = reference.slip_of(k)
    pv.update(zip(channel.parameter_names, channel.parameters(), strict=True))
    return np.array([pv[k] for k in prob.parameter_names])


def _parameters(prob, channel, friction, reference, q_b: float, tau: float = 1e6) -> np.ndarray:
    """The NLP parameter vector at a result whose Q_B is ``q_b`` (sgnQB its sign, else 1)."""
    return parameter_vector(prob, channel, friction, reference, sgn_q_b=clamp_sign(q_b, 1.0), tau=tau)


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
    wall_modes: tuple | None = None,
    profile: Profile | None = None,
) -> StepResult:
    """Solve for one quasi-static equilibrium of the constrained elastica.

    Parameters
    ----------
    channel, friction
        Geometry and Coulomb friction coefficients.
    pattern : Pattern
        Contact pattern to solve for (the sequence of contact regions).
    control : {'force', 'displacement'}
        Force control fixes F_A = ``value`` (and B stuck); displacement control fixes the
        length fed in at A, Delta_l_A = ``value``, and lets B stick or slip.
    value : float
        F_A [EI/r_o^2] or Delta_l_A [r_o].
    reference : Reference, optional
        Previous step's slips (one per region) and Delta_l_B for the rolling and sticking conditions.
    wall_mode, clamp_mode : optional
        Fix the friction state (rolling/sliding of the first region, stick/slip). ``None`` lets the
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
    wall_modes : tuple, optional
        The friction state of every region (entries None are decided), in place of ``wall_mode``.
    profile : Profile, optional
        Where the call's diagnostics are counted (default :data:`PROFILE`).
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
    if len(pattern.regions) > 1 and len(reference.slips) != len(pattern.regions):
        # one rolling reference per region (0 where none was given), as the result records it
        slips = tuple(reference.slip_of(k) for k in range(len(pattern.regions)))
        reference = Reference(slips=slips, dl_B=reference.dl_B)
    disc = check_optional("discretisation", discretisation, Discretisation) or Discretisation()
    opts = (
        check_optional("options", options, SolverOptions, "e.g. SolverOptions(tol=1e-10)") or SolverOptions()
    )
    modes = _check_modes(pattern, wall_mode, wall_modes)
    clamp_mode = None if clamp_mode is None else check_enum("clamp_mode", clamp_mode, ClampMode)
    if guess is not None:
        check_instance("guess", guess, (StepResult, Guess))
    raise_on_failure = check_bool("raise_on_failure", raise_on_failure)
    profile = check_optional("profile", profile, Profile) or PROFILE
    if control is Control.FORCE:
        if clamp_mode not in (None, ClampMode.STICK):
            raise ValueError(f"force control needs clamp B stuck, got clamp_mode={clamp_mode.value!r}")
        clamp_mode = ClampMode.STICK
    run = _Solve(
        get_problem(pattern, disc, channel), channel, friction, control, value, reference, opts, guess
    )
    res = run.solve(modes, clamp_mode, fallback)
    profile.record(time.perf_counter() - t_call, run.solves)
    profile["verify_seconds"] += run.verify_seconds
    if not res.success and raise_on_failure:
        raise EquilibriumError(
            f"no verified equilibrium for {pattern.label}, {control.value} control "
            f"at {value:g}: {res.message}",
            res,
        )
    return res


def _check_modes(pattern: Pattern, wall_mode, wall_modes) -> tuple[WallMode | None, ...]:
    """The friction mode of every region (None: to be decided) from ``wall_mode`` (the first
    region's) and ``wall_modes`` (all)."""
    first = None if wall_mode is None else check_enum("wall_mode", wall_mode, WallMode)
    n = len(pattern.regions)
    if wall_modes is None:
        return tuple([first] + [None] * (n - 1)) if n else ()
    if isinstance(wall_modes, (str, bytes)) or not isinstance(wall_modes, (tuple, list)):
        raise TypeError(f"wall_modes must be a tuple of one mode (or None) per region, got {wall_modes!r}")
    if len(wall_modes) != n:
        raise ValueError(f"wall_modes has {len(wall_modes)} entries, the pattern {n} contact region(s)")
    modes = tuple(
        None if m is None else check_enum(f"wall_modes[{k}]", m, WallMode) for k, m in enumerate(wall_modes)
    )
    if first is not None and modes and modes[0] is not first:
        raise ValueError(f"wall_mode {first.value!r} differs from wall_modes[0] = {modes[0]!r}")
    return modes


def _initial_sign(guess, control: Control, value: float, channel: Channel) -> float:
    """sgnQB of a solve: the guess's Q_B, else the free symmetric rod's, Q_B = F_A tan|theta_B -
    chord| (docs/model.md, "Clamp B friction"); without that closed form (clamps that do not mirror
    each other: the threshold is NaN) the sign of F_A."""
    gvals = guess.values if guess is not None else {}
    f_a = value if control is Control.FORCE else gvals.get("F_A", 1.0)
    threshold = channel.clamp_threshold
    ratio = f_a / threshold if math.isfinite(threshold) else f_a
    return clamp_sign(gvals.get("Q_B", math.nan), math.copysign(1.0, ratio or 1.0))


class _Solve:
    """One call of :func:`solve_equilibrium`: the deciding solve, the polish (Newton, Ipopt as the
    fallback) and the verified result, with the record of the solver phases."""

    def __init__(self, prob, channel, friction, control, value, reference, opts, guess) -> None:
        self.prob, self.channel, self.friction = prob, channel, friction
        self.control, self.value, self.reference, self.opts, self.guess = (
            control,
            value,
            reference,
            opts,
            guess,
        )
        self.solves: list[tuple[str, int, str]] = []
        self.verify_seconds = 0.0
        self.p = parameter_vector(
            prob, channel, friction, reference, sgn_q_b=_initial_sign(guess, control, value, channel),
            tau=opts.complementarity_relax,
        )  # fmt: skip
        self.i_tau = prob.parameter_names.index("tau")
        warm = (
            isinstance(guess, StepResult)
            and guess.pattern == prob.pattern
            and guess.discretisation == prob.disc
            and guess._x is not None
        )
        if warm:
            self.x0, self.lam_x0, self.lam_g0 = guess._x.copy(), guess._lam_x, guess._lam_g  # type: ignore[union-attr]
        else:
            g = guess.to_guess() if isinstance(guess, StepResult) else (guess or arc_guess(channel))
            self.x0, self.lam_x0, self.lam_g0 = _primal_from_guess(prob, channel, g), None, None
        # fixed input value must be in the primal guess too
        self.x0[prob.index("F_A" if control is Control.FORCE else "dl_A")] = value

    def _p(self, tau: float) -> np.ndarray:
        pp = self.p.copy()
        pp[self.i_tau] = tau
        return pp

    def run(self, x0, lam_x0, lam_g0, wmodes, cmode, tau, phase, max_iter=None):
        """One Ipopt solve; (solution, success, status, parameters)."""
        prob, opts = self.prob, self.opts
        lbx, ubx = _bounds(prob, self.channel, self.friction, self.control, self.value, wmodes, cmode)
        x0 = np.clip(x0, lbx, ubx)
        pp = self._p(tau)
        use_warm = lam_x0 is not None
        solver = prob.solver(
            warm=use_warm, tol=opts.tol, max_iter=max_iter or opts.max_iter, print_level=opts.print_level
        )
        args = dict(x0=x0, p=pp, lbx=lbx, ubx=ubx, lbg=prob.lbg, ubg=prob.ubg)
        if use_warm:
            args.update(lam_x0=lam_x0, lam_g0=lam_g0)
        sol = _interruptible(solver, args)
        st = solver.stats()
        status = st.get("return_status", "unknown")
        self.solves.append((phase, int(st.get("iter_count", -1)), status))
        return sol, bool(st.get("success", False)), status, pp

    def decide(self, modes, clamp_mode):
        """The friction modes left open, from the relaxed complementarity (frictionless walls: sliding,
        labelled by the slip direction afterwards)."""
        open_wall = any(m is None for m in modes)
        if (open_wall and self.friction.mu_wall > 0) or clamp_mode is None:
            tau = self.opts.complementarity_relax
            sol, _, _, pp = self.run(self.x0, self.lam_x0, self.lam_g0, modes, clamp_mode, tau, "decide")
            x = np.asarray(sol["x"]).ravel()
            wm, cm = _detect(self.prob.evaluate(x, pp), self.prob.pattern, self.friction, self.control)
            modes = tuple(m if m is not None else d for m, d in zip(modes, wm, strict=True))
            clamp_mode = clamp_mode if clamp_mode is not None else cm
            self.x0 = x
            self.lam_x0, self.lam_g0 = np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel()
        elif open_wall:
            modes = tuple(WallMode.SLIDE_FWD if m is None else m for m in modes)
        return modes, clamp_mode

    def finish(self, x, lam_x, lam_g, ok, status, pp, modes, clamp_mode) -> StepResult:
        prob, friction = self.prob, self.friction
        v = prob.evaluate(x, pp)
        v["dl"] = v["dl_A"] - v["dl_B"]
        if friction.mu_wall == 0.0 and modes:
            # frictionless: both slip directions are one problem; label each region by its slip
            modes = prob.pattern.detect_wall_modes(v, friction)
        if clamp_mode is not ClampMode.STICK and friction.mu_clamp == 0.0:
            # frictionless clamp: both slip modes are one problem (P_B = 0); label by the motion
            clamp_mode = ClampMode.SLIP_OUT if v["b_p"] - v["b_m"] >= 0 else ClampMode.SLIP_IN
        prob.pattern.finish_values(v)
        t0 = time.perf_counter()
        res = _assemble(
            prob, self.channel, friction, self.control, self.value, modes, clamp_mode, self.reference, v, x,
            lam_x, lam_g, ok, status, self.solves, self.opts,
        )  # fmt: skip
        self.verify_seconds += time.perf_counter() - t0 if ok else 0.0
        return res

    def solve(self, modes, clamp_mode, fallback: bool) -> StepResult:
        modes, clamp_mode = self.decide(modes, clamp_mode)
        # the polish: active set fixed by bounds, complementarity constraints switched off (tau large).
        # With every mode fixed the equalities are a square system: Newton first, Ipopt as the fallback.
        newton = _newton(
            self.prob, self.channel, self.friction, self.control, self.value, modes, clamp_mode, self.x0,
            self.p, self.i_tau, self.guess, self.opts,
        )  # fmt: skip
        zeros = (np.zeros(self.prob.nx), np.zeros(self.prob.lbg.size))
        res = None
        if newton is not None:
            nres, key = newton
            self.solves.append(
                ("newton", nres.iterations, "Newton_Converged" if nres.converged else "Newton_Failed")
            )
            if nres.converged:
                # the square system's multipliers vanish (zero objective, nonsingular Jacobian)
                res = self.finish(nres.x, *zeros, True, "Newton_Converged", self._p(1e6), modes, clamp_mode)
                if res.verification.accurate:
                    res._tangent, res._tangent_key = nres.tangent, key
                    res._tangent_exact = nres.tangent_exact
                else:
                    # a root the independent verification does not confirm is not used: Ipopt decides
                    self.solves[-1] = ("newton", nres.iterations, "Newton_Unverified")
                    res = None
            if res is None and not fallback:
                return self.finish(nres.x, *zeros, False, "Newton_Failed", self.p, modes, clamp_mode)
        if res is None:
            # after a failed Newton from a warm start there is rarely a root nearby: the fallback gets
            # fewer iterations (a converging warm Ipopt solve here takes 1-10; the stepper shortens the
            # step next), a cold start the full budget
            opts = self.opts
            warm_after_newton = newton is not None and self.lam_x0 is not None
            cap = min(opts.max_iter, WARM_FALLBACK_ITER) if warm_after_newton else opts.max_iter
            sol, ok, status, pp = self.run(
                self.x0, self.lam_x0, self.lam_g0, modes, clamp_mode, 1e6, "polish", cap
            )
            lam = (np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel())
            res = self.finish(np.asarray(sol["x"]).ravel(), *lam, ok, status, pp, modes, clamp_mode)
        return res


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
    """Verify a solution independently and wrap it in a :class:`StepResult` (``wall_mode`` one mode,
    or a tuple of one per region)."""
    pattern, disc = prob.pattern, prob.disc
    modes = wall_mode if isinstance(wall_mode, tuple) else (wall_mode,) * len(pattern.regions)
    nodes = {}
    blocks = prob.unpack(x)
    for k, (a, b) in enumerate(pattern.spans(v)):
        nodes[f"X{k + 1}"] = (np.linspace(a, b, disc.nodes + 1), blocks[f"X{k + 1}"])
    if ok:
        ver, shape = verify(
            channel,
            friction,
            pattern,
            v,
            wall_mode=modes if len(modes) > 1 else (modes[0] if modes else None),
            clamp_mode=clamp_mode,
            slip_ref=reference.slips if len(modes) > 1 else reference.slip,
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
        wall_mode=modes[0] if modes else None,
        wall_modes=modes,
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
