/* The components of the world (data only) and the world-level resources the systems share. */
#ifndef MT_SYSTEMS_COMPONENTS_H
#define MT_SYSTEMS_COMPONENTS_H

#include "core/vmath.h"
#include "ecs/ecs.h"
#include "mesh/mesh.h"
#include "mesh/segment.h"

#include <stdbool.h>
#include <stdint.h>

typedef struct render render_t;
typedef struct jobs jobs_t;

/* Model placement: model -> world. */
typedef struct transform {
    mat4_t model;
} transform_t;

/* A deformable model. `rest` is the mesh as loaded (never modified);
 * `current` (rest.vertex_count×3) is what is shown; `topology` is the welded
 * topology of `rest`. The component owns all three (see scene_mesh_release). */
typedef struct mesh_component {
    mesh_t rest;
    float *current;
    mesh_topology_t topology;
    float bmin[3], bmax[3]; /* rest bounding box */
    bool positions_dirty;   /* `current` changed since the renderer last saw it */
    bool uploaded;          /* the renderer holds this mesh's topology */
} mesh_component_t;

/* The salient parts of a model (issue 3). `seg` is NULL until the job thread
 * has finished partitioning; the frame loop never waits for it. */
typedef struct parts {
    segmentation_t *seg;     /* owned; NULL while pending */
    uint32_t k;              /* shown k, PARTITION_K_MIN..PARTITION_K_MAX */
    bool show;               /* part-colour view */
    bool pending;            /* a partition job is running */
    int error;               /* the job's failure, if it failed (negative MT_ERR_*) */
    float *rgb;              /* per input vertex colours of the shown k (owned) */
    uint32_t shown_k;        /* what the renderer has now: 0 = white */
} parts_t;

/* Spins the model about the vertical axis through its box centre. */
typedef struct turntable {
    float angle;         /* radians, current */
    float speed;         /* radians per second */
} turntable_t;

/* World resource: what the render system draws with and where captures go. */
typedef struct render_resource {
    render_t *renderer;
    uint32_t width, height;
    const char *capture_dir;   /* headless: write one PNG per frame here; NULL: none */
    uint32_t captured;         /* frames written so far */
    int error;                 /* first render/capture error (negative MT_ERR_*), 0 if none */
    char error_msg[512];
} render_resource_t;

/* World resource: the job threads (long work off the frame loop). */
typedef struct jobs_resource {
    jobs_t *jobs;
} jobs_resource_t;

/* Component ids of one world, registered by scene_register. */
typedef struct scene_components {
    ecs_comp_t transform;
    ecs_comp_t mesh;
    ecs_comp_t turntable;
    ecs_comp_t parts;
    ecs_comp_t render;
    ecs_comp_t jobs;
} scene_components_t;

/* Registers the components above and the systems of this module: turntable
 * (phase WIDGET) and render (phase RENDER). `sc` must outlive the world.
 * Returns 0 or a negative MT_ERR_*. */
int scene_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);
/* The parts module's share of scene_register (parts_t, jobs_resource_t, the jobs system). */
int scene_register_parts(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);

/* Creates the model entity from a loaded mesh (ownership moves into the
 * component; *m is zeroed). Returns the entity or ECS_ENTITY_NULL (then `d`
 * says why and *m is freed). */
ecs_entity_t scene_spawn_model(ecs_world_t *w, const scene_components_t *sc, mesh_t *m,
                               float turntable_speed, mt_diag_t *d);

/* Starts partitioning the model `e` on the job thread (see parts_t). Returns
 * 0, MT_ERR_BUSY (already pending or the pool is full) or MT_ERR_INVALID. */
int scene_request_parts(ecs_world_t *w, const scene_components_t *sc, ecs_entity_t e, uint32_t k, bool show);

/* Frees what the mesh components own; call before destroying the world
 * and after the job threads are gone. */
void scene_release(ecs_world_t *w, const scene_components_t *sc);

#endif
