"""Saved equilibria: the state format, what a state belongs to, and its verification on load.

A state is one verified equilibrium with everything needed to continue a path from it bit for
bit: the primal-dual solution of its NLP, the contact pattern and friction modes, the rolling
references, and what it belongs to. As JSON (format ``elastica_nlp.state/2``)::

    {"format": "elastica_nlp.state/2", "package_version": "0.1.0",
     "inputs": {"channel": {"kind": "circular", "psi": 2.618, "eta": 0.8},
                "friction": {"mu_wall": 0.5, "mu_clamp": 1.0},
                "control": "force", "discretisation": {"nodes": 32, "substeps": 4}},
     "pattern": "point", "wall": "outer", "wall_mode": "roll", "clamp_mode": "stick",
     "value": 0.3, "reference": {"slip": ..., "dl_B": ...}, "values": {"M_A": ..., ...},
     "status": "Solve_Succeeded", "solves": [["polish", 3, "Solve_Succeeded"]],
     "x": [...], "lam_x": [...], "lam_g": [...]}

A pattern of two or more contact regions is written as format ``elastica_nlp.state/3``: the same
fields but ``pattern``, ``wall`` and ``wall_mode``, which ``regions`` (``[{"wall": "outer",
"kind": "point"}, ...]`` in order from A) and ``wall_modes`` (one per region) replace, and a
``reference`` of ``{"slips": [...], "dl_B": ...}`` (one rolling reference per region). Patterns of at
most one region are still written as state/2, so their files are those of before; both are read.

Floats are written with ``repr`` and so read back exactly; ``null`` in ``values`` marks a
quantity that does not apply to the pattern. The channel carries a ``kind`` so that other
channel shapes can be added without a new format.

Loading (:func:`result_from_state`) trusts nothing: the fields must all be there, the inputs
must be those of the caller (a ``ValueError`` names what differs), the vectors must have the
sizes of the pattern's NLP and be finite, the friction modes must be ones the solver gives the
pattern and control, every number in ``values`` must be the one the solution vector ``x`` gives
(recomputed as the solver does, bit for bit: ``dl = dl_A - dl_B``, ``mu = T_C / R_C``, ...), and
the equilibrium is verified again independently (:mod:`elastica_nlp.mechanics.verify`); a state that does
not verify is refused. What cannot be recomputed without solving again is only checked for its
type: the multipliers ``lam_x``, ``lam_g`` (they warm-start the next solve), the branch tangent, the
solver's ``status`` and ``solves`` (its iteration counts).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .._validate import check_enum, check_instance, describe
from .._version import __version__
from ..channels import Channel
from ..files.datafile import key_difference
from ..model.inputs import Discretisation, Friction, SolverOptions, Wall
from .builder import region_suffix
from .nlp import get_problem
from .patterns import ClampMode, Contact, Control, Pattern, Region, WallMode

if TYPE_CHECKING:
    from .equilibrium import StepResult

__all__ = [
    "STATE_FORMAT",
    "SEQUENCE_FORMAT",
    "CONVERGED",
    "state_inputs",
    "result_to_state",
    "result_from_state",
    "describe_diff",
]

STATE_FORMAT = "elastica_nlp.state/2"
#: the format of a state whose pattern has two or more contact regions
SEQUENCE_FORMAT = "elastica_nlp.state/3"
#: Ipopt statuses of a converged solve (the verification decides whether it is an equilibrium)
#: statuses of a converged solve: Ipopt's, and Newton's on the square system (elastica_nlp.mechanics.newton)
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level", "Newton_Converged")

_FIELDS = (
    "format", "package_version", "inputs", "pattern", "wall", "wall_mode", "clamp_mode", "value",
    "reference", "values", "status", "solves", "x", "lam_x", "lam_g",
)  # fmt: skip
_SEQUENCE_FIELDS = tuple(k for k in _FIELDS if k not in ("pattern", "wall", "wall_mode")) + (
    "regions",
    "wall_modes",
)


def _a(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"


_INPUT_FIELDS = ("channel", "friction", "control", "discretisation")


def state_inputs(channel: Channel, friction: Friction, control: Control, disc: Discretisation) -> dict:
    """What a state belongs to, as written in its ``inputs`` field."""
    return {
        "channel": channel.identity(),
        "friction": friction.to_dict(),
        "control": Control(control).value,
        "discretisation": disc.to_dict(),
    }


def describe_diff(what: str, saved: dict, here: dict) -> str:
    """'eta 0.8 in the state, 0.7 here; ...' for the keys of two flat dicts that differ."""
    keys = sorted(set(saved) | set(here))
    parts = [f"{k} {saved.get(k, 'missing')!r} in the {what}, {here.get(k, 'missing')!r} here" for k in keys
             if saved.get(k, None) != here.get(k, None) or (k in saved) != (k in here)]  # fmt: skip
    return "; ".join(parts)


def _floats(v: np.ndarray | None) -> list[float]:
    return [float(a) for a in v] if v is not None else []


def result_to_state(r: StepResult) -> dict:
    """The state dictionary of a result (JSON-ready; floats round-trip exactly): format state/2 for
    a pattern of at most one region, state/3 for more."""
    d = _state_fields(r)
    if len(r.pattern.regions) > 1:
        for k in ("pattern", "wall", "wall_mode"):
            d.pop(k)
        d["format"] = SEQUENCE_FORMAT
        d["regions"] = [region.to_dict() for region in r.pattern.regions]
        d["wall_modes"] = [m.value for m in r.wall_modes]
        d["reference"] = {"slips": list(r.reference.slips), "dl_B": r.reference.dl_B}
    return d


def _state_fields(r: StepResult) -> dict:
    return {
        "format": STATE_FORMAT,
        "package_version": __version__,
        "inputs": state_inputs(r.channel, r.friction, r.control, r.discretisation),
        "pattern": r.pattern.contact.value,
        "wall": None if r.pattern.wall is None else r.pattern.wall.value,
        "wall_mode": None if r.wall_mode is None else r.wall_mode.value,
        "clamp_mode": r.clamp_mode.value,
        "value": r.value,
        "reference": {"slip": r.reference.slip, "dl_B": r.reference.dl_B},
        "values": {k: (None if math.isnan(v) else v) for k, v in r.values.items()},
        "status": r.status,
        "solves": [list(s) for s in r.solves],
        "x": _floats(r._x),
        "lam_x": _floats(r._lam_x),
        "lam_g": _floats(r._lam_g),
        # the branch tangent of a Newton solve (the next step's predictor): a resumed path starts its
        # next solve where the uninterrupted one would, so it reproduces it bit for bit
        "tangent": None if r._tangent is None else _floats(r._tangent),
        "tangent_fixed": None
        if r._tangent_key is None
        else np.flatnonzero(np.frombuffer(r._tangent_key, dtype=bool)).tolist(),
        "tangent_exact": r._tangent_exact,
    }


def _vector(name: str, data: object, size: int, label: str) -> np.ndarray:
    if not isinstance(data, list) or not all(
        isinstance(a, (int, float)) and not isinstance(a, bool) for a in data
    ):
        raise ValueError(f"state field {name!r} must be a list of numbers, got {describe(data)}")
    v = np.array(data, dtype=float)
    if v.shape != (size,):
        raise ValueError(f"state field {name!r} has {v.size} entries, the {label} problem needs {size}")
    if not np.all(np.isfinite(v)):
        bad = int(np.count_nonzero(~np.isfinite(v)))
        raise ValueError(f"state field {name!r} holds {bad} non-finite number(s) (NaN or infinity)")
    return v


def _number(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"state field {name!r} must be a finite number, got {value!r}")
    return float(value)


def _check_modes(pattern: Pattern, control: Control, wall_mode, clamp_mode: ClampMode):
    """The friction modes :func:`~elastica_nlp.solve_equilibrium` gives a pattern and control: a wall
    mode exactly when there is a wall contact (one per region), B stuck under force control."""
    if isinstance(wall_mode, tuple):
        if len(wall_mode) != len(pattern.regions) or any(m is None for m in wall_mode):
            raise ValueError(
                f"state has {len(wall_mode)} wall mode(s) for {len(pattern.regions)} contact regions: "
                "each region has one"
            )
    elif (wall_mode is None) != (pattern.contact is Contact.NONE):
        raise ValueError(
            f"state has wall_mode {None if wall_mode is None else wall_mode.value!r} with the "
            f"{pattern.contact.value!r} pattern: a wall mode belongs to a wall contact, and only to one"
        )
    if control is Control.FORCE and clamp_mode is not ClampMode.STICK:
        raise ValueError(f"state has clamp_mode {clamp_mode.value!r} under force control (B held stuck)")


def derived_values(prob, channel: Channel, friction: Friction, reference, x: np.ndarray) -> dict[str, float]:
    """The ``values`` of a solution ``x`` of ``prob``, computed as the solver computes them for its
    result (:func:`elastica_nlp.mechanics.equilibrium.solve_equilibrium`): the NLP's outputs, ``dl = dl_A
    - dl_B``
    and, for a point contact, ``mu = T_C / R_C``. nan where a quantity does not apply.

    The outputs depend on ``x``, the channel's parameters and the reference Delta_l_B only (not on the
    complementarity relaxation or the sign of Q_B the solve used: tests/test_integrity.py checks
    this on every pattern), so they are recomputed bit for bit from what a state records.
    """
    from .equilibrium import _parameters

    v = prob.evaluate(x, _parameters(prob, channel, friction, reference, 1.0))
    v["dl"] = v["dl_A"] - v["dl_B"]
    return prob.pattern.finish_values(v)


def _same(a: float, b: float) -> bool:
    """Equal bit for bit (nan equal to nan; 0.0 and -0.0 different)."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


