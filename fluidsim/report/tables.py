"""Tables computed from results files (pandas only)."""
from __future__ import annotations

from importlib import resources

import pandas as pd


def essay_table1() -> pd.DataFrame:
    """The essay's Table 1 (shipped as fluidsim/data/essay_table1.csv, source in its header)."""
    with resources.files("fluidsim.data").joinpath("essay_table1.csv").open() as handle:
        return pd.read_csv(handle, comment="#")


def table1(frames: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """Per (algorithm, n): the essay's mean ms per frame (all frames of all trials) and more.

    Columns: trials, mean_ms, frame_rate_hz, median_ms, steady_mean_ms, first_frame_ms,
    compile_ms (mean per trial), failed (trials whose status is not ok), and, where the essay
    measured the same point, essay_mean_ms, speedup = essay_mean_ms / mean_ms (the essay's
    statistic on both sides, warm-up included) and steady_speedup = essay_mean_ms / steady_mean_ms.
    """
    frames = frames.assign(ms=frames["time_ns"] / 1e6)
    keys = ["algorithm", "n"]
    by = frames.groupby(keys)
    out = pd.DataFrame({
        "trials": by["trial"].nunique(),
        "mean_ms": by["ms"].mean(),
        "median_ms": by["ms"].median(),
        "steady_mean_ms": frames[~frames["warmup"].astype(bool)].groupby(keys)["ms"].mean(),
        "first_frame_ms": frames[frames["frame"] == 1].groupby(keys)["ms"].mean(),
        "compile_ms": frames.groupby(keys + ["trial"])["compile_ns"].sum().groupby(keys).mean() / 1e6,
    })
    out["frame_rate_hz"] = 1000.0 / out["mean_ms"]
    failed = runs.assign(failed=runs["status"] != "ok").groupby(keys)["failed"].sum()
    out["failed"] = failed.reindex(out.index).fillna(0).astype(int)
    out = out.reset_index().merge(essay_table1()[["algorithm", "n", "essay_mean_ms"]], on=keys, how="left")
    out["speedup"] = out["essay_mean_ms"] / out["mean_ms"]
    out["steady_speedup"] = out["essay_mean_ms"] / out["steady_mean_ms"]
    order = ["algorithm", "n", "trials", "mean_ms", "frame_rate_hz", "median_ms", "steady_mean_ms",
             "first_frame_ms", "compile_ms", "essay_mean_ms", "speedup", "steady_speedup", "failed"]
    return out[order].sort_values(keys).reset_index(drop=True)
