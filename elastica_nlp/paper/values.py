"""The paper's key results and our reproduction of them (Liu & Chen 2012, Sections 4 and 6).

Shared by ``elastica-nlp paper`` and the scripts in ``scripts/``: the printed values to compare
with (read off the paper's text; its figures are not digitised), the paper's letters for the contact
pattern transitions of Figs 5-7, the time axis and the stuck/rigid-body phases of a sinusoid,
the bisection for the smallest input amplitude that moves the output end, and the comparison
table. All quantities are dimensionless: lengths / r_o, forces / (EI/r_o^2), work / (EI/r_o).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numpy as np

from ..drivers.analysis import (
    PAPER_SEQUENCES,
    event_letter,
    event_sequence,
    output_phases,
    significant_events,
    sinusoid_times,
)
from ..drivers.paths import ROW_COLUMNS, MaxInsertion, Path, load_unload, max_insertion, sinusoid
from ..files.io import atomic_write_text, write_csv, write_json
from ..model.inputs import CircularChannel, Discretisation, Friction, SolverOptions, check_finite
from ..plots.plotting import plot_cycle, plot_sinusoid
from ..stepping.events import EventKey, EventKind

__all__ = [
    "add_script_options",
    "script_numerics",
    "PSI_DEG",
    "ETA",
    "MU_CLAMP",
    "PAPER",
    "PAPER_SEQUENCES",
    "UNITS",
    "Row",
    "event_letter",
    "event_sequence",
    "significant_events",
    "sinusoid_times",
    "output_phases",
    "threshold_amplitude",
    "write_paths_csv",
    "path_summary",
    "cycle_rows",
    "write_cycle_figure",
    "sinusoid_rows",
    "write_sinusoid_figure",
    "threshold_row",
    "section6_rows",
    "range_row",
    "format_table",
    "run_cycles",
    "run_sinusoid",
    "run_paper",
]

#: The paper's reference case (Section 4): span angle [deg], radius ratio r_i/r_o, mu_B.
PSI_DEG, ETA, MU_CLAMP = 150.0, 0.8, 1.0

#: Units of the dimensionless quantities (eq. 4-5).
UNITS = {"length": "r_o", "force": "EI/r_o^2", "work": "EI/r_o", "time": "input periods"}

#: Values printed in the paper (Liu & Chen 2012, Sections 4 and 6; the table in docs/guide.md,
#: "The paper's values").
PAPER = {
    "dl_max_C_mu0": 0.165,
    "dl_max_C_mu0.5": 0.174,
    "dl_max_T_mu0": 0.164,
    "dl_max_T_mu0.5": 0.168,
    "output_top": 0.126,
    "output_valley": 0.132,
    "threshold_amplitude": 0.16,  # "reduced to below 0.16, then the output end will not move at all"
    "dl_max_C_psi165_muB0.3": 0.159,
}
#: Half a unit in the last printed digit: the paper's values are given to three decimals.
PRINTED = 0.0005

Progress = Callable[[str], None]


class _OutputMoved(Exception):
    pass


def threshold_amplitude(
    channel: CircularChannel,
    friction: Friction,
    *,
    lo: float = 0.1,
    hi: float = 0.3,
    tol: float = 1e-3,
    steps_per_quarter: int = 4,
    move_tol: float = 1e-9,
    discretisation: Discretisation | None = None,
    options: SolverOptions | None = None,
    progress: Progress | None = None,
) -> dict:
    """Smallest amplitude of a one-cycle sinusoid Delta_l_A = a sin(2 pi t) that moves the output.

    Bisection on ``a`` in [lo, hi] [r_o] until the bracket is shorter than ``tol`` [r_o]; the
    output "moves" when |Delta_l_B| exceeds ``move_tol`` [r_o] anywhere in the cycle (a run is
    stopped as soon as it does). The paper: "in the case when the amplitude of the input end is
    reduced to below 0.16, then the output end will not move at all" (Section 4.3).

    Returns
    -------
    dict
        ``threshold`` (bracket midpoint), ``lo``, ``hi``, ``tol``, ``first_slip`` (the event
        kind at which B first slipped at ``hi``) and ``evaluations`` (amplitude, whether the output
        moves, first slip). No timings: the same call gives the same dictionary.
    """
    lo = check_finite("lo", lo, "r_o")
    hi = check_finite("hi", hi, "r_o")
    tol = check_finite("tol", tol, "r_o")
    if not 0 < lo < hi:
        raise ValueError(f"the bracket must satisfy 0 < lo < hi [r_o], got lo={lo!r}, hi={hi!r}")
    if tol <= 0:
        raise ValueError(f"tol must be > 0 [r_o], got {tol!r}")
    evaluations: list[dict] = []
    first_slip: dict[float, EventKind | None] = {}  # amplitude -> the kind of the first slip of B

    def moves(a: float) -> bool:
        t0 = time.perf_counter()
        seen = [0]
        slip: list[EventKey] = []

        def watch(p: Path) -> None:
            new = p.results[seen[0] :]
            seen[0] = len(p.results)
            if any(abs(r.values["dl_B"]) > move_tol for r in new):
                slip.extend(e.key for e in p.events if e.key.kind.slips_clamp)
                raise _OutputMoved

        try:
            sinusoid(
                channel,
                friction,
                amplitude=a,
                cycles=1.0,
                steps_per_quarter=steps_per_quarter,
                discretisation=discretisation,
                options=options,
                on_step=watch,
            )
            moved = False
        except _OutputMoved:
            moved = True
        dt = time.perf_counter() - t0
        evaluations.append(
            {"amplitude": a, "output_moves": moved, "first_slip": slip[0].name if slip else None}
        )
        first_slip[a] = slip[0].kind if slip else None
        if progress:
            progress(f"amplitude {a:.6f}: output {'moves' if moved else 'stays'} ({dt:.1f} s)")
        return moved

    if moves(lo):
        raise ValueError(f"the output already moves at the lower bracket amplitude lo = {lo:g} [r_o]")
    if not moves(hi):
        raise ValueError(f"the output does not move at the upper bracket amplitude hi = {hi:g} [r_o]")
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if moves(mid):
            hi = mid
        else:
            lo = mid
    stroke = {EventKind.CLAMP_OUT: "push", EventKind.CLAMP_IN: "pull"}.get(first_slip[hi], "unknown")
    return {
        "threshold": 0.5 * (lo + hi),
        "lo": lo,
        "hi": hi,
        "tol": tol,
        "first_slip": stroke,
        "evaluations": evaluations,
    }


# -- files ---------------------------------------------------------------------------------
def path_summary(path: Path) -> dict:
    """:meth:`Path.summary` with the paper's letters on the events, units, and no solver state."""
    s = {k: v for k, v in path.summary().items() if k != "final_state"}
    mu = path.friction.mu_wall
    for d, e in zip(s["events"], path.events, strict=True):
        d["letter"] = event_letter(e, mu)
    s["units"] = UNITS
    return s


