/* Scan grid: endpoint buckets + distance field, and the footprint check (see scangrid.h).
 *
 * Error bound used by the check (g->err): the field holds centre-to-centre distances, a query
 * point is at most r/sqrt(2) from its cell centre and an endpoint at most r/sqrt(2) from its
 * own, so the true distance d from a query point to the nearest endpoint satisfies
 * |d - D| <= r*sqrt(2).  A box is free if D - err > its half-diagonal, collides if
 * D + err < its smaller half side; otherwise the endpoints of the cells around it are tested
 * exactly against the whole box: in one pass over the cells of its bounding box when it spans
 * a few cells (unless the two discs that cover its halves are clear: then it is free), else
 * after splitting it into sub-boxes decided the same way. */
#include "scangrid.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Sub-boxes with a half-diagonal of at most this many cells are decided by testing the
 * endpoints of the cells around them, larger ones are split.  Measured on MPPI 550 x 20 in
 * cluttered scenes with the Jackal's box on a 5 cm grid (half-diagonal 6.7 cells): splitting
 * down to 2 cells 487 us per plan, to 4 cells 439 us, no split (8) 417 us, and 367 us with
 * the single pass over the box's axis-aligned bounding box instead of its circumscribed
 * square (adp_grid_box_collides_slow). */
#define ADP_LEAF_CELLS 8.0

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
    g->work = malloc((size_t)(5 * n + 2) * sizeof *g->work); /* dt1d's 3n+1, two rows */
    g->iwork = malloc((size_t)(n + 1) * sizeof *g->iwork);
    g->cols = malloc((size_t)n * sizeof *g->cols);
    g->inv2 = malloc((size_t)(n + 1) * sizeof *g->inv2);
    g->span = malloc((size_t)3 * n * sizeof *g->span);
    if (!g->dist || !g->cell_start || !g->work || !g->iwork || !g->cols || !g->inv2 || !g->span) {
        adp_grid_free(g);
        return adp_fail(err, "out of memory for a %d x %d grid", n, n);
    }
    g->inv2[0] = 0.0;
    for (int k = 1; k <= n; k++) g->inv2[k] = 1.0 / (2.0 * k);
    for (size_t i = 0; i < nn; i++) g->dist[i] = ADP_FAR;
    memset(g->cell_start, 0, (nn + 1) * sizeof *g->cell_start);
    g->win_lo = 0;
    g->win_hi = n - 1;
    return 0;
}

void adp_grid_free(adp_grid *g) {
    free(g->dist);
    free(g->cell_start);
    free(g->pts);
    free(g->pt_cell);
    free(g->work);
    free(g->iwork);
    free(g->cols);
    free(g->occ);
    free(g->trig);
    free(g->inv2);
    free(g->span);
    memset(g, 0, sizeof *g);
}

/* Felzenszwalb-Huttenlocher 1-D squared distance transform of one row over its nc >= 1
 * parabolas: out[q] = min_t (q - cols[t])^2 + f[t], where cols[0] < cols[1] < ... are the
 * columns that hold an endpoint and f[t] the squared column distance at column cols[t] (the
 * other columns carry f = BIG^2, which no finite parabola ever loses to, so leaving them
 * out changes no value).  Only columns q0..q1 of out are written: sqrt(out) * res.  work
 * needs 3n+1 doubles, v nc ints, inv2 holds 1/(2k).  The parabola intersections are only
 * compared with each other and with the integer q, and at an exact tie both parabolas give
 * the same value, so multiplying by the reciprocal instead of dividing leaves the
 * (integer-valued) result exact. */
