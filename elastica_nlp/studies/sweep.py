"""Parameter sweeps (Liu & Chen 2012, Section 6, Figs 9-11) on any executor, saved case by case.

:func:`sweep` runs one kind of computation — the maximal insertion (``"max-insertion"``), a
force-controlled load-unload cycle (``"cycle"``) or a sinusoidal input (``"sinusoid"``) — for
every case of a list: a case sets any of the span angle ``psi_deg``, the radius ratio ``eta``, the
aspect of an elliptic channel ``aspect``, a channel file or description ``channel``, the wall and
clamp friction ``mu_wall`` and ``mu_clamp``, the ``direction`` (push or pull) or the sinusoid's
``amplitude``; the others take their defaults (:data:`DEFAULTS`). :func:`grid_cases` builds the
Cartesian product of value lists, :func:`zip_cases` pairs them element-wise. With
``SweepRun(sensitivities=...)`` every row also holds the derivatives of its results with respect
to the parameters (:mod:`elastica_nlp.studies.sensitivity`), computed in the case's worker from its own
converged path.

Each case is computed from scratch in a single call of its driver, so its row does not depend on
where or after what it ran: a serial run, a process pool and a Dask cluster give the same rows,
bit for bit, returned in the order of the cases. With ``out=FILE`` every finished case is on disk
at once (:mod:`elastica_nlp.studies.sweep_file`); ``resume=True`` keeps those rows and computes the rest.

Examples
--------
>>> from elastica_nlp.studies.sweep import grid_cases, sweep
>>> cases = grid_cases(psi_deg=(120, 150, 165), mu_clamp=(0.3, 1.0))
>>> rows = sweep(cases, run="max-insertion", workers=2, out="results/sweep.jsonl")  # doctest: +SKIP
"""

from __future__ import annotations

import concurrent.futures as cf
import inspect
import itertools
import json
import math
import os
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from .._validate import (
    check_bool,
    check_count,
    check_file_path,
    check_finite,
    check_instance,
    check_optional,
    describe,
    shown,
    shown_key,
)
from ..channels import (
    Channel,
    ChannelError,
    CircularChannel,
    EllipticChannel,
    channel_from_dict,
    load_channel,
)
from ..drivers.paths import load_unload, max_insertion, sinusoid, sinusoid_samples
from ..files.checkpoint import identity
from ..files.datafile import DataFileError, key_difference
from ..files.io import clean
from ..mechanics.equilibrium import EquilibriumError
from ..model.inputs import Discretisation, Friction, SolverOptions
from ..model.units import SI_QUANTITIES, PhysicalSetup
from ..runtime.progress import Progress, as_progress
from ..stepping.events import EventKind
from ..stepping.stepper import StepperError
from .sensitivity import (
    DEFAULT_PARAMETERS,
    PARAMETER_UNITS,
    SensitivityError,
    available_parameters,
    load_unload_sensitivities,
    max_insertion_sensitivities,
    sensitivity_column_names,
    sinusoid_sensitivities,
)
from .sweep_file import SweepFile, sweep_info

__all__ = [
    "CASE_KEYS",
    "DEFAULTS",
    "KINDS",
    "MAX_SWEEP_CASES",
    "check_case_count",
    "SweepRun",
    "columns",
    "grid_cases",
    "normalise_cases",
    "row_problem",
    "run_case",
    "sweep",
    "sweep_info",
    "sweep_max_insertion",
    "zip_cases",
]

#: what a sweep can compute, and the driver of each
KINDS = {"max-insertion": max_insertion, "cycle": load_unload, "sinusoid": sinusoid}
#: the keys a case may set, in the order of :func:`grid_cases`
CASE_KEYS = ("psi_deg", "eta", "aspect", "channel", "mu_wall", "mu_clamp", "direction", "amplitude")
#: the value of a key a case does not set (aspect None: the paper's circular channel)
DEFAULTS: dict[str, Any] = {
    "psi_deg": 150.0,
    "eta": 0.8,
    "aspect": None,
    "channel": None,
    "mu_wall": 0.5,
    "mu_clamp": 1.0,
    "direction": "push",
    "amplitude": 0.3,
}
#: Most cases of one sweep. A case takes seconds to minutes (a max-insertion on the paper's circle
#: ~5 s on one core, a cycle or a sinusoid several times that): 1e5 cases are about a CPU-month.
#: The sweep file's header lists every case (~130 bytes each, 13 MB at this bound; 132 MB for the
#: 1e6 cases of a 100 x 100 x 100 grid), and the cases are checked in memory before the start.
MAX_SWEEP_CASES = 100_000
#: case keys that only some kinds take
_ONLY = {"direction": ("max-insertion", "cycle"), "amplitude": ("sinusoid",)}

