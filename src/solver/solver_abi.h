/* The solver plugin ABI: one versioned vtable per deformation solver, built in or loaded with dlopen. */
#ifndef MT_SOLVER_ABI_H
#define MT_SOLVER_ABI_H

/* This header is the whole contract between morphtable and a solver mod: it
 * depends on nothing but <stdint.h>, so a plugin can be built against it
 * alone. Bump MT_SOLVER_ABI_VERSION on any change of the structs below; the
 * host refuses a plugin whose vtable has another abi_version. */

#include <stddef.h>
#include <stdint.h>

#define MT_SOLVER_ABI_VERSION 1u
/* The one symbol a plugin exports:
 *   const mt_solver_vtable_t *morphtable_solver_entry(uint32_t host_abi_version);
 * It may return NULL when it cannot serve that host version. */
#define MT_SOLVER_ENTRY_SYMBOL "morphtable_solver_entry"

/* Vertex roles inside an ROI. */
enum {
    MT_SOLVER_FREE = 0,     /* unknown: solved for */
    MT_SOLVER_BOUNDARY = 1, /* fixed at its rest position (the ring around the ROI) */
    MT_SOLVER_HANDLE = 2,   /* moved rigidly with its handle's translation */
};

/* One region of interest in local indexing 0..n-1 (the host maps to and from
 * mesh vertices). Positions are n×3 floats, the 1-ring of every FREE or HANDLE
 * vertex lies inside the ROI (BOUNDARY vertices close it off), `faces` are the
 * triangles whose three corners are ROI vertices (for cotangent weights). */
typedef struct mt_solver_roi {
    uint32_t n;
    const float *rest;            /* n×3 rest positions */
    const uint32_t *nbr_offset;   /* n+1: CSR 1-ring neighbours, local ids, sorted */
    const uint32_t *nbr;
    uint32_t face_count;
    const uint32_t *faces;        /* face_count×3 local ids */
    const uint8_t *role;          /* n: MT_SOLVER_* */
    const uint32_t *handle_of;    /* n: handle id for MT_SOLVER_HANDLE vertices, else UINT32_MAX */
    uint32_t handle_count;        /* handles 0..handle_count-1, each with >= 1 vertex */
} mt_solver_roi_t;

enum { MT_SOLVER_WEIGHTS_UNIFORM = 0, MT_SOLVER_WEIGHTS_COTAN = 1 };

/* Options; zero = defaults. A solver ignores what does not apply to it. */
typedef struct mt_solver_options {
    uint32_t weights;        /* MT_SOLVER_WEIGHTS_*; 0 = uniform (thesis) */
    uint32_t soft_handles;   /* 0: hard constraints (eliminated); 1: soft rows with handle_weight */
    float handle_weight;     /* soft handles: 0 = 100 */
    uint32_t iterations;     /* arap: local/global iterations per solve; 0 = default */
    uint32_t passes;         /* laplacian-rot: rotation fix-up passes; 0 = default */
    uint32_t threads;        /* worker threads a solver may use; 0 = 1 */
} mt_solver_options_t;

/* Statistics a solver may report (benchmarks, the deform JSON). */
typedef struct mt_solver_stats {
    double seconds_assemble, seconds_analyze, seconds_factorize, seconds_response;
    size_t factor_nonzeros;
    uint32_t iterations_run;      /* last solve */
} mt_solver_stats_t;

/* Return codes of the vtable functions: 0, or negative (a message is put in
 * err, at most err_len bytes, one line). The host maps them to its own errors. */
typedef struct mt_solver_vtable {
    uint32_t abi_version;    /* = MT_SOLVER_ABI_VERSION the plugin was built with */
    const char *name;        /* e.g. "laplacian"; unique */
    const char *description; /* one line */
    /* Precompute for this ROI (assembly, factorization, handle responses).
     * *state is the solver's; it is passed back to the functions below. */
    int (*bind)(const mt_solver_roi_t *roi, const mt_solver_options_t *opt, void **state, char *err,
                size_t err_len);
    /* Positions of every ROI vertex (n×3) for the handle translations
     * `t` (handle_count×3, relative to rest). Boundary vertices come back at
     * rest, handle vertices at rest + t. Called every frame: must not allocate. */
    int (*solve)(void *state, const float *t, float *out, char *err, size_t err_len);
    /* Optional (NULL = the host binds again): replaces the handle set of a
     * bound ROI -- `handle_of` (n entries, UINT32_MAX = not a handle) over the
     * same vertices, BOUNDARY vertices unchanged -- without refactoring: the
     * prebinding path of DESIGN §3.3 (a part is factored with only its
     * boundary fixed; handles are added as constraints, e.g. by a Schur
     * complement with the few columns K⁻¹Cᵀ). */
    int (*set_handles)(void *state, const uint32_t *handle_of, uint32_t handle_count, char *err,
                       size_t err_len);
    /* Optional (NULL): statistics of the last bind/solve. */
    void (*stats)(const void *state, mt_solver_stats_t *out);
    /* Frees the state; NULL-safe. */
    void (*release)(void *state);
} mt_solver_vtable_t;

typedef const mt_solver_vtable_t *(*mt_solver_entry_fn)(uint32_t host_abi_version);

#endif
