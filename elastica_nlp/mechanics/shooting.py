"""Independent shooting baseline: the paper's own method (Liu & Chen 2012, Section 3), on any wall.

Each contact pattern is solved by integrating the planar elastica equations (6)-(9) segment by
segment with :func:`scipy.integrate.solve_ivp` (DOP853) and driving the boundary, contact and
friction conditions to zero with :func:`scipy.optimize.root`. This module deliberately imports
nothing from the package except :mod:`elastica_nlp.model.inputs`, :mod:`elastica_nlp.channels` (and the
argument checks it uses), so that it stays an independent reference for the NLP solver.

Conventions (docs/model.md, "General walls")
--------------------------------------------
State (theta, x, y, M) with theta' = M, x' = cos theta, y' = sin theta, M' = Fx sin theta -
Fy cos theta. ``n = (Fx, Fy)`` is the force of the distal part on the proximal part, so
n' = -f for a distributed load f and n jumps by -f_C across a concentrated force f_C.
t = (cos theta, sin theta), nu = (sin theta, -cos theta) (right normal), P = -n.t, Q = -n.nu,
so n = -P t - Q nu and M' = n.nu = -Q. A wall is "outer" (left of the running direction A -> B,
sw = +1) or "inner" (right, sw = -1); it acts on the rod with f = N sw nu - T t, T = k N, where
k = +-mu_l when sliding forwards/backwards and |k| < mu_l when rolling.

Derivation of the contact equations on a wall of curvature kappa_w(w)
---------------------------------------------------------------------
With t' = -M nu and nu' = M t,

    n' = -(P' + Q M) t + (P M - Q') nu = -f = -sw N nu + k N t,

so, component by component,

    (t)   P' = -k N - Q M,        (nu)   N = sw (Q' - P M).

*Line contact C-D*: the rod lies on the wall, theta = theta_w, M = kappa_w, Q = -M' = -kappa_w'
(' = d/ds = d/dw, s - s_C = w - w_C). Hence the normal load and the generalised capstan law

    q = -sw (kappa_w'' + P kappa_w) >= 0,   dP/ds = k sw (kappa_w'' + P kappa_w) + kappa_w kappa_w',

integrated here as an ODE in s for (P, u, theta) with du/ds = +-1/|dr_w/du| (the sign is that of
the wall's arc length w(u) in the running direction) and theta' = kappa_w(u). On the circle
(kappa_w = -1/rho, kappa_w' = kappa_w'' = 0) this is q = sw P/rho and
P = P_C(R) exp(-sw k (theta_C - theta)), eq. (32)-(35); frictionless, M^2/2 - P is constant
(P = P_C + (kappa_w^2 - kappa_C^2)/2). The paper notes (§3.3) that on an elliptic channel q is
not exponential.

*Ends of a line contact*: the wall gives no couple, so M is continuous: M(C) = kappa_w(u_C), and
the rod leaves D in the wall state (theta_w, r_w, kappa_w)(u_D). Q jumps from its free value to
-kappa_w', so each end carries a concentrated force, by the point-contact jump below:
R_C = sw (Q_C(R) - Q_C(L)), Q_C(R) = -kappa_w'(u_C), P_C(R) = P_C(L) - k R_C; at D, with P_D(L)
the integrated P, P_D(R) = P_D(L) - k R_D, Q_D(R) = -kappa_w'(u_D) + sw R_D and beyond D
n = -P_D(R) t(theta_D) - Q_D(R) nu(theta_D) (eq. 25-28, 36-38 on the circle). The contact length
is the wall arc s_D - s_C = w(u_D) - w(u_C) (eq. 43 on the circle).

*Point contact at C*: rod position = wall point r_w(u_C) and theta(s_C) = theta_w(u_C) (tangency,
with t.t_w > 0); n jumps by -f_C = -(sw R_C nu - T_C t), i.e. Q(C+) = Q(C-) + sw R_C and
P(C+) = P(C-) - T_C.

*Rolling*: the material label at the contact is s_C - Delta_l_A and the contact moves along the
wall by dw; no slip means both advance alike, so the forward slip S = Delta_l_A - s_C + w(u_C)
is unchanged (S = slip_ref). On the circle w = -rho theta_C (eq. (18) as corrected in
docs/model.md). A rolling line contact has one ratio k over the whole contact, S taken at C.

Clamps: A at (x_A, y_A) with angle theta_A, n = -(F_A t(theta_A) + Q_A nu(theta_A)) on the first
segment; at B theta = theta_B and position B, P_B = -n.t(theta_B), Q_B = n.nu(theta_B) (positive in
the sense of Q_A), s_B = s_B0 + Delta_l_A - Delta_l_B; B stuck keeps Delta_l_B, slipping forwards
(backwards) has P_B = +mu_B |Q_B| (-mu_B |Q_B|).

Two code paths share everything but the wall: on the paper's :class:`CircularChannel` the
closed forms of the circle (the contact angle is the wall parameter, the capstan exponential);
on any other channel (or with ``general=True``) the contact parameter u_C is an unknown with the
tangency condition, and the line contact is integrated as above, with the contact length
L_CD = s_D - s_C as the unknown in place of theta_D.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar, root

from elastica_nlp._validate import check_instance
from elastica_nlp.channels import Channel, CircularChannel
from elastica_nlp.model.inputs import Friction, Wall, check_finite

__all__ = [
    "ShootingSolution",
    "shoot",
    "shoot_like",
    "rod_state",
    "line_contact_profile",
    "shoot_sequence",
    "VALUE_KEYS",
    "WALL_KEYS",
    "REGION_VALUE_KEYS",
]

RTOL, ATOL = 1e-12, 1e-13
#: Largest max-abs residual accepted as converged (the Newton target is ~1e-11).
RESIDUAL_TOL = 1e-10
#: Points (besides both ends) at which the normal load of a line contact is sampled for q_min
#: (an interior minimum is then refined between its neighbours).
Q_SAMPLES = 101

#: Values shared with the NLP's results (the keys the cross-checks compare).
VALUE_KEYS: tuple[str, ...] = tuple(
    "M_A Q_A F_A dl_A dl_B s_B P_B Q_B s_C theta_C R_C T_C s_D theta_D R_D T_D mu".split()
)
#: Further values of the baseline: wall parameters of C and D (the circle's: the tangent angle),
#: the forward slip S = dl_A - s_C + w(u_C), P just inside the ends of a line contact (P_C(R),
#: P_D(L)) and the smallest normal load along it.
WALL_KEYS: tuple[str, ...] = ("u_C", "u_D", "S", "P_C", "P_D", "q_min")
_ALL_KEYS = VALUE_KEYS + WALL_KEYS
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
        All keys of :data:`VALUE_KEYS` and :data:`WALL_KEYS`; ``nan`` where a quantity does not
        apply to the pattern.
    success : bool
        True if Newton converged to ``residual <= RESIDUAL_TOL``.
    residual : float
        Max abs residual of the equations solved [-].
    message : str
        Solver message, plus warnings on physically inadmissible values (e.g. ``R_C < 0``,
        ``q < 0`` on a line contact).
    """

    values: dict[str, float]
    success: bool
    residual: float
    message: str


