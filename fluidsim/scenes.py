"""fluidsim's own scenes: the initial state of a run and what the scene requires (the Scene,
Variant and Requirements types are the registry's, fluidsim/registry.py).

A scene turns (its validated parameters, the parcel count n, a seeded generator) into the
initial state of one algorithm family: fields for the grid solver, particles for SPH. Every
random draw comes from ``numpy.random.default_rng(seed)``, so a trial starts from the same
state on every machine.

SPH scaling, the same at every N: a particle's mass is rho0 times the area it stands for (for a
block at rest spacing, the area that makes the poly6 sum over the lattice exactly rho0), so the
rest density is rho0 whatever N is; the support radius h follows the particle spacing; the
stiffness is k = c0^2 with c0 = 10 x the scene's reference speed (density varies by ~1%), and the
``auto`` viscosity is nu = 0.5 h c0 / 8 (artificial-viscosity scaling), which shrinks with h as
resolution grows.
"""
from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, FiniteFloat, model_validator

from .registry import Requirements, Scene, Variant
from .strict import StrictModel


def _ordered(model, *keys):
    for key in keys:
        low, high = getattr(model, key)
        if low > high:
            raise ValueError(f"{key}: low {low} is above high {high}; write [low, high]")
    return model


class RandomGridParams(StrictModel):
    """The essay's grid scene (section 3.2): every cell's density and velocity drawn uniformly."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    density: tuple[FiniteFloat, FiniteFloat] = Field((0.0, 100.0), description="[low, high] of the uniform density draw")
    velocity: tuple[FiniteFloat, FiniteFloat] = Field(
        (-1.0, 1.0), description="[low, high] of each velocity component (domain lengths per unit time)")

    @model_validator(mode="after")
    def _check(self):
        return _ordered(self, "density", "velocity")


class PlumeParams(StrictModel):
    """A small source of density and upward velocity in a large, still, empty box: the fluid
    occupies a small part of the domain, where the quadtree refines (the essay's section 5)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    center: tuple[FiniteFloat, FiniteFloat] = Field((0.5, 0.1), description="source centre (fractions of the box)")
    radius: FiniteFloat = Field(0.02, gt=0, le=0.5, description="source radius (fraction of the box)")
    density_rate: FiniteFloat = Field(100.0, ge=0, description="density added per unit time inside the source")
    lift: FiniteFloat = Field(5.0, description="upward acceleration inside the source (box lengths / time^2)")
    buoyancy: FiniteFloat = Field(0.0, ge=0, description="upward acceleration per unit density, everywhere (0: none)")
    sink_rate: FiniteFloat = Field(0.0, ge=0, description="fraction of the density removed per unit time in the sink (0: none)")
    sink_center: tuple[FiniteFloat, FiniteFloat] = Field((0.5, 0.9), description="sink centre (fractions of the box)")
    sink_radius: FiniteFloat = Field(0.1, gt=0, le=0.5, description="sink radius (fraction of the box)")


class CavityParams(StrictModel):
    """The lid-driven cavity: fluid at rest in a closed box with no-slip walls whose top wall
    slides at unit speed (one box length per unit time), so Re = 1 / solver.viscosity. Ghia, Ghia
    & Shin (1982) tabulate Re = 100, 400, 1000, 3200, 5000, 7500 and 10000 (viscosity 0.01 is Re =
    100); a run is compared with the table within 1% of its Re, or with none. Velocity only."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class TaylorGreenParams(StrictModel):
    """The Taylor-Green vortex in the periodic unit box: u = U sin(2 pi x) cos(2 pi y), v = -U
    cos(2 pi x) sin(2 pi y), an exact solution of the Navier-Stokes equations that decays as
    exp(-8 pi^2 nu t) with nu = solver.viscosity, so Re = U / nu (box side 1). Every frame is
    compared with it at the frame's time (velocity only)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    speed: FiniteFloat = Field(1.0, gt=0, description="the vortex's peak speed U (box lengths per unit time)")


class CollideGridParams(StrictModel):
    """The essay's Figure 1: two square bodies of fluid thrown at each other in a still box (the
    same description as on particles). The density is the fluid, the dye the second body's share
    of it (0 in the first, 1 in the second)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    width: FiniteFloat = Field(0.25, gt=0, le=0.4, description="side of each body (fraction of the box)")
    gap: FiniteFloat = Field(0.1, ge=0, le=0.2, description="distance between the bodies (fraction of the box)")
    speed: FiniteFloat = Field(1.0, ge=0, description="each body's speed towards the other (box lengths / time)")
    density: FiniteFloat = Field(1.0, gt=0, description="density inside the bodies")


class BlockParams(StrictModel):
    """Blocks of particles at rest spacing (shared by the particle scenes)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    size: FiniteFloat = Field(1.0, gt=0, description="side L of the square box (m)")
    h_over_spacing: FiniteFloat = Field(2.7, gt=0, description="support radius / particle spacing (~23 neighbours)")
    gravity: tuple[FiniteFloat, FiniteFloat] = Field((0.0, -9.81), description="body acceleration (m/s^2)")


class DropParams(BlockParams):
    """A square block of fluid let go in the air above the floor (the essay's Figures 7-9)."""

    width: FiniteFloat = Field(0.3, gt=0, le=1, description="block side as a fraction of L")
    center: FiniteFloat = Field(0.5, gt=0, lt=1, description="block centre x as a fraction of L")
    bottom: FiniteFloat = Field(0.5, ge=0, lt=1, description="height of the block's base as a fraction of L")

    @model_validator(mode="after")
    def _fits(self):
        if self.bottom + self.width > 1 or not self.width / 2 <= self.center <= 1 - self.width / 2:
            raise ValueError("the block must fit in the box: bottom + width <= 1 and width/2 <= center <= 1 - width/2")
        return self


class CollideParticleParams(BlockParams):
    """Two square blocks of fluid thrown at each other (fluid 0 on the left, fluid 1 on the right)."""

    gravity: tuple[FiniteFloat, FiniteFloat] = Field((0.0, 0.0), description="body acceleration (m/s^2)")
    width: FiniteFloat = Field(0.25, gt=0, le=0.4, description="side of each block (fraction of L)")
    gap: FiniteFloat = Field(0.1, ge=0, le=0.2, description="distance between the blocks (fraction of L)")
    speed: FiniteFloat = Field(1.0, ge=0, description="each block's speed towards the other (m/s)")


class ObstacleParams(BlockParams):
    """Flow past a cylinder: a block of fluid moving right at ``speed`` meets a solid circle."""

    gravity: tuple[FiniteFloat, FiniteFloat] = Field((0.0, 0.0), description="body acceleration (m/s^2)")
    width: FiniteFloat = Field(0.25, gt=0, le=0.5, description="block width as a fraction of L")
    height: FiniteFloat = Field(0.5, gt=0, le=1, description="block height as a fraction of L")
    speed: FiniteFloat = Field(1.0, ge=0, description="the block's speed to the right (m/s)")
    cylinder: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(
        (0.55, 0.5, 0.08), description="the cylinder: centre x, centre y and radius, as fractions of L")


class ObstacleGridParams(StrictModel):
    """Flow past a cylinder in a channel: fluid enters through the west wall at unit speed (one box
    length per unit time; Re = 2 r / viscosity) and leaves through the east wall; the cylinder is
    masked cells; dye is injected in a band at the inlet to show the wake."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    cylinder: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(
        (0.3, 0.5, 0.08), description="the cylinder: centre x, centre y and radius, as fractions of the box")
    dye_rate: FiniteFloat = Field(20.0, ge=0, description="density added per unit time in the inlet band")
    dye_band: tuple[FiniteFloat, FiniteFloat] = Field((0.4, 0.6), description="[low, high] y of the inlet band")

    @model_validator(mode="after")
    def _check(self):
        return _ordered(self, "dye_band")


class RandomParticleParams(StrictModel):
    """The essay's particle scene: N particles at uniform random positions in a box of side L,
    with h = 0.5 L / sqrt(N), so that N particles at spacing h would cover a quarter of the box."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    size: FiniteFloat = Field(1.0, gt=0, description="side L of the square box (m)")
    velocity: tuple[FiniteFloat, FiniteFloat] = Field((-1.0, 1.0), description="[low, high] of each velocity component (m/s)")
    gravity: tuple[FiniteFloat, FiniteFloat] = Field((0.0, -9.81), description="body acceleration (m/s^2)")

    @model_validator(mode="after")
    def _check(self):
        return _ordered(self, "velocity")


class DamBreakParams(StrictModel):
    """A block of fluid at rest spacing in the lower-left corner of a box, collapsing under gravity."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    size: FiniteFloat = Field(1.0, gt=0, description="side L of the square box (m)")
    width: FiniteFloat = Field(0.25, gt=0, description="column width as a fraction of L")
    height: FiniteFloat = Field(0.5, gt=0, description="column height as a fraction of L")
    h_over_spacing: FiniteFloat = Field(2.7, gt=0, description="support radius / particle spacing (~23 neighbours)")
    gravity: tuple[FiniteFloat, FiniteFloat] = Field((0.0, -9.81), description="body acceleration (m/s^2)")
    walls: bool = Field(True, description="reflecting walls at the box edges (false: open space)")
    gate_shift: FiniteFloat = Field(
        0.175, ge=0, description="the gate correction of the surge-front metrics, in T = t sqrt(2 g / a): Martin & "
                                 "Moyce's data are read at the simulation's T + gate_shift (their gate took a finite "
                                 "time to clear the column; 0.175 is Lethe's dam-break validation's); the raw comparison is recorded beside it")

    @model_validator(mode="after")
    def _check(self):
        if self.width > 1 or self.height > 1:
            raise ValueError("width and height are fractions of the box and must be <= 1")
        return self


def _random_grid(params: RandomGridParams, n: int, rng: np.random.Generator) -> dict:
    side = math.isqrt(n)
    shape = (side, side)
    return {
        "density": rng.uniform(*params.density, size=shape),
        "u": rng.uniform(*params.velocity, size=shape),
        "v": rng.uniform(*params.velocity, size=shape),
    }


def _plume_grid(params: PlumeParams, n: int, rng: np.random.Generator) -> dict:
    side = math.isqrt(n)
    centres = (np.arange(side) + 0.5) / side
    X, Y = np.meshgrid(centres, centres)
    inside = (X - params.center[0]) ** 2 + (Y - params.center[1]) ** 2 <= params.radius ** 2
    if not inside.any():  # a source smaller than a cell still covers the cell it sits in
        inside[min(int(params.center[1] * side), side - 1), min(int(params.center[0] * side), side - 1)] = True
    zero = np.zeros((side, side))
    sink = (X - params.sink_center[0]) ** 2 + (Y - params.sink_center[1]) ** 2 <= params.sink_radius ** 2
    return {"density": zero, "u": zero.copy(), "v": zero.copy(), "density_source": params.density_rate * inside,
            "u_source": zero.copy(), "v_source": params.lift * inside, "density_sink": params.sink_rate * sink,
            "buoyancy": params.buoyancy}


def _cavity_grid(params: CavityParams, n: int, rng: np.random.Generator) -> dict:
    side = math.isqrt(n)
    return {"u": np.zeros((side, side)), "v": np.zeros((side, side))}


def _cell_centres(side: int):
    """(X, Y): the cell centres of a side x side grid on the unit box, row = y index."""
    centres = (np.arange(side) + 0.5) / side
    return np.meshgrid(centres, centres)


def _square_lattice(n: int):
    """(x, y, spacing): a square lattice of n particles (a square number) on the unit box."""
    side = math.isqrt(n)  # config.validate refuses any other n for a periodic scene
    spacing = 1.0 / side
    k = np.arange(n)
    return (k % side + 0.5) * spacing, (k // side + 0.5) * spacing, spacing


def _taylor_green_grid(params: TaylorGreenParams, n: int, rng: np.random.Generator) -> dict:
    from .metrics import taylor_green

    X, Y = _cell_centres(math.isqrt(n))
    u, v = taylor_green(X, Y, 0.0, 0.0, params.speed)
    return {"u": u, "v": v}


class TaylorGreenParticleParams(TaylorGreenParams):
    """The Taylor-Green vortex on particles: a square lattice in the periodic unit box (n must be
    a square number), each particle moving with the exact velocity at its position. Mueller's
    density sum puts the lattice at rest density, so the pressure starts at zero, not at the
    vortex's; it builds within a few sound-crossing times of h."""

    h_over_spacing: FiniteFloat = Field(2.7, gt=0, description="support radius / particle spacing (~23 neighbours)")


def _taylor_green_particles(params: TaylorGreenParticleParams, n: int, rng: np.random.Generator) -> dict:
    from .metrics import taylor_green

    x, y, spacing = _square_lattice(n)
    vx, vy = taylor_green(x, y, 0.0, 0.0, params.speed)
    k2 = 4.0 * math.pi  # twice the vortex's wavenumber: p = rho U^2 / 4 (cos 2kx + cos 2ky)
    head = 0.25 * params.speed ** 2 * (np.cos(k2 * x) + np.cos(k2 * y))
    return _periodic_lattice(x, y, vx, vy, spacing, head, params)


def _periodic_lattice(x, y, vx, vy, spacing: float, head, params) -> dict:
    """The particle state of a flow on a square lattice in the periodic unit box: moving with
    (vx, vy), its pressure over density ``head``; ``params`` gives h_over_spacing and speed."""
    h = params.h_over_spacing * spacing
    return {"x": x, "y": y, "vx": vx, "vy": vy, "size": 1.0, "h": h, "area": lattice_area(spacing, h),
            "spacing": spacing, "head": head, "gravity": (0.0, 0.0), "reference_speed": params.speed,
            "walls": False, "periodic": True}


def _taylor_green_validation(params: TaylorGreenParams, solver: BaseModel) -> str:
    nu = _viscosity(solver)
    if nu is None:
        return "none: the exact vortex decays with the viscosity, and solver.viscosity is auto; set a number"
    re = f"Re = {params.speed / nu:.4g}" if nu > 0 else "inviscid"
    return f"the exact Taylor-Green vortex (viscosity {nu:g}, {re})"


def _viscosity(solver: BaseModel) -> float | None:
    nu = getattr(solver, "viscosity", None)
    return float(nu) if isinstance(nu, (int, float)) else None


def _taylor_green_metrics(state: dict, time: float, params: TaylorGreenParams, solver: BaseModel) -> dict:
    """Velocity against the exact vortex at the frame's time: cell centres (grids) or particle
    positions (particles)."""
    from .metrics import taylor_green_error

    return _velocity_against(state, solver, lambda u, v, x, y, nu: taylor_green_error(u, v, x, y, time, nu,
                                                                                      params.speed))


def _velocity_against(state: dict, solver: BaseModel, error) -> dict:
    """``error(u, v, x, y, nu)`` of an exact solution of viscosity nu = solver.viscosity, at the
    particles' positions or the grid's cell centres; nothing where the viscosity is auto."""
    nu = _viscosity(solver)
    if nu is None:
        return {}
    if "x" in state:
        return error(state["vx"], state["vy"], state["x"], state["y"], nu)
    X, Y = _cell_centres(state["u"].shape[0])
    return error(state["u"], state["v"], X, Y, nu)


class TaylorVortexParams(StrictModel):
    """G. I. Taylor's (1918) decaying vortex, centred in the unit box: u_theta(r, t) = A r /
    (t + t0)^2 exp(-r^2 / (4 nu (t + t0))) with nu = solver.viscosity, an exact Navier-Stokes
    solution of zero net circulation whose speed falls off as a Gaussian, so most of the box stays
    at rest (a Lamb-Oseen vortex's 1/r far field would not). Its core radius r_c = 2 sqrt(nu t0)
    and its peak speed U at t = 0 set it; its Reynolds number is U r_c / nu: 100 at the defaults
    with the grids' default viscosity 1e-4 (U = 0.32, r_c = 1/32). Every frame is compared with it
    over the whole box (velocity); grids have walls, particles a periodic box, and either changes
    the unbounded solution by less than its speed at r = 0.5 (``taylor_vortex_wall_speed``: at the
    defaults 2e-110 U at t = 0, under 1e-79 U to t = 1 and 1e-20 U to t = 10, as the core grows)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    core_radius: FiniteFloat = Field(1.0 / 32.0, gt=0, le=0.125,
                                     description="r_c = 2 sqrt(nu t0), box lengths (at most 1/8: the Gaussian's tail "
                                                 "must die out well inside the box)")
    speed: FiniteFloat = Field(0.32, gt=0, description="the peak speed U at t = 0 (at r = r_c / sqrt 2)")


def _taylor_vortex_grid(params: TaylorVortexParams, n: int, rng: np.random.Generator) -> dict:
    from .metrics import taylor_vortex

    X, Y = _cell_centres(math.isqrt(n))
    u, v = taylor_vortex(X, Y, 0.0, 0.0, params.speed, params.core_radius)
    return {"u": u, "v": v}


class TaylorVortexParticleParams(TaylorVortexParams):
    """Taylor's vortex on particles: a square lattice in the periodic unit box (n a square
    number), each particle moving with the exact velocity at its position and carrying the
    vortex's pressure as its head."""

    h_over_spacing: FiniteFloat = Field(2.7, gt=0, description="support radius / particle spacing (~23 neighbours)")


