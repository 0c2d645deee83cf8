"""Classical RK4 as a symbolic expression: the one integrator of every shooting interval."""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["rk4"]


def rk4(f: Callable, y, h, substeps: int):
    """``substeps`` classical RK4 steps of dy/ds = f(y) over a length ``h`` (CasADi SX/MX or numbers)."""
    dt = h / substeps
    for _ in range(substeps):
        k1 = f(y)
        k2 = f(y + dt / 2 * k1)
        k3 = f(y + dt / 2 * k2)
        k4 = f(y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y
