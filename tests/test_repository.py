"""The tracked tree holds sources and documentation, never results of a run (issue 15, item 3).

A run's outputs (figures, CSV/JSON tables, checkpoints, journals, sweep files) belong in the
user's ``--out`` folder; committed by mistake they bloat every clone and go stale. The test reads
``git ls-files`` and is skipped where the tests do not run from a git checkout.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path, PurePosixPath

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: where data files may be tracked: the tests' own reference data and the documentation's pictures
DATA_FOLDERS = ("tests/data/", "docs/")
#: suffixes of what the commands and scripts write
RESULT_SUFFIXES = {".png", ".gif", ".mp4", ".csv", ".jsonl", ".pickle", ".pkl", ".npz", ".npy", ".html"}
#: first bytes of the library's own run files (checkpoints, journals, sweep files)
RUN_FILE_MARKERS = (b'{"record": "header"', b'{"record":"header"')
MAX_TRACKED_KB = 512


def _tracked() -> list[str]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout.decode()
    return [f for f in out.split("\0") if f and (ROOT / f).is_file()]


def test_no_result_files_are_tracked():
    bad = []
    for name in _tracked():
        p = PurePosixPath(name)
        if name.startswith(DATA_FOLDERS):
            continue
        if p.suffix.lower() in RESULT_SUFFIXES or p.name in ("report.md", "report.json"):
            bad.append(f"{name} (an output file)")
            continue
        with open(ROOT / name, "rb") as fh:
            if fh.read(32).startswith(RUN_FILE_MARKERS):
                bad.append(f"{name} (a checkpoint, journal or sweep file)")
    msg = "result files are tracked; delete them and keep --out folders out of git:\n"
    assert not bad, msg + "\n".join(bad)


def test_no_large_files_are_tracked():
    big = [
        f"{name} ({(ROOT / name).stat().st_size // 1024} KB)"
        for name in _tracked()
        if (ROOT / name).stat().st_size > MAX_TRACKED_KB * 1024
    ]
    assert not big, f"tracked files above {MAX_TRACKED_KB} KB:\n" + "\n".join(big)


def test_the_checks_see_a_planted_result(tmp_path):
    """The markers above recognise a real checkpoint header (the check can fail)."""
    from elastica_nlp import CircularChannel, Friction, max_insertion

    ckpt = tmp_path / "run.checkpoint.jsonl"
    max_insertion(
        CircularChannel.from_degrees(150.0, 0.8), Friction(0.0, 0.3), direction="push", checkpoint=ckpt
    )
    assert ckpt.read_bytes().startswith(RUN_FILE_MARKERS)
