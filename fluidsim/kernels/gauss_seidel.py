"""Gauss-Seidel sweeps of (1 + 4a) x - a * sum(neighbours of x) = x0 on an (n+2) x (n+2) cell-centred grid.

The grid's layout, the dtype rule and the references: fluidsim.kernels.boundaries.

Four orders of the same sweep (the wavefront also skewed: its rows in flight 8 columns apart, and
wide: ten sweeps in flight; the same bits): plain (Stam's lexicographic loop), wavefront (its bits,
five sweeps at a time; pipelined over threads), red-black (vectorised and threaded), and masked
(fluid cells only, for obstacles).
The masked kernels model obstacles (``fluid``, ``solids``, ``solid_start``: fluidsim.kernels.boundaries).
"""
import numpy as np
from numba import prange

from ._jit import jit, jit_parallel, jit_variants
from .atomics import store_release, wait_at_least
from .boundaries import PERIODIC, apply_solids, set_bnd, set_corners, wall_ghosts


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
def _sweep_span(x, x0, a, c_recip, j, lo, hi):
    """Cells lo..hi of row j, left to right: gauss_seidel's cell update, the same expression."""
    for i in range(lo, hi + 1):
        x[j, i] = (x0[j, i] + a * (x[j, i + 1] + x[j - 1, i] + x[j + 1, i] + x[j, i - 1])) * c_recip


@jit
def _sweep_row(x, x0, a, c_recip, j, n):
    """One sweep of row j, left to right (all of it: _sweep_span's cells 1..n)."""
    _sweep_span(x, x0, a, c_recip, j, 1, n)


@jit
def _sweep_rows5(x, x0, a, c_recip, j, n):
    """Rows j, j-2, j-4, j-6, j-8, each one sweep later than the last, cell i of each in turn:
    the five rows share no cell of their stencils, so their chains overlap in the core. Each row's
    new value is also kept in a register as the next cell's left neighbour (the value stored, so
    the same bits): loaded back from memory, each chain ran through a store-to-load forward,
    which LLVM keeps because it cannot prove the rows do not alias (on an AMD EPYC the solve
    alone ran 1.6-1.8x faster at 128^2 and 1024^2)."""
    ftype = x.dtype.type  # the carried value rounded as the store rounds it, whatever a's type
    j1 = j - 2
    j2 = j - 4
    j3 = j - 6
    j4 = j - 8
    left0 = x[j, 0]
    left1 = x[j1, 0]
    left2 = x[j2, 0]
    left3 = x[j3, 0]
    left4 = x[j4, 0]
    for i in range(1, n + 1):
        left0 = ftype((x0[j, i] + a * (x[j, i + 1] + x[j - 1, i] + x[j + 1, i] + left0)) * c_recip)
        x[j, i] = left0
        left1 = ftype((x0[j1, i] + a * (x[j1, i + 1] + x[j1 - 1, i] + x[j1 + 1, i] + left1)) * c_recip)
        x[j1, i] = left1
        left2 = ftype((x0[j2, i] + a * (x[j2, i + 1] + x[j2 - 1, i] + x[j2 + 1, i] + left2)) * c_recip)
        x[j2, i] = left2
        left3 = ftype((x0[j3, i] + a * (x[j3, i + 1] + x[j3 - 1, i] + x[j3 + 1, i] + left3)) * c_recip)
        x[j3, i] = left3
        left4 = ftype((x0[j4, i] + a * (x[j4, i + 1] + x[j4 - 1, i] + x[j4 + 1, i] + left4)) * c_recip)
        x[j4, i] = left4


WIDE_GROUP = 10
"""Sweeps the wide wavefront (``schedule: wavefront10``) runs together: ten chains, one pass over
the arrays for the essay's ten sweeps where the five-sweep wavefront makes two."""


