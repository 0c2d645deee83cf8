"""Verification of an equilibrium, computed independently of the NLP.

The rod is re-integrated from clamp A with ``scipy.integrate.solve_ivp`` (DOP853, tight
tolerances) using only the scalar unknowns of the solution (M_A, Q_A, F_A, contact forces,
lengths); the internal forces are rebuilt here in numpy, not taken from the CasADi graph. On a
line contact the equations along the wall are integrated (du/ds, theta' = kappa_w and
dP/ds = mu sw (kappa_w'' + P kappa_w) + kappa_w kappa_w'; docs/model.md, "Line contact on a general
wall") with the normal load q = -sw (kappa_w'' + P kappa_w) checked at every point, for every wall,
the circle included: the capstan closed form of the NLP is never re-typed here, so an error in it cannot
pass. From that independent shape we measure the boundary and contact residuals, the difference
from the NLP's shooting nodes (the discretisation error), the friction-cone margins, the
complementarity of slip and friction, and the clearance to both walls along the whole rod.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.integrate import simpson, solve_ivp

from ..channels import Channel
from ..model.inputs import Friction, Wall
from .builder import region_suffix
from .patterns import ClampMode, Contact, Pattern, WallMode, region_values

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
    z, s0 = z0, 0.0
    for k, region in enumerate(pattern.regions):
        local = region_values(v, k)
        eps = region.wall.eps
        zC = run(z, s0, local["s_C"], n)
        at_C = zC if k == 0 else at_C
        thC = zC[0]
        if region.kind is Contact.POINT:
            fC = eps * local["R_C"] * _nr(thC) - local["T_C"] * _t(thC)
            n = n - fC
            z, s0 = zC, local["s_C"]
        else:
            wall = channel.wall(region.wall)
            z, n, c = _line_contact(channel, wall, eps, local, zC, n, points, svals, pieces, sols)
            contact = c if k == 0 else contact
            s0 = local["s_D"]
    z = run(z, s0, v["s_B"], n)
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
    p, mu = channel.p, v["mu"]
    z0, length, R_C = _contact_start(wall, p, sw, v, zC, n)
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
    #: two or more regions: the smallest clearance to each wall in each free span J (0-based, span J
    #: between regions J - 1 and J), away from the span's ends that touch that wall, by (J, wall)
    span_clearances: dict = field(default_factory=dict)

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

    def _span_dict(self) -> dict:
        if not self.span_clearances:
            return {}
        gaps = sorted(self.span_clearances.items(), key=lambda kv: (kv[0][0], kv[0][1].value))
        return {"span_clearances": {f"{w.value}@span{j}": g for (j, w), g in gaps}}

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
            **self._span_dict(),
            "problems": list(self.problems),
            "violations": list(self.violations),
        }


def verify(
    channel: Channel,
    friction: Friction,
    pattern: Pattern,
    v: dict[str, float],
    *,
    wall_mode,
    clamp_mode: ClampMode,
    slip_ref,
    dl_B_ref: float,
    nodes: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
    tol: float = 1e-6,
) -> tuple[Verification, Shape]:
    """Check the equilibrium ``v`` of ``pattern``; return the record and the fine-grid shape.

    ``nodes`` maps a segment name to (s positions, states (4, k)) of the NLP's shooting nodes.
    ``wall_mode`` and ``slip_ref`` are the first region's friction mode and rolling reference, or
    tuples of one per region. Region k's residuals and margins carry its suffix (``_2``, ...); a
    sequence of two or more regions is also checked for the order of its regions along the rod,
    the clearance to both walls in every free span (:attr:`Verification.span_clearances`) and
    H = M^2/2 - P: constant along every free span, and jumping across each region by the region's
    tangential force (none on a frictionless wall; docs/model.md).
    """
    ver = Verification(tol=tol)
    K = len(pattern.regions)
    modes = wall_mode if isinstance(wall_mode, tuple) else (wall_mode,) * K
    refs = tuple(slip_ref) if isinstance(slip_ref, (tuple, list)) else (slip_ref,) * K
    refs = refs + (0.0,) * (K - len(refs))
    empty = Shape(*(np.array([np.nan]) for _ in range(5)))
    bad = _non_finite(pattern, v)
    if bad:
        ver.problems.append(f"solution contains non-finite values ({', '.join(bad)})")
        return ver, empty
    if not nodes:
        raise ValueError("verify needs the NLP's shooting nodes (segment name -> (s, states))")
    segs = list(nodes.values())
    try:
        chain = _node_chain(channel, pattern, v, segs)
    except _IntegrationFailed as exc:
        ver.problems.append(f"re-integration failed: {exc}")
        return ver, empty
    r = ver.residuals
    cb = channel.clamp_b
    a = channel.clamp_a
    X0 = segs[0][1][:, 0]
    r["bc_A"] = float(np.max(np.abs(X0 - np.array([a.theta, a.x, a.y, v["M_A"]]))))
    r["ode_defect"] = chain.defect
    _boundary_B(r, segs[-1][1][:, -1], cb)
    for k, region in enumerate(pattern.regions):
        _region_geometry(
            ver,
            channel,
            region,
            region_values(v, k),
            segs[k][1][:, -1],
            segs[k + 1][1][:, 0],
            chain.contacts[k],
            region_suffix(k),
        )
    r["length"] = abs(v["s_B"] - (channel.s_b0 + v["dl_A"] - v["dl_B"]))
    _clamp_B(ver, friction, chain.forces[-1], v, clamp_mode, dl_B_ref, cb, tol)
    for k, region in enumerate(pattern.regions):
        _region_friction(
            ver,
            channel,
            friction,
            region,
            region_values(v, k),
            modes[k],
            refs[k],
            chain.contacts[k],
            region_suffix(k),
            tol,
        )
    if K > 1:
        _sequence_checks(ver, channel, pattern, v, chain, tol)

    # No penetration, along the whole rod.
    sh = chain.shape
    ver.clearance_outer, ver.clearance_inner = _clearances(chain, channel)
    if ver.clearance_outer < -tol:
        ver.violations.append(f"rod penetrates the outer wall by {-ver.clearance_outer:.3g}")
    if ver.clearance_inner < -tol:
        ver.violations.append(f"rod penetrates the inner wall by {-ver.clearance_inner:.3g}")
    # The channel, and the model, end at the clamps: the rod stays in front of both.
    for name, behind in _behind_clamps(sh, channel):
        if behind > tol:
            ver.violations.append(
                f"rod leaves the channel behind clamp {name} by {behind:.3g} (the model ends at the "
                "clamps: a rod bulging out of the channel's end is not modelled)"
            )
    for name, val in r.items():
        if not math.isfinite(val) or val > tol:
            ver.problems.append(f"residual {name} = {val:.3g} exceeds {tol:g}")
    return ver, sh


def _non_finite(pattern: Pattern, v: dict[str, float]) -> list[str]:
    """The values an equilibrium of ``pattern`` needs that are missing or not finite."""
    needed = ["M_A", "Q_A", "F_A", "s_B", "dl_A", "dl_B", "P_B", "Q_B"]
    for k, region in enumerate(pattern.regions):
        names = ["s_C", "theta_C", "R_C", "T_C", "S", "u_C"]
        if region.kind is Contact.LINE:
            names += ["theta_D", "R_D", "mu", "s_D", "u_D"]
        needed += [n + region_suffix(k) for n in names]
    return [k for k in needed if not math.isfinite(v.get(k, math.nan))]


def _region_geometry(ver: Verification, channel, region, v: dict, zC, X2, contact: dict, sfx: str) -> None:
    """Residuals of one region's contact: at C on the wall, tangent to it, and across it (a point:
    the state continuous; a line: the independently integrated contact ends where the NLP's does)."""
    r = ver.residuals
    _contact_C(r, channel, region, v, zC, sfx)
    if region.kind is Contact.POINT:
        r["cont_C" + sfx] = float(np.max(np.abs(X2 - zC)))
        return
    # the integrated contact must end where the NLP's does (the capstan law, or the general
    # equations, of the NLP against an independent integration), and the rod beyond D must
    # start from the wall state there
    c = contact
    r["line_end_u" + sfx] = abs(c["u_D"] - v["u_D"])
    r["line_end_theta" + sfx] = abs(c["theta_D"] - v["theta_D"])
    r["line_R_C" + sfx] = abs(c["R_C"] - v["R_C"]) / max(1.0, abs(v["R_C"]))
    r["start_D" + sfx] = float(np.max(np.abs(X2 - c["state_D"])))
    if not sfx:
        ver.line_load = (c["s"], c["q"])


