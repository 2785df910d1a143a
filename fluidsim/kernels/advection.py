"""Semi-Lagrangian advection (Stam 1999, "Stable Fluids"; Stam 2003 ``advect``).

Each fluid cell centre is traced back one step through (u, v); the value there is the
bilinear interpolation of the four surrounding cells of d0. The back-traced point is
clamped to [0.5, n + 0.5] in cell units, so the trace never leaves the boundary layer.
Every new value is a convex combination of old ones: no new extremum can appear, for any dt.
"""
import numpy as np

from ._jit import jit
from .grid import set_bnd


@jit
def advect(b, d, d0, u, v, dt0):
    """d = d0 carried along (u, v) for one step; dt0 = dt * n (cells per unit speed per step).

    d, d0, u, v: (n+2, n+2); d is written (boundary via set_bnd(b, d)); d0, u, v read only.
    Arithmetic stays in the arrays' dtype (``ftype``): ``int - float32`` would promote to
    float64 and make a float32 advection compute, convert and run at half vector width.
    """
    n = d.shape[0] - 2
    ftype = d0.dtype.type
    half = ftype(0.5)
    one = ftype(1.0)
    upper = ftype(n) + half
    for j in range(1, n + 1):
        fj = ftype(j)
        for i in range(1, n + 1):
            x = ftype(i) - dt0 * u[j, i]
            y = fj - dt0 * v[j, i]
            # Written as comparisons so that a NaN trace also lands in range: a non-finite
            # velocity must never index outside the array (bounds checks are off).
            if not x >= half:
                x = half
            if x > upper:
                x = upper
            if not y >= half:
                y = half
            if y > upper:
                y = upper
            x_floor = np.floor(x)
            y_floor = np.floor(y)
            i0 = int(x_floor)
            j0 = int(y_floor)
            s1 = x - x_floor
            s0 = one - s1
            t1 = y - y_floor
            t0 = one - t1
            d[j, i] = (s0 * (t0 * d0[j0, i0] + t1 * d0[j0 + 1, i0])
                       + s1 * (t0 * d0[j0, i0 + 1] + t1 * d0[j0 + 1, i0 + 1]))
    set_bnd(b, d)
