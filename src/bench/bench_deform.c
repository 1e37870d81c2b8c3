/* `morphtable bench deform`: bind and per-frame times of every solver on geodesic-ball ROIs, and distortion on fixed drags. */
#include "bench/bench.h"
#include "bench/bench_deform_case.h"
#include "cli/cli.h"

#include "core/clock.h"
#include "core/json.h"
#include "core/sort.h"
#include "mesh/generate.h"
#include "mesh/io.h"
#include "mesh/mesh.h"
#include "solver/registry.h"
#include "solver/roi.h"
#include "solver/sparse.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h> /* sysconf */

/* ---- bench deform ------------------------------------------------------------
 *
 * Every solver on the same ROIs as the peers of DESIGN §10: a geodesic ball
 * (Dijkstra along edges) of about 1k, 10k and 50k vertices around a fixed
 * vertex, the 1-ring outside it fixed, and 1 or 4 handles of ROI/100 vertices
 * each. Bind is timed whole (and split by the solver's own stats when it has
 * them); a frame is one solve with targets that move every frame; distortion
 * is measured on a fixed set of drags, each reached in DRAG_STEPS frames from
 * the previous one as a finger would, so that warm-started solvers (arap) see
 * what they see in the app. */

typedef struct deform_case {
    const char *mesh;     /* short name in the output */
    const char *path;
    bool subdivide;       /* one midpoint subdivision after loading (mesh_subdivide_midpoint) */
    uint32_t roi_target;  /* ball size (FREE + HANDLE vertices) */
    const char *solvers;  /* NULL: every solver; else the comma-separated ones run on this case */
} deform_case_t;

/* The 45k ball is 90% of feline (49,864 vertices, closed, one component): no
 * closed mesh of the shared assets has the 60k+ vertices a true 50k ball with
 * room around it needs (maneki-neko has 62k but 7 components and holes). The
 * 100k ball, DESIGN §10's largest peer ROI, is on armadillo subdivided once
 * (173k vertices, like the peers' 164k mesh). */
static const deform_case_t deform_cases[] = {
    {"armadillo", "../shared/assets/scale/armadillo.obj", false, 1000, NULL},
    {"armadillo", "../shared/assets/scale/armadillo.obj", false, 10000, NULL},
    {"feline", "../shared/assets/scale/feline.off", false, 45000, NULL},
    /* The 3n×3n factors of laplacian and laplacian-rot take tens of seconds
     * and gigabytes here (DESIGN §10: 14.8 s for SciPy's at 100k): the
     * per-coordinate solvers only. */
    {"armadillo-x4", "../shared/assets/scale/armadillo.obj", true, 100000, "arap,arap-reach"},
};

/* Is `name` one of the comma-separated `list`? */
static bool listed(const char *list, const char *name)
{
    size_t n = strlen(name);
    for (const char *p = list; p && *p;) {
        const char *e = strchr(p, ',');
        size_t len = e ? (size_t)(e - p) : strlen(p);
        if (len == n && !strncmp(p, name, n))
            return true;
        p = e ? e + 1 : NULL;
    }
    return false;
}
static const uint32_t deform_handle_counts[] = {1, 4};

#define FRAME_WARMUP 3
#define FRAME_MIN 10
#define FRAME_MAX 200
#define FRAME_BUDGET_S 2.0
/* Drags scale with the ball, but a ball that is most of the mesh would get
 * drags larger than the mesh: cap the unit at a quarter of the diagonal. */
#define DRAG_UNIT_MAX 0.25
static const char *const drag_names[DRAG_COUNT] = {"pull", "slide", "pull_far"};

/* Targets (seconds); 0 = none. Issue 4: laplacian's bind and frame, arap's
 * time per iteration against CGAL 5.5's at ROI 10k (DESIGN §10). Issue 13,
 * the default arap-reach against CGAL 5.5's ARAP on the same ROIs (DESIGN
 * §10, 1k / 10k / 100k): bind within CGAL's preprocess (2.6 ms / 41 ms /
 * 1.41 s), the converged pose within CGAL's time for 10 iterations (6.8 /
 * 108 / 1660 ms), and at 10k a frame within 4 ms of CPU. */
typedef struct deform_target {
    const char *solver;
    uint32_t roi_target;
    double bind, frame, per_iteration, frame_cpu, converge_cpu;
} deform_target_t;

static const deform_target_t deform_targets[] = {
    {"laplacian", 1000, 0.015, 0.05e-3, 0, 0, 0},
    {"laplacian", 10000, 0.300, 0.5e-3, 0, 0, 0},
    {"arap", 10000, 0, 0, 10.8e-3, 0, 0},
    {"arap-reach", 1000, 2.6e-3, 0, 0, 0, 6.8e-3},
    {"arap-reach", 10000, 41e-3, 0, 0, 4e-3, 108e-3},
    {"arap-reach", 100000, 1.41, 0, 0, 0, 1.66},
};

