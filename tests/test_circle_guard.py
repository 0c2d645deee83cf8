"""The paper's circle is bit-identical through the channel refactor (issue 8).

Compares the current code with ``tests/data/circle_guard.json``, recorded by
``tests/make_circle_guard.py``: every pattern's constraint vector, Jacobian and outputs at fixed
points, as recorded before the refactor (commit c6211e7: the NLP graphs compute the same floats),
and the rows and events of three short paths on the Ipopt-only path (re-recorded after the named
changes of issue 9 listed in make_circle_guard.py). A difference here is either a defect or a named
change; the one that applies to the paths since the channel refactor:

* **The verification of a line contact integrates the equations along the wall** (issue 8 item 3:
  an error in the NLP's capstan closed form must not pass the checks) instead of re-typing that
  closed form. Its residuals (``max_residual``) and the shape it returns differ from before by
  ~1e-13 on line-contact states. The shape is the guess of the point contact after a line -> point
  transition, so from the first ``line_to_point`` event on a path the solves start 1e-13 apart and
  the located events may move within the event tolerance (1e-10 in the input, observed 6.7e-10
  across two Brent searches); forces then differ by up to 1e-7 where the path is stiff (the clamp
  at its limit). Up to that event every row is compared bit for bit; after it, inputs to 1e-8 and
  values to 1e-6 (relative above 1); the event kinds, patterns and modes always exactly.
"""

from __future__ import annotations

import json

import make_circle_guard as guard
import pytest

DATA = json.loads(guard.GUARD.read_text())
NAMES = DATA["output_names"]


@pytest.mark.parametrize("key", list(DATA["graphs"]))
def test_nlp_graph_values_identical(key: str) -> None:
    contact, wall, grid = key.split("-")
    nodes, substeps = (int(v) for v in grid.split("x"))
    now = guard.graph_values(contact, None if wall == "None" else wall, nodes, substeps)
    now["outputs"] = {k: now["outputs"][k] for k in NAMES}  # the outputs recorded, by name
    if nodes > 8:
        now = guard.compact(now, NAMES)
    then = DATA["graphs"][key]
    for k in then:
        assert now[k] == then[k], f"{key}: {k} differs"


@pytest.fixture(scope="module")
def paths_now() -> dict:
    return guard.path_records()


def _close(a, b, tol: float) -> bool:
    if a is None or b is None:
        return a is b
    return abs(a - b) <= tol * max(1.0, abs(b))


@pytest.mark.slow
@pytest.mark.parametrize("name", list(DATA["paths"]))
def test_small_runs_identical(name: str, paths_now: dict) -> None:
    now, then = paths_now[name], DATA["paths"][name]
    assert [e[0] for e in now["events"]] == [e[0] for e in then["events"]]
    assert now["text"] == then["text"]
    events = then["text"]["event"]
    exact_until = events.index("line_to_point") if "line_to_point" in events else len(events)
    for k, col in then["numeric"].items():  # NaN (not applicable) is recorded as None
        new = now["numeric"][k]
        if k == "max_residual":  # a different (independent) verification of line contacts
            assert all(v is not None and v <= 1e-6 for v in new)
            continue
        bad = [i for i in range(exact_until) if new[i] != col[i]]
        assert not bad, f"{name}: column {k} differs at rows {bad} (before any line -> point transition)"
        tol = 1e-8 if k == "input" else 1e-6
        bad = [i for i in range(exact_until, len(col)) if not _close(new[i], col[i], tol)]
        assert not bad, f"{name}: column {k} differs by more than {tol:g} at rows {bad}"
