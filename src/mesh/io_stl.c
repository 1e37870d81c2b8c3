/* STL reader (ASCII and binary): a triangle soup with three new vertices per facet. */
#include "mesh/io.h"

#include "mesh/io_internal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>

/* Which flavour: binary when the size is exactly 84 + 50·n for the count n
 * at byte 80 (binary headers are free text and often start with "solid");
 * otherwise ASCII when the file starts with "solid" and has no NUL byte in
 * its first 84 bytes; otherwise binary, which then reports a size mismatch
 * if the file is too short (extra trailing bytes are ignored). ASCII
 * keywords are case-insensitive, facet normals are skipped unparsed (some
 * writers put "nan" there), every facet must have exactly three vertices and
 * the file must end with "endsolid" (several solids in a row are read as one). */

#define STL_HEADER 80
#define STL_RECORD 50

static uint32_t le32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static float lef32(const unsigned char *p)
{
    uint32_t u = le32(p);
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

static int read_binary(const unsigned char *data, size_t len, io_builder_t *b, mt_diag_t *d)
{
    if (len < STL_HEADER + 4)
        return mt_diag_set(d, MT_ERR_FORMAT,
                           "%zu bytes is too short for a binary STL (84-byte header) and the file "
                           "does not start with 'solid'",
                           len);
    uint64_t n = le32(data + STL_HEADER);
    uint64_t need = STL_HEADER + 4 + STL_RECORD * n;
    if (need > len)
        return mt_diag_set(d, MT_ERR_FORMAT,
                           "binary STL says %llu triangles (%llu bytes) but the file has %zu bytes",
                           (unsigned long long)n, (unsigned long long)need, len);
    if (3 * n > MESH_MAX_VERTICES)
        return mt_diag_set(d, MT_ERR_LIMIT, "%llu triangles need more than %u vertices",
                           (unsigned long long)n, MESH_MAX_VERTICES);
    int err = mesh__builder_reserve(b, 3 * n, n);
    if (err)
        return mesh__builder_fail(err, "header", d);
    const unsigned char *r = data + STL_HEADER + 4;
    for (uint32_t t = 0; t < n; t++, r += STL_RECORD) {
        for (int c = 0; c < 3; c++) {
            const unsigned char *v = r + 12 + 12 * c; /* after the normal */
            float x = lef32(v), y = lef32(v + 4), z = lef32(v + 8);
            if (!isfinite(x) || !isfinite(y) || !isfinite(z))
                return mt_diag_set(d, MT_ERR_FORMAT,
                                   "byte %zu: triangle %u has a non-finite coordinate",
                                   (size_t)(v - data), t);
            (void)mesh__builder_vertex(b, x, y, z); /* reserved */
        }
        (void)mesh__builder_tri(b, 3 * t, 3 * t + 1, 3 * t + 2);
    }
    return 0;
}

static int expect(io_text_t *t, const char *word, mt_diag_t *d)
{
    io_tok_t tok;
    char q[IO_QUOTE_LEN];
    if (!mesh__text_token_any(t, &tok))
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: file ends where '%s' was expected", t->line,
                           word);
    if (!mesh__tok_ieq(tok, word))
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: expected '%s', found '%s'", t->line, word,
                           mesh__quote(tok, q));
    return 0;
}