/* "Converged": every vertex within this share of the mesh's diagonal of the
 * pose the solver reaches when it is run until nothing moves (a pixel of a
 * model 1000 pixels across). */
#define CONVERGED_TOL 1e-3
/* Caps of the convergence measurement (solves). */
#define CONVERGE_REF_SOLVES 1500
#define CONVERGE_MAX_SOLVES 600


void bench_roi_free(bench_roi_t *r)
{
    roi_free(&r->roi);
    free(r->dist);
    *r = (bench_roi_t){0};
}

typedef struct dist_vertex {
    double d;
    uint32_t v;
} dist_vertex_t;

static int cmp_dist_vertex(const void *a, const void *b)
{
    const dist_vertex_t *x = a, *y = b;
    if (x->d != y->d)
        return x->d < y->d ? -1 : 1;
    return x->v < y->v ? -1 : x->v > y->v;
}

static double dist3(const float *a, const float *b)
{
    double x = (double)a[0] - b[0], y = (double)a[1] - b[1], z = (double)a[2] - b[2];
    return sqrt(x * x + y * y + z * z);
}

/* The ball of `target` vertices around welded vertex `centre` and its ring. */
int bench_roi_build(const mesh_topology_t *t, const float *pos, uint32_t centre, uint32_t target,
                           double diagonal, bench_roi_t *r)
{
    *r = (bench_roi_t){.centre = centre};
    r->dist = malloc(sizeof(double) * t->welded_count);
    if (!r->dist)
        return MT_ERR_NOMEM;
    roi_ball_desc_t desc = {.topology = t, .positions = pos, .centre = centre, .max_vertices = target,
                            .distance = r->dist};
    mt_diag_t d = {{0}};
    int err = roi_ball_build(&desc, &r->roi, &d);
    if (err) {
        bench_roi_free(r);
        return err;
    }
    const roi_t *b = &r->roi;
    const float *c = b->rest + 3 * (size_t)roi_local_of(b, centre);
    for (uint32_t i = 0; i < b->n; i++)
        if (b->role[i] != MT_SOLVER_BOUNDARY) {
            r->radius = fmax(r->radius, r->dist[b->welded[i]]);
            r->drag_unit = fmax(r->drag_unit, dist3(c, b->rest + 3 * i));
        }
    r->drag_unit = fmin(r->drag_unit, DRAG_UNIT_MAX * diagonal);
    return 0;
}

/* Handles of ROI/100 vertices each: one at the centre, or `count` spread by
 * farthest-point sampling over the ball's vertices at 0.5–0.7 of its radius.
 * Each handle is the nearest (geodesically) still-free ball vertices around
 * its centre (roi_ball_set_handles). */
int bench_roi_set_handles(bench_roi_t *r, uint32_t count)
{
    roi_t *b = &r->roi;
    uint32_t per = b->vertex_count / 100 ? b->vertex_count / 100 : 1;
    roi_ball_handle_t h[4] = {{.vertex = r->centre, .size = per}};
    if (count > 1) {
        /* Candidates in order of distance from the centre (ties: lower id). */
        uint32_t cand_count = 0;
        dist_vertex_t *cand = malloc(sizeof *cand * b->vertex_count);
        if (!cand)
            return MT_ERR_NOMEM;
        for (uint32_t i = 0; i < b->vertex_count; i++) {
            double d = r->dist[b->vertices[i]];
            if (d >= 0.5 * r->radius && d <= 0.7 * r->radius)
                cand[cand_count++] = (dist_vertex_t){d, b->vertices[i]};
        }
        if (cand_count < count) {
            free(cand);
            return MT_ERR_RANGE;
        }
        qsort(cand, cand_count, sizeof *cand, cmp_dist_vertex);
        const float *at[4];
        h[0].vertex = cand[0].v;
        at[0] = b->rest + 3 * (size_t)roi_local_of(b, cand[0].v);
        for (uint32_t k = 1; k < count; k++) {
            double best = -1.0;
            for (uint32_t c = 0; c < cand_count; c++) {
                const float *p = b->rest + 3 * (size_t)roi_local_of(b, cand[c].v);
                double m = INFINITY;
                for (uint32_t q = 0; q < k; q++)
                    m = fmin(m, dist3(p, at[q]));
                if (m > best)
                    best = m, h[k].vertex = cand[c].v, at[k] = p;
            }
            h[k].size = per;
        }
        free(cand);
    }
    mt_diag_t d = {{0}};
    return roi_ball_set_handles(b, h, count, &d);
}

/* The welded vertex nearest to the centroid of the vertices: on the torso of
 * a figure, and the same vertex every run. */
