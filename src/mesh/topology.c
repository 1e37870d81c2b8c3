/* Mesh topology: position welding, CSR vertex adjacency, edges, face adjacency, components. */
#include "mesh/mesh.h"

#include "core/error.h"

#include <stdlib.h>
#include <string.h>

/*
 * How the topology is built (all steps O(n + m), deterministic, no globals):
 *
 * 1. Welding. Input vertices whose three coordinates have identical float bits
 *    (+0.0 and -0.0 taken as equal) become one welded vertex. An open-addressing
 *    hash table is probed in input order, so welded ids are numbered by first
 *    occurrence and welded_rep[id] is the smallest input index of the group; the
 *    hash only decides where a key is stored, never which id it gets.
 *
 * 2. Degenerate faces. A face whose welded corners are not three distinct ids
 *    (a,a,b or a,a,a) has zero area and is not a piece of surface. It is counted
 *    in degenerate_face_count, kept in `faces`, listed in vf (once per distinct
 *    vertex) and joins its vertices for `component` (the MANIFEST convention:
 *    "vertex-connected components of the triangles"), but it contributes NO
 *    edges at all: neither its zero-length edge nor its a-b edge, so a sliver
 *    left by an edge collapse does not turn the edge beside it non-manifold and
 *    a closed mesh stays closed. Consequently vv holds exactly the non-degenerate
 *    edges (vv_offset[welded_count] == 2 * edge_count) and the ff entries of a
 *    degenerate face are MESH_NONE. Note that two vertices joined only through
 *    a degenerate face share a component but no vv edge.
 *
 * 3. Edges. Every non-degenerate face gives three half-edges h = 3f + e (corner e
 *    to corner e+1). Two stable counting-sort passes (by the larger, then by the
 *    smaller welded end) group them by undirected edge, with faces ascending
 *    inside a group. A group of one is a boundary edge, of two gives the ff pair,
 *    of three or more is non-manifold (ff stays MESH_NONE for all of them).
 *
 * 4. vv is filled while scanning the edges in (lo, hi) order: vertex v first
 *    receives its smaller neighbours (from edges scanned under lo < v, ascending)
 *    and then its larger ones (under lo == v, ascending), so each row comes out
 *    sorted and unique without a sort.
 *
 * 5. Components: union-find over the welded corners of every face, linking the
 *    larger root under the smaller, so the root of a set is its smallest vertex
 *    and numbering roots in ascending order numbers components by lowest
 *    welded vertex. Welded vertices used by no face get MESH_NONE.
 */

/* malloc of `count` uint32, never malloc(0) (which may legally return NULL). */
static uint32_t *alloc_u32(size_t count)
{
    return malloc(sizeof(uint32_t) * (count ? count : 1));
}

static uint32_t *calloc_u32(size_t count)
{
    return calloc(count ? count : 1, sizeof(uint32_t));
}

/* Float bits with -0.0 folded onto +0.0 so that the two weld together. */
static uint32_t weld_bits(float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return u == 0x80000000u ? 0u : u;
}

static uint32_t rotl32(uint32_t x, unsigned r)
{
    return (x << r) | (x >> (32u - r));
}

/* Mixes the three coordinate keys (murmur3 finaliser on a rotated sum). */
static uint32_t weld_hash(const uint32_t k[3])
{
    uint32_t h = k[0] * 0x9E3779B1u ^ rotl32(k[1] * 0x85EBCA77u, 13) ^
                 rotl32(k[2] * 0xC2B2AE3Du, 26);
    h ^= h >> 16;
    h *= 0x85EBCA6Bu;
    h ^= h >> 13;
    h *= 0xC2B2AE35u;
    h ^= h >> 16;
    return h;
}

static void vertex_key(const float *positions, uint32_t v, uint32_t k[3])
{
    for (int c = 0; c < 3; c++)
        k[c] = weld_bits(positions[3 * (size_t)v + c]);
}

