"""Speed-up of a parameter sweep: serially, on a process pool and on a Dask LocalCluster, in one run.

The sweep is ``max-insertion`` (push; ``--kind cycle`` for load-unload cycles) over a grid of
span angles psi and clamp frictions mu_B at eta = 0.8, mu_l = 0.5: ``--points`` cases in all
(default 100 = 10 psi x 10 mu_B; mu_B runs from 0.2 to 2.0, so the grid holds cases where B slips
at once, cases with point and with line contact at protrusion). The same cases are run

1. serially in this process (``workers=1``),
2. on a ``ProcessPoolExecutor`` of ``--workers`` processes (``sweep(workers=N)``),
3. on a Dask ``LocalCluster`` of ``--workers`` single-threaded workers (if ``distributed`` is
   installed: ``pip install ".[dask]"``),

and the rows of 2 and 3 are compared with the serial ones, bit for bit. The wall time of each
and the speed-up (serial wall time / parallel wall time) are printed. The pool's processes are
started before anything is computed, so that they do not inherit the serial run's built problems
(a forked process would), and the cluster before its clock starts (its start-up is a one-off cost
of a session, and so is importing the package in its workers, which the pool's forked processes
inherit): the problem builds in every worker are inside the timing, as for any user.

A measurement, not a test: timings depend on the machine and its load. Exit status 1 if the
parallel rows differ from the serial ones.

    python scripts/sweep_benchmark.py --json                 # one JSON object on stdout
    python scripts/sweep_benchmark.py --points 16 --workers 2
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import importlib
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from elastica_nlp.files.io import write_json
from elastica_nlp.studies.sweep import grid_cases, sweep

__all__ = ["main", "cases"]


def cases(points: int) -> list[dict]:
    """About ``points`` cases: a psi x mu_B grid (psi 100..170 deg, mu_B 0.2..2.0), pushing."""
    n_psi = max(1, int(math.floor(math.sqrt(points))))
    n_mu = max(1, int(math.ceil(points / n_psi)))
    psi = [float(x) for x in np.round(np.linspace(100.0, 170.0, n_psi), 6)]
    mu = [float(x) for x in np.round(np.linspace(0.2, 2.0, n_mu), 6)]
    return grid_cases(psi_deg=psi, mu_clamp=mu, eta=[0.8], mu_wall=[0.5], direction=["push"])[:points]


def _timed(fn) -> tuple[list[dict], float]:
    t = time.perf_counter()
    rows = fn()
    return rows, time.perf_counter() - t


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], allow_abbrev=False)
    ap.add_argument("--points", type=int, default=100, help="number of cases (default 100)")
    ap.add_argument("--workers", type=int, default=2, help="processes / Dask workers (default 2)")
    ap.add_argument(
        "--kind",
        choices=("max-insertion", "cycle"),
        default="max-insertion",
        help="what each case computes (default max-insertion, ~0.1 s a case; cycle ~0.5 s)",
    )
    ap.add_argument("--no-dask", action="store_true", help="skip the Dask LocalCluster")
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    ap.add_argument("--out", type=Path, default=None, help="also write sweep_benchmark.json here")
    args = ap.parse_args(argv)
    if args.points < 1 or args.workers < 1:
        ap.error("--points and --workers must be >= 1")
    cs = cases(args.points)
    with cf.ProcessPoolExecutor(args.workers) as pool:
        # the processes exist before anything is built in this one (cold workers)
        list(pool.map(time.sleep, [0.2] * args.workers))
        print(f"{len(cs)} {args.kind} cases; serial ...", file=sys.stderr, flush=True)
        serial, t_serial = _timed(lambda: sweep(cs, run=args.kind, workers=1))
        runs: dict[str, dict] = {"serial": {"seconds": t_serial, "speedup": 1.0, "rows_equal_serial": True}}
        print(f"process pool of {args.workers} ...", file=sys.stderr, flush=True)
        rows, t = _timed(lambda: sweep(cs, run=args.kind, executor=pool))
    runs["process_pool"] = {"seconds": t, "speedup": t_serial / t, "rows_equal_serial": rows == serial}

    if not args.no_dask:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            print("dask.distributed is not installed: no Dask run", file=sys.stderr)
        else:
            print(f"Dask LocalCluster of {args.workers} ...", file=sys.stderr, flush=True)
            with (
                LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                             dashboard_address=None) as cluster,
                Client(cluster) as client,
            ):  # fmt: skip
                # like the pool's forked processes, the workers have the package imported (not built)
                client.run(importlib.import_module, "elastica_nlp.studies.sweep")
                rows, t = _timed(lambda: sweep(cs, run=args.kind, client=client))
            runs["dask_local_cluster"] = {
                "seconds": t,
                "speedup": t_serial / t,
                "rows_equal_serial": rows == serial,
            }
    outcomes: dict[str, int] = {}
    for r in serial:
        key = r["outcome"] if r.get("status") == "ok" else f"error:{r.get('error_kind')}"
        outcomes[key] = outcomes.get(key, 0) + 1
    result = {
        "benchmark": "elastica_nlp sweep speed-up (issue 10)",
        "kind": args.kind,
        "cases": len(cs),
        "workers": args.workers,
        "cpus": os.cpu_count(),
        "outcomes": outcomes,
        "runs": runs,
    }
    if args.out is not None:
        write_json(args.out / "sweep_benchmark.json", result)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        kinds = ", ".join(f"{k} {v}" for k, v in outcomes.items())
        print(f"{len(cs)} {args.kind} cases ({kinds}), {args.workers} workers:")
        for name, r in runs.items():
            print(
                f"  {name:<19} {r['seconds']:7.2f} s  speed-up {r['speedup']:.2f}"
                f"  rows equal serial: {r['rows_equal_serial']}"
            )
    return 0 if all(r["rows_equal_serial"] for r in runs.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
