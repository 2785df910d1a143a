"""The quadtree with block leaves (``solver.block`` b > 1; issue 27, item 4).

Each leaf holds b x b cells and a ghost ring (kernels/quadtree/blocks.py), so a frame runs the
uniform grid's five-point stencils inside blocks and pays the tree's indirection once a block
side, not once a cell. The tree is the cell-leaf quadtree of the (n / b)^2 grid of blocks, a
``QuadtreeSolver`` kept inside (``tree``): its nodes, leaves, cell map and adaptation are used as
they are; its own fields hold, per leaf, what adaptation reads: the block's largest |d|, |u|, |v|,
refreshed before each marking, and the source rates' largest, loaded once and carried by the
tree's own splits (copies) and merges (means), as the cell-leaf tree carries its rates.

A frame, in the essay's order, as the cell-leaf tree's: sources, adapt (mark on the blocks'
summaries, split and merge the tree of blocks), neighbours (the tree's rebuild; each carried
row's blocks resampled into the new tree: a surviving leaf copies its block, a split one
injects its parent's cells, a merged one averages its children's), then Stam's stages on blocks.

Linear solves: ``gauss-seidel``: ``iterations`` sweeps, each refilling the ghosts and sweeping
every block; ``multigrid``: V(2,2)-cycles on the tree's own levels, as the cell-leaf tree's, but
each level's entries blocks of b x b cells: the tree cut at each depth from the deepest leaf's
level - 1 to the root, a parent's block holding its four children's 2 x 2 groups (restriction)
and giving them its cells bilinearly (prolongation), a leaf on both levels its own; the root's one
block then halves its cells down to 4 x 4, where 30 sweeps solve.
"""
from __future__ import annotations

import numpy as np

from ...kernels import quadtree as qt
from ...kernels.boundaries import HOMOGENEOUS, LID_X, NO_SLIP_Y, PERIODIC, SCALAR, X_COMPONENT, Y_COMPONENT
from ...kernels.quadtree import blocks as kb
from ...kernels.sources import add_source, clamp_share, decay
from ...registry import Requirements
from ..base import Solver, core_margin
from ..stam import CarriedScalars, FixedSubsteps, run_cycles
from .params import QuadtreeParams
from .solver import QuadtreeSolver


