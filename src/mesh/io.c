/* Mesh input: format guessing, the reader dispatcher, mesh_load, shared parsing helpers. */
#include "mesh/io.h"

#include "mesh/io_internal.h"

#include "core/input_file.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>


/* ------------------------------------------------------------------------ */
/* Text cursor                                                               */

void mesh__text_init(io_text_t *t, const char *data, size_t len)
{
    memset(t, 0, sizeof *t);
    if (!data)
        data = ""; /* (NULL, 0) is an empty file; memchr must not see NULL */
    t->p = data;
    t->end = data + len;
    t->line = 1;
}

static bool is_blank(char c)
{
    return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

/* At `p`, a '\' followed by a line break ("\\\n" or "\\\r\n")? Returns its length. */
static size_t continuation_len(const io_text_t *t, const char *p)
{
    if (!t->continuation || *p != '\\')
        return 0;
    if (t->end - p >= 2 && p[1] == '\n')
        return 2;
    if (t->end - p >= 3 && p[1] == '\r' && p[2] == '\n')
        return 3;
    return 0;
}

/* Skips blanks (and line continuations) on the current line. */
static void skip_blanks(io_text_t *t)
{
    while (t->p < t->end) {
        if (is_blank(*t->p)) {
            t->p++;
            continue;
        }
        size_t c = continuation_len(t, t->p);
        if (c) {
            t->p += c;
            t->line++;
            continue;
        }
        break;
    }
}

static void read_token(io_text_t *t, io_tok_t *tok)
{
    const char *s = t->p;
    while (t->p < t->end && !is_blank(*t->p) && *t->p != '\n' && !continuation_len(t, t->p))
        t->p++;
    tok->s = s;
    tok->n = (size_t)(t->p - s);
}

bool mesh__text_token(io_text_t *t, io_tok_t *tok)
{
    skip_blanks(t);
    if (t->p >= t->end || *t->p == '\n')
        return false;
    if (t->hash_comments && *t->p == '#') {
        /* Comment: leave the cursor at the line break. */
        while (t->p < t->end && *t->p != '\n')
            t->p++;
        return false;
    }
    read_token(t, tok);
    return true;
}

bool mesh__text_token_any(io_text_t *t, io_tok_t *tok)
{
    for (;;) {
        if (mesh__text_token(t, tok))
            return true;
        if (t->p >= t->end)
            return false;
        mesh__text_skip_line(t);
    }
}

void mesh__text_skip_line(io_text_t *t)
{
    const char *nl = memchr(t->p, '\n', (size_t)(t->end - t->p));
    if (nl) {
        t->p = nl + 1;
        t->line++;
    } else {
        t->p = t->end;
    }
}

bool mesh__text_line_empty(io_text_t *t)
{
    io_tok_t tok;
    const char *save = t->p;
    uint32_t line = t->line;
    bool empty = !mesh__text_token(t, &tok);
    if (!empty) {
        t->p = save;
        t->line = line;
    }
    return empty;
}

bool mesh__text_at_end(const io_text_t *t)
{
    return t->p >= t->end;
}

bool mesh__tok_eq(io_tok_t tok, const char *word)
{
    size_t n = strlen(word);
    return tok.n == n && memcmp(tok.s, word, n) == 0;
}

bool mesh__tok_ieq(io_tok_t tok, const char *word)
{
    size_t n = strlen(word);
    return tok.n == n && strncasecmp(tok.s, word, n) == 0;
}

/* ------------------------------------------------------------------------ */
/* Numbers                                                                   */

/* Longest number token accepted; "%.17g" of any double is at most 24 chars,
 * so this leaves room for hand-written zeros while keeping the copy on the stack. */
#define IO_NUM_MAX 127

static bool copy_number(io_tok_t tok, char buf[IO_NUM_MAX + 1])
{
    if (tok.n == 0 || tok.n > IO_NUM_MAX)
        return false;
    memcpy(buf, tok.s, tok.n);
    buf[tok.n] = 0;
    /* strtof would skip leading blanks and accept embedded NULs as an end. */
    for (size_t i = 0; i < tok.n; i++)
        if (buf[i] == 0 || is_blank(buf[i]) || buf[i] == '\n')
            return false;
    return true;
}

int mesh__parse_float(io_tok_t tok, float *out)
{
    char buf[IO_NUM_MAX + 1], *endp;
    if (!copy_number(tok, buf))
        return IO_NUM_SYNTAX;
    errno = 0;
    float v = strtof(buf, &endp);
    if (endp != buf + tok.n)
        return IO_NUM_SYNTAX;
    /* ERANGE with a finite result is underflow to a subnormal or zero: keep it. */
    if (!isfinite(v))
        return IO_NUM_NONFINITE;
    *out = v;
    return IO_NUM_OK;
}

int mesh__parse_double(io_tok_t tok, double *out)
{
    char buf[IO_NUM_MAX + 1], *endp;
    if (!copy_number(tok, buf))
        return IO_NUM_SYNTAX;
    errno = 0;
    double v = strtod(buf, &endp);
    if (endp != buf + tok.n)
        return IO_NUM_SYNTAX;
    if (!isfinite(v))
        return IO_NUM_NONFINITE;
    *out = v;
    return IO_NUM_OK;
}

int mesh__parse_int(io_tok_t tok, int64_t *out)
{
    size_t i = 0;
    bool neg = false;
    if (i < tok.n && (tok.s[i] == '-' || tok.s[i] == '+'))
        neg = tok.s[i++] == '-';
    if (i == tok.n)
        return IO_NUM_SYNTAX;
    uint64_t v = 0;
    bool overflow = false;
    for (; i < tok.n; i++) {
        unsigned c = (unsigned char)tok.s[i];
        if (c < '0' || c > '9')
            return IO_NUM_SYNTAX;
        if (v > (uint64_t)INT64_MAX / 10)
            overflow = true; /* keep scanning so "12x" is still a syntax error */
        else
            v = v * 10 + (c - '0');
    }
    if (overflow || v > (uint64_t)INT64_MAX)
        return IO_NUM_NONFINITE;
    *out = neg ? -(int64_t)v : (int64_t)v;
    return IO_NUM_OK;
}

const char *mesh__quote(io_tok_t tok, char buf[IO_QUOTE_LEN])
{
    size_t keep = tok.n, max = IO_QUOTE_LEN - 4;
    bool cut = keep > max;
    if (cut)
        keep = max - 3;
    size_t o = 0;
    for (size_t i = 0; i < keep; i++) {
        unsigned char c = (unsigned char)tok.s[i];
        buf[o++] = (c >= 0x20 && c < 0x7f) ? (char)c : '?';
    }
    if (cut) {
        memcpy(buf + o, "...", 3);
        o += 3;
    }
    buf[o] = 0;
    return buf;
}

/* ------------------------------------------------------------------------ */
/* Builder                                                                   */

/* Grows `*p` (elements of `elem` bytes, `*cap` of them) to hold at least
 * `need`, doubling, never beyond `max`. */
static int grow(void **p, uint32_t *cap, uint64_t need, size_t elem, uint32_t max)
{
    if (need <= *cap)
        return 0;
    if (need > max)
        return MT_ERR_LIMIT;
    uint64_t n = *cap ? (uint64_t)*cap * 2 : 1024;
    if (n < need)
        n = need;
    if (n > max)
        n = max;
    void *q = realloc(*p, (size_t)n * elem);
    if (!q)
        return MT_ERR_NOMEM;
    *p = q;
    *cap = (uint32_t)n;
    return 0;
}

/* Keeps the optional per-vertex / per-triangle arrays as large as the
 * capacities of the positions / triangles they go with. */
static int grow_attrs(io_builder_t *b)
{
    if (b->col) {
        void *q = realloc(b->col, sizeof(float) * 4 * (size_t)(b->vcap ? b->vcap : 1));
        if (!q)
            return MT_ERR_NOMEM;
        b->col = q;
    }
    if (b->tri_uv) {
        void *q = realloc(b->tri_uv, sizeof(uint32_t) * 3 * (size_t)(b->tcap ? b->tcap : 1));
        if (!q)
            return MT_ERR_NOMEM;
        b->tri_uv = q;
    }
    if (b->tri_mat) {
        void *q = realloc(b->tri_mat, sizeof(uint32_t) * (size_t)(b->tcap ? b->tcap : 1));
        if (!q)
            return MT_ERR_NOMEM;
        b->tri_mat = q;
    }
    return 0;
}

int mesh__builder_reserve(io_builder_t *b, uint64_t vertices, uint64_t triangles)
{
    int err = grow((void **)&b->pos, &b->vcap, vertices, 3 * sizeof(float), MESH_MAX_VERTICES);
    if (!err)
        err = grow((void **)&b->tri, &b->tcap, triangles, 3 * sizeof(uint32_t), MESH_MAX_FACES);
    return err ? err : grow_attrs(b);
}

int mesh__builder_grow_vertices(io_builder_t *b)
{
    int err = grow((void **)&b->pos, &b->vcap, (uint64_t)b->nv + 1, 3 * sizeof(float), MESH_MAX_VERTICES);
    return err ? err : grow_attrs(b);
}

int mesh__builder_grow_tris(io_builder_t *b)
{
    int err = grow((void **)&b->tri, &b->tcap, (uint64_t)b->nt + 1, 3 * sizeof(uint32_t), MESH_MAX_FACES);
    return err ? err : grow_attrs(b);
}

int mesh__builder_enable_colors(io_builder_t *b)
{
    if (b->col)
        return 0;
    b->col = malloc(sizeof(float) * 4 * (size_t)(b->vcap ? b->vcap : 1));
    if (!b->col)
        return MT_ERR_NOMEM;
    for (size_t i = 0; i < 4 * (size_t)b->nv; i++)
        b->col[i] = 1.0f;
    return 0;
}

int mesh__builder_uv(io_builder_t *b, float u, float v)
{
    int err = grow((void **)&b->uv, &b->uvcap, (uint64_t)b->nuv + 1, 2 * sizeof(float), MESH_MAX_VERTICES);
    if (err)
        return err;
    b->uv[2 * (size_t)b->nuv] = u;
    b->uv[2 * (size_t)b->nuv + 1] = v;
    b->nuv++;
    return 0;
}

int mesh__builder_enable_face_uv(io_builder_t *b)
{
    if (b->tri_uv)
        return 0;
    /* Corners without a coordinate (before this, or written without one)
     * point at one (0,0) entry: a material that samples there gets a colour,
     * never an out-of-range index. */
    int err = mesh__builder_uv(b, 0.0f, 0.0f);
    if (err)
        return err;
    b->uv_none = b->nuv - 1;
    b->tri_uv = malloc(sizeof(uint32_t) * 3 * (size_t)(b->tcap ? b->tcap : 1));
    if (!b->tri_uv)
        return MT_ERR_NOMEM;
    for (size_t i = 0; i < 3 * (size_t)b->nt; i++)
        b->tri_uv[i] = b->uv_none;
    return 0;
}

int mesh__builder_enable_face_material(io_builder_t *b)
{
    if (b->tri_mat)
        return 0;
    b->tri_mat = calloc(b->tcap ? b->tcap : 1, sizeof(uint32_t));
    return b->tri_mat ? 0 : MT_ERR_NOMEM;
}

void mesh__builder_free(io_builder_t *b)
{
    free(b->pos);
    free(b->tri);
    free(b->col);
    free(b->tri_uv);
    free(b->tri_mat);
    free(b->uv);
    mesh_appearance_free(&b->look);
    memset(b, 0, sizeof *b);
}

int mesh__builder_fail(int err, const char *where, mt_diag_t *d)
{
    if (err == MT_ERR_LIMIT)
        return mt_diag_set(d, err, "%s: mesh too large (limits are %u vertices and %u triangles)",
                           where, MESH_MAX_VERTICES, MESH_MAX_FACES);
    return mt_diag_set(d, err, "%s: %s", where, mt_strerror(err));
}

int mesh__builder_finish(io_builder_t *b, mesh_t *out, mt_diag_t *d)
{
    memset(out, 0, sizeof *out);
    if (b->nt == 0) {
        uint32_t nv = b->nv;
        mesh__builder_free(b);
        return mt_diag_set(d, MT_ERR_EMPTY, "no triangles (%u vertices, no faces)", nv);
    }
    /* Trim the slack of the doubling growth; a failed shrink keeps the old block. */
    if (b->nv < b->vcap) {
        void *q = realloc(b->pos, sizeof(float) * 3 * (size_t)(b->nv ? b->nv : 1));
        if (q)
            b->pos = q;
    }
    if (b->nt < b->tcap) {
        void *q = realloc(b->tri, sizeof(uint32_t) * 3 * (size_t)b->nt);
        if (q)
            b->tri = q;
    }
    out->vertex_count = b->nv;
    out->face_count = b->nt;
    out->positions = b->pos;
    out->faces = b->tri;
    b->pos = NULL;
    b->tri = NULL;
    /* The appearance: the attributes collected, then what the reader set in b->look. */
    out->look = b->look;
    memset(&b->look, 0, sizeof b->look);
    out->look.color = b->col;
    b->col = NULL;
    if (b->tri_uv && b->nuv) {
        out->look.uv = b->uv;
        out->look.uv_count = b->nuv;
        out->look.face_uv = b->tri_uv;
        b->uv = NULL;
        b->tri_uv = NULL;
    }
    out->look.face_material = b->tri_mat;
    b->tri_mat = NULL;
    mesh__builder_free(b);
    if (!out->positions) {
        /* No vertices but triangles cannot pass validation; keep mesh_t's "allocated" rule. */
        out->positions = malloc(sizeof(float) * 3);
        if (!out->positions) {
            mesh_free(out);
            return mt_diag_set(d, MT_ERR_NOMEM, "%s", mt_strerror(MT_ERR_NOMEM));
        }
    }
    char why[256];
    if (mesh_validate(out, why, sizeof why) != 0) {
        mesh_free(out);
        return mt_diag_set(d, MT_ERR_FORMAT, "%s", why);
    }
    return 0;
}

/* ------------------------------------------------------------------------ */
/* Format guessing                                                           */

static bool starts_with(const char *data, size_t len, const char *word)
{
    size_t n = strlen(word);
    return len >= n && memcmp(data, word, n) == 0;
}

/* An OFF keyword: [ST][C][N][4][n]OFF, alone or followed by blanks/digits. */
static bool looks_like_off(const char *data, size_t len)
{
    size_t i = 0;
    while (i < len && (is_blank(data[i]) || data[i] == '\n'))
        i++;
    static const char *const prefixes[] = {"STCNOFF", "STCOFF", "STNOFF", "STOFF", "CNOFF",
                                           "COFF",    "NOFF",   "4OFF",   "nOFF",  "OFF"};
    for (size_t k = 0; k < sizeof prefixes / sizeof prefixes[0]; k++) {
        size_t n = strlen(prefixes[k]);
        if (len - i >= n && memcmp(data + i, prefixes[k], n) == 0) {
            if (len - i == n)
                return true;
            char c = data[i + n];
            return is_blank(c) || c == '\n' || (c >= '0' && c <= '9');
        }
    }
    return false;
}

static bool binary_stl_size(const char *data, size_t len)
{
    if (len < 84)
        return false;
    const unsigned char *u = (const unsigned char *)data + 80;
    uint64_t n = (uint64_t)u[0] | (uint64_t)u[1] << 8 | (uint64_t)u[2] << 16 | (uint64_t)u[3] << 24;
    return 84 + 50 * n == len;
}

static mesh_format_t format_from_extension(const char *path)
{
    if (!path)
        return MESH_FORMAT_UNKNOWN;
    const char *slash = strrchr(path, '/');
    const char *dot = strrchr(slash ? slash + 1 : path, '.');
    if (!dot)
        return MESH_FORMAT_UNKNOWN;
    static const struct {
        const char *ext;
        mesh_format_t f;
    } table[] = {
        {".obj", MESH_FORMAT_OBJ}, {".off", MESH_FORMAT_OFF},   {".ply", MESH_FORMAT_PLY},
        {".stl", MESH_FORMAT_STL}, {".gltf", MESH_FORMAT_GLTF}, {".glb", MESH_FORMAT_GLB},
    };
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++)
        if (strcasecmp(dot, table[i].ext) == 0)
            return table[i].f;
    return MESH_FORMAT_UNKNOWN;
}

