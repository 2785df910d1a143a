"""Properties of Stam's grid kernels, each one a statement that can fail."""
import numpy as np
import pytest

from fluidsim.config import validate
from fluidsim.kernels.advection import advect_walls
from fluidsim.kernels.boundaries import PERIODIC, SCALAR, X_COMPONENT, Y_COMPONENT, set_bnd
from fluidsim.kernels.gauss_seidel import gauss_seidel, gauss_seidel_rb, gauss_seidel_rb_parallel
from fluidsim.kernels.projection import divergence, max_abs_divergence, subtract_gradient
from fluidsim.runner.frames import build_solver

from .conftest import grid_coordinates

SOLVES = {"lexicographic": gauss_seidel, "red-black": gauss_seidel_rb,
          "red-black-parallel": lambda *args: gauss_seidel_rb_parallel(*args, 2)}


def dense_system(side: int, a: float, c: float) -> np.ndarray:
    """Matrix of c x - a * sum(neighbours) on the fluid cells, ghosts copying their neighbour (b=0)."""
    index = np.arange(side * side).reshape(side, side)
    matrix = np.zeros((side * side, side * side))
    for j in range(side):
        for i in range(side):
            row = index[j, i]
            matrix[row, row] += c
            for dj, di in ((0, -1), (0, 1), (-1, 0), (1, 0)):
                jj, ii = j + dj, i + di
                target = index[jj, ii] if 0 <= jj < side and 0 <= ii < side else row  # ghost = this cell
                matrix[row, target] -= a
    return matrix


@pytest.mark.parametrize("ordering", list(SOLVES))
@pytest.mark.parametrize("a", [1.0, 0.3], ids=["poisson", "diffusion"])
def test_gauss_seidel_converges_to_the_discrete_solution(ordering, a, rng):
    side = 8
    c = 4.0 if a == 1.0 else 1.0 + 4.0 * a
    rhs = rng.standard_normal((side, side))
    rhs -= rhs.mean()  # the Neumann Poisson system is solvable only for zero-mean data
    exact = np.linalg.lstsq(dense_system(side, a, c), rhs.ravel(), rcond=None)[0].reshape(side, side)
    x0 = np.zeros((side + 2, side + 2))
    x0[1:-1, 1:-1] = rhs
    errors = []
    for iterations in (1, 10, 100, 1000):
        x = np.zeros_like(x0)
        SOLVES[ordering](SCALAR, x, x0, a, 1.0 / c, iterations)
        error = x[1:-1, 1:-1] - exact
        errors.append(np.abs(error - error.mean()).max() / np.abs(exact).max())  # up to a constant
    # strictly decreasing until it reaches the rounding floor
    assert all(later < earlier or later < 1e-13 for earlier, later in zip(errors, errors[1:])), errors
    assert errors[-1] < 1e-9


def test_parallel_red_black_is_bit_identical_to_serial(rng, two_threads):
    x0 = rng.standard_normal((34, 34))
    serial, threaded = np.zeros_like(x0), np.zeros_like(x0)
    gauss_seidel_rb(SCALAR, serial, x0, 0.7, 1 / 3.8, 7)
    gauss_seidel_rb_parallel(SCALAR, threaded, x0, 0.7, 1 / 3.8, 7, 3)
    assert np.array_equal(serial, threaded)


