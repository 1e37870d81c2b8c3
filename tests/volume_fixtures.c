/* Fixtures of tests/test_volume.c (volume_fixtures.h): meshes, ROIs, bind and check helpers. */
#include "volume_fixtures.h"

#include "helpers.h"

#include "core/error.h"
#include "core/sort.h"
#include "mesh/geodesic.h"
#include "mesh/generate.h"
#include "mesh/io.h"
#include "solver/laplacian.h"
#include "solver/registry.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void assert_close(double got, double want, double rel, const char *what)
{
    double scale = fabs(want) > 0.0 ? fabs(want) : 1.0;
    if (!(fabs(got - want) <= rel * scale))
        fail_msg("%s: got %.17g, want %.17g (tolerance %g relative)", what, got, want, rel);
}

/* ---- mesh fixtures ---------------------------------------------------------- */


void fixture_from_mesh(fixture_t *f)
{
    assert_int_equal(mesh_topology_build(&f->m, &f->t), 0);
    volume_mesh_desc_t vd = {.topology = &f->t, .positions = f->m.positions};
    mt_diag_t d = {{0}};
    int err = volume_mesh_create(&vd, &f->vm, &d);
    if (err)
        fail_msg("volume_mesh_create: %s (%s)", d.msg, mt_err_name(err));
}

void fixture_free(fixture_t *f)
{
    volume_mesh_destroy(&f->vm);
    mesh_topology_free(&f->t);
    mesh_free(&f->m);
}

/* A UV sphere of radius `rad` at `c`: north pole, `rings` rings of `segs`
 * vertices, south pole; faces counter-clockwise seen from outside. Vertices
 * and faces are appended at vbase / fbase of m (already allocated). */
void uv_sphere(mesh_t *m, uint32_t vbase, uint32_t fbase, uint32_t rings, uint32_t segs,
               float rad, const float c[3])
{
    const double pi = 3.14159265358979323846;
    float *p = m->positions + 3 * vbase;
    p[0] = c[0], p[1] = c[1], p[2] = c[2] + rad;
    for (uint32_t r = 1; r <= rings; r++) {
        double th = pi * r / (rings + 1.0);
        for (uint32_t s = 0; s < segs; s++) {
            double ph = 2.0 * pi * s / segs;
            float *q = p + 3 * (1 + (r - 1) * segs + s);
            q[0] = c[0] + (float)(rad * sin(th) * cos(ph));
            q[1] = c[1] + (float)(rad * sin(th) * sin(ph));
            q[2] = c[2] + (float)(rad * cos(th));
        }
    }
    float *sp = p + 3 * (1 + rings * segs);
    sp[0] = c[0], sp[1] = c[1], sp[2] = c[2] - rad;
    uint32_t *f = m->faces + 3 * fbase, n = 0, south = vbase + 1 + rings * segs;
#define RV(r, s) (vbase + 1 + ((r) - 1) * segs + ((s) % segs))
    for (uint32_t s = 0; s < segs; s++) {
        f[3 * n] = vbase, f[3 * n + 1] = RV(1, s), f[3 * n + 2] = RV(1, s + 1), n++;
        f[3 * n] = south, f[3 * n + 1] = RV(rings, s + 1), f[3 * n + 2] = RV(rings, s), n++;
    }
    for (uint32_t r = 1; r < rings; r++)
        for (uint32_t s = 0; s < segs; s++) {
            uint32_t a = RV(r, s), b = RV(r, s + 1), cc = RV(r + 1, s), dd = RV(r + 1, s + 1);
            f[3 * n] = a, f[3 * n + 1] = cc, f[3 * n + 2] = dd, n++;
            f[3 * n] = a, f[3 * n + 1] = dd, f[3 * n + 2] = b, n++;
        }
#undef RV
}

uint32_t uv_vertices(uint32_t rings, uint32_t segs) { return rings * segs + 2; }
uint32_t uv_faces(uint32_t rings, uint32_t segs) { return 2 * rings * segs; }

