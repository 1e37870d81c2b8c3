/* `morphtable bench partition`: stage timings of both partitioners (salient: geodesic sums, curvature, regions, hierarchy, levels, edits; thesis: geodesic sums, curvature, merging) and the error of approximate geodesic sums. */
#include "bench/bench.h"

#include "cli/cli.h"
#include "core/clock.h"
#include "core/json.h"
#include "mesh/curvature.h"
#include "mesh/generate.h"
#include "mesh/geodesic.h"
#include "mesh/io.h"
#include "mesh/partition.h"
#include "mesh/partition_edit.h"
#include "mesh/partition_salient.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h> /* sysconf */

/* One benchmark mesh: a file under ../shared/assets (skipped when absent), a
 * generated capsule of rings × segments, or a generated figure of about
 * `figure` vertices. */
typedef struct bench_mesh {
    const char *name;
    const char *path;
    uint32_t rings, segments, figure;
} bench_mesh_t;

static const bench_mesh_t partition_meshes[] = {
    {"spot_low_resolution (1k, real)", "../shared/assets/organic/spot_low_resolution.obj", 0, 0, 0},
    {"capsule 1k (generated)", NULL, 40, 25, 0},
    {"pig (2k, real)", "../shared/assets/organic/pig.off", 0, 0, 0},
    {"capsule 2k (generated)", NULL, 64, 30, 0},
    {"camel (10k, real)", "../shared/assets/organic/camel.off", 0, 0, 0},
    {"capsule 10k (generated)", NULL, 125, 80, 0},
    {"figure 20k (generated)", NULL, 0, 0, 20000},
    {"feline (50k, real)", "../shared/assets/scale/feline.off", 0, 0, 0},
    {"capsule 50k (generated)", NULL, 313, 160, 0},
};

/* The salient method (the default) on one mesh: every stage, all five k and
 * auto, then one hand edit (a split of the largest automatic part along a
 * stroke between two far vertices of it, and the merge that undoes it). */
typedef struct salient_times {
    double geodesic, curvature, features, regions, hierarchy, levels, total, cpu;
    double editor, split, merge;
    uint32_t parts[PARTITION_K_COUNT], auto_parts, regions_count;
    bool edit_ok;
} salient_times_t;

/* The vertex of part `part` farthest (in edges) from `from`, by BFS within the part. */
static uint32_t farthest_in_part(const mesh_topology_t *t, const uint32_t *part_of, uint32_t part, uint32_t from,
                                 uint32_t *queue, uint32_t *seen)
{
    uint32_t qh = 0, qt = 0, last = from;
    for (uint32_t v = 0; v < t->welded_count; v++)
        seen[v] = 0;
    seen[from] = 1;
    queue[qt++] = from;
    while (qh < qt) {
        uint32_t u = queue[qh++];
        last = u;
        for (uint32_t e = t->vv_offset[u]; e < t->vv_offset[u + 1]; e++) {
            uint32_t v = t->vv[e];
            if (!seen[v] && part_of[v] == part) {
                seen[v] = 1;
                queue[qt++] = v;
            }
        }
    }
    return last;
}

/* CPU seconds of the process (all threads): steadier than wall time on a
 * shared machine; with the geodesic sums on two threads, wall ≈ cpu − half of theirs. */
