"""The channel API (issue 8): wall geometry against closed forms and finite differences, clearances
against brute force, the checks on construction, and TOML files."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import quad

from elastica_nlp.channels import (
    CentrelineChannel,
    ChannelError,
    CircularChannel,
    EllipticChannel,
    ParametricChannel,
    Wall,
    channel_from_dict,
    load_channel,
)

U = np.linspace(-1.2, 1.2, 7)


@pytest.mark.parametrize("aspect", [0.85, 1.0, 1.15])
def test_ellipse_geometry_matches_closed_forms(aspect: float) -> None:
    """r(u) = O + rho (sin u, b cos u): speed rho sqrt(cos^2 + b^2 sin^2), curvature
    -b / (rho (cos^2 + b^2 sin^2)^(3/2)) (clockwise: negative), tangent (cos u, -b sin u)/speed."""
    ch = EllipticChannel(150.0, 0.8, aspect)
    for side, rho in ((Wall.OUTER, 1.0), (Wall.INNER, 0.8)):
        g = ch.geometry(side, U)
        den = np.cos(U) ** 2 + aspect**2 * np.sin(U) ** 2
        assert g.speed == pytest.approx(rho * np.sqrt(den), rel=1e-13)
        assert g.kappa == pytest.approx(-aspect / (rho * den**1.5), rel=1e-12)
        assert np.stack([g.tx, g.ty]) == pytest.approx(
            np.stack([np.cos(U), -aspect * np.sin(U)]) / np.sqrt(den)
        )
        ox, oy = ch.centre
        assert g.x == pytest.approx(ox + rho * np.sin(U), abs=1e-14)
        assert g.y == pytest.approx(oy + rho * aspect * np.cos(U), abs=1e-14)


@pytest.mark.parametrize("aspect", [0.85, 1.15])
def test_curvature_derivatives_and_arc_length(aspect: float) -> None:
    """kappa' and kappa'' along the arc length against central differences of kappa; the arc length
    against adaptive quadrature of the speed."""
    ch = EllipticChannel(150.0, 0.8, aspect)
    w = ch.wall(Wall.OUTER)
    h = 1e-4
    for u in (-0.9, 0.2, 1.1):
        g0, gp, gm = (w.geometry(np.array([x]), ch.p) for x in (u, u + h, u - h))
        sp = float(g0.speed[0])
        assert float(g0.dkappa[0]) == pytest.approx(float(gp.kappa[0] - gm.kappa[0]) / (2 * h * sp), rel=1e-6)
        assert float(g0.ddkappa[0]) == pytest.approx(
            float(gp.dkappa[0] - gm.dkappa[0]) / (2 * h * sp), rel=1e-5
        )
        ref = quad(lambda x: float(w.geometry(np.array([x]), ch.p).speed[0]), 0.0, u, epsabs=1e-14)[0]
        assert float(w.arc(np.array([u]), ch.p)[0]) == pytest.approx(ref, abs=1e-12)


def test_centreline_arc_is_the_paper_circle() -> None:
    """A centreline arc of radius (1+eta)/2 and half-width (1-eta)/2 has the circle's walls, clamps,
    reference rod and clamp threshold."""
    circle = CircularChannel.from_degrees(150.0, 0.8)
    arc = CentrelineChannel.arc(150.0, 0.9, 0.1)
    for a, b in ((arc.clamp_a, circle.clamp_a), (arc.clamp_b, circle.clamp_b)):
        assert a == pytest.approx(b, abs=1e-14)
    assert arc.s_b0 == pytest.approx(circle.s_b0, rel=1e-14)
    assert arc.clamp_threshold == pytest.approx(circle.clamp_threshold, rel=1e-12)
    for side in (Wall.OUTER, Wall.INNER):
        g = arc.geometry(side, U)
        assert g.kappa == pytest.approx(-1 / circle.radius(side), rel=1e-12)
        assert np.hypot(g.x - circle.centre[0], g.y - circle.centre[1]) == pytest.approx(circle.radius(side))


@pytest.mark.parametrize(
    "channel",
    [
        EllipticChannel(150.0, 0.8, 1.15),
        CentrelineChannel.arc(140.0, 0.9, 0.12, narrowing={"at": 0.3, "depth": 0.5, "length": 0.2}),
    ],
    ids=["ellipse", "narrowing"],
)
def test_clearance_against_brute_force(channel) -> None:
    """Signed clearance = distance to the nearest of 200001 wall samples, positive inside."""
    rng = np.random.default_rng(3)
    s = rng.uniform(0.05, 0.95, 25) * channel.s_b0
    st = channel.reference_shape(s)
    pts = st[1:3] + 0.03 * rng.standard_normal((2, s.size))
    for side in (Wall.OUTER, Wall.INNER):
        g = channel.wall(side).sample(channel.p, 200001)
        d = np.min(np.hypot(pts[0][:, None] - g.x[None, :], pts[1][:, None] - g.y[None, :]), axis=1)
        gap = channel.clearance(pts[0], pts[1], side)
        assert np.abs(gap) == pytest.approx(d, abs=1e-8)
        # inside the channel the reference rod is at positive clearance from both walls
        assert np.all(channel.clearance(st[1], st[2], side) > 0)


def test_narrowing_makes_the_channel_narrower_at_the_lesion() -> None:
    ch = CentrelineChannel.arc(150.0, 0.9, 0.1, narrowing={"at": 0.0, "depth": 0.6, "length": 0.15})
    top = ch.reference_shape(np.array([0.5 * ch.s_b0]))
    gap = sum(ch.clearance(top[1], top[2], w)[0] for w in (Wall.OUTER, Wall.INNER))
    assert gap == pytest.approx(2 * 0.1 * (1 - 0.6), rel=1e-6)


def test_from_points_reproduces_an_arc() -> None:
    """A centreline sampled from an arc (25 points) gives back its curvature and clamps."""
    ph = np.radians(np.linspace(-75, 75, 25))
    r, a = 0.9, math.radians(75)
    pts = np.c_[r * np.sin(ph) + r * math.sin(a), r * np.cos(ph) - r * math.cos(a)]
    ch = CentrelineChannel.from_points(pts, 0.1)
    circle = CircularChannel.from_degrees(150.0, 0.8)
    assert ch.clamp_b[:2] == pytest.approx(circle.clamp_b[:2], abs=1e-12)
    assert ch.clamp_a.theta == pytest.approx(circle.clamp_a.theta, abs=1e-5)
    g = ch.geometry(Wall.OUTER, np.linspace(0.1, 0.9, 9))
    assert g.kappa == pytest.approx(-1.0, abs=2e-3)


# -- checks on construction ----------------------------------------------------------------------
def _ring(scale_outer: float, scale_inner: float):
    return (
        lambda u: (scale_outer * ca.sin(u), scale_outer * ca.cos(u)),
        lambda u: (scale_inner * ca.sin(u), scale_inner * ca.cos(u)),
    )


def _clamps(r: float = 0.9, half: float = 1.2):
    return (-r * math.sin(half), r * math.cos(half), half), (r * math.sin(half), r * math.cos(half), -half)


def _steep():
    """Clamps on the mid-circle but turned 0.35 rad outwards: the arc through them bulges out."""
    a, b = _clamps()
    return (a[0], a[1], a[2] + 0.35), (b[0], b[1], b[2] - 0.35)


def test_parametric_channel_of_the_user() -> None:
    outer, inner = _ring(1.0, 0.8)
    a, b = _clamps()
    ch = ParametricChannel(outer, inner, (-1.3, 1.3), (-1.3, 1.3), a, b)
    assert ch.clamp_threshold == pytest.approx(1 / math.tan(1.2), rel=1e-9)
    assert ch.s_b0 == pytest.approx(0.9 * 2.4, rel=1e-12)
    with pytest.raises(ChannelError, match="cannot be written"):
        ch.to_dict()


@pytest.mark.parametrize(
    "make, match",
    [
        (
            lambda: ParametricChannel(*_ring(1.0, 1.1), (-1.3, 1.3), (-1.3, 1.3), *_clamps()),
            "outside the channel",
        ),
        (
            lambda: ParametricChannel(
                lambda u: (ca.sin(u), ca.cos(u)),
                lambda u: (0.8 * ca.sin(u), 1.2 - 0.5 * ca.cos(u)),
                (-1.3, 1.3),
                (-1.3, 1.3),
                *_clamps(),
            ),
            "cross",
        ),
        (
            lambda: ParametricChannel(
                lambda u: (ca.sin(3 * u), ca.cos(u)),
                lambda u: (0.8 * ca.sin(u), 0.8 * ca.cos(u)),
                (-1.3, 1.3),
                (-1.3, 1.3),
                *_clamps(),
            ),
            "intersects itself",
        ),
        (
            lambda: ParametricChannel(
                *_ring(1.0, 0.8), (-1.3, 1.3), (-1.3, 1.3), _clamps()[0], (0.85, 0.32, -1.0)
            ),
            "mirror images",
        ),
        (
            lambda: ParametricChannel(*_ring(1.0, 0.8), (-1.3, 1.3), (-1.3, 1.3), *_steep()),
            "leaves the channel",
        ),
        (lambda: CentrelineChannel.arc(150.0, 0.3, 0.31), "half_width must lie in"),
        (lambda: CentrelineChannel(lambda u: (ca.sin(u), ca.cos(u)), 1.2, (-1.0, 1.0)), "folds"),
        (
            lambda: CentrelineChannel(lambda u: (ca.sin(u), ca.cos(u)), -0.1, (-1.0, 1.0)),
            "half_width must be > 0",
        ),
        (lambda: EllipticChannel(200.0, 0.8, 1.0), "psi_deg must lie in"),
        (lambda: EllipticChannel(150.0, 0.8, 0.0), "aspect must lie in"),
        (
            lambda: ParametricChannel(lambda u: ca.sin(u), *_ring(1, 0.8)[1:], (-1, 1), (-1, 1), *_clamps()),
            "return \\(x, y\\)",
        ),
    ],
    ids=[
        "clamp-outside",
        "walls-cross",
        "self-intersection",
        "asymmetric-clamps",
        "rod-leaves",
        "arc-too-wide",
        "offset-folds",
        "negative-width",
        "psi-range",
        "aspect-range",
        "one-coordinate",
    ],
)
def test_bad_channels_are_named(make, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        make()


def test_wall_too_sharp_for_the_grid() -> None:
    ch = CentrelineChannel.arc(150.0, 0.3, 0.05)  # wall radius 0.25: 4x the circle's curvature
    ch.check_discretisation(32)
    with pytest.raises(ChannelError, match="too sharply curved for 4 shooting intervals"):
        ch.check_discretisation(4)


# -- TOML ----------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "channel",
    [
        CircularChannel.from_degrees(150.0, 0.8),
        EllipticChannel(150.0, 0.8, 1.1),
        CentrelineChannel.arc(150.0, 0.9, 0.1, narrowing={"at": 0.3, "depth": 0.5, "length": 0.2}),
    ],
    ids=["circular", "elliptic", "centreline-arc"],
)
def test_toml_round_trip(channel, tmp_path) -> None:
    path = tmp_path / "channel.toml"
    channel.save_toml(path)
    again = load_channel(path)
    assert type(again) is type(channel) and again.to_dict() == channel.to_dict()
    assert again.clamp_b == pytest.approx(channel.clamp_b) and again.s_b0 == pytest.approx(channel.s_b0)


def test_toml_example_of_the_issue(tmp_path) -> None:
    path = tmp_path / "ellipse.toml"
    path.write_text('kind = "elliptic"\npsi_deg = 150\neta = 0.8\naspect = 1.1\n')
    ch = load_channel(path)
    assert isinstance(ch, EllipticChannel) and ch.aspect == 1.1


@pytest.mark.parametrize(
    "text, match",
    [
        ('kind = "oval"\n', "unknown channel kind 'oval'"),
        ("psi_deg = 150\n", "needs a 'kind' key"),
        ('kind = "elliptic"\npsi_deg = 150\n', "needs eta"),
        ('kind = "elliptic"\npsi_deg = 150\neta = 0.8\nwidth = 2\n', "unknown width"),
        ('kind = "elliptic"\npsi_deg = 150\neta = 1.8\n', "eta must lie in"),
        ("kind = elliptic\n", "not valid TOML"),
    ],
)
def test_bad_toml_files(tmp_path, text: str, match: str) -> None:
    path = tmp_path / "c.toml"
    path.write_text(text)
    with pytest.raises(ChannelError, match=match) as exc:
        load_channel(path)
    assert str(path) in str(exc.value)


def test_binary_and_missing_toml(tmp_path) -> None:
    path = tmp_path / "c.toml"
    path.write_bytes(b"\x89PNG\r\n\x00\xff")
    with pytest.raises(ChannelError, match=r"not UTF-8 text \(byte 0x89 at 0\)"):
        load_channel(path)
    with pytest.raises(ChannelError, match="absent.toml' does not exist"):
        load_channel(tmp_path / "absent.toml")
    with pytest.raises(ChannelError, match="kind"):
        channel_from_dict({"psi_deg": 150})


@pytest.mark.slow
def test_users_own_walls_reproduce_the_built_in_ellipse() -> None:
    """The guide's worked example (docs/guide.md, "Channels"): the elliptic bend written by hand as a
    ParametricChannel (other coordinates, no NLP parameters) gives the built-in EllipticChannel's
    Delta_l_max."""
    from elastica_nlp import Friction, max_insertion

    b, half = 1.1, math.radians(75)
    th = math.atan2(b * math.sin(half), math.cos(half))
    ch = ParametricChannel(
        outer=lambda u: (ca.sin(u), b * ca.cos(u)),
        inner=lambda u: (0.8 * ca.sin(u), 0.8 * b * ca.cos(u)),
        outer_range=(-half, half),
        inner_range=(-half, half),
        clamp_a=(-0.9 * math.sin(half), 0.9 * b * math.cos(half), th),
        clamp_b=(0.9 * math.sin(half), 0.9 * b * math.cos(half), -th),
    )
    fr = Friction(0.5, 1.0)
    mine = max_insertion(ch, fr, dF=0.5)
    built_in = max_insertion(EllipticChannel(150.0, 0.8, b), fr, dF=0.5)
    assert mine.dl_max == pytest.approx(built_in.dl_max, abs=1e-9)
    assert [e.kind for e in mine.path.events] == [e.kind for e in built_in.path.events]


@pytest.mark.parametrize("aspect", [0.9, 1.1])
def test_screened_clearance_minima_are_the_exact_ones(aspect):
    """clearance_minima (the verification's screen) gives every group's smallest clearance, where
    it is and its neighbours as clearance() does, on point groups near, far from and through the
    walls; the screened values elsewhere are within the sample spacing of the exact ones."""
    from elastica_nlp.channels import EllipticChannel
    from elastica_nlp.model.inputs import Wall

    ch = EllipticChannel(150.0, 0.8, aspect)
    rng = np.random.default_rng(7)
    for w in (Wall.OUTER, Wall.INNER):
        g = ch.wall(w).sample(ch.p, 300)
        inward = np.stack([g.ty, -g.tx]) * (1.0 if w is Wall.OUTER else -1.0)
        groups = []
        for k in rng.integers(0, 300, size=30):
            t = np.linspace(-1.0, 1.0, int(rng.integers(5, 80)))
            idx = np.clip(k + (t * 30).astype(int), 0, 299)
            depth = rng.uniform(-0.01, 0.15) + rng.uniform(0.0, 0.05) * t**2  # some penetrate
            groups.append(g.point[:, idx] + inward[:, idx] * depth)
        ends = np.cumsum([q.shape[1] for q in groups])
        pts = np.concatenate(groups, axis=1)
        exact = ch.clearance(pts[0], pts[1], w)
        screened = ch.clearance_minima(pts[0], pts[1], w, ends)
        assert np.max(np.abs(screened - exact)) < 1e-3
        for a, b in zip(np.r_[0, ends[:-1]], ends, strict=True):
            e, s = exact[a:b], screened[a:b]
            j = int(np.argmin(s))
            assert s[j] == pytest.approx(e.min(), abs=1e-14) and s[j] == pytest.approx(e[j], abs=1e-14)
            for n in (j - 1, j + 1):
                if 0 <= n < b - a:
                    assert s[n] == pytest.approx(e[n], abs=1e-14)


# -- sampled centrelines: the spline as a lookup, the limits, round-off (issue 20, item 5) -----------
def _arc_points(n: int, turn: float = 0.0) -> np.ndarray:
    """n points of the centreline arc of the paper's circle (radius 0.9, psi = 150 deg), turned by
    ``turn`` [rad] about clamp A."""
    ph = np.radians(np.linspace(-75, 75, n))
    r, a = 0.9, math.radians(75)
    pts = np.c_[r * np.sin(ph) + r * math.sin(a), r * np.cos(ph) - r * math.cos(a)]
    c, s = math.cos(turn), math.sin(turn)
    return pts @ np.array([[c, s], [-s, c]])


def test_spline_lookup_is_scipys_piecewise_polynomial() -> None:
    """The bound spline and its first five derivatives against scipy's own PPoly evaluation: at the
    breaks, one rounding either side of them, between them and beyond the ends."""
    from scipy.interpolate import PPoly, make_interp_spline

    from elastica_nlp.channels.splines import PiecewisePolynomial, bind

    rng = np.random.default_rng(7)
    x = np.sort(np.r_[0.0, rng.uniform(0.0, 1.0, 300), 1.0])
    pp = [PPoly.from_spline(make_interp_spline(x, rng.standard_normal(x.size), k=5)) for _ in range(2)]
    spline = PiecewisePolynomial("test_spline", pp)
    u = ca.SX.sym("u")
    jet = [ca.vertcat(*spline(u))]
    for _ in range(5):
        jet.append(ca.jacobian(jet[-1], u))
    f = ca.Function("jet", [u], bind(jet, u, [spline]))
    brk = np.unique(pp[0].x)
    at = np.r_[brk, np.nextafter(brk, -np.inf), np.nextafter(brk, np.inf), rng.uniform(-0.1, 1.1, 500)]
    values = f.map(at.size)(at[None, :])
    for order, got in enumerate(values):
        want = np.stack([p.derivative(order)(at) if order else p(at) for p in pp])
        scale = np.max(np.abs(want))
        assert np.max(np.abs(np.asarray(got) - want)) <= 1e-12 * scale, order


def test_spline_graph_does_not_grow_with_the_points() -> None:
    """The wall's CasADi Function has as many instructions for 1000 points as for 25 (it grew with
    every point when the spline was a chain of if_else pieces: 500 points took minutes)."""
    few, many = (CentrelineChannel.from_points(_arc_points(n), 0.1) for n in (25, 1000))
    for side in (Wall.OUTER, Wall.INNER):
        assert many.wall(side)._f.n_instructions() == few.wall(side)._f.n_instructions()
    g = many.geometry(Wall.OUTER, np.linspace(0.1, 0.9, 9))
    assert g.kappa == pytest.approx(-1.0, abs=1e-6)  # the outer wall of the circle, radius 1


def test_clamp_b_on_a_chord_along_minus_x_does_not_depend_on_the_sign_of_a_rounding() -> None:
    """The centreline turned by 180 deg: B lies on the -x axis from A, and atan2 of the chord is +pi
    or -pi by the sign of B's y. Points 5.6e-16 apart were accepted and refused ("leaves the
    channel ... at s = -2.237", a negative arc length); both are the same channel."""
    pts = _arc_points(25, math.pi)
    got = []
    for dy in (5.6e-16, -5.6e-16):
        p = pts.copy()
        p[-1, 1] = dy
        got.append(CentrelineChannel.from_points(p, 0.1))
    plus, minus = got
    assert plus.s_b0 == pytest.approx(minus.s_b0, rel=1e-12)
    assert plus.clamp_threshold == pytest.approx(minus.clamp_threshold, rel=1e-12)
    circle = CircularChannel.from_degrees(150.0, 0.8)  # the 25 points interpolate its mid-line
    assert plus.s_b0 == pytest.approx(circle.s_b0, rel=1e-5)
    assert plus.clamp_threshold == pytest.approx(circle.clamp_threshold, rel=1e-5)


