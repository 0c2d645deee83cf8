"""The speed-ups keep the answers (issue 9): compiled code against the symbolic graph, the Newton
solves of the fixed active set against Ipopt on every pattern, the paper's values and transition
points unchanged, and a Newton root that does not verify is never used.

Timings live in scripts/benchmark.py, not here.
"""

from __future__ import annotations

import numpy as np
import pytest

from elastica_nlp import (
    CircularChannel,
    Discretisation,
    Friction,
    Pattern,
    SolverOptions,
    load_unload,
    max_insertion,
    sinusoid,
    solve_equilibrium,
)
from elastica_nlp.channels import EllipticChannel
from elastica_nlp.mechanics.compiled import interval_function
from elastica_nlp.mechanics.nlp import get_problem, make_interval

PSI150 = CircularChannel.from_degrees(150.0, 0.8)
FR = Friction(0.5, 1.0)
IPOPT = SolverOptions(newton=False)
PATTERNS = [Pattern.free(), Pattern.point("outer"), Pattern.point("inner"), Pattern.line("outer"),
            Pattern.line("inner")]  # fmt: skip


def test_compiled_interval_is_the_symbolic_one() -> None:
    """The C-compiled shooting interval and its Jacobian give the symbolic graph's numbers (to the
    last bits: same operations, compiled by gcc -O2 without fast-math)."""
    import casadi as ca

    sym, comp = make_interval(4), interval_function(4)
    rng = np.random.default_rng(0)
    X, n, h = ca.MX.sym("X", 4), ca.MX.sym("n", 2), ca.MX.sym("h")
    z = ca.vertcat(X, n, h)
    # the Jacobian through each: the compiled one asks the library for its generated "jac_" function
    jac = [ca.Function(f"j{k}", [X, n, h], [ca.jacobian(f(X, n, h), z)]) for k, f in enumerate((sym, comp))]
    for _ in range(20):
        args = (rng.standard_normal(4), rng.standard_normal(2), 0.2 * rng.random())
        a, b = np.asarray(sym(*args)).ravel(), np.asarray(comp(*args)).ravel()
        assert b == pytest.approx(a, rel=1e-14, abs=1e-15)
        assert np.asarray(jac[1](*args)) == pytest.approx(np.asarray(jac[0](*args)), rel=1e-13, abs=1e-14)


@pytest.mark.parametrize("channel", [PSI150, EllipticChannel(150.0, 0.8, 1.1)], ids=["circle", "ellipse"])
@pytest.mark.parametrize("pattern", PATTERNS, ids=str)
def test_mx_twin_has_the_nlp_equalities(channel, pattern) -> None:
    """The MX system Newton solves (one mapped, compiled call per segment) is the NLP's equality
    constraints, row for row."""
    import casadi as ca

    prob = get_problem(pattern, Discretisation(), channel)
    x, p, g = prob.equalities_mx()
    rows = np.flatnonzero(prob.lbg == prob.ubg).tolist()
    f_mx = ca.Function("mx", [x, p], [g])
    f_sx = ca.Function("sx", [prob.nlp["x"], prob.nlp["p"]], [prob.nlp["g"][rows]])
    rng = np.random.default_rng(1)
    pv = np.r_[channel.parameters(), 0.5, 1.0, 0.01, 0.002, 1e6, 1.0]
    for _ in range(3):
        xv = 0.3 * rng.standard_normal(prob.nx)
        a, b = np.asarray(f_mx(xv, pv)).ravel(), np.asarray(f_sx(xv, pv)).ravel()
        assert a == pytest.approx(b, rel=1e-13, abs=1e-13)


