"""The Taylor-Green vortex: the periodic box, its exact solution, and the MacCormack advection."""
import math

import numpy as np
import pytest

from fluidsim.config import validate
from fluidsim.strict import ConfigError
from fluidsim.kernels.advection import advect_maccormack, advect_wrapped
from fluidsim.kernels.boundaries import PERIODIC, SCALAR, set_bnd
from fluidsim.metrics import taylor_green
from fluidsim.runner.frames import build_solver
from fluidsim.registry import SCENES, Requirements
from fluidsim.algorithms.eulerian.solver import EulerianSolver
from fluidsim.algorithms.eulerian.params import EulerianParams
from fluidsim.algorithms.quadtree.params import ESSAY_SOLVES, UNIFORM_AS_QUADTREE

from .helpers import vortex, vortex_error_at_t1


def test_a_translated_vortex_gives_the_translated_result():
    """No wall anywhere: shifting the start by k cells shifts every later state by k cells (the
    solves converged, so their sweep order does not show)."""
    side, shift = 32, (5, 11)
    params = EulerianParams(viscosity=0.01, dtype="float64", cycles=8)
    centres = (np.arange(side) + 0.5) / side
    X, Y = np.meshgrid(centres, centres)
    u, v = taylor_green(X, Y, 0.0, 0.0)
    rng = np.random.default_rng(3)
    u, v = u + 0.1 * rng.standard_normal(u.shape), v + 0.1 * rng.standard_normal(v.shape)  # no symmetry to hide behind
    runs = []
    for fields in ({"u": u, "v": v}, {"u": np.roll(u, shift, (0, 1)), "v": np.roll(v, shift, (0, 1))}):
        solver = EulerianSolver(fields, params, requires=Requirements(density=False, periodic=True))
        for _ in range(10):
            solver.step(0.01)
        runs.append(solver.export())
    for key in ("u", "v"):
        assert np.abs(np.roll(runs[0][key], shift, (0, 1)) - runs[1][key]).max() < 1e-8


def test_the_vortex_keeps_zero_momentum_and_no_divergence():
    solver, cfg = vortex(32)
    for _ in range(40):
        solver.step(cfg.dt)
    state = solver.export()
    assert abs(state["u"].sum()) < 1e-10 * state["u"].size and abs(state["v"].sum()) < 1e-10 * state["v"].size
    diagnostics = solver.diagnostics()  # divergence per cell, in units of the speed: measured 4e-4 (one V-cycle)
    assert diagnostics["max_divergence"] / 32 / diagnostics["max_speed"] < 1e-3


@pytest.mark.slow
def test_stams_error_falls_with_resolution_and_maccormacks_is_ten_times_smaller():
    """Measured (t = 1, Re = 100, CFL 0.25): Stam's back-trace 26.9%, 15.6%, 8.5% at 32^2, 64^2,
    128^2 (order 0.8-0.9, approaching first); MacCormack 3.5%, 1.8%, 0.9% (order 0.98: the splitting
    of the frame's stages is first order in dt, and dt follows h). Four V-cycles a solve, so the
    solves are converged (one cycle, the default, gives 1.3% at 128^2)."""
    linear = [vortex_error_at_t1(side, "linear", cycles=4)["tg_l2_velocity"] for side in (32, 64)]
    mac = [vortex_error_at_t1(side, "maccormack", cycles=4)["tg_l2_velocity"] for side in (32, 64, 128)]
    assert linear[1] < linear[0] and math.log2(linear[0] / linear[1]) > 0.7
    assert all(math.log2(a / b) > 0.9 for a, b in zip(mac, mac[1:]))
    assert mac[2] < 0.01  # issue 14's target for the uniform grid at 128^2
    assert mac[0] < 0.2 * linear[0] and mac[1] < 0.2 * linear[1]
    # the figures docs/measurements/accuracy.md states, within 1.2x (a 1.5x regression fails)
    for measured, figure in zip(linear + mac, (0.269, 0.156, 0.035, 0.018, 0.0089)):
        assert figure / 1.2 <= measured <= 1.2 * figure, (linear, mac)


