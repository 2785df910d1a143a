"""Stam's stable fluids on a uniform (n+2)^2 grid, in the essay's step order.

One frame (Ash 2006, as the essay timed it) is, after Stam's add_source where the scene has
sources (the plume):
  1. diffuse_velocity  u0, v0 <- implicit viscous diffusion of u, v (Gauss-Seidel)
  2. project           make (u0, v0) divergence-free (u, v serve as pressure/divergence scratch)
  3. advect_velocity   u, v <- (u0, v0) carried along itself (semi-Lagrangian)
  4. reproject         make (u, v) divergence-free (u0, v0 serve as scratch)
  5. diffuse_density   d0 <- implicit diffusion of d
  6. advect_density    d <- d0 carried along (u, v)
Buffers are reused as Ash reuses them, so the state is six (n+2)^2 arrays.

Each diffusion solve starts from the field being diffused: every Gauss-Seidel update is then
a convex combination of values already in range, so the discrete maximum principle holds
after any number of sweeps, as the advection's bilinear interpolation does. Each pressure
solve starts from zero, as in Stam's code.

References: J. Stam, "Stable Fluids", SIGGRAPH 1999; J. Stam, "Real-Time Fluid Dynamics for
Games", GDC 2003; M. Ash, "Fluid Simulation for Dummies", 2006.
"""
from __future__ import annotations

import numpy as np

from ...kernels import multigrid as mg
from ...kernels.boundaries import (CHANNEL_P, CHANNEL_X, CHANNEL_Y, LID_X, NO_SLIP_Y, PERIODIC, SCALAR,
                                   X_COMPONENT, Y_COMPONENT, apply_solids, set_bnd)
from ...kernels.fields import field_summary
from ...kernels.projection import max_abs_divergence
from ...kernels.sources import add_source, clamp_share, decay
from ...registry import Requirements
from ..base import Solver, core_margin
from ..stam import CarriedScalars, FixedSubsteps
from .factories import Mask, make_advect, make_divergence, make_solve, make_subtract, make_sweeps
from .params import EulerianParams


