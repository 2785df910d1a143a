"""SPH step: fluidsim against a C build of the same algorithm, side by side.

C variants (benchmarks/c/sph.c): brute force; linked cells with particle data in cell order (what
fluidsim does); linked cells with particles left in insertion order. fluidsim runs in a fresh
process per measurement (cold cache). One update per frame at a dt of half the initial bound.
Before timing, C and fluidsim are run from one state and their particles compared.
"""
from __future__ import annotations

import ctypes
import statistics

import numpy as np

from common import build_c, fluidsim_trial, load_c, markdown_table, pointer, primed_cache, publish, time_frames, write_tables

ESSAY_N = (1024, 4096, 9216, 12544, 16384)
LARGE_N = (65536, 262144, 1048576)
ESSAY_GRID_16384_MS = 41.27
D = ctypes.c_double


def config(algorithm: str, scene: str, n: int, dt: float, frames: int, threads: int = 1) -> dict:
    return {"name": "bench", "algorithm": algorithm, "scene": scene, "n": n, "frames": frames, "dt": dt, "seed": 0,
            "threads": threads, "solver": {"formulation": "mueller", "substeps": 1, "dtype": "float64"}}


def solver_for(algorithm, scene, n, dt=1e-4):
    from fluidsim.config import validate
    from fluidsim.runner.frames import build_solver

    return build_solver(validate(config(algorithm, scene, n, dt, 1)), threads=1)


def stable_dt(scene: str, n: int) -> float:
    return 0.5 * solver_for("sph-grid", scene, n).dt_limit()


class CSPH:
    MODES = {"brute": 0, "cells": 1, "insertion": 2}

    def __init__(self, lib, solver, mode: str):
        self.lib = lib
        lib.sph_create.restype = ctypes.c_void_p
        lib.sph_create.argtypes = ([ctypes.c_int, ctypes.c_int] + [ctypes.c_void_p] * 4 + [D] * 9
                                   + [ctypes.c_int, ctypes.c_int])
        lib.sph_step.argtypes = [ctypes.c_void_p, D]
        lib.sph_export.argtypes = [ctypes.c_void_p] + [ctypes.c_void_p] * 4
        lib.sph_free.argtypes = [ctypes.c_void_p]
        start = solver.export()
        cells_x = getattr(solver, "cells_x", 1)
        if mode != "brute" and not hasattr(solver, "cells_x"):
            raise ValueError("cell modes need a linked-cell solver for the cell count")
        self.n = solver.n
        self.handle = lib.sph_create(
            self.MODES[mode], solver.n, *(pointer(np.ascontiguousarray(start[k])) for k in ("x", "y", "vx", "vy")),
            solver.h_value, solver.mass_value, solver.params.rest_density, float(solver.stiffness), float(solver.mu),
            float(solver.gx), float(solver.gy), solver.size_value, float(solver.damping), int(solver.walls), cells_x)

    def step(self, dt):
        self.lib.sph_step(self.handle, dt)

    def export(self):
        out = {k: np.empty(self.n) for k in ("x", "y", "vx", "vy")}
        self.lib.sph_export(self.handle, *(pointer(out[k]) for k in ("x", "y", "vx", "vy")))
        return out

    def close(self):
        self.lib.sph_free(self.handle)


def check_same_algorithm(lib) -> list[dict]:
    rows = []
    for scene in ("random", "dam_break"):
        dt = stable_dt(scene, 2000)
        for algorithm, mode in (("sph-brute", "brute"), ("sph-grid", "cells"), ("sph-grid", "insertion")):
            solver = solver_for(algorithm if mode != "brute" else "sph-brute", scene, 2000, dt)
            reference = solver_for("sph-grid", scene, 2000, dt)
            c = CSPH(lib, reference, mode)
            for _ in range(20):
                solver.step(dt)
                c.step(dt)
            a, b = solver.export(), c.export()
            c.close()
            worst = max(float(np.abs(a[k] - b[k]).max() / max(np.abs(a[k]).max(), 1e-300)) for k in ("x", "y", "vx", "vy"))
            rows.append({"scene": scene, "algorithm": algorithm, "c_mode": mode, "max_rel_diff": worst})
    return rows


def c_median(lib, scene, n, dt, mode, frames, threads=1):
    lib.sph_set_threads.argtypes = [ctypes.c_int]
    lib.sph_set_threads(threads)
    c = CSPH(lib, solver_for("sph-grid", scene, n, dt), mode)
    times = time_frames(lambda: c.step(dt), frames)
    c.close()
    lib.sph_set_threads(1)
    return statistics.median(times[1:])


def frames_for(n: int, brute: bool) -> int:
    if brute:
        return max(4, min(60, int(2e9 / (n * n))))
    return max(6, min(200, int(2e7 / n)))


def slope(ns, ms):
    x, y = np.log(np.asarray(ns, float)), np.log(np.asarray(ms, float))
    return float(np.polyfit(x, y, 1)[0])


DISORDERED_N = (16384, 65536)
"""Sizes of the disordered comparison: the dam break after WARM_STEPS steps from rest."""
WARM_STEPS, DISORDERED_STEPS = 2000, 40


