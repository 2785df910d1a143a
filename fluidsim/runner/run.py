"""``fluidsim run``: T trials of one configuration, each in a fresh process.

The parent process never imports numba: it validates, spawns one worker per trial with the
JIT mode's environment, streams the worker's frame count into a progress bar, and appends
each finished trial to the results folder.
"""
from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import threading
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from ..config import RunConfig
from ..results import ResultsFolder
from .timing import fresh_cache_dir, jit_environment, persistent_cache_dir


@dataclass
class TrialOutcome:
    result: dict
    returncode: int
    stderr: str


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def resolved_threads(config: RunConfig) -> int:
    return config.threads or os.cpu_count() or 1


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _git_commit() -> str:
    try:
        here = Path(__file__).resolve().parent
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return out.stdout.strip() + ("-dirty" if dirty else "") if out.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        return ""


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return ""


def environment() -> dict:
    """The machine and versions a run used (recorded in meta.json)."""
    from ..kernels.flags import CACHE_TAG, JIT_FLAGS, PARALLEL_FLAGS

    return {
        "fluidsim": _version("fluidsim"), "python": platform.python_version(), "numpy": _version("numpy"),
        "numba": _version("numba"), "llvmlite": _version("llvmlite"), "git_commit": _git_commit(),
        "platform": platform.platform(), "cpu_model": _cpu_model(), "cpu_count": os.cpu_count(),
        "jit_flags": JIT_FLAGS, "parallel_jit_flags": PARALLEL_FLAGS, "kernel_cache_tag": CACHE_TAG,
    }


def execute_trial(config: RunConfig, trial: int, threads: int, cache_dir: str | Path | None,
                  state_path: Path | None = None, on_frame=None, jit: str | None = None) -> TrialOutcome:
    """Run one trial in a fresh ``python -m fluidsim.runner.worker`` process."""
    with tempfile.TemporaryDirectory(prefix="fluidsim-trial-") as tmp:
        spec_path, out_path = Path(tmp) / "spec.json", Path(tmp) / "result.json"
        spec = {"config": config.model_dump(mode="json"), "trial": trial, "threads": threads,
                "state_path": str(state_path) if state_path else None}
        spec_path.write_text(json.dumps(spec))
        env = jit_environment(jit or config.jit, threads, cache_dir)
        proc = subprocess.Popen([sys.executable, "-m", "fluidsim.runner.worker", str(spec_path), str(out_path)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        stderr_chunks: list[str] = []
        reader = threading.Thread(target=lambda: stderr_chunks.append(proc.stderr.read()), daemon=True)
        reader.start()
        for line in proc.stdout:
            if line.startswith("frame ") and on_frame is not None:
                on_frame(int(line.split()[1]))
        proc.wait()
        reader.join()
        stderr = "".join(stderr_chunks)
        if out_path.exists():
            result = json.loads(out_path.read_text())
        else:
            last = stderr.strip().splitlines()[-1] if stderr.strip() else ""
            result = {"frames": [], "status": f"error: trial process exited with code {proc.returncode}"
                      + (f" ({last})" if last else ""), "stages": []}
        return TrialOutcome(result, proc.returncode, stderr)


def prime_cache(config: RunConfig, threads: int, cache_dir: Path) -> TrialOutcome:
    """Fill the persistent cache with every kernel of ``config`` (a one-frame run at 4x4)."""
    tiny = config.model_copy(update={"n": 16, "frames": 1, "trials": 1, "jit": "cold"})
    return execute_trial(tiny, 0, threads, cache_dir, jit="cold")


def run_config(config: RunConfig, out_dir: Path, save_state: bool = False, progress: bool = True,
               config_path: str | None = None, console=None) -> int:
    """Run every trial of ``config`` into ``out_dir``; 0 if all trials ended ok, else 1."""
    from .frames import TrialResult, summarize

    threads = resolved_threads(config)
    folder = ResultsFolder.create(out_dir)
    meta = {"config": config.model_dump(mode="json"), "config_path": config_path, "threads": threads,
            **environment(), "start": _now(), "end": None, "status": "running", "stages": None}
    folder.write_meta(meta)
    cache_state = "empty (fresh folder per trial)" if config.jit in ("cold", "warm") else "none (JIT off)"
    persistent = None
    if config.jit == "cached":
        persistent = persistent_cache_dir()
        persistent.mkdir(parents=True, exist_ok=True)
        primed = prime_cache(config, threads, persistent)
        cache_state = f"primed ({persistent})" if primed.result.get("status") == "ok" else "priming failed"
    meta["numba_cache"] = cache_state

    statuses: list[str] = []
    bar = _progress(progress, console)
    try:
        with bar:
            trials_task = bar.add_task(f"{config.name}: trials", total=config.trials)
            frames_task = bar.add_task("frames", total=config.frames)
            for trial in range(1, config.trials + 1):
                bar.reset(frames_task, total=config.frames, description=f"trial {trial}/{config.trials}: frames")
                cache_dir = persistent if persistent else (fresh_cache_dir() if config.jit != "off" else None)
                try:
                    outcome = execute_trial(
                        config, trial, threads, cache_dir,
                        state_path=folder.state_path(config.name, trial) if save_state else None,
                        on_frame=lambda k: bar.update(frames_task, completed=k))
                finally:
                    if cache_dir is not None and persistent is None:
                        shutil.rmtree(cache_dir, ignore_errors=True)
                result = TrialResult(**outcome.result)
                meta["stages"] = meta["stages"] or result.stages
                meta["threading_layer"] = result.threading_layer or meta.get("threading_layer", "")
                folder.append_trial(result.frames, summarize(config, trial, threads, result))
                statuses.append(result.status)
                if result.status != "ok" and outcome.stderr.strip() and console is not None:
                    console.print(f"[red]trial {trial}: {result.status}[/red]")
                bar.update(trials_task, advance=1)
        meta["status"] = "ok" if all(s == "ok" for s in statuses) else "failed"
    except KeyboardInterrupt:
        meta["status"] = f"interrupted after {len(statuses)} of {config.trials} trials"
        raise
    finally:
        meta["end"] = _now()
        folder.write_meta(meta)
    return 0 if meta["status"] == "ok" else 1


def _progress(enabled: bool, console):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    TimeRemainingColumn(), console=console, disable=not enabled, transient=False)