static double cpu_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static int run_salient(const mesh_t *m, const mesh_topology_t *t, salient_times_t *st)
{
    uint32_t n = t->welded_count;
    memset(st, 0, sizeof *st);
    double *g = malloc(sizeof(double) * (n ? n : 1));
    if (!g)
        return MT_ERR_NOMEM;
    /* The salient method's geodesic defaults (segment.c). */
    geodesic_desc_t gd = {.auto_exact_max = 2000, .sources = 64};
    double c0 = cpu_seconds(), t0 = mt_now();
    int err = geodesic_sums(t, m->positions, &gd, g, NULL);
    double t1 = mt_now();
    curvature_t c = {0};
    if (!err)
        err = curvature_taubin(t, m->positions, &c);
    double t2 = mt_now();
    partition_result_t r[PARTITION_K_COUNT], a;
    salient_info_t info;
    if (!err)
        err = partition_salient(t, m->positions, &c, g, NULL, NULL, r, &a, &info);
    double t3 = mt_now(), c3 = cpu_seconds();
    free(g);
    if (err) {
        curvature_free(&c);
        return err;
    }
    st->cpu = c3 - c0;
    st->geodesic = t1 - t0;
    st->curvature = t2 - t1;
    st->features = info.seconds_features;
    st->regions = info.seconds_patches;
    st->hierarchy = info.seconds_hierarchy;
    st->levels = info.seconds_refine;
    st->total = t3 - t0;
    st->regions_count = info.patch_count;
    st->auto_parts = a.part_count;
    for (int i = 0; i < PARTITION_K_COUNT; i++) {
        st->parts[i] = r[i].part_count;
        partition_result_free(&r[i]);
    }
    /* One edit on the automatic parts. */
    partition_editor_t *ed = NULL;
    uint32_t *queue = malloc(sizeof(uint32_t) * (n ? n : 1)), *seen = malloc(sizeof(uint32_t) * (n ? n : 1));
    double t4 = mt_now();
    err = queue && seen ? partition_editor_create(t, m->positions, &c, &ed) : MT_ERR_NOMEM;
    double t5 = mt_now();
    if (!err && a.part_count) {
        uint32_t big = 0;
        for (uint32_t q = 1; q < a.part_count; q++)
            if (a.part_area[q] > a.part_area[big])
                big = q;
        uint32_t v0 = 0;
        while (v0 < n && a.part_of_vertex[v0] != big)
            v0++;
        uint32_t s = farthest_in_part(t, a.part_of_vertex, big, v0, queue, seen);
        uint32_t e = farthest_in_part(t, a.part_of_vertex, big, s, queue, seen);
        uint32_t stroke[2] = {s, e};
        double t6 = mt_now();
        int se = partition_editor_split(ed, &a, stroke, 2, NULL);
        double t7 = mt_now();
        int me = se ? se : partition_editor_merge(ed, &a, s, e, NULL);
        double t8 = mt_now();
        st->editor = t5 - t4;
        st->split = t7 - t6;
        st->merge = t8 - t7;
        st->edit_ok = se == 0 && me == 0;
    }
    partition_editor_destroy(&ed);
    free(queue);
    free(seen);
    partition_result_free(&a);
    curvature_free(&c);
    return 0;
}

static salient_times_t median_salient(salient_times_t *runs, uint32_t n)
{
    salient_times_t m = runs[0];
    double v[64];
    size_t offs[] = {offsetof(salient_times_t, geodesic), offsetof(salient_times_t, curvature),
                     offsetof(salient_times_t, features), offsetof(salient_times_t, regions),
                     offsetof(salient_times_t, hierarchy), offsetof(salient_times_t, levels),
                     offsetof(salient_times_t, total), offsetof(salient_times_t, cpu), offsetof(salient_times_t, editor),
                     offsetof(salient_times_t, split), offsetof(salient_times_t, merge)};
    for (size_t f = 0; f < sizeof offs / sizeof offs[0]; f++) {
        for (uint32_t i = 0; i < n; i++)
            v[i] = *(const double *)((const char *)&runs[i] + offs[f]);
        *(double *)((char *)&m + offs[f]) = cli_median(v, n);
    }
    return m;
}

