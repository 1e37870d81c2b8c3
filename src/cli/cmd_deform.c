/* `morphtable deform MODEL --handle V:DX,DY,DZ ...`: batch Laplacian editing of the parts under the handles (issue 4 item 5, DESIGN §8). */
#include "cli/cli.h"

#include "core/atomic_file.h"
#include "core/clock.h"
#include "core/json.h"
#include "core/sort.h"
#include "mesh/io.h"
#include "mesh/segment.h"
#include "solver/drive.h"
#include "solver/registry.h"
#include "solver/roi.h"
#include "solver/volume.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

static const char deform_usage[] =
    "usage: morphtable deform MODEL --handle V:DX,DY,DZ [--handle ...] [--k K|auto] [--solver NAME]\n"
    "                               [--solver-plugin PATH] [--volume] [--out FILE.obj|.ply]\n"
    "                               [--json FILE] [--no-cache]";

/* At most this many --handle options (fingers, scripts): keeps the O(h²)
 * pairing in roi_set_build trivially cheap. */
#define DEFORM_MAX_HANDLES 1024u

typedef struct deform_handle {
    uint32_t vertex;  /* index in the file's vertex order */
    float delta[3];   /* displacement, model units */
} deform_handle_t;

/* "V:DX,DY,DZ": a whole decimal vertex index, a colon, three finite numbers
 * separated by commas, nothing else. */
static bool parse_handle(const char *s, deform_handle_t *out)
{
    const char *colon = strchr(s, ':');
    if (!colon || colon == s || colon - s > 10)
        return false;
    char idx[16];
    memcpy(idx, s, (size_t)(colon - s));
    idx[colon - s] = 0;
    if (!cli_parse_u32(idx, 0, UINT32_MAX - 1, &out->vertex))
        return false;
    const char *p = colon + 1;
    for (int c = 0; c < 3; c++) {
        if (!*p || *p == ',' || *p == ' ' || *p == '\t')
            return false;
        errno = 0;
        char *end;
        double v = strtod(p, &end);
        if (end == p || errno == ERANGE || !isfinite(v) || fabs(v) > 3.0e38)
            return false;
        out->delta[c] = (float)v;
        if (c < 2 && *end != ',')
            return false;
        if (c == 2 && *end)
            return false;
        p = end + 1;
    }
    return true;
}

static bool has_mesh_extension(const char *path)
{
    const char *slash = strrchr(path, '/');
    const char *dot = strrchr(slash ? slash + 1 : path, '.');
    return dot && (!strcasecmp(dot, ".obj") || !strcasecmp(dot, ".ply"));
}

/* welded id -> the file's vertices that weld to it (CSR, ascending). */
typedef struct input_map {
    uint32_t *offset, *input;
    uint32_t *scratch; /* vertex_count: sorted output lists */
} input_map_t;

static int input_map_build(const mesh_topology_t *t, input_map_t *im)
{
    im->offset = calloc((size_t)t->welded_count + 1, sizeof(uint32_t));
    im->input = malloc(sizeof(uint32_t) * (t->vertex_count ? t->vertex_count : 1));
    im->scratch = malloc(sizeof(uint32_t) * (t->vertex_count ? t->vertex_count : 1));
    uint32_t *fill = calloc((size_t)t->welded_count + 1, sizeof(uint32_t));
    if (!im->offset || !im->input || !im->scratch || !fill) {
        free(fill);
        return MT_ERR_NOMEM;
    }
    for (uint32_t i = 0; i < t->vertex_count; i++)
        im->offset[t->weld[i] + 1]++;
    for (uint32_t w = 0; w < t->welded_count; w++)
        im->offset[w + 1] += im->offset[w];
    for (uint32_t i = 0; i < t->vertex_count; i++)
        im->input[im->offset[t->weld[i]] + fill[t->weld[i]]++] = i;
    free(fill);
    return 0;
}

static void input_map_free(input_map_t *im)
{
    free(im->offset);
    free(im->input);
    free(im->scratch);
}

