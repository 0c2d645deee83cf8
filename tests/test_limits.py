"""Bounded inputs (issue 20, items 5-7): friction coefficients, physical set-ups, sweep cases, samples
of a calibration, output folders and Dask schedulers are refused with one line, before any work,
beyond documented limits; and inside the limits every derived scale is a finite number."""

from __future__ import annotations

import math
import os
import re
import socket
import threading
import time

import numpy as np
import pytest

from elastica_nlp import Friction, Measurements, MeasurementsError, PhysicalSetup, calibrate
from elastica_nlp.cli.app import main
from elastica_nlp.cli.sweep import check_scheduler
from elastica_nlp.model.inputs import MAX_MU_CLAMP, MAX_MU_WALL
from elastica_nlp.model.units import EI_RANGE, LENGTH_RANGE_M, YOUNGS_MODULUS_RANGE
from elastica_nlp.studies.measurements import MAX_SAMPLES
from elastica_nlp.studies.sweep import MAX_SWEEP_CASES, grid_cases, normalise_cases, sweep, zip_cases


def run(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("elastica-nlp: error: "), err
    return lines[0]


# -- friction ------------------------------------------------------------------------------------
@pytest.mark.parametrize("name, hi", [("mu_wall", MAX_MU_WALL), ("mu_clamp", MAX_MU_CLAMP)])
def test_friction_is_bounded(name: str, hi: float) -> None:
    assert getattr(Friction(**{name: hi}), name) == hi
    for bad in (math.nextafter(hi, math.inf), 1e308):
        with pytest.raises(ValueError, match=re.escape(f"{name} must be <= {hi:g} [dimensionless], got")):
            Friction(**{name: bad})


def test_huge_clamp_friction_is_refused_before_ipopt(capsys) -> None:
    """--mu-clamp 1e308 stalled in Ipopt (the clamp's friction condition overflows)."""
    rc, out, err = run(capsys, "max-insertion", "--mu-clamp", "1e308", "-q")
    assert rc == 2 and out == ""
    assert "mu_clamp must be <= 1e+12" in one_error_line(err) and "(option --mu-clamp)" in err


# -- physical set-up -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kw, match",
    [
        ({"r_o": 1e-300, "r_i": 5e-301, "EI": 1e-3}, "r_o must lie in"),
        ({"r_o": 1e4, "r_i": 0.5e4, "EI": 1e-3}, "r_o must lie in"),
        ({"r_o": 0.1, "r_i": 0.08, "EI": 1e308}, "EI must lie in"),
        ({"r_o": 0.1, "r_i": 0.08, "EI": 1e-20}, "EI must lie in"),
    ],
)
def test_physical_setup_is_bounded(kw: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        PhysicalSetup(**kw)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"E": 10 * YOUNGS_MODULUS_RANGE[1]}, r"E must lie in \[1000, 1e\+13\] \[Pa\]"),
        ({"E": 0.1 * YOUNGS_MODULUS_RANGE[0]}, "E must lie in"),
        ({"b": 0.1 * LENGTH_RANGE_M[0]}, "b must lie in"),
    ],
)
def test_strip_section_is_bounded(kw: dict, match: str) -> None:
    args = {"r_o": 0.1, "r_i": 0.08, "E": 205e9, "b": 0.046, "h": 1e-4, **kw}
    with pytest.raises(ValueError, match=match):
        PhysicalSetup.from_rectangular_section(**args)


@pytest.mark.parametrize("r_o", LENGTH_RANGE_M)
@pytest.mark.parametrize("EI", EI_RANGE)
def test_every_scale_is_finite_at_the_corners_of_the_ranges(r_o: float, EI: float) -> None:
    """Inside the ranges the scales and the converted values of large results are normal doubles
    (r_o = 1e-300 m made the force scale overflow after the computation)."""
    setup = PhysicalSetup(r_o=r_o, r_i=0.8 * r_o, EI=EI)
    values = [setup.force_scale, setup.moment_scale, setup.distributed_scale]
    values += [setup.force_to_newton(1e4), setup.length_to_mm(1e3), setup.energy_to_millijoule(1e4)]
    values += [setup.force_from_newton(1.0), setup.length_from_mm(1.0)]
    assert all(math.isfinite(v) and v > 0 for v in values), values


def test_si_extremes_are_refused_before_the_computation(capsys, tmp_path) -> None:
    out = tmp_path / "res"
    rc, _, err = run(capsys, "max-insertion", "--r-outer", "1e-300", "--r-inner", "5e-301", "--EI", "1e-3",
                     "--out", str(out), "-q")  # fmt: skip
    assert rc == 2 and "r_o must lie in [1e-06, 1000] [m], got 1e-300" in one_error_line(err)
    assert not out.exists()
    rc, _, err = run(capsys, "max-insertion", "--r-outer", "0.1", "--r-inner", "0.08", "--EI", "1e308", "-q")
    assert rc == 2 and "EI must lie in" in one_error_line(err)


