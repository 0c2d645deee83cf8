"""Input histories: force-controlled load-unload cycles, maximal insertion, displacement histories.

Liu & Chen (2012) Section 4: Figs 5-6 (force control, F_A raised by 0.1 and lowered again),
Fig. 7 (sinusoidal Delta_l_A), Figs 9-11 (maximal insertion Delta_l_max).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ._validate import check_callable, check_count, check_optional
from .channels import Channel, CircularChannel
from .checkpoint import active_journal, checkpointable
from .equilibrium import StepResult
from .inputs import Discretisation, Friction, SolverOptions, check_finite
from .io import write_csv, write_json
from .patterns import ClampMode, Contact, Control
from .stepper import Event, Stepper, StepperError, StepperState

__all__ = [
    "Path",
    "MaxInsertion",
    "load_unload",
    "max_insertion",
    "displacement_history",
    "sinusoid",
    "sinusoid_input",
    "sinusoid_samples",
    "ROW_COLUMNS",
]

#: Columns of :meth:`Path.rows` (dimensionless, eq. 4-5).
ROW_COLUMNS = [
    "step", "input", "event", "F_A", "dl", "dl_A", "dl_B", "pattern", "wall", "wall_mode", "clamp_mode",
    "label",
    "R_C", "T_C", "R_D", "T_D", "theta_C", "theta_D", "s_C", "s_D", "s_B", "M_A", "Q_A", "P_B", "Q_B",
    "iterations", "max_residual",
]  # fmt: skip

Progress = Callable[[str], None]


@dataclass
class Path:
    """A computed quasi-static path: verified equilibria in input order and the located events."""

    channel: Channel
    friction: Friction
    control: Control
    results: list[StepResult]
    events: list[Event]
    kind: str = "path"
    meta: dict = field(default_factory=dict)

    def rows(self) -> list[dict]:
        """One row per equilibrium (steps and event points), keys :data:`ROW_COLUMNS`."""
        ev_at = {id(e.result): e.kind for e in self.events}
        out = []
        for i, r in enumerate(self.results):
            v = r.values
            row = {k: v.get(k, math.nan) for k in ROW_COLUMNS if k in v}
            row.update(
                step=i,
                input=r.value,
                event=ev_at.get(id(r), ""),
                pattern=r.pattern.contact.value,
                wall="" if r.pattern.wall is None else r.pattern.wall.value,
                wall_mode="" if r.wall_mode is None else r.wall_mode.value,
                clamp_mode=r.clamp_mode.value,
                label=r.label,
                iterations=r.iterations,
                max_residual=r.verification.max_residual,
            )
            out.append({k: row.get(k, math.nan) for k in ROW_COLUMNS})
        return out

    def column(self, key: str) -> np.ndarray:
        return np.array([r.values[key] if key in r.values else r.value for r in self.results])

    @property
    def input_work(self) -> float:
        """Work done by the input force, integral of F_A d(Delta_l_A) along the path [EI/r_o].

        Over a closed load-unload cycle this is the energy dissipated by friction.
        """
        F, x = self.column("F_A"), self.column("dl_A")
        return float(np.sum(0.5 * (F[1:] + F[:-1]) * np.diff(x)))

    def lost_motion(self) -> list[dict]:
        """For every reversal of the input: the input travel before the output end moves again."""
        u_all = self.column("dl_A")
        b_all = self.column("dl_B")
        keep = np.concatenate([[True], np.diff(u_all) != 0])  # event points repeat an input
        u, b = u_all[keep], b_all[keep]
        out = []
        du = np.diff(u)
        for i in range(1, len(du)):
            if du[i - 1] * du[i] < 0:  # reversal at sample i
                j = next((k for k in range(i + 1, len(u)) if abs(b[k] - b[i]) > 1e-9), None)
                out.append(
                    {
                        "reversal_input": float(u[i]),
                        "output_moves_at": None if j is None else float(u[j - 1]),
                        "travel": None if j is None else float(abs(u[j - 1] - u[i])),
                    }
                )
        return out

    def summary(self) -> dict:
        dlB = self.column("dl_B")
        out = {
            "kind": self.kind,
            "control": self.control.value,
            **_channel_fields(self.channel),
            "mu_wall": self.friction.mu_wall,
            "mu_clamp": self.friction.mu_clamp,
            "steps": len(self.results),
            "events": [e.to_dict() for e in self.events],
            "input_work": self.input_work,
            "output_top": float(np.max(dlB)),
            "output_valley": float(-np.min(dlB)),
            "lost_motion": self.lost_motion(),
            **{k: v for k, v in self.meta.items() if k != "final_state"},
        }
        if self.control is Control.FORCE:  # B is stuck throughout: output quantities mean nothing
            for k in ("output_top", "output_valley", "lost_motion"):
                out.pop(k)
        return out

    def to_csv(self, path) -> None:
        write_csv(path, self.rows(), ROW_COLUMNS)

    def to_json(self, path) -> None:
        write_json(path, {"summary": self.summary(), "rows": self.rows()})


def _channel_fields(channel: Channel) -> dict:
    """The channel in a summary: its record, and the paper's psi_deg and eta on the circle."""
    out: dict = {"channel": channel.record()}
    if isinstance(channel, CircularChannel):
        out.update(psi_deg=channel.psi_deg, eta=channel.eta)
    return out


