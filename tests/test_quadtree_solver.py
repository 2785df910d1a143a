"""Stam's solver on the quadtree: the uniform solver's twin when fully refined, and stable."""
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fluidsim.config import validate as _validate
from fluidsim.kernels import quadtree as qt
from fluidsim.kernels.quadtree import multigrid as tmg
from fluidsim.runner.frames import build_solver
from fluidsim.algorithms.quadtree.params import ESSAY_SOLVES, UNIFORM_AS_QUADTREE


def validate(data):
    """config.validate with cell leaves (``block: 1``) unless a test sets a block: this module
    tests the cell-leaf tree (block leaves: test_quadtree_blocks.py)."""
    if data.get("algorithm") == "quadtree":
        data = {**data, "solver": {"block": 1, **data.get("solver", {})}}
    return _validate(data)


ESSAY_TREE = {"criterion": "spread", "balance": False, "lookup": "tree"}
"""The essay's adaptation (the defaults are the activity criterion, graded, with the cell map)."""

QUADTREE_KERNELS = [qt.split, qt.merge, qt.collect_leaves, qt.face_neighbours, qt.build_faces[True],
                    qt.build_faces[False], qt.set_border, qt.gauss_seidel_leaves, qt.divergence_leaves,
                    qt.subtract_gradient_leaves, qt.advect_leaves[True], qt.advect_leaves[False],
                    qt.advect_velocity_leaves[False], qt.gather, qt.scatter, qt.mark_adaptation, qt.balance_marks, qt.apply_adaptation, qt.refine_all,
                    qt.load_cells, qt.solve_coefficients, qt.pressure_coefficients, qt.count_refinement,
                    qt.refine_where, qt.maccormack_leaves[True], qt.collect_cut, tmg.deepest_level, tmg.coarsen_level,
                    tmg.restrict_leaves, tmg.prolong_leaves]

EQUAL_SCRIPT = """
import sys, numpy as np
from fluidsim.config import validate
from fluidsim.runner.frames import build_solver
from fluidsim.algorithms.quadtree.params import ESSAY_SOLVES, UNIFORM_AS_QUADTREE
base = {"name": "x", "scene": "random", "n": int(sys.argv[2]), "dt": 0.1, "seed": 5}
e = build_solver(validate({**base, "algorithm": "eulerian", "solver": {"dtype": sys.argv[1], **UNIFORM_AS_QUADTREE}}),
                 threads=1)
q = build_solver(validate({**base, "algorithm": "quadtree", "solver": {"dtype": sys.argv[1], "adapt": False, **ESSAY_SOLVES}}), threads=1)
for _ in range(4):
    e.step(0.1)
    q.step(0.1)
a, b = e.export(), q.export()
print(all(np.array_equal(a[k], b[k]) for k in ("density", "u", "v")))
"""


@pytest.mark.parametrize("dtype", ["float64", "float32"])
@pytest.mark.parametrize("n", [256, 144])  # 12^2: midpoint splits of a size that is not a power of two
def test_fully_refined_without_adaptation_equals_the_uniform_solver_bit_for_bit(dtype, n, worker_env):
    """Same stencils, same summation order, same row-major sweep: identical operations. FMA
    contraction is switched off for this comparison, since LLVM fuses a*b+c differently in
    differently shaped loops (see the next test)."""
    out = subprocess.run([sys.executable, "-c", EQUAL_SCRIPT, dtype, str(n)], capture_output=True, text=True,
                         env=dict(worker_env, FLUIDSIM_CONTRACT="0"), check=True)
    assert out.stdout.strip() == "True"


def test_fully_refined_matches_the_uniform_solver_to_rounding_with_contraction():
    """With FMA contraction each fused operation may round once instead of twice: the two
    solvers then differ by a few ulps per frame, here held to 1e-12 relative over 4 frames."""
    base = {"name": "x", "scene": "random", "n": 256, "dt": 0.1, "seed": 5}
    e = build_solver(validate({**base, "algorithm": "eulerian", "solver": {"dtype": "float64", **UNIFORM_AS_QUADTREE}}), threads=1)
    q = build_solver(validate({**base, "algorithm": "quadtree", "solver": {"dtype": "float64", "adapt": False, **ESSAY_SOLVES}}), threads=1)
    for _ in range(4):
        e.step(0.1)
        q.step(0.1)
    for key in ("density", "u", "v"):
        a, b = e.export()[key], q.export()[key]
        assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max()


