"""Where each SPH formulation's explicit step goes unstable, measured, beside the bound
``substeps: auto`` keeps to (issue 28).

The study runs the dam break (sph-grid, one thread) with one step a frame of a fixed dt to the
simulation's T = t sqrt(2 g / a) = ``until`` (2 by default), and finds the largest stable dt by
bisection: grow dt by 2 from the bound of the first state until a run is unstable, then halve the
bracket (in log dt) until its ends are within ``ratio``. Bisection assumes stability is monotone
in dt: one stable dt above an unstable one would be missed (the table keeps every test).

Unstable (``instability``) is, after any step: a non-finite position, velocity or density; a fluid
particle outside the box (WCSPH: a wall failed to hold one, counted by its clamp); or a fluid
particle compressed more than DENSITY_BOUND above the rest density. Measured (results/stability):
the runs ``substeps: auto`` takes compress at most 0.03-2.6% (WCSPH) and 10-23% (Mueller, whose
summation density piles up where the column hits the wall), the largest stable fixed steps 2-11%
and 23-40%; a run past the limit clumps. The bound is 50%: at 100% the limits are the same, at
300% Mueller's moves up one bisection step (4%), a run that collapses without a NaN by T = 2.

Beside the measured limit each point records the bound ``substeps: auto`` uses (the smallest of
the acoustic CFL limit cfl h / (c + max|v|), the force limit 0.25 sqrt(h / max|a|) and the viscous
limit 0.125 h^2 / nu, evaluated on the first state, with each part) and the largest step ``auto``
actually takes on the same dam break (frames of ``frame_dt``, to the same T): the margin is the
measured limit over that step. Orchestration only: the solvers' kernels do the work.
"""
from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

DENSITY_BOUND = 0.5
"""A fluid particle at more than (1 + DENSITY_BOUND) rho0 is unstable: above what any stable run
of the study reached (WCSPH 11%, Mueller 40%), below what a run past the limit reaches."""

ACROSS = (20, 40, 80)
SOUND = (5.0, 10.0, 20.0, 40.0)
"""c0 over the scene's reference speed sqrt(2 g H); 10 is both formulations' ``stiffness: auto``."""
FORMULATIONS = ("mueller", "wcsph")
UNTIL = 2.0
FRAME_DT = 0.004
RATIO = 1.05


def assess(solver, hits_before: int = 0) -> tuple[str | None, float]:
    """(why the solver's state is unstable or None, its largest fluid density over rho0 less 1),
    from one read of the fluid's arrays. Unstable: non-finite, a fluid particle outside the box
    (or a WCSPH wall's clamp that caught one since ``hits_before`` clamps), or a fluid particle
    compressed above (1 + DENSITY_BOUND) rho0."""
    x, y, vx, vy, rho = solver._fluid_arrays()
    if not (np.isfinite(x).all() and np.isfinite(y).all() and np.isfinite(vx).all() and np.isfinite(vy).all()
            and np.isfinite(rho).all()):
        return "non-finite", math.nan
    squeezed = float(rho.max()) / solver.params.rest_density - 1.0
    size = solver.size_value
    outside = int(np.count_nonzero((x < 0) | (x > size) | (y < 0) | (y > size)))
    if outside:
        return f"{outside} particle(s) outside the box", squeezed
    clamps = int(getattr(solver, "wall_hits", 0)) - hits_before
    if clamps > 0:
        return f"{clamps} wall clamp(s): the wall particles failed to hold the fluid", squeezed
    if squeezed > DENSITY_BOUND:
        return f"compressed {squeezed:.1%} above rho0 (bound {DENSITY_BOUND:.0%})", squeezed
    return None, squeezed


def instability(solver, hits_before: int = 0) -> str | None:
    """Why the solver's state is unstable (assess), or None."""
    return assess(solver, hits_before)[0]


