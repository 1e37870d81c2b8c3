/* Shared helpers of the command-line tools: one-line failures, number parsing. */
#include "cli/cli.h"

#include "core/error.h"
#include "core/log.h"
#include "core/sort.h"
#include "solver/registry.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* "[<N>]morphtable: MESSAGE\n" on stderr, the message sanitised (mt_sanitize:
 * it quotes file names and values the user typed). */
static void say(const char *journal_priority, const char *fmt, va_list ap)
{
    char raw[2048], msg[1024];
    int n = vsnprintf(raw, sizeof raw, fmt, ap);
    if (n < 0)
        n = 0;
    mt_sanitize(msg, sizeof msg, raw, (size_t)n < sizeof raw ? (size_t)n : sizeof raw - 1);
    /* Under systemd, "<3>" makes the journal keep it as an error (src/core/log.h). */
    fprintf(stderr, "%smorphtable: %s\n", mt_log_to_journal() ? journal_priority : "", msg);
}

int cli_fail(int status, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    say("<3>", fmt, ap);
    va_end(ap);
    return status;
}

int cli_select_solver(int argc, char **argv, const char *name, const char *who, const mt_solver_vtable_t **out)
{
    *out = NULL;
    mt_diag_t d = {{0}};
    int loaded = solver_load_plugins_from_args(argc, argv, 1, &d);
    int err = loaded < 0 ? loaded : 0;
    if (!err && !name && loaded > 0)
        *out = solver_at(solver_count() - 1);
    else if (!err)
        err = solver_resolve(name, out, &d);
    if (!err)
        return MT_EXIT_OK;
    /* A wrong word on the command line is usage; a file that does not load is
     * bad input -- except solver_resolve's NOENT, which is an unknown name. */
    bool usage = err == MT_ERR_USAGE || (loaded >= 0 && err == MT_ERR_NOENT);
    return cli_fail(usage ? MT_EXIT_USAGE : MT_EXIT_INPUT, "%s%s%s", who ? who : "", who ? ": " : "", d.msg);
}

void cli_note(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    say("<4>", fmt, ap);
    va_end(ap);
}

const char *cli_safe(const char *s, char *buf, size_t size)
{
    mt_sanitize(buf, size, s, s ? strlen(s) : 0);
    return buf;
}

int cli_option(int argc, char **argv, int *i, const char *name, bool numeric, const char **value)
{
    const char *a = argv[*i];
    size_t n = strlen(name);
    if (strncmp(a, name, n) != 0)
        return 0;
    if (a[n] == '=') {
        *value = a + n + 1;
        return 1;
    }
    if (a[n] != 0)
        return 0;
    if (*i + 1 >= argc)
        return -1;
    const char *v = argv[*i + 1];
    bool negative_number = numeric && v[0] == '-' && ((v[1] >= '0' && v[1] <= '9') || v[1] == '.');
    if (v[0] == '-' && v[1] && !negative_number)
        return -1;
    *value = v;
    ++*i;
    return 1;
}

bool cli_parse_u32(const char *s, uint32_t lo, uint32_t hi, uint32_t *out)
{
    if (!s || !*s || *s == '-' || *s == '+')
        return false;
    errno = 0;
    char *end;
    unsigned long long v = strtoull(s, &end, 10);
    if (errno || *end || v < lo || v > hi)
        return false;
    *out = (uint32_t)v;
    return true;
}

bool cli_parse_size(const char *s, uint32_t *w, uint32_t *h)
{
    if (!s)
        return false;
    const char *x = strchr(s, 'x');
    if (!x || x == s)
        return false;
    char wbuf[16];
    size_t n = (size_t)(x - s);
    if (n >= sizeof wbuf)
        return false;
    memcpy(wbuf, s, n);
    wbuf[n] = 0;
    return cli_parse_u32(wbuf, 1, 16384, w) && cli_parse_u32(x + 1, 1, 16384, h);
}

double cli_median(double *v, uint32_t n)
{
    if (n == 0)
        return 0.0;
    qsort(v, n, sizeof *v, sort_cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