class EulerianSolver(FixedSubsteps, CarriedScalars, Solver):
    """Uniform-grid stable fluids; fields are ``(side+2, side+2)`` arrays indexed ``[y, x]``."""

    name = "eulerian"

    def __init__(self, fields: dict[str, np.ndarray], params: EulerianParams, threads: int = 1,
                 requires: Requirements = Requirements()):
        dtype = self._plan(params, requires)
        density = fields["density"] if "density" in fields else np.zeros_like(fields["u"])
        side = density.shape[0]
        if density.shape != (side, side) or fields["u"].shape != (side, side) or fields["v"].shape != (side, side):
            raise ValueError(f"fields must be square (side, side) arrays, got {density.shape}")
        self.side = side
        # set_bnd codes of u and v: Stam's walls, or a lid-driven box (no-slip, sliding top)
        self.bx, self.by = (np.int64(LID_X), np.int64(NO_SLIP_Y)) if requires.lid else \
            (np.int64(CHANNEL_X), np.int64(CHANNEL_Y)) if requires.inflow else \
            (np.int64(PERIODIC), np.int64(PERIODIC)) if requires.periodic else \
            (np.int64(X_COMPONENT), np.int64(Y_COMPONENT))
        self.bp = np.int64(CHANNEL_P if requires.inflow else PERIODIC if requires.periodic else SCALAR)  # the pressure's
        self.bd = np.int64(PERIODIC if requires.periodic else SCALAR)  # the density's and the dye's
        shape = (side + 2, side + 2)
        self.d, self.u, self.v = (np.zeros(shape, dtype) for _ in range(3))
        self.d0, self.u0, self.v0 = (np.zeros(shape, dtype) for _ in range(3))
        self.d[1:-1, 1:-1] = density
        self.u[1:-1, 1:-1] = fields["u"]
        self.v[1:-1, 1:-1] = fields["v"]
        if requires.two_fluids:  # the second fluid's dye, carried like the density
            self.e, self.e0 = np.zeros(shape, dtype), np.zeros(shape, dtype)
            self.e[1:-1, 1:-1] = fields["dye"]
            set_bnd(self.bd, self.e)
        set_bnd(self.bd, self.d)
        set_bnd(self.bx, self.u)
        set_bnd(self.by, self.v)
        # sources (the plume): rates per cell, zero on the boundary; none means no add_sources stage
        self.sources = {}
        for key, name in (("density_source", "d"), ("u_source", "u"), ("v_source", "v")):
            if key in fields and np.any(fields[key]):
                rate = np.zeros(shape, dtype)
                rate[1:-1, 1:-1] = fields[key]
                self.sources[name] = rate
        self.sink = None
        if requires.sinks:  # decay rate per cell, zero on the boundary
            self.sink = np.zeros(shape, dtype)
            self.sink[1:-1, 1:-1] = fields["density_sink"]
        self._buoyancy = float(fields.get("buoyancy", 0.0))
        # warm start: one persistent pressure per projection, kept from frame to frame
        self.pressures = (np.zeros(shape, dtype), np.zeros(shape, dtype)) if params.warm_start else None
        self.fluid = None
        mask = self._mask_obstacles(requires.obstacles) if requires.obstacles else None
        back = np.zeros(shape, dtype) if params.advection == "maccormack" else None  # the backward trace's scratch
        # each stage's kernel, chosen once (factories.py)
        self._advect = make_advect(params, requires, threads, mask, back)
        self._divergence = make_divergence(threads, mask)
        self._subtract = make_subtract(threads, mask)
        params = self._schedule(params, threads, mask, side, dtype, requires)
        self._solve = make_solve(params, make_sweeps(params, threads, mask), side, dtype)
        # Scalars cast once to the state's dtype so that float32 stays float32 in the kernels.
        self._half_h = self.ftype(0.5 / side)
        self._half_n = self.ftype(0.5 * side)
        self._quarter = self.ftype(0.25)
        self._one = self.ftype(1.0)
        self._coefficients: dict[float, tuple] = {}

    def _schedule(self, params, threads: int, mask, side: int, dtype, requires):
        """``params`` with its schedule resolved where it can be without measuring (set, jit off,
        the wisdom's); else the wavefront for now, and ``prepare`` probes. Under ``auto`` the run's
        (params, threads, mask, side, dtype, boundary) stay in ``_auto`` for the probe and the
        warm-up, and ``_probe`` holds the wisdom's key while a probe is owed."""
        from . import schedule

        self._choices, self._probe, self._auto = {}, None, None
        if not schedule.runs_lexicographic(params, mask is not None):  # red-black reads no schedule
            return params
        boundary = "obstacles" if mask is not None else "periodic" if requires.periodic else "walls"
        if params.schedule == "auto":
            self._auto = (params, threads, mask, side, dtype, boundary)
        entry_key = schedule.key(side, dtype, boundary, threads, schedule.solve_of(params))
        chosen, self._choices = schedule.lookup(params, entry_key)
        if chosen is None:  # only under auto (lookup resolves a set schedule and jit off)
            self._probe = entry_key
            chosen = "wavefront"
        return params.model_copy(update={"schedule": chosen})

    def prepare(self, dt: float) -> None:
        """``schedule: auto`` without wisdom for this run: time a frame with each candidate from
        the initial state (restored after each, so the run starts from it), alternating, and keep
        the faster (schedule.py). In the set-up, never in a frame."""
        if self._probe is None:
            return
        import statistics
        import time

        from . import schedule

        entry_key, (params, threads, mask, side, dtype, boundary) = self._probe, self._auto
        self._probe = None
        start = time.perf_counter()
        saved = self.checkpoint()
        solves = {name: make_solve(params.model_copy(update={"schedule": name}),
                                   make_sweeps(params.model_copy(update={"schedule": name}), threads, mask), side, dtype)
                  for name in schedule.candidates(threads, mask is not None, schedule.calls_of(params, side), boundary)}
        times: dict[str, list[float]] = {name: [] for name in solves}
        warm = 0.0
        for name, solve in solves.items():  # compile (a cold process) and warm the caches
            self._solve = solve
            began = time.perf_counter()
            self.step(dt)
            warm = max(warm, time.perf_counter() - began)
            self.restore(saved)
        for _ in range(schedule.rounds_for(warm)):
            for name, solve in solves.items():
                self._solve = solve
                began = time.perf_counter()
                self.step(dt)
                times[name].append((time.perf_counter() - began) * 1e3)
                self.restore(saved)
        frame_ms = {name: statistics.median(found) for name, found in times.items()}
        best, self._choices = schedule.keep(entry_key, frame_ms, (time.perf_counter() - start) * 1e3)
        self._solve = solves[best]

    def choices(self) -> dict:
        return dict(self._choices)

    def _mask_obstacles(self, circles) -> Mask:
        """Cells whose centre lies in a circle (x, y, r in box lengths) become solid: empty, still."""
        side = self.side
        centres = (np.arange(side + 2) - 0.5) / side
        X, Y = np.meshgrid(centres, centres)
        solid = np.zeros((side + 2, side + 2), bool)
        for cx, cy, r in circles:
            solid |= (X - cx) ** 2 + (Y - cy) ** 2 <= r * r
        solid[0, :] = solid[-1, :] = solid[:, 0] = solid[:, -1] = False  # the box's walls are set_bnd's
        self.fluid = ~solid
        self.fluid[0, :] = self.fluid[-1, :] = self.fluid[:, 0] = self.fluid[:, -1] = False
        self.solids = np.argwhere(solid).astype(np.int64)
        for name in ("d", "u", "v"):
            getattr(self, name)[solid] = 0
        for rate in self.sources.values():
            rate[solid] = 0
        apply_solids(np.int64(SCALAR), self.d, self.fluid, self.solids)
        apply_solids(self.bx, self.u, self.fluid, self.solids)
        apply_solids(self.by, self.v, self.fluid, self.solids)
        start = np.searchsorted(self.solids[:, 0], np.arange(side + 3)).astype(np.int64)  # solids are in row order
        return Mask(self.fluid, self.solids, start)

    def exercise(self) -> None:
        """Compile multigrid's restriction and prolongation, which a grid too small to coarsen
        (the 4x4 warm-up scene) never reaches; and under ``schedule: auto`` the sweeps of every
        schedule the wisdom chose on this CPU for runs like this one at any size, since the run
        this warm-up stands for may read another choice at its own size (measured: a cached
        trial at 1024^2 compiled the skewed wavefront in frame 1, 1.3 s, after a warm-up at 4x4
        that probed only the schedules of its own size)."""
        f = self.ftype
        if self._auto is not None:
            from . import schedule

            params, threads, mask, _, dtype, boundary = self._auto
            for name in schedule.chosen_here(dtype, boundary, threads, schedule.solve_of(params)):
                sweep = make_sweeps(params.model_copy(update={"schedule": name}), threads, mask)
                sweep(self.bd, self.d.copy(), self.d0.copy(), f(0.1), f(1.0 / 1.4), 1)
        if self.params.linear_solver != "multigrid":
            return
        fine, coarse = np.zeros((6, 6), self.d.dtype), np.zeros((4, 4), self.d.dtype)
        mg.restrict_residual(self.bp, fine, fine.copy(), f(1.0), f(4.0), coarse, coarse.copy())
        mg.prolong_add(self.bp, coarse, fine)
        if self.params.tolerance is not None:
            mg.residual_norm(fine, fine, f(1.0), f(4.0))

    # -- coefficients -------------------------------------------------------------------
    def _coeffs(self, dt: float):
        """(a_visc, 1/(1+4 a_visc), a_diff, 1/(1+4 a_diff), dt0) in the state dtype, cached by dt."""
        found = self._coefficients.get(dt)
        if found is None:
            n2 = float(self.side) ** 2
            a_visc = dt * self.params.viscosity * n2
            a_diff = dt * self.params.diffusion * n2
            f = self.ftype
            found = (f(a_visc), f(1.0 / (1.0 + 4.0 * a_visc)), f(a_diff), f(1.0 / (1.0 + 4.0 * a_diff)), f(dt * self.side))
            self._coefficients[dt] = found
        return found

    # -- stages -------------------------------------------------------------------------
    def add_sources(self, dt: float) -> None:
        """Stam's add_source for every sourced field: x += dt * rate."""
        step = self.ftype(dt)
        for name, rate in self.sources.items():
            add_source(getattr(self, name), rate, step)

    def sinks(self, dt: float) -> None:
        """Density removed in the sink: d *= max(0, 1 - dt * rate)."""
        decay(self.d, self.sink, self.ftype(dt))

    def buoyancy(self, dt: float) -> None:
        """v += dt * buoyancy * d: lighter-than-air smoke rises where it is dense (Stam 2003)."""
        add_source(self.v, self.d, self.ftype(dt * self._buoyancy))

    def diffuse_velocity(self, dt: float) -> None:
        a, c_recip, _, _, _ = self._coeffs(dt)
        np.copyto(self.u0, self.u)
        np.copyto(self.v0, self.v)
        self._solve(self.bx, self.u0, self.u, a, c_recip, self.params.iterations)
        self._solve(self.by, self.v0, self.v, a, c_recip, self.params.iterations)

    def _project(self, u, v, p, div, which: int) -> None:
        self._divergence(u, v, div, p, self._half_h)  # p is zeroed: Stam's cold start
        if self.pressures is not None:
            p = self.pressures[which]  # warm start: last frame's pressure of this projection
        self._solve(self.bp, p, div, self._one, self._quarter, self.params.iterations)
        self._subtract(u, v, p, self._half_n, self.bx, self.by)

    def project(self, dt: float) -> None:
        if "diffuse_velocity" not in self.names:  # no viscosity: project the velocity itself
            np.copyto(self.u0, self.u)
            np.copyto(self.v0, self.v)
        self._project(self.u0, self.v0, self.u, self.v, 0)

    def advect_velocity(self, dt: float) -> None:
        dt0 = self._coeffs(dt)[4]
        self._advect(self.bx, self.u, self.u0, self.u0, self.v0, dt0)
        self._advect(self.by, self.v, self.v0, self.u0, self.v0, dt0)

    def reproject(self, dt: float) -> None:
        self._project(self.u, self.v, self.u0, self.v0, 1)

    def _diffuse_scalar(self, x, x0, dt: float) -> None:
        """x0 <- implicit diffusion of x (the density's or the dye's)."""
        _, _, a, c_recip, _ = self._coeffs(dt)
        np.copyto(x0, x)
        self._solve(self.bd, x0, x, a, c_recip, self.params.iterations)

    def _advect_scalar(self, x, x0, diffused: bool, dt: float) -> None:
        """x <- x0 carried along (u, v); without a diffusion stage, x itself is carried."""
        if not diffused:
            np.copyto(x0, x)
        self._advect(self.bd, x, x0, self.u, self.v, self._coeffs(dt)[4])

    def advect_dye(self, dt: float) -> None:
        """The dye carried like the density; with MacCormack, whose limiter bounds each field by its
        own extremes only, then held within [0, density] (measured: up to 2% of the density's
        maximum above it otherwise, a share of 1.45 where the density is thin)."""
        super().advect_dye(dt)
        if self.params.advection == "maccormack":
            clamp_share(self.e, self.d)

    # -- observation --------------------------------------------------------------------
    def diagnostics(self) -> dict[str, float]:
        mass, energy, d_min, d_max, speed, _ = field_summary(self.d, self.u, self.v)
        if self.fluid is not None:  # solids hold ghost values, not fluid
            fluid = self.fluid
            d, u, v = (a[fluid].astype(np.float64) for a in (self.d, self.u, self.v))
            n2 = float(self.side) ** 2
            mass, energy = d.sum() / n2, 0.5 * (u * u + v * v).sum() / n2
            d_min, d_max, speed = d.min(), d.max(), max(np.abs(u).max(), np.abs(v).max())
        margin = core_margin(self.side)
        return {
            "mass": mass,
            "max_divergence": max_abs_divergence(self.u, self.v, 0) if self.fluid is None else self._fluid_divergence(0),
            "core_divergence": (max_abs_divergence(self.u, self.v, margin) if self.fluid is None
                                else self._fluid_divergence(margin)),
            "kinetic_energy": energy,
            "density_min": d_min,
            "density_max": d_max,
            "max_speed": speed,
        }

    def _fluid_divergence(self, margin: int) -> float:
        """max |div u| (central differences, as max_abs_divergence) over fluid cells only, those
        within ``margin`` cells of a wall left out."""
        u, v, n = self.u.astype(np.float64), self.v.astype(np.float64), self.side
        div = 0.5 * n * (u[1:-1, 2:] - u[1:-1, :-2] + v[2:, 1:-1] - v[:-2, 1:-1])
        keep = self.fluid[1:-1, 1:-1].copy()
        if margin:
            keep[:margin] = keep[-margin:] = keep[:, :margin] = keep[:, -margin:] = False
        return float(np.abs(div[keep]).max()) if keep.any() else 0.0

    def mass_inflow(self) -> float | None:
        if not self.requires.density or self.requires.sinks or self.requires.inflow:
            return None
        rate = self.sources.get("d")
        return 0.0 if rate is None else float(rate.astype(np.float64).sum()) / float(self.side) ** 2

    def is_finite(self) -> bool:
        return bool(field_summary(self.d, self.u, self.v)[5])

    def parcels(self) -> int:
        return self.side * self.side

    def state_arrays(self) -> dict[str, np.ndarray]:
        dye = {"e": self.e, "e0": self.e0} if self.requires.two_fluids else {}
        dye.update({"sink": self.sink} if self.sink is not None else {})
        dye.update({"p_project": self.pressures[0], "p_reproject": self.pressures[1]} if self.pressures else {})
        return {"d": self.d, "u": self.u, "v": self.v, "d0": self.d0, "u0": self.u0, "v0": self.v0, **dye,
                **{f"{name}_source": rate for name, rate in self.sources.items()}}

    def export(self) -> dict[str, np.ndarray]:
        out = {"density": self.d[1:-1, 1:-1].copy(), "u": self.u[1:-1, 1:-1].copy(), "v": self.v[1:-1, 1:-1].copy()}
        if self.requires.two_fluids:
            out["dye"] = self.e[1:-1, 1:-1].copy()
        if self.fluid is not None:  # solid cells hold ghost values: report them empty and still
            solid = ~self.fluid[1:-1, 1:-1]
            for value in out.values():
                value[solid] = 0
            out["solid"] = solid
        return out
