"""scripts/fig9_11_parameter_study.py (Figs 9-11): a small run writes its files and passes (a), (b)."""

from __future__ import annotations

import csv
import json
import runpy
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "fig9_11_parameter_study.py"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_fig9_small(tmp_path, capsys) -> None:
    main = runpy.run_path(str(SCRIPT), run_name="script_fig9_11")["main"]
    rc = main(["--out", str(tmp_path), "--points", "2", "--workers", "2", "--only", "fig9", "-q"])
    out = capsys.readouterr().out
    assert rc == 0, out
    stem = tmp_path / "fig9_11_parameter_study"
    png = Path(f"{stem}.png")
    assert png.read_bytes()[:8] == PNG_MAGIC
    summary = json.loads(Path(f"{stem}.json").read_text())
    assert summary["exit_ok"] is True and summary["errors"] == 0
    assert summary["checks"]["b_psi165_muB0.3"]["contact_ours"] == "point"
    assert summary["checks"]["c_threshold_cot_psi_2"]["ok"] is True
    with open(f"{stem}.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == summary["cases"] > 0
    assert {r["status"] for r in rows} == {"ok"}
    lines = [json.loads(x) for x in (tmp_path / "fig9_11_sweep.jsonl").read_text().splitlines()]
    assert lines[0]["record"] == "header" and len(lines[0]["cases"]) == summary["cases"]
    assert sorted(x["index"] for x in lines[1:]) == list(range(summary["cases"]))  # one row per case
    assert "(a) psi = 120 deg" in out and "(b) psi = 165 deg" in out and "ok" in out
    # resumed, a complete sweep computes nothing and writes the same results
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.suffix in (".csv", ".json")}
    rc = main(["--out", str(tmp_path), "--points", "2", "--workers", "2", "--only", "fig9", "-q", "--resume"])
    assert rc == 0
    after = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.suffix in (".csv", ".json")}
    assert after == before
