"""The ``elastica-nlp sweep`` command: parameter sweeps on local cores or a Dask cluster.

::

    elastica-nlp sweep KIND [--psi-deg V ...] [--eta V ...] [--aspect V ...] [--channel FILE.toml ...]
                            [--mu-wall V ...] [--mu-clamp V ...] [--direction push pull]
                            [--amplitude V ... | --amplitude-mm MM ...] [--zip | --cases FILE.json]
                            [--sensitivities [NAME ...]]
                            [--out DIR [--resume]] [--workers N] [--dask tcp://HOST:PORT | --dask local]
                            [--dask-timeout SECONDS]

KIND is ``max-insertion``, ``cycle`` or ``sinusoid``. The value lists span a grid (their
Cartesian product), or with ``--zip`` are paired element by element; ``--cases FILE.json`` gives
the cases explicitly (a JSON list of objects with the same keys). With ``--out DIR`` every
finished case is appended to ``DIR/sweep_<kind>.jsonl`` at once
(:mod:`elastica_nlp.studies.sweep_file`), and ``DIR/sweep_<kind>.csv`` and ``.json`` hold the rows in
case order at the end; ``--resume`` continues a stopped sweep and computes only the missing
cases. The rows are the same whichever executor ran them (:func:`elastica_nlp.studies.sweep.sweep`); the
summary and the files are :func:`elastica_nlp.cli.commands.run_sweep`'s. A sweep takes at most
:data:`~elastica_nlp.studies.sweep.MAX_SWEEP_CASES` cases. ``--dask ADDRESS`` first checks that a Dask
scheduler answers there (:func:`check_scheduler`: the connection and its handshake within
``--dask-timeout``, default 10 s): none, or a server that is not one, is one line of error.
``--sensitivities`` adds the derivatives of every case's results with respect to the named
parameters (none named: ``mu_wall mu_clamp eta psi``) as columns ``d_<result>_d_<NAME>``
(:attr:`elastica_nlp.studies.sweep.SweepRun.sensitivities`).

Exit status: 0 every case computed, 1 some case has no answer (its row says why; the files are
complete) or a computation failed outright, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import socket
import struct
import time
from pathlib import Path

from .._validate import check_range as _check_range
from ..files.io import clean
from ..model.inputs import Discretisation
from ..runtime.progress import progress_bar
from ..studies.cases_file import read_cases, source_of
from ..studies.sensitivity import DEFAULT_PARAMETERS, PARAMETER_UNITS
from ..studies.sweep import (
    CASE_KEYS,
    SweepRun,
    columns,
    grid_cases,
    normalise_cases,
    sweep_info,
    zip_cases,
)
from .commands import run_sweep
from .units import add_si_input, add_si_options, apply_si_geometry, physical_setup, resolve_si_inputs

__all__ = ["add_parser", "check_scheduler", "DASK_TIMEOUT", "MAX_DASK_TIMEOUT"]

#: Seconds a Dask scheduler has to accept the connection and send its handshake (the default of
#: --dask-timeout). Dask's own connect timeout covers the connection only: a server that accepts and
#: never answers kept the command waiting for ever, and one that answers with something else (a
#: web server, a proxy) made Dask read its first bytes as a message length (2.8 EiB).
DASK_TIMEOUT = 10.0
#: Largest --dask-timeout [s].
MAX_DASK_TIMEOUT = 600.0
#: Largest first message accepted from a scheduler [bytes]: a Dask handshake is about 60 bytes.
_MAX_HANDSHAKE_BYTES = 1 << 16

#: case key -> (option, type, help)
_VALUE_OPTIONS = {
    "psi_deg": ("--psi-deg", float, "span angles psi [deg], in (0, 180) (default 150)"),
    "eta": ("--eta", float, "radius ratios r_i/r_o [-], in (0, 1) (default 0.8)"),
    "aspect": ("--aspect", float, "aspects of an elliptic channel, vertical/horizontal semi-axis [-]"),
    "channel": ("--channel", str, "channel TOML files (instead of --psi-deg/--eta/--aspect)"),
    "mu_wall": ("--mu-wall", float, "wall friction coefficients mu_l [-] (default 0.5)"),
    "mu_clamp": ("--mu-clamp", float, "clamp B friction coefficients mu_B [-] (default 1.0)"),
    "direction": ("--direction", str, "push and/or pull (max-insertion, cycle; default push)"),
    "amplitude": ("--amplitude", float, "input amplitudes [r_o] (sinusoid; default 0.3)"),
}


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``sweep`` on the subcommands of ``elastica-nlp`` and return its parser."""
    from .common import _add_numerics, _out_dir

    p = subparsers.add_parser(
        "sweep",
        help="a parameter sweep of max-insertion, cycle or sinusoid runs, on all cores or a Dask cluster",
        description="Run max-insertion, cycle or sinusoid for every combination of the given values (or "
        "the pairs with --zip, or the cases of --cases FILE.json); every finished case is saved at once "
        "to --out DIR/sweep_<kind>.jsonl, and --resume continues a stopped sweep.",
    )
    p.add_argument("kind", choices=("max-insertion", "cycle", "sinusoid"), help="what every case computes")
    g = p.add_argument_group("swept values (each option takes one or more values)")
    for key, (flag, typ, text) in _VALUE_OPTIONS.items():
        extra = {"choices": ("push", "pull")} if key == "direction" else {}
        g.add_argument(flag, dest=key, type=typ, nargs="+", default=None, metavar="V", help=text, **extra)
    add_si_input(g, "amplitude_mm", many=True)
    g.add_argument("--zip", action="store_true", help="pair the value lists element by element (no grid)")
    g.add_argument(
        "--cases",
        type=Path,
        default=None,
        metavar="FILE.json",
        help="the cases as a JSON list of objects with keys " + ", ".join(CASE_KEYS) + " (instead of the "
        "value options; channel files relative to FILE's folder)",
    )
    r = p.add_argument_group("run options (the same for every case)")
    r.add_argument("--dF", type=float, default=None, help="force increment [EI/r_o^2] (default 0.1)")
    add_si_input(r, "dF_N")
    r.add_argument("--F-limit", type=float, default=None, help="cap on |F_A| [EI/r_o^2] (default: none)")
    add_si_input(r, "F_limit_N")
    r.add_argument("--cycles", type=float, default=2.0, help="sinusoid periods, > 0 (default 2)")
    r.add_argument(
        "--steps-per-quarter", type=int, default=12, help="sinusoid samples per quarter (default 12)"
    )
    r.add_argument(
        "--sensitivities",
        nargs="*",
        default=None,
        metavar="NAME",
        help="also the derivatives of the results (dl_max and F_max; output_top and output_valley of a "
        f"sinusoid) with respect to these parameters, among {', '.join(PARAMETER_UNITS)} (psi per rad, "
        f"psi_deg per deg; no NAME: {' '.join(DEFAULT_PARAMETERS)}), as columns d_<result>_d_<NAME>",
    )
    e = p.add_argument_group("execution and output")
    e.add_argument(
        "--workers",
        type=int,
        default=None,
        help=f"local processes (default all cores, here {os.cpu_count()}; 1: serial); with --dask local the "
        "number of Dask workers",
    )
    e.add_argument(
        "--dask",
        default=None,
        metavar="ADDRESS",
        help="run on a Dask cluster: the scheduler's address (tcp://host:port), or 'local' for a "
        "LocalCluster on this machine (needs pip install 'elastica_nlp[dask]')",
    )
    e.add_argument(
        "--dask-timeout",
        type=float,
        default=DASK_TIMEOUT,
        metavar="SECONDS",
        help=f"how long the Dask scheduler has to answer (default {DASK_TIMEOUT:g} s, at most "
        f"{MAX_DASK_TIMEOUT:g})",
    )
    e.add_argument(
        "--out", type=_out_dir, default=None, metavar="DIR", help="write sweep_<kind>.jsonl/.csv/.json"
    )
    e.add_argument("--resume", action="store_true", help="continue the sweep saved in --out after a stop")
    e.add_argument("--json", action="store_true", help="print the rows as JSON instead of a table")
    add_si_options(p, many=True)
    _add_numerics(p, "finished case")
    p.set_defaults(func=_cmd_sweep)
    return p


