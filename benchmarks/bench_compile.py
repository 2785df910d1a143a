"""Where a cold first frame goes: numba's compile time per kernel, for each algorithm.

Issue 16's cold-start target is a first frame of at most 2 s for every algorithm with an empty
cache (and at most 30 ms with a primed one). This benchmark runs each algorithm's first frame
in a fresh process with an empty cache, listens to numba's ``numba:compile`` events, and
reports each kernel's compile time exclusive of the kernels it calls (which compile, nested,
inside it), next to the frame's own figures from the runner (`fluidsim_trial`: frame 1, its
compile share, and a cached process's frame 1).
Writes benchmarks/out/compile.{csv,md}.
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile

from common import HERE, OUT, fluidsim_trial, markdown_table, primed_cache, ratio_over_rounds, write_tables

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
    cold = {"eulerian": [], "quadtree": []}
    for _ in range(COLD_ROUNDS):
        for algorithm in cold:
            cold[algorithm].append(compile_profile({"algorithm": algorithm, "n": COLD_N})["total_s"])
    ratio, spread = ratio_over_rounds(cold["quadtree"], cold["eulerian"])
    starts = [{"n": COLD_N, "rounds": COLD_ROUNDS, "eulerian_s": statistics.median(cold["eulerian"]),
               "quadtree_s": statistics.median(cold["quadtree"]), "ratio": ratio, "ratio_range": spread,
               "target": f"<= 1.5x: {'met' if ratio <= 1.5 else 'missed'}"}]
    print(starts[-1], flush=True)
    write_tables({"compile": rows, "compile-kernels": kernels, "compile-cold-start": starts})
    text = "\n\n".join(["### Cold first frame per algorithm (ms; target <= 2000 cold, <= 30 cached)",
                        markdown_table(rows, list(rows[0])),
                        f"### The {TOP} costliest kernels to compile per case (exclusive of their callees)",
                        markdown_table(kernels, list(kernels[0])),
                        f"### Cold start at n = {COLD_N}, both at their defaults (set-up compile + frame 1, s; "
                        f"issue 27: the quadtree within 1.5x)", markdown_table(starts, list(starts[0]))])
    OUT.mkdir(exist_ok=True)
    (OUT / "compile.md").write_text(text + "\n")
    print(text)
    return {"rows": rows, "kernels": kernels}


if __name__ == "__main__":
    main()
