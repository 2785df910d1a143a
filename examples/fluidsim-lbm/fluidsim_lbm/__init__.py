"""fluidsim-lbm: lattice-Boltzmann D2Q9 as a fifth fluidsim algorithm (a worked plugin example).

This module is what the ``fluidsim.algorithms`` entry point names: it imports neither numba nor
fluidsim's kernels (the parent of ``fluidsim run`` and ``sweep`` never compiles). The solver
(fluidsim_lbm.solver) and its kernels (fluidsim_lbm.kernels) are loaded by import path when a
trial builds it; ``kernels`` names the kernel module so fluidsim's cache tag covers its source.
It is built the way fluidsim's own algorithms are (fluidsim/algorithms/<name>/__init__.py): the
spec holds the package's own parameter model and stage function.
"""
from fluidsim.registry import AlgorithmSpec

__version__ = "0.1.0"

from .params import LBMParams


def stages(params, requires) -> list[str]:
    """A lattice step: relax every node towards equilibrium, then stream to the neighbours
    (bounce-back at the walls, the lid's momentum added, wrapping in a periodic box)."""
    return ["collide", "stream"]


ALGORITHM = AlgorithmSpec(
    name="lbm",
    family="grid",  # it runs the grid form of each scene: cell-centred (side, side) fields
    params=LBMParams,
    capabilities=frozenset({"lid", "periodic"}),  # velocity only: no dye, sources or obstacles
    solver="fluidsim_lbm.solver:LBMSolver",
    stages=stages,
    theory=("n", "O(n)", 1.0),
    title="Lattice-Boltzmann D2Q9 (plugin)",
    colour="#9467bd",
    bytes_per_parcel=200,  # two float64 copies of nine distributions (144 bytes), with room
    default_origin="fluidsim-lbm's: the usual D2Q9 TRT settings (Ma 0.1, Lambda 3/16)",
    kernels=("fluidsim_lbm.kernels",),
)
