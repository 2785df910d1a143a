"""Eulerian (Stam) frame: fluidsim against a C build of the same frame, side by side.

For each grid side and Gauss-Seidel ordering (lexicographic as the plain loop and as the
wavefront, issue 16's target; red-black): the C library's median ms per frame, and
fluidsim's steady-state median in a fresh process with a cold cache and with a primed cache,
plus each mode's first-frame cost. The wavefront (its groups pipelined over the threads) and
red-black are also timed with 2 threads against 1, in alternating fresh-process rounds.
Before timing, C and fluidsim are run from the same initial state and their fields compared.
"""
from __future__ import annotations

import ctypes
import shutil
import statistics
import time

import numpy as np

from common import build_c, fluidsim_trial, load_c, markdown_table, pointer, primed_cache, publish, time_frames, write_tables

SIDES = (32, 64, 128, 256, 512, 1024)
FRAMES = {32: 400, 64: 200, 128: 150, 256: 50, 512: 16, 1024: 10}
ESSAY_128_MS = 18.88  # the essay's Table 1, Eulerian, n = 16384
PARAMS = {"iterations": 10, "diffusion": 1e-4, "viscosity": 1e-4, "linear_solver": "gauss-seidel", "warm_start": False,
          "advection": "linear"}  # the essay's frame, which the C baseline computes
DT = 0.1


SCHEDULES = (("lexicographic", "plain"), ("lexicographic", "wavefront"), ("lexicographic", "skewed"),
             ("lexicographic", "wavefront10"), ("lexicographic", "auto"), ("red-black", "wavefront"))
"""(ordering, schedule) rows: the essay's loop, the same arithmetic as a wavefront (issue 16; bit for bit
the plain loop's fields), as the skewed wavefront and as the ten-wide one (issue 30, item 4), the fastest of them as
`auto` picks it on this CPU (issue 30; its probe reads or writes the machine's wisdom file), and
red-black (which the schedule does not touch)."""
TARGETS = {128: 0.55, 1024: 0.45}
"""Issue 16: the wavefront frame against the C build of the plain lexicographic loop."""
AUTO_TARGETS = {128: 0.55, 1024: 0.5}
"""Issue 30: the essay's loop at `schedule: auto` against the C build, on every CPU."""


def config(side: int, ordering: str, threads: int, frames: int, dtype: str = "float32",
           schedule: str = "wavefront") -> dict:
    return {"name": "bench", "algorithm": "eulerian", "scene": "random", "n": side * side, "frames": frames,
            "dt": DT, "seed": 0, "threads": threads,
            "solver": {**PARAMS, "dtype": dtype, "ordering": ordering, "schedule": schedule}}


def initial_state(side: int, dtype: str, ordering: str = "lexicographic"):
    from fluidsim.config import validate
    from fluidsim.runner.frames import build_solver

    return build_solver(validate(config(side, ordering, 1, 1, dtype)), threads=1)


class CFrame:
    """stam_frame of libstam on arrays laid out as fluidsim's (row = y)."""

    def __init__(self, lib, solver, ordering: str):
        self.lib = lib
        self.arrays = [a.copy() for a in (solver.d, solver.u, solver.v, solver.d0, solver.u0, solver.v0)]
        self.n = solver.side
        self.ordering = 0 if ordering == "lexicographic" else 1
        lib.stam_frame.argtypes = [ctypes.c_int] + [ctypes.c_void_p] * 6 + [ctypes.c_double] * 3 + [ctypes.c_int] * 2
        lib.stam_frame.restype = None
        self.args = [self.n] + [pointer(a) for a in self.arrays] + [PARAMS["viscosity"], PARAMS["diffusion"], DT,
                                                                     PARAMS["iterations"], self.ordering]

    def __call__(self):
        self.lib.stam_frame(*self.args)


def set_threads(lib, threads: int) -> None:
    lib.stam_set_threads.argtypes = [ctypes.c_int]
    lib.stam_set_threads(threads)


