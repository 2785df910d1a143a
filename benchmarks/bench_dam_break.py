"""Issue 15's targets on the dam break (a column twice as tall as wide, 0.25 x 0.5 of the box)
against Martin & Moyce (1952), for both SPH formulations at their default settings:

1. the surge front within 5% of Martin & Moyce's (the larger column) at every frame with
   1 <= T <= 3, at 40 and at 80 particles across, and an error that falls from 20 to 40 to 80
   across; the smaller column's figure beside it (the spread of the experiment);
2. no particle above 1.1 x the initial column height while 1 <= T <= 3;
3. wcsph's frame at 16384 particles within 1.5x of Mueller's: the user's frame (dt = 5 ms,
   substeps: auto, as configs/dam-break.yaml) and one step at the same dt, each the median of
   rounds that alternate the formulations in fresh processes, the ratio the median of the
   rounds' ratios.

The accuracy runs are in this process (85 frames of 4 ms: T <= 3.01), kernels compiled first on
a small copy. Writes benchmarks/out/dam_break.{csv,md}.
"""
from __future__ import annotations

import math
import statistics
import time

from common import OUT, fluidsim_trial, markdown_table, write_tables

ACROSS = (20, 40, 80)
FRAMES, DT = 85, 0.004
FORMULATIONS = ("mueller", "wcsph")
SPEED_N = 16384
ROUNDS = 3


def accuracy(formulation: str, across: int) -> dict:
    from fluidsim.config import validate
    from fluidsim.metrics import trial_summary
    from fluidsim.runner.frames import build_solver
    from fluidsim.registry import SCENES

    cfg = validate({"name": "db", "algorithm": "sph-grid", "scene": "dam_break", "n": 2 * across * across,
                    "dt": DT, "threads": 1, "solver": {"formulation": formulation, "substeps": "auto"}})
    solver = build_solver(cfg, threads=1)
    metric = SCENES["dam_break"].metrics("sph-grid")
    params, solver_params = cfg.scene_params_model(), cfg.solver_params()
    rows, times, substeps = [], [], []
    for frame in range(1, FRAMES + 1):
        start = time.perf_counter()
        solver.step(DT)
        times.append((time.perf_counter() - start) * 1e3)
        substeps.append(solver.last_substeps)
        rows.append(metric(solver.export(), frame * DT, params, solver_params))
    summary = trial_summary(rows)
    return {"formulation": formulation, "across": across, "n": cfg.n, "median_ms": statistics.median(times[1:]),
            "substeps": statistics.median(substeps), **summary, "finite": solver.is_finite()}


def speed(formulation: str, substeps, dt: float, frames: int) -> float:
    config = {"name": "speed", "algorithm": "sph-grid", "scene": "dam_break", "n": SPEED_N, "frames": frames,
              "dt": dt, "seed": 0, "threads": 1, "solver": {"formulation": formulation, "substeps": substeps}}
    return fluidsim_trial(config, "cold")["steady_median_ms"]


def main(cc: str = "cc") -> dict:
    del cc  # no C baseline: the experiment is the reference; the speed target is against Mueller's frame
    for formulation in FORMULATIONS:  # compile outside the timings
        accuracy(formulation, 6)
    rows = []
    for formulation in FORMULATIONS:
        for across in ACROSS:
            rows.append(accuracy(formulation, across))
            print(rows[-1], flush=True)
    speeds = []
    for label, substeps, dt, frames in (("frame: dt 5 ms, substeps auto", "auto", 0.005, 8),
                                        ("one step, dt = 50 us (below both bounds)", 1, 5e-5, 30)):
        rounds = []
        for _ in range(ROUNDS):
            rounds.append({f: speed(f, substeps, dt, frames) for f in FORMULATIONS})
        speeds.append({"case": label, "n": SPEED_N,
                       "mueller_ms": statistics.median(r["mueller"] for r in rounds),
                       "wcsph_ms": statistics.median(r["wcsph"] for r in rounds),
                       "ratio": statistics.median(r["wcsph"] / r["mueller"] for r in rounds)})
        print(speeds[-1], flush=True)
    notes = []
    for formulation in FORMULATIONS:
        mine = {row["across"]: row for row in rows if row["formulation"] == formulation}
        worst = {a: mine[a].get("martin_moyce_max", math.nan) for a in ACROSS}
        met = all(worst[a] <= 0.05 for a in (40, 80))
        falls = worst[20] > worst[40] > worst[80]
        height = max(mine[a].get("max_height_ratio", math.nan) for a in ACROSS)
        notes.append(f"{formulation}: largest |error| over 1 <= T <= 3 at 20/40/80 across "
                     + "/".join(f"{worst[a]:.1%}" for a in ACROSS)
                     + f" (target <= 5% at 40 and 80: {'met' if met else 'missed'}; falls with resolution: "
                     + f"{'yes' if falls else 'no'}); highest particle {height:.2f} x the column "
                     + f"(target <= 1.1: {'met' if height <= 1.1 else 'missed'})")
    frame = speeds[0]["ratio"]
    notes.append(f"wcsph / mueller frame at {SPEED_N}: {frame:.2f}x (target <= 1.5x: {'met' if frame <= 1.5 else 'missed'});"
                 f" one step at the same dt: {speeds[1]['ratio']:.2f}x")
    columns = ["formulation", "across", "n", "median_ms", "substeps", "martin_moyce_max", "martin_moyce_small_max",
               "martin_moyce_rms", "max_height_ratio"]
    text = "\n\n".join(["### Dam break against Martin & Moyce (1952), 1 <= T <= 3", markdown_table(rows, columns),
                        "### WCSPH's frame against Mueller's, dam break, 1 thread",
                        markdown_table(speeds, ["case", "n", "mueller_ms", "wcsph_ms", "ratio"]),
                        "\n".join(f"- {line}" for line in notes)])
    write_tables({"dam_break": rows, "dam_break-speed": speeds})
    (OUT / "dam_break.md").write_text(text + "\n")
    print(text)
    return {"rows": rows, "speeds": speeds}


if __name__ == "__main__":
    main()
