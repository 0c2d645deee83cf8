"""The NLP on a channel of varying wall curvature: the elliptic bend (issue 8).

EllipticChannel(psi_deg, eta, aspect): outer wall O + (-sin phi, b cos phi), inner wall
O + eta (-sin phi, b cos phi), clamps on the mid-curve; b = 1 is the paper's circle, reached
through the general wall code (wall parameter an unknown, tangency a constraint, the line contact
integrated along the wall) instead of the circle's closed forms. References: the shooting baseline
(its own general-wall code path, scipy), the circle, the derived clamp threshold, invariants.
psi = 150 deg, eta = 0.8, mu_B = 1 unless stated.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastica_nlp import CircularChannel, Friction, load_unload, max_insertion, sinusoid
from elastica_nlp.channels import EllipticChannel
from elastica_nlp.mechanics.shooting import VALUE_KEYS, WALL_KEYS, shoot_like

TOL = 1e-6  # NLP against shooting, relative above 1 (the verification tolerance)
FR = Friction(0.5, 1.0)


@pytest.fixture(scope="module")
def paths() -> dict:
    """Paths on the ellipses that together visit every pattern, wall and friction mode."""
    tall, flat = EllipticChannel(150.0, 0.8, 1.1), EllipticChannel(150.0, 0.8, 0.9)
    return {
        "push-1.1": load_unload(tall, FR, direction="push", dF=0.5),
        "pull-1.1": load_unload(tall, FR, direction="pull", dF=1.0),
        "sin-0.9": sinusoid(flat, FR, amplitude=0.3, cycles=1.0, steps_per_quarter=3),
    }


def _shoot_like(r):
    """Re-solve an NLP state by shooting, started 1e-3 relative + 1e-4 absolute away from it."""
    start = {
        k: r.values[k] * (1 + 1e-3) + 1e-4
        for k in VALUE_KEYS + ("u_C", "u_D")
        if math.isfinite(r.values.get(k, math.nan))
    }
    if r.pattern.contact.value == "line":
        start["L_CD"] = r.values["L_CD"]
    return shoot_like(r, {k: v for k, v in start.items() if k in VALUE_KEYS + WALL_KEYS})


def _key(r) -> tuple:
    return (r.pattern.contact.value, None if r.pattern.wall is None else r.pattern.wall.value,
            None if r.wall_mode is None else r.wall_mode.value, r.clamp_mode.value)  # fmt: skip


@pytest.mark.slow
def test_nlp_matches_shooting_on_every_pattern(paths) -> None:
    """One state of every (pattern, wall, wall mode, clamp mode) the paths reach, and every event
    point, re-solved by the independent shooting baseline: every unknown to 1e-6 (relative above 1)."""
    picked: dict[tuple, object] = {}
    for p in paths.values():
        for r in p.results[1:]:
            picked.setdefault(_key(r), r)
        for e in p.events:
            picked.setdefault(_key(e.result) + (e.kind,), e.result)
    kinds = {(k[0], k[1]) for k in picked}
    assert kinds >= {
        ("none", None),
        ("point", "outer"),
        ("point", "inner"),
        ("line", "outer"),
        ("line", "inner"),
    }
    modes = {k[2] for k in picked if k[0] != "none"}
    assert {"roll", "slide+", "slide-"} <= modes
    assert {"slip+", "slip-"} <= {k[3] for k in picked}
    failures = []
    for key, r in picked.items():
        sol = _shoot_like(r)
        if not sol.success:
            failures.append(f"{key}: shooting failed: {sol.message}")
            continue
        for k in VALUE_KEYS + ("u_C", "u_D"):
            a, b = r.values.get(k, math.nan), sol.values.get(k, math.nan)
            if k == "mu" and r.pattern.contact.value == "point" and not abs(sol.values["R_C"]) >= 1e-2:
                continue  # T/R at a vanishing R (the onset of a contact)
            if math.isnan(a) and math.isnan(b):
                continue
            err = abs(a - b) / max(1.0, abs(b))
            if not err <= TOL:
                failures.append(f"{key}: {k} NLP {a:.10g} shooting {b:.10g} ({err:.2e})")
    assert not failures, "\n".join(failures)


@pytest.mark.slow
def test_every_step_verified_with_invariants(paths) -> None:
    """Every returned equilibrium: verified, inside the channel along the whole rod, inside the
    friction cones, and q >= 0 along every line contact."""
    for name, p in paths.items():
        for r in p.results:
            ver = r.verification
            assert r.success, f"{name}: {r.message}"
            assert ver.clearance_outer >= -1e-6 and ver.clearance_inner >= -1e-6
            assert ver.margins["clamp_cone"] >= -1e-6 or r.clamp_mode.value != "stick"
            if "wall_cone" in ver.margins:
                assert ver.margins["wall_cone"] >= -1e-6
            if r.pattern.contact.value == "line":
                assert ver.margins["normal_load"] >= -1e-6
                assert ver.line_load is not None and np.min(ver.line_load[1]) >= -1e-6


@pytest.mark.slow
def test_line_contact_load_is_not_exponential(paths) -> None:
    """On the ellipse the sliding line contact's axial force does not follow the circle's capstan
    law P_D = P_C exp(-mu dtheta): the normal load depends on the varying curvature (docs/model.md,
    "Line contact on a general wall")."""
    lines = [
        r
        for r in paths["push-1.1"].results
        if r.pattern.contact.value == "line" and r.wall_mode.value == "slide+"
    ]
    r = max(lines, key=lambda r: r.values["L_CD"])  # the longest sliding contact
    assert r.values["L_CD"] > 0.1
    s, q = r.verification.line_load
    v = r.values
    dth = v["theta_C"] - v["theta_D"]
    # on a circle q is proportional to P, so q(D)/q(C) would be exp(-mu dtheta)
    ratio = q[-1] / q[0]
    assert abs(ratio - math.exp(-v["mu"] * dth)) > 1e-3
    assert np.all(q > 0)


def test_circle_through_the_general_path() -> None:
    """EllipticChannel(aspect = 1) is the paper's circle through the general wall code: the same
    maximal insertion as the circle's closed forms, to solver tolerance."""
    for direction in ("push", "pull"):
        a = max_insertion(CircularChannel.from_degrees(150.0, 0.8), FR, direction=direction, dF=0.5)
        b = max_insertion(EllipticChannel(150.0, 0.8, 1.0), FR, direction=direction, dF=0.5)
        assert b.dl_max == pytest.approx(a.dl_max, abs=1e-9)
        assert b.F_max == pytest.approx(a.F_max, abs=1e-7 * max(1.0, abs(a.F_max)))
        assert [e.kind for e in b.path.events] == [e.kind for e in a.path.events]
        for ea, eb in zip(a.path.events, b.path.events, strict=True):
            assert eb.input == pytest.approx(ea.input, abs=1e-8)


