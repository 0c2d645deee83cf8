"""Section 6 of Liu & Chen (2012): the maximal insertion Delta_l_max^(C) against the clamp friction
mu_B (Figs 9-11), and the location of the paper's markers ● and ■ on its curves.

Each figure has curves of Delta_l_max^(C) (push) against mu_B for several values of one parameter:
Fig. 9 the span angle psi (eta = 0.8, mu_l = 0.5), Fig. 10 the gap ratio eta (psi = 150 deg,
mu_l = 0.5), Fig. 11 the wall friction mu_l (psi = 150 deg, eta = 0.8). The paper marks two points
on every curve: "For a point between symbols ● and ■, the elastica is in point contact with the
outer wall when protrusion occurs. For a point beyond symbol ■, the elastica is in line contact".

- ● is where protrusion starts: below a threshold mu_B, B slips at once (Delta_l_max "does not
  exist", the paper also calls it zero). It is located by bisection on mu_B of the driver's own
  decision at the first force step (:func:`locate_onset`), and compared with cot(psi/2), the ratio
  |P_B|/|Q_B| of the free rod (docs/model.md, "Clamp B friction").
- ■ is where the contact at protrusion turns from point to line. With B stuck, mu_B enters the
  loading path only through the slip test, so runs at any two mu_B follow the same path until the
  smaller one slips: B slips at the point -> line transition itself when mu_B equals the clamp
  ratio |P_B|/|Q_B| there. :func:`locate_line_onset` reads that ratio off the located transition of
  one run at the largest mu_B and confirms it with two independent runs just below and above.

All lengths are in r_o, forces in EI/r_o^2; friction coefficients and ratios are dimensionless.
The functions that compute (:func:`insertion_case`, :func:`locate_onset`,
:func:`locate_line_onset`) take and return plain values, so they run in worker processes; a
:class:`Study` gathers their results. The statements of Section 6 are checked against it in
:mod:`elastica_nlp.paper.section6`, and :mod:`elastica_nlp.paper.study_figures` draws and writes the figures.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..drivers.paths import MaxInsertion, max_insertion
from ..model.inputs import CircularChannel, Discretisation, Friction, Wall
from ..stepping.events import EventKey, EventKind
from ..stepping.loading import clamp_ratio
from ..stepping.stepper import StepperError

__all__ = [
    "StudyFigure",
    "FIGURES",
    "TEXT_CASES",
    "curve_of",
    "study_curves",
    "mu_grid",
    "study_cases",
    "text_case",
    "case_row",
    "insertion_case",
    "locate_onset",
    "locate_line_onset",
    "Study",
    "curve_key",
    "case_key",
    "param_text",
    "param_tex",
    "SYMBOL",
    "RATIO_TOL",
]


@dataclass(frozen=True)
class StudyFigure:
    """One of Figs 9-11: the parameter that varies between its curves, its values, the fixed ones.

    ``trend`` is +1 where the paper says Delta_l_max^(C) grows with the varied parameter, -1 where
    it shrinks (Fig. 10: "for a wider gap (smaller eta), Delta_l_max^(C) is larger").
    """

    name: str
    stem: str
    vary: str
    values: tuple[float, ...]
    fixed: dict = field(hash=False)
    what: str
    trend: int


FIGURES: tuple[StudyFigure, ...] = (
    StudyFigure(
        "fig9",
        "fig9_span_angle",
        "psi_deg",
        (120.0, 135.0, 150.0, 165.0),
        {"eta": 0.8, "mu_wall": 0.5},
        "span angle",
        +1,
    ),
    StudyFigure(
        "fig10",
        "fig10_gap_ratio",
        "eta",
        (0.7, 0.8, 0.9),
        {"psi_deg": 150.0, "mu_wall": 0.5},
        "gap ratio",
        -1,
    ),
    StudyFigure(
        "fig11",
        "fig11_wall_friction",
        "mu_wall",
        (0.0, 0.25, 0.5, 0.75),
        {"psi_deg": 150.0, "eta": 0.8},
        "wall friction",
        +1,
    ),
)

#: The two cases quoted in the text of Section 6 (on the Fig. 9 curves): (psi_deg, mu_B).
TEXT_CASES = ((165.0, 0.3), (120.0, 0.3))

#: Slack [-] on ratios |P_B|/|Q_B|: the solver reproduces the free rod's ratio cot(psi/2) to ~1e-10
#: (docs/model.md, "Clamp B friction"), so a ratio that falls by less than this has not decreased.
RATIO_TOL = 1e-9

SYMBOL = {"psi_deg": "psi", "eta": "eta", "mu_wall": "mu_l"}
_TEX = {"psi_deg": r"$\psi$", "eta": r"$\eta$", "mu_wall": r"$\mu_l$"}
_UNIT = {"psi_deg": " deg", "eta": "", "mu_wall": ""}


def param_text(name: str, value: float) -> str:
    """``"psi = 150 deg"``, ``"eta = 0.8"``, ``"mu_l = 0.5"``: a curve parameter in plain text."""
    return f"{SYMBOL[name]} = {value:g}{_UNIT[name]}"


def param_tex(name: str, value: float) -> str:
    """The same in matplotlib's mathtext, for legends and titles."""
    return f"{_TEX[name]} = {value:g}" + ("°" if name == "psi_deg" else "")


