"""Friction calibration: fit mu_l and mu_B (and EI) to a measured history by least squares.

The measured input Delta_l_A(t) is replayed through the model in displacement control
(:func:`~elastica_nlp.drivers.paths.displacement_history`, every transition located), and the parameters are
chosen to minimise the weighted sum of squares of the measured minus the modelled outputs,
Delta_l_B(t) and/or F_A(t). The Jacobian of the residuals is the path's sensitivities
(:func:`~elastica_nlp.studies.sensitivity.path_sensitivities`): exact derivatives of the discretised model,
including what the history carries (the stuck output, the slip of a rolling contact) and the moving
transitions, so no finite differences are taken. :func:`scipy.optimize.least_squares` (trust-region
reflective, within the bounds mu >= 0, EI > 0) does the fit.

**Confidence intervals** (``level``, default 95 %) are those of the linearised model at the optimum:
covariance s^2 (J^T J)^-1 with J the Jacobian of the weighted residuals and s^2 = RSS/(n - k) the
residual variance, and Student's t with n - k degrees of freedom. Assumptions: the model is right
(the channel, EI and the unit scales are known, the rod starts unloaded), the measurement errors are
independent, zero-mean, Gaussian, with one variance per output (estimated from the residuals, or
``sigma`` given), the input Delta_l_A is exact, and the residuals are close to linear in the
parameters over the interval (they are piecewise smooth: a transition that passes a sample makes a
kink). An estimate at a bound (mu = 0) has no such interval.

**Identifiability** is read off the numbers: a parameter whose Jacobian column is (numerically) zero
-- a 100 % change moves the fit by less than 1e-6 standard deviations -- is not identifiable from these
data; nor are parameters whose normalised columns are (nearly) collinear. Each raises a
:class:`NonIdentifiableWarning` and is reported with ``identifiable = False`` and no interval (its value
is where the fit left it, which is no estimate; the intervals of the others are conditional on it).
The warning says why where the fitted path shows it: clamp B never slips (a stroke too short: nothing
about mu_B), the rod never touches a wall, or its contacts only roll (nothing about mu_l).

The module :mod:`elastica_nlp.studies.calibrate` is shadowed by the function :func:`calibrate` in the package
namespace: import its other names with ``from elastica_nlp.studies.calibrate import synthetic_measurements``.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np
from scipy import stats
from scipy.optimize import least_squares

from .._validate import check_callable, check_count, check_instance, check_optional, check_range
from ..channels import Channel
from ..drivers.paths import Path, displacement_history
from ..files.io import write_csv, write_json
from ..mechanics.equilibrium import EquilibriumError
from ..mechanics.patterns import ClampMode, Contact, WallMode
from ..model.inputs import MAX_MU_WALL, Discretisation, Friction, SolverOptions
from ..model.units import PhysicalSetup
from ..stepping.stepper import StepperError
from .measurements import Measurements, MeasurementsError, read_measurements
from .sensitivity import PathSensitivity, path_sensitivities

__all__ = [
    "Calibration",
    "CalibrationError",
    "NonIdentifiableWarning",
    "FIT_PARAMETERS",
    "calibrate",
    "model_history",
    "plot_calibration",
    "synthetic_measurements",
]

#: Parameters :func:`calibrate` can fit (EI only from SI forces).
FIT_PARAMETERS = ("mu_wall", "mu_clamp", "EI")
_UNITS = {"mu_wall": "dimensionless", "mu_clamp": "dimensionless", "EI": "N m^2"}
#: a 100 % change of a parameter moving the fit by less than this many standard deviations: not identifiable
_NULL_COLUMN = 1e-6
#: smallest/largest singular value of the normalised Jacobian below this: collinear parameters
_COLLINEAR = 1e-6
_MU_MAX = 20.0

Progress = Callable[[str], None] | None


class NonIdentifiableWarning(UserWarning):
    """A parameter cannot be determined from the data given (see :attr:`Calibration.identifiable`)."""


class CalibrationError(RuntimeError):
    """The model cannot follow the measured history (at the initial guess, or at the estimate)."""


def model_history(
    channel: Channel,
    friction: Friction,
    dl_A: Sequence[float] | np.ndarray,
    *,
    discretisation: Discretisation | None = None,
    options: SolverOptions | None = None,
    progress: Progress = None,
) -> tuple[Path, np.ndarray]:
    """The model's path through the input samples ``dl_A`` [r_o], and each sample's equilibrium.

    Returns the :class:`~elastica_nlp.drivers.paths.Path` (from the unloaded rod at Delta_l_A = 0) and the
    index into ``path.results`` of the equilibrium at each sample (a sample equal to the one before it
    shares its equilibrium).
    """
    u = np.asarray(dl_A, dtype=float)
    marks: list[int] = []
    path = displacement_history(
        channel,
        friction,
        u,
        discretisation=discretisation,
        options=options,
        progress=progress,
        on_step=lambda p: marks.append(len(p.results) - 1),
    )
    # displacement_history skips a sample equal to the current input and reports every other one
    idx = np.empty(u.size, dtype=int)
    current, last, k = path.results[0].value, 0, 0
    for i, target in enumerate(u):
        if target != current:
            last, k = marks[k], k + 1
            current = path.results[last].value
        idx[i] = last
    if k != len(marks) or any(path.results[j].value != target for j, target in zip(idx, u, strict=True)):
        raise CalibrationError("the model's equilibria could not be matched to the input samples")
    return path, idx


def synthetic_measurements(
    channel: Channel,
    friction: Friction,
    dl_A: Sequence[float] | np.ndarray,
    *,
    outputs: Sequence[str] = ("dl_B", "F_A"),
    noise: dict[str, float] | None = None,
    seed: int = 0,
    setup: PhysicalSetup | None = None,
    t: Sequence[float] | np.ndarray | None = None,
    discretisation: Discretisation | None = None,
    options: SolverOptions | None = None,
) -> Measurements:
    """A history the model predicts, with Gaussian noise: to test a calibration or plan an experiment.

    Parameters
    ----------
    channel, friction
        The model (the "truth").
    dl_A : array
        Input samples, in the units of the result: [r_o] without ``setup``, [m] with it.
    outputs : sequence of {'dl_B', 'F_A'}
        The outputs to "measure".
    noise : dict, optional
        Standard deviation of the independent Gaussian noise added to each output, in the result's
        units ([r_o] and [EI/r_o^2], or [m] and [N]); default none.
    seed : int
        Seed of :func:`numpy.random.default_rng`.
    setup : PhysicalSetup, optional
        Make the history SI (lengths times r_o, forces times EI/r_o^2).
    """
    outputs = tuple(outputs)
    for q in outputs:
        if q not in ("dl_B", "F_A"):
            raise ValueError(f"outputs must be among 'dl_B', 'F_A', got {q!r}")
    noise = dict(noise or {})
    for q in noise:
        if q not in outputs:
            raise ValueError(f"noise given for {q!r}, which is not among the outputs {outputs}")
    L, Fs = (1.0, 1.0) if setup is None else (setup.r_o, setup.force_scale)
    u = np.asarray(dl_A, dtype=float)
    path, idx = model_history(channel, friction, u / L, discretisation=discretisation, options=options)
    rng = np.random.default_rng(seed)
    vals = {}
    for q in ("dl_B", "F_A"):
        if q not in outputs:
            continue
        scale = L if q == "dl_B" else Fs
        clean = np.array([path.results[j].values[q] for j in idx]) * scale
        sd = noise.get(q, 0.0)
        vals[q] = clean + (rng.normal(0.0, sd, clean.size) if sd > 0 else 0.0)
    units = "dimensionless" if setup is None else "SI"
    times = None if t is None else np.asarray(t, dtype=float)
    return Measurements(
        dl_A=u, dl_B=vals.get("dl_B"), F_A=vals.get("F_A"), t=times, units=units, source="synthetic"
    )


@dataclass
class _Eval:
    theta: np.ndarray
    path: Path | None
    idx: np.ndarray | None
    pred: dict[str, np.ndarray]
    error: str = ""


class _Model:
    """Predictions and their Jacobian, in the data's units, for the fitted parameter vector."""

    def __init__(self, meas, channel, setup, initial: Friction, fit, disc, opts, progress) -> None:
        self.meas, self.channel, self.setup = meas, channel, setup
        self.fit = fit
        self.base = initial
        self.disc, self.opts, self.progress = disc, opts, progress
        self.u = meas.dimensionless_input(setup)
        self.si = meas.units == "SI"
        self.L = setup.r_o if self.si else 1.0
        self.r_o2 = setup.r_o**2 if self.si else 1.0
        self.EI0 = setup.EI if self.si else 1.0
        self.obs = {q: np.flatnonzero(np.isfinite(getattr(meas, q))) for q in meas.outputs}
        #: (mu_wall, mu_clamp) -> (path, sample indices), or the reason the history failed
        self.histories: dict[tuple[float, float], tuple[Path, np.ndarray] | str] = {}
        self.sensitivities: dict[tuple[float, float], PathSensitivity] = {}
        self.evaluations = 0

    def friction(self, theta) -> Friction:
        kw = self.base.to_dict()
        for name, v in zip(self.fit, theta, strict=True):
            if name != "EI":
                kw[name] = float(v)
        return Friction(**kw)

    def EI(self, theta) -> float:
        return float(theta[self.fit.index("EI")]) if "EI" in self.fit else self.EI0

    def evaluate(self, theta) -> _Eval:
        """The predictions at ``theta``; the history is solved once per friction pair (EI only
        scales the forces)."""
        theta = np.array(theta, dtype=float)
        fr = self.friction(theta)
        key = (fr.mu_wall, fr.mu_clamp)
        if key not in self.histories:
            self.evaluations += 1
            # a history of thousands of samples takes minutes: its samples as the bar's state
            advance = getattr(self.progress, "advance", None)
            step = None
            if advance is not None:
                k = self.evaluations

                def step(msg: str) -> None:
                    advance(0, state=f"history {k}: {msg}")

            try:
                self.histories[key] = model_history(
                    self.channel, fr, self.u, discretisation=self.disc, options=self.opts, progress=step
                )
            except (StepperError, EquilibriumError, ValueError) as exc:
                self.histories[key] = " ".join(str(exc).split())
            if self.progress:
                state = "ok" if isinstance(self.histories[key], tuple) else "model failed"
                vals = ", ".join(f"{n} = {v:.6g}" for n, v in zip(self.fit, theta, strict=True))
                self.progress(f"calibration: history {self.evaluations}: {vals} ({state})")
        h = self.histories[key]
        if isinstance(h, str):
            return _Eval(theta, None, None, {}, h)
        path, idx = h
        Fs = self.EI(theta) / self.r_o2
        pred = {
            "dl_B": np.array([path.results[j].values["dl_B"] for j in idx]) * self.L,
            "F_A": np.array([path.results[j].values["F_A"] for j in idx]) * Fs,
        }
        return _Eval(theta, path, idx, pred)

    def jacobian(self, ev: _Eval) -> dict[str, np.ndarray]:
        """d(prediction)/d(theta) at every sample, per output (data units)."""
        assert ev.path is not None and ev.idx is not None
        mus = [n for n in self.fit if n != "EI"]
        n = self.u.size
        out = {q: np.zeros((n, len(self.fit))) for q in ("dl_B", "F_A")}
        if mus:
            fr = self.friction(ev.theta)
            key = (fr.mu_wall, fr.mu_clamp)
            if key not in self.sensitivities:
                self.sensitivities[key] = path_sensitivities(ev.path, mus, inputs=self.u)
            sens = self.sensitivities[key]
            Fs = self.EI(ev.theta) / self.r_o2
            for j, name in enumerate(self.fit):
                if name == "EI":
                    continue
                jj = mus.index(name)
                out["dl_B"][:, j] = sens.derivatives["dl_B"][ev.idx, jj] * self.L
                out["F_A"][:, j] = sens.derivatives["F_A"][ev.idx, jj] * Fs
        if "EI" in self.fit:
            j = self.fit.index("EI")
            out["F_A"][:, j] = ev.pred["F_A"] / self.EI(ev.theta)  # F [N] = F_dimensionless EI / r_o^2
        for q, J in out.items():
            if q in self.obs and not np.all(np.isfinite(J[self.obs[q]])):
                raise CalibrationError(f"the sensitivities of {q} are not available at every sample")
        return out


