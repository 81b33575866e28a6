/* CPython binding of the planner core: schedules, rollout, the Planner type (the ScanGrid type
 * is in bind_scangrid.c), and evaluate() (the scoring of given control sequences, for tests and the numpy twin).
 *
 * Settings arrive as a dict of "section.field" keys; the table below is the one place where
 * their defaults and ranges live (the Python dataclasses mirror the defaults and a test checks
 * that they agree).  The numeric work runs with the GIL released; each Planner refuses a
 * second concurrent plan() and a ScanGrid refuses to rebuild while a plan reads it. */
#include "bind_scangrid.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "lanes.h"
#include "planners.h"
#include "schedules.h"

/* ------------------------------------------------------------------ small helpers */

/* ------------------------------------------------------------------ settings table */

typedef enum { T_DBL, T_INT } ftype;

typedef struct {
    const char *key;
    ftype type;
    size_t offset;
    double def[4]; /* default per planner kind: dwa, mppi, log_mppi, ddp */
    double lo, hi; /* inclusive range */
    int lo_open;   /* 1: the lower bound itself is excluded */
} field;

#define OFF(f) offsetof(adp_planner_settings, f)
#define ALL(x) {x, x, x, x}

static const field FIELDS[] = {
    {"limits.v_max", T_DBL, OFF(lim.v_max), ALL(2.0), 0.0, 10.0, 1},
    {"limits.v_min", T_DBL, OFF(lim.v_min), ALL(0.0), -10.0, 10.0, 0},
    {"limits.w_max", T_DBL, OFF(lim.w_max), ALL(4.0), 0.0, 20.0, 1},
    {"limits.acc_v", T_DBL, OFF(lim.acc_v), ALL(20.0), 0.0, 1000.0, 1},
    {"limits.acc_w", T_DBL, OFF(lim.acc_w), ALL(25.0), 0.0, 1000.0, 1},
    {"footprint.length", T_DBL, OFF(fp_length), ALL(0.508), 0.0, 5.0, 1},
    {"footprint.width", T_DBL, OFF(fp_width), ALL(0.430), 0.0, 5.0, 1},
    {"footprint.inflation", T_DBL, OFF(fp_inflation), ALL(0.0), 0.0, 2.0, 0},
    {"collision.checks_per_step", T_INT, OFF(cost.checks_per_step), ALL(1), 1, 100, 0},
    {"collision.max_check_spacing", T_DBL, OFF(cost.max_check_spacing), ALL(0.0), 0.0, 10.0, 0},
    {"costs.clearance_cap", T_DBL, OFF(cost.clearance_cap), ALL(0.6), 0.0, 10.0, 1},
    {"costs.free_cap", T_DBL, OFF(cost.free_cap), ALL(2.0), 0.0, 50.0, 1},
    {"costs.inflation_radius", T_DBL, OFF(cost.inflation_radius), ALL(0.75), 0.0, 10.0, 1},
    {"costs.cost_scaling", T_DBL, OFF(cost.cost_scaling), ALL(5.0), 0.0, 100.0, 0},
    {"weights.goal", T_DBL, OFF(weights.w[ADP_C_GOAL]), ALL(1.0), 0.0, 1e6, 0},
    {"weights.heading", T_DBL, OFF(weights.w[ADP_C_HEADING]), ALL(0.1), 0.0, 1e6, 0},
    {"weights.obstacle", T_DBL, OFF(weights.w[ADP_C_OBSTACLE]), {0.5, 0.5, 0.0, 0.5}, 0.0, 1e6, 0},
    {"weights.angular", T_DBL, OFF(weights.w[ADP_C_ANGULAR]), ALL(0.02), 0.0, 1e6, 0},
    {"weights.smooth", T_DBL, OFF(weights.w[ADP_C_SMOOTH]), ALL(0.05), 0.0, 1e6, 0},
    {"weights.free", T_DBL, OFF(weights.w[ADP_C_FREE]), ALL(0.05), 0.0, 1e6, 0},
    {"weights.costmap", T_DBL, OFF(weights.w[ADP_C_COSTMAP]), {0.0, 0.0, 0.5, 0.0}, 0.0, 1e6, 0},
    {"planner.window_dt", T_DBL, OFF(window_dt), ALL(0.05), 0.0, 10.0, 1},
    {"planner.control_period", T_DBL, OFF(control_period), ALL(0.05), 0.0, 10.0, 0},
    {"planner.nv", T_INT, OFF(nv), ALL(20), 1, 200, 0},
    {"planner.nw", T_INT, OFF(nw), ALL(20), 1, 200, 0},
    {"planner.samples", T_INT, OFF(samples), ALL(550), 1, 100000, 0},
    {"planner.sigma_v", T_DBL, OFF(sigma_v), {0.0, 0.152, 0.045, 0.05}, 0.0, 10.0, 0},
    {"planner.sigma_w", T_DBL, OFF(sigma_w), {0.0, 0.166, 0.047, 0.05}, 0.0, 20.0, 0},
    {"planner.temperature", T_DBL, OFF(lambda), {0.572, 0.1, 0.169, 0.572}, 0.0, 1e6, 1},
    {"planner.collision_cost", T_DBL, OFF(collision_cost), ALL(1e7), 0.0, 1e12, 0},
    {"planner.iterations", T_INT, OFF(iterations), ALL(1), 1, 100, 0},
    {"planner.sg_window", T_INT, OFF(sg_window), {0, 0, 5, 0}, 0, ADP_MAX_STEPS - 1, 0},
    {"planner.sg_order", T_INT, OFF(sg_order), ALL(3), 0, 7, 0},
    {"planner.ln_mean", T_DBL, OFF(ln_mean), ALL(1.023), 0.01, 100.0, 0},
    {"planner.ln_std", T_DBL, OFF(ln_std), ALL(0.222), 0.0, 10.0, 0},
    {"planner.normalise", T_INT, OFF(normalise), ALL(1), 0, 1, 0},
    {"planner.seed_every", T_INT, OFF(seed_every), ALL(20), 1, 100000, 0},
    {"planner.top_k", T_INT, OFF(top_k), ALL(10), 1, 1000, 0},
    {"planner.avg_lambda", T_DBL, OFF(avg_lambda), ALL(1.0), 0.0, 1e6, 1},
    {"planner.max_extra", T_INT, OFF(max_extra), ALL(256), 0, 100000, 0},
};
#define N_FIELDS ((int)(sizeof FIELDS / sizeof FIELDS[0]))

