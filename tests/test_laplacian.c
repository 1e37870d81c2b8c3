/* laplacian solver: rest/translation/scale identities, handles, response, prebinding, ill-posed. */
#include "helpers.h"

#include "core/error.h"
#include "mesh/generate.h"
#include "mesh/geodesic.h"
#include "mesh/io.h"
#include "mesh/mesh.h"
#include "solver/laplacian.h"
#include "solver/sparse.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NONE UINT32_MAX
#define OUTSIDE 0xFF
#define SPOT "assets/organic/spot_low_resolution.obj"

/* ---- fixtures ------------------------------------------------------------ */

typedef struct meshfix {
    mesh_t m;
    mesh_topology_t t;
} meshfix_t;

static const float *wpos(const meshfix_t *f, uint32_t w)
{
    return f->m.positions + 3 * (size_t)f->t.welded_rep[w];
}

static void meshfix_free(meshfix_t *f)
{
    mesh_topology_free(&f->t);
    mesh_free(&f->m);
}

/* A bumpy, slightly jittered (N+1)×(N+1) grid over [0,1]² (no symmetry that
 * would make δ vanish). */
static void make_grid(meshfix_t *f, uint32_t N)
{
    uint32_t nv = (N + 1) * (N + 1), nf = 2 * N * N;
    assert_int_equal(mesh_alloc(&f->m, nv, nf), 0);
    for (uint32_t j = 0; j <= N; j++)
        for (uint32_t i = 0; i <= N; i++) {
            float *p = f->m.positions + 3 * (j * (N + 1) + i);
            double jx = (i == 0 || i == N) ? 0.0 : 0.15 * sin(12.9898 * i + 78.233 * j);
            double jy = (j == 0 || j == N) ? 0.0 : 0.15 * cos(39.3468 * i + 11.135 * j);
            double x = (i + jx) / N, y = (j + jy) / N;
            p[0] = (float)x;
            p[1] = (float)y;
            p[2] = (float)(0.25 * sin(M_PI * x) * sin(M_PI * y) + 0.05 * x * y);
        }
    uint32_t k = 0;
    for (uint32_t j = 0; j < N; j++)
        for (uint32_t i = 0; i < N; i++) {
            uint32_t a = j * (N + 1) + i, b = a + 1, c = a + N + 1, d = c + 1;
            uint32_t *q = f->m.faces + 6 * k++;
            q[0] = a, q[1] = b, q[2] = d;
            q[3] = a, q[4] = d, q[5] = c;
        }
    assert_int_equal(mesh_topology_build(&f->m, &f->t), 0);
}

static void make_capsule(meshfix_t *f, uint32_t rings, uint32_t segments)
{
    assert_int_equal(mesh_generate_capsule(rings, segments, &f->m), 0);
    assert_int_equal(mesh_topology_build(&f->m, &f->t), 0);
}

/* An ROI in local indexing over the welded vertices with role_of != OUTSIDE. */
typedef struct lroi {
    mt_solver_roi_t r;
    float *rest;
    uint32_t *off, *nbr, *faces;
    uint8_t *role;
    uint32_t *hof;
    uint32_t *global; /* local -> welded */
    uint32_t *local;  /* welded -> local or NONE */
    double diag;      /* bounding-box diagonal of all ROI vertices */
} lroi_t;

static void lroi_build(lroi_t *L, const meshfix_t *f, const uint8_t *role_of, const uint32_t *hid,
                       uint32_t handle_count)
{
    memset(L, 0, sizeof *L);
    const mesh_topology_t *t = &f->t;
    uint32_t W = t->welded_count, n = 0;
    L->local = malloc(sizeof(uint32_t) * W);
    for (uint32_t w = 0; w < W; w++)
        L->local[w] = role_of[w] != OUTSIDE ? n++ : NONE;
    L->global = malloc(sizeof(uint32_t) * n);
    L->rest = malloc(sizeof(float) * 3 * n);
    L->role = malloc(n);
    L->hof = malloc(sizeof(uint32_t) * n);
    L->off = calloc(n + 1, sizeof(uint32_t));
    for (uint32_t w = 0; w < W; w++) {
        uint32_t v = L->local[w];
        if (v == NONE)
            continue;
        L->global[v] = w;
        memcpy(L->rest + 3 * v, wpos(f, w), sizeof(float) * 3);
        L->role[v] = role_of[w];
        L->hof[v] = role_of[w] == MT_SOLVER_HANDLE ? hid[w] : NONE;
        for (uint32_t s = t->vv_offset[w]; s < t->vv_offset[w + 1]; s++)
            L->off[v + 1] += L->local[t->vv[s]] != NONE;
    }
    for (uint32_t v = 0; v < n; v++)
        L->off[v + 1] += L->off[v];
    L->nbr = malloc(sizeof(uint32_t) * (L->off[n] ? L->off[n] : 1));
    for (uint32_t v = 0, k = 0; v < n; v++) {
        uint32_t w = L->global[v];
        for (uint32_t s = t->vv_offset[w]; s < t->vv_offset[w + 1]; s++)
            if (L->local[t->vv[s]] != NONE)
                L->nbr[k++] = L->local[t->vv[s]];
    }
    uint32_t nf = 0;
    L->faces = malloc(sizeof(uint32_t) * 3 * (t->face_count ? t->face_count : 1));
    for (uint32_t fi = 0; fi < t->face_count; fi++) {
        const uint32_t *q = t->faces + 3 * fi;
        if (q[0] == q[1] || q[1] == q[2] || q[0] == q[2])
            continue;
        if (L->local[q[0]] == NONE || L->local[q[1]] == NONE || L->local[q[2]] == NONE)
            continue;
        for (int c = 0; c < 3; c++)
            L->faces[3 * nf + c] = L->local[q[c]];
        nf++;
    }
    L->diag = mesh_bbox_diagonal(L->rest, n);
    L->r = (mt_solver_roi_t){
        .n = n,
        .rest = L->rest,
        .nbr_offset = L->off,
        .nbr = L->nbr,
        .face_count = nf,
        .faces = L->faces,
        .role = L->role,
        .handle_of = L->hof,
        .handle_count = handle_count,
    };
}