def disordered_rows(lib) -> list[dict]:
    """The dense dam break once its column has started to fall (WARM_STEPS steps at half the
    bound, in this process), then C and fluidsim from that one state, DISORDERED_STEPS steps
    each, alternating in blocks: the state a run spends its time in, where the particles in a
    cell no longer sit on a lattice (a search's hits are then no longer predictable)."""
    rows = []
    for n in DISORDERED_N:
        state = solver_for("sph-grid", "dam_break", n)
        dt = 0.5 * state.dt_limit()
        for _ in range(WARM_STEPS):
            state.step(dt)
        dt = 0.5 * state.dt_limit()
        c = CSPH(lib, state, "cells")
        ours, theirs = [], []
        for _ in range(4):
            theirs += time_frames(lambda: c.step(dt), DISORDERED_STEPS // 4)
            ours += time_frames(lambda: state.step(dt), DISORDERED_STEPS // 4)
        c.close()
        rows.append({"scene": "dam_break (after %d steps)" % WARM_STEPS, "n": n, "c_ms": statistics.median(theirs),
                     "fluidsim_ms": statistics.median(ours),
                     "ratio": statistics.median(ours) / statistics.median(theirs)})
        print(rows[-1], flush=True)
    return rows


def main(cc: str) -> dict:
    lib = load_c(build_c(cc, "sph.c", "libsph.so"))
    checks = check_same_algorithm(lib)
    for row in checks:
        print(row, flush=True)
    rows = []
    for scene in ("random", "dam_break"):
        for n in ESSAY_N + LARGE_N:
            dt = stable_dt(scene, n)
            for algorithm in ("sph-brute", "sph-grid"):
                brute = algorithm == "sph-brute"
                if brute and n > ESSAY_N[-1]:
                    continue
                frames = frames_for(n, brute)
                c_ms = c_median(lib, scene, n, dt, "brute" if brute else "cells", frames)
                c_insertion = float("nan") if brute else c_median(lib, scene, n, dt, "insertion", frames)
                cold = fluidsim_trial(config(algorithm, scene, n, dt, frames), "cold")
                ms = cold["steady_median_ms"]
                neighbours = statistics.median(f["mean_neighbours"] for f in cold["frames"])
                rows.append({"scene": scene, "algorithm": algorithm, "n": n, "frames": frames, "mean_neighbours": neighbours,
                             "c_ms": c_ms, "fluidsim_ms": ms, "ratio": ms / c_ms, "c_insertion_ms": c_insertion,
                             "ratio_to_insertion": ms / c_insertion if not brute else float("nan"),
                             "cold_first_ms": cold["first_frame_ms"],
                             "cold_jit_ms": cold["first_frame_jit_ms"] + cold["setup_jit_ms"]})
                print(markdown_table(rows[-1:], list(rows[-1])), flush=True)
    threads = []
    for scene in ("random", "dam_break"):
        n = 262144
        dt = stable_dt(scene, n)
        frames = frames_for(n, False)
        one = fluidsim_trial(config("sph-grid", scene, n, dt, frames, 1), "cold")["steady_median_ms"]
        two = fluidsim_trial(config("sph-grid", scene, n, dt, frames, 2), "cold")["steady_median_ms"]
        c1 = c_median(lib, scene, n, dt, "cells", frames, 1)
        c2 = c_median(lib, scene, n, dt, "cells", frames, 2)
        threads.append({"scene": scene, "n": n, "fluidsim_1t_ms": one, "fluidsim_2t_ms": two, "fluidsim_speedup": one / two,
                        "c_1t_ms": c1, "c_2t_ms": c2, "c_speedup": c1 / c2})
        print(markdown_table(threads[-1:], list(threads[-1])), flush=True)
    mixed = disordered_rows(lib)
    cache = primed_cache(config("sph-grid", "random", 1024, 1e-4, 1))
    cached = fluidsim_trial(config("sph-grid", "random", 16384, 1e-4, 20), "cached", cache)
    slopes = {scene: slope([r["n"] for r in rows if r["scene"] == scene and r["algorithm"] == "sph-grid" and r["n"] >= 16384],
                           [r["fluidsim_ms"] for r in rows if r["scene"] == scene and r["algorithm"] == "sph-grid" and r["n"] >= 16384])
              for scene in ("random", "dam_break")}
    write_tables({"sph": rows, "sph-threads": threads, "sph-check": checks, "sph-disordered": mixed})
    grid16 = next(r for r in rows if r["scene"] == "random" and r["algorithm"] == "sph-grid" and r["n"] == 16384)
    notes = [
        "C and fluidsim compute the same particles (20 steps, N = 2000): max relative difference "
        + ", ".join(f"{r['scene']} {r['algorithm']}/{r['c_mode']} {r['max_rel_diff']:.1e}" for r in checks),
        "log-log slope of sph-grid ms against N from 16384 to 1048576: "
        + ", ".join(f"{scene} {value:.2f}" for scene, value in slopes.items()),
        f"sph-grid at 16384 (random): {grid16['fluidsim_ms']:.2f} ms, {ESSAY_GRID_16384_MS / grid16['fluidsim_ms']:.0f}x "
        f"faster than the essay's {ESSAY_GRID_16384_MS} ms",
        "disordered dense dam break (in process, the same state for both): "
        + ", ".join(f"n = {r['n']}: {r['fluidsim_ms']:.2f} ms against C's {r['c_ms']:.2f} ({r['ratio']:.2f}x)" for r in mixed),
        f"cached process, sph-grid random 16384: frame 1 {cached['first_frame_ms']:.1f} ms "
        f"(JIT {cached['first_frame_jit_ms']:.1f} ms in the frame, {cached['setup_jit_ms']:.1f} ms while building the solver)",
    ]
    publish("sph", "SPH step, float64, 1 thread, one step per frame (ms, steady-state medians)", rows,
            ["scene", "algorithm", "n", "mean_neighbours", "c_ms", "fluidsim_ms", "ratio", "c_insertion_ms",
             "ratio_to_insertion", "cold_first_ms", "cold_jit_ms"], "sph-grid, 2 threads against 1", threads, notes)
    return {"rows": rows, "threads": threads, "checks": checks, "disordered": mixed}


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cc", default="cc")
    main(parser.parse_args().cc)
