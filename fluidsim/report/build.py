"""``fluidsim report``: report.md, its tables as CSV, and its figures, from results folders.

Reads through ``results.py`` only (never runner, solvers or kernels), so it compiles nothing.
Failed trials (a status other than ok) and missing ones (planned in meta.json, absent from
runs.csv: a killed sweep) are listed in the report, never a reason to fail.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd

from ..metrics import SURGE_WINDOW
from ..results import ResultsError, ResultsFolder, atomic_write_text, reference_runs
from . import tables

ESSAY_N = 12544
"""The N of the essay's raw tables (Tables 2-5)."""


class ReportError(ValueError):
    """Nothing to report; the message says what is missing."""


def find_results(root: Path) -> list[ResultsFolder]:
    """Every results folder (one holding meta.json) at or under ``root``, sorted by path."""
    root = Path(root)
    if not root.is_dir():
        raise ReportError(f"{root}: not a folder; pass a results folder written by `fluidsim run` or `fluidsim sweep`")
    found = sorted({p.parent for p in root.rglob("meta.json")})
    if not found:
        raise ReportError(f"{root}: no results here (no meta.json at or below it); run `fluidsim sweep` first")
    return [ResultsFolder(p) for p in found]


def read_results(root: Path, problems: list[str] | None = None) -> tuple[pd.DataFrame, pd.DataFrame, dict[str, dict]]:
    """frames and runs of every folder under ``root`` (with a ``source`` column), and their metas.

    What cannot be read is left out and said in ``problems`` (a line each): a folder whose
    meta.json is not JSON, a CSV row cut short or damaged, and then every row of a trial whose
    frames are not all there (it counts as missing, as a killed sweep's trial does)."""
    root = Path(root)
    problems = [] if problems is None else problems
    frames, runs, metas = [], [], {}
    for folder in find_results(root):
        source = str(folder.path.relative_to(root)) if folder.path != root else "."
        try:
            metas[source] = folder.read_meta_checked()
        except ResultsError as exc:
            problems.append(f"{exc}; left out")
            continue
        folder_runs = folder.read_runs() if (folder.path / "runs.csv").is_file() else None  # whole trials only
        folder_frames = folder.read_frames() if (folder.path / "frames.csv").is_file() else None
        if folder_runs is not None:
            runs.append(folder_runs.assign(source=source))
        if folder_frames is not None:
            frames.append(folder_frames.assign(source=source))
        problems.extend(f"{folder.path}/{p}" for p in folder.problems)
    if not metas:
        raise ReportError(f"{root}: no results folder here could be read: " + "; ".join(problems))
    frames_df = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    runs_df = pd.concat(runs, ignore_index=True) if runs else pd.DataFrame(columns=["source", "run", "trial", "status", "algorithm", "n"])
    return frames_df, runs_df, metas


def load_profiles(root: Path) -> pd.DataFrame:
    """profiles.csv of every folder under ``root`` that has one (with a ``source`` column)."""
    root = Path(root)
    found = []
    for folder in find_results(root):
        rows = folder.read_profiles()
        if len(rows):
            source = str(folder.path.relative_to(root)) if folder.path != root else "."
            found.append(rows.assign(source=source))
    return pd.concat(found, ignore_index=True) if found else pd.DataFrame()


def _number(value: float) -> str:
    """Three significant figures, but never an exponent for a count of milliseconds or bytes."""
    if abs(value) >= 1000:
        return f"{value:,.0f}"
    if abs(value) >= 100:
        return f"{value:.0f}"
    return f"{value:.3g}"


def markdown(df: pd.DataFrame, floats: str | None = None) -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(map(str, cols)) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for row in df.itertuples(index=False):
        cells = []
        for value in row:
            if isinstance(value, (float, np.floating)):
                cells.append("" if pd.isna(value) else floats.format(value) if floats else _number(value))
            else:
                cells.append(str(value))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def chosen_n(frames: pd.DataFrame, requested: int | None) -> int:
    """The N of the raw tables, warm-up and stage figures: the one asked for, else the essay's
    12544 where every algorithm ran it, else the largest N every algorithm ran, else the largest."""
    sizes = frames.groupby("algorithm")["n"].apply(set)
    if requested is not None:
        if requested not in set(frames["n"]):
            raise ReportError(f"--n: no trial ran at n = {requested}; sizes here: {sorted(set(frames['n']))}")
        return requested
    common = set.intersection(*sizes) if len(sizes) else set()
    if ESSAY_N in common:
        return ESSAY_N
    return int(max(common)) if common else int(frames["n"].max())


