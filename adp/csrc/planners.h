/* The four sampling planners of the paper, each parameterised by a dynamics schedule (the dt
 * sequence of every call): DWA (velocity grid over the dynamic window), MPPI, Log-MPPI
 * (normal-log-normal perturbations, inflated-costmap critic) and the DDP sampler (seeded
 * (v, w) pairs with per-step noise and a top-k weighted command).
 *
 * One adp_planner holds its settings, RNG, warm-start state and every buffer, allocated once
 * at creation for `samples + max_extra` samples of up to ADP_MAX_STEPS steps; plan() never
 * allocates.  No global state: two planners may run on two threads at once.  A planner reads
 * a scan grid built by the caller (scangrid.h) and plans in the robot frame. */
#ifndef ADP_PLANNERS_H
#define ADP_PLANNERS_H

#include <stdint.h>

#include "costs.h"
#include "rng.h"

typedef enum { ADP_DWA = 0, ADP_MPPI = 1, ADP_LOG_MPPI = 2, ADP_DDP = 3 } adp_planner_kind;

typedef struct {
    adp_limits lim;
    double fp_length, fp_width, fp_inflation; /* footprint box (m), inflation on each side */
    adp_cost_settings cost;
    adp_weights weights;
    double window_dt;  /* s: the dynamic window is the velocity reachable in this time */
    double control_period; /* s: how long the robot holds a command (20 Hz: 0.05).  Sampled
                            * sequences hold their first command over the steps that start
                            * within it, and MPPI's warm start shifts by it. */
    /* DWA */
    int nv, nw;
    /* MPPI / Log-MPPI / DDP */
    int samples;
    double sigma_v, sigma_w;
    double lambda;          /* MPPI temperature */
    double collision_cost;  /* MPPI / Log-MPPI: a colliding sample costs collision_cost
                               * (1 + (T - t_hit)/T) more, so colliding later is better */
    int iterations;         /* MPPI / Log-MPPI optimisation passes per plan */
    int sg_window, sg_order; /* Savitzky-Golay smoothing of the control sequence; 0 = off */
    double ln_mean, ln_std; /* Log-MPPI: mean and std of the log-normal factor */
    int normalise;          /* MPPI / Log-MPPI: 1 = min-max normalised critics, 0 = raw */
    /* DDP */
    int seed_every;   /* every seed_every-th sample starts from the previous command */
    int top_k;        /* the command averages this many lowest-cost feasible samples */
    double avg_lambda;
    int max_extra;    /* capacity for caller-supplied extra samples */
} adp_planner_settings;

typedef struct {
    const adp_grid *grid;
    double gx, gy;          /* goal (or local goal) in the robot frame */
    double v0, w0;          /* current velocities */
    double prev_v, prev_w;  /* previous command (smoothness critic) */
    double v_max;           /* per-call maximum speed, 0 < v_max <= lim.v_max */
    const double *dt;
    int N;
    const double *noise;    /* optional injected noise (see adp_planner_noise_shape) */
    const double *extra;    /* DDP: n_extra rows of (v, w, sigma_v, sigma_w) */
    int n_extra;
    int keep_samples;       /* MPPI / Log-MPPI: store every sample's trajectory (for the
                             * caller); they are not read otherwise */
} adp_plan_in;

typedef struct {
    double v, w;        /* the command */
    int best;           /* index of the lowest-cost sample (-1 if DWA/DDP found none feasible) */
    int n_samples;
    int n_feasible;     /* samples that do not collide */
    int best_collides;  /* the returned best trajectory collides (MPPI nominal, or none feasible) */
    long rollout_steps, collision_checks, ns;
} adp_plan_out;

/* Ziggurat tables (per planner: no shared state) and the unused half of the last 64-bit draw,
 * since a normal needs only 32 bits in the common case. */
typedef struct {
    uint32_t kn[128];
    double wn[128], fn[128];
    uint64_t spare;
    int has_spare;
} adp_zig;

typedef struct adp_planner {
    adp_planner_kind kind;
    adp_planner_settings s;
    adp_rng rng;
    adp_zig zig;
    int cap;                 /* sample capacity */
    double *ctrl;            /* cap x N x 2 commands */
    double *traj;            /* cap x (N+1) x 5 trajectories */
    double *critics;         /* cap x ADP_N_CRITICS */
    double *cost;            /* cap */
    double *noise;           /* cap x (N+1) x 4 */
    double *work;            /* cap */
    double *t_hit;           /* cap: time of the first collision (T if none) */
    unsigned char *collided; /* cap */
    int *order;              /* cap */
    double best_traj[(ADP_MAX_STEPS + 1) * ADP_TRAJ_COLS];
    /* warm start (MPPI, Log-MPPI): the last optimised sequence and its intervals */
    double U[2 * ADP_MAX_STEPS], U_dt[ADP_MAX_STEPS];
    int U_N, has_U;
    /* previous command (DDP seeding) */
    double cmd_v, cmd_w;
    int has_cmd;
    int last_K, last_N;
} adp_planner;

/* The scoring context of one plan call with these inputs (also used by the binding's evaluate()). */
void adp_make_ctx(const adp_planner_settings *s, const adp_plan_in *in, adp_eval_ctx *ctx);

/* settings must already be validated (the binding's table does it). */
adp_planner *adp_planner_new(adp_planner_kind kind, const adp_planner_settings *s, uint64_t seed,
                             adp_err *err);
void adp_planner_free(adp_planner *P);
/* Reseed and forget the warm start and the previous command. */
void adp_planner_reset(adp_planner *P, uint64_t seed);
/* How far (m, in x and in y) from the base any point a plan with schedule dt[0..N) from
 * speed v0 under max speed v_max reads the distance field: the travel at the largest speed
 * a rollout can have (max |v0|, v_max, |v_min|: the velocity only moves toward a command
 * within the limits) over the horizon, plus the footprint's half-diagonal. */
double adp_plan_reach(const adp_planner *P, const double *dt, int N, double v0, double v_max);

int adp_planner_plan(adp_planner *P, const adp_plan_in *in, adp_plan_out *out, adp_err *err);
/* Number of samples a plan with n_extra extra samples draws. */
int adp_planner_n_samples(const adp_planner *P, int n_extra);
/* Shape (rows per sample, values per row) of the noise of one sample for N steps:
 * MPPI (N, 2) normals; Log-MPPI (N, 4) = (normal v, normal w, z v, z w) with the log-normal
 * factor exp(mu + s z); DDP (N+1, 2): row 0 uniforms in [0, 1) placing the sample in the
 * dynamic window, rows 1..N per-step normals; DWA draws none (0, 0). */
void adp_planner_noise_shape(const adp_planner *P, int N, int *rows, int *cols);

#endif
