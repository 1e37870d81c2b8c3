/* `morphtable bench frame`: headless whole-app frame times and input latency while fingers drag a generated figure. */
#include "bench/bench.h"
#include "app/app.h"
#include "cli/cli.h"

#include "core/clock.h"
#include "core/json.h"
#include "mesh/bvh.h"
#include "mesh/generate.h"
#include "mesh/io.h"
#include "mesh/pick.h"
#include "mesh/segment.h"
#include "render/render.h"
#include "solver/roi.h"
#include "systems/touch.h" /* TOUCH_EASE_SECONDS */
#include "ui/ui.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h> /* getrusage: the peak resident memory */
#include <time.h>
#include <unistd.h> /* isatty */

/*
 * What is measured. The whole app runs in-process on a generated figure
 * (mesh_generate_figure: head, two arms, two legs; closed, so volume
 * preservation applies), driven by a replay script built in memory, headless
 * at the replay's 60 Hz fixed step. Touch points are limb ends projected with
 * the app's own camera (render_view_default, framed above the control bar as
 * the render system does) and checked with a ray cast, so
 * every finger lands on its limb and the four limbs are four parts that do
 * not touch: four ROIs, each prebound.
 *
 * A frame is the time from the end of one frame hook to the start of the
 * next: ecs_progress (every system: touch, pick, roi bind, solve, volume,
 * render upload, recording and submitting the lavapipe frame, which waits on
 * the fence of the frame two back) plus the replay's event delivery and its
 * wait for the job thread, which is idle in the measured frames. Only the
 * steady drag is measured: every measured frame has a MOVE on every active
 * finger; the warm-up (partition, background prebinding), the grab frame and
 * the frames right after it (a ROI that no prebound part is binds on the job
 * thread then) are left out (GRAB_SETTLE). The grab
 * frame is reported on its own (grab_ms).
 *
 * Latency: for every drag frame, the number of frames until the shown
 * positions change (0 = the frame that consumed the MOVE shows it).
 *
 * The figure is textured as a scanned or painted model is (box-projected
 * coordinates, so its cube edges are UV seams, and a checker image): the
 * full frame pays for the texture, the split vertices and their normals.
 *
 * The floor ("bare"): the same textured mesh drawn alone by the same
 * renderer at the same size and camera (render_set_model, the app's own
 * upload path), no UI, no solve, no per-frame upload: one render_frame after
 * another, timed the same way. What the full frame costs above it is ours.
 */


#define FRAME_SIZES_MAX 8u
#define FRAME_RUNS_MAX 64u
#define FRAME_DEFAULT_MEASURED 120u
#define WARMUP_STEPS 60u    /* partition + prebinding of every part (one job per step) */
#define GRAB_SETTLE 20u     /* drag frames after a grab that are not measured (a bind job) */
/* Frames after a release before the next case: the released handles ease
 * back for TOUCH_EASE_SECONDS and are only then dropped (a re-bind), so the
 * next case starts with no handle left and binds once. */
#define RELEASE_GAP ((uint32_t)(TOUCH_EASE_SECONDS * 60.0 + 0.5) + 20u)
#define IDLE_SETTLE 10u     /* frames before measuring a case without fingers */
/* Frames the fingers stay down without moving after the drag: an iterative
 * solver's pose settles in them (settle_frames; issue 13 asks that
 * "warm-started iterations reach the converged pose within 10 frames of the
 * finger stopping"). */
#define HOLD_STEPS 60u
/* "Reached" (settle_frames): every vertex within this share of the mesh's
 * diagonal of the pose the hold ends on, which must itself be still (the
 * deform system stops solving once a solve moves no vertex more than the
 * solver's tolerance, 1e-6 of the ROI's diagonal). About a pixel of a model
 * 1000 pixels across, as bench deform's `converge`. Counting the frames
 * until nothing changed at all counted the solver's last sub-pixel
 * iterations too, which a visitor does not see (one finger at 20k: 48 frames
 * by that count, 22 by this one; 2026-12-20). A pose still moving at the end
 * of the hold is not settled by either. */
#define SETTLE_TOL 1e-3
#define DRAG_RADIUS 0.04f   /* circle each finger draws, in fractions of the view height */
#define DRAG_PERIOD 60.0    /* steps per circle */
#define PICK_RADIUS 0.1f    /* model units around a limb end (limbs are 0.1 wide) */
#define TARGET_VERTICES 20000u
#define TARGET_HANDLES 4u
#define TARGET_MEDIAN_MS 16.7
#define TARGET_FLOOR_RATIO 1.25 /* the full 4-finger frame over the bare mesh (issue 15) */
/* Issue 13, item 3: the grab frame at 20k vertices with one or four fingers,
 * and the frames after the fingers stop until the pose is still. */
#define TARGET_GRAB_MS 50.0
#define TARGET_SETTLE_FRAMES 10.0
#define BARE_WARMUP 10u
#define CHECKER_SIZE 256u
#define CHECKER_TILE 32u
#define UV_TILES_PER_UNIT 4.0f

#define CASES 6u /* volume off/on × 0, 1, 4 fingers */
static const uint32_t case_handles[3] = {0, 1, 4};
/* Which limb each finger takes: the one-finger case uses the first. */
static const int finger_limb[4] = {MESH_FIGURE_ARM_POS_X, MESH_FIGURE_ARM_NEG_X, MESH_FIGURE_LEG_POS_X,
                                   MESH_FIGURE_LEG_NEG_X};

typedef struct touch_point {
    float x, y;      /* [0,1]², from the top-left */
    uint32_t vertex; /* the vertex the ray hits (what the app grabs) */
} touch_point_t;

/* The steps of one case in the script. */
typedef struct case_window {
    uint32_t handles;
    bool volume;
    uint64_t down;                  /* grab step (handles > 0) */
    uint64_t move_first, move_last; /* steps with a MOVE on every finger */
    uint64_t meas_first, meas_last; /* measured steps */
    uint64_t hold_last;             /* the fingers rest, down, until this step; then they lift */
} case_window_t;

/* What the frame hook records during one app run. */
typedef struct run_ctx {
    const case_window_t *win;
    const touch_point_t *touch; /* the fingers */
    const float *rest;          /* rest positions */
    uint64_t steps;
    double *interval_ms; /* per step */
    double *cpu_ms;      /* per step: CPU time of every thread of the process (lavapipe's too) */
    float *prev;         /* positions of the previous frame */
    size_t bytes;
    double t_exit, cpu_exit;
    uint64_t pending[CASES]; /* earliest drag step not shown yet, UINT64_MAX = none */
    uint32_t latency[CASES];
    bool unshown[CASES];     /* a drag never showed before the case ended */
    bool moved[CASES][4];    /* the finger's vertex left its rest position: it was grabbed */
    /* Per hold step (index step − move_last): the largest move of a vertex
     * from the step before, 0 where nothing changed. */
    double hold_move[CASES][HOLD_STEPS + 1];
} run_ctx_t;

