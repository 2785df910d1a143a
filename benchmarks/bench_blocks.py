"""Block leaves (solver.block, issue 27 item 4) against the uniform grid and the cell-leaf tree,
side by side in one process (kernels compiled beforehand), one thread, rounds interleaved:

1. random, the tree fully refined (adapt: false), every solver at its defaults, at 128^2 and
   1024^2: median steady frame per round, the ratio to the uniform grid's the median over rounds
   (issue 27's target: within 1.3x);
2. taylor_vortex at 512^2 and 1024^2 finest, every solver at its defaults (configs/taylor-vortex.yaml:
   200 frames of dt 0.0025): the last frame's velocity error against the exact vortex and the
   median steady frame (target: within 1.2x the grid's error at 0.25x its frame or less);
3. taylor_green 128^2, Re = 100, to t = 1 (bench_taylor_green's defaults case): error and frame
   (target: error within 1.3x the grid's, frame within 1.5x);
4. the plume (configs/plume.yaml) at 1024^2, 100 frames, subnormals flushed: the density's relative
   L2 error against the converged reference (the uniform grid with 4 V-cycles a solve) and the
   speed-up over it, blocks at their default velocity tolerance (auto: 0.1) and at tighter ones,
   the uniform grid at its defaults beside (target: within 5% at 4x the reference's speed or more).
"""
from __future__ import annotations

import statistics

from common import OUT, markdown_table, ratio_over_rounds, time_frames, write_tables

BLOCKS = (8, 16)
FULL_SIDES = (128, 1024)
FULL_FRAMES = {128: 30, 1024: 8}
ROUNDS = 3
TV_SIDES = (512, 1024)
PLUME_SIDE = 1024
PLUME_FRAMES = 100
PLUME_TOLERANCES = (1e-3, 3e-2, 1e-1)  # 0.1: velocity_tolerance auto's with blocks


def _solver(algorithm: str, scene: str, side: int, solver: dict, **config):
    from fluidsim.config import validate
    from fluidsim.runner.frames import build_solver

    cfg = validate({"name": "blocks", "algorithm": algorithm, "scene": scene, "n": side * side, "threads": 1,
                    "seed": 0, "solver": solver, **config})
    return cfg, build_solver(cfg, threads=1)


def _columns() -> list[tuple[str, str, dict]]:
    return [("uniform", "eulerian", {}), ("cells", "quadtree", {"block": 1})] + \
        [(f"block{b}", "quadtree", {"block": b}) for b in BLOCKS]


def full_rows() -> tuple[list[dict], list[str]]:
    rows, verdicts = [], []
    for side in FULL_SIDES:
        ms: dict[str, list[float]] = {column: [] for column, _, _ in _columns()}
        for _ in range(ROUNDS):
            for column, algorithm, solver in _columns():
                extra = {} if algorithm == "eulerian" else {"adapt": False}
                cfg, state = _solver(algorithm, "random", side, {**solver, **extra}, dt=0.1)
                state.step(cfg.dt)
                ms[column].append(statistics.median(time_frames(lambda: state.step(cfg.dt), FULL_FRAMES[side])))
                del state
        row = {"side": side, "rounds": ROUNDS}
        for column in ms:
            row[f"{column}_ms"] = statistics.median(ms[column])
        for column in ms:
            if column != "uniform":
                row[f"{column}_ratio"], row[f"{column}_range"] = ratio_over_rounds(ms[column], ms["uniform"])
        rows.append(row)
        print(row, flush=True)
        for column in ms:
            if column != "uniform":
                ratio = row[f"{column}_ratio"]
                verdicts.append(f"fully refined {column}, random {side}^2: {ratio:.2f}x the uniform grid's frame "
                                f"(target <= 1.3x: {'met' if ratio <= 1.3 else 'missed'})")
    return rows, verdicts


def _error(scene: str, cfg, state, time: float, key: str) -> float:
    from fluidsim.registry import SCENES

    return SCENES[scene].metrics(cfg.algorithm)(state.export(), time, cfg.scene_params_model(),
                                                cfg.solver_params())[key]


