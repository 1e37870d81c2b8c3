/* dijkstra_run against closed forms: path and grid distances, sources, radius/count/below bounds, ties at a cut, reuse, errors. */
#include "helpers.h"

#include "core/error.h"
#include "mesh/dijkstra.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- fixtures ------------------------------------------------------------ */

/* A CSR graph built from an undirected edge list, positions owned by the test. */
typedef struct graph_fixture {
    uint32_t n;
    uint32_t *offset, *adj;
    double *len;
    float *pos;
} graph_fixture_t;

static void graph_build(graph_fixture_t *f, uint32_t n, const float *pos, const uint32_t *edges,
                        uint32_t edge_count)
{
    f->n = n;
    f->offset = calloc(n + 1, sizeof(uint32_t));
    f->adj = malloc(sizeof(uint32_t) * 2 * edge_count + 1);
    f->len = malloc(sizeof(double) * 2 * edge_count + 1);
    f->pos = malloc(sizeof(float) * 3 * n);
    assert_non_null(f->offset);
    assert_non_null(f->adj);
    assert_non_null(f->len);
    assert_non_null(f->pos);
    memcpy(f->pos, pos, sizeof(float) * 3 * n);
    for (uint32_t e = 0; e < edge_count; e++) {
        f->offset[edges[2 * e] + 1]++;
        f->offset[edges[2 * e + 1] + 1]++;
    }
    for (uint32_t v = 0; v < n; v++)
        f->offset[v + 1] += f->offset[v];
    uint32_t *fill = calloc(n, sizeof(uint32_t));
    assert_non_null(fill);
    for (uint32_t e = 0; e < edge_count; e++)
        for (int k = 0; k < 2; k++) {
            uint32_t u = edges[2 * e + k], v = edges[2 * e + 1 - k];
            uint32_t at = f->offset[u] + fill[u]++;
            f->adj[at] = v;
            f->len[at] = dijkstra_length(pos + 3 * u, pos + 3 * v);
        }
    free(fill);
}

static void graph_free(graph_fixture_t *f)
{
    free(f->offset);
    free(f->adj);
    free(f->len);
    free(f->pos);
}

static dijkstra_graph_t view(const graph_fixture_t *f, bool precomputed)
{
    return (dijkstra_graph_t){.n = f->n,
                              .offset = f->offset,
                              .adj = f->adj,
                              .len = precomputed ? f->len : NULL,
                              .positions = f->pos};
}

/* The invariant callers rely on: dist is finite exactly at the settled
 * vertices, each settled once, in non-decreasing distance. */
static void assert_result_consistent(const dijkstra_t *ws, uint32_t n)
{
    uint32_t finite = 0;
    for (uint32_t v = 0; v < n; v++)
        finite += isfinite(ws->dist[v]);
    assert_int_equal(finite, ws->settled_count);
    for (uint32_t i = 0; i < ws->settled_count; i++) {
        assert_true(isfinite(ws->dist[ws->settled[i]]));
        if (i)
            assert_true(ws->dist[ws->settled[i - 1]] <= ws->dist[ws->settled[i]]);
    }
}

/* (k+1)×(k+1) grid with spacing 1, each cell split by its (i,j)-(i+1,j+1)
 * diagonal; vertex (i,j) is j*(k+1)+i. */
static void grid_graph(graph_fixture_t *f, uint32_t k)
{
    uint32_t w = k + 1, n = w * w, ne = 0;
    float *pos = malloc(sizeof(float) * 3 * n);
    uint32_t *edges = malloc(sizeof(uint32_t) * 2 * 3 * n);
    assert_non_null(pos);
    assert_non_null(edges);
    for (uint32_t j = 0; j < w; j++)
        for (uint32_t i = 0; i < w; i++) {
            uint32_t v = j * w + i;
            pos[3 * v] = (float)i, pos[3 * v + 1] = (float)j, pos[3 * v + 2] = 0.0f;
            if (i < k)
                edges[2 * ne] = v, edges[2 * ne + 1] = v + 1, ne++;
            if (j < k)
                edges[2 * ne] = v, edges[2 * ne + 1] = v + w, ne++;
            if (i < k && j < k)
                edges[2 * ne] = v, edges[2 * ne + 1] = v + w + 1, ne++;
        }
    graph_build(f, n, pos, edges, ne);
    free(pos);
    free(edges);
}

