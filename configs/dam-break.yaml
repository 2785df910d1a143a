# A dam break: a column of fluid (0.25 L wide, 0.5 L tall) at rest spacing collapses under
# gravity in a closed box. substeps: auto keeps every step under the explicit bound.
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