def _weights_from_data(meas: Measurements) -> dict[str, float]:
    """A first scale per output (its RMS): makes outputs in different units commensurate."""
    out = {}
    for q in meas.outputs:
        v = getattr(meas, q)
        rms = float(np.sqrt(np.nanmean(v**2)))
        out[q] = rms if rms > 0 else 1.0
    return out


def _check_fit(fit, meas: Measurements, setup) -> tuple[str, ...]:
    if isinstance(fit, str) or not isinstance(fit, Sequence):
        raise TypeError(
            f"fit must be a sequence of parameter names such as ('mu_wall', 'mu_clamp'), got {fit!r}"
        )
    fit = tuple(fit)
    if not fit:
        raise ValueError(f"fit must name at least one of {', '.join(FIT_PARAMETERS)}")
    for n in fit:
        if n not in FIT_PARAMETERS:
            raise ValueError(f"cannot fit {n!r}: expected some of {', '.join(FIT_PARAMETERS)}")
    if len(set(fit)) != len(fit):
        raise ValueError(f"fit must not repeat a name, got {fit!r}")
    if "EI" in fit:
        if meas.units != "SI" or setup is None:
            raise ValueError(
                "EI can be fitted only from SI data with forces (F_A_N) and a PhysicalSetup: in "
                "dimensionless units the forces are already divided by EI/r_o^2"
            )
        if "F_A" not in meas.outputs:
            raise ValueError(
                "EI can be fitted only when forces are measured: Delta_l_B does not depend on EI"
            )
    return fit


