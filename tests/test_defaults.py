"""Defaults are the best measured settings; the essay's own settings are pinned in its configs.

The essay's reproduction must not move when a default does: its configs resolve to the essay's
parameters, and their grids give the fields the code gave before the defaults changed
(tests/data/essay_fields_n256.npz, written by the commit before that change)."""
from pathlib import Path

import numpy as np
import pytest
import yaml

from fluidsim.config import load_config, validate
from fluidsim.runner.frames import build_solver
from fluidsim.runner.plan import expand
from fluidsim.strict import ConfigError
from fluidsim.algorithms.quadtree.params import ESSAY_SOLVES

ROOT = Path(__file__).resolve().parents[1]

ESSAY = {
    "eulerian": {"iterations": 10, "diffusion": 1e-4, "viscosity": 1e-4, "dtype": "float32",
                 "ordering": "lexicographic", "linear_solver": "gauss-seidel", "warm_start": False,
                 "advection": "linear", "schedule": "plain"},
    "quadtree": {"iterations": 10, "diffusion": 1e-4, "viscosity": 1e-4, "dtype": "float32", "adapt": True,
                 "coarsen_threshold": 0.4, "refine_threshold": 40.0, "criterion": "spread", "lookup": "tree",
                 "balance": False, "start": "full", "adapt_every": 1, "max_level": None,
                 "linear_solver": "gauss-seidel", "warm_start": False, "advection": "linear", "block": 1,
                 "velocity_tolerance": 1e-3},
    "sph-brute": {"formulation": "mueller", "shifting": 0.0, "substeps": 1, "dtype": "float64"},
    "sph-grid": {"formulation": "mueller", "shifting": 0.0, "substeps": 1, "dtype": "float64"},
}
"""The essay's settings (Ash's Stam solver, the essay's quadtree, Schuermann's SPH, one update a frame)."""


def _essay_points():
    for name in ("essay", "jit", "scaling"):
        for point in expand(yaml.safe_load((ROOT / "configs" / f"{name}.yaml").read_text())):
            if point.scene == "random":
                yield name, point
    for algorithm in ESSAY:
        yield f"essay-{algorithm}", load_config(ROOT / "configs" / f"essay-{algorithm}.yaml")


def test_every_essay_config_pins_the_essays_settings():
    seen = set()
    for source, point in _essay_points():
        for key, value in ESSAY[point.algorithm].items():
            assert point.solver[key] == value, (source, point.name, key)
        if source != "scaling":  # the essay's timings: one thread (the default is every core)
            assert point.threads == 1, (source, point.name)
        # compiled as each kernel is first called, as Java's JIT warms up inside the frames (the
        # default compiles a cold trial's kernels ahead, in parallel)
        assert point.compile == "serial", (source, point.name)
        seen.add(point.algorithm)
    assert seen == set(ESSAY)


def _essay_state(algorithm: str, n: int, frames: int = 5) -> dict:
    """The exported state after ``frames`` frames of configs/essay-<algorithm>.yaml at size n."""
    data = yaml.safe_load((ROOT / "configs" / f"essay-{algorithm}.yaml").read_text())
    data.update(n=n, frames=frames)
    cfg = validate(data)
    solver = build_solver(cfg, threads=1)
    for _ in range(frames):
        solver.step(cfg.dt)
    return solver.export()


@pytest.mark.parametrize("algorithm", ["eulerian", "quadtree"])
def test_the_essay_configs_give_the_fields_they_gave_before_the_defaults_changed(algorithm):
    state = _essay_state(algorithm, 256)
    with np.load(ROOT / "tests" / "data" / "essay_fields_n256.npz") as before:
        for key in ("density", "u", "v"):
            old = before[f"{algorithm}_{key}"]
            # float32; FMA contraction may round differently on another CPU, a setting changes it by far more
            assert np.linalg.norm(state[key] - old) <= 1e-5 * np.linalg.norm(old), key


