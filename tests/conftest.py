"""Shared fixtures: the paper's reference channel and friction sets (Liu & Chen 2012, Section 4)."""

from __future__ import annotations

import pytest

from elastica_nlp.inputs import CircularChannel, Friction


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