@pytest.mark.parametrize("b", [SCALAR, PERIODIC])
@pytest.mark.parametrize("dt0", [0.3, 2.5, 40.0])
def test_maccormack_keeps_the_maximum_principle_for_any_step(b, dt0):
    side = 24
    rng = np.random.default_rng(int(dt0 * 10) + b)
    d0 = np.zeros((side + 2, side + 2))
    d0[1:-1, 1:-1] = rng.uniform(-1.0, 2.0, (side, side))
    set_bnd(np.int64(b), d0)
    u, v = (rng.uniform(-1, 1, d0.shape) for _ in range(2))
    d, back = np.zeros_like(d0), np.zeros_like(d0)
    advect_maccormack(np.int64(b), d, d0, u, v, dt0, back, True if b == PERIODIC else None)
    inner = d0[1:-1, 1:-1]
    assert d[1:-1, 1:-1].min() >= inner.min() and d[1:-1, 1:-1].max() <= inner.max()


def test_maccormack_translates_a_smooth_field_far_more_accurately_than_the_back_trace():
    side = 64
    centres = (np.arange(side) + 0.5) / side
    X, Y = np.meshgrid(centres, centres)
    d0 = np.zeros((side + 2, side + 2))
    d0[1:-1, 1:-1] = np.sin(2 * np.pi * X) * np.cos(4 * np.pi * Y)
    set_bnd(np.int64(PERIODIC), d0)
    u, v = np.full_like(d0, 0.37), np.full_like(d0, -0.21)
    steps, dt0 = 20, 0.6  # cells per step at unit speed
    errors = {}
    for name in ("linear", "maccormack"):
        d, scratch = d0.copy(), np.zeros_like(d0)
        for _ in range(steps):
            out = np.zeros_like(d)
            if name == "linear":
                advect_wrapped(np.int64(PERIODIC), out, d, u, v, dt0)
            else:
                advect_maccormack(np.int64(PERIODIC), out, d, u, v, dt0, scratch, True)
            d = out
        shift_x, shift_y = 0.37 * dt0 * steps / side, -0.21 * dt0 * steps / side
        exact = np.sin(2 * np.pi * (X - shift_x)) * np.cos(4 * np.pi * (Y - shift_y))
        errors[name] = np.abs(d[1:-1, 1:-1] - exact).max()
    assert errors["maccormack"] < 0.2 * errors["linear"]  # measured 0.9% against 5.7%


@pytest.mark.parametrize("adapt", [False, True])
def test_the_quadtree_in_the_periodic_box_is_the_uniform_solver_where_it_is_fully_refined(adapt):
    """Its border slots hold the leaves along the opposite edge and its back-traces wrap (cell
    map), so a tree of finest leaves is the uniform grid with the same solves, to rounding (FMA
    contraction fuses the two loop shapes differently). Adapting on activity, the vortex moves
    everywhere and the tree stays fully refined: issue 14's 1.5x of the uniform grid's error."""
    side = 32
    runs = {}
    for algorithm, solver in (("eulerian", UNIFORM_AS_QUADTREE), ("quadtree", {"adapt": adapt, **ESSAY_SOLVES})):
        cfg = validate({"name": "tg", "algorithm": algorithm, "scene": "taylor_green", "n": side * side,
                        "dt": 0.25 / side, "solver": {"viscosity": 0.01, "dtype": "float64", **solver}})
        state = build_solver(cfg, threads=1)
        for _ in range(40):
            state.step(cfg.dt)
        runs[algorithm] = state
    for key in ("u", "v"):
        a, b = runs["eulerian"].export()[key], runs["quadtree"].export()[key]
        assert np.abs(a - b).max() <= 1e-11 * np.abs(a).max()
    assert runs["quadtree"].parcels() == side * side


def test_a_coarse_tree_in_the_periodic_box_is_the_coarse_uniform_solver():
    """A tree held at max_level 4 over 32^2 cells has 16^2 leaves of 2 x 2: across the periodic
    edges too, it is Stam's solver at 16^2 up to its border slots' finest-cell distance."""
    from fluidsim.runner.frames import solver_class
    from fluidsim.algorithms.quadtree.params import QuadtreeParams

    centres = (np.arange(16) + 0.5) / 16
    X, Y = np.meshgrid(centres, centres)
    u, v = taylor_green(X, Y, 0.0, 0.0)
    coarse = {"u": u, "v": v}
    fine = {k: np.kron(a, np.ones((2, 2))) for k, a in coarse.items()}
    periodic = Requirements(density=False, periodic=True)
    grid = EulerianSolver(coarse, EulerianParams(dtype="float64", viscosity=0.01, **UNIFORM_AS_QUADTREE), requires=periodic)
    tree = solver_class("quadtree")(fine, QuadtreeParams(dtype="float64", viscosity=0.01, adapt=False, max_level=4,
                                                         **ESSAY_SOLVES),
                                    requires=periodic)
    assert tree.count == 16 * 16
    for _ in range(10):
        grid.step(0.01)
        tree.step(0.01)
    for key in ("u", "v"):
        mine = tree.export()[key].reshape(16, 2, 16, 2).mean(axis=(1, 3))
        # measured 0.9% and 1.0% of the peak: the finest-cell ghost distance at every edge, wrapped or not
        assert np.abs(mine - grid.export()[key]).max() < 0.02 * np.abs(grid.export()[key]).max(), key


