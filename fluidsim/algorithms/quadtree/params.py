"""The quadtree's parameters (pydantic; no numba here, so configs load fast)."""
from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, FiniteFloat

from ..stam import StamParams


class QuadtreeParams(StamParams):
    """Stam's solver on an adaptive quadtree (leaves are swept row-major, lexicographically)."""

    adapt: bool = Field(True, description="coarsen and refine every frame (false: the tree stays as built)")
    coarsen_threshold: FiniteFloat = Field(0.4, ge=0, description="merge four leaves whose density spread is below this (essay: 0.4)")
    refine_threshold: FiniteFloat = Field(40.0, ge=0, description="split a leaf whose neighbours' density spread exceeds this (essay: 40)")
    criterion: Literal["spread", "activity"] = Field(
        "activity", description="activity (default, measured): refine where fluid is or moves (the tolerances), "
                                "coarsen where it is not; spread: the essay's density-spread thresholds")
    density_tolerance: FiniteFloat = Field(
        1e-2, gt=0, lt=1, description="activity: fluid is present where |d| exceeds this fraction of the largest |d|")
    velocity_tolerance: Literal["auto"] | Annotated[FiniteFloat, Field(gt=0, lt=1)] = Field(
        "auto", description="activity: fluid moves where |u| or |v| exceeds this fraction of the largest; auto "
                            "(default, measured): 0.1 with block leaves (the plume's density within 1.8% of the "
                            "converged run at 256^2-2048^2, the vortices' error unchanged), 1e-3 with cell leaves "
                            "(the plume's density within 5% of the uniform run's at 1024^2 and 2048^2)")
    balance: bool = Field(True, description="keep face neighbours within one level of each other (2:1 grading; "
                                            "default, as measured on the plume); false: the essay's ungraded tree")
    lookup: Literal["tree", "cell-map"] = Field(
        "cell-map", description="how leaves are found: cell-map (default, measured): a map of the leaf over each "
                                "finest cell (4 bytes a cell), repainted when the tree changes, read in O(1); tree: "
                                "Samet's neighbour finding and the O(log n) point search (the essay's): the same "
                                "leaves, the same results")
    max_level: int | None = Field(None, ge=0, description="deepest level a leaf may reach, the root being level 0 "
                                                      "(null: the finest, leaves of one cell: ceil(log2(side)), 5 "
                                                      "for 32^2, 7 for 96^2 and 112^2; a deeper one is refused); "
                                                      "the tree starts refined to it "
                                                      "(start: active: where the scene's fields are active)")
    start: Literal["full", "active"] = Field(
        "full", description="the starting tree: full: refined everywhere (to max_level), the essay's; active (with "
                            "adapt and the activity criterion): refined only where the scene's fields are active, its "
                            "arrays sized for it and grown with it: far less memory on a sparse scene, a coarser first "
                            "frame")
    adapt_every: int = Field(1, ge=1, description="adapt on every k-th frame only (1: every frame, the essay's); "
                                                  "the regrid interval of adaptive mesh codes")
    linear_solver: Literal["gauss-seidel", "multigrid"] = Field(
        "multigrid", description="multigrid (default, measured): `cycles` V(2,2)-cycles per solve on the tree's own "
                                 "levels (the tree cut at each depth, leaves coarser than a level relaxed on it too; "
                                 "face-flux operators, children's residuals summed, bilinear prolongation); "
                                 "gauss-seidel: `iterations` sweeps per solve (the essay's)")
    warm_start: bool = Field(True, description="start each pressure solve from the previous frame's pressure, carried "
                                               "through adaptation and checkpoints (default, measured); false: from "
                                               "zero, as Stam's code does")
    block: Literal["auto", 1, 2, 4, 8, 16] = Field(
        "auto", description="cells a leaf side: auto (default, measured): 16 where side / 16 is a power of two of at "
                            "least 4 (so 64^2, 128^2, ... 2048^2), else the largest of 8, 4, 2 that is, else 1; 1 "
                            "(the essay's): each leaf one cell; b > 1: each leaf a b x b block of cells with a ghost "
                            "ring, the uniform grid's stencils run inside blocks and the tree is that of the "
                            "(side / b)^2 blocks (side / b a power of two; lookup: cell-map)")
    advection: Literal["linear", "maccormack"] = Field(
        "maccormack", description="maccormack (default, measured): Selle et al.'s (2008) MacCormack correction, "
                                  "limited to the traced leaves' extremes; linear: Stam's bilinear back-trace "
                                  "between leaves (the essay's)")


BLOCKS = (16, 8, 4, 2)
"""The block sizes ``block: auto`` tries, the best measured first."""


