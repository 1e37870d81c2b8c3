/* Soak test (kiosk): random multi-finger sessions headless; it survives, RSS flat, frames short. */
#include "helpers.h"

#include "app/app.h"
#include "core/clock.h"
#include "input/events.h"
#include "input/replay.h"
#include "mesh/io.h"
#include "mesh/segment.h"

#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* Knobs (environment), with the CI defaults:
 *   MORPHTABLE_SOAK_SECONDS       wall-clock budget of the run (60; by hand e.g. 3600)
 *   MORPHTABLE_SOAK_SEED          the sessions' random seed (1): a failure is reproducible
 *   MORPHTABLE_SOAK_MAX_FRAME_MS  the bound on one frame (500; under ASan 4x)
 *   MORPHTABLE_SOAK_CSV           write the RSS samples (seconds, bytes, frame) to this file
 *   MORPHTABLE_SOAK_LEAK_BYTES    leak this much every frame on purpose: checks that the RSS
 *                                 bound catches a leak (by hand; the test must then fail)
 * One script holds at most REPLAY_MAX_COMMANDS commands, about 100 minutes of sessions; at
 * the ~2x real-time pace of a replay here that is a run of about 50 minutes, the longest a
 * single soak can be (a longer budget ends with the script, and says so).
 * The bounds, and why:
 *   - RSS, sampled every 10 frames from /proc/self/statm: no sample after the warm-up may exceed
 *     the warm-up's peak by more than 5% + 4 MiB. The warm-up is the first quarter of the run
 *     (at least 5 s, and until 2 s after the tour) and starts with a tour that does the most
 *     expensive things once (all 16 fingers, every part count, pinned grabs past the handle
 *     limit, Next model), so the
 *     largest working set - ROI factorizations, partitions, lavapipe's pipelines, the
 *     allocator's arenas - is reached inside it. After it RSS swings by 10-15 MiB as ROIs are
 *     bound and released and glibc hands pages back and takes them again, but the peak stays
 *     put; a leak lifts it (checked with MORPHTABLE_SOAK_LEAK_BYTES: 4 KiB a frame fails a 60 s
 *     run; an hour by hand catches ~100 B a frame).
 *     Skipped under ASan, whose quarantine and shadow memory make RSS meaningless
 *     (LeakSanitizer checks leaks at exit there instead).
 *   - Frame time: the app's own measure of one frame (ecs_progress: every system and the
 *     software-rendered 320x240 frame; the replay's wait for the job thread between frames is
 *     not in it, a live kiosk does not wait). Measured here on lavapipe, 2 cores, alone: median
 *     7-9 ms, p99 20-30 ms. A 10-minute run on the busy machine (load ~11, 50 frames/s): median
 *     13.9 ms, p99 52 ms, worst 118 ms - a frame waiting on lavapipe's starved threads (3.7 ms of
 *     the frame thread's own CPU). The worst frames used to be the same-frame grab of a prebound
 *     part, whose cost src/systems/deform.c underestimated (prebound_cost): 22-90 ms of CPU
 *     on the frame thread for several fingers on Spot's 800-vertex body, 448-505 ms on a busy
 *     machine; those grabs now go to the job thread. 500 ms - 30 frames at 60 Hz, a freeze a visitor notices -
 *     leaves ~1.6x headroom over that worst case; it assumes the soak runs alone, as meson runs
 *     the render suite (a parallel build on the same 2 cores pushed the worst frame to 1.2 s:
 *     raise MORPHTABLE_SOAK_MAX_FRAME_MS on a shared machine). */
#define SOAK_DEFAULT_SECONDS 60.0
#define SOAK_MAX_FRAME_MS 500.0
#define RSS_GROWTH_FRACTION 0.05
#define RSS_SLACK_BYTES (4.0 * 1024 * 1024)
#define WARMUP_FRACTION 0.25
#define WARMUP_MIN_S 5.0
#define MAX_SAMPLES (1u << 20)

#if defined(__SANITIZE_ADDRESS__)
#define SOAK_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SOAK_ASAN 1
#endif
#endif
#ifndef SOAK_ASAN
#define SOAK_ASAN 0
#endif