static void lroi_free(lroi_t *L)
{
    free(L->rest);
    free(L->off);
    free(L->nbr);
    free(L->faces);
    free(L->role);
    free(L->hof);
    free(L->global);
    free(L->local);
    memset(L, 0, sizeof *L);
}

/* Grid roles: outer ring BOUNDARY, vertices within `radius` of centre k HANDLE k. */
static void grid_roles(const meshfix_t *f, uint32_t N, const double (*centres)[2], uint32_t k,
                       double radius, uint8_t *role, uint32_t *hid)
{
    for (uint32_t j = 0; j <= N; j++)
        for (uint32_t i = 0; i <= N; i++) {
            uint32_t w = f->t.weld[j * (N + 1) + i];
            role[w] = (i == 0 || j == 0 || i == N || j == N) ? MT_SOLVER_BOUNDARY : MT_SOLVER_FREE;
            hid[w] = NONE;
            if (role[w] == MT_SOLVER_BOUNDARY)
                continue;
            const float *p = wpos(f, w);
            for (uint32_t h = 0; h < k; h++)
                if (hypot(p[0] - centres[h][0], p[1] - centres[h][1]) <= radius) {
                    role[w] = MT_SOLVER_HANDLE;
                    hid[w] = h;
                    break;
                }
        }
}

/* Geodesic ball: the `count` welded vertices nearest to `source` are FREE,
 * their outside 1-ring BOUNDARY. `order` (may be NULL) receives the ball's
 * vertices, nearest first. Returns the ball radius. */
static double *g_sort_dist;
static int by_dist(const void *a, const void *b)
{
    double da = g_sort_dist[*(const uint32_t *)a], db = g_sort_dist[*(const uint32_t *)b];
    return da < db   ? -1
           : da > db ? 1
                     : (*(const uint32_t *)a > *(const uint32_t *)b) -
                           (*(const uint32_t *)a < *(const uint32_t *)b);
}

static double ball_roles(const meshfix_t *f, uint32_t source, uint32_t count, uint8_t *role,
                         uint32_t *hid, uint32_t *order)
{
    uint32_t W = f->t.welded_count;
    double *dist = malloc(sizeof(double) * W);
    uint32_t *idx = malloc(sizeof(uint32_t) * W);
    assert_int_equal(geodesic_dijkstra(&f->t, f->m.positions, source, dist), 0);
    for (uint32_t w = 0; w < W; w++)
        idx[w] = w;
    g_sort_dist = dist;
    qsort(idx, W, sizeof *idx, by_dist);
    for (uint32_t w = 0; w < W; w++) {
        role[w] = OUTSIDE;
        hid[w] = NONE;
    }
    if (count > W)
        count = W;
    for (uint32_t k = 0; k < count; k++)
        role[idx[k]] = MT_SOLVER_FREE;
    for (uint32_t k = 0; k < count; k++) {
        uint32_t w = idx[k];
        for (uint32_t s = f->t.vv_offset[w]; s < f->t.vv_offset[w + 1]; s++)
            if (role[f->t.vv[s]] == OUTSIDE)
                role[f->t.vv[s]] = MT_SOLVER_BOUNDARY;
    }
    double radius = dist[idx[count - 1]];
    if (order)
        memcpy(order, idx, sizeof(uint32_t) * count);
    free(dist);
    free(idx);
    return radius;
}

static double max_diff(const double *a, const double *b, size_t n)
{
    double m = 0.0;
    for (size_t k = 0; k < n; k++)
        m = fmax(m, fabs(a[k] - b[k]));
    return m;
}

static double max_disp(const double *a, const float *rest, size_t n)
{
    double m = 0.0;
    for (size_t k = 0; k < n; k++)
        m = fmax(m, fabs(a[k] - rest[k]));
    return m;
}

static void assert_finite(const double *x, size_t n)
{
    for (size_t k = 0; k < n; k++)
        assert_true(isfinite(x[k]));
}

static void *bind_ok(const lroi_t *L, const mt_solver_options_t *opt)
{
    const mt_solver_vtable_t *vt = solver_laplacian();
    void *st = NULL;
    char err[512] = "";
    int rc = vt->bind(&L->r, opt, &st, err, sizeof err);
    if (rc)
        fail_msg("bind failed (%d): %s", rc, err);
    assert_non_null(st);
    return st;
}

/* ---- the similarity fit -------------------------------------------------- */

static void gauss_solve(double *A, uint32_t n, double *x)
{
    for (uint32_t k = 0; k < n; k++) {
        uint32_t p = k;
        for (uint32_t i = k + 1; i < n; i++)
            if (fabs(A[i * n + k]) > fabs(A[p * n + k]))
                p = i;
        for (uint32_t j = 0; j < n; j++) {
            double s = A[k * n + j];
            A[k * n + j] = A[p * n + j];
            A[p * n + j] = s;
        }
        double s = x[k];
        x[k] = x[p];
        x[p] = s;
        for (uint32_t i = k + 1; i < n; i++) {
            double fct = A[i * n + k] / A[k * n + k];
            for (uint32_t j = k; j < n; j++)
                A[i * n + j] -= fct * A[k * n + j];
            x[i] -= fct * x[k];
        }
    }
    for (uint32_t k = n; k-- > 0;) {
        double s = x[k];
        for (uint32_t j = k + 1; j < n; j++)
            s -= A[k * n + j] * x[j];
        x[k] = s / A[k * n + k];
    }
}

/* (A_iᵀA_i)⁻¹A_iᵀ from the dense 7×7 normal equations, rows [P(p_k) | I3] (thesis eq 3.18). */
static void dense_fit(const double *pts, uint32_t m, double *q7)
{
    uint32_t rows = 3 * m;
    double *A = calloc((size_t)rows * 7, sizeof *A);
    for (uint32_t k = 0; k < m; k++) {
        const double *v = pts + 3 * k;
        double P[3][4] = {{v[0], 0, v[2], -v[1]}, {v[1], -v[2], 0, v[0]}, {v[2], v[1], -v[0], 0}};
        for (int r = 0; r < 3; r++) {
            for (int c = 0; c < 4; c++)
                A[(3 * k + r) * 7 + c] = P[r][c];
            A[(3 * k + r) * 7 + 4 + r] = 1.0;
        }
    }
    for (uint32_t col = 0; col < rows; col++) {
        double N[49], x[7];
        for (int i = 0; i < 7; i++) {
            for (int j = 0; j < 7; j++) {
                double s = 0.0;
                for (uint32_t r = 0; r < rows; r++)
                    s += A[r * 7 + i] * A[r * 7 + j];
                N[i * 7 + j] = s;
            }
            x[i] = A[col * 7 + i];
        }
        gauss_solve(N, 7, x);
        for (int i = 0; i < 7; i++)
            q7[i * rows + col] = x[i];
    }
    free(A);
}

