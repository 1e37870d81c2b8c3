/* BVH over triangles: binned-SAH build, bottom-up refit, stack-based closest-hit traversal. */
#include "mesh/bvh.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "mesh/mesh.h"

/* A node is a box and either two children (count == 0: they sit at `first`
 * and `first + 1`) or a run of `count` triangles starting at `first` in the
 * tree's leaf-ordered triangle arrays. Children are always stored after their
 * parent, so a reverse sweep over the node array visits children first: that
 * is the whole refit. 32 bytes, two to a cache line. */
typedef struct bvh_node {
    float lo[3], hi[3];
    uint32_t first;
    uint32_t count;
} bvh_node_t;

struct bvh {
    uint32_t vertex_count;
    uint32_t face_count;
    uint32_t node_count;
    uint32_t depth;    /* edges on the longest root-to-leaf path */
    bvh_node_t *nodes; /* node_count; nodes[0] is the root */
    uint32_t *tri;     /* face_count×3 vertex indices, in leaf order */
    uint32_t *tri_id;  /* face_count: original face index of each leaf-order triangle */
};

enum {
    BINS = 12,      /* SAH bins per axis (Wald 2007, "On fast construction of SAH-based BVHs") */
    LEAF_MAX = 4,   /* a leaf never holds more triangles than this... */
    LEAF_MIN = 2,   /* ...and a node with this few is always a leaf */
    SAH_DEPTH = 40, /* below this depth splits are median splits, which bounds the depth */
    /* Median splits halve the count, so the depth stays under SAH_DEPTH +
     * log2(MESH_MAX_FACES) = 67; traversal pushes at most one node per level. */
    STACK = 96,
};

/* Per-triangle data needed only while building. */
typedef struct build_tri {
    float lo[3], hi[3], c[3];
} build_tri_t;

typedef struct build_item {
    uint32_t node, start, end, depth;
} build_item_t;

static float box_area(const float lo[3], const float hi[3])
{
    float dx = hi[0] - lo[0], dy = hi[1] - lo[1], dz = hi[2] - lo[2];
    if (!(dx >= 0.0f) || !(dy >= 0.0f) || !(dz >= 0.0f))
        return 0.0f; /* empty box */
    return dx * dy + dy * dz + dz * dx;
}

static void box_empty(float lo[3], float hi[3])
{
    for (int a = 0; a < 3; a++) {
        lo[a] = INFINITY;
        hi[a] = -INFINITY;
    }
}

static void box_grow(float lo[3], float hi[3], const float blo[3], const float bhi[3])
{
    for (int a = 0; a < 3; a++) {
        lo[a] = blo[a] < lo[a] ? blo[a] : lo[a];
        hi[a] = bhi[a] > hi[a] ? bhi[a] : hi[a];
    }
}

/* Chooses how to split items [start, end) (indices into `bt`) and partitions
 * them in place. Returns the split position (start < mid < end), or 0 when
 * the range should stay a leaf. */
