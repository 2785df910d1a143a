"""Multigrid on the tree's own levels (Popinet 2003, section 3; Popinet 2015): the hierarchy, its
transfers and the residual, for the leaves' linear solves.

A leaf's solve is k A_i x_i + s sum_f w_f (x_i - x_f) = B_i in integrated form (A_i its area in
finest cells, w_f = face length / centre distance, so each face's flux is the same seen from
either side: conservative across coarse/fine faces). The solver stores it divided by a mass
m_i: rhs_i = B_i / m_i, a_i = s / m_i, c_i = 1 / (k + a_i sum w), with m_i = A_i for diffusion
(k = 1, s = dt nu n^2) and m_i = 1 for the pressure (k = 0, s = 1); gauss_seidel_leaves sweeps
it as x_i = (rhs_i + a_i sum w x_f) c_i.

Level d of the hierarchy is the tree cut at depth d: every node of level d and every leaf above
it, row-major, with its faces (coarsen_level builds them from level d + 1's, merging the faces
that lead to the same coarse entry and summing their lengths). So:
- the tree's own levels are the hierarchy, and a level's relaxation also covers the leaves
  coarser than it (they are entries of every level below theirs);
- restriction sums the four children's integrated residuals (the mean, per unit area, of the
  children's, as in kernels/multigrid.py); a leaf present on both levels keeps its own;
- prolongation adds the parent's error interpolated bilinearly (9/16, 3/16, 3/16, 1/16 of the
  parent, its neighbours across the child's two sides and the diagonal one, ghosts at the
  walls), a leaf present on both levels its own error;
- every level's operator is the same face-flux operator on that level's leaves.
On a fully refined tree level d is the uniform grid of side 2^d and each of these is
kernels/multigrid.py's, walls included: a coarse entry's wall ghost mirrors the entry across the
wall, as the uniform coarse grid's ghost cell does (the finest leaves' ghosts lie half a finest
cell beyond the wall, as build_faces weighs them).
"""
import numpy as np

from .._jit import jit, jit_inline
from .layout import (
    CHILD, CORNER_NE, CORNER_NW, CORNER_SE, CORNER_SW, EAST, FOUR_FACES, F_DIRECTION, F_IDS, F_LENGTH, F_OFFSETS,
    F_STENCIL, F_WEIGHT, I0, I1, J0, J1, LEAF, LEVEL, L_AREAS, L_BORDER_LEAF, L_BOXES, L_CENTRES, L_LEAVES,
    L_POSITION_OF, L_WEIGHT_SUMS, NORTH, PARENT, ROOT, SOUTH, UNIT_COARSE, WEST,
)
from .faces import place_leaves
from .leaves import set_border
from .tree import collect_cut


@jit
def deepest_level(nodes, leaves, count):
    """The largest level of the listed leaves (the finest level of the hierarchy)."""
    deepest = 0
    for position in range(count):
        level = nodes[leaves[position], LEVEL]
        if level > deepest:
            deepest = level
    return deepest


