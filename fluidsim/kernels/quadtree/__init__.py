"""The quadtree's kernels, by concern (the essay's section 2.4):

- ``layout``: the node table's columns, position space's slots, field rows, stencil codes, and
  the bundles (namedtuples of arrays) kernels take: Tree, Leaves, Faces, Adaptation;
- ``tree``: building the tree, split and merge, the point search, the row-major leaf list;
- ``neighbours``: Samet's neighbour finding and the cell map's lookups;
- ``faces``: each leaf's faces and geometry (build_faces);
- ``leaves``: operations on leaves: set_border, the Gauss-Seidel sweep, divergence, gradient;
- ``backtrace``: semi-Lagrangian advection and MacCormack's correction on leaves;
- ``adaptation``: marking, 2:1 grading and applying splits and merges.

Everything public is importable from here (``from fluidsim.kernels import quadtree as qt``).
"""
from .adaptation import apply_adaptation, balance_marks, mark_adaptation
from .backtrace import _lattice  # noqa: F401  (tested on its own)
from .backtrace import advect_leaves, advect_velocity_leaves, maccormack_leaves
from .faces import build_faces
from .layout import *  # noqa: F401,F403  (the layout's names are the package's vocabulary)
from .leaves import (divergence_leaves, gather, gauss_seidel_leaves, load_cells, pressure_coefficients, scatter,
                     set_border, solve_coefficients, subtract_gradient_leaves)
from .neighbours import face_neighbours, paint_leaves
from .tree import (area, can_split, collect_cut, collect_leaves, count_refinement, grown_tree, locate, max_internal_nodes, may_split,
                   merge, new_tree, refine_all, refine_where, split)

__all__ = [
    "Adaptation", "Faces", "Leaves", "Tree", "advect_leaves", "advect_velocity_leaves", "apply_adaptation", "area",
    "balance_marks", "build_faces", "can_split", "collect_cut", "collect_leaves", "count_refinement", "divergence_leaves",
    "face_neighbours", "gather", "gauss_seidel_leaves", "grown_tree", "load_cells", "locate", "maccormack_leaves",
    "mark_adaptation", "max_internal_nodes", "may_split", "merge", "new_tree", "paint_leaves",
    "pressure_coefficients", "refine_all", "refine_where", "scatter", "set_border", "solve_coefficients", "split",
    "subtract_gradient_leaves",
]