static uint32_t split_range(const build_tri_t *bt, uint32_t *idx, uint32_t start, uint32_t end,
                            uint32_t depth)
{
    uint32_t count = end - start;
    if (count <= LEAF_MIN)
        return 0;

    float clo[3], chi[3], blo[3], bhi[3];
    box_empty(clo, chi);
    box_empty(blo, bhi);
    for (uint32_t i = start; i < end; i++) {
        const build_tri_t *t = &bt[idx[i]];
        box_grow(clo, chi, t->c, t->c);
        box_grow(blo, bhi, t->lo, t->hi);
    }

    int best_axis = -1;
    uint32_t best_bin = 0;
    float best_cost = INFINITY;
    if (depth < SAH_DEPTH) {
        for (int a = 0; a < 3; a++) {
            float extent = chi[a] - clo[a];
            if (!(extent > 0.0f))
                continue;
            uint32_t n[BINS] = {0};
            float lo[BINS][3], hi[BINS][3];
            for (int k = 0; k < BINS; k++)
                box_empty(lo[k], hi[k]);
            float scale = (float)BINS / extent;
            for (uint32_t i = start; i < end; i++) {
                const build_tri_t *t = &bt[idx[i]];
                int k = (int)((t->c[a] - clo[a]) * scale);
                k = k < 0 ? 0 : (k >= BINS ? BINS - 1 : k);
                n[k]++;
                box_grow(lo[k], hi[k], t->lo, t->hi);
            }
            /* Sweep from the right, then from the left: cost of each of the
             * BINS-1 planes as area(L)·|L| + area(R)·|R|. */
            float right_cost[BINS];
            float rlo[3], rhi[3];
            box_empty(rlo, rhi);
            uint32_t rn = 0;
            for (int k = BINS - 1; k > 0; k--) {
                rn += n[k];
                box_grow(rlo, rhi, lo[k], hi[k]);
                right_cost[k] = box_area(rlo, rhi) * (float)rn;
            }
            float llo[3], lhi[3];
            box_empty(llo, lhi);
            uint32_t ln = 0;
            for (int k = 0; k < BINS - 1; k++) {
                ln += n[k];
                box_grow(llo, lhi, lo[k], hi[k]);
                if (ln == 0 || ln == count)
                    continue;
                float cost = box_area(llo, lhi) * (float)ln + right_cost[k + 1];
                if (cost < best_cost) {
                    best_cost = cost;
                    best_axis = a;
                    best_bin = (uint32_t)k;
                }
            }
        }
    }

    if (best_axis >= 0) {
        /* Relative costs: one traversal step costs about one triangle test. */
        float leaf_cost = box_area(blo, bhi) * (float)count;
        if (count <= LEAF_MAX && best_cost + box_area(blo, bhi) >= leaf_cost)
            return 0;
        int a = best_axis;
        float scale = (float)BINS / (chi[a] - clo[a]);
        uint32_t i = start, j = end;
        while (i < j) {
            int k = (int)((bt[idx[i]].c[a] - clo[a]) * scale);
            k = k < 0 ? 0 : (k >= BINS ? BINS - 1 : k);
            if ((uint32_t)k <= best_bin) {
                i++;
            } else {
                j--;
                uint32_t tmp = idx[i];
                idx[i] = idx[j];
                idx[j] = tmp;
            }
        }
        if (i > start && i < end)
            return i;
        /* Unreachable with consistent binning; fall through to a median split. */
    }

    if (count <= LEAF_MAX)
        return 0;
    /* Centroids all equal (or too deep for SAH): split in the middle of the
     * current order, which halves the range and so bounds the depth. */
    return start + count / 2;
}

