"""The speed figures the README and docs/config.md state, checked against a `make bench` run.

Speed is never timed in a test (these machines are shared and noisy); `make bench` measures it
side by side in one run and ends here: each documented figure is read back from the run's tables
(benchmarks/out/*.csv) and compared with what the docs state for the CPU that stated it. A
figure more than 1.5x worse than stated on the same CPU model fails the run (exit 1); on another
CPU it is listed, measured, but not judged (a choice measured on one CPU can be wrong on
another). Accuracy figures are tests (tests/test_figures.py), not this.

    python benchmarks/figures.py [--out benchmarks/out] [--cpu "model name"]
"""
from __future__ import annotations

import argparse
import csv
import sys
from dataclasses import dataclass
from pathlib import Path

from fluidsim.cpus import cpu_model  # fluidsim's own name (with family, model, stepping): figures match its start

OUT = Path(__file__).resolve().parent / "out"
REGRESSION = 1.5
"""A figure this many times worse than stated, on the CPU that stated it, fails `make bench`."""
XEON = "Intel(R) Xeon(R) Processor @ 2.00GHz"
EPYC = "AMD EPYC"


@dataclass(frozen=True)
class Figure:
    """One documented speed figure and where a bench run records it."""

    where: str
    """the document and what it says, in its words"""
    cpu: str
    """the CPU model (a prefix of /proc/cpuinfo's model name) the figure was measured on"""
    stated: float
    table: str
    """benchmarks/out/<table>.csv"""
    match: dict
    """column -> value selecting one row"""
    column: str
    lower_is_better: bool = True
    over: tuple[dict, str] | None = None
    """(match, column) of a second row: the figure is column / that row's column"""
    worst_of_rows: bool = False
    """the match selects several rows (a range the docs state by its end): judge the worst"""


FIGURES = [
    Figure("README: the wavefront frame at 128^2, x the C build of the plain loop", XEON, 0.53, "eulerian",
           {"ordering": "lexicographic", "schedule": "wavefront", "side": "128"}, "cold_ratio"),
    Figure("README: the wavefront frame at 1024^2, x the C build of the plain loop", XEON, 0.39, "eulerian",
           {"ordering": "lexicographic", "schedule": "wavefront", "side": "1024"}, "cold_ratio"),
    Figure("README: the wavefront frame at 128^2, x the C build (AMD EPYC)", EPYC, 0.62, "eulerian",
           {"ordering": "lexicographic", "schedule": "wavefront", "side": "128"}, "cold_ratio"),
    Figure("README: the wavefront frame at 1024^2, x the C build (AMD EPYC)", EPYC, 1.10, "eulerian",
           {"ordering": "lexicographic", "schedule": "wavefront", "side": "1024"}, "cold_ratio"),
    Figure("README: the wavefront on 2 threads at 1024^2, x 1 thread (AMD EPYC)", EPYC, 1.79, "eulerian-threads",
           {"ordering": "lexicographic", "side": "1024"}, "alternating_speedup", lower_is_better=False),
    Figure("README: the wavefront on 2 threads at 1024^2, x 1 thread", XEON, 2.00, "eulerian-threads",
           {"ordering": "lexicographic", "side": "1024"}, "alternating_speedup", lower_is_better=False),
    Figure("config.md schedule: the plain loop's frame / the wavefront's at 128^2", XEON, 2.1, "eulerian",
           {"ordering": "lexicographic", "schedule": "plain", "side": "128"}, "cold_ms", lower_is_better=False,
           over=({"ordering": "lexicographic", "schedule": "wavefront", "side": "128"}, "cold_ms")),
    Figure("config.md schedule: the plain loop's frame / the wavefront's at 1024^2", XEON, 2.6, "eulerian",
           {"ordering": "lexicographic", "schedule": "plain", "side": "1024"}, "cold_ms", lower_is_better=False,
           over=({"ordering": "lexicographic", "schedule": "wavefront", "side": "1024"}, "cold_ms")),
    Figure("README: the quadtree's plume speed-up at 1024^2 (flushed, cell map)", XEON, 4.86, "quadtree_plume",
           {"finest": "1024^2", "flush": "True", "lookup": "cell-map", "start": "full"}, "speedup_median",
           lower_is_better=False),
    Figure("README: the quadtree's plume speed-up at 2048^2 (flushed, cell map)", XEON, 12.6, "quadtree_plume",
           {"finest": "2048^2", "flush": "True", "lookup": "cell-map", "start": "full"}, "speedup_median",
           lower_is_better=False),
    Figure("README: the quadtree's taylor_vortex frame at 512^2, x the uniform grid's (AMD EPYC)", EPYC, 0.26,
           "quadtree_vortex", {"finest": "512^2"}, "frame_ratio"),
    Figure("README: the quadtree's taylor_vortex frame at 1024^2, x the uniform grid's (AMD EPYC)", EPYC, 0.22,
           "quadtree_vortex", {"finest": "1024^2"}, "frame_ratio"),
    Figure("README: a fully refined tree's random-scene frame at 1024^2, x the uniform grid's (AMD EPYC)", EPYC, 2.58,
           "quadtree_full", {"n": "1048576"}, "ratio"),
    Figure("config.md linear_solver: multigrid's cavity frame (red-black, Stam's back-trace), x the essay's", XEON, 0.53,
           "cavity", {"linear_solver": "multigrid", "cycles": "1", "warm_start": "True", "ordering": "red-black",
                      "advection": "linear"}, "cost_vs_essay"),
    Figure("config.md cycles: 2 cycles' cavity frame / 1 cycle's", XEON, 1.8, "cavity",
           {"linear_solver": "multigrid", "cycles": "2", "warm_start": "True", "ordering": "red-black"}, "median_ms",
           over=({"linear_solver": "multigrid", "cycles": "1", "warm_start": "True", "ordering": "red-black",
                  "advection": "linear"}, "median_ms")),
    Figure("config.md ordering: multigrid red-black cavity frame, ms", XEON, 0.99, "cavity",
           {"linear_solver": "multigrid", "cycles": "1", "warm_start": "True", "ordering": "red-black",
            "advection": "linear"}, "median_ms"),
    Figure("config.md ordering: multigrid lexicographic cavity frame, ms", XEON, 1.25, "cavity",
           {"linear_solver": "multigrid", "cycles": "1", "warm_start": "True", "ordering": "lexicographic",
            "advection": "linear"}, "median_ms"),
    Figure("config.md warm_start: 10 warm sweeps' cavity frame, x the essay's", XEON, 0.94, "cavity",
           {"linear_solver": "gauss-seidel", "iterations": "10", "warm_start": "True"}, "cost_vs_essay"),
    Figure("config.md lookup: the cell map's frame, x the uniform grid's (random scene, the essay's N; 1.46-1.72)",
           XEON, 1.72, "quadtree_random", {}, "ratio_map", worst_of_rows=True),
    Figure("config.md lookup: Samet's search's frame, x the uniform grid's (the essay's N; 2.9-6.1)", XEON, 6.1,
           "quadtree_random", {}, "ratio", worst_of_rows=True),
    Figure("config.md shift_passes: 4 passes' frame / 1 pass's (Taylor-Green, 128 across)", XEON, 1.32, "taylor_green",
           {"case": "sph-grid, defaults (wcsph), 128 across"}, "median_ms",
           over=({"case": "sph-grid, defaults, 1 shift pass, 128 across"}, "median_ms")),
    Figure("faster-than-c.md: schedule auto's frame at 128^2, x the C build (AMD EPYC)", EPYC, 0.58, "eulerian",
           {"ordering": "lexicographic", "schedule": "auto", "side": "128"}, "cold_ratio"),
    Figure("faster-than-c.md: schedule auto's frame at 1024^2, x the C build (AMD EPYC)", EPYC, 0.59, "eulerian",
           {"ordering": "lexicographic", "schedule": "auto", "side": "1024"}, "cold_ratio"),
    Figure("README, usage.md: 1,000 warm trials of a 16-cell config with --workers 2, s (AMD EPYC)", EPYC, 15.8,
           "workers", {"measure": "1000 warm trials, --workers 2 (s)"}, "median"),
    Figure("README, usage.md: a reused worker's overhead a trial, ms (AMD EPYC)", EPYC, 10.3, "workers",
           {"measure": "per-trial overhead, reused worker (ms)"}, "median"),
]


