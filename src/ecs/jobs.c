/* Job system: fixed pool of job slots, pthread workers, completion queue drained by jobs_poll. */
#include "ecs/jobs.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#define NONE UINT32_MAX
#define DEFAULT_WORKERS 1u
#define DEFAULT_CAPACITY 256u

typedef enum slot_state {
    SLOT_FREE = 0,
    SLOT_QUEUED,  /* in the run queue */
    SLOT_RUNNING, /* a worker is inside run() */
    SLOT_DONE,    /* in the completion queue, waiting for jobs_poll */
} slot_state_t;

/* A slot sits in exactly one of: the free list, the run queue (doubly linked,
 * so a cancel can unlink from the middle), no list while running, or the
 * completion queue (FIFO). All links use slot indices; nothing is allocated
 * after jobs_create. */
typedef struct slot {
    job_run_fn run;
    job_done_fn done;
    void *user;
    int status;
    uint32_t gen;
    slot_state_t state;
    uint32_t prev;
    uint32_t next;
} slot_t;

/* Everything below `mu` is guarded by it, except `threads`/`n_threads`, which
 * are written before any worker starts and never change afterwards. */
struct jobs {
    pthread_mutex_t mu;
    pthread_cond_t work_cv; /* workers: the run queue is non-empty, or stopping */
    pthread_cond_t idle_cv; /* jobs_wait_idle: nothing queued or running */
    slot_t *slots;
    uint32_t cap;
    uint32_t free_head;
    uint32_t q_head, q_tail;
    uint32_t d_head, d_tail;
    uint32_t n_queued, n_running, n_done, n_outstanding;
    bool stopping;
    bool polling;
    pthread_t *threads;
    uint32_t n_threads;
};

/* ---- lists (caller holds mu) ------------------------------------------- */

static void queue_push(jobs_t *j, uint32_t i)
{
    j->slots[i].prev = j->q_tail;
    j->slots[i].next = NONE;
    if (j->q_tail == NONE)
        j->q_head = i;
    else
        j->slots[j->q_tail].next = i;
    j->q_tail = i;
    j->n_queued++;
}

static void queue_unlink(jobs_t *j, uint32_t i)
{
    slot_t *s = &j->slots[i];
    if (s->prev == NONE)
        j->q_head = s->next;
    else
        j->slots[s->prev].next = s->next;
    if (s->next == NONE)
        j->q_tail = s->prev;
    else
        j->slots[s->next].prev = s->prev;
    s->prev = s->next = NONE;
    j->n_queued--;
}

static void done_push(jobs_t *j, uint32_t i, int status)
{
    slot_t *s = &j->slots[i];
    s->state = SLOT_DONE;
    s->status = status;
    s->next = NONE;
    if (j->d_tail == NONE)
        j->d_head = i;
    else
        j->slots[j->d_tail].next = i;
    j->d_tail = i;
    j->n_done++;
}

static uint32_t done_pop(jobs_t *j)
{
    uint32_t i = j->d_head;
    j->d_head = j->slots[i].next;
    if (j->d_head == NONE)
        j->d_tail = NONE;
    j->n_done--;
    return i;
}

static void slot_release(jobs_t *j, uint32_t i)
{
    slot_t *s = &j->slots[i];
    s->state = SLOT_FREE;
    s->run = NULL;
    s->done = NULL;
    s->user = NULL;
    /* A new generation makes every copy of the old id stale. */
    s->gen = s->gen == UINT32_MAX ? 1 : s->gen + 1;
    s->next = j->free_head;
    j->free_head = i;
    j->n_outstanding--;
}

static void signal_if_idle(jobs_t *j)
{
    if (j->n_queued == 0 && j->n_running == 0)
        pthread_cond_broadcast(&j->idle_cv);
}

static void cancel_queued(jobs_t *j, uint32_t i)
{
    queue_unlink(j, i);
    done_push(j, i, JOBS_CANCELLED);
    signal_if_idle(j);
}

/* ---- workers ------------------------------------------------------------ */

