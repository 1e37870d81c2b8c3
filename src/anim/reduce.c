/* Keyframe reduction: the fewest-ish key frames whose linear blend reproduces every recorded frame within a tolerance (greedy, see anim.h). */
#include "anim/anim.h"
#include "anim/anim_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef bool (*span_holds_fn)(void *ctx, uint32_t a, uint32_t b);

/* The greedy segment growth of anim.h: from key a, double the span until it
 * fails, then bisect between the last span that held and the first that
 * failed. Every accepted span was checked, so the tolerance always holds. */
static int greedy_keys(uint32_t n, span_holds_fn holds, void *ctx, anim_keys_t *out, anim_progress_fn progress,
                       void *user)
{
    out->frame = malloc(sizeof(uint32_t) * (size_t)n);
    if (!out->frame)
        return MT_ERR_NOMEM;
    out->count = 0;
    out->frame[out->count++] = 0;
    uint32_t a = 0, last = n - 1;
    while (a < last) {
        uint32_t good = a + 1, bad = 0;
        for (uint64_t step = 2;; step *= 2) {
            uint32_t b = (uint32_t)((uint64_t)a + step > last ? last : a + step);
            if (b <= good)
                break;
            if (!holds(ctx, a, b)) {
                bad = b;
                break;
            }
            good = b;
            if (b == last)
                break;
        }
        if (bad) {
            uint32_t lo = good, hi = bad;
            while (hi - lo > 1) {
                uint32_t mid = lo + (hi - lo) / 2;
                if (holds(ctx, a, mid))
                    lo = mid;
                else
                    hi = mid;
            }
            good = lo;
        }
        out->frame[out->count++] = good;
        a = good;
        if (progress)
            progress(user, (double)a / (double)last);
    }
    return 0;
}

void anim_keys_free(anim_keys_t *k)
{
    if (!k)
        return;
    free(k->frame);
    memset(k, 0, sizeof *k);
}

double anim_default_tolerance(const anim_store_t *s)
{
    float mn[3], mx[3];
    const float *r = anim_store_rest(s);
    uint32_t nv = anim_store_vertex_count(s);
    if (!r || !nv)
        return 0.0;
    for (int c = 0; c < 3; c++)
        mn[c] = mx[c] = r[c];
    for (uint32_t v = 1; v < nv; v++)
        for (int c = 0; c < 3; c++) {
            mn[c] = fminf(mn[c], r[3 * v + c]);
            mx[c] = fmaxf(mx[c], r[3 * v + c]);
        }
    double dx = (double)mx[0] - mn[0], dy = (double)mx[1] - mn[1], dz = (double)mx[2] - mn[2];
    return 1e-3 * sqrt(dx * dx + dy * dy + dz * dz);
}

/* ---------------------------------------------------------------------------
 * Poses */

typedef struct pose_ctx {
    const anim_store_t *s;
    const float *rest;
    double tol2;
    float *pa, *pb;          /* dense nv×3, rest except where the loaded pose moved */
    uint32_t pa_pose, pb_pose;
    uint32_t *stamp, gen;    /* nv: "already measured in this frame" marks */
} pose_ctx_t;

#define NO_POSE UINT32_MAX

/* Makes `dense` hold pose `id` (undoing the pose it held): O(moving vertices). */
static void load_pose(pose_ctx_t *c, float *dense, uint32_t *held, uint32_t id)
{
    if (*held == id)
        return;
    if (*held != NO_POSE) {
        anim_pose_t p = anim_store_pose(c->s, *held);
        for (uint32_t i = 0; i < p.count; i++)
            memcpy(dense + 3 * (size_t)p.index[i], c->rest + 3 * (size_t)p.index[i], sizeof(float) * 3);
    }
    anim_pose_t p = anim_store_pose(c->s, id);
    for (uint32_t i = 0; i < p.count; i++)
        memcpy(dense + 3 * (size_t)p.index[i], p.position + 3 * (size_t)i, sizeof(float) * 3);
    *held = id;
}

static uint32_t next_gen(pose_ctx_t *c)
{
    if (++c->gen == 0) {
        memset(c->stamp, 0, sizeof(uint32_t) * (size_t)anim_store_vertex_count(c->s));
        c->gen = 1;
    }
    return c->gen;
}

static inline double blend_err2(const float *a, const float *b, const float *f, double u)
{
    double e2 = 0.0;
    for (int k = 0; k < 3; k++) {
        double e = (double)a[k] + u * ((double)b[k] - a[k]) - f[k];
        e2 += e * e;
    }
    return e2;
}

/* The largest squared error of frame f against the blend of pa, pb at u, over
 * the vertices that moved in f, a or b (every other vertex is at rest in all
 * three). Stops early once it passes `stop2`. */
