"""Contact patterns (Liu & Chen 2012, Section 3) as small objects, and the friction modes.

A pattern is a value (hashable, saved in files by its ``contact`` and ``wall``) that also supplies
what is specific to it, so that the NLP builder links the segments without knowing what lies
between them:

- its unknowns and constraints in the equilibrium NLP (:meth:`Pattern.build`, called by
  :mod:`elastica_nlp.mechanics.nlp`, which links the segments);
- the spans of its free rod segments and its initial guess (:meth:`spans`, :meth:`seed`,
  :meth:`guess_blocks`) and the bounds of its wall friction complementarity;
- its event functions, continuous along a branch and >= 0 while the pattern holds
  (:meth:`events`), and the pattern a transition leads to (:meth:`after`);
- its label.

:class:`FreeRod` has no wall contact, :class:`PointContact` a concentrated wall force at C, and
:class:`LineContact` a segment C-D lying on the wall. ``Pattern(contact, wall)``,
``Pattern.free()``, ``Pattern.point(wall)`` and ``Pattern.line(wall)`` build them.
"""

from __future__ import annotations

import math
from enum import Enum
from typing import TYPE_CHECKING, ClassVar

import casadi as ca
import numpy as np

from .._validate import check_enum
from ..model.inputs import Wall

if TYPE_CHECKING:  # pragma: no cover
    from .builder import Builder

__all__ = [
    "Contact",
    "Pattern",
    "FreeRod",
    "PointContact",
    "LineContact",
    "WallMode",
    "ClampMode",
    "Control",
]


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


_OTHER = {Wall.OUTER: Wall.INNER, Wall.INNER: Wall.OUTER}


def _t(th):
    return ca.vertcat(ca.cos(th), ca.sin(th))


def _nr(th):
    return ca.vertcat(ca.sin(th), -ca.cos(th))


class Pattern:
    """A geometric contact pattern: kind of contact and the wall touched (see the module docstring).

    Parameters
    ----------
    contact : Contact or str
        'none', 'point' or 'line'.
    wall : Wall or str, optional
        'outer' (left of the running direction) or 'inner'; required for a contact.
    """

    __slots__ = ("contact", "wall")
    contact: Contact
    wall: Wall | None
    #: number of free rod segments (shooting segments) of the pattern
    n_segments: ClassVar[int] = 1

    def __new__(cls, contact: Contact | str = Contact.NONE, wall: Wall | str | None = None):
        contact = check_enum("contact", contact, Contact)
        sub = {Contact.NONE: FreeRod, Contact.POINT: PointContact, Contact.LINE: LineContact}[contact]
        if cls is not Pattern and cls is not sub:
            raise TypeError(f"{cls.__name__} cannot be a {contact.value} contact")
        obj = object.__new__(sub)
        if contact is Contact.NONE:
            if wall is not None:
                raise ValueError(f"a pattern without contact takes no wall, got wall={wall!r}")
            w = None
        else:
            if wall is None:
                raise ValueError(f"a {contact.value} contact needs a wall ('outer' or 'inner'), got None")
            w = check_enum("wall", wall, Wall)
        object.__setattr__(obj, "contact", contact)
        object.__setattr__(obj, "wall", w)
        return obj

    def __init__(self, *args, **kwargs) -> None:  # state set in __new__ (immutable value)
        pass

    def __setattr__(self, name, value):
        raise AttributeError("Pattern is immutable")

    def __eq__(self, other) -> bool:
        return isinstance(other, Pattern) and (self.contact, self.wall) == (other.contact, other.wall)

    def __hash__(self) -> int:
        return hash((self.contact, self.wall))

    def __repr__(self) -> str:
        return f"Pattern({self.contact.value!r}, {None if self.wall is None else self.wall.value!r})"

    def __reduce__(self):
        return (Pattern, (self.contact.value, None if self.wall is None else self.wall.value))

    @classmethod
    def free(cls) -> Pattern:
        return Pattern(Contact.NONE)

    @classmethod
    def point(cls, wall: Wall | str) -> Pattern:
        return Pattern(Contact.POINT, check_enum("wall", wall, Wall))

    @classmethod
    def line(cls, wall: Wall | str) -> Pattern:
        return Pattern(Contact.LINE, check_enum("wall", wall, Wall))

    @property
    def label(self) -> str:
        return f"{self.contact.value} contact, {self.wall.value} wall"  # type: ignore[union-attr]

    def describe(self, wall_mode: WallMode | None) -> str:
        """Label with the friction state, e.g. 'sliding point contact (slide+), outer wall'."""
        kind = "rolling" if wall_mode is WallMode.ROLL else "sliding"
        extra = "" if wall_mode is WallMode.ROLL else f" ({wall_mode.value})"  # type: ignore[union-attr]
        return f"{kind} {self.contact.value} contact{extra}, {self.wall.value} wall"  # type: ignore[union-attr]

    # -- NLP ------------------------------------------------------------------------------------------
    def build(self, b: Builder):
        """Add the pattern's unknowns and constraints after the first segment; return
        (force on the last segment, total rod length)."""
        return b.n1, b.Ls[0]

    # -- guesses and bounds ------------------------------------------------------------------------
    def spans(self, v: dict) -> list[tuple[float, float]]:
        """Arc-length spans of the free segments for the solution values ``v``."""
        return [(0.0, v["s_B"])]

    def seed(self, v: dict, shape, channel) -> dict:
        """Fill the unknowns this pattern needs but the guess ``v`` lacks (e.g. after a transition)."""
        return v

    def guess_blocks(self, v: dict, shape, channel, nodes: int) -> dict:
        """Decision-vector blocks of the pattern's own unknowns from seeded values ``v``."""
        return {}

    def fix_friction(self, fix, pos, friction, wall_mode: WallMode | None, lbx, ubx, index, channel) -> None:
        """Bounds of the pattern's friction complementarity (and of its other unknowns)."""

    def detect_wall_mode(self, v: dict, friction) -> WallMode | None:
        """Active set of the relaxed solution at the wall (None without contact)."""
        return None

    # -- stepping -----------------------------------------------------------------------------------
    def events(self, v: dict, ver, wall_mode: WallMode | None, mu_l: float, channel) -> dict[str, float]:
        """Event functions of the pattern, >= 0 while it holds."""
        return {"contact_outer": ver.clearance_outer, "contact_inner": ver.clearance_inner}

    def after(self, kind: str) -> Pattern | None:
        """The pattern a transition of ``kind`` leads to (None: the same pattern, a mode change)."""
        if kind in ("contact_outer", "contact_inner"):
            return Pattern.point(Wall.OUTER if kind == "contact_outer" else Wall.INNER)
        return None


