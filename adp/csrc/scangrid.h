/* The scan grid: a square local grid around the robot built once per laser scan, holding the
 * scan endpoints bucketed by cell and a Euclidean distance field (metres from each cell centre
 * to the nearest cell centre that holds an endpoint).  Footprint checks use the distance field
 * to accept or reject quickly and fall back to the exact endpoints near the footprint's edge,
 * so a check agrees exactly with a brute-force box-vs-points test over the endpoints inside the
 * grid.  All coordinates are in the robot frame (base at the origin, facing +x). */
#ifndef ADP_SCANGRID_H
#define ADP_SCANGRID_H

#include <math.h>

#include "core_util.h"

/* Distance reported where there is no endpoint at all (and outside the grid). */
#define ADP_FAR 1.0e6

typedef struct {
    double resolution;  /* m per cell */
    double half_extent; /* m, the grid spans [-half_extent, half_extent]^2 (rounded up to cells) */
    double sensor_x, sensor_y, sensor_yaw; /* laser pose on the robot */
} adp_grid_settings;

typedef struct {
    adp_grid_settings set;
    int n;           /* cells per side */
    double origin;   /* coordinate of the grid's lower edge in x and y */
    double inv_res;
    double err;      /* bound on |distance field - true distance to the endpoints| */
    double *dist;    /* n*n, row-major [iy*n + ix] */
    int *cell_start; /* n*n+1, CSR offsets into pts */
    double *pts;     /* 4*max_pts: endpoints sorted by cell (first half), scratch (second) */
    int *pt_cell;    /* max_pts scratch: the cell of each unsorted endpoint */
    int npts;        /* endpoints inside the grid */
    int max_pts;
    double *work;    /* scratch for the distance transform */
    int *iwork;
    int *cols;       /* n: the columns that hold an endpoint (the first ncols) */
    int ncols;
    int *occ;        /* 3*max_pts: the occupied cells, ascending (the first nocc), scratch */
    int nocc;
    int *span;       /* 3n scratch of the distance transform */
    int win_lo, win_hi; /* dist holds the distance field in rows and columns win_lo..win_hi */
    double *trig;    /* 2*max_pts: cos, sin of each beam of the layout below */
    int trig_n;      /* beams in the table (0: none) */
    double trig_amin, trig_ainc;
    double *inv2;    /* 1/(2k), k = 0..n */
    long build_ns;
    int built;
} adp_grid;

/* Split levels precomputed for the exact check (enough for a 50 m box down to 1 cm). */
#define ADP_BOX_LEVELS 16

/* The footprint: an oriented box centred on the base (half sizes include the inflation), and
 * the sub-boxes of the exact check: level 0 is the box itself; level l+1 splits every level-l
 * sub-box into sx x sy children (2 x 2, or 2 x 1 / 1 x 2 when it is more than twice as long
 * as wide) of half sizes (ax, ay), half-diagonal ah and smaller half side amin. */
typedef struct {
    double hx, hy;
    double half_diag; /* sqrt(hx^2 + hy^2) */
    double ax[ADP_BOX_LEVELS], ay[ADP_BOX_LEVELS], ah[ADP_BOX_LEVELS], amin[ADP_BOX_LEVELS];
    int sx[ADP_BOX_LEVELS], sy[ADP_BOX_LEVELS];
    /* Two-disc cover: the box lies inside the discs of radius cover_r around the centres of
     * its two halves, cover_off from its centre along its longer side (x when hx >= hy). */
    double cover_off, cover_r;
} adp_box;

static inline adp_box adp_box_make(double hx, double hy) {
    adp_box b;
    b.hx = hx;
    b.hy = hy;
    b.half_diag = sqrt(hx * hx + hy * hy);
    double ax = hx, ay = hy;
    for (int l = 0; l < ADP_BOX_LEVELS; l++) {
        int sx = 1, sy = 1;
        if (l > 0) {
            sx = sy = 2;
            if (ax > 2.0 * ay) sy = 1;
            else if (ay > 2.0 * ax) sx = 1;
            ax /= sx;
            ay /= sy;
        }
        b.sx[l] = sx;
        b.sy[l] = sy;
        b.ax[l] = ax;
        b.ay[l] = ay;
        b.ah[l] = l == 0 ? b.half_diag : sqrt(ax * ax + ay * ay);
        b.amin[l] = ax < ay ? ax : ay;
    }
    const double lo = hx < hy ? hx : hy, hi = hx < hy ? hy : hx;
    b.cover_off = 0.5 * hi;
    b.cover_r = sqrt(0.25 * hi * hi + lo * lo);
    return b;
}

int adp_grid_init(adp_grid *g, const adp_grid_settings *s, adp_err *err);
void adp_grid_free(adp_grid *g);
/* Rebuild from one scan; ranges outside [range_min, range_max] are dropped.  The endpoints
 * are bucketed over the whole grid, the distance field is computed only where a query point
 * within `reach` metres of the base (in x and in y) can fall (INFINITY: everywhere); its
 * values there are those of the whole field, bit for bit. */
int adp_grid_build(adp_grid *g, const double *ranges, int n_ranges, double angle_min,
                   double angle_increment, double range_min, double range_max, double reach,
                   adp_err *err);

/* Extend the distance field to cover `reach` (INFINITY: the whole grid) when the last build
 * or cover did not; returns 1 if it computed, 0 if nothing was missing.  Whoever reads
 * g->dist (adp_grid_dist, the footprint check) must have covered the points it reads. */
int adp_grid_cover(adp_grid *g, double reach);
/* 1 if the distance field already covers `reach`. */
int adp_grid_covers(const adp_grid *g, double reach);

/* Cell index of a point or -1 outside the grid. */
static inline long adp_grid_cell(const adp_grid *g, double x, double y) {
    double fx = (x - g->origin) * g->inv_res, fy = (y - g->origin) * g->inv_res;
    if (!(fx >= 0.0 && fy >= 0.0 && fx < g->n && fy < g->n)) return -1;
    return (long)fy * g->n + (long)fx;
}

/* Distance-field value at the cell of (x, y); ADP_FAR outside the grid.  (x, y) must lie in
 * the covered window (adp_grid_cover). */
static inline double adp_grid_dist(const adp_grid *g, double x, double y) {
    long c = adp_grid_cell(g, x, y);
    return c < 0 ? ADP_FAR : g->dist[c];
}

/* The check below the quick accept of adp_grid_box_collides. */
int adp_grid_box_collides_slow(const adp_grid *g, const adp_box *box, double x, double y,
                               double c, double s, double d_centre);

/* 1 if the box at pose (x, y, cos yaw, sin yaw) contains an endpoint, else 0.  d_centre is
 * adp_grid_dist at (x, y), passed in because the caller already looked it up.  Inline so
 * that the common case, far from every endpoint, costs one comparison. */
static inline int adp_grid_box_collides(const adp_grid *g, const adp_box *box, double x,
                                        double y, double c, double s, double d_centre) {
    if (d_centre < ADP_FAR && d_centre - g->err > box->half_diag) return 0;
    return adp_grid_box_collides_slow(g, box, x, y, c, s, d_centre);
}

#endif
