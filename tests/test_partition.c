/* Unit tests for src/mesh/partition.c and merge.c: normalisation, intervals, nodes, merge rules. */
#include "helpers.h"

#include "core/error.h"
#include "mesh/mesh.h"
#include "mesh/partition.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- fixtures ------------------------------------------------------------ */

static mesh_topology_t topo_from(const float *pos, uint32_t nv, const uint32_t *faces, uint32_t nf)
{
    mesh_t m;
    mesh_topology_t t;
    assert_int_equal(mesh_alloc(&m, nv, nf), 0);
    memcpy(m.positions, pos, sizeof(float) * 3 * nv);
    if (nf)
        memcpy(m.faces, faces, sizeof(uint32_t) * 3 * nf);
    assert_int_equal(mesh_topology_build(&m, &t), 0);
    mesh_free(&m);
    return t;
}

/* A strip of `cols` columns at x = x0 + i: vertex i is (i, 1) on top, cols + i is
 * (i, 0) below; two triangles per cell. Writes 2*cols vertices, 2*(cols-1) faces
 * with vertex indices offset by `base`. */
static void strip(uint32_t cols, float x0, float z, uint32_t base, float *pos, uint32_t *faces)
{
    for (uint32_t i = 0; i < cols; i++) {
        float *t = pos + 3 * i, *b = pos + 3 * (cols + i);
        t[0] = x0 + (float)i, t[1] = 1.0f, t[2] = z;
        b[0] = x0 + (float)i, b[1] = 0.0f, b[2] = z;
    }
    for (uint32_t i = 0; i + 1 < cols; i++) {
        uint32_t t0 = base + i, t1 = t0 + 1, b0 = base + cols + i, b1 = b0 + 1;
        uint32_t *f = faces + 6 * i;
        f[0] = b0, f[1] = b1, f[2] = t1;
        f[3] = b0, f[4] = t1, f[5] = t0;
    }
}

/* UV sphere: pole 0, `rings` rings of `seg` vertices, pole last. Closed. */
static mesh_topology_t uv_sphere(uint32_t rings, uint32_t seg, float **pos_out)
{
    uint32_t nv = 2 + rings * seg, nf = 2 * seg * rings;
    float *pos = malloc(sizeof(float) * 3 * nv);
    uint32_t *faces = malloc(sizeof(uint32_t) * 3 * nf), *f = faces;
    assert_non_null(pos);
    assert_non_null(faces);
    pos[0] = 0, pos[1] = 0, pos[2] = 1;
    for (uint32_t r = 0; r < rings; r++) {
        double th = 3.14159265358979 * (r + 1) / (rings + 1);
        for (uint32_t s = 0; s < seg; s++) {
            double ph = 2 * 3.14159265358979 * s / seg;
            float *p = pos + 3 * (1 + r * seg + s);
            p[0] = (float)(sin(th) * cos(ph)), p[1] = (float)(sin(th) * sin(ph));
            p[2] = (float)cos(th);
        }
    }
    float *q = pos + 3 * (nv - 1);
    q[0] = 0, q[1] = 0, q[2] = -1;
    for (uint32_t s = 0; s < seg; s++) {
        uint32_t s1 = (s + 1) % seg;
        *f++ = 0, *f++ = 1 + s, *f++ = 1 + s1;
        for (uint32_t r = 0; r + 1 < rings; r++) {
            uint32_t a = 1 + r * seg + s, b = 1 + r * seg + s1;
            uint32_t c = a + seg, d = b + seg;
            *f++ = a, *f++ = c, *f++ = d;
            *f++ = a, *f++ = d, *f++ = b;
        }
        uint32_t last = 1 + (rings - 1) * seg;
        *f++ = nv - 1, *f++ = last + s1, *f++ = last + s;
    }
    assert_int_equal((uint32_t)(f - faces), 3 * nf);
    mesh_topology_t t = topo_from(pos, nv, faces, nf);
    free(faces);
    if (pos_out)
        *pos_out = pos;
    else
        free(pos);
    return t;
}

/* A hand-built node graph: edges (pairs) listed once, in the given direction, in
 * the row of their first end; curvature per node; area NULL (unit) unless given;
 * node_of_vertex optional. Free with partition_graph_free. */
static partition_graph_t graph_from(uint32_t n, const uint32_t *edges, uint32_t ne,
                                    const double *curv, const double *area,
                                    const uint32_t *node_of_vertex, uint32_t nvert)
{
    partition_graph_t g;
    memset(&g, 0, sizeof g);
    g.node_count = n;
    g.adj_offset = calloc(n + 1, sizeof(uint32_t));
    g.adj = malloc(sizeof(uint32_t) * (ne ? ne : 1));
    g.curvature = malloc(sizeof(double) * (n ? n : 1));
    assert_non_null(g.adj_offset);
    assert_non_null(g.adj);
    assert_non_null(g.curvature);
    for (uint32_t e = 0; e < ne; e++)
        g.adj_offset[edges[2 * e] + 1]++;
    for (uint32_t i = 0; i < n; i++)
        g.adj_offset[i + 1] += g.adj_offset[i];
    uint32_t *fill = calloc(n ? n : 1, sizeof(uint32_t));
    for (uint32_t e = 0; e < ne; e++) {
        uint32_t a = edges[2 * e];
        g.adj[g.adj_offset[a] + fill[a]++] = edges[2 * e + 1];
    }
    free(fill);
    memcpy(g.curvature, curv, sizeof(double) * n);
    if (area) {
        g.area = malloc(sizeof(double) * n);
        memcpy(g.area, area, sizeof(double) * n);
    }
    if (node_of_vertex) {
        g.vertex_count = nvert;
        g.node_of_vertex = malloc(sizeof(uint32_t) * nvert);
        memcpy(g.node_of_vertex, node_of_vertex, sizeof(uint32_t) * nvert);
    }
    return g;
}

