"""Centrelines from segments (issue 16, item 2): the exact offset walls against their closed forms,
the wall arc length against quadrature, the junctions, the checks, the TOML form; and the issue's
S-bend and the stenosis in a bend against the independent reference's vessels (tests/reference)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from reference import Narrowing, vessel_s_bend, vessel_stenosis
from reference.geometry import Channel as ReferenceChannel
from reference.geometry import Segment
from scipy.integrate import quad

from elastica_nlp.channels import CentrelineChannel, ChannelError, Wall, channel_from_dict, load_channel

S_SEGMENTS = [{"radius": 1.5, "turn_deg": -60}, {"radius": 1.2, "turn_deg": 120}]

#: the issue's TOML form of the S-bend, exactly
S_TOML = """kind = "centreline"
half_width = 0.1
[start]
x = 0.0
y = 0.0
heading_deg = 60.0
[[segments]]
radius = 1.5
turn_deg = -60.0
[[segments]]
radius = 1.2
turn_deg = 120.0
"""


@pytest.fixture(scope="module")
def s_bend() -> CentrelineChannel:
    return CentrelineChannel.from_segments(start=(0, 0, 60), segments=S_SEGMENTS, half_width=0.1)


# -- the issue's S and the stenosis against the independent reference ------------------------------
def test_the_s_bend_is_the_references(s_bend) -> None:
    """Clamp poses, L_ref, wall points and curvatures, and the gaps of points inside, near and
    beyond both walls agree with tests/reference's vessel_s_bend() to 1e-12 (its gaps are the
    normal-coordinate gaps h -/+ d, the Euclidean distance to a wall of constant half-width)."""
    ref = vessel_s_bend()
    for mine, theirs in ((s_bend.clamp_a, ref.clamp_a), (s_bend.clamp_b, ref.clamp_b)):
        assert (mine.x, mine.y, mine.theta) == pytest.approx((theirs.x, theirs.y, theirs.theta), abs=1e-12)
    assert s_bend.s_b0 == pytest.approx(ref.l_ref, abs=1e-12)
    rng = np.random.default_rng(16)
    u = rng.uniform(0.0, ref.channel.length, 60)
    for w, sw in ((Wall.LEFT, 1), (Wall.RIGHT, -1)):
        theirs = ref.channel.wall(u, sw)
        g = s_bend.geometry(w, u)
        assert np.abs(g.x - theirs[:, 0]).max() < 1e-12 and np.abs(g.y - theirs[:, 1]).max() < 1e-12
        assert np.abs(g.kappa - theirs[:, 4]).max() < 1e-12
    c = ref.channel.centre(u)
    d = rng.uniform(-0.13, 0.13, u.size)  # some points lie beyond a wall (negative gaps)
    pts = c[:, :2] + d[:, None] * np.stack([-np.sin(c[:, 2]), np.cos(c[:, 2])], axis=1)
    gaps = ref.channel.coords(pts)
    assert np.abs(s_bend.clearance(pts[:, 0], pts[:, 1], Wall.LEFT) - gaps[:, 2]).max() < 1e-12
    assert np.abs(s_bend.clearance(pts[:, 0], pts[:, 1], Wall.RIGHT) - gaps[:, 3]).max() < 1e-12


def test_the_stenosis_is_the_references() -> None:
    """CentrelineChannel.arc with the narrowing {at 0.5, depth 0.3, length 0.3} is
    vessel_stenosis(): the same clamps and L_ref (the mirrored arc's), and its walls at the
    parameter u = u_ref / R - psi/2 (the reference runs along the centreline's arc length u_ref)
    are the reference's to 1e-12."""
    ch = CentrelineChannel.arc(
        150, radius=0.9, half_width=0.1, narrowing={"at": 0.5, "depth": 0.3, "length": 0.3}
    )
    ref = vessel_stenosis()
    for mine, theirs in ((ch.clamp_a, ref.clamp_a), (ch.clamp_b, ref.clamp_b)):
        assert (mine.x, mine.y, mine.theta) == pytest.approx((theirs.x, theirs.y, theirs.theta), abs=1e-12)
    assert ch.s_b0 == pytest.approx(ref.l_ref, abs=1e-12) and ch.force_free_reference
    u_ref = np.linspace(0.0, ref.channel.length, 61)
    u = u_ref / 0.9 - math.radians(75)
    for w, sw in ((Wall.LEFT, 1), (Wall.RIGHT, -1)):
        theirs = ref.channel.wall(u_ref, sw)
        g = ch.geometry(w, u)
        assert np.abs(g.x - theirs[:, 0]).max() < 1e-12 and np.abs(g.y - theirs[:, 1]).max() < 1e-12


def test_a_narrowing_on_segments_is_the_references() -> None:
    """A narrowing on a segment centreline ({at, length} fractions of its length) gives the
    reference's offset walls (Narrowing in arc length) to 1e-12, and the wall speed is |r'(u)|."""
    ch = CentrelineChannel.from_segments(
        start=(0, 0, 60),
        segments=S_SEGMENTS,
        half_width=0.1,
        narrowing={"at": 0.4, "depth": 0.3, "length": 0.1},
    )
    length = ch.s_b0
    ref = ReferenceChannel(
        (0.0, 0.0),
        math.radians(60),
        tuple(Segment.arc(s["radius"], s["turn_deg"]) for s in S_SEGMENTS),
        0.1,
        (Narrowing(0.4 * length, 0.3, 0.1 * length),),
    )
    u = np.linspace(0.0, length, 81)
    for w, sw in ((Wall.LEFT, 1), (Wall.RIGHT, -1)):
        theirs = ref.wall(u, sw)
        g = ch.geometry(w, u)
        assert np.abs(np.stack([g.x, g.y]).T - theirs[:, :2]).max() < 1e-12
        assert np.abs(g.kappa - theirs[:, 4]).max() < 1e-10 and np.abs(g.speed - theirs[:, 7]).max() < 1e-12
    at = 0.4 * length  # the narrowest place: both gaps of the centreline point sum to 2 h (1 - depth)
    x, y, _ = ref.centre(np.array([at]))[0]
    assert ch.clearance(x, y, Wall.LEFT) + ch.clearance(x, y, Wall.RIGHT) == pytest.approx(
        0.2 * 0.7, abs=1e-12
    )


# -- the walls: exact offsets, their arc length, the junctions ---------------------------------------
def test_constant_width_walls_are_exact_arcs_and_lines() -> None:
    """A straight line, a left arc and a right arc with half-width h: on an arc of centre O and
    radius R the walls are the circles of radius R -+ h about O (the left one inside a left turn),
    with curvature +-1/(R -+ h) and no curvature derivative; along the line they are parallel lines
    at distance h; the CasADi and numpy evaluations agree to round-off."""
    h = 0.15
    ch = CentrelineChannel.from_segments(
        start=(0.3, -0.2, 20),
        segments=[{"length": 0.8}, {"radius": 1.0, "turn_deg": 70}, {"radius": 0.6, "turn_deg": -100}],
        half_width=h,
    )
    # the centres of the two arcs, from the segment ends by hand
    phi0 = math.radians(20)
    p1 = np.array([0.3, -0.2]) + 0.8 * np.array([math.cos(phi0), math.sin(phi0)])
    o1 = p1 + 1.0 * np.array([-math.sin(phi0), math.cos(phi0)])  # left turn: centre on the left
    phi1 = phi0 + math.radians(70)
    p2 = o1 + 1.0 * np.array([math.sin(phi1), -math.cos(phi1)])
    o2 = p2 - 0.6 * np.array([-math.sin(phi1), math.cos(phi1)])  # right turn: centre on the right
    u1, u2 = 0.8, 0.8 + math.radians(70)
    for w in (Wall.LEFT, Wall.RIGHT):
        sw = w.eps
        path = ch._outer._path
        line = np.linspace(0.0, u1, 7, endpoint=False)
        g = ch.geometry(w, line)
        dist = (np.stack([g.x, g.y]).T - np.array([0.3, -0.2])) @ np.array([-math.sin(phi0), math.cos(phi0)])
        assert dist == pytest.approx(np.full(line.size, sw * h), abs=1e-14)
        assert np.abs(g.kappa).max() < 1e-13
        for (lo, hi), centre, radius, k in (
            ((u1, u2), o1, 1.0 - sw * h, 1.0),
            ((u2, ch.s_b0), o2, 0.6 + sw * h, -1 / 0.6),
        ):
            uu = np.linspace(lo, hi, 9)[1:-1]
            g = ch.geometry(w, uu)
            assert np.hypot(g.x - centre[0], g.y - centre[1]) == pytest.approx(
                np.full(uu.size, radius), abs=1e-13
            )
            assert g.kappa == pytest.approx(np.full(uu.size, k / (1 - sw * h * k)), rel=1e-12)
            assert np.abs(g.dkappa).max() < 1e-9 and g.speed == pytest.approx(1 - sw * h * k, rel=1e-13)
            assert path.wall_point(uu, w) == pytest.approx(np.stack([g.x, g.y]), abs=1e-15)
    assert ch.wall(Wall.LEFT).junctions() == pytest.approx((u1, u2), abs=1e-15)


@pytest.mark.parametrize(
    "half_width, narrowing",
    [
        (0.1, None),
        ([[0.0, 0.1], [0.3, 0.07], [0.7, 0.12], [1.0, 0.09]], None),
        (0.1, {"at": 0.3, "depth": 0.5, "length": 0.08}),
    ],
    ids=["constant", "profile", "narrowing"],
)
def test_wall_arc_length_is_the_integral_of_its_speed(half_width, narrowing) -> None:
    """w(u), numeric and symbolic (the slip of a rolling contact), against adaptive quadrature of
    |r'(u)| between the junctions to 1e-11: exact across the jumps of the wall's curvature."""
    ch = CentrelineChannel.from_segments(
        start=(0, 0, 60), segments=[*S_SEGMENTS, {"length": 0.7}], half_width=half_width, narrowing=narrowing
    )
    us = ca.SX.sym("u")
    for w in (Wall.LEFT, Wall.RIGHT):
        wall = ch.wall(w)
        cuts = [0.0, *wall.junctions(), ch.s_b0]
        if isinstance(half_width, list):
            cuts = sorted(set(cuts) | {t * ch.s_b0 for t, _ in half_width})

        def speed(u, wall=wall):
            return float(wall.geometry(np.array([u]), ch.p, derivatives=False).speed[0])

        def exact(u, cuts=cuts, speed=speed):
            pts = [c for c in cuts if c < u] + [u]
            return sum(
                quad(speed, a, b, epsabs=1e-13, epsrel=1e-13, limit=200)[0]
                for a, b in zip(pts[:-1], pts[1:], strict=True)
            )

        u = np.array([0.3, 1.2, 1.5707963267948966, 2.4, 3.9, 4.5, ch.s_b0])
        want = np.array([exact(v) for v in u])
        assert wall.arc(u, ch.p) == pytest.approx(want, abs=1e-11)
        f = ca.Function("w", [us], [wall.arc_sx(us, ca.SX(0, 1))])
        assert np.array([float(f(v)) for v in u]) == pytest.approx(want, abs=1e-11)


def test_junctions_are_where_the_curvature_jumps() -> None:
    """Junctions between segments of different curvature only; the wall's curvature jumps there."""
    ch = CentrelineChannel.from_segments(
        start=(0, 0, 0),
        segments=[
            {"length": 0.5},
            {"length": 0.5},
            {"radius": 1, "turn_deg": 30},
            {"radius": 1, "turn_deg": 30},
            {"radius": 2, "turn_deg": 20},
        ],
        half_width=0.1,
    )
    j = ch.wall(Wall.RIGHT).junctions()
    assert j == pytest.approx((1.0, 1.0 + math.radians(60)), abs=1e-15)
    for u in j:
        k = ch.geometry(Wall.RIGHT, np.array([u - 1e-9, u + 1e-9])).kappa
        assert abs(k[1] - k[0]) > 0.2


# -- checks --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, match",
    [
        (
            dict(segments=[{"radius": 0.08, "turn_deg": 90}]),
            r"segments\[0\] folds the left wall: half-width x curvature = 1.25",
        ),
        (
            dict(segments=[{"length": 1}, {"radius": 0.1, "turn_deg": -45}]),
            r"segments\[1\] folds the right wall",
        ),
        (
            dict(segments=[{"radius": 0.5, "turn_deg": 60}], half_width=[[0, 0.1], [0.5, 0.6], [1, 0.1]]),
            "folds the left wall",
        ),
        (dict(segments=[{"length": 1}, {"radius": 0.5, "turn_deg": 270}, {"length": 2}]), "the walls cross"),
        (dict(segments=[{"radius": 1, "turn_deg": 0}]), r"segments\[0\]\.turn_deg must be nonzero"),
        (dict(segments=[{"radius": 1, "turn_deg": 400}]), "below 360"),
        (dict(segments=[{"radius": -1, "turn_deg": 40}]), r"segments\[0\]\.radius must be > 0"),
        (dict(segments=[{"length": 0}]), r"segments\[0\]\.length must be > 0"),
        (
            dict(segments=[{"radius": 1, "turn": 40}]),
            r"segments\[0\] must be a table with radius and turn_deg",
        ),
        (dict(segments=[]), "1 to 200 of them, got 0"),
        (dict(segments=[{"length": 1}], half_width=-0.1), "half_width must be > 0"),
        (dict(segments=[{"length": 1}], half_width=[[0, 0.1], [0.8, 0.1]]), "t increasing from 0 to 1"),
        (
            dict(segments=[{"length": 1}], narrowing={"at": 1.5, "depth": 0.3, "length": 0.1}),
            r"narrowing\.at must lie in \[0, 1\]",
        ),
        (
            dict(segments=[{"length": 1}], narrowing={"at": 0.5, "depth": 1.0, "length": 0.1}),
            r"narrowing\.depth",
        ),
        (dict(start=(0, 0), segments=[{"length": 1}]), r"start must be \(x, y, heading_deg\)"),
    ],
)
def test_bad_segment_lists_are_named(kwargs, match) -> None:
    args = {"start": (0, 0, 0), "half_width": 0.1, **kwargs}
    with pytest.raises(ChannelError, match=match) as exc:
        CentrelineChannel.from_segments(**args)
    assert "\n" not in str(exc.value)


# -- the TOML form ---------------------------------------------------------------------------------------
def test_the_issues_toml_loads_and_is_written_back(tmp_path, s_bend) -> None:
    """The issue's text loads as the S-bend, and save_toml writes that text back, byte for byte."""
    path = tmp_path / "s.toml"
    path.write_text(S_TOML)
    ch = load_channel(path)
    assert ch.to_dict() == s_bend.to_dict() and ch.s_b0 == s_bend.s_b0 and ch.clamp_b == s_bend.clamp_b
    again = tmp_path / "again.toml"
    ch.save_toml(again)
    assert again.read_text() == S_TOML


def test_toml_round_trip_with_a_profile_and_a_narrowing(tmp_path) -> None:
    ch = CentrelineChannel.from_segments(
        start=(0.5, -1, 10),
        segments=[{"length": 0.5}, {"radius": 1, "turn_deg": 45}],
        half_width=[[0, 0.1], [0.5, 0.08], [1, 0.1]],
        narrowing={"at": 0.6, "depth": 0.3, "length": 0.1},
    )
    ch.save_toml(tmp_path / "c.toml")
    again = load_channel(tmp_path / "c.toml")
    assert again.to_dict() == ch.to_dict() and again.family() == ch.family()
    u = np.linspace(0, ch.s_b0, 11)
    assert again.geometry(Wall.LEFT, u).x == pytest.approx(ch.geometry(Wall.LEFT, u).x, abs=0)


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda d: d.pop("start"), "a centreline channel needs start"),
        (lambda d: d["start"].pop("heading_deg"), "start must be a table with x, y and heading_deg"),
        (lambda d: d["start"].update(x="0"), r"start\.x must be a finite real number"),
        (lambda d: d.update(segments={"radius": 1}), "segments must be a list of tables"),
        (
            lambda d: d["segments"].append({"length": 1, "radius": 2}),
            r"segments\[2\] must be a table with radius",
        ),
        (
            lambda d: d["segments"][1].update(turn_deg=True),
            r"segments\[1\]\.turn_deg must be a finite real number",
        ),
        (lambda d: d.update(segments=[{"length": 1}] * 201), "1 to 200 of them, got 201"),
        (lambda d: d.update(narrowing={"at": 0.5}), "narrowing must be a table with at, depth and length"),
        (lambda d: d.update(points=[[0, 0]] * 6), "unknown points"),
    ],
)
def test_bad_segment_descriptions_are_named(change, match) -> None:
    d = {"kind": "centreline", "half_width": 0.1, "start": {"x": 0.0, "y": 0.0, "heading_deg": 60.0},
         "segments": [dict(s) for s in S_SEGMENTS]}  # fmt: skip
    change(d)
    with pytest.raises(ChannelError, match=match) as exc:
        channel_from_dict(d)
    assert "\n" not in str(exc.value)
