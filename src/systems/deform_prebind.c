/* Prebinding (DESIGN §3.3): every part bound in the background with its ring fixed, so that a grab only adds its handles. */
#include "systems/deform_internal.h"

#include "systems/world.h"

#include "core/clock.h"
#include "core/log.h"
#include "ecs/jobs.h"
#include "solver/arap_reach.h"
#include "solver/registry.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>


/* Prebinding (DESIGN §3.3, issue 4 item 6): after load every part of the
 * current k is bound on the job thread with only its boundary ring fixed
 * (no handles), one part at a time, so that a grab on any single part only
 * adds its handle constraints (set_handles: a Schur complement, no
 * refactorization) and answers in the same frame. Memory is bounded by
 * PREBIND_MAX_ENTRIES and PREBIND_MAX_VERTICES; beyond, the least recently
 * used entry is evicted. A grabbed entry moves into the binding, and when the
 * part is released it comes back (prebind_retire: its warm start rewound),
 * so a part is bound once per load, not again after every grab: the rebind
 * ran on the job thread in the very frame of the grab and took the core the
 * renderer needed (bench frame at 20k, one finger on an 11.5k-vertex part:
 * grab frame 95 ms of CPU against a 48 ms floor; the frame thread's own
 * share of the grab was 12 ms). */
#define PREBIND_MAX_ENTRIES 32u
#define PREBIND_MAX_VERTICES 400000u
/* A grab on a prebound part adds its handles in the same frame when the
 * estimated cost of set_handles (prebound_cost) stays under this, about 4 ms
 * of CPU on this 2-core machine; beyond, on the job thread, so the frame never
 * stalls (the last result stays on screen for the frame or two it takes). */
#define PREBOUND_SYNC_BUDGET 3.0e6

struct prebind_cache {
    uint32_t k;
    uint32_t epoch;           /* bumped whenever part ids or entries' keys change (flush, edit) */
    uint32_t edit_generation; /* parts_t.edit_generation the entries and `attempted` are for */
    const mt_solver_vtable_t *vt;
    const volume_mesh_t *volume_mesh; /* the entries carry volume states for it (NULL: none) */
    prebound_t entries[PREBIND_MAX_ENTRIES];
    uint32_t count;
    uint64_t clock;
    uint64_t vertices;
    uint8_t *attempted;   /* part_count flags for this k */
    uint32_t part_count;
    bool pending;
};

static void prebound_free(const mt_solver_vtable_t *vt, prebound_t *e)
{
    if (e->state)
        vt->release(e->state);
    volume_state_destroy(&e->vstate);
    roi_set_free(&e->rois);
    memset(e, 0, sizeof *e);
}

static void prebind_flush(prebind_cache_t *c)
{
    c->epoch++;
    for (uint32_t i = 0; i < c->count; i++)
        prebound_free(c->vt, &c->entries[i]);
    c->count = 0;
    c->vertices = 0;
    free(c->attempted);
    c->attempted = NULL;
    c->part_count = 0;
}

/* Removes entry i (swap with the last). */
static void prebind_take(prebind_cache_t *c, uint32_t i, prebound_t *out)
{
    *out = c->entries[i];
    c->vertices -= out->rois.rois[0].n;
    c->entries[i] = c->entries[--c->count];
    memset(&c->entries[c->count], 0, sizeof c->entries[0]);
}

/* Adds entry *e (moved: *e is zeroed), the least recently used out until it fits. */
static void prebind_insert(prebind_cache_t *c, prebound_t *e)
{
    uint32_t n = e->rois.rois[0].n;
    while (c->count && (c->count == PREBIND_MAX_ENTRIES || c->vertices + n > PREBIND_MAX_VERTICES)) {
        uint32_t lru = 0;
        for (uint32_t i = 1; i < c->count; i++)
            if (c->entries[i].used < c->entries[lru].used)
                lru = i;
        prebound_t old;
        prebind_take(c, lru, &old);
        prebound_free(c->vt, &old);
    }
    e->used = ++c->clock;
    c->entries[c->count++] = *e;
    c->vertices += n;
    memset(e, 0, sizeof *e);
}

