/* Occupancy mapping core (see mapping.h): log-odds updates along laser beams by exact grid
 * traversal (Amanatides-Woo), beams clipped to the map with Liang-Barsky. */
#include "mapping.h"

#include <math.h>
#include <stdlib.h>

typedef struct {
    const adp_map_params *p;
    float *l;
    int32_t *stamp;
    int32_t tag_free, tag_occ;
    long updated;
} ctx;

static void add(ctx *c, size_t k, float dl) {
    float v = c->l[k] + dl;
    c->l[k] = v < c->p->l_min ? c->p->l_min : (v > c->p->l_max ? c->p->l_max : v);
    c->updated++;
}

static inline void mark_free(ctx *c, size_t k) {
    /* tag_free = 2 id and tag_occ = 2 id + 1: one comparison tells "touched by this scan" */
    if ((c->stamp[k] | 1) == c->tag_occ) return;
    c->stamp[k] = c->tag_free;
    add(c, k, c->p->l_free);
}

static void mark_occ(ctx *c, int i, int j) {
    size_t k = (size_t)i * (size_t)c->p->ny + (size_t)j;
    if (c->stamp[k] == c->tag_occ) return;
    c->stamp[k] = c->tag_occ;
    add(c, k, c->p->l_occ);
}

/* Clip the segment (u0,v0)-(u1,v1) to [0,U]x[0,V] in place.  Returns 0 when nothing is
 * left. */
static int clip(double *u0, double *v0, double *u1, double *v1, double U, double V) {
    double du = *u1 - *u0, dv = *v1 - *v0, t0 = 0.0, t1 = 1.0;
    const double pk[4] = {-du, du, -dv, dv};
    const double qk[4] = {*u0, U - *u0, *v0, V - *v0};
    for (int k = 0; k < 4; k++) {
        if (pk[k] == 0.0) {
            if (qk[k] < 0.0) return 0;
            continue;
        }
        double t = qk[k] / pk[k];
        if (pk[k] < 0.0) {
            if (t > t1) return 0;
            if (t > t0) t0 = t;
        } else {
            if (t < t0) return 0;
            if (t < t1) t1 = t;
        }
    }
    double a = *u0, b = *v0;
    *u0 = a + t0 * du;
    *v0 = b + t0 * dv;
    *u1 = a + t1 * du;
    *v1 = b + t1 * dv;
    return 1;
}

static int cell_index(double u, int n) {
    int i = (int)floor(u);
    return i < 0 ? 0 : (i >= n ? n - 1 : i);
}

/* One beam's walk through the grid (Amanatides-Woo): the cell k = i * ny + j it is in, the
 * steps left, and the parametric distances to the next cell boundary along each axis. */
typedef struct {
    long k, sk_i;
    int i, j, ie, je, si, sj, steps, mark_last;
    double tmu, tmv, tdu, tdv;
} walk;

static void walk_init(walk *w, int nx, int ny, double u0, double v0, double u1, double v1,
                      int skip_last) {
    int i = cell_index(u0, nx), j = cell_index(v0, ny);
    w->ie = cell_index(u1, nx);
    w->je = cell_index(v1, ny);
    double du = u1 - u0, dv = v1 - v0;
    w->si = w->ie > i ? 1 : (w->ie < i ? -1 : 0);
    w->sj = w->je > j ? 1 : (w->je < j ? -1 : 0);
    w->tdu = w->si ? fabs(1.0 / du) : INFINITY;
    w->tdv = w->sj ? fabs(1.0 / dv) : INFINITY;
    w->tmu = w->si > 0 ? (i + 1 - u0) * w->tdu : (w->si < 0 ? (u0 - i) * w->tdu : INFINITY);
    w->tmv = w->sj > 0 ? (j + 1 - v0) * w->tdv : (w->sj < 0 ? (v0 - j) * w->tdv : INFINITY);
    w->steps = abs(w->ie - i) + abs(w->je - j);
    w->sk_i = (long)w->si * ny; /* cell index steps */
    w->k = (long)i * ny + j;
    w->i = i;
    w->j = j;
    w->mark_last = !skip_last;
}

/* Mark the current cell free and move to the next one.  Forcing the axis once the other has
 * arrived keeps rounding from overshooting.  Written as selects, not branches: along a
 * diagonal beam the choice alternates unpredictably. */
