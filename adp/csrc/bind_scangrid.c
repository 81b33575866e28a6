/* CPython binding of the scan grid (scangrid.h): the ScanGrid type.  A grid counts the plans
 * that read it (GIL-protected) and refuses to rebuild while one runs. */
#include "bind_scangrid.h"

#include <math.h>
#include <string.h>

static int grid_settings_from(PyObject *dict, adp_grid_settings *gs) {
    gs->resolution = 0.05;
    gs->half_extent = 5.0;
    gs->sensor_x = -0.065;
    gs->sensor_y = 0.0;
    gs->sensor_yaw = 0.0;
    if (dict == NULL || dict == Py_None) return 0;
    if (!PyDict_Check(dict)) {
        PyErr_Format(PyExc_TypeError, "grid settings must be a dict, got %.100s", Py_TYPE(dict)->tp_name);
        return -1;
    }
    static const char *names[5] = {"grid.resolution", "grid.half_extent", "grid.sensor_x",
                                   "grid.sensor_y", "grid.sensor_yaw"};
    double *dst[5] = {&gs->resolution, &gs->half_extent, &gs->sensor_x, &gs->sensor_y, &gs->sensor_yaw};
    PyObject *key, *val;
    Py_ssize_t pos = 0;
    while (PyDict_Next(dict, &pos, &key, &val)) {
        const char *k = PyUnicode_Check(key) ? PyUnicode_AsUTF8(key) : NULL;
        int idx = -1;
        for (int i = 0; k != NULL && i < 5; i++)
            if (strcmp(k, names[i]) == 0) idx = i;
        if (idx < 0) {
            PyErr_Clear();
            PyErr_Format(PyExc_ValueError, "unknown grid setting %R", key);
            return -1;
        }
        if (PyBool_Check(val) || !(PyFloat_Check(val) || PyLong_Check(val))) {
            PyErr_Format(PyExc_TypeError, "setting %s must be a number, got %R", k, val);
            return -1;
        }
        *dst[idx] = PyFloat_AsDouble(val);
        if (*dst[idx] == -1.0 && PyErr_Occurred()) return -1;
    }
    return 0;
}

static int ScanGrid_init(ScanGridObject *self, PyObject *args, PyObject *kw) {
    static char *kwlist[] = {"settings", NULL};
    PyObject *settings = NULL;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "|O:ScanGrid", kwlist, &settings)) return -1;
    if (self->readers > 0) {
        PyErr_SetString(PyExc_RuntimeError, "ScanGrid is in use by a plan");
        return -1;
    }
    adp_grid_settings gs;
    if (grid_settings_from(settings, &gs) < 0) return -1;
    if (self->ready) adp_grid_free(&self->g);
    self->ready = 0;
    adp_err e;
    if (adp_grid_init(&self->g, &gs, &e) < 0) {
        PyErr_SetString(PyExc_ValueError, e.msg);
        return -1;
    }
    self->ready = 1;
    return 0;
}

static void ScanGrid_dealloc(ScanGridObject *self) {
    if (self->ready) adp_grid_free(&self->g);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static int grid_ready(ScanGridObject *self) {
    if (!self->ready) {
        PyErr_SetString(PyExc_RuntimeError, "ScanGrid was not initialised");
        return -1;
    }
    return 0;
}

static PyObject *ScanGrid_build(ScanGridObject *self, PyObject *args, PyObject *kw) {
    static char *kwlist[] = {"ranges", "angle_min", "angle_increment", "range_min", "range_max", "reach", NULL};
    PyObject *ranges;
    double amin, ainc, rmin, rmax, reach = INFINITY;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "Odddd|d:build", kwlist, &ranges, &amin, &ainc, &rmin,
                                     &rmax, &reach))
        return NULL;
    if (grid_ready(self) < 0) return NULL;
    if (!(reach >= 0.0)) return adp_raise(PyExc_ValueError, "reach must be >= 0 (m) or inf, got %g", reach);
    if (adp_finite_arg(amin, "angle_min") < 0 || adp_finite_arg(ainc, "angle_increment") < 0 ||
        adp_finite_arg(rmin, "range_min") < 0 || adp_finite_arg(rmax, "range_max") < 0)
        return NULL;
    if (ainc == 0.0 || fabs(ainc) > 1.0) {
        return adp_raise(PyExc_ValueError, "angle_increment must be non-zero and at most 1 rad, got %g", ainc);
    }
    if (!(rmin >= 0.0 && rmax > rmin)) {
        return adp_raise(PyExc_ValueError, "need 0 <= range_min < range_max, got range_min=%g range_max=%g",
                    rmin, rmax);
    }
    Py_buffer v;
    if (adp_buf_get(ranges, "ranges", &v, ADP_F64, 1, NULL, 0) < 0) return NULL;
    Py_ssize_t n = v.shape[0];
    if (n < 1 || n > 1000000) {
        PyBuffer_Release(&v);
        PyErr_Format(PyExc_ValueError, "ranges must hold 1..1000000 beams, got %zd", n);
        return NULL;
    }
    if (adp_check_finite((const double *)v.buf, n, "ranges") < 0) {
        PyBuffer_Release(&v);
        return NULL;
    }
    if (self->readers > 0) {
        PyBuffer_Release(&v);
        PyErr_SetString(PyExc_RuntimeError, "ScanGrid.build while a plan reads the grid");
        return NULL;
    }
    adp_err e;
    int rc;
    self->readers++; /* also keeps a concurrent build out */
    Py_BEGIN_ALLOW_THREADS
    rc = adp_grid_build(&self->g, (const double *)v.buf, (int)n, amin, ainc, rmin, rmax, reach, &e);
    Py_END_ALLOW_THREADS
    self->readers--;
    PyBuffer_Release(&v);
    if (rc < 0) return adp_raise(PyExc_ValueError, "%s", e.msg);
    Py_RETURN_NONE;
}

