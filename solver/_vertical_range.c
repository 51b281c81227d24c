/* Compiled twin of footfall.solver.planner.VerticalRange.__call__ (SPEC §4 step 1).
 *
 * The feasible ω_i of the capture problem's vertical part for one state
 * (z̄, ż̄, z̄_f): with φ_1 = δ_0 g / z̄_f and the state-free profiles
 * rest[r, j] = φ_{j+2} - φ_1 (rows 0 .. S-1 "λ_max first", S .. 2S-1
 * "λ_min first", built once by VerticalRange.__init__), row r's boundedness
 * residual is
 *
 *   b_r = (Σ_j δ_{j+2} / (√φ_{j+3} + √φ_{j+2})  +  δ_1 / (√φ_2 + √φ_1))
 *         + δ_0 / √φ_1  -  (ż̄ + √φ_{n+1} z̄) / g
 *
 * and the ends of the ω_i range are where the sampled b_min / b_max cross 0,
 * linearly interpolated. Same operations in the same order as the numpy code,
 * so the answers are the same to the last bit (tests/test_planner.py checks
 * it): the Σ follows numpy's pairwise summation of a contiguous row (8
 * partial sums from 8 terms on; a plain loop below), the crossing follows
 * np.searchsorted's binary search. That search only looks at ~log2(S) rows,
 * so only those residuals are computed (each row's value does not depend on
 * the others). Build without -ffast-math and with -ffp-contract=off (no FMA).
 *
 * Pure computation on float64 C-contiguous buffers, no allocation beyond the
 * stack (columns <= MAX_COLUMNS).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>

#define MAX_COLUMNS 128

typedef struct {
    Py_ssize_t samples;
    Py_ssize_t columns; /* n - 1 */
    const double *delta;
    const double *rest;
    double g, z_bar, zd_bar, first, root_first;
} context;

/* numpy's DOUBLE_pairwise_sum for count <= 128 (PW_BLOCKSIZE), which
 * np.add.reduce adds to its initial 0.0 */
static double numpy_sum(const double *a, Py_ssize_t count)
{
    double res;
    if (count < 8) {
        res = 0.0;
        for (Py_ssize_t i = 0; i < count; ++i) {
            res += a[i];
        }
        return res;
    }
    double r[8];
    for (int j = 0; j < 8; ++j) {
        r[j] = a[j];
    }
    Py_ssize_t i;
    for (i = 8; i < count - (count % 8); i += 8) {
        for (int j = 0; j < 8; ++j) {
            r[j] += a[i + j];
        }
    }
    res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < count; ++i) {
        res += a[i];
    }
    return res;
}

static double omega_at(const context *c, Py_ssize_t row)
{
    return sqrt(c->rest[row * c->columns + c->columns - 1] + c->first);
}

static double residual_at(const context *c, Py_ssize_t row)
{
    const double *rest = c->rest + row * c->columns;
    const double *delta = c->delta;
    double roots[MAX_COLUMNS];
    double terms[MAX_COLUMNS];
    Py_ssize_t m = c->columns;
    for (Py_ssize_t j = 0; j < m; ++j) {
        roots[j] = sqrt(rest[j] + c->first);
    }
    for (Py_ssize_t j = 0; j + 1 < m; ++j) {
        terms[j] = delta[j + 2] / (roots[j + 1] + roots[j]);
    }
    double inner = 0.0 + numpy_sum(terms, m - 1);
    double total = inner + delta[1] / (roots[0] + c->root_first) + delta[0] / c->root_first;
    return total - (roots[m - 1] * c->z_bar + c->zd_bar) / c->g;
}

/* VerticalRange._root on rows offset .. offset + S - 1 */
static double range_end(const context *c, Py_ssize_t offset, int lower_end)
{
    Py_ssize_t samples = c->samples;
    /* np.searchsorted(-values, 0.0, side="left"): numpy's binary search with
     * its NaN-last "less" (a < b || (b != b && a == a)); b = 0.0 is no NaN */
    Py_ssize_t low = 0;
    Py_ssize_t high = samples;
    while (low < high) {
        Py_ssize_t mid = low + ((high - low) >> 1);
        double value = -residual_at(c, offset + mid);
        if (value < 0.0) {
            low = mid + 1;
        } else {
            high = mid;
        }
    }
    Py_ssize_t index = low;
    if (index >= samples) {
        return lower_end ? INFINITY : omega_at(c, samples - 1);
    }
    if (index == 0) {
        return lower_end ? omega_at(c, 0) : -INFINITY;
    }
    double left = residual_at(c, offset + index - 1);
    double right = residual_at(c, offset + index);
    double share = left != right ? left / (left - right) : 0.0;
    double before = omega_at(c, index - 1);
    return before + share * (omega_at(c, index) - before);
}

static int check_buffer(Py_buffer *view, const char *name, Py_ssize_t bytes)
{
    if (view->len != bytes) {
        PyErr_Format(PyExc_ValueError, "%s must have %zd bytes (float64), got %zd", name, bytes,
                     view->len);
        return 0;
    }
    return 1;
}

static PyObject *py_vertical_range(PyObject *self, PyObject *args)
{
    (void)self;
    context c;
    double z_f;
    Py_buffer delta, rest;
    if (!PyArg_ParseTuple(args, "nny*y*dddd", &c.samples, &c.columns, &delta, &rest, &c.g,
                          &c.z_bar, &c.zd_bar, &z_f)) {
        return NULL;
    }
    PyObject *result = NULL;
    if (c.samples < 1 || c.columns < 1 || c.columns > MAX_COLUMNS) {
        PyErr_Format(PyExc_ValueError,
                     "expected samples >= 1 and 1 <= columns <= %d, got %zd, %zd", MAX_COLUMNS,
                     c.samples, c.columns);
        goto done;
    }
    if (!check_buffer(&delta, "delta", (c.columns + 1) * (Py_ssize_t)sizeof(double)) ||
        !check_buffer(&rest, "rest",
                      2 * c.samples * c.columns * (Py_ssize_t)sizeof(double))) {
        goto done;
    }
    c.delta = (const double *)delta.buf;
    c.rest = (const double *)rest.buf;
    c.first = c.delta[0] * c.g / z_f;
    c.root_first = sqrt(c.first);
    double low = range_end(&c, 0, 1);
    double high = range_end(&c, c.samples, 0);
    result = Py_BuildValue("(dd)", low, high);
done:
    PyBuffer_Release(&delta);
    PyBuffer_Release(&rest);
    return result;
}

static PyMethodDef methods[] = {
    {"vertical_range", py_vertical_range, METH_VARARGS,
     "vertical_range(samples, columns, delta, rest, g, z_bar, zd_bar, z_f) -> (low, high): the "
     "feasible omega_i range of the vertical capture problem (float64 buffers delta "
     "(columns + 1,), rest (2 * samples, columns)); the twin of "
     "footfall.solver.planner.VerticalRange.__call__."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_vertical_range",
    "Compiled vertical omega range of the step planner (twin of "
    "footfall.solver.planner.VerticalRange.__call__).",
    -1, methods,
};

PyMODINIT_FUNC PyInit__vertical_range(void) { return PyModule_Create(&module); }
