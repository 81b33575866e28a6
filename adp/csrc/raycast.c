/* Exact 2-D ray casting through a uniform grid index (see raycast.h).
 *
 * Each cell lists every shape that touches it (a small tolerance makes tangent contacts count),
 * so when the nearest hit found so far lies no further than where the ray leaves the current
 * cell, no shape in a later cell can be nearer: every point of the ray before that distance lies
 * in a cell already visited, and a shape met there is listed in that cell.
 *
 * Through empty space the ray leaps instead of stepping: from a point in a cell whose nearest
 * non-empty cell is d cells away (Chebyshev), every point closer than (d - 1) * cell lies in a
 * cell less than d away, hence in an empty one, so the ray skips that far and resumes. */
#include "raycast.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Shapes touching a cell boundary within this distance (m) are listed in the cell. */
#define RC_TOUCH_EPS 1e-9
/* Guard on the grid size: a cell edge far smaller than the world is a caller error. */
#define RC_MAX_CELLS (1L << 24)
/* Cap of the ring distance, and the least ring distance worth a leap (a leap re-derives the
 * cell indices, which costs about as much as two plain steps). */
#define RC_RING_CAP 60000
#define RC_LEAP_MIN 3

static int finite_all(const double *x, size_t n) {
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i])) return 0;
    return 1;
}

/* Liang-Barsky: does segment a->b meet the rectangle [x0,x1] x [y0,y1]? */
static int segment_meets_rect(double ax, double ay, double bx, double by, double x0, double y0,
                              double x1, double y1) {
    double t0 = 0.0, t1 = 1.0;
    const double dx = bx - ax, dy = by - ay;
    const double p[4] = {-dx, dx, -dy, dy};
    const double q[4] = {ax - x0, x1 - ax, ay - y0, y1 - ay};
    for (int k = 0; k < 4; k++) {
        if (p[k] == 0.0) {
            if (q[k] < 0.0) return 0;
        } else {
            const double r = q[k] / p[k];
            if (p[k] < 0.0) {
                if (r > t1) return 0;
                if (r > t0) t0 = r;
            } else {
                if (r < t0) return 0;
                if (r < t1) t1 = r;
            }
        }
    }
    return 1;
}

static int32_t clampi(double v, int32_t hi) {
    if (!(v >= 0.0)) return 0;
    if (v >= (double)hi) return hi - 1;
    return (int32_t)v;
}

/* Visit every cell shape `id` touches; count (fill == 0) or append (fill == 1). */
static void place_shape(adp_rc_index *ix, size_t id, int32_t *cursor, int fill) {
    const double c = ix->cell, e = RC_TOUCH_EPS;
    double lx, ly, hx, hy;
    const double *s = NULL;
    double cx = 0.0, cy = 0.0;
    const double r = ix->radius;
    if (id < ix->n_circles) {
        cx = ix->circles[2 * id];
        cy = ix->circles[2 * id + 1];
        lx = cx - r; hx = cx + r; ly = cy - r; hy = cy + r;
    } else {
        s = ix->segments + 4 * (id - ix->n_circles);
        lx = fmin(s[0], s[2]); hx = fmax(s[0], s[2]);
        ly = fmin(s[1], s[3]); hy = fmax(s[1], s[3]);
    }
    const int32_t i0 = clampi(floor((lx - e - ix->x0) / c), ix->nx);
    const int32_t i1 = clampi(floor((hx + e - ix->x0) / c), ix->nx);
    const int32_t j0 = clampi(floor((ly - e - ix->y0) / c), ix->ny);
    const int32_t j1 = clampi(floor((hy + e - ix->y0) / c), ix->ny);
    for (int32_t j = j0; j <= j1; j++) {
        for (int32_t i = i0; i <= i1; i++) {
            const double rx0 = ix->x0 + c * i - e, rx1 = ix->x0 + c * (i + 1) + e;
            const double ry0 = ix->y0 + c * j - e, ry1 = ix->y0 + c * (j + 1) + e;
            int touches;
            if (s == NULL) {
                const double qx = fmin(fmax(cx, rx0), rx1) - cx;
                const double qy = fmin(fmax(cy, ry0), ry1) - cy;
                touches = qx * qx + qy * qy <= r * r;
            } else {
                touches = segment_meets_rect(s[0], s[1], s[2], s[3], rx0, ry0, rx1, ry1);
            }
            if (!touches) continue;
            const size_t k = (size_t)j * (size_t)ix->nx + (size_t)i;
            if (fill) ix->items[cursor[k]++] = (int32_t)id;
            else ix->cell_start[k + 1]++;
        }
    }
}

