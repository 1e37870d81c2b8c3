/* Tests for the job system: hand-back on the polling thread, non-blocking poll, limits, cancel. */
#include "helpers.h"

#include "ecs/jobs.h"

#include <pthread.h>
#include <sched.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* A gate a job can block on, so tests control when a job finishes without
 * any sleeps or timing assumptions. */
typedef struct gate {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int started;
    int open;
    int done_calls; /* written by done_gate on the polling thread */
    int last_status;
} gate_t;

static void gate_init(gate_t *g)
{
    pthread_mutex_init(&g->mu, NULL);
    pthread_cond_init(&g->cv, NULL);
    g->started = g->open = g->done_calls = g->last_status = 0;
}

static void gate_fini(gate_t *g)
{
    pthread_cond_destroy(&g->cv);
    pthread_mutex_destroy(&g->mu);
}

static void gate_open(gate_t *g)
{
    pthread_mutex_lock(&g->mu);
    g->open = 1;
    pthread_cond_broadcast(&g->cv);
    pthread_mutex_unlock(&g->mu);
}

static void gate_wait_started(gate_t *g)
{
    pthread_mutex_lock(&g->mu);
    while (!g->started)
        pthread_cond_wait(&g->cv, &g->mu);
    pthread_mutex_unlock(&g->mu);
}

/* Job: signal "started", then wait until the gate opens. */
static int run_blocked(void *user)
{
    gate_t *g = user;
    pthread_mutex_lock(&g->mu);
    g->started = 1;
    pthread_cond_broadcast(&g->cv);
    while (!g->open)
        pthread_cond_wait(&g->cv, &g->mu);
    pthread_mutex_unlock(&g->mu);
    return 0;
}

static void done_gate(void *user, int status)
{
    gate_t *g = user;
    g->done_calls++;
    g->last_status = status;
}

/* Records where and how a job ran and was handed back. */
typedef struct record {
    pthread_t run_thread;
    pthread_t done_thread;
    int run_calls;
    int done_calls;
    int status;
    int value;
    int value_seen_in_done;
} record_t;

static int run_record(void *user)
{
    record_t *r = user;
    r->run_thread = pthread_self();
    r->run_calls++;
    r->value = 42;
    return MT_ERR_RANGE; /* any status is passed through to done */
}

static void done_record(void *user, int status)
{
    record_t *r = user;
    r->done_thread = pthread_self();
    r->done_calls++;
    r->status = status;
    r->value_seen_in_done = r->value;
}

static jobs_t *make_jobs(uint32_t workers, uint32_t capacity)
{
    jobs_t *j = NULL;
    mt_diag_t diag = {0};
    assert_int_equal(
        jobs_create(&(jobs_desc_t){.n_workers = workers, .capacity = capacity}, &j, &diag), 0);
    assert_non_null(j);
    return j;
}

static void test_jobs_done_runs_on_polling_thread(void **state)
{
    (void)state;
    jobs_t *j = make_jobs(2, 0);
    record_t r = {0};
    job_t id;
    assert_int_equal(jobs_submit(j, run_record, done_record, &r, &id), 0);
    assert_true(id.id != 0);
    assert_int_equal(jobs_wait_idle(j), 0);
    /* The run finished, but done waits for the poll: workers never call it. */
    assert_int_equal(r.done_calls, 0);
    assert_int_equal(jobs_outstanding(j), 1);

    assert_int_equal(jobs_poll(j, 0), 1);
    assert_int_equal(r.run_calls, 1);
    assert_int_equal(r.done_calls, 1);
    assert_false(pthread_equal(r.run_thread, pthread_self()));
    assert_true(pthread_equal(r.done_thread, pthread_self()));
    assert_int_equal(r.status, MT_ERR_RANGE);
    assert_int_equal(r.value_seen_in_done, 42); /* run's writes are visible in done */
    assert_int_equal(jobs_outstanding(j), 0);
    assert_int_equal(jobs_poll(j, 0), 0);
    /* Handed back: the id is stale now. */
    assert_int_equal(jobs_cancel(j, id), MT_ERR_STALE);
    jobs_destroy(&j);
    assert_null(j);
}

typedef struct counter {
    int calls;
    int last_status;
} counter_t;

static void done_count(void *user, int status)
{
    counter_t *c = user;
    c->calls++;
    c->last_status = status;
}

