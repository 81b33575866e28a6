/* Dynamics schedules: the integration intervals dt_1..dt_N of one rollout horizon.
 * uniform, DDP (power law), ADP decremental (blend of uniform and power law), ADP incremental
 * (decremental reversed) and unconstrained (an explicit list, only validated here).
 * Every function returns 0 on success, or -1 with a message naming the bad parameter in err. */
#ifndef ADP_SCHEDULES_H
#define ADP_SCHEDULES_H

#include "core_util.h"

/* Longest accepted interval (s): keeps every rollout finite whatever the schedule. */
#define ADP_MAX_DT 10.0

int adp_sched_uniform(double T, int N, double *dt, adp_err *err);
int adp_sched_ddp(double T, int N, double p, double *dt, adp_err *err);
int adp_sched_adp_decremental(double T, int N, double p, double alpha, double *dt, adp_err *err);
int adp_sched_adp_incremental(double T, int N, double p, double alpha, double *dt, adp_err *err);
/* Validate an explicit dt list: 1 <= N <= ADP_MAX_STEPS, every dt in (0, ADP_MAX_DT]. */
int adp_sched_check(const double *dt, long N, adp_err *err);

#endif
