/* Sample scoring (see costs.h).  One pass per sample integrates the model, walks the check
 * poses between knots and accumulates the critics, so a sample touches memory once. */
#include "costs.h"
#include "lanes.h"
#include <math.h>
#include <stddef.h>

static inline double costmap_value(const adp_eval_ctx *ctx, double d) {
    if (d <= ctx->r_inscribed) return 1.0;
    if (d > ctx->cs->inflation_radius) return 0.0;
    return exp(-ctx->cs->cost_scaling * (d - ctx->r_inscribed));
}

/* The critics of a sample from its last knot and its sums over the check poses. */
static void finish_critics(const adp_eval_ctx *ctx, double x, double y, double yaw, double dmin,
                           double ang, double smooth, double free_sum, double cm_sum, long nposes,
                           double *critics) {
    const adp_cost_settings *cs = ctx->cs;
    const double ex = ctx->gx - x, ey = ctx->gy - y;
    critics[ADP_C_GOAL] = sqrt(ex * ex + ey * ey);
    critics[ADP_C_HEADING] = fabs(remainder(atan2(ey, ex) - yaw, 2.0 * ADP_PI));
    critics[ADP_C_OBSTACLE] = dmin < cs->clearance_cap ? cs->clearance_cap - dmin : 0.0;
    critics[ADP_C_ANGULAR] = ang / ctx->T;
    critics[ADP_C_SMOOTH] = smooth;
    critics[ADP_C_FREE] = free_sum / nposes;
    critics[ADP_C_COSTMAP] = cm_sum / nposes;
}

int adp_eval_sample(const adp_eval_ctx *ctx, const double *u, double *traj, double *critics,
                    double *t_hit, long *checks) {
    const adp_grid *g = ctx->grid;
    const adp_cost_settings *cs = ctx->cs;
    const int N = ctx->N;
    adp_pose p = {0.0, 0.0, 0.0, ctx->v0, ctx->w0, 1.0, 0.0};
    if (traj) adp_pose_store(&p, traj);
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
        if (traj) adp_pose_store(&p, traj + (long)(i + 1) * ADP_TRAJ_COLS);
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
    finish_critics(ctx, p.x, p.y, p.yaw, dmin, ang, smooth, free_sum, cm_sum, nposes, critics);
    *t_hit = hit;
    *checks += nchecks;
    return collided;
}

/* ---- four samples in lockstep ------------------------------------------------------------
 * adp_eval_sample's arithmetic on vectors of four doubles, one sample per lane, in the same
 * operations and order (lanes.h).  The distance lookups, the footprint checks and the critics
 * stay per lane, in scalar code. */
#ifdef ADP_LANES
/* adp_sincos of each lane */
static inline __attribute__((always_inline)) void sincos4(const v4d *xp, v4d *s, v4d *c) {
    const v4d x = *xp, x2 = x * x;
    const v4m short_ = x2 <= ADP_SINCOS_SHORT;
    if (ALL4(short_)) {
        *s = ADP_SIN_SHORT(x, x2);
        *c = ADP_COS_SHORT(x2);
        return;
    }
    *s = SEL(short_, ADP_SIN_SHORT(x, x2), ADP_SIN_LONG(x, x2));
    *c = SEL(short_, ADP_COS_SHORT(x2), ADP_COS_LONG(x2));
    const v4m long_ = x2 <= ADP_SINCOS_LONG;
    if (!ALL4(long_))
        for (int l = 0; l < 4; l++)
            if (!long_[l]) {
                (*s)[l] = sin(x[l]);
                (*c)[l] = cos(x[l]);
            }
}

