"""The tree: an array-encoded quadtree over an n x n grid of finest cells (the essay's section 2.4).

Nodes live in one int64 table ``nodes[capacity, NODE_FIELDS]`` (columns in layout.py): the
index range [I0, I1) x [J0, J1) of finest cells a node covers, its PARENT, its first CHILD (-1
for a leaf; the four children are one contiguous block: SW, SE, NW, NE, as the essay's
``search`` orders them) and its LEVEL. A node splits at the integer midpoints of its ranges, as
the essay's ``search`` does, so sizes that are not powers of two (96, 112) work: a range of
width 1 gives an empty child, which has zero area and is never a leaf of the partition. Freed
child blocks go on a free stack and are reused first, so the table never grows past the fully
refined tree. Here: building the tree, split and merge, the O(log n) point search, and the
row-major list of leaves.
"""
import numpy as np

from .._jit import jit, jit_inline
from .layout import (
    CHILD, I0, I1, J0, J1, LEAF, LEVEL, META_BLOCKS, META_FREE, NODE_FIELDS, PARENT, ROOT, STACK_SIZE, T_FREE,
    T_META, T_NODES, Tree,
)


def max_internal_nodes(n: int) -> int:
    """Internal nodes of the fully refined tree over n x n cells (sizes the node table)."""
    memo: dict[tuple[int, int], int] = {}

    def count(w: int, h: int) -> int:
        if w * h <= 1:
            return 0
        key = (w, h)
        if key not in memo:
            wl, hl = w // 2, h // 2
            memo[key] = 1 + sum(count(a, b) for a in (wl, w - wl) for b in (hl, h - hl))
        return memo[key]

    return count(n, n)


def new_tree(n: int, blocks: int | None = None) -> Tree:
    """Tree(nodes, meta, free) for an n x n grid, holding only the root (a single leaf), with room
    for ``blocks`` child blocks (default: the fully refined tree's)."""
    blocks = max_internal_nodes(n) if blocks is None else blocks
    nodes = np.full((1 + 4 * blocks, NODE_FIELDS), -1, np.int64)
    nodes[ROOT] = (0, n, 0, n, -1, LEAF, 0)
    meta = np.zeros(2, np.int64)
    free = np.zeros(max(blocks, 1), np.int64)
    return Tree(nodes, meta, free)


def grown_tree(nodes, free, blocks: int):
    """(nodes, free) with room for ``blocks`` child blocks, holding the same tree: rows are node
    ids, so a larger table keeps every id, and new rows are unused (-1)."""
    grown = np.full((1 + 4 * blocks, NODE_FIELDS), -1, np.int64)
    grown[:nodes.shape[0]] = nodes
    stack = np.zeros(max(blocks, 1), np.int64)
    stack[:free.shape[0]] = free
    return grown, stack


@jit
def area(nodes, k):
    return (nodes[k, I1] - nodes[k, I0]) * (nodes[k, J1] - nodes[k, J0])


@jit
def can_split(nodes, k):
    """A leaf can split when it covers more than one finest cell."""
    return area(nodes, k) > 1


@jit
def may_split(nodes, k, max_level):
    """A leaf may split when it can and its children would be no deeper than ``max_level``."""
    return area(nodes, k) > 1 and nodes[k, LEVEL] < max_level


@jit
def _child_box(i0, i1, j0, j1, q):
    """The cells of child q (SW, SE, NW, NE) of the box [i0, i1) x [j0, j1): split at the integer
    midpoints, as the essay's ``search``."""
    mi = (i0 + i1) // 2
    mj = (j0 + j1) // 2
    return (i0 if q % 2 == 0 else mi, mi if q % 2 == 0 else i1, j0 if q < 2 else mj, mj if q < 2 else j1)


ONE, TWO, THREE = np.uint64(1), np.uint64(2), np.uint64(3)
"""Child offsets as the unsigned node indices of split take them."""


