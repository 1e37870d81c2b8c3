/* Logging to stderr, level-filtered, one write per line, rate-limited per (level, component, format). */
#include "core/log.h"

#include "core/clock.h"
#include "core/error.h"

#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define LINE_MAX_BYTES 1024
#define PROBE 8 /* slots looked at for one key: a small, cache-friendly neighbourhood */

static atomic_int log_level = -1;
static atomic_uint rate_limit = MT_LOG_RATE_DEFAULT;

static const char *const level_names[] = {"error", "warning", "info", "debug"};
/* syslog priorities (LOG_ERR, LOG_WARNING, LOG_INFO, LOG_DEBUG) for journald's "<N>" prefix. */
static const int level_priority[] = {3, 4, 6, 7};

typedef struct rate_slot {
    uint64_t key;        /* 0: empty */
    double window_start; /* seconds: the first message of the current second */
    uint32_t count;      /* messages in the current second */
    uint32_t suppressed; /* of those, dropped */
    int level;
    char component[32];
    char sample[112];    /* the first dropped message, for the summary */
} rate_slot_t;

/* Everything below is guarded by `lock`; the table is fixed-size (bounded memory). */
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static rate_slot_t slots[MT_LOG_RATE_SLOTS];
static atomic_uint pending; /* slots with suppressed > 0: lets mt_log_poll skip the lock */
static double (*clock_fn)(void) = mt_now;
static int journal = -1; /* -1: not checked yet; 0/1: stderr is (not) the journal */
static bool atexit_done;

static int level_from_env(void)
{
    const char *e = getenv("MORPHTABLE_LOG");
    if (!e)
        return MT_LOG_WARN;
    if (!strcmp(e, "error"))
        return MT_LOG_ERROR;
    if (!strcmp(e, "info"))
        return MT_LOG_INFO;
    if (!strcmp(e, "debug"))
        return MT_LOG_DEBUG;
    return MT_LOG_WARN;
}

void mt_log_set_level(mt_log_level_t level) { atomic_store(&log_level, (int)level); }

mt_log_level_t mt_log_get_level(void)
{
    int l = atomic_load(&log_level);
    if (l < 0) {
        l = level_from_env();
        atomic_store(&log_level, l);
    }
    return (mt_log_level_t)l;
}

void mt_log_set_rate_limit(unsigned per_second) { atomic_store(&rate_limit, per_second); }
unsigned mt_log_get_rate_limit(void) { return atomic_load(&rate_limit); }

/* systemd sets JOURNAL_STREAM=DEV:INODE for a service whose stderr goes to
 * the journal; it only counts when fd 2 is still that stream (systemd.exec(5)). */
static bool stderr_is_journal(void)
{
    const char *e = getenv("JOURNAL_STREAM");
    unsigned long long dev, ino;
    struct stat st;
    if (!e || sscanf(e, "%llu:%llu", &dev, &ino) != 2 || fstat(STDERR_FILENO, &st) != 0)
        return false;
    return (unsigned long long)st.st_dev == dev && (unsigned long long)st.st_ino == ino;
}

static void write_all(const char *s, size_t n)
{
    while (n) {
        ssize_t w = write(STDERR_FILENO, s, n);
        if (w <= 0)
            return; /* nowhere to report a failing stderr */
        s += w;
        n -= (size_t)w;
    }
}

/* "[<N>]level component: " into `line`; returns its length. Caller holds the lock. */
static size_t prefix(char *line, size_t cap, int level, const char *component)
{
    if (journal < 0)
        journal = stderr_is_journal();
    int n = journal ? snprintf(line, cap, "<%d>%s %s: ", level_priority[level], level_names[level], component)
                    : snprintf(line, cap, "%s %s: ", level_names[level], component);
    return n < 0 ? 0 : (size_t)n < cap ? (size_t)n : cap - 1;
}

/* Writes one finished line: newlines become spaces, one '\n' at the end. Caller holds the lock. */
static void emit(char *line, size_t len)
{
    for (size_t i = 0; i < len; i++)
        if (line[i] == '\n' || line[i] == '\r')
            line[i] = ' ';
    line[len++] = '\n';
    write_all(line, len);
}

static void write_summary(rate_slot_t *s)
{
    char line[LINE_MAX_BYTES];
    size_t n = prefix(line, sizeof line - 1, s->level, s->component);
    int m = snprintf(line + n, sizeof line - 1 - n, "(suppressed %u similar message%s, the first: \"%s\")",
                     s->suppressed, s->suppressed == 1 ? "" : "s", s->sample);
    n += m < 0 ? 0 : strnlen(line + n, sizeof line - 1 - n);
    emit(line, n);
    s->suppressed = 0;
    atomic_fetch_sub(&pending, 1);
}

/* Summaries of the slots whose second is over (all of them when `all`). Caller holds the lock. */
static void sweep(double now, bool all)
{
    for (uint32_t i = 0; i < MT_LOG_RATE_SLOTS; i++)
        if (slots[i].suppressed && (all || now - slots[i].window_start >= 1.0))
            write_summary(&slots[i]);
}