void fixture_sphere(fixture_t *f, uint32_t rings, uint32_t segs)
{
    memset(f, 0, sizeof *f);
    assert_int_equal(mesh_alloc(&f->m, uv_vertices(rings, segs), uv_faces(rings, segs)), 0);
    uv_sphere(&f->m, 0, 0, rings, segs, 1.0f, (const float[3]){0.2f, -0.1f, 0.3f});
    fixture_from_mesh(f);
}

/* ---- ROIs ------------------------------------------------------------------- */

/* An ROI in the solver's local indexing, built the way the ROI builder does
 * (local ids in ascending welded id; boundary = the 1-ring of the moving
 * vertices outside them; boundary rows hold only their local neighbours). */

void test_roi_free(test_roi_t *r)
{
    free(r->welded);
    free(r->off);
    free(r->nbr);
    free(r->handle_of);
    free(r->part);
    free(r->rest);
    free(r->role);
    memset(r, 0, sizeof *r);
}

/* moving / handle: welded_count flags. */
void roi_from_flags(test_roi_t *r, const fixture_t *f, const uint8_t *moving,
                    const uint8_t *handle)
{
    const mesh_topology_t *t = &f->t;
    uint32_t nw = t->welded_count;
    uint8_t *in = calloc(nw, 1);
    uint32_t *local = malloc(sizeof(uint32_t) * nw);
    assert_non_null(in);
    assert_non_null(local);
    for (uint32_t w = 0; w < nw; w++)
        if (moving[w]) {
            in[w] = 1;
            for (uint32_t j = t->vv_offset[w]; j < t->vv_offset[w + 1]; j++)
                in[t->vv[j]] = 1;
        }
    memset(r, 0, sizeof *r);
    for (uint32_t w = 0; w < nw; w++)
        local[w] = in[w] ? r->n++ : UINT32_MAX;
    uint32_t n = r->n;
    r->welded = malloc(sizeof(uint32_t) * n);
    r->off = calloc(n + 1, sizeof(uint32_t));
    r->handle_of = malloc(sizeof(uint32_t) * n);
    r->rest = malloc(sizeof(float) * 3 * n);
    r->role = malloc(n);
    assert_true(r->welded && r->off && r->handle_of && r->rest && r->role);
    uint32_t nnz = 0;
    for (uint32_t w = 0; w < nw; w++) {
        if (!in[w])
            continue;
        uint32_t i = local[w];
        r->welded[i] = w;
        memcpy(r->rest + 3 * i, f->m.positions + 3 * t->welded_rep[w], sizeof(float) * 3);
        r->role[i] = !moving[w] ? MT_SOLVER_BOUNDARY : handle && handle[w] ? MT_SOLVER_HANDLE
                                                                           : MT_SOLVER_FREE;
        r->handle_of[i] = r->role[i] == MT_SOLVER_HANDLE ? 0 : UINT32_MAX;
        for (uint32_t j = t->vv_offset[w]; j < t->vv_offset[w + 1]; j++)
            nnz += in[t->vv[j]];
        r->off[i + 1] = nnz;
    }
    r->nbr = malloc(sizeof(uint32_t) * (nnz ? nnz : 1));
    assert_non_null(r->nbr);
    for (uint32_t w = 0, e = 0; w < nw; w++) {
        if (!in[w])
            continue;
        for (uint32_t j = t->vv_offset[w]; j < t->vv_offset[w + 1]; j++)
            if (in[t->vv[j]])
                r->nbr[e++] = local[t->vv[j]];
    }
    for (uint32_t i = 0; i < n; i++)
        if (r->role[i] == MT_SOLVER_HANDLE)
            r->handle_count = 1;
    r->view = (mt_solver_roi_t){.n = n,
                                .rest = r->rest,
                                .nbr_offset = r->off,
                                .nbr = r->nbr,
                                .role = r->role,
                                .handle_of = r->handle_of,
                                .handle_count = r->handle_count};
    free(in);
    free(local);
}

/* Geodesic distances from a welded seed (welded_count doubles, malloc'd). */
double *distances(const fixture_t *f, uint32_t seed)
{
    double *dist = malloc(sizeof(double) * f->t.welded_count);
    assert_non_null(dist);
    assert_int_equal(geodesic_dijkstra(&f->t, f->m.positions, seed, dist), 0);
    return dist;
}

