/* Compiled fast path of the server's ingest check (footfall.server.validation).
 *
 * screen_state(payload, limits) reads one ClientMessage straight from its
 * protobuf wire bytes and answers only when the message is an AvatarState
 * that footfall.server.validation would certainly accept (names, enums,
 * shapes, scalars, metrics, every position and angle within bounds, every
 * quaternion of unit norm within tolerance). It then returns
 *
 *   (user, session_id, sequence, send_time_s, segments, joints, vertices, state)
 *
 * with `state` the AvatarState's own bytes (what the server forwards).
 * Anything else returns None and the Python path decides, with its exact
 * verdict: not a state, a field repeated, an unknown field or wire type, a
 * non-ASCII name, a value that fails or lies within 1e-12 of a bound (the
 * quaternion norms), scalars beyond 1e300 (whose Python sum may overflow).
 * So where this answers it answers as Python does (tests/test_ingest_kernel.py
 * checks it over valid and hostile messages), and the clients' own messages
 * take this path.
 *
 * `limits` is the bytes of struct.pack("<4d5q3Q", max_abs_position_m,
 * max_abs_angle_rad, low_squared_norm, high_squared_norm, max_segments,
 * max_joints, max_polygon_vertices, max_metrics, max_name_length,
 * method_mask, plan_status_mask, foot_mask), built once by
 * footfall.server.validation.packed_limits. No allocation but the result.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stdint.h>
#include <string.h>

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the wire's doubles are read as little-endian"
#endif

#define WIRE_VARINT 0
#define WIRE_FIXED64 1
#define WIRE_LENGTH 2
#define NORM_MARGIN 1e-12
#define SCALAR_BOUND 1e300

typedef struct {
    double max_position, max_angle, low_squared, high_squared;
    int64_t max_segments, max_joints, max_vertices, max_metrics, max_name;
    uint64_t methods, statuses, feet;
} limits_t;

typedef struct {
    const uint8_t *data;
    Py_ssize_t size;
} span_t;

typedef struct {
    const uint8_t *p, *end;
} reader_t;

static int read_varint(reader_t *r, uint64_t *out)
{
    uint64_t value = 0;
    for (int shift = 0; shift < 64 && r->p < r->end; shift += 7) {
        uint8_t byte = *r->p++;
        value |= (uint64_t)(byte & 0x7f) << shift;
        if (!(byte & 0x80)) {
            *out = value;
            return 1;
        }
    }
    return 0;
}

static int read_double(reader_t *r, double *out)
{
    if (r->end - r->p < 8) {
        return 0;
    }
    memcpy(out, r->p, 8);
    r->p += 8;
    return 1;
}

static int read_span(reader_t *r, span_t *out)
{
    uint64_t size;
    if (!read_varint(r, &size) || size > (uint64_t)(r->end - r->p)) {
        return 0;
    }
    out->data = r->p;
    out->size = (Py_ssize_t)size;
    r->p += size;
    return 1;
}

/* The next field's number and wire type; 0 at the end or on a bad tag. */
static int read_tag(reader_t *r, uint32_t *number, uint32_t *wire)
{
    uint64_t tag;
    if (r->p >= r->end || !read_varint(r, &tag) || tag >> 3 == 0 || tag >> 3 >= 64) {
        return 0;
    }
    *number = (uint32_t)(tag >> 3);
    *wire = (uint32_t)(tag & 7);
    return 1;
}

/* Marks field `number` seen; 0 when it was already (a repeat: Python decides). */
static int first_time(uint64_t *seen, uint32_t number)
{
    uint64_t bit = (uint64_t)1 << number;
    if (*seen & bit) {
        return 0;
    }
    *seen |= bit;
    return 1;
}

