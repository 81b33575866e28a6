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

/* Mark free every cell the segment crosses, the last one too unless skip_last. */
static void traverse(ctx *c, double u0, double v0, double u1, double v1, int skip_last) {
    const int nx = c->p->nx, ny = c->p->ny;
    int i = cell_index(u0, nx), j = cell_index(v0, ny);
    int ie = cell_index(u1, nx), je = cell_index(v1, ny);
    double du = u1 - u0, dv = v1 - v0;
    int si = ie > i ? 1 : (ie < i ? -1 : 0), sj = je > j ? 1 : (je < j ? -1 : 0);
    double tdu = si ? fabs(1.0 / du) : INFINITY, tdv = sj ? fabs(1.0 / dv) : INFINITY;
    double tmu = si > 0 ? (i + 1 - u0) * tdu : (si < 0 ? (u0 - i) * tdu : INFINITY);
    double tmv = sj > 0 ? (j + 1 - v0) * tdv : (sj < 0 ? (v0 - j) * tdv : INFINITY);
    const int steps = abs(ie - i) + abs(je - j);
    const long sk_i = (long)si * ny; /* cell index steps */
    long k = (long)i * ny + j;
    for (int s = 0; s < steps; s++) {
        mark_free(c, (size_t)k);
        /* Forcing the axis once the other has arrived keeps rounding from overshooting.
         * Written as selects, not branches: along a diagonal beam the choice alternates
         * unpredictably. */
        const int take_i = (j == je) | ((i != ie) & (tmu < tmv));
        i += take_i ? si : 0;
        j += take_i ? 0 : sj;
        k += take_i ? sk_i : sj;
        tmu += take_i ? tdu : 0.0;
        tmv += take_i ? 0.0 : tdv;
    }
    if (!skip_last) mark_free(c, (size_t)k);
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
     * kind: 0 skipped, 1 no return, 2 hit.  Without memory for them, each pass recomputes. */
    double *ends = malloc((size_t)scan->n * 4 * sizeof *ends);
    signed char *kind = malloc((size_t)scan->n);
    if (ends == NULL || kind == NULL) {
        free(ends);
        free(kind);
        ends = NULL;
        kind = NULL;
    }
    double u0, v0, u1, v1;
    int hit;
    if (ends != NULL) {
        for (int k = 0; k < scan->n; k++) {
            double *e = ends + 4 * k;
            kind[k] = beam(p, scan, k, e, e + 1, e + 2, e + 3, &hit) ? (signed char)(1 + hit) : 0;
        }
    }
    /* Hits first, so that no beam of this scan clears a cell another beam saw occupied. */
    for (int k = 0; k < scan->n; k++) {
        if (ends != NULL) {
            if (kind[k] != 2) continue;
            u1 = ends[4 * k + 2];
            v1 = ends[4 * k + 3];
        } else if (!beam(p, scan, k, &u0, &v0, &u1, &v1, &hit) || !hit) {
            continue;
        }
        if (u1 >= 0.0 && u1 < U && v1 >= 0.0 && v1 < V)
            mark_occ(&c, cell_index(u1, p->nx), cell_index(v1, p->ny));
    }
    for (int k = 0; k < scan->n; k++) {
        if (ends != NULL) {
            if (kind[k] == 0) continue;
            u0 = ends[4 * k];
            v0 = ends[4 * k + 1];
            u1 = ends[4 * k + 2];
            v1 = ends[4 * k + 3];
            hit = kind[k] == 2;
        } else if (!beam(p, scan, k, &u0, &v0, &u1, &v1, &hit)) {
            continue;
        }
        int inside = u1 >= 0.0 && u1 < U && v1 >= 0.0 && v1 < V;
        if (!clip(&u0, &v0, &u1, &v1, U, V)) continue; /* an inside end stays put */
        traverse(&c, u0, v0, u1, v1, hit && inside);
    }
    free(ends);
    free(kind);
    return c.updated;
}
