"""Mueller-style SPH (Schuermann's 2D implementation), with two neighbour searches.

One frame runs, ``substeps`` times with dt / substeps:
  1. neighbours  the CSR list of pairs within h: all pairs (sph-brute, O(n^2)) or linked cells of
                 size >= h with particle data kept in cell order (sph-grid, O(n))
  2. density     rho and p = k (rho - rho0) from the list
  3. forces      pressure (spiky), viscosity and gravity accelerations from the list
  4. integrate   forward Euler, walls reflecting with damping
Stages 2-4 are the same kernels for both algorithms: they differ only in stage 1.

The time-step bound (diagnostic ``dt_limit``) is the smallest of the CFL limit
cfl h / (c0 + max|v|), the force limit 0.25 sqrt(h / max|a|) and the viscous limit
0.125 h^2 / nu. ``substeps: auto`` takes ceil(dt / bound) substeps, from the bound at the end
of the previous frame.
"""
from __future__ import annotations

import math

import numpy as np

from ...kernels.cells import (NEIGHBOUR_DTYPE, compact_rows, empty_neighbours, pairs_brute, pairs_cells,
                             permute_particles, permute_values, prefix_offsets)
from ...kernels.sph import (MUELLER, WALLS_OPEN, WALLS_PERIODIC, WALLS_REFLECT, collide_circles, compute_density,
                           compute_forces, integrate, max_value, particle_summary, shift_particles)
from ...kernels.wcsph import (GAMMA, WCSPH, box_walls, continuity, integrate_wcsph, internal_energy,
                             lattice_gradient_moment, wall_pressure, wcsph_forces)
from ...kernels._jit import for_threads
from ...registry import Requirements
from ..base import Solver, Stage
from .params import SPHParams
from .stages import artificial_viscosity_of, shift_passes_of, shifting_of

_THREADED = (compute_density, compute_forces, shift_particles, continuity, wall_pressure, wcsph_forces, pairs_brute,
             pairs_cells, compact_rows, permute_particles, permute_values)
"""The parallel kernels of the stages: each solver takes them, or their serial twins (threads = 1)."""

AUTO_VISCOSITY_ALPHA = 0.5
"""``viscosity: auto`` is nu = alpha h c0 / 8; 0.1 left a resting column jittering forever."""

MAX_AUTO_SUBSTEPS = 100_000
"""``substeps: auto`` never takes more than this many substeps in one frame."""


