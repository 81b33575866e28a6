/* Dynamics schedules (REFERENCE "Dynamics schedules").  Knot times t_i are computed first and
 * the intervals taken as differences, so that the intervals sum to T up to rounding. */
#include "schedules.h"
#include <math.h>

static int check_T_N(double T, int N, adp_err *err) {
    if (!(isfinite(T) && T > 0.0)) return adp_fail(err, "T must be finite and > 0, got %g", T);
    if (N < 1 || N > ADP_MAX_STEPS)
        return adp_fail(err, "N must be in 1..%d, got %d", ADP_MAX_STEPS, N);
    return 0;
}

static int check_p(double p, adp_err *err) {
    if (!(isfinite(p) && p > 0.0)) return adp_fail(err, "p must be finite and > 0, got %g", p);
    return 0;
}

int adp_sched_uniform(double T, int N, double *dt, adp_err *err) {
    if (check_T_N(T, N, err) < 0) return -1;
    for (int i = 0; i < N; i++) dt[i] = T / N;
    return adp_sched_check(dt, N, err);
}

/* t_i = alpha*(i/N)*T + (1-alpha)*(i/N)^p*T; DDP is alpha = 0. */
static void blended(double T, int N, double p, double alpha, double *dt) {
    double prev = 0.0;
    for (int i = 1; i <= N; i++) {
        double s = (double)i / N;
        double t = (i == N) ? T : alpha * s * T + (1.0 - alpha) * pow(s, p) * T;
        dt[i - 1] = t - prev;
        prev = t;
    }
}

int adp_sched_ddp(double T, int N, double p, double *dt, adp_err *err) {
    if (check_T_N(T, N, err) < 0 || check_p(p, err) < 0) return -1;
    blended(T, N, p, 0.0, dt);
    return adp_sched_check(dt, N, err);
}

int adp_sched_adp_decremental(double T, int N, double p, double alpha, double *dt, adp_err *err) {
    if (check_T_N(T, N, err) < 0 || check_p(p, err) < 0) return -1;
    if (!(alpha >= 0.0 && alpha <= 1.0))
        return adp_fail(err, "alpha must be in [0, 1], got %g", alpha);
    blended(T, N, p, alpha, dt);
    return adp_sched_check(dt, N, err);
}

int adp_sched_adp_incremental(double T, int N, double p, double alpha, double *dt, adp_err *err) {
    if (adp_sched_adp_decremental(T, N, p, alpha, dt, err) < 0) return -1;
    for (int i = 0, j = N - 1; i < j; i++, j--) {
        double tmp = dt[i];
        dt[i] = dt[j];
        dt[j] = tmp;
    }
    return 0;
}

int adp_sched_check(const double *dt, long N, adp_err *err) {
    if (N < 1 || N > ADP_MAX_STEPS)
        return adp_fail(err, "N (number of dt values) must be in 1..%d, got %ld", ADP_MAX_STEPS, N);
    for (long i = 0; i < N; i++) {
        if (!(dt[i] > 0.0 && dt[i] <= ADP_MAX_DT))
            return adp_fail(err, "dt[%ld] must be in (0, %g] s, got %g", i, ADP_MAX_DT, dt[i]);
    }
    return 0;
}
