# Speed against accuracy for SPH: the dam break (a column twice as tall as wide, 0.25 x 0.5 of the
# box) against Martin & Moyce's (1952) surge front, over T = t sqrt(2g/a) <= 3 (85 frames of
# 4 ms), per knob: particle count (20, 40, 80 across the column) with the viscosity, the support
# radius over the spacing, the stiffness, fixed substeps against `auto`, and float32. The report
# plots ms per frame against `martin_moyce_rms` with the Pareto frontier, and the cheapest
# setting per error. The reference run (80 across) adds each trial's difference from it to
# runs.csv (`reference_l2_density`: fluid share per box of a 32 x 32 grid).
name: trade-sph
algorithm: sph-grid
scene: dam_break
n: 3200
frames: 85
trials: 1
dt: 0.004
jit: cached
threads: 1
solver: {substeps: auto, viscosity: 0.01}
scene_params: {width: 0.25, height: 0.5}
reference:
  n: 12800
sweep:
  - n: [800, 3200, 12800]
    solver.viscosity: [auto, 0.01, 0.003]
  - scene_params.h_over_spacing: [2.0, 3.5]
  - solver.stiffness: [250.0, 1000.0, 4000.0]
  - solver.substeps: [8, 16, 32]
  - solver.dtype: [float32]
