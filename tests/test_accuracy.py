"""Accuracy against published data: the lid-driven cavity's centrelines (Ghia et al. 1982)."""
import numpy as np
import pandas as pd
import pytest

from fluidsim.config import validate
from fluidsim.metrics import cavity_error, cavity_profiles, cavity_reference, ghia, ghia_reynolds, ghia_table_for
from fluidsim.runner.frames import build_solver


def cavity(side, **solver):
    cfg = validate({"name": "c", "algorithm": "eulerian", "scene": "cavity", "n": side * side, "dt": 0.05,
                    "solver": {"viscosity": 0.01, "dtype": "float64", "linear_solver": "gauss-seidel",
                               "ordering": "lexicographic", **solver}})  # Gauss-Seidel unless told
    return build_solver(cfg, threads=1)


def test_the_ghia_table_is_shipped_whole():
    ref = ghia(100)
    assert ref["u"][0].size == ref["v"][0].size == 17
    assert ref["u"][1][-1] == 1.0 and ref["u"][1].min() == pytest.approx(-0.21090)  # the lid, the vortex's return
    assert ref["v"][1].max() == pytest.approx(0.17527) and ref["v"][1].min() == pytest.approx(-0.24533)


def test_every_reynolds_number_of_ghia_is_shipped_with_its_doubtful_values_marked():
    assert ghia_reynolds() == (100, 400, 1000, 3200, 5000, 7500, 10000)
    doubtful = []
    for re in ghia_reynolds():
        table = ghia(re)
        for axis, (positions, values, bad) in table.items():
            assert positions.size == 17 and positions[0] == 0.0 and positions[-1] == 1.0
            assert values[0] == 0.0 and values[-1] == (1.0 if axis == "u" else 0.0)  # the walls and the lid
            doubtful += [(re, axis, float(p)) for p in positions[bad]]
    assert doubtful == [(400, "v", 0.9063), (10000, "u", 0.5)]
    # spot values of Tables I and II (the primary vortex's return flow moves down as Re grows)
    assert ghia(400)["u"][1].min() == pytest.approx(-0.32726) and ghia(1000)["u"][1].min() == pytest.approx(-0.38289)
    assert ghia(10000)["v"][1].min() == pytest.approx(-0.54302)
    with pytest.raises(ValueError, match="Re = 100, 400"):
        ghia(250)


def test_a_run_is_matched_only_with_the_table_of_its_own_reynolds_number():
    assert ghia_table_for(100.0) == 100 and ghia_table_for(1 / 0.0025) == 400 and ghia_table_for(1 / 0.001) == 1000
    assert ghia_table_for(396.0) == 400 and ghia_table_for(395.0) is None  # within 1%, and not beyond
    assert ghia_table_for(250.0) is None and ghia_table_for(20000.0) is None
    re, note = cavity_reference(0.004)
    assert re is None and note.startswith("none: Re = 250") and "no ghia_rms" in note
    assert cavity_reference(0.0)[0] is None and cavity_reference(0.01) == (100, "Ghia et al. (1982), Re = 100")


def test_the_doubtful_values_are_left_out_of_the_error():
    side = 64
    ref = ghia(400)
    centres = (np.arange(side) + 0.5) / side
    u = np.tile(np.interp(centres, *ref["u"][:2])[:, None], (1, side))
    v = np.tile(np.interp(centres, *ref["v"][:2])[None, :], (side, 1))
    base = cavity_error(u, v, 400)
    x_bad = ref["v"][0][ref["v"][2]][0]
    bump = np.where(np.abs(centres - x_bad) < 0.01, 0.5, 0.0)  # moves v only next to x = 0.9063
    assert cavity_error(u, v + bump[None, :], 400)["ghia_rms_v"] == pytest.approx(base["ghia_rms_v"], abs=1e-12)
    assert cavity_error(u, v + 0.01, 400)["ghia_rms_v"] > base["ghia_rms_v"] + 5e-3  # every other point counts


