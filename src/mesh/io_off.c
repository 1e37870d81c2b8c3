/* OFF reader: [ST][C][N]OFF headers, COFF vertex colours, polygons fan-triangulated. */
#include "mesh/io.h"

#include "mesh/io_internal.h"

#include <stdio.h>
#include <string.h>

/* The rules:
 *  - Header keyword [ST][C][N]OFF, optional (a file may start with the counts);
 *    the counts "nv nf [ne]" may follow on the same line, even glued to the
 *    keyword ("OFF8 6 12"). 4OFF / nOFF (other dimensions) and "OFF BINARY"
 *    are refused as unsupported.
 *  - '#' comments anywhere, blank lines and any blanks (spaces, tabs, CR).
 *  - One vertex per line: the first three numbers are x y z. With a C in the
 *    keyword (COFF, CNOFF...) a colour follows them (after the normal, with
 *    N): r g b [a], sRGB, as floats in [0,1] or, when any value of the file
 *    is above 1, as bytes 0..255 (both are written in the wild); it is made
 *    linear. Whatever else follows on the line is ignored.
 *  - One face per line: "n i0 ... i(n-1)", 0-based indices, then an optional
 *    colour that is ignored. A face with n < 3 is an error (not skipped): an OFF
 *    file that declares nf faces should have nf usable faces, and silently
 *    dropping some would change the face count the file promises.
 *  - Anything after the last face is ignored. */

/* What the keyword says a vertex line holds besides x y z. */
typedef struct off_layout {
    bool color, normal;
} off_layout_t;

/* Splits a header keyword. Returns 0 and sets *rest to what follows "OFF"
 * within the token, 1 when the token is not a keyword, or a negative error. */
static int parse_keyword(io_tok_t tok, io_tok_t *rest, off_layout_t *lay, uint32_t line, mt_diag_t *d)
{
    size_t i = 0;
    if (tok.n >= 2 && tok.s[0] == 'S' && tok.s[1] == 'T')
        i = 2;
    if (i < tok.n && tok.s[i] == 'C') {
        lay->color = true;
        i++;
    }
    if (i < tok.n && tok.s[i] == 'N') {
        lay->normal = true;
        i++;
    }
    bool other_dim = false;
    if (i < tok.n && (tok.s[i] == '4' || tok.s[i] == 'n')) {
        other_dim = true;
        i++;
    }
    if (tok.n - i < 3 || memcmp(tok.s + i, "OFF", 3) != 0) {
        *lay = (off_layout_t){0};
        return 1;
    }
    if (other_dim)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "line %u: only 3D OFF is supported (header '%.*s')", line, (int)(i + 3),
                           tok.s);
    rest->s = tok.s + i + 3;
    rest->n = tok.n - i - 3;
    return 0;
}

static int parse_count(io_tok_t tok, uint32_t line, const char *what, int64_t *out, mt_diag_t *d)
{
    char q[IO_QUOTE_LEN];
    if (mesh__parse_int(tok, out) != IO_NUM_OK || *out < 0)
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: bad %s count '%s' in the header", line, what,
                           mesh__quote(tok, q));
    return 0;
}

/* Next token, skipping blank and comment lines. */
static bool next_token(io_text_t *t, io_tok_t *tok)
{
    return mesh__text_token_any(t, tok);
}

