"""Sweeps of thousands of trials: reused worker processes (``fluidsim sweep --workers K``).

Issue 29's targets, on 2 cores: 1,000 warm trials of a 16-cell config with ``--workers 2`` in at
most 90 s (about two hours with a fresh process per trial); a reused worker's per-trial overhead
at most 50 ms, measured beside a fresh process's; the same sweep killed with SIGKILL at a random
moment and resumed: 1,000 trials, none lost, none recorded twice. And recording a trial costs
time in its own rows, not in the folder's.

Every sweep runs as a user runs it: ``python -m fluidsim sweep CONFIG --out DIR --no-progress``,
timed from outside (wall clock, process start to exit). Overhead per trial is the wall time a
trial adds to a sweep less the time spent in its frames (runs.csv: the frames' times and the
warm-up's compile): for reused workers the slope between a 1-trial and an N-trial sweep with
``--workers 1``; for fresh processes the slope between 1 and F trials, serial.
Writes benchmarks/out/workers.{csv,md}.

    python benchmarks/bench_workers.py [--trials 1000] [--rounds 3]
"""
from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import HERE, OUT, markdown_table, write_tables

import pandas as pd  # noqa: E402

ROOT = HERE.parent
CONFIG = {"name": "w", "algorithm": "eulerian", "scene": "random", "n": 16, "frames": 10, "dt": 0.1, "seed": 0,
          "jit": "warm", "threads": 1}


def sweep(folder: Path, trials: int, *args: str, resume: bool = False) -> tuple[float, Path]:
    """Wall seconds of one sweep of ``trials`` warm trials, and its results folder."""
    out = folder / f"out-{trials}-{'-'.join(args) or 'serial'}-{time.monotonic_ns()}"
    config = folder / f"w{trials}.yaml"
    config.write_text(json.dumps({**CONFIG, "trials": trials}))  # JSON is YAML
    command = [sys.executable, "-m", "fluidsim", "sweep", str(config), "--out", str(out), "--no-progress", *args]
    start = time.perf_counter()
    subprocess.run(command, cwd=ROOT, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start, out


def in_frames_s(out: Path) -> float:
    """Seconds the trials spent in their frames and their warm-up compile (runs.csv)."""
    runs = pd.read_csv(out / "runs.csv")
    return float((runs["mean_ms"] * runs["frames_run"] + runs["warm_jit_ms"]).sum() / 1e3)


def overhead_ms(folder: Path, many: int, *args: str) -> tuple[float, float]:
    """(wall ms a trial adds, of which outside its frames) between a 1-trial and a ``many``-trial sweep."""
    one_s, one = sweep(folder, 1, *args)
    many_s, more = sweep(folder, many, *args)
    per = (many_s - one_s) / (many - 1)
    inside = (in_frames_s(more) - in_frames_s(one)) / (many - 1)
    return per * 1e3, (per - inside) * 1e3


def killed_and_resumed(folder: Path, trials: int, seed: int) -> dict:
    """A --workers 2 sweep SIGKILLed at a random moment, then resumed: what it kept."""
    config = folder / "killed.yaml"
    config.write_text(json.dumps({**CONFIG, "trials": trials}))
    out = folder / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "fluidsim", "sweep", str(config), "--out", str(out),
                             "--no-progress", "--workers", "2"], cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    while not (out / "runs.csv").is_file():
        time.sleep(0.01)
    time.sleep(random.Random(seed).uniform(0.0, 8.0))
    running = proc.poll() is None
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    kept = len(pd.read_csv(out / "runs.csv"))
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "fluidsim", "sweep", "--resume", str(out), "--no-progress", "--workers", "2"],
                   cwd=ROOT, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    resume_s = time.perf_counter() - start
    runs = pd.read_csv(out / "runs.csv")
    frames = pd.read_csv(out / "frames.csv")
    pairs = list(zip(runs["run"], runs["trial"]))
    return {"seed": seed, "killed while running": running, "trials kept at the kill": kept,
            "resume s": resume_s, "trials after resume": len(pairs), "distinct": len(set(pairs)),
            "lost": trials - len(set(pairs)), "recorded twice": len(pairs) - len(set(pairs)),
            "frame rows": len(frames), "duplicate frame rows": int(frames.duplicated(["run", "trial", "frame"]).sum()),
            "temporaries left": int((out / ".scratch").exists()) + len(list(out.glob(".*.tmp")))}


