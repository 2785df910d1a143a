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
    "--set", metavar="KEY=VALUE", help="Override a config key, e.g. --set n=4096 --set solver.iterations=20 (repeatable).")]


def _fail(message: str) -> None:
    typer.echo(f"fluidsim: error: {message}", err=True)
    raise typer.Exit(code=2)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"fluidsim {__version__}")
        raise typer.Exit()


@app.callback()
def main(version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                               help="Print the version and exit.")] = False) -> None:
    """fluidsim: a Numba-JIT experiment runner for four fluid algorithms."""


@app.command()
def run(
    config: Annotated[Path, typer.Argument(help="YAML config of one run (no sweep lists).", show_default=False)],
    set_: SetOption = None,
    out: Annotated[Optional[Path], typer.Option("--out", help="Results folder (default: results/<name>/<timestamp>).")] = None,
    save_state: Annotated[bool, typer.Option("--save-state", help="Write each trial's final state to state/*.npz.")] = False,
    progress: Annotated[bool, typer.Option("--progress/--no-progress", help="Show a progress bar.")] = True,
) -> None:
    """Run T trials of F frames of one configuration, each trial in a fresh process."""
    from rich.console import Console

    from .config import ConfigError, load

    try:
        cfg = load(config, set_ or [])
    except ConfigError as exc:
        _fail(str(exc))
    if cfg.sweep:
        _fail(f"{config}: sweep: `fluidsim run` takes one configuration; remove the sweep: block "
              "or pick one value with --set")
    if out is None:
        stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        out = Path("results") / cfg.name / stamp
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        _fail(f"--out: {out} already exists and is not an empty folder; choose a new folder")
    from .runner.run import run_config

    console = Console(stderr=True)
    code = run_config(cfg, out, save_state=save_state, progress=progress, config_path=str(config), console=console)
    stdout = Console()
    _print_summary(out, stdout if stdout.is_terminal else Console(width=160))
    raise typer.Exit(code=code)


def _print_summary(out: Path, console) -> None:
    from rich.table import Table

    from .results import ResultsFolder

    runs = ResultsFolder(out).read_runs()
    table = Table(title=f"{out}")
    for column in ("algorithm", "n", "trial", "first ms", "mean ms", "median ms", "steady mean ms", "compile ms", "Hz", "status"):
        table.add_column(column, justify="left" if column in ("algorithm", "status") else "right")
    for row in runs.itertuples():
        table.add_row(row.algorithm, str(row.n), str(row.trial), f"{row.first_frame_ms:.2f}", f"{row.mean_ms:.2f}",
                      f"{row.median_ms:.2f}", f"{row.steady_mean_ms:.2f}", f"{row.compile_ms:.1f}",
                      f"{row.frame_rate_hz:.0f}", str(row.status))
    console.print(table)


@app.command()
def report(
    results_dir: Annotated[Path, typer.Argument(help="A results folder, or a folder of results folders.")],
    out: Annotated[Optional[Path], typer.Option("--out", help="Where report.md goes (default: RESULTS_DIR).")] = None,
) -> None:
    """Write report.md: the essay's Table 1 for the runs found under RESULTS_DIR."""
    from .report.build import ReportError, build

    try:
        path = build(results_dir, out or results_dir)
    except ReportError as exc:
        _fail(str(exc))
    typer.echo(f"wrote {path}")
