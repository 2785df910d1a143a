"""`make bench`: every benchmark, C baselines compiled first; tables go to benchmarks/out/."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_blocks  # noqa: E402
import bench_cavity  # noqa: E402
import bench_compile  # noqa: E402
import bench_denormals  # noqa: E402
import bench_eulerian  # noqa: E402
import bench_quadtree  # noqa: E402
import bench_sph  # noqa: E402
import bench_taylor_green  # noqa: E402
import bench_dam_break  # noqa: E402
import bench_workers  # noqa: E402
import figures  # noqa: E402

BENCHMARKS = {"eulerian": bench_eulerian.main, "quadtree": bench_quadtree.main, "sph": bench_sph.main,
              "cavity": bench_cavity.main, "denormals": bench_denormals.main, "taylor_green": bench_taylor_green.main,
              "dam_break": bench_dam_break.main, "compile": bench_compile.main,
              "workers": bench_workers.main, "blocks": bench_blocks.main}

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cc", default="cc", help="C compiler of the baselines (default: cc)")
    parser.add_argument("--only", choices=list(BENCHMARKS), action="append", help="run only these benchmarks")
    args = parser.parse_args()
    for name in args.only or BENCHMARKS:
        print(f"## {name}", flush=True)
        BENCHMARKS[name](args.cc)
    print("## documented speed figures", flush=True)
    sys.exit(figures.main([]))  # exit 1 where a README or config.md speed figure regressed 1.5x on its own CPU