# -- particles in the periodic box -------------------------------------------------------------
def _periodic_particles(n, h, seed, size=1.0):
    from fluidsim.algorithms.sph.params import SPHParams
    from fluidsim.algorithms.sph_brute.solver import BruteForceSPH
    from fluidsim.algorithms.sph_grid.solver import LinkedCellSPH

    rng = np.random.default_rng(seed)
    state = {"x": rng.uniform(0, size, n), "y": rng.uniform(0, size, n), "vx": rng.uniform(-1, 1, n),
             "vy": rng.uniform(-1, 1, n), "size": size, "h": h, "area": size * size / n, "gravity": (0.0, 0.0),
             "reference_speed": 1.0, "walls": False, "periodic": True}
    params = SPHParams(viscosity=0.01)
    return BruteForceSPH(dict(state), params), LinkedCellSPH(dict(state), params), state


@pytest.mark.parametrize("n,h", [(300, 0.08), (200, 0.3), (150, 0.45), (60, 0.6)])  # 12, 3, 2 and 1 cells a side
def test_both_searches_find_every_minimum_image_pair_in_the_periodic_box(n, h):
    brute, grid, state = _periodic_particles(n, h, seed=n)
    brute.find_neighbours(0.0)
    grid.find_neighbours(0.0)
    dx = state["x"][:, None] - state["x"][None, :]
    dy = state["y"][:, None] - state["y"][None, :]
    dx -= np.rint(dx)
    dy -= np.rint(dy)
    close = (dx * dx + dy * dy < h * h) & ~np.eye(n, dtype=bool)
    expected = [set(np.flatnonzero(row).tolist()) for row in close]
    assert brute.neighbour_sets() == expected and grid.neighbour_sets() == expected
    raw = state["x"][:, None] - state["x"][None, :], state["y"][:, None] - state["y"][None, :]
    across = close & ((np.abs(raw[0]) > 0.5) | (np.abs(raw[1]) > 0.5))
    assert across.any()  # pairs across the box's edges are among them


def test_periodic_particles_conserve_momentum_move_alike_and_stay_in_the_box():
    brute, grid, _ = _periodic_particles(400, 0.09, seed=7)
    momentum = [s.diagnostics()["momentum_x"] for s in (brute, grid)]
    for _ in range(30):
        brute.step(2e-4)
        grid.step(2e-4)
    for solver, start in zip((brute, grid), momentum):
        d = solver.diagnostics()
        assert d["momentum_x"] == pytest.approx(start, abs=1e-12) and d["outside"] == 0
        x = solver.export()["x"]
        assert x.min() >= 0.0 and x.max() < 1.0
    a, b = brute.export(), grid.export()
    for key in ("x", "y", "vx", "vy"):
        assert np.allclose(a[key], b[key], rtol=0, atol=1e-10)


def test_the_vortex_on_particles_starts_on_the_exact_field_and_stays_a_vortex():
    for algorithm in ("sph-brute", "sph-grid"):
        cfg = validate({"name": "tg", "algorithm": algorithm, "scene": "taylor_green", "n": 24 * 24, "dt": 0.01,
                        "solver": {"viscosity": 0.01, "substeps": "auto"}})
        solver = build_solver(cfg, threads=1)
        metric = SCENES["taylor_green"].metrics(algorithm)
        start = metric(solver.export(), 0.0, cfg.scene_params_model(), cfg.solver_params())
        assert start["tg_l2_velocity"] < 1e-14
        for _ in range(5):
            solver.step(cfg.dt)
        late = metric(solver.export(), 0.05, cfg.scene_params_model(), cfg.solver_params())
        # measured 0.97% after 5 frames (both searches)
        assert 0 < late["tg_l2_velocity"] < 0.014 and abs(solver.diagnostics()["momentum_x"]) < 1e-12
    with pytest.raises(ConfigError, match="n: 500 is not a square number; scene 'taylor_green' on particles"):
        validate({"name": "tg", "algorithm": "sph-grid", "scene": "taylor_green", "n": 500})


