"""``solver.schedule: auto``: which of the schedules that give lexicographic Gauss-Seidel's bits runs
fastest here, measured once per machine and kept, as FFTW keeps its wisdom.

The plain loop and the wavefront (five sweeps in flight on rows two apart, pipelined over the
threads where there are two or more) give the same fields bit for bit, so the choice is one of
speed alone, and it depends on the CPU: on an Intel Xeon the wavefront ran the essay's frame 2.6x
faster than the plain loop at 1024^2; on an AMD EPYC 0.89x. A short probe times both on arrays of
the run's size, dtype, boundary kind (walls, periodic, obstacles) and thread count, ten sweeps a
solve, alternating, the median of five rounds, and keeps the faster in the wisdom file
(``wisdom_path()``: $FLUIDSIM_WISDOM, else wisdom.json beside the numba cache root, outside any
cold cache), keyed by the CPU model and the kernels' source (a kernel change measures again).
A later run of the same key reads it and probes nothing. Runs where lexicographic sweeps do not
run (red-black ordering without obstacles) choose nothing.
"""
from __future__ import annotations

import json
import os
import statistics
import time
from pathlib import Path

import numpy as np

CANDIDATES = ("plain", "wavefront")
"""The schedules that give the plain loop's bits (their tunings will join them here)."""

ROUNDS = 5


def wisdom_path() -> Path:
    from ...kernels.flags import cache_root

    return Path(os.environ.get("FLUIDSIM_WISDOM") or cache_root().parent / "wisdom.json")


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    import platform

    return platform.processor() or platform.machine()


def runs_lexicographic(params, masked: bool) -> bool:
    """Whether the solves sweep lexicographically (the schedule then matters)."""
    return masked or params.ordering == "lexicographic"


def key(side: int, dtype, boundary: str, threads: int) -> str:
    from ...kernels.flags import cache_tag

    return json.dumps({"cpu": cpu_model(), "side": int(side), "dtype": np.dtype(dtype).name, "boundary": boundary,
                       "threads": int(threads), "kernels": cache_tag()}, sort_keys=True)


def read_wisdom(path: Path | None = None) -> dict:
    path = wisdom_path() if path is None else path
    try:
        found = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return found if isinstance(found, dict) else {}


def write_wisdom(entry_key: str, entry: dict, path: Path | None = None) -> None:
    """Add one entry to the wisdom file (atomically; a failure to write loses only the entry)."""
    from ...results import atomic_write_text

    path = wisdom_path() if path is None else path
    wisdom = read_wisdom(path)
    wisdom[entry_key] = entry
    try:
        atomic_write_text(path, json.dumps(wisdom, indent=1, sort_keys=True) + "\n")
    except OSError:
        pass


def probe(make, side: int, dtype, b: int) -> dict[str, float]:
    """Median ms of a ten-sweep solve on (side+2)^2 arrays for each candidate; ``make(name)``
    returns the candidate's sweeps function."""
    rng = np.random.default_rng(0)
    x0 = rng.random((side + 2, side + 2)).astype(dtype)
    x = np.zeros_like(x0)
    f = np.dtype(dtype).type
    a, c = f(1.0), f(0.25)
    sweeps = {name: make(name) for name in CANDIDATES}
    for run in sweeps.values():  # compile (a cold process) and warm the caches
        run(np.int64(b), x, x0, a, c, 1)
    repeats = max(1, min(200, int(4e5 // (side * side))))
    times: dict[str, list[float]] = {name: [] for name in CANDIDATES}
    for _ in range(ROUNDS):
        for name, run in sweeps.items():
            start = time.perf_counter()
            for _ in range(repeats):
                run(np.int64(b), x, x0, a, c, 10)
            times[name].append((time.perf_counter() - start) / repeats * 1e3)
    return {name: statistics.median(found) for name, found in times.items()}


def choose(params, make, side: int, dtype, boundary: str, b: int, threads: int) -> tuple[str, dict]:
    """(schedule, what is recorded of the choice) for ``params.schedule`` (auto, wavefront or
    plain): auto reads the wisdom for this key, or probes and keeps the faster."""
    if params.schedule != "auto":
        return params.schedule, {"schedule": params.schedule, "schedule_source": "set"}
    from numba.core import config as numba_config

    if numba_config.DISABLE_JIT:  # interpreted: the schedules' speed is not the machine's
        return "plain", {"schedule": "plain", "schedule_source": "jit off: nothing to measure"}
    entry_key = key(side, dtype, boundary, threads)
    found = read_wisdom().get(entry_key)
    if isinstance(found, dict) and found.get("schedule") in CANDIDATES:
        return found["schedule"], {"schedule": found["schedule"], "schedule_source": f"wisdom ({wisdom_path()})"}
    start = time.perf_counter()
    ms = probe(make, side, dtype, b)
    spent = (time.perf_counter() - start) * 1e3
    best = min(CANDIDATES, key=lambda name: ms[name])
    write_wisdom(entry_key, {"schedule": best, "solve_ms": ms, "probe_ms": spent})
    return best, {"schedule": best, "schedule_source": "probed", "schedule_probe_ms": spent,
                  **{f"schedule_{name}_ms": value for name, value in ms.items()}}