static double frame_err2(pose_ctx_t *c, uint32_t f, uint32_t ida, uint32_t idb, double u, double stop2)
{
    uint32_t g = next_gen(c);
    double worst = 0.0;
    anim_pose_t pf = anim_store_pose(c->s, anim_store_pose_id(c->s, f));
    for (uint32_t i = 0; i < pf.count; i++) {
        size_t v = pf.index[i];
        c->stamp[v] = g;
        double e2 = blend_err2(c->pa + 3 * v, c->pb + 3 * v, pf.position + 3 * (size_t)i, u);
        if (e2 > worst && (worst = e2) > stop2)
            return worst;
    }
    uint32_t ids[2] = {ida, idb};
    for (int j = 0; j < 2; j++) {
        anim_pose_t p = anim_store_pose(c->s, ids[j]);
        for (uint32_t i = 0; i < p.count; i++) {
            size_t v = p.index[i];
            if (c->stamp[v] == g)
                continue;
            c->stamp[v] = g;
            double e2 = blend_err2(c->pa + 3 * v, c->pb + 3 * v, c->rest + 3 * v, u);
            if (e2 > worst && (worst = e2) > stop2)
                return worst;
        }
    }
    return worst;
}

static bool pose_span_holds(void *ctx, uint32_t a, uint32_t b)
{
    pose_ctx_t *c = ctx;
    uint32_t ida = anim_store_pose_id(c->s, a), idb = anim_store_pose_id(c->s, b);
    load_pose(c, c->pa, &c->pa_pose, ida);
    load_pose(c, c->pb, &c->pb_pose, idb);
    for (uint32_t f = a + 1; f < b; f++) {
        uint32_t idf = anim_store_pose_id(c->s, f);
        if (idf == ida && ida == idb)
            continue; /* a hold between equal keys is reproduced exactly */
        double u = (double)(f - a) / (double)(b - a);
        if (frame_err2(c, f, ida, idb, u, c->tol2) > c->tol2)
            return false;
    }
    return true;
}

/* The error of the exported representation: rest + float displacements
 * (what the morph targets store), blended in double. */
static double exported_error(pose_ctx_t *c, const anim_keys_t *k)
{
    const anim_store_t *s = c->s;
    double worst = 0.0;
    for (uint32_t j = 0; j + 1 < k->count || (j == 0 && k->count == 1); j++) {
        uint32_t a = k->frame[j], b = k->count > 1 ? k->frame[j + 1] : a;
        uint32_t ida = anim_store_pose_id(s, a), idb = anim_store_pose_id(s, b);
        load_pose(c, c->pa, &c->pa_pose, ida);
        load_pose(c, c->pb, &c->pb_pose, idb);
        for (uint32_t f = a; f <= b; f++) {
            double u = b > a ? (double)(f - a) / (double)(b - a) : 0.0;
            uint32_t g = next_gen(c);
            uint32_t ids[3] = {anim_store_pose_id(s, f), ida, idb};
            for (int q = 0; q < 3; q++) {
                anim_pose_t p = anim_store_pose(s, ids[q]);
                for (uint32_t i = 0; i < p.count; i++) {
                    size_t v = p.index[i];
                    if (c->stamp[v] == g)
                        continue;
                    c->stamp[v] = g;
                    /* f's own position: from its pose when v moved in f, else rest. */
                    const float *pf = q == 0 ? p.position + 3 * (size_t)i : c->rest + 3 * v;
                    double e2 = 0.0;
                    for (int t = 0; t < 3; t++) {
                        float r = c->rest[3 * v + t];
                        float da = c->pa[3 * v + t] - r, db = c->pb[3 * v + t] - r; /* float, as stored */
                        double e = (double)r + (1.0 - u) * da + u * db - pf[t];
                        e2 += e * e;
                    }
                    worst = fmax(worst, e2);
                }
            }
        }
    }
    return sqrt(worst);
}

int anim_reduce_poses(const anim_store_t *s, double tolerance, anim_keys_t *out, anim_progress_fn progress,
                      void *user)
{
    if (!out)
        return MT_ERR_INVALID;
    memset(out, 0, sizeof *out);
    if (!s || !(tolerance >= 0.0) || !isfinite(tolerance))
        return MT_ERR_INVALID;
    uint32_t n = anim_store_frame_count(s), nv = anim_store_vertex_count(s);
    if (n == 0)
        return MT_ERR_EMPTY;
    pose_ctx_t c = {.s = s, .rest = anim_store_rest(s), .tol2 = tolerance * tolerance, .pa_pose = NO_POSE,
                    .pb_pose = NO_POSE};
    c.pa = malloc(sizeof(float) * 3 * (size_t)nv);
    c.pb = malloc(sizeof(float) * 3 * (size_t)nv);
    c.stamp = calloc(nv, sizeof(uint32_t));
    int err = MT_ERR_NOMEM;
    if (c.pa && c.pb && c.stamp) {
        memcpy(c.pa, c.rest, sizeof(float) * 3 * (size_t)nv);
        memcpy(c.pb, c.rest, sizeof(float) * 3 * (size_t)nv);
        err = greedy_keys(n, pose_span_holds, &c, out, progress, user);
        if (!err)
            out->max_error = exported_error(&c, out);
    }
    free(c.pa);
    free(c.pb);
    free(c.stamp);
    if (err)
        anim_keys_free(out);
    return err;
}