/* ---- distances ------------------------------------------------------------ */

static void test_dijkstra_path_distances_are_cumulative(void **state)
{
    (void)state;
    /* 0 - 1 - 2 - 3 - 4 on the x axis at 0, 1, 3, 6, 10; listed out of order. */
    const float pos[] = {0, 0, 0, 1, 0, 0, 3, 0, 0, 6, 0, 0, 10, 0, 0};
    const uint32_t edges[] = {3, 4, 0, 1, 2, 3, 1, 2};
    graph_fixture_t f;
    graph_build(&f, 5, pos, edges, 4);
    dijkstra_t ws = {0};
    dijkstra_graph_t g = view(&f, true);
    uint32_t src = 0;
    assert_int_equal(dijkstra_run(&ws, &g, &src, 1, NULL), 0);
    assert_int_equal(ws.settled_count, 5);
    const double want[] = {0, 1, 3, 6, 10};
    for (uint32_t v = 0; v < 5; v++) {
        assert_true(ws.dist[v] == want[v]);
        assert_int_equal(ws.settled[v], v); /* settle order = distance order here */
    }
    src = 4;
    assert_int_equal(dijkstra_run(&ws, &g, &src, 1, NULL), 0);
    for (uint32_t v = 0; v < 5; v++)
        assert_true(ws.dist[v] == 10.0 - want[v]);
    assert_result_consistent(&ws, 5);
    dijkstra_free(&ws);
    graph_free(&f);
}

/* On the diagonal-split grid a shortest path takes min(i,j) diagonals and
 * |i - j| axis steps: d = min(i,j) √2 + |i - j|. Lengths from positions and
 * precomputed lengths give the same bits. */
static void test_dijkstra_grid_distances_closed_form(void **state)
{
    (void)state;
    const uint32_t k = 12, w = k + 1;
    graph_fixture_t f;
    grid_graph(&f, k);
    dijkstra_t a = {0}, b = {0};
    dijkstra_graph_t ga = view(&f, true), gb = view(&f, false);
    uint32_t src = 0;
    assert_int_equal(dijkstra_run(&a, &ga, &src, 1, NULL), 0);
    assert_int_equal(dijkstra_run(&b, &gb, &src, 1, NULL), 0);
    assert_int_equal(a.settled_count, w * w);
    for (uint32_t j = 0; j < w; j++)
        for (uint32_t i = 0; i < w; i++) {
            uint32_t v = j * w + i, lo = i < j ? i : j, hi = i < j ? j : i;
            assert_float_equal(a.dist[v], lo * sqrt(2.0) + (hi - lo), 1e-12);
            assert_memory_equal(&a.dist[v], &b.dist[v], sizeof(double));
        }
    assert_result_consistent(&a, w * w);
    dijkstra_free(&a);
    dijkstra_free(&b);
    graph_free(&f);
}

static void test_dijkstra_several_sources_take_the_nearest(void **state)
{
    (void)state;
    const uint32_t k = 10, w = k + 1;
    graph_fixture_t f;
    grid_graph(&f, k);
    dijkstra_t ws = {0};
    dijkstra_graph_t g = view(&f, true);
    /* Opposite corners (0,0) and (k,k); a repeated source changes nothing. */
    uint32_t src[] = {0, w * w - 1, 0};
    assert_int_equal(dijkstra_run(&ws, &g, src, 3, NULL), 0);
    assert_int_equal(ws.settled_count, w * w);
    for (uint32_t j = 0; j < w; j++)
        for (uint32_t i = 0; i < w; i++) {
            uint32_t lo0 = i < j ? i : j, hi0 = i < j ? j : i;
            uint32_t i1 = k - i, j1 = k - j, lo1 = i1 < j1 ? i1 : j1, hi1 = i1 < j1 ? j1 : i1;
            double d0 = lo0 * sqrt(2.0) + (hi0 - lo0), d1 = lo1 * sqrt(2.0) + (hi1 - lo1);
            assert_float_equal(ws.dist[j * w + i], fmin(d0, d1), 1e-12);
        }
    dijkstra_free(&ws);
    graph_free(&f);
}

