/* The glTF 2.0 binary (.glb) writer: rest mesh with its appearance, sparse morph targets per key pose, weights + TRS animation (glTF 2.0 §3.7.2.2, §3.6.2.3, §3.11). */
#include "anim/anim.h"
#include "anim/anim_internal.h"
#include "anim/glb_internal.h"

#include "core/atomic_file.h"
#include "core/json.h"
#include "mesh/mesh.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* glTF enums (glTF 2.0 §5). */
#define GL_ARRAY_BUFFER 34962
#define GL_ELEMENT_ARRAY_BUFFER 34963
#define GL_UNSIGNED_SHORT 5123
#define GL_UNSIGNED_INT 5125
#define GL_FLOAT 5126
#define GLB_MAGIC 0x46546C67u /* "glTF" */
#define GLB_JSON 0x4E4F534Au  /* "JSON" */
#define GLB_BIN 0x004E4942u   /* "BIN\0" */

static size_t pad4(size_t n) { return (n + 3) & ~(size_t)3; }

/* One morph target: the pose it holds and where its sparse data goes. */
typedef struct target {
    uint32_t pose;
    uint32_t first_frame; /* for its name */
    uint32_t count;
    uint32_t index_size;  /* 2 or 4 */
    size_t index_at, value_at; /* offsets inside the sparse index / value views */
    float min[3], max[3]; /* over the dense displacement, zeros included */
} target_t;

typedef struct layout {
    size_t pos_off, nrm_off, uv_off, col_off, idx_off, idx_len;
    size_t *prim_at;  /* per primitive: its indices inside the index view */
    size_t *img_off;  /* per image: its bufferView */
    size_t si_off, si_len, sv_off, sv_len;
    size_t an_off, an_len;
    size_t w_in, w_out, t_in, t_t, t_r, t_s; /* inside the animation view */
    size_t bin_len;
    uint32_t index_size;
} layout_t;

typedef struct exporter {
    const anim_export_desc_t *desc;
    const anim_store_t *s;
    uint32_t nv, nf;
    double fps;
    anim_keys_t keys, tkeys;
    anim_trs_t *trs;       /* per frame */
    int32_t *key_target;   /* per key: target index or -1 (rest) */
    target_t *targets;
    uint32_t target_count;
    uint32_t moving;       /* distinct vertices displaced in any target */
    uint32_t sparse_entries;
    uint32_t max_entries;  /* the largest target, in exported vertices */
    glb_look_t look;       /* exported vertices, primitives, materials, images */
    uint32_t *copy_split, *copy_entry; /* scratch: a target's extra copies (max_entries) */
    layout_t L;
    /* writing */
    FILE *f;
    size_t written;
    double p0, p1; /* progress range of the current stage */
} exporter_t;

static void progress(exporter_t *x, double frac)
{
    if (x->desc->progress)
        x->desc->progress(x->desc->progress_user, x->p0 + (x->p1 - x->p0) * fmin(1.0, fmax(0.0, frac)));
}

static void stage_progress(void *user, double frac) { progress(user, frac); }

static float key_time(const exporter_t *x, uint32_t frame) { return (float)((double)frame / x->fps); }

