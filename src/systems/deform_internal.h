/* The deform systems' shared inside: the binding (deform.c) and the prebound parts (deform_prebind.c). */
#ifndef MT_SYSTEMS_DEFORM_INTERNAL_H
#define MT_SYSTEMS_DEFORM_INTERNAL_H

#include "systems/deform.h"

#include "solver/roi.h"
#include "solver/volume.h"

/* One part bound with only its ring fixed (no handles), waiting for a grab. */
typedef struct prebound {
    uint32_t part;
    roi_set_t rois;   /* one ROI: the part and its ring */
    void *state;      /* bound with no handles */
    volume_state_t *vstate; /* the volume correction's, bound with no handles (Volume on), else NULL */
    uint64_t used;    /* LRU clock */
} prebound_t;

/* A bound set of ROIs for one generation of the handle set. Built on the job
 * thread, installed and used on the frame thread only. */
struct deform_binding {
    uint32_t generation;
    const mt_solver_vtable_t *vt;
    roi_set_t rois;
    void **states;        /* rois.count solver states */
    float **solved;       /* rois.count arrays of n×3 */
    float **t_local;      /* rois.count arrays of handle_count×3 */
    float *t_request;     /* handle requests ×3, request order */
    ecs_entity_t *handle_of; /* handle request -> handle entity */
    uint32_t *moves_seen; /* handle request -> its handle_t.moves at the last solve */
    uint32_t handle_count;
    prebound_t *taken;    /* rois.count: the prebound entry a state came from (its part and ROI;
                           * state/vstate NULL: they are states[r]/vstates[r]), zeroed if none */
    uint32_t prebind_epoch; /* prebind_cache_t.epoch when they were taken */
    bool rehandled;       /* `rois` is the prebound part's own set with the handles put on it
                           * (roi_set_rehandle): it goes back with the state */
    volume_state_t **vstates; /* rois.count, when bound with volume preservation */
    volume_set_t *vset;
    float **corrected;        /* rois.count arrays of n×3: v'' (never fed back to the solver) */
    bool fresh;               /* `solved` holds this frame's solve; the volume system shows it */
    uint32_t settle_left;     /* frames an iterative solver may still solve after the last move */
    bool scaled;              /* the states know the closed mesh's volume (solver_set_volume_scale) */
    float **previous;         /* rois.count arrays of n×3: the last solve, to tell a repeat (settling) */
    float **t_solved;         /* rois.count arrays of handle_count×3: the translations of the last solve */
    uint8_t *still;           /* rois.count: the last solve had nothing more to give for its translations */
    double seconds_handles;   /* prebound: what set_handles took (wall), for the log */
    bool handles_pending;     /* an interim part whose set_handles runs on the job thread (deform_interim.c):
                               * the frame thread neither solves nor frees it until the job's done */
    bool retire_when_done;    /* ... retired meanwhile: the job's done gives it back */
    bool unmoved;             /* every state is at its rest pose (bound, or rewound and warm-started from rest)
                               * and none was solved since: a solve for zero translations would give rest */
    float *blend_from;        /* rest.vertex_count×3: the pose shown when it took over from interim parts */
    uint32_t blend_left;      /* frames of the hand-over's fade still to show (deform.c show) */
};

/* Frees a binding and everything it owns (prebound states included: see
 * prebind_retire for giving them back). NULL-safe. */
void binding_free(deform_binding_t *b);
/* Allocates the per-ROI buffers of a binding whose `rois` are built. */
int binding_alloc(deform_binding_t *b, const ecs_entity_t *handles);
/* The volume correction of one ROI, each vertex labelled with its part; any thread. */
int roi_volume_bind(const volume_mesh_t *vm, const partition_result_t *parts, const roi_t *roi,
                    volume_state_t **out, mt_diag_t *d);

/* A warm-started solver's states put at the pose shown (clears `unmoved`
 * where that pose is not the ROI's rest). */
void warm_from_shown(deform_binding_t *b, const mesh_component_t *mc);
/* Volume states for every ROI of `b` (any thread). */
int binding_attach_volume(deform_binding_t *b, const volume_mesh_t *vm, const partition_result_t *parts,
                          mt_diag_t *d);

/* ---- deform_interim.c ---- */

/* Each prebound part under the fingers of a handle set whose merged ROI
 * binds on the job thread bends on its own ROI meanwhile (df->interim). */
void interim_start(ecs_world_t *w, const scene_components_t *sc, deform_t *df, ecs_entity_t entity,
                   const mesh_component_t *mc, const partition_result_t *parts, const mt_solver_vtable_t *vt,
                   const volume_mesh_t *vm, const roi_handle_t *handles, const ecs_entity_t *entities, uint32_t n);
/* The interim parts back to the cache (their warm start rewound), as a
 * release gives them; one whose handles the job thread still adds goes back
 * when that job is done. What they showed stays until the next show. */
void interim_retire(deform_t *df);

/* ---- deform_prebind.c ---- */

/* A part's prebinding is in flight on the job thread. */
bool prebind_busy(const prebind_cache_t *c);

/* The same-frame path: when every ROI of the new handle set is a prebound
 * part, a binding made of those states (their handles not yet set); NULL if not. */
deform_binding_t *bind_from_prebound(deform_t *df, const roi_desc_t *rd, const ecs_entity_t *handles,
                                     const mt_solver_vtable_t *vt);
/* Every handle of `rd` on one prebound part, each disc inside it: the part's
 * state on its own ROI with the handles put on (roi_set_rehandle); NULL if not. */
deform_binding_t *bind_prebound_part(deform_t *df, const roi_desc_t *rd, const ecs_entity_t *handles,
                                     const mt_solver_vtable_t *vt);
/* Adds the handle constraints to a binding's prebound states; any thread. */
int prebound_set_handles(deform_binding_t *b, mt_diag_t *d);
/* Whether prebound_set_handles of `b` fits in the frame that consumed the touch. */
bool prebound_fits_frame(const deform_binding_t *b);
/* Prebind (phase ROI_BIND, after bind): one part at a time on the job thread. */
void prebind_system(ecs_world_t *w, void *user, double dt);
/* Parts prebound and waiting for a grab (0 for NULL). */
uint32_t prebind_count(const prebind_cache_t *c);
/* Done with binding `b` (released, replaced, stale): the prebound states it
 * took go back to the cache, their warm start rewound, where the cache is
 * still for them; the others are freed and their parts prebound anew. Then
 * frees `b`. NULL-safe. Frame thread. */
void prebind_retire(deform_t *df, deform_binding_t *b);
/* The same, but nothing goes back (a set_handles that failed): the parts are
 * prebound anew. */
void prebind_drop(deform_t *df, deform_binding_t *b);
/* Frees the prebound parts' cache of one model. */
void prebind_destroy(prebind_cache_t **c);

#endif