@jit
def split(tree, k, values):
    """Split leaf k into four children at its midpoints; each child copies k's values.

    values: (fields, capacity) array of per-node field values. Returns the first child index.
    A copy conserves every field's integral exactly (the children tile k).
    """
    nodes, meta, free = tree[T_NODES], tree[T_META], tree[T_FREE]
    if meta[META_FREE] > 0:
        meta[META_FREE] -= 1
        first = free[meta[META_FREE]]
    else:
        first = 1 + 4 * meta[META_BLOCKS]
        meta[META_BLOCKS] += 1
    # the four children written out rather than a loop over q with _child_box's branches, and
    # the fields copied in one loop: LLVM had unrolled the loop into four copies of the field
    # loop and the box's selects, 1,370 instructions linked into every kernel that splits
    # (design notes 114); the same boxes as _child_box's
    i0, i1, j0, j1 = nodes[k, I0], nodes[k, I1], nodes[k, J0], nodes[k, J1]
    mi = (i0 + i1) // 2
    mj = (j0 + j1) // 2
    level = nodes[k, LEVEL] + 1
    c = np.uint64(first)
    _child(nodes, c, i0, mi, j0, mj, k, level)
    _child(nodes, c + ONE, mi, i1, j0, mj, k, level)
    _child(nodes, c + TWO, i0, mi, mj, j1, k, level)
    _child(nodes, c + THREE, mi, i1, mj, j1, k, level)
    for f in range(values.shape[0]):
        value = values[f, k]
        values[f, c] = value
        values[f, c + ONE] = value
        values[f, c + TWO] = value
        values[f, c + THREE] = value
    nodes[k, CHILD] = first
    return first


@jit_inline
def _child(nodes, c, i0, i1, j0, j1, parent, level):
    """Node c a leaf over [i0, i1) x [j0, j1), child of ``parent`` at ``level``."""
    nodes[c, I0] = i0
    nodes[c, I1] = i1
    nodes[c, J0] = j0
    nodes[c, J1] = j1
    nodes[c, PARENT] = parent
    nodes[c, CHILD] = LEAF
    nodes[c, LEVEL] = level


@jit
def merge(tree, k, values):
    """Make k a leaf again: its values become the area-weighted means of its four leaf
    children (so each field's integral is conserved), and the child block is freed."""
    nodes, meta, free = tree[T_NODES], tree[T_META], tree[T_FREE]
    first = nodes[k, CHILD]
    total = area(nodes, k)
    for f in range(values.shape[0]):
        acc = 0.0
        for q in range(4):
            acc += area(nodes, first + q) * values[f, first + q]
        values[f, k] = acc / total
    for q in range(4):
        nodes[first + q, PARENT] = -1
        nodes[first + q, CHILD] = LEAF
    free[meta[META_FREE]] = first
    meta[META_FREE] += 1
    nodes[k, CHILD] = LEAF


@jit
def descend(nodes, k, i, j):
    """The leaf under node k containing finest cell (i, j) (k must contain it)."""
    while nodes[k, CHILD] != LEAF:
        first = nodes[k, CHILD]
        mi = (nodes[k, I0] + nodes[k, I1]) // 2
        mj = (nodes[k, J0] + nodes[k, J1]) // 2
        k = first + (0 if i < mi else 1) + (0 if j < mj else 2)
    return k


@jit
def locate(nodes, i, j):
    """The leaf containing finest cell (i, j): descend from the root by midpoints, O(log n)."""
    return descend(nodes, ROOT, i, j)


@jit
def climb_to(nodes, k, i, j):
    """The leaf containing finest cell (i, j), searched up from node k and down again."""
    while k != ROOT and not (nodes[k, I0] <= i < nodes[k, I1] and nodes[k, J0] <= j < nodes[k, J1]):
        k = nodes[k, PARENT]
    return descend(nodes, k, i, j)


@jit
def collect_leaves(nodes, out):
    """Write the non-empty leaves into out (row-major by lower-left cell); returns the count.
    (collect_cut with no depth limit.)"""
    return collect_cut(nodes, np.int64(1 << 62), out)