def _write_csv(out: Path, name: str, df: pd.DataFrame) -> str:
    atomic_write_text(out / f"{name}.csv", df.to_csv(index=False))
    return f"{name}.csv"


def _image(names: list[str], alt: str) -> str:
    png = next(n for n in names if n.endswith(".png"))
    svg = next(n for n in names if n.endswith(".svg"))
    return f"![{alt}]({png})  \n([SVG]({svg}))"


def build(root: Path, out: Path, n: int | None = None, pyperf: Path | None = None, warn=None) -> Path:
    """Write ``out/report.md``, its CSV tables and figures; returns the report's path. What could
    not be read is left out, listed in the report, and passed line by line to ``warn``."""
    from . import plots

    if pyperf is not None:
        try:
            import pyperf as _pyperf  # noqa: F401  (checked before anything is written)
        except ImportError:
            raise ReportError("--pyperf: pyperf is not installed; pip install -e '.[pyperf]' in the fluidsim clone") from None
    unread: list[str] = []
    frames, runs, metas = read_results(root, unread)
    for line in unread:
        if warn is not None:
            warn(line)
    at = None if frames.empty else chosen_n(frames, n)  # a bad --n fails before anything is written
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    missing = tables.missing_trials(metas, runs)
    failed = runs[runs["status"] != "ok"] if len(runs) else runs
    lines = ["# fluidsim report", "",
             f"{len(metas)} results folder(s), {len(runs)} trial(s) recorded, {len(frames)} frame(s); "
             f"{len(failed)} failed trial(s), {len(missing)} missing.", ""]
    lines += _scenes(runs)
    if unread:
        lines += ["Left out, because it could not be read:", ""] + [f"- {line}" for line in unread] + [""]
    lines += _perturbed(metas)
    if len(failed) or len(missing):
        lines += _problems(failed, missing, out)
    if frames.empty:
        lines += ["No trial recorded any frame, so there is nothing to tabulate.", ""]
    else:
        lines += _sections(frames, runs, out, at, plots, metas)
        lines += _validation(frames, runs, load_profiles(root), out, plots)
    lines += _machine(metas, runs)
    if pyperf is not None:
        from .pyperf_export import PyperfMissing, export

        try:
            count = export(frames, runs, pyperf, metas)
        except PyperfMissing as exc:
            raise ReportError(str(exc)) from None
        lines += ["", f"pyperf: {count} benchmark(s) written to `{pyperf}` (steady frames as values, "
                  "warm-up frames as warm-ups).", ""]
    path = out / "report.md"
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path


def _problems(failed: pd.DataFrame, missing: pd.DataFrame, out: Path) -> list[str]:
    lines = []
    if len(failed):
        cols = ["source", "run", "algorithm", "n", "trial", "status"]
        lines += ["## Failed trials", "", "These trials ended with a status other than `ok`; the frames they "
                  "finished are in the tables below.", "", markdown(failed[cols]), "",
                  f"CSV: [{_write_csv(out, 'failed', failed[cols])}](failed.csv)", ""]
    if len(missing):
        lines += ["## Missing trials", "", "Planned in meta.json but absent from runs.csv (the sweep was "
                  "stopped); `fluidsim sweep --resume DIR` runs them.", "", markdown(missing), "",
                  f"CSV: [{_write_csv(out, 'missing', missing)}](missing.csv)", ""]
    return lines


