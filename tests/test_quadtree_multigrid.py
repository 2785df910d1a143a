"""Multigrid on the quadtree's own levels: its convergence on adaptive graded trees, its twin on
a fully refined tree (the uniform grid's multigrid), warm pressures carried through adaptation,
and the residual tolerance of both grids."""
import numpy as np
import pytest

from fluidsim.algorithms.quadtree.params import UNIFORM_AS_QUADTREE_MULTIGRID
from fluidsim.config import validate
from fluidsim.kernels import quadtree as qt
from fluidsim.kernels.quadtree import multigrid as tmg
from fluidsim.runner.frames import build_solver


def _tree(scene: str, side: int, frames: int = 0, **solver):
    config = validate({"name": "mg", "algorithm": "quadtree", "scene": scene, "n": side * side,
                       "dt": 0.05 if scene == "plume" else 0.1, "solver": {"dtype": "float64", "block": 1, **solver}})
    tree = build_solver(config, threads=1)
    for _ in range(frames):
        tree.step(config.dt)
    return tree


def _random_graded_tree(side: int, seed: int = 3):
    """A tree refined at random (30% of the leaves split, six times, from max_level 4), graded 2:1."""
    tree = _tree("random", side, max_level=4)
    rng = np.random.default_rng(seed)
    for _ in range(6):
        tree._delta[:tree.count] = (rng.random(tree.count) < 0.3).astype(np.int8)
        tree._apply_marks(balance=True)
        tree.neighbours(0.0)
    return tree


def _factors(tree, kind: str, cycles: int = 5, seed: int = 1):
    """Residual reduction factor of each of ``cycles`` V-cycles from zero on a random right-hand
    side: the pressure's (zero mean, as a divergence's sum is) or a viscous solve's at dt 0.05 (at
    viscosity 1e-2, 100x the default's, so that the solve is far from the identity)."""
    mg = tree._multigrid
    mg.cycles, mg.tolerance = cycles, 1e-300
    rng = np.random.default_rng(seed)
    x, rhs = np.zeros_like(tree.u), np.zeros_like(tree.u)
    rhs[:tree.count] = rng.standard_normal(tree.count)
    if kind == "pressure":
        rhs[:tree.count] -= rhs[:tree.count].mean()
        mg.solve(tree.bd, x, rhs, tree._pressure_coefficients(), "pressure", None)
    else:
        coefficient = 1e-2
        mg.solve(tree.bx, x, rhs, tree._solve_coefficients(coefficient, 0.05), (coefficient, 0.05),
                 tree._scale(coefficient, 0.05))
    r = mg.last_residuals
    return [r[i + 1] / r[i] for i in range(len(r) - 1) if r[i] > 1e-11 * r[0]]  # above rounding


@pytest.mark.parametrize("kind", ["pressure", "diffusion"])
def test_each_v_cycle_cuts_the_residual_fivefold_on_adaptive_graded_trees(kind):
    """The issue's target, on a plume's tree (128^2 finest, after 30 frames) and a randomly refined
    one (256^2 finest, 7 levels of leaves; the plume at velocity_tolerance 0.1, sparser): every cycle, the largest residual falls 5x or more
    (measured: pressure at most 0.10 on the plume's, 0.13 on the random one; viscous at most
    0.061)."""
    plume = _tree("plume", 128, frames=30, velocity_tolerance=0.1)
    random = _random_graded_tree(256)
    for tree in (plume, random):
        levels = np.unique(tree.nodes[tree.leaves[:tree.count], qt.LEVEL])
        assert len(levels) >= 3 and tree.count < 0.8 * tree.side ** 2  # adaptive: many levels of leaves
        factors = _factors(tree, kind)
        assert tree._multigrid.depths >= 3
        assert max(factors) < 0.2, factors