def curve_of(fig: StudyFigure, value: float) -> dict:
    """The channel and wall friction of one curve: ``{"psi_deg", "eta", "mu_wall"}``."""
    return {**fig.fixed, fig.vary: float(value)}


def curve_key(c: dict) -> tuple:
    """(psi_deg, eta, mu_wall) of a curve or case, rounded to 12 digits: the key of a curve."""
    return tuple(round(float(c[k]), 12) for k in ("psi_deg", "eta", "mu_wall"))


def case_key(c: dict) -> tuple:
    """:func:`curve_key` and mu_clamp: the key of a case."""
    return (*curve_key(c), round(float(c["mu_clamp"]), 12))


def study_curves(figures: Iterable[StudyFigure] = FIGURES) -> list[dict]:
    """The distinct curves of ``figures`` (psi = 150 deg, eta = 0.8, mu_l = 0.5 is on all three)."""
    out: dict[tuple, dict] = {}
    for fig in figures:
        for v in fig.values:
            c = curve_of(fig, v)
            out.setdefault(curve_key(c), c)
    return list(out.values())


def mu_grid(points: int, mu_max: float) -> list[float]:
    """``points`` values of mu_B [-] evenly from 0 to ``mu_max`` (both included)."""
    return [float(x) for x in np.linspace(0.0, mu_max, points)]


def text_case(psi_deg: float, mu_clamp: float) -> dict:
    """A case quoted in Section 6 (on the Fig. 9 curves: eta = 0.8, mu_l = 0.5)."""
    return {"psi_deg": float(psi_deg), **FIGURES[0].fixed, "mu_clamp": float(mu_clamp)}


def study_cases(figures: Iterable[StudyFigure], grid: Sequence[float], *, text: bool = True) -> list[dict]:
    """Distinct maximal-insertion cases: every curve at every grid mu_B, and (with Fig. 9 and
    ``text``) the Section 6 text cases, as dicts ``{"psi_deg", "eta", "mu_wall", "mu_clamp"}``."""
    figures = list(figures)
    out: dict[tuple, dict] = {}
    for c in study_curves(figures):
        for mb in grid:
            case = {**c, "mu_clamp": float(mb)}
            out.setdefault(case_key(case), case)
    if text and any(f.name == "fig9" for f in figures):
        for psi, mb in TEXT_CASES:
            case = text_case(psi, mb)
            out.setdefault(case_key(case), case)
    return list(out.values())


# -- computations (run in worker processes) ------------------------------------------------------
def _insertion(c: dict, mu_clamp: float, dF: float, disc: Discretisation | None, **kw):
    ch = CircularChannel.from_degrees(c["psi_deg"], c["eta"])
    return max_insertion(
        ch, Friction(c["mu_wall"], mu_clamp), direction="push", dF=dF, discretisation=disc, **kw
    )


def case_row(case: dict, m: MaxInsertion) -> dict:
    """The row of one computed case: the case's keys, ``status`` "ok", ``outcome`` ("slips",
    "slips_at_once" or "holds"), ``dl_max`` [r_o] (None unless "slips"), ``F_max`` [EI/r_o^2] and
    ``contact`` at protrusion ("none", "point" or "line")."""
    row = {k: float(case[k]) for k in ("psi_deg", "eta", "mu_wall", "mu_clamp")}
    row.update(
        status="ok",
        outcome=m.outcome,
        dl_max=m.dl_max,
        F_max=m.F_max,
        contact=m.contact_at_protrusion,
        kind="",
        message="",
    )
    return row


