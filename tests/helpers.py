"""Helpers the test modules share: the CLI runner and a tiny config, each scene's config per
algorithm, and results folders written by hand."""
import contextlib
import os
from pathlib import Path

import numpy as np
import yaml
from typer.testing import CliRunner

from fluidsim.cli import app
from fluidsim.config import validate
from fluidsim.results import ResultsFolder
from fluidsim.registry import FAMILY

runner = CliRunner()

BASE = {"name": "tiny", "algorithm": "eulerian", "scene": "random", "n": 256, "frames": 3, "trials": 2, "dt": 0.1,
        "seed": 3, "jit": "cold", "compile": "serial", "solver": {"iterations": 10, "dtype": "float64"}}
"""A cold run that compiles in its frame 1, as the essay's does (tests/test_ahead.py tests compiling ahead)."""


def write_config(tmp_path, **changes) -> Path:
    data = {**BASE, **changes}
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


SIZES = {"eulerian": 256, "quadtree": 256, "sph-brute": 200, "sph-grid": 200}


def scene_config(algorithm, scene, **changes):
    data = {"name": "s", "algorithm": algorithm, "scene": scene, "n": SIZES[algorithm], "frames": 3, "trials": 1,
            "dt": 1e-4 if FAMILY[algorithm] == "particles" else 0.1, "seed": 2,
            "solver": {"dtype": "float64"} if FAMILY[algorithm] == "grid" else {}}
    data.update(changes)
    if algorithm == "quadtree" and scene == "cavity":  # no density to spread: adapt to the motion
        data["solver"] = {**data["solver"], "criterion": "activity"}
    return validate(data)


def frame_rows(run, trial, count):
    return [{"run": run, "algorithm": "eulerian", "scene": "random", "n": 16, "trial": trial, "frame": f,
             "time_ns": 1000 + 10 * f + trial, "compile_ns": 0, "jit_ns": 0, "warmup": f == 0, "parcels": 16,
             "status": "ok", "mass": 1.0 + f / 7} for f in range(count)]


def run_row(run, trial, count):
    return {"run": run, "algorithm": "eulerian", "scene": "random", "n": 16, "trial": trial, "status": "ok",
            "frames": count, "frames_run": count, "steady_median_ms": 0.001 * trial, "state_bytes": 16 * 40,
            "bytes_per_parcel": 40.0, "peak_rss_bytes": 10 ** 8}


def timed_set(path, points, seed):
    """A results folder whose trials have steady frames of ``ms`` (x a little noise) per point."""
    rng = np.random.default_rng(seed)
    folder = ResultsFolder.create(path)
    folder.write_meta({"kind": "sweep", "configs": [], "cpu_model": "test CPU", "git_commit": str(seed)})
    for (run, n), ms in points.items():
        for trial in (1, 2, 3):
            frames = frame_rows(run, trial, 10)
            for row in frames:
                row["n"] = n
                row["time_ns"] = int(1e6 * ms * (50 if row["warmup"] else rng.normal(1.0, 0.03)))
            row = run_row(run, trial, 10)
            row["n"] = n
            folder.append_trial(frames, row)
    folder.release()
    return path


def trial_frames(config: dict):
    """The frames of one trial of ``config`` (jit: cached), run in this process."""
    from fluidsim.runner.frames import run_trial

    result, _ = run_trial(validate({"name": "m", "jit": "cached", **config}), 1, 1)
    assert result.status == "ok", result.status
    return result.frames


@contextlib.contextmanager
def environment_restored():
    """os.environ as it was on entry, once the block ends: a dask LocalCluster's nannies write
    their workers' settings (OMP_NUM_THREADS, MALLOC_TRIM_THRESHOLD_, ...) into the parent's."""
    saved = dict(os.environ)
    try:
        yield
    finally:
        os.environ.clear()
        os.environ.update(saved)


def vortex(side, advection="maccormack", algorithm="eulerian", **solver):
    """The Taylor-Green vortex on a grid (the uniform one unless told) at side^2, Re = 100, CFL
    0.25 at the peak speed, float64 unless ``solver`` says otherwise: (solver, config)."""
    from fluidsim.runner.frames import build_solver

    dt = 0.25 / side
    cfg = validate({"name": "tg", "algorithm": algorithm, "scene": "taylor_green", "n": side * side, "dt": dt,
                    "solver": {"viscosity": 0.01, "dtype": "float64", "advection": advection, **solver}})
    return build_solver(cfg, threads=1), cfg


def vortex_error_at_t1(side, advection, algorithm="eulerian", **solver) -> dict:
    """The vortex's metrics (tg_l2_velocity, ...) against the exact solution at t = 1."""
    from fluidsim.registry import SCENES

    state, cfg = vortex(side, advection, algorithm, **solver)
    frames = round(1.0 / cfg.dt)
    for _ in range(frames):
        state.step(cfg.dt)
    metric = SCENES["taylor_green"].metrics(algorithm)
    return metric(state.export(), frames * cfg.dt, cfg.scene_params_model(), cfg.solver_params())


def dam_break_frames(n: int, dt: float, **solver):
    """The dam break on linked-cell SPH (substeps: auto unless told): after each frame, its
    metric row against Martin & Moyce and the solver, for as many frames as the caller takes."""
    from fluidsim.runner.frames import build_solver
    from fluidsim.registry import SCENES

    cfg = validate({"name": "db", "algorithm": "sph-grid", "scene": "dam_break", "n": n, "dt": dt,
                    "solver": {"substeps": "auto", **solver}})
    state = build_solver(cfg, threads=1)
    metric = SCENES["dam_break"].metrics("sph-grid")
    params, solver_params = cfg.scene_params_model(), cfg.solver_params()
    frame = 0
    while True:
        state.step(dt)
        frame += 1
        yield metric(state.export(), frame * dt, params, solver_params), state