def _validation(frames, runs, profiles: pd.DataFrame, out: Path, plots) -> list[str]:
    """Profiles and surge fronts over the published data, and each run's error against it."""
    fronts = frames[frames["surge_Z"].notna()] if "surge_Z" in frames.columns else frames.iloc[:0]
    if not len(profiles) and not len(fronts):
        return []
    table = tables.validation_table(frames, runs)
    return ["## Validation against published data", "",
            "The final state's profiles (`profiles.csv`) and the surge front's history (`frames.csv`) over the "
            "published data: the lid-driven cavity's centreline velocities against Ghia, Ghia & Shin's (1982) "
            "table of the run's own Reynolds number (1 / viscosity; a run with no table within 1% of it records "
            "none, and runs.csv's `validation` says so), the dam break's front against Martin & Moyce (1952), "
            "corrected for their gate (read at the run's T + `gate_shift`, 0.175 by default, as Lethe's validation "
            "does) and raw, and against Koshizuka & Oka (1996), raw. "
            "Each run's first trial is drawn; the table has every trial's errors, read pointwise over "
            f"1 <= T <= {SURGE_WINDOW:g} (the run's own T; an RMS can hide one bad frame): "
            "`martin_moyce_corrected_max`, the largest |error| against the corrected front (its RMS over "
            f"T <= {SURGE_WINDOW:g}: `martin_moyce_corrected_rms`), `martin_moyce_raw_max` the same against the raw "
            "front, `martin_moyce_small_corrected_max` against their smaller column, `koshizuka_oka_raw_max` "
            "against Koshizuka & Oka, and `max_height_ratio`, the highest particle over the column's height.", "",
            _image(plots.validation(profiles, fronts, out), "validation"), "", markdown(table), "",
            f"CSV: [{_write_csv(out, 'validation', table)}](validation.csv)", ""] + _convergence(frames, runs, out)


def _convergence(frames, runs, out: Path) -> list[str]:
    """The cavity's error against resolution at each Reynolds number, with the fitted order."""
    table = tables.convergence_table(frames, runs, tables.point_keys(runs))
    if not len(table):
        return []
    return ["### Convergence with the grid", "",
            "The final `ghia_rms` against Ghia's table of each Reynolds number at every grid side measured "
            "(median over trials), and the order p of a fit error ~ side^-p with its 95% interval (NaN with two "
            "sides). Ghia's own grid was 129^2 (257^2 from Re = 5000), so an error near their tables' precision "
            "is not a smaller error.", "", markdown(table), "",
            f"CSV: [{_write_csv(out, 'convergence', table)}](convergence.csv)", ""]


RAW_FRAMES = 20
"""Frames of each trial the report's raw tables show (the essay's Tables 2-5 have 10); raw.csv has all."""


