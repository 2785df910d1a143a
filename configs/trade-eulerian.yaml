# Speed against accuracy on the Eulerian grid: the lid-driven cavity at Re = 100, 128^2, against
# Ghia et al. (1982), for the essay's solver settings and the knobs that move along the trade.
# 600 frames of dt = 0.05 reach the steady state; the report plots ms per frame against the
# final centreline error (ghia_rms) with the Pareto frontier, and the cheapest setting per error.
name: trade-eulerian
algorithm: eulerian
scene: cavity
n: 16384
frames: 600
trials: 1
dt: 0.05
jit: cached
threads: 1
solver: {viscosity: 0.01, dtype: float32, advection: linear}
sweep:
  - solver.linear_solver: [gauss-seidel]
    solver.ordering: [lexicographic]
    solver.iterations: [5, 10, 20, 40]
    solver.warm_start: [false, true]
  - solver.linear_solver: [multigrid]
    solver.cycles: [1, 2]
    solver.warm_start: [false, true]
    solver.ordering: [lexicographic, red-black]
  - solver.advection: [maccormack]   # the defaults: multigrid, 1 red-black cycle, warm
