"""A trial's record, numba-free: the worker fills a TrialResult, and the parent (run, sweep)
turns it into a runs.csv row (``summarize``) without importing the solvers or numba."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..config import RunConfig
from ..metrics import trial_summary
from ..registry import SCENES


@dataclass
class TrialResult:
    frames: list[dict] = field(default_factory=list)
    status: str = "ok"
    stages: list[str] = field(default_factory=list)
    state_bytes: int = 0
    init_jit_ns: int = 0
    setup_jit_ns: int = 0
    warm_jit_ns: int = 0
    ahead_jit_ns: int = 0
    """wall time of compiling ahead (runner.ahead), before the set-up"""
    compile: str = ""
    """how a cold trial compiled: ``parallel: K processes, N kernels listed`` or ``serial: why``"""
    ahead: list[dict] = field(default_factory=list)
    """each kernel compiled ahead: kernel, process, ms (and error where it did not compile)"""
    peak_rss_bytes: int = 0
    threading_layer: str = ""
    start_time: float = 0.0
    profiles: list[dict] = field(default_factory=list)
    """the final state's profiles against published data (scenes that have them)"""
    fresh_process: bool = True
    """whether the trial ran in a process started for it (False: a reused worker's later trial)"""
    choices: dict = field(default_factory=dict)
    """what the solver chose where a parameter said auto (solver.choices())"""
    peak_rss_scope: str = "process"
    """what peak_rss_bytes covers: ``trial`` (reset before it, in a reused worker) or ``process``"""


def validation_note(config: RunConfig) -> str:
    """What the run's accuracy metrics compare with ('none: ...' where no reference matches it;
    '' where the scene has no validation)."""
    return SCENES[config.scene].validation(config.algorithm, config.scene_params_model(), config.solver_params())


def summarize(config: RunConfig, trial: int, threads: int, result: TrialResult) -> dict:
    """The runs.csv row of one trial: its parameters and its frame-time statistics in ms."""
    times = np.array([row["time_ns"] for row in result.frames], dtype=float) / 1e6
    warm = np.array([row["warmup"] for row in result.frames], dtype=bool)
    steady = times[~warm]

    def stat(values, fn):
        return float(fn(values)) if values.size else float("nan")

    row = {
        "run": config.name, "algorithm": config.algorithm, "scene": config.scene, "n": config.n, "trial": trial,
        "status": result.status, "frames": config.frames, "frames_run": int(times.size), "dt": config.dt,
        "seed": config.seed, "jit": config.jit, "threads": threads, "flush_subnormals": config.flush_subnormals,
    }
    row.update({f"solver.{key}": value for key, value in config.solver.items()})
    row.update({f"scene_params.{key}": str(list(value)) if isinstance(value, (list, tuple)) else value
                for key, value in config.scene_params_model().model_dump(mode="json").items()})
    mean = stat(times, np.mean)
    row.update({
        "mean_ms": mean, "median_ms": stat(times, np.median), "min_ms": stat(times, np.min),
        "max_ms": stat(times, np.max), "steady_frames": int(steady.size), "steady_mean_ms": stat(steady, np.mean),
        "steady_median_ms": stat(steady, np.median), "first_frame_ms": stat(times[:1], np.sum),
        "compile_ms": sum(r["compile_ns"] for r in result.frames) / 1e6,
        "jit_ms": sum(r["jit_ns"] for r in result.frames) / 1e6,
        "init_jit_ms": result.init_jit_ns / 1e6, "setup_jit_ms": result.setup_jit_ns / 1e6,
        "warm_jit_ms": result.warm_jit_ns / 1e6, "ahead_jit_ms": result.ahead_jit_ns / 1e6,
        "cold_start_ms": (result.init_jit_ns + result.ahead_jit_ns + result.warm_jit_ns + result.setup_jit_ns) / 1e6
        + stat(times[:1], np.sum), "compile": result.compile,
        "frame_rate_hz": 1000.0 / mean if mean > 0 else float("nan"),
        "state_bytes": result.state_bytes, "bytes_per_parcel": result.state_bytes / max(config.n, 1),
        "peak_rss_bytes": result.peak_rss_bytes, "peak_rss_scope": result.peak_rss_scope,
        "fresh_process": result.fresh_process,
    })
    row.update({f"chosen.{key}": value for key, value in result.choices.items()})
    note = validation_note(config)
    if note:
        row["validation"] = note
    if result.status == "ok":  # an error over a history that blew up would flatter it
        row.update(trial_summary(result.frames))
    return row
