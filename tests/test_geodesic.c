/* geodesic_dijkstra / geodesic_sums vs Floyd–Warshall, closed forms, symmetry, sampling error. */
#include "helpers.h"

#include "core/error.h"
#include "mesh/geodesic.h"
#include "mesh/mesh.h"

#include <math.h>
#include <pthread.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- fixtures ------------------------------------------------------------ */

/* A mesh and its topology, built from arrays the test owns. */
typedef struct fixture {
    mesh_t m;
    mesh_topology_t t;
} fixture_t;

static void fixture_build(fixture_t *f, const float *pos, uint32_t nv, const uint32_t *faces,
                          uint32_t nf)
{
    assert_int_equal(mesh_alloc(&f->m, nv, nf), 0);
    memcpy(f->m.positions, pos, sizeof(float) * 3 * nv);
    memcpy(f->m.faces, faces, sizeof(uint32_t) * 3 * nf);
    assert_int_equal(mesh_topology_build(&f->m, &f->t), 0);
}

static void fixture_free(fixture_t *f)
{
    mesh_topology_free(&f->t);
    mesh_free(&f->m);
}

/* Open tube along z, `around` × (`along`+1) vertices, radius 1 + 0.4 sin(z)
 * so that the geodesic sum has some structure. */
static void tube(uint32_t around, uint32_t along, float length, float **pos, uint32_t **faces,
                 uint32_t *nv, uint32_t *nf)
{
    *nv = around * (along + 1);
    *nf = 2 * around * along;
    *pos = malloc(sizeof(float) * 3 * *nv);
    *faces = malloc(sizeof(uint32_t) * 3 * *nf);
    assert_non_null(*pos);
    assert_non_null(*faces);
    for (uint32_t j = 0; j <= along; j++) {
        float z = length * (float)j / (float)along;
        float r = 1.0f + 0.4f * sinf(z);
        for (uint32_t i = 0; i < around; i++) {
            float a = 6.2831853f * (float)i / (float)around;
            float *p = *pos + 3 * (j * around + i);
            p[0] = r * cosf(a), p[1] = r * sinf(a), p[2] = z;
        }
    }
    uint32_t *q = *faces;
    for (uint32_t j = 0; j < along; j++)
        for (uint32_t i = 0; i < around; i++) {
            uint32_t a = j * around + i, b = j * around + (i + 1) % around;
            uint32_t c = a + around, d = b + around;
            q[0] = a, q[1] = b, q[2] = d, q[3] = a, q[4] = d, q[5] = c;
            q += 6;
        }
}

/* All-pairs shortest paths over the face edges of the welded graph, with
 * edge lengths in double from the float positions (the documented metric). */
static double *floyd_warshall(const fixture_t *f)
{
    const mesh_topology_t *t = &f->t;
    uint32_t n = t->welded_count;
    double *d = malloc(sizeof(double) * n * n);
    assert_non_null(d);
    for (uint32_t i = 0; i < n * n; i++)
        d[i] = INFINITY;
    for (uint32_t i = 0; i < n; i++)
        d[i * n + i] = 0.0;
    for (uint32_t k = 0; k < t->face_count; k++)
        for (int e = 0; e < 3; e++) {
            uint32_t a = t->faces[3 * k + e], b = t->faces[3 * k + (e + 1) % 3];
            if (a == b)
                continue;
            const float *pa = f->m.positions + 3 * t->welded_rep[a];
            const float *pb = f->m.positions + 3 * t->welded_rep[b];
            double dx = (double)pa[0] - pb[0], dy = (double)pa[1] - pb[1],
                   dz = (double)pa[2] - pb[2];
            double l = sqrt(dx * dx + dy * dy + dz * dz);
            d[a * n + b] = d[b * n + a] = l;
        }
    for (uint32_t k = 0; k < n; k++)
        for (uint32_t i = 0; i < n; i++)
            for (uint32_t j = 0; j < n; j++)
                if (d[i * n + k] + d[k * n + j] < d[i * n + j])
                    d[i * n + j] = d[i * n + k] + d[k * n + j];
    return d;
}

