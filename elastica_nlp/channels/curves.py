"""Channels of general shape: the elliptic bend, a centreline with a width profile, user walls.

All of them are :class:`CurveChannel` objects: two :class:`~elastica_nlp.channels.walls.CurveWall`
walls written in CasADi-compatible math, and clamp poses in any position and direction inside the
channel. The reference state (the rod at Delta_l = 0, of length L_ref = s_B0) is the force-free
circular arc through A and B tangent to both clamps where the clamp directions are mirror images
about the chord AB and that arc stays inside the channel; otherwise the centreline (a centreline
channel: L_ref its length) or a curve of a length the user gives (:class:`ParametricChannel`),
tangent to both clamps (:mod:`elastica_nlp.channels.reference`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Mapping, Sequence

import casadi as ca
import numpy as np

from .._validate import check_finite, describe
from .._validate import check_range as _check_range
from .base import STRAIGHT_TOL, Channel, ChannelError, ClampPose, register
from .fields import check_keys, number, pairs, segment_list, start_pose, table
from .reference import CentrelineReference, ClampedCurve, ReferenceCurve, centreline_derivatives
from .segments import NARROWING_UNITS as _SEGMENT_NARROWING_UNITS
from .segments import SegmentPath
from .splines import PiecewisePolynomial, bind
from .walls import CurveWall, Wall

__all__ = [
    "CurveChannel",
    "EllipticChannel",
    "CentrelineChannel",
    "ParametricChannel",
    "MAX_CENTRELINE_POINTS",
    "MIN_SPLINE_PIECE",
    "LENGTH_RANGE",
]

#: Largest mismatch [rad] between clamp B's direction and the mirror image of A's about AB.
SYMMETRY_TOL = 1e-9
#: Most points of a sampled centreline (and of a half-width profile): what the file readers, the
#: spline fit and the result files (every one records the points, ~40 bytes each) stay quick with.
MAX_CENTRELINE_POINTS = 20_000
#: Shortest piece of a centreline's spline, as a fraction of its length. The wall's kappa_w'' (in the
#: normal load along a line contact) is made of the spline's fifth derivative, whose round-off grows
#: like (piece length)^-5. An arc of length 2.4 interpolated through n points (pieces 1/n of the
#: length) has kappa_w'' round-off 1e-3 at n = 1000, where max-insertion takes as long as at n = 31;
#: 1e-2 at n = 2000, where it takes five times as long (the stepper refines its grid to follow the
#: noise); 0.7 at n = 5000, where it did not finish in ten minutes.
MIN_SPLINE_PIECE = 1e-3
#: Range of a centreline's length and of an arc's radius [dimensionless, lengths / the length scale].
LENGTH_RANGE = (1e-3, 1e3)
_LENGTH_WHY = (
    "channels are dimensionless (lengths / the length scale, e.g. the outer radius; the paper's channel "
    "is 2.4 long): divide coordinates in mm or pixels by the length scale first"
)


def _arc_through(a: ClampPose, bx: float, by: float) -> tuple[float, float]:
    """(theta_B, length) of the circular arc from A (tangent theta_A) through (bx, by)."""
    chord = math.atan2(by - a.y, bx - a.x)
    # the angle from the chord to A's tangent, in (-pi, pi]: atan2 of a chord pointing along -x is
    # +pi or -pi by the sign of a round-off, and the turn must not depend on it
    turn = 2.0 * math.remainder(a.theta - chord, 2 * math.pi)  # clockwise, positive like the paper's
    c = math.hypot(bx - a.x, by - a.y)
    length = c if abs(turn / 2) < STRAIGHT_TOL else c * (turn / 2) / math.sin(turn / 2)
    return a.theta - turn, length


class CurveChannel(Channel):
    """A channel from two curve walls and two clamp poses (no NLP parameters: constants).

    Subclasses set ``self._outer``, ``self._inner`` (:class:`CurveWall`), ``self._a``, ``self._b``
    (:class:`ClampPose`, B's angle given modulo 2 pi) and call :meth:`_finish`.
    """

    parameter_names: tuple[str, ...] = ()
    _reference: ReferenceCurve | None = None

    def _finish(
        self,
        centreline: Callable[[], ReferenceCurve] | None = None,
        *,
        reference_length: float | None = None,
    ) -> None:
        """Settle the reference rod and check the channel (walls, clamps, the reference inside).

        The reference is the force-free arc through A and B tangent to both clamps where the clamp
        directions mirror each other about AB (within :data:`SYMMETRY_TOL`) and the arc stays inside
        the channel: L_ref is its length and B's angle the arc's (today's channels keep their
        Delta_l bit for bit). Otherwise it is ``centreline()`` (L_ref its length, B's angle
        continuous along it), or for a channel without a centreline the curve of length
        ``reference_length`` (:class:`~elastica_nlp.channels.reference.ClampedCurve`).
        """
        a, b = self._a, self._b
        theta_b, length = _arc_through(a, b.x, b.y)
        mismatch = math.remainder(b.theta - theta_b, 2 * math.pi)
        self._reference = None
        self._check_walls()
        self._check_clamps()
        if abs(mismatch) <= SYMMETRY_TOL:
            self._b = ClampPose(b.x, b.y, theta_b)
            self._s_b0 = length
            if self._reference_exit() is None:
                if reference_length is not None:
                    raise ChannelError(
                        "the clamp directions mirror each other about the chord AB and the force-free arc "
                        f"through A and B stays inside the channel: L_ref is its length {length:.12g}; "
                        f"leave out reference_length (got {reference_length!r})"
                    )
                return
            if centreline is None and reference_length is None:
                self._check_reference()  # the arc leaves the channel: say where
        if centreline is not None:
            ref = centreline()
        elif reference_length is not None:
            ref = ClampedCurve(a, ClampPose(b.x, b.y, theta_b + mismatch), reference_length)
        else:
            raise ChannelError(
                "the clamp directions at A and B are not mirror images about the chord AB, so no force-free "
                "arc joins the clamps and the rod's length at Delta_l = 0 is not known: give "
                "reference_length=L_ref; clamp B's direction differs from the mirrored one by "
                f"{mismatch:.3g} rad (A: theta = {a.theta:.6g}, B: theta = {b.theta:.6g}, "
                f"mirrored: {theta_b:.6g})"
            )
        self._reference = ref
        self._b = ClampPose(b.x, b.y, ref.theta_b)
        self._s_b0 = ref.length
        try:
            self._check_reference()
        except ChannelError as exc:
            if centreline is not None:
                raise
            raise ChannelError(
                f"{exc}; give another reference_length, or describe the channel by its centreline "
                "(CentrelineChannel), whose reference rod is the centreline"
            ) from None

    @property
    def force_free_reference(self) -> bool:
        return self._reference is None

    @property
    def m0(self) -> float:
        return super().m0 if self._reference is None else math.nan

    @property
    def clamp_threshold(self) -> float:
        return super().clamp_threshold if self._reference is None else math.nan

    @property
    def reference_description(self) -> str:
        if self._reference is None:
            return super().reference_description
        return f"{self._reference.description}, of length {self._reference.length:.6g}"

    def reference_shape(self, s) -> np.ndarray:
        """The reference rod (theta, x, y, M) at arc lengths ``s``, shape (4, len(s)): the force-free
        arc, or the centreline or clamped curve (straight beyond its ends)."""
        if self._reference is None:
            return super().reference_shape(s)
        return self._reference.shape(s)

    def parameters(self) -> tuple[float, ...]:
        return ()

    def family(self) -> Hashable:
        # the walls' constants are baked into the NLP graph: one NLP per channel definition; the key
        # is made once (a centreline's description holds all its points, the NLP cache asks often)
        key = self.__dict__.get("_family")
        if key is None:
            desc = getattr(self, "_description", None)
            key = (self.kind, repr(desc)) if desc is not None else (self.kind, id(self))
            self._family = key
        return key

    def wall(self, side: Wall) -> CurveWall:
        return self._outer if Wall(side) is Wall.OUTER else self._inner

    def clamps_sx(self, p) -> tuple:
        a, b = self._a, self._b
        return (a.x, a.y, a.theta, b.x, b.y, b.theta)

    def s_b0_sx(self, p):
        return self._s_b0

    @property
    def clamp_a(self) -> ClampPose:
        return self._a

    @property
    def clamp_b(self) -> ClampPose:
        return self._b

    @property
    def s_b0(self) -> float:
        return self._s_b0


@register
class EllipticChannel(CurveChannel):
    """An elliptic bend, dimensionless by the outer wall's horizontal semi-axis.

    Centre O, aspect b = vertical / horizontal semi-axis; outer wall O + (-sin phi, b cos phi),
    inner wall O + eta (-sin phi, b cos phi); clamps A and B at the mid-curve points
    O + (1+eta)/2 (-+sin(psi/2), b cos(psi/2)) with the mid-curve's tangent there (A at the left,
    the rod running clockwise as in the paper, x along AB, A at the origin). The reference rod is
    the circular arc through A and B tangent to both clamps; b = 1 is the paper's channel.

    The wall parameter is u = -phi (increasing along the running direction); the NLP takes
    (psi, eta, aspect) as parameters, so one built problem serves every ellipse.

    Parameters
    ----------
    psi_deg : float
        Span angle [deg], in (0, 180).
    eta : float
        Ratio of the inner to the outer wall's semi-axes [-], in (0, 1).
    aspect : float
        b, the walls' vertical over horizontal semi-axis [-], in (0.2, 5).
    """

    kind = "elliptic"
    parameter_names = ("psi", "eta", "aspect")

    def __init__(self, psi_deg: float, eta: float, aspect: float = 1.0) -> None:
        self.psi_deg = _check_range("psi_deg", psi_deg, 0.0, 180.0, "deg")
        self.eta = _check_range("eta", eta, 0.0, 1.0, "dimensionless, inner/outer semi-axis")
        self.aspect = _check_range("aspect", aspect, 0.2, 5.0, "dimensionless, vertical/horizontal semi-axis")
        self.psi = math.radians(self.psi_deg)
        span = (-self.psi / 2, self.psi / 2)
        self._outer = CurveWall(_ellipse(1.0), span, Wall.OUTER, n_params=3, arc_origin=0.0)
        self._inner = CurveWall(_ellipse(None), span, Wall.INNER, n_params=3, arc_origin=0.0)
        th_a = math.atan2(self.aspect * math.sin(self.psi / 2), math.cos(self.psi / 2))
        self._a = ClampPose(0.0, 0.0, th_a)
        self._b = ClampPose((1 + self.eta) * math.sin(self.psi / 2), 0.0, -th_a)
        self._finish()

    def parameters(self) -> tuple[float, ...]:
        return (self.psi, self.eta, self.aspect)

    def family(self) -> Hashable:
        return (self.kind,)

    def clamps_sx(self, p) -> tuple:
        psi, eta, b = p[0], p[1], p[2]
        th = ca.atan2(b * ca.sin(psi / 2), ca.cos(psi / 2))
        return (0, 0, th, (1 + eta) * ca.sin(psi / 2), 0, -th)

    def s_b0_sx(self, p):
        psi, eta, b = p[0], p[1], p[2]
        th = ca.atan2(b * ca.sin(psi / 2), ca.cos(psi / 2))
        return th * (1 + eta) * ca.sin(psi / 2) / ca.sin(th)

    @property
    def centre(self) -> tuple[float, float]:
        h = 0.5 * (1.0 + self.eta)
        return (h * math.sin(self.psi / 2), -h * self.aspect * math.cos(self.psi / 2))

    def to_dict(self) -> dict:
        return {"kind": self.kind, "psi_deg": self.psi_deg, "eta": self.eta, "aspect": self.aspect}

    @classmethod
    def from_dict(cls, d: dict) -> EllipticChannel:
        """Build from ``{"kind": "elliptic", "psi_deg": [deg], "eta": [-], "aspect": [-] (default 1)}``."""
        check_keys(d, "elliptic", required={"psi_deg", "eta"}, optional={"aspect"})
        return cls(
            number("psi_deg", d["psi_deg"], "deg"),
            number("eta", d["eta"], "dimensionless, inner/outer semi-axis"),
            number("aspect", d.get("aspect", 1.0), "dimensionless, vertical/horizontal semi-axis"),
        )

    def wall_name(self, wall: Wall) -> str:
        """The names of the paper's circle, "outer" or "inner"."""
        return Wall(wall).value

    def __repr__(self) -> str:
        return f"EllipticChannel(psi_deg={self.psi_deg!r}, eta={self.eta!r}, aspect={self.aspect!r})"

    def __eq__(self, other) -> bool:
        return isinstance(other, EllipticChannel) and self.parameters() == other.parameters()

    def __hash__(self) -> int:
        return hash((self.kind, self.parameters()))