def test_the_metric_is_zero_on_ghia_itself_and_reads_the_centrelines():
    side = 64
    ref = ghia(100)
    centres = (np.arange(side) + 0.5) / side
    u = np.tile(np.interp(centres, *ref["u"][:2])[:, None], (1, side))  # Ghia's u on every column
    v = np.tile(np.interp(centres, *ref["v"][:2])[None, :], (side, 1))  # Ghia's v on every row
    errors = cavity_error(u, v, 100)
    assert errors["ghia_rms"] < 2e-3  # only the linear resampling between cell centres differs
    shifted = cavity_error(u + 0.01, v, 100)
    assert shifted["ghia_rms_u"] == pytest.approx(errors["ghia_rms_u"] + 0.01, abs=2e-3)
    assert cavity_profiles(u, v, 100)["u"][-1] == 1.0  # the lid's wall value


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


def test_the_cavity_converges_towards_ghia_with_the_solves_and_the_grid():
    """Unconverged solves add error (5 sweeps); once converged (20 and 80 sweeps agree), what is
    left is the discretisation's, and it falls with the grid at about first order, as expected of
    semi-Lagrangian advection with bilinear interpolation (measured 1.04% at 32^2, 0.60% at 64^2)."""
    coarse, rough, fine, finer = steady_error(32, 80), steady_error(64, 5), steady_error(64, 20), steady_error(64, 80)
    assert rough > 2 * fine and fine == pytest.approx(finer, rel=0.02)
    order = np.log2(coarse / finer)
    assert 0.5 < order < 2.0 and finer < 0.01


def poisson(side, dtype="float64", **solver):
    cfg = validate({"name": "m", "algorithm": "eulerian", "n": side * side, "threads": 1,
                    "solver": {"dtype": dtype, "linear_solver": "multigrid", **solver}})
    return build_solver(cfg, threads=1)


@pytest.mark.parametrize("side,k,a", [(64, 0.0, 1.0), (64, 1.0, 8.0), (96, 0.0, 1.0), (48, 1.0, 0.5)])
def test_a_multigrid_cycle_cuts_the_residual_by_a_steady_factor(side, k, a):
    """Pressure (k = 0) and diffusion (k = 1) systems, powers of two and not (96 = 3 x 2^5)."""
    from fluidsim.kernels.multigrid import residual_norm

    solver = poisson(side)
    rng = np.random.default_rng(side)
    rhs = np.zeros((side + 2, side + 2))
    rhs[1:-1, 1:-1] = rng.standard_normal((side, side))
    rhs[1:-1, 1:-1] -= rhs[1:-1, 1:-1].mean()  # the pure-Neumann pressure needs a mean-free source
    x = np.zeros_like(rhs)
    norms = [residual_norm(x, rhs, a, k + 4 * a)]
    for _ in range(6):
        solver._vcycle(np.int64(0), x, rhs, a, k, 0)
        norms.append(residual_norm(x, rhs, a, k + 4 * a))
    factors = np.array(norms[1:]) / np.array(norms[:-1])
    assert factors.max() < 0.35 and np.ptp(factors) < 0.3  # measured 0.04-0.3: steady, about tenfold
    assert norms[-1] < 1e-4 * norms[0]


def test_multigrid_solves_what_gauss_seidel_converges_to():
    side = 32
    rng = np.random.default_rng(1)
    rhs = np.zeros((side + 2, side + 2))
    rhs[1:-1, 1:-1] = rng.standard_normal((side, side))
    from fluidsim.kernels.grid import gauss_seidel

    a = 3.0
    reference = np.zeros_like(rhs)
    gauss_seidel(np.int64(1), reference, rhs, a, 1.0 / (1.0 + 4.0 * a), 3000)
    x = np.zeros_like(rhs)
    poisson(side, cycles=12)._multigrid(np.int64(1), x, rhs, a, 1.0 / (1.0 + 4.0 * a), 0)
    assert np.abs(x - reference).max() < 1e-10 * np.abs(reference).max()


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


def test_martin_moyce_is_shipped_and_spray_is_not_the_front():
    from fluidsim.metrics import martin_moyce, surge_front

    T, Z = martin_moyce()
    assert T.size == Z.size == 15 and np.all(np.diff(T) > 0) and Z[0] == pytest.approx(1.217)
    assert surge_front(np.array([0.0, 0.1, 0.2, 0.3, 0.9]), h=0.15) == 0.3  # 0.9 is a lone droplet
    assert surge_front(np.array([0.0, 0.1, 0.2, 0.3]), h=0.15) == 0.3


