"""`fluidsim sweep`: expansion, one-line errors, resume after a kill, failures, the dask executor."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from fluidsim.cli import app
from fluidsim.config import load_config, validate
from fluidsim.runner.plan import expand, select

from .conftest import ROOT
from .helpers import environment_restored

runner = CliRunner()

BASE = {"name": "sw", "algorithm": "eulerian", "scene": "random", "n": 64, "frames": 2, "trials": 2, "dt": 0.1,
        "seed": 1, "jit": "cold", "compile": "serial", "solver": {"iterations": 4, "dtype": "float64"}}


def write(tmp_path, data, name="sweep.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


# -- expansion -----------------------------------------------------------------------------------
def test_a_sweep_is_the_cartesian_product_in_key_order_with_unique_names():
    points = expand({**BASE, "sweep": {"n": [64, 256], "solver.iterations": [2, 3, 5]}})
    assert [(p.n, p.solver["iterations"]) for p in points] == [(64, 2), (64, 3), (64, 5), (256, 2), (256, 3), (256, 5)]
    assert [p.name for p in points][:2] == ["sw-n64-iterations2", "sw-n64-iterations3"]
    assert len({p.name for p in points}) == 6
    assert all(p.solver["dtype"] == "float64" and not p.sweep for p in points)  # dotted keys merge, sweep is gone


def test_cases_merge_over_the_file_and_a_list_of_blocks_is_their_union():
    data = {**BASE, "sweep": [
        {"cases": [{"algorithm": "eulerian", "solver": {"iterations": 7}},
                   {"algorithm": "sph-grid", "dt": 1e-4, "solver": {"substeps": 1}}], "n": [64, 256]},
        {"cases": [{"algorithm": "sph-brute", "dt": 1e-4, "solver": {"substeps": 1}}], "n": [100]},
    ]}
    data.pop("solver")
    points = expand(data)
    assert [(p.algorithm, p.n) for p in points] == [("eulerian", 64), ("eulerian", 256), ("sph-grid", 64),
                                                    ("sph-grid", 256), ("sph-brute", 100)]
    assert points[0].solver["iterations"] == 7 and points[2].dt == 1e-4 and points[0].dt == 0.1
    assert points[0].name == "sw-eulerian-n64" and points[-1].name == "sw-sph-brute-n100"


def test_set_wins_and_fixes_a_swept_key():
    data = {**BASE, "sweep": {"n": [64, 256], "seed": [1, 2]}}
    points = expand(data, ["n=1024", "trials=1"])
    assert [(p.n, p.seed, p.trials) for p in points] == [(1024, 1, 1), (1024, 2, 1)]
    assert [p.name for p in expand(data, ["sweep.n=[16]"])] == ["sw-n16-seed1", "sw-n16-seed2"]
    assert [p.seed for p in select(expand(data), ["seed=2"])] == [2, 2]


def test_the_essay_sweep_runs_the_per_algorithm_essay_configs_at_the_essay_sizes():
    points = expand(yaml.safe_load((ROOT / "configs" / "essay.yaml").read_text()))
    assert len(points) == 20 and {p.n for p in points} == {1024, 4096, 9216, 12544, 16384}
    assert all(p.trials == 3 and p.frames == 10 and p.jit == "cold" for p in points)
    for point in points:
        if point.n == 16384:
            alone = load_config(ROOT / "configs" / f"essay-{point.algorithm}.yaml")
            assert point.model_dump(exclude={"name"}) == alone.model_dump(exclude={"name"})
    for name in ("scaling", "jit"):  # the other shipped sweeps expand and validate
        assert expand(yaml.safe_load((ROOT / "configs" / f"{name}.yaml").read_text()))


BAD = {
    "not a list": ({"sweep": {"n": 64}}, "sweep.n: expected a non-empty list"),
    "empty list": ({"sweep": {"n": []}}, "sweep.n: expected a non-empty list"),
    "block not a mapping": ({"sweep": [[64]]}, "sweep[0]: expected a mapping"),
    "case not a mapping": ({"sweep": {"cases": ["eulerian"]}}, "sweep.cases: every case must be a mapping"),
    "bad point": ({"sweep": {"n": [64, 1000]}}, "sweep point 2 (n=1000): n: 1000 is not a square number"),
    "unknown key in a case": ({"sweep": {"cases": [{"colour": 1}]}}, "sweep point 1 (cases=...): colour: unknown key"),
    "bad value": ({"sweep": {"dt": [0.1, "nan"]}}, "sweep point 2 (dt=nan): dt: input should be a finite number"),
}


@pytest.mark.parametrize("case", list(BAD), ids=list(BAD))
def test_bad_sweep_files_exit_2_with_one_line_and_write_nothing(case, tmp_path):
    changes, message = BAD[case]
    out = tmp_path / "out"
    result = invoke("sweep", write(tmp_path, {**BASE, **changes}), "--out", out, "--no-progress")
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in result.output
    assert not out.exists()


def test_bad_sweep_flags_exit_2(tmp_path):
    path = write(tmp_path, {**BASE, "sweep": {"n": [64]}})
    for args, message in ((["--only", "algorithm=lbm"], "--only: no point"), (["--executor", "mpi"], "--executor"),
                          (["--scheduler", "tcp://x:1"], "--scheduler: only --executor dask"),
                          (["--resume", tmp_path / "nowhere"], "--resume"),
                          (["--resume", tmp_path, "--out", tmp_path / "o"], "--out")):
        result = invoke("sweep", path, "--no-progress", *args)
        assert result.exit_code == 2 and message in result.output, (args, result.output)
    assert not (tmp_path / "o").exists()


# -- execution -----------------------------------------------------------------------------------
def _fluidsim(*args, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "fluidsim", *map(str, args)], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


@pytest.mark.slow
def test_a_killed_sweep_resumes_without_losing_or_repeating_a_trial(tmp_path, worker_env):
    path = write(tmp_path, {**BASE, "frames": 3, "sweep": {"seed": [1, 2]}})
    out = tmp_path / "out"
    proc = _fluidsim("sweep", path, "--out", out, "--no-progress", env=worker_env, start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (out / "runs.csv").is_file():
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its trial process, mid-way
    proc.wait()
    runs = pd.read_csv(out / "runs.csv")
    assert 1 <= len(runs) < 4, "the kill should land mid-sweep"
    kept_frames = (out / "frames.csv").read_text()
    assert json.loads((out / "meta.json").read_text())["status"] == "running"

    report = invoke("report", out, "--out", tmp_path / "partial")  # a partial folder reports what is missing
    assert report.exit_code == 0, report.output
    text = (tmp_path / "partial" / "report.md").read_text()
    assert "## Missing trials" in text and f"{4 - len(runs)} missing" in text

    resumed = _fluidsim("sweep", "--resume", out, "--no-progress", env=worker_env)
    _, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err
    runs = pd.read_csv(out / "runs.csv")
    assert sorted(zip(runs["run"], runs["trial"])) == [("sw-seed1", 1), ("sw-seed1", 2), ("sw-seed2", 1), ("sw-seed2", 2)]
    assert (out / "frames.csv").read_text().startswith(kept_frames)  # what was written stays, byte for byte
    meta = json.loads((out / "meta.json").read_text())
    assert meta["status"] == "ok" and len(meta["resumed"]) == 1
    again = invoke("sweep", "--resume", out, "--no-progress")  # nothing left: runs no trial
    assert again.exit_code == 0 and len(pd.read_csv(out / "runs.csv")) == 4


@pytest.mark.slow
def test_failing_points_are_recorded_and_the_sweep_goes_on(tmp_path):
    data = {**BASE, "trials": 1, "frames": 3, "solver": {"dtype": "float32"},
            "sweep": {"cases": [{"timeout_s": 0.5},  # killed while it compiles (a 7 TiB n is refused up front)
                                {"scene_params": {"velocity": [-3e38, 3e38]}},  # overflows float32 at frame 1
                                {}]}}
    out = tmp_path / "out"
    result = invoke("sweep", write(tmp_path, data), "--out", out, "--no-progress")
    assert result.exit_code == 1
    runs = pd.read_csv(out / "runs.csv")
    assert list(runs["status"].str.split().str[0]) == ["timed", "unstable", "ok"]
    assert runs["status"].iloc[0] == "timed out after 0.5 s"
    assert json.loads((out / "meta.json").read_text())["status"] == "failed"
    assert invoke("report", out).exit_code == 0
    text = (out / "report.md").read_text()
    assert "## Failed trials" in text and "unstable at frame 1" in text and "timed out after 0.5 s" in text and "## Table 1" in text


@pytest.mark.slow
def test_the_dask_executor_runs_every_trial_on_a_cluster(tmp_path, worker_env):
    from distributed import LocalCluster

    path = write(tmp_path, {**BASE, "sweep": {"seed": [1, 2]}})
    out = tmp_path / "out"
    with environment_restored(), \
            LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        proc = _fluidsim("sweep", path, "--out", out, "--no-progress", "--executor", "dask",
                         "--scheduler", cluster.scheduler_address, env=worker_env)
        _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    runs = pd.read_csv(out / "runs.csv")
    assert sorted(zip(runs["run"], runs["trial"])) == [("sw-seed1", 1), ("sw-seed1", 2), ("sw-seed2", 1), ("sw-seed2", 2)]
    assert (runs["status"] == "ok").all() and runs["host"].notna().all()
    frames = pd.read_csv(out / "frames.csv")
    assert frames.groupby(["run", "trial"])["frame"].apply(list).map(lambda f: f == [1, 2]).all()
    assert frames.loc[frames["frame"] == 1, "compile_ns"].gt(0).all()  # cold: each trial compiled afresh
    meta = json.loads((out / "meta.json").read_text())
    assert meta["executor"] == "dask" and meta["scheduler"] == cluster.scheduler_address and meta["dask_workers"] == 1


@pytest.mark.slow
def test_a_dask_worker_killed_mid_trial_loses_nothing_finished(tmp_path, worker_env):
    """Two workers, found through a scheduler file; once a trial has finished, the worker running
    the next is killed: that trial runs again (or is recorded failed), every finished trial is
    kept, each trial's host and machine are recorded and the report shows them."""
    import os
    import signal

    from distributed import Client, LocalCluster

    path = write(tmp_path, {**BASE, "frames": 3, "sweep": {"seed": [1, 2]}})
    out = tmp_path / "out"
    with environment_restored(), \
            LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        scheduler_file = tmp_path / "scheduler.json"
        scheduler_file.write_text(json.dumps({"address": cluster.scheduler_address}))
        proc = _fluidsim("sweep", path, "--out", out, "--no-progress", "--executor", "dask",
                         "--scheduler-file", scheduler_file, env=worker_env)
        killed, deadline = None, time.monotonic() + 240
        while killed is None and time.monotonic() < deadline and proc.poll() is None:
            busy = [worker for worker, keys in client.processing().items() if keys]
            if busy and (out / "runs.csv").is_file():
                finished = len(pd.read_csv(out / "runs.csv"))
                killed = busy[0]
                pid = client.run(os.getpid, workers=[killed])[killed]
                os.kill(pid, signal.SIGKILL)  # the worker dies mid-trial; its nanny starts another
            time.sleep(0.1)
        _, err = proc.communicate(timeout=300)
    assert killed is not None, err
    assert proc.returncode in (0, 1), err
    runs = pd.read_csv(out / "runs.csv")
    assert sorted(zip(runs["run"], runs["trial"])) == sorted((f"sw-seed{s}", t) for s in (1, 2) for t in (1, 2))
    assert runs["status"].map(lambda s: s == "ok" or s.startswith("error: dask task failed")).all()
    assert (runs["status"] == "ok").sum() >= max(finished, len(runs) - 1)
    assert runs["host"].notna().all() and runs["machine"].str.contains("CPUs").all()
    report = invoke("report", out, "--out", tmp_path / "report")
    assert report.exit_code == 0, report.output
    assert "Trials ran on:" in (tmp_path / "report" / "report.md").read_text()


