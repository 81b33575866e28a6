/* Planner objects and the machinery the four planners share: creation, the ziggurat normal
 * generator, the dynamic window, scoring of a batch of samples, Savitzky-Golay smoothing, and
 * the plan() dispatch with its counters. */
#include "planners_internal.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Ziggurat tables for the standard normal (Marsaglia and Tsang 2000, 128 layers), computed
 * per planner so that there is no shared mutable state. */
static void zig_init(adp_zig *z) {
    z->has_spare = 0;
    const double m1 = 2147483648.0;
    double dn = 3.442619855899, tn = dn;
    const double vn = 9.91256303526217e-3;
    double q = vn / exp(-0.5 * dn * dn);
    z->kn[0] = (uint32_t)((dn / q) * m1);
    z->kn[1] = 0;
    z->wn[0] = q / m1;
    z->wn[127] = dn / m1;
    z->fn[0] = 1.0;
    z->fn[127] = exp(-0.5 * dn * dn);
    for (int i = 126; i >= 1; i--) {
        dn = sqrt(-2.0 * log(vn / dn + exp(-0.5 * dn * dn)));
        z->kn[i + 1] = (uint32_t)((dn / tn) * m1);
        tn = dn;
        z->fn[i] = exp(-0.5 * dn * dn);
        z->wn[i] = dn / m1;
    }
}

double adp_uniform_open(adp_rng *r) {
    return ((double)(adp_rng_next(r) >> 11) + 0.5) * 0x1.0p-53;
}

double adp_zig_normal_slow(adp_rng *r, adp_zig *z, int32_t hz) {
    const double R = 3.442619855899;
    for (;;) {
        const uint32_t iz = (uint32_t)hz & 127u;
        const double x = hz * z->wn[iz];
        if (adp_zig_inside(z, hz)) return x;
        if (iz == 0) { /* the tail beyond R */
            double xx, y;
            do {
                xx = -log(adp_uniform_open(r)) / R;
                y = -log(adp_uniform_open(r));
            } while (y + y < xx * xx);
            return hz > 0 ? R + xx : -R - xx;
        }
        if (z->fn[iz] + adp_rng_uniform(r) * (z->fn[iz - 1] - z->fn[iz]) < exp(-0.5 * x * x))
            return x;
        hz = (int32_t)adp_zig_bits(r, z);
    }
}

void adp_zig_fill(adp_rng *r, adp_zig *z, double *out, long n) {
    adp_rng lr = *r;
    uint64_t spare = z->spare;
    int has = z->has_spare;
    for (long j = 0; j < n; j++) {
        const int32_t hz = (int32_t)adp_bits32(&lr, &spare, &has);
        if (adp_zig_inside(z, hz)) {
            out[j] = hz * z->wn[(uint32_t)hz & 127u];
            continue;
        }
        *r = lr;
        z->spare = spare;
        z->has_spare = has;
        out[j] = adp_zig_normal_slow(r, z, hz);
        lr = *r;
        spare = z->spare;
        has = z->has_spare;
    }
    *r = lr;
    z->spare = spare;
    z->has_spare = has;
}

adp_planner *adp_planner_new(adp_planner_kind kind, const adp_planner_settings *s, uint64_t seed,
                             adp_err *err) {
    adp_planner *P = calloc(1, sizeof *P);
    if (P == NULL) {
        adp_fail(err, "out of memory for a planner");
        return NULL;
    }
    P->kind = kind;
    P->s = *s;
    if (kind == ADP_DWA) P->cap = s->nv * s->nw;
    else P->cap = s->samples + (kind == ADP_DDP ? s->max_extra : 0);
    size_t cap = (size_t)P->cap, steps = ADP_MAX_STEPS;
    P->ctrl = malloc(cap * steps * 2 * sizeof(double));
    P->traj = malloc(cap * (steps + 1) * ADP_TRAJ_COLS * sizeof(double));
    P->critics = malloc(cap * ADP_N_CRITICS * sizeof(double));
    P->cost = malloc(cap * sizeof(double));
    P->noise = malloc(cap * (steps + 1) * 4 * sizeof(double));
    P->work = malloc(cap * sizeof(double));
    P->t_hit = malloc(cap * sizeof(double));
    P->collided = malloc(cap);
    P->order = malloc(cap * sizeof(int));
    if (!P->ctrl || !P->traj || !P->critics || !P->cost || !P->noise || !P->work || !P->t_hit || !P->collided ||
        !P->order) {
        adp_fail(err, "out of memory for %d samples", (int)cap);
        adp_planner_free(P);
        return NULL;
    }
    zig_init(&P->zig);
    adp_planner_reset(P, seed);
    return P;
}

void adp_planner_free(adp_planner *P) {
    if (P == NULL) return;
    free(P->ctrl);
    free(P->traj);
    free(P->critics);
    free(P->cost);
    free(P->noise);
    free(P->work);
    free(P->t_hit);
    free(P->collided);
    free(P->order);
    free(P);
}