def test_the_dam_break_front_follows_martin_and_moyce_within_five_percent():
    """Issue 7's target: within 5% RMS for T <= 3 at 40 particles across the column (n = 3200,
    a column twice as tall as wide, as theirs). The 'auto' artificial viscosity (0.033 m^2/s
    here) slows the surge to 7.1% RMS; 0.01 m^2/s gives 3.6%."""
    from fluidsim.metrics import martin_moyce

    cfg = validate({"name": "db", "algorithm": "sph-grid", "scene": "dam_break", "n": 3200, "dt": 0.002,
                    "solver": {"substeps": "auto", "viscosity": 0.01}})
    solver = build_solver(cfg, threads=1)
    from fluidsim.scenes import SCENES

    metric = SCENES["dam_break"].metrics("sph-grid")
    params = cfg.scene_params_model()
    errors, frame = [], 0
    data_t, _ = martin_moyce()
    while True:
        solver.step(cfg.dt)
        frame += 1
        values = metric(solver.export(), frame * cfg.dt, params, cfg.solver_params())
        if values["surge_T"] > 3.0:
            break
        if np.isfinite(values["martin_moyce_error"]):
            errors.append(values["martin_moyce_error"])
    rms = float(np.sqrt(np.mean(np.square(errors))))
    assert len(errors) > 50 and rms < 0.05, rms


# -- diagnostics: mass book-keeping, core divergence, energy, errors against a reference -----------

def _frames(config: dict):
    from fluidsim.runner.frames import run_trial

    result, _ = run_trial(validate({"name": "m", "jit": "cached", **config}), 1, 1)
    assert result.status == "ok", result.status
    return result.frames


@pytest.mark.parametrize("algorithm", ["eulerian", "quadtree"])
def test_mass_drift_books_the_sources_and_sees_what_advection_loses(algorithm):
    """A still plume (no lift, nothing diffuses) holds exactly the mass its source declared:
    drift 0 to float64 rounding. With the lift on, the semi-Lagrangian advection of the sharp
    source loses mass (Stam's method is not conservative), and the drift says how much."""
    base = {"algorithm": algorithm, "scene": "plume", "n": 32 * 32, "dt": 0.05, "frames": 6,
            "solver": {"dtype": "float64", "viscosity": 0.0, "diffusion": 0.0}}
    still = _frames({**base, "scene_params": {"lift": 0.0}})
    assert max(abs(f["mass_drift"]) for f in still) < 1e-12
    moving = _frames(base)
    assert abs(moving[-1]["mass_drift"]) > 1e-3
    assert "mass_drift" not in _frames({"algorithm": algorithm, "scene": "cavity", "n": 256, "dt": 0.05,
                                        "frames": 2, "solver": {"adapt": False} if algorithm == "quadtree" else {}
                                        })[-1]  # no density, nothing to book


@pytest.mark.parametrize("algorithm", ["eulerian", "quadtree"])
def test_the_core_divergence_leaves_out_the_walls_and_is_what_projection_fixes(algorithm):
    """In the cavity the divergence after projection is largest at the lid's corners, so the core
    (an eighth of the side away from every wall) has less; both fall as the solves converge."""
    def last(iterations):
        return _frames({"algorithm": algorithm, "scene": "cavity", "n": 32 * 32, "dt": 0.05, "frames": 5,
                        "solver": {"dtype": "float64", "viscosity": 0.01, "iterations": iterations,
                                   **({"adapt": False} if algorithm == "quadtree" else {"linear_solver": "gauss-seidel"})}})[-1]

    rough, converged = last(5), last(200)
    assert rough["core_divergence"] < rough["max_divergence"]
    assert converged["core_divergence"] < 0.1 * rough["core_divergence"]
    assert converged["max_divergence"] < rough["max_divergence"]