static void assert_rel(double got, double want, double tol, const char *what, uint32_t v)
{
    double scale = fabs(want) > 1.0 ? fabs(want) : 1.0;
    if (!(fabs(got - want) <= tol * scale))
        fail_msg("%s at vertex %u: got %.17g, want %.17g", what, v, got, want);
}

static double *sums(const fixture_t *f, geodesic_method_t method, uint32_t sources,
                    uint32_t threads, geodesic_info_t *info)
{
    double *g = malloc(sizeof(double) * (f->t.welded_count ? f->t.welded_count : 1));
    assert_non_null(g);
    geodesic_desc_t desc = {.method = method, .sources = sources, .threads = threads};
    assert_int_equal(geodesic_sums(&f->t, f->m.positions, &desc, g, info), 0);
    return g;
}

/* Per component min-max normalised |exact - approx| (the partitioner's view). */
static void normalised_error(const fixture_t *f, const double *exact, const double *approx,
                             double *max_err, double *mean_err)
{
    double emin = INFINITY, emax = -INFINITY, amin = INFINITY, amax = -INFINITY, sum = 0.0;
    uint32_t n = f->t.welded_count;
    assert_int_equal(f->t.component_count, 1);
    for (uint32_t v = 0; v < n; v++) {
        emin = fmin(emin, exact[v]), emax = fmax(emax, exact[v]);
        amin = fmin(amin, approx[v]), amax = fmax(amax, approx[v]);
    }
    *max_err = 0.0;
    for (uint32_t v = 0; v < n; v++) {
        double e = fabs((exact[v] - emin) / (emax - emin) - (approx[v] - amin) / (amax - amin));
        *max_err = fmax(*max_err, e);
        sum += e;
    }
    *mean_err = sum / n;
}

/* ---- single source ----------------------------------------------------- */

/* A polyline p_0..p_n with uneven steps, each segment closing a triangle with
 * one apex far away: every shortest path from p_0 runs along the polyline, so
 * d(p_0, p_i) is the cumulative length. */
static void test_geodesic_dijkstra_path_is_cumulative_length(void **state)
{
    (void)state;
    enum { N = 40 };
    float pos[3 * (N + 2)];
    uint32_t faces[3 * N];
    for (uint32_t i = 0; i <= N; i++) {
        pos[3 * i + 0] = (float)i + 0.25f * (float)(i * i % 7);
        pos[3 * i + 1] = 0.5f * sinf((float)i);
        pos[3 * i + 2] = 0.1f * (float)(i % 3);
    }
    uint32_t apex = N + 1;
    pos[3 * apex + 0] = 20.0f, pos[3 * apex + 1] = 1e6f, pos[3 * apex + 2] = 0.0f;
    for (uint32_t i = 0; i < N; i++)
        faces[3 * i + 0] = i, faces[3 * i + 1] = i + 1, faces[3 * i + 2] = apex;
    fixture_t f = {0};
    fixture_build(&f, pos, N + 2, faces, N);
    double dist[N + 2];
    assert_int_equal(geodesic_dijkstra(&f.t, f.m.positions, 0, dist), 0);
    double cum = 0.0, apex_want = INFINITY;
    for (uint32_t i = 0; i <= N; i++) {
        if (i > 0) {
            const float *a = pos + 3 * (i - 1), *b = pos + 3 * i;
            double dx = (double)b[0] - a[0], dy = (double)b[1] - a[1], dz = (double)b[2] - a[2];
            cum += sqrt(dx * dx + dy * dy + dz * dz);
        }
        assert_rel(dist[i], cum, 1e-12, "cumulative length", i);
        const float *b = pos + 3 * i;
        double dx = (double)b[0] - 20.0, dy = (double)b[1] - 1e6, dz = (double)b[2];
        apex_want = fmin(apex_want, cum + sqrt(dx * dx + dy * dy + dz * dz));
    }
    assert_rel(dist[apex], apex_want, 1e-12, "apex", apex);
    fixture_free(&f);
}

