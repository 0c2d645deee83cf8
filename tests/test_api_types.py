"""Argument types at every public entry point (issue 7, item 6).

A dict or a string where an input object is expected is a TypeError that names the parameter,
what it received and what it expected (not an AttributeError deep inside); a falsy stand-in
such as ``options={}`` is not taken for "no options"; numpy integer and float scalars are
accepted wherever Python numbers are.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from elastica_nlp import (
    CircularChannel,
    Discretisation,
    Friction,
    Pattern,
    PhysicalSetup,
    SolverOptions,
    Stepper,
    displacement_history,
    load_unload,
    max_insertion,
    sinusoid,
    sinusoid_input,
    solve_equilibrium,
)
from elastica_nlp.mechanics.shooting import shoot
from elastica_nlp.plots.plotting import plot_cycle, plot_sinusoid
from elastica_nlp.studies.sweep import grid_cases, sweep_max_insertion

CH = CircularChannel.from_degrees(150.0, 0.8)
FR = Friction(0.5, 1.0)
CH_DICT = {"psi": 2.6, "eta": 0.8}
FR_DICT = {"mu_wall": 0.5, "mu_clamp": 1.0}


def _solve(**kw):
    args = dict(pattern=Pattern.free(), control="force", value=0.1)
    args.update(kw)
    ch, fr = args.pop("channel", CH), args.pop("friction", FR)
    return solve_equilibrium(ch, fr, **args)


def _stepper(**kw):
    ch, fr = kw.pop("channel", CH), kw.pop("friction", FR)
    kw.setdefault("control", "force")
    return Stepper(ch, fr, **kw)


# (call, parameter name, expected class named in the message)
WRONG_TYPES = [
    (lambda: _solve(channel=CH_DICT), "channel", "CircularChannel"),
    (lambda: _solve(channel="psi=150"), "channel", "CircularChannel"),
    (lambda: _solve(friction=FR_DICT), "friction", "Friction"),
    (lambda: _solve(pattern="free"), "pattern", "Pattern"),
    (lambda: _solve(pattern={"contact": "none"}), "pattern", "Pattern"),
    (lambda: _solve(discretisation={"nodes": 16}), "discretisation", "Discretisation"),
    (lambda: _solve(options={}), "options", "SolverOptions"),
    (lambda: _solve(options={"tol": 1e-8}), "options", "SolverOptions"),
    (lambda: _solve(reference={"slip": 0.0}), "reference", "Reference"),
    (lambda: _solve(guess=[1, 2]), "guess", "StepResult"),
    (lambda: _solve(raise_on_failure="no"), "raise_on_failure", "True or False"),
    (lambda: _stepper(channel=CH_DICT), "channel", "CircularChannel"),
    (lambda: _stepper(friction="0.5"), "friction", "Friction"),
    (lambda: _stepper(options={}), "options", "SolverOptions"),
    (lambda: _stepper(discretisation=32), "discretisation", "Discretisation"),
    (lambda: _stepper().step({"input": 0.0}, 0.1), "state", "StepperState"),
    (lambda: _stepper().resume("state.json"), "state", "dict"),
    (lambda: load_unload(CH_DICT, FR), "channel", "CircularChannel"),
    (lambda: load_unload(CH, FR, options={}), "options", "SolverOptions"),
    (lambda: load_unload(CH, FR, progress="yes"), "progress", "callable"),
    (lambda: max_insertion(CH, FR_DICT), "friction", "Friction"),
    (lambda: max_insertion(CH, FR, discretisation={"nodes": 8}), "discretisation", "Discretisation"),
    (lambda: max_insertion(CH, FR, options=SolverOptions, dF=0.1), "options", "SolverOptions"),
    (lambda: max_insertion(CH, FR, progress=print, checkpoint=3), "checkpoint", "file path"),
    (lambda: displacement_history(CH, FR, "0.1,0.2"), "dl_A", "sequence"),
    (lambda: displacement_history(CH, FR, [0.1], state={"x": []}), "state", "StepperState"),
    (lambda: displacement_history(CH, FR, [0.1], on_step=1), "on_step", "callable"),
    (lambda: sinusoid("150", FR), "channel", "CircularChannel"),
    (lambda: sweep_max_insertion({"psi_deg": 150}), "cases", "list of dicts"),
    (lambda: sweep_max_insertion(["psi_deg=150"]), "cases[0]", "dict"),
    (lambda: grid_cases(psi_deg=150.0), "psi_deg", "iterable"),
    (lambda: plot_cycle({"results": []}, "x.png"), "paths", "Path"),
    (lambda: plot_sinusoid("path", "x.png", amplitude=0.3), "path", "Path"),
    (lambda: shoot(CH_DICT, FR, contact="none", control="force", value=0.1), "channel", "CircularChannel"),
]


@pytest.mark.parametrize(
    "call, name, expected", WRONG_TYPES, ids=[f"{w[1]}-{i}" for i, w in enumerate(WRONG_TYPES)]
)
def test_wrong_type_is_a_clear_type_error(call, name, expected):
    with pytest.raises(TypeError) as exc:
        call()
    msg = str(exc.value)
    assert msg.startswith(f"{name} must be"), msg
    assert expected in msg, msg
    assert "got " in msg  # what was received


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: _solve(control="forse"), r"^control must be one of 'force', 'displacement', got 'forse'"),
        (lambda: _solve(wall_mode="rolling"), r"^wall_mode must be one of 'roll', 'slide\+', 'slide-'"),
        (lambda: Pattern("dot", "outer"), r"^contact must be one of 'none', 'point', 'line', got 'dot'"),
        (lambda: Pattern.point("left"), r"^wall must be one of 'outer', 'inner', got 'left'"),
        (lambda: _stepper(control=1), r"^control must be one of"),
        (lambda: load_unload(CH, FR, direction=1), r"^direction must be 'push'"),
        (lambda: sweep_max_insertion([], workers=2.0), r"^workers must be an integer"),
        (lambda: Discretisation(nodes=np.float64(32.0)), r"^nodes must be an integer"),
        (lambda: Discretisation(nodes=np.bool_(True)), r"^nodes must be an integer"),
        (lambda: sinusoid_input(0.3, 1.0, 3.0), r"^steps_per_quarter must be an integer"),
        (lambda: max_insertion(CH, FR, dF="0.1"), r"^dF must be a finite real number"),
    ],
)
def test_wrong_value_is_a_clear_value_error(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_numpy_scalars_are_accepted_as_python_numbers():
    d = Discretisation(nodes=np.int64(32), substeps=np.int32(4))
    assert d == Discretisation(32, 4) and type(d.nodes) is int and type(d.substeps) is int
    o = SolverOptions(tol=np.float64(1e-10), max_iter=np.int64(50), print_level=np.int8(0))
    assert (type(o.tol), type(o.max_iter), type(o.print_level)) == (float, int, int)
    ch = CircularChannel.from_degrees(np.float64(150.0), np.float32(0.8))
    assert ch.psi_deg == 150.0 and type(ch.eta) is float
    fr = Friction(np.float64(0.5), np.int64(1))
    assert fr == Friction(0.5, 1.0)
    u = sinusoid_input(np.float64(0.3), np.float64(1.0), np.int64(3))
    np.testing.assert_array_equal(u, sinusoid_input(0.3, 1.0, 3))
    assert np.isclose(PhysicalSetup(np.float64(0.1), np.float32(0.08), np.float64(1e-3)).eta, 0.8)
    assert grid_cases(psi_deg=np.array([120.0, 150.0]))[1]["psi_deg"] == 150.0


def test_numpy_scalars_run_a_solve_and_a_sweep_check():
    r = solve_equilibrium(
        CH, FR, pattern=Pattern.free(), control="force", value=np.float64(0.1),
        discretisation=Discretisation(nodes=np.int64(16)),
    )  # fmt: skip
    assert r.success and r.value == 0.1 and type(r.value) is float
    st = Stepper(CH, FR, control="displacement", max_halvings=np.int64(2), event_xtol=np.float64(1e-10))
    assert st.max_halvings == 2
    assert sweep_max_insertion([], workers=np.int64(1)) == []


def test_messages_name_what_was_received():
    with pytest.raises(TypeError, match=re.escape("got dict {'psi': 2.6, 'eta': 0.8}")):
        _solve(channel=CH_DICT)
