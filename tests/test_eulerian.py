"""The Eulerian solver as a whole: stability, determinism, no hidden recompilation."""
import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fluidsim.kernels import advection, boundaries, fields, gauss_seidel, multigrid, projection
from fluidsim.registry import SCENES
from fluidsim.scenes import RandomGridParams
from fluidsim.algorithms.eulerian.solver import EulerianSolver
from fluidsim.algorithms.eulerian.params import EulerianParams


def make_solver(side=16, seed=0, threads=1, density=(0.0, 100.0), velocity=(-1.0, 1.0), **params):
    fields = SCENES["random"].initial("eulerian", RandomGridParams(density=density, velocity=velocity), side * side, seed)
    return EulerianSolver(fields, EulerianParams(**params), threads=threads)


def test_a_frame_runs_the_essays_stages_in_order():
    assert [name for name, _ in make_solver().stages()] == [
        "diffuse_velocity", "project", "advect_velocity", "reproject", "diffuse_density", "advect_density"]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    dt=st.floats(1e-6, 1e3),
    viscosity=st.sampled_from([0.0, 1e-6, 1e-3, 1.0, 1e3, 1e6]),
    diffusion=st.sampled_from([0.0, 1e-6, 1e-3, 1.0, 1e3, 1e6]),
    dtype=st.sampled_from(["float32", "float64"]),
    ordering=st.sampled_from(["lexicographic", "red-black"]),
    iterations=st.sampled_from([1, 10, 40]),
)
def test_density_obeys_the_maximum_principle_and_everything_stays_bounded(dt, viscosity, diffusion, dtype,
                                                                         ordering, iterations):
    """Without sources, diffusion from the field itself and bilinear advection are convex
    combinations, so density never leaves its initial [min, max] for any dt or viscosity
    (Stam's unconditional stability); velocity stays finite and of the initial size."""
    solver = make_solver(side=12, dtype=dtype, ordering=ordering, viscosity=viscosity, diffusion=diffusion,
                         iterations=iterations)
    d_min, d_max = solver.d[1:-1, 1:-1].min(), solver.d[1:-1, 1:-1].max()
    start = solver.diagnostics()
    slack = 1e-5 if dtype == "float32" else 1e-12  # rounding of each convex combination
    for _ in range(4):
        solver.step(dt)
        assert solver.is_finite()
        d = solver.d[1:-1, 1:-1]
        assert d.min() >= d_min - slack * d_max and d.max() <= d_max * (1 + slack)
        # no energy is created (diffusion and the back-trace average, the projection removes the
        # divergent part); the largest component may grow a little where the projection turns
        # the flow: measured at most 1.02x the start over this whole grid of settings
        assert solver.diagnostics()["kinetic_energy"] <= start["kinetic_energy"] * (1 + slack)
        assert solver.diagnostics()["max_speed"] <= 1.2 * start["max_speed"]


def test_the_same_seed_gives_bit_identical_states_and_another_seed_does_not():
    a, b, c = make_solver(seed=7), make_solver(seed=7), make_solver(seed=8)
    for solver in (a, b, c):
        for _ in range(3):
            solver.step(0.1)
    for key in ("density", "u", "v"):
        assert np.array_equal(a.export()[key], b.export()[key])
        assert not np.array_equal(a.export()[key], c.export()[key])


def test_threaded_red_black_frames_equal_serial_ones(two_threads):
    serial, threaded = make_solver(ordering="red-black", threads=1), make_solver(ordering="red-black", threads=2)
    for _ in range(3):
        serial.step(0.1)
        threaded.step(0.1)
    for key in ("density", "u", "v"):
        assert np.array_equal(serial.export()[key], threaded.export()[key])


def test_export_and_nbytes_follow_the_results_contract():
    solver = make_solver(side=10, dtype="float64")
    exported = solver.export()
    assert set(exported) == {"density", "u", "v"}
    assert all(array.shape == (10, 10) for array in exported.values())
    assert solver.nbytes() == (6 + 2) * 12 * 12 * 8  # six fields, and the two warm-started pressures
    assert solver.parcels() == 100