def write_paths_csv(out_csv: str | FsPath, paths: Sequence[Path], t: Sequence[np.ndarray] | None = None):
    """One CSV for several paths: :data:`ROW_COLUMNS` preceded by the channel (its kind and
    parameters, :meth:`Channel.columns`) and friction of each path (and a time column ``t``)."""
    chan_cols: list[str] = []
    for p in paths:
        chan_cols += [k for k in p.channel.columns() if k not in chan_cols]
    cols = chan_cols + ["mu_wall", "mu_clamp"] + (["t"] if t is not None else []) + ROW_COLUMNS
    rows = []
    for k, p in enumerate(paths):
        extra = {**p.channel.columns(), "mu_wall": p.friction.mu_wall, "mu_clamp": p.friction.mu_clamp}
        for i, r in enumerate(p.rows()):
            if t is not None:
                r["t"] = float(t[k][i])
            rows.append({**extra, **r})
    return write_csv(out_csv, rows, cols)


# -- the comparison table --------------------------------------------------------------------
@dataclass
class Row:
    """One line of the paper-vs-ours table.

    ``ok`` is True/False when the line is checked, None when it is only reported.
    """

    quantity: str
    paper: str
    ours: str
    difference: str
    ok: bool | None = None
    note: str = ""
    paper_value: float | None = None
    ours_value: float | None = None

    @classmethod
    def number(
        cls, quantity: str, paper: float, ours: float | None, tol: float, note: str = "", digits: int = 5
    ) -> Row:
        """A numeric comparison, checked as |ours - paper| <= tol."""
        if ours is None:
            return cls(quantity, f"{paper:g}", "none", "n/a", False, note, paper, None)
        d = ours - paper
        return cls(
            quantity, f"{paper:g}", f"{ours:.{digits}f}", f"{d:+.{digits}f}", abs(d) <= tol, note, paper, ours
        )

    @classmethod
    def text(cls, quantity: str, paper: str | None, ours: str, note: str = "") -> Row:
        """A comparison of words (pattern sequences, contact kinds); unchecked if paper is None."""
        if paper is None:
            return cls(quantity, "not stated", ours, "n/a", None, note)
        same = paper == ours
        return cls(quantity, paper, ours, "same" if same else "differs", same, note)

    def to_dict(self) -> dict:
        return {
            "quantity": self.quantity,
            "paper": self.paper,
            "ours": self.ours,
            "difference": self.difference,
            "ok": self.ok,
            "note": self.note,
            "paper_value": self.paper_value,
            "ours_value": self.ours_value,
        }


