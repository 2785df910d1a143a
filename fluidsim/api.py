"""fluidsim from Python: ``run``, ``sweep`` and ``open_results``, each giving a ``Results``.

The command line is a thin layer over these (fluidsim/cli.py): the same validation, the same
one-line ``ConfigError`` naming the field, the same results folder. A config is a path, a dict or
YAML text; ``overrides`` are the CLI's dotted ``--set`` keys (``["n=4096", "solver.iterations=20"]``).
Nothing here imports numba: every trial runs in a process of its own, and ``open_results`` only
reads files. docs/api.md has a worked example (run by tests/test_api.py).
"""
from __future__ import annotations

import datetime as _dt
import json
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from .diskfull import DiskFull  # noqa: F401  (fluidsim.DiskFull: a full disk stops a sweep)
from .strict import ConfigError

ConfigLike = str | Path | Mapping[str, Any]

def _configs_folder() -> Path:
    """configs/: beside the package in a clone (an editable install), else the copy shipped in it."""
    clone = Path(__file__).resolve().parent.parent / "configs"
    if clone.is_dir():
        return clone
    from importlib import resources

    return Path(str(resources.files("fluidsim") / "configs"))


ROOT_CONFIGS = _configs_folder()
"""The named configs (configs/essay.yaml, ...)."""

RESTART_KEYS = ("algorithm", "scene", "n", "solver", "scene_params")
"""What a restarted run must share with the run that saved the state."""


class TrialsFailed(RuntimeError):
    """``check=True`` and a trial did not end ok: ``results`` holds what was written (every trial,
    the failed ones with their status)."""

    def __init__(self, results: "Results"):
        failed = results.failed
        first = failed.iloc[0] if len(failed) else None
        super().__init__(f"{len(failed)} of {len(results.runs)} trial(s) in {results.folder} did not end ok"
                         + (f"; first: {first['run']} trial {first['trial']}: {first['status']}" if first is not None
                            else ""))
        self.results = results


class Results:
    """A results folder, read on demand (pandas; no numba): ``frames`` and ``runs`` (DataFrames of
    frames.csv and runs.csv), ``meta`` (meta.json), ``failed`` (the runs rows whose status is not
    ok), ``report(out)`` (report.md and its tables and figures). ``returncode`` is the run's exit
    code where this process ran it (0: every trial ok, 1: one failed), None where it was opened."""

    def __init__(self, folder: str | Path, returncode: int | None = None):
        from .results import ResultsFolder

        self.folder = Path(folder)
        self.returncode = returncode
        self._folder = ResultsFolder(self.folder)

    @property
    def frames(self):
        """frames.csv: one row per frame of every trial (docs/results.md)."""
        return self._folder.read_frames()

    @property
    def runs(self):
        """runs.csv: one row per trial, its status and summary."""
        return self._folder.read_runs()

    @property
    def meta(self) -> dict:
        """meta.json: the resolved configs, versions, machine and plugins."""
        return self._folder.read_meta_checked()

    @property
    def failed(self):
        """The runs rows of the trials that did not end ok (empty where all did)."""
        runs = self.runs
        return runs[runs["status"] != "ok"] if "status" in runs else runs.iloc[0:0]

    @property
    def ok(self) -> bool:
        return len(self.runs) > 0 and len(self.failed) == 0

    def report(self, out: str | Path | None = None, n: int | None = None) -> Path:
        """Write report.md (and its CSV tables, PNG and SVG figures) into ``out`` (default: the
        folder itself); returns its path. Compiles nothing."""
        from .report.build import build

        return Path(build(self.folder, Path(out) if out is not None else self.folder, n=n))

    def __repr__(self) -> str:
        return f"Results({str(self.folder)!r})"


def open_results(folder: str | Path) -> Results:
    """The results folder written by ``run``, ``sweep`` or the CLI (ResultsError where it is not one)."""
    from .results import ResultsError

    path = Path(folder)
    if not (path / "meta.json").is_file():
        raise ResultsError(f"{path}: no meta.json; pass a folder written by `fluidsim run` or `fluidsim sweep`")
    return Results(path)