def test_set_bnd_reflects_normal_components_and_copies_scalars(rng):
    x = rng.standard_normal((6, 6))
    for b in (SCALAR, X_COMPONENT, Y_COMPONENT):
        y = x.copy()
        set_bnd(b, y)
        sign_x = -1 if b == X_COMPONENT else 1
        sign_y = -1 if b == Y_COMPONENT else 1
        assert np.array_equal(y[1:-1, 0], sign_x * y[1:-1, 1]) and np.array_equal(y[1:-1, -1], sign_x * y[1:-1, -2])
        assert np.array_equal(y[0, 1:-1], sign_y * y[1, 1:-1]) and np.array_equal(y[-1, 1:-1], sign_y * y[-2, 1:-1])
        assert y[0, 0] == 0.5 * (y[1, 0] + y[0, 1])
        assert y[-1, -1] == 0.5 * (y[-1, -2] + y[-2, -1])


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_set_bnd_writes_every_code_s_walls_as_the_wavefronts_row_by_row_ghosts_do(rng, dtype):
    """set_bnd's branch-free walls (s * cell + c, design notes 111) against wall_ghosts row by row
    and set_corners, the ghosts the wavefront sweeps write: the same bytes for every wall code,
    signed zeros included (a ghost that is -0.0 by negation must stay -0.0)."""
    from numba import njit

    from fluidsim.kernels.boundaries import set_corners, wall_ghosts

    @njit
    def rows(b, x):
        n = x.shape[0] - 2
        for k in range(1, n + 1):
            wall_ghosts(b, x, k, n)
        set_corners(x, n)

    for side in (0, 1, 2, 5, 17):
        for b in range(PERIODIC):
            x = rng.standard_normal((side + 2, side + 2)).astype(dtype)
            x[rng.random(x.shape) < 0.3] = 0.0
            x[rng.random(x.shape) < 0.3] = -0.0
            expected, got = x.copy(), x.copy()
            rows(np.int64(b), expected)
            set_bnd(np.int64(b), got)
            assert got.tobytes() == expected.tobytes(), (side, b)
        if side:  # the periodic box's ghosts, which share set_bnd's loop: the opposite side's cells
            x = rng.standard_normal((side + 2, side + 2)).astype(dtype)
            x[rng.random(x.shape) < 0.5] = -0.0
            expected, got = x.copy(), x.copy()
            expected[1:-1, 0], expected[1:-1, -1] = x[1:-1, -2], x[1:-1, 1]
            expected[0, 1:-1], expected[-1, 1:-1] = x[-2, 1:-1], x[1, 1:-1]
            expected[0, 0], expected[0, -1], expected[-1, 0], expected[-1, -1] = x[-2, -2], x[-2, 1], x[1, -2], x[1, 1]
            set_bnd(np.int64(PERIODIC), got)
            assert got.tobytes() == expected.tobytes(), side


def _gradient_field(side):
    """u = grad(phi) for phi = cos(pi x) cos(pi y): a smooth, purely divergent field."""
    x = grid_coordinates(side)
    X, Y = np.meshgrid(x, x)
    u = -np.pi * np.sin(np.pi * X) * np.cos(np.pi * Y)
    v = -np.pi * np.cos(np.pi * X) * np.sin(np.pi * Y)
    set_bnd(X_COMPONENT, u)
    set_bnd(Y_COMPONENT, v)
    return u, v


def _project(u, v, iterations):
    side = u.shape[0] - 2
    p, div = np.zeros_like(u), np.zeros_like(u)
    divergence(u, v, div, p, 0.5 / side)
    gauss_seidel(SCALAR, p, div, 1.0, 0.25, iterations)
    subtract_gradient(u, v, p, 0.5 * side, X_COMPONENT, Y_COMPONENT)
    return p, div


@pytest.mark.parametrize("side", [16, 32])
def test_projection_removes_divergence_down_to_the_collocated_defect(side):
    """Stam's projection solves the compact 5-point Poisson equation but measures divergence
    with central differences, whose Laplacian is the wide (stride-2) one. For a Fourier mode of
    wavenumber k the projected field keeps exactly the fraction sin^2(k h / 2) of its divergence
    (k = pi here): the scheme cannot reach 1e-4 of the start at these sizes, so this test holds
    it to the fraction theory predicts, and the pressure solve itself to 1e-8.
    """
    u, v = _gradient_field(side)
    start = max_abs_divergence(u, v)
    ratios = []
    for iterations in (10, 300, 20000):
        uu, vv = u.copy(), v.copy()
        p, div = _project(uu, vv, iterations)
        ratios.append(max_abs_divergence(uu, vv) / start)
    predicted = np.sin(np.pi / (2 * side)) ** 2
    assert ratios[1] < ratios[0]
    assert ratios[-1] == pytest.approx(predicted, rel=0.02)
    # the pressure equation is solved: residual of 4p - sum(p) = div on the fluid cells
    residual = 4 * p[1:-1, 1:-1] - p[:-2, 1:-1] - p[2:, 1:-1] - p[1:-1, :-2] - p[1:-1, 2:] - div[1:-1, 1:-1]
    assert np.abs(residual).max() < 1e-8 * np.abs(div).max()


