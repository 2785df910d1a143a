"""``solver.schedule: auto``: the faster of the schedules that give lexicographic Gauss-Seidel's
bits, probed once per machine and key (the solver's own frames, from its initial state, which
the probe leaves as it found it) and kept in the wisdom file; the same bits whichever it picks;
recorded in runs.csv and meta.json; nothing chosen where no lexicographic sweep runs."""
import json

import numpy as np
import pytest

from fluidsim.algorithms.eulerian import schedule
from fluidsim.config import validate
from fluidsim.runner.frames import build_solver

from .helpers import invoke, write_config

LEX = {"name": "s", "algorithm": "eulerian", "scene": "random", "n": 64 * 64, "frames": 3, "trials": 1, "dt": 0.1,
       "seed": 5, "jit": "cached", "threads": 1,
       "solver": {"ordering": "lexicographic", "linear_solver": "gauss-seidel", "dtype": "float64"}}


CANDIDATES_ALL = ("plain", "wavefront", "skewed", "wavefront10")


def _solver(**solver):
    config = validate({**LEX, "solver": {**LEX["solver"], **solver}})
    built = build_solver(config, threads=1)
    built.prepare(config.dt)  # as the runner does, in the set-up: auto's probe
    return config, built


def _frames(config, solver, count=3):
    for _ in range(count):
        solver.step(config.dt)
    return solver.export()


def test_auto_probes_once_keeps_its_wisdom_and_gives_the_plain_loops_bits(tmp_path, monkeypatch):
    wisdom = tmp_path / "wisdom.json"
    monkeypatch.setenv("FLUIDSIM_WISDOM", str(wisdom))
    config, first = _solver(schedule="auto")
    chosen = first.choices()
    assert chosen["schedule"] in schedule.CANDIDATES and chosen["schedule_source"] == "probed"
    timed = schedule.candidates(1, False, schedule.calls_of(first.params, 64), "walls")
    assert all(chosen[f"schedule_{name}_ms"] > 0 for name in timed) and "skewed" in timed
    assert schedule.candidates(1, False) == ("plain", "wavefront", "skewed", "wavefront10")
    assert schedule.candidates(2, False) == schedule.candidates(1, True) == ("plain", "wavefront")  # the wavefront itself
    assert schedule.candidates(1, False, ((32, 10),)) == ("plain", "wavefront", "wavefront10")  # 4 SKEW: rows unskewed
    assert schedule.candidates(1, False, ((64, 5),)) == ("plain", "wavefront", "skewed")  # groups of five only
    assert schedule.candidates(1, False, ((64, 7),)) == ("plain", "wavefront", "skewed", "wavefront10")  # 7 vs 5 + 2
    assert schedule.candidates(1, False, ((64, 2),)) == ("plain", "wavefront")  # no step to skew, no group to widen
    assert schedule.candidates(1, False, boundary="periodic") == ("plain",)  # every schedule is the plain loop
    # multigrid: two sweeps on every grid but the coarsest, 30 there (an odd side is its own coarsest)
    multigrid = validate({**LEX, "solver": {**LEX["solver"], "linear_solver": "multigrid"}}).solver_params()
    assert schedule.calls_of(multigrid, 1024) == ((1024, 2), (4, 30))
    assert schedule.candidates(1, False, schedule.calls_of(multigrid, 1024)) == ("plain", "wavefront", "wavefront10")
    assert schedule.calls_of(multigrid, 1000) == ((1000, 2), (125, 30))  # 30 sweeps on 125^2: skewed differs
    assert schedule.candidates(1, False, schedule.calls_of(multigrid, 1000)) == CANDIDATES_ALL
    assert schedule.calls_of(multigrid, 37) == ((37, 30),)
    assert schedule.solve_of(multigrid) == "multigrid" and schedule.solve_of(first.params) == "gauss-seidel 10"
    kept = json.loads(wisdom.read_text())
    (entry_key, entry), = kept.items()
    assert json.loads(entry_key)["cpu"] == schedule.cpu_model() and json.loads(entry_key)["side"] == 64
    assert entry["schedule"] == chosen["schedule"]
    _, second = _solver(schedule="auto")
    assert second.choices()["schedule"] == chosen["schedule"] and second.choices()["schedule_source"].startswith("wisdom")
    auto = _frames(config, second)
    for pinned in schedule.CANDIDATES:
        _, other = _solver(schedule=pinned)
        assert other.choices() == {"schedule": pinned, "schedule_source": "set"}
        state = _frames(config, other)
        for name in ("density", "u", "v"):
            assert np.array_equal(auto[name], state[name]), (pinned, name)


def test_the_wisdom_is_the_cpus_and_a_stale_entry_is_measured_again(tmp_path, monkeypatch):
    wisdom = tmp_path / "wisdom.json"
    monkeypatch.setenv("FLUIDSIM_WISDOM", str(wisdom))
    mine = schedule.key(64, np.float64, "walls", 1)
    theirs = json.dumps({**json.loads(mine), "cpu": "another CPU"}, sort_keys=True)
    wisdom.write_text(json.dumps({theirs: {"schedule": "wavefront"}, mine: {"schedule": "no such schedule"}}))
    _, solver = _solver(schedule="auto")
    assert solver.choices()["schedule_source"] == "probed"
    kept = json.loads(wisdom.read_text())
    assert kept[theirs] == {"schedule": "wavefront"} and kept[mine]["schedule"] in schedule.CANDIDATES


