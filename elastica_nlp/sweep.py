"""Parameter sweeps (Liu & Chen 2012, Section 6, Figs 9-11), serial or in parallel processes.

Each case is computed from scratch by :func:`~elastica_nlp.paths.max_insertion`, so a sweep gives
the same numbers bit for bit whatever the number of workers and the order of completion.
Results are saved as they arrive (atomically), so an interrupted sweep keeps what it had.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor

from ._validate import check_callable, check_count, check_instance, describe
from .inputs import CircularChannel, Friction
from .io import write_json
from .paths import max_insertion
from .stepper import StepperError

__all__ = ["sweep_max_insertion", "grid_cases"]

CASE_KEYS = ("psi_deg", "eta", "mu_wall", "mu_clamp", "direction")


def grid_cases(
    *,
    psi_deg: Iterable[float] = (150.0,),
    eta: Iterable[float] = (0.8,),
    mu_wall: Iterable[float] = (0.5,),
    mu_clamp: Iterable[float] = (1.0,),
    direction: Iterable[str] = ("push",),
) -> list[dict]:
    """The Cartesian product of the given parameter values as a list of cases."""
    for name, values in (
        ("psi_deg", psi_deg), ("eta", eta), ("mu_wall", mu_wall), ("mu_clamp", mu_clamp),
        ("direction", direction),
    ):  # fmt: skip
        if isinstance(values, (str, bytes, dict)) or not isinstance(values, Iterable):
            raise TypeError(f"{name} must be an iterable of values, e.g. (150.0,), got {describe(values)}")
    return [
        {"psi_deg": p, "eta": e, "mu_wall": ml, "mu_clamp": mb, "direction": d}
        for p in psi_deg
        for e in eta
        for ml in mu_wall
        for mb in mu_clamp
        for d in direction
    ]


def _run_case(case: dict) -> dict:
    """One case; errors become a row with status 'error' (input errors are raised before)."""
    row = {k: case[k] for k in CASE_KEYS}
    ch = CircularChannel.from_degrees(case["psi_deg"], case["eta"])
    fr = Friction(case["mu_wall"], case["mu_clamp"])
    try:
        m = max_insertion(ch, fr, direction=case["direction"])
    except StepperError as exc:
        row.update(status="error", kind=exc.kind, message=str(exc), dl_max=None, F_max=None, contact=None)
        return row
    row.update(
        status="ok",
        kind="",
        message="",
        dl_max=m.dl_max,
        F_max=m.F_max,
        contact=m.contact_at_protrusion,
        threshold_mu_clamp=1.0 / math.tan(ch.psi / 2),
    )
    return row


def sweep_max_insertion(
    cases: Sequence[dict],
    *,
    workers: int = 1,
    out: str | os.PathLike | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[dict]:
    """Delta_l_max for every case (keys psi_deg, eta, mu_wall, mu_clamp, direction).

    Parameters
    ----------
    workers : int
        Processes to use (1: serial, in this process).
    out : path, optional
        JSON file rewritten atomically after every finished case (partial results survive).
    """
    if isinstance(cases, (str, bytes, dict)) or not isinstance(cases, Sequence):
        raise TypeError(f"cases must be a list of dicts (e.g. from grid_cases), got {describe(cases)}")
    for i, c in enumerate(cases):
        check_instance(f"cases[{i}]", c, dict, f"keys {', '.join(CASE_KEYS)}")
        missing = [k for k in CASE_KEYS if k not in c]
        if missing:
            raise ValueError(f"sweep case {c!r} lacks {', '.join(missing)}")
        CircularChannel.from_degrees(c["psi_deg"], c["eta"])  # validate before any work
        Friction(c["mu_wall"], c["mu_clamp"])
    workers = check_count("workers", workers, 1)
    check_callable("progress", progress)
    rows: list[dict | None] = [None] * len(cases)

    def done(i: int, row: dict) -> None:
        rows[i] = row
        if out is not None:
            write_json(out, {"cases": len(cases), "rows": [r for r in rows if r is not None]})
        if progress:
            n = sum(r is not None for r in rows)
            progress(
                f"[{n}/{len(cases)}] {row['direction']} psi={row['psi_deg']:g} eta={row['eta']:g} "
                f"mu_l={row['mu_wall']:g} mu_B={row['mu_clamp']:g}: dl_max={row['dl_max']}"
            )

    if workers == 1:
        for i, c in enumerate(cases):
            done(i, _run_case(c))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for i, row in enumerate(pool.map(_run_case, cases)):
                done(i, row)
    return [r for r in rows if r is not None]
