# G. I. Taylor's decaying vortex (1918) on all four algorithms at their defaults, against its exact
# solution: a vortex of core radius 1/32 of the box at Re = 100 (peak speed 0.32, viscosity 1e-4),
# small in a box that stays at rest, to t = 0.5 (s = 1.2: the core has grown by 10%), dt = 0.0025
# (at 0.01 the grids' error is the time step's: 17% at every size from 128^2 up). The error is
# taylor_vortex_l2_velocity, the relative L2 velocity error over the whole box, each frame; the
# walls (grids) or the periodic images (particles) change the exact field by less than
# taylor_vortex_wall_speed (below 1e-79 of the peak speed here). SPH's viscosity is the physical
# one, set to the grids' default so that Re is the same. The quadtree refines only near the
# vortex; its solves are multigrid V-cycles on its own levels (its default). About 4 minutes on 2
# cores at the solves it had before (10 Gauss-Seidel sweeps); not re-timed since.
name: taylor-vortex
scene: taylor_vortex
frames: 200
trials: 1
dt: 0.0025
seed: 0
jit: cached
threads: 1
sweep:
  - algorithm: [eulerian, quadtree]
    n: [16384, 65536, 262144]
  - cases:
      - {algorithm: sph-grid, solver: {viscosity: 0.0001, substeps: auto}}
    n: [4096, 16384]