def _check_values(prob, channel: Channel, friction: Friction, reference, x: np.ndarray, v: dict) -> None:
    """Every number of ``values`` is the one ``x`` gives (``null`` where it gives nan)."""
    here = derived_values(prob, channel, friction, reference, x)
    if set(v) != set(here):
        raise ValueError(
            f"state field 'values' must hold the solver's quantities ({key_difference(v, here)})"
        )
    for k, want in here.items():
        if not _same(v[k], want):
            got = None if math.isnan(v[k]) else v[k]
            raise ValueError(
                f"state field 'values.{k}' = {got!r} is not the {None if math.isnan(want) else want!r} its "
                f"solution vector x gives{' (dl = dl_A - dl_B)' if k == 'dl' else ''}"
            )


def _check_frictionless(friction: Friction, pattern: Pattern, wall_mode, clamp_mode, v: dict) -> None:
    """Without friction the solver labels a slip by its direction (one problem for both): the label
    must be that of the solution's own slip."""
    if pattern.regions and friction.mu_wall == 0.0:
        modes = wall_mode if isinstance(wall_mode, tuple) else (wall_mode,)
        for k, (want, got) in enumerate(zip(pattern.detect_wall_modes(v, friction), modes, strict=False)):
            if got is not want:
                d_p = v[f"d_p{region_suffix(k)}"]
                raise ValueError(
                    f"state wall_mode {got.value!r} on a frictionless wall: its slip d_p{region_suffix(k)} = "
                    f"{d_p!r} makes it {want.value!r}"
                )
    if clamp_mode is not ClampMode.STICK and friction.mu_clamp == 0.0:
        want_c = ClampMode.SLIP_OUT if v["b_p"] - v["b_m"] >= 0 else ClampMode.SLIP_IN
        if clamp_mode is not want_c:
            raise ValueError(
                f"state clamp_mode {clamp_mode.value!r} at a frictionless clamp: its motion b_p - b_m = "
                f"{v['b_p'] - v['b_m']!r} makes it {want_c.value!r}"
            )


