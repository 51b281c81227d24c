/* Compiled twins of two body-IK functions that numpy spends in small-array overhead.
 *
 * forward: footfall.client.body.kinematics.Kinematics._forward_numpy. Segment k turns
 * by the elementary rotations of its three slots (about axis slot_axis[k, m]
 * by slot_sign[k, m] * q[slot_dof[k, m]] rad, an empty slot has dof -1):
 * first = R_0, first_two = R_0 R_1, local = R_0 R_1 R_2; the world rotation is
 * parent rotation @ local and the world position parent position + parent
 * rotation @ joint offset (m); the root (segment 0) sits at q[0:3]. Segments
 * are visited in index order, so every parent comes before its children
 * (parents[k] < k, which the model's builder guarantees and this file checks).
 *
 * quaternions_about_heading: footfall.client.body.rotations._quaternions_about_heading_numpy.
 * q_z(yaw) * q(R_z(-yaw) R) for each rotation R, q(.) from the trace where
 * w >= 0.3, by Shepperd's method (the numpy _shepperd_one) elsewhere,
 * normalized, then w >= 0.
 *
 * Each product and sum is the one numpy computes, in the same order, with
 * the terms numpy multiplies by an exact 0 or 1 left out (they change
 * nothing). The quaternions are the numpy twin's to the last bit (the sign of
 * a half turn's w ~ 0 included); first_local and first_two_local too, while
 * numpy's batched matmul (BLAS) rounds the world rotations and positions its
 * own way: they agree to ~1e-15 (tests/test_kinematics.py and
 * tests/test_rotations.py check 1e-12 and the last bit). The callers allocate
 * the outputs; nothing here allocates.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>

/* A C-contiguous buffer of `count` 8-byte items (any number when count < 0) of one
 * kind: 'd' float64 or 'q' int64; a ValueError naming the argument otherwise. */
static int get_array(PyObject *object, const char *name, char kind, Py_ssize_t count,
                     int writable, Py_buffer *view)
{
    const char *kind_name = kind == 'd' ? "float64" : "int64";
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(object, view, flags) < 0) {
        PyErr_Clear();
        PyErr_Format(PyExc_ValueError, "%s: expected a %sC-contiguous %s array, got %s", name,
                     writable ? "writable " : "", kind_name, Py_TYPE(object)->tp_name);
        return 0;
    }
    const char *format = view->format != NULL ? view->format : "B";
    const char *letter = format[0] == '@' || format[0] == '=' ? format + 1 : format;
    int same_kind = kind == 'd' ? letter[0] == 'd' : (letter[0] == 'q' || letter[0] == 'l');
    if (!same_kind || letter[1] != '\0' || view->itemsize != 8) {
        PyErr_Format(PyExc_ValueError, "%s: expected %s values, got format '%s'", name, kind_name,
                     format);
        return 0;
    }
    if (count >= 0 && view->len != count * 8) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd %s values, got %zd", name, count,
                     kind_name, view->len / 8);
        return 0;
    }
    return 1;
}

/* m <- m R_axis(angle) for a row-major 3 x 3 m and cos, sin of the angle: column
 * `axis` stays, columns j, k = axis + 1, axis + 2 (mod 3) turn. */
static void turn_columns(double *m, long long axis, double cosine, double sine)
{
    int j = (int)((axis + 1) % 3);
    int k = (int)((axis + 2) % 3);
    for (int i = 0; i < 3; ++i) {
        double mj = m[3 * i + j];
        double mk = m[3 * i + k];
        m[3 * i + j] = mj * cosine + mk * sine;
        m[3 * i + k] = mj * -sine + mk * cosine;
    }
}

static void copy_matrix(double *to, const double *from)
{
    for (int i = 0; i < 9; ++i) {
        to[i] = from[i];
    }
}

/* m <- m R_axis(sign * q[dof]); an empty slot (dof -1) turns by the identity. */
static void turn_by_slot(double *m, const double *q, long long dof, long long axis, double sign)
{
    if (dof < 0) {
        return;
    }
    double angle = q[dof] * sign;
    turn_columns(m, axis, cos(angle), sin(angle));
}