/* Targets: one per distinct non-rest pose among the keys. */
static int build_targets(exporter_t *x, mt_diag_t *d)
{
    const anim_store_t *s = x->s;
    uint32_t n = anim_store_frame_count(s);
    uint32_t pose_count = anim_store_pose_id(s, n - 1) + 1; /* ids count up in recording order */
    int32_t *of_pose = malloc(sizeof(int32_t) * pose_count);
    uint8_t *moved = calloc(x->nv, 1);
    x->key_target = malloc(sizeof(int32_t) * x->keys.count);
    x->targets = calloc(x->keys.count, sizeof(target_t));
    if (!of_pose || !moved || !x->key_target || !x->targets) {
        free(of_pose);
        free(moved);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for %u morph targets", x->keys.count);
    }
    for (uint32_t i = 0; i < pose_count; i++)
        of_pose[i] = -1;
    const float *rest = anim_store_rest(s);
    for (uint32_t k = 0; k < x->keys.count; k++) {
        uint32_t id = anim_store_pose_id(s, x->keys.frame[k]);
        anim_pose_t p = anim_store_pose(s, id);
        if (p.count == 0) {
            x->key_target[k] = -1; /* the rest pose: all weights zero */
            continue;
        }
        if (of_pose[id] < 0) {
            target_t *t = &x->targets[x->target_count];
            /* Every exported copy of a moved vertex moves with it (a UV seam
             * cannot open): the target's entries are the pose's vertices and
             * their copies, which all lie above the mesh's own vertices. */
            uint32_t entries = glb__pose_entries(&x->look, p.index, p.count);
            uint32_t top = p.index[p.count - 1];
            for (uint32_t i = 0; i < p.count && entries > p.count; i++) {
                const glb_look_t *L = &x->look;
                uint32_t v = p.index[i];
                if (L->copy_off[v + 1] > L->copy_off[v] && L->copies[L->copy_off[v + 1] - 1] > top)
                    top = L->copies[L->copy_off[v + 1] - 1];
            }
            *t = (target_t){.pose = id, .first_frame = x->keys.frame[k], .count = entries,
                            .index_size = top <= 0xFFFFu ? 2 : 4};
            if (entries > x->max_entries)
                x->max_entries = entries;
            for (uint32_t i = 0; i < p.count; i++) {
                uint32_t v = p.index[i];
                for (int c = 0; c < 3; c++) {
                    float dv = p.position[3 * (size_t)i + c] - rest[3 * (size_t)v + c];
                    t->min[c] = fminf(t->min[c], dv); /* starts at 0: the zeros of the dense accessor */
                    t->max[c] = fmaxf(t->max[c], dv);
                }
                if (!moved[v]) {
                    moved[v] = 1;
                    x->moving++;
                }
            }
            x->sparse_entries += entries;
            of_pose[id] = (int32_t)x->target_count++;
        }
        x->key_target[k] = of_pose[id];
    }
    free(of_pose);
    free(moved);
    return 0;
}

static int compute_layout(exporter_t *x, mt_diag_t *d)
{
    layout_t *L = &x->L;
    const glb_look_t *lk = &x->look;
    size_t nd = lk->nd;
    L->index_size = nd <= 0xFFFFu ? 2 : 4; /* 65535 is primitive restart in u16 indices: nd-1 stays below */
    L->pos_off = 0;
    L->nrm_off = nd * 12;
    size_t at = 2 * nd * 12;
    L->uv_off = at;
    at += lk->split.uv ? nd * 8 : 0;
    L->col_off = at;
    at += lk->col ? nd * 16 : 0;
    L->idx_off = at;
    L->prim_at = malloc(sizeof(size_t) * (lk->prim_count ? lk->prim_count : 1));
    L->img_off = malloc(sizeof(size_t) * (lk->img_count ? lk->img_count : 1));
    if (!L->prim_at || !L->img_off)
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the layout");
    L->idx_len = 0;
    for (uint32_t p = 0; p < lk->prim_count; p++) {
        L->prim_at[p] = L->idx_len;
        L->idx_len += pad4((size_t)lk->prim_faces[p] * 3 * L->index_size);
    }
    at = L->idx_off + L->idx_len;
    for (uint32_t i = 0; i < lk->img_count; i++) {
        L->img_off[i] = at;
        at += pad4(lk->img_size[i]);
    }
    L->si_off = at;
    L->si_len = 0;
    L->sv_len = 0;
    for (uint32_t t = 0; t < x->target_count; t++) {
        target_t *tg = &x->targets[t];
        tg->index_at = L->si_len;
        L->si_len += pad4((size_t)tg->count * tg->index_size);
        tg->value_at = L->sv_len;
        L->sv_len += (size_t)tg->count * 12;
    }
    L->sv_off = L->si_off + L->si_len;
    L->an_off = L->sv_off + L->sv_len;
    size_t kw = x->keys.count, kt = x->tkeys.count, nt = x->target_count;
    /* The weights output is keys × targets floats (glTF's one weight per
     * target per key): quadratic in the keys, so it is what the limit catches. */
    if (nt && kw > (SIZE_MAX / 8) / nt)
        return mt_diag_set(d, MT_ERR_LIMIT, "%zu keys × %zu targets is too many weights", kw, nt);
    at = 0;
    L->w_in = at;
    at += nt ? kw * 4 : 0;
    L->w_out = at;
    at += kw * nt * 4;
    L->t_in = at;
    at += kt * 4;
    L->t_t = at;
    at += kt * 12;
    L->t_r = at;
    at += kt * 16;
    L->t_s = at;
    at += kt * 12;
    L->an_len = at;
    L->bin_len = pad4(L->an_off + L->an_len);
    if (L->bin_len > (size_t)UINT32_MAX - (1u << 24))
        return mt_diag_set(d, MT_ERR_LIMIT,
                           "the .glb would need %.2f GiB (glb files stop at 4 GiB): %u key poses × %u targets; "
                           "raise --tolerance",
                           (double)L->bin_len / (1u << 30), x->keys.count, x->target_count);
    return 0;
}

