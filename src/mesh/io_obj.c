/* Wavefront OBJ reader: `v` positions (and colours), `vt` coordinates, `f` polygons (fan-triangulated), materials from MTL. */
#include "mesh/io.h"

#include "mesh/io_internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* What is read, and the rules:
 *  - `v x y z [w]` adds a vertex; `v x y z r g b` (MeshLab and others) also
 *    gives it a colour, taken as sRGB values in [0,1] (other trailing numbers
 *    are ignored, not even parsed). Coordinates must be finite numbers.
 *  - `vt u [v [w]]` adds a texture coordinate (v flipped to the top-left
 *    origin of mesh_appearance_t).
 *  - `f a b c ...` with corners `v`, `v/vt`, `v//vn` or `v/vt/vn`. Negative
 *    indices count back from the last vertex (coordinate) defined so far; 0
 *    is an error; a positive vertex index must name a vertex already defined
 *    (the OBJ rule that faces refer to earlier vertices). A vt index out of
 *    range drops that corner's coordinate with a warning (older files load as
 *    before); vn must be an integer but is not used. Polygons become the fan
 *    (c0, ci, ci+1). A face with fewer than 3 corners is an error. Texture
 *    coordinates are face-varying (mesh_appearance_t.face_uv): the vertices
 *    stay the file's, a UV seam stays a seam.
 *  - `mtllib FILE...` reads material libraries from the model's folder
 *    (mesh_read_obj_dir; a missing or broken one is a warning: OBJ files
 *    loaded without them before), `usemtl NAME` gives the
 *    faces that follow that material (an unknown name: a default material of
 *    that name, with a warning). map_Kd textures are decoded once per file.
 *  - `#` starts a comment anywhere; a '\' before the line break continues the
 *    statement on the next line; CRLF is fine; other statements (vn, o, g, s,
 *    l, p, ...) are ignored. */

/* Largest MTL library read. */
#define OBJ_MAX_MTL_BYTES ((size_t)16 << 20)

typedef struct obj_ctx {
    io_builder_t b;
    const char *base_dir;
    uint32_t current;          /* material of the faces that follow; UINT32_MAX: none named yet */
    mesh_mtl_entry_t *lib;     /* every material read from the libraries */
    uint32_t lib_count;
    char (*image_file)[256];   /* file name of each image in b.look.images */
} obj_ctx_t;

static int bad_index(io_text_t *t, io_tok_t tok, mt_diag_t *d)
{
    char q[IO_QUOTE_LEN];
    return mt_diag_set(d, MT_ERR_FORMAT,
                       "line %u: bad face corner '%s' (expected v, v/vt, v//vn or v/vt/vn)",
                       t->line, mesh__quote(tok, q));
}

/* Resolves a 1-based (or negative, relative) OBJ index against `n` defined
 * so far: 0..n-1, or -1 when out of range, -2 for index 0. */
static int64_t resolve_index(int64_t idx, uint32_t n)
{
    if (idx == 0)
        return -2;
    if (idx > 0)
        return idx > (int64_t)n ? -1 : idx - 1;
    return -idx > (int64_t)n ? -1 : (int64_t)n + idx;
}

/* Parses one corner token; *v gets the 0-based vertex, *vt the 0-based
 * texture coordinate or UINT32_MAX (none, or out of range: warned). */
