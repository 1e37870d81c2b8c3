/* Project error codes and one-line diagnostics: one X-macro table gives code -> name -> message. */
#ifndef MT_CORE_ERROR_H
#define MT_CORE_ERROR_H

#include <stdarg.h>
#include <stddef.h>

/* Every fallible function returns 0 on success or one of these negative codes
 * (libuv style). The table is the single source of the code, its name and its
 * generic message; a function that fails also fills an mt_diag_t, when given
 * one, with a specific sentence naming the object and the problem. */
#define MT_ERROR_TABLE(X)                                                          \
    X(OK, 0, "success")                                                            \
    X(NOMEM, -1, "out of memory")                                                  \
    X(IO, -2, "input/output error")                                                \
    X(NOENT, -3, "no such file")                                                   \
    X(FORMAT, -4, "malformed file")                                                \
    X(UNSUPPORTED, -5, "unsupported feature")                                      \
    X(RANGE, -6, "value out of range")                                             \
    X(INVALID, -7, "invalid argument")                                             \
    X(LIMIT, -8, "size limit exceeded")                                            \
    X(VULKAN, -9, "Vulkan error")                                                  \
    X(NODEVICE, -10, "no suitable device")                                         \
    X(STALE, -11, "stale handle")                                                  \
    X(BUSY, -12, "resource busy")                                                  \
    X(EMPTY, -13, "nothing to do")                                                 \
    X(USAGE, -14, "wrong usage")                                                   \
    X(CANCELED, -15, "cancelled")

typedef enum mt_err {
#define MT__ERR_ENUM(name, code, msg) MT_ERR_##name = (code),
    MT_ERROR_TABLE(MT__ERR_ENUM)
#undef MT__ERR_ENUM
} mt_err_t;

/* Generic message and symbolic name of an error code; never NULL (unknown
 * codes map to "unknown error" / "UNKNOWN"). Thread-safe. */
const char *mt_strerror(int err);
const char *mt_err_name(int err);

/* A one-line diagnostic filled by the function that failed. Fixed-size so that
 * error paths never allocate. Zero-initialise it; `mt_diag_set` overwrites. */
typedef struct mt_diag {
    char msg[512];
} mt_diag_t;

/* Formats `fmt` into `d->msg` (truncating safely) and returns `err`, so a
 * failing function can `return mt_diag_set(d, MT_ERR_FORMAT, "line %u: ...", n);`.
 * `d` may be NULL. The result goes through mt_sanitize, so a message that
 * quotes input (a file name, a value, a parser's error text) is one line of
 * printable text whatever the input held. Thread-safe for distinct `d`. */
int mt_diag_set(mt_diag_t *d, int err, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* The same with a va_list, for functions that take a format of their own. */
int mt_diag_vset(mt_diag_t *d, int err, const char *fmt, va_list ap)
    __attribute__((format(printf, 3, 0)));

/* Prefixes the existing message with "prefix: " (e.g. the file name), also
 * sanitised. */
void mt_diag_prefix(mt_diag_t *d, const char *prefix);

/* Message hygiene: the one rule for text that quotes input before it reaches
 * a terminal, the journal or a log file. A file name, a config value or a
 * parser's error may hold ESC sequences (which retitle or clear a terminal),
 * other control bytes or malformed UTF-8; mt_diag_set, mt_diag_prefix,
 * cli_fail and mt_log pass everything through here, so no message can forget.
 * Copies `n` bytes of `src` (which may hold NULs) into `dst` (`cap` bytes,
 * always NUL-terminated when cap > 0):
 *   - valid UTF-8 that is not a control character is kept as is, so "²",
 *     "é" and "…" stay readable;
 *   - '\n' and '\r' become a space (a message is one line);
 *   - every other C0 control (tab included), DEL, the C1 controls
 *     U+0080..U+009F, and each byte of a malformed, overlong, surrogate or
 *     out-of-range sequence become the four characters "\xNN" (NN the
 *     byte in upper-case hex).
 * Output that does not fit is cut before a whole character or escape, never
 * inside one. Sanitising the result again gives the same text. Returns the
 * length written (without the NUL). JSON outputs do not use this: the JSON
 * writer escapes strings by JSON's own rules. Thread-safe. */
size_t mt_sanitize(char *dst, size_t cap, const char *src, size_t n);

#endif
