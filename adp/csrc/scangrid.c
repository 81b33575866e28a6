/* Scan grid: endpoint buckets + distance field, and the footprint check (see scangrid.h).
 *
 * Error bound used by the check (g->err): the field holds centre-to-centre distances, a query
 * point is at most r/sqrt(2) from its cell centre and an endpoint at most r/sqrt(2) from its
 * own, so the true distance d from a query point to the nearest endpoint satisfies
 * |d - D| <= r*sqrt(2).  A sub-box is free if D - err > its half-diagonal, collides if
 * D + err < its smaller half side; otherwise it is split, down to sub-boxes of about two
 * cells, whose nearby endpoints are tested exactly against the whole box. */
#include "scangrid.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

int adp_grid_init(adp_grid *g, const adp_grid_settings *s, adp_err *err) {
    memset(g, 0, sizeof *g);
    if (!(isfinite(s->resolution) && s->resolution >= 0.005 && s->resolution <= 1.0))
        return adp_fail(err, "grid.resolution must be in [0.005, 1] m, got %g", s->resolution);
    if (!(isfinite(s->half_extent) && s->half_extent > 0.0 && s->half_extent <= 50.0))
        return adp_fail(err, "grid.half_extent must be in (0, 50] m, got %g", s->half_extent);
    if (!(isfinite(s->sensor_x) && fabs(s->sensor_x) <= 5.0))
        return adp_fail(err, "grid.sensor_x must be finite and within 5 m, got %g", s->sensor_x);
    if (!(isfinite(s->sensor_y) && fabs(s->sensor_y) <= 5.0))
        return adp_fail(err, "grid.sensor_y must be finite and within 5 m, got %g", s->sensor_y);
    if (!(isfinite(s->sensor_yaw) && fabs(s->sensor_yaw) <= 7.0))
        return adp_fail(err, "grid.sensor_yaw must be finite and within 7 rad, got %g",
                        s->sensor_yaw);
    int n = (int)ceil(2.0 * s->half_extent / s->resolution - 1e-9);
    if (n < 1) n = 1;
    if (n > 4096)
        return adp_fail(err, "grid would have %d cells per side (half_extent %g / resolution %g); at most 4096",
                        n, s->half_extent, s->resolution);
    g->set = *s;
    g->n = n;
    g->origin = -0.5 * n * s->resolution;
    g->inv_res = 1.0 / s->resolution;
    /* a query point is within r/sqrt(2) of its cell centre, an endpoint within r/sqrt(2) of
     * its own; the margin covers rounding */
    g->err = s->resolution * 1.4142135623730951 + 1e-9;
    size_t nn = (size_t)n * n;
    g->dist = malloc(nn * sizeof *g->dist);
    g->cell_start = malloc((nn + 1) * sizeof *g->cell_start);
    g->work = malloc((size_t)(3 * n + 2) * sizeof *g->work);
    g->iwork = malloc((size_t)(n + 1) * sizeof *g->iwork);
    g->inv2 = malloc((size_t)(n + 1) * sizeof *g->inv2);
    if (!g->dist || !g->cell_start || !g->work || !g->iwork || !g->inv2) {
        adp_grid_free(g);
        return adp_fail(err, "out of memory for a %d x %d grid", n, n);
    }
    g->inv2[0] = 0.0;
    for (int k = 1; k <= n; k++) g->inv2[k] = 1.0 / (2.0 * k);
    for (size_t i = 0; i < nn; i++) g->dist[i] = ADP_FAR;
    memset(g->cell_start, 0, (nn + 1) * sizeof *g->cell_start);
    return 0;
}

void adp_grid_free(adp_grid *g) {
    free(g->dist);
    free(g->cell_start);
    free(g->pts);
    free(g->pt_cell);
    free(g->work);
    free(g->iwork);
    free(g->inv2);
    memset(g, 0, sizeof *g);
}

/* Felzenszwalb-Huttenlocher 1-D squared distance transform of one contiguous row f (length
 * n) in place: out[q] = min_p (q - p)^2 + f[p].  work needs 3n+2 doubles, v n+1 ints, inv2
 * holds 1/(2k): the parabola intersections are only compared with each other and with the
 * integer q, and at an exact tie both parabolas give the same value, so multiplying by the
 * reciprocal instead of dividing leaves the (integer-valued) result exact. */
