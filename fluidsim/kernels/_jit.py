"""The one place where kernels get their numba decorators.

``fastmath`` is limited to ``contract``: LLVM may fuse ``a * b + c`` into one FMA (one rounding
instead of two), as GCC does by default at -O3 for the C baselines. No other fast-math flag is
set: ``nnan``/``ninf`` would let LLVM assume no NaN/inf and silently delete the runner's blow-up
checks, and ``reassoc`` would reorder sums (machine-dependent conservation figures).
``cache=True`` writes compiled code under ``NUMBA_CACHE_DIR``. The runner points that at an
empty folder for ``jit: cold`` and at ``default_cache_dir()`` for ``jit: cached``; a process
that did not set it (tests, benchmarks, a notebook) also uses ``default_cache_dir()``.
"""
import os

import numba
from numba import njit, prange  # noqa: F401  (prange re-exported for kernels)

from .flags import JIT_FLAGS, PARALLEL_FLAGS, default_cache_dir

if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = str(default_cache_dir())

jit = njit(**JIT_FLAGS)
jit_parallel = njit(**PARALLEL_FLAGS)


@jit
def runtime_probe(values):
    """A trivial kernel. The first compiled or cached call in a process also initialises
    numba's runtime (LLVM, ~150 ms); the runner calls this first and records that time apart."""
    return values.shape[0]