/* The parts changed by a hand edit (parts_t.edit_generation, issue 14): the
 * entries of parts that are still exactly as they were stay (their ROI is the
 * same vertex set, so the same factor) under their new part id; those of the
 * parts the edit cut or joined go, and the changed parts are prebound again
 * from scratch on the job thread. Returns MT_ERR_NOMEM (the cache is then
 * flushed whole). */
static int prebind_follow_edit(prebind_cache_t *c, const partition_result_t *res)
{
    c->epoch++;
    uint32_t *size = calloc(res->part_count ? res->part_count : 1, sizeof *size);
    uint8_t *attempted = calloc(res->part_count ? res->part_count : 1, 1);
    if (!size || !attempted) {
        free(size);
        free(attempted);
        prebind_flush(c);
        return MT_ERR_NOMEM;
    }
    for (uint32_t v = 0; v < res->vertex_count; v++)
        if (res->part_of_vertex[v] < res->part_count)
            size[res->part_of_vertex[v]]++;
    for (uint32_t i = 0; i < c->count;) {
        const roi_t *r = &c->entries[i].rois.rois[0];
        uint32_t part = r->vertex_count ? res->part_of_vertex[r->vertices[0]] : MESH_NONE;
        bool same = part < res->part_count && size[part] == r->vertex_count;
        for (uint32_t j = 0; same && j < r->vertex_count; j++)
            same = res->part_of_vertex[r->vertices[j]] == part;
        if (same) {
            c->entries[i].part = part;
            attempted[part] = 1;
            i++;
            continue;
        }
        prebound_t old;
        prebind_take(c, i, &old);
        prebound_free(c->vt, &old);
    }
    free(size);
    free(c->attempted);
    c->attempted = attempted;
    c->part_count = res->part_count;
    return 0;
}

/* ---- prebinding ---------------------------------------------------------- */

typedef struct prebind_job {
    ecs_world_t *world;
    const scene_components_t *sc;
    ecs_entity_t entity;
    mesh_topology_t topology;
    const float *rest;
    const partition_result_t *parts;
    const mt_solver_vtable_t *vt;
    const volume_mesh_t *volume_mesh; /* non-NULL: prebind the volume correction too */
    uint32_t k, part, vertex, epoch;
    prebound_t result;
    mt_diag_t diag;
} prebind_job_t;

static int prebind_job_run(void *user)
{
    prebind_job_t *job = user;
    roi_handle_t h = {.vertex = job->vertex, .radius = ROI_HANDLE_VERTEX_ONLY};
    roi_desc_t rd = {.topology = &job->topology, .positions = job->rest, .parts = job->parts,
                     .handles = &h, .handle_count = 1};
    int err = roi_set_build(&rd, &job->result.rois, &job->diag);
    if (err)
        return err;
    roi_t *r = &job->result.rois.rois[0];
    /* Only a plain part + ring can be matched by a later grab. */
    if (job->result.rois.count != 1 || r->bounded_by_radius || r->grown_rings || r->part_count != 1)
        return mt_diag_set(&job->diag, MT_ERR_UNSUPPORTED, "part %u is not a plain ROI", job->part);
    roi_set_unhandle(&job->result.rois);
    mt_solver_options_t opt = {0};
    if ((err = solver_bind_checked(job->vt, &r->view, &opt, &job->result.state, &job->diag))) {
        mt_diag_prefix(&job->diag, "prebinding");
        return err;
    }
    if (job->volume_mesh) {
        /* With Volume on, a grab would otherwise bind the correction on
         * the frame thread (measured at 20k: 22 ms of CPU for four parts). */
        err = roi_volume_bind(job->volume_mesh, job->parts, r, &job->result.vstate, &job->diag);
        if (err) {
            mt_diag_prefix(&job->diag, "prebinding the volume correction");
            return err;
        }
    }
    job->result.part = job->part;
    return 0;
}