int bvh_build(const float *positions, uint32_t vertex_count, const uint32_t *faces,
              uint32_t face_count, bvh_t **out, mt_diag_t *d)
{
    if (out == NULL)
        return mt_diag_set(d, MT_ERR_INVALID, "bvh_build: out is NULL");
    *out = NULL;
    if (vertex_count > MESH_MAX_VERTICES || face_count > MESH_MAX_FACES)
        return mt_diag_set(d, MT_ERR_LIMIT,
                           "bvh_build: %u vertices / %u faces exceed the mesh limits (%u / %u)",
                           vertex_count, face_count, MESH_MAX_VERTICES, MESH_MAX_FACES);
    if (face_count > 0 && (positions == NULL || faces == NULL))
        return mt_diag_set(d, MT_ERR_INVALID, "bvh_build: %s is NULL for %u faces",
                           positions == NULL ? "positions" : "faces", face_count);
    for (uint32_t f = 0; f < face_count; f++)
        for (int c = 0; c < 3; c++)
            if (faces[3 * f + c] >= vertex_count)
                return mt_diag_set(d, MT_ERR_INVALID,
                                   "bvh_build: face %u corner %d is vertex %u, but the mesh has "
                                   "%u vertices",
                                   f, c, faces[3 * f + c], vertex_count);

    bvh_t *b = calloc(1, sizeof *b);
    if (b == NULL)
        return mt_diag_set(d, MT_ERR_NOMEM, "bvh_build: out of memory");
    b->vertex_count = vertex_count;
    b->face_count = face_count;
    if (face_count == 0) {
        *out = b;
        return 0;
    }

    /* A binary tree with leaves of >= 1 triangle has at most 2m - 1 nodes. */
    size_t max_nodes = 2 * (size_t)face_count;
    b->nodes = malloc(max_nodes * sizeof *b->nodes);
    b->tri = malloc(3 * (size_t)face_count * sizeof *b->tri);
    b->tri_id = malloc((size_t)face_count * sizeof *b->tri_id);
    build_tri_t *bt = malloc((size_t)face_count * sizeof *bt);
    build_item_t *work = malloc(max_nodes * sizeof *work);
    if (b->nodes == NULL || b->tri == NULL || b->tri_id == NULL || bt == NULL || work == NULL) {
        free(bt);
        free(work);
        bvh_destroy(&b);
        return mt_diag_set(d, MT_ERR_NOMEM, "bvh_build: out of memory for %u faces", face_count);
    }

    uint32_t *idx = b->tri_id; /* partitioned in place; ends up as the leaf order */
    for (uint32_t f = 0; f < face_count; f++) {
        build_tri_t *t = &bt[f];
        box_empty(t->lo, t->hi);
        for (int c = 0; c < 3; c++) {
            const float *p = positions + 3 * (size_t)faces[3 * f + c];
            box_grow(t->lo, t->hi, p, p);
        }
        for (int a = 0; a < 3; a++)
            t->c[a] = 0.5f * (t->lo[a] + t->hi[a]);
        idx[f] = f;
    }

    /* Depth-first with an explicit work list; every split appends the two
     * children, so children always come after their parent. */
    uint32_t nwork = 0;
    b->node_count = 1;
    work[nwork++] = (build_item_t){0, 0, face_count, 0};
    while (nwork > 0) {
        build_item_t it = work[--nwork];
        bvh_node_t *node = &b->nodes[it.node];
        if (it.depth > b->depth)
            b->depth = it.depth;
        uint32_t mid = split_range(bt, idx, it.start, it.end, it.depth);
        if (mid == 0) {
            node->first = it.start;
            node->count = it.end - it.start;
            continue;
        }
        uint32_t left = b->node_count;
        b->node_count += 2;
        node->first = left;
        node->count = 0;
        work[nwork++] = (build_item_t){left + 1, mid, it.end, it.depth + 1};
        work[nwork++] = (build_item_t){left, it.start, mid, it.depth + 1};
    }
    free(work);
    free(bt);

    for (uint32_t i = 0; i < face_count; i++)
        memcpy(&b->tri[3 * (size_t)i], &faces[3 * (size_t)idx[i]], 3 * sizeof *faces);
    /* Shrink to the nodes used; a failed shrink keeps the larger block. */
    bvh_node_t *shrunk = realloc(b->nodes, (size_t)b->node_count * sizeof *b->nodes);
    if (shrunk != NULL)
        b->nodes = shrunk;

    bvh_refit(b, positions);
    *out = b;
    return 0;
}

void bvh_destroy(bvh_t **pb)
{
    if (pb == NULL || *pb == NULL)
        return;
    bvh_t *b = *pb;
    free(b->nodes);
    free(b->tri);
    free(b->tri_id);
    free(b);
    *pb = NULL;
}

void bvh_refit(bvh_t *b, const float *positions)
{
    if (b == NULL || b->node_count == 0 || positions == NULL)
        return;
    for (uint32_t i = b->node_count; i-- > 0;) {
        bvh_node_t *n = &b->nodes[i];
        box_empty(n->lo, n->hi);
        if (n->count == 0) {
            const bvh_node_t *l = &b->nodes[n->first], *r = &b->nodes[n->first + 1];
            box_grow(n->lo, n->hi, l->lo, l->hi);
            box_grow(n->lo, n->hi, r->lo, r->hi);
            continue;
        }
        const uint32_t *v = &b->tri[3 * (size_t)n->first];
        for (uint32_t k = 0; k < 3 * n->count; k++) {
            const float *p = positions + 3 * (size_t)v[k];
            box_grow(n->lo, n->hi, p, p);
        }
    }
}

/* A ray prepared for slab tests. */
typedef struct ray {
    float o[3];
    float inv[3];  /* 1 / dir, 0 on parallel axes */
    bool par[3];   /* dir has no usable component on this axis */
} ray_t;

/* Entry distance of the ray into the node's box, or INFINITY when it misses
 * the box within [0, tmax] (Kay & Kajiya 1986 slabs). On an axis the ray is
 * parallel to, the slab is all or nothing, decided by the origin alone: this
 * avoids 0·inf = NaN when the origin lies on a face of a flat box. The exit
 * distance is widened by a few ulps (Ize 2013, "Robust BVH ray traversal") so
 * that rounding never culls a box that a flat, axis-aligned triangle sits on. */