/* Weak content hints, used only when neither the magic nor the extension decides. */
static mesh_format_t format_from_text(const char *data, size_t len)
{
    size_t i = 0;
    while (i < len && (is_blank(data[i]) || data[i] == '\n'))
        i++;
    if (i < len && data[i] == '{')
        return MESH_FORMAT_GLTF;
    /* OBJ: some line within the first 64 KiB starts with "v " or "f ". */
    size_t lim = len < 65536 ? len : 65536;
    for (size_t p = 0; p + 2 <= lim;) {
        if ((data[p] == 'v' || data[p] == 'f') && (data[p + 1] == ' ' || data[p + 1] == '\t'))
            return MESH_FORMAT_OBJ;
        const char *nl = memchr(data + p, '\n', lim - p);
        if (!nl)
            break;
        p = (size_t)(nl - data) + 1;
    }
    return MESH_FORMAT_UNKNOWN;
}

mesh_format_t mesh_format_guess(const char *path, const void *vdata, size_t len)
{
    const char *data = vdata;
    if (data && len > 0) {
        if (starts_with(data, len, "ply\n") || starts_with(data, len, "ply\r\n"))
            return MESH_FORMAT_PLY;
        if (starts_with(data, len, "glTF"))
            return MESH_FORMAT_GLB;
        /* Before "solid": binary STL headers are free text and often start with it. */
        if (binary_stl_size(data, len))
            return MESH_FORMAT_STL;
        if (looks_like_off(data, len))
            return MESH_FORMAT_OFF;
        size_t i = 0;
        while (i < len && (is_blank(data[i]) || data[i] == '\n'))
            i++;
        if (len - i >= 6 && strncasecmp(data + i, "solid", 5) == 0 &&
            (is_blank(data[i + 5]) || data[i + 5] == '\n'))
            return MESH_FORMAT_STL;
    }
    mesh_format_t f = format_from_extension(path);
    if (f != MESH_FORMAT_UNKNOWN || !data)
        return f;
    return format_from_text(data, len);
}

