/* Part edits in the app (issue 14): swipe splits, pinch merges, Reset parts, persistence across a restart and
 * the ROI of a grab after an edit, end to end through replay scripts headless on lavapipe. The strokes are chosen
 * from the geometry (the parts the app grabs with, SEGMENT_GRAB_METHOD), not from part ids of one method. */
#include "helpers.h"

#include "app/app.h"
#include "mesh/bvh.h"
#include "mesh/io.h"
#include "mesh/pick.h"
#include "mesh/segment.h"
#include "render/render.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define W 640u
#define H 400u
#define GRID_X 46u
#define GRID_Y 29u

typedef struct report {
    char *json;
    mat4_t view, proj;
} report_t;


static double num(const report_t *r, const char *key) { return strtod(mt_test_json_key(r->json, key), NULL); }

/* "parts":{"count":N,"edits":E} */
static uint32_t parts_field(const report_t *r, const char *key)
{
    return (uint32_t)strtoul(mt_test_json_key(mt_test_json_key(r->json, "parts"), key), NULL, 10);
}


/* Every case has a partition cache folder of its own: edits are written there,
 * never into the user's cache. */
typedef struct fixture {
    char dir[4096], cache[4200];
    mesh_t mesh;
    mesh_topology_t topo;
    bvh_t *bvh;
    mat4_t view, proj;
} fixture_t;

static report_t replay(const fixture_t *f, const char *script)
{
    char sp[4300], rp[4300];
    snprintf(sp, sizeof sp, "%s/s.replay", f->dir);
    snprintf(rp, sizeof rp, "%s/r.json", f->dir);
    mt_test_write_text(sp, script);
    app_options_t o = {.headless = true, .replay_path = sp, .report_path = rp, .quiet = true,
                       .capture_dir = f->dir, .width = W, .height = H};
    assert_int_equal(app_run(&o), 0);
    report_t r = {0};
    size_t len;
    r.json = mt_test_read_file(rp, &len);
    assert_non_null(r.json);
    mt_test_json_floats(mt_test_json_key(r.json, "view"), r.view.m, 16);
    mt_test_json_floats(mt_test_json_key(r.json, "proj"), r.proj.m, 16);
    return r;
}

static int setup(void **state)
{
    fixture_t *f = calloc(1, sizeof *f);
    snprintf(f->dir, sizeof f->dir, "%s", mt_test_tmpdir());
    snprintf(f->cache, sizeof f->cache, "%s/cache", f->dir);
    setenv("XDG_CACHE_HOME", f->cache, 1);
    mt_diag_t d = {{0}};
    assert_int_equal(mesh_load("assets/spot.obj", &f->mesh, &d), 0);
    assert_int_equal(mesh_topology_build(&f->mesh, &f->topo), 0);
    assert_int_equal(
        bvh_build(f->mesh.positions, f->mesh.vertex_count, f->mesh.faces, f->mesh.face_count, &f->bvh, NULL), 0);
    report_t r = replay(f, "morphtable-replay 1\n0 wait\n"); /* the camera of every replay here */
    f->view = r.view;
    f->proj = r.proj;
    free(r.json);
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fixture_t *f = *state;
    bvh_destroy(&f->bvh);
    mesh_topology_free(&f->topo);
    mesh_free(&f->mesh);
    mt_test_remove_tree(f->dir);
    unsetenv("XDG_CACHE_HOME");
    free(f);
    return 0;
}

/* The parts the app has for the model now: its cache entry (the method the
 * app grabs with, the automatic level, the edits replayed). */
static void app_parts(const fixture_t *f, segmentation_t *seg)
{
    mt_diag_t d = {{0}};
    const segment_desc_t desc = {.method = SEGMENT_GRAB_METHOD, .cache_dir = NULL};
    assert_int_equal(segment_mesh(&f->mesh, &f->topo, &desc, seg, &d), 0);
    assert_true(seg->from_cache);
}

/* The welded vertex under touch point (x, y) at the rest pose, or MESH_NONE. */
static uint32_t pick(const fixture_t *f, float x, float y)
{
    pick_ray_t ray;
    if (pick_ray_from_touch(&f->view, &f->proj, x, y, &ray))
        return MESH_NONE;
    bvh_hit_t hit;
    float o[3] = {ray.origin.x, ray.origin.y, ray.origin.z}, dir[3] = {ray.dir.x, ray.dir.y, ray.dir.z};
    return bvh_raycast(f->bvh, f->mesh.positions, o, dir, INFINITY, &hit) ? f->topo.weld[hit.vertex] : MESH_NONE;
}

static float dist(float x0, float y0, float x1, float y1)
{
    float dx = (x1 - x0) * (float)W / (float)H, dy = y1 - y0;
    return sqrtf(dx * dx + dy * dy);
}