def accuracy_rows() -> tuple[list[dict], list[str]]:
    cases = [("taylor_vortex", side, 200, 0.0025, {}, "taylor_vortex_l2_velocity", 1.2, 0.25) for side in TV_SIDES]
    cases.append(("taylor_green", 128, 512, 1.0 / 512, {"viscosity": 0.01}, "tg_l2_velocity", 1.3, 1.5))
    rows, verdicts = [], []
    for scene, side, frames, dt, solver, key, error_target, frame_target in cases:
        row = {"scene": scene, "side": side, "frames": frames}
        for column, algorithm, own in _columns():
            if column == "cells" and scene == "taylor_vortex":
                continue  # bench_quadtree's section 5 measures the cell-leaf tree here (fresh processes)
            cfg, state = _solver(algorithm, scene, side, {**solver, **own}, dt=dt)
            times = time_frames(lambda: state.step(dt), frames)
            row[f"{column}_ms"] = statistics.median(times[1:])
            row[f"{column}_error"] = _error(scene, cfg, state, frames * dt, key)
            row[f"{column}_parcels"] = state.parcels()
            del state
        rows.append(row)
        print(row, flush=True)
        for column in [c for c, _, _ in _columns()[1:] if f"{c}_ms" in row]:
            error = row[f"{column}_error"] / row["uniform_error"]
            frame = row[f"{column}_ms"] / row["uniform_ms"]
            verdicts.append(f"{scene} {side}^2, {column}: error {error:.2f}x the grid's (target <= {error_target}x: "
                            f"{'met' if error <= error_target else 'missed'}), frame {frame:.2f}x (target <= "
                            f"{frame_target}x: {'met' if frame <= frame_target else 'missed'})")
    return rows, verdicts


def plume_rows() -> tuple[list[dict], list[str]]:
    import numpy as np
    import yaml

    from fluidsim.algorithms.quadtree.params import VELOCITY_TOLERANCES

    from common import HERE

    base = yaml.safe_load((HERE.parent / "configs" / "plume.yaml").read_text())
    base = {key: value for key, value in base.items() if key not in ("name", "frames", "trials", "jit")}

    def run(label: str, algorithm: str, solver: dict) -> dict:
        from fluidsim.config import validate
        from fluidsim.runner.frames import build_solver

        cfg = validate({**base, "name": "plume", "algorithm": algorithm, "n": PLUME_SIDE ** 2, "threads": 1,
                        "solver": {**base.get("solver", {}), **solver}})
        state = build_solver(cfg, threads=1)
        times = time_frames(lambda: state.step(cfg.dt), PLUME_FRAMES)
        density = state.export()["density"].astype(np.float64)
        return {"case": label, "median_ms": statistics.median(times[PLUME_FRAMES // 2:]), "density": density,
                "parcels": state.parcels(), "bytes_per_parcel": state.nbytes() / state.parcels()}

    cases = [run("converged reference (4 V-cycles)", "eulerian", {"cycles": 4}),
             run("uniform grid, defaults", "eulerian", {})]
    for block in BLOCKS:
        for tolerance in PLUME_TOLERANCES:
            default = " (auto: the default)" if tolerance == VELOCITY_TOLERANCES["blocks"] else ""
            cases.append(run(f"block {block}, velocity_tolerance {tolerance:g}{default}", "quadtree",
                             {"block": block, "velocity_tolerance": tolerance}))
    reference = cases[0]
    rows, verdicts = [], []
    for case in cases:
        error = float(np.linalg.norm(case["density"] - reference["density"]) / np.linalg.norm(reference["density"]))
        row = {"case": case["case"], "median_ms": case["median_ms"], "speed_up": reference["median_ms"] / case["median_ms"],
               "error": error, "parcels": case["parcels"], "bytes_per_parcel": case["bytes_per_parcel"]}
        rows.append(row)
        print(row, flush=True)
        if case["case"].startswith("block"):
            verdicts.append(f"plume {PLUME_SIDE}^2, {case['case']}: {error:.2%} off the converged run at "
                            f"{row['speed_up']:.2f}x its speed (target within 5% at >= 4x: "
                            f"{'met' if error <= 0.05 and row['speed_up'] >= 4 else 'missed'})")
    return rows, verdicts


def main(cc: str = "cc") -> None:
    del cc  # no C baseline: the uniform grid is the baseline
    for column, algorithm, solver in _columns():  # compile (or load) every kernel before timing
        _solver(algorithm, "random", 64, {**solver, "adapt": False} if algorithm == "quadtree" else solver,
                dt=0.1)[1].step(0.1)
    full, full_verdicts = full_rows()
    accuracy, accuracy_verdicts = accuracy_rows()
    from fluidsim.kernels.fpmode import SUPPORTED, set_flush

    flushed = set_flush(True) if SUPPORTED else None
    try:
        plume, plume_verdicts = plume_rows()
    finally:
        if flushed is not None:
            set_flush(flushed)
    write_tables({"blocks_full": full, "blocks_accuracy": accuracy, "blocks_plume": plume})
    text = "\n\n".join([
        "### Fully refined trees (adapt: false) on `random`, every solver at its defaults, median steady frame, ms",
        markdown_table(full, list(full[0])),
        "### taylor_vortex and taylor_green at the defaults: last frame's velocity error, median steady frame",
        markdown_table(accuracy, list(dict.fromkeys(key for row in accuracy for key in row))),
        f"### The plume at {PLUME_SIDE}^2, {PLUME_FRAMES} frames, subnormals flushed, against the converged reference",
        markdown_table(plume, list(plume[0])),
        "\n".join(f"- {line}" for line in full_verdicts + accuracy_verdicts + plume_verdicts),
    ])
    OUT.mkdir(exist_ok=True)
    (OUT / "blocks.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
