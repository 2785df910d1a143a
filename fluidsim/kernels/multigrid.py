"""Geometric multigrid for Stam's linear solves, (k + 4a) x - a * sum(neighbours of x) = rhs.

Diffusion is k = 1, a = dt nu n^2; the pressure is k = 0, a = 1 (Stam's 4p - sum p = div). On the
grid of twice the spacing the same equation holds with a / 4 and the restricted residual (the
mean of the four fine cells) as its right-hand side, for both. A V-cycle smooths with Stam's
Gauss-Seidel (``gauss_seidel.gauss_seidel``, walls applied after every sweep), restricts the residual,
solves the coarse error equation the same way down to a grid of at most 4 x 4 cells (or an odd
side), and adds the bilinear interpolation of the coarse error back. The cycle is orchestrated
by the solver in Python over these kernels, one level at a time.
"""
from ._jit import jit
from .boundaries import set_bnd


@jit
def restrict_residual(b, x, rhs, a, diag, coarse_rhs, coarse_x):
    """coarse_rhs = the 2x2 mean of rhs - (diag x - a sum(neighbours)) over each coarse cell;
    coarse_x = 0 (the error's first guess). x, rhs: (n+2)^2; coarse: (n/2+2)^2."""
    n = x.shape[0] - 2
    m = n // 2
    quarter = x.dtype.type(0.25)
    for J in range(1, m + 1):
        for I in range(1, m + 1):
            total = x.dtype.type(0.0)
            for dj in range(2):
                j = 2 * J - 1 + dj
                for di in range(2):
                    i = 2 * I - 1 + di
                    total += rhs[j, i] - (diag * x[j, i] - a * (x[j, i + 1] + x[j - 1, i] + x[j + 1, i] + x[j, i - 1]))
            coarse_rhs[J, I] = quarter * total
    for J in range(m + 2):
        for I in range(m + 2):
            coarse_x[J, I] = 0.0
    set_bnd(b, coarse_rhs)


@jit
def prolong_add(b, coarse, x):
    """x += bilinear interpolation of the coarse error (cell-centred: 9/16, 3/16, 3/16, 1/16 of
    the four nearest coarse cells, the coarse ghosts serving at the walls); walls reset."""
    n = x.shape[0] - 2
    m = n // 2
    w0, w1, w2, w3 = (x.dtype.type(9.0 / 16.0), x.dtype.type(3.0 / 16.0), x.dtype.type(3.0 / 16.0),
                      x.dtype.type(1.0 / 16.0))
    for J in range(1, m + 1):
        for I in range(1, m + 1):
            c = coarse[J, I]
            for dj in range(2):
                sj = -1 if dj == 0 else 1
                j = 2 * J - 1 + dj
                for di in range(2):
                    si = -1 if di == 0 else 1
                    i = 2 * I - 1 + di
                    x[j, i] += (w0 * c + w1 * coarse[J, I + si] + w2 * coarse[J + sj, I]
                                + w3 * coarse[J + sj, I + si])
    set_bnd(b, x)


@jit
def residual_norm(x, rhs, a, diag):
    """max |rhs - (diag x - a sum(neighbours))| over the fluid cells."""
    n = x.shape[0] - 2
    worst = 0.0
    for j in range(1, n + 1):
        for i in range(1, n + 1):
            r = abs(rhs[j, i] - (diag * x[j, i] - a * (x[j, i + 1] + x[j - 1, i] + x[j + 1, i] + x[j, i - 1])))
            if r > worst:
                worst = r
    return worst
