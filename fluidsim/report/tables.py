"""Tables computed from results files (pandas only).

Every function takes ``frames`` (frames.csv rows) and/or ``runs`` (runs.csv rows) with a
``source`` column naming the results folder, so trials of several folders never mix, and
``keys``: the columns that tell one measured point from another (``algorithm``, ``n``, and any
parameter that varies within an algorithm, such as ``jit``). A parameter another algorithm does
not have is NaN there, so every grouping keeps NaN keys (``dropna=False``).
"""
from __future__ import annotations

import re
from importlib import resources

import numpy as np
import pandas as pd

from ..registry import THEORY
from .fits import power_law, theoretical_slope, trend_line

TRIAL = ["source", "run", "trial"]
PARAMETERS = ("scene", "jit", "dt", "threads", "frames", "seed", "flush_subnormals")
"""runs.csv columns that may tell points apart (besides algorithm, n and solver.*)."""
NOT_STAGES = ("time_ns", "compile_ns", "jit_ns")
STEADY_WITHIN = 1.25
"""A frame is at steady state when it is within 25% of the trial's late median (frames_to_steady)."""


def _data(name: str) -> pd.DataFrame:
    with resources.files("fluidsim.data").joinpath(name).open() as handle:
        return pd.read_csv(handle, comment="#")


def essay_table1() -> pd.DataFrame:
    """The essay's Table 1 (shipped as fluidsim/data/essay_table1.csv, source in its header)."""
    return _data("essay_table1.csv")


def essay_raw() -> pd.DataFrame:
    """The essay's Tables 2-5 (fluidsim/data/essay_raw.csv): ms per frame, 3 trials, N = 12544."""
    return _data("essay_raw.csv")


def short_key(key: str) -> str:
    """A parameter column's name without its ``solver.`` or ``scene_params.`` prefix, for labels."""
    return key.removeprefix("solver.").removeprefix("scene_params.")


def sources_differ(metas: dict[str, dict]) -> str:
    """What the results folders differ in, of machine, commit and config ('' if one folder or none)."""
    if len(metas) < 2:
        return ""
    found = []
    for what, read in (("machine", lambda m: (m.get("cpu_model"), m.get("cpu_count"), m.get("platform"))),
                       ("commit", lambda m: m.get("git_commit")),
                       ("config", lambda m: repr(m.get("configs") or m.get("config")))):
        if len({repr(read(meta)) for meta in metas.values()}) > 1:
            found.append(what)
    return ", ".join(found)


def point_keys(runs: pd.DataFrame) -> list[str]:
    """algorithm, n, then each parameter column that takes more than one value within an algorithm."""
    keys = ["algorithm", "n"]
    candidates = [c for c in runs.columns if c in PARAMETERS or c.startswith(("solver.", "scene_params."))]
    for column in candidates:
        if runs.groupby("algorithm")[column].nunique(dropna=False).max() > 1:
            keys.append(column)
    return keys


def groups(df: pd.DataFrame, keys: list[str], drop: tuple[str, ...] = ("n",)):
    """(key values as a dict, rows) for each combination of ``keys`` but ``drop``, sorted."""
    others = [k for k in keys if k not in drop]
    for key, rows in df.groupby(others, sort=True, dropna=False):
        yield dict(zip(others, key if isinstance(key, tuple) else (key,))), rows