def recording_ms(trials_before: int, repeats: int = 50, whole: bool = False) -> float:
    """Median ms of recording one 10-frame trial into a folder that already holds ``trials_before``;
    ``whole``: each file rewritten whole, as every trial was recorded before appending."""
    from fluidsim.results import ResultsFolder

    rows = lambda t: [{"run": "w", "algorithm": "eulerian", "scene": "random", "n": 16, "trial": t, "frame": f,  # noqa: E731
                       "time_ns": 1000 + f, "compile_ns": 0, "jit_ns": 0, "warmup": False, "parcels": 16,
                       "status": "ok", "mass": 1.0 + f / 7, "kinetic_energy": 0.5} for f in range(1, 11)]
    with tempfile.TemporaryDirectory() as tmp:
        folder = ResultsFolder.create(Path(tmp) / "r")
        for t in range(1, trials_before + 1):
            folder.append_trial(rows(t), {"run": "w", "trial": t, "status": "ok", "frames_run": 10})
        times = []
        for t in range(trials_before + 1, trials_before + 1 + repeats):
            if whole:
                folder._written.clear()  # no columns known: every file rewritten whole
            start = time.perf_counter()
            folder.append_trial(rows(t), {"run": "w", "trial": t, "status": "ok", "frames_run": 10})
            times.append(time.perf_counter() - start)
        folder.release()
    return statistics.median(times) * 1e3


def main(_cc: str = "cc", trials: int = 1000, rounds: int = 3) -> int:
    from fluidsim.cpus import cpu_model

    cpu = f"{cpu_model()}, {os.cpu_count()} CPUs"
    folder = Path(tempfile.mkdtemp(prefix="fluidsim-bench-workers-"))
    rows, notes = [], []
    try:
        walls = [sweep(folder, trials, "--workers", "2")[0] for _ in range(rounds)]
        reused = [overhead_ms(folder, 201, "--workers", "1") for _ in range(rounds)]
        fresh = [overhead_ms(folder, 5) for _ in range(rounds)]
        rows.append({"measure": f"{trials} warm trials, --workers 2 (s)", "median": statistics.median(walls),
                     "target": 90.0, "runs": ", ".join(f"{w:.1f}" for w in walls)})
        rows.append({"measure": f"{trials} warm trials, a fresh process each (s, from 5 trials)",
                     "median": statistics.median(f[0] for f in fresh) * trials / 1e3, "target": "",
                     "runs": ", ".join(f"{f[0] / 1e3:.2f} s a trial" for f in fresh)})
        rows.append({"measure": "per-trial overhead, reused worker (ms)", "median": statistics.median(r[1] for r in reused),
                     "target": 50.0, "runs": ", ".join(f"{r[1]:.1f}" for r in reused)})
        rows.append({"measure": "per-trial overhead, fresh process (ms)", "median": statistics.median(f[1] for f in fresh),
                     "target": "", "runs": ", ".join(f"{f[1]:.0f}" for f in fresh)})
        rows.append({"measure": "recording a 10-frame trial, folder of 10 trials (ms)", "median": recording_ms(10),
                     "target": "", "runs": ""})
        rows.append({"measure": f"recording a 10-frame trial, folder of {trials} trials (ms)",
                     "median": recording_ms(trials), "target": "", "runs": ""})
        rows.append({"measure": f"the same, each file rewritten whole (as before appending) (ms)",
                     "median": recording_ms(trials, whole=True), "target": "", "runs": ""})
        kill = killed_and_resumed(folder, trials, seed=random.randrange(2 ** 32))
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    ok = (rows[0]["median"] <= 90.0 and rows[2]["median"] <= 50.0 and kill["lost"] == 0
          and kill["recorded twice"] == 0 and kill["duplicate frame rows"] == 0 and kill["temporaries left"] == 0)
    notes.append(f"{cpu}; 16-cell eulerian (4x4), 10 frames, jit warm, 1 thread a trial; medians of {rounds} runs")
    notes.append("overhead: the wall time a trial adds to a sweep, less its frames' and warm-up's time (runs.csv)")
    text = "\n\n".join(["### Reused workers", markdown_table(rows, ["measure", "median", "target", "runs"]),
                        "### Killed with SIGKILL at a random moment, then resumed", markdown_table([kill], list(kill)),
                        "\n".join(f"- {n}" for n in notes), f"targets met: {ok}"])
    OUT.mkdir(exist_ok=True)
    (OUT / "workers.md").write_text(text + "\n")
    write_tables({"workers": rows, "workers_killed": [kill]})
    print(text)
    return 0 if ok else 1


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    sys.exit(main(trials=args.trials, rounds=args.rounds))
