"""The quadtree's solver for a run's parameters: cell leaves or block leaves (the spec's solver)."""
from __future__ import annotations

import numpy as np

from ...registry import Requirements
from ..base import Solver
from .params import QuadtreeParams, block_of, velocity_tolerance_of


def quadtree_solver(fields: dict[str, np.ndarray], params: QuadtreeParams, threads: int = 1,
                    requires: Requirements = Requirements()) -> Solver:
    """The quadtree the parameters ask for: cell leaves (``block: 1``, the essay's) or block
    leaves (blocks.BlockTreeSolver), with ``block`` and ``velocity_tolerance`` resolved where they
    are ``auto`` (the solvers read numbers)."""
    block = block_of(params, np.asarray(fields["u"]).shape[0])
    params = params.model_copy(update={"block": block, "velocity_tolerance": velocity_tolerance_of(params, block)})
    if block > 1:
        from .blocks import BlockTreeSolver

        return BlockTreeSolver(fields, params, threads, requires)
    from .solver import QuadtreeSolver

    return QuadtreeSolver(fields, params, threads, requires)
