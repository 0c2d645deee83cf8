"""Input histories: force-controlled load-unload cycles, maximal insertion, displacement histories.

Liu & Chen (2012) Section 4: Figs 5-6 (force control, F_A raised by 0.1 and lowered again),
Fig. 7 (sinusoidal Delta_l_A), Figs 9-11 (maximal insertion Delta_l_max).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .._validate import check_callable, check_count, check_optional
from ..channels import Channel
from ..files.checkpoint import active_journal, checkpointable
from ..files.io import write_csv, write_json
from ..mechanics.equilibrium import StepResult
from ..mechanics.patterns import ClampMode, Contact, Control
from ..model.inputs import Discretisation, Friction, SolverOptions, check_finite
from ..stepping.clamp_limit import tension_limit
from ..stepping.events import Event, EventKind
from ..stepping.loading import Loaded, follow_force, force_grid, load
from ..stepping.outcome import StepperStats
from ..stepping.stepper import Stepper, StepperError, StepperState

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
    """A computed quasi-static path: verified equilibria in input order and the located events.

    ``stats`` are the counters of the stepper that computed it (solves by purpose, accepted steps,
    located events; None for a path read from a file): for benchmarks, never in result files.
    """

    channel: Channel
    friction: Friction
    control: Control
    results: list[StepResult]
    events: list[Event]
    kind: str = "path"
    meta: dict = field(default_factory=dict)
    stats: StepperStats | None = field(default=None, repr=False, compare=False)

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
    return {"channel": channel.record(), **channel.paper_fields}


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


def _undecided(loaded: Loaded, F_limit: float, what: str) -> StepperError:
    """The user's force cap was reached before the mechanics decided whether B slips."""
    return StepperError(
        f"{what}: the force cap |F_A| = F_limit = {F_limit:g} [EI/r_o^2] was reached before clamp B "
        f"slipped or was shown to hold at every force ({loaded.status}); raise F_limit, or leave it "
        "unset (no cap)",
        loaded.state,
        loaded.results,
        loaded.events,
        kind="force_limit",
    )


#: the force grid of a load-unload cycle: steps dF up to UNIFORM_STEPS dF, then growing by
#: CYCLE_GROWTH |F_A| per step (same relative resolution; a slip at |F_A| ~ 1e3 is reached in
#: a few hundred steps rather than 1e4)
UNIFORM_STEPS, CYCLE_GROWTH = 100, 0.05


@checkpointable
def load_unload(
    channel: Channel,
    friction: Friction,
    *,
    direction: str = "push",
    dF: float = 0.1,
    F_limit: float | None = None,
    discretisation: Discretisation | None = None,
    options: SolverOptions | None = None,
    progress: Progress | None = None,
) -> Path:
    """Force-controlled load-unload cycle (Figs 5-6).

    F_A is raised in increments ``dF`` (growing by 5 % of |F_A| beyond 100 ``dF``) from the start
    (:meth:`Stepper.start`: zero, or the F_A of a rod loaded at Delta_l = 0) until clamp B starts
    to slip (located exactly: the force cannot rise further), then lowered on the same grid back
    to the start. Where B is shown to hold at every force (no maximal
    insertion, :func:`~elastica_nlp.stepping.clamp_limit.judge_clamp`) the loading turns where that is
    shown. A fold of the force-controlled path is passed in displacement control and recorded
    (``fold`` and ``fold_landing`` events), on loading and unloading alike, so the loop closes.

    Parameters
    ----------
    F_limit : float, optional
        The user's own cap on |F_A| [EI/r_o^2]; reaching it before B slips or is shown to hold
        raises :class:`StepperError` with ``kind="force_limit"``. Default: no cap.

    ``meta`` of the returned path: ``F_max``, ``dl_max`` (None when there is no maximal
    insertion), ``B_slipped``, ``outcome`` (as :attr:`MaxInsertion.outcome`), ``reason``.
    """
    sgn = _direction_sign(direction)
    dF, F_limit = _check_force_steps(dF, F_limit)
    check_callable("progress", progress)
    st = _stepper(channel, friction, Control.FORCE, discretisation, options)
    state = st.start()
    F0 = state.input  # zero where the rod starts unloaded
    loaded = load(st, state, sgn, force_grid(dF, CYCLE_GROWTH, UNIFORM_STEPS * dF), F_limit, progress)
    if loaded.outcome == "cap":
        raise _undecided(loaded, F_limit, "load-unload cycle")  # type: ignore[arg-type]
    state, results, events = loaded.state, loaded.results, loaded.events
    F_max = state.input
    outcome, reason = _outcome(loaded, channel, friction)
    # unload on the loading grid: first down to the grid point below F_max, then to the start
    ramp = abs(F_max - F0)
    grid: list[float] = []
    for F in force_grid(dF, CYCLE_GROWTH, UNIFORM_STEPS * dF):
        if F >= ramp - 1e-12 * max(1.0, ramp):
            break
        grid.append(F0 + sgn * F)
    for target in grid[::-1] + [F0]:
        state, _ = follow_force(st, state, target, results, events, progress)
    meta = {
        "F_max": F_max,
        "dl_max": _dl_at(events) if outcome == "slips" else None,
        "B_slipped": loaded.outcome == "slip",
        "direction": direction,
        "outcome": outcome,
        "reason": reason,
    }
    return Path(
        channel, friction, Control.FORCE, results, events, kind="load_unload", meta=meta, stats=st.stats
    )


