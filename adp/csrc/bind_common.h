/* Shared helpers of the CPython binding: buffer acquisition with typed errors that name the
 * argument, finiteness checks.  Only bind_*.c and module.c include this (and Python.h). */
#ifndef ADP_BIND_COMMON_H
#define ADP_BIND_COMMON_H
#define PY_SSIZE_T_CLEAN
#include <Python.h>

/* Element kinds accepted by adp_buf_get. */
typedef enum { ADP_F64, ADP_F32, ADP_I64, ADP_I32, ADP_I8, ADP_U8 } adp_kind;

/* Acquire a C-contiguous buffer of `kind` with `ndim` dimensions.  `shape` may be NULL (any
 * shape) or hold ndim entries, -1 meaning any length in that dimension.  On error sets
 * TypeError (not a buffer / wrong dtype / not contiguous / not writable) or ValueError (wrong
 * shape), each naming `name`, and returns -1; otherwise 0 and the caller must PyBuffer_Release. */
int adp_buf_get(PyObject *obj, const char *name, Py_buffer *view, adp_kind kind, int ndim,
                const Py_ssize_t *shape, int writable);

/* ValueError naming `name`, the flat index and the value of the first NaN/inf; 0 if all finite. */
int adp_check_finite(const double *x, Py_ssize_t n, const char *name);

/* Set exc with a printf-formatted message (formatted by C, so %g works); returns NULL. */
PyObject *adp_raise(PyObject *exc, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* ValueError "<name> must be finite, got <v>" unless v is finite; 0 if finite, else -1. */
int adp_finite_arg(double v, const char *name);

/* Register the binding parts; each returns 0 on success, -1 with an exception set. */
int adp_bind_planner(PyObject *m);
int adp_bind_astar(PyObject *m);
int adp_bind_raycast(PyObject *m);
int adp_bind_plant(PyObject *m);

#endif
