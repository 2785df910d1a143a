# Speed against accuracy for SPH: the dam break (a column twice as tall as wide, 0.25 x 0.5 of the
# box) against Martin & Moyce's (1952) surge front, over T = t sqrt(2g/a) <= 3 (85 frames of
# 4 ms), per knob: the formulation (Mueller's games SPH, the essay's, or weakly compressible SPH)
# at 20, 40 and 80 particles across the column; Mueller's viscosity below its auto value;
# WCSPH's artificial viscosity alpha and its wall particles; the support radius over the spacing,
# the stiffness, fixed substeps against `auto`, and float32 (Mueller's). runs.csv records each
# trial's pointwise bounds over 1 <= T <= 3: `martin_moyce_corrected_max` (the largest |error|
# against Martin & Moyce's front read at T + 0.175, the gate correction), `martin_moyce_raw_max`
# (the raw comparison), `martin_moyce_small_corrected_max` (their smaller column),
# `koshizuka_oka_raw_max` and `max_height_ratio` (the highest particle over the column), and
# `martin_moyce_corrected_rms` (T <= 3). The report plots ms per frame against the corrected error
# with the Pareto frontier, and the cheapest setting per error. The reference run (80 across,
# Mueller) adds each trial's difference from it to runs.csv (`reference_l2_density`: fluid share
# per box of a 32 x 32 grid). Every point names its formulation (the dam break's default is WCSPH
# since issue 28; the knobs below were Mueller's), so no point changes physics with a default.
name: trade-sph
algorithm: sph-grid
scene: dam_break
n: 3200
frames: 85
trials: 1
dt: 0.004
jit: cached
threads: 1
solver: {substeps: auto}
scene_params: {width: 0.25, height: 0.5}
reference:
  n: 12800
  solver: {formulation: mueller, substeps: auto}
sweep:
  - n: [800, 3200, 12800]
    solver.formulation: [mueller, wcsph]
  - n: [800, 3200, 12800]
    solver.formulation: [mueller]
    solver.viscosity: [0.01, 0.003]
  - solver.formulation: [wcsph]
    solver.artificial_viscosity: [0.02, 0.05, 0.2, 0.4]
  - solver.formulation: [wcsph]
    solver.wall_particles: [dynamic]
  - solver.formulation: [mueller]
    scene_params.h_over_spacing: [2.0, 3.5]
  - solver.formulation: [mueller]
    solver.stiffness: [250.0, 1000.0, 4000.0]
  - solver.formulation: [mueller]
    solver.substeps: [8, 16, 32]
  - solver.formulation: [mueller]
    solver.dtype: [float32]