def test_mueller_sph_moves_its_particles_as_it_did_before_the_formulations():
    """The essay's SPH (both searches, its random scene) and a dam break at default settings give
    the particles they gave before solver.formulation existed (tests/data/mueller_particles.npz,
    written by the commit before it); the dam break with Mueller's formulation named (its default
    is WCSPH since issue 28)."""
    with np.load(ROOT / "tests" / "data" / "mueller_particles.npz") as before:
        for algorithm in ("sph-brute", "sph-grid"):
            for key, value in _essay_state(algorithm, 1024).items():
                np.testing.assert_allclose(value, before[f"{algorithm}_{key}"], rtol=1e-12, atol=1e-14)
        cfg = validate({"name": "d", "algorithm": "sph-grid", "scene": "dam_break", "n": 800, "dt": 0.004,
                        "solver": {"substeps": "auto", "formulation": "mueller"}})
        solver = build_solver(cfg, threads=1)
        for _ in range(10):
            solver.step(cfg.dt)
        for key, value in solver.export().items():
            np.testing.assert_allclose(value, before[f"dam_break_{key}"], rtol=1e-12, atol=1e-14)


def test_the_defaults_are_the_measured_ones():
    grid = validate({"name": "d", "algorithm": "eulerian", "n": 1024}).solver
    assert (grid["linear_solver"], grid["ordering"], grid["warm_start"], grid["cycles"]) == ("multigrid", "red-black", True, 1)
    assert grid["advection"] == "maccormack"
    tree = validate({"name": "d", "algorithm": "quadtree", "n": 1024}).solver
    assert (tree["criterion"], tree["lookup"], tree["balance"]) == ("activity", "cell-map", True)
    # velocity_tolerance: auto resolves by the leaf: 0.1 in blocks (32^2: blocks of 8), 1e-3 in cells
    assert (tree["block"], tree["density_tolerance"], tree["velocity_tolerance"]) == (8, 1e-2, 0.1)
    cells = validate({"name": "d", "algorithm": "quadtree", "n": 96 * 96}).solver
    assert (cells["block"], cells["velocity_tolerance"]) == (1, 1e-3)
    pinned = validate({"name": "d", "algorithm": "quadtree", "n": 1024, "solver": {"velocity_tolerance": 0.02}}).solver
    assert pinned["velocity_tolerance"] == 0.02
    # block: auto resolves by the side: blocks of 16 where side / 16 is a power of two of at least
    # 4, else the largest of 8, 4, 2 that is, else cell leaves (and with Samet's search)
    for side, block in ((32, 8), (64, 16), (96, 1), (128, 16), (1024, 16), (16, 4), (8, 2), (4, 1), (48, 1)):
        assert validate({"name": "d", "algorithm": "quadtree", "n": side * side}).solver["block"] == block, side
    assert validate({"name": "d", "algorithm": "quadtree", "n": 128 * 128, "solver": {"lookup": "tree"}}).solver[
        "block"] == 1
    assert validate({"name": "d", "algorithm": "quadtree", "n": 128 * 128, "solver": {"balance": False}}).solver[
        "block"] == 1
    # SPH: WCSPH in a closed box with a free surface (issue 28) and in a periodic box; the essay's
    # random scene, two fluids and obstacles keep Mueller's; a knob of the scene's default is
    # accepted as if the config had named it, one of the other formulation is refused
    for scene, formulation in (("dam_break", "wcsph"), ("drop", "wcsph"), ("collide", "mueller"),
                               ("obstacle", "mueller"), ("random", "mueller")):
        assert validate({"name": "d", "algorithm": "sph-grid", "scene": scene, "n": 800}).solver["formulation"] \
            == formulation, scene
    periodic = validate({"name": "d", "algorithm": "sph-grid", "scene": "taylor_green", "n": 1024}).solver
    assert (periodic["formulation"], periodic["shifting"], periodic["artificial_viscosity"]) == ("wcsph", "auto", "auto")
    knob = validate({"name": "d", "algorithm": "sph-grid", "scene": "dam_break", "n": 800,
                     "solver": {"artificial_viscosity": 0.05, "wall_particles": "dynamic"}}).solver
    assert (knob["formulation"], knob["artificial_viscosity"], knob["wall_particles"]) == ("wcsph", 0.05, "dynamic")
    kept = validate({"name": "d", "algorithm": "sph-grid", "scene": "dam_break", "n": 800,
                     "solver": {"formulation": "mueller", "wall_damping": 0.3}}).solver
    assert (kept["formulation"], kept["wall_damping"]) == ("mueller", 0.3)
    with pytest.raises(ConfigError, match="^solver: wall_damping is a knob of formulation mueller .*; set "
                                          "formulation: mueller to keep it, or drop it$"):
        validate({"name": "d", "algorithm": "sph-grid", "scene": "dam_break", "n": 800, "solver": {"wall_damping": 0.3}})
    with pytest.raises(ConfigError, match="^solver: artificial_viscosity is a knob of formulation wcsph"):
        validate({"name": "d", "algorithm": "sph-grid", "scene": "random", "n": 800, "solver": {"artificial_viscosity": 0.05}})
    resolved = validate({"name": "d", "algorithm": "sph-grid", "scene": "dam_break", "n": 800})
    assert validate(resolved.model_dump()).solver == resolved.solver  # a resolved config validates to itself
    # obstacles are modelled with lexicographic Gauss-Seidel: the defaults fall back, a setting is refused
    channel = validate({"name": "d", "algorithm": "eulerian", "scene": "obstacle", "n": 1024}).solver
    assert (channel["linear_solver"], channel["ordering"], channel["advection"]) == ("gauss-seidel", "lexicographic", "linear")


