"""The whole paper in one run: Figs 5, 6, 7, 9, 10 and 11 and every value Liu & Chen (2012) print,
against ours (``elastica-nlp reproduce --out DIR``).

:func:`reproduce` splits the work into independent jobs (the four load-unload cycles of Figs 5-6,
the Fig. 7 sinusoid and the one with mu_B = 0.5 of Section 4.3, the threshold-amplitude bisection,
every maximal insertion of Figs 9-11, and per curve the location of its ● and ■), runs them in a
process pool (or serially), and only then writes the figures, their data and ``report.md`` from
the results in a fixed order. Each job is computed from scratch from its arguments, so the files
are the same bytes whatever the number of workers and the order in which jobs finish.

Every job is recorded in the folder's journal ``reproduce_jobs.jsonl`` as soon as it finishes
(:mod:`elastica_nlp.paper.journal`, data only); a run stopped by Ctrl-C, SIGTERM or kill -9
continues with ``--resume`` and writes the same bytes as an uninterrupted run. A Ctrl-C or SIGTERM
stops the workers at once and keeps every finished job. The folder is complete exactly when
``report.json`` is in it and the journal is not. Every file name the results list is relative to
the folder, so a folder can be moved or renamed.

All quantities are dimensionless (Liu & Chen 2012, eq. 4-5): lengths / r_o, forces / (EI/r_o^2),
work / (EI/r_o); friction coefficients and the clamp ratio |P_B|/|Q_B| are pure numbers.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

from .._validate import check_bool, check_count, check_optional
from ..drivers.paths import Path, load_unload, max_insertion, sinusoid
from ..files.folder_lock import folder_lock
from ..files.io import write_csv, write_json
from ..model.inputs import CircularChannel, Discretisation, Friction
from ..runtime.interrupt import check_interrupt, deferred_interrupts, terminate_as_interrupt, terminated
from ..runtime.progress import Progress, as_progress
from ..runtime.workers import process_pool, stop_pool
from .journal import JOURNAL, OLD_JOURNAL, JobJournal, JobSpec
from .parameter_study import (
    FIGURES,
    TEXT_CASES,
    Study,
    case_row,
    insertion_case,
    locate_line_onset,
    locate_onset,
    mu_grid,
    study_cases,
    study_curves,
    text_case,
)
from .report import write_report
from .run import ReproduceRun, ReproduceSettings
from .section4 import cycle_comparison_rows, fig7_rows, low_clamp_rows
from .section6 import study_rows
from .study_figures import write_study_figure
from .values import (
    ETA,
    MU_CLAMP,
    PSI_DEG,
    UNITS,
    Row,
    cycle_rows,
    range_row,
    section6_rows,
    sinusoid_rows,
    threshold_amplitude,
    threshold_row,
    write_cycle_figure,
    write_sinusoid_figure,
)

__all__ = [
    "ReproduceSettings",
    "ReproduceRun",
    "ReproduceInterrupted",
    "WorkerDied",
    "reproduce",
    "default_workers",
    "FIGURE_FILES",
    "JOURNAL",
    "COMPLETE_MARK",
]


#: The PNG of each of the paper's figures, as :func:`reproduce` names them (CSV and JSON beside).
FIGURE_FILES = {
    "Fig. 5": "fig5_push.png",
    "Fig. 6": "fig6_pull.png",
    "Fig. 7": "fig7_sinusoid.png",
    **{f.name.replace("fig", "Fig. "): f"{f.stem}.png" for f in FIGURES},
}
#: Input amplitude of Fig. 7 [r_o], and mu_B of the Section 4.3 remark ("if mu_B is reduced to 0.5").
AMPLITUDE, LOW_MU_CLAMP = 0.3, 0.5


# -- jobs ------------------------------------------------------------------------------------------
def _paper_channel() -> CircularChannel:
    return CircularChannel.from_degrees(PSI_DEG, ETA)


def _cycle(direction: str, mu_wall: float, dF: float, disc: Discretisation | None) -> Path:
    return load_unload(
        _paper_channel(), Friction(mu_wall, MU_CLAMP), direction=direction, dF=dF, discretisation=disc
    )


def _sinusoid(mu_clamp: float, steps_per_quarter: int, disc: Discretisation | None) -> Path:
    return sinusoid(
        _paper_channel(),
        Friction(0.5, mu_clamp),
        amplitude=AMPLITUDE,
        cycles=2.0,
        steps_per_quarter=steps_per_quarter,
        discretisation=disc,
    )


def _threshold(tol: float, steps_per_quarter: int, disc: Discretisation | None) -> dict:
    return threshold_amplitude(
        _paper_channel(),
        Friction(0.5, MU_CLAMP),
        tol=tol,
        steps_per_quarter=steps_per_quarter,
        discretisation=disc,
    )


def _text_case(psi_deg: float, mu_clamp: float, disc: Discretisation | None):
    c = text_case(psi_deg, mu_clamp)
    return max_insertion(
        CircularChannel.from_degrees(psi_deg, c["eta"]),
        Friction(c["mu_wall"], mu_clamp),
        direction="push",
        discretisation=disc,
    )


@dataclass(frozen=True)
class _Job:
    key: tuple
    func: Callable
    kwargs: dict
    #: rough cost [s], to start the long jobs first (the results do not depend on it)
    cost: float
    label: str
    #: what its result must hold, checked when it is read back from the journal (JobSpec.expect)
    expect: dict = field(default_factory=dict, compare=False)

    def spec(self) -> JobSpec:
        return JobSpec(self.key, self.label, self.expect)


def _run_job(job: _Job) -> tuple[tuple, Any, tuple[float, float]]:
    """(key, result, (wall seconds, CPU seconds of this process)) of one job."""
    t0, c0 = time.perf_counter(), time.process_time()
    result = job.func(**job.kwargs)
    return job.key, result, (time.perf_counter() - t0, time.process_time() - c0)


def _jobs(s: ReproduceSettings) -> list[_Job]:
    disc = s.discretisation()
    paper = _paper_channel()
    jobs = [
        _Job(
            ("threshold",),
            _threshold,
            {"tol": s.threshold_tol, "steps_per_quarter": s.threshold_steps_per_quarter, "disc": disc},
            6.0,
            "Fig. 7 settings: threshold amplitude",
            {"tol": s.threshold_tol},
        ),
    ]
    for mu_clamp, cost, label in (
        (MU_CLAMP, 3.5, "Fig. 7 sinusoid"),
        (LOW_MU_CLAMP, 1.5, "Section 4.3 sinusoid, mu_B = 0.5"),
    ):
        jobs.append(
            _Job(
                ("sinusoid", mu_clamp),
                _sinusoid,
                {"mu_clamp": mu_clamp, "steps_per_quarter": s.steps_per_quarter, "disc": disc},
                cost,
                label,
                {
                    "channel": paper,
                    "friction": Friction(0.5, mu_clamp),
                    "meta": {"amplitude": AMPLITUDE, "cycles": 2.0, "steps_per_quarter": s.steps_per_quarter},
                },
            )
        )
    for direction, cost in (("pull", 1.5), ("push", 0.6)):
        for mu in (0.0, 0.5):
            fig = "Fig. 5" if direction == "push" else "Fig. 6"
            jobs.append(
                _Job(
                    ("cycle", direction, mu),
                    _cycle,
                    {"direction": direction, "mu_wall": mu, "dF": s.dF, "disc": disc},
                    cost * (1 + mu),
                    f"{fig} cycle, mu_l = {mu:g}",
                    {"channel": paper, "friction": Friction(mu, MU_CLAMP), "meta": {"direction": direction}},
                )
            )
    for c in study_curves(FIGURES):
        name = f"psi = {c['psi_deg']:g}, eta = {c['eta']:g}, mu_l = {c['mu_wall']:g}"
        jobs.append(
            _Job(
                ("onset", c["psi_deg"], c["eta"], c["mu_wall"]),
                locate_onset,
                {"curve": c, "mu_max": s.mu_max, "tol": s.onset_tol, "discretisation": disc},
                1.0,
                f"Figs 9-11 threshold (●), {name}",
                {**c, "tol": s.onset_tol},
            )
        )
        jobs.append(
            _Job(
                ("line", c["psi_deg"], c["eta"], c["mu_wall"]),
                locate_line_onset,
                {"curve": c, "mu_top": s.mu_max, "delta": s.line_delta, "discretisation": disc},
                1.0,
                f"Figs 9-11 point -> line (■), {name}",
                {**c, "mu_top": float(s.mu_max), "delta": s.line_delta},
            )
        )
    for psi, mb in TEXT_CASES:
        c = text_case(psi, mb)
        jobs.append(
            _Job(
                ("text", psi, mb),
                _text_case,
                {"psi_deg": psi, "mu_clamp": mb, "disc": disc},
                0.3,
                f"Section 6: psi = {psi:g}, mu_B = {mb:g}",
                {
                    "channel": CircularChannel.from_degrees(psi, c["eta"]),
                    "friction": Friction(c["mu_wall"], mb),
                    "direction": "push",
                },
            )
        )
    for c in study_cases(FIGURES, mu_grid(s.points, s.mu_max), text=False):
        jobs.append(
            _Job(
                ("case", c["psi_deg"], c["eta"], c["mu_wall"], c["mu_clamp"]),
                insertion_case,
                {"case": c, "discretisation": disc},
                0.2,
                f"Figs 9-11 psi = {c['psi_deg']:g}, eta = {c['eta']:g}, mu_l = {c['mu_wall']:g}, "
                f"mu_B = {c['mu_clamp']:.4g}",
                {k: float(c[k]) for k in ("psi_deg", "eta", "mu_wall", "mu_clamp")},
            )
        )
    return sorted(jobs, key=lambda j: -j.cost)  # stable: equal costs keep their order


class ReproduceInterrupted(KeyboardInterrupt):
    """A run of :func:`reproduce` stopped by Ctrl-C or SIGTERM. ``str()`` says what the output folder
    holds and how to continue; ``signal`` is ``"SIGINT"`` or ``"SIGTERM"``."""

    def __init__(self, message: str, signal: str = "SIGINT") -> None:
        super().__init__(message)
        self.signal = signal


class WorkerDied(RuntimeError):
    """A worker process of :func:`reproduce` ended without finishing its job (killed from outside,
    out of memory); the jobs finished before are kept in the journal (``str()`` says where)."""


#: how often the parallel run looks for a Ctrl-C while it waits for jobs [s]
_POLL = 0.2


def _compute(
    jobs: list[_Job],
    workers: int,
    progress: Callable[[str], None] | Progress | None,
    *,
    done_before: dict | None = None,
    journal: JobJournal | None = None,
    on_start: Callable[[], None] | None = None,
    on_failure: Callable[[], None] | None = None,
) -> tuple[dict, dict]:
    """Run the jobs; results and (wall, CPU) seconds by key. The first failing job's exception is raised.

    ``progress`` gets a line ``[k/n] label (seconds)`` per finished job; a
    :class:`~elastica_nlp.runtime.progress.Progress` is also advanced by one. ``done_before`` holds
    (result, seconds) of jobs of a stopped run, which are not run again; ``journal`` records every
    job as soon as it finishes, before it is reported. ``on_start`` is called once the worker
    processes exist (at once when running serially): a file it opens is not inherited by them;
    ``on_failure`` when a job raised an exception, before it is passed on.

    A Ctrl-C (KeyboardInterrupt, also at :func:`~elastica_nlp.runtime.interrupt.check_interrupt`) or a
    failing job cancels the jobs not started and kills the workers at once; a worker that dies
    raises :class:`WorkerDied`.
    """
    results: dict[tuple, Any] = {}
    seconds: dict[tuple, tuple[float, float]] = {}
    labels = {j.key: j.label for j in jobs}
    report = as_progress(progress)
    for key, (result, dt) in (done_before or {}).items():
        results[key], seconds[key] = result, dt
    if results and report is not None:
        report(f"resumed: {len(results)} of {len(jobs)} jobs done before")
        report.advance(len(results))
    todo = [j for j in jobs if j.key not in results]

    def done(key: tuple, result: Any, dt: tuple[float, float]) -> None:
        results[key], seconds[key] = result, dt
        if journal is not None:
            journal.record(key, result, dt)
        if report is not None:
            line = f"[{len(results)}/{len(jobs)}] {labels[key]} ({dt[0]:.1f} s)"
            report(line)
            report.advance(state=line)

    if workers == 1 or len(todo) <= 1:
        if on_start is not None:
            on_start()
        for j in todo:
            try:
                out = _run_job(j)
            except Exception:
                if on_failure is not None:
                    on_failure()
                raise
            done(*out)
            check_interrupt()
        return results, seconds
    pool = process_pool(min(workers, len(todo)))
    finished_all = False
    try:
        # with fork, every worker is started by the first submit: what on_start opens stays here
        pending = {pool.submit(_run_job, j) for j in todo}
        if on_start is not None:
            on_start()
        while pending:
            # FIRST_COMPLETED: every job is recorded as it finishes; the timeout lets a noted
            # Ctrl-C be raised here within _POLL seconds
            finished, pending = wait(pending, timeout=_POLL, return_when=FIRST_COMPLETED)
            for f in finished:
                try:
                    out = f.result()  # re-raises a job's exception
                except BrokenProcessPool:
                    raise WorkerDied(
                        f"a worker process ended before finishing its job (killed from outside, or out of "
                        f"memory?): {len(results)} of {len(jobs)} jobs are done"
                    ) from None
                except Exception:
                    if on_failure is not None:
                        on_failure()
                    raise
                done(*out)
            check_interrupt()
        finished_all = True
    finally:
        stop_pool(pool, kill=not finished_all)
    return results, seconds


# -- the run ---------------------------------------------------------------------------------------------
def default_workers() -> int:
    """The cores available to this process (the default number of worker processes)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