/* The poses of segments 0..count-1 (tables already checked). */
static void forward_segments(Py_ssize_t count, const double *q, const long long *parents,
                             const long long *slot_dof, const long long *slot_axis,
                             const double *slot_sign, const double *offsets, double *rotations,
                             double *positions, double *first, double *first_two)
{
    for (Py_ssize_t k = 0; k < count; ++k) {
        const long long *dof = slot_dof + 3 * k;
        const long long *axis = slot_axis + 3 * k;
        const double *sign = slot_sign + 3 * k;
        double *f = first + 9 * k;
        double *ft = first_two + 9 * k;
        double local[9];
        for (int i = 0; i < 9; ++i) {
            f[i] = i % 4 == 0 ? 1.0 : 0.0;
        }
        turn_by_slot(f, q, dof[0], axis[0], sign[0]);
        copy_matrix(ft, f);
        turn_by_slot(ft, q, dof[1], axis[1], sign[1]);
        copy_matrix(local, ft);
        turn_by_slot(local, q, dof[2], axis[2], sign[2]);
        double *rotation = rotations + 9 * k;
        double *position = positions + 3 * k;
        long long parent = parents[k];
        if (parent < 0) {
            copy_matrix(rotation, local);
            for (int i = 0; i < 3; ++i) {
                position[i] = q[i];
            }
            continue;
        }
        const double *up = rotations + 9 * parent;
        const double *at = positions + 3 * parent;
        const double *offset = offsets + 3 * k;
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                rotation[3 * i + j] = up[3 * i] * local[j] + up[3 * i + 1] * local[3 + j] +
                                      up[3 * i + 2] * local[6 + j];
            }
            position[i] = up[3 * i] * offset[0] + up[3 * i + 1] * offset[1] +
                          up[3 * i + 2] * offset[2] + at[i];
        }
    }
}

/* 1 when the tables are well formed, else 0 with a ValueError set. */
static int check_tables(Py_ssize_t count, Py_ssize_t n_q, const long long *parents,
                        const long long *slot_dof, const long long *slot_axis)
{
    if (n_q < 3) {
        PyErr_Format(PyExc_ValueError, "q: expected at least 3 values (the root position), got %zd",
                     n_q);
        return 0;
    }
    for (Py_ssize_t k = 0; k < count; ++k) {
        long long parent = parents[k];
        if (k == 0 ? parent != -1 : (parent < 0 || parent >= k)) {
            PyErr_Format(PyExc_ValueError,
                         "parents: expected -1 for segment 0 and 0 <= parents[k] < k for the "
                         "others, got parents[%zd] = %lld",
                         k, parent);
            return 0;
        }
        for (int slot = 0; slot < 3; ++slot) {
            long long dof = slot_dof[3 * k + slot];
            long long axis = slot_axis[3 * k + slot];
            if (dof < -1 || dof >= n_q) {
                PyErr_Format(PyExc_ValueError,
                             "slot_dof: expected -1 or an index into q (< %zd), got %lld at "
                             "[%zd, %d]",
                             n_q, dof, k, slot);
                return 0;
            }
            if (axis < 0 || axis > 2) {
                PyErr_Format(PyExc_ValueError,
                             "slot_axis: expected 0, 1 or 2, got %lld at [%zd, %d]", axis, k, slot);
                return 0;
            }
        }
    }
    return 1;
}