static float box_enter(const bvh_node_t *n, const ray_t *r, float tmax)
{
    float t0 = 0.0f, t1 = tmax;
    for (int a = 0; a < 3; a++) {
        if (r->par[a]) {
            if (r->o[a] < n->lo[a] || r->o[a] > n->hi[a])
                return INFINITY;
            continue;
        }
        float tn = (n->lo[a] - r->o[a]) * r->inv[a];
        float tf = (n->hi[a] - r->o[a]) * r->inv[a];
        if (tn > tf) {
            float tmp = tn;
            tn = tf;
            tf = tmp;
        }
        tf *= 1.0f + 4.0f * 1.1920929e-7f;
        t0 = tn > t0 ? tn : t0;
        t1 = tf < t1 ? tf : t1;
    }
    return t0 <= t1 ? t0 : INFINITY;
}

/* Möller & Trumbore 1997, "Fast, minimum storage ray/triangle intersection",
 * in double precision. Degenerate triangles (|det| tiny relative to the edge
 * lengths, which includes repeated corners) never hit. On a hit with
 * t <= *best, updates *best, *u, *v. */
static bool tri_hit(const float *p0, const float *p1, const float *p2, const double o[3],
                    const double dv[3], double dd, double *best, double *bu, double *bv)
{
    const double eps = 1e-7; /* barycentric slack: shared edges hit at least one side */
    double e1[3] = {(double)p1[0] - p0[0], (double)p1[1] - p0[1], (double)p1[2] - p0[2]};
    double e2[3] = {(double)p2[0] - p0[0], (double)p2[1] - p0[1], (double)p2[2] - p0[2]};
    double pv[3] = {dv[1] * e2[2] - dv[2] * e2[1], dv[2] * e2[0] - dv[0] * e2[2],
                    dv[0] * e2[1] - dv[1] * e2[0]};
    double det = e1[0] * pv[0] + e1[1] * pv[1] + e1[2] * pv[2];
    double e11 = e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2];
    double e22 = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2];
    /* det = d·(e1×e2); compare it with |d||e1||e2| (squared, no sqrt). */
    if (!(det * det > 1e-24 * dd * e11 * e22))
        return false;
    double inv = 1.0 / det;
    double s[3] = {o[0] - p0[0], o[1] - p0[1], o[2] - p0[2]};
    double u = (s[0] * pv[0] + s[1] * pv[1] + s[2] * pv[2]) * inv;
    if (u < -eps || u > 1.0 + eps)
        return false;
    double q[3] = {s[1] * e1[2] - s[2] * e1[1], s[2] * e1[0] - s[0] * e1[2],
                   s[0] * e1[1] - s[1] * e1[0]};
    double v = (dv[0] * q[0] + dv[1] * q[1] + dv[2] * q[2]) * inv;
    if (v < -eps || u + v > 1.0 + eps)
        return false;
    double t = (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) * inv;
    if (!(t >= 0.0) || !(t <= *best))
        return false;
    *best = t;
    *bu = u;
    *bv = v;
    return true;
}

