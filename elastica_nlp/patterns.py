"""Contact patterns and friction modes (Liu & Chen 2012, Section 3)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from ._validate import check_enum
from .inputs import Wall

__all__ = ["Contact", "Pattern", "WallMode", "ClampMode", "Control"]


class Contact(str, Enum):
    """Geometric contact pattern."""

    NONE = "none"
    POINT = "point"
    LINE = "line"


class WallMode(str, Enum):
    """Friction state of a wall contact: rolling, or sliding forwards/backwards (Fig. 2)."""

    ROLL = "roll"
    SLIDE_FWD = "slide+"
    SLIDE_BWD = "slide-"

    @property
    def sign(self) -> int:
        return {WallMode.ROLL: 0, WallMode.SLIDE_FWD: 1, WallMode.SLIDE_BWD: -1}[self]


class ClampMode(str, Enum):
    """State of the output clamp B: stuck, slipping out (pushed) or in (pulled)."""

    STICK = "stick"
    SLIP_OUT = "slip+"
    SLIP_IN = "slip-"

    @property
    def sign(self) -> int:
        return {ClampMode.STICK: 0, ClampMode.SLIP_OUT: 1, ClampMode.SLIP_IN: -1}[self]


class Control(str, Enum):
    """Force control (F_A given) or displacement control (Delta_l_A given)."""

    FORCE = "force"
    DISPLACEMENT = "displacement"


@dataclass(frozen=True)
class Pattern:
    """A geometric contact pattern: kind of contact and the wall touched."""

    contact: Contact
    wall: Wall | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "contact", check_enum("contact", self.contact, Contact))
        if self.contact is Contact.NONE:
            if self.wall is not None:
                raise ValueError(f"a pattern without contact takes no wall, got wall={self.wall!r}")
        else:
            if self.wall is None:
                raise ValueError(
                    f"a {self.contact.value} contact needs a wall ('outer' or 'inner'), got None"
                )
            object.__setattr__(self, "wall", check_enum("wall", self.wall, Wall))

    @property
    def label(self) -> str:
        if self.contact is Contact.NONE:
            return "free"
        return f"{self.contact.value} contact, {self.wall.value} wall"  # type: ignore[union-attr]

    @classmethod
    def free(cls) -> Pattern:
        return cls(Contact.NONE)

    @classmethod
    def point(cls, wall: Wall | str) -> Pattern:
        return cls(Contact.POINT, check_enum("wall", wall, Wall))

    @classmethod
    def line(cls, wall: Wall | str) -> Pattern:
        return cls(Contact.LINE, check_enum("wall", wall, Wall))