static void test_geodesic_dijkstra_matches_floyd_warshall(void **state)
{
    (void)state;
    enum { NX = 8, NY = 6, NV = (NX + 1) * (NY + 1), NF = 2 * NX * NY };
    float pos[3 * NV];
    uint32_t faces[3 * NF];
    mt_test_grid(NX, NY, 1.0f, 0.7f, 0.0f, pos, faces, 0);
    /* Uneven heights so that distances are not all sums of two lengths. */
    for (uint32_t v = 0; v < NV; v++)
        pos[3 * v + 2] = 0.3f * sinf(1.7f * (float)v);
    fixture_t f = {0};
    fixture_build(&f, pos, NV, faces, NF);
    double *fw = floyd_warshall(&f);
    double dist[NV];
    for (uint32_t s = 0; s < NV; s++) {
        assert_int_equal(geodesic_dijkstra(&f.t, f.m.positions, s, dist), 0);
        for (uint32_t v = 0; v < NV; v++)
            assert_rel(dist[v], fw[s * NV + v], 1e-12, "dijkstra vs floyd-warshall", v);
    }
    free(fw);
    fixture_free(&f);
}

/* ---- exact sums -------------------------------------------------------- */

static void test_geodesic_sums_grid_equal_floyd_warshall(void **state)
{
    (void)state;
    enum { K = 9, NV = (K + 1) * (K + 1), NF = 2 * K * K };
    float pos[3 * NV];
    uint32_t faces[3 * NF];
    mt_test_grid(K, K, 1.0f, 1.0f, 0.0f, pos, faces, 0);
    fixture_t f = {0};
    fixture_build(&f, pos, NV, faces, NF);
    double *fw = floyd_warshall(&f);
    geodesic_info_t info;
    double *g = sums(&f, GEODESIC_EXACT, 0, 0, &info);
    assert_int_equal(info.used, GEODESIC_EXACT);
    assert_int_equal(info.sources_used, NV);
    for (uint32_t v = 0; v < NV; v++) {
        double want = 0.0;
        for (uint32_t u = 0; u < NV; u++)
            want += fw[v * NV + u];
        assert_rel(g[v], want, 1e-9, "g vs floyd-warshall", v);
    }
    free(g);
    free(fw);
    fixture_free(&f);
}

/* Closed form on the open grid (a mesh with a boundary): with unit spacing and
 * (+1,+1) diagonals, d((0,0),(dx,dy)) = √2·min(|dx|,|dy|) + ||dx|−|dy|| when dx
 * and dy have the same sign, else |dx| + |dy| (no diagonal helps). */
static void test_geodesic_sums_open_grid_closed_form(void **state)
{
    (void)state;
    enum { NX = 14, NY = 9, NV = (NX + 1) * (NY + 1), NF = 2 * NX * NY };
    float pos[3 * NV];
    uint32_t faces[3 * NF];
    mt_test_grid(NX, NY, 1.0f, 1.0f, 0.0f, pos, faces, 0);
    fixture_t f = {0};
    fixture_build(&f, pos, NV, faces, NF);
    assert_true(f.t.boundary_edge_count > 0);
    double *g = sums(&f, GEODESIC_EXACT, 0, 2, NULL);
    for (int j = 0; j <= NY; j++)
        for (int i = 0; i <= NX; i++) {
            double want = 0.0;
            for (int b = 0; b <= NY; b++)
                for (int a = 0; a <= NX; a++) {
                    int dx = a - i, dy = b - j, ax = abs(dx), ay = abs(dy);
                    int lo = ax < ay ? ax : ay, hi = ax < ay ? ay : ax;
                    want += (dx >= 0) == (dy >= 0) || dx == 0 || dy == 0
                                ? sqrt(2.0) * lo + (hi - lo)
                                : ax + ay;
                }
            assert_rel(g[j * (NX + 1) + i], want, 1e-9, "open grid closed form",
                       (uint32_t)(j * (NX + 1) + i));
        }
    free(g);
    fixture_free(&f);
}

