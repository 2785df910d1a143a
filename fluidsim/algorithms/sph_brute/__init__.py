"""SPH with a brute-force O(n^2) neighbour search: the essay's third algorithm.

Its home: ``solver`` (every pair tested each step); its physics, parameters, stages and rules
are SPH's, shared with sph-grid (fluidsim/algorithms/sph/). This module is its spec, registered
through fluidsim's ``fluidsim.algorithms`` entry point.
"""
from ...registry import AlgorithmSpec
from ..sph import CAPABILITIES
from ..sph.params import MEASURED, SPHParams
from ..sph.rules import particle_defaults, particle_rules
from ..sph.stages import particle_stages

SPEC = AlgorithmSpec(
    "sph-brute", "particles", SPHParams, CAPABILITIES,
    solver="fluidsim.algorithms.sph_brute.solver:BruteForceSPH", stages=particle_stages,
    theory=("n^2", "O(n^2)", 2.0), title="Lagrangian SPH (brute force)", colour="#d62728",
    rules=particle_rules, scene_defaults=particle_defaults, bytes_per_parcel=400, measured=MEASURED,
)
