"""Multigrid V-cycles on the quadtree's own levels (kernels/quadtree/multigrid.py says how each
level, transfer and residual is defined), orchestrated in Python a level at a time, as the
uniform grid's VCycles is (algorithms/eulerian/factories.py).

The hierarchy is the tree cut at each depth from the deepest leaf's level - 1 up to depth 2
(at most 4 x 4 entries), rebuilt only when the tree changes; its arrays are kept and grown, as
the solver's own are.
"""
from __future__ import annotations

import numpy as np

from ...kernels import quadtree as qt
from ...kernels.boundaries import HOMOGENEOUS
from ...kernels.quadtree import multigrid as tmg
from ..stam import run_cycles

COARSEST_DEPTH = 2
"""The coarsest level: the tree cut at depth 2 (at most 4 x 4 entries, the uniform grid's
coarsest: a fully refined tree then has the uniform multigrid's levels)."""


class Level:
    """One coarse level: the tree cut at a depth, in position space as the solver's leaves are
    (entries, then 4 x ``side`` ghost slots, each a run of wall cells, and 4 corners; the arrays
    have room for the finest level's 4n), with its faces, its solve's unknown and
    right-hand side, and the transfers from the next finer level (held by the finer level:
    ``parent``, ``prolong``, ``carried`` of each of its entries)."""

    def __init__(self):
        self.capacity = 0  # entries the arrays hold (none until size() first makes them)
        self.count = 0
        self.side = 0  # ghost slots a wall: a run of wall cells beside one entry each (coarsen_level)
        self.coefficients: dict = {}  # key -> (a, c) of the current tree, in the key's own buffers
        self._buffers: dict = {}

    def buffers(self, key):
        """(a, c) arrays of one solve's coefficients (a pair per key, reused while they fit)."""
        found = self._buffers.get(key)
        if found is None:
            found = self._buffers[key] = (np.zeros(self.capacity, self.areas.dtype),
                                          np.zeros(self.capacity, self.areas.dtype))
        return found

    def size(self, needed: int, room: int, n: int, dtype, leaf_at, position_of) -> None:
        """Arrays for ``needed`` entries (and as many faces as a tree of them may have, the
        solver's bound), kept while they fit, else made for ``room``."""
        if needed > self.capacity:
            entries = self.capacity = room
            faces = 6 * room + 4 * n + 16
            self.leaves = np.zeros(entries, qt.INDEX)
            self.boxes = np.zeros((entries, 4), np.int64)
            self.centres = np.zeros((2, entries), dtype)
            self.areas = np.zeros(entries, dtype)
            self.weight_sums = np.zeros(entries, dtype)
            self.offsets = np.zeros(entries + 1, qt.INDEX)
            self.ids = np.zeros(faces, qt.INDEX)
            self.weight = np.zeros(faces, dtype)
            self.length = np.zeros(faces, dtype)
            self.direction = np.zeros(faces, np.int8)
            self.stencil = np.zeros(entries, np.int8)
            self.x = np.zeros(entries + 4 * n + 4, dtype)
            self.rhs = np.zeros(entries + 4 * n + 4, dtype)
            self._buffers = {}
            self.border_leaf = np.zeros(4 * n, qt.INDEX)
            self.first = np.zeros(4 * n, qt.INDEX)  # each ghost slot's first wall cell
        self.geometry = tuple(qt.Leaves(self.leaves, position_of, self.boxes, self.centres, self.areas,
                                        self.weight_sums, leaf_at, self.border_leaf))
        self.faces = tuple(qt.Faces(self.offsets, self.ids, self.weight, self.length, self.direction, self.stencil))
        self.coefficients = {}