/* Results of one case over all runs. */
typedef struct case_result {
    double *frames; /* runs × measured, pooled */
    uint32_t frame_count;
    double run_median[FRAME_RUNS_MAX];
    double run_cpu_median[FRAME_RUNS_MAX];
    double grab_ms[FRAME_RUNS_MAX];
    double grab_cpu_ms[FRAME_RUNS_MAX];   /* CPU of every thread in the grab frame */
    double settle_frames[FRAME_RUNS_MAX]; /* frames after the last move until the pose is still */
    uint32_t latency;
    bool unshown;
    double p99;     /* bare: the pooled p99, kept for the JSON */
} case_result_t;

#define PIECE_COUNT 6 /* PIECES, below */
typedef struct piece_runs {
    double ms[PIECE_COUNT][FRAME_RUNS_MAX];  /* per run: median wall ms per frame */
    double cpu[PIECE_COUNT][FRAME_RUNS_MAX]; /* per run: median CPU ms per frame */
} piece_runs_t;

typedef struct size_result {
    uint32_t requested, vertices;
    uint32_t roi_vertices[3], roi_count[3]; /* per case_handles entry */
    case_result_t cases[CASES];
    case_result_t bare;                     /* the mesh alone (the floor) */
    piece_runs_t pieces;                    /* the floor and the renderer's share of the full frame */
    double peak_rss_mb;                     /* the process's peak resident memory once this size ran */
} size_result_t;

/* The process's peak resident set (getrusage: kilobytes on Linux), MiB. */
static double peak_rss_mb(void)
{
    struct rusage ru;
    return getrusage(RUSAGE_SELF, &ru) == 0 ? (double)ru.ru_maxrss / 1024.0 : NAN;
}

static double cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* max_i |b_i − a_i| over n points. */
static double largest_move(const float *a, const float *b, uint32_t n)
{
    double m2 = 0.0;
    for (size_t i = 0; i < 3 * (size_t)n; i += 3) {
        double x = (double)b[i] - a[i], y = (double)b[i + 1] - a[i + 1], z = (double)b[i + 2] - a[i + 2];
        double d2 = x * x + y * y + z * z;
        m2 = d2 > m2 ? d2 : m2;
    }
    return sqrt(m2);
}

/* settle_frames of one run: the first hold step from which the shown pose
 * stays within `tol` of the pose the hold ends on, in steps after the last
 * move. The distance of step f from the last is bounded by the sum of the
 * moves after it (triangle inequality), so a pose counted as reached is
 * within tol of the end for sure. The frame just after the last move may
 * still show it (latency), so a pose still from there on counts as 0, as
 * before. INFINITY when the pose still changed in the hold's last step: the
 * pose it settles to is not known. With tol = 0 this is the frame of the
 * last change. */
static double settle_steps(const double *move, double tol)
{
    if (move[HOLD_STEPS] > 0)
        return INFINITY;
    double tail = 0.0;
    uint32_t f = HOLD_STEPS;
    while (f > 1 && tail + move[f] <= tol)
        tail += move[f--];
    return f == 1 ? 0.0 : (double)f;
}

static int frame_hook(void *user, uint64_t frame, const float *positions, uint32_t nv, const float model[16])
{
    (void)model;
    double t_in = mt_now(), cpu_in = cpu_now();
    run_ctx_t *c = user;
    if (frame < c->steps) {
        c->interval_ms[frame] = frame ? 1e3 * (t_in - c->t_exit) : 0.0;
        c->cpu_ms[frame] = frame ? 1e3 * (cpu_in - c->cpu_exit) : 0.0;
        bool changed = frame && memcmp(c->prev, positions, c->bytes) != 0;
        for (uint32_t k = 0; k < CASES && changed; k++) {
            const case_window_t *w = &c->win[k];
            if (w->handles && frame > w->move_last && frame <= w->hold_last)
                c->hold_move[k][frame - w->move_last] = largest_move(c->prev, positions, nv);
        }
        memcpy(c->prev, positions, c->bytes);
        for (uint32_t k = 0; k < CASES; k++) {
            const case_window_t *w = &c->win[k];
            if (!w->handles || frame < w->move_first || frame > w->move_last + 1)
                continue;
            if (frame <= w->move_last && c->pending[k] == UINT64_MAX)
                c->pending[k] = frame;
            for (uint32_t f = 0; f < w->handles; f++)
                c->moved[k][f] = c->moved[k][f] ||
                                 memcmp(positions + 3 * c->touch[f].vertex, c->rest + 3 * c->touch[f].vertex,
                                        3 * sizeof(float)) != 0;
            if (changed && c->pending[k] != UINT64_MAX) {
                uint32_t lat = (uint32_t)(frame - c->pending[k]);
                if (lat > c->latency[k])
                    c->latency[k] = lat;
                c->pending[k] = UINT64_MAX;
            }
            if (frame == w->move_last + 1 && c->pending[k] != UINT64_MAX)
                c->unshown[k] = true;
        }
    }
    c->cpu_exit = cpu_now();
    c->t_exit = mt_now();
    return 0;
}

/* The figure textured (see the top of the file): coordinates per vertex and
 * projection axis (the axis its face's normal is closest to), so faces on
 * one side share them and the figure's cube edges are seams; a checker on
 * one material. */
