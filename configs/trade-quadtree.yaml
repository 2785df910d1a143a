# Speed against accuracy on the quadtree: the plume at a finest resolution of 256^2, 100 frames,
# against the uniform grid at the same resolution (the reference, run once), for the activity
# criterion's velocity tolerance and the regrid interval, and for the tree's maximum level.
# The report plots ms per frame against the density's relative L2 error with the Pareto
# frontier (benchmarks/bench_quadtree.py measures the same at 1024^2 and 2048^2).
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
solver: {criterion: activity, balance: true, dtype: float32, lookup: cell-map,
         linear_solver: gauss-seidel, warm_start: false, advection: linear}   # the reference's solves (the
                                                                          # defaults: multigrid, MacCormack)
reference:
  algorithm: eulerian   # with the tree's solves and advection, so the error is what the tree changes
  solver: {dtype: float32, linear_solver: gauss-seidel, ordering: lexicographic, warm_start: false, advection: linear}
sweep:
  - solver.velocity_tolerance: [0.1, 0.03, 0.01, 0.003, 0.001]
    solver.adapt_every: [1, 2]
  - solver.max_level: [6, 7]   # the finest leaf 4 or 2 cells wide (8: one cell, the default)
