"""What the commands of ``elastica-nlp`` compute and write, without printing anything.

Each function runs one command: it calls the path driver (or the sweep), builds the summary that
``--json`` prints, and with ``out`` writes the command's files, whose names it lists in the
summary under ``"files"``, relative to ``out`` (POSIX separators: ``cycle_push.csv``,
``rods/cycle_push_00_contact_outer.png``), so that a results folder can be moved, renamed or
zipped and the same run into two folders writes the same bytes. :mod:`elastica_nlp.cli` parses
and checks the options, shows the progress, calls these functions and prints their results as
text or JSON; a script can call them directly for the same files and summaries.

- :func:`run_max_insertion`, ``max-insertion``: ``max_insertion_<direction>.json`` and ``.csv``;
- :func:`run_cycle`, ``cycle``: ``cycle_<direction>.csv``, ``.json`` and ``.png``;
- :func:`run_sinusoid`, ``sinusoid``: ``sinusoid.csv``, ``.json`` and ``.png``;
- :func:`run_sweep`, ``sweep KIND``: ``<stem>.jsonl``, ``.csv`` and ``.json`` (the command's stem
  is ``sweep_<kind>``).

The three path commands also draw the rod in its channel at every located transition
(``out/rods/<stem>_<k>_<kind>.png``). All quantities are dimensionless (Liu & Chen 2012, eq.
4-5): lengths / r_o, forces / (EI/r_o^2), work / (EI/r_o); with a physical set-up the summaries
and CSV files also carry them in mm, N and mJ (:func:`~elastica_nlp.model.units.si_report`).
"""

from __future__ import annotations

import contextlib
import functools
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Any, TypeVar

from .._validate import check_count, check_optional
from ..channels import Channel
from ..drivers.paths import Path, load_unload, max_insertion, sinusoid
from ..files.checkpoint import active_journal
from ..files.folder_lock import folder_lock
from ..files.io import write_csv, write_json
from ..mechanics.patterns import Contact, Control
from ..model.inputs import Discretisation, Friction
from ..model.units import PhysicalSetup, add_si_columns, si_report
from ..paper.values import UNITS, event_letter, output_phases, path_summary, sinusoid_times, write_paths_csv
from ..runtime.progress import Progress, as_progress
from ..stepping.events import EventKind
from ..stepping.stepper import StepperError
from ..studies.sweep import SweepRun, columns, sweep

__all__ = ["CommandResult", "run_max_insertion", "run_cycle", "run_sinusoid", "run_sweep", "relative_name"]

F = TypeVar("F", bound=Callable[..., Any])

#: what the commands take as ``progress``: a line per driver message (and a bar to advance)
ProgressArg = Callable[[str], None] | Progress | None


@dataclass(frozen=True)
class CommandResult:
    """What a path command computed.

    Attributes
    ----------
    summary : dict
        The summary ``--json`` prints (with ``out``, ``"files"`` lists the files written, relative
        to ``out``).
    path : Path
        The computed path (its located transitions, for the text output).
    si : dict
        The SI fields of ``summary`` (:func:`~elastica_nlp.model.units.si_report`): ``{}`` without a
        physical set-up.
    """

    summary: dict
    path: Path
    si: dict


def relative_name(f: str | os.PathLike, out: str | os.PathLike) -> str:
    """The name of the file ``f`` relative to the folder ``out`` (POSIX separators), as result files
    list it; a file outside ``out`` keeps the name it was given."""
    f, out = FsPath(f), FsPath(out)
    for a, b in ((f, out), (f.resolve(), out.resolve())):
        try:
            return a.relative_to(b).as_posix()
        except ValueError:
            continue
    return os.fspath(f)


def _write_rods(path: Path, out: FsPath | None, stem: str) -> list[str]:
    """The rod in its channel at every located transition, one PNG each in ``out``/rods (the names
    relative to ``out``)."""
    if out is None:
        return []
    from ..plots.plotting import plot_rod

    files = []
    for k, e in enumerate(path.events):
        name = f"rods/{stem}_{k:02d}_{e.kind}.png"
        plot_rod(
            e.result, out / name, title=f"{path.channel.label}\n{e.kind} at input {e.input:+.6g}: {e.after}"
        )
        files.append(name)
    return files