@jit
def coarsen_level(nodes, depth, fine_count, fine, fine_faces, fine_side, fine_first, periodic, coarse, coarse_faces,
                  run_first, parent, prolong, carried):
    """Level ``depth`` (the tree cut there) from level depth + 1 (``fine``, ``fine_faces``: a
    layout.Leaves and Faces whose leaves, position_of (valid for its entries' nodes), boxes,
    border_leaf and faces are read; ``fine_side`` ghost slots a wall, the first finest cell of
    each in ``fine_first``). Writes ``coarse``'s leaves, position_of, boxes, centres, areas,
    weight_sums and border_leaf, ``coarse_faces`` and ``run_first`` (each ghost slot's first wall
    cell); per fine entry e its coarse entry ``parent[e]``, whether it is that same leaf
    (``carried[e]``), and the four coarse slots its bilinear prolongation reads (``prolong[e]``:
    parent, across x, across y, diagonal; ghosts at walls). Returns (coarse count, faces written, ghost slots a wall).

    A coarse level's ghost slot along a wall is a run of finest cells beside one entry, not a
    cell: every ghost cell of the run holds the same value (the entry's, reflected or not), so
    the entry's wall faces merge into one and set_border fills one slot a run (the walls of the
    finest level hold n slots each, for a level of big entries a few). Walls are padded to the
    longest (the last run repeated), so that set_border's slot = base + direction * side + run
    holds. A periodic box keeps a slot per cell: its ghosts copy the opposite wall's entries,
    which need not line up with this wall's runs."""
    n = nodes[ROOT, I1]
    leaves, position_of, boxes, centres = coarse[L_LEAVES], coarse[L_POSITION_OF], coarse[L_BOXES], coarse[L_CENTRES]
    areas, weight_sums, border_leaf = coarse[L_AREAS], coarse[L_WEIGHT_SUMS], coarse[L_BORDER_LEAF]
    offsets, ids, weight, length, direction_of, stencil = (coarse_faces[F_OFFSETS], coarse_faces[F_IDS],
                                                           coarse_faces[F_WEIGHT], coarse_faces[F_LENGTH],
                                                           coarse_faces[F_DIRECTION], coarse_faces[F_STENCIL])
    fine_leaves, fine_position, fine_boxes = fine[L_LEAVES], fine[L_POSITION_OF], fine[L_BOXES]
    f_offsets, f_ids, f_length, f_direction = (fine_faces[F_OFFSETS], fine_faces[F_IDS], fine_faces[F_LENGTH],
                                               fine_faces[F_DIRECTION])
    count = collect_cut(nodes, depth, leaves)
    place_leaves(nodes, leaves, count, position_of, boxes, centres)
    for position in range(count):
        areas[position] = (boxes[position, I1] - boxes[position, I0]) * (boxes[position, J1] - boxes[position, J0])
    for e in range(fine_count):
        k = fine_leaves[e]
        if nodes[k, LEVEL] > depth:
            parent[e] = position_of[nodes[k, PARENT]]
            carried[e] = False
        else:
            parent[e] = position_of[k]
            carried[e] = True
    # the walls' runs: consecutive fine slots beside one coarse entry merge (not in a periodic box)
    fine_border = fine[L_BORDER_LEAF]
    run_of = np.empty(4 * fine_side, np.int64)  # fine slot -> coarse run
    entry_of = np.empty((4, n), np.int64)
    start_of = np.empty((4, n), np.int64)
    runs = np.zeros(4, np.int64)
    for direction in range(4):
        held = 0
        for r in range(fine_side):
            entry = np.int64(parent[fine_border[direction * fine_side + r]])
            cell = np.int64(fine_first[direction * fine_side + r])
            if periodic or held == 0 or entry != entry_of[direction, held - 1]:
                if held == 0 or cell != start_of[direction, held - 1]:  # a padded slot repeats the last run
                    entry_of[direction, held] = entry
                    start_of[direction, held] = cell
                    held += 1
            run_of[direction * fine_side + r] = held - 1
        runs[direction] = held
    side = runs.max()
    cell_run = np.empty((4, n), np.int64)  # finest wall cell -> coarse run
    for direction in range(4):
        held = runs[direction]
        for q in range(side):
            last = min(q, held - 1)
            border_leaf[direction * side + q] = entry_of[direction, last]
            run_first[direction * side + q] = start_of[direction, last]
        for q in range(held):
            end = start_of[direction, q + 1] if q + 1 < held else n
            for cell in range(start_of[direction, q], end):
                cell_run[direction, cell] = q
    members = np.empty(4, np.int64)
    cursor = np.empty(4, np.int64)
    m = 0
    for position in range(count):
        offsets[position] = m
        k = leaves[position]
        first = nodes[k, CHILD]
        held = 0
        if first == LEAF:
            members[0] = fine_position[k]
            held = 1
        else:
            for q in range(4):
                child = first + q
                if nodes[child, I1] > nodes[child, I0] and nodes[child, J1] > nodes[child, J0]:
                    members[held] = fine_position[child]
                    held += 1
        for h in range(held):
            cursor[h] = f_offsets[members[h]]
        for direction in range(4):  # E, S, N, W, as build_faces (each entry's faces are in that order)
            side_start = m  # this direction's faces, where a merge finds its own
            for h in range(held):
                end = np.int64(f_offsets[members[h] + 1])
                start = cursor[h]
                f = start
                while f < end and f_direction[f] == direction:
                    f += 1
                cursor[h] = f
                for f in range(start, cursor[h]):
                    t = np.int64(f_ids[f])
                    if t >= fine_count:  # a border slot: this level's run holding it
                        target = count + direction * side + run_of[t - fine_count]
                    else:
                        target = parent[t]
                    if target == position:  # a face between two children
                        continue
                    found = -1
                    for g in range(side_start, m):
                        if ids[g] == target:
                            found = g
                            break
                    if found >= 0:
                        length[found] += f_length[f]
                    else:
                        ids[m] = target
                        length[m] = f_length[f]
                        direction_of[m] = direction
                        m += 1
        i0, i1, j0, j1 = nodes[k, I0], nodes[k, I1], nodes[k, J0], nodes[k, J1]
        cx = 0.5 * (i0 + i1)
        cy = 0.5 * (j0 + j1)
        total = 0.0
        ones = True
        for g in range(offsets[position], m):
            t = np.int64(ids[g])
            d = direction_of[g]
            if t >= count:  # the ghost mirrors the entry across the wall, as a uniform coarse grid's
                if d == EAST:
                    distance = 2.0 * (n - cx)
                elif d == WEST:
                    distance = 2.0 * cx
                elif d == NORTH:
                    distance = 2.0 * (n - cy)
                else:
                    distance = 2.0 * cy
            elif d == EAST or d == WEST:
                distance = abs(0.5 * (boxes[t, I0] + boxes[t, I1]) - cx)
            else:
                distance = abs(0.5 * (boxes[t, J0] + boxes[t, J1]) - cy)
            w = np.float64(length[g]) / distance
            weight[g] = w
            total += w
            ones = ones and w == 1.0
        weight_sums[position] = total
        four = m - offsets[position] == 4
        stencil[position] = UNIT_COARSE if (four and ones and ids[m - 1] == position - 1) else FOUR_FACES if four else 0
    offsets[count] = m
    for e in range(fine_count):
        P = parent[e]
        if carried[e]:
            prolong[e, 0] = P
            prolong[e, 1] = P
            prolong[e, 2] = P
            prolong[e, 3] = P
            continue
        cx = 0.5 * (fine_boxes[e, I0] + fine_boxes[e, I1])
        cy = 0.5 * (fine_boxes[e, J0] + fine_boxes[e, J1])
        px0 = 0.5 * (boxes[P, I0] + boxes[P, I1])
        py0 = 0.5 * (boxes[P, J0] + boxes[P, J1])
        sx = 0 if cx == px0 else (1 if cx > px0 else -1)
        sy = 0 if cy == py0 else (1 if cy > py0 else -1)
        px = px0 + sx * (boxes[P, I1] - boxes[P, I0])  # the neighbours' centres on a uniform level
        py = py0 + sy * (boxes[P, J1] - boxes[P, J0])
        dx = EAST if sx > 0 else WEST
        dy = NORTH if sy > 0 else SOUTH
        across_x = _across(P, dx, cy, count, n, side, run_first, offsets, ids, direction_of, boxes) if sx != 0 else P
        across_y = _across(P, dy, cx, count, n, side, run_first, offsets, ids, direction_of, boxes) if sy != 0 else P
        if sx == 0:
            diagonal = across_y
        elif sy == 0:
            diagonal = across_x
        elif across_x >= count:  # beyond the x wall: its ghost at the diagonal's row, or a corner
            if 0.0 <= py < n:
                diagonal = count + dx * side + cell_run[dx, np.int64(np.floor(py))]
            else:
                diagonal = count + 4 * side + (CORNER_SW if sx < 0 and sy < 0 else CORNER_SE if sy < 0
                                               else CORNER_NW if sx < 0 else CORNER_NE)
        elif boxes[across_x, I0] <= px < boxes[across_x, I1] and boxes[across_x, J0] <= py < boxes[across_x, J1]:
            diagonal = across_x  # a coarser leaf across x covers the diagonal point too
        else:
            diagonal = _across(across_x, dy, px, count, n, side, run_first, offsets, ids, direction_of, boxes)
        prolong[e, 0] = P
        prolong[e, 1] = across_x
        prolong[e, 2] = across_y
        prolong[e, 3] = diagonal
    return count, m, side


