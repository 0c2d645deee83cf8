"""The pattern-free contact detector (issue 16, item 6) against the independent energy reference.

The reference (tests/reference: bending-energy minimisation with the contact points as unknowns,
docs/validation.md, "Independent energy reference for contacts anywhere") gives the contact
sequence, the contact positions and the forces of frictionless states with B stuck. The detector
must find the same sequence without a pattern; its values are a guess on its uniform mesh,
second order in the mesh spacing h. Measured on the states below at the default mesh (192
elements on the paper's rod, 336 on the S): points within 0.3 h of the reference, line ends
within 1.4 h, F_A within 0.9 % of max(1, |F_A|). The tolerances are 0.5 h, 2 h and 1.5 %.

With wall friction the reference is the library itself: at states of the Fig. 5 cycle
(``load_unload``, psi = 150 deg, eta = 0.8, mu_l = 0.5) the detected sequence is the library's
pattern.
"""

from __future__ import annotations

import json
import math

import casadi as ca
import numpy as np
import pytest
from reference import solve, vessel_circle, vessel_s_bend, vessel_stenosis

from elastica_nlp import CircularChannel, Friction, Pattern, WallMode, solve_equilibrium
from elastica_nlp.channels import CentrelineChannel, ClampPose, CurveChannel, CurveWall, Wall
from elastica_nlp.mechanics import contact_mesh
from elastica_nlp.mechanics.detector import Detection, DetectionError, Detector, DetectorOptions, detect

CIRCLE = CircularChannel.from_degrees(150.0, 0.8)
STENOSIS = CentrelineChannel.arc(
    150, radius=0.9, half_width=0.1, narrowing={"at": 0.5, "depth": 0.3, "length": 0.3}
)
FRICTIONLESS = Friction(mu_wall=0.0, mu_clamp=1.0)
#: tolerances of the detector's values against the reference (module docstring)
POINT_TOL, LINE_END_TOL, FORCE_TOL = 0.5, 2.0, 1.5e-2


