"""Verification of an equilibrium, computed independently of the NLP.

The rod is re-integrated from clamp A with ``scipy.integrate.solve_ivp`` (DOP853, tight
tolerances) using only the scalar unknowns of the solution (M_A, Q_A, F_A, contact forces,
lengths); the internal forces are rebuilt here in numpy, not taken from the CasADi graph.
From that independent shape we measure the boundary and contact residuals, the difference
from the NLP's shooting nodes (the discretisation error), the friction-cone margins, the
complementarity of slip and friction, and the clearance to both walls along the whole rod.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from .inputs import CircularChannel, Friction, Wall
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
    sols: list  # (s0, s1, dense solution or None for an arc)


def _segment_forces(
    channel: CircularChannel, pattern: Pattern, v: dict[str, float], theta_C: float
) -> tuple[np.ndarray, np.ndarray | None]:
    """Internal force n = (Fx, Fy) on the first free segment and on the one after the contact.

    Built in numpy from the scalar unknowns and the rod angle ``theta_C`` at C (docs/model.md:
    point contact eq. 2-3; line contact eq. 25-38 with the capstan law generalised).
    """
    psi = channel.psi
    n1 = -(v["F_A"] * _t(psi / 2) + v["Q_A"] * _nr(psi / 2))
    if pattern.contact is Contact.NONE:
        return n1, None
    eps = pattern.wall.eps  # type: ignore[union-attr]
    if pattern.contact is Contact.POINT:
        fC = eps * v["R_C"] * _nr(theta_C) - v["T_C"] * _t(theta_C)
        return n1, n1 - fC
    thD, mu = v["theta_D"], v["mu"]
    P_L = -float(n1 @ _t(theta_C))
    Q_L = -float(n1 @ _nr(theta_C))
    R_C = -eps * Q_L
    P_CR = P_L - mu * R_C
    P_DL = P_CR * math.exp(-eps * mu * (theta_C - thD))
    P_DR = P_DL - mu * v["R_D"]
    return n1, -P_DR * _t(thD) - eps * v["R_D"] * _nr(thD)


def _arc_piece(channel: CircularChannel, rho: float, s0: float, s1: float, theta_C: float, points: int):
    """The line-contact arc C-D on the wall of radius ``rho`` (eq. 39-43), sampled analytically."""
    grid = np.linspace(s0, s1, points)
    th = theta_C - (grid - s0) / rho
    ox, oy = channel.centre
    return grid, np.stack([th, ox - rho * np.sin(th), oy + rho * np.cos(th), np.full_like(th, -1 / rho)])


def reintegrate(
    channel: CircularChannel, pattern: Pattern, v: dict[str, float], *, points: int = 121
) -> _Chain:
    """Integrate eq. (6)-(9) from A using the scalar unknowns in ``v`` only."""
    psi = channel.psi
    n, _ = _segment_forces(channel, pattern, v, math.nan)
    z0 = np.array([psi / 2, 0.0, 0.0, v["M_A"]])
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
    if pattern.contact is Contact.NONE:
        z = run(z0, 0.0, v["s_B"], n)
    else:
        rho = channel.radius(pattern.wall)  # type: ignore[arg-type]
        zC = run(z0, 0.0, v["s_C"], n)
        at_C = zC
        thC = zC[0]
        _, n2 = _segment_forces(channel, pattern, v, thC)
        n = n2 if n2 is not None else n
        if pattern.contact is Contact.POINT:
            z = run(zC, v["s_C"], v["s_B"], n)
        else:
            thD = v["theta_D"]
            s_D = v["s_C"] + rho * (thC - thD)
            if s_D > v["s_C"]:
                grid, arc = _arc_piece(channel, rho, v["s_C"], s_D, thC, points)
                svals.append(grid)
                pieces.append(arc)
                sols.append((v["s_C"], s_D, None, None))
            ox, oy = channel.centre
            zD = np.array([thD, ox - rho * math.sin(thD), oy + rho * math.cos(thD), -1.0 / rho])
            z = run(zD, s_D, v["s_B"], n)
    if pieces:
        s = np.concatenate(svals)
        st = np.concatenate(pieces, axis=1)
    else:
        s = np.array([0.0])
        st = z0[:, None]
    return _Chain(Shape(s, *st), np.asarray(z), n, at_C, sols)


def _node_chain(
    channel: CircularChannel,
    pattern: Pattern,
    v: dict[str, float],
    segs: list[tuple[np.ndarray, np.ndarray]],
    *,
    per_interval: int = 9,
) -> tuple[_Chain, float]:
    """The rod rebuilt from the NLP's shooting nodes: every interval integrated from its own node.

    Under large tension the one-pass integration from A amplifies round-off like
    exp(sqrt(|F|) s); integrating each shooting interval from its node keeps the amplification
    to one interval. The forces are rebuilt in numpy with theta_C from the node trajectory
    (the one-pass value can be far off there). Returns the chain (shape, end state, last
    force, dense pieces for the clearances) and the largest interval defect.
    """
    thC = float(segs[0][1][0, -1]) if pattern.contact is not Contact.NONE else math.nan
    forces = _segment_forces(channel, pattern, v, thC)
    svals: list[np.ndarray] = []
    pieces: list[np.ndarray] = []
    sols: list = []
    defect = 0.0
    for k, (s_nodes, X) in enumerate(segs):
        if k == 1 and pattern.contact is Contact.LINE:
            rho = channel.radius(pattern.wall)  # type: ignore[arg-type]
            s_C, s_D = float(segs[0][0][-1]), float(s_nodes[0])
            if s_D > s_C:
                grid, arc = _arc_piece(channel, rho, s_C, s_D, thC, 41)
                svals.append(grid)
                pieces.append(arc)
                sols.append((s_C, s_D, None, None))
        n = forces[k]
        if n is None:  # a contact pattern always has the force beyond C
            return _Chain(
                Shape(*(np.array([np.nan]) for _ in range(5))), X[:, -1], forces[0], None, []
            ), math.inf
        d, sol = _intervals(s_nodes, X, n)
        defect = max(defect, d)
        if sol is None:
            return _Chain(Shape(*(np.array([np.nan]) for _ in range(5))), X[:, -1], n, None, []), math.inf
        tau = np.linspace(0.0, 1.0, per_interval + 1)[:-1]
        m = X.shape[1] - 1
        Y = sol(tau).reshape(4, m, tau.size)  # (state, interval, tau)
        h = float(s_nodes[1] - s_nodes[0])
        svals.append(np.append((s_nodes[:-1, None] + h * tau[None, :]).ravel(), s_nodes[-1]))
        pieces.append(np.concatenate([Y.reshape(4, -1), X[:, -1:]], axis=1))
        sols.append((float(s_nodes[0]), float(s_nodes[-1]), _IntervalSolution(s_nodes, sol), n))
    ch = _Chain(
        Shape(np.concatenate(svals), *np.concatenate(pieces, axis=1)),
        segs[-1][1][:, -1],
        n,  # the force on the last segment, at B
        segs[0][1][:, -1] if pattern.contact is not Contact.NONE else None,
        sols,
    )
    return ch, defect


class _IntervalSolution:
    """Dense solution s -> state of one segment integrated interval by interval from its nodes."""

    def __init__(self, s_nodes: np.ndarray, sol) -> None:
        self.s0 = float(s_nodes[0])
        self.h = float(s_nodes[1] - s_nodes[0])
        self.m = s_nodes.size - 1
        self.sol = sol

    def __call__(self, s: float) -> np.ndarray:
        i = min(max(int((s - self.s0) // self.h), 0), self.m - 1)
        tau = (s - self.s0 - i * self.h) / self.h
        return self.sol(tau).reshape(4, self.m)[:, i]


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
    channel: CircularChannel,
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
    psi, eta = channel.psi, channel.eta
    ver = Verification(tol=tol)
    needed = ["M_A", "Q_A", "F_A", "s_B", "dl_A", "dl_B", "P_B", "Q_B"]
    if pattern.contact is not Contact.NONE:
        needed += ["s_C", "theta_C", "R_C", "T_C", "S"]
    if pattern.contact is Contact.LINE:
        needed += ["theta_D", "R_D", "mu"]
    bad = [k for k in needed if not math.isfinite(v.get(k, math.nan))]
    empty = Shape(*(np.array([np.nan]) for _ in range(5)))
    if bad:
        ver.problems.append(f"solution contains non-finite values ({', '.join(bad)})")
        return ver, empty
    try:
        ch: _Chain | None = reintegrate(channel, pattern, v)
    except _IntegrationFailed as exc:
        if not nodes:
            ver.problems.append(f"re-integration failed: {exc}")
            return ver, empty
        ch = None
    r = ver.residuals
    ox, oy = channel.centre
    s_B0 = 0.5 * psi * (1 + eta)
    r["length"] = abs(v["s_B"] - (s_B0 + v["dl_A"] - v["dl_B"]))
    if nodes:
        # clamp A (eq. 10-12) on the node trajectory, with the moment the values report: the node
        # chain below starts from the nodes, so this is what ties them to M_A
        X0 = next(iter(nodes.values()))[1][:, 0]
        r["bc_A"] = float(np.max(np.abs(X0 - np.array([psi / 2, 0.0, 0.0, v["M_A"]]))))
    err = math.inf
    if ch is not None and nodes:
        # segment k of the NLP is the k-th integrated (free) piece of the re-integration
        dense = [sol for (_a, _b, sol, _n) in ch.sols if sol is not None]
        err = 0.0
        for k, (s_nodes, X) in enumerate(nodes.values()):
            if k < len(dense):
                Z = np.stack([dense[k](sv) for sv in s_nodes], axis=1)
                err = max(err, float(np.max(np.abs(Z - X))))
        if err <= tol:
            r["ode_nodes"] = err
    if ch is None or (nodes and err > tol):
        # Under large tension the one-pass re-integration from A amplifies round-off like
        # exp(sqrt(|F|) s) (the reason for multiple shooting). Judge the ODE instead by the
        # defect of every shooting interval, integrated independently from its own node, and
        # take the boundary and contact conditions, the clamp forces (theta_C enters the force
        # chain of a contact), the shape and the clearances from the node trajectory so
        # verified: the one-pass shape is then not the rod.
        ch, r["ode_defect"] = _node_chain(channel, pattern, v, list(nodes.values()))  # type: ignore[union-attr]
    zB = ch.end_state
    r["bc_B_theta"] = abs(zB[0] + psi / 2)
    r["bc_B_x"] = abs(zB[1] - (1 + eta) * math.sin(psi / 2))
    r["bc_B_y"] = abs(zB[2])
    if pattern.contact is not Contact.NONE:
        rho = channel.radius(pattern.wall)
        zC = ch.at_C
        r["contact_C"] = math.hypot(
            zC[1] - (ox - rho * math.sin(zC[0])), zC[2] - (oy + rho * math.cos(zC[0]))
        )
        r["theta_C"] = abs(zC[0] - v["theta_C"])
        if pattern.contact is Contact.LINE:
            r["curvature_C"] = abs(zC[3] + 1 / rho)

    # Friction at B (Coulomb, |P_B| <= mu_B |Q_B|), from the re-integrated end force.
    P_B = -float(ch.n_last @ _t(-psi / 2))
    Q_B = float(ch.n_last @ _nr(-psi / 2))
    # forces relative to their size above 1 (large pushes carry proportionally larger errors)
    r["P_B"] = abs(P_B - v["P_B"]) / max(1.0, abs(P_B))
    r["Q_B"] = abs(Q_B - v["Q_B"]) / max(1.0, abs(Q_B))
    cone_B = friction.mu_clamp * abs(Q_B) - abs(P_B)
    ver.margins["clamp_cone"] = cone_B
    ddlB = v["dl_B"] - dl_B_ref
    if clamp_mode is ClampMode.STICK:
        r["clamp_stick"] = abs(ddlB)
        # the clamp forces are verified to tol relative to their size above 1, so is the cone
        # (at a located slip of B the cone is at equality: |F_A| ~ 1e4 gives |P_B| ~ 1e4)
        if cone_B < -tol * max(1.0, abs(P_B) + abs(Q_B)):
            ver.violations.append(
                f"clamp B cannot hold: |P_B| = {abs(P_B):.6g} > "
                f"mu_B |Q_B| = {friction.mu_clamp * abs(Q_B):.6g}"
            )
    else:
        sgn = clamp_mode.sign
        r["clamp_slip_law"] = abs(P_B - sgn * friction.mu_clamp * abs(Q_B))
        # a frictionless clamp (mu_B = 0) has no friction force to oppose: either direction holds
        if friction.mu_clamp > 0 and sgn * ddlB < -tol:
            ver.violations.append(f"clamp B slips against its friction force (Delta(Delta_l_B) = {ddlB:.3g})")

    if pattern.contact is not Contact.NONE:
        rho = channel.radius(pattern.wall)
        mu_l = friction.mu_wall
        if pattern.contact is Contact.POINT:
            R, T = v["R_C"], v["T_C"]
            forces = {"R_C": R}
            ver.margins["wall_cone"] = mu_l * R - abs(T)
            ratio_err = lambda sgn: abs(T - sgn * mu_l * R)  # noqa: E731
            # the rod's curvature at C must not be below the outer wall's / above the inner wall's
            kappa = -v["M_C"]
            curv = kappa - 1 / rho if pattern.wall is Wall.OUTER else 1 / rho - kappa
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
            length = rho * (v["theta_C"] - v["theta_D"])
            ver.margins["contact_length"] = length
            if length < -tol:
                ver.violations.append(f"line contact of negative length {length:.3g}")
        for name, f in forces.items():
            ver.margins[f"normal_{name}"] = f
            if f < -tol:
                ver.violations.append(f"wall pulls on the rod: {name} = {f:.3g} < 0 (separation)")
        S = v["dl_A"] - v["s_C"] - rho * v["theta_C"]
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


def _intervals(s_nodes: np.ndarray, X: np.ndarray, n: np.ndarray):
    """Integrate every shooting interval of one segment from its own node, all at once.

    Every interval has the same length h, so in the normalised variable tau = (s - s_i)/h in
    [0, 1] the intervals form one stacked ODE for DOP853. Returns the largest defect at the
    next nodes and the dense solution tau -> stacked state (4 m,), or (inf, None) on failure.
    """
    h = float(s_nodes[1] - s_nodes[0])
    m = X.shape[1] - 1

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        th, m_ = y[:m], y[3 * m :]
        return h * np.concatenate([m_, np.cos(th), np.sin(th), n[0] * np.sin(th) - n[1] * np.cos(th)])

    y0 = X[:, :-1].reshape(-1)
    if not (np.all(np.isfinite(y0)) and np.all(np.isfinite(n)) and math.isfinite(h)):
        return math.inf, None
    sol = solve_ivp(rhs, (0.0, 1.0), y0, method="DOP853", rtol=_RTOL, atol=_ATOL, dense_output=True)
    if sol.status < 0 or sol.sol is None:
        return math.inf, None
    return float(np.max(np.abs(sol.y[:, -1].reshape(4, m) - X[:, 1:]))), sol.sol


def _clearances(ch: _Chain, channel: CircularChannel) -> tuple[float, float]:
    """Minimum clearance to the outer and inner wall, refined on the dense solution.

    The closest sample of each integrated piece is refined by a bounded scalar minimisation
    between its neighbours (the line-contact arc lies on the wall and is exact as sampled).
    """
    ox, oy = channel.centre
    sh = ch.shape
    dist = np.hypot(sh.x - ox, sh.y - oy)
    out = [float(np.min(1.0 - dist)), float(np.min(dist - channel.eta))]
    for s0, s1, sol, _n in ch.sols:
        if sol is None:
            continue
        idx = np.flatnonzero((sh.s >= s0) & (sh.s <= s1))
        if idx.size == 0:
            continue
        grid = sh.s[idx]
        for k, sign in ((0, -1.0), (1, 1.0)):
            # clearance(s) = 1 - |r - O| (outer) or |r - O| - eta (inner)
            def f(sv: float, sign: float = sign, sol=sol) -> float:
                z = sol(sv)
                d = math.hypot(z[1] - ox, z[2] - oy)
                return (1.0 - d) if sign < 0 else (d - channel.eta)

            vals = (1.0 - dist[idx]) if sign < 0 else (dist[idx] - channel.eta)
            j = int(np.argmin(vals))
            lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
            if hi > lo:
                r = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-13})
                out[k] = min(out[k], float(r.fun), float(vals[j]))
            else:
                out[k] = min(out[k], float(vals[j]))
    return out[0], out[1]
