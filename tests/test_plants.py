"""Files are data (issue 15, item 1): executable payloads planted under every name the library reads
in a results folder are never run. Each is a pickle whose unpickling would create a marker file, a
file of Python code that would do the same, that pickle length-prefixed as the journal of earlier
versions framed its records (which they unpickled), or a JSON header line followed by it; the
commands that read the name (``reproduce --resume``, the path commands and ``sweep`` with
``--resume``) refuse it with one line naming the file, create no marker and change no byte of the
folder.
"""

from __future__ import annotations

import pickle
import struct

import pytest

from elastica_nlp.cli.app import main


class _Payload:
    """Unpickling this runs code: it creates the marker file."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (exec, (f"open({self.marker!r}, 'w').close()",))


#: every file a command reads from its --out folder, and the command that reads it
READERS = {
    "reproduce_jobs.pickle": ["reproduce", "--quick"],
    "reproduce_jobs.jsonl": ["reproduce", "--quick"],
    "max_insertion_push.checkpoint.jsonl": ["max-insertion", "--direction", "push"],
    "max_insertion_pull.checkpoint.jsonl": ["max-insertion", "--direction", "pull"],
    "cycle_push.checkpoint.jsonl": ["cycle", "--direction", "push"],
    "cycle_pull.checkpoint.jsonl": ["cycle", "--direction", "pull"],
    "sinusoid.checkpoint.jsonl": ["sinusoid"],
    "sweep_max_insertion.jsonl": ["sweep", "max-insertion"],
    "sweep_cycle.jsonl": ["sweep", "cycle"],
    "sweep_sinusoid.jsonl": ["sweep", "sinusoid"],
}


def _payload(kind: str, marker: str) -> bytes:
    code = f"open({marker!r}, 'w').close()\n"
    if kind == "pickle":
        return pickle.dumps(_Payload(marker))
    if kind == "python":
        return code.encode()
    if kind == "framed pickle":
        payload = pickle.dumps(_Payload(marker))
        return struct.pack("<Q", len(payload)) + payload
    return (
        b'{"record": "header", "format": "elastica_nlp.checkpoint/1"}\n'
        + pickle.dumps(_Payload(marker))
        + b"\n"
    )


def _snapshot(folder) -> dict:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))}


@pytest.mark.parametrize("kind", ["pickle", "python", "framed pickle", "header and pickle"])
@pytest.mark.parametrize("name", list(READERS))
def test_a_planted_payload_is_refused_and_never_run(tmp_path, capsys, name, kind) -> None:
    marker = tmp_path / "marker"
    out = tmp_path / "results"
    out.mkdir()
    (out / name).write_bytes(_payload(kind, str(marker)))
    (out / "notes.txt").write_text("a file of the user's\n")
    before = _snapshot(out)
    rc = main([*READERS[name], "--out", str(out), "--resume", "-q"])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("elastica-nlp: error: ") and err.count("\n") == 1, err
    assert str(out / name) in err, err
    assert not marker.exists()
    assert _snapshot(out) == before
