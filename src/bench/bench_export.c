/* `morphtable bench export [--json] [--runs N]`: a 10 s recording of two animated parts on a 20k-vertex mesh through the frame store, the reduction and the .glb writer. */
#include "bench/bench.h"

#include "anim/anim.h"
#include "cli/cli.h"
#include "core/clock.h"
#include "core/json.h"
#include "mesh/generate.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* The frames are synthesised straight into the store, not driven by touches
 * through the app: the app renders every frame (lavapipe on a headless
 * machine), which would measure the renderer, and its drags depend on the
 * picked ROI of a given model. The motion has what an export must handle:
 * two parts (the top and the bottom end of the capsule, each about a sixth
 * of it) moving smoothly at different rhythms, holds at rest between, and a
 * widget turning and scaling the model. */
#define BENCH_FPS 60u
#define BENCH_SECONDS 10u
#define BENCH_FRAMES (BENCH_FPS * BENCH_SECONDS + 1)
#define BENCH_RINGS 200u   /* 200 × 100 + 2 = 20,002 vertices */
#define BENCH_SEGMENTS 100u

/* Weight of a vertex in a part: 0 outside, ramping to 1 over the part. */
static double part_weight(double y, double from, double to)
{
    double u = (y - from) / (to - from);
    if (u <= 0.0)
        return 0.0;
    return u >= 1.0 ? 1.0 : u * u * (3.0 - 2.0 * u);
}

/* Frame f: the top bends sideways during 0.5..6 s, the bottom swells during
 * 3..9.5 s (rest outside, so the recording starts and ends at rest); the
 * model turns 90° about y (easing out) and grows 20 % over the 10 s. */
static void synth_frame(const mesh_t *m, uint32_t f, float *pos, float model[16])
{
    const double pi = 3.14159265358979323846;
    double t = (double)f / BENCH_FPS;
    double a_top = t > 0.5 && t < 6.0 ? sin(pi * (t - 0.5) / 5.5) * sin(2.0 * pi * (t - 0.5) / 1.375) : 0.0;
    double a_bot = t > 3.0 && t < 9.5 ? sin(pi * (t - 3.0) / 6.5) * (0.5 + 0.5 * sin(2.0 * pi * (t - 3.0) / 2.1)) : 0.0;
    for (uint32_t v = 0; v < m->vertex_count; v++) {
        const float *r = m->positions + 3 * (size_t)v;
        float *q = pos + 3 * (size_t)v;
        memcpy(q, r, sizeof(float) * 3);
        double wt = part_weight(r[1], 0.65, 0.95), wb = part_weight(-r[1], 0.65, 0.95);
        if (wt > 0.0 && a_top != 0.0) {
            q[0] = (float)(r[0] + 0.4 * a_top * wt * wt);
            q[1] = (float)(r[1] - 0.1 * fabs(a_top) * wt * wt);
        }
        if (wb > 0.0 && a_bot != 0.0) {
            double g = 1.0 + 0.35 * a_bot * wb;
            q[0] = (float)(r[0] * g);
            q[2] = (float)(r[2] * g);
        }
    }
    double ang = 0.5 * pi * sin(0.5 * pi * t / BENCH_SECONDS), s = 1.0 + 0.02 * t;
    memset(model, 0, sizeof(float) * 16);
    model[0] = (float)(s * cos(ang));
    model[2] = (float)(-s * sin(ang));
    model[5] = (float)s;
    model[8] = (float)(s * sin(ang));
    model[10] = (float)(s * cos(ang));
    model[12] = (float)(0.1 * t);
    model[15] = 1.0f;
}

typedef struct bench_run {
    double record, export_s, total;
    anim_export_stats_t st;
} bench_run_t;

static int run_once(const mesh_t *m, const char *path, bench_run_t *r, mt_diag_t *d)
{
    float *pos = malloc(sizeof(float) * 3 * (size_t)m->vertex_count);
    anim_store_t *s = NULL;
    int err = pos ? anim_store_create(m->positions, m->vertex_count, &s, d) : MT_ERR_NOMEM;
    float model[16];
    /* Synthesising is not timed; pushing into the store is (the hook's cost per frame). */
    double rec = 0.0;
    for (uint32_t f = 0; !err && f < BENCH_FRAMES; f++) {
        synth_frame(m, f, pos, model);
        double t0 = mt_now();
        err = anim_store_push(s, pos, model, d);
        rec += mt_now() - t0;
    }
    free(pos);
    if (!err) {
        anim_export_desc_t desc = {.rest = m->positions, .vertex_count = m->vertex_count, .faces = m->faces,
                                   .face_count = m->face_count, .frames = s,
                                   .tolerance = ANIM_TOLERANCE_DEFAULT};
        double t0 = mt_now();
        err = anim_export_glb(path, &desc, &r->st, d);
        r->export_s = mt_now() - t0;
    }
    r->record = rec;
    r->total = r->record + r->export_s;
    anim_store_destroy(&s);
    return err;
}

