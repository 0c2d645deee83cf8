"""The shooting baseline on general walls (:mod:`elastica_nlp.mechanics.shooting`, issue 8 item 3).

Two kinds of reference, both independent of the general-wall code path:

* the paper's circle solved by the baseline's closed forms (capstan exponential, contact angle
  as wall parameter, eq. (25)-(43)), which the general path (unknown wall parameter u_C,
  tangency, the line contact integrated as an ODE) must reproduce when the channel is a circle
  built another way: an ellipse of aspect 1, a centreline arc of constant half-width, or the
  circle's own walls forced through the general path;
* closed forms and invariants on true ellipses (aspect 1.1 and 0.9): mirror symmetry, the free
  rod's force parallel to AB (so P_B/Q_B = cot(theta_A) = cot(psi/2)/aspect), the first
  integral M^2/2 - P of the frictionless rod, the generalised capstan law by quadrature, the
  force balance of the contact segment, q >= 0.

Channel psi = 150 deg, eta = 0.8 throughout. Starting guesses are rounded to three or four
digits from continuation runs (in F_A on the circle, then in the aspect ratio 1 -> 1.1 / 0.9 in
five steps), so every case exercises a real Newton solve. Tolerances: DOP853 at rtol 1e-12 and
Newton to a residual of 1e-10 make the solved values accurate to ~1e-10, so two solves of the
same state agree to :data:`TOL` = 1e-8.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
import pytest
from scipy.integrate import quad

from elastica_nlp.channels import CentrelineChannel, Channel, CircularChannel, EllipticChannel
from elastica_nlp.mechanics.shooting import VALUE_KEYS, line_contact_profile, rod_state, shoot
from elastica_nlp.model.inputs import Friction, Wall

PSI_DEG, ETA = 150.0, 0.8
CIRCLE = CircularChannel.from_degrees(PSI_DEG, ETA)
TOL = 1e-8


@dataclass(frozen=True)
class Pattern:
    """One equilibrium: a pattern, modes, input and a rounded starting guess (circle values).

    ``roll_from`` = (input, sliding mode): the state is rolling, reached by unloading a sliding
    state solved first at that input on the same channel, whose slip S is the reference (the
    slip's origin is each channel's own wall arc length, so it is never carried across).
    """

    contact: str
    wall: str | None
    wall_mode: str | None
    control: str
    value: float
    guess: dict = field(default_factory=dict)
    clamp_mode: str = "stick"
    mu_wall: float = 0.5
    mu_clamp: float = 1.0
    dl_B_ref: float = 0.0
    roll_from: tuple[float, str] | None = None


PATTERNS: dict[str, Pattern] = {
    "free-force-push": Pattern("none", None, None, "force", 0.3),
    "free-force-pull": Pattern("none", None, None, "force", -1.0),
    "free-disp-Bstuck": Pattern("none", None, None, "displacement", 0.05, dl_B_ref=0.02),
    "point-outer-frictionless": Pattern(
        "point", "outer", "slide+", "force", 1.0,
        {"M_A": -0.53, "Q_A": 1.28, "dl_A": 0.154, "s_C": 1.25, "R_C": 1.3, "T_C": 0.0}, mu_wall=0.0,
    ),
    "point-outer-slide+": Pattern(
        "point", "outer", "slide+", "force", 1.0,
        {"M_A": -0.52, "Q_A": 1.31, "dl_A": 0.151, "s_C": 1.21, "R_C": 0.93, "T_C": 0.46},
    ),
    "point-outer-roll": Pattern(
        "point", "outer", "roll", "force", 0.95,
        {"M_A": -0.52, "Q_A": 1.31, "dl_A": 0.151, "s_C": 1.21, "R_C": 0.93, "T_C": 0.46},
        roll_from=(1.0, "slide+"),
    ),
    "point-inner-slide-": Pattern(
        "point", "inner", "slide-", "force", -1.5,
        {"M_A": -1.9, "Q_A": -2.44, "dl_A": -0.137, "s_C": 1.09, "R_C": 1.29, "T_C": -0.65},
    ),
    "point-inner-roll": Pattern(
        "point", "inner", "roll", "force", -1.45,
        {"M_A": -1.9, "Q_A": -2.44, "dl_A": -0.137, "s_C": 1.09, "R_C": 1.29, "T_C": -0.65},
        roll_from=(-1.5, "slide-"),
    ),
    "point-outer-disp-Bstuck": Pattern(
        "point", "outer", "slide+", "displacement", 0.16,
        {"M_A": -0.45, "Q_A": 1.59, "F_A": 1.46, "s_C": 1.2, "R_C": 1.44, "T_C": 0.72}, dl_B_ref=0.005,
    ),
    "point-outer-disp-Bslip+": Pattern(
        "point", "outer", "slide+", "displacement", 0.166,
        {"M_A": -0.614, "Q_A": 0.951, "F_A": 0.464, "dl_B": 0.02, "s_C": 1.24, "R_C": 0.305, "T_C": 0.153},
        clamp_mode="slip+", mu_clamp=0.4,
    ),
    "line-outer-slide+": Pattern(
        "line", "outer", "slide+", "force", 3.0,
        {"M_A": -0.23, "Q_A": 2.46, "dl_A": 0.17, "s_C": 1.11, "theta_D": 0.03, "R_D": 1.1},
    ),
    "line-outer-roll": Pattern(
        "line", "outer", "roll", "force", 2.9,
        {"M_A": -0.23, "Q_A": 2.46, "dl_A": 0.17, "s_C": 1.11, "theta_D": 0.03, "R_D": 1.1},
        roll_from=(3.0, "slide+"),
    ),
    "line-inner-slide-": Pattern(
        "line", "inner", "slide-", "force", -5.0,
        {"M_A": -2.37, "Q_A": -5.54, "dl_A": -0.153, "s_C": 1.0, "theta_D": -0.007, "R_D": 1.9},
    ),
    "line-inner-roll": Pattern(
        "line", "inner", "roll", "force", -4.9,
        {"M_A": -2.37, "Q_A": -5.54, "dl_A": -0.153, "s_C": 1.0, "theta_D": -0.007, "R_D": 1.9},
        roll_from=(-5.0, "slide-"),
    ),
    "line-outer-disp-Bslip+": Pattern(
        "line", "outer", "slide+", "displacement", 0.2,
        {"M_A": -0.148, "Q_A": 2.77, "F_A": 3.63, "dl_B": 0.026, "s_C": 1.06, "theta_D": -0.016, "R_D": 1.22},
        clamp_mode="slip+",
    ),
    "line-inner-disp-Bslip-": Pattern(
        "line", "inner", "slide-", "displacement", -0.2,
        {"M_A": -3.13, "Q_A": -12.4, "F_A": -14.09, "dl_B": -0.032,
         "s_C": 0.82, "theta_D": -0.22, "R_D": 3.23},
        clamp_mode="slip-",
    ),
}  # fmt: skip

#: The circle built through the general-wall path, with the ``general`` flag to pass.
CIRCLES_GENERAL: dict[str, tuple[Channel, bool]] = {
    "ellipse-aspect1": (EllipticChannel(PSI_DEG, ETA, 1.0), False),
    "centreline-arc": (CentrelineChannel.arc(PSI_DEG, 0.5 * (1 + ETA), 0.5 * (1 - ETA)), False),
    "circle-walls-general": (CIRCLE, True),
}


def _solve(channel: Channel, pat: Pattern, *, general: bool = False, guess: dict | None = None):
    """Solve ``pat`` on ``channel`` (a rolling pattern after its sliding reference state)."""
    fr = Friction(mu_wall=pat.mu_wall, mu_clamp=pat.mu_clamp)
    kw = dict(contact=pat.contact, wall=pat.wall, clamp_mode=pat.clamp_mode, control=pat.control)
    guess = dict(pat.guess if guess is None else guess)
    slip_ref = 0.0
    if pat.roll_from is not None:
        value, mode = pat.roll_from
        ref = shoot(channel, fr, **kw, wall_mode=mode, value=value, guess=guess, general=general)
        assert ref.success, ref.message
        slip_ref, guess = ref.values["S"], ref.values
    return shoot(
        channel,
        fr,
        **kw,
        wall_mode=pat.wall_mode,
        value=pat.value,
        slip_ref=slip_ref,
        dl_B_ref=pat.dl_B_ref,
        guess=guess,
        general=general,
    )


@functools.cache
def _circle(name: str):
    sol = _solve(CIRCLE, PATTERNS[name])
    assert sol.success and "inadmissible" not in sol.message, f"{name}: {sol.message}"
    return sol


def test_circle_references_are_what_they_claim() -> None:
    """The reference states are admissible and in the mode named: rolling ones strictly inside
    the friction cone (|T/R| < mu_l), slipping clamps at their limit, stuck ones below it."""
    for name, pat in PATTERNS.items():
        v = _circle(name).values
        if pat.wall_mode == "roll":
            assert abs(v["mu"]) < pat.mu_wall - 1e-3, name
        if pat.clamp_mode == "stick":
            assert abs(v["P_B"]) < pat.mu_clamp * abs(v["Q_B"]), name
        else:
            assert v["dl_B"] != pytest.approx(0.0, abs=1e-3), name


@pytest.mark.parametrize("name", list(PATTERNS))
@pytest.mark.parametrize("channel_name", list(CIRCLES_GENERAL))
def test_general_path_reproduces_circle(channel_name: str, name: str) -> None:
    """Every pattern (free, point, line; both walls; rolling and sliding; B stuck and slipping;
    force and displacement control) on a circle built through the general path agrees with the
    circle's closed forms to 1e-8; the general path starts from the circle's rounded guess,
    which has no wall parameter (u_C is found by projection)."""
    channel, general = CIRCLES_GENERAL[channel_name]
    ref = _circle(name).values
    sol = _solve(channel, PATTERNS[name], general=general)
    assert sol.success, sol.message
    assert "inadmissible" not in sol.message, sol.message
    for key in (*VALUE_KEYS, "P_C", "P_D", "q_min"):
        a, b = ref[key], sol.values[key]
        if math.isnan(a):
            assert math.isnan(b), key
        else:
            assert b == pytest.approx(a, abs=TOL), key


# -- true ellipses ---------------------------------------------------------------------------------
ASPECTS = (1.1, 0.9)
# Frictionless symmetric contacts continued from the circle in the aspect ratio:
# (F_A, {aspect: guess}).
SYMMETRIC: dict[tuple[str, str], tuple[float, dict[float, dict]]] = {
    ("point", "outer"): (1.0, {
        1.1: {"M_A": -0.342, "Q_A": 1.462, "dl_A": 0.252,
              "s_C": 1.318, "u_C": 0.01, "R_C": 1.251, "T_C": 0.0},
        0.9: {"M_A": -0.755, "Q_A": 1.006, "dl_A": 0.067,
              "s_C": 1.196, "u_C": 0.01, "R_C": 1.343, "T_C": 0.0},
    }),
    ("point", "inner"): (-1.5, {
        1.1: {"M_A": -1.658, "Q_A": -1.842, "dl_A": -0.092,
              "s_C": 1.146, "u_C": 0.01, "R_C": 2.043, "T_C": 0.0},
        0.9: {"M_A": -2.133, "Q_A": -3.063, "dl_A": -0.177,
              "s_C": 1.074, "u_C": 0.01, "R_C": 1.127, "T_C": 0.0},
    }),
    ("line", "outer"): (2.5, {
        1.1: {"M_A": -0.107, "Q_A": 2.285, "dl_A": 0.273,
              "s_C": 1.174, "u_C": -0.155, "s_D": 1.483, "R_D": 1.49},
        0.9: {"M_A": -0.515, "Q_A": 2.011, "dl_A": 0.084,
              "s_C": 1.118, "u_C": -0.087, "s_D": 1.291, "R_D": 1.567},
    }),
    ("line", "inner"): (-5.0, {
        1.1: {"M_A": -2.129, "Q_A": -4.773, "dl_A": -0.112,
              "s_C": 1.021, "u_C": -0.143, "s_D": 1.25, "R_D": 2.622},
        0.9: {"M_A": -2.622, "Q_A": -6.405, "dl_A": -0.194,
              "s_C": 0.985, "u_C": -0.101, "s_D": 1.146, "R_D": 2.349},
    }),
}  # fmt: skip
# Sliding line contacts (mu_l = 0.5): (F_A, mode, {aspect: guess}).
SLIDING_LINE: dict[str, tuple[float, str, dict[float, dict]]] = {
    "outer": (3.0, "slide+", {
        1.1: {"M_A": -0.045, "Q_A": 2.515, "dl_A": 0.269,
              "s_C": 1.127, "u_C": -0.204, "s_D": 1.329, "R_D": 1.007},
        0.9: {"M_A": -0.445, "Q_A": 2.308, "dl_A": 0.081,
              "s_C": 1.074, "u_C": -0.132, "s_D": 1.171, "R_D": 1.155},
    }),
    "inner": (-5.0, "slide-", {
        1.1: {"M_A": -2.129, "Q_A": -4.773, "dl_A": -0.107,
              "s_C": 1.021, "u_C": -0.143, "s_D": 1.142, "R_D": 1.963},
        0.9: {"M_A": -2.622, "Q_A": -6.405, "dl_A": -0.191,
              "s_C": 0.985, "u_C": -0.101, "s_D": 1.06, "R_D": 1.788},
    }),
}  # fmt: skip


@functools.cache
def _ellipse(aspect: float) -> EllipticChannel:
    return EllipticChannel(PSI_DEG, ETA, aspect)


def _mirror_error(ch: Channel, v: dict[str, float], contact: str, wall: str | None) -> float:
    """Largest deviation from mirror symmetry about the bisector of AB (x = x_B/2): the point
    at s maps to the point at s_B - s with x -> x_B - x, y -> y, theta -> -theta, M -> M."""
    s_b = v["s_B"]
    s = np.linspace(0.0, s_b, 41)
    a = rod_state(ch, v, s, contact=contact, wall=wall)
    b = rod_state(ch, v, s_b - s, contact=contact, wall=wall)
    x_b = ch.clamp_b.x
    return float(np.max(np.abs([a[0] + b[0], a[1] + b[1] - x_b, a[2] - b[2], a[3] - b[3]])))


def _first_integral_residual(ch: Channel, v: dict[str, float], contact: str, wall: str | None) -> float:
    """(M^2/2 - P) at B minus at A. Constant along a frictionless rod: on a free segment
    (M^2/2)' = M M' = -M Q = P'; on a frictionless line contact P' = kappa_w kappa_w' =
    (M^2/2)'; P and M are continuous across frictionless concentrated forces."""
    m_b = rod_state(ch, v, np.array([v["s_B"]]), contact=contact, wall=wall)[3, 0]
    return (0.5 * m_b**2 - v["P_B"]) - (0.5 * v["M_A"] ** 2 - v["F_A"])