#: the file whose presence (with no journal beside it) marks a complete output folder
COMPLETE_MARK = "report.json"


def reproduce(
    out: str | os.PathLike,
    *,
    settings: ReproduceSettings | None = None,
    workers: int | None = None,
    progress: Callable[[str], None] | Progress | None = None,
    resume: bool = False,
) -> ReproduceRun:
    """Reproduce Figs 5, 6, 7, 9, 10 and 11 of Liu & Chen (2012) and tabulate every printed value.

    Parameters
    ----------
    out : path-like
        Folder (created) for ``fig5_push``, ``fig6_pull``, ``fig7_sinusoid``, ``fig9_span_angle``,
        ``fig10_gap_ratio``, ``fig11_wall_friction`` (.png, .csv, .json each), the data of the other
        quoted cases, ``report.md`` and ``report.json``. The run holds the folder's lock
        (:func:`~elastica_nlp.files.folder_lock.folder_lock`): a second run into it is refused.
    settings : ReproduceSettings, optional
        Resolution (default :class:`ReproduceSettings()`, about a minute on 2 cores;
        :meth:`ReproduceSettings.quick` for a coarse run).
    workers : int, optional
        Processes (default: the cores available to this process; 1: serial, in this process).
        The files do not depend on it.
    progress : callable or Progress, optional
        Called with one line of text per finished job (and one before the first); a
        :class:`~elastica_nlp.runtime.progress.Progress` also counts the jobs on its bar.
    resume : bool
        Every job is recorded in ``out/reproduce_jobs.jsonl`` (:mod:`elastica_nlp.paper.journal`)
        as soon as it finishes; the file is removed when the run completes or a job fails.
        ``resume=True`` takes the jobs of a stopped run (Ctrl-C, SIGTERM, kill) from there (same
        library versions and settings, every record checked, else ``ValueError`` and nothing
        changed) and runs the others; the files are the same as those of an uninterrupted run.
        Without it, a stopped run's journal in ``out`` is a ``ValueError`` (its work is not thrown
        away). A ``reproduce_jobs.pickle`` (the journal of an older version) is never read: it is
        refused with or without ``resume``.

    Returns
    -------
    ReproduceRun
        ``rows`` of the table (``ok`` True/False where checked, None where only reported), the
        files (relative to ``out``), the timings [s] (``wall`` in all, ``compute`` until the last
        job finished, ``write`` for the files and figures, ``cpu`` summed over the jobs) and
        ``parts`` (per part of the paper: number of jobs, summed wall and CPU seconds).

    Raises
    ------
    ReproduceInterrupted
        Ctrl-C or SIGTERM (a ``KeyboardInterrupt``): the jobs finished are kept in the journal and
        the message says so. The folder is complete exactly when ``report.json`` is in it and
        ``reproduce_jobs.jsonl`` is not: the old report is removed before anything else is written,
        ``report.json`` is written last, and the journal is removed after it.
    WorkerDied
        A worker process was killed from outside (the finished jobs are kept).
    StepperError
        If a path of Figs 5-7 or a Section 6 case cannot be followed (a maximal insertion of
        Figs 9-11 that fails is a row of its own instead).
    """
    t_start = time.perf_counter()
    settings = check_optional("settings", settings, ReproduceSettings) or ReproduceSettings()
    workers = default_workers() if workers is None else check_count("workers", workers, 1)
    resume = check_bool("resume", resume)
    out = FsPath(out)
    with folder_lock(out), deferred_interrupts(), terminate_as_interrupt():
        run = _run(out, settings, workers, as_progress(progress), resume)
        with contextlib.suppress(KeyboardInterrupt):
            check_interrupt()  # a stop noted after the run completed has nothing left to stop
    run.timings["wall"] = time.perf_counter() - t_start
    return run


