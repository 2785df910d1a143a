"""Solid obstacles on the uniform grid: masked cells that act as internal walls.

A solid cell is never updated as fluid. After every sweep (where Stam's code calls set_bnd),
each solid cell takes a ghost value from its fluid neighbours, as the box's boundary cells do:
a scalar copies their mean (no flux through the wall: pressure and density see a Neumann
wall); a velocity component is the negated mean of the fluid neighbours along its own axis, so
the wall value of the normal velocity is zero, or where there is none along that axis the negated
mean of the others (no slip). These kernels run only where a scene has obstacles; the essay's
kernels are untouched.

``fluid``: (n+2, n+2) bool, True where fluid; ``solids``: (m, 2) int64 rows (j, i) of solid cells,
in row order; ``solid_start``: (n+3,) int64, row j's solids at ``solids[solid_start[j]:solid_start[j+1]]``.
"""
import numpy as np

from ._jit import jit
from .advection import sample_back
from .grid import CHANNEL_P, CHANNEL_X, LID_X, PERIODIC, SCALAR, SWEEP_GROUP, X_COMPONENT, set_bnd, set_corners, wall_ghosts


@jit
def apply_solids(b, x, fluid, solids):
    """Ghost values of the solid cells (grid.py's codes: SCALAR or CHANNEL_P a scalar; X_COMPONENT,
    LID_X or CHANNEL_X the x velocity; the others the y velocity)."""
    zero = x.dtype.type(0.0)
    for k in range(solids.shape[0]):
        j, i = solids[k, 0], solids[k, 1]
        along_x, nx, along_y, ny = zero, 0, zero, 0
        for di in (-1, 1):
            if fluid[j, i + di]:
                along_x += x[j, i + di]
                nx += 1
        for dj in (-1, 1):
            if fluid[j + dj, i]:
                along_y += x[j + dj, i]
                ny += 1
        if b == SCALAR or b == CHANNEL_P:
            x[j, i] = (along_x + along_y) / (nx + ny) if nx + ny > 0 else zero
        else:
            own, own_n, other, other_n = (along_x, nx, along_y, ny) if b == X_COMPONENT or b == LID_X or b == CHANNEL_X else \
                (along_y, ny, along_x, nx)
            if own_n > 0:
                x[j, i] = -own / own_n
            elif other_n > 0:
                x[j, i] = -other / other_n
            else:
                x[j, i] = zero


@jit
def gauss_seidel_masked(b, x, x0, a, c_recip, iterations, fluid, solids):
    """gauss_seidel on fluid cells only; after each sweep, the walls and the solids' ghosts."""
    n = x.shape[0] - 2
    for _ in range(iterations):
        for j in range(1, n + 1):
            for i in range(1, n + 1):
                if fluid[j, i]:
                    x[j, i] = (x0[j, i] + a * (x[j, i + 1] + x[j - 1, i] + x[j + 1, i] + x[j, i - 1])) * c_recip
        set_bnd(b, x)
        apply_solids(b, x, fluid, solids)


MASKED_STRIDE = 3
"""Rows between consecutive sweeps of a masked wavefront: a solid's ghost in row j reads rows
j - 1..j + 1 of the last sweep, and the next sweep first reads it from row j - 1."""


@jit
def _masked_row(x, x0, a, c_recip, fluid, j, n):
    for i in range(1, n + 1):
        if fluid[j, i]:
            x[j, i] = (x0[j, i] + a * (x[j, i + 1] + x[j - 1, i] + x[j + 1, i] + x[j, i - 1])) * c_recip


