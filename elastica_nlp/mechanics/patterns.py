"""Contact patterns (Liu & Chen 2012, Section 3): sequences of contact regions, and the friction modes.

A pattern is the sequence of contact regions along the rod from A to B, each a :class:`Region`
(the wall touched, point or line), with a free rod segment before, between and after them. It is
a value (hashable, saved in files) that also supplies what is specific to it, so that the NLP
builder links the segments without knowing what lies between them:

- its unknowns and constraints in the equilibrium NLP (:meth:`Pattern.build`, called by
  :mod:`elastica_nlp.mechanics.nlp`, which adds the clamps): region k builds at the end of free
  segment k and hands the force on to segment k + 1;
- the spans of its free rod segments and its initial guess (:meth:`spans`, :meth:`seed`,
  :meth:`guess_blocks`) and the bounds of every region's friction complementarity;
- its event functions, continuous along a branch and >= 0 while the pattern holds
  (:meth:`events`), and the pattern an event leads to where geometry alone decides (:meth:`after`);
- its label.

Region k (0-based) names its unknowns and outputs as a single contact does (``R_C``, ``s_C``,
``S``, ...) for k = 0 and with the suffix ``_{k+1}`` after it (``R_C_2``, ``S_2``, ...); its
events are named as a single contact's for k = 0 and ``NAME@k`` after it; a new contact on wall
W in free span J (between regions J - 1 and J) is ``contact_W@spanJ``. The patterns of fewer
than two regions are today's: :class:`FreeRod` (no region), :class:`PointContact` (a
concentrated wall force at C) and :class:`LineContact` (a segment C-D on the wall), built by
``Pattern.free()``, ``Pattern.point(wall)``, ``Pattern.line(wall)`` or ``Pattern(contact, wall)``;
longer sequences are :class:`RegionSequence`. ``Pattern.of(regions)`` builds any of them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from .._validate import check_enum, describe
from ..model.inputs import Wall
from .builder import region_suffix

if TYPE_CHECKING:  # pragma: no cover
    from .builder import Builder

__all__ = [
    "Contact",
    "Region",
    "Pattern",
    "FreeRod",
    "PointContact",
    "LineContact",
    "RegionSequence",
    "WallMode",
    "ClampMode",
    "Control",
    "REGION_KEYS",
    "region_values",
    "with_region_values",
]


class Contact(str, Enum):
    """Geometric contact kind (of a region; NONE: a pattern without contact)."""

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

#: The values that belong to one contact region (region k >= 1 carries them with its suffix): its
#: outputs and the unknowns and guess entries of its wall's line-contact law.
REGION_KEYS = (
    "s_C", "theta_C", "R_C", "T_C", "M_C", "s_D", "theta_D", "R_D", "T_D", "mu", "S",
    "d_p", "d_m", "a_p", "a_m", "u_C", "u_D", "kappa_C", "kappa_D", "L_CD", "q_min",
    "P_CR", "Z_CD", "dtheta_CD",
)  # fmt: skip
_REGION_KEYS = frozenset(REGION_KEYS)


def region_values(v: dict, k: int) -> dict:
    """The values of region ``k`` under a single contact's names (``R_C_2`` -> ``R_C`` for k = 1),
    with the values that belong to no region (``s_B``, ``F_A``, ...); ``v`` itself for k = 0."""
    if k == 0:
        return v
    sfx = region_suffix(k)
    out = {name: val for name, val in v.items() if name not in _REGION_KEYS}
    out.update({name: v[name + sfx] for name in REGION_KEYS if name + sfx in v})
    return out


def with_region_values(v: dict, local: dict, k: int) -> dict:
    """``v`` with region ``k``'s values taken from ``local`` (the inverse of :func:`region_values`)."""
    if k == 0:
        return local
    sfx = region_suffix(k)
    out = dict(v)
    out.update({name + sfx: local[name] for name in REGION_KEYS if name in local})
    return out


def _t(th):
    return ca.vertcat(ca.cos(th), ca.sin(th))