static int weld_vertices(const mesh_t *m, mesh_topology_t *t)
{
    uint32_t n = m->vertex_count;
    t->weld = alloc_u32(n);
    t->welded_rep = alloc_u32(n);
    /* Load factor <= 1/2 keeps linear probing short. */
    size_t cap = 16;
    while (cap < 2 * (size_t)n)
        cap *= 2;
    uint32_t *table = malloc(sizeof(uint32_t) * cap);
    if (!t->weld || !t->welded_rep || !table) {
        free(table);
        return MT_ERR_NOMEM;
    }
    memset(table, 0xFF, sizeof(uint32_t) * cap); /* every slot MESH_NONE */

    size_t mask = cap - 1;
    uint32_t count = 0;
    for (uint32_t i = 0; i < n; i++) {
        uint32_t k[3];
        vertex_key(m->positions, i, k);
        size_t slot = weld_hash(k) & mask;
        for (;;) {
            uint32_t id = table[slot];
            if (id == MESH_NONE) {
                table[slot] = count;
                t->welded_rep[count] = i;
                t->weld[i] = count++;
                break;
            }
            uint32_t r[3];
            vertex_key(m->positions, t->welded_rep[id], r);
            if (r[0] == k[0] && r[1] == k[1] && r[2] == k[2]) {
                t->weld[i] = id;
                break;
            }
            slot = (slot + 1) & mask;
        }
    }
    free(table);
    t->welded_count = count;

    /* Give back the unused tail; a failed shrink just keeps the larger block. */
    uint32_t *shrunk = realloc(t->welded_rep, sizeof(uint32_t) * (count ? count : 1));
    if (shrunk)
        t->welded_rep = shrunk;
    return 0;
}

static bool face_degenerate(const uint32_t *f)
{
    return f[0] == f[1] || f[1] == f[2] || f[0] == f[2];
}

/* CSR offsets from per-vertex counts stored at off[v+1]: prefix sum in place. */
static void prefix_sum(uint32_t *off, uint32_t n)
{
    for (uint32_t v = 0; v < n; v++)
        off[v + 1] += off[v];
}

/* After filling with off[v]++ as the cursor, off[v] holds the start of v+1;
 * shift back by one to restore the CSR offsets. */
static void shift_offsets(uint32_t *off, uint32_t n)
{
    for (uint32_t v = n; v > 0; v--)
        off[v] = off[v - 1];
    off[0] = 0;
}

static int build_vf(mesh_topology_t *t)
{
    uint32_t w = t->welded_count;
    t->vf_offset = calloc_u32((size_t)w + 1);
    if (!t->vf_offset)
        return MT_ERR_NOMEM;
    /* A degenerate face lists each distinct vertex once. */
    for (uint32_t f = 0; f < t->face_count; f++) {
        const uint32_t *c = t->faces + 3 * (size_t)f;
        t->vf_offset[c[0] + 1]++;
        if (c[1] != c[0])
            t->vf_offset[c[1] + 1]++;
        if (c[2] != c[0] && c[2] != c[1])
            t->vf_offset[c[2] + 1]++;
    }
    prefix_sum(t->vf_offset, w);
    t->vf = alloc_u32(t->vf_offset[w]);
    if (!t->vf)
        return MT_ERR_NOMEM;
    /* Faces are visited in ascending order, so every row is ascending. */
    for (uint32_t f = 0; f < t->face_count; f++) {
        const uint32_t *c = t->faces + 3 * (size_t)f;
        t->vf[t->vf_offset[c[0]]++] = f;
        if (c[1] != c[0])
            t->vf[t->vf_offset[c[1]]++] = f;
        if (c[2] != c[0] && c[2] != c[1])
            t->vf[t->vf_offset[c[2]]++] = f;
    }
    shift_offsets(t->vf_offset, w);
    return 0;
}

/* Welded ends of half-edge h = 3f + e, ordered lo < hi (non-degenerate faces only). */
static void half_edge_ends(const uint32_t *faces, uint32_t h, uint32_t *lo, uint32_t *hi)
{
    uint32_t f = h / 3, e = h - 3 * f;
    uint32_t a = faces[h], b = faces[3 * f + (e == 2 ? 0 : e + 1)];
    *lo = a < b ? a : b;
    *hi = a < b ? b : a;
}

