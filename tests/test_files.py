"""Result files a user can read (issue 7, item 2): plain numbers, ordinary permissions, and the
same bytes from the same run."""

from __future__ import annotations

import csv
import json
import os
import stat

import numpy as np
import pytest

from elastica_nlp.cli.app import main
from elastica_nlp.drivers.paths import ROW_COLUMNS
from elastica_nlp.files.io import atomic_write_bytes, write_csv, write_json

NUMERIC = [
    c for c in ROW_COLUMNS if c not in ("event", "pattern", "wall", "wall_mode", "clamp_mode", "label")
]


def test_numpy_scalars_are_written_as_plain_numbers(tmp_path):
    """np.float64 is a float subclass whose repr is 'np.float64(...)' (numpy >= 2): the cell must be
    the number itself, readable by float()."""
    write_csv(
        tmp_path / "r.csv",
        [{"a": np.float64(1.05e-10), "b": np.float32(0.5), "c": np.int64(3), "d": np.float64("nan")}],
    )
    assert (tmp_path / "r.csv").read_text().splitlines() == ["a,b,c,d", "1.05e-10,0.5,3,"]
    write_json(tmp_path / "r.json", {"a": np.float64(2.5), "b": np.int64(7), "c": np.array([1.0, np.nan])})
    assert json.loads((tmp_path / "r.json").read_text()) == {"a": 2.5, "b": 7, "c": [1.0, None]}


@pytest.fixture(scope="module")
def cycle_files(tmp_path_factory):
    """One small CLI cycle (dF = 1: the transitions are located exactly whatever the increment),
    written twice into the same folder; the bytes of each file after each run."""
    out = tmp_path_factory.mktemp("cycle")
    runs = []
    for _ in range(2):
        assert main(["cycle", "--dF", "1.0", "--out", str(out), "-q"]) == 0
        runs.append({str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()})
    return out, runs


def test_every_csv_column_is_numeric(cycle_files):
    out, _ = cycle_files
    with open(out / "cycle_push.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows
    for r in rows:
        for c in NUMERIC:
            if r[c] != "":
                float(r[c])  # raises on 'np.float64(...)'
    assert all(float(r["max_residual"]) < 1e-6 for r in rows)  # the verification tolerance


def test_result_files_hold_no_timings(cycle_files):
    out, _ = cycle_files

    def keys(obj):
        if isinstance(obj, dict):
            for k, v in obj.items():
                yield k
                yield from keys(v)
        elif isinstance(obj, list):
            for v in obj:
                yield from keys(v)

    found = set(keys(json.loads((out / "cycle_push.json").read_text())))
    assert not found & {"seconds", "timings_s", "time_s", "elapsed"}


def test_same_run_same_bytes(cycle_files):
    """Two runs of the same command give byte-identical CSV, JSON, PNG and checkpoint files, and
    rod-in-channel plots (one per located transition)."""
    _, (first, second) = cycle_files
    rods = {n for n in first if n.startswith("rods/")}
    assert set(first) - rods == {
        "cycle_push.csv",
        "cycle_push.json",
        "cycle_push.png",
        "cycle_push.checkpoint.jsonl",
    }
    assert len(rods) >= 6 and all(n.endswith(".png") for n in rods)
    for name in first:
        assert first[name] == second[name], name


@pytest.mark.parametrize("umask", [0o022, 0o027, 0o002])
def test_files_get_the_umask_permissions(tmp_path, umask):
    """Result files get 0666 minus the umask, like any file the user creates (mkstemp gave 0600)."""
    from matplotlib.figure import Figure

    from elastica_nlp.plots.plotting import save_png

    old = os.umask(umask)
    try:
        write_csv(tmp_path / "a.csv", [{"x": 1.0}])
        write_json(tmp_path / "a.json", {"x": 1.0})
        atomic_write_bytes(tmp_path / "a.bin", b"x")
        fig = Figure()
        fig.add_subplot().plot([0, 1])
        save_png(fig, tmp_path / "a.png")
        reference = tmp_path / "ordinary.txt"
        reference.write_text("x")  # an ordinary file created by this process
    finally:
        os.umask(old)
    want = 0o666 & ~umask
    assert stat.S_IMODE(reference.stat().st_mode) == want
    for name in ("a.csv", "a.json", "a.bin", "a.png"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == want, name
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["a.csv", "a.json", "a.bin", "a.png", "ordinary.txt"]
    )  # no temporary files left


def test_replacing_a_file_gives_it_the_umask_permissions(tmp_path):
    target = tmp_path / "r.json"
    target.write_text("{}")
    os.chmod(target, 0o600)
    old = os.umask(0o022)
    try:
        write_json(target, {"new": 1})
    finally:
        os.umask(old)
    assert stat.S_IMODE(target.stat().st_mode) == 0o644
    assert json.loads(target.read_text()) == {"new": 1}
