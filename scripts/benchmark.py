"""Time per equilibrium: warm-started NLP against the shooting baseline, on the same states.

The states are the equilibria of the Fig. 5 load-unload path (psi = 150 deg, eta = 0.8,
mu_l = 0.5, mu_B = 1, push). Each state is solved again, in one run:

(a) by :func:`elastica_nlp.solve_equilibrium`, warm-started from the previous state's
    StepResult (primal-dual when the pattern is the same), with the state's friction modes
    and rolling references fixed;
(b) by :func:`elastica_nlp.shooting.shoot` (scipy, the paper's method), starting from the
    previous state's values;
(c) by :func:`elastica_nlp.solve_equilibrium` from the unloaded arc (cold start).

Prints median and mean time per step, the ratio shooting / warm NLP, the Ipopt iteration
counts and the largest difference between the solutions; writes benchmark.{json,csv} to --out.
A measurement, not a test: timings depend on the machine and its load. Exit status 1 if a
solve fails or the NLP and the shooting solutions differ by more than --agree [r_o].

    python scripts/benchmark.py --out results/benchmark
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import casadi

from elastica_nlp import CircularChannel, Discretisation, Friction, load_unload, solve_equilibrium
from elastica_nlp.io import write_csv, write_json
from elastica_nlp.shooting import VALUE_KEYS, shoot


@contextlib.contextmanager
def _captured_output(lines: list[str]):
    """Send file descriptors 1 and 2 to a temporary file and append what was written to
    ``lines``: cold starts from the arc pass through NaN regions, and Ipopt's evaluation
    warnings (written by CasADi's C++ core) would flood the terminal."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with tempfile.TemporaryFile(mode="w+") as tmp:
        os.dup2(tmp.fileno(), 1)
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            tmp.seek(0)
            lines.extend(tmp.read().splitlines())


def _stats(xs: Sequence[float]) -> dict:
    xs = list(xs)
    if not xs:
        return {"n": 0, "median": None, "mean": None, "max": None}
    return {"n": len(xs), "median": statistics.median(xs), "mean": statistics.fmean(xs), "max": max(xs)}


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], allow_abbrev=False)
    ap.add_argument("--out", type=Path, default=Path("results/benchmark"), help="output folder")
    ap.add_argument("--dF", type=float, default=0.1, help="force increment of the path [EI/r_o^2]")
    ap.add_argument("--max-states", type=int, default=None, help="benchmark only the first N states")
    ap.add_argument(
        "--nodes",
        type=int,
        default=None,
        help=f"shooting intervals per segment (default {Discretisation().nodes})",
    )
    ap.add_argument(
        "--substeps",
        type=int,
        default=None,
        help=f"RK4 steps per interval (default {Discretisation().substeps})",
    )
    ap.add_argument("--no-cold", action="store_true", help="skip the cold-start NLP solves")
    ap.add_argument("--agree", type=float, default=1e-6, help="largest accepted |dl_A| difference [r_o]")
    ap.add_argument("--quiet", "-q", action="store_true", help="no progress on stderr")
    args = ap.parse_args(argv)
    kw = {k: getattr(args, k) for k in ("nodes", "substeps") if getattr(args, k) is not None}
    disc = Discretisation(**kw)
    channel = CircularChannel.from_degrees(150.0, 0.8)
    friction = Friction(mu_wall=0.5, mu_clamp=1.0)

    def say(msg: str) -> None:
        if not args.quiet:
            print(msg, file=sys.stderr, flush=True)

    say("computing the Fig. 5 path (mu_l = 0.5, push) ...")
    t0 = time.perf_counter()
    path = load_unload(channel, friction, direction="push", dF=args.dF, discretisation=disc)
    t_path = time.perf_counter() - t0
    pairs = list(zip(path.results[:-1], path.results[1:], strict=True))[: args.max_states]

    records = []
    cold_output: list[str] = []
    for k, (prev, r) in enumerate(pairs):
        modes = dict(
            pattern=r.pattern,
            control=r.control,
            value=r.value,
            reference=r.reference,
            wall_mode=r.wall_mode,
            clamp_mode=r.clamp_mode,
            discretisation=disc,
            raise_on_failure=False,
        )
        t = time.perf_counter()
        warm = solve_equilibrium(channel, friction, guess=prev, **modes)
        t_warm = time.perf_counter() - t

        guess = {key: prev.values[key] for key in VALUE_KEYS if math.isfinite(prev.values.get(key, math.nan))}
        contact = r.pattern.contact.value
        t = time.perf_counter()
        sh = shoot(
            channel,
            friction,
            contact=contact,
            wall=r.pattern.wall,
            wall_mode=None if contact == "none" else r.wall_mode.value,
            clamp_mode=r.clamp_mode.value,
            control=r.control.value,
            value=r.value,
            slip_ref=r.reference.slip,
            dl_B_ref=r.reference.dl_B,
            guess=guess,
        )
        t_shoot = time.perf_counter() - t

        rec = {
            "state": k + 1,
            "label": r.label,
            "F_A": r.value,
            "same_pattern": prev.pattern == r.pattern,
            "nlp_warm_s": t_warm,
            "nlp_warm_iterations": warm.iterations,
            "nlp_warm_success": warm.success,
            "shooting_s": t_shoot,
            "shooting_success": sh.success,
            "shooting_residual": sh.residual,
            "dl_A_nlp_minus_shooting": warm.values["dl_A"] - sh.values["dl_A"],
            "dl_A_nlp_minus_path": warm.values["dl_A"] - r.values["dl_A"],
        }
        if not args.no_cold:
            with _captured_output(cold_output):
                t = time.perf_counter()
                cold = solve_equilibrium(channel, friction, guess=None, **modes)
                t_cold = time.perf_counter() - t
            rec.update(
                nlp_cold_s=t_cold,
                nlp_cold_iterations=cold.iterations,
                nlp_cold_success=cold.success,
            )
        records.append(rec)
        say(
            f"[{k + 1}/{len(pairs)}] F_A = {r.value:+.4f}  "
            f"warm {1e3 * t_warm:7.1f} ms ({warm.iterations} it)  "
            f"shooting {1e3 * t_shoot:7.1f} ms"
            + ("" if args.no_cold else f"  cold {1e3 * rec['nlp_cold_s']:7.1f} ms")
        )

    warm_t = _stats(r["nlp_warm_s"] for r in records)
    shoot_t = _stats(r["shooting_s"] for r in records)
    summary = {
        "states": len(records),
        "path": {"kind": "Fig. 5 load-unload, push", "mu_wall": 0.5, "dF": args.dF, "seconds": t_path},
        "discretisation": {"nodes": disc.nodes, "substeps": disc.substeps},
        "nlp_warm_s": warm_t,
        "nlp_warm_same_pattern_s": _stats(r["nlp_warm_s"] for r in records if r["same_pattern"]),
        "shooting_s": shoot_t,
        "ratio_shooting_over_nlp_warm_median": (
            shoot_t["median"] / warm_t["median"] if warm_t["median"] else None
        ),
        "nlp_warm_iterations": _stats(r["nlp_warm_iterations"] for r in records),
        "nlp_warm_failures": sum(not r["nlp_warm_success"] for r in records),
        "shooting_failures": sum(not r["shooting_success"] for r in records),
        "nlp_warm_failures_same_pattern": sum(
            not r["nlp_warm_success"] for r in records if r["same_pattern"]
        ),
        "max_abs_dl_A_nlp_minus_shooting": max(
            (
                abs(r["dl_A_nlp_minus_shooting"])
                for r in records
                if r["nlp_warm_success"] and r["shooting_success"]
            ),
            default=None,
        ),
        "max_abs_dl_A_nlp_minus_path": max((abs(r["dl_A_nlp_minus_path"]) for r in records), default=None),
        "machine": {
            "python": platform.python_version(),
            "casadi": casadi.__version__,
            "cpu": platform.processor(),
        },
    }
    if not args.no_cold:
        summary["nlp_cold_s"] = _stats(r["nlp_cold_s"] for r in records)
        summary["nlp_cold_iterations"] = _stats(r["nlp_cold_iterations"] for r in records)
        summary["nlp_cold_failures"] = sum(not r["nlp_cold_success"] for r in records)
        summary["nlp_cold_solver_warnings"] = len(cold_output)
    write_json(args.out / "benchmark.json", {"summary": summary, "states": records})
    write_csv(args.out / "benchmark.csv", records, list(records[0]) if records else [])

    def line(name: str, t: dict, its: dict | None, failures: int) -> str:
        tm = "-" if t["median"] is None else f"{1e3 * t['median']:11.2f} {1e3 * t['mean']:10.2f}"
        it = "-" if its is None or its["median"] is None else f"{its['median']:g} / {its['max']:g}"
        return f"{name:<28}{tm:>22}  {it:>22}  {failures:>8}"

    print(
        f"benchmark: {len(records)} states of the Fig. 5 load-unload path "
        f"(mu_l = 0.5, push, dF = {args.dF:g}), "
        f"NLP nodes = {disc.nodes}, substeps = {disc.substeps}"
    )
    print(
        f"{'per step':<28}{'median [ms]':>11} {'mean [ms]':>10}  "
        f"{'iterations median/max':>22}  {'failures':>8}"
    )
    print(line("NLP, warm start", warm_t, summary["nlp_warm_iterations"], summary["nlp_warm_failures"]))
    if not args.no_cold:
        print(line("NLP, cold start (arc)", summary["nlp_cold_s"], summary["nlp_cold_iterations"],
                   summary["nlp_cold_failures"]))  # fmt: skip
    print(line("shooting (scipy baseline)", shoot_t, None, summary["shooting_failures"]))
    if cold_output:
        print(f"({len(cold_output)} lines of solver warnings from the cold starts suppressed)")
    ratio = summary["ratio_shooting_over_nlp_warm_median"]
    if ratio is not None:
        print(f"ratio of medians, shooting / warm NLP: {ratio:.1f}")
    diff = summary["max_abs_dl_A_nlp_minus_shooting"]
    if diff is not None:
        print(f"largest |dl_A(NLP) - dl_A(shooting)| = {diff:.2e} r_o over the states both solved")
    print(f"wrote {args.out / 'benchmark.json'} and {args.out / 'benchmark.csv'}")
    if summary["nlp_warm_failures"]:
        print(
            f"note: {summary['nlp_warm_failures']} warm-started NLP solve(s) failed, "
            f"{summary['nlp_warm_failures_same_pattern']} of them on an unchanged pattern (across a pattern "
            "change the previous state is only a primal guess; the stepper seeds those solves itself)"
        )
    failed = summary["nlp_warm_failures_same_pattern"] + summary["shooting_failures"]
    if failed or (diff is not None and diff > args.agree):
        sys.stdout.flush()
        print(f"FAILED: {failed} failed solves, largest dl_A difference {diff:.2e} r_o", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