def insertion_case(case: dict, *, dF: float = 0.1, discretisation: Discretisation | None = None) -> dict:
    """Delta_l_max^(C) of one case ``{"psi_deg", "eta", "mu_wall", "mu_clamp"}`` (push).

    Returns
    -------
    dict
        :func:`case_row`, or where the path could not be followed (:class:`StepperError`) the case's
        keys with ``status`` "error" and the error's ``kind`` and ``message``.
    """
    try:
        m = _insertion(case, case["mu_clamp"], dF, discretisation)
    except StepperError as exc:
        row = {k: float(case[k]) for k in ("psi_deg", "eta", "mu_wall", "mu_clamp")}
        row.update(
            status="error",
            outcome=None,
            dl_max=None,
            F_max=None,
            contact=None,
            kind=exc.kind,
            message=" ".join(str(exc).split()),
        )
        return row
    return case_row(case, m)


def _holds_at_first_step(curve: dict, mu_clamp: float, probe: float, disc: Discretisation | None) -> bool:
    """Whether B does not slip at once: the driver's own decision, cut off after its first force
    step |F_A| = ``probe`` (``F_limit``: B still stuck there raises ``force_limit``)."""
    try:
        m = _insertion(curve, mu_clamp, probe, disc, F_limit=probe)
    except StepperError as exc:
        if exc.kind == "force_limit":
            return True
        raise
    return m.outcome != "slips_at_once"


def locate_onset(
    curve: dict,
    *,
    mu_max: float,
    tol: float = 1e-7,
    probe: float = 0.01,
    dF: float = 0.1,
    discretisation: Discretisation | None = None,
) -> dict:
    """The ● of a curve: the smallest mu_B at which Delta_l_max^(C) exists, and Delta_l_max there.

    Bisection on mu_B in [0, ``mu_max``] of whether B slips at once (the driver's decision, its
    loading cut off at |F_A| = ``probe`` [EI/r_o^2]), until the bracket is shorter than ``tol``
    [-]; then a full maximal insertion (force steps ``dF`` [EI/r_o^2]) at the bracket's upper end,
    where the rod deforms until B slips, gives the height of the ●.

    Returns
    -------
    dict
        ``found``; ``lo``, ``hi`` (the bracket: B slips at once at ``lo``, holds at ``hi``),
        ``threshold`` (its midpoint), ``cot_psi_2`` (1/tan(psi/2)), ``evaluations``;
        ``dl_max``, ``F_max``, ``contact`` of the run at ``hi`` and ``dl_contact``, the Delta_l
        at which that run first touches the outer wall [r_o].
    """
    out = {**curve, "cot_psi_2": 1.0 / math.tan(math.radians(curve["psi_deg"]) / 2), "tol": tol}
    lo, hi = 0.0, float(mu_max)
    n = 2
    if _holds_at_first_step(curve, lo, probe, discretisation) or not _holds_at_first_step(
        curve, hi, probe, discretisation
    ):
        return {**out, "found": False, "lo": None, "hi": None, "threshold": None, "evaluations": n}
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        n += 1
        if _holds_at_first_step(curve, mid, probe, discretisation):
            hi = mid
        else:
            lo = mid
    m = _insertion(curve, hi, dF, discretisation)
    touch = next((e for e in m.path.events if e.key == EventKey.contact(Wall.OUTER)), None)
    return {
        **out,
        "found": True,
        "lo": lo,
        "hi": hi,
        "threshold": 0.5 * (lo + hi),
        "evaluations": n,
        "outcome": m.outcome,
        "dl_max": m.dl_max,
        "F_max": m.F_max,
        "contact": m.contact_at_protrusion,
        "dl_contact": None if touch is None else touch.result.values["dl"],
    }


