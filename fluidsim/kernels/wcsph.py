"""Weakly compressible SPH (WCSPH) in 2D, as validated codes practise it, over the CSR neighbour list.

The particle arrays hold the fluid and, where the box has walls, fixed boundary particles
(``ids[i] >= nfluid``); both neighbour searches find fluid-fluid and fluid-wall pairs alike.

Kernel: Wendland's C2 function (Wendland 1995; the DualSPHysics default) with support radius R,
  W(r) = 7 / (pi R^2) (1 - s)^4 (1 + 4 s),   s = r / R,
  grad_i W_ij = -F(r) r_ij,   F(r) = 140 / (pi R^4) (1 - s)^3   (no division by r).
The smoothing length of the literature's constants is h = R / 2 (Wendland's support is 2h).

Equation of state (Tait; Monaghan 1994, Batchelor 1967): p = B ((rho / rho0)^7 - 1), B = rho0 c0^2 / 7.

Rates of fluid particle i (r_ij = x_i - x_j, v_ij = v_i - v_j, m the particle mass):
  continuity  drho_i/dt = sum_j m v_ij . grad_i W_ij  +  D_i
  momentum    dv_i/dt   = -sum_j m (p_i / rho_i^2 + p_j / rho_j^2 + Pi_ij) grad_i W_ij  + L_i + g
with
  Pi_ij = -alpha c0 mu_ij / rho_bar,  mu_ij = h v_ij . r_ij / (r^2 + eta^2)  where v_ij . r_ij < 0
        (Monaghan 1992's artificial viscosity; eta^2 = 0.01 h^2, rho_bar the pair's mean density);
  D_i   = 2 delta h c0 sum_j [(rho_j - rho_i) - rho^H_ji] F r^2 / (r^2 + eta^2) m / rho_j
        (Molteni & Colagrossi 2009's density diffusion, delta-SPH, with the hydrostatic part
        rho^H_ji = rho0 g . (x_j - x_i) / c0^2 removed as Fourtakas et al. 2019 do and DualSPHysics'
        "DDT 2" does; fluid pairs only);
  L_i   = -sum_j m 4 nu F r^2 / ((rho_i + rho_j)(r^2 + eta^2)) v_ij
        (Morris et al. 1997's laminar viscosity in Lo & Shao's 2002 form; walls are no-slip).
Walls are dummy particles (Adami, Hu & Adams 2012): each wall particle w takes the pressure
  p_w = [sum_f p_f W_wf + g . sum_f rho_f (x_w - x_f) W_wf] / sum_f W_wf
of its fluid neighbours (the walls are at rest), and the density of that pressure by the
inverse equation of state; they then enter the momentum and continuity sums like fluid.

References: J. J. Monaghan, "Smoothed particle hydrodynamics", ARA&A 30 (1992) and "Simulating
free surface flows with SPH", JCP 110 (1994); H. Wendland, Adv. Comput. Math. 4 (1995);
J. P. Morris, P. J. Fox, Y. Zhu, JCP 136 (1997); E. Lo, S. Shao, Appl. Ocean Res. 24 (2002);
D. Molteni, A. Colagrossi, Comput. Phys. Commun. 180 (2009); S. Adami, X. Hu, N. Adams, JCP 231
(2012); G. Fourtakas, J. Dominguez, R. Vacondio, B. Rogers, Comput. Fluids 190 (2019);
J. Dominguez et al., "DualSPHysics: from fluid dynamics to multiphysics problems", Comp. Part.
Mech. 9 (2022).
"""
import numpy as np
from numba import prange

from ._jit import jit, jit_parallel
from .particles import (A2, AX, AY, COMMON, GX, GY, IDS, MASS, NEIGHBOURS, OFFSETS, P, PERIOD, REST_DENSITY, RHO,
                        SUPPORT, VX, VY, X, Y)
from .periodic import wrap, wrap_into

GAMMA = 7.0
"""The Tait exponent (water)."""

WCSPH = COMMON + ("nfluid", "smoothing", "w_coefficient", "f_coefficient", "tait_b", "diffusion", "hydrostatic",
                  "alpha_c0", "four_nu")
"""WCSPH's constants bundle (fluidsim.kernels.particles' COMMON first), in the state's dtype
(nfluid an int): particles ``ids >= nfluid`` are walls; the smoothing length h = R / 2;
Wendland's coefficients 7 / (pi R^2) (W) and 140 / (pi R^4) (F); Tait's B = rho0 c0^2 / 7;
diffusion = 2 delta h c0 and hydrostatic = rho0 / c0^2 (density diffusion); alpha c0 and 4 nu
(the viscosities)."""
NFLUID, SMOOTHING, W_COEFFICIENT, F_COEFFICIENT, TAIT_B, DIFFUSION, HYDROSTATIC, ALPHA_C0, FOUR_NU = \
    range(len(COMMON), len(COMMON) + 9)


