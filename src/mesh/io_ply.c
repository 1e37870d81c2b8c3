/* PLY reader (ASCII, binary LE/BE): vertex x/y/z, colours and texture coordinates, face vertex_indices and texcoord. */
#include "mesh/io.h"

#include "mesh/io_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The rules:
 *  - Header: "ply", one "format ascii|binary_little_endian|binary_big_endian
 *    1.0", "comment"/"obj_info" lines, "element NAME COUNT" followed by its
 *    "property TYPE NAME" / "property list COUNTTYPE TYPE NAME", "end_header".
 *    Any other line is an error. Types: int8 uint8 int16 uint16 int32 uint32
 *    float32 float64 and the aliases char uchar short ushort int uint float
 *    double; list count and index types must be integers.
 *  - element "vertex" needs scalar properties x, y, z (any order, any scalar
 *    type; float64 and integers are converted to float). element "face" needs
 *    a list "vertex_indices" (or "vertex_index"); polygons are fan-triangulated
 *    and a face with fewer than 3 indices is an error. Other properties and
 *    elements are skipped.
 *  - Appearance: vertex red/green/blue[/alpha] (or diffuse_*) are sRGB colours
 *    (integers scaled by their type's maximum, floats in [0,1]), made linear;
 *    vertex s/t, u/v or texture_u/texture_v are texture coordinates; a face
 *    list "texcoord" (MeshLab: u v per corner) wins over them; a header line
 *    "comment TextureFile NAME" names the texture, read from the model's
 *    folder (mesh_read_ply_dir). t/v is flipped to the top-left origin.
 *  - Counts are checked against the bytes that follow before anything is
 *    allocated: each element instance needs a minimum number of bytes. */

enum { T_NONE, T_I8, T_U8, T_I16, T_U16, T_I32, T_U32, T_F32, T_F64 };
static const uint8_t type_size[] = {0, 1, 1, 2, 2, 4, 4, 4, 8};

enum { ROLE_NONE, ROLE_X, ROLE_Y, ROLE_Z, ROLE_INDICES, ROLE_R, ROLE_G, ROLE_B, ROLE_A, ROLE_U, ROLE_V,
       ROLE_TEXCOORD };
enum { KIND_OTHER, KIND_VERTEX, KIND_FACE };
enum { FMT_NONE, FMT_ASCII, FMT_LE, FMT_BE };

#define PLY_MAX_ELEMENTS 32
#define PLY_MAX_PROPS 256

typedef struct ply_prop {
    uint8_t type;       /* scalar type, or the index type of a list */
    uint8_t count_type; /* T_NONE for scalars */
    uint8_t role;
} ply_prop_t;

typedef struct ply_elem {
    char name[IO_QUOTE_LEN];
    uint32_t count;
    uint32_t nprops;
    uint8_t kind;
    ply_prop_t props[PLY_MAX_PROPS];
} ply_elem_t;

typedef struct ply_header {
    int format;
    uint32_t nelems;
    ply_elem_t elems[PLY_MAX_ELEMENTS];
    uint32_t vertex_count; /* of the "vertex" element, 0 when absent */
    bool have_vertex, have_face;
    bool have_color, have_vertex_uv, have_face_uv;
    char texture[256];     /* comment TextureFile NAME, "" none */
} ply_header_t;

/* What the body readers fill besides the builder. */
typedef struct ply_ctx {
    const ply_header_t *h;
    float *vertex_uv;       /* vertex_count×2 when the vertices have texture coordinates */
    bool warned_texcoord;
} ply_ctx_t;

/* Per element instance: the attributes of a vertex, the texcoord list of a face. */
typedef struct ply_inst {
    float attr[6];          /* r g b a u v of a vertex (white, opaque, 0 0 by default) */
    uint32_t tri_start;     /* face: the first triangle it made */
    uint32_t corners;       /* face: its index count */
    uint32_t uv_base, uv_n; /* face: its texcoord pairs in the builder's uv list */
} ply_inst_t;

static void inst_begin(ply_inst_t *in, const io_builder_t *b)
{
    *in = (ply_inst_t){.attr = {1.0f, 1.0f, 1.0f, 1.0f, 0.0f, 0.0f}, .tri_start = b->nt, .uv_base = UINT32_MAX};
}

/* Ends a vertex or face instance: stores a vertex's colour and coordinate, or
 * points a face's triangles (a fan from corner 0) at its texcoord pairs. */
static void inst_end(ply_ctx_t *c, const ply_elem_t *e, const ply_inst_t *in, io_builder_t *b)
{
    if (e->kind == KIND_VERTEX) {
        uint32_t v = b->nv - 1;
        if (b->col) {
            float *o = b->col + 4 * (size_t)v;
            for (int k = 0; k < 3; k++)
                o[k] = mesh__srgb_to_linear(in->attr[k]);
            o[3] = in->attr[3] < 0.0f ? 0.0f : in->attr[3] > 1.0f ? 1.0f : in->attr[3];
        }
        if (c->vertex_uv) {
            c->vertex_uv[2 * (size_t)v] = in->attr[4];
            c->vertex_uv[2 * (size_t)v + 1] = 1.0f - in->attr[5];
        }
        return;
    }
    if (e->kind != KIND_FACE || !b->tri_uv || in->uv_base == UINT32_MAX)
        return;
    if (in->uv_n != in->corners) {
        if (!c->warned_texcoord)
            mesh__look_warn(&b->look, "a face has %u texture coordinates for %u corners: its coordinates are ignored",
                            in->uv_n, in->corners);
        c->warned_texcoord = true;
        return;
    }
    for (uint32_t t = in->tri_start; t < b->nt; t++) {
        uint32_t k = t - in->tri_start;
        uint32_t *u = b->tri_uv + 3 * (size_t)t;
        u[0] = in->uv_base;
        u[1] = in->uv_base + k + 1;
        u[2] = in->uv_base + k + 2;
    }
}

/* A colour channel in [0,1]: integers scaled by their type's largest value. */
static float unit_value(double v, int type)
{
    static const double scale[] = {1, 127, 255, 32767, 65535, 2147483647.0, 4294967295.0, 1, 1};
    double x = v / scale[type];
    return x < 0.0 ? 0.0f : x > 1.0 ? 1.0f : (float)x;
}

static int parse_type(io_tok_t tok)
{
    static const struct {
        const char *name;
        int type;
    } names[] = {
        {"char", T_I8},   {"int8", T_I8},     {"uchar", T_U8},   {"uint8", T_U8},
        {"short", T_I16}, {"int16", T_I16},   {"ushort", T_U16}, {"uint16", T_U16},
        {"int", T_I32},   {"int32", T_I32},   {"uint", T_U32},   {"uint32", T_U32},
        {"float", T_F32}, {"float32", T_F32}, {"double", T_F64}, {"float64", T_F64},
    };
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (mesh__tok_eq(tok, names[i].name))
            return names[i].type;
    return T_NONE;
}

static bool is_int_type(int t)
{
    return t >= T_I8 && t <= T_U32;
}

/* Requires the rest of the header line to be empty. */
static int end_of_line(io_text_t *t, mt_diag_t *d)
{
    io_tok_t tok;
    if (mesh__text_token(t, &tok)) {
        char q[IO_QUOTE_LEN];
        return mt_diag_set(d, MT_ERR_FORMAT, "header line %u: unexpected '%s'", t->line,
                           mesh__quote(tok, q));
    }
    mesh__text_skip_line(t);
    return 0;
}

static int parse_property(io_text_t *t, ply_header_t *h, mt_diag_t *d)
{
    char q[IO_QUOTE_LEN];
    if (h->nelems == 0)
        return mt_diag_set(d, MT_ERR_FORMAT, "header line %u: property before any element",
                           t->line);
    ply_elem_t *e = &h->elems[h->nelems - 1];
    if (e->nprops == PLY_MAX_PROPS)
        return mt_diag_set(d, MT_ERR_LIMIT,
                           "header line %u: element '%s' has more than %d properties", t->line,
                           e->name, PLY_MAX_PROPS);
    ply_prop_t p = {0};
    io_tok_t tok, name;
    if (!mesh__text_token(t, &tok))
        return mt_diag_set(d, MT_ERR_FORMAT, "header line %u: property without a type", t->line);
    if (mesh__tok_eq(tok, "list")) {
        io_tok_t ct, it;
        if (!mesh__text_token(t, &ct) || !mesh__text_token(t, &it))
            return mt_diag_set(d, MT_ERR_FORMAT,
                               "header line %u: list property needs a count type and a value type",
                               t->line);
        p.count_type = (uint8_t)parse_type(ct);
        p.type = (uint8_t)parse_type(it);
        if (!is_int_type(p.count_type))
            return mt_diag_set(d, MT_ERR_FORMAT,
                               "header line %u: list count type '%s' is not an integer type",
                               t->line, mesh__quote(ct, q));
        if (p.type == T_NONE)
            return mt_diag_set(d, MT_ERR_FORMAT, "header line %u: unknown type '%s'", t->line,
                               mesh__quote(it, q));
    } else {
        p.type = (uint8_t)parse_type(tok);
        if (p.type == T_NONE)
            return mt_diag_set(d, MT_ERR_FORMAT, "header line %u: unknown type '%s'", t->line,
                               mesh__quote(tok, q));
    }
    if (!mesh__text_token(t, &name))
        return mt_diag_set(d, MT_ERR_FORMAT, "header line %u: property without a name", t->line);
    bool list = p.count_type != T_NONE;
    if (e->kind == KIND_VERTEX && !list) {
        static const struct {
            const char *name;
            uint8_t role;
        } attrs[] = {
            {"red", ROLE_R},       {"green", ROLE_G},         {"blue", ROLE_B},          {"alpha", ROLE_A},
            {"diffuse_red", ROLE_R}, {"diffuse_green", ROLE_G}, {"diffuse_blue", ROLE_B}, {"s", ROLE_U},
            {"t", ROLE_V},         {"u", ROLE_U},             {"v", ROLE_V},             {"texture_u", ROLE_U},
            {"texture_v", ROLE_V}, {"texture_s", ROLE_U},     {"texture_t", ROLE_V},
        };
        for (size_t k = 0; k < sizeof attrs / sizeof attrs[0]; k++) {
            if (!mesh__tok_eq(name, attrs[k].name))
                continue;
            bool taken = false;
            for (uint32_t i = 0; i < e->nprops; i++)
                taken |= e->props[i].role == attrs[k].role;
            if (!taken)
                p.role = attrs[k].role; /* a second "red" (say) is skipped like any property */
            break;
        }
    }
    if (e->kind == KIND_FACE && list && mesh__tok_eq(name, "texcoord") && !is_int_type(p.type)) {
        bool taken = false;
        for (uint32_t i = 0; i < e->nprops; i++)
            taken |= e->props[i].role == ROLE_TEXCOORD;
        if (!taken)
            p.role = ROLE_TEXCOORD;
    }
    if (e->kind == KIND_VERTEX) {
        static const char *const axes[] = {"x", "y", "z"};
        for (int k = 0; k < 3; k++) {
            if (!mesh__tok_eq(name, axes[k]))
                continue;
            if (list)
                return mt_diag_set(d, MT_ERR_FORMAT,
                                   "header line %u: vertex property '%s' must be a scalar", t->line,
                                   axes[k]);
            for (uint32_t i = 0; i < e->nprops; i++)
                if (e->props[i].role == ROLE_X + k)
                    return mt_diag_set(d, MT_ERR_FORMAT,
                                       "header line %u: vertex property '%s' appears twice",
                                       t->line, axes[k]);
            p.role = (uint8_t)(ROLE_X + k);
        }
    } else if (e->kind == KIND_FACE &&
               (mesh__tok_eq(name, "vertex_indices") || mesh__tok_eq(name, "vertex_index"))) {
        bool taken = false;
        for (uint32_t i = 0; i < e->nprops; i++)
            taken |= e->props[i].role == ROLE_INDICES;
        if (!list)
            return mt_diag_set(d, MT_ERR_FORMAT,
                               "header line %u: face property '%.*s' must be a list", t->line,
                               (int)name.n, name.s);
        if (!is_int_type(p.type))
            return mt_diag_set(d, MT_ERR_FORMAT,
                               "header line %u: face vertex indices must have an integer type",
                               t->line);
        if (!taken)
            p.role = ROLE_INDICES;
    }
    e->props[e->nprops++] = p;
    return end_of_line(t, d);
}

static int parse_element(io_text_t *t, ply_header_t *h, mt_diag_t *d)
{
    char q[IO_QUOTE_LEN];
    if (h->nelems == PLY_MAX_ELEMENTS)
        return mt_diag_set(d, MT_ERR_LIMIT, "header line %u: more than %d elements", t->line,
                           PLY_MAX_ELEMENTS);
    io_tok_t name, count;
    if (!mesh__text_token(t, &name) || !mesh__text_token(t, &count))
        return mt_diag_set(d, MT_ERR_FORMAT, "header line %u: element needs a name and a count",
                           t->line);
    int64_t n;
    if (mesh__parse_int(count, &n) != IO_NUM_OK || n < 0 || n > UINT32_MAX)
        return mt_diag_set(d, MT_ERR_FORMAT, "header line %u: bad element count '%s'", t->line,
                           mesh__quote(count, q));
    ply_elem_t *e = &h->elems[h->nelems++];
    memset(e, 0, sizeof *e);
    mesh__quote(name, q);
    snprintf(e->name, sizeof e->name, "%s", q);
    e->count = (uint32_t)n;
    if (mesh__tok_eq(name, "vertex")) {
        if (h->have_vertex)
            return mt_diag_set(d, MT_ERR_FORMAT, "header line %u: second 'vertex' element",
                               t->line);
        h->have_vertex = true;
        e->kind = KIND_VERTEX;
        h->vertex_count = e->count;
    } else if (mesh__tok_eq(name, "face")) {
        if (h->have_face)
            return mt_diag_set(d, MT_ERR_FORMAT, "header line %u: second 'face' element", t->line);
        h->have_face = true;
        e->kind = KIND_FACE;
    }
    return end_of_line(t, d);
}

static int parse_format(io_text_t *t, ply_header_t *h, mt_diag_t *d)
{
    char q[IO_QUOTE_LEN];
    io_tok_t f, version;
    if (h->format != FMT_NONE)
        return mt_diag_set(d, MT_ERR_FORMAT, "header line %u: second format line", t->line);
    if (!mesh__text_token(t, &f) || !mesh__text_token(t, &version))
        return mt_diag_set(d, MT_ERR_FORMAT, "header line %u: format needs a type and a version",
                           t->line);
    if (mesh__tok_eq(f, "ascii"))
        h->format = FMT_ASCII;
    else if (mesh__tok_eq(f, "binary_little_endian"))
        h->format = FMT_LE;
    else if (mesh__tok_eq(f, "binary_big_endian"))
        h->format = FMT_BE;
    else
        return mt_diag_set(d, MT_ERR_FORMAT, "header line %u: unknown format '%s'", t->line,
                           mesh__quote(f, q));
    if (!mesh__tok_eq(version, "1.0"))
        return mt_diag_set(d, MT_ERR_UNSUPPORTED, "header line %u: unsupported PLY version '%s'",
                           t->line, mesh__quote(version, q));
    return end_of_line(t, d);
}

/* Parses the header; leaves `t` at the first byte of the body. */
static int parse_header(io_text_t *t, ply_header_t *h, mt_diag_t *d)
{
    io_tok_t tok;
    if (!mesh__text_token(t, &tok) || !mesh__tok_eq(tok, "ply"))
        return mt_diag_set(d, MT_ERR_FORMAT, "not a PLY file (no 'ply' magic on line 1)");
    int err = end_of_line(t, d);
    if (err)
        return err;
    for (;;) {
        if (mesh__text_at_end(t))
            return mt_diag_set(d, MT_ERR_FORMAT, "header line %u: file ends before end_header",
                               t->line);
        if (!mesh__text_token(t, &tok)) {
            mesh__text_skip_line(t); /* blank header line: tolerated */
            continue;
        }
        if (mesh__tok_eq(tok, "comment") || mesh__tok_eq(tok, "obj_info")) {
            io_tok_t w;
            if (mesh__tok_eq(tok, "comment") && mesh__text_token(t, &w) && mesh__tok_eq(w, "TextureFile")) {
                /* MeshLab's texture: the rest of the line is the file name. */
                size_t n = 0;
                while (mesh__text_token(t, &w)) {
                    if (n && n + 1 < sizeof h->texture)
                        h->texture[n++] = ' ';
                    size_t k = w.n < sizeof h->texture - 1 - n ? w.n : sizeof h->texture - 1 - n;
                    memcpy(h->texture + n, w.s, k);
                    n += k;
                    h->texture[n] = 0;
                }
            }
            mesh__text_skip_line(t);
            continue;
        }
        if (mesh__tok_eq(tok, "format"))
            err = parse_format(t, h, d);
        else if (mesh__tok_eq(tok, "element"))
            err = parse_element(t, h, d);
        else if (mesh__tok_eq(tok, "property"))
            err = parse_property(t, h, d);
        else if (mesh__tok_eq(tok, "end_header"))
            break;
        else {
            char q[IO_QUOTE_LEN];
            return mt_diag_set(d, MT_ERR_FORMAT, "header line %u: unknown keyword '%s'", t->line,
                               mesh__quote(tok, q));
        }
        if (err)
            return err;
    }
    /* The body starts right after the end_header line break (binary data may
     * begin with any byte, so no blank skipping here). */
    const char *nl = memchr(t->p, '\n', (size_t)(t->end - t->p));
    for (const char *c = t->p; c < (nl ? nl : t->end); c++)
        if (*c != ' ' && *c != '\t' && *c != '\r')
            return mt_diag_set(d, MT_ERR_FORMAT, "header line %u: unexpected text after end_header",
                               t->line);
    mesh__text_skip_line(t);
    if (h->format == FMT_NONE)
        return mt_diag_set(d, MT_ERR_FORMAT, "header has no format line");
    if (!h->have_vertex)
        return mt_diag_set(d, MT_ERR_FORMAT, "header has no 'vertex' element");
    for (uint32_t i = 0; i < h->nelems; i++) {
        const ply_elem_t *e = &h->elems[i];
        /* An element without properties takes no bytes, so its count could not be bounded. */
        if (e->nprops == 0 && e->count > 0)
            return mt_diag_set(d, MT_ERR_FORMAT, "element '%s' has no properties", e->name);
        int roles = 0;
        for (uint32_t k = 0; k < e->nprops; k++)
            roles |= 1 << e->props[k].role;
        if (e->kind == KIND_VERTEX && (roles & 0xe) != 0xe)
            return mt_diag_set(d, MT_ERR_FORMAT, "element 'vertex' lacks property %s",
                               !(roles & 2)   ? "x"
                               : !(roles & 4) ? "y"
                                              : "z");
        if (e->kind == KIND_FACE && !(roles & (1 << ROLE_INDICES)))
            return mt_diag_set(d, MT_ERR_FORMAT,
                               "element 'face' has no list property 'vertex_indices'");
        if (e->kind == KIND_VERTEX) {
            h->have_color = (roles & (7 << ROLE_R)) == (7 << ROLE_R);
            h->have_vertex_uv = (roles & (3 << ROLE_U)) == (3 << ROLE_U);
        }
        if (e->kind == KIND_FACE)
            h->have_face_uv = (roles & (1 << ROLE_TEXCOORD)) != 0;
    }
    if (h->vertex_count > MESH_MAX_VERTICES)
        return mt_diag_set(d, MT_ERR_LIMIT, "%u vertices exceed the limit of %u", h->vertex_count,
                           MESH_MAX_VERTICES);
    return 0;
}

/* Smallest number of body bytes one instance of `e` can take. */
static uint64_t min_instance_bytes(const ply_elem_t *e, bool ascii)
{
    uint64_t n = 0;
    for (uint32_t k = 0; k < e->nprops; k++) {
        const ply_prop_t *p = &e->props[k];
        uint64_t one = ascii ? 2 : type_size[p->count_type ? p->count_type : p->type];
        n += one;
        if (p->role == ROLE_INDICES) /* at least 3 indices, or the face is refused */
            n += 3 * (ascii ? 2 : type_size[p->type]);
    }
    return n;
}

/* ------------------------------------------------------------------------ */
/* Binary body                                                               */

typedef struct bin {
    const unsigned char *base;
    size_t off, len;
    bool be;
} bin_t;

static uint64_t load_bits(const unsigned char *p, int size, bool be)
{
    uint64_t v = 0;
    for (int i = 0; i < size; i++)
        v |= (uint64_t)p[be ? size - 1 - i : i] << (8 * i);
    return v;
}

/* Reads an integer-typed value (the caller checked the bytes are there). */
static int64_t get_int(const bin_t *b, int type)
{
    uint64_t v = load_bits(b->base + b->off, type_size[type], b->be);
    switch (type) {
    case T_I8:
        return (int8_t)(uint8_t)v;
    case T_U8:
        return (uint8_t)v;
    case T_I16:
        return (int16_t)(uint16_t)v;
    case T_U16:
        return (uint16_t)v;
    case T_I32:
        return (int32_t)(uint32_t)v;
    default:
        return (uint32_t)v;
    }
}

static float get_float(const bin_t *b, int type)
{
    uint64_t v = load_bits(b->base + b->off, type_size[type], b->be);
    if (type == T_F32) {
        uint32_t u = (uint32_t)v;
        float f;
        memcpy(&f, &u, sizeof f);
        return f;
    }
    if (type == T_F64) {
        double x;
        memcpy(&x, &v, sizeof x);
        return (float)x; /* out-of-range doubles become inf and are refused */
    }
    return (float)get_int(b, type);
}

static int truncated(const bin_t *b, const ply_elem_t *e, uint32_t i, mt_diag_t *d)
{
    return mt_diag_set(d, MT_ERR_FORMAT, "byte %zu: file ends inside element '%s' %u of %u", b->off,
                       e->name, i, e->count);
}

static int read_binary_elem(ply_ctx_t *c, bin_t *b, const ply_elem_t *e, uint32_t nv, io_builder_t *out,
                            mt_diag_t *d)
{
    for (uint32_t i = 0; i < e->count; i++) {
        float xyz[3] = {0, 0, 0};
        ply_inst_t in;
        inst_begin(&in, out);
        for (uint32_t k = 0; k < e->nprops; k++) {
            const ply_prop_t *p = &e->props[k];
            if (p->count_type == T_NONE) {
                if (b->len - b->off < type_size[p->type])
                    return truncated(b, e, i, d);
                if ((p->role >= ROLE_X && p->role <= ROLE_Z) || p->role == ROLE_U || p->role == ROLE_V) {
                    float f = get_float(b, p->type);
                    if (!isfinite(f))
                        return mt_diag_set(d, MT_ERR_FORMAT,
                                           "byte %zu: vertex %u has a non-finite %s",
                                           b->off, i, p->role <= ROLE_Z ? "coordinate" : "texture coordinate");
                    if (p->role <= ROLE_Z)
                        xyz[p->role - ROLE_X] = f;
                    else
                        in.attr[4 + p->role - ROLE_U] = f;
                } else if (p->role >= ROLE_R && p->role <= ROLE_A) {
                    double v = is_int_type(p->type) ? (double)get_int(b, p->type) : (double)get_float(b, p->type);
                    in.attr[p->role - ROLE_R] = isfinite(v) ? unit_value(v, p->type) : 0.0f;
                }
                b->off += type_size[p->type];
                continue;
            }
            if (b->len - b->off < type_size[p->count_type])
                return truncated(b, e, i, d);
            int64_t n = get_int(b, p->count_type);
            size_t at = b->off;
            b->off += type_size[p->count_type];
            if (n < 0)
                return mt_diag_set(d, MT_ERR_FORMAT,
                                   "byte %zu: element '%s' %u has list length %lld", at, e->name, i,
                                   (long long)n);
            uint64_t bytes = (uint64_t)n * type_size[p->type];
            if (bytes > b->len - b->off)
                return truncated(b, e, i, d);
            if (p->role == ROLE_TEXCOORD && out->tri_uv && n % 2 == 0 && in.uv_base == UINT32_MAX) {
                in.uv_base = out->nuv;
                for (int64_t j = 0; j < n; j += 2) {
                    float u = get_float(b, p->type);
                    b->off += type_size[p->type];
                    float v = get_float(b, p->type);
                    b->off += type_size[p->type];
                    int err = isfinite(u) && isfinite(v) ? mesh__builder_uv(out, u, 1.0f - v) : MT_ERR_RANGE;
                    if (err == MT_ERR_RANGE)
                        return mt_diag_set(d, MT_ERR_FORMAT, "byte %zu: face %u has a non-finite texture coordinate",
                                           b->off, i);
                    if (err)
                        return mesh__builder_fail(err, "texcoord", d);
                }
                in.uv_n = (uint32_t)(n / 2);
                continue;
            }
            if (p->role != ROLE_INDICES) {
                b->off += (size_t)bytes;
                continue;
            }
            in.corners = (uint32_t)n;
            if (n < 3)
                return mt_diag_set(d, MT_ERR_FORMAT,
                                   "byte %zu: face %u has %lld vertices, needs at least 3", at, i,
                                   (long long)n);
            uint32_t first = 0, prev = 0;
            for (int64_t j = 0; j < n; j++) {
                int64_t v = get_int(b, p->type);
                if (v < 0 || v >= (int64_t)nv)
                    return mt_diag_set(
                        d, MT_ERR_RANGE,
                        "byte %zu: face %u refers to vertex %lld but only %u are defined", b->off,
                        i, (long long)v, nv);
                b->off += type_size[p->type];
                if (j == 0) {
                    first = (uint32_t)v;
                } else if (j >= 2) {
                    int err = mesh__builder_tri(out, first, prev, (uint32_t)v);
                    if (err) {
                        char where[48];
                        snprintf(where, sizeof where, "byte %zu", b->off);
                        return mesh__builder_fail(err, where, d);
                    }
                }
                prev = (uint32_t)v;
            }
        }
        if (e->kind == KIND_VERTEX)
            (void)mesh__builder_vertex(out, xyz[0], xyz[1], xyz[2]); /* reserved */
        inst_end(c, e, &in, out);
    }
    return 0;
}

/* ------------------------------------------------------------------------ */
/* ASCII body                                                                */

static int ascii_value(io_text_t *t, const ply_elem_t *e, uint32_t i, io_tok_t *tok, mt_diag_t *d)
{
    if (!mesh__text_token_any(t, tok))
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: file ends inside element '%s' %u of %u",
                           t->line, e->name, i, e->count);
    return 0;
}