const char *mesh_format_name(mesh_format_t f)
{
    switch (f) {
    case MESH_FORMAT_OBJ:
        return "OBJ";
    case MESH_FORMAT_OFF:
        return "OFF";
    case MESH_FORMAT_PLY:
        return "PLY";
    case MESH_FORMAT_STL:
        return "STL";
    case MESH_FORMAT_GLTF:
        return "glTF";
    case MESH_FORMAT_GLB:
        return "glb";
    case MESH_FORMAT_UNKNOWN:
        break;
    }
    return "unknown";
}

/* ------------------------------------------------------------------------ */
/* Dispatch and load                                                         */

int mesh_read(mesh_format_t f, const char *data, size_t len, const char *base_dir, mesh_t *out,
              mt_diag_t *d)
{
    memset(out, 0, sizeof *out);
    if (!data && len > 0)
        return mt_diag_set(d, MT_ERR_INVALID, "no data");
    if (!data)
        data = "";
    int err;
    switch (f) {
    case MESH_FORMAT_OBJ:
        err = mesh_read_obj_dir(data, len, base_dir, out, d);
        break;
    case MESH_FORMAT_OFF:
        err = mesh_read_off(data, len, out, d);
        break;
    case MESH_FORMAT_PLY:
        err = mesh_read_ply_dir(data, len, base_dir, out, d);
        break;
    case MESH_FORMAT_STL:
        err = mesh_read_stl(data, len, out, d);
        break;
    case MESH_FORMAT_GLTF:
        err = mesh_read_gltf(data, len, base_dir, out, d);
        break;
    case MESH_FORMAT_GLB:
        err = mesh_read_glb(data, len, base_dir, out, d);
        break;
    default:
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "unknown mesh format (supported: .obj .off .ply .stl .gltf .glb)");
    }
    if (err) {
        mesh_free(out);
        return err;
    }
    /* The same rules for every format, whoever wrote the reader: a mesh to
     * animate needs triangles, and what leaves here passes mesh_validate. */
    if (out->face_count == 0) {
        uint32_t nv = out->vertex_count;
        mesh_free(out);
        return mt_diag_set(d, MT_ERR_EMPTY, "no triangles (%u vertices, no faces)", nv);
    }
    char why[256];
    if (mesh_validate(out, why, sizeof why) != 0) {
        mesh_free(out);
        return mt_diag_set(d, MT_ERR_FORMAT, "%s", why);
    }
    return 0;
}

