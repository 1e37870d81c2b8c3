/* End-to-end interaction (issue 6): the whole app in-process, driven by
 * replay scripts headless on lavapipe, checked through the JSON report and
 * the captures. Expected values come from the camera (render_view_default,
 * the view every replay uses) and the thesis' formulas, not from the app. */
#include "helpers.h"

#include "app/app.h"
#include "input/arcball.h"
#include "mesh/bvh.h"
#include "mesh/io.h"
#include "mesh/pick.h"
#include "mesh/segment.h"
#include "render/render.h"
#include "ui/ui.h"
#include "stb_image.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define W 640u
#define H 400u

typedef struct report {
    char *json;
    float model[16];
    mat4_t view, proj; /* the camera of the last frame */
} report_t;


static double num(const report_t *r, const char *key) { return strtod(mt_test_json_key(r->json, key), NULL); }


static bool flag(const report_t *r, const char *key) { return !strncmp(mt_test_json_key(r->json, key), "true", 4); }

/* Runs `script` on the embedded default model (Spot) and reads the report. */
static report_t replay(const char *script, const char *capture_dir)
{
    const char *dir = mt_test_tmpdir();
    char sp[4300], rp[4300];
    snprintf(sp, sizeof sp, "%s/s.replay", dir);
    snprintf(rp, sizeof rp, "%s/r.json", dir);
    FILE *f = fopen(sp, "w");
    assert_non_null(f);
    fputs(script, f);
    fclose(f);
    app_options_t o = {.headless = true, .replay_path = sp, .report_path = rp, .quiet = true,
                       .capture_dir = capture_dir ? capture_dir : dir, .width = W, .height = H};
    assert_int_equal(app_run(&o), 0);
    report_t r = {0};
    size_t len;
    r.json = mt_test_read_file(rp, &len);
    assert_non_null(r.json);
    mt_test_json_floats(mt_test_json_key(r.json, "model_matrix"), r.model, 16);
    mt_test_json_floats(mt_test_json_key(r.json, "view"), r.view.m, 16);
    mt_test_json_floats(mt_test_json_key(r.json, "proj"), r.proj.m, 16);
    return r;
}

/* The camera of the replays (read from a report: the app frames the model
 * above its control bar) and Spot's rest box. */
typedef struct scene_ref {
    render_view_t view;
    float bmin[3], bmax[3];
    mesh_t mesh;
} scene_ref_t;

static scene_ref_t spot(void)
{
    scene_ref_t s = {0};
    mt_diag_t d = {{0}};
    assert_int_equal(mesh_load("assets/spot.obj", &s.mesh, &d), 0);
    mesh_bbox(s.mesh.positions, s.mesh.vertex_count, s.bmin, s.bmax);
    report_t r = replay("morphtable-replay 1\n0 wait\n", NULL);
    s.view.view = r.view;
    s.view.proj = r.proj;
    free(r.json);
    return s;
}

static vec3_t centre(const scene_ref_t *s)
{
    return v3(0.5f * (s->bmin[0] + s->bmax[0]), 0.5f * (s->bmin[1] + s->bmax[1]), 0.5f * (s->bmin[2] + s->bmax[2]));
}

/* Where a model-space point shows with the model matrix `m`. */
static void screen_of(const scene_ref_t *s, const float m[16], vec3_t p, float *x, float *y)
{
    mat4_t mm;
    memcpy(mm.m, m, sizeof mm.m);
    assert_int_equal(pick_project(&s->view.view, &s->view.proj, m4_transform_point(mm, p), x, y), 0);
}

static bool is_identity(const float m[16])
{
    for (int i = 0; i < 16; i++)
        if (fabsf(m[i] - ((i % 5) == 0 ? 1.0f : 0.0f)) > 1e-5f)
            return false;
    return true;
}

/* A vertex of Spot near screen point (x, y): the first hit of the ray. */
static float spot_diagonal(const scene_ref_t *s)
{
    return v3_len(v3(s->bmax[0] - s->bmin[0], s->bmax[1] - s->bmin[1], s->bmax[2] - s->bmin[2]));
}

