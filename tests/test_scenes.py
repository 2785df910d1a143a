"""Scenes declare what they need; solvers run only that, and what they skip changes no bit."""
import numpy as np
import pytest

from fluidsim.registry import PARAMS
from fluidsim.cli import app
from fluidsim.strict import ConfigError
from fluidsim.runner.frames import build_solver
from fluidsim.registry import FAMILY, SCENES, Requirements
from fluidsim.runner.frames import solver_class
from fluidsim.registry import stage_names

from .helpers import runner, scene_config

GRIDS = ("eulerian", "quadtree")


def run_frames(solver, dt, frames):
    for _ in range(frames):
        solver.step(dt)
    return solver


STAM = ["diffuse_velocity", "project", "advect_velocity", "reproject"]
DENSITY = ["diffuse_density", "advect_density"]
SPH = ["neighbours", "density", "forces", "integrate"]
WALLED = ["neighbours", "density", "walls", "forces", "integrate"]
"""wcsph, the default in a closed box with a free surface (dam_break, drop): its wall particles' pressure"""
TREE = ["adapt", "neighbours"]
EXPECTED_STAGES = {
    # Stam's frame in the essay's order; density where the scene carries one; a quadtree adapts
    # and finds its leaves' faces first; sources before everything; SPH's four steps
    ("random", "eulerian"): STAM + DENSITY,
    ("random", "quadtree"): TREE + STAM + DENSITY,
    ("random", "sph-brute"): SPH,
    ("random", "sph-grid"): SPH,
    ("plume", "eulerian"): ["add_sources"] + STAM + DENSITY,
    ("plume", "quadtree"): ["add_sources"] + TREE + STAM + DENSITY,
    ("cavity", "eulerian"): STAM,  # no density: the lid drives the velocity alone
    ("cavity", "quadtree"): TREE + STAM,
    ("taylor_green", "eulerian"): STAM,
    ("taylor_green", "quadtree"): TREE + STAM,
    ("taylor_green", "sph-brute"): SPH + ["shift"],  # wcsph in a periodic box: shifting, no walls
    ("taylor_green", "sph-grid"): SPH + ["shift"],
    ("taylor_vortex", "eulerian"): STAM,  # walls, no density
    ("taylor_vortex", "quadtree"): TREE + STAM,
    ("taylor_vortex", "sph-brute"): SPH + ["shift"],  # a periodic box, as Taylor-Green's
    ("taylor_vortex", "sph-grid"): SPH + ["shift"],
    ("collide", "eulerian"): STAM + DENSITY + ["diffuse_dye", "advect_dye"],  # two fluids
    ("collide", "quadtree"): TREE + STAM + DENSITY + ["diffuse_dye", "advect_dye"],
    ("collide", "sph-brute"): SPH,  # two fluids: mueller (not measured on wcsph)
    ("collide", "sph-grid"): SPH,
    ("obstacle", "eulerian"): ["add_sources"] + STAM + DENSITY,
    ("obstacle", "sph-brute"): SPH + ["obstacles"],  # mueller: its circles reflect with wall_damping
    ("obstacle", "sph-grid"): SPH + ["obstacles"],
    ("drop", "sph-brute"): WALLED,  # wcsph in a closed box with a free surface (issue 28)
    ("drop", "sph-grid"): WALLED,
    ("dam_break", "sph-brute"): WALLED,
    ("dam_break", "sph-grid"): WALLED,
}
"""Each scene's frame per algorithm at the tests' settings (helpers.scene_config), written out."""
CASES = [(scene, algorithm) for scene in SCENES for algorithm in SCENES[scene].algorithms()]


def test_every_scene_and_algorithm_has_its_stages_written_out():
    assert sorted(EXPECTED_STAGES) == sorted(CASES)


@pytest.mark.parametrize("scene,algorithm", CASES, ids=[f"{s}-{a}" for s, a in CASES])
def test_every_scene_runs_on_every_algorithm_that_accepts_it(scene, algorithm):
    lattice = scene in ("taylor_green", "taylor_vortex") and FAMILY[algorithm] == "particles"  # a square lattice
    cfg = scene_config(algorithm, scene, **({"n": 196} if lattice else {}))
    solver = run_frames(build_solver(cfg, threads=1), cfg.dt, 3)
    assert solver.is_finite()
    assert [name for name, _ in solver.stages()] == EXPECTED_STAGES[scene, algorithm]


