"""Statements of Liu & Chen (2012), Section 4, beyond its printed numbers (those are in
:mod:`elastica_nlp.paper.values`): Figs 5 and 6 compared with each other, the account of Fig. 7 (the
stuck and rigid-body phases, the named transitions, Delta_l_A at i) and the remark on mu_B = 0.5.

Each function takes computed paths and returns rows of the paper-against-ours table. Lengths in
r_o, forces in EI/r_o^2, work in EI/r_o, time in input periods.
"""

from __future__ import annotations

import math

from ..drivers.analysis import event_letter, significant_events
from ..drivers.paths import Path
from .values import Row

__all__ = ["cycle_comparison_rows", "fig7_rows", "low_clamp_rows"]


def cycle_comparison_rows(cycles: dict[tuple, Path]) -> list[Row]:
    """Figs 5-6 compared with each other, as the paper does after Fig. 6.

    Parameters
    ----------
    cycles : dict
        The four load-unload cycles of Figs 5-6 (:func:`~elastica_nlp.drivers.paths.load_unload`), by
        ``(direction, mu_l)`` with direction "push" or "pull" and mu_l 0.0 or 0.5.

    Returns
    -------
    list of Row
        Larger |F_A| [EI/r_o^2] at the slip of B with wall friction (both directions),
        Delta_l_max^(C) against Delta_l_max^(T) [r_o] ("slightly different": they differ by more
        than the 1e-6 r_o far above the solver's round-off), hysteresis of the Fig. 6 cycles
        [EI/r_o], and the length of the rolling stretch a-b of Fig. 5 [r_o] (reported).
    """
    rows = []
    for direction, fig in (("push", "Fig. 5"), ("pull", "Fig. 6")):
        f0, f5 = (abs(cycles[(direction, mu)].meta["F_max"]) for mu in (0.0, 0.5))
        rows.append(
            Row(
                f"{fig}: |F_A| at which B slips, mu_l = 0.5 against 0",
                "'larger F_A is needed'",
                f"{f5:.4f} against {f0:.4f}",
                f"{f5 - f0:+.4f}",
                f5 > f0,
                "wall friction hinders the motion (Section 4.2)",
            )
        )
    for mu in (0.0, 0.5):
        c, t = abs(cycles[("push", mu)].meta["dl_max"]), abs(cycles[("pull", mu)].meta["dl_max"])
        rows.append(
            Row(
                f"Delta_l_max^(C) against Delta_l_max^(T), mu_l = {mu:g}",
                "'slightly different'",
                f"{c:.5f} against {t:.5f}",
                f"{c - t:+.5f}",
                abs(c - t) > 1e-6,
            )
        )
    w = cycles[("pull", 0.5)].input_work
    rows.append(
        Row(
            "Fig. 6 mu_l = 0.5: energy dissipated per cycle",
            "> 0 (hysteresis)",
            f"{w:.5f}",
            "n/a",
            w > 1e-6,
            "work of F_A over the closed cycle [EI/r_o]",
        )
    )
    w = cycles[("pull", 0.0)].input_work
    rows.append(
        Row(
            "Fig. 6 mu_l = 0: energy dissipated per cycle",
            "not stated",
            f"{w:.2e}",
            "n/a",
            None,
            "frictionless walls: the unloading retraces the loading",
        )
    )
    p = cycles[("push", 0.5)]
    ev = {event_letter(e, 0.5): e.result.values["dl"] for e in significant_events(p.events)[:3]}
    if "a" in ev and "b" in ev:
        rows.append(
            Row(
                "Fig. 5 mu_l = 0.5: rolling point contact a-b",
                "'very small' (an inset)",
                f"Delta_l {ev['a']:.5f} to {ev['b']:.5f}",
                f"{ev['b'] - ev['a']:.5f} long",
                None,
            )
        )
    return rows


def _boundary_name(t: float, times: list[tuple[float, str]]) -> str:
    """Name of a phase boundary at time t [periods]: O1, a reversal R_k, or the event there."""
    if t == 0.0:
        return "O1"
    k = (t - 0.25) / 0.5
    if abs(k - round(k)) < 1e-9:
        return f"R{round(k) + 1}"
    names = [n for tt, n in times if abs(tt - t) <= 1e-12]
    return names[-1] if names else f"t = {t:.4f}"