_CASE_COLUMNS = ["index", "channel", "channel_file", "psi_deg", "eta", "aspect", "mu_wall", "mu_clamp"]
_RESULT_COLUMNS = {
    "max-insertion": ["status", "outcome", "dl_max", "F_max", "contact"],
    "cycle": ["status", "outcome", "dl_max", "F_max", "contact", "energy_dissipated"],
    "sinusoid": ["status", "output_top", "output_valley", "lost_motion", "F_A_max", "F_A_min"],
}
#: the results whose derivatives a kind's rows carry with :attr:`SweepRun.sensitivities`
_DIFFERENTIATED = {
    "max-insertion": ("dl_max", "F_max"),
    "cycle": ("dl_max", "F_max"),
    "sinusoid": ("output_top", "output_valley"),
}


def columns(kind: str, sensitivities: bool | Sequence[str] = False) -> list[str]:
    """The columns of a row of a ``kind`` sweep (dimensionless; :func:`sweep` with ``units`` adds
    the SI ones after them).

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    sensitivities : bool or sequence of str
        As :attr:`SweepRun.sensitivities`: with parameters, the derivative columns
        ``d_<result>_d_<parameter>`` and ``sensitivity_error`` come after the results.
    """
    kind = _check_kind(kind)
    own = ["direction"] if kind != "sinusoid" else ["amplitude"]
    derived = _derivative_columns(kind, _sensitivity_names(sensitivities))
    return [
        *_CASE_COLUMNS,
        *own,
        "threshold_mu_clamp",
        *_RESULT_COLUMNS[kind],
        *derived,
        "error_kind",
        "message",
    ]


def _derivative_columns(kind: str, names: tuple[str, ...]) -> list[str]:
    """``d_<result>_d_<parameter>`` for the kind's differentiated results, and ``sensitivity_error``
    (nothing without parameters)."""
    if not names:
        return []
    return [*sensitivity_column_names(names, _DIFFERENTIATED[kind]), "sensitivity_error"]


def _sensitivity_names(value: object) -> tuple[str, ...]:
    """The parameters of a sweep's sensitivities: () off, True the defaults, or the names given."""
    if isinstance(value, bool):
        return DEFAULT_PARAMETERS if value else ()
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise TypeError(
            "sensitivities must be True, False or a sequence of parameter names such as "
            f"('mu_wall', 'eta'), got {describe(value)}"
        )
    names = tuple(value)
    bad = [n for n in names if n not in PARAMETER_UNITS]
    if bad:
        raise ValueError(
            f"sensitivities must be parameter names among {', '.join(PARAMETER_UNITS)}, got {bad[0]!r}"
        )
    if len(set(names)) != len(names):
        raise ValueError(f"sensitivities must not repeat a name, got {names!r}")
    return names


def _check_kind(kind: object) -> str:
    if kind not in KINDS:
        raise ValueError(f"run kind must be one of {', '.join(map(repr, KINDS))}, got {kind!r}")
    return kind  # type: ignore[return-value]


@dataclass(frozen=True)
class SweepRun:
    """What every case of a sweep computes: the kind and the options shared by all cases.

    Parameters
    ----------
    kind : str
        ``"max-insertion"`` (:func:`~elastica_nlp.max_insertion`), ``"cycle"``
        (:func:`~elastica_nlp.load_unload`) or ``"sinusoid"`` (:func:`~elastica_nlp.sinusoid`).
    dF : float
        Force increment [EI/r_o^2] of ``max-insertion`` and ``cycle``, > 0.
    F_limit : float, optional
        Cap on |F_A| [EI/r_o^2] of ``max-insertion`` and ``cycle`` (None: no cap).
    cycles : float
        Periods of a ``sinusoid``, > 0.
    steps_per_quarter : int
        Samples per quarter period of a ``sinusoid``, >= 1.
    discretisation : Discretisation, optional
        The grid (None: the default one).
    options : SolverOptions, optional
        Solver options (None: the defaults).
    sensitivities : bool or sequence of str
        Also the derivatives of every case's results with respect to these parameters
        (:mod:`elastica_nlp.studies.sensitivity`, from the converged equilibria, with the located slip
        of B and every transition on the way): False (default) none; True
        :data:`~elastica_nlp.studies.sensitivity.DEFAULT_PARAMETERS` (``mu_wall``, ``mu_clamp``,
        ``eta``, ``psi``); or names among ``mu_wall``, ``mu_clamp``, ``psi`` [rad],
        ``psi_deg`` [deg], ``eta`` and ``aspect`` (elliptic channels). Every case's channel
        must have them (:func:`~elastica_nlp.studies.sensitivity.available_parameters`; checked by
        :func:`sweep` before any computation). Stored as the tuple of names, () when off.
    """

    kind: str = "max-insertion"
    dF: float = 0.1
    F_limit: float | None = None
    cycles: float = 2.0
    steps_per_quarter: int = 12
    discretisation: Discretisation | None = None
    options: SolverOptions | None = None
    sensitivities: bool | tuple[str, ...] = False

    def __post_init__(self) -> None:
        from ..drivers.paths import _check_force_steps

        _check_kind(self.kind)
        dF, F_limit = _check_force_steps(self.dF, self.F_limit)
        object.__setattr__(self, "dF", dF)
        object.__setattr__(self, "F_limit", F_limit)
        sinusoid_samples(self.cycles, self.steps_per_quarter)  # checks both, with their units
        object.__setattr__(self, "cycles", float(self.cycles))
        object.__setattr__(
            self, "steps_per_quarter", check_count("steps_per_quarter", self.steps_per_quarter, 1)
        )
        check_optional("discretisation", self.discretisation, Discretisation)
        check_optional("options", self.options, SolverOptions)
        object.__setattr__(self, "sensitivities", _sensitivity_names(self.sensitivities))

    def driver_kwargs(self) -> dict:
        """The driver's keyword arguments that every case shares."""
        own = (
            {"dF": self.dF, "F_limit": self.F_limit}
            if self.kind != "sinusoid"
            else {"cycles": self.cycles, "steps_per_quarter": self.steps_per_quarter}
        )
        return {**own, "discretisation": self.discretisation, "options": self.options}

    def to_dict(self) -> dict:
        """JSON-ready identity of the run (in the sweep file's header); ``sensitivities`` only when
        on, so that the files of sweeps without them stay resumable."""
        out = {"kind": self.kind, **{k: identity(v) for k, v in self.driver_kwargs().items()}}
        if self.sensitivities:
            out["sensitivities"] = list(self.sensitivities)
        return out