def test_coarse_levels_are_the_tree_cut_and_conserve_the_restricted_residual():
    """Each level lists the tree cut at its depth (nodes of that level and leaves above it, each
    finest cell covered once), its faces pair up (each face's length seen from both sides), and
    restriction keeps the integrated residual: the pressure's sums, the diffusion's area-weighted."""
    tree = _random_graded_tree(128)
    mg = tree._multigrid
    mg._build()
    n = tree.side
    for level in mg.levels[:mg.depths]:
        cover = np.zeros((n, n), int)
        for i0, i1, j0, j1 in level.boxes[:level.count]:
            cover[j0:j1, i0:i1] += 1
        assert (cover == 1).all()
        pairs = {}
        for e in range(level.count):
            for f in range(level.offsets[e], level.offsets[e + 1]):
                t = int(level.ids[f])
                if t < level.count:
                    pairs[(e, t)] = pairs.get((e, t), 0.0) + float(level.length[f])
        assert all(pairs[(e, t)] == pairs[(t, e)] for e, t in pairs)
        # a wall's ghost slots are runs of cells beside one entry: one wall face an entry and side,
        # the runs' lengths cover each wall once, and a level of few entries has few slots
        walls = {}
        for e in range(level.count):
            for f in range(level.offsets[e], level.offsets[e + 1]):
                if int(level.ids[f]) >= level.count:
                    key = (e, int(level.direction[f]))
                    assert key not in walls
                    walls[key] = float(level.length[f])
        for direction in range(4):
            assert sum(length for (e, d), length in walls.items() if d == direction) == n
        assert level.side <= min(level.count, n)
    assert mg.levels[mg.depths - 1].side == 4  # the coarsest, 4 x 4: a slot a cell of its own side
    rng = np.random.default_rng(0)
    x, rhs = rng.standard_normal(tree.u.shape), rng.standard_normal(tree.u.shape)
    qt.set_border(tree.bd, x, n, tree.count, tree.border_leaf)
    parent, _, _ = mg._transfers[0]
    coarse = mg.levels[0]
    for k, coefficients, mass in ((0.0, tree._pressure_coefficients(), np.ones(tree.count)),
                                  (1.0, tree._solve_coefficients(1e-3, 0.1), tree.areas[:tree.count])):
        a = coefficients[0]
        worst = tmg.restrict_leaves(k, x, rhs, a, np.int64(tree.count), tree._faces, tree.areas, parent,
                                    np.int64(coarse.count), coarse.areas, coarse.rhs, coarse.x, np.int64(n))
        fine = np.array([rhs[e] - (k + a[e] * sum(tree.weight[f] for f in range(tree.offsets[e], tree.offsets[e + 1])))
                         * x[e] + a[e] * sum(tree.weight[f] * x[tree.ids[f]]
                                             for f in range(tree.offsets[e], tree.offsets[e + 1]))
                         for e in range(tree.count)])
        assert worst == pytest.approx(np.abs(fine).max(), rel=1e-12)
        coarse_mass = np.ones(coarse.count) if k == 0 else coarse.areas[:coarse.count]
        assert (coarse.rhs[:coarse.count] * coarse_mass).sum() == pytest.approx((fine * mass).sum(), rel=1e-10)


def test_a_periodic_box_keeps_a_ghost_slot_a_wall_cell_on_every_level():
    """In a periodic box a ghost copies the opposite wall's entry, which need not line up with this
    wall's runs: every level keeps one slot a finest wall cell, and the solve still converges."""
    tree = _tree("taylor_green", 32, frames=2)
    mg = tree._multigrid
    mg._build()
    assert mg.depths >= 2 and all(level.side == tree.side for level in mg.levels[:mg.depths])
    assert max(_factors(tree, "pressure")) < 0.3


@pytest.mark.parametrize("dtype, tolerance", [("float64", 1e-12), ("float32", 1e-4)])
def test_a_fully_refined_tree_runs_the_uniform_grids_multigrid(dtype, tolerance):
    """Without adaptation a fully refined tree's levels are the uniform grid's (side 2^d down to
    4 x 4), its restriction, prolongation, smoother (lexicographic) and walls the same: the fields
    agree to rounding over 4 frames (measured 4e-14 in float64; 1.6e-5 in float32, where the tree
    forms its residuals in float64 and the grid in float32)."""
    base = {"name": "x", "scene": "random", "n": 4096, "dt": 0.1, "seed": 5}
    grid = build_solver(validate({**base, "algorithm": "eulerian",
                                  "solver": {"dtype": dtype, **UNIFORM_AS_QUADTREE_MULTIGRID}}), threads=1)
    tree = build_solver(validate({**base, "algorithm": "quadtree",
                                  "solver": {"dtype": dtype, "adapt": False, "advection": "linear", "block": 1}}), threads=1)
    assert tree._multigrid is not None and len(grid._solve.levels) == 4
    for _ in range(4):
        grid.step(0.1)
        tree.step(0.1)
    assert tree._multigrid.depths == 4
    for key in ("density", "u", "v"):
        a, b = grid.export()[key], tree.export()[key]
        assert np.abs(a - b).max() <= tolerance * np.abs(a).max(), key