static int printable_name(span_t name, int64_t max_length)
{
    if (name.size < 1 || name.size > max_length) {
        return 0;
    }
    for (Py_ssize_t i = 0; i < name.size; ++i) {
        if (name.data[i] < 0x20 || name.data[i] > 0x7e) {
            return 0; /* control or non-ASCII: Python's isprintable decides */
        }
    }
    return 1;
}

static int enum_in(uint64_t value, uint64_t mask)
{
    return value < 64 && (mask >> value) & 1;
}

static int bounded(span_t values, double bound)
{
    for (Py_ssize_t i = 0; i < values.size; i += 8) {
        double x;
        memcpy(&x, values.data + i, 8);
        if (!(fabs(x) <= bound)) { /* NaN fails too */
            return 0;
        }
    }
    return 1;
}

static int unit_quaternions(span_t values, const limits_t *limits)
{
    double low = limits->low_squared + NORM_MARGIN, high = limits->high_squared - NORM_MARGIN;
    for (Py_ssize_t i = 0; i < values.size; i += 32) {
        double q[4];
        memcpy(q, values.data + i, 32);
        double squared = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
        if (!(squared >= low && squared <= high)) {
            return 0;
        }
    }
    return 1;
}

static int finite_scalar(double x) { return fabs(x) <= SCALAR_BOUND; }

typedef struct {
    span_t position;
    double yaw;
    double roll;
} foot_t;

static int read_foot(span_t bytes, foot_t *foot)
{
    reader_t r = {bytes.data, bytes.data + bytes.size};
    uint64_t seen = 0, ignored;
    uint32_t number, wire;
    foot->position.data = NULL;
    foot->position.size = 0;
    foot->yaw = 0.0;
    foot->roll = 0.0;
    while (r.p < r.end) {
        if (!read_tag(&r, &number, &wire) || !first_time(&seen, number)) {
            return 0;
        }
        if (number == 1 && wire == WIRE_LENGTH) {
            if (!read_span(&r, &foot->position)) return 0;
        } else if (number == 2 && wire == WIRE_FIXED64) {
            if (!read_double(&r, &foot->yaw)) return 0;
        } else if (number == 3 && wire == WIRE_VARINT) {
            if (!read_varint(&r, &ignored)) return 0;
        } else if (number == 4 && wire == WIRE_FIXED64) {
            if (!read_double(&r, &foot->roll)) return 0;
        } else {
            return 0;
        }
    }
    return 1;
}

typedef struct {
    uint64_t status, swing_foot;
    span_t landing;
    double duration_s, alpha, omega_i;
} plan_t;

static int read_plan(span_t bytes, plan_t *plan)
{
    reader_t r = {bytes.data, bytes.data + bytes.size};
    uint64_t seen = 0, ignored;
    uint32_t number, wire;
    memset(plan, 0, sizeof(*plan));
    while (r.p < r.end) {
        if (!read_tag(&r, &number, &wire) || !first_time(&seen, number)) {
            return 0;
        }
        int ok;
        switch (number) {
        case 1: ok = wire == WIRE_VARINT && read_varint(&r, &plan->status); break;
        case 2: ok = wire == WIRE_VARINT && read_varint(&r, &plan->swing_foot); break;
        case 3: ok = wire == WIRE_LENGTH && read_span(&r, &plan->landing); break;
        case 4: ok = wire == WIRE_FIXED64 && read_double(&r, &plan->duration_s); break;
        case 5: ok = wire == WIRE_FIXED64 && read_double(&r, &plan->alpha); break;
        case 6: ok = wire == WIRE_FIXED64 && read_double(&r, &plan->omega_i); break;
        case 7: ok = wire == WIRE_VARINT && read_varint(&r, &ignored); break;
        default: ok = 0;
        }
        if (!ok) return 0;
    }
    return 1;
}