@pytest.mark.parametrize("algorithm, scene, solver, expected", [
    ("eulerian", "random", {"viscosity": 0.0}, ["project", "advect_velocity", "reproject"] + DENSITY),
    ("eulerian", "random", {"diffusion": 0.0}, STAM + ["advect_density"]),
    ("quadtree", "random", {"adapt": False}, ["neighbours"] + STAM + DENSITY),
    ("sph-grid", "dam_break", {"formulation": "wcsph"}, ["neighbours", "density", "walls", "forces", "integrate"]),
    ("sph-grid", "taylor_green", {"formulation": "mueller"}, SPH),  # shifting: auto is wcsph's in a periodic box
])
def test_a_stage_a_setting_needs_no_longer_is_left_out_or_one_it_needs_comes_in(algorithm, scene, solver, expected):
    size = {"n": 196} if scene == "taylor_green" else {}  # a square lattice on particles
    cfg = scene_config(algorithm, scene, **size, solver={**scene_config(algorithm, scene, **size).solver, **solver})
    assert stage_names(algorithm, cfg.solver_params(), SCENES[scene].requires(algorithm, cfg.scene_params_model())) \
        == expected


@pytest.mark.parametrize("algorithm", GRIDS)
def test_a_scene_without_density_runs_no_density_stage_and_the_same_velocity(algorithm):
    cfg = scene_config(algorithm, "cavity", solver={"dtype": "float64", "viscosity": 0.01})
    lean = build_solver(cfg, threads=1)
    names = [name for name, _ in lean.stages()]
    assert "diffuse_density" not in names and "advect_density" not in names
    fields = SCENES["cavity"].initial(algorithm, cfg.scene_params_model(), cfg.n, cfg.seed)
    full = solver_class(algorithm)({**fields, "density": np.zeros_like(fields["u"])}, cfg.solver_params(),
                                   requires=Requirements(density=True, lid=True))
    assert [name for name, _ in full.stages()][-2:] == ["diffuse_density", "advect_density"]
    run_frames(lean, 0.1, 5)
    run_frames(full, 0.1, 5)
    for key in ("u", "v"):
        assert np.array_equal(lean.export()[key], full.export()[key])
    assert np.abs(lean.export()["u"]).max() > 0.1  # the lid drove a flow


@pytest.mark.parametrize("algorithm", GRIDS)
@pytest.mark.parametrize("scene", ["random", "plume"])
def test_zero_viscosity_and_diffusion_skip_their_solves_and_change_no_bit(algorithm, scene):
    cfg = scene_config(algorithm, scene, solver={"dtype": "float32", "viscosity": 0.0, "diffusion": 0.0})
    lean = build_solver(cfg, threads=1)
    names = [name for name, _ in lean.stages()]
    assert "diffuse_velocity" not in names and "diffuse_density" not in names
    full = build_solver(cfg, threads=1)  # the same, forced to run both solves with zero coefficients
    full.names = stage_names(algorithm, PARAMS[algorithm](viscosity=1.0, diffusion=1.0,
                                                          **({"adapt": cfg.solver["adapt"]} if algorithm == "quadtree" else {})),
                             full.requires)
    assert "diffuse_velocity" in full.names and "diffuse_density" in full.names
    run_frames(lean, cfg.dt, 4)
    run_frames(full, cfg.dt, 4)
    for key, value in lean.export().items():
        assert np.array_equal(value, full.export()[key]), key


