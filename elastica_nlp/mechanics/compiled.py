"""Compiled pieces: the shooting interval as C code, built once and cached on disk.

The JIT of a whole SX NLP is impractical (megabytes of C, minutes of compilation), but one shooting
interval (``substeps`` RK4 steps of eq. 6-9) and its Jacobian are small: generated with CasADi's
code generator, compiled with the system's C compiler into a shared library kept in a cache folder
(``$ELASTICA_NLP_CACHE``, default ``~/.cache/elastica_nlp``), and loaded with
:func:`casadi.external`. A later process loads the library without compiling. Without a compiler,
or with ``ELASTICA_NLP_COMPILE=0``, the same Function runs in CasADi's virtual machine: the answers
are the same (tests/test_speed.py compares both with the symbolic graph), only slower.
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from .builder import make_interval

__all__ = ["interval_function", "cache_dir", "compiler"]


def cache_dir() -> Path:
    """Folder of the compiled libraries (created on demand)."""
    base = os.environ.get("ELASTICA_NLP_CACHE") or os.path.join(Path.home(), ".cache", "elastica_nlp")
    return Path(base) / f"casadi-{ca.__version__}"


def compiler() -> str | None:
    """The C compiler used (``$CC``, else gcc, cc or clang on the PATH), or None."""
    if os.environ.get("ELASTICA_NLP_COMPILE", "1") == "0":
        return None
    for cc in (os.environ.get("CC"), "gcc", "cc", "clang"):
        if cc and shutil.which(cc):
            return cc
    return None


@functools.lru_cache(maxsize=8)
def interval_function(substeps: int) -> ca.Function:
    """The shooting interval of :func:`elastica_nlp.mechanics.nlp.make_interval`, compiled where possible.

    Falls back to the symbolic Function when no compiler is available or the build fails.
    """
    f = make_interval(substeps)
    cc = compiler()
    if cc is None:
        return f
    try:
        return _external(f, cc)
    except (OSError, subprocess.SubprocessError, RuntimeError):
        return f


def _external(f: ca.Function, cc: str) -> ca.Function:
    digest = hashlib.sha256(f.serialize().encode()).hexdigest()[:16]
    name = f"{f.name()}_{digest}"
    folder = cache_dir()
    lib = folder / f"{name}.so"
    if not lib.exists():
        folder.mkdir(parents=True, exist_ok=True)
        g = ca.Function(name, f.sx_in(), f.call(f.sx_in()), f.name_in(), f.name_out())
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
            cg.add(g)
            cg.add(g.jacobian())  # "jac_<name>": the Jacobian CasADi asks an external for
            src = Path(cg.generate(tmp + os.sep))
            built = Path(tmp) / f"{name}.so"
            subprocess.run(
                [cc, "-O2", "-fPIC", "-shared", str(src), "-o", str(built), "-lm"],
                check=True,
                capture_output=True,
                timeout=120,
            )
            os.replace(built, lib)  # atomic: a concurrent process sees no half-written library
    return ca.external(name, str(lib))
