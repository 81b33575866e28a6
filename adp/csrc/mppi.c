/* MPPI and Log-MPPI (nav2 style: sample, score, update).
 *
 * The nominal sequence U (N x 2) is warm-started from the previous plan shifted in time by
 * the control period (the time the robot has moved on since): step i takes the previous
 * command active at the midpoint of the new step plus the period.  For a uniform schedule
 * whose dt equals the period this is exactly "drop the first, repeat the last"; it stays
 * meaningful when the schedule changes between plans, as ADP's does, and when the first
 * intervals are shorter than the period, as DDP's are.  Every sequence holds its first
 * command over the steps that start within the control period (adp_hold_steps): the robot
 * executes it for that long, so a plan that changes it sooner would be a plan it cannot follow.  Samples are U + du, clipped to the limits; MPPI uses
 * du = sigma * eps_N, Log-MPPI du = sigma * eps_N * eps_LN with eps_LN log-normal (Mohamed
 * et al. 2022).  A colliding sample costs collision_cost * (1 + (T - t_hit) / T) more (an
 * earlier collision is worse, which lets the samples pull away from a wall when every one of
 * them hits it); the update is the softmax
 * average of the samples with temperature lambda, optionally Savitzky-Golay smoothed. */
#include "lanes.h"
#include "planners_internal.h"
#include <math.h>
#include <string.h>

static void warm_start(adp_planner *P, const adp_plan_in *in, double *U) {
    const adp_limits *l = &P->s.lim;
    const int N = in->N;
    if (!P->has_U) {
        for (int i = 0; i < N; i++) {
            U[2 * i] = adp_clamp(in->v0, l->v_min, in->v_max);
            U[2 * i + 1] = adp_clamp(in->w0, -l->w_max, l->w_max);
        }
        return;
    }
    const double shift = P->s.control_period;
    double t = 0.0;
    int j = 0;
    double tj_end = P->U_dt[0]; /* end time of previous step j */
    for (int i = 0; i < N; i++) {
        double tm = t + 0.5 * in->dt[i] + shift;
        while (j < P->U_N - 1 && tm >= tj_end) {
            j++;
            tj_end += P->U_dt[j];
        }
        U[2 * i] = adp_clamp(P->U[2 * j], l->v_min, in->v_max);
        U[2 * i + 1] = P->U[2 * j + 1];
        t += in->dt[i];
    }
}

#ifdef ADP_LANES
/* MPPI's sample sequence u = clamp(U + sigma * z) over the (v, w) pairs of N steps, four
 * values (two steps) per vector: the scalar loop's operations, lane by lane. */
ADP_LANES_TARGET static void perturb4(const double *U, const double *z, double *u, int N,
                                      double sigma_v, double sigma_w, double v_min,
                                      double v_max, double w_max) {
    const v4d sig = {sigma_v, sigma_w, sigma_v, sigma_w};
    const v4d lo = {v_min, -w_max, v_min, -w_max}, hi = {v_max, w_max, v_max, w_max};
    int j = 0;
    for (; j + 4 <= 2 * N; j += 4) {
        v4d Uj, zj;
        memcpy(&Uj, U + j, sizeof Uj);
        memcpy(&zj, z + j, sizeof zj);
        const v4d x = Uj + sig * zj;
        const v4d uj = CLAMP4(x, lo, hi);
        memcpy(u + j, &uj, sizeof uj);
    }
    for (; j < 2 * N; j += 2) { /* an odd N's last step */
        u[j] = adp_clamp(U[j] + sigma_v * z[j], v_min, v_max);
        u[j + 1] = adp_clamp(U[j + 1] + sigma_w * z[j + 1], -w_max, w_max);
    }
}
#endif

