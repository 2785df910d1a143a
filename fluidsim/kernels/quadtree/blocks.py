"""Block leaves (``solver.block`` b > 1; issue 27, item 4): each leaf of the tree holds b x b cells
and a one-cell ghost ring, ``x[position, b + 2, b + 2]`` (row = y), and the uniform grid's
five-point stencils run inside each block, as block-structured AMR codes do (ForestClaw's
patches on p4est leaves, AMReX's boxes). The tree itself is the quadtree of the
(n / b) x (n / b) grid of blocks (``m`` = n / b a side, a power of two, so every leaf is a square
aligned to its size): its boxes, its cell map ``leaf_at`` (the leaf over each block cell) and its
adaptation are the cell-leaf tree's.

Units: a block level with ``bk`` cells a block side (b on the finest, b/2 ... 1 on multigrid's
coarser block levels) measures in units of 1/bk of a block cell, so a leaf of ``S`` block cells
a side has cells ``S`` units wide, and its block starts at (I0 * bk, J0 * bk).

Ghosts come from the neighbour across each side: a leaf of the same size copies its edge row
(``links``, the fast path of a fully refined tree); any other takes, per ghost cell, the
neighbour's cell containing it (a coarser neighbour: injection) or the mean of the neighbour's
cells over it (a finer one), through a ghost plan (``ghost_plan``: each such ghost's source cells
as flat indices, looked up once per tree, a gather per fill); a wall reflects the block's own
edge cell by Stam's set_bnd rules.
The four corner ghosts (for bilinear sampling and prolongation only) are looked up the same way,
or at a wall taken from the adjacent ghost, Stam's corner average where two walls meet.
"""
import numpy as np

from .._jit import jit, jit_inline
from ..boundaries import PERIODIC
from ..advection import clamp_trace
from ..periodic import wrap_into
from .layout import EAST, I0, I1, J0, J1, LEVEL, NORTH, PARENT, SOUTH, WEST
from .leaves import wall_rule
from .tree import collect_cut

SHIFT = 4
"""links[i, SHIFT]: log2 of leaf i's side in block cells."""
GENERAL = np.uint32(0xFFFFFFFE)
"""links[i, side]: no single neighbour of the same size there (look each ghost up)."""
WALL = np.uint32(0xFFFFFFFF)
"""links[i, side]: the box's wall (a box with walls)."""
ONE = np.uint64(1)
"""1 as the unsigned indices of a sample take it (numba wraps a signed index that might be
negative: a compare and an add for each load; uint64 + int64 would type as float64)."""


@jit
def block_links(count, boxes, leaf_at, m, periodic, links):
    """links[i, side] for each leaf and side (EAST, SOUTH, NORTH, WEST): the position of the leaf
    of the same size and alignment across that side, else GENERAL (or WALL at a wall of a box
    with walls); links[i, SHIFT]: log2 of the leaf's side in block cells (a lookup shifts
    instead of dividing: a 64-bit division is tens of cycles). ``boxes`` in block cells;
    ``leaf_at`` is the (m, m) cell map."""
    for i in range(count):
        i0, i1, j0, j1 = boxes[i, I0], boxes[i, I1], boxes[i, J0], boxes[i, J1]
        size = i1 - i0
        links[i, SHIFT] = log2(size)
        for side in range(4):
            if side == EAST:
                ci, cj = i1, j0
            elif side == WEST:
                ci, cj = i0 - 1, j0
            elif side == NORTH:
                ci, cj = i0, j1
            else:
                ci, cj = i0, j0 - 1
            if ci < 0 or ci >= m or cj < 0 or cj >= m:
                if not periodic:
                    links[i, side] = WALL
                    continue
                ci = (ci + m) % m
                cj = (cj + m) % m
            k = leaf_at[cj, ci]
            same = boxes[k, I1] - boxes[k, I0] == size
            if side == EAST or side == WEST:
                same = same and boxes[k, J0] == j0
            else:
                same = same and boxes[k, I0] == i0
            if same:
                links[i, side] = k
            else:
                links[i, side] = GENERAL


@jit_inline
def log2(size):
    """log2 of a power of two (a side, in cells or block cells)."""
    shift = 0
    while (1 << shift) < size:
        shift += 1
    return shift


@jit_inline
def _cell_rc(X, Y, boxes, leaf_at, links, bshift):
    """The leaf k and padded cell (r, c) that hold unit (X, Y) of this level, and that cell's width."""
    k = leaf_at[Y >> bshift, X >> bshift]
    ws = np.int64(links[k, SHIFT])
    return k, 1 + ((Y - (boxes[k, J0] << bshift)) >> ws), 1 + ((X - (boxes[k, I0] << bshift)) >> ws), \
        np.int64(1) << ws


