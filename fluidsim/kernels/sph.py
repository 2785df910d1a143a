"""SPH physics of Mueller, Charypar & Gross (2003) in 2D, over a CSR neighbour list.

Kernels with support radius h (normalised in 2D):
  poly6      W(r)      = 4 / (pi h^8) (h^2 - r^2)^3          density
  spiky      grad W(r) = -30 / (pi h^5) (h - r)^2 r_hat      pressure
  viscosity  lap W(r)  = 40 / (pi h^5) (h - r)               viscosity
Equation of state p = k (rho - rho0). Acceleration of particle i:
  a_i = sum_j [ m (p_i + p_j) / (2 rho_i rho_j) * 30/(pi h^5) (h - r)^2 (x_i - x_j)/r
              + mu m (v_j - v_i) / (rho_i rho_j) * 40/(pi h^5) (h - r) ] + g
Both pair terms are antisymmetric in (i, j) for equal masses, so without walls and gravity
total momentum is conserved to rounding. Integration is Schuermann's (2017) forward Euler with
the updated velocity, walls reflect the normal velocity with damping.

References: M. Mueller, D. Charypar, M. Gross, "Particle-Based Fluid Simulation for Interactive
Applications", SCA 2003; L. Schuermann, "Implementing SPH in 2D", 2017.
"""
import numpy as np

from ._jit import jit, jit_parallel, prange
from .periodic import wrap, wrap_into


@jit
def poly6(r2, h2, coefficient):
    """poly6 kernel value at squared distance r2 (coefficient = 4 / (pi h^8)); 0 outside h."""
    if r2 >= h2:
        return 0.0 * coefficient
    d = h2 - r2
    return coefficient * d * d * d


@jit
def spiky_gradient_factor(r, h, coefficient):
    """g(r) with grad W_spiky(r_vec) = -g(r) r_vec: g = coefficient (h - r)^2 / r (coefficient =
    30 / (pi h^5)); 0 at r = 0, where the direction is undefined, and outside h."""
    if r >= h or not r > 0.0:
        return 0.0 * coefficient
    q = h - r
    return coefficient * q * q / r


@jit
def viscosity_laplacian(r, h, coefficient):
    """Laplacian of Mueller's viscosity kernel, coefficient (h - r) (coefficient = 40 / (pi h^5))."""
    if r >= h:
        return 0.0 * coefficient
    return coefficient * (h - r)


@jit_parallel
def compute_density(x, y, offsets, neighbours, mass, h2, poly6_coefficient, rest_density, stiffness, rho, p, period):
    """rho_i = m W(0) + sum over neighbours m W(r_ij); p_i = k (rho_i - rho0). period (not None):
    a periodic box of that side (minimum-image distances)."""
    n = x.shape[0]
    self_term = mass * poly6(0.0 * h2, h2, poly6_coefficient)
    for i in prange(n):
        total = self_term
        xi = x[i]
        yi = y[i]
        k = np.uint64(offsets[i])
        stop = np.uint64(offsets[i + 1])
        while k < stop:  # unsigned: no negative-index wraparound in the pair loop
            j = neighbours[k]
            dx = wrap(xi - x[j], period)
            dy = wrap(yi - y[j], period)
            total += mass * poly6(dx * dx + dy * dy, h2, poly6_coefficient)
            k += np.uint64(1)
        rho[i] = total
        p[i] = stiffness * (total - rest_density)


@jit_parallel
def compute_forces(x, y, vx, vy, rho, p, offsets, neighbours, mass, h, spiky_coefficient, viscosity_coefficient,
                   mu, gx, gy, ax, ay, a2, period):
    """Accelerations (ax, ay) of every particle; a2 = |a|^2 for the time-step bound.

    spiky_coefficient = 30 / (pi h^5), viscosity_coefficient = 40 / (pi h^5), mu = rho0 * nu.
    Coincident particles (r = 0) exchange no pressure force: the direction is undefined.
    period (not None): a periodic box of that side (minimum-image distances).
    """
    n = x.shape[0]
    for i in prange(n):
        fx = 0.0 * h
        fy = 0.0 * h
        xi, yi, vxi, vyi, rhoi, pi = x[i], y[i], vx[i], vy[i], rho[i], p[i]
        k = np.uint64(offsets[i])
        stop = np.uint64(offsets[i + 1])
        while k < stop:  # unsigned: no negative-index wraparound in the pair loop
            j = neighbours[k]
            dx = wrap(xi - x[j], period)
            dy = wrap(yi - y[j], period)
            r = np.sqrt(dx * dx + dy * dy)
            rho_ij = rhoi * rho[j]
            pressure = mass * (pi + p[j]) / (2.0 * rho_ij) * spiky_gradient_factor(r, h, spiky_coefficient)
            fx += pressure * dx
            fy += pressure * dy
            viscous = mu * mass / rho_ij * viscosity_laplacian(r, h, viscosity_coefficient)
            fx += viscous * (vx[j] - vxi)
            fy += viscous * (vy[j] - vyi)
            k += np.uint64(1)
        ax[i] = fx + gx
        ay[i] = fy + gy
        a2[i] = ax[i] * ax[i] + ay[i] * ay[i]


WALLS_OPEN, WALLS_REFLECT, WALLS_PERIODIC = 0, 1, 2
"""``integrate``'s boundary: none (open space), reflecting walls, or a periodic box."""


