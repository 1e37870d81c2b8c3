/* `morphtable bench volume [--json] [--runs N]`: per-frame seconds of the volume correction for ROIs of 1k, 10k, 50k vertices. */
#include "bench/bench.h"
#include "cli/cli.h"

#include "core/clock.h"
#include "core/json.h"
#include "core/sort.h"
#include "mesh/generate.h"
#include "mesh/io.h"
#include "mesh/mesh.h"
#include "solver/roi.h"
#include "solver/volume.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* One benchmark ROI: a geodesic ball of `roi` vertices on a file under
 * ../shared/assets (skipped when absent) or on a generated capsule of
 * rings × segments, with the nearest roi/100 vertices as the handle (the
 * ROIs of DESIGN §10). */
typedef struct bench_roi_spec {
    const char *name;
    const char *path;
    uint32_t rings, segments;
    uint32_t roi;
} bench_roi_spec_t;

static const bench_roi_spec_t volume_rois[] = {
    {"armadillo (43k), ROI 1k", "../shared/assets/scale/armadillo.obj", 0, 0, 1000},
    {"armadillo (43k), ROI 10k", "../shared/assets/scale/armadillo.obj", 0, 0, 10000},
    {"feline (50k), ROI 45k", "../shared/assets/scale/feline.off", 0, 0, 45000},
    {"capsule 100k, ROI 1k", NULL, 250, 400, 1000},
    {"capsule 100k, ROI 10k", NULL, 250, 400, 10000},
    {"capsule 100k, ROI 50k", NULL, 250, 400, 50000},
};

/* Frames per run (each timed on its own) and distinct synthetic poses. */
#define FRAMES_PER_RUN 200u
#define POSES 8u

/* The `size` vertices nearest to `seed` (geodesic; roi.h's geodesic ball),
 * their 1-ring outside as the fixed boundary, the nearest size/100 as the
 * handle. `dist` (welded_count) receives the ball's distances. */
static int build_ball(const mesh_t *m, const mesh_topology_t *t, uint32_t seed, uint32_t size,
                      roi_t *r, double *dist, mt_diag_t *d)
{
    roi_ball_desc_t desc = {.topology = t, .positions = m->positions, .centre = seed,
                            .max_vertices = size, .distance = dist};
    int err = roi_ball_build(&desc, r, d);
    if (err)
        return err;
    roi_ball_handle_t h = {.vertex = seed, .size = r->vertex_count / 100};
    if ((err = roi_ball_set_handles(r, &h, 1, d)))
        roi_free(r);
    return err;
}

/* POSES synthetic solver outputs: each moving vertex dragged by φ t_p and
 * scaled by 1 + φ k_p about the ROI's centroid, φ a smooth falloff of the
 * geodesic distance from the seed; the boundary stays at rest. */
static float *make_poses(const roi_t *r, const double *dist, double diag)
{
    float *poses = malloc(sizeof(float) * 3 * (size_t)r->n * POSES);
    if (!poses)
        return NULL;
    double cen[3] = {0, 0, 0}, maxd = 0.0;
    uint32_t nm = 0;
    for (uint32_t i = 0; i < r->n; i++)
        if (r->role[i] != MT_SOLVER_BOUNDARY) {
            for (int c = 0; c < 3; c++)
                cen[c] += r->rest[3 * i + c];
            nm++;
            maxd = fmax(maxd, dist[r->welded[i]]);
        }
    for (int c = 0; c < 3; c++)
        cen[c] /= nm ? nm : 1;
    for (uint32_t p = 0; p < POSES; p++) {
        double a = 6.283185307179586 * p / POSES;
        double t[3] = {0.03 * diag * cos(a), 0.02 * diag, 0.03 * diag * sin(a)};
        double k = -0.2 - 0.2 * p / POSES;
        float *out = poses + 3 * (size_t)r->n * p;
        for (uint32_t i = 0; i < r->n; i++) {
            const float *v = r->rest + 3 * i;
            double phi = 0.0;
            if (r->role[i] != MT_SOLVER_BOUNDARY && maxd > 0.0) {
                phi = 1.0 - dist[r->welded[i]] / maxd;
                phi = phi * phi * (3.0 - 2.0 * phi);
            }
            for (int c = 0; c < 3; c++)
                out[3 * i + c] = r->role[i] == MT_SOLVER_BOUNDARY
                                     ? v[c]
                                     : (float)(v[c] + phi * t[c] + phi * k * (v[c] - cen[c]));
        }
    }
    return poses;
}

