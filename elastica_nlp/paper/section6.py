"""The statements of Liu & Chen (2012), Section 6, checked against computed Figs 9-11.

:func:`study_rows` turns a :class:`~elastica_nlp.paper.parameter_study.Study` into rows of the
paper-against-ours table: the threshold mu_B (●) against cot(psi/2) and its independence of eta and
mu_l, the same ● for every mu_l, the trends of Delta_l_max^(C) with mu_B, psi, eta and mu_l, point
contact between ● and ■ and line contact beyond, and the range psi(1-eta)/4 .. psi(1-eta)/2.
Lengths in r_o; friction coefficients and ratios dimensionless.
"""

from __future__ import annotations

import math

from .parameter_study import (
    RATIO_TOL,
    SYMBOL,
    Study,
    StudyFigure,
    curve_key,
    curve_of,
    param_text,
    study_curves,
)
from .values import Row

__all__ = ["study_rows", "GROW_TOL", "DOT_TOL"]

#: "Grows": each value exceeds the previous one by more than this [r_o] (round-off of Delta_l_max
#: is ~1e-10, the verification tolerance of an equilibrium).
GROW_TOL = 1e-9
#: Spread [r_o] allowed between the ● of the Fig. 11 curves ("all curves originated from the same
#: black dot"): each ● run lies at most the onset bracket (1e-7 by default) above the threshold and
#: Delta_l_max rises by ~0.02 per unit mu_B there, so mu_l enters at ~1e-9; 1e-6 is far below the
#: paper's printed resolution of 1e-3.
DOT_TOL = 1e-6


def _dl_or_zero(r: dict | None) -> float:
    """Delta_l_max of a case, 0 where B slips at once (the paper: "Delta_l_max^(C) is zero")."""
    return 0.0 if r is None or r["dl_max"] is None else float(r["dl_max"])


def _trend_row(study: Study, fig: StudyFigure, paper: str, strict: bool, note: str) -> Row:
    """Delta_l_max^(C) against the varied parameter at every grid mu_B where a curve has one."""
    vals = sorted(fig.values, reverse=fig.trend < 0)  # in the order in which it should grow
    by_mu: dict[float, list[dict]] = {}
    for v in vals:
        for r in study.curve_cases(fig, v):
            if r["status"] == "ok" and any(math.isclose(r["mu_clamp"], g) for g in study.grid):
                by_mu.setdefault(round(r["mu_clamp"], 12), []).append(r)
    pairs, bad = 0, []
    for mb, rs in sorted(by_mu.items()):
        ys = [_dl_or_zero(r) for r in rs]
        for a, b, ya, yb in zip(rs, rs[1:], ys, ys[1:], strict=False):
            if ya == 0.0 and yb == 0.0:
                continue
            pairs += 1
            ok = yb > ya + GROW_TOL if strict else yb >= ya - GROW_TOL
            if not ok:
                bad.append(
                    f"mu_B = {mb:.4g}: {param_text(fig.vary, a[fig.vary])} {ya:.5f} -> "
                    f"{param_text(fig.vary, b[fig.vary])} {yb:.5f}"
                )
    ours = f"{pairs - len(bad)} of {pairs} comparisons"
    full = note + ("; violated at " + "; ".join(bad) if bad else "")
    q = f"{fig.name.replace('fig', 'Fig. ')}: Delta_l_max^(C) against {SYMBOL[fig.vary]}, same mu_B"
    return Row(q, paper, ours, "agrees" if not bad and pairs else "differs", bool(pairs) and not bad, full)


