"""Issue 28's targets on the dam break (a column twice as tall as wide, 0.25 x 0.5 of the box),
validated as the field validates it, for both SPH formulations at their default settings:

1. the surge front within 5% of Martin & Moyce's (1952, the larger column) gate-corrected front
   (their data read at the simulation's T + 0.175, Lethe's correction) at every frame with
   1 <= T <= 3, at 40 and at 80 particles across, within 3% at 160 across, and a largest error
   that falls 20 -> 40 -> 80 -> 160; the raw comparison, their smaller column and Koshizuka & Oka
   (1996, raw) beside it;
2. no particle above 1.1 x the initial column height while 1 <= T <= 3;
3. the default's (WCSPH's) frame within 1.3x Mueller's (the default before issue 28) at the same
   particle count: dt = 4 ms frames with substeps: auto (as the accuracy runs and
   configs/trade-sph.yaml) from the release, the two formulations' frames interleaved in one
   process (this VM's speed drifts by tens of % between fresh-process rounds), the ratio the
   median of the frame pairs' ratios.

The accuracy runs are in this process (85 frames of 4 ms: T <= 3.01), kernels compiled first on
a small copy. Writes benchmarks/out/dam_break.{csv,md}.
"""
from __future__ import annotations

import math
import statistics
import time

from common import OUT, markdown_table, write_tables

ACROSS = (20, 40, 80, 160)
FRAMES, DT = 85, 0.004
FORMULATIONS = ("mueller", "wcsph")
DEFAULT = "wcsph"
SPEED_ACROSS = (40, 80)
SPEED_FRAMES = 40
COMPARISONS = ("martin_moyce_corrected_max", "martin_moyce_raw_max", "martin_moyce_small_corrected_max",
               "koshizuka_oka_raw_max", "martin_moyce_corrected_rms")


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
    worst = max((r for r in rows if 1.0 <= r["surge_T"] <= 3.0 and math.isfinite(r["martin_moyce_corrected_error"])),
                key=lambda r: abs(r["martin_moyce_corrected_error"]))
    return {"formulation": formulation, "across": across, "n": cfg.n, "median_ms": statistics.median(times[1:]),
            "substeps": statistics.median(substeps), **summary, "worst_at_T": worst["surge_T"],
            "worst_signed": worst["martin_moyce_corrected_error"], "finite": solver.is_finite()}


def speed(n: int, frames: int = SPEED_FRAMES) -> dict:
    """Both formulations' frames at n particles, interleaved frame by frame in this process (main
    compiles both before: frame 1 is left out regardless), so that the machine's drift falls on
    both alike: the medians and the median of the frame pairs' ratios."""
    from fluidsim.config import validate
    from fluidsim.runner.frames import build_solver

    solvers = {}
    for formulation in FORMULATIONS:
        cfg = validate({"name": "speed", "algorithm": "sph-grid", "scene": "dam_break", "n": n, "dt": DT, "threads": 1,
                        "solver": {"formulation": formulation, "substeps": "auto"}})
        solvers[formulation] = build_solver(cfg, threads=1)
    times = {f: [] for f in FORMULATIONS}
    for frame in range(frames + 1):
        for formulation in (FORMULATIONS if frame % 2 == 0 else FORMULATIONS[::-1]):
            start = time.perf_counter()
            solvers[formulation].step(DT)
            times[formulation].append((time.perf_counter() - start) * 1e3)
    mueller, wcsph = times["mueller"][1:], times["wcsph"][1:]  # frame 1 apart
    return {"mueller_ms": statistics.median(mueller), "wcsph_ms": statistics.median(wcsph),
            "ratio": statistics.median(w / m for w, m in zip(wcsph, mueller)),
            "substeps": f"{solvers['mueller'].last_substeps}/{solvers['wcsph'].last_substeps}"}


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
    for across in SPEED_ACROSS:
        n = 2 * across * across
        speeds.append({"case": f"dam break, {across} across, dt 4 ms, substeps auto, {SPEED_FRAMES} frames", "n": n,
                       **speed(n)})
        print(speeds[-1], flush=True)
    notes = []
    for formulation in FORMULATIONS:
        mine = {row["across"]: row for row in rows if row["formulation"] == formulation}
        worst = {a: mine[a].get("martin_moyce_corrected_max", math.nan) for a in ACROSS}
        raw = {a: mine[a].get("martin_moyce_raw_max", math.nan) for a in ACROSS}
        met = all(worst[a] <= 0.05 for a in (40, 80))
        fine = worst[160] <= 0.03
        falls = all(worst[a] > worst[b] for a, b in zip(ACROSS, ACROSS[1:]))
        height = max(mine[a].get("max_height_ratio", math.nan) for a in ACROSS)
        notes.append(f"{formulation}{' (default)' if formulation == DEFAULT else ''}: largest |error| against the "
                     "corrected front over 1 <= T <= 3 at " + "/".join(str(a) for a in ACROSS) + " across "
                     + "/".join(f"{worst[a]:.1%}" for a in ACROSS)
                     + f" (<= 5% at 40 and 80: {'met' if met else 'missed'}; <= 3% at 160: {'met' if fine else 'missed'}; "
                     + f"falls with resolution: {'yes' if falls else 'no'}); raw "
                     + "/".join(f"{raw[a]:.1%}" for a in ACROSS)
                     + f"; highest particle {height:.2f} x the column (<= 1.1: {'met' if height <= 1.1 else 'missed'})")
    for row in speeds:
        notes.append(f"wcsph / mueller frame at {row['n']}: {row['ratio']:.2f}x (<= 1.3x: "
                     f"{'met' if row['ratio'] <= 1.3 else 'missed'})")
    columns = ["formulation", "across", "n", "median_ms", "substeps", *COMPARISONS, "worst_at_T", "worst_signed",
               "max_height_ratio"]
    text = "\n\n".join(["### Dam break against Martin & Moyce (1952), corrected (T + 0.175) and raw, and Koshizuka "
                        "& Oka (1996), 1 <= T <= 3", markdown_table(rows, columns),
                        "### WCSPH's frame against Mueller's, dam break, 1 thread",
                        markdown_table(speeds, ["case", "n", "mueller_ms", "wcsph_ms", "ratio", "substeps"]),
                        "\n".join(f"- {line}" for line in notes)])
    write_tables({"dam_break": rows, "dam_break-speed": speeds})
    (OUT / "dam_break.md").write_text(text + "\n")
    print(text)
    return {"rows": rows, "speeds": speeds}


if __name__ == "__main__":
    main()
