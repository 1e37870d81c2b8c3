/* The solver plugin ABI: one versioned vtable per deformation solver, built in or loaded with dlopen. */
#ifndef MT_SOLVER_ABI_H
#define MT_SOLVER_ABI_H

/*
 * This header is the whole contract between morphtable and a solver mod. It
 * needs nothing but the C standard headers below, so a plugin builds against
 * it alone; it is installed as <prefix>/include/morphtable/solver_abi.h with
 * the pkg-config file morphtable-solver.pc (docs/solver-mods.md):
 *
 *     cc -shared -fPIC -O2 $(pkg-config --cflags morphtable-solver) -o my-solver.so my-solver.c -lm
 *
 * A plugin exports one function, morphtable_solver_entry (below), that
 * returns its vtable. Everything else about it is in the comments of this
 * file; a plugin that keeps to them runs in the app, the kiosk and the batch
 * tools alike.
 *
 * Versioning. MT_SOLVER_ABI_VERSION is bumped on any change of the layout or
 * the meaning of the structs and functions below; comments and new macros
 * that change neither keep it. The host calls the entry point with its own
 * version; a plugin serves exactly the version it was compiled against and
 * returns NULL for any other, and the host also refuses a vtable whose
 * abi_version differs from its own ("built for solver ABI 2, this morphtable
 * speaks 1"). abi_version is the first member in every version, so that check
 * is safe whatever the plugin was built with. Rebuild a plugin against the new
 * header when the version moves.
 *
 * Coordinates and units. Every position is three floats x, y, z in MODEL
 * space: the coordinates of the mesh file as loaded (right-handed), in the
 * mesh's own units, before the model matrix the user turns and moves the
 * model with. A handle translation t_h is a displacement from the REST
 * position in the same space and units: a finger that drags a handle 0.1
 * model units along +y gives t_h = (0, 0.1, 0) whatever the camera or the
 * widget did. Arrays of vertices are "n×3": vertex i at [3i], [3i+1], [3i+2].
 *
 * Threads. The entry point is called once per load, on the main thread,
 * before any other function. bind, set_handles, solve, stats and release may
 * then be called from any of the host's threads: in the app, bind runs on the
 * job thread and solve on the frame thread, and a state bound on one thread
 * is used and released on another (handed over with the host's own
 * synchronisation, so the plugin needs none for it). Calls on the SAME state
 * never overlap. Calls on DIFFERENT states may run at the same time (a new
 * ROI is bound on the job thread while the frame thread solves the current
 * one; separate ROIs may be solved in parallel), so a plugin must not write
 * global or static data without its own locking. Do not start threads from
 * the entry point; a solver may use up to mt_solver_options_t.threads worker
 * threads of its own inside bind or solve, joined before it returns.
 *
 * Lifetimes. Everything the host passes in (the ROI and its arrays, the
 * options, the translations t, the err buffer) is valid only during that one
 * call: copy what the state needs. `out` belongs to the host; write it during
 * solve and keep no pointer to it. The state belongs to the plugin from a
 * successful bind until release, which the host calls exactly once for it.
 * The vtable and its strings must stay valid and unchanged until the plugin
 * is unloaded (static storage); the host unloads a plugin only after
 * releasing every state it bound.
 *
 * Errors. Each function that can fail returns 0, or any negative int with one
 * line of text in `err` (at most err_len bytes including the NUL, no newline:
 * snprintf(err, err_len, ...)) saying what failed and, when it helps, why.
 * The host prefixes it with the solver's name. A bind that fails leaves
 * *state NULL and frees what it allocated; the host never calls release for
 * it. A plugin must never abort, exit or print: the error return is the only
 * way to complain.
 *
 * What the host does with failures. A bind, set_handles or solve that
 * returns an error, a solve that leaves any output non-finite (NaN or
 * infinity), and a solve that writes fewer or more than n×3 floats (the host
 * fills `out` with a marker and keeps a guard zone after it to tell) drop the
 * plugin for the rest of the session with a notice to the user; the built-in
 * default solver takes over. A crash inside a plugin cannot be caught in the
 * host's process: it takes the app down (the kiosk's systemd unit restarts
 * it). Test a plugin with `morphtable deform` before it goes on the table.
 */

#include <stddef.h>
#include <stdint.h>

#define MT_SOLVER_ABI_VERSION 1u
/* The one symbol a plugin exports (declared at the end of this file). */
#define MT_SOLVER_ENTRY_SYMBOL "morphtable_solver_entry"