def auto_block(side: int, lookup: str = "cell-map", balance: bool = True) -> int:
    """``block: auto``'s choice for a side^2 grid: the first of BLOCKS that divides the side into
    a power of two of at least 4 blocks a side (a tree with coarse levels), else 1 (cell leaves;
    also with Samet's search, which cannot find blocks, and on an ungraded tree, whose ghosts
    may face leaves of several sizes)."""
    if lookup != "cell-map" or not balance:
        return 1
    for block in BLOCKS:
        blocks = side // block
        if side % block == 0 and blocks >= 4 and blocks & (blocks - 1) == 0:
            return block
    return 1


def block_of(params, side: int) -> int:
    """The block a solver of these parameters uses on a side^2 grid (``auto`` resolved)."""
    return auto_block(side, params.lookup, params.balance) if params.block == "auto" else int(params.block)


VELOCITY_TOLERANCES = {"cells": 1e-3, "blocks": 0.1}
"""``velocity_tolerance: auto`` per leaf kind, as measured (docs/measurements/quadtree.md): a block
coarsens only where all of its b^2 cells are still, so it holds its accuracy at a tolerance that
would cost cell leaves 16% on the plume."""


def velocity_tolerance_of(params, block: int) -> float:
    """The velocity tolerance of these parameters with leaves of ``block`` cells (``auto`` resolved)."""
    if params.velocity_tolerance != "auto":
        return float(params.velocity_tolerance)
    return VELOCITY_TOLERANCES["blocks" if block > 1 else "cells"]


ESSAY_SOLVES = {"linear_solver": "gauss-seidel", "warm_start": False, "advection": "linear", "block": 1}
"""The quadtree's solves as the essay made them (`iterations` Gauss-Seidel sweeps from zero, Stam's
back-trace); with them, a fully refined tree without adaptation computes what the uniform grid
computes at UNIFORM_AS_QUADTREE, operation for operation."""

UNIFORM_AS_QUADTREE = {"linear_solver": "gauss-seidel", "ordering": "lexicographic", "warm_start": False,
                       "advection": "linear"}
"""The uniform grid's settings that model the quadtree's at ESSAY_SOLVES (lexicographic
Gauss-Seidel sweeps from zero, Stam's back-trace): the essay's-solves reference a quadtree run is
compared with, so that the difference is the tree's and not the solves' (docs/config.md,
"Defaults")."""

UNIFORM_AS_QUADTREE_MULTIGRID = {"linear_solver": "multigrid", "ordering": "lexicographic", "warm_start": True,
                                 "advection": "linear"}

"""The uniform grid's settings that model the quadtree's multigrid (lexicographic V(2,2)-cycles,
warm pressures, Stam's back-trace, `cycles` and `tolerance` as set): on a fully refined tree
without adaptation the two agree to rounding (tested)."""


MEASURED = {
    'linear_solver': "plume (configs/plume.yaml --set algorithm=quadtree, 96^2, 40 frames) against the uniform run at its defaults: multigrid on the tree's levels 0.75%, the essay's 10 sweeps from zero 57%",
    'warm_start': 'with multigrid, the plume figure of linear_solver (each pressure solve starts from the last frame\'s, carried through adaptation)',
    'cycles': "the uniform grid's measured setting (cavity 128^2: 2 cycles 0.555% against 1 cycle's 0.57% for 1.8x the time)",
    'advection': "the plume of linear_solver: MacCormack 0.75% against Stam's back-trace 37%; Taylor-Green 128^2, Re = 100, t = 1: 0.89% against 8.5%",
    'criterion': "plume 1024^2 and 2048^2: density within 0.57% and 4.3% of the uniform run at 4.9x and 12.6x its speed; the essay's spread thresholds lose 99%",
    'velocity_tolerance': "cell leaves: the plume trade curve's loosest tolerance within 5% of the uniform run at 1024^2 and 2048^2 (1e-3); block leaves: 0.1, the plume against the converged run 1.22% (256^2), 1.72% (1024^2), 1.74% (2048^2) at 3.8x, 7.5x and 9.5x its speed, against 0.85%, 1.49% and 1.35% at 2.6x, 2.25x and 2.0x at 1e-3; taylor_vortex 512^2 (4 substeps) 1.6925% against 1.6924%",
    'density_tolerance': 'the plume configuration the activity criterion was measured with',
    'balance': 'the plume configuration the activity criterion was measured with (2:1 graded)',
    'lookup': "random scene at the essay's N: 1.46-1.72x the uniform frame against Samet's 2.9-6.1x, the same results bit for bit",
    'block': "blocks of 16: a fully refined random scene at 1.07x (128^2) and 1.12x (1024^2) the uniform grid's frame against cell leaves' 2.43x and 3.04x; Taylor-Green 128^2 0.879% (cells 0.886%) at 0.83x the grid's frame (cells 2.28x); the converged plume at 1024^2 1.72% off at 7.5x the reference's speed (cells 1.23% at 0.42x); the sparse vortex at 0.22x (512^2) and 0.09x (1024^2) the grid's frame (cells 0.26x, 0.22x)",
}
"""parameter -> the measurement that chose its default (docs/config.md, "Defaults"); every
other default is the essay's own setting."""
