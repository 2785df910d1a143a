"""Semi-Lagrangian advection (Stam 1999, "Stable Fluids"; Stam 2003 ``advect``).

Each fluid cell centre is traced back one step through (u, v); the value there is the
bilinear interpolation of the four surrounding cells of d0. The back-traced point is
clamped to [0.5, n + 0.5] in cell units, so the trace never leaves the boundary layer (in a
periodic box, b = PERIODIC, it is wrapped into [0.5, n + 0.5) instead, the ghosts holding the
opposite side). Every new value is a convex combination of old ones: no new extremum can
appear, for any dt.

``advect_maccormack`` is the MacCormack correction of Selle, Fedkiw, Kim, Liu & Rossignac
(2008, "An unconditionally stable MacCormack method", J. Sci. Comput. 35): the semi-Lagrangian
step forward, the same step backward from its result, half the round trip's error added back
(second order in space and time where the field is smooth), then clamped to the extremes of
the four cells the forward step interpolated, so the maximum principle still holds.
"""
import numpy as np
from numba import prange

from ._jit import jit, jit_exact, jit_inline, jit_parallel
from .boundaries import apply_solids, set_bnd
from .periodic import wrap_into


@jit_inline
def clamp_trace(x, y, half, upper):
    """A back-traced point (cell units, 1-based with ghost cells at 0 and n+1) clamped to
    [0.5, n + 0.5]. Written as comparisons so that a NaN trace also lands in range: a non-finite
    velocity must never index outside the array (bounds checks are off)."""
    if not x >= half:
        x = half
    if x > upper:
        x = upper
    if not y >= half:
        y = half
    if y > upper:
        y = upper
    return x, y


@jit
def wrap_trace(x, y, half, side):
    """A traced point wrapped into [0.5, n + 0.5) in cell units (a periodic box of side n); a
    non-finite point lands at 0.5 (bounds checks are off)."""
    return wrap_into(x - half, side) + half, wrap_into(y - half, side) + half


@jit_inline
def backtrace_weights(x, y, half, upper, one):
    """Clamp a back-traced point to [0.5, n + 0.5] (``clamp_trace``) and return its lower-left
    cell and bilinear weights (i0, j0, s0, s1, t0, t1). The cell's indices are unsigned: the
    clamp makes them 0..n, and numba wraps a signed index that might be negative (a shift, a
    mask and an add for each of the four loads a sample makes, a fifth of the back-trace's
    instructions); add ``ONE`` to them, not 1, since uint64 + int64 types as float64."""
    x, y = clamp_trace(x, y, half, upper)
    x_floor = np.floor(x)
    y_floor = np.floor(y)
    s1 = x - x_floor
    t1 = y - y_floor
    return np.uint64(int(x_floor)), np.uint64(int(y_floor)), one - s1, s1, one - t1, t1


ONE = np.uint64(1)
"""1 as the unsigned cell indices of backtrace_weights take it."""


@jit_exact
def bilinear(d0, j0, i0, s0, s1, t0, t1):
    """d0 between cells (i0, j0) and (i0 + 1, j0 + 1) with weights s (x) and t (y), rounded as
    written: each sum here offers two products to fuse, and with contraction LLVM chose by the
    loop around it, so advect_walls and its threaded row blocks differed by an ulp (flags.EXACT_FLAGS;
    the cost, measured: docs/testing.md)."""
    return s0 * (t0 * d0[j0, i0] + t1 * d0[j0 + ONE, i0]) + s1 * (t0 * d0[j0, i0 + ONE] + t1 * d0[j0 + ONE, i0 + ONE])


@jit_inline
def sample_back(d0, u, v, j, i, fj, fi, dt0, half, upper, one):
    """d0 bilinearly interpolated at the point cell (i, j)'s centre came from one step ago."""
    i0, j0, s0, s1, t0, t1 = backtrace_weights(fi - dt0 * u[j, i], fj - dt0 * v[j, i], half, upper, one)
    return bilinear(d0, j0, i0, s0, s1, t0, t1)


@jit
def sample_wrapped(d0, u, v, j, i, fj, fi, dt0, half, side, one):
    """sample_back in a periodic box: the traced point wrapped instead of clamped."""
    x, y = wrap_trace(fi - dt0 * u[j, i], fj - dt0 * v[j, i], half, side)
    i0, j0, s0, s1, t0, t1 = backtrace_weights(x, y, half, side + half, one)
    return bilinear(d0, j0, i0, s0, s1, t0, t1)