static void *worker_main(void *arg)
{
    jobs_t *j = arg;
    pthread_mutex_lock(&j->mu);
    for (;;) {
        while (j->q_head == NONE && !j->stopping)
            pthread_cond_wait(&j->work_cv, &j->mu);
        if (j->q_head == NONE)
            break; /* stopping, and jobs_destroy already cancelled the queue */
        uint32_t i = j->q_head;
        queue_unlink(j, i);
        slot_t *s = &j->slots[i];
        s->state = SLOT_RUNNING;
        j->n_running++;
        job_run_fn run = s->run;
        void *user = s->user;
        pthread_mutex_unlock(&j->mu);

        int status = run(user);

        /* Publishing under the mutex also publishes everything run() wrote
         * through `user` to the thread that pops it in jobs_poll. */
        pthread_mutex_lock(&j->mu);
        j->n_running--;
        done_push(j, i, status);
        signal_if_idle(j);
    }
    pthread_mutex_unlock(&j->mu);
    return NULL;
}

static bool on_worker_thread(const jobs_t *j)
{
    pthread_t self = pthread_self();
    for (uint32_t i = 0; i < j->n_threads; i++)
        if (pthread_equal(self, j->threads[i]))
            return true;
    return false;
}

/* ---- lifetime ----------------------------------------------------------- */

static void stop_and_join(jobs_t *j)
{
    pthread_mutex_lock(&j->mu);
    while (j->q_head != NONE)
        cancel_queued(j, j->q_head);
    j->stopping = true;
    pthread_cond_broadcast(&j->work_cv);
    pthread_mutex_unlock(&j->mu);
    for (uint32_t i = 0; i < j->n_threads; i++)
        pthread_join(j->threads[i], NULL);
    j->n_threads = 0;
}

int jobs_create(const jobs_desc_t *desc, jobs_t **out, mt_diag_t *diag)
{
    if (!out)
        return mt_diag_set(diag, MT_ERR_INVALID, "jobs_create: `out` is NULL");
    *out = NULL;
    jobs_desc_t d = desc ? *desc : (jobs_desc_t){0};
    if (!d.n_workers)
        d.n_workers = DEFAULT_WORKERS;
    if (!d.capacity)
        d.capacity = DEFAULT_CAPACITY;
    if (d.n_workers > JOBS_MAX_WORKERS)
        return mt_diag_set(diag, MT_ERR_RANGE,
                           "jobs_desc_t.n_workers = %u exceeds JOBS_MAX_WORKERS (%u)", d.n_workers,
                           JOBS_MAX_WORKERS);
    if (d.capacity > JOBS_MAX_CAPACITY)
        return mt_diag_set(diag, MT_ERR_RANGE,
                           "jobs_desc_t.capacity = %u exceeds JOBS_MAX_CAPACITY (%u)", d.capacity,
                           JOBS_MAX_CAPACITY);

    int rc = 0;
    const char *what = "";
    jobs_t *j = calloc(1, sizeof *j);
    if (!j)
        goto fail;
    j->slots = calloc(d.capacity, sizeof *j->slots);
    j->threads = calloc(d.n_workers, sizeof *j->threads);
    if (!j->slots || !j->threads)
        goto fail_alloc;
    j->cap = d.capacity;
    j->free_head = NONE;
    for (uint32_t i = d.capacity; i-- > 0;) {
        j->slots[i].gen = 1;
        j->slots[i].prev = NONE;
        j->slots[i].next = j->free_head;
        j->free_head = i;
    }
    j->q_head = j->q_tail = j->d_head = j->d_tail = NONE;

    if ((rc = pthread_mutex_init(&j->mu, NULL))) {
        what = "pthread_mutex_init";
        goto fail_alloc;
    }
    if ((rc = pthread_cond_init(&j->work_cv, NULL))) {
        what = "pthread_cond_init";
        goto fail_mutex;
    }
    if ((rc = pthread_cond_init(&j->idle_cv, NULL))) {
        what = "pthread_cond_init";
        goto fail_work_cv;
    }
    for (uint32_t i = 0; i < d.n_workers; i++) {
        if ((rc = pthread_create(&j->threads[i], NULL, worker_main, j))) {
            what = "pthread_create";
            goto fail_threads;
        }
        j->n_threads++;
    }
    *out = j;
    return 0;

    /* Unwind in reverse order of construction. */
fail_threads:
    stop_and_join(j);
    pthread_cond_destroy(&j->idle_cv);
fail_work_cv:
    pthread_cond_destroy(&j->work_cv);
fail_mutex:
    pthread_mutex_destroy(&j->mu);
fail_alloc:
    free(j->threads);
    free(j->slots);
    free(j);
fail:
    if (rc)
        return mt_diag_set(diag, MT_ERR_NOMEM,
                           "jobs_create: %s failed: %s (error %d; %u workers requested)", what,
                           strerror(rc), rc, d.n_workers);
    return mt_diag_set(diag, MT_ERR_NOMEM,
                       "jobs_create: out of memory for %u job slots and %u workers", d.capacity,
                       d.n_workers);
}