KERNELS = [boundaries.set_bnd, gauss_seidel.gauss_seidel, gauss_seidel.gauss_seidel_wavefront,
           gauss_seidel.gauss_seidel_wavefront_skewed, gauss_seidel.gauss_seidel_wavefront10,
           gauss_seidel.gauss_seidel_rb,
           gauss_seidel.gauss_seidel_rb_parallel, projection.divergence, projection.subtract_gradient,
           fields.field_summary, projection.max_abs_divergence, advection.advect_walls,
           advection.advect_maccormack, multigrid.restrict_residual, multigrid.prolong_add]
ESSAY_SOLVES = {"linear_solver": "gauss-seidel", "warm_start": False, "advection": "linear"}
"""The essay's frame (with the ordering left to the test): Gauss-Seidel from zero, Stam's back-trace."""


def test_kernels_gain_no_signatures_as_n_and_dt_change():
    """One compiled specialisation per dtype: sizes and time steps are runtime values."""
    from fluidsim.config import validate

    def frames(side, dt, **params):
        solver = make_solver(side=side, **params)
        for _ in range(2):
            solver.step(dt)
        solver.diagnostics()

    for dtype in ("float32", "float64"):
        for ordering, threads in (("lexicographic", 1), ("red-black", 1), ("red-black", 2)):
            frames(8, 0.1, dtype=dtype, ordering=ordering, **ESSAY_SOLVES)
            make_solver(ordering=ordering, threads=threads, dtype=dtype, **ESSAY_SOLVES).step(0.1)
        frames(8, 0.1, dtype=dtype, ordering="lexicographic", schedule="plain", **ESSAY_SOLVES)
        frames(8, 0.1, dtype=dtype, ordering="lexicographic", schedule="skewed", **ESSAY_SOLVES)
        frames(8, 0.1, dtype=dtype, ordering="lexicographic", schedule="wavefront10", **ESSAY_SOLVES)
        frames(8, 0.1, dtype=dtype)  # the defaults: multigrid, MacCormack
    before = {k.__name__: len(k.signatures) for k in KERNELS}
    # f32 and f64 each (other tests in the same process may have added the periodic box's)
    assert all(count >= 2 for count in before.values()), {k: v for k, v in before.items() if v < 2}
    config_dt = validate({"name": "x", "algorithm": "eulerian", "n": 64, "dt": 1}).dt  # YAML `dt: 1`
    assert isinstance(config_dt, float)
    for side, dt in ((20, 0.37), (33, config_dt), (5, 1e3)):
        for dtype in ("float32", "float64"):
            frames(side, dt, dtype=dtype)
            frames(side, dt, dtype=dtype, ordering="lexicographic", **ESSAY_SOLVES)
            frames(side, dt, dtype=dtype, ordering="lexicographic", schedule="plain", **ESSAY_SOLVES)
            frames(side, dt, dtype=dtype, ordering="lexicographic", schedule="skewed", **ESSAY_SOLVES)
            frames(side, dt, dtype=dtype, ordering="lexicographic", schedule="wavefront10", **ESSAY_SOLVES)
    assert {k.__name__: len(k.signatures) for k in KERNELS} == before


