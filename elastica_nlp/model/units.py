"""Physical units: the scales of Liu & Chen (2012), eq. (4)-(5), for one physical set-up.

The model works in dimensionless variables: lengths are divided by the outer radius r_o,
forces by EI/r_o^2, moments by EI/r_o and distributed forces by EI/r_o^3. A
:class:`PhysicalSetup` holds r_o, r_i and EI and converts between those variables and SI
(or millimetres for lengths); :func:`si_report` and :func:`add_si_columns` add the SI values to a
result's JSON fields and CSV file.

Examples
--------
>>> from elastica_nlp.model.units import PAPER_BENCH
>>> round(PAPER_BENCH.length_to_mm(0.3), 9)  # the paper's input amplitude 0.3
30.0
>>> channel = PAPER_BENCH.channel(150.0)  # psi = 150 deg, eta = r_i/r_o
"""

from __future__ import annotations

import csv
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from elastica_nlp._validate import check_finite, check_positive, describe, shown
from elastica_nlp.files.io import write_csv
from elastica_nlp.model.inputs import CircularChannel

__all__ = [
    "PhysicalSetup",
    "PAPER_BENCH",
    "SI_QUANTITIES",
    "si_report",
    "add_si_columns",
    "LENGTH_RANGE_M",
    "EI_RANGE",
    "YOUNGS_MODULUS_RANGE",
]

_EI_UNIT = "N·m²"

#: Range of the physical lengths [m]: the outer radius r_o (the length scale; r_i lies in (0, r_o)),
#: the strip's width and thickness.
#: From a micrometre (micro-catheter lumens, MEMS channels) to a kilometre (pipeline bends); inside
#: it, and with EI in :data:`EI_RANGE`, every scale (force EI/r_o^2 in [1e-21, 1e21] N) and every
#: converted result is a normal finite double. At r_o = 1e-300 m the force scale overflowed, and
#: the conversion of the results failed after the computation.
LENGTH_RANGE_M = (1e-6, 1e3)
#: Range of the flexural rigidity EI [N·m²]: from a 10 µm polymer fibre (~5e-13) to a steel pipe of
#: a metre (~1e9).
EI_RANGE = (1e-15, 1e9)
#: Range of Young's modulus E [Pa]: from soft hydrogels (~1 kPa) to diamond (~1.2e12 Pa).
YOUNGS_MODULUS_RANGE = (1e3, 1e13)


def _in_range(name: str, value: Any, bounds: tuple[float, float], unit: str) -> float:
    """``value`` as a float in the closed interval ``bounds`` [unit], or a one-line ValueError."""
    v = check_positive(name, value, unit)
    lo, hi = bounds
    if not lo <= v <= hi:
        raise ValueError(
            f"{name} must lie in [{lo:g}, {hi:g}] [{unit}], got {v!r} (the documented range of physical "
            "set-ups, elastica_nlp.units)"
        )
    return v


#: Dimensionless quantities by name, and the physical unit :meth:`PhysicalSetup.si_fields` gives them
#: (the suffix of the new key): lengths [r_o] in mm, forces [EI/r_o²] in N, energies (work of F_A)
#: [EI/r_o] in mJ, moments [EI/r_o] in N·mm.
SI_QUANTITIES: dict[str, str] = {
    **dict.fromkeys(
        ("dl", "dl_A", "dl_B", "dl_max", "s_B", "s_C", "s_D", "output_top", "output_valley", "amplitude",
         "lost_motion", "travel", "reversal_input", "output_moves_at"),
        "mm",
    ),
    **dict.fromkeys(
        ("F_A", "F_max", "F_min", "F_A_max", "F_A_min", "R_C", "T_C", "R_D", "T_D", "Q_A", "P_B", "Q_B",
         "dF", "F_limit"),
        "N",
    ),
    **dict.fromkeys(("energy_dissipated", "input_work"), "mJ"),
    "M_A": "Nmm",
}  # fmt: skip


_positive = check_positive


def _scaled(name: str, value: Any, factor: float, unit: str) -> Any:
    """Return ``value * factor``: a float for a scalar, a float array for an array-like.

    Non-finite or non-numeric input raises ``ValueError`` naming ``name`` and ``unit``.
    """
    if np.ndim(value) == 0:
        return check_finite(name, value, unit) * factor
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be an array of finite real numbers [{unit}], got {shown(value)}"
        ) from None
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be an array of finite real numbers [{unit}], got {shown(value)}")
    return arr * factor


