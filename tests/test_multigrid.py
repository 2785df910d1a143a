"""fluidsim.kernels.multigrid: V-cycles on the uniform grid."""
import numpy as np
import pytest

from fluidsim.config import validate
from fluidsim.runner.frames import build_solver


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
        solver._solve._vcycle(np.int64(0), x, rhs, a, k, 0)  # the V-cycles make_solve chose
        norms.append(residual_norm(x, rhs, a, k + 4 * a))
    factors = np.array(norms[1:]) / np.array(norms[:-1])
    assert factors.max() < 0.35 and np.ptp(factors) < 0.3  # measured 0.04-0.3: steady, about tenfold
    assert norms[-1] < 1e-4 * norms[0]


def test_multigrid_solves_what_gauss_seidel_converges_to():
    side = 32
    rng = np.random.default_rng(1)
    rhs = np.zeros((side + 2, side + 2))
    rhs[1:-1, 1:-1] = rng.standard_normal((side, side))
    from fluidsim.kernels.gauss_seidel import gauss_seidel

    a = 3.0
    reference = np.zeros_like(rhs)
    gauss_seidel(np.int64(1), reference, rhs, a, 1.0 / (1.0 + 4.0 * a), 3000)
    x = np.zeros_like(rhs)
    poisson(side, cycles=12)._solve(np.int64(1), x, rhs, a, 1.0 / (1.0 + 4.0 * a), 0)
    assert np.abs(x - reference).max() < 1e-10 * np.abs(reference).max()