static int ascii_int(io_text_t *t, io_tok_t tok, const char *what, int64_t *v, mt_diag_t *d)
{
    if (mesh__parse_int(tok, v) != IO_NUM_OK) {
        char q[IO_QUOTE_LEN];
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: bad %s '%s'", t->line, what,
                           mesh__quote(tok, q));
    }
    return 0;
}

static int ascii_coord(io_text_t *t, io_tok_t tok, int type, uint32_t i, float *out, mt_diag_t *d)
{
    char q[IO_QUOTE_LEN];
    int r;
    if (type == T_F32) {
        r = mesh__parse_float(tok, out);
    } else if (type == T_F64) {
        double x = 0;
        r = mesh__parse_double(tok, &x);
        *out = (float)x;
        if (r == IO_NUM_OK && !isfinite(*out))
            r = IO_NUM_NONFINITE;
    } else {
        int64_t v = 0;
        r = mesh__parse_int(tok, &v);
        *out = (float)v;
    }
    if (r == IO_NUM_NONFINITE)
        return mt_diag_set(d, MT_ERR_FORMAT,
                           "line %u: coordinate '%s' of vertex %u is not a finite float", t->line,
                           mesh__quote(tok, q), i);
    if (r != IO_NUM_OK)
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: bad number '%s' in vertex %u", t->line,
                           mesh__quote(tok, q), i);
    return 0;
}

