"""Measured input/output histories for calibration: the CSV format and :class:`Measurements`.

A history is what a bench records while the input end A is moved: the length fed in at A,
Delta_l_A(t), and one or both of the length let out at the output end B, Delta_l_B(t), and the
axial force at A, F_A(t). The CSV file has a header row naming its columns (any order), one row per
sample in time order; lines starting with ``#`` and blank lines are ignored:

==================  ===================  ======================================================
dimensionless       SI                   meaning
==================  ===================  ======================================================
``dl_A``            ``dl_A_m``           Delta_l_A, length fed in at A [r_o] or [m] (required)
``dl_B``            ``dl_B_m``           Delta_l_B, length let out at B [r_o] or [m]
``F_A``             ``F_A_N``            F_A, axial force at A, > 0 pushing [EI/r_o^2] or [N]
``t``               ``t``                time, any unit, non-decreasing (optional: plots only)
==================  ===================  ======================================================

At least one of the outputs (Delta_l_B, F_A) is needed; an empty cell is a sample not measured for
that output (Delta_l_A must be in every row). A file uses one system: the dimensionless names
(Liu & Chen 2012, eq. 4-5) or the SI ones, whose scales come from a
:class:`~elastica_nlp.model.units.PhysicalSetup` (r_o, r_i, EI). Signs as in the model: Delta_l_A > 0
pushes rod in at A, Delta_l_B > 0 is rod let out at B, F_A > 0 is compression. The rod is taken to
start unloaded at Delta_l_A = 0, Delta_l_B = 0 (the reference state); the first row need not be
that state. Example::

    # bench run 3, psi = 150 deg
    t,dl_A_m,dl_B_m,F_A_N
    0.0,0.0,0.0,0.0
    0.05,0.0148,0.0,0.081
"""

from __future__ import annotations

import csv
import math
import os
import re
from dataclasses import dataclass

import numpy as np

from .._validate import check_file_path, shown
from ..files.datafile import DataFileError, parse_decimal, read_text
from ..files.io import write_csv
from ..model.units import PhysicalSetup

__all__ = [
    "Measurements",
    "MeasurementsError",
    "read_measurements",
    "COLUMNS",
    "UNITS",
    "MAX_MAGNITUDE",
    "MAX_TIME",
    "MAX_FILE_BYTES",
    "MAX_SAMPLES",
]

#: Most samples of a history. Every evaluation of the model in a fit solves one equilibrium per
#: sample (some 20 ms each on one core), and a fit evaluates the model 10 to 60 times: 10,000
#: samples are several minutes per evaluation and hours per fit (10^6 rows would be weeks). A bench
#: records far fewer distinct states; thin a denser record before fitting.
MAX_SAMPLES = 10_000

#: CSV column of each quantity in each unit system
COLUMNS = {
    "dimensionless": {"t": "t", "dl_A": "dl_A", "dl_B": "dl_B", "F_A": "F_A"},
    "SI": {"t": "t", "dl_A": "dl_A_m", "dl_B": "dl_B_m", "F_A": "F_A_N"},
}
#: unit of each quantity in each unit system
UNITS = {
    "dimensionless": {"dl_A": "r_o", "dl_B": "r_o", "F_A": "EI/r_o^2"},
    "SI": {"dl_A": "m", "dl_B": "m", "F_A": "N"},
}
#: the measured outputs a history can have
OUTPUTS = ("dl_B", "F_A")
#: largest magnitude of a measured Delta_l_A, Delta_l_B or F_A, in the units of its column
#: (r_o, EI/r_o^2, m or N); see :data:`MAGNITUDE_REASON`
MAX_MAGNITUDE = 1e6
MAGNITUDE_REASON = (
    "the model's lengths are a few r_o (the reference rod is psi (1 + eta)/2 r_o long) and its forces a "
    "few EI/r_o^2 (0.08 N on the paper's bench), in metres and newtons less still, so a value beyond it is "
    "a unit or column mistake; near the floating-point limit the squared residuals of a fit overflow and "
    "its residual sum comes out as null"
)
#: largest magnitude of a time (any unit; nanoseconds since 1970 are 1.8e18)
MAX_TIME = 1e20
TIME_LIMIT_REASON = "times up to nanoseconds since 1970 fit below it, and plots of larger ones overflow"
#: largest measurements file read [bytes] (about a million samples)
MAX_FILE_BYTES = 64 * 2**20