def _ellipse(rho: float | None) -> Callable:
    """Wall position of the ellipse family for scale rho (None: the inner wall, rho = eta)."""

    def position(u, p):
        psi, eta, b = p[0], p[1], p[2]
        r = eta if rho is None else rho
        ox = 0.5 * (1 + eta) * ca.sin(psi / 2)
        oy = -0.5 * (1 + eta) * b * ca.cos(psi / 2)
        return (ox + r * ca.sin(u), oy + r * b * ca.cos(u))

    return position


@register
class CentrelineChannel(CurveChannel):
    """A channel given by its centreline and a half-width profile; the walls are the offset curves.

    Parameters
    ----------
    centreline : callable
        ``c(u) -> (x, y)`` in CasADi-compatible math, u increasing from A to B. See also
        :meth:`from_points` (sampled points, smoothing spline), :meth:`arc` (a circular bend) and
        :meth:`from_segments` (arcs and straight lines).
    half_width : float or callable
        Half the channel width [-], constant or ``h(u)`` in CasADi-compatible math.
    u_range : (float, float)
        Parameter interval; the clamps sit on the centreline at its ends, tangent to it. Where
        their directions mirror each other about the chord AB the reference rod is the force-free
        arc through them (if it stays inside the channel), otherwise the centreline, and L_ref its
        length.
    description : dict, optional
        What :meth:`to_dict` returns (set by the constructors that can be saved to TOML).
    pieces : sequence of PiecewisePolynomial, optional
        The splines the callables evaluate (:mod:`elastica_nlp.channels.splines`; set by
        :meth:`from_points`).
    """

    kind = "centreline"

    def __init__(
        self,
        centreline: Callable,
        half_width: float | Callable,
        u_range: tuple[float, float],
        *,
        description: dict | None = None,
        pieces: Sequence[PiecewisePolynomial] = (),
    ) -> None:
        u0, u1 = (check_finite("u_range", v) for v in u_range)
        if not u0 < u1:
            raise ChannelError(f"u_range must be increasing, got ({u0!r}, {u1!r})")
        h = _as_callable(half_width, "half_width")
        self._description = description
        self._centreline = centreline
        self._half_width = h
        self._pieces = tuple(pieces)
        self._outer = CurveWall(_offset(centreline, h, +1.0), (u0, u1), Wall.OUTER, pieces=self._pieces)
        self._inner = CurveWall(_offset(centreline, h, -1.0), (u0, u1), Wall.INNER, pieces=self._pieces)
        self._check_offsets(u0, u1)
        c = _centreline_function(centreline, self._pieces)
        self._a = _pose(c, u0)
        self._b = _pose(c, u1)
        self._finish(lambda: CentrelineReference(centreline_derivatives(centreline, self._pieces), (u0, u1)))

    def _check_offsets(self, u0: float, u1: float) -> None:
        """Half-width x centreline curvature must stay below 1 on the concave side (else the offset
        wall folds back on itself), and the half-width must be positive."""
        u = ca.SX.sym("u")
        c = ca.vertcat(*self._centreline(u))
        c1 = ca.jacobian(c, u)
        c2 = ca.jacobian(c1, u)
        kap = (c1[0] * c2[1] - c1[1] * c2[0]) / (c1[0] ** 2 + c1[1] ** 2) ** 1.5
        f = ca.Function("offset_check", [u], bind([kap, self._half_width(u)], u, self._pieces))
        us = np.linspace(u0, u1, 2001)
        kv, hv = (np.asarray(v).ravel() for v in f.map(us.size)(us[None, :]))
        if not np.all(hv > 0):
            k = int(np.argmin(hv))
            raise ChannelError(f"the half-width must be > 0, got {hv[k]:.3g} at u = {us[k]:.4g}")
        fold = hv * np.abs(kv)
        k = int(np.argmax(fold))
        if fold[k] >= 1.0:
            side = self.wall_name(Wall.RIGHT if kv[k] < 0 else Wall.LEFT)
            raise ChannelError(
                f"the {side} wall folds: half-width x centreline curvature = {fold[k]:.3g} >= 1 "
                f"at u = {us[k]:.4g} "
                f"(half-width {hv[k]:.3g}, centreline radius of curvature {1 / abs(kv[k]):.3g})"
            )

    @classmethod
    def arc(
        cls,
        psi_deg: float,
        radius: float,
        half_width: float,
        *,
        narrowing: dict | None = None,
    ) -> CentrelineChannel:
        """A circular bend of centreline radius ``radius`` and span ``psi_deg``, in the paper's frame
        (A at the origin, x along AB, the rod running clockwise), with an optional Gaussian narrowing
        ``{"at": u_l / (psi/2) in [-1, 1], "depth": fraction of the half-width removed, "length": [rad]}``.

        With ``radius = (1 + eta)/2`` and ``half_width = (1 - eta)/2`` this is the paper's channel.
        """
        psi_deg = _check_range("psi_deg", psi_deg, 0.0, 180.0, "deg")
        radius = _check_range(
            "radius", radius, *LENGTH_RANGE, "dimensionless", lo_open=False, hi_open=False, why=_LENGTH_WHY
        )
        half_width = _check_range("half_width", half_width, 0.0, radius, "dimensionless")
        psi = math.radians(psi_deg)
        ox, oy = radius * math.sin(psi / 2), -radius * math.cos(psi / 2)

        def centre(u):
            return (ox + radius * ca.sin(u), oy + radius * ca.cos(u))

        desc: dict = {
            "kind": cls.kind,
            "arc": {"psi_deg": psi_deg, "radius": radius},
            "half_width": half_width,
        }
        h: float | Callable = half_width
        if narrowing is not None:
            at, depth, length = _narrowing(narrowing)
            u_l = at * psi / 2

            def h(u):  # noqa: F811 - the narrowed profile replaces the constant one
                return half_width * (1 - depth * ca.exp(-(((u - u_l) / length) ** 2)))

            desc["narrowing"] = {"at": at, "depth": depth, "length": length}
        return cls(centre, h, (-psi / 2, psi / 2), description=desc)

    @classmethod
    def from_points(
        cls,
        points: Sequence[Sequence[float]] | np.ndarray,
        half_width: float | Sequence[Sequence[float]],
        *,
        smoothing: float = 0.0,
    ) -> CentrelineChannel:
        """A centreline through sampled points (in order from A to B), as a quintic smoothing spline.

        The clamps sit at its ends, tangent to it, in any directions: where they are not mirror
        images about the chord AB the reference rod is the centreline and L_ref its length.

        Parameters
        ----------
        points : (n, 2) array
            Centreline points [-], 6 <= n <= :data:`MAX_CENTRELINE_POINTS`, consecutive points
            distinct, the length (the sum of the distances between consecutive points) within
            :data:`LENGTH_RANGE`. The spline's pieces must be at least :data:`MIN_SPLINE_PIECE` of
            the length: at most about 1000 evenly spaced points interpolated, many more with smoothing.
        half_width : float or (m, 2) array
            Constant half-width [-], > 0, or (t, h) pairs with t in [0, 1] increasing, the fraction
            of the centreline's chord length, and h > 0 (interpolated by a cubic spline; 2 <= m <=
            :data:`MAX_CENTRELINE_POINTS`).
        smoothing : float
            Smoothing factor of :func:`scipy.interpolate.splprep` [-, a sum of squared distances],
            finite and >= 0 (0: interpolate the points).

        Notes
        -----
        The spline is evaluated by a lookup of its piece (:mod:`elastica_nlp.channels.splines`), so
        building the channel and its NLP costs about the same whatever the number of points.
        """
        from scipy.interpolate import PPoly, make_interp_spline, splprep

        pts = _centreline_points(points)
        smoothing = _check_range(
            "smoothing", smoothing, 0.0, math.inf, "dimensionless, sum of squared distances", lo_open=False
        )
        chord = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        total = float(chord[-1])
        if not LENGTH_RANGE[0] <= total <= LENGTH_RANGE[1]:
            raise ChannelError(
                f"the centreline's length (sum of the distances between consecutive points) must lie in "
                f"[{LENGTH_RANGE[0]:g}, {LENGTH_RANGE[1]:g}] [dimensionless, lengths / the length scale], "
                f"got {total:.6g}: {_LENGTH_WHY}"
            )
        gaps = np.diff(chord)
        if not np.all(gaps > 0):
            k = int(np.flatnonzero(gaps <= 0)[0])
            raise ChannelError(
                f"consecutive centreline points must differ, got points {k} and {k + 1} at "
                f"{tuple(pts[k])} and {tuple(pts[k + 1])} (equal to rounding)"
            )
        t = chord / total
        try:
            tck, _ = splprep(pts.T, u=t, k=5, s=smoothing)
        except (ValueError, TypeError) as exc:  # FITPACK's own check of its inputs
            raise ChannelError(
                f"no smoothing spline through these {len(pts)} points with smoothing = {smoothing!r}: "
                f"{' '.join(str(exc).split())}"
            ) from None
        breaks = np.unique(tck[0])
        k = int(np.argmin(np.diff(breaks)))
        if np.diff(breaks)[k] < MIN_SPLINE_PIECE:
            raise ChannelError(
                f"the centreline's spline has a piece of {np.diff(breaks)[k]:.2g} of its length (at t = "
                f"{breaks[k]:.4g}), shorter than {MIN_SPLINE_PIECE:g}: the wall's curvature derivatives "
                f"would be round-off; give fewer points, or smoothing > 0 (about n sigma^2 for {len(pts)} "
                "points traced to within sigma)"
            )
        knots, coeffs, deg = tck
        spline = PiecewisePolynomial(
            "centreline_spline",
            [PPoly.from_spline((knots, coeffs[0], deg)), PPoly.from_spline((knots, coeffs[1], deg))],
        )

        def centre(u):
            x, y = spline(u)
            return (x, y)

        pieces: list[PiecewisePolynomial] = [spline]
        desc: dict = {"kind": cls.kind, "points": pts.tolist(), "smoothing": smoothing}
        if np.ndim(half_width) == 0:
            h: float | Callable = check_finite("half_width", half_width)
            desc["half_width"] = h
        else:
            prof = _width_profile(half_width)
            m = prof.shape[0]
            width = PiecewisePolynomial(
                "half_width_spline",
                [PPoly.from_spline(make_interp_spline(prof[:, 0], prof[:, 1], k=min(3, m - 1)))],
            )

            def h(u):
                return width(u)[0]

            pieces.append(width)
            desc["half_width"] = prof.tolist()
        return cls(centre, h, (0.0, 1.0), description=desc, pieces=pieces)

    @classmethod
    def from_segments(
        cls,
        start: Sequence[float],
        segments: Sequence[Mapping],
        half_width: float | Sequence[Sequence[float]],
        *,
        narrowing: Mapping | None = None,
    ) -> CentrelineChannel:
        """A centreline of circular arcs and straight lines joined with a common tangent (issue 16).

        The clamps sit at the two ends of the centreline, tangent to it: A at ``start``, B where the
        last segment ends, its direction the heading plus the sum of the turns. The walls are the
        exact offsets of the arcs and lines (arcs and lines for a constant half-width; see
        :mod:`elastica_nlp.channels.segments`), parametrised by the centreline's arc length u;
        ``wall(side).junctions()`` gives the u where their curvature jumps. L_ref is the
        centreline's length where the clamps do not mirror each other about AB (an S-bend), the
        force-free arc's where they do and it stays inside the channel (a single arc: the same).

        Parameters
        ----------
        start : (x, y, heading_deg)
            Clamp A [-, -] and the centreline's direction there [deg].
        segments : sequence of dict
            ``{"radius": R, "turn_deg": t}``: an arc of radius R [-] turning by t [deg] (t > 0
            counter-clockwise, t < 0 clockwise, 0 < |t| < 360); ``{"length": L}``: a straight line [-].
            At most :data:`~elastica_nlp.channels.fields.MAX_SEGMENTS`.
        half_width : float or sequence of (t, h)
            Half the channel's width [-], or a profile of (t, h) pairs with t the fraction of the
            centreline's length, increasing from 0 to 1 (a cubic spline through them).
        narrowing : dict, optional
            A Gaussian narrowing ``{"at", "depth", "length"}``: the half-width times
            1 - depth exp(-((u / L_c - at) / length)^2), where ``at`` in [0, 1] (the centre) and
            ``length`` > 0 (the width) are fractions of the centreline's length L_c and ``depth``
            in [0, 1) is the fraction of the half-width removed at the centre. (On
            :meth:`arc` they keep their meaning there: fractions of psi/2 and radians.)

        Raises
        ------
        ChannelError
            A value of the wrong type or out of range, walls that fold (half-width x curvature
            >= 1) or cross, with one line naming the key or the segment.

        Examples
        --------
        The S-bend of issue 16:

        >>> s = CentrelineChannel.from_segments(
        ...     start=(0, 0, 60),
        ...     segments=[{"radius": 1.5, "turn_deg": -60}, {"radius": 1.2, "turn_deg": 120}],
        ...     half_width=0.1,
        ... )
        >>> round(s.s_b0, 6), round(math.degrees(s.clamp_b.theta), 6)
        (4.08407, 120.0)
        """
        path = SegmentPath(start, segments, half_width, narrowing=narrowing)
        ch = cls.__new__(cls)
        ch._pieces = ()  # exact arcs and lines: no spline pieces to look up
        ch._description = path.to_dict()
        ch._centreline = path.centreline_sx
        ch._half_width = path.half_width_sx
        ch._outer, ch._inner = path.wall(Wall.LEFT), path.wall(Wall.RIGHT)
        ch._a, ch._b = path.clamp_a, path.clamp_b
        ch._finish(lambda: path)
        return ch

    def to_dict(self) -> dict:
        if self._description is None:
            raise ChannelError(
                "this centreline channel was built from Python callables and cannot be written to a file; "
                "use CentrelineChannel.arc, from_points or from_segments for a channel that can"
            )
        return dict(self._description)

    def save_toml(self, path) -> None:
        """Write :meth:`to_dict` as a TOML file (atomically); a centreline of segments in the form of
        docs/guide.md, "Channels": ``[start]`` and one ``[[segments]]`` table per segment."""
        d = self.to_dict()
        if "segments" not in d:
            return super().save_toml(path)
        import tomli_w

        from ..files.io import atomic_write_text

        head = {k: v for k, v in d.items() if k not in ("start", "segments", "narrowing")}
        parts = [tomli_w.dumps(head), "[start]\n" + tomli_w.dumps(d["start"])]
        parts += ["[[segments]]\n" + tomli_w.dumps(seg) for seg in d["segments"]]
        if "narrowing" in d:
            parts.append("[narrowing]\n" + tomli_w.dumps(d["narrowing"]))
        atomic_write_text(path, "".join(parts))

    @classmethod
    def from_dict(cls, d: dict) -> CentrelineChannel:
        """Build from :meth:`to_dict`'s description: ``arc = {psi_deg, radius}``, ``half_width``
        and an optional ``narrowing = {at, depth, length}`` (:meth:`arc`), or ``points`` (n pairs
        [x, y]), ``half_width`` (a number or pairs [t, h]) and an optional ``smoothing``
        (:meth:`from_points`), or ``start = {x, y, heading_deg}``, ``segments`` (a list of tables
        {radius, turn_deg} or {length}), ``half_width`` and an optional ``narrowing``
        (:meth:`from_segments`). The types and shapes are checked here (:mod:`.fields`), the values
        by the constructors."""
        if "segments" in d or "start" in d:
            check_keys(d, "centreline", required={"start", "segments", "half_width"}, optional={"narrowing"})
            narrowing = d.get("narrowing")
            if narrowing is not None:
                n = table("narrowing", narrowing, ("at", "depth", "length"))
                units = _SEGMENT_NARROWING_UNITS
                narrowing = {k: number(f"narrowing.{k}", n[k], u) for k, u in units.items()}
            return cls.from_segments(
                start_pose(d["start"]),
                segment_list(d["segments"]),
                _half_width_field(d["half_width"], "fraction of the centreline's length, dimensionless"),
                narrowing=narrowing,
            )
        if "arc" in d:
            check_keys(d, "centreline", required={"arc", "half_width"}, optional={"narrowing"})
            arc = table("centreline 'arc'", d["arc"], ("psi_deg", "radius"))
            narrowing = d.get("narrowing")
            if narrowing is not None:
                n = table("narrowing", narrowing, ("at", "depth", "length"))
                narrowing = {k: number(f"narrowing.{k}", n[k], u) for k, u in _NARROWING_UNITS.items()}
            return cls.arc(
                number("arc.psi_deg", arc["psi_deg"], "deg"),
                number("arc.radius", arc["radius"], "dimensionless"),
                number("half_width", d["half_width"], "dimensionless"),
                narrowing=narrowing,
            )
        check_keys(d, "centreline", required={"points", "half_width"}, optional={"smoothing"})
        points = pairs("points", d["points"], "x, y", "dimensionless", least=6)
        half_width = _half_width_field(d["half_width"], "fraction of the chord, dimensionless")
        smoothing = number("smoothing", d.get("smoothing", 0.0), "dimensionless, of splprep")
        return cls.from_points(points, half_width, smoothing=smoothing)

    @property
    def label(self) -> str:
        if self._description and "segments" in self._description:
            n = len(self._description["segments"])
            s = f"centreline of {n} segment{'s' if n > 1 else ''}, length {self.s_b0:.4g}"
            if "narrowing" in self._description:
                nw = self._description["narrowing"]
                s += f", narrowing {100 * nw['depth']:g}% at {nw['at']:g}"
            return s
        if self._description and "arc" in self._description:
            a = self._description["arc"]
            s = f"centreline arc, psi = {a['psi_deg']:g} deg, radius = {a['radius']:g}"
            if "narrowing" in self._description:
                n = self._description["narrowing"]
                s += f", narrowing {100 * n['depth']:g}% at {n['at']:g}"
            return s
        return "centreline channel"


