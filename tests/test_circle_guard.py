"""The paper's circle is bit-identical through the channel refactor (issue 8).

Compares the current code with ``tests/data/circle_guard.json``, recorded by
``tests/make_circle_guard.py`` before the refactor: every pattern's constraint vector, Jacobian and
outputs at fixed points (so the NLP graphs compute the same floats), and the rows and events of three
short paths, by exact equality. A difference here is either a defect of the refactor or a named fix
(then re-record and say so in the commit).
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


@pytest.mark.slow
@pytest.mark.parametrize("name", list(DATA["paths"]))
def test_small_runs_identical(name: str, paths_now: dict) -> None:
    now, then = paths_now[name], DATA["paths"][name]
    assert now["events"] == then["events"]
    assert now["text"] == then["text"]
    for k, col in then["numeric"].items():  # NaN (not applicable) is recorded as None
        bad = [i for i, (a, b) in enumerate(zip(now["numeric"][k], col, strict=True)) if a != b]
        assert not bad, f"{name}: column {k} differs at rows {bad}"
