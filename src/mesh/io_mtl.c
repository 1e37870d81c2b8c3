/* Wavefront MTL reader: newmtl, Kd, d / Tr, map_Kd and map_d into base-colour materials. */
#include "mesh/io.h"

#include "mesh/io_internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* map_* options and how many arguments each takes (at most; the -o -s -t
 * vectors take 1 to 3 numbers). */
static int option_args(io_tok_t tok, bool *vector)
{
    static const struct {
        const char *name;
        int args;
        bool vector;
    } opts[] = {
        {"-blendu", 1, false}, {"-blendv", 1, false}, {"-bm", 1, false}, {"-boost", 1, false},
        {"-cc", 1, false},     {"-clamp", 1, false},  {"-imfchan", 1, false}, {"-mm", 2, false},
        {"-o", 3, true},       {"-s", 3, true},       {"-t", 3, true},        {"-texres", 1, false},
    };
    for (size_t i = 0; i < sizeof opts / sizeof opts[0]; i++)
        if (mesh__tok_eq(tok, opts[i].name)) {
            *vector = opts[i].vector;
            return opts[i].args;
        }
    return -1;
}

/* "map_Kd [options] file": the file name (the rest of the line, blanks kept)
 * and whether -clamp on was given. */
static int parse_map(io_text_t *t, char *file, size_t cap, bool *clamp, mt_diag_t *d)
{
    io_tok_t tok;
    *clamp = false;
    file[0] = 0;
    size_t n = 0;
    bool in_name = false;
    while (mesh__text_token(t, &tok)) {
        bool vector = false;
        int args = in_name ? -1 : option_args(tok, &vector);
        if (args >= 0) {
            bool is_clamp = mesh__tok_eq(tok, "-clamp");
            for (int k = 0; k < args; k++) {
                io_text_t save = *t;
                io_tok_t arg;
                if (!mesh__text_token(t, &arg))
                    return mt_diag_set(d, MT_ERR_FORMAT, "line %u: texture option without its value", t->line);
                float f;
                if (vector && k > 0 && mesh__parse_float(arg, &f) != IO_NUM_OK) {
                    *t = save; /* the vector ended early: this is the next word */
                    break;
                }
                if (is_clamp)
                    *clamp = mesh__tok_ieq(arg, "on");
            }
            continue;
        }
        in_name = true;
        if (n && n + 1 < cap)
            file[n++] = ' ';
        size_t k = tok.n < cap - 1 - n ? tok.n : cap - 1 - n;
        memcpy(file + n, tok.s, k);
        n += k;
        file[n] = 0;
    }
    if (!in_name)
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: texture map without a file name", t->line);
    return 0;
}

/* Up to three numbers (a missing g, b repeats r, as the MTL spec says). */
static int parse_rgb(io_text_t *t, float rgb[3], mt_diag_t *d)
{
    io_tok_t tok;
    int n = 0;
    while (n < 3 && mesh__text_token(t, &tok)) {
        if (n == 0 && (mesh__tok_eq(tok, "spectral") || mesh__tok_eq(tok, "xyz")))
            return mt_diag_set(d, MT_ERR_UNSUPPORTED, "line %u: spectral / xyz colours are not supported", t->line);
        char q[IO_QUOTE_LEN];
        if (mesh__parse_float(tok, &rgb[n]) != IO_NUM_OK)
            return mt_diag_set(d, MT_ERR_FORMAT, "line %u: bad colour value '%s'", t->line, mesh__quote(tok, q));
        n++;
    }
    if (n == 0)
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: colour without a value", t->line);
    for (int k = n; k < 3; k++)
        rgb[k] = rgb[0];
    for (int k = 0; k < 3; k++)
        rgb[k] = rgb[k] < 0.0f ? 0.0f : rgb[k] > 1.0f ? 1.0f : rgb[k];
    return 0;
}

static int parse_scalar(io_text_t *t, const char *what, float *v, mt_diag_t *d)
{
    io_tok_t tok;
    if (!mesh__text_token(t, &tok))
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: %s without a value", t->line, what);
    if (mesh__tok_eq(tok, "-halo") && !mesh__text_token(t, &tok))
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: %s without a value", t->line, what);
    char q[IO_QUOTE_LEN];
    if (mesh__parse_float(tok, v) != IO_NUM_OK)
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: bad %s value '%s'", t->line, what, mesh__quote(tok, q));
    return 0;
}