def _clamp_B(
    ver: Verification, friction, n_last, v: dict, clamp_mode, dl_B_ref: float, cb, tol: float
) -> None:
    """Friction at B (Coulomb, |P_B| <= mu_B |Q_B|), from the re-integrated end force."""
    r = ver.residuals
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


def _region_friction(
    ver: Verification,
    channel,
    friction,
    region,
    v: dict,
    wall_mode,
    slip_ref: float,
    contact: dict,
    sfx: str,
    tol: float,
) -> None:
    """One region's normal forces, friction cone, curvature or normal load, slip and friction law."""
    r, m = ver.residuals, ver.margins
    wall = channel.wall(region.wall)
    sw = region.wall.eps
    mu_l = friction.mu_wall
    at = "" if not sfx else f" (region {int(sfx[1:])})"
    if region.kind is Contact.POINT:
        R, T = v["R_C"], v["T_C"]
        forces = {"R_C": R}
        m["wall_cone" + sfx] = mu_l * R - abs(T)
        ratio_err = lambda sgn: abs(T - sgn * mu_l * R)  # noqa: E731
        # the rod must curve at least as much as the wall at C: sw (kappa_w - M_C) >= 0
        g = wall.geometry(np.array([v["u_C"]]), channel.p)
        curv = sw * (float(g.kappa[0]) - v["M_C"])
        m["curvature_C" + sfx] = curv
        if curv < -tol:
            ver.violations.append(
                f"point contact with the rod flatter than the wall at C{at} (margin {curv:.3g}): line contact"
            )
    else:
        mu = v["mu"]
        forces = {"R_C": v["R_C"], "R_D": v["R_D"]}
        m["wall_cone" + sfx] = mu_l - abs(mu)
        ratio_err = lambda sgn: abs(mu - sgn * mu_l)  # noqa: E731
        length = v["s_D"] - v["s_C"]
        m["contact_length" + sfx] = length
        if length < -tol:
            ver.violations.append(f"line contact{at} of negative length {length:.3g}")
        q_min = contact.get("q_min", math.nan)
        m["normal_load" + sfx] = q_min
        if q_min < -tol:
            ver.violations.append(
                f"the wall pulls on the rod inside the line contact{at}: normal load q = {q_min:.3g} < 0"
            )
    for name, f in forces.items():
        m[f"normal_{name}{sfx}"] = f
        if f < -tol:
            ver.violations.append(f"wall pulls on the rod: {name}{sfx} = {f:.3g} < 0 (separation)")
    S = v["dl_A"] - v["s_C"] + float(wall.arc(np.array([v["u_C"]]), channel.p)[0])
    r["slip_def" + sfx] = abs(S - v["S"])
    dS = S - slip_ref
    if wall_mode is WallMode.ROLL:
        r["rolling" + sfx] = abs(dS)
        if m["wall_cone" + sfx] < -tol:
            cone = m["wall_cone" + sfx]
            ver.violations.append(f"rolling outside the friction cone{at} (margin {cone:.3g})")
    elif wall_mode is not None:
        sgn = wall_mode.sign
        r["sliding_law" + sfx] = ratio_err(sgn)
        if mu_l > 0 and sgn * dS < -tol:
            ver.violations.append(
                f"sliding against the friction force{at} (Delta S = {dS:.3g}, mode {wall_mode.value})"
            )


