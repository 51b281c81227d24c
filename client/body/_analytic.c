/* Compiled twins of the closed-form limb IK of client/body/analytic.py.
 *
 * solve_leg: analytic.solve_leg (hip 3, knee 1, ankle 3 angles of a left leg
 * and its joint centres). arm_from_pole: analytic._arm_from_pole (shoulder 3,
 * elbow 1, forearm 1, wrist 2 angles for one elbow pole, and how far the
 * shoulder, elbow and wrist angles were clipped). The swivel search around
 * arm_from_pole, the clavicle and the mirroring of right limbs stay in
 * Python: they run once per limb, the twins are what they call.
 *
 * Same conventions as client/body/scalar.py: vectors are 3 doubles, matrices
 * 9 doubles row-major, active rotations, axes 0 = x, 1 = y, 2 = z. Every
 * operation is the one the Python code does, in the same order, with the
 * same libm functions (built without FMA contraction, pow kept a call), so
 * the results are the Python twins' to the last bit; tests/test_analytic.py
 * checks that on random limbs and over a walk. Nothing here allocates but
 * the returned Python objects.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <string.h>


static const double PI = 3.141592653589793; /* math.pi, the nearest double to pi */
static const double IDENTITY[9] = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};

/* out <- (x, y, z); the inputs are computed first, so out may alias them. */
static void set3(double *out, double x, double y, double z)
{
    out[0] = x;
    out[1] = y;
    out[2] = z;
}

static void sub(const double *a, const double *b, double *out)
{
    set3(out, a[0] - b[0], a[1] - b[1], a[2] - b[2]);
}

static void add(const double *a, const double *b, double *out)
{
    set3(out, a[0] + b[0], a[1] + b[1], a[2] + b[2]);
}

static void scale(const double *a, double s, double *out)
{
    set3(out, a[0] * s, a[1] * s, a[2] * s);
}