#: the phases of a solve (elastica_nlp.mechanics.equilibrium.solve_equilibrium)
_PHASES = ("decide", "newton", "polish")


def _solves(data: object, status: str, lam_x: np.ndarray, lam_g: np.ndarray, tangent: object) -> list:
    """The solver's record of a state: [phase, iterations, status] triples, the last one's status the
    state's own. A Newton solve of the square system has no multipliers (they vanish: zero objective,
    nonsingular Jacobian) and is the only one with a branch tangent. The iteration counts themselves
    cannot be recomputed without solving again."""
    triples = data if isinstance(data, list) else []
    ok = len(triples) > 0 and all(
        isinstance(t, list) and len(t) == 3 and t[0] in _PHASES and type(t[1]) is int and t[1] >= -1
        and isinstance(t[2], str)
        for t in triples
    )  # fmt: skip
    if not ok:
        raise ValueError(
            "state field 'solves' must hold [phase, iterations, status] triples (phase one of "
            f"{', '.join(_PHASES)}), got {json_text(data)}"
        )
    solves = [(a, b, c) for a, b, c in triples]
    if solves[-1][2] != status:
        raise ValueError(f"state status {status!r} is not that of its last solve, {solves[-1][2]!r}")
    newton = status == "Newton_Converged"
    if newton and (np.any(lam_x != 0.0) or np.any(lam_g != 0.0)):
        raise ValueError("state of a Newton solve has multipliers lam_x, lam_g: the square system's are zero")
    if tangent is not None and not newton:
        raise ValueError(f"state of status {status!r} has a branch tangent: only a Newton solve has one")
    return solves


