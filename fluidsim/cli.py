"""The ``fluidsim`` command line. Thin: parse, validate, call the runner or the report.

Nothing here imports numba; trials run in worker processes.
Exit codes: 0 done; 1 a run failed (the rest still written); 2 bad input (one clear line).
"""
from __future__ import annotations

import datetime as _dt
from pathlib import Path
from typing import Annotated, Optional

import typer

from . import __version__

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Time 2D fluid simulations per frame, JIT warm-up included, and report what the data structure costs.")

SetOption = Annotated[Optional[list[str]], typer.Option(
    "--set", metavar="KEY=VALUE", help="Override a config key, e.g. --set n=4096 --set solver.iterations=20 (repeatable, each key once: "
         "a key given twice is refused, not last-wins).")]


def _fail(message: str) -> None:
    for line in str(message).splitlines() or [""]:  # one line a refusal (a sweep names each refused point)
        typer.echo(f"fluidsim: error: {line}", err=True)
    raise typer.Exit(code=2)


def _stopped(exc) -> None:
    """A full disk: one line naming the path, exit 1 (the finished trials are kept)."""
    folder = getattr(exc, "folder", None)
    hint = f"; every finished trial is kept: free space, then fluidsim sweep --resume {folder}" if folder else ""
    typer.echo(f"fluidsim: error: {exc}{hint}", err=True)
    raise typer.Exit(code=1)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"fluidsim {__version__}")
        raise typer.Exit()


@app.callback()
def main(version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                               help="Print the version and exit.")] = False) -> None:
    """fluidsim: a Numba-JIT experiment runner for four fluid algorithms."""


SaveState = Annotated[bool, typer.Option("--save-state", help="Write each trial's final state to state/*.npz.")]
Progress = Annotated[bool, typer.Option("--progress/--no-progress", help="Show progress bars (trials, with an ETA).")]
def _check_out(out: Path) -> None:
    from .api import _check_out as check
    from .strict import ConfigError

    try:
        check(out)
    except ConfigError as exc:
        _fail(str(exc))


def _consoles():
    from rich.console import Console

    stdout = Console()
    return Console(stderr=True), stdout if stdout.is_terminal else Console(width=160)


@app.command()
def run(
    config: Annotated[Path, typer.Argument(help="YAML config of one run (no sweep lists).", show_default=False)],
    set_: SetOption = None,
    out: Annotated[Optional[Path], typer.Option("--out", help="Results folder (default: results/<name>/<timestamp>).")] = None,
    save_state: SaveState = False,
    vtk: Annotated[bool, typer.Option(
        "--vtk", help="Write each trial's frames 0..F as VTK files with a ParaView .pvd (needs the vtk extra).")] = False,
    restart: Annotated[Optional[Path], typer.Option(
        "--restart", metavar="STATE.npz", help="Continue from a state saved by --save-state (same algorithm, scene, n, "
                                              "solver and scene_params), bit for bit.")] = None,
    progress: Progress = True,
) -> None:
    """Run T trials of F frames of one configuration, each trial in a fresh process."""
    from . import api
    from .diskfull import DiskFull
    from .results import ResultsError
    from .strict import ConfigError

    err, stdout = _consoles()
    try:
        results = api.run(config, set_ or [], out, save_state=save_state, restart=restart, vtk=vtk, progress=progress,
                          console=err)
    except (ConfigError, ResultsError) as exc:
        _fail(str(exc))
    except DiskFull as exc:
        _stopped(exc)
    _print_summary(results.folder, stdout)
    raise typer.Exit(code=results.returncode)


