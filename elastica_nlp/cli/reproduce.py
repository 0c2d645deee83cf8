"""``elastica-nlp reproduce``: the whole paper in one command
(:func:`elastica_nlp.paper.reproduce.reproduce`).

Registered in :func:`elastica_nlp.cli.app.build_parser` by :func:`add_parser`;
:func:`elastica_nlp.cli.app.main`
turns a ``ValueError`` into exit status 2 and a failed computation into 1. The command exits with
status 1 too when a checked value disagrees with the paper or a worker process was killed, 130
after Ctrl-C and 143 after SIGTERM (the finished jobs kept in the journal, and the message says
what the folder holds). A second run into a folder in use is refused at once (exit status 2).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path as FsPath

from .._validate import check_count
from ..files.io import clean
from ..paper.reproduce import (
    COMPLETE_MARK,
    JOURNAL,
    ReproduceInterrupted,
    ReproduceSettings,
    WorkerDied,
    default_workers,
    reproduce,
)
from ..paper.values import format_table
from ..runtime.progress import progress_bar

__all__ = ["add_parser"]

_DEFAULT = ReproduceSettings()
_QUICK = ReproduceSettings.quick()


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``reproduce`` subcommand to ``subparsers`` (of :func:`elastica_nlp.cli.app.build_parser`)."""
    from .common import _add_numerics, _out_dir

    p = subparsers.add_parser(
        "reproduce",
        help="the whole paper: Figs 5, 6, 7, 9, 10, 11 and report.md with every printed value against ours",
        description="Reproduce Figs 5, 6, 7, 9, 10 and 11 of Liu & Chen (2012) with the paper's parameters: "
        "each figure as its own PNG with CSV and JSON, and report.md, a table of every value the paper "
        "prints against ours with the difference, the figures, the settings and the software versions. "
        "The independent parts run in parallel processes; the files do not depend on their number. "
        "Exit status 1 if a checked value disagrees with the paper.",
    )
    p.add_argument(
        "--out",
        type=_out_dir,
        default=FsPath("results"),
        metavar="DIR",
        help="output folder (default ./results)",
    )
    p.add_argument(
        "--points",
        type=int,
        default=None,
        help=f"mu_B values per curve of Figs 9-11, from 0 to --mu-max (default {_DEFAULT.points}; "
        f"--quick {_QUICK.points})",
    )
    p.add_argument(
        "--mu-max",
        type=float,
        default=None,
        help=f"largest mu_B [-] of Figs 9-11, above cot(60 deg) = 0.57735 (default {_DEFAULT.mu_max:g})",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help=f"processes (default: the {default_workers()} cores available; 1: serial)",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help=f"coarse run (a few mu_B values, force steps of {_QUICK.dF:g} in Figs 5-6, threshold "
        f"amplitude to {_QUICK.threshold_tol:g}): the same checks, drawn coarser",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help=f"take the jobs a stopped run (same settings) finished from DIR/{JOURNAL} and run the rest "
        f"(the folder is complete when DIR/{COMPLETE_MARK} is there and DIR/{JOURNAL} is not)",
    )
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    _add_numerics(p, "finished job")
    p.set_defaults(func=_cmd_reproduce)
    return p


def _settings(args: argparse.Namespace) -> ReproduceSettings:
    kw = {
        k: getattr(args, k) for k in ("points", "mu_max", "nodes", "substeps") if getattr(args, k) is not None
    }
    return ReproduceSettings.quick(**kw) if args.quick else ReproduceSettings(**kw)


def _cmd_reproduce(args: argparse.Namespace, mode: str) -> int:
    from .common import PROG, _prepare_out

    settings = _settings(args)  # every value checked before any computation
    if args.workers is not None:
        check_count("workers", args.workers, 1)
    _prepare_out(args.out)
    try:
        # reproduce() takes the folder's lock, sets the bar's total to its number of jobs and
        # advances it per finished job
        with progress_bar("reproduce", unit="job", mode=mode) as progress:
            run = reproduce(
                args.out, settings=settings, workers=args.workers, progress=progress, resume=args.resume
            )
    except ReproduceInterrupted as exc:  # says what the folder holds and how to continue
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 143 if exc.signal == "SIGTERM" else 130
    except WorkerDied as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(clean({"rows": [r.to_dict() for r in run.rows], "all_ok": run.ok}), indent=2))
    else:
        print(
            "Liu & Chen (2012): paper vs ours (psi = 150 deg, eta = 0.8, mu_B = 1 unless stated; "
            "lengths / r_o)"
        )
        print()
        print(format_table(run.rows))
        print()
        t = run.timings
        parts = ", ".join(f"{k} ({v['jobs']}) {v['cpu']:.1f} s" for k, v in run.parts.items())
        print(
            f"wall time {t['wall']:.1f} s with {run.workers} worker(s): computing {t['compute']:.1f} s, "
            f"writing files and figures {t['write']:.1f} s; CPU time of the {run.jobs} jobs {t['cpu']:.1f} s "
            f"({parts})"
        )
        checked = sum(r.ok is not None for r in run.rows)
        print(
            f"{checked - len(run.failed)} of {checked} checked values agree; wrote {len(run.files)} files, "
            f"report {args.out / 'report.md'}"
        )
    if not run.ok:
        failed = "; ".join(r.quantity for r in run.failed)
        print(f"{PROG}: error: differs from the paper: {failed}", file=sys.stderr)
        return 1
    return 0
