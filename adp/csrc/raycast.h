/* Exact 2-D ray casting against circles of one radius and line segments, through a uniform grid
 * index (Amanatides-Woo traversal).  Used as the simulated laser: a BARN world is a set of
 * vertical cylinders of equal radius, so a horizontal ray meets exactly a circle of its plane.
 *
 * Numeric core only: no Python.h.  The index is immutable after adp_rc_build, so any number of
 * threads may cast against one index at once. */
#ifndef ADP_RAYCAST_H
#define ADP_RAYCAST_H
#include <stddef.h>
#include <stdint.h>

typedef struct {
    /* shapes: circles (cx, cy) of radius `radius`, then segments (x0, y0, x1, y1) */
    double *circles;   /* 2 * n_circles */
    double *segments;  /* 4 * n_segments */
    size_t n_circles, n_segments;
    double radius;
    /* grid: nx * ny cells of edge `cell` whose lower-left corner is (x0, y0) */
    double x0, y0, cell;
    int32_t nx, ny;
    int32_t *cell_start; /* nx * ny + 1 offsets into items (CSR) */
    int32_t *items;      /* shape ids: < n_circles a circle, else n_circles + segment index */
    uint16_t *ring;      /* per cell: Chebyshev distance (in cells, capped) to the nearest
                          * non-empty cell; 0 for a non-empty cell */
} adp_rc_index;

/* Error codes of adp_rc_build. */
enum { ADP_RC_OK = 0, ADP_RC_NOMEM = -1, ADP_RC_BADARG = -2, ADP_RC_TOOBIG = -3 };

/* Build the index.  `circles` holds 2*n_circles finite doubles, `segments` 4*n_segments (may be
 * NULL when n_segments == 0), radius >= 0 finite, cell > 0 finite.  An index with no shapes is
 * valid (every ray misses).  Returns ADP_RC_OK, or an error code with `ix` left empty. */
int adp_rc_build(adp_rc_index *ix, const double *circles, size_t n_circles, double radius,
                 const double *segments, size_t n_segments, double cell);

/* Free what adp_rc_build allocated and zero the struct; safe on a zeroed struct. */
void adp_rc_free(adp_rc_index *ix);

/* Distance along the unit ray from (ox, oy) at angle `theta` (radians) to the first shape
 * boundary, or INFINITY when nothing is met within max_dist.  An origin inside a circle (or on a
 * segment) gives 0; a non-finite origin or angle, or a NaN max_dist, gives NAN. */
double adp_rc_cast_one(const adp_rc_index *ix, double ox, double oy, double theta,
                       double max_dist);

/* 1 if no shape comes within distance d (>= 0) of the point (x, y): every circle's disc and
 * every segment is farther than d from it; else 0.  For a screening test, e.g. whether a body
 * of known bounding radius can touch anything; finite arguments only. */
int adp_rc_clear(const adp_rc_index *ix, double x, double y, double d);

/* Cast n rays from (ox, oy) at angles heading + angles[i] into out[i]: the values of
 * adp_rc_cast_one, bit for bit.  A scan (at least 64 evenly spaced angles) is cast by sweeping
 * the shapes over the beams, each circle tested against the few beams that can meet it, which
 * costs about a third of walking every ray; other calls walk ray by ray. */
void adp_rc_cast(const adp_rc_index *ix, double ox, double oy, double heading,
                 const double *angles, size_t n, double max_dist, double *out);

#endif
