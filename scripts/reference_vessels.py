"""Tables of the independent energy reference (tests/reference) for issue 16's vessels.

For each vessel (the S-bend, the stenosis in a bend, and optionally the paper's circle): the start
state at Delta_l = 0, the events of the push and the pull (every change of the contact set,
located to 1e-12 in Delta_l), Delta_l_max for each mu_B in both directions, a convergence table
(every event again with another number of LGL intervals per free piece) and the a posteriori
checks (between consecutive events: a 20001-point sampling of the gaps, no penetration and no
missed contact, and stage 1's own active set on a fine uniform mesh). Written as JSON and CSV in
--out. The script checks itself: it returns 1 if a check fails.

Run: python scripts/reference_vessels.py --out results_reference
"""

from __future__ import annotations

import argparse
import csv
import importlib.util
import json
import math
import sys
import time
from pathlib import Path

SCHEMA = "elastica_nlp.reference_vessels/1"


def _reference():
    """The reference package, loaded from tests/reference.

    It is a test oracle that must share no code with elastica_nlp, so it is not part of the
    installed package; it is loaded from its folder by path rather than through sys.path.
    """
    if "reference" in sys.modules:
        return sys.modules["reference"]
    folder = Path(__file__).resolve().parents[1] / "tests" / "reference"
    spec = importlib.util.spec_from_file_location(
        "reference", folder / "__init__.py", submodule_search_locations=[str(folder)]
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules["reference"] = module
    spec.loader.exec_module(module)
    return module


def _floats(text: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected comma-separated numbers") from None
    if not all(math.isfinite(v) and v >= 0 for v in out):
        raise argparse.ArgumentTypeError(f"{text!r}: expected finite numbers >= 0")
    return out


def _count(low: int, high: int, zero: bool = False):
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: expected an integer") from None
        if not (low <= v <= high or (zero and v == 0)):
            extra = " or 0" if zero else ""
            raise argparse.ArgumentTypeError(f"{v}: expected an integer in [{low}, {high}]{extra}")
        return v

    return parse


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument(
        "--vessels",
        default="s_bend,stenosis",
        help="comma-separated, of: circle, s_bend, stenosis (default s_bend,stenosis)",
    )
    p.add_argument("--mu-b", type=_floats, default=(1.0, 1.5, 2.0, 3.0), help="friction coefficients of B")
    p.add_argument("--push", type=float, default=0.3, help="follow the push to this Delta_l [r_o]")
    p.add_argument("--pull", type=float, default=-0.3, help="follow the pull to this Delta_l [r_o]")
    p.add_argument("--n", type=_count(4, 128), default=32, help="LGL intervals per free piece")
    p.add_argument(
        "--check-n",
        type=_count(4, 128, zero=True),
        default=48,
        help="second N for the convergence table (0: none)",
    )
    p.add_argument(
        "--uniform-n",
        type=_count(8, 5000, zero=True),
        default=800,
        help="stage-1 mesh of the a posteriori check (0: none)",
    )
    p.add_argument("--max-force", type=float, default=1e3, help="stop a path where |F_A| exceeds this")
    p.add_argument("-q", "--quiet", action="store_true")
    return p


def _vessel(ref, name: str):
    makers = {"circle": ref.vessel_circle, "s_bend": ref.vessel_s_bend, "stenosis": ref.vessel_stenosis}
    if name not in makers:
        raise SystemExit(f"--vessels: {name!r} is not one of {', '.join(makers)}")
    return makers[name]()


def _state(eq) -> dict:
    d = eq.summary()
    d.update(min_eig=eq.min_eig, kkt=eq.kkt, h_spread=eq.h_spread, n=eq.n)
    return d


def _checks(ref, path, uniform_n: int) -> list[dict]:
    """Between consecutive events: fine sampling of the gaps and stage 1's active set."""
    marks = [path.samples[0].dl] + [e.dl for e in path.contact_events()] + [path.samples[-1].dl]
    out = []
    for a, b in zip(marks[:-1], marks[1:], strict=True):
        mid = 0.5 * (a + b)
        eq = min(path.samples, key=lambda e: abs(e.dl - mid))
        lowest, away = eq.sampled_check(20001)
        row = {"dl": eq.dl, "pattern": eq.pattern(), "min_gap": lowest, "min_gap_away_from_contacts": away}
        if uniform_n:
            us = ref.solve_uniform(eq.vessel, eq.dl, n=uniform_n)
            found = [(p.side, p.line) for p in us.placements()]
            row["uniform_pattern"] = (
                ", ".join(
                    f"{'left' if side == ref.LEFT else 'right'} {'line' if line else 'point'}"
                    for side, line in found
                )
                or "free"
            )
            row["uniform_agrees"] = found == [(c.side, c.line) for c in eq.contacts]
        row["ok"] = row["min_gap"] > -1e-12 and row["min_gap_away_from_contacts"] > 1e-6
        row["ok"] = row["ok"] and row.get("uniform_agrees", True)
        out.append(row)
    return out


def _write(folder: Path, stem: str, rows: list[dict], meta: dict) -> None:
    (folder / f"{stem}.json").write_text(
        json.dumps({"schema": SCHEMA, **meta, "rows": rows}, indent=1) + "\n"
    )
    if rows:
        keys = list(dict.fromkeys(k for r in rows for k in r if not isinstance(r[k], (list, dict))))
        with open(folder / f"{stem}.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, keys, extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)


def _run_vessel(ref, name: str, args, say) -> bool:
    vessel = _vessel(ref, name)
    ok = True
    meta = {"vessel": vessel.name, "l_ref": vessel.l_ref, "n": args.n, "mu_b": list(args.mu_b)}
    start = ref.solve(vessel, 0.0, n=args.n)
    (args.out / f"{name}_start.json").write_text(
        json.dumps({"schema": SCHEMA, **meta, **_state(start)}, indent=1)
    )
    say(
        f"{vessel.name}: start {start.pattern()}, F_A = {start.f_a:.10g}, "
        f"|P_B|/|Q_B| = {start.clamp_ratio:.6g}"
    )
    events, dlmax, conv, checks = [], [], [], []
    for direction, to in (("push", args.push), ("pull", args.pull)):
        t0 = time.perf_counter()
        path = ref.follow(vessel, to, mu_b=args.mu_b, n=args.n, max_force=args.max_force, start=start)
        seconds = time.perf_counter() - t0
        say(
            f"  {direction}: {len(path.samples)} states, {len(path.events)} events, "
            f"{seconds:.1f} s ({path.stopped})"
        )
        for e in path.events:
            row = {"direction": direction, **e.row()}
            events.append(row)
            say(
                f"    {e.kind.value:18s} dl = {e.dl:+.10f}  {e.before} -> {e.after}  "
                f"F_A = {e.equilibrium.f_a:.8g}"
            )
        for m in args.mu_b:
            e = path.slip(m)
            if e is None:
                last = path.samples[-1]
                dlmax.append(
                    {
                        "direction": direction,
                        "mu_B": m,
                        "dl_max": None,
                        "note": f"B holds up to Delta_l = {last.dl:.6g} ({path.stopped}); "
                        f"|P_B|/|Q_B| = {last.clamp_ratio:.6g} there",
                    }
                )
            else:
                eq = e.equilibrium
                dlmax.append(
                    {
                        "direction": direction,
                        "mu_B": m,
                        "dl_max": abs(e.dl),
                        "dl": e.dl,
                        "F_A": eq.f_a,
                        "P_B": eq.p_b,
                        "Q_B": eq.q_b,
                        "pattern": eq.pattern(),
                        "note": e.note,
                    }
                )
        if args.check_n:
            other = ref.follow(vessel, to, mu_b=args.mu_b, n=args.check_n, max_force=args.max_force)
            pairs = list(zip(path.events, other.events, strict=False))
            if len(path.events) != len(other.events):
                ok = False
                say(
                    f"  {direction}: N = {args.check_n} finds {len(other.events)} events, "
                    f"N = {args.n} {len(path.events)}"
                )
            for a, b in pairs:
                same = a.kind is b.kind and a.after == b.after
                conv.append(
                    {
                        "direction": direction,
                        "event": a.kind.value,
                        "after": a.after,
                        "mu_B": a.mu_b,
                        f"dl_N{args.n}": a.dl,
                        f"dl_N{args.check_n}": b.dl,
                        "dl_difference": abs(a.dl - b.dl),
                        f"F_A_N{args.n}": a.equilibrium.f_a,
                        f"F_A_N{args.check_n}": b.equilibrium.f_a,
                        "same_event": same,
                    }
                )
                ok = ok and same and abs(a.dl - b.dl) < 1e-8
        rows = _checks(ref, path, args.uniform_n)
        for r in rows:
            r["direction"] = direction
        checks += rows
        ok = ok and all(r["ok"] for r in rows)
    _write(args.out, f"{name}_events", events, meta)
    _write(args.out, f"{name}_dl_max", dlmax, meta)
    _write(args.out, f"{name}_convergence", conv, meta)
    _write(args.out, f"{name}_checks", checks, meta)
    for r in dlmax:
        say(
            f"  Delta_l_max {r['direction']} mu_B = {r['mu_B']:g}: {r['dl_max']} "
            f"{r.get('pattern', '')} {r['note']}"
        )
    return ok


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    ref = _reference()

    def say(text: str) -> None:
        if not args.quiet:
            print(text, flush=True)

    ok = True
    for name in args.vessels.split(","):
        ok = _run_vessel(ref, name.strip(), args, say) and ok
    say("all checks passed" if ok else "SOME CHECKS FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