@register
class ParametricChannel(CurveChannel):
    """A user's own walls: two parametric curves and the clamp poses.

    Parameters
    ----------
    outer, inner : callable
        ``r(u) -> (x, y)`` in CasADi-compatible math, u increasing in the running direction; the
        outer wall is the one on the left of travel from A to B.
    outer_range, inner_range : (float, float)
        Parameter intervals of the walls.
    clamp_a, clamp_b : (x, y, theta)
        Clamp poses [-, -, rad], anywhere inside the channel; theta is the direction of travel.
    reference_length : float, optional
        L_ref [-], the rod's length at Delta_l = 0, above the chord |AB|. Required when B's
        direction is not the mirror image of A's about AB (or the force-free arc through them
        leaves the channel): the reference rod is then the curve of this length tangent to both
        clamps of :class:`~elastica_nlp.channels.reference.ClampedCurve`, and :attr:`m0` and
        :attr:`clamp_threshold` are NaN (not known in closed form). Refused where the force-free
        arc is the reference (its length is L_ref).

    See docs/guide.md, "Channels" for a worked example.
    """

    kind = "parametric"

    def __init__(
        self,
        outer: Callable,
        inner: Callable,
        outer_range: tuple[float, float],
        inner_range: tuple[float, float],
        clamp_a: tuple[float, float, float],
        clamp_b: tuple[float, float, float],
        *,
        reference_length: float | None = None,
    ) -> None:
        self._outer = CurveWall(lambda u, p: outer(u), outer_range, Wall.OUTER)
        self._inner = CurveWall(lambda u, p: inner(u), inner_range, Wall.INNER)
        self._a = ClampPose(*(check_finite(f"clamp_a[{i}]", v) for i, v in enumerate(clamp_a)))
        self._b = ClampPose(*(check_finite(f"clamp_b[{i}]", v) for i, v in enumerate(clamp_b)))
        if reference_length is not None:
            reference_length = check_finite("reference_length", reference_length, "dimensionless")
        self._finish(reference_length=reference_length)

    def to_dict(self) -> dict:
        raise ChannelError(
            "a parametric channel is defined by Python callables and cannot be written to a file; "
            "save the script that builds it"
        )

    @classmethod
    def from_dict(cls, d: dict) -> ParametricChannel:
        raise ChannelError(
            "a parametric channel is defined by Python callables: build it in Python (ParametricChannel(...))"
        )

    @property
    def label(self) -> str:
        return "user-defined channel"