uint32_t bench_central_vertex(const mesh_topology_t *t, const float *pos)
{
    double c[3] = {0, 0, 0};
    uint32_t used = 0;
    for (uint32_t w = 0; w < t->welded_count; w++) {
        if (t->component[w] == MESH_NONE)
            continue;
        for (int k = 0; k < 3; k++)
            c[k] += pos[3 * (size_t)t->welded_rep[w] + k];
        used++;
    }
    float cf[3] = {(float)(c[0] / used), (float)(c[1] / used), (float)(c[2] / used)};
    uint32_t best = 0;
    double bd = INFINITY;
    for (uint32_t w = 0; w < t->welded_count; w++) {
        if (t->component[w] == MESH_NONE)
            continue;
        double d = dist3(pos + 3 * (size_t)t->welded_rep[w], cf);
        if (d < bd)
            bd = d, best = w;
    }
    return best;
}

/* The drags, per handle, in a frame of the ball: n points from the boundary
 * ring's centroid to the centre (outwards on a convex patch), u is tangent;
 * lengths in units of L = drag_unit. */
void bench_drag_set(const bench_roi_t *r, float drags[DRAG_COUNT][4][3])
{
    const roi_t *b = &r->roi;
    const float *c = b->rest + 3 * (size_t)roi_local_of(b, r->centre);
    double m[3] = {0, 0, 0}, nv[3];
    for (uint32_t i = 0; i < b->n; i++)
        if (b->role[i] == MT_SOLVER_BOUNDARY)
            for (int k = 0; k < 3; k++)
                m[k] += b->rest[3 * i + k];
    for (int k = 0; k < 3; k++)
        nv[k] = c[k] - m[k] / (double)b->boundary_count;
    double len = sqrt(nv[0] * nv[0] + nv[1] * nv[1] + nv[2] * nv[2]);
    if (!(len > 0))
        nv[0] = 0, nv[1] = 0, nv[2] = 1, len = 1;
    for (int k = 0; k < 3; k++)
        nv[k] /= len;
    int ax = fabs(nv[0]) < fabs(nv[1]) ? (fabs(nv[0]) < fabs(nv[2]) ? 0 : 2) : (fabs(nv[1]) < fabs(nv[2]) ? 1 : 2);
    double e[3] = {0, 0, 0}, u[3];
    e[ax] = 1;
    u[0] = nv[1] * e[2] - nv[2] * e[1];
    u[1] = nv[2] * e[0] - nv[0] * e[2];
    u[2] = nv[0] * e[1] - nv[1] * e[0];
    len = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    double R = r->drag_unit;
    for (uint32_t h = 0; h < 4; h++)
        for (int k = 0; k < 3; k++) {
            drags[0][h][k] = (float)(0.25 * R * nv[k]);
            drags[1][h][k] = (float)(0.25 * R * u[k] / len);
            drags[2][h][k] = (float)(0.5 * R * nv[k]);
        }
}

/* Targets of frame f: every handle on its own small loop of 0.2 L. */
void bench_frame_targets(uint32_t f, uint32_t handles, double R, float *t)
{
    for (uint32_t h = 0; h < handles; h++) {
        double p = 2.0 * M_PI * (double)f / 50.0 + 1.7 * h;
        t[3 * h + 0] = (float)(0.2 * R * sin(p));
        t[3 * h + 1] = (float)(0.1 * R * sin(2 * p));
        t[3 * h + 2] = (float)(0.2 * R * (cos(p) - cos(1.7 * h)));
    }
}

typedef struct drag_result {
    double edge_change, volume_change, handle_error;
    double strain_p95; /* 95th percentile of |log(l'/l)| over edges with a moving end (issue 13's distortion) */
} drag_result_t;

typedef struct deform_result {
    bool ok;
    char error[600];
    double bind, assemble, analyze, factorize, response;
    bool have_stats;
    size_t factor_nonzeros;
    double frame_median, frame_min, frame_max, iterations, per_iteration;
    double frame_cpu;       /* median CPU time of a frame's solve (every thread of the process) */
    double converge_cpu;    /* CPU time from a fresh bind's first solve to the converged pose (NAN: not reached) */
    uint32_t converge_solves;
    uint32_t frames;
    drag_result_t drag[DRAG_COUNT];
} deform_result_t;

/* Mean relative edge-length change and the 95th percentile of |log(l'/l)|
 * over edges with a ball end, the relative volume change of the whole mesh
 * (NAN when it is not closed) and the largest distance of a handle vertex
 * from its target. strain: scratch of one slot per CSR entry. */

