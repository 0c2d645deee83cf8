"""Write tests/data/circle_guard.json: the circular channel's NLP graphs and small runs, bit for bit.

The channel refactor (issue 8) re-expresses the paper's circle through a general channel API; the
circle had to stay bit-identical. This script records (a) the constraint vector, its Jacobian and
the output vector of every pattern's NLP evaluated at fixed pseudo-random points, and (b) the
numeric rows and events of three short paths (Ipopt-only path). ``tests/test_circle_guard.py``
compares the current code with it. It is a refactoring guard, not a physics reference: the physics
is checked against the shooting baseline, closed forms and the paper elsewhere.

History: (a) and (b) were first recorded with the code before the refactor (c6211e7); the refactor
kept (a) bit for bit and (b) bit for bit up to the first line -> point transition. (b) was recorded
again after two named changes of issue 9 (the per-interval CVODES verification moves clearance roots
by ~1e-10, and an event now reports the input of the equilibrium after it: a contact's onset refined
on the contact branch rather than the free branch's clearance root, 1e-9 to 1e-8 apart), and once
more after the event search of issue 9 (each root now iterated on the Hermite cubic of values and
tangent slopes, or the secant without slopes, with Brent as the safeguard, instead of Brent from
scratch: the located inputs moved by at most 6.6e-11, within the event tolerance 1e-10, and the
rows after the first event by as much or, where the path is stiff, 2.7e-9 in F_A); (a) is still
the pre-refactor recording.

    python tests/make_circle_guard.py   # only to re-record after a *named* fix changes the circle
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import casadi as ca
import numpy as np

GUARD = Path(__file__).with_name("data") / "circle_guard.json"
#: (contact, wall) of every pattern and the grids whose graphs are recorded
PATTERNS = [("none", None), ("point", "outer"), ("point", "inner"), ("line", "outer"), ("line", "inner")]
GRIDS = [(8, 2), (32, 4)]
#: channel (psi = 150 deg, eta = 0.8), friction, references, relaxation, sign of Q_B
P_VALUES = [math.radians(150.0), 0.8, 0.5, 1.0, 0.0123, 0.0045, 1e-11, 1.0]
#: columns of the path rows compared
NUMERIC = [
    "input", "F_A", "dl", "dl_A", "dl_B", "R_C", "T_C", "R_D", "T_D", "theta_C", "theta_D", "s_C", "s_D",
    "s_B", "M_A", "Q_A", "P_B", "Q_B", "max_residual",
]  # fmt: skip
TEXT = ["event", "pattern", "wall", "wall_mode", "clamp_mode"]


def _circle() -> tuple:
    """The channel argument of get_problem, where the code takes one (after the refactor)."""
    import inspect

    from elastica_nlp.mechanics.nlp import get_problem

    if len(inspect.signature(get_problem).parameters) < 3:
        return ()
    from elastica_nlp import CircularChannel

    return (CircularChannel.from_degrees(150.0, 0.8),)


def graph_values(contact: str, wall: str | None, nodes: int, substeps: int) -> dict:
    """g, dg/dx (nonzeros) and the outputs of one NLP at a reproducible point near the arc."""
    from elastica_nlp.mechanics.nlp import OUTPUTS, get_problem
    from elastica_nlp.mechanics.patterns import Pattern
    from elastica_nlp.model.inputs import Discretisation

    pattern = Pattern.free() if contact == "none" else Pattern(contact, wall)
    prob = get_problem(pattern, Discretisation(nodes=nodes, substeps=substeps), *_circle())
    rng = np.random.default_rng(1234 + 17 * nodes + len(contact) + (0 if wall is None else len(wall)))
    x = 0.5 + 0.3 * rng.standard_normal(prob.nx)
    p = np.array(P_VALUES)
    nlp = prob.nlp
    f = ca.Function("guard", [nlp["x"], nlp["p"]], [nlp["g"], ca.jacobian(nlp["g"], nlp["x"])])
    g, J = f(x, p)
    rec = {
        "nx": prob.nx,
        "ng": int(nlp["g"].numel()),
        "g": [float(v) for v in np.asarray(g).ravel()],
        "jac_nonzeros": [float(v) for v in J.nonzeros()],
        "jac_rows": [int(v) for v in J.sparsity().get_triplet()[0]],
        "jac_cols": [int(v) for v in J.sparsity().get_triplet()[1]],
        # by name (the refactor may add outputs); NaN marks one the pattern does not have (None)
        "outputs": {
            k: None if math.isnan(v) else float(v)
            for k, v in zip(OUTPUTS, np.asarray(prob.outputs(x, p)).ravel(), strict=True)
        },
    }
    return rec


def compact(rec: dict, names: list[str]) -> dict:
    """The fine grid's record as digests of the exact bytes (keeps the file small); outputs by ``names``."""
    out = {k: (digest(v) if isinstance(v, list) else v) for k, v in rec.items()}
    out["outputs"] = digest([rec["outputs"][k] for k in names])
    return out