def _clearance_min(ch: Channel, v: dict[str, float], contact: str, wall: str | None) -> float:
    st = rod_state(ch, v, np.linspace(0.0, v["s_B"], 201), contact=contact, wall=wall)
    return float(min(np.min(ch.clearance(st[1], st[2], w)) for w in (Wall.OUTER, Wall.INNER)))


@pytest.mark.parametrize("aspect", ASPECTS)
@pytest.mark.parametrize("f_a", [-1.0, 0.3])
def test_free_rod_force_parallel_to_ab(aspect: float, f_a: float) -> None:
    """No contact on a symmetric ellipse: the mirror symmetry makes n parallel to AB (the x axis),
    so with theta_A = atan(aspect tan(psi/2)) the clamp angle relative to AB, Q_A = F_A tan(theta_A),
    P_B = F_A, Q_B = Q_A and P_B/Q_B = cot(theta_A) = cot(psi/2)/aspect: the clamp threshold of the
    ellipse (B slips at once for mu_B below it), also given by the channel's clamp_threshold."""
    ch = _ellipse(aspect)
    sol = shoot(ch, Friction(), contact="none", control="force", value=f_a)
    assert sol.success, sol.message
    v = sol.values
    th_a = math.atan(aspect * math.tan(math.radians(PSI_DEG) / 2))
    assert ch.clamp_a.theta == pytest.approx(th_a, abs=1e-14)
    fy = -(f_a * math.sin(th_a) - v["Q_A"] * math.cos(th_a))  # n = -(F_A t_A + Q_A nu_A)
    assert fy == pytest.approx(0.0, abs=TOL)
    assert v["P_B"] == pytest.approx(f_a, abs=TOL) and v["Q_B"] == pytest.approx(v["Q_A"], abs=TOL)
    threshold = 1.0 / (aspect * math.tan(math.radians(PSI_DEG) / 2))
    assert v["P_B"] / v["Q_B"] == pytest.approx(threshold, abs=TOL)
    assert ch.clamp_threshold == pytest.approx(threshold, abs=1e-12)
    assert _mirror_error(ch, v, "none", None) < TOL