@dataclass
class _NodeChain:
    """The rod rebuilt from the NLP's nodes: per-segment forces, the largest interval defect, the
    shape on a fine grid, and (line contact) the independently integrated contact segment."""

    shape: Shape
    forces: list[np.ndarray]
    defect: float
    pieces: list  # (s0, s1, samples s, states (4, k), force) of each free segment
    contact: dict = field(default_factory=dict)  # the first region's (a line's integrated contact)
    contacts: list = field(default_factory=list)  # every region's ({} for a point)


#: samples per shooting interval of the verification (the nodes included): shape and clearance grid
_SAMPLES = 4
_CVODES = {"abstol": _ATOL, "reltol": _RTOL, "linear_multistep_method": "adams",
           "nonlinear_solver_iteration": "functional", "max_num_steps": 20000}  # fmt: skip


@functools.lru_cache(maxsize=32)
def _interval_integrator(m: int, samples: int) -> ca.Function:
    """All m shooting intervals of a segment as one stacked ODE in the interval variable tau in [0, 1]
    (each interval integrated from its own node), eq. (6)-(9) written here anew, integrated by
    CVODES (Adams, error-controlled to 1e-12): independent of the NLP's fixed-step RK4 and compiled."""
    Z = ca.SX.sym("Z", 4, m)
    n = ca.SX.sym("n", 2)
    h = ca.SX.sym("h")
    th, M = Z[0, :], Z[3, :]
    rhs = ca.vertcat(M, ca.cos(th), ca.sin(th), n[0] * ca.sin(th) - n[1] * ca.cos(th)) * h
    tau = np.linspace(0.0, 1.0, samples + 1)[1:]
    dae = {"x": ca.vec(Z), "p": ca.vertcat(n, h), "ode": ca.vec(rhs)}
    return ca.integrator(f"verify_intervals_{m}", "cvodes", dae, 0.0, tau, _CVODES)