static void prebind_job_done(void *user, int status)
{
    prebind_job_t *job = user;
    deform_t *df = ecs_is_alive(job->world, job->entity) ? ecs_get(job->world, job->entity, job->sc->deform) : NULL;
    prebind_cache_t *c = df ? df->prebind : NULL;
    if (c)
        c->pending = false;
    if (c && status == 0 && c->epoch == job->epoch && c->k == job->k && c->vt == job->vt &&
        c->volume_mesh == job->volume_mesh) {
        prebind_insert(c, &job->result);
    } else if (status != 0 && status != MT_ERR_UNSUPPORTED) {
        MT_DEBUG("deform", "prebinding skipped: %s (%s)", job->diag.msg, mt_strerror(status));
    }
    if (job->result.state)
        job->vt->release(job->result.state);
    volume_state_destroy(&job->result.vstate);
    roi_set_free(&job->result.rois);
    free(job);
}

/* Prebind (phase ROI_BIND, after bind): one part at a time while the job
 * thread has nothing better to do. */
void prebind_system(ecs_world_t *w, void *user, double dt)
{
    const scene_components_t *sc = user;
    jobs_resource_t *jr = world_resource(w, sc->jobs);
    if (!jr || !jr->jobs)
        return;
    ecs_iter_t it;
    ecs_query_iter(w, &(ecs_query_desc_t){.with = {sc->deform, sc->mesh, sc->parts}}, &it);
    while (ecs_iter_next(&it)) {
        deform_t *df = it.fields[0];
        const mesh_component_t *mc = it.fields[1];
        const parts_t *p = it.fields[2];
        const mt_solver_vtable_t *vt = df->solver ? df->solver : solver_find(SOLVER_DEFAULT_NAME);
        if (!p->seg || !vt || !vt->set_handles || df->bind_pending)
            continue;
        if (!df->prebind && !(df->prebind = calloc(1, sizeof *df->prebind)))
            continue;
        prebind_cache_t *c = df->prebind;
        if (c->pending)
            continue;
        const partition_result_t *res = segment_result(p->seg, p->k);
        if (c->k == p->k && c->vt == vt && c->attempted && c->edit_generation != p->edit_generation) {
            c->edit_generation = p->edit_generation;
            if (prebind_follow_edit(c, res))
                continue;
        }
        /* Volume switched on: the parts are prebound again with their
         * corrections (the grabs meanwhile bind on the job thread). */
        const volume_mesh_t *vm = df->volume_on ? df->volume_mesh : NULL;
        if (c->k != p->k || c->vt != vt || !c->attempted || (vm && c->volume_mesh != vm)) {
            prebind_flush(c);
            c->edit_generation = p->edit_generation;
            c->k = p->k;
            c->vt = vt;
            c->volume_mesh = vm;
            c->part_count = res->part_count;
            c->attempted = calloc(res->part_count ? res->part_count : 1, 1);
            if (!c->attempted)
                continue;
        }
        uint32_t part = 0;
        while (part < c->part_count && c->attempted[part])
            part++;
        if (part == c->part_count)
            continue;
        c->attempted[part] = 1;
        uint32_t vertex = MESH_NONE;
        for (uint32_t v = 0; v < res->vertex_count && vertex == MESH_NONE; v++)
            if (res->part_of_vertex[v] == part && mc->topology.vf_offset[v + 1] > mc->topology.vf_offset[v])
                vertex = v;
        if (vertex == MESH_NONE)
            continue;
        prebind_job_t *job = calloc(1, sizeof *job);
        if (!job)
            continue;
        *job = (prebind_job_t){.world = w, .sc = sc, .entity = it.entity, .topology = mc->topology,
                               .rest = mc->rest.positions, .parts = res, .vt = vt, .volume_mesh = c->volume_mesh,
                               .k = p->k, .part = part, .vertex = vertex, .epoch = c->epoch};
        if (jobs_submit(jr->jobs, prebind_job_run, prebind_job_done, job, NULL) != 0) {
            free(job);
            continue;
        }
        c->pending = true;
    }
}

/* Every handle of `rd` on one prebound part, its disc inside: that part's
 * state and its own ROI with the handles put on it, nothing built. */