# -- helpers ---------------------------------------------------------------------------------------
def _half_width_field(h: object, along: str) -> float | list[list[float]]:
    """A description's ``half_width``: a number, or a list of [t, h] pairs (``along`` names t's unit)."""
    if isinstance(h, (str, bytes, Mapping)) or not isinstance(h, (Sequence, np.ndarray)):
        return number("half_width", h, "dimensionless")
    return pairs("half_width", h, "t, h", along, least=2).tolist()


def _as_callable(h: float | Callable, name: str) -> Callable:
    if callable(h):
        return h
    v = check_finite(name, h)
    if v <= 0:
        raise ChannelError(f"{name} must be > 0 [dimensionless], got {v!r}")
    return lambda u: v + 0 * u


def _offset(centreline: Callable, h: Callable, side: float) -> Callable:
    """Offset curve c + side h n_left of the centreline (side +1: left = outer wall)."""

    def position(u, p):
        c = ca.vertcat(*centreline(u))
        c1 = ca.jacobian(c, u)
        nl = ca.vertcat(-c1[1], c1[0]) / ca.sqrt(c1[0] ** 2 + c1[1] ** 2)
        r = c + side * h(u) * nl
        return (r[0], r[1])

    return position


def _centreline_function(centreline: Callable, pieces: Sequence[PiecewisePolynomial]) -> ca.Function:
    u = ca.SX.sym("u")
    c = ca.vertcat(*centreline(u))
    return ca.Function("centreline", [u], bind([c, ca.jacobian(c, u)], u, pieces))


