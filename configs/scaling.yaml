# How each algorithm scales far past the essay's 16384 parcels: steady time per frame against N,
# 3 trials of 10 frames, kernels loaded from numba's cache (jit: cached) so frame 1 is not seconds
# of compiling. The brute-force SPH is O(n^2), so it stops at 65536; the quadtree stops at 1M cells;
# the others go to 4M. The grids run the essay's random scene. SPH runs the dam break (a lattice,
# one update per frame, dt = 5e-6 under its explicit bound up to 4M particles): the essay's random
# particles with dt = 1e-4 exceed the bound at every N, and past 16384 they cluster until one
# frame at 4M took 11 s and 21 GiB. `fluidsim report` fits the exponents. About 20 minutes on a
# 2-core machine; `--only algorithm=...` runs one algorithm.
name: scaling
scene: random
frames: 10
trials: 3
seed: 0
jit: cached
compile: serial   # each kernel as it is first called, inside the frames: the essay's warm-up (not compiled ahead)
sweep:
  - cases:
      - algorithm: eulerian
        dt: 0.1
        solver: {iterations: 10, diffusion: 0.0001, viscosity: 0.0001, dtype: float32, ordering: lexicographic,
               linear_solver: gauss-seidel, warm_start: false, advection: linear, schedule: plain}
        scene_params: {density: [0.0, 100.0], velocity: [-1.0, 1.0]}
    n: [1024, 4096, 16384, 65536, 262144, 1048576, 4194304]
  - cases:
      - algorithm: sph-grid
        scene: dam_break   # a lattice within its time-step bound at every N (see the header)
        dt: 0.000005
        solver: {formulation: mueller, shifting: 0, substeps: 1, dtype: float64}
    n: [1024, 4096, 16384, 65536, 262144, 1048576, 4194304]
  - cases:
      - algorithm: quadtree
        dt: 0.1
        solver: {iterations: 10, diffusion: 0.0001, viscosity: 0.0001, dtype: float32, adapt: true,
                 coarsen_threshold: 0.4, refine_threshold: 40.0,
                 criterion: spread, lookup: tree, balance: false, start: full, adapt_every: 1,
                 linear_solver: gauss-seidel, warm_start: false, advection: linear, block: 1,
                 velocity_tolerance: 0.001}
        scene_params: {density: [0.0, 100.0], velocity: [-1.0, 1.0]}
    n: [1024, 4096, 16384, 65536, 262144, 1048576]
  - cases:
      - algorithm: sph-brute
        scene: dam_break
        dt: 0.000005
        solver: {formulation: mueller, shifting: 0, substeps: 1, dtype: float64}
    n: [1024, 4096, 16384, 65536]
