/* Binding of the plant (plant.c): plant_check(params) and plant_advance(params, state,
 * duration, cmd_at, cmd_v, cmd_w, out), on caller-owned float64 buffers.  Every input is
 * checked here so that the numeric core never sees a bad buffer or a NaN. */
#include <math.h>

#include "bind_common.h"
#include "plant.h"

/* Acquire params (float64 (ADP_PL_NPARAMS,)) and check them; -1 with ValueError if bad. */
static int get_params(PyObject *obj, Py_buffer *view) {
    const Py_ssize_t shape[1] = {ADP_PL_NPARAMS};
    if (adp_buf_get(obj, "params", view, ADP_F64, 1, shape, 0) < 0) return -1;
    const int bad = adp_plant_check(view->buf);
    if (bad) {
        const double v = ((const double *)view->buf)[bad - 1];
        PyBuffer_Release(view);
        adp_raise(PyExc_ValueError, "plant params[%d] = %g is out of range", bad - 1, v);
        return -1;
    }
    return 0;
}

PyDoc_STRVAR(plant_check_doc,
"plant_check(params)\n--\n\n"
"Raise ValueError naming the first bad entry of a plant parameter vector (float64 (P,), the\n"
"layout of adp/csrc/plant.h); return None when it is usable.");

static PyObject *py_plant_check(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *p_obj;
    if (!PyArg_ParseTuple(args, "O:plant_check", &p_obj)) return NULL;
    Py_buffer pb;
    if (get_params(p_obj, &pb) < 0) return NULL;
    PyBuffer_Release(&pb);
    Py_RETURN_NONE;
}

PyDoc_STRVAR(plant_advance_doc,
"plant_advance(params, state, duration, cmd_at, cmd_v, cmd_w, out)\n--\n\n"
"Advance the plant state (float64 (S,), writable, updated in place) by `duration` seconds;\n"
"a command (cmd_v, cmd_w) arrives cmd_at seconds into it (cmd_at < 0: none).  out (float64\n"
"(6,), writable) gets the base origin's displacement (dx, dy) in the chassis frame at the\n"
"start, the heading change, the largest contact slip speed and the wheels' mean (v, w).\n"
"Returns the substep count.");

static PyObject *py_plant_advance(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *p_obj, *s_obj, *o_obj;
    double duration, cmd_at, cmd_v, cmd_w;
    if (!PyArg_ParseTuple(args, "OOddddO:plant_advance", &p_obj, &s_obj, &duration, &cmd_at,
                          &cmd_v, &cmd_w, &o_obj))
        return NULL;
    if (adp_finite_arg(duration, "duration") < 0 || adp_finite_arg(cmd_at, "cmd_at") < 0 ||
        adp_finite_arg(cmd_v, "cmd_v") < 0 || adp_finite_arg(cmd_w, "cmd_w") < 0)
        return NULL;
    if (!(duration > 0.0))
        return adp_raise(PyExc_ValueError, "duration must be > 0, got %g", duration);
    Py_buffer pb, sb, ob;
    if (get_params(p_obj, &pb) < 0) return NULL;
    const Py_ssize_t shape_s[1] = {ADP_PS_NSTATE}, shape_o[1] = {ADP_PO_NOUT};
    if (adp_buf_get(s_obj, "state", &sb, ADP_F64, 1, shape_s, 1) < 0) {
        PyBuffer_Release(&pb);
        return NULL;
    }
    if (adp_buf_get(o_obj, "out", &ob, ADP_F64, 1, shape_o, 1) < 0) {
        PyBuffer_Release(&sb);
        PyBuffer_Release(&pb);
        return NULL;
    }
    int n = -1;
    if (adp_check_finite(sb.buf, ADP_PS_NSTATE, "state") == 0)
        n = adp_plant_advance(pb.buf, sb.buf, duration, cmd_at, cmd_v, cmd_w, ob.buf);
    PyBuffer_Release(&ob);
    PyBuffer_Release(&sb);
    PyBuffer_Release(&pb);
    if (n == -1 && !PyErr_Occurred())
        return adp_raise(PyExc_ValueError,
                         "plant_advance: %g s would take more than %d substeps (the params' "
                         "substep or slip speed is too small)",
                         duration, ADP_PL_MAX_SUBSTEPS);
    if (n < 0) return NULL;
    return PyLong_FromLong(n);
}

static PyMethodDef plant_functions[] = {
    {"plant_check", py_plant_check, METH_VARARGS, plant_check_doc},
    {"plant_advance", py_plant_advance, METH_VARARGS, plant_advance_doc},
    {NULL, NULL, 0, NULL},
};

int adp_bind_plant(PyObject *m) {
    if (PyModule_AddFunctions(m, plant_functions) < 0) return -1;
    if (PyModule_AddIntConstant(m, "PLANT_NPARAMS", ADP_PL_NPARAMS) < 0) return -1;
    if (PyModule_AddIntConstant(m, "PLANT_NSTATE", ADP_PS_NSTATE) < 0) return -1;
    return 0;
}