static void dt1d(double *f, int n, double *work, int *v, const double *inv2) {
    double *z = work, *d = work + n + 1;
    int k = 0;
    v[0] = 0;
    z[0] = -INFINITY;
    z[1] = INFINITY;
    for (int q = 1; q < n; q++) {
        const double fq = f[q] + (double)q * q;
        int p = v[k];
        double s = (fq - (f[p] + (double)p * p)) * inv2[q - p];
        while (s <= z[k]) {
            k--;
            p = v[k];
            s = (fq - (f[p] + (double)p * p)) * inv2[q - p];
        }
        k++;
        v[k] = q;
        z[k] = s;
        z[k + 1] = INFINITY;
    }
    k = 0;
    for (int q = 0; q < n; q++) {
        while (z[k + 1] < q) k++;
        const double dq = (double)(q - v[k]);
        d[q] = dq * dq + f[v[k]];
    }
    memcpy(f, d, (size_t)n * sizeof *f);
}

int adp_grid_build(adp_grid *g, const double *ranges, int n_ranges, double angle_min,
                   double angle_increment, double range_min, double range_max, adp_err *err) {
    long t0 = adp_now_ns();
    if (n_ranges > g->max_pts) {
        double *p = realloc(g->pts, (size_t)4 * n_ranges * sizeof *p);
        int *pc = realloc(g->pt_cell, (size_t)n_ranges * sizeof *pc);
        if (p != NULL) g->pts = p;
        if (pc != NULL) g->pt_cell = pc;
        if (p == NULL || pc == NULL) return adp_fail(err, "out of memory for %d scan points", n_ranges);
        g->max_pts = n_ranges;
    }
    const int n = g->n;
    const size_t nn = (size_t)n * n;
    int *cs = g->cell_start;
    double *tmp = g->pts + 2 * (size_t)g->max_pts; /* unsorted endpoints */
    memset(cs, 0, (nn + 1) * sizeof *cs);
    const double sx = g->set.sensor_x, sy = g->set.sensor_y, syaw = g->set.sensor_yaw;
    int m = 0;
    for (int i = 0; i < n_ranges; i++) {
        double r = ranges[i];
        if (!(r >= range_min && r <= range_max)) continue;
        double a = angle_min + i * angle_increment + syaw;
        double px = sx + r * cos(a), py = sy + r * sin(a);
        long c = adp_grid_cell(g, px, py);
        if (c < 0) continue;
        tmp[2 * m] = px;
        tmp[2 * m + 1] = py;
        g->pt_cell[m++] = (int)c;
        cs[c + 1]++;
    }
    for (size_t c = 0; c < nn; c++) cs[c + 1] += cs[c];
    g->npts = m;
    /* counting sort by cell: cs[c] runs up to the start of c+1, then shifts back */
    for (int j = 0; j < m; j++) {
        int k = cs[g->pt_cell[j]]++;
        g->pts[2 * k] = tmp[2 * j];
        g->pts[2 * k + 1] = tmp[2 * j + 1];
    }
    for (size_t c = nn; c > 0; c--) cs[c] = cs[c - 1];
    cs[0] = 0;
    /* Exact squared Euclidean distance transform in cell units: first the distance to the
     * nearest occupied cell of the same column, by two sweeps over the rows (row-major, so
     * they vectorise), then the 1-D parabola transform along every row.  "No obstacle in the
     * column" must stay finite for the parabola intersections: BIG exceeds any true value. */
    const double BIG = 2.0 * n + 2.0;
    double *D = g->dist;
    for (int ix = 0; ix < n; ix++) D[ix] = (cs[ix + 1] > cs[ix]) ? 0.0 : BIG;
    for (int iy = 1; iy < n; iy++) {
        double *row = D + (size_t)iy * n;
        const double *above = row - n;
        const int *c = cs + (size_t)iy * n;
        for (int ix = 0; ix < n; ix++) {
            double up = above[ix] + 1.0;
            row[ix] = (c[ix + 1] > c[ix]) ? 0.0 : (up < BIG ? up : BIG);
        }
    }
    for (int iy = n - 2; iy >= 0; iy--) {
        double *row = D + (size_t)iy * n;
        const double *below = row + n;
        for (int ix = 0; ix < n; ix++) {
            double dn = below[ix] + 1.0;
            if (dn < row[ix]) row[ix] = dn;
        }
    }
    if (g->npts > 0) {
        for (size_t c = 0; c < nn; c++) D[c] = D[c] * D[c];
        for (int iy = 0; iy < n; iy++) dt1d(D + (size_t)iy * n, n, g->work, g->iwork, g->inv2);
        const double res = g->set.resolution;
        for (size_t c = 0; c < nn; c++) D[c] = sqrt(D[c]) * res;
    } else {
        for (size_t c = 0; c < nn; c++) D[c] = ADP_FAR;
    }
    g->built = 1;
    g->build_ns = adp_now_ns() - t0;
    return 0;
}

