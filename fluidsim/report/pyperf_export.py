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


def machine_metadata(meta: dict, host: str | None = None) -> dict:
    """pyperf metadata of the machine and versions a results folder's meta.json recorded."""
    found = {"cpu_model_name": meta.get("cpu_model"), "cpu_count": meta.get("cpu_count"),
             "platform": meta.get("platform"), "python_version": meta.get("python"), "hostname": host,
             "numba_version": meta.get("numba"), "numpy_version": meta.get("numpy"),
             "fluidsim_version": meta.get("fluidsim"), "fluidsim_commit": meta.get("git_commit")}
    return {k: (int(v) if k == "cpu_count" else str(v)) for k, v in found.items() if v not in (None, "")}


def export(frames: pd.DataFrame, runs: pd.DataFrame, path: Path, metas: dict[str, dict] | None = None) -> int:
    """Write the suite to ``path`` (atomically); returns the number of benchmarks. Each run
    carries its folder's machine metadata (``metas``: meta.json by source)."""
    try:
        import pyperf
    except ImportError:
        raise PyperfMissing("--pyperf: pyperf is not installed; pip install -e '.[pyperf]' in the fluidsim clone") from None
    frames = frames.assign(warm=frames["warmup"].astype(str).str.lower().isin(("true", "1")))
    hosts = runs["host"] if "host" in runs.columns else pd.Series([None] * len(runs), index=runs.index)
    host_of = {(s, r, t): h for s, r, t, h in zip(runs["source"], runs["run"], runs["trial"], hosts)}
    ok = runs.loc[runs["status"] == "ok", ["source", "run", "trial"]]
    frames = frames.merge(ok, on=["source", "run", "trial"])
    benchmarks = []
    for run, df in frames.groupby("run", sort=True):
        trials = []
        for (source, number), trial in df.sort_values("frame").groupby(["source", "trial"], sort=True):
            values = (trial.loc[~trial["warm"], "time_ns"] / 1e9).tolist()
            if not values:
                continue
            first = trial.iloc[0]
            metadata = {"name": str(run), "unit": "second", "loops": 1, "algorithm": str(first["algorithm"]),
                        "parcels": int(first["n"]), "scene": str(first["scene"]),
                        **machine_metadata((metas or {}).get(source, {}), host_of.get((source, run, number)))}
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