@jit
def advect_walls(b, d, d0, u, v, dt0):
    """d = d0 carried along (u, v) for one step in a box with walls (b != PERIODIC), the trace
    clamped to [0.5, n + 0.5]; dt0 = dt * n (cells per unit speed per step).

    d, d0, u, v: (n+2, n+2); d is written (boundary via set_bnd(b, d)); d0, u, v read only.
    Arithmetic stays in the arrays' dtype (``ftype``): ``int - float32`` would promote to
    float64 and make a float32 advection compute, convert and run at half vector width. The
    periodic box has its own kernel, ``advect_wrapped``, so a box with walls never compiles
    the periodic trace (a solver knows its box).
    """
    n = d.shape[0] - 2
    ftype = d0.dtype.type
    half = ftype(0.5)
    one = ftype(1.0)
    upper = ftype(n) + half
    for j in range(1, n + 1):
        fj = ftype(j)
        for i in range(1, n + 1):
            d[j, i] = sample_back(d0, u, v, j, i, fj, ftype(i), dt0, half, upper, one)
    set_bnd(b, d)


@jit
def _advect_rows(d, d0, u, v, dt0, j0, j1):
    """advect_walls' rows j0 <= j < j1 (no ghosts), for the threaded kernel: advect_walls keeps
    its loop inline, so that one thread compiles no extra kernel."""
    n = d.shape[0] - 2
    ftype = d0.dtype.type
    half = ftype(0.5)
    one = ftype(1.0)
    upper = ftype(n) + half
    for j in range(j0, j1):
        fj = ftype(j)
        for i in range(1, n + 1):
            d[j, i] = sample_back(d0, u, v, j, i, fj, ftype(i), dt0, half, upper, one)


@jit_parallel
def advect_walls_threaded(b, d, d0, u, v, dt0, blocks):
    """advect_walls, bit for bit, its rows in ``blocks`` blocks over the threads (every cell's
    trace reads d0, u, v only)."""
    n = d.shape[0] - 2
    blocks = max(1, min(blocks, n))
    for t in prange(blocks):
        _advect_rows(d, d0, u, v, dt0, 1 + t * n // blocks, 1 + (t + 1) * n // blocks)
    set_bnd(b, d)


@jit
def advect_wrapped(b, d, d0, u, v, dt0):
    """``advect_walls`` in a periodic box (b = PERIODIC): the trace wrapped into [0.5, n + 0.5)."""
    n = d.shape[0] - 2
    ftype = d0.dtype.type
    half = ftype(0.5)
    one = ftype(1.0)
    side = ftype(n)
    for j in range(1, n + 1):
        fj = ftype(j)
        for i in range(1, n + 1):
            d[j, i] = sample_wrapped(d0, u, v, j, i, fj, ftype(i), dt0, half, side, one)
    set_bnd(b, d)


@jit
def advect_maccormack(b, d, d0, u, v, dt0, back, wrapped=None):
    """d = d0 carried along (u, v) by the limited MacCormack scheme (Selle et al. 2008); ``back``
    is scratch of d's shape. Forward: d = A(d0) (``advect_walls`` or ``advect_wrapped``). Backward: back = A(d) along
    (-u, -v). Corrected: d + (d0 - back) / 2, clamped to [min, max] of the four cells of d0 the
    forward step interpolated (a convex combination's range: no new extremum, for any dt).

    ``wrapped``: None in a box with walls, True in a periodic box (b = PERIODIC). It is a type,
    not a value, to numba: a box with walls compiles no periodic trace (0.4 s of a cold frame).
    """
    if wrapped is None:
        advect_walls(b, d, d0, u, v, dt0)
        advect_walls(b, back, d, u, v, -dt0)
    else:
        advect_wrapped(b, d, d0, u, v, dt0)
        advect_wrapped(b, back, d, u, v, -dt0)
    n = d.shape[0] - 2
    ftype = d0.dtype.type
    half = ftype(0.5)
    one = ftype(1.0)
    corr = ftype(0.5)
    upper = ftype(n) + half
    side = ftype(n)
    for j in range(1, n + 1):
        fj = ftype(j)
        for i in range(1, n + 1):
            x = ftype(i) - dt0 * u[j, i]
            y = fj - dt0 * v[j, i]
            if wrapped is not None:
                x, y = wrap_trace(x, y, half, side)
            i0, j0, _, _, _, _ = backtrace_weights(x, y, half, upper, one)
            a, c = d0[j0, i0], d0[j0 + ONE, i0]
            e, f = d0[j0, i0 + ONE], d0[j0 + ONE, i0 + ONE]
            low = min(min(a, c), min(e, f))
            high = max(max(a, c), max(e, f))
            value = d[j, i] + corr * (d0[j, i] - back[j, i])
            if value < low:
                value = low
            if value > high:
                value = high
            d[j, i] = value
    set_bnd(b, d)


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
