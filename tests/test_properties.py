"""Property-based tests over the whole parameter space (hypothesis).

psi in [90, 175] deg, eta in [0.5, 0.95], mu_l in [0, 1], mu_B in [0, 2], both directions,
sinusoids up to amplitude 0.5. Every run returns a verified answer where the mechanics has one;
an error is accepted only where it can say why no answer exists (or, for one documented
limitation, why it cannot be reached), and the error says it:

- ``unmodelled``: contact with both walls at once, or a second contact on one wall — patterns
  the model does not have (docs/model.md, "Known limitations");
- ``no_equilibrium``: a displacement input that asks, with B holding at every force, for a rod
  shorter than the taut string from A to B;
- ValueError for the degenerate mu_B = cot(psi/2) in displacement control (Delta_l_B is not
  determined);
- the reach of the uniform grid under very large tension: ``no_convergence`` at |F_A| above
  1000 in tension, whose message says where the clamp ratio stands against its limit.

Answers are checked against closed forms that the code under test does not use to produce them:
the threshold mu_B = cot(psi/2) for an immediate slip (the free rod's P_B/Q_B, docs/model.md,
"Clamp B friction"), the taut-string limit for "B holds at every force" (only possible in tension,
only above it), and B at its friction limit where it slips.

CI runs a bounded, derandomised number of examples; a longer run on demand:
``ELASTICA_HYPOTHESIS_PROFILE=long python -m pytest tests/test_properties.py``.
"""

from __future__ import annotations

import math
import os

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from elastica_nlp import CircularChannel, Friction, StepperError, max_insertion, sinusoid
from elastica_nlp.stepping.clamp_limit import tension_limit
from elastica_nlp.stepping.loading import clamp_ratio