/* A geodesic ball: moving = dist < radius, handles = dist < handle_radius. */
void roi_ball(test_roi_t *r, const fixture_t *f, uint32_t seed, double radius,
                     double handle_radius)
{
    double *dist = distances(f, seed);
    uint32_t nw = f->t.welded_count;
    uint8_t *mv = calloc(nw, 1), *hd = calloc(nw, 1);
    assert_true(mv && hd);
    for (uint32_t w = 0; w < nw; w++) {
        mv[w] = dist[w] < radius;
        hd[w] = dist[w] < handle_radius;
    }
    roi_from_flags(r, f, mv, hd);
    free(mv);
    free(hd);
    free(dist);
}

/* Radii of the geodesic balls around `seed` that hold the given fractions of
 * the vertices of its component (at least a few vertices). */
void ball_radii(const fixture_t *f, uint32_t seed, double frac, double hfrac, double *radius,
                double *hradius)
{
    double *dist = distances(f, seed);
    uint32_t n = 0;
    for (uint32_t w = 0; w < f->t.welded_count; w++)
        if (isfinite(dist[w]))
            dist[n++] = dist[w];
    qsort(dist, n, sizeof *dist, sort_cmp_double);
    uint32_t k = (uint32_t)(frac * n), hk = (uint32_t)(hfrac * n);
    if (k < 12)
        k = 12;
    if (hk < 2)
        hk = 2;
    *radius = dist[k < n ? k : n - 1];
    *hradius = dist[hk < n ? hk : n - 1];
    free(dist);
}

volume_state_t *bind_ok(const fixture_t *f, const test_roi_t *r, const uint32_t *part)
{
    volume_bind_desc_t bd = {.roi = &r->view, .welded = r->welded, .part = part};
    volume_state_t *s = NULL;
    mt_diag_t d = {{0}};
    int err = volume_bind(f->vm, &bd, &s, &d);
    if (err)
        fail_msg("volume_bind: %s (%s)", d.msg, mt_err_name(err));
    return s;
}

/* A large synthetic "solve": every moving vertex is dragged by φ t and
 * scaled by (1 + φ k) about the centroid of the moving vertices, with φ
 * falling smoothly from 1 at the seed to 0 at the ROI's edge, like a
 * Laplacian edit that shrinks (k < 0) or inflates (k > 0) the part.
 * Boundary vertices stay at rest, bit for bit. */
float *deform(const test_roi_t *r, const float seed[3], const float t[3], float k)
{
    float *out = malloc(sizeof(float) * 3 * r->n);
    assert_non_null(out);
    memcpy(out, r->rest, sizeof(float) * 3 * r->n);
    double maxd = 0.0, cen[3] = {0, 0, 0};
    uint32_t nm = 0;
    for (uint32_t i = 0; i < r->n; i++) {
        const float *p = r->rest + 3 * i;
        double dd = sqrt(pow(p[0] - seed[0], 2) + pow(p[1] - seed[1], 2) + pow(p[2] - seed[2], 2));
        maxd = fmax(maxd, dd);
        if (r->role[i] != MT_SOLVER_BOUNDARY) {
            for (int c = 0; c < 3; c++)
                cen[c] += p[c];
            nm++;
        }
    }
    for (int c = 0; c < 3; c++)
        cen[c] /= nm ? nm : 1;
    for (uint32_t i = 0; i < r->n; i++) {
        if (r->role[i] == MT_SOLVER_BOUNDARY)
            continue;
        const float *p = r->rest + 3 * i;
        double dd = sqrt(pow(p[0] - seed[0], 2) + pow(p[1] - seed[1], 2) + pow(p[2] - seed[2], 2));
        double phi = 1.0 - dd / maxd;
        phi = phi * phi * (3.0 - 2.0 * phi);
        for (int c = 0; c < 3; c++)
            out[3 * i + c] = (float)(p[c] + phi * t[c] + phi * k * (p[c] - cen[c]));
    }
    return out;
}

/* The whole mesh (input order) with the moving vertices of each ROI taken
 * from its local positions; then its signed volume. */
