/* Sample scoring (see costs.h).  One pass per sample integrates the model, walks the check
 * poses between knots and accumulates the critics, so a sample touches memory once. */
#include "costs.h"
#include <math.h>

static inline double costmap_value(const adp_eval_ctx *ctx, double d) {
    if (d <= ctx->r_inscribed) return 1.0;
    if (d > ctx->cs->inflation_radius) return 0.0;
    return exp(-ctx->cs->cost_scaling * (d - ctx->r_inscribed));
}

int adp_eval_sample(const adp_eval_ctx *ctx, const double *u, double *traj, double *critics,
                    double *t_hit, long *checks) {
    const adp_grid *g = ctx->grid;
    const adp_cost_settings *cs = ctx->cs;
    const int N = ctx->N;
    adp_pose p = {0.0, 0.0, 0.0, ctx->v0, ctx->w0, 1.0, 0.0};
    adp_pose_store(&p, traj);
    int collided = 0;
    long nchecks = 0, nposes = 0;
    double dmin = ADP_FAR, free_sum = 0.0, cm_sum = 0.0, ang = 0.0, smooth = 0.0;
    double pv = ctx->prev_v, pw = ctx->prev_w;
    double t = 0.0, hit = ctx->T;
    for (int i = 0; i < N; i++) {
        const double h = ctx->dt[i], uv = u[2 * i], uw = u[2 * i + 1];
        smooth += (uv - pv) * (uv - pv) + (uw - pw) * (uw - pw);
        pv = uv;
        pw = uw;
        const adp_pose q = p; /* start of the step */
        adp_step(ctx->lim, ctx->v_max, &p, uv, uw, h);
        adp_pose_store(&p, traj + (long)(i + 1) * ADP_TRAJ_COLS);
        ang += fabs(p.w) * h;
        const double dx = p.x - q.x, dy = p.y - q.y, dyaw = p.yaw - q.yaw;
        int n = cs->checks_per_step;
        if (cs->max_check_spacing > 0.0) {
            double L = sqrt(dx * dx + dy * dy) + ctx->half_diag * fabs(dyaw);
            double m = ceil(L / cs->max_check_spacing);
            if (m > n) n = m > 4096.0 ? 4096 : (int)m;
        }
        for (int k = 1; k <= n; k++) {
            double x, y, c, s;
            if (k == n) {
                x = p.x;
                y = p.y;
                c = p.c;
                s = p.s;
            } else {
                double f = (double)k / n, sd, cd;
                x = q.x + f * dx;
                y = q.y + f * dy;
                adp_sincos(f * dyaw, &sd, &cd);
                c = q.c * cd - q.s * sd;
                s = q.s * cd + q.c * sd;
            }
            double d = adp_grid_dist(g, x, y);
            if (d < dmin) dmin = d;
            free_sum += cs->free_cap - (d < cs->free_cap ? d : cs->free_cap);
            if (ctx->want_costmap) cm_sum += costmap_value(ctx, d);
            nposes++;
            if (!collided) {
                nchecks++;
                collided = adp_grid_box_collides(g, &ctx->box, x, y, c, s, d);
                if (collided) hit = t + h * k / n;
            }
        }
        t += h;
    }
    const double ex = ctx->gx - p.x, ey = ctx->gy - p.y;
    critics[ADP_C_GOAL] = sqrt(ex * ex + ey * ey);
    critics[ADP_C_HEADING] = fabs(remainder(atan2(ey, ex) - p.yaw, 2.0 * ADP_PI));
    critics[ADP_C_OBSTACLE] = dmin < cs->clearance_cap ? cs->clearance_cap - dmin : 0.0;
    critics[ADP_C_ANGULAR] = ang / ctx->T;
    critics[ADP_C_SMOOTH] = smooth;
    critics[ADP_C_FREE] = free_sum / nposes;
    critics[ADP_C_COSTMAP] = cm_sum / nposes;
    *t_hit = hit;
    *checks += nchecks;
    return collided;
}

void adp_normalise(const double *critics, const unsigned char *collided, int K,
                   const adp_weights *w, double *cost) {
    int any_free = 0;
    for (int k = 0; k < K; k++) any_free |= !collided[k];
    for (int k = 0; k < K; k++) cost[k] = 0.0;
    for (int c = 0; c < ADP_N_CRITICS; c++) {
        if (w->w[c] == 0.0) continue;
        double lo = INFINITY, hi = -INFINITY;
        for (int k = 0; k < K; k++) {
            if (any_free && collided[k]) continue;
            double v = critics[(long)k * ADP_N_CRITICS + c];
            if (v < lo) lo = v;
            if (v > hi) hi = v;
        }
        if (!(hi - lo > 1e-12)) continue;
        const double scale = w->w[c] / (hi - lo);
        for (int k = 0; k < K; k++) cost[k] += (critics[(long)k * ADP_N_CRITICS + c] - lo) * scale;
    }
}