/* Merges and checks part_of_node against `want` (node_count entries). */
static void merge_expect(const partition_graph_t *g, const uint32_t *want, uint32_t want_parts,
                         const uint32_t want_merges[3])
{
    partition_graph_t parts;
    uint32_t *pon = malloc(sizeof(uint32_t) * (g->node_count ? g->node_count : 1));
    uint32_t merges[3];
    assert_int_equal(partition_merge(g, &parts, pon, merges), 0);
    assert_int_equal(parts.node_count, want_parts);
    for (uint32_t i = 0; i < g->node_count; i++)
        if (pon[i] != want[i])
            fail_msg("node %u: part %u, expected %u", i, pon[i], want[i]);
    if (want_merges)
        for (int r = 0; r < 3; r++)
            if (merges[r] != want_merges[r])
                fail_msg("rule %d made %u merges, expected %u", r + 1, merges[r],
                         want_merges[r]);
    /* Part graph invariants: sorted unique rows, symmetric, no self. */
    for (uint32_t p = 0; p < parts.node_count; p++)
        for (uint32_t e = parts.adj_offset[p]; e < parts.adj_offset[p + 1]; e++) {
            uint32_t q = parts.adj[e];
            assert_true(q < parts.node_count && q != p);
            if (e > parts.adj_offset[p])
                assert_true(parts.adj[e - 1] < q);
            bool back = false;
            for (uint32_t f = parts.adj_offset[q]; f < parts.adj_offset[q + 1]; f++)
                back |= parts.adj[f] == p;
            assert_true(back);
        }
    free(pon);
    partition_graph_free(&parts);
}

/* ---- normalisation and intervals ------------------------------------------ */

static void test_partition_normalize_per_component(void **state)
{
    (void)state;
    /* Component 0: a triangle with g 10, 20, 30; component 1: a triangle with g
     * all 5 (min == max); vertex 6 is referenced by no face. */
    const float pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 0, 0, 6, 0, 0, 5, 1, 0, 9, 9, 9};
    const uint32_t faces[] = {0, 1, 2, 3, 4, 5};
    mesh_topology_t t = topo_from(pos, 7, faces, 2);
    assert_int_equal(t.component_count, 2);
    const double g[7] = {10, 20, 30, 5, 5, 5, 1e9};
    double gn[7];
    assert_int_equal(partition_normalize(&t, g, gn), 0);
    assert_true(gn[0] == 0.0 && gn[1] == 0.5 && gn[2] == 1.0);
    assert_true(gn[3] == 0.0 && gn[4] == 0.0 && gn[5] == 0.0);
    assert_true(gn[6] == 0.0);

    /* A non-finite value does not stretch the range and maps to 0. */
    const double g2[7] = {10, NAN, 30, 1, 2, INFINITY, 0};
    assert_int_equal(partition_normalize(&t, g2, gn), 0);
    assert_true(gn[0] == 0.0 && gn[1] == 0.0 && gn[2] == 1.0);
    assert_true(gn[3] == 0.0 && gn[4] == 1.0 && gn[5] == 0.0);

    /* In place works. */
    double g3[7] = {10, 20, 30, 5, 5, 5, 7};
    assert_int_equal(partition_normalize(&t, g3, g3), 0);
    assert_true(g3[1] == 0.5 && g3[2] == 1.0 && g3[6] == 0.0);

    mesh_topology_free(&t);

    /* A vertex tied to the triangle only by a degenerate face (3,3,2) shares its
     * topology component but has no edge: geodesic_sums gives it g = 0, which must
     * not become the triangle's minimum. */
    const uint32_t faces2[] = {0, 1, 2, 3, 3, 2};
    t = topo_from(pos, 7, faces2, 2);
    assert_int_equal(t.component_count, 1);
    const double g4[7] = {10, 20, 30, 0, 0, 0, 0};
    assert_int_equal(partition_normalize(&t, g4, gn), 0);
    assert_true(gn[0] == 0.0 && gn[1] == 0.5 && gn[2] == 1.0 && gn[3] == 0.0);

    assert_int_equal(partition_normalize(NULL, g, gn), MT_ERR_INVALID);
    assert_int_equal(partition_normalize(&t, NULL, gn), MT_ERR_INVALID);
    assert_int_equal(partition_normalize(&t, g, NULL), MT_ERR_INVALID);
    mesh_topology_free(&t);
}

static void test_partition_interval_boundaries(void **state)
{
    (void)state;
    for (uint32_t k = 1; k <= 64; k++) {
        assert_int_equal(partition_interval(0.0, k), 0);
        assert_int_equal(partition_interval(1.0, k), k - 1);
        assert_int_equal(partition_interval(nextafter(1.0, 0.0), k), k - 1);
        for (uint32_t m = 1; m < k; m++) {
            double b = (double)m / k;
            if (partition_interval(b, k) != m)
                fail_msg("k=%u: %u/k went to %u", k, m, partition_interval(b, k));
            if (partition_interval(nextafter(b, 0.0), k) != m - 1)
                fail_msg("k=%u: just below %u/k went to %u", k, m,
                         partition_interval(nextafter(b, 0.0), k));
            assert_int_equal(partition_interval((m + 0.5) / k, k), m);
        }
    }
    assert_int_equal(partition_interval(-0.25, 7), 0);
    assert_int_equal(partition_interval(1.5, 7), 6);
    assert_int_equal(partition_interval(NAN, 7), 0);
    assert_int_equal(partition_interval(INFINITY, 7), 6);
    assert_int_equal(partition_interval(0.5, 0), 0);
}

/* ---- nodes and node graph ------------------------------------------------- */

/* Strip of 6 columns: columns 0-1 and 4-5 in interval 0, columns 2-3 in interval
 * 4 (k = 5): two intervals, three connected pieces, three nodes in a path. */
static mesh_topology_t strip6(void)
{
    float pos[3 * 12];
    uint32_t faces[3 * 10];
    strip(6, 0.0f, 0.0f, 0, pos, faces);
    return topo_from(pos, 12, faces, 10);
}

