/* Logging (src/core/log.h): line format, levels, journald priority, rate limiting, threads. */
#include "helpers.h"

#include "core/log.h"

#include <fcntl.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static double fake_t;
static double fake_now(void)
{
    return fake_t;
}

/* stderr goes into a temp file between capture_begin and capture_end. */
typedef struct capture {
    int saved;
    char path[4300];
} capture_t;

static capture_t capture_begin(void)
{
    capture_t c;
    snprintf(c.path, sizeof c.path, "%s/stderr.txt", mt_test_tmpdir());
    fflush(stderr);
    c.saved = dup(STDERR_FILENO);
    int fd = open(c.path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    assert_true(c.saved >= 0 && fd >= 0);
    assert_int_equal(dup2(fd, STDERR_FILENO), STDERR_FILENO);
    close(fd);
    return c;
}

/* Restores stderr and returns what was written (malloc'd, NUL-terminated). */
static char *capture_end(capture_t *c)
{
    assert_int_equal(dup2(c->saved, STDERR_FILENO), STDERR_FILENO);
    close(c->saved);
    size_t len;
    char *s = mt_test_read_file(c->path, &len);
    assert_non_null(s);
    unlink(c->path);
    return s;
}

static int count(const char *s, const char *needle)
{
    int n = 0;
    for (const char *p = s; (p = strstr(p, needle)); p += strlen(needle))
        n++;
    return n;
}

static int setup(void **state)
{
    (void)state;
    mt_log__reset();
    mt_log__set_clock(fake_now);
    fake_t = 100.0;
    mt_log_set_level(MT_LOG_WARN);
    mt_log_set_rate_limit(MT_LOG_RATE_DEFAULT);
    unsetenv("JOURNAL_STREAM");
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    mt_log_flush();
    mt_log__set_clock(NULL);
    mt_log__reset();
    return 0;
}

static void test_log_line_format(void **state)
{
    (void)state;
    capture_t c = capture_begin();
    MT_ERROR("render", "device lost: %s (%d)", "VK_ERROR_DEVICE_LOST", -4);
    MT_WARN("touch", "two\nlines");
    mt_log(MT_LOG_WARN, NULL, "no component");
    MT_INFO("app", "dropped: below the level");
    MT_DEBUG("app", "dropped too");
    mt_log_set_level(MT_LOG_DEBUG);
    MT_INFO("app", "info now");
    MT_DEBUG("app", "debug now");
    char *out = capture_end(&c);
    assert_string_equal(out, "error render: device lost: VK_ERROR_DEVICE_LOST (-4)\n"
                             "warning touch: two lines\n"
                             "warning morphtable: no component\n"
                             "info app: info now\n"
                             "debug app: debug now\n");
    free(out);
    assert_int_equal(mt_log_get_level(), MT_LOG_DEBUG);
}

static void test_log_long_line_is_cut_to_one_line(void **state)
{
    (void)state;
    char big[3000];
    memset(big, 'x', sizeof big - 1);
    big[sizeof big - 1] = 0;
    capture_t c = capture_begin();
    MT_WARN("app", "%s", big);
    char *out = capture_end(&c);
    assert_int_equal(count(out, "\n"), 1);
    assert_true(strlen(out) <= 1024);
    assert_int_equal(strncmp(out, "warning app: xxx", 16), 0);
    free(out);
}

/* systemd sets JOURNAL_STREAM=DEV:INODE; when fd 2 is that stream, lines carry "<N>". */
static void test_log_journal_priority_prefix(void **state)
{
    (void)state;
    capture_t c = capture_begin();
    struct stat st;
    assert_int_equal(fstat(STDERR_FILENO, &st), 0);
    char env[64];
    snprintf(env, sizeof env, "%llu:%llu", (unsigned long long)st.st_dev,
             (unsigned long long)st.st_ino);
    setenv("JOURNAL_STREAM", env, 1);
    mt_log__reset();
    assert_true(mt_log_to_journal());
    MT_ERROR("app", "e");
    MT_WARN("app", "w");
    mt_log_set_level(MT_LOG_DEBUG);
    MT_INFO("app", "i");
    MT_DEBUG("app", "d");
    /* Another stream in JOURNAL_STREAM (stderr redirected by the service): no prefix. */
    setenv("JOURNAL_STREAM", "1:2", 1);
    mt_log__reset();
    assert_false(mt_log_to_journal());
    MT_WARN("app", "plain");
    unsetenv("JOURNAL_STREAM");
    char *out = capture_end(&c);
    assert_string_equal(out, "<3>error app: e\n<4>warning app: w\n<6>info app: i\n<7>debug app: "
                             "d\nwarning app: plain\n");
    free(out);
}

static void test_log_rate_limit_suppresses_a_burst_then_summarises(void **state)
{
    (void)state;
    mt_log_set_rate_limit(3);
    capture_t c = capture_begin();
    for (int i = 0; i < 10; i++) {
        fake_t = 100.0 + 0.01 * i;
        MT_WARN("touch", "reading the device failed (%d)", i);
    }
    /* Other keys are not affected: another component, level or format. */
    MT_WARN("app", "reading the device failed (%d)", 0);
    MT_ERROR("touch", "reading the device failed (%d)", 0);
    MT_WARN("touch", "another message");
    /* Still inside the second: nothing more. */
    fake_t = 100.5;
    mt_log_poll();
    /* The second is over: the poll writes the summary once. */
    fake_t = 101.2;
    mt_log_poll();
    mt_log_poll();
    /* A new second lets the message through again. */
    MT_WARN("touch", "reading the device failed (%d)", 42);
    char *out = capture_end(&c);
    assert_string_equal(
        out,
        "warning touch: reading the device failed (0)\n"
        "warning touch: reading the device failed (1)\n"
        "warning touch: reading the device failed (2)\n"
        "warning app: reading the device failed (0)\n"
        "error touch: reading the device failed (0)\n"
        "warning touch: another message\n"
        "warning touch: (suppressed 7 similar messages, the first: \"reading the device failed "
        "(3)\")\n"
        "warning touch: reading the device failed (42)\n");
    free(out);
}

static void test_log_summary_comes_with_the_next_message_or_flush(void **state)
{
    (void)state;
    mt_log_set_rate_limit(1);
    capture_t c = capture_begin();
    MT_WARN("a", "x %d", 1);
    MT_WARN("a", "x %d", 2);
    /* After the second, any message first writes the finished burst's summary. */
    fake_t += 2.0;
    MT_WARN("b", "unrelated");
    /* mt_log_flush writes pending summaries even inside their second (exit). */
    MT_WARN("b", "unrelated");
    MT_WARN("b", "unrelated");
    mt_log_flush();
    mt_log_flush();
    char *out = capture_end(&c);
    assert_string_equal(out,
                        "warning a: x 1\n"
                        "warning a: (suppressed 1 similar message, the first: \"x 2\")\n"
                        "warning b: unrelated\n"
                        "warning b: (suppressed 2 similar messages, the first: \"unrelated\")\n");
    free(out);
}

static void test_log_rate_limit_off(void **state)
{
    (void)state;
    mt_log_set_rate_limit(0);
    assert_int_equal(mt_log_get_rate_limit(), 0);
    capture_t c = capture_begin();
    for (int i = 0; i < 50; i++)
        MT_WARN("a", "same %d", i);
    mt_log_flush();
    char *out = capture_end(&c);
    assert_int_equal(count(out, "warning a: same "), 50);
    assert_int_equal(count(out, "suppressed"), 0);
    free(out);
}

/* Many distinct keys (more than the table holds): every first message is
 * written, evicted bursts are summarised first, and nothing grows. */
static void test_log_many_keys_stay_bounded(void **state)
{
    (void)state;
    mt_log_set_rate_limit(1);
    capture_t c = capture_begin();
    char fmt[64];
    int n = (int)MT_LOG_RATE_SLOTS * 8;
    for (int i = 0; i < n; i++) {
        snprintf(fmt, sizeof fmt, "key %d, value %%d", i);
        mt_log(MT_LOG_WARN, "k", fmt, 1);
        mt_log(MT_LOG_WARN, "k", fmt, 2); /* suppressed */
    }
    mt_log_flush();
    char *out = capture_end(&c);
    assert_int_equal(count(out, ", value 1\n"), n);
    assert_int_equal(count(out, ", value 2"), n); /* each in a summary's sample */
    assert_int_equal(count(out, "(suppressed 1 similar message, "), n);
    free(out);
}

typedef struct thread_arg {
    int id;
} thread_arg_t;

static void *log_thread(void *p)
{
    thread_arg_t *a = p;
    for (int i = 0; i < 500; i++)
        MT_WARN("jobs", "thread %d message %d padding padding padding padding padding", a->id, i);
    return NULL;
}

static void test_log_threads_never_interleave(void **state)
{
    (void)state;
    mt_log_set_rate_limit(0);
    capture_t c = capture_begin();
    pthread_t t[4];
    thread_arg_t args[4];
    for (int i = 0; i < 4; i++) {
        args[i].id = i;
        assert_int_equal(pthread_create(&t[i], NULL, log_thread, &args[i]), 0);
    }
    for (int i = 0; i < 4; i++)
        pthread_join(t[i], NULL);
    char *out = capture_end(&c);
    int lines = 0;
    for (char *line = out, *nl; (nl = strchr(line, '\n')); line = nl + 1, lines++) {
        int id, k;
        *nl = 0;
        assert_int_equal(sscanf(line, "warning jobs: thread %d message %d padding", &id, &k), 2);
        assert_non_null(strstr(line, "padding padding padding padding padding"));
    }
    assert_int_equal(lines, 2000);
    free(out);

    /* Rate-limited from several threads at one instant: exactly the limit gets through. */
    mt_log_set_rate_limit(5);
    c = capture_begin();
    for (int i = 0; i < 4; i++)
        assert_int_equal(pthread_create(&t[i], NULL, log_thread, &args[i]), 0);
    for (int i = 0; i < 4; i++)
        pthread_join(t[i], NULL);
    mt_log_flush();
    out = capture_end(&c);
    assert_int_equal(count(out, "\n"), 6);
    assert_int_equal(count(out, "(suppressed 1995 similar messages"), 1);
    free(out);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_log_line_format, setup, teardown),
        cmocka_unit_test_setup_teardown(test_log_long_line_is_cut_to_one_line, setup, teardown),
        cmocka_unit_test_setup_teardown(test_log_journal_priority_prefix, setup, teardown),
        cmocka_unit_test_setup_teardown(test_log_rate_limit_suppresses_a_burst_then_summarises,
                                        setup, teardown),
        cmocka_unit_test_setup_teardown(test_log_summary_comes_with_the_next_message_or_flush,
                                        setup, teardown),
        cmocka_unit_test_setup_teardown(test_log_rate_limit_off, setup, teardown),
        cmocka_unit_test_setup_teardown(test_log_many_keys_stay_bounded, setup, teardown),
        cmocka_unit_test_setup_teardown(test_log_threads_never_interleave, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