@pytest.mark.parametrize("aspect", ASPECTS)
@pytest.mark.parametrize(("contact", "wall"), list(SYMMETRIC))
def test_frictionless_contact_is_symmetric_on_ellipse(contact: str, wall: str, aspect: float) -> None:
    """Frictionless point and line contacts on symmetric ellipses: the solution is mirror-
    symmetric about the bisector (a point contact at the wall's apex u_C = 0, s_C = s_B/2; a line
    contact with u_D = -u_C, theta_D = -theta_C, R_C = R_D, s_C + s_D = s_B), M^2/2 - P is
    conserved from A to B and the rod stays inside the channel. A point contact has
    sw (M_C - kappa_w) < 0 (the rod bends away from the wall it touches; the contact becomes a
    line where this reaches 0, docs/model.md, "Point contact on a general wall"). A line contact
    has M = kappa_w at C and D, lies on the wall, has the length w(u_D) - w(u_C) of the channel's
    own arc length, and carries P = P_C + (kappa_w^2 - kappa_C^2)/2 with q > 0."""
    ch = _ellipse(aspect)
    f_a, guesses = SYMMETRIC[(contact, wall)]
    sol = shoot(
        ch,
        Friction(mu_wall=0.0),
        contact=contact,
        wall=wall,
        wall_mode="slide+",
        control="force",
        value=f_a,
        guess=guesses[aspect],
    )
    assert sol.success and "inadmissible" not in sol.message, sol.message
    v = sol.values
    sw = Wall(wall).eps
    w = ch.wall(Wall(wall))
    assert v["R_C"] > 0 and v["T_C"] == pytest.approx(0.0, abs=1e-12)
    assert _mirror_error(ch, v, contact, wall) < TOL
    assert _first_integral_residual(ch, v, contact, wall) == pytest.approx(0.0, abs=TOL)
    assert _clearance_min(ch, v, contact, wall) > -1e-9
    g_c = w.geometry(v["u_C"], ch.p)
    if contact == "point":
        assert v["u_C"] == pytest.approx(0.0, abs=TOL)
        assert v["theta_C"] == pytest.approx(0.0, abs=TOL)
        assert v["s_C"] == pytest.approx(0.5 * v["s_B"], abs=TOL)
        m_c = rod_state(ch, v, np.array([v["s_C"]]), contact=contact, wall=wall)[3, 0]
        assert sw * (m_c - g_c.kappa[0]) < 0
        return
    assert v["u_D"] == pytest.approx(-v["u_C"], abs=TOL)
    assert v["theta_D"] == pytest.approx(-v["theta_C"], abs=TOL)
    assert v["R_D"] == pytest.approx(v["R_C"], abs=TOL)
    assert v["s_C"] + v["s_D"] == pytest.approx(v["s_B"], abs=TOL)
    length = w.arc(v["u_D"], ch.p)[0] - w.arc(v["u_C"], ch.p)[0]
    assert v["s_D"] - v["s_C"] == pytest.approx(length, abs=1e-10)
    g_d = w.geometry(v["u_D"], ch.p)
    m = rod_state(ch, v, np.array([v["s_C"], v["s_D"]]), contact=contact, wall=wall)[3]
    assert m == pytest.approx([g_c.kappa[0], g_d.kappa[0]], abs=TOL)
    s = np.linspace(v["s_C"], v["s_D"], 9)[1:-1]
    st = rod_state(ch, v, s, contact=contact, wall=wall)
    assert np.max(np.abs(ch.clearance(st[1], st[2], Wall(wall)))) < 1e-9  # on the wall
    p_ax, q, u = line_contact_profile(ch, v, s, wall=wall)
    kap = w.geometry(u, ch.p).kappa
    assert p_ax == pytest.approx(v["P_C"] + 0.5 * (kap**2 - g_c.kappa[0] ** 2), abs=TOL)
    assert np.all(q >= v["q_min"] - 1e-12) and v["q_min"] > 0


