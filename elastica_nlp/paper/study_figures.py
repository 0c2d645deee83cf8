"""Figs 9-11 of Liu & Chen (2012) drawn from a computed :class:`~elastica_nlp.paper.parameter_study.Study`,
each as its own PNG with its data (CSV, JSON): Delta_l_max^(C) [r_o] against mu_B [-], with the
paper's markers ● (protrusion starts) and ■ (point -> line contact at protrusion).
"""

from __future__ import annotations

import math
from pathlib import Path as FsPath

from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.transforms import offset_copy

from ..files.io import write_csv, write_json
from ..plots.plotting import save_png
from .parameter_study import TEXT_CASES, Study, StudyFigure, case_key, curve_of, param_tex, text_case
from .values import PAPER, UNITS

__all__ = ["plot_study_figure", "write_study_figure"]

_COLOURS = ["tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange"]


def _dl_or_zero(r: dict | None) -> float:
    return 0.0 if r is None or r["dl_max"] is None else float(r["dl_max"])


def plot_study_figure(study: Study, fig: StudyFigure, out_png: str | FsPath) -> FsPath:
    """One of Figs 9-11: Delta_l_max^(C) [r_o] against mu_B [-], a curve per parameter value.

    Dashed where the rod is in point contact when B slips (from ● to ■), solid in line contact
    (beyond ■); ● at the located threshold mu_B (its value next to cot(psi/2) in the legend),
    ■ at the point -> line switch; crosses at zero where B slips at once.
    """
    f = Figure(figsize=(9.0, 6.6), layout="constrained")
    ax = f.add_subplot()
    for i, v in enumerate(fig.values):
        c = _COLOURS[i % len(_COLOURS)]
        on, ln = study.onset(fig, v), study.line(fig, v)
        pts = study.points(fig, v)
        sq = ln["mu_clamp"] if ln["found"] else math.inf
        pt = [p for p in pts if p["mu_clamp"] <= sq]
        li = [p for p in pts if p["mu_clamp"] >= sq]
        ax.plot([p["mu_clamp"] for p in pt], [p["dl_max"] for p in pt], "--", color=c, lw=1.8)
        ax.plot([p["mu_clamp"] for p in li], [p["dl_max"] for p in li], "-", color=c, lw=2.2)
        cases = [p for p in pts if p["role"] == "case"]
        ax.plot([p["mu_clamp"] for p in cases], [p["dl_max"] for p in cases], "o", color=c, ms=3.5)
        zero = [
            r["mu_clamp"] for r in study.curve_cases(fig, v) if r["status"] == "ok" and r["dl_max"] is None
        ]
        # B slips at once on several curves at the same mu_B: stack their crosses downwards from zero
        below = offset_copy(ax.transData, fig=f, y=-5.0 * i, units="points")
        ax.plot(zero, [0.0] * len(zero), "x", color=c, ms=6, mew=1.5, transform=below, clip_on=False)
        err = [r["mu_clamp"] for r in study.curve_cases(fig, v) if r["status"] != "ok"]
        ax.plot(err, [0.0] * len(err), "*", color=c, ms=11)
        label = param_tex(fig.vary, v)
        if on["found"]:
            ax.plot([on["hi"], on["hi"]], [0.0, on["dl_max"]], ":", color=c, lw=1.0)
            ax.plot(on["hi"], on["dl_max"], "o", color="black", ms=8, zorder=5)
            label += rf": $\mu_B^*$ = {on['threshold']:.5f} (cot($\psi$/2) = {on['cot_psi_2']:.5f})"
        if ln["found"]:
            ax.plot(ln["mu_clamp"], ln["dl"], "s", color="black", ms=8, zorder=5)
            label += rf", ■ at $\mu_B$ = {ln['mu_clamp']:.3f}"
        ax.plot([], [], "-", color=c, lw=2.0, label=label)
    if fig.name == "fig9":
        for psi, mb in TEXT_CASES:
            r = study.cases[case_key(text_case(psi, mb))]
            y = _dl_or_zero(r)
            txt = rf"Section 6: $\psi$ = {psi:g}°, $\mu_B$ = {mb:g}: " + (
                "none" if r["dl_max"] is None else f"{y:.3f}"
            )
            ax.annotate(
                txt,
                (mb, y),
                xytext=(-30, 30) if y else (12, 22),
                textcoords="offset points",
                fontsize=8.5,
                arrowprops={"arrowstyle": "-", "color": "0.4"},
            )
    ax.set_xlim(-0.02 * study.mu_max, 1.02 * study.mu_max)
    lo, hi = ax.get_ylim()
    ax.set_ylim(-0.05 * hi, hi)  # room for the stacked crosses
    ax.set_xlabel(r"friction coefficient at clamp B, $\mu_B$ [-]", fontsize=11)
    ax.set_ylabel(r"maximal insertion $\Delta l_{max}^{(C)}$ [$r_o$]", fontsize=11)
    ax.grid(alpha=0.3)
    leg = ax.legend(
        loc="upper left",
        fontsize=8.5,
        title=f"{fig.what} ($\\mu_B^*$: located threshold)",
        title_fontsize=9,
        framealpha=0.92,
    )
    keys = [
        Line2D(
            [],
            [],
            marker="o",
            color="black",
            ls="none",
            ms=8,
            label=r"threshold $\mu_B^*$: protrusion starts",
        ),
        Line2D(
            [],
            [],
            marker="s",
            color="black",
            ls="none",
            ms=8,
            label="contact at protrusion turns from point to line",
        ),
        Line2D([], [], ls="--", color="0.3", label="point contact when B slips (protrusion)"),
        Line2D([], [], ls="-", color="0.3", lw=2.2, label="line contact when B slips (protrusion)"),
        Line2D(
            [],
            [],
            marker="x",
            color="0.3",
            ls="none",
            mew=1.6,
            label=r"B slips at once: $\Delta l_{max}^{(C)}$ = 0 (does not exist; stacked by curve)",
        ),
    ]
    ax.add_artist(leg)
    ax.legend(handles=keys, loc="lower right", fontsize=8.5, framealpha=0.92)
    fixed = ", ".join(param_tex(k, x) for k, x in fig.fixed.items())
    ax.set_title(
        f"Maximal insertion against clamp friction for various {fig.what}s "
        f"(cf. {fig.name.replace('fig', 'Fig. ')}): {fixed}",
        fontsize=11,
    )
    return save_png(f, out_png)


