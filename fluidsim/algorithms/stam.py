"""What the two grid algorithms share: Stam's stable fluids' parameters and frame (no numba).

A stage is left out where the scene does not need it: no density stages without density, no dye
stages without a second fluid, no diffusion solve where viscosity or diffusion is zero (the next
stage then reads the field itself, bit for bit what a solve with a zero coefficient returns), no
add_sources without sources.
"""
from __future__ import annotations

from typing import Literal

from pydantic import ConfigDict, Field, FiniteFloat

from ..registry import Requirements
from ..strict import StrictModel

GRID_CAPABILITIES = frozenset({"density", "sources", "buoyancy", "sinks", "lid", "two_fluids", "periodic"})
"""What both grid solvers model."""


class StamParams(StrictModel):
    """What both grid solvers share: Stam's stable fluids. Each default is the best measured
    setting (docs/config.md, "Defaults"); the essay's own settings are pinned in configs/essay*.yaml."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    iterations: int = Field(10, ge=1, description="Gauss-Seidel sweeps per linear solve (essay: 10)")
    diffusion: FiniteFloat = Field(1e-4, ge=0, description="density diffusion coefficient (domain units^2/time)")
    viscosity: FiniteFloat = Field(1e-4, ge=0, description="kinematic viscosity (domain units^2/time)")
    dtype: Literal["float32", "float64"] = Field("float32", description="floating type of the state (Java float: float32)")
    substeps: int = Field(1, ge=1, description="steps per frame, each of dt / substeps (1: one update a frame, the "
                                               "essay's); a frame's simulated time stays dt, its Courant number falls")
    cycles: int = Field(1, ge=1, description="multigrid V-cycles per linear solve (with a tolerance: at most this many)")
    tolerance: FiniteFloat | None = Field(
        None, gt=0, description="multigrid: stop a solve's cycles once its largest residual is at most this fraction of its "
                          "largest right-hand side, checked before each cycle (null, the default: always `cycles`)")



def stam_stages(params, requires: Requirements) -> list[str]:
    """Stam's step order: velocity (diffuse, project, advect, project), then each carried scalar."""
    names = ["diffuse_velocity"] if params.viscosity > 0 else []
    names += ["project", "advect_velocity", "reproject"]
    if requires.density:
        names += (["diffuse_density"] if params.diffusion > 0 else []) + ["advect_density"]
    if requires.two_fluids:
        names += (["diffuse_dye"] if params.diffusion > 0 else []) + ["advect_dye"]
    return names



def source_stages(requires: Requirements) -> list[str]:
    """The scene's sources, sinks and buoyancy, first in a frame."""
    names = ["add_sources"] if requires.sources else []
    return names + (["sinks"] if requires.sinks else []) + (["buoyancy"] if requires.buoyancy else [])


def run_cycles(cycles: int, limit: float | None, cycle, residual) -> list[float]:
    """A multigrid solve of both grids: ``cycles`` calls of ``cycle()``, or, with a ``limit``
    (solver.tolerance x the largest right-hand side), stopping at the first ``residual()``
    checked before a cycle that is at most it. Returns the residuals checked, before each cycle
    run and after the last ([] without a limit)."""
    if limit is None:
        for _ in range(cycles):
            cycle()
        return []
    residuals = []
    for _ in range(cycles):
        residuals.append(residual())
        if residuals[-1] <= limit:
            return residuals
        cycle()
    residuals.append(residual())
    return residuals


class FixedSubsteps:
    """A grid solver's frame of ``params.substeps`` equal steps (Stam's method is stable at any
    dt; substeps buy accuracy, as they do a real-time frame of fixed simulated time)."""

    def substeps(self, dt: float) -> tuple[int, float]:
        count = int(self.params.substeps)
        return count, dt / count


class CarriedScalars:
    """The density's and the second fluid's dye's stages of a grid solver (fields d, d0, e, e0),
    over its ``_diffuse_scalar(x, x0, dt)`` and ``_advect_scalar(x, x0, diffused, dt)``."""

    def diffuse_density(self, dt: float) -> None:
        self._diffuse_scalar(self.d, self.d0, dt)

    def advect_density(self, dt: float) -> None:
        self._advect_scalar(self.d, self.d0, "diffuse_density" in self.names, dt)

    def diffuse_dye(self, dt: float) -> None:
        self._diffuse_scalar(self.e, self.e0, dt)

    def advect_dye(self, dt: float) -> None:
        self._advect_scalar(self.e, self.e0, "diffuse_dye" in self.names, dt)
