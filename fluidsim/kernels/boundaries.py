"""Boundary codes and boundary handling of Stam's stable fluids on an (n+2) x (n+2) cell-centred grid.

Layout: ``x[j, i]`` with row ``j`` the y index and column ``i`` the x index, so a C-order
array walks memory as Stam's ``IX(i, j) = i + (n+2) * j`` does. Rows/columns 0 and n+1
are boundary cells; 1..n are the fluid.

Reference: J. Stam, "Real-Time Fluid Dynamics for Games", GDC 2003, and M. Ash,
"Fluid Simulation for Dummies" (2006), the implementation the essay timed.

Scalar arguments must already have the arrays' dtype (the solver casts them once), so a
float32 state runs float32 arithmetic and each kernel has one signature per dtype.

``b``, the first argument of every grid kernel, is one of the codes below: what the walls (and a
periodic box's opposite sides) do to a field. ``apply_solids`` is the same for obstacles inside
the box: a scalar copies the mean of its fluid neighbours (a Neumann wall); a velocity component
is the negated mean of the fluid neighbours along its own axis (zero normal velocity), or where
there is none along that axis the negated mean of the others (no slip).

A solid cell is never updated as fluid. After every sweep (where Stam's code calls
set_bnd), each solid cell takes a ghost value from its fluid neighbours, as the box's boundary
cells do. ``fluid``: (n+2, n+2) bool, True where fluid; ``solids``: (m, 2) int64 rows (j, i) of
solid cells, in row order; ``solid_start``: (n+3,) int64, row j's solids at
``solids[solid_start[j]:solid_start[j+1]]``. These kernels run only where a scene has obstacles;
the essay's are untouched.
"""
from ._jit import jit, jit_inline

SCALAR = 0
"""``b`` of set_bnd for a scalar field (density, pressure): boundary copies the fluid."""
X_COMPONENT = 1
"""``b`` for the x velocity: reflected (negated) at the left and right walls."""
Y_COMPONENT = 2
"""``b`` for the y velocity: reflected at the bottom and top walls."""
LID_X = 3
"""``b`` for the x velocity of a lid-driven box: no-slip walls (every wall's ghost is the
negated fluid cell, so the wall value is zero) and a top wall sliding at unit speed (the top
ghost is 2 - the fluid cell, so the wall value is 1)."""
NO_SLIP_Y = 4
"""``b`` for the y velocity of a lid-driven box: zero on every wall."""
CHANNEL_X = 5
"""``b`` for the x velocity of a channel: inflow at unit speed through the west wall (its ghost
is 2 - the fluid cell), outflow through the east wall (zero gradient), free-slip south/north."""
CHANNEL_Y = 6
"""``b`` for the y velocity of a channel: zero at the inflow, zero gradient at the outflow,
reflected at the south and north walls."""
CHANNEL_P = 7
"""``b`` for the pressure of a channel: no flux through the inflow and walls, p = 0 at the
outflow (its ghost is minus the fluid cell), so the flow can leave."""
CHANNEL_X0 = 8
"""``b`` of a correction to a channel's x velocity (multigrid's coarse levels): CHANNEL_X with
an inflow of zero."""
PERIODIC = 9
"""``b`` of every field of a periodic box (the Taylor-Green vortex): each ghost row and column
holds the fluid cells of the opposite side, corners the opposite corner."""
HOMOGENEOUS = (0, 1, 2, 4, 4, 8, 6, 7, 8, 9)
"""The code whose walls a correction obeys, by code: a lid or an inflow moves the field's wall
value, never its error's."""


@jit
def set_bnd(b, x):
    """Stam's boundary: copy (b=0) or reflect the normal component (b=1, 2); corners averaged.
    A lid-driven box (b=3, 4) reflects both components at every wall, plus the lid's unit speed
    for x at the top; a channel (b=5, 6, 7: u, v, pressure) flows in at unit speed through the
    west wall and out through the east one; a periodic box (b=9) wraps every ghost to the
    opposite side.

    x: (n+2, n+2), written in place on its boundary cells only.
    """
    n = x.shape[0] - 2
    # every code's ghosts in one loop without branches: each ghost is s * a fluid cell + c, s = +-1
    # and c = -0.0 (x + -0.0 is x, signed zeros included), or c = 2 or 0 where the ghost is
    # c - the fluid cell (an inflow's, a lid's); a periodic box's copies the opposite side's
    # cells. The same bits, a NaN's sign aside. Branches on b in the loop had LLVM copy it per
    # code and unroll each copy, 1,350 instructions linked into every caller (each compiled
    # them, and each cache load parsed them, again); now 470 (design notes 111)
    ftype = x.dtype.type
    one, minus_zero = ftype(1.0), ftype(-0.0)
    walls = b != PERIODIC
    left = -one if b == X_COMPONENT or b == LID_X or b == NO_SLIP_Y or walls and b >= CHANNEL_X and b != CHANNEL_P \
        else one
    right = -one if b == X_COMPONENT or b == LID_X or b == NO_SLIP_Y or b == CHANNEL_P else one
    bottom = -one if b == Y_COMPONENT or b == LID_X or b == NO_SLIP_Y or b == CHANNEL_Y else one
    inflow = ftype(2.0) if b == CHANNEL_X else ftype(0.0) if b == CHANNEL_X0 else minus_zero
    lid = ftype(2.0) if b == LID_X else ftype(0.0) if b == NO_SLIP_Y else minus_zero
    near = 1 if walls else n  # the cells the west (south) ghosts are made of: beside them, or across the box
    far = n if walls else 1  # the east (north) ghosts'
    for k in range(1, n + 1):
        x[k, 0] = left * x[k, near] + inflow
        x[k, n + 1] = right * x[k, far] + minus_zero
        x[0, k] = bottom * x[near, k] + minus_zero
        x[n + 1, k] = bottom * x[far, k] + lid
    if walls:
        set_corners(x, n)
    else:
        x[0, 0] = x[n, n]
        x[0, n + 1] = x[n, 1]
        x[n + 1, 0] = x[1, n]
        x[n + 1, n + 1] = x[1, 1]


