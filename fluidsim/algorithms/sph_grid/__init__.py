"""SPH with a linked-cell neighbour search of cell size >= h, O(n): the essay's fourth algorithm.

Its home: ``solver`` (the cells, the particles kept in cell order); its physics, parameters,
stages and rules are SPH's, shared with sph-brute (fluidsim/algorithms/sph/). This module is its
spec, registered through fluidsim's ``fluidsim.algorithms`` entry point.
"""
from ...registry import AlgorithmSpec
from ..sph import CAPABILITIES
from ..sph.params import MEASURED, SPHParams
from ..sph.rules import particle_defaults, particle_rules
from ..sph.stages import particle_stages

SPEC = AlgorithmSpec(
    "sph-grid", "particles", SPHParams, CAPABILITIES,
    solver="fluidsim.algorithms.sph_grid.solver:LinkedCellSPH", stages=particle_stages,
    theory=("n", "O(n)", 1.0), title="Grid-optimised Lagrangian SPH", colour="#2ca02c",
    rules=particle_rules, scene_defaults=particle_defaults, bytes_per_parcel=700, measured=MEASURED,
)
