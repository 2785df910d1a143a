"""WCSPH (solver.formulation: wcsph): each test states a physical or numerical property that can fail."""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fluidsim.config import validate
from fluidsim.strict import ConfigError
from fluidsim.kernels import wcsph
from fluidsim.runner.frames import build_solver
from fluidsim.algorithms.sph.params import SPHParams
from fluidsim.registry import stage_names
from fluidsim.registry import SCENES, Requirements

G = 9.81


def solver_for(scene="dam_break", n=200, dt=0.004, algorithm="sph-grid", scene_params=None, **solver):
    cfg = validate({"name": "w", "algorithm": algorithm, "scene": scene, "n": n, "dt": dt,
                    "scene_params": scene_params or {},
                    "solver": {"formulation": "wcsph", "substeps": "auto", **solver}})
    return cfg, build_solver(cfg, threads=1)


# -- kernels -----------------------------------------------------------------------------------
def test_the_solvers_wendland_constants_normalise_it_and_its_gradient_is_its_derivative():
    """The constants a WCSPH solver computes, by quadrature: W integrates to one; the gradient
    factor F (grad W = -F r_vec) integrates back to W itself, W(r) = int_r^R F(s) s ds, and has
    the first moment pi * int F r^3 dr = 1 that makes gradients of linear fields exact."""
    _, solver = solver_for(n=200)
    support = solver.h_value
    r = np.linspace(0.0, support, 40001)
    w = np.array([wcsph.wendland(x, support, solver.wendland) for x in r])
    f = np.array([wcsph.wendland_gradient_factor(x, support, solver.wendland_gradient) for x in r])
    assert np.trapezoid(w * 2 * np.pi * r, r) == pytest.approx(1.0, rel=1e-7)
    assert math.pi * np.trapezoid(f * r ** 3, r) == pytest.approx(1.0, rel=1e-7)
    integrand = f * r  # W(r) = int_r^R F s ds, by the cumulative trapezoid from the support inwards
    from_gradient = np.concatenate([np.cumsum(((integrand[1:] + integrand[:-1]) / 2 * np.diff(r))[::-1])[::-1], [0.0]])
    np.testing.assert_allclose(from_gradient, w, rtol=0, atol=1e-7 * w.max())
    assert wcsph.wendland(support, support, solver.wendland) == 0
    assert wcsph.wendland_gradient_factor(support, support, solver.wendland_gradient) == 0


def test_tait_and_its_inverse_agree_and_the_internal_energy_grows_as_p_over_rho_squared():
    rho0, b = 1000.0, 1000.0 * 30.0 ** 2 / 7
    for rho in (950.0, 1000.0, 1003.0, 1080.0):
        assert wcsph.tait_density(wcsph.tait(rho, rho0, b), rho0, b) == pytest.approx(rho, rel=1e-12)
        step = 1e-3
        de = (wcsph.internal_energy(np.array([rho + step]), 1.0, rho0, b)
              - wcsph.internal_energy(np.array([rho - step]), 1.0, rho0, b)) / (2 * step)
        assert de == pytest.approx(wcsph.tait(rho, rho0, b) / rho ** 2, rel=1e-5, abs=1e-9)
    assert wcsph.internal_energy(np.array([rho0]), 1.0, rho0, b) == 0.0
    assert wcsph.tait_density(-2 * b, rho0, b) == 0.5 * rho0  # no density has it: no NaN either


def test_the_box_walls_continue_the_lattice_and_fill_a_support():
    x, y = wcsph.box_walls(1.0, 0.1, 0.27)
    layers = 3
    assert len(x) == 4 * 10 * layers + 4 * layers ** 2
    assert np.all((x < 0) | (x > 1) | (y < 0) | (y > 1))  # all outside the box
    assert np.isclose(np.unique(np.round(y[(x > 0) & (x < 1) & (y < 0)], 12)), [-0.25, -0.15, -0.05]).all()


# -- conservation ------------------------------------------------------------------------------
def test_total_momentum_is_conserved_without_walls_and_gravity():
    cfg, solver = solver_for("taylor_green", n=256, dt=0.005, viscosity=0.01)
    start = solver.diagnostics()
    for _ in range(20):
        solver.step(cfg.dt)
    end = solver.diagnostics()
    scale = solver.mass_value * solver.n * 1.0
    assert abs(end["momentum_x"] - start["momentum_x"]) < 1e-12 * scale
    assert abs(end["momentum_y"] - start["momentum_y"]) < 1e-12 * scale
    assert end["kinetic_energy"] != start["kinetic_energy"]