int adp_grid_cover_for(ScanGridObject *self, double reach) {
    if (adp_grid_covers(&self->g, reach)) return 0;
    if (self->readers > 0) {
        PyErr_Format(PyExc_RuntimeError,
                     "the scan grid's distance field must be extended to %g m while a plan reads it; "
                     "build it with a reach that covers every reader", reach);
        return -1;
    }
    adp_grid_cover(&self->g, reach);
    return 0;
}

static PyObject *ScanGrid_distance_field(ScanGridObject *self, PyObject *out) {
    if (grid_ready(self) < 0 || adp_grid_cover_for(self, INFINITY) < 0) return NULL;
    Py_ssize_t shape[2] = {self->g.n, self->g.n};
    Py_buffer v;
    if (adp_buf_get(out, "out", &v, ADP_F64, 2, shape, 1) < 0) return NULL;
    memcpy(v.buf, self->g.dist, (size_t)self->g.n * self->g.n * sizeof(double));
    PyBuffer_Release(&v);
    Py_RETURN_NONE;
}

static PyObject *ScanGrid_points(ScanGridObject *self, PyObject *noargs) {
    (void)noargs;
    if (grid_ready(self) < 0) return NULL;
    return PyBytes_FromStringAndSize((const char *)self->g.pts,
                                     (Py_ssize_t)self->g.npts * 2 * (Py_ssize_t)sizeof(double));
}

static PyObject *ScanGrid_collides(ScanGridObject *self, PyObject *args, PyObject *kw) {
    static char *kwlist[] = {"poses", "half_length", "half_width", "out", NULL};
    PyObject *poses, *out;
    double hx, hy;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "OddO:collides", kwlist, &poses, &hx, &hy, &out))
        return NULL;
    if (grid_ready(self) < 0 || adp_grid_cover_for(self, INFINITY) < 0) return NULL;
    if (!(isfinite(hx) && hx > 0 && isfinite(hy) && hy > 0)) {
        return adp_raise(PyExc_ValueError, "half_length and half_width must be finite and > 0, got %g, %g", hx, hy);
    }
    Py_ssize_t pshape[2] = {-1, 3};
    Py_buffer pv, ov;
    if (adp_buf_get(poses, "poses", &pv, ADP_F64, 2, pshape, 0) < 0) return NULL;
    Py_ssize_t P = pv.shape[0];
    if (adp_check_finite((const double *)pv.buf, P * 3, "poses") < 0) {
        PyBuffer_Release(&pv);
        return NULL;
    }
    Py_ssize_t oshape[1] = {P};
    if (adp_buf_get(out, "out", &ov, ADP_U8, 1, oshape, 1) < 0) {
        PyBuffer_Release(&pv);
        return NULL;
    }
    const double *p = (const double *)pv.buf;
    unsigned char *o = (unsigned char *)ov.buf;
    adp_box box = adp_box_make(hx, hy);
    long hits = 0;
    for (Py_ssize_t i = 0; i < P; i++) {
        double x = p[3 * i], y = p[3 * i + 1], c = cos(p[3 * i + 2]), s = sin(p[3 * i + 2]);
        o[i] = (unsigned char)adp_grid_box_collides(&self->g, &box, x, y, c, s, adp_grid_dist(&self->g, x, y));
        hits += o[i];
    }
    PyBuffer_Release(&pv);
    PyBuffer_Release(&ov);
    return PyLong_FromLong(hits);
}

