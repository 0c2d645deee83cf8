"""Verification of an equilibrium, computed independently of the NLP.

The rod is re-integrated from clamp A with ``scipy.integrate.solve_ivp`` (DOP853, tight
tolerances) using only the scalar unknowns of the solution (M_A, Q_A, F_A, contact forces,
lengths); the internal forces are rebuilt here in numpy, not taken from the CasADi graph. On a
line contact the equations along the wall are integrated (du/ds, theta' = kappa_w and
dP/ds = mu sw (kappa_w'' + P kappa_w) + kappa_w kappa_w', DESIGN.md "General walls") with the
normal load q = -sw (kappa_w'' + P kappa_w) checked at every point, for every wall, the circle
included: the capstan closed form of the NLP is never re-typed here, so an error in it cannot
pass. From that independent shape we measure the boundary and contact residuals, the difference
from the NLP's shooting nodes (the discretisation error), the friction-cone margins, the
complementarity of slip and friction, and the clearance to both walls along the whole rod.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from .channels import Channel
from .inputs import Friction, Wall
from .patterns import ClampMode, Contact, Pattern, WallMode

__all__ = ["Shape", "Verification", "reintegrate", "verify"]

_RTOL, _ATOL = 1e-12, 1e-13


def _t(th: float) -> np.ndarray:
    return np.array([math.cos(th), math.sin(th)])


def _nr(th: float) -> np.ndarray:
    return np.array([math.sin(th), -math.cos(th)])


def _rhs(_s: float, z: np.ndarray, n: np.ndarray) -> np.ndarray:
    th, _x, _y, m = z
    return np.array([m, math.cos(th), math.sin(th), n[0] * math.sin(th) - n[1] * math.cos(th)])


class _IntegrationFailed(RuntimeError):
    pass


@dataclass(frozen=True)
class Shape:
    """The rod on a fine grid: arc length s and state (theta, x, y, M) [-]."""

    s: np.ndarray
    theta: np.ndarray
    x: np.ndarray
    y: np.ndarray
    M: np.ndarray

    def __call__(self, s: np.ndarray | float) -> np.ndarray:
        """State (4, ...) interpolated at arc length(s) ``s`` (flat extrapolation)."""
        s = np.asarray(s, dtype=float)
        return np.stack([np.interp(s, self.s, v) for v in (self.theta, self.x, self.y, self.M)])

    def to_dict(self) -> dict[str, list[float]]:
        return {k: getattr(self, k).tolist() for k in ("s", "theta", "x", "y", "M")}


@dataclass
class _Chain:
    shape: Shape
    end_state: np.ndarray
    n_last: np.ndarray
    at_C: np.ndarray | None
    sols: list  # (s0, s1, dense solution or None for a contact segment, force)
    contact: dict = field(default_factory=dict)  # line contact: integrated end values and q_min


def _contact_rhs(wall, p, mu: float, sw: float):
    """Right-hand side of the line-contact equations in z = (u, theta, P) along the arc length."""
    direction = -1.0 if wall.tangent_parametrised else 1.0  # the circle's parameter decreases

    def rhs(_s: float, z: np.ndarray) -> np.ndarray:
        g = wall.geometry(np.array([z[0]]), p)
        k, dk, ddk, sp = float(g.kappa[0]), float(g.dkappa[0]), float(g.ddkappa[0]), float(g.speed[0])
        return np.array([direction / sp, k, mu * sw * (ddk + z[2] * k) + k * dk])

    return rhs


def reintegrate(channel: Channel, pattern: Pattern, v: dict[str, float], *, points: int = 121) -> _Chain:
    """Integrate eq. (6)-(9) from A using the scalar unknowns in ``v`` only."""
    a = channel.clamp_a
    n = -(v["F_A"] * _t(a.theta) + v["Q_A"] * _nr(a.theta))
    z0 = np.array([a.theta, a.x, a.y, v["M_A"]])
    pieces: list[np.ndarray] = []
    svals: list[np.ndarray] = []
    sols = []

    def run(z: np.ndarray, s0: float, s1: float, n: np.ndarray) -> np.ndarray:
        if s1 <= s0:
            return z
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(n)) and math.isfinite(s1 - s0)):
            raise _IntegrationFailed("non-finite state, force or length")
        sol = solve_ivp(
            _rhs, (s0, s1), z, method="DOP853", rtol=_RTOL, atol=_ATOL, dense_output=True, args=(n,)
        )
        if sol.status < 0 or sol.sol is None:
            raise _IntegrationFailed(sol.message)
        grid = np.linspace(s0, s1, points)
        svals.append(grid)
        pieces.append(sol.sol(grid))
        sols.append((s0, s1, sol.sol, n))
        return sol.y[:, -1]

    at_C = None
    contact: dict = {}
    if pattern.contact is Contact.NONE:
        z = run(z0, 0.0, v["s_B"], n)
    else:
        wall = channel.wall(pattern.wall)
        eps = pattern.wall.eps
        zC = run(z0, 0.0, v["s_C"], n)
        at_C = zC
        thC = zC[0]
        if pattern.contact is Contact.POINT:
            fC = eps * v["R_C"] * _nr(thC) - v["T_C"] * _t(thC)
            n = n - fC
            z = run(zC, v["s_C"], v["s_B"], n)
        else:
            z, n, contact = _line_contact(channel, wall, eps, v, zC, n, points, svals, pieces, sols)
            z = run(z, v["s_D"], v["s_B"], n)
    if pieces:
        s = np.concatenate(svals)
        st = np.concatenate(pieces, axis=1)
    else:
        s = np.array([0.0])
        st = z0[:, None]
    return _Chain(Shape(s, *st), np.asarray(z), n, at_C, sols, contact)


def _line_contact(channel, wall, sw, v, zC, n, points, svals, pieces, sols):
    """Integrate the contact segment C-D along the wall; return the rod state at D, the force beyond
    D and the integrated end values (u_D, theta_D, q_min)."""
    p = channel.p
    mu, u_C, thC = v["mu"], v["u_C"], zC[0]
    gC = wall.geometry(np.array([u_C]), p)
    P_L = -float(n @ _t(thC))
    Q_L = -float(n @ _nr(thC))
    R_C = sw * (-float(gC.dkappa[0]) - Q_L)  # the shear jumps to -kappa_w'(C)
    P_CR = P_L - mu * R_C
    length = v["s_D"] - v["s_C"]
    z0 = np.array([u_C, thC, P_CR])
    # a contact of negative length is the analytic continuation the event search needs just past
    # line -> point (inadmissible, reported by the contact_length margin): integrate backwards then
    if length != 0:
        sol = solve_ivp(
            _contact_rhs(wall, p, mu, sw), (0.0, length), z0, method="DOP853", rtol=_RTOL, atol=_ATOL,
            dense_output=True,
        )  # fmt: skip
        if sol.status < 0 or sol.sol is None:
            raise _IntegrationFailed(f"line contact: {sol.message}")
        zD = sol.y[:, -1]
        grid = np.linspace(0.0, length, points)
        zz = sol.sol(grid)
    else:
        zD = z0
        grid = np.array([0.0])
        zz = z0[:, None]
    g = wall.geometry(zz[0], p)
    q = -sw * (g.ddkappa + zz[2] * g.kappa)
    if length > 0:
        svals.append(v["s_C"] + grid)
        pieces.append(np.stack([zz[1], g.x, g.y, g.kappa]))
        sols.append((v["s_C"], v["s_D"], None, None))
    gD = wall.geometry(np.array([zD[0]]), p)
    u_D, thD, P_DL = float(zD[0]), float(zD[1]), float(zD[2])
    P_DR = P_DL - mu * v["R_D"]
    Q_DR = -float(gD.dkappa[0]) + sw * v["R_D"]
    n = -P_DR * _t(thD) - Q_DR * _nr(thD)
    state_D = np.array([thD, float(gD.x[0]), float(gD.y[0]), float(gD.kappa[0])])
    out = {"u_D": u_D, "theta_D": thD, "q_min": float(np.min(q)), "R_C": R_C, "s": v["s_C"] + grid, "q": q}
    return state_D, n, out


@dataclass
class Verification:
    """Independent checks of one equilibrium; ``ok`` is False if any check exceeds ``tol``."""

    residuals: dict[str, float] = field(default_factory=dict)
    margins: dict[str, float] = field(default_factory=dict)
    clearance_outer: float = math.nan
    clearance_inner: float = math.nan
    tol: float = 1e-6
    problems: list[str] = field(default_factory=list)
    violations: list[str] = field(default_factory=list)
    #: line contact: (s, q) samples of the normal load along C-D from the independent integration
    line_load: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def accurate(self) -> bool:
        """All residuals within ``tol`` (the equations of the requested pattern and modes hold)."""
        return not self.problems

    @property
    def admissible(self) -> bool:
        """Friction cones, normal forces, slip directions and non-penetration all hold."""
        return not self.violations

    @property
    def ok(self) -> bool:
        return self.accurate and self.admissible

    @property
    def max_residual(self) -> float:
        return max(self.residuals.values(), default=0.0)

    def to_dict(self) -> dict:
        return {
            "ok": self.ok,
            "tol": self.tol,
            "max_residual": self.max_residual,
            "residuals": dict(self.residuals),
            "margins": dict(self.margins),
            "clearance_outer": self.clearance_outer,
            "clearance_inner": self.clearance_inner,
            "problems": list(self.problems),
            "violations": list(self.violations),
        }


def verify(
    channel: Channel,
    friction: Friction,
    pattern: Pattern,
    v: dict[str, float],
    *,
    wall_mode: WallMode | None,
    clamp_mode: ClampMode,
    slip_ref: float,
    dl_B_ref: float,
    nodes: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
    tol: float = 1e-6,
) -> tuple[Verification, Shape]:
    """Check the equilibrium ``v`` of ``pattern``; return the record and the fine-grid shape.

    ``nodes`` maps a segment name to (s positions, states (4, k)) of the NLP's shooting nodes.
    """
    ver = Verification(tol=tol)
    needed = ["M_A", "Q_A", "F_A", "s_B", "dl_A", "dl_B", "P_B", "Q_B"]
    if pattern.contact is not Contact.NONE:
        needed += ["s_C", "theta_C", "R_C", "T_C", "S", "u_C"]
    if pattern.contact is Contact.LINE:
        needed += ["theta_D", "R_D", "mu", "s_D", "u_D"]
    bad = [k for k in needed if not math.isfinite(v.get(k, math.nan))]
    empty = Shape(*(np.array([np.nan]) for _ in range(5)))
    if bad:
        ver.problems.append(f"solution contains non-finite values ({', '.join(bad)})")
        return ver, empty
    try:
        ch = reintegrate(channel, pattern, v)
    except _IntegrationFailed as exc:
        ver.problems.append(f"re-integration failed: {exc}")
        return ver, empty
    r = ver.residuals
    cb = channel.clamp_b
    _boundary_B(r, ch.end_state, cb)
    if pattern.contact is not Contact.NONE:
        _contact_C(r, channel, pattern, v, ch.at_C)
    if pattern.contact is Contact.LINE:
        # the integrated contact must end where the NLP's does (the capstan law, or the general
        # equations, of the NLP against an independent integration)
        r["line_end_u"] = abs(ch.contact["u_D"] - v["u_D"])
        r["line_end_theta"] = abs(ch.contact["theta_D"] - v["theta_D"])
        r["line_R_C"] = abs(ch.contact["R_C"] - v["R_C"]) / max(1.0, abs(v["R_C"]))
        ver.line_load = (ch.contact["s"], ch.contact["q"])
    r["length"] = abs(v["s_B"] - (channel.s_b0 + v["dl_A"] - v["dl_B"]))
    n_last = ch.n_last
    if nodes:
        # segment k of the NLP is the k-th integrated (free) piece of the re-integration
        dense = [(sol, n) for (_a, _b, sol, n) in ch.sols if sol is not None]
        err = 0.0
        for k, (s_nodes, X) in enumerate(nodes.values()):
            if k < len(dense):
                Z = np.stack([dense[k][0](sv) for sv in s_nodes], axis=1)
                err = max(err, float(np.max(np.abs(Z - X))))
        if err <= tol:
            r["ode_nodes"] = err
        else:
            # Under large tension the one-pass re-integration from A amplifies round-off like
            # exp(sqrt(|F|) s) (the reason for multiple shooting). Judge the ODE instead by the
            # defect of every shooting interval, integrated independently from its own node, and
            # the boundary and contact conditions on the node trajectory so verified; the forces
            # beyond a contact are rebuilt from the node trajectory too (not from the one pass).
            segs = list(nodes.values())
            first = segs[0][1]
            zC = first[:, -1]
            n_first = -(v["F_A"] * _t(channel.clamp_a.theta) + v["Q_A"] * _nr(channel.clamp_a.theta))
            forces = [n_first]
            if pattern.contact is Contact.POINT:
                eps = pattern.wall.eps
                forces.append(n_first - (eps * v["R_C"] * _nr(zC[0]) - v["T_C"] * _t(zC[0])))
            elif pattern.contact is Contact.LINE:
                try:
                    _, n_after, cont = _line_contact(
                        channel, channel.wall(pattern.wall), pattern.wall.eps, v, zC, n_first, 3, [], [], []
                    )
                except _IntegrationFailed as exc:
                    ver.problems.append(f"re-integration failed: {exc}")
                    return ver, empty
                forces.append(n_after)
                r["line_end_u"] = abs(cont["u_D"] - v["u_D"])
                r["line_end_theta"] = abs(cont["theta_D"] - v["theta_D"])
                r["line_R_C"] = abs(cont["R_C"] - v["R_C"]) / max(1.0, abs(v["R_C"]))
                ch.contact.update(q_min=cont["q_min"])
            r["ode_defect"] = max(
                _interval_defect(s_nodes, X, forces[k]) for k, (s_nodes, X) in enumerate(segs)
            )
            n_last = forces[-1]
            _boundary_B(r, segs[-1][1][:, -1], cb)
            if pattern.contact is not Contact.NONE:
                _contact_C(r, channel, pattern, v, zC)

    # Friction at B (Coulomb, |P_B| <= mu_B |Q_B|), from the re-integrated end force.
    P_B = -float(n_last @ _t(cb.theta))
    Q_B = float(n_last @ _nr(cb.theta))
    # forces relative to their size above 1 (large pushes carry proportionally larger errors)
    r["P_B"] = abs(P_B - v["P_B"]) / max(1.0, abs(P_B))
    r["Q_B"] = abs(Q_B - v["Q_B"]) / max(1.0, abs(Q_B))
    cone_B = friction.mu_clamp * abs(Q_B) - abs(P_B)
    ver.margins["clamp_cone"] = cone_B
    ddlB = v["dl_B"] - dl_B_ref
    if clamp_mode is ClampMode.STICK:
        r["clamp_stick"] = abs(ddlB)
        if cone_B < -tol:
            ver.violations.append(
                f"clamp B cannot hold: |P_B| = {abs(P_B):.6g} > "
                f"mu_B |Q_B| = {friction.mu_clamp * abs(Q_B):.6g}"
            )
    else:
        sgn = clamp_mode.sign
        r["clamp_slip_law"] = abs(P_B - sgn * friction.mu_clamp * abs(Q_B))
        if sgn * ddlB < -tol:
            ver.violations.append(f"clamp B slips against its friction force (Delta(Delta_l_B) = {ddlB:.3g})")

    if pattern.contact is not Contact.NONE:
        wall = channel.wall(pattern.wall)
        sw = pattern.wall.eps
        mu_l = friction.mu_wall
        g = wall.geometry(np.array([v["u_C"]]), channel.p)
        if pattern.contact is Contact.POINT:
            R, T = v["R_C"], v["T_C"]
            forces = {"R_C": R}
            ver.margins["wall_cone"] = mu_l * R - abs(T)
            ratio_err = lambda sgn: abs(T - sgn * mu_l * R)  # noqa: E731
            # the rod must curve at least as much as the wall at C: sw (kappa_w - M_C) >= 0
            curv = sw * (float(g.kappa[0]) - v["M_C"])
            ver.margins["curvature_C"] = curv
            if curv < -tol:
                ver.violations.append(
                    f"point contact with the rod flatter than the wall at C (margin {curv:.3g}): line contact"
                )
        else:
            mu = v["mu"]
            forces = {"R_C": v["R_C"], "R_D": v["R_D"]}
            ver.margins["wall_cone"] = mu_l - abs(mu)
            ratio_err = lambda sgn: abs(mu - sgn * mu_l)  # noqa: E731
            length = v["s_D"] - v["s_C"]
            ver.margins["contact_length"] = length
            if length < -tol:
                ver.violations.append(f"line contact of negative length {length:.3g}")
            q_min = ch.contact.get("q_min", math.nan)
            ver.margins["normal_load"] = q_min
            if q_min < -tol:
                ver.violations.append(
                    f"the wall pulls on the rod inside the line contact: normal load q = {q_min:.3g} < 0"
                )
        for name, f in forces.items():
            ver.margins[f"normal_{name}"] = f
            if f < -tol:
                ver.violations.append(f"wall pulls on the rod: {name} = {f:.3g} < 0 (separation)")
        S = v["dl_A"] - v["s_C"] + float(wall.arc(np.array([v["u_C"]]), channel.p)[0])
        r["slip_def"] = abs(S - v["S"])
        dS = S - slip_ref
        if wall_mode is WallMode.ROLL:
            r["rolling"] = abs(dS)
            if ver.margins["wall_cone"] < -tol:
                ver.violations.append(
                    f"rolling outside the friction cone (margin {ver.margins['wall_cone']:.3g})"
                )
        elif wall_mode is not None:
            sgn = wall_mode.sign
            r["sliding_law"] = ratio_err(sgn)
            if mu_l > 0 and sgn * dS < -tol:
                ver.violations.append(
                    f"sliding against the friction force (Delta S = {dS:.3g}, mode {wall_mode.value})"
                )

    # No penetration, along the whole rod.
    sh = ch.shape
    ver.clearance_outer, ver.clearance_inner = _clearances(ch, channel)
    if ver.clearance_outer < -tol:
        ver.violations.append(f"rod penetrates the outer wall by {-ver.clearance_outer:.3g}")
    if ver.clearance_inner < -tol:
        ver.violations.append(f"rod penetrates the inner wall by {-ver.clearance_inner:.3g}")
    for name, val in r.items():
        if not math.isfinite(val) or val > tol:
            ver.problems.append(f"residual {name} = {val:.3g} exceeds {tol:g}")
    return ver, sh


def _interval_defect(s_nodes: np.ndarray, X: np.ndarray, n: np.ndarray) -> float:
    """Largest defect of the shooting intervals of one segment, all integrated at once.

    Every interval has the same length h, so in the normalised variable tau = (s - s_i)/h in [0, 1]
    the intervals form one stacked ODE for DOP853.
    """
    h = float(s_nodes[1] - s_nodes[0])
    m = X.shape[1] - 1

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        th, m_ = y[:m], y[3 * m :]
        return h * np.concatenate([m_, np.cos(th), np.sin(th), n[0] * np.sin(th) - n[1] * np.cos(th)])

    y0 = X[:, :-1].reshape(-1)
    sol = solve_ivp(rhs, (0.0, 1.0), y0, method="DOP853", rtol=_RTOL, atol=_ATOL)
    if sol.status < 0:
        return math.inf
    return float(np.max(np.abs(sol.y[:, -1].reshape(4, m) - X[:, 1:])))


def _clearances(ch: _Chain, channel: Channel) -> tuple[float, float]:
    """Minimum clearance to the outer and inner wall, refined on the dense solution."""
    if channel.scalar_clearance:
        return _clearances_scalar(ch, channel)
    sh = ch.shape
    sides = (Wall.OUTER, Wall.INNER)
    out = [float(np.min(channel.clearance(sh.x, sh.y, w))) for w in sides]
    for s0, s1, sol, _n in ch.sols:
        if sol is None:
            continue
        for k, w in enumerate(sides):
            # vectorised: the minimum on 41 samples, then on 41 samples around it, and the vertex of
            # the parabola through the three smallest (error ~ (h/40)^3 of a smooth clearance)
            lo, hi = s0, s1
            for _ in range(2):
                grid = np.linspace(lo, hi, 41)
                z = sol(grid)
                vals = channel.clearance(z[1], z[2], w)
                j = int(np.argmin(vals))
                out[k] = min(out[k], float(vals[j]))
                lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, len(grid) - 1)]
            if 0 < j < len(grid) - 1:
                d0, d1, d2 = vals[j - 1 : j + 2]
                den = d0 - 2 * d1 + d2
                if den > 0:
                    sv = grid[j] + 0.5 * (grid[j] - grid[j - 1]) * (d0 - d2) / den
                    zv = sol(np.array([sv]))
                    out[k] = min(out[k], float(channel.clearance(zv[1], zv[2], w)[0]))
    return out[0], out[1]


def _clearances_scalar(ch: _Chain, channel: Channel) -> tuple[float, float]:
    """The same with scalar refinement (bounded minimisation), for channels whose clearance is a
    closed form (the circle: the distance from its centre)."""
    sh = ch.shape
    sides = (Wall.OUTER, Wall.INNER)
    out = [float(np.min(channel.clearance(sh.x, sh.y, w))) for w in sides]
    for s0, s1, sol, _n in ch.sols:
        if sol is None:
            continue
        for k, w in enumerate(sides):

            def f(sv: float, w=w, sol=sol) -> float:
                z = sol(sv)
                return float(channel.clearance(z[1], z[2], w))

            grid = np.linspace(s0, s1, 41)
            vals = [f(g) for g in grid]
            j = int(np.argmin(vals))
            lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, len(grid) - 1)]
            if hi > lo:
                r = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-13})
                out[k] = min(out[k], float(r.fun), vals[j])
            else:
                out[k] = min(out[k], vals[j])
    return out[0], out[1]


def _boundary_B(r: dict, zB: np.ndarray, cb) -> None:
    """Residuals of the clamp-B conditions (eq. 13-15) for the rod's end state ``zB``."""
    r["bc_B_theta"] = abs(zB[0] - cb.theta)
    r["bc_B_x"] = abs(zB[1] - cb.x)
    r["bc_B_y"] = abs(zB[2] - cb.y)


def _contact_C(r: dict, channel: Channel, pattern: Pattern, v: dict, zC: np.ndarray) -> None:
    """Residuals of the contact at C for the rod's state ``zC`` there: on the wall, tangent to it,
    at the NLP's angle, and (line contact) with the wall's curvature."""
    wall = channel.wall(pattern.wall)
    u = zC[0] if wall.tangent_parametrised else v["u_C"]
    wx, wy = channel.wall_point(u, pattern.wall)
    r["contact_C"] = math.hypot(zC[1] - wx, zC[2] - wy)
    g = wall.geometry(np.array([u]), channel.p)
    if not wall.tangent_parametrised:
        # tangency: the rod's direction is the wall's (sin of the angle between them, and the right branch)
        cross = math.cos(zC[0]) * float(g.ty[0]) - math.sin(zC[0]) * float(g.tx[0])
        dot = math.cos(zC[0]) * float(g.tx[0]) + math.sin(zC[0]) * float(g.ty[0])
        r["tangent_C"] = abs(cross) if dot > 0 else 2.0
    r["theta_C"] = abs(zC[0] - v["theta_C"])
    if pattern.contact is Contact.LINE:
        r["curvature_C"] = abs(zC[3] - float(g.kappa[0]))
