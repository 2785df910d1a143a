"""SPH's config rules for a scene (both algorithms'): the defaults a scene changes and the settings
it refuses (one ConfigError line naming the field and the fix). Numba-free."""
from __future__ import annotations

from ...strict import ConfigError
from .stages import shifting_of

SCENE_PARTICLE_DEFAULTS = {"formulation": "wcsph"}
"""What the SPH defaults become in a periodic box (taylor_green, taylor_vortex) and in a walled
scene with a free surface (dam_break, drop, collide, obstacle), where WCSPH is the measured best
(docs/config.md, "Defaults": Taylor-Green 3.3% against Mueller's 27%; the dam break's surge front
within 3.5% of Martin & Moyce's gate-corrected front at 40 and 80 across against Mueller's 16% and
9.3%); a value set in the config is kept. The random scene (the essay's) keeps Mueller's."""


def particle_rules(config, solver, requires):
    """WCSPH by default in a periodic box and in a walled scene with a free surface; shifting only
    where particles are all round."""
    if requires.periodic or requires.free_surface:
        fallback = {key: value for key, value in SCENE_PARTICLE_DEFAULTS.items() if key not in config.solver}
        if "formulation" in fallback and "wall_damping" in config.solver:  # nothing silently changes physics
            raise ConfigError(f"solver.wall_damping: a knob of formulation mueller, and scene {config.scene!r} runs wcsph "
                              "by default; set formulation: mueller to keep it, or drop wall_damping")
        solver = solver.model_copy(update=fallback)
    if solver.shifting != "auto" and solver.shifting > 0 and (requires.free_surface or not requires.periodic):
        raise ConfigError(f"solver.shifting: particle shifting assumes particles all round, and scene {config.scene!r} "
                          "has walls or a free surface; use shifting: 0 (it is for periodic scenes such as taylor_green)")
    if solver.shift_passes != "auto" and shifting_of(solver, requires) == 0:
        raise ConfigError("solver.shift_passes: this run does not shift particles (shifting is 0 here); "
                          "set shifting > 0 in a periodic scene, or drop shift_passes")
    return solver