@app.command()
def sweep(
    config: Annotated[Optional[Path], typer.Argument(
        help="YAML config with a sweep: block (default: configs/essay.yaml, the essay's whole experiment).",
        show_default=False)] = None,
    set_: SetOption = None,
    out: Annotated[Optional[Path], typer.Option("--out", help="Results folder (default: results/<name>/<timestamp>).")] = None,
    executor: Annotated[str, typer.Option("--executor", help="local (trials one after another here) or dask.")] = "local",
    scheduler: Annotated[Optional[str], typer.Option(
        "--scheduler", metavar="ADDRESS", help="dask scheduler, e.g. tcp://host:8786 (default: a one-worker cluster here).")] = None,
    scheduler_file: Annotated[Optional[Path], typer.Option(
        "--scheduler-file", metavar="FILE", help="dask scheduler file (dask scheduler --scheduler-file, dask-jobqueue, "
                                                 "Slurm), instead of --scheduler.")] = None,
    resume: Annotated[Optional[Path], typer.Option(
        "--resume", metavar="DIR", help="Continue the sweep in DIR: run only the trials its runs.csv lacks.")] = None,
    save_state: SaveState = False,
    progress: Progress = True,
    only: Annotated[Optional[list[str]], typer.Option(
        "--only", metavar="KEY=VALUE", help="Run only the points with this value, e.g. --only algorithm=eulerian (repeatable).")] = None,
    dry_run: Annotated[bool, typer.Option("--dry-run", help="List the sweep's points and exit.")] = False,
    workers: Annotated[Optional[int], typer.Option(
        "--workers", metavar="K", help="K trials at once (local executor): jit warm and off trials in K reused worker "
        "processes, cold and cached ones in a fresh process each. Default: one trial at a time, each in a fresh "
        "process. More trials at once than cores - 1 perturbs timings (meta.json and the report say so).",
        show_default=False)] = None,
) -> None:
    """Run the cartesian product of a config's sweep: lists, every trial in a fresh process.

    Finished trials are appended as they end, so a killed sweep loses only the trials in flight:
    continue it with --resume DIR. --set KEY=VALUE on a swept key fixes that key. A full disk
    stops the sweep with one line naming the path (exit 1), every finished trial kept: free
    space and --resume DIR, which first removes the temporaries left behind.
    """
    from . import api
    from .diskfull import DiskFull
    from .results import ResultsError
    from .strict import ConfigError

    err, stdout = _consoles()
    try:
        if dry_run:
            points, references, _ = api.plan(config, set_ or [], only=only or [], resume=resume)
        else:
            if resume is not None and out is not None:
                raise ConfigError("--out: --resume continues in its own folder; drop --out")
            results = api.sweep(config, set_ or [], out, only=only or [], resume=resume, executor=executor,
                                scheduler=scheduler, scheduler_file=scheduler_file, save_state=save_state,
                                progress=progress, console=err, workers=workers)
    except (ConfigError, ResultsError) as exc:
        _fail(str(exc))
    except DiskFull as exc:
        _stopped(exc)
    if dry_run:
        for point in points:
            typer.echo(f"{point.name}: {point.algorithm} n={point.n} trials={point.trials} frames={point.frames} jit={point.jit}")
        for label, reference in references.items():
            typer.echo(f"{reference.name} (reference{f' {label!r}' if label else ''}, run once first): "
                       f"{reference.algorithm} n={reference.n} frames={reference.frames}")
        typer.echo(f"{len(points)} point(s), {sum(p.trials for p in points)} trial(s)"
                   + (f", {len(references)} reference run(s)" if references else ""))
        raise typer.Exit()
    _print_sweep_summary(results.folder, stdout)
    raise typer.Exit(code=results.returncode)


@app.command()
def warmup(
    config: Annotated[Optional[Path], typer.Argument(
        help="YAML config, with or without a sweep: block (default: configs/essay.yaml).", show_default=False)] = None,
    set_: SetOption = None,
    only: Annotated[Optional[list[str]], typer.Option(
        "--only", metavar="KEY=VALUE", help="Only the points with this value, e.g. --only algorithm=eulerian (repeatable).")] = None,
    progress: Progress = True,
) -> None:
    """Compile a config's (or a sweep's) kernels into the persistent cache that jit: cached loads.

    One fresh process per set of kernels (a one-frame warm run on a tiny scene); a set already in
    the cache loads instead of compiling. Changes no result: jit: cached trials then find their kernels,
    and their first frame loads machine code only. Exit 1 where a kernel set failed to compile.
    """
    from . import api
    from .diskfull import DiskFull
    from .strict import ConfigError

    err, stdout = _consoles()
    try:
        rows = api.warmup(config, set_ or [], only=only or [], progress=progress, console=err)
    except ConfigError as exc:
        _fail(str(exc))
    except DiskFull as exc:
        _stopped(exc)
    for row in rows:
        typer.echo(f"{row['config']} ({row['algorithm']}): {row['status']}, {row['seconds']:.1f} s")
    failed = [row for row in rows if row["status"] != "ok"]
    typer.echo(f"{len(rows) - len(failed)} of {len(rows)} kernel set(s) in {rows[0]['cache'] if rows else 'the cache'}")
    raise typer.Exit(code=1 if failed else 0)


