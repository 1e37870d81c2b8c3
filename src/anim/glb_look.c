/* The .glb writer's appearance: split vertices and their copies in the morph targets, primitives per material, materials, samplers and embedded images. */
#include "anim/glb_internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "stb_image_write.h"

/* glTF enums (glTF 2.0 §5.26). */
#define GL_NEAREST 9728
#define GL_LINEAR 9729
#define GL_LINEAR_MIPMAP_LINEAR 9987
#define GL_REPEAT 10497
#define GL_CLAMP_TO_EDGE 33071
#define GL_MIRRORED_REPEAT 33648

static int nomem(mt_diag_t *d) { return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the mesh's appearance"); }

/* Rest positions and normals of the split vertices. The normals are the
 * app's (smoothing groups, mesh_normal_groups_t): without authored normals,
 * exactly mesh_vertex_normals of the mesh's own vertices. */
static int vertices(glb_look_t *L, const anim_export_desc_t *desc, const mesh_t *m, mt_diag_t *d)
{
    uint32_t nd = L->nd;
    L->pos = malloc(sizeof(float) * 3 * nd);
    L->nrm = malloc(sizeof(float) * 3 * nd);
    if (!L->pos || !L->nrm)
        return nomem(d);
    mesh_topology_t t = {0};
    mesh_normal_groups_t g = {0};
    float *gn = NULL;
    int err = mesh_topology_build(m, &t);
    if (!err)
        err = mesh_normal_groups_build(m, &t, &g);
    if (!err && !(gn = malloc(sizeof(float) * 3 * (g.count ? g.count : 1))))
        err = MT_ERR_NOMEM;
    if (!err) {
        mesh_normal_groups_eval(&g, desc->rest, desc->faces, NULL, 0, gn);
        for (uint32_t i = 0; i < nd; i++) {
            uint32_t s = L->split.source[i];
            memcpy(L->pos + 3 * (size_t)i, desc->rest + 3 * (size_t)s, sizeof(float) * 3);
            float *q = L->nrm + 3 * (size_t)i;
            memcpy(q, gn + 3 * (size_t)g.of_vertex[s], sizeof(float) * 3);
            if (q[0] == 0.0f && q[1] == 0.0f && q[2] == 0.0f)
                q[2] = 1.0f; /* a vertex no triangle uses: any unit vector keeps NORMAL valid */
        }
    }
    free(gn);
    mesh_normal_groups_free(&g);
    mesh_topology_free(&t);
    return err ? mt_diag_set(d, err, "the normals: %s", mt_strerror(err)) : 0;
}

/* CSR mesh vertex -> its extra split copies (ascending). */
static int copies(glb_look_t *L)
{
    uint32_t nv = L->nv, nd = L->nd;
    L->copy_off = calloc((size_t)nv + 1, sizeof(uint32_t));
    L->copies = malloc(sizeof(uint32_t) * (nd > nv ? nd - nv : 1));
    if (!L->copy_off || !L->copies)
        return MT_ERR_NOMEM;
    for (uint32_t i = nv; i < nd; i++)
        L->copy_off[L->split.source[i] + 1]++;
    for (uint32_t v = 0; v < nv; v++)
        L->copy_off[v + 1] += L->copy_off[v];
    for (uint32_t i = nv; i < nd; i++)
        L->copies[L->copy_off[L->split.source[i]]++] = i;
    for (uint32_t v = nv; v > 0; v--)
        L->copy_off[v] = L->copy_off[v - 1];
    L->copy_off[0] = 0;
    return 0;
}

/* stb_image_write's output, gathered in memory. */
typedef struct png_buf {
    unsigned char *p;
    size_t n;
    bool failed;
} png_buf_t;

static void png_sink(void *ctx, void *data, int size)
{
    png_buf_t *b = ctx;
    unsigned char *q = b->failed ? NULL : realloc(b->p, b->n + (size_t)size);
    if (!q) {
        b->failed = true;
        return;
    }
    memcpy(q + b->n, data, (size_t)size);
    b->p = q;
    b->n += (size_t)size;
}

/* The bytes of image `im`: as read (PNG or JPEG), else encoded as PNG here. */
static int image_bytes(glb_look_t *L, uint32_t k, const mesh_image_t *im, mt_diag_t *d)
{
    if (im->encoded && im->encoded_size && (!strcmp(im->mime, "image/png") || !strcmp(im->mime, "image/jpeg"))) {
        L->img_data[k] = im->encoded;
        L->img_size[k] = im->encoded_size;
        return 0;
    }
    png_buf_t b = {0};
    int ok = stbi_write_png_to_func(png_sink, &b, (int)im->width, (int)im->height, 4, im->rgba, (int)im->width * 4);
    if (!ok || b.failed) {
        free(b.p);
        return mt_diag_set(d, MT_ERR_NOMEM, "cannot encode image '%s' as PNG", im->name);
    }
    L->img_data[k] = b.p;
    L->img_size[k] = b.n;
    L->img_owned[k] = true;
    return 0;
}

/* Materials with faces, in order; the textures, samplers and images they use. */
static int materials(glb_look_t *L, const mesh_appearance_t *a, const uint32_t *count, mt_diag_t *d)
{
    uint32_t nm = a->material_count;
    L->mat_src = malloc(sizeof(uint32_t) * nm);
    L->mat_texture = malloc(sizeof(int32_t) * nm);
    L->tex_image = malloc(sizeof(uint32_t) * nm);
    L->tex_sampler = malloc(sizeof(uint32_t) * nm);
    L->sampler = malloc(sizeof *L->sampler * nm);
    L->img_src = malloc(sizeof(uint32_t) * nm);
    L->img_data = calloc(nm, sizeof *L->img_data);
    L->img_size = calloc(nm, sizeof *L->img_size);
    L->img_owned = calloc(nm, sizeof *L->img_owned);
    if (!L->mat_src || !L->mat_texture || !L->tex_image || !L->tex_sampler || !L->sampler || !L->img_src ||
        !L->img_data || !L->img_size || !L->img_owned)
        return nomem(d);
    for (uint32_t k = 0; k < nm; k++) {
        if (!count[k])
            continue;
        const mesh_material_t *mt = &a->materials[k];
        uint32_t out = L->mat_count++;
        L->mat_src[out] = k;
        L->mat_texture[out] = -1;
        L->unlit = L->unlit || mt->unlit;
        if (mt->image < 0 || !L->split.uv)
            continue;
        uint8_t key[4] = {mt->wrap_s, mt->wrap_t, mt->nearest, mt->no_mipmaps};
        uint32_t smp = 0, img = 0, tex = 0;
        while (smp < L->sampler_count && memcmp(L->sampler[smp], key, 4))
            smp++;
        if (smp == L->sampler_count)
            memcpy(L->sampler[L->sampler_count++], key, 4);
        while (img < L->img_count && L->img_src[img] != (uint32_t)mt->image)
            img++;
        if (img == L->img_count) {
            L->img_src[L->img_count] = (uint32_t)mt->image;
            int err = image_bytes(L, L->img_count, &a->images[mt->image], d);
            if (err)
                return err;
            L->img_count++;
        }
        while (tex < L->tex_count && (L->tex_image[tex] != img || L->tex_sampler[tex] != smp))
            tex++;
        if (tex == L->tex_count) {
            L->tex_image[tex] = img;
            L->tex_sampler[tex] = smp;
            L->tex_count++;
        }
        L->mat_texture[out] = (int32_t)tex;
    }
    return 0;
}

/* One primitive per material with faces (glTF: one material per primitive),
 * faces in their order within each. */
static int primitives(glb_look_t *L, const anim_export_desc_t *desc, mt_diag_t *d)
{
    const mesh_appearance_t *a = desc->look;
    uint32_t nf = desc->face_count, nm = a && a->material_count ? a->material_count : 1;
    uint32_t *count = calloc(nm, sizeof(uint32_t)), *start = calloc(nm, sizeof(uint32_t));
    L->sorted = malloc(sizeof(uint32_t) * 3 * (size_t)nf);
    L->prim_material = malloc(sizeof(uint32_t) * nm);
    L->prim_first = malloc(sizeof(uint32_t) * nm);
    L->prim_faces = malloc(sizeof(uint32_t) * nm);
    int err = count && start && L->sorted && L->prim_material && L->prim_first && L->prim_faces ? 0 : nomem(d);
    const uint32_t *fm = a ? a->face_material : NULL;
    for (uint32_t f = 0; !err && f < nf; f++)
        count[fm ? fm[f] : 0]++;
    if (!err && a && a->material_count)
        err = materials(L, a, count, d);
    uint32_t at = 0, out_mat = 0;
    for (uint32_t k = 0; !err && k < nm; k++) {
        if (!count[k])
            continue;
        uint32_t p = L->prim_count++;
        L->prim_material[p] = a && a->material_count ? out_mat++ : UINT32_MAX;
        L->prim_first[p] = at;
        L->prim_faces[p] = count[k];
        start[k] = at;
        at += count[k];
    }
    for (uint32_t f = 0; !err && f < nf; f++) {
        uint32_t k = fm ? fm[f] : 0;
        memcpy(L->sorted + 3 * (size_t)start[k]++, L->split.faces + 3 * (size_t)f, sizeof(uint32_t) * 3);
    }
    free(count);
    free(start);
    return err;
}

int glb__look_build(glb_look_t *L, const anim_export_desc_t *desc, mt_diag_t *d)
{
    memset(L, 0, sizeof *L);
    /* A mesh_t over the desc's arrays (not owned): what the mesh functions take. */
    mesh_t m = {.vertex_count = desc->vertex_count, .face_count = desc->face_count,
                .positions = (float *)desc->rest, .faces = (uint32_t *)desc->faces};
    if (desc->look)
        m.look = *desc->look;
    L->nv = desc->vertex_count;
    int err = mesh_split_build(&m, &L->split);
    if (err)
        return mt_diag_set(d, err, "splitting the vertices at UV seams: %s", mt_strerror(err));
    L->nd = L->split.count;
    if ((err = vertices(L, desc, &m, d)) != 0)
        return err;
    if (copies(L))
        return nomem(d);
    const float *c = desc->look ? desc->look->color : NULL;
    if (c) {
        L->col = malloc(sizeof(float) * 4 * L->nd);
        if (!L->col)
            return nomem(d);
        for (uint32_t i = 0; i < L->nd; i++)
            memcpy(L->col + 4 * (size_t)i, c + 4 * (size_t)L->split.source[i], sizeof(float) * 4);
    }
    return primitives(L, desc, d);
}

void glb__look_free(glb_look_t *L)
{
    mesh_split_free(&L->split);
    for (uint32_t i = 0; L->img_owned && i < L->img_count; i++)
        if (L->img_owned[i])
            free(L->img_data[i]);
    void *arrays[] = {L->pos, L->nrm, L->col, L->copy_off, L->copies, L->prim_material, L->prim_first,
                      L->prim_faces, L->sorted, L->mat_src, L->mat_texture, L->tex_image, L->tex_sampler,
                      L->sampler, L->img_src, L->img_data, L->img_size, L->img_owned};
    for (size_t i = 0; i < sizeof arrays / sizeof arrays[0]; i++)
        free(arrays[i]);
    memset(L, 0, sizeof *L);
}

uint32_t glb__pose_entries(const glb_look_t *L, const uint32_t *index, uint32_t n)
{
    uint32_t e = n;
    for (uint32_t i = 0; i < n; i++)
        e += L->copy_off[index[i] + 1] - L->copy_off[index[i]];
    return e;
}

typedef struct copy_pair {
    uint32_t split, entry;
} copy_pair_t;

static int cmp_pair(const void *a, const void *b)
{
    const copy_pair_t *x = a, *y = b;
    return (x->split > y->split) - (x->split < y->split);
}

uint32_t glb__pose_copies(const glb_look_t *L, const uint32_t *index, uint32_t n, uint32_t *split, uint32_t *entry)
{
    /* Collected in pose order, then sorted by split index: sparse indices
     * must increase (glTF 2.0 §3.6.2.3), and the copies all lie above the
     * mesh's own vertices, so they follow the pose's entries. */
    uint32_t k = 0;
    for (uint32_t i = 0; i < n; i++)
        for (uint32_t j = L->copy_off[index[i]]; j < L->copy_off[index[i] + 1]; j++) {
            split[k] = L->copies[j];
            entry[k] = i;
            k++;
        }
    if (k < 2)
        return k;
    copy_pair_t *pairs = malloc(sizeof *pairs * k);
    if (pairs) {
        for (uint32_t i = 0; i < k; i++)
            pairs[i] = (copy_pair_t){split[i], entry[i]};
        qsort(pairs, k, sizeof *pairs, cmp_pair);
        for (uint32_t i = 0; i < k; i++) {
            split[i] = pairs[i].split;
            entry[i] = pairs[i].entry;
        }
        free(pairs);
        return k;
    }
    /* No memory for the pairs: an insertion sort in place (rare, and still correct). */
    for (uint32_t i = 1; i < k; i++)
        for (uint32_t j = i; j > 0 && split[j - 1] > split[j]; j--) {
            uint32_t s = split[j], e = entry[j];
            split[j] = split[j - 1], entry[j] = entry[j - 1];
            split[j - 1] = s, entry[j - 1] = e;
        }
    return k;
}

static void j_int(json_writer_t *w, const char *k, int64_t v)
{
    json_key(w, k);
    json_int(w, v);
}

void glb__look_json(const glb_look_t *L, const mesh_appearance_t *a, json_writer_t *w, int first_image_view)
{
    if (!L->mat_count)
        return;
    static const char *const modes[3] = {"OPAQUE", "MASK", "BLEND"};
    static const int wraps[3] = {GL_REPEAT, GL_CLAMP_TO_EDGE, GL_MIRRORED_REPEAT};
    json_key(w, "materials");
    json_begin_array(w);
    for (uint32_t i = 0; i < L->mat_count; i++) {
        const mesh_material_t *mt = &a->materials[L->mat_src[i]];
        json_begin_object(w);
        if (mt->name[0]) {
            json_key(w, "name");
            json_string(w, mt->name);
        }
        json_key(w, "pbrMetallicRoughness");
        json_begin_object(w);
        json_key(w, "baseColorFactor");
        json_float_array(w, mt->base_color, 4);
        if (L->mat_texture[i] >= 0) {
            json_key(w, "baseColorTexture");
            json_begin_object(w);
            j_int(w, "index", L->mat_texture[i]);
            json_end_object(w);
        }
        json_key(w, "metallicFactor");
        json_double(w, mt->metallic);
        json_key(w, "roughnessFactor");
        json_double(w, mt->roughness);
        json_end_object(w);
        if (mt->alpha_mode != MESH_ALPHA_OPAQUE) {
            json_key(w, "alphaMode");
            json_string(w, modes[mt->alpha_mode % 3]);
        }
        if (mt->alpha_mode == MESH_ALPHA_MASK) {
            json_key(w, "alphaCutoff");
            json_double(w, mt->alpha_cutoff);
        }
        if (mt->double_sided) {
            json_key(w, "doubleSided");
            json_bool(w, true);
        }
        if (mt->unlit) {
            json_key(w, "extensions");
            json_begin_object(w);
            json_key(w, "KHR_materials_unlit");
            json_begin_object(w);
            json_end_object(w);
            json_end_object(w);
        }
        json_end_object(w);
    }
    json_end_array(w);
    if (!L->tex_count)
        return;
    json_key(w, "textures");
    json_begin_array(w);
    for (uint32_t i = 0; i < L->tex_count; i++) {
        json_begin_object(w);
        j_int(w, "sampler", L->tex_sampler[i]);
        j_int(w, "source", L->tex_image[i]);
        json_end_object(w);
    }
    json_end_array(w);
    json_key(w, "samplers");
    json_begin_array(w);
    for (uint32_t i = 0; i < L->sampler_count; i++) {
        const uint8_t *s = L->sampler[i];
        json_begin_object(w);
        j_int(w, "magFilter", s[2] ? GL_NEAREST : GL_LINEAR);
        j_int(w, "minFilter", s[3] ? GL_LINEAR : GL_LINEAR_MIPMAP_LINEAR);
        j_int(w, "wrapS", wraps[s[0] % 3]);
        j_int(w, "wrapT", wraps[s[1] % 3]);
        json_end_object(w);
    }
    json_end_array(w);
    json_key(w, "images");
    json_begin_array(w);
    for (uint32_t i = 0; i < L->img_count; i++) {
        const mesh_image_t *im = &a->images[L->img_src[i]];
        bool png = L->img_owned[i] || strcmp(im->mime, "image/jpeg") != 0;
        json_begin_object(w);
        if (im->name[0]) {
            json_key(w, "name");
            json_string(w, im->name);
        }
        j_int(w, "bufferView", first_image_view + (int)i);
        json_key(w, "mimeType");
        json_string(w, png ? "image/png" : "image/jpeg");
        json_end_object(w);
    }
    json_end_array(w);
}