class _SBend(CurveChannel):
    """Issue 16's S-bend as a centreline channel: from (0, 0) heading 60 deg, an arc of radius 1.5
    turning -60 deg, then one of radius 1.2 turning +120 deg, half-width 0.1; clamps at the ends,
    tangent to the centreline, L_ref the centreline's length and the centreline the reference shape.

    A stand-in for ``CentrelineChannel.from_segments`` (not on main yet): the clamps of an S do not
    mirror each other, which :class:`CurveChannel` refuses, so ``_finish`` is not called.
    """

    kind = "test_s_bend"

    def __init__(self, radii=(1.5, 1.2), turns_deg=(-60.0, 120.0), heading_deg=60.0, half_width=0.1) -> None:
        x, y, phi, u0 = 0.0, 0.0, math.radians(heading_deg), 0.0
        self._arcs = []  # (start parameter, length, x, y, heading, curvature)
        for r, t in zip(radii, turns_deg, strict=True):
            k, length = math.copysign(1 / r, t), r * abs(math.radians(t))
            self._arcs.append((u0, length, x, y, phi, k))
            end = phi + k * length
            x, y = x + (math.sin(end) - math.sin(phi)) / k, y - (math.cos(end) - math.cos(phi)) / k
            phi, u0 = end, u0 + length
        self._outer = CurveWall(self._offset(half_width), (0.0, u0), Wall.OUTER)
        self._inner = CurveWall(self._offset(-half_width), (0.0, u0), Wall.INNER)
        self._a = ClampPose(0.0, 0.0, math.radians(heading_deg))
        self._b = ClampPose(x, y, phi)
        self._s_b0 = u0
        self._description = {"kind": self.kind, "radii": list(radii), "turns_deg": list(turns_deg)}

    def _offset(self, d: float):
        """The wall at signed distance d left of the centreline (exact for arcs): c(u) + d nu_l(u)."""

        def position(u, p):
            out = None
            for u0, length, x0, y0, phi0, k in reversed(self._arcs):
                phi = phi0 + k * (u - u0)
                px = x0 + (ca.sin(phi) - math.sin(phi0)) / k - d * ca.sin(phi)
                py = y0 - (ca.cos(phi) - math.cos(phi0)) / k + d * ca.cos(phi)
                out = (
                    (px, py)
                    if out is None
                    else tuple(ca.if_else(u < u0 + length, a, b) for a, b in zip((px, py), out, strict=True))
                )
            return out

        return position

    def reference_shape(self, s) -> np.ndarray:
        """The centreline (theta, x, y, curvature) at arc lengths ``s``."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self._s_b0)
        out = np.empty((4, s.size))
        for u0, length, x0, y0, phi0, k in self._arcs:
            m = (s >= u0) & (s <= u0 + length)
            phi = phi0 + k * (s[m] - u0)
            out[0, m] = phi
            out[1, m] = x0 + (np.sin(phi) - math.sin(phi0)) / k
            out[2, m] = y0 - (np.cos(phi) - math.cos(phi0)) / k
            out[3, m] = k
        return out

    def to_dict(self) -> dict:
        return dict(self._description)

    @classmethod
    def from_dict(cls, d: dict) -> _SBend:
        return cls(tuple(d["radii"]), tuple(d["turns_deg"]))


@pytest.fixture(scope="module")
def s_bend():
    """The S of issue 16: ``CentrelineChannel.from_segments`` where the library has it, else the
    stand-in above."""
    if hasattr(CentrelineChannel, "from_segments"):
        segments = [{"radius": 1.5, "turn_deg": -60.0}, {"radius": 1.2, "turn_deg": 120.0}]
        return CentrelineChannel.from_segments(start=(0.0, 0.0, 60.0), segments=segments, half_width=0.1)
    return _SBend()


def _label(eq) -> str:
    """The reference's contact sequence in the detector's words."""
    return (
        ", ".join(
            f"{'left' if c.side == 1 else 'right'} {'line' if c.line else 'point'}" for c in eq.contacts
        )
        or "free"
    )


def _agrees_with_reference(d: Detection, eq) -> None:
    """The same sequence, the positions and the clamp loads within the stated tolerances."""
    assert d.label == _label(eq)
    assert d.verdict.clear, d.verdict.reasons
    h = d.values["s_B"] / d.elements
    for r, c in zip(d.regions, eq.contacts, strict=True):
        tol = (LINE_END_TOL if c.line else POINT_TOL) * h
        assert abs(r.s_from - c.s_from) <= tol and abs(r.s_to - c.s_to) <= tol, (r, c.describe(), h)
        assert abs(r.force - c.force) <= FORCE_TOL * max(1.0, c.force)
    scale = max(1.0, abs(eq.f_a))
    # the library reports at B the clamp's lateral reaction, the reference its opposite -Q(s_B)
    for mine, theirs in (
        ("F_A", eq.f_a),
        ("M_A", eq.m_a),
        ("P_B", eq.p_b),
        ("Q_B", -eq.q_b),
        ("M_B", eq.m_b),
    ):
        assert abs(d[mine] - theirs) <= FORCE_TOL * scale, (mine, d[mine], theirs)


# -- frictionless, against the independent reference ------------------------------------------------------
#: inside every stretch of the circle's push and pull (events of docs/validation.md: push contact at
#: 0.14368, point -> line at 0.16351; pull contact at -0.13056, point -> line at -0.14840)
CIRCLE_STATES = [(0.05, "free"), (0.12, "free"), (0.15, "left point"), (0.17, "left line")]
CIRCLE_STATES += [(-0.10, "free"), (-0.14, "right point"), (-0.16, "right line")]


@pytest.mark.parametrize(("dl", "sequence"), CIRCLE_STATES, ids=[f"{d:+g}" for d, _ in CIRCLE_STATES])
def test_circle_sequence_matches_the_reference(dl, sequence) -> None:
    eq = solve(vessel_circle(150.0, 0.8), dl)
    assert _label(eq) == sequence  # the stretch is the one meant
    _agrees_with_reference(detect(CIRCLE, FRICTIONLESS, control="displacement", value=dl), eq)


#: inside each stretch between the stenosis' events (the reference's push: a left point at 0.14325,
#: a second at 0.15530, point -> line at 0.16127 and 0.19588; pull: right points at -0.13019 and
#: -0.13524, point -> line at -0.14744 and -0.16520)
STENOSIS_STATES = [
    (0.10, "free"),
    (0.149, "left point"),
    (0.158, "left point, left point"),
    (0.18, "left line, left point"),
    (0.199, "left line, left line"),
    (-0.133, "right point"),
    (-0.141, "right point, right point"),
    (-0.156, "right line, right point"),
    (-0.168, "right line, right line"),
]


@pytest.mark.parametrize(("dl", "sequence"), STENOSIS_STATES, ids=[f"{d:+g}" for d, _ in STENOSIS_STATES])
def test_stenosis_sequence_matches_the_reference(dl, sequence) -> None:
    eq = solve(vessel_stenosis(), dl)
    assert _label(eq) == sequence
    _agrees_with_reference(detect(STENOSIS, FRICTIONLESS, control="displacement", value=dl), eq)


def test_s_bend_start_state_is_free_but_loaded(s_bend) -> None:
    """Delta_l = 0 on the S: the rod of the centreline's length touches no wall but is loaded
    (docs/validation.md: F_A = 1.04573402, M_A = -0.97336139, M_B = 0.51017960,
    |P_B|/|Q_B| = 0.875382)."""
    d = detect(s_bend, FRICTIONLESS, control="displacement", value=0.0)
    assert d.label == "free" and d.verdict.clear
    assert d.verdict.min_free_gap > 1e-3  # clear of both walls, not grazing
    assert d["F_A"] == pytest.approx(1.04573402, abs=FORCE_TOL * 1.04573402)
    assert d["M_A"] == pytest.approx(-0.97336139, abs=FORCE_TOL)
    assert d["M_B"] == pytest.approx(0.51017960, abs=FORCE_TOL)
    assert d.clamp_ratio == pytest.approx(0.875382, rel=FORCE_TOL)
    assert d.clamp_holds  # mu_B = 1
    assert not detect(s_bend, Friction(0.0, 0.8), control="displacement", value=0.0).clamp_holds


#: the S-bend's push (the reference's events, docs/validation.md: right points at 0.0590 and 0.0793,
#: point -> line at 0.1080, the first point lifts off at 0.1115, a left point at 0.2144)
S_BEND_STATES = [
    (0.09, "right point, right point"),
    (0.11, "right point, right line"),
    (0.25, "left point, right line"),
]


@pytest.mark.parametrize(("dl", "sequence"), S_BEND_STATES, ids=[f"{d:+g}" for d, _ in S_BEND_STATES])
def test_s_bend_sequence_matches_the_reference(s_bend, dl, sequence) -> None:
    eq = solve(vessel_s_bend(), dl)
    assert _label(eq) == sequence
    _agrees_with_reference(detect(s_bend, FRICTIONLESS, control="displacement", value=dl), eq)


def test_values_converge_at_second_order() -> None:
    """F_A of a free state (nothing to snap) against the reference on 48, 96 and 192 elements: the
    error falls by 4 per halving of h."""
    dl = 0.1
    exact = solve(vessel_circle(150.0, 0.8), dl).f_a
    errors = [
        abs(
            detect(
                CIRCLE, FRICTIONLESS, control="displacement", value=dl, options=DetectorOptions(elements=n)
            )["F_A"]
            - exact
        )
        for n in (48, 96, 192)
    ]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 2) < 0.1), (errors, orders)


# -- the verdict ------------------------------------------------------------------------------------------
#: the circle's first contact under push (the reference, docs/validation.md)
FIRST_CONTACT = 0.14367971838387


@pytest.mark.parametrize("offset", [-3e-5, 3e-5])
def test_a_state_next_to_an_event_is_ambiguous(offset) -> None:
    """Within the mesh's error of the first contact (3e-5 in Delta_l) the detector says it may be
    wrong, after refining once; 1e-3 away it is clear and right."""
    near = detect(CIRCLE, FRICTIONLESS, control="displacement", value=FIRST_CONTACT + offset)
    assert near.ambiguous and near.verdict.reasons
    assert near.elements == 2 * 192  # refined once
    far = detect(
        CIRCLE, FRICTIONLESS, control="displacement", value=FIRST_CONTACT + math.copysign(1e-3, offset)
    )
    assert far.verdict.clear
    assert far.label == ("left point" if offset > 0 else "free")


#: just past the stenosis' second point -> line events, where the second contact carries 10-20 times
#: the circle's forces and its curvature margin is hard to read on the mesh (the reference's events:
#: 0.19588 under push, -0.16520 under pull)
NEAR_EVENTS = [(0.1958832433 + 1e-4), (0.1958832433 + 3e-4), (-0.1651996558 - 3e-4)]


@pytest.mark.parametrize("dl", NEAR_EVENTS, ids=[f"{d:+.5f}" for d in NEAR_EVENTS])
def test_next_to_an_event_a_wrong_sequence_is_never_clear(dl) -> None:
    """The detection is the reference's sequence, or says it may be wrong."""
    eq = solve(vessel_stenosis(), dl)
    assert _label(eq) == ("left line, left line" if dl > 0 else "right line, right line")
    d = detect(STENOSIS, FRICTIONLESS, control="displacement", value=dl)
    assert d.label == _label(eq) or d.ambiguous, (d.label, d.verdict)


