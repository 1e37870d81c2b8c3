/* Logging to stderr as "level component: message", one line each, journal-friendly and rate-limited. */
#ifndef MT_CORE_LOG_H
#define MT_CORE_LOG_H

#include <stdbool.h>

typedef enum mt_log_level {
    MT_LOG_ERROR = 0,
    MT_LOG_WARN = 1,
    MT_LOG_INFO = 2,
    MT_LOG_DEBUG = 3,
} mt_log_level_t;

/* Messages above this level are dropped. Default: MT_LOG_WARN, or the value of
 * MORPHTABLE_LOG (error|warn|info|debug) read on first use. Thread-safe. */
void mt_log_set_level(mt_log_level_t level);
mt_log_level_t mt_log_get_level(void);

/* Writes "<level> <component>: <message>\n" to stderr in one write so lines
 * from several threads never interleave; level is "error", "warning", "info"
 * or "debug"; the message goes through mt_sanitize (src/core/error.h:
 * newlines become spaces, other control bytes and malformed UTF-8 "\xNN"),
 * a line is cut at 1 KiB.
 * When stderr is the systemd journal (JOURNAL_STREAM names it, as systemd
 * sets it for a service's stderr), the line also starts with the syslog
 * priority "<3>".."<7>" (sd-daemon(3)), which journald strips and keeps as
 * the entry's PRIORITY, so `journalctl -p warning` works.
 *
 * Rate limit: at most mt_log_get_rate_limit() lines per second for each
 * (level, component, format string); the rest of that second is dropped and
 * counted, and once the second is over one line
 *   "<level> <component>: (suppressed K similar messages, the first: "...")"
 * reports them. That line comes with the next message logged, at
 * mt_log_poll() or mt_log_flush(), whichever is first. The bookkeeping is a
 * fixed table (MT_LOG_RATE_SLOTS keys; a new key evicts the oldest, its
 * summary written first), so memory stays bounded. Thread-safe. */
void mt_log(mt_log_level_t level, const char *component, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

#define MT_LOG_RATE_DEFAULT 10u /* lines per second per (level, component, format) */
#define MT_LOG_RATE_SLOTS 64u

/* Lines per second per key; 0 turns rate limiting off. Default
 * MT_LOG_RATE_DEFAULT. Thread-safe. */
void mt_log_set_rate_limit(unsigned per_second);
unsigned mt_log_get_rate_limit(void);

/* Writes the summaries of bursts whose second is over. Cheap when there is
 * nothing to report (one atomic load): the frame loop may call it every
 * frame. Thread-safe. */
void mt_log_poll(void);

/* Writes every pending summary now, finished second or not (at exit: it is
 * registered with atexit on first use). Thread-safe. */
void mt_log_flush(void);

/* True when stderr is the systemd journal (the check described at mt_log),
 * for other writers of stderr lines (cli_fail) to add a "<N>" priority too.
 * Thread-safe. */
bool mt_log_to_journal(void);

/* Tests only: the clock of the rate limiter (seconds, monotonic; NULL: the
 * real one), and forgetting every key and the cached JOURNAL_STREAM check.
 * Not thread-safe with concurrent mt_log calls. */
void mt_log__set_clock(double (*now)(void));
void mt_log__reset(void);

#define MT_ERROR(comp, ...) mt_log(MT_LOG_ERROR, comp, __VA_ARGS__)
#define MT_WARN(comp, ...) mt_log(MT_LOG_WARN, comp, __VA_ARGS__)
#define MT_INFO(comp, ...) mt_log(MT_LOG_INFO, comp, __VA_ARGS__)
#define MT_DEBUG(comp, ...) mt_log(MT_LOG_DEBUG, comp, __VA_ARGS__)

#endif