static int read_facet(io_text_t *t, io_builder_t *b, uint32_t facet, mt_diag_t *d)
{
    char q[IO_QUOTE_LEN];
    io_tok_t tok;
    int err = expect(t, "normal", d);
    for (int k = 0; k < 3 && !err; k++)
        if (!mesh__text_token_any(t, &tok))
            err =
                mt_diag_set(d, MT_ERR_FORMAT, "line %u: file ends inside facet %u", t->line, facet);
    if (!err)
        err = expect(t, "outer", d);
    if (!err)
        err = expect(t, "loop", d);
    if (err)
        return err;
    uint32_t corners = 0;
    for (;;) {
        if (!mesh__text_token_any(t, &tok))
            return mt_diag_set(d, MT_ERR_FORMAT, "line %u: file ends inside facet %u", t->line,
                               facet);
        if (mesh__tok_ieq(tok, "endloop"))
            break;
        if (!mesh__tok_ieq(tok, "vertex"))
            return mt_diag_set(d, MT_ERR_FORMAT,
                               "line %u: expected 'vertex' or 'endloop', found '%s'", t->line,
                               mesh__quote(tok, q));
        if (corners == 3)
            return mt_diag_set(
                d, MT_ERR_FORMAT,
                "line %u: facet %u has more than 3 vertices (STL facets are triangles)", t->line,
                facet);
        float xyz[3];
        for (int k = 0; k < 3; k++) {
            if (!mesh__text_token_any(t, &tok))
                return mt_diag_set(d, MT_ERR_FORMAT, "line %u: file ends inside facet %u", t->line,
                                   facet);
            int r = mesh__parse_float(tok, &xyz[k]);
            if (r != IO_NUM_OK)
                return mt_diag_set(
                    d, MT_ERR_FORMAT,
                    r == IO_NUM_NONFINITE
                        ? "line %u: coordinate '%s' in facet %u is not a finite float"
                        : "line %u: bad number '%s' in facet %u",
                    t->line, mesh__quote(tok, q), facet);
        }
        err = mesh__builder_vertex(b, xyz[0], xyz[1], xyz[2]);
        if (err) {
            char where[32];
            snprintf(where, sizeof where, "line %u", t->line);
            return mesh__builder_fail(err, where, d);
        }
        corners++;
    }
    if (corners != 3)
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: facet %u has %u vertices, needs 3", t->line,
                           facet, corners);
    err = expect(t, "endfacet", d);
    if (err)
        return err;
    err = mesh__builder_tri(b, b->nv - 3, b->nv - 2, b->nv - 1);
    if (err) {
        char where[32];
        snprintf(where, sizeof where, "line %u", t->line);
        return mesh__builder_fail(err, where, d);
    }
    return 0;
}

static int read_ascii(const char *data, size_t len, io_builder_t *b, mt_diag_t *d)
{
    io_text_t t;
    mesh__text_init(&t, data, len);
    io_tok_t tok;
    char q[IO_QUOTE_LEN];
    uint32_t facet = 0;
    bool in_solid = false;
    while (mesh__text_token_any(&t, &tok)) {
        if (!in_solid) {
            if (!mesh__tok_ieq(tok, "solid"))
                return mt_diag_set(d, MT_ERR_FORMAT, "line %u: expected 'solid', found '%s'",
                                   t.line, mesh__quote(tok, q));
            mesh__text_skip_line(&t); /* the solid's name */
            in_solid = true;
        } else if (mesh__tok_ieq(tok, "facet")) {
            int err = read_facet(&t, b, facet, d);
            if (err)
                return err;
            facet++;
        } else if (mesh__tok_ieq(tok, "endsolid")) {
            mesh__text_skip_line(&t);
            in_solid = false;
        } else {
            return mt_diag_set(d, MT_ERR_FORMAT,
                               "line %u: expected 'facet' or 'endsolid', found '%s'", t.line,
                               mesh__quote(tok, q));
        }
    }
    if (in_solid)
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: file ends before 'endsolid'", t.line);
    return 0;
}

static bool is_ascii_stl(const char *data, size_t len)
{
    size_t i = 0;
    while (i < len && (data[i] == ' ' || data[i] == '\t' || data[i] == '\r' || data[i] == '\n'))
        i++;
    if (len - i < 5 || strncasecmp(data + i, "solid", 5) != 0)
        return false;
    size_t lim = len < STL_HEADER + 4 ? len : STL_HEADER + 4;
    return memchr(data, 0, lim) == NULL;
}

int mesh_read_stl(const char *data, size_t len, mesh_t *out, mt_diag_t *d)
{
    memset(out, 0, sizeof *out);
    if (!data)
        data = "";
    io_builder_t b = {0};
    int err;
    const unsigned char *u = (const unsigned char *)data;
    bool exact_binary =
        len >= STL_HEADER + 4 &&
        (uint64_t)STL_HEADER + 4 + (uint64_t)STL_RECORD * le32(u + STL_HEADER) == len;
    if (!exact_binary && is_ascii_stl(data, len))
        err = read_ascii(data, len, &b, d);
    else
        err = read_binary(u, len, &b, d);
    if (err) {
        mesh__builder_free(&b);
        return err;
    }
    return mesh__builder_finish(&b, out, d);
}