static drag_result_t measure_drag(const bench_roi_t *r, const mesh_t *m, const mesh_topology_t *t, bool closed,
                                  double v0, const float *out, const float *tr, float *scratch, double *strain)
{
    const roi_t *b = &r->roi;
    drag_result_t d = {0};
    double sum = 0;
    size_t edges = 0, cap = b->nbr_offset[b->n]; /* strain: one slot per CSR entry */
    for (uint32_t i = 0; i < b->n; i++) {
        if (b->role[i] == MT_SOLVER_BOUNDARY)
            continue;
        for (uint32_t k = b->nbr_offset[i]; k < b->nbr_offset[i + 1]; k++) {
            uint32_t j = b->nbr[k];
            if (b->role[j] != MT_SOLVER_BOUNDARY && j < i)
                continue; /* counted from j */
            double l0 = dist3(b->rest + 3 * i, b->rest + 3 * j), l1 = dist3(out + 3 * i, out + 3 * j);
            if (l0 > 0) {
                sum += fabs(l1 - l0) / l0;
                if (edges < cap)
                    strain[edges] = fabs(log(l1 / l0));
                edges++;
            }
        }
    }
    d.edge_change = edges ? sum / (double)edges : 0;
    size_t ns = edges < cap ? edges : cap;
    qsort(strain, ns, sizeof(double), sort_cmp_double);
    d.strain_p95 = ns ? strain[(size_t)floor(0.95 * (double)(ns - 1))] : 0.0;
    for (uint32_t i = 0; i < b->n; i++)
        if (b->role[i] == MT_SOLVER_HANDLE)
            for (int c = 0; c < 3; c++)
                d.handle_error =
                    fmax(d.handle_error, fabs((double)out[3 * i + c] - b->rest[3 * i + c] - tr[3 * b->handle_of[i] + c]));
    if (closed && v0 != 0) {
        memcpy(scratch, m->positions, sizeof(float) * 3 * m->vertex_count);
        for (uint32_t v = 0; v < m->vertex_count; v++) {
            uint32_t l = roi_local_of(b, t->weld[v]);
            if (l != MESH_NONE && b->role[l] != MT_SOLVER_BOUNDARY)
                memcpy(scratch + 3 * (size_t)v, out + 3 * (size_t)l, sizeof(float) * 3);
        }
        d.volume_change = mesh_signed_volume(scratch, m->faces, m->face_count) / v0 - 1.0;
    } else {
        d.volume_change = NAN;
    }
    return d;
}

static double max_distance(const float *a, const float *b, uint32_t n)
{
    double m = 0.0;
    for (uint32_t i = 0; i < n; i++)
        m = fmax(m, dist3(a + 3 * i, b + 3 * i));
    return m;
}

/* Convergence, as CGAL's "10 iterations" are a converged pose: from a fresh
 * bind (not timed), the drag `t` set at once, solves until every vertex is
 * within CONVERGED_TOL × diagonal of the pose the solver settles to (found
 * first, on another fresh state, by solving until nothing moves). CPU time
 * of the solves only; NAN when not reached within the caps. */
static void measure_converge(const mt_solver_vtable_t *vt, const bench_roi_t *r, const mt_solver_options_t *opt,
                             const float *t, double diag, float *out, deform_result_t *res)
{
    res->converge_cpu = NAN;
    res->converge_solves = 0;
    float *ref = malloc(sizeof(float) * 3 * r->roi.n);
    void *s = NULL;
    char err[512] = "";
    if (!ref || vt->bind(&r->roi.view, opt, &s, err, sizeof err)) {
        free(ref);
        vt->release(s);
        return;
    }
    int settled = 0;
    for (uint32_t k = 0; k < CONVERGE_REF_SOLVES && !settled; k++) {
        memcpy(ref, out, sizeof(float) * 3 * r->roi.n);
        if (vt->solve(s, t, out, err, sizeof err))
            break;
        settled = k > 0 && max_distance(ref, out, r->roi.n) <= 1e-7 * diag;
    }
    vt->release(s);
    s = NULL;
    memcpy(ref, out, sizeof(float) * 3 * r->roi.n);
    if (settled && !vt->bind(&r->roi.view, opt, &s, err, sizeof err)) {
        double spent = 0.0;
        for (uint32_t k = 0; k < CONVERGE_MAX_SOLVES; k++) {
            double c0 = mt_cpu_now();
            int rc = vt->solve(s, t, out, err, sizeof err);
            spent += mt_cpu_now() - c0;
            if (rc)
                break;
            if (max_distance(ref, out, r->roi.n) <= CONVERGED_TOL * diag) {
                res->converge_cpu = spent;
                res->converge_solves = k + 1;
                break;
            }
        }
    }
    vt->release(s);
    free(ref);
}

static void stats_of(const mt_solver_vtable_t *vt, const void *state, mt_solver_stats_t *s)
{
    *s = (mt_solver_stats_t){0};
    if (vt->stats)
        vt->stats(state, s);
}

/* Binds `runs` times, measures distortion on the first state and frame times
 * on it afterwards. */