def _leaf_partition_ok(solver):
    n = solver.side
    cover = np.zeros((n, n), int)
    for i0, i1, j0, j1 in solver.export()["leaves"]:
        cover[j0:j1, i0:i1] += 1
    return (cover == 1).all()


def _step_checking_that_adaptation_conserves_mass(solver, dt):
    """One frame, stage by stage; across adapt (with its rebuild) the mass is unchanged to rounding."""
    for name, stage in solver.stages():
        if name == "adapt":
            before = solver.diagnostics()["mass"]
            stage(dt)
            solver.neighbours(dt)
            assert solver.diagnostics()["mass"] == pytest.approx(before, rel=1e-13)
        else:
            stage(dt)


def test_adaptation_conserves_mass_exactly_and_keeps_a_partition():
    solver = build_solver(validate({"name": "x", "algorithm": "quadtree", "scene": "random", "n": 1024, "dt": 0.1,
                                    "solver": {"dtype": "float64", "diffusion": 1e-2, "viscosity": 1e-2, **ESSAY_TREE}}),
                          threads=1)  # diffusive enough that a 32^2 random field smooths and coarsens
    counts = []
    for _ in range(12):
        _step_checking_that_adaptation_conserves_mass(solver, 0.1)
        counts.append(solver.count)
        assert _leaf_partition_ok(solver)
    # the random scene coarsens as it smooths, as the essay saw: measured 1,024 leaves for two
    # frames, then fewer every frame, 430 after 12
    assert all(later <= earlier for earlier, later in zip(counts, counts[1:])) and counts[-1] < 600
    assert solver.meta[qt.META_BLOCKS] <= qt.max_internal_nodes(32)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(dt=st.sampled_from([1e-6, 0.1, 10.0, 1e3]), viscosity=st.sampled_from([0.0, 1e-4, 1e6]),
       diffusion=st.sampled_from([0.0, 1e-4, 1e6]), dtype=st.sampled_from(["float32", "float64"]))
def test_maximum_principle_and_finiteness_at_the_extremes(dt, viscosity, diffusion, dtype):
    solver = build_solver(validate({"name": "x", "algorithm": "quadtree", "scene": "random", "n": 256, "dt": dt,
                                    "solver": {"dtype": dtype, "viscosity": viscosity, "diffusion": diffusion}}),
                          threads=1)
    start = solver.diagnostics()
    slack = 1e-5 if dtype == "float32" else 1e-12
    for _ in range(4):
        solver.step(dt)
        assert solver.is_finite()
        d = solver.diagnostics()
        assert d["density_min"] >= start["density_min"] - slack * start["density_max"]
        assert d["density_max"] <= start["density_max"] * (1 + slack)
        # no energy created; the largest component measured at most 1.09x the start's here
        assert d["kinetic_energy"] <= start["kinetic_energy"] * (1 + slack)
        assert d["max_speed"] <= 1.3 * start["max_speed"]


JIT_OFF_SCRIPT = """
import sys, numpy as np
from fluidsim.config import validate
from fluidsim.runner.frames import build_solver
solver = build_solver(validate({"name": "x", "algorithm": "quadtree", "scene": "random", "n": 64, "dt": 0.1,
                                "solver": {"dtype": "float64", "block": int(sys.argv[2])}}), threads=1)
for _ in range(3):
    solver.step(0.1)
np.savez(sys.argv[1], **solver.export())
"""