@pytest.mark.parametrize("walls, figure", [("dummy", 0.011), ("dynamic", 0.022)])
def test_a_hydrostatic_column_stays_at_rest(walls, figure):
    """Issue 15: a column at rest (filling the box's width: 60 x 12 particles) stays at rest for
    1 s: the pressure at depth d within docs/config.md's figure (1.1% with dummy walls, the
    default; 2.2% with dynamic ones; held within 1.2x) of rho0 g d below the first support
    radius, and no particle moves by more than 0.1 h."""
    cfg, solver = solver_for(n=720, dt=0.01, scene_params={"width": 1.0, "height": 0.2}, wall_particles=walls)
    start = solver.export()
    for _ in range(100):
        solver.step(cfg.dt)
    end = solver.export()
    drift = np.hypot(end["x"] - start["x"], end["y"] - start["y"]).max()
    assert drift < 0.1 * solver.h_value, drift / solver.h_value
    fluid = solver.ids < solver.n
    depth = 0.2 - solver.y[fluid]
    deep = depth > solver.h_value
    pressure = solver.p[fluid][deep]
    hydrostatic = solver.params.rest_density * G * depth[deep]
    assert figure / 1.2 <= np.abs(pressure / hydrostatic - 1).max() <= 1.2 * figure
    assert solver.diagnostics()["wall_hits"] == 0


@pytest.mark.parametrize("scene, walls, slack", [("dam_break", "dynamic", 0.0), ("drop", "dynamic", 0.0),
                                                  ("dam_break", "dummy", 1e-4), ("drop", "dummy", 1e-4)])
def test_energy_is_not_created(scene, walls, slack):
    """Kinetic, gravitational and elastic (Tait) energy together never rise above their start
    (gravity's work is the fall in potential energy; the artificial viscosity only takes): with
    dynamic walls, whose elastic energy is counted, to rounding; dummy walls' pressure is
    extrapolated, not derived from an energy, and measured 3e-5 to 7e-5 of the potential
    energy above the start in a dam break's first frames (README), bounded here by 1e-4."""
    cfg, solver = solver_for(scene, n=400, dt=0.004, wall_particles=walls)
    start = solver.diagnostics()["total_energy"]
    scale = abs(solver.diagnostics()["potential_energy"])
    energies = []
    for _ in range(40):
        solver.step(cfg.dt)
        energies.append(solver.diagnostics()["total_energy"])
    assert max(energies) <= start + (slack + 1e-12) * scale, (max(energies) - start) / scale
    assert energies[-1] < start  # and it does dissipate


# -- the two searches --------------------------------------------------------------------------
@pytest.mark.parametrize("scene, n, walls", [("dam_break", 200, "dummy"), ("dam_break", 200, "dynamic"),
                                             ("taylor_green", 256, "dummy")])
def test_brute_force_and_linked_cells_give_the_same_motion(scene, n, walls):
    extra = {"viscosity": 0.01} if scene == "taylor_green" else {"wall_particles": walls}
    cfg, cells = solver_for(scene, n=n, dt=0.004, algorithm="sph-grid", substeps=4, **extra)
    _, brute = solver_for(scene, n=n, dt=0.004, algorithm="sph-brute", substeps=4, **extra)
    for _ in range(10):
        cells.step(cfg.dt)
        brute.step(cfg.dt)
    assert cells.neighbour_sets() == brute.neighbour_sets()
    a, b = cells.export(), brute.export()
    for key in ("x", "y", "vx", "vy", "rho"):
        np.testing.assert_allclose(a[key], b[key], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("algorithm", ["sph-brute", "sph-grid"])
def test_a_wall_particles_row_holds_its_fluid_neighbours_only(algorithm):
    """No kernel reads a pair of two wall particles, so neither search lists one; every other pair
    within the support is listed (checked against all pairs by numpy, after the column moved)."""
    cfg, solver = solver_for("dam_break", n=200, dt=0.004, algorithm=algorithm, substeps=4)
    for _ in range(5):
        solver.step(cfg.dt)
    order = np.argsort(solver.ids)  # original id order: fluid 0..n-1, then the walls
    x, y = solver.x[order], solver.y[order]
    d2 = (x[:, None] - x[None, :]) ** 2 + (y[:, None] - y[None, :]) ** 2
    within = (d2 < solver.h_value ** 2) & ~np.eye(len(x), dtype=bool)
    wall = np.arange(len(x)) >= solver.n
    within &= ~(wall[:, None] & wall[None, :])
    expected = [set(np.flatnonzero(row).tolist()) for row in within]
    assert solver.n_walls > 0 and any(expected[solver.n:])  # some wall rows are not empty
    assert solver.neighbour_sets(walls=True) == expected


# -- walls -------------------------------------------------------------------------------------
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cfl=st.floats(0.05, 0.8), scene=st.sampled_from(["dam_break", "drop"]), n=st.integers(100, 400))
def test_walls_are_never_crossed(cfl, scene, n):
    """The boundary particles alone hold the fluid: the clamp behind them (counted in
    wall_hits) never acts, at any step the time-step bound allows."""
    cfg, solver = solver_for(scene, n=n, dt=0.005, cfl=cfl)
    for _ in range(30):
        solver.step(cfg.dt)
        d = solver.diagnostics()
        assert d["wall_hits"] == 0 and d["outside"] == 0 and solver.is_finite()


