# Stability at the extremes: one knob at a time, far from the essay's settings, on every
# algorithm (3 frames each, cached JIT). Stam's grid solvers are unconditionally stable: a
# non-finite value there is a bug. SPH runs with substeps: auto, so a frame takes as many steps
# as its explicit bound needs (at most 100,000); where even that is not enough, or a fixed step
# exceeds the bound, the trial must end "unstable at frame k" with the reason, never crash.
# `fluidsim report` lists every point's outcome (the stability map).
name: extremes
scene: random
frames: 3
trials: 1
seed: 0
jit: cached
threads: 1
sweep:
  # grids: time step, viscosity and diffusion, size, initial values and speeds, precision
  - cases:
      - {algorithm: eulerian, dt: 0.1}
      - {algorithm: quadtree, dt: 0.1}
    n: [1024]
    dt: [0.000001, 0.001, 1.0, 1000.0]
  - cases:
      - {algorithm: eulerian, dt: 0.1}
      - {algorithm: quadtree, dt: 0.1}
    n: [1024]
    solver.viscosity: [0.0, 1.0, 1000000.0]
    solver.diffusion: [0.0, 1000000.0]
  - cases:
      - {algorithm: eulerian, dt: 0.1}
      - {algorithm: quadtree, dt: 0.1}
    n: [4, 1048576]
  - cases:
      - {algorithm: eulerian, dt: 0.1}
      - {algorithm: quadtree, dt: 0.1}
    n: [1024]
    scene_params.density: [[0.0, 0.0], [0.0, 1.0e+30]]
    scene_params.velocity: [[-1000000.0, 1000000.0]]
    solver.dtype: [float32, float64]
  # particles: time steps against the bound, viscosity, counts, speeds, precision
  - cases:
      - {algorithm: sph-brute, dt: 0.0001}
      - {algorithm: sph-grid, dt: 0.0001}
    n: [1024]
    solver.substeps: [auto]
    dt: [0.000001, 0.01]
  - cases:
      - {algorithm: sph-brute, dt: 0.0001}
      - {algorithm: sph-grid, dt: 0.0001}
    n: [1024]
    solver.substeps: [1]
    dt: [0.01]
  - cases:
      - {algorithm: sph-brute, dt: 0.0001}
      - {algorithm: sph-grid, dt: 0.0001}
    n: [1, 2]
    solver.substeps: [auto]
  - cases:
      - {algorithm: sph-grid, dt: 0.0001}   # brute force at 262144 would take minutes a step
    n: [262144]
    solver.substeps: [auto]
  - cases:
      - {algorithm: sph-brute, dt: 0.0001}
      - {algorithm: sph-grid, dt: 0.0001}
    n: [1024]
    solver.substeps: [1]       # fixed: at nu = 1e6 the bound is ~1e-11 s, beyond any substep count
    solver.viscosity: [0.0, 1000000.0]
  - cases:
      - {algorithm: sph-brute, dt: 0.0001}
      - {algorithm: sph-grid, dt: 0.0001}
    n: [1024]
    solver.substeps: [1]       # fixed: at 1e6 m/s the bound asks ~30,000 substeps a frame
    scene_params.velocity: [[-1000000.0, 1000000.0]]
    solver.dtype: [float32, float64]
