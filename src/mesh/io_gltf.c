/* glTF 2.0 readers (.gltf and .glb) on top of the C bridge over tinygltf; materials and decoded images. */
#include "mesh/io.h"

#include "mesh/io_internal.h"

#include "gltf_bridge.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

_Static_assert(MT_GLTF_MAX_VERTICES == MESH_MAX_VERTICES, "bridge and mesh vertex limits differ");
_Static_assert(MT_GLTF_MAX_TRIANGLES == MESH_MAX_FACES, "bridge and mesh face limits differ");
_Static_assert(MT_GLTF_MAX_MATERIALS == MESH_MAX_MATERIALS, "bridge and mesh material limits differ");
_Static_assert(MT_GLTF_MAX_IMAGES == MESH_MAX_IMAGES, "bridge and mesh image limits differ");
_Static_assert(MT_GLTF_MAX_IMAGE_BYTES == IO_MAX_IMAGE_FILE_BYTES, "bridge and mesh image byte limits differ");

/* glTF sampler enums (glTF 2.0 §5.26). */
#define GL_NEAREST 9728
#define GL_LINEAR 9729
#define GL_CLAMP_TO_EDGE 33071
#define GL_MIRRORED_REPEAT 33648

static uint8_t wrap_of(int gl)
{
    return gl == GL_CLAMP_TO_EDGE ? MESH_WRAP_CLAMP : gl == GL_MIRRORED_REPEAT ? MESH_WRAP_MIRROR : MESH_WRAP_REPEAT;
}

/* Moves the bridge's appearance into m->look, decoding the images. Returns 0
 * or an error with `d` set (a corrupt or too large image). */
static int take_look(mt_gltf_mesh_t *g, mesh_t *m, mt_diag_t *d)
{
    mesh_appearance_t *a = &m->look;
    snprintf(a->warning, sizeof a->warning, "%s", g->warning);
    a->color = g->colors;
    a->normal = g->normals;
    g->colors = g->normals = NULL;
    if (g->uv) {
        /* glTF's coordinates are per vertex: corner c of face f uses its vertex's. */
        a->face_uv = malloc(sizeof(uint32_t) * 3 * (size_t)m->face_count);
        if (!a->face_uv)
            return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the texture coordinates");
        memcpy(a->face_uv, m->faces, sizeof(uint32_t) * 3 * (size_t)m->face_count);
        a->uv = g->uv;
        a->uv_count = m->vertex_count;
        g->uv = NULL;
    }
    a->face_material = g->face_material;
    g->face_material = NULL;
    if (g->material_count) {
        a->materials = calloc(g->material_count, sizeof *a->materials);
        if (!a->materials)
            return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the materials");
        a->material_count = g->material_count;
        for (uint32_t i = 0; i < g->material_count; i++) {
            const mt_gltf_material_t *s = &g->materials[i];
            mesh_material_t *t = &a->materials[i];
            *t = mesh_material_default();
            snprintf(t->name, sizeof t->name, "%s", s->name);
            memcpy(t->base_color, s->base_color, sizeof t->base_color);
            t->image = s->image;
            t->wrap_s = wrap_of(s->wrap_s);
            t->wrap_t = wrap_of(s->wrap_t);
            t->nearest = s->mag_filter == GL_NEAREST;
            t->no_mipmaps = s->min_filter == GL_NEAREST || s->min_filter == GL_LINEAR;
            t->alpha_mode = (uint8_t)s->alpha_mode;
            t->alpha_cutoff = s->alpha_cutoff;
            t->unlit = s->unlit != 0;
            t->double_sided = s->double_sided != 0;
            t->metallic = s->metallic;
            t->roughness = s->roughness;
        }
    }
    if (!g->image_count)
        return 0;
    a->images = calloc(g->image_count, sizeof *a->images);
    if (!a->images)
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the images");
    a->image_count = g->image_count;
    uint64_t pixels = 0;
    for (uint32_t i = 0; i < g->image_count; i++) {
        mt_gltf_image_t *gi = &g->images[i];
        mesh_image_t *im = &a->images[i];
        if (!gi->data) {
            /* Could not be read (the warning says why): a 1×1 white stands in,
             * so that the material's factor still shows. */
            im->rgba = malloc(4);
            if (!im->rgba)
                return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the images");
            memset(im->rgba, 255, 4);
            im->width = im->height = 1;
            snprintf(im->name, sizeof im->name, "%s", gi->name);
            continue;
        }
        int err = mesh_image_decode(gi->data, gi->size, gi->name, im, d);
        if (err)
            return err;
        pixels += (uint64_t)im->width * im->height;
        if (pixels > MESH_IMAGES_MAX_PIXELS)
            return mt_diag_set(d, MT_ERR_LIMIT, "the images hold more than %llu pixels",
                               (unsigned long long)MESH_IMAGES_MAX_PIXELS);
    }
    return 0;
}

static int map_error(int rc)
{
    switch (rc) {
    case MT_GLTF_ERR_INVALID:
        return MT_ERR_INVALID;
    case MT_GLTF_ERR_UNSUPPORTED:
        return MT_ERR_UNSUPPORTED;
    case MT_GLTF_ERR_NOMEM:
        return MT_ERR_NOMEM;
    case MT_GLTF_ERR_LIMIT:
        return MT_ERR_LIMIT;
    case MT_GLTF_ERR_IO:
        return MT_ERR_IO;
    case MT_GLTF_ERR_EMPTY:
        return MT_ERR_EMPTY;
    case MT_GLTF_ERR_FORMAT:
    default:
        return MT_ERR_FORMAT;
    }
}

static int read_any(const char *data, size_t len, int binary, const char *base_dir, mesh_t *out,
                    mt_diag_t *d)
{
    if (!out)
        return mt_diag_set(d, MT_ERR_INVALID, "no output mesh given");
    memset(out, 0, sizeof *out);
    if (!data && len)
        return mt_diag_set(d, MT_ERR_INVALID, "no data given");

    mt_gltf_mesh_t g;
    char msg[sizeof d->msg];
    msg[0] = 0;
    int rc = mt_gltf_load((const unsigned char *)data, len, binary, base_dir, &g, msg, sizeof msg);
    if (rc != MT_GLTF_OK)
        return mt_diag_set(d, map_error(rc), "%s", msg[0] ? msg : "glTF loading failed");

    /* The bridge allocates with malloc, as mesh_t expects: take the arrays over. */
    out->vertex_count = g.vertex_count;
    out->face_count = g.triangle_count;
    out->positions = g.positions;
    out->faces = g.indices;
    out->y_up_by_format = true; /* glTF 2.0 §3.4: +Y is up */
    g.positions = NULL;
    g.indices = NULL;
    rc = take_look(&g, out, d);
    mt_gltf_mesh_free(&g);
    if (rc) {
        mesh_free(out);
        return rc;
    }

    /* Belt and braces: the bridge validates everything it reads, but the
     * contract of every reader is a mesh that passes mesh_validate. */
    char why[256];
    int err = mesh_validate(out, why, sizeof why);
    if (err) {
        mesh_free(out);
        return mt_diag_set(d, err, "internal error, loaded mesh is invalid: %s", why);
    }
    return 0;
}

int mesh_read_gltf(const char *data, size_t len, const char *base_dir, mesh_t *out, mt_diag_t *d)
{
    return read_any(data, len, 0, base_dir, out, d);
}

int mesh_read_glb(const char *data, size_t len, const char *base_dir, mesh_t *out, mt_diag_t *d)
{
    return read_any(data, len, 1, base_dir, out, d);
}
