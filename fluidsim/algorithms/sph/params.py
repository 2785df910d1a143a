"""SPH's parameters, both algorithms' (pydantic; no numba here, so configs load fast)."""
from __future__ import annotations

from typing import Literal

from pydantic import ConfigDict, Field, FiniteFloat, field_validator, model_validator

from ...strict import StrictModel


class SPHParams(StrictModel):
    """SPH of either formulation; ``auto`` values are derived from the scene so that every N behaves alike."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    formulation: Literal["mueller", "wcsph"] = Field(
        "mueller", description="mueller: Mueller et al.'s (2003) games SPH, the essay's (ideal-gas pressure, "
                               "Laplacian viscosity, reflecting walls), the default in the random scene; wcsph: "
                               "weakly compressible SPH (Tait pressure, Monaghan's artificial viscosity, density "
                               "diffusion, boundary-particle walls), the default in a periodic box and in a closed "
                               "box with a free surface (dam_break, drop)")
    artificial_viscosity: Literal["auto"] | FiniteFloat = Field(
        "auto", description="wcsph: Monaghan's alpha (0.01-0.1 is usual for dam breaks); auto: one viscosity "
                            "treatment, as DualSPHysics has: alpha = 0.1 where solver.viscosity is auto, 0 where a "
                            "laminar viscosity is set")
    wall_particles: Literal["dynamic", "dummy"] = Field(
        "dummy", description="wcsph's walls, three layers of fixed particles outside the box: dummy (default, "
                             "measured; Adami et al. 2012): they take the pressure of the fluid beside them (a "
                             "resting column holds rho0 g d within 1.1%; the dam-break front within 3.3%/3.4% of "
                             "Martin & Moyce's corrected front at 40/80 across); dynamic (Crespo et al. 2007, "
                             "DualSPHysics' DBC): their density follows the continuity equation, which keeps the "
                             "energy exactly (2.2%; 2.7%/5.0%)")
    density_diffusion: FiniteFloat = Field(
        0.1, ge=0, description="wcsph: delta of Molteni & Colagrossi's density diffusion (0: none)")

    rest_density: FiniteFloat = Field(1000.0, gt=0, description="rest density rho0 (kg/m^2 in 2D)")
    stiffness: Literal["auto"] | FiniteFloat = Field(
        "auto", description="c0^2, the squared speed of sound at rest density, m^2/s^2 (mueller: k of p = k (rho - "
                            "rho0); wcsph: B = rho0 c0^2 / 7 of Tait's p = B ((rho/rho0)^7 - 1)); auto: (10 x the "
                            "scene's reference speed)^2")
    viscosity: Literal["auto"] | FiniteFloat = Field(
        "auto", description="kinematic viscosity nu, m^2/s (mueller: the Laplacian viscosity; wcsph: Morris's laminar "
                            "viscosity); auto: mueller 0.5 h c0 / 8 (artificial-viscosity scaling), wcsph 0 (the "
                            "artificial viscosity damps)")
    wall_damping: FiniteFloat = Field(0.5, ge=0, le=1, description="mueller: fraction of normal speed kept at a "
                                                                  "reflecting wall (Schuermann: 0.5)")
    substeps: Literal["auto"] | int = Field(
        1, description="integration steps per frame: a count >= 1, or auto (as many as the time-step bound needs)")
    cfl: FiniteFloat = Field(0.4, gt=0, le=1, description="Courant number of the time-step bound")
    dtype: Literal["float32", "float64"] = Field("float64", description="floating type of the particle arrays")
    shifting: Literal["auto"] | FiniteFloat = Field(
        "auto", description="particle shifting (Xu et al. 2009): each step moves every particle by -shifting h^2 "
                            "grad C (C the particle concentration); 0: none, the essay's; not with walls or a free "
                            "surface; auto: 0.15 for wcsph in a periodic box (measured), else 0")
    shift_passes: Literal["auto"] | int = Field(
        "auto", description="shifts per step, each from the positions the last left (a shift past ~0.15 h^2 grad C "
                            "overshoots; passes relax the lattice further at the cost of a density pass each); auto: "
                            "4 for wcsph (measured), 1 for mueller")

    @field_validator("stiffness", "viscosity", "artificial_viscosity", "shifting")
    @classmethod
    def _non_negative(cls, value):
        if value != "auto" and value < 0:
            raise ValueError(f"must be >= 0 or auto (got {value})")
        return value

    @field_validator("substeps", "shift_passes")
    @classmethod
    def _positive(cls, value):
        if value != "auto" and value < 1:
            raise ValueError(f"must be a count >= 1 or auto (got {value})")
        return value

    @model_validator(mode="after")
    def _wcsph_only(self):
        # a value other than the default (a config resolved by validate() lists every field, set or not)
        given = [key for key in ("artificial_viscosity", "density_diffusion", "wall_particles")
                 if getattr(self, key) != type(self).model_fields[key].default]
        if self.formulation == "mueller" and given:
            raise ValueError(f"{given[0]} is a knob of formulation wcsph; set formulation: wcsph, or drop it")
        if self.formulation == "wcsph" and self.wall_damping != type(self).model_fields["wall_damping"].default:
            raise ValueError("wall_damping is a knob of formulation mueller (wcsph's walls are particles); set "
                             "formulation: mueller to keep it, or drop it")
        return self


MEASURED = {
    'formulation': "mueller here, wcsph where a scene's defaults say (a periodic box; a closed box with a free surface: dam_break, drop): dam break, largest error over 1 <= T <= 3 against Martin & Moyce's gate-corrected front (T + 0.175) at 40/80/160 across: wcsph 3.3%/3.4%/4.8%, mueller 16.3%/9.3%/3.6% (its viscosity, not its physics, met the raw data); in a periodic box wcsph (Taylor-Green 128 across: 3.1% against 27%)",
    'wall_particles': 'wcsph: a resting column within 1.1% of rho0 g d and the corrected dam-break front 3.3%/3.4% at 40/80 across; dynamic walls 2.2% and 2.7%/5.0% (their front leads further with resolution)',
    'artificial_viscosity': 'wcsph dam break at 40 across, corrected front: alpha 0.01/0.05/0.1/0.2 give 5.8%/3.5%/3.3%/6.4%; 0.1 tops the range dam-break studies use; 0 beside a laminar viscosity',
    'shifting': 'wcsph Taylor-Green 128 across, 4 passes: 0.15 gives 3.3%, 0.2 14.5% (a cliff); the sweep from 0.05 in docs/measurements/sph-formulations.md',
    'shift_passes': 'wcsph Taylor-Green 128 across, shifting 0.15: 1 pass 5.5%, 4 passes 3.3% at 1.32x the frame of 1',
    'density_diffusion': "wcsph Taylor-Green 128 across: delta 0.05/0.1/0.2 give 3.4%/3.3%/3.4% (0.1 is also Molteni & Colagrossi's and DualSPHysics')",
}
"""parameter -> the measurement that chose its default (docs/config.md, "Defaults"); every
other default is the essay's own setting."""
