/* Binding of the ray caster (raycast.c): the immutable type adp._core.RayIndex.
 *
 * RayIndex(centres, radius, segments=None, cell=0.15) copies the shapes and builds the grid
 * index once; RayIndex.cast(x, y, heading, angles, out, max_range) fills a caller-owned float64
 * buffer with the distances, without the GIL.  Every input is checked here so that the numeric
 * core never sees a bad buffer or a NaN. */
#include <math.h>

#include "bind_common.h"
#include "raycast.h"

typedef struct {
    PyObject_HEAD
    adp_rc_index ix;
} RayIndexObject;

static void rayindex_dealloc(RayIndexObject *self) {
    adp_rc_free(&self->ix);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* ValueError "<name> must be <what>, got <v>"; returns -1. */
static int bad_double(const char *name, const char *what, double v) {
    PyObject *o = PyFloat_FromDouble(v);
    if (o == NULL) return -1;
    PyErr_Format(PyExc_ValueError, "%s must be %s, got %R", name, what, o);
    Py_DECREF(o);
    return -1;
}

static int finite_arg(double v, const char *name) {
    return isfinite(v) ? 0 : bad_double(name, "finite", v);
}

static PyObject *rayindex_new(PyTypeObject *type, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {"centres", "radius", "segments", "cell", NULL};
    PyObject *centres_obj, *segments_obj = Py_None;
    double radius, cell = 0.15;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "Od|Od:RayIndex", kwlist, &centres_obj, &radius,
                                     &segments_obj, &cell))
        return NULL;
    if (finite_arg(radius, "radius") < 0 || finite_arg(cell, "cell") < 0) return NULL;
    if (radius < 0.0) return bad_double("radius", ">= 0", radius), NULL;
    if (cell <= 0.0) return bad_double("cell", "> 0", cell), NULL;
    const Py_ssize_t shape_c[2] = {-1, 2}, shape_s[2] = {-1, 4};
    Py_buffer cb, sb;
    int have_s = segments_obj != Py_None;
    if (adp_buf_get(centres_obj, "centres", &cb, ADP_F64, 2, shape_c, 0) < 0) return NULL;
    if (have_s && adp_buf_get(segments_obj, "segments", &sb, ADP_F64, 2, shape_s, 0) < 0) {
        PyBuffer_Release(&cb);
        return NULL;
    }
    const double *c = cb.buf, *s = have_s ? sb.buf : NULL;
    const size_t nc = (size_t)cb.shape[0], ns = have_s ? (size_t)sb.shape[0] : 0;
    if (adp_check_finite(c, (Py_ssize_t)(2 * nc), "centres") < 0 ||
        (have_s && adp_check_finite(s, (Py_ssize_t)(4 * ns), "segments") < 0)) {
        PyBuffer_Release(&cb);
        if (have_s) PyBuffer_Release(&sb);
        return NULL;
    }
    RayIndexObject *self = (RayIndexObject *)type->tp_alloc(type, 0);
    if (self == NULL) {
        PyBuffer_Release(&cb);
        if (have_s) PyBuffer_Release(&sb);
        return NULL;
    }
    int rc;
    Py_BEGIN_ALLOW_THREADS
    rc = adp_rc_build(&self->ix, c, nc, radius, s, ns, cell);
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&cb);
    if (have_s) PyBuffer_Release(&sb);
    if (rc != ADP_RC_OK) {
        Py_DECREF(self);
        if (rc == ADP_RC_NOMEM) return PyErr_NoMemory();
        if (rc == ADP_RC_TOOBIG)
            PyErr_Format(PyExc_ValueError,
                         "RayIndex: grid too large (cell %g m is too small for the shapes' extent"
                         " or too many shapes)", cell);
        else
            PyErr_SetString(PyExc_ValueError, "RayIndex: invalid arguments");
        return NULL;
    }
    return (PyObject *)self;
}

PyDoc_STRVAR(cast_doc,
"cast(x, y, heading, angles, out, max_range)\n--\n\n"
"Cast rays from (x, y) at angles heading + angles[i] (radians, float64 (n,)) and write into\n"
"out (float64 (n,), writable) the distance to the first shape boundary, or inf when nothing is\n"
"met within max_range.  An origin inside a circle gives 0.  Returns the number of rays that\n"
"met a shape (finite distances).  Releases the GIL.");

