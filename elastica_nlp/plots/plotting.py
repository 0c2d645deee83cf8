"""Figures of load-unload cycles (Liu & Chen 2012, Figs 5-6) and sinusoidal histories (Fig. 7).

Built on :class:`matplotlib.figure.Figure` with the Agg canvas, without pyplot: no global
state, no display needed, safe in scripts, tests and threads. Axes are labelled with the
dimensionless quantities and their scales (lengths / r_o, forces / (EI/r_o^2)); transition
points carry the paper's letters (a, b, c, ...) where the paper names them.
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Sequence
from pathlib import Path as FsPath

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .._validate import check_file_path, check_instance, check_positive
from ..drivers.analysis import LETTER_KEY, event_letter, output_phases, significant_events, sinusoid_times
from ..drivers.paths import Path
from ..files.io import atomic_write_bytes
from ..stepping.events import EventKind

__all__ = ["plot_cycle", "plot_sinusoid", "plot_rod", "save_png", "LETTER_KEY"]

_DL = r"$\Delta l$ [$r_o$]"
_FA = r"$F_A$ [$EI/r_o^2$]"
_COLOURS = ["tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown"]


def _params(p: Path, with_mu_wall: bool = True) -> str:
    ch = p.channel
    paper = ch.paper_fields
    if paper:
        s = rf"$\psi$ = {paper['psi_deg']:g}°, $\eta$ = {paper['eta']:g}"
    else:
        s = ch.label
    s += rf", $\mu_B$ = {p.friction.mu_clamp:g}"
    return s + (rf", $\mu_l$ = {p.friction.mu_wall:g}" if with_mu_wall else "")


def _side_label(r) -> str:
    """``r.label`` with its wall named as the channel names it (:meth:`Channel.wall_name`: "left" or
    "right" on a general channel, "outer" or "inner" on the circle and the ellipse)."""
    w = r.pattern.wall
    return r.label if w is None else r.label.replace(f"{w.value} wall", f"{r.channel.wall_name(w)} wall")


def save_png(fig: Figure, out_png: str | os.PathLike) -> FsPath:
    """Render ``fig`` with Agg and write it atomically (a reader never sees half a PNG), with
    the same permissions as every other result file (:func:`elastica_nlp.files.io.atomic_write_bytes`)."""
    out_png = check_file_path("out_png", out_png)
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, dpi=130, format="png")
    return atomic_write_bytes(out_png, buf.getvalue())


def _label_points(ax, pts: Sequence[tuple], *, colour: str = "black", px: float = 14.0) -> None:
    """Annotate points (x, y, label[, colour]); points closer than ``px`` pixels share one label
    (drawn black if the points come from curves of different colours)."""
    trans = ax.transData
    groups: list[list] = []  # [x_disp, y_disp, x, y, [labels], {colours}]
    for x, y, text, *c in pts:
        if not (math.isfinite(x) and math.isfinite(y)):
            continue
        col = c[0] if c else colour
        xd, yd = trans.transform((x, y))
        for g in groups:
            if math.hypot(g[0] - xd, g[1] - yd) < px:
                if text not in g[4]:
                    g[4].append(text)
                g[5].add(col)
                break
        else:
            groups.append([xd, yd, x, y, [text], {col}])
    for _, _, x, y, texts, cols in groups:
        ax.annotate(
            ",".join(texts),
            (x, y),
            xytext=(6, 5),
            textcoords="offset points",
            fontsize=10,
            fontweight="bold",
            color=cols.pop() if len(cols) == 1 else "black",
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.75},
        )


def _event_points(p: Path, xkey: str, ykey: str) -> list[tuple[float, float, str, bool]]:
    """(x, y, label, lettered) of the path's significant events."""
    out = []
    for e in significant_events(p.events):
        letter = event_letter(e, p.friction.mu_wall)
        v = e.result.values
        out.append((v[xkey], v[ykey], letter or e.kind, letter is not None))
    return out


