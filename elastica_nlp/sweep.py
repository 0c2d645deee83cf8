"""Parameter sweeps (Liu & Chen 2012, Section 6, Figs 9-11), serial or in parallel processes.

Each case is computed from scratch by :func:`~elastica_nlp.paths.max_insertion`, so a sweep gives
the same numbers bit for bit whatever the number of workers and the order of completion.
Results are saved as they arrive (atomically), so an interrupted sweep keeps what it had, and
``resume=True`` computes only the cases not yet on disk.
"""

from __future__ import annotations

import inspect
import json
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from ._validate import check_bool, check_callable, check_count, check_file_path, check_instance, describe
from ._version import __version__
from .checkpoint import check_libraries, identity, libraries
from .inputs import CircularChannel, Friction
from .io import write_json
from .paths import max_insertion
from .stepper import StepperError

__all__ = ["sweep_max_insertion", "grid_cases", "sweep_info", "SWEEP_FORMAT"]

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
        threshold_mu_clamp=ch.clamp_threshold,
    )
    return row


SWEEP_FORMAT = "elastica_nlp.sweep/1"


def _settings() -> dict:
    """What, beyond the cases, fixes a sweep's numbers: the driver and its defaults, the version."""
    sig = inspect.signature(max_insertion)
    fixed = ("channel", "friction", "direction", "progress", "checkpoint", "resume")
    defaults = {k: identity(p.default) for k, p in sig.parameters.items() if k not in fixed}
    return {"driver": "max_insertion", "defaults": defaults}


def _case_key(c: dict) -> str:
    return json.dumps([identity(c[k]) for k in CASE_KEYS])


def sweep_info(out: str | os.PathLike) -> dict | None:
    """``{"cases": n, "rows": k, "complete": bool}`` of the sweep file ``out``, or None if there is no
    readable sweep file there (e.g. to refuse replacing an unfinished sweep without resume)."""
    try:
        data = json.loads(Path(out).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(data, dict) or not isinstance(data.get("rows"), list):
        return None
    n, k = data.get("cases"), len(data["rows"])
    return {"cases": n, "rows": k, "complete": bool(data.get("complete", k == n))}


def _rows_on_disk(out: Path) -> dict[str, dict]:
    """Rows of an earlier run of this sweep in ``out``, by case; checked to belong to it."""
    where = f"sweep file {str(out)!r}"
    try:
        data = json.loads(out.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{where} cannot be read to resume: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != SWEEP_FORMAT:
        fmt = data.get("format") if isinstance(data, dict) else None
        raise ValueError(f"{where} has format {fmt!r}, expected {SWEEP_FORMAT!r}: it cannot be resumed")
    if data.get("package_version") != __version__:
        raise ValueError(
            f"{where} was written by elastica_nlp {data.get('package_version')!r}, this is {__version__!r}: "
            "its rows could differ from this version's; start the sweep afresh"
        )
    check_libraries(where, data.get("libraries"))
    if data.get("settings") != json.loads(json.dumps(_settings())):
        raise ValueError(f"{where} was computed with other settings ({data.get('settings')!r:.200})")
    rows = data.get("rows")
    if not isinstance(rows, list) or not all(
        isinstance(r, dict) and all(k in r for k in (*CASE_KEYS, "status")) for r in rows
    ):
        raise ValueError(f"{where} is damaged: 'rows' must be a list of rows with {', '.join(CASE_KEYS)}")
    return {_case_key(r): r for r in rows}


def sweep_max_insertion(
    cases: Sequence[dict],
    *,
    workers: int = 1,
    out: str | os.PathLike | None = None,
    progress: Callable[[str], None] | None = None,
    resume: bool = False,
) -> list[dict]:
    """Delta_l_max for every case (keys psi_deg, eta, mu_wall, mu_clamp, direction).

    Parameters
    ----------
    cases : list of dict
        The cases, e.g. from :func:`grid_cases`.
    workers : int
        Processes to use (1: serial, in this process).
    out : path, optional
        JSON file rewritten atomically after every finished case (partial results survive);
        format ``elastica_nlp.sweep/1``: ``{"format", "package_version", "libraries", "settings",
        "cases", "complete", "rows"}``, the rows in the order of ``cases``.
    progress : callable, optional
        Called with one line of text per finished case.
    resume : bool
        Keep the rows already in ``out`` (from a stopped run of the same sweep, same package and
        library versions and settings) and compute only the missing cases. The rows returned and saved
        are those of an uninterrupted run, bit for bit (each case is computed from scratch,
        whatever ran before it).

    Returns
    -------
    list of dict
        One row per case, in the order of ``cases``: the case's keys, ``status`` ("ok" or
        "error"), ``kind``, ``message``, ``dl_max``, ``F_max``, ``contact`` and, for "ok",
        ``threshold_mu_clamp`` = cot(psi/2).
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
        if c["direction"] not in ("push", "pull"):
            raise ValueError(f"cases[{i}]: direction must be 'push' or 'pull', got {c['direction']!r}")
    workers = check_count("workers", workers, 1)
    check_callable("progress", progress)
    resume = check_bool("resume", resume)
    if out is not None:
        out = Path(check_file_path("out", out))
    elif resume:
        raise ValueError("resume=True needs out=FILE, the sweep file of the run to continue")
    rows: list[dict | None] = [None] * len(cases)
    if resume and out is not None and out.exists():
        on_disk = _rows_on_disk(out)
        rows = [on_disk.get(_case_key(c)) for c in cases]
        if progress:
            progress(f"resuming {out}: {sum(r is not None for r in rows)} of {len(cases)} cases on disk")
    settings = _settings()

    def save() -> None:
        if out is not None:
            done_rows = [r for r in rows if r is not None]
            write_json(
                out,
                {
                    "format": SWEEP_FORMAT,
                    "package_version": __version__,
                    "libraries": libraries(),
                    "settings": settings,
                    "cases": len(cases),
                    "complete": len(done_rows) == len(cases),
                    "rows": done_rows,
                },
            )

    def done(i: int, row: dict) -> None:
        rows[i] = row
        save()
        if progress:
            n = sum(r is not None for r in rows)
            progress(
                f"[{n}/{len(cases)}] {row['direction']} psi={row['psi_deg']:g} eta={row['eta']:g} "
                f"mu_l={row['mu_wall']:g} mu_B={row['mu_clamp']:g}: dl_max={row['dl_max']}"
            )

    todo = [i for i, r in enumerate(rows) if r is None]
    save()  # a resumed file keeps only the rows of these cases, in their order
    if workers == 1:
        for i in todo:
            done(i, _run_case(cases[i]))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for i, row in zip(todo, pool.map(_run_case, [cases[i] for i in todo]), strict=True):
                done(i, row)
    return [r for r in rows if r is not None]
