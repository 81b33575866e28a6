/* Scoring of sampled trajectories: rollout + collision checks along the trajectory + the raw
 * value of each critic (nav2-critic style), then min-max normalisation and weighting.
 *
 * Critics (raw values, all "lower is better"):
 *   GOAL      distance from the last knot to the goal
 *   HEADING   |angle between the last heading and the bearing to the goal|
 *   OBSTACLE  max(0, clearance_cap - min distance-field value over the check poses)
 *   ANGULAR   time-weighted mean |w| over the steps
 *   SMOOTH    sum of squared changes of the commands, starting from the previous command
 *   FREE      mean over the check poses of free_cap - min(distance, free_cap)
 *   COSTMAP   mean over the check poses of the inflated cost layer in [0, 1] (Log-MPPI);
 *             computed only when its weight is non-zero (it costs an exp per pose), else 0
 * Check poses: step i is split into n_i = max(checks_per_step, ceil(L_i / max_check_spacing))
 * equal parts (L_i = travel of the footprint's corners: |dp| + half_diagonal * |dyaw|), and a
 * pose is checked at the end of each part (so the last check of a step is at the knot).  After
 * the first collision the footprint is no longer checked, distances still are. */
#ifndef ADP_COSTS_H
#define ADP_COSTS_H

#include "rollout.h"
#include "scangrid.h"

enum {
    ADP_C_GOAL,
    ADP_C_HEADING,
    ADP_C_OBSTACLE,
    ADP_C_ANGULAR,
    ADP_C_SMOOTH,
    ADP_C_FREE,
    ADP_C_COSTMAP,
    ADP_N_CRITICS
};

typedef struct {
    double w[ADP_N_CRITICS];
} adp_weights;

typedef struct {
    int checks_per_step;       /* >= 1 */
    double max_check_spacing;  /* m; 0 disables the spacing rule */
    double clearance_cap;      /* m */
    double free_cap;           /* m */
    double inflation_radius;   /* m, costmap */
    double cost_scaling;       /* 1/m, costmap */
} adp_cost_settings;

/* Everything one plan call shares across its samples. */
typedef struct {
    const adp_grid *grid;
    const adp_limits *lim;
    const adp_cost_settings *cs;
    adp_box box;
    double half_diag, r_inscribed;
    double v_max;      /* per-call maximum speed */
    double v0, w0;     /* current velocities */
    const double *dt;
    int N;
    double T;          /* sum of dt */
    double gx, gy;     /* goal in the robot frame */
    double prev_v, prev_w; /* previous command, for SMOOTH */
    int want_costmap;
} adp_eval_ctx;

/* Roll out the N commands u (N x 2) into traj ((N+1) x 5; NULL: not stored), check, score
 * into critics (ADP_N_CRITICS).  Returns 1 if the footprint collides somewhere; then *t_hit
 * is the time (s from now) of the first colliding check pose, else T.  Adds the number of
 * footprint checks to *checks. */
int adp_eval_sample(const adp_eval_ctx *ctx, const double *u, double *traj, double *critics,
                    double *t_hit, long *checks);

/* adp_eval_sample of four samples (lane l: u[l], traj[l], critics[l], t_hit[l], collided[l];
 * traj NULL: no trajectories stored), bit for bit; in lockstep on AVX2 vectors when the CPU
 * has them and each step is checked once, at its knot (checks_per_step 1, no spacing rule),
 * else one by one. */
void adp_eval_sample4(const adp_eval_ctx *ctx, const double *const u[4], double *const traj[4],
                      double *const critics[4], double *t_hit, unsigned char *collided,
                      long *checks);

/* cost[k] = sum_c w_c * (critics[k][c] - min_c) / (max_c - min_c), min/max over the samples
 * that do not collide (over all samples when every one collides); a critic whose range is
 * below 1e-12 contributes 0. */
void adp_normalise(const double *critics, const unsigned char *collided, int K,
                   const adp_weights *w, double *cost);

#endif
