# A dam break: a column of fluid (0.25 L wide, 0.5 L tall) at rest spacing collapses under
# gravity in a closed box, on WCSPH (the default behind walls with a free surface). substeps: auto
# keeps every step under the explicit bound. frames.csv records the surge front against Martin &
# Moyce (1952), gate-corrected (read at T + scene_params.gate_shift, 0.175) and raw, and against
# Koshizuka & Oka (1996); runs.csv the largest errors over 1 <= T <= 3.
name: dam-break
algorithm: sph-grid
scene: dam_break
n: 16384
frames: 100
trials: 1
dt: 0.005
seed: 0
jit: cold
solver:
  substeps: auto
scene_params:
  width: 0.25
  height: 0.5
  h_over_spacing: 2.7