@app.command()
def stability(
    out: Annotated[Optional[Path], typer.Option(
        "--out", help="Results folder, new or empty (default: results/stability-<timestamp>).")] = None,
    formulation: Annotated[Optional[list[str]], typer.Option(
        "--formulation", help="SPH formulation(s) to measure (repeatable; default: mueller and wcsph).")] = None,
    across: Annotated[Optional[list[int]], typer.Option(
        "--across", help="Particles across the dam break's column (repeatable; default: 20, 40, 80).")] = None,
    sound: Annotated[Optional[list[float]], typer.Option(
        "--sound", help="c0 over the reference speed sqrt(2 g H) (repeatable; default: 5, 10, 20, 40; 10 is "
                        "stiffness: auto).")] = None,
    until: Annotated[float, typer.Option("--until", help="Run each test to T = t sqrt(2 g / a) = UNTIL.")] = 2.0,
    ratio: Annotated[float, typer.Option("--ratio", help="Bisect until the stable and unstable dt are this close.")] = 1.05,
    workers: Annotated[int, typer.Option("--workers", help="Points measured at once, each in its own process "
                                                           "(one thread).")] = 2,
    progress: Annotated[bool, typer.Option("--progress/--no-progress", help="Show a progress bar (points).")] = True,
) -> None:
    """Measure each SPH formulation's stability region on the dam break, beside substeps: auto's bound.

    Per formulation, resolution and stiffness: the largest stable dt (one step a frame) by
    bisection, the bound substeps: auto uses (acoustic CFL, force, viscous) and the largest step
    auto takes; unstable is a non-finite value, a particle outside the box, or a particle
    compressed more than 50% above rest. Writes stability.csv (each point as it ends),
    stability.png/svg, meta.json and report.md (last) to --out.
    """
    from . import stability as study
    from .diskfull import DiskFull
    from .strict import ConfigError

    err, stdout = _consoles()
    out = out or Path("results") / f"stability-{_dt.datetime.now():%Y%m%d-%H%M%S}"
    try:
        paths = study.run_study(out, formulation or study.FORMULATIONS, across or study.ACROSS, sound or study.SOUND,
                                workers=workers, until=until, ratio=ratio, progress=progress, console=err)
    except ConfigError as exc:
        _fail(str(exc))
    except DiskFull as exc:
        _stopped(exc)
    except (RuntimeError, ValueError) as exc:  # a point found no limit, or its run failed
        typer.echo(f"fluidsim: error: a stability point failed: {exc}; the finished points are in "
                   f"{out / 'stability.csv'}", err=True)
        raise typer.Exit(code=1)
    report = paths[-1].read_text()
    for line in report.splitlines():
        if line.startswith("- "):
            typer.echo(line[2:])
    typer.echo(f"wrote {paths[-1]}")


