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


class Variants:
    """A kernel compiled once per value of a module-level switch that its source reads (a global
    bool numba freezes as a constant and prunes the branches of): ``kernel[value]`` is the
    dispatcher of that value, so a run compiles only the code its setting reaches (the quadtree's
    lookup: its cell map's kernels, or Samet's search, never both). Each variant is a copy of the
    function named ``<name>_<suffix>`` (numba's cache keeps them apart, as jit_parallel's twin),
    made on first use, once its module holds all its globals."""

    def __init__(self, function, switch: str, suffixes: dict):
        self.py_func, self.switch, self.suffixes = function, switch, suffixes
        self.__name__, self.__qualname__, self.__doc__ = function.__name__, function.__qualname__, function.__doc__
        self.__module__ = function.__module__
        self._made: dict = {}

    def __getitem__(self, value):
        found = self._made.get(value)
        if found is None:
            suffix = self.suffixes[value]
            scope = dict(self.py_func.__globals__)
            scope[self.switch] = value
            twin = types.FunctionType(self.py_func.__code__, scope, f"{self.py_func.__name__}_{suffix}",
                                      self.py_func.__defaults__, self.py_func.__closure__)
            twin.__qualname__ = f"{self.py_func.__qualname__}_{suffix}"
            twin.__doc__ = self.py_func.__doc__
            found = self._made[value] = njit(**JIT_FLAGS)(twin)
        return found

    def named(self, suffix: str):
        """The variant whose name ends in ``_<suffix>``, or None."""
        for value, known in self.suffixes.items():
            if known == suffix:
                return self[value]
        return None


def jit_variants(switch: str, **suffixes):
    """``@jit_variants("USE_MAP", map=True, tree=False)``: a Variants kernel (``kernel[True]``
    is ``<name>_map``)."""
    by_value = {value: suffix for suffix, value in suffixes.items()}
    return lambda function: Variants(function, switch, by_value)


def for_threads(kernel, threads: int):
    """``kernel`` where a run has 2+ threads, else its serial twin (same results, bit for bit:
    a prange loop's items are independent)."""
    return kernel if threads > 1 else kernel.serial


@jit
def runtime_probe(values):
    """A trivial kernel. The first compiled or cached call in a process also initialises
    numba's runtime (LLVM, ~150 ms); the runner calls this first and records that time apart."""
    return values.shape[0]