def test_sph_energy_is_dissipated_within_the_bound_and_grows_beyond_it():
    """Total energy (kinetic + potential in gravity) of a collapsing column only falls when every
    step keeps the explicit bound (viscosity and the walls dissipate it); one step a frame far
    beyond the bound pumps energy in, and the diagnostic shows it."""
    base = {"algorithm": "sph-grid", "scene": "dam_break", "n": 400, "dt": 0.002, "frames": 20}
    within = _frames({**base, "solver": {"substeps": "auto"}})
    energy = [f["total_energy"] for f in within]
    assert energy[-1] < energy[0] and max(energy) <= energy[0] * 1.001
    assert within[-1]["potential_energy"] < within[0]["potential_energy"]  # the column falls
    beyond = _frames({**base, "frames": 5, "solver": {"substeps": 1}})
    assert beyond[-1]["total_energy"] > 10 * beyond[0]["total_energy"]


def test_particle_states_compare_by_fluid_share_and_by_particle():
    from fluidsim.metrics import particle_reference_error

    rng = np.random.default_rng(1)
    ref = {"x": rng.uniform(0, 2, 4000), "y": rng.uniform(0, 1, 4000)}
    same = particle_reference_error(ref, ref, size=2.0)
    assert same == {"reference_l2_density": 0.0, "reference_rms_position": 0.0}
    shifted = particle_reference_error({"x": ref["x"] + 0.02, "y": ref["y"]}, ref, size=2.0)
    assert shifted["reference_rms_position"] == pytest.approx(0.01)
    other = particle_reference_error({"x": rng.uniform(0, 2, 1000), "y": rng.uniform(0, 1, 1000)}, ref, size=2.0)
    assert "reference_rms_position" not in other  # other particles: only the shares compare
    moved = particle_reference_error({"x": rng.uniform(0, 2, 1000), "y": rng.uniform(1, 2, 1000)}, ref, size=2.0)
    assert other["reference_l2_density"] < 0.5 < moved["reference_l2_density"]  # the fluid went elsewhere


def test_the_dam_break_trial_error_reads_only_its_window_and_only_a_finite_history():
    from fluidsim.metrics import SURGE_WINDOW, trial_summary

    rows = [{"surge_T": 1.0, "martin_moyce_error": 0.03}, {"surge_T": 2.0, "martin_moyce_error": -0.04},
            {"surge_T": SURGE_WINDOW + 1, "martin_moyce_error": 0.9}, {"surge_T": 0.1, "martin_moyce_error": np.nan}]
    assert trial_summary(rows)["martin_moyce_rms"] == pytest.approx(np.sqrt((0.03 ** 2 + 0.04 ** 2) / 2))
    assert trial_summary([{"mass": 1.0}]) == {}


def test_each_algorithm_trades_against_its_own_error():
    """A report over a cavity sweep and a dam-break sweep: the grid's points by ghia_rms, the
    particles' by martin_moyce_rms, each with its own Pareto frontier."""
    from fluidsim.report.tables import trade_table

    frames = pd.DataFrame([
        {"source": "a", "run": r, "trial": 1, "frame": f, "algorithm": "eulerian", "n": 256, "ms": ms,
         "warmup": f == 1, "jit_ns": 0, "compile_ns": 0, "ghia_rms": err, "knob": k}
        for r, k, ms, err in (("g1", 1, 1.0, 0.1), ("g2", 2, 2.0, 0.01)) for f in (1, 2, 3)] + [
        {"source": "b", "run": r, "trial": 1, "frame": f, "algorithm": "sph-grid", "n": n, "ms": ms,
         "warmup": f == 1, "jit_ns": 0, "compile_ns": 0, "knob": k}
        for r, n, k, ms in (("s1", 800, 1, 4.0), ("s2", 3200, 1, 30.0), ("s3", 3200, 2, 40.0)) for f in (1, 2, 3)])
    runs = pd.DataFrame([{"source": "b", "run": r, "trial": 1, "martin_moyce_rms": e}
                         for r, e in (("s1", 0.2), ("s2", 0.04), ("s3", 0.05))]
                        + [{"source": "a", "run": r, "trial": 1} for r in ("g1", "g2")])
    table = trade_table(frames, ["algorithm", "n", "knob"], runs).set_index(["algorithm", "steady_median_ms"])
    assert table.loc[("eulerian", 2.0), "metric"] == "ghia_rms" and table.loc[("eulerian", 2.0), "error"] == 0.01
    assert table.loc[("sph-grid", 30.0), "metric"] == "martin_moyce_rms"
    assert table["pareto"].tolist() == [True, True, True, True, False]


