/* `morphtable partition MODEL [--k K|auto | --all] [--json FILE] [--png FILE] [--method M]`: salient parts of a mesh. */
#include "cli/cli.h"

#include "core/atomic_file.h"
#include "core/json.h"
#include "mesh/io.h"
#include "mesh/segment.h"
#include "render/render.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char partition_usage[] =
    "usage: morphtable partition MODEL [--k K|auto | --all] [--json FILE] [--png FILE]\n"
    "                                  [--method salient|thesis] [--exact | --approx] [--sources M]\n"
    "                                  [--no-cache] [--size WxH] [--up AXIS]";

/* Progress on a terminal only, so logs and pipes stay clean. */
static void progress(void *user, const char *stage, double fraction)
{
    int *last = user;
    int pct = (int)(fraction * 100.0);
    if (pct != *last) {
        *last = pct;
        fprintf(stderr, "\rpartition: %3d%% (%s)%-12s", pct, stage, "");
        if (pct >= 100)
            fputc('\n', stderr);
    }
}

static void write_result_json(json_writer_t *w, const mesh_topology_t *t, const partition_result_t *r,
                              uint32_t *scratch)
{
    bool is_auto = r->k == PARTITION_K_AUTO;
    json_begin_object(w);
    json_key(w, "k");
    json_int(w, is_auto ? r->part_count : r->k); /* auto: the k it chose (= its part count) */
    json_key(w, "parts");
    json_int(w, r->part_count);
    json_key(w, "nodes");
    json_int(w, r->node_count);
    json_key(w, "auto");
    json_bool(w, is_auto);
    json_key(w, "part_of_vertex");
    segment_part_of_input_vertex(t, r, scratch);
    json_begin_array(w);
    for (uint32_t i = 0; i < t->vertex_count; i++) {
        if (scratch[i] == MESH_NONE)
            json_int(w, -1); /* a vertex no face uses belongs to no part */
        else
            json_int(w, scratch[i]);
    }
    json_end_array(w);
    json_key(w, "adjacency");
    json_begin_array(w);
    for (uint32_t a = 0; a < r->adjacency_count; a++)
        json_u32_array(w, r->adjacency + 2 * a, 2);
    json_end_array(w);
    json_end_object(w);
}

static int write_json(const char *path, const mesh_topology_t *t, const segmentation_t *s, const uint32_t *ks,
                      uint32_t nk, mt_diag_t *d)
{
    uint32_t *scratch = malloc(sizeof(uint32_t) * (t->vertex_count ? t->vertex_count : 1));
    if (!scratch)
        return mt_diag_set(d, MT_ERR_NOMEM, "%s: out of memory", path);
    atomic_file_t af;
    int err = atomic_file_open(&af, path, d);
    if (err) {
        free(scratch);
        return err;
    }
    json_writer_t w;
    json_init(&w, af.f);
    json_begin_object(&w);
    json_key(&w, "vertices");
    json_int(&w, t->vertex_count);
    json_key(&w, "welded_vertices");
    json_int(&w, t->welded_count);
    json_key(&w, "geodesic");
    json_string(&w, s->from_cache ? "cached" : s->geodesic.used == GEODESIC_APPROX ? "approximate" : "exact");
    json_key(&w, "from_cache");
    json_bool(&w, s->from_cache);
    json_key(&w, "method");
    json_string(&w, segment_method_name(s->method));
    json_key(&w, "auto_k"); /* the number of parts the automatic level chose */
    json_int(&w, segment_result(s, PARTITION_K_AUTO)->part_count);
    json_key(&w, "edits"); /* part edits made by hand (touch), applied to the results */
    json_int(&w, s->edits.count);
    json_key(&w, "results");
    json_begin_array(&w);
    for (uint32_t i = 0; i < nk; i++)
        write_result_json(&w, t, segment_result(s, ks[i]), scratch);
    json_end_array(&w);
    json_key(&w, "seconds");
    json_begin_object(&w);
    json_key(&w, "geodesic");
    json_double(&w, s->seconds_geodesic);
    json_key(&w, "curvature");
    json_double(&w, s->seconds_curvature);
    json_key(&w, "merge");
    json_double(&w, s->seconds_merge);
    json_key(&w, "total");
    json_double(&w, s->seconds_total);
    if (s->method == SEGMENT_SALIENT) {
        /* The salient method's stages inside "merge" (0 when read from the cache). */
        json_key(&w, "features");
        json_double(&w, s->salient.seconds_features);
        json_key(&w, "regions");
        json_double(&w, s->salient.seconds_patches);
        json_key(&w, "hierarchy");
        json_double(&w, s->salient.seconds_hierarchy);
        json_key(&w, "levels");
        json_double(&w, s->salient.seconds_refine);
    }
    json_end_object(&w);
    json_end_object(&w);
    fputc('\n', af.f);
    free(scratch);
    return atomic_file_commit(&af, d);
}

