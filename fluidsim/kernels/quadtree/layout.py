"""The quadtree's array layout: the node table's columns, the leaves' and faces' arrays, the
field rows, the slot numbering of position space, and the bundles kernels take them in.

Nothing here is compiled: kernels read these names as compile-time constants, and the bundles
are namedtuples of arrays (numba passes them as one struct; their fields load as the arrays do).
"""
from collections import namedtuple

import numpy as np

# -- the node table ---------------------------------------------------------------------------
I0, I1, J0, J1, PARENT, CHILD, LEVEL = 0, 1, 2, 3, 4, 5, 6
"""Columns of the node table ``nodes[k]``: the index range [I0, I1) x [J0, J1) of finest cells
node k covers, its parent, its first child and its level. A leaf's ``boxes[position]`` row holds
the same four ranges in the same columns (I0, I1, J0, J1)."""
NODE_FIELDS = 7
LEAF = -1
"""CHILD of a leaf."""
ROOT = 0
"""Index of the root node."""
META_BLOCKS, META_FREE = 0, 1
"""meta[0]: child blocks ever allocated (high-water mark); meta[1]: blocks on the free stack."""
STACK_SIZE = 64 * 3 + 4
"""Depth-first stack bound: three siblings wait per level, and a tree over int64 ranges has < 64 levels."""
INDEX = np.uint32
"""The solver's index arrays (faces' ``ids`` and ``offsets``, the cell map ``leaf_at``,
``border_leaf``, ``leaves``, ``position_of``): unsigned, so numba indexes with the values they
hold without its negative-index wraparound (a shift, an and and an add per load, on the
sweeps' path; as kernels/cells.py found for SPH), and 4 bytes each (up to 4.29e9 faces)."""

# -- directions, faces and stencils -------------------------------------------------------------
EAST, SOUTH, NORTH, WEST = 0, 1, 2, 3
"""Search directions, in the order the grid stencil sums its neighbours (x+1, y-1, y+1, x-1)."""
UNIT_FINEST, UNIT_COARSE, FOUR_FACES = 1, 2, 3
"""build_faces' codes of a leaf's stencil: the uniform grid's (one face per side, each of weight 1,
the west one the previous position) for a finest cell (whose solve coefficients are the same for
all such leaves) or for a wider leaf among equals; else one face per side of any weights (a
leaf beside coarser ones); 0 otherwise."""

# -- position space -----------------------------------------------------------------------------
# Field arrays have one slot per leaf position, then 4n border slots (base + direction * n +
# cell) and 4 corner slots (SW, SE, NW, NE): the ghost cells of Stam's grid, so neighbour ids
# index them directly.
CORNER_SW, CORNER_SE, CORNER_NW, CORNER_NE = 0, 1, 2, 3
"""Corner slots after the 4n border slots."""
X, Y = 0, 1
"""Rows of ``centres``: each leaf's centre in Stam units (cell i's centre is i + 1)."""
DENSITY, U, V = 0, 1, 2
"""The first rows of the solver's field tables (node-space ``fields``, position-space ``pf``),
which adaptation reads: density, x and y velocity."""

# -- adaptation criteria ------------------------------------------------------------------------
SPREAD, ACTIVITY = 0, 1
"""Adaptation criteria: the essay's density spreads, or activity (fluid present or moving)."""

# -- bundles ------------------------------------------------------------------------------------
# Kernels read a bundle's arrays by the index constants below (``faces[F_IDS]``), which work on
# the namedtuple and on a plain tuple of it alike. The solver passes plain tuples: numba types a
# plain tuple of arrays in C from its fingerprint (0.6 us a call, measured), a namedtuple in
# Python (1.3-1.6 us), and a frame makes some 30 calls (design notes 81).
Tree = namedtuple("Tree", "nodes meta free")
"""The node table, its block counters (META_BLOCKS, META_FREE) and the stack of freed child blocks."""
T_NODES, T_META, T_FREE = range(3)

Leaves = namedtuple("Leaves", "leaves position_of boxes centres areas weight_sums leaf_at border_leaf")
"""The leaves in position space (row-major): ``leaves[position]`` its node, ``position_of[node]``
its position, ``boxes[position]`` its cells (columns I0, I1, J0, J1), ``centres[X | Y, position]``,
``areas`` (finest cells) and ``weight_sums`` (its faces' weights), the cell map
``leaf_at[j, i]`` (the position over finest cell (i, j); 1 x 1 without lookup: cell-map) and
``border_leaf[direction * n + cell]`` (the position along each border slot)."""
L_LEAVES, L_POSITION_OF, L_BOXES, L_CENTRES, L_AREAS, L_WEIGHT_SUMS, L_LEAF_AT, L_BORDER_LEAF = range(8)

Faces = namedtuple("Faces", "offsets ids weight length direction stencil")
"""Every leaf's faces as CSR rows ``offsets[position]:offsets[position + 1]`` (E, S, N, W): the
slot across each (``ids``), its weight (length / centre distance), its length, its direction,
and per leaf its stencil's code (UNIT_FINEST, UNIT_COARSE, FOUR_FACES or 0)."""
F_OFFSETS, F_IDS, F_WEIGHT, F_LENGTH, F_DIRECTION, F_STENCIL = range(6)

Adaptation = namedtuple("Adaptation", "criterion coarsen_threshold refine_threshold density_tolerance "
                                      "velocity_tolerance max_level keep_rows")
"""What mark_adaptation decides with: the criterion (SPREAD, ACTIVITY), its thresholds and
tolerances, the deepest level a split may reach, and the rows (source rates) whose values must
agree for four siblings to merge."""
A_CRITERION, A_COARSEN_THRESHOLD, A_REFINE_THRESHOLD, A_DENSITY_TOLERANCE, A_VELOCITY_TOLERANCE, A_MAX_LEVEL, \
    A_KEEP_ROWS = range(7)


def _check(bundle, prefix: str) -> None:
    """Each index constant names its field: ``<prefix><FIELD>`` is the field's index."""
    for index, field in enumerate(bundle._fields):
        assert globals()[prefix + field.upper()] == index, (bundle.__name__, field)


for _bundle, _prefix in ((Tree, "T_"), (Leaves, "L_"), (Faces, "F_"), (Adaptation, "A_")):
    _check(_bundle, _prefix)

__all__ = ["I0", "I1", "J0", "J1", "PARENT", "CHILD", "LEVEL", "NODE_FIELDS", "LEAF", "ROOT", "META_BLOCKS", "META_FREE",
           "STACK_SIZE", "INDEX", "EAST", "SOUTH", "NORTH", "WEST", "UNIT_FINEST", "UNIT_COARSE", "FOUR_FACES",
           "CORNER_SW", "CORNER_SE", "CORNER_NW", "CORNER_NE", "X", "Y", "DENSITY", "U", "V", "SPREAD", "ACTIVITY",
           "Tree", "Leaves", "Faces", "Adaptation",
           "T_NODES", "T_META", "T_FREE", "L_LEAVES", "L_POSITION_OF", "L_BOXES",
           "L_CENTRES", "L_AREAS", "L_WEIGHT_SUMS", "L_LEAF_AT", "L_BORDER_LEAF", "F_OFFSETS",
           "F_IDS", "F_WEIGHT", "F_LENGTH", "F_DIRECTION", "F_STENCIL", "A_CRITERION",
           "A_COARSEN_THRESHOLD", "A_REFINE_THRESHOLD", "A_DENSITY_TOLERANCE", "A_VELOCITY_TOLERANCE", "A_MAX_LEVEL", "A_KEEP_ROWS"]