SAME_ARITHMETIC = {"float64": 2e-14, "float32": 1e-5}
"""The largest relative difference from C after 5 frames that still means "the same operations,
up to FMA placement": about 3x the measured 4e-15 to 6e-15 and 2e-6 to 4e-6; a different
algorithm differs in the first digits. tests/test_figures.py holds the same bounds."""


def check_same_algorithm(lib64, lib32) -> list[dict]:
    """C and fluidsim from one initial state, 5 frames: the largest difference per field; raises
    where it exceeds SAME_ARITHMETIC (the speed ratios below compare the same arithmetic only)."""
    rows = []
    for dtype, lib in (("float64", lib64), ("float32", lib32)):
        for ordering in ("lexicographic", "red-black"):
            solver = initial_state(48, dtype, ordering)
            c = CFrame(lib, solver, ordering)
            for _ in range(5):
                solver.step(DT)
                c()
            worst = max(float(np.abs(a - b).max() / max(np.abs(a).max(), 1e-300))
                        for a, b in zip((solver.d, solver.u, solver.v), c.arrays[:3]))
            rows.append({"dtype": dtype, "ordering": ordering, "max_rel_diff": worst})
            if not worst <= SAME_ARITHMETIC[dtype]:
                raise RuntimeError(f"{dtype} {ordering}: fluidsim's essay frame is {worst:.1e} off the C build's after "
                                   f"5 frames (at most {SAME_ARITHMETIC[dtype]:.0e} for the same arithmetic)")
    return rows


THREAD_SIDES = (256, 512, 1024)
THREAD_ROUNDS = 3
"""Rounds of the 2-against-1-thread comparison: each round runs a fresh-process trial with 1
thread and one with 2, seconds apart; a row's speed-up is the median of its rounds' ratios."""
THREADS_TARGET = 1.7
"""Issue 16: the wavefront (the essay's frame) on 2 threads at least 1.7x faster than on 1, at 1024^2."""


def alternating_frames(side: int, ordering: str, frames: int) -> tuple[float, float]:
    """Median ms of a frame on 1 and on 2 threads in this process, from one initial state, the
    two solvers' frames alternating (so a slow spell of this VM slows both): each solver's first
    frame (compiling) is left out."""
    import numba

    from fluidsim.config import validate
    from fluidsim.runner.frames import build_solver

    numba.set_num_threads(2)
    solvers = [build_solver(validate(config(side, ordering, t, frames)), threads=t) for t in (1, 2)]
    times = ([], [])
    for frame in range(frames + 1):
        for solver, spent in zip(solvers, times):
            start = time.perf_counter()
            solver.step(DT)
            if frame:
                spent.append((time.perf_counter() - start) * 1e3)
    if not all(np.array_equal(getattr(solvers[0], k), getattr(solvers[1], k)) for k in ("d", "u", "v")):
        raise RuntimeError(f"{ordering} {side}^2: 2 threads did not give 1 thread's fields bit for bit")
    return statistics.median(times[0]), statistics.median(times[1])


def thread_rows(lib32) -> list[dict]:
    """The essay's frame (lexicographic wavefront: its groups pipelined over the threads) and
    red-black, each on 1 and 2 threads: fresh-process trials in alternating rounds, and frames
    alternating in one process (the figure the target reads: trials seconds apart on this VM
    differ by up to 1.5x); the C build's red-black on 1 and 2 threads."""
    rows = []
    for ordering in ("lexicographic", "red-black"):
        for side in THREAD_SIDES:
            frames = FRAMES[side]
            times = {1: [], 2: []}
            ratios = []
            for _ in range(THREAD_ROUNDS):
                for t in (1, 2):
                    times[t].append(fluidsim_trial(config(side, ordering, t, frames), "cold")["steady_median_ms"])
                ratios.append(times[1][-1] / times[2][-1])
            one, two = alternating_frames(side, ordering, frames)
            row = {"ordering": ordering, "side": side, "fluidsim_1t_ms": statistics.median(times[1]),
                   "fluidsim_2t_ms": statistics.median(times[2]), "fluidsim_speedup": statistics.median(ratios),
                   "speedup_range": f"{min(ratios):.2f}-{max(ratios):.2f}", "alternating_1t_ms": one,
                   "alternating_2t_ms": two, "alternating_speedup": one / two}
            if ordering == "red-black":  # the C build threads red-black only
                c_times = {}
                for t in (1, 2):
                    set_threads(lib32, t)
                    c = CFrame(lib32, initial_state(side, "float32"), "red-black")
                    c_times[t] = statistics.median(time_frames(c, frames)[1:])
                set_threads(lib32, 1)
                row.update({"c_1t_ms": c_times[1], "c_2t_ms": c_times[2], "c_speedup": c_times[1] / c_times[2],
                            "ratio_2t": row["fluidsim_2t_ms"] / c_times[2]})
            rows.append(row)
            print(markdown_table(rows[-1:], list(rows[-1])), flush=True)
    return rows


