"""Sensitivities against central finite differences of re-solved paths (elastica_nlp.studies.sensitivity).

Tolerance. Central differences with h = 1e-4 carry a truncation error h^2 |f'''| / 6 ~ 1e-9 |f'''| and
a round-off error of about delta / h, where delta is the accuracy of one re-solved answer: Newton to
1e-12 on the equations and every event located to 1e-10 in the input (brentq ``xtol``), so at most
~1e-10 / 1e-4 = 1e-6 in a derivative. The check is |IFT - FD| <= 1e-5 |FD| + 2e-6: loose enough for
both errors (the largest seen is 6e-5 on dF/d(eta) = 175.6, i.e. 3e-7 relative, a truncation error that
falls 100-fold from h = 1e-3), tight enough that a missing term (the moving slip point, a reference not
carried, the contact onset) fails it by orders of magnitude.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastica_nlp import (
    CircularChannel,
    Friction,
    displacement_history,
    max_insertion,
    sinusoid,
    sinusoid_input,
)
from elastica_nlp.channels import EllipticChannel
from elastica_nlp.studies.sensitivity import (
    SensitivityError,
    available_parameters,
    max_insertion_sensitivities,
    path_sensitivities,
    sensitivity_column_names,
    sensitivity_columns,
    sinusoid_sensitivities,
)

H = 1e-4


def _close(ift: float, fd: float) -> bool:
    return abs(ift - fd) <= 1e-5 * abs(fd) + 2e-6


def _circle(psi_deg=150.0, eta=0.8, mu_wall=0.5, mu_clamp=1.0):
    return CircularChannel(math.radians(psi_deg), eta), Friction(mu_wall, mu_clamp)


def _ellipse(psi_deg=150.0, eta=0.8, aspect=1.1, mu_wall=0.5, mu_clamp=1.0):
    return EllipticChannel(psi_deg, eta, aspect), Friction(mu_wall, mu_clamp)


def _shifted(base: dict, name: str, h: float) -> dict:
    kw = dict(base)
    kw[name] += h
    return kw


def _fd(make, base: dict, name: str, run, value) -> float:
    """Central difference of ``value(run(*make(**kw)))`` in the parameter ``name``."""
    plus = value(run(*make(**_shifted(base, name, H))))
    minus = value(run(*make(**_shifted(base, name, -H))))
    return (plus - minus) / (2 * H)


CASES = {
    # the paper's circle: Delta_l_max^(C) with a line contact at protrusion, and ^(T)
    "psi150-push-line": ({"psi_deg": 150.0, "mu_clamp": 1.0}, "push", "line"),
    "psi150-pull-line": ({"psi_deg": 150.0, "mu_clamp": 1.0}, "pull", "line"),
    # Section 6: psi = 165 deg, mu_B = 0.3 protrudes in point contact
    "psi165-push-point": ({"psi_deg": 165.0, "mu_clamp": 0.3}, "push", "point"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_max_insertion_matches_finite_differences(case):
    over, direction, contact = CASES[case]
    base = {"psi_deg": 150.0, "eta": 0.8, "mu_wall": 0.5, "mu_clamp": 1.0, **over}

    def run(ch, fr):
        return max_insertion(ch, fr, direction=direction)

    m = run(*_circle(**base))
    assert m.contact_at_protrusion == contact
    s = max_insertion_sensitivities(m, ("mu_wall", "mu_clamp", "eta", "psi_deg"))
    assert s.dl_max == m.dl_max and s.F_max == m.F_max
    for name in s.parameters:
        fd_dl = _fd(_circle, base, name, run, lambda m: m.dl_max)
        fd_F = _fd(_circle, base, name, run, lambda m: m.F_max)
        assert _close(s.d_dl_max[name], fd_dl), (name, s.d_dl_max[name], fd_dl)
        assert _close(s.d_F_max[name], fd_F), (name, s.d_F_max[name], fd_F)
    # the physics: more friction, more insertion; a wider gap (smaller eta), more insertion
    assert s.d_dl_max["mu_clamp"] > 0 and s.d_dl_max["mu_wall"] > 0 and s.d_dl_max["eta"] < 0


def test_psi_in_radians_and_degrees_agree(paper_channel, paper_friction):
    m = max_insertion(paper_channel, paper_friction, direction="push")
    s = max_insertion_sensitivities(m, ("psi", "psi_deg"))
    assert s.d_dl_max["psi_deg"] == pytest.approx(s.d_dl_max["psi"] * math.pi / 180, rel=1e-12)
    assert s.d_F_max["psi_deg"] == pytest.approx(s.d_F_max["psi"] * math.pi / 180, rel=1e-12)


@pytest.mark.slow
def test_ellipse_max_insertion_matches_finite_differences():
    base = {"psi_deg": 150.0, "eta": 0.8, "aspect": 1.1, "mu_wall": 0.5, "mu_clamp": 1.0}

    def run(ch, fr):
        return max_insertion(ch, fr, direction="push")

    m = run(*_ellipse(**base))
    assert "aspect" in available_parameters(m.path.channel)
    s = max_insertion_sensitivities(m, ("mu_wall", "mu_clamp", "aspect"))
    for name in s.parameters:
        fd_dl = _fd(_ellipse, base, name, run, lambda m: m.dl_max)
        fd_F = _fd(_ellipse, base, name, run, lambda m: m.F_max)
        assert _close(s.d_dl_max[name], fd_dl), (name, s.d_dl_max[name], fd_dl)
        assert _close(s.d_F_max[name], fd_F), (name, s.d_F_max[name], fd_F)


def _at(m, u):
    """The equilibrium of a maximal-insertion path at the force-grid value ``u``."""
    return next(r for r in m.path.results if r.value == u)


@pytest.mark.parametrize(
    "base, inputs",
    [
        # rolling point contact after the onset at F_A = 0.071: the slip it keeps is the touching
        # configuration's, whose input moves with the parameters
        ({"psi_deg": 165.0, "eta": 0.8, "mu_wall": 0.5, "mu_clamp": 0.3}, (0.1, 0.2)),
        # mu_l = 2: the contact rolls through point -> line (F_A = 3.77) up to F_A = 21.3 (two values of
        # the force grid 0.5 * 1.25^k)
        ({"psi_deg": 150.0, "eta": 0.8, "mu_wall": 2.0, "mu_clamp": 1.0}, (0.5 * 1.25**7, 0.5 * 1.25**11)),
    ],
)
def test_rolling_contact_carries_the_onset_slip(base, inputs):
    def run(ch, fr):
        return max_insertion(ch, fr, direction="push")

    m = run(*_circle(**base))
    for u in inputs:
        assert _at(m, u).wall_mode.value == "roll"
    hist = path_sensitivities(m.path, ("mu_wall", "eta", "psi_deg"), inputs=inputs)
    index = {float(u): i for i, u in enumerate(hist.inputs) if not hist.located[i]}
    for name in hist.parameters:
        fd_plus = run(*_circle(**_shifted(base, name, H)))
        fd_minus = run(*_circle(**_shifted(base, name, -H)))
        for u in inputs:
            fd = (_at(fd_plus, u).values["dl"] - _at(fd_minus, u).values["dl"]) / (2 * H)
            ift = hist.derivative("dl", name)[index[u]]
            assert _close(ift, fd), (name, u, ift, fd)
        # rolling: no slip at the wall, so the wall friction coefficient does not enter
        if name == "mu_wall":
            assert all(abs(hist.derivative("dl", name)[index[u]]) < 1e-12 for u in inputs)


def _sin(ch, fr, amplitude=0.3):
    return sinusoid(ch, fr, amplitude=amplitude, cycles=1.0, steps_per_quarter=4)


@pytest.mark.slow
def test_sinusoid_output_amplitudes_and_history_match_finite_differences():
    base = {"psi_deg": 150.0, "eta": 0.8, "mu_wall": 0.5, "mu_clamp": 1.0}
    p = _sin(*_circle(**base))
    s = sinusoid_sensitivities(p, ("mu_wall", "mu_clamp", "eta"))
    summary = p.summary()
    assert (s.output_top, s.output_valley) == (summary["output_top"], summary["output_valley"])
    prescribed = set(sinusoid_input(0.3, 1.0, 4).tolist())

    def at_samples(path):
        # the prescribed inputs, in order (a halved step after a transition is at another input)
        located = {id(e.result) for e in path.events}
        return [i for i, r in enumerate(path.results) if id(r) not in located and r.value in prescribed]

    samples = at_samples(p)
    assert np.all(np.isfinite(s.history.derivatives["F_A"][samples]))
    for name in s.parameters:
        plus, minus = _sin(*_circle(**_shifted(base, name, H))), _sin(*_circle(**_shifted(base, name, -H)))
        sp, sm = plus.summary(), minus.summary()
        fd_top = (sp["output_top"] - sm["output_top"]) / (2 * H)
        fd_valley = (sp["output_valley"] - sm["output_valley"]) / (2 * H)
        assert _close(s.d_output_top[name], fd_top), (name, s.d_output_top[name], fd_top)
        assert _close(s.d_output_valley[name], fd_valley), (name, s.d_output_valley[name], fd_valley)

        # every sample of the history: the k-th sample of one path is the k-th of the others
        rp = [plus.results[i] for i in at_samples(plus)]
        rm = [minus.results[i] for i in at_samples(minus)]
        assert len(rp) == len(rm) == len(samples)
        for k, i in enumerate(samples):
            for q in ("dl_B", "F_A"):
                fd = (rp[k].values[q] - rm[k].values[q]) / (2 * H)
                ift = s.history.derivative(q, name)[i]
                assert _close(ift, fd), (name, q, s.history.inputs[i], ift, fd)


def test_rigid_body_output_moves_against_the_maximal_insertion(paper_channel, paper_friction):
    # B slips at Delta_l = Delta_l_max^(C) and the rod then moves as a rigid body with the contact
    # sliding: Delta_l_B = Delta_l_A - Delta_l_max^(C), so d(top) = -d(Delta_l_max) exactly
    u = [0.0, 0.1, 0.2, 0.25, 0.2]
    p = displacement_history(paper_channel, paper_friction, u)
    with pytest.raises(SensitivityError, match="not known"):
        sinusoid_sensitivities(p, ("mu_wall", "mu_clamp"))  # the samples of a history must be given
    s = sinusoid_sensitivities(p, ("mu_wall", "mu_clamp", "eta"), inputs=u)
    m = max_insertion_sensitivities(max_insertion(paper_channel, paper_friction), s.parameters)
    assert s.output_top == pytest.approx(0.25 - m.dl_max, abs=1e-9)
    for name in s.parameters:
        assert s.d_output_top[name] == pytest.approx(-m.d_dl_max[name], rel=1e-7, abs=1e-10)


def test_output_never_moving_has_zero_sensitivity(paper_channel, paper_friction):
    # amplitude 0.1 is below the ~0.16 at which the output end first moves: B never slips
    p = _sin(paper_channel, paper_friction, amplitude=0.1)
    s = sinusoid_sensitivities(p, ("mu_wall", "mu_clamp"))
    assert s.output_top == 0.0 and s.output_valley == 0.0
    assert s.d_output_top == {"mu_wall": 0.0, "mu_clamp": 0.0}
    assert np.all(s.history.derivatives["dl_B"] == 0.0)


def test_no_maximal_insertion_has_no_derivative():
    ch, fr = _circle(psi_deg=120.0, mu_clamp=0.3)  # mu_B < cot(60 deg): B slips at once
    m = max_insertion(ch, fr, direction="push")
    assert m.outcome == "slips_at_once"
    with pytest.raises(ValueError, match="no Delta_l_max"):
        max_insertion_sensitivities(m)
    cols = sensitivity_columns(m, ("mu_wall", "eta"))
    assert list(cols) == sensitivity_column_names(("mu_wall", "eta"))
    assert list(cols) == ["d_dl_max_d_mu_wall", "d_dl_max_d_eta", "d_F_max_d_mu_wall", "d_F_max_d_eta"]
    assert all(v is None for v in cols.values())


def test_sweep_columns(paper_channel, paper_friction):
    m = max_insertion(paper_channel, paper_friction, direction="push")
    cols = sensitivity_columns(m)
    s = max_insertion_sensitivities(m)
    assert list(cols) == sensitivity_column_names()
    assert cols["d_dl_max_d_mu_clamp"] == s.d_dl_max["mu_clamp"]
    assert s.to_dict()["units"]["psi"] == "rad"


def test_parameter_names_are_checked(paper_channel, paper_friction):
    m = max_insertion(paper_channel, paper_friction, direction="push")
    with pytest.raises(ValueError, match="aspect"):
        max_insertion_sensitivities(m, ("aspect",))  # the circle has no aspect
    with pytest.raises(ValueError, match="mu_l"):
        max_insertion_sensitivities(m, ("mu_l",))
    with pytest.raises(ValueError, match="repeat"):
        max_insertion_sensitivities(m, ("eta", "eta"))
    with pytest.raises(TypeError):
        max_insertion_sensitivities(m, "eta")
    with pytest.raises(ValueError, match="errors"):
        sensitivity_columns(m, errors="ignore")
    assert issubclass(SensitivityError, RuntimeError)
