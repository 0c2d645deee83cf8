"""Physical units on the command line: the SI options of the path, sweep and calibration commands.

The model is dimensionless (Liu & Chen 2012, eq. (4)-(5)). A command becomes physical when it is
given a *physical set-up*, either the paper's bench (``--bench``) or

- ``--r-outer R_O`` [m], the length scale (on a channel file: the file's length unit);
- the inner wall, on the paper's circle: ``--r-inner R_I`` [m] *or* ``--eta`` (never both: they
  say the same thing); a channel file (circular or elliptic) fixes it through its own eta;
- the stiffness: ``--EI`` [N m^2] *or* all three of ``--youngs-modulus`` [Pa], ``--width`` and
  ``--thickness`` [m] of a rectangular strip (EI = E b h^3 / 12; h <= b and h < r_o - r_i).

The rule for inputs: every dimensionless option keeps its name, meaning and default. With a
physical set-up a dimensional input may be given in physical units instead, by the option with
the unit as suffix (``--amplitude-mm``, ``--dF-N``, ``--F-limit-N``); never both forms of one
input, and a suffixed form without a set-up is an error (it could not be converted). Outputs then
carry both: JSON fields with the unit as suffix next to the dimensionless ones (``dl_max`` and
``dl_max_mm``, ``F_max`` and ``F_max_N``, ``energy_dissipated`` and ``energy_dissipated_mJ``,
:data:`~elastica_nlp.model.units.SI_QUANTITIES`) and the set-up under ``"physical"``; CSV files get the
same columns appended; text output names the units.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence

from .._validate import check_finite, check_positive
from ..model.units import PAPER_BENCH, PhysicalSetup

__all__ = [
    "add_si_options",
    "add_si_input",
    "apply_si_geometry",
    "physical_setup",
    "resolve_si_inputs",
    "si_text",
]

#: option dest -> (the dimensionless option's dest, unit of the suffixed form, default)
SI_INPUTS: dict[str, tuple[str, str, float | None]] = {
    "amplitude_mm": ("amplitude", "mm", 0.3),
    "dF_N": ("dF", "N", 0.1),
    "F_limit_N": ("F_limit", "N", None),
}
_SECTION = ("youngs_modulus", "width", "thickness")
_FLAG = {
    "r_outer": "--r-outer",
    "r_inner": "--r-inner",
    "EI": "--EI",
    "youngs_modulus": "--youngs-modulus",
    "width": "--width",
    "thickness": "--thickness",
}


def add_si_options(p: argparse.ArgumentParser, *, many: bool = False) -> None:
    """Add ``--bench`` and the SI set-up options to ``p``; ``many``: ``--r-inner`` takes several
    values (a sweep over the inner radius)."""
    g = p.add_argument_group(
        "physical units (optional; then results also in mm, N and mJ)",
        "--bench, or --r-outer with the inner wall (--r-inner or --eta) and the stiffness (--EI, or "
        "--youngs-modulus, --width and --thickness); then --amplitude-mm, --dF-N, --F-limit-N may replace "
        "the dimensionless inputs",
    )
    g.add_argument(
        "--bench",
        action="store_true",
        help="the paper's bench (r_o = 10 cm, r_i = 8 cm, steel strip E = 205 GPa, 46 mm x 0.1 mm, "
        "EI = 7.86e-4 N m^2; needs eta = 0.8)",
    )
    g.add_argument("--r-outer", type=float, default=None, metavar="M", help="outer channel radius r_o [m]")
    g.add_argument(
        "--r-inner",
        type=float,
        nargs="+" if many else None,
        default=None,
        metavar="M",
        help="inner channel radius r_i [m] (eta = r_i/r_o; instead of --eta)"
        + ("; several values are swept" if many else ""),
    )
    g.add_argument("--EI", type=float, default=None, metavar="N_M2", help="flexural rigidity EI [N m^2]")
    g.add_argument("--youngs-modulus", type=float, default=None, metavar="PA", help="Young's modulus E [Pa]")
    g.add_argument(
        "--width", type=float, default=None, metavar="M", help="strip width b [m], out of the bending plane"
    )
    g.add_argument(
        "--thickness",
        type=float,
        default=None,
        metavar="M",
        help="strip thickness h [m], in the bending plane",
    )


def add_si_input(p: argparse.ArgumentParser, dest: str, *, many: bool = False) -> None:
    """Add the unit-suffixed form ``dest`` of a dimensionless input (one of :data:`SI_INPUTS`)."""
    plain, unit, _ = SI_INPUTS[dest]
    what = {"amplitude": "input amplitude", "dF": "force increment", "F_limit": "cap on |F_A|"}[plain]
    p.add_argument(
        f"--{plain.replace('_', '-')}-{unit}",
        dest=dest,
        type=float,
        nargs="+" if many else None,
        default=None,
        metavar=unit.upper(),
        help=f"{what} [{unit}], instead of --{plain.replace('_', '-')} (needs a physical set-up)",
    )


def _given(args: argparse.Namespace, dest: str) -> bool:
    return getattr(args, dest, None) is not None


def _si_mode(args: argparse.Namespace) -> bool:
    return any(_given(args, k) for k in ("r_outer", "r_inner", "EI", *_SECTION))


def _eta_of(r_i: float, r_o: float) -> float:
    """r_i / r_o to 15 significant digits: 8 cm / 10 cm is eta = 0.8, not 0.7999999999999999 (the
    inputs are not known better, and results then echo the ratio as the user would write it)."""
    return float(f"{r_i / r_o:.15g}")


def apply_si_geometry(args: argparse.Namespace, *, channel_file: bool = False) -> None:
    """Turn ``--r-inner`` into ``args.eta`` (one value, or a list with ``many``) and check the
    geometric SI options; call before the channel is built.

    Raises
    ------
    ValueError
        ``--r-inner`` without ``--r-outer``, with ``--eta``, or with a channel file; a radius
        that is not a positive number or an inner radius not below the outer one.
    """
    if args.bench and _si_mode(args):
        given = ", ".join(_FLAG[k] for k in _FLAG if _given(args, k))
        raise ValueError(
            f"--bench is the paper's set-up: give either --bench or your own ({given}), not both"
        )
    if not _given(args, "r_inner"):
        return
    if channel_file:
        raise ValueError(
            "--r-inner with --channel: the channel file fixes the inner wall (its eta); give --r-outer only"
        )
    if not _given(args, "r_outer"):
        raise ValueError("--r-inner needs --r-outer (the length scale, r_o [m])")
    eta = getattr(args, "eta", None)
    if eta is not None and eta != []:
        raise ValueError(
            "give the inner wall either as --r-inner [m] or as --eta = r_i/r_o [-], not both (they say the "
            "same thing)"
        )
    r_o = check_positive("r_outer", args.r_outer, "m")
    values = args.r_inner if isinstance(args.r_inner, list) else [args.r_inner]
    etas = []
    for r_i in values:
        r_i = check_finite("r_inner", r_i, "m")
        if not 0.0 < r_i < r_o:
            raise ValueError(f"r_inner must lie in (0, r_outer) = (0, {r_o:g}) [m], got {r_i!r}")
        etas.append(_eta_of(r_i, r_o))
    args.eta = etas if isinstance(args.r_inner, list) else etas[0]
    # the set-up echoes the inner radius as given (0.08, not 0.8 * 0.1 = 0.08000000000000002)
    args._r_inner_of_eta = dict(zip(etas, values, strict=True))


def physical_setup(args: argparse.Namespace, etas: Sequence[float] | None) -> PhysicalSetup | None:
    """The physical set-up of the options, or None for a dimensionless run.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options (after :func:`apply_si_geometry`).
    etas : sequence of float or None
        The radius ratios the run uses (one for a path command, the swept values for a sweep), or
        None when the channel has none (a centreline channel: SI options are then refused). The
        set-up returned has the first; a strip section is checked to fit the gap at every one.

    Raises
    ------
    ValueError
        An incomplete or contradictory set of SI options, one line naming the options.
    """
    if args.bench:
        bad = [] if etas is None else [e for e in etas if not math.isclose(e, PAPER_BENCH.eta)]
        if etas is None or bad:
            got = f"eta = {bad[0]:g}" if bad else "a channel without a radius ratio"
            raise ValueError(f"--bench needs the paper's eta = 0.8 (r_i/r_o = 8 cm / 10 cm), got {got}")
        return PAPER_BENCH
    if not _si_mode(args):
        return None
    if not _given(args, "r_outer"):
        given = ", ".join(_FLAG[k] for k in _FLAG if _given(args, k))
        raise ValueError(f"{given} need(s) --r-outer: the outer radius r_o [m] is the length scale")
    if etas is None:
        raise ValueError(
            "SI options need a channel with a radius ratio eta (circular or elliptic); a centreline "
            "channel's walls are given in its own length unit: run it dimensionless"
        )
    r_o = check_positive("r_outer", args.r_outer, "m")
    section = [k for k in _SECTION if _given(args, k)]
    if _given(args, "EI") and section:
        raise ValueError(
            "give the stiffness either as --EI [N m^2] or as --youngs-modulus, --width and --thickness, "
            f"not both (got --EI and {', '.join(_FLAG[k] for k in section)})"
        )
    if section and len(section) < 3:
        missing = ", ".join(_FLAG[k] for k in _SECTION if k not in section)
        raise ValueError(
            f"the strip section needs --youngs-modulus, --width and --thickness: missing {missing}"
        )
    if not _given(args, "EI") and not section:
        raise ValueError(
            "SI options need the stiffness: --EI [N m^2], or --youngs-modulus, --width, --thickness"
        )
    setups = []
    r_inner_of: dict[float, float] = getattr(args, "_r_inner_of_eta", {})
    for eta in etas:
        r_i = r_inner_of.get(eta, eta * r_o)
        if _given(args, "EI"):
            setups.append(PhysicalSetup(r_o=r_o, r_i=r_i, EI=check_positive("EI", args.EI, "N m^2")))
            continue
        E = check_positive("youngs_modulus", args.youngs_modulus, "Pa")
        b = check_positive("width", args.width, "m")
        h = check_positive("thickness", args.thickness, "m")
        if h > b:
            raise ValueError(
                f"thickness must be <= width = {b:g} [m] (the thickness lies in the plane of bending), "
                f"got {h!r}"
            )
        if h >= r_o - r_i:
            raise ValueError(
                f"thickness must be < r_o - r_i = {r_o - r_i:g} [m] (the strip must fit the gap at eta = "
                f"{eta:g}), got {h!r}"
            )
        setups.append(PhysicalSetup.from_rectangular_section(r_o=r_o, r_i=r_i, E=E, b=b, h=h))
    return setups[0]


def resolve_si_inputs(
    args: argparse.Namespace, setup: PhysicalSetup | None, *dests: str, defaults: bool = True
) -> None:
    """Set the dimensionless inputs from their unit-suffixed forms (``dests``, of :data:`SI_INPUTS`),
    and (``defaults``) the defaults of those given in neither form. A list (a sweep) is converted
    value by value.

    Raises
    ------
    ValueError
        Both forms of one input, or a suffixed form without a physical set-up.
    """
    for dest in dests:
        plain, unit, default = SI_INPUTS[dest]
        si = getattr(args, dest, None)
        flag = f"--{plain.replace('_', '-')}"
        if si is None:
            if defaults and getattr(args, plain, None) is None:
                setattr(args, plain, default)
            continue
        if getattr(args, plain, None) is not None:
            raise ValueError(f"give {flag} [dimensionless] or {flag}-{unit} [{unit}], not both")
        if setup is None:
            raise ValueError(
                f"{flag}-{unit} needs a physical set-up to convert it (--bench, or --r-outer with --EI "
                f"or the strip section); or give {flag} dimensionless"
            )
        convert = setup.length_from_mm if unit == "mm" else setup.force_from_newton
        if isinstance(si, list):
            setattr(args, plain, [float(convert(check_finite(dest, v, unit))) for v in si])
        else:
            setattr(args, plain, float(convert(check_finite(dest, si, unit))))


def si_text(report: dict) -> str:
    """One line of text for :func:`~elastica_nlp.model.units.si_report`'s fields (empty without a set-up)."""
    if not report:
        return ""
    ph = report["physical"]
    parts = []
    for k, v in report.items():
        if k == "physical" or v is None:
            continue
        name, unit = k.rsplit("_", 1)
        parts.append(f"{name} = {v:.4g} {unit.replace('Nmm', 'N mm')}")
    return (
        f"  in SI (r_o = {1e3 * ph['r_outer_m']:.4g} mm, r_i = {1e3 * ph['r_inner_m']:.4g} mm, "
        f"EI = {ph['EI_N_m2']:.4g} N m^2, force scale {ph['force_scale_N']:.4g} N): " + ", ".join(parts)
    )
