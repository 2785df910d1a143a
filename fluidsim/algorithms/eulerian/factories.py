"""Which kernels the uniform grid calls: one small factory per stage, each returning the function
a stage calls, from the parameters, the scene's requirements and the thread count (PyMPDATA's
``make_upwind(options)`` pattern). Every function a factory returns has the signature of the
plain kernel it stands for, so the solver's stages never branch on a setting.

Precedence, where settings meet: obstacles (``mask``) take the masked kernels, which model walls
inside the box with lexicographic sweeps and Stam's back-trace only (the config's rules refuse
the rest); else MacCormack's back-trace where chosen; else the threaded twin of a kernel where
there are 2+ threads (the same bits); else the plain kernel. A box with walls never compiles the
periodic back-trace, nor a periodic box the walls'.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from ...kernels import multigrid as mg
from ...kernels.advection import advect_maccormack, advect_masked, advect_walls, advect_walls_threaded, advect_wrapped
from ...kernels.boundaries import HOMOGENEOUS
from ...kernels.gauss_seidel import (gauss_seidel, gauss_seidel_masked, gauss_seidel_masked_wavefront, gauss_seidel_rb,
                                     gauss_seidel_rb_parallel, gauss_seidel_wavefront, gauss_seidel_wavefront10,
                                     gauss_seidel_wavefront_skewed,
                                     gauss_seidel_wavefront_threaded, wavefront_progress)
from ...kernels.projection import (divergence, divergence_masked, divergence_threaded, subtract_gradient,
                                   subtract_gradient_masked, subtract_gradient_threaded)
from ...registry import Requirements
from ..stam import run_cycles


class Mask(NamedTuple):
    """The obstacles of a grid: ``fluid`` (n+2, n+2) bool, ``solids`` (m, 2) int64 rows (j, i) in
    row order, ``start`` (n+3,) int64, row j's solids at ``solids[start[j]:start[j+1]]``."""

    fluid: np.ndarray
    solids: np.ndarray
    start: np.ndarray


def make_sweeps(params, threads: int, mask: Mask | None) -> Callable:
    """``(b, x, x0, a, c_recip, iterations)``: Gauss-Seidel sweeps in the configured order and
    schedule (multigrid's smoother, or the whole solve)."""
    skewed = params.schedule == "skewed"
    wide = params.schedule == "wavefront10"
    wavefront = params.schedule == "wavefront" or skewed or wide  # masked or threaded: the wavefront
    if mask is not None:
        fluid, solids, start = mask
        if wavefront:
            return lambda b, x, x0, a, c, it: gauss_seidel_masked_wavefront(b, x, x0, a, c, it, fluid, solids, start)
        return lambda b, x, x0, a, c, it: gauss_seidel_masked(b, x, x0, a, c, it, fluid, solids)
    if params.ordering == "lexicographic":
        if wavefront and threads > 1:  # the groups pipelined over the threads, the same bits
            progress = wavefront_progress(int(threads))
            return lambda b, x, x0, a, c, it: gauss_seidel_wavefront_threaded(b, x, x0, a, c, it, progress)
        if skewed:
            return gauss_seidel_wavefront_skewed
        if wide:
            return gauss_seidel_wavefront10
        return gauss_seidel_wavefront if wavefront else gauss_seidel
    if threads > 1:
        blocks = int(threads)
        return lambda b, x, x0, a, c, it: gauss_seidel_rb_parallel(b, x, x0, a, c, it, blocks)
    return gauss_seidel_rb