@jit_inline
def _cell_at(x, X, Y, boxes, leaf_at, links, bshift):
    """The field's value in the cell that holds unit (X, Y) of this level, and that cell's width."""
    k, r, c, width = _cell_rc(X, Y, boxes, leaf_at, links, bshift)
    return x[k, r, c], width


@jit_inline
def cell_value(x, X, Y, size, boxes, leaf_at, links, bshift):
    """The field over the square [X, X + size) x [Y, Y + size) (units of this level, inside the
    box): the containing cell of the leaf there if that leaf's cells are at least ``size``
    wide, else the mean of its cells over the square."""
    value, width = _cell_at(x, X, Y, boxes, leaf_at, links, bshift)
    if width >= size:
        return value
    total = x.dtype.type(0)
    parts = size // width
    for q in range(parts):
        for p in range(parts):
            total += _cell_at(x, X + p * width, Y + q * width, boxes, leaf_at, links, bshift)[0]
    return total / x.dtype.type(parts * parts)


@jit_inline
def _edge_cells(side, row, bk):
    """Flat offsets, in a padded block of pitch ``row`` = bk + 2, of the first ghost along
    ``side``, of the first edge cell beside it, and the step along the side to the next."""
    if side == EAST:
        return row + np.uint64(bk) + ONE, row + np.uint64(bk), row
    if side == WEST:
        return row, row + ONE, row
    if side == NORTH:
        return (np.uint64(bk) + ONE) * row + ONE, np.uint64(bk) * row + ONE, ONE
    return ONE, row + ONE, ONE


@jit
def _fill_edges(code, x, count, links, bk):
    """The ghost edges of every leaf across its same-size sides (a copy of the neighbour's edge
    row, through ``links``) and its walls (Stam's set_bnd rules, leaves.wall_rule); the other sides'
    ghosts are the ghost plan's (ghost_plan). Each edge is one loop without branches, ghost =
    s * source + c (wall_rule; a copy is 1 * source + -0.0), on the blocks' flat view: the
    branches on side and code inside the loops had LLVM copy them per case, 1,860 instructions
    linked into every solve kernel (design notes 112)."""
    ftype = x.dtype.type
    one, minus_zero, two = ftype(1.0), ftype(-0.0), ftype(2.0)
    flat = x.reshape(-1)
    row = np.uint64(bk + 2)
    block = row * row
    # per side, looked up in the loop rather than branched on: a wall's s and c, the first
    # ghost, the first edge cell beside it, the opposite side's, the step along the side
    wall = np.empty((2, 4), ftype)
    at = np.empty((4, 4), np.uint64)
    for side in range(4):
        wall[0, side], wall[1, side] = wall_rule(code, side, one, minus_zero, two)
        at[0, side], at[1, side], at[3, side] = _edge_cells(side, row, bk)
        _, at[2, side], _ = _edge_cells(3 - side, row, bk)
    sides = links.shape[1] - 1  # 4, unknown to LLVM: one loop body for every side
    for i in range(count):
        own = np.uint64(i) * block
        for side in range(sides):
            k = links[i, side]
            if k < GENERAL:  # the neighbour's edge cells on the opposite side, copied
                source = np.uint64(k) * block + at[2, side]
                s, c = one, minus_zero
            elif k == WALL:  # this leaf's own edge cells, through the wall's rule
                source = own + at[1, side]
                s, c = wall[0, side], wall[1, side]
            else:
                continue
            ghost = own + at[0, side]
            step = at[3, side]
            for t in range(bk):
                offset = np.uint64(t) * step
                flat[ghost + offset] = s * flat[source + offset] + c


@jit_inline
def _ghost_cell(side, t, X0, Y0, size, bk):
    """The square across ``side`` of a leaf's t-th edge cell (its corner in units of the level;
    the leaf's cells ``size`` units wide, its block from (X0, Y0)), the ghost's padded (r, c)
    and the edge cell's own."""
    if side == EAST:
        return X0 + bk * size, Y0 + t * size, 1 + t, bk + 1, 1 + t, bk
    if side == WEST:
        return X0 - size, Y0 + t * size, 1 + t, 0, 1 + t, 1
    if side == NORTH:
        return X0 + t * size, Y0 + bk * size, bk + 1, 1 + t, bk, 1 + t
    return X0 + t * size, Y0 - size, 0, 1 + t, 1, 1 + t