static void dt1d(const double *f, int n, const int *cols, int nc, double *work, int *v,
                 const double *inv2, double res, int q0, int q1, double *out) {
    double *z = work, *d = work + n + 1, *g = work + 2 * n + 1;
    /* g[t] = f[t] + p^2, the parabola offsets (exact: integers below 2^53) */
    for (int t = 0; t < nc; t++) g[t] = f[t] + (double)cols[t] * cols[t];
    int k = 0;
    v[0] = 0;
    z[0] = -INFINITY;
    z[1] = INFINITY;
    for (int t = 1; t < nc; t++) {
        const int q = cols[t];
        const double fq = g[t];
        int u = v[k];
        double s = (fq - g[u]) * inv2[q - cols[u]];
        while (s <= z[k]) {
            k--;
            u = v[k];
            s = (fq - g[u]) * inv2[q - cols[u]];
        }
        k++;
        v[k] = t;
        z[k] = s;
        z[k + 1] = INFINITY;
    }
    /* q takes the first parabola k with q <= z[k+1]: parabola k covers the integers up to
     * floor(z[k+1]) not covered before, a branch-free run per parabola; only q0..q1 are
     * written (parabolas ending before q0 cover nothing there) */
    int qa = q0;
    for (int j = 0; j <= k && qa <= q1; j++) {
        const double zb = z[j + 1];
        int qb = zb >= (double)(n - 1) ? n - 1 : (zb < 0.0 ? -1 : (int)zb);
        if (qb > q1) qb = q1;
        const int p = cols[v[j]];
        const double fp = f[v[j]];
        for (int q = qa; q <= qb; q++) {
            const double dq = (double)(q - p);
            d[q] = dq * dq + fp;
        }
        if (qb + 1 > qa) qa = qb + 1;
    }
    for (int q = q0; q <= q1; q++) out[q] = sqrt(d[q]) * res;
}

/* The cells a query point within `reach` metres of the base in x and in y can fall in:
 * indices lo..hi along both axes, a cell of margin on either side against rounding; all of
 * them for a reach that is not below the grid's half-extent (and for NaN). */
static void reach_span(const adp_grid *g, double reach, int *lo, int *hi) {
    *lo = 0;
    *hi = g->n - 1;
    if (!(reach < 0.5 * g->n * g->set.resolution)) return;
    const double r = reach > 0.0 ? reach : 0.0;
    const int a = (int)floor((-r - g->origin) * g->inv_res) - 1;
    const int b = (int)floor((r - g->origin) * g->inv_res) + 1;
    if (a > 0) *lo = a;
    if (b < g->n - 1) *hi = b;
}

/* Exact squared Euclidean distance transform in cell units of the occupied cells
 * (g->occ[0..nocc), ascending), square-rooted and scaled, into the window of rows and columns
 * lo..hi of g->dist: first the distance to the nearest occupied cell of the same column, by
 * two sweeps over the window's rows started from the nearest occupied rows above and below
 * the window, then the 1-D parabola transform along every window row over the parabolas of
 * all columns.  Only the columns that hold an endpoint (g->cols, ncols of them) have finite
 * column distances and only they are parabolas, so the sweeps run over them alone, kept
 * compact at the start of each window row of g->dist until the row is finished.  The
 * window's values are those of the whole transform (every step works on exact integers, and
 * dt1d's output range does not change which parabola covers a cell); the other cells of the
 * window's rows hold scratch (the compact column distances among them), rows outside it are
 * left as they were.  "No obstacle in the column" must stay finite for the parabola
 * intersections: BIG exceeds any true value. */