static int read_ascii_elem(ply_ctx_t *c, io_text_t *t, const ply_elem_t *e, uint32_t nv, io_builder_t *out,
                           mt_diag_t *d)
{
    io_tok_t tok;
    for (uint32_t i = 0; i < e->count; i++) {
        float xyz[3] = {0, 0, 0};
        ply_inst_t in;
        inst_begin(&in, out);
        for (uint32_t k = 0; k < e->nprops; k++) {
            const ply_prop_t *p = &e->props[k];
            int err = ascii_value(t, e, i, &tok, d);
            if (err)
                return err;
            if (p->count_type == T_NONE) {
                if (p->role >= ROLE_X && p->role <= ROLE_Z) {
                    err = ascii_coord(t, tok, p->type, i, &xyz[p->role - ROLE_X], d);
                } else if (p->role == ROLE_U || p->role == ROLE_V) {
                    err = ascii_coord(t, tok, p->type, i, &in.attr[4 + p->role - ROLE_U], d);
                } else if (p->role >= ROLE_R && p->role <= ROLE_A) {
                    float v = 0.0f;
                    err = ascii_coord(t, tok, p->type, i, &v, d);
                    in.attr[p->role - ROLE_R] = unit_value(v, p->type);
                }
                if (err)
                    return err;
                continue;
            }
            int64_t n;
            err = ascii_int(t, tok, "list length", &n, d);
            if (err)
                return err;
            if (n < 0)
                return mt_diag_set(d, MT_ERR_FORMAT,
                                   "line %u: element '%s' %u has list length %lld", t->line,
                                   e->name, i, (long long)n);
            if (p->role == ROLE_INDICES && n < 3)
                return mt_diag_set(d, MT_ERR_FORMAT,
                                   "line %u: face %u has %lld vertices, needs at least 3", t->line,
                                   i, (long long)n);
            if (p->role == ROLE_INDICES)
                in.corners = (uint32_t)n;
            bool texcoord = p->role == ROLE_TEXCOORD && out->tri_uv && n % 2 == 0 && in.uv_base == UINT32_MAX;
            if (texcoord) {
                in.uv_base = out->nuv;
                in.uv_n = (uint32_t)(n / 2);
            }
            float pending_u = 0.0f;
            uint32_t first = 0, prev = 0;
            /* Each value is at least one byte, so the data bounds this loop. */
            for (int64_t j = 0; j < n; j++) {
                err = ascii_value(t, e, i, &tok, d);
                if (err)
                    return err;
                if (texcoord) {
                    float f = 0.0f;
                    if ((err = ascii_coord(t, tok, p->type, i, &f, d)) != 0)
                        return err;
                    if (j % 2 == 0) {
                        pending_u = f;
                    } else if ((err = mesh__builder_uv(out, pending_u, 1.0f - f)) != 0) {
                        return mesh__builder_fail(err, "texcoord", d);
                    }
                    continue;
                }
                if (p->role != ROLE_INDICES)
                    continue;
                int64_t v;
                err = ascii_int(t, tok, "vertex index", &v, d);
                if (err)
                    return err;
                if (v < 0 || v >= (int64_t)nv)
                    return mt_diag_set(
                        d, MT_ERR_RANGE,
                        "line %u: face %u refers to vertex %lld but only %u are defined", t->line,
                        i, (long long)v, nv);
                if (j == 0) {
                    first = (uint32_t)v;
                } else if (j >= 2) {
                    err = mesh__builder_tri(out, first, prev, (uint32_t)v);
                    if (err) {
                        char where[32];
                        snprintf(where, sizeof where, "line %u", t->line);
                        return mesh__builder_fail(err, where, d);
                    }
                }
                prev = (uint32_t)v;
            }
        }
        if (e->kind == KIND_VERTEX)
            (void)mesh__builder_vertex(out, xyz[0], xyz[1], xyz[2]); /* reserved */
        inst_end(c, e, &in, out);
    }
    return 0;
}

