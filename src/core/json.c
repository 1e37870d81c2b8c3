/* Minimal streaming JSON writer. */
#include "core/json.h"

#include <math.h>

void json_init(json_writer_t *w, FILE *f)
{
    w->f = f;
    w->depth = 0;
    w->need_comma[0] = false;
    w->after_key = false;
}

/* Called before every value or key: writes the separating comma unless the
 * value directly follows its key. */
static void sep(json_writer_t *w)
{
    if (w->after_key) {
        w->after_key = false;
        return;
    }
    if (w->need_comma[w->depth])
        fputc(',', w->f);
    w->need_comma[w->depth] = true;
}

static void open(json_writer_t *w, char c)
{
    sep(w);
    fputc(c, w->f);
    if (w->depth < 31)
        w->depth++;
    w->need_comma[w->depth] = false;
}

static void close_(json_writer_t *w, char c)
{
    fputc(c, w->f);
    if (w->depth > 0)
        w->depth--;
}

void json_begin_object(json_writer_t *w) { open(w, '{'); }
void json_end_object(json_writer_t *w) { close_(w, '}'); }
void json_begin_array(json_writer_t *w) { open(w, '['); }
void json_end_array(json_writer_t *w) { close_(w, ']'); }

static void write_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
        switch (*p) {
        case '"': fputs("\\\"", f); break;
        case '\\': fputs("\\\\", f); break;
        case '\n': fputs("\\n", f); break;
        case '\r': fputs("\\r", f); break;
        case '\t': fputs("\\t", f); break;
        default:
            if (*p < 0x20)
                fprintf(f, "\\u%04x", *p);
            else
                fputc(*p, f);
        }
    }
    fputc('"', f);
}

void json_key(json_writer_t *w, const char *key)
{
    sep(w);
    write_string(w->f, key);
    fputc(':', w->f);
    w->after_key = true;
}

void json_string(json_writer_t *w, const char *s)
{
    sep(w);
    write_string(w->f, s ? s : "");
}

void json_double(json_writer_t *w, double v)
{
    sep(w);
    if (!isfinite(v))
        fputs("null", w->f);
    else
        fprintf(w->f, "%.17g", v);
}

void json_int(json_writer_t *w, int64_t v)
{
    sep(w);
    fprintf(w->f, "%lld", (long long)v);
}

void json_bool(json_writer_t *w, bool v)
{
    sep(w);
    fputs(v ? "true" : "false", w->f);
}

void json_null(json_writer_t *w)
{
    sep(w);
    fputs("null", w->f);
}

void json_float_array(json_writer_t *w, const float *v, uint32_t n)
{
    json_begin_array(w);
    for (uint32_t i = 0; i < n; i++) {
        sep(w);
        if (!isfinite(v[i]))
            fputs("null", w->f);
        else
            fprintf(w->f, "%.9g", (double)v[i]);
    }
    json_end_array(w);
}

void json_u32_array(json_writer_t *w, const uint32_t *v, uint32_t n)
{
    json_begin_array(w);
    for (uint32_t i = 0; i < n; i++) {
        sep(w);
        fprintf(w->f, "%u", v[i]);
    }
    json_end_array(w);
}