def test_projection_keeps_a_divergence_free_field(rng):
    """A discretely divergence-free field (a curl of a stream function on the wide stencil) is a fixed point."""
    side = 16
    psi = rng.standard_normal((side + 4, side + 4))
    u = np.zeros((side + 2, side + 2))
    v = np.zeros_like(u)
    # u = d psi/dy, v = -d psi/dx with central differences: central divergence is exactly zero
    u[:, :] = (psi[2:, 1:-1] - psi[:-2, 1:-1])
    v[:, :] = -(psi[1:-1, 2:] - psi[1:-1, :-2])
    assert max_abs_divergence(u, v) < 1e-12
    uu, vv = u.copy(), v.copy()
    _project(uu, vv, 50)
    # p solves L p = div = 0 up to rounding, so the interior moves by rounding only
    assert np.abs(uu[1:-1, 1:-1] - u[1:-1, 1:-1]).max() < 1e-12
    assert np.abs(vv[1:-1, 1:-1] - v[1:-1, 1:-1]).max() < 1e-12


def test_advection_by_zero_velocity_is_the_identity(rng):
    d0 = rng.uniform(0, 1, (18, 18))
    zero = np.zeros_like(d0)
    d = np.empty_like(d0)
    advect_walls(SCALAR, d, d0, zero, zero, 0.37 * 16)
    expected = d0.copy()
    set_bnd(SCALAR, expected)
    assert np.array_equal(d, expected)


def _blob(side, cx, cy, width=0.05):
    x = grid_coordinates(side)
    X, Y = np.meshgrid(x, x)
    return np.exp(-((X - cx) ** 2 + (Y - cy) ** 2) / (2 * width ** 2))


@pytest.mark.parametrize("cells", [(3.0, 2.0), (0.5, -1.25), (2.3, 0.7)], ids=["integer", "half", "fraction"])
def test_uniform_velocity_translates_a_blob_by_u_dt(cells):
    side, dt = 64, 0.1
    ux, uy = cells[0] / (side * dt), cells[1] / (side * dt)  # so that u*dt is `cells` cells
    d0 = _blob(side, 0.45, 0.5)
    d = np.empty_like(d0)
    advect_walls(SCALAR, d, d0, np.full_like(d0, ux), np.full_like(d0, uy), dt * side)
    exact = _blob(side, 0.45 + ux * dt, 0.5 + uy * dt)
    h, width = 1.0 / side, 0.05  # the blob is ~1e-17 at the walls, so clamped traces do not matter
    # linear interpolation error bound per axis: h^2/8 * max|f''| with max|f''| = 1/width^2
    bound = 2 * (h * h / 8) / width ** 2
    error = np.abs(d[1:-1, 1:-1] - exact[1:-1, 1:-1]).max()
    assert error <= bound
    if float(cells[0]).is_integer() and float(cells[1]).is_integer():
        assert error < 1e-12  # an integer-cell shift is exact
    # the blob's centroid moves by exactly u*dt (bilinear interpolation preserves first moments)
    x = grid_coordinates(side)[1:-1]
    mass0, mass = d0[1:-1, 1:-1].sum(), d[1:-1, 1:-1].sum()
    cx0 = (d0[1:-1, 1:-1] * x[None, :]).sum() / mass0
    cx = (d[1:-1, 1:-1] * x[None, :]).sum() / mass
    assert cx - cx0 == pytest.approx(ux * dt, abs=1e-9)