# -- cases ---------------------------------------------------------------------------------------------
def check_case_count(n: int, what: str = "") -> int:
    """``n`` if it is at most :data:`MAX_SWEEP_CASES`, else a one-line ValueError (``what`` says where
    the cases come from)."""
    if n > MAX_SWEEP_CASES:
        raise ValueError(
            f"a sweep takes at most {MAX_SWEEP_CASES} cases, got {n}{f' ({what})' if what else ''}: at "
            "seconds to minutes per case that is months of computing, and the sweep file lists every case; "
            "split it into several sweeps"
        )
    return n


def _value_lists(values: dict) -> dict[str, list]:
    out = {}
    for name in CASE_KEYS:
        if name not in values or values[name] is None:
            continue
        v = values[name]
        if isinstance(v, (str, bytes, dict, os.PathLike)) or not isinstance(v, Iterable):
            raise TypeError(f"{name} must be an iterable of values, e.g. (150.0,), got {describe(v)}")
        out[name] = list(v)
        if not out[name]:
            raise ValueError(f"{name} must have at least one value, got an empty {type(v).__name__}")
    unknown = set(values) - set(CASE_KEYS)
    if unknown:
        raise TypeError(
            f"unknown case key(s) {', '.join(sorted(unknown))}; a case takes {', '.join(CASE_KEYS)}"
        )
    return out


def grid_cases(**values: Iterable | None) -> list[dict]:
    """The Cartesian product of value lists, as a list of cases.

    Parameters
    ----------
    **values : iterable
        Any of :data:`CASE_KEYS` with the values to sweep, e.g. ``psi_deg=(120, 150)`` [deg],
        ``eta=(0.7, 0.8)`` [-], ``aspect=(0.9, 1.1)`` [-], ``channel=("a.toml", "b.toml")``,
        ``mu_wall``, ``mu_clamp`` [-], ``direction=("push", "pull")``, ``amplitude`` [r_o]. A
        key left out (or None) takes its default in :func:`sweep`.

    Returns
    -------
    list of dict
        One dict per combination, the last key varying fastest (keys in :data:`CASE_KEYS` order).
    """
    lists = _value_lists(values)
    names = list(lists)
    n = math.prod(len(v) for v in lists.values())
    check_case_count(n, "the product of " + " x ".join(f"{len(v)} {k}" for k, v in lists.items()))
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*lists.values())]


def zip_cases(**values: Iterable | None) -> list[dict]:
    """Cases from value lists paired element-wise: the i-th case takes the i-th value of every list;
    a list of one value is used for every case. Keys as :func:`grid_cases`.

    Raises
    ------
    ValueError
        Lists of different lengths (other than 1).
    """
    lists = _value_lists(values)
    n = max((len(v) for v in lists.values()), default=0)
    bad = {k: len(v) for k, v in lists.items() if len(v) not in (1, n)}
    if bad:
        raise ValueError(
            f"paired value lists must all have {n} values (or one), got "
            + ", ".join(f"{k}: {m}" for k, m in bad.items())
        )
    check_case_count(n, "paired value lists")
    return [{k: v[i if len(v) > 1 else 0] for k, v in lists.items()} for i in range(n)]


