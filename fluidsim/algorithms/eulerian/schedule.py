"""``solver.schedule: auto``: which of the schedules that give lexicographic Gauss-Seidel's bits runs
fastest here, measured once per machine and kept, as FFTW keeps its wisdom.

The plain loop, the wavefront (five sweeps in flight on rows two apart, pipelined over the
threads where there are two or more), the skewed wavefront (its rows in flight 8 columns apart)
and the wide one (ten sweeps in flight, one pass over the arrays for ten sweeps) give the same
fields bit for bit, so the choice is one of speed alone, and it depends on the CPU
and the size: on an Intel Xeon the wavefront ran the essay's frame 2.6x faster than the plain loop
at 1024^2; on an AMD EPYC 0.89x, where the skewed one ran it 1.68x. A short probe times each
(``candidates``) on arrays of
the run's size, dtype, boundary kind (walls, periodic, obstacles) and thread count: the solver's
own frame, from its initial state (restored after each), the candidates alternating, 3 to 15
rounds (about 0.3 s of frames per candidate), the medians compared; a solve alone on two arrays misleads, as
at 1024^2 on an AMD EPYC, where it favoured the wavefront that the whole frame, its six arrays
competing for the cache, runs slower. It runs in ``prepare(dt)``, which the runner calls in the
set-up, never in a frame, and keeps the faster in the wisdom file
(``wisdom_path()``: $FLUIDSIM_WISDOM, else wisdom.json beside the numba cache root, outside any
cold cache), keyed by the CPU model, the solve (its kind and sweeps) and the kernels' source (a
kernel change measures again). A later run of the same key reads it and probes nothing. Runs where
lexicographic sweeps do not run (red-black ordering without obstacles) choose nothing.
"""
from __future__ import annotations

import functools
import json
import os
from pathlib import Path

import numpy as np

from ...cpus import cpu_model

CANDIDATES = ("plain", "wavefront", "skewed", "wavefront10")
"""The schedules that give the plain loop's bits (``candidates`` says which differ for a run)."""


def candidates(threads: int, masked: bool, calls=((1 << 30, 10),), boundary: str = "walls") -> tuple[str, ...]:
    """The schedules a probe times for a run, none twice; ``calls`` are the (side, sweeps) of the
    sweeps a solve makes (``calls_of``). With two or more threads or obstacles, skewed and
    wavefront10 run the wavefront itself. skewed differs from the wavefront only where a call
    skews a step (five sweeps or more on a side above 4 SKEW), wavefront10 only where a call
    sweeps more than SWEEP_GROUP times (its groups then hold more than five). A periodic box runs
    the plain loop on every schedule, so only that is timed there."""
    from ...kernels.gauss_seidel import SKEW, SWEEP_GROUP

    if boundary == "periodic":
        return ("plain",)
    if threads > 1 or masked:
        return ("plain", "wavefront")
    skews = any(side > 4 * SKEW and sweeps >= SWEEP_GROUP for side, sweeps in calls)
    wide = any(sweeps > SWEEP_GROUP for _, sweeps in calls)
    return ("plain", "wavefront", *(("skewed",) if skews else ()), *(("wavefront10",) if wide else ()))


def wisdom_path() -> Path:
    from ...kernels.flags import cache_root

    return Path(os.environ.get("FLUIDSIM_WISDOM") or cache_root().parent / "wisdom.json")


def runs_lexicographic(params, masked: bool) -> bool:
    """Whether the solves sweep lexicographically (the schedule then matters)."""
    return masked or params.ordering == "lexicographic"


@functools.lru_cache(maxsize=1)
def _kernels_tag() -> str:
    """The kernels' cache tag, hashed once per process (every solver's key reads it)."""
    from ...kernels.flags import cache_tag

    return cache_tag()


