"""An array-encoded quadtree over an n x n grid of finest cells (the essay's section 2.4).

Nodes live in one int64 table ``nodes[capacity, NODE_FIELDS]``: the index range
[I0, I1) x [J0, J1) of finest cells a node covers, its PARENT, its first CHILD (-1 for a leaf;
the four children are one contiguous block: SW, SE, NW, NE, as the essay's ``search`` orders
them) and its LEVEL. A node splits at the integer midpoints of its ranges, as the essay's
``search`` does, so sizes that are not powers of two (96, 112) work: a range of width 1 gives an
empty child, which has zero area and is never a leaf of the partition. Freed child blocks go on
a free stack and are reused first, so the table never grows past the fully refined tree.

Neighbours follow Samet (1989): from a leaf, climb while the node's face in the search direction
is its parent's face (up to the common ancestor), step to the sibling across the face, and
descend towards the source, taking at each level the child on the near side that overlaps the
source's face, until a leaf or the source's level; a non-leaf at the source's level contributes
all its leaves along that face. A face on the domain edge has border nodes instead: one per
finest cell along the edge (the ghost cells of Stam's grid), numbered after the nodes.
"""
import numpy as np

from ._jit import jit

I0, I1, J0, J1, PARENT, CHILD, LEVEL = 0, 1, 2, 3, 4, 5, 6
"""Columns of the node table."""
NODE_FIELDS = 7
LEAF = -1
"""CHILD of a leaf."""
ROOT = 0
"""Index of the root node."""
EAST, SOUTH, NORTH, WEST = 0, 1, 2, 3
"""Search directions, in the order the grid stencil sums its neighbours (x+1, y-1, y+1, x-1)."""
META_BLOCKS, META_FREE = 0, 1
"""meta[0]: child blocks ever allocated (high-water mark); meta[1]: blocks on the free stack."""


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


def new_tree(n: int):
    """(nodes, meta, free) for an n x n grid, holding only the root (a single leaf)."""
    capacity = 1 + 4 * max_internal_nodes(n)
    nodes = np.full((capacity, NODE_FIELDS), -1, np.int64)
    nodes[ROOT] = (0, n, 0, n, -1, LEAF, 0)
    meta = np.zeros(2, np.int64)
    free = np.zeros(max(max_internal_nodes(n), 1), np.int64)
    return nodes, meta, free


@jit
def area(nodes, k):
    return (nodes[k, I1] - nodes[k, I0]) * (nodes[k, J1] - nodes[k, J0])


@jit
def can_split(nodes, k):
    """A leaf can split when it covers more than one finest cell."""
    return area(nodes, k) > 1


@jit
def split(nodes, meta, free, k, values):
    """Split leaf k into four children at its midpoints; each child copies k's values.

    values: (fields, capacity) array of per-node field values. Returns the first child index.
    A copy conserves every field's integral exactly (the children tile k).
    """
    if meta[META_FREE] > 0:
        meta[META_FREE] -= 1
        first = free[meta[META_FREE]]
    else:
        first = 1 + 4 * meta[META_BLOCKS]
        meta[META_BLOCKS] += 1
    i0, i1, j0, j1 = nodes[k, I0], nodes[k, I1], nodes[k, J0], nodes[k, J1]
    mi = (i0 + i1) // 2
    mj = (j0 + j1) // 2
    for q in range(4):
        c = first + q
        nodes[c, I0] = i0 if q % 2 == 0 else mi
        nodes[c, I1] = mi if q % 2 == 0 else i1
        nodes[c, J0] = j0 if q < 2 else mj
        nodes[c, J1] = mj if q < 2 else j1
        nodes[c, PARENT] = k
        nodes[c, CHILD] = LEAF
        nodes[c, LEVEL] = nodes[k, LEVEL] + 1
        for f in range(values.shape[0]):
            values[f, c] = values[f, k]
    nodes[k, CHILD] = first
    return first


@jit
def merge(nodes, meta, free, k, values):
    """Make k a leaf again: its values become the area-weighted means of its four leaf
    children (so each field's integral is conserved), and the child block is freed."""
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
def locate(nodes, i, j):
    """The leaf containing finest cell (i, j): descend from the root by midpoints, O(log n)."""
    k = ROOT
    while nodes[k, CHILD] != LEAF:
        first = nodes[k, CHILD]
        mi = (nodes[k, I0] + nodes[k, I1]) // 2
        mj = (nodes[k, J0] + nodes[k, J1]) // 2
        k = first + (0 if i < mi else 1) + (0 if j < mj else 2)
    return k