def _nr(th):
    return ca.vertcat(ca.sin(th), -ca.cos(th))


def _finite(v: dict, name: str) -> bool:
    return math.isfinite(v.get(name, math.nan))


# -- the laws of one region -----------------------------------------------------------------------
class _WallLaw:
    """What point and line regions share: the contact point C on the wall, the slip S and the
    complementarity of slip and wall friction (docs/model.md)."""

    kind: Contact

    def start(self, sc, wall_side: Wall, XC, s_C, dl_A) -> tuple:
        """Unknowns (d+-, a+-, and u_C on a general wall), the contact at C and the slip S."""
        wall = sc.channel.wall(wall_side)
        d_p, d_m, a_p, a_m = sc.V.add("d_p"), sc.V.add("d_m"), sc.V.add("a_p"), sc.V.add("a_m")
        thC = XC[0]
        if wall.tangent_parametrised:
            # circle: the wall parameter is the tangent angle, so tangency (eq. 42) holds by
            # construction
            u_C = thC
            W = wall.sx(u_C, sc.pc_vec)
            sc.eq("contact_C", XC[1:3] - ca.vertcat(W["x"], W["y"]))  # eq. (16)-(17), (39)-(40)
        else:
            u_C = sc.V.add("u_C")
            W = wall.sx(u_C, sc.pc_vec)
            # position on the wall and tangency: t_rod x t_wall = 0 (the branch t_rod . t_wall > 0 is
            # the one the guess starts on; the verification checks it)
            tang = ca.cos(thC) * W["ty"] - ca.sin(thC) * W["tx"]
            # eq. (16)-(17) and (42) on any wall (docs/model.md, "Point contact on a general wall")
            sc.eq("contact_C", ca.vertcat(XC[1] - W["x"], XC[2] - W["y"], tang))
        # accumulated forward slip (docs/model.md, corrected eq. 18): S = dl_A - s_C + w(u_C)
        S = dl_A - s_C + wall.arc_sx(u_C, sc.pc_vec)
        # S - S_(b) = d+ - d-: rolling (d+- = 0) keeps the slip, eq. (18) as corrected in docs/model.md
        sc.eq("slip", S - sc.S_ref - (d_p - d_m))
        out = dict(s_C=s_C, theta_C=thC, M_C=XC[3], S=S, d_p=d_p, d_m=d_m, a_p=a_p, a_m=a_m, u_C=u_C)
        out["kappa_C"] = W["kappa"]
        return wall, thC, u_C, W, (d_p, d_m, a_p, a_m), out

    @staticmethod
    def complementarity(sc, d) -> None:
        d_p, d_m, a_p, a_m = d
        # slip forwards only where T = +mu_l R, backwards only where T = -mu_l R (eq. 19-22 as the
        # limits; docs/model.md, "Coulomb friction as complementarity")
        sc.le("compl_wall_p", d_p * a_p, sc.P["tau"])
        sc.le("compl_wall_m", d_m * a_m, sc.P["tau"])

    def seed(self, v: dict, shape, channel, wall: Wall, window: tuple[float, float] | None) -> dict:
        v = dict(v)
        s_B = v["s_B"]
        if not _finite(v, "s_C"):
            # closest approach to the wall along the guessed shape (within the region's window)
            v["s_C"] = (
                channel.closest_approach(shape, wall, s_B)[0]
                if window is None
                else _closest_in(channel, shape, wall, window)
            )
        thC = float(np.asarray(shape(np.array([v["s_C"]])))[0, 0])
        if not _finite(v, "theta_C"):
            v["theta_C"] = thC
        if not _finite(v, "u_C"):
            st = np.asarray(shape(np.array([v["s_C"]])))
            v["u_C"] = float(channel.project(st[1], st[2], wall)[0][0])
        for k in ("R_C", "T_C", "R_D", "mu"):
            if not _finite(v, k):
                v[k] = 0.0
        return v

    def bounds(self, fix, pos, friction, wall_mode, lbx, ubx, index, channel, wall: Wall, sfx: str) -> None:
        def name(n: str) -> str:
            return n + sfx

        if friction.mu_wall == 0.0:
            fix(name("a_p")), fix(name("d_m"))  # a+ + a- = 2 mu_l R = 0: a- follows
        elif wall_mode is None:
            for k in ("d_p", "d_m", "a_p", "a_m"):
                pos(name(k))
        elif wall_mode is WallMode.ROLL:
            fix(name("d_p")), fix(name("d_m"))
        elif wall_mode is WallMode.SLIDE_FWD:
            fix(name("a_p")), fix(name("d_m"))
        else:
            fix(name("a_m")), fix(name("d_p"))
        w = channel.wall(wall)
        if not w.tangent_parametrised:
            lo, hi = w.u_range_for(channel.p)
            lbx[index(name("u_C"))], ubx[index(name("u_C"))] = lo, hi

    @staticmethod
    def detect(v: dict, friction) -> WallMode:
        """Active set of the relaxed solution at the region (``v`` under a single contact's names)."""
        if friction.mu_wall == 0.0:
            return WallMode.SLIDE_FWD if v["d_p"] >= 0 else WallMode.SLIDE_BWD
        if v["d_p"] > v["a_p"]:
            return WallMode.SLIDE_FWD
        if v["d_m"] > v["a_m"]:
            return WallMode.SLIDE_BWD
        return WallMode.ROLL

    def finish(self, v: dict) -> None:
        """Values computed after the solve (in place, a single contact's names)."""

    def end(self, v: dict) -> float:
        """Arc length where the rod leaves the region (s_C of a point, s_D of a line)."""
        return v["s_C"]


