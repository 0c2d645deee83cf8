"""``elastica-nlp calibrate DATA.csv``: fit mu_l and mu_B (and EI) to a measured history.

The command reads the history (:mod:`elastica_nlp.studies.measurements`: columns ``dl_A`` with ``dl_B`` and/or
``F_A`` dimensionless, or ``dl_A_m``, ``dl_B_m``, ``F_A_N`` in SI), fits by least squares with the
path sensitivities as the Jacobian (:func:`elastica_nlp.studies.calibrate.calibrate`), prints the estimates
with their confidence intervals, and with ``--out DIR`` writes ``calibration.json`` (summary),
``calibration.csv`` (measured, fitted and residual at every sample) and ``calibration.png``
(measured against fitted). A parameter the data do not determine is reported on stderr as
``elastica-nlp: warning: ...`` and marked ``identifiable: false``.

SI data need the physical scales: ``--r-outer`` and ``--r-inner`` [m] and the bending stiffness,
``--EI`` [N m^2] or ``--youngs-modulus`` [Pa] with the strip's ``--width`` and ``--thickness`` [m];
eta is then r_i/r_o. Exit status: 0 fitted (also with warnings), 1 the model cannot follow the history,
2 bad input (a bad CSV names the file, line and column).

Registered in :func:`elastica_nlp.cli.app.build_parser` by :func:`add_parser`.
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from pathlib import Path as FsPath

from ..channels import Channel, CircularChannel, load_channel
from ..model.inputs import Friction
from ..model.units import PhysicalSetup
from ..runtime.progress import progress_bar
from ..studies.calibrate import FIT_PARAMETERS, CalibrationError, NonIdentifiableWarning, calibrate
from ..studies.measurements import Measurements, read_measurements

__all__ = ["add_parser"]

PROG = "elastica-nlp"


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``calibrate`` command to the subparsers of ``elastica-nlp``."""
    from .common import _add_numerics, _out_dir

    p = subparsers.add_parser(
        "calibrate",
        help="fit mu_wall and mu_clamp (and EI) to a measured Delta_l_A / Delta_l_B / F_A history",
        description="Least-squares fit of the friction coefficients to a measured history (CSV: dl_A with "
        "dl_B and/or F_A, dimensionless; or dl_A_m, dl_B_m, F_A_N in SI with --r-outer, --r-inner and --EI "
        "or --youngs-modulus/--width/--thickness), with confidence intervals and a warning for each "
        "parameter the data do not determine.",
    )
    p.add_argument("data", type=FsPath, metavar="DATA.csv", help="the measured history")
    g = p.add_argument_group("channel")
    g.add_argument(
        "--channel", type=FsPath, default=None, metavar="FILE.toml", help="channel from a TOML file"
    )
    g.add_argument(
        "--psi-deg", type=float, default=None, help="span angle psi [deg] of the circle (default 150)"
    )
    g.add_argument(
        "--eta",
        type=float,
        default=None,
        help="r_i/r_o [-] (default 0.8; SI data: taken from --r-inner/--r-outer)",
    )
    g = p.add_argument_group("physical scales (SI data)")
    g.add_argument("--r-outer", type=float, default=None, help="outer channel radius r_o [m]")
    g.add_argument("--r-inner", type=float, default=None, help="inner channel radius r_i [m]")
    g.add_argument(
        "--EI", type=float, default=None, help="bending stiffness EI [N m^2] (the start when fitted)"
    )
    g.add_argument(
        "--youngs-modulus",
        type=float,
        default=None,
        help="Young's modulus E [Pa] (with --width, --thickness)",
    )
    g.add_argument("--width", type=float, default=None, help="strip width b [m], out of the bending plane")
    g.add_argument(
        "--thickness", type=float, default=None, help="strip thickness h [m], in the bending plane"
    )
    g = p.add_argument_group("fit")
    g.add_argument(
        "--mu-wall", type=float, default=0.5, help="start (or fixed value) of mu_wall [-] (default 0.5)"
    )
    g.add_argument(
        "--mu-clamp", type=float, default=1.0, help="start (or fixed value) of mu_clamp [-] (default 1.0)"
    )
    g.add_argument(
        "--fit",
        type=_fit_list,
        default=("mu_wall", "mu_clamp"),
        metavar="NAMES",
        help=f"comma-separated parameters to fit, among {', '.join(FIT_PARAMETERS)} "
        "(default mu_wall,mu_clamp; EI needs SI forces)",
    )
    g.add_argument(
        "--sigma-dl-B", type=float, default=None, help="known noise std of Delta_l_B, in the data's unit"
    )
    g.add_argument("--sigma-F", type=float, default=None, help="known noise std of F_A, in the data's unit")
    g.add_argument(
        "--level", type=float, default=0.95, help="confidence level of the intervals (default 0.95)"
    )
    g.add_argument(
        "--max-nfev", type=int, default=30, help="most model evaluations per least-squares pass (default 30)"
    )
    p.add_argument("--json", action="store_true", help="print the JSON summary instead of text")
    p.add_argument(
        "--out",
        type=_out_dir,
        default=None,
        metavar="DIR",
        help="write calibration.json, calibration.csv and calibration.png here",
    )
    _add_numerics(p, "model evaluation")
    p.set_defaults(func=_cmd_calibrate)
    return p


def _fit_list(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in FIT_PARAMETERS]
    if not names or bad:
        raise argparse.ArgumentTypeError(f"expected names among {', '.join(FIT_PARAMETERS)}, got {text!r}")
    return names