def test_a_rod_between_the_nodes_in_the_wall_is_seen() -> None:
    """Every node clear of the wall, the parabola through three of them below it: the free-span
    minimum is negative (a contact the mesh missed between its nodes)."""
    s = np.linspace(0.0, 1.0, 11)
    gap = -1e-4 + 0.5 * (s - 0.55) ** 2  # lowest between nodes 5 and 6, 1e-4 inside the wall
    assert np.all(gap > 0)
    (node, lowest), *_ = contact_mesh._free_minima(gap, np.zeros(11, dtype=bool))
    assert node in (5, 6)
    assert lowest == pytest.approx(-1e-4, rel=1e-9)
    # a region's end is not a free minimum: nodes 5-6 on the wall, the gap rising away from them
    kept = np.zeros(11, dtype=bool)
    kept[5:7] = True
    assert contact_mesh._free_minima(np.abs(s - 0.55), kept) == []


def test_runs_merge_only_where_the_rod_conforms_to_the_wall() -> None:
    """Two runs three nodes apart: one region where the rod's curvature equals the wall's over the
    bridge and the gaps are tiny; two where it curves differently."""
    h = 0.01
    runs = [(10, 14), (18, 25)]
    gap = np.zeros(40)
    gap[15:18] = 1e-7
    assert contact_mesh._merge(runs, np.full(39, 1e-3), gap, h) == [(10, 25)]
    bowed = np.full(39, 1e-3)
    bowed[14:18] = 0.2
    assert contact_mesh._merge(runs, bowed, gap, h) == runs
    assert contact_mesh._merge([(10, 14), (20, 25)], np.full(39, 1e-3), gap, h) == [(10, 14), (20, 25)]