def _rows(out: Path, table: str) -> list[dict] | None:
    path = out / f"{table}.csv"
    if not path.exists():
        return None
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def _value(rows: list[dict], match: dict, column: str, worst: bool | None = None) -> float | None:
    """The column of the one row ``match`` selects; with ``worst`` (True: the largest, False: the
    smallest) of every row it selects."""
    found = [float(r[column]) for r in rows
             if all(str(r.get(k)) == v for k, v in match.items()) and r.get(column) not in (None, "")]
    if not found or (worst is None and len(found) != 1):
        return None
    return found[0] if worst is None else (max(found) if worst else min(found))


def check(out: Path = OUT, cpu: str | None = None) -> tuple[list[dict], bool]:
    """One row per figure (stated, measured, verdict) and whether every judged figure holds."""
    cpu = cpu_model() if cpu is None else cpu
    rows, ok = [], True
    for figure in FIGURES:
        table = _rows(out, figure.table)
        worst = (figure.lower_is_better if figure.worst_of_rows else None)
        measured = None if table is None else _value(table, figure.match, figure.column, worst)
        if measured is not None and figure.over is not None:
            base = _value(table, *figure.over)
            measured = None if not base else measured / base
        if measured is None:
            verdict = "not in this run"
        elif not cpu.startswith(figure.cpu):
            verdict = f"measured on {figure.cpu}: not judged here"
        else:
            worse = measured / figure.stated if figure.lower_is_better else figure.stated / measured
            verdict = "holds" if worse <= REGRESSION else f"REGRESSED {worse:.2f}x"
            ok = ok and worse <= REGRESSION
        rows.append({"figure": figure.where, "cpu": figure.cpu, "stated": figure.stated,
                     "measured": "" if measured is None else f"{measured:.3g}", "verdict": verdict})
    return rows, ok


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=OUT, help="the bench run's tables (default benchmarks/out)")
    parser.add_argument("--cpu", help="judge as this CPU model (default: this machine's)")
    args = parser.parse_args(argv)
    rows, ok = check(args.out, args.cpu)
    print(f"### Documented speed figures against this run ({args.cpu or cpu_model()})")
    print("| figure | stated on | stated | measured | verdict |\n|---|---|---|---|---|")
    for row in rows:
        print(f"| {row['figure']} | {row['cpu']} | {row['stated']} | {row['measured']} | {row['verdict']} |")
    if not ok:
        print(f"a documented speed figure regressed more than {REGRESSION}x on the CPU that stated it", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