static int build_edges(mesh_topology_t *t)
{
    uint32_t w = t->welded_count, fc = t->face_count;
    int err = MT_ERR_NOMEM;
    uint32_t *cnt = NULL, *tmp = NULL, *sorted = NULL;

    t->ff = alloc_u32(3 * (size_t)fc);
    t->vv_offset = calloc_u32((size_t)w + 1);
    if (!t->ff || !t->vv_offset)
        goto out;
    memset(t->ff, 0xFF, sizeof(uint32_t) * 3 * (size_t)fc); /* MESH_NONE */

    uint32_t hcount = 0;
    for (uint32_t f = 0; f < fc; f++) {
        if (face_degenerate(t->faces + 3 * (size_t)f))
            t->degenerate_face_count++;
        else
            hcount += 3;
    }

    cnt = alloc_u32((size_t)w + 1);
    tmp = alloc_u32(hcount);
    sorted = alloc_u32(hcount);
    if (!cnt || !tmp || !sorted)
        goto out;

    /* Pass 1: stable counting sort of the half-edges by their larger end. */
    memset(cnt, 0, sizeof(uint32_t) * ((size_t)w + 1));
    for (uint32_t f = 0; f < fc; f++) {
        if (face_degenerate(t->faces + 3 * (size_t)f))
            continue;
        for (uint32_t e = 0; e < 3; e++) {
            uint32_t lo, hi;
            half_edge_ends(t->faces, 3 * f + e, &lo, &hi);
            cnt[hi + 1]++;
        }
    }
    prefix_sum(cnt, w);
    for (uint32_t f = 0; f < fc; f++) {
        if (face_degenerate(t->faces + 3 * (size_t)f))
            continue;
        for (uint32_t e = 0; e < 3; e++) {
            uint32_t lo, hi;
            half_edge_ends(t->faces, 3 * f + e, &lo, &hi);
            tmp[cnt[hi]++] = 3 * f + e;
        }
    }
    /* Pass 2: stable by the smaller end, giving (lo, hi) order, faces ascending. */
    memset(cnt, 0, sizeof(uint32_t) * ((size_t)w + 1));
    for (uint32_t i = 0; i < hcount; i++) {
        uint32_t lo, hi;
        half_edge_ends(t->faces, tmp[i], &lo, &hi);
        cnt[lo + 1]++;
    }
    prefix_sum(cnt, w);
    for (uint32_t i = 0; i < hcount; i++) {
        uint32_t lo, hi;
        half_edge_ends(t->faces, tmp[i], &lo, &hi);
        sorted[cnt[lo]++] = tmp[i];
    }

    /* Scan the groups: classify, pair ff, count vv degrees. */
    for (uint32_t i = 0; i < hcount;) {
        uint32_t lo, hi, lo2, hi2, j = i + 1;
        half_edge_ends(t->faces, sorted[i], &lo, &hi);
        while (j < hcount) {
            half_edge_ends(t->faces, sorted[j], &lo2, &hi2);
            if (lo2 != lo || hi2 != hi)
                break;
            j++;
        }
        uint32_t len = j - i;
        t->edge_count++;
        if (len == 1) {
            t->boundary_edge_count++;
        } else if (len == 2) {
            t->ff[sorted[i]] = sorted[i + 1] / 3;
            t->ff[sorted[i + 1]] = sorted[i] / 3;
        } else {
            t->nonmanifold_edge_count++;
        }
        t->vv_offset[lo + 1]++;
        t->vv_offset[hi + 1]++;
        i = j;
    }
    prefix_sum(t->vv_offset, w);
    t->vv = alloc_u32(t->vv_offset[w]);
    if (!t->vv)
        goto out;
    /* Second scan fills the rows; see note 4 at the top for why they are sorted. */
    for (uint32_t i = 0; i < hcount;) {
        uint32_t lo, hi, lo2, hi2, j = i + 1;
        half_edge_ends(t->faces, sorted[i], &lo, &hi);
        while (j < hcount) {
            half_edge_ends(t->faces, sorted[j], &lo2, &hi2);
            if (lo2 != lo || hi2 != hi)
                break;
            j++;
        }
        t->vv[t->vv_offset[lo]++] = hi;
        t->vv[t->vv_offset[hi]++] = lo;
        i = j;
    }
    shift_offsets(t->vv_offset, w);
    err = 0;
out:
    free(cnt);
    free(tmp);
    free(sorted);
    return err;
}