/* Chebyshev distance transform of the non-empty cells: two raster passes over 8 neighbours
 * are exact for this metric.  Cells outside the grid count as empty (the ray stops there). */
static void ring_distances(adp_rc_index *ix) {
    const int32_t nx = ix->nx, ny = ix->ny;
    uint16_t *r = ix->ring;
    for (int32_t j = 0; j < ny; j++)
        for (int32_t i = 0; i < nx; i++) {
            const size_t k = (size_t)j * (size_t)nx + (size_t)i;
            r[k] = ix->cell_start[k + 1] > ix->cell_start[k] ? 0 : RC_RING_CAP;
        }
    for (int pass = 0; pass < 2; pass++) {
        const int32_t step = pass == 0 ? 1 : -1;
        const int32_t j0 = pass == 0 ? 0 : ny - 1, i0 = pass == 0 ? 0 : nx - 1;
        for (int32_t j = j0; j >= 0 && j < ny; j += step) {
            for (int32_t i = i0; i >= 0 && i < nx; i += step) {
                const size_t k = (size_t)j * (size_t)nx + (size_t)i;
                uint16_t best = r[k];
                /* the four neighbours already visited in this pass's raster order */
                const int32_t ni[4] = {i - step, i - step, i, i + step};
                const int32_t nj[4] = {j, j - step, j - step, j - step};
                for (int q = 0; q < 4; q++) {
                    if (ni[q] < 0 || ni[q] >= nx || nj[q] < 0 || nj[q] >= ny) continue;
                    const uint16_t v = r[(size_t)nj[q] * (size_t)nx + (size_t)ni[q]];
                    if (v < RC_RING_CAP && v + 1 < best) best = (uint16_t)(v + 1);
                }
                r[k] = best;
            }
        }
    }
}

void adp_rc_free(adp_rc_index *ix) {
    free(ix->circles);
    free(ix->segments);
    free(ix->cell_start);
    free(ix->items);
    free(ix->ring);
    memset(ix, 0, sizeof *ix);
}

