"""Numba flags and the cache folder they compile into (no numba import here).

Numba's cache index keys an entry on the function's own source file and bytecode only: not on
the compile flags, and not on callees in other files. A changed flag, or a changed ``set_bnd``
inlined into an unchanged ``advect``, would load stale machine code. So every cache folder
fluidsim uses is keyed by ``cache_tag``, a hash of the flags, numba's version and the source of
every kernel module: fluidsim's own (fluidsim/kernels/, subpackages included) and those each
registered algorithm names in ``AlgorithmSpec.kernels`` (a plugin's). The runner computes it
where trials start (fluidsim.runner.timing) and hands each trial its folder; this module reads
no registry (kernels/ imports only kernels/, the standard library, numpy, numba and llvmlite).
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
from collections.abc import Callable, Iterable
from importlib import metadata
from pathlib import Path

CONTRACT = os.environ.get("FLUIDSIM_CONTRACT", "1") != "0"
"""FMA contraction (fastmath={'contract'}); FLUIDSIM_CONTRACT=0 turns it off, e.g. to compare two
kernels operation for operation (LLVM fuses differently in differently shaped code)."""

JIT_FLAGS = {"cache": True, "fastmath": {"contract"} if CONTRACT else False, "error_model": "numpy",
             "boundscheck": False}
"""Flags of every serial kernel (nopython is implied by njit); recorded in meta.json."""

PARALLEL_FLAGS = dict(JIT_FLAGS, parallel=True)
"""Flags of the threaded kernels (``prange`` over independent rows only)."""

EXACT_FLAGS = dict(JIT_FLAGS, fastmath=False)
"""Flags of the few helpers whose arithmetic must round the same in every loop that inlines them
(``advection.bilinear``): no FMA contraction. Where an expression offers LLVM two products to
fuse into one add (``s0 * A + s1 * B``), it picks by the shape of the loop around it, so a serial
loop and its threaded row blocks rounded the same cell differently (one float32 ulp, on an AMD
EPYC): without contraction every operation rounds as written, whatever inlines it."""


HOME_KERNELS: list[Callable[[], Iterable[str]]] = []
"""Where a process the runner did not start (tests, benchmarks, the Python API) learns the
registered homes' kernel modules: fluidsim/__init__.py hands in the registry's
(``registry.kernel_modules``). A hook, not an import: kernels/ imports only kernels/."""


def kernel_sources(modules: Iterable[str] = ()) -> list[Path]:
    """Every source file compiled kernels may depend on: fluidsim/kernels/**/*.py, then
    ``modules`` (kernel modules or packages outside it), found without importing them."""
    sources = sorted(Path(__file__).resolve().parent.rglob("*.py"))
    for module in modules:
        found = importlib.util.find_spec(module)
        if found is None or found.origin is None:
            raise ImportError(f"kernel module {module!r} (named by a registered algorithm) cannot be found")
        if found.submodule_search_locations:
            sources += sorted(p for d in found.submodule_search_locations for p in Path(d).rglob("*.py"))
        else:
            sources.append(Path(found.origin))
    return sources


def cache_tag(modules: Iterable[str] = ()) -> str:
    """A hash of the flags, numba's version and the source of fluidsim/kernels/ and ``modules``:
    the name of the cache folder of code compiled from exactly these."""
    digest = hashlib.sha1()
    try:
        digest.update(metadata.version("numba").encode())
    except metadata.PackageNotFoundError:
        pass
    for flags in (PARALLEL_FLAGS, EXACT_FLAGS):
        digest.update(repr(sorted((k, sorted(v) if isinstance(v, set) else v) for k, v in flags.items())).encode())
    root = Path(__file__).resolve().parent
    for source in kernel_sources(modules):
        digest.update((str(source.relative_to(root)) if source.is_relative_to(root) else source.name).encode())
        digest.update(source.read_bytes())
    return digest.hexdigest()[:12]


def home_kernel_modules() -> tuple[str, ...]:
    """The registered homes' kernel modules, as HOME_KERNELS gives them (none where no hook is set)."""
    return tuple(m for hook in HOME_KERNELS for m in hook())


def cache_root() -> Path:
    """$FLUIDSIM_CACHE_DIR, or ~/.cache/fluidsim/numba (under $XDG_CACHE_HOME if set)."""
    env = os.environ.get("FLUIDSIM_CACHE_DIR")
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "fluidsim" / "numba"


def default_cache_dir() -> Path:
    """The cache of a process the runner did not start: cache_root() / the tag over kernels/ and
    the registered homes' kernel modules (the runner passes its trials theirs, NUMBA_CACHE_DIR)."""
    return cache_root() / cache_tag(home_kernel_modules())