@pytest.mark.parametrize("algorithm", ["eulerian", "quadtree"])
def test_a_grid_frame_of_k_substeps_is_k_steps_of_dt_over_k(algorithm):
    runs = []
    for substeps, frames, dt in ((4, 3, 0.02), (1, 12, 0.005)):
        cfg = validate({"name": "tg", "algorithm": algorithm, "scene": "taylor_green", "n": 256, "dt": dt,
                        "solver": {"viscosity": 0.01, "dtype": "float64", "substeps": substeps}})
        solver = build_solver(cfg, threads=1)
        for _ in range(frames):
            solver.step(cfg.dt)
        runs.append(solver.export())
    for key in ("u", "v"):
        assert np.array_equal(runs[0][key], runs[1][key])


def test_maccormack_on_the_quadtree_is_the_uniform_grids_where_the_tree_is_fully_refined():
    """The same correction on leaves: a tree of finest leaves in the periodic box gives the uniform
    grid's MacCormack fields to rounding, and so its error against the exact vortex."""
    side = 32
    runs = {}
    for algorithm, solver in (("eulerian", {**UNIFORM_AS_QUADTREE, "advection": "maccormack"}),
                              ("quadtree", {**ESSAY_SOLVES, "adapt": False, "advection": "maccormack"})):
        cfg = validate({"name": "tg", "algorithm": algorithm, "scene": "taylor_green", "n": side * side,
                        "dt": 0.25 / side, "solver": {"viscosity": 0.01, "dtype": "float64", **solver}})
        state = build_solver(cfg, threads=1)
        for _ in range(40):
            state.step(cfg.dt)
        runs[algorithm] = state.export()
    for key in ("u", "v"):
        a, b = runs["eulerian"][key], runs["quadtree"][key]
        assert np.abs(a - b).max() <= 1e-11 * np.abs(a).max()


@pytest.mark.parametrize("dt", [0.05, 1.0, 100.0])
def test_maccormack_on_an_adapting_tree_keeps_the_maximum_principle(dt):
    cfg = validate({"name": "q", "algorithm": "quadtree", "scene": "random", "n": 32 * 32, "dt": dt, "seed": 4,
                    "solver": {"dtype": "float64", "advection": "maccormack", "criterion": "spread", "balance": False,
                               "linear_solver": "gauss-seidel", "warm_start": False,  # the essay's solves: a tree that adapts
                               "diffusion": 0.0, "viscosity": 0.0, "block": 1}})
    solver = build_solver(cfg, threads=1)
    start = solver.diagnostics()
    counts = set()
    for _ in range(6):
        solver.step(dt)
        counts.add(solver.parcels())
        d = solver.diagnostics()
        assert start["density_min"] - 1e-12 <= d["density_min"] and d["density_max"] <= start["density_max"] + 1e-12
    assert len(counts) > 1  # the tree adapted between the frames


def test_particle_shifting_moves_positions_only_alike_in_both_searches_and_cuts_the_vortexs_error():
    """Shifting (Xu et al. 2009) spreads the particles evenly: velocities and so momentum are
    untouched, both searches shift alike, and Mueller's vortex's error at 32 across falls (measured at
    t = 0.3: 54% plain, 13% with shifting 0.02)."""
    errors = {}
    for shifting in (0.0, 0.02):
        runs = []
        for algorithm in ("sph-brute", "sph-grid"):
            cfg = validate({"name": "tg", "algorithm": algorithm, "scene": "taylor_green", "n": 32 * 32, "dt": 0.01,
                            "solver": {"formulation": "mueller", "viscosity": 0.01, "substeps": "auto",
                                       "shifting": shifting}})
            solver = build_solver(cfg, threads=1)
            assert ("shift" in [name for name, _ in solver.stages()]) == (shifting > 0)
            for _ in range(30):
                solver.step(cfg.dt)
            d = solver.diagnostics()
            assert abs(d["momentum_x"]) < 1e-12 and abs(d["momentum_y"]) < 1e-12 and d["outside"] == 0
            runs.append(solver.export())
            metric = SCENES["taylor_green"].metrics(algorithm)
            errors[(shifting, algorithm)] = metric(runs[-1], 0.3, cfg.scene_params_model(),
                                                   cfg.solver_params())["tg_l2_velocity"]
        for key in ("x", "y", "vx", "vy"):
            assert np.allclose(runs[0][key], runs[1][key], rtol=0, atol=1e-9)
    assert errors[(0.02, "sph-grid")] < 0.6 * errors[(0.0, "sph-grid")]
    with pytest.raises(ConfigError, match="solver.shifting: particle shifting assumes particles all round"):
        validate({"name": "d", "algorithm": "sph-grid", "scene": "dam_break", "n": 800, "solver": {"shifting": 0.02}})