def _channel_of(case: Mapping, where: str) -> tuple[Channel, str | None]:
    """The channel a case describes, and the file it names (if any)."""
    ch = case.get("channel")
    if ch is None:
        psi, eta = case.get("psi_deg", DEFAULTS["psi_deg"]), case.get("eta", DEFAULTS["eta"])
        if case.get("aspect") is None:
            return CircularChannel.from_degrees(psi, eta), None
        return EllipticChannel(psi, eta, case["aspect"]), None
    clash = [k for k in ("psi_deg", "eta", "aspect") if case.get(k) is not None]
    if clash:
        raise ValueError(f"{where}: give the channel either as 'channel' or by {', '.join(clash)}, not both")
    if isinstance(ch, (str, os.PathLike)):
        check_file_path(f"{where}: channel", ch)
        return load_channel(ch), os.fspath(ch)
    if isinstance(ch, Channel):
        return ch, None
    if isinstance(ch, Mapping):
        return channel_from_dict(dict(ch)), None
    raise TypeError(f"{where}: channel must be a TOML file path, a dict or a Channel, got {describe(ch)}")


def normalise_cases(
    cases: Sequence[Mapping],
    kind: str,
    *,
    sensitivities: bool | Sequence[str] = False,
    source: str | None = None,
) -> list[dict]:
    """Validated canonical cases: the channel as its description, friction and the kind's own key.

    Every case is checked here, before any computation (a bad value raises ``ValueError`` naming
    the case, ``cases[i]``, and the value); the canonical form is what the workers rebuild the case
    from and what identifies it in a sweep file. With ``sensitivities`` (as
    :attr:`SweepRun.sensitivities`) every case's channel must have those parameters. ``source``
    names the file the cases were read from (``"cases file 'c.json'"``,
    :func:`elastica_nlp.studies.cases_file.read_cases`): a bad case is then a
    :class:`~elastica_nlp.files.datafile.DataFileError` whose message begins with it.

    Returns
    -------
    list of dict
        ``{"channel": channel.to_dict(), "channel_file": str or None, "mu_wall", "mu_clamp",
        "direction" | "amplitude"}`` per case, plain JSON-ready values.
    """
    kind = _check_kind(kind)
    names = _sensitivity_names(sensitivities)
    if isinstance(cases, (str, bytes, Mapping)) or not isinstance(cases, Sequence):
        raise TypeError(f"cases must be a list of dicts (e.g. from grid_cases), got {describe(cases)}")
    check_case_count(len(cases))
    out = []
    for i, c in enumerate(cases):
        where = f"cases[{i}]"
        try:
            out.append(_normalise_case(c, kind, names, where))
        except ValueError as exc:
            # every message names the case (a constructor's does not know it), and the file
            msg = " ".join(str(exc).split())
            msg = msg if where in msg else f"{where}: {msg}"
            if source is not None:
                raise DataFileError(f"{source}, {msg}") from None
            raise (ChannelError if isinstance(exc, ChannelError) else ValueError)(msg) from None
    return out


def _normalise_case(c: Mapping, kind: str, names: tuple[str, ...], where: str) -> dict:
    """One case of :func:`normalise_cases` (``where`` names it in messages)."""
    check_instance(where, c, Mapping, f"a dict with keys among {', '.join(CASE_KEYS)}")
    unknown = sorted(shown_key(k) for k in set(c) - set(CASE_KEYS))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(unknown)}; a case takes {', '.join(CASE_KEYS)}")
    for key, kinds in _ONLY.items():
        if c.get(key) is not None and kind not in kinds:
            raise ValueError(
                f"{where}: {key} does not apply to a {kind} sweep (only to {' and '.join(kinds)})"
            )
    channel, file = _channel_of(c, where)
    ok = available_parameters(channel)
    missing = [n for n in names if n not in ok]
    if missing:
        raise ValueError(
            f"sensitivities must be parameters of every case's channel: {where} ({channel.label}) has "
            f"no {missing[0]!r}; it takes {', '.join(ok)}"
        )
    try:
        record = channel.to_dict()
    except ValueError as exc:  # a channel of Python callables has no description to send or save
        raise ValueError(
            f"{where}: this channel cannot be swept ({exc}); give it as a TOML file or dict"
        ) from None
    fr = Friction(c.get("mu_wall", DEFAULTS["mu_wall"]), c.get("mu_clamp", DEFAULTS["mu_clamp"]))
    canon: dict = {
        "channel": record,
        "channel_file": file,
        "mu_wall": fr.mu_wall,
        "mu_clamp": fr.mu_clamp,
    }
    if kind == "sinusoid":
        from ..drivers.paths import sinusoid_input

        a = c.get("amplitude", DEFAULTS["amplitude"])
        canon["amplitude"] = float(check_finite("amplitude", a, "r_o"))
        sinusoid_input(canon["amplitude"], 1.0, 1)  # checks the amplitude [r_o] > 0
    else:
        d = c.get("direction", DEFAULTS["direction"])
        if d not in ("push", "pull"):
            raise ValueError(f"{where}: direction must be 'push' or 'pull', got {shown(d)}")
        canon["direction"] = d
    return clean(canon)