def with_keys(frames: pd.DataFrame, runs: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """frames with the key columns of their trial (from runs) and ``ms`` = time_ns / 1e6."""
    extra = [k for k in keys if k not in frames.columns]
    out = frames.merge(runs[TRIAL + extra], on=TRIAL, how="left") if extra else frames.copy()
    out["ms"] = out["time_ns"] / 1e6
    out["warmup"] = out["warmup"].astype(str).str.lower().isin(("true", "1"))
    return out


def frames_to_steady(ms: np.ndarray, within: float = STEADY_WITHIN) -> int:
    """Frames before the first frame from which every frame is within ``within`` x the median of
    the trial's second half (0: steady from frame 1). The same rule reads the essay's Java tables."""
    ms = np.asarray(ms, dtype=float)
    if ms.size == 0:
        return 0
    reference = np.median(ms[ms.size // 2:])
    above = np.nonzero(ms > within * reference)[0]
    return int(above[-1] + 1) if above.size else 0


def trial_stats(frames: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """One row per trial: mean (the essay's statistic), median, steady mean/median, first frame, JIT."""
    rows = []
    for key, df in frames.sort_values("frame").groupby(keys + TRIAL, sort=True, dropna=False):
        steady = df.loc[~df["warmup"], "ms"]
        first = df.iloc[0]
        rows.append({**dict(zip(keys + TRIAL, key)), "frames": len(df), "mean_ms": df["ms"].mean(),
                     "median_ms": df["ms"].median(), "steady_mean_ms": steady.mean() if len(steady) else np.nan,
                     "steady_median_ms": steady.median() if len(steady) else np.nan,
                     "first_frame_ms": first["ms"], "first_frame_jit_ms": first["jit_ns"] / 1e6,
                     "first_frame_compile_ms": first["compile_ns"] / 1e6, "compile_ms": df["compile_ns"].sum() / 1e6,
                     "jit_ms": df["jit_ns"].sum() / 1e6, "warmup_frames": int(df["warmup"].sum()),
                     "frames_to_steady": frames_to_steady(df["ms"].to_numpy())})
    return pd.DataFrame(rows)


ESSAY_SCENE = "random"
"""The scene the essay timed: its Table 1 figures compare only with runs of it."""


def table1(frames: pd.DataFrame, runs: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """Per point: the essay's mean ms per frame (all frames of all trials) and more.

    Columns: trials, mean_ms, frame_rate_hz, median_ms, steady_mean_ms, first_frame_ms,
    compile_ms (mean per trial), failed (trials whose status is not ok), and, where the essay
    measured the same point (its algorithm and N, on its random scene), essay_mean_ms, speedup = essay_mean_ms / mean_ms (the essay's
    statistic on both sides, warm-up included) and steady_speedup = essay_mean_ms / steady_mean_ms.
    """
    by = frames.groupby(keys, dropna=False)
    trials = trial_stats(frames, keys).groupby(keys, dropna=False)
    out = pd.DataFrame({
        "trials": by[TRIAL].apply(lambda df: len(df.drop_duplicates())),
        "mean_ms": by["ms"].mean(),
        "median_ms": by["ms"].median(),
        "steady_mean_ms": frames[~frames["warmup"]].groupby(keys, dropna=False)["ms"].mean(),
        "first_frame_ms": trials["first_frame_ms"].mean(),
        "compile_ms": trials["compile_ms"].mean(),
    })
    out["frame_rate_hz"] = 1000.0 / out["mean_ms"]
    failed = runs.assign(failed=runs["status"] != "ok").groupby(keys, dropna=False)["failed"].sum()
    out["failed"] = failed.reindex(out.index).fillna(0).astype(int)
    out = out.reset_index().merge(essay_table1()[["algorithm", "n", "essay_mean_ms"]], on=["algorithm", "n"], how="left")
    if "scene" in keys:  # the essay timed its random scene only: no figure for a point of another
        out.loc[out["scene"] != ESSAY_SCENE, "essay_mean_ms"] = np.nan
    elif "scene" in frames.columns:
        essays = frames.groupby(keys, dropna=False)["scene"].agg(lambda s: set(s) == {ESSAY_SCENE}).reset_index()
        out = out.merge(essays.rename(columns={"scene": "essays_scene"}), on=keys, how="left")
        out.loc[~out["essays_scene"].fillna(False).astype(bool), "essay_mean_ms"] = np.nan
    out["speedup"] = out["essay_mean_ms"] / out["mean_ms"]
    out["steady_speedup"] = out["essay_mean_ms"] / out["steady_mean_ms"]
    order = [*keys, "trials", "mean_ms", "frame_rate_hz", "median_ms", "steady_mean_ms",
             "first_frame_ms", "compile_ms", "essay_mean_ms", "speedup", "steady_speedup", "failed"]
    return out[order].sort_values(keys).reset_index(drop=True)


def raw_table(frames: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """The essay's Tables 2-5: ms of each frame (rows) of each trial (columns trial_1 ...) per point."""
    rows = []
    for key, df in frames.groupby(keys, sort=True, dropna=False):
        labels = {t: k + 1 for k, t in enumerate(df[TRIAL].drop_duplicates().itertuples(index=False))}
        wide = df.assign(column=[f"trial_{labels[t]}" for t in df[TRIAL].itertuples(index=False)])
        wide = wide.pivot_table(index="frame", columns="column", values="ms", aggfunc="first").reset_index()
        for column, value in zip(keys, key):
            wide[column] = value
        rows.append(wide)
    out = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame(columns=[*keys, "frame"])
    return out[[*keys, "frame", *sorted((c for c in out.columns if str(c).startswith("trial_")),
                                        key=lambda c: int(c.split("_")[1]))]]


def warmup_table(frames: pd.DataFrame, keys: list[str], runs: pd.DataFrame | None = None) -> pd.DataFrame:
    """The JIT question per point: first-frame cost, the compile share of it, frames to steady state.

    Means over trials, except frames_to_steady (median). ``jit_share`` counts compiling and
    loading from numba's cache; ``compile_share`` compiling only. Where ``runs`` has trials that
    compiled ahead (``compile: parallel``, runner.ahead), ``cold_start_ms`` (every JIT cost up
    to the end of frame 1, the mean over all trials), ``compiled_ahead`` (how many trials did)
    and their mean ``ahead_jit_ms`` (before the set-up, in no frame) are added, so that a frame 1
    without compile hides none. Essay rows (Java, N = 12544, its Tables
    2-5) are added, read with the same frames_to_steady rule.
    """
    stats = trial_stats(frames, keys)
    by = stats.groupby(keys, dropna=False)
    out = pd.DataFrame({
        "trials": by["trial"].size(),
        "first_frame_ms": by["first_frame_ms"].mean(),
        "first_frame_jit_ms": by["first_frame_jit_ms"].mean(),
        "first_frame_compile_ms": by["first_frame_compile_ms"].mean(),
        "steady_median_ms": by["steady_median_ms"].median(),
        "warmup_frames": by["warmup_frames"].mean(),
        "frames_to_steady": by["frames_to_steady"].median(),
    })
    out["jit_share"] = out["first_frame_jit_ms"] / out["first_frame_ms"]
    out["compile_share"] = out["first_frame_compile_ms"] / out["first_frame_ms"]
    out["first_over_steady"] = out["first_frame_ms"] / out["steady_median_ms"]
    # as text: a folder whose trials all compiled serially or not at all holds an empty (float) column
    parallel = (runs["compile"].astype(str).str.startswith("parallel")
                if runs is not None and "compile" in runs.columns else None)
    if parallel is not None and parallel.any():
        ahead = runs.assign(ahead=parallel)
        by_point = ahead.groupby(keys, dropna=False)
        out = out.join(pd.DataFrame({
            "cold_start_ms": by_point["cold_start_ms"].mean(),  # every trial, however it compiled
            "compiled_ahead": by_point["ahead"].sum().astype(int),  # of `trials`
            "ahead_jit_ms": ahead[ahead["ahead"]].groupby(keys, dropna=False)["ahead_jit_ms"].mean(),
        }))
    out = out.reset_index()
    out.insert(0, "source", "fluidsim")
    essay = []
    for (algorithm, n), df in essay_raw().groupby(["algorithm", "n"]):
        per = [g.sort_values("frame")["ms"].to_numpy() for _, g in df.groupby("trial")]
        late = float(np.median([np.median(p[len(p) // 2:]) for p in per]))
        first = float(np.mean([p[0] for p in per]))
        essay.append({"source": "essay (Java)", "algorithm": algorithm, "n": n, "trials": len(per),
                      "first_frame_ms": first, "steady_median_ms": late, "first_over_steady": first / late,
                      "frames_to_steady": float(np.median([frames_to_steady(p) for p in per]))})
    return pd.concat([out, pd.DataFrame(essay)], ignore_index=True)


def stage_columns(frames: pd.DataFrame) -> list[str]:
    return [c for c in frames.columns if c.endswith("_ns") and c not in NOT_STAGES]


def stages_table(frames: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """Per point and stage: median ms over steady frames, and its share of the frame's median."""
    rows = []
    stages = stage_columns(frames)
    for key, df in frames.groupby(keys, sort=True, dropna=False):
        steady = df[~df["warmup"]]
        steady = steady if len(steady) else df
        frame_ms = steady["ms"].median()
        for stage in stages:
            values = steady[stage].dropna()
            if values.empty:
                continue
            ms = float(values.median()) / 1e6
            rows.append({**dict(zip(keys, key)), "stage": stage.removesuffix("_ns"), "median_ms": ms,
                         "share": ms / frame_ms if frame_ms > 0 else np.nan})
    return pd.DataFrame(rows, columns=[*keys, "stage", "median_ms", "share"])


def memory_table(frames: pd.DataFrame, runs: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """Per point: state bytes (median over trials), live parcels at the last frame, bytes per parcel, peak RSS."""
    last = frames.sort_values("frame").groupby(TRIAL).tail(1)[TRIAL + ["parcels"]]
    df = runs.merge(last, on=TRIAL, how="left")
    by = df.groupby(keys, dropna=False)
    out = pd.DataFrame({"state_bytes": by["state_bytes"].median(), "parcels": by["parcels"].median(),
                        "peak_rss_mb": by["peak_rss_bytes"].median() / 2 ** 20}).reset_index()
    out["bytes_per_parcel"] = out["state_bytes"] / out["parcels"]
    out["bytes_per_n"] = out["state_bytes"] / out["n"]
    return out[[*keys, "state_bytes", "parcels", "bytes_per_parcel", "bytes_per_n", "peak_rss_mb"]]


def fits_table(frames: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """Per algorithm (and other keys but n): the essay's trend line of the mean ms per frame against
    N (its order's form, equation, R^2), and the log-log exponent of the steady median with its 95% CI,
    beside the theoretical exponent. One point per trial."""
    stats = trial_stats(frames, keys)
    rows = []
    for point, df in groups(stats, keys):
        algorithm = point["algorithm"]
        n = df["n"].to_numpy(dtype=float)
        trend, equation = trend_line(algorithm, n, df["mean_ms"].to_numpy())
        steady = df["steady_median_ms"].fillna(df["median_ms"]).to_numpy()
        power = power_law(n, steady)
        rows.append({**point, "sizes": int(np.unique(n).size), "points": int(n.size),
                     "order": THEORY.get(algorithm, ("n", "O(n)", 1.0))[1], "trend_equation": equation,
                     "trend_a": trend.slope, "trend_b_ms": trend.intercept, "trend_r2": trend.r2,
                     "exponent": power.slope, "exponent_ci_low": power.ci_low, "exponent_ci_high": power.ci_high,
                     "exponent_r2": power.r2, "theory_exponent": theoretical_slope(algorithm, n)})
    return pd.DataFrame(rows)


def missing_trials(metas: dict[str, dict], runs: pd.DataFrame) -> pd.DataFrame:
    """Trials a folder's meta.json planned that its runs.csv lacks (a killed or unfinished sweep)."""
    rows = []
    for source, meta in metas.items():
        config = meta.get("config") if isinstance(meta.get("config"), dict) else {}
        plan = meta.get("plan") or [[config.get("name"), t] for t in range(1, int(config.get("trials", 0)) + 1)]
        found = set(runs.loc[runs["source"] == source, ["run", "trial"]].itertuples(index=False, name=None))
        rows += [{"source": source, "run": run, "trial": int(trial)} for run, trial in plan
                 if (run, int(trial)) not in found]
    return pd.DataFrame(rows, columns=["source", "run", "trial"])


def error_columns() -> tuple[str, ...]:
    """frames.csv columns that measure an error against published data or an exact solution
    (the lower the better): each registered scene's ``error`` (ghia_rms, tg_l2_velocity, a plugin's)."""
    from ..registry import error_columns as registered

    return registered()


TRIAL_ERROR_COLUMNS = ("martin_moyce_corrected_max", "martin_moyce_corrected_rms")
"""runs.csv columns of a trial's error against published data over its history: the largest
|error| over 1 <= T <= 3 against Martin & Moyce's gate-corrected front (read pointwise; the one a
trade uses where recorded), its RMS."""

TRIAL_BOUND_COLUMNS = ("martin_moyce_raw_max", "martin_moyce_small_corrected_max", "koshizuka_oka_raw_max",
                       "max_height_ratio")
"""runs.csv columns shown beside those errors: the raw comparison (no gate correction), the
corrected one against Martin & Moyce's smaller column, the raw one against Koshizuka & Oka, and the
highest particle over the initial column's height (all over 1 <= T <= 3)."""


REFERENCE_COLUMNS = ("reference_l2_density", "reference_l2_velocity")
"""runs.csv columns of a trial's final error against the sweep's reference run (a labelled
reference's: ``reference_<label>_l2_density`` and so on)."""
REFERENCE_DENSITY = re.compile(r"reference(_[a-z][a-z0-9_]*)?_l2_density")
"""The density error column of the sweep's reference, or of each labelled one."""


def reference_density_columns(runs: pd.DataFrame | None) -> list[str]:
    """runs.csv's density error columns against the sweep's references, in their order."""
    return [] if runs is None else [c for c in runs.columns if REFERENCE_DENSITY.fullmatch(c)]


def _mark_frontier(points: pd.DataFrame, column: str) -> pd.DataFrame:
    """points with ``column`` True where no point is cheaper (steady_median_ms) and at least as
    accurate (error): the Pareto frontier, walked from the cheapest."""
    points[column] = False
    best = np.inf
    for index in points.sort_values(["steady_median_ms", "error"]).index:
        if points.at[index, "error"] < best:
            best = points.at[index, "error"]
            points.at[index, column] = True
    return points


def trade_table(frames: pd.DataFrame, keys: list[str], runs: pd.DataFrame | None = None) -> pd.DataFrame:
    """Per point with an error: steady median ms, the error (median over trials), and whether it
    is on the Pareto frontier of its algorithm and metric (no cheaper point is as accurate). Each
    algorithm's error is the first it has of: its last frame's error against published data
    (``ghia_rms``), its history's against published data (``martin_moyce_corrected_max``); without
    one, its end's against each of the sweep's reference runs (``reference_l2_density``, or
    ``reference_<label>_l2_density`` per labelled reference: a frontier each). Empty without an error."""
    stats = trial_stats(frames, keys)
    last = frames.sort_values("frame").groupby(TRIAL).tail(1)
    tables = []
    by_scene = ["scene"] if "scene" in keys else []  # a sweep over scenes: each scene its own error and frontier
    for _, mine in stats.groupby(["algorithm", *by_scene], sort=True):
        found = []
        for error, table in [(c, last) for c in error_columns()] + [(c, runs) for c in TRIAL_ERROR_COLUMNS]:
            if table is None or error not in table.columns:
                continue
            values = mine.merge(table[TRIAL + [error]], on=TRIAL)
            if values[error].notna().any():
                found = [(error, values)]
                break
        if not found:
            for error in reference_density_columns(runs):
                values = mine.merge(runs[TRIAL + [error]], on=TRIAL)
                if values[error].notna().any():
                    found.append((error, values))
        for error, values in found:
            by = values.groupby(keys, dropna=False)
            out = pd.DataFrame({"steady_median_ms": by["steady_median_ms"].median(), "error": by[error].median(),
                                "trials": by["trial"].size()}).reset_index()
            out.insert(len(keys), "metric", error)
            tables.append(_mark_frontier(out, "pareto"))
    if not tables:
        return pd.DataFrame()
    return pd.concat(tables).sort_values(["algorithm", "metric", "steady_median_ms"]).reset_index(drop=True)


def cheapest_table(trade: pd.DataFrame, keys: list[str], tolerances=(0.1, 0.05, 0.02, 0.01, 0.005)) -> pd.DataFrame:
    """Per algorithm and error tolerance e: the cheapest point whose error is at most e (per
    algorithm and metric where the trade measured more than one, as against several references)."""
    rows = []
    for (algorithm, metric), points in trade.groupby(["algorithm", "metric"], sort=False):
        settings = [k for k in keys if k != "algorithm" and points[k].nunique() > 1]
        for e in tolerances:
            ok = points[points["error"] <= e]
            row = {"algorithm": algorithm, "metric": metric, "error_at_most": e}
            if ok.empty:
                rows.append({**row, "steady_median_ms": np.nan, "error": np.nan, "setting": "none measured"})
                continue
            best = ok.loc[ok["steady_median_ms"].idxmin()]
            rows.append({**row, "steady_median_ms": best["steady_median_ms"], "error": best["error"],
                         "setting": ", ".join(f"{short_key(k)}={best[k]}" for k in settings)})
    out = pd.DataFrame(rows)
    return out if out["metric"].nunique() > 1 else out.drop(columns="metric")


def stability_table(frames: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """The stability map: per run (sweep point), whether every trial stayed finite, and where an
    explicit method's step (dt / substeps) exceeded its bound (``dt_limit``) in some frames even
    though it stayed finite; otherwise the first failed trial's status."""
    rows = []
    for (source, run), trials in runs.groupby(["source", "run"], sort=False):
        bad = trials[trials["status"] != "ok"]
        outcome = "stable" if bad.empty else str(bad["status"].iloc[0])
        mine = frames[(frames["source"] == source) & (frames["run"] == run)]
        if bad.empty and "dt_limit" in mine and mine["dt_limit"].notna().any():
            dt = float(trials["dt"].iloc[0])
            step = dt / mine["substeps"].where(mine["substeps"] > 0, 1)
            over = int((step > mine["dt_limit"]).sum())
            if over:
                outcome = f"finite, but the step exceeded its bound in {over} of {len(mine)} frames"
        rows.append({"run": run, "algorithm": trials["algorithm"].iloc[0], "n": int(trials["n"].iloc[0]),
                     "trials": len(trials), "outcome": outcome})
    return pd.DataFrame(rows)


SUBNORMAL_NOTICE = 0.001
"""A run whose state held more than this share of subnormal values is listed in the report."""


def subnormal_table(frames: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """Per run whose state held subnormal values in some frame (share above SUBNORMAL_NOTICE):
    whether it flushed them, the largest share and its frame, and the steady median ms."""
    if "subnormal_share" not in frames.columns or not (frames["subnormal_share"] > SUBNORMAL_NOTICE).any():
        return pd.DataFrame()
    rows = []
    for (source, run), mine in frames.groupby(["source", "run"], sort=False):
        if not (mine["subnormal_share"] > SUBNORMAL_NOTICE).any():
            continue
        worst = mine.loc[mine["subnormal_share"].idxmax()]
        trials = runs[(runs["source"] == source) & (runs["run"] == run)]
        flushed = bool(trials["flush_subnormals"].iloc[0]) if "flush_subnormals" in trials else False
        rows.append({"run": run, "algorithm": worst["algorithm"], "n": int(worst["n"]), "flush_subnormals": flushed,
                     "max_subnormal_share": float(worst["subnormal_share"]), "at_frame": int(worst["frame"]),
                     "steady_median_ms": float(trials["steady_median_ms"].median())})
    return pd.DataFrame(rows)


def validation_table(frames: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """Per trial with an error against published data: its last frame's ``ghia_rms`` and its
    dam-break errors and bounds (``martin_moyce_corrected_max``, ``martin_moyce_raw_max``, ...), where recorded."""
    columns = [c for c in error_columns() if c in frames.columns]
    last = frames.sort_values("frame").groupby(TRIAL).tail(1)[TRIAL + columns]
    extra = [c for c in TRIAL_ERROR_COLUMNS if c in runs.columns]
    bounds = [c for c in TRIAL_BOUND_COLUMNS if c in runs.columns]
    table = runs[TRIAL + ["algorithm", "n"] + extra + bounds].merge(last, on=TRIAL, how="left")
    errors = columns + extra
    return table[table[errors].notna().any(axis=1)].reset_index(drop=True) if errors else table.iloc[:0]


CONVERGENCE_FIXED = ("n", "dt", "frames", "solver.viscosity")
"""Keys a convergence study varies with the resolution or the Reynolds number (not settings)."""


def convergence_table(frames: pd.DataFrame, runs: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """Per algorithm, Reynolds number of a matching Ghia table (runs.csv ``validation``) and
    setting measured at two or more grid sides: the final ``ghia_rms`` at each side (median over
    trials, columns ``<side>^2``) and the fitted order p of error ~ side^-p with its 95% interval.
    Empty without such runs."""
    if "ghia_rms" not in frames.columns or "validation" not in runs.columns:
        return pd.DataFrame()
    from .fits import linear_fit

    last = frames.sort_values("frame").groupby(TRIAL).tail(1)[TRIAL + ["ghia_rms"]]
    data = runs.merge(last, on=TRIAL)
    data["re"] = pd.to_numeric(data["validation"].astype(str).str.extract(r"Re = (\d+)$")[0], errors="coerce")
    data = data[data["ghia_rms"].notna() & data["re"].notna()].copy()
    data["side"] = np.sqrt(data["n"].astype(float)).round().astype(int)
    settings = [k for k in keys if k not in CONVERGENCE_FIXED and k != "algorithm" and k in data.columns]
    rows = []
    for key, mine in data.groupby(["algorithm", "re"] + settings, sort=True, dropna=False):
        by_side = mine.groupby("side")["ghia_rms"].median()
        if len(by_side) < 2:
            continue
        row = dict(zip(["algorithm", "re"] + settings, key))
        row["re"] = int(row["re"])
        row.update({f"{side}^2": float(error) for side, error in by_side.items()})
        fit = linear_fit(np.log(by_side.index.to_numpy(float)), np.log(by_side.to_numpy(float)))
        row.update(order=-fit.slope, order_low=-fit.ci_high, order_high=-fit.ci_low)
        rows.append(row)
    return pd.DataFrame(rows)


ERROR_BOUNDS = (0.10, 0.05, 0.02, 0.01)
"""Error bounds of the cross-algorithm table (the cheapest setting that meets each)."""
FRAME_BUDGETS_MS = (1000.0 / 60.0, 1000.0 / 30.0)
"""Frame budgets of the cross-algorithm table: 60 and 30 frames a second."""


def shared_metrics(trade: pd.DataFrame) -> list[str]:
    """The trade's error metrics that two or more algorithms share, the most points first."""
    if not len(trade):
        return []
    shared = trade.groupby("metric")["algorithm"].nunique()
    shared = shared[shared >= 2]
    counts = trade[trade["metric"].isin(shared.index)]["metric"].value_counts()
    return list(counts.index)


def across_table(trade: pd.DataFrame, metric: str | None = None) -> pd.DataFrame:
    """The trade's points of one error metric that two or more algorithms share (by default the
    most common), each marked ``frontier`` where no point of any algorithm is cheaper and at least
    as accurate. Empty where no two algorithms share a metric."""
    metrics = shared_metrics(trade)
    if not metrics:
        return pd.DataFrame()
    metric = metric or metrics[0]
    out = _mark_frontier(trade[(trade["metric"] == metric) & trade["error"].notna()].copy(), "frontier")
    return out.sort_values("steady_median_ms").reset_index(drop=True)


def _setting(row: pd.Series, keys: list[str], points: pd.DataFrame) -> str:
    """A point's setting: its algorithm's keys that take more than one value there (n always)."""
    mine = points[points["algorithm"] == row["algorithm"]]
    shown = [k for k in keys if k != "algorithm" and k in row and pd.notna(row[k])
             and (k == "n" or mine[k].nunique() > 1)]
    def text(value):
        return str(int(value)) if isinstance(value, float) and value.is_integer() else str(value)

    return ", ".join(f"{short_key(k)}={text(row[k])}" for k in shown)


def _best_per_limit(across: pd.DataFrame, keys: list[str], name: str, limits, within: str, rank: str) -> pd.DataFrame:
    """Per limit: the point of any algorithm with ``within`` at most the limit and the least ``rank``."""
    rows = []
    for limit in limits:
        ok = across[across[within] <= limit]
        if ok.empty:
            rows.append({name: limit, "algorithm": "none measured", "setting": "", "steady_median_ms": np.nan,
                         "error": np.nan})
            continue
        best = ok.loc[ok[rank].idxmin()]
        rows.append({name: limit, "algorithm": best["algorithm"], "setting": _setting(best, keys, across),
                     "steady_median_ms": best["steady_median_ms"], "error": best["error"]})
    return pd.DataFrame(rows)


def cheapest_across(across: pd.DataFrame, keys: list[str], bounds=ERROR_BOUNDS) -> pd.DataFrame:
    """Per error bound: the cheapest point of any algorithm whose error is within it."""
    return _best_per_limit(across, keys, "error_at_most", bounds, "error", "steady_median_ms")


def best_within_budget(across: pd.DataFrame, keys: list[str], budgets=FRAME_BUDGETS_MS) -> pd.DataFrame:
    """Per frame budget (ms): the most accurate point of any algorithm whose steady median frame
    fits in it."""
    return _best_per_limit(across, keys, "budget_ms", budgets, "steady_median_ms", "error")
