"""Leaf operations in position space: moving fields between node and position space, Stam's
set_bnd on the ghost slots, and the sweeps of the solver (the linear solves' Gauss-Seidel, the
divergence, the pressure gradient) over each leaf's faces (layout.Faces).

Field arrays have one slot per leaf position, then 4n border slots and 4 corners (layout.py):
Stam's ghost cells, so a face's ``ids`` index them directly.
"""
import numpy as np

from .._jit import jit, jit_inline
from ..boundaries import LID_X, NO_SLIP_Y, PERIODIC, SCALAR, X_COMPONENT, Y_COMPONENT
from .layout import (
    CORNER_NE, CORNER_NW, CORNER_SE, CORNER_SW, EAST, FOUR_FACES, F_DIRECTION, F_IDS, F_LENGTH, F_OFFSETS,
    F_STENCIL, F_WEIGHT, I0, I1, J0, J1, L_AREAS, L_BORDER_LEAF, NORTH, SOUTH, UNIT_COARSE, UNIT_FINEST, WEST,
)
from .tree import area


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
def load_cells(nodes, leaves, count, cells, row):
    """row[position] = mean of the finest-grid field ``cells[j, i]`` over each leaf's cells."""
    for position in range(count):
        k = leaves[position]
        total = 0.0
        for j in range(nodes[k, J0], nodes[k, J1]):
            for i in range(nodes[k, I0], nodes[k, I1]):
                total += cells[j, i]
        row[position] = total / area(nodes, k)


@jit_inline
def wall_rule(code, side, one, minus_zero, two):
    """Stam's set_bnd across a wall on ``side`` (boundaries.py's codes) as (s, c), the ghost
    s * value + c of the fluid value beside it: a scalar copies; the normal velocity component
    reflects; a lid-driven box's components both reflect, the x one about the lid's unit speed at
    the north wall. s = +-1, and c = -0.0 (x + -0.0 is x, signed zeros included) or the lid's 2:
    the same bits as a copy, a negation or 2 - value. ``one``, ``minus_zero``, ``two`` in the
    field's dtype. The walls of the cell-leaf tree (set_border) and of block leaves."""
    normal_x = side == EAST or side == WEST
    if code == LID_X or code == NO_SLIP_Y:
        return -one, two if code == LID_X and side == NORTH else minus_zero
    if (code == X_COMPONENT and normal_x) or (code == Y_COMPONENT and not normal_x):
        return -one, minus_zero
    return one, minus_zero


