"""Will a run's state fit? An estimate from n, the algorithm and the dtype, against the memory
this process may use, made before anything is written (no numba here).

Bytes per parcel are what results/essay measured (runs.csv: ``bytes_per_parcel``, the solver's
arrays at float32 for the grids and float64 for SPH) with room for what the defaults add
(multigrid levels, MacCormack's scratch, a warm pressure; a quadtree's faces as it refines; SPH
neighbour rows of a crowded state), so that an estimate errs high: the check refuses a run that
cannot fit, not one that merely might not.
"""
from __future__ import annotations

import os
from pathlib import Path

# Upper estimates per parcel at float64 are each algorithm's ``bytes_per_parcel`` in the
# registry (fluidsim/algorithms/*/__init__.py: 64, 800, 400 and 700; measured at the essay's settings: 25 and
# 290-350 bytes at float32, 168 and 288 at float64).
PROCESS_OVERHEAD = 512 * 2 ** 20
"""A trial process before its state: Python, numpy, numba and LLVM (peak RSS 190-270 MB)."""


def estimate_bytes(algorithm: str, n: int, dtype: str = "float64") -> int:
    """Bytes a trial of ``algorithm`` with ``n`` parcels needs, process included (an upper estimate)."""
    from .registry import get

    spec = get(algorithm)  # a validated config's: registered
    per = spec.bytes_per_parcel
    if dtype == "float32" and spec.family == "grid":
        per //= 2
    return int(n) * per + PROCESS_OVERHEAD


def _cgroup_limit() -> int | None:
    """The memory this cgroup may still use (cgroup v2 memory.max - memory.current, or v1's limit)."""
    for limit, used in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                        ("/sys/fs/cgroup/memory/memory.limit_in_bytes", "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        try:
            text = Path(limit).read_text().strip()
        except OSError:
            continue
        if text == "max" or not text.isdigit() or int(text) >= 2 ** 60:
            return None
        try:
            current = int(Path(used).read_text().strip())
        except (OSError, ValueError):
            current = 0
        return max(int(text) - current, 0)
    return None


def available_bytes() -> int | None:
    """Memory a new process may use now: MemAvailable, capped by the cgroup's limit (None if unknown)."""
    found = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                found = int(line.split()[1]) * 1024
                break
    except (OSError, ValueError, IndexError):
        pass
    if found is None:
        try:
            found = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            found = None
    limit = _cgroup_limit()
    if limit is not None:
        found = limit if found is None else min(found, limit)
    return found


def _size(value: int) -> str:
    for unit, scale in (("TiB", 2 ** 40), ("GiB", 2 ** 30), ("MiB", 2 ** 20)):
        if value >= scale:
            return f"{value / scale:.1f} {unit}"
    return f"{value / 2 ** 10:.0f} KiB"


def memory_problem(configs, available: int | None = None, at_once: int = 1) -> str | None:
    """One line naming the largest run of ``configs`` (RunConfigs) whose state cannot fit, or None;
    ``at_once`` trials run together (``--workers K``: K of the largest, an upper estimate)."""
    available = available_bytes() if available is None else available
    if available is None:
        return None
    worst = None
    for config in configs:
        need = at_once * estimate_bytes(config.algorithm, config.n, str(config.solver.get("dtype", "float64")))
        if need > available and (worst is None or need > worst[0]):
            worst = (need, config)
    if worst is None:
        return None
    need, config = worst
    together = f", {at_once} trials at once," if at_once > 1 else ""
    fix = "lower n or --workers" if at_once > 1 else "lower n"
    return (f"n: {config.n:,} parcels of {config.algorithm} ({config.name}){together} need about {_size(need)} of "
            f"memory and {_size(available)} is available; {fix}")


def peak_rss_bytes() -> int:
    """This process's peak resident set: Linux's VmHWM (which ``reset_peak_rss`` can reset),
    else getrusage's ru_maxrss (the process's lifetime peak)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    import resource
    import sys

    scale = 1 if sys.platform == "darwin" else 1024  # bytes on macOS, KiB elsewhere
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * scale


def reset_peak_rss() -> bool:
    """Set this process's peak resident set back to what it holds now (Linux >= 4.0: writing 5
    to /proc/self/clear_refs), so the next ``peak_rss_bytes`` is the peak since. False where
    the reset is not available: the peak then stays the process's."""
    try:
        with open("/proc/self/clear_refs", "w") as handle:
            handle.write("5")
        return True
    except OSError:
        return False