/* Two grids, one unreferenced vertex, a degenerate face (a,a,b) joining the
 * grids and a vertex `tip` that only a degenerate face (tip,tip,1) uses: no
 * edge joins any of them, so each grid sums over itself only and tip gets 0. */
static void test_geodesic_sums_components_sum_separately(void **state)
{
    (void)state;
    enum { A = 5, B = 3, NA = (A + 1) * (A + 1), NB = (B + 1) * (B + 1) };
    enum { NV = NA + NB + 2, NF = 2 * A * A + 2 * B * B + 2 };
    float pos[3 * NV];
    uint32_t faces[3 * NF];
    uint32_t nf = mt_test_grid(A, A, 1.0f, 1.0f, 0.0f, pos, faces, 0);
    nf += mt_test_grid(B, B, 0.5f, 2.0f, 100.0f, pos + 3 * NA, faces + 3 * nf, NA);
    uint32_t lone = NA + NB;
    pos[3 * lone] = -7.0f, pos[3 * lone + 1] = 3.0f, pos[3 * lone + 2] = 1.0f;
    faces[3 * nf] = 0, faces[3 * nf + 1] = 0, faces[3 * nf + 2] = NA, nf++;
    uint32_t tip = NA + NB + 1;
    pos[3 * tip] = 2.5f, pos[3 * tip + 1] = 2.5f, pos[3 * tip + 2] = 4.0f;
    faces[3 * nf] = tip, faces[3 * nf + 1] = tip, faces[3 * nf + 2] = 1, nf++;
    assert_int_equal(nf, NF);

    fixture_t both = {0}, fa = {0}, fb = {0};
    fixture_build(&both, pos, NV, faces, NF);
    assert_int_equal(both.t.component_count, 1); /* joined through the degenerate face */
    fixture_build(&fa, pos, NA, faces, 2 * A * A);
    uint32_t fb_faces[3 * 2 * B * B];
    for (uint32_t i = 0; i < 3 * 2 * B * B; i++)
        fb_faces[i] = faces[3 * 2 * A * A + i] - NA;
    fixture_build(&fb, pos + 3 * NA, NB, fb_faces, 2 * B * B);

    double *g = sums(&both, GEODESIC_EXACT, 0, 2, NULL);
    double *ga = sums(&fa, GEODESIC_EXACT, 0, 1, NULL);
    double *gb = sums(&fb, GEODESIC_EXACT, 0, 1, NULL);
    for (uint32_t v = 0; v < NA; v++)
        assert_rel(g[both.t.weld[v]], ga[fa.t.weld[v]], 1e-12, "first grid", v);
    for (uint32_t v = 0; v < NB; v++)
        assert_rel(g[both.t.weld[NA + v]], gb[fb.t.weld[v]], 1e-12, "second grid", v);
    assert_int_equal(both.t.component[both.t.weld[lone]], MESH_NONE);
    assert_true(g[both.t.weld[lone]] == 0.0);
    assert_int_equal(both.t.component[both.t.weld[tip]], 0);
    assert_true(g[both.t.weld[tip]] == 0.0);

    /* The same through APPROX with few sources: small components are exact. */
    double *gx = sums(&both, GEODESIC_APPROX, 64, 2, NULL);
    assert_memory_equal(gx, g, sizeof(double) * both.t.welded_count);

    double dist[NV];
    assert_int_equal(geodesic_dijkstra(&both.t, both.m.positions, 0, dist), 0);
    for (uint32_t v = NA; v < NV; v++)
        assert_true(isinf(dist[both.t.weld[v]]));
    assert_int_equal(geodesic_dijkstra(&both.t, both.m.positions, both.t.weld[tip], dist), 0);
    for (uint32_t w = 0; w < both.t.welded_count; w++)
        assert_true(w == both.t.weld[tip] ? dist[w] == 0.0 : isinf(dist[w]));
    assert_int_equal(geodesic_dijkstra(&both.t, both.m.positions, both.t.weld[lone], dist), 0);
    for (uint32_t w = 0; w < both.t.welded_count; w++)
        assert_true(w == both.t.weld[lone] ? dist[w] == 0.0 : isinf(dist[w]));
    free(g);
    free(ga);
    free(gb);
    free(gx);
    fixture_free(&both);
    fixture_free(&fa);
    fixture_free(&fb);
}

