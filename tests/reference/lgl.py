"""Legendre-Gauss-Lobatto nodes, weights, differentiation matrix and barycentric interpolation."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.polynomial import legendre as npleg

__all__ = ["lgl", "gauss", "interpolation_matrix"]


@lru_cache(maxsize=64)
def lgl(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The n + 1 LGL nodes on [-1, 1], their quadrature weights, D (d/dtau) and barycentric weights.

    The quadrature is exact for polynomials of degree 2n - 1, so the energy integral of a
    degree-n polynomial theta (its derivative squared has degree 2n - 2) is exact.
    """
    if n < 2:
        raise ValueError(f"n = {n!r}: expected at least 2 (LGL intervals per piece)")
    cn = np.zeros(n + 1)
    cn[n] = 1.0
    inner = np.sort(npleg.legroots(npleg.legder(cn)).real)
    # Newton polish of the roots of P_n' (the eigenvalue solver leaves ~1e-15 relative error)
    d1, d2 = npleg.legder(cn), npleg.legder(cn, 2)
    for _ in range(3):
        inner = inner - npleg.legval(inner, d1) / npleg.legval(inner, d2)
    tau = np.r_[-1.0, inner, 1.0]
    pn = npleg.legval(tau, cn)
    w = 2.0 / (n * (n + 1) * pn**2)
    diff = tau[:, None] - tau[None, :]
    np.fill_diagonal(diff, 1.0)
    dmat = (pn[:, None] / pn[None, :]) / diff
    np.fill_diagonal(dmat, 0.0)
    dmat[0, 0] = -n * (n + 1) / 4.0
    dmat[n, n] = n * (n + 1) / 4.0
    bary = 1.0 / np.prod(diff, axis=1)
    bary = bary / np.abs(bary).max()
    return tau, w, dmat, bary


@lru_cache(maxsize=64)
def gauss(m: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [-1, 1]."""
    return npleg.leggauss(m)


def interpolation_matrix(n: int, t: np.ndarray) -> np.ndarray:
    """Matrix that maps values on the n + 1 LGL nodes to the interpolant's values at ``t`` in [-1, 1]."""
    tau, _, _, bary = lgl(n)
    t = np.asarray(t, float).ravel()
    diff = t[:, None] - tau[None, :]
    exact = np.abs(diff) < 1e-15
    if exact.any():
        diff[exact] = 1.0
    c = bary[None, :] / diff
    mat = c / c.sum(axis=1, keepdims=True)
    if exact.any():
        rows = exact.any(axis=1)
        mat[rows] = exact[rows]
    return mat
