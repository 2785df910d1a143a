"""The uniform grid's parameters (pydantic; no numba here, so configs load fast)."""
from __future__ import annotations

from typing import Literal

from pydantic import Field

from ..stam import StamParams


class EulerianParams(StamParams):
    """Stam's stable fluids on a uniform grid."""

    ordering: Literal["lexicographic", "red-black"] = Field(
        "red-black", description="Gauss-Seidel sweep order; red-black (default, measured) vectorises and threads; "
                                 "lexicographic is the essay's (obstacles: lexicographic unless set)")
    warm_start: bool = Field(True, description="start each pressure solve from the previous frame's pressure "
                                               "(default, measured); false: from zero, as Stam's code does")
    linear_solver: Literal["gauss-seidel", "multigrid"] = Field(
        "multigrid", description="multigrid (default, measured): `cycles` V(2,2)-cycles per solve, Gauss-Seidel "
                                 "smoothing in the chosen ordering; gauss-seidel: `iterations` sweeps per solve (the "
                                 "essay's; obstacles: gauss-seidel unless set)")
    advection: Literal["linear", "maccormack"] = Field(
        "maccormack", description="maccormack (default, measured): Selle et al.'s (2008) MacCormack correction of "
                                  "the back-trace, limited to the traced cells' extremes (second order where the "
                                  "field is smooth; obstacles: linear unless set); linear: Stam's bilinear "
                                  "back-trace (the essay's)")
    schedule: Literal["auto", "wavefront", "skewed", "wavefront10", "plain"] = Field(
        "auto", description="how lexicographic Gauss-Seidel runs its sweeps, every schedule giving the plain loop's "
                            "bits: auto (default): the fastest of them on this CPU at the run's size, dtype, "
                            "boundary and threads, its own frame timed once per machine and kept in the wisdom file "
                            "(algorithms/eulerian/schedule.py); wavefront: five sweeps at a time on rows two apart, "
                            "each row's left neighbour carried in a register (2.5x the plain loop at 128^2 on an AMD "
                            "EPYC, 1.3x at 1024^2); skewed: the "
                            "wavefront with its rows in flight 8 columns apart, so that rows whose pitch is near a "
                            "multiple of 4 KiB (1024^2 float32) do not evict each other from the L1 cache (one "
                            "thread, no obstacles; else the wavefront); wavefront10: ten sweeps in flight, the "
                            "essay's ten in one pass over the arrays (one thread, no obstacles; else the wavefront); "
                            "plain: one sweep after another (Stam's loop). "
                            "Red-black sweeps are not affected")


MEASURED = {
    'linear_solver': "cavity 128^2, Re = 100, Stam's back-trace: one red-black V-cycle, warm, 0.57% from Ghia at 0.53x the essay's frame cost; the essay's 10 sweeps 11.7%; at the defaults (MacCormack) 0.70%",
    'cycles': "cavity 128^2, Re = 100, Stam's back-trace: 1 cycle 0.57%, 2 cycles 0.555% for 1.8x the time",
    'ordering': "cavity 128^2, Re = 100, multigrid, Stam's back-trace: red-black 0.99 ms and 0.57% against lexicographic 1.25 ms and 0.66%",
    'warm_start': 'cavity 128^2, Re = 100: 10 warm sweeps 4.7% against 11.7% cold, at 0.94x the cost',
    'advection': "Taylor-Green 128^2, Re = 100, t = 1, one V-cycle (the default): 1.29% velocity error against Stam's 8.9%; converged solves (4 V-cycles): 0.89% against 8.5%",
    'schedule': "the essay's frame: the wavefront 2.1x and 2.6x the plain loop at 128^2 and 1024^2 on an Intel Xeon (before its rows carried the left neighbour); on an AMD EPYC (family 25) the wavefront 2.5x at 128^2 but 1.3x at 1024^2, the skewed wavefront 1.9x at 1024^2 but 1.35x at 128^2, the ten-wide one 2.1x at 128^2 and 1.0x at 1024^2: the choice is the CPU's and the size's, so auto measures it",
}
"""parameter -> the measurement that chose its default (docs/config.md, "Defaults"); every
other default is the essay's own setting."""
