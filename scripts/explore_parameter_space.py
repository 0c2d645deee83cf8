"""Random exploration of the parameter space (issues 4 and 7): how many runs verify, how many raise.

psi in [90, 175] deg, eta in [0.5, 0.95], mu_l in [0, 1], mu_B in [0, 2], amplitude in (0, 0.5].
Each case runs a one-cycle sinusoid (displacement control) and the maximal insertion in both
directions (force control, no force cap). Every returned step must be verified; a run may
instead raise the documented errors (StepperError by kind, ValueError for the degenerate
mu_B = cot(psi/2)). Writes ``--out``/explore.json after every run: the rows (one per run, with
the outcome, the maximal-insertion outcome and its reason, or the error kind and message) and a
summary with the counts by run and outcome and by error kind and reason (``seconds`` in a row is
its wall-clock time, a diagnostic: the only field that differs between two runs); ``--resume``
keeps the cases already complete there and runs the rest.

    python scripts/explore_parameter_space.py --cases 40 --seed 1 --out results/explore
"""

from __future__ import annotations

import argparse
import collections
import json
import random
import re
import time
from pathlib import Path

from elastica_nlp import CircularChannel, Friction, StepperError, max_insertion, sinusoid
from elastica_nlp.files.io import write_json

RUNS = ("sinusoid", "push", "pull")


def reason_of(message: str) -> str:
    """A short, number-free class of an error message, for counting by reason."""
    head = message.split(";")[0]
    for pat, name in (
        (r"leaves the channel behind clamp (\w)", "rod leaves the channel behind clamp {0}"),
        (r"residual (\w+) = .* exceeds", "residual {0} above tolerance"),
        (r"Ipopt did not converge: (\w+)", "Ipopt: {0}"),
        (r"force cap", "force cap reached"),
        (r"not admissible and no modelled transition", "unmodelled violation"),
        (r"chattering", "chatter"),
        (r"is lost between inputs", "branch lost while locating a transition"),
        (r"budget|after \d+ solves", "solve budget exhausted"),
        (r"degenerate", "degenerate mu_B = cot(psi/2)"),
    ):
        m = re.search(pat, message)
        if m:
            return name.format(*m.groups())
    return re.sub(r"[-+]?\d[\d.e+-]*", "#", head)[:80]


def run_one(what: str, psi: float, eta: float, mu_l: float, mu_b: float, amp: float) -> dict:
    ch = CircularChannel.from_degrees(psi, eta)
    fr = Friction(mu_l, mu_b)
    t0 = time.perf_counter()
    row: dict = {"psi_deg": psi, "eta": eta, "mu_wall": mu_l, "mu_clamp": mu_b, "amplitude": amp, "run": what}
    try:
        if what == "sinusoid":
            res = sinusoid(ch, fr, amplitude=amp, cycles=1, steps_per_quarter=3).results
            extra: dict = {}
        else:
            m = max_insertion(ch, fr, direction=what)
            res = m.path.results
            extra = {
                "result": m.outcome,
                "reason": m.reason,
                "dl_max": m.dl_max,
                "F_max": m.F_max,
                "contact": m.contact_at_protrusion,
                "events": [e.kind for e in m.path.events],
            }
        unverified = sum(not r.success for r in res)
        row.update(outcome="verified" if unverified == 0 else "UNVERIFIED", steps=len(res), **extra)
    except StepperError as exc:
        row.update(
            outcome=f"raised:{exc.kind}",
            reason=reason_of(str(exc)),
            message=str(exc)[:1000],
            steps=len(exc.results),
            partial_unverified=sum(not r.success for r in exc.results),
            events=[e.kind for e in exc.events],
        )
    except ValueError as exc:
        row.update(outcome="raised:ValueError", reason=reason_of(str(exc)), message=str(exc)[:1000])
    row["seconds"] = round(time.perf_counter() - t0, 3)
    return row


def summary(rows: list[dict]) -> dict:
    by_run = collections.Counter(f"{r['run']}: {r['outcome']}" for r in rows)
    by_result = collections.Counter(f"{r['run']}: {r['result']}" for r in rows if "result" in r)
    by_reason = collections.Counter(
        f"{r['run']}: {r['outcome']}: {r['reason']}" for r in rows if r["outcome"].startswith("raised")
    )
    return {
        "runs": len(rows),
        "verified": sum(r["outcome"] == "verified" for r in rows),
        "unverified": sum(r["outcome"] == "UNVERIFIED" for r in rows),
        "raised": sum(r["outcome"].startswith("raised") for r in rows),
        "by_run_and_outcome": dict(sorted(by_run.items())),
        "max_insertion_results": dict(sorted(by_result.items())),
        "errors_by_kind_and_reason": dict(sorted(by_reason.items())),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--cases", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("results/explore"))
    ap.add_argument(
        "--resume",
        action="store_true",
        help="keep the cases already complete in OUT/explore.json (same seed) and run the rest",
    )
    args = ap.parse_args(argv)
    rng = random.Random(args.seed)
    rows: list[dict] = []
    saved = args.out / "explore.json"
    if args.resume and saved.exists():
        data = json.loads(saved.read_text(encoding="utf-8"))
        if data.get("seed") != args.seed:
            ap.error(f"{saved} was run with --seed {data.get('seed')}, not {args.seed}: cannot resume it")
        per_case = collections.Counter(r["case"] for r in data["rows"])
        rows = [r for r in data["rows"] if per_case[r["case"]] == len(RUNS)]  # complete cases only
    done = {r["case"] for r in rows}
    for i in range(args.cases):
        case = (
            rng.uniform(90, 175),
            rng.uniform(0.5, 0.95),
            rng.uniform(0, 1),
            rng.uniform(0, 2),
            rng.uniform(0.01, 0.5),
        )
        if i in done:  # the same seed draws the same cases: this one is on disk
            continue
        for what in RUNS:
            rows.append(dict(case=i, **run_one(what, *case)))
            write_json(args.out / "explore.json", {"seed": args.seed, "summary": summary(rows), "rows": rows})
        last = rows[-len(RUNS) :]
        print(f"[{i + 1}/{args.cases}] " + "  ".join(f"{r['run']}: {r['outcome']}" for r in last), flush=True)
    s = summary(rows)
    print(f"{s['runs']} runs: {s['verified']} verified, {s['unverified']} unverified, {s['raised']} raised")
    for k, v in s["by_run_and_outcome"].items():
        print(f"  {k}: {v}")
    for k, v in s["max_insertion_results"].items():
        print(f"  {k}: {v}")
    for k, v in s["errors_by_kind_and_reason"].items():
        print(f"  {k}: {v}")
    return 1 if s["unverified"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