def _pose(c: ca.Function, u: float) -> ClampPose:
    pos, d = (np.asarray(v).ravel() for v in c(u))
    return ClampPose(float(pos[0]), float(pos[1]), math.atan2(d[1], d[0]))


#: the unit of each entry of a narrowing
_NARROWING_UNITS = {"at": "fraction of psi/2", "depth": "fraction of the half-width", "length": "rad"}


def _centreline_points(points: object) -> np.ndarray:
    """The centreline points as an (n, 2) float array, 6 <= n <= MAX_CENTRELINE_POINTS, finite."""
    n = len(points) if hasattr(points, "__len__") and not isinstance(points, (str, bytes)) else None
    if n is not None and n > MAX_CENTRELINE_POINTS:  # refused before anything is allocated
        raise ChannelError(
            f"a centreline takes at most {MAX_CENTRELINE_POINTS} points, got {n}: beyond that the "
            "spline's curvature derivatives are round-off (resample the traced centreline more coarsely, "
            "or smooth it)"
        )
    try:
        pts = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise ChannelError(
            f"points must be an (n, 2) array of finite coordinates, got {describe(points)}"
        ) from None
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 6 or not np.all(np.isfinite(pts)):
        raise ChannelError(
            f"points must be an (n, 2) array of finite coordinates with 6 <= n <= {MAX_CENTRELINE_POINTS}, "
            f"got shape {pts.shape}"
            + ("" if pts.ndim != 2 or np.all(np.isfinite(pts)) else " with non-finite values")
        )
    return pts


