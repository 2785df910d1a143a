"""Subnormal (denormal) float32 values: how many a decaying field makes, and what they cost.

1. The plume at 256^2, float32, 400 frames: the share of subnormal values in the state arrays
   every 50 frames (diffusion's far field decays through the subnormal range before the plume
   fills it), beside the frame time.
2. Ten lexicographic Gauss-Seidel sweeps at 256^2 on a field of normal values (1e-30) and on
   one of subnormals (1e-39): the slowdown if a whole field fell into that range.
Writes benchmarks/out/denormals.csv.
"""
from __future__ import annotations

import statistics
import time

import numpy as np

from common import time_frames, write_tables

TINY = np.finfo(np.float32).tiny


def subnormal_share(arrays) -> float:
    total = sum(a.size for a in arrays)
    return sum(int(((a != 0) & (np.abs(a) < TINY)).sum()) for a in arrays) / total


def main(cc: str = "cc") -> list[dict]:
    del cc
    from fluidsim.config import validate
    from fluidsim.kernels.grid import gauss_seidel
    from fluidsim.runner.frames import build_solver

    rows = []
    cfg = validate({"name": "d", "algorithm": "eulerian", "scene": "plume", "n": 256 * 256, "dt": 0.05, "threads": 1,
                    "solver": {"dtype": "float32"}})
    state = build_solver(cfg, threads=1)
    state.step(0.05)
    for block in range(8):
        frames = time_frames(lambda: state.step(0.05), 50)
        share = subnormal_share([state.d, state.u, state.v, state.d0, state.u0, state.v0])
        rows.append({"test": "plume 256^2", "frame": 50 * (block + 1) + 1, "median_ms": statistics.median(frames),
                     "subnormal_share": share})
        print(rows[-1], flush=True)
    f = np.float32
    for value in (1e-30, 1e-39):
        x0 = np.full((258, 258), value, np.float32)
        x = x0.copy()
        gauss_seidel(np.int64(0), x, x0, f(0.01), f(1 / 1.04), 1)
        times = []
        for _ in range(7):
            x[:] = value
            start = time.perf_counter()
            gauss_seidel(np.int64(0), x, x0, f(0.01), f(1 / 1.04), 10)
            times.append(time.perf_counter() - start)
        rows.append({"test": f"10 sweeps, field of {value:g}", "frame": "", "median_ms": 1e3 * statistics.median(times),
                     "subnormal_share": subnormal_share([x])})
        print(rows[-1], flush=True)
    write_tables({"denormals": rows})
    return rows


if __name__ == "__main__":
    main()
