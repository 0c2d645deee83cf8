"""Events as types: what kind of transition, where on the rod, and what it leads to.

A located transition of a path is an :class:`Event`; what happened is its :class:`EventKey`: an
:class:`EventKind` and where it happened, the contact region (0-based, along the rod from A), the
wall and the free span of a new contact. The patterns name their event functions with strings
(:meth:`~elastica_nlp.mechanics.patterns.Pattern.events`); :meth:`EventKey.parse` turns them into
keys at that one boundary, and :attr:`EventKey.name` gives the string back for files (checkpoints,
JSON and CSV outputs keep today's strings):

========================  ==========================================================
``separation``            region 0 (``separation@k``: region k >= 1), and likewise
                          ``point_to_line``, ``line_to_point``, ``release_C``, ``release_D``,
                          ``release_inside``, ``slide_fwd``, ``slide_bwd``, ``slide_to_roll``
``contact_outer``         a new contact on the outer (left) wall in free span 0
                          (``contact_outer@span2``: in span 2, between regions 1 and 2);
                          ``contact_inner`` on the inner (right) wall
``clamp_out``             clamp B starts to slip out (pushed), ``clamp_in`` in (pulled),
                          ``clamp_stick``: it sticks again
``max_force``             force control: B slips, the force cannot rise further (Delta_l_max)
``fold``                  a limit point of the force-controlled path, ``fold_landing`` where
                          force control resumes after it
========================  ==========================================================

What an event leads to is asked of the key (the friction mode it switches to, the mode that
cannot follow it) or of the pattern it happens on (:meth:`Pattern.after`), never decided on the
text of its name.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING

from ..mechanics.patterns import ClampMode, WallMode
from ..model.inputs import Wall

if TYPE_CHECKING:  # pragma: no cover
    from ..mechanics.equilibrium import StepResult

__all__ = [
    "EventKind",
    "EventKey",
    "Event",
    "CLAMP_OUT",
    "CLAMP_IN",
    "CLAMP_STICK",
    "MAX_FORCE",
    "FOLD",
    "FOLD_LANDING",
]


class EventKind(Enum):
    """What kind of transition an event is (see the module docstring for the names)."""

    # -- a contact region's (its pattern's event functions and slip rate) --
    #: the point contact's wall force R_C reaches zero: the rod leaves the wall
    SEPARATION = "separation"
    #: the rod's curvature reaches the wall's at a point contact: it opens into a line
    POINT_TO_LINE = "point_to_line"
    #: a line contact's extent shrinks to zero: it becomes a point
    LINE_TO_POINT = "line_to_point"
    #: an end force of a line contact (at C, at D) or its distributed force inside reaches zero
    RELEASE_C = "release_C"
    RELEASE_D = "release_D"
    RELEASE_INSIDE = "release_inside"
    #: a rolling contact reaches the friction cone: it slides forwards or backwards
    SLIDE_FWD = "slide_fwd"
    SLIDE_BWD = "slide_bwd"
    #: a sliding contact's slip rate vanishes: it rolls again
    SLIDE_TO_ROLL = "slide_to_roll"
    # -- a free span's --
    #: the gap to a wall along a free span reaches zero: a new point contact
    CONTACT = "contact"
    # -- clamp B's --
    CLAMP_OUT = "clamp_out"
    CLAMP_IN = "clamp_in"
    CLAMP_STICK = "clamp_stick"
    # -- the path's --
    MAX_FORCE = "max_force"
    FOLD = "fold"
    FOLD_LANDING = "fold_landing"

    @property
    def of_region(self) -> bool:
        """True for a contact region's events (they carry the region index)."""
        return self in _REGION_KINDS

    @property
    def wall_mode(self) -> WallMode | None:
        """The friction mode the region switches to (None: the event changes no wall mode)."""
        return _WALL_MODE.get(self)

    @property
    def clamp_mode(self) -> ClampMode | None:
        """The mode clamp B switches to (None: the event changes no clamp mode)."""
        return _CLAMP_MODE.get(self)

    @property
    def slips_clamp(self) -> bool:
        """True where clamp B starts to slip (``clamp_out``, ``clamp_in``)."""
        return self in (EventKind.CLAMP_OUT, EventKind.CLAMP_IN)

    @property
    def not_followed_by(self) -> WallMode | ClampMode | None:
        """The mode a slip event never hands over to: the slip the other way (a slip is settled
        to rolling or stuck first, and only from there may it reverse)."""
        return _NOT_AFTER.get(self)


_REGION_KINDS = frozenset(
    {
        EventKind.SEPARATION,
        EventKind.POINT_TO_LINE,
        EventKind.LINE_TO_POINT,
        EventKind.RELEASE_C,
        EventKind.RELEASE_D,
        EventKind.RELEASE_INSIDE,
        EventKind.SLIDE_FWD,
        EventKind.SLIDE_BWD,
        EventKind.SLIDE_TO_ROLL,
    }
)
_WALL_MODE = {
    EventKind.SLIDE_FWD: WallMode.SLIDE_FWD,
    EventKind.SLIDE_BWD: WallMode.SLIDE_BWD,
    EventKind.SLIDE_TO_ROLL: WallMode.ROLL,
}
_CLAMP_MODE = {
    EventKind.CLAMP_OUT: ClampMode.SLIP_OUT,
    EventKind.CLAMP_IN: ClampMode.SLIP_IN,
    EventKind.CLAMP_STICK: ClampMode.STICK,
}
_NOT_AFTER = {
    EventKind.SLIDE_FWD: WallMode.SLIDE_BWD,
    EventKind.SLIDE_BWD: WallMode.SLIDE_FWD,
    EventKind.CLAMP_OUT: ClampMode.SLIP_IN,
    EventKind.CLAMP_IN: ClampMode.SLIP_OUT,
}
_NAME = re.compile(r"(?P<base>[A-Za-z_]+?)(?:@(?P<span>span)?(?P<index>[0-9]+))?")
_KINDS = {k.value: k for k in EventKind}


