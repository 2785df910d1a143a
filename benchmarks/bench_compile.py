"""Where a cold first frame goes: numba's compile time per kernel, for each algorithm.

Issue 16's cold-start target is a first frame of at most 2 s for every algorithm with an empty
cache (and at most 30 ms with a primed one). This benchmark runs each algorithm's first frame
in a fresh process with an empty cache, listens to numba's ``numba:compile`` events, and
reports each kernel's compile time exclusive of the kernels it calls (which compile, nested,
inside it), next to the frame's own figures from the runner (`fluidsim_trial`: frame 1, its
compile share, and a cached process's frame 1).

Issue 30's cold start (every JIT cost a cold trial pays up to the end of frame 1, the runner's
``cold_start_ms``, wall time) at n = COLD_N, before and after compiling ahead: each case as a
cold trial with ``compile: serial`` (each kernel as first called; it records the kernel list,
in a folder of this benchmark's own) and with ``compile: parallel`` (runner.ahead: the list
compiled by ``compile_workers`` processes, auto: the cores), in interleaved rounds; and each
kernel of a parallel trial, the process that compiled it and its ms.
Writes benchmarks/out/compile.{csv,md}.
"""
from __future__ import annotations

import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile

from common import HERE, OUT, fluidsim_trial, markdown_table, primed_cache, ratio_over_rounds, write_tables

from fluidsim.config import validate
from fluidsim.runner.ahead import list_path, read_list

CASES = {
    "eulerian (the essay's solves, wavefront)": {
        "algorithm": "eulerian", "n": 16384,
        "solver": {"iterations": 10, "linear_solver": "gauss-seidel", "warm_start": False, "advection": "linear",
                   "ordering": "lexicographic", "schedule": "wavefront"}},
    "eulerian (defaults)": {"algorithm": "eulerian", "n": 16384},
    "quadtree (defaults)": {"algorithm": "quadtree", "n": 16384},
    "sph-brute (the essay's)": {"algorithm": "sph-brute", "n": 1024, "solver": {"formulation": "mueller"}},
    "sph-grid (the essay's)": {"algorithm": "sph-grid", "n": 1024, "solver": {"formulation": "mueller"}},
}
AHEAD_CASES = {
    "eulerian (defaults)": {"algorithm": "eulerian"},
    "quadtree (defaults)": {"algorithm": "quadtree"},
    "sph-brute (defaults)": {"algorithm": "sph-brute"},
    "sph-grid (defaults)": {"algorithm": "sph-grid"},
    "eulerian (the essay's)": {"algorithm": "eulerian", "solver": {
        "iterations": 10, "linear_solver": "gauss-seidel", "warm_start": False, "advection": "linear",
        "ordering": "lexicographic", "schedule": "plain"}},
    "quadtree (the essay's)": {"algorithm": "quadtree", "solver": {
        "iterations": 10, "linear_solver": "gauss-seidel", "warm_start": False, "advection": "linear",
        "criterion": "spread", "balance": False, "lookup": "tree"}},
    "sph-brute (the essay's)": {"algorithm": "sph-brute", "solver": {"formulation": "mueller"}},
    "sph-grid (the essay's)": {"algorithm": "sph-grid", "solver": {"formulation": "mueller"}},
}
"""Issue 30's cold-start cases: every algorithm at its defaults (target <= 2.5 s) and at the
essay's settings (target <= 2 s; the essay's configs compile serially, `compile: serial`)."""
COLD_N = 4096
COLD_ROUNDS = 3
"""Issue 27's cold-start target: the quadtree's cold start (set-up compile + frame 1, the probe's
``total_s`` in a fresh process with an empty cache) at its defaults within 1.5x the uniform grid's,
at n = COLD_N, both measured in interleaved rounds of this run."""
TOP = 8
"""Kernels listed per case, by exclusive compile time."""