int adp_rc_build(adp_rc_index *ix, const double *circles, size_t n_circles, double radius,
                 const double *segments, size_t n_segments, double cell) {
    memset(ix, 0, sizeof *ix);
    if (!isfinite(radius) || radius < 0.0 || !isfinite(cell) || cell <= 0.0) return ADP_RC_BADARG;
    if ((n_circles > 0 && circles == NULL) || (n_segments > 0 && segments == NULL))
        return ADP_RC_BADARG;
    if (n_circles > (size_t)INT32_MAX / 4 || n_segments > (size_t)INT32_MAX / 4)
        return ADP_RC_TOOBIG;
    if (!finite_all(circles, 2 * n_circles) || !finite_all(segments, 4 * n_segments))
        return ADP_RC_BADARG;
    ix->radius = radius;
    ix->cell = cell;
    ix->n_circles = n_circles;
    ix->n_segments = n_segments;
    if (n_circles + n_segments == 0) return ADP_RC_OK; /* nx = ny = 0: every ray misses */

    double lx = INFINITY, ly = INFINITY, hx = -INFINITY, hy = -INFINITY;
    for (size_t i = 0; i < n_circles; i++) {
        lx = fmin(lx, circles[2 * i] - radius); hx = fmax(hx, circles[2 * i] + radius);
        ly = fmin(ly, circles[2 * i + 1] - radius); hy = fmax(hy, circles[2 * i + 1] + radius);
    }
    for (size_t i = 0; i < n_segments; i++) {
        const double *s = segments + 4 * i;
        lx = fmin(lx, fmin(s[0], s[2])); hx = fmax(hx, fmax(s[0], s[2]));
        ly = fmin(ly, fmin(s[1], s[3])); hy = fmax(hy, fmax(s[1], s[3]));
    }
    /* pad so that shapes on the bounding box lie strictly inside the grid */
    const double pad = 1e-6 * (1.0 + fmax(fabs(lx), fmax(fabs(hx), fmax(fabs(ly), fabs(hy)))));
    ix->x0 = lx - pad;
    ix->y0 = ly - pad;
    const double wx = ceil((hx + pad - ix->x0) / cell), wy = ceil((hy + pad - ix->y0) / cell);
    if (!(wx * wy <= (double)RC_MAX_CELLS)) return ADP_RC_TOOBIG;
    ix->nx = wx < 1.0 ? 1 : (int32_t)wx;
    ix->ny = wy < 1.0 ? 1 : (int32_t)wy;
    const size_t ncell = (size_t)ix->nx * (size_t)ix->ny;

    ix->circles = malloc((2 * n_circles + 1) * sizeof(double));
    ix->segments = malloc((4 * n_segments + 1) * sizeof(double));
    ix->cell_start = calloc(ncell + 1, sizeof(int32_t));
    int32_t *cursor = malloc(ncell * sizeof(int32_t));
    if (ix->circles == NULL || ix->segments == NULL || ix->cell_start == NULL || cursor == NULL) {
        free(cursor);
        adp_rc_free(ix);
        return ADP_RC_NOMEM;
    }
    if (n_circles) memcpy(ix->circles, circles, 2 * n_circles * sizeof(double));
    if (n_segments) memcpy(ix->segments, segments, 4 * n_segments * sizeof(double));

    const size_t nshape = n_circles + n_segments;
    for (size_t id = 0; id < nshape; id++) place_shape(ix, id, NULL, 0);
    for (size_t k = 0; k < ncell; k++) {
        if (ix->cell_start[k + 1] > INT32_MAX - ix->cell_start[k]) {
            free(cursor);
            adp_rc_free(ix);
            return ADP_RC_TOOBIG;
        }
        ix->cell_start[k + 1] += ix->cell_start[k];
    }
    ix->items = malloc(((size_t)ix->cell_start[ncell] + 1) * sizeof(int32_t));
    if (ix->items == NULL) {
        free(cursor);
        adp_rc_free(ix);
        return ADP_RC_NOMEM;
    }
    memcpy(cursor, ix->cell_start, ncell * sizeof(int32_t));
    for (size_t id = 0; id < nshape; id++) place_shape(ix, id, cursor, 1);
    free(cursor);
    ix->ring = malloc(ncell * sizeof(uint16_t));
    if (ix->ring == NULL) {
        adp_rc_free(ix);
        return ADP_RC_NOMEM;
    }
    ring_distances(ix);
    return ADP_RC_OK;
}

/* Distance t >= 0 along the unit ray to circle (cx, cy, r), or INFINITY. */
static double hit_circle(double ox, double oy, double dx, double dy, double cx, double cy,
                         double r) {
    const double fx = ox - cx, fy = oy - cy;
    const double b = fx * dx + fy * dy;
    const double cc = fx * fx + fy * fy - r * r;
    if (cc <= 0.0) return 0.0; /* origin inside or on the circle */
    if (b >= 0.0) return INFINITY; /* outside and moving away */
    const double disc = b * b - cc;
    if (disc < 0.0) return INFINITY;
    /* -b - sqrt(disc) = cc / (-b + sqrt(disc)): the second form avoids cancellation */
    return cc / (-b + sqrt(disc));
}

static double cross2(double ax, double ay, double bx, double by) { return ax * by - ay * bx; }

/* Distance t >= 0 along the unit ray to segment s, or INFINITY. */
static double hit_segment(double ox, double oy, double dx, double dy, const double *s) {
    const double ex = s[2] - s[0], ey = s[3] - s[1];
    const double wx = s[0] - ox, wy = s[1] - oy;
    const double denom = cross2(dx, dy, ex, ey);
    const double elen = hypot(ex, ey);
    if (fabs(denom) > 1e-12 * elen) {
        const double t = cross2(wx, wy, ex, ey) / denom;
        const double u = cross2(wx, wy, dx, dy) / denom;
        if (t >= 0.0 && u >= -1e-12 && u <= 1.0 + 1e-12) return t;
        return INFINITY;
    }
    /* parallel: a hit only when collinear, at the nearer end (0 when the origin is on it) */
    if (fabs(cross2(wx, wy, dx, dy)) > 1e-12 * (1.0 + elen)) return INFINITY;
    const double t0 = wx * dx + wy * dy, t1 = (wx + ex) * dx + (wy + ey) * dy;
    const double tlo = fmin(t0, t1), thi = fmax(t0, t1);
    if (thi < 0.0) return INFINITY;
    return tlo < 0.0 ? 0.0 : tlo;
}

