# The essay's JIT question, answered by switching the JIT: every algorithm at sizes where the
# interpreter (jit: off, NUMBA_DISABLE_JIT=1) still finishes, 3 trials of 10 frames, in each mode:
#   cold   - fresh process, empty numba cache: frame 1 compiles (the essay's Java warm-up, at its worst)
#   cached - fresh process, primed cache: frame 1 only loads machine code
#   warm   - kernels compiled before frame 1: every frame is steady
#   off    - pure Python and numpy: what the JIT buys
# The report's "JIT modes" figure sets frame 1 against the steady frames of each mode.
name: jit
scene: random
frames: 10
trials: 3
seed: 0
compile: serial   # each kernel as it is first called, inside the frames: the essay's warm-up (not compiled ahead)
threads: 1   # one thread: the essay's code is serial (it names parallel computation as future work)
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
      dt: 0.0001
      solver: {formulation: mueller, shifting: 0, substeps: 1, dtype: float64}
      scene_params: {size: 1.0, velocity: [-1.0, 1.0], gravity: [0.0, -9.81]}
    - algorithm: sph-grid
      dt: 0.0001
      solver: {formulation: mueller, shifting: 0, substeps: 1, dtype: float64}
      scene_params: {size: 1.0, velocity: [-1.0, 1.0], gravity: [0.0, -9.81]}
  n: [256, 1024]
  jit: [cold, cached, warm, "off"]   # quoted: YAML reads a bare off as false
