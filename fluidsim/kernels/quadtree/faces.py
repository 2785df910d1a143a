"""Faces: every leaf's neighbours across each side as CSR rows, its stencil's code, and the
geometry the sweeps read (boxes, centres, areas, weight sums), in position space."""
import numpy as np

from .._jit import jit, jit_variants
from .layout import (
    EAST, FOUR_FACES, F_DIRECTION, F_IDS, F_LENGTH, F_OFFSETS, F_STENCIL, F_WEIGHT, I0, I1, J0, J1, L_AREAS,
    L_BORDER_LEAF, L_BOXES, L_CENTRES, L_LEAF_AT, L_LEAVES, L_POSITION_OF, L_WEIGHT_SUMS, NORTH, ROOT, SOUTH,
    STACK_SIZE, UNIT_COARSE, UNIT_FINEST, WEST, X, Y,
)
from .neighbours import _map_border, _map_run, face_neighbours, paint_leaves

USE_MAP = False
"""The switch of build_faces' variants (``build_faces[use_map]``, _jit.Variants): True reads
neighbours off the cell map, False finds them by Samet's search; each compiles only its own."""


@jit
def place_leaves(nodes, leaves, count, position_of, boxes, centres):
    """For each listed leaf (``leaves[position]``, a node): position_of[node] = position, its
    cells [I0, I1) x [J0, J1) in boxes[position], its centre in Stam units in centres."""
    for position in range(count):
        k = leaves[position]
        position_of[k] = position
        boxes[position, I0] = nodes[k, I0]
        boxes[position, I1] = nodes[k, I1]
        boxes[position, J0] = nodes[k, J0]
        boxes[position, J1] = nodes[k, J1]
        centres[X, position] = 0.5 * (boxes[position, I0] + boxes[position, I1]) + 0.5  # Stam units
        centres[Y, position] = 0.5 * (boxes[position, J0] + boxes[position, J1]) + 0.5


@jit_variants("USE_MAP", map=True, tree=False)
def build_faces(nodes, count, capacity, geometry, faces):
    """CSR faces of every leaf, in the order E, S, N, W (the uniform stencil's summation order),
    in position space: the solver's arrays hold leaf ``position`` (row-major) at index position
    and the ghost slots after the leaves, at count + direction * n + cell (then 4 corners).
    Neighbours come from Samet's search, or with the map (``build_faces[True]``) from the cell map ``leaf_at``
    (painted here first): the same faces in the same order.

    For face f between leaf i and neighbour j: weight = face length / centre distance (cell
    units), length = face length. border_leaf[direction * n + cell] = the position of the leaf
    along each border slot; position_of[node] = position of each leaf; boxes[position] = its
    cells [I0, I1) x [J0, J1), in position order, so that neighbours' geometry is read from
    nearby memory. Per leaf also its area (finest cells), the sum of its face weights, its
    stencil's code (``stencil``: UNIT_FINEST, UNIT_COARSE, FOUR_FACES or 0), which the sweeps'
    fast paths read, and its centre in Stam units (``centres[X]``, ``centres[Y]``, in the fields' dtype,
    where back-traces start). ``geometry`` is a layout.Leaves (its ``leaves`` read, the rest
    written), ``faces`` a layout.Faces (written). Returns the faces written.
    """
    leaves, position_of, boxes, centres = geometry[L_LEAVES], geometry[L_POSITION_OF], geometry[L_BOXES], geometry[L_CENTRES]
    areas, weight_sums, leaf_at, border_leaf = geometry[L_AREAS], geometry[L_WEIGHT_SUMS], geometry[L_LEAF_AT], geometry[L_BORDER_LEAF]
    offsets, ids, weight, length, direction_of, stencil = (faces[F_OFFSETS], faces[F_IDS], faces[F_WEIGHT], faces[F_LENGTH],
                                                           faces[F_DIRECTION], faces[F_STENCIL])
    n = nodes[ROOT, I1]
    place_leaves(nodes, leaves, count, position_of, boxes, centres)
    if USE_MAP:
        paint_leaves(boxes, count, leaf_at)
    out = np.empty(4 * n + 4, np.int64)
    stack = np.empty(STACK_SIZE, np.int64)
    m = 0
    for position in range(count):
        offsets[position] = m
        i0, i1, j0, j1 = boxes[position, I0], boxes[position, I1], boxes[position, J0], boxes[position, J1]
        cx = 0.5 * (i0 + i1)
        cy = 0.5 * (j0 + j1)
        if USE_MAP and i1 - i0 == 1 and j1 - j0 == 1 and 0 < i0 and i1 < n and 0 < j0 and j1 < n:
            # a finest cell inside the walls: one neighbour per side (none is finer), read off the
            # map; the general formulas below with face length 1 (weight 1 among finest cells)
            east, south, north, west = leaf_at[j0, i1], leaf_at[j0 - 1, i0], leaf_at[j1, i0], leaf_at[j0, i0 - 1]
            ids[m], ids[m + 1], ids[m + 2], ids[m + 3] = east, south, north, west
            total = 0.0
            for direction in range(4):
                pt = ids[m + direction]
                if direction == EAST or direction == WEST:
                    distance = abs(0.5 * (boxes[pt, I0] + boxes[pt, I1]) - cx)
                else:
                    distance = abs(0.5 * (boxes[pt, J0] + boxes[pt, J1]) - cy)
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
            if USE_MAP:  # the leaves across each face, read off the map (a helper called per direction ran 10x slower)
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
                    pt = t if USE_MAP else position_of[t]
                    if direction == EAST or direction == WEST:
                        face = min(j1, boxes[pt, J1]) - max(j0, boxes[pt, J0])
                        distance = abs(0.5 * (boxes[pt, I0] + boxes[pt, I1]) - cx)
                    else:
                        face = min(i1, boxes[pt, I1]) - max(i0, boxes[pt, I0])
                        distance = abs(0.5 * (boxes[pt, J0] + boxes[pt, J1]) - cy)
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

