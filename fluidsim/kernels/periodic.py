"""Periodic-box arithmetic shared by the grids' back-traces and the particles.

``wrap`` is the minimum image of a coordinate difference (particle pairs), ``wrap_into`` a
coordinate brought back into [0, side) (a particle's position, a back-traced point), and
``wrap_position`` the same where the box may have walls (period None: the value itself).
"""
import numpy as np

from ._jit import jit


@jit
def wrap(d, period):
    """The minimum image of a coordinate difference in a periodic box of side ``period``; d
    itself where period is None (a box with walls, or none). The None test is decided when the
    kernel compiles (numba prunes a branch on an argument's None type), so a box with walls
    compiles pair loops without it: a run-time test of a float here cost the pair loops 20-40%."""
    if period is None:
        return d
    return d - period * np.rint(d / period)


@jit
def wrap_into(value, side):
    """``value`` brought into [0, side) by whole periods, in its own dtype; a value that rounds to
    ``side``, or is not finite, lands at 0 (bounds checks are off, so nothing may index outside)."""
    zero = side - side  # in the value's dtype: a float64 literal would promote a float32 value
    value = value - side * np.floor(value / side)
    if not (value >= zero and value < side):
        value = zero
    return value


@jit
def wrap_position(value, period):
    """``value`` brought into [0, period) in a periodic box of side ``period`` (``wrap_into``'s),
    ``value`` itself where period is None (a box with walls). As ``wrap``'s None test, decided
    when the kernel compiles: the caller may take ``period`` from a bundle, where a test of its
    own would not be pruned."""
    if period is None:
        return value
    return wrap_into(value, period)