def test_a_reference_of_the_other_kind_is_refused():
    from fluidsim.config import ConfigError
    from fluidsim.runner.sweep import check_reference

    grid = validate({"name": "g", "algorithm": "eulerian", "scene": "cavity", "n": 256})
    particles = validate({"name": "p", "algorithm": "sph-grid", "scene": "dam_break", "n": 400})
    check_reference(particles, [validate({"name": "q", "algorithm": "sph-brute", "scene": "dam_break", "n": 100})])
    with pytest.raises(ConfigError, match="reference: p is a particle run"):
        check_reference(grid, [particles])


# -- subnormal floats ------------------------------------------------------------------------------

needs_x86 = pytest.mark.skipif(not __import__("fluidsim.kernels.fpmode", fromlist=["SUPPORTED"]).SUPPORTED,
                               reason="the flush is x86's MXCSR")


@needs_x86
def test_the_flush_zeroes_subnormals_in_every_thread_and_is_undone():
    import numba

    from fluidsim.kernels import fpmode
    from fluidsim.kernels.grid import add_source

    tiny = np.finfo(np.float32).tiny
    x = np.full((6, 6), tiny, np.float32)
    threads = min(2, numba.config.NUMBA_NUM_THREADS)
    numba.set_num_threads(threads)  # the flush is set in the threads numba uses now, as the runner does
    before = fpmode.set_flush(True)
    try:
        assert fpmode.flushing()
        y = x.copy()
        add_source(y, x, np.float32(-0.5))  # tiny - tiny/2 is subnormal: flushed to zero
        assert not y.any() and float(np.float32(tiny) * np.float32(0.5)) == 0.0  # numpy too
        seen = np.zeros(threads, np.uint32)
        fpmode._mxcsr_update_threads(np.uint32(0), np.uint32(0xFFFFFFFF), seen)  # read every thread's register
        assert all(int(v) & fpmode.FLUSH == fpmode.FLUSH for v in seen)
        smallest = np.array([1, 0x3F800000], np.uint32).view(np.float32)  # 1.4e-45 and 1.0, made from their bits
        assert fpmode.subnormal_share([smallest]) == 0.5  # counted by bits, DAZ or not
    finally:
        fpmode.set_flush(before)
        numba.set_num_threads(1)
    assert not fpmode.flushing()
    y = x.copy()
    add_source(y, x, np.float32(-0.5))
    assert (y == np.float32(tiny) * np.float32(0.5)).all() and y.all()  # gradual underflow again


@needs_x86
def test_a_trial_that_flushes_has_no_subnormals_and_leaves_the_process_as_it_was():
    from fluidsim.kernels.fpmode import flushing
    from fluidsim.report.tables import subnormal_table

    base = {"algorithm": "eulerian", "scene": "plume", "n": 128 * 128, "dt": 0.05, "frames": 40,
            "solver": {"dtype": "float32"}}
    gradual = _frames(base)
    assert max(f["subnormal_share"] for f in gradual) > 1e-3  # the far field decays through them
    flushed = _frames({**base, "flush_subnormals": True})
    assert max(f["subnormal_share"] for f in flushed) == 0.0 and not flushing()
    mass = [abs(a["mass"] - b["mass"]) / a["mass"] for a, b in zip(gradual, flushed)]
    assert max(mass) < 1e-6  # what is flushed is below 1.2e-38 a cell
    frames = pd.DataFrame([{**f, "source": "s", "run": r} for r, rows in (("g", gradual), ("f", flushed)) for f in rows])
    runs = pd.DataFrame([{"source": "s", "run": "g", "flush_subnormals": False, "steady_median_ms": 1.0},
                         {"source": "s", "run": "f", "flush_subnormals": True, "steady_median_ms": 1.0}])
    table = subnormal_table(frames, runs)
    assert table["run"].tolist() == ["g"] and not table["flush_subnormals"].iloc[0]


def test_the_flush_needs_the_jit():
    from fluidsim.config import ConfigError

    with pytest.raises(ConfigError, match="flush_subnormals: .*jit"):
        validate({"name": "x", "algorithm": "eulerian", "scene": "plume", "n": 256, "jit": "off",
                  "flush_subnormals": True})