deform_binding_t *bind_prebound_part(deform_t *df, const roi_desc_t *rd, const ecs_entity_t *handles,
                                     const mt_solver_vtable_t *vt)
{
    prebind_cache_t *c = df->prebind;
    if (!c || c->vt != vt || !vt->set_handles || c->count == 0)
        return NULL;
    deform_binding_t *b = calloc(1, sizeof *b);
    if (!b)
        return NULL;
    b->generation = df->generation;
    b->vt = vt;
    b->handle_count = rd->handle_count;
    /* Every handle on one prebound part, its disc inside: the part's own ROI
     * takes the handles (roi_set_rehandle), nothing is built. */
    uint32_t part = rd->parts && rd->handle_count && rd->handles[0].vertex < rd->parts->vertex_count
                        ? rd->parts->part_of_vertex[rd->handles[0].vertex]
                        : MESH_NONE;
    for (uint32_t i = 0; part != MESH_NONE && i < c->count; i++) {
        if (c->entries[i].part != part || roi_set_rehandle(rd, &c->entries[i].rois) != 0)
            continue;
        prebound_t e;
        prebind_take(c, i, &e);
        b->rois = e.rois;
        b->rehandled = true;
        if (binding_alloc(b, handles) != 0 || !(b->vstates = calloc(1, sizeof *b->vstates))) {
            roi_set_unhandle(&b->rois);
            e.rois = b->rois;
            b->rois = (roi_set_t){0};
            prebind_insert(c, &e);
            binding_free(b);
            return NULL;
        }
        b->states[0] = e.state;
        b->vstates[0] = e.vstate;
        b->taken[0] = (prebound_t){.part = e.part};
        b->prebind_epoch = c->epoch;
        return b;
    }
    free(b);
    return NULL;
}

/* Whether two handles of `rd` lie on two parts that touch (the partition's
 * adjacency). Algorithm 3.1 (roi_set_build) puts such handles in one ROI,
 * which holds both parts' vertices and so is no prebound part (a prebound
 * ROI is one part and its ring): the merged ROI need not be built on the
 * frame thread to learn that (at 20k, four fingers on the four parts of
 * bench frame's figure: 5 ms of CPU in the touch's frame, a 11.6k-vertex
 * ROI built and dropped). Pairs of handles × the adjacency's pairs: both
 * are small (HANDLE_MAX; one pair per touching couple of parts). */
static bool handles_on_touching_parts(const roi_desc_t *rd)
{
    const partition_result_t *p = rd->parts;
    if (!p || !p->adjacency)
        return false;
    for (uint32_t h = 0; h < rd->handle_count; h++)
        for (uint32_t g = 0; g < h; g++) {
            uint32_t vh = rd->handles[h].vertex, vg = rd->handles[g].vertex;
            if (vh >= p->vertex_count || vg >= p->vertex_count)
                continue;
            uint32_t a = p->part_of_vertex[vg], b = p->part_of_vertex[vh];
            if (a == b || a >= p->part_count || b >= p->part_count)
                continue;
            for (uint32_t k = 0; k < p->adjacency_count; k++) {
                uint32_t x = p->adjacency[2 * k], y = p->adjacency[2 * k + 1];
                if ((x == a && y == b) || (x == b && y == a))
                    return true;
            }
        }
    return false;
}

/* The same-frame path: when every ROI of the new handle set is a prebound
 * part, take those states and add the handles (set_handles) right here. */