@jit
def wendland(r, support, coefficient):
    """Wendland C2 W(r) with support radius ``support`` (coefficient = 7 / (pi R^2)); 0 outside."""
    if r >= support:
        return 0.0 * coefficient
    s = r / support
    q = 1.0 - s
    return coefficient * q * q * q * q * (1.0 + 4.0 * s)


@jit
def wendland_gradient_factor(r, support, coefficient):
    """F(r) with grad W(r_vec) = -F r_vec (coefficient = 140 / (pi R^4)); 0 outside the support.
    The reference form (tested against W's derivative): the pair loops of ``continuity`` and
    ``wcsph_forces`` write it inline, with the support's inverse and without the range test,
    since a listed pair lies inside the support."""
    if r >= support:
        return 0.0 * coefficient
    q = 1.0 - r / support
    return coefficient * q * q * q


@jit
def tait(rho, rest_density, tait_b):
    """p = B ((rho / rho0)^7 - 1)."""
    ratio = rho / rest_density
    r2 = ratio * ratio
    return tait_b * (r2 * r2 * r2 * ratio - 1.0)


@jit
def tait_density(p, rest_density, tait_b):
    """The density of pressure p by the inverse Tait equation; a pressure at or below -B, which no
    density reaches, gives rho0 / 2 rather than NaN."""
    base = 1.0 + p / tait_b
    if not base > 0.0:
        return rest_density * 0.5
    return rest_density * base ** (1.0 / GAMMA)


@jit_parallel
def continuity(particles, pairs, constants, dt, dynamic, drho):
    """The density step of every fluid particle: drho = drho/dt (continuity and density
    diffusion, from the state at the start of the step), then rho += dt drho and p = Tait(rho).

    Updating the density before the momentum (which then reads the new pressure) makes the
    pair (density, velocity) a symplectic Euler step, stable for the acoustic waves; taking both
    from the old state is a forward Euler step of an oscillator, which grows unless damped.
    diffusion = 2 delta h c0, hydrostatic = rho0 / c0^2. dynamic: the wall particles' density
    follows the same continuity equation (at rest; no diffusion), Crespo et al.'s (2007) dynamic
    boundary; else their rows are left alone (``wall_pressure`` sets them).
    """
    x = particles[X]
    y = particles[Y]
    vx = particles[VX]
    vy = particles[VY]
    rho = particles[RHO]
    p = particles[P]
    ids = particles[IDS]
    offsets = pairs[OFFSETS]
    neighbours = pairs[NEIGHBOURS]
    nfluid = constants[NFLUID]
    mass = constants[MASS]
    support = constants[SUPPORT]
    smoothing = constants[SMOOTHING]
    f_coefficient = constants[F_COEFFICIENT]
    rest_density = constants[REST_DENSITY]
    tait_b = constants[TAIT_B]
    diffusion = constants[DIFFUSION]
    hydrostatic = constants[HYDROSTATIC]
    gx = constants[GX]
    gy = constants[GY]
    period = constants[PERIOD]
    eta2 = 0.01 * smoothing * smoothing
    inverse = 1.0 / support
    for i in prange(x.shape[0]):
        fluid = ids[i] < nfluid
        if not (fluid or dynamic):
            drho[i] = 0.0 * support
            continue
        rate = 0.0 * support
        xi, yi, vxi, vyi, rhoi = x[i], y[i], vx[i], vy[i], rho[i]
        k = np.uint64(offsets[i])
        stop = np.uint64(offsets[i + 1])
        while k < stop:  # unsigned: no negative-index wraparound in the pair loop
            j = neighbours[k]
            dx = wrap(xi - x[j], period)
            dy = wrap(yi - y[j], period)
            r2 = dx * dx + dy * dy
            q = 1.0 - np.sqrt(r2) * inverse  # in (0, 1]: listed pairs lie inside the support
            f = mass * f_coefficient * q * q * q
            rate -= f * ((vxi - vx[j]) * dx + (vyi - vy[j]) * dy)
            if diffusion > 0.0 and fluid and ids[j] < nfluid:
                jump = rho[j] - rhoi + hydrostatic * (gx * dx + gy * dy)
                rate += diffusion * jump * f * r2 / ((r2 + eta2) * rho[j])
            k += np.uint64(1)
        drho[i] = rate
    for i in prange(x.shape[0]):
        if ids[i] < nfluid or dynamic:
            rho[i] += dt * drho[i]
            p[i] = tait(rho[i], rest_density, tait_b)