@jit
def set_border(b, x, n, base, border_leaf):
    """Stam's set_bnd on the border slots (boundaries.py's codes): copy the adjacent leaf (SCALAR) or
    reflect the normal component (X_COMPONENT at E/W, Y_COMPONENT at N/S); a lid-driven box
    (LID_X, NO_SLIP_Y) reflects both at every wall, plus unit speed for x at the north wall.
    Corners averaged. A periodic box (PERIODIC): each border slot holds the leaf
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
    # each slot s * its leaf + c (s = +-1; c = -0.0, which x + -0.0 leaves as it is, or the lid's
    # 2), a side's rule looked up rather than branched on in the loop, and unsigned indices:
    # LLVM had copied the loop per code and kept a wrap on every index (design notes 113)
    ftype = x.dtype.type
    one, minus_zero, two = ftype(1.0), ftype(-0.0), ftype(2.0)
    rule = np.empty((2, 4), ftype)
    for direction in range(4):
        rule[0, direction], rule[1, direction] = wall_rule(b, direction, one, minus_zero, two)
    side = np.uint64(n)
    first = np.uint64(base)
    # 4 (border_leaf holds 4 n or more: a coarse level's is sized for the finest side), a bound
    # LLVM cannot see: one loop body, not four
    for direction in range(min(4, border_leaf.shape[0] // n)):
        s, c = rule[0, direction], rule[1, direction]
        edge = np.uint64(direction) * side
        for cell in range(n):
            k = edge + np.uint64(cell)
            x[first + k] = s * x[border_leaf[k]] + c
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
def gauss_seidel_leaves(b, x, rhs, a, c, a1, c1, iterations, count, n, faces, geometry):
    """x_i = (rhs_i + a_i sum_f w_f x_f) c_i over the leaves in row-major order, ``iterations``
    sweeps each followed by set_border: Stam's lin_solve on leaves (identical when uniform).
    Position space: leaf i is x[i], its ghosts follow at count.

    A leaf with a uniform stencil (``stencil``, from build_faces) sums it as the grid does, its west
    value from a register; a finest one also takes the grid's scalar coefficients (a1, c1: a_i
    and c_i of every such leaf). The same arithmetic, without the weight loads, the reload of
    the value just stored, or the per-leaf coefficient streams (whose addresses, relative to
    x's, made the sweep up to 1.5x slower through 4K aliasing) on the sweep's path."""
    offsets, ids, weight, stencil, border_leaf = faces[F_OFFSETS], faces[F_IDS], faces[F_WEIGHT], faces[F_STENCIL], geometry[L_BORDER_LEAF]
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
def _face_sums(along_x, along_y, position, faces):
    """(sum_E l f, sum_W l f, sum_N l g, sum_S l g) over a leaf's faces: f = along_x on east/west
    faces, g = along_y on north/south faces, in the faces' stored order."""
    offsets, ids, length, direction_of = faces[F_OFFSETS], faces[F_IDS], faces[F_LENGTH], faces[F_DIRECTION]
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
def divergence_leaves(u, v, rhs, p, half_h, count, n, faces, geometry):
    """rhs_i = -h/2 (sum_E l u - sum_W l u + sum_N l v - sum_S l v), p = 0: the cell's own value
    cancels from the Green-Gauss sum since a rectangle's opposite faces have equal length. A
    leaf of one face per side (``stencil`` nonzero) reads its four faces directly."""
    offsets, ids, length, stencil, border_leaf = faces[F_OFFSETS], faces[F_IDS], faces[F_LENGTH], faces[F_STENCIL], geometry[L_BORDER_LEAF]
    for i in range(count):
        kind = stencil[i]
        f0 = offsets[i]
        if kind == UNIT_FINEST:  # unit lengths, one face per side in the order E, S, N, W
            east, south, north, west = u[ids[f0]], v[ids[f0 + 1]], v[ids[f0 + 2]], u[ids[f0 + 3]]
        elif kind != 0:  # one face per side: _face_sums unrolled
            east, south = length[f0] * u[ids[f0]], length[f0 + 1] * v[ids[f0 + 1]]
            north, west = length[f0 + 2] * v[ids[f0 + 2]], length[f0 + 3] * u[ids[f0 + 3]]
        else:
            east, west, north, south = _face_sums(u, v, i, faces)
        rhs[i] = -half_h * (east - west + north - south)
        p[i] = 0.0
    set_border(np.int64(SCALAR), rhs, n, count, border_leaf)
    set_border(np.int64(SCALAR), p, n, count, border_leaf)


@jit
def subtract_gradient_leaves(u, v, p, half_n, bx, by, count, n, faces, geometry):
    """(u, v) -= Green-Gauss grad p = half_n / A_i (sum_E l p - sum_W l p, sum_N l p - sum_S l p)."""
    offsets, ids, length, stencil = faces[F_OFFSETS], faces[F_IDS], faces[F_LENGTH], faces[F_STENCIL]
    areas, border_leaf = geometry[L_AREAS], geometry[L_BORDER_LEAF]
    for i in range(count):
        kind = stencil[i]
        f0 = offsets[i]
        if kind == UNIT_FINEST:
            east, south, north, west = p[ids[f0]], p[ids[f0 + 1]], p[ids[f0 + 2]], p[ids[f0 + 3]]
        elif kind != 0:
            east, south = length[f0] * p[ids[f0]], length[f0 + 1] * p[ids[f0 + 1]]
            north, west = length[f0 + 2] * p[ids[f0 + 2]], length[f0 + 3] * p[ids[f0 + 3]]
        else:
            east, west, north, south = _face_sums(p, p, i, faces)
        scale = half_n / areas[i]
        u[i] -= scale * (east - west)
        v[i] -= scale * (north - south)
    set_border(bx, u, n, count, border_leaf)
    set_border(by, v, n, count, border_leaf)