def fig7_rows(path: Path, summary: dict) -> list[Row]:
    """Section 4.3's account of Fig. 7: the ST/RB phases up to R2 and the transitions of the first period.

    Parameters
    ----------
    path : Path
        The Fig. 7 sinusoid (:func:`~elastica_nlp.drivers.paths.sinusoid`, amplitude 0.3 r_o, two periods).
    summary : dict
        Its summary from :func:`~elastica_nlp.paper.values.write_sinusoid_figure` (``phases`` and
        ``event_times`` in input periods).

    Returns
    -------
    list of Row
        The output end's stuck (ST) / rigid-body (RB) phases between O1 and R2 with the events at
        their boundaries; the paper's named transitions a, d, e, a, i, k, i found in this order
        among ours in the first period; Delta_l_A [r_o] at i, "not zero".
    """
    mu = path.friction.mu_wall
    index: dict[int, int] = {}
    for i, r in enumerate(path.results):
        index.setdefault(id(r), i)
    t_of = dict(zip((id(e) for e in path.events), summary["event_times"], strict=True))
    sig = significant_events(path.events)
    named = [(t_of[id(e)], event_letter(e, mu) or f"({e.kind})") for e in sig]
    phases = [ph for ph in summary["phases"] if ph["start"] < 0.75 - 1e-12]
    ours = ", ".join(
        f"{ph['phase']} {_boundary_name(ph['start'], named)}-{_boundary_name(min(ph['end'], 0.75), named)}"
        for ph in phases
    )
    paper = "ST O1-d, RB d-R1, ST R1-k, RB k-R2"
    rows = [Row.text("Fig. 7: output end stuck (ST) / rigid body (RB) up to R2", paper, ours)]
    first = [n for t, n in named if t <= 1.0]
    said = ["a", "d", "e", "a", "i", "k", "i"]  # named in Section 4.3, in this order, in the first period
    it = iter(first)
    sub = all(any(x == y for y in it) for x in said)
    rows.append(
        Row(
            "Fig. 7: transitions in the first period",
            "-".join(said) + " (named in the text)",
            "-".join(first),
            "contains the paper's" if sub else "differs",
            sub,
            "the paper shows 'only significant points'",
        )
    )
    at_i = next((e for e in sig if event_letter(e, mu) == "i"), None)
    if at_i is not None:
        x = at_i.result.values["dl_A"]
        at_a = next((e.result.values["dl_A"] for e in sig if event_letter(e, mu) == "a"), math.nan)
        rows.append(
            Row(
                "Fig. 7: Delta_l_A at i (first inner-wall contact)",
                "'not zero, although very small'",
                f"{x:.5f}",
                "n/a",
                abs(x) > 1e-6,
                f"checked: not zero; compare Delta_l_A = {at_a:.5f} at a",
            )
        )
    return rows


def low_clamp_rows(low: Path, low_summary: dict, paper_summary: dict) -> list[Row]:
    """Section 4.3: "if mu_B is reduced to 0.5, the same as mu_l, then there will not be any line
    contact on the walls ... the amplitude of the output end variation decreases slightly".

    Parameters
    ----------
    low : Path
        The Fig. 7 sinusoid with mu_B = 0.5.
    low_summary, paper_summary : dict
        The summaries (``output_top``, ``output_valley`` [r_o]) of that run and of Fig. 7's.

    Returns
    -------
    list of Row
        No line contact anywhere on the path (checked); the output amplitudes against Fig. 7's
        (reported only: ours grow, the lag decreases; the sentence read literally disagrees).
    """
    lines = [r for r in low.results if r.pattern.contact.value == "line"]
    ours = "none" if not lines else f"line contact at {len(lines)} equilibria"
    rows = [Row.text("Fig. 7 settings with mu_B = 0.5: line contact on the walls", "none", ours)]
    top, val = low_summary["output_top"], low_summary["output_valley"]
    t1, v1 = paper_summary["output_top"], paper_summary["output_valley"]
    rows.append(
        Row(
            "Fig. 7 settings with mu_B = 0.5: output amplitude, top / valley",
            "'decreases slightly'",
            f"{top:.4f} / {val:.4f}",
            f"{top - t1:+.4f} / {val - v1:+.4f}",
            None,
            f"against {t1:.4f} / {v1:.4f} with mu_B = 1: ours grows (B slips sooner, so the output "
            "follows the input for longer); the lag behind the input (0.3 minus it) is what decreases. "
            "Not checked: read literally, the sentence disagrees with ours",
        )
    )
    return rows