def _stepper(channel, friction, control, discretisation, options) -> Stepper:
    # The Stepper checks the types of channel, friction, discretisation and options. Inside a
    # driver called with checkpoint=..., it records into (and replays from) that checkpoint.
    return Stepper(
        channel,
        friction,
        control=control,
        discretisation=discretisation,
        options=options,
        journal=active_journal(),
    )


def _direction_sign(direction: str) -> float:
    if not isinstance(direction, str) or direction not in ("push", "pull"):
        raise ValueError(f"direction must be 'push' (compression) or 'pull' (tension), got {direction!r}")
    return 1.0 if direction == "push" else -1.0


def _load(
    st: Stepper,
    state: StepperState,
    sgn: float,
    dF: float,
    F_limit: float,
    progress: Progress | None,
    growth: float = 0.0,
):
    """Raise |F_A| until clamp B slips (or F_limit); returns (state, results, events, stopped).

    Increments are ``dF`` (the paper's grid), or with ``growth`` > 0 the larger of ``dF`` and
    ``growth * |F_A|``: transitions are located exactly whatever the increment, so a search for
    the slip of B need not crawl through large forces.
    """
    results: list[StepResult] = [state.result]
    events: list[Event] = []
    k = 0
    F = 0.0
    while True:
        k += 1
        F = min(k * dF, F_limit) if growth == 0.0 else min(F + max(dF, growth * F), F_limit)
        state, stopped = _force_step(st, state, sgn * F, results, events, progress)
        if stopped or F >= F_limit:
            return state, results, events, stopped


def _force_step(st, state, target, results, events, progress) -> tuple[StepperState, bool]:
    """One force-control step appended to ``results``/``events``; a failure carries the whole path."""
    try:
        out = st.step(state, target)
    except StepperError as exc:
        exc.results = results + exc.results
        exc.events = events + exc.events
        raise
    results += out.results
    events += out.events
    if progress:
        r = out.state.result
        progress(f"F_A = {out.state.input:+.4f}  dl = {r['dl']:+.6f}  {r.label}")
    return out.state, out.stopped


@checkpointable
def load_unload(
    channel: Channel,
    friction: Friction,
    *,
    direction: str = "push",
    dF: float = 0.1,
    F_limit: float = 50.0,
    discretisation: Discretisation | None = None,
    options: SolverOptions | None = None,
    progress: Progress | None = None,
) -> Path:
    """Force-controlled load-unload cycle (Figs 5-6).

    F_A is raised in increments ``dF`` from zero until clamp B starts to slip (located exactly:
    the force cannot rise further), then lowered in the same increments back to zero.
    """
    sgn = _direction_sign(direction)
    dF, F_limit = _check_force_steps(dF, F_limit)
    check_callable("progress", progress)
    st = _stepper(channel, friction, Control.FORCE, discretisation, options)
    state = st.init(0.0)
    state, results, events, stopped = _load(st, state, sgn, dF, F_limit, progress)
    F_max = state.input
    n = int(math.floor(abs(F_max) / dF + 1e-12))
    # unload on the paper's grid: first down to the next multiple of dF, then by dF to zero
    grid = [sgn * k * dF for k in range(n, 0, -1) if k * dF < abs(F_max) - 1e-12] + [0.0]
    for target in grid:
        state, _ = _force_step(st, state, target, results, events, progress)
    meta = {"F_max": F_max, "dl_max": _dl_at(events), "B_slipped": stopped, "direction": direction}
    return Path(channel, friction, Control.FORCE, results, events, kind="load_unload", meta=meta)


