"""One trial in a fresh process, and what a results folder records about the machine.

The parent process never imports numba: it spawns one worker process per trial with the JIT
mode's environment and streams the worker's frame count to a callback. ``runner.sweep`` plans
the trials and appends each finished one to the results folder.
"""
from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from ..config import RunConfig
from ..cpus import cpu_model
from ..diskfull import full_as, full_error_of
from .timing import cache_tag, fresh_cache_dir, jit_environment, persistent_cache_dir
from .parent import PARENT_ENV


@dataclass
class TrialOutcome:
    result: dict
    returncode: int
    stderr: str


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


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
    from ..cpus import usable_cpus
    from ..kernels.flags import JIT_FLAGS, PARALLEL_FLAGS
    from ..plugins import provenance

    return {
        "fluidsim": _version("fluidsim-frames") or _version("fluidsim"), "python": platform.python_version(), "numpy": _version("numpy"),
        "numba": _version("numba"), "llvmlite": _version("llvmlite"), "git_commit": _git_commit(),
        "platform": platform.platform(), "cpu_model": cpu_model(), "cpu_count": os.cpu_count(),
        "usable_cpus": usable_cpus()[0],
        "jit_flags": JIT_FLAGS, "parallel_jit_flags": PARALLEL_FLAGS, "kernel_cache_tag": cache_tag(),
        "plugins": provenance(),
    }


def trial_dir(scratch: str | Path | None):
    """A temporary folder for one trial's files, under ``scratch`` (a results folder's, which
    ``--resume`` clears after a crash) or the system's; a full disk raises DiskFull."""
    with full_as(scratch or tempfile.gettempdir()):
        if scratch is not None:
            Path(scratch).mkdir(parents=True, exist_ok=True)
        return tempfile.TemporaryDirectory(prefix="fluidsim-trial-", dir=scratch)


def write_spec(path: Path, spec: dict) -> None:
    """A trial's spec file (DiskFull where the disk is full)."""
    with full_as(path):
        path.write_text(json.dumps(spec))


def trial_environment(jit: str, threads: int, cache_dir: str | Path | None) -> dict[str, str]:
    """A trial process's environment: the JIT mode's, and this process as the parent it dies with."""
    env = jit_environment(jit, threads, cache_dir)
    env[PARENT_ENV] = str(os.getpid())
    return env


