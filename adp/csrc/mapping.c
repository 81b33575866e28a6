/* Occupancy mapping core (see mapping.h): log-odds updates along laser beams by exact grid
 * traversal (Amanatides-Woo), beams clipped to the map with Liang-Barsky. */
#include "mapping.h"

#include <math.h>
#include <stdlib.h>

/* The cell updates of one scan, with everything they need in one place. */
typedef struct {
    float *l;
    int32_t *stamp;
    int32_t tag_free, tag_occ; /* 2 scan_id and 2 scan_id + 1 */
    float l_free, l_occ, l_min, l_max;
    long ny;
} marker;

static inline float clamp_l(const marker *m, float v) {
    return v < m->l_min ? m->l_min : (v > m->l_max ? m->l_max : v);
}

/* 1 if cell k was not yet touched by this scan and is now marked free, else 0. */
static inline long mark_free(const marker *m, long k) {
    /* tag_free = 2 id and tag_occ = 2 id + 1: one comparison tells "touched by this scan" */
    if ((m->stamp[k] | 1) == m->tag_occ) return 0;
    m->stamp[k] = m->tag_free;
    m->l[k] = clamp_l(m, m->l[k] + m->l_free);
    return 1;
}

static long mark_occ(const marker *m, int i, int j) {
    const long k = (long)i * m->ny + j;
    if (m->stamp[k] == m->tag_occ) return 0;
    m->stamp[k] = m->tag_occ;
    m->l[k] = clamp_l(m, m->l[k] + m->l_occ);
    return 1;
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
 * steps left along each axis, the cell index steps, and the parametric distances to the
 * next cell boundary along each axis. */
typedef struct {
    long k, dk_i, dk_j;
    int ni, nj, mark_last;
    double tmu, tmv, tdu, tdv;
} walk;

static void walk_init(walk *w, int nx, int ny, double u0, double v0, double u1, double v1,
                      int skip_last) {
    int i = cell_index(u0, nx), j = cell_index(v0, ny);
    const int ie = cell_index(u1, nx), je = cell_index(v1, ny);
    double du = u1 - u0, dv = v1 - v0;
    const int si = ie > i ? 1 : (ie < i ? -1 : 0);
    const int sj = je > j ? 1 : (je < j ? -1 : 0);
    w->tdu = si ? fabs(1.0 / du) : INFINITY;
    w->tdv = sj ? fabs(1.0 / dv) : INFINITY;
    w->tmu = si > 0 ? (i + 1 - u0) * w->tdu : (si < 0 ? (u0 - i) * w->tdu : INFINITY);
    w->tmv = sj > 0 ? (j + 1 - v0) * w->tdv : (sj < 0 ? (v0 - j) * w->tdv : INFINITY);
    w->ni = abs(ie - i);
    w->nj = abs(je - j);
    w->dk_i = (long)si * ny;
    w->dk_j = sj;
    w->k = (long)i * ny + j;
    w->mark_last = !skip_last;
}

/* Mark the current cell free and move to the next one: along u while the parametric
 * distance to its next boundary is the smaller, along the other axis once one has arrived
 * (forcing it keeps rounding from overshooting).  A macro over plain locals, so that several
 * walks in lockstep keep their state in registers.  (The compiler turns the selects into a
 * branch; a version with masks instead, and one on AVX2 vectors, measured no faster.) */
#define WALK_STEP(m, upd, k, ni, nj, tmu, tmv, dk_i, dk_j, tdu, tdv)                       \
    do {                                                                                   \
        (upd) += mark_free((m), (k));                                                      \
        const int take_i_ = ((nj) == 0) | (((ni) != 0) & ((tmu) < (tmv)));                 \
        (k) += take_i_ ? (dk_i) : (dk_j);                                                  \
        (ni) -= take_i_;                                                                   \
        (nj) -= 1 - take_i_;                                                               \
        (tmu) += take_i_ ? (tdu) : 0.0;                                                    \
        (tmv) += take_i_ ? 0.0 : (tdv);                                                    \
    } while (0)

static long walk_finish(const marker *m, walk *w) {
    long upd = 0, k = w->k;
    int ni = w->ni, nj = w->nj;
    double tmu = w->tmu, tmv = w->tmv;
    const long dk_i = w->dk_i, dk_j = w->dk_j;
    const double tdu = w->tdu, tdv = w->tdv;
    while (ni + nj > 0) WALK_STEP(m, upd, k, ni, nj, tmu, tmv, dk_i, dk_j, tdu, tdv);
    if (w->mark_last) upd += mark_free(m, k);
    return upd;
}

/* Four walks in lockstep while all have steps left, then each to its end.  A cell changes
 * at most once per scan whichever beam reaches it first, so the order of the free marks
 * changes nothing; walking several beams at once lets their latency-bound steps overlap. */
#define LANES 4
static long walk_lanes(const marker *m, walk *w, int nw) {
    long upd = 0;
    if (nw == LANES) {
        int n = w[0].ni + w[0].nj;
        for (int l = 1; l < LANES; l++)
            if (w[l].ni + w[l].nj < n) n = w[l].ni + w[l].nj;
        long k0 = w[0].k, k1 = w[1].k, k2 = w[2].k, k3 = w[3].k;
        int a0 = w[0].ni, a1 = w[1].ni, a2 = w[2].ni, a3 = w[3].ni;
        int b0 = w[0].nj, b1 = w[1].nj, b2 = w[2].nj, b3 = w[3].nj;
        double u0 = w[0].tmu, u1 = w[1].tmu, u2 = w[2].tmu, u3 = w[3].tmu;
        double v0 = w[0].tmv, v1 = w[1].tmv, v2 = w[2].tmv, v3 = w[3].tmv;
        for (int s = 0; s < n; s++) {
            WALK_STEP(m, upd, k0, a0, b0, u0, v0, w[0].dk_i, w[0].dk_j, w[0].tdu, w[0].tdv);
            WALK_STEP(m, upd, k1, a1, b1, u1, v1, w[1].dk_i, w[1].dk_j, w[1].tdu, w[1].tdv);
            WALK_STEP(m, upd, k2, a2, b2, u2, v2, w[2].dk_i, w[2].dk_j, w[2].tdu, w[2].tdv);
            WALK_STEP(m, upd, k3, a3, b3, u3, v3, w[3].dk_i, w[3].dk_j, w[3].tdu, w[3].tdv);
        }
        w[0].k = k0, w[1].k = k1, w[2].k = k2, w[3].k = k3;
        w[0].ni = a0, w[1].ni = a1, w[2].ni = a2, w[3].ni = a3;
        w[0].nj = b0, w[1].nj = b1, w[2].nj = b2, w[3].nj = b3;
        w[0].tmu = u0, w[1].tmu = u1, w[2].tmu = u2, w[3].tmu = u3;
        w[0].tmv = v0, w[1].tmv = v1, w[2].tmv = v2, w[3].tmv = v3;
    }
    for (int l = 0; l < nw; l++) upd += walk_finish(m, &w[l]);
    return upd;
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
    const marker mk = {logodds,     stamp,    2 * scan_id, 2 * scan_id + 1, p->l_free,
                       p->l_occ,    p->l_min, p->l_max,    (long)p->ny};
    long updated = 0;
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
            updated += mark_occ(&mk, cell_index(u1, p->nx), cell_index(v1, p->ny));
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
            updated += walk_lanes(&mk, w, nw);
            nw = 0;
        }
    }
    updated += walk_lanes(&mk, w, nw);
    free(ends);
    free(kind);
    return updated;
}