static int texture_figure(mesh_t *m)
{
    mesh_appearance_t *a = &m->look;
    uint32_t nv = m->vertex_count, nf = m->face_count;
    a->uv = malloc(sizeof(float) * 2 * 3 * (size_t)nv);
    a->face_uv = malloc(sizeof(uint32_t) * 3 * (size_t)nf);
    a->materials = malloc(sizeof *a->materials);
    a->images = calloc(1, sizeof *a->images);
    uint8_t *px = malloc((size_t)CHECKER_SIZE * CHECKER_SIZE * 4);
    if (!a->uv || !a->face_uv || !a->materials || !a->images || !px) {
        free(px);
        mesh_appearance_free(a);
        return MT_ERR_NOMEM;
    }
    a->uv_count = 3 * nv;
    for (uint32_t v = 0; v < nv; v++) {
        const float *p = m->positions + 3 * (size_t)v;
        float *uv = a->uv + 6 * (size_t)v;
        uv[0] = p[2] * UV_TILES_PER_UNIT, uv[1] = -p[1] * UV_TILES_PER_UNIT; /* x faces: (z, y) */
        uv[2] = p[0] * UV_TILES_PER_UNIT, uv[3] = p[2] * UV_TILES_PER_UNIT;  /* y faces: (x, z) */
        uv[4] = p[0] * UV_TILES_PER_UNIT, uv[5] = -p[1] * UV_TILES_PER_UNIT; /* z faces: (x, y) */
    }
    for (uint32_t f = 0; f < nf; f++) {
        const uint32_t *t = m->faces + 3 * (size_t)f;
        const float *p0 = m->positions + 3 * (size_t)t[0], *p1 = m->positions + 3 * (size_t)t[1],
                    *p2 = m->positions + 3 * (size_t)t[2];
        float e1[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
        float e2[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
        float n[3] = {fabsf(e1[1] * e2[2] - e1[2] * e2[1]), fabsf(e1[2] * e2[0] - e1[0] * e2[2]),
                      fabsf(e1[0] * e2[1] - e1[1] * e2[0])};
        uint32_t axis = n[0] >= n[1] && n[0] >= n[2] ? 0 : n[1] >= n[2] ? 1 : 2;
        for (int c = 0; c < 3; c++)
            a->face_uv[3 * (size_t)f + c] = 3 * t[c] + axis;
    }
    for (uint32_t y = 0; y < CHECKER_SIZE; y++)
        for (uint32_t x = 0; x < CHECKER_SIZE; x++) {
            uint8_t *q = px + 4 * ((size_t)y * CHECKER_SIZE + x);
            bool dark = ((x / CHECKER_TILE) + (y / CHECKER_TILE)) & 1;
            q[0] = dark ? 120 : 235, q[1] = dark ? 70 : 210, q[2] = dark ? 40 : 170, q[3] = 255;
        }
    a->images[0] = (mesh_image_t){.width = CHECKER_SIZE, .height = CHECKER_SIZE, .rgba = px};
    snprintf(a->images[0].name, sizeof a->images[0].name, "checker");
    a->image_count = 1;
    a->materials[0] = mesh_material_default();
    a->materials[0].image = 0;
    snprintf(a->materials[0].name, sizeof a->materials[0].name, "checker");
    a->material_count = 1;
    return 0;
}

/* The app's camera (systems/scene.c, render system): the default view,
 * framed above the control bar. */
static void app_camera(const mesh_t *m, uint32_t width, uint32_t height, render_view_t *view)
{
    float bmin[3], bmax[3];
    mesh_bbox(m->positions, m->vertex_count, bmin, bmax);
    render_view_default(view, bmin, bmax, width, height);
    ui_layout_t layout;
    ui_layout_compute(&layout, width, height);
    if (layout.bar.h > 0.0f)
        render_view_inset(view, height, 0.0f, (float)height - layout.bar.y);
}

/* The floor and what the renderer's part of the full frame adds to it, on
 * one renderer in interleaved blocks (so the machine's load falls on every
 * piece alike): the mesh alone, then with one piece of the full frame each,
 * then with all of them. The first frames of a block are not counted (two
 * frames in flight: a block's first frames still finish the previous one's). */
enum {
    PIECE_BARE,        /* the floor */
    PIECE_BAR,         /* + the control bar, as the app draws it (the cached layer) */
    PIECE_BAR_DRAWN,   /* + the control bar drawn every frame (before the cache) */
    PIECE_TINT,        /* + the ROI highlight over the moving vertices */
    PIECE_MOVE,        /* + those vertices moved every frame (normals, upload) */
    PIECE_ALL,         /* + bar (cached), tint and moves */
    PIECES
};
static const char *const piece_name[PIECES] = {
    "bare", "bar", "bar_every_frame", "tint", "moving_vertices", "all",
};
static const char *const piece_label[PIECES] = {
    "the mesh alone (the floor)",
    "+ control bar (cached layer, as the app draws it)",
    "+ control bar drawn every frame (no cache)",
    "+ ROI highlight (tint) on the moving vertices",
    "+ moving vertices (positions, normals, upload)",
    "+ bar, tint and moving vertices together",
};
#define PIECE_BLOCK 12u /* frames per block */
#define PIECE_SKIP 4u   /* not counted at the start of a block */

_Static_assert(PIECES == PIECE_COUNT, "piece_runs_t holds every piece");

/* The vertices the fingers move (the limbs: |x| > 0.25 or below the torso)
 * and the state of the bar (Animation on, the status line a drag shows). */
static int bare_run(const mesh_t *m, uint32_t width, uint32_t height, uint32_t frames, uint32_t run,
                    double *bare_frames, piece_runs_t *out, mt_diag_t *d)
{
    render_t *r = NULL;
    mesh_topology_t t = {0};
    ui_draw_t dl = {0};
    uint32_t nv = m->vertex_count;
    float *pos = malloc(sizeof(float) * 3 * nv), *tint = malloc(sizeof(float) * 4 * nv);
    uint8_t *moves = malloc(nv);
    double *ms[PIECES] = {0}, *cpu[PIECES] = {0};
    for (int k = 0; k < PIECES; k++) {
        ms[k] = malloc(sizeof(double) * (frames + PIECE_BLOCK));
        cpu[k] = malloc(sizeof(double) * (frames + PIECE_BLOCK));
    }
    int err = pos && tint && moves && ui_draw_init(&dl, 0) == 0 ? 0 : MT_ERR_NOMEM;
    for (int k = 0; k < PIECES && !err; k++)
        err = ms[k] && cpu[k] ? 0 : MT_ERR_NOMEM;
    if (err)
        mt_diag_set(d, err, "out of memory");
    if (!err)
        err = render_create(&(render_desc_t){.width = width, .height = height, .headless = true}, &r, d);
    if (!err && (err = mesh_topology_build(m, &t)) != 0)
        mt_diag_set(d, err, "topology: %s", mt_strerror(err));
    if (!err)
        err = render_set_model(r, m, &t, m->positions, d);
    ui_font_atlas_t fa = ui_font_atlas();
    if (!err)
        err = render_set_overlay_atlas(r, fa.alpha, fa.width, fa.height, d);
    render_view_t view;
    app_camera(m, width, height, &view);
    if (!err) {
        ui_layout_t layout;
        ui_layout_compute(&layout, width, height);
        ui_controls_state_t st = {.parts_k = PARTITION_K_DEFAULT,
                                  .status = "Animation: touch the model and drag. Double tap the model for the widget."};
        for (int c = 0; c < UI_CONTROL_COUNT; c++)
            st.enabled[c] = c != UI_CONTROL_PLAY && c != UI_CONTROL_EXPORT && c != UI_CONTROL_NEXT;
        st.on[UI_CONTROL_ANIMATION] = true;
        ui_controls_draw(&dl, &layout, &st);
        for (uint32_t i = 0; i < nv; i++) {
            const float *p = m->positions + 3 * (size_t)i;
            moves[i] = fabsf(p[0]) > 0.25f || p[1] < -0.15f;
            float *q = tint + 4 * (size_t)i;
            q[0] = 1.0f, q[1] = 0.62f, q[2] = 0.22f, q[3] = moves[i] ? 0.45f : 0.0f;
        }
        memcpy(pos, m->positions, sizeof(float) * 3 * nv);
    }
    uint32_t got[PIECES] = {0};
    for (uint32_t b = 0; !err && got[PIECES - 1] < frames; b++) {
        int k = (int)(b % PIECES);
        bool bar = k == PIECE_BAR || k == PIECE_BAR_DRAWN || k == PIECE_ALL;
        bool tinted = k == PIECE_TINT || k == PIECE_ALL, move = k == PIECE_MOVE || k == PIECE_ALL;
        if (k == PIECE_BAR_DRAWN)
            render_set_overlay(r, dl.v, dl.count);
        else
            render_set_overlay_split(r, dl.v, bar ? dl.count : 0, 0);
        render_set_tint(r, tinted ? tint : NULL);
        for (uint32_t f = 0; f < PIECE_BLOCK && !err; f++) {
            double t0 = mt_now(), c0 = cpu_now();
            if (move) {
                /* As a drag moves them: a little every frame. */
                float dx = 1e-3f * sinf(0.3f * (float)(b * PIECE_BLOCK + f));
                for (uint32_t i = 0; i < nv; i++)
                    if (moves[i])
                        pos[3 * (size_t)i] = m->positions[3 * (size_t)i] + dx;
                render_update_positions(r, pos);
            } else if (f == 0) {
                render_update_positions(r, m->positions);
            }
            if ((err = render_frame(r, &view)) != 0)
                mt_diag_set(d, err, "a bare frame failed");
            if (f >= PIECE_SKIP && got[k] < frames && b >= PIECES) { /* the first round warms up */
                ms[k][got[k]] = 1e3 * (mt_now() - t0);
                cpu[k][got[k]] = 1e3 * (cpu_now() - c0);
                got[k]++;
            }
        }
    }
    if (!err) {
        memcpy(bare_frames, ms[PIECE_BARE], sizeof(double) * frames);
        for (int k = 0; k < PIECES; k++) {
            out->ms[k][run] = cli_median(ms[k], frames);
            out->cpu[k][run] = cli_median(cpu[k], frames);
        }
    }
    for (int k = 0; k < PIECES; k++) {
        free(ms[k]);
        free(cpu[k]);
    }
    ui_draw_free(&dl);
    free(pos);
    free(tint);
    free(moves);
    mesh_topology_free(&t);
    render_destroy(&r);
    return err;
}

/* Projects model point p (identity model matrix) to touch coordinates. */
static bool project(const render_view_t *v, const float p[3], float *sx, float *sy)
{
    mat4_t pv = m4_mul(v->proj, v->view);
    float c[4];
    for (int k = 0; k < 4; k++)
        c[k] = pv.m[k] * p[0] + pv.m[4 + k] * p[1] + pv.m[8 + k] * p[2] + pv.m[12 + k];
    if (!(c[3] > 0.0f))
        return false;
    *sx = 0.5f * (c[0] / c[3] + 1.0f);
    *sy = 0.5f * (c[1] / c[3] + 1.0f);
    return *sx > 0.02f && *sx < 0.98f && *sy > 0.02f && *sy < 0.98f;
}

typedef struct candidate {
    float d2;
    uint32_t v;
} candidate_t;

static int cmp_candidate(const void *a, const void *b)
{
    const candidate_t *x = a, *y = b;
    return x->d2 < y->d2 ? -1 : x->d2 > y->d2 ? 1 : (x->v > y->v) - (x->v < y->v);
}

/* The touch point for a limb: the vertex nearest its end that the camera
 * sees (the ray through its projection hits the model at that vertex). */
static int pick_touch(const mesh_t *m, const bvh_t *bvh, const render_view_t *view, uint32_t width,
                      uint32_t height, uint32_t tip, touch_point_t *out)
{
    const float *tp = m->positions + 3 * tip;
    candidate_t *cand = malloc(sizeof *cand * m->vertex_count);
    if (!cand)
        return MT_ERR_NOMEM;
    uint32_t n = 0;
    for (uint32_t i = 0; i < m->vertex_count; i++) {
        const float *p = m->positions + 3 * i;
        float dx = p[0] - tp[0], dy = p[1] - tp[1], dz = p[2] - tp[2];
        float d2 = dx * dx + dy * dy + dz * dz;
        if (d2 <= PICK_RADIUS * PICK_RADIUS)
            cand[n++] = (candidate_t){d2, i};
    }
    qsort(cand, n, sizeof *cand, cmp_candidate);
    float eps = 1e-3f * (float)mesh_bbox_diagonal(m->positions, m->vertex_count);
    int err = MT_ERR_EMPTY;
    for (uint32_t k = 0; k < n && err; k++) {
        const float *p = m->positions + 3 * cand[k].v;
        float sx, sy;
        if (!project(view, p, &sx, &sy))
            continue;
        /* The point itself must be visible (the hit is the vertex, not
         * something in front of it), and so must its surroundings a few
         * pixels away (not on a silhouette, where a rounded coordinate
         * would miss). */
        static const float ring[5][2] = {{0, 0}, {1.5f, 0}, {-1.5f, 0}, {0, 1.5f}, {0, -1.5f}};
        bool ok = true;
        uint32_t grabbed = 0;
        for (int j = 0; j < 5 && ok; j++) {
            pick_ray_t ray;
            bvh_hit_t hit;
            float tx = sx + ring[j][0] / (float)width, ty = sy + ring[j][1] / (float)height;
            ok = pick_ray_from_touch(&view->view, &view->proj, tx, ty, &ray) == 0;
            float o[3] = {ray.origin.x, ray.origin.y, ray.origin.z}, d[3] = {ray.dir.x, ray.dir.y, ray.dir.z};
            ok = ok && bvh_raycast(bvh, m->positions, o, d, INFINITY, &hit);
            if (!ok)
                break;
            float h[3] = {o[0] + hit.t * d[0], o[1] + hit.t * d[1], o[2] + hit.t * d[2]};
            float e = sqrtf((h[0] - p[0]) * (h[0] - p[0]) + (h[1] - p[1]) * (h[1] - p[1]) +
                            (h[2] - p[2]) * (h[2] - p[2]));
            ok = e <= (j ? PICK_RADIUS : eps);
            if (j == 0)
                grabbed = hit.vertex;
        }
        if (!ok)
            continue;
        *out = (touch_point_t){sx, sy, grabbed};
        err = 0;
    }
    free(cand);
    return err;
}

/* Touch points of the four fingers, and the ROIs the app will build for 1
 * and 4 of them (same partition, k and handle radius as the app). */
static int prepare_size(const mesh_t *m, const uint32_t tips[MESH_FIGURE_LIMBS], uint32_t width, uint32_t height,
                        touch_point_t touch[4], size_result_t *sr, mt_diag_t *d)
{
    int err;
    render_view_t view;
    app_camera(m, width, height, &view);
    bvh_t *bvh = NULL;
    if ((err = bvh_build(m->positions, m->vertex_count, m->faces, m->face_count, &bvh, d)))
        return err;
    for (int f = 0; f < 4 && !err; f++)
        if ((err = pick_touch(m, bvh, &view, width, height, tips[finger_limb[f]], &touch[f])))
            mt_diag_set(d, err, "no visible point near the end of limb %d of the %u-vertex figure at %ux%u (try a "
                        "larger --size)", finger_limb[f], m->vertex_count, width, height);
    bvh_destroy(&bvh);
    if (err)
        return err;

    mesh_topology_t t = {0};
    segmentation_t seg = {0};
    if ((err = mesh_topology_build(m, &t)))
        return mt_diag_set(d, err, "topology: %s", mt_strerror(err));
    /* The parts the app grabs with (systems/parts.c), at its default level. */
    if ((err = segment_mesh(m, &t, &(segment_desc_t){.method = SEGMENT_GRAB_METHOD}, &seg, d))) {
        mesh_topology_free(&t);
        return err;
    }
    const partition_result_t *parts = segment_result(&seg, PARTITION_K_AUTO);
    for (uint32_t hi = 1; hi < 3 && !err; hi++) {
        roi_handle_t h[4];
        for (uint32_t f = 0; f < case_handles[hi]; f++)
            h[f] = (roi_handle_t){.vertex = t.weld[touch[f].vertex]};
        roi_set_t rs = {0};
        roi_desc_t rd = {.topology = &t, .positions = m->positions, .parts = parts, .handles = h,
                         .handle_count = case_handles[hi]};
        if ((err = roi_set_build(&rd, &rs, d)))
            break;
        sr->roi_count[hi] = rs.count;
        for (uint32_t r = 0; r < rs.count; r++)
            sr->roi_vertices[hi] += rs.rois[r].vertex_count;
        roi_set_free(&rs);
    }
    segmentation_free(&seg);
    mesh_topology_free(&t);
    return err;
}

/* Appends one command at `step` (60 Hz; just before the step's time, so it
 * is delivered at that step and not at the one before). */
static replay_cmd_t *push(replay_script_t *s, uint64_t step, replay_kind_t kind)
{
    replay_cmd_t *c = &s->cmds[s->count++];
    *c = (replay_cmd_t){.time_ms = step ? (double)step * 1000.0 / 60.0 - 0.25 : 0.0, .kind = kind};
    return c;
}

static float clamp01(float v) { return v < 0.0f ? 0.0f : v > 1.0f ? 1.0f : v; }

/* The script of one run: animation on, warm-up, then for volume off and on:
 * no finger, one finger, four fingers, each dragging in circles. */
static int build_script(const touch_point_t touch[4], uint32_t width, uint32_t height, uint32_t measured,
                        replay_script_t *s, case_window_t win[CASES])
{
    size_t cap = 16 + 2 * 5 * (size_t)(GRAB_SETTLE + measured + 4);
    memset(s, 0, sizeof *s);
    s->cmds = calloc(cap, sizeof *s->cmds);
    if (!s->cmds)
        return MT_ERR_NOMEM;
    replay_cmd_t *c = push(s, 0, REPLAY_UI);
    c->name = "animation", c->value_kind = REPLAY_VALUE_ON;
    uint64_t step = WARMUP_STEPS;
    float rx = DRAG_RADIUS * (float)height / (float)width, ry = DRAG_RADIUS;
    for (uint32_t k = 0; k < CASES; k++) {
        case_window_t *w = &win[k];
        *w = (case_window_t){.handles = case_handles[k % 3], .volume = k >= 3};
        if (k == 3) {
            c = push(s, step, REPLAY_UI);
            c->name = "volume", c->value_kind = REPLAY_VALUE_ON;
            step += IDLE_SETTLE;
        }
        if (!w->handles) {
            w->meas_first = step + IDLE_SETTLE;
            w->meas_last = w->meas_first + measured - 1;
            step = w->meas_last + 1;
            continue;
        }
        w->down = step;
        for (uint32_t f = 0; f < w->handles; f++) {
            c = push(s, step, REPLAY_DOWN);
            c->slot = f, c->x = touch[f].x, c->y = touch[f].y;
        }
        w->move_first = step + 1;
        w->meas_first = w->move_first + GRAB_SETTLE;
        w->meas_last = w->meas_first + measured - 1;
        w->move_last = w->meas_last;
        for (uint64_t st = w->move_first; st <= w->move_last; st++) {
            double a = 2.0 * 3.14159265358979 * (double)(st - w->down) / DRAG_PERIOD;
            for (uint32_t f = 0; f < w->handles; f++) {
                c = push(s, st, REPLAY_MOVE);
                /* Starts at the touch point and circles, so every frame moves. */
                c->slot = f;
                c->x = clamp01(touch[f].x + rx * (float)(cos(a) - 1.0));
                c->y = clamp01(touch[f].y + ry * (float)sin(a));
            }
        }
        w->hold_last = w->move_last + HOLD_STEPS;
        for (uint32_t f = 0; f < w->handles; f++) {
            c = push(s, w->hold_last + 1, REPLAY_UP);
            c->slot = f;
        }
        step = w->hold_last + 1 + RELEASE_GAP;
    }
    push(s, step, REPLAY_WAIT);
    return 0;
}

/* --save DIR: the figure and the script of this size, so that
 * `morphtable DIR/figure-N.obj --headless --size WxH --replay DIR/frame-N.replay`
 * replays (and a profiler can watch) what was measured: the geometry and
 * the touches (the saved OBJ has no texture; the benchmark's figure does). */
static int save_inputs(const char *dir, const size_result_t *sr, const mesh_t *m, const replay_script_t *script)
{
    char path[4200];
    mt_diag_t d = {{0}};
    snprintf(path, sizeof path, "%s/figure-%u.obj", dir, sr->requested);
    int err = mesh_save_obj(path, m, &d);
    if (!err) {
        snprintf(path, sizeof path, "%s/frame-%u.replay", dir, sr->requested);
        err = replay_write(path, script->cmds, script->count, &d);
    }
    return err ? cli_fail(MT_EXIT_INPUT, "bench frame: --save: %s", d.msg) : MT_EXIT_OK;
}

static int run_size(size_result_t *sr, uint32_t width, uint32_t height, uint32_t runs, uint32_t measured,
                    const char *save_dir, bool tty)
{
    mt_diag_t d = {{0}};
    mesh_t m = {0};
    uint32_t tips[MESH_FIGURE_LIMBS];
    int err = mesh_generate_figure(sr->requested, &m, tips);
    if (!err)
        err = texture_figure(&m);
    if (err)
        return cli_fail(MT_EXIT_INPUT, "bench frame: cannot generate a %u-vertex figure: %s", sr->requested,
                        mt_strerror(err));
    sr->vertices = m.vertex_count;
    touch_point_t touch[4];
    if (tty)
        fprintf(stderr, "\rbench frame: %u vertices: partition and touch points\033[K", m.vertex_count);
    if ((err = prepare_size(&m, tips, width, height, touch, sr, &d))) {
        mesh_free(&m);
        return cli_fail(MT_EXIT_INPUT, "bench frame: %s", d.msg);
    }
    if (sr->roi_count[2] != 4)
        fprintf(stderr, "morphtable: bench frame: %u vertices: the four fingers make %u ROIs, not 4\n",
                m.vertex_count, sr->roi_count[2]);
    replay_script_t script;
    case_window_t win[CASES];
    run_ctx_t ctx = {.win = win, .touch = touch, .rest = m.positions, .bytes = sizeof(float) * 3 * m.vertex_count};
    double diagonal = mesh_bbox_diagonal(m.positions, m.vertex_count);
    if ((err = build_script(touch, width, height, measured, &script, win)))
        goto fail_nomem;
    if (save_dir && save_inputs(save_dir, sr, &m, &script)) {
        replay_script_free(&script);
        mesh_free(&m);
        return MT_EXIT_INPUT;
    }
    ctx.steps = win[CASES - 1].hold_last + RELEASE_GAP + 8;
    ctx.interval_ms = malloc(sizeof(double) * ctx.steps);
    ctx.cpu_ms = malloc(sizeof(double) * ctx.steps);
    ctx.prev = malloc(ctx.bytes);
    for (uint32_t k = 0; k < CASES; k++)
        sr->cases[k].frames = malloc(sizeof(double) * runs * measured);
    sr->bare.frames = malloc(sizeof(double) * runs * measured);
    bool ok = ctx.interval_ms && ctx.cpu_ms && ctx.prev && sr->bare.frames;
    for (uint32_t k = 0; k < CASES; k++)
        ok = ok && sr->cases[k].frames;
    if (!ok)
        goto fail_nomem;
    int status = MT_EXIT_OK;
    for (uint32_t r = 0; r < runs && status == MT_EXIT_OK; r++) {
        if (tty)
            fprintf(stderr, "\rbench frame: %u vertices: run %u/%u\033[K", m.vertex_count, r + 1, runs);
        mesh_t copy = {0};
        if (mesh_copy(&copy, &m))
            goto fail_nomem;
        for (uint32_t k = 0; k < CASES; k++)
            ctx.pending[k] = UINT64_MAX, ctx.latency[k] = 0, ctx.unshown[k] = false;
        memset(ctx.hold_move, 0, sizeof ctx.hold_move);
        memset(ctx.moved, 0, sizeof ctx.moved);
        for (uint64_t i = 0; i < ctx.steps; i++)
            ctx.interval_ms[i] = NAN;
        app_replay_stats_t stats = {0};
        app_options_t o = {.headless = true, .capture_dir = ".", .width = width, .height = height,
                           .script = &script, .model_mesh = &copy, .on_frame = frame_hook, .hook_user = &ctx,
                           .stats = &stats, .quiet = true};
        status = app_run(&o);
        mesh_free(&copy);
        if (status != MT_EXIT_OK)
            break;
        uint32_t lat_all = 0;
        for (uint32_t k = 0; k < CASES; k++) {
            case_result_t *cr = &sr->cases[k];
            const case_window_t *w = &win[k];
            double *dst = cr->frames + cr->frame_count;
            for (uint64_t st = w->meas_first; st <= w->meas_last; st++)
                dst[st - w->meas_first] = ctx.interval_ms[st];
            double *tmp = malloc(sizeof(double) * measured);
            if (!tmp)
                goto fail_nomem;
            memcpy(tmp, dst, sizeof(double) * measured);
            cr->run_median[r] = cli_median(tmp, measured);
            for (uint64_t st = w->meas_first; st <= w->meas_last; st++)
                tmp[st - w->meas_first] = ctx.cpu_ms[st];
            cr->run_cpu_median[r] = cli_median(tmp, measured);
            free(tmp);
            cr->frame_count += measured;
            cr->grab_ms[r] = w->handles ? ctx.interval_ms[w->down] : NAN;
            cr->grab_cpu_ms[r] = w->handles ? ctx.cpu_ms[w->down] : NAN;
            cr->settle_frames[r] = w->handles ? settle_steps(ctx.hold_move[k], SETTLE_TOL * diagonal) : NAN;
            if (ctx.latency[k] > cr->latency)
                cr->latency = ctx.latency[k];
            cr->unshown = cr->unshown || ctx.unshown[k];
            if (ctx.latency[k] > lat_all)
                lat_all = ctx.latency[k];
        }
        bool grabbed = true;
        for (uint32_t k = 0; k < CASES; k++)
            for (uint32_t f = 0; f < win[k].handles; f++)
                grabbed = grabbed && ctx.moved[k][f];
        if (!isfinite(ctx.interval_ms[win[CASES - 1].meas_last]))
            status = cli_fail(MT_EXIT_INPUT, "bench frame: the replay stopped after %llu frames",
                              (unsigned long long)stats.frames);
        else if (!grabbed)
            status = cli_fail(MT_EXIT_INPUT, "bench frame: %u vertices: a finger did not move its vertex: it "
                              "missed the model (does the bench's camera still match the app's?)", m.vertex_count);
        else if (stats.latency_max_frames > lat_all)
            fprintf(stderr, "morphtable: bench frame: the app counted a latency of %u frames, the frames showed %u\n",
                    stats.latency_max_frames, lat_all);
        if (status != MT_EXIT_OK)
            break;
        /* The floor, right after the app in the same run: the same machine load. */
        case_result_t *b = &sr->bare;
        double *dst = b->frames + b->frame_count;
        if (bare_run(&m, width, height, measured, r, dst, &sr->pieces, &d)) {
            status = cli_fail(MT_EXIT_INPUT, "bench frame: the bare mesh: %s", d.msg);
            break;
        }
        b->run_median[r] = sr->pieces.ms[PIECE_BARE][r];
        b->run_cpu_median[r] = sr->pieces.cpu[PIECE_BARE][r];
        b->frame_count += measured;
    }
    sr->peak_rss_mb = peak_rss_mb();
    replay_script_free(&script);
    free(ctx.interval_ms);
    free(ctx.cpu_ms);
    free(ctx.prev);
    mesh_free(&m);
    return status;
fail_nomem:
    replay_script_free(&script);
    free(ctx.interval_ms);
    free(ctx.cpu_ms);
    free(ctx.prev);
    mesh_free(&m);
    return cli_fail(MT_EXIT_INPUT, "bench frame: out of memory");
}

/* A key's value, or null when it was not measured. */
static void key_bool(json_writer_t *w, const char *key, bool have, bool v)
{
    json_key(w, key);
    if (have)
        json_bool(w, v);
    else
        json_null(w);
}

static void key_double(json_writer_t *w, const char *key, bool have, double v)
{
    json_key(w, key);
    if (have)
        json_double(w, v);
    else
        json_null(w);
}

/* p99 of the pooled frames (sorts them), as app_replay's report defines it. */
static double pooled_p99(case_result_t *cr)
{
    if (!cr->frame_count)
        return 0.0;
    cli_median(cr->frames, cr->frame_count); /* sorts */
    return cr->frames[(uint32_t)floor(0.99 * (cr->frame_count - 1))];
}

static bool parse_sizes(const char *s, uint32_t *sizes, uint32_t *n)
{
    char buf[256];
    if (!s || strlen(s) >= sizeof buf)
        return false;
    snprintf(buf, sizeof buf, "%s", s);
    *n = 0;
    for (char *save = NULL, *tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        if (*n == FRAME_SIZES_MAX ||
            !cli_parse_u32(tok, MESH_FIGURE_MIN_VERTICES, MESH_FIGURE_MAX_VERTICES, &sizes[*n]))
            return false;
        (*n)++;
    }
    return *n > 0;
}

/* The device the app will pick (same selection: MORPHTABLE_DEVICE or the best one). */
static void device_name(char *out, size_t len)
{
    render_t *r = NULL;
    snprintf(out, len, "unknown");
    if (render_create(&(render_desc_t){.width = 16, .height = 16, .headless = true}, &r, NULL) == 0)
        snprintf(out, len, "%s", render_device_name(r));
    render_destroy(&r);
}

int bench_frame(int argc, char **argv)
{
    bool json = false;
    uint32_t runs = 3, width = 1280, height = 800, measured = FRAME_DEFAULT_MEASURED;
    uint32_t sizes[FRAME_SIZES_MAX] = {5000, 20000, 50000}, n_sizes = 3;
    const char *save_dir = NULL;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "frame"))
            continue;
        if (!strcmp(argv[i], "--json"))
            json = true;
        else if (!strcmp(argv[i], "--runs") && i + 1 < argc) {
            if (!cli_parse_u32(argv[++i], 1, FRAME_RUNS_MAX, &runs))
                return cli_fail(MT_EXIT_USAGE, "bench frame: --runs '%s': expected 1..%u", argv[i], FRAME_RUNS_MAX);
        } else if (!strcmp(argv[i], "--size") && i + 1 < argc) {
            if (!cli_parse_size(argv[++i], &width, &height))
                return cli_fail(MT_EXIT_USAGE, "bench frame: --size '%s': expected WxH, e.g. 1280x800", argv[i]);
        } else if (!strcmp(argv[i], "--sizes") && i + 1 < argc) {
            if (!parse_sizes(argv[++i], sizes, &n_sizes))
                return cli_fail(MT_EXIT_USAGE, "bench frame: --sizes '%s': expected up to %u vertex counts %u..%u, "
                                "comma-separated", argv[i], FRAME_SIZES_MAX, MESH_FIGURE_MIN_VERTICES,
                                MESH_FIGURE_MAX_VERTICES);
        } else if (!strcmp(argv[i], "--frames") && i + 1 < argc) {
            if (!cli_parse_u32(argv[++i], 1, 10000, &measured))
                return cli_fail(MT_EXIT_USAGE, "bench frame: --frames '%s': expected 1..10000", argv[i]);
        } else if (!strcmp(argv[i], "--save") && i + 1 < argc) {
            save_dir = argv[++i];
        } else
            return cli_fail(MT_EXIT_USAGE, "bench frame: unknown option '%s' (--json, --runs N, --size WxH, "
                            "--sizes N,N,.., --frames N, --save DIR)", argv[i]);
    }
    bool tty = isatty(STDERR_FILENO);
    char device[256];
    device_name(device, sizeof device);
    size_result_t *res = calloc(n_sizes, sizeof *res);
    if (!res)
        return cli_fail(MT_EXIT_INPUT, "bench frame: out of memory");
    int status = MT_EXIT_OK;
    for (uint32_t s = 0; s < n_sizes && status == MT_EXIT_OK; s++) {
        res[s].requested = sizes[s];
        status = run_size(&res[s], width, height, runs, measured, save_dir, tty);
    }
    if (tty)
        fprintf(stderr, "\r\033[K");
    if (status != MT_EXIT_OK)
        goto out;

    /* The target: the size asked as 20000 vertices, four fingers, volume off and on. */
    int target_size = -1;
    for (uint32_t s = 0; s < n_sizes; s++)
        if (res[s].requested == TARGET_VERTICES)
            target_size = (int)s;
    double target_ms[2] = {NAN, NAN}, target_cpu = NAN, bare_ms = NAN, bare_cpu_ms = NAN;
    bool grab_met = target_size >= 0, settle_met = target_size >= 0;
    json_writer_t w;
    json_init(&w, stdout);
    if (json) {
        json_begin_object(&w);
        json_key(&w, "benchmark");
        json_string(&w, "frame");
        json_key(&w, "size");
        json_u32_array(&w, (uint32_t[2]){width, height}, 2);
        json_key(&w, "device");
        json_string(&w, device);
        json_key(&w, "runs");
        json_int(&w, runs);
        json_key(&w, "frames_per_case");
        json_int(&w, measured);
        json_key(&w, "note");
        json_string(&w, "frame = one whole-app frame (all systems incl. solve, volume, render) during a steady drag, "
                        "every frame a move on every finger; median of run medians, p99 over all runs' frames; "
                        "cpu_ms = median CPU time of all the process's threads per frame (lavapipe's included); latency = frames until a move is shown; grab_ms = the frame of the touch-down; "
                        "grab_cpu_ms = the CPU time of all threads in that frame; settle_frames = median over runs of the frames after the last move (the fingers held still, down) until every vertex stays within 1e-3 of the mesh diagonal of the still pose the hold ends on (null: still moving 60 frames later); memory.peak_rss_mb = the process's peak resident memory after that size (getrusage); "
                        "bare = the same textured mesh drawn alone (no UI, solve or uploads), the floor; target.ratio = 4 fingers volume off / bare");
        json_key(&w, "cases");
        json_begin_array(&w);
    } else {
        printf("bench frame: %ux%u on %s; %u run%s x %u drag frames per case (median of run medians, p99 of all)\n",
               width, height, device, runs, runs == 1 ? "" : "s", measured);
        printf("%8s %7s %6s | %9s %9s %7s | %7s | %4s %9s | %7s %8s | %6s\n", "vertices", "handles", "volume",
               "median ms", "p99 ms", "cpu ms", "latency", "ROIs", "ROI verts", "grab ms", "grab cpu", "settle");
    }
    for (uint32_t s = 0; s < n_sizes; s++) {
        for (uint32_t k = 0; k < CASES; k++) {
            case_result_t *cr = &res[s].cases[k];
            uint32_t hi = k % 3, h = case_handles[hi];
            bool vol = k >= 3;
            double med = cli_median(cr->run_median, runs);
            double grab = h ? cli_median(cr->grab_ms, runs) : NAN;
            double grab_cpu = h ? cli_median(cr->grab_cpu_ms, runs) : NAN;
            double settle = h ? cli_median(cr->settle_frames, runs) : NAN;
            double p99 = pooled_p99(cr);
            double cpu = cli_median(cr->run_cpu_median, runs);
            if ((int)s == target_size && h && !vol) {
                grab_met = grab_met && grab <= TARGET_GRAB_MS;
                settle_met = settle_met && settle <= TARGET_SETTLE_FRAMES;
            }
            if ((int)s == target_size && h == TARGET_HANDLES) {
                target_ms[vol] = med;
                if (!vol)
                    target_cpu = cpu;
            }
            if (json) {
                json_begin_object(&w);
                json_key(&w, "vertices");
                json_int(&w, res[s].vertices);
                json_key(&w, "handles");
                json_int(&w, h);
                json_key(&w, "volume");
                json_bool(&w, vol);
                json_key(&w, "frame_ms");
                json_begin_object(&w);
                json_key(&w, "median");
                json_double(&w, med);
                json_key(&w, "p99");
                json_double(&w, p99);
                json_end_object(&w);
                json_key(&w, "cpu_ms");
                json_double(&w, cpu);
                json_key(&w, "latency_frames");
                if (h && !cr->unshown)
                    json_int(&w, cr->latency);
                else
                    json_null(&w);
                json_key(&w, "rois");
                json_int(&w, res[s].roi_count[hi]);
                json_key(&w, "roi_vertices");
                json_int(&w, res[s].roi_vertices[hi]);
                key_double(&w, "grab_ms", h, grab);
                key_double(&w, "grab_cpu_ms", h, grab_cpu);
                key_double(&w, "settle_frames", h && isfinite(settle), settle);
                json_end_object(&w);
            } else {
                char lat[16] = "-", grabs[16] = "-", grabc[16] = "-", settles[16] = "-";
                if (h)
                    snprintf(lat, sizeof lat, cr->unshown ? "never" : "%u", cr->latency);
                if (h)
                    snprintf(grabs, sizeof grabs, "%.1f", grab);
                if (h)
                    snprintf(grabc, sizeof grabc, "%.1f", grab_cpu);
                if (h)
                    snprintf(settles, sizeof settles, isfinite(settle) ? "%.0f" : ">60", settle);
                printf("%8u %7u %6s | %9.2f %9.2f %7.2f | %7s | %4u %9u | %7s %8s | %6s\n", res[s].vertices, h,
                       vol ? "on" : "off", med, p99, cpu, lat, res[s].roi_count[hi], res[s].roi_vertices[hi], grabs,
                       grabc, settles);
            }
        }
        /* The floor: the mesh alone. */
        case_result_t *b = &res[s].bare;
        double bmed = cli_median(b->run_median, runs), bcpu = cli_median(b->run_cpu_median, runs), bp99 = pooled_p99(b);
        if ((int)s == target_size) {
            bare_ms = bmed;
            bare_cpu_ms = bcpu;
        }
        b->p99 = bp99; /* for the JSON "bare" array after "cases" */
        if (!json) {
            /* The renderer's part of the full frame, piece by piece, over the floor. */
            piece_runs_t *pr = &res[s].pieces;
            double floor_cpu = cli_median(pr->cpu[PIECE_BARE], runs), floor_ms = cli_median(pr->ms[PIECE_BARE], runs);
            printf("%8u breakdown (one renderer, interleaved blocks; median ms / cpu ms per frame, and over the floor):\n",
                   res[s].vertices);
            for (int k = 0; k < PIECES; k++) {
                double km = cli_median(pr->ms[k], runs), kc = cli_median(pr->cpu[k], runs);
                printf("%8s   %-52s %8.2f %8.2f   %+7.2f cpu ms (%+5.1f%%)\n", "", piece_label[k], km, kc,
                       kc - floor_cpu, 100.0 * (kc - floor_cpu) / floor_cpu);
            }
            (void)floor_ms;
        }
        if (!json)
            printf("%8u %14s | %9.2f %9.2f %7.2f | the same mesh alone: no UI, no solve, no per-frame upload\n",
                   res[s].vertices, "bare (floor)", bmed, bp99, bcpu);
        if (!json)
            printf("%8u peak resident memory %.0f MiB (the process, up to this size)\n", res[s].vertices,
                   res[s].peak_rss_mb);
    }
    bool have_target = target_size >= 0;
    bool met = have_target && target_ms[0] <= TARGET_MEDIAN_MS && target_ms[1] <= TARGET_MEDIAN_MS;
    double ratio = target_ms[0] / bare_ms, cpu_ratio = target_cpu / bare_cpu_ms;
    if (json) {
        json_end_array(&w);
        /* The floor per size: the same textured mesh alone. */
        json_key(&w, "bare");
        json_begin_array(&w);
        for (uint32_t s = 0; s < n_sizes; s++) {
            case_result_t *b = &res[s].bare;
            json_begin_object(&w);
            json_key(&w, "vertices");
            json_int(&w, res[s].vertices);
            /* "bare_ms", not "frame_ms": the cases' key stays theirs alone. */
            json_key(&w, "bare_ms");
            json_begin_object(&w);
            json_key(&w, "median");
            json_double(&w, cli_median(b->run_median, runs));
            json_key(&w, "p99");
            json_double(&w, b->p99);
            json_end_object(&w);
            json_key(&w, "cpu_ms");
            json_double(&w, cli_median(b->run_cpu_median, runs));
            /* The renderer's share of the full frame, piece by piece (bench_run's blocks). */
            json_key(&w, "breakdown");
            json_begin_object(&w);
            for (int k = 0; k < PIECES; k++) {
                json_key(&w, piece_name[k]);
                json_begin_object(&w);
                json_key(&w, "frame_ms");
                json_double(&w, cli_median(res[s].pieces.ms[k], runs));
                json_key(&w, "cpu_ms");
                json_double(&w, cli_median(res[s].pieces.cpu[k], runs));
                json_end_object(&w);
            }
            json_end_object(&w);
            json_end_object(&w);
        }
        json_end_array(&w);
        /* The process's peak resident memory once each size had run (sizes
         * run in the order given, so a size's figure bounds the ones before). */
        json_key(&w, "memory");
        json_begin_array(&w);
        for (uint32_t s = 0; s < n_sizes; s++) {
            json_begin_object(&w);
            json_key(&w, "vertices");
            json_int(&w, res[s].vertices);
            json_key(&w, "peak_rss_mb");
            json_double(&w, res[s].peak_rss_mb);
            json_end_object(&w);
        }
        json_end_array(&w);
        json_key(&w, "target");
        json_begin_object(&w);
        json_key(&w, "vertices");
        json_int(&w, TARGET_VERTICES);
        json_key(&w, "handles");
        json_int(&w, TARGET_HANDLES);
        json_key(&w, "median_ms_max");
        json_double(&w, TARGET_MEDIAN_MS);
        json_key(&w, "median_ms");
        if (have_target) {
            json_begin_object(&w);
            json_key(&w, "volume_off");
            json_double(&w, target_ms[0]);
            json_key(&w, "volume_on");
            json_double(&w, target_ms[1]);
            json_end_object(&w);
        } else {
            json_null(&w);
        }
        key_bool(&w, "met", have_target, met);
        /* The floor: the full 4-finger frame (volume off) over the bare mesh. */
        key_double(&w, "bare_ms", have_target, bare_ms);
        key_double(&w, "ratio", have_target, ratio);
        key_double(&w, "cpu_ratio", have_target, cpu_ratio);
        json_key(&w, "grab_ms_max");
        json_double(&w, TARGET_GRAB_MS);
        key_bool(&w, "grab_met", have_target, grab_met);
        json_key(&w, "settle_frames_max");
        json_double(&w, TARGET_SETTLE_FRAMES);
        key_bool(&w, "settle_met", have_target, settle_met);
        json_key(&w, "ratio_max");
        json_double(&w, TARGET_FLOOR_RATIO);
        key_bool(&w, "ratio_met", have_target, ratio <= TARGET_FLOOR_RATIO);
        json_end_object(&w);
        json_end_object(&w);
        fputc('\n', stdout);
    } else if (have_target) {
        printf("target: %u vertices (asked), %u fingers, median <= %.1f ms: %s (volume off %.2f ms, on %.2f ms)\n",
               TARGET_VERTICES, TARGET_HANDLES, TARGET_MEDIAN_MS, met ? "met" : "MISSED", target_ms[0], target_ms[1]);
        printf("floor: the full frame (%u fingers, volume off) is %.2fx the bare mesh (%.2f / %.2f ms; cpu %.2fx, "
               "%.2f / %.2f ms), target <= %.2fx: %s\n",
               TARGET_HANDLES, ratio, target_ms[0], bare_ms, cpu_ratio, target_cpu, bare_cpu_ms, TARGET_FLOOR_RATIO,
               ratio <= TARGET_FLOOR_RATIO ? "met" : "MISSED");
        printf("grab: %u vertices, 1 and %u fingers, volume off, grab frame <= %.0f ms: %s; settle <= %.0f frames: "
               "%s\n", TARGET_VERTICES, TARGET_HANDLES, TARGET_GRAB_MS, grab_met ? "met" : "MISSED",
               TARGET_SETTLE_FRAMES, settle_met ? "met" : "MISSED");
    } else {
        printf("target: %u vertices, %u fingers: not measured (add %u to --sizes)\n", TARGET_VERTICES,
               TARGET_HANDLES, TARGET_VERTICES);
    }
    if (fflush(stdout) != 0)
        status = MT_EXIT_INPUT;
out:
    for (uint32_t s = 0; s < n_sizes; s++) {
        for (uint32_t k = 0; k < CASES; k++)
            free(res[s].cases[k].frames);
        free(res[s].bare.frames);
    }
    free(res);
    return status;
}