/* A straight swipe inside the largest part: the longest grid segment whose
 * every sample lies on that part, 0.15 to 0.35 view heights long. */
typedef struct stroke {
    float x0, y0, x1, y1;
    uint32_t part;
} stroke_t;

static stroke_t find_stroke(const fixture_t *f, const partition_result_t *res)
{
    uint32_t *size = calloc(res->part_count, sizeof *size);
    for (uint32_t v = 0; v < res->vertex_count; v++)
        size[res->part_of_vertex[v]]++;
    uint32_t big = 0;
    for (uint32_t p = 1; p < res->part_count; p++)
        if (size[p] > size[big])
            big = p;
    free(size);
    static uint32_t grid[GRID_Y][GRID_X];
    for (uint32_t j = 0; j < GRID_Y; j++)
        for (uint32_t i = 0; i < GRID_X; i++) {
            uint32_t v = pick(f, 0.05f + 0.02f * (float)i, 0.05f + 0.02f * (float)j);
            grid[j][i] = v == MESH_NONE ? MESH_NONE : res->part_of_vertex[v];
        }
    stroke_t best = {.part = big};
    float best_len = 0.0f;
    for (uint32_t a = 0; a < GRID_X * GRID_Y; a++)
        for (uint32_t b = a + 1; b < GRID_X * GRID_Y; b++) {
            uint32_t ai = a % GRID_X, aj = a / GRID_X, bi = b % GRID_X, bj = b / GRID_X;
            if (grid[aj][ai] != big || grid[bj][bi] != big)
                continue;
            float x0 = 0.05f + 0.02f * (float)ai, y0 = 0.05f + 0.02f * (float)aj;
            float x1 = 0.05f + 0.02f * (float)bi, y1 = 0.05f + 0.02f * (float)bj;
            float len = dist(x0, y0, x1, y1);
            if (len < 0.15f || len > 0.35f || len <= best_len)
                continue;
            bool inside = true;
            for (int s = 1; s < 16 && inside; s++) {
                float t = (float)s / 16.0f;
                uint32_t gi = (uint32_t)lroundf((float)ai + t * ((float)bi - (float)ai));
                uint32_t gj = (uint32_t)lroundf((float)aj + t * ((float)bj - (float)aj));
                inside = grid[gj][gi] == big;
            }
            if (inside) {
                best = (stroke_t){x0, y0, x1, y1, big};
                best_len = len;
            }
        }
    assert_true(best_len > 0.0f);
    return best;
}

/* Script lines of a one-finger swipe in 8 steps of a frame, from t0 ms. */
static int swipe(char *buf, size_t n, double t0, const stroke_t *s)
{
    int k = snprintf(buf, n, "%.3f down 0 %.5f %.5f\n", t0, s->x0, s->y0);
    for (int i = 1; i <= 8; i++)
        k += snprintf(buf + k, n - (size_t)k, "%.3f move 0 %.5f %.5f\n", t0 + 16.7 * i,
                      s->x0 + (s->x1 - s->x0) * (float)i / 8.0f, s->y0 + (s->y1 - s->y0) * (float)i / 8.0f);
    k += snprintf(buf + k, n - (size_t)k, "%.3f up 0\n", t0 + 16.7 * 9);
    return k;
}

/* A swipe across the largest part in the part view: one part more, the stroke's
 * ends on either side, and the new border where the stroke crossed (a border
 * vertex that shows on the stroke's screen segment, away from its ends). */