def block_max(field: np.ndarray, b: int) -> np.ndarray:
    """The largest |value| over each b x b block of a finest-grid field (row = y)."""
    n = field.shape[0]
    return np.abs(np.asarray(field, np.float64)).reshape(n // b, b, n // b, b).max(axis=(1, 3))


class CutLevel:
    """One coarse multigrid level of block leaves: the tree cut at a depth (kernels' block_cut), its
    entries' node ids, boxes, cell map and links, its solve's unknown and right-hand side, and
    the finer level's transfer maps (``parent``, ``carried`` of each finer entry)."""

    def __init__(self):
        self.capacity = 0
        self.count = 0

    def size(self, needed: int, m: int, b: int, dtype) -> None:
        """Arrays for ``needed`` entries (no cut has more than the finer level), kept while they fit."""
        if needed > self.capacity:
            self.capacity = needed
            self.nodes = np.zeros(needed, qt.INDEX)
            self.boxes = np.zeros((needed, 4), np.int64)
            self.links = np.zeros((needed, 5), qt.INDEX)
            self.parent = np.zeros(needed, qt.INDEX)
            self.carried = np.zeros(needed, np.bool_)
            self.x = np.zeros((needed, b + 2, b + 2), dtype)
            self.rhs = np.zeros((needed, b + 2, b + 2), dtype)
        if not hasattr(self, "leaf_at"):
            self.leaf_at = np.zeros((m, m), qt.INDEX)


class BlockTreeSolver(FixedSubsteps, CarriedScalars, Solver):
    """Stam's stable fluids on a quadtree whose leaves are b x b blocks of cells (module docstring).
    ``cells[row, position, b + 2, b + 2]`` holds every row's blocks in the tree's leaf order."""

    name = "quadtree"
    SCALARS = ("_frames_seen",)
    FIELDS = ("d", "u", "v", "d0", "u0", "v0", "sd", "su", "sv", "back")
    SOURCES = {"density_source": ("d", "sd"), "u_source": ("u", "su"), "v_source": ("v", "sv")}
    PRESSURES = ("p_project", "p_reproject")
    _ROOT_PARENT, _ROOT_CARRIED = np.zeros(1, qt.INDEX), np.zeros(1, np.bool_)
    """The root's halving as a cut transfer: one entry, its own parent, not carried."""
    PRE, POST, COARSEST = 2, 2, 30
    """Gauss-Seidel sweeps before and after each coarse correction, and on the coarsest level
    (the uniform grid's V(2,2) and its coarsest solve)."""

    def __init__(self, fields: dict[str, np.ndarray], params: QuadtreeParams, threads: int = 1,
                 requires: Requirements = Requirements()):
        dtype = self._plan(params, requires)
        fields = dict(fields)
        fields.setdefault("density", np.zeros_like(fields["u"]))
        b = self.block = int(params.block)
        n = self.side = fields["density"].shape[0]
        m = self.m = n // b
        self.bx, self.by = (np.int64(LID_X), np.int64(NO_SLIP_Y)) if requires.lid else \
            (np.int64(PERIODIC), np.int64(PERIODIC)) if requires.periodic else (np.int64(X_COMPONENT), np.int64(Y_COMPONENT))
        self.bd = np.int64(PERIODIC if requires.periodic else SCALAR)
        self._periodic = bool(requires.periodic)
        # the tree of blocks, over each block's largest values (what its adaptation reads)
        summary = {key: block_max(value, b) for key, value in fields.items()
                   if isinstance(value, np.ndarray) and value.shape == (n, n)}
        summary.update({key: value for key, value in fields.items() if key not in summary})
        # the tree runs no solve of its own: no multigrid hierarchy, no pressure rows
        self.tree = QuadtreeSolver(summary, params.model_copy(update={"block": 1, "linear_solver": "gauss-seidel",
                                                                      "warm_start": False}), threads, requires)
        self._warm = self.PRESSURES if params.warm_start else ()
        self.rows = self.FIELDS + (("e", "e0") if requires.two_fluids else ()) + (("sk",) if requires.sinks else ()) \
            + self._warm + (("low", "high") if params.advection == "maccormack" else ())
        self.sourced = [(field, rate) for key, (field, rate) in self.SOURCES.items()
                        if key in fields and np.any(fields[key])]
        carried = ["d", "u", "v"] + (["e"] if requires.two_fluids else []) + list(self._warm) \
            + [rate for _, rate in self.sourced] + (["sk"] if requires.sinks else [])
        self._carried = np.array([self.rows.index(r) for r in carried], np.int64)
        self.cells = np.zeros((len(self.rows), self.tree.leaf_capacity, b + 2, b + 2), dtype)
        self._spare: np.ndarray | None = None  # the other buffer a resample writes into
        self._views()
        t = self.tree
        loads = [("d", "density"), ("u", "u"), ("v", "v")] + ([("e", "dye")] if requires.two_fluids else []) \
            + [(rate, key) for key, (field, rate) in self.SOURCES.items() if (field, rate) in self.sourced] \
            + ([("sk", "density_sink")] if requires.sinks else [])
        for row, key in loads:
            kb.load_blocks(np.ascontiguousarray(fields[key], np.float64), np.int64(t.count), t.boxes, np.int64(b),
                           getattr(self, row))
        self._buoyancy = float(fields.get("buoyancy", 0.0))
        self._links()
        self._levels: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # bk -> (x, rhs) of the root's halved levels
        self._root_plans: dict[int, tuple] = {}  # bk < b -> the root block's ghost plan (_root_plan)
        self._cuts: list[CutLevel] = []  # the multigrid's coarse levels (_build_cuts)
        self._depths = 0
        self._stale = True
        self._node_positions: np.ndarray | None = None
        self._multigrid = params.linear_solver == "multigrid"
        self._frames_seen = 0
        self._old: tuple | None = None  # the tree before an adaptation, until the blocks follow
        self.last_residuals: list[float] = []

    # -- arrays ---------------------------------------------------------------------------
    def _views(self) -> None:
        for row, name in enumerate(self.rows):
            setattr(self, name, self.cells[row])

    def _fit(self) -> None:
        """The blocks' arrays as large as the tree's leaf arrays (they grow together)."""
        capacity = self.tree.leaf_capacity
        if self.cells.shape[1] < capacity:
            grown = np.zeros(self.cells.shape[:1] + (capacity,) + self.cells.shape[2:], self.cells.dtype)
            grown[:, :self.cells.shape[1]] = self.cells
            self.cells = grown
            self._spare = None
            self._views()

    def _links(self) -> None:
        t = self.tree
        if getattr(self, "_links_array", None) is None or self._links_array.shape[0] < t.leaf_capacity:
            self._links_array = np.zeros((t.leaf_capacity, 5), qt.INDEX)
        kb.block_links(np.int64(t.count), t.boxes, t.leaf_at, np.int64(self.m), self._periodic, self._links_array)
        if getattr(self, "_frame", None) is None or self._frame.shape[0] < t.leaf_capacity:
            self._frame = np.zeros((t.leaf_capacity, 4), self.cells.dtype)
        kb.block_frames(np.int64(t.count), t.boxes, np.int64(self.block), self._frame)
        plan = kb.ghost_plan(np.int64(t.count), t.boxes, t.leaf_at, self._links_array, np.int64(self.m),
                             np.int64(self.block), self._periodic, self.cells)
        self._where = (np.int64(t.count), t.boxes, t.leaf_at, self._links_array, np.int64(self.m), plan)

    def _level(self, bk: int) -> tuple[np.ndarray, np.ndarray]:
        found = self._levels.get(bk)
        if found is None or found[0].shape[0] < self.tree.leaf_capacity:
            shape = (self.tree.leaf_capacity, bk + 2, bk + 2)
            found = self._levels[bk] = (np.zeros(shape, self.cells.dtype), np.zeros(shape, self.cells.dtype))
        return found

    # -- adaptation -----------------------------------------------------------------------
    def adapt(self, dt: float) -> None:
        """Mark the tree of blocks from each block's largest values; split and merge it once
        (the neighbours stage then resamples the blocks)."""
        t, p = self.tree, self.params
        self._frames_seen += 1
        if (self._frames_seen - 1) % p.adapt_every:
            return
        count, b = np.int64(t.count), np.int64(self.block)
        for mine, theirs in (("d", "d"), ("u", "u"), ("v", "v")):
            kb.block_summary(getattr(self, mine), count, b, getattr(t, theirs))
        marks = qt.mark_adaptation(t.nodes, t.pf, t.count, t._geometry, t._faces, t._rule, t._hot, t._delta)
        if marks:
            self._snapshot()
            t._apply_marks(p.balance)

    def _snapshot(self) -> None:
        """The tree's boxes, cell map and links as they are, for the resample after it changes."""
        t = self.tree
        self._old = (t.boxes[:t.count].copy(), t.leaf_at.copy(), self._links_array[:t.count].copy())

    def neighbours(self, dt: float) -> None:
        """After a change of the tree: its leaves and faces rebuilt, each carried row's blocks
        resampled into the new leaves, the same-size links refound."""
        t = self.tree
        if not t._dirty:
            self._old = None
            return
        t.neighbours(dt)
        self._fit()
        old_boxes, old_leaf_at, old_links = self._old
        self._old = None
        if self._spare is None or self._spare.shape != self.cells.shape:
            self._spare = np.zeros_like(self.cells)
        kb.block_resample(self.cells, self._spare, self._carried, np.int64(t.count), t.boxes, old_boxes, old_leaf_at,
                          old_links, np.int64(self.block))
        self.cells, self._spare = self._spare, self.cells
        self._views()
        self._links()
        self._stale = True

    def exercise(self) -> None:
        """The tree's adaptation and multigrid kernels, and the blocks' resample (onto the same
        tree), for a warm-up scene that never adapts."""
        self.tree.exercise()
        self._snapshot()
        self.tree._dirty = True
        self.neighbours(0.0)

    # -- sources --------------------------------------------------------------------------
    def _flat(self, row: np.ndarray) -> np.ndarray:
        return row[:self.tree.count].reshape(-1)

    def add_sources(self, dt: float) -> None:
        step = self.ftype(dt)
        for field, rate in self.sourced:
            add_source(self._flat(getattr(self, field)), self._flat(getattr(self, rate)), step)

    def sinks(self, dt: float) -> None:
        decay(self._flat(self.d), self._flat(self.sk), self.ftype(dt))

    def buoyancy(self, dt: float) -> None:
        add_source(self._flat(self.v), self._flat(self.d), self.ftype(dt * self._buoyancy))

    # -- solves ---------------------------------------------------------------------------
    def _copy(self, target: np.ndarray, source: np.ndarray) -> None:
        count = self.tree.count
        target[:count] = source[:count]

    def _solve(self, code, x, rhs, coefficient: float | None = None, dt: float = 0.0) -> None:
        """One linear solve of diagonal x - a sum(neighbours) = rhs on the blocks: multigrid's
        V-cycles or ``iterations`` block Gauss-Seidel sweeps (``coefficient`` None: the pressure)."""
        b = self.block
        pressure, scale = coefficient is None, self._scale(coefficient, dt, b)
        where = self._where
        if not self._multigrid:
            kb.block_sweeps(np.int64(code), x, rhs, *where, np.int64(b), pressure, scale, np.int64(self.params.iterations))
            return
        tolerance = self.params.tolerance
        limit = None if tolerance is None else tolerance * float(np.abs(rhs[:self.tree.count]).max())
        if self._stale:
            self._build_cuts()
        self.last_residuals = run_cycles(
            self.params.cycles, limit, lambda: self._vcycle(int(code), x, rhs, -1, coefficient, dt),
            lambda: kb.block_residual(np.int64(code), x, rhs, *where, np.int64(b), pressure, scale))

    def _scale(self, coefficient: float | None, dt: float, bk: int) -> float:
        """dt coeff (m bk)^2: a diffusion's a = scale / width^2 at a level of bk cells a block side
        (0 for the pressure, whose a is 1)."""
        return 0.0 if coefficient is None else dt * coefficient * float(self.m * bk) ** 2

    def _build_cuts(self) -> None:
        """The multigrid's coarse levels: the tree of blocks cut at each depth from the deepest
        leaf's level - 1 to the root (block_cut), each entry a block of b x b cells."""
        t, b, m = self.tree, self.block, self.m
        deepest = int(kb.deepest(t.nodes, t.leaves, np.int64(t.count)))
        fine_nodes, fine_count = t.leaves, t.count
        if self._node_positions is None or self._node_positions.shape[0] < t.capacity:
            self._node_positions = np.zeros(t.capacity, qt.INDEX)
        while len(self._cuts) < deepest:
            self._cuts.append(CutLevel())
        for index, depth in enumerate(range(deepest - 1, -1, -1)):
            level = self._cuts[index]
            level.size(fine_count, m, b, self.cells.dtype)
            level.count = int(kb.block_cut(t.nodes, np.int64(depth), fine_nodes, np.int64(fine_count), level.nodes,
                                           level.boxes, level.leaf_at, self._node_positions, level.parent,
                                           level.carried))
            kb.block_links(np.int64(level.count), level.boxes, level.leaf_at, np.int64(m), self._periodic, level.links)
            plan = kb.ghost_plan(np.int64(level.count), level.boxes, level.leaf_at, level.links, np.int64(m),
                                 np.int64(b), self._periodic, self.cells)
            level.where = (np.int64(level.count), level.boxes, level.leaf_at, level.links, np.int64(m), plan)
            fine_nodes, fine_count = level.nodes, level.count
        self._depths = deepest
        self._stale = False

    def _vcycle(self, code: int, x, rhs, index: int, coefficient, dt: float) -> None:
        """One V-cycle from the cut ``index`` (-1: the leaves): PRE sweeps, the residual to the next
        cut, its correction, POST sweeps; the root's one block halves its cells instead."""
        if index + 1 == self._depths:  # the root, one block
            where = self._where if index < 0 else self._cuts[index].where
            self._halving(code, x, rhs, where, self.block, coefficient, dt)
            return
        pressure, scale = coefficient is None, self._scale(coefficient, dt, self.block)
        b64 = np.int64(self.block)
        where = self._where if index < 0 else self._cuts[index].where
        count, boxes = where[0], where[1]
        kb.block_sweeps(np.int64(code), x, rhs, *where, b64, pressure, scale, np.int64(self.PRE))
        coarse = self._cuts[index + 1]
        parent, carried = (coarse.parent, coarse.carried)  # the finer level's maps, held by the coarse level
        kb.cut_restrict(np.int64(code), x, rhs, *where, b64, pressure, scale, parent, carried, coarse.boxes,
                        coarse.rhs, coarse.x)
        correction = HOMOGENEOUS[code]
        self._vcycle(correction, coarse.x, coarse.rhs, index + 1, coefficient, dt)
        kb.cut_prolong(np.int64(correction), coarse.x, x, count, boxes, parent, carried, *coarse.where, b64, b64)
        kb.block_sweeps(np.int64(code), x, rhs, *where, b64, pressure, scale, np.int64(self.POST))

    def _root_plan(self, where, bk: int):
        """The root block's ghost plan at bk cells a side: the root is always the whole box, so
        its plan at each halved size is made once (a periodic box's corners wrap onto the root
        itself; a walled one has none to plan)."""
        found = self._root_plans.get(bk)
        if found is None:
            found = self._root_plans[bk] = kb.ghost_plan(np.int64(1), where[1], where[2], where[3], where[4],
                                                         np.int64(bk), self._periodic, self.cells)
        return found

    def _halving(self, code: int, x, rhs, where, bk: int, coefficient, dt: float) -> None:
        """The coarsest cut's V-cycle (the root: one block): its cells halved, bk, bk/2, ... down to
        4 x 4 (or the block's own 2 x 2), where COARSEST sweeps solve (the uniform grid's coarsest)."""
        pressure, scale = coefficient is None, self._scale(coefficient, dt, bk)
        bk64 = np.int64(bk)
        if bk != self.block:  # the level's plan is the root's at b: each halved size has its own
            where = where[:5] + (self._root_plan(where, bk),)
        if bk <= 4:
            kb.block_sweeps(np.int64(code), x, rhs, *where, bk64, pressure, scale, np.int64(self.COARSEST))
            return
        kb.block_sweeps(np.int64(code), x, rhs, *where, bk64, pressure, scale, np.int64(self.PRE))
        half = bk // 2
        cx, crhs = self._level(half)
        count, boxes = where[0], where[1]  # one entry, its own parent (the cut transfers' root case)
        kb.cut_restrict(np.int64(code), x, rhs, *where, bk64, pressure, scale, self._ROOT_PARENT, self._ROOT_CARRIED,
                        boxes, crhs, cx)
        correction = HOMOGENEOUS[code]
        self._halving(correction, cx, crhs, where, half, coefficient, dt)
        kb.cut_prolong(np.int64(correction), cx, x, count, boxes, self._ROOT_PARENT, self._ROOT_CARRIED,
                       *where[:5], self._root_plan(where, half), np.int64(half), bk64)
        kb.block_sweeps(np.int64(code), x, rhs, *where, bk64, pressure, scale, np.int64(self.POST))

    # -- stages ---------------------------------------------------------------------------
    def diffuse_velocity(self, dt: float) -> None:
        self._copy(self.u0, self.u)
        self._copy(self.v0, self.v)
        self._solve(self.bx, self.u0, self.u, self.params.viscosity, dt)
        self._solve(self.by, self.v0, self.v, self.params.viscosity, dt)

    def _edges(self, code, x) -> None:
        """x's ghost edges (what the five-point stencils read): same-size copies, walls, the plan's."""
        count, _, _, links, _, plan = self._where
        kb._fill_edges(code, x, count, links, np.int64(self.block))
        kb._planned_value(x, plan)

    def _ghosts(self, code, x) -> None:
        """x's whole ghost ring, corners included (what bilinear sampling reads)."""
        self._edges(code, x)
        count, boxes, _, _, m64, _ = self._where
        kb._fill_corners(code, x, count, boxes, m64, np.int64(self.block))

    def _divergence(self, u, v, div, p) -> None:
        self._edges(self.bx, u)
        self._edges(self.by, v)
        kb.block_divergence(u, v, div, p, self._where[0], self._where[1], np.int64(self.block), 1.0 / self.side)

    def _project(self, u, v, p, div, which: int) -> None:
        self._divergence(u, v, div, p)
        if self._warm:
            p = getattr(self, self._warm[which])
        self._solve(self.bd, p, div)
        self._edges(self.bd, p)
        kb.block_gradient(u, v, p, self._where[0], self._where[1], np.int64(self.block), np.int64(self.side))

    def project(self, dt: float) -> None:
        if "diffuse_velocity" not in self.names:
            self._copy(self.u0, self.u)
            self._copy(self.v0, self.v)
        self._project(self.u0, self.v0, self.u, self.v, 0)

    def reproject(self, dt: float) -> None:
        self._project(self.u, self.v, self.u0, self.v0, 1)

    def _advect(self, code, x, x0, u, v, dt: float) -> None:
        """x = x0 carried along (u, v): Stam's back-trace, or MacCormack's forward and backward
        traces and its limited correction (kernels called one by one: a kernel calling the
        others compiles their code again)."""
        dt0 = self.ftype(dt * self.side)
        count, b, n, periodic = self._where[0], np.int64(self.block), np.int64(self.side), bool(code == PERIODIC)
        leaf_at = self._where[2]
        self._ghosts(code, x0)
        if self.params.advection != "maccormack":
            kb._advect_cells(x, x0, u, v, dt0, count, self._frame, leaf_at, b, n, periodic, False, x, x)
            return
        kb._advect_cells(x, x0, u, v, dt0, count, self._frame, leaf_at, b, n, periodic, True, self.low, self.high)
        self._ghosts(code, x)
        kb._advect_cells(self.back, x, u, v, -dt0, count, self._frame, leaf_at, b, n, periodic, False, x, x)
        kb.maccormack_correct(x, x0, self.back, self.low, self.high, count, b)

    def advect_velocity(self, dt: float) -> None:
        self._advect(self.bx, self.u, self.u0, self.u0, self.v0, dt)
        self._advect(self.by, self.v, self.v0, self.u0, self.v0, dt)

    def _diffuse_scalar(self, x, x0, dt: float) -> None:
        self._copy(x0, x)
        self._solve(self.bd, x0, x, self.params.diffusion, dt)

    def _advect_scalar(self, x, x0, diffused: bool, dt: float) -> None:
        if not diffused:
            self._copy(x0, x)
        self._advect(self.bd, x, x0, self.u, self.v, dt)

    def advect_dye(self, dt: float) -> None:
        super().advect_dye(dt)
        if self.params.advection == "maccormack":
            clamp_share(self._flat(self.e), self._flat(self.d))

    # -- observation ----------------------------------------------------------------------
    def _widths(self) -> np.ndarray:
        """Each leaf's cell width in finest cells."""
        box = self.tree.boxes[:self.tree.count]
        return (box[:, qt.I1] - box[:, qt.I0]).astype(np.int64)

    def _inner(self, row: np.ndarray) -> np.ndarray:
        return row[:self.tree.count, 1:-1, 1:-1].astype(np.float64)

    def _uniform(self, row: np.ndarray) -> np.ndarray:
        """A block field resampled onto the finest uniform grid (side, side), row = y."""
        b, out = self.block, np.empty((self.side, self.side), row.dtype)
        box = self.tree.boxes[:self.tree.count]
        widths = self._widths()
        for width in np.unique(widths):
            chosen = np.flatnonzero(widths == width)
            values = row[chosen, 1:-1, 1:-1].repeat(width, axis=1).repeat(width, axis=2)
            span = np.arange(b * width)
            rows = (box[chosen, qt.J0] * b)[:, None, None] + span[None, :, None]
            cols = (box[chosen, qt.I0] * b)[:, None, None] + span[None, None, :]
            out[rows, cols] = values
        return out

    def diagnostics(self) -> dict[str, float]:
        count = self.tree.count
        h = self._widths().astype(np.float64) / self.side
        area = (h * h)[:, None, None]
        d, u, v = self._inner(self.d), self._inner(self.u), self._inner(self.v)
        div, p = self.d0, self.v0  # scratch, rewritten before a frame reads them
        self._divergence(self.u, self.v, div, p)
        physical = np.abs(self._inner(div)) / area
        b, box = self.block, self.tree.boxes[:count]
        low, high = core_margin(self.side), self.side - core_margin(self.side)
        core = (box[:, qt.I0] * b >= low) & (box[:, qt.I1] * b <= high) & (box[:, qt.J0] * b >= low) \
            & (box[:, qt.J1] * b <= high)
        return {
            "mass": float((area * d).sum()), "max_divergence": float(physical.max()),
            "core_divergence": float(physical[core].max()) if core.any() else 0.0,
            "kinetic_energy": float(0.5 * (area * (u * u + v * v)).sum()),
            "density_min": float(d.min()), "density_max": float(d.max()),
            "max_speed": float(max(np.abs(u).max(), np.abs(v).max())), "leaves": float(count),
        }

    def live_arrays(self) -> list[np.ndarray]:
        return [self.cells[:, :self.tree.count]]

    def mass_inflow(self) -> float | None:
        if not self.requires.density or self.requires.sinks:
            return None
        h = self._widths().astype(np.float64) / self.side
        return float(((h * h)[:, None, None] * self._inner(self.sd)).sum())

    def is_finite(self) -> bool:
        return bool(all(np.isfinite(self._inner(row)).all() for row in (self.d, self.u, self.v)))

    def parcels(self) -> int:
        """Cells: b^2 a leaf."""
        return self.tree.count * self.block * self.block

    def state_arrays(self) -> dict[str, np.ndarray]:
        out = {f"tree.{name}": array for name, array in self.tree.state_arrays().items()}
        out["cells"] = self.cells
        return out

    def checkpoint(self) -> dict[str, np.ndarray]:
        out = {f"tree.{name}": array for name, array in self.tree.checkpoint().items()}
        out["cells"] = self.cells.copy()
        out.update({f"scalar.{name}": np.asarray(getattr(self, name)) for name in self.SCALARS})
        return out

    def restore(self, saved: dict[str, np.ndarray]) -> None:
        self.tree.restore({name[5:]: array for name, array in saved.items() if name.startswith("tree.")})
        self._fit()
        cells = saved["cells"]
        if cells.shape != self.cells.shape or cells.dtype != self.cells.dtype:
            raise ValueError(f"checkpoint array 'cells' is {cells.dtype}{cells.shape}, this solver's is "
                             f"{self.cells.dtype}{self.cells.shape}")
        np.copyto(self.cells, cells)
        for name in self.SCALARS:
            setattr(self, name, saved[f"scalar.{name}"].item())
        self._old = None
        self._links()
        self._stale = True

    def export(self) -> dict[str, np.ndarray]:
        out = {"density": self._uniform(self.d), "u": self._uniform(self.u), "v": self._uniform(self.v),
               "leaves": self.tree.boxes[:self.tree.count] * self.block, "block": np.asarray(self.block)}
        if self.requires.two_fluids:
            out["dye"] = self._uniform(self.e)
        return out