def _signal_name() -> str:
    return "SIGTERM" if terminated() else "SIGINT"


def _stopped(when: str) -> str:
    return f"{'terminated (SIGTERM)' if terminated() else 'interrupted'}{when}"


def _run(out: FsPath, settings: ReproduceSettings, workers: int, report: Any, resume: bool) -> ReproduceRun:
    t_start = time.perf_counter()
    jobs = _jobs(settings)
    journal = JobJournal(out / JOURNAL, settings.to_dict())
    old = out / OLD_JOURNAL
    if old.exists():
        raise ValueError(
            f"{str(old)!r} is the job journal of an older elastica_nlp (pickles, which this version never "
            "reads): its jobs cannot be resumed; delete it, or write into another folder"
        )
    if journal.path.exists() and not resume:
        raise ValueError(
            f"{str(journal.path)!r} holds the finished jobs of a stopped run: resume it (--resume, "
            "resume=True) or delete that file to start again"
        )
    keep = resume and journal.path.exists()
    done_before, end = journal.read(j.spec() for j in jobs) if keep else ({}, 0)
    try:
        check_interrupt()  # a stop while the journal was read: before anything changes
    except KeyboardInterrupt:
        raise ReproduceInterrupted(
            f"{_stopped(' before the run started')}: nothing in {str(out)!r} was changed", _signal_name()
        ) from None
    if report is not None:
        report.set_total(len(jobs))
        report(f"reproduce: {len(jobs)} jobs on {workers} worker(s)")
    # from here on the folder changes: first it stops being marked complete
    for name in (COMPLETE_MARK, "report.md"):
        (out / name).unlink(missing_ok=True)

    def discard() -> None:  # a job that fails would fail again: nothing worth resuming
        journal.close()
        journal.path.unlink(missing_ok=True)

    try:
        results, seconds = _compute(
            jobs,
            workers,
            report,
            done_before=done_before,
            journal=journal,
            on_start=(lambda: journal.resume(end)) if keep else journal.start,
            on_failure=discard,
        )
    except KeyboardInterrupt:
        journal.close()
        if not journal.path.exists():  # stopped before the journal was started
            raise ReproduceInterrupted(
                f"{_stopped('')} before any job finished: nothing to resume", _signal_name()
            ) from None
        raise ReproduceInterrupted(
            f"{_stopped('')}: {journal.jobs} of {len(jobs)} jobs are done and kept in "
            f"{str(journal.path)!r}; continue with --resume",
            _signal_name(),
        ) from None
    except WorkerDied as exc:
        journal.close()
        raise WorkerDied(f"{exc}; they are kept in {str(journal.path)!r}: continue with --resume") from None
    finally:
        journal.close()
    results = {k: results[k] for k in sorted(results)}  # not in the order the jobs finished
    t_computed = time.perf_counter()
    try:
        run = _write(out, settings, workers, jobs, results)
        check_interrupt()
    except KeyboardInterrupt:
        raise ReproduceInterrupted(
            f"{_stopped(' while writing the files')}: all {len(jobs)} jobs are done and kept in "
            f"{str(journal.path)!r}, but the folder is incomplete (no {COMPLETE_MARK}); --resume "
            "writes the files again without computing",
            _signal_name(),
        ) from None
    journal.path.unlink()  # every file is written: nothing left to resume
    t_end = time.perf_counter()
    groups = {
        "cycle": "Figs 5-6 cycles",
        "sinusoid": "Fig. 7 and mu_B = 0.5 sinusoids",
        "threshold": "threshold amplitude",
        "text": "Section 6 cases",
        "case": "Figs 9-11 cases",
        "onset": "Figs 9-11 ● bisections",
        "line": "Figs 9-11 ■ location",
    }
    for kind, name in groups.items():  # in this order, whatever order the jobs finished in
        mine = [dt for k, dt in seconds.items() if k[0] == kind]
        run.parts[name] = {"jobs": len(mine), "wall": sum(d[0] for d in mine), "cpu": sum(d[1] for d in mine)}
    run.timings.update(
        compute=t_computed - t_start,
        write=t_end - t_computed,
        cpu=sum(d[1] for d in seconds.values()),
    )
    return run


