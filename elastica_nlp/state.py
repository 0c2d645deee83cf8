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

Floats are written with ``repr`` and so read back exactly; ``null`` in ``values`` marks a
quantity that does not apply to the pattern. The channel carries a ``kind`` so that other
channel shapes can be added without a new format.

Loading (:func:`result_from_state`) trusts nothing: the fields must all be there, the inputs
must be those of the caller (a ``ValueError`` names what differs), the vectors must have the
sizes of the pattern's NLP and be finite, and the equilibrium is verified again independently
(:mod:`elastica_nlp.verify`); a state that does not verify is refused.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ._validate import check_enum, check_instance, describe
from ._version import __version__
from .channels import Channel
from .inputs import Discretisation, Friction, SolverOptions, Wall
from .nlp import get_problem
from .patterns import ClampMode, Contact, Control, Pattern, WallMode

if TYPE_CHECKING:
    from .equilibrium import StepResult

__all__ = [
    "STATE_FORMAT",
    "CONVERGED",
    "state_inputs",
    "result_to_state",
    "result_from_state",
    "describe_diff",
]

STATE_FORMAT = "elastica_nlp.state/2"
#: Ipopt statuses of a converged solve (the verification decides whether it is an equilibrium)
#: statuses of a converged solve: Ipopt's, and Newton's on the square system (elastica_nlp.newton)
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level", "Newton_Converged")

_FIELDS = (
    "format", "package_version", "inputs", "pattern", "wall", "wall_mode", "clamp_mode", "value",
    "reference", "values", "status", "solves", "x", "lam_x", "lam_g",
)  # fmt: skip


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
    """The state dictionary of a result (JSON-ready; floats round-trip exactly)."""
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
    from .equilibrium import Reference, _assemble

    d = check_instance(
        "state", d, dict, f"a state saved with StepperState.to_dict(), format {STATE_FORMAT!r}"
    )
    if d.get("format") != STATE_FORMAT:
        raise ValueError(f"not an elastica_nlp state: format {d.get('format')!r}, expected {STATE_FORMAT!r}")
    missing = [k for k in _FIELDS if k not in d]
    if missing:
        raise ValueError(f"state lacks the field(s) {', '.join(missing)} (format {STATE_FORMAT})")
    if d["package_version"] != __version__:
        raise ValueError(
            f"state written by elastica_nlp {d['package_version']!r}, this is {__version__!r}: a path "
            "continued with another version could differ from one computed in a single run"
        )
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
    contact = check_enum("state pattern", d["pattern"], Contact)
    wall = None if d["wall"] is None else check_enum("state wall", d["wall"], Wall)
    pattern = Pattern(contact, wall)
    wall_mode = None if d["wall_mode"] is None else check_enum("state wall_mode", d["wall_mode"], WallMode)
    clamp_mode = check_enum("state clamp_mode", d["clamp_mode"], ClampMode)
    value = _number("value", d["value"])
    ref = d["reference"]
    if not isinstance(ref, dict) or set(ref) != {"slip", "dl_B"}:
        raise ValueError(f"state field 'reference' must hold slip and dl_B, got {ref!r}")
    reference = Reference(
        slip=_number("reference.slip", ref["slip"]), dl_B=_number("reference.dl_B", ref["dl_B"])
    )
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
    try:
        solves = [(str(a), int(b), str(c)) for a, b, c in d["solves"]]
    except (TypeError, ValueError):
        raise ValueError(
            f"state field 'solves' must hold [phase, iterations, status] triples, got {d['solves']!r:.120}"
        ) from None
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
