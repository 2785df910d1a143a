"""Quadtree against the uniform grid, side by side in one run.

1. random, the essay's sizes and settings (configs/essay-*.yaml): median steady frame of each
   solver (the quadtree with Samet's search and with the cell map), each trial in a fresh
   process with a primed cache, in ROUNDS rounds of one trial per solver; the ratios are the
   median over rounds of each round's ratio, with their range.
2. plume (configs/plume.yaml, configs/plume-quadtree.yaml) at finest resolution 1024^2 and
   2048^2, with IEEE subnormals and flushed: 100 frames of each solver in this process (kernels
   compiled beforehand), median frame, total time, the quadtree density's relative L2 error
   against the uniform run, leaves, and memory per parcel, for both leaf lookups and both
   starting trees (VARIANTS).
3. the trade curve: velocity_tolerance against time and error at 1024^2 and 2048^2, subnormals
   flushed (quadtree_trade.csv).
   Sections 2 and 3 give each error twice: against the uniform run with the same (the essay's)
   solves (``l2_error``), and against the converged reference (``converged_l2_error``): the uniform
   grid with 4 warm multigrid V-cycles a solve and MacCormack, run once per resolution.
4. both at their defaults (the tree's multigrid and MacCormack against the uniform grid's), the
   plume at 1024^2 by velocity_tolerance, against the converged reference's density and speed,
   the uniform grid at its defaults beside (quadtree_converged.csv): issue 27's target.
1b. a fully refined tree (adapt: false) on the random scene against the uniform grid, both at
   their defaults (the tree's multigrid is the grid's, smoothed lexicographically), at 128^2 and
   1024^2, FULL_FRAMES frames each in this process, FULL_ROUNDS interleaved rounds
   (quadtree_full.csv): issue 27's target (the tree's steady frame within 1.3x).
5. taylor_vortex at 512^2 and 1024^2 finest, both at their defaults, 200 frames of dt 0.0025, each
   trial in a fresh process with a primed cache, TV_ROUNDS rounds: the last frame's error against
   the exact solution and the median steady frame (quadtree_vortex.csv): issue 27's target (within
   1.2x the uniform grid's error at 0.25x its frame or less).
"""
from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np
import yaml

from common import OUT, fluidsim_trial, markdown_table, primed_cache, ratio_over_rounds, time_frames, write_tables

ROOT = Path(__file__).resolve().parent.parent
ESSAY_SIDES = (32, 64, 96, 112, 128)
PLUME_SIDES = (1024, 2048)
TRADE = {1024: (1e-1, 3e-2, 1e-2, 7e-3, 5e-3, 3e-3, 1e-3, 3e-4), 2048: (3e-3, 1e-3, 3e-4)}
"""velocity_tolerance values of the trade curve at each finest resolution (subnormals flushed)."""
FRAMES = 100
CONVERGED_SIDE = 1024
CONVERGED_TOLERANCES = (1e-3, 1e-2, 3e-2, 1e-1)
"""velocity_tolerance values of the tree at its defaults (multigrid, MacCormack) against the uniform
grid at its defaults, at CONVERGED_SIDE^2, subnormals flushed: issue 27's target (within 5% at
4x or more the uniform grid's speed)."""
CONVERGED = {"cycles": 4}
"""The converged reference's solver settings over the uniform grid's defaults (issue 27)."""
FULL_SIDES = (128, 1024)
FULL_FRAMES = 30
FULL_ROUNDS = 3
TV_SIDES = (512, 1024)
TV_ROUNDS = 2
VARIANTS = (("tree", "full"), ("cell-map", "full"), ("cell-map", "active"))
"""The quadtree's variants on the plume, side by side, as (lookup, start): Samet's search and point
search (the essay's), the cell map, and the cell map on a tree that starts refined only where the
scene is active, in arrays that grow with it (start: active)."""


def load(name: str) -> dict:
    return yaml.safe_load((ROOT / "configs" / f"{name}.yaml").read_text())


ROUNDS = 5
"""Rounds of the random-scene comparison: each round runs one fresh-process trial of every solver
in turn, so that the ratio of a round compares trials taken seconds apart (this VM's speed drifts
by 1.5x over minutes, and a slow spell taken by one solver alone would read as a ratio)."""