def format_table(rows: Sequence[Row]) -> str:
    """The rows as an aligned text table "quantity | paper | ours | difference | check"."""
    head = ("quantity", "paper", "ours", "difference", "check")
    body = [
        (r.quantity, r.paper, r.ours, r.difference, {True: "ok", False: "FAIL", None: "-"}[r.ok])
        for r in rows
    ]
    w = [max(len(x[i]) for x in [head, *body]) for i in range(5)]

    def line(cells) -> str:
        return " | ".join(c.ljust(w[i]) for i, c in enumerate(cells)).rstrip()

    out = [line(head), "-+-".join("-" * n for n in w)]
    out += [line(b) for b in body]
    notes = [r for r in rows if r.note]
    if notes:
        out += ["", "notes:"]
        out += [f"  - {r.quantity}: {r.note}" for r in notes]
    return "\n".join(out)


# -- runs --------------------------------------------------------------------------------------
@dataclass
class PaperRun:
    """What :func:`run_paper` computed: table rows, files written, timings [s], paths by name.

    The timings are for printing only; no result file contains them (files are reproducible).
    """

    rows: list[Row] = field(default_factory=list)
    files: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    paths: dict[str, Path] = field(default_factory=dict)
    extra: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return all(r.ok is not False for r in self.rows)


def _tagged(progress: Progress | None, tag: str) -> Progress | None:
    return None if progress is None else (lambda msg: progress(f"[{tag}] {msg}"))