deform_binding_t *bind_from_prebound(deform_t *df, const roi_desc_t *rd, const ecs_entity_t *handles,
                                     const mt_solver_vtable_t *vt)
{
    deform_binding_t *b = bind_prebound_part(df, rd, handles, vt);
    prebind_cache_t *c = df->prebind;
    if (b || !c || c->vt != vt || !vt->set_handles || c->count == 0 || handles_on_touching_parts(rd))
        return b;
    if (!(b = calloc(1, sizeof *b)))
        return NULL;
    b->generation = df->generation;
    b->vt = vt;
    b->handle_count = rd->handle_count;
    if (roi_set_build(rd, &b->rois, NULL) != 0) {
        free(b);
        return NULL;
    }
    uint32_t match[HANDLE_MAX];
    bool all = b->rois.count <= HANDLE_MAX;
    for (uint32_t r = 0; r < b->rois.count && all; r++) {
        const roi_t *roi = &b->rois.rois[r];
        match[r] = UINT32_MAX;
        for (uint32_t i = 0; i < c->count && match[r] == UINT32_MAX; i++) {
            const roi_t *pre = &c->entries[i].rois.rois[0];
            /* The same vertices AND the same fixed ring: a grab whose disc
             * reaches past the part can give the same vertex set with a
             * ring vertex of the part moving, which the prebound factor
             * holds fixed (its set_handles would refuse that handle). */
            if (pre->n == roi->n && pre->boundary_count == roi->boundary_count &&
                !memcmp(pre->welded, roi->welded, sizeof(uint32_t) * roi->n) &&
                !memcmp(pre->boundary, roi->boundary, sizeof(uint32_t) * roi->boundary_count))
                match[r] = i;
        }
        all = match[r] != UINT32_MAX;
    }
    if (!all || binding_alloc(b, handles) != 0 ||
        !(b->vstates = calloc(b->rois.count ? b->rois.count : 1, sizeof *b->vstates))) {
        binding_free(b);
        return NULL;
    }
    /* Take the entries out (highest index first, so swaps don't move the others we need). */
    for (uint32_t pass = 0; pass < b->rois.count; pass++) {
        uint32_t best = UINT32_MAX, best_r = 0;
        for (uint32_t r = 0; r < b->rois.count; r++)
            if (!b->states[r] && (best == UINT32_MAX || match[r] > best))
                best = match[r], best_r = r;
        prebound_t e;
        uint32_t moved_from = c->count - 1;
        prebind_take(c, best, &e);
        for (uint32_t r = 0; r < b->rois.count; r++)
            if (!b->states[r] && match[r] == moved_from)
                match[r] = best;
        b->states[best_r] = e.state;
        b->vstates[best_r] = e.vstate;
        b->taken[best_r] = (prebound_t){.part = e.part, .rois = e.rois};
    }
    b->prebind_epoch = c->epoch;
    return b;
}

/* A prebound state made ready for its next grab: the pose of a warm-started
 * solver back at rest (its next set_handles replaces the handles, and the
 * volume state's too). Only the built-in solvers: what a plugin keeps between
 * solves is not ours to know, so its parts are bound again instead. */
static bool prebound_rewind(const mt_solver_vtable_t *vt, void *state)
{
    if (vt == solver_arap_reach()) {
        arap_reach_reset(state);
        return true;
    }
    return vt == solver_find("laplacian"); /* direct: nothing carries over between solves */
}

static void retire(deform_t *df, deform_binding_t *b, bool give_back)
{
    if (!b)
        return;
    prebind_cache_t *c = df->prebind;
    bool ours = c && b->taken && c->epoch == b->prebind_epoch && c->vt == b->vt;
    if (b->rehandled && b->taken) {
        /* The ROI is the part's own: back to it without the handles. */
        roi_set_unhandle(&b->rois);
        b->taken[0].rois = b->rois;
        b->rois.rois = NULL; /* the arrays are the entry's now; the count stays for binding_free */
        b->rois.roi_of = b->rois.local_of = b->rois.handle_roi = b->rois.handle_local = b->rois.handle_size = NULL;
        b->rehandled = false;
    }
    for (uint32_t r = 0; b->taken && r < b->rois.count; r++) {
        prebound_t *t = &b->taken[r];
        if (!t->rois.count)
            continue;
        bool keep = give_back && ours && b->states[r] && prebound_rewind(b->vt, b->states[r]);
        if (keep && c->volume_mesh && !b->vstates[r])
            keep = false; /* the cache's entries carry their volume states */
        if (!keep) {
            if (ours && c->attempted && t->part < c->part_count)
                c->attempted[t->part] = 0; /* bound again, now that it is released */
            continue;
        }
        prebound_t e = {.part = t->part, .rois = t->rois, .state = b->states[r]};
        if (c->volume_mesh)
            e.vstate = b->vstates[r];
        else if (b->vstates)
            volume_state_destroy(&b->vstates[r]); /* bound for this grab alone (Volume came on meanwhile) */
        memset(t, 0, sizeof *t);
        b->states[r] = NULL;
        if (b->vstates)
            b->vstates[r] = NULL;
        prebind_insert(c, &e);
    }
    binding_free(b);
}

/* The handle constraints added to prebound states (a Schur complement per
 * ROI: cost grows with handle vertices × ROI size). Safe on the job thread:
 * it touches only `b`. */