static const char *KIND_NAMES[4] = {"dwa", "mppi", "log_mppi", "ddp"};

static int parse_kind(PyObject *obj) {
    if (!PyUnicode_Check(obj)) {
        PyErr_Format(PyExc_TypeError, "planner kind must be a str, got %.100s", Py_TYPE(obj)->tp_name);
        return -1;
    }
    const char *s = PyUnicode_AsUTF8(obj);
    if (s == NULL) return -1;
    for (int k = 0; k < 4; k++)
        if (strcmp(s, KIND_NAMES[k]) == 0) return k;
    PyErr_Format(PyExc_ValueError, "planner kind must be one of dwa, mppi, log_mppi, ddp; got %R", obj);
    return -1;
}

static void set_field(adp_planner_settings *s, const field *f, double v) {
    char *base = (char *)s + f->offset;
    if (f->type == T_DBL) memcpy(base, &v, sizeof v);
    else {
        int iv = (int)v;
        memcpy(base, &iv, sizeof iv);
    }
}

static double get_field(const adp_planner_settings *s, const field *f) {
    const char *base = (const char *)s + f->offset;
    if (f->type == T_DBL) {
        double v;
        memcpy(&v, base, sizeof v);
        return v;
    }
    int iv;
    memcpy(&iv, base, sizeof iv);
    return iv;
}

static int fill_settings(int kind, PyObject *dict, adp_planner_settings *s) {
    memset(s, 0, sizeof *s);
    for (int i = 0; i < N_FIELDS; i++) set_field(s, &FIELDS[i], FIELDS[i].def[kind]);
    if (dict == NULL || dict == Py_None) return 0;
    if (!PyDict_Check(dict)) {
        PyErr_Format(PyExc_TypeError, "settings must be a dict, got %.100s", Py_TYPE(dict)->tp_name);
        return -1;
    }
    PyObject *key, *val;
    Py_ssize_t pos = 0;
    while (PyDict_Next(dict, &pos, &key, &val)) {
        if (!PyUnicode_Check(key)) {
            PyErr_Format(PyExc_TypeError, "settings keys must be str, got %R", key);
            return -1;
        }
        const char *k = PyUnicode_AsUTF8(key);
        if (k == NULL) return -1;
        const field *f = NULL;
        for (int i = 0; i < N_FIELDS; i++)
            if (strcmp(k, FIELDS[i].key) == 0) f = &FIELDS[i];
        if (f == NULL) {
            PyErr_Format(PyExc_ValueError, "unknown setting %R", key);
            return -1;
        }
        double v;
        if (f->type == T_INT) {
            if (PyBool_Check(val) || !PyLong_Check(val)) {
                PyErr_Format(PyExc_TypeError, "setting %s must be an int, got %R", k, val);
                return -1;
            }
            long lv = PyLong_AsLong(val);
            if (lv == -1 && PyErr_Occurred()) {
                PyErr_Clear();
                PyErr_Format(PyExc_ValueError, "setting %s is out of range: %R", k, val);
                return -1;
            }
            v = (double)lv;
            if (v < f->lo || v > f->hi) {
                PyErr_Format(PyExc_ValueError, "setting %s must be in [%d, %d], got %ld", k,
                             (int)f->lo, (int)f->hi, lv);
                return -1;
            }
        } else {
            if (PyBool_Check(val) || !(PyFloat_Check(val) || PyLong_Check(val))) {
                PyErr_Format(PyExc_TypeError, "setting %s must be a number, got %R", k, val);
                return -1;
            }
            v = PyFloat_AsDouble(val);
            if (v == -1.0 && PyErr_Occurred()) return -1;
            if (!isfinite(v) || v < f->lo || v > f->hi || (f->lo_open && v == f->lo)) {
                PyObject *r = PyObject_Repr(val);
                adp_raise(PyExc_ValueError, "setting %s must be in %s%g, %g], got %s", k, f->lo_open ? "(" : "[",
                     f->lo, f->hi, r ? PyUnicode_AsUTF8(r) : "?");
                Py_XDECREF(r);
                return -1;
            }
        }
        set_field(s, f, v);
    }
    /* relations between settings */
    if (!(s->lim.v_min < s->lim.v_max)) {
        adp_raise(PyExc_ValueError, "setting limits.v_min (%g) must be below limits.v_max (%g)",
             s->lim.v_min, s->lim.v_max);
        return -1;
    }
    if (s->sg_window != 0 && (s->sg_window < 3 || s->sg_window % 2 == 0 || s->sg_order >= s->sg_window)) {
        PyErr_Format(PyExc_ValueError,
                     "setting planner.sg_window must be 0 (off) or odd >= 3 and above planner.sg_order "
                     "(%d), got %d", s->sg_order, s->sg_window);
        return -1;
    }
    if (kind == 0 && (long)s->nv * s->nw > 40000) {
        PyErr_Format(PyExc_ValueError, "planner.nv * planner.nw must be at most 40000, got %d x %d",
                     s->nv, s->nw);
        return -1;
    }
    return 0;
}