static int parse_corner(io_text_t *t, io_tok_t tok, io_builder_t *b, uint32_t *v, uint32_t *vt, mt_diag_t *d)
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
    int64_t idx, tidx = 0;
    if (mesh__parse_int(part[0], &idx) != IO_NUM_OK)
        return bad_index(t, tok, d);
    for (int k = 1; k < nparts; k++) {
        int64_t value;
        if (part[k].n > 0 && mesh__parse_int(part[k], &value) != IO_NUM_OK)
            return bad_index(t, tok, d);
        if (k == 1 && part[k].n > 0)
            tidx = value;
    }
    int64_t r = resolve_index(idx, b->nv);
    if (r == -2)
        return mt_diag_set(d, MT_ERR_FORMAT,
                           "line %u: vertex index 0 is invalid (OBJ indices start at 1)", t->line);
    if (r < 0)
        return mt_diag_set(d, MT_ERR_RANGE,
                           idx > 0 ? "line %u: face refers to vertex %lld but only %u are defined"
                                   : "line %u: face refers to vertex %lld (relative) but only %u are defined",
                           t->line, (long long)idx, b->nv);
    *v = (uint32_t)r;
    *vt = UINT32_MAX;
    if (tidx != 0) {
        /* b->nuv counts the (0,0) entry of enable_face_uv too, which the file
         * does not know: resolve against the file's own coordinates. */
        uint32_t none = b->tri_uv ? 1 : 0, file_uvs = b->nuv - none;
        int64_t rt = resolve_index(tidx, file_uvs);
        if (rt >= 0) {
            /* The file's coordinate k is entry k, or k+1 once the (0,0) entry sits before it. */
            *vt = (uint32_t)rt + (b->tri_uv && b->uv_none <= (uint32_t)rt ? 1 : 0);
        } else {
            mesh__look_warn(&b->look, "line %u: texture coordinate %lld does not exist (%u are defined): ignored",
                            t->line, (long long)tidx, file_uvs);
        }
    }
    return 0;
}

/* Up to `want` numbers of the current line; `what` names them in messages
 * ("vertex coordinate", "texture coordinate"), `in` the statement ("vertex"). */
static int parse_numbers(io_text_t *t, float *out, int want, int *got, const char *what, const char *in,
                         mt_diag_t *d)
{
    *got = 0;
    io_tok_t tok;
    while (*got < want && mesh__text_token(t, &tok)) {
        int r = mesh__parse_float(tok, &out[*got]);
        if (r != IO_NUM_OK) {
            char q[IO_QUOTE_LEN];
            if (r == IO_NUM_NONFINITE)
                return mt_diag_set(d, MT_ERR_FORMAT, "line %u: %s '%s' is not a finite float", t->line, what,
                                   mesh__quote(tok, q));
            return mt_diag_set(d, MT_ERR_FORMAT, "line %u: bad number '%s' in %s", t->line, mesh__quote(tok, q), in);
        }
        (*got)++;
    }
    return 0;
}

static int parse_vertex(io_text_t *t, io_builder_t *b, mt_diag_t *d)
{
    float v[6];
    int n = 0;
    /* Only the first three are required; the next three are read as a
     * colour when they are all there (a fourth alone is the w weight). */
    int err = parse_numbers(t, v, 3, &n, "vertex coordinate", "vertex", d);
    if (err)
        return err;
    if (n < 3)
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: vertex has %d coordinates, needs 3", t->line, n);
    int nc = 0;
    float c[3] = {0, 0, 0};
    io_text_t save = *t;
    if (parse_numbers(t, c, 3, &nc, "vertex colour", "vertex", NULL) != 0 || !mesh__text_line_empty(t))
        nc = 0; /* something else follows: not a colour, ignored as before */
    *t = save;
    err = mesh__builder_vertex(b, v[0], v[1], v[2]);
    if (!err && nc == 3 && c[0] >= 0.0f && c[0] <= 1.0f && c[1] >= 0.0f && c[1] <= 1.0f && c[2] >= 0.0f &&
        c[2] <= 1.0f) {
        err = mesh__builder_enable_colors(b);
        if (!err) {
            float *o = b->col + 4 * (size_t)(b->nv - 1);
            for (int k = 0; k < 3; k++)
                o[k] = mesh__srgb_to_linear(c[k]);
        }
    }
    if (err) {
        char where[32];
        snprintf(where, sizeof where, "line %u", t->line);
        return mesh__builder_fail(err, where, d);
    }
    return 0;
}

