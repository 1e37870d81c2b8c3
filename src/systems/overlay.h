/* The overlay system: the control bar, the status line (notices first), the timeline, the widget and the handle circles. */
#ifndef MT_SYSTEMS_OVERLAY_H
#define MT_SYSTEMS_OVERLAY_H

#include "systems/components.h"

/* Phase RENDER, before the render system: lays the bar out for the view
 * size (ui_resource_t.layout, which the touch system and the recorder hit-
 * test), decides what is enabled (Record only with a recorder, Play and
 * Export once there is a recording), counts the notice down and hands the
 * frame's draw list to the renderer. It reads the other systems' data and
 * writes only ui_resource_t and the notice's countdown. */

/* Makes the draw list and registers the overlay system ("ui"). Returns 0
 * or a negative MT_ERR_*. */
int overlay_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);

#endif