static void json_salient(json_writer_t *w, const salient_times_t *st)
{
    json_key(w, "salient");
    json_begin_object(w);
    const struct {
        const char *key;
        double v;
    } f[] = {{"geodesic", st->geodesic}, {"curvature", st->curvature}, {"features", st->features},
             {"regions", st->regions},   {"hierarchy", st->hierarchy}, {"levels", st->levels},
             {"total", st->total},       {"cpu", st->cpu}};
    for (size_t i = 0; i < sizeof f / sizeof f[0]; i++) {
        json_key(w, f[i].key);
        json_double(w, f[i].v);
    }
    json_key(w, "regions_count");
    json_int(w, st->regions_count);
    json_key(w, "parts");
    json_u32_array(w, st->parts, PARTITION_K_COUNT);
    json_key(w, "auto_parts");
    json_int(w, st->auto_parts);
    json_key(w, "edit");
    json_begin_object(w);
    json_key(w, "editor");
    json_double(w, st->editor);
    json_key(w, "split");
    json_double(w, st->split);
    json_key(w, "merge");
    json_double(w, st->merge);
    json_key(w, "ok");
    json_bool(w, st->edit_ok);
    json_end_object(w);
    json_end_object(w);
}

/* Above this size the exact reference is sampled instead of complete: exact
 * sums of every vertex cost O(n² log n) (minutes at 50k on two cores). */
#define FULL_EXACT_MAX 12000u
#define ERROR_SAMPLES 256u

typedef struct stage_times {
    double geodesic, curvature, merge, total;
    uint32_t parts[PARTITION_K_COUNT];
} stage_times_t;

/* One full partition (all five k) with the given method; g_out keeps the sums. */
static int run_once(const mesh_t *m, const mesh_topology_t *t, geodesic_method_t method, double *g_out,
                    stage_times_t *st)
{
    geodesic_desc_t gd = {.method = method};
    double t0 = mt_now();
    int err = geodesic_sums(t, m->positions, &gd, g_out, NULL);
    double t1 = mt_now();
    if (err)
        return err;
    curvature_t c = {0};
    if ((err = curvature_taubin(t, m->positions, &c)))
        return err;
    double t2 = mt_now();
    partition_result_t r[PARTITION_K_COUNT];
    err = partition_compute_all(t, g_out, c.mean, c.area, r);
    double t3 = mt_now();
    curvature_free(&c);
    if (err)
        return err;
    for (int i = 0; i < PARTITION_K_COUNT; i++) {
        st->parts[i] = r[i].part_count;
        partition_result_free(&r[i]);
    }
    st->geodesic = t1 - t0;
    st->curvature = t2 - t1;
    st->merge = t3 - t2;
    st->total = t3 - t0;
    return 0;
}

/* Normalised error of approximate sums against exact ones, per component
 * min-max normalisation as the partitioner does. With `exact` complete it is
 * exact; otherwise `exact` holds values only at `sample` (and the normalising
 * range of the exact sums is taken over the sample, which includes the
 * vertices where the approximation is smallest and largest). */
typedef struct error_stats {
    double mean, max;
    uint32_t samples;
} error_stats_t;

