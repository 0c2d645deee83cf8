"""Validation of scalar inputs: finite real numbers in a range, with messages naming the value,
the range expected and the unit (house style point 2)."""

from __future__ import annotations

import math

__all__ = ["check_finite", "check_range"]


def check_finite(name: str, value: object, unit: str = "dimensionless") -> float:
    """Return ``value`` as a float, or raise ``ValueError`` if it is not a finite real number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(value, "__float__"):
        raise ValueError(f"{name} must be a finite real number [{unit}], got {value!r}")
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite real number [{unit}], got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite real number [{unit}], got {v!r}")
    return v


def check_range(
    name: str, value: object, lo: float, hi: float, unit: str, *, lo_open: bool = True, hi_open: bool = True
) -> float:
    v = check_finite(name, value, unit)
    below = v <= lo if lo_open else v < lo
    above = v >= hi if hi_open else v > hi
    if below or above:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise ValueError(f"{name} must lie in {lb}{lo:g}, {hi:g}{rb} [{unit}], got {v!r}")
    return v
