/*
 * Active-set SQP for the capture problem (SPEC section 2), compiled kernel of
 * the "fast" backend. It is the C twin of solver/backends/active_set.py: same
 * variables, same phases, same tolerances, same order of decisions; only the
 * linear algebra differs (O(n) tridiagonal and pentadiagonal Cholesky here,
 * dense numpy there; a dense Cholesky here too when the Newton matrix is
 * indefinite). Read the Python module's docstring for the algorithm; comments
 * here point at the Python function each piece mirrors.
 *
 * Python API (buffer protocol, no numpy C API, the GIL is released):
 *     solve(B, n, delta (B, n) float64, table (B, 8) float64,
 *           phi_out (B, n+1) float64, iterations_out (B,) int64,
 *           converged_out (B,) uint8) -> None
 *     derive(B, n, delta, table, phi, residual_out, violation_out, lambda_out,
 *            cost_out, omega_out) -> None   (the constraint check, compiled)
 * table columns: g, lambda_min, lambda_max, omega_i_min, omega_i_max, z_bar,
 * zd_bar, z_f.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define PENALTY 1e10
#define PHASE1_MAX_ITERATIONS 100
#define PHASE2_MAX_ITERATIONS 40
#define ARMIJO 0.01
#define BACKTRACK 0.5
#define MIN_STEP 1e-8
#define PHASE1_EARLY_TOLERANCE 1e-4
#define PHASE1_STEP_TOLERANCE 1e-9
#define STATIONARITY_STOP 1e-9
#define BOUNDEDNESS_STOP 1e-12
#define MULTIPLIER_RESET 1e-6
#define SLAB_STOP 1e-13
#define RELAXED_AFTER 10
#define RELAX_FACTOR 100.0
#define DUAL_TOLERANCE 1e-10
#define SINGULAR 1e-13

enum { FREE = 0, LOWER = -1, UPPER = 1, EQUAL = 2 };
enum { NO_BLOCK = -2, SLAB = -1 };

typedef struct {
    int n, m;
    const double *delta;
    const double *a; /* delta + 1: a_j = delta_(j+1), the slab row */
    double g, z_bar, zd_bar, lambda_0, base, lower, upper, slab_lower, slab_upper;
} Problem;

typedef struct {
    /* n + 1 */
    double *phi, *root, *gphi, *hdiag, *hoff, *suffix, *inverse_root;
    /* n */
    double *t, *cube;
    /* m */
    double *v, *c, *g0, *p, *candidate, *direction, *gradient, *step, *trial;
    double *rhs, *col0, *col1, *x, *z0, *z1, *tdiag, *toff, *v2;
    double *band0, *band1, *band2, *inverse_a, *col0_t, *col1_t;
    /* m * m */
    double *kmat, *curvature;
    int *box, *new_box, *free_index, *box2;
} Work;

static double max_abs(const double *x, int m)
{
    double out = 0.0;
    for (int i = 0; i < m; i++) {
        double value = fabs(x[i]);
        if (value > out || value != value) out = value;
    }
    return out;
}

/* _Problem.phi */
static void phi_of(const Problem *pr, const double *v, double *phi)
{
    phi[0] = 0.0;
    phi[1] = pr->base;
    double running = 0.0;
    for (int j = 0; j < pr->m; j++) {
        running += pr->a[j] * v[j];
        phi[j + 2] = pr->base + running;
    }
}

/* _Problem.cost_gradient: returns 1/2 |Dv - e|^2, fills gradient */
static double cost_gradient(const Problem *pr, const double *v, double *gradient)
{
    int m = pr->m;
    double cost = 0.0;
    double previous = pr->lambda_0;
    for (int j = 0; j < m; j++) {
        double r = v[j] - previous;
        cost += r * r;
        gradient[j] = r;
        if (j > 0) gradient[j - 1] -= r;
        previous = v[j];
    }
    return 0.5 * cost;
}

/* 1/2 |Dv - e|^2 alone (the line search needs no gradient) */
static double cost_of(const Problem *pr, const double *v)
{
    double cost = 0.0, previous = pr->lambda_0;
    for (int j = 0; j < pr->m; j++) {
        double r = v[j] - previous;
        cost += r * r;
        previous = v[j];
    }
    return 0.5 * cost;
}

/* _Problem.boundedness */
static double boundedness(const Problem *pr, const double *v, Work *w)
{
    int n = pr->n;
    phi_of(pr, v, w->phi);
    double sum = 0.0, previous = 0.0;
    for (int j = 0; j < n; j++) {
        double root = sqrt(w->phi[j + 1]);
        sum += pr->delta[j] / (root + previous);
        previous = root;
    }
    return sum - (pr->zd_bar + previous * pr->z_bar) / pr->g;
}

/* _Problem.boundedness_derivatives: b, c = grad b (m), and the m x m Hessian if asked */
static double boundedness_derivatives(const Problem *pr, const double *v, Work *w, int second)
{
    /* Same formulas as the numpy twin, written with reciprocals (two divisions per interval):
     * inverse_root[k] = 1 / sqrt(phi_k), cube_j = delta_j / total_j^3. */
    int n = pr->n, m = pr->m;
    double *phi = w->phi, *root = w->root, *gphi = w->gphi, *inverse_root = w->inverse_root;
    phi_of(pr, v, phi);
    root[0] = 0.0;
    inverse_root[0] = 0.0;
    for (int k = 1; k <= n; k++) {
        root[k] = sqrt(phi[k]);
        inverse_root[k] = 1.0 / root[k];
    }
    double sum = 0.0;
    for (int j = 0; j < n; j++) {
        double inverse_total = 1.0 / (root[j + 1] + root[j]);
        double term = pr->delta[j] * inverse_total;
        sum += term;
        w->t[j] = term * inverse_total;
        w->cube[j] = w->t[j] * inverse_total;
    }
    double b = sum - (pr->zd_bar + root[n] * pr->z_bar) / pr->g;
    gphi[0] = 0.0;
    for (int k = 1; k <= n; k++) {
        double both = w->t[k - 1] + (k < n ? w->t[k] : 0.0);
        gphi[k] = -0.5 * both * inverse_root[k];
    }
    gphi[n] -= 0.5 * pr->z_bar / pr->g * inverse_root[n];
    /* c_j = a_j * sum_(k >= j+2) gphi_k */
    double tail = 0.0;
    for (int j = m - 1; j >= 0; j--) {
        tail += gphi[j + 2];
        w->c[j] = pr->a[j] * tail;
    }
    if (!second) return b;
    /* Hessian of b in phi: tridiagonal (hdiag[k], hoff[k] = H_(k, k+1)); for each interval j,
     * d2/dphi_k^2 = cube/(2 phi_k) + t/(4 phi_k^1.5) at both ends, cross = cube/(2 root root). */
    double *hdiag = w->hdiag, *hoff = w->hoff;
    for (int k = 0; k <= n; k++) hdiag[k] = hoff[k] = 0.0;
    for (int j = 0; j < n; j++) {
        double cube = w->cube[j], t = w->t[j];
        int upper = j + 1;
        double iu = inverse_root[upper];
        hdiag[upper] += (0.5 * cube + 0.25 * t * iu) * iu * iu;
        if (j >= 1) {
            double il = inverse_root[j];
            hdiag[j] += (0.5 * cube + 0.25 * t * il) * il * il;
            hoff[j] += 0.5 * cube * il * iu;
        }
    }
    hdiag[n] += 0.25 * pr->z_bar / pr->g * inverse_root[n] * inverse_root[n] * inverse_root[n];
    /* suffix[q] = sum_(l >= q) column sum of H at l */
    w->suffix[n + 1] = 0.0;
    double running = 0.0;
    for (int l = n; l >= 1; l--) {
        double column = hdiag[l] + hoff[l - 1] + (l < n ? hoff[l] : 0.0);
        running += column;
        w->suffix[l] = running;
    }
    return b;
}

