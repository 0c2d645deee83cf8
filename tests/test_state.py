"""Saved states are checked on load (issue 7, item 4): a state records what it belongs to and
Stepper.resume refuses, with a message naming what differs, any state that is incomplete, not
finite, from other inputs, or no longer an equilibrium."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

from elastica_nlp import CircularChannel, Discretisation, Friction, Stepper, __version__
from elastica_nlp.mechanics.state import STATE_FORMAT

CH = CircularChannel.from_degrees(150.0, 0.8)
FR = Friction(0.5, 1.0)


@pytest.fixture(scope="module")
def saved():
    """A rolling point contact on the outer wall at F_A = 0.25, saved as JSON."""
    st = Stepper(CH, FR, control="force")
    out = st.step(st.init(0.0), 0.25)
    assert out.state.result.pattern.contact.value == "point"
    return json.loads(json.dumps(out.state.to_dict()))


def test_state_records_what_it_belongs_to(saved):
    assert saved["format"] == STATE_FORMAT
    assert saved["package_version"] == __version__
    assert saved["inputs"] == {
        "channel": {"kind": "circular", "psi": CH.psi, "eta": 0.8},
        "friction": {"mu_wall": 0.5, "mu_clamp": 1.0},
        "control": "force",
        "discretisation": {"nodes": 32, "substeps": 4},
    }


def test_resume_round_trip_is_exact_and_continues(saved):
    st = Stepper(CH, FR, control="force")
    state = st.resume(copy.deepcopy(saved))
    assert state.result.success
    assert json.loads(json.dumps(state.to_dict())) == saved  # every float back exactly
    assert st.step(state, 0.3).state.result.success


@pytest.mark.parametrize(
    "stepper, match",
    [
        (Stepper(CircularChannel.from_degrees(140.0, 0.8), FR, control="force"), r"another channel: psi "),
        (
            Stepper(CircularChannel.from_degrees(150.0, 0.7), FR, control="force"),
            r"another channel: eta 0\.8",
        ),
        (Stepper(CH, Friction(0.3, 1.0), control="force"), r"another friction: mu_wall 0\.5 in the state"),
        (Stepper(CH, Friction(0.5, 2.0), control="force"), r"another friction: mu_clamp"),
        (
            Stepper(CH, FR, control="displacement"),
            r"belongs to force control, this stepper uses displacement",
        ),
        (Stepper(CH, FR, control="force", discretisation=Discretisation(24)), r"32 x 4 grid"),
        (Stepper(CH, FR, control="force", discretisation=Discretisation(32, 2)), r"32 x 4 grid"),
    ],
)
def test_resume_refuses_a_state_of_other_inputs(saved, stepper, match):
    with pytest.raises(ValueError, match=match):
        stepper.resume(copy.deepcopy(saved))


def _edit(saved, path, value):
    d = copy.deepcopy(saved)
    *head, last = path
    target = d
    for k in head:
        target = target[k]
    if value is KeyError:
        del target[last]
    else:
        target[last] = value
    return d


@pytest.mark.parametrize(
    "path, value, match",
    [
        (("x", 5), math.nan, r"field 'x' holds 1 non-finite"),
        (("lam_g", 0), math.inf, r"field 'lam_g' holds 1 non-finite"),
        (
            ("x",),
            [0.0] * 7,
            r"field 'x' has 7 entries, the point contact, outer wall \(32 x 4\) problem needs",
        ),
        (("values", "M_A"), math.nan, r"values\.M_A' must be a finite number"),
        (("values", "F_A"), 0.2, r"input value 0\.25 differs from its F_A"),
        (("value",), None, r"field 'value' must be a finite number"),
        (("x",), KeyError, r"lacks the field\(s\) x "),
        (("inputs",), KeyError, r"lacks the field\(s\) inputs"),
        (("reference", "slip"), KeyError, r"'reference' must hold slip and dl_B"),
        (("format",), "elastica_nlp.state/1", r"format 'elastica_nlp.state/1', expected"),
        (("package_version",), "0.0.1", r"written by elastica_nlp '0\.0\.1'"),
        (("pattern",), "dot", r"state pattern must be one of"),
        (("clamp_mode",), "slip+", r"clamp_mode 'slip\+' under force control"),
        (("wall_mode",), None, r"wall_mode None with the 'point' pattern"),
        (("wall_mode",), "slide+", r"does not verify as an equilibrium"),
        (("values", "dl"), 0.0, r"'values\.dl' = 0\.0 is not the .* its solution vector x gives \(dl = dl_A"),
        (("values", "extra"), 1.0, r"'values' must hold the solver's quantities \(unexpected extra\)"),
        (("inputs", "channel"), {"kind": "ellipse", "psi": 1.0}, r"another channel: an ellipse channel"),
    ],
)
def test_resume_refuses_a_damaged_state(saved, path, value, match):
    with pytest.raises(ValueError, match=match):
        Stepper(CH, FR, control="force").resume(_edit(saved, path, value))


def test_resume_refuses_a_state_that_is_no_equilibrium(saved):
    """A changed value is not the one the solution vector gives; a changed solution vector with its
    values computed again from it still fails the independent re-verification."""
    from elastica_nlp.mechanics.equilibrium import Reference
    from elastica_nlp.mechanics.nlp import get_problem
    from elastica_nlp.mechanics.patterns import Pattern
    from elastica_nlp.mechanics.state import derived_values

    d = copy.deepcopy(saved)
    d["values"]["M_A"] += 1e-3
    with pytest.raises(ValueError, match=r"'values\.M_A' = .* is not the .* its solution vector x gives"):
        Stepper(CH, FR, control="force").resume(d)
    d = copy.deepcopy(saved)
    prob = get_problem(Pattern.point("outer"), Discretisation(), CH)
    x = np.array(d["x"])
    x[prob.index("M_A")] += 1e-3
    v = derived_values(prob, CH, FR, Reference(**d["reference"]), x)
    d["x"], d["values"] = x.tolist(), {k: None if math.isnan(a) else a for k, a in v.items()}
    with pytest.raises(ValueError, match="does not verify as an equilibrium"):
        Stepper(CH, FR, control="force").resume(d)


def test_resume_accepts_a_refined_grid(saved):
    """A state on a grid the stepper's own refinement reaches (64 = 2 x 32) is taken, and the
    stepper continues on it."""
    st64 = Stepper(CH, FR, control="force", discretisation=Discretisation(64))
    fine = st64.step(st64.init(0.0), 0.25).state.to_dict()
    st = Stepper(CH, FR, control="force")
    state = st.resume(fine)
    assert st.disc == Discretisation(64) and state.result.success
    with pytest.raises(ValueError, match="grid"):
        Stepper(CH, FR, control="force", discretisation=Discretisation(8)).resume(fine)  # 64 > 4 x 8


def test_a_state_of_another_channel_shape_is_refused():
    """The channel is recorded by kind and parameters: an ellipse's state is not the circle's, nor
    that of an ellipse of another aspect ratio, and it resumes on its own channel."""
    from elastica_nlp.channels import EllipticChannel

    ell = EllipticChannel(150.0, 0.8, 1.1)
    st = Stepper(ell, FR, control="force")
    s = json.loads(json.dumps(st.step(st.init(0.0), 0.1).state.to_dict()))
    assert s["inputs"]["channel"] == ell.identity()
    assert s["inputs"]["channel"]["description"] == {
        "kind": "elliptic",
        "psi_deg": 150.0,
        "eta": 0.8,
        "aspect": 1.1,
    }
    with pytest.raises(
        ValueError, match=r"another channel: an elliptic channel in the state .*, a circular one here"
    ):
        Stepper(CH, FR, control="force").resume(copy.deepcopy(s))
    with pytest.raises(ValueError, match=r"another channel: .*1\.1"):
        Stepper(EllipticChannel(150.0, 0.8, 1.2), FR, control="force").resume(copy.deepcopy(s))
    assert Stepper(ell, FR, control="force").resume(copy.deepcopy(s)).result.success
