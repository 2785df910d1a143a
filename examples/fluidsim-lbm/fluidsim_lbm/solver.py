"""The lattice-Boltzmann solver: fluidsim's Solver contract over the D2Q9 kernels.

Units. The unit box holds side x side nodes, so a lattice step of simulated time tau moves a
velocity u (box lengths per unit time) by u tau side nodes: that is u in lattice units. A frame
of dt runs k = ceil(dt side U / mach) steps of tau = dt / k, where U is the scene's reference
speed (the lid's 1, or the largest initial speed), so U stays at or below ``mach`` lattice units.
The kinematic viscosity in lattice units is nu tau side^2, and TRT's symmetric relaxation time
is 3 nu_lattice + 1/2.

References: Z. Guo & C. Shu, "Lattice Boltzmann Method and Its Applications in Engineering",
2013 (D2Q9, bounce-back); I. Ginzburg, "Equilibrium-type and link-type lattice Boltzmann models
for generic advection and anisotropic-dispersion equation", Adv. Water Resour. 28, 2005 (TRT);
A. Ladd, J. Fluid Mech. 271, 1994 (moving walls).
"""
from __future__ import annotations

import math

import numpy as np

from fluidsim.kernels._jit import for_threads
from fluidsim.registry import Requirements
from fluidsim.algorithms.base import Solver

from . import kernels as k
from .params import LBMParams


class LBMSolver(Solver):
    """D2Q9 TRT on the grid form of a scene (velocity fields ``u``, ``v`` of shape (side, side))."""

    name = "lbm"

    def __init__(self, fields: dict[str, np.ndarray], params: LBMParams, threads: int = 1,
                 requires: Requirements = Requirements()):
        dtype = self._plan(params, requires)
        u, v = np.asarray(fields["u"], np.float64), np.asarray(fields["v"], np.float64)
        side = u.shape[0]
        if u.shape != (side, side) or v.shape != (side, side):
            raise ValueError(f"fields must be square (side, side) arrays, got {u.shape}")
        self.side, self.periodic = side, bool(requires.periodic)
        self.lid = 1.0 if requires.lid else 0.0
        self.reference_speed = max(self.lid, float(np.max(np.abs(u), initial=0.0)), float(np.max(np.abs(v), initial=0.0)))
        self.f = np.zeros((9, side, side), dtype)  # the initial equilibrium is set by the first frame's substeps
        self.g = np.zeros_like(self.f)
        self._scale = 1.0  # lattice velocity per physical velocity: tau * side (set by substeps)
        rho = np.ones((side, side), dtype)
        # the initial velocity in lattice units of the first frame's step is set on the first substeps()
        self._initial = (rho, u.astype(dtype), v.astype(dtype))
        self._started = False
        self._collide = for_threads(k.collide, threads)
        self._stream = for_threads(k.stream, threads)

    # -- the frame ---------------------------------------------------------------------
    def substeps(self, dt: float) -> tuple[int, float]:
        speed = self.reference_speed if self.reference_speed > 0 else 1.0
        count = max(1, math.ceil(dt * self.side * speed / self.params.mach - 1e-9))
        self._set_step(dt / count)
        return count, dt / count

    def _set_step(self, tau: float) -> None:
        scale = tau * self.side
        if not self._started or scale != self._scale:  # the first frame, or one of another dt: the
            rho, u, v = self._moments()  # equilibrium of the velocity in this step's lattice units
            k.equilibrium(rho, u * scale, v * scale, self.f)
            self._started = True
        self._scale = scale
        nu = float(self.params.viscosity) * tau * self.side ** 2
        self.tau_plus = 3.0 * nu + 0.5
        tau_minus = self.params.magic / (self.tau_plus - 0.5) + 0.5
        self._omega = (1.0 / self.tau_plus, 1.0 / tau_minus)

    def collide(self, dt: float) -> None:
        self._collide(self.f, self._omega[0], self._omega[1])

    def stream(self, dt: float) -> None:
        self._stream(self.f, self.g, self.periodic, self.lid * self._scale)
        self.f, self.g = self.g, self.f

    # -- what the runner reads ------------------------------------------------------------
    def _moments(self):
        if not self._started:
            return self._initial
        rho, ux, uy = (np.empty((self.side, self.side), self.f.dtype) for _ in range(3))
        k.moments(self.f, rho, ux, uy)
        return rho, ux / self._scale, uy / self._scale

    def exercise(self) -> None:
        k.moments(self.f[:, :1, :1].copy(), *(np.empty((1, 1), self.f.dtype) for _ in range(3)))

    def diagnostics(self) -> dict[str, float]:
        rho, u, v = (a.astype(np.float64) for a in self._moments())
        speed = float(np.sqrt(np.max(u * u + v * v)))
        return {"mass": float(rho.mean()), "kinetic_energy": float(0.5 * np.mean(u * u + v * v)),
                "max_speed": speed, "max_lattice_speed": speed * self._scale,
                "density_variation": float(rho.max() - rho.min())}

    def explain_instability(self) -> str:
        tau = getattr(self, "tau_plus", None)
        if tau is not None and tau < 0.51:
            return (f"the relaxation time {tau:.4f} is close to 1/2 (lattice viscosity {(tau - 0.5) / 3:.2e}): "
                    "raise n, lower mach or raise the viscosity")
        return ""

    def is_finite(self) -> bool:
        return bool(np.isfinite(self.f).all())

    def parcels(self) -> int:
        return self.side * self.side

    SCALARS = ("_scale", "_started")

    def state_arrays(self) -> dict[str, np.ndarray]:
        return {"f": self.f, "g": self.g}

    def export(self) -> dict[str, np.ndarray]:
        rho, u, v = self._moments()
        return {"density": np.zeros((self.side, self.side)), "u": np.asarray(u, np.float64).copy(),
                "v": np.asarray(v, np.float64).copy(), "lattice_density": np.asarray(rho, np.float64).copy()}