def _data(config: ConfigLike | None) -> tuple[dict, str]:
    """(the config's mapping, where it came from): a path of a YAML file, YAML text, or a mapping."""
    from .config import parse_yaml, read_yaml

    if isinstance(config, Mapping):
        return json.loads(json.dumps(dict(config))), "<dict>"  # a deep copy of plain data
    if isinstance(config, Path) or (isinstance(config, str) and "\n" not in config and ":" not in config):
        # a str without a newline or a colon is a path; with one, YAML text ("name: x\nn: 256")
        return read_yaml(config), str(config)
    if isinstance(config, str):
        return parse_yaml(config, "<config text>"), "<config text>"
    raise ConfigError(f"config: expected a path, a dict or YAML text, got {type(config).__name__}")


def _default_out(name: str) -> Path:
    return Path("results") / name / _dt.datetime.now().strftime("%Y%m%d-%H%M%S")


def _check_out(out: Path) -> None:
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ConfigError(f"--out (out=): {out} already exists and is not an empty folder; choose a new folder")


def _check_memory(configs, at_once: int = 1) -> None:
    """Refuse what cannot fit: the largest trial, times the trials run at once (``--workers``)."""
    from .memory import memory_problem

    problem = memory_problem(configs, at_once=min(at_once, sum(c.trials for c in configs) or 1))
    if problem:
        raise ConfigError(problem)


def _check_restart(path: Path, cfg) -> None:
    from .results import load_checkpoint

    if not path.is_file():
        raise ConfigError(f"--restart (restart=): {path} not found; pass a state/*.npz written by --save-state")
    try:
        saved = load_checkpoint(path)["config"]
    except (OSError, ValueError, KeyError) as exc:
        raise ConfigError(f"--restart (restart=): {path}: {exc}") from None
    mine = cfg.model_dump(mode="json")
    for key in RESTART_KEYS:
        if saved.get(key) != mine[key]:
            raise ConfigError(f"--restart (restart=): {path} was saved with {key} = {saved.get(key)!r}, this config "
                              f"has {mine[key]!r}; restart with the config that saved it")


def _finish(folder: Path, code: int, check: bool) -> Results:
    results = Results(folder, returncode=code)
    if check and code:
        raise TrialsFailed(results)
    return results


def run(config: ConfigLike, overrides: Iterable[str] = (), out: str | Path | None = None, *, save_state: bool = False,
        restart: str | Path | None = None, vtk: bool = False, progress: bool = False, check: bool = False,
        console=None) -> Results:
    """Run T trials of F frames of one configuration, each trial in a fresh process.

    ``out`` defaults to results/<name>/<timestamp>; ``restart`` continues a state saved with
    ``save_state`` (same algorithm, scene, n, solver, scene_params), bit for bit; ``vtk`` writes
    each trial's frames as VTK files. Bad input raises ConfigError (one line, naming the field);
    a trial that fails is in ``.failed``, or raises TrialsFailed with ``check=True``."""
    from .config import apply_overrides, validate

    overrides = list(overrides)
    data, where = _data(config)
    try:
        cfg = validate(apply_overrides(data, overrides))
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    if cfg.sweep:
        raise ConfigError(f"{where}: sweep: a run takes one configuration; remove the sweep: block, pick one value "
                          "with an override, or use sweep")
    if cfg.reference:
        raise ConfigError(f"{where}: reference: only a sweep runs a reference; remove it for a run")
    restart = Path(restart) if restart is not None else None
    if restart is not None:
        _check_restart(restart, cfg)
    if vtk:
        try:
            import meshio  # noqa: F401
        except ImportError:
            raise ConfigError("--vtk (vtk=): meshio is not installed; pip install -e '.[vtk]' in the fluidsim clone") \
                from None
    _check_memory([cfg])
    out = Path(out) if out is not None else _default_out(cfg.name)
    _check_out(out)
    from .runner.executors import LocalExecutor
    from .runner.sweep import run_plan

    executor = LocalExecutor(restart=str(restart.resolve()) if restart else None,
                             vtk_dir=str((out / "vtk").resolve()) if vtk else None)
    try:
        code = run_plan([cfg], out, executor=executor, save_state=save_state, progress=progress, console=console,
                        source={"config_path": where, "overrides": overrides,
                                "restart": str(restart) if restart else None})
    except DiskFull as exc:  # every finished trial is kept: say where to resume
        exc.folder = str(out)
        raise
    return _finish(out, code, check)


