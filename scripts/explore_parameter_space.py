"""Random exploration of the parameter space (issue 4): how many runs verify, how many raise.

psi in [90, 175] deg, eta in [0.5, 0.95], mu_l in [0, 1], mu_B in [0, 2], amplitude in (0, 0.5].
Each case runs a one-cycle sinusoid (displacement control) and the maximal insertion in both
directions (force control). Every returned step must be verified; a run may instead raise the
documented errors (StepperError, ValueError for the degenerate mu_B = cot(psi/2)). Writes one
JSON row per run to ``--out``/explore.json as it goes (``seconds`` in a row is its wall-clock
time, a diagnostic: the only field that differs between two runs); ``--resume`` keeps the cases
already there and runs the rest.

    python scripts/explore_parameter_space.py --cases 40 --seed 1 --out results/explore
"""

from __future__ import annotations

import argparse
import collections
import json
import random
import time
from pathlib import Path

from elastica_nlp import CircularChannel, Friction, StepperError, max_insertion, sinusoid
from elastica_nlp.io import write_json


def run_case(psi: float, eta: float, mu_l: float, mu_b: float, amp: float) -> list[dict]:
    ch = CircularChannel.from_degrees(psi, eta)
    fr = Friction(mu_l, mu_b)
    rows = []
    for what in ("sinusoid", "push", "pull"):
        t0 = time.perf_counter()
        row = {"psi_deg": psi, "eta": eta, "mu_wall": mu_l, "mu_clamp": mu_b, "amplitude": amp, "run": what}
        try:
            if what == "sinusoid":
                res = sinusoid(ch, fr, amplitude=amp, cycles=1, steps_per_quarter=3).results
                extra = {}
            else:
                m = max_insertion(ch, fr, direction=what)
                res = m.path.results
                extra = {"dl_max": m.dl_max, "contact": m.contact_at_protrusion}
            unverified = sum(not r.success for r in res)
            row.update(outcome="verified" if unverified == 0 else "UNVERIFIED", steps=len(res), **extra)
        except StepperError as exc:
            unverified = sum(not r.success for r in exc.results)
            row.update(
                outcome=f"raised:{exc.kind}",
                message=str(exc)[:300],
                steps=len(exc.results),
                partial_unverified=unverified,
            )
        except ValueError as exc:
            row.update(outcome="raised:ValueError", message=str(exc)[:300])
        row["seconds"] = round(time.perf_counter() - t0, 3)
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--cases", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("results/explore"))
    ap.add_argument(
        "--resume",
        action="store_true",
        help="keep the cases already in OUT/explore.json (same seed) and run the rest",
    )
    args = ap.parse_args(argv)
    rng = random.Random(args.seed)
    rows: list[dict] = []
    saved = args.out / "explore.json"
    if args.resume and saved.exists():
        data = json.loads(saved.read_text(encoding="utf-8"))
        if data.get("seed") != args.seed:
            ap.error(f"{saved} was run with --seed {data.get('seed')}, not {args.seed}: cannot resume it")
        rows = data["rows"]
    done = len(rows) // 3  # three runs per case, saved after each case
    rows = rows[: 3 * done]
    for i in range(args.cases):
        case = (
            rng.uniform(90, 175),
            rng.uniform(0.5, 0.95),
            rng.uniform(0, 1),
            rng.uniform(0, 2),
            rng.uniform(0.01, 0.5),
        )
        if i < done:  # the same seed draws the same cases: this one is on disk
            continue
        rows += run_case(*case)
        write_json(args.out / "explore.json", {"seed": args.seed, "rows": rows})
        last = rows[-3:]
        print(f"[{i + 1}/{args.cases}] " + "  ".join(f"{r['run']}: {r['outcome']}" for r in last), flush=True)
    counts = collections.Counter(r["outcome"] for r in rows)
    print(f"{len(rows)} runs: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return 1 if counts.get("UNVERIFIED") else 0


if __name__ == "__main__":
    raise SystemExit(main())