@jit
def collect_cut(nodes, depth, out):
    """Write the leaves of the tree cut at ``depth`` into out, row-major by lower-left cell:
    every non-empty node of level ``depth`` and every non-empty leaf above it (the leaves of the
    tree whose nodes below ``depth`` are removed: a multigrid level). Returns the count.

    Row-major order makes a fully refined tree's sweeps visit cells in the uniform grid's order.
    A depth-first walk in Z order (SW, SE, NW, NE) lists the leaves of any one row of lower
    edges from west to east (two leaves with the same lower edge lie in the same half of every
    common ancestor), so one stable counting sort by the lower edge gives row-major order, in
    O(nodes + n), reading the node table once, in the walk.
    """
    n = nodes[ROOT, I1]
    z_order = np.empty(out.shape[0], np.int64)
    row = np.empty(out.shape[0], np.int64)
    start = np.zeros(n + 1, np.int64)
    stack = np.empty(STACK_SIZE, np.int64)
    count = 0
    top = 0
    stack[top] = ROOT
    top += 1
    while top > 0:
        top -= 1
        k = stack[top]
        first = nodes[k, CHILD]
        if first == LEAF or nodes[k, LEVEL] >= depth:
            if nodes[k, I1] > nodes[k, I0] and nodes[k, J1] > nodes[k, J0]:  # non-empty
                z_order[count] = k
                row[count] = nodes[k, J0]
                start[nodes[k, J0] + 1] += 1
                count += 1
        else:
            for q in range(3, -1, -1):  # pushed NE first, so SW is walked first
                stack[top] = first + q
                top += 1
    for key in range(n):
        start[key + 1] += start[key]
    for m in range(count):
        key = row[m]
        out[start[key]] = z_order[m]
        start[key] += 1
    return count


@jit
def _holds_marked(table, i0, i1, j0, j1):
    """Does the box [i0, i1) x [j0, j1) hold a marked cell? ``table`` is the summed-area table
    of the marks: table[j, i] = marks in [0, i) x [0, j)."""
    return table[j1, i1] - table[j0, i1] - table[j1, i0] + table[j0, i0] > 0


@jit
def count_refinement(n, table, max_level):
    """The child blocks refine_where would create from the root: the splits of every box that
    holds a marked cell, may split (more than one cell, above ``max_level``), down to the
    leaves; boxes split as ``split`` splits them (_child_box)."""
    stack = np.empty((STACK_SIZE, 5), np.int64)
    stack[0] = (0, n, 0, n, 0)
    top = 1
    blocks = 0
    while top > 0:
        top -= 1
        i0, i1, j0, j1, level = stack[top, 0], stack[top, 1], stack[top, 2], stack[top, 3], stack[top, 4]
        if (i1 - i0) * (j1 - j0) <= 1 or level >= max_level or not _holds_marked(table, i0, i1, j0, j1):
            continue
        blocks += 1
        for q in range(4):
            stack[top, 0], stack[top, 1], stack[top, 2], stack[top, 3] = _child_box(i0, i1, j0, j1, q)
            stack[top, 4] = level + 1
            top += 1
    return blocks


@jit
def _refine(tree, values, max_level, table, everywhere):
    """Split, depth-first from the root, every leaf that may split and (unless ``everywhere``)
    holds a marked cell of ``table``, until none does."""
    nodes = tree[T_NODES]
    stack = np.empty(STACK_SIZE, np.int64)
    top = 0
    stack[top] = ROOT
    top += 1
    while top > 0:
        top -= 1
        k = stack[top]
        if nodes[k, CHILD] == LEAF:
            if not may_split(nodes, k, max_level):
                continue
            if not everywhere and not _holds_marked(table, nodes[k, I0], nodes[k, I1], nodes[k, J0], nodes[k, J1]):
                continue
            split(tree, k, values)
        for q in range(4):
            stack[top] = nodes[k, CHILD] + q
            top += 1


@jit
def refine_where(tree, values, max_level, table):
    """Split every leaf that holds a marked cell (``table``: their summed-area table) and may
    split, until none does: the tree a scene's initial activity asks for, built top-down, so the
    table needs only count_refinement's blocks, not the fully refined tree's."""
    _refine(tree, values, max_level, table, False)


@jit
def refine_all(tree, values, max_level):
    """Split every leaf until each covers one finest cell (the essay's starting tree), or lies
    at ``max_level``."""
    _refine(tree, values, max_level, np.zeros((1, 1), np.int32), True)

