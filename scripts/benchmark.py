"""Speed of the NLP against the shooting baseline, on the same states and paths in one run.

Measures, in this order (so that the first cycles include the problem builds of a fresh process):

1. **Cycles** -- the Fig. 5 push cycle (mu_l = 0.5 and 0), the Fig. 6 pull cycle (mu_l = 0.5) and
   the Fig. 7 sinusoid (amplitude 0.3, 2 cycles): wall time of the stepper (first run in this
   process, with builds, and a second run with every problem cached), solves per accepted step
   and per located event, Newton and Ipopt iterations, the verification's share; and the
   baseline: :func:`elastica_nlp.mechanics.shooting.shoot` chained through the same accepted states, each
   started from the previous state's values (the paper's method as a careful user writes it; it
   does not locate events, so it is a lower bound for a shooting path).
2. **Steps** -- every accepted state of the Fig. 5 and Fig. 6 cycles solved again, warm-started
   from the state before it as the stepper does, by :func:`elastica_nlp.solve_equilibrium`
   (verified) and by the shooting baseline: median ms per step, ``speedup_vs_shooting`` (baseline
   ms / verified NLP ms) and ``solve_speedup_vs_shooting`` (baseline ms / NLP ms without the
   verification), overall and per contact pattern; the largest |Delta_l_A| difference.
3. **Commands** -- ``elastica-nlp paper`` (and ``reproduce`` where it exists) in a subprocess:
   wall time and peak memory.

A measurement, not a test: timings depend on the machine and its load. Exit status 1 if a solve
fails or the NLP and the shooting solutions differ by more than --agree.

    python scripts/benchmark.py --json              # one JSON object on stdout
    python scripts/benchmark.py --out results/bench # also benchmark.json and benchmark_steps.csv
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import casadi
import numpy as np

import elastica_nlp
from elastica_nlp import CircularChannel, Friction, load_unload, sinusoid
from elastica_nlp.files.io import write_csv, write_json
from elastica_nlp.mechanics.equilibrium import PROFILE
from elastica_nlp.mechanics.shooting import VALUE_KEYS, shoot_like

CHANNEL = CircularChannel.from_degrees(150.0, 0.8)
MU_B = 1.0


def _median(xs: Sequence[float]) -> float | None:
    xs = list(xs)
    return statistics.median(xs) if xs else None


def _ratio(a: float | None, b: float | None) -> float | None:
    return a / b if a is not None and b else None


def _shoot_from(prev, r):
    """The shooting baseline for state ``r``, started from the values of ``prev``."""
    guess = {k: prev.values[k] for k in VALUE_KEYS if math.isfinite(prev.values.get(k, math.nan))}
    return shoot_like(r, guess)


def _profiled(fn: Callable[[], object]) -> tuple[object, float, dict, dict]:
    """Run ``fn`` and return (its path, seconds, solver profile, the stepper's counters)."""
    PROFILE.clear()
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t, dict(PROFILE), out.stats.as_dict()


def _cycle_record(fn: Callable[[], object]) -> tuple[dict, object]:
    path, first, prof, counts = _profiled(fn)
    _, again, prof2, counts2 = _profiled(fn)  # every problem built: the cost of the path itself
    solves = sum(counts2[k] for k in ("start", "trial", "event", "transition", "branch"))
    accepted = counts2["accepted"]
    events = counts2["events"]
    # the baseline: shooting chained through the accepted states (values at each state's input)
    t = time.perf_counter()
    worst, failures = 0.0, 0
    res = path.results
    for prev, r in zip(res[:-1], res[1:], strict=True):
        sh = _shoot_from(prev, r)
        if not sh.success:
            failures += 1
        else:
            worst = max(
                worst, abs(sh.values["dl_A"] - r.values["dl_A"]), abs(sh.values["dl_B"] - r.values["dl_B"])
            )
    t_shoot = time.perf_counter() - t
    rec = {
        "nlp_seconds": again,
        "nlp_seconds_first_run_with_builds": first,
        "shooting_seconds": t_shoot,
        "speedup_vs_shooting": _ratio(t_shoot, again),
        "states": len(res),
        "accepted_steps": accepted,
        "located_events": events,
        "solves": solves,
        "solves_per_accepted_step": _ratio(solves, accepted),
        "event_solves_per_located_event": _ratio(counts2.get("event", 0), events),
        "solves_by_phase": {k: counts2[k] for k in ("start", "trial", "event", "transition", "branch")},
        "newton_solves": prof2.get("newton_solves", 0),
        "newton_iterations": prof2.get("newton_iterations", 0),
        "ipopt_solves": prof2.get("ipopt_solves", 0),
        "ipopt_iterations": prof2.get("ipopt_iterations", 0),
        "verify_share": _ratio(prof2.get("verify_seconds", 0.0), again),
        "shooting_failures": failures,
        "max_abs_dl_shooting_minus_nlp": worst,
    }
    return rec, path


def _step_records(paths: dict[str, object], max_states: int | None = None) -> list[dict]:
    recs = []
    for name, path in paths.items():
        res = path.results[: None if max_states is None else max_states + 1]
        for k, (prev, r) in enumerate(zip(res[:-1], res[1:], strict=True)):
            PROFILE.clear()
            t = time.perf_counter()
            warm = r.solve_again(guess=prev, raise_on_failure=False)
            t_warm = time.perf_counter() - t
            t_verify = PROFILE.get("verify_seconds", 0.0)
            t = time.perf_counter()
            sh = _shoot_from(prev, r)
            t_shoot = time.perf_counter() - t
            recs.append(
                {
                    "path": name,
                    "state": k + 1,
                    "pattern": r.pattern.contact.value,
                    "label": r.label,
                    "input": r.value,
                    "same_pattern": prev.pattern == r.pattern,
                    "nlp_ms": 1e3 * t_warm,
                    "nlp_solve_ms": 1e3 * (t_warm - t_verify),
                    "nlp_verify_ms": 1e3 * t_verify,
                    "newton_iterations": PROFILE.get("newton_iterations", 0),
                    "ipopt_iterations": PROFILE.get("ipopt_iterations", 0),
                    "nlp_success": warm.success,
                    "shooting_ms": 1e3 * t_shoot,
                    "shooting_success": sh.success,
                    "dl_A_nlp_minus_shooting": (
                        warm.values["dl_A"] - sh.values["dl_A"] if warm.success and sh.success else None
                    ),
                }
            )
    return recs


def _step_summary(recs: list[dict]) -> dict:
    def block(rs: list[dict]) -> dict:
        nlp = _median(r["nlp_ms"] for r in rs)
        solve = _median(r["nlp_solve_ms"] for r in rs)
        sh = _median(r["shooting_ms"] for r in rs)
        return {
            "states": len(rs),
            "nlp_ms_median": nlp,
            "nlp_solve_ms_median": solve,
            "nlp_verify_ms_median": _median(r["nlp_verify_ms"] for r in rs),
            "shooting_ms_median": sh,
            "speedup_vs_shooting": _ratio(sh, nlp),
            "solve_speedup_vs_shooting": _ratio(sh, solve),
            "newton_iterations_median": _median(r["newton_iterations"] for r in rs),
            "ipopt_solves": sum(r["ipopt_iterations"] > 0 for r in rs),
        }

    out = block(recs)
    out["per_pattern"] = {
        p: block([r for r in recs if r["pattern"] == p])
        for p in ("none", "point", "line")
        if any(r["pattern"] == p for r in recs)
    }
    out["nlp_failures"] = sum(not r["nlp_success"] for r in recs)
    out["shooting_failures"] = sum(not r["shooting_success"] for r in recs)
    diffs = [abs(r["dl_A_nlp_minus_shooting"]) for r in recs if r["dl_A_nlp_minus_shooting"] is not None]
    out["max_abs_dl_A_nlp_minus_shooting"] = max(diffs, default=None)
    return out


def _command(sub: str) -> dict:
    """Wall time and peak memory of ``elastica-nlp SUB --out TMP`` in a fresh process."""
    with tempfile.TemporaryDirectory() as tmp:
        code = (
            "import resource, sys, time\n"
            "from elastica_nlp.cli.app import main\n"
            "t = time.perf_counter()\n"
            f"rc = main([{sub!r}, '--out', {tmp!r}])\n"
            "print('BENCH', rc, time.perf_counter() - t,"
            " resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)\n"
        )
        t = time.perf_counter()
        p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
        wall = time.perf_counter() - t
    line = [ln for ln in p.stderr.splitlines() if ln.startswith("BENCH ")]
    if p.returncode != 0 or not line:
        return {"returncode": p.returncode, "error": p.stderr.strip().splitlines()[-3:]}
    _, rc, inside, rss_kb = line[-1].split()
    return {
        "returncode": int(rc),
        "wall_seconds": wall,
        "seconds_inside": float(inside),
        "peak_memory_mb": int(rss_kb) / 1024,
    }


def _has_command(sub: str) -> bool:
    from elastica_nlp.cli.app import build_parser

    subs = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return any(sub in a.choices for a in subs)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], allow_abbrev=False)
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout (no table)")
    ap.add_argument(
        "--out", type=Path, default=None, help="also write benchmark.json and benchmark_steps.csv here"
    )
    ap.add_argument(
        "--quick",
        action="store_true",
        help="the Fig. 5 cycle and its first 40 states only, no commands (tests)",
    )
    ap.add_argument("--no-commands", action="store_true", help="skip timing paper/reproduce in a subprocess")
    ap.add_argument("--agree", type=float, default=1e-6, help="largest accepted |Delta_l| difference [r_o]")
    ap.add_argument("--quiet", "-q", action="store_true", help="no progress on stderr")
    args = ap.parse_args(argv)

    def say(msg: str) -> None:
        if not args.quiet:
            print(msg, file=sys.stderr, flush=True)

    cases: dict[str, Callable[[], object]] = {
        "fig5_push_mu0.5": lambda: load_unload(CHANNEL, Friction(0.5, MU_B), direction="push", dF=0.1),
        "fig5_push_mu0": lambda: load_unload(CHANNEL, Friction(0.0, MU_B), direction="push", dF=0.1),
        "fig6_pull_mu0.5": lambda: load_unload(CHANNEL, Friction(0.5, MU_B), direction="pull", dF=0.1),
        "fig7_sinusoid": lambda: sinusoid(CHANNEL, Friction(0.5, MU_B), amplitude=0.3, cycles=2.0),
    }
    if args.quick:
        cases = {"fig5_push_mu0.5": cases["fig5_push_mu0.5"]}
    cycles, paths = {}, {}
    for name, fn in cases.items():
        say(f"cycle {name} ...")
        cycles[name], paths[name] = _cycle_record(fn)
    say("steps: every accepted state again, NLP and shooting ...")
    recs = _step_records(
        {k: v for k, v in paths.items() if k in ("fig5_push_mu0.5", "fig6_pull_mu0.5")},
        40 if args.quick else None,
    )
    steps = _step_summary(recs)
    commands = {}
    if not (args.quick or args.no_commands):
        for sub in ("paper", "reproduce"):
            if _has_command(sub):
                say(f"command {sub} in a subprocess ...")
                commands[sub] = _command(sub)
    result = {
        "benchmark": "elastica_nlp speed (issue 9)",
        "steps": steps,
        "cycles": cycles,
        "commands": commands,
        "peak_memory_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "settings": {"psi_deg": 150.0, "eta": 0.8, "mu_B": MU_B, "dF": 0.1, "grid": "32 x 4 (default)"},
        "machine": {
            "python": platform.python_version(),
            "casadi": casadi.__version__,
            "numpy": np.__version__,
            "elastica_nlp": elastica_nlp.__version__,
            "cpus": os.cpu_count(),
            "platform": platform.platform(),
        },
    }
    if args.out is not None:
        write_json(args.out / "benchmark.json", result)
        write_csv(args.out / "benchmark_steps.csv", recs, list(recs[0]) if recs else [])
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(
            f"verified warm step: NLP {steps['nlp_ms_median']:.2f} ms "
            f"(solve {steps['nlp_solve_ms_median']:.2f} ms), "
            f"shooting {steps['shooting_ms_median']:.2f} ms"
        )
        print(
            f"speedup_vs_shooting {steps['speedup_vs_shooting']:.1f}, "
            f"solve_speedup_vs_shooting {steps['solve_speedup_vs_shooting']:.1f}"
        )
        for p, b in steps["per_pattern"].items():
            print(
                f"  {p:<6} {b['states']:4d} states  NLP {b['nlp_ms_median']:.2f} ms  "
                f"shooting {b['shooting_ms_median']:.2f} ms  x{b['speedup_vs_shooting']:.1f}"
            )
        for name, c in cycles.items():
            print(
                f"{name:<18} NLP {c['nlp_seconds']:.3f} s "
                f"(first run {c['nlp_seconds_first_run_with_builds']:.2f} s)"
                f"  shooting {c['shooting_seconds']:.2f} s  {c['solves_per_accepted_step']:.2f} solves/step"
            )
        for sub, c in commands.items():
            print(
                f"elastica-nlp {sub}: {c.get('wall_seconds', float('nan')):.1f} s, "
                f"{c.get('peak_memory_mb', float('nan')):.0f} MB"
            )
    bad = (
        steps["nlp_failures"]
        + steps["shooting_failures"]
        + sum(c["shooting_failures"] for c in cycles.values())
    )
    diff = max(
        [steps["max_abs_dl_A_nlp_minus_shooting"] or 0.0]
        + [c["max_abs_dl_shooting_minus_nlp"] for c in cycles.values()]
    )
    if bad or diff > args.agree or any(c.get("returncode") for c in commands.values()):
        print(f"FAILED: {bad} failed solves, largest difference {diff:.2e} r_o", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