# -- friction --------------------------------------------------------------------------------------------
def _fig5_states(path):
    """The states of the cycle that are no event points, with the direction the input moves (the
    slip direction given to the detector: forwards while loading, backwards while unloading)."""
    at_event = {id(e.result) for e in path.events}
    peak = int(np.argmax([r.value for r in path.results]))
    return [
        (r, "slide+" if i <= peak else "slide-") for i, r in enumerate(path.results) if id(r) not in at_event
    ]


#: (phase, F_A) of the states tested: the free rod, the sliding point and line of the loading, the
#: rolling line and point of the unloading and the point sliding back
FIG5 = [
    ("load", 0.1),
    ("load", 1.0),
    ("load", 2.2),
    ("load", 3.0),
    ("unload", 3.0),
    ("unload", 1.3),
    ("unload", 0.5),
]


@pytest.mark.parametrize(("phase", "force"), FIG5, ids=[f"{p}-F{f:g}" for p, f in FIG5])
def test_fig5_cycle_sequences_are_the_library_patterns(paper_paths, phase, force) -> None:
    path = paper_paths("fig5-push-mu0.5")
    states = _fig5_states(path)
    r, slip = next(
        (r, sl) for r, sl in states if abs(r.value - force) < 1e-9 and (sl == "slide+") == (phase == "load")
    )
    fr = path.friction
    d = detect(CIRCLE, fr, control="displacement", value=r["dl_A"], dl_B=r["dl_B"], slip=slip, guess=r)
    assert d.friction_applied and d.verdict.clear, d.verdict.reasons
    assert d.pattern() == r.pattern
    if r.wall_mode is not None and r.wall_mode.value == slip:
        # sliding in the direction given: the same equilibrium, to the mesh's accuracy
        assert d["F_A"] == pytest.approx(r["F_A"], abs=FORCE_TOL * max(1.0, abs(r["F_A"])))
        t = [reg.tangential / reg.force for reg in d.regions]
        assert t == pytest.approx([fr.mu_wall * (1 if slip == "slide+" else -1)] * len(t), abs=1e-12)


