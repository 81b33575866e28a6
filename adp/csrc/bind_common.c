/* Buffer-protocol helpers shared by the binding files. */
#include "bind_common.h"
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

static const char *kind_name(adp_kind k) {
    switch (k) {
    case ADP_F64: return "float64";
    case ADP_F32: return "float32";
    case ADP_I64: return "int64";
    case ADP_I32: return "int32";
    case ADP_I8: return "int8";
    case ADP_U8: return "uint8";
    }
    return "?";
}

static Py_ssize_t kind_size(adp_kind k) {
    switch (k) {
    case ADP_F64: case ADP_I64: return 8;
    case ADP_F32: case ADP_I32: return 4;
    case ADP_I8: case ADP_U8: return 1;
    }
    return 0;
}

/* struct-module format of a native-order element, ignoring a leading byte-order mark that
 * still means native order on this (little-endian) machine. */
static int format_matches(const char *fmt, adp_kind k) {
    if (fmt == NULL) fmt = "B";
    if (fmt[0] == '@' || fmt[0] == '=' || fmt[0] == '<') fmt++;
    if (strlen(fmt) != 1) return 0;
    char c = fmt[0];
    switch (k) {
    case ADP_F64: return c == 'd';
    case ADP_F32: return c == 'f';
    case ADP_I64: return (c == 'q' || (c == 'l' && sizeof(long) == 8));
    case ADP_I32: return (c == 'i' || (c == 'l' && sizeof(long) == 4));
    case ADP_I8: return c == 'b';
    case ADP_U8: return c == 'B' || c == '?';
    }
    return 0;
}

int adp_buf_get(PyObject *obj, const char *name, Py_buffer *view, adp_kind kind, int ndim,
                const Py_ssize_t *shape, int writable) {
    if (!PyObject_CheckBuffer(obj)) {
        PyErr_Format(PyExc_TypeError, "%s must be a %s array, got %.100s", name, kind_name(kind),
                     Py_TYPE(obj)->tp_name);
        return -1;
    }
    int flags = PyBUF_FORMAT | PyBUF_ND | PyBUF_STRIDES | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0) {
        PyErr_Clear();
        if (writable && PyObject_GetBuffer(obj, view, PyBUF_FORMAT | PyBUF_STRIDES) == 0) {
            PyBuffer_Release(view);
            PyErr_Format(PyExc_TypeError, "%s must be writable", name);
        } else {
            PyErr_Clear();
            PyErr_Format(PyExc_TypeError, "%s must be a %s array exposing a buffer", name,
                         kind_name(kind));
        }
        return -1;
    }
    if (!format_matches(view->format, kind) || view->itemsize != kind_size(kind)) {
        PyErr_Format(PyExc_TypeError, "%s must have dtype %s, got buffer format '%s'", name,
                     kind_name(kind), view->format ? view->format : "B");
        PyBuffer_Release(view);
        return -1;
    }
    if (!PyBuffer_IsContiguous(view, 'C')) {
        PyErr_Format(PyExc_TypeError, "%s must be C-contiguous", name);
        PyBuffer_Release(view);
        return -1;
    }
    if (view->ndim != ndim) {
        PyErr_Format(PyExc_ValueError, "%s must have %d dimension(s), got %d", name, ndim,
                     view->ndim);
        PyBuffer_Release(view);
        return -1;
    }
    if (shape != NULL) {
        for (int i = 0; i < ndim; i++) {
            if (shape[i] >= 0 && view->shape[i] != shape[i]) {
                PyErr_Format(PyExc_ValueError, "%s has length %zd in dimension %d, expected %zd",
                             name, view->shape[i], i, shape[i]);
                PyBuffer_Release(view);
                return -1;
            }
        }
    }
    return 0;
}

int adp_check_finite(const double *x, Py_ssize_t n, const char *name) {
    for (Py_ssize_t i = 0; i < n; i++) {
        if (!isfinite(x[i])) {
            PyObject *v = PyFloat_FromDouble(x[i]);
            PyErr_Format(PyExc_ValueError, "%s[%zd] is not finite: %R", name, i, v);
            Py_XDECREF(v);
            return -1;
        }
    }
    return 0;
}

PyObject *adp_raise(PyObject *exc, const char *fmt, ...) {
    char buf[400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    PyErr_SetString(exc, buf);
    return NULL;
}

int adp_finite_arg(double v, const char *name) {
    if (!isfinite(v)) {
        adp_raise(PyExc_ValueError, "%s must be finite, got %g", name, v);
        return -1;
    }
    return 0;
}