/* ---- bounds ----------------------------------------------------------------- */

static void test_dijkstra_radius_settles_the_ball_only(void **state)
{
    (void)state;
    const uint32_t k = 12, w = k + 1;
    graph_fixture_t f;
    grid_graph(&f, k);
    dijkstra_t ws = {0};
    dijkstra_graph_t g = view(&f, false);
    uint32_t src = 6 * w + 6;
    dijkstra_bounds_t b = {.radius = 3.5};
    assert_int_equal(dijkstra_run(&ws, &g, &src, 1, &b), 0);
    uint32_t inside = 0;
    for (uint32_t v = 0; v < w * w; v++) {
        /* Distances from the centre, by the closed form (both quadrant kinds). */
        int di = (int)(v % w) - 6, dj = (int)(v / w) - 6;
        uint32_t ai = (uint32_t)abs(di), aj = (uint32_t)abs(dj);
        double d = (di >= 0) == (dj >= 0) ? fmin(ai, aj) * sqrt(2.0) + fabs((double)ai - aj)
                                          : (double)(ai + aj);
        if (d <= 3.5) {
            inside++;
            assert_float_equal(ws.dist[v], d, 1e-12);
        } else {
            assert_true(ws.dist[v] == INFINITY);
        }
    }
    assert_int_equal(ws.settled_count, inside);
    assert_result_consistent(&ws, w * w);
    assert_false(dijkstra_covers_components(&ws, &g));
    assert_int_equal(dijkstra_run(&ws, &g, &src, 1, NULL), 0);
    assert_true(dijkstra_covers_components(&ws, &g));
    /* Radius 0: the sources alone. */
    b.radius = 0.0;
    assert_int_equal(dijkstra_run(&ws, &g, &src, 1, &b), 0);
    assert_int_equal(ws.settled_count, 1);
    assert_int_equal(ws.settled[0], src);
    assert_result_consistent(&ws, w * w);
    dijkstra_free(&ws);
    graph_free(&f);
}

/* A star: centre 0 and six neighbours at distance exactly 1 (±x, ±y, ±z),
 * listed in scrambled order. A search cut at 4 keeps the centre and the
 * three lowest ids of the tie, whatever order the queue met them in. */
static void test_dijkstra_count_cut_keeps_lowest_ids_of_a_tie(void **state)
{
    (void)state;
    const float pos[] = {0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1};
    const uint32_t edges[] = {0, 6, 0, 4, 0, 2, 0, 5, 0, 1, 0, 3};
    graph_fixture_t f;
    graph_build(&f, 7, pos, edges, 6);
    dijkstra_t ws = {0};
    dijkstra_graph_t g = view(&f, true);
    uint32_t src = 0;
    dijkstra_bounds_t b = {.radius = INFINITY, .max_settled = 4};
    assert_int_equal(dijkstra_run(&ws, &g, &src, 1, &b), 0);
    assert_int_equal(ws.settled_count, 4);
    assert_int_equal(ws.settled[0], 0);
    for (uint32_t i = 1; i < 4; i++)
        assert_int_equal(ws.settled[i], i);
    for (uint32_t v = 4; v < 7; v++)
        assert_true(ws.dist[v] == INFINITY);
    assert_result_consistent(&ws, 7);
    /* On the grid, the count cut is the count-nearest set. From the corner,
     * the 18 nearest end at 3√2 and the next two tie at 3 + √2. */
    graph_fixture_t grid;
    grid_graph(&grid, 8);
    dijkstra_graph_t gg = view(&grid, false);
    b.max_settled = 19;
    assert_int_equal(dijkstra_run(&ws, &gg, &src, 1, &b), 0);
    assert_int_equal(ws.settled_count, 19);
    assert_result_consistent(&ws, grid.n);
    double cut = ws.dist[ws.settled[18]];
    assert_float_equal(cut, 3.0 + sqrt(2.0), 1e-12);
    dijkstra_t full = {0};
    assert_int_equal(dijkstra_run(&full, &gg, &src, 1, NULL), 0);
    /* Everything nearer than the cut is in; of the vertices at the cut
     * distance, the lowest ids are. */
    uint32_t closer = 0, last_in = 0, first_out = UINT32_MAX;
    for (uint32_t v = 0; v < grid.n; v++) {
        closer += full.dist[v] < cut;
        if (full.dist[v] < cut)
            assert_true(isfinite(ws.dist[v]));
        if (isfinite(ws.dist[v]))
            assert_true(ws.dist[v] == full.dist[v]);
        if (full.dist[v] == cut && isfinite(ws.dist[v]))
            last_in = v;
        if (full.dist[v] == cut && !isfinite(ws.dist[v]) && first_out == UINT32_MAX)
            first_out = v;
    }
    assert_int_equal(closer, 18);
    assert_true(first_out != UINT32_MAX); /* the cut does split a tie here */
    assert_true(last_in < first_out);
    dijkstra_free(&full);
    dijkstra_free(&ws);
    graph_free(&grid);
    graph_free(&f);
}

