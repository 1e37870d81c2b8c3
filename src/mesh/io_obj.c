/* Wavefront OBJ reader: `v` positions and `f` polygons (fan-triangulated), the rest ignored. */
#include "mesh/io.h"

#include "mesh/io_internal.h"

#include <stdio.h>
#include <string.h>

/* What is read, and the rules:
 *  - `v x y z [w]` adds a vertex; anything after x y z (w, or the r g b that
 *    some exporters append) is ignored, not even parsed. Coordinates must be
 *    finite numbers.
 *  - `f a b c ...` with corners `v`, `v/vt`, `v//vn` or `v/vt/vn`; only `v` is
 *    used, vt/vn must be integers (or empty) but are not range-checked.
 *    Negative indices count back from the last vertex defined so far; 0 is an
 *    error; a positive index must name a vertex already defined (the OBJ rule
 *    that faces refer to earlier vertices). Polygons become the fan
 *    (c0, ci, ci+1). A face with fewer than 3 corners is an error.
 *  - `#` starts a comment anywhere; a '\' before the line break continues the
 *    statement on the next line; CRLF is fine; other statements (vt, vn, o, g,
 *    s, usemtl, mtllib, l, p, ...) are ignored. */

static int bad_index(io_text_t *t, io_tok_t tok, mt_diag_t *d)
{
    char q[IO_QUOTE_LEN];
    return mt_diag_set(d, MT_ERR_FORMAT,
                       "line %u: bad face corner '%s' (expected v, v/vt, v//vn or v/vt/vn)",
                       t->line, mesh__quote(tok, q));
}

/* Parses one corner token; *v gets the 0-based vertex. */
static int parse_corner(io_text_t *t, io_tok_t tok, uint32_t nv, uint32_t *v, mt_diag_t *d)
{
    /* Split at '/' into up to three parts. */
    io_tok_t part[3] = {{tok.s, 0}, {NULL, 0}, {NULL, 0}};
    int nparts = 1;
    for (size_t i = 0; i < tok.n; i++) {
        if (tok.s[i] == '/') {
            if (nparts == 3)
                return bad_index(t, tok, d);
            part[nparts].s = tok.s + i + 1;
            part[nparts].n = 0;
            nparts++;
        } else {
            part[nparts - 1].n++;
        }
    }
    int64_t idx;
    int r = mesh__parse_int(part[0], &idx);
    if (r != IO_NUM_OK)
        return bad_index(t, tok, d);
    for (int k = 1; k < nparts; k++) {
        int64_t ignored;
        if (part[k].n > 0 && mesh__parse_int(part[k], &ignored) != IO_NUM_OK)
            return bad_index(t, tok, d);
    }
    if (idx == 0)
        return mt_diag_set(d, MT_ERR_FORMAT,
                           "line %u: vertex index 0 is invalid (OBJ indices start at 1)", t->line);
    if (idx > 0) {
        if (idx > (int64_t)nv)
            return mt_diag_set(d, MT_ERR_RANGE,
                               "line %u: face refers to vertex %lld but only %u are defined",
                               t->line, (long long)idx, nv);
        *v = (uint32_t)(idx - 1);
    } else {
        if (-idx > (int64_t)nv)
            return mt_diag_set(
                d, MT_ERR_RANGE,
                "line %u: face refers to vertex %lld (relative) but only %u are defined", t->line,
                (long long)idx, nv);
        *v = (uint32_t)((int64_t)nv + idx);
    }
    return 0;
}

static int parse_vertex(io_text_t *t, io_builder_t *b, mt_diag_t *d)
{
    float xyz[3];
    for (int k = 0; k < 3; k++) {
        io_tok_t tok;
        if (!mesh__text_token(t, &tok))
            return mt_diag_set(d, MT_ERR_FORMAT, "line %u: vertex has %d coordinates, needs 3",
                               t->line, k);
        int r = mesh__parse_float(tok, &xyz[k]);
        if (r != IO_NUM_OK) {
            char q[IO_QUOTE_LEN];
            return mt_diag_set(d, MT_ERR_FORMAT,
                               r == IO_NUM_NONFINITE
                                   ? "line %u: vertex coordinate '%s' is not a finite float"
                                   : "line %u: bad number '%s' in vertex",
                               t->line, mesh__quote(tok, q));
        }
    }
    int err = mesh__builder_vertex(b, xyz[0], xyz[1], xyz[2]);
    if (err) {
        char where[32];
        snprintf(where, sizeof where, "line %u", t->line);
        return mesh__builder_fail(err, where, d);
    }
    return 0;
}

static int parse_face(io_text_t *t, io_builder_t *b, mt_diag_t *d)
{
    uint32_t first = 0, prev = 0, corners = 0;
    io_tok_t tok;
    while (mesh__text_token(t, &tok)) {
        uint32_t v = 0;
        int err = parse_corner(t, tok, b->nv, &v, d);
        if (err)
            return err;
        if (corners == 0) {
            first = v;
        } else if (corners >= 2) {
            err = mesh__builder_tri(b, first, prev, v);
            if (err) {
                char where[32];
                snprintf(where, sizeof where, "line %u", t->line);
                return mesh__builder_fail(err, where, d);
            }
        }
        prev = v;
        if (corners < UINT32_MAX)
            corners++;
    }
    if (corners < 3)
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: face has %u %s, needs at least 3", t->line,
                           corners, corners == 1 ? "vertex" : "vertices");
    return 0;
}

int mesh_read_obj(const char *data, size_t len, mesh_t *out, mt_diag_t *d)
{
    memset(out, 0, sizeof *out);
    io_text_t t;
    mesh__text_init(&t, data, len);
    t.hash_comments = true;
    t.continuation = true;
    io_builder_t b = {0};
    int err = 0;
    while (!mesh__text_at_end(&t)) {
        io_tok_t kw;
        if (mesh__text_token(&t, &kw)) {
            if (mesh__tok_eq(kw, "v"))
                err = parse_vertex(&t, &b, d);
            else if (mesh__tok_eq(kw, "f"))
                err = parse_face(&t, &b, d);
            if (err)
                break;
        }
        mesh__text_skip_line(&t);
    }
    if (err) {
        mesh__builder_free(&b);
        return err;
    }
    return mesh__builder_finish(&b, out, d);
}