class _PointLaw(_WallLaw):
    """Point contact at C: a concentrated wall force (R_C normal, T_C friction)."""

    kind = Contact.POINT

    def build(self, sc, wall_side: Wall, XC, X_next, n_before, s_C, dl_A):
        wall, thC, u_C, W, d, out = self.start(sc, wall_side, XC, s_C, dl_A)
        eps = float(wall_side.eps)
        R, T = sc.V.add("R_C"), sc.V.add("T_C")
        fC = eps * R * _nr(thC) - T * _t(thC)
        n_after = n_before - fC  # the force jumps across C, eq. (2)-(3)
        # theta, x, y and M continuous across C: no concentrated couple (docs/model.md, "Findings and
        # corrections", eq. (1))
        sc.eq("cont_C", X_next - XC)
        # cone slacks a+- = mu_l R -+ T >= 0, |T_C| <= mu_l R_C (eq. 19; docs/model.md, "Coulomb
        # friction as complementarity")
        sc.eq("cone_p", d[2] - (sc.P["mu_l"] * R - T))
        sc.eq("cone_m", d[3] - (sc.P["mu_l"] * R + T))
        out.update(R_C=R, T_C=T, mu=T / R)
        self.complementarity(sc, d)
        return n_after, None, out

    def guess_blocks(self, v: dict, shape, channel, nodes: int, wall: Wall) -> dict:
        out = {"R_C": v["R_C"], "T_C": v["T_C"]}
        if not channel.wall(wall).tangent_parametrised:
            out["u_C"] = v["u_C"]
        return out

    def finish(self, v: dict) -> None:
        v["mu"] = v["T_C"] / v["R_C"] if v["R_C"] != 0 else math.nan

    def events(self, v, wall: Wall, wall_mode, mu_l: float, channel) -> dict[str, float]:
        e = {"separation": v["R_C"]}
        # the rod must curve at least as much as the wall at C (towards the wall's centre of
        # curvature): sw (kappa_w - M_C) >= 0; it reaches 0 where the contact becomes a line
        e["point_to_line"] = wall.eps * (v["kappa_C"] - v["M_C"])
        if wall_mode is WallMode.ROLL and mu_l > 0:
            e["slide_fwd"] = mu_l * v["R_C"] - v["T_C"]
            e["slide_bwd"] = mu_l * v["R_C"] + v["T_C"]
        return e


