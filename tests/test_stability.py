"""The stability study's definition of unstable, its bisection, and its points (issue 28)."""
import math

import numpy as np
import pytest

from fluidsim import stability
from fluidsim.config import validate
from fluidsim.runner.frames import build_solver


def _solver(formulation, n=200, dt=0.004):
    cfg = validate({"name": "s", "algorithm": "sph-grid", "scene": "dam_break", "n": n, "dt": dt,
                    "solver": {"formulation": formulation, "substeps": "auto"}})
    return build_solver(cfg, threads=1)


@pytest.mark.parametrize("formulation", ["mueller", "wcsph"])
def test_each_kind_of_unstable_is_seen_and_a_resting_column_is_stable(formulation):
    solver = _solver(formulation)
    assert stability.instability(solver) is None  # the column at rest spacing
    fluid = solver.ids < solver.n if solver.n_walls else np.ones(solver.n, bool)
    x0 = solver.x.copy()
    solver.x[np.flatnonzero(fluid)[3]] = np.nan
    assert stability.instability(solver) == "non-finite"
    solver.x[:] = x0
    solver.x[np.flatnonzero(fluid)[3]] = -0.01
    assert stability.instability(solver) == "1 particle(s) outside the box"
    solver.x[:] = x0
    rho0 = solver.params.rest_density
    solver.rho[np.flatnonzero(fluid)[5]] = rho0 * (1 + stability.DENSITY_BOUND) * 0.999
    assert stability.instability(solver) is None  # just inside the stated bound
    solver.rho[np.flatnonzero(fluid)[5]] = rho0 * (1 + stability.DENSITY_BOUND) * 1.01
    assert stability.instability(solver).startswith("compressed 51.5% above rho0")


def test_a_wall_that_failed_to_hold_a_particle_is_unstable():
    """A fluid particle thrown through the wall particles in one step is put back by their clamp,
    which counts it; instability sees the count (since the clamps it was given)."""
    solver = _solver("wcsph")
    fluid = np.flatnonzero(solver.ids < solver.n)
    nearest = fluid[np.argmin(solver.x[fluid])]
    solver.vx[nearest] = -1000.0  # 0.1 box lengths in 1e-4 s: past the three wall layers
    before = solver.wall_hits
    solver.step(1e-4)
    assert solver.wall_hits > before
    assert stability.instability(solver, before).endswith("wall clamp(s): the wall particles failed to hold the fluid")
    assert "wall clamp" not in (stability.instability(solver, solver.wall_hits) or "")  # counted since


@pytest.mark.parametrize("threshold", [1e-5, 3.3e-4, 0.07])
@pytest.mark.parametrize("start", [1e-4, 2e-2])
def test_the_bisection_brackets_a_monotone_threshold_within_its_ratio(threshold, start):
    tried = []

    def stable(dt):
        tried.append(dt)
        return dt <= threshold

    lo, hi = stability.largest_stable(stable, start, ratio=1.05)
    assert lo <= threshold < hi and hi / lo <= 1.05
    assert len(tried) < 40


def test_the_bisection_says_where_it_found_no_limit_and_refuses_a_ratio_it_cannot_reach():
    with pytest.raises(RuntimeError, match="no stability limit"):
        stability.largest_stable(lambda dt: True, 1.0, limit=5)
    with pytest.raises(ValueError, match="ratio must be above 1"):
        stability.largest_stable(lambda dt: dt < 1, 1.0, ratio=1.0)


def test_a_dt_far_above_the_bound_is_unstable_and_the_bound_itself_is_stable():
    """20 across (800 particles) to T = 0.5: the first state's bound is stable; 30x it is not,
    and the run stops at the step that went unstable."""
    for formulation in ("mueller", "wcsph"):
        bound = stability.bound_parts(build_solver(stability._config(formulation, 20, 10.0, 1e-3, 1), threads=1))
        assert bound["bound"] == pytest.approx(min(bound["acoustic"], bound["force"], bound["viscous"]))
        ok = stability.try_dt(formulation, 20, 10.0, bound["bound"], until=0.5)
        assert ok.stable and ok.reason == "stable"
        bad = stability.try_dt(formulation, 20, 10.0, 30 * bound["bound"], until=0.5)
        steps = stability._steps(stability._config(formulation, 20, 10.0, 30 * bound["bound"], 1), 0.5)
        assert not bad.stable and bad.steps < steps  # it stopped at the step that went unstable
        assert bad.reason.startswith(f"step {bad.steps} of {steps}: ")


def test_the_stiffness_of_a_point_is_its_sound_speed_over_the_reference_speed():
    cfg = stability._config("wcsph", 20, 5.0, 1e-3, 1)
    auto = build_solver(stability._config("wcsph", 20, 10.0, 1e-3, 1), threads=1)
    assert math.sqrt(cfg.solver["stiffness"]) == pytest.approx(0.5 * auto.sound_speed)  # auto is 10x
    default = validate({"name": "s", "algorithm": "sph-grid", "scene": "dam_break", "n": 800})
    assert build_solver(default, threads=1).sound_speed == pytest.approx(auto.sound_speed, rel=1e-12)
    assert stability._steps(cfg, 2.0) == math.ceil(2.0 / math.sqrt(2 * 9.81 / 0.25) / 1e-3)
