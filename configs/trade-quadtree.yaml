# Speed against accuracy on the quadtree: the plume at a finest resolution of 256^2, 100 frames,
# against two runs of the uniform grid at the same resolution, each run once:
#   converged     the uniform grid with 4 warm multigrid V-cycles a solve (MacCormack): the
#                 converged reference every quadtree comparison is made against (issue 27);
#   essay_solves  the uniform grid with the tree's old solves (10 Gauss-Seidel sweeps from zero,
#                 Stam's back-trace), so that this error is what the tree alone changes, as the
#                 essay compares them.
# The tree runs at its defaults (multigrid on its own levels, warm, MacCormack) and at the essay's
# solves, over the activity criterion's velocity tolerance, the regrid interval and the tree's
# maximum level. The report plots ms per frame against the density's relative L2 error with a
# Pareto frontier per reference (benchmarks/bench_quadtree.py measures the same at 1024^2).
name: trade-quadtree
algorithm: quadtree
scene: plume
n: 65536
frames: 100
trials: 1
dt: 0.05
jit: cached
flush_subnormals: true   # the empty far field decays through float32's subnormals; see benchmarks/bench_denormals.py
threads: 1
solver: {criterion: activity, balance: true, dtype: float32, lookup: cell-map, block: 1}  # cell leaves, as measured
reference:
  - label: converged
    algorithm: eulerian
    solver: {dtype: float32, cycles: 4}
  - label: essay_solves
    algorithm: eulerian
    solver: {dtype: float32, linear_solver: gauss-seidel, ordering: lexicographic, warm_start: false, advection: linear}
sweep:
  - solver.linear_solver: [multigrid]   # the tree at its defaults (multigrid, warm, MacCormack)
    solver.velocity_tolerance: [0.1, 0.03, 0.01, 0.003, 0.001]
    solver.adapt_every: [1, 2]
  - solver.linear_solver: [gauss-seidel]   # the tree with the essay's solves, as results before
    solver.warm_start: [false]              # multigrid on the tree measured it
    solver.advection: [linear]
    solver.velocity_tolerance: [0.1, 0.03, 0.01, 0.003, 0.001]
    solver.adapt_every: [1, 2]
  - solver.linear_solver: [multigrid]
    solver.max_level: [6, 7]   # the finest leaf 4 or 2 cells wide (8: one cell, the default)
  - solver.linear_solver: [gauss-seidel]
    solver.warm_start: [false]
    solver.advection: [linear]
    solver.max_level: [6, 7]
