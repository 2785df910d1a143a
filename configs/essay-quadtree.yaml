# The essay's quadtree-optimised Eulerian column of Table 1 (section 2.4): Stam's solver on an
# adaptive quadtree that starts fully refined with the random cells, as the essay initialised it,
# then coarsens (spread < 0.4) and refines (neighbours' spread > 40) every frame.
# random scene, 3 trials of 10 frames, cold JIT (every trial compiles in a fresh process).
# n is the number of grid cells; the essay's sizes are 32^2, 64^2, 96^2, 112^2, 128^2.
# `make run` runs it at each size with --set n=...
name: essay-quadtree
algorithm: quadtree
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
  adapt: true
  coarsen_threshold: 0.4  # the essay's
  refine_threshold: 40.0  # the essay's
  criterion: spread       # the essay's settings, pinned: the defaults are the best measured ones
  lookup: tree            # Samet's neighbour finding and the O(log n) point search
  balance: false
  start: full
  adapt_every: 1
  linear_solver: gauss-seidel  # the essay's: `iterations` sweeps per solve, each from zero
  warm_start: false
  advection: linear            # Stam's back-trace
  block: 1                     # leaves of one cell
  velocity_tolerance: 0.001    # unread by the spread criterion; pinned to the value these runs always had
scene_params:
  density: [0.0, 100.0]
  velocity: [-1.0, 1.0]