def test_a_straight_channel_is_a_channel() -> None:
    """Seven collinear points: the reference rod is the segment AB, clamp B carries no shear, so
    its threshold |P_B|/|Q_B| is infinite and B slips at once (it was a ZeroDivisionError)."""
    from elastica_nlp import Friction, max_insertion

    pts = np.c_[np.linspace(0.0, 2.0, 7), 0.5 * np.linspace(0.0, 2.0, 7)]
    ch = CentrelineChannel.from_points(pts, 0.1)
    assert ch.clamp_threshold == math.inf and ch.m0 == 0.0
    assert ch.s_b0 == pytest.approx(math.hypot(2.0, 1.0), rel=1e-12)
    r = max_insertion(ch, Friction(0.5, 1.0))
    assert r.outcome == "slips_at_once" and r.dl_max is None


@pytest.mark.parametrize(
    "points, half_width, smoothing, match",
    [
        (_arc_points(25), 0.1, math.nan, "smoothing must be a finite real number .* got nan"),
        (_arc_points(25), 0.1, -1.0, r"smoothing must lie in \[0, inf\)"),
        (_arc_points(25), 0.1, math.inf, "smoothing must be a finite real number"),
        (_arc_points(25), [[0.0, 0.1], [1.5, 0.1]], 0.0, r"t must lie in \[0, 1\].*1\.5"),
        (_arc_points(25), [[0.0, 0.1], [0.5, 0.1], [0.5, 0.1]], 0.0, "t must increase"),
        (_arc_points(25), [[0.0, 0.1], [1.0, -0.1]], 0.0, "h must be > 0"),
        (_arc_points(25), [[0.0, 0.1], [1.0, math.nan]], 0.0, "finite"),
        (_arc_points(25), [[0.0, 0.1]], 0.0, "at least two"),
        (np.r_[_arc_points(25)[:3], [[math.nan, 0.0]]], 0.1, 0.0, "finite coordinates"),
        (_arc_points(5), 0.1, 0.0, "6 <= n"),
        (1000.0 * _arc_points(25), 100.0, 0.0, "length .* must lie in .* divide coordinates in mm"),
        (np.r_[_arc_points(25)[:3], _arc_points(25)[2:]], 0.1, 0.0, "points 2 and 3"),
        (_arc_points(1500), 0.1, 0.0, "piece of .* shorter than 0.001"),
    ],
    ids=[
        "smoothing-nan",
        "smoothing-negative",
        "smoothing-inf",
        "profile-t-beyond-1",
        "profile-t-repeated",
        "profile-h-negative",
        "profile-nan",
        "profile-one-pair",
        "point-nan",
        "five-points",
        "points-in-mm",
        "repeated-point",
        "pieces-too-short",
    ],
)
def test_bad_centreline_points_are_one_line(points, half_width, smoothing, match) -> None:
    with pytest.raises(ValueError, match=match) as exc:
        CentrelineChannel.from_points(points, half_width, smoothing=smoothing)
    assert "\n" not in str(exc.value)


