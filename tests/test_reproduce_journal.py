"""The job journal of ``reproduce`` as data (issue 15, item 1) and the stop of its process pool
(issue 20, items 1 and 8), in process and cheap: real results of a few short jobs of the --quick
run written and read back exactly, a torn last line dropped and cut off before appending, every
kind of damage refused with one line naming the file and changing nothing, the old pickle journal
never read, and a Ctrl-C that stops the pool at once with every finished job recorded.

The jobs used are the two Section 6 maximal insertions, three Figs 9-11 cases, the Fig. 6 cycle
with mu_l = 0, the threshold-amplitude bisection and the ● and ■ of psi = 150 deg, eta = 0.8,
mu_l = 0.5 of ``ReproduceSettings.quick()`` (about 6 s together): a job of every kind but the
sinusoids (the same path records as the cycles). The states of their paths are verified again
when read (elastica_nlp.mechanics.state).
"""

from __future__ import annotations

import json
import os
import signal
import time

import pytest
from processes import alive, open_files

from elastica_nlp.drivers.paths import Path
from elastica_nlp.drivers.records import path_from_record, path_to_record
from elastica_nlp.files.datafile import DataFileError
from elastica_nlp.files.folder_lock import folder_lock
from elastica_nlp.files.io import clean
from elastica_nlp.paper.journal import JOURNAL, OLD_JOURNAL, JobJournal, JournalError, _digest
from elastica_nlp.paper.reproduce import (
    ReproduceSettings,
    WorkerDied,
    _compute,
    _Job,
    _jobs,
    _run_job,
    reproduce,
)
from elastica_nlp.runtime.interrupt import deferred_interrupts

QUICK = ReproduceSettings.quick()
JOBS = _jobs(QUICK)
SPECS = [j.spec() for j in JOBS]
PICK = [
    ("text", 165.0, 0.3),
    ("text", 120.0, 0.3),
    ("cycle", "pull", 0.0),
    ("threshold",),
    ("onset", 150.0, 0.8, 0.5),
    ("line", 150.0, 0.8, 0.5),
]


def _picked() -> list[_Job]:
    cases = [j for j in JOBS if j.key[0] == "case"][:3]
    return [j for j in JOBS if j.key in PICK] + cases


@pytest.fixture(scope="module")
def journal(tmp_path_factory):
    """(bytes of a journal of the picked jobs, their results by key)."""
    path = tmp_path_factory.mktemp("journal") / JOURNAL
    j = JobJournal(path, QUICK.to_dict())
    j.start()
    results = {}
    for job in _picked():
        key, result, dt = _run_job(job)
        results[key] = result
        j.record(key, result, dt)
    j.close()
    return path.read_bytes(), results


def _fingerprint(result) -> str:
    """Everything the files are written from, as JSON text: equal text, bit-identical numbers."""
    path = getattr(result, "path", result)
    if isinstance(path, Path):
        top = result.to_dict() if path is not result else {}
        return json.dumps(clean({"top": top, "rows": path.rows(), "summary": path.summary()}), default=str)
    return json.dumps(result)


def _read(path):
    return JobJournal(path, QUICK.to_dict()).read(SPECS)


def test_results_read_back_exactly(tmp_path, journal) -> None:
    data, results = journal
    lines = data.splitlines()
    head = json.loads(lines[0])
    assert head["record"] == "header" and head["format"] == "elastica_nlp.reproduce_journal/1"
    assert head["settings"] == json.loads(json.dumps(QUICK.to_dict()))
    assert {json.loads(x)["record"] for x in lines[1:]} == {"job"} and len(lines) == 1 + len(results)
    f = tmp_path / JOURNAL
    f.write_bytes(data)
    done, end = _read(f)
    assert end == len(data) and set(done) == set(results)
    for key, (result, (wall, cpu)) in done.items():
        assert _fingerprint(result) == _fingerprint(results[key]), key
        assert wall >= 0 and cpu >= 0
    assert f.read_bytes() == data  # reading changes nothing


