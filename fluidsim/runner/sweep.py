"""Sweeps: a config's ``sweep:`` block expanded into points, and the executors that run them.

``sweep:`` is a mapping of key -> list of values, expanded as a cartesian product (the last key
varies fastest), or a list of such mappings whose products are run one after another (so the
brute-force SPH can stop at a smaller n than the rest). Keys are config keys, dotted for nested
ones (``solver.iterations``); the key ``cases`` takes a list of partial configs, each merged over
the file's keys (so one sweep holds algorithms whose solver parameters differ). A ``--set`` of a
swept key fixes that key: the axis is dropped.

Every point is validated before any trial runs, so a bad point is a one-line error (exit 2)
with nothing written. This module never imports numba: trials run in worker processes.
"""
from __future__ import annotations

import copy
import itertools
import re
import time
import uuid
from typing import Any

from ..config import GRID_ALGORITHMS, ConfigError, RunConfig, apply_overrides, set_dotted, validate

CASES = "cases"
_BARE = ("algorithm", "scene", "jit")  # keys whose value alone names the point


def _merge(base: dict[str, Any], patch: dict[str, Any]) -> dict[str, Any]:
    """``patch`` over ``base``, nested mappings merged key by key (copies; neither is changed)."""
    out = copy.deepcopy(base)
    for key, value in patch.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _token(key: str, value: Any) -> str:
    if key == CASES:
        return str(value.get("algorithm", "case")) if isinstance(value, dict) else "case"
    leaf = key.split(".")[-1]
    text = str(value) if leaf in _BARE else f"{leaf}{value}"
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text)


def _blocks(sweep: Any) -> list[dict[str, Any]]:
    if sweep in (None, {}, []):
        return [{}]
    blocks = sweep if isinstance(sweep, list) else [sweep]
    for k, block in enumerate(blocks):
        if not isinstance(block, dict):
            where = f"sweep[{k}]" if isinstance(sweep, list) else "sweep"
            raise ConfigError(f"{where}: expected a mapping of key -> list of values, got {type(block).__name__}")
    return blocks


def _axes(block: dict[str, Any], where: str, fixed: set[str]) -> list[tuple[str, list[Any]]]:
    axes = []
    for key, values in block.items():
        if key in fixed:
            continue
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{where}.{key}: expected a non-empty list of values, e.g. {key}: [1024, 4096]")
        if key == CASES and not all(isinstance(case, dict) for case in values):
            raise ConfigError(f"{where}.cases: every case must be a mapping of config keys, e.g. - {{algorithm: eulerian}}")
        if key == "sweep" or key.startswith("sweep."):
            raise ConfigError(f"{where}.{key}: a sweep cannot sweep its own sweep: block")
        axes.append((key, values))
    return axes


def expand(data: dict[str, Any], overrides: list[str] | tuple[str, ...] = ()) -> list[RunConfig]:
    """The validated points of a sweep file's mapping (one point if it has no ``sweep:``).

    Each point's ``name`` is the file's name plus one token per swept key (``essay-eulerian-n1024``);
    names are unique. Raises ConfigError naming the point and the field.
    """
    data = apply_overrides(data, overrides)
    fixed = {item.partition("=")[0].strip() for item in overrides}
    point_overrides = [item for item in overrides if not item.partition("=")[0].strip().startswith("sweep")]
    sweep = data.pop("sweep", None)
    data.pop("reference", None)  # see reference_of
    blocks = _blocks(sweep)
    name = str(data.get("name", "sweep"))
    points: list[RunConfig] = []
    seen: dict[str, int] = {}
    for b, block in enumerate(blocks):
        where = f"sweep[{b}]" if isinstance(sweep, list) else "sweep"
        axes = _axes(block, where, fixed)
        for combo in itertools.product(*(values for _, values in axes)):
            point, tokens = copy.deepcopy(data), [name]
            for (key, _), value in zip(axes, combo):
                point = _merge(point, value) if key == CASES else set_dotted(point, key, copy.deepcopy(value))
                tokens.append(_token(key, value))
            point = apply_overrides(point, point_overrides)  # --set wins over cases too
            point["name"] = "-".join(tokens)
            seen[point["name"]] = seen.get(point["name"], 0) + 1
            if seen[point["name"]] > 1:
                point["name"] += f"-{seen[point['name']]}"
            try:
                points.append(validate(point))
            except ConfigError as exc:
                label = ", ".join(f"{key}={value.get('algorithm', '...') if key == CASES else value}"
                                  for (key, _), value in zip(axes, combo))
                raise ConfigError(f"sweep point {len(points) + 1} ({label or 'base'}): {exc}") from None
    return points


