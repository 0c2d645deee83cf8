"""Piecewise polynomials (splines) in CasADi: the piece by a compiled lookup, the polynomial in SX.

A spline of n pieces written as one CasADi expression that chooses among its pieces with
``if_else`` is a graph of n pieces: building it, differentiating it five times for the wall
geometry and twice more for Ipopt's Hessian cost time and memory in proportion to n (a 31-point
centreline took a minute, 500 points did not finish in four, 100,000 points ran out of memory).

Here a spline is the polynomial of one piece, written in SX in a symbol ``q`` that holds the
piece (its left break and its coefficients): Horner's rule in ``u - left break``, as the if_else
chain evaluated each piece. The geometry is differentiated with ``q`` held fixed, which is exact
(the piece does not change with u, almost everywhere), and :func:`bind` then replaces ``q`` by
the piece at u, found by one non-inlined CasADi Function (CasADi interpolants: a binary search of
the breaks, then exact reads of the table at the piece's number). The graphs have a fixed size, and
an evaluation a fixed cost, whatever n.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

__all__ = ["PiecewisePolynomial", "bind"]


class PiecewisePolynomial:
    """Polynomials on common breaks (scipy ``PPoly`` objects), evaluated on CasADi symbols.

    Parameters
    ----------
    name : str
        Name of the lookup Function and of the piece symbol (shown in CasADi's graphs).
    polys : sequence of scipy.interpolate.PPoly
        One or more piecewise polynomials of one degree on the same breaks (e.g. the x and y of a
        parametric spline). Pieces of zero length (repeated end knots of a B-spline) are dropped;
        below the first break the first piece is used, at and beyond the last break the last piece
        (as scipy's ``PPoly(extrapolate=True)``).

    Notes
    -----
    Calling the object gives expressions of u and of the piece symbol :attr:`q`; :func:`bind`
    turns them into expressions of u alone. The lookup's first output is its argument u itself:
    CasADi (3.8) gives NaN, not zero, as the derivative of a call's output whose derivative is
    structurally zero, so the lookup carries one output with a derivative, and a bound expression
    can still be differentiated (to zero through the piece).
    """

    def __init__(self, name: str, polys: Sequence) -> None:
        polys = list(polys)
        x = np.asarray(polys[0].x, dtype=float)
        if any(p.c.shape != polys[0].c.shape or not np.array_equal(p.x, x) for p in polys):
            raise ValueError("the polynomials must have the same breaks and degree")
        keep = np.flatnonzero(np.diff(x) > 0)
        if keep.size == 0:
            raise ValueError("the polynomials have no piece of positive length")
        self.degree = polys[0].c.shape[0] - 1
        self.size = len(polys)
        self.pieces = int(keep.size)
        left = x[keep]
        # rows: the left break, then the coefficients of each polynomial, highest power first
        table = np.vstack([left] + [np.asarray(p.c, dtype=float)[:, keep] for p in polys])
        #: the piece: its left break and coefficients (a symbol, bound by :func:`bind`)
        self.q = ca.SX.sym(name, table.shape[0])
        self._lookup = _lookup(name, np.r_[left, x[keep[-1] + 1]], table)

    def __call__(self, u) -> list:
        """The polynomials at ``u`` (an SX expression) on the piece :attr:`q`, as a list of SX."""
        q = self.q
        d = u - q[0]
        k = self.degree
        out = []
        for j in range(self.size):
            v = 0
            for m in range(k + 1):
                v = v * d + q[1 + j * (k + 1) + m]
            out.append(v)
        return out

    def lookup(self, u):
        """The piece at ``u`` (symbol or number): the value :attr:`q` takes there."""
        return self._lookup(u)[1:]


def _lookup(name: str, grid: np.ndarray, table: np.ndarray) -> ca.Function:
    """``u -> (u, table[:, i])`` with i the piece of u: grid[i] <= u < grid[i + 1], clamped to
    [0, pieces - 1].

    The grid and the table live in CasADi interpolants (binary search, then exact reads at integer
    nodes): constants of an MX graph are copied at every call, which made each evaluation cost in
    proportion to the table. A linear interpolant of the piece numbers gives i up to one piece at
    a break (its rounding), which the comparison with the breaks on either side corrects.
    """
    n = table.shape[1]
    nodes = np.arange(n + 1.0)
    number = ca.interpolant(f"{name}_number", "linear", [grid], nodes, {"lookup_mode": ["binary"]})
    breaks = ca.interpolant(f"{name}_breaks", "linear", [nodes], grid, {"lookup_mode": ["exact"]})
    # one column more (the last again): an interpolant needs two nodes, a spline may have one piece
    rows = np.c_[table, table[:, -1]]
    read = ca.interpolant(f"{name}_table", "linear", [nodes], rows.T.ravel(), {"lookup_mode": ["exact"]})
    u = ca.MX.sym("u")

    def clamp(i):
        return ca.fmin(ca.fmax(i, 0), n - 1)

    i = clamp(ca.floor(number(u)))
    i = clamp(i - (u < breaks(i)) + (u >= breaks(i + 1)))
    # the piece does not change with u (almost everywhere): no derivatives through the lookup
    piece = ca.no_grad(read(i))
    return ca.Function(name, [u], [ca.vertcat(u, piece)], ["u"], ["piece"], {"never_inline": True})


def bind(exprs: Sequence, u, pieces: Sequence[PiecewisePolynomial]) -> list:
    """``exprs`` (SX, of the symbol ``u`` and of the pieces' symbols) with each piece's symbol
    replaced by the piece at ``u``: expressions of ``u`` alone, to build Functions from."""
    exprs = [ca.SX(e) for e in exprs]
    if not pieces:
        return exprs
    f = ca.Function("bind", [u, *(pc.q for pc in pieces)], exprs)
    return list(f.call([u, *(pc.lookup(u) for pc in pieces)]))
