"""Fig. 7 of Liu & Chen (2012): sinusoidal input motion, and the amplitude that moves the output.

Delta_l_A = a sin(2 pi t), a = 0.3, two cycles; psi = 150 deg, eta = 0.8, mu_l = 0.5, mu_B = 1.
Writes fig7_sinusoid.{png,csv,json}; then finds by bisection on a (one-cycle sinusoids) the
smallest amplitude at which the output end B moves at all, compares it with the paper's
"below 0.16 ... the output end will not move" and checks it against min(Delta_l_max^(C),
Delta_l_max^(T)) from force control (B stuck, Delta_l = Delta_l_A until B slips). Writes
fig7_threshold.json and fig7_table.{txt,csv,json}; exit status 1 if a check fails.

    python scripts/fig7_sinusoid.py --out results/fig7
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from elastica_nlp import CircularChannel, Friction, max_insertion
from elastica_nlp.files.io import atomic_write_text, write_csv, write_json
from elastica_nlp.paper.values import (
    ETA,
    MU_CLAMP,
    PAPER,
    PSI_DEG,
    UNITS,
    Row,
    add_script_options,
    format_table,
    run_sinusoid,
    script_numerics,
)
from elastica_nlp.paper.values import threshold_amplitude as find_threshold


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], allow_abbrev=False)
    ap.add_argument("--out", type=Path, default=Path("results/fig7"), help="output folder")
    ap.add_argument("--amplitude", type=float, default=0.3, help="input amplitude a [r_o] (paper: 0.3)")
    ap.add_argument("--cycles", type=float, default=2.0, help="periods (paper: 2)")
    ap.add_argument("--steps-per-quarter", type=int, default=12, help="samples per quarter period")
    ap.add_argument("--mu-wall", type=float, default=0.5, help="wall friction mu_l (paper: 0.5)")
    ap.add_argument("--no-threshold", action="store_true", help="skip the bisection")
    ap.add_argument("--threshold-tol", type=float, default=1e-4, help="final bisection bracket [r_o]")
    ap.add_argument("--bracket", nargs=2, type=float, default=[0.1, 0.3], metavar=("LO", "HI"))
    ap.add_argument(
        "--threshold-steps-per-quarter", type=int, default=4, help="samples per quarter in the bisection runs"
    )
    add_script_options(ap)
    args = ap.parse_args(argv)
    disc, prog = script_numerics(args)

    t0 = time.perf_counter()
    run = run_sinusoid(
        args.out,
        amplitude=args.amplitude,
        cycles=args.cycles,
        steps_per_quarter=args.steps_per_quarter,
        mu_wall=args.mu_wall,
        discretisation=disc,
        progress=prog,
    )
    if not args.no_threshold:
        channel = CircularChannel.from_degrees(PSI_DEG, ETA)
        friction = Friction(mu_wall=args.mu_wall, mu_clamp=MU_CLAMP)
        t1 = time.perf_counter()
        th = find_threshold(
            channel,
            friction,
            lo=args.bracket[0],
            hi=args.bracket[1],
            tol=args.threshold_tol,
            steps_per_quarter=args.threshold_steps_per_quarter,
            discretisation=disc,
            progress=prog,
        )
        run.timings["threshold"] = time.perf_counter() - t1
        # force control with B stuck until it slips: Delta_l_A = Delta_l, so the one-cycle
        # threshold is the smaller of the two maximal insertions (dF only sets the grid, the
        # slip point is located exactly)
        dl = {
            d: max_insertion(channel, friction, direction=d, dF=0.5, discretisation=disc).dl_max
            for d in ("push", "pull")
        }
        expect = min(v for v in dl.values() if v is not None)
        write_json(args.out / "fig7_threshold.json", {**th, "dl_max": dl, "units": UNITS})
        write_csv(args.out / "fig7_threshold.csv", th["evaluations"])
        run.files += [str(args.out / "fig7_threshold.json"), str(args.out / "fig7_threshold.csv")]
        q = "amplitude below which the output never moves"
        if args.mu_wall == 0.5:
            note = f"paper: 'below 0.16' (about); first slip on the {th['first_slip']} stroke"
            tol = 0.01 + args.threshold_tol
            run.rows.append(Row.number(q, PAPER["threshold_amplitude"], th["threshold"], tol, note))
        else:
            run.rows.append(Row(q, "-", f"{th['threshold']:.5f}", "n/a", None, "mu_l differs from the paper"))
        d = th["threshold"] - expect
        run.rows.append(
            Row(
                "threshold vs min(Delta_l_max^(C), Delta_l_max^(T))",
                f"{expect:.5f} (force control)",
                f"{th['threshold']:.5f}",
                f"{d:+.5f}",
                abs(d) <= 0.5 * args.threshold_tol + 1e-9,
                "self-consistency: B first slips where Delta_l_A reaches a maximal insertion",
            )
        )
    table = format_table(run.rows)
    stem = args.out / "fig7_table"
    atomic_write_text(f"{stem}.txt", table + "\n")
    write_csv(f"{stem}.csv", [r.to_dict() for r in run.rows])
    write_json(f"{stem}.json", {"rows": [r.to_dict() for r in run.rows], "all_ok": run.ok})
    print(f"Fig. 7 (psi = 150 deg, eta = 0.8, mu_B = 1, mu_l = {args.mu_wall:g}): paper vs ours")
    print(table)
    print(f"\n{time.perf_counter() - t0:.1f} s; wrote {', '.join(run.files)} and {stem}.{{txt,csv,json}}")
    if not run.ok:
        print("FAILED: " + "; ".join(r.quantity for r in run.rows if r.ok is False), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
