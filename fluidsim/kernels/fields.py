"""The summary diagnostics of a grid state on an (n+2) x (n+2) cell-centred grid.

The grid's layout, the dtype rule and the references: fluidsim.kernels.boundaries.
"""
import numpy as np

from ._jit import jit


@jit
def field_summary(d, u, v):
    """(mass, kinetic energy, min density, max density, max |velocity component|, all finite).

    Sums over fluid cells in float64 with cell area h^2 = 1/n^2 (unit domain, unit fluid density).
    """
    n = d.shape[0] - 2
    mass = 0.0
    energy = 0.0
    d_min = np.inf
    d_max = -np.inf
    speed = 0.0
    finite = True
    for j in range(1, n + 1):
        for i in range(1, n + 1):
            dj = np.float64(d[j, i])
            uj = np.float64(u[j, i])
            vj = np.float64(v[j, i])
            if not (np.isfinite(dj) and np.isfinite(uj) and np.isfinite(vj)):
                finite = False
            mass += dj
            energy += uj * uj + vj * vj
            d_min = min(d_min, dj)
            d_max = max(d_max, dj)
            speed = max(speed, abs(uj), abs(vj))
    area = 1.0 / (n * n)
    return mass * area, 0.5 * energy * area, d_min, d_max, speed, finite