/* Headless render of the parts of one k, one colour per part. */
static int write_png(const char *path, const mesh_t *m, const mesh_topology_t *t, const partition_result_t *r,
                     uint32_t width, uint32_t height, mesh_up_t up, mt_diag_t *d)
{
    float *part_rgb = malloc(sizeof(float) * 3 * (r->part_count ? r->part_count : 1));
    float *rgb = malloc(sizeof(float) * 3 * (m->vertex_count ? m->vertex_count : 1));
    if (!part_rgb || !rgb) {
        free(part_rgb);
        free(rgb);
        return mt_diag_set(d, MT_ERR_NOMEM, "%s: out of memory", path);
    }
    segment_part_colors(r, part_rgb);
    for (uint32_t i = 0; i < m->vertex_count; i++) {
        uint32_t p = r->part_of_vertex[t->weld[i]];
        for (int c = 0; c < 3; c++)
            rgb[3 * i + c] = p == MESH_NONE ? 0.5f : part_rgb[3 * p + c];
    }
    render_t *rd = NULL;
    int err = render_create(&(render_desc_t){.width = width, .height = height, .headless = true}, &rd, d);
    if (!err)
        err = render_set_mesh(rd, m->positions, m->faces, m->vertex_count, m->face_count);
    if (!err)
        err = render_set_colors(rd, rgb);
    if (!err) {
        /* The model stood up about its box centre (as the app does, --up),
         * the view framing the upright box. */
        if (m->y_up_by_format)
            up = MESH_UP_POS_Y;
        float lo[3], hi[3], c[3], rot[9], vlo[3], vhi[3];
        mesh_bbox(m->positions, m->vertex_count, lo, hi);
        mesh_up_rotation(up, rot, NULL);
        mat4_t model = m4_identity();
        for (int i = 0; i < 3; i++) {
            c[i] = 0.5f * (lo[i] + hi[i]);
            float h = 0.0f;
            for (int k = 0; k < 3; k++) {
                model.m[4 * k + i] = rot[3 * k + i];
                h += fabsf(rot[3 * k + i]) * 0.5f * (hi[k] - lo[k]);
            }
            vlo[i] = c[i] - h;
            vhi[i] = c[i] + h;
        }
        for (int i = 0; i < 3; i++) /* translation: c - R c */
            model.m[12 + i] = c[i] - (rot[i] * c[0] + rot[3 + i] * c[1] + rot[6 + i] * c[2]);
        render_view_t view;
        render_view_default_facing(&view, vlo, vhi, width, height, m->y_up_by_format || up != MESH_UP_POS_Y);
        view.model = model;
        err = render_frame(rd, &view);
    }
    if (!err)
        err = render_capture_png(rd, path, d);
    else if (!d->msg[0])
        mt_diag_set(d, err, "%s: rendering failed: %s", path, mt_strerror(err));
    render_destroy(&rd);
    free(part_rgb);
    free(rgb);
    return err;
}

