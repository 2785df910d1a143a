"""fluidsim.metrics: errors against published data, exact solutions and reference runs."""
import math

import numpy as np
import pytest

from fluidsim.metrics import (
    cavity_error, cavity_profiles, cavity_reference, ghia, ghia_reynolds, ghia_table_for, taylor_green,
    taylor_green_error,
)


def test_the_ghia_table_is_shipped_whole():
    ref = ghia(100)
    assert ref["u"][0].size == ref["v"][0].size == 17
    assert ref["u"][1][-1] == 1.0 and ref["u"][1].min() == pytest.approx(-0.21090)  # the lid, the vortex's return
    assert ref["v"][1].max() == pytest.approx(0.17527) and ref["v"][1].min() == pytest.approx(-0.24533)


def test_every_reynolds_number_of_ghia_is_shipped_with_its_doubtful_values_marked():
    assert ghia_reynolds() == (100, 400, 1000, 3200, 5000, 7500, 10000)
    doubtful = []
    for re in ghia_reynolds():
        table = ghia(re)
        for axis, (positions, values, bad) in table.items():
            assert positions.size == 17 and positions[0] == 0.0 and positions[-1] == 1.0
            assert values[0] == 0.0 and values[-1] == (1.0 if axis == "u" else 0.0)  # the walls and the lid
            doubtful += [(re, axis, float(p)) for p in positions[bad]]
    assert doubtful == [(400, "v", 0.9063), (10000, "u", 0.5)]
    # spot values of Tables I and II (the primary vortex's return flow moves down as Re grows)
    assert ghia(400)["u"][1].min() == pytest.approx(-0.32726) and ghia(1000)["u"][1].min() == pytest.approx(-0.38289)
    assert ghia(10000)["v"][1].min() == pytest.approx(-0.54302)
    with pytest.raises(ValueError, match="Re = 100, 400"):
        ghia(250)


def test_a_run_is_matched_only_with_the_table_of_its_own_reynolds_number():
    assert ghia_table_for(100.0) == 100 and ghia_table_for(1 / 0.0025) == 400 and ghia_table_for(1 / 0.001) == 1000
    assert ghia_table_for(396.0) == 400 and ghia_table_for(395.0) is None  # within 1%, and not beyond
    assert ghia_table_for(250.0) is None and ghia_table_for(20000.0) is None
    re, note = cavity_reference(0.004)
    assert re is None and note.startswith("none: Re = 250") and "no ghia_rms" in note
    assert cavity_reference(0.0)[0] is None and cavity_reference(0.01) == (100, "Ghia et al. (1982), Re = 100")


def test_the_doubtful_values_are_left_out_of_the_error():
    side = 64
    ref = ghia(400)
    centres = (np.arange(side) + 0.5) / side
    u = np.tile(np.interp(centres, *ref["u"][:2])[:, None], (1, side))
    v = np.tile(np.interp(centres, *ref["v"][:2])[None, :], (side, 1))
    base = cavity_error(u, v, 400)
    x_bad = ref["v"][0][ref["v"][2]][0]
    bump = np.where(np.abs(centres - x_bad) < 0.01, 0.5, 0.0)  # moves v only next to x = 0.9063
    assert cavity_error(u, v + bump[None, :], 400)["ghia_rms_v"] == pytest.approx(base["ghia_rms_v"], abs=1e-12)
    assert cavity_error(u, v + 0.01, 400)["ghia_rms_v"] > base["ghia_rms_v"] + 5e-3  # every other point counts


def test_the_metric_is_zero_on_ghia_itself_and_reads_the_centrelines():
    side = 64
    ref = ghia(100)
    centres = (np.arange(side) + 0.5) / side
    u = np.tile(np.interp(centres, *ref["u"][:2])[:, None], (1, side))  # Ghia's u on every column
    v = np.tile(np.interp(centres, *ref["v"][:2])[None, :], (side, 1))  # Ghia's v on every row
    errors = cavity_error(u, v, 100)
    assert errors["ghia_rms"] < 2e-3  # only the linear resampling between cell centres differs
    shifted = cavity_error(u + 0.01, v, 100)
    assert shifted["ghia_rms_u"] == pytest.approx(errors["ghia_rms_u"] + 0.01, abs=2e-3)
    assert cavity_profiles(u, v, 100)["u"][-1] == 1.0  # the lid's wall value