/* Dense m x m Hessian of b in v (after boundedness_derivatives(..., second = 1)):
 * (T^T H T)_ij = a_i a_j (suffix[j+2] - [i == j] H_(i+1, i+2)), i <= j */
static void fill_curvature(const Problem *pr, Work *w)
{
    int m = pr->m;
    for (int i = 0; i < m; i++) {
        for (int j = i; j < m; j++) {
            double value = w->suffix[j + 2];
            if (i == j) value -= w->hoff[i + 1];
            value *= pr->a[i] * pr->a[j];
            w->curvature[i * m + j] = value;
            w->curvature[j * m + i] = value;
        }
    }
}

/* D^T D entry */
static double dtd(int m, int i, int j)
{
    if (i == j) return i == m - 1 ? 1.0 : 2.0;
    if (i - j == 1 || j - i == 1) return -1.0;
    return 0.0;
}

/* In-place Cholesky (lower) of the k x k matrix; 0 when not positive definite. */
static int cholesky(double *kmat, int k)
{
    for (int j = 0; j < k; j++) {
        double diagonal = kmat[j * k + j];
        for (int s = 0; s < j; s++) diagonal -= kmat[j * k + s] * kmat[j * k + s];
        if (!(diagonal > 0.0)) return 0;
        diagonal = sqrt(diagonal);
        kmat[j * k + j] = diagonal;
        for (int i = j + 1; i < k; i++) {
            double value = kmat[i * k + j];
            for (int s = 0; s < j; s++) value -= kmat[i * k + s] * kmat[j * k + s];
            kmat[i * k + j] = value / diagonal;
        }
    }
    return 1;
}

static void cholesky_solve(const double *factor, int k, const double *b, double *x)
{
    for (int i = 0; i < k; i++) {
        double value = b[i];
        for (int s = 0; s < i; s++) value -= factor[i * k + s] * x[s];
        x[i] = value / factor[i * k + i];
    }
    for (int i = k - 1; i >= 0; i--) {
        double value = x[i];
        for (int s = i + 1; s < k; s++) value -= factor[s * k + i] * x[s];
        x[i] = value / factor[i * k + i];
    }
}

static double dot(const double *x, const double *y, int k)
{
    double out = 0.0;
    for (int i = 0; i < k; i++) out += x[i] * y[i];
    return out;
}

/* Tridiagonal Cholesky in place: tdiag -> 1 / l_s, toff -> e_s = off_s / l_s; 0 when not PD. */
static int tridiagonal_cholesky(double *tdiag, double *toff, int k)
{
    for (int s = 0; s < k; s++) {
        double diagonal = tdiag[s];
        if (s > 0) diagonal -= toff[s - 1] * toff[s - 1];
        if (!(diagonal > 0.0)) return 0;
        double inverse = 1.0 / sqrt(diagonal);
        tdiag[s] = inverse;
        if (s < k - 1) toff[s] = toff[s] * inverse;
    }
    return 1;
}

static void tridiagonal_solve(const double *inverse, const double *e, int k, const double *b,
                              double *x)
{
    for (int s = 0; s < k; s++) x[s] = (b[s] - (s > 0 ? e[s - 1] * x[s - 1] : 0.0)) * inverse[s];
    for (int s = k - 1; s >= 0; s--)
        x[s] = (x[s] - (s < k - 1 ? e[s] * x[s + 1] : 0.0)) * inverse[s];
}

/* Pentadiagonal Cholesky in place: band0 (diagonal, becomes 1 / l_ss), band1 (s, s-1),
 * band2 (s, s-2). 0 when not positive definite. */
static int pentadiagonal_cholesky(double *band0, double *band1, double *band2, int k)
{
    for (int s = 0; s < k; s++) {
        if (s >= 2) band2[s] = band2[s] * band0[s - 2];
        if (s >= 1) {
            double value = band1[s];
            if (s >= 2) value -= band2[s] * band1[s - 1];
            band1[s] = value * band0[s - 1];
        }
        double diagonal = band0[s];
        if (s >= 1) diagonal -= band1[s] * band1[s];
        if (s >= 2) diagonal -= band2[s] * band2[s];
        if (!(diagonal > 0.0)) return 0;
        band0[s] = 1.0 / sqrt(diagonal);
    }
    return 1;
}

static void pentadiagonal_solve(const double *band0, const double *band1, const double *band2,
                                int k, const double *b, double *x)
{
    for (int s = 0; s < k; s++) {
        double value = b[s];
        if (s >= 1) value -= band1[s] * x[s - 1];
        if (s >= 2) value -= band2[s] * x[s - 2];
        x[s] = value * band0[s];
    }
    for (int s = k - 1; s >= 0; s--) {
        double value = x[s];
        if (s + 1 < k) value -= band1[s + 1] * x[s + 1];
        if (s + 2 < k) value -= band2[s + 2] * x[s + 2];
        x[s] = value * band0[s];
    }
}

