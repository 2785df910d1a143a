"""SPH's frame and the values its ``auto`` parameters resolve to, from the scene's requirements
(no numba): the neighbour search, density, (WCSPH's walls), forces, the step, (shifting), (obstacles)."""
from __future__ import annotations

from ...registry import Requirements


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


def particle_stages(params, requires: Requirements) -> list[str]:
    """SPH's frame: the neighbour search, density, (WCSPH's walls), forces, the step, (shifting)."""
    walls = ["walls"] if params.formulation == "wcsph" and not requires.periodic else []
    shift = ["shift"] if shifting_of(params, requires) > 0 else []
    return (["neighbours", "density"] + walls + ["forces", "integrate"] + shift
            + (["obstacles"] if requires.obstacles else []))
