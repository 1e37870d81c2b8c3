/* Logging to stderr, level-filtered, one write per line. */
#include "core/log.h"

#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static atomic_int log_level = -1;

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

void mt_log(mt_log_level_t level, const char *component, const char *fmt, ...)
{
    if (level > mt_log_get_level())
        return;
    static const char *names[] = {"error", "warning", "info", "debug"};
    char line[1024];
    int n = snprintf(line, sizeof line, "%s %s: ", names[level], component ? component : "morphtable");
    if (n < 0)
        return;
    va_list ap;
    va_start(ap, fmt);
    int m = vsnprintf(line + n, sizeof line - (size_t)n, fmt, ap);
    va_end(ap);
    size_t len = (m < 0) ? (size_t)n : strnlen(line, sizeof line - 1);
    for (size_t i = 0; i < len; i++)
        if (line[i] == '\n')
            line[i] = ' ';
    line[len++] = '\n';
    ssize_t w = write(STDERR_FILENO, line, len);
    (void)w;
}
