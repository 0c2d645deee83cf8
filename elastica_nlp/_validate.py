"""Argument checks shared by every public entry point.

Each check names the parameter, what it received and what it expected, and returns the value
in its canonical Python type: numpy integer and float scalars are accepted wherever a Python
``int`` or ``float`` is, and come back as ``int`` / ``float`` (so that they compare, hash and
serialise like Python numbers). Numbers out of range or of the wrong kind raise ``ValueError``
(as the input objects always have); an object of the wrong class where a channel, friction,
discretisation, options object, pattern or path is expected raises ``TypeError``.
"""

from __future__ import annotations

import math
import operator
import os
from enum import Enum
from typing import Any, TypeVar

import numpy as np

__all__ = [
    "check_finite",
    "check_range",
    "check_count",
    "check_positive",
    "check_instance",
    "check_optional",
    "check_enum",
    "check_callable",
    "check_bool",
    "check_file_path",
    "describe",
    "plain",
    "shown",
    "shown_key",
]

T = TypeVar("T")
E = TypeVar("E", bound=Enum)


def plain(v):
    """A numpy scalar as the Python number it holds (``np.float64(0.5)`` -> ``0.5``), else ``v``."""
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    if isinstance(v, np.complexfloating):
        return complex(v)
    if isinstance(v, np.str_):
        return str(v)
    return v


def shown(value: object, width: int = 60) -> str:
    """A received value as an error message shows it: one line, at most ``width`` characters, numbers
    plain (``0.5``, never ``np.float64(0.5)``), an array by its shape rather than its entries."""
    if isinstance(value, np.ndarray) and value.ndim > 0:
        return f"an array of shape {value.shape}"
    value = plain(value.item() if isinstance(value, np.ndarray) else value)
    # (np.float64(1.0), ...) as (1.0, ...); past 20 entries the text is cut anyway (> width)
    if type(value) is list:
        value = [plain(v) for v in value[:21]]
    elif type(value) is tuple:
        value = tuple(plain(v) for v in value[:21])
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 128:
        # its size says enough (the repr of a huge int is slow, and refused beyond 4300 digits)
        return f"an integer of about {int(value.bit_length() * math.log10(2)) + 1} digits"
    try:
        text = repr(value)
    except (ValueError, RecursionError):  # a huge int or a deep nesting inside a container
        return f"a {type(value).__name__} too large to show"
    if "\n" in text:  # a multi-line repr (of a user's object)
        text = " ".join(text.split())
    if len(text) > width:
        text = text[: width - 3] + "..."
    return text


def shown_key(key: object) -> str:
    """A key of a dict as messages name it: itself if it is a short printable string (``psi_deg``),
    else as :func:`shown` (quoted, escaped: one line)."""
    return key if isinstance(key, str) and key.isprintable() and 0 < len(key) <= 60 else shown(key)


def describe(value: object, width: int = 60) -> str:
    """A short description of a received value for error messages: its type and what :func:`shown`
    shows of it."""
    return f"{type(value).__name__} {shown(value, width)}"


def _is_bool(value: object) -> bool:
    return isinstance(value, (bool, np.bool_))


def check_finite(name: str, value: object, unit: str = "dimensionless") -> float:
    """Return ``value`` as a float, or raise ``ValueError`` if it is not a finite real number.

    Python and numpy integers and floats (and 0-d numeric arrays) are accepted; booleans,
    strings, ``None`` and sequences are not.
    """
    if _is_bool(value) or isinstance(value, (str, bytes)) or not hasattr(value, "__float__"):
        raise ValueError(f"{name} must be a finite real number [{unit}], got {shown(value)}")
    if isinstance(value, np.ndarray) and value.ndim != 0:
        raise ValueError(f"{name} must be a finite real number [{unit}], got {shown(value)}")
    if isinstance(value, (complex, np.complexfloating)):
        raise ValueError(f"{name} must be a finite real number [{unit}], got {shown(value)}")
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):  # OverflowError: an int beyond 1.8e308
        raise ValueError(f"{name} must be a finite real number [{unit}], got {shown(value)}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite real number [{unit}], got {v!r}")
    return v


