# The plume (configs/plume.yaml) on the adaptive quadtree at the same finest resolution, with
# the activity criterion: leaves split where fluid is (density above 1% of the largest) or moves
# (a velocity component above 0.1% of the largest), or at a source; four leaf siblings merge
# where none of them nor their neighbours is active; neighbours stay within one level (2:1).
# lookup: cell-map finds leaves from a map of the finest cells instead of Samet's search (the
# essay's, lookup: tree): the same leaves and results, O(1). velocity_tolerance is the trade
# knob: benchmarks/bench_quadtree.py measures time and error against the uniform run for
# 3e-4 .. 1e-1 (the essay's spread thresholds lose ~99% here); 1e-3 keeps the density within 5%
# of the uniform run's after 100 frames at 1024^2 and 2048^2 (3e-3: 2.2% and 9.5%).
# solver.start: active starts the tree refined only at the source, in arrays that grow with it:
# a fraction of the memory, for a coarser first frame (docs/measurements/quadtree.md).
name: plume-quadtree
algorithm: quadtree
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
  criterion: activity
  density_tolerance: 0.01
  velocity_tolerance: 0.001
  balance: true
  lookup: cell-map     # leaves found from a map of the finest cells: same results, O(1) lookups
  linear_solver: gauss-seidel  # the essay's solves, with which these figures were measured (against the
  warm_start: false            # uniform grid with the same solves); the defaults converge them (multigrid)
  advection: linear            # and Stam's back-trace, as measured (the default is MacCormack)
  block: 1                     # cell leaves, as measured (the default, auto, makes blocks of 16 at 1024^2)
scene_params:
  center: [0.5, 0.1]
  radius: 0.02
  density_rate: 100.0
  lift: 5.0
