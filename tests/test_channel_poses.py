"""Clamps in any pose (issue 16, item 1) and walls by side (item 3).

L_ref is the force-free arc's length where the clamps mirror each other about AB, else the
centreline's length (or the user's, for a channel of one's own walls); the reference rod is then
an admissible shape (through A and B, tangent to both, of length L_ref) and the closed forms m0
and clamp_threshold are NaN, which their callers take as "not known". The checks are independent:
quadrature of the centreline's speed, the reference's vessel (tests/reference), and for the start
the library's free rod at Delta_l = 0 against the reference's tabulated state (docs/validation.md).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from reference import vessel_s_bend
from scipy.integrate import quad
from scipy.optimize import brentq

from elastica_nlp.channels import (
    CentrelineChannel,
    ChannelError,
    CircularChannel,
    EllipticChannel,
    ParametricChannel,
    Wall,
)

S_SEGMENTS = [{"radius": 1.5, "turn_deg": -60}, {"radius": 1.2, "turn_deg": 120}]


@pytest.fixture(scope="module")
def s_bend() -> CentrelineChannel:
    return CentrelineChannel.from_segments(start=(0, 0, 60), segments=S_SEGMENTS, half_width=0.1)


# -- L_ref and the reference rod -----------------------------------------------------------------------
def test_the_s_bends_reference_is_its_centreline(s_bend) -> None:
    """The S's clamps do not mirror each other: L_ref is the centreline's length (the reference's
    L_ref), clamp B's angle is 60 - 60 + 120 = 120 deg (continuous along the centreline), the
    reference rod is the centreline itself with M its curvature, and m0 and clamp_threshold are NaN."""
    ref = vessel_s_bend()
    assert not s_bend.force_free_reference
    assert s_bend.s_b0 == pytest.approx(ref.l_ref, abs=1e-12)
    assert s_bend.clamp_b.theta == pytest.approx(math.radians(120), abs=1e-14)
    assert math.isnan(s_bend.m0) and math.isnan(s_bend.clamp_threshold)
    s = np.linspace(0.0, s_bend.s_b0, 23)
    th, x, y, m = s_bend.reference_shape(s)
    c = ref.channel.centre(s)
    assert np.abs(np.stack([x, y, th]).T - c).max() < 1e-12
    assert m == pytest.approx(np.where(s < 1.5 * math.pi / 3, -1 / 1.5, 1 / 1.2))


def test_a_centreline_of_callables_is_its_own_reference() -> None:
    """c(u) = (u, 0.3 sin u) on [0, 2]: the clamps (its tangents at the ends) do not mirror each
    other. L_ref is the centreline's length (adaptive quadrature of |c'|), and the reference rod at
    arc length s is the centreline point at the u where that integral reaches s (Brent), with the
    tangent angle atan(0.3 cos u) and M the centreline's curvature."""
    ch = CentrelineChannel(lambda u: (u, 0.3 * ca.sin(u)), 0.1, (0.0, 2.0))

    def length(u):
        return quad(lambda v: math.hypot(1.0, 0.3 * math.cos(v)), 0.0, u, epsabs=1e-13, epsrel=1e-13)[0]

    assert not ch.force_free_reference and math.isnan(ch.m0)
    assert ch.s_b0 == pytest.approx(length(2.0), abs=1e-12)
    s = np.array([0.0, 0.4, 1.1, 1.7, ch.s_b0])
    th, x, y, m = ch.reference_shape(s)
    u = np.array([brentq(lambda v, t=t: length(v) - t, -0.1, 2.1, xtol=1e-15) for t in s])
    assert x == pytest.approx(u, abs=1e-12) and y == pytest.approx(0.3 * np.sin(u), abs=1e-12)
    assert th == pytest.approx(np.arctan(0.3 * np.cos(u)), abs=1e-12)
    assert m == pytest.approx(-0.3 * np.sin(u) / (1 + 0.09 * np.cos(u) ** 2) ** 1.5, abs=1e-10)
    # beyond B the guess goes on straight along clamp B
    beyond = ch.reference_shape(np.array([ch.s_b0 + 0.1]))[:, 0]
    b = ch.clamp_b
    assert beyond == pytest.approx(
        [b.theta, b.x + 0.1 * math.cos(b.theta), b.y + 0.1 * math.sin(b.theta), 0.0]
    )