@dataclass(frozen=True)
class PhysicalSetup:
    """A physical channel and rod: the scales that make the model dimensionless.

    Parameters
    ----------
    r_o : float
        Outer channel radius [m], in :data:`LENGTH_RANGE_M` = [1e-6, 1e3]. The length scale (Liu &
        Chen 2012, eq. (4)).
    r_i : float
        Inner channel radius [m], in (0, r_o).
    EI : float
        Flexural rigidity of the rod [N·m²], in :data:`EI_RANGE` = [1e-15, 1e9].

    See Also
    --------
    PhysicalSetup.from_rectangular_section : build EI from Young's modulus and a strip section.

    Notes
    -----
    Scales (Liu & Chen 2012, eq. (4)-(5)): length r_o [m], force EI/r_o² [N], moment EI/r_o
    [N·m], distributed force EI/r_o³ [N/m]. A dimensionless value times its scale is the
    physical value.
    """

    r_o: float
    r_i: float
    EI: float

    def __post_init__(self) -> None:
        r_o = _in_range("r_o", self.r_o, LENGTH_RANGE_M, "m")
        r_i = check_finite("r_i", self.r_i, "m")
        if not 0.0 < r_i < r_o:
            raise ValueError(f"r_i must lie in (0, r_o) = (0, {r_o:g}) [m], got {r_i!r}")
        ei = _in_range("EI", self.EI, EI_RANGE, _EI_UNIT)
        object.__setattr__(self, "r_o", r_o)
        object.__setattr__(self, "r_i", r_i)
        object.__setattr__(self, "EI", ei)

    @classmethod
    def from_rectangular_section(cls, r_o: float, r_i: float, E: float, b: float, h: float) -> PhysicalSetup:
        """Build from a rectangular strip bending about its thin direction.

        Parameters
        ----------
        r_o : float
            Outer channel radius [m], in :data:`LENGTH_RANGE_M`.
        r_i : float
            Inner channel radius [m], in (0, r_o).
        E : float
            Young's modulus [Pa], in :data:`YOUNGS_MODULUS_RANGE` = [1e3, 1e13].
        b : float
            Width of the strip, out of the plane of bending [m], in :data:`LENGTH_RANGE_M`.
        h : float
            Thickness of the strip, in the plane of bending [m], in :data:`LENGTH_RANGE_M` and
            (0, min(b, r_o - r_i)):
            no thicker than it is wide (else it would bend the other way) and thinner than
            the gap it lies in.

        Returns
        -------
        PhysicalSetup
            With EI = E b h³ / 12 [N·m²].
        """
        r_o = _in_range("r_o", r_o, LENGTH_RANGE_M, "m")
        r_i = check_finite("r_i", r_i, "m")
        if not 0.0 < r_i < r_o:
            raise ValueError(f"r_i must lie in (0, r_o) = (0, {r_o:g}) [m], got {r_i!r}")
        E = _in_range("E", E, YOUNGS_MODULUS_RANGE, "Pa")
        b = _in_range("b", b, LENGTH_RANGE_M, "m")
        h = _in_range("h", h, LENGTH_RANGE_M, "m")
        if h > b:
            raise ValueError(
                f"h must be <= b = {b:g} [m] (h is the thickness in the plane of bending), got {h!r}"
            )
        gap = r_o - r_i
        if h >= gap:
            raise ValueError(f"h must be < r_o - r_i = {gap:g} [m] (the strip must fit the gap), got {h!r}")
        return cls(r_o=r_o, r_i=r_i, EI=E * b * h**3 / 12.0)

    @property
    def eta(self) -> float:
        """Radius ratio r_i/r_o [-]."""
        return self.r_i / self.r_o

    @property
    def length_scale(self) -> float:
        """Length scale r_o [m]."""
        return self.r_o

    @property
    def force_scale(self) -> float:
        """Force scale EI/r_o² [N] (Liu & Chen 2012, eq. (4))."""
        return self.EI / self.r_o**2

    @property
    def moment_scale(self) -> float:
        """Moment scale EI/r_o [N·m] (Liu & Chen 2012, eq. (4))."""
        return self.EI / self.r_o

    @property
    def distributed_scale(self) -> float:
        """Distributed-force scale EI/r_o³ [N/m] (Liu & Chen 2012, eq. (5))."""
        return self.EI / self.r_o**3

    def length_to_mm(self, x: Any) -> Any:
        """Dimensionless length(s) ``x`` [-] to millimetres [mm]."""
        return _scaled("x", x, 1e3 * self.r_o, "dimensionless length, lengths / r_o")

    def length_from_mm(self, mm: Any) -> Any:
        """Length(s) ``mm`` in millimetres [mm] to dimensionless length [-]."""
        return _scaled("mm", mm, 1e-3 / self.r_o, "mm")

    def force_to_newton(self, f: Any) -> Any:
        """Dimensionless force(s) ``f`` [-] to newtons [N]."""
        return _scaled("f", f, self.force_scale, "dimensionless force, forces / (EI/r_o²)")

    def force_from_newton(self, N: Any) -> Any:
        """Force(s) ``N`` in newtons [N] to dimensionless force [-]."""
        return _scaled("N", N, 1.0 / self.force_scale, "N")

    def moment_to_newton_metre(self, m: Any) -> Any:
        """Dimensionless moment(s) ``m`` [-] to newton metres [N·m]."""
        return _scaled("m", m, self.moment_scale, "dimensionless moment, moments / (EI/r_o)")

    def moment_from_newton_metre(self, Nm: Any) -> Any:
        """Moment(s) ``Nm`` in newton metres [N·m] to dimensionless moment [-]."""
        return _scaled("Nm", Nm, 1.0 / self.moment_scale, "N·m")

    def distributed_to_newton_per_metre(self, q: Any) -> Any:
        """Dimensionless distributed force(s) ``q`` [-] to newtons per metre [N/m] (eq. (5))."""
        return _scaled("q", q, self.distributed_scale, "dimensionless distributed force, q / (EI/r_o³)")

    def energy_to_millijoule(self, w: Any) -> Any:
        """Dimensionless work or energy ``w`` [EI/r_o] to millijoules [mJ]."""
        return _scaled("w", w, 1e3 * self.moment_scale, "dimensionless energy, energies / (EI/r_o)")

    def si_fields(self, values: Mapping[str, Any]) -> dict:
        """The physical values of the known quantities in ``values`` (see :data:`SI_QUANTITIES`).

        Parameters
        ----------
        values : mapping
            Dimensionless values by name (``{"dl_max": 0.174, "F_max": 3.63, "outcome": ...}``).
            Names not in :data:`SI_QUANTITIES` are left out; a value None (does not apply, e.g.
            no Delta_l_max) gives None.

        Returns
        -------
        dict
            ``{"dl_max_mm": 17.4, "F_max_N": 0.285}``: the name with the unit as suffix, in the
            order of ``values``. Only r_o and EI enter (eq. (4)-(5)).
        """
        if not isinstance(values, Mapping):
            raise TypeError(
                f"values must be a mapping of names to dimensionless values, got {describe(values)}"
            )
        convert = {
            "mm": self.length_to_mm,
            "N": self.force_to_newton,
            "mJ": self.energy_to_millijoule,
            "Nmm": lambda m: 1e3 * self.moment_to_newton_metre(m),
        }
        out: dict = {}
        for key, v in values.items():
            unit = SI_QUANTITIES.get(key)
            if unit is not None:
                out[f"{key}_{unit}"] = None if v is None else float(convert[unit](v))
        return out

    def with_eta(self, eta: float) -> PhysicalSetup:
        """The same outer radius and rod with the inner radius r_i = ``eta`` r_o (a sweep over eta)."""
        eta = check_finite("eta", eta, "dimensionless, r_i/r_o")
        return PhysicalSetup(r_o=self.r_o, r_i=eta * self.r_o, EI=self.EI)

    def to_dict(self) -> dict:
        """r_o [m], r_i [m], EI [N·m²] and the force scale EI/r_o² [N], for result files."""
        return {
            "r_outer_m": self.r_o,
            "r_inner_m": self.r_i,
            "EI_N_m2": self.EI,
            "force_scale_N": self.force_scale,
        }

    def channel(self, psi_deg: float) -> CircularChannel:
        """The dimensionless channel of this set-up with span angle ``psi_deg`` [deg], in (0, 180)."""
        return CircularChannel.from_degrees(psi_deg, self.eta)


