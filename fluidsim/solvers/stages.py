"""The stages a frame runs, from a scene's requirements and the solver's parameters (no numba).

One function per family, used by the solvers to build their frame and by ``fluidsim scenes``
to show it, so the list shown is the list run. A stage is left out where the scene does not need
it: no density stages without density, no dye stages without a second fluid, no obstacle stage
without obstacles, no diffusion solve where viscosity or diffusion is zero
(the next stage then reads the field itself, bit for bit what a solve with a zero coefficient
returns), no add_sources without sources, no adapt when the quadtree does not adapt, no particle shift
without shifting.
"""
from __future__ import annotations

from ..scenes import Requirements


def _stam(params, requires: Requirements) -> list[str]:
    names = ["diffuse_velocity"] if params.viscosity > 0 else []
    names += ["project", "advect_velocity", "reproject"]
    if requires.density:
        names += (["diffuse_density"] if params.diffusion > 0 else []) + ["advect_density"]
    if requires.two_fluids:
        names += (["diffuse_dye"] if params.diffusion > 0 else []) + ["advect_dye"]
    return names


AUTO_ALPHA = 0.1
"""wcsph's ``artificial_viscosity: auto`` where no laminar viscosity is set (docs/config.md, "Defaults")."""

AUTO_SHIFTING = 0.15
"""wcsph's ``shifting: auto`` in a periodic box (docs/config.md, "Defaults")."""


def shifting_of(params, requires: Requirements) -> float:
    """The particle shift coefficient a run uses: ``shifting``, or for ``auto`` AUTO_SHIFTING for
    wcsph in a periodic box (where the lattice, sheared, clumps) and 0 elsewhere."""
    if params.shifting != "auto":
        return float(params.shifting)
    return AUTO_SHIFTING if params.formulation == "wcsph" and requires.periodic else 0.0


AUTO_SHIFT_PASSES = 4
"""wcsph's ``shift_passes: auto`` (docs/config.md, "Defaults"); mueller's is 1."""


def shift_passes_of(params) -> int:
    """The shifts per step a run makes: ``shift_passes``, or for ``auto`` AUTO_SHIFT_PASSES for wcsph
    and 1 for mueller (whose shifting results were measured with one)."""
    if params.shift_passes != "auto":
        return int(params.shift_passes)
    return AUTO_SHIFT_PASSES if params.formulation == "wcsph" else 1


def artificial_viscosity_of(params) -> float:
    """Monaghan's alpha a wcsph run uses: ``artificial_viscosity``, or for ``auto`` AUTO_ALPHA
    where ``viscosity`` is auto and 0 where a laminar viscosity is set (one treatment or the other)."""
    if params.artificial_viscosity != "auto":
        return float(params.artificial_viscosity)
    return AUTO_ALPHA if params.viscosity == "auto" else 0.0


def stage_names(algorithm: str, params, requires: Requirements) -> list[str]:
    """The ordered stage names of one frame of ``algorithm`` on a scene with ``requires`` (the
    registry names each algorithm's stage function)."""
    from ..algorithms import get, load

    return load(get(algorithm).stages)(params, requires)


def particle_stages(params, requires: Requirements) -> list[str]:
    """SPH's frame: the neighbour search, density, (WCSPH's walls), forces, the step, (shifting)."""
    walls = ["walls"] if params.formulation == "wcsph" and not requires.periodic else []
    shift = ["shift"] if shifting_of(params, requires) > 0 else []
    return (["neighbours", "density"] + walls + ["forces", "integrate"] + shift
            + (["obstacles"] if requires.obstacles else []))


def _sourced(requires: Requirements) -> list[str]:
    names = ["add_sources"] if requires.sources else []
    return names + (["sinks"] if requires.sinks else []) + (["buoyancy"] if requires.buoyancy else [])


def grid_stages(params, requires: Requirements) -> list[str]:
    """Stam's frame on a uniform grid, with the scene's sources, sinks and buoyancy first."""
    return _sourced(requires) + _stam(params, requires)


def quadtree_stages(params, requires: Requirements) -> list[str]:
    """Stam's frame on the quadtree: adaptation and the leaves' faces before the solves."""
    return _sourced(requires) + (["adapt"] if params.adapt else []) + ["neighbours"] + _stam(params, requires)
