"""Single-threaded BLAS while the reference runs.

The reference factorises many small dense matrices (KKT systems of 100-400 unknowns). On a
shared machine OpenBLAS's threads then spin against other processes: a 200 x 200 solve took 25 ms
with the default threads and 0.7 ms with one (measured here, 2 cores under load). numpy and
scipy each bundle their own OpenBLAS; both are set to one thread inside :func:`single_threaded`
and restored afterwards. Where the libraries or their symbols are not found this does nothing.
"""

from __future__ import annotations

import ctypes
import functools
import importlib.util
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path

__all__ = ["single_threaded", "one_blas_thread"]

#: (library file pattern under <package>.libs, set symbol, get symbol)
_CANDIDATES = (
    (
        "numpy",
        "libscipy_openblas64_*",
        "scipy_openblas_set_num_threads64_",
        "scipy_openblas_get_num_threads64_",
    ),
    ("scipy", "libscipy_openblas-*", "scipy_openblas_set_num_threads", "scipy_openblas_get_num_threads"),
)


@lru_cache(maxsize=1)
def _controls() -> tuple[tuple, ...]:
    found = []
    for package, pattern, set_name, get_name in _CANDIDATES:
        spec = importlib.util.find_spec(package)
        if spec is None or not spec.submodule_search_locations:
            continue
        libs = Path(next(iter(spec.submodule_search_locations))).parent / f"{package}.libs"
        for so in sorted(libs.glob(pattern)):
            try:
                lib = ctypes.CDLL(str(so))
                found.append((getattr(lib, set_name), getattr(lib, get_name)))
            except (OSError, AttributeError):
                continue
    return tuple(found)


@contextmanager
def single_threaded():
    """Run the body with one BLAS thread in numpy's and scipy's OpenBLAS (re-entrant)."""
    saved = []
    for set_threads, get_threads in _controls():
        saved.append((set_threads, int(get_threads())))
        set_threads(1)
    try:
        yield
    finally:
        for set_threads, n in saved:
            set_threads(n)


def one_blas_thread(fn):
    """Decorator: run ``fn`` inside :func:`single_threaded`."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with single_threaded():
            return fn(*args, **kwargs)

    return wrapper
