"""``fluidsim compare A B``: how B's steady frame times differ from A's, point by point.

A point is what the two sets share: algorithm, scene, n, and each parameter that a sweep varied
within either set (a parameter constant within each set, even at different values, is what is
being compared, not a key). For each point the ratio of steady medians B / A comes with a 95%
confidence interval from a hierarchical bootstrap: resample the trials of each set, then the
steady frames within each trial, and take the ratio of the pooled medians. Trials are the
independent unit (a fresh process each); frames within one are not, which is why they are
resampled only inside their trial. A change is significant where the interval excludes 1.
Reads through ``report.build.read_results`` (so through ``results.py``); compiles nothing.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..results import atomic_write_text
from .build import ReportError, markdown, read_results
from .tables import PARAMETERS

BOOTSTRAP = 4000
"""Bootstrap resamples per point."""
BASE_KEYS = ["algorithm", "scene", "n"]


def point_keys(runs_a: pd.DataFrame, runs_b: pd.DataFrame) -> list[str]:
    """algorithm, scene, n, and every parameter column both sets have that varies within one
    algorithm's trials of either set (as a sweep varies it)."""
    keys = list(BASE_KEYS)
    for column in runs_a.columns:
        if column in keys or column not in runs_b.columns:
            continue
        if not (column in PARAMETERS or column.startswith(("solver.", "scene_params."))):
            continue
        if any(runs.groupby("algorithm")[column].nunique(dropna=False).max() > 1 for runs in (runs_a, runs_b)):
            keys.append(column)
    return keys


def _steady(frames: pd.DataFrame, runs: pd.DataFrame, keys: list[str]) -> dict[tuple, list[np.ndarray]]:
    """Per point: one array of steady frame ms per trial that ended ok."""
    ok = runs[runs["status"] == "ok"]
    merged = frames.merge(ok[["source", "run", "trial", *[k for k in keys if k not in frames.columns]]],
                          on=["source", "run", "trial"])
    warm = merged["warmup"].astype(str).str.lower().isin(("true", "1"))
    merged = merged[~warm].assign(ms=merged.loc[~warm, "time_ns"] / 1e6)
    found: dict[tuple, list[np.ndarray]] = {}
    for key, rows in merged.groupby(keys, dropna=False, sort=True):
        key = key if isinstance(key, tuple) else (key,)
        found[key] = [group["ms"].to_numpy() for _, group in rows.groupby(["source", "run", "trial"])]
    return found


def bootstrap_ratio(a: list[np.ndarray], b: list[np.ndarray], reps: int = BOOTSTRAP,
                    seed: int = 0) -> tuple[float, float, float]:
    """(median(B) / median(A), 2.5th, 97.5th percentile) over a hierarchical bootstrap."""
    rng = np.random.default_rng(seed)

    def resample(trials):
        picked = rng.integers(0, len(trials), len(trials))
        return np.concatenate([trials[k][rng.integers(0, len(trials[k]), len(trials[k]))] for k in picked])

    ratios = np.empty(reps)
    for r in range(reps):
        ratios[r] = np.median(resample(b)) / np.median(resample(a))
    estimate = float(np.median(np.concatenate(b)) / np.median(np.concatenate(a)))
    low, high = np.percentile(ratios, [2.5, 97.5])
    return estimate, float(low), float(high)