/* Vertex-transitive meshes whose symmetries are exact in float (sign flips and
 * coordinate permutations), so every vertex has bit-for-bit the same
 * neighbourhood and g must be constant. Faces: triples at edge length. */
static void symmetric_mesh(const float *pos, uint32_t nv, float edge, fixture_t *f)
{
    uint32_t faces[3 * 64], nf = 0;
    for (uint32_t a = 0; a < nv; a++)
        for (uint32_t b = a + 1; b < nv; b++)
            for (uint32_t c = b + 1; c < nv; c++) {
                const uint32_t tri[3] = {a, b, c};
                bool ok = true;
                for (int e = 0; e < 3 && ok; e++) {
                    const float *p = pos + 3 * tri[e], *q = pos + 3 * tri[(e + 1) % 3];
                    float dx = p[0] - q[0], dy = p[1] - q[1], dz = p[2] - q[2];
                    ok = fabsf(sqrtf(dx * dx + dy * dy + dz * dz) - edge) < 1e-4f;
                }
                if (ok) {
                    assert_true(nf < 64);
                    memcpy(faces + 3 * nf++, tri, sizeof tri);
                }
            }
    fixture_build(f, pos, nv, faces, nf);
    assert_true(mesh_topology_closed(&f->t));
}

static void test_geodesic_sums_constant_on_symmetric_meshes(void **state)
{
    (void)state;
    const float phi = 1.6180339887f;
    float ico[3 * 12];
    uint32_t k = 0;
    for (int s1 = -1; s1 <= 1; s1 += 2)
        for (int s2 = -1; s2 <= 1; s2 += 2) {
            const float a = (float)s1, b = (float)s2 * phi;
            const float v[3][3] = {{0, a, b}, {a, b, 0}, {b, 0, a}};
            for (int c = 0; c < 3; c++)
                memcpy(ico + 3 * k++, v[c], sizeof v[c]);
        }
    const float oct[3 * 6] = {1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1};
    const struct {
        const float *pos;
        uint32_t nv, nf;
        float edge;
        double g;
    } meshes[] = {
        {ico, 12, 20, 2.0f, 2.0 * (5 * 1 + 5 * 2 + 1 * 3)}, /* 5 at 1 edge, 5 at 2, 1 at 3 */
        {oct, 6, 8, 1.41421356f, sqrt(2.0) * (4 * 1 + 1 * 2)},
    };
    for (size_t m = 0; m < sizeof meshes / sizeof meshes[0]; m++) {
        fixture_t f = {0};
        symmetric_mesh(meshes[m].pos, meshes[m].nv, meshes[m].edge, &f);
        assert_int_equal(f.t.face_count, meshes[m].nf);
        double *g = sums(&f, GEODESIC_AUTO, 0, 2, NULL);
        for (uint32_t v = 0; v < f.t.welded_count; v++) {
            assert_rel(g[v], g[0], 1e-9, "constant g", v);
            assert_rel(g[v], meshes[m].g, 1e-6, "analytic g", v); /* float edge lengths */
        }
        free(g);
        fixture_free(&f);
    }
}

/* ---- approximation and determinism ------------------------------------- */