# -- one case ------------------------------------------------------------------------------------------
#: CasADi Functions, Ipopt and its MUMPS linear solver are not thread-safe, and the NLPs are cached
#: per process: cases in threads of one process (a thread pool, Dask workers with several threads)
#: run one at a time. Processes each have their own lock and run in parallel.
_CASE_LOCK = threading.Lock()


def run_case(task: dict) -> dict:
    """Compute one case: ``task = {"index": i, "run": SweepRun, "case": canonical case}``.

    Module-level and with plain arguments, so that any executor can send it to another process
    or machine. The channel is rebuilt from its description (in every executor alike, so the
    numbers do not depend on where it runs). A documented failure of the computation
    (:class:`StepperError`, :class:`EquilibriumError`) becomes a row with ``status = "error"``,
    its ``error_kind`` and ``message``; anything else (a bug) is raised.
    """
    run: SweepRun = task["run"]
    case = task["case"]
    channel = channel_from_dict(dict(case["channel"]))
    friction = Friction(case["mu_wall"], case["mu_clamp"])
    row: dict = {"index": task["index"], **_case_fields(case, run.kind, channel)}
    row.update(dict.fromkeys(_RESULT_COLUMNS[run.kind]))
    row.update(dict.fromkeys(_derivative_columns(run.kind, run.sensitivities)))
    row.update(error_kind=None, message=None)
    with _CASE_LOCK:
        try:
            row.update(_compute(run, channel, friction, case))
        except (StepperError, EquilibriumError) as exc:
            row.update(status="error", error_kind=getattr(exc, "kind", type(exc).__name__), message=str(exc))
    return clean(row)


def _case_fields(case: dict, kind: str, channel: Channel) -> dict:
    """The columns of a row that come from its canonical case (``channel`` built from it), in order."""
    rec = case["channel"]
    own = {"direction": case["direction"]} if kind != "sinusoid" else {"amplitude": case["amplitude"]}
    return {
        "channel": channel.kind,
        "channel_file": case["channel_file"],
        "psi_deg": rec.get("psi_deg"),
        "eta": rec.get("eta"),
        "aspect": rec.get("aspect"),
        "mu_wall": case["mu_wall"],
        "mu_clamp": case["mu_clamp"],
        **own,
        "threshold_mu_clamp": channel.clamp_threshold,
    }


def _is_float(v: object, lo: float | None = None) -> bool:
    """A float (the rows hold floats: an integer would print differently), at least ``lo``."""
    return type(v) is float and (lo is None or v >= lo)


#: what each result column of an "ok" row holds (JSON null where it does not apply is checked apart)
_OUTCOMES = ("slips", "slips_at_once", "holds")
_CONTACTS = ("none", "point", "line")


def row_problem(row: dict, case: dict, run: SweepRun) -> str | None:
    """Why ``row`` (read from a sweep file) cannot be the row :func:`run_case` gives for the canonical
    ``case`` under ``run``, or None.

    A row must have the columns of its kind in their order (:func:`columns`), the case's own
    fields as :func:`run_case` writes them (the channel, friction, direction or amplitude, and the
    clamp threshold recomputed from the channel), status ``"ok"`` or ``"error"``, and every result
    of the right type and range: an error row has no results and says why (``error_kind``,
    ``message``); an ok row has an outcome and a contact of the known ones, Delta_l_max >= 0 exactly
    when B slips, finite forces and energies, output amplitudes and lost motion >= 0, F_A_min <= F_A_max,
    derivatives (numbers) only where there is something to differentiate and no
    ``sensitivity_error``. The results' numbers themselves cannot be recomputed without computing
    the case again.
    """
    kind = run.kind
    want = columns(kind, run.sensitivities)
    if list(row) != want:
        return f"not the columns of a {kind} row ({key_difference(row, want) or 'in another order'})"
    expect = clean(_case_fields(case, kind, channel_from_dict(dict(case["channel"]))))
    for k, v in expect.items():
        if json.dumps(row[k]) != json.dumps(v):
            return f"{k} = {json.dumps(row[k])[:60]}, but its case has {json.dumps(v)[:60]}"
    results = _RESULT_COLUMNS[kind][1:]
    derived = _derivative_columns(kind, _sensitivity_names(run.sensitivities))
    if row["status"] == "error":
        filled = [c for c in (*results, *derived) if row[c] is not None]
        if filled:
            return f"a row with status 'error' holds results ({', '.join(filled)})"
        if not (isinstance(row["error_kind"], str) and isinstance(row["message"], str)):
            return "a row with status 'error' must say why (error_kind and message, texts)"
        return None
    if row["status"] != "ok":
        return f"status {json.dumps(row['status'])[:40]}, expected 'ok' or 'error'"
    if row["error_kind"] is not None or row["message"] is not None:
        return "a row with status 'ok' has an error_kind or message"
    bad = _bad_results(row, kind)
    if bad:
        return f"{bad} = {json.dumps(row[bad])[:60]} is not a {kind} result"
    applies = kind == "sinusoid" or row["outcome"] == "slips"
    derivatives = [row[c] for c in derived if c != "sensitivity_error"]
    error = row.get("sensitivity_error")
    ok = all(v is None or _is_float(v) for v in derivatives) and (error is None or isinstance(error, str))
    if derived and (
        not ok or ((not applies or error is not None) and any(v is not None for v in derivatives))
    ):
        return (
            "derivatives must be numbers, and only where there is a result to differentiate and no "
            "sensitivity_error"
        )
    return None


