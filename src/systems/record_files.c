/* Record system: the recording's files: saving a take, the autosave job, and the .glb export job (DESIGN §6). */
#include "systems/record_internal.h"

#include "core/atomic_file.h"
#include "core/log.h"
#include "ecs/jobs.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* ---- notices and files --------------------------------------------------------------- */

void record__notice_fail(ecs_world_t *w, const scene_components_t *sc, const char *what, const mt_diag_t *d)
{
    MT_WARN("record", "%s: %s", what, d->msg);
    notice_post(w, sc, "%s: %s", what, d->msg);
}

/* A new file name in the recordings folder: recording-YYYYMMDD-HHMMSS[-N].replay. */
static int new_path(record_resource_t *r, mt_diag_t *d)
{
    if (!r->dir[0])
        return mt_diag_set(d, MT_ERR_UNSUPPORTED, "no recordings folder");
    int err = mt_make_dirs(r->dir, 0777, d);
    if (err)
        return err;
    time_t now = time(NULL);
    struct tm tm;
    localtime_r(&now, &tm);
    char stamp[32];
    strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &tm);
    for (int n = 1; n < 1000; n++) {
        char suffix[16] = "";
        if (n > 1)
            snprintf(suffix, sizeof suffix, "-%d", n);
        int len = snprintf(r->path, sizeof r->path, "%s/recording-%s%s.replay", r->dir, stamp, suffix);
        if (len < 0 || (size_t)len >= sizeof r->path)
            return mt_diag_set(d, MT_ERR_RANGE, "the recordings folder path is too long");
        FILE *f = fopen(r->path, "r");
        if (!f)
            return 0;
        fclose(f);
    }
    r->path[0] = 0;
    return mt_diag_set(d, MT_ERR_IO, "%s: cannot find a free recording name", r->dir);
}

void record__save(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    mt_diag_t d = {{0}};
    if (!r->path[0] && new_path(r, &d)) {
        if (!r->st->notified_no_dir)
            record__notice_fail(w, sc, "the recording is not saved", &d);
        r->st->notified_no_dir = true;
        return;
    }
    if (recording_write(r->path, &r->rec, &d)) {
        record__notice_fail(w, sc, "cannot save the recording", &d);
        return;
    }
    MT_INFO("record", "saved %u layer(s) to %s", r->rec.layer_count, r->path);
}

/* A deep copy of the recording with the take in progress as its newest layer
 * (closed at `clock`), for the autosave job. */
static int snapshot(const record_resource_t *r, double clock, recording_t *out)
{
    recording_init(out);
    memcpy(out->preamble, r->rec.preamble, sizeof out->preamble);
    out->preamble_count = r->rec.preamble_count;
    uint32_t n = r->rec.layer_count;
    for (uint32_t i = 0; i <= n && i < RECORDING_MAX_LAYERS; i++) {
        const recording_layer_t *src = i < n ? &r->rec.layers[i] : &r->st->take;
        recording_layer_t *dst = &out->layers[out->layer_count++];
        *dst = *src;
        dst->cap = src->count;
        dst->cmds = malloc(sizeof *dst->cmds * (src->count ? src->count : 1));
        if (!dst->cmds) {
            dst->count = 0;
            recording_free(out);
            return MT_ERR_NOMEM;
        }
        if (src->count)
            memcpy(dst->cmds, src->cmds, sizeof *dst->cmds * src->count);
        if (i == n && recording_layer_close(dst, clock, NULL)) {
            recording_free(out);
            return MT_ERR_NOMEM;
        }
    }
    return 0;
}

typedef struct autosave_job {
    ecs_world_t *w;
    const scene_components_t *sc;
    recording_t rec;
    char path[4200];
    mt_diag_t d;
} autosave_job_t;

static int autosave_run(void *user)
{
    autosave_job_t *job = user;
    return recording_write(job->path, &job->rec, &job->d);
}

static void autosave_done(void *user, int status)
{
    autosave_job_t *job = user;
    record_resource_t *r = record__res(job->w, job->sc);
    if (r) {
        r->st->autosave_busy = false;
        if (status && status != JOBS_CANCELLED)
            MT_WARN("record", "autosave failed: %s", job->d.msg);
    }
    recording_free(&job->rec);
    free(job);
}