static PyObject *rayindex_cast(RayIndexObject *self, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {"x", "y", "heading", "angles", "out", "max_range", NULL};
    double x, y, heading, max_range;
    PyObject *angles_obj, *out_obj;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "dddOOd:cast", kwlist, &x, &y, &heading,
                                     &angles_obj, &out_obj, &max_range))
        return NULL;
    if (finite_arg(x, "x") < 0 || finite_arg(y, "y") < 0 || finite_arg(heading, "heading") < 0)
        return NULL;
    if (isnan(max_range) || max_range < 0.0)
        return bad_double("max_range", ">= 0 (inf allowed)", max_range), NULL;
    Py_buffer ab, ob;
    if (adp_buf_get(angles_obj, "angles", &ab, ADP_F64, 1, NULL, 0) < 0) return NULL;
    const Py_ssize_t shape_o[1] = {ab.shape[0]};
    if (adp_buf_get(out_obj, "out", &ob, ADP_F64, 1, shape_o, 1) < 0) {
        PyBuffer_Release(&ab);
        return NULL;
    }
    if (adp_check_finite(ab.buf, ab.shape[0], "angles") < 0) {
        PyBuffer_Release(&ab);
        PyBuffer_Release(&ob);
        return NULL;
    }
    const size_t n = (size_t)ab.shape[0];
    size_t hits = 0;
    Py_BEGIN_ALLOW_THREADS
    adp_rc_cast(&self->ix, x, y, heading, ab.buf, n, max_range, ob.buf);
    const double *o = ob.buf;
    for (size_t k = 0; k < n; k++) hits += isfinite(o[k]) ? 1u : 0u;
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&ab);
    PyBuffer_Release(&ob);
    return PyLong_FromSize_t(hits);
}

PyDoc_STRVAR(clear_doc,
"clear(x, y, d)\n--\n\n"
"True if no shape comes within distance d (m, >= 0) of the point (x, y): every circle's disc\n"
"and every segment is farther than d.  A screen, e.g. for whether a body of known bounding\n"
"radius can touch anything.");

static PyObject *rayindex_clear(RayIndexObject *self, PyObject *args) {
    double x, y, d;
    if (!PyArg_ParseTuple(args, "ddd:clear", &x, &y, &d)) return NULL;
    if (finite_arg(x, "x") < 0 || finite_arg(y, "y") < 0 || finite_arg(d, "d") < 0) return NULL;
    if (d < 0.0) return bad_double("d", ">= 0", d), NULL;
    return PyBool_FromLong(adp_rc_clear(&self->ix, x, y, d));
}

PyDoc_STRVAR(noisy_ranges_doc,
"noisy_ranges(exact, noise, range_min, range_max, out)\n--\n\n"
"The laser's readings from exact distances (float64 (n,), inf where nothing was met): the\n"
"k-th finite distance plus noise[k], clipped to [range_min, range_max]; range_max where the\n"
"distance is inf.  noise holds one value per finite distance (ValueError otherwise); out is\n"
"float64 (n,), writable, and may be exact itself.");