/* ---------------------------------------------------------------------------
 * JSON */

static void j_int(json_writer_t *w, const char *k, int64_t v)
{
    json_key(w, k);
    json_int(w, v);
}

static void j_str(json_writer_t *w, const char *k, const char *v)
{
    json_key(w, k);
    json_string(w, v);
}

static void j_view(json_writer_t *w, size_t off, size_t len, int target)
{
    json_begin_object(w);
    j_int(w, "buffer", 0);
    j_int(w, "byteOffset", (int64_t)off);
    j_int(w, "byteLength", (int64_t)len);
    if (target)
        j_int(w, "target", target);
    json_end_object(w);
}

/* An accessor; `view` < 0 for one without a bufferView (sparse). */
static void j_accessor_begin(json_writer_t *w, int view, size_t off, int ctype, size_t count, const char *type)
{
    json_begin_object(w);
    if (view >= 0) {
        j_int(w, "bufferView", view);
        if (off)
            j_int(w, "byteOffset", (int64_t)off);
    }
    j_int(w, "componentType", ctype);
    j_int(w, "count", (int64_t)count);
    j_str(w, "type", type);
}

static void j_minmax(json_writer_t *w, const float *mn, const float *mx, uint32_t n)
{
    json_key(w, "min");
    json_float_array(w, mn, n);
    json_key(w, "max");
    json_float_array(w, mx, n);
}

static void j_sampler(json_writer_t *w, int input, int output)
{
    json_begin_object(w);
    j_int(w, "input", input);
    j_int(w, "output", output);
    j_str(w, "interpolation", "LINEAR");
    json_end_object(w);
}

static void j_channel(json_writer_t *w, int sampler, const char *path)
{
    json_begin_object(w);
    j_int(w, "sampler", sampler);
    json_key(w, "target");
    json_begin_object(w);
    j_int(w, "node", 0);
    j_str(w, "path", path);
    json_end_object(w);
    json_end_object(w);
}