def largest_stable(stable: Callable[[float], bool], start: float, ratio: float = RATIO, grow: float = 2.0,
                   limit: int = 40) -> tuple[float, float]:
    """(lo, hi): the largest dt found stable and the smallest found unstable, hi / lo <= ratio,
    by growing (or shrinking) from ``start`` by ``grow`` and then bisecting in log dt."""
    if not ratio > 1:
        raise ValueError(f"ratio must be above 1 (got {ratio})")
    lo = hi = None
    dt = start
    for _ in range(limit):
        if stable(dt):
            lo = dt
            if hi is not None:
                break
            dt *= grow
        else:
            hi = dt
            if lo is not None:
                break
            dt /= grow
    else:
        raise RuntimeError(f"no stability limit between {start / grow ** limit:g} and {start * grow ** limit:g}")
    while hi / lo > ratio:
        mid = math.sqrt(lo * hi)
        if stable(mid):
            lo = mid
        else:
            hi = mid
    return lo, hi


@functools.lru_cache(maxsize=None)
def reference_speed(across: int) -> float:
    """The dam break's reference speed sqrt(2 g H) (H the top particle's height) at this
    resolution: ``stiffness: auto`` is (10 x it)^2."""
    from .config import validate
    from .registry import SCENES

    config = validate({"name": "stability", "algorithm": "sph-grid", "scene": "dam_break", "n": 2 * across * across})
    fields = SCENES["dam_break"].initial("sph-grid", config.scene_params_model(), config.n, 0)
    return float(fields["reference_speed"])


def _config(formulation: str, across: int, sound: float, dt: float, substeps, threads: int = 1):
    from .config import validate

    stiffness = (sound * reference_speed(across)) ** 2
    return validate({"name": "stability", "algorithm": "sph-grid", "scene": "dam_break", "n": 2 * across * across,
                     "dt": dt, "threads": threads,
                     "solver": {"formulation": formulation, "substeps": substeps, "stiffness": stiffness}})


def _steps(config, until: float) -> int:
    params = config.scene_params_model()
    t_end = until / math.sqrt(2 * math.hypot(*params.gravity) / (params.width * params.size))
    return max(1, math.ceil(t_end / config.dt - 1e-9))


@dataclass
class Test:
    dt: float
    stable: bool
    reason: str
    steps: int
    seconds: float
    peak_compression: float


def try_dt(formulation: str, across: int, sound: float, dt: float, until: float = UNTIL) -> Test:
    """One run of one step a frame at dt to T = until; unstable at the first step that is."""
    from .runner.frames import build_solver

    config = _config(formulation, across, sound, dt, 1)
    solver = build_solver(config, threads=1)
    steps, start, peak, hits = _steps(config, until), time.perf_counter(), 0.0, solver.wall_hits
    for step in range(1, steps + 1):
        solver.step(dt)
        reason, squeezed = assess(solver, hits)
        if reason:
            return Test(dt, False, f"step {step} of {steps}: {reason}", step, time.perf_counter() - start, math.nan)
        peak = max(peak, squeezed)
    return Test(dt, True, "stable", steps, time.perf_counter() - start, peak)


def auto_steps(formulation: str, across: int, sound: float, frame_dt: float = FRAME_DT, until: float = UNTIL) -> dict:
    """``substeps: auto`` on the same dam break: its bound on the first state (and each part) and
    the largest and smallest step it takes, frames of frame_dt to T = until, checked for
    instability after each frame (its substeps are within the bound by construction)."""
    from .runner.frames import build_solver

    config = _config(formulation, across, sound, frame_dt, "auto")
    solver = build_solver(config, threads=1)
    first = bound_parts(solver)
    largest, smallest, substeps, reason, peak, hits = 0.0, math.inf, [], None, 0.0, solver.wall_hits
    for _ in range(_steps(config, until)):
        solver.step(frame_dt)
        step = frame_dt / solver.last_substeps
        largest, smallest = max(largest, step), min(smallest, step)
        substeps.append(solver.last_substeps)
        found, squeezed = assess(solver, hits)
        reason, peak = reason or found, max(peak, squeezed)
    return {**first, "auto_largest_step": largest, "auto_smallest_step": smallest,
            "auto_substeps_total": int(np.sum(substeps)), "auto_outcome": reason or "stable",
            "auto_peak_compression": peak}


def bound_parts(solver) -> dict:
    """The bound ``substeps: auto`` uses on the solver's state, its three parts and its cfl."""
    parts = solver.dt_limits()
    return {"h": solver.h_value, "c0": solver.sound_speed, "cfl": solver.params.cfl, "bound": min(parts.values()),
            **parts}