static int read_header(io_text_t *t, int64_t *nv, int64_t *nf, off_layout_t *lay, mt_diag_t *d)
{
    io_tok_t tok, rest = {NULL, 0};
    if (!next_token(t, &tok))
        return mt_diag_set(d, MT_ERR_EMPTY, "no OFF header (file is blank)");
    int r = parse_keyword(tok, &rest, lay, t->line, d);
    if (r < 0)
        return r;
    bool have_keyword = r == 0;
    if (!have_keyword) {
        int64_t probe;
        char q[IO_QUOTE_LEN];
        if (mesh__parse_int(tok, &probe) != IO_NUM_OK)
            return mt_diag_set(d, MT_ERR_FORMAT, "line %u: expected an OFF header, found '%s'",
                               t->line, mesh__quote(tok, q));
        rest = tok; /* headerless: the first token is the vertex count */
    }
    if (rest.n == 0) {
        if (!next_token(t, &rest))
            return mt_diag_set(d, MT_ERR_FORMAT, "line %u: file ends before the vertex count",
                               t->line);
        if (have_keyword && mesh__tok_eq(rest, "BINARY"))
            return mt_diag_set(d, MT_ERR_UNSUPPORTED, "line %u: binary OFF is not supported",
                               t->line);
    }
    int err = parse_count(rest, t->line, "vertex", nv, d);
    if (err)
        return err;
    if (!next_token(t, &tok))
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: file ends before the face count", t->line);
    err = parse_count(tok, t->line, "face", nf, d);
    if (err)
        return err;
    /* The edge count, when present, is on the same line as the face count; it is ignored. */
    if (mesh__text_token(t, &tok)) {
        int64_t ne;
        err = parse_count(tok, t->line, "edge", &ne, d);
        if (err)
            return err;
    }
    if (!mesh__text_line_empty(t)) {
        char q[IO_QUOTE_LEN];
        mesh__text_token(t, &tok);
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: unexpected '%s' after the header counts",
                           t->line, mesh__quote(tok, q));
    }
    mesh__text_skip_line(t);
    return 0;
}

/* Reads the colour after x y z (and the normal): 3 or 4 numbers into rgba
 * (alpha 1 when absent); false when the line does not hold one. */
static bool read_color(io_text_t *t, const off_layout_t *lay, float rgba[4], float *max)
{
    io_tok_t tok;
    float skip;
    for (int k = 0; lay->normal && k < 3; k++)
        if (!mesh__text_token(t, &tok) || mesh__parse_float(tok, &skip) != IO_NUM_OK)
            return false;
    int n = 0;
    rgba[3] = -1.0f;
    while (n < 4 && mesh__text_token(t, &tok)) {
        if (mesh__parse_float(tok, &rgba[n]) != IO_NUM_OK || rgba[n] < 0.0f)
            return false;
        n++;
    }
    if (n < 3)
        return false;
    for (int k = 0; k < n; k++)
        *max = rgba[k] > *max ? rgba[k] : *max;
    return true;
}

static int read_vertices(io_text_t *t, io_builder_t *b, uint32_t nv, const off_layout_t *lay, mt_diag_t *d)
{
    float max = 0.0f;
    for (uint32_t i = 0; i < nv; i++) {
        io_tok_t tok;
        if (!next_token(t, &tok))
            return mt_diag_set(d, MT_ERR_FORMAT, "line %u: file ends after %u of %u vertices",
                               t->line, i, nv);
        float xyz[3];
        for (int k = 0; k < 3; k++) {
            if (k > 0 && !mesh__text_token(t, &tok))
                return mt_diag_set(d, MT_ERR_FORMAT,
                                   "line %u: vertex %u has %d coordinates, needs 3", t->line, i, k);
            int r = mesh__parse_float(tok, &xyz[k]);
            if (r != IO_NUM_OK) {
                char q[IO_QUOTE_LEN];
                return mt_diag_set(
                    d, MT_ERR_FORMAT,
                    r == IO_NUM_NONFINITE
                        ? "line %u: coordinate '%s' of vertex %u is not a finite float"
                        : "line %u: bad number '%s' in vertex %u",
                    t->line, mesh__quote(tok, q), i);
            }
        }
        /* Reserved up front, so this cannot fail. */
        (void)mesh__builder_vertex(b, xyz[0], xyz[1], xyz[2]);
        if (lay->color && b->col) {
            /* -1: no colour on this line (white), or no alpha (opaque); scaled below. */
            float rgba[4];
            if (!read_color(t, lay, rgba, &max))
                rgba[0] = rgba[1] = rgba[2] = rgba[3] = -1.0f;
            memcpy(b->col + 4 * (size_t)i, rgba, sizeof rgba);
        }
        mesh__text_skip_line(t); /* normal / colour / texture coordinate */
    }
    if (!b->col)
        return 0;
    /* Bytes or floats is a property of the file, not of one vertex. */
    float scale = max > 1.0f ? 1.0f / 255.0f : 1.0f;
    for (uint32_t i = 0; i < nv; i++) {
        float *c = b->col + 4 * (size_t)i;
        for (int k = 0; k < 3; k++)
            c[k] = c[k] < 0.0f ? 1.0f : mesh__srgb_to_linear(c[k] * scale);
        c[3] = c[3] < 0.0f ? 1.0f : c[3] * scale > 1.0f ? 1.0f : c[3] * scale;
    }
    return 0;
}