static PyObject *py_noisy_ranges(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *e_obj, *n_obj, *o_obj;
    double lo, hi;
    if (!PyArg_ParseTuple(args, "OOddO:noisy_ranges", &e_obj, &n_obj, &lo, &hi, &o_obj))
        return NULL;
    if (!(isfinite(lo) && isfinite(hi) && lo <= hi)) {
        PyErr_Format(PyExc_ValueError,
                     "range limits must be finite with range_min <= range_max, got %f, %f", lo, hi);
        return NULL;
    }
    Py_buffer eb, nb, ob;
    if (adp_buf_get(e_obj, "exact", &eb, ADP_F64, 1, NULL, 0) < 0) return NULL;
    if (adp_buf_get(n_obj, "noise", &nb, ADP_F64, 1, NULL, 0) < 0) {
        PyBuffer_Release(&eb);
        return NULL;
    }
    const Py_ssize_t shape_o[1] = {eb.shape[0]};
    if (adp_buf_get(o_obj, "out", &ob, ADP_F64, 1, shape_o, 1) < 0) {
        PyBuffer_Release(&nb);
        PyBuffer_Release(&eb);
        return NULL;
    }
    const double *e = eb.buf, *nz = nb.buf;
    double *o = ob.buf;
    const Py_ssize_t n = eb.shape[0];
    Py_ssize_t hits = 0;
    for (Py_ssize_t k = 0; k < n; k++) hits += isfinite(e[k]) ? 1 : 0;
    if (hits != nb.shape[0]) {
        PyErr_Format(PyExc_ValueError, "noise has %zd values for %zd finite distances",
                     nb.shape[0], hits);
    } else {
        Py_ssize_t j = 0;
        for (Py_ssize_t k = 0; k < n; k++) {
            if (!isfinite(e[k])) {
                o[k] = hi;
                continue;
            }
            double v = e[k] + nz[j++];
            v = v < lo ? lo : v; /* NaN stays NaN, as numpy's maximum and minimum keep it */
            o[k] = v > hi ? hi : v;
        }
    }
    PyBuffer_Release(&ob);
    PyBuffer_Release(&nb);
    PyBuffer_Release(&eb);
    if (PyErr_Occurred()) return NULL;
    Py_RETURN_NONE;
}

static PyMethodDef raycast_functions[] = {
    {"noisy_ranges", py_noisy_ranges, METH_VARARGS, noisy_ranges_doc},
    {NULL, NULL, 0, NULL},
};

static PyObject *get_n_circles(RayIndexObject *self, void *c) {
    (void)c;
    return PyLong_FromSize_t(self->ix.n_circles);
}
static PyObject *get_n_segments(RayIndexObject *self, void *c) {
    (void)c;
    return PyLong_FromSize_t(self->ix.n_segments);
}
static PyObject *get_radius(RayIndexObject *self, void *c) {
    (void)c;
    return PyFloat_FromDouble(self->ix.radius);
}
static PyObject *get_cell(RayIndexObject *self, void *c) {
    (void)c;
    return PyFloat_FromDouble(self->ix.cell);
}
static PyObject *get_grid_shape(RayIndexObject *self, void *c) {
    (void)c;
    return Py_BuildValue("(ii)", (int)self->ix.nx, (int)self->ix.ny);
}

static PyMethodDef rayindex_methods[] = {
    {"cast", (PyCFunction)(void (*)(void))rayindex_cast, METH_VARARGS | METH_KEYWORDS, cast_doc},
    {"clear", (PyCFunction)rayindex_clear, METH_VARARGS, clear_doc},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef rayindex_getset[] = {
    {"n_circles", (getter)get_n_circles, NULL, "number of circles", NULL},
    {"n_segments", (getter)get_n_segments, NULL, "number of segments", NULL},
    {"radius", (getter)get_radius, NULL, "radius of every circle (m)", NULL},
    {"cell", (getter)get_cell, NULL, "edge of one index cell (m)", NULL},
    {"grid_shape", (getter)get_grid_shape, NULL, "(nx, ny) cells of the index", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

PyDoc_STRVAR(rayindex_doc,
"RayIndex(centres, radius, segments=None, cell=0.15)\n--\n\n"
"Immutable index of circles (float64 (n, 2) centres, one radius) and optional line segments\n"
"(float64 (m, 4) rows x0, y0, x1, y1) over a uniform grid of `cell` metres, for exact 2-D ray\n"
"casting with cast().");

static PyTypeObject RayIndexType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "adp._core.RayIndex",
    .tp_basicsize = sizeof(RayIndexObject),
    .tp_dealloc = (destructor)rayindex_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = rayindex_doc,
    .tp_methods = rayindex_methods,
    .tp_getset = rayindex_getset,
    .tp_new = rayindex_new,
};

int adp_bind_raycast(PyObject *m) {
    if (PyModule_AddFunctions(m, raycast_functions) < 0) return -1;
    if (PyType_Ready(&RayIndexType) < 0) return -1;
    Py_INCREF(&RayIndexType);
    if (PyModule_AddObject(m, "RayIndex", (PyObject *)&RayIndexType) < 0) {
        Py_DECREF(&RayIndexType);
        return -1;
    }
    return 0;
}
