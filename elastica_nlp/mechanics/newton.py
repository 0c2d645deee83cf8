"""Newton's method on the square system of a fixed active set (issue 9).

With the contact pattern and the friction modes fixed, every inequality of the equilibrium NLP is
inactive and the variables are either fixed by bounds (the input, the slacks of the fixed modes) or
free: the equality constraints are a square nonlinear system in the free variables (276 equations in
276 unknowns for a contact pattern on the default 32 x 4 grid). Ipopt solves it as an NLP; Newton
solves it directly:

- the residual and its sparse Jacobian come from the MX twin of the NLP
  (:meth:`~elastica_nlp.mechanics.nlp.EquilibriumProblem.equalities_mx`), with every shooting segment one call
  of the compiled interval (:mod:`elastica_nlp.mechanics.compiled`);
- the linear systems use CasADi's sparse QR with its symbolic factorisation done once per system;
- the step is damped by a backtracking line search on the residual's max norm;
- the tangent dx/du of the branch (u the input) is returned too, so that the next step along a path
  starts from the predictor x + (u' - u) dx/du.

A result is accepted only when the residual is below the tolerance, every value is finite and the
bounded variables are inside their bounds; otherwise the caller falls back to Ipopt. Either way the
equilibrium is then verified independently (:mod:`elastica_nlp.mechanics.verify`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["SquareSystem", "NewtonResult", "square_system"]


@dataclass
class NewtonResult:
    """Outcome of :meth:`SquareSystem.solve`."""

    x: np.ndarray
    converged: bool
    iterations: int
    residual: float
    tangent: np.ndarray | None
    message: str
    #: whether the tangent was taken with the Jacobian at the root (else at the last full Newton point,
    #: after chord steps: a relative error of the order of that point's distance from the root)
    tangent_exact: bool = True


#: residual (max norm, relative to max(1, |x|)) below which Newton keeps its Jacobian (chord steps)
CHORD = 1e-3


class SquareSystem:
    """The equality constraints of one NLP in its free variables, for one pattern of fixed bounds.

    Parameters
    ----------
    prob : EquilibriumProblem
        The problem (its MX twin is built on first use).
    fixed : numpy bool array
        Variables fixed by their bounds (lbx == ubx).
    input_index : int
        Index of the controlled input (F_A or dl_A) among all variables, for the branch tangent.
    """

    def __init__(self, prob, fixed: np.ndarray, input_index: int) -> None:
        x, p, g = prob.equalities_mx()
        self.free = np.flatnonzero(~fixed)
        self.fix = np.flatnonzero(fixed)
        if g.numel() != self.free.size:
            raise ValueError(f"not square: {g.numel()} equations in {self.free.size} free variables")
        self.input_col = int(np.flatnonzero(self.fix == input_index)[0])
        xf = ca.MX.sym("xf", self.free.size)
        xk = ca.MX.sym("xk", self.fix.size)
        # x = P_f xf + P_k xk, as sparse selection matrices (the MX graph takes whole vectors)
        full = ca.mtimes(_selection(prob.nx, self.free), xf) + ca.mtimes(_selection(prob.nx, self.fix), xk)
        fg = ca.Function("g_eq", [x, p], [g])
        r = fg(full, p)
        J = ca.jacobian(r, xf)
        Jk = ca.jacobian(r, xk)[:, self.input_col]
        self._res = ca.Function("newton_res", [xf, xk, p], [r])
        # residual, Jacobian and d(residual)/d(input) in one call: the accepted Newton point's
        # Jacobian serves the next iteration and, at the solution, the branch tangent
        self._sys = ca.Function("newton_sys", [xf, xk, p], [r, J, Jk])
        self._linsol = ca.Linsol("newton_qr", "qr", J.sparsity())
        self._factored = False

    def _solve_linear(self, J, rhs) -> np.ndarray:
        return self._solve_factored(J, rhs, False)

    def _solve_factored(self, J, rhs, fresh: bool) -> np.ndarray:
        """J^-1 rhs; ``fresh``: the solver already holds the numeric factorisation of this J."""
        if not self._factored:
            self._linsol.sfact(J)
            self._factored = True
        if not fresh:
            self._linsol.nfact(J)
        return np.asarray(self._linsol.solve(J, rhs)).ravel()

    def solve(
        self,
        x0: np.ndarray,
        p: np.ndarray,
        *,
        lbx: np.ndarray,
        ubx: np.ndarray,
        tol: float = 1e-12,
        max_iter: int = 25,
    ) -> NewtonResult:
        """Damped Newton from ``x0`` (all variables; the fixed ones are taken from ``lbx``)."""
        xk = lbx[self.fix]
        xf = np.array(x0[self.free], dtype=float)
        scale = max(1.0, float(np.max(np.abs(xf))) if xf.size else 1.0)
        r, J, du = self._sys(xf, xk, p)
        r = np.asarray(r).ravel()
        nr = float(np.max(np.abs(r))) if r.size else 0.0
        it = 0
        msg = "converged"
        fresh = False  # whether the factorisation in the solver is that of the current J
        exact = True  # whether J is the Jacobian at the current point
        while not nr <= tol * scale:
            if it >= max_iter or not math.isfinite(nr):
                msg = f"no convergence in {it} Newton iterations (residual {nr:.3g})"
                break
            try:
                dx = self._solve_factored(J, r, fresh)
                fresh = True
            except RuntimeError as exc:  # singular Jacobian
                msg = f"singular Newton system: {exc}"
                break
            if not np.all(np.isfinite(dx)):
                msg = "non-finite Newton step"
                break
            trial = xf - dx
            if nr <= CHORD * scale:
                # near the root: a chord step (the Jacobian kept, residual only) converges at once
                rt = np.asarray(self._res(trial, xk, p)).ravel()
                nt = float(np.max(np.abs(rt)))
                if math.isfinite(nt) and nt <= 0.5 * nr:
                    xf, r, nr, exact = trial, rt, nt, False
                    it += 1
                    continue
            # the full step, with its Jacobian; halved (residual only) until the residual decreases
            rt, Jt, dut = self._sys(trial, xk, p)
            rt = np.asarray(rt).ravel()
            nt = float(np.max(np.abs(rt)))
            alpha = 1.0
            while not (math.isfinite(nt) and nt <= (1.0 - 1e-4 * alpha) * nr):
                alpha *= 0.5
                if alpha < 1e-6:
                    break
                trial = xf - alpha * dx
                rt = np.asarray(self._res(trial, xk, p)).ravel()
                nt = float(np.max(np.abs(rt)))
            if alpha < 1e-6:
                msg = f"line search failed at residual {nr:.3g}"
                break
            if alpha < 1.0:
                rt, Jt, dut = self._sys(trial, xk, p)
                rt = np.asarray(rt).ravel()
                nt = float(np.max(np.abs(rt)))
            xf, r, J, du, nr = trial, rt, Jt, dut, nt
            fresh, exact = False, True
            it += 1
        x = np.array(x0, dtype=float)
        x[self.free] = xf
        x[self.fix] = xk
        converged = msg == "converged" and bool(np.all(np.isfinite(x)))
        if converged and (np.any(x < lbx - 1e-12) or np.any(x > ubx + 1e-12)):
            converged, msg = False, "converged outside the variable bounds"
        tangent = None
        if converged:
            # d(free)/du = -J^-1 dr/du at the solution: the predictor of the next step on the branch
            try:
                # with the Jacobian of the last full Newton point (after chord steps, ~1e-8 from the
                # root): the predictor and the event slopes, both screenings
                tf = -self._solve_factored(J, np.asarray(du).ravel(), fresh)
                tangent = np.zeros_like(x)
                tangent[self.free] = tf
                tangent[self.fix[self.input_col]] = 1.0
                if not np.all(np.isfinite(tangent)):
                    tangent = None
            except RuntimeError:
                tangent = None
        return NewtonResult(x, converged, it, nr, tangent, msg, exact)

    def tangent(self, x: np.ndarray, p: np.ndarray) -> np.ndarray | None:
        """The branch tangent dx/du at ``x`` with the Jacobian there (None if singular)."""
        _r, J, du = self._sys(x[self.free], x[self.fix], p)
        try:
            tf = -self._solve_factored(J, np.asarray(du).ravel(), False)
        except RuntimeError:
            return None
        t = np.zeros_like(np.asarray(x, dtype=float))
        t[self.free] = tf
        t[self.fix[self.input_col]] = 1.0
        return t if np.all(np.isfinite(t)) else None


def _selection(n: int, idx: np.ndarray) -> ca.DM:
    """The n x len(idx) 0/1 matrix that places a vector at the indices ``idx``."""
    return ca.DM(ca.Sparsity.triplet(n, idx.size, idx.tolist(), list(range(idx.size))), 1.0)


def square_system(prob, lbx: np.ndarray, ubx: np.ndarray, input_name: str) -> SquareSystem | None:
    """The cached :class:`SquareSystem` of ``prob`` for the fixed set of these bounds (None if the
    system is not square, e.g. while a friction mode is still undecided)."""
    fixed = lbx == ubx
    key = (fixed.tobytes(), input_name)
    cache = prob.__dict__.setdefault("_square", {})
    if key not in cache:
        try:
            cache[key] = SquareSystem(prob, fixed, prob.index(input_name).start)
        except ValueError:
            cache[key] = None
    return cache[key]