def _partial(
    exc: StepperError,
    channel: Channel,
    friction: Friction,
    control: Control,
    csv: FsPath | None,
    t_amp: float | None = None,
) -> None:
    """Save what a failed run computed to ``csv`` (with times ``t`` of the sinusoid of amplitude
    ``t_amp``), and say so in the error message."""
    if csv is None or not exc.results:
        return
    p = Path(channel, friction, control, list(exc.results), list(exc.events), kind="partial")
    if t_amp is None:
        p.to_csv(csv)
    else:
        write_paths_csv(csv, [p], [sinusoid_times(p, t_amp)])
    exc.args = (f"{exc} (the {len(exc.results)} equilibria computed are in {csv})",)


def _folder(out: str | os.PathLike | None) -> FsPath | None:
    return None if out is None else FsPath(out)


def _holds(folder_of: Callable[[dict], str | os.PathLike | None]) -> Callable[[F], F]:
    """Run the command holding the lock of the folder it writes (``folder_of`` its keyword arguments),
    one writer per folder (:func:`~elastica_nlp.files.folder_lock.folder_lock`; re-entrant: the command
    line holds ``--out`` already); another run writing there now is refused before anything is done."""

    def decorate(func: F) -> F:
        @functools.wraps(func)
        def run(*args: Any, **kwargs: Any):
            folder = folder_of(kwargs)
            with contextlib.nullcontext() if folder is None else folder_lock(FsPath(folder)):
                return func(*args, **kwargs)

        return run  # type: ignore[return-value]

    return decorate


def _out_of(kwargs: dict) -> str | os.PathLike | None:
    return kwargs.get("out")


def _with_checkpoint(files: list[str], checkpoint: str | os.PathLike | None, out: FsPath) -> list[str]:
    return files if checkpoint is None else [*files, relative_name(checkpoint, out)]


@_holds(_out_of)
def run_max_insertion(
    channel: Channel,
    friction: Friction,
    *,
    direction: str = "push",
    dF: float = 0.1,
    F_limit: float | None = None,
    discretisation: Discretisation | None = None,
    setup: PhysicalSetup | None = None,
    setup_source: str = "options",
    out: str | os.PathLike | None = None,
    checkpoint: str | os.PathLike | None = None,
    resume: bool = False,
    progress: ProgressArg = None,
) -> CommandResult:
    """``elastica-nlp max-insertion``: Delta_l_max, its summary and files.

    Parameters
    ----------
    channel, friction
        The channel and the friction coefficients.
    direction, dF, F_limit, discretisation, checkpoint, resume, progress
        As :func:`~elastica_nlp.drivers.paths.max_insertion` (``dF`` and ``F_limit`` in EI/r_o^2).
    setup : PhysicalSetup, optional
        Also give the results in SI; ``setup_source`` (``"bench"`` or ``"options"``) says where it
        came from, in the summary's ``"physical"``.
    out : path, optional
        Existing folder for ``max_insertion_<direction>.json`` (the summary without ``"files"``),
        ``.csv`` (one row per equilibrium) and the rod at every transition in ``rods/``.

    Returns
    -------
    CommandResult
        The summary: :meth:`~elastica_nlp.drivers.paths.MaxInsertion.to_dict` with the paper's letters on
        the events, ``quantity`` (Delta_l_max^(C) for push, ^(T) for pull), ``units``, the SI
        fields, and with ``out`` the ``files`` (the checkpoint last but the rods).
    """
    setup = check_optional("setup", setup, PhysicalSetup)
    out = _folder(out)
    m = max_insertion(
        channel,
        friction,
        direction=direction,
        dF=dF,
        F_limit=F_limit,
        discretisation=discretisation,
        progress=progress,
        checkpoint=checkpoint,
        resume=resume,
    )
    sup = "C" if direction == "push" else "T"
    d = m.to_dict()
    for ev, e in zip(d["events"], m.path.events, strict=True):
        ev["letter"] = event_letter(e, friction.mu_wall)
    d.update(quantity=f"Delta_l_max^({sup})", units=UNITS)
    si = si_report(setup, setup_source, dl_max=m.dl_max, F_max=m.F_max, dF=dF)
    d.update(si)
    if out is not None:
        stem = out / f"max_insertion_{direction}"
        write_json(stem.with_suffix(".json"), d)
        m.path.to_csv(stem.with_suffix(".csv"))
        add_si_columns(stem.with_suffix(".csv"), setup)
        files = [f"{stem.name}.json", f"{stem.name}.csv"]
        d["files"] = _with_checkpoint(files, checkpoint, out) + _write_rods(m.path, out, stem.name)
    return CommandResult(d, m.path, si)