def test_too_many_points_are_refused_before_anything_is_built() -> None:
    from elastica_nlp.channels.curves import MAX_CENTRELINE_POINTS

    rows = [[0.0, 0.0]] * (MAX_CENTRELINE_POINTS + 1)  # not even distinct: the count is checked first
    with pytest.raises(ChannelError, match=f"at most {MAX_CENTRELINE_POINTS} points, got"):
        CentrelineChannel.from_points(rows, 0.1)
    with pytest.raises(ChannelError, match=f"at most {MAX_CENTRELINE_POINTS}"):
        CentrelineChannel.from_points(_arc_points(25), [[0.0, 0.1]] * (MAX_CENTRELINE_POINTS + 1))


@pytest.mark.parametrize("radius", [1e308, 1e-300, 2e3])
def test_arc_radius_is_bounded(radius: float) -> None:
    with pytest.raises(ValueError, match=r"radius must lie in \[0.001, 1000\]"):
        CentrelineChannel.arc(150.0, radius, 1e-4)


# -- what the stepper, the drivers and the reports ask of a channel (issue 16, item 8) --------------
@pytest.mark.parametrize(("psi_deg", "eta"), [(150.0, 0.8), (90.0, 0.5), (60.0, 0.9), (170.0, 0.3)])
def test_taut_string_closed_form_against_the_general_one(psi_deg: float, eta: float) -> None:
    """The circle's closed form of the taut string (the tangents to the inner circle, or the chord)
    against the general construction from the wall's 4001 samples, run on the same circle: the
    angles agree to the sampling (spacing ~1e-3 rad, a tangency error of its square)."""
    from elastica_nlp.channels.taut import taut_string

    ch = CircularChannel.from_degrees(psi_deg, eta)
    closed, general = ch.taut_string(), taut_string(ch)
    assert closed.route == general.route
    assert abs(closed.angle - general.angle) < 1e-6 and abs(closed.ratio - general.ratio) < 1e-6
    assert abs(closed.length - general.length) < 1e-9


