"""What a :func:`~elastica_nlp.paper.reproduce.reproduce` run is asked for (:class:`ReproduceSettings`)
and what it did (:class:`ReproduceRun`): below both the run and its report."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

from .._validate import check_count, check_finite
from ..model.inputs import Discretisation
from .parameter_study import Study
from .values import Row

__all__ = ["ReproduceSettings", "ReproduceRun", "MU_MAX_MIN"]

#: The smallest --mu-max: every Fig. 9 curve needs values above its threshold cot(psi/2), the
#: largest of which is cot(60 deg) at psi = 120 deg.
MU_MAX_MIN = 1.0 / math.tan(math.radians(60.0))


@dataclass(frozen=True)
class ReproduceSettings:
    """Resolution of a :func:`reproduce` run (none of it changes which transitions occur: they are
    located exactly; it sets how finely the curves are drawn and how tight the bisections are).

    Parameters
    ----------
    points : int
        Values of mu_B per curve of Figs 9-11, evenly from 0 to ``mu_max`` (>= 2).
    mu_max : float
        Largest mu_B [-] of Figs 9-11; above cot(60 deg) = 0.57735, the threshold of psi = 120 deg.
    dF : float
        Force increment [EI/r_o^2] of the cycles of Figs 5-6 (the paper's 0.1). The maximal
        insertions of Figs 9-11 and Section 6 keep :func:`~elastica_nlp.drivers.paths.max_insertion`'s own
        grid (steps of 0.1 growing by 25 % of |F_A|).
    steps_per_quarter : int
        Samples per quarter period of the Fig. 7 sinusoid (two periods, amplitude 0.3 r_o).
    threshold_tol : float
        Final bracket [r_o] of the bisection for the input amplitude below which the output never moves.
    threshold_steps_per_quarter : int
        Samples per quarter period of each one-cycle run of that bisection.
    onset_tol : float
        Final bracket [-] of the bisection for the threshold mu_B (● of Figs 9-11).
    line_delta : float
        Offset [-] of the two runs that confirm the ■ of Figs 9-11 (point contact at ■ - delta,
        line contact at ■ + delta).
    nodes, substeps : int, optional
        Discretisation of every equilibrium (default :class:`~elastica_nlp.model.inputs.Discretisation`).
    """

    points: int = 16
    mu_max: float = 1.5
    dF: float = 0.1
    steps_per_quarter: int = 12
    threshold_tol: float = 1e-3
    threshold_steps_per_quarter: int = 4
    onset_tol: float = 1e-7
    line_delta: float = 1e-3
    nodes: int | None = None
    substeps: int | None = None

    def __post_init__(self) -> None:
        check_count("points", self.points, 2)
        mu_max = check_finite("mu_max", self.mu_max)
        if not mu_max > MU_MAX_MIN:
            raise ValueError(
                f"mu_max must exceed cot(60 deg) = {MU_MAX_MIN:.5f} [-] (the threshold mu_B of the "
                f"psi = 120 deg curve of Fig. 9), got {mu_max!r}"
            )
        for name, unit in (
            ("dF", "EI/r_o^2"),
            ("threshold_tol", "r_o"),
            ("onset_tol", "-"),
            ("line_delta", "-"),
        ):
            v = check_finite(name, getattr(self, name), unit)
            if v <= 0:
                raise ValueError(f"{name} must be > 0 [{unit}], got {v!r}")
        check_count("steps_per_quarter", self.steps_per_quarter, 1)
        check_count("threshold_steps_per_quarter", self.threshold_steps_per_quarter, 1)
        self.discretisation()  # nodes, substeps checked by Discretisation

    @classmethod
    def quick(cls, **overrides: Any) -> ReproduceSettings:
        """A coarse run for tests and a first look: 4 mu_B values per curve, force steps of 0.5 in
        Figs 5-6, 8 samples per quarter period of Fig. 7, the threshold amplitude to 0.01 r_o. The
        checks are the same. (Fewer samples per quarter period are slower, not faster: every
        transition inside a longer step is located by more solves.)"""
        kw: dict[str, Any] = {"points": 4, "dF": 0.5, "steps_per_quarter": 8, "threshold_tol": 0.01}
        return cls(**{**kw, **overrides})

    def discretisation(self) -> Discretisation | None:
        """The :class:`Discretisation` of ``nodes``/``substeps``, None for the default."""
        kw = {k: v for k, v in (("nodes", self.nodes), ("substeps", self.substeps)) if v is not None}
        return Discretisation(**kw) if kw else None

    def to_dict(self) -> dict:
        return asdict(self)

    def command(self) -> str:
        """The ``elastica-nlp reproduce`` command line with these settings (``--out`` aside), or a
        note that they are not all command-line options."""
        quick = self.quick()
        for base, flag in ((ReproduceSettings(), ""), (quick, " --quick")):
            cli = {"points": "--points", "mu_max": "--mu-max", "nodes": "--nodes", "substeps": "--substeps"}
            rest = {k: v for k, v in self.to_dict().items() if k not in cli}
            if rest != {k: v for k, v in base.to_dict().items() if k not in cli}:
                continue
            extra = "".join(
                f" {o} {getattr(self, k):g}" for k, o in cli.items() if getattr(self, k) != getattr(base, k)
            )
            return f"elastica-nlp reproduce{flag}{extra}"
        return "elastica_nlp.paper.reproduce.reproduce(settings=...)"


@dataclass
class ReproduceRun:
    """What :func:`reproduce` did: table rows, files written (relative to the output folder, in the
    order written; ``report.json`` last), timings [s] (printed, never written),
    the settings, the number of worker processes and jobs, and the computed Figs 9-11 (``study``)."""

    rows: list[Row]
    files: list[str]
    settings: ReproduceSettings
    workers: int
    timings: dict[str, float] = field(default_factory=dict)
    parts: dict[str, dict] = field(default_factory=dict)
    jobs: int = 0
    study: Study | None = None

    @property
    def ok(self) -> bool:
        """True if no checked row disagrees with the paper."""
        return all(r.ok is not False for r in self.rows)

    @property
    def failed(self) -> list[Row]:
        return [r for r in self.rows if r.ok is False]
