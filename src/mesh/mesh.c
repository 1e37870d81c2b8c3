/* Mesh arrays and their appearance: allocation, copy, validation, bounding box and enclosed volume. */
#include "mesh/mesh.h"

#include "core/error.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

int mesh_alloc(mesh_t *m, uint32_t vertex_count, uint32_t face_count)
{
    memset(m, 0, sizeof *m);
    if (vertex_count > MESH_MAX_VERTICES || face_count > MESH_MAX_FACES)
        return MT_ERR_LIMIT;
    /* malloc(0) may return NULL; keep one element so an empty mesh is still "allocated". */
    m->positions = malloc(sizeof(float) * 3 * (vertex_count ? vertex_count : 1));
    m->faces = malloc(sizeof(uint32_t) * 3 * (face_count ? face_count : 1));
    if (!m->positions || !m->faces) {
        mesh_free(m);
        return MT_ERR_NOMEM;
    }
    m->vertex_count = vertex_count;
    m->face_count = face_count;
    return 0;
}

mesh_material_t mesh_material_default(void)
{
    /* Not metallic, fully rough: a painted or scanned surface (glTF's own
     * default material is metallic, which no OBJ or PLY author meant). */
    return (mesh_material_t){.base_color = {1.0f, 1.0f, 1.0f, 1.0f}, .image = -1,
                             .alpha_cutoff = 0.5f, .double_sided = true, .metallic = 0.0f, .roughness = 1.0f};
}

bool mesh_has_appearance(const mesh_t *m)
{
    const mesh_appearance_t *a = &m->look;
    if (a->color)
        return true;
    for (uint32_t i = 0; i < a->material_count; i++) {
        const mesh_material_t *mt = &a->materials[i];
        if ((mt->image >= 0 && a->face_uv) || mt->unlit || mt->alpha_mode != MESH_ALPHA_OPAQUE)
            return true;
        for (int c = 0; c < 4; c++)
            if (mt->base_color[c] != 1.0f)
                return true;
    }
    return false;
}

void mesh_appearance_free(mesh_appearance_t *a)
{
    if (!a)
        return;
    free(a->uv);
    free(a->face_uv);
    free(a->color);
    free(a->normal);
    free(a->face_material);
    free(a->materials);
    for (uint32_t i = 0; a->images && i < a->image_count; i++) {
        free(a->images[i].rgba);
        free(a->images[i].encoded);
    }
    free(a->images);
    memset(a, 0, sizeof *a);
}

void mesh_free(mesh_t *m)
{
    if (!m)
        return;
    free(m->positions);
    free(m->faces);
    mesh_appearance_free(&m->look);
    memset(m, 0, sizeof *m);
}

/* malloc + memcpy of n bytes; NULL source gives NULL (and *ok stays). */
static void *dup_bytes(const void *src, size_t n, bool *ok)
{
    if (!src)
        return NULL;
    void *p = malloc(n ? n : 1);
    if (!p) {
        *ok = false;
        return NULL;
    }
    memcpy(p, src, n);
    return p;
}