def execute_trial(config: RunConfig, trial: int, threads: int, cache_dir: str | Path | None,
                  state_path: Path | None = None, on_frame=None, jit: str | None = None,
                  restart_path: str | None = None, vtk_dir: str | None = None,
                  scratch: str | Path | None = None, slots: int = 1) -> TrialOutcome:
    """Run one trial in a fresh ``python -m fluidsim.runner.worker`` process (its files in a
    temporary folder under ``scratch``; ``slots``: the trials this machine runs at once, which
    share its cores); DiskFull where it, or this process, found no space."""
    with trial_dir(scratch) as tmp:
        spec_path, out_path = Path(tmp) / "spec.json", Path(tmp) / "result.json"
        spec = {"config": config.model_dump(mode="json"), "trial": trial, "threads": threads, "slots": slots,
                "state_path": str(state_path) if state_path else None, "restart_path": restart_path,
                "vtk_dir": vtk_dir}
        write_spec(spec_path, spec)
        env = trial_environment(jit or config.jit, threads, cache_dir)
        proc = subprocess.Popen([sys.executable, "-m", "fluidsim.runner.worker", str(spec_path), str(out_path)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        stderr_chunks: list[str] = []
        reader = threading.Thread(target=lambda: stderr_chunks.append(proc.stderr.read()), daemon=True)
        reader.start()
        expired = threading.Event()

        def expire():
            expired.set()
            proc.kill()

        watchdog = threading.Timer(config.timeout_s, expire) if config.timeout_s else None
        if watchdog is not None:
            watchdog.daemon = True
            watchdog.start()
        full = None
        try:
            for line in proc.stdout:
                if line.startswith("frame ") and on_frame is not None and line[6:].strip().isdigit():
                    on_frame(int(line[6:]))
                elif line.startswith("full "):
                    full = line[5:].rstrip("\n")
            proc.wait()
        except BaseException:  # Ctrl-C (KeyboardInterrupt) or any error here: the trial process goes too,
            proc.kill()        # also where no terminal sent it the signal (a notebook, a script's caller)
            proc.wait()
            raise
        finally:
            if watchdog is not None:
                watchdog.cancel()
        reader.join()
        stderr = "".join(stderr_chunks)
        if full is not None:
            raise full_error_of(full)
        return TrialOutcome(read_result(out_path, stderr, proc.returncode, expired.is_set(), config), proc.returncode,
                            stderr)


def read_result(out_path: Path, stderr: str, returncode: int | None, expired: bool, config: RunConfig) -> dict:
    """What a trial process left: its result file, or a status saying why there is none."""
    if expired:
        return {"frames": [], "status": f"timed out after {config.timeout_s:g} s", "stages": []}
    if out_path.exists():
        return json.loads(out_path.read_text())
    last = stderr.strip().splitlines()[-1] if stderr.strip() else ""
    return {"frames": [], "status": f"error: trial process exited with code {returncode}"
            + (f" ({last})" if last else ""), "stages": []}


def prime_cache(config: RunConfig, threads: int, cache_dir: Path, scratch: str | Path | None = None) -> TrialOutcome:
    """Fill the persistent cache with every kernel of ``config``: a one-frame run on the warm-up's
    tiny scene (prime_config) whose ``warm`` pre-compilation also reaches the code paths a tiny
    frame does not (adaptation)."""
    tiny = prime_config(config)
    return execute_trial(tiny, 0, threads, cache_dir, jit="warm", scratch=scratch)


def prime_config(config: RunConfig) -> RunConfig:
    """The one-frame ``warm`` run on the warm-up's tiny scene (registry.warm_size: 4 x 4, or what
    the algorithm's spec asks for, such as 4 x 4 blocks of block leaves) that primes ``config``'s
    kernels."""
    from ..registry import warm_size

    n = warm_size(config.algorithm, config.solver_params())
    return config.model_copy(update={"n": n, "frames": 1, "trials": 1, "jit": "warm"})


_PRIMED: set[tuple[str, str]] = set()
"""(cache folder, kernel key) already primed by this process (a dask worker keeps it)."""


def _kernel_key(config: RunConfig) -> str:
    """What decides which kernels a config compiles: everything but size, length, seed and name."""
    data = config.model_dump(mode="json")
    for key in ("name", "n", "frames", "trials", "seed", "jit", "sweep", "timeout_s", "compile", "compile_workers"):
        data.pop(key, None)
    return json.dumps(data, sort_keys=True)


def _prime(config: RunConfig, threads: int, cache_dir: Path, scratch: str | Path | None = None) -> str:
    """Prime ``cache_dir`` with ``config``'s kernels (prime_cache) and, where that went ok, mark
    its kernel set primed for this process; returns the priming's status. A failed priming is
    said on stderr (and as meta.json's numba_cache), since its cached trials then compile as
    they go, in their frames."""
    status = prime_cache(config, threads, cache_dir, scratch).result.get("status", "error: no status")
    if status == "ok":
        _PRIMED.add((str(cache_dir), _kernel_key(config)))
    else:
        print(f"fluidsim: warning: priming the kernel cache for {config.name} ({config.algorithm}) failed: {status}; "
              "its jit: cached trials compile in their frames", file=sys.stderr)
    return status


def kernel_sets(points) -> list[RunConfig]:
    """One config per set of kernels ``points`` compile (``_kernel_key``), JIT-off points left out."""
    found: dict[str, RunConfig] = {}
    for config in points:
        if config.jit != "off":
            found.setdefault(_kernel_key(config), config)
    return list(found.values())


def warm_cache(points, progress: bool = False, console=None) -> list[dict]:
    """``fluidsim warmup``: compile every kernel set of ``points`` into the persistent cache that
    ``jit: cached`` trials load (persistent_cache_dir()), each in a fresh process (a one-frame
    warm run on the warm-up's tiny scene: prime_cache); a kernel set already there loads
    instead of compiling. Returns a row per kernel set: its first config's name and algorithm,
    seconds, status."""
    import time

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from ..cpus import resolve_threads

    cache_dir = persistent_cache_dir()
    with full_as(cache_dir):
        cache_dir.mkdir(parents=True, exist_ok=True)
    sets = kernel_sets(points)
    rows = []
    bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                   console=console, disable=not progress or console is None, transient=False)
    with bar:
        task = bar.add_task("warmup: kernel sets", total=len(sets))
        for config in sets:
            bar.update(task, description=f"warmup: {config.name}")
            start = time.perf_counter()
            status = _prime(config, resolve_threads(config.threads)[0], cache_dir)
            rows.append({"config": config.name, "algorithm": config.algorithm, "seconds": time.perf_counter() - start,
                         "status": status, "cache": str(cache_dir)})
            bar.advance(task)
    return rows


def trial_setup(config: RunConfig, slots: int = 1, scratch: str | Path | None = None):
    """What a trial's process is started with: (threads, why, cache folder, a fresh folder to
    remove after, what the cache holds). ``jit: cold``/``warm`` get an empty folder (under
    ``scratch`` where given), ``cached`` the persistent cache, primed once per kernel set and
    process."""
    from ..cpus import resolve_threads

    threads, threads_why = resolve_threads(config.threads, slots)
    fresh, cache_note = None, "none (JIT off)"
    if config.jit == "cached":
        cache_dir = persistent_cache_dir()
        cache_dir.mkdir(parents=True, exist_ok=True)
        key = (str(cache_dir), _kernel_key(config))
        if key not in _PRIMED:
            _prime(config, threads, cache_dir, scratch)
        cache_note = f"primed ({cache_dir})" if key in _PRIMED else "priming failed"
    elif config.jit == "off":
        cache_dir = None
    else:
        cache_dir = fresh = fresh_cache_dir(scratch)
        cache_note = "empty (fresh folder per trial)"
    return threads, threads_why, cache_dir, fresh, cache_note


def outcome(result: dict, returncode: int | None, stderr: str, threads: int, threads_why: str, cache_note: str,
            state: bytes | None) -> dict:
    """A finished trial as executors hand it to the sweep: plain, picklable data."""
    return {"result": result, "returncode": returncode, "stderr": stderr[-4000:],
            "threads": threads, "threads_why": threads_why, "host": socket.gethostname(),
            "machine": f"{cpu_model()} ({os.cpu_count()} CPUs, {platform.system()} {platform.machine()})",
            "numba_cache": cache_note, "state": state}


def trial_task(config_json: dict, trial: int, want_state: bool = False, slots: int = 1, on_frame=None,
               restart_path: str | None = None, vtk_dir: str | None = None,
               scratch: str | Path | None = None) -> dict:
    """One trial, wherever it runs (this process, or a dask worker): its cache, process and result.

    ``slots`` is how many trials this machine runs at once; numba threads default to the cores
    divided among them (``trial_setup``). Returns plain data (picklable): the worker's result, its
    host and threads, and the final state's bytes if asked.
    """
    from ..config import validate

    config = validate(config_json)
    threads, threads_why, cache_dir, fresh, cache_note = trial_setup(config, slots, scratch)
    try:
        with trial_dir(scratch) as tmp:
            state_path = Path(tmp) / "state.npz" if want_state else None
            done = execute_trial(config, trial, threads, cache_dir, state_path=state_path, on_frame=on_frame,
                                 restart_path=restart_path, vtk_dir=vtk_dir, scratch=scratch, slots=slots)
            state = state_path.read_bytes() if state_path is not None and state_path.exists() else None
    finally:
        if fresh is not None:
            shutil.rmtree(fresh, ignore_errors=True)
    return outcome(done.result, done.returncode, done.stderr, threads, threads_why, cache_note, state)
