"""The lid-driven cavity at Re = 100 against Ghia et al. (1982): error and cost per setting.

Issue 7's target: centreline RMS error < 1% of the lid speed at 128^2 with warm starts, at no
more than 1.5x the cost of the essay's frame (10 Gauss-Seidel sweeps, every solve from zero).
Each setting runs 600 frames of dt = 0.05 (t = 30, steady) in this process, kernels compiled
first; cost = the median frame of the last 200, as a ratio to the essay's setting measured in
the same run. Writes benchmarks/out/cavity.{csv,md}.
"""
from __future__ import annotations

import statistics

from common import OUT, markdown_table, time_frames, write_tables

SIDE = 128
FRAMES = 600
SETTINGS = [(10, False), (10, True), (15, True), (20, True), (40, True), (40, False)]


def solver(iterations: int, warm: bool, side: int = SIDE):
    from fluidsim.config import validate
    from fluidsim.runner.frames import build_solver

    cfg = validate({"name": "cavity", "algorithm": "eulerian", "scene": "cavity", "n": side * side, "dt": 0.05,
                    "solver": {"viscosity": 0.01, "iterations": iterations, "warm_start": warm, "dtype": "float32"}})
    return build_solver(cfg, threads=1)


def main(cc: str = "cc") -> list[dict]:
    del cc  # no C baseline: the essay's own setting is the baseline
    from fluidsim.metrics import cavity_error

    solver(10, True, side=8).step(0.05)  # compile outside the timings
    rows, base = [], None
    for iterations, warm in SETTINGS:
        state = solver(iterations, warm)
        frames = time_frames(lambda: state.step(0.05), FRAMES)
        median = statistics.median(frames[-200:])
        base = base or median
        exported = state.export()
        error = cavity_error(exported["u"], exported["v"])
        rows.append({"side": SIDE, "iterations": iterations, "warm_start": warm, "median_ms": median,
                     "cost_vs_essay": median / base, "rms_u": error["ghia_rms_u"], "rms_v": error["ghia_rms_v"],
                     "rms": error["ghia_rms"]})
        print(rows[-1], flush=True)
    write_tables({"cavity": rows})
    (OUT / "cavity.md").write_text("### Lid-driven cavity, Re = 100, 128^2, against Ghia et al. (1982)\n\n"
                                   + markdown_table(rows, list(rows[0])) + "\n")
    return rows


if __name__ == "__main__":
    main()