@jit
def _leaves_below(nodes, top_node, direction, out, start):
    """Depth-first walk under top_node writing its non-empty leaves into out from ``start``;
    with direction >= 0 only descendants on top_node's face opposite ``direction`` (the face
    that looks back at a searching neighbour). Returns the new end of out."""
    count = start
    stack = np.empty(64 * 4 + 4, np.int64)
    top = 0
    stack[top] = top_node
    top += 1
    while top > 0:
        top -= 1
        k = stack[top]
        if nodes[k, CHILD] == LEAF:
            if area(nodes, k) > 0:
                out[count] = k
                count += 1
        else:
            for q in range(4):
                c = nodes[k, CHILD] + q
                if direction < 0 or _near_side(nodes, c, top_node, direction):
                    stack[top] = c
                    top += 1
    return count


@jit
def collect_leaves(nodes, out):
    """Write the non-empty leaves into out (row-major by lower-left cell); returns the count.

    Row-major order makes a fully refined tree's sweeps visit cells in the uniform grid's order.
    """
    count = _leaves_below(nodes, ROOT, -1, out, 0)
    keys = np.empty(count, np.int64)
    n = nodes[ROOT, I1]
    for m in range(count):
        keys[m] = nodes[out[m], J0] * n + nodes[out[m], I0]
    order = np.argsort(keys, kind="mergesort")
    sorted_leaves = out[:count][order]
    out[:count] = sorted_leaves
    return count


@jit
def _face_is_parents(nodes, k, direction):
    """True when node k's face in ``direction`` lies on its parent's face."""
    p = nodes[k, PARENT]
    if direction == EAST:
        return nodes[k, I1] == nodes[p, I1]
    if direction == WEST:
        return nodes[k, I0] == nodes[p, I0]
    if direction == NORTH:
        return nodes[k, J1] == nodes[p, J1]
    return nodes[k, J0] == nodes[p, J0]


@jit
def _across(nodes, k, direction):
    """The non-empty sibling of k across its face in ``direction`` with k's perpendicular range.
    (A degenerate split makes empty children that share corners with real ones: skip them.)"""
    first = nodes[nodes[k, PARENT], CHILD]
    for q in range(4):
        c = first + q
        if area(nodes, c) == 0:
            continue
        same_rows = nodes[c, J0] == nodes[k, J0] and nodes[c, J1] == nodes[k, J1]
        same_columns = nodes[c, I0] == nodes[k, I0] and nodes[c, I1] == nodes[k, I1]
        if direction == EAST and nodes[c, I0] == nodes[k, I1] and same_rows:
            return c
        if direction == WEST and nodes[c, I1] == nodes[k, I0] and same_rows:
            return c
        if direction == NORTH and nodes[c, J0] == nodes[k, J1] and same_columns:
            return c
        if direction == SOUTH and nodes[c, J1] == nodes[k, J0] and same_columns:
            return c
    return -1


@jit
def _near_side(nodes, c, t, direction):
    """Is child c of t on t's face that looks back at the source (the face opposite direction)?"""
    if direction == EAST:
        return nodes[c, I0] == nodes[t, I0]
    if direction == WEST:
        return nodes[c, I1] == nodes[t, I1]
    if direction == NORTH:
        return nodes[c, J0] == nodes[t, J0]
    return nodes[c, J1] == nodes[t, J1]


@jit
def _overlaps(nodes, c, s, direction):
    """Does node c overlap node s's face segment (the range perpendicular to direction)?"""
    if direction == EAST or direction == WEST:
        return nodes[c, J0] < nodes[s, J1] and nodes[s, J0] < nodes[c, J1]
    return nodes[c, I0] < nodes[s, I1] and nodes[s, I0] < nodes[c, I1]


@jit
def face_neighbours(nodes, s, direction, border_base, out):
    """Samet's neighbours of leaf s in ``direction``: writes node (or border) ids into out and
    returns their count. Border node ids are border_base + direction * n + cell along the edge."""
    n = nodes[ROOT, I1]
    k = s
    while k != ROOT and _face_is_parents(nodes, k, direction):
        k = nodes[k, PARENT]
    if k == ROOT:  # the face is on the domain edge: one border node per finest cell along it
        count = 0
        lo = nodes[s, J0] if direction == EAST or direction == WEST else nodes[s, I0]
        hi = nodes[s, J1] if direction == EAST or direction == WEST else nodes[s, I1]
        for cell in range(lo, hi):
            out[count] = border_base + direction * n + cell
            count += 1
        return count
    t = _across(nodes, k, direction)
    level = nodes[s, LEVEL]
    while nodes[t, CHILD] != LEAF and nodes[t, LEVEL] < level:
        first = nodes[t, CHILD]
        step = -1
        for q in range(4):
            c = first + q
            if area(nodes, c) > 0 and _near_side(nodes, c, t, direction) and _overlaps(nodes, c, s, direction):
                step = c
                break
        if step < 0:  # cannot happen in a valid tree; never loop forever
            break
        t = step
    if nodes[t, CHILD] == LEAF:
        out[0] = t
        return 1
    return _leaves_below(nodes, t, direction, out, 0)  # an equal-level non-leaf: its leaves along the face