static stroke_t split_once(fixture_t *f, uint32_t *base_count)
{
    /* Long enough for the job thread to prebind every part (one a frame). */
    report_t r0 = replay(f, "morphtable-replay 1\n0 ui parts 0\n500 wait\n");
    segmentation_t seg = {0};
    app_parts(f, &seg);
    const partition_result_t *res = segment_result(&seg, PARTITION_K_AUTO);
    *base_count = res->part_count;
    assert_int_equal(parts_field(&r0, "count"), res->part_count);
    assert_int_equal(parts_field(&r0, "edits"), 0);
    uint32_t prebound0 = parts_field(&r0, "prebound");
    free(r0.json);
    stroke_t s = find_stroke(f, res);
    segmentation_free(&seg);

    char script[4096];
    int k = snprintf(script, sizeof script, "morphtable-replay 1\n0 ui parts 0\n");
    k += swipe(script + k, sizeof script - (size_t)k, 200, &s);
    snprintf(script + k, sizeof script - (size_t)k, "500 wait\n");
    report_t r = replay(f, script);
    assert_int_equal(parts_field(&r, "count"), *base_count + 1);
    assert_int_equal(parts_field(&r, "edits"), 1);
    /* The split part's prebound factor went, both pieces were prebound anew
     * (every part is a plain ROI on Spot; where one is not, at least no
     * fewer than before). */
    if (prebound0 == *base_count)
        assert_int_equal(parts_field(&r, "prebound"), *base_count + 1);
    else
        assert_true(parts_field(&r, "prebound") >= prebound0);
    free(r.json);

    app_parts(f, &seg);
    res = segment_result(&seg, PARTITION_K_AUTO);
    assert_int_equal(res->part_count, *base_count + 1);
    uint32_t a = pick(f, s.x0, s.y0), b = pick(f, s.x1, s.y1);
    assert_true(a != MESH_NONE && b != MESH_NONE);
    assert_int_not_equal(res->part_of_vertex[a], res->part_of_vertex[b]);
    /* The border between the stroke's two sides, seen on screen along the stroke. */
    uint32_t pa = res->part_of_vertex[a], pb = res->part_of_vertex[b];
    bool crossed = false;
    for (int i = 2; i <= 14 && !crossed; i++) {
        float t = (float)i / 16.0f, x = s.x0 + t * (s.x1 - s.x0), y = s.y0 + t * (s.y1 - s.y0);
        uint32_t v = pick(f, x, y);
        uint32_t u = pick(f, x + (s.x1 - s.x0) / 16.0f, y + (s.y1 - s.y0) / 16.0f);
        crossed = v != MESH_NONE && u != MESH_NONE && res->part_of_vertex[v] == pa && res->part_of_vertex[u] == pb;
    }
    assert_true(crossed);
    segmentation_free(&seg);
    return s;
}

static void test_parts_swipe_splits_and_the_split_survives_a_restart(void **state)
{
    fixture_t *f = *state;
    uint32_t base;
    split_once(f, &base);
    /* A second run with the same cache: the edited parts from the start. */
    report_t r = replay(f, "morphtable-replay 1\n0 ui parts 0\n100 wait\n");
    assert_int_equal(parts_field(&r, "count"), base + 1);
    assert_int_equal(parts_field(&r, "edits"), 1);
    free(r.json);
}

static void test_parts_pinch_merges_and_reset_restores(void **state)
{
    fixture_t *f = *state;
    uint32_t base;
    stroke_t s = split_once(f, &base);
    /* Two fingers on the two pieces, brought together: joined again. */
    float mx = 0.5f * (s.x0 + s.x1), my = 0.5f * (s.y0 + s.y1);
    char script[2048];
    snprintf(script, sizeof script,
             "morphtable-replay 1\n0 ui parts 0\n200 down 0 %.5f %.5f\n200 down 1 %.5f %.5f\n"
             "250 move 0 %.5f %.5f\n250 move 1 %.5f %.5f\n300 move 0 %.5f %.5f\n300 move 1 %.5f %.5f\n"
             "350 up 0\n350 up 1\n500 wait\n",
             s.x0, s.y0, s.x1, s.y1, s.x0 + 0.3f * (mx - s.x0), s.y0 + 0.3f * (my - s.y0),
             s.x1 + 0.3f * (mx - s.x1), s.y1 + 0.3f * (my - s.y1), s.x0 + 0.6f * (mx - s.x0),
             s.y0 + 0.6f * (my - s.y0), s.x1 + 0.6f * (mx - s.x1), s.y1 + 0.6f * (my - s.y1));
    report_t r = replay(f, script);
    assert_int_equal(parts_field(&r, "count"), base);
    assert_int_equal(parts_field(&r, "edits"), 2);
    free(r.json);
    segmentation_t seg = {0};
    app_parts(f, &seg);
    const partition_result_t *res = segment_result(&seg, PARTITION_K_AUTO);
    assert_int_equal(res->part_of_vertex[pick(f, s.x0, s.y0)], res->part_of_vertex[pick(f, s.x1, s.y1)]);
    segmentation_free(&seg);

    /* Two fingers that spread apart are no pinch: nothing is joined. */
    report_t r2 = replay(f, "morphtable-replay 1\n0 ui parts 0\n200 down 0 0.45 0.3\n200 down 1 0.5 0.3\n"
                            "300 move 0 0.35 0.3\n300 move 1 0.6 0.3\n350 up 0\n350 up 1\n500 wait\n");
    assert_int_equal(parts_field(&r2, "edits"), 2);
    free(r2.json);

    /* Reset parts: the automatic parts, in the app and in its cache entry. */
    report_t r3 = replay(f, "morphtable-replay 1\n0 ui parts 0\n100 ui reset-parts\n200 wait\n");
    assert_int_equal(parts_field(&r3, "count"), base);
    assert_int_equal(parts_field(&r3, "edits"), 0);
    free(r3.json);
    app_parts(f, &seg);
    assert_int_equal(seg.edits.count, 0);
    const partition_result_t *a = segment_result(&seg, PARTITION_K_AUTO), *b = segment_base_result(&seg, PARTITION_K_AUTO);
    assert_ptr_equal(a, b);
    segmentation_free(&seg);
}

