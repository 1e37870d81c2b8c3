/* The renderer's per-frame update of a deforming mesh against a full upload: every frame slot's streams, byte for byte. */
#include "helpers.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mesh/generate.h"
#include "mesh/mesh.h"
#include "mesh/split.h"
#include "render/render.h"

#define SIZE 160

static render_t *make(void)
{
    render_desc_t desc = {.width = SIZE, .height = SIZE, .headless = true, .enable_validation = true};
    render_t *r = NULL;
    mt_diag_t d = {{0}};
    int err = render_create(&desc, &r, &d);
    if (err)
        fail_msg("render_create: %s (%s)", d.msg, mt_err_name(err));
    return r;
}

/* The figure with box-projected texture coordinates (as bench frame's): its
 * cube edges are UV seams, so drawn vertices are split copies of sources. */
static void textured_figure(uint32_t target, mesh_t *m)
{
    uint32_t tips[MESH_FIGURE_LIMBS];
    assert_int_equal(mesh_generate_figure(target, m, tips), 0);
    uint32_t nv = m->vertex_count, nf = m->face_count;
    mesh_appearance_t *a = &m->look;
    a->uv = malloc(sizeof(float) * 6 * nv);
    a->face_uv = malloc(sizeof(uint32_t) * 3 * nf);
    assert_non_null(a->uv);
    assert_non_null(a->face_uv);
    a->uv_count = 3 * nv;
    for (uint32_t v = 0; v < nv; v++) {
        const float *p = m->positions + 3 * v;
        float *uv = a->uv + 6 * v;
        uv[0] = p[2], uv[1] = p[1], uv[2] = p[0], uv[3] = p[2], uv[4] = p[0], uv[5] = p[1];
    }
    for (uint32_t f = 0; f < nf; f++) {
        const uint32_t *t = m->faces + 3 * f;
        const float *p0 = m->positions + 3 * t[0], *p1 = m->positions + 3 * t[1], *p2 = m->positions + 3 * t[2];
        float e1[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
        float e2[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
        float n[3] = {fabsf(e1[1] * e2[2] - e1[2] * e2[1]), fabsf(e1[2] * e2[0] - e1[0] * e2[2]),
                      fabsf(e1[0] * e2[1] - e1[1] * e2[0])};
        uint32_t axis = n[0] >= n[1] && n[0] >= n[2] ? 0 : n[1] >= n[2] ? 1 : 2;
        for (int c = 0; c < 3; c++)
            a->face_uv[3 * f + c] = 3 * t[c] + axis;
    }
}

/* Two 6×6-quad patches side by side in z = 0 whose shared column is stored
 * twice (as an OBJ with two objects would), with authored normals +z: the
 * copies join one smoothing group, so one normal covers two vertices. */
static void two_patches(mesh_t *m)
{
    enum { Q = 6, R = Q + 1 };
    memset(m, 0, sizeof *m);
    m->vertex_count = 2 * R * R;
    m->face_count = 2 * 2 * Q * Q;
    m->positions = malloc(sizeof(float) * 3 * m->vertex_count);
    m->faces = malloc(sizeof(uint32_t) * 3 * m->face_count);
    m->look.normal = malloc(sizeof(float) * 3 * m->vertex_count);
    assert_non_null(m->positions);
    assert_non_null(m->faces);
    assert_non_null(m->look.normal);
    uint32_t f = 0;
    for (uint32_t p = 0; p < 2; p++)
        for (uint32_t y = 0; y < R; y++)
            for (uint32_t x = 0; x < R; x++) {
                uint32_t v = p * R * R + y * R + x;
                float *q = m->positions + 3 * v, *n = m->look.normal + 3 * v;
                q[0] = (float)(p * Q + x) / Q - 1.0f, q[1] = (float)y / Q - 0.5f, q[2] = 0.0f;
                n[0] = n[1] = 0.0f, n[2] = 1.0f;
                if (x == Q || y == Q)
                    continue;
                uint32_t a = v, b = v + 1, c = v + R + 1, d = v + R;
                uint32_t *t = m->faces + 3 * f;
                t[0] = a, t[1] = b, t[2] = c, t[3] = a, t[4] = c, t[5] = d;
                f += 2;
            }
}

/* What a full upload draws at `pos`: for each source vertex its position
 * and the normal of its smoothing group evaluated afresh over every group. */
typedef struct reference {
    mesh_split_t split;
    mesh_normal_groups_t groups;
    float *group_nrm;
    const float *pos;
} reference_t;

static void reference_init(reference_t *ref, const mesh_t *m)
{
    memset(ref, 0, sizeof *ref);
    mesh_topology_t t;
    assert_int_equal(mesh_topology_build(m, &t), 0);
    assert_int_equal(mesh_split_build(m, &ref->split), 0);
    assert_int_equal(mesh_normal_groups_build(m, &t, &ref->groups), 0);
    mesh_topology_free(&t);
    ref->group_nrm = malloc(sizeof(float) * 3 * ref->groups.count);
    assert_non_null(ref->group_nrm);
}

static void reference_at(reference_t *ref, const mesh_t *m, const float *pos)
{
    mesh_normal_groups_eval(&ref->groups, pos, m->faces, NULL, 0, ref->group_nrm);
    ref->pos = pos;
}

static void reference_free(reference_t *ref)
{
    mesh_split_free(&ref->split);
    mesh_normal_groups_free(&ref->groups);
    free(ref->group_nrm);
}

/* Slot `slot` holds exactly what a full upload of the reference's pose holds. */
static void assert_slot_is(const render_t *r, uint32_t slot, const reference_t *ref, const char *when)
{
    const float *p, *n;
    const uint32_t *src;
    uint32_t nv = render_slot_vertices(r, slot, &p, &n, &src);
    if (nv != ref->split.count)
        fail_msg("%s: slot %u has %u drawn vertices, the split %u", when, slot, nv, ref->split.count);
    for (uint32_t i = 0; i < nv; i++) {
        const float *wp = ref->pos + 3 * src[i], *wn = ref->group_nrm + 3 * ref->groups.of_vertex[src[i]];
        if (memcmp(p + 3 * i, wp, sizeof(float) * 3) || memcmp(n + 3 * i, wn, sizeof(float) * 3))
            fail_msg("%s: slot %u, drawn vertex %u: (%g %g %g | %g %g %g), a full upload (%g %g %g | %g %g %g)",
                     when, slot, i, p[3 * i], p[3 * i + 1], p[3 * i + 2], n[3 * i], n[3 * i + 1], n[3 * i + 2],
                     wp[0], wp[1], wp[2], wn[0], wn[1], wn[2]);
    }
}

/* One frame at `pos`: the slot it records is the full upload's. */
static void frame_is_full(render_t *r, const render_view_t *view, const mesh_t *m, reference_t *ref,
                          const float *pos, const char *when)
{
    assert_int_equal(render_update_positions(r, pos), 0);
    assert_int_equal(render_frame(r, view), 0);
    reference_at(ref, m, pos);
    uint32_t slot = (uint32_t)((render_frame_count(r) - 1) % render_frames_in_flight());
    assert_slot_is(r, slot, ref, when);
}

/* A finger's part: the figure's limbs and head, as a grab takes them. */
enum { RIGHT_ARM, LEFT_ARM, LEFT_LEG, HEAD, PARTS };
static bool in_part(const float *p, int part)
{
    switch (part) {
    case RIGHT_ARM: return p[0] > 0.25f;
    case LEFT_ARM: return p[0] < -0.25f;
    case LEFT_LEG: return p[1] < -0.15f && p[0] < 0.0f && p[0] > -0.25f;
    default: return p[1] > 0.3f && fabsf(p[0]) < 0.25f;
    }
}

/* The pose with the parts in `held` bent by an angle that grows with the
 * frame (a rotation about z through the part's rest centre: every vertex of
 * a held part moves, its normals turn). */
static void pose(const mesh_t *m, unsigned held, uint32_t frame, float *out)
{
    memcpy(out, m->positions, sizeof(float) * 3 * m->vertex_count);
    for (int part = 0; part < PARTS; part++) {
        if (!(held >> part & 1))
            continue;
        float a = 0.05f * (float)(frame + 1) * (part % 2 ? -1.0f : 1.0f), c = cosf(a), s = sinf(a);
        for (uint32_t v = 0; v < m->vertex_count; v++) {
            const float *p = m->positions + 3 * v;
            if (!in_part(p, part))
                continue;
            out[3 * v] = c * p[0] - s * p[1];
            out[3 * v + 1] = s * p[0] + c * p[1] + 0.01f * (float)part;
        }
    }
}

/* Drags with one and three fingers, a release, another part grabbed while
 * the others stop, undo (a pose from before), its replay, a still frame,
 * the model switched to one whose smoothing groups join vertices and back:
 * after every frame the slot it drew from holds what a full upload holds,
 * and once nothing moves every slot does (a vertex that stopped moving keeps
 * its last position in the copies that were in flight when it moved). The
 * picture then equals a fresh renderer's given the final pose. */
static void test_render_update_partial_equals_full(void **state)
{
    (void)state;
    mesh_t fig, grid;
    textured_figure(3000, &fig);
    two_patches(&grid);
    reference_t rf, rg;
    reference_init(&rf, &fig);
    reference_init(&rg, &grid);
    assert_true(rf.split.count > fig.vertex_count);  /* seams split vertices */
    assert_true(rg.groups.count < grid.vertex_count); /* groups join the copied column */

    render_t *r = make();
    mt_diag_t d = {{0}};
    mesh_topology_t tf, tg;
    assert_int_equal(mesh_topology_build(&fig, &tf), 0);
    assert_int_equal(mesh_topology_build(&grid, &tg), 0);
    assert_int_equal(render_set_model(r, &fig, &tf, fig.positions, &d), 0);
    float bmin[3], bmax[3];
    mesh_bbox(fig.positions, fig.vertex_count, bmin, bmax);
    render_view_t view;
    render_view_default(&view, bmin, bmax, SIZE, SIZE);

    size_t bytes = sizeof(float) * 3 * fig.vertex_count;
    float *cur = malloc(bytes), *undo_to = malloc(bytes), *history[8];
    assert_non_null(cur);
    assert_non_null(undo_to);
    char when[96];
    uint32_t frame = 0;
    /* One finger, then three. */
    for (; frame < 4; frame++) {
        pose(&fig, 1u << RIGHT_ARM, frame, cur);
        snprintf(when, sizeof when, "one finger, frame %u", frame);
        frame_is_full(r, &view, &fig, &rf, cur, when);
    }
    unsigned held = 1u << RIGHT_ARM | 1u << LEFT_ARM | 1u << LEFT_LEG;
    for (uint32_t k = 0; k < 8; k++, frame++) {
        pose(&fig, held, frame, cur);
        history[k] = malloc(bytes);
        assert_non_null(history[k]);
        memcpy(history[k], cur, bytes);
        snprintf(when, sizeof when, "three fingers, frame %u", frame);
        frame_is_full(r, &view, &fig, &rf, cur, when);
    }
    /* The right arm released: its vertices go back to rest at once. */
    held &= ~(1u << RIGHT_ARM);
    for (uint32_t k = 0; k < 3; k++, frame++) {
        pose(&fig, held, frame, cur);
        snprintf(when, sizeof when, "after a release, frame %u", frame);
        frame_is_full(r, &view, &fig, &rf, cur, when);
    }
    /* The head grabbed while the arm and the leg stop where they are. */
    memcpy(undo_to, cur, bytes);
    for (uint32_t k = 0; k < 3; k++, frame++) {
        float *p = malloc(bytes);
        assert_non_null(p);
        pose(&fig, 1u << HEAD, frame, p);
        for (uint32_t v = 0; v < fig.vertex_count; v++)
            if (in_part(fig.positions + 3 * v, HEAD))
                memcpy(cur + 3 * v, p + 3 * v, sizeof(float) * 3);
        free(p);
        snprintf(when, sizeof when, "another part, the others still, frame %u", frame);
        frame_is_full(r, &view, &fig, &rf, cur, when);
    }
    /* Undo to the pose before the head, then the three fingers' drag replayed. */
    frame_is_full(r, &view, &fig, &rf, undo_to, "undo");
    for (uint32_t k = 0; k < 8; k++) {
        snprintf(when, sizeof when, "replay, step %u", k);
        frame_is_full(r, &view, &fig, &rf, history[k], when);
    }
    /* Still: every slot catches up, none keeps an older pose. */
    for (uint32_t k = 0; k < render_frames_in_flight(); k++)
        frame_is_full(r, &view, &fig, &rf, history[7], "still");
    for (uint32_t s = 0; s < render_frames_in_flight(); s++)
        assert_slot_is(r, s, &rf, "still, every slot");

    /* Another model, dragged at one corner, and the figure again at a pose. */
    assert_int_equal(render_set_model(r, &grid, &tg, grid.positions, &d), 0);
    float *gp = malloc(sizeof(float) * 3 * grid.vertex_count);
    assert_non_null(gp);
    for (uint32_t k = 0; k < 4; k++) {
        memcpy(gp, grid.positions, sizeof(float) * 3 * grid.vertex_count);
        for (uint32_t v = 0; v < grid.vertex_count; v++)
            if (gp[3 * v] > 0.3f) /* the right patch's far half, lifted */
                gp[3 * v + 2] = 0.1f * (float)(k + 1) * (gp[3 * v] - 0.3f);
        snprintf(when, sizeof when, "the second model, frame %u", k);
        frame_is_full(r, &view, &grid, &rg, gp, when);
    }
    for (uint32_t s = 0; s < render_frames_in_flight(); s++) {
        frame_is_full(r, &view, &grid, &rg, gp, "the second model, still");
        assert_slot_is(r, s, &rg, "the second model, every slot");
    }
    assert_int_equal(render_set_model(r, &fig, &tf, history[3], &d), 0);
    for (uint32_t k = 4; k < 8; k++) {
        snprintf(when, sizeof when, "the figure again, step %u", k);
        frame_is_full(r, &view, &fig, &rf, history[k], when);
    }
    for (uint32_t k = 0; k < render_frames_in_flight(); k++)
        frame_is_full(r, &view, &fig, &rf, history[7], "the figure again, still");
    for (uint32_t s = 0; s < render_frames_in_flight(); s++)
        assert_slot_is(r, s, &rf, "the figure again, every slot");

    /* The picture: the same as a renderer given only the final pose. */
    render_t *fresh = make();
    assert_int_equal(render_set_model(fresh, &fig, &tf, history[7], &d), 0);
    assert_int_equal(render_frame(fresh, &view), 0);
    uint8_t *a = malloc(SIZE * SIZE * 4), *b = malloc(SIZE * SIZE * 4);
    assert_non_null(a);
    assert_non_null(b);
    assert_int_equal(render_capture_rgba(r, a, 0, &d), 0);
    assert_int_equal(render_capture_rgba(fresh, b, 0, &d), 0);
    assert_memory_equal(a, b, SIZE * SIZE * 4);
    size_t lit = 0;
    for (size_t i = 0; i < SIZE * SIZE; i++)
        lit += a[4 * i] != a[0] || a[4 * i + 1] != a[1] || a[4 * i + 2] != a[2];
    assert_true(lit > SIZE * SIZE / 20); /* the figure is in the picture */
    assert_int_equal(render_validation_message_count(r), 0);
    assert_int_equal(render_validation_message_count(fresh), 0);

    free(a);
    free(b);
    render_destroy(&fresh);
    render_destroy(&r);
    for (uint32_t k = 0; k < 8; k++)
        free(history[k]);
    free(gp);
    free(cur);
    free(undo_to);
    mesh_topology_free(&tf);
    mesh_topology_free(&tg);
    reference_free(&rf);
    reference_free(&rg);
    mesh_free(&fig);
    mesh_free(&grid);
}

/* The incremental normals of mesh_normal_cache equal a full evaluation bit
 * for bit after moves of scattered single vertices, step after step. */
static void test_render_update_normal_cache_matches_eval(void **state)
{
    (void)state;
    mesh_t m;
    uint32_t tips[MESH_FIGURE_LIMBS];
    assert_int_equal(mesh_generate_figure(1500, &m, tips), 0);
    mesh_topology_t t;
    mesh_normal_groups_t g;
    assert_int_equal(mesh_topology_build(&m, &t), 0);
    assert_int_equal(mesh_normal_groups_build(&m, &t, &g), 0);
    size_t n3 = 3 * (size_t)m.vertex_count;
    float *pos = malloc(sizeof(float) * n3), *inc = malloc(sizeof(float) * 3 * g.count),
          *full = malloc(sizeof(float) * 3 * g.count);
    uint32_t *moved = malloc(sizeof(uint32_t) * m.vertex_count);
    assert_non_null(pos);
    assert_non_null(inc);
    assert_non_null(full);
    assert_non_null(moved);
    memcpy(pos, m.positions, sizeof(float) * n3);
    mesh_normal_cache_t c;
    assert_int_equal(mesh_normal_cache_build(&g, m.faces, m.face_count, pos, &c, inc), 0);
    mesh_normal_groups_eval(&g, pos, m.faces, NULL, 0, full);
    assert_memory_equal(inc, full, sizeof(float) * 3 * g.count);
    uint32_t seed = 12345;
    for (int step = 0; step < 20; step++) {
        uint32_t n = 0;
        for (uint32_t v = step % 7; v < m.vertex_count; v += 7 + (uint32_t)step) {
            seed = seed * 1664525u + 1013904223u;
            pos[3 * v + seed % 3] += 1e-3f * (float)((seed >> 8) % 200) - 0.1f;
            moved[n++] = v;
        }
        const uint32_t *changed;
        uint32_t nc = mesh_normal_cache_update(&c, &g, m.faces, pos, moved, n, inc, &changed);
        assert_true(nc >= n);
        mesh_normal_groups_eval(&g, pos, m.faces, NULL, 0, full);
        assert_memory_equal(inc, full, sizeof(float) * 3 * g.count);
    }
    mesh_normal_cache_free(&c);
    mesh_normal_groups_free(&g);
    mesh_topology_free(&t);
    free(pos);
    free(inc);
    free(full);
    free(moved);
    mesh_free(&m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_render_update_normal_cache_matches_eval),
        cmocka_unit_test(test_render_update_partial_equals_full),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