static int parse_texcoord(io_text_t *t, io_builder_t *b, mt_diag_t *d)
{
    float uv[2] = {0, 0};
    int n = 0;
    int err = parse_numbers(t, uv, 2, &n, "texture coordinate", "texture coordinate", d);
    if (err)
        return err;
    if (n < 1)
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: texture coordinate without a value", t->line);
    /* OBJ's v grows upwards from the bottom of the image; ours downwards from the top. */
    err = mesh__builder_uv(b, uv[0], 1.0f - uv[1]);
    if (err) {
        char where[32];
        snprintf(where, sizeof where, "line %u", t->line);
        return mesh__builder_fail(err, where, d);
    }
    return 0;
}

static int parse_face(io_text_t *t, obj_ctx_t *c, mt_diag_t *d)
{
    io_builder_t *b = &c->b;
    uint32_t first = 0, prev = 0, corners = 0;
    uint32_t first_t = UINT32_MAX, prev_t = UINT32_MAX;
    io_tok_t tok;
    char where[32];
    while (mesh__text_token(t, &tok)) {
        uint32_t v = 0, vt = UINT32_MAX;
        int err = parse_corner(t, tok, b, &v, &vt, d);
        if (err)
            return err;
        if (vt != UINT32_MAX && !b->tri_uv) {
            /* The (0,0) entry goes after the file's coordinates so far: vt is unchanged. */
            if ((err = mesh__builder_enable_face_uv(b)) != 0) {
                snprintf(where, sizeof where, "line %u", t->line);
                return mesh__builder_fail(err, where, d);
            }
            if (first_t == UINT32_MAX && corners > 0)
                first_t = b->uv_none;
            if (prev_t == UINT32_MAX && corners > 0)
                prev_t = b->uv_none;
        }
        if (b->tri_uv && vt == UINT32_MAX)
            vt = b->uv_none;
        if (corners == 0) {
            first = v;
            first_t = vt;
        } else if (corners >= 2) {
            err = mesh__builder_tri(b, first, prev, v);
            if (!err && b->tri_uv)
                mesh__builder_last_uv(b, first_t, prev_t, vt);
            if (!err && b->tri_mat)
                mesh__builder_last_material(b, c->current);
            if (err) {
                snprintf(where, sizeof where, "line %u", t->line);
                return mesh__builder_fail(err, where, d);
            }
        }
        prev = v;
        prev_t = vt;
        if (corners < UINT32_MAX)
            corners++;
    }
    if (corners < 3)
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: face has %u %s, needs at least 3", t->line,
                           corners, corners == 1 ? "vertex" : "vertices");
    return 0;
}

/* The rest of the line as one string (file and material names may hold blanks). */
static bool rest_of_line(io_text_t *t, char *out, size_t cap)
{
    io_tok_t tok;
    size_t n = 0;
    bool any = false;
    while (mesh__text_token(t, &tok)) {
        if (any && n + 1 < cap)
            out[n++] = ' ';
        size_t k = tok.n < cap - 1 - n ? tok.n : cap - 1 - n;
        memcpy(out + n, tok.s, k);
        n += k;
        any = true;
    }
    out[n] = 0;
    return any;
}

/* The image of texture file `name`, decoded once per file name. Returns the
 * image index, -1 when the file is missing or not allowed (warned), or a
 * negative error with `d` set (a corrupt or too large image). */
