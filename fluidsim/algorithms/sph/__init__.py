"""Smoothed-particle hydrodynamics' physics, shared by the essay's third and fourth algorithms.

Not an algorithm's home itself: sph-brute (fluidsim/algorithms/sph_brute/) and sph-grid
(fluidsim/algorithms/sph_grid/) differ only in their neighbour search, and share everything
here: ``params`` (the config's solver block, both formulations), ``stages`` (a frame's stage
names and what the ``auto`` values resolve to), ``rules`` (what a scene changes or refuses) and
``physics`` (the solver both subclass: density, forces, walls, the step, shifting).
"""

CAPABILITIES = frozenset({"gravity", "free_surface", "two_fluids", "obstacles", "periodic"})
"""What both SPH algorithms model."""