@jit
def ghost_plan(count, boxes, leaf_at, links, m, bk, periodic, sample):
    """The ghosts a level's leaves take from leaves of another size, looked up once per tree
    instead of once per fill: each ghost's padded cell and the cells it is made of, as flat
    indices into a (count, bk + 2, bk + 2) field (``sample``'s dtype for the weights). The edge
    ghosts across every side whose link is GENERAL, and every corner ghost inside the box (all
    of them in a periodic one; a corner beyond a wall is _fill_corners').

    Returns (fi, fw, fs, vi, vw, vs), two plans in compressed rows:
    - the flux plan (a linear solve's five-point operator; edges only): ghost fi[e, 0] = own +
      fw[e, 0] (sum of fs[fi[e, 2]:fi[e + 1, 2]] - fw[e, 1] own), own the edge cell fi[e, 1]:
      the neighbours across the face (one coarser cell, or the finer ones along it), the
      cell-leaf tree's face weight 2 / (1 + r) (r the size ratio), so that the flux seen from
      either side is the same and the pressure's Neumann problem keeps its compatibility
      condition;
    - the value plan (sampling, divergence, gradient; edges and corners): ghost vi[e, 0] = vw[e]
      sum of vs[vi[e, 1]:vi[e + 1, 1]]: the cell that contains it (injection from a coarser or
      same-size leaf), or the mean of a finer leaf's cells over it.
    Two passes of one loop: the first counts, the second writes."""
    ftype = sample.dtype.type
    n_units = m * bk
    bshift = log2(bk)
    row = np.int64(bk + 2)
    block = row * row
    fi = np.empty((1, 3), np.uint64)
    fw = np.empty((0, 2), ftype)
    fs = np.empty(0, np.uint64)
    vi = np.empty((1, 2), np.uint64)
    vw = np.empty(0, ftype)
    vs = np.empty(0, np.uint64)
    fe, f, ve, v = 0, 0, 0, 0
    for write in range(2):
        if write:  # (zeros for the rows' arrays: their last row is only partly set)
            fi = np.zeros((fe + 1, 3), np.uint64)
            fw = np.empty((fe, 2), ftype)
            fs = np.empty(f, np.uint64)
            vi = np.zeros((ve + 1, 2), np.uint64)
            vw = np.empty(ve, ftype)
            vs = np.empty(v, np.uint64)
        fe, f, ve, v = 0, 0, 0, 0  # entries and sources of the flux plan, then the value plan's
        for i in range(count):
            size = boxes[i, I1] - boxes[i, I0]
            X0, Y0 = boxes[i, I0] * bk, boxes[i, J0] * bk
            for g in range(4 * bk + 4):
                side = -1  # a corner, unless an edge ghost below
                orow, ocol = 0, 0
                if g < 4 * bk:
                    side = g // bk
                    if links[i, side] != GENERAL:
                        continue
                    X, Y, gr, gc, orow, ocol = _ghost_cell(side, g % bk, X0, Y0, size, bk)
                else:
                    east = g == 4 * bk + 1 or g == 4 * bk + 3
                    north = g >= 4 * bk + 2
                    gr = bk + 1 if north else 0
                    gc = bk + 1 if east else 0
                    X = X0 + bk * size if east else X0 - size
                    Y = Y0 + bk * size if north else Y0 - size
                    if not periodic and (X < 0 or X >= n_units or Y < 0 or Y >= n_units):
                        continue  # beyond a wall: the wall's image (_fill_corners)
                if periodic:
                    X, Y = (X + n_units) % n_units, (Y + n_units) % n_units
                target = np.int64(i) * block + gr * row + gc
                k, r, c, width = _cell_rc(X, Y, boxes, leaf_at, links, bshift)
                parts = 1 if width >= size else size // width  # finer cells along a side
                if write:
                    vi[ve, 0], vi[ve, 1] = target, v
                    if parts == 1:
                        vs[v] = np.int64(k) * block + r * row + c
                        vw[ve] = ftype(1.0)
                    else:
                        for q in range(parts):  # the finer cells over the ghost's square
                            for p in range(parts):
                                kq, rq, cq, _ = _cell_rc(X + p * width, Y + q * width, boxes, leaf_at, links, bshift)
                                vs[v + q * parts + p] = np.int64(kq) * block + rq * row + cq
                        vw[ve] = ftype(1.0) / ftype(parts * parts)  # a power of two: the mean's division, exactly
                ve += 1
                v += parts * parts
                if side < 0:
                    continue
                if write:
                    fi[fe, 0], fi[fe, 1], fi[fe, 2] = target, np.int64(i) * block + orow * row + ocol, f
                    if parts == 1:  # one coarser (or same-size) neighbour: r = width / size
                        fs[f] = np.int64(k) * block + r * row + c
                        fw[fe, 0] = ftype(2.0) / (ftype(1.0) + ftype(width // size))
                        fw[fe, 1] = ftype(1.0)
                    else:
                        for p in range(parts):  # the finer cells along the face
                            if side == EAST:
                                Xs, Ys = X, Y + p * width
                            elif side == WEST:
                                Xs, Ys = X + size - width, Y + p * width
                            elif side == NORTH:
                                Xs, Ys = X + p * width, Y
                            else:
                                Xs, Ys = X + p * width, Y + size - width
                            kp, rp, cp, _ = _cell_rc(Xs, Ys, boxes, leaf_at, links, bshift)
                            fs[f + p] = np.int64(kp) * block + rp * row + cp
                        fw[fe, 0] = ftype(2.0) / (ftype(parts) + ftype(1.0))
                        fw[fe, 1] = ftype(parts)
                fe += 1
                f += parts
    fi[fe, 2] = f
    vi[ve, 1] = v
    return fi, fw, fs, vi, vw, vs


@jit
def _planned_flux(x, plan):
    """The flux plan's ghosts of ``x`` (ghost_plan): own + w (sum of the neighbours - r own)."""
    fi, fw, fs = plan[0], plan[1], plan[2]
    flat = x.reshape(x.size)
    for e in range(fw.shape[0]):
        own = flat[fi[e, 1]]
        start, stop = fi[e, 2], fi[e + 1, 2]
        total = flat[fs[start]]
        for s in range(start + ONE, stop):
            total += flat[fs[s]]
        flat[fi[e, 0]] = own + fw[e, 0] * (total - fw[e, 1] * own)


@jit
def _planned_value(x, plan):
    """The value plan's ghosts of ``x`` (ghost_plan): the containing cell, or the mean of the finer ones."""
    vi, vw, vs = plan[3], plan[4], plan[5]
    flat = x.reshape(x.size)
    for e in range(vw.shape[0]):
        start, stop = vi[e, 1], vi[e + 1, 1]
        total = flat[vs[start]]
        for s in range(start + ONE, stop):
            total += flat[vs[s]]
        flat[vi[e, 0]] = total * vw[e]


@jit
def _fill_corners(code, x, count, boxes, m, bk):
    """The corner ghosts beyond a wall (after the edges): the wall's image of the ghost beside
    it, Stam's mean of the two where walls meet. Every other corner is the ghost plan's (and a
    periodic box has no walls)."""
    if code == PERIODIC:
        return
    n_units = m * bk
    ftype = x.dtype.type
    one, minus_zero, two = ftype(1.0), ftype(-0.0), ftype(2.0)
    for i in range(count):
        size = boxes[i, I1] - boxes[i, I0]
        X0 = boxes[i, I0] * bk
        Y0 = boxes[i, J0] * bk
        for corner in range(4):
            east = corner == 1 or corner == 3
            north = corner >= 2
            r = bk + 1 if north else 0
            c = bk + 1 if east else 0
            X = X0 + bk * size if east else X0 - size
            Y = Y0 + bk * size if north else Y0 - size
            out_x = X < 0 or X >= n_units
            out_y = Y < 0 or Y >= n_units
            if out_x and out_y:  # Stam's corner: the mean of the two ghosts beside it
                x[i, r, c] = x.dtype.type(0.5) * (x[i, r, bk if east else 1] + x[i, bk if north else 1, c])
            elif out_x:  # beyond the east or west wall: the wall's image of the ghost beside it
                s, offset = wall_rule(code, EAST if east else WEST, one, minus_zero, two)
                x[i, r, c] = s * x[i, r, bk if east else 1] + offset
            elif out_y:
                s, offset = wall_rule(code, NORTH if north else SOUTH, one, minus_zero, two)
                x[i, r, c] = s * x[i, bk if north else 1, c] + offset


@jit_inline
def fill_ghosts(code, x, count, boxes, leaf_at, links, m, plan, bk):
    """Every leaf's ghost ring of one field, corners included, at a level of ``bk`` cells a block
    side (module docstring): what sampling (the trace, the prolongation) reads. ``plan`` is the
    level's ghost plan at this ``bk`` (the edges and corners it looks up)."""
    _fill_edges(code, x, count, links, bk)
    _planned_value(x, plan)
    _fill_corners(code, x, count, boxes, m, bk)


@jit_inline
def fill_flux_ghosts(code, x, count, links, plan, bk):
    """The ghost edges a linear solve's five-point operator reads: across a coarse/fine side the
    flux plan's, so that the two sides' fluxes agree (no corners: the stencil has none)."""
    _fill_edges(code, x, count, links, bk)
    _planned_flux(x, plan)


@jit_inline
def _coefficients(pressure, scale, width, ftype):
    """(a, diagonal) of a leaf whose cells are ``width`` units wide: the pressure's (1, 4), or a
    diffusion's (scale / width^2, 1 + 4a), scale = dt coeff (m bk)^2."""
    if pressure:
        return ftype(1.0), ftype(4.0)
    a = scale / (np.float64(width) * np.float64(width))
    return ftype(a), ftype(1.0 + 4.0 * a)


@jit
def block_sweeps(code, x, rhs, count, boxes, leaf_at, links, m, plan, bk, pressure, scale, iterations):
    """``iterations`` Gauss-Seidel sweeps of diagonal x - a sum(neighbours) = rhs: each refills
    the ghosts, then sweeps every block lexicographically with the uniform grid's five-point
    stencil (Stam's lin_solve inside the block; ghosts held for the sweep, as a block-Jacobi
    coupling between blocks). The west neighbour is carried in a register, and its term is added
    last, as (rhs + a (E + S + N)) c + (a c) west, so that the chain from cell to cell is one
    fused multiply-add (Stam's sum order would put four dependent operations on it). Two rows in
    flight, the second a cell behind (the same bits), measured slower: 6.4 against 4.8 ms for 4
    sweeps at 1024^2, blocks of 16."""
    ftype = x.dtype.type
    for _ in range(iterations):
        fill_flux_ghosts(code, x, count, links, plan, bk)
        for i in range(count):
            a, diagonal = _coefficients(pressure, scale, boxes[i, I1] - boxes[i, I0], ftype)
            c = ftype(1.0) / diagonal
            ac = a * c
            for r in range(1, bk + 1):
                left = x[i, r, 0]
                for col in range(1, bk + 1):
                    # only the west term waits on the cell just updated: one fused multiply-add a
                    # cell on the sweep's critical path (the rest overlaps it)
                    rest = (rhs[i, r, col] + a * (x[i, r, col + 1] + x[i, r - 1, col] + x[i, r + 1, col])) * c
                    left = rest + ac * left
                    x[i, r, col] = left


@jit_inline
def _cell_residual(x, rhs, i, r, col, diagonal, a):
    """rhs - (diagonal x - a sum(neighbours)) at leaf i's cell (r, col)."""
    return rhs[i, r, col] - (diagonal * x[i, r, col]
                             - a * (x[i, r, col - 1] + x[i, r, col + 1] + x[i, r - 1, col] + x[i, r + 1, col]))


@jit
def block_residual(code, x, rhs, count, boxes, leaf_at, links, m, plan, bk, pressure, scale):
    """The largest |rhs - (diagonal x - a sum(neighbours))| over every cell (ghosts refilled)."""
    ftype = x.dtype.type
    fill_flux_ghosts(code, x, count, links, plan, bk)
    worst = 0.0
    for i in range(count):
        a, diagonal = _coefficients(pressure, scale, boxes[i, I1] - boxes[i, I0], ftype)
        for r in range(1, bk + 1):
            for col in range(1, bk + 1):
                worst = max(worst, abs(np.float64(_cell_residual(x, rhs, i, r, col, diagonal, a))))
    return worst


@jit_inline
def _group_residual(x, rhs, i, r0, c0, inner, a):
    """The summed residual of leaf i's 2 x 2 cells from (r0, c0): their four cells' neighbour
    sums are the group's own sum twice plus its eight outer neighbours (inner = diagonal - 2a)."""
    r1, c1 = r0 + 1, c0 + 1
    own = x[i, r0, c0] + x[i, r0, c1] + x[i, r1, c0] + x[i, r1, c1]
    outer = (x[i, r0, c0 - 1] + x[i, r1, c0 - 1]) + (x[i, r0, c1 + 1] + x[i, r1, c1 + 1]) \
        + (x[i, r0 - 1, c0] + x[i, r0 - 1, c1]) + (x[i, r1 + 1, c0] + x[i, r1 + 1, c1])
    return (rhs[i, r0, c0] + rhs[i, r0, c1] + rhs[i, r1, c0] + rhs[i, r1, c1]) - inner * own + a * outer


@jit_inline
def _prolong_group(coarse, k, R, C, x, i, r0, c0, w9, w3, w1):
    """x[i]'s 2 x 2 cells from (r0, c0) += coarse[k]'s cell (R, C), bilinearly: 9/16 of it, 3/16
    of each of the two coarse cells across the fine cell's near sides, 1/16 of the diagonal one."""
    centre = w9 * coarse[k, R, C]
    west, east = w3 * coarse[k, R, C - 1], w3 * coarse[k, R, C + 1]
    south, north = w3 * coarse[k, R - 1, C], w3 * coarse[k, R + 1, C]
    x[i, r0, c0] += centre + (west + south) + w1 * coarse[k, R - 1, C - 1]
    x[i, r0, c0 + 1] += centre + (east + south) + w1 * coarse[k, R - 1, C + 1]
    x[i, r0 + 1, c0] += centre + (west + north) + w1 * coarse[k, R + 1, C - 1]
    x[i, r0 + 1, c0 + 1] += centre + (east + north) + w1 * coarse[k, R + 1, C + 1]


@jit
def block_divergence(u, v, rhs, p, count, boxes, b, inverse_n):
    """Stam's rhs = -h/2 (u_E - u_W + v_N - v_S), p = 0, in every block (h = width / n: the
    leaf's cell size), from the velocity's ghosts (filled by the caller: a kernel that calls the
    fills compiles their code again, about 0.2 s each)."""
    ftype = u.dtype.type
    for i in range(count):
        scale = ftype(-0.5 * np.float64(boxes[i, I1] - boxes[i, I0]) * inverse_n)
        for r in range(1, b + 1):
            for col in range(1, b + 1):
                rhs[i, r, col] = scale * (u[i, r, col + 1] - u[i, r, col - 1] + v[i, r + 1, col] - v[i, r - 1, col])
                p[i, r, col] = 0.0


@jit
def block_gradient(u, v, p, count, boxes, b, n):
    """(u, v) -= grad p = (p_E - p_W, p_N - p_S) / 2h in every block (p's ghosts filled by the caller)."""
    ftype = u.dtype.type
    for i in range(count):
        scale = ftype(0.5 * np.float64(n) / np.float64(boxes[i, I1] - boxes[i, I0]))
        for r in range(1, b + 1):
            for col in range(1, b + 1):
                u[i, r, col] -= scale * (p[i, r, col + 1] - p[i, r, col - 1])
                v[i, r, col] -= scale * (p[i, r + 1, col] - p[i, r - 1, col])


@jit_inline
def _weights(lx, ly, one):
    """The lower-left padded cell (unsigned) and bilinear weights of local cell coordinates
    (lx, ly) >= -1 (cell centres at 0, 1, ...)."""
    fx = np.floor(lx)
    fy = np.floor(ly)
    s1 = lx - fx
    t1 = ly - fy
    return np.uint64(np.int64(fy) + 1), np.uint64(np.int64(fx) + 1), one - s1, s1, one - t1, t1


@jit_inline
def _trace(X, Y, frame, leaf_at, bshift, n, periodic, ftype):
    """A traced point (finest-cell units, walls at 0 and n) clamped into the box (wrapped in a
    periodic one) and its leaf k, lower-left cell (padded indices) and bilinear weights. Written
    as comparisons so that a non-finite trace also lands in range (bounds checks are off)."""
    side = ftype(n)
    if periodic:
        X = wrap_into(X, side)
        Y = wrap_into(Y, side)
    else:
        X, Y = clamp_trace(X, Y, ftype(0.0), side)
    last = (n >> bshift) - 1
    k = leaf_at[min(np.int64(Y) >> bshift, last), min(np.int64(X) >> bshift, last)]
    R, C, s0, s1, t0, t1 = _weights((X - frame[k, 0]) * frame[k, 2] - ftype(0.5),
                                    (Y - frame[k, 1]) * frame[k, 2] - ftype(0.5), ftype(1.0))
    return np.uint64(k), R, C, s0, s1, t0, t1


@jit
def block_frames(count, boxes, b, frame):
    """frame[i] = (x0, y0, 1 / width, width) of leaf i in finest cells, in the fields' dtype: what a
    trace reads of the leaf it lands in (one row, not the box, the shift and a division)."""
    ftype = frame.dtype.type
    for i in range(count):
        width = boxes[i, I1] - boxes[i, I0]
        frame[i, 0] = ftype(boxes[i, I0] * b)
        frame[i, 1] = ftype(boxes[i, J0] * b)
        frame[i, 2] = ftype(1.0) / ftype(width)  # a power of two: exact
        frame[i, 3] = ftype(width)


@jit
def _advect_cells(d, d0, u, v, dt0, count, frame, leaf_at, b, n, periodic, limits, low, high):
    """d = d0 carried along (u, v) for one step: each cell's centre traced back dt0 = dt n finest
    cells per unit speed, d0 sampled bilinearly in the block it lands in (d0's ghost ring and
    corners filled first; ``periodic`` wraps the trace); ``limits``: also the range of the four
    cells each sample interpolated, into ``low`` and ``high`` (MacCormack's limiter)."""
    ftype = d0.dtype.type
    bshift = log2(b)
    edge_low = ftype(-0.5)
    edge_high = ftype(b) - ftype(0.5)
    half = ftype(0.5)
    one = ftype(1.0)
    for i in range(count):
        x0, y0, width = frame[i, 0], frame[i, 1], frame[i, 3]
        q = dt0 * frame[i, 2]
        for r in range(1, b + 1):
            for col in range(1, b + 1):
                du, dv = u[i, r, col], v[i, r, col]
                lx = ftype(col - 1) - q * du
                ly = ftype(r - 1) - q * dv
                if lx >= edge_low and lx < edge_high and ly >= edge_low and ly < edge_high:
                    # the point stays in this block, whose ghost ring reaches it: no lookup
                    k = np.uint64(i)
                    R, C, s0, s1, t0, t1 = _weights(lx, ly, one)
                else:
                    X = x0 + (ftype(col - 1) + half) * width - dt0 * du
                    Y = y0 + (ftype(r - 1) + half) * width - dt0 * dv
                    k, R, C, s0, s1, t0, t1 = _trace(X, Y, frame, leaf_at, bshift, n, periodic, ftype)
                a, c = d0[k, R, C], d0[k, R + ONE, C]
                e, f = d0[k, R, C + ONE], d0[k, R + ONE, C + ONE]
                d[i, r, col] = s0 * (t0 * a + t1 * c) + s1 * (t0 * e + t1 * f)
                if limits:
                    low[i, r, col] = min(min(a, c), min(e, f))
                    high[i, r, col] = max(max(a, c), max(e, f))


@jit
def maccormack_correct(d, d0, back, low, high, count, b):
    """Selle et al.'s (2008) limited MacCormack correction, as the uniform grid's
    advect_maccormack: d + (d0 - back) / 2 clamped to [low, high], where d = A(d0) kept the range
    of the four cells of d0 each sample interpolated and back = A(d) along (-u, -v) (both
    _advect_cells, the solver's advection stage)."""
    corr = d0.dtype.type(0.5)
    for i in range(count):
        for r in range(1, b + 1):
            for col in range(1, b + 1):
                value = d[i, r, col] + corr * (d0[i, r, col] - back[i, r, col])
                d[i, r, col] = min(max(value, low[i, r, col]), high[i, r, col])


@jit
def block_resample(old, new, rows, count, boxes, old_boxes, old_leaf_at, old_links, b):
    """Each carried row's blocks after the tree changed: a leaf that survived copies its block;
    a leaf split from an old one takes the old cell over each of its cells (injection: the
    integral kept); a leaf merged from old ones takes the mean of the old cells over each cell."""
    bshift = log2(b)
    for i in range(count):
        I, J = boxes[i, I0], boxes[i, J0]
        size = boxes[i, I1] - I
        o = old_leaf_at[J, I]
        old_size = old_boxes[o, I1] - old_boxes[o, I0]
        if old_boxes[o, I0] == I and old_boxes[o, J0] == J and old_size == size:
            for row in rows:
                for r in range(1, b + 1):
                    for c in range(1, b + 1):
                        new[row, i, r, c] = old[row, o, r, c]
            continue
        for r in range(b):
            for c in range(b):
                X = I * b + c * size
                Y = J * b + r * size
                for row in rows:
                    new[row, i, r + 1, c + 1] = cell_value(old[row], X, Y, size, old_boxes, old_leaf_at, old_links,
                                                                   bshift)


@jit
def block_summary(x, count, b, out):
    """out[i] = the largest |x| over leaf i's cells: what the tree's activity marks read."""
    for i in range(count):
        top = 0.0
        for r in range(1, b + 1):
            for c in range(1, b + 1):
                top = max(top, abs(np.float64(x[i, r, c])))
        out[i] = top


@jit
def load_blocks(cells, count, boxes, b, out):
    """out[i] = the finest-grid field ``cells[y, x]`` averaged over each of leaf i's cells."""
    for i in range(count):
        size = boxes[i, I1] - boxes[i, I0]
        for r in range(b):
            for c in range(b):
                total = 0.0
                y0 = boxes[i, J0] * b + r * size
                x0 = boxes[i, I0] * b + c * size
                for y in range(y0, y0 + size):
                    for xx in range(x0, x0 + size):
                        total += cells[y, xx]
                out[i, r + 1, c + 1] = total / (size * size)


# -- multigrid on the tree's cuts: coarse levels of whole blocks --------------------------------------

@jit
def block_cut(nodes, depth, fine_nodes, fine_count, cut_nodes, boxes, leaf_at, position_of, parent, carried):
    """The tree of blocks cut at ``depth`` as a multigrid level: every node of that level and every
    leaf above it (collect_cut), each a block of as many cells as a leaf (so a coarse entry's
    cells are twice its children's), with its boxes and cell map; and, for each entry of the
    finer level (``fine_nodes``), the position of the coarse entry it restricts to (``parent``)
    and whether it is that entry itself (``carried``: a leaf on both levels). Returns the count."""
    count = collect_cut(nodes, depth, cut_nodes)
    for p in range(count):
        k = cut_nodes[p]
        boxes[p, I0], boxes[p, I1], boxes[p, J0], boxes[p, J1] = nodes[k, I0], nodes[k, I1], nodes[k, J0], nodes[k, J1]
        position_of[k] = p
        for j in range(nodes[k, J0], nodes[k, J1]):
            for i in range(nodes[k, I0], nodes[k, I1]):
                leaf_at[j, i] = p
    for f in range(fine_count):
        k = fine_nodes[f]
        if nodes[k, LEVEL] > depth:
            parent[f] = position_of[nodes[k, PARENT]]
            carried[f] = False
        else:
            parent[f] = position_of[k]
            carried[f] = True
    return count


@jit
def cut_restrict(code, x, rhs, count, boxes, leaf_at, links, m, plan, b, pressure, scale, parent, carried, coarse_boxes,
                 coarse_rhs, coarse_x):
    """The residual to the next coarser level: a carried entry (a leaf on both levels, block_cut)
    keeps its cells' residuals; any other's 2 x 2 groups fill its quadrant of the parent's block,
    summed for the pressure (h^2-scaled), averaged for a diffusion. The four cells' neighbour sums
    are the group's own sum twice plus its eight outer neighbours. The coarse unknown is zero.
    The root's halving is the case of one entry, its own parent with the same box: its groups
    fill the whole of its block at b / 2 cells a side."""
    ftype = x.dtype.type
    fill_flux_ghosts(code, x, count, links, plan, b)
    half = b // 2
    weight = ftype(1.0 if pressure else 0.25)
    for f in range(count):
        a, diagonal = _coefficients(pressure, scale, boxes[f, I1] - boxes[f, I0], ftype)
        pc = parent[f]
        if carried[f]:
            for r in range(1, b + 1):
                for col in range(1, b + 1):
                    coarse_rhs[pc, r, col] = _cell_residual(x, rhs, f, r, col, diagonal, a)
                    coarse_x[pc, r, col] = 0.0
            continue
        inner = diagonal - ftype(2.0) * a
        oR = half if boxes[f, J0] > coarse_boxes[pc, J0] else 0
        oC = half if boxes[f, I0] > coarse_boxes[pc, I0] else 0
        for R in range(1, half + 1):
            for C in range(1, half + 1):
                coarse_rhs[pc, oR + R, oC + C] = weight * _group_residual(x, rhs, f, 2 * R - 1, 2 * C - 1, inner, a)
                coarse_x[pc, oR + R, oC + C] = 0.0


@jit
def cut_prolong(code, coarse_x, x, count, boxes, parent, carried, coarse_count, coarse_boxes, coarse_leaf_at,
                coarse_links, m, coarse_plan, coarse_b, b):
    """x (b cells a block side) += the next coarser level's correction (coarse_b cells a side): a
    carried entry adds its own cells'; a child takes its quadrant of the parent's block
    bilinearly, each fine cell 9/16 of its coarse cell, 3/16 of the coarse cells across its two
    near sides and 1/16 of the diagonal one (the coarse ghosts and corners refilled first,
    ``code`` homogeneous, through the coarse level's plan). The root's halving is the case of
    one entry, its own parent, coarse_b = b / 2."""
    fill_ghosts(code, coarse_x, coarse_count, coarse_boxes, coarse_leaf_at, coarse_links, m, coarse_plan, coarse_b)
    ftype = x.dtype.type
    w9, w3, w1 = ftype(9.0 / 16.0), ftype(3.0 / 16.0), ftype(1.0 / 16.0)
    half = b // 2
    for f in range(count):
        pc = parent[f]
        if carried[f]:
            for r in range(1, b + 1):
                for col in range(1, b + 1):
                    x[f, r, col] += coarse_x[pc, r, col]
            continue
        oR = half if boxes[f, J0] > coarse_boxes[pc, J0] else 0
        oC = half if boxes[f, I0] > coarse_boxes[pc, I0] else 0
        for R in range(1, half + 1):
            for C in range(1, half + 1):
                _prolong_group(coarse_x, pc, oR + R, oC + C, x, f, 2 * R - 1, 2 * C - 1, w9, w3, w1)


@jit
def deepest(nodes, leaves, count):
    """The deepest level of the listed leaves."""
    top = 0
    for p in range(count):
        top = max(top, nodes[leaves[p], LEVEL])
    return top
