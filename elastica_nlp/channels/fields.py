"""The values of a channel description, checked for their types and shapes before a constructor runs.

A description is the table of a channel TOML file (:func:`~elastica_nlp.channels.load_channel`)
or a dict given to :func:`~elastica_nlp.channels.channel_from_dict`. Whatever it holds, the
``from_dict`` methods read it through these functions, so that a constructor receives only what
its signature says (numbers as floats, point lists as (n, 2) float arrays) and a value of the wrong
kind is a one-line :class:`~elastica_nlp.channels.ChannelError` naming the key (``points[3][1]``,
``arc.radius``) and what it holds. The ranges of the values are the constructors' to check.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .._validate import check_finite, describe, shown_key
from .base import ChannelError

__all__ = ["MAX_ROWS", "MAX_SEGMENTS", "check_keys", "number", "pairs", "segment_list", "start_pose", "table"]

#: most rows a list of pairs (``points``, a ``half_width`` profile) may have in a description: a
#: centreline sampled every 0.1 % of its length needs a thousand
MAX_ROWS = 10_000

#: most segments a centreline may have (each adds a branch to every wall expression of the NLP)
MAX_SEGMENTS = 200

_NUMBER_TYPES = (int, float, np.integer, np.floating)


def _listing(keys) -> str:
    names = sorted(shown_key(k) for k in keys)
    more = f" and {len(names) - 10} more" if len(names) > 10 else ""
    return ", ".join(names[:10]) + more


def check_keys(d: Mapping, kind: str, *, required: set, optional: set | frozenset = frozenset()) -> None:
    """Refuse a description of a ``kind`` channel missing a required key or holding an unknown one."""
    keys = set(d) - {"kind"}
    missing = required - keys
    if missing:
        raise ChannelError(f"a {kind} channel needs {_listing(missing)}")
    extra = keys - required - optional
    if extra:
        allowed = _listing(required | optional)
        raise ChannelError(f"a {kind} channel takes {allowed}; unknown {_listing(extra)}")


def number(name: str, value: object, unit: str) -> float:
    """``value`` as a float if it is a finite real number (an int or a float, not a bool or a string)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, _NUMBER_TYPES):
        raise ChannelError(f"{name} must be a finite real number [{unit}], got {describe(value)}")
    try:
        return check_finite(name, value, unit)
    except ValueError as exc:
        raise ChannelError(str(exc)) from None


def table(name: str, value: object, keys: tuple[str, ...]) -> Mapping:
    """``value`` itself if it is a table (dict) with exactly the keys ``keys``."""
    if not isinstance(value, Mapping) or set(value) != set(keys):
        want = ", ".join(keys[:-1]) + f" and {keys[-1]}"
        got = f"keys {_listing(value)}" if isinstance(value, Mapping) else describe(value)
        raise ChannelError(f"{name} must be a table with {want}, got {got}")
    return value


def pairs(name: str, value: object, columns: str, unit: str, *, least: int) -> np.ndarray:
    """``value`` as an (n, 2) float array if it is a list of ``least`` to :data:`MAX_ROWS` pairs of
    finite numbers (``columns`` names the pair's entries in messages: "x, y")."""
    rows = value.tolist() if isinstance(value, np.ndarray) else value
    what = f"a list of [{columns}] pairs of numbers [{unit}]"
    if isinstance(rows, (str, bytes, Mapping)) or not isinstance(rows, Sequence):
        raise ChannelError(f"{name} must be {what}, got {describe(value)}")
    if not least <= len(rows) <= MAX_ROWS:
        raise ChannelError(f"{name} must be {what}, {least} to {MAX_ROWS} of them, got {len(rows)}")
    out = np.empty((len(rows), 2))
    for i, row in enumerate(rows):
        if isinstance(row, (str, bytes, Mapping)) or not isinstance(row, Sequence) or len(row) != 2:
            raise ChannelError(
                f"{name}[{i}] must be a pair [{columns}] of numbers [{unit}], got {describe(row)}"
            )
        out[i] = [number(f"{name}[{i}][{j}]", v, unit) for j, v in enumerate(row)]
    return out


def start_pose(value: object) -> tuple[float, float, float]:
    """``start`` as (x, y, heading_deg) floats: the TOML table {x, y, heading_deg}, or a sequence
    of three numbers (the Python form)."""
    keys, units = ("x", "y", "heading_deg"), ("dimensionless", "dimensionless", "deg")
    if isinstance(value, Mapping):
        t = table("start", value, keys)
        x, y, h = (number(f"start.{k}", t[k], u) for k, u in zip(keys, units, strict=True))
        return x, y, h
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)) or len(value) != 3:
        raise ChannelError(
            f"start must be (x, y, heading_deg) [-, -, deg] or a table of them, got {describe(value)}"
        )
    x, y, h = (number(f"start[{i}]", v, u) for i, (v, u) in enumerate(zip(value, units, strict=True)))
    return x, y, h


def _segment(k: int, seg: object) -> dict[str, float]:
    name = f"segments[{k}]"
    want = f"{name} must be a table with radius and turn_deg (an arc) or with length (a straight line)"
    if not isinstance(seg, Mapping):
        raise ChannelError(f"{want}, got {describe(seg)}")
    if set(seg) == {"length"}:
        return {"length": number(f"{name}.length", seg["length"], "dimensionless")}
    if set(seg) != {"radius", "turn_deg"}:
        raise ChannelError(f"{want}, got keys {_listing(seg) or 'none'}")
    return {
        "radius": number(f"{name}.radius", seg["radius"], "dimensionless"),
        "turn_deg": number(f"{name}.turn_deg", seg["turn_deg"], "deg, > 0 counter-clockwise"),
    }


def segment_list(value: object) -> list[dict[str, float]]:
    """``segments`` as a list of 1 to :data:`MAX_SEGMENTS` tables of floats, each {radius, turn_deg}
    or {length}."""
    what = "a list of tables {radius, turn_deg} or {length}"
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
        raise ChannelError(f"segments must be {what}, got {describe(value)}")
    if not 1 <= len(value) <= MAX_SEGMENTS:
        raise ChannelError(f"segments must be {what}, 1 to {MAX_SEGMENTS} of them, got {len(value)}")
    return [_segment(k, seg) for k, seg in enumerate(value)]