typedef struct roi_result {
    uint32_t mesh_vertices, roi, moving, faces;
    double bind, frame_median, frame_min, frame_p90;
    double change, error, lambda;
    uint32_t corrected_frames, frames;
} roi_result_t;

static int run_roi(const bench_roi_spec_t *spec, uint32_t runs, roi_result_t *res, mt_diag_t *d)
{
    mesh_t m = {0};
    mesh_topology_t t = {0};
    int err = spec->path ? mesh_load(spec->path, &m, d)
                         : mesh_generate_capsule(spec->rings, spec->segments, &m);
    if (err)
        return err;
    roi_t r = {0};
    volume_mesh_t *vm = NULL;
    double *dist = NULL, *times = NULL;
    float *poses = NULL, *out = NULL;
    if ((err = mesh_topology_build(&m, &t)))
        goto done;
    volume_mesh_desc_t vd = {.topology = &t, .positions = m.positions};
    if ((err = volume_mesh_create(&vd, &vm, d)))
        goto done;
    /* Seed: the vertex of largest y (a limb, an ear, the capsule's top). */
    uint32_t seed = 0;
    for (uint32_t w = 0; w < t.welded_count; w++) {
        const float *p = m.positions + 3 * (size_t)t.welded_rep[w];
        if (p[1] > m.positions[3 * (size_t)t.welded_rep[seed] + 1])
            seed = w;
    }
    dist = malloc(sizeof(double) * t.welded_count);
    times = malloc(sizeof(double) * FRAMES_PER_RUN * runs);
    if (!dist || !times) {
        err = MT_ERR_NOMEM;
        goto done;
    }
    if ((err = build_ball(&m, &t, seed, spec->roi, &r, dist, d)))
        goto done;
    double diag = mesh_bbox_diagonal(m.positions, m.vertex_count);
    poses = make_poses(&r, dist, diag);
    out = malloc(sizeof(float) * 3 * r.n);
    if (!poses || !out) {
        err = MT_ERR_NOMEM;
        goto done;
    }
    volume_bind_desc_t bd = {.roi = &r.view, .welded = r.welded};
    double binds[64];
    uint32_t nt = 0;
    volume_report_t rep = {0};
    memset(res, 0, sizeof *res);
    for (uint32_t run = 0; run < runs; run++) {
        volume_state_t *s = NULL;
        double t0 = mt_now();
        err = volume_bind(vm, &bd, &s, d);
        binds[run] = mt_now() - t0;
        if (err)
            goto done;
        for (uint32_t fr = 0; fr < FRAMES_PER_RUN; fr++) {
            const float *in = poses + 3 * (size_t)r.n * (fr % POSES);
            double f0 = mt_now();
            volume_correct(s, in, out, &rep);
            times[nt++] = mt_now() - f0;
            res->frames++;
            res->corrected_frames += rep.status == VOLUME_CORRECTED;
        }
        volume_state_info_t info;
        volume_state_get_info(s, &info);
        res->moving = info.moving;
        res->faces = info.faces;
        volume_state_destroy(&s);
    }
    qsort(times, nt, sizeof *times, sort_cmp_double);
    qsort(binds, runs, sizeof *binds, sort_cmp_double);
    res->mesh_vertices = t.welded_count;
    res->roi = r.n;
    res->bind = binds[runs / 2];
    res->frame_median = times[nt / 2];
    res->frame_min = times[0];
    res->frame_p90 = times[(nt * 9) / 10];
    res->change = (rep.before - rep.rest) / rep.rest;
    res->lambda = rep.lambda;
    /* The error of the last frame, measured: the whole mesh with the
     * corrected ROI written back (float positions), not the cubic's value. */
    float *all = malloc(sizeof(float) * 3 * (size_t)m.vertex_count);
    uint32_t *local = malloc(sizeof(uint32_t) * t.welded_count);
    if (!all || !local) {
        free(all);
        free(local);
        err = MT_ERR_NOMEM;
        goto done;
    }
    memcpy(all, m.positions, sizeof(float) * 3 * (size_t)m.vertex_count);
    for (uint32_t w = 0; w < t.welded_count; w++)
        local[w] = UINT32_MAX;
    for (uint32_t i = 0; i < r.n; i++)
        if (r.role[i] != MT_SOLVER_BOUNDARY)
            local[r.welded[i]] = i;
    for (uint32_t v = 0; v < m.vertex_count; v++)
        if (local[t.weld[v]] != UINT32_MAX)
            memcpy(all + 3 * (size_t)v, out + 3 * (size_t)local[t.weld[v]], sizeof(float) * 3);
    double v0 = volume_mesh_rest_volume(vm);
    res->error = fabs(mesh_signed_volume(all, m.faces, m.face_count) - v0) / fabs(v0);
    free(all);
    free(local);
done:
    free(out);
    free(poses);
    free(times);
    free(dist);
    roi_free(&r);
    volume_mesh_destroy(&vm);
    mesh_topology_free(&t);
    mesh_free(&m);
    return err;
}

