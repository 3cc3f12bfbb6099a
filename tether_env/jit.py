"""The project's numba settings, in one place.

``njit`` compiles a kernel (cached on disk, no fast-math, so results are the
same bit for bit as the plain-Python arithmetic); ``jitable`` keeps a function
plain Python for Python callers and inlines it into compiled callers.
Without numba both are the identity, so the equations stay usable.
"""

from __future__ import annotations

from typing import Any

try:  # numba is a hard dependency; the fallback keeps the equations usable without it.
    import numba
    from numba.extending import register_jitable

    njit: Any = numba.njit(cache=True, fastmath=False, nogil=True)
    jitable: Any = register_jitable
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only without numba
    HAVE_NUMBA = False

    def njit(func: Any) -> Any:
        return func

    def jitable(func: Any) -> Any:
        return func


def specialize(kernel: Any, *args: Any) -> Any:
    """The compiled entry point of numba ``kernel`` for the types of ``args`` (compiled if needed).

    Calling it skips numba's per-call type dispatch, which costs several microseconds for
    NamedTuple arguments (a third of a single env's step); the caller must keep passing
    arguments of exactly these types (C-contiguous arrays of the same dtypes and ranks).
    """
    if not HAVE_NUMBA:
        return kernel
    signature = tuple(numba.typeof(a) for a in args)
    kernel.compile(signature)
    return kernel.overloads[signature].entry_point


__all__ = ["HAVE_NUMBA", "jitable", "njit", "specialize"]
