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

/* Length of the well-formed UTF-8 sequence at s[0..n), or 0 when it is
 * malformed (RFC 3629: no overlong forms, no surrogates, nothing past
 * U+10FFFF). */
static size_t utf8_len(const unsigned char *s, size_t n)
{
    unsigned char c = s[0];
    size_t len;
    unsigned char lo = 0x80, hi = 0xBF; /* the allowed range of the second byte */
    if (c >= 0xC2 && c <= 0xDF)
        len = 2;
    else if (c >= 0xE0 && c <= 0xEF) {
        len = 3;
        if (c == 0xE0)
            lo = 0xA0; /* overlong below U+0800 */
        else if (c == 0xED)
            hi = 0x9F; /* U+D800..U+DFFF are surrogates */
    } else if (c >= 0xF0 && c <= 0xF4) {
        len = 4;
        if (c == 0xF0)
            lo = 0x90; /* overlong below U+10000 */
        else if (c == 0xF4)
            hi = 0x8F; /* past U+10FFFF */
    } else {
        return 0;
    }
    if (n < len || s[1] < lo || s[1] > hi)
        return 0;
    for (size_t i = 2; i < len; i++)
        if ((s[i] & 0xC0) != 0x80)
            return 0;
    return len;
}

size_t mt_sanitize(char *dst, size_t cap, const char *src, size_t n)
{
    static const char hex[] = "0123456789ABCDEF";
    if (!dst || cap == 0)
        return 0;
    const unsigned char *s = (const unsigned char *)(src ? src : "");
    if (!src)
        n = 0;
    size_t o = 0;
    for (size_t i = 0; i < n;) {
        unsigned char c = s[i];
        size_t keep = 0, escape = 0; /* bytes copied as they are / written as \xNN */
        if (c == '\n' || c == '\r') {
            if (o + 1 >= cap)
                break;
            dst[o++] = ' ';
            i++;
            continue;
        }
        if (c >= 0x20 && c < 0x7F)
            keep = 1;
        else if (c < 0x80)
            escape = 1; /* C0 controls and DEL */
        else if ((keep = utf8_len(s + i, n - i)) == 2 && c == 0xC2 && s[i + 1] < 0xA0)
            keep = 0, escape = 2; /* C1 controls U+0080..U+009F (0x9B is an 8-bit CSI) */
        else if (!keep)
            escape = 1;
        if (keep) {
            if (o + keep >= cap)
                break;
            memcpy(dst + o, s + i, keep);
            o += keep;
            i += keep;
            continue;
        }
        if (o + 4 * escape >= cap)
            break;
        for (size_t k = 0; k < escape; k++, i++) {
            dst[o++] = '\\';
            dst[o++] = 'x';
            dst[o++] = hex[s[i] >> 4];
            dst[o++] = hex[s[i] & 15];
        }
    }
    dst[o] = 0;
    return o;
}

int mt_diag_vset(mt_diag_t *d, int err, const char *fmt, va_list ap)
{
    if (!d)
        return err;
    /* Formatted apart from d->msg, so an argument may be d->msg itself; twice
     * the size, so the cut to d->msg happens at a character boundary. */
    char tmp[2 * sizeof d->msg];
    int n = vsnprintf(tmp, sizeof tmp, fmt, ap);
    if (n < 0)
        n = 0;
    mt_sanitize(d->msg, sizeof d->msg, tmp, (size_t)n < sizeof tmp ? (size_t)n : sizeof tmp - 1);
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
    /* The prefix (a path, usually) is capped so that the message after it
     * always shows; both parts are sanitised, and the final copy cuts at a
     * character boundary. */
    char tmp[2 * sizeof d->msg];
    size_t k = mt_sanitize(tmp, 320, prefix, strlen(prefix));
    tmp[k++] = ':';
    tmp[k++] = ' ';
    size_t m = strnlen(d->msg, sizeof d->msg - 1);
    memcpy(tmp + k, d->msg, m);
    mt_sanitize(d->msg, sizeof d->msg, tmp, k + m);
}
