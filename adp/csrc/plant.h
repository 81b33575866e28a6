/* The BARN Jackal as a plant: its diff-drive controller and its tyres on flat ground.
 *
 * The simulated BARN robot (Gazebo classic, ODE at 1 ms) has velocity-controlled wheels that
 * follow the controller's rate-limited command at once, and a chassis that moves only through
 * tyre-ground friction.  This file integrates that in the chassis frame at a fixed substep:
 *
 *   controller  target = the last command, or a stop once it is older than cmd_timeout; the
 *               output (v, w) approaches the target clipped to max_v, max_w, no faster than
 *               max_acc_v, max_acc_w (the order of ros_controllers' speed limiter: acceleration,
 *               then velocity);
 *   wheels      surface speed along the chassis x axis: left v - w * half_sep, right
 *               v + w * half_sep (half_sep = multiplier * track / 2, as the controller sets them);
 *   tyres       each of the four contact points slides at the chassis point velocity minus the
 *               wheel's surface velocity; its friction force opposes that slip with magnitude
 *               mu * N_i, a friction circle (longitudinal and lateral demand share one limit),
 *               regularised linearly below slip_speed so that stiction is a stiff damper;
 *   chassis     planar rigid body: m (dv/dt + w x v) = sum F, I dw/dt = sum r x F, about the
 *               centre of mass, which sits com_x ahead of the base origin.
 *
 * Numeric core only: no Python.h.  The state is plain data, so a step is reproducible. */
#ifndef ADP_PLANT_H
#define ADP_PLANT_H

/* Layout of the parameter vector (doubles), in this order. */
enum {
    ADP_PL_MASS = 0,    /* kg */
    ADP_PL_INERTIA,     /* kg m^2 about the vertical axis through the centre of mass */
    ADP_PL_MU,          /* tyre-ground friction coefficient */
    ADP_PL_GRAVITY,     /* m/s^2 */
    ADP_PL_SLIP_SPEED,  /* m/s: below this slip the force grows linearly */
    ADP_PL_SUBSTEP,     /* s: largest integration step */
    ADP_PL_COM_X,       /* m: centre of mass ahead of the base origin */
    ADP_PL_HALF_SEP,    /* m: multiplier * track / 2 */
    ADP_PL_MAX_V,       /* controller limits: m/s, rad/s, m/s^2, rad/s^2 */
    ADP_PL_MAX_W,
    ADP_PL_MAX_ACC_V,
    ADP_PL_MAX_ACC_W,
    ADP_PL_CMD_TIMEOUT, /* s */
    ADP_PL_WHEEL_X,     /* 4 values: contact points relative to the base origin (FL, FR, RL, RR) */
    ADP_PL_WHEEL_Y = ADP_PL_WHEEL_X + 4,
    ADP_PL_LOAD = ADP_PL_WHEEL_Y + 4, /* 4 values: each wheel's share of the weight (sum 1) */
    ADP_PL_NPARAMS = ADP_PL_LOAD + 4
};

/* Layout of the state vector (doubles). */
enum {
    ADP_PS_VX = 0, /* centre-of-mass velocity in the chassis frame (m/s) */
    ADP_PS_VY,
    ADP_PS_WZ,     /* yaw rate (rad/s) */
    ADP_PS_OUT_V,  /* controller output (m/s, rad/s): what the wheels are turning at */
    ADP_PS_OUT_W,
    ADP_PS_TGT_V,  /* last command, clipped to the speed limits */
    ADP_PS_TGT_W,
    ADP_PS_AGE,    /* s since that command; a large value before the first */
    ADP_PS_NSTATE
};

/* Results of one advance (doubles). */
enum {
    ADP_PO_DX = 0, /* displacement of the base origin in the chassis frame at the start (m) */
    ADP_PO_DY,
    ADP_PO_DYAW,   /* heading change (rad) */
    ADP_PO_SLIP,   /* largest contact slip speed met during the advance (m/s) */
    ADP_PO_MEAN_V, /* the controller's output (what the wheels turn at), averaged over the */
    ADP_PO_MEAN_W, /* advance: what wheel odometry integrates */
    ADP_PO_NOUT
};

/* Check a parameter vector; 0 if usable, else the index of the first bad entry + 1. */
int adp_plant_check(const double *params);

/* Advance the plant by `duration` seconds (> 0) in equal substeps no longer than SUBSTEP (nor
 * than the stable bound, which assumes the loads balance about the centre of mass, as the
 * static shares do).  When cmd_at >= 0, the command (cmd_v, cmd_w) arrives cmd_at seconds into
 * the advance: it takes effect from the first substep that starts at or after it, or, when no
 * substep starts after it, becomes the target at the end (its age then counted from cmd_at);
 * cmd_at >= duration means never in this advance.  Writes ADP_PO_NOUT values to out.  Returns
 * the number of substeps, or -1 (nothing done) if more than ADP_PL_MAX_SUBSTEPS would be
 * needed. */
#define ADP_PL_MAX_SUBSTEPS 10000000
int adp_plant_advance(const double *params, double *state, double duration, double cmd_at,
                      double cmd_v, double cmd_w, double *out);

#endif
