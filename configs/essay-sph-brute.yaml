# The essay's Lagrangian column of Table 1 (sections 2.5, 3): SPH with the O(n^2) all-pairs
# neighbour search, N particles at random positions and velocities, H = 0.5 L / sqrt(N),
# 3 trials of 10 frames, one update per frame (as the essay timed it), cold JIT.
name: essay-sph-brute
algorithm: sph-brute
scene: random
n: 16384
frames: 10
trials: 3
dt: 0.0001             # ABOVE the explicit bound (dt_limit: 5e-5 at 1024 down to 6e-6 at 16384): 10 frames
                       # stay finite, for timing as the essay timed; for physics use substeps: auto
seed: 0
threads: 1   # one thread: the essay's code is serial (it names parallel computation as future work)
jit: cold
compile: serial   # each kernel as it is first called, inside the frames: the essay's warm-up (not compiled ahead)
solver:
  formulation: mueller # Mueller et al.'s (2003) games SPH, the essay's
  shifting: 0          # no particle shifting, the essay's
  substeps: 1          # one update per frame; `auto` takes as many as the bound needs
  dtype: float64
scene_params:
  size: 1.0
  velocity: [-1.0, 1.0]
  gravity: [0.0, -9.81]
