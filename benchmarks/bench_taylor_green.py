"""Issue 14's targets on the Taylor-Green vortex (Re = 100, t = 1, the exact solution), each a
relative L2 velocity error of the last frame, with the steady median ms of a frame beside it:

1. the uniform grid's best setting at 128^2 (MacCormack, converged solves, CFL 0.25): <= 1%;
   Stam's back-trace beside it;
2. the quadtree within 1.5x of the uniform grid's error at the same finest resolution: the
   same solves and advection on both (Gauss-Seidel sweeps), and the quadtree's best against the
   uniform grid's best; and both at their defaults (the tree's multigrid): the error within 1.3x,
   the median frame within 1.5x (issue 27);
3. SPH at 128 particles across <= 5%, at default settings (WCSPH with particle shifting in a
   periodic box); Mueller's formulation (the essay's) with and without shifting beside it, at
   32, 64 and 128 across (the best reached is reported, met or not).

Each run is in this process, kernels compiled first on a small copy. Writes
benchmarks/out/taylor_green.{csv,md}.
"""
from __future__ import annotations

import statistics
import time

from common import OUT, markdown_table, write_tables

SIDE = 128
GRID_CFL = 0.25
"""Courant number of the grids' frames at the vortex's peak speed (dt = CFL / side)."""
SPH_DT = 0.01
"""A particle frame; substeps: auto keeps every step within the explicit bound."""


def run(algorithm: str, n: int, dt: float, solver: dict) -> dict:
    from fluidsim.config import validate
    from fluidsim.runner.frames import build_solver
    from fluidsim.registry import SCENES

    cfg = validate({"name": "tg", "algorithm": algorithm, "scene": "taylor_green", "n": n, "dt": dt, "threads": 1,
                    "solver": {"viscosity": 0.01, **solver}})
    state = build_solver(cfg, threads=1)
    frames = round(1.0 / dt)
    times = []
    for _ in range(frames):
        start = time.perf_counter()
        state.step(dt)
        times.append((time.perf_counter() - start) * 1e3)
    error = SCENES["taylor_green"].metrics(algorithm)(state.export(), frames * dt, cfg.scene_params_model(),
                                                      cfg.solver_params())
    return {"median_ms": statistics.median(times[1:]), "error": error["tg_l2_velocity"],
            "decay_rate_error": error.get("tg_decay_rate_error", float("nan")), "parcels": state.parcels()}