@_holds(_out_of)
def run_cycle(
    channel: Channel,
    friction: Friction,
    *,
    direction: str = "push",
    dF: float = 0.1,
    F_limit: float | None = None,
    discretisation: Discretisation | None = None,
    setup: PhysicalSetup | None = None,
    setup_source: str = "options",
    out: str | os.PathLike | None = None,
    checkpoint: str | os.PathLike | None = None,
    resume: bool = False,
    progress: ProgressArg = None,
) -> CommandResult:
    """``elastica-nlp cycle``: a force-controlled load-unload cycle, its summary and files.

    Parameters
    ----------
    channel, friction
        The channel and the friction coefficients.
    direction, dF, F_limit, discretisation, checkpoint, resume, progress
        As :func:`~elastica_nlp.drivers.paths.load_unload` (``dF`` and ``F_limit`` in EI/r_o^2).
    setup, setup_source
        As :func:`run_max_insertion`.
    out : path, optional
        Existing folder for ``cycle_<direction>.csv`` (one row per equilibrium), ``.json`` (the
        summary), ``.png`` (F_A against Delta_l) and the rod at every transition in ``rods/``.
        If the path cannot be followed, the equilibria computed are saved to the CSV and the
        error message says so.

    Returns
    -------
    CommandResult
        The summary: :func:`~elastica_nlp.paper.values.path_summary` without the output-end fields (the
        output end does not move in force control), with ``dl_max`` (None unless B slips),
        ``F_max``, ``contact_at_protrusion``, ``energy_dissipated`` (the work of F_A over the
        cycle), ``outcome``, ``reason``, ``dF``, the SI fields and with ``out`` the ``files``.

    Raises
    ------
    StepperError
        If the path cannot be followed.
    """
    setup = check_optional("setup", setup, PhysicalSetup)
    out = _folder(out)
    stem = None if out is None else out / f"cycle_{direction}"
    try:
        p = load_unload(
            channel,
            friction,
            direction=direction,
            dF=dF,
            F_limit=F_limit,
            discretisation=discretisation,
            progress=progress,
            checkpoint=checkpoint,
            resume=resume,
        )
    except StepperError as exc:
        _partial(exc, channel, friction, Control.FORCE, None if stem is None else stem.with_suffix(".csv"))
        raise
    F_max = p.meta["F_max"]
    # the same outcomes as max-insertion: B slips (dl_max), slips at once, or holds at every force
    exists = p.meta["outcome"] == "slips"
    dl_max = abs(p.meta["dl_max"]) if exists else None
    at_max = next((e.result for e in p.events if e.key.kind is EventKind.MAX_FORCE), None)
    contact = at_max.pattern.contact.value if (exists and at_max is not None) else Contact.NONE.value
    s = path_summary(p)
    for k in ("output_top", "output_valley", "lost_motion"):  # the output end never moves in force control
        s.pop(k, None)
    s.update(
        dl_max=dl_max,
        F_max=F_max,
        contact_at_protrusion=contact,
        energy_dissipated=p.input_work,
        outcome=p.meta["outcome"],
        reason=p.meta["reason"],
        dF=dF,
    )
    si = si_report(setup, setup_source, dl_max=dl_max, F_max=F_max, energy_dissipated=p.input_work, dF=dF)
    s.update(si)
    if stem is not None:
        from ..plots.plotting import plot_cycle

        p.to_csv(stem.with_suffix(".csv"))
        add_si_columns(stem.with_suffix(".csv"), setup)
        plot_cycle(p, stem.with_suffix(".png"))
        files = [f"{stem.name}{x}" for x in (".csv", ".json", ".png")]
        s["files"] = _with_checkpoint(files, checkpoint, stem.parent) + _write_rods(p, out, stem.name)
        write_json(stem.with_suffix(".json"), s)
    return CommandResult(s, p, si)