def cycle_rows(path: Path, *, paper_case: bool) -> list[Row]:
    """Rows of one load-unload cycle of Figs 5-6: Delta_l_max, the loading and unloading pattern
    sequences and, for a push, whether the cycle dissipates energy (hysteresis).

    Parameters
    ----------
    path : Path
        A result of :func:`~elastica_nlp.drivers.paths.load_unload` on the paper's circular channel.
    paper_case : bool
        Whether ``path`` has the paper's parameters (psi = 150 deg, eta = 0.8, mu_B = 1), so that
        its values are checked against :data:`PAPER`; otherwise they are only reported.
    """
    rows: list[Row] = []
    direction = path.meta["direction"]
    mu = path.friction.mu_wall
    sup = "C" if direction == "push" else "T"
    dl = path.meta["dl_max"]
    dl = abs(dl) if dl is not None and abs(path.meta["F_max"]) > 1e-6 else None
    key = f"dl_max_{sup}_mu{mu:g}"
    q = f"Delta_l_max^({sup}), mu_l = {mu:g}"
    if paper_case and key in PAPER:
        rows.append(Row.number(q, PAPER[key], dl, PRINTED))
    else:
        rows.append(Row(q, "-", "none" if dl is None else f"{dl:.5f}", "n/a"))
    load, unload = event_sequence(path)
    seq = PAPER_SEQUENCES.get((direction, mu)) if paper_case else None
    figno = "5" if direction == "push" else "6"
    rows.append(Row.text(f"Fig. {figno} mu_l = {mu:g}: loading", seq[0] if seq else None, load))
    rows.append(
        Row.text(
            f"Fig. {figno} mu_l = {mu:g}: unloading",
            seq[1] if seq else None,
            unload,
            "the paper does not describe this unloading" if seq and seq[1] is None else "",
        )
    )
    if direction == "push" and paper_case:
        # Fig. 5: "No hysteresis occurs" for mu_l = 0, "hysteresis occurs" for mu_l = 0.5
        w = path.input_work
        q = f"Fig. 5 mu_l = {mu:g}: energy dissipated per cycle"
        note = "work of F_A over the closed cycle [EI/r_o]"
        if mu == 0:
            rows.append(Row(q, "0 (no hysteresis)", f"{w:.2e}", f"{w:+.2e}", abs(w) < 1e-6, note))
        else:
            rows.append(Row(q, "> 0 (hysteresis)", f"{w:.5f}", "n/a", w > 1e-6, note))
    return rows


def write_cycle_figure(out: str | FsPath, fig: str, paths: Sequence[Path]) -> list[str]:
    """``fig``.png (F_A against Delta_l, :func:`~elastica_nlp.plots.plotting.plot_cycle`), ``fig``.csv
    (every equilibrium of every path) and ``fig``.json (the summaries) in ``out``; returns the files."""
    out = FsPath(out)
    plot_cycle(list(paths), out / f"{fig}.png")
    write_paths_csv(out / f"{fig}.csv", paths)
    write_json(out / f"{fig}.json", {"units": UNITS, "paths": [path_summary(p) for p in paths]})
    return [str(out / f"{fig}.{ext}") for ext in ("png", "csv", "json")]


def run_cycles(
    out: str | FsPath,
    *,
    directions: Sequence[str] = ("push", "pull"),
    mu_walls: Sequence[float] = (0.0, 0.5),
    psi_deg: float = PSI_DEG,
    eta: float = ETA,
    mu_clamp: float = MU_CLAMP,
    dF: float = 0.1,
    discretisation: Discretisation | None = None,
    options: SolverOptions | None = None,
    progress: Progress | None = None,
    run: PaperRun | None = None,
) -> PaperRun:
    """Figs 5 (push) and 6 (pull): load-unload cycles for each wall friction, with the rows
    Delta_l_max, pattern sequences and dissipated energy. Writes fig5_push.{png,csv,json}
    and fig6_pull.{png,csv,json} to ``out``."""
    out = FsPath(out)
    run = run or PaperRun()
    channel = CircularChannel.from_degrees(psi_deg, eta)
    paper_case = (psi_deg, eta, mu_clamp) == (PSI_DEG, ETA, MU_CLAMP)
    for direction in directions:
        fig = "fig5_push" if direction == "push" else "fig6_pull"
        paths = []
        for mu in mu_walls:
            friction = Friction(mu_wall=mu, mu_clamp=mu_clamp)
            name = f"cycle_{direction}_mu{mu:g}"
            t0 = time.perf_counter()
            p = load_unload(
                channel,
                friction,
                direction=direction,
                dF=dF,
                discretisation=discretisation,
                options=options,
                progress=_tagged(progress, f"{fig} mu_l={mu:g}"),
            )
            run.timings[name] = time.perf_counter() - t0
            run.paths[name] = p
            paths.append(p)
            run.rows += cycle_rows(p, paper_case=paper_case)
        run.files += write_cycle_figure(out, fig, paths)
    return run