@jit_parallel
def wall_pressure(particles, pairs, constants):
    """Adami et al.'s (2012) dummy walls: each wall particle's pressure from its fluid neighbours
    (a Shepard average plus the hydrostatic head between them; walls at rest), its density from
    that pressure; a wall particle with no fluid neighbour holds p = 0, rho = rho0."""
    x = particles[X]
    y = particles[Y]
    rho = particles[RHO]
    p = particles[P]
    ids = particles[IDS]
    offsets = pairs[OFFSETS]
    neighbours = pairs[NEIGHBOURS]
    nfluid = constants[NFLUID]
    support = constants[SUPPORT]
    w_coefficient = constants[W_COEFFICIENT]
    gx = constants[GX]
    gy = constants[GY]
    rest_density = constants[REST_DENSITY]
    tait_b = constants[TAIT_B]
    for i in prange(x.shape[0]):
        if ids[i] < nfluid:
            continue
        total = 0.0 * support
        weight = 0.0 * support
        xi = x[i]
        yi = y[i]
        k = np.uint64(offsets[i])
        stop = np.uint64(offsets[i + 1])
        while k < stop:
            j = neighbours[k]
            if ids[j] < nfluid:
                dx = xi - x[j]
                dy = yi - y[j]
                w = wendland(np.sqrt(dx * dx + dy * dy), support, w_coefficient)
                total += (p[j] + rho[j] * (gx * dx + gy * dy)) * w
                weight += w
            k += np.uint64(1)
        pressure = total / weight if weight > 0.0 else 0.0 * support
        if pressure < 0.0:  # a wall pulls no fluid to it (tension at a free surface beside it)
            pressure = 0.0 * support
        p[i] = pressure
        rho[i] = tait_density(pressure, rest_density, tait_b)


@jit_parallel
def wcsph_forces(particles, pairs, constants, rates):
    """Accelerations (ax, ay) and a2 = |a|^2 of every fluid particle (0 for walls): pressure,
    artificial and laminar viscosity, gravity.

    f_coefficient = 140 / (pi R^4); smoothing = h = R / 2; alpha_c0 = alpha c0; four_nu = 4 nu.
    period (not None): a periodic box of that side (minimum-image distances).
    """
    x = particles[X]
    y = particles[Y]
    vx = particles[VX]
    vy = particles[VY]
    rho = particles[RHO]
    p = particles[P]
    ids = particles[IDS]
    offsets = pairs[OFFSETS]
    neighbours = pairs[NEIGHBOURS]
    nfluid = constants[NFLUID]
    mass = constants[MASS]
    support = constants[SUPPORT]
    smoothing = constants[SMOOTHING]
    f_coefficient = constants[F_COEFFICIENT]
    alpha_c0 = constants[ALPHA_C0]
    four_nu = constants[FOUR_NU]
    gx = constants[GX]
    gy = constants[GY]
    period = constants[PERIOD]
    ax = rates[AX]
    ay = rates[AY]
    a2 = rates[A2]
    eta2 = 0.01 * smoothing * smoothing
    inverse = 1.0 / support
    for i in prange(x.shape[0]):
        if ids[i] >= nfluid:
            ax[i] = 0.0 * support
            ay[i] = 0.0 * support
            a2[i] = 0.0 * support
            continue
        fx = 0.0 * support
        fy = 0.0 * support
        xi, yi, vxi, vyi, rhoi = x[i], y[i], vx[i], vy[i], rho[i]
        own = p[i] / (rhoi * rhoi)
        k = np.uint64(offsets[i])
        stop = np.uint64(offsets[i + 1])
        while k < stop:  # unsigned: no negative-index wraparound in the pair loop
            j = neighbours[k]
            dx = wrap(xi - x[j], period)
            dy = wrap(yi - y[j], period)
            r2 = dx * dx + dy * dy
            q = 1.0 - np.sqrt(r2) * inverse  # in (0, 1]: listed pairs lie inside the support
            f = mass * f_coefficient * q * q * q
            dvx = vxi - vx[j]
            dvy = vyi - vy[j]
            vr = dvx * dx + dvy * dy
            rhoj = rho[j]
            coefficient = own + p[j] / (rhoj * rhoj)
            if vr < 0.0:
                coefficient -= alpha_c0 * smoothing * vr / ((r2 + eta2) * 0.5 * (rhoi + rhoj))
            fx += coefficient * f * dx
            fy += coefficient * f * dy
            if four_nu > 0.0:  # loop-invariant: the dam break (nu = 0) skips the division
                laminar = -four_nu * f * r2 / ((rhoi + rhoj) * (r2 + eta2))
                fx += laminar * dvx
                fy += laminar * dvy
            k += np.uint64(1)
        ax[i] = fx + gx
        ay[i] = fy + gy
        a2[i] = ax[i] * ax[i] + ay[i] * ay[i]


