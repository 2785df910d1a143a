"""The back-trace: Stam's semi-Lagrangian advection on leaves, and MacCormack's correction.

From each leaf's centre a point is traced back along the velocity; the leaf holding it is found
by the O(log n) point search of the tree (climb from the leaf the trace started in, descend by
midpoints) or read off the cell map, and the value there is interpolated bilinearly on the
lattice of that leaf's own spacing (a ghost slot beyond a wall). On a uniform tree this is
Stam's bilinear interpolation, operation for operation.
"""
import numpy as np

from .._jit import jit, jit_variants
from ..advection import clamp_trace, wrap_trace
from ..boundaries import PERIODIC
from .layout import (
    CHILD, CORNER_NE, CORNER_NW, CORNER_SE, CORNER_SW, EAST, I0, I1, INDEX, J0, J1, LEAF, L_AREAS, L_BORDER_LEAF,
    L_BOXES, L_CENTRES, L_LEAF_AT, L_LEAVES, L_POSITION_OF, NORTH, PARENT, ROOT, SOUTH, WEST, X, Y,
)
from .leaves import set_border
from .tree import climb_to, descend

USE_MAP = False
"""The switch of the lookup's variants (``kernel[use_map]``, _jit.Variants): True reads leaves off
the cell map, False finds them by Samet's point search; each variant compiles only its own."""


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
    return position_of[descend(nodes, top, si - 1, sj - 1)]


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
    x, y = centres[X, position] - dt0 * u[position], centres[Y, position] - dt0 * v[position]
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
    leaf = climb_to(nodes, leaves[position], min(int(x - ftype(0.5)), n - 1), min(int(y - ftype(0.5)), n - 1))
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
    si0, si1, s1 = _lattice(x, boxes[p, I0], boxes[p, I1], n, ftype)
    sj0, sj1, t1 = _lattice(y, boxes[p, J0], boxes[p, J1], n, ftype)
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


@jit_variants("USE_MAP", map=True, tree=False)
def advect_leaves(b, d, d0, u, v, dt0, nodes, count, n, geometry):
    """Stam's semi-Lagrangian advect from each leaf centre: back-trace, clamp to [0.5, n + 0.5] (b
    = PERIODIC: wrap, with the map only),
    bilinear interpolation of d0 on the lattice of the leaf holding the traced point (_tree_trace;
    with the map, ``advect_leaves[True]``, every leaf read off the cell map). A convex combination: no new extremum,
    for any dt. Position space; ``geometry`` is a layout.Leaves."""
    leaves, position_of, border_leaf = geometry[L_LEAVES], geometry[L_POSITION_OF], geometry[L_BORDER_LEAF]
    boxes, leaf_at, centres, areas = geometry[L_BOXES], geometry[L_LEAF_AT], geometry[L_CENTRES], geometry[L_AREAS]
    one = d0.dtype.type(1.0)
    periodic = b == PERIODIC
    if USE_MAP:  # one loop per lookup: a loop that branches between them per leaf ran 2x slower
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


@jit_variants("USE_MAP", map=True, tree=False)
def advect_velocity_leaves(u, v, u0, v0, dt0, bx, by, nodes, count, n, geometry):
    """advect_leaves of u0 into u and v0 into v, both traced through (u0, v0): one point search
    serves both components (the uniform solver's two advect calls, fused; same arithmetic)."""
    leaves, position_of, border_leaf = geometry[L_LEAVES], geometry[L_POSITION_OF], geometry[L_BORDER_LEAF]
    boxes, leaf_at, centres, areas = geometry[L_BOXES], geometry[L_LEAF_AT], geometry[L_CENTRES], geometry[L_AREAS]
    one = u0.dtype.type(1.0)
    periodic = bx == PERIODIC
    if USE_MAP:  # as advect_leaves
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


@jit_variants("USE_MAP", map=True, tree=False)
def maccormack_leaves(b, d, d0, back, u, v, dt0, nodes, count, n, geometry):
    """The MacCormack correction on leaves (Selle et al. 2008; grid's advect_maccormack): d holds
    the forward step A(d0), back the backward step A(d) along (-u, -v); d becomes d + (d0 - back)
    / 2, clamped to [min, max] of the four stencil values of d0 the forward step interpolated
    (the same trace, recomputed), so no new extremum appears. Position space."""
    leaves, position_of, border_leaf = geometry[L_LEAVES], geometry[L_POSITION_OF], geometry[L_BORDER_LEAF]
    boxes, leaf_at, centres = geometry[L_BOXES], geometry[L_LEAF_AT], geometry[L_CENTRES]
    periodic = b == PERIODIC
    half = d0.dtype.type(0.5)
    for i in range(count):
        if USE_MAP:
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

