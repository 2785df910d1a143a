"""Executors: where a plan's trials run. ``local``: one after another on this machine, each in a
fresh process, frames streamed (or K at once in reused workers, ``--workers K``); ``dask``: one task per trial on a dask.distributed cluster.
Neither imports numba: trials run in worker processes."""
from __future__ import annotations

import uuid
from typing import Any

from ..diskfull import DiskFull, full_path, is_full
from ..strict import ConfigError

class LocalExecutor:
    """Trials on this machine: one after another, each in a fresh process, frames streamed; or,
    with ``workers=K``, K at once, ``warm`` and ``off`` trials in reused worker processes
    (runner.pool)."""

    name = "local"

    def __init__(self, restart: str | None = None, vtk_dir: str | None = None, workers: int | None = None):
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
            raise ConfigError(f"--workers (workers=): {workers!r} is not a count of worker processes; pass 1 or more")
        self.restart, self.vtk_dir, self.workers = restart, vtk_dir, workers
        self.pool = None

    @property
    def slots(self) -> int:
        """Trials this executor runs at once."""
        return self.workers or 1

    def describe(self) -> dict[str, Any]:
        if self.workers is None:
            return {"executor": "local", "workers": None, "concurrent_trials": 1}
        return {"executor": "local", "workers": self.workers, "concurrent_trials": self.workers}

    def run(self, todo, want_state: bool, on_frame, scratch=None):
        from .run import trial_task

        if self.workers is not None:
            import tempfile

            from .pool import WorkerPool

            self.pool = WorkerPool(self.workers, restart=self.restart, vtk_dir=self.vtk_dir)
            if scratch is not None:
                yield from self.pool.run(todo, want_state, on_frame, scratch)
                return
            with tempfile.TemporaryDirectory(prefix="fluidsim-") as own:  # no results folder: the system's
                yield from self.pool.run(todo, want_state, on_frame, own)
            return
        for config, trial in todo:
            outcome = trial_task(config.model_dump(mode="json"), trial, want_state,
                                 on_frame=lambda k, c=config, t=trial: on_frame(c, t, k),
                                 restart_path=self.restart, vtk_dir=self.vtk_dir, scratch=scratch)
            yield config, trial, outcome

    def close(self) -> None:
        if self.pool is not None:
            self.pool.close(kill=True)


class DaskExecutor:
    """Trials on a dask.distributed cluster: one task per trial, each in a fresh process there.

    A worker thread runs one trial at a time, so start workers with ``--nthreads 1`` for clean
    timings (numba's threads then get the worker's cores). Results come back in completion order
    and are appended as they arrive; frames are not streamed. Without a scheduler address, a
    cluster of one single-thread worker inside this process.
    """

    name = "dask"

    def __init__(self, scheduler: str | None, scheduler_file: str | None = None):
        try:
            from distributed import Client
        except ImportError:
            raise ConfigError("--executor dask: dask.distributed is not installed; "
                              "pip install -e '.[dask]' in the fluidsim clone or use --executor local") from None
        try:
            if scheduler_file:  # written by `dask scheduler --scheduler-file`, dask-jobqueue or a Slurm script
                self.client = Client(scheduler_file=scheduler_file, timeout="10s")
            elif scheduler:
                self.client = Client(scheduler, timeout="10s")
            else:
                self.client = Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None)
        except (OSError, TimeoutError, ValueError) as exc:
            where = f"--scheduler-file {scheduler_file}" if scheduler_file else f"--scheduler {scheduler!r}"
            raise ConfigError(f"{where}: cannot reach a dask scheduler ({type(exc).__name__}: {exc}); start one with "
                              "`dask scheduler` and pass its tcp://HOST:PORT or its --scheduler-file") from None
        self.scheduler = scheduler or self.client.scheduler.address
        from ..plugins import modules

        plugins = modules()  # a worker must load the same plugins, at the same versions
        problem = version_mismatch(self.client.get_versions(packages=["numba", "fluidsim", *plugins]), plugins)
        if problem:
            self.client.close()
            raise ConfigError(f"--executor dask: {problem}; install the same versions on the workers")

    def describe(self) -> dict[str, Any]:
        info = self.client.scheduler_info()
        workers = info.get("workers", {})
        return {"executor": "dask", "scheduler": self.scheduler, "dask_workers": len(workers),
                "dask_threads": sum(w.get("nthreads", 1) for w in workers.values())}

    slots = 1  # frames are not streamed back

    def run(self, todo, want_state: bool, on_frame, scratch=None):
        from distributed import as_completed

        del on_frame, scratch  # a worker's temporaries stay on its own machine
        futures = {}
        for config, trial in todo:
            future = self.client.submit(_remote_trial, config.model_dump(mode="json"), trial, want_state,
                                        pure=False, key=f"{config.name}-trial{trial}-{uuid.uuid4().hex[:8]}")
            futures[future] = (config, trial)
        try:
            for future in as_completed(futures):
                config, trial = futures.pop(future)
                try:
                    outcome = future.result()
                except Exception as exc:  # the task itself failed (worker lost, ...): record, go on
                    if isinstance(exc, DiskFull):  # but a full disk stops the sweep
                        raise
                    if is_full(exc):
                        raise DiskFull(full_path(exc, str(exc))) from exc
                    outcome = {"result": {"frames": [], "stages": [],
                                          "status": f"error: dask task failed: {type(exc).__name__}: {exc}"},
                               "returncode": -1, "stderr": "", "threads": 0, "host": "", "numba_cache": "",
                               "state": None}
                yield config, trial, outcome
        finally:
            for future in futures:
                future.cancel()

    def close(self) -> None:
        self.client.close()


