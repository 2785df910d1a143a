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
from .advection import clamp_trace, wrap_trace
from .grid import PERIODIC

I0, I1, J0, J1, PARENT, CHILD, LEVEL = 0, 1, 2, 3, 4, 5, 6
"""Columns of the node table."""
NODE_FIELDS = 7
LEAF = -1
"""CHILD of a leaf."""
ROOT = 0
"""Index of the root node."""
EAST, SOUTH, NORTH, WEST = 0, 1, 2, 3
"""Search directions, in the order the grid stencil sums its neighbours (x+1, y-1, y+1, x-1)."""
STACK_SIZE = 64 * 3 + 4
"""Depth-first stack bound: three siblings wait per level, and a tree over int64 ranges has < 64 levels."""
META_BLOCKS, META_FREE = 0, 1
"""meta[0]: child blocks ever allocated (high-water mark); meta[1]: blocks on the free stack."""
INDEX = np.uint32
"""The solver's index arrays (faces' ``ids`` and ``offsets``, the cell map ``leaf_at``,
``border_leaf``, ``leaves``, ``position_of``): unsigned, so numba indexes with the values they
hold without its negative-index wraparound (a shift, an and and an add per load, on the
sweeps' path; as kernels/cells.py found for SPH), and 4 bytes each (up to 4.29e9 faces)."""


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