static void strip6_values(double *gn, float *mean, float *area)
{
    for (uint32_t i = 0; i < 6; i++) {
        double g = (i == 2 || i == 3) ? 0.9 : 0.1;
        gn[i] = gn[6 + i] = g;
        float h = i < 2 ? 1.0f : (i < 4 ? -1.0f : 2.0f);
        mean[i] = mean[6 + i] = h;
        area[i] = area[6 + i] = 1.0f;
    }
    /* Inside node 0: vertex 0 weighs 3 with H = 5, the others weigh 1 with H = 1,
     * so Σ aH / Σ a = (15 + 3) / 6 = 3. */
    area[0] = 3.0f;
    mean[0] = 5.0f;
}

static void test_partition_nodes_strip_three_pieces(void **state)
{
    (void)state;
    mesh_topology_t t = strip6();
    double gn[12];
    float mean[12], area[12];
    strip6_values(gn, mean, area);
    partition_graph_t g;
    assert_int_equal(partition_nodes(&t, gn, 5, mean, area, &g), 0);
    assert_int_equal(g.node_count, 3);
    assert_int_equal(g.vertex_count, 12);
    for (uint32_t i = 0; i < 6; i++) {
        uint32_t want = i < 2 ? 0 : (i < 4 ? 1 : 2); /* ordered by lowest vertex */
        assert_int_equal(g.node_of_vertex[i], want);
        assert_int_equal(g.node_of_vertex[6 + i], want);
    }
    const uint32_t off[] = {0, 1, 3, 4}, adj[] = {1, 0, 2, 1};
    assert_memory_equal(g.adj_offset, off, sizeof off);
    assert_memory_equal(g.adj, adj, sizeof adj);
    assert_float_equal(g.curvature[0], 3.0, 1e-12);
    assert_float_equal(g.curvature[1], -1.0, 1e-12);
    assert_float_equal(g.curvature[2], 2.0, 1e-12);
    assert_float_equal(g.area[0], 6.0, 1e-12);
    assert_float_equal(g.area[1], 4.0, 1e-12);

    /* + - +: rule 1 never applies across a sign change, nothing merges. */
    const uint32_t keep[] = {0, 1, 2};
    merge_expect(&g, keep, 3, (const uint32_t[3]){0, 0, 0});
    partition_graph_free(&g);
    partition_graph_free(&g); /* idempotent */

    /* One sign everywhere: the path collapses by rule 1 into one part. */
    for (int v = 0; v < 12; v++)
        mean[v] = 1.0f;
    assert_int_equal(partition_nodes(&t, gn, 5, mean, area, &g), 0);
    const uint32_t one[] = {0, 0, 0};
    merge_expect(&g, one, 1, (const uint32_t[3]){2, 0, 0});
    partition_graph_free(&g);

    /* Without mean and area: curvature 0 everywhere, unit areas. */
    assert_int_equal(partition_nodes(&t, gn, 5, NULL, NULL, &g), 0);
    assert_int_equal(g.node_count, 3);
    assert_true(g.curvature[0] == 0.0 && g.area[0] == 4.0);
    partition_graph_free(&g);
    mesh_topology_free(&t);
}

static void test_partition_nodes_unreferenced_and_degenerate(void **state)
{
    (void)state;
    /* A triangle (0,1,2); vertex 3 only in a degenerate face (3,3,2) so it is in
     * the component but has no edge; vertex 4 unreferenced. */
    const float pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 2, 0, 7, 7, 7};
    const uint32_t faces[] = {0, 1, 2, 3, 3, 2};
    mesh_topology_t t = topo_from(pos, 5, faces, 2);
    double gn[5] = {0, 0, 0, 0, 0};
    float mean[5] = {1, 1, 1, NAN, 1}, area[5] = {1, 1, 1, 0, 1};
    partition_graph_t g;
    assert_int_equal(partition_nodes(&t, gn, 7, mean, area, &g), 0);
    assert_int_equal(g.node_count, 2);
    const uint32_t nov[] = {0, 0, 0, 1, MESH_NONE};
    assert_memory_equal(g.node_of_vertex, nov, sizeof nov);
    assert_int_equal(g.adj_offset[2], 0);
    assert_true(g.curvature[1] == 0.0 && g.area[1] == 0.0); /* NaN weighs nothing */
    partition_graph_free(&g);
    mesh_topology_free(&t);
}

static void test_partition_nodes_rejects_bad_input(void **state)
{
    (void)state;
    mesh_topology_t t = strip6();
    double gn[12] = {0};
    partition_graph_t g;
    memset(&g, 0xAB, sizeof g);
    assert_int_equal(partition_nodes(NULL, gn, 5, NULL, NULL, &g), MT_ERR_INVALID);
    assert_null(g.node_of_vertex); /* zeroed on failure */
    assert_int_equal(partition_nodes(&t, NULL, 5, NULL, NULL, &g), MT_ERR_INVALID);
    assert_int_equal(partition_nodes(&t, gn, 5, NULL, NULL, NULL), MT_ERR_INVALID);
    assert_int_equal(partition_nodes(&t, gn, 0, NULL, NULL, &g), MT_ERR_RANGE);
    assert_int_equal(partition_nodes(&t, gn, PARTITION_K_LIMIT + 1, NULL, NULL, &g),
                     MT_ERR_RANGE);
    assert_int_equal(g.node_count, 0);
    mesh_topology_free(&t);
    partition_graph_free(NULL);
}

/* ---- merge rules on hand-built graphs ------------------------------------- */

/* Thesis figure 3.6: five limbs of three nodes (0-1-2, 5-6-7, 10-9-8, 13-12-11,
 * 16-15-14) on a body of two nodes (3 and 4), one sign. Rule 1 merges 0, 5, 10, 13,
 * 16 into 1, 6, 9, 12, 15 (fig. b), those into 2, 7, 8, 11, 14 (fig. c) and stops
 * at the body (deg >= 3); rule 3 then joins the two body nodes. */