def run_sinusoid(
    out: str | FsPath,
    *,
    amplitude: float = 0.3,
    cycles: float = 2.0,
    steps_per_quarter: int = 12,
    psi_deg: float = PSI_DEG,
    eta: float = ETA,
    mu_wall: float = 0.5,
    mu_clamp: float = MU_CLAMP,
    discretisation: Discretisation | None = None,
    options: SolverOptions | None = None,
    progress: Progress | None = None,
    run: PaperRun | None = None,
    name: str = "fig7_sinusoid",
    save_every: int = 10,
) -> PaperRun:
    """Fig. 7: sinusoidal input; rows for the output amplitudes. Writes ``name``.{png,csv,json}.

    The CSV is rewritten atomically every ``save_every`` samples while the run goes on.
    """
    out = FsPath(out)
    run = run or PaperRun()
    channel = CircularChannel.from_degrees(psi_deg, eta)
    friction = Friction(mu_wall=mu_wall, mu_clamp=mu_clamp)
    csv = out / f"{name}.csv"
    calls = [0]

    def save(p: Path) -> None:
        # every few samples: each atomic write is fsync'ed, which is slow on some file systems
        calls[0] += 1
        if calls[0] % save_every == 0:
            write_paths_csv(csv, [p], [sinusoid_times(p, amplitude)])

    t0 = time.perf_counter()
    p = sinusoid(
        channel,
        friction,
        amplitude=amplitude,
        cycles=cycles,
        steps_per_quarter=steps_per_quarter,
        discretisation=discretisation,
        options=options,
        progress=_tagged(progress, "fig7"),
        on_step=save,
    )
    run.timings[name] = time.perf_counter() - t0
    run.paths[name] = p
    summary, files = write_sinusoid_figure(out, name, p, amplitude)
    run.files += files
    paper_case = (psi_deg, eta, mu_wall, mu_clamp, amplitude) == (PSI_DEG, ETA, 0.5, MU_CLAMP, 0.3)
    run.rows += sinusoid_rows(summary, paper_case=paper_case, cycles=cycles)
    return run


def write_sinusoid_figure(
    out: str | FsPath, name: str, path: Path, amplitude: float
) -> tuple[dict, list[str]]:
    """``name``.csv (every equilibrium with its time t [input periods]), ``name``.json (the summary
    with the ST/RB phases and the event times) and ``name``.png (:func:`plot_sinusoid`) in ``out``.

    Returns
    -------
    (dict, list of str)
        The summary written to the JSON file, and the files.
    """
    out = FsPath(out)
    t = sinusoid_times(path, amplitude)
    write_paths_csv(out / f"{name}.csv", [path], [t])
    summary = path_summary(path)
    summary["phases"] = output_phases(path, t)
    index: dict[int, int] = {}
    for i, r in enumerate(path.results):
        index.setdefault(id(r), i)  # the first equilibrium that is the event's
    summary["event_times"] = [float(t[index[id(e.result)]]) for e in path.events]
    write_json(out / f"{name}.json", summary)
    plot_sinusoid(path, out / f"{name}.png", amplitude=amplitude)
    return summary, [str(out / f"{name}.{ext}") for ext in ("png", "csv", "json")]


def sinusoid_rows(summary: dict, *, paper_case: bool, cycles: float) -> list[Row]:
    """The Fig. 7 rows (output amplitude on the top and in the valley) from a sinusoid's summary;
    checked against :data:`PAPER` if ``paper_case`` (the paper's parameters and amplitude 0.3 [r_o])
    and the run reaches the extreme (a top needs half a period, a valley a whole one)."""
    rows = []
    for key, q, needs in (
        ("output_top", "Fig. 7: output amplitude, top", 0.5),
        ("output_valley", "Fig. 7: output amplitude, valley", 1.0),
    ):
        if paper_case and cycles >= needs:
            rows.append(Row.number(q, PAPER[key], summary[key], PRINTED))
        else:
            rows.append(Row(q, "-", f"{summary[key] + 0.0:.5f}", "n/a", None, "settings differ from Fig. 7"))
    return rows


