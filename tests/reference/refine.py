"""Stage 2: the energy minimised with the contact points among the unknowns.

For a given contact set (regions in order along the rod, each a point or a line contact on the
left or right wall) the rod is cut into free pieces between consecutive contacts. Unknowns:

- on free piece k: theta on the N + 1 Legendre-Gauss-Lobatto nodes of [s_k, s_k + l_k] and the
  length l_k;
- a point contact: the centreline parameter u_j of its wall point;
- a line contact: the parameters u_C, u_D of its ends (the rod lies on the wall between them).

The energy is sum_k (1/l_k) sum_i w_i ((D theta_k)_i)^2 (exact for the degree-N polynomial) plus,
for each line contact, integral of kappa_w^2/2 along the wall (Gauss-Legendre in u). Constraints:
theta_A and theta_B at the clamps; each free piece's displacement
(l_k/2) sum_i w_i (cos theta, sin theta)_i = end point - start point, the points being A, B or the
wall points r_w(u) of the neighbouring contacts; tangency t(theta) x t_w(u) = 0 at every piece end
on a contact; sum of the lengths (the line contacts' wall arc lengths included) = L.
The minimiser's KKT point is found by Ipopt and polished by Newton on the KKT system (so the
multipliers, which carry the forces, are exact to round-off for the discrete problem).
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache

import casadi as ca
import numpy as np
import scipy.linalg

from .equilibrium import Contact, Equilibrium, FreePiece, Region
from .lgl import gauss, lgl
from .uniform import Placement
from .vessel import Vessel

__all__ = ["Problem", "problem", "initial_guess", "SolveError"]

#: Gauss-Legendre nodes on a line contact (exact for arcs; spectral for a narrowing)
LINE_QUAD = 24


class SolveError(RuntimeError):
    """Stage 2 did not converge (the message says where)."""


class Problem:
    """The stage-2 problem for one vessel, contact set and N, built once (CasADi SX).

    Parameters
    ----------
    vessel : Vessel
    regions : tuple of Region
        The contact set in order from A.
    n : int
        LGL intervals per free piece.
    """

    def __init__(self, vessel: Vessel, regions: tuple[Region, ...], n: int) -> None:
        self.vessel, self.regions, self.n = vessel, tuple(regions), n
        tau, w, dmat, _ = lgl(n)
        wall = vessel.channel.wall_sx
        a, b = vessel.clamp_a, vessel.clamp_b
        npieces = len(self.regions) + 1
        self.npieces = npieces
        th = [ca.SX.sym(f"theta{k}", n + 1) for k in range(npieces)]
        ell = [ca.SX.sym(f"l{k}") for k in range(npieces)]
        us = []
        for j, r in enumerate(self.regions):
            us.append(ca.SX.sym(f"u{j}", 2 if r.line else 1))
        length = ca.SX.sym("L")
        parts = []
        for k in range(npieces):
            parts += [th[k], ell[k]]
        parts += us
        x = ca.vertcat(*parts)
        # index maps into x
        self.i_theta, self.i_ell, self.i_u = [], [], []
        off = 0
        for _k in range(npieces):
            self.i_theta.append(np.arange(off, off + n + 1))
            self.i_ell.append(off + n + 1)
            off += n + 2
        for r in self.regions:
            m = 2 if r.line else 1
            self.i_u.append(np.arange(off, off + m))
            off += m
        self.nx = off

        def geo(u, side):
            return wall(u, float(side))

        energy = 0
        for k in range(npieces):
            energy += ca.dot(w, (ca.mtimes(dmat, th[k])) ** 2) / ell[k]
        xi, wq = gauss(LINE_QUAD)
        line_len = []
        for j, r in enumerate(self.regions):
            if not r.line:
                continue
            uc, ud = us[j][0], us[j][1]
            half = (ud - uc) / 2
            lj, ej = 0, 0
            for q in range(LINE_QUAD):
                gq = geo(uc + half * (xi[q] + 1), r.side)
                lj += wq[q] * gq[7]
                ej += wq[q] * gq[4] ** 2 * gq[7] / 2
            line_len.append(half * lj)
            energy += half * ej

        rows = []
        self.rows = {}

        def add(key, expr):
            self.rows[key] = np.arange(
                sum(r.numel() for r in rows), sum(r.numel() for r in rows) + expr.numel()
            )
            rows.append(expr)

        add("theta_a", th[0][0] - a.theta)
        add("theta_b", th[-1][n] - b.theta)
        for k in range(npieces):
            if k == 0:
                start = ca.vertcat(a.x, a.y)
            else:
                r, u = self.regions[k - 1], us[k - 1]
                start = geo(u[1] if r.line else u[0], r.side)[:2]
            if k == npieces - 1:
                end = ca.vertcat(b.x, b.y)
            else:
                r, u = self.regions[k], us[k]
                end = geo(u[0], r.side)[:2]
            disp = (ell[k] / 2) * ca.vertcat(ca.dot(w, ca.cos(th[k])), ca.dot(w, ca.sin(th[k])))
            add(("pos", k), start + disp - end)
        for j, r in enumerate(self.regions):
            u = us[j]
            g_in = geo(u[0], r.side)
            g_out = geo(u[1] if r.line else u[0], r.side)
            t_in, t_out = th[j][n], th[j + 1][0]
            add(("tan_in", j), ca.cos(t_in) * g_in[3] - ca.sin(t_in) * g_in[2])
            add(("tan_out", j), ca.cos(t_out) * g_out[3] - ca.sin(t_out) * g_out[2])
            if r.line:
                # M continuous at C and D: M = kappa_w there. The minimiser satisfies it, but as a
                # natural condition only: the energy is cubic in the position of a line contact's
                # end (the released energy is (M - kappa_w)^2/2 per length), so without this row
                # the reduced Hessian is singular there and u_C, u_D are known to sqrt(round-off)
                m_in = (2 / ell[j]) * ca.mtimes(dmat[n : n + 1, :], th[j])
                m_out = (2 / ell[j + 1]) * ca.mtimes(dmat[0:1, :], th[j + 1])
                add(("curv_in", j), m_in - g_in[4])
                add(("curv_out", j), m_out - g_out[4])
        add("length", sum(ell) + sum(line_len) - length)
        g = ca.vertcat(*rows)
        self.ng = g.numel()
        self._energy = ca.Function("E", [x], [energy])
        lam = ca.SX.sym("lam", self.ng)
        lag = energy + ca.dot(lam, g)
        grad = ca.gradient(lag, x)
        kkt = ca.vertcat(grad, g)
        z = ca.vertcat(x, lam)
        self._kkt = ca.Function("kkt", [z, length], [kkt, ca.jacobian(kkt, z)])
        self._nlp = {"x": x, "p": length, "f": energy, "g": g}
        self._line_len = ca.Function("line_len", [x], line_len or [ca.SX(0)])

    @property
    def _ipopt(self) -> ca.Function:
        # built on first use only: continuation steps are Newton solves of the KKT system
        if not hasattr(self, "_ipopt_fn"):
            opts = {
                "ipopt.print_level": 0,
                "print_time": False,
                "ipopt.tol": 1e-12,
                "ipopt.max_iter": 500,
                "ipopt.sb": "yes",
            }
            self._ipopt_fn = ca.nlpsol("refine", "ipopt", self._nlp, opts)
        return self._ipopt_fn

    # -- solving ---------------------------------------------------------------------------
    def solve(
        self, length: float, x0: np.ndarray, lam0: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """KKT point from the guess: Newton (least-squares multipliers if none given), else Ipopt then Newton.

        Returns (x, lam, iterations); raises :class:`SolveError` if neither converges.
        """
        try:
            return self.newton(length, x0, self.multipliers(length, x0) if lam0 is None else lam0)
        except SolveError:
            pass
        sol = self._ipopt(x0=x0, p=length, lbg=0.0, ubg=0.0)
        st = self._ipopt.stats()
        x1 = np.asarray(sol["x"]).ravel()
        lam1 = np.asarray(sol["lam_g"]).ravel()
        if not st["success"] and st["return_status"] not in ("Solved_To_Acceptable_Level",):
            raise SolveError(f"Ipopt: {st['return_status']} (contact set {self.regions}, L = {length!r})")
        x2, lam2, it = self.newton(length, x1, lam1)
        return x2, lam2, it + st["iter_count"]

    def multipliers(self, length: float, x: np.ndarray) -> np.ndarray:
        """Least-squares multipliers at x: argmin |grad E + J^T lam| (a dual guess for Newton)."""
        f, jac = self._kkt(np.r_[x, np.zeros(self.ng)], length)
        jac = np.asarray(jac)
        grad = np.asarray(f).ravel()[: self.nx]
        return np.linalg.lstsq(jac[: self.nx, self.nx :], -grad, rcond=None)[0]

    def newton(
        self, length: float, x0: np.ndarray, lam0: np.ndarray, tol: float = 1e-13, max_iter: int = 30
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """Newton on the KKT system F(x, lam) = (grad_x Lagrangian, g) = 0 with a backtracking line search."""
        z = np.r_[x0, lam0]
        f, jac = self._kkt(z, length)
        f = np.asarray(f).ravel()
        norm = np.abs(f).max()
        for it in range(max_iter):
            if norm < tol:
                return z[: self.nx], z[self.nx :], it
            try:
                dz = np.linalg.solve(np.asarray(jac), -f)
            except np.linalg.LinAlgError as e:
                raise SolveError(f"singular KKT matrix ({self.regions}, L = {length!r})") from e
            step = 1.0
            while step > 1e-4:
                z1 = z + step * dz
                f1, jac1 = self._kkt(z1, length)
                f1 = np.asarray(f1).ravel()
                n1 = np.abs(f1).max()
                if np.isfinite(n1) and n1 < (1 - 1e-4 * step) * norm:
                    break
                step /= 2
            else:
                if norm < 1e-10:
                    return z[: self.nx], z[self.nx :], it
                raise SolveError(f"Newton stalled at |F| = {norm:.3g} ({self.regions}, L = {length!r})")
            z, f, jac, norm = z1, f1, jac1, n1
        if norm < 1e-10:
            return z[: self.nx], z[self.nx :], max_iter
        raise SolveError(
            f"Newton: |F| = {norm:.3g} after {max_iter} iterations ({self.regions}, L = {length!r})"
        )

    # -- outputs ---------------------------------------------------------------------------
    def equilibrium(self, dl: float, x: np.ndarray, lam: np.ndarray, iterations: int = 0) -> Equilibrium:
        """The outputs of a KKT point: forces from the multipliers (see the package docstring)."""
        v, n = self.vessel, self.n
        length = v.length(dl)
        ch = v.channel
        f, jac = self._kkt(np.r_[x, lam], length)
        kkt = float(np.abs(np.asarray(f)).max())
        jac = np.asarray(jac)
        th = [x[i] for i in self.i_theta]
        ell = [float(x[i]) for i in self.i_ell]
        us = [x[i] for i in self.i_u]
        # n_k = -lambda of piece k's displacement constraint (Lagrangian E + lam . g)
        forces = [-lam[self.rows[("pos", k)]] for k in range(self.npieces)]
        line_len = iter(np.atleast_1d(np.asarray(self._line_len(x)).ravel()))
        pieces, contacts = [], []
        s = 0.0
        start = (v.clamp_a.x, v.clamp_a.y)
        for k in range(self.npieces):
            piece = FreePiece(s, ell[k], th[k], start, forces[k])
            pieces.append(piece)
            s += ell[k]
            if k == self.npieces - 1:
                break
            r = self.regions[k]
            u = us[k]
            gin = ch.wall([u[0]], r.side)[0]
            if r.line:
                lk = float(next(line_len))
                # on the contact M = kappa_w: across a junction where the wall's curvature jumps
                # M would jump (no such equilibrium), and the Gauss rule would be inexact
                inside = [j for j in ch.junctions() if min(u) < j < max(u)]
                if inside:
                    raise SolveError(
                        f"line contact on u = [{u[0]:.6g}, {u[1]:.6g}] crosses the wall junction at "
                        f"u = {inside[0]:.6g} [r_o]: not supported"
                    )
                gout = ch.wall([u[1]], r.side)[0]
                contacts.append(self._line_contact(r, s, lk, u, gin, gout, forces[k], forces[k + 1]))
                s += lk
                start = (gout[0], gout[1])
            else:
                m_in = pieces[k].moment_nodes()[-1]
                contacts.append(self._point_contact(r, s, u[0], gin, forces[k], forces[k + 1], m_in))
                start = (gin[0], gin[1])
        # point contacts: the moment on the far side, now that the next piece exists
        fixed = []
        for j, c in enumerate(contacts):
            if not c.line:
                m_out = pieces[j + 1].moment_nodes()[0]
                m_in = c.moment
                fixed.append(
                    Contact(
                        c.side,
                        False,
                        c.s_from,
                        c.s_to,
                        c.u_from,
                        c.u_to,
                        c.force,
                        c.tangential,
                        (m_in + m_out) / 2,
                        c.side * (ch.wall([c.u_from], c.side)[0, 4] - (m_in + m_out) / 2),
                        m_out - m_in,
                    )
                )
            else:
                m_in = pieces[j].moment_nodes()[-1]
                m_out = pieces[j + 1].moment_nodes()[0]
                kc = ch.wall([c.u_from], c.side)[0, 4]
                kd = ch.wall([c.u_to], c.side)[0, 4]
                fixed.append(replace(c, moment=m_in, couple=max(abs(m_in - kc), abs(m_out - kd))))
        contacts = fixed
        a, b = v.clamp_a, v.clamp_b
        ta, na = (
            np.array([math.cos(a.theta), math.sin(a.theta)]),
            np.array([math.sin(a.theta), -math.cos(a.theta)]),
        )
        tb, nb = (
            np.array([math.cos(b.theta), math.sin(b.theta)]),
            np.array([math.sin(b.theta), -math.cos(b.theta)]),
        )
        n0, nk = forces[0], forces[-1]
        m_a = float(pieces[0].moment_nodes()[0])
        m_b = float(pieces[-1].moment_nodes()[-1])
        nu = float(lam[self.rows["length"]][0])
        spread = 0.0
        for p in pieces:
            m = p.moment_nodes()
            hp = m**2 / 2 + p.force[0] * np.cos(p.theta) + p.force[1] * np.sin(p.theta)
            spread = max(spread, float(np.abs(hp - nu).max()))
        # the KKT matrix is [[Hessian of the Lagrangian, J^T], [J, 0]]
        min_eig = self._min_eig(jac[: self.nx, : self.nx], jac[self.nx :, : self.nx], ell)
        return Equilibrium(
            vessel=v,
            dl=dl,
            n=n,
            contacts=tuple(contacts),
            pieces=tuple(pieces),
            f_a=float(-n0 @ ta),
            q_a=float(-n0 @ na),
            m_a=m_a,
            p_b=float(-nk @ tb),
            q_b=float(-nk @ nb),
            m_b=m_b,
            energy=float(self._energy(x)),
            hamiltonian=nu,
            h_spread=spread,
            min_eig=min_eig,
            kkt=kkt,
            iterations=iterations,
            state=(self, x, lam),
        )

    def _min_eig(self, hess: np.ndarray, jg: np.ndarray, ell: list[float]) -> float:
        """Smallest eigenvalue of the second variation on the constraints' tangent space, line ends held.

        Generalised against the quadrature mass matrix (theta nodes weighted by l_k w_i / 2), so
        that it approximates the continuous operator's lowest eigenvalue and does not scale with N.
        """
        # a line contact's ends are held: along their own motion the energy is cubic (see the
        # curvature rows above) and the gap inequality, not the second variation, holds them
        held = [np.eye(self.nx)[self.i_u[j]] for j, r in enumerate(self.regions) if r.line]
        zmat = scipy.linalg.null_space(np.vstack([jg, *held]))
        if zmat.size == 0:
            return math.inf
        w = lgl(self.n)[1]
        mass = np.ones(self.nx)
        for k in range(self.npieces):
            mass[self.i_theta[k]] = ell[k] * w / 2
        red = zmat.T @ hess @ zmat
        red_m = zmat.T @ (mass[:, None] * zmat)
        return float(scipy.linalg.eigh((red + red.T) / 2, (red_m + red_m.T) / 2, eigvals_only=True)[0])

    def _point_contact(self, r, s, u, g, n_in, n_out, m_in) -> Contact:
        # the wall force on the rod: n jumps by -f across the contact (docs/model.md, "Equilibrium (eq. 6-9)")
        fc = n_in - n_out
        t = np.array([g[2], g[3]])
        nr = np.array([t[1], -t[0]])  # the rod's right normal (t = t_w at a tangential contact)
        return Contact(
            r.side, False, s, s, u, u, float(r.side * fc @ nr), float(fc @ t), float(m_in), 0.0, 0.0
        )

    def _line_contact(self, r, s, lk, u, gc, gd, n_in, n_out) -> Contact:
        sw = r.side
        tc, td = np.array(gc[2:4]), np.array(gd[2:4])
        nc, nd = np.array([tc[1], -tc[0]]), np.array([td[1], -td[0]])
        # on the contact theta = theta_w, M = kappa_w, Q = -kappa_w' (docs/model.md, line contact)
        p_c = float(-n_in @ tc)
        r_c = sw * (-gc[5] + n_in @ nc)  # sw (Q(C+) - Q(C-)), Q(C-) = -n_in . nu
        r_d = sw * (-n_out @ nd + gd[5])  # sw (Q(D+) - Q(D-)), Q(D-) = -kappa_w'(D)
        # distributed load q = -sw (kappa_w'' + P kappa_w), P = P_C + (kappa_w^2 - kappa_C^2)/2
        xi, w = gauss(LINE_QUAD)
        uq = np.r_[u[0], u[0] + (u[1] - u[0]) * (xi + 1) / 2, u[1]]
        gq = self.vessel.channel.wall(uq, sw)
        p = p_c + (gq[:, 4] ** 2 - gc[4] ** 2) / 2
        q = -sw * (gq[:, 6] + p * gq[:, 4])
        load = (u[1] - u[0]) / 2 * float((q[1:-1] * gq[1:-1, 7]) @ w)
        p_d = float(-n_out @ td)
        return Contact(
            sw,
            True,
            s,
            s + lk,
            float(u[0]),
            float(u[1]),
            float(r_c + r_d + load),
            float(p_d - p[-1]),
            float(gc[4]),
            lk,
            0.0,
            r_c=float(r_c),
            r_d=float(r_d),
            q_c=float(q[0]),
            q_d=float(q[-1]),
            q_min=float(q.min()),
            axial=p_c,
        )

    # -- guesses ---------------------------------------------------------------------------
    def pack(self, theta_of_s, placements: tuple[Placement, ...], length: float) -> np.ndarray:
        """A guess: theta(s) sampled on each piece's nodes between the placements."""
        if len(placements) != len(self.regions):
            raise ValueError(f"{len(placements)} placements for {len(self.regions)} regions")
        tau = lgl(self.n)[0]
        x = np.zeros(self.nx)
        bounds = [0.0]
        for p in placements:
            bounds += [p.s_from, p.s_to]
        bounds.append(length)
        for k in range(self.npieces):
            s0, s1 = bounds[2 * k], bounds[2 * k + 1]
            x[self.i_theta[k]] = theta_of_s(s0 + (s1 - s0) * (tau + 1) / 2)
            x[self.i_ell[k]] = s1 - s0
        for j, (r, p) in enumerate(zip(self.regions, placements, strict=True)):
            x[self.i_u[j]] = [p.u_from, p.u_to] if r.line else [p.u_from]
        return x


@lru_cache(maxsize=128)
def problem(vessel: Vessel, regions: tuple[Region, ...], n: int) -> Problem:
    """The cached :class:`Problem` for (vessel, contact set, N)."""
    return Problem(vessel, regions, n)


def initial_guess(eq: Equilibrium):
    """theta(s) of an equilibrium as a callable (for guesses of another contact set)."""

    def theta(s):
        return eq.shape(np.asarray(s, float))[:, 2]

    return theta