static void test_laplacian_ring_fit_matches_dense(void **state)
{
    (void)state;
    const uint32_t m = 7;
    double pts[21];
    for (uint32_t k = 0; k < m; k++) {
        double a = 2 * M_PI * k / (m - 1);
        pts[3 * k] = 10.0 + (k ? cos(a) : 0.1);
        pts[3 * k + 1] = -3.0 + (k ? sin(a) * 0.8 : 0.05);
        pts[3 * k + 2] = 2.0 + (k ? 0.3 * sin(3 * a) : 0.4);
    }
    double q[4 * 21], q7[7 * 21];
    assert_int_equal(laplacian_ring_fit(pts, m, q), 0);
    dense_fit(pts, m, q7);
    double scale = 0.0, err = 0.0;
    for (int k = 0; k < 4 * 21; k++) {
        scale = fmax(scale, fabs(q7[k]));
        err = fmax(err, fabs(q[k] - q7[k]));
    }
    fprintf(stderr, "ring fit vs dense 7x7: max diff %.3g (scale %.3g)\n", err, scale);
    assert_true(err <= 1e-10 * scale);

    /* A rotated, scaled, translated ring gives back s and h exactly. */
    double b[21], s0 = 1.3, h0[3] = {0.02, -0.05, 0.01};
    for (uint32_t k = 0; k < m; k++) {
        const double *v = pts + 3 * k;
        double hv[3] = {h0[1] * v[2] - h0[2] * v[1], h0[2] * v[0] - h0[0] * v[2],
                        h0[0] * v[1] - h0[1] * v[0]};
        for (int r = 0; r < 3; r++)
            b[3 * k + r] = s0 * v[r] + hv[r] + 0.7 * (r + 1);
    }
    double sh[4] = {0, 0, 0, 0};
    for (int r = 0; r < 4; r++)
        for (int c = 0; c < 21; c++)
            sh[r] += q[r * 21 + c] * b[c];
    assert_true(fabs(sh[0] - s0) < 1e-12 && fabs(sh[1] - h0[0]) < 1e-12 &&
                fabs(sh[2] - h0[1]) < 1e-12 && fabs(sh[3] - h0[2]) < 1e-12);

    /* Collinear ring: regularised (pseudo-inverse), finite, scale still exact. */
    for (uint32_t k = 0; k < m; k++)
        for (int r = 0; r < 3; r++)
            pts[3 * k + r] = 1.0 + (double)k * (r + 1) * 0.1;
    assert_int_equal(laplacian_ring_fit(pts, m, q), 1);
    for (int k = 0; k < 4 * 21; k++)
        assert_true(isfinite(q[k]));
    double s = 0.0;
    for (int c = 0; c < 21; c++)
        s += q[c] * 2.0 * pts[c];
    assert_true(fabs(s - 2.0) < 1e-12);
    /* Collapsed ring: Q = 0. */
    for (int k = 0; k < 21; k++)
        pts[k] = 5.0;
    assert_int_equal(laplacian_ring_fit(pts, m, q), 1);
    for (int k = 0; k < 4 * 21; k++)
        assert_true(q[k] == 0.0);
    pts[4] = NAN;
    assert_int_equal(laplacian_ring_fit(pts, m, q), MT_ERR_INVALID);
    assert_int_equal(laplacian_ring_fit(NULL, m, q), MT_ERR_INVALID);
}

/* ---- grid ROIs ------------------------------------------------------------ */

#define GN 16
static const double k_centres[4][2] = {{0.5, 0.5}, {0.27, 0.7}, {0.72, 0.3}, {0.3, 0.3}};

static void grid_roi(meshfix_t *f, lroi_t *L, uint32_t handles, double radius)
{
    make_grid(f, GN);
    uint32_t W = f->t.welded_count;
    uint8_t *role = malloc(W);
    uint32_t *hid = malloc(sizeof(uint32_t) * W);
    grid_roles(f, GN, k_centres, handles, radius, role, hid);
    lroi_build(L, f, role, hid, handles);
    free(role);
    free(hid);
}

static void test_laplacian_zero_translation_is_rest(void **state)
{
    (void)state;
    const mt_solver_vtable_t *vt = solver_laplacian();
    for (int cot = 0; cot < 2; cot++)
        for (int soft = 0; soft < 2; soft++) {
            meshfix_t f;
            lroi_t L;
            grid_roi(&f, &L, 2, 0.08);
            mt_solver_options_t opt = {.weights = (uint32_t)cot, .soft_handles = (uint32_t)soft};
            void *st = bind_ok(&L, &opt);
            uint32_t n = L.r.n;
            float t[6] = {0};
            float *out = malloc(sizeof(float) * 3 * n);
            char err[256];
            assert_int_equal(vt->solve(st, t, out, err, sizeof err), 0);
            assert_memory_equal(out, L.rest, sizeof(float) * 3 * n); /* exactly */
            double td[6] = {0}, *x = malloc(sizeof(double) * 3 * n);
            assert_int_equal(laplacian_solve_d(st, td, x, LAPLACIAN_PATH_BACKSUB, NULL), 0);
            double e = max_disp(x, L.rest, 3 * (size_t)n) / L.diag;
            fprintf(stderr,
                    "cot=%d soft=%d: back substitution at t=0 is %.3g of the diagonal from rest\n",
                    cot, soft, e);
            assert_true(e <= 1e-6);
            vt->release(st);
            free(out);
            free(x);
            lroi_free(&L);
            meshfix_free(&f);
        }
}