static void write_json(exporter_t *x, FILE *f)
{
    const layout_t *L = &x->L;
    const anim_export_desc_t *dsc = x->desc;
    const char *name = dsc->name ? dsc->name : "model";
    uint32_t nt = x->target_count, kw = x->keys.count, kt = x->tkeys.count;
    json_writer_t w;
    json_init(&w, f);
    json_begin_object(&w);

    json_key(&w, "asset");
    json_begin_object(&w);
    j_str(&w, "version", "2.0");
    j_str(&w, "generator", dsc->generator ? dsc->generator : "morphtable");
    json_end_object(&w);
    j_int(&w, "scene", 0);
    json_key(&w, "scenes");
    json_begin_array(&w);
    json_begin_object(&w);
    json_key(&w, "nodes");
    json_begin_array(&w);
    json_int(&w, 0);
    json_end_array(&w);
    json_end_object(&w);
    json_end_array(&w);

    /* The node shows frame 0 when the animation does not play. */
    const anim_trs_t *t0 = &x->trs[0];
    float scale[3] = {t0->s, t0->s, t0->s};
    json_key(&w, "nodes");
    json_begin_array(&w);
    json_begin_object(&w);
    j_str(&w, "name", name);
    j_int(&w, "mesh", 0);
    json_key(&w, "translation");
    json_float_array(&w, t0->t, 3);
    json_key(&w, "rotation");
    json_float_array(&w, t0->r, 4);
    json_key(&w, "scale");
    json_float_array(&w, scale, 3);
    json_end_object(&w);
    json_end_array(&w);

    /* Accessor numbering: 0 POSITION, 1 NORMAL, then TEXCOORD_0 and COLOR_0
     * when there are, one indices accessor per primitive, the targets, then
     * the animation. bufferViews: positions, normals, [uv], [colours],
     * indices, one per image, [sparse indices, sparse values], animation. */
    const glb_look_t *lk = &x->look;
    bool has_uv = lk->split.uv != NULL, has_col = lk->col != NULL;
    int acc_uv = has_uv ? 2 : -1, acc_col = has_col ? 2 + has_uv : -1;
    int acc_idx0 = 2 + has_uv + has_col, np = (int)lk->prim_count;
    int acc_target0 = acc_idx0 + np, acc_w_in = acc_target0 + (int)nt, acc_w_out = acc_w_in + 1;
    int acc_t_in = nt ? acc_w_out + 1 : acc_w_in, acc_tt = acc_t_in + 1, acc_tr = acc_t_in + 2, acc_ts = acc_t_in + 3;
    int view_uv = has_uv ? 2 : -1, view_col = has_col ? 2 + has_uv : -1, view_idx = 2 + has_uv + has_col;
    int view_img0 = view_idx + 1, view_si = view_img0 + (int)lk->img_count, view_sv = view_si + 1;
    int view_an = nt ? view_sv + 1 : view_si;

    if (lk->unlit) {
        json_key(&w, "extensionsUsed");
        json_begin_array(&w);
        json_string(&w, "KHR_materials_unlit");
        json_end_array(&w);
    }
    json_key(&w, "meshes");
    json_begin_array(&w);
    json_begin_object(&w);
    j_str(&w, "name", name);
    json_key(&w, "primitives");
    json_begin_array(&w);
    for (int p = 0; p < np; p++) {
        json_begin_object(&w);
        json_key(&w, "attributes");
        json_begin_object(&w);
        j_int(&w, "POSITION", 0);
        j_int(&w, "NORMAL", 1);
        if (has_uv)
            j_int(&w, "TEXCOORD_0", acc_uv);
        if (has_col)
            j_int(&w, "COLOR_0", acc_col);
        json_end_object(&w);
        j_int(&w, "indices", acc_idx0 + p);
        if (lk->prim_material[p] != UINT32_MAX)
            j_int(&w, "material", lk->prim_material[p]);
        j_int(&w, "mode", 4);
        if (nt) {
            /* Every primitive of a mesh has the same targets (glTF 2.0 §3.7.2.2). */
            json_key(&w, "targets");
            json_begin_array(&w);
            for (uint32_t t = 0; t < nt; t++) {
                json_begin_object(&w);
                j_int(&w, "POSITION", acc_target0 + (int)t);
                json_end_object(&w);
            }
            json_end_array(&w);
        }
        json_end_object(&w);
    }
    json_end_array(&w);
    if (nt) {
        json_key(&w, "weights");
        json_begin_array(&w);
        for (uint32_t t = 0; t < nt; t++)
            json_int(&w, 0);
        json_end_array(&w);
        /* Shape-key names (Blender, three.js read extras.targetNames). */
        json_key(&w, "extras");
        json_begin_object(&w);
        json_key(&w, "targetNames");
        json_begin_array(&w);
        for (uint32_t t = 0; t < nt; t++) {
            char nm[32];
            snprintf(nm, sizeof nm, "frame_%u", x->targets[t].first_frame);
            json_string(&w, nm);
        }
        json_end_array(&w);
        json_end_object(&w);
    }
    json_end_object(&w);
    json_end_array(&w);
    glb__look_json(lk, dsc->look, &w, view_img0);

    json_key(&w, "accessors");
    json_begin_array(&w);
    float mn[3], mx[3];
    mesh_bbox(lk->pos, lk->nd, mn, mx);
    j_accessor_begin(&w, 0, 0, GL_FLOAT, lk->nd, "VEC3");
    j_minmax(&w, mn, mx, 3);
    json_end_object(&w);
    j_accessor_begin(&w, 1, 0, GL_FLOAT, lk->nd, "VEC3");
    json_end_object(&w);
    if (has_uv) {
        j_accessor_begin(&w, view_uv, 0, GL_FLOAT, lk->nd, "VEC2");
        json_end_object(&w);
    }
    if (has_col) {
        j_accessor_begin(&w, view_col, 0, GL_FLOAT, lk->nd, "VEC4");
        json_end_object(&w);
    }
    for (int p = 0; p < np; p++) {
        j_accessor_begin(&w, view_idx, L->prim_at[p], L->index_size == 2 ? GL_UNSIGNED_SHORT : GL_UNSIGNED_INT,
                         (size_t)lk->prim_faces[p] * 3, "SCALAR");
        json_end_object(&w);
    }
    for (uint32_t t = 0; t < nt; t++) {
        const target_t *tg = &x->targets[t];
        /* No bufferView: zeros, with the moved vertices' displacements on top. */
        j_accessor_begin(&w, -1, 0, GL_FLOAT, lk->nd, "VEC3");
        j_minmax(&w, tg->min, tg->max, 3);
        json_key(&w, "sparse");
        json_begin_object(&w);
        j_int(&w, "count", tg->count);
        json_key(&w, "indices");
        json_begin_object(&w);
        j_int(&w, "bufferView", view_si);
        j_int(&w, "byteOffset", (int64_t)tg->index_at);
        j_int(&w, "componentType", tg->index_size == 2 ? GL_UNSIGNED_SHORT : GL_UNSIGNED_INT);
        json_end_object(&w);
        json_key(&w, "values");
        json_begin_object(&w);
        j_int(&w, "bufferView", view_sv);
        j_int(&w, "byteOffset", (int64_t)tg->value_at);
        json_end_object(&w);
        json_end_object(&w);
        json_end_object(&w);
    }
    if (nt) {
        float tmin = key_time(x, x->keys.frame[0]), tmax = key_time(x, x->keys.frame[kw - 1]);
        j_accessor_begin(&w, view_an, L->w_in, GL_FLOAT, kw, "SCALAR");
        j_minmax(&w, &tmin, &tmax, 1);
        json_end_object(&w);
        j_accessor_begin(&w, view_an, L->w_out, GL_FLOAT, (size_t)kw * nt, "SCALAR");
        json_end_object(&w);
    }
    float tmin = key_time(x, x->tkeys.frame[0]), tmax = key_time(x, x->tkeys.frame[kt - 1]);
    j_accessor_begin(&w, view_an, L->t_in, GL_FLOAT, kt, "SCALAR");
    j_minmax(&w, &tmin, &tmax, 1);
    json_end_object(&w);
    j_accessor_begin(&w, view_an, L->t_t, GL_FLOAT, kt, "VEC3");
    json_end_object(&w);
    j_accessor_begin(&w, view_an, L->t_r, GL_FLOAT, kt, "VEC4");
    json_end_object(&w);
    j_accessor_begin(&w, view_an, L->t_s, GL_FLOAT, kt, "VEC3");
    json_end_object(&w);
    json_end_array(&w);

    json_key(&w, "bufferViews");
    json_begin_array(&w);
    j_view(&w, L->pos_off, (size_t)lk->nd * 12, GL_ARRAY_BUFFER);
    j_view(&w, L->nrm_off, (size_t)lk->nd * 12, GL_ARRAY_BUFFER);
    if (has_uv)
        j_view(&w, L->uv_off, (size_t)lk->nd * 8, GL_ARRAY_BUFFER);
    if (has_col)
        j_view(&w, L->col_off, (size_t)lk->nd * 16, GL_ARRAY_BUFFER);
    j_view(&w, L->idx_off, L->idx_len, GL_ELEMENT_ARRAY_BUFFER);
    for (uint32_t i = 0; i < lk->img_count; i++)
        j_view(&w, L->img_off[i], lk->img_size[i], 0); /* images: no target */
    if (nt) {
        j_view(&w, L->si_off, L->si_len, 0); /* sparse data: no target (glTF 2.0 §3.6.2.4) */
        j_view(&w, L->sv_off, L->sv_len, 0);
    }
    j_view(&w, L->an_off, L->an_len, 0);
    json_end_array(&w);

    json_key(&w, "buffers");
    json_begin_array(&w);
    json_begin_object(&w);
    j_int(&w, "byteLength", (int64_t)L->bin_len);
    json_end_object(&w);
    json_end_array(&w);

    json_key(&w, "animations");
    json_begin_array(&w);
    json_begin_object(&w);
    j_str(&w, "name", "performance");
    json_key(&w, "samplers");
    json_begin_array(&w);
    int smp = 0, s_w = -1;
    if (nt) {
        j_sampler(&w, acc_w_in, acc_w_out);
        s_w = smp++;
    }
    j_sampler(&w, acc_t_in, acc_tt);
    j_sampler(&w, acc_t_in, acc_tr);
    j_sampler(&w, acc_t_in, acc_ts);
    json_end_array(&w);
    json_key(&w, "channels");
    json_begin_array(&w);
    if (nt)
        j_channel(&w, s_w, "weights");
    j_channel(&w, smp, "translation");
    j_channel(&w, smp + 1, "rotation");
    j_channel(&w, smp + 2, "scale");
    json_end_array(&w);
    json_end_object(&w);
    json_end_array(&w);

    json_end_object(&w);
}