def plot_cycle(
    paths: Path | Sequence[Path],
    out_png: str | os.PathLike,
    *,
    title: str | None = None,
    labels: Sequence[str] | None = None,
) -> FsPath:
    """F_A against Delta_l for load-unload cycles, like Figs 5 (push) and 6 (pull).

    Parameters
    ----------
    paths : Path or sequence of Path
        Results of :func:`elastica_nlp.load_unload`; frictionless walls are drawn dashed and
        their transitions with crosses, walls with friction solid with dots (as in the paper).
    out_png : path-like
        PNG file to write.
    title : str, optional
        Defaults to the figure number, direction and parameters.
    labels : sequence of str, optional
        Legend entry of each path (default: its wall friction mu_l).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    if isinstance(paths, Path):
        paths = [paths]
    elif isinstance(paths, (list, tuple)):
        paths = list(paths)
    else:
        check_instance("paths", paths, (Path, list, tuple), "results of load_unload")
    if not paths:
        raise ValueError("plot_cycle needs at least one path, got none")
    for i, p in enumerate(paths):
        check_instance(f"paths[{i}]", p, Path, "a result of load_unload")
    check_file_path("out_png", out_png)
    fig = Figure(figsize=(9.0, 6.5), layout="constrained")
    ax = fig.add_subplot()
    pull = all(p.meta.get("direction") == "pull" for p in paths)
    ev_x: list[float] = []
    ev_y: list[float] = []
    for k, p in enumerate(paths):
        c = _COLOURS[k % len(_COLOURS)]
        dl, F = p.column("dl"), p.column("F_A")
        mu = p.friction.mu_wall
        ls = "--" if mu == 0 else "-"
        dl_max = p.meta.get("dl_max")
        lab = labels[k] if labels is not None else rf"$\mu_l$ = {mu:g}"
        if dl_max is not None and abs(p.meta.get("F_max", 0.0)) > 1e-6:
            sup = "T" if p.meta.get("direction") == "pull" else "C"
            lab += rf": $\Delta l_{{max}}^{{({sup})}}$ = {abs(dl_max):.4f}"
        ax.plot(dl, F, ls, color=c, lw=1.8, label=lab)
        pts = _event_points(p, "dl", "F_A")
        if pts:
            xs, ys = [q[0] for q in pts], [q[1] for q in pts]
            ax.plot(xs, ys, "x" if mu == 0 else "o", color=c, ms=8 if mu == 0 else 6, mew=2, ls="none")
            ev_x += xs
            ev_y += ys
    # Zoom on the contact range (the free part from the origin is shown in the inset), as the paper
    # does in Fig. 6 ("the curve starts from the origin, outside the range of Fig. 6").
    allx = np.concatenate([p.column("dl") for p in paths])
    ally = np.concatenate([p.column("F_A") for p in paths])
    if ev_x:
        lo, hi = min(ev_x), max(ev_x)
        pad = 0.12 * max(hi - lo, 1e-3)
        ax.set_xlim(lo - pad, hi + pad)
        ylo, yhi = float(np.min(ally)), float(np.max(ally))
        ypad = 0.06 * max(yhi - ylo, 1e-3)
        ax.set_ylim(ylo - ypad, yhi + ypad)
    _label_points(
        ax,
        [
            (x, y, t, _COLOURS[k % len(_COLOURS)])
            for k, p in enumerate(paths)
            for x, y, t, _ in _event_points(p, "dl", "F_A")
        ],
    )
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel(_DL + r"   ($\Delta l = \Delta l_A - \Delta l_B$)", fontsize=11)
    ax.set_ylabel(_FA + ("   (< 0: tension)" if pull else "   (> 0: compression)"), fontsize=11)
    ax.grid(alpha=0.3)
    # The curve runs from lower left to upper right (push) or upper right to lower left (pull):
    # legend and letter key go in the empty corner, the inset in the other empty part.
    leg = ax.legend(loc="lower right" if pull else "upper left", fontsize=10, title="wall friction")
    letters = sorted({t for p in paths for _, _, t, ok in _event_points(p, "dl", "F_A") if ok})
    key = "\n".join(f"{x}: {LETTER_KEY[x]}" for x in letters if x in LETTER_KEY)
    if key:
        ax.text(
            0.99 if pull else 0.01,
            0.22 if pull else 0.80,
            key,
            transform=ax.transAxes,
            ha="right" if pull else "left",
            va="bottom" if pull else "top",
            multialignment="left",
            fontsize=8.5,
            family="monospace",
            bbox={"boxstyle": "round", "fc": "white", "ec": "0.7", "alpha": 0.9},
        )
    leg.set_zorder(5)
    # inset: the whole cycle from the unloaded arc
    ins = ax.inset_axes((0.40, 0.07, 0.25, 0.30) if pull else (0.66, 0.08, 0.31, 0.30))
    for k, p in enumerate(paths):
        ls = "--" if p.friction.mu_wall == 0 else "-"
        ins.plot(p.column("dl"), p.column("F_A"), ls, color=_COLOURS[k % len(_COLOURS)], lw=1.2)
    ins.set_xlim(min(0.0, float(np.min(allx))) - 0.01, max(0.0, float(np.max(allx))) + 0.01)
    ins.set_title("whole cycle", fontsize=8)
    ins.tick_params(labelsize=7)
    ins.grid(alpha=0.3)
    fig_no = "6" if pull else "5"
    what = "tensile" if pull else "compressive"
    ax.set_title(
        title or f"Load-unload cycle, {what} input force (cf. Fig. {fig_no}): {_params(paths[0], False)}",
        fontsize=11,
    )
    return save_png(fig, out_png)


def plot_sinusoid(
    path: Path, out_png: str | os.PathLike, *, amplitude: float | None = None, title: str | None = None
) -> FsPath:
    """Fig. 7: (a) Delta_l_A (solid) and Delta_l_B (dashed) against t, stuck (ST) and rigid-body
    (RB) phases of the output end shaded; (b) F_A against t.

    Parameters
    ----------
    path : Path
        Result of :func:`elastica_nlp.sinusoid`.
    out_png : path-like
        PNG file to write.
    amplitude : float, optional
        Input amplitude [r_o]; defaults to ``path.meta["amplitude"]``.
    title : str, optional
        Defaults to the parameters and the output amplitudes.
    """
    check_instance("path", path, Path, "a result of sinusoid")
    check_file_path("out_png", out_png)
    amplitude = path.meta.get("amplitude") if amplitude is None else amplitude
    if amplitude is None:
        raise ValueError("plot_sinusoid needs the input amplitude [r_o]: pass amplitude=...")
    amplitude = check_positive("amplitude", amplitude, "r_o")
    t = sinusoid_times(path, amplitude)
    uA, uB, F = path.column("dl_A"), path.column("dl_B"), path.column("F_A")
    phases = output_phases(path, t)
    fig = Figure(figsize=(10.5, 8.0), layout="constrained")
    ax, bx = fig.subplots(2, 1, sharex=True, height_ratios=[1.25, 1.0])
    for a in (ax, bx):
        for ph in phases:
            if ph["phase"] == "RB":
                a.axvspan(ph["start"], ph["end"], color="tab:orange", alpha=0.15, lw=0)
        a.grid(alpha=0.3)
        a.axhline(0.0, color="0.6", lw=0.8)
    ax.plot(t, uA, "-", color="tab:blue", lw=1.8, label=r"input $\Delta l_A$")
    ax.plot(t, uB, "--", color="tab:red", lw=1.8, label=r"output $\Delta l_B$")
    bx.plot(t, F, "-", color="tab:green", lw=1.8, label=r"$F_A$")
    tmax = float(t[-1]) if len(t) else 1.0
    ax.set_xlim(0.0, tmax)
    ax.set_ylim(-1.28 * amplitude, 1.38 * amplitude)
    fpad = 0.12 * max(float(np.ptp(F)), 1e-3)
    bx.set_ylim(float(np.min(F)) - fpad, float(np.max(F)) + fpad)
    # ST / RB annotations at the top of (a)
    for ph in phases:
        width = ph["end"] - ph["start"]
        if width > 0.02 * tmax:
            ax.text(
                0.5 * (ph["start"] + ph["end"]),
                1.27 * amplitude,
                ph["phase"],
                ha="center",
                va="center",
                fontsize=9,
                color="tab:orange" if ph["phase"] == "RB" else "0.35",
                fontweight="bold",
            )
    # events: dots on both curves, letters at the input curve
    index = {id(r): i for i, r in enumerate(path.results)}
    pts_a, pts_b = [], []
    for e in significant_events(path.events):
        if e.key.kind is EventKind.SLIDE_TO_ROLL and math.isclose(abs(e.input), amplitude):
            continue  # at a reversal R
        i = index[id(e.result)]
        name = event_letter(e, path.friction.mu_wall) or e.kind
        pts_a.append((t[i], uA[i], name))
        pts_b.append((t[i], F[i], name))
        ax.plot([t[i], t[i]], [uA[i], uB[i]], "o", color="black", ms=4)
        bx.plot(t[i], F[i], "o", color="black", ms=4)
    _label_points(ax, pts_a)
    _label_points(bx, pts_b)
    # reversals R1, R2, ... and the zero crossings O1, O2, ... of the input
    k = 0
    for i, x in enumerate(uA):
        if math.isclose(abs(x), amplitude) and (i == 0 or not math.isclose(uA[i - 1], x)):
            k += 1
            ax.annotate(
                f"R$_{k}$",
                (t[i], x),
                xytext=(0, 7 if x > 0 else -14),
                textcoords="offset points",
                ha="center",
                fontsize=10,
                color="tab:blue",
            )
    ax.set_ylabel(r"$\Delta l_A$, $\Delta l_B$ [$r_o$]", fontsize=11)
    bx.set_ylabel(_FA, fontsize=11)
    bx.set_xlabel("t [input periods]   (input $\\Delta l_A = a\\,\\sin 2\\pi t$)", fontsize=11)
    ax.legend(
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        fontsize=10,
        title="shaded: RB\n(B moves with A)\nelse ST (B stuck)",
        title_fontsize=9,
    )
    bx.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=10)
    top, valley = float(np.max(uB)), float(-np.min(uB))
    ax.set_title(
        "(a) input and output end motion   " + f"output amplitude: top {top:.4f}, valley {valley:.4f}",
        fontsize=11,
        loc="left",
    )
    bx.set_title("(b) input end force", fontsize=11, loc="left")
    fig.suptitle(
        title or f"Sinusoidal input (cf. Fig. 7): a = {amplitude:g} $r_o$, {_params(path)}", fontsize=12
    )
    return save_png(fig, out_png)


# -- the rod in its channel ------------------------------------------------------------------------
def plot_rod(
    results,
    out_png: str | os.PathLike,
    *,
    title: str | None = None,
    labels: Sequence[str] | None = None,
    forces: bool = True,
) -> FsPath:
    """The walls, the clamps and the rod at one or several equilibria, with the contacts marked and
    the wall's contact forces drawn as arrows.

    Parameters
    ----------
    results : StepResult or sequence of StepResult
        Equilibria of one channel (e.g. ``path.results[k]`` or ``[e.result for e in path.events]``).
    out_png : path-like
        PNG file to write.
    title : str, optional
        Defaults to the channel and, for one equilibrium, its input and pattern.
    labels : sequence of str, optional
        Legend entry of each rod (default: input value and pattern).
    forces : bool
        Draw the wall's forces on the rod: concentrated forces at C (and D) and the distributed
        normal load q along a line contact (arrows scaled to the largest, the scale in the legend).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from ..channels import Wall
    from ..mechanics.equilibrium import StepResult

    rs = [results] if isinstance(results, StepResult) else list(results)
    if not rs or not all(isinstance(r, StepResult) for r in rs):
        raise TypeError("plot_rod needs a StepResult or a non-empty sequence of them")
    ch = rs[0].channel
    fig = Figure(figsize=(9.0, 6.5 + (0.25 * len(rs) if len(rs) > 2 else 0.0)), layout="constrained")
    ax = fig.add_subplot()
    for w, col in ((Wall.OUTER, "0.25"), (Wall.INNER, "0.45")):
        g = ch.wall(w).sample(ch.p, 801)
        ax.plot(g.x, g.y, "-", color=col, lw=2.2, label=f"{ch.wall_name(w)} wall")
    ref = ch.reference_shape(np.linspace(0.0, ch.s_b0, 201))
    ax.plot(ref[1], ref[2], ":", color="0.55", lw=1.2, label="reference rod")
    for name, c in (("A", ch.clamp_a), ("B", ch.clamp_b)):
        ax.plot(c.x, c.y, "s", color="black", ms=7)
        ax.annotate(name, (c.x, c.y), xytext=(-14 if name == "A" else 6, -14), textcoords="offset points",
                    fontsize=11, fontweight="bold")  # fmt: skip
    span = float(np.ptp(np.concatenate([ref[1], ref[2]])))
    arrows = []  # (x, y, fx, fy, colour)
    for k, r in enumerate(rs):
        colour = _COLOURS[k % len(_COLOURS)]
        sh = r.shape
        lab = labels[k] if labels is not None else f"input {r.value:+.4g}: {_side_label(r)}"
        ax.plot(sh.x, sh.y, "-", color=colour, lw=1.8, label=lab)
        v = r.values
        if r.pattern.wall is None:
            continue
        sw = r.pattern.wall.eps
        sC = v["s_C"]
        zC = sh(np.array([sC]))[:, 0]
        ax.plot(zC[1], zC[2], "o", color=colour, ms=7, mec="black")
        ax.annotate("C", (zC[1], zC[2]), xytext=(5, 5), textcoords="offset points", fontsize=10, color=colour)
        nu = lambda th: np.array([math.sin(th), -math.cos(th)])  # noqa: E731
        tt = lambda th: np.array([math.cos(th), math.sin(th)])  # noqa: E731
        if r.pattern.contact.value == "point":
            f = sw * v["R_C"] * nu(zC[0]) - v["T_C"] * tt(zC[0])
            arrows.append((zC[1], zC[2], f[0], f[1], colour))
        else:
            sD = v["s_D"]
            seg = np.linspace(sC, sD, 60)
            zz = sh(seg)
            ax.plot(zz[1], zz[2], "-", color=colour, lw=5, alpha=0.45, solid_capstyle="round")
            zD = sh(np.array([sD]))[:, 0]
            ax.plot(zD[1], zD[2], "o", color=colour, ms=7, mec="black")
            ax.annotate(
                "D", (zD[1], zD[2]), xytext=(5, 5), textcoords="offset points", fontsize=10, color=colour
            )
            for z, R, T in ((zC, v["R_C"], v["T_C"]), (zD, v["R_D"], v["T_D"])):
                f = sw * R * nu(z[0]) - T * tt(z[0])
                arrows.append((z[1], z[2], f[0], f[1], colour))
            load = r.verification.line_load
            if load is not None and len(load[0]) > 2:
                idx = np.linspace(0, len(load[0]) - 1, min(12, len(load[0]))).astype(int)
                st = sh(load[0][idx])
                mu = v["mu"]
                for j, i in enumerate(idx):
                    q = load[1][i]
                    th = st[0, j]
                    # distributed load per unit length (normal q and friction mu q)
                    f = q * (sw * nu(th) - mu * tt(th))
                    arrows.append((st[1, j], st[2, j], f[0], f[1], colour + "|q"))
    if forces and arrows:
        # concentrated forces and distributed loads on their own scales (different units)
        for kind, length, lw, what, unit in (
            ("point", 0.18, 1.6, "concentrated wall force", "EI/L^2"),
            ("q", 0.07, 0.9, "distributed wall load", "EI/L^3"),
        ):
            sel = [a for a in arrows if a[4].endswith("|q") == (kind == "q")]
            if not sel:
                continue
            big = max(math.hypot(a[2], a[3]) for a in sel) or 1.0
            scale = length * span / big
            for x, y, fx, fy, colour in sel:
                ax.annotate("", (x + scale * fx, y + scale * fy), (x, y),
                            arrowprops={"arrowstyle": "-|>", "color": colour.split("|")[0], "lw": lw,
                                        "shrinkA": 0, "shrinkB": 0})  # fmt: skip
            ax.plot([], [], " ", label=f"arrows: {what}, longest {big:.3g} {unit}")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [L]", fontsize=11)
    ax.set_ylabel("y [L]", fontsize=11)
    ax.text(0.01, 0.99, "L: the channel's length unit (r_o on the paper's circle); forces in EI/L^2",
            transform=ax.transAxes, va="top", fontsize=8, color="0.35")  # fmt: skip
    ax.grid(alpha=0.3)
    if len(rs) > 2:  # many rods: the legend below the axes, where it covers nothing
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), fontsize=8.5, ncol=2)
    else:
        ax.legend(loc="lower center", fontsize=8.5)
    if title is None:
        title = ch.label if len(rs) > 1 else f"{ch.label}\ninput {rs[0].value:+.5g}: {_side_label(rs[0])}"
    ax.set_title(title, fontsize=10.5)
    return save_png(fig, out_png)