static void bench_one_solver(const mt_solver_vtable_t *vt, const bench_roi_t *r, const mesh_t *m,
                             const mesh_topology_t *t, bool closed, double v0, uint32_t runs, uint32_t threads,
                             const char *label, deform_result_t *res)
{
    *res = (deform_result_t){0};
    mt_solver_options_t opt = {.threads = threads};
    double bind_s[64], asm_s[64], ana_s[64], fac_s[64], resp_s[64], frame_s[FRAME_MAX], cpu_s[FRAME_MAX];
    float *out = malloc(sizeof(float) * 3 * r->roi.n), *scratch = malloc(sizeof(float) * 3 * m->vertex_count);
    double *strain = malloc(sizeof(double) * (r->roi.nbr_offset[r->roi.n] + 1));
    void *state = NULL;
    if (!out || !scratch || !strain) {
        snprintf(res->error, sizeof res->error, "out of memory");
        goto done;
    }
    for (uint32_t run = 0; run < runs; run++) {
        fprintf(stderr, "bench deform: %s: bind %u/%u\n", label, run + 1, runs);
        void *s = NULL;
        char err[512] = "";
        /* A cold bind, as CGAL's preprocess that it is compared with: the
         * runs bind the same pattern, whose kept symbolic analysis would
         * otherwise be reused. */
        sparse_analysis_cache_clear();
        double t0 = mt_now();
        int rc = vt->bind(&r->roi.view, &opt, &s, err, sizeof err);
        bind_s[run] = mt_now() - t0;
        if (rc) {
            snprintf(res->error, sizeof res->error, "bind: %s", err[0] ? err : "failed");
            vt->release(s);
            goto done;
        }
        mt_solver_stats_t st;
        stats_of(vt, s, &st);
        asm_s[run] = st.seconds_assemble, ana_s[run] = st.seconds_analyze;
        fac_s[run] = st.seconds_factorize, resp_s[run] = st.seconds_response;
        res->factor_nonzeros = st.factor_nonzeros;
        if (run == 0)
            state = s;
        else
            vt->release(s);
    }
    res->have_stats = vt->stats != NULL;
    res->bind = cli_median(bind_s, runs);
    res->assemble = cli_median(asm_s, runs), res->analyze = cli_median(ana_s, runs);
    res->factorize = cli_median(fac_s, runs), res->response = cli_median(resp_s, runs);

    /* Distortion: the drags in order, each approached in DRAG_STEPS frames. */
    fprintf(stderr, "bench deform: %s: distortion on %d drags\n", label, DRAG_COUNT);
    float drags[DRAG_COUNT][4][3], prev[12] = {0}, tr[12];
    bench_drag_set(r, drags);
    char err[512] = "";
    for (int dgi = 0; dgi < DRAG_COUNT; dgi++) {
        for (int step = 1; step <= DRAG_STEPS; step++) {
            for (uint32_t h = 0; h < r->roi.handle_count; h++)
                for (int c = 0; c < 3; c++)
                    tr[3 * h + c] = prev[3 * h + c] + (drags[dgi][h][c] - prev[3 * h + c]) * (float)step / DRAG_STEPS;
            if (vt->solve(state, tr, out, err, sizeof err)) {
                snprintf(res->error, sizeof res->error, "solve: %s", err[0] ? err : "failed");
                goto done;
            }
        }
        res->drag[dgi] = measure_drag(r, m, t, closed, v0, out, tr, scratch, strain);
        memcpy(prev, tr, sizeof prev);
    }
    float tr_far[12];
    for (uint32_t h = 0; h < 4; h++)
        memcpy(tr_far + 3 * h, drags[DRAG_COUNT - 1][h], sizeof(float) * 3);

    /* Frames: moving targets, warm-up excluded, within a time budget. */
    fprintf(stderr, "bench deform: %s: frames\n", label);
    double spent = 0, iters = 0;
    uint32_t f = 0;
    for (uint32_t w = 0; w < FRAME_WARMUP + FRAME_MAX; w++) {
        bench_frame_targets(w, r->roi.handle_count, r->drag_unit, tr);
        double t0 = mt_now(), c0 = mt_cpu_now();
        int rc = vt->solve(state, tr, out, err, sizeof err);
        double dt = mt_now() - t0, dc = mt_cpu_now() - c0;
        if (rc) {
            snprintf(res->error, sizeof res->error, "solve: %s", err[0] ? err : "failed");
            goto done;
        }
        if (w < FRAME_WARMUP)
            continue;
        mt_solver_stats_t st;
        stats_of(vt, state, &st);
        iters += st.iterations_run;
        cpu_s[f] = dc;
        frame_s[f++] = dt;
        spent += dt;
        if (f >= FRAME_MIN && spent > FRAME_BUDGET_S)
            break;
    }
    res->frames = f;
    res->iterations = iters / f;
    res->frame_median = cli_median(frame_s, f);
    res->frame_min = frame_s[0], res->frame_max = frame_s[f - 1]; /* sorted by cli_median() */
    res->per_iteration = res->iterations > 0 ? res->frame_median / res->iterations : NAN;
    res->frame_cpu = cli_median(cpu_s, f);
    vt->release(state);
    state = NULL;
    fprintf(stderr, "bench deform: %s: convergence\n", label);
    measure_converge(vt, r, &opt, tr_far, mesh_bbox_diagonal(m->positions, m->vertex_count), out, res);
    res->ok = true;
done:
    if (state)
        vt->release(state);
    free(out);
    free(scratch);
    free(strain);
}

