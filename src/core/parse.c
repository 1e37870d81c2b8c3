/* Strict decimal number parsing (the grammar in parse.h), shared by the text formats and the command line. */
#include "core/parse.h"

#include <stdlib.h>
#include <string.h>

static bool is_digit(char c) { return c >= '0' && c <= '9'; }

bool mt_parse_decimal(const char *s, size_t n, double *out)
{
    char buf[128];
    if (!s || n == 0 || n >= sizeof buf)
        return false;
    size_t i = 0, digits = 0;
    if (s[i] == '+' || s[i] == '-')
        i++;
    while (i < n && is_digit(s[i]))
        i++, digits++;
    if (i < n && s[i] == '.') {
        i++;
        while (i < n && is_digit(s[i]))
            i++, digits++;
    }
    if (!digits)
        return false;
    if (i < n && (s[i] == 'e' || s[i] == 'E')) {
        i++;
        if (i < n && (s[i] == '+' || s[i] == '-'))
            i++;
        if (i == n || !is_digit(s[i]))
            return false;
        while (i < n && is_digit(s[i]))
            i++;
    }
    if (i != n)
        return false;
    /* The grammar above is a subset of strtod's, so strtod reads all of it. */
    memcpy(buf, s, n);
    buf[n] = 0;
    *out = strtod(buf, NULL);
    return true;
}

bool mt_parse_decimal_str(const char *s, double *out)
{
    return s && mt_parse_decimal(s, strlen(s), out);
}
