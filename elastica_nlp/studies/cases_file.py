"""The cases file of a sweep (``elastica-nlp sweep KIND --cases FILE.json``), read as data.

The file holds a JSON list of cases, each an object with keys among
:data:`~elastica_nlp.studies.sweep.CASE_KEYS`::

    [{"psi_deg": 150, "eta": 0.8, "mu_clamp": 0.3},
     {"channel": "ellipse.toml", "mu_wall": 0.2},
     {"channel": {"kind": "elliptic", "psi_deg": 150, "eta": 0.8, "aspect": 1.1}}]

:func:`read_cases` reads it strictly (:mod:`elastica_nlp.files.datafile`: at most
:data:`MAX_CASES_BYTES`, no NaN, no key twice in an object, integers of at most 20 digits,
nesting at most 32 deep) and checks the type of every value: ``psi_deg``, ``eta``, ``mu_wall``,
``mu_clamp`` and ``amplitude`` are numbers, ``aspect`` a number or null (the circle),
``direction`` a string, ``channel`` the path of a channel TOML file (relative to the cases
file's folder), a channel description (an object, as in a TOML file) or null. The ranges are
checked by :func:`~elastica_nlp.studies.sweep.normalise_cases` with ``source=`` the file, so that every
message names the file and the case: ``cases file 'c.json', cases[2]: psi_deg must lie in ...``.
"""

from __future__ import annotations

import os
from pathlib import Path

from .._validate import shown, shown_key
from ..files.datafile import DataFileError, read_json
from .sweep import CASE_KEYS, MAX_SWEEP_CASES

__all__ = ["MAX_CASES", "MAX_CASES_BYTES", "read_cases", "source_of"]

#: largest cases file read [bytes]
MAX_CASES_BYTES = 16 * 2**20
#: most cases a file may hold: the most a sweep takes (each is a path computation of seconds to
#: minutes: a larger sweep is better split into several files, each resumable on its own)
MAX_CASES = MAX_SWEEP_CASES
#: longest channel path [characters]
MAX_PATH = 4096

#: the JSON type each case key takes (the names used in messages)
_TYPES = {
    "psi_deg": ("a number", "deg"),
    "eta": ("a number", "dimensionless, r_i/r_o"),
    "aspect": ("a number or null", "dimensionless, vertical/horizontal semi-axis"),
    "channel": ("a channel file path, a channel object or null", ""),
    "mu_wall": ("a number", "dimensionless"),
    "mu_clamp": ("a number", "dimensionless"),
    "direction": ("'push' or 'pull'", ""),
    "amplitude": ("a number", "r_o"),
}


def source_of(path: str | os.PathLike) -> str:
    """How messages name the cases file ``path``: ``cases file 'c.json'``."""
    return f"cases file {os.fspath(path)!r}"


def _received(value: object) -> str:
    if value is None:
        return "null"
    names = {dict: "an object", list: "an array", str: "a string", bool: "a boolean"}
    return f"{names.get(type(value), 'a number')} {shown(value)}"


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def read_cases(path: str | os.PathLike) -> list[dict]:
    """The cases of the JSON file ``path``, their types checked (see the module docstring).

    Returns
    -------
    list of dict
        One case per object, as in the file, with a relative ``channel`` path made relative to
        the file's folder; for :func:`~elastica_nlp.studies.sweep.normalise_cases` (pass
        ``source=source_of(path)``) or :func:`~elastica_nlp.studies.sweep.sweep`.

    Raises
    ------
    DataFileError
        (a ``ValueError``) one line naming the file, the case (``cases[i]``) and the key; nothing
        is written.
    """
    where = source_of(path)
    data = read_json(path, "cases file", max_bytes=MAX_CASES_BYTES)
    if not isinstance(data, list) or not data:
        raise DataFileError(f"{where} must hold a non-empty JSON list of objects, got {_received(data)}")
    if len(data) > MAX_CASES:
        raise DataFileError(
            f"{where} holds {len(data)} cases, more than the {MAX_CASES} a cases file may hold: split it"
        )
    folder = Path(path).parent
    out = []
    for i, case in enumerate(data):
        at = f"{where}, cases[{i}]"
        if not isinstance(case, dict):
            raise DataFileError(
                f"{at} must be an object with keys among {', '.join(CASE_KEYS)}, got {_received(case)}"
            )
        unknown = sorted(shown_key(k) for k in case if k not in _TYPES)
        if unknown:
            raise DataFileError(
                f"{at}: unknown key(s) {', '.join(unknown)}; a case takes {', '.join(CASE_KEYS)}"
            )
        for key, value in case.items():
            if key == "channel":
                ok = value is None or isinstance(value, (str, dict))
            elif key == "direction":
                ok = isinstance(value, str)
            else:
                ok = _is_number(value) or (key == "aspect" and value is None)
            if not ok:
                kind, unit = _TYPES[key]
                unit = f" [{unit}]" if unit else ""
                raise DataFileError(f"{at}: {key} must be {kind}{unit}, got {_received(value)}")
        case = dict(case)
        ch = case.get("channel")
        if isinstance(ch, str):
            if not ch or len(ch) > MAX_PATH or "\x00" in ch:
                raise DataFileError(
                    f"{at}: channel must name a TOML file (1 to {MAX_PATH} characters, no NUL), "
                    f"got {shown(ch)}"
                )
            if not os.path.isabs(ch):
                case["channel"] = str(folder / ch)
        out.append(case)
    return out
