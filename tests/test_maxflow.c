/* Tests of the min-cut solver: textbook graphs, a grid with a known cheapest column, brute force on small graphs, bad input. */
#include "helpers.h"

#include "core/error.h"
#include "mesh/maxflow.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static void test_maxflow_small_graph_value_and_side(void **state)
{
    (void)state;
    /* s=0, a=1, b=2, t=3: s-a 3, s-b 2, a-b 1, a-t 2, b-t 3. Every cut that
     * separates s from t costs at least 5 ({s}, {s,a}, {s,a,b} all cost 5), so
     * the flow is 5, and the source side reachable in the residual graph is
     * the smallest of them, {s}, because both edges out of s are saturated. */
    const uint32_t e[] = {0, 1, 0, 2, 1, 2, 1, 3, 2, 3};
    const double cap[] = {3, 2, 1, 2, 3};
    const uint8_t term[] = {MAXFLOW_SOURCE, MAXFLOW_FREE, MAXFLOW_FREE, MAXFLOW_SINK};
    uint8_t side[4];
    double flow = -1;
    assert_int_equal(maxflow_min_cut(4, 5, e, cap, term, side, &flow), 0);
    assert_true(fabs(flow - 5.0) < 1e-12);
    assert_int_equal(side[0], 1);
    assert_int_equal(side[1], 0);
    assert_int_equal(side[2], 0);
    assert_int_equal(side[3], 0);
}

static void test_maxflow_grid_cuts_the_cheap_column(void **state)
{
    (void)state;
    /* A 10 × 5 grid; column 0 is tied to the source, column 9 to the sink;
     * every edge costs 1 except the horizontal ones between columns 6 and 7
     * (0.1). The minimum cut is those five edges: value 0.5, columns 0..6 on
     * the source side. */
    enum { W = 10, H = 5 };
    uint32_t e[2 * 2 * W * H];
    double cap[2 * W * H];
    uint32_t m = 0;
    for (uint32_t y = 0; y < H; y++)
        for (uint32_t x = 0; x < W; x++) {
            uint32_t v = y * W + x;
            if (x + 1 < W) {
                e[2 * m] = v, e[2 * m + 1] = v + 1, cap[m++] = x == 6 ? 0.1 : 1.0;
            }
            if (y + 1 < H) {
                e[2 * m] = v, e[2 * m + 1] = v + W, cap[m++] = 1.0;
            }
        }
    uint8_t term[W * H], side[W * H];
    for (uint32_t v = 0; v < W * H; v++)
        term[v] = v % W == 0 ? MAXFLOW_SOURCE : v % W == W - 1 ? MAXFLOW_SINK : MAXFLOW_FREE;
    double flow;
    assert_int_equal(maxflow_min_cut(W * H, m, e, cap, term, side, &flow), 0);
    assert_true(fabs(flow - 0.5) < 1e-12);
    for (uint32_t v = 0; v < W * H; v++)
        assert_int_equal(side[v], v % W <= 6);
}

/* Value of the cut that puts the nodes with bit i of `mask` on the source side. */
static double cut_value(uint32_t n, uint32_t m, const uint32_t *e, const double *cap, uint32_t mask)
{
    double c = 0.0;
    (void)n;
    for (uint32_t i = 0; i < m; i++)
        if (((mask >> e[2 * i]) & 1u) != ((mask >> e[2 * i + 1]) & 1u))
            c += cap[i];
    return c;
}