static inline void walk_step(ctx *c, walk *w) {
    mark_free(c, (size_t)w->k);
    const int take_i = (w->j == w->je) | ((w->i != w->ie) & (w->tmu < w->tmv));
    w->i += take_i ? w->si : 0;
    w->j += take_i ? 0 : w->sj;
    w->k += take_i ? w->sk_i : w->sj;
    w->tmu += take_i ? w->tdu : 0.0;
    w->tmv += take_i ? 0.0 : w->tdv;
}

static void walk_finish(ctx *c, walk *w) {
    for (; w->steps > 0; w->steps--) walk_step(c, w);
    if (w->mark_last) mark_free(c, (size_t)w->k);
}

/* LANES walks in lockstep while all have steps left, then each to its end.  A cell changes
 * at most once per scan whichever beam reaches it first, so the order of the free marks
 * changes nothing; walking several beams at once lets their latency-bound steps overlap. */
#define LANES 4
static void walk_lanes(ctx *c, walk *w, int nw) {
    if (nw == LANES) {
        int n = w[0].steps;
        for (int l = 1; l < LANES; l++)
            if (w[l].steps < n) n = w[l].steps;
        for (int s = 0; s < n; s++)
            for (int l = 0; l < LANES; l++) walk_step(c, &w[l]);
        for (int l = 0; l < LANES; l++) w[l].steps -= n;
    }
    for (int l = 0; l < nw; l++) walk_finish(c, &w[l]);
}

/* The beam of reading k in grid units; returns 0 to skip it, sets *hit for a return. */
static int beam(const adp_map_params *p, const adp_scan *s, int k, double *u0, double *v0,
                double *u1, double *v1, int *hit) {
    double r = s->ranges[k];
    if (isnan(r) || r < s->range_min) return 0;
    *hit = r < s->range_max && r <= p->max_range; /* inf compares >= range_max */
    if (!*hit) r = s->range_max < p->max_range ? s->range_max : p->max_range;
    double a = s->yaw + s->angle_min + k * s->angle_inc;
    *u0 = (s->x - p->x0) / p->res;
    *v0 = (s->y - p->y0) / p->res;
    *u1 = (s->x + r * cos(a) - p->x0) / p->res;
    *v1 = (s->y + r * sin(a) - p->y0) / p->res;
    /* absurd poses or ranges can overflow to inf; such a beam is skipped, never cast to int */
    return isfinite(*u0) && isfinite(*v0) && isfinite(*u1) && isfinite(*v1);
}

long adp_map_update(const adp_map_params *p, float *logodds, int32_t *stamp, int32_t scan_id,
                    const adp_scan *scan) {
    ctx c = {p, logodds, stamp, 2 * scan_id, 2 * scan_id + 1, 0};
    const double U = p->nx, V = p->ny;
    /* Every beam's end points, computed once for both passes (a beam costs a cos and a sin);
     * kind: 0 skipped, 1 no return, 2 hit. */
    double *ends = malloc(((size_t)scan->n + 1) * 4 * sizeof *ends);
    signed char *kind = malloc((size_t)scan->n + 1);
    if (ends == NULL || kind == NULL) {
        free(ends);
        free(kind);
        return -1;
    }
    for (int k = 0; k < scan->n; k++) {
        double *e = ends + 4 * k;
        int hit;
        kind[k] = beam(p, scan, k, e, e + 1, e + 2, e + 3, &hit) ? (signed char)(1 + hit) : 0;
    }
    /* Hits first, so that no beam of this scan clears a cell another beam saw occupied. */
    for (int k = 0; k < scan->n; k++) {
        const double u1 = ends[4 * k + 2], v1 = ends[4 * k + 3];
        if (kind[k] == 2 && u1 >= 0.0 && u1 < U && v1 >= 0.0 && v1 < V)
            mark_occ(&c, cell_index(u1, p->nx), cell_index(v1, p->ny));
    }
    walk w[LANES];
    int nw = 0;
    for (int k = 0; k < scan->n; k++) {
        if (kind[k] == 0) continue;
        double u0 = ends[4 * k], v0 = ends[4 * k + 1], u1 = ends[4 * k + 2], v1 = ends[4 * k + 3];
        int inside = u1 >= 0.0 && u1 < U && v1 >= 0.0 && v1 < V;
        if (!clip(&u0, &v0, &u1, &v1, U, V)) continue; /* an inside end stays put */
        walk_init(&w[nw++], p->nx, p->ny, u0, v0, u1, v1, kind[k] == 2 && inside);
        if (nw == LANES) {
            walk_lanes(&c, w, nw);
            nw = 0;
        }
    }
    walk_lanes(&c, w, nw);
    free(ends);
    free(kind);
    return c.updated;
}
