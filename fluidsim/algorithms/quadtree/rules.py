"""The quadtree's config rules for a scene: the settings it refuses (one ConfigError line naming
the field and the fix). Numba-free."""
from __future__ import annotations

from ...strict import ConfigError


def finest_level(side: int) -> int:
    """The level of a one-cell leaf of a side x side tree: nodes split at integer midpoints, so a
    range of m cells needs ceil(log2 m) splits (5 for 32, 7 for 96 and 112, 0 for 1)."""
    return max(side - 1, 0).bit_length()


def quadtree_rules(config, solver, requires):
    """Samet's search does not wrap a periodic box; the spread criterion needs a density; no
    max_level deeper than the finest; block leaves need side / block a power of two and the cell map."""
    from .params import auto_block, velocity_tolerance_of

    if solver.block == "auto":
        solver = solver.model_copy(update={"block": auto_block(config.side, solver.lookup, solver.balance)})
    if solver.velocity_tolerance == "auto":
        solver = solver.model_copy(update={"velocity_tolerance": velocity_tolerance_of(solver, solver.block)})
    if solver.block > 1:
        blocks = config.side // solver.block
        if config.side % solver.block or blocks & (blocks - 1):
            lower = solver.block << max(blocks.bit_length() - 1, 0)
            raise ConfigError(f"solver.block: {solver.block} needs side / block to be a whole power of two "
                              f"({config.side} / {solver.block} = {config.side / solver.block:g}); use a side of "
                              f"block x 2^k (such as {lower} or {2 * lower}), or block: 1")
        if solver.lookup != "cell-map":
            raise ConfigError(f"solver.lookup: {solver.lookup} cannot find leaves of blocks (block: {solver.block}): "
                              "use lookup: cell-map, or block: 1")
        if not solver.balance:
            raise ConfigError(f"solver.balance: false leaves blocks (block: {solver.block}) beside leaves of several "
                              "sizes, where their ghosts and fluxes are not exact: use balance: true, or block: 1")
    finest = finest_level(config.side // solver.block)
    if solver.max_level is not None and solver.max_level > finest:
        what = f"{config.side}^2 tree goes (its one-cell leaves" if solver.block == 1 else \
            f"{config.side // solver.block}^2 tree of {solver.block}^2 blocks goes (its smallest blocks"
        raise ConfigError(f"solver.max_level: {solver.max_level} is deeper than a {what} are at level {finest}); use "
                          f"0-{finest}, or leave it unset for the finest")
    if solver.lookup == "tree" and requires.periodic:
        raise ConfigError("solver.lookup: tree (Samet's neighbour finding and the point search) does not wrap round a "
                          f"periodic box, which scene {config.scene!r} is; use lookup: cell-map")
    if solver.adapt and solver.criterion == "spread" and not requires.density:
        raise ConfigError(f"solver.criterion: spread adapts to the density, which scene {config.scene!r} does not "
                          "carry; use criterion: activity (or adapt: false)")
    return solver