static void test_laplacian_handles_on_target(void **state)
{
    (void)state;
    const mt_solver_vtable_t *vt = solver_laplacian();
    meshfix_t f;
    lroi_t L;
    grid_roi(&f, &L, 2, 0.08);
    void *st = bind_ok(&L, NULL);
    uint32_t n = L.r.n;
    float t[6] = {0.1f, 0.2f, -0.05f, -0.1f, 0.0f, 0.3f};
    float *out = malloc(sizeof(float) * 3 * n);
    assert_int_equal(vt->solve(st, t, out, NULL, 0), 0);
    uint32_t moved = 0;
    for (uint32_t v = 0; v < n; v++)
        for (int r = 0; r < 3; r++) {
            float o = out[3 * v + r], p = L.rest[3 * v + r];
            assert_true(isfinite(o));
            if (L.role[v] == MT_SOLVER_HANDLE)
                assert_true(o == (float)((double)p + t[3 * L.hof[v] + r]));
            else if (L.role[v] == MT_SOLVER_BOUNDARY)
                assert_true(o == p);
            else
                moved += fabsf(o - p) > 1e-4f;
        }
    assert_true(moved > n / 4);
    /* The double path agrees with the float one. */
    double td[6], *x = malloc(sizeof(double) * 3 * n);
    for (int k = 0; k < 6; k++)
        td[k] = t[k];
    assert_int_equal(laplacian_solve_d(st, td, x, LAPLACIAN_PATH_RESPONSE, NULL), 0);
    for (size_t k = 0; k < 3 * (size_t)n; k++)
        assert_true(fabs(x[k] - out[k]) <= 1e-6 * L.diag);
    mt_solver_stats_t s;
    vt->stats(st, &s);
    assert_true(s.factor_nonzeros > 0);
    assert_true(s.seconds_assemble >= 0 && s.seconds_analyze >= 0 && s.seconds_factorize >= 0 &&
                s.seconds_response >= 0);
    laplacian_info_t info;
    laplacian_get_info(st, &info);
    assert_int_equal(info.prebound, 0);
    assert_true(info.handle_vertices >= 2);
    assert_string_equal(info.note, "");
    vt->release(st);
    vt->release(NULL);
    free(out);
    free(x);
    lroi_free(&L);
    meshfix_free(&f);
}

/* Response and back substitution agree to 1e-9 of the displacement. */
static void check_paths_agree(void *st, const lroi_t *L, uint32_t handles, const char *what)
{
    uint32_t n = L->r.n;
    double td[12], *a = malloc(sizeof(double) * 3 * n), *b = malloc(sizeof(double) * 3 * n);
    for (uint32_t k = 0; k < 3 * handles; k++)
        td[k] = 0.2 * sin(1.7 * k + 0.3);
    assert_int_equal(laplacian_solve_d(st, td, a, LAPLACIAN_PATH_RESPONSE, NULL), 0);
    mt_diag_t d = {{0}};
    int rc = laplacian_solve_d(st, td, b, LAPLACIAN_PATH_BACKSUB, &d);
    if (rc)
        fail_msg("%s: back substitution: %s", what, d.msg);
    assert_finite(a, 3 * (size_t)n);
    double disp = max_disp(a, L->rest, 3 * (size_t)n), e = max_diff(a, b, 3 * (size_t)n);
    fprintf(stderr, "%s: response vs back substitution %.3g (relative %.3g)\n", what, e, e / disp);
    assert_true(disp > 0.0);
    assert_true(e <= 1e-9 * disp);
    free(a);
    free(b);
}

static void test_laplacian_response_equals_backsub(void **state)
{
    (void)state;
    const mt_solver_vtable_t *vt = solver_laplacian();
    for (int cot = 0; cot < 2; cot++)
        for (int soft = 0; soft < 2; soft++)
            for (uint32_t handles = 1; handles <= 4; handles += 3) {
                meshfix_t f;
                lroi_t L;
                grid_roi(&f, &L, handles, 0.07);
                mt_solver_options_t opt = {.weights = (uint32_t)cot,
                                           .soft_handles = (uint32_t)soft,
                                           .handle_weight = soft ? 10.0f : 0.0f};
                void *st = bind_ok(&L, &opt);
                char what[96];
                snprintf(what, sizeof what, "grid cot=%d soft=%d handles=%u", cot, soft, handles);
                check_paths_agree(st, &L, handles, what);
                vt->release(st);
                lroi_free(&L);
                meshfix_free(&f);
            }
}

/* Rigid motions and scalings of every constraint are reproduced exactly:
 * they are zeros of the energy (T_i has translation and scale). */
static void test_laplacian_similarity_identities(void **state)
{
    (void)state;
    const mt_solver_vtable_t *vt = solver_laplacian();
    for (uint32_t handles = 0; handles <= 1; handles++)
        for (int cot = 0; cot < 2; cot++) {
            meshfix_t f;
            lroi_t L;
            grid_roi(&f, &L, handles, 0.08);
            mt_solver_options_t opt = {.weights = (uint32_t)cot};
            void *st = bind_ok(&L, &opt);
            uint32_t n = L.r.n;
            double *tg = malloc(sizeof(double) * 3 * n), *x = malloc(sizeof(double) * 3 * n);
            const double t[3] = {0.3, -0.2, 0.45}, s = 1.7, p[3] = {0.4, 0.1, -0.3};
            for (int kind = 0; kind < 2; kind++) {
                for (uint32_t v = 0; v < n; v++)
                    for (int r = 0; r < 3; r++)
                        tg[3 * v + r] = kind == 0 ? L.rest[3 * v + r] + t[r]
                                                  : s * (L.rest[3 * v + r] - p[r]) + p[r];
                mt_diag_t d = {{0}};
                if (laplacian_solve_targets_d(st, tg, x, &d))
                    fail_msg("solve_targets: %s", d.msg);
                double e = max_diff(x, tg, 3 * (size_t)n) / L.diag;
                fprintf(stderr, "grid handles=%u cot=%d %s: error %.3g of the diagonal\n", handles,
                        cot, kind == 0 ? "translation" : "scaling", e);
                assert_true(e <= 1e-9);
            }
            vt->release(st);
            free(tg);
            free(x);
            lroi_free(&L);
            meshfix_free(&f);
        }

    /* A closed mesh bounded only by handles: translating every handle by t
     * translates the ROI by t, on the per-frame response path. */
    meshfix_t f;
    make_capsule(&f, 24, 16);
    uint32_t W = f.t.welded_count;
    uint8_t *role = malloc(W);
    uint32_t *hid = malloc(sizeof(uint32_t) * W);
    for (uint32_t w = 0; w < W; w++) {
        role[w] = MT_SOLVER_FREE;
        hid[w] = NONE;
    }
    /* Handles: the two poles and their 1-rings (the capsule's first and last vertices). */
    uint32_t poles[2] = {f.t.weld[0], f.t.weld[f.m.vertex_count - 1]};
    for (uint32_t h = 0; h < 2; h++) {
        role[poles[h]] = MT_SOLVER_HANDLE;
        hid[poles[h]] = h;
        for (uint32_t s = f.t.vv_offset[poles[h]]; s < f.t.vv_offset[poles[h] + 1]; s++) {
            role[f.t.vv[s]] = MT_SOLVER_HANDLE;
            hid[f.t.vv[s]] = h;
        }
    }
    lroi_t L;
    lroi_build(&L, &f, role, hid, 2);
    void *st = bind_ok(&L, NULL);
    uint32_t n = L.r.n;
    float t[6] = {0.25f, -0.5f, 1.0f, 0.25f, -0.5f, 1.0f};
    float *out = malloc(sizeof(float) * 3 * n);
    assert_int_equal(vt->solve(st, t, out, NULL, 0), 0);
    double e = 0.0;
    for (uint32_t v = 0; v < n; v++)
        for (int r = 0; r < 3; r++)
            e = fmax(e, fabs(out[3 * v + r] - (L.rest[3 * v + r] + t[r])));
    fprintf(stderr, "capsule, all handles translated: error %.3g of the diagonal\n", e / L.diag);
    assert_true(e <= 1e-6 * L.diag);
    check_paths_agree(st, &L, 2, "capsule two handles");
    vt->release(st);
    free(out);
    free(role);
    free(hid);
    lroi_free(&L);
    meshfix_free(&f);
}