def test_a_warm_up_compiles_what_the_wisdom_chose_at_other_sizes(tmp_path, monkeypatch):
    """A warm-up (and the cache priming, which runs one) works at 4x4, where auto would probe
    its own size only; the run it stands for reads its own size's choice from the wisdom. So
    exercise() compiles every schedule the wisdom chose on this CPU for runs like this one, at
    any size, and none chosen for another dtype or sweep count."""
    from fluidsim.algorithms.eulerian import solver as eulerian_solver
    from fluidsim.runner.frames import warm_up

    wisdom = tmp_path / "wisdom.json"
    monkeypatch.setenv("FLUIDSIM_WISDOM", str(wisdom))
    entries = {schedule.key(1024, np.float64, "walls", 1): {"schedule": "skewed"},
               schedule.key(256, np.float64, "walls", 1): {"schedule": "wavefront10"},
               schedule.key(512, np.float32, "walls", 1): {"schedule": "plain"},  # another dtype
               schedule.key(2048, np.float64, "walls", 1, "multigrid"): {"schedule": "plain"}}  # another solve
    wisdom.write_text(json.dumps(entries))
    assert schedule.chosen_here(np.float64, "walls", 1, "gauss-seidel 10") == ("skewed", "wavefront10")
    asked = []
    real = eulerian_solver.make_sweeps
    monkeypatch.setattr(eulerian_solver, "make_sweeps",
                        lambda params, *rest: asked.append(params.schedule) or real(params, *rest))
    warm_up(validate({**LEX, "solver": {**LEX["solver"], "schedule": "auto"}}), 1)
    assert {"skewed", "wavefront10"} <= set(asked) and "plain" not in asked, asked
    asked.clear()
    warm_up(validate({**LEX, "solver": {**LEX["solver"], "schedule": "wavefront"}}), 1)
    assert asked == ["wavefront"], asked  # pinned: the solver's own sweeps, made once, and nothing else


def test_the_probe_leaves_the_initial_state_as_it_found_it(tmp_path, monkeypatch):
    monkeypatch.setenv("FLUIDSIM_WISDOM", str(tmp_path / "wisdom.json"))
    config = validate({**LEX, "solver": {**LEX["solver"], "schedule": "auto", "warm_start": True}})
    probed, pinned = build_solver(config, threads=1), build_solver(config, threads=1)
    probed.prepare(config.dt)
    assert probed.choices()["schedule_source"] == "probed"
    for name, array in pinned.checkpoint().items():
        assert np.array_equal(probed.checkpoint()[name], array), name


def test_nothing_is_chosen_where_no_lexicographic_sweep_runs(tmp_path, monkeypatch):
    monkeypatch.setenv("FLUIDSIM_WISDOM", str(tmp_path / "wisdom.json"))
    _, solver = _solver(ordering="red-black", schedule="auto")
    assert solver.choices() == {} and not (tmp_path / "wisdom.json").exists()


@pytest.mark.parametrize("essay", ["essay.yaml", "essay-eulerian.yaml", "jit.yaml", "scaling.yaml"])
def test_the_essay_configs_keep_the_plain_loop(essay):
    from .conftest import ROOT

    assert "schedule: plain" in (ROOT / "configs" / essay).read_text()


def test_a_run_records_what_auto_chose(tmp_path, monkeypatch, worker_env):
    monkeypatch.setenv("FLUIDSIM_WISDOM", str(tmp_path / "wisdom.json"))
    path = write_config(tmp_path, **{**LEX, "n": 256, "jit": "warm", "trials": 1})
    result = invoke("run", path, "--out", tmp_path / "out", "--no-progress")
    assert result.exit_code == 0, result.output
    meta = json.loads((tmp_path / "out" / "meta.json").read_text())
    chosen = meta["choices"]["s"]["schedule"]
    assert chosen in schedule.CANDIDATES
    import pandas as pd

    assert set(pd.read_csv(tmp_path / "out" / "runs.csv")["chosen.schedule"]) == {chosen}


@pytest.mark.parametrize("scene, threads", [("obstacle", 1), ("random", 2), ("taylor_green", 1)])
def test_auto_probes_what_differs_with_obstacles_threads_or_a_periodic_box(scene, threads, tmp_path, monkeypatch,
                                                                          two_threads):
    """Where skewed runs the wavefront (obstacles, two threads) the probe times plain and the
    wavefront only, and where every schedule is the plain loop (a periodic box) the plain loop
    only; it keeps the faster of those and gives the plain loop's bits."""
    monkeypatch.setenv("FLUIDSIM_WISDOM", str(tmp_path / "wisdom.json"))
    base = {**LEX, "scene": scene, "n": 48 * 48, "threads": threads,
            "solver": {**LEX["solver"], **({"linear_solver": "gauss-seidel"} if scene != "obstacle" else {})}}
    results = {}
    for pinned in ("auto", "plain"):
        config = validate({**base, "solver": {**base["solver"], "schedule": pinned}})
        solver = build_solver(config, threads=threads)
        solver.prepare(config.dt)
        if pinned == "auto":
            chosen = solver.choices()
            timed = {key.removeprefix("schedule_").removesuffix("_ms") for key in chosen
                     if key.endswith("_ms") and key != "schedule_probe_ms"}
            expected = {"plain"} if scene == "taylor_green" else {"plain", "wavefront"}
            assert timed == expected and chosen["schedule"] in expected, chosen
        results[pinned] = _frames(config, solver)
    for key, value in results["plain"].items():
        assert np.array_equal(value, results["auto"][key]), key
