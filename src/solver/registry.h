/* The solver registry: built-in deformation solvers by name, solver plugins loaded with dlopen, installed plugins found by name, and the checked calls every host uses. */
#ifndef MT_SOLVER_REGISTRY_H
#define MT_SOLVER_REGISTRY_H

#include "core/error.h"
#include "solver/solver_abi.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Built-in solvers, in this order: "laplacian" (Sorkine et al. 2004, the
 * thesis' solver), "laplacian-rot" (rotation fix-up passes,
 * DESIGN §3.4), "arap" (Sorkine & Alexa 2007, hard constraints) and
 * "arap-reach" (ARAP with soft, reach-limited handles and a volume term,
 * docs/deformation.md; the default). Plugins come after them, in load order, and may not
 * reuse any of their names.
 *
 * Threads: the built-in table is constant. Plugins are registered at start-up
 * on the main thread (solver_load_plugin, solver_load_plugins_from_args,
 * solver_resolve) before any other thread asks for a solver, and unregistered
 * at exit (solver_unload_all) after every solver state is released and every
 * other thread that used one has stopped. Between the two, solver_find,
 * solver_at, solver_count, solver_list, solver_is_plugin, solver_plugin_path
 * and the checked calls only read and are safe from any thread. None of the
 * registering functions is thread-safe. */

/* The default (issue 13): ARAP with soft, reach-limited handles and a volume
 * term, docs/deformation.md. tests/test_posing.c fails if it changes. */
#define SOLVER_DEFAULT_NAME "arap-reach"
/* At most this many plugins at once (a fixed table: loading allocates nothing). */
#define SOLVER_MAX_PLUGINS 16u
/* A solver name: 1..SOLVER_NAME_MAX characters of [A-Za-z0-9._-]. */
#define SOLVER_NAME_MAX 64u
#define SOLVER_PATH_MAX 4096u

/* The solver called `name` (exact, case-sensitive), built in or loaded; NULL
 * for NULL, "" or an unknown name. The vtable stays valid until
 * solver_unload_all (built-ins: for ever). Installed plugins that are not
 * loaded yet are not found here: see solver_resolve. */
const mt_solver_vtable_t *solver_find(const char *name);

/* Number of solvers (built-ins + loaded plugins) and the i-th of them in the
 * order above; solver_at returns NULL for i >= solver_count(). */
uint32_t solver_count(void);
const mt_solver_vtable_t *solver_at(uint32_t i);
/* True when `vt` came from a plugin (benchmarks and messages say so). */
bool solver_is_plugin(const mt_solver_vtable_t *vt);
/* The file a loaded plugin's vtable came from (as given to
 * solver_load_plugin); NULL for built-ins and unknown pointers. */
const char *solver_plugin_path(const mt_solver_vtable_t *vt);

/* Writes the solver names, comma-separated ("laplacian, laplacian-rot, arap,
 * my-mod"), into buf (always NUL-terminated when len > 0, truncated with
 * "..." when it does not fit) for usage and "unknown solver" messages.
 * Returns the length of the untruncated list, snprintf style. */
size_t solver_list(char *buf, size_t len);

/* True for a usable solver name (see SOLVER_NAME_MAX): command-line words that
 * can also be file names (NAME.so) and never a path. Thread-safe. */
bool solver_name_valid(const char *name);

/* Loads the solver plugin at `path`: dlopen(RTLD_NOW | RTLD_LOCAL), look up
 * MT_SOLVER_ENTRY_SYMBOL, call it with MT_SOLVER_ABI_VERSION and register the
 * vtable it returns. A path without a '/' means a file in the current
 * directory (never a search of the library path). `out` (may be NULL)
 * receives the registered vtable.
 *
 * Refusals, each with one line in `d` (may be NULL) that starts with
 * "solver plugin PATH: " (or "solver plugin PATH was built for ...") and the
 * object left unloaded:
 *   MT_ERR_INVALID      NULL or empty path
 *   MT_ERR_NOENT        no such file (errno text)
 *   MT_ERR_FORMAT       not a loadable shared object (the dynamic loader's text);
 *                       no MT_SOLVER_ENTRY_SYMBOL exported; a vtable without
 *                       bind, solve or release, or without a valid name
 *   MT_ERR_UNSUPPORTED  the entry point returned NULL for this ABI; the
 *                       vtable's abi_version is not MT_SOLVER_ABI_VERSION
 *                       ("... was built for solver ABI 2, this morphtable speaks 1")
 *   MT_ERR_INVALID      its solver name is taken by a built-in or a loaded plugin
 *   MT_ERR_LIMIT        SOLVER_MAX_PLUGINS are loaded already
 * A crash inside the plugin's initialisers or entry point cannot be caught:
 * solver_probe runs the same load in a child process. Main thread, start-up
 * only (see above). */
