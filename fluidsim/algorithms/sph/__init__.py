"""Smoothed-particle hydrodynamics: the essay's third and fourth algorithms, one home.

The two differ only in their neighbour search (``brute``: every pair, O(n^2); ``cells``: a linked-
cell grid of cell size >= h, O(n)); everything else is one physics module (``physics``) over one
set of ``params``, ``stages`` and ``rules``. This module holds both specs, registered through
fluidsim's ``fluidsim.algorithms`` entry points.
"""
from ...registry import AlgorithmSpec
from .params import MEASURED, SPHParams
from .rules import particle_rules
from .stages import particle_stages

CAPABILITIES = frozenset({"gravity", "free_surface", "two_fluids", "obstacles", "periodic"})

BRUTE = AlgorithmSpec(
    "sph-brute", "particles", SPHParams, CAPABILITIES,
    solver="fluidsim.algorithms.sph.brute:BruteForceSPH", stages=particle_stages,
    theory=("n^2", "O(n^2)", 2.0), title="Lagrangian SPH (brute force)", colour="#d62728",
    rules=particle_rules, bytes_per_parcel=400, measured=MEASURED,
)
GRID = AlgorithmSpec(
    "sph-grid", "particles", SPHParams, CAPABILITIES,
    solver="fluidsim.algorithms.sph.cells:LinkedCellSPH", stages=particle_stages,
    theory=("n", "O(n)", 1.0), title="Grid-optimised Lagrangian SPH", colour="#2ca02c",
    rules=particle_rules, bytes_per_parcel=700, measured=MEASURED,
)
