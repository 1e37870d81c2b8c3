/* Procedural meshes. */
#include "mesh/generate.h"

#include "core/error.h"

#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

int mesh_generate_capsule(uint32_t rings, uint32_t segments, mesh_t *out)
{
    if (rings < 2 || segments < 3 || (uint64_t)rings * segments + 2 > MESH_MAX_VERTICES)
        return MT_ERR_RANGE;
    uint32_t nv = rings * segments + 2, nf = 2 * segments * rings;
    int err = mesh_alloc(out, nv, nf);
    if (err)
        return err;
    const double pi = 3.14159265358979323846;
    float *p = out->positions;
    for (uint32_t r = 0; r < rings; r++) {
        double t = (r + 1.0) / (rings + 1.0);
        double rad = 0.35 + 0.10 * sin(5.0 * pi * t) + 0.05 * t;
        double cap = sin(pi * t); /* pinches towards the poles */
        double y = 2.0 * t - 1.0;
        for (uint32_t s = 0; s < segments; s++) {
            double a = 2.0 * pi * s / segments;
            float *q = p + 3 * (r * segments + s);
            q[0] = (float)(rad * sqrt(cap) * cos(a));
            q[1] = (float)y;
            q[2] = (float)(-rad * sqrt(cap) * sin(a));
        }
    }
    uint32_t bottom = rings * segments, top = bottom + 1;
    p[3 * bottom + 0] = 0.0f, p[3 * bottom + 1] = -1.0f, p[3 * bottom + 2] = 0.0f;
    p[3 * top + 0] = 0.0f, p[3 * top + 1] = 1.0f, p[3 * top + 2] = 0.0f;

    uint32_t *f = out->faces;
    uint32_t n = 0;
    /* Counter-clockwise seen from outside: angle a grows towards -z from +x,
     * which is counter-clockwise seen from +y (above). */
    for (uint32_t r = 0; r + 1 < rings; r++)
        for (uint32_t s = 0; s < segments; s++) {
            uint32_t s1 = (s + 1) % segments;
            uint32_t a = r * segments + s, b = r * segments + s1;
            uint32_t c = (r + 1) * segments + s, d = (r + 1) * segments + s1;
            f[3 * n + 0] = a, f[3 * n + 1] = b, f[3 * n + 2] = d, n++;
            f[3 * n + 0] = a, f[3 * n + 1] = d, f[3 * n + 2] = c, n++;
        }
    for (uint32_t s = 0; s < segments; s++) {
        uint32_t s1 = (s + 1) % segments;
        f[3 * n + 0] = bottom, f[3 * n + 1] = s1, f[3 * n + 2] = s, n++;
        uint32_t base = (rings - 1) * segments;
        f[3 * n + 0] = top, f[3 * n + 1] = base + s, f[3 * n + 2] = base + s1, n++;
    }
    out->face_count = n;
    return 0;
}

/* ---- the figure ---------------------------------------------------------- */

/* The figure as unit cubes, one layer deep (z = 0): x and y ranges, inclusive. */
typedef struct figure_box {
    int x0, x1, y0, y1;
} figure_box_t;

static const figure_box_t figure_boxes[] = {
    {-1, 1, 4, 7},  /* torso, 3 × 4 */
    {0, 0, 8, 9},   /* head */
    {-5, -2, 7, 7}, /* arm along -x */
    {2, 5, 7, 7},   /* arm along +x */
    {-1, -1, 0, 3}, /* leg under x = -1 */
    {1, 1, 0, 3},   /* leg under x = +1 (the gap at x = 0 keeps the legs apart) */
};
#define FIGURE_X0 (-5)
#define FIGURE_X1 5
#define FIGURE_Y1 9
#define FIGURE_SCALE 0.1

/* End-face centres in units (times 2, to stay integral), per mesh_figure_limb_t. */
static const int figure_tips2[MESH_FIGURE_LIMBS][3] = {
    {1, 20, 1}, {-10, 15, 1}, {12, 15, 1}, {-1, 0, 1}, {3, 0, 1},
};