# -- the wavefront schedule (issue 16) --------------------------------------------------------
def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and np.array_equal(a.view(np.uint8), b.view(np.uint8))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_the_wavefront_is_the_plain_loop_bit_for_bit(dtype):
    """Every boundary code, sides 1 and 2, odd and non-power-of-two sides, 1..40 sweeps (groups
    of five or ten and the remainders), from a random guess (a warm start) and from its own ghosts:
    every cell of the result, ghosts and corners included, has the plain loop's bits, on the
    wavefront, the skewed one and the ten-wide one (the multi-row steps carry the left neighbour
    in a register)."""
    from fluidsim.kernels.gauss_seidel import (SKEW, gauss_seidel_wavefront, gauss_seidel_wavefront10,
                                               gauss_seidel_wavefront_skewed)

    rng = np.random.default_rng(16)
    assert 4 * SKEW < 33  # sides 33 and up run the skewed rows, those below the plain five rows
    for side in (1, 2, 3, 7, 10, 33, 48, 100):
        for b in range(10):
            for iterations in range(0, 41) if side in (7, 33) else (0, 1, 4, 5, 6, 10, 11, 23):
                x = rng.standard_normal((side + 2, side + 2)).astype(dtype)
                x0 = rng.standard_normal((side + 2, side + 2)).astype(dtype)
                a = dtype(rng.uniform(0.05, 20.0))
                c = dtype(1.0 / (1.0 + 4.0 * a))
                plain, wave, skewed, wide = x.copy(), x.copy(), x.copy(), x.copy()
                gauss_seidel(np.int64(b), plain, x0, a, c, iterations)
                gauss_seidel_wavefront(np.int64(b), wave, x0, a, c, iterations)
                gauss_seidel_wavefront_skewed(np.int64(b), skewed, x0, a, c, iterations)
                gauss_seidel_wavefront10(np.int64(b), wide, x0, a, c, iterations)
                assert _same_bits(plain, wave) and _same_bits(plain, skewed), (side, b, iterations)
                assert _same_bits(plain, wide), (side, b, iterations)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_the_masked_wavefront_is_the_masked_loop_bit_for_bit(dtype):
    """The same with solid cells (a fifth of the cells, anywhere but the box's walls): the solids'
    ghosts, set after each sweep in the plain loop, are set row by row behind the wavefront."""
    from fluidsim.kernels.gauss_seidel import gauss_seidel_masked, gauss_seidel_masked_wavefront

    rng = np.random.default_rng(61)
    for side in (1, 2, 5, 13, 16, 31):
        for b in range(10):
            for iterations in (1, 2, 5, 6, 11, 20):
                solid = rng.random((side + 2, side + 2)) < 0.2
                solid[0, :] = solid[-1, :] = solid[:, 0] = solid[:, -1] = False
                fluid = ~solid
                fluid[0, :] = fluid[-1, :] = fluid[:, 0] = fluid[:, -1] = False
                solids = np.argwhere(solid).astype(np.int64)
                start = np.searchsorted(solids[:, 0], np.arange(side + 3)).astype(np.int64)
                x = rng.standard_normal((side + 2, side + 2)).astype(dtype)
                x0 = rng.standard_normal((side + 2, side + 2)).astype(dtype)
                a = dtype(rng.uniform(0.05, 20.0))
                c = dtype(1.0 / (1.0 + 4.0 * a))
                plain, wave = x.copy(), x.copy()
                gauss_seidel_masked(np.int64(b), plain, x0, a, c, iterations, fluid, solids)
                gauss_seidel_masked_wavefront(np.int64(b), wave, x0, a, c, iterations, fluid, solids, start)
                assert _same_bits(plain, wave), (side, b, iterations)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_the_pipelined_wavefront_is_the_plain_loop_bit_for_bit(dtype, two_threads):
    """The wavefront's groups pipelined over 2 and 3 stages (threads handing rows on through
    progress counters), and its serial twin (the stages one after another): the plain loop's
    bits, ghosts and corners included, for every boundary code and sweep count; more groups
    than stages run in rounds."""
    from fluidsim.kernels.gauss_seidel import gauss_seidel_wavefront_threaded, wavefront_progress

    rng = np.random.default_rng(4)
    for side in (1, 2, 3, 7, 10, 33):
        for b in range(10):
            for iterations in (0, 1, 5, 6, 10, 11, 15, 23, 40):
                x = rng.standard_normal((side + 2, side + 2)).astype(dtype)
                x0 = rng.standard_normal((side + 2, side + 2)).astype(dtype)
                a = dtype(rng.uniform(0.05, 20.0))
                c = dtype(1.0 / (1.0 + 4.0 * a))
                plain = x.copy()
                gauss_seidel(np.int64(b), plain, x0, a, c, iterations)
                for stages in (2, 3):
                    for kernel in (gauss_seidel_wavefront_threaded, gauss_seidel_wavefront_threaded.serial):
                        wave = x.copy()
                        kernel(np.int64(b), wave, x0, a, c, iterations, wavefront_progress(stages))
                        assert _same_bits(plain, wave), (side, b, iterations, stages)


