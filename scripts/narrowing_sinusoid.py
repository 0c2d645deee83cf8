"""A bend with a local narrowing (a lesion) under a sinusoidal input, against the same bend without it.

The channel is a circular bend given by its centreline (radius R, span psi) and a half-width profile
with a Gaussian narrowing ``h(u) = h0 (1 - depth exp(-((u - u_l)/length)^2))``
(:meth:`elastica_nlp.channels.CentrelineChannel.arc`). Without the narrowing (depth 0) and with
R = (1+eta)/2, h0 = (1-eta)/2 it is the paper's channel. The input Delta_l_A = a sin(2 pi t) is
followed in displacement control and the output Delta_l_B lags (cf. Fig. 7). Writes

- ``narrowing_sinusoid.png``: Delta_l_A, Delta_l_B and F_A against t for both channels;
- ``narrowing_sinusoid.csv`` / ``.json``: every equilibrium and the summaries (output amplitudes,
  lost motion after each reversal, stuck / rigid-body phases);
- ``rods/<channel>.png``: the rod in the channel at every located transition;
- ``channel.toml``: the narrowed channel, loadable with ``--channel`` on the command line.

Checks itself (exit 1): every equilibrium verified; the output moves less than the input.

    python scripts/narrowing_sinusoid.py --out results/narrowing
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from elastica_nlp import Friction, sinusoid
from elastica_nlp.channels import CentrelineChannel
from elastica_nlp.files.io import write_json
from elastica_nlp.paper.values import (
    add_script_options,
    output_phases,
    path_summary,
    script_numerics,
    sinusoid_times,
    write_paths_csv,
)
from elastica_nlp.plots.plotting import plot_rod


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("results/narrowing"), help="output folder")
    ap.add_argument("--psi-deg", type=float, default=150.0, help="span angle of the bend [deg]")
    ap.add_argument("--radius", type=float, default=0.9, help="centreline radius [L] (default 0.9)")
    ap.add_argument("--half-width", type=float, default=0.1, help="half-width h0 [L] (default 0.1)")
    ap.add_argument("--at", type=float, default=0.3, help="lesion position u_l / (psi/2) in [-1, 1]")
    ap.add_argument("--depth", type=float, default=0.5, help="fraction of h0 removed at the lesion")
    ap.add_argument("--length", type=float, default=0.2, help="lesion length scale [rad]")
    ap.add_argument("--amplitude", type=float, default=0.3, help="input amplitude a [L] (default 0.3)")
    ap.add_argument("--cycles", type=float, default=1.0, help="input periods (default 1)")
    ap.add_argument("--steps-per-quarter", type=int, default=6, help="samples per quarter period")
    ap.add_argument("--mu-wall", type=float, default=0.5)
    ap.add_argument("--mu-clamp", type=float, default=1.0)
    add_script_options(ap)
    args = ap.parse_args(argv)
    disc, progress = script_numerics(args)
    friction = Friction(args.mu_wall, args.mu_clamp)
    lesion = {"at": args.at, "depth": args.depth, "length": args.length}
    channels = {
        "bend": CentrelineChannel.arc(args.psi_deg, args.radius, args.half_width),
        "narrowed": CentrelineChannel.arc(args.psi_deg, args.radius, args.half_width, narrowing=lesion),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    channels["narrowed"].save_toml(args.out / "channel.toml")
    paths, times, failures = {}, {}, []
    for name, ch in channels.items():
        tag = None if progress is None else (lambda m, n=name: progress(f"[{n}] {m}"))
        p = sinusoid(ch, friction, amplitude=args.amplitude, cycles=args.cycles,
                     steps_per_quarter=args.steps_per_quarter, discretisation=disc, progress=tag)  # fmt: skip
        paths[name], times[name] = p, sinusoid_times(p, args.amplitude)
        failures += [f"{name}: unverified step" for r in p.results if not r.success]
        if np.max(np.abs(p.column("dl_B"))) > args.amplitude + 1e-9:
            failures.append(f"{name}: the output moved more than the input")
        plot_rod([e.result for e in p.events], args.out / "rods" / f"{name}.png",
                 title=f"{ch.label}: transitions of the sinusoid")  # fmt: skip
    _plot(paths, times, args.out / "narrowing_sinusoid.png", args.amplitude)
    write_paths_csv(args.out / "narrowing_sinusoid.csv", list(paths.values()), list(times.values()))
    summary = {}
    for name, p in paths.items():
        s = path_summary(p)
        s["phases"] = output_phases(p, times[name])
        s["channel"] = channels[name].to_dict()
        summary[name] = s
        print(f"{name:9s} output top {s['output_top']:.5f}  valley {s['output_valley']:.5f}  "
              f"({len(p.results)} equilibria, {len(p.events)} transitions)")  # fmt: skip
    write_json(args.out / "narrowing_sinusoid.json", summary)
    for f in failures:
        print(f"FAILED: {f}", file=sys.stderr)
    print(f"wrote {args.out}")
    return 1 if failures else 0


def _plot(paths: dict, times: dict, out: Path, amplitude: float) -> None:
    fig = Figure(figsize=(10.0, 7.5), layout="constrained")
    ax, bx = fig.subplots(2, 1, sharex=True)
    colours = {"bend": "tab:blue", "narrowed": "tab:red"}
    first = next(iter(paths))
    ax.plot(times[first], paths[first].column("dl_A"), "-", color="0.3", lw=1.6, label=r"input $\Delta l_A$")
    for name, p in paths.items():
        ax.plot(times[name], p.column("dl_B"), "--", color=colours[name], lw=1.8,
                label=rf"output $\Delta l_B$, {name}")  # fmt: skip
        bx.plot(times[name], p.column("F_A"), "-", color=colours[name], lw=1.6, label=name)
    ax.set_ylabel(r"$\Delta l_A$, $\Delta l_B$ [L]")
    bx.set_ylabel(r"$F_A$ [$EI/L^2$]")
    bx.set_xlabel(r"t [input periods]   ($\Delta l_A = a \sin 2\pi t$)")
    ax.set_title(f"Sinusoidal input, a = {amplitude:g} L: a bend with and without a narrowing", loc="left")
    for a in (ax, bx):
        a.grid(alpha=0.3)
        a.legend(fontsize=9)
    FigureCanvasAgg(fig)
    fig.savefig(out, dpi=130)


if __name__ == "__main__":
    sys.exit(main())
