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

/* CPU time of every thread of the process, in seconds (benchmarks on a
 * shared machine: robust where wall time is not). */
static inline double mt_cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* CPU time of the calling thread, in seconds (what one system costs the
 * frame thread, apart from the job thread's work meanwhile). */
static inline double mt_thread_cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

#endif