static void test_geodesic_sums_approx_close_to_exact(void **state)
{
    (void)state;
    float *pos;
    uint32_t *faces, nv, nf;
    tube(24, 110, 12.0f, &pos, &faces, &nv, &nf);
    fixture_t f = {0};
    fixture_build(&f, pos, nv, faces, nf);
    geodesic_info_t ie, ia;
    double *ge = sums(&f, GEODESIC_EXACT, 0, 0, &ie);
    double *ga = sums(&f, GEODESIC_APPROX, 64, 0, &ia);
    assert_int_equal(ie.used, GEODESIC_EXACT);
    assert_int_equal(ia.used, GEODESIC_APPROX);
    assert_int_equal(ia.sources_used, 64);
    double max_err, mean_err;
    normalised_error(&f, ge, ga, &max_err, &mean_err);
    printf("tube %u vertices, 64 sources: normalised error mean %.5f max %.5f; "
           "raw g(0) exact %.6g approx %.6g\n",
           nv, mean_err, max_err, ge[0], ga[0]);
    assert_true(mean_err <= 0.01);
    assert_true(max_err <= 0.05);

    /* AUTO picks by the largest component; enough sources makes APPROX exact. */
    geodesic_info_t iu;
    geodesic_desc_t desc = {.auto_exact_max = nv - 1, .sources = 64};
    double *gu = malloc(sizeof(double) * nv);
    assert_int_equal(geodesic_sums(&f.t, f.m.positions, &desc, gu, &iu), 0);
    assert_int_equal(iu.used, GEODESIC_APPROX);
    assert_memory_equal(gu, ga, sizeof(double) * nv);
    double *gall = sums(&f, GEODESIC_APPROX, nv, 2, NULL);
    assert_memory_equal(gall, ge, sizeof(double) * nv);
    free(gu);
    free(gall);
    free(ge);
    free(ga);
    fixture_free(&f);
    free(pos);
    free(faces);
}

static void test_geodesic_sums_deterministic_across_threads(void **state)
{
    (void)state;
    float *pos;
    uint32_t *faces, nv, nf;
    tube(16, 60, 8.0f, &pos, &faces, &nv, &nf);
    fixture_t f = {0};
    fixture_build(&f, pos, nv, faces, nf);
    const geodesic_method_t methods[] = {GEODESIC_EXACT, GEODESIC_APPROX};
    for (int m = 0; m < 2; m++) {
        double *g1 = sums(&f, methods[m], 40, 1, NULL);
        const uint32_t threads[] = {2, 3, 8};
        for (int k = 0; k < 3; k++) {
            double *gk = sums(&f, methods[m], 40, threads[k], NULL);
            assert_memory_equal(g1, gk, sizeof(double) * nv);
            free(gk);
        }
        free(g1);
    }
    fixture_free(&f);
    free(pos);
    free(faces);
}

/* ---- progress, cancel, errors ------------------------------------------ */

typedef struct progress_log {
    pthread_t caller;
    int calls;
    double last;
    bool wrong_thread, decreasing;
    volatile int *cancel_at_half;
} progress_log_t;

static void on_progress(void *user, double fraction)
{
    progress_log_t *p = user;
    if (!pthread_equal(pthread_self(), p->caller))
        p->wrong_thread = true;
    if (fraction < p->last || fraction > 1.0)
        p->decreasing = true;
    p->last = fraction;
    p->calls++;
    if (p->cancel_at_half && fraction >= 0.5)
        *p->cancel_at_half = 1;
}