static void field(adp_grid *g, int lo, int hi) {
    const int n = g->n;
    const size_t nn = (size_t)n * n;
    double *D = g->dist;
    g->win_lo = lo;
    g->win_hi = hi;
    if (g->npts == 0) {
        for (size_t c = 0; c < nn; c++) D[c] = ADP_FAR;
        g->win_lo = 0;
        g->win_hi = n - 1;
        return;
    }
    const int *occ = g->occ, nocc = g->nocc, *cols = g->cols, nc = g->ncols;
    const double BIG = 2.0 * n + 2.0;
    /* per parabola column: its index among them, the last occupied row above the window and
     * the first below it (-1: none) */
    int *above = g->span, *below = g->span + n, *pos = g->span + 2 * n;
    for (int t = 0; t < nc; t++) {
        pos[cols[t]] = t;
        above[t] = below[t] = -1;
    }
    for (int t = 0; t < nocc; t++) {
        const int iy = occ[t] / n, c = pos[occ[t] % n];
        if (iy < lo) above[c] = iy;
        else if (iy > hi && below[c] < 0) below[c] = iy;
    }
    /* downward sweep: min(above + 1, BIG), then 0 at the row's occupied cells */
    int t = 0;
    while (t < nocc && occ[t] < lo * n) t++;
    for (int iy = lo; iy <= hi; iy++) {
        double *row = D + (size_t)iy * n;
        if (iy == lo) {
            for (int c = 0; c < nc; c++) {
                const double up = above[c] >= 0 ? (double)(lo - above[c]) : BIG;
                row[c] = up < BIG ? up : BIG;
            }
        } else {
            const double *up_row = row - n;
            for (int c = 0; c < nc; c++) {
                double up = up_row[c] + 1.0;
                row[c] = up < BIG ? up : BIG;
            }
        }
        const int end = (iy + 1) * n;
        for (; t < nocc && occ[t] < end; t++) row[pos[occ[t] - iy * n]] = 0.0;
    }
    /* Upward sweep, from the window's last row to its first, each row then finished while it
     * is in cache: squared, transformed along the row, square-rooted and scaled.  `prev`
     * keeps row iy + 1 as the sweep left it (cell units, not squared); below the window it
     * is the distance to the first occupied row below. */
    double *prev = g->work + 3 * n + 2, *sq = g->work + 4 * n + 2;
    for (int c = 0; c < nc; c++) prev[c] = below[c] >= 0 ? (double)(below[c] - hi - 1) : BIG;
    const double res = g->set.resolution;
    for (int iy = hi; iy >= lo; iy--) {
        double *row = D + (size_t)iy * n;
        if (iy < n - 1) {
            for (int c = 0; c < nc; c++) {
                double dn = prev[c] + 1.0, r = row[c];
                row[c] = dn < r ? dn : r;
            }
        }
        memcpy(prev, row, (size_t)nc * sizeof *prev);
        for (int c = 0; c < nc; c++) sq[c] = row[c] * row[c];
        dt1d(sq, n, cols, nc, g->work, g->iwork, g->inv2, res, lo, hi, row);
    }
}

/* reach_span into *lo, *hi, and whether the built window already holds it. */
static int span_covered(const adp_grid *g, double reach, int *lo, int *hi) {
    reach_span(g, reach, lo, hi);
    return g->win_lo <= *lo && *hi <= g->win_hi;
}

int adp_grid_covers(const adp_grid *g, double reach) {
    int lo, hi;
    return span_covered(g, reach, &lo, &hi);
}

int adp_grid_cover(adp_grid *g, double reach) {
    int lo, hi;
    if (span_covered(g, reach, &lo, &hi)) return 0;
    const long t0 = adp_now_ns();
    field(g, lo < g->win_lo ? lo : g->win_lo, hi > g->win_hi ? hi : g->win_hi);
    g->build_ns += adp_now_ns() - t0;
    return 1;
}

