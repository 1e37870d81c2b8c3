/* The frame store: every recorded frame, lossless, sparse against the rest pose (see anim.h). */
#include "anim/anim.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct frame_rec {
    float model[16];
    uint32_t pose;
} frame_rec_t;

typedef struct pose_rec {
    uint32_t count;
    size_t index_at; /* into idx */
    size_t value_at; /* into val (floats) */
} pose_rec_t;

struct anim_store {
    uint32_t nv;
    float *rest;        /* nv×3 */
    float *last;        /* nv×3: the previous frame's positions, to spot holds */
    uint8_t *moved;     /* nv: 1 once the vertex moved in any frame */
    uint32_t moved_count;
    float bmin[3], bmax[3];

    frame_rec_t *frames;
    uint32_t frame_count, frame_cap;
    pose_rec_t *poses;
    uint32_t pose_count, pose_cap;
    uint32_t *idx;
    size_t idx_len, idx_cap;
    float *val;
    size_t val_len, val_cap;
    uint32_t *scratch; /* nv: the moving list being built */
};

/* Grows *p (elements of `size` bytes) to hold at least `need`, doubling. */
static int grow(void **p, size_t *cap, size_t need, size_t size)
{
    if (need <= *cap)
        return 0;
    size_t c = *cap ? *cap : 64;
    while (c < need) {
        if (c > SIZE_MAX / 2 / size)
            return MT_ERR_NOMEM;
        c *= 2;
    }
    void *q = realloc(*p, c * size);
    if (!q)
        return MT_ERR_NOMEM;
    *p = q;
    *cap = c;
    return 0;
}

int anim_store_create(const float *rest, uint32_t nv, anim_store_t **out, mt_diag_t *d)
{
    if (!out)
        return mt_diag_set(d, MT_ERR_INVALID, "anim_store_create: out is NULL");
    *out = NULL;
    if (!rest || nv == 0)
        return mt_diag_set(d, MT_ERR_INVALID, "anim_store_create: no rest positions (nv = %u)", nv);
    for (size_t i = 0; i < 3 * (size_t)nv; i++)
        if (!isfinite(rest[i]))
            return mt_diag_set(d, MT_ERR_RANGE, "rest position of vertex %zu is not finite", i / 3);
    anim_store_t *s = calloc(1, sizeof *s);
    if (!s)
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the frame store");
    s->nv = nv;
    s->rest = malloc(sizeof(float) * 3 * (size_t)nv);
    s->last = malloc(sizeof(float) * 3 * (size_t)nv);
    s->moved = calloc(nv, 1);
    s->scratch = malloc(sizeof(uint32_t) * (size_t)nv);
    if (!s->rest || !s->last || !s->moved || !s->scratch) {
        anim_store_destroy(&s);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the frame store (%u vertices)", nv);
    }
    memcpy(s->rest, rest, sizeof(float) * 3 * (size_t)nv);
    for (int c = 0; c < 3; c++)
        s->bmin[c] = s->bmax[c] = rest[c];
    for (uint32_t v = 0; v < nv; v++)
        for (int c = 0; c < 3; c++) {
            s->bmin[c] = fminf(s->bmin[c], rest[3 * v + c]);
            s->bmax[c] = fmaxf(s->bmax[c], rest[3 * v + c]);
        }
    *out = s;
    return 0;
}

void anim_store_destroy(anim_store_t **sp)
{
    if (!sp || !*sp)
        return;
    anim_store_t *s = *sp;
    free(s->rest);
    free(s->last);
    free(s->moved);
    free(s->scratch);
    free(s->frames);
    free(s->poses);
    free(s->idx);
    free(s->val);
    free(s);
    *sp = NULL;
}

static bool same_list(const uint32_t *a, const uint32_t *b, uint32_t n)
{
    return n == 0 || memcmp(a, b, sizeof(uint32_t) * n) == 0;
}

