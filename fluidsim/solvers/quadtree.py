"""Stam's stable fluids on an adaptive, array-encoded quadtree (the essay's section 2.4).

A frame runs, in the essay's order:
  0. add_sources      where the scene has sources (the plume), Stam's add_source
  1. adapt            coarsen nodes whose leaves' density spread < coarsen_threshold, find
                      neighbours, refine leaves whose neighbours' spread > refine_threshold
  2. neighbours       leaves (row-major) and their faces (Samet), rebuilt only if the tree changed
  3-8. diffuse_velocity, project, advect_velocity, reproject, diffuse_density, advect_density,
                      as the Eulerian solver, on leaves
Each face weighs its neighbour by face length / centre distance, so where the leaves are
uniform every stencil is Stam's 5-point one, summed in the same order: a fully refined tree
with adaptation off computes what the uniform solver computes, operation for operation.
"""
from __future__ import annotations

import numpy as np

from ..kernels import quadtree as qt
from ..kernels.grid import add_source
from .base import Solver, Stage
from .params import QuadtreeParams


class QuadtreeSolver(Solver):
    """Fields live per node (plus Stam's ghost cells as border slots) in ``fields[6, slots]``."""

    name = "quadtree"
    FIELDS = ("d", "u", "v", "d0", "u0", "v0", "sd", "su", "sv")
    """Rows of ``fields``: state, scratch, and source rates (split copies and merge averages
    every row, so a source's integral is kept through any adaptation)."""
    SOURCES = {"density_source": ("d", "sd"), "u_source": ("u", "su"), "v_source": ("v", "sv")}
    """scene key -> (field, its rate row)."""

    def __init__(self, fields: dict[str, np.ndarray], params: QuadtreeParams, threads: int = 1):
        self.params = params
        dtype = np.dtype(params.dtype)
        self.ftype = dtype.type
        density = fields["density"]
        n = self.side = density.shape[0]
        self.nodes, self.meta, self.free = qt.new_tree(n)
        self.capacity = self.nodes.shape[0]
        self.fields = np.zeros((len(self.FIELDS), self.capacity + 4 * n + 4), dtype)
        for row, name in enumerate(self.FIELDS):
            setattr(self, name, self.fields[row])
        qt.refine_all(self.nodes, self.meta, self.free, self.fields)
        max_leaves, max_faces = n * n, 4 * n * n + 4 * n + 16
        self.leaves = np.zeros(max_leaves, np.int64)
        self.offsets = np.zeros(max_leaves + 1, np.int64)
        self.ids = np.zeros(max_faces, np.int64)
        self.weight = np.zeros(max_faces, dtype)
        self.length = np.zeros(max_faces, dtype)
        self.direction = np.zeros(max_faces, np.int64)
        self.border_leaf = np.zeros(4 * n, np.int64)
        self.areas = np.zeros(max_leaves, dtype)
        self.weight_sums = np.zeros(max_leaves, dtype)
        self.count = 0
        self._rebuild()
        for name, key in (("d", "density"), ("u", "u"), ("v", "v")):
            qt.load_cells(self.nodes, self.leaves, self.count, np.ascontiguousarray(fields[key], np.float64),
                          getattr(self, name))
        self.sourced = []
        for key, (field, row) in self.SOURCES.items():
            if key in fields and np.any(fields[key]):
                qt.load_cells(self.nodes, self.leaves, self.count, np.ascontiguousarray(fields[key], np.float64),
                              getattr(self, row))
                self.sourced.append((field, row))
        qt.set_border(np.int64(0), self.d, n, self.capacity, self.border_leaf)
        qt.set_border(np.int64(1), self.u, n, self.capacity, self.border_leaf)
        qt.set_border(np.int64(2), self.v, n, self.capacity, self.border_leaf)
        self._keep_rows = np.array([self.FIELDS.index(rate) for _, rate in self.sourced], np.int64)
        self._half_h = self.ftype(0.5 / n)
        self._half_n = self.ftype(0.5 * n)
        self._dirty = False
        self._coefficients: dict[tuple[float, float], tuple] = {}

    # -- tree ---------------------------------------------------------------------------
    def _rebuild(self) -> None:
        """Leaves in row-major order, their faces and the border map, after the tree changed."""
        self.count = qt.collect_leaves(self.nodes, self.leaves)
        qt.build_faces(self.nodes, self.leaves, self.count, self.capacity, self.offsets, self.ids, self.weight,
                       self.length, self.direction, self.border_leaf)
        qt.leaf_sums(self.leaves, self.count, self.offsets, self.weight, self.nodes, self.areas, self.weight_sums)
        self._coefficients = {}

    def _solve_coefficients(self, coefficient: float, dt: float):
        """(a, c) per leaf for (1 + a sum w) x - a sum w x_f = x0 with a = dt coeff n^2 / area."""
        key = (coefficient, dt)
        found = self._coefficients.get(key)
        if found is None:
            count = self.count
            a = dt * coefficient * float(self.side) ** 2 / self.areas[:count].astype(np.float64)
            c = 1.0 / (1.0 + a * self.weight_sums[:count].astype(np.float64))
            found = (a.astype(self.ftype), c.astype(self.ftype))
            self._coefficients[key] = found
        return found

    def _pressure_coefficients(self):
        found = self._coefficients.get("pressure")
        if found is None:
            count = self.count
            found = (np.ones(count, self.ftype), (1.0 / self.weight_sums[:count].astype(np.float64)).astype(self.ftype))
            self._coefficients["pressure"] = found
        return found

    def _solve(self, b, x, rhs, a, c):
        qt.gauss_seidel_leaves(np.int64(b), x, rhs, a, c, self.leaves, self.count, self.offsets, self.ids, self.weight,
                               self.params.iterations, self.side, self.capacity, self.border_leaf)

    # -- stages -------------------------------------------------------------------------
    def stages(self) -> list[Stage]:
        stages = [("adapt", self.adapt)] if self.params.adapt else []
        if self.sourced:
            stages.append(("add_sources", self.add_sources))
        return stages + [
            ("neighbours", self.neighbours), ("diffuse_velocity", self.diffuse_velocity), ("project", self.project),
            ("advect_velocity", self.advect_velocity), ("reproject", self.reproject),
            ("diffuse_density", self.diffuse_density), ("advect_density", self.advect_density),
        ]

    def adapt(self, dt: float) -> None:
        merged = qt.coarsen_pass(self.nodes, self.meta, self.free, self.fields, self.params.coarsen_threshold,
                                 self._keep_rows)
        if merged:
            self._rebuild()
            qt.set_border(np.int64(0), self.d, self.side, self.capacity, self.border_leaf)
        split = qt.refine_pass(self.nodes, self.meta, self.free, self.fields, self.leaves, self.count, self.offsets,
                               self.ids, self.params.refine_threshold)
        self._dirty = bool(split)

    def add_sources(self, dt: float) -> None:
        """Stam's add_source per node: every row of a sourced field gains dt * rate (empty and
        border slots have zero rate)."""
        step = self.ftype(dt)
        for field, rate in self.sourced:
            add_source(getattr(self, field), getattr(self, rate), step)

    def neighbours(self, dt: float) -> None:
        if self._dirty:
            self._rebuild()
            self._dirty = False

    def diffuse_velocity(self, dt: float) -> None:
        a, c = self._solve_coefficients(self.params.viscosity, dt)
        self.u0[:] = self.u
        self.v0[:] = self.v
        self._solve(1, self.u0, self.u, a, c)
        self._solve(2, self.v0, self.v, a, c)

    def _project(self, u, v, p, div) -> None:
        qt.divergence_leaves(u, v, div, p, self.leaves, self.count, self.offsets, self.ids, self.length, self.direction,
                             self._half_h, self.side, self.capacity, self.border_leaf)
        a, c = self._pressure_coefficients()
        self._solve(0, p, div, a, c)
        qt.subtract_gradient_leaves(u, v, p, self.leaves, self.count, self.offsets, self.ids, self.length,
                                    self.direction, self._half_n, self.areas, self.side, self.capacity, self.border_leaf)

    def project(self, dt: float) -> None:
        self._project(self.u0, self.v0, self.u, self.v)

    def advect_velocity(self, dt: float) -> None:
        dt0 = self.ftype(dt * self.side)
        qt.advect_leaves(np.int64(1), self.u, self.u0, self.u0, self.v0, dt0, self.nodes, self.leaves, self.count,
                         self.side, self.capacity, self.border_leaf)
        qt.advect_leaves(np.int64(2), self.v, self.v0, self.u0, self.v0, dt0, self.nodes, self.leaves, self.count,
                         self.side, self.capacity, self.border_leaf)

    def reproject(self, dt: float) -> None:
        self._project(self.u, self.v, self.u0, self.v0)

    def diffuse_density(self, dt: float) -> None:
        a, c = self._solve_coefficients(self.params.diffusion, dt)
        self.d0[:] = self.d
        self._solve(0, self.d0, self.d, a, c)

    def advect_density(self, dt: float) -> None:
        qt.advect_leaves(np.int64(0), self.d, self.d0, self.u, self.v, self.ftype(dt * self.side), self.nodes,
                         self.leaves, self.count, self.side, self.capacity, self.border_leaf)

    # -- observation --------------------------------------------------------------------
    def _uniform(self, row: np.ndarray) -> np.ndarray:
        """A leaf field resampled onto the finest uniform grid (side, side), row = y."""
        out = np.empty((self.side, self.side), row.dtype)
        nodes = self.nodes
        for k in self.leaves[:self.count]:
            out[nodes[k, qt.J0]:nodes[k, qt.J1], nodes[k, qt.I0]:nodes[k, qt.I1]] = row[k]
        return out

    def diagnostics(self) -> dict[str, float]:
        leaves = self.leaves[:self.count]
        area = self.areas[:self.count].astype(np.float64)
        n2 = float(self.side) ** 2
        d = self.d[leaves].astype(np.float64)
        u = self.u[leaves].astype(np.float64)
        v = self.v[leaves].astype(np.float64)
        div = np.zeros_like(self.u)
        p = np.zeros_like(self.u)
        qt.divergence_leaves(self.u, self.v, div, p, self.leaves, self.count, self.offsets, self.ids, self.length,
                             self.direction, self._half_h, self.side, self.capacity, self.border_leaf)
        physical = -div[leaves].astype(np.float64) * n2 / area  # rhs = -A h^2 div
        return {
            "mass": float((area * d).sum() / n2), "max_divergence": float(np.abs(physical).max()),
            "kinetic_energy": float(0.5 * (area * (u * u + v * v)).sum() / n2),
            "density_min": float(d.min()), "density_max": float(d.max()),
            "max_speed": float(max(np.abs(u).max(), np.abs(v).max())), "leaves": float(self.count),
        }

    def is_finite(self) -> bool:
        leaves = self.leaves[:self.count]
        return bool(np.isfinite(self.fields[:3, leaves]).all())

    def parcels(self) -> int:
        return self.count

    def state_arrays(self) -> dict[str, np.ndarray]:
        return {"nodes": self.nodes, "meta": self.meta, "free": self.free, "fields": self.fields,
                "leaves": self.leaves, "offsets": self.offsets, "ids": self.ids, "weight": self.weight,
                "length": self.length, "direction": self.direction, "border_leaf": self.border_leaf,
                "areas": self.areas, "weight_sums": self.weight_sums}

    def export(self) -> dict[str, np.ndarray]:
        leaves = self.leaves[:self.count]
        return {"density": self._uniform(self.d), "u": self._uniform(self.u), "v": self._uniform(self.v),
                "leaves": self.nodes[leaves][:, [qt.I0, qt.I1, qt.J0, qt.J1]].copy()}