static double env_number(const char *name, double def)
{
    const char *e = getenv(name);
    if (!e || !*e)
        return def;
    char *end;
    double v = strtod(e, &end);
    if (*end || !isfinite(v) || v <= 0)
        fail_msg("%s='%s': expected a positive number", name, e);
    return v;
}

/* ---- the sessions ------------------------------------------------------------- */

typedef struct rng {
    uint64_t s;
} rng_t;

/* splitmix64: tiny, seedable, the same sequence everywhere. */
static uint64_t rng_next(rng_t *r)
{
    uint64_t z = (r->s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}
static double rng_unit(rng_t *r)
{
    return (double)(rng_next(r) >> 11) * (1.0 / 9007199254740992.0);
}
static uint32_t rng_below(rng_t *r, uint32_t n)
{
    return (uint32_t)(rng_unit(r) * n);
}
static double rng_range(rng_t *r, double lo, double hi)
{
    return lo + (hi - lo) * rng_unit(r);
}

/* A growing text buffer for the script. */
typedef struct text {
    char *s;
    size_t len, cap;
    size_t commands;
} text_t;

__attribute__((format(printf, 3, 4))) static void emit(text_t *t, double ms, const char *fmt, ...)
{
    char line[256];
    int n = snprintf(line, sizeof line, "%.3f ", ms);
    va_list ap;
    va_start(ap, fmt);
    n += vsnprintf(line + n, sizeof line - (size_t)n, fmt, ap);
    va_end(ap);
    line[n++] = '\n';
    if (t->len + (size_t)n + 1 > t->cap) {
        t->cap = t->cap ? 2 * t->cap : 1 << 20;
        t->s = realloc(t->s, t->cap);
        assert_non_null(t->s);
    }
    memcpy(t->s + t->len, line, (size_t)n);
    t->len += (size_t)n;
    t->s[t->len] = 0;
    t->commands++;
}

typedef struct fingers {
    bool down[INPUT_MAX_SLOTS];
    float x[INPUT_MAX_SLOTS], y[INPUT_MAX_SLOTS];
    uint32_t count;
} fingers_t;

static float clamp01(double v)
{
    return (float)(v < 0 ? 0 : v > 1 ? 1 : v);
}

/* Mostly on the model, sometimes anywhere (the control bar included). At 320x240 the bar
 * fills the lower half and Spot is framed above it, around (0.52, 0.27) in [0,1]². */
#define SOAK_W 320u
#define SOAK_H 240u
static void random_spot(rng_t *r, float *x, float *y)
{
    if (rng_unit(r) < 0.8) {
        *x = clamp01(0.52 + rng_range(r, -0.09, 0.09));
        *y = clamp01(0.27 + rng_range(r, -0.14, 0.14));
    } else {
        *x = (float)rng_unit(r);
        *y = (float)rng_unit(r);
    }
}

static int free_slot(rng_t *r, const fingers_t *f)
{
    uint32_t start = rng_below(r, INPUT_MAX_SLOTS);
    for (uint32_t i = 0; i < INPUT_MAX_SLOTS; i++) {
        uint32_t s = (start + i) % INPUT_MAX_SLOTS;
        if (!f->down[s])
            return (int)s;
    }
    return -1;
}

/* Returns the slot, or -1 when every slot is down. */
static int finger_down(text_t *t, rng_t *r, fingers_t *f, double ms, float x, float y)
{
    int s = free_slot(r, f);
    if (s < 0)
        return -1;
    f->down[s] = true;
    f->x[s] = x;
    f->y[s] = y;
    f->count++;
    emit(t, ms, "down %d %.4f %.4f", s, x, y);
    return s;
}

static void finger_lift(text_t *t, rng_t *r, fingers_t *f, double ms, uint32_t s)
{
    /* One lift in ten is a cancel (a device vanishing, a palm rejected). */
    emit(t, ms, rng_unit(r) < 0.1 ? "cancel %u" : "up %u", s);
    f->down[s] = false;
    f->count--;
}

static void lift_all(text_t *t, rng_t *r, fingers_t *f, double ms)
{
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++)
        if (f->down[s])
            finger_lift(t, r, f, ms, s);
}