# -- sweep cases -------------------------------------------------------------------------------------
def test_a_grid_beyond_the_limit_is_refused_before_it_is_built() -> None:
    big = range(1000)  # 1000 x 1000 cases: refused from the lengths, without the product
    with pytest.raises(
        ValueError, match=f"at most {MAX_SWEEP_CASES} cases, got 1000000 .*1000 psi_deg x 1000"
    ):
        grid_cases(psi_deg=big, mu_wall=big)
    with pytest.raises(ValueError, match=f"at most {MAX_SWEEP_CASES} cases, got {MAX_SWEEP_CASES + 1}"):
        zip_cases(mu_wall=range(MAX_SWEEP_CASES + 1))
    cases = [{}] * (MAX_SWEEP_CASES + 1)
    with pytest.raises(ValueError, match=f"at most {MAX_SWEEP_CASES} cases"):
        normalise_cases(cases, "max-insertion")
    with pytest.raises(ValueError, match=f"at most {MAX_SWEEP_CASES} cases"):
        sweep(cases, run="max-insertion", workers=1)
    assert len(grid_cases(psi_deg=range(100), mu_wall=range(1000))) == MAX_SWEEP_CASES


def test_a_sweep_of_a_million_cases_writes_nothing(capsys, tmp_path) -> None:
    """It started, and wrote a 132 MB header."""
    vals = [str(0.01 * i) for i in range(100)]
    out = tmp_path / "sweep"
    rc, _, err = run(capsys, "sweep", "max-insertion", "--psi-deg", *[str(100 + 0.5 * i) for i in range(100)],
                     "--mu-wall", *vals, "--mu-clamp", *vals, "--out", str(out), "-q")  # fmt: skip
    assert rc == 2 and "got 1000000" in one_error_line(err)
    assert not out.exists()


def test_a_cases_file_beyond_the_limit_is_refused(capsys, tmp_path) -> None:
    f = tmp_path / "cases.json"
    f.write_text("[" + ",".join(["{}"] * (MAX_SWEEP_CASES + 1)) + "]")
    rc, _, err = run(capsys, "sweep", "max-insertion", "--cases", str(f), "-q")
    line = one_error_line(err)
    assert rc == 2 and f"holds {MAX_SWEEP_CASES + 1} cases, more than the {MAX_SWEEP_CASES}" in line
    assert str(f) in line


# -- calibration samples -----------------------------------------------------------------------------
def test_too_many_samples_are_refused(capsys, tmp_path) -> None:
    n = MAX_SAMPLES + 1
    with pytest.raises(MeasurementsError, match=f"{n} samples, at most {MAX_SAMPLES}"):
        Measurements(dl_A=np.linspace(0.0, 0.1, n), dl_B=np.zeros(n))
    f = tmp_path / "long.csv"
    f.write_text("dl_A,dl_B\n" + "".join(f"{1e-5 * i!r},0.0\n" for i in range(n)))
    rc, _, err = run(capsys, "calibrate", str(f), "-q")
    assert rc == 2 and f"{n} samples, at most {MAX_SAMPLES} can be fitted" in one_error_line(err)
    assert len(Measurements(dl_A=np.zeros(MAX_SAMPLES), dl_B=np.zeros(MAX_SAMPLES)).dl_A) == MAX_SAMPLES


@pytest.mark.filterwarnings("ignore::elastica_nlp.NonIdentifiableWarning")  # B never slips in it
def test_a_fit_shows_the_samples_of_the_history_it_solves() -> None:
    """The bar's state follows the samples inside each model evaluation (a long history showed
    nothing for minutes)."""
    from elastica_nlp import CircularChannel

    class Bar:
        def __init__(self) -> None:
            self.lines: list[str] = []
            self.states: list[str] = []

        def __call__(self, msg: str) -> None:
            self.lines.append(msg)

        def advance(self, n: int = 1, *, state: str | None = None) -> None:
            assert n == 0  # a unit of the bar is a whole history
            self.states.append(state or "")

    u = np.linspace(0.01, 0.12, 12)
    data = Measurements(dl_A=u, dl_B=np.zeros(u.size))
    bar = Bar()
    calibrate(data, CircularChannel.from_degrees(150.0, 0.8), fit=("mu_wall",), max_nfev=1, progress=bar)
    first = [s for s in bar.states if s.startswith("history 1: ")]
    assert first and first[0].startswith("history 1: [1/12] dl_A = ")
    assert any(s.startswith("history 1: [11/12]") for s in first)
    assert bar.lines and bar.lines[0].startswith("calibration: history 1: ")


