"""Registry of algorithms. Solver modules import numba, so they are loaded on demand."""
from __future__ import annotations

import importlib

from .params import PARAMS

_SOLVERS = {
    "eulerian": ("fluidsim.solvers.eulerian", "EulerianSolver"),
    "quadtree": ("fluidsim.solvers.quadtree", "QuadtreeSolver"),
    "sph-brute": ("fluidsim.solvers.sph", "BruteForceSPH"),
    "sph-grid": ("fluidsim.solvers.sph", "LinkedCellSPH"),
}
"""algorithm name -> (module, class); one line per algorithm."""

ALGORITHMS = tuple(_SOLVERS)


def solver_class(algorithm: str):
    """The Solver subclass registered under ``algorithm``."""
    try:
        module, cls = _SOLVERS[algorithm]
    except KeyError:
        raise ValueError(f"unknown algorithm {algorithm!r}; choose one of {', '.join(ALGORITHMS)}") from None
    return getattr(importlib.import_module(module), cls)


__all__ = ["ALGORITHMS", "PARAMS", "solver_class"]