def _sections(frames, runs, out: Path, at: int, plots, metas: dict) -> list[str]:
    keys = tables.point_keys(runs)
    differ = tables.sources_differ(metas)
    if differ:  # two machines, or before and after a change: never averaged into one row
        keys = [keys[0], "results", *keys[1:]]
        runs, frames = runs.assign(results=runs["source"]), frames.assign(results=frames["source"])
    frames = tables.with_keys(frames, runs, keys)
    stats = tables.trial_stats(frames, keys)
    t1 = tables.table1(frames, runs, keys)
    lines = [f"Rows are keyed by results folder (`results`): the folders differ in {differ}. "
             "`fluidsim compare A B` sets two of them side by side.", ""] if differ else []
    lines += ["## Table 1: time per frame", "",
             "Mean over all frames of all trials (the essay's statistic, warm-up frames included), beside the "
             "median, the mean of steady-state frames (no JIT work in the frame), the first frame and the "
             "compile time per trial. `essay_mean_ms` is the essay's Java figure (its mean also includes Java's "
             "warm-up frames); `speedup` = essay mean / this mean, `steady_speedup` = essay mean / this steady "
             "mean. A cold numba frame 1 compiles for seconds, far longer than Java's tiered JIT took to warm "
             "up, so by the essay's own statistic a 10-frame cold trial can be slower than the essay while "
             "every steady frame is faster.", "", markdown(t1), "",
             f"CSV: [{_write_csv(out, 'table1', t1)}](table1.csv)", ""]

    fits = tables.fits_table(frames, keys)
    _write_csv(out, "fits", fits)
    lines += ["## Graphs 1-4: time per frame against N", "",
              "Left: the essay's graph, the mean of all frames of each trial with the trend line of the "
              "algorithm's theoretical order (`a f(N) + b`), its equation and R². Right: the steady median of "
              "each trial on log-log axes, the fitted exponent with its 95% confidence interval (Student's t, "
              "one point per trial), and the theoretical order's slope over the same range.", ""]
    shown = fits[fits["sizes"] >= 2]
    cols = [c for c in fits.columns if c not in ("trend_a", "trend_b_ms")]
    lines += [markdown(fits[cols]), "", "CSV: [fits.csv](fits.csv)", ""]
    others = [k for k in keys if k != "n"]
    essay = tables.essay_table1()
    for k, fit in enumerate(shown.to_dict("records"), start=1):
        mask = np.logical_and.reduce([(stats[c] == fit[c]) | (stats[c].isna() & pd.isna(fit[c])) for c in others])
        stem = re.sub(r"[^A-Za-z0-9._-]+", "-", "graph_" + "_".join(str(fit[c]) for c in others if not pd.isna(fit[c])))
        names = plots.graph(stats[mask], fit, essay, keys, out, stem)
        lines += [f"### Graph {k}: {plots._label(fit, keys)}", "", _image(names, f"Graph {k}"), ""]
    if len(shown):
        lines += ["### All algorithms", "", _image(plots.scaling(stats, keys, out), "scaling"), ""]
    else:
        lines += ["(Fewer than two sizes per algorithm: no trend lines.)", ""]

    raw = tables.raw_table(frames, keys)
    _write_csv(out, "raw", raw)
    lines += [f"## Tables 2-5: raw time per frame at N = {at}", "",
              f"ms of each frame of each trial, the first {RAW_FRAMES} frames where a trial ran more (every frame "
              "of all sizes: [raw.csv](raw.csv)).", ""]
    for row, df in tables.groups(raw[raw["n"] == at], keys):
        body = df.drop(columns=keys).dropna(axis=1, how="all")
        more = len(body) - RAW_FRAMES
        lines += [f"### {plots._label({**row, 'n': at}, keys)}", "", markdown(body.head(RAW_FRAMES), "{:.2f}"), ""]
        if more > 0:
            lines += [f"({more} more frames in raw.csv.)", ""]
    warm = tables.warmup_table(frames, keys, runs)
    _write_csv(out, "warmup", warm)
    lines += ["## The JIT question: warm-up", "",
              "First-frame cost, the share of it spent in numba's JIT (`jit_share`: compiling or loading from "
              "the cache; `compile_share`: compiling only), frames with JIT work, and frames until steady state "
              f"(frames before the first from which every frame is within {tables.STEADY_WITHIN:g}x the median "
              "of the trial's second half; the same rule reads the essay's Java tables). Where trials compiled "
              "ahead (`compile: parallel`): `cold_start_ms`, every JIT cost up to the end of frame 1 (mean over "
              "all trials), `compiled_ahead`, how many of them did (the first cold trial of a kernel set "
              "compiles serially and records its kernel list), and their `ahead_jit_ms`, spent before the "
              "set-up, in no frame.", "",
              markdown(warm), "", "CSV: [warmup.csv](warmup.csv)", "",
              _image(plots.warmup(frames, tables.essay_raw(), keys, at, out), "warm-up"), ""]
    if "jit" in keys:
        lines += ["### JIT modes", "", _image(plots.jit_modes(warm, out, keys), "JIT modes"), ""]

    stage = tables.stages_table(frames, keys)
    _write_csv(out, "stages", stage)
    lines += [f"## Time per stage at N = {at}", "", "Median steady ms of each stage (all sizes: "
              "[stages.csv](stages.csv)).", "", _image(plots.stages(stage, keys, at, out), "stages"), "",
              markdown(stage[stage["n"] == at]), ""]
    trade = tables.trade_table(frames, keys, runs)
    if len(trade):
        cheapest = tables.cheapest_table(trade, keys)
        lines += ["## Speed against accuracy", "",
                  "Each point's steady median ms per frame against its error "
                  f"({', '.join(sorted(set(trade['metric'])))}: `ghia_rms` is the last frame's centreline RMS against "
                  "Ghia et al. (1982), `martin_moyce_corrected_max` the surge front's largest relative error against "
                  f"Martin & Moyce's (1952) gate-corrected front over 1 <= T <= {SURGE_WINDOW:g} "
                  f"(`martin_moyce_corrected_rms`, its RMS over T <= {SURGE_WINDOW:g}, where that was not recorded), "
                  "`reference_l2_*` the last frame's relative L2 difference from the sweep's reference run, "
                  "`reference_<label>_l2_*` from its reference of that label, each with a frontier of its own), "
                  "and the Pareto frontier: no cheaper setting is as accurate.", "",
                  _image(plots.trade(trade, keys, out), "trade"), ""]
        for meta in metas.values():
            for label, ref in reference_runs(meta).items():
                c = ref["config"]
                solver = ", ".join(f"{k}: {v}" for k, v in (c.get("solver") or {}).items())
                metric = f"reference_{label}_l2_*" if label else "reference_l2_*"
                lines += [f"Reference run{f' {label!r}' if label else ''} (`{metric}`): {c['algorithm']}, "
                          f"n = {c['n']}, {c['frames']} frames" + (f", solver {{{solver}}}" if solver else "")
                          + f"; steady median {ref.get('steady_median_ms') or float('nan'):.3g} ms per frame.", ""]
        lines += ["### Cheapest setting per error", "",
                  markdown(cheapest), "", markdown(trade), "",
                  f"CSV: [{_write_csv(out, 'trade', trade)}](trade.csv), [{_write_csv(out, 'cheapest', cheapest)}](cheapest.csv)", ""]
    lines += _across(trade, keys, out, plots)
    stability = tables.stability_table(frames, runs)
    lines += ["## Stability", "", "Every point's outcome: stable (every trial finite), finite with an explicit "
              "step beyond its bound in some frames, or the status of its first failed trial.", "",
              markdown(stability), "", f"CSV: [{_write_csv(out, 'stability', stability)}](stability.csv)", ""]
    subnormal = tables.subnormal_table(frames, runs)
    if len(subnormal):
        lines += ["## Subnormal values", "", f"Runs whose state held more than {tables.SUBNORMAL_NOTICE:.1%} subnormal "
                  "values in some frame (float32 below 1.2e-38: a decaying field's far end). Many x86 cores take a "
                  "slow path for every operation on one; `flush_subnormals: true` makes them zero (x86 FTZ and DAZ). "
                  "What they cost on a CPU: `benchmarks/bench_denormals.py`.", "", markdown(subnormal), "",
                  f"CSV: [{_write_csv(out, 'subnormals', subnormal)}](subnormals.csv)", ""]
    mem = tables.memory_table(frames, runs, keys)
    lines += ["## Memory per parcel", "", "The solver's state arrays (`nbytes()`) per live parcel at the last "
              "frame (quadtree: leaves), and the trial process's peak RSS.", "", markdown(mem), "",
              f"CSV: [{_write_csv(out, 'memory', mem)}](memory.csv)", "",
              _image(plots.memory(mem, keys, out), "memory"), ""]
    return lines


