/* Global planning on occupancy grids: inflation, 8-connected A*, nearest free cell, and the
 * lookahead point along a path.  Numeric core: no Python.h.
 *
 * Grids are row-major `rows x cols` arrays of bytes; a cell is blocked when its byte is
 * non-zero (both uint8 and int8 grids qualify, so -1 "unknown" counts as blocked unless the
 * caller maps it to 0 first). */
#ifndef ADP_ASTAR_H
#define ADP_ASTAR_H
#include <stdint.h>

/* Inflation footprints: a disk of Euclidean radius, or a (2r+1)^2 square (Chebyshev radius,
 * the "C-space dilation by r cells" of the BARN generator). */
typedef enum { ADP_INFLATE_DISK = 0, ADP_INFLATE_SQUARE = 1 } adp_inflate_shape;

/* out[c] = 1 if some blocked cell of `grid` lies within `radius` cells (centre to centre) of c,
 * else 0.  radius < 0 is treated as 0 (out = grid != 0).  `out` may not alias `grid`. */
void adp_inflate(const uint8_t *grid, int rows, int cols, double radius, adp_inflate_shape shape,
                 uint8_t *out);

/* A* from (sr, sc) to (gr, gc) over the free cells of `blocked`, 8-connected, step cost 1
 * (straight) or sqrt(2) (diagonal), octile heuristic (consistent, so the result is optimal).
 * Diagonal steps past a blocked orthogonal neighbour are taken only if corner_cut != 0.
 * Ties on f = g + h go to the smaller h, then to the node pushed first, so the result does
 * not depend on the heap's internals.
 * Writes the path, start to goal inclusive, as (row, col) pairs into path_out (capacity
 * rows*cols pairs) and its cost into *cost_out.
 * Returns the number of cells (>= 1), 0 if the goal is unreachable, -1 on invalid input (start
 * or goal outside the grid or blocked), -2 if memory ran out. */
int adp_astar(const uint8_t *blocked, int rows, int cols, int sr, int sc, int gr, int gc,
              int corner_cut, int64_t *path_out, double *cost_out);

/* The free cell nearest (Euclidean, cell centres) to (r, c), which itself may lie outside the
 * grid; ties go to the smaller row, then the smaller column.  Returns 1 and sets *out_r,
 * *out_c, or 0 if the grid has no free cell. */
int adp_nearest_free(const uint8_t *blocked, int rows, int cols, int r, int c, int *out_r,
                     int *out_c);

/* Local goal along a polyline `pts` (n x 2, metres, n >= 1): project (px, py) onto the nearest
 * point of the polyline (the earliest segment on ties), walk `dist` metres further along it
 * and write that point to out[0..1]; the walk stops at the last point.  Returns the arc length
 * of the result from the start of the polyline. */
double adp_path_lookahead(const double *pts, int n, double px, double py, double dist,
                          double *out);

/* The two halves of adp_path_lookahead, for callers that walk several distances from one
 * projection (the same arithmetic, so the same points). */
typedef struct {
    int seg;  /* segment of the projection */
    double t; /* its parameter on that segment, in [0, 1] */
    double s; /* arc length from the start of the polyline to the start of that segment */
} adp_path_pos;
void adp_path_project(const double *pts, int n, double px, double py, adp_path_pos *pos);
double adp_path_walk(const double *pts, int n, const adp_path_pos *pos, double dist,
                     double *out);

#endif