/* set_handles on a prebound ROI (Schur complement) equals a fresh bind. */
static void compare_states(void *a, void *b, const lroi_t *L, uint32_t handles, const char *what)
{
    uint32_t n = L->r.n;
    double td[12], *xa = malloc(sizeof(double) * 3 * n), *xb = malloc(sizeof(double) * 3 * n);
    for (uint32_t k = 0; k < 3 * handles; k++)
        td[k] = 0.15 * cos(0.9 * k + 0.2);
    assert_int_equal(laplacian_solve_d(a, td, xa, LAPLACIAN_PATH_RESPONSE, NULL), 0);
    assert_int_equal(laplacian_solve_d(b, td, xb, LAPLACIAN_PATH_RESPONSE, NULL), 0);
    double disp = max_disp(xb, L->rest, 3 * (size_t)n), e = max_diff(xa, xb, 3 * (size_t)n);
    fprintf(stderr, "%s: set_handles vs fresh bind %.3g (relative %.3g)\n", what, e, e / disp);
    assert_true(disp > 0.0 && e <= 1e-9 * disp);
    free(xa);
    free(xb);
}

static uint32_t handle_vertices(const lroi_t *L)
{
    uint32_t m = 0;
    for (uint32_t v = 0; v < L->r.n; v++)
        m += L->hof[v] != NONE;
    return m;
}

static void test_laplacian_set_handles_equals_bind(void **state)
{
    (void)state;
    const mt_solver_vtable_t *vt = solver_laplacian();
    for (int soft = 0; soft < 2; soft++) {
        mt_solver_options_t opt = {.soft_handles = (uint32_t)soft};
        meshfix_t f0, f1, f2, f3;
        lroi_t L0, L1, L2, L3;
        grid_roi(&f0, &L0, 0, 0.0);  /* no handle: prebound */
        grid_roi(&f1, &L1, 2, 0.04); /* two small handles: Schur */
        grid_roi(&f2, &L2, 1, 0.04); /* one small handle: Schur */
        grid_roi(&f3, &L3, 4, 0.12); /* four big handles: a direct factor is cheaper */
        void *pre = bind_ok(&L0, &opt);
        laplacian_info_t info;
        laplacian_get_info(pre, &info);
        assert_int_equal(info.prebound, 1);
        char err[512] = "";
        /* Small, small, big (direct, prebound factor kept), small again. */
        const lroi_t *seq[4] = {&L1, &L2, &L3, &L1};
        const int expect_schur[4] = {1, 1, 0, 1};
        for (int round = 0; round < 4; round++) {
            const lroi_t *Lk = seq[round];
            uint32_t hk = Lk->r.handle_count;
            int rc = vt->set_handles(pre, Lk->hof, hk, err, sizeof err);
            if (rc)
                fail_msg("set_handles: %s", err);
            laplacian_get_info(pre, &info);
            mt_solver_stats_t s;
            vt->stats(pre, &s);
            fprintf(stderr, "soft=%d set_handles %u handles / %u vertices: %s, factorize %.3f ms\n",
                    soft, hk, handle_vertices(Lk),
                    info.prebound ? "Schur on the prebound factor" : "direct factor",
                    1e3 * s.seconds_factorize);
            assert_int_equal(info.prebound, expect_schur[round]);
            assert_int_equal(info.refactored, !expect_schur[round]);
            assert_true(expect_schur[round] ? s.seconds_factorize == 0.0
                                            : s.seconds_factorize > 0.0);
            void *fresh = bind_ok(Lk, &opt);
            char what[64];
            snprintf(what, sizeof what, "soft=%d %u handles round %d", soft, hk, round);
            compare_states(pre, fresh, Lk, hk, what);
            check_paths_agree(pre, Lk, hk, what);

            /* A state bound with handles factors N_PP once for a small set,
             * then is Schur-only. */
            if (expect_schur[round]) {
                const lroi_t *Lo = Lk == &L1 ? &L2 : &L1;
                assert_int_equal(
                    vt->set_handles(fresh, Lo->hof, Lo->r.handle_count, err, sizeof err), 0);
                laplacian_get_info(fresh, &info);
                assert_int_equal(info.refactored, 1);
                assert_int_equal(info.prebound, 1);
                assert_int_equal(vt->set_handles(fresh, Lk->hof, hk, err, sizeof err), 0);
                laplacian_get_info(fresh, &info);
                assert_int_equal(info.refactored, 0);
                compare_states(pre, fresh, Lk, hk, what);
            }
            vt->release(fresh);
        }
        /* Releasing every handle: rest again. */
        assert_int_equal(vt->set_handles(pre, NULL, 0, err, sizeof err), 0);
        float *out = malloc(sizeof(float) * 3 * L0.r.n);
        assert_int_equal(vt->solve(pre, NULL, out, err, sizeof err), 0);
        assert_memory_equal(out, L0.rest, sizeof(float) * 3 * L0.r.n);

        /* Refusals leave a usable state. */
        uint32_t *bad = malloc(sizeof(uint32_t) * L0.r.n);
        memcpy(bad, L1.hof, sizeof(uint32_t) * L0.r.n);
        uint32_t bv = 0;
        while (L0.role[bv] != MT_SOLVER_BOUNDARY)
            bv++;
        bad[bv] = 0;
        assert_int_equal(vt->set_handles(pre, bad, 2, err, sizeof err), MT_ERR_INVALID);
        assert_non_null(strstr(err, "BOUNDARY"));
        bad[bv] = NONE;
        assert_int_equal(vt->set_handles(pre, bad, 1, err, sizeof err), MT_ERR_INVALID);
        assert_non_null(strstr(err, "handle 1"));
        assert_int_equal(vt->set_handles(pre, bad, 3, err, sizeof err), MT_ERR_INVALID);
        assert_non_null(strstr(err, "handle 2 has no vertex"));
        assert_int_equal(vt->solve(pre, NULL, out, err, sizeof err), 0);
        assert_memory_equal(out, L0.rest, sizeof(float) * 3 * L0.r.n);
        free(bad);
        free(out);
        vt->release(pre);
        lroi_free(&L0);
        lroi_free(&L1);
        lroi_free(&L2);
        lroi_free(&L3);
        meshfix_free(&f0);
        meshfix_free(&f1);
        meshfix_free(&f2);
        meshfix_free(&f3);
    }
}