int cmd_partition(int argc, char **argv)
{
    const char *path = NULL, *json_path = NULL, *png_path = NULL;
    uint32_t k = 0, width = 800, height = 600;
    bool all = false, k_auto = false;
    segment_desc_t desc = {0};
    mesh_up_t up = MESH_UP_POS_Y;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        bool has_value = i + 1 < argc;
        if (!strcmp(a, "--all")) {
            all = true;
        } else if (!strcmp(a, "--method") && has_value) {
            if (segment_method_parse(argv[++i], &desc.method))
                return cli_fail(MT_EXIT_USAGE, "partition: --method '%s': expected salient or thesis", argv[i]);
        } else if (!strcmp(a, "--k") && has_value && !strcmp(argv[i + 1], "auto")) {
            i++;
            k_auto = true;
        } else if (!strcmp(a, "--k") && has_value) {
            if (!cli_parse_u32(argv[++i], PARTITION_K_MIN, PARTITION_K_MAX, &k))
                return cli_fail(MT_EXIT_USAGE, "partition: --k '%s': expected %d..%d", argv[i],
                                PARTITION_K_MIN, PARTITION_K_MAX);
        } else if (!strcmp(a, "--json") && has_value) {
            json_path = argv[++i];
        } else if (!strcmp(a, "--png") && has_value) {
            png_path = argv[++i];
        } else if (!strcmp(a, "--size") && has_value) {
            if (!cli_parse_size(argv[++i], &width, &height))
                return cli_fail(MT_EXIT_USAGE, "partition: --size '%s': expected WxH", argv[i]);
        } else if (!strcmp(a, "--sources") && has_value) {
            if (!cli_parse_u32(argv[++i], 1, 1u << 20, &desc.geodesic.sources))
                return cli_fail(MT_EXIT_USAGE, "partition: --sources '%s': expected a positive count", argv[i]);
        } else if (!strcmp(a, "--up") && has_value) {
            if (mesh_up_parse(argv[++i], &up) != 0)
                return cli_fail(MT_EXIT_USAGE, "partition: --up '%s': expected x, y, z, -x, -y or -z", argv[i]);
        } else if (!strcmp(a, "--exact")) {
            desc.geodesic.method = GEODESIC_EXACT;
        } else if (!strcmp(a, "--approx")) {
            desc.geodesic.method = GEODESIC_APPROX;
        } else if (!strcmp(a, "--no-cache")) {
            desc.no_cache = true;
        } else if (a[0] == '-' && a[1]) {
            return cli_fail(MT_EXIT_USAGE, "partition: unknown option or missing value '%s' (%s)", a,
                            partition_usage);
        } else if (path) {
            return cli_fail(MT_EXIT_USAGE, "partition: more than one MODEL given");
        } else {
            path = a;
        }
    }
    if (!path)
        return cli_fail(MT_EXIT_USAGE, "partition: missing MODEL (%s)", partition_usage);
    if (all && k)
        return cli_fail(MT_EXIT_USAGE, "partition: give --k K or --all, not both");
    if ((all || k) && k_auto)
        return cli_fail(MT_EXIT_USAGE, "partition: give one of --k K, --k auto and --all");
    /* The k to report: one (--k K / --k auto) or all five (--all, or no --k). */
    uint32_t ks[PARTITION_K_COUNT], nk = 0;
    if (k_auto)
        ks[nk++] = PARTITION_K_AUTO;
    else if (k)
        ks[nk++] = k;
    else
        for (uint32_t kk = PARTITION_K_MIN; kk <= PARTITION_K_MAX; kk++)
            ks[nk++] = kk;

    mesh_t m = {0};
    mt_diag_t d = {{0}};
    /* Every output by the one rule (core/atomic_file.h) before any work. */
    if (mt_outputs_check((const char *[]){json_path, png_path}, 2, &d))
        return cli_fail(MT_EXIT_INPUT, "%s", d.msg);
    if (mesh_load(path, &m, &d))
        return cli_fail(MT_EXIT_INPUT, "%s", d.msg);
    mesh_topology_t t = {0};
    if (mesh_topology_build(&m, &t)) {
        mesh_free(&m);
        return cli_fail(MT_EXIT_INPUT, "%s: cannot build the topology", path);
    }
    int last = -1;
    if (isatty(STDERR_FILENO)) {
        desc.progress = progress;
        desc.user = &last;
    }
    segmentation_t s;
    int status = MT_EXIT_OK;
    if (segment_mesh(&m, &t, &desc, &s, &d)) {
        status = cli_fail(MT_EXIT_INPUT, "%s: %s", path, d.msg);
        goto out;
    }
    if (s.cache_note[0])
        cli_note("%s", s.cache_note);
    if (json_path && write_json(json_path, &t, &s, ks, nk, &d)) {
        status = cli_fail(MT_EXIT_INPUT, "%s", d.msg);
        goto out_seg;
    }
    if (png_path && write_png(png_path, &m, &t, segment_result(&s, k ? k : PARTITION_K_AUTO), width,
                              height, up, &d)) {
        status = cli_fail(MT_EXIT_INPUT, "%s", d.msg);
        goto out_seg;
    }
    char safe[4 * 4096 + 1];
    printf("%s: %u vertices, method %s, geodesics %s%s\n", cli_safe(path, safe, sizeof safe), m.vertex_count,
           segment_method_name(s.method),
           s.from_cache ? "from the cache" : s.geodesic.used == GEODESIC_APPROX ? "approximate" : "exact",
           s.edits.count ? ", with part edits" : "");
    for (uint32_t i = 0; i < nk; i++) {
        const partition_result_t *r = segment_result(&s, ks[i]);
        if (ks[i] == PARTITION_K_AUTO)
            printf("  k=auto: %u parts (from %u nodes)\n", r->part_count, r->node_count);
        else
            printf("  k=%u: %u parts (from %u nodes)\n", ks[i], r->part_count, r->node_count);
    }
    printf("  seconds: geodesic %.4f, curvature %.4f, merge %.4f, total %.4f\n", s.seconds_geodesic,
           s.seconds_curvature, s.seconds_merge, s.seconds_total);
    if (s.method == SEGMENT_SALIENT && !s.from_cache)
        printf("  salient: %u regions; features %.4f, regions %.4f, hierarchy %.4f, levels %.4f s\n",
               s.salient.patch_count, s.salient.seconds_features, s.salient.seconds_patches,
               s.salient.seconds_hierarchy, s.salient.seconds_refine);
out_seg:
    segmentation_free(&s);
out:
    mesh_topology_free(&t);
    mesh_free(&m);
    return status;
}