/* A welded-id list as the file's vertex ids: every input vertex that welds to
 * one of them (duplicates included, so a script can index the file), sorted. */
static void json_input_ids(json_writer_t *jw, const input_map_t *im, const uint32_t *welded,
                           uint32_t count)
{
    uint32_t n = 0;
    for (uint32_t k = 0; k < count; k++)
        for (uint32_t j = im->offset[welded[k]]; j < im->offset[welded[k] + 1]; j++)
            im->scratch[n++] = im->input[j];
    qsort(im->scratch, n, sizeof(uint32_t), sort_cmp_u32);
    json_u32_array(jw, im->scratch, n);
}

typedef struct deform_result {
    const char *solver;
    uint32_t k;      /* the level's part count for auto (as `partition --k auto` reports it) */
    bool k_auto;
    double seconds_partition, seconds_roi, seconds_bind, seconds_solve;
    double max_handle_error;
    bool volume;                 /* --volume: the correction ran */
    volume_report_t volume_total; /* whole mesh: rest V0, before V', after V'' */
} deform_result_t;

static int write_json(const char *path, const mesh_topology_t *t, const roi_set_t *rs,
                      const deform_result_t *res, mt_diag_t *d)
{
    input_map_t im = {0};
    if (input_map_build(t, &im)) {
        input_map_free(&im);
        return mt_diag_set(d, MT_ERR_NOMEM, "%s: out of memory", path);
    }
    atomic_file_t af;
    int err = atomic_file_open(&af, path, d);
    if (err) {
        input_map_free(&im);
        return err;
    }
    json_writer_t w;
    json_init(&w, af.f);
    json_begin_object(&w);
    json_key(&w, "solver");
    json_string(&w, res->solver);
    json_key(&w, "k");
    json_int(&w, res->k);
    json_key(&w, "auto");
    json_bool(&w, res->k_auto);
    json_key(&w, "handle_radius");
    json_double(&w, rs->handle_radius);
    json_key(&w, "rois");
    json_begin_array(&w);
    for (uint32_t r = 0; r < rs->count; r++) {
        const roi_t *roi = &rs->rois[r];
        json_begin_object(&w);
        json_key(&w, "vertices");
        json_input_ids(&w, &im, roi->vertices, roi->vertex_count);
        json_key(&w, "boundary");
        json_input_ids(&w, &im, roi->boundary, roi->boundary_count);
        json_key(&w, "handles");
        json_input_ids(&w, &im, roi->handle_vertices, roi->handle_vertex_count);
        json_key(&w, "handle_ids");
        json_u32_array(&w, roi->handle_request, roi->handle_count);
        json_key(&w, "parts");
        json_u32_array(&w, roi->parts, roi->part_count);
        json_key(&w, "bounded_by_radius");
        json_bool(&w, roi->bounded_by_radius);
        json_end_object(&w);
    }
    json_end_array(&w);
    json_key(&w, "seconds");
    json_begin_object(&w);
    json_key(&w, "bind");
    json_double(&w, res->seconds_bind);
    json_key(&w, "solve");
    json_double(&w, res->seconds_solve);
    json_key(&w, "partition");
    json_double(&w, res->seconds_partition);
    json_key(&w, "roi");
    json_double(&w, res->seconds_roi);
    json_end_object(&w);
    json_key(&w, "max_handle_error");
    json_double(&w, res->max_handle_error);
    if (res->volume) {
        static const char *status_names[] = {"corrected", "unchanged", "no_field", "no_root"};
        json_key(&w, "volume");
        json_begin_object(&w);
        json_key(&w, "rest");
        json_double(&w, res->volume_total.rest);
        json_key(&w, "before");
        json_double(&w, res->volume_total.before);
        json_key(&w, "after");
        json_double(&w, res->volume_total.after);
        json_key(&w, "status");
        json_string(&w, res->volume_total.status < 4 ? status_names[res->volume_total.status] : "?");
        json_end_object(&w);
    }
    json_end_object(&w);
    fputc('\n', af.f);
    input_map_free(&im);
    return atomic_file_commit(&af, d);
}