/* Fused solves of up to three right-hand sides: independent recurrences interleaved, so the
 * latency-bound forward and backward sweeps overlap. x[c] receives the solution of b[c]. */
static void tridiagonal_solve_many(const double *inverse, const double *e, int k, int count,
                                   const double *const *b, double *const *x)
{
    if (count == 1) {
        tridiagonal_solve(inverse, e, k, b[0], x[0]);
        return;
    }
    double *x0 = x[0], *x1 = x[1], *x2 = count > 2 ? x[2] : x[1];
    const double *b0 = b[0], *b1 = b[1], *b2 = count > 2 ? b[2] : b[1];
    x0[0] = b0[0] * inverse[0];
    x1[0] = b1[0] * inverse[0];
    x2[0] = b2[0] * inverse[0];
    for (int s = 1; s < k; s++) {
        double es = e[s - 1], is = inverse[s];
        x0[s] = (b0[s] - es * x0[s - 1]) * is;
        x1[s] = (b1[s] - es * x1[s - 1]) * is;
        x2[s] = (b2[s] - es * x2[s - 1]) * is;
    }
    x0[k - 1] *= inverse[k - 1];
    x1[k - 1] *= inverse[k - 1];
    if (count > 2) x2[k - 1] *= inverse[k - 1];
    for (int s = k - 2; s >= 0; s--) {
        double es = e[s], is = inverse[s];
        double v0 = (x0[s] - es * x0[s + 1]) * is;
        double v1 = (x1[s] - es * x1[s + 1]) * is;
        double v2 = (x2[s] - es * x2[s + 1]) * is;
        x0[s] = v0;
        x1[s] = v1;
        if (count > 2) x2[s] = v2;
    }
}

static void pentadiagonal_solve_many(const double *band0, const double *band1, const double *band2,
                                     int k, int count, const double *const *b, double *const *x)
{
    if (count == 1) {
        pentadiagonal_solve(band0, band1, band2, k, b[0], x[0]);
        return;
    }
    double *x0 = x[0], *x1 = x[1], *x2 = count > 2 ? x[2] : x[1];
    const double *b0 = b[0], *b1 = b[1], *b2 = count > 2 ? b[2] : b[1];
    for (int s = 0; s < k; s++) {
        double v0 = b0[s], v1 = b1[s], v2 = b2[s];
        if (s >= 1) {
            double l = band1[s];
            v0 -= l * x0[s - 1];
            v1 -= l * x1[s - 1];
            v2 -= l * x2[s - 1];
        }
        if (s >= 2) {
            double l = band2[s];
            v0 -= l * x0[s - 2];
            v1 -= l * x1[s - 2];
            v2 -= l * x2[s - 2];
        }
        x0[s] = v0 * band0[s];
        x1[s] = v1 * band0[s];
        x2[s] = v2 * band0[s];
    }
    for (int s = k - 1; s >= 0; s--) {
        double v0 = x0[s], v1 = x1[s], v2 = x2[s];
        if (s + 1 < k) {
            double l = band1[s + 1];
            v0 -= l * x0[s + 1];
            v1 -= l * x1[s + 1];
            v2 -= l * x2[s + 1];
        }
        if (s + 2 < k) {
            double l = band2[s + 2];
            v0 -= l * x0[s + 2];
            v1 -= l * x1[s + 2];
            v2 -= l * x2[s + 2];
        }
        x0[s] = v0 * band0[s];
        x1[s] = v1 * band0[s];
        if (count > 2) x2[s] = v2 * band0[s];
    }
}

enum { DENSE = 0, TRIDIAGONAL = 1, PENTADIAGONAL = 2 };
enum { EQP_OK = 1, EQP_NOT_DEFINITE = 0, EQP_SINGULAR = -1 };

static void factor_solve(int mode, int k, const Work *w, const double *b, double *x)
{
    if (mode == TRIDIAGONAL)
        tridiagonal_solve(w->tdiag, w->toff, k, b, x);
    else if (mode == PENTADIAGONAL)
        pentadiagonal_solve(w->band0, w->band1, w->band2, k, b, x);
    else
        cholesky_solve(w->kmat, k, b, x);
}

static int factor(int mode, int k, Work *w)
{
    if (mode == TRIDIAGONAL) return tridiagonal_cholesky(w->tdiag, w->toff, k);
    if (mode == PENTADIAGONAL) return pentadiagonal_cholesky(w->band0, w->band1, w->band2, k);
    return cholesky(w->kmat, k);
}

/* _eqp: K x + C y = rhs, C^T x - diag(eps) y = d, C = [col0, col1][:r]. K is w->kmat (DENSE),
 * w->tdiag/toff (TRIDIAGONAL) or w->band0/1/2 (PENTADIAGONAL), factored in place.
 * Returns EQP_OK, EQP_NOT_DEFINITE (K not positive definite) or EQP_SINGULAR. */
static int eqp(int k, int mode, const double *rhs, int r, const double *col0,
               const double *col1, const double *d, const double *eps, double *x, double *y,
               Work *w)
{
    if (k == 0) {
        for (int i = 0; i < r; i++) {
            if (eps[i] == 0.0) return EQP_SINGULAR;
        }
        for (int i = 0; i < r; i++) y[i] = -d[i] / eps[i];
        return EQP_OK;
    }
    if (!factor(mode, k, w)) return EQP_NOT_DEFINITE;
    if (mode == DENSE || r == 0) {
        factor_solve(mode, k, w, rhs, x);
        if (r == 0) return EQP_OK;
        factor_solve(mode, k, w, col0, w->z0);
        if (r == 2) factor_solve(mode, k, w, col1, w->z1);
    } else {
        const double *b[3] = {rhs, col0, col1};
        double *out[3] = {x, w->z0, w->z1};
        if (mode == TRIDIAGONAL)
            tridiagonal_solve_many(w->tdiag, w->toff, k, r + 1, b, out);
        else
            pentadiagonal_solve_many(w->band0, w->band1, w->band2, k, r + 1, b, out);
    }
    double s00 = dot(col0, w->z0, k) + eps[0];
    double e0 = dot(col0, x, k) - d[0];
    if (r == 1) {
        if (fabs(s00) <= 1e-300) return EQP_SINGULAR;
        y[0] = e0 / s00;
        for (int i = 0; i < k; i++) x[i] -= w->z0[i] * y[0];
        return EQP_OK;
    }
    double s01 = dot(col0, w->z1, k);
    double s10 = dot(col1, w->z0, k);
    double s11 = dot(col1, w->z1, k) + eps[1];
    double e1 = dot(col1, x, k) - d[1];
    double det = s00 * s11 - s01 * s10;
    if (fabs(det) <= SINGULAR * (fabs(s00 * s11) + fabs(s01 * s10)) || fabs(det) <= 1e-300)
        return EQP_SINGULAR;
    y[0] = (e0 * s11 - s01 * e1) / det;
    y[1] = (s00 * e1 - s10 * e0) / det;
    for (int i = 0; i < k; i++) x[i] -= w->z0[i] * y[0] + w->z1[i] * y[1];
    return EQP_OK;
}