def _check_force_steps(dF: float, F_limit: float | None) -> tuple[float, float | None]:
    dF = check_finite("dF", dF, "EI/r_o^2")
    if dF <= 0:
        raise ValueError(f"dF must be > 0 [EI/r_o^2], got {dF!r}")
    if F_limit is not None:
        F_limit = check_finite("F_limit", F_limit, "EI/r_o^2")
        if F_limit <= 0:
            raise ValueError(f"F_limit must be > 0 [EI/r_o^2] or None (no cap), got {F_limit!r}")
    return dF, F_limit


def _dl_at(events: Sequence[Event]) -> float | None:
    for e in events:
        if e.key.kind is EventKind.MAX_FORCE:
            return e.result.values["dl"]
    return None


def _outcome(loaded: Loaded, channel: Channel, friction: Friction) -> tuple[str, str]:
    """(outcome, reason) of a loading that ended in a slip of B or in a no-slip verdict."""
    if loaded.outcome == "holds":
        return "holds", f"clamp B holds at every force: {loaded.verdict.reason}"  # type: ignore[union-attr]
    if abs(loaded.state.result.values["F_A"]) <= 1e-6:
        cot = channel.clamp_threshold
        if not math.isfinite(cot):  # no closed form (Channel.force_free_reference): the state's own ratio
            v = loaded.state.result.values
            ratio = abs(v["P_B"]) / abs(v["Q_B"]) if v["Q_B"] != 0 else math.inf
            return "slips_at_once", (
                f"clamp B slips at once, before the rod deforms: its |P_B|/|Q_B| = {ratio:.6g} "
                f"> mu_B = {friction.mu_clamp:.6g}"
            )
        what = channel.clamp_threshold_formula or "the clamp threshold"
        return "slips_at_once", (
            f"clamp B slips at once, before the rod deforms: the free rod has |P_B|/|Q_B| = {what} "
            f"= {cot:.6g} > mu_B = {friction.mu_clamp:.6g}"
        )
    r = loaded.state.result
    return "slips", f"clamp B slips at F_A = {r.values['F_A']:.10g} ({r.label})"


@dataclass(frozen=True)
class MaxInsertion:
    """Maximal insertion (C, push) or extraction (T, pull) before clamp B slips.

    Attributes
    ----------
    dl_max : float or None
        Delta_l_max [r_o]; None where there is no maximal insertion (``outcome`` says why).
    F_max : float
        F_A where B slips [EI/r_o^2]; where B holds at every force, the force at which that
        was shown.
    contact_at_protrusion : str
        Contact pattern when B slips ('none', 'point', 'line').
    outcome : str
        'slips' (Delta_l_max exists), 'slips_at_once' (mu_B below the threshold cot(psi/2):
        B slips before the rod deforms, Fig. 9) or 'holds' (B is shown to hold at every force:
        mu_B above the supremum of |P_B|/|Q_B| along the path, docs/model.md, "No maximal
        insertion: the clamp ratio at large force").
    reason : str
        The evidence for ``outcome``, in words and numbers.
    """

    dl_max: float | None
    F_max: float
    contact_at_protrusion: str
    direction: str
    path: Path
    outcome: str = "slips"
    reason: str = ""

    def to_dict(self) -> dict:
        return {
            "dl_max": self.dl_max,
            "F_max": self.F_max,
            "contact_at_protrusion": self.contact_at_protrusion,
            "outcome": self.outcome,
            "reason": self.reason,
            "direction": self.direction,
            **_channel_fields(self.path.channel),
            "mu_wall": self.path.friction.mu_wall,
            "mu_clamp": self.path.friction.mu_clamp,
            "events": [e.to_dict() for e in self.path.events],
        }


#: growth of the force steps of :func:`max_insertion` (the larger of dF and 25 % of |F_A|)
INSERTION_GROWTH = 0.25


