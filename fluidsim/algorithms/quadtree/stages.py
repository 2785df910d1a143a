"""The quadtree's frame, from the scene's requirements and its parameters (no numba)."""
from __future__ import annotations

from ...registry import Requirements
from ..stam import source_stages, stam_stages


def quadtree_stages(params, requires: Requirements) -> list[str]:
    """Stam's frame on the quadtree: adaptation (where it adapts) and the leaves' faces before the solves."""
    return source_stages(requires) + (["adapt"] if params.adapt else []) + ["neighbours"] + stam_stages(params, requires)