def test_a_torn_last_line_is_dropped_and_cut_off_before_appending(tmp_path, journal) -> None:
    data, results = journal
    *whole, last = data.splitlines(keepends=True)
    f = tmp_path / JOURNAL
    f.write_bytes(b"".join(whole) + last[: len(last) // 2])  # kill -9 in the middle of a write
    j = JobJournal(f, QUICK.to_dict())
    done, end = j.read(SPECS)
    assert end == len(b"".join(whole)) and len(done) == len(results) - 1
    missing = next(k for k in results if k not in done)
    j.resume(end)
    j.record(missing, results[missing], (1.0, 1.0))
    j.close()
    again, end = _read(f)
    assert set(again) == set(results) and end == f.stat().st_size  # the next resume reads every line
    assert _fingerprint(again[missing][0]) == _fingerprint(results[missing])


def _lines(data: bytes) -> list[bytes]:
    return data.splitlines(keepends=True)


def _edit(line: bytes, fn, *, checksum: bool = True) -> bytes:
    """``line`` with ``fn`` applied to its record (its checksum recomputed: a well-formed record)."""
    rec = json.loads(line)
    fn(rec)
    if checksum:
        rec["sha256"] = _digest(rec["key"], rec["result"], rec["seconds"])
    return (json.dumps(rec, separators=(",", ":")) + "\n").encode()


def _job_line(data: bytes, kind: str) -> int:
    return next(i for i, x in enumerate(_lines(data)) if i and json.loads(x)["key"][0] == kind)


def _on(kind: str, fn, checksum: bool = True):
    def mutate(data: bytes) -> bytes:
        lines = _lines(data)
        i = _job_line(data, kind)
        lines[i] = _edit(lines[i], fn, checksum=checksum)
        return b"".join(lines)

    return mutate


def _header(fn):
    def mutate(data: bytes) -> bytes:
        lines = _lines(data)
        h = json.loads(lines[0])
        fn(h)
        return b"".join([(json.dumps(h) + "\n").encode(), *lines[1:]])

    return mutate


def _set(*path, value):
    def fn(rec):
        d = rec
        for k in path[:-1]:
            d = d[k]
        d[path[-1]] = value

    return fn


def _nudge_state(rec):
    x = rec["result"]["path"]["results"][-1]["x"]
    x[len(x) // 2] += 1e-3


DAMAGE = {
    "empty": (lambda d: b"", "no header line"),
    "garbage in the middle": (lambda d: _lines(d)[0] + b"{not json\n" + b"".join(_lines(d)[1:]), "line 2"),
    "no header": (lambda d: b"".join(_lines(d)[1:]), "is not a reproduce job journal"),
    "a pickle": (lambda d: b"\x80\x05\x95\x1c\x00\n", "line 1: not UTF-8 text"),
    "other format": (_header(_set("format", value="elastica_nlp.checkpoint/1")), "is not a reproduce job"),
    "other version": (_header(_set("package_version", value="0.0.1")), "written by elastica_nlp '0.0.1'"),
    "other libraries": (_header(_set("libraries", "casadi", value="0.0")), "other library versions"),
    "other settings": (_header(_set("settings", "points", value=5)), "points 5 there, 4 here"),
    "not a job": (lambda d: d + b"[1, 2, 3]\n", "not a job record"),
    "unknown field": (_on("case", _set("extra", value=1)), "unknown field(s) extra"),
    "not a job of this run": (_on("case", _set("key", 1, value=121.0)), "is not a job of this run"),
    "a job twice": (lambda d: d + _lines(d)[_job_line(d, "case")], "is recorded twice"),
    "negative seconds": (_on("case", _set("seconds", value=[-1.0, 0.0])), "seconds must be [wall, cpu]"),
    "changed after written": (_on("case", _set("result", "dl_max", value=0.5), checksum=False), "checksum"),
    "a field of the wrong type": (
        _on("case", _set("result", "dl_max", value="0.1")),
        "dl_max must be a number",
    ),
    "a case of another job": (_on("case", _set("result", "mu_clamp", value=9.0)), "mu_clamp is 9.0"),
    "a path of another friction": (
        _on("cycle", _set("result", "friction", "mu_wall", value=0.5)),
        "friction",
    ),
    "a meta of the wrong type": (_on("cycle", _set("result", "meta", "B_slipped", value=1)), "B_slipped"),
    "an event out of range": (_on("cycle", _set("result", "events", 0, "result", value=10**6)), "event 0"),
    "a state that is no equilibrium": (_on("text", _nudge_state), "does not verify"),
    "a ● found without its bracket": (_on("onset", _set("result", "lo", value=None)), "lo must be a number"),
    "a ■ of another curve": (_on("line", _set("result", "eta", value=0.7)), "eta is 0.7, this job has 0.8"),
    "a ■ side without its contact": (
        _on("line", _set("result", "below", "contact", value=1)),
        "below.contact",
    ),
    "a bisection of another tol": (_on("threshold", _set("result", "tol", value=0.5)), "tol is 0.5"),
    "an evaluation that is not one": (
        _on("threshold", _set("result", "evaluations", 0, value=3)),
        "evaluations",
    ),
}


@pytest.mark.parametrize("name", list(DAMAGE))
def test_damage_is_refused_in_one_line_naming_the_file_and_nothing_changes(tmp_path, journal, name) -> None:
    mutate, needle = DAMAGE[name]
    bad = mutate(journal[0])
    f = tmp_path / JOURNAL
    f.write_bytes(bad)
    with pytest.raises(DataFileError) as info:
        _read(f)
    msg = str(info.value)
    assert needle in msg and str(f) in msg and "\n" not in msg, msg
    assert f.read_bytes() == bad


def _snapshot(folder) -> dict:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def test_reproduce_refuses_a_bad_journal_before_changing_the_folder(tmp_path, journal) -> None:
    """An old complete report stays, and no computation starts."""
    (tmp_path / "report.md").write_text("old report\n")
    (tmp_path / "report.json").write_text("{}\n")
    (tmp_path / JOURNAL).write_bytes(_on("case", _set("result", "dl_max", value="x"))(journal[0]))
    before = _snapshot(tmp_path)
    with pytest.raises(JournalError, match=r"line \d+ \(Figs 9-11 psi = .*dl_max must be"):
        reproduce(tmp_path, settings=QUICK, workers=1, resume=True)
    with pytest.raises(ValueError, match="holds the finished jobs of a stopped run: resume it"):
        reproduce(tmp_path, settings=QUICK, workers=1)
    with pytest.raises(JournalError, match="other settings"):
        reproduce(tmp_path, settings=ReproduceSettings(), workers=1, resume=True)
    assert _snapshot(tmp_path) == before


class _Plant:
    """Unpickling this creates a marker file."""

    def __init__(self, marker) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (exec, (f"open({self.marker!r}, 'w').close()",))


@pytest.mark.parametrize("resume", [False, True])
def test_an_old_pickle_journal_is_never_read(tmp_path, resume) -> None:
    import pickle

    marker = tmp_path / "marker"
    out = tmp_path / "out"
    out.mkdir()
    (out / OLD_JOURNAL).write_bytes(pickle.dumps(_Plant(marker)))
    before = _snapshot(out)
    with pytest.raises(
        ValueError, match=r"reproduce_jobs.pickle' is the job journal of an older elastica_nlp"
    ):
        reproduce(out, settings=QUICK, workers=1, resume=resume)
    assert not marker.exists() and _snapshot(out) == before


def test_no_pickle_in_the_package() -> None:
    import elastica_nlp

    root = os.path.dirname(elastica_nlp.__file__)
    for dirpath, _, names in os.walk(root):
        for n in names:
            if n.endswith(".py"):
                with open(os.path.join(dirpath, n), encoding="utf-8") as fh:
                    text = fh.read()
                assert "import pickle" not in text and "pickle.load" not in text, n


# -- path records --------------------------------------------------------------------------------------
def test_a_path_record_keeps_repeated_equilibria_and_checks_its_indices(journal) -> None:
    cycle = journal[1][("cycle", "pull", 0.0)]
    r = cycle.results
    twice = Path(cycle.channel, cycle.friction, cycle.control, [*r, r[-1]], cycle.events, kind="x")
    rec = path_to_record(twice)
    assert rec["results"][-1] == len(r) - 1  # a repeat, by index
    back = path_from_record(json.loads(json.dumps(rec)))
    assert back.results[-1] is back.results[-2]
    assert json.dumps(clean(back.rows())) == json.dumps(clean(twice.rows()))
    rec["events"][0]["result"] = len(r) + 5
    with pytest.raises(ValueError, match="path event 0 result must be an index"):
        path_from_record(rec)


# -- the process pool ----------------------------------------------------------------------------------
def _pid(i: int) -> int:
    return os.getpid()


def _sleep(s: float) -> None:
    time.sleep(s)


def _die() -> None:
    os._exit(3)


def _open_files() -> list[str]:
    return open_files(os.getpid())


class _Recorder:
    """Stands for the journal: what _compute records, in order."""

    def __init__(self) -> None:
        self.records: list[tuple] = []

    def record(self, key, result, dt) -> None:
        self.records.append((key, result))


def test_ctrl_c_stops_the_pool_at_once_and_keeps_the_finished_jobs() -> None:
    """Two workers: each quick job is recorded as it finishes, while the long ones run; a Ctrl-C
    then stops within a poll (not after the 60 s of the running jobs), the jobs not started are
    cancelled and the workers are killed."""
    jobs = [_Job(("pid", i), _pid, {"i": i}, 1.0, f"pid {i}") for i in range(2)]
    jobs += [_Job(("sleep", i), _sleep, {"s": 60.0}, 0.5, f"sleep {i}") for i in range(3)]
    journal = _Recorder()
    lines: list[str] = []

    def progress(line: str) -> None:
        lines.append(line)
        if len(lines) == 2:  # both quick jobs are done, two long ones are running
            os.kill(os.getpid(), signal.SIGINT)

    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt), deferred_interrupts():
        _compute(jobs, 2, progress, journal=journal)
    assert time.monotonic() - t0 < 15.0
    assert sorted(k for k, _ in journal.records) == [("pid", 0), ("pid", 1)]
    assert [line[:6] for line in lines] == ["[1/5] ", "[2/5] "]
    workers = {pid for _, pid in journal.records}
    assert os.getpid() not in workers and not any(alive(p) for p in workers)


def test_a_killed_worker_is_reported_as_such() -> None:
    jobs = [_Job(("pid", 0), _pid, {"i": 0}, 1.0, "pid 0"), _Job(("die",), _die, {}, 0.5, "dies")]
    with pytest.raises(WorkerDied, match="a worker process ended before finishing its job"):
        _compute(jobs, 2, None)


def test_workers_hold_neither_the_journal_nor_the_folder(tmp_path) -> None:
    """The journal is opened (on_start) after the workers are forked, and a forked worker drops
    the folder's lock: a worker that outlived its parent would keep neither."""
    held = tmp_path / "held.jsonl"
    seen = _Recorder()
    with folder_lock(tmp_path):
        fh = []
        _compute(
            [_Job(("files", i), _open_files, {}, 1.0, f"files {i}") for i in range(2)],
            2,
            None,
            journal=seen,
            on_start=lambda: fh.append(open(held, "w")),  # noqa: SIM115 - closed below
        )
        fh[0].close()
    for _, files in seen.records:
        assert str(held) not in files and str(tmp_path) not in files, files


def test_sigterm_stops_like_a_deferred_ctrl_c() -> None:
    from elastica_nlp.runtime.interrupt import check_interrupt, terminate_as_interrupt, terminated

    reached = []
    with pytest.raises(KeyboardInterrupt), deferred_interrupts(), terminate_as_interrupt():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.05)
        reached.append("after the signal")  # not stopped here (it could be inside a solve)
        check_interrupt()
        reached.append("after the check")
    assert reached == ["after the signal"] and terminated()
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
