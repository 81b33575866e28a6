/* The DDP sampler (REFERENCE "Planners"): samples (v, w) pairs over the dynamic window, every
 * seed_every-th one (k = 0, seed_every, ...) seeded with the previous command instead, adds
 * per-step Gaussian noise, and commands the weighted average of the first commands of the
 * top_k lowest-cost collision-free samples, weights exp(-(J_k - J_min)/lambda) ((K-k)/K)^2.
 * Extra caller samples (v, w, sigma_v, sigma_w) follow the regular ones: the navigation modes
 * (slow straight, slow turning) are built from them. */
#include "planners_internal.h"
#include <math.h>
#include <string.h>

int adp_plan_ddp(adp_planner *P, const adp_plan_in *in, adp_plan_out *out) {
    const adp_planner_settings *s = &P->s;
    const adp_limits *l = &s->lim;
    adp_eval_ctx ctx;
    adp_make_ctx(&P->s, in, &ctx);
    const int N = in->N, K = s->samples, M = in->n_extra, KT = K + M;
    const int rows = N + 1;
    const int hold = adp_hold_steps(in->dt, N, s->control_period);
    double vlo, vhi, wlo, whi;
    adp_window(P, in, &vlo, &vhi, &wlo, &whi);
    const double seed_v = P->has_cmd ? P->cmd_v : in->v0;
    const double seed_w = P->has_cmd ? P->cmd_w : in->w0;
    if (in->noise != NULL) {
        memcpy(P->noise, in->noise, (size_t)KT * rows * 2 * sizeof(double));
    } else {
        for (int k = 0; k < KT; k++) {
            double *z = P->noise + (long)k * rows * 2;
            if (k < K) {
                z[0] = adp_rng_uniform(&P->rng);
                z[1] = adp_rng_uniform(&P->rng);
            } else {
                z[0] = z[1] = 0.0;
            }
            adp_zig_fill(&P->rng, &P->zig, z + 2, (long)rows * 2 - 2);
        }
    }
    for (int k = 0; k < KT; k++) {
        const double *z = P->noise + (long)k * rows * 2;
        double bv, bw, sv, sw;
        if (k >= K) {
            const double *e = in->extra + (long)(k - K) * 4;
            bv = e[0];
            bw = e[1];
            sv = e[2];
            sw = e[3];
        } else if (k % s->seed_every == 0) {
            bv = seed_v;
            bw = seed_w;
            sv = s->sigma_v;
            sw = s->sigma_w;
        } else {
            bv = vlo + z[0] * (vhi - vlo);
            bw = wlo + z[1] * (whi - wlo);
            sv = s->sigma_v;
            sw = s->sigma_w;
        }
        double *u = P->ctrl + (long)k * N * 2;
        for (int i = 0; i < N; i++) {
            u[2 * i] = adp_clamp(bv + sv * z[2 * (i + 1)], l->v_min, in->v_max);
            u[2 * i + 1] = adp_clamp(bw + sw * z[2 * (i + 1) + 1], -l->w_max, l->w_max);
        }
        adp_apply_hold(u, hold); /* the robot holds the first command for a control period */
    }
    adp_eval_all(P, &ctx, KT, out);
    out->n_samples = KT;
    int nf = 0;
    for (int k = 0; k < KT; k++) {
        if (P->collided[k]) P->cost[k] = INFINITY;
        else P->order[nf++] = k;
    }
    out->n_feasible = nf;
    /* partial selection sort of the top_k feasible samples by (cost, index) */
    const int top = nf < s->top_k ? nf : s->top_k;
    for (int a = 0; a < top; a++) {
        int m = a;
        for (int b = a + 1; b < nf; b++) {
            double cb = P->cost[P->order[b]], cm = P->cost[P->order[m]];
            if (cb < cm || (cb == cm && P->order[b] < P->order[m])) m = b;
        }
        int t = P->order[a];
        P->order[a] = P->order[m];
        P->order[m] = t;
    }
    if (top == 0) {
        out->v = out->w = 0.0;
        out->best = -1;
        adp_stop_trajectory(P, &ctx, out);
        out->best_collides = 1;
    } else {
        const double jmin = P->cost[P->order[0]];
        double sw = 0.0, av = 0.0, aw = 0.0;
        for (int a = 0; a < top; a++) {
            int k = P->order[a];
            double f = (double)(s->top_k - a) / s->top_k;
            double wt = exp(-(P->cost[k] - jmin) / s->avg_lambda) * f * f;
            sw += wt;
            av += wt * P->ctrl[(long)k * N * 2];
            aw += wt * P->ctrl[(long)k * N * 2 + 1];
        }
        out->v = av / sw;
        out->w = aw / sw;
        out->best = P->order[0];
        memcpy(P->best_traj, P->traj + (long)out->best * rows * ADP_TRAJ_COLS,
               (size_t)rows * ADP_TRAJ_COLS * sizeof(double));
    }
    P->cmd_v = out->v;
    P->cmd_w = out->w;
    P->has_cmd = 1;
    return 0;
}