static int read_faces(io_text_t *t, io_builder_t *b, uint32_t nv, uint32_t nf, mt_diag_t *d)
{
    char q[IO_QUOTE_LEN];
    for (uint32_t i = 0; i < nf; i++) {
        io_tok_t tok;
        if (!next_token(t, &tok))
            return mt_diag_set(d, MT_ERR_FORMAT, "line %u: file ends after %u of %u faces", t->line,
                               i, nf);
        int64_t n;
        if (mesh__parse_int(tok, &n) != IO_NUM_OK)
            return mt_diag_set(d, MT_ERR_FORMAT, "line %u: bad vertex count '%s' in face %u",
                               t->line, mesh__quote(tok, q), i);
        if (n < 3)
            return mt_diag_set(d, MT_ERR_FORMAT,
                               "line %u: face %u has %lld vertices, needs at least 3", t->line, i,
                               (long long)n);
        uint32_t first = 0, prev = 0;
        for (int64_t k = 0; k < n; k++) {
            if (!mesh__text_token(t, &tok))
                return mt_diag_set(d, MT_ERR_FORMAT,
                                   "line %u: face %u lists %lld vertices but has only %lld indices",
                                   t->line, i, (long long)n, (long long)k);
            int64_t v;
            if (mesh__parse_int(tok, &v) != IO_NUM_OK)
                return mt_diag_set(d, MT_ERR_FORMAT, "line %u: bad vertex index '%s' in face %u",
                                   t->line, mesh__quote(tok, q), i);
            if (v < 0 || v >= (int64_t)nv)
                return mt_diag_set(d, MT_ERR_RANGE,
                                   "line %u: face %u refers to vertex %lld but only %u are defined",
                                   t->line, i, (long long)v, nv);
            if (k == 0) {
                first = (uint32_t)v;
            } else if (k >= 2) {
                int err = mesh__builder_tri(b, first, prev, (uint32_t)v);
                if (err) {
                    char where[32];
                    snprintf(where, sizeof where, "line %u", t->line);
                    return mesh__builder_fail(err, where, d);
                }
            }
            prev = (uint32_t)v;
        }
        mesh__text_skip_line(t); /* face colour */
    }
    return 0;
}

int mesh_read_off(const char *data, size_t len, mesh_t *out, mt_diag_t *d)
{
    memset(out, 0, sizeof *out);
    io_text_t t;
    mesh__text_init(&t, data, len);
    t.hash_comments = true;
    int64_t nv, nf;
    off_layout_t lay = {0};
    int err = read_header(&t, &nv, &nf, &lay, d);
    if (err)
        return err;
    if (nv > MESH_MAX_VERTICES || nf > MESH_MAX_FACES)
        return mt_diag_set(d, MT_ERR_LIMIT,
                           "header says %lld vertices and %lld faces (limits %u and %u)",
                           (long long)nv, (long long)nf, MESH_MAX_VERTICES, MESH_MAX_FACES);
    /* A vertex takes at least 6 bytes ("0 0 0\n") and a face at least 8
     * ("3 0 1 2\n"), so a header cannot make us allocate more than the rest
     * of the file could describe. */
    uint64_t left = (uint64_t)(t.end - t.p);
    if ((uint64_t)nv * 6 + (uint64_t)nf * 8 > left + 1)
        return mt_diag_set(d, MT_ERR_FORMAT,
                           "header says %lld vertices and %lld faces but only %llu bytes follow",
                           (long long)nv, (long long)nf, (unsigned long long)left);
    io_builder_t b = {0};
    err = mesh__builder_reserve(&b, (uint64_t)nv, (uint64_t)nf);
    if (err) {
        mesh__builder_free(&b);
        return mesh__builder_fail(err, "header", d);
    }
    if (lay.color && (err = mesh__builder_enable_colors(&b)) != 0) {
        mesh__builder_free(&b);
        return mesh__builder_fail(err, "header", d);
    }
    err = read_vertices(&t, &b, (uint32_t)nv, &lay, d);
    if (!err)
        err = read_faces(&t, &b, (uint32_t)nv, (uint32_t)nf, d);
    if (err) {
        mesh__builder_free(&b);
        return err;
    }
    return mesh__builder_finish(&b, out, d);
}