# -- output folders ----------------------------------------------------------------------------------
@pytest.mark.parametrize("folder", ["/", "/etc", "/usr/local/results", "/proc/self"])
def test_system_folders_are_refused(capsys, folder: str) -> None:
    rc, out, err = run(capsys, "max-insertion", "--out", folder, "-q")
    assert rc == 2 and out == ""
    line = one_error_line(err)
    assert f"--out {folder!r} is " in line and ("root of the file system" in line or "system folder" in line)


def test_a_link_to_the_root_is_the_root(capsys, tmp_path) -> None:
    link = tmp_path / "root"
    link.symlink_to("/")
    rc, _, err = run(capsys, "paper", "--out", str(link), "-q")
    assert rc == 2 and "is the root of the file system" in one_error_line(err)
    rc, _, err = run(capsys, "sweep", "max-insertion", "--out", str(link / "etc"), "-q")
    assert rc == 2 and "is the system folder /etc" in one_error_line(err)


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_folder_that_is_not_writable_is_refused(capsys, tmp_path) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        rc, _, err = run(capsys, "max-insertion", "--out", str(ro), "-q")
    finally:
        ro.chmod(0o700)
    assert rc == 2 and "is not a writable folder" in one_error_line(err)


# -- Dask schedulers ---------------------------------------------------------------------------------
WAIT = 1.0  # the scheduler's time to answer in these tests [s]
SLACK = 1.5  # what refusing may take beyond it [s]


@pytest.fixture
def server():
    """``server(reply)``: a local TCP server on 127.0.0.1 that accepts every connection and sends
    ``reply`` (None: nothing, ever); its address. Closed at the end of the test."""
    socks: list[socket.socket] = []

    def start(reply: bytes | None) -> str:
        srv = socket.create_server(("127.0.0.1", 0))
        socks.append(srv)

        def serve() -> None:
            while True:
                try:
                    conn, _ = srv.accept()
                except OSError:
                    return
                socks.append(conn)
                if reply is not None:
                    conn.sendall(reply)

        threading.Thread(target=serve, daemon=True).start()
        return f"tcp://127.0.0.1:{srv.getsockname()[1]}"

    yield start
    for s in socks:
        s.close()


def _refused_in_time(address: str, match: str) -> None:
    t0 = time.monotonic()
    with pytest.raises(ValueError, match=match) as exc:
        check_scheduler(address, WAIT)
    assert time.monotonic() - t0 < WAIT + SLACK
    assert "\n" not in str(exc.value)


def test_a_server_that_sends_garbage_is_not_a_scheduler(server) -> None:
    """An HTTP answer read as Dask's length prefix asked for 2.8 EiB."""
    _refused_in_time(
        server(b"HTTP/1.1 400 Bad Request\r\n\r\n"), "is not a Dask scheduler: its first bytes b'HTTP/1.1'"
    )


def test_a_plausible_length_with_garbage_is_not_a_scheduler(server) -> None:
    _refused_in_time(
        server(b"\x10" + b"\x00" * 7 + b"not a handshake!"), "its first message is not a Dask handshake"
    )


def test_a_server_that_never_answers_is_refused_in_time(server) -> None:
    """It kept the command waiting past Dask's 30 s connect timeout (which covers the connection only)."""
    _refused_in_time(server(None), f"did not answer within {WAIT:g} s")


def test_an_unroutable_address_is_refused_in_time() -> None:
    # dropped packets time out; a network without a route, or a proxy that accepts and stays silent,
    # is refused sooner or at the timeout
    _refused_in_time("tcp://10.255.255.1:8786", "did not answer within|cannot connect to")


def test_a_closed_port_is_refused_at_once() -> None:
    with socket.create_server(("127.0.0.1", 0)) as s:
        port = s.getsockname()[1]  # closed again when the block ends
    _refused_in_time(f"tcp://127.0.0.1:{port}", "cannot connect to the Dask scheduler")


def test_a_dask_scheduler_passes_the_check() -> None:
    import asyncio

    from distributed import Scheduler

    async def check() -> None:
        async with Scheduler(host="127.0.0.1", port=0, dashboard=False) as s:
            await asyncio.get_running_loop().run_in_executor(None, check_scheduler, s.address, 5.0)

    asyncio.run(check())


def test_the_command_refuses_a_silent_scheduler_in_one_line(capsys, server) -> None:
    rc, out, err = run(
        capsys, "sweep", "max-insertion", "--dask", server(None), "--dask-timeout", str(WAIT), "-q"
    )
    assert rc == 2 and out == ""
    assert f"did not answer within {WAIT:g} s" in one_error_line(err)
    rc, _, err = run(capsys, "sweep", "max-insertion", "--dask", server(None), "--dask-timeout", "1e4", "-q")
    assert rc == 2 and "dask_timeout must lie in (0, 600]" in one_error_line(err)