def json_text(value: object, n: int = 120) -> str:
    """``value`` as (at most ``n`` characters of) JSON, for messages."""
    import json

    return json.dumps(value)[:n]


def _single(d: dict) -> tuple:
    """Pattern, wall mode and references of a state/2."""
    from .equilibrium import Reference

    contact = check_enum("state pattern", d["pattern"], Contact)
    wall = None if d["wall"] is None else check_enum("state wall", d["wall"], Wall)
    pattern = Pattern(contact, wall)
    wall_mode = None if d["wall_mode"] is None else check_enum("state wall_mode", d["wall_mode"], WallMode)
    ref = d["reference"]
    if not isinstance(ref, dict) or set(ref) != {"slip", "dl_B"}:
        raise ValueError(f"state field 'reference' must hold slip and dl_B, got {ref!r}")
    reference = Reference(
        slip=_number("reference.slip", ref["slip"]), dl_B=_number("reference.dl_B", ref["dl_B"])
    )
    return pattern, wall_mode, reference


def _sequence(d: dict) -> tuple:
    """Pattern, wall modes and references of a state/3 (two or more regions)."""
    from .equilibrium import Reference

    regions, modes, ref = d["regions"], d["wall_modes"], d["reference"]
    ok = (
        isinstance(regions, list)
        and len(regions) >= 2
        and all(isinstance(r, dict) and set(r) == {"wall", "kind"} for r in regions)
    )
    if not ok:
        raise ValueError(
            f"state field 'regions' must list two or more {{wall, kind}} objects, got {json_text(regions)}"
        )
    pattern = Pattern.of(
        [Region(check_enum("state region wall", r["wall"], Wall), r["kind"]) for r in regions]
    )
    if not isinstance(modes, list) or len(modes) != len(regions):
        raise ValueError(f"state field 'wall_modes' must hold one mode per region, got {json_text(modes)}")
    wall_modes = tuple(check_enum(f"state wall_modes[{k}]", m, WallMode) for k, m in enumerate(modes))
    if not isinstance(ref, dict) or set(ref) != {"slips", "dl_B"} or not isinstance(ref["slips"], list):
        raise ValueError(f"state field 'reference' must hold slips (a list) and dl_B, got {json_text(ref)}")
    if len(ref["slips"]) != len(regions):
        raise ValueError(f"state field 'reference.slips' must hold one slip per region, got {json_text(ref)}")
    slips = tuple(_number(f"reference.slips[{k}]", s) for k, s in enumerate(ref["slips"]))
    return pattern, wall_modes, Reference(slips=slips, dl_B=_number("reference.dl_B", ref["dl_B"]))


def _inputs(d: dict, channel: Channel, friction: Friction, control: Control | None) -> tuple:
    """The control and discretisation of a state whose inputs must be the caller's (channel,
    friction, and control if given)."""
    inputs = d["inputs"]
    if not isinstance(inputs, dict) or [k for k in _INPUT_FIELDS if k not in inputs]:
        raise ValueError(f"state field 'inputs' must hold {', '.join(_INPUT_FIELDS)}, got {inputs!r:.120}")
    for key, here in (("channel", channel.identity()), ("friction", friction.to_dict())):
        if inputs[key] != here:
            saved = inputs[key] if isinstance(inputs[key], dict) else {"value": inputs[key]}
            if key == "channel" and saved.get("kind") != here.get("kind"):
                there, mine = str(saved.get("kind")), str(here.get("kind"))
                raise ValueError(
                    f"state belongs to another channel: {_a(there)} {there} channel in the state "
                    f"({saved.get('description', saved)}), {_a(mine)} {mine} one here"
                )
            raise ValueError(f"state belongs to another {key}: {describe_diff('state', saved, here)}")
    saved_control = check_enum("state control", inputs["control"], Control)
    if control is not None and saved_control is not control:
        raise ValueError(
            f"state belongs to {saved_control.value} control, this stepper uses {control.value} control"
        )
    dd = inputs["discretisation"]
    if not isinstance(dd, dict) or set(dd) != {"nodes", "substeps"}:
        raise ValueError(f"state field 'discretisation' must hold nodes and substeps, got {dd!r}")
    disc = Discretisation(**dd)
    return saved_control, disc