static int texture_image(obj_ctx_t *c, const char *name, int32_t *index, mt_diag_t *d)
{
    mesh_appearance_t *look = &c->b.look;
    *index = -1;
    for (uint32_t i = 0; i < look->image_count; i++)
        if (strcmp(c->image_file[i], name) == 0) {
            *index = (int32_t)i;
            return 0;
        }
    char rel[256];
    snprintf(rel, sizeof rel, "%s", name);
    for (char *p = rel; *p; p++)
        if (*p == '\\')
            *p = '/'; /* Windows exporters write backslashes */
    char *data = NULL;
    size_t len = 0;
    mt_diag_t rd = {{0}};
    if (mesh__read_relative(c->base_dir, rel, IO_MAX_IMAGE_FILE_BYTES, &data, &len, &rd) != 0) {
        mesh__look_warn(look, "texture %s (the material is drawn without it)", rd.msg);
        return 0;
    }
    if (look->image_count == MESH_MAX_IMAGES) {
        free(data);
        return mt_diag_set(d, MT_ERR_LIMIT, "more than %u texture images", MESH_MAX_IMAGES);
    }
    void *q = realloc(look->images, sizeof *look->images * (look->image_count + 1));
    void *f = q ? realloc(c->image_file, sizeof *c->image_file * (look->image_count + 1)) : NULL;
    if (q)
        look->images = q;
    if (f)
        c->image_file = f;
    if (!q || !f) {
        free(data);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for texture '%.200s'", rel);
    }
    mesh_image_t *im = &look->images[look->image_count];
    int err = mesh_image_decode(data, len, rel, im, d);
    free(data);
    if (err)
        return err;
    uint64_t pixels = 0;
    for (uint32_t i = 0; i <= look->image_count; i++)
        pixels += (uint64_t)look->images[i].width * look->images[i].height;
    snprintf(c->image_file[look->image_count], sizeof c->image_file[0], "%s", name);
    look->image_count++;
    if (pixels > MESH_IMAGES_MAX_PIXELS)
        return mt_diag_set(d, MT_ERR_LIMIT, "the textures hold %llu pixels, more than the %llu allowed",
                           (unsigned long long)pixels, (unsigned long long)MESH_IMAGES_MAX_PIXELS);
    *index = (int32_t)(look->image_count - 1);
    return 0;
}

/* mtllib: reads each library; a missing one is a warning. */
static int load_library(io_text_t *t, obj_ctx_t *c, mt_diag_t *d)
{
    char line[512];
    if (!rest_of_line(t, line, sizeof line)) {
        mesh__look_warn(&c->b.look, "line %u: mtllib without a file name", t->line);
        return 0;
    }
    for (char *p = line; *p; p++)
        if (*p == '\\')
            *p = '/';
    /* The whole line names one file when such a file exists (blanks in the
     * name), else every blank-separated word is a library. */
    char *names[16];
    uint32_t nn = 0;
    char *data = NULL;
    size_t len = 0;
    mt_diag_t rd = {{0}};
    if (mesh__read_relative(c->base_dir, line, OBJ_MAX_MTL_BYTES, &data, &len, &rd) == 0) {
        names[nn++] = line;
        free(data);
    } else {
        for (char *save = NULL, *w = strtok_r(line, " ", &save); w && nn < 16; w = strtok_r(NULL, " ", &save))
            names[nn++] = w;
    }
    for (uint32_t i = 0; i < nn; i++) {
        if (mesh__read_relative(c->base_dir, names[i], OBJ_MAX_MTL_BYTES, &data, &len, &rd) != 0) {
            mesh__look_warn(&c->b.look, "material library %s (line %u)", rd.msg, t->line);
            continue;
        }
        mesh_mtl_t mtl = {0};
        mt_diag_t md = {{0}};
        int err = mesh_read_mtl(data, len, &mtl, &md);
        free(data);
        if (err) {
            /* OBJ files loaded without their libraries before morphtable read
             * them: a broken library costs the materials, not the model. */
            mesh__look_warn(&c->b.look, "material library %.100s: %.120s (ignored)", names[i], md.msg);
            continue;
        }
        if (c->lib_count + mtl.count > MESH_MAX_MATERIALS) {
            mesh_mtl_free(&mtl);
            return mt_diag_set(d, MT_ERR_LIMIT, "line %u: more than %u materials", t->line, MESH_MAX_MATERIALS);
        }
        void *q = realloc(c->lib, sizeof *c->lib * (c->lib_count + mtl.count + 1));
        if (!q) {
            mesh_mtl_free(&mtl);
            return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the materials of %s", names[i]);
        }
        c->lib = q;
        memcpy(c->lib + c->lib_count, mtl.entries, sizeof *mtl.entries * mtl.count);
        c->lib_count += mtl.count;
        mesh_mtl_free(&mtl);
    }
    return 0;
}