def test_a_worker_with_other_versions_is_named():
    from fluidsim.runner.executors import version_mismatch

    client = {"packages": {"python": "3.11.7", "numba": "0.68.1", "dask": "2025.1.0"}}
    same = {"packages": dict(client["packages"])}
    other = {"packages": {**client["packages"], "numba": "0.60.0"}}
    assert version_mismatch({"client": client, "workers": {"tcp://a:1": same}}) == ""
    assert version_mismatch({"client": client, "workers": {"tcp://a:1": same, "tcp://b:2": other}}) == \
        "worker tcp://b:2 has numba 0.60.0, this client 0.68.1"


@pytest.mark.slow
def test_a_sweep_compares_every_point_with_its_reference_run_once(tmp_path):
    data = {"name": "ref", "algorithm": "eulerian", "scene": "cavity", "n": 256, "frames": 5, "trials": 1, "dt": 0.05,
            "jit": "cold", "solver": {"viscosity": 0.01, "dtype": "float64", "linear_solver": "gauss-seidel"},
            "reference": {"n": 1024, "solver": {"viscosity": 0.01, "dtype": "float64", "iterations": 60,
                                                "linear_solver": "gauss-seidel"}},
            "sweep": {"solver.iterations": [2, 60]}}
    out = tmp_path / "out"
    result = invoke("sweep", write(tmp_path, data), "--out", out, "--no-progress")
    assert result.exit_code == 0, result.output
    runs = pd.read_csv(out / "runs.csv")
    errors = dict(zip(runs["solver.iterations"], runs["reference_l2_velocity"]))
    assert errors[60] < errors[2]  # converged solves land nearer the converged, finer reference
    assert (out / "reference" / "ref-reference.npz").is_file() and not (out / "state").exists()
    meta = json.loads((out / "meta.json").read_text())
    assert meta["reference"]["config"]["n"] == 1024 and meta["reference"]["steady_median_ms"] > 0
    assert "ref-reference" not in set(runs["run"])  # the reference is not a point of the sweep
    bad = {**data, "reference": {"algorithm": "sph-grid", "solver": {}}}
    refused = invoke("sweep", write(tmp_path, bad, "bad.yaml"), "--out", tmp_path / "bad", "--no-progress")
    assert refused.exit_code == 2 and "reference:" in refused.output and not (tmp_path / "bad").exists()