static error_stats_t approx_error(const mesh_topology_t *t, const float *pos, const double *approx,
                                  const double *exact_full)
{
    error_stats_t e = {0};
    uint32_t n = t->welded_count;
    uint32_t *sample = NULL;
    double *exact = NULL;
    uint32_t ns = 0;
    if (exact_full) {
        ns = n;
    } else {
        sample = malloc(sizeof(uint32_t) * (ERROR_SAMPLES + 2));
        exact = malloc(sizeof(double) * (ERROR_SAMPLES + 2));
        double *dist = malloc(sizeof(double) * n);
        if (!sample || !exact || !dist) {
            free(sample);
            free(exact);
            free(dist);
            return e;
        }
        uint32_t lo = 0, hi = 0;
        for (uint32_t v = 1; v < n; v++) {
            if (approx[v] < approx[lo])
                lo = v;
            if (approx[v] > approx[hi])
                hi = v;
        }
        sample[ns++] = lo;
        sample[ns++] = hi;
        uint64_t x = 0x9e3779b97f4a7c15ull; /* fixed seed: the same vertices every run */
        for (uint32_t i = 0; i < ERROR_SAMPLES; i++) {
            x ^= x << 13, x ^= x >> 7, x ^= x << 17;
            sample[ns++] = (uint32_t)(x % n);
        }
        for (uint32_t i = 0; i < ns; i++) {
            geodesic_dijkstra(t, pos, sample[i], dist);
            double s = 0.0;
            for (uint32_t v = 0; v < n; v++)
                if (isfinite(dist[v]))
                    s += dist[v];
            exact[i] = s;
        }
        free(dist);
    }
    /* Single-component meshes only in this benchmark: one normalising range. */
    double emin = INFINITY, emax = -INFINITY, amin = INFINITY, amax = -INFINITY;
    for (uint32_t i = 0; i < ns; i++) {
        uint32_t v = sample ? sample[i] : i;
        double ev = sample ? exact[i] : exact_full[v];
        emin = fmin(emin, ev), emax = fmax(emax, ev);
    }
    for (uint32_t v = 0; v < n; v++)
        amin = fmin(amin, approx[v]), amax = fmax(amax, approx[v]);
    double sum = 0.0;
    for (uint32_t i = 0; i < ns; i++) {
        uint32_t v = sample ? sample[i] : i;
        double ev = sample ? exact[i] : exact_full[v];
        double en = emax > emin ? (ev - emin) / (emax - emin) : 0.0;
        double an = amax > amin ? (approx[v] - amin) / (amax - amin) : 0.0;
        double d = fabs(en - an);
        sum += d;
        e.max = fmax(e.max, d);
    }
    e.mean = ns ? sum / ns : 0.0;
    e.samples = sample ? ns : n;
    free(sample);
    free(exact);
    return e;
}

static void json_stage(json_writer_t *w, const char *key, const stage_times_t *st, bool have)
{
    json_key(w, key);
    if (!have) {
        json_null(w);
        return;
    }
    json_begin_object(w);
    json_key(w, "geodesic");
    json_double(w, st->geodesic);
    json_key(w, "curvature");
    json_double(w, st->curvature);
    json_key(w, "merge");
    json_double(w, st->merge);
    json_key(w, "total");
    json_double(w, st->total);
    json_key(w, "parts");
    json_u32_array(w, st->parts, PARTITION_K_COUNT);
    json_end_object(w);
}

/* Median over runs, stage by stage. */
static stage_times_t median_times(stage_times_t *runs, uint32_t n)
{
    stage_times_t m = runs[0];
    double v[64];
    double *fields[4] = {&m.geodesic, &m.curvature, &m.merge, &m.total};
    for (int f = 0; f < 4; f++) {
        for (uint32_t i = 0; i < n; i++) {
            double *src[4] = {&runs[i].geodesic, &runs[i].curvature, &runs[i].merge, &runs[i].total};
            v[i] = *src[f];
        }
        *fields[f] = cli_median(v, n);
    }
    return m;
}

