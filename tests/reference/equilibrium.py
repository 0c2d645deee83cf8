"""What one refined equilibrium holds: the contact regions, the clamp forces, the energy, the shape."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.integrate import solve_ivp

from .geometry import LEFT
from .lgl import gauss, interpolation_matrix, lgl
from .vessel import Vessel

__all__ = ["Region", "Contact", "FreePiece", "Equilibrium", "side_name"]

#: a gap minimum within NEAR_END piece lengths of an end touching that wall, and below GAP_FLOOR
#: [r_o] in size, is that end's own touch (see ``Equilibrium._piece_minima``)
NEAR_END = 0.05
GAP_FLOOR = 1e-10


def side_name(side: int) -> str:
    """'left' or 'right' (on the paper's circle: outer and inner)."""
    return "left" if side == LEFT else "right"


@dataclass(frozen=True)
class Region:
    """One contact region of a contact set: the wall side and whether it is a line contact."""

    side: int
    line: bool

    def __str__(self) -> str:
        return f"{side_name(self.side)} {'line' if self.line else 'point'}"


@dataclass(frozen=True)
class Contact:
    """A contact region of an equilibrium and its loads.

    Attributes
    ----------
    side : int
        +1 the left wall, -1 the right wall.
    line : bool
        Line contact (the rod lies on the wall from ``s_from`` to ``s_to``) or point contact.
    s_from, s_to : float
        Arc length on the rod [r_o] (equal for a point contact).
    u_from, u_to : float
        Centreline parameter of the wall points [r_o].
    force : float
        Point contact: the normal force R >= 0 [EI/r_o^2]. Line contact: the total normal load,
        R_C + R_D + integral of q ds.
    tangential : float
        Point contact: the tangential component of the wall force (0 for a frictionless wall; its
        size is the discretisation error) [EI/r_o^2]; line contact: the mismatch of the axial
        force P between the two ends and the first integral P = P_C + (kappa_w^2 - kappa_C^2)/2.
    moment : float
        Point contact: M at the contact [EI/r_o]; line contact: M at C (= kappa_w there).
    margin : float
        Point contact: sw (kappa_w - M) >= 0, the curvature margin (0 where it opens into a line);
        line contact: the contact length [r_o].
    couple : float
        Jump of M across the point contact, or the larger mismatch M - kappa_w at C and D (0 at a
        true minimiser; its size is the discretisation error) [EI/r_o].
    r_c, r_d : float
        Line contact: the concentrated normal forces at its ends C and D [EI/r_o^2].
    q_c, q_d, q_min : float
        Line contact: the distributed normal load at C, at D and its minimum [EI/r_o^3].
    axial : float
        Line contact: the axial compression P at C [EI/r_o^2].
    """

    side: int
    line: bool
    s_from: float
    s_to: float
    u_from: float
    u_to: float
    force: float
    tangential: float
    moment: float
    margin: float
    couple: float
    r_c: float = math.nan
    r_d: float = math.nan
    q_c: float = math.nan
    q_d: float = math.nan
    q_min: float = math.nan
    axial: float = math.nan

    @property
    def region(self) -> Region:
        return Region(self.side, self.line)

    def describe(self) -> str:
        if self.line:
            return (
                f"{side_name(self.side)} line s = [{self.s_from:.6f}, {self.s_to:.6f}] "
                f"R_C = {self.r_c:.6g}, R_D = {self.r_d:.6g}, q = {self.q_c:.6g}..{self.q_d:.6g}, "
                f"total {self.force:.6g}"
            )
        return f"{side_name(self.side)} point s = {self.s_from:.6f} R = {self.force:.6g}"

    def to_dict(self) -> dict:
        d = {
            "side": side_name(self.side),
            "kind": "line" if self.line else "point",
            "s_from": self.s_from,
            "s_to": self.s_to,
            "u_from": self.u_from,
            "u_to": self.u_to,
        }
        if self.line:
            d.update(
                R_C=self.r_c,
                R_D=self.r_d,
                q_C=self.q_c,
                q_D=self.q_d,
                q_min=self.q_min,
                total_load=self.force,
                P=self.axial,
                length=self.margin,
            )
        else:
            d.update(R=self.force, M=self.moment, curvature_margin=self.margin)
        return d


@dataclass(frozen=True)
class FreePiece:
    """A free span of the rod: theta on the LGL nodes of [s0, s0 + length] and its constant force.

    Attributes
    ----------
    s0, length : float
        Start and length [r_o].
    theta : ndarray
        theta on the n + 1 LGL nodes [rad].
    start : tuple of float
        (x, y) at s0 [r_o].
    force : ndarray
        n = (F_x, F_y), the force of the part beyond on the part before (constant: no load on a
        free span) [EI/r_o^2].
    """

    s0: float
    length: float
    theta: np.ndarray
    start: tuple[float, float]
    force: np.ndarray

    @property
    def n(self) -> int:
        return self.theta.size - 1

    def _tau(self, s: np.ndarray) -> np.ndarray:
        return 2.0 * (np.asarray(s, float) - self.s0) / self.length - 1.0

    def theta_at(self, s: np.ndarray) -> np.ndarray:
        """theta at arc lengths s in the piece [rad] (the degree-n interpolant)."""
        return interpolation_matrix(self.n, self._tau(s)) @ self.theta

    def moment_nodes(self) -> np.ndarray:
        """M = theta' on the nodes [EI/r_o]."""
        return (2.0 / self.length) * (lgl(self.n)[2] @ self.theta)

    def moment_at(self, s: np.ndarray) -> np.ndarray:
        return interpolation_matrix(self.n, self._tau(s)) @ self.moment_nodes()

    def point_at(self, s: np.ndarray) -> np.ndarray:
        """(x, y) at arc lengths s: the start plus a Gauss quadrature of (cos, sin) theta, shape (m, 2)."""
        s = np.atleast_1d(np.asarray(s, float))
        if s.size > 1000:
            # in blocks: the interpolation matrix has (n + 8)(n + 1) entries per point
            return np.vstack([self.point_at(b) for b in np.array_split(s, -(-s.size // 1000))])
        xi, w = gauss(self.n + 8)
        half = (s - self.s0) / 2
        nodes = self.s0 + half[:, None] * (xi[None, :] + 1)
        th = self.theta_at(nodes.ravel()).reshape(nodes.shape)
        x = self.start[0] + half * (np.cos(th) @ w)
        y = self.start[1] + half * (np.sin(th) @ w)
        return np.c_[x, y]

    @property
    def end(self) -> float:
        return self.s0 + self.length


@dataclass(frozen=True)
class Equilibrium:
    """A refined (stage-2) equilibrium at one Delta_l, B stuck, frictionless walls.

    Attributes
    ----------
    vessel : Vessel
    dl : float
        Delta_l = L - L_ref [r_o].
    n : int
        LGL intervals per free piece.
    contacts : tuple of Contact
        In order along the rod from A.
    pieces : tuple of FreePiece
        The free spans, len(contacts) + 1 of them.
    f_a, q_a, m_a : float
        At A: the axial compression P(0) = F_A (the paper's input force) [EI/r_o^2], the shear
        Q(0) = -n . nu [EI/r_o^2] and M_A = theta'(0) [EI/r_o].
    p_b, q_b, m_b : float
        At B: P(L) = -n . t(theta_B), Q(L) = -n . nu(theta_B) [EI/r_o^2], M_B = theta'(L) [EI/r_o].
        (The library reports the clamp's lateral reaction, n . nu = -Q(L).)
    energy : float
        Bending energy [EI/r_o].
    hamiltonian : float
        H = M^2/2 - P (constant along the rod for frictionless contacts; = -F_hand = -dE/dDelta_l)
        [EI/r_o^2], from the length multiplier.
    h_spread : float
        The largest deviation of M^2/2 - P from ``hamiltonian`` over the free pieces' nodes.
    min_eig : float
        Smallest eigenvalue of the reduced Hessian (< 0: not a minimiser).
    kkt : float
        Infinity norm of the KKT residual.
    """

    vessel: Vessel
    dl: float
    n: int
    contacts: tuple[Contact, ...]
    pieces: tuple[FreePiece, ...]
    f_a: float
    q_a: float
    m_a: float
    p_b: float
    q_b: float
    m_b: float
    energy: float
    hamiltonian: float
    h_spread: float
    min_eig: float
    kkt: float
    iterations: int = 0
    state: tuple = field(default=(), repr=False, compare=False)

    @property
    def regions(self) -> tuple[Region, ...]:
        return tuple(c.region for c in self.contacts)

    @property
    def length(self) -> float:
        return self.vessel.length(self.dl)

    @property
    def clamp_ratio(self) -> float:
        """|P_B| / |Q_B|: clamp B slips where it reaches mu_B."""
        return abs(self.p_b) / abs(self.q_b) if self.q_b != 0 else math.inf

    def clamp_margin(self, mu_b: float) -> float:
        """mu_B |Q_B| - |P_B| (>= 0 while B holds) [EI/r_o^2]."""
        return mu_b * abs(self.q_b) - abs(self.p_b)

    @property
    def hand_force(self) -> float:
        """F_hand = F_A - M_A^2/2 = dE/dDelta_l, the work-conjugate of the input [EI/r_o^2]."""
        return self.f_a - self.m_a**2 / 2

    def pattern(self) -> str:
        """The contact set as text, e.g. 'left point, left line'."""
        return ", ".join(str(c.region) for c in self.contacts) or "free"

    # -- the shape -------------------------------------------------------------------------
    def shape(self, s: np.ndarray) -> np.ndarray:
        """(x, y, theta) at arc lengths ``s`` in [0, L], shape (m, 3)."""
        s = np.atleast_1d(np.asarray(s, float))
        out = np.empty((s.size, 3))
        done = np.zeros(s.size, bool)
        for p in self.pieces:
            sel = (~done) & (s >= p.s0 - 1e-14) & (s <= p.end + 1e-14)
            if sel.any():
                out[sel, :2] = p.point_at(s[sel])
                out[sel, 2] = p.theta_at(s[sel])
                done |= sel
        for j, c in enumerate(self.contacts):
            sel = (~done) & (s >= c.s_from) & (s <= c.s_to)
            if sel.any():
                u = self._wall_u(c, s[sel])
                w = self.vessel.channel.wall(u, c.side)
                out[sel, :2] = w[:, :2]
                # theta follows the wall's tangent, on the branch of the piece before C
                out[sel, 2] = self._unwrap(np.arctan2(w[:, 3], w[:, 2]), self.pieces[j].theta[-1])
                done |= sel
        if not done.all():
            raise ValueError(f"shape: s outside [0, {self.length!r}] [r_o]")
        return out

    @staticmethod
    def _unwrap(a: np.ndarray, ref: float) -> np.ndarray:
        return a + 2 * np.pi * np.round((ref - a) / (2 * np.pi))

    def _wall_u(self, c: Contact, s: np.ndarray) -> np.ndarray:
        """Wall parameter of the rod points s on a line contact (Newton on the wall's arc length)."""
        ch = self.vessel.channel
        xi, w = gauss(32)
        target = s - c.s_from
        u = c.u_from + target * (c.u_to - c.u_from) / max(c.s_to - c.s_from, 1e-300)
        for _ in range(30):
            half = (u - c.u_from) / 2
            nodes = c.u_from + half[:, None] * (xi[None, :] + 1)
            sigma = ch.wall(nodes.ravel(), c.side)[:, 7].reshape(nodes.shape)
            du = (half * (sigma @ w) - target) / ch.wall(u, c.side)[:, 7]
            u = u - du
            if np.abs(du).max() < 1e-15:
                break
        return u

    def gaps(self, s: np.ndarray) -> np.ndarray:
        """Gaps to the left and right walls at arc lengths ``s``, shape (m, 2) [r_o]."""
        return self.vessel.channel.coords(self.shape(s)[:, :2])[:, 2:]

    def piece_gap_minima(self, k: int) -> list[tuple[int, float, float]]:
        """Local minima of free piece k's gap to each wall: (side, s, gap).

        An end of the piece that touches a wall is left out for that wall (the gap is 0 there and
        grows away from it); the other ends count. Interior minima are located by Newton's method
        on g'(s) = 0 with the exact derivatives of the gap along the rod, to round-off in s.
        """
        return self._gap_minima[k]

    @cached_property
    def _gap_minima(self) -> list[list[tuple[int, float, float]]]:
        return [self._piece_minima(k) for k in range(len(self.pieces))]

    def _piece_minima(self, k: int) -> list[tuple[int, float, float]]:
        p = self.pieces[k]
        ch = self.vessel.channel
        touch_start = self.contacts[k - 1].side if k > 0 else 0
        touch_end = self.contacts[k].side if k < len(self.contacts) else 0
        m = 2 * p.n + 40
        s = p.s0 + p.length * (1 - np.cos(np.linspace(0, np.pi, m))) / 2
        g = ch.coords(p.point_at(s))[:, 2:]
        out = []
        for col, side in ((0, 1), (1, -1)):
            gi = g[:, col]
            if touch_start != side:
                out.append((side, p.s0, float(gi[0])))
            if touch_end != side:
                out.append((side, p.end, float(gi[-1])))
            idx = np.flatnonzero((gi[1:-1] <= gi[:-2]) & (gi[1:-1] <= gi[2:])) + 1
            # a minimum far from the wall needs no exact value (it is no event's root)
            far = gi[idx] > 0.25 * ch.half_width
            out += [(side, float(s[i]), float(gi[i])) for i in idx[far]]
            idx = idx[~far]
            if idx.size == 0:
                continue
            lo, hi, sc = s[idx - 1], s[idx + 1], s[idx].copy()
            for _ in range(12):
                xy = p.point_at(sc)
                d = ch.gap_derivs(xy[:, 0], xy[:, 1], p.theta_at(sc), p.moment_at(sc))
                g1, g2 = d[:, 3 * col + 1], d[:, 3 * col + 2]
                step = np.where(g2 > 0, -g1 / np.where(g2 > 0, g2, 1.0), 0.0)
                new = np.clip(sc + step, lo, hi)
                done = np.abs(new - sc) <= 1e-15 * p.length
                sc = new
                if done.all():
                    break
            gv = ch.coords(p.point_at(sc))[:, 2 + col]
            # next to an end that touches this wall the gap rises from 0 like (margin/2) x^2 or,
            # at a line end, R x^3/6: there round-off makes "minima" at the 1e-13 floor. Those
            # are the end's own touch, watched by its margin and R, not a new contact.
            near = np.zeros(sc.size, bool)
            if touch_start == side:
                near |= sc - p.s0 < NEAR_END * p.length
            if touch_end == side:
                near |= p.end - sc < NEAR_END * p.length
            keep = ~(near & (np.abs(gv) < GAP_FLOOR))
            out += [(side, float(a), float(b)) for a, b in zip(sc[keep], gv[keep], strict=True)]
        return out

    def sampled_check(self, m: int = 20001) -> tuple[float, float]:
        """A posteriori check on m uniformly spaced points of the rod, independent of the pieces' minima.

        Returns (the smallest gap anywhere, the smallest local minimum of a gap more than two
        samples away from every contact region) [r_o]: no penetration if the first is >= 0 (to
        round-off), no missed contact if the second is > 0. (Next to a contact the gap rises from
        0 monotonically, like x^2 at a point and x^3 at a line's end, so it has no minimum there.)
        """
        s = np.linspace(0.0, self.length, m)
        gaps = self.gaps(s)
        ds = s[1] - s[0]
        near = np.zeros(m, bool)
        for c in self.contacts:
            near |= (s > c.s_from - 2 * ds) & (s < c.s_to + 2 * ds)
        lowest = math.inf
        for g in gaps.T:
            interior = np.flatnonzero((g[1:-1] <= g[:-2]) & (g[1:-1] <= g[2:])) + 1
            for i in [*interior, 0, m - 1]:
                if not near[i]:
                    lowest = min(lowest, float(g[i]))
        return float(gaps.min()), lowest

    def min_free_gap(self) -> tuple[float, int, int, float]:
        """The smallest gap of the free pieces: (gap, piece, side, s)."""
        best = (math.inf, -1, 0, math.nan)
        for k in range(len(self.pieces)):
            for side, s, g in self.piece_gap_minima(k):
                if g < best[0]:
                    best = (g, k, side, s)
        return best

    # -- an independent check of the free spans --------------------------------------------
    def ode_residual(self) -> float:
        """Integrate each free span's elastica from its start (DOP853, rtol 1e-13) and compare its end.

        theta' = M, M' = F_x sin theta - F_y cos theta, x' = cos theta, y' = sin theta with
        n = (F_x, F_y) the span's force from the multipliers (Liu & Chen 2012, eq. 6-9). Returns
        the largest difference of (theta, M, x, y) at the span ends [rad, EI/r_o, r_o].
        """
        worst = 0.0
        for p in self.pieces:
            fx, fy = p.force
            m = p.moment_nodes()

            def rhs(_s, z, fx=fx, fy=fy):
                return [z[1], fx * np.sin(z[0]) - fy * np.cos(z[0]), np.cos(z[0]), np.sin(z[0])]

            z0 = [p.theta[0], m[0], p.start[0], p.start[1]]
            sol = solve_ivp(rhs, (p.s0, p.end), z0, method="DOP853", rtol=1e-13, atol=1e-13)
            xe = p.point_at([p.end])[0]
            ref = np.array([p.theta[-1], m[-1], xe[0], xe[1]])
            worst = max(worst, float(np.abs(sol.y[:, -1] - ref).max()))
        return worst

    def summary(self) -> dict:
        """The outputs as plain numbers (for tables)."""
        return {
            "dl": self.dl,
            "pattern": self.pattern(),
            "F_A": self.f_a,
            "Q_A": self.q_a,
            "M_A": self.m_a,
            "P_B": self.p_b,
            "Q_B": self.q_b,
            "M_B": self.m_b,
            "ratio_B": self.clamp_ratio,
            "energy": self.energy,
            "H": self.hamiltonian,
            "contacts": [c.to_dict() for c in self.contacts],
        }