static void test_geodesic_sums_progress_and_cancel(void **state)
{
    (void)state;
    float *pos;
    uint32_t *faces, nv, nf;
    tube(16, 60, 8.0f, &pos, &faces, &nv, &nf);
    fixture_t f = {0};
    fixture_build(&f, pos, nv, faces, nf);
    double *g = malloc(sizeof(double) * nv);
    const geodesic_method_t methods[] = {GEODESIC_EXACT, GEODESIC_APPROX};
    for (int m = 0; m < 2; m++) {
        progress_log_t log = {.caller = pthread_self(), .last = -1.0};
        geodesic_desc_t desc = {.method = methods[m],
                                .sources = 200,
                                .threads = 2,
                                .progress = on_progress,
                                .user = &log};
        assert_int_equal(geodesic_sums(&f.t, f.m.positions, &desc, g, NULL), 0);
        assert_false(log.wrong_thread);
        assert_false(log.decreasing);
        assert_true(log.last == 1.0);
        assert_true(log.calls >= 10 && log.calls <= 103);

        volatile int cancel = 0;
        progress_log_t clog = {.caller = pthread_self(), .last = -1.0, .cancel_at_half = &cancel};
        desc.user = &clog;
        desc.cancel = &cancel;
        assert_int_equal(geodesic_sums(&f.t, f.m.positions, &desc, g, NULL), MT_ERR_CANCELED);
        assert_true(clog.last < 0.6);
        for (uint32_t v = 0; v < nv; v++)
            assert_true(g[v] == 0.0);
        cancel = 1;
        assert_int_equal(geodesic_sums(&f.t, f.m.positions, &desc, g, NULL), MT_ERR_CANCELED);
    }
    free(g);
    fixture_free(&f);
    free(pos);
    free(faces);
}

static void test_geodesic_rejects_bad_input(void **state)
{
    (void)state;
    enum { K = 2, NV = (K + 1) * (K + 1), NF = 2 * K * K };
    float pos[3 * NV];
    uint32_t faces[3 * NF];
    mt_test_grid(K, K, 1.0f, 1.0f, 0.0f, pos, faces, 0);
    fixture_t f = {0};
    fixture_build(&f, pos, NV, faces, NF);
    double g[NV];
    assert_int_equal(geodesic_sums(NULL, pos, NULL, g, NULL), MT_ERR_INVALID);
    assert_int_equal(geodesic_sums(&f.t, NULL, NULL, g, NULL), MT_ERR_INVALID);
    assert_int_equal(geodesic_sums(&f.t, pos, NULL, NULL, NULL), MT_ERR_INVALID);
    geodesic_desc_t bad = {.method = (geodesic_method_t)7};
    assert_int_equal(geodesic_sums(&f.t, pos, &bad, g, NULL), MT_ERR_INVALID);
    assert_int_equal(geodesic_dijkstra(NULL, pos, 0, g), MT_ERR_INVALID);
    assert_int_equal(geodesic_dijkstra(&f.t, NULL, 0, g), MT_ERR_INVALID);
    assert_int_equal(geodesic_dijkstra(&f.t, pos, 0, NULL), MT_ERR_INVALID);
    assert_int_equal(geodesic_dijkstra(&f.t, pos, NV, g), MT_ERR_RANGE);

    /* Positions that are not finite (the topology was built from good ones). */
    float nan_pos[3 * NV];
    memcpy(nan_pos, pos, sizeof pos);
    nan_pos[3 * 4 + 1] = NAN;
    assert_int_equal(geodesic_sums(&f.t, nan_pos, NULL, g, NULL), MT_ERR_INVALID);
    assert_int_equal(geodesic_dijkstra(&f.t, nan_pos, 0, g), MT_ERR_INVALID);

    /* An empty topology is fine and does nothing. */
    mesh_topology_t empty = {0};
    geodesic_info_t info;
    assert_int_equal(geodesic_sums(&empty, NULL, NULL, g, &info), 0);
    assert_int_equal(info.sources_used, 0);
    fixture_free(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_geodesic_dijkstra_path_is_cumulative_length),
        cmocka_unit_test(test_geodesic_dijkstra_matches_floyd_warshall),
        cmocka_unit_test(test_geodesic_sums_grid_equal_floyd_warshall),
        cmocka_unit_test(test_geodesic_sums_open_grid_closed_form),
        cmocka_unit_test(test_geodesic_sums_components_sum_separately),
        cmocka_unit_test(test_geodesic_sums_constant_on_symmetric_meshes),
        cmocka_unit_test(test_geodesic_sums_approx_close_to_exact),
        cmocka_unit_test(test_geodesic_sums_deterministic_across_threads),
        cmocka_unit_test(test_geodesic_sums_progress_and_cancel),
        cmocka_unit_test(test_geodesic_rejects_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