def _check_force_steps(dF: float, F_limit: float) -> tuple[float, float]:
    dF = check_finite("dF", dF, "EI/r_o^2")
    F_limit = check_finite("F_limit", F_limit, "EI/r_o^2")
    if dF <= 0:
        raise ValueError(f"dF must be > 0 [EI/r_o^2], got {dF!r}")
    if F_limit <= 0:
        raise ValueError(f"F_limit must be > 0 [EI/r_o^2], got {F_limit!r}")
    return dF, F_limit


def _dl_at(events: Sequence[Event]) -> float | None:
    for e in events:
        if e.kind == "max_force":
            return e.result.values["dl"]
    return None


@dataclass(frozen=True)
class MaxInsertion:
    """Maximal insertion (C, push) or extraction (T, pull) before clamp B slips.

    ``dl_max`` is None when B slips at once (mu_B below the threshold cot(psi/2), Fig. 9).
    """

    dl_max: float | None
    F_max: float
    contact_at_protrusion: str
    direction: str
    path: Path

    def to_dict(self) -> dict:
        return {
            "dl_max": self.dl_max,
            "F_max": self.F_max,
            "contact_at_protrusion": self.contact_at_protrusion,
            "direction": self.direction,
            **_channel_fields(self.path.channel),
            "mu_wall": self.path.friction.mu_wall,
            "mu_clamp": self.path.friction.mu_clamp,
            "events": [e.to_dict() for e in self.path.events],
        }


@checkpointable
def max_insertion(
    channel: Channel,
    friction: Friction,
    *,
    direction: str = "push",
    dF: float = 0.1,
    F_limit: float = 50.0,
    discretisation: Discretisation | None = None,
    options: SolverOptions | None = None,
    progress: Progress | None = None,
) -> MaxInsertion:
    """Delta_l_max^(C) (``direction='push'``) or Delta_l_max^(T) (``'pull'``), Section 4 and Figs 9-11."""
    sgn = _direction_sign(direction)
    dF, F_limit = _check_force_steps(dF, F_limit)
    st = _stepper(channel, friction, Control.FORCE, discretisation, options)
    state = st.init(0.0)
    state, results, events, stopped = _load(st, state, sgn, dF, F_limit, progress, growth=0.25)
    path = Path(channel, friction, Control.FORCE, results, events, kind="max_insertion")
    if not stopped:
        raise StepperError(
            f"clamp B still holds at |F_A| = {F_limit:g} [EI/r_o^2]: no maximal insertion below that force",
            state,
            results,
            events,
        )
    r = state.result
    exists = abs(r.values["F_A"]) > 1e-6
    return MaxInsertion(
        dl_max=abs(r.values["dl"]) if exists else None,
        F_max=r.values["F_A"],
        contact_at_protrusion=r.pattern.contact.value if exists else Contact.NONE.value,
        direction=direction,
        path=path,
    )


@checkpointable
def displacement_history(
    channel: Channel,
    friction: Friction,
    dl_A: Sequence[float] | np.ndarray,
    *,
    state: StepperState | None = None,
    discretisation: Discretisation | None = None,
    options: SolverOptions | None = None,
    progress: Progress | None = None,
    on_step: Callable[[Path], None] | None = None,
) -> Path:
    """Follow an arbitrary history of the length fed in at A (displacement control).

    ``dl_A`` is the sequence of input values [r_o]; transitions between samples are located.
    While B slips the rod moves as a rigid body and Delta_l_B follows Delta_l_A.
    ``on_step`` is called with the partial path after every sample (e.g. to save it).
    """
    if isinstance(dl_A, (str, bytes, dict)):
        raise TypeError(f"dl_A must be a 1-D sequence of input lengths [r_o], got {type(dl_A).__name__}")
    try:
        u = np.asarray(dl_A, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"dl_A must be a 1-D sequence of real input lengths [r_o], got {dl_A!r:.80}"
        ) from None
    if u.ndim != 1 or u.size == 0:
        raise ValueError(f"dl_A must be a non-empty 1-D sequence of input lengths [r_o], got shape {u.shape}")
    if not np.all(np.isfinite(u)):
        raise ValueError("dl_A must contain finite input lengths [r_o] only, got NaN or infinity")
    check_optional("state", state, StepperState, "from Stepper.init, Stepper.resume or a StepperError")
    check_callable("progress", progress)
    check_callable("on_step", on_step)
    st = _stepper(channel, friction, Control.DISPLACEMENT, discretisation, options)
    if state is None:
        state = st.init(float(u[0]) if u[0] == 0.0 else 0.0)
    results = [state.result]
    events: list[Event] = []
    path = Path(channel, friction, Control.DISPLACEMENT, results, events, kind="history")
    for i, target in enumerate(u):
        if target == state.input:
            continue
        try:
            out = st.step(state, float(target))
        except StepperError as exc:
            exc.results = results + exc.results
            exc.events = events + exc.events
            raise
        results += out.results
        events += out.events
        state = out.state
        if progress and (i % 10 == 0 or out.events):
            r = state.result
            progress(f"[{i + 1}/{u.size}] dl_A = {r['dl_A']:+.4f}  dl_B = {r['dl_B']:+.6f}  {r.label}")
        if on_step:
            on_step(path)
    path.meta["final_state"] = state.to_dict()
    return path


