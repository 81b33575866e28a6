/* Differential-drive (unicycle) rollout over a variable dt sequence.
 *
 * Model (semi-implicit Euler, the fidelity of which the schedule controls): the commanded
 * velocity u_i is clipped to the velocity limits, the velocity moves toward it by at most
 * acc*dt_i, and the pose advances with the new velocity along the old heading:
 *   v_{i+1} = clamp(clamp(u_v,i, v_min, v_max), v_i - acc_v dt_i, v_i + acc_v dt_i)
 *   x_{i+1} = x_i + v_{i+1} cos(yaw_i) dt_i,  y likewise with sin,  yaw_{i+1} = yaw_i + w_{i+1} dt_i
 * Trajectories are (N+1) x 5 rows of (x, y, yaw, v, w) at the knots, starting at the robot
 * (origin, facing +x) with the current velocities. */
#ifndef ADP_ROLLOUT_H
#define ADP_ROLLOUT_H

#include <math.h>

#define ADP_TRAJ_COLS 5

typedef struct {
    double v_max;  /* m/s */
    double v_min;  /* m/s, <= 0 allows reversing */
    double w_max;  /* rad/s, symmetric */
    double acc_v;  /* m/s^2 */
    double acc_w;  /* rad/s^2 */
} adp_limits;

/* u: N x 2 commands (v, w); dt: N intervals; traj: (N+1) x 5 output.  v_max overrides
 * lim->v_max (the per-call maximum speed).  Returns the number of steps integrated (N). */
int adp_rollout(const adp_limits *lim, double v_max, double v0, double w0, const double *u,
                const double *dt, int N, double *traj);

/* The state carried through a rollout; (c, s) = (cos yaw, sin yaw). */
typedef struct {
    double x, y, yaw, v, w, c, s;
} adp_pose;

static inline double adp_clamp(double x, double lo, double hi) {
    return x < lo ? lo : (x > hi ? hi : x);
}

/* The Taylor polynomials of adp_sincos, of x (and x2 = x * x), written once for doubles and
 * for the vectors of the four-sample evaluation (costs.c), which must compute them with the
 * same operations in the same order. */
#define ADP_SIN_SHORT(x, x2)                                                                      \
    ((x) * (1.0 + (x2) * (-1.0 / 6 + (x2) * (1.0 / 120 + (x2) * (-1.0 / 5040 + (x2) * (1.0 / 362880))))))
#define ADP_COS_SHORT(x2)                                                                         \
    (1.0 + (x2) * (-0.5 + (x2) * (1.0 / 24 + (x2) * (-1.0 / 720 + (x2) * (1.0 / 40320               \
        + (x2) * (-1.0 / 3628800))))))
#define ADP_SIN_LONG(x, x2)                                                                       \
    ((x) * (1.0 + (x2) * (-1.0 / 6 + (x2) * (1.0 / 120 + (x2) * (-1.0 / 5040 + (x2) * (1.0 / 362880 \
        + (x2) * (-1.0 / 39916800 + (x2) * (1.0 / 6227020800.0 + (x2) * (-1.0 / 1307674368000.0)))))))))
#define ADP_COS_LONG(x2)                                                                          \
    (1.0 + (x2) * (-0.5 + (x2) * (1.0 / 24 + (x2) * (-1.0 / 720 + (x2) * (1.0 / 40320               \
        + (x2) * (-1.0 / 3628800 + (x2) * (1.0 / 479001600.0 + (x2) * (-1.0 / 87178291200.0        \
        + (x2) * (1.0 / 20922789888000.0)))))))))
/* The polynomials' ranges: |x| <= 0.25 (x2 <= ADP_SINCOS_SHORT) to x^9 / x^10, truncation
 * below 1e-14; |x| <= 1 (x2 <= ADP_SINCOS_LONG) to x^15 / x^16, truncation below 1e-13. */
#define ADP_SINCOS_SHORT 0.0625
#define ADP_SINCOS_LONG 1.0

/* sin and cos of x: a Taylor polynomial for |x| <= 1 (truncation below 1e-13), libm otherwise.
 * The heading's cos/sin are carried along a rollout by rotating with the per-step increment
 * w*dt, which is small (|w dt| <= w_max * dt), so this avoids a libm sincos per step. */
static inline void adp_sincos(double x, double *s, double *c) {
    const double x2 = x * x;
    if (x2 <= ADP_SINCOS_SHORT) { /* the usual step */
        *s = ADP_SIN_SHORT(x, x2);
        *c = ADP_COS_SHORT(x2);
    } else if (x2 <= ADP_SINCOS_LONG) {
        *s = ADP_SIN_LONG(x, x2);
        *c = ADP_COS_LONG(x2);
    } else {
        *s = sin(x);
        *c = cos(x);
    }
}

/* One integration step of the model above with command (uv, uw) over h seconds. */
static inline void adp_step(const adp_limits *lim, double v_max, adp_pose *p, double uv, double uw,
                            double h) {
    double tv = adp_clamp(uv, lim->v_min, v_max);
    double tw = adp_clamp(uw, -lim->w_max, lim->w_max);
    p->v = adp_clamp(tv, p->v - lim->acc_v * h, p->v + lim->acc_v * h);
    p->w = adp_clamp(tw, p->w - lim->acc_w * h, p->w + lim->acc_w * h);
    p->x += p->v * p->c * h;
    p->y += p->v * p->s * h;
    double dyaw = p->w * h, sd, cd;
    p->yaw += dyaw;
    adp_sincos(dyaw, &sd, &cd);
    double nc = p->c * cd - p->s * sd;
    p->s = p->s * cd + p->c * sd;
    p->c = nc;
}

static inline void adp_pose_store(const adp_pose *p, double *row) {
    row[0] = p->x;
    row[1] = p->y;
    row[2] = p->yaw;
    row[3] = p->v;
    row[4] = p->w;
}

#endif