/* Exact test of the endpoints in the cells within radius h of (qx, qy) against the full box. */
static int points_near_in_box(const adp_grid *g, const adp_box *box, double x, double y, double c,
                              double s, double qx, double qy, double h) {
    const int n = g->n;
    int ix0 = (int)floor((qx - h - g->origin) * g->inv_res);
    int ix1 = (int)floor((qx + h - g->origin) * g->inv_res);
    int iy0 = (int)floor((qy - h - g->origin) * g->inv_res);
    int iy1 = (int)floor((qy + h - g->origin) * g->inv_res);
    if (ix0 < 0) ix0 = 0;
    if (iy0 < 0) iy0 = 0;
    if (ix1 > n - 1) ix1 = n - 1;
    if (iy1 > n - 1) iy1 = n - 1;
    for (int iy = iy0; iy <= iy1; iy++) {
        for (int ix = ix0; ix <= ix1; ix++) {
            long cell = (long)iy * n + ix;
            for (int j = g->cell_start[cell]; j < g->cell_start[cell + 1]; j++) {
                double dx = g->pts[2 * j] - x, dy = g->pts[2 * j + 1] - y;
                double lx = c * dx + s * dy, ly = -s * dx + c * dy;
                if (fabs(lx) <= box->hx && fabs(ly) <= box->hy) return 1;
            }
        }
    }
    return 0;
}

/* Sub-box (centre (qx, qy), half sizes (hx, hy), same orientation as the full box). */
static int subbox_collides(const adp_grid *g, const adp_box *box, double x, double y, double c,
                           double s, double qx, double qy, double hx, double hy, double h,
                           double d) {
    const double e = g->err;
    if (d < ADP_FAR) {
        if (d - e > h) return 0;
        if (d + e < (hx < hy ? hx : hy)) return 1;
    } else if (g->npts == 0) {
        return 0;
    }
    /* small enough: the endpoints of the few cells around it are tested exactly (two cells
     * measured fastest: deeper splitting costs more lookups than it saves point tests) */
    if (h <= 2.0 * g->set.resolution) return points_near_in_box(g, box, x, y, c, s, qx, qy, h);
    /* split into quadrants; a thin box is split only along its long side */
    double ax = hx, ay = hy;
    int sx = 2, sy = 2;
    if (hx > 2.0 * hy) sy = 1;
    else if (hy > 2.0 * hx) sx = 1;
    ax = hx / sx;
    ay = hy / sy;
    const double ah = sqrt(ax * ax + ay * ay);
    for (int i = 0; i < sx; i++) {
        double ox = (sx == 1) ? 0.0 : (i == 0 ? -ax : ax);
        for (int j = 0; j < sy; j++) {
            double oy = (sy == 1) ? 0.0 : (j == 0 ? -ay : ay);
            double px = qx + c * ox - s * oy, py = qy + s * ox + c * oy;
            if (subbox_collides(g, box, x, y, c, s, px, py, ax, ay, ah, adp_grid_dist(g, px, py)))
                return 1;
        }
    }
    return 0;
}

int adp_grid_box_collides_slow(const adp_grid *g, const adp_box *box, double x, double y,
                               double c, double s, double d_centre) {
    return subbox_collides(g, box, x, y, c, s, x, y, box->hx, box->hy, box->half_diag, d_centre);
}