def check_positive(name: str, value: object, unit: str) -> float:
    """A finite real number > 0, as a float."""
    v = check_finite(name, value, unit)
    if v <= 0:
        raise ValueError(f"{name} must be > 0 [{unit}], got {v!r}")
    return v


def check_count(name: str, value: object, lo: int, hi: int | None = None, *, why: str = "") -> int:
    """An integer in [lo, hi] (hi None: no upper bound), as a Python int.

    Python and numpy integers are accepted; floats (even 24.0) and booleans are not, since a
    count given as a float is most likely a mistake. ``why`` explains the upper bound.
    """
    rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
    if _is_bool(value):
        raise ValueError(f"{name} must be an integer {rng} [count], got {shown(value)}")
    try:
        v = operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        raise ValueError(f"{name} must be an integer {rng} [count], got {shown(value)}") from None
    if v < lo or (hi is not None and v > hi):
        tail = f": {why}" if why and hi is not None and v > hi else ""
        raise ValueError(f"{name} must be an integer {rng} [count], got {shown(v)}{tail}")
    return int(v)


def check_instance(name: str, value: object, cls: type[T] | tuple[type, ...], hint: str = "") -> T:
    """``value`` itself if it is an instance of ``cls``, else ``TypeError`` naming what was expected."""
    if not isinstance(value, cls):
        names = " or ".join(c.__name__ for c in (cls if isinstance(cls, tuple) else (cls,)))
        tail = f" ({hint})" if hint else ""
        raise TypeError(f"{name} must be a {names}{tail}, got {describe(value)}")
    return value  # type: ignore[return-value]


def check_optional(name: str, value: object, cls: type[T], hint: str = "") -> T | None:
    """None, or an instance of ``cls`` (no falsy stand-ins: ``{}`` is not "no options")."""
    if value is None:
        return None
    return check_instance(name, value, cls, hint)


def check_enum(name: str, value: object, enum: type[E]) -> E:
    """A member of ``enum``, given as the member or its string value."""
    if isinstance(value, enum):
        return value
    choices = ", ".join(repr(m.value) for m in enum)
    if isinstance(value, str):
        try:
            return enum(value)
        except ValueError:
            pass
    raise ValueError(f"{name} must be one of {choices}, got {shown(value)}")


def check_callable(name: str, value: object) -> Any:
    """None or a callable (progress and step callbacks)."""
    if value is not None and not callable(value):
        raise TypeError(f"{name} must be callable or None, got {describe(value)}")
    return value


def check_bool(name: str, value: object) -> bool:
    """A Python or numpy boolean, as a bool (not 0/1 or 'yes')."""
    if not _is_bool(value):
        raise TypeError(f"{name} must be True or False, got {describe(value)}")
    return bool(value)


def check_file_path(name: str, value: object) -> os.PathLike | str:
    """A non-empty str or path-like naming a file (an empty string would mean the current folder)."""
    if not isinstance(value, (str, os.PathLike)):
        raise TypeError(f"{name} must be a file path (str or os.PathLike), got {describe(value)}")
    if os.fspath(value) == "":
        raise ValueError(f"{name} must name a file, got an empty path")
    return value


def check_range(
    name: str,
    value: object,
    lo: float,
    hi: float,
    unit: str,
    *,
    lo_open: bool = True,
    hi_open: bool = True,
    why: str = "",
) -> float:
    """``value`` as a float in the interval (lo, hi) (ends open or closed), or ``ValueError`` naming
    the value, the interval and the unit (and ``why``, when given, for a value above the range)."""
    v = check_finite(name, value, unit)
    below = v <= lo if lo_open else v < lo
    above = v >= hi if hi_open else v > hi
    if below or above:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        tail = f": {why}" if why and above else ""
        raise ValueError(f"{name} must lie in {lb}{lo:g}, {hi:g}{rb} [{unit}], got {v!r}{tail}")
    return v