def _write(
    out: FsPath, settings: ReproduceSettings, workers: int, jobs: list[_Job], results: dict
) -> ReproduceRun:
    """Every file from the results, in a fixed order, ``report.md`` and then ``report.json`` last
    (a Ctrl-C is raised between files)."""
    files: list[str] = []

    def wrote(names: list[str]) -> None:
        files.extend(FsPath(f).relative_to(out).as_posix() for f in names)
        check_interrupt()

    rows: list[Row] = []
    cycles = {(k[1], k[2]): v for k, v in results.items() if k[0] == "cycle"}
    for direction, name in (("push", "fig5_push"), ("pull", "fig6_pull")):
        paths = [cycles[(direction, mu)] for mu in (0.0, 0.5)]
        for p in paths:
            rows += cycle_rows(p, paper_case=True)
        wrote(write_cycle_figure(out, name, paths))
    rows += cycle_comparison_rows(cycles)

    fig7 = results[("sinusoid", MU_CLAMP)]
    summary, f = write_sinusoid_figure(out, "fig7_sinusoid", fig7, AMPLITUDE)
    wrote(f)
    rows += sinusoid_rows(summary, paper_case=True, cycles=2.0)
    rows += fig7_rows(fig7, summary)
    th = results[("threshold",)]
    write_json(out / "fig7_threshold.json", {**th, "units": UNITS})
    write_csv(out / "fig7_threshold.csv", th["evaluations"])
    wrote([str(out / "fig7_threshold.json"), str(out / "fig7_threshold.csv")])
    rows.append(
        threshold_row(th, cycles[("push", 0.5)].meta["dl_max"], abs(cycles[("pull", 0.5)].meta["dl_max"]))
    )
    low = results[("sinusoid", LOW_MU_CLAMP)]
    low_summary, f = write_sinusoid_figure(out, "sinusoid_muB0.5", low, AMPLITUDE)
    wrote(f)
    rows += low_clamp_rows(low, low_summary, summary)

    text = {(k[1], k[2]): v for k, v in results.items() if k[0] == "text"}
    for (psi, mb), m in text.items():
        stem = out / f"max_insertion_psi{psi:g}_muB{mb:g}"
        write_json(f"{stem}.json", {**m.to_dict(), "units": UNITS})
        m.path.to_csv(f"{stem}.csv")
    wrote([str(out / f"max_insertion_psi{p:g}_muB{m:g}.{e}") for p, m in TEXT_CASES for e in ("json", "csv")])
    rows += section6_rows(text[(165.0, 0.3)], text[(120.0, 0.3)])
    dl_c = [abs(cycles[("push", mu)].meta["dl_max"]) for mu in (0.0, 0.5)]
    rows.append(range_row(dl_c, "Section 6; Fig. 5, mu_l = 0 and 0.5"))

    cases = {k[1:]: v for k, v in results.items() if k[0] == "case"}
    for (psi, mb), m in text.items():
        c = text_case(psi, mb)
        cases[(c["psi_deg"], c["eta"], c["mu_wall"], c["mu_clamp"])] = case_row(c, m)
    study = Study(
        figures=FIGURES,
        grid=mu_grid(settings.points, settings.mu_max),
        cases={tuple(round(float(x), 12) for x in k): cases[k] for k in sorted(cases)},
        onsets={tuple(round(float(x), 12) for x in k[1:]): v for k, v in results.items() if k[0] == "onset"},
        lines={tuple(round(float(x), 12) for x in k[1:]): v for k, v in results.items() if k[0] == "line"},
        mu_max=settings.mu_max,
    )
    for fig in FIGURES:
        wrote(write_study_figure(study, fig, out))
    rows += study_rows(study)

    run = ReproduceRun(
        rows=rows, files=files, settings=settings, workers=workers, jobs=len(jobs), study=study
    )
    wrote(write_report(out, run, study))
    return run