int adp_plan_mppi(adp_planner *P, const adp_plan_in *in, adp_plan_out *out) {
    const adp_planner_settings *s = &P->s;
    const adp_limits *l = &s->lim;
    const int log_mppi = P->kind == ADP_LOG_MPPI;
    const int N = in->N, K = s->samples, cols = log_mppi ? 4 : 2;
    adp_eval_ctx ctx;
    adp_make_ctx(&P->s, in, &ctx);
    double U[2 * ADP_MAX_STEPS];
    warm_start(P, in, U);
    const int hold = adp_hold_steps(in->dt, N, s->control_period);
    adp_apply_hold(U, hold);
    /* log-normal factor exp(mu + sig z) with the requested mean and std */
    const double m = s->ln_mean, sd = s->ln_std;
    const double ln_sig = sqrt(log(1.0 + (sd * sd) / (m * m)));
    const double ln_mu = log(m) - 0.5 * ln_sig * ln_sig;
    for (int it = 0; it < s->iterations; it++) {
        /* One pass per four samples (draw their noise, build their sequences, score them)
         * while their data is in L1; the draws are in the same order as one sweep over all
         * samples. */
        const long nzk = (long)N * cols;
        long checks = 0;
        for (int k0 = 0; k0 < K; k0 += 4) {
            const int nk = K - k0 < 4 ? K - k0 : 4;
            for (int k = k0; k < k0 + nk; k++) {
                double *z = P->noise + (long)k * nzk;
                if (in->noise != NULL)
                    memcpy(z, in->noise + (long)k * nzk, (size_t)nzk * sizeof(double));
                else
                    adp_zig_fill(&P->rng, &P->zig, z, nzk);
                double *u = P->ctrl + (long)k * N * 2;
#ifdef ADP_LANES
                if (!log_mppi && adp_lanes_available()) {
                    perturb4(U, z, u, N, s->sigma_v, s->sigma_w, l->v_min, in->v_max, l->w_max);
                    adp_apply_hold(u, hold);
                    continue;
                }
#endif
                for (int i = 0; i < N; i++) {
                    double dv = s->sigma_v * z[cols * i], dw = s->sigma_w * z[cols * i + 1];
                    if (log_mppi) {
                        dv *= exp(ln_mu + ln_sig * z[cols * i + 2]);
                        dw *= exp(ln_mu + ln_sig * z[cols * i + 3]);
                    }
                    u[2 * i] = adp_clamp(U[2 * i] + dv, l->v_min, in->v_max);
                    u[2 * i + 1] = adp_clamp(U[2 * i + 1] + dw, -l->w_max, l->w_max);
                }
                adp_apply_hold(u, hold);
            }
            adp_eval_block(P, &ctx, k0, nk, in->keep_samples, &checks);
        }
        adp_normalise(P->critics, P->collided, K, &P->s.weights, P->cost);
        out->rollout_steps += (long)K * N;
        out->collision_checks += checks;
        if (!s->normalise) { /* raw weighted critics: the temperature acts on physical units */
            for (int k = 0; k < K; k++) {
                const double *c = P->critics + (long)k * ADP_N_CRITICS;
                double acc = 0.0;
                for (int j = 0; j < ADP_N_CRITICS; j++) acc += s->weights.w[j] * c[j];
                P->cost[k] = acc;
            }
        }
        double smin = INFINITY;
        int best = 0, nf = 0;
        for (int k = 0; k < K; k++) {
            if (P->collided[k])
                P->cost[k] += s->collision_cost * (1.0 + (ctx.T - P->t_hit[k]) / ctx.T);
            else nf++;
            if (P->cost[k] < smin) {
                smin = P->cost[k];
                best = k;
            }
        }
        double wsum = 0.0;
        for (int k = 0; k < K; k++) {
            P->work[k] = exp(-(P->cost[k] - smin) / s->lambda);
            wsum += P->work[k];
        }
        for (int i = 0; i < 2 * N; i++) U[i] = 0.0;
        for (int k = 0; k < K; k++) {
            const double wk = P->work[k] / wsum;
            const double *u = P->ctrl + (long)k * N * 2;
            for (int i = 0; i < 2 * N; i++) U[i] += wk * u[i];
        }
        if (s->sg_window > 0) {
            adp_savgol(U, N, s->sg_window, s->sg_order);
            for (int i = 0; i < N; i++) {
                U[2 * i] = adp_clamp(U[2 * i], l->v_min, in->v_max);
                U[2 * i + 1] = adp_clamp(U[2 * i + 1], -l->w_max, l->w_max);
            }
            adp_apply_hold(U, hold);
        }
        out->best = best;
        out->n_feasible = nf;
    }
    out->n_samples = K;
    out->v = U[0];
    out->w = U[1];
    memcpy(P->U, U, (size_t)N * 2 * sizeof(double));
    memcpy(P->U_dt, in->dt, (size_t)N * sizeof(double));
    P->U_N = N;
    P->has_U = 1;
    P->cmd_v = out->v;
    P->cmd_w = out->w;
    P->has_cmd = 1;
    /* the returned trajectory is the optimised nominal sequence's */
    double crit[ADP_N_CRITICS], hit;
    out->best_collides = adp_eval_sample(&ctx, U, P->best_traj, crit, &hit, &out->collision_checks);
    out->rollout_steps += N;
    return 0;
}
