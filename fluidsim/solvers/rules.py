"""Each algorithm's own config rules for a scene: the defaults a scene changes and the settings
it refuses (one ConfigError line naming the field and the fix). The registry names them
(``AlgorithmSpec.rules``); ``config.validate`` calls them once the scene's requirements are known.
Numba-free."""
from __future__ import annotations

from ..config import OBSTACLE_DEFAULTS, PERIODIC_PARTICLE_DEFAULTS, ConfigError
from .stages import shifting_of


def eulerian_rules(config, solver, requires):
    """Obstacles: the best defaults the masked kernels allow, and a refusal of what they lack."""
    if requires.obstacles:
        fallback = {key: value for key, value in OBSTACLE_DEFAULTS.items() if key not in config.solver}
        solver = solver.model_copy(update=fallback)
    if solver.linear_solver == "multigrid" and requires.obstacles:
        raise ConfigError("solver.linear_solver: multigrid does not model obstacles yet; use gauss-seidel")
    if solver.advection != "linear" and requires.obstacles:
        raise ConfigError("solver.advection: obstacles are modelled with Stam's linear back-trace only; "
                          "use advection: linear")
    if solver.ordering != "lexicographic" and requires.obstacles:
        raise ConfigError("solver.ordering: obstacles are modelled with lexicographic Gauss-Seidel only; "
                          "use ordering: lexicographic")
    return solver


def finest_level(side: int) -> int:
    """The level of a one-cell leaf of a side x side tree: nodes split at integer midpoints, so a
    range of m cells needs ceil(log2 m) splits (5 for 32, 7 for 96 and 112, 0 for 1)."""
    return max(side - 1, 0).bit_length()


def quadtree_rules(config, solver, requires):
    """Samet's search does not wrap a periodic box; the spread criterion needs a density; no
    max_level deeper than the finest."""
    finest = finest_level(config.side)
    if solver.max_level is not None and solver.max_level > finest:
        raise ConfigError(f"solver.max_level: {solver.max_level} is deeper than a {config.side}^2 tree goes (its "
                          f"one-cell leaves are at level {finest}); use 0-{finest}, or leave it unset for the finest")
    if solver.lookup == "tree" and requires.periodic:
        raise ConfigError("solver.lookup: tree (Samet's neighbour finding and the point search) does not wrap round a "
                          f"periodic box, which scene {config.scene!r} is; use lookup: cell-map")
    if solver.adapt and solver.criterion == "spread" and not requires.density:
        raise ConfigError(f"solver.criterion: spread adapts to the density, which scene {config.scene!r} does not "
                          "carry; use criterion: activity (or adapt: false)")
    return solver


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