#: The experimental bench of Liu & Chen (2012), Section 5: acrylic channel r_i = 8 cm,
#: r_o = 10 cm; SK5 carbon-steel strip, E = 205 GPa, section 46 mm x 0.1 mm bending about the
#: 0.1 mm direction. EI = 7.858e-4 N·m², force scale 7.858e-2 N.
PAPER_BENCH = PhysicalSetup.from_rectangular_section(r_o=0.10, r_i=0.08, E=205e9, b=0.046, h=0.1e-3)


def si_report(setup: PhysicalSetup | None, source: str = "options", **dimensionless: float | None) -> dict:
    """JSON fields for a physical set-up: ``{"physical": {...}, "dl_max_mm": ..., ...}``; {} without one.

    ``dimensionless`` are the values to convert by name (:meth:`PhysicalSetup.si_fields`).
    """
    if setup is None:
        return {}
    return {"physical": {**setup.to_dict(), "source": source}, **setup.si_fields(dimensionless)}


def add_si_columns(path: str | Path, setup: PhysicalSetup | None) -> None:
    """Append to the CSV file ``path`` the SI columns of its dimensionless columns (``F_A`` ->
    ``F_A_N``, ``dl`` -> ``dl_mm``, ...; :data:`SI_QUANTITIES`), in place
    (atomically). The cells read back exactly (they are shortest round-trip decimals), so the
    converted values are those of the computed numbers. Nothing happens without a set-up."""
    if setup is None:
        return
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        columns = list(reader.fieldnames or [])
        rows = list(reader)
    known = [c for c in columns if c in SI_QUANTITIES]
    extra = [f"{c}_{SI_QUANTITIES[c]}" for c in known]
    out = []
    for r in rows:
        vals = {c: (float(r[c]) if r[c] not in ("", None) else None) for c in known}
        out.append({**r, **setup.si_fields(vals)})
    write_csv(path, out, columns + extra)
