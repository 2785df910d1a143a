"""Neighbour finding for SPH: linked cells of size >= h, and the all-pairs search they replace.

Both searches produce the same output: a CSR list of neighbour pairs (``offsets[i]`` to
``offsets[i+1]`` index ``neighbours``), every j != i with |x_i - x_j|^2 < h^2 but for pairs
of two wall particles (WCSPH's boundary, ``ids >= nfluid``), which no kernel reads. The physics
kernels read only that list, so the two algorithms differ in nothing but how pairs are found.

Linked cells (Desbrun & Gascuel 1996, the essay's section 2.6) are flat arrays: a cell index per
particle, a counting sort into ``cell_start``/``cell_count``, and the particle data permuted
into cell order, so a cell's particles are contiguous in memory.

Each search is one pass: a particle's neighbours go to a private row of fixed width (no count
pass first: it cost as much as the pass that writes), the widths are checked, and
``compact_rows`` packs the rows into the list, in the same order as before.

``period`` (a float) makes the box periodic with that side: distances are minimum images
(``periodic.wrap``) and the cells around a particle wrap round the box, so both searches still find the
same pairs; None (a box with walls, or open space) compiles the same kernels without either.
"""
import numpy as np
from numba import prange

from ._jit import jit, jit_parallel
from .periodic import wrap

NEIGHBOUR_DTYPE = np.uint32
"""Neighbour indices: unsigned, so indexing with them needs no negative-index wraparound,
and 4 bytes each, half the memory traffic of int64 (up to 4.29e9 particles)."""

# Hot pair loops index with np.uint64 counters in while loops: numba wraps every signed index
# (idx < 0 -> idx + len) and that select, in the innermost loop, cost 2x in the candidate search.


@jit
def _cell_of(value, cell_size, cells):
    """Cell index of a coordinate, clamped to [0, cells - 1] (NaN lands in cell 0).

    Clamping keeps pairs within h in adjacent cells, since it never increases distances, so
    particles on the far wall (x == L) or outside the box are still found.
    """
    c = value / cell_size
    if not c >= 0.0:
        return 0
    if c >= cells:
        return cells - 1
    return int(c)


@jit
def bin_particles(x, y, ids, nfluid, cell_size, cells_x, cells_y, cell, cell_count, cell_fluid, cell_start, order):
    """Counting sort of particles by cell: fills cell, cell_count, cell_fluid, cell_start and order.

    ``order[k]`` is the particle at sorted position k; cells are numbered row by row
    (``cy * cells_x + cx``) and the sort is stable, so equal inputs give equal outputs.
    ``cell_fluid[c]`` counts the fluid particles (ids < nfluid) in cell c, for the wall rows'
    search in ``pairs_cells``.
    """
    n = x.shape[0]
    for c in range(cell_count.shape[0]):
        cell_count[c] = 0
        cell_fluid[c] = 0
    for i in range(n):
        c = _cell_of(y[i], cell_size, cells_y) * cells_x + _cell_of(x[i], cell_size, cells_x)
        cell[i] = c
        cell_count[c] += 1
        cell_fluid[c] += ids[i] < nfluid
    total = 0
    for c in range(cell_count.shape[0]):
        cell_start[c] = total
        total += cell_count[c]
    for c in range(cell_count.shape[0]):  # cell_count becomes the scatter cursor and ends as the count
        cell_count[c] = 0
    for i in range(n):
        c = cell[i]
        order[cell_start[c] + cell_count[c]] = i
        cell_count[c] += 1


@jit_parallel
def permute_particles(order, x, y, vx, vy, ids, x_out, y_out, vx_out, vy_out, ids_out):
    """Particle data into cell order: out[k] = in[order[k]] for positions, velocities and ids."""
    for k in prange(order.shape[0]):
        source = order[k]
        x_out[k] = x[source]
        y_out[k] = y[source]
        vx_out[k] = vx[source]
        vy_out[k] = vy[source]
        ids_out[k] = ids[source]


@jit_parallel
def permute_values(order, values, out):
    """out[k] = values[order[k]]: one more per-particle array into cell order (what a formulation
    carries between steps besides positions and velocities, e.g. WCSPH's density)."""
    for k in prange(order.shape[0]):
        out[k] = values[order[k]]


@jit
def _around(c, offset, cells, periodic):
    """Along one axis, the cell ``offset`` - 1 from cell c (offset 0, 1, 2), or -1 beyond a wall;
    in a periodic box it wraps, and with fewer than three cells a side each is visited once."""
    k = c - 1 + offset
    if periodic:
        return (k + cells) % cells if cells >= 3 else offset
    return k if 0 <= k < cells else -1