static double dot(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross(const double *a, const double *b, double *out)
{
    double x = a[1] * b[2] - a[2] * b[1];
    double y = a[2] * b[0] - a[0] * b[2];
    double z = a[0] * b[1] - a[1] * b[0];
    set3(out, x, y, z);
}

static double norm(const double *a)
{
    return sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
}

/* a / |a|, or the fallback for a (near) zero vector; out may be a. */
static void unit(const double *a, const double *fallback, double *out)
{
    double length = norm(a);
    if (length < 1e-12) {
        memmove(out, fallback, 3 * sizeof(double));
        return;
    }
    set3(out, a[0] / length, a[1] / length, a[2] / length);
}

/* m v with m's element (i, k) at m[i * row + k * column]: row 3, column 1 for m,
 * row 1, column 3 for its transpose. */
static void apply_strided(const double *m, int row, int column, const double *v, double *out)
{
    double r[3];
    for (int i = 0; i < 3; ++i)
        r[i] = m[i * row] * v[0] + m[i * row + column] * v[1] + m[i * row + 2 * column] * v[2];
    set3(out, r[0], r[1], r[2]);
}

static void apply(const double *m, const double *v, double *out)
{
    apply_strided(m, 3, 1, v, out);
}

static void apply_transpose(const double *m, const double *v, double *out)
{
    apply_strided(m, 1, 3, v, out);
}

static void matmul(const double *a, const double *b, double *out)
{
    double r[9];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            r[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
    memcpy(out, r, sizeof r);
}

static void transpose_matmul(const double *a, const double *b, double *out)
{
    double r[9];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            r[3 * i + j] = a[i] * b[j] + a[3 + i] * b[3 + j] + a[6 + i] * b[6 + j];
    memcpy(out, r, sizeof r);
}

static void from_columns(const double *x, const double *y, const double *z, double *out)
{
    out[0] = x[0]; out[1] = y[0]; out[2] = z[0];
    out[3] = x[1]; out[4] = y[1]; out[5] = z[1];
    out[6] = x[2]; out[7] = y[2]; out[8] = z[2];
}

static double clip(double value, double lower, double upper)
{
    return value < lower ? lower : value > upper ? upper : value;
}

static void axis_rotation(int axis, double angle, double *out)
{
    double c = cos(angle), s = sin(angle);
    if (axis == 0) {
        double r[9] = {1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c};
        memcpy(out, r, sizeof r);
    } else if (axis == 1) {
        double r[9] = {c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c};
        memcpy(out, r, sizeof r);
    } else {
        double r[9] = {c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0};
        memcpy(out, r, sizeof r);
    }
}

/* R_a1(s1 q1) R_a2(s2 q2) ..., zero angles skipped (scalar.joint_rotation). */
static void joint_rotation(int count, const int *axes, const double *signs, const double *angles,
                           double *out)
{
    int started = 0;
    double factor[9];
    for (int k = 0; k < count; ++k) {
        if (angles[k] == 0.0)
            continue;
        axis_rotation(axes[k], signs[k] * angles[k], factor);
        if (!started) {
            memcpy(out, factor, sizeof factor);
            started = 1;
        } else {
            matmul(out, factor, out);
        }
    }
    if (!started)
        memcpy(out, IDENTITY, sizeof IDENTITY);
}

static const int NEXT[3] = {1, 2, 0};

/* Tait-Bryan angles of m = R_a(t0) R_b(t1) R_c(t2) (scalar.euler). */
static void euler(const double *m, const int *axes, double *out)
{
    int a = axes[0], b = axes[1], c = axes[2];
    double parity = NEXT[a] == b ? 1.0 : -1.0;
    double inner = parity * m[3 * a + c];
    double low = inner < 1.0 ? inner : 1.0;
    double middle = asin(-1.0 < low ? low : -1.0);
    double first = atan2(-parity * m[3 * b + c], m[3 * c + c]);
    double last = atan2(-parity * m[3 * a + b], m[3 * a + a]);
    set3(out, first, middle, last);
}

static void joint_angles(const double *m, const int *axes, const double *signs, double *out)
{
    double e[3];
    euler(m, axes, e);
    set3(out, e[0] / signs[0], e[1] / signs[1], e[2] / signs[2]);
}

static double angle_distance(const double *a, const double *b)
{
    double total = 0.0;
    for (int k = 0; k < 3; ++k)
        total += fabs(remainder(a[k] - b[k], 2.0 * PI));
    return total;
}

/* scalar.joint_angles_within: the Tait-Bryan solution that best fits the limits. */
static void joint_angles_within(const double *m, const int *axes, const double *signs,
                                const double *lower, const double *upper, const double *previous,
                                double *out)
{
    double e[3];
    euler(m, axes, e);
    double candidates[2][3] = {{e[0], e[1], e[2]}, {e[0] + PI, PI - e[1], e[2] + PI}};
    double best[3] = {0.0, 0.0, 0.0};
    int have_best = 0;
    double best_violation = INFINITY;
    for (int i = 0; i < 2; ++i) {
        double angles[3];
        double violation = 0.0;
        for (int k = 0; k < 3; ++k) {
            double value = candidates[i][k] * signs[k];
            double centre = 0.5 * (lower[k] + upper[k]);
            value = centre + remainder(value - centre, 2.0 * PI);
            double worst = 0.0, below = lower[k] - value, above = value - upper[k];
            if (below > worst)
                worst = below;
            if (above > worst)
                worst = above;
            violation += worst;
            angles[k] = value;
        }
        if (violation < best_violation - 1e-9) {
            memcpy(best, angles, sizeof angles);
            have_best = 1;
            best_violation = violation;
        } else if (previous != NULL && violation <= best_violation + 1e-9) {
            if (!have_best || angle_distance(angles, previous) < angle_distance(best, previous)) {
                memcpy(best, angles, sizeof angles);
                have_best = 1;
                best_violation = violation < best_violation ? violation : best_violation;
            }
        }
    }
    memcpy(out, best, sizeof best);
}

static void axis_angle_rotation(const double *axis, double angle, double *out)
{
    double x = axis[0], y = axis[1], z = axis[2];
    double c = cos(angle), s = sin(angle), t = 1.0 - c;
    double r[9] = {
        t * x * x + c,     t * x * y - s * z, t * x * z + s * y,
        t * x * y + s * z, t * y * y + c,     t * y * z - s * x,
        t * x * z - s * y, t * y * z + s * x, t * z * z + c,
    };
    memcpy(out, r, sizeof r);
}

/* analytic.two_bone: middle joint, reached end, unit axis and unit bend direction. */
static void two_bone(const double *root, const double *target, const double *pole,
                     double upper_length, double lower_length, double *middle, double *end,
                     double *axis_unit, double *bend)
{
    static const double down[3] = {0.0, 0.0, -1.0};
    static const double up[3] = {0.0, 0.0, 1.0};
    double offset[3], tmp[3], tmp2[3];
    sub(target, root, offset);
    double distance = norm(offset);
    unit(offset, down, axis_unit);
    double reach = clip(distance, fabs(upper_length - lower_length) + 1e-6,
                        (upper_length + lower_length) * (1.0 - 1e-9));
    scale(axis_unit, dot(pole, axis_unit), tmp);
    sub(pole, tmp, bend);
    if (norm(bend) < 1e-9) {
        double helper[3] = {1.0, 0.0, 0.0};
        if (!(fabs(axis_unit[0]) < 0.9)) {
            helper[0] = 0.0;
            helper[2] = -1.0;
        }
        scale(axis_unit, dot(helper, axis_unit), tmp);
        sub(helper, tmp, bend);
    }
    unit(bend, up, bend);
    /* Python's x**2 is libm's pow(x, 2), which may differ from x * x in the last bit:
     * setup.py builds this file with -fno-builtin-pow so that the call stays a call. */
    double cos_root = (pow(upper_length, 2.0) + pow(reach, 2.0) - pow(lower_length, 2.0)) /
                      (2.0 * upper_length * reach);
    cos_root = clip(cos_root, -1.0, 1.0);
    double sin_root = sqrt(1.0 - cos_root * cos_root);
    scale(axis_unit, upper_length * cos_root, tmp);
    scale(bend, upper_length * sin_root, tmp2);
    add(tmp, tmp2, tmp);
    add(root, tmp, middle);
    scale(axis_unit, reach, tmp);
    add(root, tmp, end);
}

static void clipped(int count, const double *values, const double *lower, const double *upper,
                    double *out)
{
    for (int k = 0; k < count; ++k)
        out[k] = clip(values[k], lower[k], upper[k]);
}

static const int HIP_AXES[3] = {1, 0, 2};
static const double HIP_SIGNS[3] = {-1.0, 1.0, 1.0};
static const int ANKLE_AXES[3] = {1, 0, 2};
static const double ANKLE_SIGNS[3] = {-1.0, -1.0, 1.0};
static const int SHOULDER_AXES[3] = {0, 2, 1};
static const double SHOULDER_SIGNS[3] = {1.0, -1.0, 1.0};
static const int WRIST_AXES[3] = {1, 0, 2};
static const double WRIST_SIGNS[3] = {-1.0, -1.0, -1.0};

/* -- argument parsing ------------------------------------------------------ */

/* `count` floats from a sequence (tuple or list); a ValueError naming it otherwise. */
static int get_floats(PyObject *object, const char *name, Py_ssize_t count, double *out)
{
    PyObject *sequence = PySequence_Fast(object, "");
    if (sequence == NULL) {
        PyErr_Format(PyExc_ValueError, "%s: expected a sequence of %zd floats, got %s", name,
                     count, Py_TYPE(object)->tp_name);
        return 0;
    }
    if (PySequence_Fast_GET_SIZE(sequence) != count) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd floats, got %zd", name, count,
                     PySequence_Fast_GET_SIZE(sequence));
        Py_DECREF(sequence);
        return 0;
    }
    PyObject **items = PySequence_Fast_ITEMS(sequence);
    for (Py_ssize_t k = 0; k < count; ++k) {
        out[k] = PyFloat_AsDouble(items[k]);
        if (out[k] == -1.0 && PyErr_Occurred()) {
            PyErr_Clear();
            PyErr_Format(PyExc_ValueError, "%s: item %zd is not a number (%s)", name, k,
                         Py_TYPE(items[k])->tp_name);
            Py_DECREF(sequence);
            return 0;
        }
    }
    Py_DECREF(sequence);
    return 1;
}