def measure_point(formulation: str, across: int, sound: float, until: float = UNTIL, ratio: float = RATIO,
                  frame_dt: float = FRAME_DT) -> dict:
    """One point of the study: the measured limit (bisection), auto's bound and steps, the margin."""
    start = time.perf_counter()
    auto = auto_steps(formulation, across, sound, frame_dt, until)
    tests: list[Test] = []

    def stable(dt):
        tests.append(try_dt(formulation, across, sound, dt, until))
        return tests[-1].stable

    lo, hi = largest_stable(stable, auto["bound"], ratio)
    failed = min((t for t in tests if not t.stable), key=lambda t: t.dt)
    kept = max((t for t in tests if t.stable), key=lambda t: t.dt)
    return {"formulation": formulation, "across": across, "n": 2 * across * across, "sound": sound, **auto,
            "stable_dt": lo, "unstable_dt": hi, "measured_courant": lo * auto["c0"] / auto["h"],
            "limit_over_bound": lo / auto["bound"], "margin": lo / auto["auto_largest_step"],
            "failure": failed.reason, "limit_peak_compression": kept.peak_compression, "tests": len(tests),
            "seconds": time.perf_counter() - start, "history": ";".join(f"{t.dt:.4g}:{'ok' if t.stable else 'x'}" for t in tests)}


def _point(args):
    return measure_point(*args)


def study(formulations=FORMULATIONS, across=ACROSS, sound=SOUND, workers: int = 2, until: float = UNTIL,
          ratio: float = RATIO, on_point: Callable[[dict], None] | None = None) -> list[dict]:
    """Every (formulation, across, c0) point, on ``workers`` processes (each one thread), the
    costliest first so that the pool ends together; ``on_point`` sees each row as it ends. A
    failed point stops the others and raises."""
    import concurrent.futures as cf
    import multiprocessing

    points = [(f, a, s, until, ratio) for f in formulations for a in across for s in sound]
    points.sort(key=lambda p: -(p[1] ** 3 * p[2]))  # cost ~ particles x steps ~ across^3 x c0
    rows = []
    if workers <= 1:
        for p in points:
            rows.append(_point(p))
            if on_point:
                on_point(rows[-1])
    else:
        pool = cf.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))
        try:
            for future in cf.as_completed([pool.submit(_point, p) for p in points]):
                rows.append(future.result())
                if on_point:
                    on_point(rows[-1])
        except BaseException:  # a point failed, or the user stopped it: stop the others now
            for process in list(getattr(pool, "_processes", {}).values()):
                process.terminate()
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()
    order = {f: i for i, f in enumerate(formulations)}
    return sorted(rows, key=lambda r: (order[r["formulation"]], r["across"], r["sound"]))


COLUMNS = ("formulation", "across", "n", "sound", "c0", "h", "cfl", "stable_dt", "unstable_dt", "measured_courant", "bound",
           "acoustic", "force", "viscous", "limit_over_bound", "auto_largest_step", "auto_smallest_step", "margin",
           "auto_substeps_total", "auto_outcome", "auto_peak_compression", "limit_peak_compression", "failure",
           "tests", "seconds", "history")


def summary_lines(rows: list[dict]) -> list[str]:
    """What the study shows, a line each: per formulation the measured Courant number's range,
    the smallest margin of ``substeps: auto`` and whether every auto run stayed stable."""
    lines = []
    for formulation in dict.fromkeys(r["formulation"] for r in rows):
        mine = [r for r in rows if r["formulation"] == formulation]
        worst = min(mine, key=lambda r: r["margin"])
        courant = [r["measured_courant"] for r in mine]
        unstable = [r for r in mine if r["auto_outcome"] != "stable"]
        lines.append(
            f"{formulation}: the largest stable step is {min(courant):.2f}-{max(courant):.2f} h / c0 (auto's acoustic "
            f"bound: cfl {worst.get('cfl', 0.4):g} h / (c + max|v|)); substeps: auto's largest step sits inside it by {worst['margin']:.2f}x at "
            f"the closest point ({worst['across']} across, c0 = {worst['sound']:g} x the reference speed), "
            + ("and every auto run stayed stable" if not unstable else
               f"and {len(unstable)} auto run(s) went unstable ({unstable[0]['auto_outcome']})"))
    return lines