static void test_partition_merge_rule1_chain_figure_3_6(void **state)
{
    (void)state;
    const uint32_t e[] = {0, 1, 1, 2, 2, 3, 5, 6, 6, 7, 7, 3, 3, 4,
                          4, 8, 8, 9, 9, 10, 4, 11, 11, 12, 12, 13, 4, 14, 14, 15, 15, 16};
    double c[17];
    for (int i = 0; i < 17; i++)
        c[i] = 0.5;
    partition_graph_t g = graph_from(17, e, 16, c, NULL, NULL, 0);
    const uint32_t want[17] = {0, 0, 0, 1, 1, 2, 2, 2, 3, 3, 3, 4, 4, 4, 5, 5, 5};
    merge_expect(&g, want, 6, (const uint32_t[3]){10, 0, 1});

    /* A limb whose middle node has the other sign: 0 and 1 stay apart (signs),
     * rule 1 cannot pull 2 into 3 (deg(3) = 3 > 2), but 2 now has two neighbours,
     * so rule 3 joins it to the body (3), which then takes 4. */
    g.curvature[1] = -0.5;
    const uint32_t want2[17] = {0, 1, 2, 2, 2, 3, 3, 3, 4, 4, 4, 5, 5, 5, 6, 6, 6};
    merge_expect(&g, want2, 7, (const uint32_t[3]){8, 0, 2});
    partition_graph_free(&g);
}

static void test_partition_merge_rule1_whole_chain(void **state)
{
    (void)state;
    const uint32_t e[] = {3, 4, 0, 1, 2, 3, 1, 2}; /* path 0-1-2-3-4, listed shuffled */
    const double c[] = {1, 2, 3, 4, 5};
    const double a[] = {1, 1, 1, 1, 1};
    partition_graph_t g = graph_from(5, e, 4, c, a, NULL, 0);
    const uint32_t want[5] = {0, 0, 0, 0, 0};
    merge_expect(&g, want, 1, (const uint32_t[3]){4, 0, 0});
    partition_graph_t parts;
    assert_int_equal(partition_merge(&g, &parts, NULL, NULL), 0);
    assert_float_equal(parts.curvature[0], 3.0, 1e-12);
    assert_float_equal(parts.area[0], 5.0, 1e-12);
    assert_int_equal(parts.adj_offset[1], 0);
    assert_null(parts.node_of_vertex);
    partition_graph_free(&parts);
    partition_graph_free(&g);
}

static void test_partition_merge_curvature_area_weighted(void **state)
{
    (void)state;
    const uint32_t e[] = {0, 1};
    const double c[] = {1.0, 3.0}, a[] = {1.0, 3.0};
    partition_graph_t g = graph_from(2, e, 1, c, a, NULL, 0);
    partition_graph_t parts;
    assert_int_equal(partition_merge(&g, &parts, NULL, NULL), 0);
    assert_int_equal(parts.node_count, 1);
    assert_float_equal(parts.curvature[0], (1.0 + 9.0) / 4.0, 1e-12);
    assert_float_equal(parts.area[0], 4.0, 1e-12);
    partition_graph_free(&parts);

    /* Zero total area: the plain mean of the node curvatures. */
    g.area[0] = g.area[1] = 0.0;
    assert_int_equal(partition_merge(&g, &parts, NULL, NULL), 0);
    assert_float_equal(parts.curvature[0], 2.0, 1e-12);
    partition_graph_free(&parts);
    partition_graph_free(&g);
}

static void test_partition_merge_opposite_signs_do_not_merge(void **state)
{
    (void)state;
    const uint32_t e[] = {0, 1, 1, 2, 2, 3, 3, 4};
    const double c[] = {1, -1, 1, -1, 1};
    partition_graph_t g = graph_from(5, e, 4, c, NULL, NULL, 0);
    const uint32_t want[5] = {0, 1, 2, 3, 4};
    merge_expect(&g, want, 5, (const uint32_t[3]){0, 0, 0});
    partition_graph_free(&g);

    /* Zero is a sign of its own: 0 next to + does not merge, 0 next to 0 does. */
    const double z[] = {0, 1, 0, 0, 1};
    g = graph_from(5, e, 4, z, NULL, NULL, 0);
    const uint32_t wz[5] = {0, 1, 2, 2, 3};
    merge_expect(&g, wz, 4, NULL);
    partition_graph_free(&g);
}

/* Rule 2: a same-sign bridge a-b-c-d between two junctions of the other sign,
 * each junction holding two leaves of its own opposite sign. */
static void test_partition_merge_rule2_bridge(void **state)
{
    (void)state;
    /* 0 = J1 (-), leaves 1, 2 (+); 3..6 bridge (+); 7 = J2 (-), leaves 8, 9 (+). */
    const uint32_t e[] = {0, 1, 0, 2, 0, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7, 8, 7, 9};
    const double c[] = {-1, 1, 1, 1, 1, 1, 1, -1, 1, 1};
    partition_graph_t g = graph_from(10, e, 9, c, NULL, NULL, 0);
    const uint32_t want[10] = {0, 1, 2, 3, 3, 3, 3, 4, 5, 6};
    merge_expect(&g, want, 7, (const uint32_t[3]){0, 3, 0});
    partition_graph_free(&g);
}

/* Rule 3: two adjacent same-sign junctions, each with two leaves of the other
 * sign, merge; the leaves stay. */
static void test_partition_merge_rule3_junctions(void **state)
{
    (void)state;
    const uint32_t e[] = {0, 1, 0, 2, 0, 3, 3, 4, 3, 5};
    const double c[] = {2, -1, -1, 2, -1, -1};
    partition_graph_t g = graph_from(6, e, 5, c, NULL, NULL, 0);
    const uint32_t want[6] = {0, 1, 2, 0, 3, 4};
    merge_expect(&g, want, 5, (const uint32_t[3]){0, 0, 1});
    partition_graph_free(&g);
}

