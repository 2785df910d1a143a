"""Semi-Lagrangian advection (Stam 1999, "Stable Fluids"; Stam 2003 ``advect``).

Each fluid cell centre is traced back one step through (u, v); the value there is the
bilinear interpolation of the four surrounding cells of d0. The back-traced point is
clamped to [0.5, n + 0.5] in cell units, so the trace never leaves the boundary layer.
Every new value is a convex combination of old ones: no new extremum can appear, for any dt.
"""
from ._jit import jit
from .grid import set_bnd


@jit
def advect(b, d, d0, u, v, dt0):
    """d = d0 carried along (u, v) for one step; dt0 = dt * n (cells per unit speed per step).

    d, d0, u, v: (n+2, n+2); d is written (boundary via set_bnd(b, d)); d0, u, v read only.
    """
    n = d.shape[0] - 2
    upper = n + 0.5
    for j in range(1, n + 1):
        for i in range(1, n + 1):
            x = i - dt0 * u[j, i]
            y = j - dt0 * v[j, i]
            # Written as comparisons so that a NaN trace also lands in range: a non-finite
            # velocity must never index outside the array (bounds checks are off).
            if not x >= 0.5:
                x = 0.5
            if x > upper:
                x = upper
            if not y >= 0.5:
                y = 0.5
            if y > upper:
                y = upper
            i0 = int(x)
            j0 = int(y)
            s1 = x - i0
            s0 = 1.0 - s1
            t1 = y - j0
            t0 = 1.0 - t1
            d[j, i] = (s0 * (t0 * d0[j0, i0] + t1 * d0[j0 + 1, i0])
                       + s1 * (t0 * d0[j0, i0 + 1] + t1 * d0[j0 + 1, i0 + 1]))
    set_bnd(b, d)
