"""The Taylor-Green vortex: the periodic box, its exact solution, and the MacCormack advection."""
import math

import numpy as np
import pytest

from fluidsim.config import ConfigError, validate
from fluidsim.kernels.advection import advect, advect_maccormack
from fluidsim.kernels.grid import PERIODIC, SCALAR, set_bnd
from fluidsim.metrics import taylor_green, taylor_green_error
from fluidsim.runner.frames import build_solver
from fluidsim.scenes import SCENES, Requirements
from fluidsim.solvers.eulerian import EulerianSolver
from fluidsim.solvers.params import EulerianParams


def vortex(side, advection="maccormack", **solver):
    dt = 0.25 / side  # CFL 0.25 at the peak speed
    cfg = validate({"name": "tg", "algorithm": "eulerian", "scene": "taylor_green", "n": side * side, "dt": dt,
                    "solver": {"viscosity": 0.01, "dtype": "float64", "advection": advection, **solver}})
    return build_solver(cfg, threads=1), cfg


def error_at_t1(side, advection, **solver):
    solver_, cfg = vortex(side, advection, **solver)
    frames = round(1.0 / cfg.dt)
    for _ in range(frames):
        solver_.step(cfg.dt)
    metric = SCENES["taylor_green"].metrics("eulerian")
    return metric(solver_.export(), frames * cfg.dt, cfg.scene_params_model(), cfg.solver_params())


def test_the_periodic_boundary_wraps_every_ghost_to_the_opposite_side():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((10, 10))
    set_bnd(np.int64(PERIODIC), x)
    inner = x[1:-1, 1:-1]
    assert np.array_equal(x[0, 1:-1], inner[-1]) and np.array_equal(x[-1, 1:-1], inner[0])
    assert np.array_equal(x[1:-1, 0], inner[:, -1]) and np.array_equal(x[1:-1, -1], inner[:, 0])
    assert (x[0, 0], x[0, -1], x[-1, 0], x[-1, -1]) == (inner[-1, -1], inner[-1, 0], inner[0, -1], inner[0, 0])


def test_the_metric_is_zero_on_the_exact_vortex_and_reads_its_decay():
    side = 32
    centres = (np.arange(side) + 0.5) / side
    X, Y = np.meshgrid(centres, centres)
    u, v = taylor_green(X, Y, 0.7, 0.01)
    errors = taylor_green_error(u, v, X, Y, 0.7, 0.01)
    assert errors["tg_l2_velocity"] < 1e-14 and abs(errors["tg_decay_rate_error"]) < 1e-12
    late = taylor_green_error(*taylor_green(X, Y, 0.8, 0.01), X, Y, 0.7, 0.01)  # decayed 0.1 too far
    assert late["tg_l2_velocity"] == pytest.approx(1 - math.exp(-8 * math.pi ** 2 * 0.01 * 0.1), rel=1e-9)
    assert late["tg_decay_rate_error"] == pytest.approx(0.1 / 0.7, rel=1e-9)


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


def test_stams_error_falls_with_resolution_and_maccormacks_is_ten_times_smaller():
    """Measured (t = 1, Re = 100, CFL 0.25): Stam's back-trace 26.9%, 15.6%, 8.5% at 32^2, 64^2,
    128^2 (order 0.8-0.9, approaching first); MacCormack 3.5%, 1.8%, 0.9% (order 0.98: the splitting
    of the frame's stages is first order in dt, and dt follows h). Four V-cycles a solve, so the
    solves are converged (one cycle, the default, gives 1.3% at 128^2)."""
    linear = [error_at_t1(side, "linear", cycles=4)["tg_l2_velocity"] for side in (32, 64)]
    mac = [error_at_t1(side, "maccormack", cycles=4)["tg_l2_velocity"] for side in (32, 64, 128)]
    assert linear[1] < linear[0] and math.log2(linear[0] / linear[1]) > 0.7
    assert all(math.log2(a / b) > 0.9 for a, b in zip(mac, mac[1:]))
    assert mac[2] < 0.01  # issue 14's target for the uniform grid at 128^2
    assert mac[0] < 0.2 * linear[0] and mac[1] < 0.2 * linear[1]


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
    advect_maccormack(np.int64(b), d, d0, u, v, dt0, back)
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
                advect(np.int64(PERIODIC), out, d, u, v, dt0)
            else:
                advect_maccormack(np.int64(PERIODIC), out, d, u, v, dt0, scratch)
            d = out
        shift_x, shift_y = 0.37 * dt0 * steps / side, -0.21 * dt0 * steps / side
        exact = np.sin(2 * np.pi * (X - shift_x)) * np.cos(4 * np.pi * (Y - shift_y))
        errors[name] = np.abs(d[1:-1, 1:-1] - exact).max()
    assert errors["maccormack"] < 0.2 * errors["linear"]  # measured 0.9% against 5.7%


def test_the_vortex_is_refused_where_the_periodic_box_is_not_modelled():
    with pytest.raises(ConfigError, match="it needs periodic, which quadtree does not model"):
        validate({"name": "tg", "algorithm": "quadtree", "scene": "taylor_green", "n": 1024})
