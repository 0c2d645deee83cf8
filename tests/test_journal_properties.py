"""Property test of the reproduce journal's reader (issue 15, item 1): whatever the file holds
(arbitrary JSON values and byte strings as lines, lines of a real journal mutated byte by byte,
a torn tail), ``reproduce(resume=True)`` either refuses it with the library's own one-line
:class:`~elastica_nlp.files.datafile.DataFileError` naming the file, or takes from it only jobs a real
run recorded, with their numbers unchanged; it never changes a byte of the folder and answers
within the stated deadline per file. The computation is replaced by a stub that records what it
was given, so an accepted journal costs nothing more.
"""

from __future__ import annotations

import json
from datetime import timedelta
from unittest import mock

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import elastica_nlp.paper.reproduce as rp
from elastica_nlp.files.datafile import DataFileError
from elastica_nlp.files.io import clean
from elastica_nlp.paper.journal import JOURNAL, JobJournal
from elastica_nlp.paper.reproduce import ReproduceSettings, _jobs, _run_job, reproduce

QUICK = ReproduceSettings.quick()
#: a few of the --quick run's short jobs: a Section 6 insertion (a path), a Figs 9-11 case (a dict)
PICK = [("text", 120.0, 0.3), ("case", 150.0, 0.8, 0.5, 0.5)]
#: the longest a refusal or acceptance may take [s] (the acceptance verifies the path's states)
DEADLINE = 10.0


@pytest.fixture(scope="module")
def real(tmp_path_factory):
    """(the lines of a real journal, the fingerprints of its results by key)."""
    path = tmp_path_factory.mktemp("real") / JOURNAL
    j = JobJournal(path, QUICK.to_dict())
    j.start()
    prints = {}
    for job in (j_ for j_ in _jobs(QUICK) if j_.key in PICK):
        key, result, dt = _run_job(job)
        j.record(key, result, dt)
        prints[key] = _fingerprint(result)
    j.close()
    return path.read_bytes().splitlines(keepends=True), prints


def _fingerprint(result) -> str:
    if isinstance(result, dict):
        return json.dumps(result)
    return json.dumps(clean({"top": result.to_dict(), "rows": result.path.rows()}), default=str)


_json = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False, allow_infinity=False) | st.text(),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)
_records = st.fixed_dictionaries(
    {"record": st.sampled_from(["job", "header", "x"]), "key": _json, "result": _json, "seconds": _json},
    optional={"sha256": st.text(max_size=64), "format": st.text(max_size=40)},
)


@st.composite
def _mutated(draw, lines: list[bytes]) -> bytes:
    line = draw(st.sampled_from(lines))
    body = line[:-1]
    at = draw(st.integers(0, max(0, len(body) - 1)))
    op = draw(st.sampled_from(["flip", "cut", "insert", "delete", "digit"]))
    if op == "flip":
        body = body[:at] + bytes([body[at] ^ draw(st.integers(1, 255))]) + body[at + 1 :]
    elif op == "cut":
        body = body[:at]
    elif op == "insert":
        body = body[:at] + draw(st.binary(min_size=1, max_size=8)) + body[at:]
    elif op == "delete":
        body = body[:at] + body[at + draw(st.integers(1, 16)) :]
    elif body:  # a digit changed (often still valid JSON: another number)
        digits = [i for i, c in enumerate(body) if 48 <= c <= 57] or [at]
        i = digits[at % len(digits)]
        body = body[:i] + bytes([48 + (body[i] - 47) % 10]) + body[i + 1 :]
    return body + b"\n"


@st.composite
def _journals(draw, lines: list[bytes]) -> bytes:
    line = st.one_of(
        _json.map(lambda v: json.dumps(v).encode() + b"\n"),
        _records.map(lambda v: json.dumps(v).encode() + b"\n"),
        st.binary(max_size=64),
        _mutated(lines),
        st.sampled_from(lines[1:]),
    )
    # mostly the real header, so that the lines after it are read
    head = draw(st.one_of(*[st.just(lines[0])] * 3, _mutated(lines[:1]), line))
    return head + b"".join(draw(st.lists(line, max_size=4))) + draw(st.binary(max_size=16))


class _Started(BaseException):
    """Raised by the stub in place of the computation (not an Exception: nothing handles it)."""


def _stub(jobs, workers, progress, *, done_before=None, **hooks):
    raise _Started(done_before)


@settings(
    max_examples=60,
    deadline=timedelta(seconds=DEADLINE),
    database=None,
    suppress_health_check=[
        HealthCheck.function_scoped_fixture,
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
    ],
)
@given(data=st.data())
def test_any_journal_is_refused_in_one_line_or_read_exactly(tmp_path_factory, real, data) -> None:
    lines, prints = real
    content = data.draw(_journals(lines))
    out = tmp_path_factory.mktemp("out")
    f = out / JOURNAL
    f.write_bytes(content)
    with mock.patch.object(rp, "_compute", _stub):
        try:
            reproduce(out, settings=QUICK, workers=1, resume=True)
        except DataFileError as exc:
            msg = str(exc)
            assert "\n" not in msg and str(f) in msg, msg
            event("refused")
        except _Started as started:
            done = started.args[0]
            event(f"read: {len(done)} job(s)")
            assert set(done) <= set(prints)
            for key, (result, _) in done.items():
                assert _fingerprint(result) == prints[key], key
        else:
            raise AssertionError("the run went on past the stub")
    assert sorted(p.name for p in out.iterdir()) == [JOURNAL] and f.read_bytes() == content
