"""The lid-driven cavity at Re = 100 against Ghia et al. (1982), and the multigrid solver.

1. Issue 7's target: centreline RMS error < 1% of the lid speed at 128^2 with warm starts, at no
   more than 1.5x the cost of the essay's frame (10 Gauss-Seidel sweeps, every solve from zero).
   Each setting runs 600 frames of dt = 0.05 (t = 30, steady) in this process, kernels compiled
   first; cost = the median frame of the last 200 over the essay's, measured in the same run.
2. Multigrid at 1024^2 (float64): V-cycles to cut a random pressure residual by 1e6, and their
   time over 10 Gauss-Seidel sweeps of the same ordering and over the essay's lexicographic ones.
Writes benchmarks/out/cavity.{csv,md} and benchmarks/out/multigrid.csv.
"""
from __future__ import annotations

import statistics
import time

from common import OUT, markdown_table, time_frames, write_tables

SIDE = 128
FRAMES = 600
SETTINGS = [{"iterations": 10}, {"iterations": 10, "warm_start": True}, {"iterations": 15, "warm_start": True},
            {"iterations": 40, "warm_start": True},
            {"linear_solver": "multigrid", "cycles": 1},
            {"linear_solver": "multigrid", "cycles": 1, "warm_start": True},
            {"linear_solver": "multigrid", "cycles": 1, "warm_start": True, "ordering": "red-black"},
            {"linear_solver": "multigrid", "cycles": 2, "warm_start": True, "ordering": "red-black"},  # config.md's cycles row
            {"linear_solver": "multigrid", "cycles": 1, "warm_start": True, "ordering": "lexicographic",
             "schedule": "wavefront", "advection": "maccormack"},  # the wavefront smoother (issue 16)
            {"linear_solver": "multigrid", "cycles": 1, "warm_start": True, "ordering": "red-black",
             "advection": "maccormack"}]  # the defaults
ESSAY = {"linear_solver": "gauss-seidel", "ordering": "lexicographic", "schedule": "plain", "warm_start": False,
         "advection": "linear"}
"""What a setting leaves unsaid is the essay's, Stam's plain loop included (the defaults are the last setting)."""
MG_SIDE = 1024


def solver(setting: dict, side: int = SIDE, scene: str = "cavity", dtype: str = "float32"):
    from fluidsim.config import validate
    from fluidsim.runner.frames import build_solver

    cfg = validate({"name": "cavity", "algorithm": "eulerian", "scene": scene, "n": side * side, "dt": 0.05,
                    "threads": 1, "solver": {"viscosity": 0.01, "dtype": dtype, **ESSAY, **setting}})
    return build_solver(cfg, threads=1)


def multigrid_rows() -> list[dict]:
    import numpy as np

    from fluidsim.kernels.multigrid import residual_norm

    rows, essay = [], None
    for ordering in ("lexicographic", "red-black"):
        state = solver({"linear_solver": "multigrid", "ordering": ordering}, MG_SIDE, "random", "float64")
        rng = np.random.default_rng(0)
        rhs = np.zeros((MG_SIDE + 2, MG_SIDE + 2))
        rhs[1:-1, 1:-1] = rng.standard_normal((MG_SIDE, MG_SIDE))
        rhs[1:-1, 1:-1] -= rhs[1:-1, 1:-1].mean()
        x = np.zeros_like(rhs)
        start = residual_norm(x, rhs, 1.0, 4.0)
        state._vcycle(np.int64(0), np.zeros_like(rhs), rhs, 1.0, 0.0, 0)  # compile
        cycles, seconds = 0, 0.0
        while residual_norm(x, rhs, 1.0, 4.0) > 1e-6 * start:
            t0 = time.perf_counter()
            state._vcycle(np.int64(0), x, rhs, 1.0, 0.0, 0)
            seconds += time.perf_counter() - t0
            cycles += 1
        sweeps = []
        for _ in range(5):
            y = np.zeros_like(rhs)
            t0 = time.perf_counter()
            state._smooth(np.int64(0), y, rhs, state.ftype(1.0), state.ftype(0.25), 10)
            sweeps.append(time.perf_counter() - t0)
        ten = statistics.median(sweeps)
        essay = essay or ten
        rows.append({"side": MG_SIDE, "smoother": ordering, "cycles_for_1e6": cycles, "cycle_ms": 1e3 * seconds / cycles,
                     "ten_sweeps_ms": 1e3 * ten, "vs_ten_sweeps": seconds / ten, "vs_essay_sweeps": seconds / essay})
        print(rows[-1], flush=True)
    return rows


def main(cc: str = "cc") -> list[dict]:
    del cc  # no C baseline: the essay's own setting is the baseline
    from fluidsim.metrics import cavity_error

    for setting in SETTINGS:  # compile outside the timings
        solver(setting, side=8).step(0.05)
    rows, base = [], None
    for setting in SETTINGS:
        state = solver(setting)
        frames = time_frames(lambda: state.step(0.05), FRAMES)
        median = statistics.median(frames[-200:])
        base = base or median
        exported = state.export()
        error = cavity_error(exported["u"], exported["v"], 100)
        rows.append({"side": SIDE, "linear_solver": setting.get("linear_solver", "gauss-seidel"),
                     "iterations": setting.get("iterations", "") if "cycles" not in setting else "",
                     "cycles": setting.get("cycles", ""), "warm_start": setting.get("warm_start", False),
                     "ordering": setting.get("ordering", "lexicographic"),
                     "schedule": setting.get("schedule", "plain") if setting.get("ordering") != "red-black" else "-",
                     "advection": setting.get("advection", "linear"), "median_ms": median,
                     "cost_vs_essay": median / base, "rms_u": error["ghia_rms_u"], "rms_v": error["ghia_rms_v"],
                     "rms": error["ghia_rms"]})
        print(rows[-1], flush=True)
    mg_rows = multigrid_rows()
    write_tables({"cavity": rows, "multigrid": mg_rows})
    (OUT / "cavity.md").write_text("### Lid-driven cavity, Re = 100, 128^2, against Ghia et al. (1982)\n\n"
                                   + markdown_table(rows, list(rows[0])) + "\n\n### Multigrid, 1024^2 pressure\n\n"
                                   + markdown_table(mg_rows, list(mg_rows[0])) + "\n")
    return rows


if __name__ == "__main__":
    main()
