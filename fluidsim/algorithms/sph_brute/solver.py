"""sph-brute's solver: SPH's physics over a search of every pair (the essay's O(n^2) list)."""
from __future__ import annotations

from ..sph.physics import SPHSolver


class BruteForceSPH(SPHSolver):
    """sph-brute: every particle tests every other (the essay's O(n^2) list search)."""

    name = "sph-brute"

    def find_neighbours(self, dt: float) -> None:
        self._search(self._pairs_brute, self.x, self.y, self.ids, self.n, self.h2)