void adp_planner_reset(adp_planner *P, uint64_t seed) {
    adp_rng_seed(&P->rng, seed);
    P->zig.has_spare = 0;
    P->has_U = 0;
    P->U_N = 0;
    P->has_cmd = 0;
    P->cmd_v = P->cmd_w = 0.0;
    P->last_K = P->last_N = 0;
}

int adp_planner_n_samples(const adp_planner *P, int n_extra) {
    if (P->kind == ADP_DWA) return P->s.nv * P->s.nw;
    return P->s.samples + (P->kind == ADP_DDP ? n_extra : 0);
}

void adp_planner_noise_shape(const adp_planner *P, int N, int *rows, int *cols) {
    switch (P->kind) {
    case ADP_MPPI: *rows = N; *cols = 2; break;
    case ADP_LOG_MPPI: *rows = N; *cols = 4; break;
    case ADP_DDP: *rows = N + 1; *cols = 2; break;
    default: *rows = 0; *cols = 0; break;
    }
}

void adp_make_ctx(const adp_planner_settings *s, const adp_plan_in *in, adp_eval_ctx *ctx) {
    ctx->grid = in->grid;
    ctx->lim = &s->lim;
    ctx->cs = &s->cost;
    ctx->box = adp_box_make(0.5 * s->fp_length + s->fp_inflation, 0.5 * s->fp_width + s->fp_inflation);
    ctx->half_diag = ctx->box.half_diag;
    ctx->r_inscribed = ctx->box.hx < ctx->box.hy ? ctx->box.hx : ctx->box.hy;
    ctx->v_max = in->v_max;
    ctx->v0 = in->v0;
    ctx->w0 = in->w0;
    ctx->dt = in->dt;
    ctx->N = in->N;
    double T = 0.0;
    for (int i = 0; i < in->N; i++) T += in->dt[i];
    ctx->T = T;
    ctx->gx = in->gx;
    ctx->gy = in->gy;
    ctx->prev_v = in->prev_v;
    ctx->prev_w = in->prev_w;
    ctx->want_costmap = s->weights.w[ADP_C_COSTMAP] != 0.0;
}

void adp_window(const adp_planner *P, const adp_plan_in *in, double *vlo, double *vhi,
                double *wlo, double *whi) {
    const adp_limits *l = &P->s.lim;
    const double h = P->s.window_dt;
    *vlo = fmax(l->v_min, in->v0 - l->acc_v * h);
    *vhi = fmin(in->v_max, in->v0 + l->acc_v * h);
    if (*vlo > *vhi) *vlo = *vhi = adp_clamp(in->v0, l->v_min, in->v_max);
    *wlo = fmax(-l->w_max, in->w0 - l->acc_w * h);
    *whi = fmin(l->w_max, in->w0 + l->acc_w * h);
    if (*wlo > *whi) *wlo = *whi = adp_clamp(in->w0, -l->w_max, l->w_max);
}

void adp_eval_block(adp_planner *P, const adp_eval_ctx *ctx, int k0, int nk, int keep_traj,
                    long *checks) {
    const int N = ctx->N;
    if (nk == 4) {
        const double *u[4];
        double *traj[4], *crit[4];
        for (int l = 0; l < 4; l++) {
            u[l] = P->ctrl + (long)(k0 + l) * N * 2;
            traj[l] = P->traj + (long)(k0 + l) * (N + 1) * ADP_TRAJ_COLS;
            crit[l] = P->critics + (long)(k0 + l) * ADP_N_CRITICS;
        }
        adp_eval_sample4(ctx, u, keep_traj ? traj : NULL, crit, P->t_hit + k0, P->collided + k0,
                         checks);
        return;
    }
    for (int k = k0; k < k0 + nk; k++)
        P->collided[k] = (unsigned char)adp_eval_sample(
            ctx, P->ctrl + (long)k * N * 2,
            keep_traj ? P->traj + (long)k * (N + 1) * ADP_TRAJ_COLS : NULL,
            P->critics + (long)k * ADP_N_CRITICS, P->t_hit + k, checks);
}

void adp_eval_all(adp_planner *P, const adp_eval_ctx *ctx, int K, adp_plan_out *out) {
    long checks = 0;
    for (int k0 = 0; k0 < K; k0 += 4)
        adp_eval_block(P, ctx, k0, K - k0 < 4 ? K - k0 : 4, 1, &checks);
    adp_normalise(P->critics, P->collided, K, &P->s.weights, P->cost);
    out->rollout_steps += (long)K * ctx->N;
    out->collision_checks += checks;
}

void adp_stop_trajectory(adp_planner *P, const adp_eval_ctx *ctx, adp_plan_out *out) {
    double u[2 * ADP_MAX_STEPS] = {0};
    double crit[ADP_N_CRITICS], hit;
    out->best_collides =
        adp_eval_sample(ctx, u, P->best_traj, crit, &hit, &out->collision_checks);
    out->rollout_steps += ctx->N;
}