static PyObject *settings_to_dict(const adp_planner_settings *s) {
    PyObject *d = PyDict_New();
    if (d == NULL) return NULL;
    for (int i = 0; i < N_FIELDS; i++) {
        double v = get_field(s, &FIELDS[i]);
        PyObject *o = FIELDS[i].type == T_INT ? PyLong_FromLong((long)v) : PyFloat_FromDouble(v);
        if (o == NULL || PyDict_SetItemString(d, FIELDS[i].key, o) < 0) {
            Py_XDECREF(o);
            Py_DECREF(d);
            return NULL;
        }
        Py_DECREF(o);
    }
    return d;
}

static PyObject *py_default_settings(PyObject *self, PyObject *arg) {
    (void)self;
    int kind = parse_kind(arg);
    if (kind < 0) return NULL;
    adp_planner_settings s;
    if (fill_settings(kind, NULL, &s) < 0) return NULL;
    return settings_to_dict(&s);
}


static PyObject *raise_err(const adp_err *e) {
    PyErr_SetString(PyExc_ValueError, e->msg);
    return NULL;
}

/* Optional buffer: None leaves view->buf NULL. */
static int opt_buf(PyObject *obj, const char *name, Py_buffer *view, adp_kind kind, int ndim,
                   const Py_ssize_t *shape, int writable) {
    memset(view, 0, sizeof *view);
    if (obj == NULL || obj == Py_None) return 0;
    return adp_buf_get(obj, name, view, kind, ndim, shape, writable);
}

static void release(Py_buffer *v) {
    if (v->obj != NULL) PyBuffer_Release(v);
}

static PyObject *dt_bytes(const double *dt, int N) {
    return PyBytes_FromStringAndSize((const char *)dt, (Py_ssize_t)N * (Py_ssize_t)sizeof(double));
}

/* ------------------------------------------------------------------ schedules */

static PyObject *py_schedule_uniform(PyObject *self, PyObject *args) {
    (void)self;
    double T;
    int N;
    if (!PyArg_ParseTuple(args, "di:schedule_uniform", &T, &N)) return NULL;
    double dt[ADP_MAX_STEPS];
    adp_err e;
    if (adp_sched_uniform(T, N, dt, &e) < 0) return raise_err(&e);
    return dt_bytes(dt, N);
}

static PyObject *py_schedule_ddp(PyObject *self, PyObject *args) {
    (void)self;
    double T, p;
    int N;
    if (!PyArg_ParseTuple(args, "did:schedule_ddp", &T, &N, &p)) return NULL;
    double dt[ADP_MAX_STEPS];
    adp_err e;
    if (adp_sched_ddp(T, N, p, dt, &e) < 0) return raise_err(&e);
    return dt_bytes(dt, N);
}

static PyObject *py_schedule_adp(PyObject *self, PyObject *args, int incremental) {
    (void)self;
    double T, p, alpha;
    int N;
    if (!PyArg_ParseTuple(args, "didd", &T, &N, &p, &alpha)) return NULL;
    double dt[ADP_MAX_STEPS];
    adp_err e;
    int rc = incremental ? adp_sched_adp_incremental(T, N, p, alpha, dt, &e)
                         : adp_sched_adp_decremental(T, N, p, alpha, dt, &e);
    if (rc < 0) return raise_err(&e);
    return dt_bytes(dt, N);
}

static PyObject *py_schedule_adp_decremental(PyObject *self, PyObject *args) {
    return py_schedule_adp(self, args, 0);
}

static PyObject *py_schedule_adp_incremental(PyObject *self, PyObject *args) {
    return py_schedule_adp(self, args, 1);
}

static int get_dt(PyObject *obj, Py_buffer *view) {
    if (adp_buf_get(obj, "dt", view, ADP_F64, 1, NULL, 0) < 0) return -1;
    adp_err e;
    if (adp_sched_check((const double *)view->buf, view->shape[0], &e) < 0) {
        PyBuffer_Release(view);
        PyErr_SetString(PyExc_ValueError, e.msg);
        return -1;
    }
    return 0;
}

static PyObject *py_schedule_check(PyObject *self, PyObject *arg) {
    (void)self;
    Py_buffer v;
    if (get_dt(arg, &v) < 0) return NULL;
    PyBuffer_Release(&v);
    Py_RETURN_NONE;
}