@jit
def integrate(x, y, vx, vy, ax, ay, dt, size, damping, walls, v2):
    """v += dt a; x += dt v; at a wall (walls=WALLS_REFLECT) the position is clamped to [0, size]
    and the normal velocity reflected and scaled by damping; in a periodic box (WALLS_PERIODIC)
    the position is wrapped into [0, size). v2 = |v|^2 for the time-step bound.

    Written with comparisons so that a NaN position lands on a wall instead of anywhere:
    the NaN stays in the velocity, where the runner's finiteness check sees it.
    """
    n = x.shape[0]
    zero = 0.0 * size
    for i in range(n):  # serial: ~1% of a frame, and a parallel kernel costs ~0.5 s to compile
        vx[i] += dt * ax[i]
        vy[i] += dt * ay[i]
        x[i] += dt * vx[i]
        y[i] += dt * vy[i]
        if walls == WALLS_PERIODIC:
            x[i] = wrap_into(x[i], size)
            y[i] = wrap_into(y[i], size)
        elif walls == WALLS_REFLECT:
            if not x[i] >= zero:
                x[i] = zero
                vx[i] = -damping * vx[i]
            elif x[i] > size:
                x[i] = size
                vx[i] = -damping * vx[i]
            if not y[i] >= zero:
                y[i] = zero
                vy[i] = -damping * vy[i]
            elif y[i] > size:
                y[i] = size
                vy[i] = -damping * vy[i]
        v2[i] = vx[i] * vx[i] + vy[i] * vy[i]


@jit_parallel
def shift_particles(x, y, rho, offsets, neighbours, mass, h, spiky_coefficient, coefficient, period, size, sx, sy):
    """Particle shifting (Xu, Stansby & Laurence 2009; Lind et al. 2012): each particle moves
    down the gradient of the particle concentration C_i = sum_j (m / rho_j) W_ij by
    coefficient * grad C_i (coefficient = D, in length^2), so particles spread evenly instead of
    clumping along the flow's stretching directions; velocities are not changed. grad W is the
    spiky kernel's. The shifts are computed for every particle first (sx, sy), then applied, so
    the result does not depend on the order; a periodic box (period not None, side ``size``)
    wraps the shifted positions."""
    n = x.shape[0]
    for i in prange(n):
        gx = 0.0 * h
        gy = 0.0 * h
        xi = x[i]
        yi = y[i]
        k = np.uint64(offsets[i])
        stop = np.uint64(offsets[i + 1])
        while k < stop:
            j = neighbours[k]
            dx = wrap(xi - x[j], period)
            dy = wrap(yi - y[j], period)
            r = np.sqrt(dx * dx + dy * dy)
            g = mass / rho[j] * spiky_gradient_factor(r, h, spiky_coefficient)  # grad W_ij = -g (dx, dy)
            gx -= g * dx
            gy -= g * dy
            k += np.uint64(1)
        sx[i] = -coefficient * gx
        sy[i] = -coefficient * gy
    for i in prange(n):
        x[i] += sx[i]
        y[i] += sy[i]
        if period is not None:
            x[i] = wrap_into(x[i], size)
            y[i] = wrap_into(y[i], size)


@jit
def max_value(values):
    """max of a 1D array as float64 (0 for an empty one); NaN if any value is NaN."""
    worst = 0.0
    for i in range(values.shape[0]):
        v = values[i]
        if not v <= worst:
            worst = np.float64(v)
    return worst


@jit
def particle_summary(x, y, vx, vy, rho, mass, rest_density, size):
    """(kinetic energy, max |rho/rho0 - 1|, mean |rho/rho0 - 1|, particles outside [0, size]^2,
    momentum x, momentum y, all finite)."""
    n = x.shape[0]
    energy = 0.0
    worst = 0.0
    total = 0.0
    outside = 0
    px = 0.0
    py = 0.0
    finite = True
    for i in range(n):
        if not (np.isfinite(x[i]) and np.isfinite(y[i]) and np.isfinite(vx[i]) and np.isfinite(vy[i])
                and np.isfinite(rho[i])):
            finite = False
        energy += 0.5 * mass * (np.float64(vx[i]) * vx[i] + np.float64(vy[i]) * vy[i])
        px += mass * np.float64(vx[i])
        py += mass * np.float64(vy[i])
        error = abs(np.float64(rho[i]) / rest_density - 1.0)
        worst = max(worst, error)
        total += error
        if not (0.0 <= x[i] <= size and 0.0 <= y[i] <= size):
            outside += 1
    return energy, worst, total / max(n, 1), outside, px, py, finite


@jit
def collide_circles(x, y, vx, vy, circles, damping):
    """Solid circles (rows cx, cy, r): a particle inside one is put back on its surface and its
    inward normal velocity reflected and scaled by damping (as the walls do)."""
    for c in range(circles.shape[0]):
        cx, cy, r = circles[c, 0], circles[c, 1], circles[c, 2]
        for i in range(x.shape[0]):
            dx, dy = x[i] - cx, y[i] - cy
            d2 = dx * dx + dy * dy
            if d2 < r * r:
                d = np.sqrt(d2)
                if d > 0:
                    nx, ny = dx / d, dy / d
                else:
                    nx, ny = x.dtype.type(1.0), x.dtype.type(0.0)
                x[i] = cx + r * nx
                y[i] = cy + r * ny
                vn = vx[i] * nx + vy[i] * ny
                if vn < 0:
                    vx[i] -= (1 + damping) * vn * nx
                    vy[i] -= (1 + damping) * vn * ny