def _max_insertion_case(
    out: FsPath, psi_deg: float, mu_clamp: float, mu_wall: float, dF, disc, opts, progress
):
    channel = CircularChannel.from_degrees(psi_deg, ETA)
    m = max_insertion(
        channel,
        Friction(mu_wall=mu_wall, mu_clamp=mu_clamp),
        direction="push",
        dF=dF,
        discretisation=disc,
        options=opts,
        progress=_tagged(progress, f"psi={psi_deg:g} mu_B={mu_clamp:g}"),
    )
    stem = f"max_insertion_psi{psi_deg:g}_muB{mu_clamp:g}"
    write_json(out / f"{stem}.json", {**m.to_dict(), "units": UNITS})
    m.path.to_csv(out / f"{stem}.csv")
    return m, [str(out / f"{stem}.json"), str(out / f"{stem}.csv")]


def threshold_row(th: dict, dl_c: float, dl_t: float) -> Row:
    """The row of the threshold amplitude (Section 4.3, "below 0.16 ... the output end will not move").

    Parameters
    ----------
    th : dict
        The result of :func:`threshold_amplitude` (Fig. 7 settings).
    dl_c, dl_t : float
        Delta_l_max^(C) and |Delta_l_max^(T)| [r_o] with mu_l = 0.5, shown in the note: B first
        slips where the input reaches the smaller of them.
    """
    tol = th["tol"]
    return Row.number(
        "Fig. 7 settings: amplitude below which the output never moves",
        PAPER["threshold_amplitude"],
        th["threshold"],
        0.01 + tol,
        f"paper: 'below 0.16' (about); one-cycle bisection to +-{tol / 2:g}; "
        f"first slip on the {th['first_slip']} stroke; min(Delta_l_max^(C), Delta_l_max^(T)) "
        f"= {min(dl_c, dl_t):.5f}",
        digits=4,
    )


def section6_rows(m165: MaxInsertion, m120: MaxInsertion) -> list[Row]:
    """The two cases quoted in Section 6 (eta = 0.8, mu_l = 0.5, mu_B = 0.3): psi = 165 deg gives
    Delta_l_max^(C) = 0.159 in point contact, psi = 120 deg none (B slips at once)."""
    rows = [
        Row.number("psi = 165 deg, mu_B = 0.3, mu_l = 0.5: Delta_l_max^(C)", PAPER["dl_max_C_psi165_muB0.3"],
                   m165.dl_max, PRINTED),
        Row.text("psi = 165 deg, mu_B = 0.3, mu_l = 0.5: contact at protrusion", "point",
                 m165.contact_at_protrusion),
    ]  # fmt: skip
    ours = "does not exist" if m120.dl_max is None else f"{m120.dl_max:.5f}"
    rows.append(
        Row.text(
            "psi = 120 deg, mu_B = 0.3: Delta_l_max^(C)",
            "does not exist",
            ours,
            f"B slips at once: mu_B = 0.3 < cot(psi/2) = {1 / math.tan(math.radians(60)):.4f}",
        )
    )
    return rows


def range_row(values: Sequence[float], note: str, *, psi_deg: float = PSI_DEG, eta: float = ETA) -> Row:
    """Section 6: "In general, Delta_l_max^(C) is between psi(1-eta)/4 and psi(1-eta)/2" for
    the values [r_o] of one channel (psi_deg [deg], eta)."""
    psi = math.radians(psi_deg)
    lo, hi = psi * (1 - eta) / 4, psi * (1 - eta) / 2
    inside = all(lo <= v <= hi for v in values)
    return Row(
        "Delta_l_max^(C) within [psi(1-eta)/4, psi(1-eta)/2]",
        f"[{lo:.4f}, {hi:.4f}]",
        ", ".join(f"{v:.4f}" for v in values),
        "inside" if inside else "outside",
        inside,
        note,
    )