static int good_metric(span_t bytes, const limits_t *limits)
{
    reader_t r = {bytes.data, bytes.data + bytes.size};
    uint64_t seen = 0;
    uint32_t number, wire;
    span_t key = {NULL, 0};
    double value = 0.0;
    while (r.p < r.end) {
        if (!read_tag(&r, &number, &wire) || !first_time(&seen, number)) {
            return 0;
        }
        if (number == 1 && wire == WIRE_LENGTH) {
            if (!read_span(&r, &key)) return 0;
        } else if (number == 2 && wire == WIRE_FIXED64) {
            if (!read_double(&r, &value)) return 0;
        } else {
            return 0;
        }
    }
    return printable_name(key, limits->max_name) && fabs(value) <= 1e12;
}

enum { USER = 1, SESSION, SEQUENCE, TRACKING_TIME, SEND_TIME, METHOD, ROOT_POSITION,
       ROOT_ORIENTATION, JOINT_ANGLES, SEGMENT_POSITIONS, SEGMENT_ORIENTATIONS, LEFT_FOOT,
       RIGHT_FOOT, COM_TRACKED, COM_BODY, ZMP, SUPPORT_POLYGON, PLAN, METRICS, SAMPLE_TIME,
       FIELDS };

static PyObject *screen(const uint8_t *payload, Py_ssize_t size, const limits_t *limits)
{
    reader_t top = {payload, payload + size};
    uint32_t number, wire;
    span_t state;
    if (!read_tag(&top, &number, &wire) || number != 1 || wire != WIRE_LENGTH ||
        !read_span(&top, &state) || top.p != top.end) {
        Py_RETURN_NONE; /* not exactly one state */
    }
    span_t spans[FIELDS];
    memset(spans, 0, sizeof(spans));
    uint64_t sequence = 0, method = 0, seen = 0;
    double tracking_time_s = 0.0, send_time_s = 0.0, sample_time_s = 0.0;
    Py_ssize_t metrics = 0;
    reader_t r = {state.data, state.data + state.size};
    while (r.p < r.end) {
        if (!read_tag(&r, &number, &wire) || number >= FIELDS) {
            Py_RETURN_NONE;
        }
        int ok;
        if (number == METRICS) {
            span_t entry;
            ok = wire == WIRE_LENGTH && read_span(&r, &entry) && ++metrics <= limits->max_metrics &&
                 good_metric(entry, limits);
        } else if (!first_time(&seen, number)) {
            ok = 0;
        } else if (number == SEQUENCE) {
            ok = wire == WIRE_VARINT && read_varint(&r, &sequence);
        } else if (number == METHOD) {
            ok = wire == WIRE_VARINT && read_varint(&r, &method);
        } else if (number == TRACKING_TIME) {
            ok = wire == WIRE_FIXED64 && read_double(&r, &tracking_time_s);
        } else if (number == SEND_TIME) {
            ok = wire == WIRE_FIXED64 && read_double(&r, &send_time_s);
        } else if (number == SAMPLE_TIME) {
            ok = wire == WIRE_FIXED64 && read_double(&r, &sample_time_s);
        } else {
            ok = wire == WIRE_LENGTH && read_span(&r, &spans[number]);
        }
        if (!ok) Py_RETURN_NONE;
    }
    foot_t left, right;
    plan_t plan;
    if (!printable_name(spans[USER], limits->max_name) ||
        !printable_name(spans[SESSION], limits->max_name) ||
        !read_foot(spans[LEFT_FOOT], &left) || !read_foot(spans[RIGHT_FOOT], &right) ||
        !read_plan(spans[PLAN], &plan) || !enum_in(method, limits->methods) ||
        !enum_in(plan.status, limits->statuses) || !enum_in(plan.swing_foot, limits->feet)) {
        Py_RETURN_NONE;
    }
    Py_ssize_t positions = spans[SEGMENT_POSITIONS].size, segments = positions / 24;
    Py_ssize_t joints = spans[JOINT_ANGLES].size / 8, vertices = spans[SUPPORT_POLYGON].size / 16;
    span_t three[] = {spans[ROOT_POSITION], spans[COM_TRACKED], spans[COM_BODY], spans[ZMP],
                      left.position, right.position, plan.landing};
    if (positions != 24 * segments || spans[ROOT_ORIENTATION].size != 32 ||
        spans[SEGMENT_ORIENTATIONS].size != 32 * segments || spans[JOINT_ANGLES].size % 8 ||
        spans[SUPPORT_POLYGON].size % 16 || segments > limits->max_segments ||
        joints > limits->max_joints || vertices > limits->max_vertices) {
        Py_RETURN_NONE;
    }
    for (size_t k = 0; k < sizeof(three) / sizeof(three[0]); ++k) {
        if (three[k].size != 24 || !bounded(three[k], limits->max_position)) {
            Py_RETURN_NONE;
        }
    }
    double scalars[] = {tracking_time_s, send_time_s, plan.alpha, plan.omega_i, left.yaw,
                        right.yaw, left.roll, right.roll, sample_time_s};
    for (size_t k = 0; k < sizeof(scalars) / sizeof(scalars[0]); ++k) {
        if (!finite_scalar(scalars[k])) Py_RETURN_NONE;
    }
    double duration = plan.duration_s;
    if (fabs(left.yaw) > limits->max_angle || fabs(right.yaw) > limits->max_angle ||
        fabs(left.roll) > limits->max_angle || fabs(right.roll) > limits->max_angle ||
        !(send_time_s > 0.0) || !((duration >= 0.0 && duration <= 1e3) || duration == INFINITY) ||
        !(sample_time_s >= 0.0) ||
        fabs(plan.omega_i) > 1e3 || fabs(plan.alpha) > 1e3 ||
        !bounded(spans[SEGMENT_POSITIONS], limits->max_position) ||
        !bounded(spans[SUPPORT_POLYGON], limits->max_position) ||
        !bounded(spans[JOINT_ANGLES], limits->max_angle) ||
        !unit_quaternions(spans[ROOT_ORIENTATION], limits) ||
        !unit_quaternions(spans[SEGMENT_ORIENTATIONS], limits)) {
        Py_RETURN_NONE;
    }
    return Py_BuildValue("(s#s#Kdnnny#)", (const char *)spans[USER].data, spans[USER].size,
                         (const char *)spans[SESSION].data, spans[SESSION].size,
                         (unsigned long long)sequence, send_time_s, segments, joints, vertices,
                         (const char *)state.data, state.size);
}

