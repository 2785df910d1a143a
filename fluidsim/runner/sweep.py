"""Execution: a plan's trials run into a results folder (``run_plan``), each finished trial
appended at once, the reference compared, progress shown. Planning lives in ``plan`` and the
executors in ``executors``, and callers import each name from its own module. This module never imports numba:
trials run in worker processes.
"""
from __future__ import annotations

import os
import shutil
import time
from typing import Any

from ..config import RunConfig, validate
from ..cpus import resolve_threads
from ..diskfull import DiskFull
from .executors import LocalExecutor
from .plan import compares, trials_of

SUBNORMAL_WARNING = 0.01
"""A trial whose state held more than this share of subnormal values is named on the console."""


def _now() -> str:
    import datetime as _dt

    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def run_plan(points: list[RunConfig], out_dir, *, executor=None, resume: bool = False, save_state: bool = False,
             progress: bool = True, console=None, source: dict[str, Any] | None = None,
             references: dict[str, RunConfig] | None = None) -> int:
    """Run every trial of ``points`` not yet in ``out_dir``; 0 if every planned trial ended ok, else 1.

    Each finished trial is appended at once (atomic rewrites), and meta.json is rewritten after
    it, so a sweep killed at any moment loses at most the trials in flight; ``resume`` skips
    every trial runs.csv already holds, whatever its status. ``references`` (label -> config) run
    once each, first; every point's last state is compared with each (``_against``).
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
            if folder.cleared:
                console.print(f"[yellow]{out_dir}: removed what the run before left unfinished: "
                              f"{', '.join(folder.cleared)}[/yellow]")
    else:
        folder = ResultsFolder.create(out_dir)
        meta = {"kind": "sweep" if source and source.get("sweep") else "run",
                "config": points[0].model_dump(mode="json"),
                "configs": [p.model_dump(mode="json") for p in points],
                "plan": [[c.name, t] for c, t in plan], **(source or {}), **environment(),
                "start": _now(), "end": None, "status": "running", "stages": {}, "numba_cache": {}, "threads": {}}
    meta.update(executor.describe())
    meta.pop("timing_perturbed", None)
    slots = getattr(executor, "slots", 1)
    perturbed = perturbation(slots, meta.get("usable_cpus") or os.cpu_count() or 1,
                             max(resolve_threads(p.threads, slots)[0] for p in points))
    if perturbed:
        meta["timing_perturbed"] = perturbed
    meta.update(status="running", end=None)
    folder.write_meta(meta)
    done = folder.finished_trials()
    todo = [(c, t) for c, t in plan if (c.name, t) not in done]
    references = references or {}
    reference_states = {}
    try:
        for label, reference in references.items():
            reference_states[label] = _reference_state(label, reference, folder, executor, meta)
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
            frames_task = bar.add_task("frames", total=points[0].frames,
                                       visible=executor.name == "local" and getattr(executor, "slots", 1) == 1)

            def on_frame(config, trial, frame):
                if frame == 1 or bar.tasks[frames_task].total != config.frames:
                    bar.reset(frames_task, total=config.frames, description=f"{config.name} trial {trial}: frames")
                bar.update(frames_task, completed=frame)

            for config, trial, outcome in executor.run(todo, save_state or bool(references), on_frame,
                                                       scratch=folder.scratch):
                known = TrialResult.__dataclass_fields__  # a worker of another version may send more
                result = TrialResult(**{k: v for k, v in outcome["result"].items() if k in known})
                meta["stages"][config.name] = result.stages or meta["stages"].get(config.name, [])
                meta["numba_cache"][config.name] = outcome["numba_cache"]
                if config.jit == "cold":  # compiled ahead in parallel, or serially, and why (runner.ahead)
                    seen = meta.setdefault("compile", {}).setdefault(config.name, {"compile": config.compile,
                                                                                  "outcomes": []})
                    if result.compile and result.compile not in seen["outcomes"]:
                        seen["outcomes"].append(result.compile)
                meta["threads"][config.name] = outcome["threads"]
                if result.choices:
                    meta.setdefault("choices", {})[config.name] = result.choices
                meta.setdefault("threads_why", {})[config.name] = outcome.get("threads_why", "")
                if result.threading_layer:
                    meta["threading_layer"] = result.threading_layer
                if outcome.get("state") and save_state:
                    from ..results import atomic_write_bytes

                    atomic_write_bytes(folder.state_path(config.name, trial), outcome["state"])
                row = summarize(config, trial, outcome["threads"], result)
                row["host"] = outcome["host"]
                row["machine"] = outcome.get("machine", "")
                mine = [label for label in reference_states if compares(config, references[label])]
                if mine and outcome.get("state") and result.status == "ok":
                    state = _comparable(outcome["state"])  # read once, only where a reference compares
                    for label in mine:
                        row.update(_against(label, reference_states[label], state))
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
    except DiskFull as exc:  # the API names the folder to resume (api.run, api.sweep)
        meta["status"] = f"stopped after {len(folder.finished_trials())} of {len(plan)} trials: {exc}"
        raise
    finally:
        executor.close()
        shutil.rmtree(folder.scratch, ignore_errors=True)  # also frees space for meta.json on a full disk
        meta["end"] = _now()
        try:
            folder.write_meta(meta)
        except DiskFull:  # the disk is still full: the last meta.json written stands
            pass
        finally:
            folder.release()
    return 0 if meta["status"] == "ok" else 1


def perturbation(concurrent: int, cores: int, threads: int = 1) -> str:
    """What meta.json says where trials at once share too few cores ('' where they do not): K
    trials of T threads each and the sweep's own process need K T + 1."""
    need = concurrent * max(threads, 1) + 1
    if concurrent <= 1 or need <= cores:
        return ""
    each = f" of {threads} threads each" if threads > 1 else ""
    return (f"{concurrent} trials{each} ran at once on {cores} usable cores, fewer than the {need} they and the "
            "sweep's own process need: each trial's frame times include waiting for a core; compare them only "
            "with trials run the same way, and time with --workers 1 (or fewer workers than cores)")