static void test_jobs_poll_never_blocks(void **state)
{
    (void)state;
    jobs_t *j = make_jobs(1, 0);
    gate_t g;
    gate_init(&g);
    job_t id;
    assert_int_equal(jobs_submit(j, run_blocked, done_gate, &g, &id), 0);
    gate_wait_started(&g);
    /* The job is running and cannot finish until the gate opens, which only
     * this thread does: a poll that waited for it would never return (the
     * watchdog in main then fails the test). */
    for (int i = 0; i < 3; i++)
        assert_int_equal(jobs_poll(j, 0), 0);
    assert_int_equal(g.done_calls, 0);
    assert_int_equal(jobs_outstanding(j), 1);
    assert_int_equal(jobs_cancel(j, id), MT_ERR_BUSY); /* running jobs are not cancelled */

    gate_open(&g);
    assert_int_equal(jobs_wait_idle(j), 0);
    assert_int_equal(jobs_poll(j, 0), 1);
    assert_int_equal(g.done_calls, 1);
    assert_int_equal(g.last_status, 0);
    jobs_destroy(&j);
    gate_fini(&g);
}

/* Many jobs: results each handed back exactly once, on this thread. */
typedef struct item {
    uint32_t in;
    uint64_t out;
    int done_calls;
    int done_on_main;
} item_t;

static pthread_t g_main_thread;

static int run_square(void *user)
{
    item_t *it = user;
    it->out = (uint64_t)it->in * it->in;
    return 0;
}

static void done_item(void *user, int status)
{
    item_t *it = user;
    it->done_calls++;
    it->done_on_main = pthread_equal(pthread_self(), g_main_thread) && status == 0;
}

static void test_jobs_many_jobs_bounded_pool(void **state)
{
    (void)state;
    enum { N = 2000, CAP = 32 };
    jobs_t *j = make_jobs(4, CAP);
    item_t *items = calloc(N, sizeof *items);
    assert_non_null(items);
    int busy_seen = 0, handed = 0;
    for (uint32_t i = 0; i < N; i++) {
        items[i].in = i;
        int rc;
        while ((rc = jobs_submit(j, run_square, done_item, &items[i], NULL)) == MT_ERR_BUSY) {
            /* The pool is full until the frame loop polls: that is the contract. */
            busy_seen = 1;
            int n = jobs_poll(j, 8);
            assert_true(n >= 0 && n <= 8);
            handed += n;
            if (n == 0)
                sched_yield();
        }
        assert_int_equal(rc, 0);
    }
    assert_true(busy_seen); /* CAP < N and slots only free at poll, so this must happen */
    assert_int_equal(jobs_wait_idle(j), 0);
    while (jobs_outstanding(j) > 0) {
        int n = jobs_poll(j, 0);
        assert_true(n > 0); /* idle: everything left is finished */
        handed += n;
    }
    assert_int_equal(handed, N);
    for (uint32_t i = 0; i < N; i++) {
        assert_int_equal(items[i].done_calls, 1);
        assert_true(items[i].done_on_main);
        assert_int_equal(items[i].out, (uint64_t)i * i);
    }
    jobs_destroy(&j);
    free(items);
}

static int run_nop(void *user)
{
    (void)user;
    return 0;
}

static void test_jobs_pool_full_returns_busy(void **state)
{
    (void)state;
    jobs_t *j = make_jobs(1, 2);
    counter_t c = {0};
    assert_int_equal(jobs_submit(j, run_nop, done_count, &c, NULL), 0);
    assert_int_equal(jobs_submit(j, run_nop, done_count, &c, NULL), 0);
    assert_int_equal(jobs_wait_idle(j), 0);
    /* Both finished but not handed back: they still hold their slots. */
    job_t id = {123};
    assert_int_equal(jobs_submit(j, run_nop, done_count, &c, &id), MT_ERR_BUSY);
    assert_int_equal(id.id, 0);
    assert_int_equal(jobs_poll(j, 1), 1); /* max is respected */
    assert_int_equal(c.calls, 1);
    assert_int_equal(jobs_submit(j, run_nop, done_count, &c, NULL), 0);
    assert_int_equal(jobs_wait_idle(j), 0);
    assert_int_equal(jobs_poll(j, 0), 2);
    assert_int_equal(c.calls, 3);
    jobs_destroy(&j);
}