class _LineLaw(_WallLaw):
    """Line contact C-D: the rod lies on the wall between C and D (M = kappa_w, Q = -kappa_w' on it),
    with concentrated forces at both ends and one friction ratio mu over the contact (Section 3.3-3.4).
    The wall supplies the law along the contact: the capstan closed form on a circle (eq. 33-36),
    the integrated equations on any other wall (:mod:`elastica_nlp.channels.walls`)."""

    kind = Contact.LINE

    def build(self, sc, wall_side: Wall, XC, X_next, n_before, s_C, dl_A):
        wall, thC, u_C, W, d, out = self.start(sc, wall_side, XC, s_C, dl_A)
        seg = wall.line_unknowns(sc)
        R_D, mu = sc.V.add("R_D"), sc.V.add("mu")
        sc.eq("curv_C", XC[3] - W["kappa"])  # eq. (41): M continuous, M(C) = kappa_w(C)
        sw = float(wall_side.eps)
        end = wall.line_law(sc, seg, sw=sw, n1=n_before, thC=thC, u_C=u_C, W_C=W, mu=mu, R_D=R_D)
        sc.eq("start_D", X_next - end["start_D"])  # eq. (39)-(42) at D: the rod leaves the wall
        # one ratio mu = F_s/q with |mu| <= mu_l over the contact (eq. 20-22, Section 3.4;
        # docs/model.md, "Coulomb friction as complementarity")
        sc.eq("cone_p", d[2] - (sc.P["mu_l"] - mu))
        sc.eq("cone_m", d[3] - (sc.P["mu_l"] + mu))
        out.update(
            R_C=end["R_C"],
            T_C=end["T_C"],
            s_D=s_C + end["length"],
            theta_D=end["theta_D"],
            R_D=R_D,
            T_D=end["T_D"],
            mu=mu,
            u_D=end["u_D"],
            kappa_D=end["kappa_D"],
            L_CD=end["length"],
            q_min=end["q_min"],
        )
        self.complementarity(sc, d)
        return end["n2"], end["length"], out

    def seed(self, v: dict, shape, channel, wall: Wall, window) -> dict:
        v = super().seed(v, shape, channel, wall, window)
        return channel.wall(wall).seed_line(v, shape, channel)

    def guess_blocks(self, v: dict, shape, channel, nodes: int, wall: Wall) -> dict:
        out = channel.wall(wall).line_guess(v, shape, channel, nodes)
        out.update(R_D=v["R_D"], mu=v["mu"])
        return out

    def end(self, v: dict) -> float:
        return v["s_D"]

    def events(self, v, wall: Wall, wall_mode, mu_l: float, channel) -> dict[str, float]:
        # extent of the contact (the circle's contact angle theta_C - theta_D, else its length)
        e = {"line_to_point": channel.wall(wall).line_extent(v)}
        e["release_C"] = v["R_C"]
        e["release_D"] = v["R_D"]
        if _finite(v, "q_min"):
            e["release_inside"] = v["q_min"]
        if wall_mode is WallMode.ROLL and mu_l > 0:
            e["slide_fwd"] = mu_l - v["mu"]
            e["slide_bwd"] = mu_l + v["mu"]
        return e


_LAWS = {Contact.POINT: _PointLaw(), Contact.LINE: _LineLaw()}


def _closest_in(channel, shape, wall: Wall, window: tuple[float, float]) -> float:
    """Arc length of the guessed rod's closest approach to ``wall`` on 401 samples of ``window``."""
    s = np.linspace(window[0], window[1], 401)
    st = np.asarray(shape(s))
    return float(s[int(np.argmin(channel.clearance(st[1], st[2], wall)))])