/* ------------------------------------------------------------------------ */

/* Checks the declared counts against the body size, then reserves the arrays. */
static int reserve_body(const io_text_t *t, const ply_header_t *h, io_builder_t *b, mt_diag_t *d)
{
    bool ascii = h->format == FMT_ASCII;
    size_t left = (size_t)(t->end - t->p);
    uint64_t need = 0, face_count = 0;
    for (uint32_t i = 0; i < h->nelems; i++) {
        const ply_elem_t *e = &h->elems[i];
        need += (uint64_t)e->count * min_instance_bytes(e, ascii);
        if (e->kind == KIND_FACE)
            face_count = e->count;
    }
    /* ASCII: the last value needs no separator. */
    if (need > (uint64_t)left + (ascii ? 1 : 0))
        return mt_diag_set(
            d, MT_ERR_FORMAT,
            "header declares elements that need at least %llu bytes but only %zu follow",
            (unsigned long long)need, left);
    if (face_count > MESH_MAX_FACES)
        return mt_diag_set(d, MT_ERR_LIMIT, "%llu faces exceed the limit of %u",
                           (unsigned long long)face_count, MESH_MAX_FACES);
    int err = mesh__builder_reserve(b, h->vertex_count, face_count);
    if (err)
        return mesh__builder_fail(err, "header", d);
    return 0;
}

