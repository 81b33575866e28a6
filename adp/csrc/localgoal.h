/* The local goal of the navigation stack: the farthest point along the global path, up to a
 * lookahead, that the robot sees past every mapped obstacle with a clearance.  Numeric core:
 * no Python.h.  adp/sim/navigation.py (Navigator.local_goal) documents the rule; this is its
 * only implementation. */
#ifndef ADP_LOCALGOAL_H
#define ADP_LOCALGOAL_H

/* The robot's occupancy map as the local goal reads it: nx x ny float32 log-odds, row-major,
 * cell [i, j] covering x in [x0 + i*res, x0 + (i+1)*res) and likewise y along j (mapping.h);
 * a cell is an obstacle when its log-odds exceed `threshold`. */
typedef struct {
    const float *logodds;
    int nx, ny;
    double x0, y0, res;
    float threshold;
} adp_map_view;

typedef struct {
    double lookahead;  /* candidate distances along the path: step, 2 step, ..., lookahead */
    double step;
    double clearance;  /* sight-line clearance (m); <= 0 takes the farthest candidate */
    double tolerance;  /* slack against the path's own clearance (m) */
} adp_sight_params;

/* Writes the local goal for the robot at (px, py) on the polyline `path` (n >= 1 points,
 * metres) to out[0..1].  Candidates are the points adp_path_lookahead gives at the distances
 * min(lookahead, step * k), k = 1..ceil(lookahead / step).  The obstacles are the centres of
 * the map's obstacle cells in the square window of half-side lookahead + clearance around the
 * robot, less those within `clearance` of it (the robot cannot pass them wider).  Candidate k
 * is in sight when the segment from the robot to it passes every obstacle by at least
 * min(clearance, c_k - tolerance), c_k being the smallest distance of candidates 1..k to any
 * obstacle (a path planned through a narrower gap needs only be as clear as the path); the
 * result is the last candidate in sight, else the first.  Returns 0, or -1 when memory ran
 * out (out untouched). */
int adp_sight_goal(const double *path, int n, double px, double py, const adp_sight_params *sp,
                   const adp_map_view *map, double *out);

#endif