int bench_volume(bool json, uint32_t runs)
{
    json_writer_t w;
    json_init(&w, stdout);
    if (json) {
        json_begin_object(&w);
        json_key(&w, "benchmark");
        json_string(&w, "volume");
        json_key(&w, "runs");
        json_int(&w, runs);
        json_key(&w, "frames_per_run");
        json_int(&w, FRAMES_PER_RUN);
        json_key(&w, "note");
        json_string(&w, "frame = one volume_correct (field, cubic, update) after a synthetic drag + shrink; "
                        "seconds: median / min / p90 over all frames, bind: median over runs; change = "
                        "relative volume change before correction, error = |V''-V0|/V0 of the last frame, measured on "
                        "the whole mesh with the corrected float positions; "
                        "corrected_frames: frames whose cubic had an admissible root (the others keep v')");
        json_key(&w, "target");
        json_begin_object(&w);
        json_key(&w, "roi");
        json_int(&w, 10000);
        json_key(&w, "frame_seconds");
        json_double(&w, 3e-4);
        json_end_object(&w);
        json_key(&w, "rois");
        json_begin_array(&w);
    } else {
        printf("%-26s %7s %7s %7s | %9s | %-29s | %9s %9s %8s %9s\n", "ROI", "mesh", "roi", "faces",
               "bind ms", "frame ms: median / min / p90", "change", "error", "lambda", "corrected");
    }
    for (size_t i = 0; i < sizeof volume_rois / sizeof volume_rois[0]; i++) {
        const bench_roi_spec_t *spec = &volume_rois[i];
        roi_result_t res;
        mt_diag_t d = {{0}};
        fprintf(stderr, "bench volume: %s\n", spec->name);
        int err = run_roi(spec, runs, &res, &d);
        if (err) {
            fprintf(stderr, "bench volume: skipping %s: %s\n", spec->name,
                    d.msg[0] ? d.msg : mt_strerror(err));
            continue;
        }
        if (json) {
            json_begin_object(&w);
            json_key(&w, "name");
            json_string(&w, spec->name);
            json_key(&w, "mesh_vertices");
            json_int(&w, res.mesh_vertices);
            json_key(&w, "roi_vertices");
            json_int(&w, res.roi);
            json_key(&w, "moving_vertices");
            json_int(&w, res.moving);
            json_key(&w, "faces_per_frame");
            json_int(&w, res.faces);
            json_key(&w, "bind_seconds");
            json_double(&w, res.bind);
            json_key(&w, "frame_seconds");
            json_begin_object(&w);
            json_key(&w, "median");
            json_double(&w, res.frame_median);
            json_key(&w, "min");
            json_double(&w, res.frame_min);
            json_key(&w, "p90");
            json_double(&w, res.frame_p90);
            json_end_object(&w);
            json_key(&w, "frames");
            json_int(&w, res.frames);
            json_key(&w, "corrected_frames");
            json_int(&w, res.corrected_frames);
            json_key(&w, "volume_change_before");
            json_double(&w, res.change);
            json_key(&w, "relative_error_after");
            json_double(&w, res.error);
            json_key(&w, "lambda");
            json_double(&w, res.lambda);
            json_end_object(&w);
        } else {
            printf("%-26s %7u %7u %7u | %9.3f | %8.4f / %8.4f / %8.4f | %+8.3f%% %9.2e %8.4g "
                   "%4u/%-4u\n",
                   spec->name, res.mesh_vertices, res.roi, res.faces, 1e3 * res.bind,
                   1e3 * res.frame_median, 1e3 * res.frame_min, 1e3 * res.frame_p90,
                   100.0 * res.change, res.error, res.lambda, res.corrected_frames, res.frames);
        }
    }
    if (json) {
        json_end_array(&w);
        json_end_object(&w);
        fputc('\n', stdout);
    }
    return fflush(stdout) == 0 ? MT_EXIT_OK : MT_EXIT_INPUT;
}