/* Volume preservation after the solve (DESIGN §4): one state per ROI, one λ
 * each, solved in turn against the whole closed mesh (volume_set_correct). */
static int correct_volume(const volume_mesh_t *vm, const roi_set_t *rs, const partition_result_t *parts,
                          float **solved, deform_result_t *res, mt_diag_t *d)
{
    volume_state_t **states = calloc(rs->count ? rs->count : 1, sizeof *states);
    volume_set_t *set = NULL;
    int err = states ? 0 : mt_diag_set(d, MT_ERR_NOMEM, "out of memory");
    for (uint32_t r = 0; r < rs->count && !err; r++) {
        const roi_t *roi = &rs->rois[r];
        uint32_t *part = malloc(sizeof(uint32_t) * (roi->n ? roi->n : 1));
        if (!part) {
            err = mt_diag_set(d, MT_ERR_NOMEM, "out of memory");
            break;
        }
        for (uint32_t i = 0; i < roi->n; i++)
            part[i] = parts ? parts->part_of_vertex[roi->welded[i]] : 0;
        volume_bind_desc_t bd = {.roi = &roi->view, .welded = roi->welded, .part = part};
        err = volume_bind(vm, &bd, &states[r], d);
        free(part);
    }
    if (!err)
        err = volume_set_create(states, rs->count, &set, d);
    /* volume_set_correct gives no message of its own: its one failure on
     * valid states is a volume or field that is not finite, which only a
     * displacement far beyond the model's size (e.g. 1e20) produces. */
    if (!err && volume_set_correct(set, (const float *const *)solved, solved, NULL, &res->volume_total))
        err = mt_diag_set(d, MT_ERR_RANGE,
                          "--volume: the deformed volume is not finite (the handle displacements are too large for "
                          "the volume computation; give displacements on the scale of the model)");
    if (!err) {
        res->volume = true;
        if (res->volume_total.status == VOLUME_NO_ROOT)
            cli_note("warning: volume preservation could not restore the volume (%+.2f%% remains): the "
                     "correction field cannot undo this drag",
                     100.0 * (res->volume_total.after - res->volume_total.rest) / res->volume_total.rest);
    }
    volume_set_destroy(&set);
    for (uint32_t r = 0; states && r < rs->count; r++)
        volume_state_destroy(&states[r]);
    free(states);
    return err;
}

/* Binds and solves every ROI; positions (the file's order) receive the result.
 * An iterative solver is driven as a finger would (solver_drive: the drag
 * in 10 solves, then until the pose settles), so the file holds the pose the
 * app shows once the finger has stopped. mesh_volume: the closed mesh's
 * volume for a solver that keeps volume (0: open). */
