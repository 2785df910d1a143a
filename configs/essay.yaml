# The essay's whole experiment (section 4, Table 1): four algorithms x the essay's five sizes x
# 3 trials x 10 frames, cold JIT (every trial compiles in a fresh process), random scenes.
# `fluidsim sweep` with no file runs this; `make run` runs it and writes the report.
# Each case carries its algorithm's parameters (the same as configs/essay-<algorithm>.yaml);
# n = 32^2, 64^2, 96^2, 112^2, 128^2 grid cells or particles.
name: essay
scene: random
frames: 10
trials: 3
seed: 0
threads: 1   # one thread: the essay's code is serial (it names parallel computation as future work)
jit: cold
compile: serial   # each kernel as it is first called, inside the frames: the essay's warm-up (not compiled ahead)
sweep:
  cases:
    - algorithm: eulerian
      dt: 0.1
      solver: {iterations: 10, diffusion: 0.0001, viscosity: 0.0001, dtype: float32, ordering: lexicographic,
               linear_solver: gauss-seidel, warm_start: false, advection: linear, schedule: plain}
      scene_params: {density: [0.0, 100.0], velocity: [-1.0, 1.0]}
    - algorithm: quadtree
      dt: 0.1
      solver: {iterations: 10, diffusion: 0.0001, viscosity: 0.0001, dtype: float32, adapt: true,
               coarsen_threshold: 0.4, refine_threshold: 40.0,
               criterion: spread, lookup: tree, balance: false, start: full, adapt_every: 1,
               linear_solver: gauss-seidel, warm_start: false, advection: linear, block: 1,
               velocity_tolerance: 0.001}
      scene_params: {density: [0.0, 100.0], velocity: [-1.0, 1.0]}
    - algorithm: sph-brute
      dt: 0.0001           # above the explicit bound (dt_limit 5e-5 .. 6e-6): finite for 10 timed frames
      solver: {formulation: mueller, shifting: 0, substeps: 1, dtype: float64}
      scene_params: {size: 1.0, velocity: [-1.0, 1.0], gravity: [0.0, -9.81]}
    - algorithm: sph-grid
      dt: 0.0001
      solver: {formulation: mueller, shifting: 0, substeps: 1, dtype: float64}
      scene_params: {size: 1.0, velocity: [-1.0, 1.0], gravity: [0.0, -9.81]}
  n: [1024, 4096, 9216, 12544, 16384]
