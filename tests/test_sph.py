"""SPH: one physics, two neighbour searches. Each test states a property that can fail."""
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fluidsim.config import validate
from fluidsim.kernels import cells, sph, wcsph
from fluidsim.runner.frames import build_solver
from fluidsim.algorithms.sph.params import SPHParams
from fluidsim.algorithms.sph.physics import _THREADED as SPH_THREADED
from fluidsim.algorithms.sph_brute.solver import BruteForceSPH
from fluidsim.algorithms.sph_grid.solver import LinkedCellSPH


def particles(x, y, vx=None, vy=None, size=1.0, h=0.1, gravity=(0.0, -9.81), walls=True, area=None):
    n = len(x)
    return {"x": np.asarray(x, float), "y": np.asarray(y, float),
            "vx": np.zeros(n) if vx is None else np.asarray(vx, float),
            "vy": np.zeros(n) if vy is None else np.asarray(vy, float),
            "size": size, "h": h, "area": area or (h / 2.7) ** 2, "gravity": gravity, "reference_speed": 1.0,
            "walls": walls}


def pair(state, **params):
    p = SPHParams(**params)
    return BruteForceSPH(dict(state), p), LinkedCellSPH(dict(state), p)


# -- kernels -----------------------------------------------------------------------------------
def _radial_integral(values, r):
    return np.trapezoid(values * 2 * np.pi * r, r)


def test_the_solvers_kernel_constants_normalise_its_kernels():
    """The constants a solver computes (not the test's own formulas), checked by quadrature of
    the properties that define them in 2D: the density kernel integrates to one; the pressure
    kernel's gradient reproduces a linear field, pi * int g(r) r^3 dr = 1 (the first moment,
    sum_j V_j (x_j - x_i) (x) grad W_ij = -I); the viscosity Laplacian is exact for r^2, int r^2
    lap W dA = 4. A wrong power of h or factor of pi in the solver fails one of them."""
    solver = BruteForceSPH(particles([0.5], [0.5], h=0.37, walls=False), SPHParams())
    h = solver.h_value
    r = np.linspace(0.0, h, 40001)
    poly6 = np.array([sph.poly6(x * x, h * h, solver.poly6) for x in r])
    gradient = np.array([sph.spiky_gradient_factor(x, h, solver.spiky) for x in r])
    laplacian = np.array([sph.viscosity_laplacian(x, h, solver.visc) for x in r])
    assert _radial_integral(poly6, r) == pytest.approx(1.0, rel=1e-7)
    assert math.pi * np.trapezoid(gradient * r ** 3, r) == pytest.approx(1.0, rel=1e-7)
    assert _radial_integral(laplacian * r ** 2, r) == pytest.approx(4.0, rel=1e-7)
    # each vanishes at the support's edge and beyond; the gradient has no direction at r = 0
    assert sph.poly6(h * h, h * h, solver.poly6) == 0 and sph.viscosity_laplacian(h, h, solver.visc) == 0
    assert sph.spiky_gradient_factor(h, h, solver.spiky) == 0 and sph.spiky_gradient_factor(0.0, h, solver.spiky) == 0


def test_gravity_is_one_addition_at_the_end_of_the_force_sum():
    """design-notes 27: gravity stays inside the force sum as its last addition (ax = fx + gx),
    so zero gravity adds +0.0 and changes no value: the accelerations under gravity g are, bit
    for bit, those under zero gravity plus g (the pair sum itself does not see g)."""
    rng = np.random.default_rng(2)
    state = particles(rng.random(120), rng.random(120), vx=rng.standard_normal(120), vy=rng.standard_normal(120),
                      walls=False)
    out = {}
    for g in ((0.0, 0.0), (0.3, -9.81)):
        solver = BruteForceSPH(dict(state, gravity=g), SPHParams())
        solver.find_neighbours(0.0)
        solver.density(0.0)
        solver.forces(0.0)
        out[g] = (solver.ax.copy(), solver.ay.copy())
    (ax0, ay0), (ax, ay) = out[0.0, 0.0], out[0.3, -9.81]
    assert np.abs(ax0).max() > 0 and np.array_equal(ax, ax0 + 0.3) and np.array_equal(ay, ay0 + -9.81)


def test_pair_forces_are_odd_and_conserve_momentum_for_two_particles():
    state = particles([0.5, 0.53], [0.5, 0.51], vx=[0.3, -0.1], vy=[0.0, 0.2], gravity=(0.0, 0.0), walls=False)
    solver = BruteForceSPH(state, SPHParams())
    solver.find_neighbours(0.0)
    solver.density(0.0)
    solver.forces(0.0)
    assert solver.ax[0] == pytest.approx(-solver.ax[1], rel=1e-12) and solver.ay[0] == pytest.approx(-solver.ay[1], rel=1e-12)
    assert solver.ax[0] != 0.0


