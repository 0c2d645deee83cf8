"""Command-line interface ``elastica-nlp`` (console script, :func:`main`).

Subcommands::

    elastica-nlp max-insertion [--direction push|pull] [--json] [--bench] [--out DIR [--resume]]
    elastica-nlp cycle         [--direction push|pull] [--dF 0.1] [--json] [--out DIR [--resume]]
    elastica-nlp sinusoid      [--amplitude 0.3] [--cycles 2] [--json] [--out DIR [--resume]]
    elastica-nlp paper         [--out results]
    elastica-nlp sweep KIND    [--psi-deg V ...] [--mu-clamp V ...] ... [--workers N | --dask ADDR]

``max-insertion``, ``cycle`` and ``sinusoid`` take the channel and friction options
``--psi-deg`` (150, in (0, 180)), ``--eta`` (0.8), ``--mu-wall`` (0.5), ``--mu-clamp`` (1.0) and
``--config FILE.json``; every command takes ``--nodes``, ``--substeps`` and ``--quiet``
(``paper`` uses the paper's parameters). Options must be spelled out in full (no
abbreviations: ``--psi`` is an error, not ``--psi-deg``). All quantities are dimensionless
(Liu & Chen 2012, eq. 4-5): lengths / r_o, forces / (EI/r_o^2), work / (EI/r_o); with a physical
set-up (``--bench``, or ``--r-outer``, ``--r-inner`` and ``--EI`` or the strip section; see
:mod:`elastica_nlp.cli.units`) results also come in mm, N and mJ, and ``--amplitude-mm``,
``--dF-N``, ``--F-limit-N`` take inputs in them. ``sweep`` is :mod:`elastica_nlp.cli.sweep`,
``calibrate`` :mod:`elastica_nlp.cli.calibrate`, ``reproduce`` :mod:`elastica_nlp.cli.reproduce`.

This module parses and checks the options, shows the progress and prints the results; what
``max-insertion``, ``cycle``, ``sinusoid`` and ``sweep`` compute and write is
:mod:`elastica_nlp.cli.commands`, which prints nothing.

With ``--out DIR`` the three path commands keep a checkpoint ``DIR/<stem>.checkpoint.jsonl``
(:mod:`elastica_nlp.files.checkpoint`) with every finished step; after a stop (kill, Ctrl-C, crash)
the same command with ``--resume`` continues from it and gives the result of an uninterrupted
run, bit for bit. A checkpoint of an unfinished run is never replaced without ``--resume``.

Results go to stdout; progress to stderr (:mod:`elastica_nlp.runtime.progress`): one bar with the current
state when stderr is a terminal, only notes otherwise, a line per equilibrium with ``--verbose``,
nothing with ``--quiet``. Exit status: 0 success,
1 computation failed (or, for ``paper``, a result disagrees with the paper), 2 bad input.
Errors print one line ``elastica-nlp: error: ...`` on stderr, without a traceback.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path as FsPath

from .._validate import check_count, check_positive
from .._version import __version__
from ..channels import Channel, CircularChannel, load_channel
from ..drivers.paths import Path, sinusoid_samples
from ..files.checkpoint import checkpoint_info
from ..files.datafile import DataFileError
from ..mechanics.equilibrium import EquilibriumError
from ..model.inputs import Discretisation, Friction
from ..model.units import PAPER_BENCH, PhysicalSetup
from ..paper.values import event_letter, format_table, run_paper
from ..runtime.interrupt import deferred_interrupts
from ..runtime.progress import Progress, progress_bar, resolve_mode
from ..stepping.stepper import StepperError
from . import sweep as cli_sweep
from .calibrate import add_parser as _add_calibrate_parser
from .commands import CommandResult, run_cycle, run_max_insertion, run_sinusoid
from .common import (
    PROG,
    _add_numerics,
    _disc,
    _out_dir,
    _out_folder,
    _print_json,
)
from .config import load_config
from .reproduce import add_parser as add_reproduce_parser
from .units import (
    add_si_input,
    add_si_options,
    apply_si_geometry,
    physical_setup,
    resolve_si_inputs,
    si_text,
)

__all__ = ["main", "build_parser"]


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """argparse that raises instead of exiting, so that :func:`main` prints one line and returns.

    Abbreviations are off (``allow_abbrev=False``): ``--psi 160`` is an error rather than a
    silent ``--psi-deg``, which ``--config`` would then have overridden unnoticed.
    """

    def __init__(self, *args, **kwargs) -> None:
        kwargs["allow_abbrev"] = False
        super().__init__(*args, **kwargs)

    def error(self, message: str):  # type: ignore[override]
        raise _UsageError(f"{message} (see '{self.prog} --help')")


def _add_physics(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("channel and friction (dimensionless)")
    g.add_argument(
        "--channel",
        type=FsPath,
        default=None,
        metavar="FILE.toml",
        help="channel shape from a TOML file (kind = circular, elliptic or centreline; see the section "
        "Channels of docs/guide.md); instead of --psi-deg/--eta",
    )
    g.add_argument(
        "--psi-deg",
        type=float,
        default=None,
        help="span angle psi [deg] of the paper's circular channel, in (0, 180) (default 150)",
    )
    g.add_argument(
        "--eta", type=float, default=None, help="radius ratio r_i/r_o [-], in (0, 1) (default 0.8)"
    )
    g.add_argument("--mu-wall", type=float, default=0.5, help="wall friction mu_l [-] (default 0.5)")
    g.add_argument("--mu-clamp", type=float, default=1.0, help="friction at clamp B, mu_B [-] (default 1.0)")
    g.add_argument(
        "--config",
        type=FsPath,
        default=None,
        metavar="FILE.json",
        help="JSON file with any of these options by name (psi_deg, eta, mu_wall, mu_clamp, ...); "
        "options given on the command line win",
    )
    add_si_options(p)
    _add_numerics(p)


def _add_force(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--direction", choices=("push", "pull"), default="push", help="push: compression, pull: tension"
    )
    p.add_argument(
        "--dF", type=float, default=None, help="force increment [EI/r_o^2] (default 0.1, as the paper)"
    )
    add_si_input(p, "dF_N")
    add_si_input(p, "F_limit_N")
    p.add_argument(
        "--F-limit",
        type=float,
        default=None,
        help="your own cap on |F_A| [EI/r_o^2]: an error if reached before clamp B slips or is shown "
        "to hold at every force (default: no cap)",
    )


def _add_out(p: argparse.ArgumentParser, files: str) -> None:
    p.add_argument(
        "--out",
        type=_out_dir,
        default=None,
        metavar="DIR",
        help=f"write {files} here, and keep the run's checkpoint DIR/<stem>.checkpoint.jsonl as it goes",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the run checkpointed in --out after a stop (its saved steps are replayed, "
        "the result is that of an uninterrupted run); starts afresh if there is no checkpoint",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``elastica-nlp`` (subcommands max-insertion, cycle, sinusoid, paper,
    sweep, calibrate, reproduce)."""
    parser = _Parser(
        prog=PROG,
        description="Planar elastica (guidewire) in a channel with friction, after Liu & Chen (2012): the "
        "paper's circular channel (--psi-deg, --eta) or a channel from a TOML file (--channel: circular, "
        "elliptic or along a centreline; sweep also takes --aspect for ellipses). Dimensionless: lengths / "
        "r_o, forces / (EI/r_o^2).",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser(
        "max-insertion",
        help="Delta_l_max: largest insertion (push) or extraction (pull) before clamp B slips",
        description="Raise |F_A| by dF until clamp B slips; report Delta_l_max (Figs 9-11).",
    )
    _add_force(p)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    _add_out(p, "max_insertion_<direction>.json/.csv")
    _add_physics(p)
    p.set_defaults(func=_cmd_max_insertion)

    p = sub.add_parser(
        "cycle",
        help="force-controlled load-unload cycle (Figs 5-6)",
        description="Raise |F_A| by dF until B slips, then lower it to zero; locate every transition.",
    )
    _add_force(p)
    p.add_argument("--json", action="store_true", help="print the JSON summary instead of text")
    _add_out(p, "cycle_<direction>.csv/.json/.png")
    _add_physics(p)
    p.set_defaults(func=_cmd_cycle)

    p = sub.add_parser(
        "sinusoid",
        help="sinusoidal input Delta_l_A = a sin(2 pi t) (Fig. 7)",
        description="Displacement-controlled sinusoidal input at A; the output end B lags behind. Every "
        "reversal (t = 1/4, 3/4, ...) up to --cycles and the end point t = cycles are samples.",
    )
    p.add_argument("--amplitude", type=float, default=None, help="input amplitude a [r_o] (default 0.3)")
    add_si_input(p, "amplitude_mm")
    p.add_argument("--cycles", type=float, default=2.0, help="number of periods, > 0 (default 2)")
    p.add_argument(
        "--steps-per-quarter", type=int, default=12, help="samples per quarter period (default 12)"
    )
    p.add_argument("--save-every", type=int, default=5, help="rewrite the CSV every N samples (default 5)")
    p.add_argument("--json", action="store_true", help="print the JSON summary instead of text")
    _add_out(p, "sinusoid.csv/.json/.png")
    _add_physics(p)
    p.set_defaults(func=_cmd_sinusoid)

    p = sub.add_parser(
        "paper",
        help="reproduce the paper's key results and print 'quantity | paper | ours | difference'",
        description="Figs 5-7, the four Delta_l_max, the threshold amplitude and two cases of Section 6, "
        "with the paper's parameters (so no channel, friction or --config options); writes CSV, JSON and "
        "PNG files to --out.",
    )
    p.add_argument(
        "--out",
        type=_out_dir,
        default=FsPath("results"),
        metavar="DIR",
        help="output folder (default ./results)",
    )
    p.add_argument(
        "--dF", type=float, default=0.1, help="force increment of Figs 5-6 [EI/r_o^2] (default 0.1)"
    )
    p.add_argument("--steps-per-quarter", type=int, default=12, help="Fig. 7 samples per quarter period")
    p.add_argument(
        "--threshold-tol",
        type=float,
        default=1e-3,
        help="bisection bracket for the threshold amplitude [r_o]",
    )
    p.add_argument("--no-threshold", action="store_true", help="skip the threshold-amplitude bisection")
    p.add_argument("--no-sinusoid", action="store_true", help="skip Fig. 7")
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    _add_numerics(p)
    p.set_defaults(func=_cmd_paper)
    cli_sweep.add_parser(sub)
    _add_calibrate_parser(sub)
    add_reproduce_parser(sub)
    return parser


def _options(parser: argparse.ArgumentParser, command: str) -> dict[str, str]:
    """dest -> long option of ``command`` (e.g. 'psi_deg' -> '--psi-deg')."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = {}
    for action in sub.choices[command]._actions:
        longs = [o for o in action.option_strings if o.startswith("--")]
        if longs:
            out[action.dest] = longs[0]
    return out


def _inputs(args) -> tuple[Channel, Friction, Discretisation | None, PhysicalSetup | None]:
    """Channel, friction, grid and physical set-up (None: dimensionless) of a path command."""
    apply_si_geometry(args, channel_file=args.channel is not None)
    if args.channel is not None:
        if args.psi_deg is not None or args.eta is not None:
            raise ValueError(
                f"give the channel either as a file (--channel {args.channel}) or as the paper's circle "
                "(--psi-deg, --eta), not both"
            )
        channel: Channel = load_channel(args.channel)
    else:
        psi_deg = 150.0 if args.psi_deg is None else args.psi_deg
        channel = CircularChannel.from_degrees(psi_deg, 0.8 if args.eta is None else args.eta)
    friction = Friction(mu_wall=args.mu_wall, mu_clamp=args.mu_clamp)
    disc = _disc(args)
    if disc is not None:
        channel.check_discretisation(disc.nodes)
    if args.bench and not math.isclose(channel.paper_fields.get("eta", math.nan), PAPER_BENCH.eta):
        raise ValueError(
            "--bench needs the paper's circular channel with eta = 0.8 (r_i/r_o = 8 cm / 10 cm), got "
            f"{channel.label}"
        )
    setup = physical_setup(args, [channel.eta] if hasattr(channel, "eta") else None)
    return channel, friction, disc, setup


_positive = check_positive


def _count(name: str, value: int, lo: int = 1) -> int:
    return check_count(name, value, lo)


def _with_source(msg: str, args: argparse.Namespace | None) -> str:
    """Add where the offending value came from: the option, or the key of the config file."""
    head = msg.split(" ", 1)[0]
    if args is None or not getattr(args, "command", None) or msg.startswith("config file"):
        return msg
    from_config = getattr(args, "_from_config", {})
    if head in from_config:
        return f"{msg} (key {head!r} in config file {str(args.config)!r})"
    flag = _options(build_parser(), args.command).get(head)
    return f"{msg} (option {flag})" if flag else msg


def _checkpoint(args: argparse.Namespace, stem: str, progress: Progress) -> tuple[FsPath | None, bool]:
    """The checkpoint of this run in ``--out`` and whether to resume it.

    A checkpoint of a stopped run (not complete, not failed, with steps saved) is never replaced
    without ``--resume``: that would throw away its work. A failed run would fail again the
    same way, so its checkpoint is replaced.
    """
    if args.out is None:
        if args.resume:
            raise ValueError("--resume needs --out DIR: a run's checkpoint is kept in its output folder")
        return None, False
    ck = args.out / f"{stem}.checkpoint.jsonl"
    info = checkpoint_info(ck)
    args._checkpoint = ck
    if args.resume:
        if info is None:
            progress.note(f"no checkpoint {ck}: starting afresh")
        else:
            state = "complete" if info["complete"] else "stopped"
            progress.note(f"resuming the {state} run in {ck} ({info['operations']} steps saved)")
    elif info is not None and not (info["complete"] or info["failed"]) and info["operations"] > 0:
        raise ValueError(
            f"{str(ck)!r} holds the checkpoint of an unfinished run: continue it with --resume, "
            "or delete the file to start afresh"
        )
    return ck, args.resume


# -- printing --------------------------------------------------------------------------------
def _one_line(msg: object) -> str:
    return " ".join(str(msg).split())


def _fmt(x: float | None, digits: int = 6) -> str:
    return "none" if x is None else f"{x:.{digits}f}"


def _header(kind: str, channel: Channel, friction: Friction) -> str:
    paper = channel.paper_fields
    shape = f"psi = {paper['psi_deg']:g} deg, eta = {paper['eta']:g}" if paper else channel.label
    return f"{kind}: {shape}, mu_wall = {friction.mu_wall:g}, mu_clamp = {friction.mu_clamp:g}"


def _event_lines(path: Path) -> list[str]:
    mu = path.friction.mu_wall
    lines = []
    for e in path.events:
        v = e.result.values
        letter = event_letter(e, mu) or "-"
        lines.append(
            f"  {letter:>2}  {e.kind:<14} F_A = {v['F_A']:+9.4f}  dl = {v['dl']:+.6f}  "
            f"dl_A = {v['dl_A']:+.6f}  dl_B = {v['dl_B']:+.6f}   {e.before} -> {e.after}"
        )
    return lines


def _print_files(summary: dict, out: FsPath | None) -> None:
    """The files of a summary, named relative to ``out`` there, with the folder on the terminal."""
    for f in summary.get("files", []):
        print(f"  wrote {f if out is None else out / f}")


def _print_max_insertion(
    r: CommandResult, direction: str, channel: Channel, friction: Friction, out: FsPath | None
) -> None:
    d = r.summary
    sup = "C" if direction == "push" else "T"
    print(_header(f"Delta_l_max^({sup}) ({direction})", channel, friction))
    if d["outcome"] == "slips_at_once":
        cot = channel.clamp_threshold
        # a threshold not known in closed form (NaN: clamps that do not mirror each other) is not shown
        below = f" < the clamp threshold {cot:.4f}" if math.isfinite(cot) else " < the start's |P_B|/|Q_B|"
        print(
            f"  dl_max does not exist: clamp B slips at once, before the rod deforms "
            f"(mu_clamp = {friction.mu_clamp:g}{below}"
            f"{', ' + formula if (formula := channel.clamp_threshold_formula) else ''})"
        )
    elif d["outcome"] == "holds":
        print("  dl_max does not exist: no maximal insertion, clamp B holds at every force")
        print(f"  reason: {d['reason']}")
    else:
        print(f"  dl_max = {d['dl_max']:.6f} r_o")
        print(f"  F_max  = {d['F_max']:+.6f} EI/r_o^2")
        print(f"  contact at protrusion: {d['contact_at_protrusion']}")
    if r.si:
        print(si_text(r.si))
    print("  transitions (letter as in the paper's Figs 5-6):")
    print("\n".join(_event_lines(r.path)))
    _print_files(d, out)


def _print_cycle(
    r: CommandResult, direction: str, channel: Channel, friction: Friction, seconds: float, out: FsPath | None
) -> None:
    s, p = r.summary, r.path
    F_max = s["F_max"]
    sup = "C" if direction == "push" else "T"
    print(_header(f"load-unload cycle ({direction}, dF = {s['dF']:g})", channel, friction))
    if s["outcome"] == "slips":
        print(f"  dl_max = Delta_l_max^({sup}) = {_fmt(s['dl_max'])} r_o   at F_max = {F_max:+.6f} EI/r_o^2")
        print(f"  contact at protrusion: {s['contact_at_protrusion']}")
    else:
        turn = "" if s["outcome"] == "slips_at_once" else f"; loading turned at F_A = {F_max:+.6f} EI/r_o^2"
        print(f"  dl_max does not exist ({s['reason']}){turn}")
    print(f"  energy dissipated (work of F_A over the cycle) = {s['energy_dissipated']:.6g} EI/r_o")
    if r.si:
        print(si_text(r.si))
    print(f"  {len(p.results)} equilibria, {len(p.events)} transitions ({seconds:.1f} s):")
    print("\n".join(_event_lines(p)))
    _print_files(s, out)


def _print_sinusoid(
    r: CommandResult,
    amplitude: float,
    cycles: float,
    channel: Channel,
    friction: Friction,
    seconds: float,
    out: FsPath | None,
) -> None:
    s, p = r.summary, r.path
    print(_header(f"sinusoid (amplitude {amplitude:g} r_o, {cycles:g} cycles)", channel, friction))
    print(f"  output amplitude: top {s['output_top']:.6f} r_o, valley {s['output_valley']:.6f} r_o")
    for lm in s["lost_motion"]:
        if lm["travel"] is None:
            print(f"  reversal at dl_A = {lm['reversal_input']:+.4f}: the output does not move again")
        else:
            print(
                f"  reversal at dl_A = {lm['reversal_input']:+.4f}: lost motion {lm['travel']:.6f} r_o "
                f"(output moves again at dl_A = {lm['output_moves_at']:+.6f})"
            )
    print("  output end phases (ST: B stuck, RB: rigid body):")
    for ph in s["phases"]:
        print(f"    {ph['phase']}  t = {ph['start']:.4f} .. {ph['end']:.4f}")
    if r.si:
        print(si_text(r.si))
    print(f"  {len(p.results)} equilibria, {len(p.events)} transitions ({seconds:.1f} s)")
    _print_files(s, out)


# -- commands --------------------------------------------------------------------------------
def _setup_source(args) -> str:
    """How the physical set-up was given, for the summaries' ``"physical"``."""
    return "bench" if args.bench else "options"


def _force_inputs(args, setup: PhysicalSetup | None) -> tuple[float, float | None]:
    """dF and F_limit [EI/r_o^2], from the dimensionless options or their SI forms (--dF-N, --F-limit-N)."""
    resolve_si_inputs(args, setup, "dF_N", "F_limit_N")
    dF = _positive("dF", args.dF, "EI/r_o^2")
    F_limit = None if args.F_limit is None else _positive("F_limit", args.F_limit, "EI/r_o^2")
    return dF, F_limit


def _cmd_max_insertion(args, mode: str) -> int:
    channel, friction, disc, setup = _inputs(args)
    dF, F_limit = _force_inputs(args, setup)
    with (
        _out_folder(args.out),
        progress_bar(f"max-insertion {args.direction}", unit="eq", mode=mode, count_calls=True) as progress,
    ):
        ck, resume = _checkpoint(args, f"max_insertion_{args.direction}", progress)
        r = run_max_insertion(
            channel,
            friction,
            direction=args.direction,
            dF=dF,
            F_limit=F_limit,
            discretisation=disc,
            setup=setup,
            setup_source=_setup_source(args),
            out=args.out,
            checkpoint=ck,
            resume=resume,
            progress=progress,
        )
    if args.json:
        _print_json(r.summary)
    else:
        _print_max_insertion(r, args.direction, channel, friction, args.out)
    return 0


def _cmd_cycle(args, mode: str) -> int:
    channel, friction, disc, setup = _inputs(args)
    dF, F_limit = _force_inputs(args, setup)
    t0 = time.perf_counter()
    with (
        _out_folder(args.out),
        progress_bar(f"cycle {args.direction}", unit="eq", mode=mode, count_calls=True) as progress,
    ):
        ck, resume = _checkpoint(args, f"cycle_{args.direction}", progress)
        r = run_cycle(
            channel,
            friction,
            direction=args.direction,
            dF=dF,
            F_limit=F_limit,
            discretisation=disc,
            setup=setup,
            setup_source=_setup_source(args),
            out=args.out,
            checkpoint=ck,
            resume=resume,
            progress=progress,
        )
    seconds = time.perf_counter() - t0
    if args.json:
        _print_json(r.summary)
    else:
        _print_cycle(r, args.direction, channel, friction, seconds, args.out)
    return 0


def _cmd_sinusoid(args, mode: str) -> int:
    channel, friction, disc, setup = _inputs(args)
    resolve_si_inputs(args, setup, "amplitude_mm")
    amplitude = _positive("amplitude", args.amplitude, "r_o")
    samples = sinusoid_samples(args.cycles, args.steps_per_quarter)  # checks cycles and steps_per_quarter
    every = _count("save_every", args.save_every)
    t0 = time.perf_counter()
    # the first sample (t = 0) is the unloaded start: every later one is a step of the bar
    with (
        _out_folder(args.out),
        progress_bar("sinusoid", total=len(samples) - 1, unit="sample", mode=mode) as progress,
    ):
        ck, resume = _checkpoint(args, "sinusoid", progress)
        r = run_sinusoid(
            channel,
            friction,
            amplitude=amplitude,
            cycles=args.cycles,
            steps_per_quarter=args.steps_per_quarter,
            save_every=every,
            discretisation=disc,
            setup=setup,
            setup_source=_setup_source(args),
            out=args.out,
            checkpoint=ck,
            resume=resume,
            progress=progress,
        )
    seconds = time.perf_counter() - t0
    if args.json:
        _print_json(r.summary)
    else:
        _print_sinusoid(r, amplitude, args.cycles, channel, friction, seconds, args.out)
    return 0


def _cmd_paper(args, mode: str) -> int:
    dF = _positive("dF", args.dF, "EI/r_o^2")
    tol = _positive("threshold_tol", args.threshold_tol, "r_o")
    _count("steps_per_quarter", args.steps_per_quarter)
    with _out_folder(args.out), progress_bar("paper", unit="eq", mode=mode, count_calls=True) as progress:
        run = run_paper(
            args.out,
            dF=dF,
            sinusoid_steps_per_quarter=args.steps_per_quarter,
            with_sinusoid=not args.no_sinusoid,
            with_threshold=not args.no_threshold,
            threshold_tol=tol,
            discretisation=_disc(args),
            progress=progress,
        )
    if args.json:
        _print_json({"rows": [r.to_dict() for r in run.rows], "all_ok": run.ok})
    else:
        print(
            "Liu & Chen (2012): paper vs ours "
            "(psi = 150 deg, eta = 0.8, mu_B = 1 unless stated; lengths / r_o)"
        )
        print()
        print(format_table(run.rows))
        print()
        times = ", ".join(f"{k} {v:.1f} s" for k, v in run.timings.items() if k != "total")
        print(f"run time {run.timings['total']:.1f} s ({times})")
        print(f"wrote {len(run.files)} files to {args.out}")
    if not run.ok:
        failed = "; ".join(r.quantity for r in run.rows if r.ok is False)
        print(f"{PROG}: error: differs from the paper: {failed}", file=sys.stderr)
        return 1
    return 0


def _apply_config(args: argparse.Namespace, argv: list[str], parser: argparse.ArgumentParser) -> None:
    """Set options from ``--config``, except those given explicitly on the command line.

    Abbreviations are off, so an option given on the command line is one of the exact option
    strings in ``argv`` (``--eta 0.5`` or ``--eta=0.5``). The keys taken from the file are
    remembered, so that an error about one of them names the file and the key, not the option.
    """
    cfg = load_config(args.config)
    flags = _options(parser, args.command)
    given = {tok.split("=", 1)[0] for tok in argv if tok.startswith("--")}
    args._from_config = {}
    for key, value in cfg.items():
        if key not in flags:
            raise ValueError(f"config file {str(args.config)!r}: {key} does not apply to '{args.command}'")
        if flags[key] not in given:
            setattr(args, key, value)
            args._from_config[key] = str(args.config)


# -- entry point -------------------------------------------------------------------------------
def main(argv: Sequence[str] | None = None) -> int:
    """Run ``elastica-nlp`` with ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = parser.parse_args(argv)
    except _UsageError as exc:
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help, --version
        return exc.code if isinstance(exc.code, int) else 0
    mode = resolve_mode(quiet=args.quiet, verbose=args.verbose)
    try:
        if getattr(args, "config", None) is not None:
            _apply_config(args, argv, parser)
        with deferred_interrupts():  # Ctrl-C stops between steps, never inside a solve
            return args.func(args, mode)
    except ValueError as exc:
        # a bad file's message names the file and the key: no option to blame
        msg = str(exc) if isinstance(exc, DataFileError) else _with_source(str(exc), args)
        print(f"{PROG}: error: {_one_line(msg)}", file=sys.stderr)
        return 2
    except (StepperError, EquilibriumError) as exc:
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"{PROG}: error: cannot write results: {_one_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        ck = getattr(args, "_checkpoint", None)
        what = getattr(args, "_finished", "steps")
        saved = f"; the {what} finished so far are in {ck}: continue with --resume" if ck else ""
        print(f"{PROG}: error: interrupted{saved}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
