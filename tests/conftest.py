"""Shared fixtures: the paper's reference channel and friction sets (Liu & Chen 2012, Section 4)."""

from __future__ import annotations

import pytest

from elastica_nlp.model.inputs import CircularChannel, Friction


@pytest.fixture
def paper_channel() -> CircularChannel:
    """Section 4-5 channel: span angle psi = 150 deg, radius ratio eta = 0.8."""
    return CircularChannel.from_degrees(150.0, 0.8)


@pytest.fixture
def paper_friction() -> Friction:
    """Section 4-5 friction: wall mu_l = 0.5, clamp B mu_B = 1.0."""
    return Friction(mu_wall=0.5, mu_clamp=1.0)


@pytest.fixture
def frictionless() -> Friction:
    """Frictionless walls (mu_l = 0) with the paper's clamp B, mu_B = 1.0."""
    return Friction(mu_wall=0.0, mu_clamp=1.0)


# -- Cross-checks of the NLP against the shooting baseline -----------------------------------
# (tests/test_nlp_vs_shooting.py, tests/test_convergence.py). Imports are local so that the
# fixtures above stay importable on their own.


class PaperPaths:
    """Quasi-static paths on the paper's channel (psi = 150 deg, eta = 0.8, mu_B = 1),
    computed on first request and kept for the whole session (each takes 1-5 s).

    Call with a name of :attr:`SPECS`: ``(kind, mu_wall, keyword arguments)`` where kind is
    ``"push"``/``"pull"`` (:func:`load_unload`) or ``"sinusoid"`` (:func:`sinusoid`).
    """

    SPECS: dict[str, tuple[str, float, dict]] = {
        "fig5-push-mu0.5": ("push", 0.5, {"dF": 0.1}),
        "push-mu0": ("push", 0.0, {"dF": 0.1}),
        "pull-mu0": ("pull", 0.0, {"dF": 0.5}),
        "pull-mu0.5": ("pull", 0.5, {"dF": 0.5}),
        "sin-mu0": ("sinusoid", 0.0, {"amplitude": 0.3, "cycles": 1.0}),
        "sin-mu0.5": ("sinusoid", 0.5, {"amplitude": 0.3, "cycles": 1.0}),
    }

    def __init__(self) -> None:
        self._cache: dict = {}

    def __call__(self, name: str):
        from elastica_nlp import load_unload, sinusoid

        if name not in self._cache:
            kind, mu_wall, kw = self.SPECS[name]
            ch = CircularChannel.from_degrees(150.0, 0.8)
            fr = Friction(mu_wall=mu_wall, mu_clamp=1.0)
            if kind == "sinusoid":
                self._cache[name] = sinusoid(ch, fr, **kw)
            else:
                self._cache[name] = load_unload(ch, fr, direction=kind, **kw)
        return self._cache[name]


@pytest.fixture(scope="session")
def paper_paths() -> PaperPaths:
    """Session cache of the paper-channel paths, ``paper_paths("fig5-push-mu0.5")``."""
    return PaperPaths()


@pytest.fixture(scope="session")
def shoot_like():
    """``shoot_like(result, guess)``: re-solve an NLP :class:`StepResult` with the independent
    shooting baseline, with the same contact, wall, friction modes, control, input value and
    references (``result.reference``) as the NLP solve; ``guess`` is a dict of starting values."""
    from elastica_nlp.mechanics.shooting import shoot_like as run

    return run