int solver_load_plugin(const char *path, const mt_solver_vtable_t **out, mt_diag_t *d);

/* For the commands that take `--solver-plugin PATH` (repeatable; also
 * `--solver-plugin=PATH`): loads every plugin named in argv[first..argc-1],
 * in order, so that a later `--solver NAME` can name one whatever the order of
 * the flags. The caller's own parser still has to step over these flags.
 * Returns the number of plugins loaded, MT_ERR_USAGE when the flag has no
 * value (d: "--solver-plugin needs a PATH"), or the first refusal of
 * solver_load_plugin (the plugins loaded before it stay loaded until
 * solver_unload_all). Main thread, start-up only. */
int solver_load_plugins_from_args(int argc, char **argv, int first, mt_diag_t *d);

/* Unregisters and dlcloses every plugin (newest first). Every vtable and
 * state obtained from a plugin is invalid afterwards, so call it last, after
 * the states are released. Safe to call more than once and with nothing
 * loaded. Main thread only. */
void solver_unload_all(void);

/* Checks that `vt` is usable: abi_version, a valid name, and the required
 * functions bind, solve and release. `what` names it in the message
 * ("solver plugin x.so", "built-in solver"). Returns 0, MT_ERR_UNSUPPORTED
 * (ABI) or MT_ERR_FORMAT. Thread-safe. */
int solver_vtable_check(const mt_solver_vtable_t *vt, const char *what, mt_diag_t *d);

/* ---- installed plugins (src/solver/plugins.c) -----------------------------
 *
 * A plugin is installed by copying it, as NAME.so for its solver NAME, into
 * one of the search folders, most important first:
 *   1. $XDG_DATA_HOME/morphtable/solvers (~/.local/share/morphtable/solvers
 *      when XDG_DATA_HOME is unset, empty or relative; none without HOME),
 *   2. $libdir/morphtable/solvers of the build's prefix (MT_SOLVER_SYSTEM_DIR,
 *      set by meson.build; where `meson install` puts the example plugin).
 * Installed plugins are NOT loaded at start: a stray or broken .so in those
 * folders never runs unless it is named. `--solver NAME` (and the kiosk's
 * `solver = NAME`) loads NAME.so from the first folder that has it, the first
 * time that name is asked for (solver_resolve); `morphtable solvers` lists
 * them, loading each in a child process (solver_probe). */

#define SOLVER_SEARCH_DIRS 2u

typedef enum solver_source {
    SOLVER_SOURCE_BUILTIN,      /* compiled in */
    SOLVER_SOURCE_COMMAND_LINE, /* --solver-plugin PATH, the kiosk's solver_plugin */
    SOLVER_SOURCE_USER,         /* $XDG_DATA_HOME/morphtable/solvers */
    SOLVER_SOURCE_SYSTEM,       /* $libdir/morphtable/solvers */
} solver_source_t;

/* "built-in", "command line", "user", "system". Thread-safe. */
const char *solver_source_name(solver_source_t s);

typedef struct solver_dir {
    char path[SOLVER_PATH_MAX];
    solver_source_t source;
} solver_dir_t;

/* Fills dirs with the search folders in order (whether they exist or not)
 * and returns how many (1 or 2: the user folder is left out without
 * XDG_DATA_HOME and HOME). Reads the environment: main thread. */
uint32_t solver_search_path(solver_dir_t dirs[SOLVER_SEARCH_DIRS]);

/* The file `name` resolves to: the first search folder's NAME.so that exists
 * (a regular file or a link to one). Returns true and writes the path into
 * path (SOLVER_PATH_MAX bytes), or false for an invalid name or none found.
 * Main thread (environment). */
bool solver_installed_file(const char *name, char path[SOLVER_PATH_MAX]);