@dataclass(frozen=True)
class Region:
    """One contact region of a pattern: the wall touched and the kind of contact.

    Parameters
    ----------
    wall : Wall or str
        'outer' (left of the running direction A -> B) or 'inner' (right).
    kind : Contact or str
        'point' (a concentrated wall force at C) or 'line' (the rod lies on the wall from C to D).
    """

    wall: Wall
    kind: Contact

    def __post_init__(self) -> None:
        object.__setattr__(self, "wall", check_enum("region wall", self.wall, Wall))
        kind = check_enum("region kind", self.kind, Contact)
        if kind is Contact.NONE:
            raise ValueError("a contact region is a 'point' or a 'line', got 'none'")
        object.__setattr__(self, "kind", kind)

    @property
    def law(self) -> _WallLaw:
        return _LAWS[self.kind]

    def __str__(self) -> str:
        return f"{self.wall.value} {self.kind.value}"

    def to_dict(self) -> dict[str, str]:
        return {"wall": self.wall.value, "kind": self.kind.value}


def _as_region(r: object) -> Region:
    if isinstance(r, Region):
        return r
    if isinstance(r, (tuple, list)) and len(r) == 2:
        return Region(*r)
    raise TypeError(
        f"a contact region must be a Region(wall, kind) or a pair (wall, kind), got {describe(r)}"
    )


def _one_mode(modes, pattern: Pattern):
    """``modes`` (one WallMode or None, or a tuple of them) as a tuple of one per region."""
    if isinstance(modes, tuple):
        if len(modes) != len(pattern.regions):
            raise ValueError(
                f"{len(modes)} wall mode(s) for a pattern of {len(pattern.regions)} contact region(s)"
            )
        return modes
    return (modes,) * len(pattern.regions)