static void test_partition_merge_star(void **state)
{
    (void)state;
    /* A hub with five leaves, one sign: a leaf's neighbour has deg 5 > 2 (no rule
     * 1), the hub's neighbours have deg 1 < 2 (no rule 3): nothing merges. */
    const uint32_t e[] = {0, 1, 0, 2, 0, 3, 0, 4, 0, 5};
    const double c[] = {1, 1, 1, 1, 1, 1};
    partition_graph_t g = graph_from(6, e, 5, c, NULL, NULL, 0);
    const uint32_t want[6] = {0, 1, 2, 3, 4, 5};
    merge_expect(&g, want, 6, (const uint32_t[3]){0, 0, 0});
    partition_graph_free(&g);

    /* A star of two leaves is a path: everything merges by rule 1. */
    g = graph_from(3, e, 2, c, NULL, NULL, 0);
    const uint32_t one[3] = {0, 0, 0};
    merge_expect(&g, one, 1, (const uint32_t[3]){2, 0, 0});
    partition_graph_free(&g);
}

/* One sign, no leaves (a smooth closed surface): rule 3 grows one part from the
 * lowest node, taking the lowest-key neighbour each time, over the whole grid but
 * one node. It can never merge the last two nodes of a component: both then have
 * one neighbour and rule 3 wants two. So the last node reached (the far corner)
 * remains a part of its own. This is the thesis' rules applied faithfully. */
static void test_partition_merge_uniform_sign_grid_leaves_one_remnant(void **state)
{
    (void)state;
    enum { W = 5, N = W * W };
    uint32_t e[2 * 2 * W * (W - 1)], ne = 0;
    double c[N];
    for (uint32_t y = 0; y < W; y++)
        for (uint32_t x = 0; x < W; x++) {
            c[y * W + x] = -0.25;
            if (x + 1 < W)
                e[2 * ne] = y * W + x, e[2 * ne + 1] = y * W + x + 1, ne++;
            if (y + 1 < W)
                e[2 * ne] = y * W + x, e[2 * ne + 1] = (y + 1) * W + x, ne++;
        }
    partition_graph_t g = graph_from(N, e, ne, c, NULL, NULL, 0);
    uint32_t want[N] = {0};
    want[N - 1] = 1;
    merge_expect(&g, want, 2, (const uint32_t[3]){0, 0, N - 2});
    partition_graph_free(&g);
}

/* Known property of applying the rules once each, in order: a same-sign cycle of
 * degree-2 nodes is eaten by rule 2 until the last node has one neighbour; rule 1
 * is not run again, so two parts remain. The lowest keys merge first. */
static void test_partition_merge_uniform_cycle_leaves_two_parts(void **state)
{
    (void)state;
    const uint32_t e[] = {0, 1, 1, 2, 2, 3, 3, 0};
    const double c[] = {1, 1, 1, 1};
    partition_graph_t g = graph_from(4, e, 4, c, NULL, NULL, 0);
    const uint32_t want[4] = {0, 0, 0, 1};
    merge_expect(&g, want, 2, (const uint32_t[3]){0, 2, 0});
    partition_graph_free(&g);
}

/* A same-sign triangle: node 0 has two qualifying neighbours; the lower id wins
 * and the third node is left with one neighbour. */
static void test_partition_merge_tie_lowest_id(void **state)
{
    (void)state;
    const uint32_t e[] = {0, 2, 0, 1, 1, 2};
    const double c[] = {1, 1, 1};
    partition_graph_t g = graph_from(3, e, 3, c, NULL, NULL, 0);
    const uint32_t want[3] = {0, 0, 1};
    merge_expect(&g, want, 2, (const uint32_t[3]){0, 1, 0});
    partition_graph_free(&g);

    /* With vertices, the key is the lowest vertex: node 2 owns vertex 0, so node 2
     * goes first and takes node 0 (vertex 1) rather than node 1 (vertex 2). */
    const uint32_t nov[] = {2, 0, 1};
    g = graph_from(3, e, 3, c, NULL, nov, 3);
    const uint32_t want2[3] = {0, 1, 0};
    merge_expect(&g, want2, 2, NULL);
    partition_graph_free(&g);
}

static uint32_t lcg(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return *s >> 8;
}

/* The same graph with its nodes renumbered (and edges listed in another order
 * and direction) gives the same part per vertex, parts numbered by lowest vertex. */
