/* Utilities of the numeric core (see core_util.h). */
#define _POSIX_C_SOURCE 200809L
#include "core_util.h"
#include <stdarg.h>
#include <stdio.h>
#include <time.h>

int adp_fail(adp_err *err, const char *fmt, ...) {
    if (err != NULL) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->msg, sizeof err->msg, fmt, ap);
        va_end(ap);
    }
    return -1;
}

long adp_now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (long)ts.tv_sec * 1000000000L + ts.tv_nsec;
}