@jit
def _masked_rows5(x, x0, a, c_recip, fluid, j, n):
    """Rows j, j-3, ..., j-12 a sweep apart, cell i of each in turn; a solid cell keeps its
    value (a select, so the five chains stay free of branches)."""
    j1 = j - 3
    j2 = j - 6
    j3 = j - 9
    j4 = j - 12
    for i in range(1, n + 1):
        v = (x0[j, i] + a * (x[j, i + 1] + x[j - 1, i] + x[j + 1, i] + x[j, i - 1])) * c_recip
        x[j, i] = v if fluid[j, i] else x[j, i]
        v = (x0[j1, i] + a * (x[j1, i + 1] + x[j1 - 1, i] + x[j1 + 1, i] + x[j1, i - 1])) * c_recip
        x[j1, i] = v if fluid[j1, i] else x[j1, i]
        v = (x0[j2, i] + a * (x[j2, i + 1] + x[j2 - 1, i] + x[j2 + 1, i] + x[j2, i - 1])) * c_recip
        x[j2, i] = v if fluid[j2, i] else x[j2, i]
        v = (x0[j3, i] + a * (x[j3, i + 1] + x[j3 - 1, i] + x[j3 + 1, i] + x[j3, i - 1])) * c_recip
        x[j3, i] = v if fluid[j3, i] else x[j3, i]
        v = (x0[j4, i] + a * (x[j4, i + 1] + x[j4 - 1, i] + x[j4 + 1, i] + x[j4, i - 1])) * c_recip
        x[j4, i] = v if fluid[j4, i] else x[j4, i]


@jit
def gauss_seidel_masked_wavefront(b, x, x0, a, c_recip, iterations, fluid, solids, solid_start):
    """gauss_seidel_masked, bit for bit, as a wavefront (grid.gauss_seidel_wavefront's, with
    sweeps MASKED_STRIDE rows apart). As a sweep leaves row j it sets row j's wall ghosts (from
    row j's cells, its solids still the last sweep's, as set_bnd before apply_solids sees them),
    then the ghosts of row j - 1's solids, whose neighbours this sweep has now all passed (and of
    row n's at the last row)."""
    n = x.shape[0] - 2
    if b == PERIODIC:  # sweep by sweep, as gauss_seidel_masked
        for _ in range(iterations):
            for j in range(1, n + 1):
                _masked_row(x, x0, a, c_recip, fluid, j, n)
            set_bnd(b, x)
            apply_solids(b, x, fluid, solids)
        return
    if iterations <= 0:
        return
    done = 0
    while done < iterations:
        group = min(SWEEP_GROUP, iterations - done)
        for t in range(1, n + MASKED_STRIDE * (group - 1) + 1):
            first = max(0, (t - n + MASKED_STRIDE - 1) // MASKED_STRIDE)
            last = min(group - 1, (t - 1) // MASKED_STRIDE)
            if last - first + 1 == SWEEP_GROUP:
                _masked_rows5(x, x0, a, c_recip, fluid, t - MASKED_STRIDE * first, n)
            else:
                for k in range(first, last + 1):
                    _masked_row(x, x0, a, c_recip, fluid, t - MASKED_STRIDE * k, n)
            for k in range(first, last + 1):
                j = t - MASKED_STRIDE * k
                wall_ghosts(b, x, j, n)
                if j > 1:
                    apply_solids(b, x, fluid, solids[solid_start[j - 1]:solid_start[j]])
                if j == n:
                    apply_solids(b, x, fluid, solids[solid_start[n]:solid_start[n + 1]])
        done += group
    set_corners(x, n)


@jit
def advect_masked(b, d, d0, u, v, dt0, fluid, solids):
    """advect into fluid cells only (a back-trace into a solid reads its ghost), then ghosts."""
    n = d.shape[0] - 2
    ftype = d0.dtype.type
    half = ftype(0.5)
    one = ftype(1.0)
    upper = ftype(n) + half
    for j in range(1, n + 1):
        fj = ftype(j)
        for i in range(1, n + 1):
            if fluid[j, i]:
                d[j, i] = sample_back(d0, u, v, j, i, fj, ftype(i), dt0, half, upper, one)
    set_bnd(b, d)
    apply_solids(b, d, fluid, solids)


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