class MeasurementsError(ValueError):
    """A measured history that cannot be used (the message names the file, row and column)."""


def _array(name: str, v, n: int | None, *, allow_missing: bool) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise MeasurementsError(f"{name} must be a 1-D sequence of real numbers, got {shown(v)}") from None
    if a.ndim != 1:
        raise MeasurementsError(f"{name} must be 1-D, got shape {a.shape}")
    if n is not None and a.size != n:
        raise MeasurementsError(f"{name} has {a.size} samples, dl_A has {n}")
    if np.any(np.isinf(a)) or (not allow_missing and np.any(np.isnan(a))):
        what = "finite numbers" if not allow_missing else "finite numbers or NaN (not measured)"
        raise MeasurementsError(f"{name} must hold {what}")
    return a


@dataclass(frozen=True, eq=False)
class Measurements:
    """A measured history: the input Delta_l_A and the outputs measured with it.

    Parameters
    ----------
    dl_A : array
        Length fed in at A at each sample [r_o] (dimensionless) or [m] (SI); finite; 1 to
        :data:`MAX_SAMPLES` samples.
    dl_B, F_A : array, optional
        Length let out at B [r_o] or [m], axial force at A [EI/r_o^2] or [N]; NaN where a sample was
        not measured. At least one of them, with at least one value.
    t : array, optional
        Sample times (any unit, non-decreasing); used for plots only.
    units : {'dimensionless', 'SI'}
        The unit system of all the values.
    source : str
        Where the values came from (a file name), for messages.
    """

    dl_A: np.ndarray
    dl_B: np.ndarray | None = None
    F_A: np.ndarray | None = None
    t: np.ndarray | None = None
    units: str = "dimensionless"
    source: str = "<measurements>"

    def __post_init__(self) -> None:
        if self.units not in COLUMNS:
            raise MeasurementsError(f"units must be 'dimensionless' or 'SI', got {self.units!r}")
        dl_A = _array("dl_A", self.dl_A, None, allow_missing=False)
        if dl_A.size < 1:
            raise MeasurementsError(f"{self.source}: no samples")
        if dl_A.size > MAX_SAMPLES:
            raise MeasurementsError(
                f"{self.source}: {dl_A.size} samples, at most {MAX_SAMPLES} can be fitted (each model "
                "evaluation solves one equilibrium per sample): thin the record, e.g. keep one row in "
                f"{-(-dl_A.size // MAX_SAMPLES)}"
            )
        object.__setattr__(self, "dl_A", dl_A)
        for name in ("dl_B", "F_A", "t"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, _array(name, v, dl_A.size, allow_missing=name != "t"))
        if all(getattr(self, k) is None or not np.any(np.isfinite(getattr(self, k))) for k in OUTPUTS):
            raise MeasurementsError(
                f"{self.source}: no measured output: give Delta_l_B ({self.column('dl_B')}) and/or F_A "
                f"({self.column('F_A')}) besides the input {self.column('dl_A')}"
            )
        for name in ("dl_A", "dl_B", "F_A", "t"):
            v = getattr(self, name)
            limit = MAX_TIME if name == "t" else MAX_MAGNITUDE
            if v is not None and np.any(np.abs(v) > limit):
                k = int(np.flatnonzero(np.abs(v) > limit)[0])
                unit = "any unit" if name == "t" else self.unit(name)
                why = TIME_LIMIT_REASON if name == "t" else MAGNITUDE_REASON
                raise MeasurementsError(
                    f"{self.source}: {name}[{k}] = {float(v[k])!r} is larger in magnitude than the {limit:g} "
                    f"[{unit}] a measured value may be: {why}"
                )
        if self.t is not None and np.any(np.diff(self.t) < 0):
            k = int(np.flatnonzero(np.diff(self.t) < 0)[0])
            raise MeasurementsError(
                f"{self.source}: t must not decrease (samples in time order), but "
                f"t = {float(self.t[k + 1])!r} follows t = {float(self.t[k])!r}"
            )

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.dl_A.size)

    @property
    def outputs(self) -> tuple[str, ...]:
        """The outputs with at least one measured value: a subset of ('dl_B', 'F_A')."""
        return tuple(
            k for k in OUTPUTS if getattr(self, k) is not None and np.any(np.isfinite(getattr(self, k)))
        )

    def column(self, quantity: str) -> str:
        """The CSV column name of ``quantity`` ('t', 'dl_A', 'dl_B' or 'F_A') in this unit system."""
        return COLUMNS[self.units][quantity]

    def unit(self, quantity: str) -> str:
        """The unit of ``quantity`` ('dl_A', 'dl_B' or 'F_A') in this unit system."""
        return UNITS[self.units][quantity]

    def dimensionless_input(self, setup: PhysicalSetup | None) -> np.ndarray:
        """Delta_l_A / r_o [-] (the model's input)."""
        if self.units == "dimensionless":
            return self.dl_A.copy()
        if setup is None:
            raise MeasurementsError(
                f"{self.source} is in SI units ({self.column('dl_A')}, ...): a PhysicalSetup (r_o, r_i, EI) "
                "is needed to make it dimensionless"
            )
        return self.dl_A / setup.r_o

    def to_csv(self, path: str | os.PathLike) -> None:
        """Write the history in the CSV format of :func:`read_measurements` (atomically)."""
        cols = [self.column(k) for k in ("t", "dl_A", "dl_B", "F_A") if getattr(self, k) is not None]
        rows = []
        for i in range(self.n):
            rows.append(
                {
                    self.column(k): float(getattr(self, k)[i])
                    for k in ("t", "dl_A", "dl_B", "F_A")
                    if getattr(self, k) is not None
                }
            )
        write_csv(path, rows, cols)