# -- cases ---------------------------------------------------------------------------------------------
def _raw_cases(args: argparse.Namespace) -> tuple[list[dict], str | None]:
    """The cases of the command line, and the cases file they come from (None: the value options)."""
    values = {k: getattr(args, k) for k in CASE_KEYS if getattr(args, k) is not None}
    if args.cases is not None:
        if values or args.zip:
            given = ", ".join(_VALUE_OPTIONS[k][0] for k in values) or "--zip"
            raise ValueError(f"give the cases either with --cases FILE.json or with value options ({given})")
        return read_cases(args.cases), source_of(args.cases)
    return (zip_cases(**values) if args.zip else grid_cases(**values)), None


def _etas(canon: list[dict]) -> list[float] | None:
    """The radius ratios of the (normalised) cases' channels (None if some channel has none)."""
    etas = [c["channel"].get("eta") for c in canon]
    return None if any(e is None for e in etas) else sorted(set(map(float, etas)))


# -- the command -------------------------------------------------------------------------------------
def _client(args: argparse.Namespace, workers: int | None):
    """(client, cluster) for --dask, or (None, None)."""
    if args.dask is None:
        return None, None
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ValueError(
            "--dask needs Dask distributed, an optional extra: pip install 'elastica_nlp[dask]'"
        ) from None
    if args.dask == "local":
        cluster = LocalCluster(
            n_workers=workers or os.cpu_count() or 1,
            # one case at a time per process: the solvers are not thread-safe (elastica_nlp.studies.sweep)
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )
        return Client(cluster), cluster
    if workers is not None:
        raise ValueError("--workers with --dask ADDRESS: the cluster has its own workers (drop --workers)")
    timeout = args.dask_timeout
    check_scheduler(args.dask, timeout)
    try:
        return Client(args.dask, timeout=timeout), None
    except (OSError, TimeoutError, ValueError) as exc:
        raise ValueError(f"cannot connect to the Dask scheduler at {args.dask!r}: {exc}") from None