static void test_jobs_cancel_queued_job(void **state)
{
    (void)state;
    jobs_t *j = make_jobs(1, 0);
    gate_t g;
    gate_init(&g);
    record_t rb = {0};
    job_t a, b;
    assert_int_equal(jobs_submit(j, run_blocked, done_gate, &g, &a), 0);
    gate_wait_started(&g);
    /* The only worker is busy, so b stays queued. */
    assert_int_equal(jobs_submit(j, run_record, done_record, &rb, &b), 0);
    assert_int_equal(jobs_cancel(j, b), 0);
    assert_int_equal(jobs_cancel(j, b), MT_ERR_BUSY); /* already finished (cancelled) */
    assert_int_equal(jobs_cancel(j, a), MT_ERR_BUSY); /* running */
    /* b is handed back at once, while a still runs. */
    assert_int_equal(jobs_poll(j, 0), 1);
    assert_int_equal(rb.done_calls, 1);
    assert_int_equal(rb.status, JOBS_CANCELLED);
    assert_int_equal(g.done_calls, 0);
    assert_int_equal(jobs_cancel(j, b), MT_ERR_STALE);

    gate_open(&g);
    assert_int_equal(jobs_wait_idle(j), 0);
    assert_int_equal(jobs_poll(j, 0), 1);
    assert_int_equal(g.done_calls, 1);
    assert_int_equal(rb.run_calls, 0); /* never ran */
    jobs_destroy(&j);
    gate_fini(&g);
}

/* A done callback that submits a follow-up job (a chain of N). */
typedef struct chain {
    jobs_t *j;
    int remaining;
    int done_calls;
    int submit_rc;
} chain_t;

static void done_chain(void *user, int status)
{
    (void)status;
    chain_t *c = user;
    c->done_calls++;
    if (--c->remaining > 0)
        c->submit_rc = jobs_submit(c->j, run_nop, done_chain, c, NULL);
}

static void test_jobs_done_can_submit(void **state)
{
    (void)state;
    jobs_t *j = make_jobs(2, 1); /* one slot: the follow-up reuses the freed slot */
    chain_t c = {.j = j, .remaining = 10};
    assert_int_equal(jobs_submit(j, run_nop, done_chain, &c, NULL), 0);
    for (int frame = 1; frame <= 10; frame++) {
        assert_int_equal(jobs_wait_idle(j), 0);
        /* One per poll: a job submitted from done waits for the next poll. */
        assert_int_equal(jobs_poll(j, 0), 1);
        assert_int_equal(c.done_calls, frame);
        assert_int_equal(c.submit_rc, 0);
    }
    assert_int_equal(jobs_outstanding(j), 0);
    jobs_destroy(&j);
}

typedef struct from_worker {
    jobs_t *j;
    int wait_rc;
    int submit_rc;
    counter_t inner;
} from_worker_t;

static int run_calls_api(void *user)
{
    from_worker_t *f = user;
    f->wait_rc = jobs_wait_idle(f->j); /* would wait for itself */
    f->submit_rc = jobs_submit(f->j, run_nop, done_count, &f->inner, NULL);
    return 0;
}

static void test_jobs_worker_side_calls(void **state)
{
    (void)state;
    jobs_t *j = make_jobs(1, 0);
    from_worker_t f = {.j = j};
    assert_int_equal(jobs_submit(j, run_calls_api, NULL, &f, NULL), 0); /* NULL done is fine */
    assert_int_equal(jobs_wait_idle(j), 0);
    assert_int_equal(jobs_poll(j, 0), 2);
    assert_int_equal(f.wait_rc, MT_ERR_USAGE);
    assert_int_equal(f.submit_rc, 0);
    assert_int_equal(f.inner.calls, 1);
    jobs_destroy(&j);
}

typedef struct reentrant {
    jobs_t *j;
    int poll_rc;
} reentrant_t;

static void done_polls(void *user, int status)
{
    (void)status;
    reentrant_t *r = user;
    r->poll_rc = jobs_poll(r->j, 0);
}

static void test_jobs_poll_from_done_is_busy(void **state)
{
    (void)state;
    jobs_t *j = make_jobs(1, 0);
    reentrant_t r = {.j = j, .poll_rc = 1};
    assert_int_equal(jobs_submit(j, run_nop, done_polls, &r, NULL), 0);
    assert_int_equal(jobs_wait_idle(j), 0);
    assert_int_equal(jobs_poll(j, 0), 1);
    assert_int_equal(r.poll_rc, MT_ERR_BUSY);
    jobs_destroy(&j);
}

/* jobs_destroy: queued jobs are cancelled, the running one finishes, and every
 * accepted job gets exactly one done call on the destroying thread. The running
 * job, once released, keeps submitting probes until submission is refused, which happens only
 * once jobs_destroy has cancelled the queue, so the order is deterministic. */
typedef struct destroy_ctx {
    jobs_t *j;
    gate_t started;
    int accepted; /* probes accepted, written by the worker, read after join */
    counter_t probes;
    counter_t running;
    record_t queued[2];
} destroy_ctx_t;

