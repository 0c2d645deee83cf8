"""Closed-form checks of the independent shooting baseline (:mod:`elastica_nlp.mechanics.shooting`).

All cases use the paper's channel psi = 150 deg, eta = 0.8 and mu_B = 1 (Liu & Chen 2012, §4).
Starting guesses are rounded to about three digits from a continuation run (first outer-wall
contact at F_A = 0.20596, first inner-wall contact at F_A = -0.36306, point -> line at
F_A = 1.6688 outer / -2.9064 inner for mu_l = 0), so every case exercises a real Newton solve.
Tolerances: the integrator runs at rtol 1e-12 and Newton to ~1e-11, so closed forms are
checked to 1e-9 ... 1e-8.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastica_nlp.channels import CircularChannel
from elastica_nlp.mechanics.shooting import VALUE_KEYS, WALL_KEYS, rod_state, shoot
from elastica_nlp.model.inputs import Friction, Wall

CH = CircularChannel.from_degrees(150.0, 0.8)
H = 0.5 * CH.psi
TOL = 1e-8

# (wall, F_A, guess) for frictionless symmetric point contacts
POINT_GUESS = {
    "outer": (1.0, {"M_A": -0.53, "Q_A": 1.28, "dl_A": 0.154, "s_C": 1.25, "R_C": 1.3, "T_C": 0.0}),
    "inner": (-1.5, {"M_A": -1.89, "Q_A": -2.41, "dl_A": -0.139, "s_C": 1.11, "R_C": 1.65, "T_C": 0.0}),
}
# (wall, F_A, guess) for frictionless symmetric line contacts
LINE_GUESS = {
    "outer": (2.5, {"M_A": -0.29, "Q_A": 2.2, "dl_A": 0.174, "s_C": 1.15, "theta_D": -0.11, "R_D": 1.5}),
    "inner": (-5.0, {"M_A": -2.37, "Q_A": -5.54, "dl_A": -0.157, "s_C": 1.0, "theta_D": -0.13, "R_D": 2.5}),
}


def _mirror_error(values: dict[str, float], contact: str, wall: Wall | None) -> float:
    """Largest deviation from mirror symmetry about the bisector x = (1+eta) sin(psi/2) / 2.

    Under the mirror the point at s maps to the point at s_B - s with x -> x_B - x, y -> y,
    theta -> -theta and M -> M.
    """
    s_b = values["s_B"]
    s = np.linspace(0.0, s_b, 41)
    a = rod_state(CH, values, s, contact=contact, wall=wall)
    b = rod_state(CH, values, s_b - s, contact=contact, wall=wall)
    x_b = CH.clamp_b.x
    return float(np.max(np.abs([a[0] + b[0], a[1] + b[1] - x_b, a[2] - b[2], a[3] - b[3]])))


def test_value_keys_and_initial_arc() -> None:
    """F_A = 0, no contact: the initial mid-radius arc, M_A = -2/(1+eta), Q_A = 0, dl_A = 0."""
    sol = shoot(CH, Friction(), contact="none", control="force", value=0.0)
    assert sol.success, sol.message
    assert set(sol.values) == set(VALUE_KEYS) | set(WALL_KEYS)
    v = sol.values
    assert v["M_A"] == pytest.approx(-2.0 / (1.0 + CH.eta), abs=1e-9)
    assert v["Q_A"] == pytest.approx(0.0, abs=1e-9)
    assert v["dl_A"] == pytest.approx(0.0, abs=1e-9)
    assert math.isnan(v["s_C"]) and math.isnan(v["mu"])


@pytest.mark.parametrize("f_a", [-1.0, -0.3, 0.1, 0.3])
def test_free_rod_symmetry(f_a: float) -> None:
    """No contact: symmetry makes n parallel to AB, so P_B/Q_B = cot(psi/2), Q_B = Q_A,
    P_B = F_A and Q_A = F_A tan(psi/2); displacement control at the force-control dl_A
    returns the same F_A (the map F_A -> dl_A is one-to-one on this branch).

    (F_A = +1.0 has no free solution: the free branch folds at F_A ~ 0.418, dl_A ~ 0.83.)
    """
    sol = shoot(CH, Friction(), contact="none", control="force", value=f_a)
    assert sol.success, sol.message
    v = sol.values
    assert v["P_B"] / v["Q_B"] == pytest.approx(1.0 / math.tan(H), abs=TOL)
    assert v["Q_B"] == pytest.approx(v["Q_A"], abs=TOL)
    assert v["P_B"] == pytest.approx(f_a, abs=TOL)
    assert v["Q_A"] == pytest.approx(f_a * math.tan(H), abs=TOL)
    back = shoot(CH, Friction(), contact="none", control="displacement", value=v["dl_A"])
    assert back.success, back.message
    assert back.values["F_A"] == pytest.approx(f_a, abs=TOL)
    assert back.values["M_A"] == pytest.approx(v["M_A"], abs=TOL)


@pytest.mark.parametrize("wall", ["outer", "inner"])
def test_frictionless_point_contact_is_symmetric(wall: str) -> None:
    """Frictionless point contact (outer wall under compression, inner wall under tension):
    theta_C = 0, s_C = s_B/2, T_C = 0, the shape is mirror-symmetric about the bisector, and
    the vertical force balance of the symmetric half gives R_C = -2 eps (Q_A cos(psi/2) -
    F_A sin(psi/2)) (n_y jumps by eps R_C at C from -eps R_C/2 to +eps R_C/2)."""
    f_a, guess = POINT_GUESS[wall]
    w = Wall(wall)
    sol = shoot(
        CH,
        Friction(mu_wall=0.0),
        contact="point",
        wall=w,
        wall_mode="slide+",
        control="force",
        value=f_a,
        guess=guess,
    )
    assert sol.success, sol.message
    v = sol.values
    assert v["R_C"] > 0 and "inadmissible" not in sol.message
    assert v["theta_C"] == pytest.approx(0.0, abs=TOL)
    assert v["s_C"] == pytest.approx(0.5 * v["s_B"], abs=TOL)
    assert v["T_C"] == pytest.approx(0.0, abs=1e-12)
    assert v["R_C"] == pytest.approx(-2 * w.eps * (v["Q_A"] * math.cos(H) - f_a * math.sin(H)), abs=TOL)
    assert v["P_B"] == pytest.approx(f_a, abs=TOL) and v["Q_B"] == pytest.approx(v["Q_A"], abs=TOL)
    assert _mirror_error(v, "point", w) < TOL


@pytest.mark.parametrize(
    ("contact", "wall", "mode", "f_a", "guess"),
    [
        (
            "point",
            "outer",
            "slide+",
            1.0,
            {"M_A": -0.52, "Q_A": 1.31, "dl_A": 0.151, "s_C": 1.21, "R_C": 0.93, "T_C": 0.46},
        ),
        (
            "point",
            "inner",
            "slide-",
            -1.5,
            {"M_A": -1.9, "Q_A": -2.44, "dl_A": -0.137, "s_C": 1.09, "R_C": 1.29, "T_C": -0.65},
        ),
        (
            "line",
            "outer",
            "slide+",
            3.0,
            {"M_A": -0.23, "Q_A": 2.46, "dl_A": 0.17, "s_C": 1.11, "theta_D": 0.03, "R_D": 1.1},
        ),
    ],
)
def test_rolling_reproduces_sliding(
    contact: str, wall: str, mode: str, f_a: float, guess: dict[str, float]
) -> None:
    """mu_l = 0.5. Rolling with S_(b) set to the slip S = dl_A - s_C - rho theta_C of a sliding
    solution at the same F_A solves the same equations with T/R = +-mu_l as the unknown ratio,
    so it must return that solution (docs/model.md, corrected eq. (18)); the sliding solution
    itself has T_C = +-mu_l R_C and, on a line, T_D = +-mu_l R_D."""
    w = Wall(wall)
    fr = Friction(mu_wall=0.5)
    slide = shoot(CH, fr, contact=contact, wall=w, wall_mode=mode, control="force", value=f_a, guess=guess)
    assert slide.success and "inadmissible" not in slide.message, slide.message
    v = slide.values
    sign = 1.0 if mode == "slide+" else -1.0
    assert v["T_C"] == pytest.approx(sign * 0.5 * v["R_C"], abs=TOL)
    if contact == "line":
        assert v["T_D"] == pytest.approx(sign * 0.5 * v["R_D"], abs=TOL)
    s = v["dl_A"] - v["s_C"] - CH.radius(w) * v["theta_C"]
    assert v["S"] == s
    roll = shoot(
        CH,
        fr,
        contact=contact,
        wall=w,
        wall_mode="roll",
        slip_ref=s,
        control="force",
        value=f_a,
        guess={**guess, "mu": 0.0, "T_C": 0.0},
    )
    assert roll.success, roll.message
    for key in ("M_A", "Q_A", "dl_A", "s_C", "theta_C", "R_C", "T_C", "mu", "P_B", "Q_B"):
        assert roll.values[key] == pytest.approx(v[key], abs=TOL), key


@pytest.mark.parametrize("wall", ["outer", "inner"])
def test_frictionless_line_contact_is_symmetric(wall: str) -> None:
    """Frictionless line contact beyond the point where M(s_C) reaches -1/rho: M = -1/rho at
    C and D (eq. (41)), R_C = R_D, theta_D = -theta_C, s_C + s_D = s_B, contact length
    s_D - s_C = rho (theta_C - theta_D) (eq. (43)) and a mirror-symmetric shape."""
    f_a, guess = LINE_GUESS[wall]
    w = Wall(wall)
    rho = CH.radius(w)
    sol = shoot(
        CH,
        Friction(mu_wall=0.0),
        contact="line",
        wall=w,
        wall_mode="slide+",
        control="force",
        value=f_a,
        guess=guess,
    )
    assert sol.success and "inadmissible" not in sol.message, sol.message
    v = sol.values
    m = rod_state(CH, v, np.array([v["s_C"], v["s_D"]]), contact="line", wall=w)[3]
    assert m == pytest.approx([-1.0 / rho, -1.0 / rho], abs=TOL)
    assert v["R_C"] > 0 and v["R_C"] == pytest.approx(v["R_D"], abs=TOL)
    assert v["theta_D"] == pytest.approx(-v["theta_C"], abs=TOL)
    assert v["s_C"] + v["s_D"] == pytest.approx(v["s_B"], abs=TOL)
    assert v["s_D"] - v["s_C"] == pytest.approx(rho * (v["theta_C"] - v["theta_D"]), abs=1e-12)
    assert _mirror_error(v, "line", w) < TOL
    assert _line_first_integral(v, w) == pytest.approx(0.0, abs=TOL)


def _line_first_integral(v: dict[str, float], w: Wall) -> float:
    """Residual of (M_A + 1/rho)^2 = 2 F_A (rho - R_m)/rho, R_m = (1+eta)/2, for a line contact.

    On the free segment A-C, n is constant, so M^2/2 - P is constant (d(n.t)/ds = -M n.n_r,
    M' = n.n_r) and M = M_O - (r - O) x n. At a point where the rod is tangent to a circle of
    radius R about O, (r - O) x n = R P. A lies on the mid-radius circle (R_m, P = F_A) and at C
    the rod is tangent to the wall (rho, M = -1/rho, P = P_C(L)); eliminating M_O and P_C(L)
    leaves this relation, whatever the friction beyond C.
    """
    rho = CH.radius(w)
    rhs = 2.0 * v["F_A"] * (rho - 0.5 * (1.0 + CH.eta)) / rho
    return (v["M_A"] + 1.0 / rho) ** 2 - rhs


@pytest.mark.parametrize(
    ("wall", "f_a", "f_new", "guess"),
    [
        (
            "outer",
            3.0,
            2.9,
            {"M_A": -0.23, "Q_A": 2.46, "dl_A": 0.17, "s_C": 1.11, "theta_D": 0.03, "R_D": 1.1},
        ),
        (
            "inner",
            -5.0,
            -4.9,
            {"M_A": -2.37, "Q_A": -5.54, "dl_A": -0.153, "s_C": 1.0, "theta_D": -0.007, "R_D": 1.9},
        ),
    ],
)
def test_rolling_line_contact_freezes_segment_db(
    wall: str, f_a: float, f_new: float, guess: dict[str, float]
) -> None:
    """mu_l = 0.5, unloading a sliding line contact into rolling (Section 3.4). With B stuck,
    S = dl_A - s_C - rho theta_C = (s_B - s_D) - rho theta_D - s_B0 by eq. (43), and s_B - s_D
    is fixed by theta_D (segment D-B: three end conditions for n and its length), so a fixed S
    fixes theta_D: the material from D to B stays at rest and theta_D, R_D, P_B, Q_B are
    unchanged, while |mu| < mu_l and the A-C first integral still holds."""
    w = Wall(wall)
    fr = Friction(mu_wall=0.5)
    mode = "slide+" if w is Wall.OUTER else "slide-"
    slide = shoot(CH, fr, contact="line", wall=w, wall_mode=mode, control="force", value=f_a, guess=guess)
    assert slide.success and "inadmissible" not in slide.message, slide.message
    v = slide.values
    assert _line_first_integral(v, w) == pytest.approx(0.0, abs=TOL)
    s = v["dl_A"] - v["s_C"] - CH.radius(w) * v["theta_C"]
    roll = shoot(
        CH, fr, contact="line", wall=w, wall_mode="roll", slip_ref=s, control="force", value=f_new, guess=v
    )
    assert roll.success and "inadmissible" not in roll.message, roll.message
    r = roll.values
    for key in ("theta_D", "R_D", "P_B", "Q_B"):
        assert r[key] == pytest.approx(v[key], abs=TOL), key
    assert r["s_B"] - r["s_D"] == pytest.approx(v["s_B"] - v["s_D"], abs=TOL)
    assert r["F_A"] != pytest.approx(v["F_A"])
    assert abs(r["mu"]) < 0.5
    assert _line_first_integral(r, w) == pytest.approx(0.0, abs=TOL)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"contact": "edge", "control": "force"}, "contact must be"),
        ({"contact": "point", "wall_mode": "roll", "control": "force"}, "needs a wall"),
        ({"contact": "point", "wall": "outer", "control": "force"}, "wall_mode"),
        ({"contact": "point", "wall": "middle", "wall_mode": "roll", "control": "force"}, "wall must be"),
        ({"contact": "none", "wall": "outer", "control": "force"}, "takes no wall"),
        ({"contact": "none", "control": "force", "clamp_mode": "slip+"}, "force control needs"),
        ({"contact": "none", "control": "speed"}, "control must be"),
        ({"contact": "none", "control": "force", "clamp_mode": "slide"}, "clamp_mode must be"),
        ({"contact": "none", "control": "force", "guess": {"F": 1.0}}, "unknown keys"),
    ],
)
def test_inconsistent_arguments_raise(kwargs: dict, match: str) -> None:
    """Bad mode strings and inconsistent combinations raise ValueError with a clear message."""
    with pytest.raises(ValueError, match=match):
        shoot(CH, Friction(), value=0.0, **kwargs)