/* FNV-1a over the level, the component and the format text (not its address:
 * the same literal in two files is one key). Never 0. */
static uint64_t key_of(int level, const char *component, const char *fmt)
{
    uint64_t h = 1469598103934665603ull;
    h = (h ^ (uint64_t)(level + 1)) * 1099511628211ull;
    for (const char *p = component; *p; p++)
        h = (h ^ (unsigned char)*p) * 1099511628211ull;
    h = (h ^ 0xffu) * 1099511628211ull;
    for (const char *p = fmt; *p; p++)
        h = (h ^ (unsigned char)*p) * 1099511628211ull;
    return h ? h : 1;
}

/* The slot of `key`, or a fresh one (an empty one, else the oldest of the
 * neighbourhood, whose summary goes out first). Caller holds the lock. */
static rate_slot_t *slot_for(uint64_t key, double now, int level, const char *component, bool *fresh)
{
    uint32_t base = (uint32_t)(key % MT_LOG_RATE_SLOTS);
    rate_slot_t *victim = NULL;
    for (uint32_t i = 0; i < PROBE; i++) {
        rate_slot_t *s = &slots[(base + i) % MT_LOG_RATE_SLOTS];
        if (s->key == key) {
            *fresh = false;
            return s;
        }
        if (!victim || (victim->key && (!s->key || s->window_start < victim->window_start)))
            victim = s;
    }
    if (victim->suppressed)
        write_summary(victim);
    *victim = (rate_slot_t){.key = key, .window_start = now, .level = level};
    snprintf(victim->component, sizeof victim->component, "%s", component);
    *fresh = true;
    return victim;
}

void mt_log(mt_log_level_t level, const char *component, const char *fmt, ...)
{
    if ((int)level < 0 || level > MT_LOG_DEBUG || level > mt_log_get_level())
        return;
    if (!component)
        component = "morphtable";
    if (!fmt)
        fmt = "";
    /* The message is formatted outside the lock; only the table and the write are serialised. */
    char raw[2 * LINE_MAX_BYTES], msg[LINE_MAX_BYTES];
    va_list ap;
    va_start(ap, fmt);
    int m = vsnprintf(raw, sizeof raw, fmt, ap);
    va_end(ap);
    if (m < 0)
        m = 0;
    /* Messages quote input (file names, values, parser errors): no control
     * byte or malformed UTF-8 reaches the terminal or the journal. */
    mt_sanitize(msg, sizeof msg, raw, (size_t)m < sizeof raw ? (size_t)m : sizeof raw - 1);
    unsigned limit = mt_log_get_rate_limit();

    pthread_mutex_lock(&lock);
    if (!atexit_done) {
        atexit_done = true;
        atexit(mt_log_flush);
    }
    if (limit) {
        double now = clock_fn();
        sweep(now, false);
        bool fresh;
        rate_slot_t *s = slot_for(key_of((int)level, component, fmt), now, (int)level, component, &fresh);
        if (!fresh && now - s->window_start >= 1.0) {
            s->window_start = now;
            s->count = 0;
        }
        if (++s->count > limit) {
            if (s->suppressed++ == 0) {
                /* Already sanitised: this only cuts it at a character boundary. */
                mt_sanitize(s->sample, sizeof s->sample, msg, strlen(msg));
                for (char *p = s->sample; *p; p++)
                    if (*p == '"')
                        *p = '\'';
                atomic_fetch_add(&pending, 1);
            }
            if (s->count == UINT32_MAX)
                s->count = limit + 1; /* stays "over the limit" without wrapping */
            pthread_mutex_unlock(&lock);
            return;
        }
    }
    char line[LINE_MAX_BYTES];
    size_t n = prefix(line, sizeof line - 1, (int)level, component);
    size_t k = strnlen(msg, sizeof line - 1 - n);
    memcpy(line + n, msg, k);
    emit(line, n + k);
    pthread_mutex_unlock(&lock);
}

bool mt_log_to_journal(void)
{
    pthread_mutex_lock(&lock);
    if (journal < 0)
        journal = stderr_is_journal();
    bool j = journal;
    pthread_mutex_unlock(&lock);
    return j;
}

void mt_log_poll(void)
{
    if (!atomic_load(&pending))
        return;
    pthread_mutex_lock(&lock);
    sweep(clock_fn(), false);
    pthread_mutex_unlock(&lock);
}

void mt_log_flush(void)
{
    if (!atomic_load(&pending))
        return;
    pthread_mutex_lock(&lock);
    sweep(0.0, true);
    pthread_mutex_unlock(&lock);
}

void mt_log__set_clock(double (*now)(void))
{
    pthread_mutex_lock(&lock);
    clock_fn = now ? now : mt_now;
    pthread_mutex_unlock(&lock);
}

void mt_log__reset(void)
{
    pthread_mutex_lock(&lock);
    memset(slots, 0, sizeof slots);
    atomic_store(&pending, 0);
    journal = -1;
    pthread_mutex_unlock(&lock);
}
