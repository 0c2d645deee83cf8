"""The command line with a channel from a TOML file (issue 8): results recorded with the channel,
one rod-in-channel plot per located transition, one-line errors."""

from __future__ import annotations

import csv
import json

import pytest

from elastica_nlp.cli.app import main

ELLIPSE = 'kind = "elliptic"\npsi_deg = 150\neta = 0.8\naspect = 1.1\n'
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.slow
def test_max_insertion_in_an_elliptic_channel(tmp_path, capsys) -> None:
    """A tall ellipse (b = 1.1) inserts more than the circle's 0.174 (docs/model.md); the JSON and
    CSV record the channel; every transition has its rod plot."""
    toml = tmp_path / "ellipse.toml"
    toml.write_text(ELLIPSE)
    rc, out, err = run(capsys, "max-insertion", "--channel", str(toml), "--dF", "0.5", "--json", "-q",
                       "--out", str(tmp_path / "res"))  # fmt: skip
    assert rc == 0, err
    d = json.loads(out)
    assert d["channel"] == {"kind": "elliptic", "psi_deg": 150.0, "eta": 0.8, "aspect": 1.1}
    assert d["dl_max"] == pytest.approx(0.27803, abs=1e-4) and d["dl_max"] > 0.174
    assert all(e["letter"] is None for e in d["events"])  # the paper's letters are the circle's
    rods = sorted((tmp_path / "res" / "rods").glob("*.png"))
    assert len(rods) == len(d["events"]) and all(p.read_bytes()[:8] == PNG_MAGIC for p in rods)
    with open(tmp_path / "res" / "max_insertion_push.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows and float(rows[-1]["dl"]) == pytest.approx(d["dl_max"], abs=1e-12)


@pytest.mark.parametrize(
    "extra, content, match",
    [
        (["--psi-deg", "120"], ELLIPSE, "either as a file"),
        ([], 'kind = "oval"\n', "unknown channel kind 'oval'"),
        ([], 'kind = "elliptic"\npsi_deg = 150\n', "needs eta"),
        ([], "kind = elliptic\n", "not valid TOML"),
        (["--bench"], ELLIPSE, "--bench needs the paper's circular channel"),
    ],
)
def test_bad_channel_is_one_line(tmp_path, capsys, extra, content, match) -> None:
    toml = tmp_path / "c.toml"
    toml.write_text(content)
    rc, out, err = run(capsys, "cycle", "--channel", str(toml), *extra, "-q")
    lines = err.strip().splitlines()
    assert rc == 2 and out == "" and len(lines) == 1 and match in lines[0], err


def test_channel_from_a_config_file(tmp_path, capsys) -> None:
    toml = tmp_path / "c.toml"
    toml.write_text('kind = "elliptic"\npsi_deg = 150\neta = 0.8\naspect = 1.0\nwidth = 1\n')
    cfg = tmp_path / "run.json"
    cfg.write_text(json.dumps({"channel": str(toml)}))
    rc, _, err = run(capsys, "cycle", "--config", str(cfg), "-q")
    assert rc == 2 and "unknown width" in err and str(toml) in err