@pytest.mark.parametrize("aspect", [1.1, 0.9])
def test_clamp_threshold_on_the_ellipse(aspect: float) -> None:
    """The free rod's force is parallel to AB, so B slips at once below mu_B = cot(theta_A), theta_A
    the clamp's angle to AB: atan(b tan(psi/2)), i.e. cot(psi/2)/b (not cot(psi/2))."""
    ch = EllipticChannel(150.0, 0.8, aspect)
    threshold = 1.0 / (aspect * math.tan(math.radians(75.0)))
    assert ch.clamp_threshold == pytest.approx(threshold, rel=1e-12)
    below = max_insertion(ch, Friction(0.5, threshold - 2e-3), dF=0.5)
    above = max_insertion(ch, Friction(0.5, threshold + 2e-3), dF=0.5)
    assert below.dl_max is None and abs(below.F_max) < 1e-6
    assert above.dl_max is not None and above.dl_max > 0
    # cot(psi/2) itself is on the wrong side for one of the aspects
    circle = 1.0 / math.tan(math.radians(75.0))
    at_circle = max_insertion(ch, Friction(0.5, circle), dF=0.5)
    assert (at_circle.dl_max is not None) == (aspect > 1)


@pytest.mark.slow
def test_max_insertion_moves_with_the_room_on_each_side() -> None:
    """The reference rod (the arc through A and B tangent to the clamps) lies nearer the inner wall
    of a tall ellipse (b > 1) and nearer the outer wall of a flat one: more room to bulge outwards
    in compression, less to move inwards in tension, so Delta_l_max^(C) grows and ^(T) shrinks with b
    (docs/model.md, "Elliptic channel")."""
    circle = CircularChannel.from_degrees(150.0, 0.8)
    base = {d: max_insertion(circle, FR, direction=d).dl_max for d in ("push", "pull")}
    for aspect, sign in ((1.1, 1.0), (0.9, -1.0)):
        ch = EllipticChannel(150.0, 0.8, aspect)
        s = np.linspace(0.0, ch.s_b0, 201)
        st = ch.reference_shape(s)
        room_out = ch.clearance(st[1, 100], st[2, 100], "outer")
        room_in = ch.clearance(st[1, 100], st[2, 100], "inner")
        assert sign * (room_out - room_in) > 0
        push = max_insertion(ch, FR, direction="push").dl_max
        pull = max_insertion(ch, FR, direction="pull").dl_max
        assert sign * (push - base["push"]) > 0
        assert sign * (pull - base["pull"]) < 0
