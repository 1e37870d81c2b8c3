/* Test plugin built for another solver ABI (version 2): the host must refuse it. */
#include "solver/solver_abi.h"

/* The vtable is complete and named so that only abi_version is wrong. A
 * careless plugin returns it whatever the host asks for, so the refusal
 * has to come from the host's check of abi_version. */

static int toy_bind(const mt_solver_roi_t *roi, const mt_solver_options_t *opt, void **state, char *err,
                size_t err_len)
{
    *state = NULL;
    return 0;
}

static int toy_solve(void *state, const float *t, float *out, char *err, size_t err_len)
{
    return 0;
}

static void toy_release(void *state)
{
}

static const mt_solver_vtable_t vtable = {
    .abi_version = MT_SOLVER_ABI_VERSION + 1u,
    .name = "test-bad-abi",
    .description = "test plugin that claims solver ABI version 2",
    .bind = toy_bind,
    .solve = toy_solve,
    .release = toy_release,
};

__attribute__((visibility("default"))) const mt_solver_vtable_t *morphtable_solver_entry(uint32_t host_abi_version);

__attribute__((visibility("default"))) const mt_solver_vtable_t *morphtable_solver_entry(uint32_t host_abi_version)
{
    return &vtable;
}