static PyObject *py_screen_state(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs != 2 || !PyBytes_Check(args[0]) || !PyBytes_Check(args[1])) {
        PyErr_SetString(PyExc_TypeError, "screen_state(payload: bytes, limits: bytes)");
        return NULL;
    }
    if (PyBytes_GET_SIZE(args[1]) != (Py_ssize_t)sizeof(limits_t)) {
        PyErr_Format(PyExc_ValueError, "limits: expected %zd bytes (packed_limits), got %zd",
                     (Py_ssize_t)sizeof(limits_t), PyBytes_GET_SIZE(args[1]));
        return NULL;
    }
    limits_t limits;
    memcpy(&limits, PyBytes_AS_STRING(args[1]), sizeof(limits));
    return screen((const uint8_t *)PyBytes_AS_STRING(args[0]), PyBytes_GET_SIZE(args[0]),
                  &limits);
}

static PyMethodDef methods[] = {
    {"screen_state", (PyCFunction)(void (*)(void))py_screen_state, METH_FASTCALL,
     "screen_state(payload, limits): (user, session_id, sequence, send_time_s, segments, "
     "joints, vertices, state) of a ClientMessage payload holding an AvatarState that "
     "footfall.server.validation accepts, else None (the Python path then decides)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_ingest",
    "Compiled fast path of the server's ingest check (twin of footfall.server.validation).",
    -1, methods,
};

PyMODINIT_FUNC PyInit__ingest(void) { return PyModule_Create(&module); }
