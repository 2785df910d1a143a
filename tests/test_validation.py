"""Accuracy against published data: the lid-driven cavity's centrelines (Ghia et al. 1982)."""
import numpy as np
import pandas as pd
import pytest

from fluidsim.config import validate
from fluidsim.metrics import cavity_error
from fluidsim.runner.frames import build_solver

from .helpers import dam_break_frames, trial_frames


def cavity(side, **solver):
    cfg = validate({"name": "c", "algorithm": "eulerian", "scene": "cavity", "n": side * side, "dt": 0.05,
                    "solver": {"viscosity": 0.01, "dtype": "float64", "linear_solver": "gauss-seidel",
                               "ordering": "lexicographic", "advection": "linear", **solver}})
    # Gauss-Seidel and Stam's back-trace unless told: the figures below were measured with them
    return build_solver(cfg, threads=1)


@pytest.mark.parametrize("side", [32, 64])
def test_warm_started_pressure_is_never_worse_than_cold_at_equal_iterations(side):
    errors = {}
    for warm in (False, True):
        solver = cavity(side, iterations=10, warm_start=warm)
        for _ in range(300):
            solver.step(0.05)
        state = solver.export()
        errors[warm] = cavity_error(state["u"], state["v"], 100)["ghia_rms"]
    assert errors[True] <= errors[False]
    assert errors[True] < 0.6 * errors[False]  # measured 1.0% vs 5.2% at 32^2


def steady_error(side, iterations):
    solver = cavity(side, iterations=iterations, warm_start=True)
    for _ in range(300):  # t = 15: steady at Re = 100
        solver.step(0.05)
    state = solver.export()
    return cavity_error(state["u"], state["v"], 100)["ghia_rms"]


@pytest.mark.slow
def test_the_cavity_converges_towards_ghia_with_the_solves_and_the_grid():
    """Unconverged solves add error (5 sweeps); once converged (20 and 80 sweeps agree), what is
    left is the discretisation's, and it falls with the grid at about first order, as expected of
    semi-Lagrangian advection with bilinear interpolation (measured 1.04% at 32^2, 0.60% at 64^2)."""
    coarse, rough, fine, finer = steady_error(32, 80), steady_error(64, 5), steady_error(64, 20), steady_error(64, 80)
    assert rough > 2 * fine and fine == pytest.approx(finer, rel=0.02)
    order = np.log2(coarse / finer)
    assert 0.6 < order < 1.05 and finer < 0.0075


@pytest.mark.slow
def test_multigrid_and_warm_starts_bring_the_128_cavity_under_one_percent():
    """Issue 7's accuracy target, asserted here; its cost (measured 0.37-0.69x the essay's frame)
    lives in benchmarks/bench_cavity.py."""
    solver = cavity(128, linear_solver="multigrid", cycles=1, warm_start=True, ordering="red-black")
    for _ in range(400):
        solver.step(0.05)
    state = solver.export()
    assert cavity_error(state["u"], state["v"], 100)["ghia_rms"] < 0.01


EXTREMES = [{"dt": 1e3}, {"dt": 1e-6}, {"solver": {"viscosity": 1e6, "diffusion": 1e6}},
            {"solver": {"viscosity": 0.0, "diffusion": 0.0}},
            {"scene_params": {"density": [0.0, 1e30], "velocity": [-1e6, 1e6]}},
            {"scene_params": {"density": [0.0, 1e30], "velocity": [-1e6, 1e6]}, "solver": {"dtype": "float64"}},
            {"n": 4}]


@pytest.mark.parametrize("algorithm", ["eulerian", "quadtree"])
@pytest.mark.parametrize("case", range(len(EXTREMES)))
def test_the_grid_solvers_stay_finite_and_bounded_at_the_extremes(algorithm, case):
    """Stam's method is unconditionally stable: diffusion and advection are convex combinations,
    so no value leaves the initial range, whatever dt, viscosity or magnitude."""
    extreme = EXTREMES[case]
    data = {"name": "x", "algorithm": algorithm, "scene": "random", "n": 256, "dt": 0.1,
            "solver": {"dtype": "float32"}, **{k: v for k, v in extreme.items() if k != "solver"}}
    data["solver"] = {**data["solver"], **extreme.get("solver", {})}
    cfg = validate(data)
    solver = build_solver(cfg, threads=1)
    low, high = cfg.scene_params_model().density
    for _ in range(3):
        solver.step(cfg.dt)
        assert solver.is_finite()
        state = solver.export()
        assert state["density"].min() >= low - 1e-6 * max(1.0, high) and state["density"].max() <= high * (1 + 1e-6)
    speed = max(abs(v) for v in cfg.scene_params_model().velocity)
    assert np.abs(state["u"]).max() <= 2 * speed and np.abs(state["v"]).max() <= 2 * speed