def test_martin_moyce_is_shipped_and_spray_is_not_the_front():
    from fluidsim.metrics import martin_moyce, surge_data, surge_front

    T, Z = martin_moyce()
    assert T.size == Z.size == 15 and np.all(np.diff(T) > 0) and Z[0] == pytest.approx(1.217)
    T, Z = surge_data("koshizuka_oka")  # Koshizuka & Oka (1996), from the gate's opening
    assert T.size == 9 and (T[0], Z[0]) == (0.0, 1.0) and np.all(np.diff(T) > 0) and Z[-1] == pytest.approx(3.624)
    assert surge_front(np.array([0.0, 0.1, 0.2, 0.3, 0.9]), h=0.15) == 0.3  # 0.9 is a lone droplet
    assert surge_front(np.array([0.0, 0.1, 0.2, 0.3]), h=0.15) == 0.3


def test_the_gate_correction_reads_martin_and_moyce_at_t_plus_the_shift_and_koshizuka_and_oka_raw():
    """A front exactly on Martin & Moyce's larger column's data point at T + shift has corrected
    error 0 there, and its raw error is its distance from the point at T; the same Z at shift 0 is
    the raw comparison; Koshizuka & Oka are read at T whatever the shift."""
    from fluidsim.metrics import GATE_SHIFT, martin_moyce, surge_data, surge_errors

    t, z = martin_moyce()
    T = t[3] - GATE_SHIFT  # the front where the experiment's is at T + shift
    errors = surge_errors(T, z[3])
    assert errors["martin_moyce_corrected_error"] == pytest.approx(0.0, abs=1e-12)
    raw = z[3] / np.interp(T, t, z) - 1.0
    assert errors["martin_moyce_raw_error"] == pytest.approx(raw) and raw > 0.05  # the raw data lag
    assert surge_errors(T, z[3], shift=0.0)["martin_moyce_corrected_error"] == pytest.approx(raw)
    ko_t, ko_z = surge_data("koshizuka_oka")
    for shift in (0.0, GATE_SHIFT, 0.5):
        assert surge_errors(T, z[3], shift)["koshizuka_oka_raw_error"] == pytest.approx(z[3] / np.interp(T, ko_t, ko_z) - 1)
    assert np.isnan(surge_errors(0.5, 1.2)["martin_moyce_raw_error"])  # before the data's first point (0.832)
    assert np.isfinite(surge_errors(0.7, 1.2)["martin_moyce_corrected_error"])  # 0.875 is inside it


def test_a_dam_break_reads_its_gate_shift_from_scene_params():
    from fluidsim.config import validate
    from fluidsim.registry import SCENES

    def row(shift):
        cfg = validate({"name": "db", "algorithm": "sph-grid", "scene": "dam_break", "n": 200, "dt": 0.004,
                        "scene_params": {} if shift is None else {"gate_shift": shift}})
        state = {"x": np.array([0.1, 0.2, 0.3]), "y": np.array([0.1, 0.2, 0.3])}
        return SCENES["dam_break"].metrics("sph-grid")(state, 0.12, cfg.scene_params_model(), cfg.solver_params())

    default, none = row(None), row(0.0)
    assert default["gate_shift"] == 0.175 and none["gate_shift"] == 0.0
    assert none["martin_moyce_corrected_error"] == none["martin_moyce_raw_error"] == default["martin_moyce_raw_error"]
    assert default["martin_moyce_corrected_error"] < default["martin_moyce_raw_error"]  # read later: further ahead


