"""Neighbours: Samet's neighbour finding on the node table, and the cell map's O(1) lookups.

Samet (1989): from a leaf, climb while the node's face in the search direction is its parent's
face (up to the common ancestor), step to the sibling across the face, and descend towards the
source, taking at each level the child on the near side that overlaps the source's face, until
a leaf or the source's level; a non-leaf at the source's level contributes all its leaves along
that face. A face on the domain edge has border nodes instead: one per finest cell along the
edge (the ghost cells of Stam's grid), numbered after the nodes. The cell map (``lookup:
cell-map``) instead paints each leaf's position over its finest cells and reads runs of it.
"""
from .._jit import jit
from .layout import CHILD, EAST, I0, I1, INDEX, J0, J1, LEAF, LEVEL, NORTH, PARENT, ROOT, SOUTH, WEST
from .tree import area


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
def _leaves_below(nodes, top_node, direction, out, start, stack):
    """Depth-first walk under top_node writing its non-empty leaves into out from ``start``;
    with direction >= 0 only descendants on top_node's face opposite ``direction`` (the face
    that looks back at a searching neighbour). stack: scratch of STACK_SIZE. Returns the new end
    of out."""
    count = start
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
def face_neighbours(nodes, s, direction, border_base, out, stack):
    """Samet's neighbours of leaf s in ``direction``: writes node (or border) ids into out and
    returns their count. Border node ids are border_base + direction * n + cell along the edge.
    stack: scratch of STACK_SIZE (allocated once by the caller, not per search)."""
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
    return _leaves_below(nodes, t, direction, out, 0, stack)  # an equal-level non-leaf: its leaves along the face


@jit
def paint_leaves(boxes, count, leaf_at):
    """leaf_at[j, i] = the position of the leaf over finest cell (i, j): the cell map, O(n^2)."""
    for position in range(count):
        value = INDEX(position)
        for j in range(boxes[position, J0], boxes[position, J1]):
            for i in range(boxes[position, I0], boxes[position, I1]):
                leaf_at[j, i] = value


@jit
def _map_run(leaf_at, line, lo, hi, vertical, out):
    """The distinct values of the cell map along one line of cells, from hi - 1 down to lo."""
    count = 0
    previous = -1
    cell = hi - 1
    while cell >= lo:  # a while loop: a variable negative range step costs numba a division per call
        t = leaf_at[cell, line] if vertical else leaf_at[line, cell]
        if t != previous:
            out[count] = t
            count += 1
            previous = t
        cell -= 1
    return count


@jit
def _map_border(border_base, direction, n, lo, hi, out):
    """Border ids of the cells lo..hi-1 along the domain's edge in ``direction``."""
    for cell in range(lo, hi):
        out[cell - lo] = border_base + direction * n + cell
    return hi - lo

