"""The one place where numba flags are set, so every kernel compiles the same way.

``fastmath`` stays off: it lets LLVM assume no NaN/inf, which silently disables the
runner's blow-up checks and makes conservation sums machine-dependent.
``cache=True`` writes compiled code under ``NUMBA_CACHE_DIR``; the runner points that
at an empty folder for ``jit: cold`` and at a persistent one for ``jit: cached``.
"""
from numba import njit, prange  # noqa: F401  (prange re-exported for kernels)

JIT_FLAGS = {"cache": True, "fastmath": False, "error_model": "numpy", "boundscheck": False}
"""Flags of every serial kernel (nopython is implied by njit); recorded in meta.json."""

PARALLEL_FLAGS = dict(JIT_FLAGS, parallel=True)
"""Flags of the threaded kernels (``prange`` over independent rows only)."""

jit = njit(**JIT_FLAGS)
jit_parallel = njit(**PARALLEL_FLAGS)