/* Texture coordinates per vertex become face-varying ones (face_uv = faces);
 * the TextureFile becomes material 0's image. */
static int finish_look(ply_ctx_t *c, const char *base_dir, mesh_t *m, mt_diag_t *d)
{
    mesh_appearance_t *a = &m->look;
    if (c->vertex_uv && !a->face_uv) {
        a->face_uv = malloc(sizeof(uint32_t) * 3 * (size_t)m->face_count);
        if (!a->face_uv)
            return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the texture coordinates");
        memcpy(a->face_uv, m->faces, sizeof(uint32_t) * 3 * (size_t)m->face_count);
        free(a->uv);
        a->uv = c->vertex_uv;
        a->uv_count = m->vertex_count;
        c->vertex_uv = NULL;
    }
    if (!c->h->texture[0] || !a->face_uv)
        return 0;
    char *data = NULL;
    size_t len = 0;
    mt_diag_t rd = {{0}};
    if (mesh__read_relative(base_dir, c->h->texture, IO_MAX_IMAGE_FILE_BYTES, &data, &len, &rd) != 0) {
        mesh__look_warn(a, "texture %s (drawn without it)", rd.msg);
        return 0;
    }
    a->images = calloc(1, sizeof *a->images);
    a->materials = malloc(sizeof *a->materials);
    if (!a->images || !a->materials) {
        free(data);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the texture");
    }
    int err = mesh_image_decode(data, len, c->h->texture, &a->images[0], d);
    free(data);
    if (err)
        return err;
    a->image_count = 1;
    a->materials[0] = mesh_material_default();
    a->materials[0].image = 0;
    snprintf(a->materials[0].name, sizeof a->materials[0].name, "texture");
    a->material_count = 1;
    return 0;
}

