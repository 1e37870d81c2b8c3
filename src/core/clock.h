/* Monotonic time in seconds, for load times, benchmarks and frame timing. */
#ifndef MT_CORE_CLOCK_H
#define MT_CORE_CLOCK_H

#include <time.h>

static inline double mt_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

#endif