@app.command()
def scenes(
    name: Annotated[Optional[str], typer.Argument(help="Show one scene (default: all).", show_default=False)] = None,
) -> None:
    """List the scenes: their parameters, what they require, and the stages each algorithm runs.

    Stages are those of the solver's default parameters; zero viscosity or diffusion in solver:
    drops the matching diffusion solve. Each solver default is listed with where it comes from:
    the essay's setting, or the measurement that chose it. Algorithms and scenes of installed
    plugins are listed with fluidsim's own, and the plugins last (and any that failed to load).
    """
    from .registry import FAMILY, PARAMS, SCENES, default_origin, scene_solver_defaults, stage_names

    if name is not None and name not in SCENES:
        _fail(f"scene: unknown scene {name!r}; choose one of {', '.join(SCENES)}")
    for scene in ([SCENES[name]] if name else SCENES.values()):
        typer.echo(f"{scene.name}: {scene.description}")
        for family, variant in scene.variants.items():
            params = variant.params()
            requires = variant.requires(params)
            typer.echo(f"  on {dict(grid='grids').get(family, family)} ({', '.join(a for a, f in FAMILY.items() if f == family)}):")
            typer.echo(f"    requires: {', '.join(requires.words()) or 'nothing beyond a closed box'}")
            typer.echo("    scene_params:")
            for key, field in variant.params.model_fields.items():
                typer.echo(f"      {key} = {getattr(params, key)!r}: {field.description}")
            for algorithm in (a for a, f in FAMILY.items() if f == family and not scene.refusal(a)):
                here = scene_solver_defaults(algorithm, requires)
                names = stage_names(algorithm, PARAMS[algorithm](**here), requires)
                changed = f" (this scene's defaults: {', '.join(f'{k} = {v!r}' for k, v in here.items())})" if here else ""
                typer.echo(f"    {algorithm} frame: {' -> '.join(names)}{changed}")
        refused = [a for a in FAMILY if scene.refusal(a)]
        if refused:
            typer.echo(f"  not on: {', '.join(refused)}")
        typer.echo("")
    typer.echo("Solver defaults (each the essay's setting or the best measured one, before a scene's own above; "
               "the essay's own are pinned in configs/essay*.yaml):")
    shown = [a for a in FAMILY if name is None or not SCENES[name].refusal(a)]
    for algorithm in shown:
        typer.echo(f"  {algorithm}:")
        for key, field in PARAMS[algorithm].model_fields.items():
            typer.echo(f"    {key} = {field.default!r} ({default_origin(algorithm, key)})")
    from .plugins import FAILED, LOADED

    if LOADED or FAILED:
        typer.echo("Plugins (docs/plugins.md):")
        for plugin in LOADED:
            typer.echo(f"  {plugin.distribution or '?'} {plugin.version}: {', '.join(plugin.added)} "
                       f"({plugin.group} = {plugin.value})")
        for line in FAILED:
            typer.echo(f"  {line.removeprefix('fluidsim: ')}")


@app.command()
def render(
    config: Annotated[Path, typer.Argument(help="YAML config of one run (no sweep lists).", show_default=False)],
    set_: SetOption = None,
    frames: Annotated[Optional[str], typer.Option(
        "--frames", help="A count (20: frames 0..20, 0 the initial state) or a list (0,5,10); default: the config's frames.")] = None,
    out: Annotated[Optional[Path], typer.Option(
        "--out", help="FILE.gif (the animation only) or a folder for PNG frames and animation.gif "
                      "(default: results/<name>/render-<timestamp>).")] = None,
    progress: Progress = True,
) -> None:
    """Pictures of the fluid: density and streamlines, quadtree leaves, particles by density.

    The solver runs untimed in this process; nothing here is a measurement.
    """
    from .config import load_config
    from .strict import ConfigError
    from .render import RenderError, parse_frames

    try:
        cfg = load_config(config, set_ or [])
        if cfg.sweep:
            raise ConfigError(f"{config}: sweep: render takes one configuration; pick one value with --set")
        wanted = parse_frames(frames if frames is not None else str(cfg.frames))
    except (ConfigError, RenderError) as exc:
        _fail(str(exc))
    target = out or Path("results") / cfg.name / f"render-{_dt.datetime.now().strftime('%Y%m%d-%H%M%S')}"
    if target.suffix.lower() != ".gif":
        _check_out(target)
    elif target.exists():
        _fail(f"--out (out=): {target} already exists; choose a new file")
    from .render import render as draw_frames

    err, _ = _consoles()
    written = draw_frames(cfg, wanted, target, progress=progress, console=err)
    typer.echo(f"wrote {len(written)} file(s): {written[-1]}" + (f" and {written[0].parent}/frame_*.png" if len(written) > 1 else ""))