def test_paper_fields_and_clamp_threshold_formula_only_on_the_circle() -> None:
    circle = CircularChannel.from_degrees(150.0, 0.8)
    assert circle.paper_fields == {"psi_deg": 150.0, "eta": 0.8}
    assert circle.clamp_threshold_formula == "cot(psi/2)"
    for other in (EllipticChannel(150.0, 0.8, 1.0), CentrelineChannel.arc(150.0, 0.9, 0.1)):
        assert other.paper_fields == {} and other.clamp_threshold_formula is None


def test_reference_is_force_free_where_the_clamps_mirror_each_other() -> None:
    """The built-in channels have mirrored clamps (their construction checks it); a pose of B that
    is not the mirror image of A's about AB has a loaded rod at Delta_l = 0."""
    for ch in (
        CircularChannel.from_degrees(150.0, 0.8),
        EllipticChannel(150.0, 0.8, 1.15),
        CentrelineChannel.arc(140.0, 0.9, 0.12, narrowing={"at": 0.3, "depth": 0.5, "length": 0.2}),
    ):
        assert ch.reference_is_force_free

    s_bend = CentrelineChannel.from_segments(
        start=(0.0, 0.0, 60.0),
        segments=[{"radius": 1.5, "turn_deg": -60}, {"radius": 1.2, "turn_deg": 120}],
        half_width=0.1,
    )
    assert not s_bend.reference_is_force_free and not s_bend.force_free_reference