def test_force_control_finds_the_length(paper_paths) -> None:
    """F_A given: the detection holds it, and the reference at the detected Delta_l has the same
    sequence and F_A within the tolerance; with friction, the Fig. 5 cycle's Delta_l at that F_A."""
    d = detect(CIRCLE, FRICTIONLESS, control="force", value=2.0)
    assert d["F_A"] == pytest.approx(2.0, abs=1e-10)
    eq = solve(vessel_circle(150.0, 0.8), d["dl"])
    assert d.label == _label(eq) == "left line"
    assert eq.f_a == pytest.approx(2.0, abs=FORCE_TOL * 2.0)
    path = paper_paths("fig5-push-mu0.5")
    lib = next(r for r in path.results if abs(r.value - 0.7) < 1e-9)  # loading, sliding forwards
    assert lib.wall_mode is WallMode.SLIDE_FWD
    fd = detect(CIRCLE, path.friction, control="force", value=0.7, slip="slide+")
    assert fd.friction_applied and fd.pattern() == lib.pattern
    # F_A holds to the friction stage's tolerance; Delta_l to what the mesh's F_A error makes of it
    # (1.5 % of F_A over dF_A/dDelta_l ~ 110 there)
    assert fd["F_A"] == pytest.approx(0.7, abs=1e-7)
    assert fd["dl"] == pytest.approx(lib["dl"], abs=2e-4)


# -- what the detection is for ---------------------------------------------------------------------------
GUESSED = [(CIRCLE, 0.15), (CIRCLE, -0.16), (STENOSIS, 0.149), (STENOSIS, -0.133)]


@pytest.mark.parametrize(
    ("channel", "dl"), GUESSED, ids=["circle-point", "circle-line", "stenosis-point", "stenosis-pull"]
)
def test_the_detection_starts_the_exact_nlp(channel, dl) -> None:
    """The exact NLP of the detected pattern, from the detection's guess, converges in a few Newton
    steps to a verified equilibrium whose values the detection had to the mesh's accuracy."""
    fr = Friction(0.0, 3.0)  # B holds beyond the paper's Delta_l_max
    d = detect(channel, fr, control="displacement", value=dl)
    r = solve_equilibrium(
        channel,
        fr,
        pattern=d.pattern(),
        control="displacement",
        value=dl,
        clamp_mode="stick",
        guess=d.guess(),
    )
    assert r.success
    assert [s[0] for s in r.solves] == ["newton"] and r.iterations <= 5
    for k in ("F_A", "Q_A", "M_A", "P_B", "Q_B"):
        assert d[k] == pytest.approx(r[k], abs=FORCE_TOL * max(1.0, abs(r["F_A"]))), k
    g, h = d.guess().values, d["s_B"] / d.elements
    assert g["s_C"] == pytest.approx(
        r["s_C"], abs=(POINT_TOL if d.regions[0].kind.value == "point" else LINE_END_TOL) * h
    )
    if d.regions[0].kind.value == "point":  # (a line's end force is spread by the mesh: only a start)
        assert g["R_C"] == pytest.approx(r["R_C"], abs=FORCE_TOL * max(1.0, r["R_C"]))