CHECKED_PACKAGES = ("python", "dask", "distributed", "numba", "numpy", "cloudpickle", "fluidsim")
"""Packages whose versions a worker must share with this client: the task's pickles and results
cross between them, and a worker with another numba would time other machine code."""


def version_mismatch(versions: dict, plugins: tuple[str, ...] = ()) -> str:
    """One line naming the first package whose version differs between this client and a worker
    (``Client.get_versions()``), or ''; ``plugins`` (the modules of the loaded fluidsim plugins)
    are checked too, and a worker without one is named."""
    mine = versions.get("client", {}).get("packages", {})
    for address, worker in sorted((versions.get("workers") or {}).items()):
        theirs = worker.get("packages", {})
        for package in plugins:
            if theirs.get(package) is None and mine.get(package) is not None:
                return f"worker {address} cannot import plugin {package} (this client has {mine[package]})"
        for package in CHECKED_PACKAGES + tuple(plugins):
            if package in mine and package in theirs and str(mine[package]) != str(theirs[package]):
                return f"worker {address} has {package} {theirs[package]}, this client {mine[package]}"
    return ""


def _worker_slots() -> int:
    """Trials this dask worker runs at once: its thread count."""
    try:
        from distributed import get_worker

        return max(1, int(get_worker().state.nthreads))
    except (ImportError, ValueError, AttributeError):
        return 1


def _remote_trial(config_json: dict, trial: int, want_state: bool) -> dict:
    """A trial on a dask worker, numba's threads defaulting to the cores per worker thread."""
    from .run import trial_task

    return trial_task(config_json, trial, want_state, slots=_worker_slots())


def make_executor(name: str, scheduler: str | None, scheduler_file: str | None = None, workers: int | None = None):
    if scheduler and scheduler_file:
        raise ConfigError("--scheduler-file: pass either a scheduler address or a scheduler file, not both")
    if workers is not None and name != "local":
        raise ConfigError("--workers: reused worker processes are the local executor's; drop --workers or use "
                          "--executor local (a dask cluster's workers are set where it starts)")
    if name == "local":
        if scheduler or scheduler_file:
            raise ConfigError("--scheduler: only --executor dask takes a scheduler address or file")
        return LocalExecutor(workers=workers)
    if name == "dask":
        return DaskExecutor(scheduler, scheduler_file)
    raise ConfigError(f"--executor: unknown executor {name!r}; choose local or dask")