# -- the two searches ----------------------------------------------------------------------------
def _same_neighbours_and_motion(state, frames=20, dt=1e-3):
    brute, grid = pair(state, substeps=1)
    for frame in range(frames):
        brute.step(dt)
        grid.step(dt)
        if frame == 0:
            assert brute.neighbour_sets() == grid.neighbour_sets()
    assert brute.neighbour_sets() == grid.neighbour_sets()
    # The two searches list pairs in other orders, so their sums round differently (1e-16); a
    # threshold event (a wall bounce, a pair crossing r = h) can lift that to the rounding times
    # the force's jump: 2e-8 after 20 frames for one case hypothesis found (n=96, seed 93963),
    # 5e-12 before its event. The neighbour sets themselves are compared exactly above.
    a, b = brute.export(), grid.export()
    for key in ("x", "y", "vx", "vy", "rho"):
        np.testing.assert_allclose(a[key], b[key], rtol=1e-6, atol=1e-6 * max(1.0, np.abs(a[key]).max()))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(1, 120), h=st.floats(0.02, 0.4), seed=st.integers(0, 2 ** 31))
def test_brute_force_and_linked_cells_find_the_same_pairs_and_move_alike(n, h, seed):
    rng = np.random.default_rng(seed)
    state = particles(rng.uniform(0, 1, n), rng.uniform(0, 1, n), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), h=h)
    _same_neighbours_and_motion(state)


def test_same_pairs_when_every_particle_is_in_one_cell(rng):
    n = 60
    state = particles(0.5 + rng.uniform(0, 0.05, n), 0.5 + rng.uniform(0, 0.05, n), h=0.1, area=1e-4)
    _same_neighbours_and_motion(state, frames=5, dt=1e-5)
    brute, grid = pair(state)
    grid.find_neighbours(0.0)
    assert np.count_nonzero(grid.cell_count) == 1 and grid.offsets[-1] == n * (n - 1)


def test_same_pairs_on_cell_edges_and_at_the_walls():
    h = 0.1  # cells of exactly h: particles sit on cell faces and on the box edges
    grid_points = np.arange(0, 11) * 0.1
    X, Y = np.meshgrid(grid_points, grid_points)
    x = np.concatenate([X.ravel(), [1.0, 0.0, 1.0, 0.999999999]])
    y = np.concatenate([Y.ravel(), [1.0, 1.0, 0.0, 0.5]])
    state = particles(x, y, h=h + 1e-12)  # spacing h sits just inside the support
    brute, grid = pair(state)
    brute.find_neighbours(0.0)
    grid.find_neighbours(0.0)
    assert brute.neighbour_sets() == grid.neighbour_sets()
    assert brute.offsets[-1] > 0


@pytest.mark.parametrize("n", [1, 2])
def test_one_and_two_particles(n):
    state = particles([0.5, 0.52][:n], [0.5, 0.5][:n])
    _same_neighbours_and_motion(state)


# -- physics -------------------------------------------------------------------------------------
def test_total_momentum_is_conserved_without_walls_and_gravity(rng):
    n = 300
    state = particles(0.4 + rng.uniform(0, 0.2, n), 0.4 + rng.uniform(0, 0.2, n), rng.uniform(-1, 1, n),
                      rng.uniform(-1, 1, n), h=0.03, gravity=(0.0, 0.0), walls=False, area=0.04 / n)
    for solver in pair(state, substeps=1):
        start = solver.diagnostics()
        for _ in range(20):
            solver.step(2e-4)
        end = solver.diagnostics()
        scale = solver.mass_value * n
        assert abs(end["momentum_x"] - start["momentum_x"]) < 1e-10 * scale
        assert abs(end["momentum_y"] - start["momentum_y"]) < 1e-10 * scale
        assert end["kinetic_energy"] != start["kinetic_energy"]  # the particles did interact


def test_a_hydrostatic_column_settles_and_stays_in_the_box():
    """Mueller's SPH (its viscosity damps the column's sloshing within 0.6 s; WCSPH's resting
    column is tests/test_wcsph.py's)."""
    config = validate({"name": "column", "algorithm": "sph-grid", "scene": "dam_break", "n": 400, "dt": 0.01,
                       "scene_params": {"width": 1.0, "height": 0.2},
                       "solver": {"substeps": "auto", "formulation": "mueller"}})
    solver = build_solver(config, threads=1)
    energy = []
    for _ in range(60):
        solver.step(config.dt)
        d = solver.diagnostics()
        assert d["outside"] == 0 and solver.is_finite()
        energy.append(d["kinetic_energy"])
    assert max(energy[-10:]) < 0.1 * max(energy)
    assert max(energy[-10:]) < max(energy[-30:-20])


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(speed=st.floats(0.0, 1e6), dt=st.floats(1e-6, 1.0), seed=st.integers(0, 1000),
       algorithm=st.sampled_from(["sph-brute", "sph-grid"]))