/* Distance from (px, py) to segment s. */
static double segment_distance(double px, double py, const double *s) {
    const double ex = s[2] - s[0], ey = s[3] - s[1], wx = px - s[0], wy = py - s[1];
    const double ee = ex * ex + ey * ey;
    double t = ee > 0.0 ? (wx * ex + wy * ey) / ee : 0.0;
    t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
    return hypot(wx - t * ex, wy - t * ey);
}

int adp_rc_clear(const adp_rc_index *ix, double x, double y, double d) {
    if (ix->nx <= 0 || ix->ny <= 0) return 1;
    const double c = ix->cell, e = RC_TOUCH_EPS;
    /* the cells of the square [x -+ d] x [y -+ d] (shapes are listed in every cell they touch) */
    const double lx = floor((x - d - e - ix->x0) / c), hx = floor((x + d + e - ix->x0) / c);
    const double ly = floor((y - d - e - ix->y0) / c), hy = floor((y + d + e - ix->y0) / c);
    if (hx < 0.0 || hy < 0.0 || lx >= (double)ix->nx || ly >= (double)ix->ny) return 1;
    const int32_t i0 = clampi(lx, ix->nx), i1 = clampi(hx, ix->nx);
    const int32_t j0 = clampi(ly, ix->ny), j1 = clampi(hy, ix->ny);
    /* quick accept: the point's cell is farther (Chebyshev, in cells) from every listed cell
     * than the square reaches */
    const double ci = floor((x - ix->x0) / c), cj = floor((y - ix->y0) / c);
    if (ci >= 0.0 && cj >= 0.0 && ci < (double)ix->nx && cj < (double)ix->ny) {
        const size_t k = (size_t)cj * (size_t)ix->nx + (size_t)ci;
        const double reach = fmax(fmax(ci - lx, hx - ci), fmax(cj - ly, hy - cj));
        if ((double)ix->ring[k] > reach) return 1;
    }
    for (int32_t j = j0; j <= j1; j++) {
        for (int32_t i = i0; i <= i1; i++) {
            const size_t k = (size_t)j * (size_t)ix->nx + (size_t)i;
            for (int32_t q = ix->cell_start[k]; q < ix->cell_start[k + 1]; q++) {
                const size_t id = (size_t)ix->items[q];
                const double dist =
                    id < ix->n_circles
                        ? hypot(x - ix->circles[2 * id], y - ix->circles[2 * id + 1]) - ix->radius
                        : segment_distance(x, y, ix->segments + 4 * (id - ix->n_circles));
                if (dist <= d) return 0;
            }
        }
    }
    return 1;
}

