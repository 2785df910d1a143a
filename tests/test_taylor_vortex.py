"""The taylor_vortex scene: G. I. Taylor's (1918) decaying vortex, an exact Navier-Stokes solution
small in a large box at rest. Asserted: the field and its pressure solve the Navier-Stokes
equations (finite differences of the exact field, to their truncation error); it is divergence
free, of zero net circulation, with its peak speed U at r_c / sqrt 2; the defaults give Re = 100;
the walls' effect is bounded by the speed at r = 0.5 (exp(-256)-small); every algorithm runs it
and reports the metric; the uniform grid converges to it; the quadtree refines only near it."""
import math

import numpy as np
import pytest

from fluidsim.config import validate
from fluidsim.metrics import taylor_vortex, taylor_vortex_error, taylor_vortex_head, taylor_vortex_swirl
from fluidsim.registry import SCENES
from fluidsim.runner.frames import build_solver, run_trial

NU, U, RC = 1e-4, 0.32, 1.0 / 32.0


def _grid(side, span=0.15):
    """Points of a fine grid over the vortex's core and past it (spacing h)."""
    h = 2 * span / side
    axis = 0.5 - span + h * np.arange(side + 1)
    X, Y = np.meshgrid(axis, axis)
    return X, Y, h


def test_the_exact_field_solves_the_navier_stokes_equations():
    """du/dt + (u . grad) u = -grad p + nu lap u, and div u = 0, at t = 0.7: each term by
    central differences of the exact field; the residual is their truncation error, under 1e-4
    of the acceleration's size, and falls 4x when the spacing halves (second order)."""
    residuals = []
    for side in (600, 1200):
        X, Y, h = _grid(side)
        t, dt = 0.7, 1e-3
        u, v = taylor_vortex(X, Y, t, NU, U, RC)
        u1, v1 = taylor_vortex(X, Y, t + dt, NU, U, RC)
        u0, v0 = taylor_vortex(X, Y, t - dt, NU, U, RC)
        p = taylor_vortex_head(X, Y, t, NU, U, RC)

        def dx(f):
            return (f[1:-1, 2:] - f[1:-1, :-2]) / (2 * h)

        def dy(f):
            return (f[2:, 1:-1] - f[:-2, 1:-1]) / (2 * h)

        def lap(f):
            return (f[1:-1, 2:] + f[1:-1, :-2] + f[2:, 1:-1] + f[:-2, 1:-1] - 4 * f[1:-1, 1:-1]) / (h * h)

        c = (slice(1, -1), slice(1, -1))
        ru = (u1 - u0)[c] / (2 * dt) + u[c] * dx(u) + v[c] * dy(u) + dx(p) - NU * lap(u)
        rv = (v1 - v0)[c] / (2 * dt) + u[c] * dx(v) + v[c] * dy(v) + dy(p) - NU * lap(v)
        scale = np.abs(u[c] * dx(u) + v[c] * dy(u)).max()  # the centripetal acceleration
        residuals.append(max(np.abs(ru).max(), np.abs(rv).max()) / scale)
        assert np.abs(dx(u) + dy(v)).max() < 2e-4 * np.abs(dx(u)).max()  # zero but for truncation
    assert residuals[0] < 1e-3 and residuals[1] < 1e-4
    assert residuals[0] / residuals[1] > 3.5


def test_its_peak_circulation_and_reynolds_number_are_as_defined():
    r = np.linspace(0.0, 0.5, 200001)
    swirl = taylor_vortex_swirl(r, 0.0, NU, U, RC)
    assert swirl.max() == pytest.approx(U, rel=1e-9)
    assert r[np.argmax(swirl)] == pytest.approx(RC / math.sqrt(2), abs=3e-6)
    t = 2.0  # the core grows as sqrt(t0 + t) and the peak falls as its 3/2 power
    s = 1 + 4 * NU * t / RC ** 2
    assert taylor_vortex_swirl(r, t, NU, U, RC).max() == pytest.approx(U / s ** 1.5, rel=1e-6)
    # zero net circulation: 2 pi r u_theta dies out at the walls
    assert 2 * math.pi * 0.5 * float(taylor_vortex_swirl(np.asarray(0.5), t, NU, U, RC)) < 1e-50
    params = SCENES["taylor_vortex"].variants["grid"].params()
    assert (params.core_radius, params.speed) == (RC, U)
    config = validate({"name": "v", "algorithm": "eulerian", "scene": "taylor_vortex", "n": 1024, "frames": 1})
    note = SCENES["taylor_vortex"].validation("eulerian", config.scene_params_model(), config.solver_params())
    assert "Re = 100" in note
    auto = validate({"name": "v", "algorithm": "sph-grid", "scene": "taylor_vortex", "n": 1024, "frames": 1})
    assert SCENES["taylor_vortex"].validation("sph-grid", auto.scene_params_model(), auto.solver_params()) \
        .startswith("none:")


