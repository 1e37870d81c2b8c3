/* Private helpers of the mesh readers: bounded text cursor, exact numbers, mesh builder. */
#ifndef MT_MESH_IO_INTERNAL_H
#define MT_MESH_IO_INTERNAL_H

#include "core/error.h"
#include "mesh/mesh.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Nothing here assumes the input is NUL-terminated: every helper stops at
 * `end`. Numbers are copied into a small local buffer before strtof/strtod so
 * that they parse exactly like the C library does (bit-exact round trips of
 * "%.9g" output) without ever reading past the data. The C numeric locale is
 * assumed (the app never changes LC_NUMERIC). */

/* A token: `n` bytes at `s`, not NUL-terminated. */
typedef struct io_tok {
    const char *s;
    size_t n;
} io_tok_t;

/* A cursor over text. `line` is the 1-based line of `p`. */
typedef struct io_text {
    const char *p;
    const char *end;
    uint32_t line;
    bool hash_comments; /* '#' at the start of a token comments out the rest of the line */
    bool continuation;  /* a '\' right before the line break joins the next line (OBJ) */
} io_text_t;

void mesh__text_init(io_text_t *t, const char *data, size_t len);
/* Next token on the current line; false at the end of the line (or of the data,
 * or at a comment). Does not consume the line break. */
bool mesh__text_token(io_text_t *t, io_tok_t *tok);
/* Next token anywhere (crosses line breaks); false at the end of the data. */
bool mesh__text_token_any(io_text_t *t, io_tok_t *tok);
/* Moves past the next line break (or to the end). */
void mesh__text_skip_line(io_text_t *t);
/* True when only blanks (and a comment) remain on the current line. */
bool mesh__text_line_empty(io_text_t *t);
bool mesh__text_at_end(const io_text_t *t);

bool mesh__tok_eq(io_tok_t tok, const char *word);  /* exact */
bool mesh__tok_ieq(io_tok_t tok, const char *word); /* ASCII case-insensitive */

/* Results of the number parsers. */
enum {
    IO_NUM_OK = 0,
    IO_NUM_SYNTAX = 1,    /* not a number (or trailing garbage, or too long) */
    IO_NUM_NONFINITE = 2, /* nan / inf, or overflows the destination type */
};
/* The whole token must be the number. Float: strtof (so decimal → float is
 * correctly rounded once); double: strtod. Both reject NaN and infinities. */
int mesh__parse_float(io_tok_t tok, float *out);
int mesh__parse_double(io_tok_t tok, double *out);
/* Decimal integer with optional sign; IO_NUM_NONFINITE when it overflows int64. */
int mesh__parse_int(io_tok_t tok, int64_t *out);

/* Printable, bounded copy of a token for messages ("abc", "1.#IND", "x\?y...").
 * Returns `buf`. */
#define IO_QUOTE_LEN 48
const char *mesh__quote(io_tok_t tok, char buf[IO_QUOTE_LEN]);

/* Growable vertex/triangle arrays that become a mesh_t. Growth is checked
 * against MESH_MAX_* so a hostile file cannot ask for more than the limits,
 * and the data itself bounds how much a reader can add. */
typedef struct io_builder {
    float *pos;
    uint32_t *tri;
    uint32_t nv, nt;     /* vertices, triangles */
    uint32_t vcap, tcap; /* capacities, in vertices / triangles */
} io_builder_t;

/* Ensure room for `n` vertices / triangles in total (not additional). Returns
 * 0, MT_ERR_LIMIT or MT_ERR_NOMEM. */
int mesh__builder_reserve(io_builder_t *b, uint64_t vertices, uint64_t triangles);
int mesh__builder_grow_vertices(io_builder_t *b);
int mesh__builder_grow_tris(io_builder_t *b);
void mesh__builder_free(io_builder_t *b);
/* Moves the arrays into *out after checking that there is at least one
 * triangle and that the result passes mesh_validate. On failure frees
 * everything, leaves *out empty and fills `d`. */
int mesh__builder_finish(io_builder_t *b, mesh_t *out, mt_diag_t *d);
/* Message for a failed builder add (MT_ERR_LIMIT or MT_ERR_NOMEM). `where`
 * is e.g. "line 12" or "byte 84". */
int mesh__builder_fail(int err, const char *where, mt_diag_t *d);

static inline int mesh__builder_vertex(io_builder_t *b, float x, float y, float z)
{
    if (b->nv == b->vcap) {
        int err = mesh__builder_grow_vertices(b);
        if (err)
            return err;
    }
    float *p = b->pos + 3 * (size_t)b->nv++;
    p[0] = x;
    p[1] = y;
    p[2] = z;
    return 0;
}

static inline int mesh__builder_tri(io_builder_t *b, uint32_t i, uint32_t j, uint32_t k)
{
    if (b->nt == b->tcap) {
        int err = mesh__builder_grow_tris(b);
        if (err)
            return err;
    }
    uint32_t *f = b->tri + 3 * (size_t)b->nt++;
    f[0] = i;
    f[1] = j;
    f[2] = k;
    return 0;
}

#endif
