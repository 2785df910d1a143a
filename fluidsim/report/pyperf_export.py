"""``fluidsim report DIR --pyperf FILE.json``: frame times through pyperf's own API.

One pyperf benchmark per run (sweep point), named by the run (``essay-eulerian-n1024``), so
``python -m pyperf compare_to a.json b.json`` pairs the same points of two machines or versions.
Each trial is one pyperf run: its steady frames are the values (seconds), its warm-up frames
(JIT work in the frame) the warm-ups. A trial with no steady frame has nothing to compare and is
left out. pyperf is an optional extra (``pip install -e '.[pyperf]' in the fluidsim clone``).
"""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..results import atomic_write_text


class PyperfMissing(ImportError):
    pass


def export(frames: pd.DataFrame, runs: pd.DataFrame, path: Path) -> int:
    """Write the suite to ``path`` (atomically); returns the number of benchmarks."""
    try:
        import pyperf
    except ImportError:
        raise PyperfMissing("--pyperf: pyperf is not installed; pip install -e '.[pyperf]' in the fluidsim clone") from None
    frames = frames.assign(warm=frames["warmup"].astype(str).str.lower().isin(("true", "1")))
    ok = runs.loc[runs["status"] == "ok", ["source", "run", "trial"]]
    frames = frames.merge(ok, on=["source", "run", "trial"])
    benchmarks = []
    for run, df in frames.groupby("run", sort=True):
        trials = []
        for _, trial in df.sort_values("frame").groupby(["source", "trial"], sort=True):
            values = (trial.loc[~trial["warm"], "time_ns"] / 1e9).tolist()
            if not values:
                continue
            first = trial.iloc[0]
            metadata = {"name": str(run), "unit": "second", "loops": 1, "algorithm": str(first["algorithm"]),
                        "parcels": int(first["n"]), "scene": str(first["scene"])}
            warmups = [(1, ns / 1e9) for ns in trial.loc[trial["warm"], "time_ns"]]
            trials.append(pyperf.Run(values, warmups=warmups or None, metadata=metadata, collect_metadata=False))
        if trials:
            benchmarks.append(pyperf.Benchmark(trials))
    if not benchmarks:
        raise PyperfMissing("--pyperf: no trial has a steady frame (frames without JIT work) to export")
    suite = pyperf.BenchmarkSuite(benchmarks)
    tmp = Path(path).with_name(f".{Path(path).name}.tmp")
    suite.dump(str(tmp), replace=True)
    atomic_write_text(Path(path), tmp.read_text())
    tmp.unlink()
    return len(benchmarks)
