"""Figs 9-11 of Liu & Chen (2012), Section 6: Delta_l_max^(C) (push) against the clamp friction mu_B.

Fig. 9: mu_l = 0.5, eta = 0.8, psi = 120, 135, 150, 165 deg; Fig. 10: mu_l = 0.5, psi = 150 deg,
eta = 0.7, 0.8, 0.9; Fig. 11: eta = 0.8, psi = 150 deg, mu_l = 0, 0.25, 0.5, 0.75. mu_B runs over
``--points`` values from 0 to ``--mu-max``, plus, for every curve, the threshold cot(psi/2) (the
black dot of the figures, where protrusion starts) and a value just below it (to bracket the
onset), plus the two cases quoted in the text (psi = 120 and 165 deg at mu_B = 0.3). Cases shared
by several figures are computed once, in parallel processes (``--workers``); the raw sweep is
saved case by case to fig9_11_sweep.jsonl; after a stop, ``--resume`` computes only the cases not in it.

Writes fig9_11_parameter_study.{png,csv,json} and prints the checks against the paper:
(a) psi = 120 deg, mu_B = 0.3: no Delta_l_max; (b) psi = 165 deg, mu_B = 0.3: 0.159 with point
contact; (c) the threshold mu_B equals cot(psi/2), whatever eta and mu_l; (d) Delta_l_max grows
with mu_B, psi, 1/eta and mu_l; (e) psi(1-eta)/4 <= Delta_l_max^(C) <= psi(1-eta)/2.
Exit status 1 if (a) or (b) fails; (c)-(e) are reported as measured.

    python scripts/fig9_11_parameter_study.py --out results/fig9_11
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
from matplotlib.lines import Line2D

from elastica_nlp.files.io import write_csv, write_json
from elastica_nlp.paper.values import PAPER, UNITS
from elastica_nlp.plots.plotting import save_png
from elastica_nlp.studies.sweep import sweep_info, sweep_max_insertion

#: The three figures: fixed parameters and the one that varies between curves.
FIGURES = {
    "fig9": {
        "fixed": {"eta": 0.8, "mu_wall": 0.5},
        "vary": "psi_deg",
        "values": (120.0, 135.0, 150.0, 165.0),
    },
    "fig10": {"fixed": {"psi_deg": 150.0, "mu_wall": 0.5}, "vary": "eta", "values": (0.7, 0.8, 0.9)},
    "fig11": {"fixed": {"psi_deg": 150.0, "eta": 0.8}, "vary": "mu_wall", "values": (0.0, 0.25, 0.5, 0.75)},
}
LABEL = {"psi_deg": r"$\psi$ = {:g}°", "eta": r"$\eta$ = {:g}", "mu_wall": r"$\mu_l$ = {:g}"}
TEXT = {"psi_deg": "psi = {:g} deg", "eta": "eta = {:g}", "mu_wall": "mu_l = {:g}"}
FIXED_TEXT = {"psi_deg": r"$\psi$ = {:g}°", "eta": r"$\eta$ = {:g}", "mu_wall": r"$\mu_l$ = {:g}"}
#: Does Delta_l_max grow (+1) or shrink (-1) with the varied parameter (paper, Section 6)?
TREND = {"psi_deg": +1, "eta": -1, "mu_wall": +1}
#: The cases quoted in the text of Section 6 (mu_l = 0.5, eta = 0.8, mu_B = 0.3).
CHECK_A = {"psi_deg": 120.0, "eta": 0.8, "mu_wall": 0.5, "mu_clamp": 0.3}
CHECK_B = {"psi_deg": 165.0, "eta": 0.8, "mu_wall": 0.5, "mu_clamp": 0.3}
TOL_B = 5e-4  # the paper prints 0.159
BELOW = 1e-3  # the point below the threshold: mu_B = cot(psi/2) - BELOW
GROW_TOL = 1e-9  # "grows": each value exceeds the previous one by more than this [r_o]
COLOURS = ["tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange"]


def cot_half(psi_deg: float) -> float:
    """cot(psi/2) as :mod:`elastica_nlp.studies.sweep` computes it (1 / tan): the threshold case is the
    same float."""
    return 1.0 / math.tan(math.radians(psi_deg) / 2)


def key(c: dict) -> tuple:
    return tuple(round(float(c[k]), 12) for k in ("psi_deg", "eta", "mu_wall", "mu_clamp"))


def curve_params(fig: str, value: float) -> dict:
    spec = FIGURES[fig]
    return {**spec["fixed"], spec["vary"]: value}


def build_cases(figs: Sequence[str], grid: Sequence[float]) -> tuple[list[dict], dict]:
    """Unique sweep cases, and for each key the roles it plays (figure curve, grid/threshold/...)."""
    cases: dict[tuple, dict] = {}
    roles: dict[tuple, list[str]] = {}

    def add(c: dict, role: str) -> None:
        c = {**c, "direction": "push"}
        k = key(c)
        cases.setdefault(k, c)
        if role not in roles.setdefault(k, []):
            roles[k].append(role)

    for fig in figs:
        for v in FIGURES[fig]["values"]:
            p = curve_params(fig, v)
            th = cot_half(p["psi_deg"])
            for mb in grid:
                add({**p, "mu_clamp": float(mb)}, f"{fig}:grid")
            add({**p, "mu_clamp": th}, f"{fig}:threshold")
            if th - BELOW >= 0:
                add({**p, "mu_clamp": th - BELOW}, f"{fig}:below_threshold")
    add(CHECK_A, "check_a")
    add(CHECK_B, "check_b")
    if "fig9" in figs:  # the quoted cases lie on the Fig. 9 curves: draw them too
        add(CHECK_A, "fig9:text")
        add(CHECK_B, "fig9:text")
    return list(cases.values()), roles


def curve_rows(rows_by_key: dict, fig: str, value: float) -> list[dict]:
    """Rows of one curve, sorted by mu_B."""
    p = curve_params(fig, value)
    out = [
        r
        for r in rows_by_key.values()
        if all(math.isclose(r[k], p[k]) for k in p) and any(x.startswith(fig + ":") for x in r["roles"])
    ]
    return sorted(out, key=lambda r: r["mu_clamp"])


def exists(r: dict) -> bool:
    return r["status"] == "ok" and r["dl_max"] is not None


def check_threshold(rows_by_key: dict, figs: Sequence[str]) -> tuple[list[str], list[dict], bool]:
    """(c): per curve, the measured onset bracket of Delta_l_max and whether it contains cot(psi/2)."""
    lines, curves, ok_all = [], [], True
    for fig in figs:
        spec = FIGURES[fig]
        for v in spec["values"]:
            rs = curve_rows(rows_by_key, fig, v)
            th = cot_half(curve_params(fig, v)["psi_deg"])
            lo = max((r["mu_clamp"] for r in rs if r["status"] == "ok" and not exists(r)), default=None)
            hi = min((r["mu_clamp"] for r in rs if exists(r)), default=None)
            # consistent: nothing below the onset exists and everything from it on does
            consistent = all(exists(r) == (r["mu_clamp"] >= th) for r in rs if r["status"] == "ok")
            ok = consistent and hi is not None and math.isclose(hi, th) and (lo is None or lo < th)
            ok_all &= ok
            at = next((r for r in rs if math.isclose(r["mu_clamp"], th)), None)
            curves.append(
                {
                    "figure": fig,
                    spec["vary"]: v,
                    "cot_psi_2": th,
                    "largest_mu_B_without": lo,
                    "smallest_mu_B_with": hi,
                    "dl_max_at_threshold": at["dl_max"] if at else None,
                    "contact_at_threshold": at["contact"] if at else None,
                    "ok": ok,
                }
            )
            lo_s = "-" if lo is None else f"{lo:.4f}"
            hi_s = "never" if hi is None else f"{hi:.4f}"
            lines.append(
                f"  {fig} {TEXT[spec['vary']].format(v):15s} cot(psi/2) = {th:.4f}: none at mu_B <= {lo_s}, "
                f"exists from {hi_s} (dl_max there {fmt(at['dl_max'] if at else None)}) "
                f"{'ok' if ok else 'NOT OK'}"
            )
    # independence of eta and mu_l: the same onset on every curve of Figs 10 and 11
    for fig in ("fig10", "fig11"):
        if fig in figs:
            his = [c["smallest_mu_B_with"] for c in curves if c["figure"] == fig]
            same = all(h is not None and math.isclose(h, his[0]) for h in his)
            ok_all &= same
            what = "eta" if fig == "fig10" else "mu_l"
            lines.append(
                f"  {fig}: onset independent of {what}: "
                f"{', '.join(fmt(h, 4) for h in his)} {'ok' if same else 'NOT OK'}"
            )
    return lines, curves, ok_all


def check_monotone(rows_by_key: dict, figs: Sequence[str]) -> tuple[list[str], list[dict]]:
    """(d): one line per monotonicity claim, as measured (None counts as 'does not exist' = 0)."""
    lines, claims = [], []

    def report(claim: str, pairs: list[tuple[str, float, float]]) -> None:
        bad = [p for p in pairs if not p[2] > p[1] + GROW_TOL]
        ok = bool(pairs) and not bad
        claims.append({"claim": claim, "pairs": len(pairs), "violations": [p[0] for p in bad], "ok": ok})
        tail = (
            "" if not bad else "; violated at " + "; ".join(f"{p[0]} ({p[1]:.5f} -> {p[2]:.5f})" for p in bad)
        )
        lines.append(
            f"  {claim}: {len(pairs) - len(bad)}/{len(pairs)} comparisons {'ok' if ok else 'NOT OK'}{tail}"
        )

    # with mu_B, on every curve (existing values only)
    pairs = []
    for fig in figs:
        spec = FIGURES[fig]
        for v in spec["values"]:
            rs = [r for r in curve_rows(rows_by_key, fig, v) if exists(r)]
            for a, b in zip(rs, rs[1:], strict=False):
                where = f"{fig} {TEXT[spec['vary']].format(v)}, mu_B {a['mu_clamp']:.4g}->{b['mu_clamp']:.4g}"
                pairs.append((where, a["dl_max"], b["dl_max"]))
    report("Delta_l_max grows with mu_B (every curve)", pairs)
    # with the curve parameter, at each grid mu_B
    names = {
        "fig9": "Delta_l_max grows with psi (Fig. 9, same mu_B)",
        "fig10": "Delta_l_max grows as eta decreases (Fig. 10, same mu_B)",
        "fig11": "Delta_l_max grows with mu_l (Fig. 11, same mu_B)",
    }
    for fig in figs:
        spec = FIGURES[fig]
        vals = sorted(spec["values"], reverse=TREND[spec["vary"]] < 0)  # in the order of growth
        by_mu: dict[float, list[dict]] = {}
        for v in vals:
            for r in curve_rows(rows_by_key, fig, v):
                if f"{fig}:grid" in r["roles"] and r["status"] == "ok":
                    by_mu.setdefault(round(r["mu_clamp"], 12), []).append(r)
        pairs = []
        for mb, rs in sorted(by_mu.items()):
            ys = [r["dl_max"] or 0.0 for r in rs]
            if not any(ys):
                continue  # no curve has Delta_l_max here: nothing to compare
            for ra, rb, ya, yb in zip(rs, rs[1:], ys, ys[1:], strict=False):
                if ya == 0.0 and yb == 0.0:
                    continue
                a, b = ra[spec["vary"]], rb[spec["vary"]]
                pairs.append((f"mu_B = {mb:.4g}, {spec['vary']} {a:g}->{b:g}", ya, yb))
        report(names[fig], pairs)
    return lines, claims


def fmt(x: float | None, nd: int = 5) -> str:
    return "none" if x is None else f"{x:.{nd}f}"


def plot(rows_by_key: dict, figs: Sequence[str], out_png: Path, mu_max: float) -> Path:
    """One panel per figure: Delta_l_max^(C) against mu_B, one curve per parameter value."""
    fig_ = Figure(figsize=(5.6 * len(figs), 5.4), layout="constrained")
    axes = fig_.subplots(1, len(figs), squeeze=False)[0]
    titles = {
        "fig9": "(cf. Fig. 9) span angle",
        "fig10": "(cf. Fig. 10) gap ratio",
        "fig11": "(cf. Fig. 11) wall friction",
    }
    for ax, fig in zip(axes, figs, strict=True):
        spec = FIGURES[fig]
        for i, v in enumerate(spec["values"]):
            c = COLOURS[i % len(COLOURS)]
            rs = curve_rows(rows_by_key, fig, v)
            th = cot_half(curve_params(fig, v)["psi_deg"])
            ys = [r for r in rs if exists(r)]
            ax.plot(
                [r["mu_clamp"] for r in ys],
                [r["dl_max"] for r in ys],
                "-",
                color=c,
                lw=1.6,
                label=LABEL[spec["vary"]].format(v)
                + (rf"  (cot($\psi$/2) = {th:.3f})" if spec["vary"] == "psi_deg" else ""),
            )
            for r in ys:
                at_th = math.isclose(r["mu_clamp"], th)
                m = "s" if r["contact"] == "line" else "o"
                ax.plot(
                    r["mu_clamp"],
                    r["dl_max"],
                    m,
                    ms=9 if at_th else 6,
                    mfc="black" if at_th else c,
                    mec="black" if at_th else c,
                    zorder=4,
                )
            # cases where B slips at once: crosses along the bottom of the panel
            none = [r["mu_clamp"] for r in rs if r["status"] == "ok" and not exists(r)]
            ax.plot(
                none,
                [0.015 + 0.025 * i] * len(none),
                "x",
                color=c,
                ms=6,
                mew=1.5,
                transform=ax.get_xaxis_transform(),
                clip_on=False,
            )
            err = [r["mu_clamp"] for r in rs if r["status"] != "ok"]
            if err:
                ax.plot(err, [0.97] * len(err), "*", color=c, ms=9, transform=ax.get_xaxis_transform())
        ax.set_xlim(-0.03 * mu_max, 1.03 * mu_max)
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo - 0.12 * (hi - lo), hi)  # room for the crosses
        ax.set_xlabel(r"clamp friction $\mu_B$ [-]", fontsize=11)
        ax.set_ylabel(r"$\Delta l_{max}^{(C)}$ [$r_o$]", fontsize=11)
        fixed = ", ".join(FIXED_TEXT[k].format(x) for k, x in spec["fixed"].items())
        if "psi_deg" in spec["fixed"]:
            fixed += rf" (cot($\psi$/2) = {cot_half(spec['fixed']['psi_deg']):.3f})"
        ax.set_title(f"{titles[fig]}: {fixed}", fontsize=11)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=9, framealpha=0.9)
    keys = [
        Line2D([], [], marker="o", color="0.3", ls="none", label="point contact at protrusion"),
        Line2D([], [], marker="s", color="0.3", ls="none", label="line contact at protrusion"),
        Line2D(
            [], [], marker="o", color="black", ms=9, ls="none",
            label=r"threshold $\mu_B$ = cot($\psi$/2): protrusion starts",
        ),
        Line2D(
            [], [], marker="x", color="0.3", ls="none", mew=1.5,
            label=r"B slips at once: no $\Delta l_{max}^{(C)}$ (drawn at the bottom)",
        ),
    ]  # fmt: skip
    fig_.legend(handles=keys, loc="outside lower center", ncol=len(keys), fontsize=9.5, frameon=False)
    fig_.suptitle(
        r"Maximal insertion $\Delta l_{max}^{(C)}$ (push) before clamp B slips, against the clamp friction "
        r"$\mu_B$ (Liu & Chen 2012, Section 6)",
        fontsize=12,
    )
    return save_png(fig_, out_png)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], allow_abbrev=False)
    ap.add_argument("--out", type=Path, default=Path("results/fig9_11"), help="output folder")
    ap.add_argument("--workers", type=int, default=2, help="processes (1: serial)")
    ap.add_argument("--points", type=int, default=7, help="grid values of mu_B from 0 to --mu-max")
    ap.add_argument("--mu-max", type=float, default=1.5, help="largest mu_B of the grid [-]")
    ap.add_argument(
        "--only", nargs="+", choices=sorted(FIGURES), default=None, help="compute these figures only"
    )
    ap.add_argument("--quiet", "-q", action="store_true", help="no progress on stderr")
    ap.add_argument(
        "--resume",
        action="store_true",
        help="keep the cases already in OUT/fig9_11_sweep.jsonl (from a stopped run) and compute the rest",
    )
    args = ap.parse_args(argv)
    if args.points < 1:
        ap.error(f"--points must be >= 1 [count], got {args.points}")
    if not (math.isfinite(args.mu_max) and args.mu_max > 0):
        ap.error(f"--mu-max must be a positive number [-], got {args.mu_max}")
    if args.workers < 1:
        ap.error(f"--workers must be >= 1 [count], got {args.workers}")
    sweep_file = args.out / "fig9_11_sweep.jsonl"
    info = sweep_info(sweep_file)
    if not args.resume and info is not None and not info["complete"]:
        ap.error(
            f"{sweep_file} holds an unfinished sweep ({info['rows']} of {info['cases']} cases): continue it "
            "with --resume, or delete it to start afresh"
        )
    figs = [f for f in FIGURES if args.only is None or f in args.only]
    grid = (
        [float(x) for x in np.linspace(0.0, args.mu_max, args.points)] if args.points > 1 else [args.mu_max]
    )
    cases, roles = build_cases(figs, grid)

    def progress(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    print(
        f"{len(cases)} cases (figures {', '.join(figs)}; mu_B grid {', '.join(f'{x:g}' for x in grid)}), "
        f"{args.workers} worker(s)",
        flush=True,
    )
    rows = sweep_max_insertion(
        cases,
        workers=args.workers,
        out=sweep_file,
        progress=None if args.quiet else progress,
        resume=args.resume,
    )
    t_sweep = time.perf_counter() - t0
    rows_by_key: dict[tuple, dict] = {}
    for r in rows:
        r = dict(r)
        k = key(r)
        r["roles"] = roles[k]
        r["figures"] = ";".join(sorted({x.split(":")[0] for x in roles[k] if x.startswith("fig")}))
        r.setdefault("threshold_mu_clamp", cot_half(r["psi_deg"]))
        psi = math.radians(r["psi_deg"])
        r["range_lo"] = psi * (1 - r["eta"]) / 4
        r["range_hi"] = psi * (1 - r["eta"]) / 2
        r["in_range"] = None if not exists(r) else bool(r["range_lo"] <= r["dl_max"] <= r["range_hi"])
        rows_by_key[k] = r
    all_rows = sorted(rows_by_key.values(), key=lambda r: key(r))
    errors = [r for r in all_rows if r["status"] != "ok"]

    # (a), (b): the cases quoted in the text
    ra, rb = rows_by_key[key(CHECK_A)], rows_by_key[key(CHECK_B)]
    ok_a = ra["status"] == "ok" and ra["dl_max"] is None
    paper_b = PAPER["dl_max_C_psi165_muB0.3"]
    ok_b = exists(rb) and abs(rb["dl_max"] - paper_b) <= TOL_B and rb["contact"] == "point"
    # (c), (d), (e)
    th_lines, th_curves, ok_c = check_threshold(rows_by_key, figs)
    mono_lines, mono_claims = check_monotone(rows_by_key, figs)
    have = [r for r in all_rows if exists(r)]
    inside = [r for r in have if r["in_range"]]
    outside = [r for r in have if not r["in_range"]]

    # files
    stem = args.out / "fig9_11_parameter_study"
    columns = [
        "figures", "psi_deg", "eta", "mu_wall", "mu_clamp", "direction", "status", "dl_max", "F_max",
        "contact", "threshold_mu_clamp", "range_lo", "range_hi", "in_range", "kind", "message", "role",
    ]  # fmt: skip
    write_csv(f"{stem}.csv", [{**r, "role": ";".join(r["roles"])} for r in all_rows], columns)
    png = plot(rows_by_key, figs, Path(f"{stem}.png"), args.mu_max)
    t_total = time.perf_counter() - t0
    checks = {
        "a_psi120_muB0.3_no_dl_max": {"paper": "does not exist", "ours": ra["dl_max"], "ok": ok_a},
        "b_psi165_muB0.3": {
            "paper": paper_b, "ours": rb["dl_max"], "tol": TOL_B, "contact_paper": "point",
            "contact_ours": rb["contact"], "ok": ok_b,
        },
        "c_threshold_cot_psi_2": {"curves": th_curves, "ok": ok_c},
        "d_monotonicity": mono_claims,
        "e_range_psi(1-eta)/4..psi(1-eta)/2": {
            "inside": len(inside), "with_dl_max": len(have),
            "outside": [{k: r[k] for k in ("psi_deg", "eta", "mu_wall", "mu_clamp", "dl_max", "range_lo",
                                           "range_hi")} for r in outside],
        },
    }  # fmt: skip
    write_json(
        f"{stem}.json",
        {
            "figures": {f: FIGURES[f] for f in figs},
            "mu_B_grid": grid,
            "below_threshold_offset": BELOW,
            "cases": len(cases),
            "errors": len(errors),
            "checks": checks,
            "exit_ok": ok_a and ok_b,
            "workers": args.workers,
            "units": {**UNITS, "dl_max": "r_o", "mu": "dimensionless"},
            # relative to the output folder: the folder can be moved or renamed
            "files": [f"{stem.name}.csv", f"{stem.name}.json", Path(png).name, "fig9_11_sweep.jsonl"],
        },
    )

    # report
    print("\nDelta_l_max^(C) [r_o] against mu_B (contact at protrusion: p = point, l = line):")
    for fig in figs:
        spec = FIGURES[fig]
        for v in spec["values"]:
            cells = []
            for r in curve_rows(rows_by_key, fig, v):
                if r["status"] != "ok":
                    val = "ERROR"
                else:
                    val = fmt(r["dl_max"], 4) + r["contact"][:1] if exists(r) else "none"
                cells.append(f"{r['mu_clamp']:.4g}:{val}")
            print(f"  {fig} {TEXT[spec['vary']].format(v):15s} " + "  ".join(cells))
    print("\nChecks against the paper (Section 6), paper vs ours:")
    print(
        f"(a) psi = 120 deg, mu_B = 0.3: paper 'does not exist'; ours {fmt(ra['dl_max'])} "
        f"(cot(60 deg) = {cot_half(120):.4f} > 0.3) {'ok' if ok_a else 'FAILED'}"
    )
    diff_b = None if rb["dl_max"] is None else rb["dl_max"] - paper_b
    print(
        f"(b) psi = 165 deg, mu_B = 0.3: paper {paper_b} (point contact); ours {fmt(rb['dl_max'])} "
        f"({rb['contact']} contact), difference {fmt(diff_b)} "
        f"(tol {TOL_B:g}) {'ok' if ok_b else 'FAILED'}"
    )
    print(
        f"(c) onset of Delta_l_max at mu_B = cot(psi/2), independent of eta and mu_l "
        f"(bracket: cot(psi/2) - {BELOW:g} and cot(psi/2)): {'ok' if ok_c else 'NOT OK'}"
    )
    print("\n".join(th_lines))
    print("(d) monotonicity (as measured; no Delta_l_max counts as 0):")
    print("\n".join(mono_lines))
    print(f"(e) psi(1-eta)/4 <= Delta_l_max^(C) <= psi(1-eta)/2: {len(inside)}/{len(have)} rows inside")
    for r in outside:
        print(
            f"    outside: psi = {r['psi_deg']:g}, eta = {r['eta']:g}, mu_l = {r['mu_wall']:g}, "
            f"mu_B = {r['mu_clamp']:.4g}: {r['dl_max']:.5f} not in [{r['range_lo']:.5f}, {r['range_hi']:.5f}]"
        )
    if errors:
        print(f"\n{len(errors)} case(s) failed to compute:")
        for r in errors:
            print(
                f"  psi = {r['psi_deg']:g}, eta = {r['eta']:g}, mu_l = {r['mu_wall']:g}, "
                f"mu_B = {r['mu_clamp']:.4g}: {r['kind']}: {r['message'][:200]}"
            )
    print(
        f"\n{len(cases)} cases in {t_sweep:.1f} s with {args.workers} worker(s) ({t_total:.1f} s in all); "
        f"wrote {stem}.{{png,csv,json}} and {args.out / 'fig9_11_sweep.jsonl'}"
    )
    if not (ok_a and ok_b):
        print(
            "FAILED: " + "; ".join(q for q, ok in (("(a)", ok_a), ("(b)", ok_b)) if not ok), file=sys.stderr
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