double adp_rc_cast_one(const adp_rc_index *ix, double ox, double oy, double theta,
                       double max_dist) {
    if (!isfinite(ox) || !isfinite(oy) || !isfinite(theta) || isnan(max_dist)) return NAN;
    if (ix->nx <= 0 || ix->ny <= 0 || max_dist < 0.0) return INFINITY;
    const double dx = cos(theta), dy = sin(theta);
    const double c = ix->cell;
    const double gx0 = ix->x0, gy0 = ix->y0;
    const double gx1 = gx0 + c * ix->nx, gy1 = gy0 + c * ix->ny;

    /* clip the ray to the grid's box (slab method) */
    double tin = 0.0, tout = max_dist;
    if (dx != 0.0) {
        double ta = (gx0 - ox) / dx, tb = (gx1 - ox) / dx;
        if (ta > tb) { const double t = ta; ta = tb; tb = t; }
        tin = fmax(tin, ta);
        tout = fmin(tout, tb);
    } else if (ox < gx0 || ox > gx1) {
        return INFINITY;
    }
    if (dy != 0.0) {
        double ta = (gy0 - oy) / dy, tb = (gy1 - oy) / dy;
        if (ta > tb) { const double t = ta; ta = tb; tb = t; }
        tin = fmax(tin, ta);
        tout = fmin(tout, tb);
    } else if (oy < gy0 || oy > gy1) {
        return INFINITY;
    }
    if (tin > tout) return INFINITY;

    const int32_t si = dx > 0.0 ? 1 : -1, sj = dy > 0.0 ? 1 : -1;
    const double tdx = dx != 0.0 ? c / fabs(dx) : INFINITY;
    const double tdy = dy != 0.0 ? c / fabs(dy) : INFINITY;
    int32_t i = 0, j = 0;
    double tmx = INFINITY, tmy = INFINITY;
    double tcur = tin; /* where the ray entered (or leapt into) the current cell */
    int locate = 1;
    double best = INFINITY;
    for (;;) {
        if (locate) { /* derive the cell and its exit distances from the point at tcur */
            i = clampi(floor((ox + dx * tcur - gx0) / c), ix->nx);
            j = clampi(floor((oy + dy * tcur - gy0) / c), ix->ny);
            tmx = dx > 0.0 ? (gx0 + c * (i + 1) - ox) / dx : dx < 0.0 ? (gx0 + c * i - ox) / dx : INFINITY;
            tmy = dy > 0.0 ? (gy0 + c * (j + 1) - oy) / dy : dy < 0.0 ? (gy0 + c * j - oy) / dy : INFINITY;
            locate = 0;
        }
        const size_t k = (size_t)j * (size_t)ix->nx + (size_t)i;
        const uint16_t ring = ix->ring[k];
        if (ring >= RC_LEAP_MIN) {
            /* empty neighbourhood: leap, a hair short of the proven-empty distance */
            tcur += ((double)(ring - 1) - 1e-6) * c;
            if (tcur > tout) break;
            locate = 1;
            continue;
        }
        for (int32_t q = ix->cell_start[k]; q < ix->cell_start[k + 1]; q++) {
            const size_t id = (size_t)ix->items[q];
            double t;
            if (id < ix->n_circles)
                t = hit_circle(ox, oy, dx, dy, ix->circles[2 * id], ix->circles[2 * id + 1],
                               ix->radius);
            else
                t = hit_segment(ox, oy, dx, dy, ix->segments + 4 * (id - ix->n_circles));
            if (t < best) best = t;
        }
        const double texit = fmin(tmx, tmy);
        if (best <= texit || texit > tout) break;
        tcur = texit;
        if (tmx < tmy) {
            i += si;
            if (i < 0 || i >= ix->nx) break;
            tmx += tdx;
        } else {
            j += sj;
            if (j < 0 || j >= ix->ny) break;
            tmy += tdy;
        }
    }
    return best <= max_dist ? best : INFINITY;
}

/* Scans of at least this many rays at evenly spaced angles are cast by the sweep below. */
#define RC_SWEEP_MIN_RAYS 64
/* Beams added on either side of a circle's angular window (its edges are computed with a
 * bound, not exactly; a beam too many is only a wasted test). */
#define RC_SWEEP_MARGIN 2
/* Circles whose angular half-width bound exceeds this (rad) are tested against every beam. */
#define RC_SWEEP_WIDE 1.0

/* The step of angles[] when they are evenly spaced and increasing (each within 1e-9 rad of
 * angles[0] + k * step), else 0. */
static double even_step(const double *angles, size_t n) {
    if (n < 2 || !isfinite(angles[0]) || !isfinite(angles[n - 1])) return 0.0;
    const double step = (angles[n - 1] - angles[0]) / (double)(n - 1);
    if (!(step > 1e-9)) return 0.0;
    for (size_t k = 0; k < n; k++)
        if (!(fabs(angles[k] - (angles[0] + step * (double)k)) <= 1e-9)) return 0.0;
    return step;
}

/* Test the beams lo..hi (clipped to 0..n-1) against circle (cx, cy) into best[]. */
static void sweep_beams(const adp_rc_index *ix, double ox, double oy, const double *dir,
                        double cx, double cy, long lo, long hi, long n, double *best) {
    if (lo < 0) lo = 0;
    if (hi > n - 1) hi = n - 1;
    for (long k = lo; k <= hi; k++) {
        const double t = hit_circle(ox, oy, dir[2 * k], dir[2 * k + 1], cx, cy, ix->radius);
        if (t < best[k]) best[k] = t;
    }
}