@pytest.fixture(scope="module")
def states() -> list:
    """One state of every (pattern, wall, wall mode, clamp mode) of the paper's Figs 5-7, computed
    with Ipopt only, with the state before it (the guess of the re-solve)."""
    paths = [
        load_unload(PSI150, FR, direction="push", dF=0.5, options=IPOPT),
        load_unload(PSI150, FR, direction="pull", dF=1.0, options=IPOPT),
        sinusoid(PSI150, FR, amplitude=0.3, cycles=1.0, steps_per_quarter=3, options=IPOPT),
    ]
    picked: dict[tuple, tuple] = {}
    for p in paths:
        for prev, r in zip(p.results, p.results[1:], strict=False):
            if prev.pattern != r.pattern:
                continue  # a warm start needs the same pattern
            key = (r.pattern, r.wall_mode, r.clamp_mode, r.control)
            picked.setdefault(key, (prev, r))
    return list(picked.values())


def test_newton_matches_ipopt_on_every_pattern(states) -> None:
    """Re-solved from the previous state of its path, by Newton on the square system and by Ipopt:
    the same equilibrium to 1e-10 in every variable (both solve to ~1e-12), verified."""
    kinds = {(r.pattern.contact.value, r.pattern.wall) for _, r in states}
    assert len(kinds) == 5 and {r.clamp_mode.value for _, r in states} >= {"stick", "slip+", "slip-"}
    for prev, r in states:
        a = r.solve_again(guess=prev, options=IPOPT)
        b = r.solve_again(guess=prev)
        assert b.solves[-1][0] == "newton" and b.status == "Newton_Converged", b.solves
        assert b.success and a.success
        assert np.max(np.abs(b._x - a._x)) <= 1e-10, r.label


@pytest.mark.slow
@pytest.mark.parametrize("direction", ["push", "pull"])
@pytest.mark.parametrize("mu_l", [0.0, 0.5])
def test_paper_values_and_transitions_unchanged(direction: str, mu_l: float) -> None:
    """Delta_l_max and every located transition of Figs 5-6, Newton against Ipopt only: to 1e-9."""
    fr = Friction(mu_l, 1.0)
    a = max_insertion(PSI150, fr, direction=direction, options=IPOPT)
    b = max_insertion(PSI150, fr, direction=direction)
    assert b.dl_max == pytest.approx(a.dl_max, abs=1e-9)
    assert [e.kind for e in b.path.events] == [e.kind for e in a.path.events]
    for ea, eb in zip(a.path.events, b.path.events, strict=True):
        assert eb.input == pytest.approx(ea.input, abs=1e-9)
    assert sum(s[0] == "newton" for r in b.path.results for s in r.solves) > 0.8 * len(b.path.results)


def test_unverified_newton_root_is_not_used(monkeypatch) -> None:
    """A rootfinder that returns garbage (here: a perturbed root, reported as converged) is caught by
    the independent verification and Ipopt gives the answer instead."""
    from elastica_nlp.mechanics import newton as newton_mod

    good = solve_equilibrium(PSI150, FR, pattern=Pattern.free(), control="force", value=0.1, options=IPOPT)
    real = newton_mod.SquareSystem.solve

    def garbage(self, x0, p, **kw):
        out = real(self, x0, p, **kw)
        out.x = out.x + 1e-3  # "converged", but not a root
        return out

    monkeypatch.setattr(newton_mod.SquareSystem, "solve", garbage)
    r = solve_equilibrium(PSI150, FR, pattern=Pattern.free(), control="force", value=0.1)
    assert [s[0] for s in r.solves] == ["newton", "polish"] and r.solves[0][2] == "Newton_Unverified"
    assert r.success and np.max(np.abs(r._x - good._x)) <= 1e-10


def test_failed_newton_falls_back_to_ipopt(monkeypatch) -> None:
    from elastica_nlp.mechanics import newton as newton_mod

    real = newton_mod.SquareSystem.solve
    monkeypatch.setattr(
        newton_mod.SquareSystem, "solve", lambda self, x0, p, **kw: real(self, x0, p, **{**kw, "max_iter": 0})
    )
    r = solve_equilibrium(PSI150, FR, pattern=Pattern.free(), control="force", value=0.1)
    assert [s[:1] + s[2:] for s in r.solves] == [("newton", "Newton_Failed"), ("polish", "Solve_Succeeded")]
    assert r.success