/* A `ui` command a visitor's tap would give (record, play and export are left out: they write
 * files). */
static void random_ui(text_t *t, rng_t *r, double ms)
{
    switch (rng_below(r, 9)) {
    case 0:
        emit(t, ms, "ui animation %s", rng_unit(r) < 0.8 ? "on" : "off");
        break;
    case 1:
        emit(t, ms, "ui volume %s", rng_unit(r) < 0.5 ? "on" : "off");
        break;
    case 2:
        emit(t, ms, "ui parts %u", 5 + rng_below(r, 5));
        break;
    case 3:
        emit(t, ms, "ui parts");
        break;
    case 4:
        emit(t, ms, "ui reset");
        break;
    case 5:
        emit(t, ms, "ui pin");
        break;
    case 6:
        emit(t, ms, "ui widget");
        break;
    case 7:
        emit(t, ms, "ui widget-follow %s", rng_unit(r) < 0.5 ? "on" : "off");
        break;
    default:
        emit(t, ms, "ui next-model");
        break;
    }
}

/* The warm-up tour: the most expensive things once, at the start, so the memory they keep
 * (the largest ROI factorizations, every part count, a reloaded model) is counted in the
 * warm-up and not mistaken for growth later: every part count, volume on, 10 fingers and
 * then all 16 dragging at once, 20 pinned grabs (more than DEFORM_MAX_HANDLES), the widget,
 * Next model twice. About 12 s of script time. */
static double tour(text_t *t, rng_t *r, double ms)
{
    fingers_t f = {0};
    emit(t, ms, "ui animation on");
    emit(t, ms, "ui volume on");
    for (uint32_t k = 5; k <= 9; k++)
        emit(t, ms += 200, "ui parts %u", k);
    for (uint32_t n = 10; n <= INPUT_MAX_SLOTS; n += INPUT_MAX_SLOTS - 10) {
        for (uint32_t i = 0; i < n; i++) {
            float x, y;
            random_spot(r, &x, &y);
            finger_down(t, r, &f, ms += 20, x, y);
        }
        for (int step = 0; step < 90; step++) {
            ms += 17;
            for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++)
                if (f.down[s]) {
                    f.x[s] = clamp01(f.x[s] + 0.002f * (float)((s % 3) - 1));
                    f.y[s] = clamp01(f.y[s] - 0.002f);
                    emit(t, ms, "move %u %.4f %.4f", s, f.x[s], f.y[s]);
                }
        }
        lift_all(t, r, &f, ms += 20);
        ms += 600; /* the released parts ease back */
    }
    emit(t, ms, "ui pin on");
    for (int i = 0; i < 20; i++) {
        float x, y;
        random_spot(r, &x, &y);
        int s = finger_down(t, r, &f, ms += 100, x, y);
        emit(t, ms += 100, "move %d %.4f %.4f", s, clamp01(x + 0.03), clamp01(y - 0.03));
        emit(t, ms += 50, "up %d", s);
        f.down[s] = false;
        f.count--;
    }
    emit(t, ms += 100, "ui pin off");
    emit(t, ms += 100, "ui widget on");
    emit(t, ms += 500, "ui widget off");
    emit(t, ms += 100, "ui next-model");
    emit(t, ms += 1000, "ui next-model");
    emit(t, ms += 1000, "ui volume off");
    emit(t, ms, "ui reset");
    return ms + 500;
}

/* One visitor: 3-20 s of fingers, then everything lifted and a Reset (as the
 * kiosk's idle reset does), then a pause. Returns the time after it. */