class FreeRod(Pattern):
    """No wall contact: one free segment from A to B."""

    __slots__ = ()

    @property
    def label(self) -> str:
        return "free"

    def describe(self, wall_mode: WallMode | None) -> str:
        return "free"


class _WallContact(Pattern):
    """What point and line contacts share: the contact point C on the wall, the slip S and the
    complementarity of slip and wall friction (docs/model.md)."""

    __slots__ = ()
    n_segments: ClassVar[int] = 2

    def _contact_start(self, b: Builder):
        """Unknowns (d+-, a+-, and u_C on a general wall), the contact at C and the slip S."""
        wall = b.channel.wall(self.wall)
        b.wc = wall
        d_p, d_m, a_p, a_m = b.V.add("d_p"), b.V.add("d_m"), b.V.add("a_p"), b.V.add("a_m")
        XC = b.Xs[0][:, b.N]
        thC = XC[0]
        if wall.tangent_parametrised:
            # circle: the wall parameter is the tangent angle, so tangency (eq. 42) holds by
            # construction
            u_C = thC
            W = wall.sx(u_C, b.pc_vec)
            b.eq("contact_C", XC[1:3] - ca.vertcat(W["x"], W["y"]))  # eq. (16)-(17), (39)-(40)
        else:
            u_C = b.V.add("u_C")
            W = wall.sx(u_C, b.pc_vec)
            # position on the wall and tangency: t_rod x t_wall = 0 (the branch t_rod . t_wall > 0 is
            # the one the guess starts on; the verification checks it)
            tang = ca.cos(thC) * W["ty"] - ca.sin(thC) * W["tx"]
            # eq. (16)-(17) and (42) on any wall (docs/model.md, "Point contact on a general wall")
            b.eq("contact_C", ca.vertcat(XC[1] - W["x"], XC[2] - W["y"], tang))
        s_C = b.Ls[0]
        # accumulated forward slip (docs/model.md, corrected eq. 18): S = dl_A - s_C + w(u_C)
        S = b.dl_A - s_C + wall.arc_sx(u_C, b.pc_vec)
        # S - S_(b) = d+ - d-: rolling (d+- = 0) keeps the slip, eq. (18) as corrected in docs/model.md
        b.eq("slip", S - b.P["S_ref"] - (d_p - d_m))
        b.out.update(
            s_C=s_C,
            theta_C=thC,
            M_C=XC[3],
            S=S,
            d_p=d_p,
            d_m=d_m,
            a_p=a_p,
            a_m=a_m,
            u_C=u_C,
            kappa_C=W["kappa"],
        )
        return XC, thC, u_C, W, (d_p, d_m, a_p, a_m)

    def _complementarity(self, b: Builder, d) -> None:
        d_p, d_m, a_p, a_m = d
        # slip forwards only where T = +mu_l R, backwards only where T = -mu_l R (eq. 19-22 as the
        # limits; docs/model.md, "Coulomb friction as complementarity")
        b.le("compl_wall_p", d_p * a_p, b.P["tau"])
        b.le("compl_wall_m", d_m * a_m, b.P["tau"])

    def seed(self, v: dict, shape, channel) -> dict:
        v = dict(v)
        s_B = v["s_B"]
        if not math.isfinite(v.get("s_C", math.nan)):
            # closest approach to the wall along the guessed shape
            v["s_C"], _ = channel.closest_approach(shape, self.wall, s_B)
        thC = float(np.asarray(shape(np.array([v["s_C"]])))[0, 0])
        if not math.isfinite(v.get("theta_C", math.nan)):
            v["theta_C"] = thC
        if not math.isfinite(v.get("u_C", math.nan)):
            st = np.asarray(shape(np.array([v["s_C"]])))
            v["u_C"] = float(channel.project(st[1], st[2], self.wall)[0][0])
        for k in ("R_C", "T_C", "R_D", "mu"):
            if not math.isfinite(v.get(k, math.nan)):
                v[k] = 0.0
        return v

    def fix_friction(self, fix, pos, friction, wall_mode, lbx, ubx, index, channel) -> None:
        if friction.mu_wall == 0.0:
            fix("a_p"), fix("d_m")  # a+ + a- = 2 mu_l R = 0: a- follows
        elif wall_mode is None:
            for k in ("d_p", "d_m", "a_p", "a_m"):
                pos(k)
        elif wall_mode is WallMode.ROLL:
            fix("d_p"), fix("d_m")
        elif wall_mode is WallMode.SLIDE_FWD:
            fix("a_p"), fix("d_m")
        else:
            fix("a_m"), fix("d_p")
        wall = channel.wall(self.wall)
        if not wall.tangent_parametrised:
            lo, hi = wall.u_range_for(channel.p)
            for name in ("u_C",):
                lbx[index(name)], ubx[index(name)] = lo, hi

    def detect_wall_mode(self, v: dict, friction) -> WallMode:
        if friction.mu_wall == 0.0:
            return WallMode.SLIDE_FWD if v["d_p"] >= 0 else WallMode.SLIDE_BWD
        if v["d_p"] > v["a_p"]:
            return WallMode.SLIDE_FWD
        if v["d_m"] > v["a_m"]:
            return WallMode.SLIDE_BWD
        return WallMode.ROLL

    def events(self, v, ver, wall_mode, mu_l, channel) -> dict[str, float]:
        other = _OTHER[self.wall]  # type: ignore[index]
        return {f"contact_{other.value}": ver.clearance_outer if other is Wall.OUTER else ver.clearance_inner}

    def after(self, kind: str) -> Pattern | None:
        return None