def _plume(sets: list[str], frames: int = 40, n: int = 9216):
    solver = build_solver(load_config(ROOT / "configs" / "plume.yaml", [f"n={n}", "flush_subnormals=false", *sets]),
                          threads=1)
    for _ in range(frames):
        solver.step(0.05)
    return solver


def test_the_plume_in_blocks_at_their_defaults_keeps_the_fluid():
    """Where the side takes blocks (128^2: blocks of 16, velocity_tolerance auto: 0.1) the same
    suggestion runs block leaves: 0.45% off the uniform run at its defaults after 40 frames
    (1.21% at the config's own 256^2 and 100 frames, docs/measurements/quadtree.md), the mass
    kept, the tree coarser than the grid."""
    uniform, tree = _plume([], n=16384), _plume(["algorithm=quadtree"], n=16384)
    assert type(tree).__name__ == "BlockTreeSolver" and tree.params.velocity_tolerance == 0.1
    assert tree.parcels() < 128 * 128
    reference = uniform.export()["density"]
    error = np.linalg.norm(tree.export()["density"] - reference) / np.linalg.norm(reference)
    assert 0.0045 / 1.2 <= error <= 0.0045 * 1.2
    assert tree.diagnostics()["mass"] / uniform.diagnostics()["mass"] == pytest.approx(1.0, abs=0.02)


def test_the_plume_on_the_quadtree_with_its_defaults_keeps_the_fluid():
    """The plume config's own suggestion, --set algorithm=quadtree, with nothing else set, against
    the uniform run at its own defaults (converged solves, MacCormack). With the essay's spread
    thresholds as defaults the tree lost most of the fluid (105% density error, 39% of the mass
    at 256^2); with the essay's solves (10 sweeps from zero, Stam's back-trace) it ended 57% off
    the converged run, with Stam's back-trace alone 37%; the measured defaults (multigrid on the
    tree, MacCormack) end 0.75% off (96^2, 40 frames), within the issue's 5%."""
    uniform = _plume([])
    reference = uniform.export()["density"]
    errors, mass = {}, {}
    for name, sets in (("defaults", []), ("essay", ["solver.criterion=spread", "solver.lookup=tree",
                                                    "solver.balance=false"]),
                       ("essay solves", [f"solver.{key}={str(value).lower()}" for key, value in ESSAY_SOLVES.items()]),
                       ("back-trace", ["solver.advection=linear"])):
        tree = _plume(["algorithm=quadtree", *sets])
        errors[name] = np.linalg.norm(tree.export()["density"] - reference) / np.linalg.norm(reference)
        mass[name] = tree.diagnostics()["mass"] / uniform.diagnostics()["mass"]
    assert errors["defaults"] < 0.05 and mass["defaults"] == pytest.approx(1.0, abs=0.02)  # measured 0.75%, 1.003
    assert errors["essay"] > 0.5  # the essay's thresholds: the failure the defaults no longer give
    assert errors["essay solves"] > 0.3  # the essay's solves: measured 57%
    # docs/config.md's figures, each within 1.2x (tests/test_figures.py's rule)
    for name, figure in (("defaults", 0.0075), ("essay solves", 0.57), ("back-trace", 0.37)):
        assert figure / 1.2 <= errors[name] <= figure * 1.2, (name, errors[name])