static int solve_rois(const mt_solver_vtable_t *vt, const roi_set_t *rs, const float *t_request,
                      const mesh_topology_t *t, const volume_mesh_t *vm, const partition_result_t *parts,
                      double mesh_volume, float *positions, deform_result_t *res, mt_diag_t *d)
{
    float **solved = calloc(rs->count ? rs->count : 1, sizeof(float *));
    float *t_local = malloc(sizeof(float) * 3 * (rs->handle_count ? rs->handle_count : 1));
    int err = solved && t_local ? 0 : mt_diag_set(d, MT_ERR_NOMEM, "out of memory");
    mt_solver_options_t opt = {0};
    for (uint32_t r = 0; r < rs->count && !err; r++) {
        const roi_t *roi = &rs->rois[r];
        void *state = NULL;
        /* Room for the guard zone of solver_solve_checked. */
        solved[r] = malloc(sizeof(float) * solver_result_floats(roi->n));
        if (!solved[r]) {
            err = mt_diag_set(d, MT_ERR_NOMEM, "out of memory");
            break;
        }
        /* The checked calls catch an error return, a non-finite position
         * (never handed to a file: issue 4) and a result of the wrong size. */
        double t0 = mt_now();
        err = solver_bind_checked(vt, &roi->view, &opt, &state, d);
        double t1 = mt_now();
        res->seconds_bind += t1 - t0;
        if (!err) {
            roi_gather_translations(roi, t_request, t_local);
            if (mesh_volume > 0)
                solver_set_volume_scale(vt, state, mesh_volume);
            t0 = mt_now();
            err = solver_drive(vt, state, &roi->view, t_local, NULL, solved[r], NULL, NULL, d);
            res->seconds_solve += mt_now() - t0;
            vt->release(state);
        }
        if (err) {
            char which[32];
            snprintf(which, sizeof which, "ROI %u", r);
            if (rs->count > 1)
                mt_diag_prefix(d, which);
            break;
        }
        double e = roi_handle_error(roi, t_local, solved[r]);
        if (e > res->max_handle_error)
            res->max_handle_error = e;
    }
    if (!err && vm)
        err = correct_volume(vm, rs, parts, solved, res, d);
    if (!err && roi_set_apply(rs, t, (const float *const *)solved, positions))
        err = mt_diag_set(d, MT_ERR_INVALID, "internal: could not apply the ROI solutions");
    for (uint32_t r = 0; solved && r < rs->count; r++)
        free(solved[r]);
    free(solved);
    free(t_local);
    return err;
}