class PointContact(_WallContact):
    """Point contact at C: a concentrated wall force (R_C normal, T_C friction), two free segments."""

    __slots__ = ()

    def build(self, b: Builder):
        XC, thC, u_C, W, d = self._contact_start(b)
        eps = float(self.wall.eps)  # type: ignore[union-attr]
        R, T = b.V.add("R_C"), b.V.add("T_C")
        fC = eps * R * _nr(thC) - T * _t(thC)
        n2 = b.n1 - fC  # the force jumps across C, eq. (2)-(3)
        # theta, x, y and M continuous across C: no concentrated couple (docs/model.md, "Findings and
        # corrections", eq. (1))
        b.eq("cont_C", b.Xs[1][:, 0] - XC)
        # cone slacks a+- = mu_l R -+ T >= 0, |T_C| <= mu_l R_C (eq. 19; docs/model.md, "Coulomb
        # friction as complementarity")
        b.eq("cone_p", d[2] - (b.P["mu_l"] * R - T))
        b.eq("cone_m", d[3] - (b.P["mu_l"] * R + T))
        b.out.update(R_C=R, T_C=T, mu=T / R)
        self._complementarity(b, d)
        return n2, b.Ls[0] + b.Ls[1]

    def spans(self, v: dict) -> list[tuple[float, float]]:
        return [(0.0, v["s_C"]), (v["s_C"], v["s_B"])]

    def guess_blocks(self, v, shape, channel, nodes) -> dict:
        out = {"R_C": v["R_C"], "T_C": v["T_C"]}
        if not channel.wall(self.wall).tangent_parametrised:
            out["u_C"] = v["u_C"]
        return out

    def events(self, v, ver, wall_mode, mu_l, channel) -> dict[str, float]:
        e = super().events(v, ver, wall_mode, mu_l, channel)
        e["separation"] = v["R_C"]
        # the rod must curve at least as much as the wall at C (towards the wall's centre of
        # curvature): sw (kappa_w - M_C) >= 0; it reaches 0 where the contact becomes a line
        e["point_to_line"] = self.wall.eps * (v["kappa_C"] - v["M_C"])  # type: ignore[union-attr]
        if wall_mode is WallMode.ROLL and mu_l > 0:
            e["slide_fwd"] = mu_l * v["R_C"] - v["T_C"]
            e["slide_bwd"] = mu_l * v["R_C"] + v["T_C"]
        return e

    def after(self, kind: str) -> Pattern | None:
        if kind == "separation":
            return Pattern.free()
        if kind == "point_to_line":
            return Pattern.line(self.wall)  # type: ignore[arg-type]
        return None


