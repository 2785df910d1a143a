"""Numba's JIT events, read as durations, and the environment of each JIT mode.

``numba:compile`` fires around every compilation; ``numba:compiler_lock`` around every
acquisition of the compiler lock, which covers compiling *and* loading from the cache.
Both nest (a kernel's callees compile inside it), so only outermost events are timed.
"""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

COMPILE_EVENT = "numba:compile"
LOCK_EVENT = "numba:compiler_lock"


def _outermost_timer():
    """A numba event Listener summing the wall time of outermost start/end pairs."""
    from numba.core.event import Listener

    class OutermostTimer(Listener):
        def __init__(self):
            self.depth = 0
            self.started = 0
            self.total_ns = 0

        def on_start(self, event):
            if self.depth == 0:
                self.started = time.perf_counter_ns()
            self.depth += 1

        def on_end(self, event):
            self.depth -= 1
            if self.depth == 0:
                self.total_ns += time.perf_counter_ns() - self.started

    return OutermostTimer()


class JitEvents:
    """Compile and JIT (compile + cache-load) nanoseconds since the last ``take()``."""

    def __init__(self):
        self._compile = _outermost_timer()
        self._lock = _outermost_timer()
        self._seen = (0, 0)
        from numba.core import event

        event.register(COMPILE_EVENT, self._compile)
        event.register(LOCK_EVENT, self._lock)

    def close(self) -> None:
        """Stop listening (a reused worker runs many trials: each one's listeners go with it)."""
        from numba.core import event

        event.unregister(COMPILE_EVENT, self._compile)
        event.unregister(LOCK_EVENT, self._lock)

    def take(self) -> tuple[int, int]:
        """(compile_ns, jit_ns) accumulated since the previous call."""
        now = (self._compile.total_ns, self._lock.total_ns)
        compile_ns, jit_ns = now[0] - self._seen[0], now[1] - self._seen[1]
        self._seen = now
        return compile_ns, max(jit_ns, compile_ns)


def cache_tag() -> str:
    """The kernel cache tag, computed where trials start: over fluidsim/kernels/ and the kernel
    modules of every registered algorithm (fluidsim.kernels.flags.cache_tag)."""
    from ..kernels.flags import cache_tag as tag_of
    from ..registry import kernel_modules

    return tag_of(kernel_modules())


def persistent_cache_dir() -> Path:
    """Where ``jit: cached`` keeps numba's cache: cache_root() / cache_tag()."""
    from ..kernels.flags import cache_root

    return cache_root() / cache_tag()


def jit_environment(jit: str, threads: int, cache_dir: str | Path | None) -> dict[str, str]:
    """Environment variables of a trial process for a JIT mode (merged over os.environ)."""
    env = dict(os.environ)
    env.pop("NUMBA_DISABLE_JIT", None)
    env["NUMBA_NUM_THREADS"] = str(threads)
    env["PYTHONHASHSEED"] = "0"
    if jit == "off":
        env["NUMBA_DISABLE_JIT"] = "1"
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    return env


def fresh_cache_dir(scratch: str | Path | None = None) -> str:
    """An empty folder for one cold trial's numba cache, under ``scratch`` where given (the
    caller removes it)."""
    from ..diskfull import full_as

    with full_as(scratch or tempfile.gettempdir()):
        if scratch is not None:
            Path(scratch).mkdir(parents=True, exist_ok=True)
        return tempfile.mkdtemp(prefix="fluidsim-numba-", dir=scratch)