def _capstan_quadrature(ch: Channel, v: dict[str, float], wall: str) -> float:
    """P_D(L) from P_C(R) by the integrating factor of dP/ds = a P + b, a = k sw kappa_w =
    k sw theta', b = k sw kappa_w'' + kappa_w kappa_w':
    P_D = e^{k sw (theta_D - theta_C)} (P_C + int_C^D e^{-k sw (theta - theta_C)} b ds),
    the integral by adaptive quadrature over the wall parameter (ds = |r_w'| du). On the circle
    b = 0 and this is the exponential (35)."""
    w, p = ch.wall(Wall(wall)), ch.p
    k, sw, th_c = v["mu"], Wall(wall).eps, v["theta_C"]

    def integrand(u: float) -> float:
        g = w.geometry(u, p)
        th = th_c + math.remainder(math.atan2(g.ty[0], g.tx[0]) - th_c, 2 * math.pi)
        b = k * sw * g.ddkappa[0] + g.kappa[0] * g.dkappa[0]
        return math.exp(-k * sw * (th - th_c)) * b * g.speed[0]

    integral, _ = quad(integrand, v["u_C"], v["u_D"], epsabs=1e-13, epsrel=1e-13)
    return math.exp(k * sw * (v["theta_D"] - th_c)) * (v["P_C"] + integral)