static int run_until_refused(void *user)
{
    destroy_ctx_t *d = user;
    /* Wait until the test has queued its two jobs, so probes cannot take
     * their slots. */
    run_blocked(&d->started);
    for (;;) {
        int rc = jobs_submit(d->j, run_nop, done_count, &d->probes, NULL);
        if (rc == MT_ERR_USAGE)
            return 0;
        if (rc == 0)
            d->accepted++;
        sched_yield();
    }
}

static void done_running(void *user, int status)
{
    destroy_ctx_t *d = user;
    done_count(&d->running, status);
}

static void test_jobs_destroy_hands_back_everything(void **state)
{
    (void)state;
    destroy_ctx_t *d = calloc(1, sizeof *d);
    assert_non_null(d);
    gate_init(&d->started);
    d->j = make_jobs(1, 8);
    assert_int_equal(jobs_submit(d->j, run_until_refused, done_running, d, NULL), 0);
    gate_wait_started(&d->started);
    for (int i = 0; i < 2; i++)
        assert_int_equal(jobs_submit(d->j, run_record, done_record, &d->queued[i], NULL), 0);
    gate_open(&d->started);
    jobs_destroy(&d->j);
    assert_null(d->j);
    assert_int_equal(d->running.calls, 1);
    assert_int_equal(d->running.last_status, 0);
    for (int i = 0; i < 2; i++) {
        assert_int_equal(d->queued[i].run_calls, 0);
        assert_int_equal(d->queued[i].done_calls, 1);
        assert_int_equal(d->queued[i].status, JOBS_CANCELLED);
        assert_true(pthread_equal(d->queued[i].done_thread, pthread_self()));
    }
    assert_int_equal(d->probes.calls, d->accepted);
    if (d->accepted)
        assert_int_equal(d->probes.last_status, JOBS_CANCELLED);
    gate_fini(&d->started);
    free(d);
}

static void test_jobs_invalid_arguments(void **state)
{
    (void)state;
    jobs_t *j = NULL;
    mt_diag_t diag = {0};
    assert_int_equal(jobs_create(&(jobs_desc_t){.n_workers = JOBS_MAX_WORKERS + 1}, &j, &diag),
                     MT_ERR_RANGE);
    assert_null(j);
    assert_non_null(strstr(diag.msg, "n_workers"));
    assert_int_equal(jobs_create(&(jobs_desc_t){.capacity = JOBS_MAX_CAPACITY + 1}, &j, &diag),
                     MT_ERR_RANGE);
    assert_non_null(strstr(diag.msg, "capacity"));
    assert_int_equal(jobs_create(NULL, NULL, &diag), MT_ERR_INVALID);

    assert_int_equal(jobs_create(NULL, &j, &diag), 0); /* all defaults */
    assert_int_equal(jobs_submit(j, NULL, done_count, NULL, NULL), MT_ERR_INVALID);
    assert_int_equal(jobs_submit(NULL, run_nop, NULL, NULL, NULL), MT_ERR_INVALID);
    assert_int_equal(jobs_cancel(j, (job_t){0}), MT_ERR_STALE);
    assert_int_equal(jobs_cancel(j, (job_t){((uint64_t)1 << 32) | 99999u}), MT_ERR_STALE);
    assert_int_equal(jobs_cancel(j, (job_t){((uint64_t)7 << 32) | 0u}), MT_ERR_STALE);
    assert_int_equal(jobs_cancel(NULL, (job_t){0}), MT_ERR_INVALID);
    assert_int_equal(jobs_poll(NULL, 0), MT_ERR_INVALID);
    assert_int_equal(jobs_wait_idle(NULL), MT_ERR_INVALID);
    assert_int_equal(jobs_outstanding(NULL), 0);
    assert_int_equal(jobs_poll(j, 0), 0);
    jobs_destroy(&j);
    assert_null(j);
    jobs_destroy(&j); /* NULL-safe */
    jobs_destroy(NULL);
}

int main(void)
{
    g_main_thread = pthread_self();
    /* Watchdog: a job-system deadlock (e.g. a poll that blocks) fails the run
     * instead of hanging it. Generous: the tests take milliseconds. */
    alarm(60);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_jobs_done_runs_on_polling_thread),
        cmocka_unit_test(test_jobs_poll_never_blocks),
        cmocka_unit_test(test_jobs_many_jobs_bounded_pool),
        cmocka_unit_test(test_jobs_pool_full_returns_busy),
        cmocka_unit_test(test_jobs_cancel_queued_job),
        cmocka_unit_test(test_jobs_done_can_submit),
        cmocka_unit_test(test_jobs_worker_side_calls),
        cmocka_unit_test(test_jobs_poll_from_done_is_busy),
        cmocka_unit_test(test_jobs_destroy_hands_back_everything),
        cmocka_unit_test(test_jobs_invalid_arguments),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