@jit
def _sweep_rows10(x, x0, a, c_recip, j, n):
    """Rows j, j-2, ..., j-18, each one sweep later than the last, cell i of each in turn
    (_sweep_rows5's step for ten sweeps in flight: the ten rows share no cell of their stencils)."""
    ftype = x.dtype.type  # the carried value rounded as the store rounds it, whatever a's type
    j1 = j - 2
    j2 = j - 4
    j3 = j - 6
    j4 = j - 8
    j5 = j - 10
    j6 = j - 12
    j7 = j - 14
    j8 = j - 16
    j9 = j - 18
    left0 = x[j, 0]
    left1 = x[j1, 0]
    left2 = x[j2, 0]
    left3 = x[j3, 0]
    left4 = x[j4, 0]
    left5 = x[j5, 0]
    left6 = x[j6, 0]
    left7 = x[j7, 0]
    left8 = x[j8, 0]
    left9 = x[j9, 0]
    for i in range(1, n + 1):
        left0 = ftype((x0[j, i] + a * (x[j, i + 1] + x[j - 1, i] + x[j + 1, i] + left0)) * c_recip)
        x[j, i] = left0
        left1 = ftype((x0[j1, i] + a * (x[j1, i + 1] + x[j1 - 1, i] + x[j1 + 1, i] + left1)) * c_recip)
        x[j1, i] = left1
        left2 = ftype((x0[j2, i] + a * (x[j2, i + 1] + x[j2 - 1, i] + x[j2 + 1, i] + left2)) * c_recip)
        x[j2, i] = left2
        left3 = ftype((x0[j3, i] + a * (x[j3, i + 1] + x[j3 - 1, i] + x[j3 + 1, i] + left3)) * c_recip)
        x[j3, i] = left3
        left4 = ftype((x0[j4, i] + a * (x[j4, i + 1] + x[j4 - 1, i] + x[j4 + 1, i] + left4)) * c_recip)
        x[j4, i] = left4
        left5 = ftype((x0[j5, i] + a * (x[j5, i + 1] + x[j5 - 1, i] + x[j5 + 1, i] + left5)) * c_recip)
        x[j5, i] = left5
        left6 = ftype((x0[j6, i] + a * (x[j6, i + 1] + x[j6 - 1, i] + x[j6 + 1, i] + left6)) * c_recip)
        x[j6, i] = left6
        left7 = ftype((x0[j7, i] + a * (x[j7, i + 1] + x[j7 - 1, i] + x[j7 + 1, i] + left7)) * c_recip)
        x[j7, i] = left7
        left8 = ftype((x0[j8, i] + a * (x[j8, i + 1] + x[j8 - 1, i] + x[j8 + 1, i] + left8)) * c_recip)
        x[j8, i] = left8
        left9 = ftype((x0[j9, i] + a * (x[j9, i + 1] + x[j9 - 1, i] + x[j9 + 1, i] + left9)) * c_recip)
        x[j9, i] = left9


SKEW = 8
"""Columns each of the skewed wavefront's rows in flight runs behind the one before it."""


@jit
def _sweep_rows5_skewed(x, x0, a, c_recip, j, n):
    """_sweep_rows5's five rows with row j - 2k running SKEW k columns behind row j. Within one
    step of the wavefront the five rows are independent (each reads rows the step does not
    write), so any interleaving of them gives the same bits; the skew puts the cells in flight on
    different cache sets where a row's pitch is close to a multiple of 4 KiB (1024^2 float32:
    4,104 bytes), so that the 16 rows the step touches stop evicting each other from the L1 cache
    (its ways are 4 KiB apart). Where n <= 4 SKEW, the rows as _sweep_rows5 runs them."""
    ftype = x.dtype.type  # the carried value rounded as the store rounds it, whatever a's type
    if n <= 4 * SKEW:
        _sweep_rows5(x, x0, a, c_recip, j, n)
        return
    j1 = j - 2
    j2 = j - 4
    j3 = j - 6
    j4 = j - 8
    _sweep_span(x, x0, a, c_recip, j, 1, 4 * SKEW)
    _sweep_span(x, x0, a, c_recip, j1, 1, 3 * SKEW)
    _sweep_span(x, x0, a, c_recip, j2, 1, 2 * SKEW)
    _sweep_span(x, x0, a, c_recip, j3, 1, SKEW)
    # unsigned indices: numba wraps a signed index that might be negative, and LLVM did not prove
    # i - k SKEW >= 0 here, so every load and store of the step paid a compare and a select
    u = np.uint64
    one = u(1)
    r0, r1, r2, r3, r4 = u(j), u(j1), u(j2), u(j3), u(j4)
    left0 = x[j, 4 * SKEW]
    left1 = x[j1, 3 * SKEW]
    left2 = x[j2, 2 * SKEW]
    left3 = x[j3, SKEW]
    left4 = x[j4, 0]
    for i in range(4 * SKEW + 1, n + 1):
        c0 = u(i)
        left0 = ftype((x0[r0, c0] + a * (x[r0, c0 + one] + x[r0 - one, c0] + x[r0 + one, c0] + left0)) * c_recip)
        x[r0, c0] = left0
        c1 = c0 - u(SKEW)
        left1 = ftype((x0[r1, c1] + a * (x[r1, c1 + one] + x[r1 - one, c1] + x[r1 + one, c1] + left1)) * c_recip)
        x[r1, c1] = left1
        c2 = c0 - u(2 * SKEW)
        left2 = ftype((x0[r2, c2] + a * (x[r2, c2 + one] + x[r2 - one, c2] + x[r2 + one, c2] + left2)) * c_recip)
        x[r2, c2] = left2
        c3 = c0 - u(3 * SKEW)
        left3 = ftype((x0[r3, c3] + a * (x[r3, c3 + one] + x[r3 - one, c3] + x[r3 + one, c3] + left3)) * c_recip)
        x[r3, c3] = left3
        c4 = c0 - u(4 * SKEW)
        left4 = ftype((x0[r4, c4] + a * (x[r4, c4 + one] + x[r4 - one, c4] + x[r4 + one, c4] + left4)) * c_recip)
        x[r4, c4] = left4
    _sweep_span(x, x0, a, c_recip, j1, n - SKEW + 1, n)
    _sweep_span(x, x0, a, c_recip, j2, n - 2 * SKEW + 1, n)
    _sweep_span(x, x0, a, c_recip, j3, n - 3 * SKEW + 1, n)
    _sweep_span(x, x0, a, c_recip, j4, n - 4 * SKEW + 1, n)


