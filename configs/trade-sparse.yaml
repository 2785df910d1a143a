# Speed against accuracy on sparse scenes, where an adaptive tree can hold far fewer leaves than
# the uniform grid has cells (issue 27, item 5). Two scenes, each with its own error:
#   taylor_vortex  G. I. Taylor's (1918) decaying vortex, core radius 1/32 of the box, Re = 100, to
#                  t = 0.5 (200 frames of dt 0.0025), against its exact solution
#                  (taylor_vortex_l2_velocity over the whole box, the fluid at rest included): all
#                  four algorithms at three resolutions each, and the frontier across them;
#   plume          configs/plume.yaml's buoyant plume, 100 frames of dt 0.05, against the converged
#                  reference (the uniform grid at 256^2 with 4 warm multigrid V-cycles a solve and
#                  MacCormack): the tree against the uniform grid, both at converged solves (their
#                  defaults: multigrid, warm, MacCormack), and their frontier.
# The report names each scene, and draws a frontier across algorithms per scene. SPH runs with the
# physical viscosity 1e-4 (the grids' default: the same Re) and substeps: auto; sph-brute at sizes
# its O(n^2) search can do in tens of ms a frame. The quadtree runs both leaf kinds: cell leaves
# (block: 1, the essay's) and block leaves (its default). About 8 minutes on 2 cores; committed
# under results/trade-sparse with its report.
name: trade-sparse
scene: taylor_vortex
frames: 200
trials: 1
dt: 0.0025
seed: 0
jit: cached
threads: 1
flush_subnormals: true   # the fluid at rest decays through float32's subnormals; see benchmarks/bench_denormals.py
reference:
  - label: converged   # for the plume's points only: a reference compares only with points of its scene
    scene: plume
    algorithm: eulerian
    n: 65536
    frames: 100
    dt: 0.05
    solver: {cycles: 4}
    scene_params: {center: [0.5, 0.1], radius: 0.02, density_rate: 100.0, lift: 5.0}
sweep:
  # taylor_vortex
  - algorithm: [eulerian]
    n: [16384, 65536, 262144]
    solver.cycles: [1, 4]
  - cases:                            # issue 27's target sizes, 512^2 and 1024^2 finest, at the defaults
      - {algorithm: eulerian}
      - {algorithm: quadtree, solver: {block: 1}}   # cell leaves, as results/trade-sparse holds them
    n: [1048576]
  - algorithm: [quadtree]
    n: [16384, 65536, 262144]
    solver.velocity_tolerance: [0.001, 0.01, 0.1]
    solver.adapt_every: [1, 4]
    solver.block: [1]
  - cases:                            # block leaves at the defaults (block: auto, 16 at these sizes;
      - {algorithm: quadtree}         # velocity_tolerance: auto, 0.1 in blocks), and blocks of 8
      - {algorithm: quadtree, solver: {block: 8}}
    n: [16384, 65536, 262144, 1048576]
  - cases:                            # a frame of 4 steps of dt / 4: at dt 0.0025 the grids' error is
      - {algorithm: eulerian}         # the time step's (6% at every size from 256^2 up)
      - {algorithm: quadtree, solver: {block: 1}}
      - {algorithm: quadtree}
    n: [65536, 262144]
    solver.substeps: [4]
  - cases:
      - {algorithm: sph-grid, solver: {viscosity: 0.0001, substeps: auto}}
    n: [1024, 4096, 16384]
  - cases:
      - {algorithm: sph-brute, solver: {viscosity: 0.0001, substeps: auto}}
    n: [1024, 2304, 4096]
  # the plume, at converged solves
  - cases:
      - {algorithm: eulerian, scene: plume, frames: 100, dt: 0.05,
         scene_params: {center: [0.5, 0.1], radius: 0.02, density_rate: 100.0, lift: 5.0}}
    n: [4096, 16384, 65536]
  - cases:
      - {algorithm: quadtree, scene: plume, frames: 100, dt: 0.05,
         scene_params: {center: [0.5, 0.1], radius: 0.02, density_rate: 100.0, lift: 5.0}}
    n: [16384, 65536]
    solver.velocity_tolerance: [0.001, 0.01, 0.03, 0.1]
    solver.adapt_every: [1, 4]
    solver.block: [1]
  - cases:                            # block leaves (blocks of 16 at these sizes) over their tolerance
      - {algorithm: quadtree, scene: plume, frames: 100, dt: 0.05,
         scene_params: {center: [0.5, 0.1], radius: 0.02, density_rate: 100.0, lift: 5.0}}
    n: [16384, 65536]
    solver.velocity_tolerance: [0.001, 0.03, 0.1, 0.3]
