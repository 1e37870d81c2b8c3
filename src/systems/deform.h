/* The deform system (issue 4, DESIGN §3-4): what it publishes about the model's deformation, and the wanted state others write. */
#ifndef MT_SYSTEMS_DEFORM_H
#define MT_SYSTEMS_DEFORM_H

#include "systems/components.h"

/*
 * The deform system reads the model's Handle entities (components.h) every
 * frame and notices by itself when their set changed (phase ROI_BIND: it
 * binds the new set of ROIs on the job thread, or at once from a prebound
 * part); it evaluates the bound solvers when a handle moved (SOLVE) and
 * corrects the volume (VOLUME), writing the shown positions.
 *
 * Why handles are entities and not an array in this component: the touch
 * system makes and drops them with the fingers, the deform system only
 * reads them; with an array here, touch had to call deform's grab / move /
 * release functions (and did, 15 times), in the middle of its phase. As
 * entities, each side owns what it writes: touch the Handle components,
 * deform its bindings, which it rebuilds when it sees a different set (by
 * entity id, ordered by handle_t.index) and re-solves when a handle's
 * `moves` changed.
 *
 * Others do not call the deform system: they write the wanted state below
 * (the controls system: volume_want; the app: solver_want), which it
 * applies at the start of its phase, posting a notice when it cannot (an
 * open mesh has no volume to keep; an unknown solver).
 */

typedef struct deform_binding deform_binding_t; /* systems/deform.c */
typedef struct prebind_cache prebind_cache_t;   /* systems/deform.c */

/* The deform component of a model (added by world_spawn_model when the
 * deform system is registered). */
typedef struct deform {
    /* Wanted state, written by others, applied in phase ROI_BIND. */
    char solver_want[64];     /* a solver's registry name to switch to; "" keeps the one in use */
    bool volume_want;         /* volume preservation wanted on */
    uint32_t volume_request;  /* the control request that asked (its answer is written there), 0: none */

    /* Published every frame, for the renderer, the overlay and the report. */
    const void *solver;       /* mt_solver_vtable_t in use; NULL until the first bind (SOLVER_DEFAULT_NAME) */
    int solver_error;         /* MT_ERR_INVALID when the last solver_want named no solver, else 0 */
    uint32_t handle_count;    /* the model's handles this frame */
    uint32_t generation;      /* bumps whenever the set of handles (or what it is bound with) changes */
    uint32_t roi_generation;  /* the bound generation while handles are bound (| 1u << 31 while interim parts stand
                               * in for a binding on the job thread), else 0; changes with the ROIs */
    uint32_t roi_count;       /* ROIs of the bound handle set, or the interim parts' (0 while nothing is bound or a
                               * bind is stale) */
    uint8_t *roi_mask;        /* rest.vertex_count: 1 moves, 2 fixed ring, 0 elsewhere, for roi_generation */
    uint32_t prebound;        /* parts prebound (factored with their boundary fixed, waiting for a grab) */
    bool bind_pending;        /* a bind job is running */
    int error;                /* last bind failure (negative MT_ERR_*), 0 if none */
    char error_msg[600];
    double last_bind_wait;    /* seconds from the handle change to the bound result */
    bool last_bind_prebound;  /* the last bind took the prebound fast path */
    bool last_bind_rehandled; /* ... and put the handles on the part's own ROI (no ROI built) */
    uint32_t last_solves;     /* ROIs solved in the last frame that solved (a still, settled part is not) */
    uint32_t last_interim;    /* parts the last grab bent in its frame while its merged ROI bound */
    uint32_t last_interim_deferred; /* ... of which the job thread added the handles (the fingers had not moved) */
    bool dirty;               /* the shown positions lag the handles: the solve runs this frame */

    /* Volume preservation (issue 5, DESIGN §4): after every solve, one λ per
     * ROI restores the whole closed mesh's volume. The solvers never see the
     * corrected positions (thesis fig. 3.12): they are written to the shown
     * mesh only, so switching off shows the uncorrected shape at once. */
    bool volume_on;
    double volume_rest;       /* V0 */
    double volume_shown;      /* volume of what is shown now */
    uint32_t volume_status;   /* volume_status_t of the last correction */
    int volume_error;         /* why the last volume_want could not be met (negative MT_ERR_*), 0 if none */
    char volume_error_msg[600];

    /* The deform system's own. */
    double change_time;           /* when the handle set last changed */
    uint32_t applied_generation;  /* bound generation whose ROIs `current` holds (0: rest) */
    ecs_entity_t set[HANDLE_MAX]; /* the handle set seen last, in index order */
    deform_binding_t *bound;      /* ROIs + solver states for `bound->generation`, or NULL */
    prebind_cache_t *prebind;     /* single parts factored in the background */
    /* While a merged ROI binds on the job thread (fingers on parts that touch,
     * Algorithm 3.1 joins them): each prebound part under fingers, bound with
     * its own fingers for the pending generation, solved and shown meanwhile. */
    deform_binding_t *interim[HANDLE_MAX];
    uint32_t interim_count;
    uint32_t interim_generation; /* the generation the interim was last tried for */
    void *volume_mesh;            /* volume_mesh_t, made when first switched on */
    uint8_t *welded_mark;         /* topology.welded_count scratch for roi_mask */
    double closed_volume;         /* |V| of the rest mesh when closed, 0 when open; valid with closed_volume_known */
    bool closed_volume_known;
} deform_t;

/* Registers the deform component and the systems roi_bind and prebind
 * (phase ROI_BIND), solve (SOLVE) and volume (VOLUME). Returns 0 or a
 * negative MT_ERR_*. */
int deform_register(ecs_world_t *w, scene_components_t *sc, mt_diag_t *d);

#endif
