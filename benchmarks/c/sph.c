/* C baseline of fluidsim's SPH step (fluidsim/algorithms/sph/physics.py + kernels/{cells,sph}.py): the
 * same stages, CSR neighbour lists, kernels and operation order, in double.
 *   mode 0  brute force: all pairs
 *   mode 1  linked cells, particle data permuted into cell order (what fluidsim does)
 *   mode 2  linked cells, particles kept in insertion order (cell lists index into them)
 * Build: cc -O3 -march=native -fopenmp -shared -fPIC sph.c -o libsph.so -lm
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    int n, mode, cells_x, walls;
    double h, h2, cell_size, mass, rest, stiffness, mu, gx, gy, size, damping;
    double poly6, spiky, visc;
    double *x, *y, *vx, *vy, *rho, *p, *ax, *ay, *spare;
    long *ids, *cell, *cell_count, *cell_start, *order, *fill, *counts, *offsets, *spare_ids;
    unsigned int *neighbours;  /* uint32, as fluidsim's */
    long capacity;
} sph_t;

static int cell_of(double v, double cs, int cells) {
    double c = v / cs;
    if (!(c >= 0.0)) return 0;
    if (c >= cells) return cells - 1;
    return (int)c;
}

sph_t *sph_create(int mode, int n, const double *x, const double *y, const double *vx, const double *vy,
                  double h, double mass, double rest, double stiffness, double mu, double gx, double gy,
                  double size, double damping, int walls, int cells_x) {
    sph_t *s = calloc(1, sizeof(sph_t));
    s->n = n; s->mode = mode; s->h = h; s->h2 = h * h; s->mass = mass; s->rest = rest; s->stiffness = stiffness;
    s->mu = mu; s->gx = gx; s->gy = gy; s->size = size; s->damping = damping; s->walls = walls;
    s->cells_x = cells_x; s->cell_size = size / cells_x;
    s->poly6 = 4.0 / (M_PI * pow(h, 8)); s->spiky = 30.0 / (M_PI * pow(h, 5)); s->visc = 40.0 / (M_PI * pow(h, 5));
    size_t bytes = sizeof(double) * (size_t)n;
    s->x = malloc(bytes); s->y = malloc(bytes); s->vx = malloc(bytes); s->vy = malloc(bytes);
    memcpy(s->x, x, bytes); memcpy(s->y, y, bytes); memcpy(s->vx, vx, bytes); memcpy(s->vy, vy, bytes);
    s->rho = malloc(bytes); s->p = malloc(bytes); s->ax = malloc(bytes); s->ay = malloc(bytes); s->spare = malloc(bytes);
    s->ids = malloc(sizeof(long) * n); s->spare_ids = malloc(sizeof(long) * n);
    for (long i = 0; i < n; i++) s->ids[i] = i;
    long cells = (long)cells_x * cells_x;
    s->cell = malloc(sizeof(long) * n); s->order = malloc(sizeof(long) * n);
    s->cell_count = malloc(sizeof(long) * cells); s->cell_start = malloc(sizeof(long) * cells); s->fill = malloc(sizeof(long) * cells);
    s->counts = malloc(sizeof(long) * n); s->offsets = malloc(sizeof(long) * (n + 1));
    s->capacity = 16L * n + 16; s->neighbours = malloc(sizeof(unsigned int) * s->capacity);
    return s;
}

void sph_free(sph_t *s) {
    free(s->x); free(s->y); free(s->vx); free(s->vy); free(s->rho); free(s->p); free(s->ax); free(s->ay);
    free(s->spare); free(s->ids); free(s->spare_ids); free(s->cell); free(s->order); free(s->cell_count);
    free(s->cell_start); free(s->fill); free(s->counts); free(s->offsets); free(s->neighbours); free(s);
}

static void permute_d(const long *order, double **data, double **spare, long n) {
    double *src = *data, *dst = *spare;
    for (long k = 0; k < n; k++) dst[k] = src[order[k]];
    *data = dst; *spare = src;
}