@checkpointable
def max_insertion(
    channel: Channel,
    friction: Friction,
    *,
    direction: str = "push",
    dF: float = 0.1,
    F_limit: float | None = None,
    discretisation: Discretisation | None = None,
    options: SolverOptions | None = None,
    progress: Progress | None = None,
) -> MaxInsertion:
    """Delta_l_max^(C) (``direction='push'``) or Delta_l_max^(T) (``'pull'``), Section 4 and Figs 9-11.

    |F_A| is raised on a growing grid (the larger of ``dF`` and 25 % of |F_A|; every transition
    is located exactly) until clamp B slips, or until B is shown to hold at every larger force
    (``outcome='holds'``: mu_B exceeds the supremum of |P_B|/|Q_B| along the path, from the
    taut-string limit under tension; docs/model.md, "No maximal insertion: the clamp ratio at large
    force"). There is no fixed force ceiling.

    Parameters
    ----------
    F_limit : float, optional
        The user's own cap on |F_A| [EI/r_o^2]; reaching it before either answer raises
        :class:`StepperError` with ``kind="force_limit"``. Default: no cap.

    Raises
    ------
    StepperError
        The path could not be followed to an answer (``kind`` and the message say why; the
        message also says where the clamp ratio stands), with the verified path so far.
    """
    sgn = _direction_sign(direction)
    dF, F_limit = _check_force_steps(dF, F_limit)
    st = _stepper(channel, friction, Control.FORCE, discretisation, options)
    state = st.start()
    loaded = load(st, state, sgn, force_grid(dF, INSERTION_GROWTH), F_limit, progress)
    path = Path(
        channel, friction, Control.FORCE, loaded.results, loaded.events, kind="max_insertion", stats=st.stats
    )
    if loaded.outcome == "cap":
        raise _undecided(loaded, F_limit, "maximal insertion")  # type: ignore[arg-type]
    outcome, reason = _outcome(loaded, channel, friction)
    r = loaded.state.result
    path.meta.update(outcome=outcome, reason=reason)
    return MaxInsertion(
        dl_max=abs(r.values["dl"]) if outcome == "slips" else None,
        F_max=r.values["F_A"],
        contact_at_protrusion=r.pattern.contact.value if outcome == "slips" else Contact.NONE.value,
        direction=direction,
        path=path,
        outcome=outcome,
        reason=reason,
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
        state = st.start(float(u[0]) if u[0] == 0.0 else 0.0)
    results = [state.result]
    events: list[Event] = []
    path = Path(channel, friction, Control.DISPLACEMENT, results, events, kind="history", stats=st.stats)
    lim = tension_limit(channel)
    for i, target in enumerate(u):
        if target == state.input:
            continue
        r = state.result
        if (
            r.clamp_mode is ClampMode.STICK
            and friction.mu_clamp > lim.ratio
            and target - r.values["dl_B"] <= lim.dl_limit(channel)
        ):
            # no step can get there: shorter than the taut string with B holding at any force
            exc = StepperError("", state, list(results), list(events))
            _beyond_taut_string(exc, channel, friction, float(target))
            exc.args = (
                f"input Delta_l_A = {float(target):.10g} cannot be reached from {state.input:.10g}{exc}",
            )
            raise exc
        try:
            out = st.step(state, float(target))
        except StepperError as exc:
            exc.results = results + exc.results
            exc.events = events + exc.events
            _beyond_taut_string(exc, channel, friction, float(target))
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


def _beyond_taut_string(exc: StepperError, channel: Channel, friction: Friction, target: float) -> None:
    """Say so when a displacement-controlled input asks, with B stuck, for a Delta_l the rod
    cannot reach: it is never shorter than the taut string from A to B (docs/model.md, "No
    maximal insertion: the clamp ratio at large force"), so Delta_l > length - s_B0. If moreover
    mu_B exceeds the limit cot(alpha) of |P_B|/|Q_B| under tension, B does not slip at any force
    either: no equilibrium exists and the error's kind becomes "no_equilibrium"."""
    r = exc.state.result
    if r.clamp_mode is not ClampMode.STICK:
        return
    lim = tension_limit(channel)
    wanted = target - r.values["dl_B"]
    floor = lim.dl_limit(channel)
    if wanted > floor:
        if r.values["F_A"] < 0 and wanted < r.values["dl"]:
            # reachable, but the force grows without bound as Delta_l approaches the bound
            exc.args = (
                f"{exc}; this input asks for Delta_l = {wanted:.6g}, {wanted - floor:.3g} above the "
                f"taut-string bound {floor:.6g} that the rod (B stuck) approaches only as |F_A| -> oo "
                f"(|F_A| = {-r.values['F_A']:.4g} at the last equilibrium)",
            )
        return
    holds = friction.mu_clamp > lim.ratio
    exc.args = (
        f"{exc}; with B stuck the rod cannot be shorter than the taut string from A to B "
        f"(Delta_l > {floor:.6g}) and this input asks for Delta_l = {wanted:.6g}"
        + (
            f"; mu_B = {friction.mu_clamp:.6g} exceeds the limit cot(alpha) = {lim.ratio:.6g} of "
            "|P_B|/|Q_B| under tension, so B does not slip either: no equilibrium exists"
            if holds
            else f"; B slips first, at a force beyond reach (mu_B below the limit {lim.ratio:.6g})"
        ),
    )
    if holds:
        exc.kind = "no_equilibrium"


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