@dataclass(frozen=True, eq=False)
class Calibration:
    """The result of :func:`calibrate`.

    Attributes
    ----------
    parameters : tuple of str
        The fitted parameters (``mu_wall``, ``mu_clamp``, ``EI``), units in ``units``.
    estimate, initial : dict
        The least-squares estimate and the starting values.
    std_error : dict
        Standard error of each estimate (None where not identifiable or at a bound).
    ci : dict
        (low, high) confidence interval at ``level`` (None where not identifiable or at a bound).
    identifiable : dict of bool
        False where the data do not determine the parameter (see :class:`NonIdentifiableWarning`).
    warnings : tuple of str
        Every warning issued, in words.
    fitted, residuals : dict of str to numpy.ndarray
        The model at the estimate and measured minus fitted, per output, at every sample, in the data's
        units (NaN where a sample was not measured).
    sigma : dict of str to float
        The noise standard deviation per output used as weight (data units): given, or estimated from
        the residuals.
    rss, dof, residual_variance : float, int, float
        Weighted residual sum of squares, degrees of freedom (measured values less identifiable
        parameters), and s^2 = rss / dof (about 1 when ``sigma`` describes the noise).
    covariance : numpy.ndarray
        Covariance of the estimates (k x k; NaN rows and columns for the non-identifiable ones).
    singular_values : numpy.ndarray
        Of the Jacobian with each column scaled by its parameter's size and divided by s: the
        information the data hold about each direction in parameter space (0: none).
    path : Path
        The model's path at the estimate.
    """

    parameters: tuple[str, ...]
    estimate: dict[str, float]
    initial: dict[str, float]
    std_error: dict[str, float | None]
    ci: dict[str, tuple[float, float] | None]
    level: float
    identifiable: dict[str, bool]
    warnings: tuple[str, ...]
    units: dict[str, str]
    measurements: Measurements
    fitted: dict[str, np.ndarray]
    residuals: dict[str, np.ndarray]
    sigma: dict[str, float]
    sigma_estimated: bool
    rss: float
    dof: int
    residual_variance: float
    covariance: np.ndarray
    singular_values: np.ndarray
    histories_solved: int  # model evaluations: the measured history solved once per (mu_l, mu_B)
    success: bool
    message: str
    path: Path
    channel: Channel
    setup: PhysicalSetup | None

    @property
    def friction(self) -> Friction:
        """The fitted friction coefficients (the others as given)."""
        return self.path.friction

    def to_dict(self) -> dict:
        """A JSON-ready summary (no arrays but the residual statistics)."""
        m = self.measurements
        return {
            "parameters": list(self.parameters),
            "estimate": self.estimate,
            "initial": self.initial,
            "std_error": self.std_error,
            "ci": {k: (None if v is None else list(v)) for k, v in self.ci.items()},
            "level": self.level,
            "identifiable": self.identifiable,
            "units": self.units,
            "warnings": list(self.warnings),
            "covariance": self.covariance.tolist(),
            "singular_values": self.singular_values.tolist(),
            "data": {
                "source": m.source,
                "units": m.units,
                "samples": m.n,
                "outputs": {
                    q: {
                        "column": m.column(q),
                        "unit": m.unit(q),
                        "measured": int(np.sum(np.isfinite(getattr(m, q)))),
                    }
                    for q in m.outputs
                },
            },
            "sigma": self.sigma,
            "sigma_estimated": self.sigma_estimated,
            "rss": self.rss,
            "dof": self.dof,
            "residual_variance": self.residual_variance,
            "rms_residual": {q: float(np.sqrt(np.nanmean(self.residuals[q] ** 2))) for q in m.outputs},
            "histories_solved": self.histories_solved,
            "success": self.success,
            "message": self.message,
            "channel": self.channel.record(),
            "friction": self.friction.to_dict(),
            "setup": None
            if self.setup is None
            else {"r_o_m": self.setup.r_o, "r_i_m": self.setup.r_i, "EI_N_m2": self.setup.EI},
            "clamp_B_slips": any(r.clamp_mode is not ClampMode.STICK for r in self.path.results),
        }

    def rows(self) -> tuple[list[dict], list[str]]:
        """The residual table: one row per sample, measured, fitted and residual per output."""
        m = self.measurements
        cols = ["sample"] + ([m.column("t")] if m.t is not None else []) + [m.column("dl_A")]
        for q in m.outputs:
            c = m.column(q)
            cols += [f"{c}_measured", f"{c}_fitted", f"{c}_residual"]
        rows = []
        for i in range(m.n):
            row: dict = {"sample": i, m.column("dl_A"): float(m.dl_A[i])}
            if m.t is not None:
                row[m.column("t")] = float(m.t[i])
            for q in m.outputs:
                c = m.column(q)
                row[f"{c}_measured"] = float(getattr(m, q)[i])
                row[f"{c}_fitted"] = float(self.fitted[q][i])
                row[f"{c}_residual"] = float(self.residuals[q][i])
            rows.append(row)
        return rows, cols

    def write(self, out: str | os.PathLike, stem: str = "calibration") -> list[str]:
        """Write ``<stem>.json`` (summary), ``<stem>.csv`` (residuals) and ``<stem>.png`` (measured
        against fitted) into the folder ``out``; returns the file names relative to ``out`` (as the
        ``"files"`` of the command's summary list them: the folder can be moved or renamed)."""
        out = FsPath(out)
        rows, cols = self.rows()
        names = [f"{stem}.json", f"{stem}.csv", f"{stem}.png"]
        write_json(out / names[0], self.to_dict())
        write_csv(out / names[1], rows, cols)
        plot_calibration(self, out / names[2])
        return names


