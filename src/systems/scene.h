/* The scene systems: the turntable (phase PLACEMENT) and the render system (phase RENDER, last). */
#ifndef MT_SYSTEMS_SCENE_H
#define MT_SYSTEMS_SCENE_H

#include "systems/components.h"

/* The turntable spins a model with a turntable_t until the touch system
 * says someone touched the table. The render system uploads the model as
 * authored (materials, textures, split vertices at UV seams), the shown
 * positions and the tint (part colours for parts_t.k when shown, the deform
 * system's ROI mask blended over them; over a texture only partly; none
 * with render_resource_t.plain), frames the model above the
 * control bar, draws, and in headless capture mode writes DIR/frame_NNNN.png;
 * it keeps the frame's camera in render_resource_t.view for picking. */
int scene_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);

/* The renderer failed (e.g. the Vulkan device was lost): destroys it and
 * makes everything again from rr->desc: device, pipelines, the mesh, its
 * colours, the font atlas. Called by the app between frames. Returns 0
 * (rr->error cleared) or the error. */
int scene_render_recover(ecs_world_t *w, const scene_components_t *sc, mt_diag_t *d);

#endif