int mesh_copy(mesh_t *dst, const mesh_t *src)
{
    int err = mesh_alloc(dst, src->vertex_count, src->face_count);
    if (err)
        return err;
    memcpy(dst->positions, src->positions, sizeof(float) * 3 * src->vertex_count);
    memcpy(dst->faces, src->faces, sizeof(uint32_t) * 3 * src->face_count);
    dst->y_up_by_format = src->y_up_by_format;
    const mesh_appearance_t *a = &src->look;
    mesh_appearance_t *b = &dst->look;
    bool ok = true;
    size_t nv = src->vertex_count, nf = src->face_count;
    b->uv = dup_bytes(a->uv, sizeof(float) * 2 * a->uv_count, &ok);
    b->uv_count = a->uv_count;
    b->face_uv = dup_bytes(a->face_uv, sizeof(uint32_t) * 3 * nf, &ok);
    b->color = dup_bytes(a->color, sizeof(float) * 4 * nv, &ok);
    b->normal = dup_bytes(a->normal, sizeof(float) * 3 * nv, &ok);
    b->face_material = dup_bytes(a->face_material, sizeof(uint32_t) * nf, &ok);
    b->materials = dup_bytes(a->materials, sizeof(mesh_material_t) * a->material_count, &ok);
    b->material_count = a->material_count;
    memcpy(b->warning, a->warning, sizeof b->warning);
    if (a->image_count && ok) {
        b->images = calloc(a->image_count, sizeof *b->images);
        ok = b->images != NULL;
        for (uint32_t i = 0; ok && i < a->image_count; i++) {
            const mesh_image_t *s = &a->images[i];
            mesh_image_t *t = &b->images[i];
            *t = *s;
            t->rgba = t->encoded = NULL;
            b->image_count = i + 1; /* so that a failure frees what was copied */
            t->rgba = dup_bytes(s->rgba, (size_t)s->width * s->height * 4, &ok);
            t->encoded = dup_bytes(s->encoded, s->encoded_size, &ok);
        }
    }
    if (!ok) {
        mesh_free(dst);
        return MT_ERR_NOMEM;
    }
    return 0;
}

/* The appearance half of mesh_validate. */
static int validate_look(const mesh_t *m, char *why, size_t why_len)
{
    const mesh_appearance_t *a = &m->look;
#define LOOK_FAIL(...)                                                                             \
    do {                                                                                           \
        if (why)                                                                                   \
            snprintf(why, why_len, __VA_ARGS__);                                                   \
        return MT_ERR_FORMAT;                                                                      \
    } while (0)
    if (a->face_uv && !a->uv)
        LOOK_FAIL("texture coordinates are indexed but there are none");
    for (uint32_t i = 0; a->uv && i < 2 * a->uv_count; i++)
        if (!isfinite(a->uv[i]))
            LOOK_FAIL("texture coordinate %u is not finite", i / 2);
    for (size_t i = 0; a->face_uv && i < 3 * (size_t)m->face_count; i++)
        if (a->face_uv[i] >= a->uv_count)
            LOOK_FAIL("face %zu uses texture coordinate %u but there are only %u", i / 3, a->face_uv[i],
                      a->uv_count);
    for (size_t i = 0; a->color && i < 4 * (size_t)m->vertex_count; i++)
        if (!(a->color[i] >= 0.0f && a->color[i] <= 1.0f))
            LOOK_FAIL("vertex %zu has a colour outside [0,1]", i / 4);
    for (size_t i = 0; a->normal && i < 3 * (size_t)m->vertex_count; i++)
        if (!isfinite(a->normal[i]))
            LOOK_FAIL("vertex %zu has a non-finite normal", i / 3);
    if (a->material_count > MESH_MAX_MATERIALS || a->image_count > MESH_MAX_IMAGES)
        LOOK_FAIL("%u materials / %u images exceed the limits (%u / %u)", a->material_count, a->image_count,
                  MESH_MAX_MATERIALS, MESH_MAX_IMAGES);
    for (size_t i = 0; a->face_material && i < m->face_count; i++)
        if (a->face_material[i] >= (a->material_count ? a->material_count : 1))
            LOOK_FAIL("face %zu uses material %u but there are only %u", i, a->face_material[i],
                      a->material_count);
    for (uint32_t i = 0; i < a->material_count; i++) {
        const mesh_material_t *mt = &a->materials[i];
        if (mt->image < -1 || mt->image >= (int32_t)a->image_count)
            LOOK_FAIL("material %u uses image %d but there are only %u", i, mt->image, a->image_count);
        for (int c = 0; c < 4; c++)
            if (!(mt->base_color[c] >= 0.0f && mt->base_color[c] <= 1.0f))
                LOOK_FAIL("material %u has a base colour outside [0,1]", i);
        if (!(mt->metallic >= 0.0f && mt->metallic <= 1.0f) || !(mt->roughness >= 0.0f && mt->roughness <= 1.0f))
            LOOK_FAIL("material %u has a metallic or roughness factor outside [0,1]", i);
        if (!(mt->alpha_cutoff >= 0.0f) || !isfinite(mt->alpha_cutoff) || mt->alpha_mode > MESH_ALPHA_BLEND ||
            mt->wrap_s > MESH_WRAP_MIRROR || mt->wrap_t > MESH_WRAP_MIRROR)
            LOOK_FAIL("material %u has an invalid alpha mode, cutoff or wrap mode", i);
    }
    uint64_t pixels = 0;
    for (uint32_t i = 0; i < a->image_count; i++) {
        const mesh_image_t *im = &a->images[i];
        if (!im->rgba || im->width == 0 || im->height == 0 || im->width > MESH_IMAGE_MAX_SIDE ||
            im->height > MESH_IMAGE_MAX_SIDE || (uint64_t)im->width * im->height > MESH_IMAGE_MAX_PIXELS)
            LOOK_FAIL("image %u is %ux%u (at most %u per side and %u pixels)", i, im->width, im->height,
                      MESH_IMAGE_MAX_SIDE, MESH_IMAGE_MAX_PIXELS);
        pixels += (uint64_t)im->width * im->height;
    }
    if (pixels > MESH_IMAGES_MAX_PIXELS)
        LOOK_FAIL("the images hold %llu pixels, more than the %llu allowed", (unsigned long long)pixels,
                  (unsigned long long)MESH_IMAGES_MAX_PIXELS);
#undef LOOK_FAIL
    return 0;
}

