"""The projection of Stam's stable fluids on an (n+2) x (n+2) cell-centred grid.

The grid's layout, the dtype rule and the references: fluidsim.kernels.boundaries.

``divergence`` is its first half (the right-hand side of the pressure solve), ``subtract_gradient``
its last (the pressure's gradient taken from the velocity); the pressure solve between them is
fluidsim.kernels.gauss_seidel's or multigrid's. ``max_abs_divergence`` is the diagnostic.
The masked kernels model obstacles (``fluid``, ``solids``, ``solid_start``: fluidsim.kernels.boundaries).
"""
import numpy as np
from numba import prange

from ._jit import jit, jit_parallel
from .boundaries import SCALAR, apply_solids, set_bnd


@jit
def divergence(u, v, div, p, half_h):
    """First half of Stam's project: div = -h/2 (du/dx + dv/dy) by central differences, p = 0.

    half_h is 0.5 / n in the state's dtype. div and p are overwritten (boundaries set too).
    """
    n = u.shape[0] - 2
    for j in range(1, n + 1):
        for i in range(1, n + 1):
            div[j, i] = -half_h * (u[j, i + 1] - u[j, i - 1] + v[j + 1, i] - v[j - 1, i])
            p[j, i] = 0.0
    set_bnd(np.int64(SCALAR), div)  # np.int64: a global would compile a Literal[int] variant
    set_bnd(np.int64(SCALAR), p)


@jit
def _divergence_rows(u, v, div, p, half_h, j0, j1):
    """divergence's rows j0 <= j < j1 (no ghosts), for the threaded kernel: the serial one keeps
    its loop inline, so that one thread compiles no extra kernel."""
    n = u.shape[0] - 2
    for j in range(j0, j1):
        for i in range(1, n + 1):
            div[j, i] = -half_h * (u[j, i + 1] - u[j, i - 1] + v[j + 1, i] - v[j - 1, i])
            p[j, i] = 0.0


@jit_parallel
def divergence_threaded(u, v, div, p, half_h, blocks):
    """divergence, bit for bit, its rows in ``blocks`` blocks over the threads."""
    n = u.shape[0] - 2
    blocks = max(1, min(blocks, n))
    for t in prange(blocks):
        _divergence_rows(u, v, div, p, half_h, 1 + t * n // blocks, 1 + (t + 1) * n // blocks)
    set_bnd(np.int64(SCALAR), div)
    set_bnd(np.int64(SCALAR), p)


@jit
def subtract_gradient(u, v, p, half_n, bx, by):
    """Last half of Stam's project: (u, v) -= grad p by central differences; walls reset
    (set_bnd with bx for u, by for v).

    half_n is 0.5 * n in the state's dtype.
    """
    n = u.shape[0] - 2
    for j in range(1, n + 1):
        for i in range(1, n + 1):
            u[j, i] -= half_n * (p[j, i + 1] - p[j, i - 1])
            v[j, i] -= half_n * (p[j + 1, i] - p[j - 1, i])
    set_bnd(bx, u)
    set_bnd(by, v)


@jit
def _subtract_rows(u, v, p, half_n, j0, j1):
    """subtract_gradient's rows j0 <= j < j1 (no ghosts), for the threaded kernel (as
    _divergence_rows)."""
    n = u.shape[0] - 2
    for j in range(j0, j1):
        for i in range(1, n + 1):
            u[j, i] -= half_n * (p[j, i + 1] - p[j, i - 1])
            v[j, i] -= half_n * (p[j + 1, i] - p[j - 1, i])


@jit_parallel
def subtract_gradient_threaded(u, v, p, half_n, bx, by, blocks):
    """subtract_gradient, bit for bit, its rows in ``blocks`` blocks over the threads."""
    n = u.shape[0] - 2
    blocks = max(1, min(blocks, n))
    for t in prange(blocks):
        _subtract_rows(u, v, p, half_n, 1 + t * n // blocks, 1 + (t + 1) * n // blocks)
    set_bnd(bx, u)
    set_bnd(by, v)


@jit
def divergence_masked(u, v, div, p, half_h, fluid, solids):
    """divergence over fluid cells (zero in solids), p = 0; walls and ghosts set."""
    n = u.shape[0] - 2
    for j in range(1, n + 1):
        for i in range(1, n + 1):
            div[j, i] = -half_h * (u[j, i + 1] - u[j, i - 1] + v[j + 1, i] - v[j - 1, i]) if fluid[j, i] else 0.0
            p[j, i] = 0.0
    scalar = np.int64(SCALAR)
    set_bnd(scalar, div)
    set_bnd(scalar, p)
    apply_solids(scalar, div, fluid, solids)


@jit
def subtract_gradient_masked(u, v, p, half_n, bx, by, fluid, solids):
    """subtract_gradient on fluid cells; walls (bx, by) and the solids' no-flux ghosts."""
    n = u.shape[0] - 2
    for j in range(1, n + 1):
        for i in range(1, n + 1):
            if fluid[j, i]:
                u[j, i] -= half_n * (p[j, i + 1] - p[j, i - 1])
                v[j, i] -= half_n * (p[j + 1, i] - p[j - 1, i])
    set_bnd(bx, u)
    set_bnd(by, v)
    apply_solids(bx, u, fluid, solids)
    apply_solids(by, v, fluid, solids)


@jit
def max_abs_divergence(u, v, margin=0):
    """max over fluid cells of |du/dx + dv/dy| by central differences, in 1/time (h = 1/n);
    ``margin`` > 0 leaves out the cells within that many cells of a wall (the core's divergence)."""
    n = u.shape[0] - 2
    worst = 0.0
    for j in range(1 + margin, n + 1 - margin):
        for i in range(1 + margin, n + 1 - margin):
            d = abs(0.5 * n * (np.float64(u[j, i + 1]) - u[j, i - 1] + np.float64(v[j + 1, i]) - v[j - 1, i]))
            if d > worst:
                worst = d
    return worst
