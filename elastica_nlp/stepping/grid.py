"""The grid ladder: the discretisations a stepper refines to where the verification asks for it.

The nodes are doubled up to four times the requested ones, then the RK4 substeps per interval up to
four times the requested ones (the boundary layers of width |F_A|^(-1/2) under large tension need a
finer integrator, not more unknowns), then the nodes again up to
:data:`~elastica_nlp.model.inputs.MAX_NODES` (128 x 16 reaches |F_A| ~ 1.2e4, 512 x 16 about 1e5).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..model.inputs import MAX_NODES, MAX_SUBSTEPS, Discretisation

__all__ = ["GridLadder"]


@dataclass(frozen=True)
class GridLadder:
    """The refinement from a requested grid (see the module docstring).

    Attributes
    ----------
    requested : Discretisation
        The grid asked for.
    nodes_before_substeps : int
        The nodes are doubled up to this many before the substeps are refined.
    max_substeps : int
        Then the substeps up to this many,
    max_nodes : int
        then the nodes up to this many.
    """

    requested: Discretisation
    nodes_before_substeps: int
    max_substeps: int
    max_nodes: int

    @classmethod
    def from_requested(cls, disc: Discretisation) -> GridLadder:
        return cls(
            disc,
            nodes_before_substeps=min(4 * disc.nodes, MAX_NODES),
            max_substeps=min(4 * disc.substeps, MAX_SUBSTEPS),
            max_nodes=max(disc.nodes, MAX_NODES),
        )

    def finer_than(self, disc: Discretisation) -> Discretisation | None:
        """The next finer grid after ``disc``, or None at the finest."""
        if disc.nodes < self.nodes_before_substeps:
            return Discretisation(nodes=2 * disc.nodes, substeps=disc.substeps)
        if disc.substeps < self.max_substeps:
            return Discretisation(nodes=disc.nodes, substeps=2 * disc.substeps)
        if disc.nodes < self.max_nodes:
            return Discretisation(nodes=min(2 * disc.nodes, self.max_nodes), substeps=disc.substeps)
        return None

    def from_grid(self, disc: Discretisation) -> list[Discretisation]:
        """The grids from ``disc`` on, in the order of refinement."""
        out = [disc]
        while (nxt := self.finer_than(out[-1])) is not None:
            out.append(nxt)
        return out

    def is_finest(self, disc: Discretisation) -> bool:
        return disc.nodes >= self.max_nodes and disc.substeps >= self.max_substeps

    def reaching(self, nodes: int) -> GridLadder:
        """The ladder with its finest nodes raised to at least ``nodes``."""
        return replace(self, max_nodes=max(self.max_nodes, nodes))

    def check_reaches(self, disc: Discretisation) -> None:
        """ValueError unless ``disc`` is the requested grid or one its refinement reaches."""

        def reached(k: int, k0: int, kmax: int) -> bool:
            return k0 <= k <= kmax and k % k0 == 0 and ((k // k0) & (k // k0 - 1)) == 0

        n0, s0 = self.requested.nodes, self.requested.substeps
        n1 = self.nodes_before_substeps
        ok = reached(disc.nodes, n0, self.max_nodes) and reached(disc.substeps, s0, self.max_substeps)
        if ok and disc.substeps != s0:
            ok = disc.nodes >= n1  # the substeps are refined only from n1 intervals on,
        if ok and disc.nodes > n1:
            ok = disc.substeps == self.max_substeps  # and the nodes beyond n1 only at the finest substeps
        if not ok:
            raise ValueError(
                f"state was computed on a {disc.nodes} x {disc.substeps} grid, which this stepper "
                f"({n0} x {s0}, refined up to {n1} nodes, then {self.max_substeps} substeps, then "
                f"{self.max_nodes} nodes) does not reach: use the discretisation of the run that saved it"
            )