/* _blocking: alpha in [0, 1], *index (j, SLAB or NO_BLOCK), *side */
static double blocking(const Problem *pr, const double *v, const int *box, const double *step,
                       int slab_state, int *index, int *side)
{
    double alpha = 1.0;
    *index = NO_BLOCK;
    *side = FREE;
    for (int j = 0; j < pr->m; j++) {
        if (box[j] != FREE) continue;
        if (step[j] > 0.0 && v[j] + step[j] > pr->upper) {
            double ratio = (pr->upper - v[j]) / step[j];
            if (ratio < alpha) {
                alpha = ratio;
                *index = j;
                *side = UPPER;
            }
        } else if (step[j] < 0.0 && v[j] + step[j] < pr->lower) {
            double ratio = (pr->lower - v[j]) / step[j];
            if (ratio < alpha) {
                alpha = ratio;
                *index = j;
                *side = LOWER;
            }
        }
    }
    if (slab_state == FREE) {
        double now = dot(pr->a, v, pr->m);
        double rate = dot(pr->a, step, pr->m);
        if (rate > 0.0 && now + rate > pr->slab_upper) {
            double ratio = (pr->slab_upper - now) / rate;
            if (ratio < alpha) {
                alpha = ratio;
                *index = SLAB;
                *side = UPPER;
            }
        } else if (rate < 0.0 && now + rate < pr->slab_lower) {
            double ratio = (pr->slab_lower - now) / rate;
            if (ratio < alpha) {
                alpha = ratio;
                *index = SLAB;
                *side = LOWER;
            }
        }
    }
    return alpha > 0.0 ? alpha : 0.0;
}

static double bound_of(const Problem *pr, int side) { return side == UPPER ? pr->upper : pr->lower; }

static double slab_target(const Problem *pr, int slab_state)
{
    return slab_state == LOWER ? pr->slab_lower : pr->slab_upper;
}

/* _worst_multiplier: index (j, SLAB or NO_BLOCK) */
static int worst_multiplier(const double *gradient, const int *box, int m, int slab_state,
                            double nu, double tolerance)
{
    double worst = tolerance;
    int index = NO_BLOCK;
    for (int j = 0; j < m; j++) {
        if (box[j] != LOWER && box[j] != UPPER) continue;
        double violation = box[j] == LOWER ? -gradient[j] : gradient[j];
        if (violation > worst) {
            worst = violation;
            index = j;
        }
    }
    if (slab_state == LOWER || slab_state == UPPER) {
        double violation = slab_state == UPPER ? -nu : nu;
        if (violation > worst) index = SLAB;
    }
    return index;
}

/* _qp: fills w->p, box (in/out), returns w; slab_state in/out */
static double qp(const Problem *pr, const double *v, double b, Work *w, int *box, int *slab_state)
{
    int m = pr->m;
    double *p = w->p, *c = w->c, *g0 = w->g0;
    for (int j = 0; j < m; j++) p[j] = 0.0;
    double multiplier = PENALTY * b;
    double scale = 1.0 + max_abs(g0, m) + PENALTY * fabs(b) * max_abs(c, m);
    for (int iteration = 0; iteration < 10 * (m + 1); iteration++) {
        int k = 0;
        double c_fixed = 0.0, a_fixed = 0.0;
        for (int j = 0; j < m; j++) {
            if (box[j] == FREE) {
                w->free_index[k++] = j;
            } else {
                c_fixed += c[j] * p[j];
                a_fixed += pr->a[j] * p[j];
            }
        }
        double d[2], eps[2];
        d[0] = -b - c_fixed;
        eps[0] = 1.0 / PENALTY;
        int r = 1;
        if (*slab_state != FREE && k > 0) {
            d[1] = slab_target(pr, *slab_state) - dot(pr->a, v, m) - a_fixed;
            eps[1] = 0.0;
            r = 2;
        }
        /* D^T D restricted to the free set: diagonal 2 (1 for the last variable), -1 between
         * free neighbours; fixed neighbours couple through -p. */
        for (int s = 0; s < k; s++) {
            int i = w->free_index[s];
            double coupling = 0.0;
            if (i > 0 && box[i - 1] != FREE) coupling -= p[i - 1];
            if (i < m - 1 && box[i + 1] != FREE) coupling -= p[i + 1];
            w->rhs[s] = -(g0[i] + coupling);
            w->col0[s] = c[i];
            w->col1[s] = pr->a[i];
            w->tdiag[s] = i == m - 1 ? 1.0 : 2.0;
            w->toff[s] = s < k - 1 && w->free_index[s + 1] == i + 1 ? -1.0 : 0.0;
        }
        double y[2] = {0.0, 0.0};
        if (eqp(k, TRIDIAGONAL, w->rhs, r, w->col0, w->col1, d, eps, w->x, y, w) != EQP_OK) break;
        multiplier = y[0];
        double nu = r > 1 ? y[1] : 0.0;
        for (int j = 0, s = 0; j < m; j++) {
            w->candidate[j] = box[j] != FREE ? p[j] : w->x[s++];
            w->direction[j] = w->candidate[j] - p[j];
            w->trial[j] = v[j] + p[j];
        }
        int index, side;
        double alpha = blocking(pr, w->trial, box, w->direction, *slab_state, &index, &side);
        if (index != NO_BLOCK) {
            for (int j = 0; j < m; j++) p[j] = p[j] + alpha * w->direction[j];
            if (index >= 0) {
                box[index] = side;
                p[index] = bound_of(pr, side) - v[index];
            } else {
                *slab_state = side;
            }
            continue;
        }
        for (int j = 0; j < m; j++) p[j] = w->candidate[j];
        int slab_on = *slab_state != FREE;
        for (int j = 0; j < m; j++) {
            double hp = 0.0;
            if (j > 0) hp -= p[j - 1];
            hp += (j == m - 1 ? 1.0 : 2.0) * p[j];
            if (j < m - 1) hp -= p[j + 1];
            w->gradient[j] = hp + g0[j] + multiplier * c[j] + (slab_on ? nu * pr->a[j] : 0.0);
        }
        int release = worst_multiplier(w->gradient, box, m, *slab_state, nu, DUAL_TOLERANCE * scale);
        if (release == NO_BLOCK) break;
        if (release >= 0)
            box[release] = FREE;
        else
            *slab_state = FREE;
    }
    return multiplier;
}