int mesh_read_mtl(const char *data, size_t len, mesh_mtl_t *out, mt_diag_t *d)
{
    memset(out, 0, sizeof *out);
    io_text_t t;
    mesh__text_init(&t, data, len);
    t.hash_comments = true;
    t.continuation = true;
    uint32_t cap = 0;
    bool have_d = false;
    float tr = -1.0f;
    int err = 0;
    mesh_mtl_entry_t *cur = NULL;
    while (!mesh__text_at_end(&t) && !err) {
        io_tok_t kw;
        if (!mesh__text_token(&t, &kw)) {
            mesh__text_skip_line(&t);
            continue;
        }
        if (mesh__tok_eq(kw, "newmtl")) {
            if (cur && !have_d && tr > 0.0f && tr < 1.0f) /* Tr of the previous material (when no d) */
                cur->material.base_color[3] = 1.0f - tr;
            if (out->count == MESH_MAX_MATERIALS) {
                err = mt_diag_set(d, MT_ERR_LIMIT, "line %u: more than %u materials", t.line, MESH_MAX_MATERIALS);
                break;
            }
            if (out->count == cap) {
                cap = cap ? 2 * cap : 8;
                void *q = realloc(out->entries, sizeof *out->entries * cap);
                if (!q) {
                    err = mt_diag_set(d, MT_ERR_NOMEM, "line %u: out of memory for the materials", t.line);
                    break;
                }
                out->entries = q;
            }
            cur = &out->entries[out->count++];
            memset(cur, 0, sizeof *cur);
            cur->material = mesh_material_default();
            char name[256] = "";
            size_t n = 0;
            io_tok_t tok;
            while (mesh__text_token(&t, &tok)) {
                if (n && n + 1 < sizeof name)
                    name[n++] = ' ';
                size_t k = tok.n < sizeof name - 1 - n ? tok.n : sizeof name - 1 - n;
                memcpy(name + n, tok.s, k);
                n += k;
                name[n] = 0;
            }
            if (!n) {
                err = mt_diag_set(d, MT_ERR_FORMAT, "line %u: newmtl without a name", t.line);
                break;
            }
            snprintf(cur->material.name, sizeof cur->material.name, "%.63s", name);
            have_d = false;
            tr = -1.0f;
        } else if (!cur) {
            /* Statements before the first newmtl belong to no material: ignored. */
        } else if (mesh__tok_eq(kw, "Kd")) {
            err = parse_rgb(&t, cur->material.base_color, d);
        } else if (mesh__tok_eq(kw, "d")) {
            float a;
            if (!(err = parse_scalar(&t, "d", &a, d))) {
                cur->material.base_color[3] = a < 0.0f ? 0.0f : a > 1.0f ? 1.0f : a;
                have_d = true;
            }
        } else if (mesh__tok_eq(kw, "Tr")) {
            err = parse_scalar(&t, "Tr", &tr, d);
        } else if (mesh__tok_eq(kw, "map_Kd")) {
            bool clamp;
            err = parse_map(&t, cur->map_kd, sizeof cur->map_kd, &clamp, d);
            if (clamp)
                cur->material.wrap_s = cur->material.wrap_t = MESH_WRAP_CLAMP;
        } else if (mesh__tok_eq(kw, "map_d")) {
            /* An alpha map is, in practice, the colour map's own alpha: cut out there. */
            char ignored[256];
            bool clamp;
            if (!(err = parse_map(&t, ignored, sizeof ignored, &clamp, d)) &&
                cur->material.alpha_mode == MESH_ALPHA_OPAQUE)
                cur->material.alpha_mode = MESH_ALPHA_MASK;
        }
        mesh__text_skip_line(&t);
    }
    if (cur && !have_d && tr > 0.0f && tr < 1.0f)
        cur->material.base_color[3] = 1.0f - tr;
    for (uint32_t i = 0; !err && i < out->count; i++)
        if (out->entries[i].material.base_color[3] < 1.0f)
            out->entries[i].material.alpha_mode = MESH_ALPHA_BLEND;
    if (err)
        mesh_mtl_free(out);
    return err;
}

void mesh_mtl_free(mesh_mtl_t *m)
{
    if (!m)
        return;
    free(m->entries);
    memset(m, 0, sizeof *m);
}