class LineContact(_WallContact):
    """Line contact C-D: the rod lies on the wall between C and D (M = kappa_w, Q = -kappa_w' on it),
    with concentrated forces at both ends and one friction ratio mu over the contact (Section 3.3-3.4).
    The wall supplies the law along the contact: the capstan closed form on a circle (eq. 33-36),
    the integrated equations on any other wall (:mod:`elastica_nlp.channels.walls`)."""

    __slots__ = ()

    def build(self, b: Builder):
        XC, thC, u_C, W, d = self._contact_start(b)
        wall = b.wc
        seg = wall.line_unknowns(b)
        R_D, mu = b.V.add("R_D"), b.V.add("mu")
        b.eq("curv_C", XC[3] - W["kappa"])  # eq. (41): M continuous, M(C) = kappa_w(C)
        sw = float(self.wall.eps)  # type: ignore[union-attr]
        end = wall.line_law(b, seg, sw=sw, n1=b.n1, thC=thC, u_C=u_C, W_C=W, mu=mu, R_D=R_D)
        b.eq("start_D", b.Xs[1][:, 0] - end["start_D"])  # eq. (39)-(42) at D: the rod leaves the wall
        # one ratio mu = F_s/q with |mu| <= mu_l over the contact (eq. 20-22, Section 3.4;
        # docs/model.md, "Coulomb friction as complementarity")
        b.eq("cone_p", d[2] - (b.P["mu_l"] - mu))
        b.eq("cone_m", d[3] - (b.P["mu_l"] + mu))
        b.out.update(
            R_C=end["R_C"],
            T_C=end["T_C"],
            s_D=b.Ls[0] + end["length"],
            theta_D=end["theta_D"],
            R_D=R_D,
            T_D=end["T_D"],
            mu=mu,
            u_D=end["u_D"],
            kappa_D=end["kappa_D"],
            L_CD=end["length"],
            q_min=end["q_min"],
        )
        self._complementarity(b, d)
        return end["n2"], b.Ls[0] + end["length"] + b.Ls[1]

    def spans(self, v: dict) -> list[tuple[float, float]]:
        return [(0.0, v["s_C"]), (v["s_D"], v["s_B"])]

    def seed(self, v: dict, shape, channel) -> dict:
        v = super().seed(v, shape, channel)
        return channel.wall(self.wall).seed_line(v, shape, channel)

    def guess_blocks(self, v, shape, channel, nodes) -> dict:
        out = channel.wall(self.wall).line_guess(v, shape, channel, nodes)
        out.update(R_D=v["R_D"], mu=v["mu"])
        return out

    def events(self, v, ver, wall_mode, mu_l, channel) -> dict[str, float]:
        e = super().events(v, ver, wall_mode, mu_l, channel)
        # extent of the contact (the circle's contact angle theta_C - theta_D, else its length)
        e["line_to_point"] = channel.wall(self.wall).line_extent(v)
        e["release_C"] = v["R_C"]
        e["release_D"] = v["R_D"]
        if math.isfinite(v.get("q_min", math.nan)):
            e["release_inside"] = v["q_min"]
        if wall_mode is WallMode.ROLL and mu_l > 0:
            e["slide_fwd"] = mu_l - v["mu"]
            e["slide_bwd"] = mu_l + v["mu"]
        return e

    def after(self, kind: str) -> Pattern | None:
        if kind == "line_to_point":
            return Pattern.point(self.wall)  # type: ignore[arg-type]
        return None