@jit_inline
def set_corners(x, n):
    """Each corner the mean of the two ghosts beside it (no stencil reads a corner)."""
    x[0, 0] = 0.5 * (x[1, 0] + x[0, 1])
    x[n + 1, 0] = 0.5 * (x[n + 1, 1] + x[n, 0])
    x[0, n + 1] = 0.5 * (x[0, n] + x[1, n + 1])
    x[n + 1, n + 1] = 0.5 * (x[n + 1, n] + x[n, n + 1])


@jit_inline
def wall_ghosts(b, x, k, n):
    """set_bnd's walls (every code but PERIODIC) for row k: its left and right ghosts from its
    fluid cells, and for k = 1 (k = n) the bottom (top) ghost row from row k. The wavefront
    sweeps call it as each row's sweep ends, then set_corners; set_bnd writes the same values
    in one loop of its own.
    Inlined in numba's IR (as set_corners, and the back-trace's helpers in advection.py): a
    helper numba compiles as a kernel of its own costs a cold start its own pipeline (0.1-0.5 s
    each), where LLVM inlined it anyway. set_bnd itself, with its loop, stays a kernel: inlined
    in its seven callers it tripled their compile (measured: 15.5 s against 4.7 s)."""
    if b >= CHANNEL_X:
        two = x.dtype.type(2.0) if b == CHANNEL_X else x.dtype.type(0.0)
        if b == CHANNEL_X or b == CHANNEL_X0:
            x[k, 0] = two - x[k, 1]
            x[k, n + 1] = x[k, n]
        elif b == CHANNEL_Y:
            x[k, 0] = -x[k, 1]
            x[k, n + 1] = x[k, n]
        else:
            x[k, 0] = x[k, 1]
            x[k, n + 1] = -x[k, n]
    elif b >= LID_X or b == X_COMPONENT:
        x[k, 0] = -x[k, 1]
        x[k, n + 1] = -x[k, n]
    else:
        x[k, 0] = x[k, 1]
        x[k, n + 1] = x[k, n]
    if k == 1:
        negate = b == CHANNEL_Y or b == LID_X or b == NO_SLIP_Y or b == Y_COMPONENT
        for i in range(1, n + 1):
            x[0, i] = -x[1, i] if negate else x[1, i]
    if k == n:
        if b == LID_X or b == NO_SLIP_Y:
            lid = x.dtype.type(2.0) if b == LID_X else x.dtype.type(0.0)
            for i in range(1, n + 1):
                x[n + 1, i] = lid - x[n, i]
        else:
            negate = b == CHANNEL_Y or b == Y_COMPONENT
            for i in range(1, n + 1):
                x[n + 1, i] = -x[n, i] if negate else x[n, i]


@jit
def apply_solids(b, x, fluid, solids):
    """Ghost values of the solid cells (the codes above: SCALAR or CHANNEL_P a scalar; X_COMPONENT,
    LID_X or CHANNEL_X the x velocity; the others the y velocity)."""
    zero = x.dtype.type(0.0)
    for k in range(solids.shape[0]):
        j, i = solids[k, 0], solids[k, 1]
        along_x, nx, along_y, ny = zero, 0, zero, 0
        for di in (-1, 1):
            if fluid[j, i + di]:
                along_x += x[j, i + di]
                nx += 1
        for dj in (-1, 1):
            if fluid[j + dj, i]:
                along_y += x[j + dj, i]
                ny += 1
        if b == SCALAR or b == CHANNEL_P:
            x[j, i] = (along_x + along_y) / (nx + ny) if nx + ny > 0 else zero
        else:
            own, own_n, other, other_n = (along_x, nx, along_y, ny) if b == X_COMPONENT or b == LID_X or b == CHANNEL_X else \
                (along_y, ny, along_x, nx)
            if own_n > 0:
                x[j, i] = -own / own_n
            elif other_n > 0:
                x[j, i] = -other / other_n
            else:
                x[j, i] = zero
