"""The uniform grid's config rules for a scene: the defaults a scene changes and the settings it
refuses (one ConfigError line naming the field and the fix). Numba-free."""
from __future__ import annotations

from ...strict import ConfigError

OBSTACLE_DEFAULTS = {"linear_solver": "gauss-seidel", "ordering": "lexicographic", "advection": "linear"}
"""What the uniform grid's defaults become on a scene with obstacles, which the masked kernels
model with lexicographic Gauss-Seidel only (a value set in the config is kept, and refused)."""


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
