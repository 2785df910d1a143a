# The lid-driven cavity at Re = 100 against Ghia, Ghia & Shin (1982): fluidsim's uniform-grid
# Eulerian solver (its defaults: MacCormack advection, multigrid) beside this plugin's D2Q9 TRT,
# on 32^2 to 128^2 grids to t = 40 at one Courant number (dt = 1.6 / side), as
# configs/cavity-convergence.yaml runs it. `fluidsim sweep` it with this package installed.
name: cavity-lbm
algorithm: lbm
scene: cavity
n: 1024
trials: 3
jit: cached
threads: 1
solver: {viscosity: 0.01, dtype: float64}
sweep:
  algorithm: [eulerian, lbm]
  cases:
    - {n: 1024, dt: 0.05, frames: 800}
    - {n: 4096, dt: 0.025, frames: 1600}
    - {n: 16384, dt: 0.0125, frames: 3200}