static void bin(sph_t *s) {
    int cx = s->cells_x; long cells = (long)cx * cx, n = s->n;
    memset(s->cell_count, 0, sizeof(long) * cells);
    for (long i = 0; i < n; i++) {
        long c = (long)cell_of(s->y[i], s->cell_size, cx) * cx + cell_of(s->x[i], s->cell_size, cx);
        s->cell[i] = c; s->cell_count[c]++;
    }
    long total = 0;
    for (long c = 0; c < cells; c++) { s->cell_start[c] = total; total += s->cell_count[c]; }
    memcpy(s->fill, s->cell_start, sizeof(long) * cells);
    for (long i = 0; i < n; i++) s->order[s->fill[s->cell[i]]++] = i;
    if (s->mode == 1) {
        permute_d(s->order, &s->x, &s->spare, n);
        permute_d(s->order, &s->y, &s->spare, n);
        permute_d(s->order, &s->vx, &s->spare, n);
        permute_d(s->order, &s->vy, &s->spare, n);
        for (long k = 0; k < n; k++) s->spare_ids[k] = s->ids[s->order[k]];
        long *t = s->ids; s->ids = s->spare_ids; s->spare_ids = t;
    }
}

/* visit the candidates of i: in cell order the cell range indexes particles directly (mode 1),
 * in insertion order it indexes `order` (mode 2) */
#define FOR_CANDIDATES(s, i, j, ...)                                                           \
    do {                                                                                       \
        int cx_ = cell_of(s->x[i], s->cell_size, s->cells_x), cy_ = cell_of(s->y[i], s->cell_size, s->cells_x); \
        int lo_y = cy_ > 0 ? cy_ - 1 : 0, hi_y = cy_ + 2 < s->cells_x ? cy_ + 2 : s->cells_x;      \
        int lo_x = cx_ > 0 ? cx_ - 1 : 0, hi_x = cx_ + 2 < s->cells_x ? cx_ + 2 : s->cells_x;      \
        for (int ny = lo_y; ny < hi_y; ny++)                                                   \
            for (int nx = lo_x; nx < hi_x; nx++) {                                             \
                long c_ = (long)ny * s->cells_x + nx;                                          \
                for (long k_ = s->cell_start[c_]; k_ < s->cell_start[c_] + s->cell_count[c_]; k_++) { \
                    long j = s->mode == 1 ? k_ : s->order[k_];                                  \
                    __VA_ARGS__                                                                \
                }                                                                              \
            }                                                                                  \
    } while (0)

static void neighbours(sph_t *s) {
    long n = s->n; double h2 = s->h2;
    const double *x = s->x, *y = s->y;
    if (s->mode == 0) {
#pragma omp parallel for schedule(static)
        for (long i = 0; i < n; i++) {
            long found = 0;
            for (long j = 0; j < n; j++) { double dx = x[i] - x[j], dy = y[i] - y[j]; if (dx * dx + dy * dy < h2) found++; }
            s->counts[i] = found - 1;
        }
    } else {
        bin(s);
        x = s->x; y = s->y;
#pragma omp parallel for schedule(static)
        for (long i = 0; i < n; i++) {
            long found = 0;
            FOR_CANDIDATES(s, i, j, { double dx = x[i] - x[j], dy = y[i] - y[j]; if (dx * dx + dy * dy < h2 && j != i) found++; });
            s->counts[i] = found;
        }
    }
    long total = 0; s->offsets[0] = 0;
    for (long i = 0; i < n; i++) { total += s->counts[i]; s->offsets[i + 1] = total; }
    if (total > s->capacity) { s->capacity = total + total / 4 + 16; free(s->neighbours); s->neighbours = malloc(sizeof(unsigned int) * s->capacity); }
    unsigned int *nb = s->neighbours;
    if (s->mode == 0) {
#pragma omp parallel for schedule(static)
        for (long i = 0; i < n; i++) {
            long k = s->offsets[i];
            for (long j = 0; j < n; j++) { double dx = x[i] - x[j], dy = y[i] - y[j]; if (dx * dx + dy * dy < h2 && j != i) nb[k++] = (unsigned int)j; }
        }
    } else {
#pragma omp parallel for schedule(static)
        for (long i = 0; i < n; i++) {
            long k = s->offsets[i];
            FOR_CANDIDATES(s, i, j, { double dx = x[i] - x[j], dy = y[i] - y[j]; if (dx * dx + dy * dy < h2 && j != i) nb[k++] = (unsigned int)j; });
        }
    }
}