@_holds(_out_of)
def run_sinusoid(
    channel: Channel,
    friction: Friction,
    *,
    amplitude: float = 0.3,
    cycles: float = 2.0,
    steps_per_quarter: int = 12,
    save_every: int = 5,
    discretisation: Discretisation | None = None,
    setup: PhysicalSetup | None = None,
    setup_source: str = "options",
    out: str | os.PathLike | None = None,
    checkpoint: str | os.PathLike | None = None,
    resume: bool = False,
    progress: ProgressArg = None,
) -> CommandResult:
    """``elastica-nlp sinusoid``: the sinusoidal input Delta_l_A = a sin(2 pi t), its summary and files.

    Parameters
    ----------
    channel, friction
        The channel and the friction coefficients.
    amplitude, cycles, steps_per_quarter, discretisation, checkpoint, resume
        As :func:`~elastica_nlp.drivers.paths.sinusoid` (``amplitude`` in r_o).
    save_every : int
        With ``out``, rewrite ``sinusoid.csv`` every this many samples as the run goes (>= 1).
    progress : callable or Progress, optional
        The driver's lines; a :class:`~elastica_nlp.runtime.progress.Progress` is also advanced by one
        per sample after the first (the unloaded start), with the sample as its state.
    setup, setup_source
        As :func:`run_max_insertion`.
    out : path, optional
        Existing folder for ``sinusoid.csv`` (one row per equilibrium, with its time ``t``),
        ``sinusoid.json`` (the summary), ``sinusoid.png`` and the rod at every transition in
        ``rods/``. If the path cannot be followed, the equilibria computed are saved to the CSV
        and the error message says so.

    Returns
    -------
    CommandResult
        The summary: :func:`~elastica_nlp.paper.values.path_summary` with the time ``t`` of every event,
        the output end's ``phases`` (ST: B stuck, RB: rigid body), ``stuck_time_fraction``,
        ``steps_per_quarter``, the SI fields and with ``out`` the ``files``.

    Raises
    ------
    StepperError
        If the path cannot be followed.
    """
    setup = check_optional("setup", setup, PhysicalSetup)
    every = check_count("save_every", save_every, 1)
    out = _folder(out)
    csv = None if out is None else out / "sinusoid.csv"
    report = as_progress(progress)
    calls = [0]

    def save(p: Path) -> None:
        calls[0] += 1
        if report is not None:
            v = p.results[-1].values
            report.advance(state=f"dl_A = {v['dl_A']:+.4f}  dl_B = {v['dl_B']:+.6f}  {p.results[-1].label}")
        journal = active_journal()
        # not while a checkpoint is replayed: the file would go back to an earlier sample, and a
        # resume refused at a later line must leave the folder as it was
        if csv is not None and calls[0] % every == 0 and not (journal is not None and journal.replaying):
            write_paths_csv(csv, [p], [sinusoid_times(p, amplitude)])

    try:
        p = sinusoid(
            channel,
            friction,
            amplitude=amplitude,
            cycles=cycles,
            steps_per_quarter=steps_per_quarter,
            discretisation=discretisation,
            progress=progress,
            on_step=save,
            checkpoint=checkpoint,
            resume=resume,
        )
    except StepperError as exc:
        _partial(exc, channel, friction, Control.DISPLACEMENT, csv, amplitude)
        raise
    t = sinusoid_times(p, amplitude)
    phases = output_phases(p, t)
    s = path_summary(p)
    s.pop("stuck_fraction", None)  # counts equilibria by clamp mode; the time share below is the physics
    duration = float(t[-1]) if len(t) else 0.0
    stuck = sum(ph["end"] - ph["start"] for ph in phases if ph["phase"] == "ST")
    index = {id(r): i for i, r in enumerate(p.results)}
    for ev, e in zip(s["events"], p.events, strict=True):
        ev["t"] = float(t[index[id(e.result)]])
    s.update(
        phases=phases,
        stuck_time_fraction=stuck / duration if duration > 0 else None,
        steps_per_quarter=steps_per_quarter,
    )
    si = si_report(
        setup, setup_source, amplitude=amplitude, output_top=s["output_top"],
        output_valley=s["output_valley"], input_work=s["input_work"],
    )  # fmt: skip
    s.update(si)
    if out is not None:
        from ..plots.plotting import plot_sinusoid

        write_paths_csv(out / "sinusoid.csv", [p], [t])
        add_si_columns(out / "sinusoid.csv", setup)
        plot_sinusoid(p, out / "sinusoid.png", amplitude=amplitude)
        files = [f"sinusoid.{x}" for x in ("csv", "json", "png")]
        s["files"] = _with_checkpoint(files, checkpoint, out) + _write_rods(p, out, "sinusoid")
        write_json(out / "sinusoid.json", s)
    return CommandResult(s, p, si)