/* _initial_point: 0 when no point satisfies the linear constraints */
static int initial_point(const Problem *pr, double *v)
{
    int m = pr->m;
    double total = 0.0;
    for (int j = 0; j < m; j++) total += pr->a[j];
    double width = pr->upper - pr->lower;
    double reach_low = pr->lower * total, reach_high = pr->upper * total;
    if (reach_high < pr->slab_lower || reach_low > pr->slab_upper) return 0;
    double value = pr->lower;
    if (width > 0.0) {
        double low = (pr->slab_lower - reach_low) / (width * total);
        double high = (pr->slab_upper - reach_low) / (width * total);
        if (low < 0.0) low = 0.0;
        if (high > 1.0) high = 1.0;
        value = pr->lower + 0.5 * (low + high) * width;
    }
    for (int j = 0; j < m; j++) v[j] = value;
    return 1;
}

static double clip(double x, double low, double high) { return x < low ? low : (x > high ? high : x); }

/* _phase1: v, box, slab_state in/out; returns the last QP's multiplier w; *count iterations */
static double phase1(const Problem *pr, Work *w, double *v, int *box, int *slab_state,
                     double tolerance, int64_t *count)
{
    int m = pr->m;
    double multiplier = PENALTY * boundedness(pr, v, w);
    for (int outer = 0; outer < PHASE1_MAX_ITERATIONS; outer++) {
        (*count)++;
        double cost = cost_gradient(pr, v, w->g0);
        double b = boundedness_derivatives(pr, v, w, 0);
        memcpy(w->new_box, box, sizeof(int) * (size_t)m);
        int new_slab = *slab_state;
        multiplier = qp(pr, v, b, w, w->new_box, &new_slab);
        double slope = 0.0;
        for (int j = 0; j < m; j++) slope += (w->g0[j] + PENALTY * b * w->c[j]) * w->p[j];
        if (!(slope < 0.0)) break;
        double merit = cost + 0.5 * PENALTY * b * b;
        double alpha = 1.0;
        while (alpha >= MIN_STEP) {
            for (int j = 0; j < m; j++) w->trial[j] = clip(v[j] + alpha * w->p[j], pr->lower, pr->upper);
            double trial_b = boundedness(pr, w->trial, w);
            double trial_merit = cost_of(pr, w->trial) + 0.5 * PENALTY * trial_b * trial_b;
            if (trial_merit <= merit + ARMIJO * alpha * slope) break;
            alpha *= BACKTRACK;
        }
        if (alpha < MIN_STEP) break;
        if (alpha == 1.0) {
            for (int j = 0; j < m; j++) v[j] = v[j] + w->p[j];
            memcpy(box, w->new_box, sizeof(int) * (size_t)m);
            *slab_state = new_slab;
            for (int j = 0; j < m; j++) {
                if (box[j] == LOWER) v[j] = pr->lower;
                if (box[j] == UPPER) v[j] = pr->upper;
            }
        } else {
            for (int j = 0; j < m; j++) v[j] = clip(v[j] + alpha * w->p[j], pr->lower, pr->upper);
        }
        double step_size = 0.0;
        for (int j = 0; j < m; j++) {
            double value = fabs(alpha * w->p[j]);
            if (value > step_size) step_size = value;
        }
        if (step_size <= tolerance * (1.0 + max_abs(v, m))) break;
    }
    return multiplier;
}

/* The phase-2 Newton system in O(k): with x = B x~, B = diag(1/a_F) L^-1 (L lower-triangular
 * ones), B^T W B = B^T T B + y D~ is pentadiagonal, where W = D^T D + y grad^2 b restricted to the
 * free set, T = (D^T D)_FF - y diag(a_F^2 h_F) and D~_s = sum of the Hessian column sums over
 * [i_s, i_(s+1)). Solves into w->x (x, not x~) and multipliers; needs w->col0/col1 (c_F, a_F)
 * and boundedness_derivatives(..., second = 1). Returns an EQP_* code. */
static int newton_banded(const Problem *pr, Work *w, int k, int r, double y, const double *d,
                         const double *eps, double *multipliers)
{
    int m = pr->m;
    const int *index = w->free_index;
    double *tdiag = w->tdiag, *toff = w->toff;
    for (int s = 0; s < k; s++) {
        int i = index[s];
        double a = pr->a[i];
        tdiag[s] = dtd(m, i, i) - y * a * a * w->hoff[i + 1];
        toff[s] = s + 1 < k ? dtd(m, i, index[s + 1]) : 0.0;
        w->inverse_a[s] = 1.0 / a;
    }
    /* K = B^T T B + y D~; B_(s,s) = 1/a_s, B_(s,s-1) = -1/a_s. */
    for (int s = 0; s < k; s++) {
        double next = s + 1 < k ? w->suffix[index[s + 1] + 2] : 0.0;
        double dtilde = y * (w->suffix[index[s] + 2] - next);
        /* columns u of B: B e_u = e_u / a_u - e_(u+1) / a_(u+1) */
        double ia = w->inverse_a[s];
        double ib = s + 1 < k ? w->inverse_a[s + 1] : 0.0;
        double ic = s + 2 < k ? w->inverse_a[s + 2] : 0.0;
        double t_ss = tdiag[s];
        double t_s1 = s + 1 < k ? toff[s] : 0.0;
        double t_11 = s + 1 < k ? tdiag[s + 1] : 0.0;
        double t_12 = s + 2 < k ? toff[s + 1] : 0.0;
        /* K_(s,s) = (Be_s)^T T (Be_s) */
        w->band0[s] = ia * ia * t_ss - 2.0 * ia * ib * t_s1 + ib * ib * t_11 + dtilde;
        /* K_(s+1,s) = (Be_(s+1))^T T (Be_s), Be_(s+1) = e_(s+1) ib - e_(s+2) ic */
        if (s + 1 < k) w->band1[s + 1] = ib * ia * t_s1 - ib * ib * t_11 + ic * ib * t_12;
        /* K_(s+2,s): Be_(s+2) = e_(s+2)/a_(s+2) - ..., overlaps Be_s only through T_(s+1,s+2) */
        if (s + 2 < k) w->band2[s + 2] = -ic * ib * t_12;
    }
    /* transformed right-hand side and columns: B^T v, (B^T v)_s = v_s / a_s - v_(s+1) / a_(s+1) */
    for (int s = 0; s < k; s++) {
        double ia = w->inverse_a[s];
        double ib = s + 1 < k ? w->inverse_a[s + 1] : 0.0;
        double next_rhs = s + 1 < k ? w->rhs[s + 1] : 0.0;
        double next_c = s + 1 < k ? w->col0[s + 1] : 0.0;
        double next_a = s + 1 < k ? w->col1[s + 1] : 0.0;
        w->step[s] = w->rhs[s] * ia - next_rhs * ib;
        w->z1[s] = w->col0[s] * ia - next_c * ib; /* scratch for the transformed columns */
        w->trial[s] = w->col1[s] * ia - next_a * ib;
    }
    memcpy(w->col0_t, w->z1, sizeof(double) * (size_t)k);
    memcpy(w->col1_t, w->trial, sizeof(double) * (size_t)k);
    int ok = eqp(k, PENTADIAGONAL, w->step, r, w->col0_t, w->col1_t, d, eps, w->candidate,
                 multipliers, w);
    if (ok != EQP_OK) return ok;
    for (int s = 0; s < k; s++) {
        double previous = s > 0 ? w->candidate[s - 1] : 0.0;
        w->x[s] = (w->candidate[s] - previous) * w->inverse_a[s];
    }
    return EQP_OK;
}