/* ---- ill-posed ROIs and bad input ----------------------------------------- */

static int bind_err(const lroi_t *L, const mt_solver_options_t *opt, char *err, size_t len)
{
    void *st = (void *)1;
    int rc = solver_laplacian()->bind(&L->r, opt, &st, err, len);
    if (rc == 0)
        solver_laplacian()->release(st);
    else
        assert_null(st);
    fprintf(stderr, "bind refused (%d): %s\n", rc, err);
    return rc;
}

static void test_laplacian_ill_posed(void **state)
{
    (void)state;
    const mt_solver_vtable_t *vt = solver_laplacian();
    char err[512];
    meshfix_t f;
    make_capsule(&f, 12, 10);
    uint32_t W = f.t.welded_count;
    uint8_t *role = malloc(W);
    uint32_t *hid = malloc(sizeof(uint32_t) * W);
    for (uint32_t w = 0; w < W; w++) {
        role[w] = MT_SOLVER_FREE;
        hid[w] = NONE;
    }
    lroi_t L;
    /* No constrained vertex at all. */
    lroi_build(&L, &f, role, hid, 0);
    assert_int_equal(bind_err(&L, NULL, err, sizeof err), MT_ERR_INVALID);
    assert_non_null(strstr(err, "nothing holds them"));
    lroi_free(&L);
    /* One or two handle vertices: free to rotate about their line. */
    role[0] = MT_SOLVER_HANDLE, hid[0] = 0;
    lroi_build(&L, &f, role, hid, 1);
    assert_int_equal(bind_err(&L, NULL, err, sizeof err), MT_ERR_INVALID);
    assert_non_null(strstr(err, "one line"));
    lroi_free(&L);
    role[W - 1] = MT_SOLVER_HANDLE, hid[W - 1] = 1;
    lroi_build(&L, &f, role, hid, 2);
    assert_int_equal(bind_err(&L, NULL, err, sizeof err), MT_ERR_INVALID);
    assert_non_null(strstr(err, "one line"));
    mt_solver_options_t soft = {.soft_handles = 1};
    assert_int_equal(bind_err(&L, &soft, err, sizeof err), MT_ERR_INVALID);
    lroi_free(&L);
    free(role);
    free(hid);
    meshfix_free(&f);

    /* No FREE vertex at all (every inner vertex a handle): allowed, trivial. */
    {
        meshfix_t gf;
        lroi_t GL;
        grid_roi(&gf, &GL, 1, 2.0);
        void *s1 = bind_ok(&GL, NULL);
        laplacian_info_t info;
        laplacian_get_info(s1, &info);
        assert_int_equal(info.unknowns, 0);
        float t[3] = {0.1f, 0.2f, 0.3f}, *out = malloc(sizeof(float) * 3 * GL.r.n);
        assert_int_equal(vt->solve(s1, t, out, err, sizeof err), 0);
        for (uint32_t v = 0; v < GL.r.n; v++)
            for (int r = 0; r < 3; r++)
                assert_true(out[3 * v + r] == (GL.role[v] == MT_SOLVER_HANDLE
                                                   ? (float)((double)GL.rest[3 * v + r] + t[r])
                                                   : GL.rest[3 * v + r]));
        check_paths_agree(s1, &GL, 1, "no free vertex");
        /* set_handles still works (prebinding the inner vertices). */
        uint32_t *none = malloc(sizeof(uint32_t) * GL.r.n);
        for (uint32_t v = 0; v < GL.r.n; v++)
            none[v] = NONE;
        none[GL.local[gf.t.weld[8 * (GN + 1) + 8]]] = 0;
        assert_int_equal(vt->set_handles(s1, none, 1, err, sizeof err), 0);
        check_paths_agree(s1, &GL, 1, "after set_handles");
        free(none);
        free(out);
        vt->release(s1);
        lroi_free(&GL);
        meshfix_free(&gf);
    }

    /* Bad input, each with a message naming the field. */
    lroi_t G;
    meshfix_t g;
    grid_roi(&g, &G, 1, 0.08);
    mt_solver_options_t o = {.weights = 7};
    assert_int_equal(bind_err(&G, &o, err, sizeof err), MT_ERR_INVALID);
    assert_non_null(strstr(err, "weights"));
    o = (mt_solver_options_t){.soft_handles = 3};
    assert_int_equal(bind_err(&G, &o, err, sizeof err), MT_ERR_INVALID);
    o = (mt_solver_options_t){.handle_weight = -1.0f};
    assert_int_equal(bind_err(&G, &o, err, sizeof err), MT_ERR_INVALID);
    assert_non_null(strstr(err, "handle_weight"));
    uint32_t hv = 0;
    while (G.role[hv] != MT_SOLVER_HANDLE)
        hv++;
    G.role[hv] = 9;
    assert_int_equal(bind_err(&G, NULL, err, sizeof err), MT_ERR_INVALID);
    assert_non_null(strstr(err, "role"));
    G.role[hv] = MT_SOLVER_FREE;
    assert_int_equal(bind_err(&G, NULL, err, sizeof err), MT_ERR_INVALID);
    assert_non_null(strstr(err, "handle_of"));
    G.role[hv] = MT_SOLVER_HANDLE;
    G.r.handle_count = 2;
    assert_int_equal(bind_err(&G, NULL, err, sizeof err), MT_ERR_INVALID);
    assert_non_null(strstr(err, "handle 1 has no vertex"));
    G.r.handle_count = 1;
    float keep = G.rest[3 * hv];
    G.rest[3 * hv] = NAN;
    assert_int_equal(bind_err(&G, NULL, err, sizeof err), MT_ERR_INVALID);
    assert_non_null(strstr(err, "not finite"));
    G.rest[3 * hv] = keep;
    uint32_t s0 = G.off[hv], t0 = G.nbr[s0];
    G.nbr[s0] = G.nbr[s0 + 1];
    assert_int_equal(bind_err(&G, NULL, err, sizeof err), MT_ERR_INVALID);
    assert_non_null(strstr(err, "neighbour list"));
    G.nbr[s0] = t0;
    o = (mt_solver_options_t){.weights = MT_SOLVER_WEIGHTS_COTAN};
    uint32_t fc = G.r.face_count;
    G.r.face_count = 0;
    assert_int_equal(bind_err(&G, &o, err, sizeof err), MT_ERR_INVALID);
    assert_non_null(strstr(err, "faces"));
    G.r.face_count = fc;
    void *st = (void *)1;
    assert_int_equal(vt->bind(NULL, NULL, &st, err, sizeof err), MT_ERR_INVALID);
    assert_null(st);
    /* Non-finite translations are refused per frame. */
    st = bind_ok(&G, NULL);
    float t[3] = {0.0f, NAN, 0.0f}, *out = malloc(sizeof(float) * 3 * G.r.n);
    assert_int_equal(vt->solve(st, t, out, err, sizeof err), MT_ERR_INVALID);
    assert_non_null(strstr(err, "not finite"));
    assert_int_equal(vt->solve(st, NULL, out, err, sizeof err), MT_ERR_INVALID);
    vt->release(st);
    free(out);
    lroi_free(&G);
    meshfix_free(&g);
}

