/* Declarations shared by the planner implementation files (planners.c, dwa.c, mppi.c,
 * ddp_sampler.c); not part of the core's interface. */
#ifndef ADP_PLANNERS_INTERNAL_H
#define ADP_PLANNERS_INTERNAL_H

#include "planners.h"

/* The ziggurat's rare path (outside the rectangles), given the first 32-bit draw. */
double adp_zig_normal_slow(adp_rng *r, adp_zig *z, int32_t hz);

/* The next 32 random bits: the low half of the spare 64-bit draw if there is one, else the
 * high half of a new draw, whose low half becomes the spare. */
static inline uint32_t adp_bits32(adp_rng *r, uint64_t *spare, int *has_spare) {
    if (*has_spare) {
        *has_spare = 0;
        return (uint32_t)*spare;
    }
    const uint64_t b = adp_rng_next(r);
    *spare = b;
    *has_spare = 1;
    return (uint32_t)(b >> 32);
}

static inline uint32_t adp_zig_bits(adp_rng *r, adp_zig *z) {
    return adp_bits32(r, &z->spare, &z->has_spare);
}

/* The ziggurat's usual case (~99% of draws): 1 if the 32-bit draw hz falls inside its
 * rectangle, whose point is then hz * wn[hz & 127]. */
static inline int adp_zig_inside(const adp_zig *z, int32_t hz) {
    const uint32_t ahz = hz < 0 ? (uint32_t)(-(int64_t)hz) : (uint32_t)hz;
    return ahz < z->kn[(uint32_t)hz & 127u];
}

/* out[0..n) = n standard normals by the ziggurat method (Marsaglia and Tsang 2000), the
 * generator and the spare half kept in registers between the rare slow draws. */
void adp_zig_fill(adp_rng *r, adp_zig *z, double *out, long n);
/* uniform in (0, 1) */
double adp_uniform_open(adp_rng *r);

/* Dynamic window [vlo, vhi] x [wlo, whi] around the current velocities. */
void adp_window(const adp_planner *P, const adp_plan_in *in, double *vlo, double *vhi,
                double *wlo, double *whi);
/* Score samples 0..K-1 of P->ctrl into traj/critics/collided/cost (normalised, no collision
 * handling) and count into out. */
void adp_eval_all(adp_planner *P, const adp_eval_ctx *ctx, int K, adp_plan_out *out);
/* Score samples k0 .. k0 + nk - 1 (nk <= 4) from P->ctrl into P->critics, P->t_hit,
 * P->collided and, with keep_traj, P->traj (four at once by adp_eval_sample4); adds their
 * checks to *checks. */
void adp_eval_block(adp_planner *P, const adp_eval_ctx *ctx, int k0, int nk, int keep_traj,
                    long *checks);
/* Fill the best trajectory with a standing-still rollout (no feasible sample). */
void adp_stop_trajectory(adp_planner *P, const adp_eval_ctx *ctx, adp_plan_out *out);
/* Number of leading steps that start within the control period (>= 1): a command sequence
 * holds its first command over them, as the robot will. */
int adp_hold_steps(const double *dt, int N, double period);
/* u[i] = u[0] for i < hold (u is N x 2). */
void adp_apply_hold(double *u, int hold);

/* Savitzky-Golay smoothing of an N x 2 sequence in place (window/order clipped to N). */
void adp_savgol(double *U, int N, int window, int order);

int adp_plan_dwa(adp_planner *P, const adp_plan_in *in, adp_plan_out *out);
int adp_plan_mppi(adp_planner *P, const adp_plan_in *in, adp_plan_out *out);
int adp_plan_ddp(adp_planner *P, const adp_plan_in *in, adp_plan_out *out);

#endif