/* ------------------------------------------------------------------ plan inputs */

typedef struct {
    double gx, gy, v0, w0, prev_v, prev_w, v_max;
} scalars;

static int check_scalars(const scalars *a, const adp_planner_settings *s) {
    if (adp_finite_arg(a->gx, "goal x") < 0 || adp_finite_arg(a->gy, "goal y") < 0 ||
        adp_finite_arg(a->v0, "state v") < 0 || adp_finite_arg(a->w0, "state w") < 0 ||
        adp_finite_arg(a->prev_v, "prev_v") < 0 || adp_finite_arg(a->prev_w, "prev_w") < 0 ||
        adp_finite_arg(a->v_max, "max_speed") < 0)
        return -1;
    if (!(a->v_max > s->lim.v_min && a->v_max <= s->lim.v_max)) {
        adp_raise(PyExc_ValueError, "max_speed must be in (limits.v_min, limits.v_max] = (%g, %g], got %g",
             s->lim.v_min, s->lim.v_max, a->v_max);
        return -1;
    }
    if (fabs(a->v0) > 100.0 || fabs(a->w0) > 100.0) {
        adp_raise(PyExc_ValueError, "state (v, w) = (%g, %g) is implausible (|value| > 100)", a->v0, a->w0);
        return -1;
    }
    if (fabs(a->gx) > 1e6 || fabs(a->gy) > 1e6) {
        PyErr_SetString(PyExc_ValueError, "goal coordinates must be within 1e6 m");
        return -1;
    }
    return 0;
}

/* ------------------------------------------------------------------ Planner type */

typedef struct {
    PyObject_HEAD
    adp_planner *p;
    int busy;
} PlannerObject;

static int Planner_init(PlannerObject *self, PyObject *args, PyObject *kw) {
    static char *kwlist[] = {"kind", "settings", "seed", NULL};
    PyObject *kindobj, *settings = NULL;
    unsigned long long seed = 0;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "O|OK:Planner", kwlist, &kindobj, &settings, &seed))
        return -1;
    if (self->busy) {
        PyErr_SetString(PyExc_RuntimeError, "Planner is busy");
        return -1;
    }
    int kind = parse_kind(kindobj);
    if (kind < 0) return -1;
    adp_planner_settings s;
    if (fill_settings(kind, settings, &s) < 0) return -1;
    adp_err e;
    adp_planner *p = adp_planner_new((adp_planner_kind)kind, &s, (uint64_t)seed, &e);
    if (p == NULL) {
        PyErr_SetString(PyExc_MemoryError, e.msg);
        return -1;
    }
    adp_planner_free(self->p);
    self->p = p;
    return 0;
}

static void Planner_dealloc(PlannerObject *self) {
    adp_planner_free(self->p);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static int planner_ready(PlannerObject *self) {
    if (self->p == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "Planner was not initialised");
        return -1;
    }
    if (self->busy) {
        PyErr_SetString(PyExc_RuntimeError, "Planner is already planning in another thread");
        return -1;
    }
    return 0;
}