def test_the_stability_map_says_stable_beyond_the_bound_or_the_failure():
    from fluidsim.report.tables import stability_table

    runs = pd.DataFrame([
        {"source": ".", "run": "a", "trial": 1, "algorithm": "sph-grid", "n": 10, "dt": 1e-3, "status": "ok"},
        {"source": ".", "run": "b", "trial": 1, "algorithm": "sph-grid", "n": 10, "dt": 1e-3, "status": "ok"},
        {"source": ".", "run": "c", "trial": 1, "algorithm": "eulerian", "n": 16, "dt": 0.1,
         "status": "unstable at frame 2: the state became non-finite (NaN or inf)"}])
    frames = pd.DataFrame([
        {"source": ".", "run": "a", "frame": 1, "dt_limit": 2e-3, "substeps": 1.0},
        {"source": ".", "run": "a", "frame": 2, "dt_limit": 2e-3, "substeps": 1.0},
        {"source": ".", "run": "b", "frame": 1, "dt_limit": 2e-3, "substeps": 1.0},
        {"source": ".", "run": "b", "frame": 2, "dt_limit": 4e-4, "substeps": 2.0},  # 5e-4 > 4e-4
        {"source": ".", "run": "c", "frame": 1, "dt_limit": np.nan, "substeps": np.nan}])
    table = stability_table(frames, runs).set_index("run")["outcome"]
    assert table["a"] == "stable" and table["b"] == "finite, but the step exceeded its bound in 1 of 2 frames"
    assert table["c"].startswith("unstable at frame 2")


def _dam_break_rms(**solver) -> float:
    """The surge front's RMS relative error against Martin & Moyce's raw front for T <= 3, 40
    particles across the column (n = 3200, a column twice as tall as wide, as theirs), Mueller's
    SPH (named: the dam break's default is WCSPH since issue 28)."""
    errors = []
    for values, _ in dam_break_frames(3200, 0.002, formulation="mueller", **solver):
        if values["surge_T"] > 3.0:
            break
        if np.isfinite(values["martin_moyce_raw_error"]):
            errors.append(values["martin_moyce_raw_error"])
    assert len(errors) > 50
    return float(np.sqrt(np.mean(np.square(errors))))


@pytest.mark.slow
def test_the_dam_break_front_rms_at_the_default_viscosity_and_at_0_01():
    """Issue 7's target, 5% RMS for T <= 3 at 40 particles across against the raw data, on
    Mueller's SPH: its 'auto' artificial viscosity (0.033 m^2/s here) slows the surge to 8.3% RMS; a laminar
    viscosity of 0.01 m^2/s gives 4.6% (measured on an AMD EPYC; this docstring once said 7.1%
    and 3.6%, figures no test held). Both held within 1.2x. (The
    largest pointwise errors at the defaults are tests/test_figures.py's.)"""
    default, laminar = _dam_break_rms(), _dam_break_rms(viscosity=0.01)
    assert 0.083 / 1.2 <= default <= 0.083 * 1.2 and 0.046 / 1.2 <= laminar <= 0.046 * 1.2, (default, laminar)
    assert laminar < 0.05


@pytest.mark.parametrize("algorithm", ["eulerian", "quadtree"])
# -- diagnostics: mass book-keeping, core divergence, energy -------------------------------------
def test_mass_drift_books_the_sources_and_sees_what_advection_loses(algorithm):
    """A still plume (no lift, nothing diffuses) holds exactly the mass its source declared:
    drift 0 to float64 rounding. With the lift on, the semi-Lagrangian advection of the sharp
    source loses mass (Stam's method is not conservative), and the drift says how much."""
    base = {"algorithm": algorithm, "scene": "plume", "n": 32 * 32, "dt": 0.05, "frames": 6,
            "solver": {"dtype": "float64", "viscosity": 0.0, "diffusion": 0.0}}
    still = trial_frames({**base, "scene_params": {"lift": 0.0}})
    assert max(abs(f["mass_drift"]) for f in still) < 1e-12
    moving = trial_frames(base)
    assert abs(moving[-1]["mass_drift"]) > 1e-3
    assert "mass_drift" not in trial_frames({"algorithm": algorithm, "scene": "cavity", "n": 256, "dt": 0.05,
                                        "frames": 2, "solver": {"adapt": False} if algorithm == "quadtree" else {}
                                        })[-1]  # no density, nothing to book


@pytest.mark.parametrize("algorithm", ["eulerian", "quadtree"])
def test_the_core_divergence_leaves_out_the_walls_and_is_what_projection_fixes(algorithm):
    """In the cavity the divergence after projection is largest at the lid's corners, so the core
    (an eighth of the side away from every wall) has less; both fall as the solves converge."""
    def last(iterations):
        return trial_frames({"algorithm": algorithm, "scene": "cavity", "n": 32 * 32, "dt": 0.05, "frames": 5,
                        "solver": {"dtype": "float64", "viscosity": 0.01, "iterations": iterations,
                                   **({"adapt": False, "linear_solver": "gauss-seidel"} if algorithm == "quadtree"
                                      else {"linear_solver": "gauss-seidel"})}})[-1]

    rough, converged = last(5), last(200)
    assert rough["core_divergence"] < rough["max_divergence"]
    assert converged["core_divergence"] < 0.1 * rough["core_divergence"]
    assert converged["max_divergence"] < rough["max_divergence"]


def test_sph_energy_is_dissipated_within_the_bound_and_grows_beyond_it():
    """Total energy (kinetic + potential in gravity) of a collapsing column only falls when every
    step keeps the explicit bound (viscosity and the walls dissipate it); one step a frame far
    beyond the bound pumps energy in, and the diagnostic shows it."""
    base = {"algorithm": "sph-grid", "scene": "dam_break", "n": 400, "dt": 0.002, "frames": 20}
    within = trial_frames({**base, "solver": {"substeps": "auto"}})
    energy = [f["total_energy"] for f in within]
    assert energy[-1] < energy[0] and max(energy) <= energy[0] * 1.001
    assert within[-1]["potential_energy"] < within[0]["potential_energy"]  # the column falls
    beyond = trial_frames({**base, "frames": 5, "solver": {"substeps": 1}})
    assert beyond[-1]["total_energy"] > 10 * beyond[0]["total_energy"]