def _reference_state(label: str, reference: RunConfig, folder, executor, meta: dict) -> dict:
    """Run a reference of the sweep once (or find it from a previous run) and return its exported
    state; meta.json's ``references`` records it by label (and ``reference``, for the lone
    unlabelled one, as folders always have)."""
    from ..results import atomic_write_bytes

    path = folder.path / "reference" / f"{reference.name}.npz"
    if not path.is_file():  # on --resume the reference is already there
        import statistics

        for _, _, outcome in executor.run([(reference, 1)], True, lambda *args: None, scratch=folder.scratch):
            if outcome["result"].get("status") != "ok" or not outcome.get("state"):
                which = f"the reference run {label!r}" if label else "the reference run"
                raise RuntimeError(f"{which} failed: {outcome['result'].get('status')}")
            atomic_write_bytes(path, outcome["state"])
            steady = [f["time_ns"] / 1e6 for f in outcome["result"]["frames"] if not f["warmup"]]
            info = {"config": reference.model_dump(mode="json"), "state": str(path.relative_to(folder.path)),
                    "steady_median_ms": statistics.median(steady) if steady else None}
            meta.setdefault("references", {})[label] = info
            if not label:
                meta["reference"] = info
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


def _against(label: str, reference: dict, state: dict) -> dict:
    """A point's errors against one reference (``_comparable`` states): runs.csv columns
    ``reference_l2_*``, or ``reference_<label>_l2_*`` for a labelled reference."""
    from ..metrics import particle_reference_error, reference_error

    errors = (particle_reference_error(state, reference, reference["size"]) if "x" in state
              else reference_error(state, reference))
    if not label:
        return errors
    return {key.replace("reference_", f"reference_{label}_", 1): value for key, value in errors.items()}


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
