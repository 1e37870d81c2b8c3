/* Example solver mod: the built-in "laplacian" solver, built as a shared object behind the plugin ABI. */
#include "solver/laplacian.h"
#include "solver/solver_abi.h"

/* This file proves the ABI of solver_abi.h end to end: meson builds it, with
 * the laplacian solver and the CHOLMOD wrapper linked in statically, into
 * morphtable-solver-laplacian.so, which `morphtable deform --solver-plugin
 * PATH --solver laplacian-plugin` loads. The solver is the built-in one under
 * another name (the registry refuses a plugin that reuses a built-in's name),
 * so its results are identical to `--solver laplacian` (tests/test_registry.c
 * checks that). A third-party mod needs only solver_abi.h: the same entry
 * point, returning its own vtable.
 *
 * Only the entry point is exported: the shared object is built with hidden
 * visibility and the static archives' symbols excluded (meson.build), so
 * nothing of it can clash with the host or with another plugin. */

#define MT_PLUGIN_EXPORT __attribute__((visibility("default")))

/* The vtable is filled on the first call (the host calls the entry point once,
 * on its main thread, at load time; see solver/registry.h). */
static mt_solver_vtable_t vtable;

MT_PLUGIN_EXPORT const mt_solver_vtable_t *morphtable_solver_entry(uint32_t host_abi_version);

MT_PLUGIN_EXPORT const mt_solver_vtable_t *morphtable_solver_entry(uint32_t host_abi_version)
{
    /* A plugin serves exactly the ABI it was compiled against; returning
     * NULL lets an older or newer host say so instead of misreading the
     * structs. */
    if (host_abi_version != MT_SOLVER_ABI_VERSION)
        return NULL;
    if (!vtable.name) {
        vtable = *solver_laplacian();
        vtable.name = "laplacian-plugin";
        vtable.description = "the built-in laplacian solver (Sorkine et al. 2004), loaded as an example plugin";
    }
    return &vtable;
}