def test_particle_states_compare_by_fluid_share_and_by_particle():
    from fluidsim.metrics import particle_reference_error

    rng = np.random.default_rng(1)
    ref = {"x": rng.uniform(0, 2, 4000), "y": rng.uniform(0, 1, 4000)}
    same = particle_reference_error(ref, ref, size=2.0)
    assert same == {"reference_l2_density": 0.0, "reference_rms_position": 0.0}
    shifted = particle_reference_error({"x": ref["x"] + 0.02, "y": ref["y"]}, ref, size=2.0)
    assert shifted["reference_rms_position"] == pytest.approx(0.01)
    other = particle_reference_error({"x": rng.uniform(0, 2, 1000), "y": rng.uniform(0, 1, 1000)}, ref, size=2.0)
    assert "reference_rms_position" not in other  # other particles: only the shares compare
    moved = particle_reference_error({"x": rng.uniform(0, 2, 1000), "y": rng.uniform(1, 2, 1000)}, ref, size=2.0)
    assert other["reference_l2_density"] < 0.5 < moved["reference_l2_density"]  # the fluid went elsewhere


def test_the_dam_break_trial_error_reads_only_its_window_and_only_a_finite_history():
    from fluidsim.metrics import SURGE_WINDOW, trial_summary

    rows = [{"surge_T": 1.0, "martin_moyce_corrected_error": 0.03, "martin_moyce_raw_error": -0.1},
            {"surge_T": 2.0, "martin_moyce_corrected_error": -0.04, "martin_moyce_raw_error": 0.02},
            {"surge_T": SURGE_WINDOW + 1, "martin_moyce_corrected_error": 0.9, "martin_moyce_raw_error": 0.9},
            {"surge_T": 0.1, "martin_moyce_corrected_error": np.nan, "koshizuka_oka_raw_error": 0.5},
            {"surge_T": 0.99, "martin_moyce_corrected_error": 0.2}]
    summary = trial_summary(rows)
    assert summary["martin_moyce_corrected_rms"] == pytest.approx(np.sqrt((0.03 ** 2 + 0.04 ** 2 + 0.2 ** 2) / 3))
    assert summary["martin_moyce_corrected_max"] == 0.04  # pointwise from T = 1: 0.99's 0.2 is outside
    assert summary["martin_moyce_raw_max"] == 0.1 and "koshizuka_oka_raw_max" not in summary  # T = 0.1 < 1
    assert trial_summary([{"mass": 1.0}]) == {}


def test_the_metric_is_zero_on_the_exact_vortex_and_reads_its_decay():
    side = 32
    centres = (np.arange(side) + 0.5) / side
    X, Y = np.meshgrid(centres, centres)
    u, v = taylor_green(X, Y, 0.7, 0.01)
    errors = taylor_green_error(u, v, X, Y, 0.7, 0.01)
    assert errors["tg_l2_velocity"] < 1e-14 and abs(errors["tg_decay_rate_error"]) < 1e-12
    late = taylor_green_error(*taylor_green(X, Y, 0.8, 0.01), X, Y, 0.7, 0.01)  # decayed 0.1 too far
    assert late["tg_l2_velocity"] == pytest.approx(1 - math.exp(-8 * math.pi ** 2 * 0.01 * 0.1), rel=1e-9)
    assert late["tg_decay_rate_error"] == pytest.approx(0.1 / 0.7, rel=1e-9)


def test_reference_error_averages_the_finer_reference_down_and_refuses_a_mismatch():
    from fluidsim.metrics import reference_error

    rng = np.random.default_rng(0)
    fine = {k: rng.random((8, 8)) for k in ("density", "u", "v")}
    coarse = {k: v.reshape(4, 2, 4, 2).mean(axis=(1, 3)) for k, v in fine.items()}
    assert reference_error(coarse, fine) == {"reference_l2_density": 0.0, "reference_l2_velocity": 0.0}
    off = {**coarse, "density": coarse["density"] * 1.1}
    assert reference_error(off, fine)["reference_l2_density"] == pytest.approx(0.1)
    with pytest.raises(ValueError, match="not a multiple"):
        reference_error({k: np.zeros((3, 3)) for k in fine}, fine)
