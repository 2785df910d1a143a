# How each algorithm scales far past the essay's 16384 parcels: steady time per frame against N,
# 3 trials of 10 frames, kernels loaded from numba's cache (jit: cached) so frame 1 is not seconds
# of compiling. The brute-force SPH is O(n^2), so it stops at 65536; the quadtree (6-7x the uniform
# grid on this scene) stops at 1M cells; the others go to 4M. `fluidsim report` fits the exponents.
# Expect tens of minutes on a 2-core machine; `--only algorithm=...` runs one algorithm.
name: scaling
scene: random
frames: 10
trials: 3
seed: 0
jit: cached
sweep:
  - cases:
      - algorithm: eulerian
        dt: 0.1
        solver: {iterations: 10, diffusion: 0.0001, viscosity: 0.0001, dtype: float32, ordering: lexicographic}
        scene_params: {density: [0.0, 100.0], velocity: [-1.0, 1.0]}
      - algorithm: sph-grid
        dt: 0.0001
        solver: {substeps: 1, dtype: float64}
        scene_params: {size: 1.0, velocity: [-1.0, 1.0], gravity: [0.0, -9.81]}
    n: [1024, 4096, 16384, 65536, 262144, 1048576, 4194304]
  - cases:
      - algorithm: quadtree
        dt: 0.1
        solver: {iterations: 10, diffusion: 0.0001, viscosity: 0.0001, dtype: float32, adapt: true,
                 coarsen_threshold: 0.4, refine_threshold: 40.0}
        scene_params: {density: [0.0, 100.0], velocity: [-1.0, 1.0]}
    n: [1024, 4096, 16384, 65536, 262144, 1048576]
  - cases:
      - algorithm: sph-brute
        dt: 0.0001
        solver: {substeps: 1, dtype: float64}
        scene_params: {size: 1.0, velocity: [-1.0, 1.0], gravity: [0.0, -9.81]}
    n: [1024, 4096, 16384, 65536]
