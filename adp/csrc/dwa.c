/* DWA: an nv x nw grid of constant (v, w) commands over the dynamic window, each rolled out
 * over the schedule; colliding commands are infeasible; the lowest normalised cost wins. */
#include "planners_internal.h"
#include <math.h>
#include <string.h>

static double grid_value(double lo, double hi, int a, int n) {
    return n == 1 ? 0.5 * (lo + hi) : lo + (hi - lo) * a / (n - 1);
}

int adp_plan_dwa(adp_planner *P, const adp_plan_in *in, adp_plan_out *out) {
    adp_eval_ctx ctx;
    adp_make_ctx(&P->s, in, &ctx);
    const int N = in->N, nv = P->s.nv, nw = P->s.nw, K = nv * nw;
    double vlo, vhi, wlo, whi;
    adp_window(P, in, &vlo, &vhi, &wlo, &whi);
    for (int a = 0; a < nv; a++) {
        double v = grid_value(vlo, vhi, a, nv);
        for (int b = 0; b < nw; b++) {
            double w = grid_value(wlo, whi, b, nw);
            double *u = P->ctrl + (long)(a * nw + b) * N * 2;
            for (int i = 0; i < N; i++) {
                u[2 * i] = v;
                u[2 * i + 1] = w;
            }
        }
    }
    adp_eval_all(P, &ctx, K, out);
    out->n_samples = K;
    int best = -1;
    for (int k = 0; k < K; k++) {
        if (P->collided[k]) {
            P->cost[k] = INFINITY;
            continue;
        }
        out->n_feasible++;
        if (best < 0 || P->cost[k] < P->cost[best]) best = k;
    }
    out->best = best;
    if (best >= 0) {
        out->v = P->ctrl[(long)best * N * 2];
        out->w = P->ctrl[(long)best * N * 2 + 1];
        memcpy(P->best_traj, P->traj + (long)best * (N + 1) * ADP_TRAJ_COLS,
               (size_t)(N + 1) * ADP_TRAJ_COLS * sizeof(double));
    } else {
        adp_stop_trajectory(P, &ctx, out);
        out->best_collides = 1;
    }
    P->cmd_v = out->v;
    P->cmd_w = out->w;
    P->has_cmd = 1;
    return 0;
}