# -- configuration -----------------------------------------------------------------------------
def test_the_formulation_decides_the_stages_and_its_knobs():
    wc = SPHParams(formulation="wcsph")
    assert stage_names("sph-grid", wc, Requirements(gravity=True, free_surface=True)) == [
        "neighbours", "density", "walls", "forces", "integrate"]
    assert stage_names("sph-grid", wc, Requirements(periodic=True)) == ["neighbours", "density", "forces", "integrate",
                                                                          "shift"]  # shifting: auto
    assert stage_names("sph-grid", SPHParams(formulation="mueller"), Requirements()) == [
        "neighbours", "density", "forces", "integrate"]
    for key, value, words in (("artificial_viscosity", 0.1, "a knob of formulation wcsph"),
                              ("wall_particles", "dynamic", "a knob of formulation wcsph")):
        with pytest.raises(ConfigError, match=f"{key} is {words}"):
            validate({"name": "w", "algorithm": "sph-grid", "scene": "dam_break", "n": 100,
                      "solver": {"formulation": "mueller", key: value}})
    with pytest.raises(ConfigError, match="wall_damping is a knob of formulation mueller"):
        validate({"name": "w", "algorithm": "sph-grid", "scene": "dam_break", "n": 100,
                  "solver": {"formulation": "wcsph", "wall_damping": 0.3}})
    with pytest.raises(ConfigError, match="solver.shift_passes: this run does not shift particles"):
        validate({"name": "w", "algorithm": "sph-grid", "scene": "dam_break", "n": 100,
                  "solver": {"formulation": "wcsph", "shift_passes": 2}})
    with pytest.raises(ConfigError, match="solver.shift_passes: must be a count >= 1 or auto"):
        validate({"name": "w", "algorithm": "sph-grid", "scene": "taylor_green", "n": 256, "solver": {"shift_passes": 0}})


def test_more_shift_passes_keep_the_vortexs_particles_more_even_and_its_error_lower():
    """Each pass relaxes the lattice from where the last left it (one pass much past 0.15 h^2
    grad C overshoots): at 32 across, t = 0.3, four passes (the default) against one give a lower
    mean density error (measured 0.89% against 1.27%) and a lower velocity error (2.0% against 3.1%)."""
    out = {}
    for passes in (1, 4):
        cfg = validate({"name": "tg", "algorithm": "sph-grid", "scene": "taylor_green", "n": 32 * 32, "dt": 0.01,
                        "solver": {"formulation": "wcsph", "viscosity": 0.01, "substeps": "auto",
                                   "shift_passes": passes}})
        solver = build_solver(cfg, threads=1)
        for _ in range(30):
            solver.step(cfg.dt)
        error = SCENES["taylor_green"].metrics("sph-grid")(solver.export(), 0.3, cfg.scene_params_model(),
                                                            cfg.solver_params())["tg_l2_velocity"]
        out[passes] = (solver.diagnostics()["mean_density_error"], error)
    assert out[4][0] < 0.85 * out[1][0] and out[4][1] < 0.8 * out[1][1], out


def test_the_time_step_bound_has_the_published_form():
    """The explicit bound of Morris, Fox & Zhu (1997): an acoustic CFL bound on the local sound
    speed, a force bound and a viscous one, dt <= min(C h / (c + |v|max), 0.25 sqrt(h / |a|max),
    0.125 h^2 / nu), each tested where it is the smallest, with the sound speed from its
    definition rather than the solver's attributes: c0 = 10 sqrt(2 g H) (PySPH's dam break; H the
    top particle's height, as the scene states it) and Tait's c = c0 (rho / rho0)^((gamma - 1) / 2),
    gamma = 7. The constants are not Morris's: fluidsim's h is the kernel's support radius R and
    its Courant number C defaults to 0.4, where Morris write the smoothing length (R / 2 for
    Wendland C2) with 0.25 (DualSPHysics: 0.2). On Morris's scale fluidsim's bounds are 3.2x
    (acoustic), 1.4x (force) and 4x (viscous) theirs; where each formulation really goes unstable
    is measured, not assumed (issue 28)."""
    cfg, solver = solver_for(n=200, viscosity=0.0)
    state = SCENES["dam_break"].initial("sph-grid", cfg.scene_params_model(), cfg.n, cfg.seed)
    h, height = state["h"], float(state["y"].max())
    c0 = 10.0 * math.sqrt(2.0 * G * height)
    assert solver.sound_speed == pytest.approx(c0, rel=1e-12)
    rho0 = solver.params.rest_density
    solver.rho[:] = 1.05 * rho0  # compressed: Tait's sound speed grows as (rho / rho0)^3
    solver.v2[:] = 0.0
    solver.v2[3] = 2.0 ** 2
    solver.a2[:] = 0.0
    acoustic = 0.4 * h / (c0 * 1.05 ** ((7 - 1) / 2) + 2.0)
    assert solver.dt_limit() == pytest.approx(acoustic, rel=1e-12)
    solver.a2[5] = 1e7 ** 2  # a violent force: sqrt(h / |a|) decides
    assert solver.dt_limit() == pytest.approx(0.25 * math.sqrt(h / 1e7), rel=1e-12)
    _, viscous = solver_for(n=200, viscosity=50.0)  # a syrup: h^2 / nu decides
    viscous.v2[:] = 0.0
    viscous.a2[:] = 0.0
    assert viscous.dt_limit() == pytest.approx(0.125 * h ** 2 / 50.0, rel=1e-12)