class Pattern:
    """A contact pattern: the sequence of contact regions along the rod (see the module docstring).

    Parameters
    ----------
    contact : Contact or str
        'none', 'point' or 'line': today's patterns of at most one region (use :meth:`of` for more).
    wall : Wall or str, optional
        'outer' (left of the running direction) or 'inner'; required for a contact.
    """

    __slots__ = ("regions",)
    regions: tuple[Region, ...]

    def __new__(cls, contact: Contact | str = Contact.NONE, wall: Wall | str | None = None):
        contact = check_enum("contact", contact, Contact)
        if contact is Contact.NONE:
            if wall is not None:
                raise ValueError(f"a pattern without contact takes no wall, got wall={wall!r}")
            regions: tuple[Region, ...] = ()
        else:
            if wall is None:
                raise ValueError(f"a {contact.value} contact needs a wall ('outer' or 'inner'), got None")
            regions = (Region(check_enum("wall", wall, Wall), contact),)
        return cls._make(regions, cls)

    @staticmethod
    def _make(regions: tuple[Region, ...], cls=None) -> Pattern:
        if len(regions) == 0:
            sub: type[Pattern] = FreeRod
        elif len(regions) == 1:
            sub = PointContact if regions[0].kind is Contact.POINT else LineContact
        else:
            sub = RegionSequence
        if cls is not None and cls is not Pattern and cls is not sub:
            raise TypeError(f"{cls.__name__} cannot hold the regions {[str(r) for r in regions]}")
        obj = object.__new__(sub)
        object.__setattr__(obj, "regions", regions)
        return obj

    def __init__(self, *args, **kwargs) -> None:  # state set in __new__ (immutable value)
        pass

    def __setattr__(self, name, value):
        raise AttributeError("Pattern is immutable")

    def __eq__(self, other) -> bool:
        return isinstance(other, Pattern) and self.regions == other.regions

    def __hash__(self) -> int:
        return hash(self.regions)

    def __repr__(self) -> str:
        if len(self.regions) <= 1:
            return f"Pattern({self.contact.value!r}, {None if self.wall is None else self.wall.value!r})"
        inner = ", ".join(f"Region({r.wall.value!r}, {r.kind.value!r})" for r in self.regions)
        return f"Pattern.of([{inner}])"

    def __reduce__(self):
        if len(self.regions) <= 1:
            return (Pattern, (self.contact.value, None if self.wall is None else self.wall.value))
        return (Pattern.of, (tuple((r.wall.value, r.kind.value) for r in self.regions),))

    @classmethod
    def free(cls) -> Pattern:
        return Pattern(Contact.NONE)

    @classmethod
    def point(cls, wall: Wall | str) -> Pattern:
        return Pattern(Contact.POINT, check_enum("wall", wall, Wall))

    @classmethod
    def line(cls, wall: Wall | str) -> Pattern:
        return Pattern(Contact.LINE, check_enum("wall", wall, Wall))

    @classmethod
    def of(cls, regions: Iterable[Region | tuple]) -> Pattern:
        """The pattern of ``regions`` (ordered along the rod from A): none is ``free()``, one is
        ``point(w)`` or ``line(w)``, more a :class:`RegionSequence`."""
        if isinstance(regions, (str, bytes, Region)) or not isinstance(regions, Iterable):
            raise TypeError(f"regions must be a sequence of Region(wall, kind), got {describe(regions)}")
        return Pattern._make(tuple(_as_region(r) for r in regions))

    # -- what today's code reads of a pattern of at most one region --------------------------------
    @property
    def contact(self) -> Contact:
        """The first region's kind (NONE without a region)."""
        return self.regions[0].kind if self.regions else Contact.NONE

    @property
    def wall(self) -> Wall | None:
        """The first region's wall (None without a region)."""
        return self.regions[0].wall if self.regions else None

    @property
    def n_segments(self) -> int:
        """Number of free rod segments (shooting segments): one more than the regions."""
        return len(self.regions) + 1

    @property
    def label(self) -> str:
        return ", ".join(f"{r.kind.value} contact, {r.wall.value} wall" for r in self.regions) or "free"

    def describe(self, wall_mode) -> str:
        """Label with the friction state, e.g. 'sliding point contact (slide+), outer wall'
        (``wall_mode`` one mode, or a tuple of one per region)."""
        parts = []
        for region, mode in zip(self.regions, _one_mode(wall_mode, self), strict=True):
            kind = "rolling" if mode is WallMode.ROLL else "sliding"
            extra = "" if mode is WallMode.ROLL else f" ({mode.value})"  # type: ignore[union-attr]
            parts.append(f"{kind} {region.kind.value} contact{extra}, {region.wall.value} wall")
        return " + ".join(parts) or "free"

    # -- regions -----------------------------------------------------------------------------------
    def inserted(self, j: int, region: Region) -> Pattern:
        """This pattern with ``region`` inserted before region ``j`` (in free span ``j``)."""
        r = list(self.regions)
        r.insert(j, region)
        return Pattern.of(r)

    def replaced(self, k: int, region: Region | None) -> Pattern:
        """This pattern with region ``k`` replaced by ``region`` (removed for None)."""
        r = list(self.regions)
        if region is None:
            del r[k]
        else:
            r[k] = region
        return Pattern.of(r)

    # -- NLP ---------------------------------------------------------------------------------------
    def build(self, b: Builder):
        """Add every region's unknowns and constraints, region k at the end of free segment k, and
        the free segments after the first (eq. 6-9); return (force on the last segment, total rod
        length)."""
        n = b.n1
        total = b.Ls[0]
        for k, region in enumerate(self.regions):
            sc = b.scope(k)
            XC = b.Xs[k][:, b.N]
            n, length, out = region.law.build(sc, region.wall, XC, b.Xs[k + 1][:, 0], n, total, b.dl_A)
            b.out.update({name + sc.sfx: val for name, val in out.items()})
            if length is not None:
                total = total + length
            total = total + b.Ls[k + 1]
            # eq. (6)-(9) beyond the region, with the force past C (eq. 2-3) or past D (eq. 37-38)
            b.shoot(b.Xs[k + 1], n, b.Ls[k + 1], f"ode_{k + 2}")
        return n, total

    # -- guesses and bounds ------------------------------------------------------------------------
    def spans(self, v: dict) -> list[tuple[float, float]]:
        """Arc-length spans of the free segments for the solution values ``v``."""
        starts = [0.0]
        ends = []
        for k, region in enumerate(self.regions):
            local = region_values(v, k)
            ends.append(local["s_C"])
            starts.append(region.law.end(local))
        ends.append(v["s_B"])
        return list(zip(starts, ends, strict=True))

    def seed(self, v: dict, shape, channel) -> dict:
        """Fill the unknowns this pattern needs but the guess ``v`` lacks (e.g. after a transition)."""
        many = len(self.regions) > 1
        for k, region in enumerate(self.regions):
            window = None
            if many:
                lo = 0.0 if k == 0 else self.regions[k - 1].law.end(region_values(v, k - 1))
                nxt = region_values(v, k + 1) if k + 1 < len(self.regions) else {}
                hi = nxt["s_C"] if _finite(nxt, "s_C") else v["s_B"]
                window = (lo, hi)
            local = region.law.seed(region_values(v, k), shape, channel, region.wall, window)
            v = with_region_values(v, local, k)
        return v

    def guess_blocks(self, v: dict, shape, channel, nodes: int) -> dict:
        """Decision-vector blocks of the regions' own unknowns from seeded values ``v``."""
        out: dict = {}
        for k, region in enumerate(self.regions):
            sfx = region_suffix(k)
            blocks = region.law.guess_blocks(region_values(v, k), shape, channel, nodes, region.wall)
            out.update({name + sfx: val for name, val in blocks.items()})
        return out

    def fix_friction(self, fix, pos, friction, wall_mode, lbx, ubx, index, channel) -> None:
        """Bounds of every region's friction complementarity (``wall_mode`` one mode, or a tuple of
        one per region) and of the free spans between regions: L_(k+1) >= 0 for the span between
        regions k - 1 and k, so that the regions stay in order along the rod (s_D(k-1) <= s_C(k))."""
        for k, (region, mode) in enumerate(zip(self.regions, _one_mode(wall_mode, self), strict=True)):
            region.law.bounds(
                fix, pos, friction, mode, lbx, ubx, index, channel, region.wall, region_suffix(k)
            )
        for j in range(1, len(self.regions)):
            lbx[index(f"L{j + 1}")] = 0.0

    def detect_wall_modes(self, v: dict, friction) -> tuple[WallMode, ...]:
        """Active set of the relaxed solution at every region."""
        return tuple(_WallLaw.detect(region_values(v, k), friction) for k in range(len(self.regions)))

    def detect_wall_mode(self, v: dict, friction) -> WallMode | None:
        """The first region's active set (None without contact)."""
        modes = self.detect_wall_modes(v, friction)
        return modes[0] if modes else None

    def finish_values(self, v: dict) -> dict:
        """``v`` (a solution's outputs) with what is computed after the solve (in place): a point
        region's friction ratio mu = T_C / R_C (nan where R_C = 0)."""
        for k, region in enumerate(self.regions):
            local = dict(region_values(v, k))
            region.law.finish(local)
            v.update(with_region_values({}, local, k) if k else local)
        return v

    # -- stepping ----------------------------------------------------------------------------------
    def events(self, v: dict, ver, wall_mode, mu_l: float, channel) -> dict[str, float]:
        """Event functions of the pattern, >= 0 while it holds (``wall_mode``: one mode or a tuple)."""
        return {"contact_outer": ver.clearance_outer, "contact_inner": ver.clearance_inner}

    def after(self, kind: str) -> Pattern | None:
        """The pattern an event of ``kind`` leads to where geometry alone decides; None for a
        friction-mode change (the same pattern) and where the mechanics must decide."""
        if kind in ("contact_outer", "contact_inner"):
            return Pattern.point(Wall.OUTER if kind == "contact_outer" else Wall.INNER)
        return None