CACHE_SCRIPT = """
import json, sys
from fluidsim.config import validate
from fluidsim.runner.frames import build_solver
from tests.test_eulerian import KERNELS, make_solver
from tests.test_sph import SPH_KERNELS
for ordering, threads in (("lexicographic", 1), ("red-black", 1), ("red-black", 2)):
    solver = make_solver(side=8, ordering=ordering, threads=threads, schedule="wavefront")
    solver.step(0.1)
    solver.diagnostics()
make_solver(side=8, advection="linear").step(0.1)
make_solver(side=8, ordering="lexicographic", schedule="plain").step(0.1)
make_solver(side=8, ordering="lexicographic", schedule="skewed").step(0.1)
make_solver(side=8, ordering="lexicographic", schedule="wavefront10").step(0.1)
from tests.test_quadtree_solver import QUADTREE_KERNELS
for algorithm, n in (("sph-brute", 50), ("sph-grid", 50), ("quadtree", 64)):
    solver = build_solver(validate({"name": "x", "algorithm": algorithm, "n": n, "dt": 1e-4,
                                    "solver": {"advection": "maccormack", "block": 1} if algorithm == "quadtree" else {}}),
                          threads=2)
    solver.step(1e-4)
    solver.diagnostics()
for algorithm in ("sph-brute", "sph-grid"):  # WCSPH's kernels (tests.test_sph.SPH_KERNELS lists them)
    solver = build_solver(validate({"name": "x", "algorithm": algorithm, "scene": "dam_break", "n": 50, "dt": 1e-4,
                                    "solver": {"formulation": "wcsph"}}), threads=2)
    solver.step(1e-4)
    solver.diagnostics()
solver = build_solver(validate({"name": "x", "algorithm": "quadtree", "scene": "plume", "n": 256, "dt": 0.05,
                                "solver": {"criterion": "activity", "balance": True, "start": "active",
                                           "advection": "linear", "lookup": "tree"}}),
                     threads=1)  # Stam's back-trace; multigrid; Samet's search
solver.exercise()  # adaptation's kernels, as the runner primes them: the first frame may not adapt
solver.step(0.05)
from tests.test_quadtree_blocks import BLOCK_KERNELS
for advection, tolerance, n in (("maccormack", None, 1024), ("linear", 1e-3, 256)):  # block leaves (auto: blocks of
    solver = build_solver(validate({"name": "x", "algorithm": "quadtree", "scene": "plume", "n": n, "dt": 0.05,  # 8, 4
                                    "solver": {"advection": advection, "tolerance": tolerance}}), threads=1)
    solver.exercise()
    solver.step(0.05)
    solver.diagnostics()
print(json.dumps({k.__name__: [sum(k.stats.cache_hits.values()), sum(k.stats.cache_misses.values())]
                  for k in KERNELS + SPH_KERNELS + QUADTREE_KERNELS + BLOCK_KERNELS}))
"""


def test_every_kernel_is_cached_and_a_second_process_loads_all_of_them(tmp_path, worker_env):
    """Guards numba's silent "cannot cache" fallback (dynamic globals, parallel=True bugs):
    the shipped combination, parallel=True with cache=True, loads from the cache."""
    env = dict(worker_env, NUMBA_CACHE_DIR=str(tmp_path))
    runs = [json.loads(subprocess.run([sys.executable, "-W", "error::numba.NumbaWarning", "-c", CACHE_SCRIPT],
                                      env=env, check=True, capture_output=True, text=True).stdout)
            for _ in range(2)]
    assert all(misses > 0 and hits == 0 for hits, misses in runs[0].values()), runs[0]
    assert all(misses == 0 for hits, misses in runs[1].values()), runs[1]  # nothing compiled again
    # kernels only ever called from other kernels are inside their callers' cached code
    callee_only = {"split", "merge", "face_neighbours", "collect_cut", "_advect_cells", "_fill_edges", "_fill_corners",
                   "_planned_flux", "_planned_value"}
    assert all(hits > 0 for name, (hits, _) in runs[1].items() if name not in callee_only), runs[1]


JIT_OFF_SCRIPT = """
import sys, numpy as np
from tests.test_eulerian import make_solver
solver = make_solver(side=8, dtype=sys.argv[1], ordering=sys.argv[2])
for _ in range(2):
    solver.step(0.1)
np.savez(sys.argv[3], **solver.export())
"""


@pytest.mark.parametrize("dtype,ordering,rtol", [("float64", "lexicographic", 1e-12), ("float64", "red-black", 1e-12),
                                                 ("float32", "lexicographic", 1e-5)])
def test_jit_off_gives_the_same_fields_as_jit_on(dtype, ordering, rtol, tmp_path, worker_env):
    env = dict(worker_env, NUMBA_DISABLE_JIT="1")
    out = tmp_path / "off.npz"
    subprocess.run([sys.executable, "-c", JIT_OFF_SCRIPT, dtype, ordering, str(out)], check=True, env=env,
                   cwd=str(tmp_path.parents[0]) if False else None)
    solver = make_solver(side=8, dtype=dtype, ordering=ordering)
    for _ in range(2):
        solver.step(0.1)
    with np.load(out) as off:
        for key, on in solver.export().items():
            np.testing.assert_allclose(off[key], on, rtol=rtol, atol=rtol * np.abs(on).max())