void record__autosave(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    record_state_t *st = r->st;
    if (!r->dir[0] || st->autosave_busy || mt_make_dirs(r->dir, 0777, NULL))
        return;
    autosave_job_t *job = calloc(1, sizeof *job);
    if (!job)
        return;
    *job = (autosave_job_t){.w = w, .sc = sc};
    snprintf(job->path, sizeof job->path, "%s/%s", r->dir, AUTOSAVE_NAME);
    if (snapshot(r, r->clock_ms, &job->rec)) {
        free(job);
        return;
    }
    jobs_resource_t *jr = world_resource(w, sc->jobs);
    if (jr && jr->jobs && jobs_submit(jr->jobs, autosave_run, autosave_done, job, NULL) == 0) {
        st->autosave_busy = true;
        return;
    }
    autosave_done(job, autosave_run(job)); /* no job thread: write it here */
}

/* ---- export ------------------------------------------------------------------------ */

typedef struct export_job {
    ecs_world_t *w;
    const scene_components_t *sc;
    anim_store_t *store;
    double *times;
    uint32_t gen;
    const float *rest;
    const uint32_t *faces;
    const mesh_appearance_t *look; /* the model's (read only; the model outlives the job) */
    uint32_t nv, nf;
    double fps;
    char path[4096];
    anim_export_stats_t stats;
    mt_diag_t d;
} export_job_t;

static int export_run(void *user)
{
    export_job_t *job = user;
    anim_export_desc_t desc = {.rest = job->rest, .vertex_count = job->nv, .faces = job->faces,
                               .face_count = job->nf, .frames = job->store, .tolerance = ANIM_TOLERANCE_DEFAULT,
                               .fps = job->fps, .name = "model", .look = job->look};
    return anim_export_glb(job->path, &desc, &job->stats, &job->d);
}

static void export_done(void *user, int status)
{
    export_job_t *job = user;
    record_resource_t *r = record__res(job->w, job->sc);
    if (r) {
        r->export_busy = false;
        if (status == 0) {
            snprintf(r->export_path, sizeof r->export_path, "%s", job->path);
            r->export_targets = job->stats.targets;
            notice_post(job->w, job->sc, "Exported %u frames (%u morph targets) to %s", job->stats.frames,
                      job->stats.targets, job->path);
        } else {
            mt_diag_t d = job->d;
            if (status == JOBS_CANCELLED)
                mt_diag_set(&d, status, "cancelled");
            record__notice_fail(job->w, job->sc, "export failed", &d);
        }
        /* The frames come back unless a new pass has begun meanwhile. */
        if (!r->st->store && r->st->store_gen == job->gen) {
            r->st->store = job->store;
            r->st->store_t = job->times;
            job->store = NULL;
            job->times = NULL;
        }
    }
    anim_store_destroy(&job->store);
    free(job->times);
    free(job);
}

void record__export_submit(ecs_world_t *w, const scene_components_t *sc, record_resource_t *r)
{
    record_state_t *st = r->st;
    ecs_entity_t e;
    mesh_component_t *mc;
    transform_t *tf;
    mt_diag_t d = {{0}};
    r->exporting = false;
    if (!record__store_complete(r) || !world_find_model(w, sc, &e, &mc, &tf)) {
        notice_post(w, sc, "export failed: the frames of the recording are not complete");
        return;
    }
    if (!r->path[0] && new_path(r, &d)) {
        record__notice_fail(w, sc, "cannot export", &d);
        return;
    }
    export_job_t *job = calloc(1, sizeof *job);
    if (!job)
        return;
    *job = (export_job_t){.w = w, .sc = sc, .store = st->store, .times = st->store_t, .gen = st->store_gen,
                          .rest = mc->rest.positions, .faces = mc->rest.faces, .look = &mc->rest.look,
                          .nv = mc->rest.vertex_count,
                          .nf = mc->rest.face_count, .fps = 1.0 / record_seek_dt(r)};
    size_t n = strlen(r->path);
    const char *ext = ".replay";
    size_t el = strlen(ext);
    if (n > el && !strcmp(r->path + n - el, ext))
        n -= el;
    if (n + 5 > sizeof job->path) {
        free(job);
        notice_post(w, sc, "cannot export: the recording's path is too long");
        return;
    }
    memcpy(job->path, r->path, n);
    memcpy(job->path + n, ".glb", 5);
    st->store = NULL;
    st->store_t = NULL;
    st->store_cap = 0;
    r->export_busy = true;
    notice_post(w, sc, "Exporting %u frames to %s ...", anim_store_frame_count(job->store), job->path);
    jobs_resource_t *jr = world_resource(w, sc->jobs);
    if (jr && jr->jobs && jobs_submit(jr->jobs, export_run, export_done, job, NULL) == 0)
        return;
    export_done(job, export_run(job)); /* no job thread: here */
}