@dataclass(frozen=True)
class EventKey:
    """What happened at an event, and where: its kind, the contact region (0-based along the rod
    from A; None for the events of clamp B and of the path), and for a new contact the wall and the
    free span it appears in (0-based: span J lies between regions J-1 and J).

    Compared and hashed as values; ``str(key)`` is its :attr:`name`, the form kept in files.
    """

    kind: EventKind
    region: int | None = None
    wall: Wall | None = None
    span: int | None = None

    def __post_init__(self) -> None:
        k = self.kind
        if not isinstance(k, EventKind):
            raise TypeError(f"kind must be an EventKind, got {k!r}")
        if k.of_region != (self.region is not None):
            need = "a region index (0-based)" if k.of_region else "no region"
            raise ValueError(f"a {k.value!r} event takes {need}, got region={self.region!r}")
        if (k is EventKind.CONTACT) != (self.wall is not None and self.span is not None):
            need = "a wall and a span" if k is EventKind.CONTACT else "no wall and no span"
            raise ValueError(f"a {k.value!r} event takes {need}, got wall={self.wall!r}, span={self.span!r}")
        for what, v in (("region", self.region), ("span", self.span)):
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
                raise ValueError(f"{what} must be an integer >= 0 (0-based), got {v!r}")
        if self.wall is not None:
            object.__setattr__(self, "wall", Wall(self.wall))

    @classmethod
    def contact(cls, wall: Wall | str, span: int = 0) -> EventKey:
        """A new contact on ``wall`` in free span ``span``."""
        return cls(EventKind.CONTACT, wall=Wall(wall), span=span)

    @classmethod
    def parse(cls, name: str) -> EventKey:
        """The key of an event's string name (the module docstring's table); ValueError naming the
        name if it is none."""
        if not isinstance(name, str):
            raise TypeError(f"an event name must be a str, got {type(name).__name__}")
        return _parse(name)

    @property
    def name(self) -> str:
        """The string form, as in files: today's names for region 0 and span 0, ``NAME@k`` for
        region k >= 1, ``contact_WALL@spanJ`` for a new contact in span J >= 1."""
        k = self.kind
        if k is EventKind.CONTACT:
            base = f"contact_{self.wall.value}"  # type: ignore[union-attr]
            return base if self.span == 0 else f"{base}@span{self.span}"
        if self.region:
            return f"{k.value}@{self.region}"
        return k.value

    def __str__(self) -> str:
        return self.name

    def output(self, name: str) -> str:
        """The name of the region's output ``name`` (``R_C``, ``S``, ...): as it is for region 0,
        with the suffix ``_{k+1}`` for region k >= 1 (``R_C_2``)."""
        return name if not self.region else f"{name}_{self.region + 1}"


@functools.lru_cache(maxsize=256)
def _parse(name: str) -> EventKey:
    key = None
    m = _NAME.fullmatch(name)
    if m is not None:
        base, index = m["base"], None if m["index"] is None else int(m["index"])
        kind = _KINDS.get(base)
        try:
            if kind is None and base.startswith("contact_") and (index is None or m["span"]):
                key = EventKey.contact(Wall(base.removeprefix("contact_")), index or 0)
            elif kind is not None and kind.of_region and not m["span"]:
                key = EventKey(kind, region=index or 0)
            elif kind is not None and index is None:
                key = EventKey(kind)
        except ValueError:
            key = None
    # one name per event: 'separation@0' or 'contact_outer@span0' are spelled without the suffix
    if key is None or key.name != name:
        raise ValueError(
            f"unknown event name {name!r}: expected one of {', '.join(sorted(_KINDS))} (a region's "
            "with '@k' for region k >= 1), or contact_outer / contact_inner (with '@spanJ' for free "
            "span J >= 1)"
        )
    return key


CLAMP_OUT = EventKey(EventKind.CLAMP_OUT)
CLAMP_IN = EventKey(EventKind.CLAMP_IN)
CLAMP_STICK = EventKey(EventKind.CLAMP_STICK)
MAX_FORCE = EventKey(EventKind.MAX_FORCE)
FOLD = EventKey(EventKind.FOLD)
FOLD_LANDING = EventKey(EventKind.FOLD_LANDING)


@dataclass(frozen=True)
class Event:
    """A located transition: ``key`` at input value ``input``, from one label to another, with the
    equilibrium ``result`` after it (for ``max_force`` and ``fold``: the equilibrium at it)."""

    key: EventKey
    input: float
    before: str
    after: str
    result: StepResult = field(repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.key, EventKey):
            raise TypeError(f"key must be an EventKey (EventKey.parse(name)), got {self.key!r}")

    @property
    def kind(self) -> str:
        """The event's name as files write it (:attr:`EventKey.name`), e.g. ``'contact_outer'``."""
        return self.key.name

    def to_dict(self) -> dict:
        v = self.result.values
        return {
            "kind": self.kind,
            "input": self.input,
            "before": self.before,
            "after": self.after,
            "F_A": v["F_A"],
            "dl": v["dl"],
            "dl_A": v["dl_A"],
            "dl_B": v["dl_B"],
        }