def test_a_reference_of_the_other_kind_is_refused():
    from fluidsim.strict import ConfigError
    from fluidsim.runner.plan import check_reference

    grid = validate({"name": "g", "algorithm": "eulerian", "scene": "taylor_green", "n": 256})
    particles = validate({"name": "p", "algorithm": "sph-grid", "scene": "taylor_green", "n": 400})
    check_reference({"": particles}, [validate({"name": "q", "algorithm": "sph-brute", "scene": "taylor_green",
                                                "n": 100})])
    with pytest.raises(ConfigError, match="reference: p is a particle run"):
        check_reference({"": grid}, [particles])
    with pytest.raises(ConfigError, match=r"reference \(fine\): p is a particle run"):
        check_reference({"fine": grid}, [particles])


def test_a_reference_list_needs_a_label_each_and_names_its_runs_by_it():
    from fluidsim.results import reference_runs
    from fluidsim.runner.plan import references_of
    from fluidsim.strict import ConfigError

    base = {**BASE, "sweep": {"n": [64]}}
    assert references_of(base) == {}
    lone = references_of({**base, "reference": {"n": 256}})
    assert list(lone) == [""] and lone[""].name == "sw-reference" and lone[""].n == 256 and lone[""].trials == 1
    two = references_of({**base, "reference": [{"label": "fine", "n": 256},
                                               {"label": "slow", "solver": {"iterations": 40}}]})
    assert list(two) == ["fine", "slow"]
    assert (two["fine"].name, two["fine"].n, two["slow"].name, two["slow"].solver["iterations"]) == \
        ("sw-reference-fine", 256, "sw-reference-slow", 40)
    assert two["slow"].solver["dtype"] == "float32"  # solver: replaces the file's whole (float64 there)
    for bad, message in (([{"n": 256}], r"reference\[0\]\.label: every reference of a list needs a label"),
                         ([{"label": "Fine!", "n": 256}], r"reference\[0\]\.label"),
                         ([{"label": "a"}, {"label": "a"}], r"reference\[1\]\.label: 'a' names two references"),
                         ([{"label": "a", "n": -4}], r"reference\[0\]: n"),
                         ("fine", "reference: expected a mapping")):
        with pytest.raises(ConfigError, match=message):
            references_of({**base, "reference": bad})
    from fluidsim.runner.plan import check_reference

    points = expand({**base, "sweep": {"n": [64, 256]}})  # sides 8 and 16
    check_reference(references_of({**base, "reference": {"n": 1024}}), points)  # 32^2 averages onto both
    with pytest.raises(ConfigError, match=r"reference: n: its grid \(24\^2\) is not a multiple of sw-n256's "
                                          r"\(16\^2\), .*use n: 1024"):
        check_reference(references_of({**base, "reference": {"n": 576}}), points)
    elsewhere = references_of({**base, "reference": {"scene": "cavity"}})
    with pytest.raises(ConfigError, match="reference: it runs scene 'cavity', which no point of the sweep runs"):
        check_reference(elsewhere, points)
    # meta.json: folders written before labels hold one "reference"; newer ones "references"
    old = {"reference": {"config": {"n": 1}}}
    assert reference_runs(old) == {"": {"config": {"n": 1}}} and reference_runs({}) == {}
    assert reference_runs({**old, "references": {"a": {"config": {"n": 2}}}}) == {"a": {"config": {"n": 2}}}


