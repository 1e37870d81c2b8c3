/* Triangle order for the vertex cache (mesh/vcache.h): a permutation, fewer misses, bad input refused. */
#include "helpers.h"

#include <stdlib.h>
#include <string.h>

#include "core/error.h"
#include "mesh/vcache.h"

/* An n×n-quad grid (2n² triangles, (n+1)² vertices), rows in order. */
static uint32_t *grid(uint32_t n, uint32_t *nf, uint32_t *nv)
{
    *nf = 2 * n * n;
    *nv = (n + 1) * (n + 1);
    uint32_t *f = malloc(sizeof(uint32_t) * 3 * *nf), k = 0;
    assert_non_null(f);
    for (uint32_t y = 0; y < n; y++)
        for (uint32_t x = 0; x < n; x++) {
            uint32_t a = y * (n + 1) + x, b = a + 1, c = a + n + 2, d = a + n + 1;
            uint32_t t[6] = {a, b, c, a, c, d};
            memcpy(f + 3 * k, t, sizeof t);
            k += 2;
        }
    return f;
}

/* A FIFO of 3 over (0,1,2), (2,1,3): 0, 1, 2 miss, 2 and 1 hit, 3 misses
 * (and pushes 0 out): 4 misses for 2 triangles. Then (0,1,3): 0 misses (1
 * out), 1 misses (2 out), 3 hits: 6 for 3. */
static void test_vcache_miss_ratio_counts_a_fifo(void **state)
{
    (void)state;
    const uint32_t f[9] = {0, 1, 2, 2, 1, 3, 0, 1, 3};
    assert_float_equal(mesh_vcache_miss_ratio(f, 2, 4, 3), 2.0, 1e-12);
    assert_float_equal(mesh_vcache_miss_ratio(f, 3, 4, 3), 2.0, 1e-12);
    assert_float_equal(mesh_vcache_miss_ratio(f, 3, 4, 4), 4.0 / 3.0, 1e-12);
}

/* On a 64×64 grid whose triangles are shuffled, every vertex falls out of a
 * 32-entry cache between its uses (about 3 misses a triangle); the order
 * gets close to the bound of a regular grid (each vertex once: 0.5 a
 * triangle, plus the strips' edges), and it is a permutation of the faces. */
static void test_vcache_order_is_a_permutation_with_fewer_misses(void **state)
{
    (void)state;
    uint32_t nf, nv;
    uint32_t *f = grid(64, &nf, &nv);
    uint32_t seed = 7;
    for (uint32_t n = nf; n > 1; n--) { /* Fisher-Yates: t = n - 1 swaps with u <= t */
        uint32_t t = n - 1;
        seed = seed * 1664525u + 1013904223u;
        uint32_t u = (seed >> 8) % n, tmp[3];
        memcpy(tmp, f + 3 * t, sizeof tmp);
        memcpy(f + 3 * t, f + 3 * u, sizeof tmp);
        memcpy(f + 3 * u, tmp, sizeof tmp);
    }
    double before = mesh_vcache_miss_ratio(f, nf, nv, 32);
    assert_true(before > 2.5);
    uint32_t *order = malloc(sizeof(uint32_t) * nf), *g = malloc(sizeof(uint32_t) * 3 * nf);
    uint8_t *seen = calloc(nf, 1);
    assert_non_null(order);
    assert_non_null(g);
    assert_non_null(seen);
    assert_int_equal(mesh_vcache_order(f, nf, nv, 32, order), 0);
    for (uint32_t t = 0; t < nf; t++) {
        assert_true(order[t] < nf);
        assert_false(seen[order[t]]);
        seen[order[t]] = 1;
        memcpy(g + 3 * t, f + 3 * order[t], 3 * sizeof(uint32_t));
    }
    double after = mesh_vcache_miss_ratio(g, nf, nv, 32);
    assert_true(after >= 0.5);
    assert_true(after < 0.8);
    free(f);
    free(g);
    free(order);
    free(seen);
}

static void test_vcache_order_refuses_bad_input(void **state)
{
    (void)state;
    const uint32_t f[3] = {0, 1, 5};
    uint32_t order[1] = {77};
    assert_int_equal(mesh_vcache_order(f, 1, 3, 32, order), MT_ERR_INVALID);
    assert_int_equal(mesh_vcache_order(f, 1, 6, 0, order), MT_ERR_INVALID);
    assert_int_equal(mesh_vcache_order(NULL, 1, 6, 32, order), MT_ERR_INVALID);
    assert_int_equal(order[0], 77);
    assert_int_equal(mesh_vcache_order(f, 0, 0, 32, order), 0);
    /* A degenerate triangle (a vertex twice) is still ordered once. */
    const uint32_t d[6] = {0, 0, 1, 1, 2, 0};
    uint32_t o2[2] = {9, 9};
    assert_int_equal(mesh_vcache_order(d, 2, 3, 4, o2), 0);
    assert_true((o2[0] == 0 && o2[1] == 1) || (o2[0] == 1 && o2[1] == 0));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_vcache_miss_ratio_counts_a_fifo),
        cmocka_unit_test(test_vcache_order_is_a_permutation_with_fewer_misses),
        cmocka_unit_test(test_vcache_order_refuses_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