def _onset_rows(study: Study, fig: StudyFigure) -> list[Row]:
    """The ● of a figure: located threshold mu_B against cot(psi/2) on every curve; on Figs 10 and
    11 the same on every curve (the paper's statement), and on Fig. 11 at the same Delta_l."""
    name = fig.name.replace("fig", "Fig. ")
    ons = [study.onset(fig, v) for v in fig.values]
    found = [on for on in ons if on["found"]]
    diffs = [on["threshold"] - on["cot_psi_2"] for on in found]
    tol = max(0.5 * on["tol"] for on in ons) + RATIO_TOL
    ok = len(found) == len(ons) and all(abs(d) <= tol for d in diffs)
    worst = max(diffs, key=abs) if diffs else math.nan
    ours = ", ".join(f"{on['threshold']:.7f}" if on["found"] else "not found" for on in ons)
    note = (
        f"{SYMBOL[fig.vary]} = {', '.join(f'{v:g}' for v in fig.values)}; bisection of B's slip decision "
        f"to a bracket of {max(on['tol'] for on in ons):g}, against the free rod's |P_B|/|Q_B| = cot(psi/2), "
        "which the paper does not print (brackets: the markers table)"
    )
    if fig.vary == "psi_deg":
        cots = ", ".join(f"{on['cot_psi_2']:.7f}" for on in ons)
        return [
            Row(
                f"{name}: threshold mu_B (●) = cot(psi/2)",
                f"not printed; cot(psi/2) = {cots}",
                ours,
                f"largest {worst:+.1e}",
                ok,
                note,
            )
        ]
    ths = [on["threshold"] for on in found]
    spread = max(ths) - min(ths) if len(found) == len(ons) else math.inf
    what = "eta" if fig.vary == "eta" else "mu_l"
    paper = (
        "'the mu_B of all the black dots are the same'"
        if fig.vary == "eta"
        else "'all curves ... originated from the same black dot'"
    )
    rows = [
        Row(
            f"{name}: threshold mu_B (●) independent of {what}, = cot(psi/2)",
            paper,
            ours,
            f"spread {spread:.1e}, largest {worst:+.1e}",
            ok and spread <= 2 * tol,
            note + f"; cot(psi/2) = {ons[0]['cot_psi_2']:.7f}",
        ),
    ]
    if fig.vary == "mu_wall":
        dls = [on["dl_max"] for on in found if on["dl_max"] is not None]
        spread = max(dls) - min(dls) if len(dls) == len(ons) else math.inf
        rows.append(
            Row(
                f"{name}: Delta_l_max^(C) at ● independent of mu_l",
                "same black dot",
                ", ".join(f"{x:.5f}" for x in dls),
                f"spread {spread:.1e}",
                spread <= DOT_TOL,
                f"Delta_l_max^(C) just above the threshold, where the rod first touches the outer wall; "
                f"allowed {DOT_TOL:g} r_o (the paper: 'the Delta_l_max^(C) is independent of mu_l as well')",
            )
        )
    return rows


def _contact_row(study: Study) -> Row:
    """Point contact between ● and ■, line contact beyond ■, on every curve."""
    good, total, bad = 0, 0, []
    for fig in study.figures:
        for v in fig.values:
            total += 1
            on, ln = study.onset(fig, v), study.line(fig, v)
            sq = ln["mu_clamp"] if ln["found"] else math.inf
            wrong = [
                r["mu_clamp"]
                for r in study.curve_cases(fig, v)
                if r["status"] == "ok"
                and r["dl_max"] is not None
                and r["contact"] != ("point" if r["mu_clamp"] < sq else "line")
            ]
            ok = on["found"] and not wrong and ln["confirmed"] is not False and ln.get("ratio_monotone", True)
            good += ok
            if not ok:
                bad.append(f"{fig.name} {param_text(fig.vary, v)}" + (f" (mu_B {wrong})" if wrong else ""))
    return Row(
        "Figs 9-11: point contact at protrusion between ● and ■, line contact beyond ■",
        "as the captions",
        f"{good} of {total} curves",
        "agrees" if not bad else "differs",
        not bad,
        "■ at the clamp ratio of the point -> line transition, confirmed at mu_B -/+ delta"
        + ("; not on " + ", ".join(bad) if bad else ""),
    )


