"""Run configuration files (JSON): the channel, friction and run options in one validated file.

Example ``run.json``::

    {"psi_deg": 150, "eta": 0.8, "mu_wall": 0.5, "mu_clamp": 1.0, "amplitude": 0.3, "cycles": 2}

Every key is checked for its name and type here; the ranges are checked by the input objects
(:mod:`elastica_nlp.inputs`), so a bad value gives the same message as on the command line.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

__all__ = ["CONFIG_KEYS", "load_config"]

#: key -> (type, unit) accepted in a configuration file
CONFIG_KEYS: dict[str, tuple[type, str]] = {
    "channel": (str, "path of a channel TOML file"),
    "psi_deg": (float, "deg"),
    "eta": (float, "dimensionless, r_i/r_o"),
    "mu_wall": (float, "dimensionless"),
    "mu_clamp": (float, "dimensionless"),
    "nodes": (int, "count"),
    "substeps": (int, "count"),
    "direction": (str, "'push' or 'pull'"),
    "dF": (float, "EI/r_o^2"),
    "F_limit": (float, "EI/r_o^2"),
    "amplitude": (float, "r_o"),
    "cycles": (float, "cycles"),
    "steps_per_quarter": (int, "count"),
    # the physical set-up and the inputs in physical units (elastica_nlp.cli_units)
    "r_outer": (float, "m"),
    "r_inner": (float, "m"),
    "EI": (float, "N m^2"),
    "youngs_modulus": (float, "Pa"),
    "width": (float, "m"),
    "thickness": (float, "m"),
    "amplitude_mm": (float, "mm"),
    "dF_N": (float, "N"),
    "F_limit_N": (float, "N"),
}


_KIND_NAMES = {float: "a number", int: "an integer", str: "a string"}


def load_config(path: str | os.PathLike) -> dict:
    """Read and type-check a JSON configuration file; raise ``ValueError`` naming file and key."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"config file {str(p)!r} cannot be read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ValueError(
            f"config file {str(p)!r} is not a JSON text file (not UTF-8: byte {exc.object[exc.start]:#04x} "
            f"at offset {exc.start})"
        ) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(
            f"config file {str(p)!r} is not valid JSON: {exc.msg} at line {exc.lineno}"
        ) from None
    if not isinstance(data, dict):
        raise ValueError(
            f"config file {str(p)!r} must hold a JSON object {{key: value}}, got {type(data).__name__}"
        )
    out = {}
    for key, value in data.items():
        if key not in CONFIG_KEYS:
            raise ValueError(
                f"config file {str(p)!r}: unknown key {key!r} "
                f"(expected one of {', '.join(sorted(CONFIG_KEYS))})"
            )
        kind, unit = CONFIG_KEYS[key]
        ok = (
            (kind is float and isinstance(value, (int, float)) and not isinstance(value, bool))
            or (kind is int and isinstance(value, int) and not isinstance(value, bool))
            or (kind is str and isinstance(value, str))
        )
        if not ok:
            raise ValueError(
                f"config file {str(p)!r}: {key} must be {_KIND_NAMES[kind]} [{unit}], got {value!r}"
            )
        if kind is float and not math.isfinite(value):
            raise ValueError(f"config file {str(p)!r}: {key} must be finite [{unit}], got {value!r}")
        if key == "direction" and value not in ("push", "pull"):
            raise ValueError(f"config file {str(p)!r}: direction must be 'push' or 'pull', got {value!r}")
        out[key] = float(value) if kind is float else value
    return out
