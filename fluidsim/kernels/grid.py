"""Stencil kernels of Stam's stable fluids on an (n+2) x (n+2) cell-centred grid.

Layout: ``x[j, i]`` with row ``j`` the y index and column ``i`` the x index, so a C-order
array walks memory as Stam's ``IX(i, j) = i + (n+2) * j`` does. Rows/columns 0 and n+1
are boundary cells; 1..n are the fluid.

Reference: J. Stam, "Real-Time Fluid Dynamics for Games", GDC 2003, and M. Ash,
"Fluid Simulation for Dummies" (2006), the implementation the essay timed.

Scalar arguments must already have the arrays' dtype (the solver casts them once), so a
float32 state runs float32 arithmetic and each kernel has one signature per dtype.
"""
import numpy as np

from ._jit import jit, jit_parallel, prange
from .atomics import store_release, wait_at_least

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
    if b == PERIODIC:
        for k in range(1, n + 1):
            x[0, k] = x[n, k]
            x[n + 1, k] = x[1, k]
            x[k, 0] = x[k, n]
            x[k, n + 1] = x[k, 1]
        x[0, 0] = x[n, n]
        x[0, n + 1] = x[n, 1]
        x[n + 1, 0] = x[1, n]
        x[n + 1, n + 1] = x[1, 1]
        return
    for k in range(1, n + 1):
        wall_ghosts(b, x, k, n)
    set_corners(x, n)


@jit
def set_corners(x, n):
    """Each corner the mean of the two ghosts beside it (no stencil reads a corner)."""
    x[0, 0] = 0.5 * (x[1, 0] + x[0, 1])
    x[n + 1, 0] = 0.5 * (x[n + 1, 1] + x[n, 0])
    x[0, n + 1] = 0.5 * (x[0, n] + x[1, n + 1])
    x[n + 1, n + 1] = 0.5 * (x[n + 1, n] + x[n, n + 1])


@jit
def wall_ghosts(b, x, k, n):
    """set_bnd's walls (every code but PERIODIC) for row k: its left and right ghosts from its
    fluid cells, and for k = 1 (k = n) the bottom (top) ghost row from row k. The wavefront
    sweeps call it as each row's sweep ends; set_bnd calls it for every row, then set_corners."""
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
def gauss_seidel(b, x, x0, a, c_recip, iterations):
    """Lexicographic Gauss-Seidel for (1 + 4a) x - a * sum(neighbours of x) = x0.

    Ash's ``lin_solve``: ``iterations`` sweeps in row order, each followed by set_bnd.
    x is the initial guess on entry and the iterate on exit; x0 is read only.
    The just-updated left neighbour is added last: the sweep's loop-carried dependence then
    runs through one add, one FMA and one multiply instead of three adds, an FMA and a multiply
    (1.5x faster; the same sum, associated differently, so results differ only by rounding).
    """
    n = x.shape[0] - 2
    for _ in range(iterations):
        for j in range(1, n + 1):
            for i in range(1, n + 1):
                x[j, i] = (x0[j, i] + a * (x[j, i + 1] + x[j - 1, i] + x[j + 1, i] + x[j, i - 1])) * c_recip
        set_bnd(b, x)


SWEEP_GROUP = 5
"""Sweeps a wavefront runs together: five independent dependency chains in one inner loop."""


@jit
def _sweep_row(x, x0, a, c_recip, j, n):
    """One sweep of row j, left to right: gauss_seidel's cell update, the same expression."""
    for i in range(1, n + 1):
        x[j, i] = (x0[j, i] + a * (x[j, i + 1] + x[j - 1, i] + x[j + 1, i] + x[j, i - 1])) * c_recip


@jit
def _sweep_rows5(x, x0, a, c_recip, j, n):
    """Rows j, j-2, j-4, j-6, j-8, each one sweep later than the last, cell i of each in turn:
    the five rows share no cell of their stencils, so their chains overlap in the core."""
    j1 = j - 2
    j2 = j - 4
    j3 = j - 6
    j4 = j - 8
    for i in range(1, n + 1):
        x[j, i] = (x0[j, i] + a * (x[j, i + 1] + x[j - 1, i] + x[j + 1, i] + x[j, i - 1])) * c_recip
        x[j1, i] = (x0[j1, i] + a * (x[j1, i + 1] + x[j1 - 1, i] + x[j1 + 1, i] + x[j1, i - 1])) * c_recip
        x[j2, i] = (x0[j2, i] + a * (x[j2, i + 1] + x[j2 - 1, i] + x[j2 + 1, i] + x[j2, i - 1])) * c_recip
        x[j3, i] = (x0[j3, i] + a * (x[j3, i + 1] + x[j3 - 1, i] + x[j3 + 1, i] + x[j3, i - 1])) * c_recip
        x[j4, i] = (x0[j4, i] + a * (x[j4, i + 1] + x[j4 - 1, i] + x[j4 + 1, i] + x[j4, i - 1])) * c_recip