class SPHSolver(Solver):
    """State and stages 2-4, shared by both searches; subclasses provide ``neighbours``."""

    SCALARS = ("last_substeps", "frame_dt", "wall_hits")

    def __init__(self, state: dict, params: SPHParams, threads: int = 1, requires: Requirements = Requirements()):
        dtype = self._plan(params, requires)
        f = self.ftype
        self.wcsph = params.formulation == "wcsph"
        n = len(state["x"])
        self.n = n
        size, h = float(state["size"]), float(state["h"])
        self.size_value, self.h_value = size, h
        self.walls = bool(state["walls"])
        self.periodic = bool(state.get("periodic", False))
        spacing = float(state.get("spacing", math.sqrt(float(state["area"]))))
        wall_x, wall_y = (box_walls(size, spacing, h) if self.wcsph and self.walls and not self.periodic
                          else (np.zeros(0), np.zeros(0)))
        self.n_walls = len(wall_x)
        total = n + self.n_walls
        # copies: the solver owns its state (ascontiguousarray would alias the scene's arrays); the
        # wall particles (wcsph) follow the fluid, at rest
        self.x, self.y = (np.concatenate([np.asarray(state[k], dtype), w.astype(dtype)])
                          for k, w in (("x", wall_x), ("y", wall_y)))
        self.vx, self.vy = (np.concatenate([np.asarray(state[k], dtype), np.zeros(self.n_walls, dtype)])
                            for k in ("vx", "vy"))
        self.ids = np.arange(total, dtype=np.int64)
        self.rho = np.full(total, params.rest_density, dtype)
        self.p = np.zeros(total, dtype)
        self.ax, self.ay, self.a2, self.v2 = (np.zeros(total, dtype) for _ in range(4))
        self.drho = np.zeros(total, dtype) if self.wcsph else None
        self.counts = np.zeros(total, np.int64)
        self.offsets = np.zeros(total + 1, np.int64)
        self.neighbours = empty_neighbours(16 * total)
        self.width = 32  # a search's row per particle (widened when a particle has more neighbours)
        self.rows = np.empty(total * (self.width + 1), NEIGHBOUR_DTYPE)
        # Mueller's density sum puts the lattice at rest density with m = rho0 x its area;
        # WCSPH's continuity density starts at rho0 (or the scene's pressure), m = rho0 spacing^2
        # over the lattice's gradient moment (exact gradients on the lattice)
        volume = spacing ** 2 / lattice_gradient_moment(spacing, h) if self.wcsph else float(state["area"])
        self.mass_value = params.rest_density * volume
        if params.stiffness == "auto":  # k = c0^2 with c0 = 10 x the scene's reference speed
            stiffness = (10.0 * float(state["reference_speed"])) ** 2
        else:
            stiffness = float(params.stiffness)
        self.sound_speed = math.sqrt(stiffness)
        if params.viscosity != "auto":
            self.nu = float(params.viscosity)
        else:
            self.nu = 0.0 if self.wcsph else AUTO_VISCOSITY_ALPHA * h * self.sound_speed / 8
        self.boundary = np.int64(WALLS_PERIODIC if self.periodic else WALLS_REFLECT if self.walls else WALLS_OPEN)
        self.circles = np.array(state.get("obstacles", ()), dtype=dtype).reshape(-1, 3)
        self.fluid = np.asarray(state["fluid"], np.int64) if requires.two_fluids else None
        # scalars in the state's dtype, cast once
        self.size, self.h, self.h2, self.mass = f(size), f(h), f(h * h), f(self.mass_value)
        self.poly6 = f(4.0 / (math.pi * h ** 8))
        self.spiky = f(30.0 / (math.pi * h ** 5))
        self.visc = f(40.0 / (math.pi * h ** 5))
        self.rest_density, self.stiffness = f(params.rest_density), f(stiffness)
        self.mu = f(params.rest_density * self.nu)
        self.gx, self.gy = f(state["gravity"][0]), f(state["gravity"][1])
        self.damping = f(params.wall_damping)
        self.period = f(size) if self.periodic else None  # the minimum-image box of the pair loops (None: none)
        if self.wcsph:
            self.tait_b_value = params.rest_density * stiffness / GAMMA
            self.tait_b = f(self.tait_b_value)
            self.wendland = f(7.0 / (math.pi * h ** 2))
            self.wendland_gradient = f(140.0 / (math.pi * h ** 4))
            self.smoothing = f(h / 2)
            self.alpha_c0 = f(artificial_viscosity_of(params) * self.sound_speed)
            self.diffusion = f(2.0 * params.density_diffusion * (h / 2) * self.sound_speed)
            self.hydrostatic = f(params.rest_density / stiffness)
            self.four_nu = f(4.0 * self.nu)
            self.dynamic_walls = params.wall_particles == "dynamic"
            head = state.get("head")  # the scene's initial pressure / rho0 (hydrostatic, a vortex's)
            if head is not None:  # the inverse Tait equation, vectorised (tait_density's, floor included)
                base = 1.0 + params.rest_density * np.asarray(head, np.float64) / self.tait_b_value
                self.rho[:n] = np.where(base > 0.0, params.rest_density * np.abs(base) ** (1.0 / GAMMA),
                                        0.5 * params.rest_density)
        self.constants = self._constants()  # the formulation's constants bundle, built once
        self.rates = (self.ax, self.ay, self.a2)
        # the threaded kernels, or their serial twins on one thread (no parallel compile)
        for kernel in _THREADED:
            setattr(self, "_" + kernel.__name__, for_threads(kernel, threads))
        self._shift = None  # the shifts' scratch, made on first use
        self.last_substeps = 1
        self.frame_dt = float("nan")
        self.wall_hits = 0
        self._setup_search()

    def _constants(self) -> tuple:
        """The formulation's constants bundle (kernels.sph.MUELLER or kernels.wcsph.WCSPH), in the
        order its names give, from the scalars cast above."""
        if self.wcsph:
            named = {"nfluid": self.n, "mass": self.mass, "support": self.h, "smoothing": self.smoothing,
                     "w_coefficient": self.wendland, "f_coefficient": self.wendland_gradient,
                     "rest_density": self.rest_density, "tait_b": self.tait_b, "diffusion": self.diffusion,
                     "hydrostatic": self.hydrostatic, "alpha_c0": self.alpha_c0, "four_nu": self.four_nu,
                     "gx": self.gx, "gy": self.gy, "period": self.period}
            return tuple(named[name] for name in WCSPH)
        named = {"mass": self.mass, "support": self.h, "support2": self.h2, "poly6_coefficient": self.poly6,
                 "spiky_coefficient": self.spiky, "viscosity_coefficient": self.visc, "rest_density": self.rest_density,
                 "stiffness": self.stiffness, "mu": self.mu, "gx": self.gx, "gy": self.gy, "period": self.period}
        return tuple(named[name] for name in MUELLER)

    def particles(self) -> tuple:
        """The particle bundle (kernels.sph.PARTICLES), built at each call: linked cells swap the
        arrays for their cell-ordered copies every step."""
        return self.x, self.y, self.vx, self.vy, self.rho, self.p, self.ids

    def _setup_search(self) -> None:
        """Allocate what the neighbour search needs (linked cells only)."""

    # -- stages -------------------------------------------------------------------------
    def stages(self) -> list[Stage]:
        stages = {"neighbours": self.find_neighbours, "density": self.wcsph_density if self.wcsph else self.density,
                  "walls": self.wall_pressure, "forces": self.wcsph_forces if self.wcsph else self.forces,
                  "integrate": self.wcsph_integrate if self.wcsph else self.integrate, "shift": self.shift,
                  "obstacles": self.obstacles}
        return [(name, stages[name]) for name in self.names]

    def shift(self, dt: float) -> None:
        """Particle shifting after the step (positions only), ``shift_passes`` times over the step's
        neighbour list: a pass moves a particle by a small fraction of h, so the pairs within h
        are still (to that fraction) the listed ones."""
        if self._shift is None:
            self._shift = (np.zeros(self.n, self.x.dtype), np.zeros(self.n, self.x.dtype))
        shifting = self.ftype(shifting_of(self.params, self.requires) * self.h_value ** 2)
        for _ in range(shift_passes_of(self.params)):
            self._shift_particles(self.particles(), (self.offsets, self.neighbours), self.constants, self.spiky,
                                  shifting, self._shift)

    def obstacles(self, dt: float) -> None:
        """Collisions with the scene's solid circles, after the walls."""
        collide_circles(self.x, self.y, self.vx, self.vy, self.circles, self.damping)

    def substeps(self, dt: float) -> tuple[int, float]:
        if self.params.substeps != "auto":
            count = int(self.params.substeps)
        else:
            limit = self.dt_limit()
            count = 1 if not limit > 0 else min(MAX_AUTO_SUBSTEPS, max(1, math.ceil(dt / limit)))
        self.last_substeps, self.frame_dt = count, dt
        return count, dt / count

    def _search(self, search, *args) -> None:
        """Run a one-pass search into rows of ``self.width`` (widening them and searching again
        if a particle has more neighbours, rarely), then pack the rows into the CSR list."""
        while True:
            search(*args, self.counts, self.rows, self.width, self.period)
            widest = int(self.counts.max()) if self.counts.shape[0] else 0
            if widest <= self.width:
                break
            self.width = widest + widest // 4 + 4
            self.rows = np.empty(self.counts.shape[0] * (self.width + 1), NEIGHBOUR_DTYPE)
        total = prefix_offsets(self.counts, self.offsets)
        if total > self.neighbours.shape[0]:
            self.neighbours = empty_neighbours(int(total * 1.25) + 16)
        self._compact_rows(self.rows, self.width, self.offsets, self.neighbours)

    def density(self, dt: float) -> None:
        self._compute_density(self.particles(), (self.offsets, self.neighbours), self.constants)

    def forces(self, dt: float) -> None:
        self._compute_forces(self.particles(), (self.offsets, self.neighbours), self.constants, self.rates)

    def integrate(self, dt: float) -> None:
        integrate(self.x, self.y, self.vx, self.vy, self.ax, self.ay, self.ftype(dt), self.size, self.damping,
                  self.boundary, self.v2)

    # -- wcsph stages -------------------------------------------------------------------
    def wcsph_density(self, dt: float) -> None:
        """wcsph: the density's step (continuity and diffusion), then the fluid's pressure (Tait)."""
        self._continuity(self.particles(), (self.offsets, self.neighbours), self.constants, self.ftype(dt),
                         self.dynamic_walls, self.drho)

    def wall_pressure(self, dt: float) -> None:
        """wcsph: the wall particles' pressure and density from the fluid's (Adami et al. 2012);
        nothing in open space (dam_break with walls: false)."""
        if self.n_walls and not self.dynamic_walls:
            self._wall_pressure(self.particles(), (self.offsets, self.neighbours), self.constants)

    def wcsph_forces(self, dt: float) -> None:
        """wcsph: pressure, viscous and body accelerations from the stepped density."""
        self._wcsph_forces(self.particles(), (self.offsets, self.neighbours), self.constants, self.rates)

    def wcsph_integrate(self, dt: float) -> None:
        mode = np.int64(2 if self.periodic else 1 if self.walls else 0)
        self.wall_hits += int(integrate_wcsph(self.x, self.y, self.vx, self.vy, self.ax, self.ay, self.ids, self.n,
                                              self.ftype(dt), self.size, mode, self.v2))

    # -- observation --------------------------------------------------------------------
    def dt_limits(self) -> dict[str, float]:
        """The explicit time-step bound's parts on the current state: ``acoustic`` (CFL), ``force``
        and ``viscous`` (inf where there is no acceleration or no viscosity)."""
        vmax = math.sqrt(max_value(self.v2))
        amax = math.sqrt(max_value(self.a2))
        sound = self.sound_speed
        if self.wcsph:  # Tait's sound speed c0 (rho / rho0)^3 at the densest particle
            sound *= (max_value(self.rho) / self.params.rest_density) ** 3
        return {"acoustic": self.params.cfl * self.h_value / (sound + vmax),
                "force": 0.25 * math.sqrt(self.h_value / amax) if amax > 0 else math.inf,
                "viscous": 0.125 * self.h_value ** 2 / self.nu if self.nu > 0 else math.inf}

    def dt_limit(self) -> float:
        """The explicit time-step bound of the current state: the smallest of dt_limits'."""
        return min(self.dt_limits().values())

    def _fluid_arrays(self) -> tuple[np.ndarray, ...]:
        """x, y, vx, vy, rho of the fluid particles (the wall particles left out)."""
        if not self.n_walls:
            return self.x, self.y, self.vx, self.vy, self.rho
        fluid = self.ids < self.n
        return tuple(a[fluid] for a in (self.x, self.y, self.vx, self.vy, self.rho))

    def diagnostics(self) -> dict[str, float]:
        x, y, vx, vy, rho = self._fluid_arrays()
        energy, worst, mean, outside, px, py, _ = particle_summary(
            x, y, vx, vy, rho, self.mass_value, self.params.rest_density, self.size_value)
        # potential energy in the body force, from the origin (the box's lower-left corner)
        potential = -self.mass_value * (float(self.gx) * float(x.sum(dtype=np.float64))
                                        + float(self.gy) * float(y.sum(dtype=np.float64)))
        out = {
            "kinetic_energy": energy, "potential_energy": potential, "total_energy": energy + potential,
            "max_density_error": worst, "mean_density_error": mean,
            "mean_neighbours": float(self.offsets[self.n + self.n_walls]) / max(self.n + self.n_walls, 1),
            "outside": float(outside), "dt_limit": self.dt_limit(), "substeps": float(self.last_substeps),
            "momentum_x": px, "momentum_y": py,
        }
        if self.wcsph:  # the elastic energy stored in the compression, and the wall's failures
            # dynamic walls store elastic energy too: theirs is part of the total
            stored = self.rho if self.dynamic_walls else rho
            internal = internal_energy(stored, self.mass_value, self.params.rest_density, self.tait_b_value)
            out.update(internal_energy=internal, total_energy=energy + potential + internal,
                       max_height=float(y.max()) if len(y) else 0.0, wall_hits=float(self.wall_hits))
        return out

    def is_finite(self) -> bool:
        x, y, vx, vy, rho = self._fluid_arrays()
        return bool(particle_summary(x, y, vx, vy, rho, self.mass_value, self.params.rest_density, self.size_value)[6])

    def explain_instability(self) -> str:
        limit = self.dt_limit()
        step = self.frame_dt / self.last_substeps
        if math.isfinite(limit) and step > limit:
            return f"the step {step:.3g} exceeds the stability bound {limit:.3g}; use solver.substeps: auto"
        return ""

    def parcels(self) -> int:
        return self.n

    def state_arrays(self) -> dict[str, np.ndarray]:
        arrays = {k: getattr(self, k) for k in ("x", "y", "vx", "vy", "ids", "rho", "p", "ax", "ay", "a2", "v2",
                                                "counts", "offsets", "neighbours")}
        if self.wcsph:
            arrays["drho"] = self.drho
        return arrays | self._search_arrays()

    def _search_arrays(self) -> dict[str, np.ndarray]:
        return {}

    def restore(self, saved: dict[str, np.ndarray]) -> None:
        if saved["neighbours"].shape != self.neighbours.shape:  # the list grows with the pairs found
            self.neighbours = np.empty_like(saved["neighbours"])
        super().restore(saved)

    def export(self) -> dict[str, np.ndarray]:
        """x, y, vx, vy, rho in the particles' original order (the grid search reorders them)."""
        back = np.empty(self.n + self.n_walls, np.int64)
        back[self.ids] = np.arange(self.n + self.n_walls)
        back = back[:self.n]
        out = {k: getattr(self, k)[back].copy() for k in ("x", "y", "vx", "vy", "rho")}
        if self.fluid is not None:
            out["fluid"] = self.fluid.copy()
        return out

    def neighbour_sets(self, walls: bool = False) -> list[set[int]]:
        """Each fluid particle's neighbours, by original particle id (wall particles: ids from n up);
        walls=True: every particle's, the wall particles' rows after the fluid's."""
        total = self.n + self.n_walls
        back = np.empty(total, np.int64)
        back[self.ids] = np.arange(total)
        lists = [set(self.ids[self.neighbours[self.offsets[k]:self.offsets[k + 1]]].tolist()) for k in range(total)]
        return [lists[back[i]] for i in range(total if walls else self.n)]