def _scenes(runs: pd.DataFrame) -> list[str]:
    """What the trials simulated: each scene, its description and its trial count."""
    if not len(runs) or "scene" not in runs.columns:
        return []
    from ..registry import SCENES

    counts = runs["scene"].value_counts(sort=False)
    described = [f"`{name}` ({count} trial(s)): {SCENES[name].description}" if name in SCENES
                 else f"`{name}` ({count} trial(s))" for name, count in counts.items()]
    if len(described) == 1:
        return [f"Scene: {described[0]}", ""]
    return ["Scenes:", "", *[f"- {line}" for line in described], ""]


def _across(trade: pd.DataFrame, keys: list[str], out: Path, plots) -> list[str]:
    """The frontier across algorithms for each error metric that two or more algorithms were
    measured with (the most common first): on a sweep over scenes, a frontier per scene."""
    lines = []
    for k, metric in enumerate(tables.shared_metrics(trade)):
        lines += _across_one(tables.across_table(trade, metric), keys, out, plots, "" if k == 0 else f"_{k + 1}")
    return lines


def _across_one(across: pd.DataFrame, keys: list[str], out: Path, plots, suffix: str) -> list[str]:
    across = across.dropna(axis=1, how="all")  # another scene's keys
    keys = [k for k in keys if k in across.columns]
    cheapest = tables.cheapest_across(across, keys)
    budget = tables.best_within_budget(across, keys)
    metric = across["metric"].iloc[0]
    scenes = sorted(set(across["scene"])) if "scene" in across.columns else []
    on = f" on `{', '.join(scenes)}`" if scenes else ""
    return [f"## Which algorithm for a given accuracy{on}" + (f" (`{metric}`)" if suffix else ""), "",
            f"Every algorithm's points on one error (`{metric}`, the last frame's), the frontier across them (no point "
            "of any algorithm is cheaper and at least as accurate), the cheapest setting for each error bound, and the "
            "most accurate within a frame budget of 16.7 ms and 33 ms (60 and 30 frames a second). The ms are steady "
            "medians of one frame, which advances the same simulated time on every algorithm when the sweep runs "
            "them at one `dt`.", "",
            _image(plots.across(across, tables.FRAME_BUDGETS_MS, tables.ERROR_BOUNDS, out, f"across{suffix}"),
                   "across"), "",
            "### The cheapest setting per error bound", "", markdown(cheapest), "",
            "### The most accurate within a frame budget", "", markdown(budget), "",
            "### The frontier", "", markdown(across[across["frontier"]]), "",
            f"CSV: [{_write_csv(out, f'across{suffix}', across)}](across{suffix}.csv), "
            f"[{_write_csv(out, f'across{suffix}_cheapest', cheapest)}](across{suffix}_cheapest.csv), "
            f"[{_write_csv(out, f'across{suffix}_budget', budget)}](across{suffix}_budget.csv)", ""]