def test_no_particle_ever_leaves_the_domain(speed, dt, seed, algorithm):
    config = validate({"name": "x", "algorithm": algorithm, "scene": "random", "n": 64, "dt": dt, "seed": seed,
                       "scene_params": {"velocity": [-speed, speed]}})
    solver = build_solver(config, threads=1)
    for _ in range(5):
        solver.step(dt)
        x, y = solver.export()["x"], solver.export()["y"]
        assert np.all((x >= 0) & (x <= 1) & (y >= 0) & (y <= 1))


def test_substeps_auto_respects_the_bound_and_a_fixed_dt_beyond_it_is_reported():
    base = {"name": "x", "algorithm": "sph-grid", "scene": "dam_break", "n": 200, "dt": 0.02}
    auto = build_solver(validate({**base, "solver": {"substeps": "auto"}}), threads=1)
    for _ in range(5):
        limit = auto.dt_limit()
        count, sub = auto.substeps(0.02)
        assert sub <= limit * (1 + 1e-12) and count == math.ceil(0.02 / limit)
        auto.step(0.02)
    assert auto.is_finite()
    fixed = build_solver(validate(base), threads=1)
    fixed.step(0.02)
    assert "exceeds the stability bound" in fixed.explain_instability()


JIT_OFF_SCRIPT = """
import sys, numpy as np
from fluidsim.config import validate
from fluidsim.runner.frames import build_solver
config = validate({"name": "x", "algorithm": sys.argv[1], "scene": "dam_break", "n": 40, "dt": 0.002,
                   "solver": {"substeps": 2, "formulation": sys.argv[3]}})
solver = build_solver(config, threads=1)
for _ in range(3):
    solver.step(config.dt)
np.savez(sys.argv[2], **solver.export())
"""


@pytest.mark.parametrize("formulation", ["mueller", "wcsph"])
@pytest.mark.parametrize("algorithm", ["sph-brute", "sph-grid"])
def test_jit_off_gives_the_same_particles_as_jit_on(algorithm, formulation, tmp_path, worker_env):
    out = tmp_path / "off.npz"
    subprocess.run([sys.executable, "-c", JIT_OFF_SCRIPT, algorithm, str(out), formulation], check=True,
                   env=dict(worker_env, NUMBA_DISABLE_JIT="1"))
    config = validate({"name": "x", "algorithm": algorithm, "scene": "dam_break", "n": 40, "dt": 0.002,
                       "solver": {"substeps": 2, "formulation": formulation}})
    solver = build_solver(config, threads=1)
    for _ in range(3):
        solver.step(config.dt)
    with np.load(out) as off:
        for key, on in solver.export().items():
            np.testing.assert_allclose(off[key], on, rtol=1e-10, atol=1e-12)


SPH_KERNELS = [cells.bin_particles, cells.permute_particles, cells.pairs_cells, cells.pairs_brute, cells.compact_rows,
               cells.prefix_offsets,
               sph.compute_density, sph.compute_forces, sph.integrate, sph.max_value, sph.particle_summary,
               wcsph.continuity, wcsph.wall_pressure, wcsph.wcsph_forces, wcsph.integrate_wcsph]


@pytest.mark.parametrize("threads", [1, 2])
def test_sph_kernels_gain_no_signatures_as_n_and_dt_change(threads):
    """No new specialisation as n and dt change, on one thread (the serial twins) and on two
    (the parallel kernels)."""
    def run(n, dt, scene, algorithm, formulation="mueller"):
        config = validate({"name": "x", "algorithm": algorithm, "scene": scene, "n": n, "dt": dt,
                           "solver": {"formulation": formulation}})
        solver = build_solver(config, threads=threads)
        solver.step(config.dt)
        solver.diagnostics()

    kernels = [k.serial if threads == 1 and hasattr(k, "serial") else k for k in SPH_KERNELS]
    for algorithm in ("sph-brute", "sph-grid"):
        run(16, 1e-4, "random", algorithm)
        run(16, 1e-4, "dam_break", algorithm, "wcsph")
    before = {k.__name__: len(k.signatures) for k in kernels}
    assert all(count >= 1 for count in before.values()), before  # the runs used these kernels
    for algorithm in ("sph-brute", "sph-grid"):
        for n, dt, scene, formulation in ((100, 3e-4, "random", "mueller"), (37, 1, "dam_break", "mueller"),
                                          (500, 2e-5, "dam_break", "mueller"), (37, 1, "dam_break", "wcsph"),
                                          (500, 2e-5, "dam_break", "wcsph")):
            run(n, dt, scene, algorithm, formulation)
    assert {k.__name__: len(k.signatures) for k in kernels} == before


