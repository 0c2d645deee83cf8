"""Every documented public entry point refuses a wrong argument with a TypeError or a ValueError
(issue 7, item 6), never an AttributeError, KeyError or IndexError from deep inside.

The list below is the API documented in docs/guide.md (The Python API, Channels, Sensitivities
and calibration, Physical units). For each entry point one valid call is written out; each argument in turn is
replaced by values of the wrong kind (a dict, a string, an object, NaN, a list, None where None is
not the default) and the call must be refused at once: an accepted wrong value would start a
computation, which the alarm turns into a failure.
"""

from __future__ import annotations

import inspect
import math
import signal

import casadi as ca
import pytest

import elastica_nlp as e
from elastica_nlp import channels
from elastica_nlp.mechanics import shooting
from elastica_nlp.model import units
from elastica_nlp.paper.reproduce import ReproduceSettings, reproduce
from elastica_nlp.plots import plotting
from elastica_nlp.runtime.progress import progress_bar
from elastica_nlp.studies import sensitivity, sweep
from elastica_nlp.studies.calibrate import plot_calibration, synthetic_measurements

CH = e.CircularChannel.from_degrees(150.0, 0.8)
FR = e.Friction(0.5, 1.0)
HALF = math.radians(75)  # the guide's own channel (docs/guide.md, "Channels"), here with b = 1
BAD = {
    "dict": {"x": 1},
    "str": "abc",
    "object": object(),
    "nan": math.nan,
    "list": [1, 2],
    "None": None,
}
# arguments that take a file or folder name: any string is a valid name
PATHS = {"out", "checkpoint", "out_png", "path", "data", "out_dir"}
FREE_TEXT = {"desc", "unit", "title"}  # labels: any string is one
NONE_OK = {"workers"}  # None: all cores (documented)


@pytest.fixture(scope="module")
def m():
    return e.max_insertion(CH, FR)


@pytest.fixture(scope="module")
def sin():
    return e.sinusoid(CH, FR, amplitude=0.3, cycles=0.25, steps_per_quarter=2)


@pytest.fixture(scope="module")
def cal(tmp_path_factory):
    meas = synthetic_measurements(CH, FR, [0.0, 0.1, 0.2], outputs=("F_A",))
    return e.calibrate(meas, CH, fit=("mu_wall",), max_nfev=1)


def _entries(m, sin, cal, tmp):
    """(label, callable, valid keyword arguments) for every documented entry point."""
    st = e.Stepper(CH, FR, control="force")
    state = st.init()
    png = str(tmp / "x.png")
    return [
        ("CircularChannel", e.CircularChannel, dict(psi=2.6, eta=0.8)),
        ("CircularChannel.from_degrees", e.CircularChannel.from_degrees, dict(psi_deg=150.0, eta=0.8)),
        ("EllipticChannel", channels.EllipticChannel, dict(psi_deg=150.0, eta=0.8, aspect=1.1)),
        (
            "CentrelineChannel.arc",
            channels.CentrelineChannel.arc,
            dict(psi_deg=150.0, radius=0.9, half_width=0.1),
        ),
        (
            "ParametricChannel",
            channels.ParametricChannel,
            dict(
                outer=lambda u: (ca.sin(u), ca.cos(u)),
                inner=lambda u: (0.8 * ca.sin(u), 0.8 * ca.cos(u)),
                outer_range=(-HALF, HALF),
                inner_range=(-HALF, HALF),
                clamp_a=(-0.9 * math.sin(HALF), 0.9 * math.cos(HALF), HALF),
                clamp_b=(0.9 * math.sin(HALF), 0.9 * math.cos(HALF), -HALF),
            ),
        ),
        (
            "channel_from_dict",
            channels.channel_from_dict,
            dict(d={"kind": "circular", "psi_deg": 150, "eta": 0.8}),
        ),
        ("Friction", e.Friction, dict(mu_wall=0.5, mu_clamp=1.0)),
        ("Discretisation", e.Discretisation, dict(nodes=16, substeps=2)),
        ("SolverOptions", e.SolverOptions, dict(tol=1e-9, max_iter=50)),
        ("PhysicalSetup", units.PhysicalSetup, dict(r_o=0.1, r_i=0.08, EI=1e-3)),
        ("PhysicalSetup.length_to_mm", units.PAPER_BENCH.length_to_mm, dict(x=[0.3])),
        ("PhysicalSetup.si_fields", units.PAPER_BENCH.si_fields, dict(values={"dl": 0.1})),
        (
            "solve_equilibrium",
            e.solve_equilibrium,
            dict(channel=CH, friction=FR, pattern=e.Pattern.free(), control="force", value=0.1),
        ),
        ("arc_guess", e.arc_guess, dict(channel=CH)),
        ("Stepper", e.Stepper, dict(channel=CH, friction=FR, control="force")),
        ("Stepper.step", st.step, dict(state=state, target=0.1)),
        ("Stepper.resume", st.resume, dict(data=state.to_dict())),
        ("Stepper.on_branch", st.on_branch, dict(state=state, u=0.05)),
        ("Stepper.adopt", st.adopt, dict(state=state)),
        ("max_insertion", e.max_insertion, dict(channel=CH, friction=FR, direction="push")),
        ("load_unload", e.load_unload, dict(channel=CH, friction=FR, dF=0.5)),
        (
            "max_insertion(checkpoint)",
            e.max_insertion,
            dict(channel=CH, friction=FR, checkpoint=str(tmp / "m.jsonl"), resume=False),
        ),
        ("displacement_history", e.displacement_history, dict(channel=CH, friction=FR, dl_A=[0.01])),
        ("sinusoid", e.sinusoid, dict(channel=CH, friction=FR, amplitude=0.01, cycles=0.25)),
        ("sinusoid_input", e.sinusoid_input, dict(amplitude=0.3, cycles=1.0, steps_per_quarter=3)),
        ("max_insertion_sensitivities", e.max_insertion_sensitivities, dict(m=m, parameters=("mu_wall",))),
        ("sinusoid_sensitivities", e.sinusoid_sensitivities, dict(path=sin, parameters=("mu_wall",))),
        ("path_sensitivities", e.path_sensitivities, dict(path=sin, parameters=("mu_wall",))),
        ("sensitivity_columns", sensitivity.sensitivity_columns, dict(m=m, parameters=("mu_wall",))),
        ("available_parameters", sensitivity.available_parameters, dict(channel=CH)),
        ("read_measurements", e.read_measurements, dict(path=str(tmp / "none.csv"))),
        (
            "synthetic_measurements",
            synthetic_measurements,
            dict(channel=CH, friction=FR, dl_A=[0.0, 0.01], outputs=("F_A",)),
        ),
        ("calibrate", e.calibrate, dict(data=cal.measurements, channel=CH, fit=("mu_wall",), max_nfev=1)),
        ("plot_calibration", plot_calibration, dict(cal=cal, out_png=png)),
        ("plot_cycle", plotting.plot_cycle, dict(paths=m.path, out_png=png)),
        ("plot_sinusoid", plotting.plot_sinusoid, dict(path=sin, out_png=png, amplitude=0.3)),
        ("plot_rod", plotting.plot_rod, dict(results=m.path.results[-1], out_png=png)),
        ("grid_cases", sweep.grid_cases, dict(psi_deg=(150.0,))),
        ("zip_cases", sweep.zip_cases, dict(psi_deg=(150.0,), eta=(0.8,))),
        ("SweepRun", sweep.SweepRun, dict(kind="max-insertion")),
        ("sweep", sweep.sweep, dict(cases=[], run="max-insertion", workers=1)),
        ("sweep_max_insertion", sweep.sweep_max_insertion, dict(cases=[], workers=1, resume=False)),
        ("progress_bar", _bar, dict(desc="x", total=3, unit="case", mode="auto")),
        ("ReproduceSettings", ReproduceSettings, dict(points=3)),
        ("reproduce", reproduce, dict(out=str(tmp / "r"), settings=ReproduceSettings(points=3), workers=1)),
        (
            "shoot",
            shooting.shoot,
            dict(channel=CH, friction=FR, contact="none", control="force", value=0.1),
        ),
        ("shoot_like", shooting.shoot_like, dict(result=m.path.results[-1])),
        ("Path.to_csv", m.path.to_csv, dict(path=str(tmp / "p.csv"))),
        ("Path.to_json", m.path.to_json, dict(path=str(tmp / "p.json"))),
    ]