@jit
def integrate_wcsph(x, y, vx, vy, ax, ay, ids, nfluid, dt, size, walls, v2):
    """Symplectic Euler for the fluid particles: v += dt a, x += dt v (the density was stepped by
    ``continuity``); the wall particles stay put. walls=1: a fluid particle the boundary particles failed to hold is
    put back on the wall with its normal velocity into the wall removed, and counted (the
    return value); walls=2: a periodic box (positions wrapped into [0, size)). v2 = |v|^2."""
    zero = 0.0 * size
    hits = 0
    for i in range(x.shape[0]):  # serial: ~1% of a step (as sph.integrate)
        if ids[i] >= nfluid:
            v2[i] = zero
            continue
        vx[i] += dt * ax[i]
        vy[i] += dt * ay[i]
        x[i] += dt * vx[i]
        y[i] += dt * vy[i]
        if walls == 2:
            x[i] = wrap_into(x[i], size)
            y[i] = wrap_into(y[i], size)
        elif walls == 1:
            if not x[i] >= zero:
                x[i] = zero
                vx[i] = max(vx[i], zero)
                hits += 1
            elif x[i] > size:
                x[i] = size
                vx[i] = min(vx[i], zero)
                hits += 1
            if not y[i] >= zero:
                y[i] = zero
                vy[i] = max(vy[i], zero)
                hits += 1
            elif y[i] > size:
                y[i] = size
                vy[i] = min(vy[i], zero)
                hits += 1
        v2[i] = vx[i] * vx[i] + vy[i] * vy[i]
    return hits


@jit
def internal_energy(rho, mass, rest_density, tait_b):
    """sum of m e(rho) over the given particles, e(rho) = integral of p / rho^2 from rho0
    (Tait): B [((rho^6 / rho0^7) - 1 / rho0) / 6 + 1 / rho - 1 / rho0]."""
    total = 0.0
    inverse = 1.0 / rest_density
    for i in range(rho.shape[0]):
        r = np.float64(rho[i])
        ratio = r * inverse
        r2 = ratio * ratio
        total += (r2 * r2 * r2 * inverse - inverse) / (GAMMA - 1.0) + 1.0 / r - inverse
    return mass * tait_b * total


def box_walls(size: float, spacing: float, support: float) -> tuple[np.ndarray, np.ndarray]:
    """Positions of the boundary particles of the box [0, size]^2: ceil(R / spacing) layers at
    the fluid's spacing (their centres half a spacing, 1.5 spacings... outside each wall, the
    fluid lattice continued), and the corners filled, so a fluid particle at the wall sees a
    full kernel support."""
    count = max(1, round(size / spacing))
    step = size / count
    layers = max(1, int(np.ceil(support / step)))
    along = (np.arange(count) + 0.5) * step
    depth = -(np.arange(layers) + 0.5) * step
    A, D = np.meshgrid(along, depth)
    a, d = A.ravel(), D.ravel()
    xs = [a, a, d, size - d]
    ys = [d, size - d, a, a]
    C1, C2 = np.meshgrid(depth, depth)
    c1, c2 = C1.ravel(), C2.ravel()
    for cx, cy in ((c1, c2), (size - c1, c2), (c1, size - c2), (size - c1, size - c2)):
        xs.append(cx)
        ys.append(cy)
    return np.concatenate(xs), np.concatenate(ys)


def lattice_gradient_moment(spacing: float, support: float) -> float:
    """sum over a square lattice of spacing^2 x_j^2 F(r_j): 1 for the continuous kernel, within a
    few percent on the lattice (0.983 at R = 2.7 spacings). WCSPH's particle volume m / rho0 is
    spacing^2 over it, so that the SPH gradient of a linear field is exact on the lattice (a
    resting column then holds rho0 g d: 1.7% more otherwise), as Mueller's mass puts the lattice
    at rest density (scenes.lattice_area)."""
    reach = int(support / spacing) + 1
    columns, rows = np.meshgrid(np.arange(-reach, reach + 1), np.arange(-reach, reach + 1))
    x = columns.ravel() * spacing
    r = np.hypot(x, rows.ravel() * spacing)
    inside = (r < support) & (r > 0)
    s = r[inside] / support
    force = 140.0 / (np.pi * support ** 4) * (1.0 - s) ** 3
    return float(np.sum(spacing ** 2 * x[inside] ** 2 * force))
