r"""A pattern-free contact detector: which walls the rod touches, where, point or line (issue 16, item 6).

The product's answers come from the exact NLP of one contact sequence (:mod:`.nlp`, verified by
:mod:`.verify`). Two situations need the sequence found *without* a pattern: the start state of a
vessel whose clamps do not mirror each other (the rod of length L_ref is loaded at Delta_l = 0 and
may touch the walls), and a step the stepper cannot classify. :func:`detect` identifies the
sequence and gives a good guess; it is never the answer.

Stages
------
The rod between the clamps is a uniform mesh with a candidate contact force on *both* walls at
*every* node, gap >= 0 complementary to the normal force >= 0 (:mod:`.contact_mesh`).

1. **Frictionless** (friction relaxed): the discrete bending energy is minimised with the gaps as
   inequalities (Ipopt's interior point decides the complementarity; the multipliers are the
   contact forces). Under displacement control the rod length is s_B = L_ref + Delta_l_A -
   Delta_l_B (B held at Delta_l_B); under force control the length with F_A(L) = F_A is found by
   secant steps to a bracket, then Brent's method.
2. **With friction** (tightened), where asked: every node's wall force gets its friction
   -sigma mu_l N t_w, the edge of the cone |T| <= mu_l N for sliding in the given direction
   (sigma = +1 forwards, towards B; docs/model.md, "Coulomb friction as complementarity"). Friction
   is not conservative, so it enters as dead loads at the nodes, taken from the normal forces of the
   previous solve, and the energy is minimised again until the angles and the clamp loads stop
   changing (a fixed-point iteration, 5-20 solves, each warm-started primal and dual from the
   previous one). Under force control the length follows by secant steps on the settled F_A(L).

The sequence is read from the last solve (:func:`.contact_mesh.read`). Every quantity that
vanishes at an event (a region's force, a point's curvature margin, the span of a line's force,
a free span's smallest gap) is screened; where one lies near zero the detection is repeated on a
mesh twice as fine (``DetectorOptions.refinements`` times at most), and it stays ambiguous where
the sequence changes between the meshes or the indicator lies within three times its change of
zero (:func:`.contact_mesh.judge`). The finest detection is returned.

Cost: the problem is built once per channel family and mesh (0.5 s for the circle on 192
elements, 2 s for a centreline S on 336; :class:`Detector`), then one frictionless detection is one
Ipopt solve of 10-25 iterations (0.05 s on the circle, 0.3 s on the S), the friction stage 5-20
warm solves, force control 10-20 solves.

The uniform mesh snaps a point contact onto a node and converges to a slightly wrong value at
second order (docs/validation.md, "Independent energy reference for contacts anywhere"): the values
of a detection are a guess, to about h^2; its sequence is what is used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .._validate import check_count, check_enum, check_finite, check_instance, check_optional, check_range
from ..channels import Channel, Wall
from ..model.inputs import Friction
from .contact_mesh import (
    ContactMesh,
    DetectedRegion,
    DetectionError,
    MeshSolution,
    Reading,
    Solves,
    Verdict,
    friction_loads,
    judge,
    read,
    solve,
)
from .equilibrium import Guess, StepResult, check_inputs
from .patterns import Contact, Control, Pattern, WallMode
from .verify import Shape

__all__ = [
    "DetectedRegion",
    "Detection",
    "DetectionError",
    "Detector",
    "DetectorOptions",
    "Verdict",
    "detect",
]

#: mesh spacing of the default mesh [r_o]: 192 elements on the paper's rod (s_B0 = 2.356)
DEFAULT_SPACING = 0.0125
#: the default mesh has a multiple of this many elements
ELEMENT_QUANTUM = 16
#: largest mesh [elements]
MAX_ELEMENTS = 4096
#: the friction stage stops where no angle [rad] changes by more than this, nor a clamp force or
#: moment by more than this relative to the largest (the node forces inside a line contact are
#: determined only to ~1e-4 by the mesh problem: their sum, not their distribution, converges)
FRICTION_TOL = 1e-8
#: ... or fails after this many solves
FRICTION_ITERATIONS = 100
#: friction directions the friction stage accepts, as the sign of the rod's slip over the wall
_SLIP_SIGN = {WallMode.SLIDE_FWD: 1.0, WallMode.SLIDE_BWD: -1.0}


@dataclass(frozen=True)
class DetectorOptions:
    """Settings of :func:`detect`.

    Parameters
    ----------
    elements : int, optional
        Mesh elements along the rod, in [16, :data:`MAX_ELEMENTS`]; default: the reference length
        L_ref over :data:`DEFAULT_SPACING`, rounded up to a multiple of :data:`ELEMENT_QUANTUM` (one
        mesh for every input of a channel).
    refinements : int
        How many times an ambiguous detection is repeated on a mesh twice as fine, in [0, 4].
    tol : float
        Ipopt tolerance, in (0, 1e-6]; the barrier parameter, and so the products N g, end near it.
    max_iter : int
        Ipopt iteration limit per solve.
    print_level : int
        Ipopt print level (0 silent ... 12).
    """

    elements: int | None = None
    refinements: int = 1
    tol: float = 1e-12
    max_iter: int = 3000
    print_level: int = 0

    def __post_init__(self) -> None:
        if self.elements is not None:
            object.__setattr__(self, "elements", check_count("elements", self.elements, 16, MAX_ELEMENTS))
        object.__setattr__(self, "refinements", check_count("refinements", self.refinements, 0, 4))
        object.__setattr__(
            self, "tol", check_range("tol", self.tol, 0.0, 1e-6, "dimensionless", hi_open=False)
        )
        object.__setattr__(self, "max_iter", check_count("max_iter", self.max_iter, 1))
        object.__setattr__(self, "print_level", check_count("print_level", self.print_level, 0, 12))


# -- results ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Detection:
    """What :func:`detect` found: the contact sequence, the scalars, the shape and the verdict.

    Attributes
    ----------
    regions : tuple of DetectedRegion
        The contact regions in order along the rod from A.
    values : dict
        F_A, Q_A, M_A (clamp A), P_B, Q_B, M_B (clamp B; signs of docs/model.md, "Equilibrium
        (eq. 6-9)"), s_B, dl, dl_A, dl_B [dimensionless].
    shape : Shape
        The mesh's rod: s, theta, x, y, M at the nodes.
    verdict : Verdict
    elements : int
        Mesh elements of this detection (after any refinement).
    friction_applied : bool
        Whether the friction stage settled (wall friction mu_l > 0 and a slip direction given); a
        detection where it did not is the frictionless one, and its verdict says so.
    solves : tuple of (str, int, str, float)
        Every Ipopt solve: stage, iterations, status, seconds.
    """

    channel: Channel
    friction: Friction
    control: Control
    value: float
    slip: WallMode | None
    regions: tuple[DetectedRegion, ...]
    values: dict[str, float]
    shape: Shape
    verdict: Verdict
    elements: int
    friction_applied: bool
    solves: tuple[tuple[str, int, str, float], ...] = ()
    #: the mesh solution of the last stage (what :meth:`guess` reads the regions' unknowns from)
    _solution: MeshSolution | None = field(default=None, repr=False, compare=False)
    #: what the mesh solution says (the next refinement is judged against it)
    _reading: Reading | None = field(default=None, repr=False, compare=False)

    def __getitem__(self, key: str) -> float:
        return self.values[key]

    @property
    def ambiguous(self) -> bool:
        return not self.verdict.clear

    @property
    def sequence(self) -> tuple[tuple[Wall, Contact], ...]:
        """The regions as (wall, kind) pairs, from A."""
        return tuple((r.wall, r.kind) for r in self.regions)

    @property
    def label(self) -> str:
        """E.g. 'left point, right line' (or 'free')."""
        return ", ".join(f"{r.side} {r.kind.value}" for r in self.regions) or "free"

    @property
    def seconds(self) -> float:
        """Time spent in Ipopt [s]."""
        return float(sum(s[3] for s in self.solves))

    @property
    def clamp_ratio(self) -> float:
        """|P_B| / |Q_B|: clamp B holds the rod while it stays at or below mu_B (docs/model.md, "Clamp
        B friction")."""
        q = abs(self.values["Q_B"])
        return abs(self.values["P_B"]) / q if q > 0 else math.inf

    @property
    def clamp_holds(self) -> bool:
        """Whether clamp B holds the detected state with the friction's mu_B."""
        return self.clamp_ratio <= self.friction.mu_clamp

    def pattern(self) -> Pattern:
        """The :class:`Pattern` of the detected sequence (:meth:`Pattern.of`: none, one or several
        regions), whose exact NLP then solves and verifies it from :meth:`guess`."""
        return Pattern.of(self.sequence)

    def guess(self) -> Guess:
        """A :class:`~elastica_nlp.mechanics.equilibrium.Guess` for the exact NLP of this sequence:
        the clamps' unknowns, and per region k its unknowns named as the NLP names them (``s_C``,
        ``theta_C``, ``u_C``, ``R_C``, ``T_C``, and for a line ``s_D``, ``theta_D``, ``u_D``, ``R_D``,
        ``L_CD``, ``mu``, ``P_CR``; with the suffix ``_{k+1}`` for k >= 1)."""
        v = {k: self.values[k] for k in ("M_A", "Q_A", "F_A", "dl_A", "dl_B", "s_B")}
        for k, r in enumerate(self.regions):
            v.update(_region_unknowns(r, self._solution, "" if k == 0 else f"_{k + 1}"))
        return Guess(v, self.shape)

    def to_dict(self) -> dict:
        """A JSON-ready summary (the shape is left out)."""
        return {
            "sequence": self.label,
            "contacts": [r.to_dict() for r in self.regions],
            "values": dict(self.values),
            "verdict": self.verdict.to_dict(),
            "control": self.control.value,
            "value": self.value,
            "slip": None if self.slip is None else self.slip.value,
            "friction_applied": self.friction_applied,
            "elements": self.elements,
            "solves": [list(s) for s in self.solves],
        }


def _region_unknowns(r: DetectedRegion, sol: MeshSolution | None, suffix: str) -> dict[str, float]:
    """The exact NLP's unknowns of region ``r`` (their names with ``suffix``), from the mesh solution."""
    if sol is None:
        return {}
    s, th = sol.s, sol.theta
    v: dict[str, float] = {"s_C": r.s_from, "theta_C": float(np.interp(r.s_from, s, th)), "u_C": r.u_from}
    if r.kind is Contact.POINT:
        v.update(R_C=r.force, T_C=r.tangential, mu=sol.friction)
    else:
        a, b = r.nodes
        N = sol.N[0 if r.wall is Wall.OUTER else 1]
        # the end forces R_C, R_D are spread by the mesh over the end node and its neighbour
        r_c, r_d = (N[a] + N[a + 1], N[b - 1] + N[b]) if b - a >= 3 else (0.5 * r.force, 0.5 * r.force)
        t_c = np.array([math.cos(th[a]), math.sin(th[a])])
        v.update(
            s_D=r.s_to,
            theta_D=float(np.interp(r.s_to, s, th)),
            u_D=r.u_to,
            L_CD=r.s_to - r.s_from,
            R_C=float(r_c),
            R_D=float(r_d),
            mu=sol.friction,
            T_C=float(sol.friction * r_c),
            P_CR=float(-sol.lam[:, a] @ t_c),  # P = -n . t on the element that starts the line
        )
    return {f"{name}{suffix}": val for name, val in v.items()}


@dataclass(frozen=True)
class _Inputs:
    channel: Channel
    friction: Friction
    control: Control
    value: float
    length: float
    dl_B: float
    slip: WallMode | None
    chord: float


def _inputs(channel, friction, control, value, length, dl_B, slip) -> _Inputs:
    """The checked inputs of :func:`detect`."""
    channel, friction = check_inputs(channel, friction)
    control = check_enum("control", control, Control)
    unit = "EI/r_o^2" if control is Control.FORCE else "r_o"
    value = check_finite("F_A" if control is Control.FORCE else "dl_A", value, unit)
    length = channel.s_b0 if length is None else check_range("length", length, 0.0, math.inf, "r_o")
    dl_B = check_finite("dl_B", dl_B, "r_o")
    if slip is not None:
        slip = check_enum("slip", slip, WallMode)
        if slip not in _SLIP_SIGN:
            raise ValueError(
                "slip must be 'slide+' or 'slide-' (the direction the rod slides over the walls), "
                f"got {slip.value!r}"
            )
    a, b = channel.clamp_a, channel.clamp_b
    chord = math.hypot(b.x - a.x, b.y - a.y)
    if control is Control.DISPLACEMENT and not length + value - dl_B > chord:
        raise ValueError(
            f"the rod of length {length + value - dl_B:.9g} (length + dl_A - dl_B) cannot reach from A "
            f"to B: the chord AB is {chord:.9g} [r_o]"
        )
    return _Inputs(channel, friction, control, value, length, dl_B, slip, chord)


def _guess_shape(channel: Channel, guess) -> tuple:
    """(shape s -> (theta, x, y, M), its length) of a guess (default: the channel's reference shape)."""
    if guess is None:
        return channel.reference_shape, channel.s_b0
    check_instance("guess", guess, (StepResult, Guess, Detection), "a previous state or a detection")
    if isinstance(guess, Guess):
        length = guess.values.get("s_B", math.nan)
        return guess.shape, length if math.isfinite(length) and length > 0 else channel.s_b0
    return guess.shape, guess.values["s_B"]


def _start(channel: Channel, n: int, shape, length_of_shape: float) -> np.ndarray:
    """A starting point on n elements from a shape s -> (theta, x, y, M) of length ``length_of_shape``
    (node i at s = i length_of_shape / n: the shape is stretched to the rod's length); the foot points
    by the channel's projection."""
    st = np.asarray(shape(np.linspace(0.0, length_of_shape, n + 1)), dtype=float)
    th, x, y = st[0], st[1], st[2]
    return np.r_[th, x, y, channel.project(x, y, Wall.OUTER)[0], channel.project(x, y, Wall.INNER)[0]]


def _force_length(
    mesh: ContactMesh,
    inputs: _Inputs,
    start: np.ndarray | MeshSolution,
    L0: float,
    solves: Solves,
) -> tuple[MeshSolution, float]:
    """The rod length with F_A(L) = F_A given, by secant steps from ``L0`` until the root is
    bracketed, then Brent's method; each F_A(L) is a solve warm-started from the nearest in L.
    Returns the solution and dF_A/dL there (the secant of the two solves nearest to it)."""
    from scipy.optimize import brentq

    channel, F = inputs.channel, inputs.value
    solved: dict[float, MeshSolution] = {}

    def f(L: float) -> float:
        near = min(solved.values(), key=lambda q: abs(q.L - L), default=start)
        solved[L] = solve(mesh, channel, L, near, solves)
        return solved[L].clamp_values(channel)["F_A"] - F

    def found(L: float) -> tuple[MeshSolution, float]:
        near = sorted(solved, key=lambda q: abs(q - L))[:2]
        if len(near) < 2:  # the start was the root: one more solve for the slope
            f(L + 1e-4)
            near = [L, L + 1e-4]
        fa, fb = (solved[q].clamp_values(channel)["F_A"] for q in near)
        return solved[L], (fb - fa) / (near[1] - near[0])

    floor = inputs.chord * (1 + 1e-9)
    ftol = 1e-12 * max(1.0, abs(F))
    a, fa = L0, f(L0)
    if abs(fa) <= ftol:
        return found(a)
    b, fb = a, fa
    step = -math.copysign(1e-3, fa)  # F_A grows with the length on a stable branch
    for _ in range(60):
        try:
            b = max(a + step, floor)
            fb = f(b)
        except DetectionError:
            # no equilibrium there (a rod pulled towards the taut string AB): a shorter step
            step /= 4
            if abs(step) < 1e-9 * max(1.0, a):
                break
            continue
        if abs(fb) <= ftol:
            return found(b)
        if fa * fb <= 0:
            break
        # a secant step, at most four times the last (the secant of a curved F_A(L) falls short) and 0.05
        last = b - a
        secant = -fb * last / (fb - fa) if fb != fa else 2 * last
        step = math.copysign(min(abs(secant), 4 * abs(last), 0.05), secant)
        a, fa = b, fb
        if a == floor and step < 0:
            break
    if fa * fb > 0 or b == a:
        raise DetectionError(
            f"no rod length near {L0:.9g} gives F_A = {F:.9g}: F_A reaches {fa + F:.6g} at L = {a:.9g} "
            f"(the chord AB is {inputs.chord:.9g}; beyond a fold of F_A, or out of the rod's reach)",
            tuple(solves.records),
        )
    try:
        L = float(brentq(f, min(a, b), max(a, b), xtol=1e-14, rtol=1e-15, maxiter=100))
    except DetectionError as exc:
        raise DetectionError(
            f"no rod length gives F_A = {F:.9g}: between L = {min(a, b):.9g} and {max(a, b):.9g}, {exc}",
            tuple(solves.records),
        ) from None
    if L not in solved:
        f(L)
    return found(L)


def _settle(
    mesh: ContactMesh, inputs: _Inputs, sol: MeshSolution, L: float, solves: Solves, tol: float = FRICTION_TOL
) -> MeshSolution | None:
    """The friction loads iterated to a fixed point at the length L from ``sol``, to ``tol`` (None if
    they do not settle within :data:`FRICTION_ITERATIONS` solves)."""
    sigma_mu = _SLIP_SIGN[inputs.slip] * inputs.friction.mu_wall  # type: ignore[index]
    prev = sol
    for _ in range(FRICTION_ITERATIONS):
        loads = friction_loads(prev, inputs.channel, sigma_mu)
        new = solve(mesh, inputs.channel, L, prev, solves, loads=loads, stage="friction")
        settled = _change(prev, new, inputs.channel) <= tol
        prev = new
        if settled:
            return replace(new, friction=sigma_mu)
    return None


def _with_friction(
    mesh: ContactMesh, inputs: _Inputs, sol: MeshSolution, slope: float, solves: Solves
) -> MeshSolution | None:
    """The friction stage from the frictionless ``sol`` (module docstring), None if it does not settle.

    Under force control the settled F_A(L) = F_A is solved by secant steps in L, the first with the
    frictionless slope ``slope`` = dF_A/dL, each settling from the previous length's loads.
    """
    if inputs.control is Control.DISPLACEMENT:
        return _settle(mesh, inputs, sol, sol.L, solves)
    # the secant steps settle the loads loosely (each from the last), the root tightly
    F, tol = inputs.value, FRICTION_TOL * max(1.0, abs(inputs.value))
    floor = inputs.chord * (1 + 1e-9)
    out = _settle(mesh, inputs, sol, sol.L, solves, tol=1e3 * FRICTION_TOL)
    prev: MeshSolution | None = None
    for _ in range(30):
        if out is None:
            return None
        miss = out.clamp_values(inputs.channel)["F_A"] - F
        if abs(miss) <= 1e3 * tol:
            final = _settle(mesh, inputs, out, out.L, solves)
            if final is None or abs(final.clamp_values(inputs.channel)["F_A"] - F) <= tol:
                return final
            out, miss = final, final.clamp_values(inputs.channel)["F_A"] - F
        if prev is not None and out.L != prev.L:
            slope = (miss - (prev.clamp_values(inputs.channel)["F_A"] - F)) / (out.L - prev.L)
        if not slope > 0:  # F_A grows with the length on a stable branch
            return None
        prev = out
        out = _settle(mesh, inputs, out, max(out.L - miss / slope, floor), solves, tol=1e3 * FRICTION_TOL)
    return None


def _change(a: MeshSolution, b: MeshSolution, channel: Channel) -> float:
    """How far two solves are apart: the largest change of an angle [rad] or of a clamp force or
    moment relative to the largest of them."""
    va, vb = a.clamp_values(channel), b.clamp_values(channel)
    scale = max(1.0, *(abs(v) for v in vb.values()))
    return max(float(np.max(np.abs(b.theta - a.theta))), max(abs(vb[k] - va[k]) for k in vb) / scale)


def _default_elements(L: float) -> int:
    q = ELEMENT_QUANTUM
    return int(min(MAX_ELEMENTS, max(4 * q, q * math.ceil(L / (q * DEFAULT_SPACING)))))


class Detector:
    """The detector's CasADi problems for one channel family, built once per mesh and re-solved with
    parameters (:func:`detect` keeps one per family and settings; build one to hold it yourself).

    Parameters
    ----------
    channel : Channel
        Any channel of the family (``channel.family()``) the problems serve.
    options : DetectorOptions, optional
        The Ipopt settings the problems are built with (``elements`` and ``refinements`` are read per
        call).
    """

    def __init__(self, channel: Channel, options: DetectorOptions | None = None) -> None:
        check_instance("channel", channel, Channel, "e.g. CircularChannel.from_degrees(150, 0.8)")
        self.family = channel.family()
        self.options = check_optional("options", options, DetectorOptions) or DetectorOptions()
        self._meshes: dict[int, ContactMesh] = {}

    def mesh(self, channel: Channel, n: int) -> ContactMesh:
        """The problem on ``n`` elements (built on first use)."""
        if channel.family() != self.family:
            raise ValueError(
                f"this Detector serves the channel family {self.family!r}, got one of {channel.family()!r}"
            )
        if n not in self._meshes:
            o = self.options
            ipopt = {
                "print_time": False,
                "ipopt.print_level": o.print_level,
                "ipopt.sb": "yes",
                "ipopt.tol": o.tol,
                "ipopt.max_iter": o.max_iter,
                # no relaxed bounds: a relaxed gap bound puts every contact node 1e-8 into the wall
                "ipopt.bound_relax_factor": 0.0,
            }
            self._meshes[n] = ContactMesh(channel, n, ipopt)
        return self._meshes[n]

    def detect(
        self,
        channel: Channel,
        friction: Friction,
        *,
        control: Control | str,
        value: float,
        length: float | None = None,
        dl_B: float = 0.0,
        guess: StepResult | Guess | Detection | None = None,
        slip: WallMode | str | None = None,
        options: DetectorOptions | None = None,
    ) -> Detection:
        """:func:`detect` on this object's problems (the same parameters)."""
        options = check_optional("options", options, DetectorOptions) or self.options
        inputs = _inputs(channel, friction, control, value, length, dl_B, slip)
        shape, length_of_shape = _guess_shape(channel, guess)
        # the mesh follows L_ref, not the length at this input: a sweep over the inputs shares it
        n = options.elements or _default_elements(inputs.length)
        d = self._on_mesh(inputs, shape, length_of_shape, n, None)
        spent = list(d.solves)
        for _ in range(options.refinements):
            if d.verdict.clear or 2 * n > MAX_ELEMENTS:
                break
            n *= 2
            d = self._on_mesh(inputs, d.shape, d.values["s_B"], n, d._reading)
            spent += d.solves
        return replace(d, solves=tuple(spent))

    def _on_mesh(
        self, inputs: _Inputs, shape, length_of_shape: float, n: int, coarse: Reading | None
    ) -> Detection:
        """The detection on ``n`` elements, judged alone or against the reading on the coarser mesh."""
        channel, friction = inputs.channel, inputs.friction
        solves = Solves()
        mesh = self.mesh(channel, n)
        w0 = _start(channel, n, shape, length_of_shape)
        slope = math.nan
        if inputs.control is Control.DISPLACEMENT:
            sol = solve(mesh, channel, inputs.length + inputs.value - inputs.dl_B, w0, solves)
        else:
            sol, slope = _force_length(mesh, inputs, w0, length_of_shape, solves)
        notes: tuple[str, ...] = ()
        applied = False
        if inputs.slip is not None and friction.mu_wall > 0:
            with_friction = _with_friction(mesh, inputs, sol, slope, solves)
            if with_friction is None:
                notes = ("the friction stage did not settle: the sequence is the frictionless one",)
            else:
                sol, applied = with_friction, True
        reading = read(sol, channel, notes)
        values = sol.clamp_values(channel)
        dl = sol.L - inputs.length
        values.update(s_B=sol.L, dl=dl, dl_B=inputs.dl_B, dl_A=dl + inputs.dl_B)
        return Detection(
            channel=channel,
            friction=friction,
            control=inputs.control,
            value=inputs.value,
            slip=inputs.slip,
            regions=reading.regions,
            values=values,
            shape=Shape(sol.s, sol.theta, sol.x, sol.y, sol.moments(channel)),
            verdict=judge(reading, coarse),
            elements=n,
            friction_applied=applied,
            solves=tuple(solves.records),
            _solution=sol,
            _reading=reading,
        )


#: one Detector per (channel family, Ipopt settings), as the exact NLPs are kept per family
_DETECTORS: dict[tuple, Detector] = {}


def detect(
    channel: Channel,
    friction: Friction,
    *,
    control: Control | str,
    value: float,
    length: float | None = None,
    dl_B: float = 0.0,
    guess: StepResult | Guess | Detection | None = None,
    slip: WallMode | str | None = None,
    options: DetectorOptions | None = None,
    detector: Detector | None = None,
) -> Detection:
    """Find the contact sequence of the rod between the clamps, without a pattern.

    Parameters
    ----------
    channel, friction
        Any channel (both walls are candidates everywhere) and the Coulomb coefficients (mu_l is
        used where ``slip`` is given; mu_B only by :attr:`Detection.clamp_holds`).
    control : {'displacement', 'force'}
        Displacement control: the rod length is s_B = ``length`` + Delta_l_A - Delta_l_B, B held at
        ``dl_B``. Force control: F_A is given, B held at ``dl_B``, the length is found.
    value : float
        Delta_l_A [r_o] or F_A [EI/r_o^2].
    length : float, optional
        L_ref, the rod length at Delta_l = 0 [r_o]; default the channel's ``s_b0``.
    dl_B : float
        Delta_l_B, the length let out at B [r_o].
    guess : StepResult, Guess or Detection, optional
        A starting shape (a previous state), stretched to the rod's length; default the channel's
        reference shape (for an S-bend its centreline).
    slip : {'slide+', 'slide-'}, optional
        With wall friction: the direction the rod slides over the walls (forwards, towards B, or
        backwards) in the friction stage; None: frictionless only (friction relaxed).
    options : DetectorOptions, optional
        Mesh, refinements and Ipopt settings.
    detector : Detector, optional
        The problems to solve; default one kept per channel family and Ipopt settings.

    Returns
    -------
    Detection
        Its ``verdict`` says whether the sequence is clear; an ambiguous one was repeated on finer
        meshes (``options.refinements``) and is returned on the finest.

    Raises
    ------
    DetectionError
        The optimiser found no equilibrium (or, under force control, no length gives F_A).
    """
    options = check_optional("options", options, DetectorOptions) or DetectorOptions()
    if detector is None:
        check_instance("channel", channel, Channel, "e.g. CircularChannel.from_degrees(150, 0.8)")
        key = (channel.family(), options.tol, options.max_iter, options.print_level)
        if key not in _DETECTORS:
            if len(_DETECTORS) >= 16:  # bound the memory of a session with many channel families
                _DETECTORS.pop(next(iter(_DETECTORS)))
            _DETECTORS[key] = Detector(channel, options)
        detector = _DETECTORS[key]
    check_instance("detector", detector, Detector)
    return detector.detect(
        channel,
        friction,
        control=control,
        value=value,
        length=length,
        dl_B=dl_B,
        guess=guess,
        slip=slip,
        options=options,
    )
