"""SPH's config rules for a scene (both algorithms'): the defaults a scene changes and the settings
it refuses (one ConfigError line naming the field and the fix). Numba-free."""
from __future__ import annotations

from ...strict import ConfigError
from .stages import shifting_of

WCSPH_DEFAULT = {"formulation": "wcsph"}
"""The SPH defaults in a periodic box (taylor_green, taylor_vortex) and in a closed box with a
free surface under gravity and nothing else (dam_break, drop), where WCSPH is the measured best
(docs/config.md, "Defaults": Taylor-Green 3.3% against Mueller's 27%; the dam break's surge front
within 3.4% of Martin & Moyce's gate-corrected front at 40 and 80 across against Mueller's 16% and
9.3%). The random scene (the essay's), two fluids (collide) and obstacles (obstacle, whose circles
reflect with Mueller's wall_damping) were not measured and keep Mueller's."""


def particle_defaults(requires) -> dict:
    """The formulation a scene runs by default (``scene_defaults``): WCSPH_DEFAULT where it was
    measured best, else nothing (Mueller's, the essay's)."""
    walled = requires.free_surface and not (requires.two_fluids or requires.obstacles)
    return dict(WCSPH_DEFAULT) if requires.periodic or walled else {}


def particle_rules(config, solver, requires):
    """Shifting only where particles are all round (the formulation's scene default is
    particle_defaults', filled in before the solver block is validated)."""
    if solver.shifting != "auto" and solver.shifting > 0 and (requires.free_surface or not requires.periodic):
        raise ConfigError(f"solver.shifting: particle shifting assumes particles all round, and scene {config.scene!r} "
                          "has walls or a free surface; use shifting: 0 (it is for periodic scenes such as taylor_green)")
    if solver.shift_passes != "auto" and shifting_of(solver, requires) == 0:
        raise ConfigError("solver.shift_passes: this run does not shift particles (shifting is 0 here); "
                          "set shifting > 0 in a periodic scene, or drop shift_passes")
    return solver