def test_from_points_accepts_ends_that_are_not_mirror_images() -> None:
    """The S sampled at 16 points of its centreline: no longer refused; L_ref is the spline's
    length, which is the S's to the spline's accuracy, and clamp B's angle is continuous (120 deg)."""
    ref = vessel_s_bend()
    pts = ref.channel.centre(np.linspace(0.0, ref.channel.length, 16))[:, :2]
    ch = CentrelineChannel.from_points(pts, 0.1)
    assert not ch.force_free_reference
    assert ch.s_b0 == pytest.approx(ref.l_ref, abs=1e-3)
    assert ch.clamp_b.theta == pytest.approx(math.radians(120), abs=1e-2)
    assert (ch.clamp_b.x, ch.clamp_b.y) == pytest.approx((ref.clamp_b.x, ref.clamp_b.y), abs=1e-12)


def test_mirrored_clamps_keep_the_force_free_arc() -> None:
    """A single arc from segments is the CentrelineChannel.arc and the paper's circle: the same
    L_ref, B's angle, m0 and clamp threshold cot(psi/2) (the closed forms of the mirrored case)."""
    circle = CircularChannel.from_degrees(150.0, 0.8)
    arc = CentrelineChannel.arc(150.0, 0.9, 0.1)
    seg = CentrelineChannel.from_segments(
        start=(0, 0, 75), segments=[{"radius": 0.9, "turn_deg": -150}], half_width=0.1
    )
    for ch in (arc, seg):
        assert ch.force_free_reference
        assert ch.s_b0 == pytest.approx(circle.s_b0, rel=1e-14)
        assert ch.clamp_b.theta == pytest.approx(circle.clamp_b.theta, abs=1e-14)
        assert ch.m0 == pytest.approx(circle.m0, rel=1e-14)
        assert ch.clamp_threshold == pytest.approx(circle.clamp_threshold, rel=1e-12)


def test_a_symmetric_bend_whose_arc_leaves_the_channel_takes_its_centreline() -> None:
    """A straight, a quarter turn and a straight: the clamps mirror each other about AB, but the
    force-free arc through them (radius 2 about (0, 2)) cuts the corner, 0.41 off the centreline:
    the reference is the centreline, of length 2 + pi/2."""
    ch = CentrelineChannel.from_segments(
        start=(0, 0, 0),
        segments=[{"length": 1}, {"radius": 1, "turn_deg": 90}, {"length": 1}],
        half_width=0.1,
    )
    assert not ch.force_free_reference and math.isnan(ch.clamp_threshold)
    assert ch.s_b0 == pytest.approx(2 + math.pi / 2, abs=1e-14)


def _s_walls(s_bend):
    walls = [s_bend.wall(w) for w in (Wall.LEFT, Wall.RIGHT)]
    return [lambda u, w=w: tuple(w.sx(u, ca.SX(0, 1)).values())[:2] for w in walls]