def test_warm_pressures_are_carried_through_adaptation_and_start_the_next_solve():
    """A leaf that survives an adaptation keeps its pressure, a split leaf's children take its
    value (merges average); and the carried pressure starts the next frame's solve far closer to
    its answer than zero does."""
    tree = _tree("plume", 64, frames=20)
    before = {int(tree.leaves[p]): tree.p_project[p] for p in range(tree.count)}
    parents = {}
    tree._delta[:tree.count] = 0
    tree._delta[:tree.count:7] = 1  # split every seventh leaf that may split
    for p in range(0, tree.count, 7):
        if not qt.may_split(tree.nodes, np.int64(tree.leaves[p]), tree._max_level):
            tree._delta[p] = 0
    tree._apply_marks(balance=False)
    tree.neighbours(0.05)
    kept = split = 0
    for p in range(tree.count):
        node = int(tree.leaves[p])
        if node in before:
            assert tree.p_project[p] == before[node]
            kept += 1
        else:
            parents.setdefault(int(tree.nodes[node, qt.PARENT]), []).append(tree.p_project[p])
    for parent, values in parents.items():
        assert all(v == before[parent] for v in values)
        split += 1
    assert kept > 0 and split > 0
    # the next frame's first projection: its first residual, warm against cold
    for name in tree.names[:tree.names.index("project")]:
        getattr(tree, name)(0.05)
    div, scratch = np.zeros_like(tree.u), np.zeros_like(tree.u)
    qt.divergence_leaves(tree.u0, tree.v0, div, scratch, tree._half_h, tree.count, tree.side, tree._faces, tree._geometry)
    a = tree._pressure_coefficients()[0]
    warm = tree.p_project.copy()
    qt.set_border(tree.bd, warm, tree.side, tree.count, tree.border_leaf)
    cold = np.zeros_like(warm)
    r_warm = tmg.residual_leaves(0.0, warm, div, a, np.int64(tree.count), tree._faces)
    r_cold = tmg.residual_leaves(0.0, cold, div, a, np.int64(tree.count), tree._faces)
    assert r_warm < 0.5 * r_cold


@pytest.mark.parametrize("algorithm", ["eulerian", "quadtree"])
def test_the_tolerance_stops_the_cycles_once_the_residual_is_small_enough(algorithm):
    """tolerance t: the cycles stop at the first check with residual <= t max|rhs| (at most
    `cycles`); a tight one takes more cycles than a loose one, and each ends within its bound."""
    config = {"name": "t", "algorithm": algorithm, "scene": "plume", "n": 64 * 64, "dt": 0.05}
    taken = {}
    for tolerance in (1e-2, 1e-7):
        cells = {"block": 1} if algorithm == "quadtree" else {}
        solver = build_solver(validate({**config, "solver": {"dtype": "float64", "cycles": 40,
                                                             "tolerance": tolerance, **cells}}), threads=1)
        for _ in range(3):
            solver.step(0.05)
        mg = solver._multigrid if algorithm == "quadtree" else solver._solve
        u0, v0 = solver.u.copy(), solver.v.copy()
        if algorithm == "quadtree":
            rhs, p = np.zeros_like(solver.u), np.zeros_like(solver.u)
            qt.divergence_leaves(u0, v0, rhs, np.zeros_like(p), solver._half_h, solver.count, solver.side,
                                 solver._faces, solver._geometry)
            mg.solve(solver.bd, p, rhs, solver._pressure_coefficients(), "pressure", None)
            largest = np.abs(rhs[:solver.count]).max()
        else:
            rhs, p = np.zeros_like(solver.u), np.zeros_like(solver.u)
            solver._divergence(u0, v0, rhs, p, solver._half_h)
            mg(solver.bp, p, rhs, solver._one, solver._quarter, 1)
            largest = np.abs(rhs[1:-1, 1:-1]).max()
        residuals = mg.last_residuals
        assert residuals[-1] <= tolerance * largest
        assert all(r > tolerance * largest for r in residuals[:-1])  # it stopped at the first small enough
        taken[tolerance] = len(residuals) - 1
    assert 1 <= taken[1e-2] < taken[1e-7] < 40
