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
import types

import numba
from numba import njit

from .flags import EXACT_FLAGS, JIT_FLAGS, PARALLEL_FLAGS, default_cache_dir

if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = str(default_cache_dir())

jit = njit(**JIT_FLAGS)

jit_inline = njit(inline="always", **JIT_FLAGS)
"""A helper inlined into its callers in numba's IR, where a call per item of a loop is costly
(quadtree multigrid's leaf residual: 4.5-8x slower as a plain jit call, measured)."""

jit_exact = njit(**EXACT_FLAGS)
"""A helper without FMA contraction (flags.EXACT_FLAGS): it rounds the same in every loop."""


def jit_parallel(function):
    """A threaded kernel (``parallel=True``, ``prange`` over independent items) with a serial
    twin as its ``.serial``: the same source compiled without threads, for runs with one
    thread, where the parallel lowering only costs compile time (pairs_cells: 1.9 s against
    0.64 s). The twin is a copy of the function under the name ``<name>_serial``, so numba's
    cache (whose index ignores compile flags) keeps the two apart. Both compile on first call."""
    twin = types.FunctionType(function.__code__, function.__globals__, function.__name__ + "_serial",
                              function.__defaults__, function.__closure__)
    twin.__qualname__ = function.__qualname__ + "_serial"
    twin.__doc__ = function.__doc__
    dispatcher = njit(**PARALLEL_FLAGS)(function)
    dispatcher.serial = njit(**JIT_FLAGS)(twin)
    return dispatcher


def for_threads(kernel, threads: int):
    """``kernel`` where a run has 2+ threads, else its serial twin (same results, bit for bit:
    a prange loop's items are independent)."""
    return kernel if threads > 1 else kernel.serial


@jit
def runtime_probe(values):
    """A trivial kernel. The first compiled or cached call in a process also initialises
    numba's runtime (LLVM, ~150 ms); the runner calls this first and records that time apart."""
    return values.shape[0]
