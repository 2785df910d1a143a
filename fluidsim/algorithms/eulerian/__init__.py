"""Stam's stable fluids on a uniform grid: the essay's first algorithm.

Its home: ``params`` (the config's solver block), ``stages`` (a frame's stage names), ``rules``
(what a scene changes or refuses), ``solver`` (the kernels' caller, the one module importing
numba). This module is its spec, registered through fluidsim's ``fluidsim.algorithms`` entry point.
"""
from ...registry import AlgorithmSpec
from ..stam import GRID_CAPABILITIES
from .params import MEASURED, EulerianParams
from .rules import eulerian_rules
from .stages import grid_stages

SPEC = AlgorithmSpec(
    "eulerian", "grid", EulerianParams, GRID_CAPABILITIES | {"inflow", "obstacles"},
    solver="fluidsim.algorithms.eulerian.solver:EulerianSolver", stages=grid_stages,
    theory=("n", "O(n)", 1.0), title="Eulerian (uniform grid)", colour="#1f77b4",
    rules=eulerian_rules, bytes_per_parcel=64, measured=MEASURED,
)