class FreeRod(Pattern):
    """No wall contact: one free segment from A to B."""

    __slots__ = ()


class _OneRegion(Pattern):
    """A single contact (today's point and line contacts): its events are today's."""

    __slots__ = ()

    def events(self, v, ver, wall_mode, mu_l, channel) -> dict[str, float]:
        # one contact watches only the other wall, over the whole rod
        other = _OTHER[self.wall]  # type: ignore[index]
        e = {f"contact_{other.value}": ver.clearance_outer if other is Wall.OUTER else ver.clearance_inner}
        mode = wall_mode[0] if isinstance(wall_mode, tuple) else wall_mode
        e.update(self.regions[0].law.events(v, self.wall, mode, mu_l, channel))
        return e

    def after(self, kind: str) -> Pattern | None:
        return None


class PointContact(_OneRegion):
    """Point contact at C: a concentrated wall force (R_C normal, T_C friction), two free segments."""

    __slots__ = ()

    def after(self, kind: str) -> Pattern | None:
        if kind == "separation":
            return Pattern.free()
        if kind == "point_to_line":
            return Pattern.line(self.wall)  # type: ignore[arg-type]
        return None


class LineContact(_OneRegion):
    """Line contact C-D: the rod lies on the wall between C and D, with concentrated forces at both
    ends and one friction ratio mu over the contact (Section 3.3-3.4)."""

    __slots__ = ()

    def after(self, kind: str) -> Pattern | None:
        if kind == "line_to_point":
            return Pattern.point(self.wall)  # type: ignore[arg-type]
        return None