@pytest.mark.parametrize("algorithm", GRIDS)
def test_the_lid_slides_at_unit_speed_over_no_slip_walls(algorithm):
    cfg = scene_config(algorithm, "cavity", n=64, solver={"dtype": "float64", "viscosity": 0.01, "iterations": 30})
    solver = run_frames(build_solver(cfg, threads=1), 0.05, 40)
    u, v = solver.export()["u"], solver.export()["v"]
    if algorithm == "eulerian":  # wall values: the mean of the ghost and its fluid neighbour
        U, V = solver.u, solver.v
        assert np.allclose(0.5 * (U[-1, 1:-1] + U[-2, 1:-1]), 1.0) and np.allclose(0.5 * (U[0, 1:-1] + U[1, 1:-1]), 0.0)
        assert np.allclose(0.5 * (U[1:-1, 0] + U[1:-1, 1]), 0.0) and np.allclose(0.5 * (V[1:-1, 0] + V[1:-1, 1]), 0.0)
        assert np.allclose(0.5 * (V[-1, 1:-1] + V[-2, 1:-1]), 0.0)
    centre = 0.5 * (u[:, 3] + u[:, 4])
    assert centre[-1] > 0.3 and centre[len(centre) // 3] < 0  # one primary vortex: forward on top, back below
    assert np.abs(v).max() > 0.05


def test_the_quadtree_fully_refined_matches_the_uniform_cavity():
    from fluidsim.algorithms.quadtree.params import ESSAY_SOLVES, UNIFORM_AS_QUADTREE

    uniform = run_frames(build_solver(scene_config("eulerian", "cavity", n=256, solver={"dtype": "float64", "viscosity": 0.01,
                                                                               **UNIFORM_AS_QUADTREE}), threads=1), 0.1, 5)
    tree = run_frames(build_solver(scene_config("quadtree", "cavity", n=256, solver={"dtype": "float64", "viscosity": 0.01, "adapt": False,
                                                                                         **ESSAY_SOLVES}), threads=1), 0.1, 5)
    for key in ("u", "v"):  # the same stencils; FMA contraction differs with loop shape, so not bit for bit
        assert np.allclose(tree.export()[key], uniform.export()[key], rtol=0, atol=1e-12)


def test_scenes_lists_every_scene_its_parameters_requirements_and_stages():
    result = runner.invoke(app, ["scenes"])
    assert result.exit_code == 0, result.output
    for scene in SCENES.values():
        assert f"{scene.name}: {scene.description}" in result.output
        for variant in scene.variants.values():
            for key in variant.params.model_fields:
                assert f"      {key} = " in result.output
    assert "eulerian frame: project -> advect_velocity -> reproject" not in result.output  # random diffuses
    cavity = runner.invoke(app, ["scenes", "cavity"]).output
    assert "requires: lid" in cavity and "eulerian frame: diffuse_velocity -> project -> advect_velocity -> reproject\n" in cavity
    assert runner.invoke(app, ["scenes", "nope"]).exit_code == 2


@pytest.mark.parametrize("algorithm", GRIDS)
def test_sources_add_exactly_the_mass_they_declare(algorithm):
    cfg = scene_config(algorithm, "plume", solver={"dtype": "float64", "criterion": "activity"} if algorithm == "quadtree"
                 else {"dtype": "float64"})
    solver = build_solver(cfg, threads=1)
    params = cfg.scene_params_model()
    declared = params.density_rate * (SCENES["plume"].initial(algorithm, params, cfg.n, 0)["density_source"] > 0).sum() / cfg.n
    for _ in range(3):
        before = solver.diagnostics()["mass"]
        solver.add_sources(0.05)
        assert solver.diagnostics()["mass"] - before == pytest.approx(0.05 * declared, rel=1e-12)
        solver.step(0.05)


@pytest.mark.parametrize("algorithm,advection", [("eulerian", "linear"), ("eulerian", "maccormack"), ("quadtree", None)])
def test_the_second_fluid_is_carried_like_the_first(algorithm, advection):
    """Stam's operators are linear and positive, so 0 <= dye <= density holds by itself;
    MacCormack's limiter is not, and the dye is held within the density after it."""
    cfg = scene_config(algorithm, "collide", n=1024, solver={"dtype": "float64", **({"advection": advection} if advection else {})})
    solver = run_frames(build_solver(cfg, threads=1), 0.02, 20)
    state = solver.export()
    density, dye = state["density"], state["dye"]
    assert np.all(dye >= -1e-12) and np.all(dye <= density + 1e-12)  # the same linear, positive operators
    left, right = dye[:, : dye.shape[1] // 2].sum(), dye[:, dye.shape[1] // 2:].sum()
    assert right > 5 * left and left > 0  # the second body came from the right and has begun to mix


@pytest.mark.parametrize("algorithm", ["sph-brute", "sph-grid"])
def test_no_particle_enters_the_obstacle_and_fluid_ids_follow_their_particles(algorithm):
    cfg = scene_config(algorithm, "obstacle", n=400, dt=0.002, solver={"substeps": "auto"})
    solver = build_solver(cfg, threads=1)
    cx, cy, r = SCENES["obstacle"].requires(algorithm, cfg.scene_params_model()).obstacles[0]
    assert [name for name, _ in solver.stages()][-1] == "obstacles"
    hit = False
    for _ in range(150):  # 0.3 s at 1 m/s: the block's front passes the cylinder
        solver.step(cfg.dt)
        s = solver.export()
        distance = np.hypot(s["x"] - cx, s["y"] - cy)
        assert distance.min() >= r * (1 - 1e-9)
        hit |= bool((distance < r + 0.02).any())
    assert hit  # the fluid did reach the cylinder
    collide = build_solver(scene_config(algorithm, "collide", n=400), threads=1)
    start = collide.export()["fluid"].copy()
    run_frames(collide, 1e-4, 5)
    assert np.array_equal(collide.export()["fluid"], start) and set(start) == {0, 1}


def test_grid_obstacles_stay_empty_and_stop_the_normal_flow():
    cfg = scene_config("eulerian", "obstacle", n=4096, dt=0.02, solver={"dtype": "float64", "iterations": 20})
    solver = build_solver(cfg, threads=1)
    assert "obstacles" not in [name for name, _ in build_solver(scene_config("eulerian", "plume"), threads=1).stages()]
    run_frames(solver, cfg.dt, 60)
    state, fluid, u, v = solver.export(), solver.fluid, solver.u, solver.v
    assert state["solid"].sum() > 50 and np.all(state["density"][state["solid"]] == 0)
    assert solver.diagnostics()["mass"] == pytest.approx(state["density"].sum() / cfg.n)
    faces = 0
    for j, i in solver.solids:  # a solid cell with one fluid neighbour along x: zero normal velocity there
        for di in (-1, 1):
            if fluid[j, i + di] and not fluid[j, i - di]:
                assert 0.5 * (u[j, i] + u[j, i + di]) == pytest.approx(0.0, abs=1e-12)
                faces += 1
        for dj in (-1, 1):
            if fluid[j + dj, i] and not fluid[j - dj, i]:
                assert 0.5 * (v[j, i] + v[j + dj, i]) == pytest.approx(0.0, abs=1e-12)
    assert faces > 10
    near = np.zeros_like(fluid)
    for j, i in solver.solids:
        near[j - 2:j + 3, i - 2:i + 3] = True
    assert state["density"][near[1:-1, 1:-1] & ~state["solid"]].max() > 0.1  # the dye did reach the cylinder
    with pytest.raises(ConfigError, match="solver.ordering: obstacles are modelled with lexicographic"):
        scene_config("eulerian", "obstacle", solver={"ordering": "red-black"})


@pytest.mark.parametrize("algorithm", GRIDS)
def test_sinks_remove_exactly_their_share_and_buoyancy_lifts_dense_fluid(algorithm):
    solver_params = {"dtype": "float64"} | ({"adapt": False} if algorithm == "quadtree" else {})
    scene = {"lift": 0.0, "sink_rate": 5.0, "sink_center": [0.5, 0.1], "sink_radius": 0.1}
    cfg = scene_config(algorithm, "plume", n=1024, solver=solver_params, scene_params=scene)
    solver = run_frames(build_solver(cfg, threads=1), 0.05, 5)
    names = [name for name, _ in solver.stages()]
    assert "sinks" in names and "buoyancy" not in names
    inside = SCENES["plume"].initial(algorithm, cfg.scene_params_model(), cfg.n, 0)["density_sink"] > 0
    before = solver.export()["density"]
    solver.sinks(0.05)
    after = solver.export()["density"]
    assert np.allclose(after[inside], 0.75 * before[inside], rtol=1e-14) and np.array_equal(after[~inside], before[~inside])
    assert before[inside].max() > 1

    def height(buoyancy):
        s = run_frames(build_solver(scene_config(algorithm, "plume", n=1024, solver=solver_params,
                                           scene_params={"lift": 0.0, "buoyancy": buoyancy}), threads=1), 0.05, 30)
        d = s.export()["density"]
        return (d.sum(axis=1) * (np.arange(d.shape[0]) + 0.5)).sum() / d.sum() / d.shape[0], s
    still, _ = height(0.0)
    risen, lifted = height(2.0)
    assert "buoyancy" in [name for name, _ in lifted.stages()] and risen > still + 0.05


def test_a_channel_carries_its_inflow_through_to_the_outflow():
    cfg = scene_config("eulerian", "obstacle", n=1024, dt=0.02, solver={"dtype": "float64", "iterations": 200})
    solver = run_frames(build_solver(cfg, threads=1), cfg.dt, 60)
    u = solver.u
    flux = [float(0.5 * (u[1:-1, c] + u[1:-1, c + 1]).mean()) for c in range(0, 33, 4)]  # per column face
    assert flux[0] == pytest.approx(1.0, abs=1e-12)  # the inflow's wall value is its unit speed
    assert all(abs(f - 1.0) < 0.05 for f in flux), flux  # incompressible: what enters leaves
    with pytest.raises(ConfigError, match="cannot run on 'quadtree': it needs inflow, obstacles"):
        scene_config("quadtree", "obstacle")
