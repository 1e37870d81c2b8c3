/* Strict decimal numbers for every text format and option (replay scripts, the kiosk config, --tolerance): one grammar, no hex, no inf/nan. */
#ifndef MT_CORE_PARSE_H
#define MT_CORE_PARSE_H

#include <stdbool.h>
#include <stddef.h>

/* Parses exactly `n` bytes at `s` as a plain decimal number:
 *   [+-] digits [. digits] [(e|E) [+-] digits]
 * with at least one digit before or after the point (so "5", "-0.25", ".5",
 * "5." and "1e-3" are numbers). Rejected: an empty token, blanks anywhere,
 * hex ("0x10", which strtod would take), "inf", "nan", trailing junk, and
 * tokens of 128 bytes or more. A number too large for a double gives ±HUGE_VAL
 * and true: the caller range-checks with isfinite (so the message can say
 * "out of range" rather than "not a number"). Thread-safe. */
bool mt_parse_decimal(const char *s, size_t n, double *out);

/* The same for a NUL-terminated string. */
bool mt_parse_decimal_str(const char *s, double *out);

#endif