def new_tree(n: int, blocks: int | None = None):
    """(nodes, meta, free) for an n x n grid, holding only the root (a single leaf), with room
    for ``blocks`` child blocks (default: the fully refined tree's)."""
    blocks = max_internal_nodes(n) if blocks is None else blocks
    nodes = np.full((1 + 4 * blocks, NODE_FIELDS), -1, np.int64)
    nodes[ROOT] = (0, n, 0, n, -1, LEAF, 0)
    meta = np.zeros(2, np.int64)
    free = np.zeros(max(blocks, 1), np.int64)
    return nodes, meta, free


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
    for q in range(4):
        c = first + q
        nodes[c, I0], nodes[c, I1], nodes[c, J0], nodes[c, J1] = _child_box(nodes[k, I0], nodes[k, I1], nodes[k, J0],
                                                                            nodes[k, J1], q)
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
    return _descend(nodes, ROOT, i, j)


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
def collect_leaves(nodes, out):
    """Write the non-empty leaves into out (row-major by lower-left cell); returns the count.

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
        if first == LEAF:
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
        for j in range(boxes[position, 2], boxes[position, 3]):
            for i in range(boxes[position, 0], boxes[position, 1]):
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


# -- the solver's operations on leaves -------------------------------------------------------
# Field arrays have one slot per node, then 4n border slots (direction * n + cell) and 4 corner
# slots (SW, SE, NW, NE): the ghost cells of Stam's grid, so neighbour ids index them directly.
CORNER_SW, CORNER_SE, CORNER_NW, CORNER_NE = 0, 1, 2, 3
"""Corner slots after the 4n border slots."""


UNIT_FINEST, UNIT_COARSE, FOUR_FACES = 1, 2, 3
"""build_faces' codes of a leaf's stencil: the uniform grid's (one face per side, each of weight 1,
the west one the previous position) for a finest cell (whose solve coefficients are the same for
all such leaves) or for a wider leaf among equals; else one face per side of any weights (a
leaf beside coarser ones); 0 otherwise."""


@jit
def build_faces(nodes, leaves, count, capacity, offsets, ids, weight, length, direction_of, border_leaf, position_of,
                boxes, leaf_at, use_map, areas, weight_sums, stencil, centres):
    """CSR faces of every leaf, in the order E, S, N, W (the uniform stencil's summation order),
    in position space: the solver's arrays hold leaf ``position`` (row-major) at index position
    and the ghost slots after the leaves, at count + direction * n + cell (then 4 corners).
    Neighbours come from Samet's search, or with ``use_map`` from the cell map ``leaf_at``
    (painted here first): the same faces in the same order.

    For face f between leaf i and neighbour j: weight = face length / centre distance (cell
    units), length = face length. border_leaf[direction * n + cell] = the position of the leaf
    along each border slot; position_of[node] = position of each leaf; boxes[position] = its
    cells [I0, I1) x [J0, J1), in position order, so that neighbours' geometry is read from
    nearby memory. Per leaf also its area (finest cells), the sum of its face weights, its
    stencil's code (``stencil``: UNIT_FINEST, UNIT_COARSE, FOUR_FACES or 0), which the sweeps'
    fast paths read, and its centre in Stam units (``centres[0]``, ``centres[1]``, in the fields' dtype,
    where back-traces start). Returns the faces written.
    """
    n = nodes[ROOT, I1]
    for position in range(count):
        k = leaves[position]
        position_of[k] = position
        boxes[position, 0] = nodes[k, I0]
        boxes[position, 1] = nodes[k, I1]
        boxes[position, 2] = nodes[k, J0]
        boxes[position, 3] = nodes[k, J1]
        centres[0, position] = 0.5 * (boxes[position, 0] + boxes[position, 1]) + 0.5  # Stam units
        centres[1, position] = 0.5 * (boxes[position, 2] + boxes[position, 3]) + 0.5
    if use_map:
        paint_leaves(boxes, count, leaf_at)
    out = np.empty(4 * n + 4, np.int64)
    stack = np.empty(STACK_SIZE, np.int64)
    m = 0
    for position in range(count):
        offsets[position] = m
        i0, i1, j0, j1 = boxes[position, 0], boxes[position, 1], boxes[position, 2], boxes[position, 3]
        cx = 0.5 * (i0 + i1)
        cy = 0.5 * (j0 + j1)
        if use_map and i1 - i0 == 1 and j1 - j0 == 1 and 0 < i0 and i1 < n and 0 < j0 and j1 < n:
            # a finest cell inside the walls: one neighbour per side (none is finer), read off the
            # map; the general formulas below with face length 1 (weight 1 among finest cells)
            east, south, north, west = leaf_at[j0, i1], leaf_at[j0 - 1, i0], leaf_at[j1, i0], leaf_at[j0, i0 - 1]
            ids[m], ids[m + 1], ids[m + 2], ids[m + 3] = east, south, north, west
            total = 0.0
            for direction in range(4):
                pt = ids[m + direction]
                if direction == EAST or direction == WEST:
                    distance = abs(0.5 * (boxes[pt, 0] + boxes[pt, 1]) - cx)
                else:
                    distance = abs(0.5 * (boxes[pt, 2] + boxes[pt, 3]) - cy)
                weight[m + direction] = 1.0 if distance == 1.0 else 1.0 / distance
                length[m + direction] = 1.0
                direction_of[m + direction] = direction
                total += weight[m + direction]
            m += 4
            areas[position] = 1.0
            weight_sums[position] = total
            stencil[position] = UNIT_FINEST if total == 4.0 and west == position - 1 else FOUR_FACES
            continue
        for direction in range(4):
            if use_map:  # the leaves across each face, read off the map (a helper called per direction ran 10x slower)
                if direction == EAST:
                    found = _map_run(leaf_at, i1, j0, j1, True, out) if i1 < n else \
                        _map_border(capacity, EAST, n, j0, j1, out)
                elif direction == SOUTH:
                    found = _map_run(leaf_at, j0 - 1, i0, i1, False, out) if j0 > 0 else \
                        _map_border(capacity, SOUTH, n, i0, i1, out)
                elif direction == NORTH:
                    found = _map_run(leaf_at, j1, i0, i1, False, out) if j1 < n else \
                        _map_border(capacity, NORTH, n, i0, i1, out)
                else:
                    found = _map_run(leaf_at, i0 - 1, j0, j1, True, out) if i0 > 0 else \
                        _map_border(capacity, WEST, n, j0, j1, out)
            else:
                found = face_neighbours(nodes, leaves[position], direction, capacity, out, stack)
            for q in range(found):
                t = out[q]
                if t >= capacity:  # a border slot: a ghost cell one finest cell beyond the edge
                    cell = t - capacity - direction * n
                    border_leaf[direction * n + cell] = position
                    face = 1.0
                    if direction == EAST:
                        distance = n + 0.5 - cx
                    elif direction == WEST:
                        distance = cx + 0.5
                    elif direction == NORTH:
                        distance = n + 0.5 - cy
                    else:
                        distance = cy + 0.5
                    ids[m] = count + direction * n + cell
                else:
                    pt = t if use_map else position_of[t]
                    if direction == EAST or direction == WEST:
                        face = min(j1, boxes[pt, 3]) - max(j0, boxes[pt, 2])
                        distance = abs(0.5 * (boxes[pt, 0] + boxes[pt, 1]) - cx)
                    else:
                        face = min(i1, boxes[pt, 1]) - max(i0, boxes[pt, 0])
                        distance = abs(0.5 * (boxes[pt, 2] + boxes[pt, 3]) - cy)
                    ids[m] = pt
                weight[m] = face / distance
                length[m] = face
                direction_of[m] = direction
                m += 1
        total = 0.0
        ones = True
        for f in range(offsets[position], m):
            total += weight[f]
            ones = ones and weight[f] == 1.0
        cells = (i1 - i0) * (j1 - j0)
        areas[position] = cells
        weight_sums[position] = total
        four = m - offsets[position] == 4
        uniform = four and ones and ids[m - 1] == position - 1
        stencil[position] = (UNIT_FINEST if cells == 1 else UNIT_COARSE) if uniform else FOUR_FACES if four else 0
    offsets[count] = m
    return m


@jit
def gather(target, source, rows, leaves, count):
    """target[r, position] = source[r, leaves[position]] for each row r of ``rows``: node space ->
    position space."""
    for r in rows:
        for position in range(count):
            target[r, position] = source[r, leaves[position]]


@jit
def scatter(target, source, rows, leaves, count):
    """target[r, leaves[position]] = source[r, position] for each row r of ``rows``: position
    space -> node space (only the rows a frame carries; scratch rows are rewritten before use)."""
    for r in rows:
        for position in range(count):
            target[r, leaves[position]] = source[r, position]


@jit
def set_border(b, x, n, base, border_leaf):
    """Stam's set_bnd on the border slots: copy the adjacent leaf (b = 0) or reflect the normal
    component (b = 1: x velocity at E/W, b = 2: y velocity at N/S); a lid-driven box (b = 3, 4,
    as grid.LID_X, NO_SLIP_Y) reflects both at every wall, plus unit speed for x at the north
    wall. Corners averaged. A periodic box (b = 9, grid.PERIODIC): each border slot holds the leaf
    along the opposite edge, each corner the leaf in the opposite corner (exact where those
    leaves are finest cells, as the uniform grid's ghosts are)."""
    if b == PERIODIC:
        for cell in range(n):
            x[base + EAST * n + cell] = x[border_leaf[WEST * n + cell]]
            x[base + WEST * n + cell] = x[border_leaf[EAST * n + cell]]
            x[base + NORTH * n + cell] = x[border_leaf[SOUTH * n + cell]]
            x[base + SOUTH * n + cell] = x[border_leaf[NORTH * n + cell]]
        corner = base + 4 * n
        x[corner + CORNER_SW] = x[border_leaf[EAST * n + n - 1]]  # the leaf holding cell (n - 1, n - 1)
        x[corner + CORNER_SE] = x[border_leaf[WEST * n + n - 1]]  # (0, n - 1)
        x[corner + CORNER_NW] = x[border_leaf[EAST * n]]  # (n - 1, 0)
        x[corner + CORNER_NE] = x[border_leaf[WEST * n]]  # (0, 0)
        return
    lid = x.dtype.type(2.0)
    for cell in range(n):
        for direction in range(4):
            slot = base + direction * n + cell
            value = x[border_leaf[direction * n + cell]]
            normal_x = direction == EAST or direction == WEST
            if b >= 3:
                value = lid - value if (b == 3 and direction == NORTH) else -value
            elif (b == 1 and normal_x) or (b == 2 and not normal_x):
                value = -value
            x[slot] = value
    corner = base + 4 * n
    west, south = base + WEST * n, base + SOUTH * n
    east, north = base + EAST * n, base + NORTH * n
    x[corner + CORNER_SW] = 0.5 * (x[west] + x[south])
    x[corner + CORNER_NW] = 0.5 * (x[north] + x[west + n - 1])
    x[corner + CORNER_SE] = 0.5 * (x[south + n - 1] + x[east])
    x[corner + CORNER_NE] = 0.5 * (x[north + n - 1] + x[east + n - 1])


@jit
def solve_coefficients(areas, weight_sums, count, scale, a, c):
    """Per-leaf coefficients of (1 + a sum w) x - a sum w x_f = x0: a_i = scale / area_i and
    c_i = 1 / (1 + a_i sum_f w_f), in float64, stored in a's and c's dtype. Where area_i = 1 and
    the weights sum to 4 (the uniform stencil) a_i * 4 is exact, so an FMA rounds as the
    solver's own scalars do: such leaves' (a_i, c_i) are those scalars, bit for bit (tested)."""
    for i in range(count):
        ai = scale / np.float64(areas[i])
        a[i] = ai
        c[i] = 1.0 / (1.0 + ai * np.float64(weight_sums[i]))


@jit
def pressure_coefficients(weight_sums, count, a, c):
    """The pressure solve's (sum w) x - sum w x_f = rhs as solve_coefficients' form: a_i = 1 and
    c_i = 1 / sum_f w_f (float64, stored in a's and c's dtype)."""
    for i in range(count):
        a[i] = 1.0
        c[i] = 1.0 / np.float64(weight_sums[i])


@jit
def gauss_seidel_leaves(b, x, rhs, a, c, count, offsets, ids, weight, iterations, n, border_leaf, stencil, a1, c1):
    """x_i = (rhs_i + a_i sum_f w_f x_f) c_i over the leaves in row-major order, ``iterations``
    sweeps each followed by set_border: Stam's lin_solve on leaves (identical when uniform).
    Position space: leaf i is x[i], its ghosts follow at count.

    A leaf with a uniform stencil (``stencil``, from build_faces) sums it as the grid does, its west
    value from a register; a finest one also takes the grid's scalar coefficients (a1, c1: a_i
    and c_i of every such leaf). The same arithmetic, without the weight loads, the reload of
    the value just stored, or the per-leaf coefficient streams (whose addresses, relative to
    x's, made the sweep up to 1.5x slower through 4K aliasing) on the sweep's path."""
    for _ in range(iterations):
        previous = x.dtype.type(0)  # a float64 literal would promote a float32 sum
        for i in range(count):
            f0 = offsets[i]
            kind = stencil[i]
            if kind == UNIT_FINEST:
                previous = (rhs[i] + a1 * (x[ids[f0]] + x[ids[f0 + 1]] + x[ids[f0 + 2]] + previous)) * c1
            else:
                if kind == UNIT_COARSE:
                    acc = x[ids[f0]] + x[ids[f0 + 1]] + x[ids[f0 + 2]] + previous
                elif kind == FOUR_FACES:  # the loop below, unrolled: no loop exit to mispredict
                    acc = weight[f0] * x[ids[f0]]
                    acc += weight[f0 + 1] * x[ids[f0 + 1]]
                    acc += weight[f0 + 2] * x[ids[f0 + 2]]
                    acc += weight[f0 + 3] * x[ids[f0 + 3]]
                else:
                    acc = x.dtype.type(0)
                    for f in range(f0, offsets[i + 1]):
                        acc += weight[f] * x[ids[f]]
                previous = (rhs[i] + a[i] * acc) * c[i]
            x[i] = previous
        set_border(b, x, n, count, border_leaf)


@jit
def _face_sums(along_x, along_y, position, offsets, ids, length, direction_of):
    """(sum_E l f, sum_W l f, sum_N l g, sum_S l g) over a leaf's faces: f = along_x on east/west
    faces, g = along_y on north/south faces, in the faces' stored order."""
    east = along_x.dtype.type(0)
    west = along_x.dtype.type(0)
    north = along_y.dtype.type(0)
    south = along_y.dtype.type(0)
    for f in range(offsets[position], offsets[position + 1]):
        d = direction_of[f]
        if d == EAST:
            east += length[f] * along_x[ids[f]]
        elif d == WEST:
            west += length[f] * along_x[ids[f]]
        elif d == NORTH:
            north += length[f] * along_y[ids[f]]
        else:
            south += length[f] * along_y[ids[f]]
    return east, west, north, south


@jit
def divergence_leaves(u, v, rhs, p, count, offsets, ids, length, direction_of, half_h, n, border_leaf, stencil):
    """rhs_i = -h/2 (sum_E l u - sum_W l u + sum_N l v - sum_S l v), p = 0: the cell's own value
    cancels from the Green-Gauss sum since a rectangle's opposite faces have equal length. A
    leaf of one face per side (``stencil`` nonzero) reads its four faces directly."""
    for i in range(count):
        kind = stencil[i]
        f0 = offsets[i]
        if kind == UNIT_FINEST:  # unit lengths, one face per side in the order E, S, N, W
            east, south, north, west = u[ids[f0]], v[ids[f0 + 1]], v[ids[f0 + 2]], u[ids[f0 + 3]]
        elif kind != 0:  # one face per side: _face_sums unrolled
            east, south = length[f0] * u[ids[f0]], length[f0 + 1] * v[ids[f0 + 1]]
            north, west = length[f0 + 2] * v[ids[f0 + 2]], length[f0 + 3] * u[ids[f0 + 3]]
        else:
            east, west, north, south = _face_sums(u, v, i, offsets, ids, length, direction_of)
        rhs[i] = -half_h * (east - west + north - south)
        p[i] = 0.0
    set_border(np.int64(0), rhs, n, count, border_leaf)
    set_border(np.int64(0), p, n, count, border_leaf)


@jit
def subtract_gradient_leaves(u, v, p, count, offsets, ids, length, direction_of, half_n, areas, n, border_leaf, bx, by,
                             stencil):
    """(u, v) -= Green-Gauss grad p = half_n / A_i (sum_E l p - sum_W l p, sum_N l p - sum_S l p)."""
    for i in range(count):
        kind = stencil[i]
        f0 = offsets[i]
        if kind == UNIT_FINEST:
            east, south, north, west = p[ids[f0]], p[ids[f0 + 1]], p[ids[f0 + 2]], p[ids[f0 + 3]]
        elif kind != 0:
            east, south = length[f0] * p[ids[f0]], length[f0 + 1] * p[ids[f0 + 1]]
            north, west = length[f0 + 2] * p[ids[f0 + 2]], length[f0 + 3] * p[ids[f0 + 3]]
        else:
            east, west, north, south = _face_sums(p, p, i, offsets, ids, length, direction_of)
        scale = half_n / areas[i]
        u[i] -= scale * (east - west)
        v[i] -= scale * (north - south)
    set_border(bx, u, n, count, border_leaf)
    set_border(by, v, n, count, border_leaf)


@jit
def _descend(nodes, k, i, j):
    """The leaf under node k containing finest cell (i, j) (k must contain it)."""
    while nodes[k, CHILD] != LEAF:
        first = nodes[k, CHILD]
        mi = (nodes[k, I0] + nodes[k, I1]) // 2
        mj = (nodes[k, J0] + nodes[k, J1]) // 2
        k = first + (0 if i < mi else 1) + (0 if j < mj else 2)
    return k


@jit
def _slot(nodes, top, si, sj, n, position_of, base):
    """The position-space slot of Stam grid point (si, sj) in 0..n+1: a ghost slot (from base)
    on the border, else the leaf containing finest cell (si - 1, sj - 1), searched from ``top``
    (an ancestor of it)."""
    corner = base + 4 * n
    if si == 0:
        if sj == 0:
            return corner + CORNER_SW
        if sj == n + 1:
            return corner + CORNER_NW
        return base + WEST * n + sj - 1
    if si == n + 1:
        if sj == 0:
            return corner + CORNER_SE
        if sj == n + 1:
            return corner + CORNER_NE
        return base + EAST * n + sj - 1
    if sj == 0:
        return base + SOUTH * n + si - 1
    if sj == n + 1:
        return base + NORTH * n + si - 1
    return position_of[_descend(nodes, top, si - 1, sj - 1)]


@jit
def _stencil_slots(nodes, start, si0, si1, sj0, sj1, n, position_of, base):
    """Slots of the bilinear stencil's points (si0, sj0), (si0, sj1), (si1, sj0), (si1, sj1)
    (Stam grid points, 0 and n + 1 the ghosts).

    The O(log n) point search, shared: climb from ``start`` (a back-trace rarely goes far) to
    the first node holding every interior cell of the block, descend to the smallest such
    node, then a short descent per point from there.
    """
    lo_i = max(si0 - 1, 0)
    hi_i = min(si1 - 1, n - 1)
    lo_j = max(sj0 - 1, 0)
    hi_j = min(sj1 - 1, n - 1)
    top = start
    while top != ROOT and not (nodes[top, I0] <= lo_i and hi_i < nodes[top, I1]
                               and nodes[top, J0] <= lo_j and hi_j < nodes[top, J1]):
        top = nodes[top, PARENT]
    while nodes[top, CHILD] != LEAF:
        first = nodes[top, CHILD]
        mi = (nodes[top, I0] + nodes[top, I1]) // 2
        mj = (nodes[top, J0] + nodes[top, J1]) // 2
        q = (0 if lo_i < mi else 1) + (0 if lo_j < mj else 2)
        if q != (0 if hi_i < mi else 1) + (0 if hi_j < mj else 2):
            break
        top = first + q
    return (_slot(nodes, top, si0, sj0, n, position_of, base), _slot(nodes, top, si0, sj1, n, position_of, base),
            _slot(nodes, top, si1, sj0, n, position_of, base),
            _slot(nodes, top, si1, sj1, n, position_of, base))


@jit
def _climb_to(nodes, k, i, j):
    """The leaf containing finest cell (i, j), searched up from node k and down again."""
    while k != ROOT and not (nodes[k, I0] <= i < nodes[k, I1] and nodes[k, J0] <= j < nodes[k, J1]):
        k = nodes[k, PARENT]
    return _descend(nodes, k, i, j)


@jit
def _lattice(x, low, high, n, ftype):
    """On one axis, for a point x (Stam units) in the leaf spanning finest cells [low, high):
    the two lattice points of the leaf's own spacing around x (one is the leaf's centre) as
    Stam grid indices of the cells holding them (0 and n + 1: the ghosts beyond the walls),
    and x's weight towards the upper one.

    Written without unpredictable branches (a trace falls on either side of a centre at random,
    and a mispredicted branch per axis cost more than the rest of the trace): a finest leaf's
    lattice is the integers, so its lower point is floor(x); a wider leaf's is clamped with
    max/min. Both give what the lattice's definition gives, bit for bit (tested)."""
    half = ftype(0.5)
    if high - low == 1:
        lower = np.floor(x)
        a = int(lower)
        return a, a + 1, x - lower
    width = ftype(high - low)
    centre = half * ftype(low + high) + half
    lower = centre if x >= centre else centre - width
    a = max(int(np.floor(lower - half)) + 1, 0)
    b = min(int(lower + width - half) + 1, n + 1)
    return a, b, (x - lower) / width


@jit
def _start(centres, position, u, v, dt0, n, ftype, periodic):
    """The back-traced point from the centre of the leaf at ``position``, clamped as Stam's advect
    (wrapped into [0.5, n + 0.5) in a periodic box)."""
    half = ftype(0.5)
    x, y = centres[0, position] - dt0 * u[position], centres[1, position] - dt0 * v[position]
    if periodic:
        return wrap_trace(x, y, half, ftype(n))
    return clamp_trace(x, y, half, ftype(n) + half)


@jit
def _tree_trace(nodes, leaves, position, u, v, dt0, n, position_of, base, centres):
    """Back-trace from the centre of the leaf at ``position``, clamped as Stam's advect; find
    the leaf holding the point (O(log n)), and interpolate between leaves: bilinearly on the
    lattice of that leaf's own spacing through its centre, each lattice point's value read from
    the leaf holding it (a ghost beyond a wall). Returns stencil slots and weights. On a
    uniform tree this is Stam's bilinear interpolation, operation for operation."""
    ftype = u.dtype.type
    one = ftype(1.0)
    x, y = _start(centres, position, u, v, dt0, n, ftype, False)  # Samet's search does not wrap: config refuses it
    leaf = _climb_to(nodes, leaves[position], min(int(x - ftype(0.5)), n - 1), min(int(y - ftype(0.5)), n - 1))
    si0, si1, s1 = _lattice(x, nodes[leaf, I0], nodes[leaf, I1], n, ftype)
    sj0, sj1, t1 = _lattice(y, nodes[leaf, J0], nodes[leaf, J1], n, ftype)
    a, b, c, d = _stencil_slots(nodes, leaf, si0, si1, sj0, sj1, n, position_of, base)
    return a, b, c, d, one - s1, s1, one - t1, t1


@jit
def _map_point(position, u, v, dt0, n, centres, leaf_at, periodic):
    """The back-traced point of the leaf at ``position`` (as _tree_trace; wrapped in a periodic
    box) and the position of the leaf holding it, read from the cell map."""
    ftype = u.dtype.type
    x, y = _start(centres, position, u, v, dt0, n, ftype, periodic)
    return x, y, leaf_at[INDEX(min(int(y - ftype(0.5)), n - 1)), INDEX(min(int(x - ftype(0.5)), n - 1))]


@jit
def _map_stencil(x, y, p, n, base, boxes, leaf_at):
    """_tree_trace's stencil slots and upper weights (s1, t1) for point (x, y) in leaf p, every
    leaf read from the cell map instead of searched for: the same leaves and weights, O(1)."""
    ftype = type(x)
    si0, si1, s1 = _lattice(x, boxes[p, 0], boxes[p, 1], n, ftype)
    sj0, sj1, t1 = _lattice(y, boxes[p, 2], boxes[p, 3], n, ftype)
    if si0 >= 1 and sj0 >= 1 and si1 <= n and sj1 <= n:
        a, b = leaf_at[sj0 - 1, si0 - 1], leaf_at[sj1 - 1, si0 - 1]
        c, d = leaf_at[sj0 - 1, si1 - 1], leaf_at[sj1 - 1, si1 - 1]
    else:
        a, b = _map_slot(leaf_at, si0, sj0, n, base), _map_slot(leaf_at, si0, sj1, n, base)
        c, d = _map_slot(leaf_at, si1, sj0, n, base), _map_slot(leaf_at, si1, sj1, n, base)
    return a, b, c, d, s1, t1


@jit
def _map_slot(leaf_at, si, sj, n, base):
    """_slot from the cell map (which holds positions): O(1)."""
    if si == 0 or si == n + 1 or sj == 0 or sj == n + 1:
        corner = base + 4 * n
        if si == 0:
            slot = corner + CORNER_SW if sj == 0 else corner + CORNER_NW if sj == n + 1 else base + WEST * n + sj - 1
        elif si == n + 1:
            slot = corner + CORNER_SE if sj == 0 else corner + CORNER_NE if sj == n + 1 else base + EAST * n + sj - 1
        else:
            slot = base + SOUTH * n + si - 1 if sj == 0 else base + NORTH * n + si - 1
        return INDEX(slot)  # the map's type, so the caller's loads stay unsigned
    return leaf_at[sj - 1, si - 1]


@jit
def advect_leaves(b, d, d0, u, v, dt0, nodes, leaves, count, n, position_of, border_leaf, boxes, leaf_at, use_map,
                  centres, areas):
    """Stam's semi-Lagrangian advect from each leaf centre: back-trace, clamp to [0.5, n + 0.5] (b
    = PERIODIC: wrap, with ``use_map`` only),
    bilinear interpolation of d0 on the lattice of the leaf holding the traced point (_tree_trace;
    with ``use_map`` every leaf read off the cell map). A convex combination: no new extremum,
    for any dt. Position space."""
    one = d0.dtype.type(1.0)
    periodic = b == PERIODIC
    if use_map:  # one loop per lookup: a loop that branches between them per leaf ran 2x slower
        for i in range(count):
            x, y, p = _map_point(i, u, v, dt0, n, centres, leaf_at, periodic)
            # a point in a finest cell, its stencil inside the walls: Stam's, read off the map.
            # Written in the loop: as a helper returning either stencil, the loop ran 2x slower.
            xf, yf = np.floor(x), np.floor(y)
            si, sj = int(xf), int(yf)
            if 1 <= si < n and 1 <= sj < n and areas[p] == 1:
                a, bb, c, e, s1, t1 = (leaf_at[sj - 1, si - 1], leaf_at[sj, si - 1], leaf_at[sj - 1, si],
                                       leaf_at[sj, si], x - xf, y - yf)
            else:
                a, bb, c, e, s1, t1 = _map_stencil(x, y, p, n, count, boxes, leaf_at)
            s0, t0 = one - s1, one - t1
            d[i] = s0 * (t0 * d0[a] + t1 * d0[bb]) + s1 * (t0 * d0[c] + t1 * d0[e])
    else:
        for i in range(count):
            a, bb, c, e, s0, s1, t0, t1 = _tree_trace(nodes, leaves, i, u, v, dt0, n, position_of, count, centres)
            d[i] = s0 * (t0 * d0[a] + t1 * d0[bb]) + s1 * (t0 * d0[c] + t1 * d0[e])
    set_border(b, d, n, count, border_leaf)


@jit
def advect_velocity_leaves(u, v, u0, v0, dt0, nodes, leaves, count, n, position_of, border_leaf, bx, by, boxes,
                           leaf_at, use_map, centres, areas):
    """advect_leaves of u0 into u and v0 into v, both traced through (u0, v0): one point search
    serves both components (the uniform solver's two advect calls, fused; same arithmetic)."""
    one = u0.dtype.type(1.0)
    periodic = bx == PERIODIC
    if use_map:  # as advect_leaves
        for i in range(count):
            x, y, p = _map_point(i, u0, v0, dt0, n, centres, leaf_at, periodic)
            xf, yf = np.floor(x), np.floor(y)
            si, sj = int(xf), int(yf)
            if 1 <= si < n and 1 <= sj < n and areas[p] == 1:
                a, b, c, e, s1, t1 = (leaf_at[sj - 1, si - 1], leaf_at[sj, si - 1], leaf_at[sj - 1, si],
                                      leaf_at[sj, si], x - xf, y - yf)
            else:
                a, b, c, e, s1, t1 = _map_stencil(x, y, p, n, count, boxes, leaf_at)
            s0, t0 = one - s1, one - t1
            u[i] = s0 * (t0 * u0[a] + t1 * u0[b]) + s1 * (t0 * u0[c] + t1 * u0[e])
            v[i] = s0 * (t0 * v0[a] + t1 * v0[b]) + s1 * (t0 * v0[c] + t1 * v0[e])
    else:
        for i in range(count):
            a, b, c, e, s0, s1, t0, t1 = _tree_trace(nodes, leaves, i, u0, v0, dt0, n, position_of, count, centres)
            u[i] = s0 * (t0 * u0[a] + t1 * u0[b]) + s1 * (t0 * u0[c] + t1 * u0[e])
            v[i] = s0 * (t0 * v0[a] + t1 * v0[b]) + s1 * (t0 * v0[c] + t1 * v0[e])
    set_border(bx, u, n, count, border_leaf)
    set_border(by, v, n, count, border_leaf)


@jit
def maccormack_leaves(b, d, d0, back, u, v, dt0, nodes, leaves, count, n, position_of, border_leaf, boxes, leaf_at,
                      use_map, centres):
    """The MacCormack correction on leaves (Selle et al. 2008; grid's advect_maccormack): d holds
    the forward step A(d0), back the backward step A(d) along (-u, -v); d becomes d + (d0 - back)
    / 2, clamped to [min, max] of the four stencil values of d0 the forward step interpolated
    (the same trace, recomputed), so no new extremum appears. Position space."""
    periodic = b == PERIODIC
    half = d0.dtype.type(0.5)
    for i in range(count):
        if use_map:
            x, y, p = _map_point(i, u, v, dt0, n, centres, leaf_at, periodic)
            a, bb, c, e, _, _ = _map_stencil(x, y, p, n, count, boxes, leaf_at)
        else:
            a, bb, c, e, _, _, _, _ = _tree_trace(nodes, leaves, i, u, v, dt0, n, position_of, count, centres)
        low = min(min(d0[a], d0[bb]), min(d0[c], d0[e]))
        high = max(max(d0[a], d0[bb]), max(d0[c], d0[e]))
        value = d[i] + half * (d0[i] - back[i])
        if value < low:
            value = low
        if value > high:
            value = high
        d[i] = value
    set_border(b, d, n, count, border_leaf)


# -- adaptation: decide on the current tree, then change it once ------------------------------
# A frame's adaptation marks every leaf with delta = +1 (split), -1 (merge into its parent; all
# four siblings carry it) or 0, from the current tree and its faces, optionally balances the
# marks (2:1 grading), then applies them: one rebuild of the faces per frame that changed.
SPREAD, ACTIVITY = 0, 1
"""Adaptation criteria: the essay's density spreads, or activity (fluid present or moving)."""


@jit
def _rows_uniform(nodes, values, keep_rows, first, position_of):
    """Do the non-empty children from ``first`` agree in every keep row (source rates)?"""
    for r in keep_rows:
        seen = False
        reference = values[r, 0]
        for q in range(4):
            if area(nodes, first + q) > 0:
                value = values[r, position_of[first + q]]
                if not seen:
                    seen = True
                    reference = value
                elif value != reference:
                    return False
    return True


@jit
def _judged_by(nodes, k):
    """The first non-empty child of k's parent: the leaf that judges the sibling set (an empty
    child of a degenerate split is not a leaf of the partition), or -1 at the root."""
    parent = nodes[k, PARENT]
    if parent < 0:
        return -1
    first = nodes[parent, CHILD]
    for q in range(4):
        if area(nodes, first + q) > 0:
            return first + q
    return -1


@jit
def _active(values, k, density_level, velocity_level, keep_rows):
    """Is there fluid at slot k (|d| above density_level), motion (|u| or |v| above
    velocity_level), or a source (a nonzero rate)?"""
    if abs(values[0, k]) > density_level or abs(values[1, k]) > velocity_level or abs(values[2, k]) > velocity_level:
        return True
    for r in keep_rows:
        if values[r, k] != 0:
            return True
    return False


@jit
def mark_adaptation(nodes, values, leaves, count, offsets, ids, position_of, criterion, coarsen_threshold,
                    refine_threshold, density_tolerance, velocity_tolerance, keep_rows, max_level, hot, delta, stencil):
    """Fill delta[position] for every leaf from the current tree; returns the marks made.

    SPREAD (the essay's): split a leaf when the density spread over it and its face neighbours
    exceeds refine_threshold; merge four leaf siblings whose density spread is below
    coarsen_threshold. ACTIVITY: a leaf is hot when it or a face neighbour is active (density
    above density_tolerance x max |d|, a velocity component above velocity_tolerance x the
    largest, or a source); hot leaves split, and four leaf siblings none of which is hot merge.
    Either way no sibling set merges if one of them splits or their source rates differ, so a
    source keeps its resolution and its integral. No leaf splits below ``max_level``. values,
    hot and delta are in position space.
    """
    density_level = 0.0
    velocity_level = 0.0
    if criterion == ACTIVITY:
        for i in range(count):
            density_level = max(density_level, abs(values[0, i]))
            velocity_level = max(velocity_level, abs(values[1, i]), abs(values[2, i]))
        density_level *= density_tolerance
        velocity_level *= velocity_tolerance
    active = np.zeros(count if criterion == ACTIVITY else 0, np.bool_)  # each leaf judged once, not per face
    if criterion == ACTIVITY:
        for i in range(count):
            active[i] = _active(values, i, density_level, velocity_level, keep_rows)
    for i in range(count):
        if criterion == ACTIVITY:
            flag = active[i]
            for f in range(offsets[i], offsets[i + 1]):
                t = ids[f]
                if not flag and t < count:
                    flag = active[t]
        else:
            low = values[0, i]
            high = values[0, i]
            f0 = offsets[i]
            if stencil[i] != 0:  # four faces (build_faces' codes): unrolled
                e, s, nn, w = values[0, ids[f0]], values[0, ids[f0 + 1]], values[0, ids[f0 + 2]], values[0, ids[f0 + 3]]
                low = min(low, min(min(e, s), min(nn, w)))
                high = max(high, max(max(e, s), max(nn, w)))
            else:
                for f in range(f0, offsets[i + 1]):
                    value = values[0, ids[f]]  # ghost slots hold copies of the leaf along them
                    low = min(low, value)
                    high = max(high, value)
            flag = high - low > refine_threshold
        hot[i] = flag
        delta[i] = 1 if flag and may_split(nodes, leaves[i], max_level) else 0
    marks = 0
    n = nodes[ROOT, I1]
    halves_evenly = n & (n - 1) == 0  # a power of two: no split makes an empty child
    for i in range(count):
        k = leaves[i]
        if delta[i] == 1:
            marks += 1
        # a sibling set is judged once, by its first non-empty child (_judged_by), found from k's
        # place in its block (blocks start at 1 + 4b) without reading the parent
        if k == ROOT:
            continue
        q = (k - 1) % 4
        if halves_evenly:
            if q != 0:
                continue
        else:
            judge = True
            for r in range(q):
                if area(nodes, k - q + r) > 0:
                    judge = False
            if not judge:
                continue
        first = k - q  # the block of k (its parent's children)
        ok = True
        low = np.inf
        high = -np.inf
        for q in range(4):
            c = first + q
            if nodes[c, CHILD] != LEAF:
                ok = False
                break
            if area(nodes, c) > 0:
                pc = position_of[c]
                if delta[pc] == 1 or (criterion == ACTIVITY and hot[pc]):
                    ok = False
                    break
                low = min(low, values[0, pc])
                high = max(high, values[0, pc])
        if ok and criterion == SPREAD and not high - low < coarsen_threshold:
            ok = False
        if ok and _rows_uniform(nodes, values, keep_rows, first, position_of):
            for q in range(4):
                if area(nodes, first + q) > 0:
                    delta[position_of[first + q]] = -1
            marks += 1
    return marks


@jit
def balance_marks(nodes, leaves, count, offsets, ids, position_of, max_level, delta):
    """Raise marks until no two face neighbours end more than one level apart (2:1 grading):
    a neighbour that would end two levels coarser splits instead, or its merge is cancelled.
    Marks only rise, each leaf by one level at most, so this ends; if the tree was graded it
    stays graded (new levels are uniform over each old leaf, so old faces decide). A work list
    re-examines only leaves whose mark rose: O(faces) in all. Returns the marks raised."""
    pending = np.empty(count, np.int64)  # a leaf waits at most once at a time (queued)
    queued = np.ones(count, np.bool_)
    top = 0
    for i in range(count - 1, -1, -1):
        pending[top] = i
        top += 1
    raised = 0
    while top > 0:
        top -= 1
        i = pending[top]
        queued[i] = False
        level = nodes[leaves[i], LEVEL] + delta[i]
        for f in range(offsets[i], offsets[i + 1]):
            t = ids[f]
            if t >= count:
                continue
            while level - (nodes[leaves[t], LEVEL] + delta[t]) > 1:  # t would end 2 levels coarser
                if delta[t] == -1:  # cancel the merge of t's sibling set (t may still need a split)
                    first = nodes[nodes[leaves[t], PARENT], CHILD]
                    for q in range(4):
                        if area(nodes, first + q) > 0:
                            sibling = position_of[first + q]
                            delta[sibling] = 0
                            if not queued[sibling]:
                                queued[sibling] = True
                                pending[top] = sibling
                                top += 1
                elif delta[t] == 0 and may_split(nodes, leaves[t], max_level):
                    delta[t] = 1
                    if not queued[t]:
                        queued[t] = True
                        pending[top] = t
                        top += 1
                else:
                    break  # cannot rise further (a finest leaf, or at max_level)
                raised += 1
    return raised


@jit
def apply_adaptation(nodes, meta, free, values, leaves, count, delta, boxes, relisted):
    """Merge the marked sibling sets, then split the marked leaves (reusing the freed blocks).
    values are in node space. The new leaves go into ``relisted`` in row-major order, built from
    the old ones (``leaves``, their cells ``boxes``) changed only where marked, with no walk of
    the tree and no sort of the whole list. Returns (merges, splits, the new leaf count).

    Row-major order is by lower-left cell (row, then column), and a change keeps most of it: a
    merged parent has its judge's lower-left cell (the first non-empty child), and a split
    leaf's children in its own bottom row follow one another from its lower-left cell, so the
    old list with each judge replaced by its parent, the other merged siblings dropped, and
    each split leaf replaced by its bottom-row children is still in order. Only the split
    children in a higher row (two per split) are sorted, then merged in: O(leaves + s log s)
    for s splits, reading the old list and its boxes in order."""
    n = nodes[ROOT, I1]
    marked = 0
    for i in range(count):
        if delta[i] == 1:
            marked += 1
    kept = np.empty(count + marked, np.int64)  # the old order, two slots per split leaf (-1: empty)
    kept_key = np.empty(count + marked, np.int64)  # lower-left cell, row * n + column
    split_at = np.empty(marked, np.int64)  # the first of each split leaf's two slots in kept
    m = 0
    merges = 0
    splits = 0
    for i in range(count):
        k = leaves[i]
        if delta[i] == -1:
            if _judged_by(nodes, k) == k:
                parent = nodes[k, PARENT]
                merge(nodes, meta, free, parent, values)
                merges += 1
                kept[m], kept_key[m] = parent, boxes[i, 2] * n + boxes[i, 0]
                m += 1
        elif delta[i] == 0:
            kept[m], kept_key[m] = k, boxes[i, 2] * n + boxes[i, 0]
            m += 1
        else:
            kept[m], kept[m + 1] = -1, -1
            split_at[splits] = m
            splits += 1
            m += 2
    raised = np.empty(2 * marked, np.int64)  # split children above their parent's bottom row
    raised_key = np.empty(2 * marked, np.int64)
    r = 0
    done = 0
    for i in range(count):
        if delta[i] == 1:
            first = split(nodes, meta, free, leaves[i], values)
            slot = split_at[done]
            done += 1
            for q in range(4):
                c = first + q
                if area(nodes, c) > 0:
                    key = nodes[c, J0] * n + nodes[c, I0]
                    if nodes[c, J0] == boxes[i, 2]:
                        kept[slot], kept_key[slot] = c, key
                        slot += 1
                    else:
                        raised[r], raised_key[r] = c, key
                        r += 1
    order = np.argsort(raised_key[:r])
    listed = 0
    b = 0
    for a in range(m):
        if kept[a] < 0:
            continue
        while b < r and raised_key[order[b]] < kept_key[a]:
            relisted[listed] = raised[order[b]]
            listed += 1
            b += 1
        relisted[listed] = kept[a]
        listed += 1
    while b < r:
        relisted[listed] = raised[order[b]]
        listed += 1
        b += 1
    return merges, splits, listed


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
def _refine(nodes, meta, free, values, max_level, table, everywhere):
    """Split, depth-first from the root, every leaf that may split and (unless ``everywhere``)
    holds a marked cell of ``table``, until none does."""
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
            split(nodes, meta, free, k, values)
        for q in range(4):
            stack[top] = nodes[k, CHILD] + q
            top += 1


@jit
def refine_where(nodes, meta, free, values, max_level, table):
    """Split every leaf that holds a marked cell (``table``: their summed-area table) and may
    split, until none does: the tree a scene's initial activity asks for, built top-down, so the
    table needs only count_refinement's blocks, not the fully refined tree's."""
    _refine(nodes, meta, free, values, max_level, table, False)


@jit
def refine_all(nodes, meta, free, values, max_level):
    """Split every leaf until each covers one finest cell (the essay's starting tree), or lies
    at ``max_level``."""
    _refine(nodes, meta, free, values, max_level, np.zeros((1, 1), np.int32), True)


@jit
def load_cells(nodes, leaves, count, cells, row):
    """row[position] = mean of the finest-grid field ``cells[j, i]`` over each leaf's cells."""
    for position in range(count):
        k = leaves[position]
        total = 0.0
        for j in range(nodes[k, J0], nodes[k, J1]):
            for i in range(nodes[k, I0], nodes[k, I1]):
                total += cells[j, i]
        row[position] = total / area(nodes, k)