/* Degenerate 1-rings are regularised, reported, and never give NaN. */
static void test_laplacian_degenerate_rings(void **state)
{
    (void)state;
    const mt_solver_vtable_t *vt = solver_laplacian();
    for (int kind = 0; kind < 2; kind++)
        for (int cot = 0; cot < 2; cot++) {
            meshfix_t f;
            lroi_t L;
            grid_roi(&f, &L, 1, 0.08);
            /* The free vertex at grid (4, 4) and its 1-ring: collapsed to a
             * point (kind 0) or laid on a line (kind 1). */
            uint32_t c = L.local[f.t.weld[4 * (GN + 1) + 4]];
            assert_int_equal(L.role[c], MT_SOLVER_FREE);
            float p[3] = {L.rest[3 * c], L.rest[3 * c + 1], L.rest[3 * c + 2]};
            for (uint32_t s = L.off[c]; s <= L.off[c + 1]; s++) {
                uint32_t v = s < L.off[c + 1] ? L.nbr[s] : c;
                float a = kind == 0 ? 0.0f : 0.02f * (float)(s - L.off[c]);
                L.rest[3 * v] = p[0] + a, L.rest[3 * v + 1] = p[1] + a,
                           L.rest[3 * v + 2] = p[2] + 0.5f * a;
            }
            mt_solver_options_t opt = {.weights = (uint32_t)cot};
            void *st = bind_ok(&L, &opt);
            laplacian_info_t info;
            laplacian_get_info(st, &info);
            fprintf(stderr, "degenerate kind %d cot %d: %s\n", kind, cot, info.note);
            assert_true(info.degenerate_rings >= 1);
            assert_true(strlen(info.note) > 0);
            float t[3] = {0.05f, 0.1f, 0.2f}, zero[3] = {0};
            float *out = malloc(sizeof(float) * 3 * L.r.n);
            assert_int_equal(vt->solve(st, t, out, NULL, 0), 0);
            for (size_t k = 0; k < 3 * (size_t)L.r.n; k++)
                assert_true(isfinite(out[k]));
            assert_int_equal(vt->solve(st, zero, out, NULL, 0), 0);
            assert_memory_equal(out, L.rest, sizeof(float) * 3 * L.r.n);
            check_paths_agree(st, &L, 1, "degenerate ring");
            vt->release(st);
            free(out);
            lroi_free(&L);
            meshfix_free(&f);
        }
}

/* ---- Spot ----------------------------------------------------------------- */

static void load_spot(meshfix_t *f)
{
    mt_diag_t d = {{0}};
    memset(f, 0, sizeof *f);
    if (mesh_load(mt_test_shared(SPOT), &f->m, &d))
        fail_msg("%s", d.msg);
    assert_int_equal(mesh_topology_build(&f->m, &f->t), 0);
}

/* Rotating every constraint by 30° about a point: the linearised T_i cannot
 * follow, the part shrinks (DESIGN §3.4 measured 1.4e-2 of the diagonal on a
 * 134-vertex ROI of Spot). Documented, not hidden. */