@pytest.mark.parametrize("aspect", ASPECTS)
@pytest.mark.parametrize("wall", list(SLIDING_LINE))
def test_sliding_line_load_is_not_exponential_on_ellipse(wall: str, aspect: float) -> None:
    """Sliding line contact (mu_l = 0.5) on an ellipse: P_D follows the generalised capstan law
    (quadrature, to 1e-9), which differs from the circle's exponential P_C exp(-sw k (theta_C -
    theta_D)) by at least 1000 x that tolerance (Liu & Chen 2012, §3.3: on an elliptic channel q is
    "not exactly the same form as in Eq. (34)"); the normal load is positive everywhere and is not
    proportional to the exponential either; and the distributed and end forces balance the change
    of the internal force n = -P t - Q nu (Q = -kappa_w') across the contact."""
    ch = _ellipse(aspect)
    f_a, mode, guesses = SLIDING_LINE[wall]
    sol = shoot(
        ch,
        Friction(mu_wall=0.5),
        contact="line",
        wall=wall,
        wall_mode=mode,
        control="force",
        value=f_a,
        guess=guesses[aspect],
    )
    assert sol.success and "inadmissible" not in sol.message, sol.message
    v = sol.values
    sw, k = Wall(wall).eps, v["mu"]
    assert k == (0.5 if mode == "slide+" else -0.5)
    assert _clearance_min(ch, v, "line", wall) > -1e-9
    exponential = v["P_C"] * math.exp(-sw * k * (v["theta_C"] - v["theta_D"]))
    assert v["P_D"] == pytest.approx(_capstan_quadrature(ch, v, wall), abs=1e-9)
    assert abs(v["P_D"] - exponential) > 1e3 * 1e-9
    # the load along the contact (Gauss-Legendre nodes for the balance below)
    xi, om = np.polynomial.legendre.leggauss(40)
    half = 0.5 * (v["s_D"] - v["s_C"])
    s = v["s_C"] + half * (1 + xi)
    p_ax, q, _ = line_contact_profile(ch, v, s, wall=wall)
    th = rod_state(ch, v, s, contact="line", wall=wall)[0]
    assert np.all(q > 0) and v["q_min"] > 0 and np.min(q) >= v["q_min"] - 1e-12
    q_exp = q[0] * np.exp(-sw * k * (th[0] - th))  # q of the circle law, matched at the first node
    assert np.max(np.abs(q - q_exp)) > 1e3 * 1e-9
    # n(D-) - n(C+) = -int f ds, f = q (sw nu - k t)
    t = np.stack([np.cos(th), np.sin(th)])
    nu = np.stack([np.sin(th), -np.cos(th)])
    load = half * ((q * (sw * nu - k * t)) @ om)
    w = ch.wall(Wall(wall))
    ends = []
    for key_u, key_th, p_end in (("u_C", "theta_C", v["P_C"]), ("u_D", "theta_D", v["P_D"])):
        th_e, dk = v[key_th], w.geometry(v[key_u], ch.p).dkappa[0]
        ends.append(
            -p_end * np.array([math.cos(th_e), math.sin(th_e)])
            + dk * np.array([math.sin(th_e), -math.cos(th_e)])
        )
    assert ends[1] - ends[0] == pytest.approx(-load, abs=1e-9)


# -- arguments -------------------------------------------------------------------------------------
def test_bad_channel_and_profile_range_raise() -> None:
    """A channel that is not a Channel raises TypeError; a line-contact profile outside [s_C, s_D]
    raises ValueError naming the interval."""
    with pytest.raises(TypeError, match="Channel"):
        shoot(object(), Friction(), contact="none", control="force", value=0.0)
    v = _circle("line-outer-slide+").values
    with pytest.raises(ValueError, match=r"\[s_C, s_D\]"):
        line_contact_profile(CIRCLE, v, np.array([v["s_C"] - 0.01]), wall="outer")