/* ---------------------------------------------------------------------------
 * BIN */

static void put(exporter_t *x, const void *p, size_t n)
{
    if (n && fwrite(p, 1, n, x->f) != n)
        return; /* ferror is checked at the end */
    x->written += n;
}

static void put_pad(exporter_t *x, size_t upto, unsigned char byte)
{
    unsigned char z[4] = {byte, byte, byte, byte};
    while (x->written < upto) {
        size_t k = upto - x->written;
        put(x, z, k > 4 ? 4 : k);
        if (ferror(x->f))
            return;
    }
}

static void put_u32(exporter_t *x, uint32_t v)
{
    unsigned char b[4] = {(unsigned char)v, (unsigned char)(v >> 8), (unsigned char)(v >> 16), (unsigned char)(v >> 24)};
    put(x, b, 4);
}

/* Indices (u16 or u32) in chunks. */
static void put_indices(exporter_t *x, const uint32_t *v, size_t n, uint32_t size)
{
    if (size == 4) {
        put(x, v, n * 4);
        return;
    }
    uint16_t buf[1024];
    for (size_t i = 0; i < n;) {
        size_t k = n - i < 1024 ? n - i : 1024;
        for (size_t j = 0; j < k; j++)
            buf[j] = (uint16_t)v[i + j];
        put(x, buf, k * 2);
        i += k;
    }
}