/* Appends material `m` to the mesh; *index gets its index. */
static int add_material(obj_ctx_t *c, const mesh_material_t *m, uint32_t *index, mt_diag_t *d)
{
    mesh_appearance_t *look = &c->b.look;
    if (look->material_count == MESH_MAX_MATERIALS)
        return mt_diag_set(d, MT_ERR_LIMIT, "more than %u materials are used", MESH_MAX_MATERIALS);
    void *q = realloc(look->materials, sizeof *look->materials * (look->material_count + 1));
    if (!q)
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the materials");
    look->materials = q;
    look->materials[look->material_count] = *m;
    *index = look->material_count++;
    return 0;
}

/* usemtl: the named material becomes current (made the first time it is used). */
static int use_material(io_text_t *t, obj_ctx_t *c, mt_diag_t *d)
{
    char name[256];
    if (!rest_of_line(t, name, sizeof name)) {
        mesh__look_warn(&c->b.look, "line %u: usemtl without a material name (ignored)", t->line);
        return 0;
    }
    io_builder_t *b = &c->b;
    mesh_appearance_t *look = &b->look;
    int err = 0;
    if (!b->tri_mat) {
        if ((err = mesh__builder_enable_face_material(b)) != 0)
            return mesh__builder_fail(err, "usemtl", d);
        if (b->nt > 0) { /* the faces before the first usemtl keep the default material, index 0 */
            mesh_material_t def = mesh_material_default();
            snprintf(def.name, sizeof def.name, "default");
            uint32_t i;
            if ((err = add_material(c, &def, &i, d)) != 0)
                return err;
        }
    }
    for (uint32_t i = 0; i < look->material_count; i++)
        if (strncmp(look->materials[i].name, name, sizeof look->materials[i].name - 1) == 0) {
            c->current = i;
            return 0;
        }
    const mesh_mtl_entry_t *e = NULL;
    for (uint32_t i = 0; i < c->lib_count && !e; i++)
        if (strncmp(c->lib[i].material.name, name, sizeof c->lib[i].material.name - 1) == 0)
            e = &c->lib[i];
    mesh_material_t m = e ? e->material : mesh_material_default();
    snprintf(m.name, sizeof m.name, "%.63s", name);
    if (!e)
        mesh__look_warn(look, "line %u: material '%.64s' is not in any material library: drawn white", t->line, name);
    if (e && e->map_kd[0] && (err = texture_image(c, e->map_kd, &m.image, d)) != 0)
        return err;
    return add_material(c, &m, &c->current, d);
}

int mesh_read_obj_dir(const char *data, size_t len, const char *base_dir, mesh_t *out, mt_diag_t *d)
{
    memset(out, 0, sizeof *out);
    io_text_t t;
    mesh__text_init(&t, data, len);
    t.hash_comments = true;
    t.continuation = true;
    obj_ctx_t c = {.base_dir = base_dir, .current = 0};
    int err = 0;
    while (!mesh__text_at_end(&t)) {
        io_tok_t kw;
        if (mesh__text_token(&t, &kw)) {
            if (mesh__tok_eq(kw, "v"))
                err = parse_vertex(&t, &c.b, d);
            else if (mesh__tok_eq(kw, "vt"))
                err = parse_texcoord(&t, &c.b, d);
            else if (mesh__tok_eq(kw, "f"))
                err = parse_face(&t, &c, d);
            else if (mesh__tok_eq(kw, "mtllib"))
                err = load_library(&t, &c, d);
            else if (mesh__tok_eq(kw, "usemtl"))
                err = use_material(&t, &c, d);
            if (err)
                break;
        }
        mesh__text_skip_line(&t);
    }
    free(c.lib);
    free(c.image_file);
    if (err) {
        mesh__builder_free(&c.b);
        return err;
    }
    /* Coordinates that no face uses (and no material reads) are not worth a texture pass. */
    return mesh__builder_finish(&c.b, out, d);
}

int mesh_read_obj(const char *data, size_t len, mesh_t *out, mt_diag_t *d)
{
    return mesh_read_obj_dir(data, len, NULL, out, d);
}