static void test_partition_merge_permutation_invariant(void **state)
{
    (void)state;
    enum { W = 7, G = W * W, L = 12, N = G + L };
    for (uint32_t seed = 1; seed <= 20; seed++) {
        uint32_t s = seed, e[2 * (2 * W * (W - 1) + L)], ne = 0;
        double c[N], a[N];
        uint32_t nov[N];
        for (uint32_t y = 0; y < W; y++)
            for (uint32_t x = 0; x < W; x++) {
                if (x + 1 < W)
                    e[2 * ne] = y * W + x, e[2 * ne + 1] = y * W + x + 1, ne++;
                if (y + 1 < W && lcg(&s) % 4)
                    e[2 * ne] = y * W + x, e[2 * ne + 1] = (y + 1) * W + x, ne++;
            }
        for (uint32_t l = 0; l < L; l++)
            e[2 * ne] = G + l, e[2 * ne + 1] = lcg(&s) % G, ne++;
        for (uint32_t i = 0; i < N; i++) {
            int sign = (int)(lcg(&s) % 3) - 1;
            c[i] = sign * (0.5 + (lcg(&s) % 100) / 100.0);
            a[i] = 0.1 + (lcg(&s) % 50) / 10.0;
            nov[i] = i; /* node i owns vertex i */
        }
        partition_graph_t g = graph_from(N, e, ne, c, a, nov, N);

        /* Renumber: node i becomes perm[i]; vertex v now belongs to perm[v]. */
        uint32_t perm[N], e2[sizeof e / sizeof e[0]], nov2[N];
        double c2[N], a2[N];
        for (uint32_t i = 0; i < N; i++)
            perm[i] = i;
        for (uint32_t i = N - 1; i > 0; i--) {
            uint32_t j = lcg(&s) % (i + 1), t = perm[i];
            perm[i] = perm[j], perm[j] = t;
        }
        for (uint32_t i = 0; i < N; i++) {
            c2[perm[i]] = c[i];
            a2[perm[i]] = a[i];
            nov2[i] = perm[i];
        }
        for (uint32_t k = 0; k < ne; k++) {
            uint32_t from = perm[e[2 * k]], to = perm[e[2 * k + 1]];
            bool flip = lcg(&s) & 1;
            e2[2 * k] = flip ? to : from, e2[2 * k + 1] = flip ? from : to;
        }
        for (uint32_t k = ne - 1; k > 0; k--) { /* and listed in another order */
            uint32_t j = lcg(&s) % (k + 1), t0 = e2[2 * k], t1 = e2[2 * k + 1];
            e2[2 * k] = e2[2 * j], e2[2 * k + 1] = e2[2 * j + 1];
            e2[2 * j] = t0, e2[2 * j + 1] = t1;
        }
        partition_graph_t g2 = graph_from(N, e2, ne, c2, a2, nov2, N);

        partition_graph_t p1, p2;
        uint32_t m1[3], m2[3];
        assert_int_equal(partition_merge(&g, &p1, NULL, m1), 0);
        assert_int_equal(partition_merge(&g2, &p2, NULL, m2), 0);
        assert_int_equal(p1.node_count, p2.node_count);
        assert_memory_equal(m1, m2, sizeof m1);
        assert_memory_equal(p1.node_of_vertex, p2.node_of_vertex, sizeof(uint32_t) * N);
        assert_memory_equal(p1.adj_offset, p2.adj_offset,
                            sizeof(uint32_t) * (p1.node_count + 1));
        assert_memory_equal(p1.adj, p2.adj, sizeof(uint32_t) * p1.adj_offset[p1.node_count]);
        assert_memory_equal(p1.curvature, p2.curvature, sizeof(double) * p1.node_count);
        assert_memory_equal(p1.area, p2.area, sizeof(double) * p1.node_count);
        /* Parts are numbered by lowest vertex: first occurrences ascend. */
        uint32_t next = 0;
        for (uint32_t v = 0; v < N; v++) {
            assert_true(p1.node_of_vertex[v] <= next);
            if (p1.node_of_vertex[v] == next)
                next++;
        }
        /* Parts hold same-sign nodes only (merges never mix signs). */
        for (uint32_t v = 0; v < N; v++) {
            int sv = (c[v] > 0) - (c[v] < 0);
            double pc = p1.curvature[p1.node_of_vertex[v]];
            assert_int_equal(sv, (pc > 0) - (pc < 0));
        }
        partition_graph_free(&p1);
        partition_graph_free(&p2);
        partition_graph_free(&g);
        partition_graph_free(&g2);
    }
}

static void test_partition_merge_rejects_bad_graph(void **state)
{
    (void)state;
    const uint32_t e[] = {0, 1, 1, 2};
    const double c[] = {1, 1, 1};
    partition_graph_t g = graph_from(3, e, 2, c, NULL, NULL, 0), parts;
    memset(&parts, 0xAB, sizeof parts);
    assert_int_equal(partition_merge(NULL, &parts, NULL, NULL), MT_ERR_INVALID);
    assert_null(parts.adj);
    assert_int_equal(partition_merge(&g, NULL, NULL, NULL), MT_ERR_INVALID);

    g.adj[1] = 3; /* out of range */
    assert_int_equal(partition_merge(&g, &parts, NULL, NULL), MT_ERR_INVALID);
    g.adj[1] = 2;
    g.adj_offset[1] = 2, g.adj_offset[2] = 1; /* not monotone */
    assert_int_equal(partition_merge(&g, &parts, NULL, NULL), MT_ERR_INVALID);
    g.adj_offset[1] = 1, g.adj_offset[2] = 2;
    g.curvature[2] = NAN;
    assert_int_equal(partition_merge(&g, &parts, NULL, NULL), MT_ERR_INVALID);
    g.curvature[2] = 1;
    g.area = malloc(sizeof(double) * 3);
    g.area[0] = 1, g.area[1] = -1, g.area[2] = 1;
    assert_int_equal(partition_merge(&g, &parts, NULL, NULL), MT_ERR_INVALID);
    g.area[1] = INFINITY;
    assert_int_equal(partition_merge(&g, &parts, NULL, NULL), MT_ERR_INVALID);
    g.area[1] = 1;
    g.vertex_count = 2;
    g.node_of_vertex = malloc(sizeof(uint32_t) * 2);
    g.node_of_vertex[0] = 0, g.node_of_vertex[1] = 3;
    assert_int_equal(partition_merge(&g, &parts, NULL, NULL), MT_ERR_INVALID);
    g.node_of_vertex[1] = MESH_NONE;
    free(g.curvature);
    g.curvature = NULL;
    assert_int_equal(partition_merge(&g, &parts, NULL, NULL), MT_ERR_INVALID);
    assert_int_equal(parts.node_count, 0);
    partition_graph_free(&g);

    /* An empty graph is fine: no parts. */
    partition_graph_t empty;
    memset(&empty, 0, sizeof empty);
    assert_int_equal(partition_merge(&empty, &parts, NULL, NULL), 0);
    assert_int_equal(parts.node_count, 0);
    partition_graph_free(&parts);
}