void jobs_destroy(jobs_t **pj)
{
    if (!pj || !*pj)
        return;
    jobs_t *j = *pj;
    stop_and_join(j);
    /* Every accepted job gets its done call, so callers can free `user` there. */
    while (jobs_poll(j, 0) > 0) {
    }
    pthread_cond_destroy(&j->idle_cv);
    pthread_cond_destroy(&j->work_cv);
    pthread_mutex_destroy(&j->mu);
    free(j->threads);
    free(j->slots);
    free(j);
    *pj = NULL;
}

/* ---- submit, cancel, poll ----------------------------------------------- */

int jobs_submit(jobs_t *j, job_run_fn run, job_done_fn done, void *user, job_t *out)
{
    if (out)
        *out = (job_t){0};
    if (!j || !run)
        return MT_ERR_INVALID;
    pthread_mutex_lock(&j->mu);
    if (j->stopping) {
        pthread_mutex_unlock(&j->mu);
        return MT_ERR_USAGE;
    }
    uint32_t i = j->free_head;
    if (i == NONE) {
        pthread_mutex_unlock(&j->mu);
        return MT_ERR_BUSY;
    }
    slot_t *s = &j->slots[i];
    j->free_head = s->next;
    s->run = run;
    s->done = done;
    s->user = user;
    s->status = 0;
    s->state = SLOT_QUEUED;
    queue_push(j, i);
    j->n_outstanding++;
    if (out)
        *out = (job_t){((uint64_t)s->gen << 32) | i};
    pthread_cond_signal(&j->work_cv);
    pthread_mutex_unlock(&j->mu);
    return 0;
}

int jobs_cancel(jobs_t *j, job_t job)
{
    if (!j)
        return MT_ERR_INVALID;
    uint32_t i = (uint32_t)(job.id & 0xffffffffu), gen = (uint32_t)(job.id >> 32);
    int err;
    pthread_mutex_lock(&j->mu);
    if (i >= j->cap || gen == 0 || j->slots[i].gen != gen || j->slots[i].state == SLOT_FREE) {
        err = MT_ERR_STALE;
    } else if (j->slots[i].state == SLOT_QUEUED) {
        cancel_queued(j, i);
        err = 0;
    } else {
        err = MT_ERR_BUSY;
    }
    pthread_mutex_unlock(&j->mu);
    return err;
}

int jobs_poll(jobs_t *j, uint32_t max)
{
    if (!j)
        return MT_ERR_INVALID;
    pthread_mutex_lock(&j->mu);
    if (j->polling) {
        pthread_mutex_unlock(&j->mu);
        return MT_ERR_BUSY;
    }
    /* Only what finished before this call: a done that submits a job which
     * finishes at once must not keep this loop going forever. */
    uint32_t n = j->n_done;
    if (max && max < n)
        n = max;
    j->polling = true;
    int called = 0;
    for (uint32_t k = 0; k < n; k++) {
        uint32_t i = done_pop(j);
        job_done_fn done = j->slots[i].done;
        void *user = j->slots[i].user;
        int status = j->slots[i].status;
        /* Release first, so a done callback can reuse the slot right away. */
        slot_release(j, i);
        pthread_mutex_unlock(&j->mu);
        if (done)
            done(user, status);
        called++;
        pthread_mutex_lock(&j->mu);
    }
    j->polling = false;
    pthread_mutex_unlock(&j->mu);
    return called;
}

int jobs_wait_idle(jobs_t *j)
{
    if (!j)
        return MT_ERR_INVALID;
    if (on_worker_thread(j))
        return MT_ERR_USAGE;
    pthread_mutex_lock(&j->mu);
    while (j->n_queued || j->n_running)
        pthread_cond_wait(&j->idle_cv, &j->mu);
    pthread_mutex_unlock(&j->mu);
    return 0;
}

uint32_t jobs_outstanding(jobs_t *j)
{
    if (!j)
        return 0;
    pthread_mutex_lock(&j->mu);
    uint32_t n = j->n_outstanding;
    pthread_mutex_unlock(&j->mu);
    return n;
}