def _reasons(path: Path, outputs: tuple[str, ...]) -> dict[str, str]:
    """What the fitted path shows about why a parameter cannot matter (for the warnings' wording)."""
    rs = path.results
    slips = any(r.clamp_mode is not ClampMode.STICK for r in rs)
    contact = any(r.pattern.contact is not Contact.NONE for r in rs)
    slides = any(r.pattern.contact is not Contact.NONE and r.wall_mode is not WallMode.ROLL for r in rs)
    out = {}
    if not slips:
        out["mu_clamp"] = (
            "clamp B never slips along the fitted history (the stroke is too short to make it slip): the "
            "data show only that mu_B is large enough for B to hold over this stroke"
        )
        if outputs == ("dl_B",):
            out["mu_wall"] = (
                "clamp B never slips, so the output end stays at Delta_l_B = 0 whatever the friction"
            )
            out["mu_clamp"] += "; the output end stays at Delta_l_B = 0"
    if "mu_wall" not in out:
        if not contact:
            out["mu_wall"] = "the rod never touches a wall along the fitted history"
        elif not slides:
            out["mu_wall"] = "the wall contacts only roll along the fitted history (no sliding friction)"
    return out


def calibrate(
    data: str | os.PathLike | Measurements,
    channel: Channel,
    *,
    setup: PhysicalSetup | None = None,
    initial: Friction | None = None,
    fit: Sequence[str] = ("mu_wall", "mu_clamp"),
    sigma: dict[str, float] | None = None,
    level: float = 0.95,
    max_nfev: int = 30,
    discretisation: Discretisation | None = None,
    options: SolverOptions | None = None,
    progress: Progress = None,
) -> Calibration:
    """Fit the friction coefficients (and optionally EI) to a measured input/output history.

    Parameters
    ----------
    data : path or Measurements
        A CSV file in the format of :mod:`elastica_nlp.studies.measurements` (columns ``dl_A`` with ``dl_B``
        and/or ``F_A``, dimensionless; or ``dl_A_m``, ``dl_B_m``, ``F_A_N`` in SI), or the values.
    channel : Channel
        The channel the rod runs in (dimensionless; for SI data its eta must be r_i/r_o of ``setup``).
    setup : PhysicalSetup, optional
        r_o [m], r_i [m] and EI [N m^2]: required for SI data (EI is the starting value when fitted).
    initial : Friction, optional
        Starting values of mu_l and mu_B, and the value of one not fitted. Default
        ``Friction(mu_wall=0.5, mu_clamp=1.0)`` (the paper's values).
    fit : sequence of str
        The parameters to fit, among ``mu_wall``, ``mu_clamp`` and ``EI`` (``EI`` only with SI forces).
    sigma : dict, optional
        Known noise standard deviation per output, ``{"dl_B": ..., "F_A": ...}`` in the data's units.
        Default: estimated from the residuals (with two outputs, a first fit weighted by each output's
        RMS, then a second weighted by each output's residual RMS).
    level : float
        Confidence level of the intervals, in (0, 1).
    max_nfev : int
        Most model evaluations per least-squares pass (each one re-solves the whole history).
    discretisation, options
        Grid and solver settings of the model.
    progress : callable, optional
        Called with one line per model evaluation.

    Returns
    -------
    Calibration
        Estimates, standard errors, confidence intervals, identifiability, fitted outputs and
        residuals; ``.write(out)`` saves JSON, CSV and a PNG of measured against fitted.

    Raises
    ------
    MeasurementsError
        The data cannot be used (a ``ValueError`` naming the file, line and column).
    CalibrationError
        The model cannot follow the history at the initial guess, or fewer samples than parameters.

    Warns
    -----
    NonIdentifiableWarning
        For each parameter the data do not determine.
    """
    check_instance("channel", channel, Channel, "e.g. CircularChannel.from_degrees(150, 0.8)")
    setup = check_optional("setup", setup, PhysicalSetup, "r_o, r_i [m] and EI [N m^2]")
    initial = check_optional("initial", initial, Friction, "e.g. Friction(0.5, 1.0)") or Friction(0.5, 1.0)
    disc = check_optional("discretisation", discretisation, Discretisation)
    opts = check_optional("options", options, SolverOptions)
    level = check_range("level", level, 0.0, 1.0, "dimensionless, e.g. 0.95")
    max_nfev = check_count("max_nfev", max_nfev, 1)
    check_callable("progress", progress)
    meas = data if isinstance(data, Measurements) else read_measurements(data)
    if meas.units == "SI" and setup is None:
        raise MeasurementsError(
            f"{meas.source} is in SI units: give the PhysicalSetup (r_o, r_i [m], EI [N m^2]) to make it "
            "dimensionless"
        )
    if meas.units == "dimensionless" and setup is not None:
        raise ValueError(
            f"{meas.source} is dimensionless (columns dl_A, dl_B, F_A): a PhysicalSetup applies to SI data "
            "(dl_A_m, dl_B_m, F_A_N) only"
        )
    if (
        setup is not None
        and "eta" in channel.paper_fields
        and not math.isclose(channel.paper_fields["eta"], setup.eta, rel_tol=1e-9)
    ):
        raise ValueError(
            f"the channel's eta = {channel.eta:g} differs from r_i/r_o = {setup.eta:g} of the setup"
        )
    fit = _check_fit(fit, meas, setup)
    sig = dict(sigma or {})
    for q, v in sig.items():
        if q not in meas.outputs:
            raise ValueError(
                f"sigma given for {q!r}, which is not a measured output ({', '.join(meas.outputs)})"
            )
        check_range(f"sigma[{q!r}]", v, 0.0, math.inf, meas.unit(q))

    model = _Model(meas, channel, setup, initial, fit, disc, opts, progress)
    # EI starts from the setup's (_check_fit has made sure there is one when EI is fitted)
    start = {"mu_wall": initial.mu_wall, "mu_clamp": initial.mu_clamp, "EI": setup.EI if setup else math.nan}
    theta0 = np.array([start[n] for n in fit])
    ev0 = model.evaluate(theta0)
    if ev0.path is None:
        raise CalibrationError(
            f"the model cannot follow the measured history at the initial guess: {ev0.error}"
        )
    n_obs = sum(idx.size for idx in model.obs.values())
    k = len(fit)
    if n_obs <= k:
        raise CalibrationError(
            f"{n_obs} measured values cannot determine {k} parameters (need more than {k})"
        )

    lb = np.array([0.0 if n != "EI" else 1e-6 * theta0[i] for i, n in enumerate(fit)])
    ub = np.array([{"mu_wall": min(_MU_MAX, MAX_MU_WALL), "mu_clamp": _MU_MAX}.get(n, np.inf) for n in fit])
    x_scale = np.array([1.0 if n != "EI" else theta0[i] for i, n in enumerate(fit)])

    def residuals(ev: _Eval, w: dict[str, float]) -> np.ndarray:
        return np.concatenate(
            [(getattr(meas, q)[model.obs[q]] - ev.pred[q][model.obs[q]]) / w[q] for q in meas.outputs]
        )

    def run(w: dict[str, float], start: np.ndarray):
        best = {"cost": math.inf}

        def fun(theta):
            ev = model.evaluate(theta)
            if ev.path is None:
                # a trial point where the history cannot be followed: a large residual, so that the trust
                # region rejects the step and shrinks (an accepted point is always a computed one)
                return np.full(n_obs, 1e3 * math.sqrt(max(best["cost"], 1.0) * 2.0 / n_obs))
            r = residuals(ev, w)
            best["cost"] = min(best["cost"], 0.5 * float(r @ r))
            return r

        def jac(theta):
            ev = model.evaluate(theta)
            if ev.path is None:
                return np.zeros((n_obs, k))
            J = model.jacobian(ev)
            # residual = measured - model
            return -np.concatenate([J[q][model.obs[q]] / w[q] for q in meas.outputs])

        return least_squares(
            fun, start, jac=jac, bounds=(lb, ub), x_scale=x_scale, method="trf", max_nfev=max_nfev
        ), jac

    estimated = not all(q in sig for q in meas.outputs)
    if not estimated:
        w = {q: float(sig[q]) for q in meas.outputs}
        res, jac = run(w, theta0)
    elif len(meas.outputs) == 1:
        # one output: its weight does not move the estimate; the noise level is s from the residuals
        w = {meas.outputs[0]: 1.0}
        res, jac = run(w, theta0)
    else:
        w = _weights_from_data(meas)
        first, _ = run(w, theta0)
        ev1 = model.evaluate(first.x)
        w = {}
        for q in meas.outputs:
            i = model.obs[q]
            rq = getattr(meas, q)[i] - ev1.pred[q][i]
            rms = float(np.sqrt(np.mean(rq**2) * n_obs / max(n_obs - k, 1)))
            w[q] = rms if rms > 0 else _weights_from_data(meas)[q] * 1e-12
        res, jac = run(w, first.x)

    ev = model.evaluate(res.x)
    if ev.path is None:
        raise CalibrationError(f"the model cannot follow the history at the estimate: {ev.error}")
    r = residuals(ev, w)
    J = jac(res.x)
    return _assess(res, ev, r, J, model, meas, fit, theta0, lb, ub, w, estimated, level, channel, setup)


