# The essay's Eulerian column of Table 1 (section 4.1): Stam's stable fluids on a uniform grid,
# random scene, 3 trials of 10 frames, cold JIT (every trial compiles in a fresh process).
# n is the number of grid cells; the essay's sizes are 32^2, 64^2, 96^2, 112^2, 128^2.
# `make run` runs it at each size with --set n=...
name: essay-eulerian
algorithm: eulerian
scene: random
n: 16384
frames: 10
trials: 3
dt: 0.1
seed: 0
threads: 1   # one thread: the essay's code is serial (it names parallel computation as future work)
jit: cold
compile: serial   # each kernel as it is first called, inside the frames: the essay's warm-up (not compiled ahead)
solver:
  iterations: 10          # the essay's Gauss-Seidel sweeps per solve
  diffusion: 0.0001
  viscosity: 0.0001
  dtype: float32          # Java float, as in Ash's code
  ordering: lexicographic   # the essay's (Ash's) settings, pinned: the defaults are the best measured ones
  linear_solver: gauss-seidel
  warm_start: false         # each pressure solve from zero, as Stam's code does
  advection: linear         # Stam's bilinear back-trace
  schedule: plain           # Stam's loop, sweep after sweep (the auto default picks the fastest of it and the wavefronts: the same bits)
scene_params:
  density: [0.0, 100.0]
  velocity: [-1.0, 1.0]