def _t(th: float) -> np.ndarray:
    return np.array([math.cos(th), math.sin(th)])


def _nr(th: float) -> np.ndarray:
    return np.array([math.sin(th), -math.cos(th)])


def _unwrap(angle: float, reference: float) -> float:
    """``angle`` shifted by a multiple of 2 pi to lie within pi of ``reference``."""
    return reference + math.remainder(angle - reference, 2.0 * math.pi)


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


# -- walls -------------------------------------------------------------------------------------------
class _Meet(NamedTuple):
    """The rod meeting the wall at C: contact residuals and the wall there."""

    residual: list[float]
    u: float
    w: float
    kappa: float
    dkappa: float


class _LineEnd(NamedTuple):
    """The far end D of a line contact, from the contact segment."""

    s: float
    u: float
    z: np.ndarray  # rod state (theta, x, y, M) leaving D: the wall's
    dkappa: float
    p_left: float  # P_D(L)
    q_min: float
    pieces: list


class _ClosedFormCircle:
    """The paper's circular wall in closed form: W(phi) = O + rho (-sin phi, cos phi), the wall
    parameter is the contact angle itself (eq. 16-17, 39-42), kappa_w = -1/rho, kappa_w' = 0, w =
    -rho phi, and the line contact follows the capstan exponential (eq. 33-36, 43)."""

    point_unknowns = ("s_C",)
    line_unknowns = ("s_C", "theta_D")

    def __init__(self, ch: CircularChannel, side: Wall) -> None:
        self.sw = side.eps
        self.rho = ch.radius(side)
        self.ox, self.oy = ch.centre
        self.u_range = (-0.5 * ch.psi, 0.5 * ch.psi)

    def _w(self, phi: float) -> np.ndarray:
        return np.array([self.ox - self.rho * math.sin(phi), self.oy + self.rho * math.cos(phi)])

    def meet(self, z: np.ndarray, p: dict[str, float]) -> _Meet:
        th_c = float(z[0])
        return _Meet(list(z[1:3] - self._w(th_c)), th_c, -self.rho * th_c, -1.0 / self.rho, 0.0)

    def line(
        self,
        s_c: float,
        th_c: float,
        u_c: float,
        p_cr: float,
        k: float,
        p: dict,
        s_eval: np.ndarray | None,
        detail: bool,
    ) -> _LineEnd:
        """The contact segment from C (P_C(R) = ``p_cr``, ratio k): its end D in closed form."""
        rho, sw = self.rho, self.sw
        th_d = p["theta_D"]
        s_d = s_c + rho * (th_c - th_d)  # eq. (43)
        p_dl = p_cr * math.exp(-sw * k * (th_c - th_d))  # capstan, eq. (35)
        pieces = []
        if s_eval is not None:
            sel = s_eval[(s_eval > s_c) & (s_eval < s_d)]
            ths = th_c - (sel - s_c) / rho
            x, y = self.ox - rho * np.sin(ths), self.oy + rho * np.cos(ths)
            pieces.append((sel, np.array([ths, x, y, np.full_like(ths, -1.0 / rho)])))
        # q = sw P / rho (eq. 32) is monotone along the exponential: its minimum is at an end
        q_min = min(sw * p_cr, sw * p_dl) / rho
        return _LineEnd(s_d, th_d, np.array([th_d, *self._w(th_d), -1.0 / rho]), 0.0, p_dl, q_min, pieces)


