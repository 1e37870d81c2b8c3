/* The interactive / headless application: builds the world, registers the systems, runs the frame loop. */
#ifndef MT_APP_H
#define MT_APP_H

#include <stdbool.h>
#include <stdint.h>

typedef struct app_options {
    const char *model_path;  /* NULL: the embedded default model */
    bool headless;           /* force the offscreen path even when a display exists */
    const char *capture_dir; /* headless PNG output folder; NULL: APP_DEFAULT_CAPTURE_DIR */
    uint32_t width, height;  /* 0: 1280×800 */
    uint32_t frames;         /* headless turntable frames; 0: APP_DEFAULT_FRAMES */
    const char *device;      /* forced Vulkan device (substring, index, "cpu" or "gpu"); NULL: auto */
    bool validation;         /* Khronos validation layer */
    uint32_t parts_k;        /* show part colours for this k (5..9) from the start; 0: plain */
    const char *replay_path; /* run headless, driven by this replay script */
    const char *report_path; /* with replay_path: the JSON state at the end */
} app_options_t;

#define APP_DEFAULT_CAPTURE_DIR "morphtable-capture"
#define APP_DEFAULT_FRAMES 12

/* Runs the app and returns the process exit status (0, 1 on bad input or a
 * failed device, never crashes on either). */
int app_run(const app_options_t *o);

#endif
