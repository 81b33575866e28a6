/* Unicycle rollout (see rollout.h). */
#include "rollout.h"
#include <math.h>

int adp_rollout(const adp_limits *lim, double v_max, double v0, double w0, const double *u,
                const double *dt, int N, double *traj) {
    adp_pose p = {0.0, 0.0, 0.0, v0, w0, 1.0, 0.0};
    adp_pose_store(&p, traj);
    for (int i = 0; i < N; i++) {
        adp_step(lim, v_max, &p, u[2 * i], u[2 * i + 1], dt[i]);
        adp_pose_store(&p, traj + (long)(i + 1) * ADP_TRAJ_COLS);
    }
    return N;
}