@pytest.mark.slow
def test_a_sweep_compares_every_point_with_each_labelled_reference(tmp_path):
    data = {"name": "two", "algorithm": "eulerian", "scene": "plume", "n": 256, "frames": 6, "trials": 1, "dt": 0.05,
            "jit": "cached", "solver": {"linear_solver": "gauss-seidel", "warm_start": False},
            "reference": [{"label": "converged", "solver": {"cycles": 4}},
                          {"label": "same", "solver": {"linear_solver": "gauss-seidel", "warm_start": False,
                                                       "iterations": 4}}],
            "sweep": {"solver.iterations": [4, 80]}}
    out = tmp_path / "out"
    dry = invoke("sweep", write(tmp_path, data), "--dry-run")
    assert dry.exit_code == 0 and "two-reference-converged (reference 'converged', run once first)" in dry.output
    assert "2 point(s), 2 trial(s), 2 reference run(s)" in dry.output
    result = invoke("sweep", write(tmp_path, data), "--out", out, "--no-progress")
    assert result.exit_code == 0, result.output
    runs = pd.read_csv(out / "runs.csv").set_index("solver.iterations")
    assert "reference_l2_density" not in runs  # a list's references are named by their labels only
    # the point that repeats a reference's own settings is that reference, bit for bit
    assert runs.at[4, "reference_same_l2_density"] == 0 and runs.at[4, "reference_same_l2_velocity"] == 0
    # converged solves land nearer the converged reference than 4 sweeps from zero do
    assert runs.at[80, "reference_converged_l2_velocity"] < runs.at[4, "reference_converged_l2_velocity"]
    meta = json.loads((out / "meta.json").read_text())
    assert list(meta["references"]) == ["converged", "same"] and "reference" not in meta
    assert meta["references"]["converged"]["config"]["solver"]["cycles"] == 4
    assert (out / "reference" / "two-reference-same.npz").is_file()
    report = invoke("report", out)
    assert report.exit_code == 0, report.output
    trade = pd.read_csv(out / "trade.csv")  # a frontier against each reference
    assert sorted(set(trade["metric"])) == ["reference_converged_l2_density", "reference_same_l2_density"]
    assert set(pd.read_csv(out / "cheapest.csv")["metric"]) == set(trade["metric"])
    text = (out / "report.md").read_text()
    assert "Reference run 'converged' (`reference_converged_l2_*`): eulerian, n = 256" in text
    assert "cycles: 4" in text