/* Self-loops and edges listed in both directions (or twice) count once. */
static void test_partition_merge_tolerates_duplicates(void **state)
{
    (void)state;
    const uint32_t e[] = {0, 0, 0, 1, 1, 0, 0, 1, 1, 2, 2, 2};
    const double c[] = {1, -1, 1};
    partition_graph_t g = graph_from(3, e, 6, c, NULL, NULL, 0), parts;
    assert_int_equal(partition_merge(&g, &parts, NULL, NULL), 0);
    assert_int_equal(parts.node_count, 3);
    const uint32_t off[] = {0, 1, 3, 4}, adj[] = {1, 0, 2, 1};
    assert_memory_equal(parts.adj_offset, off, sizeof off);
    assert_memory_equal(parts.adj, adj, sizeof adj);
    partition_graph_free(&parts);
    partition_graph_free(&g);
}

/* ---- whole pipeline on meshes --------------------------------------------- */

static void test_partition_compute_strip_adjacency(void **state)
{
    (void)state;
    mesh_topology_t t = strip6();
    double gn[12];
    float mean[12], area[12];
    strip6_values(gn, mean, area);
    partition_result_t r;
    assert_int_equal(partition_compute(&t, gn, mean, area, 5, &r), 0);
    assert_int_equal(r.k, 5);
    assert_int_equal(r.node_count, 3);
    assert_int_equal(r.part_count, 3);
    assert_int_equal(r.vertex_count, 12);
    assert_int_equal(r.adjacency_count, 2);
    const uint32_t pairs[] = {0, 1, 1, 2};
    assert_memory_equal(r.adjacency, pairs, sizeof pairs);
    assert_int_equal(r.part_of_vertex[0], 0);
    assert_int_equal(r.part_of_vertex[9], 1);
    assert_int_equal(r.part_of_vertex[11], 2);
    assert_float_equal(r.part_curvature[0], 3.0, 1e-12);
    assert_float_equal(r.part_area[1], 4.0, 1e-12);
    partition_result_free(&r);
    partition_result_free(&r);
    partition_result_free(NULL);
    mesh_topology_free(&t);
}

/* Two strips (two components) with the same g pattern and one sign: each
 * collapses to one part, and no part spans both. Constant g: one part each. */
static void test_partition_compute_components_separate(void **state)
{
    (void)state;
    float pos[3 * 24];
    uint32_t faces[3 * 20];
    strip(6, 0.0f, 0.0f, 0, pos, faces);
    strip(6, 0.0f, 5.0f, 12, pos + 36, faces + 30);
    mesh_topology_t t = topo_from(pos, 24, faces, 20);
    assert_int_equal(t.component_count, 2);
    double g[24];
    float mean[24];
    for (uint32_t v = 0; v < 24; v++) {
        uint32_t col = v % 6;
        g[v] = (v < 12 ? 100.0 : 1.0) * (col == 2 || col == 3 ? 0.9 : 0.1);
        mean[v] = (col < 2) ? 1.0f : (col < 4 ? -1.0f : 1.0f);
    }
    for (uint32_t k = PARTITION_K_MIN; k <= PARTITION_K_MAX; k++) {
        partition_result_t r;
        assert_int_equal(partition_compute(&t, g, mean, NULL, k, &r), 0);
        assert_int_equal(r.part_count, 6); /* + - + on each strip */
        for (uint32_t v = 0; v < 24; v++)
            for (uint32_t u = 0; u < 24; u++)
                if (r.part_of_vertex[v] == r.part_of_vertex[u])
                    assert_int_equal(t.component[v], t.component[u]);
        for (uint32_t p = 0; p < r.adjacency_count; p++) {
            uint32_t a = r.adjacency[2 * p], b = r.adjacency[2 * p + 1];
            assert_true(a < b);
            assert_true((a < 3) == (b < 3)); /* parts 0-2 are strip 1, 3-5 strip 2 */
        }
        partition_result_free(&r);
    }

    for (uint32_t v = 0; v < 24; v++)
        g[v] = 42.0;
    partition_result_t r;
    assert_int_equal(partition_compute(&t, g, mean, NULL, 7, &r), 0);
    assert_int_equal(r.node_count, 2);
    assert_int_equal(r.part_count, 2);
    assert_int_equal(r.adjacency_count, 0);
    for (uint32_t v = 0; v < 24; v++)
        assert_int_equal(r.part_of_vertex[v], v < 12 ? 0 : 1);
    partition_result_free(&r);
    mesh_topology_free(&t);
}

/* A closed sphere of one curvature sign with g = height: the intervals are caps
 * and rings, the node graph is a path, rule 1 collapses it into one part. */
static void test_partition_compute_sphere_one_sign_one_part(void **state)
{
    (void)state;
    float *pos;
    mesh_topology_t t = uv_sphere(24, 32, &pos);
    assert_true(mesh_topology_closed(&t));
    uint32_t n = t.welded_count;
    double *g = malloc(sizeof(double) * n);
    float *mean = malloc(sizeof(float) * n);
    for (uint32_t v = 0; v < n; v++) {
        g[v] = pos[3 * t.welded_rep[v] + 2];
        mean[v] = 1.0f;
    }
    partition_result_t all[PARTITION_K_COUNT];
    assert_int_equal(partition_compute_all(&t, g, mean, NULL, all), 0);
    for (uint32_t i = 0; i < PARTITION_K_COUNT; i++) {
        assert_int_equal(all[i].k, PARTITION_K_MIN + i);
        assert_int_equal(all[i].node_count, all[i].k); /* one band per interval */
        assert_int_equal(all[i].part_count, 1);
        assert_int_equal(all[i].rule_merges[0], all[i].k - 1);
        partition_result_free(&all[i]);
    }

    /* Alternating signs per band: nothing merges, one part per band. */
    for (uint32_t v = 0; v < n; v++)
        mean[v] = partition_interval((g[v] + 1.0) / 2.0, 7) % 2 ? -1.0f : 1.0f;
    partition_result_t r;
    assert_int_equal(partition_compute(&t, g, mean, NULL, 7, &r), 0);
    assert_int_equal(r.part_count, 7);
    assert_int_equal(r.adjacency_count, 6);
    partition_result_free(&r);
    free(g);
    free(mean);
    free(pos);
    mesh_topology_free(&t);
}