def plot(rows: list[dict], out: Path, until: float = UNTIL) -> list[str]:
    """stability.png/svg: per formulation (a column each), the measured largest stable step
    against c0 over the reference speed, one line per resolution, beside the bound substeps: auto
    uses (first state) and the largest step auto took (top); the same limit as a Courant number
    dt c0 / h beside auto's cfl (bottom)."""
    from .report.plots import _pyplot, save

    plt = _pyplot()
    formulations = list(dict.fromkeys(r["formulation"] for r in rows))
    fig, axes = plt.subplots(2, len(formulations), figsize=(5.6 * len(formulations), 8.2), squeeze=False,
                             sharey="row", sharex=True, layout="constrained")
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    sounds = sorted({r["sound"] for r in rows})
    for column, formulation in enumerate(formulations):
        top, bottom = axes[0, column], axes[1, column]
        mine = [r for r in rows if r["formulation"] == formulation]
        for colour, across in zip(colours, sorted({r["across"] for r in mine})):
            line = sorted((r for r in mine if r["across"] == across), key=lambda r: r["sound"])
            sound = [r["sound"] for r in line]
            top.plot(sound, [r["stable_dt"] for r in line], "o-", color=colour, label=f"{across} across: measured limit")
            top.plot(sound, [r["bound"] for r in line], "s--", color=colour, mfc="none", lw=1,
                     label=f"{across} across: auto's bound")
            top.plot(sound, [r["auto_largest_step"] for r in line], "v:", color=colour, mfc="none", lw=1,
                     label=f"{across} across: auto's largest step")
            bottom.plot(sound, [r["measured_courant"] for r in line], "o-", color=colour, label=f"{across} across")
        cfl = mine[0].get("cfl", 0.4)
        bottom.axhline(cfl, color="k", ls="--", lw=1, label=f"auto's acoustic bound (cfl {cfl:g})")
        bottom.axhline(1.0, color="0.5", ls=":", lw=1, label="Courant number 1")
        top.set(xscale="log", yscale="log", ylabel="time step (s)", title=f"{formulation}: dam break to T = {until:g}")
        bottom.set(xscale="log", xlabel="c0 / reference speed sqrt(2 g H)", ylabel="largest stable dt c0 / h",
                   ylim=(0, None))
        for ax in (top, bottom):
            ax.set_xticks(sounds, [f"{s:g}" for s in sounds])
            ax.minorticks_off() if ax is bottom else None
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=6)
    return save(fig, out, "stability")


def write(rows: list[dict], out: Path, meta: dict) -> list[Path]:
    """stability.csv, stability.png/svg, meta.json and report.md under ``out``, each written
    atomically (report.md last: a folder with it is complete)."""
    import json

    import pandas as pd

    from .report.build import markdown
    from .results import atomic_write_text

    out.mkdir(parents=True, exist_ok=True)
    table = pd.DataFrame(rows, columns=list(COLUMNS))
    atomic_write_text(out / "stability.csv", table.to_csv(index=False))
    images = plot(rows, out, meta["until"])
    atomic_write_text(out / "meta.json", json.dumps(meta, indent=2, sort_keys=True) + "\n")
    shown = ["formulation", "across", "sound", "stable_dt", "measured_courant", "bound", "acoustic", "force",
             "viscous", "auto_largest_step", "margin", "auto_outcome", "auto_peak_compression",
             "limit_peak_compression", "failure"]
    text = "\n".join([
        "# SPH stability region: the dam break", "",
        f"The largest stable time step of each formulation (sph-grid, one step a frame of a fixed dt, to "
        f"T = t sqrt(2 g / a) = {meta['until']:g}), found by bisection to {meta['ratio']:g}x, at "
        + ", ".join(str(a) for a in meta["across"]) + " particles across the column and c0 = "
        + ", ".join(f"{s:g}" for s in meta["sound"]) + " x the reference speed sqrt(2 g H) (10 is `stiffness: "
        "auto`), beside the bound `substeps: auto` keeps to: the smallest of the acoustic limit cfl h / (c + "
        f"max|v|) (cfl {rows[0].get('cfl', 0.4):g}), the force limit 0.25 sqrt(h / max|a|) and the viscous limit 0.125 h^2 / nu, on the "
        f"first state (`bound`, its parts beside), and the largest step auto took on the same dam break (frames of "
        f"{meta['frame_dt'] * 1e3:g} ms to the same T). `margin` is the measured limit over that step.", "",
        f"Unstable, after any step: a non-finite value; a fluid particle outside the box (WCSPH: a wall particle "
        f"layer that failed to hold one); or a fluid particle compressed more than {DENSITY_BOUND:.0%} above rho0. "
        "`auto_peak_compression` and `limit_peak_compression` are the largest compression of the auto run and of "
        "the largest stable run.", "",
        *[f"- {line}" for line in summary_lines(rows)], "",
        f"![stability]({images[0]})", "",
        markdown(table[shown]), "",
        f"Measured on {meta['cpu']} ({meta['workers']} worker process(es), one thread each), "
        f"{meta['seconds'] / 60:.1f} min in all, fluidsim {meta['version']}. Every bisection test is in "
        "`stability.csv` (`history`: dt:ok or dt:x).", ""])
    atomic_write_text(out / "report.md", text)
    return [out / "stability.csv", *(out / name for name in images), out / "meta.json", out / "report.md"]