@_holds(lambda kw: None if kw.get("stem") is None else FsPath(kw["stem"]).parent)
def run_sweep(
    cases: Sequence[Mapping],
    run: SweepRun,
    *,
    workers: int | None = None,
    client: Any = None,
    stem: str | os.PathLike | None = None,
    resume: bool = False,
    setup: PhysicalSetup | None = None,
    setup_source: str = "options",
    progress: ProgressArg = None,
) -> dict:
    """``elastica-nlp sweep KIND``: every case of ``cases``, the summary and the files.

    Parameters
    ----------
    cases, run, workers, client, resume, progress
        As :func:`~elastica_nlp.studies.sweep.sweep` (at most one of ``workers`` and ``client``).
    stem : path, optional
        The files' stem in an existing folder: the sweep file ``<stem>.jsonl`` (a line per
        finished case, continued with ``resume``), and ``<stem>.csv`` (the rows) and
        ``<stem>.json`` (the summary without ``"files"``) at the end.
    setup : PhysicalSetup, optional
        Also give the rows' values in SI (``units`` of :func:`~elastica_nlp.studies.sweep.sweep`);
        ``setup_source`` as :func:`run_max_insertion`.

    Returns
    -------
    dict
        ``kind``, ``run`` (its settings), ``cases`` and ``errors`` (cases without an answer),
        the set-up under ``physical``, ``units``, ``columns``, the ``rows`` in case order, and
        with ``stem`` the ``files`` (names relative to the stem's folder).
    """
    setup = check_optional("setup", setup, PhysicalSetup)
    stem = None if stem is None else FsPath(stem)
    rows = sweep(
        cases,
        run=run,
        workers=workers,
        client=client,
        out=None if stem is None else stem.with_suffix(".jsonl"),
        resume=resume,
        progress=progress,
        units=setup,
    )
    kind = run.kind
    own = columns(kind, run.sensitivities)
    cols = own + [k for k in (rows[0] if rows else {}) if k not in own]
    summary = {
        "kind": kind,
        "run": run.to_dict(),
        "cases": len(rows),
        "errors": sum(r["status"] != "ok" for r in rows),
        **({"physical": {**setup.to_dict(), "source": setup_source}} if setup else {}),
        "units": "dimensionless: lengths / r_o, forces / (EI/r_o^2), energies / (EI/r_o); SI columns with "
        "the unit as suffix (_mm, _N, _mJ); a derivative d_<result>_d_<p> is per unit of p (psi per rad, "
        "psi_deg per deg, the others dimensionless)",
        "columns": cols,
        "rows": rows,
    }
    if stem is not None:
        write_csv(stem.with_suffix(".csv"), rows, cols)
        write_json(stem.with_suffix(".json"), summary)
        summary["files"] = [f"{stem.name}{x}" for x in (".jsonl", ".csv", ".json")]  # beside each other
    return summary