def main(cc: str = "cc") -> list[dict]:
    del cc  # no C baseline: the exact solution is the reference
    from fluidsim.algorithms.quadtree.params import ESSAY_SOLVES, UNIFORM_AS_QUADTREE

    grid_cases = [
        ("uniform grid, best: MacCormack, 4 V-cycles", "eulerian", {"advection": "maccormack", "cycles": 4}),
        ("uniform grid, Stam's back-trace, 4 V-cycles", "eulerian", {"advection": "linear", "cycles": 4}),
        ("uniform grid, 40 sweeps, Stam (the quadtree's solves)", "eulerian", {**UNIFORM_AS_QUADTREE, "iterations": 40}),
        ("quadtree, 40 sweeps, Stam", "quadtree", {**ESSAY_SOLVES, "iterations": 40}),
        ("uniform grid, 40 sweeps, MacCormack", "eulerian", {**UNIFORM_AS_QUADTREE, "iterations": 40,
                                                            "advection": "maccormack"}),
        ("quadtree, 40 sweeps, MacCormack", "quadtree", {**ESSAY_SOLVES, "iterations": 40, "advection": "maccormack"}),
        ("uniform grid, defaults", "eulerian", {}),
        ("quadtree, defaults (multigrid on its levels, MacCormack)", "quadtree", {}),
    ]
    sph_cases = [(f"sph-grid, mueller, {side} across{', shifting 0.02' if shifting else ''}", side,
                  {"formulation": "mueller", "shifting": shifting}) for shifting in (0.0, 0.02) for side in (32, 64, 128)]
    sph_cases += [(f"sph-grid, defaults (wcsph), {side} across", side, {}) for side in (32, 64, 128)]
    sph_cases += [("sph-grid, defaults, 1 shift pass, 128 across", 128, {"shift_passes": 1})]  # config.md's shift_passes row
    for _, algorithm, solver in grid_cases:  # compile outside the timings
        run(algorithm, 16 * 16, GRID_CFL / 16, solver)
    for _, _, solver in sph_cases[-1:] + sph_cases[:1] + sph_cases[3:4]:
        run("sph-grid", 16 * 16, SPH_DT, {"substeps": "auto", **solver})
    rows = []
    for label, algorithm, solver in grid_cases:
        rows.append({"case": label, "algorithm": algorithm, "resolution": f"{SIDE}^2",
                     **run(algorithm, SIDE * SIDE, GRID_CFL / SIDE, solver)})
        print(rows[-1], flush=True)
    for label, side, solver in sph_cases:
        rows.append({"case": label, "algorithm": "sph-grid", "resolution": f"{side} across",
                     **run("sph-grid", side * side, SPH_DT, {"substeps": "auto", **solver})})
        print(rows[-1], flush=True)
    by = {row["case"]: row for row in rows}
    same = by["quadtree, 40 sweeps, Stam"]["error"] / by["uniform grid, 40 sweeps, Stam (the quadtree's solves)"]["error"]
    same_mc = by["quadtree, 40 sweeps, MacCormack"]["error"] / by["uniform grid, 40 sweeps, MacCormack"]["error"]
    best_tree = min(by["quadtree, 40 sweeps, Stam"]["error"], by["quadtree, 40 sweeps, MacCormack"]["error"])
    best_grid = by["uniform grid, best: MacCormack, 4 V-cycles"]["error"]
    tree_defaults, grid_defaults = by["quadtree, defaults (multigrid on its levels, MacCormack)"], by["uniform grid, defaults"]
    tree_error = tree_defaults["error"] / grid_defaults["error"]
    tree_frame = tree_defaults["median_ms"] / grid_defaults["median_ms"]
    sph_best = min((row for row in rows if row["algorithm"] == "sph-grid"), key=lambda row: row["error"])
    sph_128 = by["sph-grid, defaults (wcsph), 128 across"]["error"]
    mueller_128 = min(by["sph-grid, mueller, 128 across"]["error"], by["sph-grid, mueller, 128 across, shifting 0.02"]["error"])
    notes = [
        f"uniform grid's best at {SIDE}^2: {best_grid:.2%} (target <= 1%: {'met' if best_grid <= 0.01 else 'missed'})",
        f"quadtree / uniform at equal solves and advection: {same:.2f}x (Stam), {same_mc:.2f}x (MacCormack) "
        f"(target <= 1.5x: {'met' if max(same, same_mc) <= 1.5 else 'missed'}); the quadtree's best against the "
        f"uniform grid's best: {best_tree / best_grid:.1f}x (the tree at 40 sweeps)",
        f"quadtree / uniform grid, both at their defaults: error {tree_error:.2f}x (target <= 1.3x: "
        f"{'met' if tree_error <= 1.3 else 'missed'}), median frame {tree_frame:.2f}x (target <= 1.5x: "
        f"{'met' if tree_frame <= 1.5 else 'missed'})",
        f"SPH at 128 across, defaults: {sph_128:.2%} (target <= 5%: {'met' if sph_128 <= 0.05 else 'missed'}); "
        f"Mueller's best at 128: {mueller_128:.1%}; the best reached: {sph_best['error']:.2%} ({sph_best['case']})",
    ]
    columns = ["case", "resolution", "median_ms", "error", "decay_rate_error", "parcels"]
    text = "\n\n".join(["### Taylor-Green vortex, Re = 100, t = 1", markdown_table(rows, columns),
                        "\n".join(f"- {line}" for line in notes)])
    write_tables({"taylor_green": rows})
    (OUT / "taylor_green.md").write_text(text + "\n")
    print(text)
    return rows


if __name__ == "__main__":
    main()
