"""SPH's config rules for a scene (both algorithms'): the defaults a scene changes and the settings
it refuses (one ConfigError line naming the field and the fix). Numba-free."""
from __future__ import annotations

from ...strict import ConfigError
from .stages import shifting_of

PERIODIC_PARTICLE_DEFAULTS = {"formulation": "wcsph"}
"""What the SPH defaults become in a periodic box (taylor_green), where WCSPH is the measured best
(docs/config.md, "Defaults"); a value set in the config is kept."""


def particle_rules(config, solver, requires):
    """WCSPH in a periodic box by default; shifting only where particles are all round."""
    if requires.periodic:
        fallback = {key: value for key, value in PERIODIC_PARTICLE_DEFAULTS.items() if key not in config.solver}
        solver = solver.model_copy(update=fallback)
    if solver.shifting != "auto" and solver.shifting > 0 and (requires.free_surface or not requires.periodic):
        raise ConfigError(f"solver.shifting: particle shifting assumes particles all round, and scene {config.scene!r} "
                          "has walls or a free surface; use shifting: 0 (it is for periodic scenes such as taylor_green)")
    if solver.shift_passes != "auto" and shifting_of(solver, requires) == 0:
        raise ConfigError("solver.shift_passes: this run does not shift particles (shifting is 0 here); "
                          "set shifting > 0 in a periodic scene, or drop shift_passes")
    return solver