def check_scheduler(address: str, timeout: float = DASK_TIMEOUT) -> None:
    """Raise a one-line ValueError unless a Dask scheduler answers at ``address`` within ``timeout``
    seconds: accepts the connection and sends a Dask handshake.

    A ``tcp://`` address (or ``host:port``) is probed directly: the first 8 bytes must be the length
    of a message of at most 64 KiB, and the message a Dask handshake (a scheduler sends it first); a
    server that sends anything else is told apart without reading on. Other schemes (``tls://``, ...)
    go through Dask's own connection, bounded by the same timeout.
    """
    from distributed.comm.addressing import parse_address, parse_host_port

    timeout = _check_range("dask_timeout", timeout, 0.0, MAX_DASK_TIMEOUT, "s", hi_open=False)
    where = f"the Dask scheduler at {address!r}"
    try:
        scheme, loc = parse_address(address)
        host, port = parse_host_port(loc) if scheme == "tcp" else (None, None)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"--dask {address!r} is not a scheduler address (tcp://HOST:PORT): {exc}") from None
    late = (
        f"{where} did not answer within {timeout:g} s (is it a Dask scheduler, and reachable? "
        "--dask-timeout gives it longer)"
    )
    if scheme != "tcp":
        _check_with_dask(address, timeout, where, late)
        return
    deadline = time.monotonic() + timeout
    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            head = _read_exactly(sock, 8, deadline)
            (n,) = struct.unpack("Q", head)  # the length prefix of Dask's TCP frames (native order)
            if not 0 < n <= _MAX_HANDSHAKE_BYTES:
                raise ValueError(
                    f"{where} is not a Dask scheduler: its first bytes {head!r} are not the length of a "
                    "Dask handshake"
                )
            body = _read_exactly(sock, n, deadline)
    except TimeoutError:
        raise ValueError(late) from None
    except OSError as exc:
        raise ValueError(f"cannot connect to {where}: {exc.strerror or exc}") from None
    try:
        from distributed.protocol.core import loads
        from distributed.protocol.utils import unpack_frames

        msg = loads(unpack_frames(bytearray(body)), deserialize=False)
    except Exception:  # noqa: BLE001 - whatever the bytes are, they are not a handshake
        msg = None
    if not (isinstance(msg, dict) and "python" in msg and "compression" in msg):
        raise ValueError(f"{where} is not a Dask scheduler: its first message is not a Dask handshake")


