"""Run configuration files (JSON): the channel, friction and run options in one validated file.

Example ``run.json``::

    {"psi_deg": 150, "eta": 0.8, "mu_wall": 0.5, "mu_clamp": 1.0, "amplitude": 0.3, "cycles": 2}

Every key is checked for its name and type here; the ranges are checked by the input objects
(:mod:`elastica_nlp.model.inputs`), so a bad value gives the same message as on the command line.
"""

from __future__ import annotations

import os

from .._validate import shown
from ..files.datafile import DataFileError, read_json

__all__ = ["CONFIG_KEYS", "MAX_CONFIG_BYTES", "load_config"]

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
    # the physical set-up and the inputs in physical units (elastica_nlp.cli.units)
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

#: largest configuration file read [bytes] (one holds a few dozen short entries)
MAX_CONFIG_BYTES = 2**20
#: longest string value [characters] (a path of a channel file)
MAX_STRING = 4096


def load_config(path: str | os.PathLike) -> dict:
    """Read and type-check a JSON configuration file.

    The file is data (:mod:`elastica_nlp.files.datafile`): at most :data:`MAX_CONFIG_BYTES`, strict JSON
    (no NaN, no key twice, integers of at most 20 digits, nesting at most 32 deep), one object
    whose keys are among :data:`CONFIG_KEYS`, each of the type given there (strings of at most
    :data:`MAX_STRING` characters). Numbers come back as floats, counts as ints.

    Raises
    ------
    DataFileError
        (a ``ValueError``) one line naming the file and the key; nothing is written.
    """
    where = f"config file {os.fspath(path)!r}"
    data = read_json(path, "config file", max_bytes=MAX_CONFIG_BYTES)
    if not isinstance(data, dict):
        raise DataFileError(f"{where} must hold a JSON object {{key: value}}, got {_received(data)}")
    out = {}
    for key, value in data.items():
        if key not in CONFIG_KEYS:
            raise DataFileError(
                f"{where}: unknown key {shown(key)} (expected one of {', '.join(sorted(CONFIG_KEYS))})"
            )
        kind, unit = CONFIG_KEYS[key]
        ok = (
            (kind is float and isinstance(value, (int, float)) and not isinstance(value, bool))
            or (kind is int and isinstance(value, int) and not isinstance(value, bool))
            or (kind is str and isinstance(value, str))
        )
        if not ok:
            raise DataFileError(
                f"{where}: {key} must be {_KIND_NAMES[kind]} [{unit}], got {_received(value)}"
            )
        if kind is str and len(value) > MAX_STRING:
            raise DataFileError(f"{where}: {key} must be at most {MAX_STRING} characters, got {len(value)}")
        if key == "direction" and value not in ("push", "pull"):
            raise DataFileError(f"{where}: direction must be 'push' or 'pull', got {shown(value)}")
        # finite: the strict reader refuses NaN and numbers beyond the float range
        out[key] = float(value) if kind is float else value
    return out


def _received(value: object) -> str:
    """A parsed JSON value as messages show it: its JSON type and (short) its value."""
    if value is None:
        return "null"
    names = {dict: "an object", list: "an array", str: "a string", bool: "a boolean"}
    return f"{names.get(type(value), 'a number')} {shown(value)}"