def _row(line: str, where: str) -> list[str]:
    """The cells of one line of the file (a CSV row never spans lines here)."""
    try:
        return next(csv.reader([line], strict=True))
    except csv.Error as exc:
        if '"' in line and line.count('"') % 2:
            raise MeasurementsError(
                f"{where}: a quoted cell is not closed on its line (the cells are numbers: they need no "
                "quotes, and a cell cannot hold a line break)"
            ) from None
        raise MeasurementsError(f"{where}: not a CSV row ({exc})") from None


def _cell_value(cell: str, where: str, limit: float, unit: str) -> float:
    """A cell as a float: a plain decimal of at most ``limit`` in magnitude."""
    v = parse_decimal(cell)
    if v is None:
        try:
            finite = math.isfinite(float(cell))
        except ValueError:
            finite = True  # not a number of any kind
        if not finite:
            raise MeasurementsError(f"{where}: {shown(cell)} is not a finite number")
        raise MeasurementsError(
            f"{where}: {shown(cell)} is not a number (a plain decimal of at most 64 characters such as "
            "0.05 or -1.2e-3 is expected)"
        )
    if abs(v) > limit:
        why = TIME_LIMIT_REASON if unit == "any unit" else MAGNITUDE_REASON
        raise MeasurementsError(
            f"{where}: {shown(cell)} is larger in magnitude than the {limit:g} [{unit}] a measured value "
            f"may be: {why}"
        )
    return v