def _bad_results(row: dict, kind: str) -> str | None:
    """The first result column of an ok row of ``kind`` that does not hold what it must, or None."""
    if kind == "sinusoid":
        checks = {
            "output_top": _is_float(row["output_top"], 0.0),
            "output_valley": _is_float(row["output_valley"], 0.0),
            "lost_motion": row["lost_motion"] is None or _is_float(row["lost_motion"], 0.0),
            "F_A_max": _is_float(row["F_A_max"]),
            "F_A_min": _is_float(row["F_A_min"])
            and _is_float(row["F_A_max"])
            and row["F_A_min"] <= row["F_A_max"],
        }
    else:
        slips = row["outcome"] == "slips"
        checks = {
            "outcome": row["outcome"] in _OUTCOMES,
            "dl_max": _is_float(row["dl_max"], 0.0) if slips else row["dl_max"] is None,
            "F_max": _is_float(row["F_max"]),
            "contact": row["contact"] in _CONTACTS and (slips or row["contact"] == "none"),
        }
        if kind == "cycle":
            checks["energy_dissipated"] = _is_float(row["energy_dissipated"])
    return next((k for k, ok in checks.items() if not ok), None)


def _compute(run: SweepRun, channel: Channel, friction: Friction, case: dict) -> dict:
    kw = run.driver_kwargs()
    if run.kind == "max-insertion":
        m = max_insertion(channel, friction, direction=case["direction"], **kw)
        return {
            "status": "ok",
            "outcome": m.outcome,
            "dl_max": m.dl_max,
            "F_max": m.F_max,
            "contact": m.contact_at_protrusion,
            **_derivatives(
                run, m.outcome == "slips", lambda: max_insertion_sensitivities(m, run.sensitivities)
            ),
        }
    if run.kind == "cycle":
        p = load_unload(channel, friction, direction=case["direction"], **kw)
        at_max = next((e.result for e in p.events if e.key.kind is EventKind.MAX_FORCE), None)
        slips = p.meta["outcome"] == "slips"
        return {
            "status": "ok",
            "outcome": p.meta["outcome"],
            "dl_max": abs(p.meta["dl_max"]) if slips else None,
            "F_max": p.meta["F_max"],
            "contact": at_max.pattern.contact.value if (slips and at_max is not None) else "none",
            "energy_dissipated": p.input_work,
            **_derivatives(run, slips, lambda: load_unload_sensitivities(p, run.sensitivities)),
        }
    p = sinusoid(channel, friction, amplitude=case["amplitude"], **kw)
    s = p.summary()
    lost = s["lost_motion"]
    F = p.column("F_A")
    return {
        "status": "ok",
        "output_top": s["output_top"],
        "output_valley": s["output_valley"],
        "lost_motion": lost[0]["travel"] if lost else None,
        "F_A_max": float(F.max()),
        "F_A_min": float(F.min()),
        **_derivatives(run, True, lambda: sinusoid_sensitivities(p, run.sensitivities)),
    }


def _derivatives(run: SweepRun, applies: bool, compute: Callable[[], Any]) -> dict:
    """The derivative cells of a computed case, from ``compute()`` (a sensitivity result).

    Nothing (the cells stay None) with sensitivities off or nothing to differentiate (no
    Delta_l_max); ``sensitivity_error`` with the reason where the path cannot be differentiated
    (:class:`~elastica_nlp.studies.sensitivity.SensitivityError`: a fold followed in displacement
    control, a singular system), the case's own results standing.
    """
    if not run.sensitivities or not applies:
        return {}
    try:
        return compute().columns()
    except SensitivityError as exc:
        return {"sensitivity_error": str(exc)}


def _settings(run: SweepRun) -> dict:
    """What, beyond the cases, fixes a sweep's numbers: the run, and the defaults of its driver's
    other arguments (a changed default must not pass for the same sweep)."""
    sig = inspect.signature(KINDS[run.kind])
    fixed = {"channel", "friction", "direction", "amplitude", "progress", "on_step", "checkpoint", "resume"}
    fixed |= set(run.driver_kwargs())
    defaults = {k: identity(p.default) for k, p in sig.parameters.items() if k not in fixed}
    return {"run": run.to_dict(), "driver_defaults": defaults}