static void test_maxflow_matches_brute_force(void **state)
{
    (void)state;
    /* Max-flow = min-cut (Ford & Fulkerson): on random graphs of 9 nodes the
     * flow must equal the cheapest of all 2^7 cuts that keep node 0 (source)
     * and node 8 (sink) apart, and the returned side must be such a cut. */
    uint64_t x = 0x2545f4914f6cdd1dull;
    for (int round = 0; round < 200; round++) {
        enum { N = 9 };
        uint32_t e[2 * 36];
        double cap[36];
        uint32_t m = 0;
        for (uint32_t a = 0; a < N; a++)
            for (uint32_t b = a + 1; b < N; b++) {
                x ^= x << 13, x ^= x >> 7, x ^= x << 17;
                if (x % 3 == 0)
                    continue;
                e[2 * m] = a, e[2 * m + 1] = b;
                cap[m++] = (double)(x % 1000) / 100.0;
            }
        uint8_t term[N] = {MAXFLOW_SOURCE, 0, 0, 0, 0, 0, 0, 0, MAXFLOW_SINK}, side[N];
        double flow;
        assert_int_equal(maxflow_min_cut(N, m, e, cap, term, side, &flow), 0);
        double best = INFINITY;
        for (uint32_t mask = 0; mask < (1u << N); mask++)
            if ((mask & 1u) && !(mask & (1u << 8))) {
                double c = cut_value(N, m, e, cap, mask);
                if (c < best)
                    best = c;
            }
        assert_true(fabs(flow - best) < 1e-9);
        uint32_t got = 0;
        for (uint32_t v = 0; v < N; v++)
            got |= (uint32_t)side[v] << v;
        assert_true(got & 1u);
        assert_false(got & (1u << 8));
        assert_true(fabs(cut_value(N, m, e, cap, got) - best) < 1e-9);
    }
}

static void test_maxflow_without_terminals(void **state)
{
    (void)state;
    const uint32_t e[] = {0, 1, 1, 2};
    const double cap[] = {1, 1};
    uint8_t side[3];
    double flow;
    /* No sink: everything a source reaches is on its side, no flow. */
    const uint8_t only_source[] = {MAXFLOW_SOURCE, MAXFLOW_FREE, MAXFLOW_FREE};
    assert_int_equal(maxflow_min_cut(3, 2, e, cap, only_source, side, &flow), 0);
    assert_true(flow == 0.0);
    assert_memory_equal(side, ((uint8_t[]){1, 1, 1}), 3);
    /* No source: nothing is. */
    const uint8_t only_sink[] = {MAXFLOW_FREE, MAXFLOW_FREE, MAXFLOW_SINK};
    assert_int_equal(maxflow_min_cut(3, 2, e, cap, only_sink, side, &flow), 0);
    assert_memory_equal(side, ((uint8_t[]){0, 0, 0}), 3);
    /* An empty graph is fine. */
    assert_int_equal(maxflow_min_cut(0, 0, NULL, NULL, NULL, NULL, &flow), 0);
}

static void test_maxflow_rejects_bad_input(void **state)
{
    (void)state;
    const uint8_t term[] = {MAXFLOW_SOURCE, MAXFLOW_SINK};
    uint8_t side[2];
    const uint32_t bad_id[] = {0, 2};
    const uint32_t ok[] = {0, 1};
    assert_int_equal(maxflow_min_cut(2, 1, bad_id, (double[]){1}, term, side, NULL), MT_ERR_INVALID);
    assert_int_equal(maxflow_min_cut(2, 1, ok, (double[]){-1}, term, side, NULL), MT_ERR_INVALID);
    assert_int_equal(maxflow_min_cut(2, 1, ok, (double[]){NAN}, term, side, NULL), MT_ERR_INVALID);
    assert_int_equal(maxflow_min_cut(2, 1, ok, (double[]){INFINITY}, term, side, NULL), MT_ERR_INVALID);
    assert_int_equal(maxflow_min_cut(2, 1, ok, (double[]){1}, (uint8_t[]){0, 7}, side, NULL), MT_ERR_INVALID);
    assert_int_equal(maxflow_min_cut(2, 1, NULL, (double[]){1}, term, side, NULL), MT_ERR_INVALID);
    assert_int_equal(maxflow_min_cut(2, 1, ok, (double[]){1}, term, NULL, NULL), MT_ERR_INVALID);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_maxflow_small_graph_value_and_side),
        cmocka_unit_test(test_maxflow_grid_cuts_the_cheap_column),
        cmocka_unit_test(test_maxflow_matches_brute_force),
        cmocka_unit_test(test_maxflow_without_terminals),
        cmocka_unit_test(test_maxflow_rejects_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
