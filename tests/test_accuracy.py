"""Accuracy against published data: the lid-driven cavity's centrelines (Ghia et al. 1982)."""
import numpy as np
import pytest

from fluidsim.config import validate
from fluidsim.metrics import cavity_error, cavity_profiles, ghia_re100
from fluidsim.runner.frames import build_solver


def cavity(side, **solver):
    cfg = validate({"name": "c", "algorithm": "eulerian", "scene": "cavity", "n": side * side, "dt": 0.05,
                    "solver": {"viscosity": 0.01, "dtype": "float64", **solver}})
    return build_solver(cfg, threads=1)


def test_the_ghia_table_is_shipped_whole():
    ref = ghia_re100()
    assert ref["u"][0].size == ref["v"][0].size == 17
    assert ref["u"][1][-1] == 1.0 and ref["u"][1].min() == pytest.approx(-0.21090)  # the lid, the vortex's return
    assert ref["v"][1].max() == pytest.approx(0.17527) and ref["v"][1].min() == pytest.approx(-0.24533)


def test_the_metric_is_zero_on_ghia_itself_and_reads_the_centrelines():
    side = 64
    ref = ghia_re100()
    centres = (np.arange(side) + 0.5) / side
    u = np.tile(np.interp(centres, *ref["u"])[:, None], (1, side))  # Ghia's u on every column
    v = np.tile(np.interp(centres, *ref["v"])[None, :], (side, 1))  # Ghia's v on every row
    errors = cavity_error(u, v)
    assert errors["ghia_rms"] < 2e-3  # only the linear resampling between cell centres differs
    shifted = cavity_error(u + 0.01, v)
    assert shifted["ghia_rms_u"] == pytest.approx(errors["ghia_rms_u"] + 0.01, abs=2e-3)
    assert cavity_profiles(u, v)["u"][-1] == 1.0  # the lid's wall value


@pytest.mark.parametrize("side", [32, 64])
def test_warm_started_pressure_is_never_worse_than_cold_at_equal_iterations(side):
    errors = {}
    for warm in (False, True):
        solver = cavity(side, iterations=10, warm_start=warm)
        for _ in range(300):
            solver.step(0.05)
        state = solver.export()
        errors[warm] = cavity_error(state["u"], state["v"])["ghia_rms"]
    assert errors[True] <= errors[False]
    assert errors[True] < 0.6 * errors[False]  # measured 1.0% vs 5.2% at 32^2


def steady_error(side, iterations):
    solver = cavity(side, iterations=iterations, warm_start=True)
    for _ in range(300):  # t = 15: steady at Re = 100
        solver.step(0.05)
    state = solver.export()
    return cavity_error(state["u"], state["v"])["ghia_rms"]


def test_the_cavity_converges_towards_ghia_with_the_solves_and_the_grid():
    """Unconverged solves add error (5 sweeps); once converged (20 and 80 sweeps agree), what is
    left is the discretisation's, and it falls with the grid at about first order, as expected of
    semi-Lagrangian advection with bilinear interpolation (measured 1.04% at 32^2, 0.60% at 64^2)."""
    coarse, rough, fine, finer = steady_error(32, 80), steady_error(64, 5), steady_error(64, 20), steady_error(64, 80)
    assert rough > 2 * fine and fine == pytest.approx(finer, rel=0.02)
    order = np.log2(coarse / finer)
    assert 0.5 < order < 2.0 and finer < 0.01