/* `below` masks vertices (0) or prunes to improvements: with the middle
 * column of a path blocked the far end is unreachable. */
static void test_dijkstra_below_masks_and_prunes(void **state)
{
    (void)state;
    const float pos[] = {0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0, 0};
    const uint32_t edges[] = {0, 1, 1, 2, 2, 3};
    graph_fixture_t f;
    graph_build(&f, 4, pos, edges, 3);
    dijkstra_t ws = {0};
    dijkstra_graph_t g = view(&f, true);
    double below[4] = {INFINITY, INFINITY, 0.0, INFINITY};
    dijkstra_bounds_t b = {.radius = INFINITY, .below = below};
    uint32_t src = 0;
    assert_int_equal(dijkstra_run(&ws, &g, &src, 1, &b), 0);
    assert_int_equal(ws.settled_count, 2);
    assert_true(ws.dist[2] == INFINITY && ws.dist[3] == INFINITY);
    /* Farthest-point pruning: an earlier source at 3 has claimed 2 (at 1)
     * and 3 (at 0); from 0 only 0 and 1 improve. */
    double mindist[4] = {3, 2, 1, 0};
    b.below = mindist;
    assert_int_equal(dijkstra_run(&ws, &g, &src, 1, &b), 0);
    assert_int_equal(ws.settled_count, 2);
    assert_true(ws.dist[0] == 0.0 && ws.dist[1] == 1.0);
    /* A source that does not improve on its bound is not settled at all. */
    src = 3;
    assert_int_equal(dijkstra_run(&ws, &g, &src, 1, &b), 0);
    assert_int_equal(ws.settled_count, 0);
    assert_result_consistent(&ws, 4);
    dijkstra_free(&ws);
    graph_free(&f);
}

/* ---- workspace and errors ---------------------------------------------------- */

/* One workspace serves graphs of different sizes; a cut search leaves no
 * stray distance behind, and runs within the reservation do not grow it. */
static void test_dijkstra_workspace_reuse_is_clean(void **state)
{
    (void)state;
    graph_fixture_t big, small;
    grid_graph(&big, 20);
    grid_graph(&small, 3);
    dijkstra_t ws = {0};
    assert_int_equal(dijkstra_reserve(&ws, big.n, (size_t)big.offset[big.n] + 1), 0);
    size_t cap = ws.heap_cap;
    double *dist = ws.dist;
    dijkstra_graph_t gb = view(&big, true), gs = view(&small, false);
    uint32_t src = big.n / 2;
    dijkstra_bounds_t b = {.radius = INFINITY, .max_settled = 37};
    for (int round = 0; round < 3; round++) {
        assert_int_equal(dijkstra_run(&ws, &gb, &src, 1, &b), 0);
        assert_int_equal(ws.settled_count, 37);
        assert_result_consistent(&ws, big.n);
        uint32_t s0 = 0;
        assert_int_equal(dijkstra_run(&ws, &gs, &s0, 1, NULL), 0);
        assert_int_equal(ws.settled_count, small.n);
        assert_result_consistent(&ws, big.n); /* nothing of the big search is left */
        assert_int_equal(dijkstra_run(&ws, &gb, &src, 1, NULL), 0);
        assert_int_equal(ws.settled_count, big.n);
    }
    assert_int_equal(ws.heap_cap, cap);
    assert_ptr_equal(ws.dist, dist);
    dijkstra_free(&ws);
    assert_null(ws.dist);
    dijkstra_free(NULL);
    graph_free(&big);
    graph_free(&small);
}