static PyObject *py_forward(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *objects[10];
    if (!PyArg_ParseTuple(args, "OOOOOOOOOO", &objects[0], &objects[1], &objects[2], &objects[3],
                          &objects[4], &objects[5], &objects[6], &objects[7], &objects[8],
                          &objects[9])) {
        return NULL;
    }
    Py_buffer q = {0}, parents = {0}, slot_dof = {0}, slot_axis = {0}, slot_sign = {0};
    Py_buffer offsets = {0}, rotations = {0}, positions = {0}, first = {0}, first_two = {0};
    PyObject *result = NULL;
    if (!get_array(objects[0], "q", 'd', -1, 0, &q) ||
        !get_array(objects[1], "parents", 'q', -1, 0, &parents)) {
        goto done;
    }
    Py_ssize_t n_q = q.len / 8;
    Py_ssize_t count = parents.len / 8;
    if (!get_array(objects[2], "slot_dof", 'q', 3 * count, 0, &slot_dof) ||
        !get_array(objects[3], "slot_axis", 'q', 3 * count, 0, &slot_axis) ||
        !get_array(objects[4], "slot_sign", 'd', 3 * count, 0, &slot_sign) ||
        !get_array(objects[5], "joint_offsets", 'd', 3 * count, 0, &offsets) ||
        !get_array(objects[6], "rotations_out", 'd', 9 * count, 1, &rotations) ||
        !get_array(objects[7], "positions_out", 'd', 3 * count, 1, &positions) ||
        !get_array(objects[8], "first_out", 'd', 9 * count, 1, &first) ||
        !get_array(objects[9], "first_two_out", 'd', 9 * count, 1, &first_two)) {
        goto done;
    }
    if (count < 1) {
        PyErr_SetString(PyExc_ValueError, "parents: expected at least one segment, got 0");
        goto done;
    }
    if (!check_tables(count, n_q, (const long long *)parents.buf,
                      (const long long *)slot_dof.buf, (const long long *)slot_axis.buf)) {
        goto done;
    }
    forward_segments(count, (const double *)q.buf, (const long long *)parents.buf,
                     (const long long *)slot_dof.buf, (const long long *)slot_axis.buf,
                     (const double *)slot_sign.buf, (const double *)offsets.buf,
                     (double *)rotations.buf, (double *)positions.buf, (double *)first.buf,
                     (double *)first_two.buf);
    Py_INCREF(Py_None);
    result = Py_None;
done:
    PyBuffer_Release(&q);
    PyBuffer_Release(&parents);
    PyBuffer_Release(&slot_dof);
    PyBuffer_Release(&slot_axis);
    PyBuffer_Release(&slot_sign);
    PyBuffer_Release(&offsets);
    PyBuffer_Release(&rotations);
    PyBuffer_Release(&positions);
    PyBuffer_Release(&first);
    PyBuffer_Release(&first_two);
    return result;
}

/* Quaternion (w >= 0) of a row-major rotation by Shepperd's method: the numpy _shepperd_one. */
static void shepperd(const double *m, double *out)
{
    double m00 = m[0], m01 = m[1], m02 = m[2];
    double m10 = m[3], m11 = m[4], m12 = m[5];
    double m20 = m[6], m21 = m[7], m22 = m[8];
    double trace = m00 + m11 + m22;
    double radicand, s;
    if (trace >= m00 && trace >= m11 && trace >= m22) {
        radicand = 1.0 + trace;
        s = 2.0 * sqrt(1e-300 > radicand ? 1e-300 : radicand);
        out[0] = 0.25 * s, out[1] = (m21 - m12) / s, out[2] = (m02 - m20) / s,
        out[3] = (m10 - m01) / s;
    } else if (m00 >= m11 && m00 >= m22) {
        radicand = 1.0 + m00 - m11 - m22;
        s = 2.0 * sqrt(1e-300 > radicand ? 1e-300 : radicand);
        out[0] = (m21 - m12) / s, out[1] = 0.25 * s, out[2] = (m01 + m10) / s,
        out[3] = (m02 + m20) / s;
    } else if (m11 >= m22) {
        radicand = 1.0 - m00 + m11 - m22;
        s = 2.0 * sqrt(1e-300 > radicand ? 1e-300 : radicand);
        out[0] = (m02 - m20) / s, out[1] = (m01 + m10) / s, out[2] = 0.25 * s,
        out[3] = (m12 + m21) / s;
    } else {
        radicand = 1.0 - m00 - m11 + m22;
        s = 2.0 * sqrt(1e-300 > radicand ? 1e-300 : radicand);
        out[0] = (m10 - m01) / s, out[1] = (m02 + m20) / s, out[2] = (m12 + m21) / s,
        out[3] = 0.25 * s;
    }
    if (!(out[0] >= 0.0)) {
        for (int i = 0; i < 4; ++i) {
            out[i] = -out[i];
        }
    }
}