bool bvh_raycast(const bvh_t *b, const float *positions, const float origin[3],
                 const float dir[3], float tmax, bvh_hit_t *hit)
{
    if (b == NULL || b->node_count == 0 || positions == NULL || origin == NULL || dir == NULL)
        return false;
    if (!(tmax >= 0.0f)) /* also rejects NaN */
        return false;
    ray_t ray;
    double o[3], dv[3];
    float dmax = 0.0f;
    for (int a = 0; a < 3; a++) {
        if (!isfinite(origin[a]) || !isfinite(dir[a]))
            return false;
        dmax = fabsf(dir[a]) > dmax ? fabsf(dir[a]) : dmax;
    }
    if (!(dmax > 1e-30f)) /* zero, or so small that 1/dir and t overflow */
        return false;
    for (int a = 0; a < 3; a++) {
        /* A component 1e-20 times smaller than the largest drifts by less
         * than any float spacing over the scene: treat it as parallel. */
        ray.par[a] = !(fabsf(dir[a]) > 1e-20f * dmax);
        ray.inv[a] = ray.par[a] ? 0.0f : 1.0f / dir[a];
        ray.o[a] = origin[a];
        o[a] = origin[a];
        dv[a] = dir[a];
    }
    double dd = dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2];
    if (!(dd > 0.0))
        return false;

    double best = (double)tmax, bu = 0.0, bv = 0.0;
    uint32_t best_tri = UINT32_MAX;
    uint32_t stack[STACK];
    uint32_t sp = 0;
    if (box_enter(&b->nodes[0], &ray, tmax) == INFINITY)
        return false;
    stack[sp++] = 0;
    while (sp > 0) {
        const bvh_node_t *n = &b->nodes[stack[--sp]];
        /* The box may have been pushed before a closer hit was found. */
        float tcut = (float)best;
        if (box_enter(n, &ray, tcut) == INFINITY)
            continue;
        if (n->count > 0) {
            for (uint32_t i = n->first; i < n->first + n->count; i++) {
                const uint32_t *v = &b->tri[3 * (size_t)i];
                if (tri_hit(positions + 3 * (size_t)v[0], positions + 3 * (size_t)v[1],
                            positions + 3 * (size_t)v[2], o, dv, dd, &best, &bu, &bv))
                    best_tri = i;
            }
            continue;
        }
        /* Visit the nearer child first (pushed last) so that its hits shrink
         * `best` and cull the farther one. */
        uint32_t l = n->first, r = n->first + 1;
        float tl = box_enter(&b->nodes[l], &ray, tcut);
        float tr = box_enter(&b->nodes[r], &ray, tcut);
        if (tl > tr) {
            uint32_t tmp = l;
            l = r;
            r = tmp;
            float tt = tl;
            tl = tr;
            tr = tt;
        }
        if (tr != INFINITY)
            stack[sp++] = r;
        if (tl != INFINITY)
            stack[sp++] = l;
    }
    if (best_tri == UINT32_MAX)
        return false;

    if (hit != NULL) {
        /* The slack lets u, v stray just outside [0,1]: clamp, renormalise. */
        double w[3] = {1.0 - bu - bv, bu, bv};
        double sum = 0.0;
        for (int k = 0; k < 3; k++) {
            w[k] = w[k] < 0.0 ? 0.0 : w[k];
            sum += w[k];
        }
        for (int k = 0; k < 3; k++)
            hit->bary[k] = (float)(w[k] / sum);
        hit->t = (float)best;
        hit->face = b->tri_id[best_tri];
        uint32_t c = 0;
        for (uint32_t k = 1; k < 3; k++)
            if (w[k] > w[c])
                c = k;
        hit->vertex = b->tri[3 * (size_t)best_tri + c];
    }
    return true;
}

uint32_t bvh_hit_vertex(const uint32_t *faces, uint32_t face, const float bary[3])
{
    if (faces == NULL || bary == NULL)
        return MESH_NONE;
    uint32_t c = 0;
    for (uint32_t k = 1; k < 3; k++)
        if (bary[k] > bary[c])
            c = k;
    return faces[3 * (size_t)face + c];
}

uint32_t bvh_node_count(const bvh_t *b) { return b != NULL ? b->node_count : 0; }
uint32_t bvh_depth(const bvh_t *b) { return b != NULL ? b->depth : 0; }
uint32_t bvh_face_count(const bvh_t *b) { return b != NULL ? b->face_count : 0; }

double bvh_sah_cost(const bvh_t *b)
{
    if (b == NULL || b->node_count == 0)
        return 0.0;
    double root = box_area(b->nodes[0].lo, b->nodes[0].hi), cost = 0.0;
    if (!(root > 0.0))
        return (double)b->face_count;
    /* A ray that hits the root hits a node with probability area / root
     * area (uniform rays, the surface area heuristic); entering an inner
     * node costs one traversal step, a leaf one test per triangle, and the
     * build prices a step like a triangle test (split_range). */
    for (uint32_t i = 0; i < b->node_count; i++) {
        const bvh_node_t *n = &b->nodes[i];
        cost += box_area(n->lo, n->hi) / root * (n->count ? (double)n->count : 1.0);
    }
    return cost;
}

uint32_t bvh_leaf_count(const bvh_t *b)
{
    uint32_t leaves = 0;
    for (uint32_t i = 0; b != NULL && i < b->node_count; i++)
        leaves += b->nodes[i].count > 0;
    return leaves;
}