def _assess(
    res, ev, r, J, model, meas, fit, theta0, lb, ub, w, estimated, level, channel, setup
) -> Calibration:
    """Statistics at the optimum: identifiability, covariance and intervals."""
    n, k = J.shape
    dof = n - k
    rss = float(r @ r)
    s2 = rss / dof if dof > 0 else math.nan
    s = math.sqrt(s2) if s2 > 0 else 1.0
    theta = res.x
    scale = np.array(
        [
            max(abs(v), 1.0) if name != "EI" else max(abs(v), theta0[i])
            for i, (name, v) in enumerate(zip(fit, theta, strict=True))
        ]
    )
    Jn = J * scale / s  # residual change, in standard deviations, per 100 % change of each parameter
    col = np.linalg.norm(Jn, axis=0)
    sv = np.linalg.svd(Jn, compute_uv=False) if Jn.size else np.zeros(0)
    reasons = _reasons(ev.path, meas.outputs)
    msgs: list[str] = []
    ident = {name: bool(col[j] >= _NULL_COLUMN) for j, name in enumerate(fit)}
    for j, name in enumerate(fit):
        if not ident[name]:
            why = reasons.get(name, "")
            msgs.append(
                f"{name} is not identifiable from these data: the residuals do not depend on it (a 100 % "
                f"change moves the fit by {col[j]:.2g} standard deviations)"
                + (f"; {why}" if why else "")
                + f"; its value {theta[j]:.6g} is where the fit left it, not an estimate"
            )
    keep = [j for j, name in enumerate(fit) if ident[name]]
    if len(keep) > 1:
        Jk = Jn[:, keep] / col[keep]
        _, sk, vt = np.linalg.svd(Jk, full_matrices=False)
        if sk[-1] < _COLLINEAR * sk[0]:
            v = vt[-1]
            involved = [fit[keep[i]] for i in range(len(keep)) if abs(v[i]) > 0.1]
            for name in involved:
                ident[name] = False
            msgs.append(
                f"{', '.join(involved)} are not separately identifiable from these data: only a combination "
                f"is determined (normalised singular values {sk[0]:.3g} and {sk[-1]:.3g})"
            )
            keep = [j for j in keep if ident[fit[j]]]
    # the parameters the data determine use up the degrees of freedom (n - rank of the Jacobian)
    dof = n - len(keep)
    s2 = rss / dof if dof > 0 else math.nan
    cov = np.full((k, k), np.nan)
    se: dict[str, float | None] = dict.fromkeys(fit)
    ci: dict[str, tuple[float, float] | None] = dict.fromkeys(fit)
    if keep and dof > 0:
        Jk = J[:, keep]
        ck = s2 * np.linalg.inv(Jk.T @ Jk)
        cov[np.ix_(keep, keep)] = ck
        tq = float(stats.t.ppf(0.5 + level / 2, dof))
        for i, j in enumerate(keep):
            name = fit[j]
            at_bound = theta[j] <= lb[j] + 1e-12 or theta[j] >= ub[j] - 1e-12
            if at_bound:
                msgs.append(
                    f"{name} = {theta[j]:.6g} lies at its bound: the linearised interval does not apply there"
                )
                continue
            sej = math.sqrt(ck[i, i])
            se[name] = sej
            ci[name] = (float(theta[j] - tq * sej), float(theta[j] + tq * sej))
            if sej > 0.5 * abs(theta[j]):
                msgs.append(
                    f"{name} is poorly determined: standard error {sej:.3g} is more than half the estimate "
                    f"{theta[j]:.6g} (a longer or larger stroke, or both outputs, would say more)"
                )
    for m in msgs:
        warnings.warn(m, NonIdentifiableWarning, stacklevel=3)
    fitted = {q: ev.pred[q] for q in meas.outputs}
    resid = {q: getattr(meas, q) - ev.pred[q] for q in meas.outputs}
    sigma_used = {q: float(w[q] * (s if estimated and len(meas.outputs) == 1 else 1.0)) for q in meas.outputs}
    return Calibration(
        parameters=fit,
        estimate={name: float(v) for name, v in zip(fit, theta, strict=True)},
        initial={name: float(v) for name, v in zip(fit, theta0, strict=True)},
        std_error=se,
        ci=ci,
        level=level,
        identifiable=ident,
        warnings=tuple(msgs),
        units={name: _UNITS[name] for name in fit},
        measurements=meas,
        fitted=fitted,
        residuals=resid,
        sigma=sigma_used,
        sigma_estimated=estimated,
        rss=rss,
        dof=dof,
        residual_variance=s2,
        covariance=cov,
        singular_values=sv,
        histories_solved=model.evaluations,
        success=bool(res.success),
        message=str(res.message),
        path=ev.path,
        channel=channel,
        setup=setup,
    )