def result_from_state(
    d: object,
    channel: Channel,
    friction: Friction,
    options: SolverOptions | None = None,
    *,
    control: Control | None = None,
) -> StepResult:
    """Rebuild and re-verify the result saved by :func:`result_to_state`.

    Parameters
    ----------
    d : dict
        The state dictionary.
    channel, friction
        What the state must belong to.
    options : SolverOptions, optional
        Verification tolerance of the re-verification.
    control : Control, optional
        The control mode the state must have (any if None).

    Raises
    ------
    TypeError
        ``d`` is not a dictionary.
    ValueError
        A field is missing or malformed, the state belongs to other inputs, another format or
        another package version, or it does not verify as an equilibrium. The message names
        what is wrong.
    """
    from .equilibrium import _assemble

    d = check_instance(
        "state", d, dict, f"a state saved with StepperState.to_dict(), format {STATE_FORMAT!r}"
    )
    fmt = d.get("format")
    if fmt not in (STATE_FORMAT, SEQUENCE_FORMAT):
        raise ValueError(
            f"not an elastica_nlp state: format {fmt!r}, expected {STATE_FORMAT!r} or {SEQUENCE_FORMAT!r}"
        )
    missing = [k for k in (_FIELDS if fmt == STATE_FORMAT else _SEQUENCE_FIELDS) if k not in d]
    if missing:
        raise ValueError(f"state lacks the field(s) {', '.join(missing)} (format {fmt})")
    if d["package_version"] != __version__:
        raise ValueError(
            f"state written by elastica_nlp {d['package_version']!r}, this is {__version__!r}: a path "
            "continued with another version could differ from one computed in a single run"
        )
    saved_control, disc = _inputs(d, channel, friction, control)
    if fmt == STATE_FORMAT:
        pattern, wall_mode, reference = _single(d)
    else:
        pattern, wall_mode, reference = _sequence(d)
    clamp_mode = check_enum("state clamp_mode", d["clamp_mode"], ClampMode)
    value = _number("value", d["value"])
    values = d["values"]
    if not isinstance(values, dict):
        raise ValueError(f"state field 'values' must be an object, got {describe(values)}")
    v: dict[str, float] = {}
    for k, val in values.items():
        # null: the quantity does not apply to this pattern; anything else must be a finite number
        v[k] = math.nan if val is None else _number(f"values.{k}", val)
    if not isinstance(d["status"], str) or not isinstance(d["solves"], list):
        raise ValueError("state fields 'status' (text) and 'solves' (list) are malformed")
    prob = get_problem(pattern, disc, channel)
    label = f"{pattern.label} ({disc.nodes} x {disc.substeps})"
    x = _vector("x", d["x"], prob.nx, label)
    lam_x = _vector("lam_x", d["lam_x"], prob.nx, label)
    lam_g = _vector("lam_g", d["lam_g"], prob.lbg.size, label)
    key = "F_A" if saved_control is Control.FORCE else "dl_A"
    if v.get(key) != value:
        raise ValueError(f"state input value {value!r} differs from its {key} = {v.get(key)!r}")
    _check_modes(pattern, saved_control, wall_mode, clamp_mode)
    _check_values(prob, channel, friction, reference, x, v)
    _check_frictionless(friction, pattern, wall_mode, clamp_mode, v)
    solves = _solves(d["solves"], d["status"], lam_x, lam_g, d.get("tangent"))
    r = _assemble(
        prob, channel, friction, saved_control, value, wall_mode, clamp_mode, reference, v, x, lam_x, lam_g,
        d["status"] in CONVERGED, d["status"], solves, options or SolverOptions(),
    )  # fmt: skip
    if not r.success:
        raise ValueError(f"state does not verify as an equilibrium of its inputs: {r.message}")
    if d.get("tangent") is not None:
        r._tangent = _vector("tangent", d["tangent"], prob.nx, label)
        fixed = np.zeros(prob.nx, dtype=bool)
        idx = d.get("tangent_fixed")
        if not isinstance(idx, list) or not all(isinstance(i, int) and 0 <= i < prob.nx for i in idx):
            raise ValueError(f"state field 'tangent_fixed' must list variable indices, got {idx!r:.80}")
        fixed[idx] = True
        r._tangent_key = fixed.tobytes()
        exact = d.get("tangent_exact", True)  # states written before chord steps had exact tangents
        if not isinstance(exact, bool):
            raise ValueError(f"state field 'tangent_exact' must be true or false, got {exact!r:.80}")
        r._tangent_exact = exact
    return r