double assembled_volume(const fixture_t *f, const test_roi_t *const *rois,
                        const float *const *pos, uint32_t count)
{
    const mesh_topology_t *t = &f->t;
    float *all = malloc(sizeof(float) * 3 * f->m.vertex_count);
    uint32_t *roi_of = malloc(sizeof(uint32_t) * t->welded_count);
    uint32_t *loc = malloc(sizeof(uint32_t) * t->welded_count);
    assert_true(all && roi_of && loc);
    memcpy(all, f->m.positions, sizeof(float) * 3 * f->m.vertex_count);
    for (uint32_t w = 0; w < t->welded_count; w++)
        roi_of[w] = UINT32_MAX;
    for (uint32_t k = 0; k < count; k++)
        for (uint32_t i = 0; i < rois[k]->n; i++)
            if (rois[k]->role[i] != MT_SOLVER_BOUNDARY)
                roi_of[rois[k]->welded[i]] = k, loc[rois[k]->welded[i]] = i;
    for (uint32_t v = 0; v < f->m.vertex_count; v++) {
        uint32_t w = t->weld[v];
        if (roi_of[w] != UINT32_MAX)
            memcpy(all + 3 * v, pos[roi_of[w]] + 3 * loc[w], sizeof(float) * 3);
    }
    double vol = mesh_signed_volume(all, f->m.faces, f->m.face_count);
    free(all);
    free(roi_of);
    free(loc);
    return vol;
}

double one_volume(const fixture_t *f, const test_roi_t *r, const float *pos)
{
    return assembled_volume(f, (const test_roi_t *const[]){r}, (const float *const[]){pos}, 1);
}

/* Deforms, checks the change is real, corrects, checks the result. Returns λ. */
double check_correction(const fixture_t *f, const test_roi_t *r, const uint32_t *part,
                        const float *vp, double min_change, const char *what)
{
    volume_state_t *s = bind_ok(f, r, part);
    float *out = malloc(sizeof(float) * 3 * r->n);
    assert_non_null(out);
    double v0 = mesh_signed_volume(f->m.positions, f->m.faces, f->m.face_count);
    double before = one_volume(f, r, vp);
    volume_report_t rep;
    assert_int_equal(volume_correct(s, vp, out, &rep), 0);
    double after = one_volume(f, r, out);
    double change = fabs(before - v0) / fabs(v0), err = fabs(after - v0) / fabs(v0);
    print_message("  %-40s n=%5u  V0=%.6g  change %+.3f%%  -> %.2e  λ=%.4g\n", what, r->n, v0,
                  100.0 * (before - v0) / v0, err, rep.lambda);
    if (!(change >= min_change))
        fail_msg("%s: the drag changed the volume by only %.3g (want >= %g)", what, change,
                 min_change);
    if (rep.status != VOLUME_CORRECTED) {
        double root = NAN;
        int e = cubic_smallest_real_root(rep.coef, &root);
        fail_msg("%s: status %u, want VOLUME_CORRECTED (coef %g %g %g %g, root %d %g, max|f| %g)",
                 what, rep.status, rep.coef[0], rep.coef[1], rep.coef[2], rep.coef[3], e, root,
                 rep.max_field);
    }
    if (!(err <= VOLUME_TOL))
        fail_msg("%s: |V''-V0|/V0 = %.3g after correction (before %.3g)", what, err, change);
    /* The report agrees with the measured volumes. */
    assert_close(rep.rest, v0, 1e-9, "report.rest");
    assert_close(rep.before, before, 1e-7, "report.before");
    assert_close(rep.after, v0, 1e-9, "report.after");
    /* Boundary vertices keep their bits. */
    for (uint32_t i = 0; i < r->n; i++)
        if (r->role[i] == MT_SOLVER_BOUNDARY)
            assert_memory_equal(out + 3 * i, vp + 3 * i, sizeof(float) * 3);
    double lambda = rep.lambda;
    free(out);
    volume_state_destroy(&s);
    return lambda;
}

const float *welded_pos(const fixture_t *f, uint32_t w)
{
    return f->m.positions + 3 * f->t.welded_rep[w];
}