def fresh_rounds(configs: dict[str, dict], rounds: int) -> dict[str, list[dict]]:
    """Each config's trials (fluidsim_trial: a fresh process loading kernels primed into a cache of
    its own), ``rounds`` rounds of one trial of every config in turn, by column."""
    primed = {column: (config, primed_cache(config)) for column, config in configs.items()}
    trials = {column: [] for column in configs}
    for _ in range(rounds):
        for column, (config, cache) in primed.items():
            trials[column].append(fluidsim_trial(config, "cached", cache))
    return trials


def random_rows() -> list[dict]:
    rows = []
    solvers = (("eulerian", "essay-eulerian", {}), ("quadtree", "essay-quadtree", {}),
               ("quadtree_map", "essay-quadtree", {"lookup": "cell-map"}))
    for side in ESSAY_SIDES:
        configs = {}
        for column, name, solver in solvers:
            config = load(name)
            configs[column] = {**config, "n": side * side, "trials": 1, "solver": {**config.get("solver", {}), **solver}}
        medians = {column: [trial["steady_median_ms"] for trial in trials]
                   for column, trials in fresh_rounds(configs, ROUNDS).items()}
        row = {"n": side * side, "rounds": ROUNDS}
        for column in configs:
            row[f"{column}_ms"] = statistics.median(medians[column])
        for column, key in (("quadtree", "ratio"), ("quadtree_map", "ratio_map")):
            row[key], row[f"{key}_range"] = ratio_over_rounds(medians[column], medians["eulerian"])
        rows.append(row)
        print(row, flush=True)
    return rows


def plume_solver(side: int, algorithm: str, converged: bool = False, **solver):
    """The plume at side^2: with the essay's solves on both (configs/plume-quadtree.yaml, the
    uniform grid at UNIFORM_AS_QUADTREE), or ``converged``: configs/plume.yaml, each algorithm at
    its defaults (multigrid), ``solver`` over them (CONVERGED: the converged reference)."""
    from fluidsim.config import validate
    from fluidsim.runner.frames import build_solver

    config = load("plume" if algorithm == "eulerian" or converged else "plume-quadtree")
    config.update(n=side * side, algorithm=algorithm)
    from fluidsim.algorithms.quadtree.params import UNIFORM_AS_QUADTREE

    same = UNIFORM_AS_QUADTREE if algorithm == "eulerian" and not converged else {}  # the reference that matches
    config["solver"] = {**config["solver"], **same, **solver}
    cfg = validate(config)
    return build_solver(cfg, threads=1), cfg.dt


