/* Small utilities shared by the numeric core files: error messages, the monotonic clock, the
 * step limit.  No Python here. */
#ifndef ADP_CORE_UTIL_H
#define ADP_CORE_UTIL_H

#define ADP_MAX_STEPS 64
#define ADP_PI 3.14159265358979323846
#define ADP_ERR_LEN 200

/* An error message filled by a failing core function (which then returns -1). */
typedef struct {
    char msg[ADP_ERR_LEN];
} adp_err;

/* printf-style message into err (always returns -1, to be returned by the caller) */
int adp_fail(adp_err *err, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* CLOCK_MONOTONIC in nanoseconds */
long adp_now_ns(void);

#endif