def test_the_mesh_problem_is_built_once_per_family() -> None:
    """Circles of other psi and eta share the problem (its parameters); another family is refused."""
    det = Detector(CIRCLE)
    a = det.detect(CIRCLE, FRICTIONLESS, control="displacement", value=0.1)
    other = CircularChannel.from_degrees(120.0, 0.7)
    b = det.detect(
        other, FRICTIONLESS, control="displacement", value=0.1, options=DetectorOptions(elements=a.elements)
    )
    assert list(det._meshes) == [a.elements] and b.label == "free"
    assert a.values != b.values
    with pytest.raises(ValueError, match="serves the channel family"):
        det.detect(STENOSIS, FRICTIONLESS, control="displacement", value=0.1)


def test_the_detection_is_a_record() -> None:
    """to_dict is JSON (the contacts as issue 16 lists them: wall, kind, s or s_from/s_to, force)."""
    d = detect(STENOSIS, FRICTIONLESS, control="displacement", value=0.18)
    rec = json.loads(json.dumps(d.to_dict()))
    assert rec["sequence"] == "left line, left point"
    line, point = rec["contacts"]
    assert (line["wall"], line["kind"], point["wall"], point["kind"]) == ("left", "line", "left", "point")
    assert line["s_from"] < line["s_to"] < point["s"]
    assert min(line["normal_force"], point["normal_force"]) == rec["verdict"]["min_force_kept"]
    # the exact NLP's names: region 0 as today's, region k >= 1 with the suffix _{k+1} (issue 16)
    g = d.guess().values
    assert g["s_C"] == line["s_from"] and g["s_D"] == line["s_to"] and g["s_C_2"] == point["s"]
    assert "s_D_2" not in g
    assert d.pattern() == Pattern.of([("outer", "line"), ("outer", "point")])


# -- inputs ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"control": "speed", "value": 0.1}, ValueError, "control must be one of"),
        ({"control": "displacement", "value": math.nan}, ValueError, "dl_A must be a finite"),
        ({"control": "displacement", "value": -1.0}, ValueError, "cannot reach from A to B"),
        (
            {"control": "displacement", "value": 0.1, "slip": WallMode.ROLL},
            ValueError,
            "slip must be 'slide\\+' or",
        ),
        ({"control": "displacement", "value": 0.1, "guess": {}}, TypeError, "guess must be a"),
        ({"control": "force", "value": 0.1, "length": -2.0}, ValueError, "length must lie in"),
    ],
)
def test_bad_inputs_are_refused(kwargs, error, match) -> None:
    with pytest.raises(error, match=match):
        detect(CIRCLE, FRICTIONLESS, **kwargs)


def test_bad_options_are_refused() -> None:
    with pytest.raises(ValueError, match=r"elements must be an integer in \[16, 4096\]"):
        DetectorOptions(elements=8)
    with pytest.raises(ValueError, match=r"refinements must be an integer in \[0, 4\]"):
        DetectorOptions(refinements=5)


def test_an_unreachable_force_says_so() -> None:
    """A pull of 1e9 on 48 elements: the solves towards the taut string AB fail, and the error says
    which force found no length."""
    with pytest.raises(DetectionError, match="gives F_A"):
        detect(
            CIRCLE,
            FRICTIONLESS,
            control="force",
            value=-1e9,
            options=DetectorOptions(elements=48, max_iter=200),
        )