class TreeMultigrid:
    """``cycles`` V(PRE, POST)-cycles per solve on the current tree, stopping early once the
    largest residual is at most ``tolerance`` times the largest right-hand side (None: never).
    ``solver`` is the QuadtreeSolver whose leaves are the finest level."""

    PRE, POST, COARSEST = 2, 2, 30
    """Gauss-Seidel sweeps before and after each coarse correction, and on the coarsest level
    (kernels/multigrid's V(2,2) and its coarsest solve)."""

    def __init__(self, solver, cycles: int, tolerance: float | None):
        self.solver, self.cycles, self.tolerance = solver, int(cycles), tolerance
        self.coarsest = COARSEST_DEPTH
        self.levels: list[Level] = []
        self.depths = 0  # coarse levels in use
        self.stale = True
        self._transfers: list[tuple] = []  # per finer level: (parent, prolong, carried)
        self._positions = (np.zeros(0, qt.INDEX), np.zeros(0, qt.INDEX))
        n = solver.side  # the finest level's ghost slots: one a wall cell
        self._finest_first = np.tile(np.arange(n, dtype=qt.INDEX), 4)
        self._periodic = bool(solver.requires.periodic)
        self.last_residuals: list[float] = []  # the largest residual before each cycle and after the last

    def invalidate(self) -> None:
        """The tree changed: rebuild the hierarchy before the next solve."""
        self.stale = True

    def _build(self) -> None:
        s = self.solver
        n, dtype = s.side, s.ftype
        capacity = s.capacity
        if self._positions[0].shape[0] < capacity:
            self._positions = (np.zeros(capacity, qt.INDEX), np.zeros(capacity, qt.INDEX))
        deepest = int(tmg.deepest_level(s.nodes, s.leaves, np.int64(s.count)))
        depths = list(range(deepest - 1, self.coarsest - 1, -1))
        while len(self.levels) < len(depths):
            self.levels.append(Level())
        while len(self._transfers) < len(depths):
            self._transfers.append((np.zeros(0, qt.INDEX), np.zeros((0, 4), qt.INDEX), np.zeros(0, np.bool_)))
        fine_count, fine_geometry, fine_faces = s.count, s._geometry, s._faces
        fine_side, fine_first = n, self._finest_first
        for index, depth in enumerate(depths):
            level = self.levels[index]
            # room to grow into, as the solver's arrays have (a cut has no more entries than the finer level)
            room = s._room(fine_count, n * n)
            level.size(fine_count, room, n, dtype, s.leaf_at, self._positions[index % 2])
            parent, prolong, carried = self._transfers[index]
            if parent.shape[0] < fine_count:
                parent, prolong, carried = (np.zeros(room, qt.INDEX), np.zeros((room, 4), qt.INDEX),
                                            np.zeros(room, np.bool_))
                self._transfers[index] = (parent, prolong, carried)
            level.count, _, level.side = tmg.coarsen_level(
                s.nodes, np.int64(depth), np.int64(fine_count), fine_geometry, fine_faces, np.int64(fine_side),
                fine_first, self._periodic, level.geometry, level.faces, level.first, parent, prolong, carried)
            fine_count, fine_geometry, fine_faces = level.count, level.geometry, level.faces
            fine_side, fine_first = level.side, level.first
        self.depths = len(depths)
        self.stale = False

    def exercise(self) -> None:
        """Compile the hierarchy's kernels on this (warm-up) tree, which may be too small to have
        a coarse level: built down to depth 1 for one pressure and one diffusion solve on scratch
        arrays, then marked stale for the real tree."""
        s = self.solver
        tolerance, self.tolerance = self.tolerance, None  # a zero right-hand side would stop before a cycle
        self.coarsest, self.stale = 1, True
        x, rhs = np.zeros_like(s.u), np.zeros_like(s.u)
        pressure = s._pressure_coefficients()
        self.solve(s.bd, x, rhs, pressure, ("exercise", "pressure"), None)
        self.solve(s.bx, x, rhs, s._solve_coefficients(1.0, 1.0), ("exercise", 1.0), s._scale(1.0, 1.0))
        if tolerance is not None:
            tmg.residual_leaves(0.0, x, rhs, pressure[0], np.int64(s.count), s._faces)
        self.coarsest, self.stale, self.tolerance = COARSEST_DEPTH, True, tolerance

    def _coefficients(self, level: Level, key, scale: float | None):
        """(a, c) of a coarse level for a solve (``scale`` = dt coeff n^2, None: the pressure)."""
        found = level.coefficients.get(key)
        if found is None:
            a, c = level.buffers(key)
            if scale is None:
                qt.pressure_coefficients(level.weight_sums, np.int64(level.count), a, c)
            else:
                qt.solve_coefficients(level.areas, level.weight_sums, np.int64(level.count), float(scale), a, c)
            found = level.coefficients[key] = (a[:level.count], c[:level.count])
        return found

    def solve(self, b, x, rhs, coefficients, key, scale: float | None) -> None:
        """Solve on the finest level (the solver's leaves: x, rhs in position space, its (a, c,
        a1, c1)); ``key`` names the coefficients (they change with the tree and dt), ``scale``
        is dt coeff n^2 for a diffusion solve, None for the pressure."""
        if self.stale:
            self._build()
        s = self.solver
        k = 0.0 if scale is None else 1.0
        count = s.count
        limit = None if self.tolerance is None else self.tolerance * float(np.abs(rhs[:count]).max())
        self.last_residuals = run_cycles(
            self.cycles, limit, lambda: self._vcycle(np.int64(b), x, rhs, coefficients, k, key, scale, -1),
            lambda: tmg.residual_leaves(k, x, rhs, coefficients[0], np.int64(count), s._faces))

    def _vcycle(self, b, x, rhs, coefficients, k, key, scale, index: int) -> None:
        """One V-cycle on level ``index`` (-1: the finest, the solver's leaves)."""
        s = self.solver
        if index < 0:
            count, faces, geometry, areas, n = s.count, s._faces, s._geometry, s.areas, s.side
        else:
            level = self.levels[index]
            count, faces, geometry, areas, n = level.count, level.faces, level.geometry, level.areas, level.side
        a, c, a1, c1 = coefficients
        iterations = self.COARSEST if index + 1 == self.depths else self.PRE
        qt.gauss_seidel_leaves(b, x, rhs, a, c, a1, c1, iterations, count, n, faces, geometry)
        if index + 1 == self.depths:
            return
        coarse = self.levels[index + 1]
        parent, prolong, carried = self._transfers[index + 1]
        correction = np.int64(HOMOGENEOUS[int(b)])
        tmg.restrict_leaves(k, x, rhs, a, np.int64(count), faces, areas, parent, np.int64(coarse.count), coarse.areas,
                            coarse.rhs, coarse.x, np.int64(coarse.side))
        ca, cc = self._coefficients(coarse, key, scale)
        self._vcycle(correction, coarse.x, coarse.rhs, (ca, cc, a1, c1), k, key, scale, index + 1)
        tmg.prolong_leaves(b, coarse.x, x, np.int64(count), prolong, carried, np.int64(n), geometry[qt.L_BORDER_LEAF])
        qt.gauss_seidel_leaves(b, x, rhs, a, c, a1, c1, self.POST, count, n, faces, geometry)