/* A whole scan by sweeping the shapes instead of walking the rays: every circle is tested
 * against the beams whose directions pass within its angular radius asin(r / D) (bounded by
 * r / sqrt(D^2 - r^2), widened by RC_SWEEP_MARGIN beams), every segment against every beam.
 * Beam k keeps the least hit_circle / hit_segment value over the shapes, with the same
 * direction cos/sin(heading + angles[k]) as adp_rc_cast_one, whose walk finds that same least
 * value (see the top of this file): the two give identical distances, which the tests check
 * bit for bit.  A circle's window is the beams within its angular half-width of its bearing,
 * taken at every turn (bearing + 2 pi m) that meets the scan's angle range.  dir: 2n doubles;
 * out may be angles itself. */
static void cast_sweep(const adp_rc_index *ix, double ox, double oy, double heading,
                       const double *angles, size_t n_rays, double step, double max_dist,
                       double *dir, double *out) {
    const long n = (long)n_rays;
    const double a0 = angles[0], a1 = angles[n - 1]; /* before out[], which may alias angles */
    for (long k = 0; k < n; k++) {
        const double theta = heading + angles[k];
        dir[2 * k] = cos(theta);
        dir[2 * k + 1] = sin(theta);
        out[k] = INFINITY;
    }
    const double r = ix->radius, r2 = r * r;
    const double two_pi = 6.283185307179586;
    for (size_t i = 0; i < ix->n_circles; i++) {
        const double cx = ix->circles[2 * i], cy = ix->circles[2 * i + 1];
        const double fx = cx - ox, fy = cy - oy, d2 = fx * fx + fy * fy;
        /* every hit is at least D - r away: beyond max_dist it could not count */
        if (d2 > r2 && sqrt(d2) - r > max_dist + 1e-6 * (1.0 + max_dist)) continue;
        const double half = d2 > r2 ? r / sqrt(d2 - r2) : INFINITY;
        if (!(half <= RC_SWEEP_WIDE)) {
            sweep_beams(ix, ox, oy, dir, cx, cy, 0, n - 1, n, out);
            continue;
        }
        const double phi = atan2(fy, fx) - heading; /* bearing in the frame of angles[] */
        const double w = half + RC_SWEEP_MARGIN * step;
        for (double m = floor((a0 - phi - w) / two_pi); m <= ceil((a1 - phi + w) / two_pi); m++) {
            const double c = phi + two_pi * m;
            if (c + w < a0 || c - w > a1) continue;
            const long lo = (long)floor((c - w - a0) / step), hi = (long)ceil((c + w - a0) / step);
            sweep_beams(ix, ox, oy, dir, cx, cy, lo, hi, n, out);
        }
    }
    for (size_t s = 0; s < ix->n_segments; s++) {
        const double *seg = ix->segments + 4 * s;
        for (long k = 0; k < n; k++) {
            const double t = hit_segment(ox, oy, dir[2 * k], dir[2 * k + 1], seg);
            if (t < out[k]) out[k] = t;
        }
    }
    for (long k = 0; k < n; k++)
        if (!(out[k] <= max_dist)) out[k] = INFINITY;
}

void adp_rc_cast(const adp_rc_index *ix, double ox, double oy, double heading,
                 const double *angles, size_t n, double max_dist, double *out) {
    /* the sweep for a scan; single rays, uneven angles, the cases adp_rc_cast_one answers
     * without casting (NaN, no shapes, a negative range) and headings so large that the
     * rounding of heading + angle nears the sweep's margin take the walk */
    const int plain = isfinite(ox) && isfinite(oy) && fabs(heading) <= 1e6 && !isnan(max_dist) &&
                      max_dist >= 0.0 && ix->nx > 0 && ix->ny > 0;
    if (plain && n >= RC_SWEEP_MIN_RAYS && n <= ((size_t)1 << 26)) {
        const double step = even_step(angles, n);
        double *dir = step > 0.0 ? malloc(2 * n * sizeof *dir) : NULL;
        if (dir != NULL) {
            cast_sweep(ix, ox, oy, heading, angles, n, step, max_dist, dir, out);
            free(dir);
            return;
        }
    }
    for (size_t k = 0; k < n; k++) out[k] = adp_rc_cast_one(ix, ox, oy, heading + angles[k], max_dist);
}