def run_paper(
    out: str | FsPath,
    *,
    dF: float = 0.1,
    sinusoid_steps_per_quarter: int = 12,
    with_sinusoid: bool = True,
    with_threshold: bool = True,
    threshold_tol: float = 1e-3,
    discretisation: Discretisation | None = None,
    options: SolverOptions | None = None,
    progress: Progress | None = None,
) -> PaperRun:
    """All key results of Sections 4 and 6 with the paper's parameters; writes every figure
    with its CSV and JSON to ``out`` and the table as paper_table.{txt,csv,json}."""
    out = FsPath(out)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    run = run_cycles(out, dF=dF, discretisation=discretisation, options=options, progress=progress)
    if with_sinusoid:
        run_sinusoid(
            out,
            steps_per_quarter=sinusoid_steps_per_quarter,
            discretisation=discretisation,
            options=options,
            progress=progress,
            run=run,
        )
    if with_threshold:
        t0 = time.perf_counter()
        th = threshold_amplitude(
            CircularChannel.from_degrees(PSI_DEG, ETA),
            Friction(0.5, MU_CLAMP),
            tol=threshold_tol,
            discretisation=discretisation,
            options=options,
            progress=_tagged(progress, "threshold"),
        )
        run.timings["threshold"] = time.perf_counter() - t0
        write_json(out / "threshold.json", {**th, "units": UNITS})
        run.files.append(str(out / "threshold.json"))
        run.extra["threshold"] = th
        dl_c = run.paths["cycle_push_mu0.5"].meta["dl_max"]
        dl_t = abs(run.paths["cycle_pull_mu0.5"].meta["dl_max"])
        run.rows.append(threshold_row(th, dl_c, dl_t))
    t0 = time.perf_counter()
    m165, files = _max_insertion_case(out, 165.0, 0.3, 0.5, dF, discretisation, options, progress)
    run.files += files
    m120, files = _max_insertion_case(out, 120.0, 0.3, 0.5, dF, discretisation, options, progress)
    run.files += files
    run.rows += section6_rows(m165, m120)
    run.timings["max_insertion_cases"] = time.perf_counter() - t0
    vals = [abs(run.paths[f"cycle_push_mu{m:g}"].meta["dl_max"]) for m in (0.0, 0.5)]
    run.rows.append(range_row(vals, "Section 6; mu_l = 0 and 0.5"))
    run.timings["total"] = time.perf_counter() - t_start
    table = format_table(run.rows)
    atomic_write_text(out / "paper_table.txt", table + "\n")
    write_csv(out / "paper_table.csv", [r.to_dict() for r in run.rows])
    write_json(
        out / "paper_table.json",
        {"rows": [r.to_dict() for r in run.rows], "all_ok": run.ok, "units": UNITS},
    )
    run.files += [str(out / f"paper_table.{ext}") for ext in ("txt", "csv", "json")]
    return run


def add_script_options(ap) -> None:
    """The options every paper script shares: ``--nodes`` and ``--quiet``."""
    ap.add_argument(
        "--nodes",
        type=int,
        default=None,
        help=f"shooting intervals per segment (default {Discretisation().nodes})",
    )
    ap.add_argument("--quiet", "-q", action="store_true", help="no progress on stderr")


def _stderr(msg: str) -> None:
    import sys

    print(msg, file=sys.stderr, flush=True)


def script_numerics(args) -> tuple[Discretisation | None, Callable[[str], None] | None]:
    """(discretisation, progress callback) from the options of :func:`add_script_options`."""
    disc = None if args.nodes is None else Discretisation(nodes=args.nodes)
    return disc, (None if args.quiet else _stderr)