static void json_seconds_or_null(json_writer_t *w, const char *key, bool have, double v)
{
    json_key(w, key);
    if (have)
        json_double(w, v);
    else
        json_null(w);
}

/* Writes the row's "targets" array and returns false when one is missed. */
static bool deform_targets_json(json_writer_t *w, const char *solver, uint32_t roi_target, const deform_result_t *res,
                                char *text, size_t text_len)
{
    bool all = true;
    if (w) {
        json_key(w, "targets");
        json_begin_array(w);
    }
    if (text_len)
        text[0] = 0;
    for (size_t i = 0; i < sizeof deform_targets / sizeof deform_targets[0]; i++) {
        const deform_target_t *tg = &deform_targets[i];
        if (strcmp(tg->solver, solver) || tg->roi_target != roi_target)
            continue;
        const char *names[5] = {"bind", "frame", "per_iteration", "frame_cpu", "converge_cpu"};
        double limits[5] = {tg->bind, tg->frame, tg->per_iteration, tg->frame_cpu, tg->converge_cpu};
        double values[5] = {res->bind, res->frame_median, res->per_iteration, res->frame_cpu, res->converge_cpu};
        for (int k = 0; k < 5; k++) {
            if (limits[k] <= 0)
                continue;
            bool met = res->ok && values[k] <= limits[k];
            all = all && met;
            if (w) {
                json_begin_object(w);
                json_key(w, "name");
                json_string(w, names[k]);
                json_key(w, "limit");
                json_double(w, limits[k]);
                json_key(w, "value");
                json_double(w, res->ok ? values[k] : NAN);
                json_key(w, "met");
                json_bool(w, met);
                json_end_object(w);
            }
            size_t at = strlen(text);
            if (at < text_len)
                snprintf(text + at, text_len - at, "%s%s %s", at ? ", " : "", names[k], met ? "met" : "MISSED");
        }
    }
    if (w)
        json_end_array(w);
    return all;
}

static void deform_result_json(json_writer_t *w, const deform_result_t *res)
{
    json_key(w, "ok");
    json_bool(w, res->ok);
    json_key(w, "error");
    if (res->ok)
        json_null(w);
    else
        json_string(w, res->error);
    json_key(w, "bind");
    json_begin_object(w);
    json_key(w, "total");
    json_double(w, res->ok ? res->bind : NAN);
    json_seconds_or_null(w, "assemble", res->have_stats, res->assemble);
    json_seconds_or_null(w, "analyze", res->have_stats, res->analyze);
    json_seconds_or_null(w, "factorize", res->have_stats, res->factorize);
    json_seconds_or_null(w, "response", res->have_stats, res->response);
    json_key(w, "factor_nonzeros");
    if (res->have_stats)
        json_int(w, (int64_t)res->factor_nonzeros);
    else
        json_null(w);
    json_end_object(w);
    json_key(w, "frame");
    json_begin_object(w);
    json_key(w, "median");
    json_double(w, res->ok ? res->frame_median : NAN);
    json_key(w, "min");
    json_double(w, res->ok ? res->frame_min : NAN);
    json_key(w, "max");
    json_double(w, res->ok ? res->frame_max : NAN);
    json_key(w, "frames");
    json_int(w, res->frames);
    json_key(w, "iterations");
    json_double(w, res->ok ? res->iterations : NAN);
    json_key(w, "per_iteration");
    json_double(w, res->ok ? res->per_iteration : NAN);
    json_key(w, "cpu");
    json_double(w, res->ok ? res->frame_cpu : NAN);
    json_end_object(w);
    json_key(w, "converge");
    json_begin_object(w);
    json_key(w, "cpu");
    json_double(w, res->ok ? res->converge_cpu : NAN);
    json_key(w, "solves");
    json_int(w, res->converge_solves);
    json_end_object(w);
    json_key(w, "distortion");
    json_begin_array(w);
    for (int k = 0; k < DRAG_COUNT && res->ok; k++) {
        json_begin_object(w);
        json_key(w, "drag");
        json_string(w, drag_names[k]);
        json_key(w, "edge_length_change");
        json_double(w, res->drag[k].edge_change);
        json_key(w, "edge_strain_p95");
        json_double(w, res->drag[k].strain_p95);
        json_key(w, "volume_change");
        json_double(w, res->drag[k].volume_change);
        json_key(w, "max_handle_error");
        json_double(w, res->drag[k].handle_error);
        json_end_object(w);
    }
    json_end_array(w);
}