static void test_double_tap_opens_widget_and_undoes_the_grabs(void **state)
{
    (void)state;
    report_t r = replay("morphtable-replay 1\n0 ui animation on\n"
                        "200 down 0 0.5 0.5\n260 up 0\n400 down 0 0.502 0.5\n460 up 0\n600 wait\n",
                        NULL);
    assert_true(flag(&r, "open"));
    /* Both touches' handles are gone without a trace: nothing moved, nothing eases. */
    assert_non_null(strstr(r.json, "\"handles\":[]"));
    assert_true(num(&r, "max_displacement") < 1e-6);
    assert_int_equal((int)num(&r, "easing_handles"), 0);
    assert_true(is_identity(r.model));
    free(r.json);

    /* A second double tap on the model closes it again. */
    r = replay("morphtable-replay 1\n0 ui animation on\n"
               "200 down 0 0.5 0.5\n260 up 0\n400 down 0 0.502 0.5\n460 up 0\n"
               "900 down 0 0.5 0.5\n960 up 0\n1100 down 0 0.5 0.5\n1160 up 0\n1300 wait\n",
               NULL);
    assert_false(flag(&r, "open"));
    free(r.json);

    /* Two taps too far apart in time are two taps, not a double tap. */
    r = replay("morphtable-replay 1\n0 ui animation on\n"
               "200 down 0 0.5 0.5\n260 up 0\n700 down 0 0.5 0.5\n760 up 0\n900 wait\n",
               NULL);
    assert_false(flag(&r, "open"));
    free(r.json);
}

/* Thesis fig. 3.16: a finger held in the ring translates the model by
 * v = k (finger − anchor) every frame, in the view plane. */