/* After a split, a grab on the cut-off piece moves that piece only: the ROI is
 * the piece (every vertex of the rest, the other piece included, stays put). */
static void test_parts_grab_after_a_split_moves_only_the_piece(void **state)
{
    fixture_t *f = *state;
    uint32_t base;
    stroke_t s = split_once(f, &base);
    segmentation_t seg = {0};
    app_parts(f, &seg);
    const partition_result_t *res = segment_result(&seg, PARTITION_K_AUTO);
    uint32_t piece = res->part_of_vertex[pick(f, s.x0, s.y0)];
    uint32_t piece_vertices = 0;
    for (uint32_t i = 0; i < f->mesh.vertex_count; i++)
        piece_vertices += res->part_of_vertex[f->topo.weld[i]] == piece;
    segmentation_free(&seg);
    char script[1024];
    snprintf(script, sizeof script,
             "morphtable-replay 1\n0 ui parts 0\n0 ui animation on\n200 down 0 %.5f %.5f\n"
             "250 move 0 %.5f %.5f\n300 move 0 %.5f %.5f\n400 wait\n",
             s.x0, s.y0, s.x0, s.y0 - 0.02f, s.x0, s.y0 - 0.04f);
    report_t r = replay(f, script);
    assert_int_equal((int)num(&r, "rois"), 1);
    const char *def = mt_test_json_key(r.json, "deformation");
    assert_true(strtod(mt_test_json_key(def, "moved_vertices"), NULL) > 0);
    assert_int_equal((int)strtod(mt_test_json_key(def, "roi_vertices"), NULL), (int)piece_vertices);
    assert_int_equal((int)strtod(mt_test_json_key(def, "moved_outside_rois"), NULL), 0);
    free(r.json);
}

/* Record takes the edits: Reset parts as `ui reset-parts`, a swipe as its
 * touches; the saved recording, replayed in a fresh app with a cache of its
 * own, makes the same split. */
static void test_parts_a_recording_replays_the_edits(void **state)
{
    fixture_t *f = *state;
    report_t r0 = replay(f, "morphtable-replay 1\n0 ui parts 0\n100 wait\n");
    uint32_t base = parts_field(&r0, "count");
    free(r0.json);
    segmentation_t seg = {0};
    app_parts(f, &seg);
    stroke_t s = find_stroke(f, segment_result(&seg, PARTITION_K_AUTO));
    segmentation_free(&seg);
    char script[4096];
    int k = snprintf(script, sizeof script,
                     "morphtable-replay 1\n0 ui parts 0\n200 ui record\n300 ui reset-parts\n");
    k += swipe(script + k, sizeof script - (size_t)k, 400, &s);
    snprintf(script + k, sizeof script - (size_t)k, "800 ui record\n900 wait\n");
    report_t r = replay(f, script);
    assert_int_equal(parts_field(&r, "count"), base + 1);
    const char *p = mt_test_json_key(r.json, "path");
    assert_int_equal(*p, '"');
    char path[4096];
    snprintf(path, sizeof path, "%.*s", (int)(strchr(p + 1, '"') - p - 1), p + 1);
    free(r.json);
    size_t len;
    char *text = mt_test_read_file(path, &len);
    assert_non_null(text);
    assert_non_null(strstr(text, " ui reset-parts"));
    assert_non_null(strstr(text, " down 0 "));
    free(text);
    /* A fresh cache: the automatic parts until the recorded swipe. */
    snprintf(f->cache, sizeof f->cache, "%s/cache2", f->dir);
    setenv("XDG_CACHE_HOME", f->cache, 1);
    char sp[4300], rp[4300];
    snprintf(sp, sizeof sp, "%s/again", f->dir);
    assert_int_equal(mkdir(sp, 0777), 0);
    snprintf(rp, sizeof rp, "%s/again/r.json", f->dir);
    app_options_t o = {.headless = true, .replay_path = path, .report_path = rp, .quiet = true,
                       .capture_dir = sp, .width = W, .height = H};
    assert_int_equal(app_run(&o), 0);
    report_t again = {.json = mt_test_read_file(rp, &len)};
    assert_non_null(again.json);
    assert_int_equal(parts_field(&again, "count"), base + 1);
    assert_int_equal(parts_field(&again, "edits"), 1);
    free(again.json);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_parts_swipe_splits_and_the_split_survives_a_restart, setup, teardown),
        cmocka_unit_test_setup_teardown(test_parts_pinch_merges_and_reset_restores, setup, teardown),
        cmocka_unit_test_setup_teardown(test_parts_grab_after_a_split_moves_only_the_piece, setup, teardown),
        cmocka_unit_test_setup_teardown(test_parts_a_recording_replays_the_edits, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
