"""Neighbour finding for SPH: linked cells of size >= h, and the all-pairs search they replace.

Both searches produce the same output: a CSR list of neighbour pairs (``offsets[i]`` to
``offsets[i+1]`` index ``neighbours``), every j != i with |x_i - x_j|^2 < h^2. The physics
kernels read only that list, so the two algorithms differ in nothing but how pairs are found.

Linked cells (Desbrun & Gascuel 1996, the essay's section 2.6) are flat arrays: a cell index per
particle, a counting sort into ``cell_start``/``cell_count``, and the particle data permuted
into cell order, so a cell's particles are contiguous in memory.
"""
import numpy as np

from ._jit import jit, jit_parallel, prange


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
def bin_particles(x, y, cell_size, cells_x, cells_y, cell, cell_count, cell_start, order):
    """Counting sort of particles by cell: fills cell, cell_count, cell_start and order.

    ``order[k]`` is the particle at sorted position k; cells are numbered row by row
    (``cy * cells_x + cx``) and the sort is stable, so equal inputs give equal outputs.
    """
    n = x.shape[0]
    cell_count[:] = 0
    for i in range(n):
        c = _cell_of(y[i], cell_size, cells_y) * cells_x + _cell_of(x[i], cell_size, cells_x)
        cell[i] = c
        cell_count[c] += 1
    total = 0
    for c in range(cell_count.shape[0]):
        cell_start[c] = total
        total += cell_count[c]
    fill = cell_start.copy()
    for i in range(n):
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1


@jit
def permute(order, source, target):
    """target[k] = source[order[k]]: particle data into cell order."""
    for k in range(order.shape[0]):
        target[k] = source[order[k]]


@jit_parallel
def count_pairs_cells(x, y, h2, cell_size, cells_x, cells_y, cell_start, cell_count, counts):
    """counts[i] = number of j != i within h of i, over the 3x3 cells around i (cell-sorted data)."""
    n = x.shape[0]
    for i in prange(n):
        cx = _cell_of(x[i], cell_size, cells_x)
        cy = _cell_of(y[i], cell_size, cells_y)
        found = 0
        for ny in range(max(cy - 1, 0), min(cy + 2, cells_y)):
            for nx in range(max(cx - 1, 0), min(cx + 2, cells_x)):
                c = ny * cells_x + nx
                for j in range(cell_start[c], cell_start[c] + cell_count[c]):
                    dx = x[i] - x[j]
                    dy = y[i] - y[j]
                    if dx * dx + dy * dy < h2 and j != i:
                        found += 1
        counts[i] = found


@jit_parallel
def fill_pairs_cells(x, y, h2, cell_size, cells_x, cells_y, cell_start, cell_count, offsets, neighbours):
    """Write the neighbours counted by count_pairs_cells into neighbours[offsets[i]:offsets[i+1]]."""
    n = x.shape[0]
    for i in prange(n):
        cx = _cell_of(x[i], cell_size, cells_x)
        cy = _cell_of(y[i], cell_size, cells_y)
        k = offsets[i]
        for ny in range(max(cy - 1, 0), min(cy + 2, cells_y)):
            for nx in range(max(cx - 1, 0), min(cx + 2, cells_x)):
                c = ny * cells_x + nx
                for j in range(cell_start[c], cell_start[c] + cell_count[c]):
                    dx = x[i] - x[j]
                    dy = y[i] - y[j]
                    if dx * dx + dy * dy < h2 and j != i:
                        neighbours[k] = j
                        k += 1


@jit_parallel
def count_pairs_brute(x, y, h2, counts):
    """counts[i] = number of j != i within h of i, testing every j (the essay's O(n^2) search)."""
    n = x.shape[0]
    for i in prange(n):
        found = 0
        xi = x[i]
        yi = y[i]
        for j in range(n):
            dx = xi - x[j]
            dy = yi - y[j]
            if dx * dx + dy * dy < h2:
                found += 1
        counts[i] = found - 1  # i itself is at distance 0 < h


@jit_parallel
def fill_pairs_brute(x, y, h2, offsets, neighbours):
    """Write the neighbours counted by count_pairs_brute, j ascending."""
    n = x.shape[0]
    for i in prange(n):
        k = offsets[i]
        xi = x[i]
        yi = y[i]
        for j in range(n):
            dx = xi - x[j]
            dy = yi - y[j]
            if dx * dx + dy * dy < h2 and j != i:
                neighbours[k] = j
                k += 1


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
    return np.empty(max(capacity, 1), np.int64)
