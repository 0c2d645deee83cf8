"""Property-based tests over the whole parameter space (hypothesis).

psi in [90, 175] deg, eta in [0.5, 0.95], mu_l in [0, 1], mu_B in [0, 2], amplitudes up to 0.5.
Every run returns only verified steps or raises the documented error (StepperError, whose
partial path is verified too); the invariants hold on every returned step.

CI runs a bounded, derandomised number of examples; a longer run on demand:
``ELASTICA_HYPOTHESIS_PROFILE=long python -m pytest tests/test_properties.py``.
"""

from __future__ import annotations

import math
import os

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from elastica_nlp import CircularChannel, Friction, StepperError, max_insertion, sinusoid

settings.register_profile(
    "ci", max_examples=6, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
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
            assert ver.margins["clamp_cone"] >= -TOL
        if "wall_cone" in ver.margins:
            assert ver.margins["wall_cone"] >= -TOL
            assert ver.margins["normal_R_C"] >= -TOL
    for a, b in zip(results, results[1:], strict=False):
        if a.clamp_mode.value == "stick":
            assert abs(b.values["dl_B"] - a.values["dl_B"]) < 1e-10


@pytest.mark.slow
@given(psi_deg, eta, mu_l, mu_B, amplitude)
def test_sinusoid_anywhere_is_verified_or_raises(psi, e, ml, mb, amp):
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
        assert exc.kind in {"failure", "no_convergence", "fold", "unmodelled", "chatter"}
        assert exc.state.result.success
        assert_invariants(exc.results)
        return
    assert_invariants(path.results)
    # the output never moves further than the input (lag) and moves at all only if B slipped
    for r in path.results:
        assert abs(r.values["dl_B"]) <= amp + 1e-9


@pytest.mark.slow
@given(psi_deg, eta, mu_l, mu_B)
def test_max_insertion_threshold_anywhere(psi, e, ml, mb):
    """Delta_l_max exists iff mu_B exceeds cot(psi/2) (the free state's P_B/Q_B, DESIGN.md)."""
    ch = CircularChannel.from_degrees(psi, e)
    threshold = 1 / math.tan(ch.psi / 2)
    if abs(mb - threshold) < 1e-3:
        return  # too close to call at the solver's accuracy
    try:
        m = max_insertion(ch, Friction(ml, mb), direction="push")
    except StepperError as exc:
        assert exc.state.result.success
        assert_invariants(exc.results)
        return
    assert_invariants(m.path.results)
    assert (m.dl_max is None) == (mb < threshold)
    if m.dl_max is not None:
        assert m.dl_max > 0 and m.contact_at_protrusion in ("point", "line", "none")
