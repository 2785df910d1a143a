"""Validated parameters of each algorithm (pydantic; no numba here, so configs load fast)."""
from __future__ import annotations

from typing import Literal

from pydantic import ConfigDict, Field, FiniteFloat, field_validator, model_validator

from ..strict import StrictModel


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


class EulerianParams(StamParams):
    """Stam's stable fluids on a uniform grid."""

    ordering: Literal["lexicographic", "red-black"] = Field(
        "red-black", description="Gauss-Seidel sweep order; red-black (default, measured) vectorises and threads; "
                                 "lexicographic is the essay's (obstacles: lexicographic unless set)")
    warm_start: bool = Field(True, description="start each pressure solve from the previous frame's pressure "
                                               "(default, measured); false: from zero, as Stam's code does")
    linear_solver: Literal["gauss-seidel", "multigrid"] = Field(
        "multigrid", description="multigrid (default, measured): `cycles` V(2,2)-cycles per solve, Gauss-Seidel "
                                 "smoothing in the chosen ordering; gauss-seidel: `iterations` sweeps per solve (the "
                                 "essay's; obstacles: gauss-seidel unless set)")
    cycles: int = Field(1, ge=1, description="multigrid V-cycles per linear solve")
    advection: Literal["linear", "maccormack"] = Field(
        "maccormack", description="maccormack (default, measured): Selle et al.'s (2008) MacCormack correction of "
                                  "the back-trace, limited to the traced cells' extremes (second order where the "
                                  "field is smooth; obstacles: linear unless set); linear: Stam's bilinear "
                                  "back-trace (the essay's)")
    schedule: Literal["wavefront", "plain"] = Field(
        "wavefront", description="how lexicographic Gauss-Seidel runs its sweeps: wavefront (default, measured): "
                                 "five sweeps at a time on rows two apart, the plain loop's results bit for bit at "
                                 "2.1-2.6x its speed; plain: one sweep after another (Stam's loop). Red-black "
                                 "sweeps are not affected")



