"""``fluidsim report``: report.md and its tables from the results folders under a directory."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..results import ResultsFolder, atomic_write_text
from .tables import table1


class ReportError(ValueError):
    """Nothing to report; the message says what is missing."""


def find_results(root: Path) -> list[ResultsFolder]:
    """Every results folder (one holding runs.csv) at or under ``root``, sorted by path."""
    root = Path(root)
    if not root.is_dir():
        raise ReportError(f"{root}: not a folder; pass a results folder written by `fluidsim run`")
    found = sorted({p.parent for p in root.rglob("runs.csv")})
    if not found:
        raise ReportError(f"{root}: no results here (no runs.csv at or below it); run `fluidsim run CONFIG` first")
    return [ResultsFolder(p) for p in found]


def _markdown(df: pd.DataFrame, floats: str = "{:.2f}") -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for row in df.itertuples(index=False):
        cells = []
        for value in row:
            if isinstance(value, float):
                cells.append("" if pd.isna(value) else floats.format(value))
            else:
                cells.append(str(value))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def build(root: Path, out: Path) -> Path:
    """Write ``out/report.md`` and ``out/table1.csv``; returns the report's path."""
    folders = find_results(root)
    frames = pd.concat([f.read_frames() for f in folders], ignore_index=True)
    runs = pd.concat([f.read_runs() for f in folders], ignore_index=True)
    metas = [f.read_meta() for f in folders]
    table = table1(frames, runs)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "table1.csv", table.to_csv(index=False))
    first = metas[0]
    failed = runs[runs["status"] != "ok"]
    lines = [
        "# fluidsim report", "",
        f"{len(folders)} results folder(s), {len(runs)} trial(s), {len(frames)} frame(s).", "",
        "## Table 1: time per frame", "",
        "Mean over all frames of all trials (the essay's statistic, warm-up frames included), "
        "beside the median, the mean of steady-state frames (no JIT work in the frame), the first "
        "frame and the compile time per trial. `essay_mean_ms` is the essay's Java figure (its mean "
        "also includes Java's warm-up frames); `speedup` = essay mean / this mean, and "
        "`steady_speedup` = essay mean / this run's steady-state mean. A cold numba frame 1 compiles "
        "for seconds, far longer than Java's tiered JIT warmed up, so by the essay's own statistic "
        "a 10-frame cold trial can be slower than the essay while every steady frame is faster.", "",
        _markdown(table), "",
    ]
    if len(failed):
        lines += ["## Failed trials", "", _markdown(failed[["run", "algorithm", "n", "trial", "status"]]), ""]
    lines += ["## Machine", "",
              f"- CPU: {first.get('cpu_model')} ({first.get('cpu_count')} cores), numba threads {first.get('threads')}",
              f"- python {first.get('python')}, numpy {first.get('numpy')}, numba {first.get('numba')}, "
              f"fluidsim {first.get('fluidsim')} ({first.get('git_commit')})",
              f"- platform: {first.get('platform')}", ""]
    path = out / "report.md"
    atomic_write_text(path, "\n".join(lines))
    return path