static PyObject *Planner_plan(PlannerObject *self, PyObject *args, PyObject *kw) {
    static char *kwlist[] = {"grid", "goal_x", "goal_y", "v", "w", "prev_v", "prev_w", "max_speed",
                             "dt", "best_trajectory", "costs", "samples", "critics", "controls",
                             "noise", "extra", NULL};
    PyObject *gridobj, *dtobj, *bestobj, *costobj = Py_None, *sampobj = Py_None, *critobj = Py_None,
                                          *ctrlobj = Py_None, *noiseobj = Py_None, *extraobj = Py_None;
    scalars a;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "OdddddddOO|OOOOOO:plan", kwlist, &gridobj, &a.gx, &a.gy,
                                     &a.v0, &a.w0, &a.prev_v, &a.prev_w, &a.v_max, &dtobj, &bestobj,
                                     &costobj, &sampobj, &critobj, &ctrlobj, &noiseobj, &extraobj))
        return NULL;
    if (planner_ready(self) < 0) return NULL;
    adp_planner *P = self->p;
    ScanGridObject *grid = adp_as_built_grid(gridobj);
    if (grid == NULL || check_scalars(&a, &P->s) < 0) return NULL;
    Py_buffer dtv, bv, cv, sv, crv, ctv, nv, ev;
    memset(&bv, 0, sizeof bv);
    memset(&cv, 0, sizeof cv);
    memset(&sv, 0, sizeof sv);
    memset(&crv, 0, sizeof crv);
    memset(&ctv, 0, sizeof ctv);
    memset(&nv, 0, sizeof nv);
    memset(&ev, 0, sizeof ev);
    if (get_dt(dtobj, &dtv) < 0) return NULL;
    PyObject *result = NULL;
    const int N = (int)dtv.shape[0];
    int M = 0;
    if (extraobj != Py_None) {
        if (P->kind != ADP_DDP) {
            PyErr_SetString(PyExc_ValueError, "extra samples are only accepted by the ddp planner");
            goto done;
        }
        Py_ssize_t es[2] = {-1, 4};
        if (opt_buf(extraobj, "extra", &ev, ADP_F64, 2, es, 0) < 0) goto done;
        if (ev.shape[0] > P->s.max_extra) {
            PyErr_Format(PyExc_ValueError, "extra has %zd rows, more than planner.max_extra = %d",
                         ev.shape[0], P->s.max_extra);
            goto done;
        }
        M = (int)ev.shape[0];
        const double *x = (const double *)ev.buf;
        if (adp_check_finite(x, (Py_ssize_t)M * 4, "extra") < 0) goto done;
        for (int i = 0; i < M; i++) {
            if (x[4 * i + 2] < 0 || x[4 * i + 3] < 0 || x[4 * i + 2] > 10 || x[4 * i + 3] > 20) {
                adp_raise(PyExc_ValueError, "extra[%d] sigmas must be in [0, 10] and [0, 20], got %g, %g", i,
                     x[4 * i + 2], x[4 * i + 3]);
                goto done;
            }
            if (fabs(x[4 * i]) > 100 || fabs(x[4 * i + 1]) > 100) {
                adp_raise(PyExc_ValueError, "extra[%d] (v, w) must be within 100, got %g, %g", i, x[4 * i],
                     x[4 * i + 1]);
                goto done;
            }
        }
    }
    const int K = adp_planner_n_samples(P, M);
    Py_ssize_t bshape[2] = {N + 1, ADP_TRAJ_COLS};
    Py_ssize_t cshape[1] = {K};
    Py_ssize_t sshape[3] = {K, N + 1, ADP_TRAJ_COLS};
    Py_ssize_t crshape[2] = {K, ADP_N_CRITICS};
    Py_ssize_t ctshape[3] = {K, N, 2};
    if (adp_buf_get(bestobj, "best_trajectory", &bv, ADP_F64, 2, bshape, 1) < 0 ||
        opt_buf(costobj, "costs", &cv, ADP_F64, 1, cshape, 1) < 0 ||
        opt_buf(sampobj, "samples", &sv, ADP_F64, 3, sshape, 1) < 0 ||
        opt_buf(critobj, "critics", &crv, ADP_F64, 2, crshape, 1) < 0 ||
        opt_buf(ctrlobj, "controls", &ctv, ADP_F64, 3, ctshape, 1) < 0)
        goto done;
    if (noiseobj != Py_None) {
        int rows, cols;
        adp_planner_noise_shape(P, N, &rows, &cols);
        if (rows == 0) {
            PyErr_SetString(PyExc_ValueError, "the dwa planner draws no noise; noise must be None");
            goto done;
        }
        if ((P->kind == ADP_MPPI || P->kind == ADP_LOG_MPPI) && P->s.iterations != 1) {
            PyErr_SetString(PyExc_ValueError, "injected noise needs planner.iterations == 1");
            goto done;
        }
        Py_ssize_t nshape[3] = {K, rows, cols};
        if (opt_buf(noiseobj, "noise", &nv, ADP_F64, 3, nshape, 0) < 0) goto done;
        const double *z = (const double *)nv.buf;
        if (adp_check_finite(z, (Py_ssize_t)K * rows * cols, "noise") < 0) goto done;
        for (Py_ssize_t i = 0; i < (Py_ssize_t)K * rows * cols; i++) {
            if (fabs(z[i]) > 50.0) {
                adp_raise(PyExc_ValueError, "noise[%zd] = %g is not a plausible standard draw (|z| > 50)", i, z[i]);
                goto done;
            }
        }
        if (P->kind == ADP_DDP) {
            for (int k = 0; k < K; k++)
                for (int j = 0; j < 2; j++) {
                    double u = z[(long)k * rows * 2 + j];
                    if (!(u >= 0.0 && u <= 1.0)) {
                        adp_raise(PyExc_ValueError, "noise[%d, 0, %d] must be a uniform in [0, 1], got %g", k, j, u);
                        goto done;
                    }
                }
        }
    }
    if (adp_grid_cover_for(grid, adp_plan_reach(P, (const double *)dtv.buf, N, a.v0, a.v_max)) < 0)
        goto done;
    adp_plan_in in = {grid->g.built ? &grid->g : NULL, a.gx, a.gy, a.v0, a.w0, a.prev_v, a.prev_w, a.v_max,
                      (const double *)dtv.buf, N, nv.buf, ev.buf, M, sv.buf != NULL};
    adp_plan_out out;
    adp_err e;
    int rc;
    self->busy = 1;
    grid->readers++;
    Py_BEGIN_ALLOW_THREADS
    rc = adp_planner_plan(P, &in, &out, &e);
    Py_END_ALLOW_THREADS
    grid->readers--;
    self->busy = 0;
    if (rc < 0) {
        raise_err(&e);
        goto done;
    }
    memcpy(bv.buf, P->best_traj, (size_t)(N + 1) * ADP_TRAJ_COLS * sizeof(double));
    if (cv.buf) memcpy(cv.buf, P->cost, (size_t)K * sizeof(double));
    if (sv.buf) memcpy(sv.buf, P->traj, (size_t)K * (N + 1) * ADP_TRAJ_COLS * sizeof(double));
    if (crv.buf) memcpy(crv.buf, P->critics, (size_t)K * ADP_N_CRITICS * sizeof(double));
    if (ctv.buf) memcpy(ctv.buf, P->ctrl, (size_t)K * N * 2 * sizeof(double));
    result = Py_BuildValue("(ddiiiilll)", out.v, out.w, out.best, out.n_samples, out.n_feasible,
                           out.best_collides, out.rollout_steps, out.collision_checks, out.ns);