def _segment(s_nodes: np.ndarray, X: np.ndarray, n: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(defect, samples s, states) of one free segment integrated interval by interval."""
    m = X.shape[1] - 1
    h = float(s_nodes[1] - s_nodes[0])
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(n)) and math.isfinite(h)):
        raise _IntegrationFailed("non-finite nodes, force or length")
    F = _interval_integrator(m, _SAMPLES)
    try:
        out = F(x0=X[:, :-1].reshape(-1, order="F"), p=np.r_[n, h])["xf"]
    except RuntimeError as exc:
        raise _IntegrationFailed(f"CVODES: {str(exc).splitlines()[-1][:120]}") from None
    Y = np.asarray(out).reshape(4, m, _SAMPLES, order="F")  # (state, interval, sample)
    if not np.all(np.isfinite(Y)):
        raise _IntegrationFailed("non-finite state in the re-integration")
    defect = float(np.max(np.abs(Y[:, :, -1] - X[:, 1:])))
    tau = np.linspace(0.0, 1.0, _SAMPLES + 1)
    s = np.concatenate([[s_nodes[0]], (s_nodes[:-1, None] + h * tau[None, 1:]).ravel()])
    states = np.concatenate([X[:, :1], Y.reshape(4, -1)], axis=1)
    return defect, s, states


def _node_chain(channel: Channel, pattern: Pattern, v: dict[str, float], segs: list) -> _NodeChain:
    """Every free segment integrated interval by interval from the NLP's nodes with the force
    rebuilt here in numpy from the scalar unknowns (point contact: the jump -f_C at the node's
    theta_C; line contact: the contact segment integrated along the wall). Multiple shooting's
    own check: it stays well conditioned under any tension (the one-pass integration from A grows
    like exp(sqrt(|F|) s))."""
    a = channel.clamp_a
    n1 = -(v["F_A"] * _t(a.theta) + v["Q_A"] * _nr(a.theta))
    forces = [n1]
    contacts: list[dict] = []
    for k, region in enumerate(pattern.regions):
        local = region_values(v, k)
        zC = segs[k][1][:, -1]
        eps = region.wall.eps
        n = forces[-1]
        if region.kind is Contact.POINT:
            contacts.append({})
            forces.append(n - (eps * local["R_C"] * _nr(zC[0]) - local["T_C"] * _t(zC[0])))
        else:
            contacts.append(_line_contact_fast(channel, channel.wall(region.wall), eps, local, zC, n))
            forces.append(contacts[-1]["n"])
    defect = 0.0
    svals, states, pieces = [], [], []
    for k, (s_nodes, X) in enumerate(segs):
        contact = contacts[k - 1] if k >= 1 else {}
        if contact and contact["length"] > 0:
            svals.append(contact["s"])
            states.append(contact["states"])
        d, s, st = _segment(s_nodes, X, forces[k])
        defect = max(defect, d)
        svals.append(s)
        states.append(st)
        pieces.append((float(s_nodes[0]), float(s_nodes[-1]), s, st, forces[k]))
    shape = Shape(np.concatenate(svals), *np.concatenate(states, axis=1))
    return _NodeChain(shape, forces, defect, pieces, contacts[0] if contacts else {}, contacts)


@functools.lru_cache(maxsize=32)
def _contact_integrator(wall, samples: int) -> ca.Function:
    """The line-contact equations z = (u, theta, P) along s = L tau (docs/model.md,
    "Line contact on a general wall"), written here from the wall's geometry, integrated by CVODES."""
    z = ca.SX.sym("z", 3)
    p = ca.SX.sym("p", wall.n_params)
    mu, sw, L = ca.SX.sym("mu"), ca.SX.sym("sw"), ca.SX.sym("L")
    W = wall.sx(z[0], p)
    direction = -1.0 if wall.tangent_parametrised else 1.0  # the circle's parameter decreases
    load = W["ddkappa"] + z[2] * W["kappa"]
    rhs = L * ca.vertcat(direction / W["speed"], W["kappa"], mu * sw * load + W["kappa"] * W["dkappa"])
    tau = np.linspace(0.0, 1.0, samples + 1)[1:]
    dae = {"x": z, "p": ca.vertcat(mu, sw, L, p), "ode": rhs}
    return ca.integrator("verify_contact", "cvodes", dae, 0.0, tau, _CVODES)


def _contact_start(wall, p, sw: float, v: dict, zC, n) -> tuple[np.ndarray, float, float]:
    """The state (u, theta, P) just past C on the contact, from the rod's state and force at C, the
    contact's length and the wall's reaction R_C at C: the shear jumps from its free value to
    -kappa_w'(C), so R_C = sw (-kappa_w'(C) - Q(C-)), and P loses the friction mu R_C."""
    u_C, thC = v["u_C"], float(zC[0])
    gC = wall.geometry(np.array([u_C]), p)
    P_L = -float(n @ _t(thC))
    Q_L = -float(n @ _nr(thC))
    R_C = sw * (-float(gC.dkappa[0]) - Q_L)
    return np.array([u_C, thC, P_L - v["mu"] * R_C]), v["s_D"] - v["s_C"], R_C


def _line_contact_fast(channel, wall, sw, v, zC, n) -> dict:
    """The contact segment C-D integrated along the wall from the node state at C: the force beyond
    D, the integrated end (u_D, theta_D), the rod state at D and the normal load along C-D."""
    p, mu = channel.p, v["mu"]
    z0, length, R_C = _contact_start(wall, p, sw, v, zC, n)
    # a contact of negative length is the analytic continuation the event search needs just past
    # line -> point (inadmissible, reported by the contact_length margin): integrated backwards
    if length != 0:
        try:
            out = _contact_integrator(wall, 40)(x0=z0, p=np.r_[mu, sw, length, np.asarray(p, float)])["xf"]
        except RuntimeError as exc:
            raise _IntegrationFailed(f"line contact: {str(exc).splitlines()[-1][:120]}") from None
        zz = np.concatenate([z0[:, None], np.asarray(out)], axis=1)
    else:
        zz = z0[:, None]
    if not np.all(np.isfinite(zz)):
        raise _IntegrationFailed("line contact: non-finite state")
    g = wall.geometry(zz[0], p)
    q = -sw * (g.ddkappa + zz[2] * g.kappa)
    grid = v["s_C"] + length * np.linspace(0.0, 1.0, zz.shape[1])
    u_D, thD, P_DL = (float(c) for c in zz[:, -1])
    gD = wall.geometry(np.array([u_D]), p)
    P_DR = P_DL - mu * v["R_D"]
    Q_DR = -float(gD.dkappa[0]) + sw * v["R_D"]
    return {
        "n": -P_DR * _t(thD) - Q_DR * _nr(thD),
        "u_D": u_D,
        "theta_D": thD,
        "R_C": R_C,
        "state_D": np.array([thD, float(gD.x[0]), float(gD.y[0]), float(gD.kappa[0])]),
        "q_min": float(np.min(q)),
        "s": grid,
        "q": q,
        "states": np.stack([zz[1], g.x, g.y, g.kappa]),
        "length": length,
    }


def _behind_clamps(sh: Shape, channel: Channel) -> tuple[tuple[str, float], tuple[str, float]]:
    """How far the rod reaches behind each clamp (>= 0; 0 when it stays in front of both): the
    largest distance of a point of ``sh`` behind the line through A across its direction of travel,
    and behind the line through B. The channel's walls end there (on the circle the lines are the
    radii through A and B)."""
    a, b = channel.clamp_a, channel.clamp_b
    da = (sh.x - a.x) * math.cos(a.theta) + (sh.y - a.y) * math.sin(a.theta)
    db = (b.x - sh.x) * math.cos(b.theta) + (b.y - sh.y) * math.sin(b.theta)
    return ("A", max(0.0, -float(np.min(da)))), ("B", max(0.0, -float(np.min(db))))


def _clearances(ch: _NodeChain, channel: Channel) -> tuple[float, float]:
    """Smallest clearance to the outer and inner wall along the whole rod.

    All samples at once; around the smallest sample of each free segment the rod is expanded to
    third order from the ODE (r' = t, r'' = M n_left, r''' = dM/ds n_left - M^2 t, with dM/ds = n . nu
    for the segment's force) and the clearance minimised on that curve: the grid error
    (sample spacing ~ 0.02) is removed, to ~1e-9.
    """
    sh = ch.shape
    out = []
    # the same points as one by one, in three vectorised calls per wall (the shape and every node;
    # the local curves; their parabola vertices): a projection on a general wall costs a CasADi call
    xs = np.concatenate([sh.x] + [st[1] for *_, st, _ in ch.pieces])
    ys = np.concatenate([sh.y] + [st[2] for *_, st, _ in ch.pieces])
    bounds = np.cumsum([sh.x.size] + [st.shape[1] for *_, st, _ in ch.pieces])
    for w in (Wall.OUTER, Wall.INNER):
        gaps = channel.clearance_minima(xs, ys, w, bounds)  # exact at each group's minimum
        best = float(np.min(gaps[: bounds[0]]))
        curves, spans = [], []
        for i, (_s0, _s1, s, st, n) in enumerate(ch.pieces):
            gap = gaps[bounds[i] : bounds[i + 1]]
            j = int(np.argmin(gap))
            hs = float(s[1] - s[0]) if s.size > 1 else 0.0
            if hs <= 0:
                continue
            th, x, y, M = st[:, j]
            t = np.array([math.cos(th), math.sin(th)])
            nl = np.array([-math.sin(th), math.cos(th)])
            dM = n[0] * math.sin(th) - n[1] * math.cos(th)
            c3 = dM * nl - M * M * t

            def curve(d, x=x, y=y, t=t, nl=nl, M=M, c3=c3):
                d = np.asarray(d, float)
                return (np.array([x, y])[:, None] + np.outer(t, d) + np.outer(M * nl, d**2 / 2)
                        + np.outer(c3, d**3 / 6))  # fmt: skip

            lo = -hs if j > 0 else 0.0
            hi = hs if j < s.size - 1 else 0.0
            d = np.linspace(lo, hi, 65)
            curves.append((curve, d))
            spans.append(curve(d))
        if not spans:
            out.append(best)
            continue
        r = np.concatenate(spans, axis=1)
        g_all = channel.clearance_minima(r[0], r[1], w, 65 * np.arange(1, len(curves) + 1))
        vertices = []
        for k_piece, (curve, d) in enumerate(curves):
            g = g_all[65 * k_piece : 65 * (k_piece + 1)]
            k = int(np.argmin(g))
            best = min(best, float(g[k]))
            if 0 < k < d.size - 1:
                den = g[k - 1] - 2 * g[k] + g[k + 1]
                if den > 0:  # the vertex of the parabola through the three smallest
                    vertices.append(curve([d[k] + 0.5 * (d[1] - d[0]) * (g[k - 1] - g[k + 1]) / den]))
        if vertices:
            rv = np.concatenate(vertices, axis=1)
            best = min(best, float(np.min(channel.clearance(rv[0], rv[1], w))))
        out.append(best)
    return out[0], out[1]


def _boundary_B(r: dict, zB: np.ndarray, cb) -> None:
    """Residuals of the clamp-B conditions (eq. 13-15) for the rod's end state ``zB``."""
    r["bc_B_theta"] = abs(zB[0] - cb.theta)
    r["bc_B_x"] = abs(zB[1] - cb.x)
    r["bc_B_y"] = abs(zB[2] - cb.y)


def _contact_C(r: dict, channel: Channel, region, v: dict, zC: np.ndarray, sfx: str = "") -> None:
    """Residuals of the contact at C for the rod's state ``zC`` there: on the wall, tangent to it,
    at the NLP's angle, and (line contact) with the wall's curvature (names with the region's
    suffix ``sfx``; ``v`` under a single contact's names)."""
    wall = channel.wall(region.wall)
    u = zC[0] if wall.tangent_parametrised else v["u_C"]
    wx, wy = channel.wall_point(u, region.wall)
    r["contact_C" + sfx] = math.hypot(zC[1] - wx, zC[2] - wy)
    g = wall.geometry(np.array([u]), channel.p)
    if not wall.tangent_parametrised:
        # tangency: the rod's direction is the wall's (sin of the angle between them, and the right branch)
        cross = math.cos(zC[0]) * float(g.ty[0]) - math.sin(zC[0]) * float(g.tx[0])
        dot = math.cos(zC[0]) * float(g.tx[0]) + math.sin(zC[0]) * float(g.ty[0])
        r["tangent_C" + sfx] = abs(cross) if dot > 0 else 2.0
    r["theta_C" + sfx] = abs(zC[0] - v["theta_C"])
    if region.kind is Contact.LINE:
        r["curvature_C" + sfx] = abs(zC[3] - float(g.kappa[0]))


#: a clearance sample counts as rising away from a span end that touches the wall unless it falls by
#: more than this [-] (round-off of the projections)
_RISE_TOL = 1e-12


def _span_gap(
    channel: Channel, wall: Wall, s: np.ndarray, st: np.ndarray, touch_start: bool, touch_end: bool
) -> float:
    """The smallest clearance to ``wall`` along one free span's samples, away from the ends that touch
    that wall: from such an end the clearance rises from 0, and that rise (up to its first local
    maximum) is the end's own contact, not a new one. With nothing left, the largest clearance.
    The minimum is refined by the parabola through its neighbouring samples."""
    gap = np.asarray(channel.clearance(st[1], st[2], wall), dtype=float)
    lo, hi = 0, gap.size
    if touch_start:
        while lo + 1 < hi and gap[lo + 1] >= gap[lo] - _RISE_TOL:
            lo += 1
    if touch_end:
        while hi - 2 >= lo and gap[hi - 2] >= gap[hi - 1] - _RISE_TOL:
            hi -= 1
    if hi - lo <= 1 and (touch_start or touch_end):
        return float(np.max(gap))
    j = lo + int(np.argmin(gap[lo:hi]))
    best = float(gap[j])
    if 0 < j < gap.size - 1:
        den = gap[j - 1] - 2 * gap[j] + gap[j + 1]
        if den > 0:
            best = min(best, float(gap[j] - 0.125 * (gap[j - 1] - gap[j + 1]) ** 2 / den))
    return best


def _energy(st: np.ndarray, n: np.ndarray) -> np.ndarray:
    """H = M^2/2 - P, P = -n . t(theta), on a free segment's samples (constant there: docs/model.md)."""
    return 0.5 * st[3] ** 2 + n[0] * np.cos(st[0]) + n[1] * np.sin(st[0])


def _sequence_checks(
    ver: Verification, channel: Channel, pattern: Pattern, v: dict, chain, tol: float
) -> None:
    """What a sequence of regions adds: the regions in order along the rod, the clearance to both walls
    in every free span, and H = M^2/2 - P constant along free spans, jumping across each region by
    its tangential force: T_C at a point, T_C + mu integral(q) + T_D along a line (docs/model.md)."""
    spans = pattern.spans(v)
    regions = pattern.regions
    for j, (a, b) in enumerate(spans):
        ver.margins[f"span_length@span{j}"] = b - a
        if b - a < -tol:
            ver.violations.append(
                f"contact regions out of order along the rod: span {j} of length {b - a:.3g}"
            )
    for j, (_s0, _s1, s, st, _n) in enumerate(chain.pieces):
        for wall in (Wall.OUTER, Wall.INNER):
            start = j > 0 and regions[j - 1].wall is wall
            end = j < len(regions) and regions[j].wall is wall
            ver.span_clearances[(j, wall)] = _span_gap(channel, wall, s, st, start, end)
    H = [_energy(st, n) for *_, st, n in chain.pieces]
    scale = max(1.0, max(float(np.max(np.abs(h))) for h in H))
    for j, h in enumerate(H):
        ver.residuals[f"energy@span{j}"] = float(np.max(h) - np.min(h)) / scale
    for k, region in enumerate(regions):
        local = region_values(v, k)
        jump = float(H[k + 1][0] - H[k][-1])
        if region.kind is Contact.POINT:
            tangential = local["T_C"]
        else:
            c = chain.contacts[k]
            load = float(simpson(c["q"], x=c["s"])) if c["s"].size > 2 else 0.0
            tangential = local["T_C"] + local["mu"] * load + local["T_D"]
        ver.residuals["energy_jump" + region_suffix(k)] = abs(jump - tangential) / scale
