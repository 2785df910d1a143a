"""Stam's solver on an adaptive, array-encoded quadtree: the essay's second algorithm.

Its home: ``params``, ``stages``, ``rules`` and ``solver`` (the kernels' caller; the kernels are
fluidsim/kernels/quadtree/). This module is its spec, registered through fluidsim's
``fluidsim.algorithms`` entry point.
"""
from ...registry import AlgorithmSpec
from ..stam import GRID_CAPABILITIES
from .params import MEASURED, QuadtreeParams
from .rules import quadtree_rules
from .stages import quadtree_stages

def warm_n(params) -> int:
    """The warm-up scene: 4 x 4 blocks (a tree with two coarse cuts), or 4 x 4 cells (block: 1),
    or as many as a ``max_level`` deeper than 2 needs (the rules refuse a max_level the tree
    cannot reach, and a cache priming validates its scene again). A run's block is resolved by
    the rules before this is asked, so ``auto`` here means cell leaves only where no side was
    known (the side^2 of 16 has none above 1)."""
    block = 1 if params.block == "auto" else int(params.block)
    across = max(4, 1 << int(params.max_level)) if params.max_level is not None else 4
    return (across * block) ** 2


SPEC = AlgorithmSpec(
    "quadtree", "grid", QuadtreeParams, GRID_CAPABILITIES,
    solver="fluidsim.algorithms.quadtree.factory:quadtree_solver", stages=quadtree_stages,
    theory=("n log n", "O(n log n)", None), title="Quadtree-optimised Eulerian", colour="#ff7f0e",
    rules=quadtree_rules, bytes_per_parcel=800, measured=MEASURED,
    warm_n=warm_n,
)