static PyObject *float_list(int count, const double *values)
{
    PyObject *list = PyList_New(count);
    if (list == NULL)
        return NULL;
    for (int k = 0; k < count; ++k) {
        PyObject *item = PyFloat_FromDouble(values[k]);
        if (item == NULL) {
            Py_DECREF(list);
            return NULL;
        }
        PyList_SET_ITEM(list, k, item);
    }
    return list;
}

static PyObject *vector_tuple(const double *v)
{
    return Py_BuildValue("(ddd)", v[0], v[1], v[2]);
}

/* -- solve_leg ------------------------------------------------------------- */

static PyObject *solve_leg(PyObject *self, PyObject *args, PyObject *kwargs)
{
    (void)self;
    static char *keywords[] = {"pelvis_position", "pelvis_rotation", "hip_offset",
                               "thigh_length", "shank_length", "sole_centre_local",
                               "sole_target", "foot_rotation", "lower", "upper", "swivel", NULL};
    PyObject *o_pelvis, *o_pelvis_rotation, *o_hip_offset, *o_sole_local, *o_sole_target,
        *o_foot_rotation, *o_lower, *o_upper;
    double thigh_length, shank_length, swivel = 0.0;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOOddOOOOO|d:solve_leg", keywords,
                                     &o_pelvis, &o_pelvis_rotation,
                          &o_hip_offset, &thigh_length, &shank_length, &o_sole_local,
                          &o_sole_target, &o_foot_rotation, &o_lower, &o_upper, &swivel))
        return NULL;
    double pelvis[3], pelvis_rotation[9], hip_offset[3], sole_local[3], sole_target[3];
    double foot_rotation[9], lower[7], upper[7];
    if (!get_floats(o_pelvis, "pelvis_position", 3, pelvis) ||
        !get_floats(o_pelvis_rotation, "pelvis_rotation", 9, pelvis_rotation) ||
        !get_floats(o_hip_offset, "hip_offset", 3, hip_offset) ||
        !get_floats(o_sole_local, "sole_centre_local", 3, sole_local) ||
        !get_floats(o_sole_target, "sole_target", 3, sole_target) ||
        !get_floats(o_foot_rotation, "foot_rotation", 9, foot_rotation) ||
        !get_floats(o_lower, "lower", 7, lower) || !get_floats(o_upper, "upper", 7, upper))
        return NULL;

    double hip[3], tmp[3];
    apply(pelvis_rotation, hip_offset, tmp);
    add(pelvis, tmp, hip);
    double forward[3] = {foot_rotation[0], foot_rotation[3], foot_rotation[6]};
    double target_rotation[9];
    memcpy(target_rotation, foot_rotation, sizeof target_rotation);
    double angles[7] = {0.0};
    double knee[3] = {0.0}, ankle_reached[3] = {0.0};
    static const double up[3] = {0.0, 0.0, 1.0};
    for (int pass = 0; pass < 3; ++pass) {
        double ankle[3], pole[3], axis_unit[3], bend[3];
        apply(target_rotation, sole_local, tmp);
        sub(sole_target, tmp, ankle);
        memcpy(pole, forward, sizeof pole);
        if (swivel != 0.0) {
            double axis[3], turn[9];
            sub(ankle, hip, axis);
            unit(axis, up, axis);
            axis_angle_rotation(axis, -swivel, turn);
            apply(turn, forward, pole);
        }
        two_bone(hip, ankle, pole, thigh_length, shank_length, knee, ankle_reached, axis_unit,
                 bend);
        double thigh_x[3], thigh_y[3], thigh_z[3], thigh[9], relative[9], hip_angles[3];
        sub(hip, knee, tmp);
        scale(tmp, 1.0 / thigh_length, thigh_z);
        cross(bend, axis_unit, thigh_y);
        unit(thigh_y, up, thigh_y);
        cross(thigh_y, thigh_z, thigh_x);
        from_columns(thigh_x, thigh_y, thigh_z, thigh);
        transpose_matmul(pelvis_rotation, thigh, relative);
        joint_angles(relative, HIP_AXES, HIP_SIGNS, hip_angles);
        clipped(3, hip_angles, lower, upper, hip_angles);
        double hip_rotation[9];
        joint_rotation(3, HIP_AXES, HIP_SIGNS, hip_angles, hip_rotation);
        matmul(pelvis_rotation, hip_rotation, thigh);
        double shank_direction[3];
        sub(ankle_reached, knee, tmp);
        apply_transpose(thigh, tmp, shank_direction);
        double knee_angle =
            clip(atan2(-shank_direction[0], -shank_direction[2]), lower[3], upper[3]);
        double knee_rotation[9], shank[9], wanted[3], ankle_angles[3];
        axis_rotation(1, knee_angle, knee_rotation);
        matmul(thigh, knee_rotation, shank);
        transpose_matmul(shank, foot_rotation, relative);
        joint_angles(relative, ANKLE_AXES, ANKLE_SIGNS, wanted);
        clipped(3, wanted, lower + 4, upper + 4, ankle_angles);
        angles[0] = hip_angles[0];
        angles[1] = hip_angles[1];
        angles[2] = hip_angles[2];
        angles[3] = knee_angle;
        angles[4] = ankle_angles[0];
        angles[5] = ankle_angles[1];
        angles[6] = ankle_angles[2];
        if (ankle_angles[0] == wanted[0] && ankle_angles[1] == wanted[1] &&
            ankle_angles[2] == wanted[2])
            break;
        double ankle_rotation[9];
        joint_rotation(3, ANKLE_AXES, ANKLE_SIGNS, ankle_angles, ankle_rotation);
        matmul(shank, ankle_rotation, target_rotation);
    }
    PyObject *list = float_list(7, angles);
    if (list == NULL)
        return NULL;
    return Py_BuildValue("(N(NNN))", list, vector_tuple(hip), vector_tuple(knee),
                         vector_tuple(ankle_reached));
}