class SPHParams(StrictModel):
    """SPH of either formulation; ``auto`` values are derived from the scene so that every N behaves alike."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    formulation: Literal["mueller", "wcsph"] = Field(
        "mueller", description="mueller: Mueller et al.'s (2003) games SPH, the essay's (ideal-gas pressure, "
                               "Laplacian viscosity, reflecting walls); wcsph: weakly compressible SPH (Tait "
                               "pressure, Monaghan's artificial viscosity, density diffusion, boundary-particle "
                               "walls)")
    artificial_viscosity: Literal["auto"] | FiniteFloat = Field(
        "auto", description="wcsph: Monaghan's alpha (0.01-0.1 is usual for dam breaks); auto: one viscosity "
                            "treatment, as DualSPHysics has: alpha = 0.1 where solver.viscosity is auto, 0 where a "
                            "laminar viscosity is set")
    wall_particles: Literal["dynamic", "dummy"] = Field(
        "dummy", description="wcsph's walls, three layers of fixed particles outside the box: dummy (default, "
                             "measured; Adami et al. 2012): they take the pressure of the fluid beside them (a "
                             "resting column holds rho0 g d within 1.1%, the dam-break front 11.9% off at 40 across); "
                             "dynamic (Crespo et al. 2007, DualSPHysics' DBC): their density follows the continuity "
                             "equation, which keeps the energy exactly (2.2% and 13.6%)")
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
            raise ValueError("wall_damping is a knob of formulation mueller (wcsph's walls are particles); drop it")
        return self


class QuadtreeParams(StamParams):
    """Stam's solver on an adaptive quadtree (leaves are swept row-major, lexicographically)."""

    adapt: bool = Field(True, description="coarsen and refine every frame (false: the tree stays as built)")
    coarsen_threshold: FiniteFloat = Field(0.4, ge=0, description="merge four leaves whose density spread is below this (essay: 0.4)")
    refine_threshold: FiniteFloat = Field(40.0, ge=0, description="split a leaf whose neighbours' density spread exceeds this (essay: 40)")
    criterion: Literal["spread", "activity"] = Field(
        "activity", description="activity (default, measured): refine where fluid is or moves (the tolerances), "
                                "coarsen where it is not; spread: the essay's density-spread thresholds")
    density_tolerance: FiniteFloat = Field(
        1e-2, gt=0, lt=1, description="activity: fluid is present where |d| exceeds this fraction of the largest |d|")
    velocity_tolerance: FiniteFloat = Field(
        1e-3, gt=0, lt=1, description="activity: fluid moves where |u| or |v| exceeds this fraction of the largest "
                                      "(1e-3: the plume's density within 5% of the uniform run's at 1024^2 and 2048^2)")
    balance: bool = Field(True, description="keep face neighbours within one level of each other (2:1 grading; "
                                            "default, as measured on the plume); false: the essay's ungraded tree")
    lookup: Literal["tree", "cell-map"] = Field(
        "cell-map", description="how leaves are found: cell-map (default, measured): a map of the leaf over each "
                                "finest cell (4 bytes a cell), repainted when the tree changes, read in O(1); tree: "
                                "Samet's neighbour finding and the O(log n) point search (the essay's): the same "
                                "leaves, the same results")
    max_level: int | None = Field(None, ge=0, description="deepest level a leaf may reach, the root being level 0 "
                                                      "(null: the finest, leaves of one cell: ceil(log2(side)), 5 "
                                                      "for 32^2, 7 for 96^2 and 112^2; a deeper one is refused); "
                                                      "the tree starts refined to it "
                                                      "(start: active: where the scene's fields are active)")
    start: Literal["full", "active"] = Field(
        "full", description="the starting tree: full: refined everywhere (to max_level), the essay's; active (with "
                            "adapt and the activity criterion): refined only where the scene's fields are active, its "
                            "arrays sized for it and grown with it: far less memory on a sparse scene, a coarser first "
                            "frame")
    adapt_every: int = Field(1, ge=1, description="adapt on every k-th frame only (1: every frame, the essay's); "
                                                  "the regrid interval of adaptive mesh codes")
    advection: Literal["linear", "maccormack"] = Field(
        "linear", description="linear: Stam's bilinear back-trace between leaves (the essay's; the default until "
                              "maccormack is measured on the plume); maccormack: Selle et al.'s (2008) MacCormack "
                              "correction, limited to the traced leaves' extremes")


UNIFORM_AS_QUADTREE = {"linear_solver": "gauss-seidel", "ordering": "lexicographic", "warm_start": False,
                       "advection": "linear"}
"""The uniform grid's settings that model what the quadtree's defaults do (lexicographic
Gauss-Seidel sweeps from zero, Stam's back-trace): the reference a quadtree run is compared
with, so that the difference is the tree's and not the solves' (docs/config.md, "Defaults")."""