def _bar(**kw):
    with progress_bar(**kw):  # a context manager: its arguments are checked on entry
        pass


class _Accepted(Exception):
    pass


def _alarm(*_):
    raise _Accepted


def _wrong_values(fn, name, valid):
    """The bad values to try for argument ``name`` of ``fn``."""
    param = inspect.signature(fn).parameters.get(name)  # checkpoint= and resume= come from a wrapper
    default = param.default if param is not None else None
    out = []
    for label, bad in BAD.items():
        if label == "None" and (default is None or name in NONE_OK):
            continue  # None is that argument's own default
        if label == "str" and name in PATHS:
            continue  # any string names a file
        if label == "list" and isinstance(valid, (list, tuple)):
            continue  # a sequence argument: a list of the wrong items is tested by its own checks
        if label == "dict" and isinstance(valid, dict):
            continue  # a mapping argument: unknown keys are its own checks' business
        if label == "str" and name in FREE_TEXT:
            continue  # a label: any string is one
        out.append((label, bad))
    return out


def test_every_documented_entry_point_refuses_wrong_arguments(m, sin, cal, tmp_path):
    old = signal.signal(signal.SIGALRM, _alarm)
    problems = []
    try:
        for label, fn, valid in _entries(m, sin, cal, tmp_path):
            for name in valid:
                for bad_label, bad in _wrong_values(fn, name, valid[name]):
                    kw = dict(valid, **{name: bad})
                    signal.alarm(10)
                    try:
                        fn(**kw)
                    except (TypeError, ValueError):
                        pass  # refused with the documented kinds (ChannelError etc. are ValueErrors)
                    except _Accepted:
                        problems.append(f"{label}({name}={bad_label}): accepted, still running after 10 s")
                    except Exception as exc:  # noqa: BLE001 - what the test looks for
                        problems.append(f"{label}({name}={bad_label}): {type(exc).__name__}: {exc}"[:200])
                    else:
                        problems.append(f"{label}({name}={bad_label}): accepted")
                    finally:
                        signal.alarm(0)
    finally:
        signal.signal(signal.SIGALRM, old)
    assert not problems, "\n".join(problems)


def test_the_valid_calls_run(m, sin, cal, tmp_path):
    """The fuzz test's base calls are themselves valid (else every wrong value would be refused
    for the wrong reason)."""
    skip = {"reproduce", "read_measurements", "Stepper.on_branch"}  # long, a missing file, a nearby branch
    for label, fn, valid in _entries(m, sin, cal, tmp_path):
        if label in skip:
            continue
        fn(**valid)
