"""sph-grid's solver: SPH's physics over a linked-cell search of cell size >= h (O(n))."""
from __future__ import annotations

import math

import numpy as np

from ...kernels.cells import bin_particles
from ..sph.physics import SPHSolver


class LinkedCellSPH(SPHSolver):
    """sph-grid: linked cells of size >= h, rebuilt every step by a counting sort, with the
    particle arrays permuted into cell order so each cell's particles are contiguous."""

    name = "sph-grid"

    def _setup_search(self) -> None:
        # cells of size >= h; at most ~4 cells per particle (coarser cells only add candidates)
        total = self.n + self.n_walls
        self.cells_x = self.cells_y = max(1, min(int(self.size_value / self.h_value), math.isqrt(max(4 * total, 16))))
        self.cell_size = self.ftype(self.size_value / self.cells_x)
        cells = self.cells_x * self.cells_y
        self.cell = np.zeros(total, np.int64)
        self.cell_count = np.zeros(cells, np.int64)
        self.cell_fluid = np.zeros(cells, np.int64)
        self.cell_start = np.zeros(cells, np.int64)
        self.order = np.zeros(total, np.int64)
        self._carried = ("x", "y", "vx", "vy", "ids") + (("rho",) if self.wcsph else ())
        self._spare = {k: np.empty_like(getattr(self, k)) for k in self._carried}

    def _search_arrays(self) -> dict[str, np.ndarray]:
        return {"cell": self.cell, "cell_count": self.cell_count, "cell_fluid": self.cell_fluid,
                "cell_start": self.cell_start, "order": self.order,
                **{f"spare_{k}": v for k, v in self._spare.items()}}

    def find_neighbours(self, dt: float) -> None:
        bin_particles(self.x, self.y, self.ids, self.n, self.cell_size, self.cells_x, self.cells_y, self.cell,
                      self.cell_count, self.cell_fluid, self.cell_start, self.order)
        spare = self._spare
        self._permute_particles(self.order, self.x, self.y, self.vx, self.vy, self.ids,
                                spare["x"], spare["y"], spare["vx"], spare["vy"], spare["ids"])
        if self.wcsph:  # the continuity density is state: it moves with its particle
            self._permute_values(self.order, self.rho, spare["rho"])
        for key in self._carried:
            current = getattr(self, key)
            setattr(self, key, spare[key])
            spare[key] = current
        self._search(self._pairs_cells, self.x, self.y, self.ids, self.n, self.h2, self.cell_size, self.cells_x,
                     self.cells_y, self.cell_start, self.cell_count, self.cell_fluid)