def _width_profile(profile: object) -> np.ndarray:
    """A half-width profile as an (m, 2) array of (t, h): t increasing in [0, 1], h > 0 finite."""
    n = len(profile) if hasattr(profile, "__len__") and not isinstance(profile, (str, bytes)) else None
    if n is not None and n > MAX_CENTRELINE_POINTS:
        raise ChannelError(
            f"a half_width profile takes at most {MAX_CENTRELINE_POINTS} (t, h) pairs, got {n}"
        )
    try:
        prof = np.asarray(profile, dtype=float)
    except (TypeError, ValueError):
        raise ChannelError(
            f"a half_width profile must be (t, h) pairs of numbers, got {describe(profile)}"
        ) from None
    if prof.ndim != 2 or prof.shape[1] != 2 or prof.shape[0] < 2:
        raise ChannelError(f"a half_width profile must be at least two (t, h) pairs, got shape {prof.shape}")
    t, h = prof[:, 0], prof[:, 1]
    if not np.all(np.isfinite(prof)):
        raise ChannelError("a half_width profile must hold finite numbers, got NaN or infinity")
    bad = np.flatnonzero((t < 0) | (t > 1))
    if bad.size:
        raise ChannelError(
            f"a half_width profile's t must lie in [0, 1] [fraction of the centreline's length], got t = "
            f"{t[bad[0]]!r}"
        )
    if not np.all(np.diff(t) > 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise ChannelError(f"a half_width profile's t must increase, got t = {t[k + 1]!r} after t = {t[k]!r}")
    if not np.all(h > 0):
        k = int(np.flatnonzero(h <= 0)[0])
        raise ChannelError(
            f"a half_width profile's h must be > 0 [dimensionless], got h = {h[k]!r} at t = {t[k]!r}"
        )
    return prof


def _narrowing(n: dict) -> tuple[float, float, float]:
    table("narrowing", n, ("at", "depth", "length"))
    at = _check_range("narrowing.at", n["at"], -1.0, 1.0, "fraction of psi/2", lo_open=False, hi_open=False)
    depth = _check_range("narrowing.depth", n["depth"], 0.0, 1.0, "fraction of the half-width", lo_open=False)
    length = _check_range("narrowing.length", n["length"], 0.0, math.inf, "rad")
    return at, depth, length
