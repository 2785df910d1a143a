"""Reused worker processes (``fluidsim sweep --workers K``): what a reused worker records is what
a fresh process records; each row says whether its process was fresh; cold and cached trials keep
a process each; a worker that dies loses its trial only; workers die with their parent, even one
killed by SIGKILL; a sweep killed at a random moment and resumed loses no trial and records none
twice. ``jit: off`` keeps these tests free of compiling (one cold trial aside)."""
import json
import os
import random
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
import yaml

from fluidsim.config import validate
from fluidsim.runner.executors import LocalExecutor, make_executor
from fluidsim.runner.pool import WorkerPool
from fluidsim.runner.sweep import perturbation
from fluidsim.strict import ConfigError

from .conftest import ROOT
from .helpers import invoke

OFF = {"name": "w", "algorithm": "eulerian", "scene": "random", "n": 16, "frames": 3, "trials": 6, "dt": 0.1,
       "seed": 4, "jit": "off", "threads": 1}


def _write(tmp_path, **changes):
    path = tmp_path / "w.yaml"
    path.write_text(yaml.safe_dump({**OFF, **changes}))
    return path


def _pairs(folder):
    runs = pd.read_csv(folder / "runs.csv")
    return sorted(zip(runs["run"], runs["trial"]))


def test_reused_workers_record_what_fresh_processes_record(tmp_path):
    """The same trials, serial in fresh processes and in 2 reused workers: every frame's state
    diagnostics equal; the first trial of each worker fresh, the others not; the cold trial
    in a fresh process of its own; peak RSS measured per trial in a reused worker."""
    path = _write(tmp_path, sweep={"cases": [{"jit": "off"}, {"jit": "cold", "trials": 1}]})
    serial = invoke("sweep", path, "--out", tmp_path / "serial", "--no-progress")
    pooled = invoke("sweep", path, "--out", tmp_path / "pooled", "--no-progress", "--workers", "2")
    assert serial.exit_code == 0 and pooled.exit_code == 0, (serial.output, pooled.output)
    a, b = (pd.read_csv(tmp_path / name / "frames.csv") for name in ("serial", "pooled"))
    keys = ["run", "trial", "frame"]
    a, b = a.sort_values(keys).reset_index(drop=True), b.sort_values(keys).reset_index(drop=True)
    for column in ("mass", "kinetic_energy", "max_divergence"):
        assert (a[column] == b[column]).all(), column  # bit for bit: the same arithmetic either way
    runs = pd.read_csv(tmp_path / "pooled" / "runs.csv")
    off, cold = runs[runs["jit"] == "off"], runs[runs["jit"] == "cold"]
    assert off["fresh_process"].sum() == 2 and len(off) == 6  # one fresh first trial per worker
    assert set(off[~off["fresh_process"]]["peak_rss_scope"]) == {"trial"}
    assert cold["fresh_process"].all() and (cold["compile_ms"] > 0).all()  # cold: its own process, compiling
    assert pd.read_csv(tmp_path / "serial" / "runs.csv")["fresh_process"].all()
    meta = json.loads((tmp_path / "pooled" / "meta.json").read_text())
    assert meta["workers"] == 2 and meta["concurrent_trials"] == 2
    assert not (tmp_path / "pooled" / ".scratch").exists()  # temporaries gone with the sweep


def test_a_worker_that_dies_fails_its_trial_and_is_replaced(tmp_path):
    """A worker killed in trial 2: trial 2 is recorded as failed, not retried; trial 3 runs in a
    new worker (a fresh process); a trial past its timeout is killed with its worker."""
    pool = WorkerPool(1)
    config = validate({**OFF, "frames": 4})
    slow = validate({**OFF, "name": "slow", "frames": 100000, "timeout_s": 1.0})

    def on_frame(c, trial, frame):
        if c.name == "w" and trial == 2 and frame == 2:
            for pid in pool.pids():
                os.kill(pid, signal.SIGKILL)

    done = {(c.name, t): o for c, t, o in pool.run([(config, 1), (config, 2), (config, 3), (slow, 1), (config, 4)],
                                                   False, on_frame, tmp_path / "scratch")}
    assert done[("w", 1)]["result"]["status"] == "ok"
    status = done[("w", 2)]["result"]["status"]
    assert status.startswith("error: reused worker ended with code -9") and "not retried" in status
    assert done[("w", 3)]["result"]["status"] == "ok" and done[("w", 3)]["fresh_process"]
    assert done[("slow", 1)]["result"]["status"] == "timed out after 1 s"
    assert done[("w", 4)]["result"]["status"] == "ok" and done[("w", 4)]["fresh_process"]
    assert pool.started["reused"] == 3 and not pool.pids()


