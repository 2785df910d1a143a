"""Stam's stable fluids on an adaptive, array-encoded quadtree (the essay's section 2.4).

A frame runs, in the essay's order:
  0. add_sources      where the scene has sources (the plume), Stam's add_source
  1. adapt            mark, from the current tree and faces, leaves to split and sibling sets
                      to merge (criterion spread: the essay's density-spread thresholds;
                      activity: where fluid is or moves), grade the marks 2:1 if asked, apply
  2. neighbours       leaves (row-major) and their faces (Samet), rebuilt only if the tree changed
  3-8. diffuse_velocity, project, advect_velocity, reproject, diffuse_density, advect_density,
                      as the Eulerian solver, on leaves
Each face weighs its neighbour by face length / centre distance, so where the leaves are
uniform every stencil is Stam's 5-point one, summed in the same order: a fully refined tree
with adaptation off computes what the uniform solver computes, operation for operation.
"""
from __future__ import annotations

import numpy as np

from ...kernels import quadtree as qt
from ...kernels.boundaries import LID_X, NO_SLIP_Y, PERIODIC, SCALAR, X_COMPONENT, Y_COMPONENT
from ...kernels.sources import add_source, clamp_share, decay
from ...registry import Requirements
from ..base import Solver, core_margin
from ..stam import CarriedScalars, FixedSubsteps
from .multigrid import TreeMultigrid
from .params import QuadtreeParams