def plot_calibration(cal: Calibration, out_png: str | os.PathLike) -> FsPath:
    """Measured against fitted: per output, its history (measured points, fitted line) and a
    measured-fitted scatter with the identity line. Agg, no pyplot; written atomically."""
    from matplotlib.figure import Figure

    from ..plots.plotting import save_png

    check_instance("cal", cal, Calibration, "from calibrate")
    m = cal.measurements
    qs = m.outputs
    fig = Figure(figsize=(10.0, 3.4 * len(qs)))
    x = m.t if m.t is not None else np.arange(m.n)
    xlabel = "t" if m.t is not None else "sample"
    names = {"dl_B": r"$\Delta l_B$", "F_A": r"$F_A$"}
    for row, q in enumerate(qs):
        unit = m.unit(q)
        meas, fit = getattr(m, q), cal.fitted[q]
        ax = fig.add_subplot(len(qs), 2, 2 * row + 1)
        ax.plot(x, fit, "-", color="tab:blue", label="fitted")
        ax.plot(x, meas, "o", ms=4, color="black", mfc="none", label="measured")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(f"{names[q]} [{unit}]")
        ax.legend(loc="best", fontsize=8)
        ax.grid(alpha=0.3)
        ax2 = fig.add_subplot(len(qs), 2, 2 * row + 2)
        ok = np.isfinite(meas)
        lo, hi = float(min(np.min(meas[ok]), np.min(fit[ok]))), float(max(np.max(meas[ok]), np.max(fit[ok])))
        ax2.plot([lo, hi], [lo, hi], "-", color="0.6", lw=1)
        ax2.plot(fit[ok], meas[ok], "o", ms=4, color="tab:blue")
        ax2.set_xlabel(f"fitted {names[q]} [{unit}]")
        ax2.set_ylabel(f"measured {names[q]} [{unit}]")
        ax2.grid(alpha=0.3)
    parts = []
    for name in cal.parameters:
        est, c = cal.estimate[name], cal.ci[name]
        parts.append(
            f"{name} = {est:.4g}" + (f" [{c[0]:.4g}, {c[1]:.4g}]" if c is not None else " (not identifiable)")
        )
    fig.suptitle(f"{cal.channel.label}: " + ", ".join(parts) + f" ({100 * cal.level:g} % CI)", fontsize=9)
    fig.tight_layout()
    return save_png(fig, out_png)