static void test_dijkstra_nan_edges_are_not_traversed(void **state)
{
    (void)state;
    const float pos[] = {0, 0, 0, NAN, 0, 0, 2, 0, 0};
    const uint32_t edges[] = {0, 1, 1, 2, 0, 2};
    graph_fixture_t f;
    graph_build(&f, 3, pos, edges, 3);
    dijkstra_t ws = {0};
    dijkstra_graph_t g = view(&f, false);
    uint32_t src = 0;
    assert_int_equal(dijkstra_run(&ws, &g, &src, 1, NULL), 0);
    assert_int_equal(ws.settled_count, 2);
    assert_true(ws.dist[1] == INFINITY);
    assert_true(ws.dist[2] == 2.0);
    dijkstra_free(&ws);
    graph_free(&f);
}

static void test_dijkstra_rejects_bad_input(void **state)
{
    (void)state;
    const float pos[] = {0, 0, 0, 1, 0, 0};
    const uint32_t edges[] = {0, 1};
    graph_fixture_t f;
    graph_build(&f, 2, pos, edges, 1);
    dijkstra_t ws = {0};
    dijkstra_graph_t g = view(&f, true);
    uint32_t src[2] = {0, 7};
    assert_int_equal(dijkstra_run(NULL, &g, src, 1, NULL), MT_ERR_INVALID);
    assert_int_equal(dijkstra_run(&ws, NULL, src, 1, NULL), MT_ERR_INVALID);
    assert_int_equal(dijkstra_run(&ws, &g, NULL, 1, NULL), MT_ERR_INVALID);
    dijkstra_bounds_t b = {.radius = NAN};
    assert_int_equal(dijkstra_run(&ws, &g, src, 1, &b), MT_ERR_INVALID);
    b.radius = -1.0;
    assert_int_equal(dijkstra_run(&ws, &g, src, 1, &b), MT_ERR_INVALID);
    dijkstra_graph_t bad = g;
    bad.len = NULL;
    bad.positions = NULL;
    assert_int_equal(dijkstra_run(&ws, &bad, src, 1, NULL), MT_ERR_INVALID);
    /* A source out of range: an error and an empty, clean result. */
    assert_int_equal(dijkstra_run(&ws, &g, src, 2, NULL), MT_ERR_RANGE);
    assert_int_equal(ws.settled_count, 0);
    assert_true(ws.dist[0] == INFINITY && ws.dist[1] == INFINITY);
    /* No sources: nothing settled. */
    assert_int_equal(dijkstra_run(&ws, &g, NULL, 0, NULL), 0);
    assert_int_equal(ws.settled_count, 0);
    dijkstra_free(&ws);
    graph_free(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_dijkstra_path_distances_are_cumulative),
        cmocka_unit_test(test_dijkstra_grid_distances_closed_form),
        cmocka_unit_test(test_dijkstra_several_sources_take_the_nearest),
        cmocka_unit_test(test_dijkstra_radius_settles_the_ball_only),
        cmocka_unit_test(test_dijkstra_count_cut_keeps_lowest_ids_of_a_tie),
        cmocka_unit_test(test_dijkstra_below_masks_and_prunes),
        cmocka_unit_test(test_dijkstra_workspace_reuse_is_clean),
        cmocka_unit_test(test_dijkstra_nan_edges_are_not_traversed),
        cmocka_unit_test(test_dijkstra_rejects_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