class QuadtreeSolver(FixedSubsteps, CarriedScalars, Solver):
    """The tree's fields live in two spaces. Node space, ``fields[rows, capacity]``,
    holds a value per node for split and merge. Position space, ``pf[rows, n^2 + ghosts]``, holds
    leaf ``position`` (row-major) at index position and Stam's ghost cells right after the live
    leaves: every sweep then reads its arrays in order, as on the uniform grid. The solver works
    in position space; adaptation scatters to node space, changes the tree, and gathers back.
    """

    name = "quadtree"
    SCALARS = ("count", "_dirty", "_frames_seen")
    FIELDS = ("d", "u", "v", "d0", "u0", "v0", "sd", "su", "sv")
    """Rows of ``fields``: state, scratch, and source rates (split copies and merge averages
    every row, so a source's integral is kept through any adaptation). The first three are the
    rows adaptation reads (qt.DENSITY, qt.U, qt.V)."""
    PRESSURES = ("p_project", "p_reproject")
    """Rows of the two projections' pressures, kept from frame to frame (warm_start): carried
    through adaptation (a split copies its leaf's, a merge averages four) and checkpoints."""
    SOURCES = {"density_source": ("d", "sd"), "u_source": ("u", "su"), "v_source": ("v", "sv")}
    """scene key -> (field, its rate row)."""

    def __init__(self, fields: dict[str, np.ndarray], params: QuadtreeParams, threads: int = 1,
                 requires: Requirements = Requirements()):
        dtype = self._plan(params, requires)
        fields = dict(fields)
        density = fields.setdefault("density", np.zeros_like(fields["u"]))
        n = self.side = density.shape[0]
        # set_border codes of u and v: Stam's walls, or a lid-driven box (no-slip, sliding top)
        self.bx, self.by = (np.int64(LID_X), np.int64(NO_SLIP_Y)) if requires.lid else \
            (np.int64(PERIODIC), np.int64(PERIODIC)) if requires.periodic else (np.int64(X_COMPONENT), np.int64(Y_COMPONENT))
        self.bd = np.int64(PERIODIC if requires.periodic else SCALAR)  # the scalars' and the pressure's
        # e: the second fluid's dye; sk: the sink's decay rate (carried through adaptation like a source)
        self._warm = self.PRESSURES if params.warm_start else ()  # the rows of the pressures kept, if any
        self.rows = self.FIELDS + (("e", "e0") if requires.two_fluids else ()) + (("sk",) if requires.sinks else ()) \
            + self._warm
        self._max_level = np.int64(64 if params.max_level is None else params.max_level)  # 64: no limit
        self._full_blocks = qt.max_internal_nodes(n)
        # the starting tree: the essay's fully refined one, or (start: active, adapting on activity)
        # refined where the scene's fields are active; the arrays are sized for it and grow with it
        lean = params.start == "active" and params.criterion == "activity" and params.adapt
        marked = self._initially_active(fields, params, requires) if lean else None
        if marked is None:
            blocks = self._full_blocks
        else:
            table = np.zeros((n + 1, n + 1), np.int32)
            table[1:, 1:] = marked.cumsum(axis=0, dtype=np.int32).cumsum(axis=1, dtype=np.int32)
            blocks = qt.count_refinement(np.int64(n), table, self._max_level)
        self.nodes, self.meta, self.free = qt.new_tree(n, self._room(blocks, self._full_blocks))
        self.capacity = self.nodes.shape[0]
        self.fields = np.zeros((len(self.rows), self.capacity), dtype)
        self.position_of = np.zeros(self.capacity, qt.INDEX)
        tree = tuple(qt.Tree(self.nodes, self.meta, self.free))  # _bundle keeps it once the leaves exist
        if marked is None:
            qt.refine_all(tree, self.fields, self._max_level)
        else:
            qt.refine_where(tree, self.fields, self._max_level, table)
        self.leaf_capacity = 0  # _size_leaves allocates position space (pf and the rest) and the coefficient caches
        self._size_leaves(self._room(1 + 3 * int(self.meta[qt.META_BLOCKS]), n * n))
        self.count = 0
        self.border_leaf = np.zeros(4 * n, qt.INDEX)
        # the cell map (lookup: cell-map): the position of the leaf over each finest cell; 1 x 1 and
        # unused for the tree's searches
        self._use_map = params.lookup == "cell-map"
        self._back = None  # MacCormack's backward trace (scratch, sized on first use)
        self.leaf_at = np.zeros((n, n) if self._use_map else (1, 1), qt.INDEX)
        self._bundle()
        self._relisted: int | None = None  # the leaf count an adaptation listed, until the faces follow
        self._multigrid = TreeMultigrid(self, params.cycles, params.tolerance) \
            if params.linear_solver == "multigrid" else None
        self._rebuild()
        if marked is not None and params.balance:
            self._grade()
        for name, key in (("d", "density"), ("u", "u"), ("v", "v")) + ((("e", "dye"),) if requires.two_fluids else ()):
            qt.load_cells(self.nodes, self.leaves, self.count, np.ascontiguousarray(fields[key], np.float64),
                          getattr(self, name))
        if requires.sinks:
            qt.load_cells(self.nodes, self.leaves, self.count, np.ascontiguousarray(fields["density_sink"], np.float64),
                          self.sk)
        self._buoyancy = float(fields.get("buoyancy", 0.0))
        self.sourced = []
        for key, (field, row) in self.SOURCES.items():
            if key in fields and np.any(fields[key]):
                qt.load_cells(self.nodes, self.leaves, self.count, np.ascontiguousarray(fields[key], np.float64),
                              getattr(self, row))
                self.sourced.append((field, row))
        self._set_borders()
        self._keep_rows = np.array([self.rows.index(rate) for _, rate in self.sourced]
                                   + ([self.rows.index("sk")] if requires.sinks else []), np.int64)
        # rows a frame carries to the next (state, live source rates); d0, u0, v0 and e0 are
        # scratch, rewritten before they are read, so adaptation need not move them
        self._carried = np.array([self.rows.index(r) for r in ("d", "u", "v") + (("e",) if requires.two_fluids else ())
                                  + self._warm]
                                 + list(self._keep_rows), np.int64)
        self._half_h = self.ftype(0.5 / n)
        self._half_n = self.ftype(0.5 * n)
        self._dirty = False
        self._frames_seen = 0
        self._rule = tuple(qt.Adaptation(np.int64(qt.ACTIVITY if params.criterion == "activity" else qt.SPREAD),
                                         float(params.coarsen_threshold), float(params.refine_threshold),
                                         float(params.density_tolerance), float(params.velocity_tolerance),
                                         self._max_level, self._keep_rows))

    # -- tree and its arrays ------------------------------------------------------------
    @staticmethod
    def _room(needed: int, full: int) -> int:
        """Room for ``needed`` items and a quarter more (at least 64) to grow into, at most ``full``."""
        return min(full, needed + max(needed // 4, 64))

    @staticmethod
    def _initially_active(fields: dict, params: QuadtreeParams, requires: Requirements) -> np.ndarray:
        """Finest cells where the activity criterion holds on the scene's fields, or beside such a
        cell (mark_adaptation's hot leaves, on the finest grid): the starting tree refines there."""
        density, u, v = (np.abs(fields[key]) for key in ("density", "u", "v"))
        active = density > params.density_tolerance * density.max()
        speed = params.velocity_tolerance * max(u.max(), v.max())
        active |= (u > speed) | (v > speed)
        for key in tuple(QuadtreeSolver.SOURCES) + (("density_sink",) if requires.sinks else ()):
            if key in fields:
                active |= fields[key] != 0
        near = active.copy()
        near[1:] |= active[:-1]
        near[:-1] |= active[1:]
        near[:, 1:] |= active[:, :-1]
        near[:, :-1] |= active[:, 1:]
        return near

    def _grade(self) -> None:
        """Split leaves until face neighbours are within one level (the starting tree, built
        top-down, is not graded; balance_marks then keeps it so)."""
        while True:
            self._delta[:self.count] = 0
            if not qt.balance_marks(self.nodes, self.count, self._geometry, self._faces, self._max_level, self._delta):
                return
            self._reserve()
            _, _, self._relisted = qt.apply_adaptation(self._tree, self.fields, self.leaves, self.count, self._delta,
                                                       self.boxes, self.leaves)
            self._rebuild()

    def _reserve(self) -> None:
        """Room for the tree ``_delta`` asks for, before it is made: its leaves (at most 3 more
        per split) and its child blocks (at most one more per split)."""
        full = self.side * self.side
        if self.leaf_capacity == full and self.capacity == 1 + 4 * self._full_blocks:
            return
        splits = int(np.count_nonzero(self._delta[:self.count] == 1))
        if splits:
            self._size_leaves(self._room(self.count + 3 * splits, full))
            self._size_nodes(self._room(int(self.meta[qt.META_BLOCKS]) + splits, self._full_blocks))

    def _size_leaves(self, leaves: int) -> None:
        """Grow the position-space arrays to hold ``leaves`` leaves, keeping their contents. A tree
        of L leaves has at most 6L + 4n faces (leaves touch as the countries of a planar map,
        at most 3L pairs, and the 4n border cells), and no tree more than the finest's 4n^2."""
        if leaves <= self.leaf_capacity:
            return
        n = self.side
        faces = min(6 * leaves + 4 * n + 16, 4 * n * n + 4 * n + 16)
        dtype = self.ftype
        shapes = {"pf": ((len(self.rows), leaves + 4 * n + 4), dtype, 1), "leaves": ((leaves,), qt.INDEX, 0),
                  "offsets": ((leaves + 1,), qt.INDEX, 0), "ids": ((faces,), qt.INDEX, 0),
                  "weight": ((faces,), dtype, 0), "length": ((faces,), dtype, 0), "direction": ((faces,), np.int8, 0),
                  "areas": ((leaves,), dtype, 0), "weight_sums": ((leaves,), dtype, 0),
                  "stencil": ((leaves,), np.int8, 0), "centres": ((2, leaves), dtype, 1),
                  "boxes": ((leaves, 4), np.int64, 0), "_hot": ((leaves,), np.bool_, 0),
                  "_delta": ((leaves,), np.int8, 0)}
        for name, (shape, kind, axis) in shapes.items():
            setattr(self, name, _resized(getattr(self, name, None), shape, kind, axis))
        self.leaf_capacity = leaves
        self._views()
        self._bundle()

    def _size_nodes(self, blocks: int) -> None:
        """Grow the node table (and node-space fields) to ``blocks`` child blocks, keeping every id."""
        if 1 + 4 * blocks <= self.capacity:
            return
        self.nodes, self.free = qt.grown_tree(self.nodes, self.free, blocks)
        self.capacity = self.nodes.shape[0]
        self.fields = _resized(self.fields, (self.fields.shape[0], self.capacity), self.fields.dtype, 1)
        self.position_of = _resized(self.position_of, (self.capacity,), qt.INDEX, 0)
        self._bundle()

    def _bundle(self) -> None:
        """The kernels' argument bundles over the current arrays (rebuilt whenever an array is
        replaced: every growth ends here), as plain tuples of the layout's namedtuples (numba
        types a namedtuple in Python, 1 us a call more). Before __init__ has made the border and
        cell maps, there are none yet."""
        if not hasattr(self, "leaf_at"):
            return
        self._tree = tuple(qt.Tree(self.nodes, self.meta, self.free))  # plain tuples: numba types them in C
        self._geometry = tuple(qt.Leaves(self.leaves, self.position_of, self.boxes, self.centres, self.areas,
                                         self.weight_sums, self.leaf_at, self.border_leaf))
        self._faces = tuple(qt.Faces(self.offsets, self.ids, self.weight, self.length, self.direction, self.stencil))

    def _views(self) -> None:
        """Each field's row of position space by name; the coefficient buffers follow the arrays."""
        for row, name in enumerate(self.rows):
            setattr(self, name, self.pf[row])
        self._coefficients: dict = {}  # coefficient or "pressure" -> (dt, a, c, a1, c1) of the current tree
        self._coefficient_buffers: dict = {}  # the same keys -> (a, c) arrays, reused while the arrays fit

    def _rebuild(self) -> None:
        """Leaves in row-major order (relisted by the adaptation that changed the tree, or
        collected from it), their faces and the border map."""
        if self._relisted is None:
            self.count = qt.collect_leaves(self.nodes, self.leaves)
        else:
            self.count, self._relisted = self._relisted, None
        qt.build_faces[self._use_map](self.nodes, self.count, self.capacity, self._geometry, self._faces)
        self._coefficients = {}
        if self._multigrid is not None:
            self._multigrid.invalidate()

    def _set_borders(self) -> None:
        pressures = tuple((self.bd, getattr(self, name)) for name in self._warm)
        for b, row in ((self.bd, self.d), (self.bx, self.u), (self.by, self.v)) + pressures:
            qt.set_border(b, row, self.side, self.count, self.border_leaf)
        if self.requires.two_fluids:
            qt.set_border(self.bd, self.e, self.side, self.count, self.border_leaf)

    @property
    def _live(self) -> int:
        """Slots in use in position space: the leaves, then 4n border slots and 4 corners."""
        return self.count + 4 * self.side + 4

    def _solve_coefficients(self, coefficient: float, dt: float):
        """(a, c) per leaf for (1 + a sum w) x - a sum w x_f = x0 with a = dt coeff n^2 / area,
        and (a, c) of a finest leaf with four unit faces (the uniform stencil's scalars). Kept
        until the tree or dt changes, in one pair of buffers per coefficient."""
        found = self._coefficients.get(coefficient)
        if found is None or found[0] != dt:
            a, c = self._buffers(coefficient)
            scale = self._scale(coefficient, dt)
            qt.solve_coefficients(self.areas, self.weight_sums, self.count, scale, a, c)
            a1 = scale / 1.0  # the same expressions at area 1, weights 4
            c1 = 1.0 / (1.0 + a1 * 4.0)
            found = self._coefficients[coefficient] = (dt, a[:self.count], c[:self.count], self.ftype(a1), self.ftype(c1))
        return found[1:]

    def _pressure_coefficients(self):
        """The pressure solve's: a = 1, c = 1 / sum w (Stam's a = 1, c = 4 where uniform)."""
        found = self._coefficients.get("pressure")
        if found is None:
            a, c = self._buffers("pressure")
            qt.pressure_coefficients(self.weight_sums, self.count, a, c)
            found = self._coefficients["pressure"] = (None, a[:self.count], c[:self.count], self.ftype(1.0),
                                                      self.ftype(1.0 / 4.0))
        return found[1:]

    def _buffers(self, role):
        found = self._coefficient_buffers.get(role)
        if found is None:
            found = self._coefficient_buffers[role] = (np.empty_like(self.areas), np.empty_like(self.areas))
        return found

    def _solve(self, b, x, rhs, coefficients, coefficient: float | None = None, dt: float = 0.0):
        """One linear solve: multigrid's V-cycles or ``iterations`` Gauss-Seidel sweeps; a
        diffusion's with its ``coefficient`` and ``dt`` (None: the pressure's)."""
        if self._multigrid is not None:
            if coefficient is None:
                self._multigrid.solve(np.int64(b), x, rhs, coefficients, "pressure", None)
            else:
                self._multigrid.solve(np.int64(b), x, rhs, coefficients, (coefficient, dt), self._scale(coefficient, dt))
            return
        a, c, a1, c1 = coefficients
        qt.gauss_seidel_leaves(np.int64(b), x, rhs, a, c, a1, c1, self.params.iterations, self.count, self.side,
                               self._faces, self._geometry)

    def _scale(self, coefficient: float, dt: float) -> float:
        return dt * coefficient * float(self.side) ** 2

    # -- stages -------------------------------------------------------------------------
    def adapt(self, dt: float) -> None:
        """Mark from the current tree and its faces, grade the marks if asked, change the tree
        once; the neighbours stage then rebuilds the faces."""
        p = self.params
        self._frames_seen += 1
        if (self._frames_seen - 1) % p.adapt_every:
            return
        marks = qt.mark_adaptation(self.nodes, self.pf, self.count, self._geometry, self._faces, self._rule, self._hot,
                                   self._delta)
        if marks:
            self._apply_marks(p.balance)

    def _apply_marks(self, balance: bool) -> None:
        """Change the tree as ``_delta`` says (graded 2:1 first if ``balance``): scatter the
        fields to node space, merge and split there; the neighbours stage gathers them back."""
        if balance:
            qt.balance_marks(self.nodes, self.count, self._geometry, self._faces, self._max_level, self._delta)
        self._reserve()
        qt.scatter(self.fields, self.pf, self._carried, self.leaves, self.count)
        # the new leaves overwrite the old list (read only before the kernel writes it); count,
        # faces and position space follow in the neighbours stage, next
        merges, splits, listed = qt.apply_adaptation(self._tree, self.fields, self.leaves, self.count, self._delta,
                                                     self.boxes, self.leaves)
        self._dirty = bool(merges or splits)
        self._relisted = listed if self._dirty else None

    def exercise(self) -> None:
        """Adaptation's kernels (grading, scatter, split/merge, gather) with no mark set: a tiny
        warm-up scene rarely adapts, and a frame that first does would compile them; and the
        tree multigrid's transfers."""
        self._delta[:self.count] = 0
        self._apply_marks(balance=True)
        self._dirty = True
        self.neighbours(0.0)
        if self._multigrid is not None:  # and the multigrid's, which a 4 x 4 tree has no level for
            self._multigrid.exercise()

    def add_sources(self, dt: float) -> None:
        """Stam's add_source per node: every row of a sourced field gains dt * rate (empty and
        border slots have zero rate)."""
        step = self.ftype(dt)
        live = self._live
        for field, rate in self.sourced:
            add_source(getattr(self, field)[:live], getattr(self, rate)[:live], step)

    def sinks(self, dt: float) -> None:
        """Density removed in the sink: d *= max(0, 1 - dt * rate), per leaf."""
        live = self._live
        decay(self.d[:live], self.sk[:live], self.ftype(dt))

    def buoyancy(self, dt: float) -> None:
        """v += dt * buoyancy * d, per leaf (ghost slots are reset by the next set_border)."""
        live = self._live
        add_source(self.v[:live], self.d[:live], self.ftype(dt * self._buoyancy))

    def neighbours(self, dt: float) -> None:
        """Rebuild leaves and faces if the tree changed, and refill the border slots from the
        new leaves along the edge (a merged leaf's ghosts take its mean)."""
        if self._dirty:
            self._rebuild()
            qt.gather(self.pf, self.fields, self._carried, self.leaves, self.count)
            self.pf[:, self.count:self._live] = 0  # the ghost slots moved: no stale values, no stale rates
            self._set_borders()
            self._dirty = False

    def diffuse_velocity(self, dt: float) -> None:
        coefficients = self._solve_coefficients(self.params.viscosity, dt)
        live = self._live
        self.u0[:live] = self.u[:live]
        self.v0[:live] = self.v[:live]
        self._solve(self.bx, self.u0, self.u, coefficients, self.params.viscosity, dt)
        self._solve(self.by, self.v0, self.v, coefficients, self.params.viscosity, dt)

    def _project(self, u, v, p, div, which: int) -> None:
        qt.divergence_leaves(u, v, div, p, self._half_h, self.count, self.side, self._faces, self._geometry)
        if self._warm:  # last frame's pressure of this projection (its walls set by its solve, or
            p = getattr(self, self._warm[which])  # by _set_borders after an adaptation)
        self._solve(self.bd, p, div, self._pressure_coefficients())
        qt.subtract_gradient_leaves(u, v, p, self._half_n, self.bx, self.by, self.count, self.side, self._faces,
                                    self._geometry)

    def project(self, dt: float) -> None:
        if "diffuse_velocity" not in self.names:  # no viscosity: project the velocity itself
            live = self._live
            self.u0[:live] = self.u[:live]
            self.v0[:live] = self.v[:live]
        self._project(self.u0, self.v0, self.u, self.v, 0)

    def advect_velocity(self, dt: float) -> None:
        dt0 = self.ftype(dt * self.side)
        if self.params.advection == "maccormack":  # each component on its own, traced through (u0, v0)
            self._advect(self.bx, self.u, self.u0, self.u0, self.v0, dt0)
            self._advect(self.by, self.v, self.v0, self.u0, self.v0, dt0)
            return
        qt.advect_velocity_leaves[self._use_map](self.u, self.v, self.u0, self.v0, dt0, self.bx, self.by, self.nodes,
                                                 self.count, self.side, self._geometry)

    def _advect(self, b, x, x0, u, v, dt0) -> None:
        """x <- x0 carried along (u, v): Stam's back-trace, then with maccormack the backward trace
        of its result and the limited correction."""
        trace = (self.nodes, self.count, self.side, self._geometry)
        advect = qt.advect_leaves[self._use_map]  # the lookup's variant only (_jit.Variants)
        advect(b, x, x0, u, v, dt0, *trace)
        if self.params.advection == "maccormack":
            if self._back is None or self._back.shape != x.shape:  # the rows grow with the tree (start: active)
                self._back = np.zeros_like(x)
            back = self._back
            advect(b, back, x, u, v, -dt0, *trace)
            qt.maccormack_leaves[self._use_map](b, x, x0, back, u, v, dt0, *trace)

    def reproject(self, dt: float) -> None:
        self._project(self.u, self.v, self.u0, self.v0, 1)

    def _diffuse_scalar(self, x, x0, dt: float) -> None:
        """x0 <- implicit diffusion of x (the density's or the dye's), per leaf."""
        coefficients = self._solve_coefficients(self.params.diffusion, dt)
        live = self._live
        x0[:live] = x[:live]
        self._solve(self.bd, x0, x, coefficients, self.params.diffusion, dt)

    def _advect_scalar(self, x, x0, diffused: bool, dt: float) -> None:
        """x <- x0 carried along (u, v); without a diffusion stage, x itself is carried."""
        if not diffused:
            x0[:self._live] = x[:self._live]
        self._advect(self.bd, x, x0, self.u, self.v, self.ftype(dt * self.side))

    def advect_dye(self, dt: float) -> None:
        """As the uniform grid's: with maccormack the dye is then held within [0, density]."""
        super().advect_dye(dt)
        if self.params.advection == "maccormack":
            clamp_share(self.e[:self._live], self.d[:self._live])

    # -- observation --------------------------------------------------------------------
    def _uniform(self, row: np.ndarray) -> np.ndarray:
        """A leaf field (position space) resampled onto the finest uniform grid (side, side), row = y."""
        if self._use_map:
            return row[:self.count][self.leaf_at]  # the map holds each cell's leaf position
        out = np.empty((self.side, self.side), row.dtype)
        for position, (i0, i1, j0, j1) in enumerate(self.boxes[:self.count]):
            out[j0:j1, i0:i1] = row[position]
        return out

    def diagnostics(self) -> dict[str, float]:
        count = self.count
        area = self.areas[:count].astype(np.float64)
        n2 = float(self.side) ** 2
        d = self.d[:count].astype(np.float64)
        u = self.u[:count].astype(np.float64)
        v = self.v[:count].astype(np.float64)
        div = np.zeros_like(self.u)
        p = np.zeros_like(self.u)
        qt.divergence_leaves(self.u, self.v, div, p, self._half_h, count, self.side, self._faces, self._geometry)
        physical = np.abs(-div[:count].astype(np.float64) * n2 / area)  # rhs = -A h^2 div
        box = self.boxes[:count]  # each leaf's [I0, I1) x [J0, J1), in position order
        low, high = core_margin(self.side), self.side - core_margin(self.side)
        core = (box[:, qt.I0] >= low) & (box[:, qt.I1] <= high) & (box[:, qt.J0] >= low) & (box[:, qt.J1] <= high)
        return {
            "mass": float((area * d).sum() / n2), "max_divergence": float(physical.max()),
            "core_divergence": float(physical[core].max()) if core.any() else 0.0,
            "kinetic_energy": float(0.5 * (area * (u * u + v * v)).sum() / n2),
            "density_min": float(d.min()), "density_max": float(d.max()),
            "max_speed": float(max(np.abs(u).max(), np.abs(v).max())), "leaves": float(count),
        }

    def live_arrays(self) -> list[np.ndarray]:
        return [self.pf[:, :self._live]]  # the live leaves and ghosts; node space and spare capacity hold no fluid

    def mass_inflow(self) -> float | None:
        if not self.requires.density or self.requires.sinks:
            return None
        count = self.count  # split copies a rate, merge averages it: sum(area * rate) is kept
        return float((self.areas[:count].astype(np.float64) * self.sd[:count]).sum()) / float(self.side) ** 2

    def is_finite(self) -> bool:
        return bool(np.isfinite(self.pf[[qt.DENSITY, qt.U, qt.V], :self.count]).all())

    def parcels(self) -> int:
        return self.count

    def state_arrays(self) -> dict[str, np.ndarray]:
        return {"nodes": self.nodes, "meta": self.meta, "free": self.free, "fields": self.fields, "pf": self.pf,
                "leaves": self.leaves, "position_of": self.position_of, "offsets": self.offsets, "ids": self.ids,
                "weight": self.weight, "length": self.length, "direction": self.direction,
                "border_leaf": self.border_leaf, "areas": self.areas, "weight_sums": self.weight_sums, "stencil": self.stencil,
                "centres": self.centres,
                "hot": self._hot, "delta": self._delta, "leaf_at": self.leaf_at,
                "boxes": self.boxes}

    def restore(self, saved: dict[str, np.ndarray]) -> None:
        # the checkpoint's arrays are as large as its tree had grown: take their sizes first
        self._size_leaves(saved["leaves"].shape[0])
        self._size_nodes((saved["nodes"].shape[0] - 1) // 4)
        if self.leaf_capacity != saved["leaves"].shape[0] or self.capacity != saved["nodes"].shape[0]:
            raise ValueError(f"checkpoint arrays hold {saved['leaves'].shape[0]} leaves and "
                             f"{saved['nodes'].shape[0]} nodes; this solver's already hold "
                             f"{self.leaf_capacity} and {self.capacity}")
        super().restore(saved)
        self._relisted = None
        self._coefficients = {}  # per-leaf coefficients follow the restored tree
        if self._multigrid is not None:
            self._multigrid.invalidate()

    def export(self) -> dict[str, np.ndarray]:
        out = {"density": self._uniform(self.d), "u": self._uniform(self.u), "v": self._uniform(self.v),
               "leaves": self.boxes[:self.count].copy()}
        if self.requires.two_fluids:
            out["dye"] = self._uniform(self.e)
        return out


def _resized(old: np.ndarray | None, shape: tuple, dtype, axis: int) -> np.ndarray:
    """A zeroed array of ``shape`` holding ``old``'s values along the first entries of ``axis``."""
    new = np.zeros(shape, dtype)
    if old is not None:
        keep = min(old.shape[axis], shape[axis])
        index = (slice(None),) * axis + (slice(0, keep),)
        new[index] = old[index]
    return new