def test_parametric_channels_take_a_reference_length() -> None:
    """Walls of one's own with clamps that do not mirror each other need reference_length; the
    reference rod is then a curve of that length from A to B (its end by quadrature of its
    tangent: the clamps), tangent to both clamps, inside the channel. Where the force-free arc is
    the reference, a reference_length is refused."""
    ring = (lambda u: (ca.sin(u), ca.cos(u)), lambda u: (0.5 * ca.sin(u), 0.5 * ca.cos(u)))
    r, half = 0.75, 1.2
    a = (-r * math.sin(half), r * math.cos(half), half)
    b = (r * math.sin(half), r * math.cos(half), -half + 0.3)  # turned 0.3 rad from the mirror image
    with pytest.raises(ChannelError, match="not mirror images about the chord AB.*give reference_length"):
        ParametricChannel(*ring, (-1.3, 1.3), (-1.3, 1.3), a, b)
    ch = ParametricChannel(*ring, (-1.3, 1.3), (-1.3, 1.3), a, b, reference_length=1.9)
    assert ch.s_b0 == 1.9 and not ch.force_free_reference and math.isnan(ch.m0)
    assert ch.clamp_b.theta == pytest.approx(-half + 0.3, abs=1e-14)
    s = np.linspace(0.0, 1.9, 2001)
    th, x, y, m = ch.reference_shape(s)
    assert (th[0], th[-1]) == pytest.approx((half, -half + 0.3), abs=1e-14)
    ends = [np.trapezoid(np.cos(th), s) + a[0], np.trapezoid(np.sin(th), s) + a[1]]
    assert ends == pytest.approx([b[0], b[1]], abs=1e-6)  # the trapezoidal rule's error: ~1e-7
    assert (x[-1], y[-1]) == pytest.approx(b[:2], abs=1e-12)  # the end conditions' tolerance 1e-13 x L
    assert np.gradient(th, s)[1:-1] == pytest.approx(m[1:-1], abs=1e-5)
    mirrored = (b[0], b[1], -half)
    with pytest.raises(ChannelError, match="leave out reference_length"):
        ParametricChannel(*ring, (-1.3, 1.3), (-1.3, 1.3), a, mirrored, reference_length=1.9)
    with pytest.raises(ChannelError, match="above the chord"):
        ParametricChannel(*ring, (-1.3, 1.3), (-1.3, 1.3), a, b, reference_length=1.0)


# -- the rod at Delta_l = 0, and the callers of the closed forms ----------------------------------------
def test_the_s_bends_rod_at_zero_is_the_references_start(s_bend) -> None:
    """The rod of length L_ref between the S's clamps (free pattern, Delta_l = 0, B stuck, guessed
    from the reference rod: arc_guess with M_A from the centreline) is the reference's start state:
    free of the walls but loaded, F_A = 1.04573402, M_A = -0.97336139, M_B = 0.51017960,
    |P_B|/|Q_B| = 0.875382 (docs/validation.md, to the digits tabulated and the grid's 2e-9)."""
    from elastica_nlp.mechanics.equilibrium import arc_guess, solve_equilibrium
    from elastica_nlp.mechanics.patterns import Pattern
    from elastica_nlp.model.inputs import Discretisation, Friction

    assert arc_guess(s_bend).values["M_A"] == pytest.approx(-1 / 1.5, rel=1e-14)
    r = solve_equilibrium(
        s_bend,
        Friction(0.0, 3.0),
        pattern=Pattern.free(),
        control="displacement",
        value=0.0,
        clamp_mode="stick",
        discretisation=Discretisation(nodes=64, substeps=8),
    )
    v = r.values
    assert r.success and v["s_B"] == pytest.approx(vessel_s_bend().l_ref, abs=1e-12)
    assert v["F_A"] == pytest.approx(1.04573402, abs=1e-8)
    assert v["M_A"] == pytest.approx(-0.97336139, abs=1e-8)
    assert r.shape.M[-1] == pytest.approx(0.51017960, abs=1e-7)
    assert abs(v["P_B"] / v["Q_B"]) == pytest.approx(0.875382, abs=1e-6)