def calls_of(params, side: int) -> tuple[tuple[int, int], ...]:
    """The (side, sweeps) of each kind of call a solve makes to its sweeps: Gauss-Seidel's
    ``iterations`` on the grid; multigrid's smoothing (VCycles.PRE and POST) on every grid but
    the coarsest, and VCycles.COARSEST sweeps there (the grid halves while its side is even and
    above 4; an odd side is its own coarsest grid)."""
    if params.linear_solver == "gauss-seidel":
        return ((int(side), int(params.iterations)),)
    from .factories import VCycles

    coarsest = int(side)
    while coarsest % 2 == 0 and coarsest > 4:
        coarsest //= 2
    if coarsest == side:
        return ((coarsest, VCycles.COARSEST),)
    return ((int(side), VCycles.PRE), (coarsest, VCycles.COARSEST))


def solve_of(params) -> str:
    """What the wisdom's key says of the solve (a frame of ten-sweep solves and one of V-cycles
    can choose differently)."""
    if params.linear_solver == "gauss-seidel":
        return f"gauss-seidel {int(params.iterations)}"
    return str(params.linear_solver)


def key(side: int, dtype, boundary: str, threads: int, solve: str = "gauss-seidel 10") -> str:
    """The wisdom's key: what the choice depends on."""
    return json.dumps({"cpu": cpu_model(), "side": int(side), "dtype": np.dtype(dtype).name, "boundary": boundary,
                       "threads": int(threads), "solve": solve, "kernels": _kernels_tag()}, sort_keys=True)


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


def lookup(params, entry_key: str) -> tuple[str | None, dict]:
    """(schedule, what is recorded) where no probe is needed: a schedule the config sets, jit off
    (interpreted: nothing to measure; plain), or the wisdom's entry for ``entry_key``;
    (None, {}) where ``auto`` must probe."""
    if params.schedule != "auto":
        return params.schedule, {"schedule": params.schedule, "schedule_source": "set"}
    from numba.core import config as numba_config

    if numba_config.DISABLE_JIT:  # interpreted: the schedules' speed is not the machine's
        return "plain", {"schedule": "plain", "schedule_source": "jit off: nothing to measure"}
    found = read_wisdom().get(entry_key)
    if isinstance(found, dict) and found.get("schedule") in CANDIDATES:
        return found["schedule"], {"schedule": found["schedule"], "schedule_source": f"wisdom ({wisdom_path()})"}
    return None, {}


def chosen_here(dtype, boundary: str, threads: int, solve: str) -> tuple[str, ...]:
    """The schedules the wisdom chose on this CPU for runs like this one at any size: what a
    warm-up at a tiny size compiles for ``auto``, so that a run of another size that reads its
    choice from the wisdom finds that kernel compiled (``jit: warm``) or cached (``cached``)."""
    like = json.loads(key(0, dtype, boundary, threads, solve))
    found = set()
    for entry_key, entry in read_wisdom().items():
        try:
            fields = json.loads(entry_key)
        except ValueError:
            continue
        if (isinstance(fields, dict) and isinstance(entry, dict) and entry.get("schedule") in CANDIDATES
                and {k: v for k, v in fields.items() if k != "side"} == {k: v for k, v in like.items() if k != "side"}):
            found.add(entry["schedule"])
    return tuple(sorted(found))


def rounds_for(frame_s: float) -> int:
    """Alternating rounds a probe times: about 0.3 s of frames per candidate, 3 to 15 rounds."""
    return max(3, min(15, int(0.3 / max(frame_s, 1e-6))))


def keep(entry_key: str, frame_ms: dict[str, float], spent_ms: float) -> tuple[str, dict]:
    """The faster candidate by its median frame, kept in the wisdom; and what is recorded."""
    best = min(frame_ms, key=frame_ms.get)  # of the candidates the probe timed
    write_wisdom(entry_key, {"schedule": best, "frame_ms": frame_ms, "probe_ms": spent_ms})
    return best, {"schedule": best, "schedule_source": "probed", "schedule_probe_ms": spent_ms,
                  **{f"schedule_{name}_ms": value for name, value in frame_ms.items()}}
