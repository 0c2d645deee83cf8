"""The bench experiment of Liu & Chen (2012), Section 5, in SI units: 3 cm of sinusoidal input motion.

Acrylic channel r_i = 8 cm, r_o = 10 cm, span angle psi = 150 deg; SK5 carbon-steel strip,
E = 205 GPa, 46 mm wide and 0.1 mm thick (bending about the thin direction, EI = E b h^3/12);
wall friction mu_l = 0.5, clamp friction mu_B = 1.0. The input end A is moved sinusoidally by
3 cm for two cycles; the output end B lags. The physical set-up is built from these SI values
(elastica_nlp.model.units.PhysicalSetup), the input amplitude converted from mm, and the output
amplitudes reported in mm next to the paper's Fig. 7 (0.126 and 0.132 r_o, i.e. 12.6 and
13.2 mm at the top and the valley).

Writes bench_experiment.png ((a) Delta_l_A and Delta_l_B in mm, (b) F_A in N, against time in
input periods), bench_experiment.csv (one row per equilibrium, mm and N beside the
dimensionless values) and bench_experiment.json (set-up, inputs, results, the comparison).
Exit status 1 if an output amplitude differs from the paper's by more than half a unit in the
last digit the paper prints (0.0005 r_o = 0.05 mm). The amplitudes do not depend on the sampling
(--steps-per-quarter): the reversals are samples and the slips of B are located exactly.

    python scripts/bench_experiment.py --out results/bench
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from elastica_nlp import Discretisation, Friction, sinusoid
from elastica_nlp.files.io import write_csv, write_json
from elastica_nlp.model.units import PhysicalSetup
from elastica_nlp.paper.values import PAPER, PRINTED, sinusoid_times
from elastica_nlp.plots.plotting import save_png
from elastica_nlp.runtime.progress import progress_bar, resolve_mode

#: Section 5's bench, in SI
BENCH = {
    "r_outer_m": 0.10,
    "r_inner_m": 0.08,
    "youngs_modulus_Pa": 205e9,
    "width_m": 0.046,
    "thickness_m": 0.1e-3,
    "psi_deg": 150.0,
    "mu_wall": 0.5,
    "mu_clamp": 1.0,
    "amplitude_mm": 30.0,
}
#: half a unit in the last digit of the paper's 0.126 / 0.132 [r_o]: 0.05 mm on this bench
TOL = PRINTED


def setup_of(bench: dict) -> PhysicalSetup:
    """The physical set-up of the bench (r_o, r_i, EI = E b h^3 / 12)."""
    return PhysicalSetup.from_rectangular_section(
        r_o=bench["r_outer_m"],
        r_i=bench["r_inner_m"],
        E=bench["youngs_modulus_Pa"],
        b=bench["width_m"],
        h=bench["thickness_m"],
    )


def plot(t: np.ndarray, a_mm: np.ndarray, b_mm: np.ndarray, f_n: np.ndarray, out_png: Path) -> None:
    fig = Figure(figsize=(7.0, 6.0))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.plot(t, a_mm, color="tab:blue", label=r"input $\Delta l_A$")
    ax1.plot(t, b_mm, color="tab:red", label=r"output $\Delta l_B$")
    ax1.axhline(0.0, color="0.6", lw=0.6)
    ax1.set_ylabel("displacement [mm]")
    ax1.legend(loc="upper right", fontsize=8)
    ax1.set_title("(a) bench of Liu & Chen (2012), Section 5: 30 mm input", fontsize=9)
    ax2.plot(t, f_n, color="black")
    ax2.axhline(0.0, color="0.6", lw=0.6)
    ax2.set_ylabel(r"input force $F_A$ [N]")
    ax2.set_xlabel("time t [input periods]")
    ax2.set_title("(b) force at the input end", fontsize=9)
    fig.tight_layout()
    save_png(fig, out_png)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], allow_abbrev=False)
    ap.add_argument("--out", type=Path, default=Path("results/bench"), help="output folder")
    ap.add_argument("--cycles", type=float, default=2.0, help="input periods (paper: 2)")
    ap.add_argument("--steps-per-quarter", type=int, default=12, help="samples per quarter period")
    ap.add_argument("--nodes", type=int, default=None, help="shooting intervals per segment")
    ap.add_argument("--quiet", "-q", action="store_true", help="nothing on stderr")
    ap.add_argument("--verbose", action="store_true", help="a line per sample on stderr instead of a bar")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.cycles) and args.cycles >= 1.0):
        ap.error(f"--cycles must be >= 1 (the valley is reached at t = 3/4) [periods], got {args.cycles}")

    setup = setup_of(BENCH)
    channel = setup.channel(BENCH["psi_deg"])
    friction = Friction(BENCH["mu_wall"], BENCH["mu_clamp"])
    amplitude = float(setup.length_from_mm(BENCH["amplitude_mm"]))
    disc = None if args.nodes is None else Discretisation(nodes=args.nodes)

    t0 = time.perf_counter()
    mode = resolve_mode(quiet=args.quiet, verbose=args.verbose)
    from elastica_nlp.drivers.paths import sinusoid_samples

    n = len(sinusoid_samples(args.cycles, args.steps_per_quarter)) - 1
    with progress_bar("bench sinusoid", total=n, unit="sample", mode=mode) as progress:

        def step(p) -> None:
            v = p.results[-1].values
            progress.advance(
                state=f"dl_A = {setup.length_to_mm(v['dl_A']):+.2f} mm  dl_B = "
                f"{setup.length_to_mm(v['dl_B']):+.3f} mm  {p.results[-1].label}"
            )

        path = sinusoid(
            channel,
            friction,
            amplitude=amplitude,
            cycles=args.cycles,
            steps_per_quarter=args.steps_per_quarter,
            discretisation=disc,
            progress=progress,
            on_step=step,
        )
    seconds = time.perf_counter() - t0

    s = path.summary()
    t = sinusoid_times(path, amplitude)
    a, b, f = path.column("dl_A"), path.column("dl_B"), path.column("F_A")
    a_mm, b_mm, f_n = setup.length_to_mm(a), setup.length_to_mm(b), setup.force_to_newton(f)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = [
        {
            "t": float(ti),
            "dl_A": float(ai),
            "dl_B": float(bi),
            "F_A": float(fi),
            "dl_A_mm": float(ami),
            "dl_B_mm": float(bmi),
            "F_A_N": float(fni),
            "label": r.label,
        }
        for ti, ai, bi, fi, ami, bmi, fni, r in zip(t, a, b, f, a_mm, b_mm, f_n, path.results, strict=True)
    ]
    write_csv(args.out / "bench_experiment.csv", rows)
    plot(t, a_mm, b_mm, f_n, args.out / "bench_experiment.png")

    checks = []
    for key, paper_key, name in (
        ("output_top", "output_top", "output amplitude, top"),
        ("output_valley", "output_valley", "output amplitude, valley"),
    ):
        paper = PAPER[paper_key]
        ours = float(s[key])
        checks.append(
            {
                "quantity": name,
                "paper": paper,
                "paper_mm": float(setup.length_to_mm(paper)),
                "ours": ours,
                "ours_mm": float(setup.length_to_mm(ours)),
                "difference_mm": float(setup.length_to_mm(ours - paper)),
                "tolerance_mm": float(setup.length_to_mm(TOL)),
                "ok": abs(ours - paper) <= TOL,
            }
        )
    ok = all(c["ok"] for c in checks)
    write_json(
        args.out / "bench_experiment.json",
        {
            "bench": BENCH,
            "physical": setup.to_dict(),
            "eta": channel.eta,
            "amplitude": amplitude,
            "cycles": args.cycles,
            "steps_per_quarter": args.steps_per_quarter,
            "output_top": s["output_top"],
            "output_valley": s["output_valley"],
            **setup.si_fields(
                {
                    "output_top": s["output_top"],
                    "output_valley": s["output_valley"],
                    "F_A_max": float(f.max()),
                }
            ),
            "F_A_min_N": float(f_n.min()),
            "checks": checks,
            "all_ok": ok,
        },
    )

    print(
        f"Liu & Chen (2012), Section 5 bench in SI: r_o = {1e3 * setup.r_o:g} mm, "
        f"r_i = {1e3 * setup.r_i:g} mm, EI = {setup.EI:.4g} N m^2 (force scale {setup.force_scale:.4g} N), "
        f"psi = {BENCH['psi_deg']:g} deg, mu_l = {BENCH['mu_wall']:g}, mu_B = {BENCH['mu_clamp']:g}; "
        f"input amplitude {BENCH['amplitude_mm']:g} mm = {amplitude:.6g} r_o, {args.cycles:g} cycles"
    )
    print()
    print(f"{'quantity':<26} {'paper (Fig. 7)':>22} {'ours':>22} {'difference':>12}  check")
    for c in checks:
        paper_text = f"{c['paper']:.3f} r_o = {c['paper_mm']:.1f} mm"
        ours_text = f"{c['ours']:.5f} r_o = {c['ours_mm']:.2f} mm"
        print(
            f"{c['quantity']:<26} {paper_text:>22} {ours_text:>22} {c['difference_mm']:>+9.3f} mm  "
            f"{'ok' if c['ok'] else 'FAIL'} (|diff| <= {c['tolerance_mm']:.2f} mm)"
        )
    print()
    print(f"input force F_A from {f_n.min():+.4f} N to {f_n.max():+.4f} N; {len(path.results)} equilibria "
          f"({seconds:.1f} s)")  # fmt: skip
    print(f"wrote {args.out / 'bench_experiment'}.{{png,csv,json}}")
    if not ok:
        print("bench_experiment: the output amplitudes differ from the paper's", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
