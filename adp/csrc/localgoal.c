/* The local goal (see localgoal.h). */
#include "localgoal.h"

#include <math.h>
#include <stdlib.h>

#include "astar.h"

/* *cur = min(*cur, hypot(x, y)), calling hypot only when it can win: hypot is within an ulp
 * of the exact norm and x*x + y*y within two ulps of its square, so a square beyond
 * cur^2 (1 + 1e-9) means hypot(x, y) > cur.  The result is the same as always calling it. */
static inline void min_hypot(double x, double y, double *cur) {
    const double c = *cur;
    if (x * x + y * y > c * c * (1.0 + 1e-9)) return;
    const double h = hypot(x, y);
    if (h < c) *cur = h;
}

/* floor((v - origin) / res) clamped into [lo, hi] before the conversion, so that absurd
 * coordinates stay defined */
static int cell_clamped(double v, double origin, double res, int lo, int hi) {
    double c = floor((v - origin) / res);
    if (!(c >= (double)lo)) return lo; /* NaN too */
    if (c > (double)hi) return hi;
    return (int)c;
}

int adp_sight_goal(const double *path, int n, double px, double py, const adp_sight_params *sp,
                   const adp_map_view *map, double *out) {
    const double L = sp->lookahead;
    int nc = (int)ceil(L / sp->step - 1e-9);
    if (nc < 1) nc = 1;
    /* per candidate: its point, the path's clearance, the line's, robot-to-it sx, sy, len2 */
    double *cand = malloc((size_t)nc * 7 * sizeof *cand);
    if (cand == NULL) return -1;
    double *pc = cand + 2 * nc, *clear = pc + nc, *seg = clear + nc;
    adp_path_pos pos = {0, 0.0, 0.0};
    if (n > 1) adp_path_project(path, n, px, py, &pos);
    for (int k = 0; k < nc; k++) {
        double d = sp->step * (double)(k + 1);
        adp_path_walk(path, n, &pos, d < L ? d : L, cand + 2 * k);
    }
    int pick = nc - 1;
    if (sp->clearance > 0.0) {
        const double R = L + sp->clearance, res = map->res;
        /* Only obstacles within `cap` of a sight line or a candidate can change the pick: a
         * line's clearance counts against need <= clearance, a candidate's path clearance
         * only through need = min(clearance, run - tolerance), which is the clearance
         * whenever run >= clearance + tolerance.  Such obstacles lie in the box around the
         * robot and the candidates widened by cap, so the window shrinks to that box (a
         * cell more on every side) where it is smaller: the same pick as the whole window
         * (tests: against the numpy twin, which reads every cell). */
        const double cap = sp->clearance + fmax(sp->tolerance, 0.0) + 1e-6 * (1.0 + sp->clearance);
        double bx0 = px, bx1 = px, by0 = py, by1 = py;
        for (int k = 0; k < nc; k++) {
            bx0 = fmin(bx0, cand[2 * k]);
            bx1 = fmax(bx1, cand[2 * k]);
            by0 = fmin(by0, cand[2 * k + 1]);
            by1 = fmax(by1, cand[2 * k + 1]);
        }
        const double m = cap + res;
        /* the window [i0, i1) x [j0, j1) of cells, as cell_of(xy -+ R) gives them, cut to
         * the box */
        const int i0 = cell_clamped(fmax(px - R, bx0 - m), map->x0, res, 0, map->nx);
        const int j0 = cell_clamped(fmax(py - R, by0 - m), map->y0, res, 0, map->ny);
        const int i1 = cell_clamped(fmin(px + R, bx1 + m), map->x0, res, -1, map->nx - 1) + 1;
        const int j1 = cell_clamped(fmin(py + R, by1 + m), map->y0, res, -1, map->ny - 1) + 1;
        const double c2 = sp->clearance * sp->clearance;
        for (int k = 0; k < nc; k++) {
            clear[k] = pc[k] = INFINITY;
            const double sx = cand[2 * k] - px, sy = cand[2 * k + 1] - py;
            const double len2 = sx * sx + sy * sy;
            seg[3 * k] = sx;
            seg[3 * k + 1] = sy;
            seg[3 * k + 2] = len2 < 1e-12 ? 1e-12 : len2;
        }
        int any = 0;
        for (int i = i0; i < i1; i++) {
            const float *row = map->logodds + (size_t)i * (size_t)map->ny;
            const double ox = map->x0 + ((double)i + 0.5) * res, rx = ox - px;
            for (int j = j0; j < j1; j++) {
                if (!(row[j] > map->threshold)) continue;
                const double oy = map->y0 + ((double)j + 0.5) * res, ry = oy - py;
                /* beside the robot already; hypot only near the boundary (as in min_hypot) */
                const double r2 = rx * rx + ry * ry;
                const int keep = r2 > c2 * (1.0 + 1e-9) ||
                                 (r2 >= c2 * (1.0 - 1e-9) && hypot(rx, ry) > sp->clearance);
                if (!keep) continue;
                any = 1;
                for (int k = 0; k < nc; k++) {
                    const double sx = seg[3 * k], sy = seg[3 * k + 1];
                    double t = (rx * sx + ry * sy) / seg[3 * k + 2];
                    t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
                    min_hypot(rx - t * sx, ry - t * sy, clear + k);
                    min_hypot(cand[2 * k] - ox, cand[2 * k + 1] - oy, pc + k);
                }
            }
        }
        if (any) {
            pick = 0;
            double run = INFINITY;
            for (int k = 0; k < nc; k++) {
                if (pc[k] < run) run = pc[k];
                const double loose = run - sp->tolerance;
                const double need = sp->clearance < loose ? sp->clearance : loose;
                if (clear[k] >= need) pick = k;
            }
        }
    }
    out[0] = cand[2 * pick];
    out[1] = cand[2 * pick + 1];
    free(cand);
    return 0;
}