class VCycles:
    """``cycles`` V(2,2)-cycles for (k + 4a) x - a sum = rhs, with the signature of a Gauss-Seidel
    solve (``iterations`` unused; k is 1 for diffusion, 0 for the pressure): ``smooth`` sweeps
    before and after each coarse correction and on the coarsest grid, the grid halving while its
    side is even and above 4. With a ``tolerance``, the cycles stop once the largest residual,
    checked before each, is at most tolerance x the largest right-hand side."""

    PRE, POST, COARSEST = 2, 2, 30
    """Gauss-Seidel sweeps before and after each coarse correction, and on the coarsest grid."""

    def __init__(self, smooth: Callable, side: int, dtype: np.dtype, cycles: int, tolerance: float | None = None):
        self.smooth, self.cycles, self.ftype = smooth, int(cycles), np.dtype(dtype).type
        self.tolerance = tolerance
        self.last_residuals: list[float] = []  # with a tolerance: the largest residual before each cycle and after
        self.levels = []  # (x, rhs) of each coarser grid, while the side halves evenly
        size = side
        while size % 2 == 0 and size > 4:
            size //= 2
            self.levels.append((np.zeros((size + 2, size + 2), dtype), np.zeros((size + 2, size + 2), dtype)))

    def __call__(self, b, x, rhs, a, c_recip, iterations) -> None:
        k = float(np.rint(1.0 / float(c_recip) - 4.0 * float(a)))
        f = self.ftype
        limit = None if self.tolerance is None else self.tolerance * float(np.abs(rhs[1:-1, 1:-1]).max())
        self.last_residuals = run_cycles(self.cycles, limit, lambda: self._vcycle(np.int64(b), x, rhs, float(a), k, 0),
                                         lambda: mg.residual_norm(x, rhs, f(a), f(k + 4.0 * float(a))))

    def _vcycle(self, b, x, rhs, a: float, k: float, level: int) -> None:
        f = self.ftype
        diag = k + 4.0 * a
        if level == len(self.levels):
            self.smooth(b, x, rhs, f(a), f(1.0 / diag), self.COARSEST)
            return
        self.smooth(b, x, rhs, f(a), f(1.0 / diag), self.PRE)
        coarse_x, coarse_rhs = self.levels[level]
        correction = np.int64(HOMOGENEOUS[int(b)])
        mg.restrict_residual(correction, x, rhs, f(a), f(diag), coarse_rhs, coarse_x)
        self._vcycle(correction, coarse_x, coarse_rhs, a / 4.0, k, level + 1)
        mg.prolong_add(b, coarse_x, x)
        self.smooth(b, x, rhs, f(a), f(1.0 / diag), self.POST)


def make_solve(params, sweeps: Callable, side: int, dtype: np.dtype) -> Callable:
    """``(b, x, x0, a, c_recip, iterations)``: every linear solve (diffusion, pressure): multigrid's
    V-cycles smoothed by ``sweeps``, or ``sweeps`` alone (``iterations`` of them)."""
    if params.linear_solver == "multigrid":
        return VCycles(sweeps, side, dtype, params.cycles, params.tolerance)
    return sweeps


def make_advect(params, requires: Requirements, threads: int, mask: Mask | None, back: np.ndarray | None) -> Callable:
    """``(b, d, d0, u, v, dt0)``: the back-trace. ``back`` is MacCormack's scratch (its
    backward trace), None for Stam's."""
    if mask is not None:
        fluid, solids, _ = mask
        return lambda b, d, d0, u, v, dt0: advect_masked(b, d, d0, u, v, dt0, fluid, solids)
    if params.advection == "maccormack":
        wrapped = True if requires.periodic else None
        return lambda b, d, d0, u, v, dt0: advect_maccormack(b, d, d0, u, v, dt0, back, wrapped)
    if requires.periodic:
        return advect_wrapped
    if threads > 1:  # rows in blocks over the threads, the same bits
        blocks = int(threads)
        return lambda b, d, d0, u, v, dt0: advect_walls_threaded(b, d, d0, u, v, dt0, blocks)
    return advect_walls


def make_divergence(threads: int, mask: Mask | None) -> Callable:
    """``(u, v, div, p, half_h)``: the projection's first half (p zeroed)."""
    if mask is not None:
        fluid, solids, _ = mask
        return lambda u, v, div, p, h: divergence_masked(u, v, div, p, h, fluid, solids)
    if threads > 1:
        blocks = int(threads)
        return lambda u, v, div, p, h: divergence_threaded(u, v, div, p, h, blocks)
    return divergence


def make_subtract(threads: int, mask: Mask | None) -> Callable:
    """``(u, v, p, half_n, bx, by)``: the projection's last half (the pressure gradient subtracted)."""
    if mask is not None:
        fluid, solids, _ = mask
        return lambda u, v, p, h, bx, by: subtract_gradient_masked(u, v, p, h, bx, by, fluid, solids)
    if threads > 1:
        blocks = int(threads)
        return lambda u, v, p, h, bx, by: subtract_gradient_threaded(u, v, p, h, bx, by, blocks)
    return subtract_gradient
