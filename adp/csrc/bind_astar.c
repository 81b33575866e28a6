/* Binding of global planning (astar.h) and occupancy mapping (mapping.h): buffer protocol only.
 * The Python wrappers (adp/planning/global_planner.py, adp/planning/mapping.py) allocate the
 * output arrays; these functions check every buffer and argument and never crash on bad input. */
#include "bind_common.h"

#include <math.h>
#include <stdlib.h>

#include "astar.h"
#include "localgoal.h"
#include "mapping.h"

/* Grids up to this many cells a side; far beyond the few hundred the project uses, small enough
 * that rows*cols and the path buffer stay well inside int range. */
#define MAX_SIDE 8192

/* A 2-D uint8 (or bool) or int8 grid; non-zero cells are blocked. */
static int get_grid(PyObject *obj, const char *name, Py_buffer *view) {
    if (adp_buf_get(obj, name, view, ADP_U8, 2, NULL, 0) == 0) goto check;
    if (!PyErr_ExceptionMatches(PyExc_TypeError)) return -1;
    PyErr_Clear();
    if (adp_buf_get(obj, name, view, ADP_I8, 2, NULL, 0) == 0) goto check;
    if (PyErr_ExceptionMatches(PyExc_TypeError)) {
        /* Report the uint8 failure, which names both the accepted kinds. */
        PyErr_Clear();
        PyErr_Format(PyExc_TypeError,
                     "%s must be a C-contiguous 2-D uint8, bool or int8 array", name);
    }
    return -1;
check:
    if (view->shape[0] < 1 || view->shape[1] < 1 || view->shape[0] > MAX_SIDE ||
        view->shape[1] > MAX_SIDE) {
        PyErr_Format(PyExc_ValueError, "%s has shape (%zd, %zd); each side must be in [1, %d]",
                     name, view->shape[0], view->shape[1], MAX_SIDE);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

static PyObject *py_inflate(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *grid_o, *out_o;
    double radius;
    int square;
    if (!PyArg_ParseTuple(args, "OdpO:inflate", &grid_o, &radius, &square, &out_o)) return NULL;
    if (!isfinite(radius) || radius < 0.0) {
        PyErr_Format(PyExc_ValueError, "inflation radius must be a finite number >= 0, got %R",
                     PyTuple_GET_ITEM(args, 1));
        return NULL;
    }
    Py_buffer g, o;
    if (get_grid(grid_o, "grid", &g) < 0) return NULL;
    Py_ssize_t shape[2] = {g.shape[0], g.shape[1]};
    if (adp_buf_get(out_o, "out", &o, ADP_U8, 2, shape, 1) < 0) {
        PyBuffer_Release(&g);
        return NULL;
    }
    if (o.buf == g.buf) {
        PyErr_SetString(PyExc_ValueError, "out must not share memory with grid");
    } else {
        adp_inflate(g.buf, (int)shape[0], (int)shape[1], radius,
                    square ? ADP_INFLATE_SQUARE : ADP_INFLATE_DISK, o.buf);
    }
    PyBuffer_Release(&o);
    PyBuffer_Release(&g);
    if (PyErr_Occurred()) return NULL;
    Py_RETURN_NONE;
}

static int check_cell(const Py_buffer *g, const char *what, long r, long c) {
    const uint8_t *b = g->buf;
    if (r < 0 || r >= g->shape[0] || c < 0 || c >= g->shape[1]) {
        PyErr_Format(PyExc_ValueError, "%s cell (%ld, %ld) is outside the grid of shape (%zd, %zd)",
                     what, r, c, g->shape[0], g->shape[1]);
        return -1;
    }
    if (b[r * g->shape[1] + c]) {
        PyErr_Format(PyExc_ValueError, "%s cell (%ld, %ld) is blocked", what, r, c);
        return -1;
    }
    return 0;
}

static PyObject *py_astar(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *grid_o, *out_o;
    long sr, sc, gr, gc;
    int corner_cut;
    if (!PyArg_ParseTuple(args, "O(ll)(ll)pO:astar", &grid_o, &sr, &sc, &gr, &gc, &corner_cut,
                          &out_o))
        return NULL;
    Py_buffer g, o;
    if (get_grid(grid_o, "grid", &g) < 0) return NULL;
    if (check_cell(&g, "start", sr, sc) < 0 || check_cell(&g, "goal", gr, gc) < 0) {
        PyBuffer_Release(&g);
        return NULL;
    }
    Py_ssize_t shape[2] = {g.shape[0] * g.shape[1], 2};
    if (adp_buf_get(out_o, "path_out", &o, ADP_I64, 2, shape, 1) < 0) {
        PyBuffer_Release(&g);
        return NULL;
    }
    double cost = 0.0;
    int n;
    Py_BEGIN_ALLOW_THREADS
    n = adp_astar(g.buf, (int)g.shape[0], (int)g.shape[1], (int)sr, (int)sc, (int)gr, (int)gc,
                  corner_cut, o.buf, &cost);
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&o);
    PyBuffer_Release(&g);
    if (n == -2) return PyErr_NoMemory();
    if (n < 0) {
        PyErr_SetString(PyExc_ValueError, "astar: invalid start or goal");
        return NULL;
    }
    return Py_BuildValue("(id)", n, n > 0 ? cost : INFINITY);
}

static PyObject *py_nearest_free(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *grid_o;
    long r, c;
    if (!PyArg_ParseTuple(args, "O(ll):nearest_free", &grid_o, &r, &c)) return NULL;
    Py_buffer g;
    if (get_grid(grid_o, "grid", &g) < 0) return NULL;
    if (r < 0 || r >= g.shape[0] || c < 0 || c >= g.shape[1]) {
        PyErr_Format(PyExc_ValueError, "cell (%ld, %ld) is outside the grid of shape (%zd, %zd)",
                     r, c, g.shape[0], g.shape[1]);
        PyBuffer_Release(&g);
        return NULL;
    }
    int orow = 0, ocol = 0;
    int found = adp_nearest_free(g.buf, (int)g.shape[0], (int)g.shape[1], (int)r, (int)c, &orow,
                                 &ocol);
    PyBuffer_Release(&g);
    if (!found) Py_RETURN_NONE;
    return Py_BuildValue("(ii)", orow, ocol);
}

/* A float64 (n, 2) polyline of finite points, 1 <= n <= 2^30, as `path`. */
static int get_path(PyObject *obj, Py_buffer *view) {
    static const Py_ssize_t pshape[2] = {-1, 2};
    if (adp_buf_get(obj, "path", view, ADP_F64, 2, pshape, 0) < 0) return -1;
    if (view->shape[0] < 1 || view->shape[0] > (Py_ssize_t)1 << 30) {
        PyErr_SetString(PyExc_ValueError, "path must hold at least one point");
        PyBuffer_Release(view);
        return -1;
    }
    if (adp_check_finite(view->buf, view->shape[0] * 2, "path") < 0) {
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

static PyObject *py_path_lookahead(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *pts_o, *out_o;
    double px, py, dist;
    if (!PyArg_ParseTuple(args, "O(dd)dO:path_lookahead", &pts_o, &px, &py, &dist, &out_o))
        return NULL;
    if (!isfinite(px) || !isfinite(py)) {
        PyErr_SetString(PyExc_ValueError, "position must be finite");
        return NULL;
    }
    if (!isfinite(dist) || dist < 0.0) {
        PyErr_Format(PyExc_ValueError, "lookahead distance must be finite and >= 0, got %R",
                     PyTuple_GET_ITEM(args, 2));
        return NULL;
    }
    Py_buffer p, o;
    static const Py_ssize_t oshape[1] = {2};
    if (get_path(pts_o, &p) < 0) return NULL;
    if (adp_buf_get(out_o, "out", &o, ADP_F64, 1, oshape, 1) < 0) {
        PyBuffer_Release(&p);
        return NULL;
    }
    double s = adp_path_lookahead(p.buf, (int)p.shape[0], px, py, dist, o.buf);
    PyBuffer_Release(&o);
    PyBuffer_Release(&p);
    return PyFloat_FromDouble(s);
}

static int finite_arg(double v, const char *name) {
    if (isfinite(v)) return 0;
    PyErr_Format(PyExc_ValueError, "%s must be finite, got %f", name, v);
    return -1;
}

static PyObject *py_sight_goal(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *pts_o, *l_o, *out_o;
    double px, py;
    adp_sight_params sp;
    adp_map_view mv;
    if (!PyArg_ParseTuple(args, "O(dd)(dddd)O(ddd)fO:sight_goal", &pts_o, &px, &py,
                          &sp.lookahead, &sp.step, &sp.clearance, &sp.tolerance, &l_o, &mv.x0,
                          &mv.y0, &mv.res, &mv.threshold, &out_o))
        return NULL;
    if (!isfinite(px) || !isfinite(py)) {
        PyErr_Format(PyExc_ValueError, "position must be finite, got (%f, %f)", px, py);
        return NULL;
    }
    if (!(isfinite(sp.lookahead) && sp.lookahead > 0.0) || !(isfinite(sp.step) && sp.step > 0.0)) {
        PyErr_Format(PyExc_ValueError, "lookahead and step must be finite and > 0, got %f, %f",
                     sp.lookahead, sp.step);
        return NULL;
    }
    if (sp.lookahead / sp.step > 1e6) {
        PyErr_Format(PyExc_ValueError, "lookahead / step is %g candidates; at most 1e6",
                     sp.lookahead / sp.step);
        return NULL;
    }
    if (!isfinite(sp.clearance) || !isfinite(sp.tolerance)) {
        PyErr_Format(PyExc_ValueError, "clearance and tolerance must be finite, got %f, %f",
                     sp.clearance, sp.tolerance);
        return NULL;
    }
    if (finite_arg(mv.x0, "map origin x") || finite_arg(mv.y0, "map origin y")) return NULL;
    if (!(mv.res > 0.0) || !isfinite(mv.res)) {
        PyErr_Format(PyExc_ValueError, "map resolution must be > 0, got %f", mv.res);
        return NULL;
    }
    Py_buffer p, L, o;
    static const Py_ssize_t oshape[1] = {2};
    if (get_path(pts_o, &p) < 0) return NULL;
    if (adp_buf_get(l_o, "logodds", &L, ADP_F32, 2, NULL, 0) < 0) {
        PyBuffer_Release(&p);
        return NULL;
    }
    if (L.shape[0] < 1 || L.shape[1] < 1 || L.shape[0] > MAX_SIDE || L.shape[1] > MAX_SIDE) {
        PyErr_Format(PyExc_ValueError, "logodds has shape (%zd, %zd); each side must be in [1, %d]",
                     L.shape[0], L.shape[1], MAX_SIDE);
        PyBuffer_Release(&L);
        PyBuffer_Release(&p);
        return NULL;
    }
    if (adp_buf_get(out_o, "out", &o, ADP_F64, 1, oshape, 1) < 0) {
        PyBuffer_Release(&L);
        PyBuffer_Release(&p);
        return NULL;
    }
    mv.logodds = L.buf;
    mv.nx = (int)L.shape[0];
    mv.ny = (int)L.shape[1];
    int rc;
    Py_BEGIN_ALLOW_THREADS
    rc = adp_sight_goal(p.buf, (int)p.shape[0], px, py, &sp, &mv, o.buf);
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&o);
    PyBuffer_Release(&L);
    PyBuffer_Release(&p);
    if (rc < 0) return PyErr_NoMemory();
    Py_RETURN_NONE;
}

static PyObject *py_map_update(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *l_o, *st_o, *r_o;
    int scan_id;
    adp_map_params p;
    adp_scan sc;
    if (!PyArg_ParseTuple(args, "OOi(ddd)(ffff)dOdddd(ddd):map_update", &l_o, &st_o, &scan_id,
                          &p.x0, &p.y0, &p.res, &p.l_free, &p.l_occ, &p.l_min, &p.l_max,
                          &p.max_range, &r_o, &sc.angle_min, &sc.angle_inc, &sc.range_min,
                          &sc.range_max, &sc.x, &sc.y, &sc.yaw))
        return NULL;
    if (scan_id < 1 || scan_id >= (1 << 30)) {
        PyErr_Format(PyExc_ValueError, "scan_id must be in [1, 2^30), got %d", scan_id);
        return NULL;
    }
    if (finite_arg(p.x0, "map origin x") || finite_arg(p.y0, "map origin y") ||
        finite_arg(sc.angle_min, "angle_min") || finite_arg(sc.angle_inc, "angle_increment") ||
        finite_arg(sc.x, "sensor x") || finite_arg(sc.y, "sensor y") ||
        finite_arg(sc.yaw, "sensor yaw"))
        return NULL;
    if (!isfinite(p.l_free) || !isfinite(p.l_occ) || !isfinite(p.l_min) || !isfinite(p.l_max) ||
        !(p.l_min <= p.l_max)) {
        PyErr_Format(PyExc_ValueError,
                     "log-odds parameters must be finite with l_min <= l_max, got (%f, %f, %f, %f)",
                     p.l_free, p.l_occ, p.l_min, p.l_max);
        return NULL;
    }
    if (!(p.res > 0.0) || !isfinite(p.res)) {
        PyErr_Format(PyExc_ValueError, "map resolution must be > 0, got %f", p.res);
        return NULL;
    }
    if (!(p.max_range > 0.0) || !(sc.range_max > 0.0) || !(sc.range_min >= 0.0) ||
        !isfinite(sc.range_min)) {
        PyErr_Format(PyExc_ValueError,
                     "ranges limits must satisfy 0 <= range_min, 0 < range_max, 0 < max_range; "
                     "got %f, %f, %f", sc.range_min, sc.range_max, p.max_range);
        return NULL;
    }
    if (!isfinite(p.max_range)) p.max_range = sc.range_max;
    if (!isfinite(sc.range_max) && !isfinite(p.max_range)) {
        PyErr_SetString(PyExc_ValueError, "range_max and max_range cannot both be infinite");
        return NULL;
    }
    Py_buffer L, S, R;
    if (adp_buf_get(l_o, "logodds", &L, ADP_F32, 2, NULL, 1) < 0) return NULL;
    if (L.shape[0] < 1 || L.shape[1] < 1 || L.shape[0] > MAX_SIDE || L.shape[1] > MAX_SIDE) {
        PyErr_Format(PyExc_ValueError, "logodds has shape (%zd, %zd); each side must be in [1, %d]",
                     L.shape[0], L.shape[1], MAX_SIDE);
        PyBuffer_Release(&L);
        return NULL;
    }
    Py_ssize_t shape[2] = {L.shape[0], L.shape[1]};
    if (adp_buf_get(st_o, "stamp", &S, ADP_I32, 2, shape, 1) < 0) {
        PyBuffer_Release(&L);
        return NULL;
    }
    double *tmp = NULL;
    int ok = adp_buf_get(r_o, "ranges", &R, ADP_F64, 1, NULL, 0) == 0;
    if (ok) {
        sc.ranges = R.buf;
    } else if (PyErr_ExceptionMatches(PyExc_TypeError)) {
        /* float32 scans are common (ROS LaserScan); widen them once. */
        PyErr_Clear();
        if (adp_buf_get(r_o, "ranges", &R, ADP_F32, 1, NULL, 0) == 0) {
            const float *f = R.buf;
            tmp = malloc((R.shape[0] > 0 ? R.shape[0] : 1) * sizeof *tmp);
            if (tmp == NULL) {
                PyBuffer_Release(&R);
                PyErr_NoMemory();
            } else {
                for (Py_ssize_t k = 0; k < R.shape[0]; k++) tmp[k] = f[k];
                sc.ranges = tmp;
                ok = 1;
            }
        } else if (PyErr_ExceptionMatches(PyExc_TypeError)) {
            PyErr_Clear();
            PyErr_SetString(PyExc_TypeError,
                            "ranges must be a C-contiguous 1-D float64 or float32 array");
        }
    }
    if (!ok) {
        PyBuffer_Release(&S);
        PyBuffer_Release(&L);
        return NULL;
    }
    long updated = -1;
    if (R.shape[0] > (1 << 20)) {
        PyErr_Format(PyExc_ValueError, "ranges has %zd beams, more than 2^20", R.shape[0]);
    } else {
        sc.n = (int)R.shape[0];
        p.nx = (int)shape[0];
        p.ny = (int)shape[1];
        Py_BEGIN_ALLOW_THREADS
        updated = adp_map_update(&p, L.buf, S.buf, scan_id, &sc);
        Py_END_ALLOW_THREADS
        if (updated < 0) PyErr_NoMemory();
    }
    free(tmp);
    PyBuffer_Release(&R);
    PyBuffer_Release(&S);
    PyBuffer_Release(&L);
    if (updated < 0) return NULL;
    return PyLong_FromLong(updated);
}

static PyMethodDef astar_methods[] = {
    {"inflate", py_inflate, METH_VARARGS,
     "inflate(grid, radius_cells, square, out) -> None: out = cells within radius of a blocked "
     "cell (disk, or square when square is true)."},
    {"astar", py_astar, METH_VARARGS,
     "astar(grid, start, goal, corner_cut, path_out) -> (n, cost): 8-connected A*; path_out "
     "(rows*cols, 2) int64 receives n (row, col) cells, n = 0 when there is no path."},
    {"nearest_free", py_nearest_free, METH_VARARGS,
     "nearest_free(grid, cell) -> (row, col) | None: nearest free cell (Euclidean)."},
    {"path_lookahead", py_path_lookahead, METH_VARARGS,
     "path_lookahead(path, position, distance, out) -> s: project position onto the polyline, "
     "walk distance along it, write the point to out (2,) and return its arc length."},
    {"sight_goal", py_sight_goal, METH_VARARGS,
     "sight_goal(path, position, (lookahead, step, clearance, tolerance), logodds, "
     "(x0, y0, res), threshold, out) -> None: the local goal in sight along the path "
     "(localgoal.h), written to out (2,)."},
    {"map_update", py_map_update, METH_VARARGS,
     "map_update(logodds, stamp, scan_id, (x0, y0, res), (l_free, l_occ, l_min, l_max), "
     "max_range, ranges, angle_min, angle_increment, range_min, range_max, (x, y, yaw)) -> "
     "cells updated: integrate one laser scan into a float32 log-odds grid."},
    {NULL, NULL, 0, NULL},
};

int adp_bind_astar(PyObject *m) {
    return PyModule_AddFunctions(m, astar_methods);
}