@app.command()
def compare(
    a: Annotated[Path, typer.Argument(help="The baseline: a results folder (or a folder of them).", show_default=False)],
    b: Annotated[Path, typer.Argument(help="The results to compare with it.", show_default=False)],
    out: Annotated[Optional[Path], typer.Option("--out", help="Where compare.md, compare.csv and the figure go "
                                                             "(default: results/compare/<timestamp>).")] = None,
    fail_above: Annotated[Optional[float], typer.Option(
        "--fail-above", metavar="PCT", min=0, help="Exit 1 where a point is significantly slower in B by more than "
                                                   "PCT percent (the 95% interval's lower end above 1 + PCT/100).")] = None,
) -> None:
    """Steady medians of B against A, point by point, with 95% bootstrap intervals over trials.

    Points are what the sets share (algorithm, scene, n, swept parameters); points in one set only
    are listed. Exit 1 with --fail-above on a significant slowdown beyond it, so CI can use it.
    """
    from .report.build import ReportError
    from .report.compare import write

    for name, path in (("A", a), ("B", b)):
        if not path.is_dir():
            _fail(f"{name}: {path} is not a folder; pass a results folder written by `fluidsim run` or `fluidsim sweep`")
    target = out or Path("results") / "compare" / _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    try:
        text, code = write(a, b, target, fail_above)
    except ReportError as exc:
        _fail(str(exc))
    typer.echo(text)
    typer.echo(f"wrote {target / 'compare.md'}")
    raise typer.Exit(code=code)


def _print_sweep_summary(out: Path, console) -> None:
    from rich.table import Table

    from .results import ResultsFolder

    runs = ResultsFolder(out).read_runs()
    table = Table(title=f"{out}")
    for column in ("run", "algorithm", "n", "trials", "median ms", "steady mean ms", "first ms", "status"):
        table.add_column(column, justify="left" if column in ("run", "algorithm", "status") else "right")
    for run, group in runs.groupby("run", sort=False):
        bad = int((group["status"] != "ok").sum())
        table.add_row(str(run), str(group["algorithm"].iloc[0]), str(group["n"].iloc[0]), str(len(group)),
                      f"{group['median_ms'].median():.2f}", f"{group['steady_mean_ms'].mean():.2f}",
                      f"{group['first_frame_ms'].mean():.1f}", "ok" if not bad else f"{bad} failed")
    console.print(table)


def _print_summary(out: Path, console) -> None:
    from rich.table import Table

    from .results import ResultsFolder

    runs = ResultsFolder(out).read_runs()
    # a cold trial that compiled ahead did so before its frames: its seconds shown beside theirs
    ahead = "ahead_jit_ms" in runs.columns and bool((runs["ahead_jit_ms"].fillna(0) > 1).any())
    table = Table(title=f"{out}")
    columns = ("algorithm", "n", "trial", "first ms", "mean ms", "median ms", "steady mean ms", "compile ms",
               *(("ahead ms",) if ahead else ()), "Hz", "status")
    for column in columns:
        table.add_column(column, justify="left" if column in ("algorithm", "status") else "right")
    for row in runs.itertuples():
        table.add_row(row.algorithm, str(row.n), str(row.trial), f"{row.first_frame_ms:.2f}", f"{row.mean_ms:.2f}",
                      f"{row.median_ms:.2f}", f"{row.steady_mean_ms:.2f}", f"{row.compile_ms:.1f}",
                      *((f"{row.ahead_jit_ms:.1f}",) if ahead else ()), f"{row.frame_rate_hz:.0f}", str(row.status))
    console.print(table)


@app.command()
def report(
    results_dir: Annotated[Path, typer.Argument(help="A results folder, or a folder of results folders.")],
    out: Annotated[Optional[Path], typer.Option("--out", help="Where report.md goes (default: RESULTS_DIR).")] = None,
    n: Annotated[Optional[int], typer.Option(
        "--n", help="N of the raw tables, warm-up and stage figures (default: the essay's 12544 if run, else the largest common N).")] = None,
    pyperf: Annotated[Optional[Path], typer.Option(
        "--pyperf", metavar="FILE.json", help="Also write steady frame times as a pyperf suite (needs the pyperf extra).")] = None,
) -> None:
    """Write report.md: the essay's Table 1, Graphs 1-4, Tables 2-5, warm-up, stages and memory.

    Tables also go to CSV and figures to PNG and SVG beside report.md. Compiles nothing.
    """
    from .report.build import ReportError, build

    try:
        path = build(results_dir, out or results_dir, n=n, pyperf=pyperf,
                     warn=lambda line: typer.echo(f"fluidsim: warning: {line}", err=True))
    except ReportError as exc:
        _fail(str(exc))
    typer.echo(f"wrote {path}")