def _range_row(study: Study) -> Row:
    inside, total, out = 0, 0, []
    for c in study_curves(study.figures):
        psi = math.radians(c["psi_deg"])
        lo, hi = psi * (1 - c["eta"]) / 4, psi * (1 - c["eta"]) / 2
        fig = next(
            f for f in study.figures if any(curve_key(curve_of(f, v)) == curve_key(c) for v in f.values)
        )
        v = c[fig.vary]
        for p in study.points(fig, v):
            total += 1
            if lo <= p["dl_max"] <= hi:
                inside += 1
            else:
                out.append(
                    f"psi = {c['psi_deg']:g}, eta = {c['eta']:g}, mu_l = {c['mu_wall']:g}, "
                    f"mu_B = {p['mu_clamp']:.4g}: {p['dl_max']:.4f} not in [{lo:.4f}, {hi:.4f}]"
                )
    return Row(
        "Figs 9-11: Delta_l_max^(C) within [psi(1-eta)/4, psi(1-eta)/2]",
        "'in general'",
        f"{inside} of {total} values",
        "inside" if not out else "outside",
        not out and total > 0,
        f"every Delta_l_max^(C) of every curve up to mu_B = {study.mu_max:g}"
        + ("; " + "; ".join(out) if out else ""),
    )


def _mu_trend_row(study: Study) -> Row:
    pairs, bad = 0, []
    for fig in study.figures:
        for v in fig.values:
            pts = study.points(fig, v)
            for a, b in zip(pts, pts[1:], strict=False):
                if b["mu_clamp"] - a["mu_clamp"] <= 0:
                    continue
                pairs += 1
                if not b["dl_max"] > a["dl_max"] + GROW_TOL:
                    where = f"{fig.name} {param_text(fig.vary, v)}"
                    bad.append(f"{where} mu_B {a['mu_clamp']:.4g} -> {b['mu_clamp']:.4g}")
    return Row(
        "Section 6: Delta_l_max^(C) grows with mu_B (every curve)",
        "'larger when mu_B is greater'",
        f"{pairs - len(bad)} of {pairs} steps",
        "agrees" if not bad else "differs",
        not bad and pairs > 0,
        "consecutive values on each curve, ● and ■ included" + ("; not at " + "; ".join(bad) if bad else ""),
    )


def _vertical_row(study: Study, fig: StudyFigure) -> Row:
    spans = []
    for v in sorted(fig.values):
        ys = [p["dl_max"] for p in study.points(fig, v)]
        spans.append((v, max(ys) - min(ys) if ys else math.nan))
    ok = all(b[1] < a[1] for a, b in zip(spans, spans[1:], strict=False)) and all(
        math.isfinite(s) for _, s in spans
    )
    return Row(
        "Fig. 10: range of Delta_l_max^(C) over mu_B shrinks as eta -> 1",
        "'close to a vertical straight line'",
        ", ".join(f"eta {v:g}: {s:.4f}" for v, s in spans),
        "agrees" if ok else "differs",
        ok,
        f"max - min of Delta_l_max^(C) from ● to mu_B = {study.mu_max:g}",
    )


def study_rows(study: Study) -> list[Row]:
    """The table rows of Section 6 (Figs 9-11) from a computed :class:`Study`."""
    figs = {f.name: f for f in study.figures}
    rows: list[Row] = []
    errors = [r for r in study.cases.values() if r["status"] != "ok"]
    rows.append(
        Row(
            "Figs 9-11: maximal insertions computed",
            "-",
            f"{len(study.cases) - len(errors)} of {len(study.cases)}",
            "n/a",
            not errors,
            "; ".join(
                f"{param_text('psi_deg', r['psi_deg'])}, eta = {r['eta']:g}, mu_l = {r['mu_wall']:g}, "
                f"mu_B = {r['mu_clamp']:.4g}: {r['kind']}"
                for r in errors
            ),
        )
    )
    if "fig9" in figs:
        rows += _onset_rows(study, figs["fig9"])
        rows.append(_trend_row(study, figs["fig9"], "'increases as the span angle increases'", True, ""))
    if "fig10" in figs:
        rows += _onset_rows(study, figs["fig10"])
        rows.append(_trend_row(study, figs["fig10"], "'for a wider gap (smaller eta) ... larger'", True, ""))
        rows.append(_vertical_row(study, figs["fig10"]))
    if "fig11" in figs:
        rows += _onset_rows(study, figs["fig11"])
        rows.append(
            _trend_row(
                study,
                figs["fig11"],
                "'for larger mu_l ... larger'",
                False,
                "checked as 'never smaller': where B slips while the contact still rolls, the "
                "friction force is below mu_l R_C and mu_l does not enter",
            )
        )
    rows.append(_mu_trend_row(study))
    rows.append(_contact_row(study))
    rows.append(_range_row(study))
    return rows