/* Two runs, and partition_compute vs partition_compute_all, agree bit for bit on a
 * mesh with irregular g and mixed signs. */
static void test_partition_compute_deterministic(void **state)
{
    (void)state;
    float *pos;
    mesh_topology_t t = uv_sphere(30, 40, &pos);
    uint32_t n = t.welded_count, s = 7;
    double *g = malloc(sizeof(double) * n);
    float *mean = malloc(sizeof(float) * n), *area = malloc(sizeof(float) * n);
    for (uint32_t v = 0; v < n; v++) {
        const float *p = pos + 3 * t.welded_rep[v];
        g[v] = p[0] + 0.6 * sin(5.0 * p[1]) + 0.3 * cos(7.0 * p[2]);
        mean[v] = (float)(sin(4.0 * p[0]) * cos(3.0 * p[2]));
        area[v] = 0.5f + (float)(lcg(&s) % 100) / 100.0f;
    }
    partition_result_t a[PARTITION_K_COUNT], b[PARTITION_K_COUNT];
    assert_int_equal(partition_compute_all(&t, g, mean, area, a), 0);
    assert_int_equal(partition_compute_all(&t, g, mean, area, b), 0);
    for (uint32_t i = 0; i < PARTITION_K_COUNT; i++) {
        partition_result_t c;
        assert_int_equal(partition_compute(&t, g, mean, area, PARTITION_K_MIN + i, &c), 0);
        const partition_result_t *x[2] = {&b[i], &c};
        assert_true(a[i].node_count >= a[i].part_count);
        assert_true(a[i].part_count >= 1);
        for (int j = 0; j < 2; j++) {
            assert_int_equal(a[i].part_count, x[j]->part_count);
            assert_int_equal(a[i].adjacency_count, x[j]->adjacency_count);
            assert_memory_equal(a[i].part_of_vertex, x[j]->part_of_vertex, sizeof(uint32_t) * n);
            assert_memory_equal(a[i].adjacency, x[j]->adjacency,
                                sizeof(uint32_t) * 2 * a[i].adjacency_count);
            assert_memory_equal(a[i].part_curvature, x[j]->part_curvature,
                                sizeof(double) * a[i].part_count);
            assert_memory_equal(a[i].rule_merges, x[j]->rule_merges, sizeof a[i].rule_merges);
        }
        /* Every part is reached, numbered by lowest vertex. */
        uint32_t next = 0;
        for (uint32_t v = 0; v < n; v++) {
            assert_true(a[i].part_of_vertex[v] <= next);
            if (a[i].part_of_vertex[v] == next)
                next++;
        }
        assert_int_equal(next, a[i].part_count);
        partition_result_free(&c);
        partition_result_free(&a[i]);
        partition_result_free(&b[i]);
    }
    free(g);
    free(mean);
    free(area);
    free(pos);
    mesh_topology_free(&t);
}

static void test_partition_compute_rejects_bad_input(void **state)
{
    (void)state;
    mesh_topology_t t = strip6();
    double g[12] = {0};
    partition_result_t r, all[PARTITION_K_COUNT];
    memset(&r, 0xAB, sizeof r);
    assert_int_equal(partition_compute(NULL, g, NULL, NULL, 7, &r), MT_ERR_INVALID);
    assert_null(r.part_of_vertex);
    assert_int_equal(partition_compute(&t, NULL, NULL, NULL, 7, &r), MT_ERR_INVALID);
    assert_int_equal(partition_compute(&t, g, NULL, NULL, 7, NULL), MT_ERR_INVALID);
    assert_int_equal(partition_compute(&t, g, NULL, NULL, 0, &r), MT_ERR_RANGE);
    assert_int_equal(partition_compute_all(NULL, g, NULL, NULL, all), MT_ERR_INVALID);
    assert_int_equal(partition_compute_all(&t, NULL, NULL, NULL, all), MT_ERR_INVALID);
    assert_int_equal(partition_compute_all(&t, g, NULL, NULL, NULL), MT_ERR_INVALID);

    /* An empty topology gives no parts. */
    mesh_topology_t empty;
    memset(&empty, 0, sizeof empty);
    assert_int_equal(partition_compute(&empty, g, NULL, NULL, 7, &r), 0);
    assert_int_equal(r.part_count, 0);
    partition_result_free(&r);
    mesh_topology_free(&t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_partition_normalize_per_component),
        cmocka_unit_test(test_partition_interval_boundaries),
        cmocka_unit_test(test_partition_nodes_strip_three_pieces),
        cmocka_unit_test(test_partition_nodes_unreferenced_and_degenerate),
        cmocka_unit_test(test_partition_nodes_rejects_bad_input),
        cmocka_unit_test(test_partition_merge_rule1_chain_figure_3_6),
        cmocka_unit_test(test_partition_merge_rule1_whole_chain),
        cmocka_unit_test(test_partition_merge_curvature_area_weighted),
        cmocka_unit_test(test_partition_merge_opposite_signs_do_not_merge),
        cmocka_unit_test(test_partition_merge_rule2_bridge),
        cmocka_unit_test(test_partition_merge_rule3_junctions),
        cmocka_unit_test(test_partition_merge_star),
        cmocka_unit_test(test_partition_merge_uniform_sign_grid_leaves_one_remnant),
        cmocka_unit_test(test_partition_merge_uniform_cycle_leaves_two_parts),
        cmocka_unit_test(test_partition_merge_tie_lowest_id),
        cmocka_unit_test(test_partition_merge_permutation_invariant),
        cmocka_unit_test(test_partition_merge_rejects_bad_graph),
        cmocka_unit_test(test_partition_merge_tolerates_duplicates),
        cmocka_unit_test(test_partition_compute_strip_adjacency),
        cmocka_unit_test(test_partition_compute_components_separate),
        cmocka_unit_test(test_partition_compute_sphere_one_sign_one_part),
        cmocka_unit_test(test_partition_compute_deterministic),
        cmocka_unit_test(test_partition_compute_rejects_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