@jit_parallel
def pairs_cells(x, y, ids, nfluid, support2, cell_size, cells_x, cells_y, cell_start, cell_count, cell_fluid, counts,
                rows, width, period):
    """Neighbours of every particle over the 3x3 cells around it (particle data in cell order), in
    one pass: particle i's, in cell order, go to its row rows[i * (width + 1):], the first
    ``width`` of them, and counts[i] = how many there are (more than ``width``: the caller widens
    the rows and searches again). Every candidate is written, at the next free slot or the row's
    spare last slot, and only hits advance: no branch on the distance test, whose outcome a
    disordered state makes unpredictable. ``compact_rows`` then packs the rows into the CSR list.

    period (not None): a periodic box of that side; the 3x3 cells wrap (each cell visited once,
    however few cells a side has) and distances are minimum images.
    ids >= nfluid are wall particles (WCSPH's boundary): their pairs with each other are left out,
    as no kernel reads them (a wall's row holds its fluid neighbours only), and a wall's search
    skips the cells that hold no fluid (``cell_fluid``: most walls are far from the fluid).
    """
    n = x.shape[0]
    periodic = period is not None
    span_x = min(3, cells_x) if periodic else 3
    span_y = min(3, cells_y) if periodic else 3
    room = np.uint64(width)
    stride = room + np.uint64(1)  # a spare slot after each row takes the writes past it
    for i in prange(n):
        xi = x[i]
        yi = y[i]
        me = np.uint64(i)
        fluid = ids[i] < nfluid
        cx = _cell_of(xi, cell_size, cells_x)
        cy = _cell_of(yi, cell_size, cells_y)
        base = me * stride
        k = np.uint64(0)
        for oy in range(span_y):
            ny = _around(cy, oy, cells_y, periodic)
            if ny < 0:
                continue
            for ox in range(span_x):
                nx = _around(cx, ox, cells_x, periodic)
                if nx < 0:
                    continue
                c = ny * cells_x + nx
                if not fluid and cell_fluid[c] == 0:
                    continue
                j = np.uint64(cell_start[c])
                stop = j + np.uint64(cell_count[c])
                while j < stop:
                    dx = wrap(xi - x[j], period)
                    dy = wrap(yi - y[j], period)
                    hit = (dx * dx + dy * dy < support2) & (j != me)
                    if not fluid:
                        hit = hit & (ids[j] < nfluid)
                    rows[base + (k if k < room else room)] = j  # every candidate: no branch on the test
                    k += np.uint64(hit)
                    j += np.uint64(1)
        counts[i] = k


@jit_parallel
def pairs_brute(x, y, ids, nfluid, support2, counts, rows, width, period):
    """Neighbours of every particle by testing every other (the essay's O(n^2) search), j
    ascending, in one pass into rows of ``width`` as ``pairs_cells``; period (not None): minimum
    images in a periodic box of that side; pairs of two wall particles (ids >= nfluid) left out."""
    n = x.shape[0]
    room = np.uint64(width)
    stride = room + np.uint64(1)
    for i in prange(n):
        xi = x[i]
        yi = y[i]
        me = np.uint64(i)
        fluid = ids[i] < nfluid
        base = me * stride
        k = np.uint64(0)
        j = np.uint64(0)
        stop = np.uint64(n)
        while j < stop:
            dx = wrap(xi - x[j], period)
            dy = wrap(yi - y[j], period)
            hit = (dx * dx + dy * dy < support2) & (j != me)
            if not fluid:
                hit = hit & (ids[j] < nfluid)
            rows[base + (k if k < room else room)] = j
            k += np.uint64(hit)
            j += np.uint64(1)
        counts[i] = k


@jit_parallel
def compact_rows(rows, width, offsets, neighbours):
    """neighbours[offsets[i]:offsets[i+1]] = the first (offsets[i+1] - offsets[i]) of row i (rows
    of width + 1 slots, as the searches write them)."""
    stride = np.uint64(width) + np.uint64(1)
    for i in prange(offsets.shape[0] - 1):
        start = np.uint64(offsets[i])
        count = np.uint64(offsets[i + 1]) - start
        base = np.uint64(i) * stride
        k = np.uint64(0)
        while k < count:
            neighbours[start + k] = rows[base + k]
            k += np.uint64(1)


@jit
def prefix_offsets(counts, offsets):
    """offsets[0] = 0, offsets[i+1] = offsets[i] + counts[i]; returns the total."""
    total = 0
    offsets[0] = 0
    for i in range(counts.shape[0]):
        total += counts[i]
        offsets[i + 1] = total
    return total


def empty_neighbours(capacity: int) -> np.ndarray:
    return np.empty(max(capacity, 1), NEIGHBOUR_DTYPE)