static int write_bin(exporter_t *x, size_t base)
{
    const layout_t *L = &x->L;
    const glb_look_t *lk = &x->look;
    const float *rest = anim_store_rest(x->s);
    size_t b = base; /* file offset of BIN byte 0 */
    put(x, lk->pos, (size_t)lk->nd * 12);
    put(x, lk->nrm, (size_t)lk->nd * 12);
    if (lk->split.uv)
        put(x, lk->split.uv, (size_t)lk->nd * 8);
    if (lk->col)
        put(x, lk->col, (size_t)lk->nd * 16);
    for (uint32_t p = 0; p < lk->prim_count; p++) {
        put_indices(x, lk->sorted + 3 * (size_t)lk->prim_first[p], (size_t)lk->prim_faces[p] * 3, L->index_size);
        put_pad(x, b + L->idx_off + L->prim_at[p] + pad4((size_t)lk->prim_faces[p] * 3 * L->index_size), 0);
    }
    for (uint32_t i = 0; i < lk->img_count; i++) {
        put(x, lk->img_data[i], lk->img_size[i]);
        put_pad(x, b + L->img_off[i] + pad4(lk->img_size[i]), 0);
    }
    put_pad(x, b + L->si_off, 0);
    progress(x, (double)(x->written - b) / (double)L->bin_len);
    for (uint32_t t = 0; t < x->target_count; t++) {
        const target_t *tg = &x->targets[t];
        anim_pose_t p = anim_store_pose(x->s, tg->pose);
        put_indices(x, p.index, p.count, tg->index_size);
        uint32_t nc = glb__pose_copies(lk, p.index, p.count, x->copy_split, x->copy_entry);
        put_indices(x, x->copy_split, nc, tg->index_size);
        put_pad(x, b + L->si_off + tg->index_at + pad4((size_t)tg->count * tg->index_size), 0);
    }
    float buf[3 * 256];
    for (uint32_t t = 0; t < x->target_count; t++) {
        const target_t *tg = &x->targets[t];
        anim_pose_t p = anim_store_pose(x->s, tg->pose);
        /* The pose's entries, then their copies' (the same displacements). */
        uint32_t nc = glb__pose_copies(lk, p.index, p.count, x->copy_split, x->copy_entry);
        for (uint32_t i = 0; i < p.count + nc;) {
            uint32_t k = p.count + nc - i < 256 ? p.count + nc - i : 256;
            for (uint32_t j = 0; j < k; j++) {
                uint32_t e = i + j < p.count ? i + j : x->copy_entry[i + j - p.count];
                size_t v = p.index[e];
                for (int c = 0; c < 3; c++)
                    buf[3 * j + c] = p.position[3 * (size_t)e + c] - rest[3 * v + c];
            }
            put(x, buf, (size_t)k * 12);
            i += k;
        }
        progress(x, (double)(x->written - b) / (double)L->bin_len);
    }
    if (x->written != b + L->an_off)
        return MT_ERR_IO; /* layout and writer disagree: caught before rename */
    uint32_t nt = x->target_count;
    if (nt) {
        for (uint32_t k = 0; k < x->keys.count; k++) {
            float tk = key_time(x, x->keys.frame[k]);
            put(x, &tk, 4);
        }
        /* One-hot weight rows. */
        float *row = calloc(nt, sizeof(float));
        if (!row)
            return MT_ERR_NOMEM;
        for (uint32_t k = 0; k < x->keys.count; k++) {
            int32_t t = x->key_target[k];
            if (t >= 0)
                row[t] = 1.0f;
            put(x, row, (size_t)nt * 4);
            if (t >= 0)
                row[t] = 0.0f;
            if ((k & 63) == 0)
                progress(x, (double)(x->written - b) / (double)L->bin_len);
        }
        free(row);
    }
    for (uint32_t k = 0; k < x->tkeys.count; k++) {
        float tk = key_time(x, x->tkeys.frame[k]);
        put(x, &tk, 4);
    }
    for (uint32_t k = 0; k < x->tkeys.count; k++)
        put(x, x->trs[x->tkeys.frame[k]].t, 12);
    for (uint32_t k = 0; k < x->tkeys.count; k++)
        put(x, x->trs[x->tkeys.frame[k]].r, 16);
    for (uint32_t k = 0; k < x->tkeys.count; k++) {
        float s = x->trs[x->tkeys.frame[k]].s, s3[3] = {s, s, s};
        put(x, s3, 12);
    }
    put_pad(x, b + L->bin_len, 0);
    progress(x, 1.0);
    return x->written == b + L->bin_len ? 0 : MT_ERR_IO;
}