int mesh_validate(const mesh_t *m, char *why, size_t why_len)
{
    if (m->vertex_count > MESH_MAX_VERTICES || m->face_count > MESH_MAX_FACES) {
        if (why)
            snprintf(why, why_len, "%u vertices / %u faces exceed the limits (%u / %u)",
                     m->vertex_count, m->face_count, MESH_MAX_VERTICES, MESH_MAX_FACES);
        return MT_ERR_FORMAT;
    }
    for (uint32_t i = 0; i < 3 * m->vertex_count; i++) {
        if (!isfinite(m->positions[i])) {
            if (why)
                snprintf(why, why_len, "vertex %u has a non-finite coordinate", i / 3);
            return MT_ERR_FORMAT;
        }
    }
    for (uint32_t i = 0; i < 3 * m->face_count; i++) {
        if (m->faces[i] >= m->vertex_count) {
            if (why)
                snprintf(why, why_len, "face %u uses vertex %u but there are only %u vertices",
                         i / 3, m->faces[i], m->vertex_count);
            return MT_ERR_FORMAT;
        }
    }
    return validate_look(m, why, why_len);
}

void mesh_bbox(const float *p, uint32_t n, float min[3], float max[3])
{
    if (n == 0) {
        min[0] = min[1] = min[2] = max[0] = max[1] = max[2] = 0.0f;
        return;
    }
    for (int k = 0; k < 3; k++)
        min[k] = max[k] = p[k];
    for (uint32_t i = 1; i < n; i++)
        for (int k = 0; k < 3; k++) {
            float v = p[3 * i + k];
            if (v < min[k])
                min[k] = v;
            if (v > max[k])
                max[k] = v;
        }
}