_CSV_COLUMNS = [
    "figure",
    "curve",
    "psi_deg",
    "eta",
    "mu_wall",
    "mu_clamp",
    "role",
    "status",
    "outcome",
    "dl_max",
    "F_max",
    "contact",
    "cot_psi_2",
    "kind",
    "message",
]


def write_study_figure(study: Study, fig: StudyFigure, out: str | FsPath) -> list[str]:
    """``<stem>``.png, .csv (one row per computed case and marker) and .json (curves, markers,
    grid, units) of one of Figs 9-11 in ``out``; returns the files."""
    out = FsPath(out)
    rows, curves = [], []
    for v in fig.values:
        c = curve_of(fig, v)
        cot = 1.0 / math.tan(math.radians(c["psi_deg"]) / 2)
        base = {"figure": fig.name, "curve": v, **c, "cot_psi_2": cot}
        for r in study.curve_cases(fig, v):
            role = "grid" if any(math.isclose(r["mu_clamp"], g) for g in study.grid) else "text"
            rows.append({**base, **r, "role": role})
        on, ln = study.onset(fig, v), study.line(fig, v)
        if on["found"]:
            rows.append(
                {
                    **base,
                    "mu_clamp": on["hi"],
                    "role": "onset",
                    "status": "ok",
                    "outcome": on["outcome"],
                    "dl_max": on["dl_max"],
                    "F_max": on["F_max"],
                    "contact": on["contact"],
                }
            )
        if ln["found"]:
            rows.append(
                {
                    **base,
                    "mu_clamp": ln["mu_clamp"],
                    "role": "line_onset",
                    "status": "ok",
                    "outcome": "slips",
                    "dl_max": ln["dl"],
                    "F_max": ln["F_A"],
                    "contact": "point/line",
                }
            )
            for side in ("below", "above"):
                s = ln[side]
                rows.append(
                    {
                        **base,
                        "mu_clamp": s["mu_clamp"],
                        "role": f"line_onset_{side}",
                        "status": "ok",
                        "outcome": "slips",
                        "dl_max": s["dl_max"],
                        "contact": s["contact"],
                    }
                )
        curves.append(
            {
                fig.vary: v,
                "channel_and_wall": c,
                "onset": on,
                "line_onset": ln,
                "points": study.points(fig, v),
            }
        )
    stem = out / fig.stem
    write_csv(f"{stem}.csv", rows, _CSV_COLUMNS)
    write_json(
        f"{stem}.json",
        {
            "figure": fig.name,
            "varies": fig.vary,
            "values": list(fig.values),
            "fixed": fig.fixed,
            "mu_B_grid": study.grid,
            "curves": curves,
            "paper": {"dl_max_C_psi165_muB0.3": PAPER["dl_max_C_psi165_muB0.3"]}
            if fig.name == "fig9"
            else {},
            "units": {**UNITS, "dl_max": "r_o", "mu_clamp": "dimensionless", "psi_deg": "deg"},
        },
    )
    png = plot_study_figure(study, fig, f"{stem}.png")
    return [str(png), f"{stem}.csv", f"{stem}.json"]
