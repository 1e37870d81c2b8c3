/* The solver registry: built-in deformation solvers by name, and solver plugins loaded with dlopen. */
#ifndef MT_SOLVER_REGISTRY_H
#define MT_SOLVER_REGISTRY_H

#include "core/error.h"
#include "solver/solver_abi.h"

#include <stddef.h>
#include <stdint.h>

/* Built-in solvers, in this order: "laplacian" (Sorkine et al. 2004, the
 * thesis' solver; the default), "laplacian-rot" (rotation fix-up passes,
 * DESIGN §3.4) and "arap" (Sorkine & Alexa 2007). Plugins come after them, in
 * load order, and may not reuse any of their names.
 *
 * Threads: the built-in table is constant. Plugins are registered at start-up
 * on the main thread (solver_load_plugin, solver_load_plugins_from_args)
 * before any other thread asks for a solver, and unregistered at exit
 * (solver_unload_all) after every solver state is released and every other
 * thread that used one has stopped. Between the two, solver_find, solver_at,
 * solver_count and solver_list only read and are safe from any thread. None
 * of the registering functions is thread-safe. */

#define SOLVER_DEFAULT_NAME "laplacian"
/* At most this many plugins at once (a fixed table: loading allocates nothing). */
#define SOLVER_MAX_PLUGINS 16u

/* The solver called `name` (exact, case-sensitive), built in or loaded; NULL
 * for NULL, "" or an unknown name. The vtable stays valid until
 * solver_unload_all (built-ins: for ever). */
const mt_solver_vtable_t *solver_find(const char *name);

/* Number of solvers (built-ins + loaded plugins) and the i-th of them in the
 * order above; solver_at returns NULL for i >= solver_count(). */
uint32_t solver_count(void);
const mt_solver_vtable_t *solver_at(uint32_t i);
/* True when `vt` came from a plugin (benchmarks and messages say so). */
int solver_is_plugin(const mt_solver_vtable_t *vt);

/* Writes the solver names, comma-separated ("laplacian, laplacian-rot, arap,
 * my-mod"), into buf (always NUL-terminated when len > 0, truncated with
 * "..." when it does not fit) for usage and "unknown solver" messages.
 * Returns the length of the untruncated list, snprintf style. */
size_t solver_list(char *buf, size_t len);

/* Loads the solver plugin at `path`: dlopen(RTLD_NOW | RTLD_LOCAL), look up
 * MT_SOLVER_ENTRY_SYMBOL, call it with MT_SOLVER_ABI_VERSION and register the
 * vtable it returns. A path without a '/' means a file in the current
 * directory (never a search of the library path). `out` (may be NULL)
 * receives the registered vtable.
 *
 * Refusals, each with one line in `d` (may be NULL) that starts with
 * "solver plugin PATH: " and the object left unloaded:
 *   MT_ERR_INVALID      NULL or empty path
 *   MT_ERR_NOENT        no such file (errno text)
 *   MT_ERR_FORMAT       not a loadable shared object (the dynamic loader's text);
 *                       no MT_SOLVER_ENTRY_SYMBOL exported; a vtable without
 *                       bind, solve or release, or without a name
 *   MT_ERR_UNSUPPORTED  the entry point returned NULL for this ABI; the
 *                       vtable's abi_version is not MT_SOLVER_ABI_VERSION
 *                       ("... was built for solver ABI 2, this morphtable speaks 1")
 *   MT_ERR_INVALID      its solver name is taken by a built-in or a loaded plugin
 *   MT_ERR_LIMIT        SOLVER_MAX_PLUGINS are loaded already
 * Main thread, start-up only (see above). */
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

/* Checks that `vt` is usable: abi_version, a non-empty name, and the required
 * functions bind, solve and release. `what` names it in the message
 * ("solver plugin x.so", "built-in solver"). Returns 0, MT_ERR_UNSUPPORTED
 * (ABI) or MT_ERR_FORMAT. Thread-safe. */
int solver_vtable_check(const mt_solver_vtable_t *vt, const char *what, mt_diag_t *d);

#endif
