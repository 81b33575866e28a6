/* Occupancy mapping from laser scans: a log-odds grid in the world frame, updated beam by beam
 * (free along the beam, occupied at its hit).  Numeric core: no Python.h.
 *
 * Layout: the grid holds nx x ny cells, row-major, cell [i, j] covering
 * x in [x0 + i*res, x0 + (i+1)*res), y in [y0 + j*res, y0 + (j+1)*res) -- rows along x and
 * columns along y, the convention of the BARN grids. */
#ifndef ADP_MAPPING_H
#define ADP_MAPPING_H
#include <stdint.h>

typedef struct {
    double x0, y0;     /* world coordinates of the outer corner of cell [0, 0] */
    double res;        /* cell edge, metres */
    int nx, ny;        /* cells along x (rows) and y (columns) */
    float l_free;      /* log-odds added to a cell a beam passes through (< 0) */
    float l_occ;       /* log-odds added to the cell of a hit (> 0) */
    float l_min, l_max; /* clamp, so that a cell can change its mind */
    double max_range;  /* beams are clipped here; a hit further away marks only free space */
} adp_map_params;

typedef struct {
    const double *ranges;
    int n;
    double angle_min, angle_inc; /* beam k points at yaw + angle_min + k*angle_inc */
    double range_min, range_max; /* readings below range_min are invalid, at or above
                                    range_max (or inf) mean "no return" */
    double x, y, yaw;            /* sensor pose in the world */
} adp_scan;

/* Integrate one scan.  Each cell changes at most once per scan: a cell holding a hit gets
 * l_occ and is not cleared by other beams of the same scan (occupied wins); every other cell a
 * beam crosses gets l_free.  `stamp` (nx*ny, zeroed before the first scan) remembers which
 * scan touched a cell; `scan_id` must grow by one per call, from 1, and stay below 2^30.
 * NaN readings and readings below range_min are skipped.  Returns the number of cells
 * updated, or -1 when memory for the scan's beams ran out (the grid is then unchanged). */
long adp_map_update(const adp_map_params *p, float *logodds, int32_t *stamp, int32_t scan_id,
                    const adp_scan *scan);

#endif