int adp_grid_build(adp_grid *g, const double *ranges, int n_ranges, double angle_min,
                   double angle_increment, double range_min, double range_max, double reach,
                   adp_err *err) {
    long t0 = adp_now_ns();
    if (n_ranges > g->max_pts) {
        double *p = realloc(g->pts, (size_t)4 * n_ranges * sizeof *p);
        int *pc = realloc(g->pt_cell, (size_t)n_ranges * sizeof *pc);
        if (p != NULL) g->pts = p;
        if (pc != NULL) g->pt_cell = pc;
        int *oc = realloc(g->occ, (size_t)3 * n_ranges * sizeof *oc); /* + 2 sort orders */
        if (oc != NULL) g->occ = oc;
        double *tr = realloc(g->trig, (size_t)2 * n_ranges * sizeof *tr);
        if (tr != NULL) g->trig = tr;
        g->trig_n = 0; /* the table no longer matches */
        if (p == NULL || pc == NULL || oc == NULL || tr == NULL)
            return adp_fail(err, "out of memory for %d scan points", n_ranges);
        g->max_pts = n_ranges;
    }
    const int n = g->n;
    const size_t nn = (size_t)n * n;
    int *cs = g->cell_start;
    double *tmp = g->pts + 2 * (size_t)g->max_pts; /* unsorted endpoints */
    const double sx = g->set.sensor_x, sy = g->set.sensor_y, syaw = g->set.sensor_yaw;
    /* cos and sin of every beam, kept while the beam layout stays the same (it does for
     * every scan of one laser) */
    double *trig = g->trig;
    if (!(g->trig_n == n_ranges && g->trig_amin == angle_min && g->trig_ainc == angle_increment)) {
        for (int i = 0; i < n_ranges; i++) {
            double a = angle_min + i * angle_increment + syaw;
            trig[2 * i] = cos(a);
            trig[2 * i + 1] = sin(a);
        }
        g->trig_n = n_ranges;
        g->trig_amin = angle_min;
        g->trig_ainc = angle_increment;
    }
    int m = 0;
    for (int i = 0; i < n_ranges; i++) {
        double r = ranges[i];
        if (!(r >= range_min && r <= range_max)) continue;
        double px = sx + r * trig[2 * i], py = sy + r * trig[2 * i + 1];
        long c = adp_grid_cell(g, px, py);
        if (c < 0) continue;
        tmp[2 * m] = px;
        tmp[2 * m + 1] = py;
        g->pt_cell[m++] = (int)c;
    }
    g->npts = m;
    /* The endpoints sorted by cell, stably (the scan's order within a cell): an LSD radix
     * sort of their indices, a byte of the cell index per pass, then the CSR offsets filled
     * run by run -- the work grows with the endpoints, not with the n*n cells. */
    int *occ = g->occ, *order = g->occ + g->max_pts, *spare = order + g->max_pts;
    for (int j = 0; j < m; j++) order[j] = j;
    for (unsigned shift = 0; shift < 32 && (nn - 1) >> shift; shift += 8) {
        int count[257] = {0};
        for (int j = 0; j < m; j++) count[((unsigned)g->pt_cell[j] >> shift & 255u) + 1]++;
        for (int b = 0; b < 256; b++) count[b + 1] += count[b];
        for (int j = 0; j < m; j++) {
            const int o = order[j];
            spare[count[(unsigned)g->pt_cell[o] >> shift & 255u]++] = o;
        }
        int *swap = order;
        order = spare;
        spare = swap;
    }
    size_t cnext = 0; /* cs[c] = the first endpoint of a cell >= c */
    for (int k = 0; k < m; k++) {
        const int o = order[k], c = g->pt_cell[o];
        g->pts[2 * k] = tmp[2 * o];
        g->pts[2 * k + 1] = tmp[2 * o + 1];
        occ[k] = c;
        for (; cnext <= (size_t)c; cnext++) cs[cnext] = k;
    }
    for (; cnext <= nn; cnext++) cs[cnext] = m;
    /* the occupied cells, ascending (row by row), and the columns that hold any of them */
    int nocc = 0;
    for (int j = 0; j < m; j++)
        if (nocc == 0 || occ[nocc - 1] != occ[j]) occ[nocc++] = occ[j];
    int *cols = g->cols, ncols = 0;
    for (int ix = 0; ix < n; ix++) cols[ix] = 0;
    for (int j = 0; j < nocc; j++) cols[occ[j] % n] = 1;
    for (int ix = 0; ix < n; ix++)
        if (cols[ix]) cols[ncols++] = ix;
    g->nocc = nocc;
    g->ncols = ncols;
    int lo, hi;
    reach_span(g, reach, &lo, &hi);
    field(g, lo, hi);
    g->built = 1;
    g->build_ns = adp_now_ns() - t0;
    return 0;
}

/* Cell index range [lo, hi] along one axis of the coordinates [a - h, a + h], clipped to the
 * grid (hi < lo when it misses).  Clamping before the conversion keeps huge values defined;
 * for v >= 0 the truncation equals floor. */
static inline void cell_span(const adp_grid *g, double a, double h, int *lo, int *hi) {
    const double v0 = (a - h - g->origin) * g->inv_res, v1 = (a + h - g->origin) * g->inv_res;
    *lo = v0 < 0.0 ? 0 : (v0 >= (double)g->n ? g->n : (int)v0);
    *hi = v1 < 0.0 ? -1 : (v1 >= (double)(g->n - 1) ? g->n - 1 : (int)v1);
}

/* Exact test of the endpoints in the cells within radius h of (qx, qy) against the full box. */
/* Exact test of the endpoints in the cells of the rectangle [qx -+ ex] x [qy -+ ey] (which
 * must contain the part of the box being decided) against the full box. */
