"""Independent shooting baseline: the paper's own method (Liu & Chen 2012, Section 3).

Each contact pattern is solved by integrating the planar elastica equations (6)-(9) segment by
segment with :func:`scipy.integrate.solve_ivp` (DOP853) and driving the boundary, contact and
friction conditions to zero with :func:`scipy.optimize.root`. Sign conventions are those of
``docs/model.md``: ``n = (Fx, Fy)`` is the force of the distal part on the proximal part,
``P = -n . t``, ``Q = -n . n_r``, ``n_r(theta) = (sin theta, -cos theta)``, and the wall pushes
along ``eps * n_r``. This module deliberately imports nothing from the package except
:mod:`elastica_nlp.inputs` (and the argument checks it uses), so that it stays an independent
reference for the NLP solver.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import root

from elastica_nlp._validate import check_instance
from elastica_nlp.inputs import CircularChannel, Friction, Wall, check_finite

__all__ = ["ShootingSolution", "shoot", "rod_state", "VALUE_KEYS"]

RTOL, ATOL = 1e-12, 1e-13
#: Largest max-abs residual accepted as converged (the Newton target is ~1e-11).
RESIDUAL_TOL = 1e-10

VALUE_KEYS: tuple[str, ...] = tuple(
    "M_A Q_A F_A dl_A dl_B s_B P_B Q_B s_C theta_C R_C T_C s_D theta_D R_D T_D mu".split()
)
_CONTACTS = ("none", "point", "line")
_WALL_MODES = ("roll", "slide+", "slide-")
_CLAMP_MODES = ("stick", "slip+", "slip-")
_CONTROLS = ("force", "displacement")


@dataclass(frozen=True)
class ShootingSolution:
    """Result of :func:`shoot`.

    Attributes
    ----------
    values : dict[str, float]
        All keys of :data:`VALUE_KEYS`; ``nan`` where a quantity does not apply to the pattern.
    success : bool
        True if Newton converged to ``residual <= RESIDUAL_TOL``.
    residual : float
        Max abs residual of the equations solved [-].
    message : str
        Solver message, plus warnings on physically inadmissible values (e.g. ``R_C < 0``).
    """

    values: dict[str, float]
    success: bool
    residual: float
    message: str


class _Case(NamedTuple):
    """Everything that selects the equations of one solve, besides the unknowns."""

    contact: str
    wall: Wall | None
    wall_mode: str | None
    clamp_mode: str
    slip_ref: float
    dl_B_ref: float


def _t(th: float) -> np.ndarray:
    return np.array([math.cos(th), math.sin(th)])


def _nr(th: float) -> np.ndarray:
    return np.array([math.sin(th), -math.cos(th)])


def _rhs(_s: float, z: np.ndarray, fx: float, fy: float) -> list[float]:
    """Eqs. (6)-(9): z = (theta, x, y, M), n = (fx, fy) constant on the segment."""
    th, m = z[0], z[3]
    return [m, math.cos(th), math.sin(th), fx * math.sin(th) - fy * math.cos(th)]


def _integrate(
    z0: np.ndarray, s0: float, s1: float, n: np.ndarray, s_eval: np.ndarray | None = None
) -> np.ndarray:
    """Integrate one free segment from s0 to s1 (either direction); return the end state
    (or the states at ``s_eval``, shape (4, k))."""
    if s1 == s0:
        z0 = np.asarray(z0, float)
        return z0 if s_eval is None else np.repeat(z0[:, None], len(s_eval), 1)
    sol = solve_ivp(
        _rhs,
        (s0, s1),
        z0,
        method="DOP853",
        rtol=RTOL,
        atol=ATOL,
        args=(float(n[0]), float(n[1])),
        t_eval=s_eval,
    )
    return sol.y[:, -1] if s_eval is None else sol.y


def _unknowns(contact: str, wall_mode: str | None, clamp_mode: str, control: str) -> list[str]:
    names = ["M_A", "Q_A", "dl_A" if control == "force" else "F_A"]
    if contact == "point":
        names += ["s_C", "R_C", "T_C"]
    elif contact == "line":
        names += ["s_C", "theta_D", "R_D"] + (["mu"] if wall_mode == "roll" else [])
    if clamp_mode != "stick":
        names.append("dl_B")
    return names


def _evaluate(
    ch: CircularChannel, fr: Friction, p: dict[str, float], case: _Case, s_eval: np.ndarray | None = None
) -> tuple[np.ndarray, dict[str, float], list]:
    """Shoot once with the full parameter set ``p``.

    Returns the residual vector, the derived values, and (if ``s_eval`` is given) a list of
    ``(s_array, states)`` pieces of the rod state sampled at ``s_eval``.
    """
    contact, wall, wall_mode, clamp_mode, slip_ref, _ = case
    h = 0.5 * ch.psi
    xb, _ = ch.clamp_b
    ox, oy = ch.centre
    v = {k: math.nan for k in VALUE_KEYS}
    v.update({k: p[k] for k in ("M_A", "Q_A", "F_A", "dl_A", "dl_B")})
    s_b = ch.s_b0 + p["dl_A"] - p["dl_B"]
    v["s_B"] = s_b
    # First segment: n = -f_A, f_A = F_A t(psi/2) + Q_A n_r(psi/2) (eq. 2-3, 23-24).
    n = -(p["F_A"] * _t(h) + p["Q_A"] * _nr(h))
    z = np.array([h, 0.0, 0.0, p["M_A"]])
    pieces: list = []

    def seg(z0: np.ndarray, s0: float, s1: float, n: np.ndarray) -> np.ndarray:
        if s_eval is None:
            return _integrate(z0, s0, s1, n)
        lo, hi = min(s0, s1), max(s0, s1)
        sel = s_eval[(s_eval >= lo) & (s_eval <= hi)]
        pts = np.unique(np.concatenate([[s0, s1], sel]))
        pts = pts if s1 >= s0 else pts[::-1]
        ys = _integrate(z0, s0, s1, n, pts)
        pieces.append((pts, ys))
        return ys[:, -1]

    res: list[float] = []
    if contact == "none":
        z = seg(z, 0.0, s_b, n)
    else:
        eps, rho = wall.eps, ch.radius(wall)

        def w(phi: float) -> np.ndarray:  # wall point W(phi) = O + rho(-sin phi, cos phi)
            return np.array([ox - rho * math.sin(phi), oy + rho * math.cos(phi)])

        s_c = p["s_C"]
        z = seg(z, 0.0, s_c, n)
        th_c = float(z[0])
        res += list(z[1:3] - w(th_c))  # eq. (16)-(17) / (39)-(40)
        v.update(s_C=s_c, theta_C=th_c)
        slip = p["dl_A"] - s_c - rho * th_c  # accumulated forward slip, docs/model.md
        if contact == "point":
            r_c, t_c = p["R_C"], p["T_C"]
            n = n - (eps * r_c * _nr(th_c) - t_c * _t(th_c))  # jump -f_C at C
            v.update(R_C=r_c, T_C=t_c, mu=t_c / r_c if r_c != 0 else math.nan)
            z = seg(z, s_c, s_b, n)
            if wall_mode == "roll":
                res.append(slip - slip_ref)
            else:
                res.append(t_c - (1 if wall_mode == "slide+" else -1) * fr.mu_wall * r_c)
        else:
            mu = p["mu"] if wall_mode == "roll" else (1 if wall_mode == "slide+" else -1) * fr.mu_wall
            th_d, r_d = p["theta_D"], p["R_D"]
            res.append(z[3] + 1.0 / rho)  # eq. (41): M = -1/rho at C
            p_cl = -float(n @ _t(th_c))
            r_c = eps * float(n @ _nr(th_c))  # R_C = -eps Q_C(L), Q = -n . n_r (eq. 27)
            t_c, t_d = mu * r_c, mu * r_d
            p_cr = p_cl - t_c  # eq. (28)
            p_dl = p_cr * math.exp(-eps * mu * (th_c - th_d))  # capstan, eq. (35)
            p_dr = p_dl - t_d  # eq. (36)
            n = -p_dr * _t(th_d) - eps * r_d * _nr(th_d)  # eq. (37)-(38), Q_D(R) = eps R_D
            s_d = s_c + rho * (th_c - th_d)  # eq. (43)
            v.update(R_C=r_c, T_C=t_c, s_D=s_d, theta_D=th_d, R_D=r_d, T_D=t_d, mu=mu)
            if s_eval is not None:
                sel = s_eval[(s_eval > s_c) & (s_eval < s_d)]
                ths = th_c - (sel - s_c) / rho
                arc = np.array(
                    [ths, ox - rho * np.sin(ths), oy + rho * np.cos(ths), np.full_like(ths, -1.0 / rho)]
                )
                pieces.append((sel, arc))
            z = seg(np.array([th_d, *w(th_d), -1.0 / rho]), s_d, s_b, n)
            if wall_mode == "roll":
                res.append(slip - slip_ref)
    res += [z[1] - xb, z[2], z[0] + h]  # eq. (13)-(15)
    p_b = -float(n @ _t(-h))
    q_b = float(n @ _nr(-h))
    v.update(P_B=p_b, Q_B=q_b)
    if clamp_mode == "slip+":
        res.append(p_b - fr.mu_clamp * abs(q_b))
    elif clamp_mode == "slip-":
        res.append(p_b + fr.mu_clamp * abs(q_b))
    return np.array(res), v, pieces


def _defaults(ch: CircularChannel, fr: Friction, case: _Case, f_a: float, given: dict) -> dict[str, float]:
    """Starting values for unknowns missing from ``given``: the initial mid-radius arc with the
    symmetric free relation Q_A = F_A tan(psi/2), a contact near the bisector; a point-contact
    guess (theta_C, R_C given, no theta_D) is opened into a short line contact."""
    rho = ch.radius(case.wall) if case.wall is not None else 1.0
    sign = {"slide+": 1.0, "slide-": -1.0}.get(case.wall_mode or "", 0.0)
    r_c = given.get("R_C", 0.1)
    d = dict(M_A=ch.m0, Q_A=f_a * math.tan(0.5 * ch.psi), F_A=0.0, dl_A=0.0, R_C=r_c, R_D=0.5 * r_c)
    d.update(T_C=sign * fr.mu_wall * r_c, mu=sign * fr.mu_wall)
    d["s_C"] = 0.5 * ch.s_b0 - (0.05 * rho if case.contact == "line" else 0.0)
    d["theta_D"] = given["theta_C"] - 0.01 if "theta_C" in given else -0.05
    return d


def _check_args(
    contact: str, wall: Wall | str | None, wall_mode: str | None, clamp_mode: str, control: str
) -> Wall | None:
    if contact not in _CONTACTS:
        raise ValueError(f"contact must be one of {_CONTACTS}, got {contact!r}")
    if clamp_mode not in _CLAMP_MODES:
        raise ValueError(f"clamp_mode must be one of {_CLAMP_MODES}, got {clamp_mode!r}")
    if control not in _CONTROLS:
        raise ValueError(f"control must be one of {_CONTROLS}, got {control!r}")
    if control == "force" and clamp_mode != "stick":
        raise ValueError(
            f"force control needs clamp_mode 'stick' (a slipping clamp fixes F_A), got {clamp_mode!r}"
        )
    if contact == "none":
        if wall is not None or wall_mode is not None:
            raise ValueError(
                f"contact 'none' takes no wall/wall_mode, got wall={wall!r}, wall_mode={wall_mode!r}"
            )
        return None
    if wall is None:
        raise ValueError(f"contact {contact!r} needs a wall ('outer' or 'inner'), got None")
    try:
        wall = Wall(wall)
    except ValueError:
        raise ValueError(f"wall must be 'outer' or 'inner', got {wall!r}") from None
    if wall_mode not in _WALL_MODES:
        raise ValueError(f"contact {contact!r} needs wall_mode in {_WALL_MODES}, got {wall_mode!r}")
    return wall


def shoot(
    channel: CircularChannel,
    friction: Friction,
    *,
    contact: str,
    wall: Wall | None = None,
    wall_mode: str | None = None,
    clamp_mode: str = "stick",
    control: str,
    value: float,
    slip_ref: float = 0.0,
    dl_B_ref: float = 0.0,
    guess: dict[str, float] | None = None,
) -> ShootingSolution:
    """Solve one equilibrium of the elastica in the channel by shooting (Liu & Chen 2012, §3).

    Parameters
    ----------
    channel, friction : CircularChannel, Friction
        Geometry (psi [rad], eta [-]) and Coulomb coefficients mu_wall, mu_clamp [-].
    contact : {"none", "point", "line"}
        Contact pattern: free rod (§3.1 without C), point contact at C (§3.1-3.2), or line
        contact C-D (§3.3-3.4).
    wall : Wall, optional
        Wall touched (required for a contact); eps = +1 outer (rho = 1), -1 inner (rho = eta).
    wall_mode : {"roll", "slide+", "slide-"}, optional
        Wall friction law: rolling, S = slip_ref with S = dl_A - s_C - rho theta_C
        (eq. (18) as corrected in docs/model.md), or sliding forwards/backwards with
        T = +mu_wall R / T = -mu_wall R (eq. (19)-(22)).
    clamp_mode : {"stick", "slip+", "slip-"}
        Clamp B law: dl_B = dl_B_ref, or P_B = +mu_clamp |Q_B| / P_B = -mu_clamp |Q_B|.
    control : {"force", "displacement"}
        Whether ``value`` is F_A [EI/r_o^2] or Delta_l_A [r_o]. Force control needs "stick".
    value : float
        The controlled input.
    slip_ref : float
        Wall slip S_(b) at the previous step [r_o] (used by "roll").
    dl_B_ref : float
        Delta_l_B at the previous step [r_o] (used by "stick").
    guess : dict[str, float], optional
        Starting values by the keys of :data:`VALUE_KEYS` (e.g. a previous ``values``); keys
        that are missing or ``nan`` get defaults from the initial arc.

    Returns
    -------
    ShootingSolution
        Values, convergence flag, max abs residual and message.

    Raises
    ------
    ValueError
        On unknown mode strings, a missing wall, or a slipping clamp under force control.
    """
    check_instance("channel", channel, CircularChannel, "e.g. CircularChannel.from_degrees(150, 0.8)")
    check_instance("friction", friction, Friction, "e.g. Friction(mu_wall=0.5, mu_clamp=1.0)")
    if guess is not None:
        check_instance("guess", guess, dict, "values by name, e.g. a previous ShootingSolution.values")
    wall = _check_args(contact, wall, wall_mode, clamp_mode, control)
    value = check_finite("value", value, "EI/r_o^2 (force) or r_o (displacement)")
    slip_ref = check_finite("slip_ref", slip_ref, "r_o")
    dl_B_ref = check_finite("dl_B_ref", dl_B_ref, "r_o")
    guess = dict(guess or {})
    bad = set(guess) - set(VALUE_KEYS)
    if bad:
        raise ValueError(f"guess has unknown keys {sorted(bad)}; expected a subset of {VALUE_KEYS}")
    given = {k: float(g) for k, g in guess.items() if g is not None and math.isfinite(g)}
    case = _Case(contact, wall, wall_mode, clamp_mode, slip_ref, dl_B_ref)
    f_a = value if control == "force" else given.get("F_A", 0.0)
    start = _defaults(channel, friction, case, f_a, given)
    start.update(given)
    fixed = {"dl_B": dl_B_ref, ("F_A" if control == "force" else "dl_A"): value}
    names = _unknowns(contact, wall_mode, clamp_mode, control)
    start.update({k: x for k, x in fixed.items() if k not in names})
    x0 = np.array([start.get(k, 0.0) for k in names])

    def params(x: np.ndarray) -> dict[str, float]:
        p = dict(start)
        p.update(zip(names, map(float, x), strict=True))
        return p

    def fun(x: np.ndarray) -> np.ndarray:
        return _evaluate(channel, friction, params(x), case)[0]

    best, best_res, msg = x0, math.inf, ""
    solvers: list[tuple[str, dict]] = [
        ("hybr", {"xtol": 1e-14, "maxfev": 400 * (len(x0) + 1)}),
        ("lm", {"xtol": 1e-15, "ftol": 1e-15, "maxiter": 2000}),
    ]
    for method, opts in solvers:
        sol = root(fun, x0, method=method, options=opts)
        r = float(np.max(np.abs(fun(sol.x))))
        r = r if math.isfinite(r) else math.inf
        if r < best_res:
            best, best_res, msg = sol.x, r, f"{method}: {sol.message}"
        if best_res <= RESIDUAL_TOL:
            break
    _, vals, _ = _evaluate(channel, friction, params(best), case)
    warn = _admissibility(vals, contact)
    return ShootingSolution(
        values=vals,
        success=bool(best_res <= RESIDUAL_TOL),
        residual=best_res,
        message="; ".join([msg, *warn]),
    )


def _admissibility(v: dict[str, float], contact: str) -> list[str]:
    """Warnings on physically inadmissible values (these do not affect ``success``)."""
    checks: list[tuple[bool, str]] = []
    if contact != "none":
        checks += [(v["R_C"] < 0, "R_C < 0"), (not 0 < v["s_C"] < v["s_B"], "s_C outside (0, s_B)")]
    if contact == "line":
        checks += [(v["R_D"] < 0, "R_D < 0"), (not v["s_C"] < v["s_D"] < v["s_B"], "s_D outside (s_C, s_B)")]
    return [f"inadmissible: {m}" for bad, m in checks if bad]


def rod_state(
    channel: CircularChannel,
    values: dict[str, float],
    s: np.ndarray,
    *,
    contact: str,
    wall: Wall | None = None,
) -> np.ndarray:
    """Rod state (theta, x, y, M) at arc lengths ``s`` for a solution's ``values``.

    Parameters
    ----------
    channel : CircularChannel
        The channel the solution was computed for.
    values : dict[str, float]
        ``ShootingSolution.values``.
    s : array_like
        Arc lengths in [0, s_B] [r_o].
    contact : {"none", "point", "line"}
        The solution's contact pattern.
    wall : Wall, optional
        The wall touched (required for a contact).

    Returns
    -------
    numpy.ndarray
        Shape (4, len(s)): theta [rad], x, y [r_o], M [EI/r_o].
    """
    wall = _check_args(contact, wall, None if contact == "none" else "roll", "stick", "displacement")
    s = np.atleast_1d(np.asarray(s, float))
    mu = values["mu"]
    p = dict(values)
    p["mu"] = 0.0 if not math.isfinite(mu) else mu
    # Replaying with wall_mode "roll" uses the stored mu (line) / T_C (point) exactly.
    case = _Case(contact, wall, None if wall is None else "roll", "stick", 0.0, 0.0)
    _, _, pieces = _evaluate(channel, Friction(), p, case, s_eval=s)
    out = np.full((4, s.size), np.nan)
    for pts, ys in pieces:
        if pts.size == 0:
            continue
        order = np.argsort(pts)
        srt = pts[order]
        pos = np.clip(np.searchsorted(srt, s), 0, srt.size - 1)
        hit = srt[pos] == s
        out[:, hit] = ys[:, order[pos[hit]]]
    return out