STEP = 0
"""_wavefront's variant: 0 the wavefront, 1 skewed, 2 ten wide (a module-level switch numba
freezes per variant, so each compiles only the step kernels it calls)."""


@jit_variants("STEP", five=0, skewed=1, wide=2)
def _wavefront(b, x, x0, a, c_recip, iterations):
    """gauss_seidel_wavefront's schedule, WIDE_GROUP sweeps in flight where STEP is 2, else
    SWEEP_GROUP; where STEP is 1 its full five-row steps run as _sweep_rows5_skewed. Any
    interleaving of one step's rows gives the same bits, so a step of five or ten rows takes its
    unrolled loop (a ten-wide group ramps through five rows twice) and the rest sweep row by
    row."""
    width = WIDE_GROUP if STEP == 2 else SWEEP_GROUP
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
        group = min(width, iterations - done)
        for t in range(1, n + 2 * (group - 1) + 1):
            first = max(0, (t - n + 1) // 2)  # the sweeps with a row 1 <= t - 2k <= n at this step
            last = min(group - 1, (t - 1) // 2)
            rows = last - first + 1
            if STEP == 2 and rows == WIDE_GROUP:
                _sweep_rows10(x, x0, a, c_recip, t - 2 * first, n)
            elif STEP == 1 and rows == SWEEP_GROUP:
                _sweep_rows5_skewed(x, x0, a, c_recip, t - 2 * first, n)
            elif rows == SWEEP_GROUP:
                _sweep_rows5(x, x0, a, c_recip, t - 2 * first, n)
            else:
                for k in range(first, last + 1):
                    _sweep_row(x, x0, a, c_recip, t - 2 * k, n)
            for k in range(first, last + 1):
                wall_ghosts(b, x, t - 2 * k, n)
        done += group
    set_corners(x, n)


# made here, at import: every global _wavefront reads is defined above
_wavefront_five, _wavefront_skewed, _wavefront_wide = _wavefront[0], _wavefront[1], _wavefront[2]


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
    _wavefront_five(b, x, x0, a, c_recip, iterations)


@jit
def gauss_seidel_wavefront_skewed(b, x, x0, a, c_recip, iterations):
    """gauss_seidel_wavefront, bit for bit, its five rows in flight SKEW columns apart
    (_sweep_rows5_skewed; ``schedule: skewed``)."""
    _wavefront_skewed(b, x, x0, a, c_recip, iterations)


@jit
def gauss_seidel_wavefront10(b, x, x0, a, c_recip, iterations):
    """gauss_seidel_wavefront, bit for bit, with WIDE_GROUP sweeps in flight (_sweep_rows10;
    ``schedule: wavefront10``): the essay's ten sweeps in one pass over the arrays, ten chains to
    hide a load's latency where the five-sweep wavefront has five."""
    _wavefront_wide(b, x, x0, a, c_recip, iterations)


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
def gauss_seidel_masked(b, x, x0, a, c_recip, iterations, fluid, solids):
    """gauss_seidel on fluid cells only; after each sweep, the walls and the solids' ghosts."""
    n = x.shape[0] - 2
    for _ in range(iterations):
        for j in range(1, n + 1):
            for i in range(1, n + 1):
                if fluid[j, i]:
                    x[j, i] = (x0[j, i] + a * (x[j, i + 1] + x[j - 1, i] + x[j + 1, i] + x[j, i - 1])) * c_recip
        set_bnd(b, x)
        apply_solids(b, x, fluid, solids)


MASKED_STRIDE = 3
"""Rows between consecutive sweeps of a masked wavefront: a solid's ghost in row j reads rows
j - 1..j + 1 of the last sweep, and the next sweep first reads it from row j - 1."""


@jit
def _masked_row(x, x0, a, c_recip, fluid, j, n):
    for i in range(1, n + 1):
        if fluid[j, i]:
            x[j, i] = (x0[j, i] + a * (x[j, i + 1] + x[j - 1, i] + x[j + 1, i] + x[j, i - 1])) * c_recip


@jit
def _masked_rows5(x, x0, a, c_recip, fluid, j, n):
    """Rows j, j-3, ..., j-12 a sweep apart, cell i of each in turn; a solid cell keeps its
    value (a select, so the five chains stay free of branches)."""
    j1 = j - 3
    j2 = j - 6
    j3 = j - 9
    j4 = j - 12
    for i in range(1, n + 1):
        v = (x0[j, i] + a * (x[j, i + 1] + x[j - 1, i] + x[j + 1, i] + x[j, i - 1])) * c_recip
        x[j, i] = v if fluid[j, i] else x[j, i]
        v = (x0[j1, i] + a * (x[j1, i + 1] + x[j1 - 1, i] + x[j1 + 1, i] + x[j1, i - 1])) * c_recip
        x[j1, i] = v if fluid[j1, i] else x[j1, i]
        v = (x0[j2, i] + a * (x[j2, i + 1] + x[j2 - 1, i] + x[j2 + 1, i] + x[j2, i - 1])) * c_recip
        x[j2, i] = v if fluid[j2, i] else x[j2, i]
        v = (x0[j3, i] + a * (x[j3, i + 1] + x[j3 - 1, i] + x[j3 + 1, i] + x[j3, i - 1])) * c_recip
        x[j3, i] = v if fluid[j3, i] else x[j3, i]
        v = (x0[j4, i] + a * (x[j4, i + 1] + x[j4 - 1, i] + x[j4 + 1, i] + x[j4, i - 1])) * c_recip
        x[j4, i] = v if fluid[j4, i] else x[j4, i]


@jit
def gauss_seidel_masked_wavefront(b, x, x0, a, c_recip, iterations, fluid, solids, solid_start):
    """gauss_seidel_masked, bit for bit, as a wavefront (gauss_seidel_wavefront's, with
    sweeps MASKED_STRIDE rows apart). As a sweep leaves row j it sets row j's wall ghosts (from
    row j's cells, its solids still the last sweep's, as set_bnd before apply_solids sees them),
    then the ghosts of row j - 1's solids, whose neighbours this sweep has now all passed (and of
    row n's at the last row)."""
    n = x.shape[0] - 2
    if b == PERIODIC:  # sweep by sweep, as gauss_seidel_masked
        for _ in range(iterations):
            for j in range(1, n + 1):
                _masked_row(x, x0, a, c_recip, fluid, j, n)
            set_bnd(b, x)
            apply_solids(b, x, fluid, solids)
        return
    if iterations <= 0:
        return
    done = 0
    while done < iterations:
        group = min(SWEEP_GROUP, iterations - done)
        for t in range(1, n + MASKED_STRIDE * (group - 1) + 1):
            first = max(0, (t - n + MASKED_STRIDE - 1) // MASKED_STRIDE)
            last = min(group - 1, (t - 1) // MASKED_STRIDE)
            if last - first + 1 == SWEEP_GROUP:
                _masked_rows5(x, x0, a, c_recip, fluid, t - MASKED_STRIDE * first, n)
            else:
                for k in range(first, last + 1):
                    _masked_row(x, x0, a, c_recip, fluid, t - MASKED_STRIDE * k, n)
            for k in range(first, last + 1):
                j = t - MASKED_STRIDE * k
                wall_ghosts(b, x, j, n)
                if j > 1:
                    apply_solids(b, x, fluid, solids[solid_start[j - 1]:solid_start[j]])
                if j == n:
                    apply_solids(b, x, fluid, solids[solid_start[n]:solid_start[n + 1]])
        done += group
    set_corners(x, n)