def _taylor_vortex_particles(params: TaylorVortexParticleParams, n: int, rng: np.random.Generator) -> dict:
    from .metrics import taylor_vortex, taylor_vortex_head

    x, y, spacing = _square_lattice(n)
    vx, vy = taylor_vortex(x, y, 0.0, 0.0, params.speed, params.core_radius)
    head = taylor_vortex_head(x, y, 0.0, 0.0, params.speed, params.core_radius)
    return _periodic_lattice(x, y, vx, vy, spacing, head, params)


def _taylor_vortex_validation(params: TaylorVortexParams, solver: BaseModel) -> str:
    nu = _viscosity(solver)
    if nu is None:
        return "none: the exact vortex diffuses with the viscosity, and solver.viscosity is auto; set a number"
    re = f"Re = {params.speed * params.core_radius / nu:.4g}" if nu > 0 else "inviscid (steady)"
    return f"Taylor's exact decaying vortex (viscosity {nu:g}, core radius {params.core_radius:g}, {re})"


def _taylor_vortex_metrics(state: dict, time: float, params: TaylorVortexParams, solver: BaseModel) -> dict:
    """Velocity against the exact vortex at the frame's time, over the whole box: cell centres
    (grids) or particle positions (particles)."""
    from .metrics import taylor_vortex_error

    return _velocity_against(state, solver, lambda u, v, x, y, nu: taylor_vortex_error(
        u, v, x, y, time, nu, params.speed, params.core_radius))