def timer_overhead_ns() -> float:
    clock = time.perf_counter_ns
    samples = []
    for _ in range(20):
        t0 = clock()
        for _ in range(10000):
            clock()
        samples.append((clock() - t0) / 10000)
    return statistics.median(samples)


def main(cc: str, sides: tuple[int, ...] = SIDES, schedules=SCHEDULES, threads_table: bool = True) -> dict:
    lib32 = load_c(build_c(cc, "stam.c", "libstam_f32.so"))
    lib64 = load_c(build_c(cc, "stam.c", "libstam_f64.so", ("-Dreal=double",)))
    checks = check_same_algorithm(lib64, lib32)
    rows = []
    for ordering, schedule in schedules:
        cache = None
        for side in sides:
            frames = FRAMES[side]
            set_threads(lib32, 1)
            c = CFrame(lib32, initial_state(side, "float32"), ordering)
            c_ms = statistics.median(time_frames(c, frames)[1:])
            cold = fluidsim_trial(config(side, ordering, 1, frames, schedule=schedule), "cold")
            if cache is None or schedule == "auto":  # auto: primed after the cold trial, whose probe
                if cache is not None:                 # wrote this size's choice for the priming to compile
                    shutil.rmtree(cache, ignore_errors=True)
                cache = primed_cache(config(32, ordering, 1, 1, schedule=schedule))
            cached = fluidsim_trial(config(side, ordering, 1, frames, schedule=schedule), "cached", cache)
            rows.append({
                "ordering": ordering, "schedule": schedule if ordering == "lexicographic" else "-", "side": side, "n": side * side, "threads": 1, "frames": frames,
                "c_ms": c_ms, "cold_ms": cold["steady_median_ms"], "cached_ms": cached["steady_median_ms"],
                "cold_ratio": cold["steady_median_ms"] / c_ms, "cached_ratio": cached["steady_median_ms"] / c_ms,
                "cold_first_ms": cold["first_frame_ms"], "cold_jit_ms": cold["first_frame_jit_ms"] + cold["setup_jit_ms"],
                "cached_first_ms": cached["first_frame_ms"],
                "cached_jit_ms": cached["first_frame_jit_ms"] + cached["setup_jit_ms"],
                "ns_per_cell_sweep": c_ms * 1e6 / (side * side * 53),
                "chosen": cold["choices"].get("schedule", "") if schedule == "auto" else "",
            })
            print(markdown_table(rows[-1:], list(rows[-1])), flush=True)
        shutil.rmtree(cache, ignore_errors=True)
    threads = thread_rows(lib32) if threads_table else [{"ordering": "-", "side": "-", "alternating_speedup": ""}]
    overhead = timer_overhead_ns()
    write_tables({"eulerian": rows, "eulerian-threads": threads, "eulerian-check": checks})
    by = {(r["ordering"], r["side"]): r for r in rows if r["schedule"] in ("wavefront", "-")}
    plain = {r["side"]: r for r in rows if r["schedule"] == "plain"}
    auto = {r["side"]: r for r in rows if r["schedule"] == "auto"}
    if set(sides) != set(SIDES):  # a partial run: the rows and the targets it has
        lines = [f"auto at {side}^2 picked {auto[side]['chosen']}: {auto[side]['cold_ratio']:.2f}x the C build "
                 f"(target <= {target}x: {'met' if auto[side]['cold_ratio'] <= target else 'missed'})"
                 for side, target in AUTO_TARGETS.items() if side in auto]
        publish("eulerian", "Eulerian frame, float32, 10 iterations, 1 thread (a partial run)", rows,
                ["ordering", "schedule", "chosen", "side", "c_ms", "cold_ms", "cold_ratio", "cached_ms", "cached_ratio"],
                "threads", threads, lines or ["-"])
        return {"rows": rows}
    summary = [
        "C and fluidsim compute the same frame: max relative difference after 5 frames "
        + ", ".join(f"{r['dtype']} {r['ordering']} {r['max_rel_diff']:.1e}" for r in checks),
        f"perf_counter_ns() costs {overhead:.0f} ns; per-stage timing adds 7 calls = "
        f"{7 * overhead / 1e3:.2f} us per frame ({7 * overhead / 1e6 / by[('lexicographic', 32)]['cold_ms'] * 100:.2f}% "
        f"of a 32^2 frame, {7 * overhead / 1e6 / by[('lexicographic', 128)]['cold_ms'] * 100:.3f}% at 128^2)",
        f"128^2 vs the essay's {ESSAY_128_MS} ms: lexicographic {ESSAY_128_MS / by[('lexicographic', 128)]['cold_ms']:.1f}x, "
        f"red-black {ESSAY_128_MS / by[('red-black', 128)]['cold_ms']:.1f}x faster (cold-process steady state)",
        *[f"wavefront lexicographic frame at {side}^2: {by[('lexicographic', side)]['cold_ratio']:.2f}x the C build "
          f"of the plain loop (target <= {target}x: {'met' if by[('lexicographic', side)]['cold_ratio'] <= target else 'missed'}); "
          f"{plain[side]['cold_ms'] / by[('lexicographic', side)]['cold_ms']:.2f}x faster than fluidsim's plain loop"
          for side, target in TARGETS.items()],
        *[f"auto at {side}^2 picked {auto[side]['chosen']}: {auto[side]['cold_ratio']:.2f}x the C build of the plain "
          f"loop (issue 30 target <= {target}x on every CPU: "
          f"{'met' if auto[side]['cold_ratio'] <= target else 'missed'})" for side, target in AUTO_TARGETS.items()
          if side in auto],
        *[f"wavefront (the essay's frame) on 2 threads at {r['side']}^2: {r['alternating_speedup']:.2f}x over 1 thread "
          f"in alternating frames of one process, {r['fluidsim_speedup']:.2f}x between fresh-process trials (rounds "
          f"{r['speedup_range']}); the same bits; target >= {THREADS_TARGET}x at 1024^2: "
          f"{'met' if r['alternating_speedup'] >= THREADS_TARGET else 'missed'}"
          for r in threads if r["ordering"] == "lexicographic" and r["side"] == 1024],
    ]
    publish("eulerian", "Eulerian frame, float32, 10 iterations, 1 thread (ms per frame, steady-state medians)", rows,
            ["ordering", "schedule", "chosen", "n", "side", "c_ms", "cold_ms", "cold_ratio", "cached_ms", "cached_ratio", "cold_first_ms",
             "cold_jit_ms", "cached_first_ms", "cached_jit_ms"], "2 threads against 1 (the wavefront pipelined, red-black in row blocks)", threads, summary)
    return {"rows": rows, "threads": threads, "checks": checks}


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cc", default="cc")
    parser.add_argument("--threads-only", action="store_true", help="only the 2-against-1-thread table")
    parser.add_argument("--sides", type=int, nargs="+", help="only these sides, lexicographic rows only")
    arguments = parser.parse_args()
    if arguments.threads_only:
        rows = thread_rows(load_c(build_c(arguments.cc, "stam.c", "libstam_f32.so")))
        print(markdown_table(rows, list(rows[-1])))
    elif arguments.sides:
        main(arguments.cc, tuple(arguments.sides), [s for s in SCHEDULES if s[0] == "lexicographic"], False)
    else:
        main(arguments.cc)