PROBE = """
import json, sys, time
from numba.core import event
from fluidsim.config import validate
from fluidsim.runner.frames import build_solver

stack, exclusive = [], {}


class Listener(event.Listener):
    def on_start(self, e):
        stack.append([e.data["dispatcher"].py_func.__qualname__, time.perf_counter(), 0.0])

    def on_end(self, e):
        name, start, nested = stack.pop()
        spent = time.perf_counter() - start
        exclusive[name] = exclusive.get(name, 0.0) + spent - nested
        if stack:
            stack[-1][2] += spent


event.register("numba:compile", Listener())
config = validate({"name": "compile", "scene": "random", "dt": 0.01, "seed": 0, "threads": 1, **json.loads(sys.argv[1])})
start = time.perf_counter()
solver = build_solver(config, threads=1)
solver.step(config.dt)
solver.diagnostics()
print(json.dumps({"total_s": time.perf_counter() - start, "kernels": exclusive}))
"""


def compile_profile(case: dict) -> dict:
    """Build and one frame in a fresh process with an empty cache: seconds, and per-kernel seconds."""
    with tempfile.TemporaryDirectory(prefix="fluidsim-compile-") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(HERE.parent))
        out = subprocess.run([sys.executable, "-c", PROBE, json.dumps(case)], env=env, check=True,
                             capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def compile_ahead_rounds() -> tuple[list[dict], list[dict], dict]:
    """Each AHEAD_CASES case at COLD_N as a cold trial compiled serially and ahead, COLD_ROUNDS
    interleaved rounds (the first serial trial records the kernel list the parallel ones read);
    rows of medians, rows of each kernel compiled ahead, and the seconds of every round."""
    lists = tempfile.mkdtemp(prefix="fluidsim-bench-lists-")
    before = os.environ.get("FLUIDSIM_KERNEL_LISTS")
    os.environ["FLUIDSIM_KERNEL_LISTS"] = lists  # the trials inherit it: lists of this run's own
    timed = {label: {"serial": [], "parallel": []} for label in AHEAD_CASES}
    last, serial_ms = {}, {}
    try:
        for _ in range(COLD_ROUNDS):
            for label, case in AHEAD_CASES.items():
                for mode in ("serial", "parallel"):
                    config = {"name": "ahead", "scene": "random", "frames": 2, "dt": 0.01, "seed": 0, "threads": 1,
                              "n": COLD_N, "compile": mode, **case}
                    trial = fluidsim_trial(config, "cold")
                    timed[label][mode].append(trial["cold_start_ms"] / 1e3)
                    if mode == "parallel":
                        last[label] = trial
        for label, case in AHEAD_CASES.items():  # each kernel's serial seconds, as the list recorded them
            config = validate({"name": "ahead", "scene": "random", "dt": 0.01, "seed": 0, "threads": 1, "n": COLD_N,
                               "jit": "cold", **case})
            serial_ms[label] = {f"{k['module'].removeprefix('fluidsim.')}.{k['qualname']}": 1e3 * k["seconds"]
                                for k in read_list(list_path(config, 1))}
    finally:
        shutil.rmtree(lists, ignore_errors=True)
        if before is None:
            os.environ.pop("FLUIDSIM_KERNEL_LISTS", None)
        else:
            os.environ["FLUIDSIM_KERNEL_LISTS"] = before
    rows, kernels = [], []
    for label, modes in timed.items():
        serial, parallel = statistics.median(modes["serial"]), statistics.median(modes["parallel"])
        ratio, spread = ratio_over_rounds(modes["parallel"], modes["serial"])
        target = 2.0 if "essay" in label else 2.5
        rows.append({"case": label, "serial_s": serial, "parallel_s": parallel, "parallel_over_serial": ratio,
                     "ratio_range": spread, "ahead_s": last[label]["ahead_jit_ms"] / 1e3,
                     "compile": last[label]["compile"],
                     "target": f"<= {target:g} s: serial {'met' if serial <= target else 'missed'}, "
                               f"parallel {'met' if parallel <= target else 'missed'}"})
        print(rows[-1], flush=True)
        for row in sorted(last[label]["ahead"], key=lambda r: -r["ms"])[:TOP]:
            kernels.append({"case": label, "kernel": row["kernel"],
                            "serial_ms": serial_ms[label].get(row["kernel"], float("nan")),
                            "process": row["process"], "ahead_ms": row["ms"], "error": row.get("error", "")})
    return rows, kernels, timed


def main(cc: str = "cc") -> dict:
    del cc  # no C baseline: numba's own compile time is measured
    rows, kernels = [], []
    for label, case in CASES.items():
        profile = compile_profile(case)
        config = {"name": "compile", "scene": "random", "frames": 3, "dt": 0.01, "seed": 0, "threads": 1, **case}
        cold = fluidsim_trial(config, "cold")
        cached = fluidsim_trial(config, "cached", primed_cache(config))
        compiled = sum(profile["kernels"].values())
        rows.append({"case": label, "cold_frame1_ms": cold["first_frame_ms"],
                     "cold_compile_ms": cold["first_frame_compile_ms"], "setup_jit_ms": cold["setup_jit_ms"],
                     "cached_frame1_ms": cached["first_frame_ms"], "build_and_frame_s": profile["total_s"],
                     "numba_compile_s": compiled, "kernels_compiled": len(profile["kernels"]),
                     "target_cold": "met" if cold["first_frame_ms"] <= 2000 else "missed",
                     "target_cached": "met" if cached["first_frame_ms"] <= 30 else "missed"})
        print(rows[-1], flush=True)
        for name, seconds in sorted(profile["kernels"].items(), key=lambda kv: -kv[1])[:TOP]:
            kernels.append({"case": label, "kernel": name, "exclusive_ms": 1e3 * seconds,
                            "share": seconds / compiled if compiled else 0.0})
    ahead, ahead_kernels, timed = compile_ahead_rounds()
    starts = []
    for mode in ("parallel", "serial"):
        grid, tree = timed["eulerian (defaults)"][mode], timed["quadtree (defaults)"][mode]
        ratio, spread = ratio_over_rounds(tree, grid)
        starts.append({"n": COLD_N, "rounds": COLD_ROUNDS, "compile": mode, "eulerian_s": statistics.median(grid),
                       "quadtree_s": statistics.median(tree), "ratio": ratio, "ratio_range": spread,
                       "target": f"<= 1.5x: {'met' if ratio <= 1.5 else 'missed'}"})
    print(starts, flush=True)
    write_tables({"compile": rows, "compile-kernels": kernels, "compile-cold-start": starts,
                  "compile-ahead": ahead, "compile-ahead-kernels": ahead_kernels})
    text = "\n\n".join(["### Cold first frame per algorithm (ms; target <= 2000 cold, <= 30 cached)",
                        markdown_table(rows, list(rows[0])),
                        f"### The {TOP} costliest kernels to compile per case (exclusive of their callees)",
                        markdown_table(kernels, list(kernels[0])),
                        f"### Cold start at n = {COLD_N}, before and after compiling ahead (every JIT cost up to "
                        f"the end of frame 1, s; medians of {COLD_ROUNDS} interleaved rounds; issue 30: <= 2.5 s at "
                        "the defaults, <= 2 s at the essay's settings)", markdown_table(ahead, list(ahead[0])),
                        f"### The {TOP} costliest kernels compiled ahead per case, n = {COLD_N} (the last parallel "
                        "trial of each case, process 0 the trial's own; `serial_ms`: the kernel's compile in a "
                        "serial trial, exclusive of the listed kernels compiled inside it, as its kernel list "
                        "recorded it; `ahead_ms`: its compile ahead, its callees loaded from the cache)", markdown_table(ahead_kernels, list(ahead_kernels[0])),
                        f"### Cold start at n = {COLD_N}, both at their defaults (issue 27: the quadtree within "
                        "1.5x the uniform grid)", markdown_table(starts, list(starts[0]))])
    OUT.mkdir(exist_ok=True)
    (OUT / "compile.md").write_text(text + "\n")
    print(text)
    return {"rows": rows, "kernels": kernels}


if __name__ == "__main__":
    main()