settings.register_profile(
    "ci", max_examples=12, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile(
    "long", max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("ELASTICA_HYPOTHESIS_PROFILE", "ci"))

TOL = 1e-6  # the verification tolerance (SolverOptions.verify_tol)

psi_deg = st.floats(90.0, 175.0)
eta = st.floats(0.5, 0.95)
mu_l = st.floats(0.0, 1.0)
mu_B = st.floats(0.0, 2.0)
amplitude = st.floats(0.01, 0.5)
direction = st.sampled_from(["push", "pull"])


def assert_invariants(results):
    """Friction cone, no penetration, Delta_l = Delta_l_A - Delta_l_B, B still while stuck."""
    for r in results:
        assert r.success, r.message
        v, ver = r.values, r.verification
        assert ver.ok
        assert all(math.isfinite(v[k]) for k in ("F_A", "dl", "dl_A", "dl_B", "s_B", "P_B", "Q_B"))
        assert v["dl"] == pytest.approx(v["dl_A"] - v["dl_B"], abs=1e-12)
        assert ver.clearance_outer >= -TOL and ver.clearance_inner >= -TOL
        if r.clamp_mode.value == "stick":
            assert ver.margins["clamp_cone"] >= -TOL * max(1.0, abs(v["P_B"]) + abs(v["Q_B"]))
        if "wall_cone" in ver.margins:
            assert ver.margins["wall_cone"] >= -TOL
            assert ver.margins["normal_R_C"] >= -TOL
    for a, b in zip(results, results[1:], strict=False):
        if a.clamp_mode.value == "stick":
            # exactly still between stuck steps; the first slipping point, solved at the located
            # slip (to 1e-10 in the input, rigid-body rate 1), agrees to the verification tolerance
            still = 1e-12 if b.clamp_mode.value == "stick" else TOL
            assert abs(b.values["dl_B"] - a.values["dl_B"]) < still


def assert_documented(exc: StepperError, channel: CircularChannel, friction: Friction):
    """The error is one whose reason is known, and it says that reason."""
    msg = str(exc)
    assert exc.state.result.success
    assert_invariants(exc.results)
    if exc.kind == "unmodelled":
        assert "not modelled" in msg or "no modelled transition" in msg
        return
    if exc.kind == "no_equilibrium":
        assert "taut string" in msg and "no equilibrium exists" in msg
        assert friction.mu_clamp > tension_limit(channel).ratio
        return
    # the one accepted limitation: very large tension, beyond the uniform grid
    F = exc.state.result.values["F_A"]
    assert exc.kind == "no_convergence" and F < -1000.0, (exc.kind, F, msg)
    assert "tends to cot(alpha)" in msg or "taut string" in msg, msg


@pytest.mark.slow
@given(psi_deg, eta, mu_l, mu_B, amplitude)
@example(150.0, 0.8, 0.5, 1.0, 0.3)  # Fig. 7
@example(150.0, 0.8, 0.5, 0.0, 0.3)  # frictionless clamp through reversals
@example(90.0, 0.5, 0.0, 2.0, 0.5)  # retraction shorter than the taut string: no equilibrium
def test_sinusoid_anywhere_is_verified(psi, e, ml, mb, amp):
    ch = CircularChannel.from_degrees(psi, e)
    fr = Friction(ml, mb)
    if abs(mb * math.tan(ch.psi / 2) - 1.0) < 1e-9:
        # the documented degenerate case: the free rod sits exactly at the clamp's limit
        with pytest.raises(ValueError, match="degenerate"):
            sinusoid(ch, fr, amplitude=amp, cycles=1, steps_per_quarter=3)
        return
    try:
        path = sinusoid(ch, fr, amplitude=amp, cycles=1, steps_per_quarter=3)
    except StepperError as exc:
        assert_documented(exc, ch, fr)
        return
    assert_invariants(path.results)
    # the output never moves further than the input (lag); it moves only if B slipped
    for r in path.results:
        assert abs(r.values["dl_B"]) <= amp + 1e-9
    if all(r.clamp_mode.value == "stick" for r in path.results):
        assert max(abs(r.values["dl_B"]) for r in path.results) == 0.0


@pytest.mark.slow
@given(psi_deg, eta, mu_l, mu_B, direction)
@example(150.0, 0.7, 0.5, 1.0, "pull")  # slips beyond the old ceiling |F_A| = 50
@example(90.0, 0.5, 0.5, 1.5, "push")  # a fold of the force-controlled path
@example(90.0, 0.5, 0.0, 2.0, "pull")  # the chord clears the inner wall: B holds
@example(150.0, 0.8, 0.0, 2.0, "push")  # compression: slips
def test_max_insertion_anywhere(psi, e, ml, mb, d):
    """Delta_l_max, "B slips at once" or "B holds at every force", each where the mechanics says:
    B slips at once iff mu_B < cot(psi/2) (the free rod's P_B/Q_B); B can hold at every force
    only in tension and only above the taut-string limit of |P_B|/|Q_B|; where B slips it is at
    its friction limit there."""
    ch = CircularChannel.from_degrees(psi, e)
    fr = Friction(ml, mb)
    threshold = 1 / math.tan(ch.psi / 2)
    if abs(mb - threshold) < 1e-3:
        return  # too close to call at the solver's accuracy
    try:
        m = max_insertion(ch, fr, direction=d)
    except StepperError as exc:
        assert_documented(exc, ch, fr)
        return
    assert_invariants(m.path.results)
    assert (m.outcome == "slips_at_once") == (mb < threshold)
    assert m.reason
    if m.outcome == "holds":
        assert d == "pull" and mb > tension_limit(ch).ratio
        assert m.dl_max is None
        # (the unloaded start has P_B, Q_B at round-off: no ratio)
        assert all(clamp_ratio(r) < mb for r in m.path.results if r["F_A"] != 0.0)
    elif m.outcome == "slips":
        assert m.dl_max > 0 and m.contact_at_protrusion in ("point", "line", "none")
        assert math.copysign(1.0, m.F_max) == (1.0 if d == "push" else -1.0)
        assert clamp_ratio(m.path.results[-1]) == pytest.approx(mb, rel=1e-6)
        kinds = [ev.kind for ev in m.path.events]
        assert kinds[-1] == "max_force"
        assert kinds.count("fold") <= kinds.count("fold_landing") + 1