done:
    PyBuffer_Release(&dtv);
    release(&bv);
    release(&cv);
    release(&sv);
    release(&crv);
    release(&ctv);
    release(&nv);
    release(&ev);
    return result;
}

static PyObject *Planner_reset(PlannerObject *self, PyObject *arg) {
    if (planner_ready(self) < 0) return NULL;
    unsigned long long seed = PyLong_AsUnsignedLongLong(arg);
    if (PyErr_Occurred()) {
        PyErr_Clear();
        PyErr_Format(PyExc_ValueError, "seed must be an int in [0, 2**64), got %R", arg);
        return NULL;
    }
    adp_planner_reset(self->p, (uint64_t)seed);
    Py_RETURN_NONE;
}

static PyObject *Planner_set_checks_per_step(PlannerObject *self, PyObject *arg) {
    if (planner_ready(self) < 0) return NULL;
    if (self->busy) {
        PyErr_SetString(PyExc_RuntimeError, "planner is in use by another thread");
        return NULL;
    }
    long n = PyLong_AsLong(arg);
    if (PyErr_Occurred() || n < 1 || n > 100) {
        PyErr_Clear();
        PyErr_Format(PyExc_ValueError, "checks_per_step must be an int in 1..100, got %R", arg);
        return NULL;
    }
    self->p->s.cost.checks_per_step = (int)n;
    Py_RETURN_NONE;
}

static PyObject *Planner_last_noise(PlannerObject *self, PyObject *out) {
    if (planner_ready(self) < 0) return NULL;
    adp_planner *P = self->p;
    int rows, cols;
    adp_planner_noise_shape(P, P->last_N, &rows, &cols);
    Py_ssize_t shape[3] = {P->last_K, rows, cols};
    if (rows == 0 || P->last_N == 0) {
        PyErr_SetString(PyExc_ValueError, "no noise to read: the planner draws none or has not planned");
        return NULL;
    }
    Py_buffer v;
    if (adp_buf_get(out, "out", &v, ADP_F64, 3, shape, 1) < 0) return NULL;
    memcpy(v.buf, P->noise, (size_t)P->last_K * rows * cols * sizeof(double));
    PyBuffer_Release(&v);
    Py_RETURN_NONE;
}

static PyObject *Planner_n_samples(PlannerObject *self, PyObject *arg) {
    if (self->p == NULL) return PyErr_Format(PyExc_RuntimeError, "Planner was not initialised");
    long m = PyLong_AsLong(arg);
    if (m == -1 && PyErr_Occurred()) return NULL;
    if (m < 0 || m > self->p->s.max_extra || (m > 0 && self->p->kind != ADP_DDP))
        return PyErr_Format(PyExc_ValueError, "n_extra %ld is not allowed: only the ddp planner takes extra samples, at most planner.max_extra = %d", m, self->p->s.max_extra);
    return PyLong_FromLong(adp_planner_n_samples(self->p, (int)m));
}

static PyObject *Planner_reach(PlannerObject *self, PyObject *args) {
    if (self->p == NULL) return PyErr_Format(PyExc_RuntimeError, "Planner was not initialised");
    PyObject *dtobj;
    double v0, vmax;
    if (!PyArg_ParseTuple(args, "Odd:reach", &dtobj, &v0, &vmax)) return NULL;
    if (adp_finite_arg(v0, "v") < 0 || adp_finite_arg(vmax, "max_speed") < 0) return NULL;
    Py_buffer dtv;
    if (get_dt(dtobj, &dtv) < 0) return NULL;
    const double r = adp_plan_reach(self->p, (const double *)dtv.buf, (int)dtv.shape[0], v0, vmax);
    PyBuffer_Release(&dtv);
    return PyFloat_FromDouble(r);
}

static PyObject *Planner_noise_shape(PlannerObject *self, PyObject *arg) {
    if (self->p == NULL) return PyErr_Format(PyExc_RuntimeError, "Planner was not initialised");
    long N = PyLong_AsLong(arg);
    if (N == -1 && PyErr_Occurred()) return NULL;
    if (N < 1 || N > ADP_MAX_STEPS) return PyErr_Format(PyExc_ValueError, "N must be in 1..%d, got %ld", ADP_MAX_STEPS, N);
    int rows, cols;
    adp_planner_noise_shape(self->p, (int)N, &rows, &cols);
    return Py_BuildValue("(ii)", rows, cols);
}

static PyObject *Planner_get_kind(PlannerObject *self, void *c) {
    (void)c;
    if (self->p == NULL) Py_RETURN_NONE;
    return PyUnicode_FromString(KIND_NAMES[self->p->kind]);
}

static PyObject *Planner_get_settings(PlannerObject *self, void *c) {
    (void)c;
    if (self->p == NULL) Py_RETURN_NONE;
    return settings_to_dict(&self->p->s);
}