def locate_line_onset(
    curve: dict,
    *,
    mu_top: float,
    delta: float = 1e-3,
    dF: float = 0.1,
    discretisation: Discretisation | None = None,
) -> dict:
    """The ■ of a curve: the mu_B beyond which the rod is in line contact when B slips.

    One maximal insertion at ``mu_top``; if it ends in line contact, the ■ is its point -> line
    transition on the outer wall: mu_B = |P_B|/|Q_B| there (B stuck until then, so a run at that
    mu_B slips exactly at the transition), Delta_l there. Confirmed by two independent runs at
    mu_B -/+ ``delta`` [-], which must end in point and line contact.

    Returns
    -------
    dict
        ``found`` (False when the run at ``mu_top`` ends in point contact: the ■ lies beyond);
        ``mu_clamp``, ``dl``, ``F_A`` of the ■; ``ratio_monotone`` (|P_B|/|Q_B| never decreases
        along the loading path up to the ■, which makes every mu_B between ● and ■ slip in point
        contact); ``below``/``above``: mu_B, dl_max, contact of the confirming runs; ``confirmed``.
    """
    out: dict = {**curve, "mu_top": float(mu_top), "delta": delta}
    m = _insertion(curve, mu_top, dF, discretisation)
    out.update(top_outcome=m.outcome, top_contact=m.contact_at_protrusion, top_dl_max=m.dl_max)
    ev = next((e for e in m.path.events if e.key.kind is EventKind.POINT_TO_LINE), None)
    if m.contact_at_protrusion != "line" or ev is None:
        return {**out, "found": False, "confirmed": None}
    upto = [r for r in m.path.results if abs(r.values["F_A"]) <= abs(ev.result.values["F_A"])]
    g = [clamp_ratio(r) for r in upto[1:]]  # from the first load step (at F_A = 0, Q_B P_B = 0/0-like)
    mu_sq = clamp_ratio(ev.result)
    out.update(
        found=True,
        mu_clamp=mu_sq,
        dl=ev.result.values["dl"],
        F_A=ev.result.values["F_A"],
        ratio_monotone=all(b >= a - RATIO_TOL for a, b in zip(g, g[1:], strict=False)),
    )
    confirm = {}
    for side, mb, want in (("below", mu_sq - delta, "point"), ("above", mu_sq + delta, "line")):
        r = _insertion(curve, mb, dF, discretisation)
        confirm[side] = {"mu_clamp": mb, "dl_max": r.dl_max, "contact": r.contact_at_protrusion, "want": want}
    out.update(confirm, confirmed=all(v["contact"] == v["want"] for v in confirm.values()))
    return out


# -- assembly ------------------------------------------------------------------------------------
@dataclass
class Study:
    """Computed Figs 9-11: case rows by case, ● and ■ by curve, the mu_B grid, the settings."""

    figures: tuple[StudyFigure, ...]
    grid: list[float]
    cases: dict[tuple, dict]
    onsets: dict[tuple, dict]
    lines: dict[tuple, dict]
    mu_max: float

    def curve_cases(self, fig: StudyFigure, value: float) -> list[dict]:
        """The computed cases of one curve (grid, and the Section 6 text cases on Fig. 9), by mu_B."""
        k = curve_key(curve_of(fig, value))
        rows = [r for ck, r in self.cases.items() if ck[:3] == k]
        return sorted(rows, key=lambda r: r["mu_clamp"])

    def onset(self, fig: StudyFigure, value: float) -> dict:
        return self.onsets[curve_key(curve_of(fig, value))]

    def line(self, fig: StudyFigure, value: float) -> dict:
        return self.lines[curve_key(curve_of(fig, value))]

    def points(self, fig: StudyFigure, value: float) -> list[dict]:
        """Every Delta_l_max of a curve, by mu_B: the cases, the ● and the ■ (with its confirming
        runs), each ``{"mu_clamp", "dl_max", "contact", "role"}``."""
        pts = [
            {"mu_clamp": r["mu_clamp"], "dl_max": r["dl_max"], "contact": r["contact"], "role": "case"}
            for r in self.curve_cases(fig, value)
            if r["status"] == "ok" and r["dl_max"] is not None
        ]
        on = self.onset(fig, value)
        if on["found"] and on["dl_max"] is not None:
            pts.append(
                {"mu_clamp": on["hi"], "dl_max": on["dl_max"], "contact": on["contact"], "role": "onset"}
            )
        ln = self.line(fig, value)
        if ln["found"]:
            pts.append(
                {"mu_clamp": ln["mu_clamp"], "dl_max": ln["dl"], "contact": "point/line", "role": "line"}
            )
            for side in ("below", "above"):
                s = ln[side]
                if s["dl_max"] is not None:
                    pts.append(
                        {
                            "mu_clamp": s["mu_clamp"],
                            "dl_max": s["dl_max"],
                            "contact": s["contact"],
                            "role": f"line_{side}",
                        }
                    )
        return sorted(pts, key=lambda p: p["mu_clamp"])