def sinusoid_samples(cycles: float, steps_per_quarter: int = 12) -> np.ndarray:
    """Times t [input periods] at which a sinusoid over [0, ``cycles``] is sampled.

    Every quarter period gets ``steps_per_quarter`` equal intervals, so every reversal
    (t = 1/4, 3/4, ...) and every zero inside [0, cycles] is a sample; a last partial quarter gets
    as many intervals as keep them no longer than a full quarter's (at least one), and the end
    point t = cycles is always the last sample. So any cycles > 0 gives at least two samples.
    """
    cycles = check_finite("cycles", cycles, "cycles")
    if cycles <= 0:
        raise ValueError(f"cycles must be > 0 [cycles], got {cycles!r}")
    spq = check_count("steps_per_quarter", steps_per_quarter, 1)
    quarters = 4.0 * cycles
    whole = math.floor(quarters + 1e-9)  # a float such as 4 * 0.75 may fall an ulp short
    rest = quarters - whole
    if rest < 1e-9:
        rest = 0.0  # the end is a quarter point, up to round-off
    # full quarters: t = i / (4 spq), i = 0 .. whole * spq (the quarter points are exact)
    t = np.arange(whole * spq + 1) / (4.0 * spq)
    if rest > 0.0:
        m = math.ceil(rest * spq - 1e-9)
        t = np.concatenate([t, (whole + rest * np.arange(1, m + 1) / m) / 4.0])
    t[-1] = cycles
    return t


def sinusoid_input(amplitude: float, cycles: float, steps_per_quarter: int = 12) -> np.ndarray:
    """Delta_l_A(t) = amplitude sin(2 pi t) [r_o] at the times :func:`sinusoid_samples` gives:
    every reversal (t = 1/4, 3/4, ...) inside [0, cycles] and the end point are samples, and the
    extremes and zeros at quarter points are exact."""
    amplitude = check_finite("amplitude", amplitude, "r_o")
    if amplitude <= 0:
        raise ValueError(f"amplitude must be > 0 [r_o], got {amplitude!r}")
    t = sinusoid_samples(cycles, steps_per_quarter)
    x = amplitude * np.sin(2 * np.pi * t)
    # exact zeros and extremes at the quarter points
    q = np.round(t * 4, 12)
    whole = np.isclose(q, np.round(q))
    x[whole] = amplitude * np.array([0.0, 1.0, 0.0, -1.0])[np.round(q[whole]).astype(int) % 4]
    return x


@checkpointable
def sinusoid(
    channel: Channel,
    friction: Friction,
    *,
    amplitude: float = 0.3,
    cycles: float = 2.0,
    steps_per_quarter: int = 12,
    discretisation: Discretisation | None = None,
    options: SolverOptions | None = None,
    progress: Progress | None = None,
    on_step: Callable[[Path], None] | None = None,
) -> Path:
    """Sinusoidal input Delta_l_A = amplitude sin(2 pi t) (Fig. 7); the output Delta_l_B lags."""
    u = sinusoid_input(amplitude, cycles, steps_per_quarter)
    t = sinusoid_samples(cycles, steps_per_quarter)
    path = displacement_history(
        channel,
        friction,
        u,
        discretisation=discretisation,
        options=options,
        progress=progress,
        on_step=on_step,
    )
    path.kind = "sinusoid"
    path.meta.update(amplitude=amplitude, cycles=cycles, steps_per_quarter=steps_per_quarter, t=t.tolist())
    path.meta["stuck_fraction"] = float(np.mean([r.clamp_mode is ClampMode.STICK for r in path.results]))
    return path