/* The solver to run for `name`: NULL gives the default; then a built-in or
 * loaded solver of that name; then NAME.so from the search folders, loaded
 * and registered now (its solver must be called NAME). Returns 0 with *out
 * set, or with one line in `d`:
 *   MT_ERR_USAGE   `name` is not a valid solver name
 *   MT_ERR_NOENT   no solver of that name anywhere ("unknown solver 'x'
 *                  (available: laplacian, ...; installed: ...)")
 *   the refusal of solver_load_plugin for an installed file that does not
 *   load (MT_ERR_FORMAT also for a file whose solver has another name)
 * The command line maps USAGE and NOENT to exit status 2 (a wrong name) and
 * the others to 1 (a broken file). Main thread, start-up only. */
int solver_resolve(const char *name, const mt_solver_vtable_t **out, mt_diag_t *d);

/* What loading a plugin file would give, found out without risking the
 * caller: solver_probe loads it in a child process (fork) exactly as
 * solver_load_plugin would -- with `expect_name` (may be NULL), also
 * requiring its solver to have that name -- and reports back. The child's
 * stdout and stderr go to /dev/null. A plugin that crashes or does not
 * finish loading within SOLVER_PROBE_TIMEOUT_MS is reported as such (the
 * child is killed). Nothing is registered in the caller. */
#define SOLVER_PROBE_TIMEOUT_MS 5000
typedef struct solver_probe {
    int error;                        /* 0: it loads; else the refusal's MT_ERR_* (MT_ERR_IO: crashed, hung) */
    uint32_t abi_version;             /* its vtable's abi_version; 0 when no vtable was reached */
    char name[SOLVER_NAME_MAX + 1];   /* its solver's name; "" when unknown */
    char description[256];
    char message[512];                /* error != 0: the one-line reason */
} solver_probe_t;
/* Returns out->error. Main thread of a process with no other threads (fork). */
int solver_probe(const char *path, const char *expect_name, solver_probe_t *out);

/* The installed plugin files of folder `dir`: every "*.so" entry that is a
 * regular file (or a link to one), sorted by name, as full paths in *paths
 * (one malloc'd array of *count strings, free with solver_paths_free). A
 * missing folder gives 0 files and 0. Returns 0, MT_ERR_IO (unreadable
 * folder, with d) or MT_ERR_NOMEM. */
int solver_dir_scan(const char *dir, char ***paths, uint32_t *count, mt_diag_t *d);
void solver_paths_free(char **paths, uint32_t count);

/* ---- checked calls ---------------------------------------------------------
 *
 * Every host (the deform system, `morphtable deform`) binds and solves
 * through these, so a misbehaving solver is recognised in one place: an error
 * return, a non-finite position, or -- for plugins -- a result shorter or
 * longer than n×3 floats. The result buffer of a solve must hold
 * solver_result_floats(n) floats: a guard zone follows the n×3 positions. For
 * plugins, the n×3 floats are first filled with a NaN marker (so an entry
 * left unwritten is told apart from one computed as NaN) and the guard zone
 * with a pattern that must survive; built-in solvers are trusted not to
 * write out of bounds and only get the finiteness check. Thread-safe as the
 * solver's own functions are (see solver_abi.h: one state, one thread at a
 * time). */

#define SOLVER_RESULT_GUARD 16u
static inline size_t solver_result_floats(uint32_t n)
{
    return 3 * (size_t)n + SOLVER_RESULT_GUARD;
}

/* vt->bind. On failure *state is NULL (whatever the solver left there) and
 * `d` says "solver 'NAME' cannot bind an ROI of N vertices (H handles): ...".
 * Returns 0, the built-in's own MT_ERR_* code, or MT_ERR_INVALID for a
 * plugin's failure. */
int solver_bind_checked(const mt_solver_vtable_t *vt, const mt_solver_roi_t *roi, const mt_solver_options_t *opt,
                        void **state, mt_diag_t *d);

/* vt->solve for an ROI of n vertices into out (solver_result_floats(n)
 * floats), then the checks above. Returns 0 or, with `d` naming the solver and
 * the first bad vertex, the built-in's MT_ERR_* code / MT_ERR_INVALID (an
 * error return, a non-finite position) or MT_ERR_RANGE (wrong-sized result).
 * On failure out holds garbage. Allocates nothing: per-frame safe. */
int solver_solve_checked(const mt_solver_vtable_t *vt, void *state, uint32_t n, const float *t, float *out,
                         mt_diag_t *d);

#endif