static PyObject *ScanGrid_get_n(ScanGridObject *self, void *c) {
    (void)c;
    return PyLong_FromLong(self->ready ? self->g.n : 0);
}
static PyObject *ScanGrid_get_origin(ScanGridObject *self, void *c) {
    (void)c;
    return PyFloat_FromDouble(self->g.origin);
}
static PyObject *ScanGrid_get_resolution(ScanGridObject *self, void *c) {
    (void)c;
    return PyFloat_FromDouble(self->g.set.resolution);
}
static PyObject *ScanGrid_get_npts(ScanGridObject *self, void *c) {
    (void)c;
    return PyLong_FromLong(self->g.npts);
}
static PyObject *ScanGrid_get_build_ns(ScanGridObject *self, void *c) {
    (void)c;
    return PyLong_FromLong(self->g.build_ns);
}
static PyObject *ScanGrid_get_window(ScanGridObject *self, void *c) {
    (void)c;
    return Py_BuildValue("(ii)", self->g.win_lo, self->g.win_hi);
}
static PyObject *ScanGrid_get_built(ScanGridObject *self, void *c) {
    (void)c;
    return PyBool_FromLong(self->ready && self->g.built);
}
static PyObject *ScanGrid_get_sensor(ScanGridObject *self, void *c) {
    (void)c;
    return Py_BuildValue("(ddd)", self->g.set.sensor_x, self->g.set.sensor_y, self->g.set.sensor_yaw);
}

static PyGetSetDef ScanGrid_getset[] = {
    {"n", (getter)ScanGrid_get_n, NULL, "cells per side", NULL},
    {"origin", (getter)ScanGrid_get_origin, NULL, "coordinate (m) of the grid's lower edge in x and y", NULL},
    {"resolution", (getter)ScanGrid_get_resolution, NULL, "cell size (m)", NULL},
    {"n_points", (getter)ScanGrid_get_npts, NULL, "scan endpoints inside the grid", NULL},
    {"build_ns", (getter)ScanGrid_get_build_ns, NULL, "duration of the last build (ns)", NULL},
    {"built", (getter)ScanGrid_get_built, NULL, "whether build() has run", NULL},
    {"window", (getter)ScanGrid_get_window, NULL,
     "(lo, hi): the rows and columns lo..hi where the distance field is computed", NULL},
    {"sensor_pose", (getter)ScanGrid_get_sensor, NULL, "(x, y, yaw) of the laser on the robot", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyMethodDef ScanGrid_methods[] = {
    {"build", (PyCFunction)(void (*)(void))ScanGrid_build, METH_VARARGS | METH_KEYWORDS,
     "build(ranges, angle_min, angle_increment, range_min, range_max): rebuild from a scan"},
    {"distance_field", (PyCFunction)ScanGrid_distance_field, METH_O,
     "distance_field(out): copy the (n, n) distance field (m, row = y) into out"},
    {"points", (PyCFunction)ScanGrid_points, METH_NOARGS,
     "points() -> bytes of the (n_points, 2) endpoints inside the grid, sorted by cell"},
    {"collides", (PyCFunction)(void (*)(void))ScanGrid_collides, METH_VARARGS | METH_KEYWORDS,
     "collides(poses, half_length, half_width, out) -> hits: box check of (P, 3) poses into uint8 out"},
    {NULL, NULL, 0, NULL},
};

PyTypeObject adp_ScanGridType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "adp._core.ScanGrid",
    .tp_basicsize = sizeof(ScanGridObject),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "ScanGrid(settings=None): local grid + distance field of one laser scan (robot frame)",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)ScanGrid_init,
    .tp_dealloc = (destructor)ScanGrid_dealloc,
    .tp_methods = ScanGrid_methods,
    .tp_getset = ScanGrid_getset,
};

ScanGridObject *adp_as_built_grid(PyObject *obj) {
    if (!PyObject_TypeCheck(obj, &adp_ScanGridType)) {
        PyErr_Format(PyExc_TypeError, "grid must be a ScanGrid, got %.100s", Py_TYPE(obj)->tp_name);
        return NULL;
    }
    ScanGridObject *g = (ScanGridObject *)obj;
    if (!g->ready || !g->g.built) {
        PyErr_SetString(PyExc_ValueError, "the ScanGrid has not been built from a scan yet");
        return NULL;
    }
    return g;
}

int adp_bind_scangrid(PyObject *m) {
    if (PyType_Ready(&adp_ScanGridType) < 0) return -1;
    Py_INCREF(&adp_ScanGridType);
    if (PyModule_AddObject(m, "ScanGrid", (PyObject *)&adp_ScanGridType) < 0) {
        Py_DECREF(&adp_ScanGridType);
        return -1;
    }
    return 0;
}