/* q_z(yaw) * q(R_z(-yaw) r) of one row-major rotation r; cos, sin of yaw and of yaw / 2. */
static void quaternion_about_heading(const double *r, double cosine, double sine,
                                     double half_cos, double half_sin, double *out)
{
    double m[9];
    for (int j = 0; j < 3; ++j) {
        m[j] = cosine * r[j] + sine * r[3 + j];
        m[3 + j] = -sine * r[j] + cosine * r[3 + j];
        m[6 + j] = r[6 + j];
    }
    double relative[4];
    double radicand = 1.0 + m[0] + m[4] + m[8];
    double w = 0.5 * sqrt(radicand < 0.0 ? 0.0 : radicand);
    if (w < 0.3) {
        shepperd(m, relative);
    } else {
        double quarter = 0.25 / (w < 1e-300 ? 1e-300 : w);
        relative[0] = w;
        relative[1] = (m[7] - m[5]) * quarter;
        relative[2] = (m[2] - m[6]) * quarter;
        relative[3] = (m[3] - m[1]) * quarter;
    }
    double norm = sqrt(relative[0] * relative[0] + relative[1] * relative[1] +
                       relative[2] * relative[2] + relative[3] * relative[3]);
    for (int i = 0; i < 4; ++i) {
        relative[i] = relative[i] / norm;
    }
    out[0] = half_cos * relative[0] - half_sin * relative[3];
    out[1] = half_cos * relative[1] - half_sin * relative[2];
    out[2] = half_cos * relative[2] + half_sin * relative[1];
    out[3] = half_cos * relative[3] + half_sin * relative[0];
    if (out[0] < 0.0) {
        for (int i = 0; i < 4; ++i) {
            out[i] = -out[i];
        }
    }
}

static PyObject *py_quaternions_about_heading(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *rotation_object, *out_object;
    double yaw;
    if (!PyArg_ParseTuple(args, "OdO", &rotation_object, &yaw, &out_object)) {
        return NULL;
    }
    Py_buffer rotation = {0}, out = {0};
    PyObject *result = NULL;
    if (!get_array(rotation_object, "rotation", 'd', -1, 0, &rotation)) {
        goto done;
    }
    if (rotation.len % 72 != 0) {
        PyErr_Format(PyExc_ValueError,
                     "rotation: expected a multiple of 9 float64 values (S, 3, 3), got %zd",
                     rotation.len / 8);
        goto done;
    }
    Py_ssize_t count = rotation.len / 72;
    if (!get_array(out_object, "out", 'd', 4 * count, 1, &out)) {
        goto done;
    }
    double cosine = cos(yaw), sine = sin(yaw);
    double half_cos = cos(0.5 * yaw), half_sin = sin(0.5 * yaw);
    const double *r = (const double *)rotation.buf;
    double *q = (double *)out.buf;
    for (Py_ssize_t k = 0; k < count; ++k) {
        quaternion_about_heading(r + 9 * k, cosine, sine, half_cos, half_sin, q + 4 * k);
    }
    Py_INCREF(Py_None);
    result = Py_None;
done:
    PyBuffer_Release(&rotation);
    PyBuffer_Release(&out);
    return result;
}

static PyMethodDef methods[] = {
    {"forward", py_forward, METH_VARARGS,
     "forward(q, parents, slot_dof, slot_axis, slot_sign, joint_offsets, rotations_out, "
     "positions_out, first_out, first_two_out): segment poses for coordinates q (J,) (float64) "
     "of a model with S segments (int64 parents (S,), slot_dof (S, 3), slot_axis (S, 3); float64 "
     "slot_sign (S, 3), joint_offsets (S, 3) m), written into float64 rotations_out (S, 3, 3), "
     "positions_out (S, 3) m, first_out (S, 3, 3), first_two_out (S, 3, 3); the twin of "
     "footfall.client.body.kinematics.Kinematics._forward_numpy."},
    {"quaternions_about_heading", py_quaternions_about_heading, METH_VARARGS,
     "quaternions_about_heading(rotation, yaw, out): unit quaternions (w, x, y, z), w >= 0, of "
     "float64 rotations (S, 3, 3) computed relative to the heading yaw (rad), written into "
     "float64 out (S, 4); the twin of footfall.client.body.rotations._quaternions_about_heading_numpy."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_kinematics",
    "Compiled forward kinematics and heading-relative quaternions of the body (twins of "
    "footfall.client.body.kinematics and footfall.client.body.rotations).",
    -1, methods,
};

PyMODINIT_FUNC PyInit__kinematics(void) { return PyModule_Create(&module); }
