# A plume: a small source of density and upward velocity near the bottom of a large, still,
# empty box. The case the essay expected the quadtree to win (section 5). Runs on `eulerian`
# and `quadtree` (--set algorithm=quadtree) at the same finest resolution.
name: plume
algorithm: eulerian
scene: plume
n: 65536               # 256^2 finest cells
frames: 100
trials: 1
dt: 0.05
seed: 0
jit: cold
flush_subnormals: true   # the empty far field decays through float32's subnormals; see benchmarks/bench_denormals.py
solver:
  iterations: 10
  dtype: float32
scene_params:
  center: [0.5, 0.1]
  radius: 0.02
  density_rate: 100.0
  lift: 5.0
