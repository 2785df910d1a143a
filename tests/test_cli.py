"""The CLI's contracts: results files and columns, JIT modes, exit codes, one-line errors."""
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from fluidsim.config import validate
from fluidsim.results import FRAME_COLUMNS, load_state

from .conftest import ROOT
from .helpers import BASE, invoke, write_config

STAGES = ["diffuse_velocity", "project", "advect_velocity", "reproject", "diffuse_density", "advect_density"]


def test_out_folder_that_holds_files_is_refused(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    result = invoke("run", write_config(tmp_path), "--out", out, "--no-progress")
    assert result.exit_code == 2 and "--out" in result.stderr
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]


# -- end to end ---------------------------------------------------------------------------
def test_run_writes_the_contracted_files_and_columns(cold_run):
    assert {p.name for p in cold_run.iterdir()} == {"meta.json", "frames.csv", "runs.csv", "state"}
    header = (cold_run / "frames.csv").read_text().splitlines()[0].split(",")
    stage_columns = [f"{s}_ns" for s in STAGES]
    assert header[:len(FRAME_COLUMNS)] == list(FRAME_COLUMNS)
    assert header[len(FRAME_COLUMNS):len(FRAME_COLUMNS) + len(STAGES)] == stage_columns
    assert {"mass", "max_divergence", "kinetic_energy"} <= set(header)
    frames = pd.read_csv(cold_run / "frames.csv")
    assert list(frames["frame"]) == [1, 2, 3, 1, 2, 3] and list(frames["trial"]) == [1, 1, 1, 2, 2, 2]
    assert (frames["parcels"] == 256).all() and (frames["status"] == "ok").all()
    assert (frames["time_ns"] >= frames[stage_columns].sum(axis=1)).all()
    meta = json.loads((cold_run / "meta.json").read_text())
    assert meta["stages"] == {"tiny": STAGES} and meta["status"] == "ok" and meta["config"]["n"] == 256
    assert meta["plan"] == [["tiny", 1], ["tiny", 2]] and meta["kind"] == "run"
    assert {"numba", "numpy", "python", "cpu_model", "cpu_count", "threads", "start", "end", "git_commit"} <= set(meta)


def test_each_cold_trial_compiles_in_a_fresh_process(cold_run):
    frames = pd.read_csv(cold_run / "frames.csv")
    first = frames[frames["frame"] == 1]
    later = frames[frames["frame"] > 1]
    assert first["warmup"].all() and (first["compile_ns"] > 0).all()  # both trials compiled: fresh processes
    assert (first["compile_ns"] <= first["jit_ns"]).all() and (first["jit_ns"] <= first["time_ns"]).all()
    assert not later["warmup"].any() and (later["compile_ns"] == 0).all()


def test_runs_csv_statistics_equal_those_recomputed_from_frames(cold_run):
    frames = pd.read_csv(cold_run / "frames.csv")
    runs = pd.read_csv(cold_run / "runs.csv")
    for trial, group in frames.groupby("trial"):
        row = runs[runs["trial"] == trial].iloc[0]
        ms = group["time_ns"] / 1e6
        assert row["mean_ms"] == pytest.approx(ms.mean()) and row["median_ms"] == pytest.approx(ms.median())
        assert row["steady_mean_ms"] == pytest.approx(ms[~group["warmup"]].mean())
        assert row["first_frame_ms"] == pytest.approx(ms.iloc[0])
        assert row["compile_ms"] == pytest.approx(group["compile_ns"].sum() / 1e6)
        assert row["status"] == "ok" and row["state_bytes"] == (6 + 2) * 18 * 18 * 8  # + warm-started pressures


def test_saved_state_equals_the_same_frames_run_in_process(cold_run):
    from fluidsim.runner.frames import build_solver

    config = validate(BASE)
    solver = build_solver(config, threads=1)
    for _ in range(config.frames):
        solver.step(config.dt)
    for trial in (1, 2):
        state = load_state(cold_run / "state" / f"tiny-trial{trial}.npz")
        assert set(state) == {"density", "u", "v"}
        for key, value in solver.export().items():
            assert state[key].shape == (16, 16) and np.array_equal(state[key], value)


@pytest.mark.parametrize("jit", ["cached", "warm", "off"])
def test_jit_modes(jit, tmp_path, monkeypatch):
    monkeypatch.setenv("FLUIDSIM_CACHE_DIR", str(tmp_path / "cache"))
    n = 16 if jit == "off" else 256
    out = tmp_path / "out"
    result = invoke("run", write_config(tmp_path, jit=jit, n=n, trials=1), "--out", out, "--no-progress")
    assert result.exit_code == 0, result.output
    frames = pd.read_csv(out / "frames.csv")
    assert (frames["compile_ns"] == 0).all()  # cached loads, warm compiled before frame 1, off never compiles
    if jit == "cached":
        assert frames["warmup"].iloc[0] and frames["jit_ns"].iloc[0] > 0  # frame 1 paid cache loading
        assert "primed" in json.loads((out / "meta.json").read_text())["numba_cache"]["tiny"]
    else:
        assert not frames["warmup"].any() and (frames["jit_ns"] == 0).all()


