/* The interactive / headless application: builds the world, registers the systems, runs the frame loop. */
#ifndef MT_APP_APP_H
#define MT_APP_APP_H

#include <stdbool.h>
#include <stdint.h>

#include "input/replay.h"
#include "mesh/mesh.h"

/* Called after every frame of a replay (export and benchmarks): the shown
 * positions (nv×3, model space, after volume correction) and the model
 * matrix (column-major) of that frame. Returning non-zero stops the replay
 * with exit status 1 (the hook printed why). */
typedef int (*app_frame_hook_t)(void *user, uint64_t frame, const float *positions, uint32_t nv,
                                const float model[16]);

/* What a replay measured (filled when app_options_t.stats is set). */
typedef struct app_replay_stats {
    uint64_t frames;
    double frame_ms_median, frame_ms_p99, frame_ms_max;
    uint32_t latency_max_frames;
} app_replay_stats_t;

#define APP_MAX_MODELS 64

typedef struct app_options {
    const char *model_path;  /* NULL: the embedded default model */
    /* More models to switch between with the Next model control (the
     * first is model_path); 0 or 1: only model_path. */
    const char *model_paths[APP_MAX_MODELS];
    uint32_t model_count;
    bool headless;           /* force the offscreen path even when a display exists */
    const char *capture_dir; /* headless PNG output folder; NULL: APP_DEFAULT_CAPTURE_DIR */
    uint32_t width, height;  /* 0: 1280×800 */
    uint32_t frames;         /* headless turntable frames; 0: APP_DEFAULT_FRAMES */
    const char *device;      /* forced Vulkan device (substring, index, "cpu" or "gpu"); NULL: auto */
    bool validation;         /* Khronos validation layer */
    uint32_t parts_k;        /* the parts grabs use: PARTITION_K_AUTO (0, the shape's own count) or 5..9 */
    bool parts_show;         /* show the part colours from the start */
    const char *replay_path; /* run headless, driven by this replay script */
    const char *report_path; /* with replay_path: the JSON state at the end */
    /* libinput touch (src/input/libinput_touch.h, libinput_touch_desc_t). */
    const char *touch_device;    /* --touch-device: this evdev node only; NULL: udev seat0 */
    float touch_calibration[6];  /* --touch-calibration: row-major 2×3 on normalised coordinates */
    bool have_touch_calibration; /* touch_calibration was given (else the device default) */
    uint32_t touch_rotation;     /* --touch-rotation: 0, 90, 180, 270 (clockwise, as xrandr) */
    /* Kiosk mode (--kiosk [--config FILE], docs/kiosk.md). main.c fills these
     * from the validated config file (src/kiosk_config.h); where the command
     * line sets the same thing (MODELs, --touch-*), the command line wins. The
     * playlist arrives as model_path/model_paths, the touch settings as the
     * touch_* fields above. The strings live until app_run returns. */
    bool kiosk;                   /* fullscreen on kiosk_monitor, no cursor, no decorations, nothing closes it */
    double kiosk_idle_timeout_s;  /* with kiosk: back to the attract loop after this long without a touch (> 0) */
    uint32_t kiosk_controls;      /* with kiosk: the enabled controls, bit (1u << ui_control_t); 0: none */
    const char *kiosk_attract;    /* with kiosk: the attract-loop replay script; NULL: the shipped one */
    const char *kiosk_monitor;    /* with kiosk: monitor index or part of its name, as written; NULL: primary */
    int32_t kiosk_monitor_index;  /* kiosk_monitor as an index 0..63; -1: by name (or primary when NULL) */
    const char *solver;           /* deformation solver name (solver_find); NULL: SOLVER_DEFAULT_NAME */
    /* Systems left out of the world: a comma-separated list of the names in
     * src/app.c's list ("record", "kiosk", ...); NULL: all. The app runs
     * without them (tests: the app without the recorder). An unknown name
     * fails the run. */
    const char *without;
    /* --up: which axis of the model files points up (mesh_up_t; glTF files
     * are +Y up by their specification and ignore it); the turntable, the
     * orbit and the framing use it. Per model (the kiosk playlist's up=)
     * when have_model_ups. */
    mesh_up_t up;
    mesh_up_t model_ups[APP_MAX_MODELS];
    bool have_model_ups;

    /* Embedding (export, bench): */
    const replay_script_t *script; /* run headless, driven by this parsed script (instead of replay_path) */
    mesh_t *model_mesh;            /* the model, already loaded (moved in, zeroed); overrides model_path */
    app_frame_hook_t on_frame;     /* with a script: called after every frame */
    void *hook_user;
    app_replay_stats_t *stats;     /* with a script: filled at the end */
    bool quiet;                    /* no "replayed N frames" line */
} app_options_t;

#define APP_DEFAULT_CAPTURE_DIR "morphtable-capture"
#define APP_DEFAULT_FRAMES 12
/* The kiosk's shipped attract loop (installed next to the other assets). */
#ifndef APP_ATTRACT_DEFAULT
#define APP_ATTRACT_DEFAULT "assets/attract.replay"
#endif

/* Runs the app and returns the process exit status (0, 1 on bad input or a
 * failed device, never crashes on either). */
int app_run(const app_options_t *o);

#endif
