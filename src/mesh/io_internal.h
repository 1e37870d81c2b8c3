/* Private helpers of the mesh readers: bounded text cursor, exact numbers, mesh builder. */
#ifndef MT_MESH_IO_INTERNAL_H
#define MT_MESH_IO_INTERNAL_H

#include "core/error.h"
#include "mesh/mesh.h"

#include <math.h>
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

/* The sRGB transfer function (IEC 61966-2-1) inverted: an 8-bit or [0,1]
 * display colour from a file to the linear value mesh_appearance_t holds. */
static inline float mesh__srgb_to_linear(float c)
{
    c = c < 0.0f ? 0.0f : (c > 1.0f ? 1.0f : c);
    return c <= 0.04045f ? c / 12.92f : powf((c + 0.055f) / 1.055f, 2.4f);
}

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
    /* Optional attributes, absent (NULL) until a reader first needs them;
     * once there, they grow with the positions / triangles. */
    float *col;          /* vcap×4 linear RGBA (mesh__builder_enable_colors) */
    uint32_t *tri_uv;    /* tcap×3 indices into uv (mesh__builder_enable_face_uv) */
    uint32_t *tri_mat;   /* tcap material indices (mesh__builder_enable_face_material) */
    float *uv;           /* uvcap×2 texture coordinates */
    uint32_t nuv, uvcap;
    uint32_t uv_none;    /* index of the (0,0) coordinate for corners without one (made by enable_face_uv) */
    mesh_appearance_t look; /* materials, images and the warning, moved into the mesh by finish */
} io_builder_t;

/* Allocate an attribute for everything added so far (white / no uv / material 0)
 * and from then on with every vertex / triangle. Return 0, MT_ERR_NOMEM. */
int mesh__builder_enable_colors(io_builder_t *b);
int mesh__builder_enable_face_uv(io_builder_t *b);
int mesh__builder_enable_face_material(io_builder_t *b);
/* Appends a texture coordinate (v already flipped to the top-left origin).
 * Returns 0, MT_ERR_LIMIT or MT_ERR_NOMEM. */
int mesh__builder_uv(io_builder_t *b, float u, float v);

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
    if (b->col) {
        float *c = b->col + 4 * (size_t)b->nv;
        c[0] = c[1] = c[2] = c[3] = 1.0f;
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
    if (b->tri_uv) {
        uint32_t *u = b->tri_uv + 3 * (size_t)b->nt;
        u[0] = u[1] = u[2] = b->uv_none;
    }
    if (b->tri_mat)
        b->tri_mat[b->nt] = 0;
    uint32_t *f = b->tri + 3 * (size_t)b->nt++;
    f[0] = i;
    f[1] = j;
    f[2] = k;
    return 0;
}

/* Sets the texture coordinates / material of the triangle added last. */
static inline void mesh__builder_last_uv(io_builder_t *b, uint32_t i, uint32_t j, uint32_t k)
{
    uint32_t *u = b->tri_uv + 3 * (size_t)(b->nt - 1);
    u[0] = i;
    u[1] = j;
    u[2] = k;
}

static inline void mesh__builder_last_material(io_builder_t *b, uint32_t m)
{
    b->tri_mat[b->nt - 1] = m;
}

/* ---- files next to the model and images (io_image.c) ---- */

/* Reads `rel`, a file name written inside a model (an MTL library, a
 * texture), from the folder `base_dir`: only plain relative paths that stay
 * inside it (no absolute path, drive or URI scheme, no "..", no symbolic link
 * out), regular files of 1..max_bytes bytes. *data is malloc'd (one spare
 * NUL byte). Returns 0, MT_ERR_NOENT (missing), MT_ERR_UNSUPPORTED (a path
 * that is not allowed), MT_ERR_LIMIT, MT_ERR_IO, ... with `d` naming `rel`. */
int mesh__read_relative(const char *base_dir, const char *rel, size_t max_bytes, char **data, size_t *len,
                        mt_diag_t *d);
/* Appends a non-fatal problem to a->warning ("; " between them, as far as it holds). */
void mesh__look_warn(mesh_appearance_t *a, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Largest image file read from disk (a PNG or JPEG within the pixel limits is far smaller). */
#define IO_MAX_IMAGE_FILE_BYTES ((size_t)256 << 20)

#endif