class _GeneralWall:
    """Any wall through the channel API: the contact parameter u_C is an unknown with the
    tangency condition, and the line contact is the ODE of the module docstring."""

    point_unknowns = ("s_C", "u_C")
    line_unknowns = ("s_C", "u_C", "L_CD")

    def __init__(self, ch: Channel, side: Wall) -> None:
        self.sw = side.eps
        self.wall = ch.wall(side)
        self.p = ch.p
        lo, hi = self.wall.u_range_for(self.p)
        self.u_range = (float(lo), float(hi))
        w_lo, w_hi = (float(v) for v in self.wall.arc(np.array([lo, hi]), self.p))
        # du/ds along the running direction: +1/speed where u increases with travel (curve walls),
        # -1/speed on the circle's ArcWall (u is the tangent angle, decreasing clockwise)
        self.direction = 1.0 if w_hi > w_lo else -1.0

    def geometry(self, u: float) -> tuple[float, ...]:
        """(x, y, theta_w in (-pi, pi], kappa, kappa', kappa'', speed) at parameter ``u``."""
        g = self.wall.geometry(u, self.p)
        x, y, tx, ty, k, dk, ddk, sp = (
            float(a[0]) for a in (g.x, g.y, g.tx, g.ty, g.kappa, g.dkappa, g.ddkappa, g.speed)
        )
        return x, y, math.atan2(ty, tx), k, dk, ddk, sp

    def arc(self, u: float) -> float:
        return float(self.wall.arc(u, self.p)[0])

    def meet(self, z: np.ndarray, p: dict[str, float]) -> _Meet:
        u = p["u_C"]
        x, y, th_w, k, dk, _, _ = self.geometry(u)
        # tangency as the angle between the rod and the wall running tangent (0, not pi: t.t_w > 0)
        res = [float(z[1]) - x, float(z[2]) - y, float(z[0]) - _unwrap(th_w, float(z[0]))]
        return _Meet(res, u, self.arc(u), k, dk)

    def _contact_rhs(self, _s: float, y: np.ndarray, k: float) -> list[float]:
        """(P, u, theta)' on the contact: the generalised capstan law, du/ds, theta' = kappa_w."""
        _, _, _, kap, dkap, ddkap, speed = self.geometry(float(y[1]))
        return [k * self.sw * (ddkap + y[0] * kap) + kap * dkap, self.direction / speed, kap]

    def normal_load(self, p_ax: np.ndarray, u: np.ndarray) -> np.ndarray:
        """q = -sw (kappa_w'' + P kappa_w) at wall parameters ``u`` with axial forces ``p_ax``."""
        g = self.wall.geometry(u, self.p)
        return -self.sw * (g.ddkappa + p_ax * g.kappa)

    def contact_solution(self, s_c: float, th_c: float, u_c: float, p_cr: float, k: float, length: float):
        """Dense solution of the contact ODE from C over ``length`` (None if ``length`` is 0)."""
        if length == 0.0:
            return None
        return solve_ivp(
            self._contact_rhs,
            (s_c, s_c + length),
            [p_cr, u_c, th_c],
            method="DOP853",
            rtol=RTOL,
            atol=ATOL,
            args=(k,),
            dense_output=True,
        )

    def _q_min(self, sol, s_c: float, s_d: float, p_cr: float, u_c: float) -> float:
        """Smallest normal load on the contact: samples, refined around an interior minimum."""
        if sol is None:
            return float(self.normal_load(np.array([p_cr]), np.array([u_c]))[0])
        ss = np.linspace(s_c, s_d, Q_SAMPLES + 2)
        yy = sol.sol(ss)
        q = self.normal_load(yy[0], yy[1])
        i = int(np.argmin(q))
        if not 0 < i < ss.size - 1:
            return float(q[i])

        def load(s: float) -> float:
            y = sol.sol(s)
            return float(self.normal_load(y[:1], y[1:2])[0])

        lo, hi = sorted((ss[i - 1], ss[i + 1]))
        r = minimize_scalar(load, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
        return min(float(q[i]), float(r.fun))

    def line(
        self,
        s_c: float,
        th_c: float,
        u_c: float,
        p_cr: float,
        k: float,
        p: dict,
        s_eval: np.ndarray | None,
        detail: bool,
    ) -> _LineEnd:
        """The contact segment from C (P_C(R) = ``p_cr``, ratio k) over the unknown length L_CD,
        integrated; the rod leaves D in the wall's state there."""
        length = p["L_CD"]
        s_d = s_c + length
        sol = self.contact_solution(s_c, th_c, u_c, p_cr, k, length)
        p_dl, u_d, th_int = (p_cr, u_c, th_c) if sol is None else (float(v) for v in sol.y[:, -1])
        x, y, th_w, kap, dkap, _, _ = self.geometry(u_d)
        th_d = _unwrap(th_w, th_int)
        q_min = self._q_min(sol, s_c, s_d, p_cr, u_c) if detail else math.nan
        pieces = []
        sel = np.empty(0) if s_eval is None else s_eval[(s_eval > min(s_c, s_d)) & (s_eval < max(s_c, s_d))]
        if sel.size and sol is not None:
            yy = sol.sol(sel)
            g = self.wall.geometry(yy[1], self.p)
            ths = yy[2] + np.remainder(np.arctan2(g.ty, g.tx) - yy[2] + math.pi, 2 * math.pi) - math.pi
            pieces.append((sel, np.array([ths, g.x, g.y, g.kappa])))
        return _LineEnd(s_d, u_d, np.array([th_d, x, y, kap]), dkap, p_dl, q_min, pieces)


class _Case(NamedTuple):
    """Everything that selects the equations of one solve, besides the unknowns."""

    clamps: tuple  # (ClampPose A, ClampPose B, s_B0), read once per solve
    contact: str
    wall: Wall | None
    model: _ClosedFormCircle | _GeneralWall | None
    wall_mode: str | None
    clamp_mode: str
    slip_ref: float
    dl_B_ref: float


def _unknowns(case: _Case, control: str) -> list[str]:
    names = ["M_A", "Q_A", "dl_A" if control == "force" else "F_A"]
    if case.contact == "point":
        names += [*case.model.point_unknowns, "R_C", "T_C"]
    elif case.contact == "line":
        names += [*case.model.line_unknowns, "R_D"] + (["mu"] if case.wall_mode == "roll" else [])
    if case.clamp_mode != "stick":
        names.append("dl_B")
    return names


def _evaluate(
    ch: Channel,
    fr: Friction,
    p: dict[str, float],
    case: _Case,
    s_eval: np.ndarray | None = None,
    detail: bool = False,
) -> tuple[np.ndarray, dict[str, float], list]:
    """Shoot once with the full parameter set ``p``.

    Returns the residual vector, the derived values (q_min only with ``detail``: it is not
    needed inside Newton), and (if ``s_eval`` is given) a list of ``(s_array, states)`` pieces
    of the rod state sampled at ``s_eval``.
    """
    (a, b, s_b0), contact, _, model, wall_mode, clamp_mode, slip_ref, _ = case
    v = {k: math.nan for k in _ALL_KEYS}
    v.update({k: p[k] for k in ("M_A", "Q_A", "F_A", "dl_A", "dl_B")})
    s_b = s_b0 + p["dl_A"] - p["dl_B"]
    v["s_B"] = s_b
    # First segment: n = -f_A, f_A = F_A t(theta_A) + Q_A n_r(theta_A) (eq. 2-3, 23-24).
    n = -(p["F_A"] * _t(a.theta) + p["Q_A"] * _nr(a.theta))
    z = np.array([a.theta, a.x, a.y, p["M_A"]])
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
        sw = model.sw
        s_c = p["s_C"]
        z = seg(z, 0.0, s_c, n)
        th_c = float(z[0])
        meet = model.meet(z, p)  # r(s_C) on the wall (eq. 16-17 / 39-40), tangent to it
        res += meet.residual
        slip = p["dl_A"] - s_c + meet.w  # accumulated forward slip, docs/model.md
        v.update(s_C=s_c, theta_C=th_c, u_C=meet.u, S=slip)
        if contact == "point":
            r_c, t_c = p["R_C"], p["T_C"]
            n = n - (sw * r_c * _nr(th_c) - t_c * _t(th_c))  # jump -f_C at C
            v.update(R_C=r_c, T_C=t_c, mu=t_c / r_c if r_c != 0 else math.nan)
            z = seg(z, s_c, s_b, n)
            if wall_mode == "roll":
                res.append(slip - slip_ref)
            else:
                res.append(t_c - (1 if wall_mode == "slide+" else -1) * fr.mu_wall * r_c)
        else:
            k = p["mu"] if wall_mode == "roll" else (1 if wall_mode == "slide+" else -1) * fr.mu_wall
            r_d = p["R_D"]
            res.append(z[3] - meet.kappa)  # M continuous at C: M = kappa_w(u_C) (eq. 41)
            p_cl = -float(n @ _t(th_c))
            q_cl = -float(n @ _nr(th_c))
            r_c = sw * (-meet.dkappa - q_cl)  # R_C = sw (Q_C(R) - Q_C(L)), Q_C(R) = -kappa_w' (eq. 27)
            t_c, t_d = k * r_c, k * r_d
            p_cr = p_cl - t_c  # eq. (28)
            end = model.line(s_c, th_c, meet.u, p_cr, k, p, s_eval, detail)
            pieces += end.pieces
            p_dr = end.p_left - t_d  # eq. (36)
            q_dr = -end.dkappa + sw * r_d  # Q_D(R) = Q_D(L) + sw R_D, Q_D(L) = -kappa_w'(u_D)
            n = -p_dr * _t(end.z[0]) - q_dr * _nr(end.z[0])  # eq. (37)-(38)
            v.update(R_C=r_c, T_C=t_c, s_D=end.s, theta_D=float(end.z[0]), R_D=r_d, T_D=t_d, mu=k)
            v.update(u_D=end.u, P_C=p_cr, P_D=end.p_left, q_min=end.q_min)
            z = seg(end.z, end.s, s_b, n)
            if wall_mode == "roll":
                res.append(slip - slip_ref)
    res += [z[1] - b.x, z[2] - b.y, z[0] - b.theta]  # eq. (13)-(15)
    p_b = -float(n @ _t(b.theta))
    q_b = float(n @ _nr(b.theta))
    v.update(P_B=p_b, Q_B=q_b)
    if clamp_mode == "slip+":
        res.append(p_b - fr.mu_clamp * abs(q_b))
    elif clamp_mode == "slip-":
        res.append(p_b + fr.mu_clamp * abs(q_b))
    return np.array(res), v, pieces


def _defaults(ch: Channel, fr: Friction, case: _Case, f_a: float, given: dict) -> dict[str, float]:
    """Starting values for unknowns missing from ``given``: the reference arc with the symmetric
    free relation (n parallel to AB: Q_A = F_A tan(theta_A - angle of AB)), a contact near the
    middle; a point-contact guess (theta_C, R_C given, no theta_D) is opened into a short line
    contact."""
    a, b = ch.clamp_a, ch.clamp_b
    chord = math.atan2(b.y - a.y, b.x - a.x)
    rho = case.model.rho if isinstance(case.model, _ClosedFormCircle) else 1.0
    sign = {"slide+": 1.0, "slide-": -1.0}.get(case.wall_mode or "", 0.0)
    r_c = given.get("R_C", 0.1)
    # M_A: the reference arc's moment, or where it has no closed form the reference rod's at A
    m_a = ch.m0 if math.isfinite(ch.m0) else float(ch.reference_shape(np.zeros(1))[3, 0])
    d = dict(M_A=m_a, Q_A=f_a * math.tan(a.theta - chord), F_A=0.0, dl_A=0.0, R_C=r_c, R_D=0.5 * r_c)
    d.update(T_C=sign * fr.mu_wall * r_c, mu=sign * fr.mu_wall)
    d["s_C"] = 0.5 * ch.s_b0 - (0.05 * rho if case.contact == "line" else 0.0)
    d["theta_D"] = given["theta_C"] - 0.01 if "theta_C" in given else -0.05
    return d


def _curve_defaults(ch: Channel, case: _Case, start: dict[str, float], given: dict[str, float]) -> None:
    """Fill the curve-wall unknowns u_C and L_CD into ``start`` when ``given`` lacks them: u_C by
    projecting the guessed rod's point at s_C onto the wall; L_CD from a guessed s_D, u_D or
    theta_D (turning at the wall's curvature at C), else a short contact."""
    model = case.model
    if "u_C" not in given:
        a = ch.clamp_a
        n = -(start["F_A"] * _t(a.theta) + start["Q_A"] * _nr(a.theta))
        z = _integrate(np.array([a.theta, a.x, a.y, start["M_A"]]), 0.0, start["s_C"], n)
        start["u_C"] = float(ch.project(z[1], z[2], case.wall)[0][0])
    if case.contact != "line" or "L_CD" in given:
        return
    kap = model.geometry(start["u_C"])[3]
    if "s_D" in given:
        start["L_CD"] = given["s_D"] - start["s_C"]
    elif "u_D" in given:
        start["L_CD"] = model.arc(given["u_D"]) - model.arc(start["u_C"])
    elif "theta_D" in given and "theta_C" in given and kap != 0.0:
        start["L_CD"] = (given["theta_D"] - given["theta_C"]) / kap
    elif "theta_C" in given and kap != 0.0:
        start["L_CD"] = 0.01 / abs(kap)
    else:
        start["L_CD"] = 0.1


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


def _clamps(ch: Channel) -> tuple:
    return (ch.clamp_a, ch.clamp_b, ch.s_b0)


def _model(ch: Channel, wall: Wall | None, general: bool) -> _ClosedFormCircle | _GeneralWall | None:
    if wall is None:
        return None
    if isinstance(ch, CircularChannel) and not general:
        return _ClosedFormCircle(ch, wall)
    return _GeneralWall(ch, wall)


def shoot(
    channel: Channel,
    friction: Friction,
    *,
    contact: str,
    wall: Wall | str | None = None,
    wall_mode: str | None = None,
    clamp_mode: str = "stick",
    control: str,
    value: float,
    slip_ref: float = 0.0,
    dl_B_ref: float = 0.0,
    guess: dict[str, float] | None = None,
    general: bool = False,
) -> ShootingSolution:
    """Solve one equilibrium of the elastica in the channel by shooting (Liu & Chen 2012, §3).

    Parameters
    ----------
    channel : Channel
        Any :class:`elastica_nlp.channels.Channel` (lengths in the channel's unit, r_o on the
        paper's circle).
    friction : Friction
        Coulomb coefficients mu_wall, mu_clamp [-].
    contact : {"none", "point", "line"}
        Contact pattern: free rod (§3.1 without C), point contact at C (§3.1-3.2), or line
        contact C-D (§3.3-3.4).
    wall : Wall or {"outer", "inner"}, optional
        Wall touched (required for a contact): sw = +1 for the outer wall (left of travel),
        -1 for the inner wall.
    wall_mode : {"roll", "slide+", "slide-"}, optional
        Wall friction law: rolling, S = slip_ref with S = dl_A - s_C + w(u_C) (w the wall's
        forward arc length; -rho theta_C on the circle, eq. (18) as corrected in docs/model.md),
        or sliding forwards/backwards with T = +mu_wall R / T = -mu_wall R (eq. (19)-(22)).
    clamp_mode : {"stick", "slip+", "slip-"}
        Clamp B law: dl_B = dl_B_ref, or P_B = +mu_clamp |Q_B| / P_B = -mu_clamp |Q_B|.
    control : {"force", "displacement"}
        Whether ``value`` is F_A [EI/r_o^2] or Delta_l_A [r_o]. Force control needs "stick".
    value : float
        The controlled input.
    slip_ref : float
        Wall slip S_(b) at the previous step [r_o] (used by "roll"), measured with this
        channel's wall arc length (its origin differs between channel classes).
    dl_B_ref : float
        Delta_l_B at the previous step [r_o] (used by "stick").
    guess : dict[str, float], optional
        Starting values by the keys of :data:`VALUE_KEYS` and :data:`WALL_KEYS` (e.g. a
        previous ``values``); keys that are missing or ``nan`` get defaults from the reference
        arc. u_C and u_D are this channel's own wall parameters: when starting from another
        channel's values leave them out, and u_C is found by projecting the guessed rod's point
        at s_C onto the wall (the contact length from s_D or theta_D).
    general : bool
        Use the general-wall equations (unknown u_C, integrated line contact) even on the
        paper's :class:`CircularChannel`; every other channel always uses them.

    Returns
    -------
    ShootingSolution
        Values, convergence flag, max abs residual and message.

    Raises
    ------
    ValueError
        On unknown mode strings, a missing wall, or a slipping clamp under force control.
    TypeError
        If ``channel`` is not a channel.
    """
    channel = check_instance("channel", channel, Channel, "e.g. CircularChannel.from_degrees(150, 0.8)")
    check_instance("friction", friction, Friction, "e.g. Friction(mu_wall=0.5, mu_clamp=1.0)")
    if guess is not None:
        check_instance("guess", guess, dict, "values by name, e.g. a previous ShootingSolution.values")
    wall = _check_args(contact, wall, wall_mode, clamp_mode, control)
    value = check_finite("value", value, "EI/r_o^2 (force) or r_o (displacement)")
    slip_ref = check_finite("slip_ref", slip_ref, "r_o")
    dl_B_ref = check_finite("dl_B_ref", dl_B_ref, "r_o")
    guess = dict(guess or {})
    bad = set(guess) - set(_ALL_KEYS)
    if bad:
        raise ValueError(f"guess has unknown keys {sorted(bad)}; expected a subset of {_ALL_KEYS}")
    given = {k: float(g) for k, g in guess.items() if g is not None and math.isfinite(g)}
    model = _model(channel, wall, general)
    case = _Case(_clamps(channel), contact, wall, model, wall_mode, clamp_mode, slip_ref, dl_B_ref)
    f_a = value if control == "force" else given.get("F_A", 0.0)
    start = _defaults(channel, friction, case, f_a, given)
    start.update(given)
    fixed = {"dl_B": dl_B_ref, ("F_A" if control == "force" else "dl_A"): value}
    names = _unknowns(case, control)
    start.update({k: x for k, x in fixed.items() if k not in names})
    if isinstance(case.model, _GeneralWall):
        _curve_defaults(channel, case, start, given)
    x0 = np.array([start[k] for k in names])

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
    _, vals, _ = _evaluate(channel, friction, params(best), case, detail=True)
    warn = _admissibility(vals, case)
    return ShootingSolution(
        values=vals,
        success=bool(best_res <= RESIDUAL_TOL),
        residual=best_res,
        message="; ".join([msg, *warn]),
    )


def shoot_like(result, guess: dict[str, float] | None = None) -> ShootingSolution:
    """The equilibrium of an NLP :class:`~elastica_nlp.mechanics.equilibrium.StepResult` solved again by
    shooting: the same channel, friction, contact, wall, friction modes, control, input value and
    references (``result.reference``), started from ``guess`` (a dict of starting values)."""
    from elastica_nlp.mechanics.equilibrium import (
        StepResult,  # the NLP's module imports this baseline's users
    )

    r = check_instance("result", result, StepResult, "an equilibrium from solve_equilibrium or a path")
    return shoot(
        r.channel,
        r.friction,
        contact=r.pattern.contact.value,
        wall=None if r.pattern.wall is None else r.pattern.wall.value,
        wall_mode=None if r.wall_mode is None else r.wall_mode.value,
        clamp_mode=r.clamp_mode.value,
        control=r.control.value,
        value=r.value,
        slip_ref=r.reference.slip,
        dl_B_ref=r.reference.dl_B,
        guess=guess,
    )


def _admissibility(v: dict[str, float], case: _Case) -> list[str]:
    """Warnings on physically inadmissible values (these do not affect ``success``)."""
    checks: list[tuple[bool, str]] = []
    if case.contact != "none":
        lo, hi = case.model.u_range
        checks += [
            (v["R_C"] < 0, "R_C < 0"),
            (not 0 < v["s_C"] < v["s_B"], "s_C outside (0, s_B)"),
            (not lo <= v["u_C"] <= hi, "u_C outside the wall"),
        ]
    if case.contact == "line":
        checks += [
            (v["R_D"] < 0, "R_D < 0"),
            (not v["s_C"] < v["s_D"] < v["s_B"], "s_D outside (s_C, s_B)"),
            (not v["q_min"] >= 0, "q < 0 on the line contact"),
            (not lo <= v["u_D"] <= hi, "u_D outside the wall"),
        ]
    return [f"inadmissible: {m}" for bad, m in checks if bad]


def _replay_params(values: dict[str, float], contact: str) -> dict[str, float]:
    p = dict(values)
    mu = values["mu"]
    p["mu"] = 0.0 if not math.isfinite(mu) else mu
    if contact == "line":
        p["L_CD"] = values["s_D"] - values["s_C"]
    return p


def rod_state(
    channel: Channel,
    values: dict[str, float],
    s: np.ndarray,
    *,
    contact: str,
    wall: Wall | str | None = None,
    general: bool = False,
) -> np.ndarray:
    """Rod state (theta, x, y, M) at arc lengths ``s`` for a solution's ``values``.

    Parameters
    ----------
    channel : Channel
        The channel the solution was computed for.
    values : dict[str, float]
        ``ShootingSolution.values``.
    s : array_like
        Arc lengths in [0, s_B] [r_o].
    contact : {"none", "point", "line"}
        The solution's contact pattern.
    wall : Wall or {"outer", "inner"}, optional
        The wall touched (required for a contact).
    general : bool
        The ``general`` flag the solution was computed with (matters only on the circle).

    Returns
    -------
    numpy.ndarray
        Shape (4, len(s)): theta [rad], x, y [r_o], M [EI/r_o].
    """
    channel = check_instance("channel", channel, Channel, "e.g. CircularChannel.from_degrees(150, 0.8)")
    wall = _check_args(contact, wall, None if contact == "none" else "roll", "stick", "displacement")
    s = np.atleast_1d(np.asarray(s, float))
    # Replaying with wall_mode "roll" uses the stored mu (line) / T_C (point) exactly.
    mode = None if wall is None else "roll"
    case = _Case(_clamps(channel), contact, wall, _model(channel, wall, general), mode, "stick", 0.0, 0.0)
    _, _, pieces = _evaluate(channel, Friction(), _replay_params(values, contact), case, s_eval=s)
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


def line_contact_profile(
    channel: Channel,
    values: dict[str, float],
    s: np.ndarray,
    *,
    wall: Wall | str,
    general: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Axial force, normal load and wall parameter along a line contact C-D.

    Parameters
    ----------
    channel : Channel
        The channel the solution was computed for.
    values : dict[str, float]
        ``ShootingSolution.values`` of a line contact.
    s : array_like
        Arc lengths in [s_C, s_D] [r_o].
    wall : Wall or {"outer", "inner"}
        The wall touched.
    general : bool
        The ``general`` flag the solution was computed with (matters only on the circle).

    Returns
    -------
    P, q, u : numpy.ndarray
        Compressive axial force P [EI/r_o^2], normal load q = -sw (kappa_w'' + P kappa_w)
        [EI/r_o^3] and wall parameter u at ``s``. On the circle (closed-form path) P is the
        capstan exponential, q = sw P / rho and u the contact angle.
    """
    channel = check_instance("channel", channel, Channel, "e.g. CircularChannel.from_degrees(150, 0.8)")
    wall = _check_args("line", wall, "roll", "stick", "displacement")
    s = np.atleast_1d(np.asarray(s, float))
    s_c, s_d = values["s_C"], values["s_D"]
    if np.any(s < s_c) or np.any(s > s_d):
        raise ValueError(f"s must lie in the contact [s_C, s_D] = [{s_c:.6g}, {s_d:.6g}] [r_o]")
    model = _model(channel, wall, general)
    k = values["mu"]
    if isinstance(model, _ClosedFormCircle):
        th = values["theta_C"] - (s - s_c) / model.rho
        p_ax = values["P_C"] * np.exp(-model.sw * k * (values["theta_C"] - th))
        return p_ax, model.sw * p_ax / model.rho, th
    sol = model.contact_solution(s_c, values["theta_C"], values["u_C"], values["P_C"], k, s_d - s_c)
    if sol is None or s.size == 0:
        p_ax, u = np.full_like(s, values["P_C"]), np.full_like(s, values["u_C"])
    else:
        p_ax, u = sol.sol(s)[:2]
    return p_ax, model.normal_load(p_ax, u), u


# -- sequences of contact regions -----------------------------------------------------------------------
#: the values of one contact region (region k >= 1 carries them with the suffix _{k+1}, as the NLP)
REGION_VALUE_KEYS: tuple[str, ...] = (
    "s_C", "theta_C", "R_C", "T_C", "s_D", "theta_D", "R_D", "T_D", "mu", "u_C", "u_D", "S", "P_C", "P_D",
    "q_min",
)  # fmt: skip


def _sfx(k: int) -> str:
    return "" if k == 0 else f"_{k + 1}"


class _SeqCase(NamedTuple):
    """What selects the equations of a solve over a sequence of regions."""

    clamps: tuple
    regions: tuple  # ((Wall, "point" | "line"), ...)
    models: tuple
    wall_modes: tuple
    clamp_mode: str
    slip_refs: tuple


def _seq_unknowns(case: _SeqCase, control: str) -> list[str]:
    names = ["M_A", "Q_A", "dl_A" if control == "force" else "F_A"]
    for k, ((_, kind), model, mode) in enumerate(
        zip(case.regions, case.models, case.wall_modes, strict=True)
    ):
        if kind == "point":
            own = [*model.point_unknowns, "R_C", "T_C"]
        else:
            own = [*model.line_unknowns, "R_D"] + (["mu"] if mode == "roll" else [])
        names += [n + _sfx(k) for n in own]
    if case.clamp_mode != "stick":
        names.append("dl_B")
    return names


def _seq_region(fr, p, local, model, kind, mode, slip_ref, z, n, res, detail):
    """One region of :func:`_seq_evaluate`: its residuals (appended to ``res``), values, the rod state
    and force beyond it and the arc length where it ends."""
    sw = model.sw
    s_c = local["s_C"]
    th_c = float(z[0])
    meet = model.meet(z, local)  # r(s_C) on the wall (eq. 16-17 / 39-40), tangent to it
    res += meet.residual
    slip = p["dl_A"] - s_c + meet.w  # accumulated forward slip, docs/model.md
    out = dict(s_C=s_c, theta_C=th_c, u_C=meet.u, S=slip)
    sgn = 1 if mode == "slide+" else -1
    if kind == "point":
        r_c, t_c = local["R_C"], local["T_C"]
        n = n - (sw * r_c * _nr(th_c) - t_c * _t(th_c))  # jump -f_C at C
        out.update(R_C=r_c, T_C=t_c, mu=t_c / r_c if r_c != 0 else math.nan)
        res.append(slip - slip_ref if mode == "roll" else t_c - sgn * fr.mu_wall * r_c)
        return out, z, n, s_c
    k = local["mu"] if mode == "roll" else sgn * fr.mu_wall
    r_d = local["R_D"]
    res.append(z[3] - meet.kappa)  # M continuous at C: M = kappa_w(u_C) (eq. 41)
    p_cl, q_cl = -float(n @ _t(th_c)), -float(n @ _nr(th_c))
    r_c = sw * (-meet.dkappa - q_cl)  # R_C = sw (Q_C(R) - Q_C(L)), Q_C(R) = -kappa_w' (eq. 27)
    t_c, t_d = k * r_c, k * r_d
    p_cr = p_cl - t_c  # eq. (28)
    end = model.line(s_c, th_c, meet.u, p_cr, k, local, None, detail)
    n = -(end.p_left - t_d) * _t(end.z[0]) - (-end.dkappa + sw * r_d) * _nr(end.z[0])  # eq. (36)-(38)
    out.update(R_C=r_c, T_C=t_c, s_D=end.s, theta_D=float(end.z[0]), R_D=r_d, T_D=t_d, mu=k)
    out.update(u_D=end.u, P_C=p_cr, P_D=end.p_left, q_min=end.q_min)
    if mode == "roll":
        res.append(slip - slip_ref)
    return out, end.z, n, end.s


def _seq_evaluate(fr: Friction, p: dict[str, float], case: _SeqCase, detail: bool = False):
    """Shoot once over the sequence: (residuals, values)."""
    a, b, s_b0 = case.clamps
    v = {k: math.nan for k in VALUE_KEYS + WALL_KEYS}
    v.update({k: p[k] for k in ("M_A", "Q_A", "F_A", "dl_A", "dl_B")})
    s_b = s_b0 + p["dl_A"] - p["dl_B"]
    v["s_B"] = s_b
    n = -(p["F_A"] * _t(a.theta) + p["Q_A"] * _nr(a.theta))  # eq. (2)-(3), (23)-(24)
    z, s0 = np.array([a.theta, a.x, a.y, p["M_A"]]), 0.0
    res: list[float] = []
    for k, ((_, kind), model, mode) in enumerate(
        zip(case.regions, case.models, case.wall_modes, strict=True)
    ):
        sfx = _sfx(k)
        own = ("s_C", "u_C", "R_C", "T_C", "R_D", "mu", "L_CD", "theta_D")
        local = p if not sfx else {name: p[name + sfx] for name in own if name + sfx in p}
        z = _integrate(z, s0, local["s_C"], n)
        out, z, n, s0 = _seq_region(fr, p, local, model, kind, mode, case.slip_refs[k], z, n, res, detail)
        v.update({name + sfx: val for name, val in out.items()})
    z = _integrate(z, s0, s_b, n)
    res += [z[1] - b.x, z[2] - b.y, z[0] - b.theta]  # eq. (13)-(15)
    p_b, q_b = -float(n @ _t(b.theta)), float(n @ _nr(b.theta))
    v.update(P_B=p_b, Q_B=q_b)
    if case.clamp_mode != "stick":
        res.append(p_b - (1 if case.clamp_mode == "slip+" else -1) * fr.mu_clamp * abs(q_b))
    return np.array(res), v


def _region_pair(r) -> tuple[Wall, str]:
    """(wall, 'point' | 'line') of a region given as a pair or as an object with wall and kind."""
    wall, kind = (r.wall, r.kind) if hasattr(r, "kind") else r
    return Wall(getattr(wall, "value", wall)), str(getattr(kind, "value", kind))


def shoot_sequence(
    channel: Channel,
    friction: Friction,
    *,
    regions,
    wall_modes,
    clamp_mode: str = "stick",
    control: str,
    value: float,
    slip_refs=None,
    dl_B_ref: float = 0.0,
    guess: dict[str, float],
    general: bool = False,
) -> ShootingSolution:
    """Solve one equilibrium with any sequence of contact regions by shooting (Liu & Chen 2012, §3).

    The equations of :func:`shoot` region after region along the rod: a free segment up to each
    region's C, the region's own contact, friction and rolling conditions, and the free segment
    beyond it (a point: from C; a line: from D).

    Parameters
    ----------
    regions : sequence of (wall, kind)
        The regions in order from A: wall 'outer' or 'inner', kind 'point' or 'line' (or objects
        with ``wall`` and ``kind`` attributes, e.g. :class:`~elastica_nlp.mechanics.patterns.Region`).
    wall_modes : sequence of {"roll", "slide+", "slide-"}
        Each region's friction law (as ``wall_mode`` of :func:`shoot`).
    slip_refs : sequence of float, optional
        Each region's rolling reference S_(b) [r_o] (default 0).
    guess : dict[str, float]
        Starting values with region k's keys suffixed ``_{k+1}`` for k >= 1 (e.g. an NLP result's
        ``values``): every region's s_C (and, on a general wall, u_C; a line's s_D or L_CD) and forces.
    clamp_mode, control, value, dl_B_ref, general
        As for :func:`shoot`.

    Returns
    -------
    ShootingSolution
        Values with region k's keys (:data:`REGION_VALUE_KEYS`) suffixed ``_{k+1}`` for k >= 1.
    """
    channel = check_instance("channel", channel, Channel, "e.g. CircularChannel.from_degrees(150, 0.8)")
    check_instance("friction", friction, Friction, "e.g. Friction(mu_wall=0.5, mu_clamp=1.0)")
    check_instance("guess", guess, dict, "values by name, e.g. an NLP result's values")
    regs = tuple(_region_pair(r) for r in regions)
    modes = tuple(str(getattr(m, "value", m)) for m in wall_modes)
    for wall, kind in regs:
        _check_args(kind, wall, modes[0] if modes else None, clamp_mode, control)
    if len(modes) != len(regs) or any(m not in _WALL_MODES for m in modes):
        raise ValueError(f"wall_modes must hold one of {_WALL_MODES} per region, got {wall_modes!r}")
    refs = tuple(slip_refs) if slip_refs is not None else (0.0,) * len(regs)
    value = check_finite("value", value, "EI/r_o^2 (force) or r_o (displacement)")
    models = tuple(_model(channel, w, general) for w, _ in regs)
    case = _SeqCase(_clamps(channel), regs, models, modes, clamp_mode, refs)
    given = {k: float(g) for k, g in guess.items() if g is not None and math.isfinite(g)}
    start = {"M_A": channel.m0, "Q_A": 0.0, "F_A": 0.0, "dl_A": 0.0, "dl_B": dl_B_ref, **given}
    start.update({"dl_B": dl_B_ref, ("F_A" if control == "force" else "dl_A"): value})
    for k, ((_, kind), model) in enumerate(zip(regs, models, strict=True)):
        sfx = _sfx(k)
        start.setdefault("T_C" + sfx, 0.0)
        start.setdefault("mu" + sfx, 0.0)
        if kind == "line" and isinstance(model, _GeneralWall) and "L_CD" + sfx not in start:
            start["L_CD" + sfx] = start["s_D" + sfx] - start["s_C" + sfx]
    names = _seq_unknowns(case, control)
    missing = [k for k in names if k not in start]
    if missing:
        raise ValueError(
            f"guess lacks {', '.join(missing)}: a sequence of regions needs a starting value of each"
        )
    x0 = np.array([start[k] for k in names])

    def params(x: np.ndarray) -> dict[str, float]:
        p = dict(start)
        p.update(zip(names, map(float, x), strict=True))
        return p

    def fun(x: np.ndarray) -> np.ndarray:
        return _seq_evaluate(friction, params(x), case)[0]

    best, best_res, msg = x0, math.inf, ""
    for method, opts in (("hybr", {"xtol": 1e-14, "maxfev": 400 * (len(x0) + 1)}),
                         ("lm", {"xtol": 1e-15, "ftol": 1e-15, "maxiter": 2000})):  # fmt: skip
        sol = root(fun, x0, method=method, options=opts)
        r = float(np.max(np.abs(fun(sol.x))))
        r = r if math.isfinite(r) else math.inf
        if r < best_res:
            best, best_res, msg = sol.x, r, f"{method}: {sol.message}"
        if best_res <= RESIDUAL_TOL:
            break
    _, vals = _seq_evaluate(friction, params(best), case, detail=True)
    return ShootingSolution(
        values=vals, success=bool(best_res <= RESIDUAL_TOL), residual=best_res, message=msg
    )