int prebound_set_handles(deform_binding_t *b, mt_diag_t *d)
{
    double t0 = mt_now();
    for (uint32_t r = 0; r < b->rois.count; r++) {
        const roi_t *roi = &b->rois.rois[r];
        char msg[256] = "";
        if (b->vt->set_handles(b->states[r], roi->handle_of, roi->view.handle_count, msg, sizeof msg) != 0)
            return mt_diag_set(d, MT_ERR_INVALID, "adding handles to a prebound part failed: %s", msg);
    }
    b->seconds_handles = mt_now() - t0;
    return 0;
}

/* Estimated cost of prebound_set_handles, in the units of PREBOUND_SYNC_BUDGET:
 * the Schur path's own count (src/solver/laplacian.c, DESIGN §3.3), 3 solves
 * per handle vertex m and per handle h, each ≈ 4 nnz(L), plus the (3m)³/3
 * dense Cholesky. nnz(L) is the prebound factor's (the solver's stats); a
 * solver that reports none gets 1.3 n^1.9, what the coupled 3n×3n factors of
 * Spot's parts measure (n = 43..828: nnz(L) = 1.8k..339k). Measured, thread
 * CPU on this busy 2-core machine: 0.3–1.2 ns per unit (Spot, n = 43..828,
 * m = 1..10: 0.03–22 ms). The old estimate, handles × n, missed the
 * superlinear factor: a grab of 10 fingers on Spot's 828-vertex body part
 * counted 8280 < 12000 and ran 22–90 ms on the frame thread, which a busy
 * machine stretched to the soak's 448–505 ms worst frames. */
static double prebound_cost(const deform_binding_t *b)
{
    double c = 0.0;
    for (uint32_t r = 0; r < b->rois.count; r++) {
        const roi_t *roi = &b->rois.rois[r];
        mt_solver_stats_t st = {0};
        if (b->vt->stats && b->states[r])
            b->vt->stats(b->states[r], &st);
        double nnz = st.factor_nonzeros ? (double)st.factor_nonzeros : 1.3 * pow((double)roi->n, 1.9);
        double m = roi->handle_vertex_count, h = roi->view.handle_count;
        if (b->vt == solver_arap_reach())
            /* One pull per handle (its disc's centroid) on a per-coordinate
             * factor: a back substitution per handle (W = L⁻¹C) and the h×h
             * Woodbury matrix (arap_reach.h). */
            c += 4.0 * h * nnz + 2.0 * h * h * roi->n;
        else
            c += 12.0 * (m + h) * nnz + 9.0 * m * m * m;
    }
    return c;
}

/* Within PREBOUND_SYNC_BUDGET, or for arap-reach within one iteration of the
 * ROIs it binds: the frame that shows the new binding runs at least one
 * iteration of each anyway (solve_system), and up to three pulls cost one
 * 3-column back substitution (4 nnz(L) each), less than an iteration's
 * 6-column solve and local step (12 nnz(L) and more: iteration_flops in
 * arap_reach.c). So on a big part the grab costs the touch's frame at most
 * about one more iteration and the part bends in that frame, rather than a
 * frame or two later from the job thread (bench frame at 160k, one finger on
 * a 27.8k-vertex part: set_handles went to the job thread and the part
 * answered 250-420 ms after the touch, 1-2 frames of 160 ms of CPU). */
bool prebound_fits_frame(const deform_binding_t *b)
{
    double budget = PREBOUND_SYNC_BUDGET;
    if (b->vt == solver_arap_reach()) {
        double iteration = 0.0;
        for (uint32_t r = 0; r < b->rois.count; r++) {
            arap_reach_info_t ai;
            arap_reach_get_info(b->states[r], &ai);
            iteration += ai.flops_per_iteration;
        }
        budget = fmax(budget, iteration);
    }
    return prebound_cost(b) <= budget;
}

uint32_t prebind_count(const prebind_cache_t *c) { return c ? c->count : 0; }

bool prebind_busy(const prebind_cache_t *c) { return c && c->pending; }

void prebind_destroy(prebind_cache_t **c)
{
    if (!c || !*c)
        return;
    prebind_flush(*c);
    free(*c);
    *c = NULL;
}

void prebind_retire(deform_t *df, deform_binding_t *b) { retire(df, b, true); }

void prebind_drop(deform_t *df, deform_binding_t *b) { retire(df, b, false); }