def read_measurements(path: str | os.PathLike) -> Measurements:
    """Read a measured history from a CSV file (the format of this module's docstring).

    The file is data (:mod:`elastica_nlp.files.datafile`): a regular UTF-8 file (a byte-order mark is
    allowed) of at most :data:`MAX_FILE_BYTES`, one row per line (a quoted cell cannot hold a line
    break), cells that are plain ASCII decimals (``1_2`` and digits of other scripts, which
    Python's ``float`` would take, are refused), measured values of magnitude at most
    :data:`MAX_MAGNITUDE` and times of at most :data:`MAX_TIME`.

    Raises
    ------
    MeasurementsError
        (a ``ValueError``) naming the file, the line and the column: a missing or unreadable file, no
        header, unknown or repeated columns, columns of both unit systems, a missing Delta_l_A or no
        output column, a cell that is not a number or too large, a row with too many or too few
        cells, t decreasing. Nothing is written.
    """
    path = check_file_path("path", path)
    name = os.fspath(path)
    try:
        text = read_text(path, "measurements file", max_bytes=MAX_FILE_BYTES, bom=True)
    except DataFileError as exc:
        raise MeasurementsError(str(exc)) from None
    # lines as an editor numbers them (str.splitlines would also split at form feeds and U+2028)
    lines = [
        (k + 1, line)
        for k, line in enumerate(re.split(r"\r\n|\r|\n", text))
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not lines:
        raise MeasurementsError(
            f"{name!r} is empty: expected a header such as 't,dl_A,dl_B' and one row per sample"
        )
    header_line = lines[0][0]
    header = [h.strip() for h in _row(lines[0][1], f"{name!r}, line {header_line}")]
    known = {c: (system, q) for system, cols in COLUMNS.items() for q, c in cols.items()}
    unknown = [h for h in header if h not in known]
    if unknown:
        accepted = ", ".join(sorted({c for cols in COLUMNS.values() for c in cols.values()}))
        raise MeasurementsError(
            f"{name!r}, line {header_line}: unknown column {shown(unknown[0])}; the columns are {accepted} "
            "(dimensionless or SI names, see elastica_nlp.studies.measurements)"
        )
    if len(set(header)) != len(header):
        dup = next(h for h in header if header.count(h) > 1)
        raise MeasurementsError(f"{name!r}, line {header_line}: column {dup!r} appears twice")
    systems = {known[h][0] for h in header if h != "t"}
    if len(systems) > 1:
        raise MeasurementsError(
            f"{name!r}: columns of both unit systems ({', '.join(h for h in header if h != 't')}): use the "
            "dimensionless names (dl_A, dl_B, F_A) or the SI ones (dl_A_m, dl_B_m, F_A_N), not both"
        )
    units = systems.pop() if systems else "dimensionless"
    cols = COLUMNS[units]
    if cols["dl_A"] not in header:
        raise MeasurementsError(
            f"{name!r}: no input column {cols['dl_A']!r} (Delta_l_A, the length fed in at A)"
        )
    # the limit and the unit of each column
    limits = {
        h: (MAX_TIME, "any unit") if h == "t" else (MAX_MAGNITUDE, UNITS[units][known[h][1]]) for h in header
    }
    values: dict[str, list[float]] = {h: [] for h in header}
    for line_no, line in lines[1:]:
        row = _row(line, f"{name!r}, line {line_no}")
        if len(row) != len(header):
            raise MeasurementsError(
                f"{name!r}, line {line_no}: {len(row)} cells, the header has {len(header)} "
                f"({', '.join(header)})"
            )
        for h, cell in zip(header, row, strict=True):
            cell = cell.strip()
            if cell == "":
                if h in (cols["dl_A"], "t"):
                    raise MeasurementsError(
                        f"{name!r}, line {line_no}: column {h!r} is empty (it is required in every row)"
                    )
                values[h].append(math.nan)
                continue
            values[h].append(_cell_value(cell, f"{name!r}, line {line_no}, column {h!r}", *limits[h]))
    if not values[cols["dl_A"]]:
        raise MeasurementsError(f"{name!r} has a header but no samples")

    def get(q: str):
        c = cols[q]
        return np.array(values[c]) if c in values else None

    return Measurements(
        dl_A=get("dl_A"), dl_B=get("dl_B"), F_A=get("F_A"), t=get("t"), units=units, source=repr(name)
    )