int bench_deform(bool json, uint32_t runs, const char *only_solver, const char *only_rois)
{
    if (only_rois) {
        /* Every size named must be a case's: a typo would silently measure nothing. */
        for (const char *p = only_rois; *p;) {
            const char *e = strchr(p, ',');
            size_t len = e ? (size_t)(e - p) : strlen(p);
            bool known = false;
            for (size_t ci = 0; ci < sizeof deform_cases / sizeof deform_cases[0] && !known; ci++) {
                char num[16];
                snprintf(num, sizeof num, "%u", deform_cases[ci].roi_target);
                known = len == strlen(num) && !strncmp(p, num, len);
            }
            if (!known)
                return cli_fail(MT_EXIT_USAGE, "bench deform: --rois '%s': expected ROI sizes among 1000, 10000, "
                                               "45000, 100000, comma-separated", only_rois);
            p = e ? e + 1 : p + len;
        }
    }
    if (only_solver && !solver_find(only_solver)) {
        char list[256];
        solver_list(list, sizeof list);
        return cli_fail(MT_EXIT_USAGE, "bench deform: unknown solver '%s' (%s)", only_solver, list);
    }
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    uint32_t threads = cores > 0 && cores < 64 ? (uint32_t)cores : 1;
    json_writer_t w;
    json_init(&w, stdout);
    if (json) {
        json_begin_object(&w);
        json_key(&w, "benchmark");
        json_string(&w, "deform");
        json_key(&w, "runs");
        json_int(&w, runs);
        json_key(&w, "threads");
        json_int(&w, threads);
        json_key(&w, "note");
        json_string(&w, "seconds; bind = median over runs of the whole bind call (parts from the solver's stats, "
                        "null without them); frame = median solve with moving targets (cpu: CPU time of every "
                        "thread of the process); per_iteration = frame / iterations (iterative solvers); "
                        "converge = CPU time of the solves from a fresh bind, pull_far set at once, until every "
                        "vertex is within 1e-3 of the mesh diagonal of the pose the solver settles to (null: not "
                        "within 600 solves); distortion: mean relative edge-length change and the 95th "
                        "percentile of |log(l'/l)| over ROI edges, and relative volume change of the whole mesh "
                        "(null when open) after each drag (pull = 0.25 L along the patch normal, slide = 0.25 L "
                        "tangential, pull_far = 0.5 L normal; L = drag_unit = Euclidean ball radius, at most 0.25 "
                        "of the mesh diagonal), each reached in 10 frames from the previous; frame targets loop "
                        "with amplitude 0.2 L");
        json_key(&w, "results");
        json_begin_array(&w);
    } else {
        printf("%-12s %6s %2s %-14s | %-38s | %-19s | %-7s | %-16s | %-17s | %-9s | %s\n", "mesh", "roi", "h",
               "solver", "bind ms (asm / ana / fac / resp)", "frame ms (it, /it)", "cpu ms", "converge ms (n)",
               "p95 strain p/s/f", "vol far", "targets");
    }
    bool all_met = true;
    mesh_t m = {0};
    mesh_topology_t t = {0};
    const char *loaded = NULL;
    bool loaded_subdivided = false, closed = false;
    double v0 = 0;
    for (size_t ci = 0; ci < sizeof deform_cases / sizeof deform_cases[0]; ci++) {
        const deform_case_t *dc = &deform_cases[ci];
        const char *name = dc->mesh, *path = dc->path;
        char size[16];
        snprintf(size, sizeof size, "%u", dc->roi_target);
        if (only_rois && !listed(only_rois, size))
            continue;
        if (!loaded || strcmp(loaded, path) || loaded_subdivided != dc->subdivide) {
            mesh_topology_free(&t);
            mesh_free(&m);
            loaded = NULL;
            mt_diag_t d = {{0}};
            fprintf(stderr, "bench deform: loading %s\n", path);
            int err = mesh_load(path, &m, &d);
            if (!err && dc->subdivide) {
                mesh_t fine;
                if ((err = mesh_subdivide_midpoint(&m, &fine)))
                    mt_diag_set(&d, err, "%s: subdividing: %s", path, mt_strerror(err));
                mesh_free(&m);
                m = fine;
            }
            if (!err && (err = mesh_topology_build(&m, &t)))
                mt_diag_set(&d, err, "%s: topology: %s", path, mt_strerror(err));
            if (err) {
                fprintf(stderr, "bench deform: skipping ROI %u: %s\n", dc->roi_target, d.msg[0] ? d.msg : mt_strerror(err));
                mesh_free(&m);
                continue;
            }
            loaded = path;
            loaded_subdivided = dc->subdivide;
            closed = mesh_topology_closed(&t);
            v0 = mesh_signed_volume(m.positions, m.faces, m.face_count);
        }
        bench_roi_t r;
        uint32_t centre = bench_central_vertex(&t, m.positions);
        if (bench_roi_build(&t, m.positions, centre, dc->roi_target, mesh_bbox_diagonal(m.positions, m.vertex_count),
                            &r)) {
            fprintf(stderr, "bench deform: skipping ROI %u on %s: could not build the ball\n", dc->roi_target, name);
            continue;
        }
        for (size_t hi = 0; hi < sizeof deform_handle_counts / sizeof deform_handle_counts[0]; hi++) {
            uint32_t hc = deform_handle_counts[hi];
            if (bench_roi_set_handles(&r, hc)) {
                fprintf(stderr, "bench deform: skipping %u handles on ROI %u: no room for them\n", hc,
                        r.roi.vertex_count);
                continue;
            }
            for (uint32_t si = 0; si < solver_count(); si++) {
                const mt_solver_vtable_t *vt = solver_at(si);
                if ((only_solver && strcmp(vt->name, only_solver)) || (dc->solvers && !listed(dc->solvers, vt->name)))
                    continue;
                char label[160];
                snprintf(label, sizeof label, "%s ROI %u, %u handle%s, %s", name, r.roi.vertex_count, hc, hc > 1 ? "s" : "",
                         vt->name);
                deform_result_t res;
                bench_one_solver(vt, &r, &m, &t, closed, v0, runs, threads, label, &res);
                if (!res.ok)
                    fprintf(stderr, "bench deform: %s: %s\n", label, res.error);
                char tgt[128];
                bool met;
                if (json) {
                    json_begin_object(&w);
                    json_key(&w, "mesh");
                    json_string(&w, name);
                    json_key(&w, "mesh_vertices");
                    json_int(&w, t.welded_count);
                    json_key(&w, "closed");
                    json_bool(&w, closed);
                    json_key(&w, "roi_target");
                    json_int(&w, dc->roi_target);
                    json_key(&w, "roi_vertices");
                    json_int(&w, r.roi.vertex_count);
                    json_key(&w, "boundary_vertices");
                    json_int(&w, r.roi.boundary_count);
                    json_key(&w, "radius");
                    json_double(&w, r.radius);
                    json_key(&w, "drag_unit");
                    json_double(&w, r.drag_unit);
                    json_key(&w, "handles");
                    json_int(&w, hc);
                    json_key(&w, "handle_vertices");
                    json_int(&w, r.roi.handle_vertex_count);
                    json_key(&w, "solver");
                    json_string(&w, vt->name);
                    json_key(&w, "plugin");
                    json_bool(&w, solver_is_plugin(vt));
                    deform_result_json(&w, &res);
                    met = deform_targets_json(&w, vt->name, dc->roi_target, &res, tgt, sizeof tgt);
                    json_end_object(&w);
                } else {
                    met = deform_targets_json(NULL, vt->name, dc->roi_target, &res, tgt, sizeof tgt);
                    if (res.ok) {
                        char bind[64] = "", frame[32], edge[32], vol[16], conv[32];
                        if (res.have_stats)
                            snprintf(bind, sizeof bind, "%8.2f (%.1f / %.1f / %.1f / %.1f)", res.bind * 1e3,
                                     res.assemble * 1e3, res.analyze * 1e3, res.factorize * 1e3, res.response * 1e3);
                        else
                            snprintf(bind, sizeof bind, "%8.2f", res.bind * 1e3);
                        if (res.iterations > 0)
                            snprintf(frame, sizeof frame, "%.4f (%.1f, %.3f)", res.frame_median * 1e3,
                                     res.iterations, res.per_iteration * 1e3);
                        else
                            snprintf(frame, sizeof frame, "%.4f", res.frame_median * 1e3);
                        snprintf(edge, sizeof edge, "%.3f/%.3f/%.3f", res.drag[0].strain_p95,
                                 res.drag[1].strain_p95, res.drag[2].strain_p95);
                        snprintf(vol, sizeof vol, "%+.2e", res.drag[2].volume_change);
                        if (isfinite(res.converge_cpu))
                            snprintf(conv, sizeof conv, "%.2f (%u)", res.converge_cpu * 1e3, res.converge_solves);
                        else
                            snprintf(conv, sizeof conv, "not reached");
                        printf("%-12s %6u %2u %-14s | %-38s | %-19s | %7.3f | %-16s | %-17s | %-9s | %s\n", name,
                               r.roi.vertex_count, hc, vt->name, bind, frame, res.frame_cpu * 1e3, conv, edge, vol, tgt);
                    } else {
                        printf("%-11s %6u %2u %-16s | failed: %s\n", name, r.roi.vertex_count, hc, vt->name, res.error);
                    }
                }
                all_met = all_met && met;
                fflush(stdout);
            }
        }
        bench_roi_free(&r);
    }
    mesh_topology_free(&t);
    mesh_free(&m);
    if (json) {
        json_end_array(&w);
        json_key(&w, "targets_met");
        json_bool(&w, all_met);
        json_end_object(&w);
        fputc('\n', stdout);
    } else {
        printf("targets %s\n", all_met ? "met" : "MISSED (see the rows)");
    }
    return fflush(stdout) == 0 ? MT_EXIT_OK : MT_EXIT_INPUT;
}