def _describe(row: dict, kind: str) -> str:
    where = (
        f"psi={row['psi_deg']:g} eta={row['eta']:g}" + (f" aspect={row['aspect']:g}" if row["aspect"] else "")
        if row["psi_deg"] is not None
        else f"{row['channel']} {row['channel_file'] or ''}".strip()
    )
    own = f"a={row['amplitude']:g}" if kind == "sinusoid" else row["direction"]
    head = f"{own} {where} mu_l={row['mu_wall']:g} mu_B={row['mu_clamp']:g}"
    if row["status"] != "ok":
        return f"{head}: error ({row['error_kind']})"
    if kind == "sinusoid":
        return f"{head}: output top {row['output_top']:.6f}, valley {row['output_valley']:.6f}"
    dl = "none" if row["dl_max"] is None else f"{row['dl_max']:.6f}"
    return f"{head}: dl_max={dl} ({row['outcome']})"


# -- execution -----------------------------------------------------------------------------------------
def _watch_parent(parent: int) -> None:
    """In a local pool worker: exit when the sweep's process is gone (killed). A forked worker holds
    copies of the pool's pipes, so it would never see them close and would wait for work forever."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="elastica_nlp-parent-watch", daemon=True).start()


def _drain(executor: cf.Executor, tasks: list[dict], done: Callable[[int, dict], None]) -> None:
    """Submit every task, and hand each row over as soon as it is finished (in any order)."""
    futures = {executor.submit(run_case, t): t["index"] for t in tasks}
    try:
        for f in cf.as_completed(futures):
            done(futures[f], f.result())
    finally:
        for f in futures:  # a stop or an error: do not start what is left
            f.cancel()


def sweep(
    cases: Sequence[Mapping],
    *,
    run: SweepRun | str = "max-insertion",
    workers: int | None = None,
    executor: cf.Executor | None = None,
    client: Any = None,
    out: str | os.PathLike | None = None,
    resume: bool = False,
    progress: Callable[[str], None] | Progress | None = None,
    units: PhysicalSetup | None = None,
) -> list[dict]:
    """Run every case, on all local cores, an executor or a Dask cluster; rows in case order.

    Parameters
    ----------
    cases : list of dict
        The cases (:func:`grid_cases`, :func:`zip_cases`, or your own dicts with keys of
        :data:`CASE_KEYS`; a key left out takes :data:`DEFAULTS`). ``channel`` may name a TOML
        file or give a dict (:func:`~elastica_nlp.channels.channel_from_dict`) instead of
        ``psi_deg``/``eta``/``aspect``; ``aspect`` makes the channel elliptic.
    run : SweepRun or str
        What to compute (a kind name takes the defaults of :class:`SweepRun`).
    workers : int, optional
        Local processes (default ``os.cpu_count()``; 1: serially in this process). Not with
        ``executor`` or ``client``.
    executor : concurrent.futures.Executor, optional
        Run the cases here instead (a ``ProcessPoolExecutor`` of yours, an MPI pool, ...). It is
        not shut down. In a thread pool the cases run one at a time (the solvers are not
        thread-safe).
    client : dask.distributed.Client, optional
        Run the cases on this Dask cluster (``pip install 'elastica_nlp[dask]'``), through
        ``client.get_executor()``; give workers one thread each for parallel cases.
    out : path, optional
        Sweep file (JSON Lines, :mod:`elastica_nlp.studies.sweep_file`): every finished case is written
        and flushed to disk at once.
    resume : bool
        Keep the rows in ``out`` of these cases (same package and library versions and run) and
        compute only the others; the rows are those of an uninterrupted run, bit for bit.
    progress : callable or Progress, optional
        Called with one line of text per finished case (and a note on resume); a
        :class:`~elastica_nlp.runtime.progress.Progress` also counts the cases on its bar.
    units : PhysicalSetup, optional
        Add the rows' values in SI (``dl_max_mm``, ``F_max_N``, ``energy_dissipated_mJ``,
        ``output_top_mm``, ...; :meth:`~elastica_nlp.model.units.PhysicalSetup.si_fields`), and of the
        derivatives: the result's SI unit per unit of the parameter (``d_dl_max_d_<p>_mm``,
        ``d_F_max_d_<p>_N``, ``d_output_top_d_<p>_mm``; the parameters stay dimensionless,
        ``psi`` in rad, and ``eta`` varies at fixed r_o). Only its r_o [m] and EI [N m^2] enter
        (each case keeps its own eta). The file holds the dimensionless rows.

    Returns
    -------
    list of dict
        One row per case, in the order of ``cases``, with the keys :func:`columns` (and the SI
        ones with ``units``): the case, ``threshold_mu_clamp`` (below it B slips at once),
        ``status`` ("ok" or "error"), the results of the kind, with ``run.sensitivities`` their
        derivatives (``d_dl_max_d_<p>`` [r_o per unit of p] and ``d_F_max_d_<p>`` [EI/r_o^2 per
        unit] of max-insertion and cycle, ``d_output_top_d_<p>`` and ``d_output_valley_d_<p>``
        [r_o per unit] of sinusoid; units of p in
        :data:`~elastica_nlp.studies.sensitivity.PARAMETER_UNITS`, ``psi`` per rad) and
        ``sensitivity_error``, then ``error_kind`` and ``message``. Plain Python numbers and
        strings; None where a value does not apply (a failed case; no Delta_l_max; a path that
        cannot be differentiated, ``sensitivity_error`` then says why).

    Raises
    ------
    ValueError, TypeError
        A bad case or option, before any computation; a sweep file of another run on resume.
    """
    run = SweepRun(kind=run) if isinstance(run, str) else check_instance("run", run, SweepRun)
    canon = normalise_cases(cases, run.kind, sensitivities=run.sensitivities)
    given = [
        name
        for name, v in (("workers", workers), ("executor", executor), ("client", client))
        if v is not None
    ]
    if len(given) > 1:
        raise ValueError(f"give at most one of workers, executor and client, got {' and '.join(given)}")
    workers = (os.cpu_count() or 1) if workers is None else check_count("workers", workers, 1)
    check_optional("executor", executor, cf.Executor, "e.g. concurrent.futures.ProcessPoolExecutor")
    if client is not None and not callable(getattr(client, "get_executor", None)):
        raise TypeError(f"client must be a dask.distributed.Client, got {describe(client)}")
    check_optional("units", units, PhysicalSetup)
    resume = check_bool("resume", resume)
    report = as_progress(progress)
    if out is None and resume:
        raise ValueError("resume=True needs out=FILE, the sweep file of the run to continue")
    rows: list[dict | None] = [None] * len(canon)

    def check_row(row: dict, i: int) -> str | None:
        return row_problem(row, canon[i], run)

    file = (
        None
        if out is None
        else SweepFile(check_file_path("out", out), _settings(run), canon, resume=resume, check_row=check_row)
    )
    try:
        if file is not None:
            for i, r in file.kept.items():
                rows[i] = r
        if report is not None:
            report.set_total(len(canon))
            if resume:
                k = sum(r is not None for r in rows)
                report.note(f"resuming {out}: {k} of {len(canon)} cases on disk")
                report.advance(k)

        def done(i: int, row: dict) -> None:
            rows[i] = row
            if file is not None:
                file.append(i, row)  # on disk before anything else happens
            if report is not None:
                n = sum(r is not None for r in rows)
                line = f"[{n}/{len(canon)}] {_describe(row, run.kind)}"
                report(line)
                report.advance(state=line)

        tasks: list[dict[str, Any]] = [
            {"index": i, "run": run, "case": c} for i, c in enumerate(canon) if rows[i] is None
        ]
        if client is not None:
            _drain(client.get_executor(pure=False), tasks, done)
        elif executor is not None:
            _drain(executor, tasks, done)
        elif workers == 1 or len(tasks) <= 1:
            for t in tasks:
                done(t["index"], run_case(t))
        else:
            pool = cf.ProcessPoolExecutor(
                max_workers=min(workers, len(tasks)), initializer=_watch_parent, initargs=(os.getpid(),)
            )
            try:
                _drain(pool, tasks, done)
            finally:
                pool.shutdown(wait=True, cancel_futures=True)
    finally:
        if file is not None:
            file.close()
    result = [r for r in rows if r is not None]
    if units is not None:
        result = [{**r, **_si(r, units, run)} for r in result]
    return result


def _si(row: dict, units: PhysicalSetup, run: SweepRun) -> dict:
    """The SI columns of a row: the results' (``dl_max_mm``, ...), then the derivatives' (the
    result's unit per unit of the parameter: ``d_dl_max_d_<p>_mm``, ``d_F_max_d_<p>_N``,
    ``d_output_top_d_<p>_mm``)."""
    own = {
        k: row[k] for k in ("amplitude", *_RESULT_COLUMNS["cycle"], *_RESULT_COLUMNS["sinusoid"]) if k in row
    }
    setup = units.with_eta(row["eta"]) if row.get("eta") is not None else units
    out = setup.si_fields(own)
    for q in _DIFFERENTIATED[run.kind]:
        unit = SI_QUANTITIES[q]
        for col in sensitivity_column_names(run.sensitivities, (q,)):
            out[f"{col}_{unit}"] = setup.si_fields({q: row[col]})[f"{q}_{unit}"]
    return out


def sweep_max_insertion(
    cases: Sequence[dict],
    *,
    workers: int | None = 1,
    out: str | os.PathLike | None = None,
    progress: Callable[[str], None] | None = None,
    resume: bool = False,
) -> list[dict]:
    """Delta_l_max for every case: :func:`sweep` with ``run="max-insertion"``, serial by default
    (``workers=None``: all cores, as in :func:`sweep`).

    Kept for the scripts written before :func:`sweep`; the rows and the sweep file are
    :func:`sweep`'s (keys psi_deg, eta, mu_wall, mu_clamp, direction, status, dl_max, F_max,
    contact, threshold_mu_clamp, ...).
    """
    return sweep(cases, run="max-insertion", workers=workers, out=out, progress=progress, resume=resume)