def _setup(args) -> PhysicalSetup | None:
    """The physical scales from the SI options (None if none is given)."""
    given = {
        k: getattr(args, k) for k in ("r_outer", "r_inner", "EI", "youngs_modulus", "width", "thickness")
    }
    if all(v is None for v in given.values()):
        return None
    if args.r_outer is None or args.r_inner is None:
        raise ValueError("SI scales need both --r-outer and --r-inner [m]")
    strip = (args.youngs_modulus, args.width, args.thickness)
    if args.EI is not None:
        if any(v is not None for v in strip):
            raise ValueError(
                "give the bending stiffness as --EI or as --youngs-modulus/--width/--thickness, not both"
            )
        return PhysicalSetup(r_o=args.r_outer, r_i=args.r_inner, EI=args.EI)
    if any(v is None for v in strip):
        raise ValueError(
            "SI scales need the bending stiffness: --EI [N m^2], or --youngs-modulus [Pa] with --width and "
            "--thickness [m]"
        )
    return PhysicalSetup.from_rectangular_section(
        r_o=args.r_outer, r_i=args.r_inner, E=args.youngs_modulus, b=args.width, h=args.thickness
    )


def _channel(args, setup: PhysicalSetup | None) -> Channel:
    if args.channel is not None:
        if args.psi_deg is not None or args.eta is not None:
            raise ValueError(
                "give the channel either as a file (--channel) or as the circle (--psi-deg, --eta)"
            )
        return load_channel(args.channel)
    psi = 150.0 if args.psi_deg is None else args.psi_deg
    if setup is not None:
        if args.eta is not None and not math.isclose(args.eta, setup.eta, rel_tol=1e-9):
            raise ValueError(
                f"eta = {args.eta:g} differs from r_i/r_o = {setup.eta:g} of --r-inner/--r-outer; give one "
                "of them"
            )
        return CircularChannel.from_degrees(psi, setup.eta)
    return CircularChannel.from_degrees(psi, 0.8 if args.eta is None else args.eta)


def _fmt(v, digits: int = 6) -> str:
    return "-" if v is None else f"{v:.{digits}g}"


def _cmd_calibrate(args, mode: str) -> int:
    from .common import _disc, _out_folder

    meas: Measurements = read_measurements(args.data)
    setup = _setup(args)
    if meas.units == "SI" and setup is None:
        raise ValueError(
            f"{meas.source} is in SI units: give --r-outer, --r-inner [m] and --EI [N m^2] (or "
            "--youngs-modulus, --width, --thickness)"
        )
    if meas.units == "dimensionless" and setup is not None:
        raise ValueError(
            f"{meas.source} is dimensionless (dl_A, dl_B, F_A): the SI options do not apply to it"
        )
    channel = _channel(args, setup)
    disc = _disc(args)
    if disc is not None:
        channel.check_discretisation(disc.nodes)
    sigma = {}
    if args.sigma_dl_B is not None:
        sigma["dl_B"] = args.sigma_dl_B
    if args.sigma_F is not None:
        sigma["F_A"] = args.sigma_F
    # one writer per --out: a second calibration into the folder is refused before anything is written
    with _out_folder(args.out):
        return _calibrate(args, mode, meas, setup, channel, disc, sigma)


def _calibrate(args, mode: str, meas: Measurements, setup, channel: Channel, disc, sigma: dict) -> int:
    """The fit, its report and (with --out) its files, once the inputs are checked and --out is held."""
    from .common import _print_json

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NonIdentifiableWarning)
        try:
            # a unit of the bar is a model evaluation: the whole history solved once
            with progress_bar("calibrate", unit="history", mode=mode, count_calls=True) as progress:
                cal = calibrate(
                    meas,
                    channel,
                    setup=setup,
                    initial=Friction(mu_wall=args.mu_wall, mu_clamp=args.mu_clamp),
                    fit=args.fit,
                    sigma=sigma or None,
                    level=args.level,
                    max_nfev=args.max_nfev,
                    discretisation=disc,
                    progress=progress,
                )
        except CalibrationError as exc:
            print(f"{PROG}: error: {' '.join(str(exc).split())}", file=sys.stderr)
            return 1
    for w in caught:
        if issubclass(w.category, NonIdentifiableWarning):
            print(f"{PROG}: warning: {w.message}", file=sys.stderr)
    d = cal.to_dict()
    if args.out is not None:
        d["files"] = cal.write(args.out)
    if args.json:
        _print_json(d)
        return 0
    print(
        f"calibration: {channel.label}; {meas.source}, {meas.n} samples ({meas.units}: "
        + ", ".join(meas.column(q) for q in meas.outputs)
        + ")"
    )
    pct = f"{100 * cal.level:g} % CI"
    print(f"  {'parameter':<10} {'estimate':>12} {'std error':>12}  {pct:<28} identifiable")
    for name in cal.parameters:
        ci = cal.ci[name]
        ci_text = "-" if ci is None else f"[{ci[0]:.6g}, {ci[1]:.6g}]"
        print(
            f"  {name:<10} {cal.estimate[name]:>12.6g} {_fmt(cal.std_error[name]):>12}  {ci_text:<28} "
            f"{'yes' if cal.identifiable[name] else 'NO'}"
        )
    rms = d["rms_residual"]
    how = "estimated from the residuals" if cal.sigma_estimated else "given"
    print(
        "  residual RMS: "
        + ", ".join(f"{meas.column(q)} {rms[q]:.4g} {meas.unit(q)}" for q in meas.outputs)
        + f"; noise sigma {how}: "
        + ", ".join(f"{cal.sigma[q]:.4g} {meas.unit(q)}" for q in meas.outputs)
    )
    print(f"  {cal.histories_solved} histories solved; {cal.message}")
    for f in d.get("files", []):  # relative to the folder in the summary
        print(f"  wrote {args.out / f}")
    return 0