static int check_desc(const char *path, const anim_export_desc_t *dsc, mt_diag_t *d)
{
    if (!path || !*path)
        return mt_diag_set(d, MT_ERR_INVALID, "anim_export_glb: no output path");
    if (!dsc || !dsc->frames || !dsc->rest || !dsc->faces)
        return mt_diag_set(d, MT_ERR_INVALID, "anim_export_glb: desc, desc->frames, desc->rest and desc->faces are required");
    const anim_store_t *s = dsc->frames;
    if (dsc->vertex_count != anim_store_vertex_count(s))
        return mt_diag_set(d, MT_ERR_INVALID, "anim_export_glb: desc->vertex_count %u but the recording has %u vertices",
                           dsc->vertex_count, anim_store_vertex_count(s));
    if (memcmp(dsc->rest, anim_store_rest(s), sizeof(float) * 3 * (size_t)dsc->vertex_count))
        return mt_diag_set(d, MT_ERR_INVALID, "anim_export_glb: desc->rest differs from the recording's rest positions");
    if (dsc->face_count == 0)
        return mt_diag_set(d, MT_ERR_INVALID, "anim_export_glb: the mesh has no triangles");
    for (size_t i = 0; i < 3 * (size_t)dsc->face_count; i++)
        if (dsc->faces[i] >= dsc->vertex_count)
            return mt_diag_set(d, MT_ERR_INVALID, "anim_export_glb: desc->faces[%zu] = %u, not below vertex_count %u", i,
                               dsc->faces[i], dsc->vertex_count);
    if (!isfinite(dsc->tolerance))
        return mt_diag_set(d, MT_ERR_INVALID, "anim_export_glb: desc->tolerance is not finite");
    if (!(dsc->fps >= 0.0) || !isfinite(dsc->fps))
        return mt_diag_set(d, MT_ERR_INVALID, "anim_export_glb: desc->fps must be > 0 (or 0 for 60)");
    if (anim_store_frame_count(s) == 0)
        return mt_diag_set(d, MT_ERR_EMPTY, "the recording has no frames");
    const uint32_t one = 1;
    unsigned char lsb;
    memcpy(&lsb, &one, 1);
    if (lsb != 1)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED, "glb export needs a little-endian host");
    return 0;
}

static void exporter_free(exporter_t *x)
{
    anim_keys_free(&x->keys);
    anim_keys_free(&x->tkeys);
    free(x->trs);
    free(x->key_target);
    free(x->targets);
    free(x->copy_split);
    free(x->copy_entry);
    free(x->L.prim_at);
    free(x->L.img_off);
    glb__look_free(&x->look);
}

