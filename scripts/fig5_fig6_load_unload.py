"""Figs 5 and 6 of Liu & Chen (2012): force-controlled load-unload cycles.

psi = 150 deg, eta = 0.8, mu_B = 1; wall friction mu_l = 0 (dashed) and 0.5 (solid); F_A
raised in steps of 0.1 until clamp B slips, then lowered to zero. Writes fig5_push.{png,csv,json},
fig6_pull.{png,csv,json} and fig5_fig6_table.{txt,csv,json} (Delta_l_max and the pattern
sequences a-b-c-d, d-e-f-a, i-j-k, k-l-m-i as event lists) and prints paper vs ours.
Exit status 1 if a checked value disagrees with the paper.

    python scripts/fig5_fig6_load_unload.py --out results/fig5_fig6
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from elastica_nlp.files.io import atomic_write_text, write_csv, write_json
from elastica_nlp.paper.values import (
    UNITS,
    add_script_options,
    event_sequence,
    format_table,
    run_cycles,
    script_numerics,
)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], allow_abbrev=False)
    ap.add_argument("--out", type=Path, default=Path("results/fig5_fig6"), help="output folder")
    ap.add_argument("--dF", type=float, default=0.1, help="force increment [EI/r_o^2] (paper: 0.1)")
    ap.add_argument(
        "--direction",
        nargs="+",
        choices=("push", "pull"),
        default=["push", "pull"],
        help="Fig. 5 push, Fig. 6 pull",
    )
    ap.add_argument("--mu-wall", nargs="+", type=float, default=[0.0, 0.5], help="wall friction values mu_l")
    add_script_options(ap)
    args = ap.parse_args(argv)
    disc, progress = script_numerics(args)

    t0 = time.perf_counter()
    run = run_cycles(
        args.out,
        directions=args.direction,
        mu_walls=args.mu_wall,
        dF=args.dF,
        discretisation=disc,
        progress=progress,
    )
    events = {}
    for name, p in run.paths.items():
        load, unload = event_sequence(p)
        events[name] = {
            "direction": p.meta["direction"],
            "mu_wall": p.friction.mu_wall,
            "loading": load,
            "unloading": unload,
            "dl_max": p.meta["dl_max"],
            "F_max": p.meta["F_max"],
            "energy_dissipated": p.input_work,
            "events": [e.to_dict() for e in p.events],
        }
    table = format_table(run.rows)
    stem = args.out / "fig5_fig6_table"
    atomic_write_text(f"{stem}.txt", table + "\n")
    write_csv(f"{stem}.csv", [r.to_dict() for r in run.rows])
    write_json(
        f"{stem}.json",
        {"rows": [r.to_dict() for r in run.rows], "sequences": events, "all_ok": run.ok, "units": UNITS},
    )
    print("Figs 5-6 (psi = 150 deg, eta = 0.8, mu_B = 1): paper vs ours")
    print(table)
    print(f"\n{time.perf_counter() - t0:.1f} s; wrote {', '.join(run.files)} and {stem}.{{txt,csv,json}}")
    if not run.ok:
        print("FAILED: " + "; ".join(r.quantity for r in run.rows if r.ok is False), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
