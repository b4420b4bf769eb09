"""The one switch between compiled and plain-Python kernels.

Kernels (physics derivative, RK4 step, control laws, nearest-point search) are written once,
as plain Python over float64 numpy arrays, and decorated with :func:`njit`. With numba
installed they are compiled on first use and cached on disk; with ``DIFFTRAJ_NO_JIT=1`` in the
environment (or numba missing) the very same source runs as plain Python. Tests run both and
compare the numbers, so the compiled path can never drift from the readable one.

Shared by ``simulator`` and ``autopilot``: it is configuration of the build, not physics.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from types import ModuleType

JIT_DISABLED = os.environ.get("DIFFTRAJ_NO_JIT", "") not in ("", "0")


def _source_cache_dir() -> str:
    """A numba cache folder named after a hash of every kernel source file.

    numba's cache only checks the file that defines a function, so a kernel that calls a
    helper in another module would keep running stale machine code after that module is
    edited. Keying the whole cache on all sources makes any edit recompile everything.
    """
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha1()
    for package in ("sitl_common", "simulator", "autopilot"):
        for path in sorted((root / package).rglob("*.py")):
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(path.read_bytes())
    return str(root / ".numba_cache" / digest.hexdigest()[:16])


def _load_numba() -> ModuleType | None:
    """numba, or None when it is missing or switched off (DIFFTRAJ_NO_JIT)."""
    if JIT_DISABLED:
        return None
    os.environ.setdefault("NUMBA_CACHE_DIR", _source_cache_dir())
    try:  # pragma: no cover - exercised by whichever environment runs the suite
        import numba
    except ImportError:
        return None
    return numba


_numba = _load_numba()

JIT_ENABLED = _numba is not None


def njit(fn=None, **kwargs):
    """``numba.njit(cache=True, fastmath=False)`` or the identity when JIT is off.

    The compiled function keeps the Python original as ``.py_func`` (numba's attribute); the
    identity decorator sets the same attribute so tests can call ``f.py_func`` either way.
    """

    def wrap(f):
        if _numba is None:
            f.py_func = f
            return f
        options = {"cache": True, "nogil": True}
        options.update(kwargs)
        return _numba.njit(**options)(f)

    return wrap(fn) if fn is not None else wrap
