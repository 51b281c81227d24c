/* Compiled twin of footfall.solver.planner._alpha_table_rows (SPEC §4 step 2).
 *
 * For each of R regions given by rows (u_k, v_k, w_k), k < m, of
 * (u_k - α v_k) ω_i >= w_k (the ω rows already appended), the feasible α on
 * each of the m + 1 elementary intervals between the sorted breakpoints
 * α = u_k / v_k (clipped to (0, 1)): on interval i with middle α_i the rows
 * with u_k - α_i v_k > 0 are lower bounds, < 0 upper bounds, and each pair
 * (k lower, l upper) needs A_kl <= α C_kl with A_kl = u_k w_l - u_l w_k and
 * C_kl = v_k w_l - v_l w_k. Same operations in the same order as the numpy
 * code, so the answers are the same to the last bit (tests/test_planner.py
 * checks it); the planner calls this once a tick for the captured test and
 * every reachable area at once, where the numpy version spends ~0.25 ms in
 * small-array overhead.
 *
 * Pure computation on finite float64 C-contiguous buffers (the planner
 * validates its inputs), no allocation beyond the stack (m <= MAX_ROWS).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>

#define MAX_ROWS 32

static void sort_small(double *values, Py_ssize_t count)
{
    for (Py_ssize_t i = 1; i < count; ++i) {
        double key = values[i];
        Py_ssize_t j = i - 1;
        while (j >= 0 && values[j] > key) {
            values[j + 1] = values[j];
            --j;
        }
        values[j + 1] = key;
    }
}

static void region_table(Py_ssize_t m, const double *u, const double *v, const double *w,
                         double *lower, double *upper)
{
    double breakpoints[MAX_ROWS];
    double from_below[MAX_ROWS * MAX_ROWS];
    double from_above[MAX_ROWS * MAX_ROWS];
    int lower_row[MAX_ROWS];
    int upper_row[MAX_ROWS];
    int dead = 0;

    for (Py_ssize_t k = 0; k < m; ++k) {
        double b = v[k] != 0.0 ? u[k] / v[k] : 1.0;
        breakpoints[k] = (b <= 0.0 || b >= 1.0) ? 1.0 : b;
        if (u[k] == 0.0 && v[k] == 0.0 && w[k] > 0.0) {
            dead = 1;
        }
    }
    sort_small(breakpoints, m);
    for (Py_ssize_t k = 0; k < m; ++k) {
        for (Py_ssize_t l = 0; l < m; ++l) {
            double a = u[k] * w[l] - u[l] * w[k];
            double c = v[k] * w[l] - v[l] * w[k];
            double limit = c != 0.0 ? a / c : 0.0;
            double below = c > 0.0 ? limit : -INFINITY;
            if (c == 0.0 && a > 0.0) {
                below = INFINITY;
            }
            from_below[k * m + l] = below;
            from_above[k * m + l] = c < 0.0 ? limit : INFINITY;
        }
    }
    for (Py_ssize_t i = 0; i <= m; ++i) {
        double start = i == 0 ? 0.0 : breakpoints[i - 1];
        double end = i == m ? 1.0 : breakpoints[i];
        double middle = 0.5 * (start + end);
        for (Py_ssize_t k = 0; k < m; ++k) {
            double factor = u[k] - middle * v[k];
            lower_row[k] = factor > 0.0;
            upper_row[k] = factor < 0.0;
        }
        double low = -INFINITY;
        double high = INFINITY;
        for (Py_ssize_t k = 0; k < m; ++k) {
            if (!lower_row[k]) {
                continue;
            }
            for (Py_ssize_t l = 0; l < m; ++l) {
                if (!upper_row[l]) {
                    continue;
                }
                if (from_below[k * m + l] > low) {
                    low = from_below[k * m + l];
                }
                if (from_above[k * m + l] < high) {
                    high = from_above[k * m + l];
                }
            }
        }
        double lower_value = low > start ? low : start;
        double upper_value = high < end ? high : end;
        lower[i] = lower_value;
        upper[i] = dead ? lower_value : upper_value;
    }
}

static int check_buffer(Py_buffer *view, const char *name, Py_ssize_t bytes)
{
    if (view->len != bytes) {
        PyErr_Format(PyExc_ValueError, "%s must have %zd bytes, got %zd", name, bytes, view->len);
        return 0;
    }
    return 1;
}

static PyObject *py_alpha_table(PyObject *self, PyObject *args)
{
    (void)self;
    Py_ssize_t regions, m;
    Py_buffer u, v, w, lower, upper;
    if (!PyArg_ParseTuple(args, "nny*y*y*w*w*", &regions, &m, &u, &v, &w, &lower, &upper)) {
        return NULL;
    }
    PyObject *result = NULL;
    if (regions < 0 || m < 1 || m > MAX_ROWS) {
        PyErr_Format(PyExc_ValueError, "expected regions >= 0 and 1 <= m <= %d, got %zd, %zd",
                     MAX_ROWS, regions, m);
        goto done;
    }
    Py_ssize_t rows = regions * m * (Py_ssize_t)sizeof(double);
    Py_ssize_t intervals = regions * (m + 1) * (Py_ssize_t)sizeof(double);
    if (!check_buffer(&u, "u", rows) || !check_buffer(&v, "v", rows) ||
        !check_buffer(&w, "w", rows) || !check_buffer(&lower, "lower_out", intervals) ||
        !check_buffer(&upper, "upper_out", intervals)) {
        goto done;
    }
    const double *pu = (const double *)u.buf;
    const double *pv = (const double *)v.buf;
    const double *pw = (const double *)w.buf;
    double *plower = (double *)lower.buf;
    double *pupper = (double *)upper.buf;
    for (Py_ssize_t r = 0; r < regions; ++r) {
        region_table(m, pu + r * m, pv + r * m, pw + r * m, plower + r * (m + 1),
                     pupper + r * (m + 1));
    }
    Py_INCREF(Py_None);
    result = Py_None;
done:
    PyBuffer_Release(&u);
    PyBuffer_Release(&v);
    PyBuffer_Release(&w);
    PyBuffer_Release(&lower);
    PyBuffer_Release(&upper);
    return result;
}

static PyMethodDef methods[] = {
    {"alpha_table", py_alpha_table, METH_VARARGS,
     "alpha_table(regions, m, u, v, w, lower_out, upper_out): the feasible alpha on each "
     "elementary interval of each region (float64 buffers u, v, w (regions, m); lower_out, "
     "upper_out (regions, m + 1)); the twin of footfall.solver.planner._alpha_table_rows."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_alpha_table",
    "Compiled feasible-alpha table of the step planner (twin of footfall.solver.planner._alpha_table_rows).",
    -1, methods,
};

PyMODINIT_FUNC PyInit__alpha_table(void) { return PyModule_Create(&module); }