static bool figure_filled(int x, int y, int z)
{
    if (z != 0)
        return false;
    for (size_t i = 0; i < sizeof figure_boxes / sizeof figure_boxes[0]; i++) {
        const figure_box_t *b = &figure_boxes[i];
        if (x >= b->x0 && x <= b->x1 && y >= b->y0 && y <= b->y1)
            return true;
    }
    return false;
}

/* Lattice point -> vertex index, open addressing over packed coordinates. */
typedef struct lattice_map {
    uint64_t *keys; /* 0 = empty (no real key is 0: every coordinate is offset) */
    uint32_t *values;
    uint64_t mask;
    uint32_t count;
} lattice_map_t;

#define LATTICE_OFFSET (1 << 20)

static uint64_t lattice_key(const int p[3])
{
    return ((uint64_t)(p[0] + LATTICE_OFFSET) << 42) | ((uint64_t)(p[1] + LATTICE_OFFSET) << 21) |
           (uint64_t)(p[2] + LATTICE_OFFSET);
}

/* The vertex of lattice point p, created (position p, in lattice units) on
 * first use when `positions` is given; MESH_NONE when absent and not created. */
static uint32_t lattice_vertex(lattice_map_t *m, const int p[3], float *positions)
{
    uint64_t key = lattice_key(p);
    uint64_t h = (key * 0x9e3779b97f4a7c15ull) >> 17;
    for (;; h++) {
        uint64_t i = h & m->mask;
        if (m->keys[i] == key)
            return m->values[i];
        if (m->keys[i] == 0) {
            if (!positions)
                return MESH_NONE;
            m->keys[i] = key;
            m->values[i] = m->count;
            for (int c = 0; c < 3; c++)
                positions[3 * m->count + c] = (float)p[c];
            return m->count++;
        }
    }
}

/* Taubin 1995 λ|μ smoothing with the uniform umbrella operator over the
 * welded 1-rings: a low-pass filter that rounds the cube edges without the
 * shrinking of plain Laplacian smoothing. */
static int taubin_smooth(mesh_t *m, uint32_t passes)
{
    mesh_topology_t t = {0};
    int err = mesh_topology_build(m, &t);
    if (err)
        return err;
    uint32_t n = t.welded_count;
    double *p = malloc(sizeof(double) * 3 * n), *q = malloc(sizeof(double) * 3 * n);
    if (!p || !q) {
        free(p);
        free(q);
        mesh_topology_free(&t);
        return MT_ERR_NOMEM;
    }
    for (uint32_t v = 0; v < n; v++)
        for (int c = 0; c < 3; c++)
            p[3 * v + c] = m->positions[3 * t.welded_rep[v] + c];
    const double factors[2] = {0.5, -0.53};
    for (uint32_t pass = 0; pass < 2 * passes; pass++) {
        double f = factors[pass & 1];
        for (uint32_t v = 0; v < n; v++) {
            uint32_t b = t.vv_offset[v], e = t.vv_offset[v + 1];
            double avg[3] = {0.0, 0.0, 0.0};
            for (uint32_t k = b; k < e; k++)
                for (int c = 0; c < 3; c++)
                    avg[c] += p[3 * t.vv[k] + c];
            for (int c = 0; c < 3; c++)
                q[3 * v + c] = e > b ? p[3 * v + c] + f * (avg[c] / (e - b) - p[3 * v + c]) : p[3 * v + c];
        }
        double *tmp = p;
        p = q;
        q = tmp;
    }
    for (uint32_t i = 0; i < m->vertex_count; i++)
        for (int c = 0; c < 3; c++)
            m->positions[3 * i + c] = (float)p[3 * t.weld[i] + c];
    free(p);
    free(q);
    mesh_topology_free(&t);
    return 0;
}