@pytest.mark.parametrize("algorithm", ["sph-brute", "sph-grid"])
@pytest.mark.parametrize("scene, solver", [("dam_break", {"formulation": "mueller"}),
                                           ("dam_break", {"formulation": "wcsph"}),
                                           ("taylor_green", {"formulation": "wcsph", "viscosity": 0.01})])
def test_one_thread_runs_the_serial_twins_with_the_same_bits_as_two(algorithm, scene, solver, two_threads):
    """threads = 1 compiles no parallel kernel (the twins: same source, no parfor lowering), and
    every particle's state is the same bits as on two threads (a prange loop's items are independent)."""
    out = []
    for threads in (1, 2):
        cfg = validate({"name": "t", "algorithm": algorithm, "scene": scene, "n": 256, "dt": 0.004,
                        "solver": {"substeps": 3, **solver}})
        state = build_solver(cfg, threads=threads)
        for _ in range(4):
            state.step(cfg.dt)
        out.append(state.export())
        twins = [getattr(state, "_" + k.__name__) for k in SPH_THREADED]
        assert all((k is kernel.serial) == (threads == 1) for k, kernel in zip(twins, SPH_THREADED))
    for key in ("x", "y", "vx", "vy", "rho"):
        assert np.array_equal(out[0][key].view(np.uint8), out[1][key].view(np.uint8)), key


def test_a_crowd_wider_than_the_search_rows_widens_them_and_loses_no_pair():
    """The one-pass searches write each particle's neighbours into a row of fixed width (32 at
    first); a crowd of 150 particles inside one support overflows it, the rows widen and the
    search runs again: every pair within h is listed, by both searches, as numpy finds them."""
    rng = np.random.default_rng(5)
    x = np.concatenate([0.5 + 0.01 * rng.random(150), rng.random(50)])
    y = np.concatenate([0.5 + 0.01 * rng.random(150), rng.random(50)])
    state = particles(x, y, gravity=(0.0, 0.0), walls=False)
    brute, grid = pair(state, substeps=1)
    d2 = (x[:, None] - x[None, :]) ** 2 + (y[:, None] - y[None, :]) ** 2
    expected = [set(np.flatnonzero((row < brute.h_value ** 2) & (np.arange(len(x)) != i)).tolist())
                for i, row in enumerate(d2)]
    assert max(len(s) for s in expected) > 32
    for solver in (brute, grid):
        assert solver.width == 32
        solver.find_neighbours(0.0)
        assert solver.width > max(len(s) for s in expected) - 1
        assert solver.neighbour_sets() == expected


def test_rows_exactly_full_keep_their_last_neighbour():
    """33 particles within 0.8 h of each other: every particle has exactly 32 neighbours, the
    rows' width, so the search's writes past a full row must land in its spare slot, not on its
    last neighbour (hypothesis found this once)."""
    angles = np.linspace(0.0, 2.0 * np.pi, 32, endpoint=False)
    x = np.concatenate([[0.5], 0.5 + 0.04 * np.cos(angles)])
    y = np.concatenate([[0.5], 0.5 + 0.04 * np.sin(angles)])
    brute, grid = pair(particles(x, y, gravity=(0.0, 0.0), walls=False), substeps=1)
    expected = [set(range(33)) - {i} for i in range(33)]
    for solver in (brute, grid):
        solver.find_neighbours(0.0)
        assert solver.width == 32 and solver.neighbour_sets() == expected


def test_each_bundles_index_constants_carry_its_members_names():
    """The SPH pair kernels read their bundles by index: every member's constant (its name in
    capitals) is its place in the bundle, in every bundle, and both formulations' constants
    bundles start with the same members at the same places."""
    from fluidsim.kernels import particles, sph, wcsph

    for module, names in ((particles, particles.PARTICLES), (particles, particles.PAIRS),
                          (particles, particles.RATES), (sph, sph.MUELLER), (wcsph, wcsph.WCSPH)):
        assert len(set(names)) == len(names)
        for place, name in enumerate(names):
            assert getattr(module, name.upper(), None) == place or getattr(particles, name.upper(), None) == place, name
    assert sph.MUELLER[:len(particles.COMMON)] == wcsph.WCSPH[:len(particles.COMMON)] == particles.COMMON
