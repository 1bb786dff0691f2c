"""The optional compiled backend of the circle solver: numba, when it is importable.

With numba installed (``pip install loiterpath[fast]``), :func:`njit` compiles the solver's kernel
(:mod:`._scalar`) in nopython mode, cached on disk (numba's cache: ``__pycache__`` next to the
source, or ``NUMBA_CACHE_DIR``; where no location is writable it compiles once per process). The
compiled kernel gives the same floats as the interpreted one, bit for bit: no fast-math, and the
C library's ``pow`` and ``atan2``/``sin``/``cos`` as in CPython's :mod:`math`.

Environment, read once at import: ``LOITERPATH_NO_JIT=1`` (any value but "" and "0") forces the
interpreted path even with numba installed; so does numba's own ``NUMBA_DISABLE_JIT=1``. The path
is also interpreted where the kernel's bytecode was instrumented on import by a coverage-guided
fuzzer (atheris, see :func:`instrumented`): numba cannot compile it, and the fuzzer is to explore
the Python code. Line coverage (coverage.py) does not see inside compiled code: measure it with
``LOITERPATH_NO_JIT=1``.

Cache caveat (numba's): a cached kernel is invalidated when its own source file changes, not when a
module it reads at compile time does. The kernel therefore takes every table and constant of
:mod:`._families` as arguments; only this module's :func:`njit` options and :mod:`._scalar` itself
are compiled in (edit either and delete ``loiterpath/dubins/__pycache__/*.nb*`` to be safe).
"""

from __future__ import annotations

import os
from typing import Any, Callable, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

#: LOITERPATH_NO_JIT as read at import.
NO_JIT: bool = os.environ.get("LOITERPATH_NO_JIT", "").strip() not in ("", "0")

_numba: Any = None
if not NO_JIT:
    try:
        import numba as _numba
    except ImportError:
        _numba = None
    else:
        if _numba.config.DISABLE_JIT:
            _numba = None

#: True when numba is available and not disabled (see also :func:`instrumented`).
JIT: bool = _numba is not None
#: Which backend runs, for reports ("numba 0.68.1" or "interpreted (...)").
BACKEND: str = (f"numba {_numba.__version__}" if JIT else
                "interpreted (LOITERPATH_NO_JIT)" if NO_JIT else "interpreted (numba not available)")


def instrumented(fn: Callable[..., Any]) -> bool:
    """True if a coverage-guided fuzzer (atheris) rewrote ``fn``'s bytecode (it marks the code)."""
    return "__ATHERIS_INSTRUMENTED__" in fn.__code__.co_consts


def njit(fn: F) -> F:
    """``fn`` compiled by numba in nopython mode (lazily, at its first call), cached on disk where
    possible, when :data:`JIT`; else ``fn`` itself. The compiled function keeps the interpreted one
    as ``.py_func``. A cache that cannot be read or written only costs a compilation."""
    if not JIT:
        return fn
    try:
        disp = _numba.njit(cache=True)(fn)
    except RuntimeError:  # numba found no writable cache location: compile in each process
        return _numba.njit(fn)
    _tolerate_cache_errors(getattr(disp, "_cache", None))
    return disp


def _tolerate_cache_errors(cache: Any) -> None:
    """Make one dispatcher's numba cache treat an unreadable entry as a miss (numba raises on a
    truncated or corrupt file) and a failed write as no write (numba raises on I/O errors)."""
    if cache is None or not hasattr(cache, "load_overload") or not hasattr(cache, "save_overload"):
        return
    load, save = cache.load_overload, cache.save_overload

    def load_overload(*args: Any, **kwargs: Any) -> Any:
        try:
            return load(*args, **kwargs)
        except Exception:  # noqa: BLE001 - any unreadable entry: compile instead
            return None

    def save_overload(*args: Any, **kwargs: Any) -> None:
        try:
            save(*args, **kwargs)
        except Exception:  # noqa: BLE001 - keep the compiled code in memory only
            pass

    cache.load_overload = load_overload
    cache.save_overload = save_overload