static double session(text_t *t, rng_t *r, double ms, bool first)
{
    fingers_t f = {0};
    double end = ms + rng_range(r, 3000, 20000);
    uint32_t want = 1 + rng_below(r, 10); /* 1..10 fingers at a time */
    /* The first visitor poses the model (so even a short run deforms); later ones may not. */
    emit(t, ms, "ui animation %s", first || rng_unit(r) < 0.9 ? "on" : "off");
    if (rng_unit(r) < 0.3)
        emit(t, ms, "ui volume on");
    if (rng_unit(r) < 0.2)
        emit(t, ms, "ui pin on"); /* pinned handles pile up: more grabs than handle slots */
    while (ms < end) {
        ms += rng_range(r, 16, 60); /* about one event a frame: denser is lost in the 60 Hz step */
        double u = rng_unit(r);
        if (u < 0.02) {
            /* A palm or a crowd: every slot down at once, and two more touches that find none
             * (the replay format, like the seat, has INPUT_MAX_SLOTS; finger_down drops them). */
            float x, y;
            random_spot(r, &x, &y);
            for (uint32_t i = 0; i < INPUT_MAX_SLOTS + 2; i++)
                finger_down(t, r, &f, ms, clamp01(x + rng_range(r, -0.05, 0.05)),
                            clamp01(y + rng_range(r, -0.05, 0.05)));
        } else if (u < 0.05) {
            /* A tap, or a double tap (opens or closes the widget) at one spot. */
            float x, y;
            random_spot(r, &x, &y);
            int taps = rng_unit(r) < 0.5 ? 2 : 1;
            for (int k = 0; k < taps && f.count < INPUT_MAX_SLOTS; k++) {
                int s = finger_down(t, r, &f, ms, x, y);
                ms += rng_range(r, 40, 90);
                emit(t, ms, "up %d", s);
                f.down[s] = false;
                f.count--;
                ms += rng_range(r, 80, 160);
            }
        } else if (u < 0.07) {
            random_ui(t, r, ms);
        } else if (u < 0.2 && f.count < want) {
            float x, y;
            random_spot(r, &x, &y);
            /* Touches on the same part: land next to a finger already down. */
            if (f.count && rng_unit(r) < 0.4)
                for (uint32_t i = 0; i < INPUT_MAX_SLOTS; i++)
                    if (f.down[i]) {
                        x = clamp01(f.x[i] + rng_range(r, -0.01, 0.01));
                        y = clamp01(f.y[i] + rng_range(r, -0.01, 0.01));
                        break;
                    }
            finger_down(t, r, &f, ms, x, y);
        } else if (u < 0.26 && f.count) {
            uint32_t k = rng_below(r, f.count), seen = 0;
            for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++)
                if (f.down[s] && seen++ == k) {
                    finger_lift(t, r, &f, ms, s);
                    break;
                }
        } else {
            /* Every finger down drifts a little (a drag). */
            for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++)
                if (f.down[s]) {
                    f.x[s] = clamp01(f.x[s] + rng_range(r, -0.02, 0.02));
                    f.y[s] = clamp01(f.y[s] + rng_range(r, -0.02, 0.02));
                    emit(t, ms, "move %u %.4f %.4f", s, f.x[s], f.y[s]);
                }
        }
    }
    lift_all(t, r, &f, ms);
    if (rng_unit(r) < 0.5)
        emit(t, ms, "ui widget off");
    emit(t, ms, "ui pin off");
    emit(t, ms, "ui reset");
    return ms + rng_range(r, 300, 3000);
}

/* Sessions for `sim_s` simulated seconds, as a parsed script. */
static double build_script(uint64_t seed, double sim_s, replay_script_t *out, size_t *sessions,
                           double *tour_s)
{
    rng_t r = {seed};
    text_t t = {0};
    t.cap = 1 << 20;
    t.s = malloc(t.cap);
    assert_non_null(t.s);
    t.len = (size_t)snprintf(t.s, t.cap, "morphtable-replay 1\n");
    double ms = tour(&t, &r, 0);
    *tour_s = ms / 1000.0;
    *sessions = 0;
    /* A session adds at most ~20 s x 17 fingers x 60 Hz commands: stop well before the format's
     * limit. */
    while (ms < sim_s * 1000.0 && t.commands < REPLAY_MAX_COMMANDS - 400000) {
        ms = session(&t, &r, ms, *sessions == 0);
        (*sessions)++;
    }
    emit(&t, ms, "wait");
    mt_diag_t d = {{0}};
    int err = replay_parse(t.s, t.len, out, &d);
    if (err)
        fail_msg("the generated script does not parse: %s", d.msg);
    free(t.s);
    return ms / 1000.0;
}