static void density(sph_t *s) {
    long n = s->n; double h2 = s->h2, self = s->mass * s->poly6 * h2 * h2 * h2;
#pragma omp parallel for schedule(static)
    for (long i = 0; i < n; i++) {
        double total = self;
        for (long k = s->offsets[i]; k < s->offsets[i + 1]; k++) {
            long j = s->neighbours[k];
            double dx = s->x[i] - s->x[j], dy = s->y[i] - s->y[j], r2 = dx * dx + dy * dy;
            if (r2 < h2) { double d = h2 - r2; total += s->mass * (s->poly6 * d * d * d); }
        }
        s->rho[i] = total; s->p[i] = s->stiffness * (total - s->rest);
    }
}

static void forces(sph_t *s) {
    long n = s->n; double h = s->h;
#pragma omp parallel for schedule(static)
    for (long i = 0; i < n; i++) {
        double fx = 0, fy = 0;
        for (long k = s->offsets[i]; k < s->offsets[i + 1]; k++) {
            long j = s->neighbours[k];
            double dx = s->x[i] - s->x[j], dy = s->y[i] - s->y[j], r = sqrt(dx * dx + dy * dy);
            double rho_ij = s->rho[i] * s->rho[j];
            double g = (r >= h || !(r > 0.0)) ? 0.0 : s->spiky * (h - r) * (h - r) / r;
            double pressure = s->mass * (s->p[i] + s->p[j]) / (2.0 * rho_ij) * g;
            fx += pressure * dx; fy += pressure * dy;
            double lap = r >= h ? 0.0 : s->visc * (h - r);
            double viscous = s->mu * s->mass / rho_ij * lap;
            fx += viscous * (s->vx[j] - s->vx[i]); fy += viscous * (s->vy[j] - s->vy[i]);
        }
        s->ax[i] = fx + s->gx; s->ay[i] = fy + s->gy;
    }
}

static void integrate(sph_t *s, double dt) {
    long n = s->n; double size = s->size, damping = s->damping;
#pragma omp parallel for schedule(static)
    for (long i = 0; i < n; i++) {
        s->vx[i] += dt * s->ax[i]; s->vy[i] += dt * s->ay[i];
        s->x[i] += dt * s->vx[i]; s->y[i] += dt * s->vy[i];
        if (s->walls) {
            if (!(s->x[i] >= 0.0)) { s->x[i] = 0.0; s->vx[i] = -damping * s->vx[i]; }
            else if (s->x[i] > size) { s->x[i] = size; s->vx[i] = -damping * s->vx[i]; }
            if (!(s->y[i] >= 0.0)) { s->y[i] = 0.0; s->vy[i] = -damping * s->vy[i]; }
            else if (s->y[i] > size) { s->y[i] = size; s->vy[i] = -damping * s->vy[i]; }
        }
    }
}

void sph_step(sph_t *s, double dt) {
    neighbours(s);
    density(s);
    forces(s);
    integrate(s, dt);
}

/* x, y, vx, vy in the original particle order */
void sph_export(sph_t *s, double *x, double *y, double *vx, double *vy) {
    for (long k = 0; k < s->n; k++) {
        long i = s->ids[k];
        x[i] = s->x[k]; y[i] = s->y[k]; vx[i] = s->vx[k]; vy[i] = s->vy[k];
    }
}

long sph_pairs(sph_t *s) { return s->offsets[s->n]; }

#ifdef _OPENMP
#include <omp.h>
void sph_set_threads(int threads) { omp_set_num_threads(threads); }
#else
void sph_set_threads(int threads) { (void)threads; }
#endif