def reference_of(data: dict[str, Any], overrides: list[str] | tuple[str, ...] = ()) -> RunConfig | None:
    """The sweep's reference run, or None: ``reference:``'s keys replace the file's (``solver:`` and
    ``scene_params:`` whole, so the reference may be another algorithm), one trial."""
    data = apply_overrides(data, overrides)
    patch = data.pop("reference", None)
    data.pop("sweep", None)
    if not patch:
        return None
    if not isinstance(patch, dict):
        raise ConfigError("reference: expected a mapping of config keys, e.g. reference: {n: 65536, solver: {iterations: 100}}")
    point = {**copy.deepcopy(data), **copy.deepcopy(patch)}
    point.update(name=f"{data.get('name', 'sweep')}-reference", trials=1)
    try:
        config = validate(point)
    except ConfigError as exc:
        raise ConfigError(f"reference: {exc}") from None
    return config


def check_reference(reference: RunConfig | None, points: list[RunConfig]) -> None:
    """ConfigError unless every point compares with the reference: grid fields with a grid run's,
    particles with a particle run's."""
    if reference is None:
        return
    for point in points:
        if (point.algorithm in GRID_ALGORITHMS) != (reference.algorithm in GRID_ALGORITHMS):
            kind = "grid" if point.algorithm in GRID_ALGORITHMS else "particle"
            choices = "eulerian or quadtree" if point.algorithm in GRID_ALGORITHMS else "sph-brute or sph-grid"
            raise ConfigError(f"reference: {point.name} is a {kind} run and compares only with a {kind} run; "
                              f"use algorithm: {choices}")


def select(points: list[RunConfig], only: list[str] | tuple[str, ...]) -> list[RunConfig]:
    """The points whose config has every ``key=value`` of ``only`` (dotted keys; values are YAML)."""
    import yaml

    wanted = []
    for item in only:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--only: expected key=value (e.g. --only algorithm=eulerian), got {item!r}")
        wanted.append((key.strip().split("."), yaml.safe_load(text), text.strip()))

    def value_of(config: RunConfig, parts: list[str]):
        node: Any = config.model_dump(mode="json")
        for part in parts:
            node = node.get(part) if isinstance(node, dict) else None
        return node

    chosen = [p for p in points if all(value_of(p, parts) in (value, text) for parts, value, text in wanted)]
    if not chosen:
        raise ConfigError(f"--only: no point of the sweep has {', '.join(only)}")
    return chosen


def trials_of(points: list[RunConfig]) -> list[tuple[RunConfig, int]]:
    """The plan: every (point, trial), in order."""
    return [(config, trial) for config in points for trial in range(1, config.trials + 1)]


# -- executors ---------------------------------------------------------------------------------

class LocalExecutor:
    """Trials one after another on this machine, each in a fresh process, frames streamed."""

    name = "local"

    def describe(self) -> dict[str, Any]:
        return {"executor": "local"}

    def __init__(self, restart: str | None = None, vtk_dir: str | None = None):
        self.restart, self.vtk_dir = restart, vtk_dir

    def run(self, todo, want_state: bool, on_frame):
        from .run import trial_task

        for config, trial in todo:
            outcome = trial_task(config.model_dump(mode="json"), trial, want_state,
                                 on_frame=lambda k, c=config, t=trial: on_frame(c, t, k),
                                 restart_path=self.restart, vtk_dir=self.vtk_dir)
            yield config, trial, outcome

    def close(self) -> None:
        pass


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
        problem = version_mismatch(self.client.get_versions(packages=["numba", "fluidsim"]))
        if problem:
            self.client.close()
            raise ConfigError(f"--executor dask: {problem}; install the same versions on the workers")

    def describe(self) -> dict[str, Any]:
        info = self.client.scheduler_info()
        workers = info.get("workers", {})
        return {"executor": "dask", "scheduler": self.scheduler, "dask_workers": len(workers),
                "dask_threads": sum(w.get("nthreads", 1) for w in workers.values())}

    def run(self, todo, want_state: bool, on_frame):
        from distributed import as_completed

        del on_frame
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


def version_mismatch(versions: dict) -> str:
    """One line naming the first package whose version differs between this client and a worker
    (``Client.get_versions()``), or ''."""
    mine = versions.get("client", {}).get("packages", {})
    for address, worker in sorted((versions.get("workers") or {}).items()):
        theirs = worker.get("packages", {})
        for package in CHECKED_PACKAGES:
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