static void test_laplacian_rotation_distortion_spot(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED(SPOT);
    meshfix_t f;
    load_spot(&f);
    uint32_t W = f.t.welded_count;
    uint8_t *role = malloc(W);
    uint32_t *hid = malloc(sizeof(uint32_t) * W);
    const uint32_t sources[3] = {0, 300, 600};
    for (int si = 0; si < 3; si++) {
        ball_roles(&f, sources[si] % W, 134, role, hid, NULL);
        lroi_t L;
        lroi_build(&L, &f, role, hid, 0);
        void *st = bind_ok(&L, NULL);
        uint32_t n = L.r.n;
        double c[3] = {0, 0, 0};
        for (uint32_t v = 0; v < n; v++)
            for (int r = 0; r < 3; r++)
                c[r] += L.rest[3 * v + r] / n;
        const double ang = 30.0 * M_PI / 180.0, ax[3] = {0.0, 0.0, 1.0};
        double R[3][3];
        double cs = cos(ang), sn = sin(ang), tt = 1 - cs;
        R[0][0] = tt * ax[0] * ax[0] + cs, R[0][1] = tt * ax[0] * ax[1] - sn * ax[2],
        R[0][2] = tt * ax[0] * ax[2] + sn * ax[1];
        R[1][0] = tt * ax[0] * ax[1] + sn * ax[2], R[1][1] = tt * ax[1] * ax[1] + cs,
        R[1][2] = tt * ax[1] * ax[2] - sn * ax[0];
        R[2][0] = tt * ax[0] * ax[2] - sn * ax[1], R[2][1] = tt * ax[1] * ax[2] + sn * ax[0],
        R[2][2] = tt * ax[2] * ax[2] + cs;
        double *tg = malloc(sizeof(double) * 3 * n), *x = malloc(sizeof(double) * 3 * n);
        for (uint32_t v = 0; v < n; v++)
            for (int r = 0; r < 3; r++) {
                double s = c[r];
                for (int k = 0; k < 3; k++)
                    s += R[r][k] * (L.rest[3 * v + k] - c[k]);
                tg[3 * v + r] = s;
            }
        mt_diag_t d = {{0}};
        if (laplacian_solve_targets_d(st, tg, x, &d))
            fail_msg("%s", d.msg);
        double emax = 0.0, esum = 0.0;
        uint32_t nfree = 0;
        for (uint32_t v = 0; v < n; v++) {
            if (L.role[v] != MT_SOLVER_FREE)
                continue;
            double e2 = 0.0;
            for (int r = 0; r < 3; r++)
                e2 += (x[3 * v + r] - tg[3 * v + r]) * (x[3 * v + r] - tg[3 * v + r]);
            emax = fmax(emax, sqrt(e2));
            esum += e2;
            nfree++;
        }
        double mdiag = mesh_bbox_diagonal(f.m.positions, f.m.vertex_count);
        double erms = sqrt(esum / nfree);
        fprintf(
            stderr,
            "Spot ball at vertex %u (%u free + %u boundary): 30 deg rotation about z through its "
            "centroid, linearised error max %.3g / rms %.3g of the mesh diagonal (max %.3g / rms "
            "%.3g of the ROI's own diagonal)\n",
            sources[si] % W, nfree, n - nfree, emax / mdiag, erms / mdiag, emax / L.diag,
            erms / L.diag);
        assert_true(emax / mdiag > 1e-4);
        assert_true(emax / mdiag < 5e-2);
        solver_laplacian()->release(st);
        free(tg);
        free(x);
        lroi_free(&L);
    }
    free(role);
    free(hid);
    meshfix_free(&f);
}

/* A geodesic ball on a real mesh, with handles, every path and option. */
static void test_laplacian_spot_ball(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED(SPOT);
    const mt_solver_vtable_t *vt = solver_laplacian();
    meshfix_t f;
    load_spot(&f);
    uint32_t W = f.t.welded_count;
    uint8_t *role = malloc(W);
    uint32_t *hid = malloc(sizeof(uint32_t) * W);
    uint32_t *order = malloc(sizeof(uint32_t) * W);
    ball_roles(&f, 100, 300, role, hid, order);
    for (uint32_t k = 0; k < 6; k++) { /* the 6 vertices nearest the centre: handle 0 */
        role[order[k]] = MT_SOLVER_HANDLE;
        hid[order[k]] = 0;
    }
    lroi_t L;
    lroi_build(&L, &f, role, hid, 1);
    for (int cot = 0; cot < 2; cot++)
        for (int soft = 0; soft < 2; soft++) {
            mt_solver_options_t opt = {.weights = (uint32_t)cot, .soft_handles = (uint32_t)soft};
            void *st = bind_ok(&L, &opt);
            uint32_t n = L.r.n;
            float t0[3] = {0}, t[3] = {0.05f, 0.08f, -0.02f};
            float *out = malloc(sizeof(float) * 3 * n);
            assert_int_equal(vt->solve(st, t0, out, NULL, 0), 0);
            assert_memory_equal(out, L.rest, sizeof(float) * 3 * n);
            assert_int_equal(vt->solve(st, t, out, NULL, 0), 0);
            double herr = 0.0;
            for (uint32_t v = 0; v < n; v++) {
                for (int r = 0; r < 3; r++) {
                    assert_true(isfinite(out[3 * v + r]));
                    if (L.role[v] == MT_SOLVER_HANDLE)
                        herr = fmax(herr, fabs(out[3 * v + r] - (L.rest[3 * v + r] + t[r])));
                    if (L.role[v] == MT_SOLVER_BOUNDARY)
                        assert_true(out[3 * v + r] == L.rest[3 * v + r]);
                }
            }
            fprintf(stderr, "Spot ball cot=%d soft=%d: handle error %.3g of the diagonal\n", cot,
                    soft, herr / L.diag);
            if (!soft)
                assert_true(herr == 0.0);
            else
                assert_true(herr < 0.1 * 0.1); /* soft: close to, not on, the target */
            char what[64];
            snprintf(what, sizeof what, "Spot ball cot=%d soft=%d", cot, soft);
            check_paths_agree(st, &L, 1, what);
            vt->release(st);
            free(out);
        }
    free(role);
    free(hid);
    free(order);
    lroi_free(&L);
    meshfix_free(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_laplacian_ring_fit_matches_dense),
        cmocka_unit_test(test_laplacian_zero_translation_is_rest),
        cmocka_unit_test(test_laplacian_handles_on_target),
        cmocka_unit_test(test_laplacian_response_equals_backsub),
        cmocka_unit_test(test_laplacian_similarity_identities),
        cmocka_unit_test(test_laplacian_set_handles_equals_bind),
        cmocka_unit_test(test_laplacian_ill_posed),
        cmocka_unit_test(test_laplacian_degenerate_rings),
        cmocka_unit_test(test_laplacian_rotation_distortion_spot),
        cmocka_unit_test(test_laplacian_spot_ball),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