int anim_export_glb(const char *path, const anim_export_desc_t *dsc, anim_export_stats_t *stats, mt_diag_t *d)
{
    int err = check_desc(path, dsc, d);
    if (err)
        return err;
    exporter_t x = {.desc = dsc, .s = dsc->frames, .nv = dsc->vertex_count, .nf = dsc->face_count,
                    .fps = dsc->fps > 0.0 ? dsc->fps : 60.0};
    const anim_store_t *s = dsc->frames;
    uint32_t n = anim_store_frame_count(s);
    double tol = dsc->tolerance < 0.0 ? anim_default_tolerance(s) : dsc->tolerance;
    char *json = NULL;
    size_t json_len = 0;
    FILE *jf = NULL;
    atomic_file_t af = {0};
    bool af_open = false;

    x.p0 = 0.0, x.p1 = 0.45;
    if ((err = anim_reduce_poses(s, tol, &x.keys, stage_progress, &x))) {
        mt_diag_set(d, err, "reducing the poses: %s", mt_strerror(err));
        goto out;
    }
    x.p0 = 0.45, x.p1 = 0.55;
    x.trs = malloc(sizeof(anim_trs_t) * (size_t)n);
    if (!x.trs || (err = anim__reduce_transform_trs(s, tol, &x.tkeys, x.trs, stage_progress, &x))) {
        err = err ? err : MT_ERR_NOMEM;
        mt_diag_set(d, err, "reducing the node transform: %s", mt_strerror(err));
        goto out;
    }
    if ((err = glb__look_build(&x.look, dsc, d)) || (err = build_targets(&x, d)))
        goto out;
    uint32_t copies = x.max_entries ? x.max_entries : 1;
    x.copy_split = malloc(sizeof(uint32_t) * copies);
    x.copy_entry = malloc(sizeof(uint32_t) * copies);
    if (!x.copy_split || !x.copy_entry) {
        err = mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the morph targets");
        goto out;
    }
    if ((err = compute_layout(&x, d)))
        goto out;

    jf = open_memstream(&json, &json_len);
    if (!jf) {
        err = mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the glTF JSON");
        goto out;
    }
    write_json(&x, jf);
    if (fclose(jf) != 0 || !json) {
        jf = NULL;
        err = mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the glTF JSON");
        goto out;
    }
    jf = NULL;
    size_t jpad = pad4(json_len);
    size_t total = 12 + 8 + jpad + 8 + x.L.bin_len;
    if (total > UINT32_MAX) {
        err = mt_diag_set(d, MT_ERR_LIMIT, "the .glb would be %zu bytes (glb stops at 4 GiB): raise --tolerance", total);
        goto out;
    }

    if ((err = atomic_file_open(&af, path, d)))
        goto out;
    af_open = true;
    x.f = af.f;
    x.p0 = 0.55, x.p1 = 1.0;
    put_u32(&x, GLB_MAGIC);
    put_u32(&x, 2);
    put_u32(&x, (uint32_t)total);
    put_u32(&x, (uint32_t)jpad);
    put_u32(&x, GLB_JSON);
    put(&x, json, json_len);
    put_pad(&x, 20 + jpad, ' '); /* JSON chunk: padded with spaces (glTF 2.0 §4.4.3.1) */
    put_u32(&x, (uint32_t)x.L.bin_len);
    put_u32(&x, GLB_BIN);
    err = write_bin(&x, x.written);
    if (err || ferror(af.f) || x.written != total) {
        err = mt_diag_set(d, err == MT_ERR_NOMEM ? MT_ERR_NOMEM : MT_ERR_IO, "%s: write failed", path);
        goto out;
    }
    af_open = false;
    if ((err = atomic_file_commit(&af, d)))
        goto out;

    if (stats) {
        size_t sparse = x.L.si_len + x.L.sv_len;
        *stats = (anim_export_stats_t){
            .frames = n,
            .keys = x.keys.count,
            .targets = x.target_count,
            .moving_vertices = x.moving,
            .sparse_entries = x.sparse_entries,
            .vertices = x.nv,
            .transform_keys = x.tkeys.count,
            .bytes = total,
            .dense_bytes = total - sparse + (uint64_t)x.target_count * x.look.nd * 12,
            .max_error = x.keys.max_error,
            .transform_max_error = x.tkeys.max_error,
            .tolerance = tol,
            .store_bytes = anim_store_bytes(s),
        };
    }
out:
    if (af_open)
        atomic_file_abort(&af);
    free(json);
    exporter_free(&x);
    return err;
}