MEASURED_DEFAULTS: dict[tuple[str, str], str] = {
    ("eulerian", "linear_solver"): "cavity 128^2, Re = 100, Stam's back-trace: one red-black V-cycle, warm, 0.57% "
                                   "from Ghia at 0.53x the essay's frame cost; the essay's 10 sweeps 11.7%; at the "
                                   "defaults (MacCormack) 0.70%",
    ("eulerian", "cycles"): "cavity 128^2, Re = 100, Stam's back-trace: 1 cycle 0.57%, 2 cycles 0.555% for 1.8x the time",
    ("eulerian", "ordering"): "cavity 128^2, Re = 100, multigrid, Stam's back-trace: red-black 0.99 ms and 0.57% "
                              "against lexicographic 1.25 ms and 0.66%",
    ("eulerian", "warm_start"): "cavity 128^2, Re = 100: 10 warm sweeps 4.7% against 11.7% cold, at 0.94x the cost",
    ("eulerian", "advection"): "Taylor-Green 128^2, Re = 100, t = 1, one V-cycle (the default): 1.29% velocity error "
                               "against Stam's 8.9%; converged solves (4 V-cycles): 0.89% against 8.5%",
    ("eulerian", "schedule"): "the essay's frame: the plain loop's fields bit for bit at 2.1x its speed at 128^2 and "
                              "2.6x at 1024^2 (0.53x and 0.39x the C build)",
    ("quadtree", "criterion"): "plume 1024^2 and 2048^2: density within 0.57% and 4.3% of the uniform run at 4.9x "
                               "and 12.6x its speed; the essay's spread thresholds lose 99%",
    ("quadtree", "velocity_tolerance"): "plume trade curve: the loosest tolerance within 5% of the uniform run at "
                                        "1024^2 and 2048^2",
    ("quadtree", "density_tolerance"): "the plume configuration the activity criterion was measured with",
    ("quadtree", "balance"): "the plume configuration the activity criterion was measured with (2:1 graded)",
    ("quadtree", "lookup"): "random scene at the essay's N: 1.46-1.72x the uniform frame against Samet's 2.9-6.1x, "
                            "the same results bit for bit",
    ("sph-brute", "formulation"): "dam break, largest error over 1 <= T <= 3 at 40/80 across: mueller 10.5%/2.1%, wcsph "
                  "11.9%/13.7%; in a periodic box wcsph (Taylor-Green 128 across: 3.3% against 27%)",
    ("sph-brute", "wall_particles"): "wcsph: a resting column within 1.1% of rho0 g d and the dam break 11.9% at 40 across; "
                     "dynamic walls 2.2% and 13.6%",
    ("sph-brute", "artificial_viscosity"): "wcsph dam break at 40 across: alpha 0.01/0.05/0.1/0.2 give 17.2%/14.2%/11.9%/9.9%; "
                           "0.1 tops the range dam-break studies use; 0 beside a laminar viscosity",
    ("sph-brute", "shifting"): "wcsph Taylor-Green 128 across, 4 passes: 0.15 gives 3.3%, 0.2 14.5% (a cliff); the "
                           "sweep from 0.05 in docs/measurements/sph-formulations.md",
    ("sph-brute", "shift_passes"): "wcsph Taylor-Green 128 across, shifting 0.15: 1 pass 5.5%, 4 passes 3.3% at 1.32x "
                               "the frame of 1",
    ("sph-grid", "formulation"): "dam break, largest error over 1 <= T <= 3 at 40/80 across: mueller 10.5%/2.1%, wcsph "
                  "11.9%/13.7%; in a periodic box wcsph (Taylor-Green 128 across: 3.3% against 27%)",
    ("sph-grid", "wall_particles"): "wcsph: a resting column within 1.1% of rho0 g d and the dam break 11.9% at 40 across; "
                     "dynamic walls 2.2% and 13.6%",
    ("sph-grid", "artificial_viscosity"): "wcsph dam break at 40 across: alpha 0.01/0.05/0.1/0.2 give 17.2%/14.2%/11.9%/9.9%; "
                           "0.1 tops the range dam-break studies use; 0 beside a laminar viscosity",
    ("sph-grid", "shifting"): "wcsph Taylor-Green 128 across, 4 passes: 0.15 gives 3.3%, 0.2 14.5% (a cliff); the "
                           "sweep from 0.05 in docs/measurements/sph-formulations.md",
    ("sph-grid", "shift_passes"): "wcsph Taylor-Green 128 across, shifting 0.15: 1 pass 5.5%, 4 passes 3.3% at 1.32x "
                               "the frame of 1",
    ("sph-brute", "density_diffusion"): "wcsph Taylor-Green 128 across: delta 0.05/0.1/0.2 give 3.4%/3.3%/3.4% "
                                       "(0.1 is also Molteni & Colagrossi's and DualSPHysics')",
    ("sph-grid", "density_diffusion"): "wcsph Taylor-Green 128 across: delta 0.05/0.1/0.2 give 3.4%/3.3%/3.4% "
                                       "(0.1 is also Molteni & Colagrossi's and DualSPHysics')",
}
"""(algorithm, parameter) -> the measurement that chose its default; every other default is the
essay's own setting (or, for SPH, the scaling in fluidsim.scenes). docs/config.md, "Defaults"."""
