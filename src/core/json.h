/* Minimal streaming JSON writer for the command-line tools' machine-readable output. */
#ifndef MT_CORE_JSON_H
#define MT_CORE_JSON_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

/* Writes compact, valid JSON to a FILE*. Commas and nesting are tracked here
 * so callers just emit keys and values in order. Non-finite doubles become
 * null (JSON has no NaN). Not thread-safe; one writer per stream. */
typedef struct json_writer {
    FILE *f;
    int depth;
    bool need_comma[32];
    bool after_key;
} json_writer_t;

void json_init(json_writer_t *w, FILE *f);
void json_begin_object(json_writer_t *w);
void json_end_object(json_writer_t *w);
void json_begin_array(json_writer_t *w);
void json_end_array(json_writer_t *w);
void json_key(json_writer_t *w, const char *key);
void json_string(json_writer_t *w, const char *s);
void json_double(json_writer_t *w, double v);
void json_int(json_writer_t *w, int64_t v);
void json_bool(json_writer_t *w, bool v);
void json_null(json_writer_t *w);
/* Convenience: array of n floats / uint32. */
void json_float_array(json_writer_t *w, const float *v, uint32_t n);
void json_u32_array(json_writer_t *w, const uint32_t *v, uint32_t n);

#endif