/* _least_squares_multipliers over the free set (w->free_index, k entries); nu = 0 without slab */
static void least_squares_multipliers(const Problem *pr, const Work *w, int k, int slab,
                                      double *y, double *nu)
{
    double cc = 0.0, ca = 0.0, aa = 0.0, eg = 0.0, ea = 0.0;
    for (int s = 0; s < k; s++) {
        int i = w->free_index[s];
        double c = w->c[i], a = pr->a[i], g = w->g0[i];
        cc += c * c;
        ca += c * a;
        aa += a * a;
        eg -= c * g;
        ea -= a * g;
    }
    if (slab) {
        double det = cc * aa - ca * ca;
        if (fabs(det) > SINGULAR * (fabs(cc * aa) + ca * ca) && fabs(det) > 1e-300) {
            *y = (eg * aa - ca * ea) / det;
            *nu = (cc * ea - ca * eg) / det;
            return;
        }
    }
    *nu = 0.0;
    *y = cc <= 1e-300 ? 0.0 : eg / cc;
}

/* _phase2: Newton on the exact KKT system; v and box are modified (pass copies). Returns converged. */
static int phase2(const Problem *pr, Work *w, double *v, int *box, int slab_state, double y,
                  int64_t *count)
{
    int m = pr->m;
    double nu = 0.0;
    for (int iteration = 1; iteration <= PHASE2_MAX_ITERATIONS; iteration++) {
        (*count)++;
        cost_gradient(pr, v, w->g0);
        double b = boundedness_derivatives(pr, v, w, 0);
        int k = 0;
        for (int j = 0; j < m; j++) {
            if (box[j] == FREE) w->free_index[k++] = j;
        }
        if (iteration == 1 && fabs(b) > MULTIPLIER_RESET)
            least_squares_multipliers(pr, w, k, slab_state != FREE, &y, &nu);
        if (k == 0) return fabs(b) <= BOUNDEDNESS_STOP;
        int active_slab = slab_state != FREE;
        double slab_gap = active_slab ? slab_target(pr, slab_state) - dot(pr->a, v, m) : 0.0;
        double scale = 1.0 + max_abs(w->g0, m);
        double stationarity = 0.0;
        for (int j = 0; j < m; j++) {
            w->gradient[j] = w->g0[j] + y * w->c[j] + (active_slab ? nu * pr->a[j] : 0.0);
            if (box[j] == FREE) {
                double value = fabs(w->gradient[j]);
                if (value > stationarity || value != value) stationarity = value;
            }
        }
        double relax = iteration > RELAXED_AFTER ? RELAX_FACTOR : 1.0;
        if (stationarity <= STATIONARITY_STOP * relax * scale && fabs(b) <= BOUNDEDNESS_STOP * relax &&
            fabs(slab_gap) <= SLAB_STOP * (1.0 + fabs(pr->base) + fabs(pr->slab_upper))) {
            int release =
                worst_multiplier(w->gradient, box, m, slab_state, nu, DUAL_TOLERANCE * scale);
            if (release == NO_BLOCK) return 1;
            if (release >= 0)
                box[release] = FREE;
            else
                slab_state = FREE;
            continue;
        }
        boundedness_derivatives(pr, v, w, 1);
        int r = active_slab ? 2 : 1;
        double d[2] = {-b, slab_gap};
        double eps[2] = {0.0, 0.0};
        for (int s = 0; s < k; s++) {
            int i = w->free_index[s];
            w->rhs[s] = -w->g0[i];
            w->col0[s] = w->c[i];
            w->col1[s] = pr->a[i];
        }
        double multipliers[2] = {0.0, 0.0};
        int ok = newton_banded(pr, w, k, r, y, d, eps, multipliers);
        if (ok == EQP_NOT_DEFINITE && w->kmat == NULL) {
            /* the dense fallback's m x m matrices are allocated on first use only */
            w->kmat = malloc(2 * sizeof(double) * (size_t)m * (size_t)m);
            if (w->kmat == NULL) return 0;
            w->curvature = w->kmat + (size_t)m * (size_t)m;
        }
        if (ok == EQP_NOT_DEFINITE) {
            fill_curvature(pr, w);
            double rho = 0.0;
            for (;;) {
                for (int s = 0; s < k; s++) {
                    int i = w->free_index[s];
                    for (int t = 0; t < k; t++) {
                        int j = w->free_index[t];
                        double value = dtd(m, i, j) + y * w->curvature[i * m + j];
                        if (rho > 0.0) {
                            value += rho * w->col0[s] * w->col0[t];
                            if (active_slab) value += rho * w->col1[s] * w->col1[t];
                        }
                        w->kmat[s * k + t] = value;
                    }
                }
                for (int s = 0; s < k; s++) {
                    w->step[s] = -w->g0[w->free_index[s]];
                    if (rho > 0.0) {
                        w->step[s] += rho * w->col0[s] * d[0];
                        if (active_slab) w->step[s] += rho * w->col1[s] * d[1];
                    }
                }
                ok = eqp(k, DENSE, w->step, r, w->col0, w->col1, d, eps, w->x, multipliers, w);
                if (ok != EQP_NOT_DEFINITE) break;
                rho = rho == 0.0 ? 1.0 : rho * 100.0;
                if (rho > 1e12) break;
            }
        }
        if (ok != EQP_OK) return 0;
        for (int j = 0; j < m; j++) w->step[j] = 0.0;
        for (int s = 0; s < k; s++) w->step[w->free_index[s]] = w->x[s];
        y = multipliers[0];
        nu = active_slab ? multipliers[1] : 0.0;
        int index, side;
        double alpha = blocking(pr, v, box, w->step, slab_state, &index, &side);
        double total = 0.0;
        for (int j = 0; j < m; j++) {
            v[j] = v[j] + alpha * w->step[j];
            total += v[j];
        }
        if (index >= 0) {
            box[index] = side;
            v[index] = bound_of(pr, side);
        } else if (index == SLAB) {
            slab_state = side;
        }
        if (slab_state != FREE) {
            /* the omega bound is linear: put phi_n exactly on it (a rounding-level move) */
            double aa = 0.0, av = dot(pr->a, v, m);
            for (int j = 0; j < m; j++) {
                if (box[j] == FREE) aa += pr->a[j] * pr->a[j];
            }
            double gap = slab_target(pr, slab_state) - av;
            if (aa > 0.0) {
                for (int j = 0; j < m; j++) {
                    if (box[j] == FREE) v[j] += gap * pr->a[j] / aa;
                }
            }
            total = 0.0;
            for (int j = 0; j < m; j++) total += v[j];
        }
        if (!isfinite(total)) return 0;
    }
    return 0;
}

