/* Error-code table lookups and one-line diagnostics. */
#include "core/error.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

const char *mt_strerror(int err)
{
    switch (err) {
#define MT__ERR_MSG(name, code, msg) case code: return msg;
        MT_ERROR_TABLE(MT__ERR_MSG)
#undef MT__ERR_MSG
    }
    return "unknown error";
}

const char *mt_err_name(int err)
{
    switch (err) {
#define MT__ERR_NAME(name, code, msg) case code: return #name;
        MT_ERROR_TABLE(MT__ERR_NAME)
#undef MT__ERR_NAME
    }
    return "UNKNOWN";
}

static void one_line(char *s)
{
    for (; *s; s++)
        if (*s == '\n' || *s == '\r')
            *s = ' ';
}

int mt_diag_vset(mt_diag_t *d, int err, const char *fmt, va_list ap)
{
    if (!d)
        return err;
    vsnprintf(d->msg, sizeof d->msg, fmt, ap);
    one_line(d->msg);
    return err;
}

int mt_diag_set(mt_diag_t *d, int err, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    mt_diag_vset(d, err, fmt, ap);
    va_end(ap);
    return err;
}

void mt_diag_prefix(mt_diag_t *d, const char *prefix)
{
    if (!d || !prefix)
        return;
    /* Build "prefix: msg" by hand: snprintf of two 512-byte strings into one
     * would warn about truncation, which is exactly what we want here. */
    char tmp[sizeof d->msg];
    size_t n = strlen(prefix), m = strlen(d->msg), cap = sizeof tmp - 1;
    if (n > cap)
        n = cap;
    memcpy(tmp, prefix, n);
    size_t k = n;
    if (k + 2 <= cap) {
        tmp[k++] = ':';
        tmp[k++] = ' ';
    }
    if (m > cap - k)
        m = cap - k;
    memcpy(tmp + k, d->msg, m);
    tmp[k + m] = 0;
    memcpy(d->msg, tmp, sizeof tmp);
    one_line(d->msg);
}
