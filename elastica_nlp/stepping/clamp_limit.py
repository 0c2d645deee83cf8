"""Can clamp B still slip as the input force grows? (the criterion behind "no maximal insertion")

While B is stuck the clamp is a full clamp, so the force-controlled path (shape against F_A)
does not depend on mu_B at all: B slips at the first force where the clamp ratio

    g(F) = |P_B| / |Q_B|

reaches mu_B, and there is no maximal insertion exactly when mu_B > sup g over the whole path.
This module decides, from the path computed so far, whether that supremum is shown to lie below
mu_B (docs/model.md, "No maximal insertion: the clamp ratio at large force").

Tension (pull). As |F| -> oo the rod becomes a taut string with bending boundary layers of
width ~|F|^(-1/2) at the clamps and at the ends of the wall contact (the channel's
:meth:`~elastica_nlp.channels.base.Channel.taut_string`). On the paper's circle the string leaves B
(radius (1+eta)/2 from the centre O, tangent along the mid-circle) along the tangent to the inner circle
when the chord AB passes inside it, d = (1+eta)/2 cos(psi/2) < eta, at the angle
alpha = arccos(2 eta/(1+eta)) to the clamp axis, else along the chord, alpha = psi/2. The
internal force at B lies along the string, so g -> cot(alpha); capstan friction on the wrap
changes the tension, not its direction. The corrections are O(|F|^(-1/2)).

Compression (push) has no such limit: the clamp ratio grows without bound and passes a pole
where Q_B changes sign (the clamp test of :class:`~elastica_nlp.stepping.stepper.Stepper` keeps the sign
of Q_B, so that this slip is located), and the same extrapolation, without a closed form, is
required to agree between two windows before it may conclude anything.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..channels import Channel
from ..channels.taut import TensionLimit

__all__ = ["TensionLimit", "tension_limit", "RatioSample", "Verdict", "judge_clamp"]


def tension_limit(channel: Channel) -> TensionLimit:
    """Limit of the clamp ratio g = |P_B|/|Q_B| under unbounded tension (taut string).

    The string from B is the tangent to the inner wall if the chord AB crosses it, else the chord
    itself: the channel's :meth:`~elastica_nlp.channels.base.Channel.taut_string` (in closed form on
    the paper's circle).
    """
    return channel.taut_string()


@dataclass(frozen=True)
class RatioSample:
    """The clamp ratio at one verified, B-stuck step of a force-controlled path.

    ``regime`` names the contact pattern and wall friction state: the asymptotic form holds
    within one regime, so a window of samples must not straddle a transition. ``frozen`` marks a
    rolling wall contact: with B stuck it freezes the rod between the contact and B, so the ratio
    stays put until the rolling ends, at a finite force — no evidence about the limit.
    ``contact`` says whether the rod touches a wall.
    """

    force: float
    ratio: float
    regime: str
    frozen: bool = False
    contact: bool = True


@dataclass(frozen=True)
class Verdict:
    """Outcome of :func:`judge_clamp`.

    Attributes
    ----------
    holds : bool
        True when B is shown to hold at every larger force (no maximal insertion).
    sup : float
        Upper bound of the clamp ratio over the rest of the path, as extrapolated [-].
    margin : float
        The uncertainty allowed for on ``sup`` [-].
    reason : str
        The evidence, in words and numbers.
    """

    holds: bool
    sup: float
    margin: float
    reason: str


#: at least this many samples in the window, spanning at least this factor in |F|
MIN_SAMPLES, MIN_SPAN = 5, 4.0
#: the free fit's limit must agree with the closed form (tension) or between windows
#: (compression) to this relative amount, and the fit with the closed form must leave
#: residuals below this relative amount: otherwise the path is not yet in the asymptotic regime
AGREE_REL, RESIDUAL_REL = 0.02, 1e-3
#: margin on the extrapolated supremum: this many times the fit's own uncertainty, plus a floor
#: at the verification accuracy of the clamp forces
SAFETY, FLOOR_REL = 3.0, 1e-6


def _window(samples: Sequence[RatioSample], span: float) -> list[RatioSample]:
    """The trailing samples of one regime back to the first at or below |F_last| / ``span``
    (empty if the regime does not reach that far back)."""
    last = samples[-1]
    out = []
    for s in reversed(samples):
        if s.regime != last.regime:
            return []
        out.append(s)
        if abs(s.force) <= abs(last.force) / span:
            return out[::-1]
    return []


def _fit(window: Sequence[RatioSample], limit: float | None) -> tuple[np.ndarray, float]:
    """Least squares in x = |F|^(-1/2): g = c0 + c1 x + c2 x^2 (c0 = ``limit`` if given).

    Returns (c0, c1, c2) and the largest residual.
    """
    x = np.array([abs(s.force) ** -0.5 for s in window])
    g = np.array([s.ratio for s in window])
    if limit is None:
        A = np.stack([np.ones_like(x), x, x**2], axis=1)
        c = np.linalg.lstsq(A, g, rcond=None)[0]
    else:
        A = np.stack([x, x**2], axis=1)
        c = np.concatenate([[limit], np.linalg.lstsq(A, g - limit, rcond=None)[0]])
    res = float(np.max(np.abs(c[0] + c[1] * x + c[2] * x**2 - g)))
    return c, res


def judge_clamp(
    samples: Sequence[RatioSample], mu_B: float, *, tension: bool, channel: Channel
) -> Verdict | None:
    """Is clamp B shown to hold for every force beyond the last sample?

    Parameters
    ----------
    samples
        Clamp ratios at the force-grid steps so far, |F| increasing, B stuck throughout.
    mu_B
        Static friction coefficient of clamp B [-].
    tension
        True for a pull (F_A < 0): the closed-form limit :func:`tension_limit` applies.
    channel
        The channel (for the closed form).

    Returns
    -------
    Verdict or None
        None while the evidence does not decide (the caller raises |F| further); a Verdict with
        ``holds=True`` when sup g is shown below mu_B. The criterion, with g fitted in
        x = |F|^(-1/2) over the trailing samples of one regime that span a factor MIN_SPAN in
        |F|: (1) the path is in the asymptotic regime — the free fit's limit agrees with the
        closed form (tension) or with the same fit over the earlier half of the window
        (compression) to AGREE_REL, and the fit through that limit leaves residuals below
        RESIDUAL_REL; (2) g approaches its limit from below and monotonically, over the data
        and over the fitted curve beyond the last sample, so that sup g over the rest of the
        path is the limit; (3) mu_B exceeds the larger of that limit and every ratio met so
        far by SAFETY times the fit's uncertainty plus a floor FLOOR_REL.
    """
    if len(samples) < MIN_SAMPLES or samples[-1].frozen:
        return None
    if not tension and not samples[-1].contact:
        # the free rod has g = cot(psi/2) at every force (symmetry), and under compression it
        # must meet the outer wall (its length grows in a bounded channel): no evidence
        return None
    win = _window(samples, MIN_SPAN)
    if len(win) < MIN_SAMPLES:
        return None
    free, _ = _fit(win, None)
    if tension:
        lim = tension_limit(channel)
        limit = lim.ratio
        alpha = math.degrees(lim.angle)
        what = f"the taut-string limit cot(alpha) = {limit:.6g} (alpha = {alpha:.4g} deg, {lim.route})"
    else:
        early = _window(samples[: len(samples) - len(win) // 2], MIN_SPAN)
        if len(early) < MIN_SAMPLES:
            return None
        other, _ = _fit(early, None)
        limit = float(other[0])
        what = f"the extrapolated limit {limit:.6g} of the earlier window"
    scale = max(1.0, abs(limit))
    disagree = abs(float(free[0]) - limit)
    fixed, res = _fit(win, limit)
    if disagree > AGREE_REL * scale or res > RESIDUAL_REL * scale:
        return None
    _, c1, c2 = fixed
    x_last = abs(win[-1].force) ** -0.5
    g = [s.ratio for s in win]
    rising_data = all(b >= a - FLOOR_REL * scale for a, b in zip(g, g[1:], strict=False))
    # dg/dx = c1 + 2 c2 x < 0 on (0, x_last]: g rises towards the limit as |F| grows
    rising_fit = c1 <= 0 and c1 + 2 * c2 * x_last <= 0
    if not (rising_data and rising_fit):
        return None
    seen = max(s.ratio for s in samples)
    sup = max(limit, seen)
    margin = SAFETY * max(disagree, res) + FLOOR_REL * scale
    reason = (
        f"|P_B|/|Q_B| = {g[-1]:.6g} at |F_A| = {abs(win[-1].force):.6g}, non-decreasing towards {what}; "
        f"fit over |F_A| in [{abs(win[0].force):.4g}, {abs(win[-1].force):.4g}] ({len(win)} steps, "
        f"{win[-1].regime}): limit {float(free[0]):.6g} free, residual {res:.2g}; "
        f"sup |P_B|/|Q_B| <= {sup:.6g} + {margin:.2g} < mu_B = {mu_B:.6g}"
    )
    if mu_B > sup + margin:
        return Verdict(True, sup, margin, reason)
    return None