def run_study(out: Path, formulations=FORMULATIONS, across=ACROSS, sound=SOUND, workers: int = 2,
              until: float = UNTIL, ratio: float = RATIO, progress: bool = True, console=None) -> list[Path]:
    """The whole study into the empty or new folder ``out`` (``fluidsim stability``); bad input
    is one ConfigError line naming the option."""
    import datetime
    import os

    from . import __version__
    from .api import _check_out
    from .cpus import cpu_model
    from .strict import ConfigError

    _check_out(out)
    for name in formulations:
        if name not in FORMULATIONS:
            raise ConfigError(f"--formulation: {name!r} is not an SPH formulation; choose mueller or wcsph")
    for a in across:
        if a < 4:
            raise ConfigError(f"--across: {a} particles across the column is too few; use 4 or more (e.g. 20)")
    for s in sound:
        if not (math.isfinite(s) and s > 0):
            raise ConfigError(f"--sound: {s} is not a positive finite multiple of the reference speed (e.g. 10)")
    if not (math.isfinite(until) and until > 0):
        raise ConfigError(f"--until: {until} is not a positive finite T (e.g. 2)")
    if not (math.isfinite(ratio) and ratio > 1):
        raise ConfigError(f"--ratio: {ratio} must be a finite bracket ratio above 1 (e.g. 1.05)")
    if workers < 1:
        raise ConfigError(f"--workers: {workers} must be 1 or more")
    from .results import atomic_write_text
    from .runner.sweep import _progress

    out.mkdir(parents=True, exist_ok=True)  # before the study: an unwritable folder fails at once
    start, done = time.perf_counter(), []
    total = len(formulations) * len(across) * len(sound)

    def finished(row):  # every finished point on disk at once: a crash loses only those in flight
        import pandas as pd

        done.append(row)
        atomic_write_text(out / "stability.csv", pd.DataFrame(done, columns=list(COLUMNS)).to_csv(index=False))
        bar.update(task, advance=1, description=(f"{row['formulation']} {row['across']} across c0 {row['sound']:g}x: "
                                                 f"limit {row['stable_dt']:.3g} s"))

    with _progress(progress, console) as bar:
        task = bar.add_task("stability points", total=total)
        rows = study(formulations, across, sound, workers=min(workers, total), until=until, ratio=ratio,
                     on_point=finished)
    meta = {"formulations": list(formulations), "across": list(across), "sound": list(sound), "until": until,
            "ratio": ratio, "frame_dt": FRAME_DT, "density_bound": DENSITY_BOUND, "workers": min(workers, total),
            "cpu": cpu_model(), "cores": os.cpu_count(), "version": __version__,
            "finished": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "seconds": time.perf_counter() - start}
    return write(rows, out, meta)