def _read_exactly(sock: socket.socket, n: int, deadline: float) -> bytes:
    """``n`` bytes from ``sock`` before ``deadline`` (time.monotonic), else TimeoutError."""
    buf = bytearray()
    while len(buf) < n:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        sock.settimeout(left)
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionError("the connection was closed before a Dask handshake")
        buf += chunk
    return bytes(buf)


def _check_with_dask(address: str, timeout: float, where: str, late: str) -> None:
    """Dask's own connection and handshake to ``address``, within ``timeout`` seconds in all."""
    import asyncio

    from distributed.comm import connect
    from distributed.security import Security

    async def attempt() -> None:
        # the client's connection arguments from the Dask configuration (TLS certificates), as Client
        kw = Security().get_connection_args("client")
        comm = await asyncio.wait_for(connect(address, timeout=timeout, **kw), timeout)
        await comm.close()

    try:
        asyncio.run(attempt())
    except (asyncio.TimeoutError, TimeoutError):
        raise ValueError(late) from None
    except (OSError, ValueError, TypeError, MemoryError) as exc:
        raise ValueError(f"cannot connect to {where}: {' '.join(str(exc).split())[:200]}") from None


def _table(rows: list[dict], kind: str) -> list[str]:
    # the derivatives d_<result>_d_<p> (and their SI forms) have a table of their own
    si = [k for k in rows[0] if k.endswith(("_mm", "_N", "_mJ")) and not k.startswith("d_")] if rows else []
    own = ["direction"] if kind != "sinusoid" else ["amplitude"]
    res = {
        "max-insertion": ["outcome", "dl_max", "F_max", "contact"],
        "cycle": ["outcome", "dl_max", "F_max", "contact", "energy_dissipated"],
        "sinusoid": ["output_top", "output_valley", "lost_motion"],
    }[kind]
    cols = ["channel", "psi_deg", "eta", "aspect", "mu_wall", "mu_clamp", *own, "status", *res, *si]
    return _format(rows, [c for c in cols if any(r.get(c) is not None for r in rows)])


def _derivative_table(rows: list[dict], kind: str, run: SweepRun) -> list[str]:
    """The case index and the dimensionless derivatives of every row."""
    # sensitivity_error has a note of its own
    plain = {*columns(kind), "sensitivity_error"}
    return _format(rows, ["index", *(c for c in columns(kind, run.sensitivities) if c not in plain)])


def _format(rows: list[dict], cols: list[str]) -> list[str]:
    def cell(v: object) -> str:
        if v is None:
            return "-"
        return f"{v:.6g}" if isinstance(v, float) else str(v)

    table = [[c for c in cols]] + [[cell(r.get(c)) for c in cols] for r in rows]
    width = [max(len(line[j]) for line in table) for j in range(len(cols))]
    return ["  ".join(x.rjust(w) for x, w in zip(line, width, strict=True)) for line in table]