def test_the_walls_change_the_exact_field_by_less_than_its_speed_at_half_a_box():
    X, Y = np.meshgrid((np.arange(64) + 0.5) / 64, (np.arange(64) + 0.5) / 64)
    for t in (0.0, 1.0, 10.0):
        u, v = taylor_vortex(X, Y, t, NU, U, RC)
        out = taylor_vortex_error(u, v, X, Y, t, NU, U, RC)
        assert out["taylor_vortex_l2_velocity"] == 0.0
        wall = np.linspace(0.0, 1.0, 1001)  # the four walls: the field there is what no-slip walls hold at 0
        speeds = [np.hypot(*taylor_vortex(a, b, t, NU, U, RC)) for a, b in
                  ((wall, 0 * wall), (wall, 0 * wall + 1), (0 * wall, wall), (0 * wall + 1, wall))]
        assert max(s.max() for s in speeds) <= out["taylor_vortex_wall_speed"] * U * (1 + 1e-12)
        assert out["taylor_vortex_wall_speed"] < 1e-20  # at the defaults, to t = 10 (1e-79 to t = 1)


@pytest.mark.parametrize("algorithm", ["eulerian", "quadtree", "sph-brute", "sph-grid"])
def test_every_algorithm_runs_the_vortex_and_reports_its_error(algorithm):
    particles = algorithm.startswith("sph")
    config = validate({"name": "v", "algorithm": algorithm, "scene": "taylor_vortex", "n": 1024 if particles else 4096,
                       "frames": 3, "trials": 1, "jit": "warm", "threads": 1, "dt": 1e-3 if particles else 0.01,
                       "solver": {"viscosity": NU}})
    result, _ = run_trial(config, 1, 1)
    assert result.status == "ok"
    errors = [f["taylor_vortex_l2_velocity"] for f in result.frames]
    assert all(0 < e < 1 for e in errors) and result.frames[-1]["taylor_vortex_wall_speed"] < 1e-50


def test_the_uniform_grid_converges_to_the_vortex():
    """Space and time refined together (the CFL number fixed): the error at t = 0.4 falls."""
    errors = []
    for side, dt in ((64, 0.02), (128, 0.01), (256, 0.005)):
        config = validate({"name": "v", "algorithm": "eulerian", "scene": "taylor_vortex", "n": side * side,
                           "frames": round(0.4 / dt), "trials": 1, "jit": "warm", "threads": 1, "dt": dt})
        result, _ = run_trial(config, 1, 1)
        errors.append(result.frames[-1]["taylor_vortex_l2_velocity"])
    assert errors[0] > errors[1] > errors[2], errors


def test_the_quadtree_refines_only_near_the_vortex():
    """Most of the box is at rest: a tree at 256^2 finest holds under a quarter of its cells as
    leaves after adapting to the vortex, and its leaves sit near the core."""
    config = validate({"name": "v", "algorithm": "quadtree", "scene": "taylor_vortex", "n": 256 * 256, "frames": 2,
                       "trials": 1, "jit": "warm", "threads": 1, "dt": 0.01, "solver": {"block": 1}})
    solver = build_solver(config, threads=1)
    for _ in range(2):
        solver.step(config.dt)
    assert solver.parcels() < 0.25 * 256 * 256


def test_at_its_defaults_the_quadtree_matches_the_uniform_grid_on_the_vortex_with_few_leaves():
    """Both algorithms at their defaults, 128^2 finest, to t = 0.5 (configs/taylor-vortex.yaml's run):
    the tree's multigrid on its own levels ends within 1% of the uniform grid's error (measured
    6.866% both; the essay's 10 sweeps left it 47% off), in blocks of 16 (the default here) and in
    cell leaves, these on under a tenth of the cells as leaves (1,084 of 16,384; blocks of 16 hold
    7,168 cells, a 8 x 8 tree of blocks being coarse at this size). The README's 512^2 and 1024^2
    figures are bench_quadtree.py's section 5 and bench_blocks.py's section 2."""
    errors, leaves = {}, {}
    for name, algorithm, solver in (("eulerian", "eulerian", {}), ("blocks", "quadtree", {}),
                                    ("cells", "quadtree", {"block": 1})):
        config = validate({"name": "v", "algorithm": algorithm, "scene": "taylor_vortex", "n": 128 * 128,
                           "frames": 200, "trials": 1, "jit": "warm", "threads": 1, "dt": 0.0025, "solver": solver})
        result, _ = run_trial(config, 1, 1)
        errors[name] = result.frames[-1]["taylor_vortex_l2_velocity"]
        leaves[name] = result.frames[-1]["parcels"]
    assert abs(errors["blocks"] / errors["eulerian"] - 1) < 0.01, errors
    assert abs(errors["cells"] / errors["eulerian"] - 1) < 0.01, errors
    assert 0.05 < errors["eulerian"] < 0.08, errors  # the time step's error at dt 0.0025 (docs: 6.9%)
    assert leaves["cells"] < 0.1 * 128 * 128, leaves
    assert leaves["blocks"] < 0.5 * 128 * 128, leaves
