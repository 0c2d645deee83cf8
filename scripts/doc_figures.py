"""The documentation's figure: a rod in its channel with the wall's forces, drawn by the library.

``rod_max_insertion.png``: the paper's channel (psi = 150 deg, eta = 0.8) with mu_l = 0.5 and
mu_B = 1, pushed until clamp B slips (Delta_l_max^(C), point d of the paper's Fig. 5). The rod
lies on the outer wall from C to D in sliding line contact; the arrows are the concentrated wall
forces at C and D and the distributed load along C-D, normal q and friction mu_l q (Liu & Chen
2012, Fig. 3 and eq. 33-36), drawn by :func:`elastica_nlp.plots.plotting.plot_rod`. Beside it,
``rod_max_insertion.csv`` holds the rod (s, theta, x, y, M) and ``rod_max_insertion.json`` the
case, Delta_l_max, F_max, the forces at A, C, D and B and the load q along C-D.

It checks itself (exit status 1 on failure): B slips in line contact, the state drawn is
verified, and Delta_l_max^(C) is the paper's 0.174 to its last digit.

    python scripts/doc_figures.py              # writes docs/images/
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from elastica_nlp import CircularChannel, Friction, max_insertion
from elastica_nlp.files.io import write_csv, write_json
from elastica_nlp.paper.values import PAPER, add_script_options, script_numerics
from elastica_nlp.plots.plotting import plot_rod

STEM = "rod_max_insertion"


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], allow_abbrev=False)
    ap.add_argument(
        "--out", type=Path, default=Path("docs/images"), help="output folder (default docs/images)"
    )
    add_script_options(ap)
    args = ap.parse_args(argv)
    disc, progress = script_numerics(args)
    channel = CircularChannel.from_degrees(150.0, 0.8)
    friction = Friction(mu_wall=0.5, mu_clamp=1.0)
    m = max_insertion(channel, friction, direction="push", discretisation=disc, progress=progress)
    r = m.path.results[-1]  # the equilibrium at which B slips
    v = r.values
    failures = []
    if m.outcome != "slips" or m.contact_at_protrusion != "line":
        failures.append(f"expected B to slip in line contact, got {m.outcome}, {m.contact_at_protrusion}")
    if not r.success:
        failures.append("the state drawn is not verified")
    if m.dl_max is None or round(m.dl_max, 3) != PAPER["dl_max_C_mu0.5"]:
        failures.append(
            f"Delta_l_max^(C) = {m.dl_max} does not round to the paper's {PAPER['dl_max_C_mu0.5']}"
        )

    label = f"sliding line contact C-D, outer wall: Delta_l = {v['dl']:.4f}, F_A = {v['F_A']:.4f}"
    plot_rod(
        r,
        args.out / f"{STEM}.png",
        labels=[label],
        title="psi = 150 deg, eta = 0.8, mu_l = 0.5, mu_B = 1: the rod as clamp B slips (Delta_l_max^(C))",
    )
    columns = ("s", "theta", "x", "y", "M")
    write_csv(
        args.out / f"{STEM}.csv",
        [
            dict(zip(columns, row, strict=True))
            for row in zip(*(getattr(r.shape, c) for c in columns), strict=True)
        ],
    )
    load = r.verification.line_load
    forces = ("M_A", "Q_A", "F_A", "s_C", "R_C", "T_C", "s_D", "R_D", "T_D", "mu", "s_B", "P_B", "Q_B")
    write_json(
        args.out / f"{STEM}.json",
        {
            "case": {**channel.to_dict(), "mu_wall": friction.mu_wall, "mu_clamp": friction.mu_clamp},
            "dl_max": m.dl_max,
            "F_max": m.F_max,
            "pattern": r.label,
            "state": {k: v[k] for k in forces},
            "line_load": None if load is None else {"s": list(load[0]), "q": list(load[1])},
            "units": {"length": "r_o", "force": "EI/r_o^2", "moment": "EI/r_o", "q": "EI/r_o^3"},
            "verified": r.success,
        },
    )
    for f in failures:
        print(f"FAILED: {f}", file=sys.stderr)
    print(
        f"Delta_l_max^(C) = {m.dl_max:.5f}, F_max = {m.F_max:.4f}; wrote {args.out / STEM}.{{png,csv,json}}"
    )
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
