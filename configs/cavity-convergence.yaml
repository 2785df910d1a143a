# The lid-driven cavity against Ghia, Ghia & Shin (1982) at Re = 100, 400 and 1000, on 32^2 to
# 256^2 grids: the report's convergence table (error against resolution, fitted order). Every
# grid runs at the same Courant number (dt = 1.6 / side at the lid's unit speed) to t = 40, and
# with the measured best setting of the linear solves (one red-black multigrid V-cycle per solve,
# warm-started pressure), so what is left is the discretisation's error: Stam's back-trace and
# the MacCormack correction side by side.
name: cavity-convergence
algorithm: eulerian
scene: cavity
n: 1024
trials: 1
jit: cached
threads: 1
solver: {linear_solver: multigrid, cycles: 1, ordering: red-black, warm_start: true, dtype: float64}
sweep:
  solver.advection: [linear, maccormack]
  solver.viscosity: [0.01, 0.0025, 0.001]
  cases:
    - {n: 1024, dt: 0.05, frames: 800}
    - {n: 4096, dt: 0.025, frames: 1600}
    - {n: 16384, dt: 0.0125, frames: 3200}
    - {n: 65536, dt: 0.00625, frames: 6400}