ADP_LANES_TARGET static void eval4(const adp_eval_ctx *ctx, const double *const u[4],
                                   double *const traj[4], double *const critics[4], double *t_hit,
                                   unsigned char *collided, long *checks) {
    const adp_grid *g = ctx->grid;
    const adp_cost_settings *cs = ctx->cs;
    const adp_limits *lim = ctx->lim;
    const int N = ctx->N;
    const double v_min = lim->v_min, v_max = ctx->v_max, w_max = lim->w_max, fc = cs->free_cap;
    v4d X = V4(0.0), Y = V4(0.0), YAW = V4(0.0), V = V4(ctx->v0), W = V4(ctx->w0);
    v4d C = V4(1.0), S = V4(0.0);
    v4d dmin = V4(ADP_FAR), free_sum = V4(0.0), ang = V4(0.0), smooth = V4(0.0);
    v4d pv = V4(ctx->prev_v), pw = V4(ctx->prev_w);
    double cm_sum[4] = {0.0, 0.0, 0.0, 0.0}, hit[4];
    int hit_any[4] = {0, 0, 0, 0};
    long nchecks = 0, nposes = 0;
    const int store = traj != NULL;
    for (int l = 0; l < 4; l++) {
        adp_pose p0 = {0.0, 0.0, 0.0, ctx->v0, ctx->w0, 1.0, 0.0};
        if (store) adp_pose_store(&p0, traj[l]);
        hit[l] = ctx->T;
    }
    double t = 0.0;
    for (int i = 0; i < N; i++) {
        const double h = ctx->dt[i], dv = lim->acc_v * h, dw = lim->acc_w * h;
        const v4d uv = {u[0][2 * i], u[1][2 * i], u[2][2 * i], u[3][2 * i]};
        const v4d uw = {u[0][2 * i + 1], u[1][2 * i + 1], u[2][2 * i + 1], u[3][2 * i + 1]};
        smooth += (uv - pv) * (uv - pv) + (uw - pw) * (uw - pw);
        pv = uv;
        pw = uw;
        /* adp_step */
        const v4d tv = CLAMP4(uv, V4(v_min), V4(v_max));
        const v4d tw = CLAMP4(uw, V4(-w_max), V4(w_max));
        V = CLAMP4(tv, V - dv, V + dv);
        W = CLAMP4(tw, W - dw, W + dw);
        X += V * C * h;
        Y += V * S * h;
        const v4d dyaw = W * h;
        YAW += dyaw;
        v4d sd, cd;
        sincos4(&dyaw, &sd, &cd);
        const v4d nc = C * cd - S * sd;
        S = S * cd + C * sd;
        C = nc;
        const v4d aw = (v4d)((v4m)W & ~(v4m)V4(-0.0)); /* fabs */
        ang += aw * h;
        /* one check per step, at the knot */
        v4d d;
        for (int l = 0; l < 4; l++) {
            if (store) {
                double *row = traj[l] + (long)(i + 1) * ADP_TRAJ_COLS;
                row[0] = X[l];
                row[1] = Y[l];
                row[2] = YAW[l];
                row[3] = V[l];
                row[4] = W[l];
            }
            d[l] = adp_grid_dist(g, X[l], Y[l]);
        }
        dmin = SEL(d < dmin, d, dmin);
        free_sum += fc - SEL(d < fc, d, V4(fc));
        if (ctx->want_costmap)
            for (int l = 0; l < 4; l++) cm_sum[l] += costmap_value(ctx, d[l]);
        nposes++;
        for (int l = 0; l < 4; l++) {
            if (hit_any[l]) continue;
            nchecks++;
            if (adp_grid_box_collides(g, &ctx->box, X[l], Y[l], C[l], S[l], d[l])) {
                hit_any[l] = 1;
                hit[l] = t + h; /* the scalar t + h * k / n with k = n = 1: exactly t + h */
            }
        }
        t += h;
    }
    for (int l = 0; l < 4; l++) {
        finish_critics(ctx, X[l], Y[l], YAW[l], dmin[l], ang[l], smooth[l], free_sum[l], cm_sum[l],
                       nposes, critics[l]);
        t_hit[l] = hit[l];
        collided[l] = (unsigned char)hit_any[l];
    }
    *checks += nchecks;
}

#endif /* ADP_LANES */

void adp_eval_sample4(const adp_eval_ctx *ctx, const double *const u[4], double *const traj[4],
                      double *const critics[4], double *t_hit, unsigned char *collided,
                      long *checks) {
#ifdef ADP_LANES
    if (adp_lanes_available() && ctx->cs->checks_per_step == 1 &&
        !(ctx->cs->max_check_spacing > 0.0)) {
        eval4(ctx, u, traj, critics, t_hit, collided, checks);
        return;
    }
#endif
    for (int l = 0; l < 4; l++)
        collided[l] = (unsigned char)adp_eval_sample(ctx, u[l], traj ? traj[l] : NULL, critics[l],
                                                     t_hit + l, checks);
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
