"""Load-unload cycles in an elliptic bend (aspect 1.1 and 0.9) against the paper's circle.

EllipticChannel(psi_deg, eta, aspect): walls O + (-sin phi, b cos phi) and O + eta (-sin phi,
b cos phi), clamps on the mid-curve, dimensionless by the outer wall's horizontal semi-axis; b = 1 is
the paper's circle (docs/model.md, "General walls"). For each direction (push: compression, pull:
tension) the script runs the force-controlled load-unload cycle on the circle and on the two
ellipses and writes

- ``elliptic_<direction>.png``: F_A against Delta_l for the three channels (cf. Figs 5-6);
- ``elliptic_<direction>.csv`` / ``.json``: every equilibrium, the located transitions and the
  summary (Delta_l_max, F_max, contact at protrusion, dissipated energy) of each channel;
- ``rods/<channel>_<direction>.png``: the rod in its channel at every located transition, with the
  contacts and the wall's forces.

It checks itself (exit status 1 on failure): every equilibrium verified; b = 1.1 inserts more and
extracts less than the circle, b = 0.9 the reverse (the room the reference rod leaves on each side).

    python scripts/elliptic_channel.py --out results/elliptic
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from elastica_nlp import CircularChannel, Friction, load_unload
from elastica_nlp.channels import EllipticChannel
from elastica_nlp.files.io import write_json
from elastica_nlp.paper.values import add_script_options, path_summary, script_numerics, write_paths_csv
from elastica_nlp.plots.plotting import plot_cycle, plot_rod


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("results/elliptic"), help="output folder")
    ap.add_argument("--psi-deg", type=float, default=150.0, help="span angle [deg] (default 150)")
    ap.add_argument("--eta", type=float, default=0.8, help="inner/outer semi-axis ratio (default 0.8)")
    ap.add_argument("--aspects", type=float, nargs="+", default=[1.1, 0.9], help="ellipse aspects b")
    ap.add_argument("--mu-wall", type=float, default=0.5, help="wall friction mu_l (default 0.5)")
    ap.add_argument("--mu-clamp", type=float, default=1.0, help="clamp friction mu_B (default 1)")
    ap.add_argument("--dF", type=float, default=0.1, help="force increment [EI/r^2] (default 0.1)")
    ap.add_argument("--directions", nargs="+", choices=("push", "pull"), default=["push", "pull"])
    add_script_options(ap)
    args = ap.parse_args(argv)
    disc, progress = script_numerics(args)
    friction = Friction(args.mu_wall, args.mu_clamp)
    channels = {"circle": CircularChannel.from_degrees(args.psi_deg, args.eta)}
    channels.update({f"b{b:g}": EllipticChannel(args.psi_deg, args.eta, b) for b in args.aspects})
    failures: list[str] = []
    report: dict = {"channels": {k: c.to_dict() for k, c in channels.items()}, "cycles": {}}
    for direction in args.directions:
        paths = {}
        for name, ch in channels.items():
            tag = None if progress is None else (lambda m, n=name, d=direction: progress(f"[{d} {n}] {m}"))
            p = load_unload(ch, friction, direction=direction, dF=args.dF, discretisation=disc, progress=tag)
            paths[name] = p
            failures += [f"{direction} {name}: unverified step" for r in p.results if not r.success]
            plot_rod([e.result for e in p.events], args.out / "rods" / f"{name}_{direction}.png",
                     title=f"{ch.label}: transitions of the {direction} cycle")  # fmt: skip
        labels = [f"{n}: Delta_l_max = {abs(p.meta['dl_max'] or 0):.4f}" for n, p in paths.items()]
        plot_cycle(list(paths.values()), args.out / f"elliptic_{direction}.png", labels=labels,
                   title=f"Load-unload cycle ({direction}) in elliptic bends against the circle, "
                         f"mu_l = {args.mu_wall:g}, mu_B = {args.mu_clamp:g}")  # fmt: skip
        write_paths_csv(args.out / f"elliptic_{direction}.csv", list(paths.values()))
        report["cycles"][direction] = {n: path_summary(p) for n, p in paths.items()}
        base = abs(paths["circle"].meta["dl_max"] or 0)
        for b in args.aspects:
            dl = abs(paths[f"b{b:g}"].meta["dl_max"] or 0)
            more = dl > base
            # more room outwards for b > 1: inserts more, extracts less (docs/model.md, "Elliptic channel")
            expected = (b > 1) == (direction == "push") if b != 1 else None
            if expected is not None and more != expected:
                failures.append(f"{direction} b = {b:g}: Delta_l_max {dl:.5f} vs circle {base:.5f}")
            print(f"{direction:4s} b = {b:<4g} Delta_l_max = {dl:.5f} (circle {base:.5f})")
    write_json(args.out / "elliptic.json", report)
    for f in failures:
        print(f"FAILED: {f}", file=sys.stderr)
    print(f"wrote {args.out}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