/* ---------------------------------------------------------------------------
 * Node transform */

typedef struct trs_ctx {
    const anim_store_t *s;
    const anim_trs_t *trs; /* per frame, signs made continuous */
    double corner[8][3];
    double tol;
} trs_ctx_t;

/* Model-unit distance between the recorded matrix of frame f and `m`, the
 * worst corner of the stored bounding box. */
static double trs_frame_err(const trs_ctx_t *c, uint32_t f, const double m[16])
{
    const float *r = anim_store_model(c->s, f);
    double worst = 0.0;
    for (int k = 0; k < 8; k++) {
        const double *p = c->corner[k];
        double e2 = 0.0;
        for (int row = 0; row < 3; row++) {
            double d = m[12 + row] - r[12 + row];
            for (int col = 0; col < 3; col++)
                d += (m[col * 4 + row] - r[col * 4 + row]) * p[col];
            e2 += d * d;
        }
        worst = fmax(worst, e2);
    }
    double sc = fabs((double)c->trs[f].s);
    return sqrt(worst) / (sc > 0.0 ? sc : 1.0);
}

static bool trs_span_holds(void *ctx, uint32_t a, uint32_t b)
{
    const trs_ctx_t *c = ctx;
    const float *ma = anim_store_model(c->s, a);
    for (uint32_t f = a + 1; f < b; f++) {
        if (!memcmp(anim_store_model(c->s, f), ma, 16 * sizeof(float)) &&
            !memcmp(anim_store_model(c->s, b), ma, 16 * sizeof(float)))
            continue; /* a hold: reproduced exactly */
        anim_trs_t t;
        double m[16];
        anim_trs_lerp(&c->trs[a], &c->trs[b], (double)(f - a) / (double)(b - a), &t);
        anim_trs_to_matrix(&t, m);
        if (trs_frame_err(c, f, m) > c->tol)
            return false;
    }
    return true;
}

/* Decomposes every frame's matrix, flipping quaternion signs so neighbours
 * lie in one hemisphere (importers that blend components, not slerp, then
 * take the short way too). `out` is n entries. */
static void decompose_all(const anim_store_t *s, anim_trs_t *out)
{
    uint32_t n = anim_store_frame_count(s);
    for (uint32_t f = 0; f < n; f++) {
        anim_trs_from_matrix(anim_store_model(s, f), &out[f]);
        if (f > 0) {
            double dot = 0.0;
            for (int i = 0; i < 4; i++)
                dot += (double)out[f].r[i] * out[f - 1].r[i];
            if (dot < 0.0)
                for (int i = 0; i < 4; i++)
                    out[f].r[i] = -out[f].r[i];
        }
    }
}

int anim__reduce_transform_trs(const anim_store_t *s, double tolerance, anim_keys_t *out, anim_trs_t *trs,
                               anim_progress_fn progress, void *user)
{
    uint32_t n = anim_store_frame_count(s);
    decompose_all(s, trs);
    trs_ctx_t c = {.s = s, .trs = trs, .tol = tolerance};
    float mn[3], mx[3];
    anim_store_bbox(s, mn, mx);
    for (int k = 0; k < 8; k++) {
        c.corner[k][0] = (k & 1) ? mx[0] : mn[0];
        c.corner[k][1] = (k & 2) ? mx[1] : mn[1];
        c.corner[k][2] = (k & 4) ? mx[2] : mn[2];
    }
    int err = greedy_keys(n, trs_span_holds, &c, out, progress, user);
    if (err)
        return err;
    double worst = 0.0;
    for (uint32_t j = 0; j < out->count; j++) {
        uint32_t a = out->frame[j], b = j + 1 < out->count ? out->frame[j + 1] : a;
        for (uint32_t f = a; f <= b; f++) {
            anim_trs_t t;
            double m[16];
            anim_trs_lerp(&trs[a], &trs[b], b > a ? (double)(f - a) / (double)(b - a) : 0.0, &t);
            anim_trs_to_matrix(&t, m);
            worst = fmax(worst, trs_frame_err(&c, f, m));
        }
    }
    out->max_error = worst;
    return 0;
}

int anim_reduce_transform(const anim_store_t *s, double tolerance, anim_keys_t *out, anim_progress_fn progress,
                          void *user)
{
    if (!out)
        return MT_ERR_INVALID;
    memset(out, 0, sizeof *out);
    if (!s || !(tolerance >= 0.0) || !isfinite(tolerance))
        return MT_ERR_INVALID;
    uint32_t n = anim_store_frame_count(s);
    if (n == 0)
        return MT_ERR_EMPTY;
    anim_trs_t *trs = malloc(sizeof(anim_trs_t) * (size_t)n);
    if (!trs)
        return MT_ERR_NOMEM;
    int err = anim__reduce_transform_trs(s, tolerance, out, trs, progress, user);
    free(trs);
    if (err)
        anim_keys_free(out);
    return err;
}