def plume_run(side: int, algorithm: str, converged: bool = False, **solver) -> dict:
    state, dt = plume_solver(side, algorithm, converged, **solver)
    start = time.perf_counter()
    frames = time_frames(lambda: state.step(dt), FRAMES)
    total = time.perf_counter() - start
    return {"state": state, "median_ms": statistics.median(frames[FRAMES // 2:]), "total_s": total,
            "parcels": state.parcels(), "bytes": state.nbytes()}


def l2_error(state, reference) -> float:
    density = state.export()["density"].astype(np.float64)
    return float(np.linalg.norm(density - reference) / np.linalg.norm(reference))


def full_rows() -> tuple[list[dict], list[str]]:
    """The random scene at FULL_SIDES, the tree fully refined and never adapting, against the
    uniform grid, both at their defaults: median steady frame per round, the ratio's median."""
    from fluidsim.config import validate
    from fluidsim.runner.frames import build_solver

    rows, verdicts = [], []
    for side in FULL_SIDES:
        ms = {"eulerian": [], "quadtree": []}
        for _ in range(FULL_ROUNDS):
            for algorithm, solver in (("eulerian", {}), ("quadtree", {"adapt": False})):
                cfg = validate({"name": "full", "algorithm": algorithm, "scene": "random", "n": side * side,
                                "dt": 0.1, "seed": 0, "threads": 1, "solver": solver})
                state = build_solver(cfg, threads=1)
                ms[algorithm].append(statistics.median(time_frames(lambda: state.step(cfg.dt), FULL_FRAMES)[1:]))
                del state
        row = {"n": side * side, "rounds": FULL_ROUNDS, "eulerian_ms": statistics.median(ms["eulerian"]),
               "quadtree_ms": statistics.median(ms["quadtree"])}
        row["ratio"], row["ratio_range"] = ratio_over_rounds(ms["quadtree"], ms["eulerian"])
        rows.append(row)
        print(row, flush=True)
        verdicts.append(f"fully refined tree, random scene, {side}^2: {row['ratio']:.2f}x the uniform grid's frame "
                        f"(target <= 1.3x: {'met' if row['ratio'] <= 1.3 else 'missed'})")
    return rows, verdicts


def vortex_rows() -> tuple[list[dict], list[str]]:
    """taylor_vortex at TV_SIDES finest, both algorithms at their defaults (configs/taylor-vortex.yaml),
    each trial in a fresh process with a primed cache, TV_ROUNDS rounds of one trial each; the last
    frame's error and the median steady frame; and the verdicts against issue 27's target."""
    base = load("taylor-vortex")
    base = {key: value for key, value in base.items() if key != "sweep"}
    rows, verdicts = [], []
    for side in TV_SIDES:
        configs = {algorithm: {**base, "name": f"tv-{algorithm}", "algorithm": algorithm, "n": side * side}
                   for algorithm in ("eulerian", "quadtree")}
        trials = fresh_rounds(configs, TV_ROUNDS)
        ms = {algorithm: [trial["steady_median_ms"] for trial in mine] for algorithm, mine in trials.items()}
        row = {"finest": f"{side}^2", "rounds": TV_ROUNDS}
        for algorithm, mine in trials.items():
            last = mine[-1]["frames"][-1]  # the same bits every round
            row[f"{algorithm}_ms"] = statistics.median(ms[algorithm])
            row[f"{algorithm}_error"] = last["taylor_vortex_l2_velocity"]
            row[f"{algorithm}_parcels"] = last["parcels"]
        row["frame_ratio"], row["frame_ratio_range"] = ratio_over_rounds(ms["quadtree"], ms["eulerian"])
        row["error_ratio"] = row["quadtree_error"] / row["eulerian_error"]
        rows.append(row)
        print(row, flush=True)
        verdicts.append(f"taylor_vortex {side}^2: error {row['error_ratio']:.2f}x the uniform grid's (target <= 1.2x: "
                        f"{'met' if row['error_ratio'] <= 1.2 else 'missed'}), frame {row['frame_ratio']:.2f}x "
                        f"(target <= 0.25x: {'met' if row['frame_ratio'] <= 0.25 else 'missed'})")
    return rows, verdicts


def main(cc: str = "cc") -> None:
    del cc  # no C baseline here: the uniform solver is the baseline
    from fluidsim.kernels.fpmode import SUPPORTED, set_flush

    plume_run(64, "eulerian")
    plume_run(64, "quadtree")  # compile (or load) the kernels before timing
    plume_run(64, "quadtree", lookup="cell-map")
    plume_run(64, "quadtree", lookup="cell-map", start="active")
    plume_run(64, "eulerian", converged=True)
    plume_run(64, "quadtree", converged=True)
    random = random_rows()
    full, full_verdicts = full_rows()
    vortex, vortex_verdicts = vortex_rows()
    plume, trade, converged_density = [], [], {}
    # Both solvers with IEEE gradual underflow and with subnormals flushed (flush_subnormals):
    # the uniform grid's empty far field decays through the subnormal range, which some CPUs
    # charge for (benchmarks/bench_denormals.py), so the ratio depends on it.
    for flush in (False, True) if SUPPORTED else (False,):
        if SUPPORTED:
            set_flush(flush)
        for side in PLUME_SIDES:
            if side not in converged_density:  # once per resolution: its answer hardly depends on the flush
                run = plume_run(side, "eulerian", converged=True, **CONVERGED)
                converged_density[side] = run["state"].export()["density"].astype(np.float64)
                del run
            uniform = plume_run(side, "eulerian")
            reference = uniform["state"].export()["density"].astype(np.float64)
            for lookup, start in VARIANTS:
                tree = plume_run(side, "quadtree", lookup=lookup, start=start)
                plume.append({
                    "finest": f"{side}^2", "flush": flush, "lookup": lookup, "start": start,
                    "uniform_ms": uniform["median_ms"],
                    "quadtree_ms": tree["median_ms"], "speedup_median": uniform["median_ms"] / tree["median_ms"],
                    "speedup_total": uniform["total_s"] / tree["total_s"],
                    "l2_error": l2_error(tree["state"], reference),
                    "converged_l2_error": l2_error(tree["state"], converged_density[side]),
                    "uniform_converged_l2_error": l2_error(uniform["state"], converged_density[side]),
                    "leaves": tree["parcels"], "leaf_fraction": tree["parcels"] / side ** 2,
                    "uniform_bytes_per_cell": uniform["bytes"] / uniform["parcels"],
                    "quadtree_bytes_per_leaf": tree["bytes"] / tree["parcels"],
                    "memory_ratio": tree["bytes"] / uniform["bytes"]})
                print(plume[-1], flush=True)
                del tree
            if flush == SUPPORTED:
                for tolerance in TRADE.get(side, ()):
                    run = plume_run(side, "quadtree", velocity_tolerance=tolerance)
                    trade.append({"finest": side, "flush": flush, "velocity_tolerance": tolerance,
                                  "median_ms": run["median_ms"], "total_s": run["total_s"],
                                  "uniform_median_ms": uniform["median_ms"], "uniform_total_s": uniform["total_s"],
                                  "speedup_median": uniform["median_ms"] / run["median_ms"],
                                  "l2_error": l2_error(run["state"], reference),
                                  "converged_l2_error": l2_error(run["state"], converged_density[side]),
                                  "leaves": run["parcels"]})
                    print(trade[-1], flush=True)
            del uniform
    if SUPPORTED:
        set_flush(True)
    converged = []
    reference_run = plume_run(CONVERGED_SIDE, "eulerian", converged=True, **CONVERGED)
    reference = reference_run["state"].export()["density"].astype(np.float64)
    del reference_run["state"]

    def converged_row(label: str, run: dict) -> dict:
        row = {"finest": f"{CONVERGED_SIDE}^2", "run": label, "converged_ms": reference_run["median_ms"],
               "ms": run["median_ms"], "speedup_median": reference_run["median_ms"] / run["median_ms"],
               "l2_error": l2_error(run.pop("state"), reference), "leaf_fraction": run["parcels"] / CONVERGED_SIDE ** 2}
        print(row, flush=True)
        return row

    converged.append(converged_row("uniform grid, defaults", plume_run(CONVERGED_SIDE, "eulerian", converged=True)))
    for tolerance in CONVERGED_TOLERANCES:
        converged.append(converged_row(f"quadtree, defaults, velocity_tolerance {tolerance:g}",
                                       plume_run(CONVERGED_SIDE, "quadtree", converged=True,
                                                 velocity_tolerance=tolerance)))
    trees = [row for row in converged if row["run"].startswith("quadtree")]
    best = max((row for row in trees if row["l2_error"] <= 0.05), key=lambda row: row["speedup_median"], default=None)
    verdict = ("none within 5%" if best is None else
               f"fastest within 5% of the converged reference: {best['speedup_median']:.2f}x its speed at "
               f"{best['l2_error']:.2%} ({best['run']}; target >= 4x: {'met' if best['speedup_median'] >= 4 else 'missed'})")
    if SUPPORTED:
        set_flush(False)
    write_tables({"quadtree_random": random, "quadtree_plume": plume, "quadtree_trade": trade,
                  "quadtree_converged": converged, "quadtree_vortex": vortex, "quadtree_full": full})
    text = "\n\n".join([
        "### Quadtree on `random` (essay settings), median steady frame, ms", markdown_table(
            random, ["n", "eulerian_ms", "quadtree_ms", "ratio", "ratio_range", "quadtree_map_ms", "ratio_map",
                     "ratio_map_range"]),
        f"### A fully refined tree (adapt: false) on `random`, both at their defaults, {FULL_FRAMES} frames, "
        f"{FULL_ROUNDS} rounds", markdown_table(full, list(full[0])), "\n".join(f"- {line}" for line in full_verdicts),
        f"### Quadtree on `plume`, {FRAMES} frames (median of the second half; total includes the tree's warm-up)",
        markdown_table(plume, list(plume[0])),
        "### Trade curve (velocity_tolerance)", markdown_table(trade, list(trade[0])),
        f"### Both at their defaults (converged solves), {CONVERGED_SIDE}^2, subnormals flushed",
        markdown_table(converged, list(converged[0])), f"- {verdict}",
        f"### taylor_vortex, both at their defaults, {TV_ROUNDS} rounds of fresh-process trials",
        markdown_table(vortex, list(vortex[0])), "\n".join(f"- {line}" for line in vortex_verdicts),
    ])
    OUT.mkdir(exist_ok=True)
    (OUT / "quadtree.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