int adp_hold_steps(const double *dt, int N, double period) {
    int h = 1;
    double t = dt[0];
    while (h < N && t < period - 1e-12) t += dt[h++];
    return h;
}

void adp_apply_hold(double *u, int hold) {
    for (int i = 1; i < hold; i++) {
        u[2 * i] = u[0];
        u[2 * i + 1] = u[1];
    }
}

/* Solve the small system A x = b (n <= 8) by Gaussian elimination with partial pivoting;
 * A is n x n row-major, b holds two right-hand sides (n x 2). */
static void solve_small(double *A, double *b, int n) {
    for (int c = 0; c < n; c++) {
        int piv = c;
        for (int r = c + 1; r < n; r++)
            if (fabs(A[r * n + c]) > fabs(A[piv * n + c])) piv = r;
        if (piv != c) {
            for (int j = 0; j < n; j++) {
                double t = A[c * n + j];
                A[c * n + j] = A[piv * n + j];
                A[piv * n + j] = t;
            }
            for (int j = 0; j < 2; j++) {
                double t = b[c * 2 + j];
                b[c * 2 + j] = b[piv * 2 + j];
                b[piv * 2 + j] = t;
            }
        }
        for (int r = c + 1; r < n; r++) {
            double f = A[r * n + c] / A[c * n + c];
            for (int j = c; j < n; j++) A[r * n + j] -= f * A[c * n + j];
            for (int j = 0; j < 2; j++) b[r * 2 + j] -= f * b[c * 2 + j];
        }
    }
    for (int c = n - 1; c >= 0; c--) {
        for (int j = 0; j < 2; j++) {
            double acc = b[c * 2 + j];
            for (int k = c + 1; k < n; k++) acc -= A[c * n + k] * b[k * 2 + j];
            b[c * 2 + j] = acc / A[c * n + c];
        }
    }
}

void adp_savgol(double *U, int N, int window, int order) {
    if (window > N) window = (N % 2 == 1) ? N : N - 1;
    if (window < 3) return;
    if (order > window - 1) order = window - 1;
    if (order > 7) order = 7;
    const int h = window / 2, m = order + 1;
    double out[2 * ADP_MAX_STEPS];
    for (int i = 0; i < N; i++) {
        /* the window centred on i, shifted inside [0, N-1] near the ends */
        int lo = i - h;
        if (lo < 0) lo = 0;
        if (lo + window > N) lo = N - window;
        double A[64] = {0}, b[16] = {0};
        for (int j = lo; j < lo + window; j++) {
            double t = (double)(j - i), pw[16];
            pw[0] = 1.0;
            for (int a = 1; a < 2 * m - 1; a++) pw[a] = pw[a - 1] * t;
            for (int a = 0; a < m; a++) {
                for (int c = 0; c < m; c++) A[a * m + c] += pw[a + c];
                b[a * 2] += pw[a] * U[2 * j];
                b[a * 2 + 1] += pw[a] * U[2 * j + 1];
            }
        }
        solve_small(A, b, m);
        out[2 * i] = b[0]; /* the fitted polynomial at t = 0 */
        out[2 * i + 1] = b[1];
    }
    memcpy(U, out, (size_t)N * 2 * sizeof(double));
}

double adp_plan_reach(const adp_planner *P, const double *dt, int N, double v0, double v_max) {
    const adp_planner_settings *s = &P->s;
    double T = 0.0;
    for (int i = 0; i < N; i++) T += dt[i];
    const double vb = fmax(fabs(v0), fmax(fabs(v_max), fabs(s->lim.v_min)));
    const adp_box box =
        adp_box_make(0.5 * s->fp_length + s->fp_inflation, 0.5 * s->fp_width + s->fp_inflation);
    /* the relative margin covers the rounding of the sums along a rollout */
    return vb * T * (1.0 + 1e-9) + box.half_diag + 1e-9;
}

int adp_planner_plan(adp_planner *P, const adp_plan_in *in, adp_plan_out *out, adp_err *err) {
    memset(out, 0, sizeof *out);
    out->best = -1;
    if (in->N < 1 || in->N > ADP_MAX_STEPS)
        return adp_fail(err, "N must be in 1..%d, got %d", ADP_MAX_STEPS, in->N);
    if (adp_planner_n_samples(P, in->n_extra) > P->cap)
        return adp_fail(err, "%d extra samples exceed max_extra = %d", in->n_extra,
                        P->s.max_extra);
    long t0 = adp_now_ns();
    int rc;
    switch (P->kind) {
    case ADP_DWA: rc = adp_plan_dwa(P, in, out); break;
    case ADP_MPPI:
    case ADP_LOG_MPPI: rc = adp_plan_mppi(P, in, out); break;
    case ADP_DDP: rc = adp_plan_ddp(P, in, out); break;
    default: return adp_fail(err, "unknown planner kind %d", (int)P->kind);
    }
    out->ns = adp_now_ns() - t0;
    P->last_N = in->N;
    P->last_K = out->n_samples;
    return rc;
}
