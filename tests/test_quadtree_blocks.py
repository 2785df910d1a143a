"""Block leaves (solver.block > 1): each leaf a b x b block of cells with a ghost ring, the uniform
grid's stencils inside (issue 27, item 4). Small sides only: these compile the block kernels once
(float64) and share them."""
import numpy as np
import pytest

from fluidsim.config import validate
from fluidsim.runner.frames import build_solver
from fluidsim.kernels.quadtree import blocks as kb
from fluidsim.strict import ConfigError

BLOCK_KERNELS = [kb.block_links, kb.ghost_plan, kb._planned_flux, kb._planned_value, kb._fill_edges, kb._fill_corners,
                 kb.block_sweeps, kb.block_residual, kb.block_divergence,
                 kb.block_gradient, kb.block_frames, kb._advect_cells, kb.maccormack_correct,
                 kb.block_resample, kb.block_summary, kb.load_blocks, kb.block_cut, kb.cut_restrict, kb.cut_prolong,
                 kb.deepest]
"""Every kernel of block leaves (tests/test_eulerian.py's cache test loads each from the cache)."""


def _solver(scene, side, block, dtype="float64", **solver):
    config = validate({"name": "b", "scene": scene, "n": side * side, "seed": 5, "algorithm": "quadtree",
                       "solver": {"dtype": dtype, "block": block, **solver}})
    return build_solver(config, threads=1), config.dt


def _uniform(scene, side, dtype="float64", **solver):
    config = validate({"name": "u", "scene": scene, "n": side * side, "seed": 5, "algorithm": "eulerian",
                       "solver": {"dtype": dtype, **solver}})
    return build_solver(config, threads=1), config.dt


@pytest.mark.parametrize("scene", ["random", "taylor_green", "cavity"])
def test_a_fully_refined_block_tree_at_converged_solves_is_the_uniform_grid(scene):
    """Without adaptation every block has same-size neighbours (or walls, or the periodic wrap),
    so its ghosts are the uniform grid's cells and every stencil the grid's: converged solves
    (10 V-cycles) then leave the two within the solves' residual, here 1e-7 relative over 4
    frames (MacCormack, walls, a lid-driven box, a periodic box)."""
    grid, dt = _uniform(scene, 32, cycles=10)
    tree, _ = _solver(scene, 32, 4, adapt=False, cycles=10)
    assert type(tree).__name__ == "BlockTreeSolver" and tree.parcels() == 32 * 32
    for _ in range(4):
        grid.step(dt)
        tree.step(dt)
    a, b = grid.export(), tree.export()
    for key in ("u", "v") + (("density",) if scene == "random" else ()):
        assert np.linalg.norm(b[key] - a[key]) <= 1e-7 * np.linalg.norm(a[key]), key


