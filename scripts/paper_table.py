"""The table "quantity | paper | ours | difference" of Liu & Chen (2012), Sections 4 and 6.

The same run as ``elastica-nlp paper`` (both call :func:`elastica_nlp.paper.values.run_paper`): the four
Delta_l_max of Figs 5-6 with their pattern sequences, Fig. 7's output amplitudes, the threshold
amplitude, psi = 165 deg / mu_B = 0.3 and psi = 120 deg / mu_B = 0.3. Writes every figure with
its CSV and JSON, and paper_table.{txt,csv,json}; exit status 1 if a checked value disagrees.

    python scripts/paper_table.py --out results
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from elastica_nlp.paper.values import add_script_options, format_table, run_paper, script_numerics


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], allow_abbrev=False)
    ap.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    ap.add_argument("--dF", type=float, default=0.1, help="force increment of Figs 5-6 [EI/r_o^2]")
    ap.add_argument("--steps-per-quarter", type=int, default=12, help="Fig. 7 samples per quarter period")
    ap.add_argument("--threshold-tol", type=float, default=1e-3, help="threshold bisection bracket [r_o]")
    ap.add_argument("--no-threshold", action="store_true", help="skip the threshold bisection")
    ap.add_argument("--no-sinusoid", action="store_true", help="skip Fig. 7")
    add_script_options(ap)
    args = ap.parse_args(argv)
    disc, progress = script_numerics(args)

    run = run_paper(
        args.out,
        dF=args.dF,
        sinusoid_steps_per_quarter=args.steps_per_quarter,
        with_sinusoid=not args.no_sinusoid,
        with_threshold=not args.no_threshold,
        threshold_tol=args.threshold_tol,
        discretisation=disc,
        progress=progress,
    )
    print(
        "Liu & Chen (2012): paper vs ours (psi = 150 deg, eta = 0.8, mu_B = 1 unless stated; lengths / r_o)"
    )
    print(format_table(run.rows))
    print(f"\nrun time {run.timings['total']:.1f} s; wrote {len(run.files)} files to {args.out}")
    if not run.ok:
        print("FAILED: " + "; ".join(r.quantity for r in run.rows if r.ok is False), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
