"""The argument bundles of the SPH pair kernels (fluidsim.kernels.sph, fluidsim.kernels.wcsph), as
the quadtree's kernels take theirs (fluidsim.kernels.quadtree.layout): plain tuples, read in the
kernels by the index constants below, which carry the members' names.

A plain tuple, not a namedtuple: numba unboxes it at C speed (a namedtuple is typed in Python,
~1 us a call, measured on the quadtree's). Read one member a statement, by index: numba
0.68's parallel lowering loses the writes to an array unpacked from a tuple (``x, out = arrays``
in a ``prange`` kernel leaves ``out`` unwritten, and so does ``x, y, rho, p = arrays[0],
arrays[1], arrays[4], arrays[5]``; ``rho = arrays[4]`` on a line of its own writes it: measured,
the SPH solver's twins then differ). A member that is None (``period``, where the box has walls)
is passed on to a helper, never tested inline (branch pruning sees only arguments). numba
issue 5872 (open) reports the same loss for arrays in a namedtuple.
"""

PARTICLES = ("x", "y", "vx", "vy", "rho", "p", "ids")
"""The particle bundle every pair kernel takes first, in the search's order (fluid and wall
particles alike; ``ids[i] >= nfluid`` marks a wall particle)."""
X, Y, VX, VY, RHO, P, IDS = range(7)

PAIRS = ("offsets", "neighbours")
"""The CSR neighbour list: particle i's neighbours at ``neighbours[offsets[i]:offsets[i + 1]]``."""
OFFSETS, NEIGHBOURS = range(2)

RATES = ("ax", "ay", "a2")
"""The force kernels' output bundle: accelerations and |a|^2 (the time-step bound's)."""
AX, AY, A2 = range(3)

COMMON = ("mass", "support", "rest_density", "gx", "gy", "period")
"""The first members of either formulation's constants bundle (sph.MUELLER, wcsph.WCSPH), at the
same places in both: the particle mass m, the support radius R, rho0, gravity, and the periodic
box's side (None: walls or open space)."""
MASS, SUPPORT, REST_DENSITY, GX, GY, PERIOD = range(6)