static int deform(const char *path, const deform_handle_t *handles, uint32_t handle_count,
                  uint32_t k, const mt_solver_vtable_t *vt, bool no_cache, bool volume,
                  const char *out_path, const char *json_path)
{
    volume_mesh_t *vm = NULL;
    mesh_t m = {0};
    mt_diag_t d = {{0}};
    if (mesh_load(path, &m, &d))
        return cli_fail(MT_EXIT_INPUT, "%s", d.msg);
    int status = MT_EXIT_OK;
    mesh_topology_t t = {0};
    segmentation_t s = {0};
    roi_set_t rs = {0};
    roi_handle_t *rh = calloc(handle_count, sizeof(roi_handle_t));
    float *t_request = calloc(3 * (size_t)handle_count, sizeof(float));
    float *positions = malloc(sizeof(float) * 3 * (m.vertex_count ? m.vertex_count : 1));
    if (!rh || !t_request || !positions) {
        status = cli_fail(MT_EXIT_INPUT, "%s: out of memory", path);
        goto out;
    }
    for (uint32_t h = 0; h < handle_count; h++)
        if (handles[h].vertex >= m.vertex_count) {
            status = cli_fail(MT_EXIT_INPUT,
                              "%s: --handle %u: vertex %u out of range (the file has %u vertices)",
                              path, h, handles[h].vertex, m.vertex_count);
            goto out;
        }
    if (mesh_topology_build(&m, &t)) {
        status = cli_fail(MT_EXIT_INPUT, "%s: cannot build the topology", path);
        goto out;
    }
    /* Refuse --volume on an open mesh before any work (and before any output). */
    if (volume && volume_mesh_create(&(volume_mesh_desc_t){.topology = &t, .positions = m.positions},
                                     &vm, &d)) {
        status = cli_fail(MT_EXIT_INPUT, "%s: --volume: %s", path, d.msg);
        goto out;
    }
    deform_result_t res = {.solver = vt->name, .k = k, .k_auto = k == PARTITION_K_AUTO};
    double t0 = mt_now();
    /* The app's parts (SEGMENT_GRAB_METHOD), so the file holds what a finger would do. */
    segment_desc_t sd = {.method = SEGMENT_GRAB_METHOD, .no_cache = no_cache};
    if (segment_mesh(&m, &t, &sd, &s, &d)) {
        status = cli_fail(MT_EXIT_INPUT, "%s: %s", path, d.msg);
        goto out;
    }
    if (s.cache_note[0])
        cli_note("%s", s.cache_note);
    double t1 = mt_now();
    res.seconds_partition = t1 - t0;
    if (res.k_auto)
        res.k = segment_result(&s, k)->part_count;
    for (uint32_t h = 0; h < handle_count; h++) {
        rh[h].vertex = t.weld[handles[h].vertex];
        memcpy(t_request + 3 * (size_t)h, handles[h].delta, sizeof(float) * 3);
    }
    roi_desc_t desc = {.topology = &t, .positions = m.positions, .parts = segment_result(&s, k),
                       .handles = rh, .handle_count = handle_count};
    if (roi_set_build(&desc, &rs, &d)) {
        status = cli_fail(MT_EXIT_INPUT, "%s: %s", path, d.msg);
        goto out;
    }
    res.seconds_roi = mt_now() - t1;
    memcpy(positions, m.positions, sizeof(float) * 3 * m.vertex_count);
    double mesh_volume = mesh_topology_closed(&t) ? fabs(mesh_signed_volume(m.positions, m.faces, m.face_count)) : 0.0;
    if (solve_rois(vt, &rs, t_request, &t, vm, segment_result(&s, k), mesh_volume, positions, &res, &d)) {
        status = cli_fail(MT_EXIT_INPUT, "%s: %s", path, d.msg);
        goto out;
    }
    if (out_path) {
        /* Same vertex order, count and faces as the file: only positions change. */
        mesh_t om = {.vertex_count = m.vertex_count, .face_count = m.face_count,
                     .positions = positions, .faces = m.faces};
        if (mesh_save(out_path, &om, &d)) {
            status = cli_fail(MT_EXIT_INPUT, "%s", d.msg);
            goto out;
        }
    }
    if (json_path && write_json(json_path, &t, &rs, &res, &d)) {
        status = cli_fail(MT_EXIT_INPUT, "%s", d.msg);
        goto out;
    }
    uint32_t moved = 0, fixed = 0;
    for (uint32_t r = 0; r < rs.count; r++) {
        moved += rs.rois[r].vertex_count;
        fixed += rs.rois[r].boundary_count;
    }
    char safe[4 * 4096 + 1];
    printf("%s: %u handle%s, %u ROI%s (k=%s%u, %u vertices moved, %u fixed), solver %s\n", cli_safe(path, safe, sizeof safe),
           handle_count, handle_count == 1 ? "" : "s", rs.count, rs.count == 1 ? "" : "s",
           res.k_auto ? "auto: " : "", res.k, moved, fixed, vt->name);
    printf("  seconds: partition %.4f, roi %.4f, bind %.4f, solve %.6f; max handle error %.3g\n",
           res.seconds_partition, res.seconds_roi, res.seconds_bind, res.seconds_solve,
           res.max_handle_error);
    if (res.volume)
        printf("  volume: rest %.9g, after the solve %.9g (%+.4f%%), corrected %.9g (%+.2e relative)\n",
               res.volume_total.rest, res.volume_total.before,
               100.0 * (res.volume_total.before - res.volume_total.rest) / res.volume_total.rest,
               res.volume_total.after,
               (res.volume_total.after - res.volume_total.rest) / res.volume_total.rest);
out:
    volume_mesh_destroy(&vm);
    roi_set_free(&rs);
    segmentation_free(&s);
    mesh_topology_free(&t);
    mesh_free(&m);
    free(rh);
    free(t_request);
    free(positions);
    return status;
}

