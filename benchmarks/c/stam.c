/* C baseline of fluidsim's Eulerian frame: the same algorithm, buffers and operation order as
 * fluidsim/algorithms/eulerian/solver.py + fluidsim/kernels/{boundaries,gauss_seidel,projection,advection}.py,
 * in float (or double).
 * Build: cc -O3 -march=native -fopenmp -shared -fPIC stam.c -o libstam.so
 * ordering 0 = lexicographic Gauss-Seidel (Ash's lin_solve), 1 = red-black (OpenMP rows).
 * The updated left neighbour is summed last, as in fluidsim, to shorten the sweep's dependence chain.
 */
#include <string.h>
#ifndef real
#define real float
#endif
#define IX(i, j) ((i) + (n + 2) * (j))

static void set_bnd(int n, int b, real *x) {
    for (int k = 1; k <= n; k++) {
        x[IX(k, 0)] = b == 2 ? -x[IX(k, 1)] : x[IX(k, 1)];
        x[IX(k, n + 1)] = b == 2 ? -x[IX(k, n)] : x[IX(k, n)];
        x[IX(0, k)] = b == 1 ? -x[IX(1, k)] : x[IX(1, k)];
        x[IX(n + 1, k)] = b == 1 ? -x[IX(n, k)] : x[IX(n, k)];
    }
    x[IX(0, 0)] = (real)0.5 * (x[IX(0, 1)] + x[IX(1, 0)]);
    x[IX(0, n + 1)] = (real)0.5 * (x[IX(1, n + 1)] + x[IX(0, n)]);
    x[IX(n + 1, 0)] = (real)0.5 * (x[IX(n, 0)] + x[IX(n + 1, 1)]);
    x[IX(n + 1, n + 1)] = (real)0.5 * (x[IX(n, n + 1)] + x[IX(n + 1, n)]);
}

static void lin_solve_lex(int n, int b, real *restrict x, const real *restrict x0, real a, real c_recip, int iters) {
    for (int k = 0; k < iters; k++) {
        for (int j = 1; j <= n; j++)
            for (int i = 1; i <= n; i++)
                x[IX(i, j)] = (x0[IX(i, j)] + a * (x[IX(i + 1, j)] + x[IX(i, j - 1)] + x[IX(i, j + 1)] + x[IX(i - 1, j)])) * c_recip;
        set_bnd(n, b, x);
    }
}

static void lin_solve_rb(int n, int b, real *restrict x, const real *restrict x0, real a, real c_recip, int iters) {
    for (int k = 0; k < iters; k++) {
        for (int colour = 0; colour < 2; colour++) {
#pragma omp parallel for schedule(static)
            for (int j = 1; j <= n; j++)
                for (int i = 1 + (j + colour + 1) % 2; i <= n; i += 2)
                    x[IX(i, j)] = (x0[IX(i, j)] + a * (x[IX(i + 1, j)] + x[IX(i, j - 1)] + x[IX(i, j + 1)] + x[IX(i - 1, j)])) * c_recip;
        }
        set_bnd(n, b, x);
    }
}

static void lin_solve(int ordering, int n, int b, real *x, const real *x0, real a, real c_recip, int iters) {
    if (ordering == 0) lin_solve_lex(n, b, x, x0, a, c_recip, iters);
    else lin_solve_rb(n, b, x, x0, a, c_recip, iters);
}

static void advect(int n, int b, real *restrict d, const real *restrict d0, const real *restrict u,
                   const real *restrict v, real dt0) {
    real upper = (real)n + (real)0.5;
    for (int j = 1; j <= n; j++)
        for (int i = 1; i <= n; i++) {
            real x = (real)i - dt0 * u[IX(i, j)], y = (real)j - dt0 * v[IX(i, j)];
            if (!(x >= (real)0.5)) x = (real)0.5;
            if (x > upper) x = upper;
            if (!(y >= (real)0.5)) y = (real)0.5;
            if (y > upper) y = upper;
            int i0 = (int)x, j0 = (int)y;
            real s1 = x - i0, s0 = 1 - s1, t1 = y - j0, t0 = 1 - t1;
            d[IX(i, j)] = s0 * (t0 * d0[IX(i0, j0)] + t1 * d0[IX(i0, j0 + 1)])
                        + s1 * (t0 * d0[IX(i0 + 1, j0)] + t1 * d0[IX(i0 + 1, j0 + 1)]);
        }
    set_bnd(n, b, d);
}

static void project(int ordering, int n, real *restrict u, real *restrict v, real *restrict p, real *restrict div, int iters) {
    real half_h = (real)(0.5 / n), half_n = (real)(0.5 * n);
    for (int j = 1; j <= n; j++)
        for (int i = 1; i <= n; i++) {
            div[IX(i, j)] = -half_h * (u[IX(i + 1, j)] - u[IX(i - 1, j)] + v[IX(i, j + 1)] - v[IX(i, j - 1)]);
            p[IX(i, j)] = 0;
        }
    set_bnd(n, 0, div);
    set_bnd(n, 0, p);
    lin_solve(ordering, n, 0, p, div, (real)1, (real)0.25, iters);
    for (int j = 1; j <= n; j++)
        for (int i = 1; i <= n; i++) {
            u[IX(i, j)] -= half_n * (p[IX(i + 1, j)] - p[IX(i - 1, j)]);
            v[IX(i, j)] -= half_n * (p[IX(i, j + 1)] - p[IX(i, j - 1)]);
        }
    set_bnd(n, 1, u);
    set_bnd(n, 2, v);
}

/* One frame in the essay's order. Coefficients are computed in double and rounded to `real`,
 * as the Python solver does. */
void stam_frame(int n, real *d, real *u, real *v, real *d0, real *u0, real *v0,
                double visc, double diff, double dt, int iters, int ordering) {
    size_t bytes = sizeof(real) * (size_t)(n + 2) * (size_t)(n + 2);
    double n2 = (double)n * (double)n;
    real a_visc = (real)(dt * visc * n2), c_visc = (real)(1.0 / (1.0 + 4.0 * dt * visc * n2));
    real a_diff = (real)(dt * diff * n2), c_diff = (real)(1.0 / (1.0 + 4.0 * dt * diff * n2));
    real dt0 = (real)(dt * n);
    memcpy(u0, u, bytes);
    memcpy(v0, v, bytes);
    lin_solve(ordering, n, 1, u0, u, a_visc, c_visc, iters);
    lin_solve(ordering, n, 2, v0, v, a_visc, c_visc, iters);
    project(ordering, n, u0, v0, u, v, iters);
    advect(n, 1, u, u0, u0, v0, dt0);
    advect(n, 2, v, v0, u0, v0, dt0);
    project(ordering, n, u, v, u0, v0, iters);
    memcpy(d0, d, bytes);
    lin_solve(ordering, n, 0, d0, d, a_diff, c_diff, iters);
    advect(n, 0, d, d0, u, v, dt0);
}

#ifdef _OPENMP
#include <omp.h>
void stam_set_threads(int threads) { omp_set_num_threads(threads); }
#else
void stam_set_threads(int threads) { (void)threads; }
#endif