def _cmd_sweep(args: argparse.Namespace, mode: str) -> int:
    from .common import _out_folder

    kind = args.kind
    if args.dask is not None and args.workers is not None and args.workers < 1:
        raise ValueError(f"workers must be an integer >= 1 [count], got {args.workers!r}")
    apply_si_geometry(args, channel_file=args.channel is not None)
    raw, source = _raw_cases(args)
    # every case checked first, its errors naming the cases file (not an option)
    setup = physical_setup(args, _etas(normalise_cases(raw, kind, source=source)))
    resolve_si_inputs(args, setup, "dF_N", "F_limit_N")
    resolve_si_inputs(args, setup, "amplitude_mm", defaults=False)
    if args.amplitude_mm is not None:  # converted into args.amplitude: the cases take it from there
        raw, source = _raw_cases(args)
    disc_kw = {k: getattr(args, k) for k in ("nodes", "substeps") if getattr(args, k) is not None}
    run = SweepRun(
        kind=kind,
        dF=args.dF,
        F_limit=args.F_limit,
        cycles=args.cycles,
        steps_per_quarter=args.steps_per_quarter,
        discretisation=Discretisation(**disc_kw) if disc_kw else None,
        # no NAME: the default parameters
        sensitivities=False if args.sensitivities is None else (tuple(args.sensitivities) or True),
    )
    # every case checked before a cluster is started
    normalise_cases(raw, kind, sensitivities=run.sensitivities, source=source)
    if args.resume and args.out is None:
        raise ValueError("--resume needs --out DIR: a sweep is saved in its output folder")
    stem = None if args.out is None else args.out / f"sweep_{kind.replace('-', '_')}"
    if stem is not None:  # named by the message of a Ctrl-C (cli.main)
        args._checkpoint, args._finished = stem.with_suffix(".jsonl"), "cases"
    # one writer per --out: a second sweep into the folder is refused here, before anything is written
    with _out_folder(args.out):
        return _sweep(args, mode, raw, run, setup, stem)


def _sweep(
    args: argparse.Namespace, mode: str, raw: list[dict], run: SweepRun, setup, stem: Path | None
) -> int:
    """Run the checked sweep, print its table and (with --out) write its files, --out held."""
    kind = run.kind
    jsonl = None if stem is None else stem.with_suffix(".jsonl")
    if jsonl is not None:
        info = sweep_info(jsonl)
        if not args.resume and info is not None and not info["complete"] and info["rows"] > 0:
            raise ValueError(
                f"{str(jsonl)!r} holds an unfinished sweep ({info['rows']} of {info['cases']} cases): "
                "continue it with --resume, or delete the file to start afresh"
            )
    workers = args.workers if args.dask is None else None
    client, cluster = _client(args, args.workers)
    t0 = time.perf_counter()
    try:
        with progress_bar(f"sweep {kind}", total=len(raw), unit="case", mode=mode) as progress:
            summary = run_sweep(
                raw,
                run,
                workers=workers,
                client=client,
                stem=stem,
                resume=args.resume,
                setup=setup,
                setup_source="bench" if args.bench else "options",
                progress=progress,
            )
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    seconds = time.perf_counter() - t0
    rows = summary["rows"]
    errors = [r for r in rows if r["status"] != "ok"]
    where = f"Dask {args.dask}" if args.dask else f"{workers or os.cpu_count()} process(es)"
    if args.json:
        print(json.dumps(clean(summary), indent=2, allow_nan=False))
    else:
        print(
            f"sweep {kind}: {len(rows)} cases on {where} ({seconds:.1f} s), {len(errors)} without an answer"
        )
        print("\n".join(_table(rows, kind)))
        if run.sensitivities:
            print("derivatives [r_o or EI/r_o^2 per unit of the parameter; psi per rad]:")
            print("\n".join(_derivative_table(rows, kind, run)))
            for r in rows:
                if r["sensitivity_error"] is not None:
                    print(f"  case {r['index']}: no derivatives: {' '.join(r['sensitivity_error'].split())}")
        for f in summary.get("files", []):  # relative to the folder in the summary
            print(f"  wrote {args.out / f}")
    if errors:
        first = errors[0]
        progress.note(
            f"elastica-nlp: {len(errors)} of {len(rows)} cases have no answer (first: case {first['index']}, "
            f"{first['error_kind']}: {' '.join(str(first['message']).split())[:300]})"
        )
        return 1
    return 0