#: the region events whose successor geometry decides: the region becomes (kind) or is removed (None)
_REGION_SUCCESSOR = {"separation": None, "point_to_line": Contact.LINE, "line_to_point": Contact.POINT}


def parse_event(name: str) -> tuple[str, int | None, int | None]:
    """(base name, region k, span J) of an event name: 'separation@1' -> ('separation', 1, None),
    'contact_outer@span2' -> ('contact_outer', None, 2), 'separation' -> ('separation', 0, None)."""
    base, _, at = name.partition("@")
    if at.startswith("span"):
        return base, None, int(at[4:])
    if base.startswith("contact_") or base.startswith("merge"):
        return base, None, None
    return base, int(at) if at else 0, None


class RegionSequence(Pattern):
    """Two or more contact regions along the rod, with free spans before, between and after them.

    Events: every region's own (``NAME`` for region 0, ``NAME@k`` after it), a new contact on either
    wall in every free span (``contact_W@spanJ``: the smallest clearance to wall W along span J, away
    from the span's ends that touch W; :attr:`Verification.span_clearances`) and two neighbouring
    regions meeting (``merge@spanJ``: the length of the free span J between them).
    """

    __slots__ = ()

    def events(self, v, ver, wall_mode, mu_l, channel) -> dict[str, float]:
        e: dict[str, float] = {}
        for k, (region, mode) in enumerate(zip(self.regions, _one_mode(wall_mode, self), strict=True)):
            at = "" if k == 0 else f"@{k}"
            own = region.law.events(region_values(v, k), region.wall, mode, mu_l, channel)
            e.update({name + at: val for name, val in own.items()})
        for (j, wall), gap in sorted(getattr(ver, "span_clearances", {}).items()):
            e[f"contact_{wall.value}@span{j}"] = gap
        spans = self.spans(v)
        for j in range(1, len(self.regions)):
            e[f"merge@span{j}"] = spans[j][1] - spans[j][0]
        return e

    def after(self, kind: str) -> Pattern | None:
        base, k, j = parse_event(kind)
        if j is not None and base in ("contact_outer", "contact_inner"):
            wall = Wall.OUTER if base == "contact_outer" else Wall.INNER
            return self.inserted(j, Region(wall, Contact.POINT))
        if k is None or base not in _REGION_SUCCESSOR or k >= len(self.regions):
            return None
        region = self.regions[k]
        new = _REGION_SUCCESSOR[base]
        if new is not None and region.kind is new:
            return None
        return self.replaced(k, None if new is None else Region(region.wall, new))
