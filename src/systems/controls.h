/* The controls system: applies the queued control requests (taps, keys, scripts, playback, kiosk) in one place. */
#ifndef MT_SYSTEMS_CONTROLS_H
#define MT_SYSTEMS_CONTROLS_H

#include "systems/components.h"

/*
 * Phase CONTROLS (after INPUT, before TOUCH): every request in the control
 * queue (components.h), in the order it came, is applied by writing data:
 *   Animation, Pin, Reset, the widget  -> the touch system's actions
 *   Volume                             -> deform_t.volume_want (+ the request id for the answer)
 *   Parts (k, the part view)           -> parts_t.k / .show
 *   Reset parts                        -> parts_t.want (the parts system drops the edits)
 *   Plain (no materials)               -> render_resource_t.plain
 *   Next model                         -> ui_resource_t.next_model_requested (the app acts between frames)
 *   Record, Play, Export, layer-remove,
 *   load-play                          -> taken by the recorder before this phase; with no recorder
 *                                         they are answered "... is not available here" (and noticed)
 * Each request gets its answer (status, msg) in control_queue_t.done, where
 * the replay runner reads it to name the script line of a `ui` line that
 * could not act. Why one system in one phase and not calls: a tap, a key, a
 * script line and a recorded command then take effect at the same point of
 * the frame, whatever sent them, which is what makes a playback repeat its
 * take; and no system acts in the middle of another's phase.
 */

/* Registers the controls system. Returns 0 or a negative MT_ERR_*. */
int controls_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);

#endif