int cmd_deform(int argc, char **argv)
{
    const char *path = NULL, *out_path = NULL, *json_path = NULL, *solver_name = NULL;
    uint32_t k = PARTITION_K_AUTO, handle_count = 0; /* the app's default level */
    bool no_cache = false, volume = false;
    deform_handle_t *handles = calloc(DEFORM_MAX_HANDLES, sizeof(deform_handle_t));
    if (!handles)
        return cli_fail(MT_EXIT_INPUT, "deform: out of memory");
    int status = MT_EXIT_OK;
    for (int i = 1; i < argc && status == MT_EXIT_OK; i++) {
        const char *a = argv[i];
        bool has_value = i + 1 < argc;
        if (!strcmp(a, "--handle") && has_value) {
            if (handle_count == DEFORM_MAX_HANDLES) {
                status = cli_fail(MT_EXIT_USAGE, "deform: more than %u --handle options",
                                  DEFORM_MAX_HANDLES);
            } else if (!parse_handle(argv[++i], &handles[handle_count])) {
                status = cli_fail(MT_EXIT_USAGE,
                                  "deform: --handle '%s': expected V:DX,DY,DZ (a vertex index of "
                                  "the file and a displacement in model units, e.g. 12:0,0.1,0)",
                                  argv[i]);
            } else {
                for (uint32_t h = 0; h < handle_count; h++)
                    if (handles[h].vertex == handles[handle_count].vertex)
                        status = cli_fail(MT_EXIT_USAGE,
                                          "deform: --handle %u and %u both grab vertex %u", h,
                                          handle_count, handles[h].vertex);
                handle_count++;
            }
        } else if (!strcmp(a, "--k") && has_value && !strcmp(argv[i + 1], "auto")) {
            i++;
            k = PARTITION_K_AUTO;
        } else if (!strcmp(a, "--k") && has_value) {
            if (!cli_parse_u32(argv[++i], PARTITION_K_MIN, PARTITION_K_MAX, &k))
                status = cli_fail(MT_EXIT_USAGE, "deform: --k '%s': expected %d..%d or auto", argv[i],
                                  PARTITION_K_MIN, PARTITION_K_MAX);
        } else if (!strcmp(a, "--solver") && has_value) {
            solver_name = argv[++i];
        } else if (!strcmp(a, "--solver-plugin") && has_value) {
            i++; /* loaded below, by cli_select_solver */
        } else if (!strncmp(a, "--solver-plugin=", 16)) {
            continue;
        } else if (!strcmp(a, "--volume")) {
            volume = true;
        } else if (!strcmp(a, "--out") && has_value) {
            out_path = argv[++i];
            if (!has_mesh_extension(out_path))
                status = cli_fail(MT_EXIT_USAGE, "deform: --out '%s': expected a .obj or .ply file",
                                  out_path);
        } else if (!strcmp(a, "--json") && has_value) {
            json_path = argv[++i];
        } else if (!strcmp(a, "--no-cache")) {
            no_cache = true;
        } else if (a[0] == '-' && a[1]) {
            status = cli_fail(MT_EXIT_USAGE, "deform: unknown option or missing value '%s' (%s)", a,
                              deform_usage);
        } else if (path) {
            status = cli_fail(MT_EXIT_USAGE, "deform: more than one MODEL given");
        } else {
            path = a;
        }
    }
    if (status == MT_EXIT_OK && !path)
        status = cli_fail(MT_EXIT_USAGE, "deform: missing MODEL (%s)", deform_usage);
    if (status == MT_EXIT_OK && !handle_count)
        status = cli_fail(MT_EXIT_USAGE, "deform: give at least one --handle V:DX,DY,DZ (%s)",
                          deform_usage);
    if (status != MT_EXIT_OK) {
        free(handles);
        return status;
    }

    mt_diag_t d = {{0}};
    /* Every output by the one rule (core/atomic_file.h) before any work, so a
     * bad --json does not fail after --out was written. */
    if (mt_outputs_check((const char *[]){out_path, json_path}, 2, &d)) {
        status = cli_fail(MT_EXIT_INPUT, "deform: %s", d.msg);
        goto out;
    }
    /* Without --solver, a loaded plugin is what the user asked for (the last
     * one); otherwise the default built-in. */
    const mt_solver_vtable_t *vt = NULL;
    status = cli_select_solver(argc, argv, solver_name, "deform", &vt);
    if (status != MT_EXIT_OK)
        goto out;
    status = deform(path, handles, handle_count, k, vt, no_cache, volume, out_path, json_path);
out:
    solver_unload_all();
    free(handles);
    return status;
}
