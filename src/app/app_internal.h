/* The app's private interface between src/app.c and src/app/replay.c: the headless replay runner (fixed time step, deterministic). */
#ifndef MT_APP_APP_INTERNAL_H
#define MT_APP_APP_INTERNAL_H

#include "app/app.h"
#include "input/replay.h"
#include "systems/components.h"
#include "systems/world.h"

/* What the replay runner needs of the app's world. */
typedef struct app_replay_world {
    ecs_world_t *world;
    const scene_components_t *sc;
    ecs_entity_t model;
    render_resource_t *rr;
    app_frame_hook_t on_frame; /* optional, see app.h */
    void *hook_user;
    app_replay_stats_t *stats; /* optional */
    /* The Next model control: loads the next model between frames and
     * returns the new model entity (the old one on failure). Optional. */
    ecs_entity_t (*next_model)(void *user);
    void *next_user;
    bool quiet;
    const char *script_name; /* the script's file, for messages; NULL: "script" */
} app_replay_world_t;

/* Runs every step of `script` at 60 Hz: the script's touches become input
 * events of the touch system, `ui` commands act as taps on the controls,
 * `capture FILE` writes DIR/FILE after that frame (its folder must exist
 * inside DIR: every capture target is checked before the first frame, and
 * again when written). Writes the JSON report
 * (issue 6 shape) to `report_path` when given. Returns the exit status. */
int app_replay_run(app_replay_world_t *aw, const replay_script_t *script, const char *capture_dir,
                   const char *report_path);

#endif