int bench_partition(bool json, uint32_t runs)
{
    json_writer_t w;
    json_init(&w, stdout);
    if (json) {
        json_begin_object(&w);
        json_key(&w, "benchmark");
        json_string(&w, "partition");
        json_key(&w, "runs");
        json_int(&w, runs);
        json_key(&w, "note");
        json_string(&w, "seconds are medians over runs; salient = the default method (every k 5..9 and auto, "
                        "borders refined; edit = one split and one merge on the automatic parts); exact/approx = the "
                        "thesis method, all five k; error = normalised geodesic-sum difference of the approximation");
        json_key(&w, "meshes");
        json_begin_array(&w);
    } else {
        printf("%-32s %7s | %-44s | %-13s | %-27s | %-27s | %s\n", "mesh", "verts",
               "salient: total, cpu (geo / regions / hier / levels) s", "edit split s", "thesis exact: geo/curv/merge",
               "thesis approx: geo/curv/merge", "approx error mean / max");
    }
    for (size_t i = 0; i < sizeof partition_meshes / sizeof partition_meshes[0]; i++) {
        const bench_mesh_t *bm = &partition_meshes[i];
        mesh_t m = {0};
        mt_diag_t d = {{0}};
        int err = bm->path   ? mesh_load(bm->path, &m, &d)
                  : bm->rings ? mesh_generate_capsule(bm->rings, bm->segments, &m)
                              : mesh_generate_figure(bm->figure, &m, NULL);
        if (err) {
            fprintf(stderr, "bench partition: skipping %s: %s\n", bm->name, d.msg[0] ? d.msg : mt_strerror(err));
            continue;
        }
        mesh_topology_t t = {0};
        if (mesh_topology_build(&m, &t)) {
            mesh_free(&m);
            continue;
        }
        uint32_t n = t.welded_count;
        double *g_exact = malloc(sizeof(double) * n), *g_approx = malloc(sizeof(double) * n);
        stage_times_t ex[64], ap[64];
        salient_times_t sa[64];
        bool have_exact = n <= FULL_EXACT_MAX, have_salient = true;
        for (uint32_t r = 0; r < runs && g_exact && g_approx; r++) {
            fprintf(stderr, "bench partition: %s, run %u/%u\n", bm->name, r + 1, runs);
            if (have_salient && run_salient(&m, &t, &sa[r]))
                have_salient = false;
            if (have_exact && run_once(&m, &t, GEODESIC_EXACT, g_exact, &ex[r]))
                have_exact = false;
            run_once(&m, &t, GEODESIC_APPROX, g_approx, &ap[r]);
        }
        if (!g_exact || !g_approx) {
            free(g_exact);
            free(g_approx);
            mesh_topology_free(&t);
            mesh_free(&m);
            return cli_fail(MT_EXIT_INPUT, "bench partition: out of memory");
        }
        fprintf(stderr, "bench partition: %s, measuring the approximation's error\n", bm->name);
        error_stats_t es = approx_error(&t, m.positions, g_approx, have_exact ? g_exact : NULL);
        stage_times_t me = have_exact ? median_times(ex, runs) : (stage_times_t){0};
        stage_times_t ma = median_times(ap, runs);
        salient_times_t ms = have_salient ? median_salient(sa, runs) : (salient_times_t){0};
        if (json) {
            json_begin_object(&w);
            json_key(&w, "name");
            json_string(&w, bm->name);
            json_key(&w, "vertices");
            json_int(&w, n);
            if (have_salient)
                json_salient(&w, &ms);
            json_stage(&w, "exact", &me, have_exact);
            json_stage(&w, "approx", &ma, true);
            json_key(&w, "approx_error");
            json_begin_object(&w);
            json_key(&w, "mean");
            json_double(&w, es.mean);
            json_key(&w, "max");
            json_double(&w, es.max);
            json_key(&w, "reference");
            json_string(&w, have_exact ? "all vertices" : "sampled exact sums");
            json_key(&w, "samples");
            json_int(&w, es.samples);
            json_end_object(&w);
            json_end_object(&w);
        } else {
            char exs[64] = "        (sampled only)";
            if (have_exact)
                snprintf(exs, sizeof exs, "%7.4f / %6.4f / %6.4f", me.geodesic, me.curvature, me.merge);
            printf("%-32s %7u | %6.3f, %6.3f (%5.3f / %5.3f / %5.3f / %5.3f) | %7.4f       | %-27s | %7.4f / %6.4f / "
                   "%6.4f | %.4f / %.4f%s\n",
                   bm->name, n, ms.total, ms.cpu, ms.geodesic, ms.regions, ms.hierarchy, ms.levels, ms.split, exs,
                   ma.geodesic,
                   ma.curvature, ma.merge, es.mean, es.max, have_exact ? "" : " (sampled)");
        }
        free(g_exact);
        free(g_approx);
        mesh_topology_free(&t);
        mesh_free(&m);
    }
    if (json) {
        json_end_array(&w);
        json_end_object(&w);
        fputc('\n', stdout);
    }
    return fflush(stdout) == 0 ? MT_EXIT_OK : MT_EXIT_INPUT;
}