double mesh_bbox_diagonal(const float *p, uint32_t n)
{
    float lo[3], hi[3];
    mesh_bbox(p, n, lo, hi);
    double dx = (double)hi[0] - lo[0], dy = (double)hi[1] - lo[1], dz = (double)hi[2] - lo[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

double mesh_signed_volume(const float *p, const uint32_t *f, uint32_t face_count)
{
    /* Divergence theorem: each triangle with the origin spans a signed
     * tetrahedron of volume a·(b×c)/6 (thesis eq. 3.27; DESIGN §4). Double
     * precision because the terms cancel heavily for meshes far from the origin. */
    double sum = 0.0;
    for (uint32_t t = 0; t < face_count; t++) {
        const float *a = p + 3 * f[3 * t], *b = p + 3 * f[3 * t + 1], *c = p + 3 * f[3 * t + 2];
        double cx = (double)b[1] * c[2] - (double)b[2] * c[1];
        double cy = (double)b[2] * c[0] - (double)b[0] * c[2];
        double cz = (double)b[0] * c[1] - (double)b[1] * c[0];
        sum += a[0] * cx + a[1] * cy + a[2] * cz;
    }
    return sum / 6.0;
}

/* ---- up axis ---------------------------------------------------------------- */

static const char *const up_names[MESH_UP_COUNT] = {"+y", "-y", "+x", "-x", "+z", "-z"};

int mesh_up_parse(const char *s, mesh_up_t *out)
{
    if (!s || !out)
        return MT_ERR_INVALID;
    const char *axis = s[0] == '+' || s[0] == '-' ? s + 1 : s;
    bool neg = s[0] == '-';
    if (strlen(axis) != 1)
        return MT_ERR_INVALID;
    switch (axis[0]) {
    case 'x':
    case 'X':
        *out = neg ? MESH_UP_NEG_X : MESH_UP_POS_X;
        return 0;
    case 'y':
    case 'Y':
        *out = neg ? MESH_UP_NEG_Y : MESH_UP_POS_Y;
        return 0;
    case 'z':
    case 'Z':
        *out = neg ? MESH_UP_NEG_Z : MESH_UP_POS_Z;
        return 0;
    default:
        return MT_ERR_INVALID;
    }
}

const char *mesh_up_name(mesh_up_t up)
{
    return (unsigned)up < MESH_UP_COUNT ? up_names[up] : "?";
}

void mesh_up_rotation(mesh_up_t up, float r[9], float q[4])
{
    /* Columns are the images of the file's x, y and z axes. */
    static const float rot[MESH_UP_COUNT][9] = {
        [MESH_UP_POS_Y] = {1, 0, 0, 0, 1, 0, 0, 0, 1},
        [MESH_UP_NEG_Y] = {1, 0, 0, 0, -1, 0, 0, 0, -1},  /* half turn about x */
        [MESH_UP_POS_X] = {0, 1, 0, -1, 0, 0, 0, 0, 1},   /* quarter turn about z: x -> y */
        [MESH_UP_NEG_X] = {0, -1, 0, 1, 0, 0, 0, 0, 1},   /* -x -> y */
        [MESH_UP_POS_Z] = {1, 0, 0, 0, 0, -1, 0, 1, 0},   /* (x, y, z) -> (x, z, -y) */
        [MESH_UP_NEG_Z] = {1, 0, 0, 0, 0, 1, 0, -1, 0},   /* (x, y, z) -> (x, -z, y) */
    };
    static const float quat[MESH_UP_COUNT][4] = {
        [MESH_UP_POS_Y] = {0, 0, 0, 1},
        [MESH_UP_NEG_Y] = {1, 0, 0, 0},
        [MESH_UP_POS_X] = {0, 0, 0.70710678118654752f, 0.70710678118654752f},
        [MESH_UP_NEG_X] = {0, 0, -0.70710678118654752f, 0.70710678118654752f},
        [MESH_UP_POS_Z] = {-0.70710678118654752f, 0, 0, 0.70710678118654752f},
        [MESH_UP_NEG_Z] = {0.70710678118654752f, 0, 0, 0.70710678118654752f},
    };
    if ((unsigned)up >= MESH_UP_COUNT)
        up = MESH_UP_POS_Y;
    if (r)
        memcpy(r, rot[up], sizeof rot[up]);
    if (q)
        memcpy(q, quat[up], sizeof quat[up]);
}
