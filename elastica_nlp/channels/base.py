"""The channel interface: two walls, two clamps and the rod's reference state.

A channel is dimensionless (lengths / the channel's length scale, e.g. the outer radius r_o of the
paper's circle). It supplies, in numpy and as CasADi SX expressions of its parameter vector ``p``:

- the left wall of the rod's running direction A -> B (``Wall.LEFT``, the outer wall of the paper's
  circle) and the right wall (``Wall.RIGHT``, the inner one), as
  :class:`~elastica_nlp.channels.walls.WallCurve` objects (:meth:`Channel.wall_name` says how the
  channel's outputs name them);
- the clamp poses at A and B (position and tangent angle; B's angle continuous with A's along
  the reference state);
- the reference state of the rod, of length L_ref = s_B0 (Delta_l = s_B - s_B0): where the clamp
  directions mirror each other about the chord AB, the circular arc through A and B tangent to
  both clamps, with zero internal force (so clamp B carries no load at the start); otherwise a
  kinematically admissible shape between the clamps (:mod:`elastica_nlp.channels.reference`);
- signed clearances and projections of points onto each wall.

Channels with equal :meth:`Channel.family` share one built NLP; their differences are the numeric
parameters, so that a problem is built once and re-solved (docs/model.md, "Numerical method").
Channel kinds register themselves for :func:`channel_from_dict`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Hashable, Mapping
from typing import ClassVar, NamedTuple

import casadi as ca
import numpy as np
from scipy.spatial import cKDTree

from .._validate import describe, shown, shown_key
from .taut import TensionLimit, taut_string
from .walls import Wall, WallCurve, WallGeometry, side_normal

__all__ = ["Channel", "ChannelError", "ClampPose", "channel_from_dict", "register"]

_REGISTRY: dict[str, type[Channel]] = {}

#: Angle [rad] between clamp B's axis and the chord AB below which a channel counts as straight (the
#: reference arc is then the segment AB; elastica_nlp.channels.curves uses the same bound).
STRAIGHT_TOL = 1e-12


class ChannelError(ValueError):
    """A channel definition that cannot be used (the message names what is wrong)."""


def register(cls: type[Channel]) -> type[Channel]:
    """Class decorator: make ``cls`` loadable by its ``kind`` (TOML files, saved states)."""
    _REGISTRY[cls.kind] = cls
    return cls


def channel_from_dict(d: dict) -> Channel:
    """The channel described by ``d`` (``d["kind"]`` names the class; see each class's ``from_dict``).

    Raises
    ------
    ChannelError
        ``d`` is not a table with a ``kind`` naming a registered channel, or the class's
        ``from_dict`` refuses the rest (one line naming the key).
    """
    kinds = ", ".join(sorted(_REGISTRY))
    if not isinstance(d, Mapping):
        raise ChannelError(f"a channel description must be a table with a 'kind' key, got {describe(d)}")
    if "kind" not in d:
        keys = ", ".join(sorted(shown_key(k) for k in d)) or "none"
        raise ChannelError(f"a channel description needs a 'kind' key (one of {kinds}), got keys {keys}")
    kind = d["kind"]
    if not isinstance(kind, str):
        raise ChannelError(f"the channel kind must be a string, one of {kinds}; got {describe(kind)}")
    if kind not in _REGISTRY:
        raise ChannelError(f"unknown channel kind {shown(kind)} (expected one of {kinds})")
    return _REGISTRY[kind].from_dict(d)


class ClampPose(NamedTuple):
    """Position [-] and tangent angle [rad] of a clamp (the rod's direction of travel through it)."""

    x: float
    y: float
    theta: float


def parabola_vertex(s: np.ndarray, d: np.ndarray, k: int) -> float:
    """s at the vertex of the parabola through the samples k-1, k, k+1 of d(s) (uniform s); s[k] at
    an end or where the three are collinear."""
    s_c = float(s[k])
    if 0 < k < len(s) - 1:
        s3, d3 = s[k - 1 : k + 2], d[k - 1 : k + 2]
        den = d3[0] - 2 * d3[1] + d3[2]
        if den != 0:
            s_c = float(s3[1] + 0.5 * (s3[1] - s3[0]) * (d3[0] - d3[2]) / den)
    return s_c


class Channel(ABC):
    """A planar channel for the elastica: walls, clamps, reference state (see the module docstring)."""

    #: name used in files (TOML ``kind = ...``, saved states, result metadata)
    kind: ClassVar[str]
    #: names of the entries of :meth:`parameters`, the channel's part of the NLP parameter vector
    parameter_names: ClassVar[tuple[str, ...]]

    # -- identity ---------------------------------------------------------------------------------
    @abstractmethod
    def parameters(self) -> tuple[float, ...]:
        """Numeric values of :attr:`parameter_names` (the NLP's channel parameters)."""

    def family(self) -> Hashable:
        """Key of the NLP family: channels with the same key share one built problem."""
        return (self.kind,)

    @abstractmethod
    def to_dict(self) -> dict:
        """JSON/TOML-ready description with a ``kind`` key (inverse of ``from_dict``)."""

    @classmethod
    @abstractmethod
    def from_dict(cls, d: dict) -> Channel:
        """Build from :meth:`to_dict` output (validated)."""

    def identity(self) -> dict:
        """What a saved state compares to decide whether it belongs to this channel: exact
        parameters (the TOML description for channels without NLP parameters)."""
        return {"kind": self.kind, "parameters": list(self.parameters()), "description": self.record()}

    def record(self) -> dict:
        """What result files record of the channel: :meth:`to_dict`, or for a channel built from
        Python callables its kind and label."""
        try:
            return self.to_dict()
        except ChannelError:
            return {"kind": self.kind, "label": self.label}

    def columns(self) -> dict:
        """The channel as flat scalar columns for CSV files (``channel`` = kind, then the numeric
        parameters of :meth:`record`, nested keys joined by dots; arrays are left to the JSON)."""
        out: dict = {"channel": self.kind}

        def walk(prefix: str, d: dict) -> None:
            for k, v in d.items():
                if k == "kind":
                    continue
                key = f"{prefix}{k}"
                if isinstance(v, dict):
                    walk(key + ".", v)
                elif isinstance(v, (int, float, str)) and not isinstance(v, bool):
                    out[key] = v

        walk("", self.record())
        return out

    @property
    def label(self) -> str:
        """Short human-readable description for plots and reports."""
        return ", ".join(
            f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in self.to_dict().items()
        )

    # -- walls ---------------------------------------------------------------------------------
    @abstractmethod
    def wall(self, side: Wall) -> WallCurve:
        """The left (``Wall.LEFT`` = ``Wall.OUTER``) or right (``Wall.RIGHT`` = ``Wall.INNER``) wall of
        the running direction A -> B."""

    def wall_name(self, wall: Wall) -> str:
        """How this channel's outputs, labels and plots name ``wall``: "left" or "right" of the
        running direction A -> B (the paper's circle and the ellipse say "outer" and "inner")."""
        return Wall(wall).side

    # -- clamps and the reference state (symbolic) --------------------------------------------------
    @abstractmethod
    def clamps_sx(self, p) -> tuple:
        """(x_A, y_A, theta_A, x_B, y_B, theta_B) as expressions of the SX parameters ``p``."""

    @abstractmethod
    def s_b0_sx(self, p):
        """Length of the reference state, s_B0, as an expression of ``p``."""

    # -- numeric views ---------------------------------------------------------------------------
    @property
    def p(self) -> np.ndarray:
        return np.array(self.parameters(), dtype=float)

    @property
    def clamp_a(self) -> ClampPose:
        xa, ya, ta, *_ = (float(v) for v in _num(self.clamps_sx, self.p))
        return ClampPose(xa, ya, ta)

    @property
    def clamp_b(self) -> ClampPose:
        *_, xb, yb, tb = (float(v) for v in _num(self.clamps_sx, self.p))
        return ClampPose(xb, yb, tb)

    @property
    def s_b0(self) -> float:
        """Length of the reference state [-] (eq. 44: Delta_l = s_B - s_B0)."""
        return float(_num(lambda p: [self.s_b0_sx(p)], self.p)[0])

    @property
    def force_free_reference(self) -> bool:
        """True when the reference state is the force-free arc through A and B (clamps that mirror
        each other about AB): the rod at Delta_l = 0 carries no load, and :attr:`m0` and
        :attr:`clamp_threshold` are known in closed form. False when it is only an admissible shape
        (the rod at Delta_l = 0 must be computed)."""
        return True

    @property
    def m0(self) -> float:
        """Moment of the reference arc [-] (its curvature, negative for a clockwise arc); NaN where
        the reference is not the force-free arc (:attr:`force_free_reference`)."""
        a, b = self.clamp_a, self.clamp_b
        return (b.theta - a.theta) / self.s_b0

    @property
    def clamp_threshold(self) -> float:
        """|P_B| / |Q_B| of the free rod while it is symmetric: clamp B slips at once below it.

        With mirror-symmetric clamps the force in the free rod is parallel to AB (docs/model.md,
        "Reference state and clamp threshold"), so the ratio is the cotangent of the angle between
        clamp B's axis and the chord AB: cot(psi/2) on the paper's circle (Liu & Chen 2012,
        Figs 9-11). A straight channel (clamp B along AB) has no shear at B: the threshold is
        infinite, B slips at once under any finite friction. NaN where the reference is not the
        force-free arc (not known in closed form).
        """
        a, b = self.clamp_a, self.clamp_b
        chord = math.atan2(b.y - a.y, b.x - a.x)
        # the angle in [0, pi]: a chord along -x has atan2 = +pi or -pi by the sign of a round-off
        angle = abs(math.remainder(b.theta - chord, 2 * math.pi))
        return math.inf if angle < STRAIGHT_TOL else 1.0 / math.tan(angle)

    @property
    def reference_description(self) -> str:
        """What the reference rod is, for messages."""
        return "the arc through A and B tangent to both clamps"

    def reference_shape(self, s) -> np.ndarray:
        """The reference rod (theta, x, y, M) at arc lengths ``s``, shape (4, len(s)): here the
        force-free arc through A and B."""
        s = np.asarray(s, dtype=float)
        a = self.clamp_a
        m0 = self.m0
        th = a.theta + m0 * s
        if abs(m0) < 1e-14:
            x, y = a.x + np.cos(a.theta) * s, a.y + np.sin(a.theta) * s
        else:
            x = a.x + (np.sin(th) - math.sin(a.theta)) / m0
            y = a.y - (np.cos(th) - math.cos(a.theta)) / m0
        return np.stack([th, x, y, np.full_like(th, m0)])

    # -- clearance and projection (numeric) ---------------------------------------------------------
    def project(self, x, y, side: Wall) -> tuple[np.ndarray, np.ndarray]:
        """Wall parameter of the closest wall point and the signed clearance (>= 0 inside).

        Nearest sample of a dense wall polyline, then Newton on (q - r(u)) . t(u) = 0; the clearance is
        (q - r(u)) . n_in with n_in the wall normal pointing into the channel.
        """
        q = np.stack([np.atleast_1d(np.asarray(x, float)), np.atleast_1d(np.asarray(y, float))])
        wall = self.wall(side)
        tree, us = self._tree(side)
        _, idx = tree.query(q.T)
        u = us[idx]
        lo, hi = wall.u_range_for(self.p)
        for _ in range(4):
            g = wall.geometry(u, self.p, derivatives=False)
            d = q - g.point
            t = np.stack([g.tx, g.ty])
            f = np.sum(d * t, axis=0)
            nl = np.stack([-g.ty, g.tx])
            df = -g.speed + g.kappa * g.speed * np.sum(d * nl, axis=0)
            step = np.where(np.abs(df) > 1e-300, f / np.where(df == 0, 1.0, df), 0.0)
            u = np.clip(u - step, lo, hi)
            if float(np.max(np.abs(step), initial=0.0)) <= 1e-15 * (hi - lo):
                break  # converged (quadratically): the next correction is below rounding
        g = wall.geometry(u, self.p, derivatives=False)
        gap = np.sum((q - g.point) * side_normal(g, side), axis=0)
        return u, gap

    def clearance(self, x, y, side: Wall):
        """Signed distance of points (x, y) from ``side`` into the channel [-] (< 0: penetration);
        a float for scalar input."""
        gap = self.project(x, y, side)[1]
        return float(gap[0]) if np.ndim(x) == 0 else gap

    def clearance_minima(self, x, y, side: Wall, ends) -> np.ndarray:
        """Clearances of consecutive groups of points (group i ends before index ``ends[i]``), exact
        (as :meth:`clearance`) where a group's minimum can be and at their neighbours, screened
        elsewhere: each group's minimum, its location and the values next to it are those of
        :meth:`clearance`, the other values approximations (within h/2, see below) from the wall's
        samples.

        The screen: d_s, the distance to the nearest of the wall's samples, lies within h/2 of the
        distance d to the wall (h the largest sample spacing), and for d_s > 4 h the nearest
        sample's normal gives the sign, so the screened value is within h/2 of the clearance.
        Exact are: every point with d_s <= 4 h or whose nearest sample is next to a wall end, and
        every point screened within h of the smallest screened value of the others in its group
        (the minimum is among them: docs/model.md, "Clearances on a general wall"), and the
        neighbours of those.
        """
        q = np.stack([np.atleast_1d(np.asarray(x, float)), np.atleast_1d(np.asarray(y, float))])
        tree, _, pts, nrm, h = self._screen(side)
        d, idx = tree.query(q.T)
        sgn = np.where(np.sum((q - pts[:, idx]) * nrm[:, idx], axis=0) < 0, -1.0, 1.0)
        gaps = sgn * d
        exact = (d <= 4 * h) | (idx <= 2) | (idx >= pts.shape[1] - 3)
        start = 0
        for end in ends:
            far = ~exact[start:end]
            if far.any():
                floor = float(np.min(gaps[start:end][far]))
                exact[start:end] |= gaps[start:end] <= floor + h
            start = end
        exact[:-1] |= exact[1:]  # the neighbours (of a group's minimum, for its parabola)
        exact[1:] |= exact[:-1].copy()
        if exact.any():
            gaps[exact] = self.project(q[0, exact], q[1, exact], side)[1]
        return gaps

    def wall_point(self, u: float, side: Wall) -> tuple[float, float]:
        """Position of ``side`` at wall parameter ``u``."""
        g = self.wall(side).geometry(np.array([u]), self.p)
        return float(g.x[0]), float(g.y[0])

    def closest_approach(self, shape, side: Wall, s_B: float) -> tuple[float, float]:
        """(s, u): the point of a rod ``shape`` (callable s -> state) closest to ``side`` on 401
        samples of [0, s_B], and the wall parameter there (a guess for a new contact)."""
        s = np.linspace(0.0, s_B, 401)
        st = np.asarray(shape(s))
        k = int(np.argmin(self.clearance(st[1], st[2], side)))
        u, _ = self.project(st[1, k], st[2, k], side)
        return float(s[k]), float(u[0])

    def touch_point(self, sh, side: Wall) -> float:
        """Arc length where a rod on its fine grid ``sh`` (a Shape) comes closest to ``side``,
        refined by a parabola through the neighbouring samples."""
        d = np.asarray(self.clearance(sh.x, sh.y, side))
        return parabola_vertex(sh.s, d, int(np.argmin(d)))

    def _tree(self, side: Wall):
        return self._screen(side)[:2]

    def _screen(self, side: Wall):
        """(k-d tree of 4001 wall samples, their parameters, points, normals into the channel, an
        upper bound of the arc length between neighbouring samples)."""
        cache = self.__dict__.setdefault("_trees", {})
        if side not in cache:
            g = self.wall(side).sample(self.p, 4001)
            chord = float(np.max(np.hypot(*np.diff(g.point, axis=1))))
            cache[side] = (cKDTree(g.point.T), g.u, g.point, side_normal(g, side), 1.01 * chord)
        return cache[side]

    # -- checks ------------------------------------------------------------------------------------
    def check(self) -> None:
        """Raise :class:`ChannelError` if the walls cross or fold, a clamp lies outside the channel,
        or the reference rod leaves it."""
        self._check_walls()
        self._check_clamps()
        self._check_reference()

    def _check_walls(self) -> None:
        outer, inner = (self.wall(w).sample(self.p, 1201) for w in (Wall.OUTER, Wall.INNER))
        for g, w in ((outer, Wall.OUTER), (inner, Wall.INNER)):
            if not np.all(np.isfinite(g.point)) or not np.all(g.speed > 0):
                raise ChannelError(
                    f"the {self.wall_name(w)} wall is not a regular curve (non-finite point or zero speed)"
                )
            if _self_intersects(g.point):
                raise ChannelError(f"the {self.wall_name(w)} wall intersects itself")
        if _polylines_cross(outer.point, inner.point):
            raise ChannelError(
                f"the {self.wall_name(Wall.OUTER)} and the {self.wall_name(Wall.INNER)} wall cross each other"
            )

    def _check_clamps(self) -> None:
        for name, c in (("A", self.clamp_a), ("B", self.clamp_b)):
            for w in (Wall.OUTER, Wall.INNER):
                gap = float(self.clearance(c.x, c.y, w))
                if not gap > 0:
                    raise ChannelError(
                        f"clamp {name} at ({c.x:.6g}, {c.y:.6g}) lies outside the channel "
                        f"(clearance to the {self.wall_name(w)} wall {gap:.3g})"
                    )

    def _reference_exit(self) -> tuple[Wall, float, float] | None:
        """(wall, s, clearance) where the reference rod (401 samples) comes closest to leaving the
        channel through a wall it leaves, or None if it stays inside."""
        s = np.linspace(0.0, self.s_b0, 401)
        st = self.reference_shape(s)
        for w in (Wall.OUTER, Wall.INNER):
            gap = self.clearance(st[1], st[2], w)
            k = int(np.argmin(gap))
            if not gap[k] > 0:
                return w, float(s[k]), float(gap[k])
        return None

    def _check_reference(self) -> None:
        out = self._reference_exit()
        if out is not None:
            w, s, gap = out
            raise ChannelError(
                f"the reference rod ({self.reference_description}) leaves the channel "
                f"through the {self.wall_name(w)} wall at s = {s:.4g} (clearance {gap:.3g})"
            )

    def check_discretisation(self, nodes: int) -> None:
        """Raise :class:`ChannelError` if a wall turns by more than 0.25 rad within one shooting
        interval of the reference rod (s_B0 / nodes): the RK4 grid could not follow a line contact."""
        h = self.s_b0 / nodes
        for w in (Wall.OUTER, Wall.INNER):
            g = self.wall(w).sample(self.p, 2001)
            kmax = float(np.max(np.abs(g.kappa)))
            if kmax * h > 0.25:
                need = math.ceil(self.s_b0 * kmax / 0.25)
                raise ChannelError(
                    f"the {self.wall_name(w)} wall is too sharply curved for {nodes} shooting intervals "
                    "per segment "
                    f"(|kappa_w| up to {kmax:.3g}; the wall turns {kmax * h:.2f} rad within one interval "
                    f"of length {h:.3g}); use at least {need} nodes"
                )

    def geometry(self, side: Wall, u) -> WallGeometry:
        """Numeric geometry of ``side`` at parameters ``u`` (convenience)."""
        return self.wall(side).geometry(u, self.p)

    # -- what the stepper, the drivers and the reports ask of a channel ------------------------------
    @property
    def reference_is_force_free(self) -> bool:
        """True when the rod at Delta_l = 0 is the force-free reference arc, so that every path
        starts from the unloaded rod (F_A = 0): :attr:`force_free_reference`. Otherwise the rod of
        length L_ref is loaded between the clamps and the start is computed
        (:meth:`~elastica_nlp.stepping.stepper.Stepper.start`)."""
        return self.force_free_reference

    @property
    def clamp_threshold_formula(self) -> str | None:
        """The closed form of :attr:`clamp_threshold` in words, for messages (None: no closed form)."""
        return None

    @property
    def paper_fields(self) -> dict:
        """The paper's parameters of this channel for summaries (``psi_deg`` [deg], ``eta`` [-]),
        empty unless it is the paper's circular channel (Liu & Chen 2012, Fig. 1), whose events
        also carry the paper's letters (:func:`~elastica_nlp.drivers.analysis.event_letter`)."""
        return {}

    def taut_string(self) -> TensionLimit:
        """The limit of the clamp ratio |P_B|/|Q_B| under unbounded tension, and the length of the
        taut string from A to B (:func:`~elastica_nlp.channels.taut.taut_string`)."""
        return taut_string(self)

    # -- TOML ----------------------------------------------------------------------------------------
    def save_toml(self, path) -> None:
        """Write :meth:`to_dict` as a TOML file (atomically)."""
        import tomli_w

        from ..files.io import atomic_write_text

        atomic_write_text(path, tomli_w.dumps(self.to_dict()))


def _num(fn, p: np.ndarray) -> list[float]:
    """Evaluate an SX-building function of the parameters numerically."""
    ps = ca.SX.sym("p", p.size)
    out = [ca.SX(v) if not isinstance(v, ca.SX) else v for v in fn(ps)]
    f = ca.Function("num", [ps], out)
    return [float(v) for v in f(p)] if len(out) > 1 else [float(f(p))]


def _segments(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return pts[:, :-1].T, pts[:, 1:].T


def _cross_pairs(a0, a1, b0, b1) -> np.ndarray:
    """Boolean matrix: segment i of a properly crosses segment j of b (orientation test)."""

    def orient(p, q, r):
        return np.sign(
            (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
            - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])
        )

    A0, A1 = a0[:, None, :], a1[:, None, :]
    B0, B1 = b0[None, :, :], b1[None, :, :]
    o1, o2 = orient(A0, A1, B0), orient(A0, A1, B1)
    o3, o4 = orient(B0, B1, A0), orient(B0, B1, A1)
    return (o1 * o2 < 0) & (o3 * o4 < 0)


def _polylines_cross(a: np.ndarray, b: np.ndarray, n: int = 400) -> bool:
    a = a[:, :: max(1, a.shape[1] // n)]
    b = b[:, :: max(1, b.shape[1] // n)]
    return bool(np.any(_cross_pairs(*_segments(a), *_segments(b))))


def _self_intersects(a: np.ndarray, n: int = 400) -> bool:
    a = a[:, :: max(1, a.shape[1] // n)]
    s0, s1 = _segments(a)
    m = _cross_pairs(s0, s1, s0, s1)
    k = m.shape[0]
    near = np.abs(np.arange(k)[:, None] - np.arange(k)[None, :]) <= 1  # neighbours share an end
    return bool(np.any(m & ~near))
