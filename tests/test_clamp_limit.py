"""The no-maximal-insertion criterion (elastica_nlp.stepping.clamp_limit): the taut-string limit of the clamp
ratio under tension against an independent construction, and the decision rule on series whose
answer is known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastica_nlp import CircularChannel
from elastica_nlp.stepping.clamp_limit import RatioSample, judge_clamp, tension_limit


def _string_angle(ch: CircularChannel) -> float:
    """Angle at B between the taut string and the clamp axis, by construction: the shortest path
    from A to B outside the inner disc leaves B either along the chord or along the tangent from B
    to the inner circle (the tangent point nearer A)."""
    centre = np.array(ch.centre)
    A = np.zeros(2)
    B = np.array(ch.clamp_b[:2])
    axis = np.array([math.cos(-ch.psi / 2), math.sin(-ch.psi / 2)])  # direction of travel at B
    ab = B - A
    # distance from O to the segment AB
    t = np.clip(np.dot(centre - A, ab) / np.dot(ab, ab), 0.0, 1.0)
    if np.linalg.norm(A + t * ab - centre) >= ch.eta:
        arrive = ab
    else:
        ob = B - centre
        gamma = math.acos(ch.eta / np.linalg.norm(ob))  # angle at O between OB and OT
        cands = []
        for sgn in (1.0, -1.0):
            c, s = math.cos(sgn * gamma), math.sin(sgn * gamma)
            T = centre + ch.eta * np.array([c * ob[0] - s * ob[1], s * ob[0] + c * ob[1]]) / np.linalg.norm(
                ob
            )
            cands.append(T)
        T = min(cands, key=lambda p: np.linalg.norm(p - A))
        arrive = B - T
    cosang = np.dot(arrive, axis) / np.linalg.norm(arrive)
    return math.acos(np.clip(cosang, -1.0, 1.0))


@pytest.mark.parametrize(
    "psi, eta",
    [(150.0, 0.7), (150.0, 0.8), (90.0, 0.5), (90.0, 0.54), (90.0, 0.56), (175.0, 0.95), (120.0, 0.6)],
)
def test_tension_limit_matches_construction(psi, eta):
    ch = CircularChannel.from_degrees(psi, eta)
    lim = tension_limit(ch)
    assert lim.angle == pytest.approx(_string_angle(ch), abs=1e-12)
    assert lim.ratio == pytest.approx(1.0 / math.tan(_string_angle(ch)), rel=1e-12)
    d = 0.5 * (1 + eta) * math.cos(ch.psi / 2)
    assert lim.route == ("chord" if d >= eta else "inner wall")


def test_tension_limit_continuous_where_the_chord_grazes_the_inner_wall():
    """At d = eta the tangent from B is the chord: both forms give cot(psi/2)."""
    psi = math.radians(100.0)
    eta = math.cos(psi / 2) / (2 - math.cos(psi / 2))  # (1+eta)/2 cos(psi/2) = eta
    lo = tension_limit(CircularChannel(psi, eta * (1 - 1e-9)))
    hi = tension_limit(CircularChannel(psi, eta * (1 + 1e-9)))
    assert lo.route == "chord" and hi.route == "inner wall"
    assert lo.ratio == pytest.approx(hi.ratio, rel=1e-4)
    assert lo.ratio == pytest.approx(1 / math.tan(psi / 2), rel=1e-12)


CH = CircularChannel.from_degrees(150.0, 0.7)
G_INF = tension_limit(CH).ratio  # 1.4517


def _series(fun, F0=50.0, growth=1.25, n=18, regime="line"):
    F = F0 * growth ** np.arange(n)
    return [RatioSample(-f, fun(f), regime) for f in F]


def _approach(f):
    """g = g_inf - 4.94 x + 16.9 x^2 - 44.8 x^3, x = |F|^(-1/2): the fit of the path measured on
    psi = 150 deg, eta = 0.7, mu_l = 0.5 for |F_A| in [500, 2800] (docs/model.md); the cubic term
    is what the criterion's two-term fit does not model."""
    x = f**-0.5
    return G_INF - 4.94 * x + 16.9 * x**2 - 44.8 * x**3


def test_holds_when_mu_B_is_clearly_above_the_limit():
    v = judge_clamp(_series(_approach), G_INF + 0.1, tension=True, channel=CH)
    assert v is not None and v.holds
    assert v.sup == pytest.approx(G_INF) and v.margin < 0.1
    assert "taut-string limit" in v.reason and "inner wall" in v.reason