def test_a_threshold_not_known_is_an_empty_cell_and_no_check(s_bend) -> None:
    """NaN closed forms reach no traceback: a sweep row's threshold_mu_clamp is empty (null), and
    the stepper's degenerate-clamp check (mu_B equal to the threshold) is skipped."""
    from elastica_nlp.files.io import clean
    from elastica_nlp.model.inputs import Friction
    from elastica_nlp.stepping.stepper import Stepper
    from elastica_nlp.studies.sweep import _case_fields

    case = {
        "channel": s_bend.to_dict(),
        "channel_file": None,
        "mu_wall": 0.0,
        "mu_clamp": 1.0,
        "direction": "push",
    }
    row = clean(_case_fields(case, "max_insertion", s_bend))
    assert row["threshold_mu_clamp"] is None and row["channel"] == "centreline"
    Stepper(s_bend, Friction(0.0, 1.0), control="displacement")


# -- walls by side -------------------------------------------------------------------------------------------
def test_left_and_right_are_the_outer_and_inner_walls() -> None:
    assert Wall.LEFT is Wall.OUTER and Wall.RIGHT is Wall.INNER
    assert list(Wall) == [Wall.OUTER, Wall.INNER] and Wall.LEFT.value == "outer"  # saved states unchanged
    assert [w.side for w in Wall] == ["left", "right"]
    assert [Wall.from_name(n) for n in ("left", "right", "outer", "inner")] == [Wall.LEFT, Wall.RIGHT] * 2
    with pytest.raises(ValueError, match="wall must be 'left', 'right', 'outer' or 'inner', got str 'up'"):
        Wall.from_name("up")


def test_channels_name_their_walls(s_bend) -> None:
    """The paper's circle and the ellipse say outer/inner; every other channel left/right, also in
    its checks' messages."""
    names = lambda ch: [ch.wall_name(w) for w in (Wall.LEFT, Wall.RIGHT)]  # noqa: E731
    assert names(CircularChannel.from_degrees(150, 0.8)) == ["outer", "inner"]
    assert names(EllipticChannel(150, 0.8, 1.1)) == ["outer", "inner"]
    assert names(CentrelineChannel.arc(150, 0.9, 0.1)) == ["left", "right"] == names(s_bend)
    with pytest.raises(ChannelError, match="the left wall is too sharply curved"):
        CentrelineChannel.arc(150.0, 0.3, 0.05).check_discretisation(4)
    with pytest.raises(ChannelError, match="the outer wall is too sharply curved"):
        EllipticChannel(150.0, 0.3, 1.0).check_discretisation(2)


def test_rod_plots_of_a_general_channel_name_the_walls_by_side(monkeypatch, tmp_path) -> None:
    """plot_rod's legend and title: "left wall"/"right wall" on a centreline arc, in the walls'
    entries and in the rod's pattern label; "outer wall" on the paper's circle."""
    from elastica_nlp.mechanics.equilibrium import solve_equilibrium
    from elastica_nlp.mechanics.patterns import Pattern
    from elastica_nlp.model.inputs import Friction
    from elastica_nlp.plots import plotting

    figures = []
    monkeypatch.setattr(plotting, "save_png", lambda fig, out: figures.append(fig))
    texts = {}
    for name, ch in (
        ("arc", CentrelineChannel.arc(150.0, 0.9, 0.1)),
        ("circle", CircularChannel.from_degrees(150, 0.8)),
    ):
        point = Pattern.point(Wall.LEFT)
        r = solve_equilibrium(
            ch, Friction(0.0, 3.0), pattern=point, control="displacement", value=0.15, clamp_mode="stick"
        )
        plotting.plot_rod(r, tmp_path / f"{name}.png")
        ax = figures[-1].axes[0]
        texts[name] = [t.get_text() for t in ax.get_legend().get_texts()] + [ax.get_title()]
    arc, circle = (" | ".join(texts[k]) for k in ("arc", "circle"))
    assert "left wall" in texts["arc"] and "right wall" in texts["arc"]
    assert (
        "outer" not in arc and "inner" not in arc and "point contact" in arc and ", left wall; B stuck" in arc
    )
    assert "outer wall" in texts["circle"] and ", outer wall; B stuck" in circle and "left" not in circle