/* Vertex roles inside an ROI. */
enum {
    MT_SOLVER_FREE = 0,     /* unknown: solved for */
    MT_SOLVER_BOUNDARY = 1, /* fixed at its rest position (the ring around the ROI) */
    MT_SOLVER_HANDLE = 2,   /* moved rigidly with its handle's translation */
};

/* One region of interest in local indexing 0..n-1 (the host maps to and from
 * mesh vertices). The 1-ring of every FREE or HANDLE vertex lies inside the
 * ROI; BOUNDARY vertices close it off, and their neighbour lists hold only
 * their neighbours inside the ROI. `faces` are the triangles whose three
 * corners are ROI vertices (for cotangent weights). */
typedef struct mt_solver_roi {
    uint32_t n;
    const float *rest;            /* n×3 rest positions, model space */
    const uint32_t *nbr_offset;   /* n+1: CSR 1-ring neighbours, local ids, sorted */
    const uint32_t *nbr;          /* nbr_offset[n] entries; symmetric between FREE/HANDLE vertices */
    uint32_t face_count;
    const uint32_t *faces;        /* face_count×3 local ids */
    const uint8_t *role;          /* n: MT_SOLVER_* */
    const uint32_t *handle_of;    /* n: handle id for MT_SOLVER_HANDLE vertices, else UINT32_MAX */
    uint32_t handle_count;        /* handles 0..handle_count-1, each with >= 1 vertex; 0 when prebinding */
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

typedef struct mt_solver_vtable {
    uint32_t abi_version;    /* = MT_SOLVER_ABI_VERSION the plugin was built with; first, always */
    /* 1..64 characters of [A-Za-z0-9._-], unique among the loaded solvers;
     * what --solver NAME and the kiosk's `solver` key select. An installed
     * plugin's file is NAME.so (docs/solver-mods.md). */
    const char *name;
    const char *description; /* one line, for `morphtable solvers` */
    /* Precompute for this ROI (assembly, factorization, handle responses) and
     * return the state in *state; it is passed back to the functions below.
     * Required. May take long: the app calls it off the frame thread. */
    int (*bind)(const mt_solver_roi_t *roi, const mt_solver_options_t *opt, void **state, char *err,
                size_t err_len);
    /* Writes the positions of all n ROI vertices (n×3, model space) into
     * `out` for the handle translations `t` (handle_count×3, from rest).
     * BOUNDARY vertices come back at rest, HANDLE vertices at rest + t of
     * their handle (hard constraints), FREE vertices wherever the solver puts
     * them. Called every frame a handle moved, on the frame thread: it must
     * not allocate, block or take long. Required. */
    int (*solve)(void *state, const float *t, float *out, char *err, size_t err_len);
    /* Optional (NULL = the host binds again): replaces the handle set of a
     * bound ROI -- `handle_of` (n entries, UINT32_MAX = not a handle) over the
     * same vertices, BOUNDARY vertices unchanged -- without refactoring: the
     * prebinding path of DESIGN §3.3 (a part is factored with only its
     * boundary fixed; handles are added as constraints, e.g. by a Schur
     * complement with the few columns K⁻¹Cᵀ). Solvers that have it are bound
     * with handle_count = 0 right after load, one part at a time. */
    int (*set_handles)(void *state, const uint32_t *handle_of, uint32_t handle_count, char *err,
                       size_t err_len);
    /* Optional (NULL): statistics of the last bind/solve. */
    void (*stats)(const void *state, mt_solver_stats_t *out);
    /* Frees the state; NULL-safe. Required. */
    void (*release)(void *state);
} mt_solver_vtable_t;

typedef const mt_solver_vtable_t *(*mt_solver_entry_fn)(uint32_t host_abi_version);

/* Marks the entry point exported even when the plugin is built with
 * -fvisibility=hidden (recommended: then nothing else of it can clash with
 * the host or another plugin). */
#if defined(__GNUC__) || defined(__clang__)
#define MT_SOLVER_EXPORT __attribute__((visibility("default")))
#else
#define MT_SOLVER_EXPORT
#endif

/* What a plugin defines: returns its vtable (static storage) when it serves
 * `host_abi_version`, else NULL. Called once per load, on the main thread. */
MT_SOLVER_EXPORT const mt_solver_vtable_t *morphtable_solver_entry(uint32_t host_abi_version);

#endif