def test_threaded_advection_divergence_and_gradient_are_the_serial_bits(rng, two_threads):
    """advect_walls, divergence and subtract_gradient with their rows in 1-5 blocks (more blocks
    than threads included): the serial kernels' bits."""
    from fluidsim.kernels.advection import advect_walls_threaded
    from fluidsim.kernels.projection import (divergence, divergence_threaded, subtract_gradient,
                                       subtract_gradient_threaded)

    for dtype in (np.float32, np.float64):
        shape = (35, 35)
        d0, u, v, p = (rng.standard_normal(shape).astype(dtype) for _ in range(4))
        for blocks in (1, 2, 3, 5):
            for b in (0, 1, 2, 3, 4):
                serial, threaded = np.zeros(shape, dtype), np.zeros(shape, dtype)
                advect_walls(np.int64(b), serial, d0, u, v, dtype(3.3))
                advect_walls_threaded(np.int64(b), threaded, d0, u, v, dtype(3.3), blocks)
                assert _same_bits(serial, threaded)
            outs = [[np.zeros(shape, dtype), np.zeros(shape, dtype)] for _ in range(2)]
            divergence(u, v, *outs[0], dtype(0.5 / 33))
            divergence_threaded(u, v, *outs[1], dtype(0.5 / 33), blocks)
            assert all(_same_bits(a, b) for a, b in zip(*outs))
            pairs = [[u.copy(), v.copy()] for _ in range(2)]
            subtract_gradient(*pairs[0], p, dtype(16.5), np.int64(1), np.int64(2))
            subtract_gradient_threaded(*pairs[1], p, dtype(16.5), np.int64(1), np.int64(2), blocks)
            assert all(_same_bits(a, b) for a, b in zip(*pairs))


@pytest.mark.parametrize("scene, solver", [
    ("random", {"linear_solver": "gauss-seidel", "warm_start": False, "advection": "linear"}),  # the essay's frame
    ("cavity", {"linear_solver": "gauss-seidel", "iterations": 23}),
    ("obstacle", {}),  # masked solves, a channel's inflow and outflow
    ("plume", {"linear_solver": "multigrid", "cycles": 2}),  # the lexicographic smoother
    ("taylor_green", {"linear_solver": "gauss-seidel"}),  # periodic: the plain loop either way
])
def test_a_solver_frame_is_the_same_on_either_schedule(scene, solver, two_threads):
    from fluidsim.config import validate
    from fluidsim.runner.frames import build_solver

    states = {}
    for schedule, threads in (("plain", 1), ("wavefront", 1), ("wavefront", 2), ("skewed", 1), ("wavefront10", 1)):
        cfg = validate({"name": "w", "algorithm": "eulerian", "scene": scene, "n": 37 * 37 if scene != "plume" else 48 * 48,
                        "dt": 0.02, "solver": {"ordering": "lexicographic", "schedule": schedule, **solver}})
        state = build_solver(cfg, threads=threads)
        for _ in range(4):
            state.step(cfg.dt)
        states[schedule, threads] = [getattr(state, k).copy() for k in ("d", "u", "v")]
    for plain, wave, pipelined, skewed, wide in zip(states["plain", 1], states["wavefront", 1], states["wavefront", 2],
                                                    states["skewed", 1], states["wavefront10", 1]):  # 2: pipelined
        assert _same_bits(plain, wave) and _same_bits(plain, pipelined) and _same_bits(plain, skewed)
        assert _same_bits(plain, wide)


def test_the_periodic_boundary_wraps_every_ghost_to_the_opposite_side():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((10, 10))
    set_bnd(np.int64(PERIODIC), x)
    inner = x[1:-1, 1:-1]
    assert np.array_equal(x[0, 1:-1], inner[-1]) and np.array_equal(x[-1, 1:-1], inner[0])
    assert np.array_equal(x[1:-1, 0], inner[:, -1]) and np.array_equal(x[1:-1, -1], inner[:, 0])
    assert (x[0, 0], x[0, -1], x[-1, 0], x[-1, -1]) == (inner[-1, -1], inner[-1, 0], inner[0, -1], inner[0, 0])
