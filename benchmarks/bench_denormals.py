"""Subnormal (denormal) floats: how many a decaying float32 field makes, what they cost, and what
flushing them to zero (``flush_subnormals: true``, x86 FTZ + DAZ) buys, side by side in one run.

1. The uniform plume at 1024^2, float32, 100 frames, with IEEE gradual underflow and with the
   flush: the share of subnormal values in the state arrays every 20 frames (diffusion's empty
   far field decays through the subnormal range), and the median frame of each half.
2. Ten lexicographic Gauss-Seidel sweeps at 256^2 over a field of normal values (1e-30) and over
   one of subnormals (1e-39), with and without the flush: what a CPU charges for them.
Writes benchmarks/out/denormals.{csv,md}; the CPU model goes in the table, since the penalty is
the core's (measured: 1.46x on an AMD EPYC, 23x for a bare loop on an Intel Xeon).
"""
from __future__ import annotations

import statistics
import time

import numpy as np

from common import OUT, markdown_table, time_frames, write_tables

PLUME_SIDE = 1024
FRAMES = 100


def cpu_model() -> str:
    from fluidsim.cpus import cpu_model

    return cpu_model()


def plume_rows(flush: bool) -> list[dict]:
    from fluidsim.config import validate
    from fluidsim.kernels.fpmode import subnormal_share
    from fluidsim.runner.frames import build_solver

    cfg = validate({"name": "d", "algorithm": "eulerian", "scene": "plume", "n": PLUME_SIDE ** 2, "dt": 0.05,
                    "threads": 1, "solver": {"dtype": "float32"}})
    state = build_solver(cfg, threads=1)
    rows, times = [], []
    for block in range(FRAMES // 20):
        times += time_frames(lambda: state.step(cfg.dt), 20)
        rows.append({"test": f"plume {PLUME_SIDE}^2", "flush": flush, "frames": f"{20 * block + 1}-{20 * block + 20}",
                     "median_ms": statistics.median(times[-20:]),
                     "subnormal_share": subnormal_share(state.live_arrays())})
        print(rows[-1], flush=True)
    return rows


def sweep_rows(flush: bool) -> list[dict]:
    from fluidsim.kernels.fpmode import subnormal_share
    from fluidsim.kernels.gauss_seidel import gauss_seidel

    f = np.float32
    rows = []
    for value in (1e-30, 1e-39):
        x0 = np.full((258, 258), value, np.float32)
        x = x0.copy()
        gauss_seidel(np.int64(0), x, x0, f(0.01), f(1 / 1.04), 1)
        times = []
        for _ in range(7):
            x[:] = x0
            start = time.perf_counter()
            gauss_seidel(np.int64(0), x, x0, f(0.01), f(1 / 1.04), 10)
            times.append(time.perf_counter() - start)
        rows.append({"test": f"10 sweeps 256^2, field of {value:g}", "flush": flush, "frames": "",
                     "median_ms": 1e3 * statistics.median(times), "subnormal_share": subnormal_share([x0])})
        print(rows[-1], flush=True)
    return rows


def main(cc: str = "cc") -> list[dict]:
    del cc  # no C baseline: the same kernels with and without the flush
    from fluidsim.kernels.fpmode import SUPPORTED, set_flush

    modes = (False, True) if SUPPORTED else (False,)
    rows = []
    for flush in modes:
        if SUPPORTED:
            set_flush(flush)
        rows += sweep_rows(flush)
    for flush in modes:
        if SUPPORTED:
            set_flush(flush)
        rows += plume_rows(flush)
    if SUPPORTED:
        set_flush(False)
    for row in rows:
        row["cpu"] = cpu_model()
    write_tables({"denormals": rows})
    text = "### Subnormal floats, float32 (ms)\n\n" + markdown_table(rows, list(rows[0]))
    OUT.mkdir(exist_ok=True)
    (OUT / "denormals.md").write_text(text + "\n")
    print(text)
    return rows


if __name__ == "__main__":
    main()