static PyGetSetDef Planner_getset[] = {
    {"kind", (getter)Planner_get_kind, NULL, "planner kind", NULL},
    {"settings", (getter)Planner_get_settings, NULL, "the validated settings (dict)", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyMethodDef Planner_methods[] = {
    {"plan", (PyCFunction)(void (*)(void))Planner_plan, METH_VARARGS | METH_KEYWORDS,
     "plan(grid, goal_x, goal_y, v, w, prev_v, prev_w, max_speed, dt, best_trajectory, costs=None, "
     "samples=None, critics=None, controls=None, noise=None, extra=None) -> (v, w, best, n_samples, "
     "n_feasible, best_collides, rollout_steps, collision_checks, ns)"},
    {"reset", (PyCFunction)Planner_reset, METH_O, "reset(seed): reseed, forget warm start and previous command"},
    {"set_checks_per_step", (PyCFunction)Planner_set_checks_per_step, METH_O,
     "set_checks_per_step(n): collision checks per rollout step from the next plan on (1..100)"},
    {"last_noise", (PyCFunction)Planner_last_noise, METH_O, "last_noise(out): copy the noise of the last plan"},
    {"n_samples", (PyCFunction)Planner_n_samples, METH_O, "n_samples(n_extra) -> samples one plan draws"},
    {"noise_shape", (PyCFunction)Planner_noise_shape, METH_O, "noise_shape(N) -> (rows, cols) per sample"},
    {"reach", (PyCFunction)Planner_reach, METH_VARARGS,
     "reach(dt, v, max_speed) -> how far (m, in x and y) from the base a plan reads the scan grid"},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject PlannerType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "adp._core.Planner",
    .tp_basicsize = sizeof(PlannerObject),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Planner(kind, settings=None, seed=0): one dwa / mppi / log_mppi / ddp planner",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Planner_init,
    .tp_dealloc = (destructor)Planner_dealloc,
    .tp_methods = Planner_methods,
    .tp_getset = Planner_getset,
};

/* ------------------------------------------------------------------ rollout / evaluate */

static PyObject *py_rollout(PyObject *self, PyObject *args, PyObject *kw) {
    (void)self;
    static char *kwlist[] = {"settings", "controls", "dt", "v", "w", "max_speed", "out", NULL};
    PyObject *settings, *uobj, *dtobj, *outobj;
    double v0, w0, vmax;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "OOOdddO:rollout", kwlist, &settings, &uobj, &dtobj, &v0, &w0,
                                     &vmax, &outobj))
        return NULL;
    adp_planner_settings s;
    if (fill_settings(0, settings, &s) < 0) return NULL;
    scalars a = {0, 0, v0, w0, 0, 0, vmax};
    if (check_scalars(&a, &s) < 0) return NULL;
    Py_buffer dtv, uv, ov;
    if (get_dt(dtobj, &dtv) < 0) return NULL;
    Py_ssize_t N = dtv.shape[0];
    Py_ssize_t ushape[2] = {N, 2}, oshape[2] = {N + 1, ADP_TRAJ_COLS};
    if (adp_buf_get(uobj, "controls", &uv, ADP_F64, 2, ushape, 0) < 0) {
        PyBuffer_Release(&dtv);
        return NULL;
    }
    if (adp_check_finite((const double *)uv.buf, 2 * N, "controls") < 0 ||
        adp_buf_get(outobj, "out", &ov, ADP_F64, 2, oshape, 1) < 0) {
        PyBuffer_Release(&dtv);
        PyBuffer_Release(&uv);
        return NULL;
    }
    adp_rollout(&s.lim, vmax, v0, w0, (const double *)uv.buf, (const double *)dtv.buf, (int)N, (double *)ov.buf);
    PyBuffer_Release(&dtv);
    PyBuffer_Release(&uv);
    PyBuffer_Release(&ov);
    Py_RETURN_NONE;
}