def make_executor(name: str, scheduler: str | None, scheduler_file: str | None = None):
    if scheduler and scheduler_file:
        raise ConfigError("--scheduler-file: pass either a scheduler address or a scheduler file, not both")
    if name == "local":
        if scheduler or scheduler_file:
            raise ConfigError("--scheduler: only --executor dask takes a scheduler address or file")
        return LocalExecutor()
    if name == "dask":
        return DaskExecutor(scheduler, scheduler_file)
    raise ConfigError(f"--executor: unknown executor {name!r}; choose local or dask")


# -- the plan, run into a results folder -------------------------------------------------------

SUBNORMAL_WARNING = 0.01
"""A trial whose state held more than this share of subnormal values is named on the console."""


def _now() -> str:
    import datetime as _dt

    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def run_plan(points: list[RunConfig], out_dir, *, executor=None, resume: bool = False, save_state: bool = False,
             progress: bool = True, console=None, source: dict[str, Any] | None = None,
             reference: RunConfig | None = None) -> int:
    """Run every trial of ``points`` not yet in ``out_dir``; 0 if every planned trial ended ok, else 1.

    Each finished trial is appended at once (atomic rewrites), and meta.json is rewritten after
    it, so a sweep killed at any moment loses at most the trials in flight; ``resume`` skips
    every trial runs.csv already holds, whatever its status.
    """
    from ..results import ResultsFolder
    from .trial import TrialResult, summarize, validation_note
    from .run import environment

    executor = executor or LocalExecutor()
    plan = trials_of(points)
    if resume:
        folder = ResultsFolder.resume(out_dir)
        meta = folder.read_meta_checked()
        meta.setdefault("resumed", []).append(_now())
        if console is not None:
            for problem in folder.problems:
                console.print(f"[yellow]{out_dir}/{problem}[/yellow]")
    else:
        folder = ResultsFolder.create(out_dir)
        meta = {"kind": "sweep" if source and source.get("sweep") else "run",
                "config": points[0].model_dump(mode="json"),
                "configs": [p.model_dump(mode="json") for p in points],
                "plan": [[c.name, t] for c, t in plan], **(source or {}), **environment(),
                "start": _now(), "end": None, "status": "running", "stages": {}, "numba_cache": {}, "threads": {}}
    meta.update(executor.describe())
    meta.update(status="running", end=None)
    folder.write_meta(meta)
    done = folder.finished_trials()
    todo = [(c, t) for c, t in plan if (c.name, t) not in done]
    reference_state = None
    if reference is not None:
        try:
            reference_state = _reference_state(reference, folder, executor, meta)
        except RuntimeError as exc:
            meta.update(status=f"failed: {exc}", end=_now())
            folder.write_meta(meta)
            if console is not None:
                console.print(f"[red]{exc}[/red]")
            return 1

    if console is not None:  # a comparison that cannot be made is said once, before anything runs
        for note in dict.fromkeys(validation_note(c) for c in points):
            if note.startswith("none:"):
                console.print(f"[yellow]validation {note}[/yellow]")
    lines = progress and console is not None and not console.is_terminal  # a log: a plain line per trial
    bar = _progress(progress and not lines, console)
    started, finished_here = time.monotonic(), 0
    try:
        with bar:
            trials_task = bar.add_task(f"{points[0].name if len(points) == 1 else 'sweep'}: trials",
                                       total=len(plan), completed=len(plan) - len(todo))
            frames_task = bar.add_task("frames", total=points[0].frames, visible=executor.name == "local")

            def on_frame(config, trial, frame):
                if frame == 1 or bar.tasks[frames_task].total != config.frames:
                    bar.reset(frames_task, total=config.frames, description=f"{config.name} trial {trial}: frames")
                bar.update(frames_task, completed=frame)

            for config, trial, outcome in executor.run(todo, save_state or reference is not None, on_frame):
                known = TrialResult.__dataclass_fields__  # a worker of another version may send more
                result = TrialResult(**{k: v for k, v in outcome["result"].items() if k in known})
                meta["stages"][config.name] = result.stages or meta["stages"].get(config.name, [])
                meta["numba_cache"][config.name] = outcome["numba_cache"]
                meta["threads"][config.name] = outcome["threads"]
                meta.setdefault("threads_why", {})[config.name] = outcome.get("threads_why", "")
                if result.threading_layer:
                    meta["threading_layer"] = result.threading_layer
                if outcome.get("state") and save_state:
                    from ..results import atomic_write_bytes

                    atomic_write_bytes(folder.state_path(config.name, trial), outcome["state"])
                row = summarize(config, trial, outcome["threads"], result)
                row["host"] = outcome["host"]
                row["machine"] = outcome.get("machine", "")
                if reference_state is not None and outcome.get("state") and result.status == "ok":
                    row.update(_against(reference_state, outcome["state"]))
                keys = {k: row[k] for k in ("run", "algorithm", "scene", "n", "trial")}
                folder.append_trial(result.frames, row, [{**keys, **p} for p in result.profiles])
                folder.write_meta(meta)
                if result.status != "ok" and console is not None:
                    console.print(f"[red]{config.name} trial {trial}: {result.status}[/red]")
                share = max((f.get("subnormal_share", 0.0) for f in result.frames), default=0.0)
                if share > SUBNORMAL_WARNING and not config.flush_subnormals and console is not None:
                    console.print(f"[yellow]{config.name} trial {trial}: up to {share:.1%} of the state's values were "
                                  "subnormal; where the CPU penalises them (benchmarks/bench_denormals.py), set "
                                  "flush_subnormals: true[/yellow]")
                bar.update(trials_task, advance=1)
                finished_here += 1
                if lines:
                    console.print(_trial_line(config, trial, row, finished_here, len(todo), len(plan) - len(todo),
                                              time.monotonic() - started), markup=False, highlight=False,
                                  soft_wrap=True)
        statuses = [str(row["status"]) for row in folder.read_runs().to_dict("records")]
        missing = len(plan) - len(folder.finished_trials() & {(c.name, t) for c, t in plan})
        meta["status"] = "ok" if not missing and all(s == "ok" for s in statuses) else "failed"
    except KeyboardInterrupt:
        meta["status"] = f"interrupted after {len(folder.finished_trials())} of {len(plan)} trials"
        raise
    finally:
        meta["end"] = _now()
        folder.write_meta(meta)
        executor.close()
        folder.release()
    return 0 if meta["status"] == "ok" else 1