int mesh_read_ply_dir(const char *data, size_t len, const char *base_dir, mesh_t *out, mt_diag_t *d)
{
    memset(out, 0, sizeof *out);
    ply_header_t *h = calloc(1, sizeof *h);
    if (!h)
        return mt_diag_set(d, MT_ERR_NOMEM, "%s", mt_strerror(MT_ERR_NOMEM));
    io_text_t t;
    mesh__text_init(&t, data, len);
    io_builder_t b = {0};
    ply_ctx_t c = {.h = h};
    int err = parse_header(&t, h, d);
    if (!err)
        err = reserve_body(&t, h, &b, d);
    if (!err && h->have_color)
        err = mesh__builder_enable_colors(&b);
    if (!err && (h->have_face_uv || h->have_vertex_uv) && !h->have_face_uv) {
        c.vertex_uv = malloc(sizeof(float) * 2 * (size_t)(h->vertex_count ? h->vertex_count : 1));
        err = c.vertex_uv ? 0 : MT_ERR_NOMEM;
    }
    if (!err && h->have_face_uv)
        err = mesh__builder_enable_face_uv(&b);
    if (err == MT_ERR_NOMEM)
        mt_diag_set(d, err, "%s", mt_strerror(err));
    if (!err) {
        bin_t bin = {(const unsigned char *)data, (size_t)(t.p - data), len, h->format == FMT_BE};
        for (uint32_t i = 0; i < h->nelems && !err; i++) {
            if (h->format == FMT_ASCII)
                err = read_ascii_elem(&c, &t, &h->elems[i], h->vertex_count, &b, d);
            else
                err = read_binary_elem(&c, &bin, &h->elems[i], h->vertex_count, &b, d);
        }
    }
    if (err) {
        free(h);
        free(c.vertex_uv);
        mesh__builder_free(&b);
        return err;
    }
    err = mesh__builder_finish(&b, out, d);
    if (!err)
        err = finish_look(&c, base_dir, out, d);
    free(h);
    free(c.vertex_uv);
    if (err)
        mesh_free(out);
    return err;
}

int mesh_read_ply(const char *data, size_t len, mesh_t *out, mt_diag_t *d)
{
    return mesh_read_ply_dir(data, len, NULL, out, d);
}