def plan(config: ConfigLike | None = None, overrides: Iterable[str] = (), *, only: Iterable[str] = (),
         resume: str | Path | None = None):
    """(points, references, source) of a sweep: what ``sweep`` would run, validated (ConfigError
    naming every refused point), without running it (the CLI's --dry-run); ``references`` maps
    each reference run's label to its config ({} without one; ``""`` labels a lone mapping)."""
    from .config import validate
    from .results import reference_runs
    from .runner.plan import check_reference, expand, references_of, select

    overrides, only = list(overrides), list(only)
    points, source, references = None, {}, {}
    if resume is not None:
        resume = Path(resume)
        meta_path = resume / "meta.json"
        if not meta_path.is_file():
            raise ConfigError(f"--resume (resume=): {resume} holds no meta.json; pass a folder written by a sweep")
        try:
            meta = json.loads(meta_path.read_text())
            points = [validate(c) for c in meta.get("configs", [meta.get("config")])]
            references = {label: validate(info["config"]) for label, info in reference_runs(meta).items()}
        except (OSError, ValueError, TypeError, AttributeError, KeyError) as exc:
            message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ConfigError(f"--resume (resume=): {meta_path} cannot be read ({message}); it is not a sweep "
                              "fluidsim can continue") from None
    if config is not None or resume is None:
        data, where = _data(config if config is not None else ROOT_CONFIGS / "essay.yaml")
        if "name" not in data:
            raise ConfigError(f"{where}: name: a sweep needs a name (its results folder's); add name:")
        source = {"name": data["name"], "config_path": where, "overrides": overrides, "sweep": data.get("sweep")}
        try:
            planned = expand(data, overrides)
            references = references_of(data, overrides) or references
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None
        planned = select(planned, only) if only else planned
        if points is not None and [p.model_dump() for p in planned] != [p.model_dump() for p in points]:
            raise ConfigError(f"--resume (resume=): {resume} was planned from another config or other overrides or "
                              "only; resume it without a config, or start a new sweep")
        points = planned
    elif only:
        points = select(points, only)
    check_reference(references, points)
    return points, references, source


def warmup(config: ConfigLike | None = None, overrides: Iterable[str] = (), *, only: Iterable[str] = (),
           progress: bool = False, console=None) -> list[dict]:
    """Compile every kernel a config (or each point of its sweep, and its reference) uses into the
    persistent numba cache that ``jit: cached`` trials load, so that their first frame loads
    machine code instead of compiling; changes no result. Returns a row per kernel set (config,
    algorithm, seconds, status, cache). Errors as ``run``'s."""
    from .runner.run import warm_cache

    points, references, _ = plan(config, overrides, only=only)
    return warm_cache([*points, *references.values()], progress=progress,
                      console=console)


def sweep(config: ConfigLike | None = None, overrides: Iterable[str] = (), out: str | Path | None = None, *,
          only: Iterable[str] = (), resume: str | Path | None = None, executor: str = "local",
          scheduler: str | None = None, scheduler_file: str | Path | None = None, save_state: bool = False,
          progress: bool = False, check: bool = False, console=None, workers: int | None = None) -> Results:
    """Run the cartesian product of a config's sweep: lists (default: configs/essay.yaml, the
    essay's whole experiment), every trial in a fresh process, each finished trial appended at
    once. ``only`` keeps the points with a value (``["algorithm=eulerian"]``); ``resume`` continues
    a sweep's folder; ``executor`` is local or dask; ``workers=K`` runs K trials at once, ``warm``
    and ``off`` ones in reused worker processes (local executor). Errors as ``run``'s; a full disk
    raises ``DiskFull`` (an OSError) naming the path, every finished trial kept."""
    from .results import ResultsError
    from .runner.executors import make_executor
    from .runner.sweep import run_plan

    if resume is not None and out is not None:
        raise ConfigError("--out (out=): a resumed sweep continues in its own folder; drop out")
    points, references, source = plan(config, overrides, only=only, resume=resume)
    _check_memory(points, workers or 1)
    runner = make_executor(executor, scheduler, str(scheduler_file) if scheduler_file else None, workers=workers)
    target = Path(resume) if resume is not None else Path(out) if out is not None else \
        _default_out(source.get("name") or points[0].name)
    if resume is None:
        _check_out(target)
    try:
        code = run_plan(points, target, executor=runner, resume=resume is not None, save_state=save_state,
                        progress=progress, console=console, source=source, references=references)
    except ResultsError:
        runner.close()
        raise
    except DiskFull as exc:  # every finished trial is kept: say where to resume
        exc.folder = str(target)
        raise
    return _finish(target, code, check)