@jit
def _across(position, direction, along, count, n, side, first, offsets, ids, direction_of, boxes):
    """The slot across ``position``'s side ``direction`` at coordinate ``along`` on that side
    (a row for east/west, a column for north/south; finest-cell units): an entry or a ghost (a
    run of ``side`` a wall, from its ``first`` cell to the next run's)."""
    for g in range(offsets[position], offsets[position + 1]):
        if direction_of[g] != direction:
            continue
        t = np.int64(ids[g])
        if t >= count:
            q = t - count - direction * side
            lo = np.float64(first[direction * side + q])
            hi = np.float64(first[direction * side + q + 1]) if q + 1 < side else np.float64(n)
            if hi <= lo:  # the last run, padded
                hi = np.float64(n)
        elif direction == EAST or direction == WEST:
            lo, hi = np.float64(boxes[t, J0]), np.float64(boxes[t, J1])
        else:
            lo, hi = np.float64(boxes[t, I0]), np.float64(boxes[t, I1])
        if lo <= along <= hi:
            return t
    return position


@jit
def restrict_leaves(k, x, rhs, a, count, faces, areas, parent, coarse_count, coarse_areas, coarse_rhs, coarse_x, n):
    """coarse_rhs = the restricted residual of k A x + s sum w (x - x_f) = B (stored per mass, as
    the module says): each fine entry's integrated residual m_e (rhs_e - (k + a_e W_e) x_e + a_e
    sum w x_f) summed into its coarse entry, then divided by the coarse entry's mass (areas with
    k = 1, 1 with k = 0); coarse_x = 0, ghosts too (the error's first guess). Returns the largest
    |residual| of the fine level, as stored."""
    offsets, ids, weight = faces[F_OFFSETS], faces[F_IDS], faces[F_WEIGHT]
    for P in range(coarse_count + 4 * n + 4):
        coarse_rhs[P] = 0.0
        coarse_x[P] = 0.0
    worst = 0.0
    for e in range(count):
        r = _residual(k, x, rhs, a, e, offsets, ids, weight)
        if abs(r) > worst:
            worst = abs(r)
        mass = np.float64(areas[e]) if k != 0.0 else 1.0
        coarse_rhs[parent[e]] += mass * r
    if k != 0.0:
        for P in range(coarse_count):
            coarse_rhs[P] /= coarse_areas[P]
    return worst