/* solve_one: returns converged; phi_out (n+1), *iterations_out */
static int solve_one(const double *delta, int n, const double *row, double *phi_out,
                     int64_t *iterations_out, Work *w)
{
    Problem pr;
    pr.n = n;
    pr.m = n - 1;
    pr.delta = delta;
    pr.a = delta + 1;
    pr.g = row[0];
    pr.lower = row[1];
    pr.upper = row[2];
    pr.z_bar = row[5];
    pr.zd_bar = row[6];
    pr.lambda_0 = row[0] / row[7];
    pr.base = delta[0] * pr.lambda_0;
    pr.slab_lower = row[3] * row[3] - pr.base;
    pr.slab_upper = row[4] * row[4] - pr.base;
    int m = pr.m;
    double *v = w->v;
    *iterations_out = 0;
    if (!initial_point(&pr, v)) {
        for (int k = 0; k <= n; k++) phi_out[k] = NAN;
        return 0;
    }
    int *box = w->box;
    for (int j = 0; j < m; j++) box[j] = pr.upper == pr.lower ? EQUAL : FREE;
    int slab_state = pr.slab_upper == pr.slab_lower ? EQUAL : FREE;
    int64_t iterations = 0;
    const double tolerances[2] = {PHASE1_EARLY_TOLERANCE, PHASE1_STEP_TOLERANCE};
    for (int attempt = 0; attempt < 2; attempt++) {
        double y = phase1(&pr, w, v, box, &slab_state, tolerances[attempt], &iterations);
        memcpy(w->v2, v, sizeof(double) * (size_t)m);
        memcpy(w->box2, box, sizeof(int) * (size_t)m);
        if (phase2(&pr, w, w->v2, w->box2, slab_state, y, &iterations)) {
            phi_of(&pr, w->v2, phi_out);
            *iterations_out = iterations;
            return 1;
        }
    }
    phi_of(&pr, v, phi_out);
    *iterations_out = iterations;
    return 0;
}

static int check_buffer(Py_buffer *view, const char *name, Py_ssize_t bytes)
{
    if (view->len != bytes) {
        PyErr_Format(PyExc_ValueError, "%s must have %zd bytes, got %zd", name, bytes, view->len);
        return 0;
    }
    return 1;
}

static PyObject *py_solve(PyObject *self, PyObject *args)
{
    (void)self;
    Py_buffer delta, table, phi, iterations, converged;
    Py_ssize_t size, n;
    if (!PyArg_ParseTuple(args, "nny*y*w*w*w*", &size, &n, &delta, &table, &phi, &iterations,
                          &converged))
        return NULL;
    PyObject *result = NULL;
    Work w;
    w.kmat = NULL;
    w.curvature = NULL;
    void *memory = NULL;
    if (n < 2 || size < 0) {
        PyErr_SetString(PyExc_ValueError, "n must be >= 2 and size >= 0");
        goto done;
    }
    if (!check_buffer(&delta, "delta", size * n * 8) || !check_buffer(&table, "table", size * 8 * 8) ||
        !check_buffer(&phi, "phi", size * (n + 1) * 8) ||
        !check_buffer(&iterations, "iterations", size * 8) ||
        !check_buffer(&converged, "converged", size))
        goto done;
    {
        size_t m = (size_t)n - 1;
        size_t doubles = 7 * ((size_t)n + 2) + 2 * (size_t)n + 26 * m;
        size_t ints = 4 * m;
        memory = calloc(doubles * sizeof(double) + ints * sizeof(int), 1);
        if (memory == NULL) {
            PyErr_NoMemory();
            goto done;
        }
        double *cursor = (double *)memory;
#define TAKE(field, count) \
    w.field = cursor;      \
    cursor += (count)
        TAKE(phi, n + 2);
        TAKE(root, n + 2);
        TAKE(gphi, n + 2);
        TAKE(hdiag, n + 2);
        TAKE(hoff, n + 2);
        TAKE(suffix, n + 2);
        TAKE(inverse_root, n + 2);
        TAKE(t, n);
        TAKE(cube, n);
        TAKE(v, m);
        TAKE(c, m);
        TAKE(g0, m);
        TAKE(p, m);
        TAKE(candidate, m);
        TAKE(direction, m);
        TAKE(gradient, m);
        TAKE(step, m);
        TAKE(trial, m);
        TAKE(rhs, m);
        TAKE(col0, m);
        TAKE(col1, m);
        TAKE(x, m);
        TAKE(z0, m);
        TAKE(z1, m);
        TAKE(tdiag, m);
        TAKE(toff, m);
        TAKE(v2, m);
        TAKE(band0, m);
        TAKE(band1, m);
        TAKE(band2, m);
        TAKE(inverse_a, m);
        TAKE(col0_t, m);
        TAKE(col1_t, m);
#undef TAKE
        int *icursor = (int *)cursor;
        w.box = icursor;
        w.new_box = icursor + m;
        w.free_index = icursor + 2 * m;
        w.box2 = icursor + 3 * m;
        const double *delta_data = (const double *)delta.buf;
        const double *table_data = (const double *)table.buf;
        double *phi_data = (double *)phi.buf;
        int64_t *iteration_data = (int64_t *)iterations.buf;
        uint8_t *converged_data = (uint8_t *)converged.buf;
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t k = 0; k < size; k++) {
            converged_data[k] = (uint8_t)solve_one(delta_data + k * n, (int)n, table_data + k * 8,
                                                   phi_data + k * (n + 1), iteration_data + k, &w);
        }
        Py_END_ALLOW_THREADS
    }
    result = Py_None;
    Py_INCREF(result);