@pytest.mark.parametrize("solve", ["pressure", "viscous"])
def test_multigrid_on_an_adaptive_block_tree_cuts_the_residual_fivefold_a_cycle(solve):
    """The block levels (b, b/2, ..., 1 cells a block side) and then the tree's own levels: on a
    graded tree refined round the vortex only (start: active), a solve of a random right-hand
    side from zero (the pressure's made compatible: its cells' h^2-scaled values sum to zero)
    falls at least 5x in each of 4 cycles (viscosity 1e-2, dt 0.05, as the cell tree's test)."""
    tree, _ = _solver("taylor_vortex", 128, 4, start="active", cycles=5, tolerance=1e-30)
    count = tree.tree.count
    assert count < (128 // 4) ** 2 // 2  # adaptive: fewer than half the blocks of a full tree
    widths = tree._widths()
    assert len(np.unique(widths)) >= 3  # leaves on several levels
    rhs = np.zeros_like(tree.d0)
    values = np.random.default_rng(1).standard_normal((count, 4, 4))
    rhs[:count, 1:-1, 1:-1] = values - values.mean() if solve == "pressure" else values
    x = np.zeros_like(rhs)
    if solve == "pressure":
        tree._solve(tree.bd, x, rhs)
    else:
        tree._solve(tree.bx, x, rhs, 1e-2, 0.05)
    residuals = tree.last_residuals
    assert len(residuals) == 6
    for before, after in zip(residuals, residuals[1:5]):
        assert after <= before / 5, residuals


@pytest.mark.parametrize("level", ["leaves", "cut"])
def test_the_ghost_plan_makes_the_pressure_operator_conservative(level):
    """Across a coarse/fine side the flux ghosts (the ghost plan's) give each face the same flux
    from both sides, and a wall's ghost (Neumann) none: so the five-point operator's face fluxes,
    sum(ghost or neighbour - own) over each cell's faces, telescope to zero over the whole tree
    for any field, and the operator is symmetric, on the leaves and on a multigrid cut alike (a
    ghost gathered from the wrong cells breaks the symmetry). A constant field's sampled ghosts
    (the value plan's injections and means) are that constant."""
    from fluidsim.kernels.quadtree import blocks as kb

    tree, _ = _solver("taylor_vortex", 128, 4, start="active")
    tree._build_cuts()
    count, boxes, leaf_at, links, m, plan = tree._where if level == "leaves" else tree._cuts[0].where
    assert plan[1].shape[0] > 0  # coarse/fine ghosts to plan

    def operator(values):
        x = np.zeros((int(count), 6, 6))
        x[:, 1:-1, 1:-1] = values
        kb._fill_edges(tree.bd, x, count, links, np.int64(4))
        kb._planned_flux(x, plan)
        return x[:, 2:, 1:-1] + x[:, :-2, 1:-1] + x[:, 1:-1, 2:] + x[:, 1:-1, :-2] - 4 * values

    rng = np.random.default_rng(3)
    x, y = rng.standard_normal((2, int(count), 4, 4))
    flux = operator(x)
    assert abs(flux.sum()) <= 1e-12 * np.abs(flux).sum()
    # each face's weight seen from both sides: the operator is symmetric (y.Lx = x.Ly) and
    # negative semi-definite, as a cell-centred Laplacian with matched face fluxes is
    assert abs((y * flux).sum() - (x * operator(y)).sum()) <= 1e-12 * np.abs(y * flux).sum()
    assert (x * flux).sum() < 0
    constant = np.zeros((int(count), 6, 6))
    constant[:, 1:-1, 1:-1] = 2.5
    kb._fill_edges(tree.bd, constant, count, links, np.int64(4))
    kb._planned_value(constant, plan)
    edges = np.concatenate([constant[:, 0, 1:-1], constant[:, -1, 1:-1], constant[:, 1:-1, 0], constant[:, 1:-1, -1]])
    assert np.all(edges == 2.5)


def test_adaptation_keeps_every_blocks_integral():
    """Splits inject their parent's cells and merges average their children's: the density's
    integral is the same before and after every change of the plume's tree of blocks, which
    does change."""
    tree, dt = _solver("plume", 64, 4, velocity_tolerance=0.1)
    changes = 0
    for _ in range(12):
        for name, stage in tree.stages():
            if name == "adapt":
                before, count = tree.diagnostics()["mass"], tree.tree.count
                stage(dt)
                tree.neighbours(dt)
                assert tree.diagnostics()["mass"] == pytest.approx(before, rel=1e-13, abs=1e-300)
                changes += tree.tree.count != count
            else:
                stage(dt)
    assert changes > 0


def test_a_checkpoint_continues_bit_for_bit():
    first, dt = _solver("plume", 64, 4, velocity_tolerance=0.1)
    for _ in range(6):
        first.step(dt)
    second, _ = _solver("plume", 64, 4, velocity_tolerance=0.1)
    for _ in range(3):
        second.step(dt)
    saved = second.checkpoint()
    third, _ = _solver("plume", 64, 4, velocity_tolerance=0.1)
    third.restore(saved)
    for _ in range(3):
        third.step(dt)
    a, b = first.export(), third.export()
    for key in ("density", "u", "v", "leaves"):
        assert np.array_equal(a[key], b[key]), key


def test_the_vortex_on_blocks_is_as_accurate_as_on_the_uniform_grid():
    """taylor_vortex at 128^2 with blocks of 8 at its defaults: the velocity error against the
    exact solution within 1.2x the uniform grid's, on a tree of far fewer cells."""
    from fluidsim.registry import SCENES

    grid, dt = _uniform("taylor_vortex", 128, dtype="float32")
    tree, _ = _solver("taylor_vortex", 128, 8, dtype="float32")
    for _ in range(20):
        grid.step(dt)
        tree.step(dt)
    config = validate({"name": "e", "scene": "taylor_vortex", "n": 128 * 128, "algorithm": "quadtree"})
    metrics = SCENES["taylor_vortex"].metrics("quadtree")
    e_grid, e_tree = (metrics(solver.export(), 20 * dt, config.scene_params_model(), config.solver_params())
                      ["taylor_vortex_l2_velocity"] for solver in (grid, tree))
    assert e_tree <= 1.2 * e_grid, (e_tree, e_grid)
    assert tree.parcels() < 0.5 * 128 * 128


@pytest.mark.parametrize("side, block, message", [
    (100, 8, r"^solver.block: 8 needs side / block to be a whole power of two \(100 / 8 = 12.5\)"),
    (96, 8, r"^solver.block: 8 needs side / block to be a whole power of two \(96 / 8 = 12\); use a side of "
            r"block x 2\^k \(such as 64 or 128\)"),
])
def test_a_block_that_does_not_divide_the_side_into_a_power_of_two_is_refused(side, block, message):
    with pytest.raises(ConfigError, match=message):
        validate({"name": "b", "scene": "random", "n": side * side, "algorithm": "quadtree", "solver": {"block": block}})


def test_a_block_with_samets_search_is_refused():
    with pytest.raises(ConfigError, match=r"^solver.lookup: tree cannot find leaves of blocks \(block: 4\)"):
        validate({"name": "b", "scene": "random", "n": 64 * 64, "algorithm": "quadtree",
                  "solver": {"block": 4, "lookup": "tree"}})
    with pytest.raises(ConfigError, match="solver.block"):
        validate({"name": "b", "scene": "random", "n": 64 * 64, "algorithm": "quadtree", "solver": {"block": 3}})
    with pytest.raises(ConfigError, match=r"^solver.balance: false leaves blocks \(block: 8\) beside leaves"):
        validate({"name": "b", "scene": "random", "n": 64 * 64, "algorithm": "quadtree",
                  "solver": {"block": 8, "balance": False}})
    ungraded = validate({"name": "b", "scene": "random", "n": 64 * 64, "algorithm": "quadtree",
                         "solver": {"balance": False}})
    assert ungraded.solver["block"] == 1  # auto: cell leaves on an ungraded tree
    with pytest.raises(ConfigError, match=r"^solver.max_level: 5 is deeper than a 16\^2 tree of 4\^2 blocks goes"):
        validate({"name": "b", "scene": "random", "n": 64 * 64, "algorithm": "quadtree",
                  "solver": {"block": 4, "max_level": 5}})


def test_the_warm_up_compiles_every_kernel_a_block_frame_calls():
    """The warm-up scene of block leaves is 4 x 4 blocks (the spec's warm_n), so its tree has a
    coarse level and its multigrid compiles the tree's transfers: a later frame at another size
    compiles nothing."""
    from numba.core.registry import CPUDispatcher

    import fluidsim.kernels.quadtree as qt
    from fluidsim.kernels.quadtree import blocks as kb
    from fluidsim.kernels.quadtree import multigrid as tmg
    from fluidsim.runner.frames import warm_up

    def signatures():
        return {(module.__name__, name): len(kernel.signatures) for module in (kb, qt, tmg)
                for name, kernel in vars(module).items() if isinstance(kernel, CPUDispatcher)}

    config = validate({"name": "w", "scene": "taylor_vortex", "n": 128 * 128, "algorithm": "quadtree",
                       "solver": {"block": 8}})
    warm_up(config, 1)
    before = signatures()
    solver = build_solver(config, threads=1)
    solver.step(config.dt)
    solver.diagnostics()
    assert signatures() == before
