"""SPH physics of Mueller, Charypar & Gross (2003) in 2D, over a CSR neighbour list.

Kernels with support radius h (Mueller's h; ``support`` in the kernels, R in fluidsim.kernels.wcsph,
whose h is the smoothing length R / 2), normalised in 2D:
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
from numba import prange

from ._jit import jit, jit_parallel
from .particles import (A2, AX, AY, COMMON, GX, GY, MASS, NEIGHBOURS, OFFSETS, P, PERIOD, REST_DENSITY, RHO, SUPPORT,
                        VX, VY, X, Y)
from .periodic import wrap, wrap_into, wrap_position

MUELLER = COMMON + ("support2", "poly6_coefficient", "spiky_coefficient", "viscosity_coefficient", "stiffness", "mu")
"""Mueller's constants bundle (fluidsim.kernels.particles' COMMON first), in the state's dtype:
R^2, the kernels' coefficients (poly6 4 / (pi R^8), spiky 30 / (pi R^5), viscosity 40 / (pi
R^5)), the stiffness k of p = k (rho - rho0) and mu = rho0 nu."""
SUPPORT2, POLY6_COEFFICIENT, SPIKY_COEFFICIENT, VISCOSITY_COEFFICIENT, STIFFNESS, MU = range(len(COMMON), len(COMMON) + 6)


@jit
def poly6(r2, support2, coefficient):
    """poly6 kernel value at squared distance r2 (coefficient = 4 / (pi R^8)); 0 outside R."""
    if r2 >= support2:
        return 0.0 * coefficient
    d = support2 - r2
    return coefficient * d * d * d


@jit
def spiky_gradient_factor(r, support, coefficient):
    """g(r) with grad W_spiky(r_vec) = -g(r) r_vec: g = coefficient (R - r)^2 / r (coefficient =
    30 / (pi R^5)); 0 at r = 0, where the direction is undefined, and outside R."""
    if r >= support or not r > 0.0:
        return 0.0 * coefficient
    q = support - r
    return coefficient * q * q / r


@jit
def viscosity_laplacian(r, support, coefficient):
    """Laplacian of Mueller's viscosity kernel, coefficient (R - r) (coefficient = 40 / (pi R^5))."""
    if r >= support:
        return 0.0 * coefficient
    return coefficient * (support - r)


@jit_parallel
def compute_density(particles, pairs, constants):
    """rho_i = m W(0) + sum over neighbours m W(r_ij); p_i = k (rho_i - rho0), written into the
    bundle's rho and p. period (not None): a periodic box of that side (minimum-image distances)."""
    x = particles[X]
    y = particles[Y]
    rho = particles[RHO]
    p = particles[P]
    offsets = pairs[OFFSETS]
    neighbours = pairs[NEIGHBOURS]
    mass = constants[MASS]
    support2 = constants[SUPPORT2]
    poly6_coefficient = constants[POLY6_COEFFICIENT]
    rest_density = constants[REST_DENSITY]
    stiffness = constants[STIFFNESS]
    period = constants[PERIOD]
    n = x.shape[0]
    self_term = mass * poly6(0.0 * support2, support2, poly6_coefficient)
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
            total += mass * poly6(dx * dx + dy * dy, support2, poly6_coefficient)
            k += np.uint64(1)
        rho[i] = total
        p[i] = stiffness * (total - rest_density)


@jit_parallel
def compute_forces(particles, pairs, constants, rates):
    """Accelerations (ax, ay) of every particle; a2 = |a|^2 for the time-step bound (``rates``).

    Coincident particles (r = 0) exchange no pressure force: the direction is undefined.
    period (not None): a periodic box of that side (minimum-image distances).
    """
    x = particles[X]
    y = particles[Y]
    vx = particles[VX]
    vy = particles[VY]
    rho = particles[RHO]
    p = particles[P]
    offsets = pairs[OFFSETS]
    neighbours = pairs[NEIGHBOURS]
    mass = constants[MASS]
    support = constants[SUPPORT]
    period = constants[PERIOD]
    spiky_coefficient = constants[SPIKY_COEFFICIENT]
    viscosity_coefficient = constants[VISCOSITY_COEFFICIENT]
    mu = constants[MU]
    gx = constants[GX]
    gy = constants[GY]
    ax = rates[AX]
    ay = rates[AY]
    a2 = rates[A2]
    n = x.shape[0]
    for i in prange(n):
        fx = 0.0 * support
        fy = 0.0 * support
        xi, yi, vxi, vyi, rhoi, pi = x[i], y[i], vx[i], vy[i], rho[i], p[i]
        k = np.uint64(offsets[i])
        stop = np.uint64(offsets[i + 1])
        while k < stop:  # unsigned: no negative-index wraparound in the pair loop
            j = neighbours[k]
            dx = wrap(xi - x[j], period)
            dy = wrap(yi - y[j], period)
            r = np.sqrt(dx * dx + dy * dy)
            rho_ij = rhoi * rho[j]
            pressure = mass * (pi + p[j]) / (2.0 * rho_ij) * spiky_gradient_factor(r, support, spiky_coefficient)
            fx += pressure * dx
            fy += pressure * dy
            viscous = mu * mass / rho_ij * viscosity_laplacian(r, support, viscosity_coefficient)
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
def shift_particles(particles, pairs, constants, spiky_coefficient, shifting, shifts):
    """Particle shifting (Xu, Stansby & Laurence 2009; Lind et al. 2012): each particle moves
    down the gradient of the particle concentration C_i = sum_j (m / rho_j) W_ij by
    shifting * grad C_i (shifting = D, in length^2), so particles spread evenly instead of
    clumping along the flow's stretching directions; velocities are not changed. grad W is the
    spiky kernel's. The shifts are computed for every particle first (sx, sy), then applied, so
    the result does not depend on the order; a periodic box (period not None) wraps the shifted
    positions. Either formulation's: ``constants`` is its bundle, read only in the members both
    share (kernels.particles.COMMON: mass, support, period); the spiky coefficient 30 / (pi R^5)
    is an argument (WCSPH's bundle has none)."""
    x = particles[X]
    y = particles[Y]
    rho = particles[RHO]
    offsets = pairs[OFFSETS]
    neighbours = pairs[NEIGHBOURS]
    sx = shifts[0]
    sy = shifts[1]
    mass = constants[MASS]
    support = constants[SUPPORT]
    period = constants[PERIOD]
    n = x.shape[0]
    for i in prange(n):
        grad_x = 0.0 * support
        grad_y = 0.0 * support
        xi = x[i]
        yi = y[i]
        k = np.uint64(offsets[i])
        stop = np.uint64(offsets[i + 1])
        while k < stop:
            j = neighbours[k]
            dx = wrap(xi - x[j], period)
            dy = wrap(yi - y[j], period)
            r = np.sqrt(dx * dx + dy * dy)
            g = mass / rho[j] * spiky_gradient_factor(r, support, spiky_coefficient)  # grad W_ij = -g (dx, dy)
            grad_x -= g * dx
            grad_y -= g * dy
            k += np.uint64(1)
        sx[i] = -shifting * grad_x
        sy[i] = -shifting * grad_y
    for i in prange(n):
        x[i] = wrap_position(x[i] + sx[i], period)
        y[i] = wrap_position(y[i] + sy[i], period)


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
