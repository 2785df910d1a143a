"""Shared helpers of the benchmarks: building the C baselines, timing, fresh-process trials."""
from __future__ import annotations

import ctypes
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
BUILD = HERE / "c" / "build"
OUT = HERE / "out"
sys.path.insert(0, str(HERE.parent))

from fluidsim.config import validate  # noqa: E402
from fluidsim.cpus import resolve_threads  # noqa: E402
from fluidsim.runner.run import execute_trial, prime_cache  # noqa: E402


def build_c(cc: str, source: str, name: str, defines: tuple[str, ...] = ()) -> Path:
    """Compile benchmarks/c/<source> into a shared library with cc -O3 -march=native -fopenmp."""
    BUILD.mkdir(parents=True, exist_ok=True)
    target = BUILD / name
    cmd = [*cc.split(), "-O3", "-march=native", "-fopenmp", "-shared", "-fPIC", *defines,
           str(HERE / "c" / source), "-o", str(target), "-lm"]
    subprocess.run(cmd, check=True)
    return target


def load_c(path: Path) -> ctypes.CDLL:
    return ctypes.CDLL(str(path))


def pointer(array: np.ndarray):
    assert array.flags.c_contiguous
    return array.ctypes.data_as(ctypes.c_void_p)


def time_frames(step, frames: int) -> list[float]:
    """ms of each of ``frames`` calls of ``step()``, each timed with a perf_counter_ns pair."""
    times = []
    for _ in range(frames):
        t0 = time.perf_counter_ns()
        step()
        times.append((time.perf_counter_ns() - t0) / 1e6)
    return times


def ratio_over_rounds(numerators: list[float], denominators: list[float]) -> tuple[float, str]:
    """The median of each round's ratio, and their range as text."""
    ratios = [q / e for q, e in zip(numerators, denominators)]
    return statistics.median(ratios), f"{min(ratios):.2f}-{max(ratios):.2f}"


def fluidsim_trial(config: dict, jit: str, cache_dir: Path | None = None) -> dict:
    """One fluidsim trial in a fresh process; returns its frames and summary figures (ms)."""
    cfg = validate({**config, "jit": jit, "trials": 1})
    threads = resolve_threads(cfg.threads)[0]
    fresh = None
    if jit == "cold" or jit == "warm":
        fresh = tempfile.mkdtemp(prefix="fluidsim-bench-")
        cache = fresh
    else:
        cache = cache_dir
    try:
        outcome = execute_trial(cfg, 1, threads, cache)
    finally:
        if fresh:
            shutil.rmtree(fresh, ignore_errors=True)
    result = outcome.result
    if result["status"] != "ok":
        raise RuntimeError(f"{jit} trial failed: {result['status']}\n{outcome.stderr}")
    frames = result["frames"]
    steady = [f["time_ns"] / 1e6 for f in frames if not f["warmup"]]
    return {
        "frames": frames,
        "steady_median_ms": statistics.median(steady) if steady else float("nan"),
        "first_frame_ms": frames[0]["time_ns"] / 1e6,
        "first_frame_jit_ms": frames[0]["jit_ns"] / 1e6,
        "first_frame_compile_ms": frames[0]["compile_ns"] / 1e6,
        "setup_jit_ms": result["setup_jit_ns"] / 1e6,
        "init_jit_ms": result["init_jit_ns"] / 1e6,
        "ahead_jit_ms": result.get("ahead_jit_ns", 0) / 1e6,
        "cold_start_ms": (result["init_jit_ns"] + result.get("ahead_jit_ns", 0) + result["warm_jit_ns"]
                          + result["setup_jit_ns"] + frames[0]["time_ns"]) / 1e6,
        "compile": result.get("compile", ""),
        "ahead": result.get("ahead", []),
        "choices": result.get("choices", {}),
    }


def primed_cache(config: dict) -> Path:
    """A numba cache folder primed with the config's kernels (for jit: cached)."""
    cfg = validate({**config, "jit": "cached", "trials": 1})
    folder = Path(tempfile.mkdtemp(prefix="fluidsim-bench-cache-"))
    outcome = prime_cache(cfg, resolve_threads(cfg.threads)[0], folder)
    if outcome.result["status"] != "ok":
        raise RuntimeError(f"priming failed: {outcome.result['status']}\n{outcome.stderr}")
    return folder


def write_tables(tables: dict[str, list[dict]]) -> None:
    """benchmarks/out/<name>.csv for each named list of rows."""
    import csv

    OUT.mkdir(exist_ok=True)
    for name, rows in tables.items():
        fields = list(dict.fromkeys(key for row in rows for key in row))  # rows may add columns (C's red-black)
        with open(OUT / f"{name}.csv", "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=fields)
            writer.writeheader()
            writer.writerows(rows)


def publish(name: str, title: str, rows: list[dict], columns: list[str], threads_title: str,
            threads: list[dict], notes: list[str]) -> str:
    """Write benchmarks/out/<name>.md (main table, threads table, notes), print it, return it."""
    text = "\n\n".join([
        f"### {title}", markdown_table(rows, columns),
        f"### {threads_title}", markdown_table(threads, list(threads[0])),
        "\n".join(f"- {line}" for line in notes),
    ])
    OUT.mkdir(exist_ok=True)
    (OUT / f"{name}.md").write_text(text + "\n")
    print(text)
    return text


def markdown_table(rows: list[dict], columns: list[str], floats: str = "{:.3g}") -> str:
    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join("---" for _ in columns) + "|"]
    for row in rows:
        cells = []
        for c in columns:
            value = row.get(c, "")
            cells.append(floats.format(value) if isinstance(value, float) else str(value))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
