/* Job system: worker threads run jobs; a completion queue hands results back to the frame loop. */
#ifndef MT_ECS_JOBS_H
#define MT_ECS_JOBS_H

#include "core/error.h"

#include <stdbool.h>
#include <stdint.h>

/*
 * Model: the frame loop submits a job (a `run` function and a `user` pointer);
 * a worker thread calls run(user); when it returns, the job goes into a
 * completion queue; the frame loop calls jobs_poll() once per frame, which
 * never waits for a job and calls each finished job's done(user, status) on
 * the polling thread. So `done` may touch the ECS world and other frame-loop
 * state, and `run` must not: give it a copy or an immutable snapshot through
 * `user` and let `done` install the result (STYLE.md habit 8).
 *
 * Ownership: `user` belongs to the caller; the job system only passes it
 * along. `done` is called exactly once for every job accepted by
 * jobs_submit() (also for cancelled jobs and for jobs still queued at
 * jobs_destroy()), so `done` is the place to free it.
 *
 * Memory: all job slots are allocated by jobs_create(); submitting, running,
 * polling and cancelling never allocate. A full pool is reported, not grown.
 */

/* A job id: low 32 bits slot, high 32 bits generation (never 0). An id becomes
 * stale once its `done` has been called. */
typedef struct job {
    uint64_t id;
} job_t;

typedef struct jobs jobs_t;

/* Runs on a worker thread. Returns 0 or a negative MT_ERR_* code, passed to done. */
typedef int (*job_run_fn)(void *user);
/* Runs on the thread that calls jobs_poll() (or jobs_destroy()). `status` is
 * run's return value, or JOBS_CANCELLED when run never ran. */
typedef void (*job_done_fn)(void *user, int status);

/* Status given to `done` for a job cancelled before it started (by
 * jobs_cancel() or jobs_destroy()). A run function should not return
 * MT_ERR_CANCELED itself unless it means the same thing (it saw a cancel flag). */
#define JOBS_CANCELLED MT_ERR_CANCELED

#define JOBS_MAX_WORKERS 64u
#define JOBS_MAX_CAPACITY (1u << 20)

/* Zero-initialise; every zero means "default". */
typedef struct jobs_desc {
    uint32_t n_workers; /* worker threads; 0 = 1; at most JOBS_MAX_WORKERS */
    uint32_t
        capacity; /* jobs submitted and not yet handed back; 0 = 256; at most JOBS_MAX_CAPACITY */
} jobs_desc_t;

/* Creates the pool and starts the workers. `desc` may be NULL. Returns 0,
 * MT_ERR_RANGE (a field too large; `diag` names it) or MT_ERR_NOMEM (out of
 * memory, or a thread could not be started: `diag` has the pthread error).
 * On failure nothing is left running and *out is NULL. Thread-safe. */
int jobs_create(const jobs_desc_t *desc, jobs_t **out, mt_diag_t *diag);

/* Shuts down: jobs still queued are cancelled, running jobs are finished,
 * workers are joined, then every pending `done` is called on the calling
 * thread (cancelled ones with JOBS_CANCELLED). NULL-safe for `j` and `*j`;
 * sets *j = NULL. Call from the polling thread, never from a run or done
 * function; jobs_submit() from a `done` during destroy returns MT_ERR_USAGE. */
void jobs_destroy(jobs_t **j);

/* Queues run(user) for a worker; `done` (may be NULL) is called later by
 * jobs_poll(). Writes the id to *out when `out` is not NULL. Returns 0,
 * MT_ERR_INVALID (NULL `j` or `run`), MT_ERR_BUSY (all `capacity` slots hold
 * jobs not yet handed back: poll, then retry) or MT_ERR_USAGE (during
 * jobs_destroy). Thread-safe: any thread, including run and done functions. */
int jobs_submit(jobs_t *j, job_run_fn run, job_done_fn done, void *user, job_t *out);

/* Cancels a job that has not started: it will not run, and its done is called
 * by the next jobs_poll() with JOBS_CANCELLED. Returns 0, MT_ERR_BUSY (already
 * running or finished: it completes normally) or MT_ERR_STALE (unknown id, or
 * its done was already called). Running jobs are not interrupted; a job that
 * wants to stop early should check a flag of its own in `user`. Thread-safe. */
int jobs_cancel(jobs_t *j, job_t job);

/* Calls done for up to `max` finished jobs (0 = all that finished before this
 * call; jobs finishing meanwhile wait for the next poll), in completion order,
 * on the calling thread. Never waits for a job to finish: it only takes an
 * internal lock that workers hold for a few instructions. Returns the number
 * of jobs handed back (>= 0; a job with a NULL done counts too), MT_ERR_INVALID for NULL `j`, or
 * MT_ERR_BUSY when called from inside a done callback. Call from one thread (the owner); not
 * thread-safe with itself. */
int jobs_poll(jobs_t *j, uint32_t max);

/* Blocks until no job is queued or running (finished jobs still wait for
 * jobs_poll). For shutdown and tests, not for the frame loop. Returns 0,
 * MT_ERR_INVALID, or MT_ERR_USAGE when called from a worker thread (it would
 * wait for itself). Thread-safe. */
int jobs_wait_idle(jobs_t *j);

/* Jobs submitted whose done has not been called yet (queued, running or
 * finished). Thread-safe; the value may be out of date as soon as it returns. */
uint32_t jobs_outstanding(jobs_t *j);

#endif