def _hosts(runs: pd.DataFrame) -> list[str]:
    """Where the trials ran (host and machine per trial: a dask cluster can mix them)."""
    if not len(runs) or "host" not in runs.columns:
        return []
    machine = runs["machine"] if "machine" in runs.columns else pd.Series([""] * len(runs), index=runs.index)
    counted = pd.DataFrame({"host": runs["host"].fillna(""), "machine": machine.fillna("")}).value_counts(sort=False)
    return ["", "Trials ran on:", ""] + [f"- `{host}`{f' ({m})' if m else ''}: {count} trial(s)"
                                          for (host, m), count in sorted(counted.items())]


def _perturbed(metas: dict[str, dict]) -> list[str]:
    """The warning of folders whose trials ran more at once than their cores allow (meta.json's
    ``timing_perturbed``, written by ``--workers K`` on fewer than K + 1 cores)."""
    found = [(source, meta["timing_perturbed"]) for source, meta in metas.items() if meta.get("timing_perturbed")]
    return (["**Timings perturbed.** " + "; ".join(f"`{source}`: {why}" for source, why in found) + ".", ""]
            if found else [])


def _workers(meta: dict) -> str:
    if not meta.get("workers"):
        return ""
    return (f" with {meta['workers']} trial(s) at once (--workers: jit warm and off trials in reused worker "
            "processes, runs.csv's fresh_process says which)")


def _machine(metas: dict[str, dict], runs: pd.DataFrame | None = None) -> list[str]:
    lines = ["## Machine", ""]
    seen = set()
    for source, meta in metas.items():
        desc = (f"- `{source}`: {meta.get('cpu_model')} ({meta.get('cpu_count')} cores); python {meta.get('python')}, "
                f"numpy {meta.get('numpy')}, numba {meta.get('numba')}, llvmlite {meta.get('llvmlite')}, fluidsim "
                f"{meta.get('fluidsim')} ({meta.get('git_commit')}); {meta.get('platform')}; executor "
                f"{meta.get('executor', 'local')}{_workers(meta)}; started {meta.get('start')}, ended {meta.get('end')}, "
                f"status {meta.get('status')}")
        key = desc.split(": ", 1)[1].split("; started")[0]
        if key in seen and len(metas) > 4:
            continue
        seen.add(key)
        lines.append(desc)
    return lines + (_hosts(runs) if runs is not None else []) + [""]