/* ---- the run -------------------------------------------------------------------- */

typedef struct sample {
    double t;   /* seconds since the start */
    double rss; /* bytes */
    uint64_t frame;
} sample_t;

typedef struct soak {
    int statm; /* /proc/self/statm, kept open: no allocation per sample */
    double page;
    double t0, budget_s, last;
    float *first;         /* the shown positions of frame 0 (nv×3) */
    uint64_t deformed;    /* frames whose shown mesh differs from frame 0's */
    double worst_step_ms; /* hook to hook: the frame plus the replay's wait for the job thread */
    uint64_t worst_step_frame;
    uint64_t tour_frames; /* the script's warm-up tour ends at this frame */
    double tour_done_t;   /* ... which the run reached at this wall time (s; 0: not yet) */
    size_t leak_bytes;    /* MORPHTABLE_SOAK_LEAK_BYTES */
    void *leaked;         /* the chain of those blocks */
    uint64_t frames;
    bool stopped; /* the budget ran out (the hook stopped the replay) */
    sample_t *samples;
    uint32_t n;
} soak_t;

static double rss_bytes(soak_t *s)
{
    char buf[128];
    ssize_t n = pread(s->statm, buf, sizeof buf - 1, 0);
    if (n <= 0)
        return 0;
    buf[n] = 0;
    unsigned long size, resident;
    if (sscanf(buf, "%lu %lu", &size, &resident) != 2)
        return 0;
    return (double)resident * s->page;
}

static int on_frame(void *user, uint64_t frame, const float *positions, uint32_t nv,
                    const float model[16])
{
    soak_t *s = user;
    double now = mt_now();
    /* The app must never show NaN: a solver blow-up is a failure even if nothing crashes. */
    for (uint32_t i = 0; i < 3 * nv; i += 97)
        if (!isfinite(positions[i])) {
            fprintf(stderr, "soak: frame %llu: vertex %u is not finite\n",
                    (unsigned long long)frame, i / 3);
            return 1;
        }
    for (int i = 0; i < 16; i++)
        if (!isfinite(model[i])) {
            fprintf(stderr, "soak: frame %llu: the model matrix is not finite\n",
                    (unsigned long long)frame);
            return 1;
        }
    /* Proof that the sessions do deform the model (Next model reloads the same rest shape). */
    bool moved = false;
    if (!s->first) {
        s->first = malloc(sizeof(float) * 3 * (size_t)nv);
        if (!s->first)
            return 1;
        memcpy(s->first, positions, sizeof(float) * 3 * (size_t)nv);
    } else {
        for (uint32_t i = 0; i < 3 * nv && !moved; i++)
            moved = fabsf(positions[i] - s->first[i]) > 1e-4f;
    }
    s->deformed += moved;
    if (s->frames && 1e3 * (now - s->last) > s->worst_step_ms) {
        s->worst_step_ms = 1e3 * (now - s->last);
        s->worst_step_frame = frame;
    }
    s->last = now;
    s->frames = frame + 1;
    if (s->leak_bytes >= sizeof(void *)) {
        /* The self-check: memory that is written (so resident) and never freed, chained so
         * that it stays reachable. */
        void **p = malloc(s->leak_bytes);
        if (p) {
            memset(p, (int)(frame & 0x7f) | 1, s->leak_bytes);
            *p = s->leaked;
            s->leaked = p;
        }
    }
    if (!s->tour_done_t && frame >= s->tour_frames)
        s->tour_done_t = now - s->t0;
    if ((frame % 10) == 0 && s->n < MAX_SAMPLES)
        s->samples[s->n++] = (sample_t){now - s->t0, rss_bytes(s), frame};
    if (now - s->t0 >= s->budget_s) {
        s->stopped = true;
        fprintf(stderr, "soak: the %.0f s budget is over after %llu frames: stopping the replay\n",
                s->budget_s, (unsigned long long)s->frames);
        return 1;
    }
    return 0;
}