static int points_near_in_box(const adp_grid *g, const adp_box *box, double x, double y, double c,
                              double s, double qx, double qy, double ex, double ey) {
    const int n = g->n;
    int ix0, ix1, iy0, iy1;
    cell_span(g, qx, ex, &ix0, &ix1);
    if (ix0 > ix1) return 0;
    cell_span(g, qy, ey, &iy0, &iy1);
    /* the endpoints of cells ix0..ix1 of one row are contiguous in the CSR layout */
    const double *pts = g->pts;
    const double hx = box->hx, hy = box->hy;
    for (int iy = iy0; iy <= iy1; iy++) {
        const int *row = g->cell_start + (long)iy * n;
        const int j1 = row[ix1 + 1];
        for (int j = row[ix0]; j < j1; j++) {
            double dx = pts[2 * j] - x, dy = pts[2 * j + 1] - y;
            double lx = c * dx + s * dy, ly = -s * dx + c * dy;
            if (fabs(lx) <= hx && fabs(ly) <= hy) return 1;
        }
    }
    return 0;
}

/* Sub-box of split level `lev` (centre (qx, qy), half sizes box->ax/ay[lev], same orientation
 * as the full box); d is the distance field at its centre. */
static int subbox_collides(const adp_grid *g, const adp_box *box, double x, double y, double c,
                           double s, double qx, double qy, int lev, double d) {
    const double e = g->err, h = box->ah[lev];
    if (d < ADP_FAR) {
        if (d - e > h) return 0;
        if (d + e < box->amin[lev]) return 1;
    } else if (g->npts == 0) {
        return 0;
    }
    /* small enough: the endpoints of the few cells around it are tested exactly */
    if (h <= ADP_LEAF_CELLS * g->set.resolution || lev + 1 >= ADP_BOX_LEVELS)
        return points_near_in_box(g, box, x, y, c, s, qx, qy, h, h);
    /* split into quadrants; a thin box is split only along its long side (adp_box_make) */
    const int sx = box->sx[lev + 1], sy = box->sy[lev + 1];
    const double ax = box->ax[lev + 1], ay = box->ay[lev + 1];
    for (int i = 0; i < sx; i++) {
        double ox = (sx == 1) ? 0.0 : (i == 0 ? -ax : ax);
        for (int j = 0; j < sy; j++) {
            double oy = (sy == 1) ? 0.0 : (j == 0 ? -ay : ay);
            double px = qx + c * ox - s * oy, py = qy + s * ox + c * oy;
            if (subbox_collides(g, box, x, y, c, s, px, py, lev + 1, adp_grid_dist(g, px, py)))
                return 1;
        }
    }
    return 0;
}

int adp_grid_box_collides_slow(const adp_grid *g, const adp_box *box, double x, double y,
                               double c, double s, double d_centre) {
    if (box->half_diag > ADP_LEAF_CELLS * g->set.resolution)
        return subbox_collides(g, box, x, y, c, s, x, y, 0, d_centre);
    /* A box of a few cells (the Jackal's on a 5 cm grid) is decided in one pass over the
     * endpoints of the cells of its axis-aligned bounding box, after the distance field's
     * quick accept (in adp_grid_box_collides) and quick reject. */
    if (d_centre < ADP_FAR) {
        if (d_centre - g->err > box->half_diag) return 0;
        if (d_centre + g->err < box->amin[0]) return 1;
    } else if (g->npts == 0) {
        return 0;
    }
    /* Quick accept by the two-disc cover (adp_box): no endpoint within cover_r of either
     * half's centre, so none in the box; the same answer as the exact pass, cheaper. */
    {
        const double ux = box->hx >= box->hy ? c : -s, uy = box->hx >= box->hy ? s : c;
        const double ox = box->cover_off * ux, oy = box->cover_off * uy;
        const double d1 = adp_grid_dist(g, x + ox, y + oy);
        if (d1 < ADP_FAR && d1 - g->err > box->cover_r) {
            const double d2 = adp_grid_dist(g, x - ox, y - oy);
            if (d2 < ADP_FAR && d2 - g->err > box->cover_r) return 0;
        }
    }
    const double ac = fabs(c), as = fabs(s);
    return points_near_in_box(g, box, x, y, c, s, x, y, box->hx * ac + box->hy * as,
                              box->hx * as + box->hy * ac);
}