def compare(a: Path, b: Path, fail_above: float | None = None) -> tuple[pd.DataFrame, pd.DataFrame, list[str]]:
    """(shared points with ratios, points in one set only, what could not be read)."""
    problems: list[str] = []
    frames_a, runs_a, _ = read_results(Path(a), problems)
    frames_b, runs_b, _ = read_results(Path(b), problems)
    for name, frames in (("A", frames_a), ("B", frames_b)):
        if frames.empty:
            raise ReportError(f"{a if name == 'A' else b}: no frames recorded; nothing to compare")
    keys = point_keys(runs_a, runs_b)
    steady_a, steady_b = _steady(frames_a, runs_a, keys), _steady(frames_b, runs_b, keys)
    rows = []
    for key in sorted(set(steady_a) & set(steady_b), key=str):
        ta, tb = steady_a[key], steady_b[key]
        ratio, low, high = bootstrap_ratio(ta, tb)
        change = "slower" if low > 1 else "faster" if high < 1 else "no significant change"
        row = dict(zip(keys, key))
        row.update({"trials_a": len(ta), "trials_b": len(tb), "a_ms": float(np.median(np.concatenate(ta))),
                    "b_ms": float(np.median(np.concatenate(tb))), "ratio": ratio, "ci_low": low, "ci_high": high,
                    "change": change})
        if fail_above is not None:
            row["beyond_limit"] = low > 1 + fail_above / 100
        rows.append(row)
    only = [dict(zip(keys, key), only_in="A") for key in sorted(set(steady_a) - set(steady_b), key=str)]
    only += [dict(zip(keys, key), only_in="B") for key in sorted(set(steady_b) - set(steady_a), key=str)]
    return pd.DataFrame(rows), pd.DataFrame(only), problems


def figure(table: pd.DataFrame, out: Path, fail_above: float | None) -> list[str]:
    from .plots import _pyplot, save

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 0.35 * len(table) + 1.2))
    labels = [" ".join(f"{v}" for k, v in row.items() if k in ("algorithm", "n") or k.startswith(("solver.", "scene_params.")))
              for row in table.to_dict("records")]
    y = np.arange(len(table))
    colours = ["#d62728" if c == "slower" else "#2ca02c" if c == "faster" else "#7f7f7f" for c in table["change"]]
    for k, (ratio, low, high) in enumerate(zip(table["ratio"], table["ci_low"], table["ci_high"])):
        ax.errorbar([ratio], [y[k]], xerr=[[ratio - low], [high - ratio]], fmt="o", color=colours[k], capsize=3)
    ax.axvline(1.0, color="black", lw=0.8)
    if fail_above is not None:
        ax.axvline(1 + fail_above / 100, color="#d62728", lw=0.8, ls="--", label=f"limit +{fail_above:g}%")
        ax.legend(loc="lower right")
    ax.set_yticks(y, labels)
    ax.invert_yaxis()
    ax.set_xlabel("steady median, B / A (95% bootstrap interval)")
    return save(fig, out, "compare")


def write(a: Path, b: Path, out: Path, fail_above: float | None = None) -> tuple[str, int]:
    """Write compare.md, compare.csv and the figure into ``out``; (the markdown, exit code)."""
    table, only, problems = compare(a, b, fail_above)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# fluidsim compare", "", f"A: `{a}`  ", f"B: `{b}`", "",
             f"Ratio of steady medians B / A per point, with a 95% hierarchical bootstrap interval ({BOOTSTRAP} "
             "resamples of trials, then of frames within each trial); significant where the interval excludes 1.",
             ""]
    code = 0
    if len(table):
        atomic_write_text(out / "compare.csv", table.to_csv(index=False))
        lines += [markdown(table), "", "CSV: [compare.csv](compare.csv)", ""]
        names = figure(table, out, fail_above)
        lines += [f"![compare]({names[0]})", ""]
        slower = table[table["change"] == "slower"]
        faster = table[table["change"] == "faster"]
        lines += [f"{len(slower)} point(s) significantly slower, {len(faster)} faster, "
                  f"{len(table) - len(slower) - len(faster)} without a significant change.", ""]
        if fail_above is not None and table["beyond_limit"].any():
            code = 1
            lines += [f"**{int(table['beyond_limit'].sum())} point(s) significantly slower than A by more than "
                      f"{fail_above:g}%** (the interval's lower end above {1 + fail_above / 100:g}).", ""]
    else:
        lines += ["The two sets share no point.", ""]
    if len(only):
        lines += ["## Points in one set only", "", markdown(only), ""]
    if problems:
        lines += ["## Left out, because it could not be read", ""] + [f"- {p}" for p in problems] + [""]
    text = "\n".join(lines) + "\n"
    atomic_write_text(out / "compare.md", text)
    return text, code