int mesh_generate_figure(uint32_t target_vertices, mesh_t *out, uint32_t tips[MESH_FIGURE_LIMBS])
{
    memset(out, 0, sizeof *out);
    if (target_vertices < MESH_FIGURE_MIN_VERTICES || target_vertices > MESH_FIGURE_MAX_VERTICES)
        return MT_ERR_RANGE;
    /* Boundary faces of the cube union: a face whose neighbour cell is empty. */
    static const int dirs[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    uint32_t unit_faces = 0;
    for (int x = FIGURE_X0; x <= FIGURE_X1; x++)
        for (int y = 0; y <= FIGURE_Y1; y++)
            for (int d = 0; d < 6 && figure_filled(x, y, 0); d++)
                unit_faces += !figure_filled(x + dirs[d][0], y + dirs[d][1], dirs[d][2]);
    /* A closed quad mesh has V = F + 2 (Euler, E = 2F): V = A s² + 2. */
    uint32_t s = 1;
    while ((uint64_t)unit_faces * s * s + 2 < target_vertices)
        s++;
    uint32_t nv = unit_faces * s * s + 2, nf = 2 * unit_faces * s * s;
    int err = mesh_alloc(out, nv, nf);
    if (err)
        return err;
    lattice_map_t map = {0};
    uint64_t cap = 1;
    while (cap < 2ull * nv)
        cap <<= 1;
    map.keys = calloc(cap, sizeof *map.keys);
    map.values = malloc(sizeof *map.values * cap);
    map.mask = cap - 1;
    if (!map.keys || !map.values) {
        free(map.keys);
        free(map.values);
        mesh_free(out);
        return MT_ERR_NOMEM;
    }
    uint32_t fi = 0;
    int si = (int)s;
    for (int x = FIGURE_X0; x <= FIGURE_X1; x++)
        for (int y = 0; y <= FIGURE_Y1; y++)
            for (int d = 0; d < 6 && figure_filled(x, y, 0); d++) {
                if (figure_filled(x + dirs[d][0], y + dirs[d][1], dirs[d][2]))
                    continue;
                /* Outward normal along axis a with sign σ; tangents u, v with
                 * e_u × e_v = σ e_a, so (i,j) → (i+1,j) → (i+1,j+1) is
                 * counter-clockwise seen from outside. */
                int a = d / 2, sigma = dirs[d][a];
                int u = (a + 1) % 3, v = (a + 2) % 3;
                if (sigma < 0) {
                    int tmp = u;
                    u = v;
                    v = tmp;
                }
                int base[3] = {x * si, y * si, 0};
                if (sigma > 0)
                    base[a] += si;
                for (int i = 0; i < si; i++)
                    for (int j = 0; j < si; j++) {
                        uint32_t c[4];
                        static const int corner[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
                        for (int k = 0; k < 4; k++) {
                            int p[3] = {base[0], base[1], base[2]};
                            p[u] += i + corner[k][0];
                            p[v] += j + corner[k][1];
                            c[k] = lattice_vertex(&map, p, out->positions);
                        }
                        uint32_t *f = out->faces + 3 * fi;
                        f[0] = c[0], f[1] = c[1], f[2] = c[2];
                        f[3] = c[0], f[4] = c[2], f[5] = c[3];
                        fi += 2;
                    }
            }
    /* Euler guarantees the count for a closed surface of genus 0. */
    bool ok = map.count == nv;
    for (int l = 0; l < MESH_FIGURE_LIMBS && ok && tips; l++) {
        int p[3];
        for (int c = 0; c < 3; c++)
            p[c] = figure_tips2[l][c] * si / 2; /* odd s: the lattice point beside the centre */
        tips[l] = lattice_vertex(&map, p, NULL);
        ok = tips[l] != MESH_NONE;
    }
    free(map.keys);
    free(map.values);
    if (!ok) { /* a bug in the tables above, not an input problem */
        mesh_free(out);
        return MT_ERR_INVALID;
    }
    /* Lattice units -> model units, centred on the box centre (0.5, 5, 0.5). */
    for (uint32_t i = 0; i < nv; i++) {
        float *q = out->positions + 3 * i;
        q[0] = (float)((q[0] / s - 0.5) * FIGURE_SCALE);
        q[1] = (float)((q[1] / s - 5.0) * FIGURE_SCALE);
        q[2] = (float)((q[2] / s - 0.5) * FIGURE_SCALE);
    }
    if ((err = taubin_smooth(out, s * s / 5 > 0 ? s * s / 5 : 1))) {
        mesh_free(out);
        return err;
    }
    return 0;
}

/* ---- midpoint subdivision ------------------------------------------------------ */

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return (x > y) - (x < y);
}

/* The midpoint of edge (a, b): its index among the sorted unique edge keys. */
static uint32_t edge_index(const uint64_t *keys, uint32_t count, uint32_t a, uint32_t b)
{
    uint64_t k = a < b ? ((uint64_t)a << 32) | b : ((uint64_t)b << 32) | a;
    uint32_t lo = 0, hi = count;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (keys[mid] < k)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo;
}

int mesh_subdivide_midpoint(const mesh_t *in, mesh_t *out)
{
    memset(out, 0, sizeof *out);
    if (!in || !in->positions || !in->faces)
        return MT_ERR_INVALID;
    size_t nf = in->face_count;
    if (nf * 4 > UINT32_MAX || nf * 3 > UINT32_MAX)
        return MT_ERR_LIMIT;
    uint64_t *keys = malloc(sizeof(uint64_t) * 3 * (nf ? nf : 1));
    if (!keys)
        return MT_ERR_NOMEM;
    for (size_t f = 0; f < nf; f++)
        for (int k = 0; k < 3; k++) {
            uint32_t a = in->faces[3 * f + k], b = in->faces[3 * f + (k + 1) % 3];
            keys[3 * f + k] = a < b ? ((uint64_t)a << 32) | b : ((uint64_t)b << 32) | a;
        }
    qsort(keys, 3 * nf, sizeof *keys, cmp_u64);
    uint32_t ne = 0;
    for (size_t i = 0; i < 3 * nf; i++)
        if (i == 0 || keys[i] != keys[i - 1])
            keys[ne++] = keys[i];
    if ((uint64_t)in->vertex_count + ne > UINT32_MAX) {
        free(keys);
        return MT_ERR_LIMIT;
    }
    int err = mesh_alloc(out, in->vertex_count + ne, (uint32_t)(4 * nf));
    if (err) {
        free(keys);
        return err;
    }
    memcpy(out->positions, in->positions, sizeof(float) * 3 * in->vertex_count);
    for (uint32_t e = 0; e < ne; e++) {
        uint32_t a = (uint32_t)(keys[e] >> 32), b = (uint32_t)keys[e];
        for (int q = 0; q < 3; q++)
            out->positions[3 * ((size_t)in->vertex_count + e) + q] =
                0.5f * (in->positions[3 * (size_t)a + q] + in->positions[3 * (size_t)b + q]);
    }
    for (size_t f = 0; f < nf; f++) {
        const uint32_t *c = in->faces + 3 * f;
        uint32_t m[3];
        for (int k = 0; k < 3; k++)
            m[k] = in->vertex_count + edge_index(keys, ne, c[k], c[(k + 1) % 3]);
        uint32_t *o = out->faces + 12 * f;
        /* corner triangles keep the orientation; the middle one too */
        o[0] = c[0], o[1] = m[0], o[2] = m[2];
        o[3] = m[0], o[4] = c[1], o[5] = m[1];
        o[6] = m[2], o[7] = m[1], o[8] = c[2];
        o[9] = m[0], o[10] = m[1], o[11] = m[2];
    }
    free(keys);
    return 0;
}
