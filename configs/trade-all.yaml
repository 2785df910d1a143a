# Which algorithm for a given accuracy: all four on one physics, the Taylor-Green vortex in the
# periodic unit box at Re = 100 (viscosity 0.01, U = 1), to t = 1 against its exact solution.
# Every frame advances the same simulated time (dt = 0.01, 100 frames), so ms per frame is the
# cost of 1/100 of a unit of time on every algorithm, and the error (tg_l2_velocity, the last
# frame's relative L2 velocity error) is the same measure on cells and on particles. Each
# algorithm runs over its own knobs at three or more resolutions:
#   grids     32^2, 64^2, 128^2 (256^2 at the defaults): advection, linear solver and its cycles
#             or sweeps (the essay's 10 lexicographic sweeps from zero among them), and substeps (a
#             frame of k steps of dt / k: the grids' answer to a fixed frame time);
#   quadtree  the same resolutions, sweeps, advection, the activity criterion's velocity
#             tolerance, trees held coarser than the finest cells (max_level), and substeps, all with
#             the Gauss-Seidel sweeps from zero that results/trade-all was run with (pinned: the tree's
#             default is now multigrid on its levels, docs/measurements/quadtree.md);
#   particles 32, 64, 128 across (n = 1024, 4096, 16384): Mueller's formulation (the essay's,
#             pinned) with auto and fixed substeps and particle shifting, and WCSPH at its
#             defaults (the default in a periodic box: shifting 0.15 in 4 passes a step);
#             sph-brute at the two smaller sizes (its O(n^2) search at 16384 would take
#             minutes a frame).
# SPH's viscosity is not a knob here: it is the physical one (Mueller's Laplacian, WCSPH's
# Morris term), and another value is another Reynolds number. `fluidsim report` draws every point with the frontier across
# algorithms, and tabulates the cheapest setting per error bound and the most accurate within a
# frame budget of 16.7 ms and 33 ms. About 6 minutes on 2 cores.
name: trade-all
scene: taylor_green
frames: 100
trials: 1
dt: 0.01
seed: 0
jit: cached
threads: 1
sweep:
  - cases:
      - {algorithm: eulerian, solver: {viscosity: 0.01}}
    n: [1024, 4096, 16384]
    solver.advection: [linear, maccormack]
    solver.cycles: [1, 4]
  - cases:
      - {algorithm: eulerian, solver: {viscosity: 0.01}}
    n: [65536]
  - cases:
      - {algorithm: eulerian, solver: {viscosity: 0.01}}
    n: [4096, 16384]
    solver.cycles: [1, 4]
    solver.substeps: [2, 4]    # a frame of four steps: the Courant number at 128^2 falls from 1.28 to 0.32
  - cases:
      - {algorithm: eulerian, solver: {viscosity: 0.01}}
    n: [4096]
    solver.substeps: [8]
  - cases:
      - algorithm: eulerian    # the essay's frame
        solver: {viscosity: 0.01, linear_solver: gauss-seidel, ordering: lexicographic, warm_start: false,
                 advection: linear}
    n: [1024, 4096, 16384]
    solver.iterations: [10, 40]
  - cases:
      - {algorithm: quadtree, solver: {viscosity: 0.01, block: 1, linear_solver: gauss-seidel, warm_start: false, advection: linear}}
    n: [1024, 4096, 16384]
    solver.iterations: [10, 40]
    solver.velocity_tolerance: [0.001, 0.1]
  - cases:
      - {algorithm: quadtree, solver: {viscosity: 0.01, block: 1, adapt: false, iterations: 40, linear_solver: gauss-seidel, warm_start: false, advection: linear}}
    n: [16384]
    solver.max_level: [5, 6]   # leaves of 4 x 4 and 2 x 2 finest cells
  - cases:
      - {algorithm: quadtree, solver: {viscosity: 0.01, block: 1, iterations: 40, linear_solver: gauss-seidel, warm_start: false, advection: linear}}
    n: [16384]
    solver.substeps: [4]
  - cases:
      - {algorithm: quadtree, solver: {viscosity: 0.01, block: 1, advection: maccormack, linear_solver: gauss-seidel, warm_start: false}}
    n: [1024, 4096, 16384]
    solver.iterations: [10, 40]
  - cases:
      - {algorithm: quadtree, solver: {viscosity: 0.01, block: 1, advection: maccormack, iterations: 40, linear_solver: gauss-seidel, warm_start: false}}
    n: [4096]
    solver.substeps: [4]
  - cases:
      - {algorithm: sph-grid, solver: {formulation: mueller, viscosity: 0.01, substeps: auto}}
    n: [1024, 4096, 16384]
  - cases:
      - {algorithm: sph-grid, solver: {formulation: mueller, viscosity: 0.01, substeps: auto}}
    n: [1024, 4096, 16384]
    solver.shifting: [0.02]    # particle shifting: the particles kept evenly spread
  - cases:
      - {algorithm: sph-grid, solver: {formulation: wcsph, viscosity: 0.01, substeps: auto}}
    n: [1024, 4096, 16384]
  - cases:
      - {algorithm: sph-grid, solver: {formulation: mueller, viscosity: 0.01}}
    n: [4096]
    solver.substeps: [4, 8]    # fixed, against auto's 7 at 64 across
  - cases:
      - {algorithm: sph-brute, solver: {formulation: mueller, viscosity: 0.01, substeps: auto}}
    n: [1024, 4096]