done:
    free(memory);
    free(w.kmat);
    PyBuffer_Release(&delta);
    PyBuffer_Release(&table);
    PyBuffer_Release(&phi);
    PyBuffer_Release(&iterations);
    PyBuffer_Release(&converged);
    return result;
}

/* sqrt(max(x, 0)) that keeps NaN (as numpy's maximum does) */
static double root_of_positive_part(double x) { return sqrt(x > 0.0 ? x : (x == x ? 0.0 : x)); }

/* One problem's derived quantities and constraint check (twin of capture_problem._derive_numpy). */
static void derive_one(const double *delta, int n, const double *row, const double *phi,
                       double *residual, double *violation, double *lambda, double *cost,
                       double *omega)
{
    int finite = 1;
    double scale = 1.0;
    for (int k = 0; k <= n; k++) {
        if (!isfinite(phi[k])) finite = 0;
        if (fabs(phi[k]) > scale) scale = fabs(phi[k]);
    }
    double sum = 0.0, previous = root_of_positive_part(phi[0]);
    for (int j = 0; j < n; j++) {
        double root = root_of_positive_part(phi[j + 1]);
        sum += delta[j] / (root + previous);
        previous = root;
    }
    *residual = sum - (row[6] + previous * row[5]) / row[0];
    double worst = fabs(phi[0]);
    double first = fabs(phi[1] - delta[0] * row[0] / row[7]);
    if (first > worst) worst = first;
    for (int j = 1; j < n; j++) {
        double increment = phi[j + 1] - phi[j];
        double low = row[1] * delta[j] - increment;
        double high = increment - row[2] * delta[j];
        if (low > worst) worst = low;
        if (high > worst) worst = high;
    }
    double low = row[3] * row[3] - phi[n];
    double high = phi[n] - row[4] * row[4];
    if (low > worst) worst = low;
    if (high > worst) worst = high;
    *violation = finite ? (worst > 0.0 ? worst : 0.0) / scale : INFINITY;
    double total = 0.0;
    for (int j = 0; j < n; j++) {
        lambda[j] = (phi[j + 1] - phi[j]) / delta[j];
        if (j > 0) total += (lambda[j] - lambda[j - 1]) * (lambda[j] - lambda[j - 1]);
    }
    *cost = total;
    *omega = isfinite(phi[n]) ? sqrt(phi[n] > 0.0 ? phi[n] : 0.0) : NAN;
}

static PyObject *py_derive(PyObject *self, PyObject *args)
{
    (void)self;
    Py_buffer delta, table, phi, residual, violation, lambda, cost, omega;
    Py_ssize_t size, n;
    if (!PyArg_ParseTuple(args, "nny*y*y*w*w*w*w*w*", &size, &n, &delta, &table, &phi, &residual,
                          &violation, &lambda, &cost, &omega))
        return NULL;
    PyObject *result = NULL;
    if (n < 2 || size < 0) {
        PyErr_SetString(PyExc_ValueError, "n must be >= 2 and size >= 0");
        goto done;
    }
    if (!check_buffer(&delta, "delta", size * n * 8) || !check_buffer(&table, "table", size * 8 * 8) ||
        !check_buffer(&phi, "phi", size * (n + 1) * 8) ||
        !check_buffer(&residual, "residual", size * 8) ||
        !check_buffer(&violation, "violation", size * 8) ||
        !check_buffer(&lambda, "lambda", size * n * 8) || !check_buffer(&cost, "cost", size * 8) ||
        !check_buffer(&omega, "omega", size * 8))
        goto done;
    for (Py_ssize_t k = 0; k < size; k++) {
        derive_one((const double *)delta.buf + k * n, (int)n, (const double *)table.buf + k * 8,
                   (const double *)phi.buf + k * (n + 1), (double *)residual.buf + k,
                   (double *)violation.buf + k, (double *)lambda.buf + k * n,
                   (double *)cost.buf + k, (double *)omega.buf + k);
    }
    result = Py_None;
    Py_INCREF(result);
done:
    PyBuffer_Release(&delta);
    PyBuffer_Release(&table);
    PyBuffer_Release(&phi);
    PyBuffer_Release(&residual);
    PyBuffer_Release(&violation);
    PyBuffer_Release(&lambda);
    PyBuffer_Release(&cost);
    PyBuffer_Release(&omega);
    return result;
}

static PyMethodDef methods[] = {
    {"solve", py_solve, METH_VARARGS,
     "solve(size, n, delta, table, phi_out, iterations_out, converged_out): solve size capture "
     "problems (float64 buffers delta (size, n), table (size, 8), phi_out (size, n+1); int64 "
     "iterations_out (size,); uint8 converged_out (size,))."},
    {"derive", py_derive, METH_VARARGS,
     "derive(size, n, delta, table, phi, residual_out, violation_out, lambda_out, cost_out, "
     "omega_out): b(phi), the relative linear-constraint violation, lambda, cost and omega_i of "
     "each problem (the check of footfall.solver.capture_problem, compiled)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_active_set",
    "Compiled active-set SQP of the capture problem (twin of footfall.solver.backends.active_set).", -1,
    methods,
};

PyMODINIT_FUNC PyInit__active_set(void) { return PyModule_Create(&module); }