@jit
def residual_leaves(k, x, rhs, a, count, faces):
    """The largest |rhs_i - (k + a_i W_i) x_i + a_i sum w x_f| over the leaves (ghosts as set)."""
    offsets, ids, weight = faces[F_OFFSETS], faces[F_IDS], faces[F_WEIGHT]
    worst = 0.0
    for e in range(count):
        r = abs(_residual(k, x, rhs, a, e, offsets, ids, weight))
        if r > worst:
            worst = r
    return worst


@jit_inline
def _residual(k, x, rhs, a, e, offsets, ids, weight):
    """Leaf e's residual rhs_e - (k + a_e W_e) x_e + a_e sum w x_f, in float64 (W_e its faces'
    weights summed here, as the faces hold them)."""
    acc = 0.0
    total = 0.0
    for f in range(offsets[e], offsets[e + 1]):
        acc += np.float64(weight[f]) * np.float64(x[ids[f]])
        total += np.float64(weight[f])
    ae = np.float64(a[e])
    return np.float64(rhs[e]) - (k + ae * total) * np.float64(x[e]) + ae * acc


@jit
def prolong_leaves(b, coarse_x, x, count, prolong, carried, n, border_leaf):
    """x += the coarse error at each fine entry: its own where the leaf is on both levels, else
    9/16, 3/16, 3/16, 1/16 of the parent, across x, across y and the diagonal (prolong's
    slots), as kernels/multigrid.prolong_add weighs them; then the fine level's walls."""
    w0, w1, w2, w3 = (x.dtype.type(9.0 / 16.0), x.dtype.type(3.0 / 16.0), x.dtype.type(3.0 / 16.0),
                      x.dtype.type(1.0 / 16.0))
    for e in range(count):
        if carried[e]:
            x[e] += coarse_x[prolong[e, 0]]
        else:
            x[e] += (w0 * coarse_x[prolong[e, 0]] + w1 * coarse_x[prolong[e, 1]] + w2 * coarse_x[prolong[e, 2]]
                     + w3 * coarse_x[prolong[e, 3]])
    set_border(b, x, n, count, border_leaf)