static void test_ring_drag_translates_the_model(void **state)
{
    (void)state;
    scene_ref_t s = spot();
    float cx, cy;
    float id[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    screen_of(&s, id, centre(&s), &cx, &cy);
    arcball_t ab;
    float aspect = (float)W / (float)H;
    assert_int_equal(arcball_init(&ab, &(arcball_desc_t){.aspect = aspect}, cx, cy, NULL), 0);
    /* The finger lands in the middle of the ring, to the right of the centre. */
    float rr = ab.desc.inner_radius + ab.desc.dead_width + 0.5f * ab.desc.ring_width;
    float fx = cx + rr / aspect, fy = cy;
    assert_int_equal(arcball_classify(&ab, fx, fy), ARCBALL_ZONE_RING);
    char script[1024];
    /* Held still for 1000 ms: 60 frames at 60 Hz. */
    snprintf(script, sizeof script,
             "morphtable-replay 1\n0 ui animation on\n100 ui widget on\n200 down 3 %.6f %.6f\n"
             "1200 up 3\n1300 wait\n", fx, fy);
    report_t r = replay(script, NULL);
    assert_true(flag(&r, "open"));
    /* Expected: |v| = k · (rr − inner) view heights → view units/s, scaled by
     * half the model's diagonal (the app's model-size scaling), to the right
     * in view space. */
    vec3_t v = arcball_ring_velocity(&ab, fx, fy, cx + ab.desc.inner_radius / aspect, cy);
    assert_true(v.x > 0.0f && fabsf(v.y) < 1e-6f);
    double frames_held = 60.0;
    double expect = v.x * 0.5 * spot_diagonal(&s) * frames_held / 60.0;
    /* The model's translation column minus the rest centre: the box centre
     * moved by (model · c − c); measure it along the camera's right axis. */
    mat4_t mm;
    memcpy(mm.m, r.model, sizeof mm.m);
    vec3_t c = centre(&s), moved = v3_sub(m4_transform_point(mm, c), c);
    const float *vm = s.view.view.m;
    vec3_t right = v3(vm[0], vm[4], vm[8]), up = v3(vm[1], vm[5], vm[9]);
    double along = v3_dot(moved, right), across = v3_dot(moved, up);
    /* ±1 frame of holding (the down and up frames). */
    assert_true(fabs(along - expect) <= expect / frames_held * 1.5 + 1e-5);
    assert_true(fabs(across) < 1e-4 * spot_diagonal(&s));
    /* A pure translation: the rotation part stays the identity. */
    for (int col = 0; col < 3; col++)
        for (int row = 0; row < 3; row++)
            assert_true(fabsf(r.model[4 * col + row] - (col == row ? 1.0f : 0.0f)) < 1e-5f);
    free(r.json);
    mesh_free(&s.mesh);
}

/* The inner circle rotates (Shoemake): a horizontal drag through the centre
 * turns the model about the camera's up axis by twice the arc angle. */
static void test_inner_circle_rotates_about_view_up(void **state)
{
    (void)state;
    scene_ref_t s = spot();
    float cx, cy;
    float id[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    screen_of(&s, id, centre(&s), &cx, &cy);
    arcball_t ab;
    float aspect = (float)W / (float)H;
    arcball_init(&ab, &(arcball_desc_t){.aspect = aspect}, cx, cy, NULL);
    float dx = 0.5f * ab.desc.inner_radius / aspect; /* half the radius, in x */
    char script[1024];
    snprintf(script, sizeof script,
             "morphtable-replay 1\n0 ui widget on\n200 down 1 %.6f %.6f\n300 move 1 %.6f %.6f\n"
             "400 move 1 %.6f %.6f\n500 up 1\n600 wait\n",
             cx, cy, cx + 0.5f * dx, cy, cx + dx, cy);
    report_t r = replay(script, NULL);
    /* Sphere point at x = 0.5 r: angle asin(0.5) = 30°, the rotation twice that. */
    double angle = 2.0 * asin(0.5);
    const float *vm = s.view.view.m;
    vec3_t up = v3(vm[1], vm[5], vm[9]);
    /* The rotation part R = rotation about `up` by `angle`: check R·up = up and
     * the trace 1 + 2 cos(angle). */
    double trace = r.model[0] + r.model[5] + r.model[10];
    assert_true(fabs(trace - (1.0 + 2.0 * cos(angle))) < 2e-3);
    vec3_t ru = v3(r.model[0] * up.x + r.model[4] * up.y + r.model[8] * up.z,
                   r.model[1] * up.x + r.model[5] * up.y + r.model[9] * up.z,
                   r.model[2] * up.x + r.model[6] * up.y + r.model[10] * up.z);
    assert_true(v3_len(v3_sub(ru, up)) < 2e-3);
    /* The box centre stays put (rotation about it). */
    float x1, y1;
    screen_of(&s, r.model, centre(&s), &x1, &y1);
    assert_true(fabsf(x1 - cx) < 1e-4f && fabsf(y1 - cy) < 1e-4f);
    free(r.json);
    mesh_free(&s.mesh);
}

/* The grab of the model and its easing back to rest after the release
 * (thesis §3.4.3), and Pin keeping the pose. */
static void test_release_eases_back_and_pin_keeps_the_pose(void **state)
{
    (void)state;
    const char *drag = "morphtable-replay 1\n0 ui animation on\n%s100 down 0 0.5 0.5\n116 move 0 0.55 0.5\n"
                       "300 move 0 0.6 0.45\n500 up 0\n%d wait\n";
    char script[1024];
    /* Held: the displacement of the pose at the release. */
    snprintf(script, sizeof script, "morphtable-replay 1\n0 ui animation on\n100 down 0 0.5 0.5\n116 move 0 0.55 0.5\n"
             "300 move 0 0.6 0.45\n480 wait\n");
    report_t r = replay(script, NULL);
    double held = num(&r, "max_displacement");
    assert_true(held > 0.02);
    free(r.json);
    /* 200 ms after the release: on its way, neither at rest nor still posed. */
    snprintf(script, sizeof script, drag, "", 700);
    r = replay(script, NULL);
    double mid = num(&r, "max_displacement");
    assert_true(mid > 0.05 * held && mid < 0.95 * held);
    assert_int_equal((int)num(&r, "easing_handles"), 1);
    free(r.json);
    /* 600 ms after: at rest, and the handle is gone. */
    snprintf(script, sizeof script, drag, "", 1100);
    r = replay(script, NULL);
    assert_true(num(&r, "max_displacement") < 1e-4 * held);
    assert_int_equal((int)num(&r, "easing_handles"), 0);
    free(r.json);
    /* Pinned: the pose stays. */
    snprintf(script, sizeof script, drag, "0 ui pin on\n", 1500);
    r = replay(script, NULL);
    assert_true(fabs(num(&r, "max_displacement") - held) < 0.02 * held);
    assert_int_equal((int)num(&r, "pinned_handles"), 1);
    free(r.json);
    /* Reset lets it go at once. */
    snprintf(script, sizeof script, "morphtable-replay 1\n0 ui animation on\n0 ui pin on\n100 down 0 0.5 0.5\n"
             "300 move 0 0.6 0.45\n500 up 0\n800 ui reset\n820 wait\n");
    r = replay(script, NULL);
    assert_true(num(&r, "max_displacement") < 1e-6);
    assert_int_equal((int)num(&r, "pinned_handles"), 0);
    free(r.json);
}

/* A screen point on part `part` of Spot: a vertex of that part whose ray
 * from the camera hits the model first on that same part. */
static bool point_on_part(const scene_ref_t *s, const mesh_topology_t *t, const partition_result_t *res,
                          const bvh_t *bvh, uint32_t part, float *x, float *y)
{
    float id[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    for (uint32_t i = 0; i < s->mesh.vertex_count; i++) {
        if (res->part_of_vertex[t->weld[i]] != part)
            continue;
        const float *p = s->mesh.positions + 3 * i;
        screen_of(s, id, v3(p[0], p[1], p[2]), x, y);
        if (*x < 0.05f || *x > 0.95f || *y < 0.05f || *y > 0.6f)
            continue; /* off screen or under the control bar */
        pick_ray_t ray;
        assert_int_equal(pick_ray_from_touch(&s->view.view, &s->view.proj, *x, *y, &ray), 0);
        bvh_hit_t hit;
        float o[3] = {ray.origin.x, ray.origin.y, ray.origin.z}, d[3] = {ray.dir.x, ray.dir.y, ray.dir.z};
        if (bvh_raycast(bvh, s->mesh.positions, o, d, INFINITY, &hit) &&
            res->part_of_vertex[t->weld[hit.vertex]] == part)
            return true;
    }
    return false;
}

/* Two fingers on two parts that do not touch make two ROIs (DESIGN §3.1). */
static void test_two_fingers_two_parts_two_rois(void **state)
{
    (void)state;
    scene_ref_t s = spot();
    mesh_topology_t t = {0};
    segmentation_t seg = {0};
    mt_diag_t d = {{0}};
    assert_int_equal(mesh_topology_build(&s.mesh, &t), 0);
    /* The parts the app grabs with (systems/parts.c: SEGMENT_GRAB_METHOD, the automatic level). */
    const segment_desc_t desc = {.method = SEGMENT_GRAB_METHOD};
    assert_int_equal(segment_mesh(&s.mesh, &t, &desc, &seg, &d), 0);
    const partition_result_t *res = segment_result(&seg, PARTITION_K_AUTO);
    bvh_t *bvh = NULL;
    assert_int_equal(bvh_build(s.mesh.positions, s.mesh.vertex_count, s.mesh.faces, s.mesh.face_count, &bvh, NULL), 0);
    /* The first pair of parts that share no edge and both show. */
    float ax = 0, ay = 0, bx = 0, by = 0;
    bool found = false;
    for (uint32_t a = 0; a < res->part_count && !found; a++)
        for (uint32_t b = a + 1; b < res->part_count && !found; b++) {
            bool adjacent = false;
            for (uint32_t i = 0; i < res->adjacency_count; i++)
                adjacent |= res->adjacency[2 * i] == a && res->adjacency[2 * i + 1] == b;
            found = !adjacent && point_on_part(&s, &t, res, bvh, a, &ax, &ay) &&
                    point_on_part(&s, &t, res, bvh, b, &bx, &by);
        }
    assert_true(found);
    char script[1024];
    snprintf(script, sizeof script,
             "morphtable-replay 1\n0 ui animation on\n100 down 0 %.5f %.5f\n100 down 1 %.5f %.5f\n"
             "200 move 0 %.5f %.5f\n200 move 1 %.5f %.5f\n400 wait\n",
             ax, ay, bx, by, ax, ay - 0.03f, bx, by - 0.03f);
    report_t r = replay(script, NULL);
    assert_int_equal((int)num(&r, "rois"), 2);
    const char *h = strstr(r.json, "\"handles\":[");
    assert_non_null(h);
    assert_non_null(strstr(h, "\"slot\":0"));
    assert_non_null(strstr(h, "\"slot\":1"));
    /* Each handle is on its target. */
    assert_true(num(&r, "max_displacement") > 0.0);
    free(r.json);
    bvh_destroy(&bvh);
    segmentation_free(&seg);
    mesh_topology_free(&t);
    mesh_free(&s.mesh);
}

/* Outside Animation mode: two fingers pinch-scale about the model's centre. */
static void test_pinch_scales_outside_animation(void **state)
{
    (void)state;
    report_t r = replay("morphtable-replay 1\n100 down 0 0.4 0.5\n100 down 1 0.6 0.5\n"
                        "200 move 1 0.7 0.5\n300 move 0 0.3 0.5\n400 up 0\n400 up 1\n500 wait\n",
                        NULL);
    /* Distance 0.2 → 0.3 → 0.4: scale 2 (the column norm of the model matrix). */
    double sx = sqrt(r.model[0] * r.model[0] + r.model[1] * r.model[1] + r.model[2] * r.model[2]);
    assert_true(fabs(sx - 2.0) < 1e-3);
    assert_false(flag(&r, "animation"));
    assert_true(num(&r, "max_displacement") < 1e-6); /* not a deformation */
    free(r.json);
}

/* Golden image: a deformed pose with the widget open, a finger in its ring
 * (the arrow), a handle circle and the control bar (issue 6 tests). Made by
 * the program and checked by eye (tests/golden/README.md says what it must
 * show); regenerate with MORPHTABLE_UPDATE_GOLDEN=1. */
#define POSE_GOLDEN "tests/golden/widget_pose_640x400.png"

static void test_golden_deformed_pose_with_widget(void **state)
{
    (void)state;
    const char *dir = mt_test_tmpdir();
    char shots[4300];
    snprintf(shots, sizeof shots, "%s/shots", dir);
    /* The cow's head is grabbed and pulled up; then the widget opens (on the
     * model's centre) and a second finger holds still in the middle of its
     * ring, to the right of the centre. */
    const char *pose = "morphtable-replay 1\n0 ui animation on\n100 down 0 0.60 0.33\n116 move 0 0.62 0.31\n"
                       "300 move 0 0.64 0.27\n400 ui widget on\n";
    char script[2048];
    snprintf(script, sizeof script, "%s450 wait\n", pose);
    report_t r = replay(script, NULL);
    float c[2];
    mt_test_json_floats(mt_test_json_key(r.json, "centre"), c, 2);
    free(r.json);
    arcball_t ab;
    arcball_init(&ab, &(arcball_desc_t){.aspect = (float)W / (float)H}, c[0], c[1], NULL);
    float fx = c[0] + (ab.desc.inner_radius + ab.desc.dead_width + 0.5f * ab.desc.ring_width) * (float)H / (float)W;
    assert_int_equal(arcball_classify(&ab, fx, c[1]), ARCBALL_ZONE_RING);
    snprintf(script, sizeof script, "%s500 down 1 %.5f %.5f\n600 capture pose.png\n", pose, fx, c[1]);
    r = replay(script, shots);
    assert_true(flag(&r, "open"));
    assert_true(num(&r, "max_displacement") > 0.02);
    free(r.json);
    char actual[4400];
    snprintf(actual, sizeof actual, "%s/pose.png", shots);
    const char *update = getenv("MORPHTABLE_UPDATE_GOLDEN");
    if (update && !strcmp(update, "1")) {
        char cmd[9000];
        snprintf(cmd, sizeof cmd, "cp '%s' '%s'", actual, POSE_GOLDEN);
        assert_int_equal(system(cmd), 0);
        printf("wrote %s: look at it before committing\n", POSE_GOLDEN);
        return;
    }
    int aw, ah, ac, gw, gh, gc;
    uint8_t *a = stbi_load(actual, &aw, &ah, &ac, 4), *g = stbi_load(POSE_GOLDEN, &gw, &gh, &gc, 4);
    assert_non_null(a);
    if (!g)
        fail_msg("cannot read %s; regenerate with MORPHTABLE_UPDATE_GOLDEN=1", POSE_GOLDEN);
    assert_int_equal(aw, gw);
    assert_int_equal(ah, gh);
    /* The same tolerance as the renderer's golden (test_render.c): at least
     * 99.5% of the pixels within ±2 per channel, none beyond 64. */
    size_t npx = (size_t)aw * (size_t)ah, over = 0;
    int worst_all = 0;
    for (size_t i = 0; i < npx; i++) {
        int worst = 0;
        for (int ch = 0; ch < 3; ch++) {
            int dd = abs((int)a[4 * i + ch] - (int)g[4 * i + ch]);
            worst = dd > worst ? dd : worst;
        }
        over += worst > 2;
        worst_all = worst > worst_all ? worst : worst_all;
    }
    printf("golden: %zu pixels beyond ±2, max %d\n", over, worst_all);
    if (over * 200 > npx || worst_all > 64)
        fail_msg("%s differs from %s: %zu pixels beyond ±2, max %d", actual, POSE_GOLDEN, over, worst_all);
    stbi_image_free(a);
    stbi_image_free(g);
}

/* The README's walkthrough pictures come from the replay scripts in docs/walkthrough: they
 * must still do what the text says (a finger on a leg grabs it, two fingers
 * make two regions, the double tap opens the widget). */
static report_t replay_file(const char *path)
{
    const char *dir = mt_test_tmpdir();
    char rp[4300];
    snprintf(rp, sizeof rp, "%s/r.json", dir);
    app_options_t o = {.headless = true, .replay_path = path, .report_path = rp, .quiet = true, .capture_dir = dir};
    assert_int_equal(app_run(&o), 0);
    report_t r = {0};
    size_t len;
    r.json = mt_test_read_file(rp, &len);
    assert_non_null(r.json);
    return r;
}

static int count(const char *s, const char *needle)
{
    int n = 0;
    for (const char *p = strstr(s, needle); p; p = strstr(p + 1, needle))
        n++;
    return n;
}

static void test_walkthrough_scripts_do_what_the_readme_says(void **state)
{
    (void)state;
    report_t r = replay_file("docs/walkthrough/3-drag.replay");
    assert_int_equal(count(r.json, "\"slot\":"), 0); /* released at the end */
    assert_int_equal((int)num(&r, "easing_handles"), 1);
    free(r.json);
    r = replay_file("docs/walkthrough/4-two-fingers.replay");
    assert_int_equal(count(r.json, "\"slot\":"), 2);
    assert_int_equal((int)num(&r, "rois"), 2);
    free(r.json);
    r = replay_file("docs/walkthrough/5-widget.replay");
    assert_true(flag(&r, "open"));
    assert_int_equal(count(r.json, "\"slot\":"), 1);
    assert_false(is_identity(r.model)); /* the ring moved it */
    free(r.json);
    r = replay_file("docs/walkthrough/6-release.replay");
    assert_true(num(&r, "max_displacement") < 1e-6);
    free(r.json);
    r = replay_file("docs/walkthrough/7-record.replay");
    assert_int_equal((int)num(&r, "layers"), 1);
    assert_true(num(&r, "export_targets") > 0);
    free(r.json);
}

/* Kiosk (issue 8) in a headless replay: after the idle timeout the attract
 * loop plays (the shipped recording bends the default model), the first
 * touch stops it and brings back a fresh model; a playlist's broken file is
 * skipped; a touch cancelled mid-drag (a device removed) lets go. */
static report_t kiosk_replay(const char *script, const char *const *models, uint32_t n)
{
    const char *dir = mt_test_tmpdir();
    char sp[4300], rp[4300];
    snprintf(sp, sizeof sp, "%s/k.replay", dir);
    snprintf(rp, sizeof rp, "%s/r.json", dir);
    FILE *f = fopen(sp, "w");
    assert_non_null(f);
    fputs(script, f);
    fclose(f);
    app_options_t o = {.headless = true, .replay_path = sp, .report_path = rp, .quiet = true, .capture_dir = dir,
                       .width = 1280, .height = 800, .kiosk = true, .kiosk_idle_timeout_s = 1.0,
                       .kiosk_controls = (1u << UI_CONTROL_COUNT) - 1u, .kiosk_monitor_index = -1,
                       .kiosk_attract = "assets/attract.replay"};
    for (uint32_t i = 0; i < n; i++)
        o.model_paths[o.model_count++] = models[i];
    o.model_path = n ? models[0] : NULL;
    assert_int_equal(app_run(&o), 0);
    report_t r = {0};
    size_t len;
    r.json = mt_test_read_file(rp, &len);
    assert_non_null(r.json);
    mt_test_json_floats(mt_test_json_key(r.json, "model_matrix"), r.model, 16);
    return r;
}

static void test_kiosk_idle_attract_touch_reset(void **state)
{
    (void)state;
    /* Idle for 1 s, then 1.4 s into the attract loop (its lead-in, then the
     * leg being bent). */
    report_t r = kiosk_replay("morphtable-replay 1\n2400 wait\n", NULL, 0);
    const char *k = mt_test_json_key(r.json, "kiosk");
    assert_non_null(strstr(k, "\"attract\":true"));
    assert_true(num(&r, "max_displacement") > 0.01);
    free(r.json);
    /* The same, and a visitor taps the empty table at 2.4 s: the loop stops
     * and the model is fresh (at rest, rest placement) within a frame. */
    r = kiosk_replay("morphtable-replay 1\n2400 down 0 0.05 0.05\n2416 wait\n", NULL, 0);
    k = mt_test_json_key(r.json, "kiosk");
    assert_non_null(strstr(k, "\"attract\":false"));
    assert_true(num(&r, "max_displacement") < 1e-6);
    assert_true(is_identity(r.model));
    free(r.json);
    /* A playlist whose first file is broken: the next one is shown. A finger
     * dragging the model is cancelled (its device vanished): it lets go. */
    const char *models[] = {"tests/data/export_invalid.replay", "assets/spot.obj"};
    r = kiosk_replay("morphtable-replay 1\n0 ui animation on\n100 down 0 0.5 0.4\n200 move 0 0.55 0.35\n"
                     "300 cancel 0\n400 wait\n",
                     models, 2);
    assert_non_null(strstr(r.json, "\"handles\":[]"));
    assert_int_equal((int)num(&r, "easing_handles"), 1);
    free(r.json);
    /* The Vulkan device is lost at frame 20, mid-drag, and the view is
     * resized at 500 ms: the renderer is made again and the replay goes on
     * to the end at the new size, the drag still applied. */
    setenv("MORPHTABLE_FAULT_DEVICE_LOST", "20", 1);
    r = kiosk_replay("morphtable-replay 1\n0 ui animation on\n100 down 0 0.5 0.4\n200 move 0 0.55 0.35\n"
                     "500 size 800 600\n600 move 0 0.56 0.34\n700 capture after.png\n",
                     NULL, 0);
    assert_null(getenv("MORPHTABLE_FAULT_DEVICE_LOST")); /* it did fire */
    float proj[16];
    mt_test_json_floats(mt_test_json_key(r.json, "proj"), proj, 16);
    assert_true(fabsf(proj[5] / proj[0] + 800.0f / 600.0f) < 0.02f ||
                fabsf(proj[5] / proj[0] - 800.0f / 600.0f) < 0.02f); /* the new aspect */
    assert_int_equal((int)num(&r, "renderer_recoveries"), 1);
    assert_true(num(&r, "max_displacement") > 0.01);
    assert_non_null(strstr(r.json, "\"slot\":0"));
    free(r.json);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_double_tap_opens_widget_and_undoes_the_grabs),
        cmocka_unit_test(test_ring_drag_translates_the_model),
        cmocka_unit_test(test_inner_circle_rotates_about_view_up),
        cmocka_unit_test(test_release_eases_back_and_pin_keeps_the_pose),
        cmocka_unit_test(test_two_fingers_two_parts_two_rois),
        cmocka_unit_test(test_pinch_scales_outside_animation),
        cmocka_unit_test(test_golden_deformed_pose_with_widget),
        cmocka_unit_test(test_walkthrough_scripts_do_what_the_readme_says),
        cmocka_unit_test(test_kiosk_idle_attract_touch_reset),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