int anim_store_push(anim_store_t *s, const float *p, const float model[16], mt_diag_t *d)
{
    if (!s || !p || !model)
        return mt_diag_set(d, MT_ERR_INVALID, "anim_store_push: NULL argument");
    if (s->frame_count >= ANIM_MAX_FRAMES)
        return mt_diag_set(d, MT_ERR_LIMIT, "more than %u frames in one recording", ANIM_MAX_FRAMES);
    for (int i = 0; i < 16; i++)
        if (!isfinite(model[i]))
            return mt_diag_set(d, MT_ERR_RANGE, "frame %u: the model matrix is not finite", s->frame_count);
    size_t need = (size_t)s->frame_count + 1, cap = s->frame_cap;
    void *fp = s->frames;
    if (grow(&fp, &cap, need, sizeof(frame_rec_t)))
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for frame %u", s->frame_count);
    s->frames = fp;
    s->frame_cap = (uint32_t)(cap > UINT32_MAX ? UINT32_MAX : cap);

    size_t n3 = 3 * (size_t)s->nv;
    uint32_t pose;
    /* A hold: bit-identical to the previous frame, so the same pose. */
    if (s->frame_count > 0 && memcmp(p, s->last, sizeof(float) * n3) == 0) {
        pose = s->frames[s->frame_count - 1].pose;
    } else {
        uint32_t count = 0;
        for (uint32_t v = 0; v < s->nv; v++) {
            const float *q = p + 3 * (size_t)v, *r = s->rest + 3 * (size_t)v;
            if (!isfinite(q[0]) || !isfinite(q[1]) || !isfinite(q[2]))
                return mt_diag_set(d, MT_ERR_RANGE, "frame %u: position of vertex %u is not finite", s->frame_count, v);
            if (q[0] != r[0] || q[1] != r[1] || q[2] != r[2])
                s->scratch[count++] = v;
        }
        size_t pn = (size_t)s->pose_count + 1, pc = s->pose_cap;
        void *pp = s->poses;
        if (grow(&pp, &pc, pn, sizeof(pose_rec_t)))
            return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for frame %u", s->frame_count);
        s->poses = pp;
        s->pose_cap = (uint32_t)(pc > UINT32_MAX ? UINT32_MAX : pc);
        pose_rec_t *prev = s->pose_count ? &s->poses[s->pose_count - 1] : NULL;
        pose_rec_t rec = {.count = count};
        /* The same moving set as the previous pose (a drag keeps its ROI): share the list. */
        if (prev && prev->count == count && same_list(s->idx + prev->index_at, s->scratch, count)) {
            rec.index_at = prev->index_at;
        } else {
            void *ip = s->idx;
            if (grow(&ip, &s->idx_cap, s->idx_len + count, sizeof(uint32_t)))
                return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for frame %u", s->frame_count);
            s->idx = ip;
            rec.index_at = s->idx_len;
            if (count)
                memcpy(s->idx + s->idx_len, s->scratch, sizeof(uint32_t) * count);
            s->idx_len += count;
        }
        void *vp = s->val;
        if (grow(&vp, &s->val_cap, s->val_len + 3 * (size_t)count, sizeof(float)))
            return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for frame %u", s->frame_count);
        s->val = vp;
        rec.value_at = s->val_len;
        for (uint32_t i = 0; i < count; i++) {
            uint32_t v = s->scratch[i];
            const float *q = p + 3 * (size_t)v;
            memcpy(s->val + s->val_len + 3 * (size_t)i, q, sizeof(float) * 3);
            if (!s->moved[v]) {
                s->moved[v] = 1;
                s->moved_count++;
            }
            for (int c = 0; c < 3; c++) {
                s->bmin[c] = fminf(s->bmin[c], q[c]);
                s->bmax[c] = fmaxf(s->bmax[c], q[c]);
            }
        }
        s->val_len += 3 * (size_t)count;
        pose = s->pose_count;
        s->poses[s->pose_count++] = rec;
        memcpy(s->last, p, sizeof(float) * n3);
    }
    frame_rec_t *fr = &s->frames[s->frame_count++];
    memcpy(fr->model, model, sizeof fr->model);
    fr->pose = pose;
    return 0;
}

uint32_t anim_store_frame_count(const anim_store_t *s) { return s ? s->frame_count : 0; }
uint32_t anim_store_vertex_count(const anim_store_t *s) { return s ? s->nv : 0; }
const float *anim_store_rest(const anim_store_t *s) { return s ? s->rest : NULL; }
uint32_t anim_store_moving_vertices(const anim_store_t *s) { return s ? s->moved_count : 0; }

uint32_t anim_store_pose_id(const anim_store_t *s, uint32_t frame)
{
    return s->frames[frame].pose;
}

anim_pose_t anim_store_pose(const anim_store_t *s, uint32_t id)
{
    const pose_rec_t *r = &s->poses[id];
    return (anim_pose_t){.count = r->count, .index = s->idx + r->index_at, .position = s->val + r->value_at};
}

const float *anim_store_model(const anim_store_t *s, uint32_t frame)
{
    return s->frames[frame].model;
}

void anim_store_positions(const anim_store_t *s, uint32_t frame, float *out)
{
    memcpy(out, s->rest, sizeof(float) * 3 * (size_t)s->nv);
    anim_pose_t p = anim_store_pose(s, s->frames[frame].pose);
    for (uint32_t i = 0; i < p.count; i++)
        memcpy(out + 3 * (size_t)p.index[i], p.position + 3 * (size_t)i, sizeof(float) * 3);
}

void anim_store_bbox(const anim_store_t *s, float min[3], float max[3])
{
    memcpy(min, s->bmin, sizeof s->bmin);
    memcpy(max, s->bmax, sizeof s->bmax);
}

size_t anim_store_bytes(const anim_store_t *s)
{
    if (!s)
        return 0;
    return sizeof *s + (size_t)s->nv * (2 * 12 + 1 + 4) + (size_t)s->frame_cap * sizeof(frame_rec_t) +
           (size_t)s->pose_cap * sizeof(pose_rec_t) + s->idx_cap * sizeof(uint32_t) + s->val_cap * sizeof(float);
}
