"""Two checkouts of fluidsim side by side: the steady frame (and each stage) of the same configs,
each measurement in a fresh process importing one checkout, the checkouts alternating round by
round, so a change of code (a refactor that must not cost speed) is measured against the code
before it on one machine in one run.

    git worktree add /tmp/before <commit>
    python benchmarks/bench_checkouts.py /tmp/before . --control /tmp/before-copy

``--control`` runs a third checkout of the *same* code as the first: its ratio to the first is
what this harness reads as a change where there is none (the noise floor). Not part of
`make bench` (it needs a second checkout). The cases cover the quadtree (issue 18's refactor),
and the uniform grid and both SPH algorithms (issue 26's: one home per algorithm, kernels by
concern, SPH argument bundles), the SPH ones on 1 and 2 threads. Each case's frames are also
checked equal across the checkouts and rounds (the mass and energy of the last frame, bit for
bit): where one differs the harness names it and exits 1, so a refactor measured here is also one
that changed no result.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASES = {
    "essay 64^2, tree": ("essay-quadtree", {"n": 64 * 64}, {}),
    "essay 128^2, tree": ("essay-quadtree", {"n": 128 * 128}, {}),
    "essay 128^2, cell map": ("essay-quadtree", {"n": 128 * 128}, {"lookup": "cell-map"}),
    "plume 512^2, cell map": ("plume-quadtree", {"n": 512 * 512}, {}),
    "plume 512^2, tree": ("plume-quadtree", {"n": 512 * 512}, {"lookup": "tree"}),
    "cavity 64^2, defaults": (None, {"name": "c", "algorithm": "quadtree", "scene": "cavity", "n": 4096, "dt": 0.05}, {}),
    "uniform essay 128^2": ("essay-eulerian", {"n": 128 * 128}, {}),
    "uniform defaults 256^2": (None, {"name": "u", "algorithm": "eulerian", "n": 256 * 256}, {}),
    "uniform obstacle 128^2": (None, {"name": "o", "algorithm": "eulerian", "scene": "obstacle", "n": 128 * 128,
                                      "dt": 0.01}, {}),
    "sph-brute essay 1024": ("essay-sph-brute", {"n": 1024}, {}),
    "sph-grid essay 4096": ("essay-sph-grid", {"n": 4096}, {}),
    "sph-grid wcsph dam break 1600": (None, {"name": "d", "algorithm": "sph-grid", "scene": "dam_break", "n": 1600},
                                      {"formulation": "wcsph"}),
    "sph-grid taylor_green 4096 (shifting)": (None, {"name": "t", "algorithm": "sph-grid", "scene": "taylor_green",
                                                   "n": 4096, "dt": 0.002}, {}),
    "sph-grid essay 4096, 2 threads": ("essay-sph-grid", {"n": 4096}, {}),
    "sph-brute essay 1024, 2 threads": ("essay-sph-brute", {"n": 1024}, {}),
}
"""name -> (config in configs/ or None, top-level keys, solver keys); a name ending ", 2 threads"
runs on two threads, every other on one."""


def worker(case: str, checkout: str, frames: int) -> None:
    """One measurement: 3 unmeasured frames, then ``frames`` timed ones, stage by stage."""
    import yaml

    from fluidsim.config import validate
    from fluidsim.runner.frames import build_solver

    name, top, solver = CASES[case]
    raw = yaml.safe_load((Path(checkout) / "configs" / f"{name}.yaml").read_text()) if name else {}
    raw = {**raw, **top, "solver": {**raw.get("solver", {}), **solver}}
    config = validate(raw)
    state = build_solver(config, threads=2 if case.endswith(", 2 threads") else 1)
    for _ in range(3):
        state.step(config.dt)
    stages = state.stages()
    times, per_stage = [], {name: [] for name, _ in stages}
    for _ in range(frames):
        ns = {name: 0 for name, _ in stages}
        t0 = time.perf_counter_ns()
        state.step(config.dt, stages, ns)
        times.append((time.perf_counter_ns() - t0) / 1e6)
        for key, value in ns.items():
            per_stage[key].append(value / 1e6)
    summary = state.diagnostics()
    print(json.dumps({"median_ms": statistics.median(times), "parcels": state.parcels(),
                      "stages": {k: statistics.median(v) for k, v in per_stage.items()},
                      "result": repr((summary.get("mass"), summary.get("kinetic_energy")))}))


def measure(checkout: Path, case: str, frames: int, cache: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(checkout), "NUMBA_CACHE_DIR": str(cache), "FLUIDSIM_PLUGINS": "0",
           "NUMBA_NUM_THREADS": "2"}
    done = subprocess.run([sys.executable, __file__, "--worker", case, str(checkout), str(frames)], env=env,
                          capture_output=True, text=True, cwd=tempfile.gettempdir())
    if done.returncode:
        raise SystemExit(f"{checkout}: {case} failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("before", type=Path, help="the checkout of the code before the change")
    parser.add_argument("after", type=Path, help="the checkout of the code after it")
    parser.add_argument("--control", type=Path, help="a second checkout of the code before (the noise floor)")
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--case", action="append", choices=list(CASES), help="default: every case")
    args = parser.parse_args()
    checkouts = {"before": args.before.resolve(), "after": args.after.resolve()}
    if args.control:
        checkouts["control"] = args.control.resolve()
    caches = {label: Path(tempfile.mkdtemp(prefix=f"fluidsim-checkout-{label}-")) for label in checkouts}
    cases = args.case or list(CASES)
    results = {(case, label): [] for case in cases for label in checkouts}
    for round_ in range(args.rounds + 1):  # round 0 compiles into each checkout's cache, unmeasured
        for case in cases:
            labels = list(checkouts) if round_ % 2 == 0 else list(reversed(checkouts))
            for label in labels:
                found = measure(checkouts[label], case, args.frames, caches[label])
                if round_:
                    results[case, label].append(found)
    print(f"{args.rounds} rounds x {args.frames} frames; medians over rounds of each round's ratio")
    changed = []
    for case in cases:
        before = results[case, "before"]
        differ = sorted({label for label in checkouts for found in results[case, label]
                         if found["result"] != before[0]["result"]})
        if differ:
            changed.append(f"{case}: the last frame's mass and energy differ in {', '.join(differ)}: "
                           f"{[results[case, label][0]['result'] for label in checkouts]}")
        line = f"{case}: before {statistics.median(r['median_ms'] for r in before):.3f} ms"
        for label in [l for l in checkouts if l != "before"]:
            ratios = sorted(b["median_ms"] / a["median_ms"] for a, b in zip(before, results[case, label]))
            line += (f"; {label} {statistics.median(r['median_ms'] for r in results[case, label]):.3f} ms, "
                     f"{label}/before {statistics.median(ratios):.3f} (range {ratios[0]:.3f}-{ratios[-1]:.3f})")
        print(line)
    for line in changed:
        print(line)
    if changed:  # a refactor measured here must change no result
        raise SystemExit(1)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--worker"]:
        worker(sys.argv[2], sys.argv[3], int(sys.argv[4]))
    else:
        main()