static void test_soak_random_sessions_stay_flat(void **state)
{
    (void)state;
    double budget = env_number("MORPHTABLE_SOAK_SECONDS", SOAK_DEFAULT_SECONDS);
    uint64_t seed = (uint64_t)env_number("MORPHTABLE_SOAK_SEED", 1);
    double max_frame_ms =
        env_number("MORPHTABLE_SOAK_MAX_FRAME_MS", SOAK_MAX_FRAME_MS * (SOAK_ASAN ? 4 : 1));
    /* Enough simulated time that the wall-clock budget, not the script, ends the run: the app
     * replays ~2x faster than real time at 320x240 on lavapipe here, so 6x leaves room for a
     * faster machine. (The replay keeps 8 bytes of timing per frame of the script: about
     * 0.2 MB for 60 s, reserved up front, touched as it goes; inside the RSS slack.) */
    replay_script_t script = {0};
    size_t sessions;
    /* Drags in the part view with Animation off edit the parts, and edits are
     * saved with the model's partition cache entry (issue 14): a cache of the
     * run's own, so the user's (and other tests') parts stay as computed. */
    char cache[4200];
    snprintf(cache, sizeof cache, "%s/cache", mt_test_tmpdir());
    setenv("XDG_CACHE_HOME", cache, 1);
    {
        /* Its entry for the model made first, as a warm cache would have it: the
         * run measures frames, not the partition the first frames wait for. */
        mesh_t m = {0};
        mesh_topology_t t = {0};
        segmentation_t seg = {0};
        mt_diag_t d = {{0}};
        const segment_desc_t desc = {.method = SEGMENT_GRAB_METHOD};
        assert_int_equal(mesh_load("assets/spot.obj", &m, &d), 0);
        assert_int_equal(mesh_topology_build(&m, &t), 0);
        assert_int_equal(segment_mesh(&m, &t, &desc, &seg, &d), 0);
        segmentation_free(&seg);
        mesh_topology_free(&t);
        mesh_free(&m);
    }
    double tb = mt_now();
    double tour_s;
    double sim_s = build_script(seed, budget * 6.0, &script, &sessions, &tour_s);
    printf("soak: seed %llu, %zu sessions, %zu commands over %.0f s simulated (built in %.2f s); "
           "budget %.0f s wall\n",
           (unsigned long long)seed, sessions, script.count, sim_s, mt_now() - tb, budget);
    if (sim_s < budget * 3.0)
        printf("soak: the script is as long as one may be (%u commands): the run may end before "
               "the budget\n",
               (unsigned)REPLAY_MAX_COMMANDS);

    soak_t s = {.page = (double)sysconf(_SC_PAGESIZE),
                .budget_s = budget,
                .tour_frames = (uint64_t)ceil(tour_s * 60.0),
                .leak_bytes = getenv("MORPHTABLE_SOAK_LEAK_BYTES")
                                  ? (size_t)env_number("MORPHTABLE_SOAK_LEAK_BYTES", 1)
                                  : 0};
    s.statm = open("/proc/self/statm", O_RDONLY | O_CLOEXEC);
    assert_true(s.statm >= 0);
    s.samples = malloc(sizeof(sample_t) * MAX_SAMPLES);
    assert_non_null(s.samples);
    memset(s.samples, 0, sizeof(sample_t) * MAX_SAMPLES); /* touched now, not during the run */

    /* Two entries of the same model: Next model reloads it, as a kiosk playlist does. */
    const char *dir = mt_test_tmpdir();
    app_replay_stats_t stats = {0};
    app_options_t o = {
        .headless = true,
        .script = &script,
        .model_path = "assets/spot.obj",
        .model_paths = {"assets/spot.obj", "assets/spot.obj"},
        .model_count = 2,
        .width = SOAK_W,
        .height = SOAK_H,
        .capture_dir = dir,
        .quiet = true,
        .on_frame = on_frame,
        .hook_user = &s,
        .stats = &stats,
    };
    s.t0 = s.last = mt_now();
    int status = app_run(&o);
    double elapsed = mt_now() - s.t0;
    close(s.statm);
    replay_script_free(&script);

    /* Survival: a clean end of the script, or the hook's stop at the budget (status 1), nothing
     * else. */
    if (!(status == 0 || (status == 1 && s.stopped)))
        fail_msg("app_run returned %d after %llu frames (%.1f s)", status,
                 (unsigned long long)s.frames, elapsed);
    assert_true(s.frames > 0 && s.n > 2);

    /* Memory: the peak after the warm-up against the warm-up's. */
    double warm = fmax(fmax(WARMUP_MIN_S, WARMUP_FRACTION * elapsed),
                       (s.tour_done_t ? s.tour_done_t : elapsed) + 2.0);
    double warm_peak = 0, after_max = 0, after_min = INFINITY, last = s.samples[s.n - 1].rss;
    uint32_t n_after = 0;
    for (uint32_t i = 0; i < s.n; i++) {
        if (s.samples[i].t < warm) {
            warm_peak = fmax(warm_peak, s.samples[i].rss);
        } else {
            n_after++;
            after_max = fmax(after_max, s.samples[i].rss);
            after_min = fmin(after_min, s.samples[i].rss);
        }
    }
    double limit = warm_peak * (1.0 + RSS_GROWTH_FRACTION) + RSS_SLACK_BYTES;
    const double mib = 1024.0 * 1024.0;
    printf("soak: %llu frames in %.1f s wall (%.0f s simulated, %.0f frames/s); frame ms median "
           "%.2f, p99 %.2f, "
           "max %.1f (bound %.0f); worst step incl. the job wait %.1f ms (frame %llu, script time "
           "%.2f s)\n",
           (unsigned long long)s.frames, elapsed, (double)s.frames / 60.0,
           (double)s.frames / elapsed, stats.frame_ms_median, stats.frame_ms_p99,
           stats.frame_ms_max, max_frame_ms, s.worst_step_ms,
           (unsigned long long)s.worst_step_frame, (double)s.worst_step_frame / 60.0);
    if (n_after)
        printf("soak: RSS peak %.1f MiB in the %.0f s warm-up; after it: peak %.1f MiB (%+.2f%%; "
               "bound %.1f MiB), "
               "low %.1f, last %.1f MiB%s\n",
               warm_peak / mib, warm, after_max / mib, 100.0 * (after_max - warm_peak) / warm_peak,
               limit / mib, after_min / mib, last / mib,
               SOAK_ASAN ? " - not checked under ASan" : "");
    else
        printf("soak: RSS peak %.1f MiB; the run ended inside the %.0f s warm-up%s\n",
               warm_peak / mib, warm, SOAK_ASAN ? " (not checked under ASan)" : "");

    printf("soak: %.0f%% of the frames showed a deformed model\n",
           100.0 * (double)s.deformed / (double)s.frames);
    const char *csv = getenv("MORPHTABLE_SOAK_CSV");
    if (csv && *csv) {
        FILE *f = fopen(csv, "w");
        assert_non_null(f);
        fprintf(f, "seconds,rss_bytes,frame\n");
        for (uint32_t i = 0; i < s.n; i++)
            fprintf(f, "%.3f,%.0f,%llu\n", s.samples[i].t, s.samples[i].rss,
                    (unsigned long long)s.samples[i].frame);
        fclose(f);
    }
    assert_true(stats.frames == s.frames);
    assert_true(s.deformed > 0);
    if (stats.frame_ms_max > max_frame_ms)
        fail_msg("a frame took %.1f ms (bound %.0f ms)", stats.frame_ms_max, max_frame_ms);
    if (!SOAK_ASAN) {
        if (n_after < 8 || !(warm_peak > 0))
            fail_msg("the run was too short to judge memory (%.1f s; warm-up %.1f s)", elapsed,
                     warm);
        if (after_max > limit)
            fail_msg("resident memory grew from %.1f MiB (the warm-up's peak) to %.1f MiB (bound "
                     "%.1f MiB)",
                     warm_peak / mib, after_max / mib, limit / mib);
    }
    free(s.samples);
    free(s.first);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_soak_random_sessions_stay_flat),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