def test_workers_need_the_local_executor_and_a_count():
    with pytest.raises(ConfigError, match="--workers"):
        make_executor("dask", None, workers=2)
    for bad in (0, -1, True, 1.5):
        with pytest.raises(ConfigError, match="--workers"):
            LocalExecutor(workers=bad)


def test_trials_at_once_on_too_few_cores_are_said_perturbed(tmp_path):
    assert perturbation(1, 1) == "" and perturbation(2, 3) == ""
    assert "2 trials ran at once on 2 usable cores" in perturbation(2, 2)
    path = _write(tmp_path, trials=2)
    assert invoke("sweep", path, "--out", tmp_path / "o", "--no-progress", "--workers", "8").exit_code == 0
    meta = json.loads((tmp_path / "o" / "meta.json").read_text())
    assert (perturbation(8, meta["usable_cpus"]) != "") == ("timing_perturbed" in meta)
    assert invoke("report", tmp_path / "o", "--out", tmp_path / "r").exit_code == 0
    report = (tmp_path / "r" / "report.md").read_text()
    assert ("**Timings perturbed.**" in report) == ("timing_perturbed" in meta)
    assert "with 8 trial(s) at once" in report


def _children(pid: int) -> list[int]:
    """The pids whose parent is ``pid`` (from /proc)."""
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                fields = open(f"/proc/{entry}/stat").read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry))
    return found


def _alive(pid: int) -> bool:
    try:
        state = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_sweep_killed_at_a_random_moment_resumes_with_every_trial_once(tmp_path, worker_env):
    """SIGKILL to the sweep alone (not its process group), at a random moment while trials run:
    its workers die with it; --resume removes the temporaries left behind and completes the
    sweep, every trial recorded once with all its frames."""
    seed = random.randrange(2 ** 32)
    delay = random.Random(seed).uniform(0.0, 2.0)
    path = _write(tmp_path, trials=300, frames=1)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "fluidsim", "sweep", str(path), "--out", str(out), "--no-progress",
                             "--workers", "2"], cwd=ROOT, env=worker_env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (out / "runs.csv").is_file():
        time.sleep(0.02)
    time.sleep(delay)
    workers = _children(proc.pid)
    assert proc.poll() is None, f"seed {seed}: the sweep ended before the kill"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert workers, f"seed {seed}: the sweep had no worker to kill"
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(pid) for pid in workers):
        time.sleep(0.05)
    assert not any(_alive(pid) for pid in workers), f"seed {seed}: a worker outlived its parent"
    resumed = invoke("sweep", "--resume", out, "--no-progress", "--workers", "2")
    assert resumed.exit_code == 0, (seed, resumed.output)
    assert _pairs(out) == [("w", t) for t in range(1, 301)], f"seed {seed}"
    frames = pd.read_csv(out / "frames.csv")
    assert len(frames) == 300 and not frames.duplicated(["run", "trial", "frame"]).any(), f"seed {seed}"
    assert not (out / ".scratch").exists() and not list(out.glob(".*.tmp"))


def test_a_worker_that_dies_between_trials_loses_no_trial(tmp_path):
    """A reused worker killed while idle, between two trials: the next trial is not blamed (it
    goes to a new worker, once) and ends ok; a numba listener is not left behind per trial."""
    pool = WorkerPool(1)
    config = validate(OFF)
    run = pool.run([(config, t) for t in (1, 2, 3)], False, lambda *a: None, tmp_path / "scratch")
    first = next(run)
    for pid in pool.pids():
        os.kill(pid, signal.SIGKILL)
    rest = list(run)
    assert [o["result"]["status"] for _, _, o in [first, *rest]] == ["ok"] * 3
    assert pool.started["reused"] == 2


def test_k_trials_of_t_threads_need_k_t_plus_one_cores():
    assert perturbation(2, 5, threads=2) == "" and "2 trials of 2 threads each" in perturbation(2, 4, threads=2)


def test_a_run_of_several_trials_registers_no_listener_it_leaves(tmp_path):
    from numba.core import event

    from fluidsim.runner.frames import run_trial

    before = {kind: len(found) for kind, found in event._registered.items()}
    for trial in (1, 2):
        run_trial(validate({**OFF, "jit": "warm", "frames": 1}), trial, 1)
    after = {kind: len(found) for kind, found in event._registered.items()}
    assert {kind: count - before.get(kind, 0) for kind, count in after.items()} == dict.fromkeys(after, 0)