def digest(values: list) -> str:
    """sha256 of the values as float64 (int64 for indices) bytes."""
    kind = np.int64 if values and isinstance(values[0], int) else np.float64
    arr = np.asarray([np.nan if v is None else v for v in values], dtype=kind)
    return hashlib.sha256(arr.tobytes()).hexdigest()


def _ipopt_only() -> dict:
    """Options of the Ipopt-only path: the refactor is guarded on the solver of the recording (the
    Newton solves of issue 9 are compared with Ipopt in tests/test_speed.py)."""
    from elastica_nlp import SolverOptions

    try:
        return {"options": SolverOptions(newton=False)}
    except TypeError:  # before Newton existed
        return {}


def path_records() -> dict:
    from elastica_nlp import CircularChannel, Friction, load_unload, sinusoid

    ch = CircularChannel.from_degrees(150.0, 0.8)
    fr = Friction(0.5, 1.0)
    kw = _ipopt_only()
    runs = {
        "push_mu0.5_dF0.5": lambda: load_unload(ch, fr, direction="push", dF=0.5, **kw),
        "pull_mu0.5_dF1": lambda: load_unload(ch, fr, direction="pull", dF=1.0, **kw),
        "sinusoid_a0.3_c1_q3": lambda: sinusoid(ch, fr, amplitude=0.3, cycles=1.0, steps_per_quarter=3, **kw),
    }
    out = {}
    for name, run in runs.items():
        p = run()
        rows = p.rows()
        out[name] = {
            "numeric": {k: [float(r[k]) if r[k] == r[k] else None for r in rows] for k in NUMERIC},
            "text": {k: [str(r[k]) for r in rows] for k in TEXT},
            "events": [[e.kind, float(e.input)] for e in p.events],
        }
    return out


def main(argv: list[str] | None = None) -> None:
    """Record the paths (``--graphs`` also re-records the graphs, which otherwise stay as recorded)."""
    import sys

    from elastica_nlp.mechanics.nlp import OUTPUTS

    args = sys.argv[1:] if argv is None else argv
    if "--graphs" in args or not GUARD.exists():
        graphs = {}
        for c, w in PATTERNS:
            for n, m in GRIDS:
                rec = graph_values(c, w, n, m)
                graphs[f"{c}-{w}-{n}x{m}"] = compact(rec, list(OUTPUTS)) if n > 8 else rec
        names = list(OUTPUTS)
    else:
        old = json.loads(GUARD.read_text())
        graphs, names = old["graphs"], old["output_names"]
    data = {
        "recorded_at": "graphs: c6211e7 (before the channel refactor); paths: after issue 9's verification",
        "p_values": P_VALUES,
        "output_names": names,
        "graphs": graphs,
        "paths": path_records(),
    }
    GUARD.parent.mkdir(parents=True, exist_ok=True)
    GUARD.write_text(json.dumps(data, allow_nan=True) + "\n")
    print(f"wrote {GUARD}")


if __name__ == "__main__":
    main()