@jit
def gauss_seidel_wavefront(b, x, x0, a, c_recip, iterations):
    """gauss_seidel, bit for bit, with its sweeps run as a wavefront (``schedule: wavefront``).

    Sweeps go in groups of SWEEP_GROUP; at step t sweep k of the group updates row t - 2k. Row
    j of sweep k reads row j - 1 of sweep k (one step earlier), row j + 1 of sweep k - 1 (one step
    earlier, not yet swept again) and its own row's cells in order, exactly what the plain loop
    gives it, so every cell sees the same operands in the same order. The ghosts follow each row:
    a row's side ghosts are set as a sweep leaves it, the bottom (top) ghost row as it leaves row
    1 (row n), and the corners, which no stencil reads, after the last sweep, all by set_bnd's
    own parts. A group's rows are loaded once for all its sweeps. A periodic box (whose first
    row reads the last row's previous sweep) runs the sweeps one after another.
    """
    n = x.shape[0] - 2
    if b == PERIODIC:  # sweep by sweep, the plain loop's order
        for _ in range(iterations):
            for j in range(1, n + 1):
                _sweep_row(x, x0, a, c_recip, j, n)
            set_bnd(b, x)
        return
    if iterations <= 0:
        return
    done = 0
    while done < iterations:
        group = min(SWEEP_GROUP, iterations - done)
        for t in range(1, n + 2 * (group - 1) + 1):
            first = max(0, (t - n + 1) // 2)  # the sweeps with a row 1 <= t - 2k <= n at this step
            last = min(group - 1, (t - 1) // 2)
            if last - first + 1 == SWEEP_GROUP:
                _sweep_rows5(x, x0, a, c_recip, t - 2 * first, n)
            else:
                for k in range(first, last + 1):
                    _sweep_row(x, x0, a, c_recip, t - 2 * k, n)
            for k in range(first, last + 1):
                wall_ghosts(b, x, t - 2 * k, n)
        done += group
    set_corners(x, n)


PROGRESS_STRIDE = 8
"""int64 slots between two stages' progress counters: each counter on a 64-byte line of its own."""


@jit
def _wavefront_group(b, x, x0, a, c_recip, group, n, stage, progress):
    """One group of ``group`` sweeps of gauss_seidel_wavefront, pipelined: the same schedule (at
    step t sweep k updates row t - 2k, then sets that row's ghosts), written out again there so
    that a run with one thread compiles no atomics and no extra kernel (this one compiled for
    about 0.8 s on a 2.0 GHz Xeon VM). After each step the group's last sweep has finished row
    t - 2(group - 1), which it publishes in progress[stage * PROGRESS_STRIDE]. A stage > 0 runs
    the group after stage - 1's, on another thread: before step t it waits until stage - 1 has
    finished row min(t + 1, n), the rows (and ghosts) its first sweep reads at row t; stage - 1
    is then past every row this step writes, so each cell sees what the plain loop gives it."""
    here = stage * PROGRESS_STRIDE
    before = here - PROGRESS_STRIDE
    for t in range(1, n + 2 * (group - 1) + 1):
        if stage > 0:
            wait_at_least(progress, before, min(t + 1, n))
        first = max(0, (t - n + 1) // 2)  # the sweeps with a row 1 <= t - 2k <= n at this step
        last = min(group - 1, (t - 1) // 2)
        if last - first + 1 == SWEEP_GROUP:
            _sweep_rows5(x, x0, a, c_recip, t - 2 * first, n)
        else:
            for k in range(first, last + 1):
                _sweep_row(x, x0, a, c_recip, t - 2 * k, n)
        for k in range(first, last + 1):
            wall_ghosts(b, x, t - 2 * k, n)
        store_release(progress, here, min(max(t - 2 * (group - 1), 0), n))


def wavefront_progress(threads: int) -> np.ndarray:
    """The progress counters gauss_seidel_wavefront_threaded hands rows with: one per thread."""
    return np.zeros(max(1, threads) * PROGRESS_STRIDE, np.int64)


@jit_parallel
def gauss_seidel_wavefront_threaded(b, x, x0, a, c_recip, iterations, progress):
    """gauss_seidel_wavefront, bit for bit, its groups pipelined over threads (one stage per
    thread, as many as ``progress`` (wavefront_progress) has counters): with 10 sweeps, thread 0
    runs sweeps 1-5 and thread 1 sweeps 6-10 a few rows behind, each row handed on by a release
    store of thread 0's progress and an acquire load in thread 1. More groups than threads run
    in rounds. Stage s waits only for stage s - 1, so a schedule that runs the stages on fewer
    threads, in order, cannot deadlock (the serial twin runs them one after another). A periodic
    box runs the serial schedule."""
    n = x.shape[0] - 2
    if b == PERIODIC or iterations <= SWEEP_GROUP:
        gauss_seidel_wavefront(b, x, x0, a, c_recip, iterations)
        return
    threads = progress.shape[0] // PROGRESS_STRIDE
    done = 0
    while done < iterations:
        stages = min(threads, (iterations - done + SWEEP_GROUP - 1) // SWEEP_GROUP)
        for s in range(stages):
            progress[s * PROGRESS_STRIDE] = 0
        for s in prange(stages):
            _wavefront_group(b, x, x0, a, c_recip, min(SWEEP_GROUP, iterations - done - s * SWEEP_GROUP), n, s,
                             progress)
        done += stages * SWEEP_GROUP
    set_corners(x, n)


@jit
def gauss_seidel_rb(b, x, x0, a, c_recip, iterations):
    """Red-black Gauss-Seidel: same system, cells with (i + j) even first, then odd.

    Cells of one colour depend only on the other colour, so each half-sweep's rows are
    independent of each other and of the order they are visited in. A row's n cells are all
    computed into ``scratch`` with unit stride (so LLVM vectorises it), then only this colour's
    are stored back: a stride-2 loop stores scalars and did not vectorise (2-3x slower). The row
    is written inline on the 2D arrays: as a helper over four row views it was 3.4x slower at
    32^2, 2.1x at 128^2 and 1.13x at 1024^2, for the same bits.
    """
    n = x.shape[0] - 2
    scratch = np.empty(n + 2, x.dtype)
    for _ in range(iterations):
        for colour in range(2):
            for j in range(1, n + 1):
                parity = (j + colour) & 1
                for i in range(1, n + 1):
                    scratch[i] = (x0[j, i] + a * (x[j, i + 1] + x[j - 1, i] + x[j + 1, i] + x[j, i - 1])) * c_recip
                for i in range(1, n + 1):
                    if ((i + parity) & 1) == 0:
                        x[j, i] = scratch[i]
        set_bnd(b, x)


@jit_parallel
def gauss_seidel_rb_parallel(b, x, x0, a, c_recip, iterations, blocks):
    """gauss_seidel_rb with each half-sweep's rows split into ``blocks`` blocks (bit-identical).

    ``blocks`` is an argument (the thread count) rather than ``numba.get_num_threads()``:
    that call is a dynamic global, which makes numba refuse to cache the kernel.
    """
    n = x.shape[0] - 2
    blocks = max(1, min(blocks, n))
    for _ in range(iterations):
        for colour in range(2):
            for t in prange(blocks):
                scratch = np.empty(n + 2, x.dtype)
                for j in range(1 + t * n // blocks, 1 + (t + 1) * n // blocks):
                    parity = (j + colour) & 1  # gauss_seidel_rb's row, the same expression
                    for i in range(1, n + 1):
                        scratch[i] = (x0[j, i] + a * (x[j, i + 1] + x[j - 1, i] + x[j + 1, i] + x[j, i - 1])) * c_recip
                    for i in range(1, n + 1):
                        if ((i + parity) & 1) == 0:
                            x[j, i] = scratch[i]
        set_bnd(b, x)


@jit
def divergence(u, v, div, p, half_h):
    """First half of Stam's project: div = -h/2 (du/dx + dv/dy) by central differences, p = 0.

    half_h is 0.5 / n in the state's dtype. div and p are overwritten (boundaries set too).
    """
    n = u.shape[0] - 2
    for j in range(1, n + 1):
        for i in range(1, n + 1):
            div[j, i] = -half_h * (u[j, i + 1] - u[j, i - 1] + v[j + 1, i] - v[j - 1, i])
            p[j, i] = 0.0
    set_bnd(np.int64(SCALAR), div)  # np.int64: a global would compile a Literal[int] variant
    set_bnd(np.int64(SCALAR), p)


@jit
def _divergence_rows(u, v, div, p, half_h, j0, j1):
    """divergence's rows j0 <= j < j1 (no ghosts), for the threaded kernel: the serial one keeps
    its loop inline, so that one thread compiles no extra kernel."""
    n = u.shape[0] - 2
    for j in range(j0, j1):
        for i in range(1, n + 1):
            div[j, i] = -half_h * (u[j, i + 1] - u[j, i - 1] + v[j + 1, i] - v[j - 1, i])
            p[j, i] = 0.0


@jit_parallel
def divergence_threaded(u, v, div, p, half_h, blocks):
    """divergence, bit for bit, its rows in ``blocks`` blocks over the threads."""
    n = u.shape[0] - 2
    blocks = max(1, min(blocks, n))
    for t in prange(blocks):
        _divergence_rows(u, v, div, p, half_h, 1 + t * n // blocks, 1 + (t + 1) * n // blocks)
    set_bnd(np.int64(SCALAR), div)
    set_bnd(np.int64(SCALAR), p)


@jit
def subtract_gradient(u, v, p, half_n, bx, by):
    """Last half of Stam's project: (u, v) -= grad p by central differences; walls reset
    (set_bnd with bx for u, by for v).

    half_n is 0.5 * n in the state's dtype.
    """
    n = u.shape[0] - 2
    for j in range(1, n + 1):
        for i in range(1, n + 1):
            u[j, i] -= half_n * (p[j, i + 1] - p[j, i - 1])
            v[j, i] -= half_n * (p[j + 1, i] - p[j - 1, i])
    set_bnd(bx, u)
    set_bnd(by, v)


@jit
def _subtract_rows(u, v, p, half_n, j0, j1):
    """subtract_gradient's rows j0 <= j < j1 (no ghosts), for the threaded kernel (as
    _divergence_rows)."""
    n = u.shape[0] - 2
    for j in range(j0, j1):
        for i in range(1, n + 1):
            u[j, i] -= half_n * (p[j, i + 1] - p[j, i - 1])
            v[j, i] -= half_n * (p[j + 1, i] - p[j - 1, i])


@jit_parallel
def subtract_gradient_threaded(u, v, p, half_n, bx, by, blocks):
    """subtract_gradient, bit for bit, its rows in ``blocks`` blocks over the threads."""
    n = u.shape[0] - 2
    blocks = max(1, min(blocks, n))
    for t in prange(blocks):
        _subtract_rows(u, v, p, half_n, 1 + t * n // blocks, 1 + (t + 1) * n // blocks)
    set_bnd(bx, u)
    set_bnd(by, v)


@jit
def add_source(x, source, dt):
    """Stam's add_source: x += dt * source, element by element (any shape, contiguous)."""
    flat = x.reshape(-1)
    rate = source.reshape(-1)
    for k in range(flat.shape[0]):
        flat[k] += dt * rate[k]


@jit
def decay(x, rate, dt):
    """A sink: x *= max(0, 1 - dt * rate), element by element (the same shape as add_source's)."""
    flat = x.reshape(-1)
    k_rate = rate.reshape(-1)
    zero = x.dtype.type(0.0)
    one = x.dtype.type(1.0)
    for k in range(flat.shape[0]):
        keep = one - dt * k_rate[k]
        flat[k] *= keep if keep > zero else zero


@jit
def clamp_share(part, whole):
    """0 <= part <= whole, cell by cell (a second fluid's dye within its density): what a
    nonlinear limiter applied to each field alone (MacCormack's) does not keep."""
    zero = part.dtype.type(0.0)
    flat = part.reshape(-1)
    limit = whole.reshape(-1)
    for k in range(flat.shape[0]):  # any shape, contiguous (the grid's (n+2)^2, the quadtree's rows)
        value = flat[k]
        if value < zero:
            value = zero
        if value > limit[k]:
            value = limit[k]
        flat[k] = value


@jit
def copy_into(dst, src):
    """dst[...] = src[...] for two (n+2, n+2) arrays, without a temporary."""
    for j in range(src.shape[0]):
        for i in range(src.shape[1]):
            dst[j, i] = src[j, i]


@jit
def max_abs_divergence(u, v, margin=0):
    """max over fluid cells of |du/dx + dv/dy| by central differences, in 1/time (h = 1/n);
    ``margin`` > 0 leaves out the cells within that many cells of a wall (the core's divergence)."""
    n = u.shape[0] - 2
    worst = 0.0
    for j in range(1 + margin, n + 1 - margin):
        for i in range(1 + margin, n + 1 - margin):
            d = abs(0.5 * n * (np.float64(u[j, i + 1]) - u[j, i - 1] + np.float64(v[j + 1, i]) - v[j - 1, i]))
            if d > worst:
                worst = d
    return worst


@jit
def field_summary(d, u, v):
    """(mass, kinetic energy, min density, max density, max |velocity component|, all finite).

    Sums over fluid cells in float64 with cell area h^2 = 1/n^2 (unit domain, unit fluid density).
    """
    n = d.shape[0] - 2
    mass = 0.0
    energy = 0.0
    d_min = np.inf
    d_max = -np.inf
    speed = 0.0
    finite = True
    for j in range(1, n + 1):
        for i in range(1, n + 1):
            dj = np.float64(d[j, i])
            uj = np.float64(u[j, i])
            vj = np.float64(v[j, i])
            if not (np.isfinite(dj) and np.isfinite(uj) and np.isfinite(vj)):
                finite = False
            mass += dj
            energy += uj * uj + vj * vj
            d_min = min(d_min, dj)
            d_max = max(d_max, dj)
            speed = max(speed, abs(uj), abs(vj))
    area = 1.0 / (n * n)
    return mass * area, 0.5 * energy * area, d_min, d_max, speed, finite
