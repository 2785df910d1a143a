"""The uniform grid's frame, from the scene's requirements and its parameters (no numba)."""
from __future__ import annotations

from ...registry import Requirements
from ..stam import source_stages, stam_stages


def grid_stages(params, requires: Requirements) -> list[str]:
    """Stam's frame on a uniform grid, with the scene's sources, sinks and buoyancy first."""
    return source_stages(requires) + stam_stages(params, requires)