/* Root lookup with path halving; every parent pointer points to a smaller index. */
static uint32_t uf_find(uint32_t *parent, uint32_t x)
{
    while (parent[x] != x) {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    return x;
}

static void uf_unite(uint32_t *parent, uint32_t a, uint32_t b)
{
    uint32_t ra = uf_find(parent, a), rb = uf_find(parent, b);
    if (ra < rb)
        parent[rb] = ra;
    else if (rb < ra)
        parent[ra] = rb;
}

static int build_components(mesh_topology_t *t)
{
    uint32_t w = t->welded_count;
    uint32_t *parent = alloc_u32(w);
    t->component = alloc_u32(w);
    if (!parent || !t->component) {
        free(parent);
        return MT_ERR_NOMEM;
    }
    for (uint32_t v = 0; v < w; v++)
        parent[v] = v;
    for (uint32_t f = 0; f < t->face_count; f++) {
        const uint32_t *c = t->faces + 3 * (size_t)f;
        uf_unite(parent, c[0], c[1]);
        uf_unite(parent, c[1], c[2]);
    }
    /* A root is the smallest vertex of its set and is referenced (sets grow
     * only through faces), so it is labelled before any other member. */
    for (uint32_t v = 0; v < w; v++) {
        if (t->vf_offset[v + 1] == t->vf_offset[v]) {
            t->component[v] = MESH_NONE;
            t->unreferenced_count++;
            continue;
        }
        uint32_t r = uf_find(parent, v);
        t->component[v] = r == v ? t->component_count++ : t->component[r];
    }
    free(parent);
    return 0;
}

int mesh_topology_build(const mesh_t *m, mesh_topology_t *t)
{
    if (!t)
        return MT_ERR_INVALID;
    memset(t, 0, sizeof *t);
    if (!m || (m->vertex_count && !m->positions) || (m->face_count && !m->faces))
        return MT_ERR_INVALID;
    if (m->vertex_count > MESH_MAX_VERTICES || m->face_count > MESH_MAX_FACES)
        return MT_ERR_LIMIT;
    /* A caller mistake gets an error code, not an out-of-bounds read. */
    for (size_t i = 0; i < 3 * (size_t)m->face_count; i++)
        if (m->faces[i] >= m->vertex_count)
            return MT_ERR_INVALID;

    t->vertex_count = m->vertex_count;
    t->face_count = m->face_count;
    int err = weld_vertices(m, t);
    if (err)
        goto fail;

    t->faces = alloc_u32(3 * (size_t)m->face_count);
    if (!t->faces) {
        err = MT_ERR_NOMEM;
        goto fail;
    }
    for (size_t i = 0; i < 3 * (size_t)m->face_count; i++)
        t->faces[i] = t->weld[m->faces[i]];

    if ((err = build_vf(t)) || (err = build_edges(t)) || (err = build_components(t)))
        goto fail;
    return 0;
fail:
    mesh_topology_free(t);
    return err;
}

void mesh_topology_free(mesh_topology_t *t)
{
    if (!t)
        return;
    free(t->weld);
    free(t->welded_rep);
    free(t->faces);
    free(t->vv_offset);
    free(t->vv);
    free(t->vf_offset);
    free(t->vf);
    free(t->ff);
    free(t->component);
    memset(t, 0, sizeof *t);
}

bool mesh_topology_closed(const mesh_topology_t *t)
{
    /* No edges at all (no faces, or only degenerate ones) encloses nothing. */
    return t && t->edge_count > 0 && t->boundary_edge_count == 0 &&
           t->nonmanifold_edge_count == 0;
}

bool mesh_topology_outward_closed(const mesh_topology_t *t, const float *positions)
{
    if (!mesh_topology_closed(t) || t->degenerate_face_count)
        return false;
    for (uint32_t f = 0; f < t->face_count; f++)
        for (int e = 0; e < 3; e++) {
            uint32_t g = t->ff[3 * (size_t)f + e];
            if (g == MESH_NONE)
                return false;
            uint32_t a = t->faces[3 * (size_t)f + e], b = t->faces[3 * (size_t)f + (e + 1) % 3];
            const uint32_t *h = t->faces + 3 * (size_t)g;
            bool opposite = false;
            for (int k = 0; k < 3; k++)
                opposite |= h[k] == b && h[(k + 1) % 3] == a;
            if (!opposite)
                return false;
        }
    /* Welded faces index welded vertices; their positions are the representatives'. */
    double v = 0.0;
    for (uint32_t f = 0; f < t->face_count; f++) {
        const float *p[3];
        for (int c = 0; c < 3; c++)
            p[c] = positions + 3 * (size_t)t->welded_rep[t->faces[3 * (size_t)f + c]];
        double cx = (double)p[1][1] * p[2][2] - (double)p[1][2] * p[2][1];
        double cy = (double)p[1][2] * p[2][0] - (double)p[1][0] * p[2][2];
        double cz = (double)p[1][0] * p[2][1] - (double)p[1][1] * p[2][0];
        v += p[0][0] * cx + p[0][1] * cy + p[0][2] * cz;
    }
    return v > 0.0;
}