@pytest.mark.parametrize("block", [1, 2])  # cell leaves; block leaves (a 4 x 4 tree of 2 x 2 blocks)
def test_jit_off_gives_the_same_tree_and_fields_as_jit_on(block, tmp_path, worker_env):
    out = tmp_path / "off.npz"
    subprocess.run([sys.executable, "-c", JIT_OFF_SCRIPT, str(out), str(block)], check=True,
                   env=dict(worker_env, NUMBA_DISABLE_JIT="1"))
    solver = build_solver(validate({"name": "x", "algorithm": "quadtree", "scene": "random", "n": 64, "dt": 0.1,
                                    "solver": {"dtype": "float64", "block": block}}), threads=1)
    for _ in range(3):
        solver.step(0.1)
    with np.load(out) as off:
        on = solver.export()
        assert np.array_equal(off["leaves"], on["leaves"])
        for key in ("density", "u", "v"):
            np.testing.assert_allclose(off[key], on[key], rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("algorithm", ["eulerian", "quadtree"])
def test_sources_add_exactly_the_mass_they_declare(algorithm):
    config = validate({"name": "x", "algorithm": algorithm, "scene": "plume", "n": 1024, "dt": 0.05,
                       "solver": {"dtype": "float64"}, "scene_params": {"radius": 0.1, "density_rate": 30.0}})
    solver = build_solver(config, threads=1)
    stages = dict(solver.stages())
    assert "add_sources" in stages
    side = 32
    centres = (np.arange(side) + 0.5) / side
    X, Y = np.meshgrid(centres, centres)
    declared = 30.0 * np.count_nonzero((X - 0.5) ** 2 + (Y - 0.1) ** 2 <= 0.1 ** 2) / side ** 2  # per unit time
    for _ in range(3):
        before = solver.diagnostics()["mass"]
        stages["add_sources"](0.05)
        assert solver.diagnostics()["mass"] - before == pytest.approx(0.05 * declared, rel=1e-12)
        solver.step(0.05)


def test_a_scene_without_sources_runs_no_source_stage():
    for algorithm in ("eulerian", "quadtree"):
        solver = build_solver(validate({"name": "x", "algorithm": algorithm, "n": 256}), threads=1)
        assert "add_sources" not in [name for name, _ in solver.stages()]


PLUME_SCRIPT = """
import numpy as np
from fluidsim.config import validate
from fluidsim.runner.frames import build_solver
from fluidsim.algorithms.quadtree.params import ESSAY_SOLVES, UNIFORM_AS_QUADTREE
base = {"name": "x", "scene": "plume", "n": 1024, "dt": 0.05, "scene_params": {"radius": 0.1}}
e = build_solver(validate({**base, "algorithm": "eulerian", "solver": UNIFORM_AS_QUADTREE}), threads=1)
q = build_solver(validate({**base, "algorithm": "quadtree", "solver": {"adapt": False, **ESSAY_SOLVES}}), threads=1)
for _ in range(5):
    e.step(0.05)
    q.step(0.05)
print(all(np.array_equal(e.export()[k], q.export()[k]) for k in ("density", "u", "v")))
"""


def test_the_plume_on_a_fully_refined_tree_equals_the_uniform_solver(worker_env):
    out = subprocess.run([sys.executable, "-c", PLUME_SCRIPT], capture_output=True, text=True,
                         env=dict(worker_env, FLUIDSIM_CONTRACT="0"), check=True)
    assert out.stdout.strip() == "True"


def test_a_source_is_never_coarsened_away():
    solver = build_solver(validate({"name": "x", "algorithm": "quadtree", "scene": "plume", "n": 4096, "dt": 0.05}),
                          threads=1)
    for _ in range(8):
        solver.step(0.05)
    side = 64
    centres = (np.arange(side) + 0.5) / side
    X, Y = np.meshgrid(centres, centres)
    source = (X - 0.5) ** 2 + (Y - 0.1) ** 2 <= 0.02 ** 2
    for i0, i1, j0, j1 in solver.export()["leaves"]:
        cells = source[j0:j1, i0:i1]
        assert cells.all() or not cells.any()  # no leaf straddles the source's edge
    assert solver.count < 4096  # the empty box did coarsen


def _graded(solver) -> bool:
    """Every pair of face neighbours (leaves, not ghosts) within one level of each other, unless
    the coarser one is a single cell (a degenerate split of a size that is not a power of two
    puts single cells at different levels)."""
    leaves = solver.leaves[:solver.count]
    levels = solver.nodes[leaves, qt.LEVEL]
    for position in range(solver.count):
        faces = solver.ids[solver.offsets[position]:solver.offsets[position + 1]]
        faces = faces[faces < solver.count]
        for t in faces[levels[faces] < levels[position] - 1]:
            if qt.can_split(solver.nodes, leaves[t]):
                return False
    return True


@pytest.mark.parametrize("side", [64, 48])
def test_activity_adaptation_conserves_mass_keeps_a_graded_partition_and_coarsens_the_empty_box(side):
    solver = build_solver(validate({"name": "x", "algorithm": "quadtree", "scene": "plume", "n": side * side,
                                    "dt": 0.05, "solver": {"dtype": "float64", "criterion": "activity",
                                                           "balance": True, **ESSAY_SOLVES}}), threads=1)
    for _ in range(15):
        _step_checking_that_adaptation_conserves_mass(solver, 0.05)
        assert _leaf_partition_ok(solver)
        assert _graded(solver)
    assert solver.count < 0.75 * side * side  # the still, empty box is coarse


def test_balance_marks_grade_any_sequence_of_random_marks():
    """Random split and merge wishes, graded by balance_marks, leave a 2:1 tree every time."""
    rng = np.random.default_rng(3)
    solver = build_solver(validate({"name": "x", "algorithm": "quadtree", "scene": "random", "n": 32 * 32,
                                    "dt": 0.1, "solver": {"dtype": "float64", "adapt": False, **ESSAY_SOLVES}}), threads=1)
    for _ in range(25):
        count = solver.count
        delta = rng.choice(np.array([-1, 0, 1], np.int8), size=count, p=[0.6, 0.3, 0.1])
        marks = np.zeros(solver.count, np.int8)
        for position in range(count):  # a merge wish counts only if all four siblings share it
            k = solver.leaves[position]
            if delta[position] == 1 and qt.can_split(solver.nodes, k):
                marks[position] = 1
        for position in range(count):
            k = solver.leaves[position]
            parent = solver.nodes[k, qt.PARENT]
            if parent < 0 or delta[position] != -1:
                continue
            siblings = solver.nodes[parent, qt.CHILD] + np.arange(4)
            if all(solver.nodes[c, qt.CHILD] == qt.LEAF and marks[solver.position_of[c]] == 0
                   and delta[solver.position_of[c]] == -1 for c in siblings):
                marks[[solver.position_of[c] for c in siblings]] = -1
        solver._delta[:count] = marks
        solver._apply_marks(balance=True)
        solver.neighbours(0.1)
        assert _leaf_partition_ok(solver)
        assert _graded(solver)


def test_the_activity_tree_tracks_the_uniform_plume_and_the_error_grows_as_the_tolerance_loosens():
    base = {"name": "x", "scene": "plume", "n": 128 * 128, "dt": 0.05, "solver": {"dtype": "float64"}}
    uniform = build_solver(validate({**base, "algorithm": "eulerian", "solver": {"dtype": "float64", **UNIFORM_AS_QUADTREE}}),
                           threads=1)
    for _ in range(40):
        uniform.step(0.05)
    reference = uniform.export()["density"]
    errors, leaves = [], []
    for tolerance in (3e-3, 3e-2, 1e-1):
        solver = build_solver(validate({**base, "algorithm": "quadtree", "solver": {
            "dtype": "float64", "criterion": "activity", "balance": True, "velocity_tolerance": tolerance,
            **ESSAY_SOLVES}}), threads=1)
        for _ in range(40):
            solver.step(0.05)
        density = solver.export()["density"]
        errors.append(np.linalg.norm(density - reference) / np.linalg.norm(reference))
        leaves.append(solver.count)
    assert errors[0] < 0.05  # measured 2.5%
    assert errors[0] < errors[1] < errors[2]  # the trade: fewer leaves, more error
    assert leaves[0] > leaves[1] > leaves[2]
    assert leaves[0] < 0.75 * 128 * 128


def test_warm_and_cached_quadtree_trials_compile_nothing_in_any_frame(tmp_path):
    """The 4x4 warm-up scene never adapts; without exercising adaptation, the first frame that
    merged compiled its kernels (0.7-0.9 s measured at 16384) inside a 'warm' trial."""
    from fluidsim.runner.run import execute_trial, prime_cache

    config = validate({"name": "w", "algorithm": "quadtree", "scene": "random", "n": 4096, "frames": 6, "trials": 1,
                       "dt": 0.1, "jit": "warm", "solver": {"dtype": "float32", **ESSAY_TREE}})
    for jit in ("warm", "cached"):
        cache = tmp_path / jit
        cache.mkdir()
        if jit == "cached":
            assert prime_cache(config, 1, cache).result["status"] == "ok"
        frames = execute_trial(config.model_copy(update={"jit": jit}), 1, 1, cache).result["frames"]
        assert [f["compile_ns"] for f in frames] == [0] * 6, jit  # the first merge comes in frame 5
        assert min(f["parcels"] for f in frames) < 4096  # the tree did adapt during the trial


def test_adapt_every_k_frames_changes_the_tree_on_those_frames_only():
    config = validate({"name": "k", "algorithm": "quadtree", "scene": "plume", "n": 64 * 64, "dt": 0.05,
                       "solver": {"dtype": "float64", "criterion": "activity", "adapt_every": 3}})
    solver = build_solver(config, threads=1)
    counts = []
    for _ in range(9):
        solver.step(config.dt)
        counts.append(solver.count)
    assert counts[0] == counts[1] == counts[2] and counts[3] == counts[4] == counts[5]
    assert counts[6] == counts[7] == counts[8] and len(set(counts)) > 1  # it did adapt, on frames 1, 4 and 7


def _smooth_fields(side):
    """A smooth swirl, a drift upwards and a Gaussian blob of density, sampled at cell centres."""
    c = (np.arange(side) + 0.5) / side
    X, Y = np.meshgrid(c, c)
    return {"u": 0.5 * np.sin(np.pi * X) * np.cos(np.pi * Y), "v": 0.2 - 0.5 * np.cos(np.pi * X) * np.sin(np.pi * Y),
            "density": np.exp(-((X - 0.5) ** 2 + (Y - 0.3) ** 2) / 0.02)}


def test_a_tree_of_coarse_leaves_is_stams_solver_on_the_coarse_grid():
    """Interpolation between leaves: a tree held at max_level 5 over 64^2 finest cells has 32^2
    leaves of 2 x 2 cells, and its back-trace interpolates on the lattice of the leaves' own
    spacing, so it is Stam's solver at 32^2 up to the ghost values of its finer border (measured
    2e-3 in density after 10 frames). Sampling the piecewise-constant leaves at finest-cell
    centres instead left every displacement under a quarter leaf without effect: 0.35."""
    from fluidsim.runner.frames import solver_class
    from fluidsim.algorithms.eulerian.params import EulerianParams
    from fluidsim.algorithms.quadtree.params import QuadtreeParams

    coarse = _smooth_fields(32)
    fine = {k: np.kron(v, np.ones((2, 2))) for k, v in coarse.items()}
    grid = solver_class("eulerian")(coarse, EulerianParams(dtype="float64", **UNIFORM_AS_QUADTREE))
    tree = solver_class("quadtree")(fine, QuadtreeParams(dtype="float64", adapt=False, max_level=5, **ESSAY_SOLVES))
    assert tree.count == 32 * 32
    for _ in range(10):
        grid.step(0.02)
        tree.step(0.02)
    mine = {k: tree.export()[k].reshape(32, 2, 32, 2).mean(axis=(1, 3)) for k in ("density", "u", "v")}
    for key, tolerance in (("density", 5e-3), ("u", 1e-2), ("v", 1e-2)):
        assert np.abs(mine[key] - grid.export()[key]).max() < tolerance, key


def test_max_level_bounds_the_tree_at_every_frame_and_the_default_is_the_finest():
    """No leaf is ever deeper than max_level; the tree starts refined to it; adaptation still
    conserves mass and keeps a graded partition; max_level = log2(side) is the default, bit for bit."""
    base = {"name": "x", "algorithm": "quadtree", "scene": "plume", "n": 64 * 64, "dt": 0.05}
    solver_base = {"dtype": "float64", "criterion": "activity", "balance": True}
    runs = {}
    for level in (None, 6, 4):
        solver = build_solver(validate({**base, "solver": {**solver_base, "max_level": level}}), threads=1)
        if level == 4:
            assert solver.count == 16 * 16  # refined to level 4, not to the finest cell
        for _ in range(12):
            _step_checking_that_adaptation_conserves_mass(solver, 0.05)
            assert solver.nodes[solver.leaves[:solver.count], qt.LEVEL].max() <= (level or 6)
            assert _leaf_partition_ok(solver) and _graded(solver)
        runs[level] = solver.export()
    assert all(np.array_equal(runs[None][k], runs[6][k]) for k in ("density", "u", "v", "leaves"))
    assert not np.array_equal(runs[None]["density"], runs[4]["density"])
    with pytest.raises(Exception, match="max_level"):
        validate({**base, "solver": {"max_level": -1}})


@pytest.mark.parametrize("scene,solver,side", [
    ("plume", {"criterion": "activity", "balance": True}, 64),
    ("plume", {"criterion": "activity", "balance": False}, 96),  # ungraded, not a power of two
    ("random", {"diffusion": 1e-2, "viscosity": 1e-2, **ESSAY_TREE}, 48),     # the essay's spread criterion
])
def test_the_cell_map_lookup_changes_no_bit(scene, solver, side):
    """lookup: cell-map finds the same leaves as Samet's search and the point search (O(1) from a
    map of the leaf over each finest cell), so every field and the tree are bit for bit the same."""
    runs = {}
    for lookup in ("tree", "cell-map"):
        state = build_solver(validate({"name": "x", "algorithm": "quadtree", "scene": scene, "n": side * side, "dt": 0.05,
                                       "solver": {"dtype": "float64", **solver, "lookup": lookup}}), threads=1)
        for _ in range(12):
            state.step(0.05)
        runs[lookup] = state.export()
    assert runs["tree"]["leaves"].shape[0] < side * side  # it adapted
    assert all(np.array_equal(runs["tree"][k], runs["cell-map"][k]) for k in ("density", "u", "v", "leaves"))


@pytest.mark.parametrize("n", [1024, 9216, 16384])
def test_the_cell_map_lookup_changes_no_bit_on_the_essays_run(n):
    """docs/config.md's lookup row, at its settings: configs/essay-quadtree.yaml (the random scene,
    float32, the essay's thresholds, 10 frames) at the essay's N, 96^2 among them (midpoint
    splits), with the cell map instead of Samet's search: every field and leaf the same bits."""
    import yaml

    from .conftest import ROOT

    essay = yaml.safe_load((ROOT / "configs" / "essay-quadtree.yaml").read_text())
    runs = {}
    for lookup in ("tree", "cell-map"):
        cfg = validate({**essay, "n": n, "solver": {**essay["solver"], "lookup": lookup}})
        state = build_solver(cfg, threads=1)
        for _ in range(cfg.frames):
            state.step(cfg.dt)
        runs[lookup] = state.export()
    assert runs["tree"]["leaves"].shape[0] < n or n == 1024  # it adapted (at 32^2 the essay's thresholds keep all)
    assert all(np.array_equal(runs["tree"][k], runs["cell-map"][k]) for k in ("density", "u", "v", "leaves"))


@pytest.mark.parametrize("scene,solver,fast_kind", [
    ("random", {}, qt.UNIT_FINEST),
    ("plume", {"criterion": "activity", "balance": True}, qt.UNIT_FINEST),
    ("random", {"adapt": False, "max_level": 5}, qt.UNIT_COARSE),  # 2 x 2 leaves: coarse unit stencils
])
def test_the_uniform_stencil_fast_path_is_the_weighted_face_sum(scene, solver, fast_kind):
    """gauss_seidel_leaves sums a leaf flagged unit (four faces of weight 1, west = the previous
    leaf) without weights, the west value from a register and, for a finest leaf, with scalar
    coefficients, and a leaf of four faces of other weights unrolled. On adapted trees holding leaves of both kinds and general ones, the sweep
    equals the general weighted CSR sum over every leaf (stencil codes cleared) to rounding (FMA
    contraction fuses the two forms differently), and every flag is right by its definition.
    Divergence and gradient, which read a finest unit leaf's four faces directly, equal the face
    sums exactly."""
    config = {"name": "x", "algorithm": "quadtree", "scene": scene, "n": 64 * 64, "dt": 0.1, "seed": 3,
              "solver": {"dtype": "float64", **solver}}
    tree = build_solver(validate(config), threads=1)
    for _ in range(6):
        tree.step(0.1)
    count = tree.count
    kinds = np.bincount(tree.stencil[:count], minlength=4)
    assert kinds[0] + kinds[qt.FOUR_FACES] > 0 and kinds[fast_kind] > 0, kinds
    for position in range(count):
        faces = slice(tree.offsets[position], tree.offsets[position + 1])
        uniform = (faces.stop - faces.start == 4 and np.all(tree.weight[faces] == 1.0)
                   and tree.ids[faces.stop - 1] == position - 1)
        if uniform:
            want = qt.UNIT_FINEST if tree.areas[position] == 1 else qt.UNIT_COARSE
        else:
            want = qt.FOUR_FACES if faces.stop - faces.start == 4 else 0
        assert tree.stencil[position] == want
    for coefficients in (tree._solve_coefficients(1e-2, 0.1), tree._pressure_coefficients()):
        a, c, a1, c1 = coefficients
        finest = tree.stencil[:count] == qt.UNIT_FINEST
        assert np.all(a[finest] == a1) and np.all(c[finest] == c1)  # the scalars are the per-leaf values
        rhs = tree.d.copy()
        fast, general = tree.u.copy(), tree.u.copy()
        general_faces = tuple(qt.Faces(*tree._faces)._replace(stencil=np.zeros_like(tree.stencil)))
        qt.gauss_seidel_leaves(np.int64(0), fast, rhs, a, c, a1, c1, 10, count, tree.side, tree._faces, tree._geometry)
        qt.gauss_seidel_leaves(np.int64(0), general, rhs, a, c, a1, c1, 10, count, tree.side, general_faces,
                               tree._geometry)
        scale = np.abs(general[:count]).max()
        assert np.abs(fast[:count] - general[:count]).max() <= 1e-12 * scale
    # divergence and gradient read a finest unit leaf's four faces directly: exactly the face sums
    results = []
    for stencil in (tree.stencil, np.zeros_like(tree.stencil)):
        u, v, div, p = tree.u.copy(), tree.v.copy(), np.zeros_like(tree.u), np.zeros_like(tree.u)
        faces = tuple(qt.Faces(*tree._faces)._replace(stencil=stencil))
        qt.divergence_leaves(u, v, div, p, tree._half_h, count, tree.side, faces, tree._geometry)
        qt.subtract_gradient_leaves(u, v, tree.d.copy(), tree._half_n, tree.bx, tree.by, count, tree.side, faces,
                                    tree._geometry)
        results.append((div, u, v))
    for fast, general in zip(*results):
        assert np.array_equal(fast[:tree._live], general[:tree._live])


@pytest.mark.parametrize("scene,solver", [("random", ESSAY_TREE), ("plume", {"criterion": "activity", "balance": True})])
def test_the_adaptations_relisted_leaves_are_the_trees_leaves_in_row_major_order(scene, solver):
    """apply_adaptation lists the new leaves from the old ones and the marks (no walk of the tree):
    after every adapting frame, the list equals collect_leaves' walk of the changed tree."""
    config = {"name": "x", "algorithm": "quadtree", "scene": scene, "n": 48 * 48, "dt": 0.1, "seed": 1,
              "solver": {"dtype": "float64", **solver}}
    tree = build_solver(validate(config), threads=1)
    changed = 0
    for _ in range(8):
        before = tree.count
        tree.step(0.1)
        walked = np.zeros_like(tree.leaves)
        count = qt.collect_leaves(tree.nodes, walked)
        assert count == tree.count
        assert np.array_equal(walked[:count], tree.leaves[:count])
        changed += tree.count != before
    assert changed >= 3  # the tree did change on most frames


def test_solve_coefficients_follow_dt_and_the_tree():
    """The per-leaf (a, c) are kept in buffers while the tree and dt stay: a new dt recomputes
    them, an adapted tree too, and they are always the formula's values for the current leaves."""
    config = {"name": "x", "algorithm": "quadtree", "scene": "random", "n": 48 * 48, "dt": 0.1, "seed": 2,
              "solver": {"dtype": "float64", **ESSAY_TREE}}
    tree = build_solver(validate(config), threads=1)

    def expected(dt):
        a = dt * 1e-2 * 48.0 ** 2 / tree.areas[:tree.count]
        return a, 1.0 / (1.0 + a * tree.weight_sums[:tree.count])

    for _ in range(3):
        for dt in (0.1, 0.25, 0.1):
            a, c, a1, c1 = tree._solve_coefficients(1e-2, dt)
            want_a, want_c = expected(dt)
            assert a.shape == (tree.count,) and np.array_equal(a, want_a)
            np.testing.assert_allclose(c, want_c, rtol=1e-15)  # an FMA may round 1 + a w once
            assert a1 == dt * 1e-2 * 48.0 ** 2
        a, c, _, c1 = tree._pressure_coefficients()
        assert np.all(a == 1.0) and np.array_equal(c, 1.0 / tree.weight_sums[:tree.count])
        count = tree.count
        tree.step(0.1)
        assert tree.count != count  # the random scene merges: the next round sees a new tree


def test_the_arrays_grow_with_the_tree_and_growing_changes_no_bit():
    """start: active: the activity tree starts refined only where the scene is active (its
    source), graded, in arrays sized for that tree, and they grow as it does: the run equals,
    bit for bit, one whose arrays were sized for the fully refined tree from the start, and
    holds far less."""
    solver = {"dtype": "float32", "criterion": "activity", "balance": True, "lookup": "cell-map", **ESSAY_SOLVES}
    base = {"name": "x", "algorithm": "quadtree", "scene": "plume", "n": 128 * 128, "dt": 0.05}
    config = validate({**base, "solver": {**solver, "start": "active"}})
    small, full = build_solver(config, threads=1), build_solver(config, threads=1)
    full._size_leaves(128 * 128)
    full._size_nodes(full._full_blocks)
    start = small.leaf_capacity, small.capacity
    source = small.sd[:small.count] != 0
    assert source.any() and np.all(small.areas[:small.count][source] == 1)  # the source starts at the finest level
    assert small.count < 0.1 * 128 * 128 and start[0] < 0.1 * 128 * 128
    assert _leaf_partition_ok(small) and _graded(small)
    default = build_solver(validate({**base, "solver": solver}), threads=1)
    assert default.count == 128 * 128 and default.leaf_capacity == 128 * 128  # the default: the essay's full tree
    peak = small.count
    for _ in range(25):
        small.step(0.05)
        full.step(0.05)
        assert small.count <= small.leaf_capacity and small.meta[qt.META_BLOCKS] * 4 + 1 <= small.capacity
        peak = max(peak, small.count)
    assert (small.leaf_capacity, small.capacity) != start  # it grew (to 39% of the cells, measured)
    a, b = small.export(), full.export()
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert small.leaf_capacity < 2 * peak and small.nbytes() < 0.6 * full.nbytes()  # 54% measured