def _reference_state(reference: RunConfig, folder, executor, meta: dict) -> dict:
    """Run the sweep's reference once (or find it from a previous run) and return its exported state."""
    from ..results import atomic_write_bytes

    path = folder.path / "reference" / f"{reference.name}.npz"
    if not path.is_file():  # on --resume the reference is already there
        import statistics

        for _, _, outcome in executor.run([(reference, 1)], True, lambda *args: None):
            if outcome["result"].get("status") != "ok" or not outcome.get("state"):
                raise RuntimeError(f"the reference run failed: {outcome['result'].get('status')}")
            atomic_write_bytes(path, outcome["state"])
            steady = [f["time_ns"] / 1e6 for f in outcome["result"]["frames"] if not f["warmup"]]
            meta["reference"] = {"config": reference.model_dump(mode="json"),
                                 "state": str(path.relative_to(folder.path)),
                                 "steady_median_ms": statistics.median(steady) if steady else None}
        folder.write_meta(meta)
    return _comparable(path)


def _comparable(source) -> dict:
    """What a state file (a path, or its bytes) is compared by: a grid's density, u and v, or
    the particles' x and y with the box side (``size``) of the scene it ran."""
    import io
    import json

    import numpy as np

    with np.load(io.BytesIO(source) if isinstance(source, bytes) else source) as data:
        if "x" not in data.files:
            return {k: data[k] for k in ("density", "u", "v")}
        scene = validate(json.loads(str(data["checkpoint.config"]))).scene_params_model()
        return {"x": data["x"], "y": data["y"], "size": float(getattr(scene, "size", 1.0))}


def _against(reference: dict, state_bytes: bytes) -> dict:
    from ..metrics import particle_reference_error, reference_error

    state = _comparable(state_bytes)
    if "x" in state:
        return particle_reference_error(state, reference, reference["size"])
    return reference_error(state, reference)


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    return f"{hours}h{rest // 60:02d}m{rest % 60:02d}s" if hours else f"{rest // 60}m{rest % 60:02d}s"


def _trial_line(config, trial: int, row: dict, finished: int, todo: int, before: int, elapsed: float) -> str:
    """The log line of a finished trial: where the sweep stands, for output that is not a terminal."""
    steady = row.get("steady_median_ms")
    steady = f"steady {steady:.3g} ms" if isinstance(steady, float) and steady == steady else "no steady frame"
    eta = elapsed / finished * (todo - finished)
    return (f"[{before + finished}/{before + todo}] {config.name} trial {trial}: {row['status']}, {steady}; "
            f"elapsed {_clock(elapsed)}, ETA {_clock(eta)}")


def _progress(enabled: bool, console):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    TimeRemainingColumn(), console=console, disable=not enabled, transient=False)