int bench_export(bool json, uint32_t runs)
{
    mesh_t m = {0};
    const char *name = "capsule 20k (generated)";
    if (mesh_generate_capsule(BENCH_RINGS, BENCH_SEGMENTS, &m))
        return cli_fail(MT_EXIT_INPUT, "bench export: out of memory generating the mesh");
    const char *tmp = getenv("TMPDIR");
    char dir[4096];
    snprintf(dir, sizeof dir, "%s/morphtable-bench-export-XXXXXX", tmp && *tmp ? tmp : "/tmp");
    if (!mkdtemp(dir)) {
        mesh_free(&m);
        return cli_fail(MT_EXIT_INPUT, "bench export: cannot create a temporary folder in %s", tmp && *tmp ? tmp : "/tmp");
    }
    char path[4200];
    snprintf(path, sizeof path, "%s/bench.glb", dir);
    bench_run_t rr[64];
    double rec[64], exp[64], tot[64];
    int status = MT_EXIT_OK;
    for (uint32_t i = 0; i < runs; i++) {
        mt_diag_t d = {{0}};
        fprintf(stderr, "bench export: %s, run %u/%u\n", name, i + 1, runs);
        if (run_once(&m, path, &rr[i], &d)) {
            status = cli_fail(MT_EXIT_INPUT, "bench export: %s", d.msg);
            break;
        }
        rec[i] = rr[i].record, exp[i] = rr[i].export_s, tot[i] = rr[i].total;
    }
    unlink(path);
    rmdir(dir);
    if (status != MT_EXIT_OK) {
        mesh_free(&m);
        return status;
    }
    const anim_export_stats_t *st = &rr[0].st;
    double med_rec = cli_median(rec, runs), med_exp = cli_median(exp, runs), med_tot = cli_median(tot, runs);
    uint64_t target_dense = (uint64_t)st->targets * st->vertices * 12;
    uint64_t target_sparse = target_dense - (st->dense_bytes - st->bytes);
    double dense_store = (double)st->frames * st->vertices * 12;
    double moving_ratio = (double)st->moving_vertices / st->vertices;
    double sparse_ratio = target_dense ? (double)target_sparse / (double)target_dense : 0.0;
    if (json) {
        json_writer_t w;
        json_init(&w, stdout);
        json_begin_object(&w);
        json_key(&w, "benchmark");
        json_string(&w, "export");
        json_key(&w, "runs");
        json_int(&w, runs);
        json_key(&w, "note");
        json_string(&w, "frames synthesised into the frame store (not through the app); seconds are medians over runs; "
                        "record = pushing every frame into the store, export = reduction + writing the .glb");
        json_key(&w, "mesh");
        json_string(&w, name);
        json_key(&w, "vertices");
        json_int(&w, st->vertices);
        json_key(&w, "frames");
        json_int(&w, st->frames);
        json_key(&w, "keys");
        json_int(&w, st->keys);
        json_key(&w, "targets");
        json_int(&w, st->targets);
        json_key(&w, "transform_keys");
        json_int(&w, st->transform_keys);
        json_key(&w, "moving_vertices");
        json_int(&w, st->moving_vertices);
        json_key(&w, "bytes");
        json_int(&w, (int64_t)st->bytes);
        json_key(&w, "dense_bytes");
        json_int(&w, (int64_t)st->dense_bytes);
        json_key(&w, "target_bytes_sparse");
        json_int(&w, (int64_t)target_sparse);
        json_key(&w, "target_bytes_dense");
        json_int(&w, (int64_t)target_dense);
        json_key(&w, "sparse_over_dense");
        json_double(&w, sparse_ratio);
        json_key(&w, "moving_over_all");
        json_double(&w, moving_ratio);
        json_key(&w, "max_error");
        json_double(&w, st->max_error);
        json_key(&w, "tolerance");
        json_double(&w, st->tolerance);
        json_key(&w, "store_bytes");
        json_int(&w, (int64_t)st->store_bytes);
        json_key(&w, "dense_store_bytes");
        json_double(&w, dense_store);
        json_key(&w, "seconds");
        json_begin_object(&w);
        json_key(&w, "record");
        json_double(&w, med_rec);
        json_key(&w, "export");
        json_double(&w, med_exp);
        json_key(&w, "total");
        json_double(&w, med_tot);
        json_end_object(&w);
        json_end_object(&w);
        fputc('\n', stdout);
    } else {
        printf("%s: %u vertices, %u frames (10 s at 60 Hz), %u moving (%.1f %%)\n", name, st->vertices, st->frames,
               st->moving_vertices, 100.0 * moving_ratio);
        printf("  keys %u (%u morph targets), transform keys %u, max error %.3g (tolerance %.3g)\n", st->keys,
               st->targets, st->transform_keys, st->max_error, st->tolerance);
        printf("  .glb %.2f MB (dense targets: %.2f MB); targets sparse %.2f MB vs dense %.2f MB = %.3f "
               "(moving/all %.3f)\n",
               st->bytes / 1e6, st->dense_bytes / 1e6, target_sparse / 1e6, target_dense / 1e6, sparse_ratio,
               moving_ratio);
        printf("  frame store %.1f MB (dense would be %.1f MB)\n", st->store_bytes / 1e6, dense_store / 1e6);
        printf("  seconds (median of %u): record %.4f, export (reduce + write) %.4f, total %.4f\n", runs, med_rec,
               med_exp, med_tot);
    }
    mesh_free(&m);
    return fflush(stdout) == 0 ? MT_EXIT_OK : MT_EXIT_INPUT;
}