/* Reads a whole mesh file by the input rules (core/input_file.h: a regular
 * file of at most MESH_MAX_FILE_BYTES, never blocking on a FIFO) into a
 * malloc'd buffer (one spare NUL byte, never relied on by the readers). */
static int read_file(const char *path, char **data, size_t *len, mt_diag_t *d)
{
    int err = mt_input_read(path, MESH_MAX_FILE_BYTES, data, len, d);
    if (!err && *len == 0) {
        free(*data);
        *data = NULL;
        return mt_diag_set(d, MT_ERR_EMPTY, "file is empty");
    }
    return err;
}

int mesh_load(const char *path, mesh_t *out, mt_diag_t *d)
{
    memset(out, 0, sizeof *out);
    if (!path || !*path)
        return mt_diag_set(d, MT_ERR_INVALID, "mesh_load: empty path");
    char *data;
    size_t len;
    int err = read_file(path, &data, &len, d);
    if (!err) {
        /* base_dir: the file's folder, so a .gltf finds its .bin next to it. */
        char *base = strdup(path);
        if (!base) {
            err = mt_diag_set(d, MT_ERR_NOMEM, "%s", mt_strerror(MT_ERR_NOMEM));
        } else {
            char *slash = strrchr(base, '/');
            if (slash == base)
                base[1] = 0; /* "/x.gltf" → "/" */
            else if (slash)
                *slash = 0;
            else
                strcpy(base, ".");
            mesh_format_t f = mesh_format_guess(path, data, len);
            err = mesh_read(f, data, len, base, out, d);
            free(base);
        }
        free(data);
    }
    if (err)
        mt_diag_prefix(d, path);
    return err;
}