/* -- arm_from_pole --------------------------------------------------------- */

static PyObject *arm_from_pole(PyObject *self, PyObject *args, PyObject *kwargs)
{
    (void)self;
    static char *keywords[] = {"clavicle", "shoulder", "wrist_target", "pole",
                               "upper_arm_length", "forearm_length", "hand_rotation", "lower",
                               "upper", "previous_angles", NULL};
    PyObject *o_clavicle, *o_shoulder, *o_wrist_target, *o_pole, *o_hand, *o_lower, *o_upper;
    PyObject *o_previous = Py_None;
    double upper_arm_length, forearm_length;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOOOddOOO|O:arm_from_pole", keywords,
                                     &o_clavicle, &o_shoulder,
                          &o_wrist_target, &o_pole, &upper_arm_length, &forearm_length, &o_hand,
                          &o_lower, &o_upper, &o_previous))
        return NULL;
    double clavicle[9], shoulder[3], wrist_target[3], pole[3], hand[9], lower[9], upper[9];
    double previous[9];
    int has_hand = o_hand != Py_None, has_previous = o_previous != Py_None;
    if (!get_floats(o_clavicle, "clavicle", 9, clavicle) ||
        !get_floats(o_shoulder, "shoulder", 3, shoulder) ||
        !get_floats(o_wrist_target, "wrist_target", 3, wrist_target) ||
        !get_floats(o_pole, "pole", 3, pole) ||
        (has_hand && !get_floats(o_hand, "hand_rotation", 9, hand)) ||
        !get_floats(o_lower, "lower", 9, lower) || !get_floats(o_upper, "upper", 9, upper) ||
        (has_previous && !get_floats(o_previous, "previous_angles", 9, previous)))
        return NULL;

    static const double up[3] = {0.0, 0.0, 1.0};
    double elbow[3], wrist[3], axis_unit[3], bend[3], tmp[3];
    two_bone(shoulder, wrist_target, pole, upper_arm_length, forearm_length, elbow, wrist,
             axis_unit, bend);
    double arm_x[3], arm_y[3], arm_z[3], upper_arm[9], relative[9];
    sub(elbow, shoulder, tmp);
    scale(tmp, 1.0 / upper_arm_length, arm_y);
    cross(axis_unit, bend, arm_z);
    scale(arm_y, dot(arm_z, arm_y), tmp);
    sub(arm_z, tmp, arm_z);
    unit(arm_z, up, arm_z);
    cross(arm_y, arm_z, arm_x);
    from_columns(arm_x, arm_y, arm_z, upper_arm);
    transpose_matmul(clavicle, upper_arm, relative);
    double wanted[3], shoulder_angles[3];
    joint_angles_within(relative, SHOULDER_AXES, SHOULDER_SIGNS, lower + 2, upper + 2,
                        has_previous ? previous + 2 : NULL, wanted);
    clipped(3, wanted, lower + 2, upper + 2, shoulder_angles);
    double violation = 0.0;
    for (int k = 0; k < 3; ++k)
        violation += fabs(wanted[k] - shoulder_angles[k]);
    double shoulder_rotation[9];
    joint_rotation(3, SHOULDER_AXES, SHOULDER_SIGNS, shoulder_angles, shoulder_rotation);
    matmul(clavicle, shoulder_rotation, upper_arm);
    double forearm_direction[3];
    sub(wrist, elbow, tmp);
    apply_transpose(upper_arm, tmp, forearm_direction);
    double elbow_wanted = atan2(forearm_direction[0], forearm_direction[1]);
    double elbow_angle = clip(elbow_wanted, lower[5], upper[5]);
    /* the elbow's clip beyond the one the target's distance forces, as in Python */
    double forearm_unit[3], normal[3];
    sub(wrist, elbow, tmp);
    scale(tmp, 1.0 / forearm_length, forearm_unit);
    cross(arm_y, forearm_unit, normal);
    double folded = atan2(norm(normal), dot(arm_y, forearm_unit));
    double forced = fabs(folded - clip(folded, lower[5], upper[5]));
    double elbow_gap = fabs(elbow_wanted - elbow_angle) - forced;
    violation += elbow_gap > 0.0 ? elbow_gap : 0.0;
    double wrist_wanted[3] = {0.8, 0.0, 0.0};
    if (has_hand) {
        double turn[9], forearm[9];
        axis_rotation(2, -elbow_angle, turn);
        matmul(upper_arm, turn, forearm);
        transpose_matmul(forearm, hand, relative);
        joint_angles(relative, WRIST_AXES, WRIST_SIGNS, wrist_wanted);
    }
    double wrist_angles[3];
    clipped(3, wrist_wanted, lower + 6, upper + 6, wrist_angles);
    double wrist_violation = 0.0; /* summed on its own, then added, as in Python */
    for (int k = 0; k < 3; ++k)
        wrist_violation += fabs(wrist_wanted[k] - wrist_angles[k]);
    violation += wrist_violation;
    double angles[7] = {shoulder_angles[0], shoulder_angles[1], shoulder_angles[2], elbow_angle,
                        wrist_angles[0],    wrist_angles[1],    wrist_angles[2]};
    PyObject *list = float_list(7, angles);
    if (list == NULL)
        return NULL;
    return Py_BuildValue("(dN)", violation, list);
}

static PyMethodDef methods[] = {
    {"solve_leg", (PyCFunction)(void (*)(void))solve_leg, METH_VARARGS | METH_KEYWORDS,
     "solve_leg(pelvis_position, pelvis_rotation, hip_offset, thigh_length, shank_length, "
     "sole_centre_local, sole_target, foot_rotation, lower, upper, swivel=0.0) -> "
     "(angles, (hip, knee, ankle)): compiled footfall.client.body.analytic.solve_leg_python."},
    {"arm_from_pole", (PyCFunction)(void (*)(void))arm_from_pole, METH_VARARGS | METH_KEYWORDS,
     "arm_from_pole(clavicle, shoulder, wrist_target, pole, upper_arm_length, forearm_length, "
     "hand_rotation, lower, upper, previous_angles=None) -> (violation, angles): compiled "
     "footfall.client.body.analytic.arm_from_pole_python."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_analytic",
    "Compiled twins of the closed-form limb IK (client/body/analytic.py).", -1, methods,
};

PyMODINIT_FUNC PyInit__analytic(void)
{
    return PyModule_Create(&module);
}