def _collide_grid(params: CollideGridParams, n: int, rng: np.random.Generator) -> dict:
    side = math.isqrt(n)
    centres = (np.arange(side) + 0.5) / side
    X, Y = np.meshgrid(centres, centres)
    w, half_gap = params.width, params.gap / 2
    rows = np.abs(Y - 0.5) <= w / 2
    left = rows & (X >= 0.5 - half_gap - w) & (X <= 0.5 - half_gap)
    right = rows & (X >= 0.5 + half_gap) & (X <= 0.5 + half_gap + w)
    density = params.density * (left | right)
    u = params.speed * (left.astype(float) - right.astype(float))
    return {"density": density, "u": u, "v": np.zeros_like(u), "dye": params.density * right}


def _obstacle_grid(params: ObstacleGridParams, n: int, rng: np.random.Generator) -> dict:
    side = math.isqrt(n)
    centres = (np.arange(side) + 0.5) / side
    X, Y = np.meshgrid(centres, centres)
    band = (X < 0.05) & (Y >= params.dye_band[0]) & (Y <= params.dye_band[1])
    zero = np.zeros((side, side))
    return {"density": zero, "u": np.ones((side, side)), "v": zero.copy(), "density_source": params.dye_rate * band}


def _lattice(n: int, blocks: list[tuple[float, float, float, float]], h_over_spacing: float):
    """n particles at one spacing filling the rectangles (x0, y0, width, height), in order."""
    area = sum(w * h for _, _, w, h in blocks)
    spacing = math.sqrt(area / n)
    xs, ys, which, placed = [], [], [], 0
    for b, (x0, y0, w, h) in enumerate(blocks):
        count = n - placed if b == len(blocks) - 1 else round(n * w * h / area)
        placed += count
        columns = max(1, round(w / spacing))
        k = np.arange(count)
        xs.append(x0 + (k % columns + 0.5) * spacing)
        ys.append(y0 + (k // columns + 0.5) * spacing)
        which.append(np.full(count, b))
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(which), spacing


def _blocks_state(params, n, blocks, velocities=None, obstacles=()):
    x, y, fluid, spacing = _lattice(n, blocks, params.h_over_spacing)
    size = params.size
    h = params.h_over_spacing * spacing
    vx, vy = np.zeros(n), np.zeros(n)
    if velocities:
        for b, (bx, by) in enumerate(velocities):
            vx[fluid == b], vy[fluid == b] = bx, by
    fall = math.sqrt(2 * math.hypot(*params.gravity) * max(float(y.max()), spacing))
    speed = max(fall, float(np.abs(vx).max()), float(np.abs(vy).max()), 1e-3)
    return {"x": x * size, "y": y * size, "vx": vx, "vy": vy, "size": size, "h": h * size,
            "area": lattice_area(spacing * size, h * size), "spacing": spacing * size, "gravity": params.gravity,
            "reference_speed": speed,
            "walls": True, "fluid": fluid, "obstacles": tuple((cx * size, cy * size, r * size) for cx, cy, r in obstacles)}


def _drop(params: DropParams, n: int, rng: np.random.Generator) -> dict:
    w = params.width
    return _blocks_state(params, n, [(params.center - w / 2, params.bottom, w, w)])


def _collide_particles(params: CollideParticleParams, n: int, rng: np.random.Generator) -> dict:
    w, half_gap = params.width, params.gap / 2
    return _blocks_state(params, n, [(0.5 - half_gap - w, 0.5 - w / 2, w, w), (0.5 + half_gap, 0.5 - w / 2, w, w)],
                         velocities=[(params.speed, 0.0), (-params.speed, 0.0)])


def _obstacle_particles(params: ObstacleParams, n: int, rng: np.random.Generator) -> dict:
    return _blocks_state(params, n, [(0.02, 0.5 - params.height / 2, params.width, params.height)],
                         velocities=[(params.speed, 0.0)], obstacles=(params.cylinder,))


def _cavity_validation(params: CavityParams, solver: BaseModel) -> str:
    from .metrics import cavity_reference

    return cavity_reference(solver.viscosity)[1]


def _cavity_metrics(state: dict, time: float, params: CavityParams, solver: BaseModel) -> dict:
    """The centrelines against Ghia's table of this run's Re (1 / viscosity); nothing where
    there is none (``_cavity_validation`` says so)."""
    from .metrics import cavity_error, cavity_reference

    re = cavity_reference(solver.viscosity)[0]
    return {} if re is None else cavity_error(state["u"], state["v"], re)


def _cavity_profiles(state: dict, params: CavityParams, solver: BaseModel) -> list[dict]:
    """The centreline velocities at Ghia et al.'s points of this run's Re, beside theirs."""
    from .metrics import cavity_profiles, cavity_reference

    re = cavity_reference(solver.viscosity)[0]
    if re is None:
        return []
    p = cavity_profiles(state["u"], state["v"], re)
    return [{"profile": f"{axis} on the centreline", "position": float(x), "value": float(value), "published": float(ref)}
            for axis in ("u", "v")
            for x, value, ref in zip(p[f"{axis}_position"], p[axis], p[f"{axis}_ghia"])]


def _dam_break_metrics(state: dict, time: float, params: "DamBreakParams", solver: BaseModel) -> dict:
    """The surge front against Martin & Moyce (1952), gate-corrected and raw, and Koshizuka & Oka
    (1996), whose columns were twice as tall as wide."""
    from .metrics import dam_break_front

    width = params.width * params.size
    spacing = math.sqrt(params.width * params.height * params.size ** 2 / len(state["x"]))
    return dam_break_front(state, time, width, math.hypot(*params.gravity), params.h_over_spacing * spacing,
                           params.height * params.size, params.gate_shift)


def _random_particles(params: RandomParticleParams, n: int, rng: np.random.Generator) -> dict:
    size = params.size
    h = 0.5 * size / math.sqrt(n)
    speed = max(abs(params.velocity[0]), abs(params.velocity[1]), math.sqrt(2 * math.hypot(*params.gravity) * size))
    return {
        "x": rng.uniform(0.0, size, n), "y": rng.uniform(0.0, size, n),
        "vx": rng.uniform(*params.velocity, size=n), "vy": rng.uniform(*params.velocity, size=n),
        "size": size, "h": h, "area": size * size / 4 / n, "gravity": params.gravity,
        "reference_speed": speed, "walls": True,
    }


def lattice_area(spacing: float, h: float) -> float:
    """Area per particle that puts a square lattice of this spacing exactly at rest density:
    1 / sum of the poly6 kernel over the lattice (its continuum value is spacing^2)."""
    reach = int(h / spacing) + 1
    a, b = np.meshgrid(np.arange(-reach, reach + 1), np.arange(-reach, reach + 1))
    r2 = (a * a + b * b).ravel() * spacing * spacing
    r2 = r2[r2 < h * h]
    return 1.0 / float(np.sum(4.0 / (math.pi * h ** 8) * (h * h - r2) ** 3))


def _dam_break(params: DamBreakParams, n: int, rng: np.random.Generator) -> dict:
    size = params.size
    width, height = params.width * size, params.height * size
    spacing = math.sqrt(width * height / n)
    columns = max(1, round(width / spacing))
    k = np.arange(n)
    x = (k % columns + 0.5) * spacing
    y = (k // columns + 0.5) * spacing
    gravity = math.hypot(*params.gravity)
    speed = math.sqrt(2 * gravity * max(y.max(), spacing))
    # the column at rest under gravity: hydrostatic pressure below its top (fluid whose first frame
    # starts from a pressure it already has; Mueller's density sum ignores it)
    head = max(-params.gravity[1], 0.0) * (float(y.max()) + 0.5 * spacing - y)
    return {
        "x": x, "y": y, "vx": np.zeros(n), "vy": np.zeros(n), "size": size, "h": params.h_over_spacing * spacing,
        "area": lattice_area(spacing, params.h_over_spacing * spacing), "spacing": spacing, "head": head,
        "gravity": params.gravity, "reference_speed": speed, "walls": params.walls,
    }


def _gravity(params) -> Requirements:
    return Requirements(density=False, gravity=any(params.gravity))


BUILTIN: tuple[Scene, ...] = (
    Scene(
        name="random",
        description="the essay's scene: uniform random density and velocity per cell, or random particles",
        variants={"grid": Variant(RandomGridParams, _random_grid, lambda p: Requirements()),
                  "particles": Variant(RandomParticleParams, _random_particles, _gravity)},
    ),
    Scene(
        name="plume",
        description="a small density and velocity source in a large, mostly empty box",
        variants={"grid": Variant(PlumeParams, _plume_grid,
                                  lambda p: Requirements(sources=p.density_rate != 0 or p.lift != 0, buoyancy=p.buoyancy > 0,
                                         sinks=p.sink_rate > 0))},
    ),
    Scene(
        name="cavity",
        description="the lid-driven cavity: a closed box whose top wall slides at unit speed (Re = 1/viscosity)",
        variants={"grid": Variant(CavityParams, _cavity_grid, lambda p: Requirements(density=False, lid=True),
                                  metrics=_cavity_metrics, profiles=_cavity_profiles,
                                  validation=_cavity_validation, error="ghia_rms")},
    ),
    Scene(
        name="taylor_green",
        description="the decaying Taylor-Green vortex in a periodic box, against its exact solution (Re = U/viscosity)",
        variants={"grid": Variant(TaylorGreenParams, _taylor_green_grid,
                                  lambda p: Requirements(density=False, periodic=True),
                                  metrics=_taylor_green_metrics, validation=_taylor_green_validation,
                                  error="tg_l2_velocity"),
                  "particles": Variant(TaylorGreenParticleParams, _taylor_green_particles,
                                       lambda p: Requirements(density=False, periodic=True),
                                       metrics=_taylor_green_metrics, validation=_taylor_green_validation,
                                       error="tg_l2_velocity")},
    ),
    Scene(
        name="taylor_vortex",
        description="Taylor's decaying vortex, small in a large box at rest, against its exact solution "
                    "(Re = U r_c / viscosity)",
        variants={"grid": Variant(TaylorVortexParams, _taylor_vortex_grid, lambda p: Requirements(density=False),
                                  metrics=_taylor_vortex_metrics, validation=_taylor_vortex_validation,
                                  error="taylor_vortex_l2_velocity"),
                  "particles": Variant(TaylorVortexParticleParams, _taylor_vortex_particles,
                                       lambda p: Requirements(density=False, periodic=True),
                                       metrics=_taylor_vortex_metrics, validation=_taylor_vortex_validation,
                                       error="taylor_vortex_l2_velocity")},
    ),
    Scene(
        name="collide",
        description="two bodies of fluid thrown at each other (the essay's Figure 1); two fluids told apart",
        variants={"grid": Variant(CollideGridParams, _collide_grid, lambda p: Requirements(two_fluids=True)),
                  "particles": Variant(CollideParticleParams, _collide_particles,
                                       lambda p: Requirements(density=False, gravity=any(p.gravity), free_surface=True,
                                                              two_fluids=True))},
    ),
    Scene(
        name="obstacle",
        description="flow past a cylinder: a channel (grids) or a block of fluid moving right (particles)",
        variants={"grid": Variant(ObstacleGridParams, _obstacle_grid,
                                  lambda p: Requirements(sources=p.dye_rate > 0, inflow=True, obstacles=(p.cylinder,))),
                  "particles": Variant(ObstacleParams, _obstacle_particles,
                                       lambda p: Requirements(density=False, gravity=any(p.gravity), free_surface=True,
                                                              obstacles=(p.cylinder,)))},
    ),
    Scene(
        name="drop",
        description="a block of fluid let go in the air, falling and splashing on the floor (Figures 7-9)",
        variants={"particles": Variant(DropParams, _drop,
                                       lambda p: Requirements(density=False, gravity=any(p.gravity), free_surface=True))},
    ),
    Scene(
        name="dam_break",
        description="a block of fluid at rest spacing collapsing under gravity in a closed box",
        variants={"particles": Variant(DamBreakParams, _dam_break,
                                       lambda p: Requirements(density=False, gravity=any(p.gravity), free_surface=True),
                                       metrics=_dam_break_metrics)},
    ),
)
"""fluidsim's own scenes, in the order they are listed, registered through its ``fluidsim.scenes``
entry point (pyproject.toml) as a plugin's are."""

