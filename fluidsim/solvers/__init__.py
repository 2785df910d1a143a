"""Solvers, loaded on demand from the registry (fluidsim.algorithms): solver modules import numba."""
from __future__ import annotations


def solver_class(algorithm: str):
    """The Solver subclass registered under ``algorithm`` (ValueError naming what is registered)."""
    from ..algorithms import get, load

    return load(get(algorithm).solver)


__all__ = ["solver_class"]