static PyObject *py_evaluate(PyObject *self, PyObject *args, PyObject *kw) {
    (void)self;
    static char *kwlist[] = {"kind", "settings", "grid", "controls", "dt", "goal_x", "goal_y", "v", "w",
                             "prev_v", "prev_w", "max_speed", "trajectories", "critics", "collided",
                             "costs", "hit_times", NULL};
    PyObject *kindobj, *settings, *gridobj, *uobj, *dtobj, *tobj, *cobj, *colobj, *costobj, *hitobj;
    scalars a;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "OOOOOdddddddOOOOO:evaluate", kwlist, &kindobj, &settings,
                                     &gridobj, &uobj, &dtobj, &a.gx, &a.gy, &a.v0, &a.w0, &a.prev_v,
                                     &a.prev_w, &a.v_max, &tobj, &cobj, &colobj, &costobj, &hitobj))
        return NULL;
    int kind = parse_kind(kindobj);
    if (kind < 0) return NULL;
    adp_planner_settings s;
    if (fill_settings(kind, settings, &s) < 0 || check_scalars(&a, &s) < 0) return NULL;
    ScanGridObject *grid = adp_as_built_grid(gridobj);
    if (grid == NULL) return NULL;
    Py_buffer dtv, uv, tv, cv, colv, costv, hv;
    memset(&hv, 0, sizeof hv);
    memset(&uv, 0, sizeof uv);
    memset(&tv, 0, sizeof tv);
    memset(&cv, 0, sizeof cv);
    memset(&colv, 0, sizeof colv);
    memset(&costv, 0, sizeof costv);
    if (get_dt(dtobj, &dtv) < 0) return NULL;
    PyObject *result = NULL;
    const Py_ssize_t N = dtv.shape[0];
    Py_ssize_t ushape[3] = {-1, N, 2};
    if (adp_buf_get(uobj, "controls", &uv, ADP_F64, 3, ushape, 0) < 0) goto done;
    const Py_ssize_t K = uv.shape[0];
    if (K < 1) {
        PyErr_SetString(PyExc_ValueError, "controls must hold at least one sample");
        goto done;
    }
    if (adp_check_finite((const double *)uv.buf, K * N * 2, "controls") < 0) goto done;
    Py_ssize_t tshape[3] = {K, N + 1, ADP_TRAJ_COLS}, cshape[2] = {K, ADP_N_CRITICS}, kshape[1] = {K};
    if (adp_buf_get(tobj, "trajectories", &tv, ADP_F64, 3, tshape, 1) < 0 ||
        adp_buf_get(cobj, "critics", &cv, ADP_F64, 2, cshape, 1) < 0 ||
        adp_buf_get(colobj, "collided", &colv, ADP_U8, 1, kshape, 1) < 0 ||
        adp_buf_get(costobj, "costs", &costv, ADP_F64, 1, kshape, 1) < 0 ||
        adp_buf_get(hitobj, "hit_times", &hv, ADP_F64, 1, kshape, 1) < 0)
        goto done;
    if (adp_grid_cover_for(grid, INFINITY) < 0) goto done;
    adp_plan_in in = {&grid->g, a.gx, a.gy, a.v0, a.w0, a.prev_v, a.prev_w, a.v_max,
                      (const double *)dtv.buf, (int)N, NULL, NULL, 0, 1};
    adp_eval_ctx ctx;
    adp_make_ctx(&s, &in, &ctx);
    long checks = 0;
    grid->readers++;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t k = 0; k < K; k++) {
        ((unsigned char *)colv.buf)[k] = (unsigned char)adp_eval_sample(
            &ctx, (const double *)uv.buf + k * N * 2, (double *)tv.buf + k * (N + 1) * ADP_TRAJ_COLS,
            (double *)cv.buf + k * ADP_N_CRITICS, (double *)hv.buf + k, &checks);
    }
    adp_normalise((const double *)cv.buf, (const unsigned char *)colv.buf, (int)K, &s.weights,
                  (double *)costv.buf);
    Py_END_ALLOW_THREADS
    grid->readers--;
    result = Py_BuildValue("(ll)", (long)(K * N), checks);
done:
    PyBuffer_Release(&dtv);
    release(&uv);
    release(&tv);
    release(&cv);
    release(&colv);
    release(&costv);
    release(&hv);
    return result;
}

/* ------------------------------------------------------------------ module */

static PyMethodDef planner_functions[] = {
    {"schedule_uniform", py_schedule_uniform, METH_VARARGS, "schedule_uniform(T, N) -> bytes of N float64 dt"},
    {"schedule_ddp", py_schedule_ddp, METH_VARARGS, "schedule_ddp(T, N, p) -> bytes of N float64 dt"},
    {"schedule_adp_decremental", py_schedule_adp_decremental, METH_VARARGS,
     "schedule_adp_decremental(T, N, p, alpha) -> bytes of N float64 dt"},
    {"schedule_adp_incremental", py_schedule_adp_incremental, METH_VARARGS,
     "schedule_adp_incremental(T, N, p, alpha) -> bytes of N float64 dt"},
    {"schedule_check", py_schedule_check, METH_O, "schedule_check(dt): ValueError unless a valid dt list"},
    {"default_settings", py_default_settings, METH_O, "default_settings(kind) -> dict of every setting"},
    {"rollout", (PyCFunction)(void (*)(void))py_rollout, METH_VARARGS | METH_KEYWORDS,
     "rollout(settings, controls, dt, v, w, max_speed, out): one rollout into out (N+1, 5)"},
    {"evaluate", (PyCFunction)(void (*)(void))py_evaluate, METH_VARARGS | METH_KEYWORDS,
     "evaluate(kind, settings, grid, controls, dt, goal_x, goal_y, v, w, prev_v, prev_w, max_speed, "
     "trajectories, critics, collided, costs, hit_times) -> (rollout_steps, collision_checks)"},
    {NULL, NULL, 0, NULL},
};

int adp_bind_planner(PyObject *m) {
    if (adp_bind_scangrid(m) < 0 || PyType_Ready(&PlannerType) < 0) return -1;
    Py_INCREF(&PlannerType);
    if (PyModule_AddObject(m, "Planner", (PyObject *)&PlannerType) < 0) {
        Py_DECREF(&PlannerType);
        return -1;
    }
    if (PyModule_AddFunctions(m, planner_functions) < 0) return -1;
    if (PyModule_AddIntConstant(m, "MAX_STEPS", ADP_MAX_STEPS) < 0) return -1;
    if (PyModule_AddIntConstant(m, "N_CRITICS", ADP_N_CRITICS) < 0) return -1;
    if (PyModule_AddObject(m, "VECTOR_LANES", PyBool_FromLong(adp_lanes_available())) < 0)
        return -1;
    return 0;
}
