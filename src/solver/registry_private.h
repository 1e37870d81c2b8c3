/* Between the registry's two files (registry.c: the table and loading; plugins.c: installed plugins and probing). */
#ifndef MT_SOLVER_REGISTRY_PRIVATE_H
#define MT_SOLVER_REGISTRY_PRIVATE_H

#include "solver/registry.h"

/* solver_load_plugin, plus: with `expect_name`, a plugin whose solver has
 * another name is refused (MT_ERR_FORMAT); `abi_seen` (may be NULL) receives
 * the vtable's abi_version when a vtable was returned (else 0), also when it
 * is refused for it. */
int solver__load_plugin(const char *path, const char *expect_name, const mt_solver_vtable_t **out,
                        uint32_t *abi_seen, mt_diag_t *d);

#endif