@pytest.mark.parametrize("mu_B", [G_INF - 0.01, G_INF, G_INF + 1e-4])
def test_no_verdict_below_or_at_the_limit(mu_B):
    """Below the limit B slips at a larger force; within the margin nothing is decided."""
    assert judge_clamp(_series(_approach), mu_B, tension=True, channel=CH) is None


def test_no_verdict_when_the_trend_disagrees_with_the_limit():
    """A series saturating elsewhere (here 1.3) is not in the asymptotic regime of the closed form."""
    assert judge_clamp(_series(lambda f: 1.3 - 4.9 * f**-0.5), 2.0, tension=True, channel=CH) is None


def test_no_verdict_when_approached_from_above():
    """Falling towards the limit: the supremum was behind, but the fitted trend is not the form
    the criterion relies on (approach from below), so it must not conclude."""
    assert judge_clamp(_series(lambda f: G_INF + 4.9 * f**-0.5), 3.0, tension=True, channel=CH) is None


def test_no_verdict_on_a_short_or_mixed_window():
    s = _series(_approach, n=4)
    assert judge_clamp(s, 3.0, tension=True, channel=CH) is None
    mixed = _series(_approach)
    mixed[-2] = RatioSample(mixed[-2].force, mixed[-2].ratio, "point")
    assert judge_clamp(mixed, 3.0, tension=True, channel=CH) is None


def test_no_verdict_while_rolling_or_free_in_compression():
    """A rolling contact freezes the rod next to B (constant ratio until the rolling ends), and
    the free rod in compression has |P_B|/|Q_B| = cot(psi/2) at every force until it must meet
    the wall: constant series that say nothing about the limit."""
    frozen = [RatioSample(s.force, 0.6, "roll", frozen=True) for s in _series(_approach)]
    assert judge_clamp(frozen, 2.0, tension=True, channel=CH) is None
    free = [RatioSample(-s.force, 0.26795, "free", contact=False) for s in _series(_approach)]
    assert judge_clamp(free, 2.0, tension=False, channel=CH) is None


def test_compression_needs_two_windows_to_agree():
    """Without a closed form the limit must agree between the window and the one before it: a
    saturating series decides, a series running into a pole (as measured under compression) not."""
    sat = [RatioSample(-s.force, s.ratio, "line") for s in _series(lambda f: 2.0 - 3.0 * f**-0.5, n=24)]
    v = judge_clamp(sat, 2.2, tension=False, channel=CH)
    assert v is not None and v.holds and v.sup == pytest.approx(2.0, abs=0.05)
    pole = [RatioSample(f, 1.0 / (1.0 - f / 1000.0), "line") for f in 10.0 * 1.25 ** np.arange(20)]
    assert judge_clamp(pole, 50.0, tension=False, channel=CH) is None


@pytest.mark.parametrize("psi, eta", [(150.0, 0.7), (90.0, 0.5), (120.0, 0.6), (175.0, 0.95)])
def test_taut_string_length_matches_construction(psi, eta):
    """Length of the shortest path from A to B outside the inner disc: the chord, or two tangent
    segments and the arc of the inner circle between the tangent points (built here from the
    tangent points' positions)."""
    ch = CircularChannel.from_degrees(psi, eta)
    centre, A, B = np.array(ch.centre), np.zeros(2), np.array(ch.clamp_b[:2])

    def tangent_point(P, toward):
        op = P - centre
        gamma = math.acos(ch.eta / np.linalg.norm(op))
        pts = []
        for sgn in (1.0, -1.0):
            c, s = math.cos(sgn * gamma), math.sin(sgn * gamma)
            pts.append(
                centre
                + ch.eta * np.array([c * op[0] - s * op[1], s * op[0] + c * op[1]]) / np.linalg.norm(op)
            )
        return min(pts, key=lambda p: np.linalg.norm(p - toward))

    lim = tension_limit(ch)
    if lim.route == "chord":
        expected = float(np.linalg.norm(B - A))
    else:
        ta, tb = tangent_point(A, B), tangent_point(B, A)
        ang = math.acos(np.clip(np.dot(ta - centre, tb - centre) / ch.eta**2, -1.0, 1.0))
        expected = float(np.linalg.norm(ta - A) + ch.eta * ang + np.linalg.norm(B - tb))
    assert lim.length == pytest.approx(expected, rel=1e-12)
    assert lim.dl_limit(ch) == pytest.approx(expected - ch.s_b0, rel=1e-12)