def test_a_trial_that_blows_up_stops_with_its_frame_and_exit_1(tmp_path):
    out = tmp_path / "out"
    path = write_config(tmp_path, trials=1, frames=5, solver={"dtype": "float32"},
                        scene_params={"velocity": [-3e38, 3e38]})  # central differences overflow float32
    result = invoke("run", path, "--out", out, "--no-progress")
    assert result.exit_code == 1
    runs = pd.read_csv(out / "runs.csv")
    assert runs["status"].iloc[0].startswith("unstable at frame 1")
    frames = pd.read_csv(out / "frames.csv")
    assert list(frames["status"]) == ["unstable"]


def test_console_script_help_is_quick_and_imports_no_numba():
    code = "import sys; from fluidsim.cli import app; import fluidsim.config; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("algorithm", ["sph-brute", "sph-grid"])
def test_sph_runs_end_to_end_with_its_stages_and_diagnostics(algorithm, tmp_path):
    out = tmp_path / "out"
    path = write_config(tmp_path, algorithm=algorithm, n=300, trials=1, dt=1e-4, solver={"substeps": 1})
    result = invoke("run", path, "--out", out, "--save-state", "--no-progress")
    assert result.exit_code == 0, result.output
    frames = pd.read_csv(out / "frames.csv")
    header = list(frames.columns)
    stages = ["neighbours_ns", "density_ns", "forces_ns", "integrate_ns"]
    assert header[len(FRAME_COLUMNS):len(FRAME_COLUMNS) + 4] == stages
    assert {"kinetic_energy", "max_density_error", "mean_density_error", "mean_neighbours", "outside",
            "dt_limit"} <= set(header)
    assert (frames["outside"] == 0).all() and (frames["parcels"] == 300).all()
    state = load_state(out / "state" / "tiny-trial1.npz")
    assert set(state) == {"x", "y", "vx", "vy", "rho"} and state["x"].shape == (300,)


def test_a_second_sweep_into_a_folder_with_results_is_one_line(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "runs.csv").write_text("run,trial\n")
    result = invoke("sweep", write_config(tmp_path, sweep={"n": [256]}), "--out", out, "--no-progress")
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert len(result.stderr.strip().splitlines()) == 1 and "already" in result.stderr


def test_a_trial_past_its_timeout_is_killed_and_the_sweep_goes_on(tmp_path):
    """timeout_s 0.5 against a cold trial that compiles for seconds: killed and recorded; the next
    point runs; exit 1. Output to a file (not a terminal): one plain line per finished trial."""
    out = tmp_path / "out"
    config = write_config(tmp_path, trials=1, threads=1, sweep={"timeout_s": [0.5, 600]})
    result = invoke("sweep", config, "--out", out)
    assert result.exit_code == 1, result.output
    runs = pd.read_csv(out / "runs.csv")
    assert list(runs["status"]) == ["timed out after 0.5 s", "ok"]
    lines = [line for line in result.output.splitlines() if line.startswith("[")]
    assert lines[0].startswith("[1/2] tiny-timeout_s0.5 trial 1: timed out after 0.5 s, no steady frame; elapsed ")
    assert lines[1].startswith("[2/2] tiny-timeout_s600 trial 1: ok, steady ") and "ETA 0m00s" in lines[1]
    meta = json.loads((out / "meta.json").read_text())
    assert meta["threads_why"]["tiny-timeout_s600"] == "set in the config"


@pytest.mark.slow
def test_a_plain_install_ships_the_configs_under_its_own_name(tmp_path):
    """A wheel (not an editable install) holds configs/ as fluidsim.configs and the distribution's
    own name; installed outside any clone, `fluidsim sweep` finds the essay's config."""
    import zipfile

    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", str(tmp_path / "wheel"),
                    str(ROOT)], check=True, capture_output=True)
    wheel, = (tmp_path / "wheel").glob("*.whl")
    assert wheel.name.startswith("fluidsim_frames-")
    names = zipfile.ZipFile(wheel).namelist()
    assert {f"fluidsim/configs/{p.name}" for p in (ROOT / "configs").glob("*.yaml")} <= set(names)
    target = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(target)
    env = {**__import__("os").environ, "PYTHONPATH": str(target)}
    done = subprocess.run([sys.executable, "-m", "fluidsim", "sweep", "--dry-run"], cwd=tmp_path, env=env,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "essay-eulerian-n1024: eulerian n=1024" in done.stdout and "20 point(s), 60 trial(s)" in done.stdout


PARENT = """
import sys
from fluidsim.cli import app
for args in (["run", sys.argv[1], "--out", sys.argv[2] + "/run", "--no-progress"],
             ["sweep", sys.argv[1], "--out", sys.argv[2] + "/sweep", "--no-progress", "--set", "n=64"],
             ["report", sys.argv[2] + "/sweep"]):
    try:
        app(args, standalone_mode=False)
    except SystemExit as exc:
        assert not exc.code, (args, exc.code)
print("numba imported" if "numba" in sys.modules else "no numba")
"""


def test_the_parent_of_run_sweep_and_report_never_imports_numba(tmp_path, worker_env):
    """Trials compile in their own processes: the process that plans, runs and reports them
    imports no numba (so it starts fast and holds no LLVM)."""
    config = write_config(tmp_path, trials=1, frames=2, threads=1, jit="cached")
    done = subprocess.run([sys.executable, "-c", PARENT, str(config), str(tmp_path / "out")], env=worker_env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "no numba", done.stdout
