/* Test plugins, one per -DVARIANT_*: a NULL vtable, missing functions, a taken name, a valid toy solver. */
#include "solver/solver_abi.h"

#include <stdlib.h>
#include <string.h>

/* VARIANT_GOOD / VARIANT_GOOD_TWIN: a valid toy solver "test-translate" that
 * moves every handle vertex by its handle's translation and leaves all other
 * vertices at rest (two files with the same name test a clash between
 * plugins). VARIANT_NULL returns no vtable. VARIANT_NO_SOLVE lacks solve.
 * VARIANT_BUILTIN_NAME calls itself "laplacian". */

typedef struct toy {
    uint32_t n;
    float *rest;
    uint32_t *handle_of;
} toy_t;

static void toy_release(void *state)
{
    toy_t *s = state;
    if (!s)
        return;
    free(s->rest);
    free(s->handle_of);
    free(s);
}

static int toy_bind(const mt_solver_roi_t *roi, const mt_solver_options_t *opt, void **state, char *err,
                size_t err_len)
{
    toy_t *s = calloc(1, sizeof *s);
    if (!s)
        return -1;
    s->n = roi->n;
    s->rest = malloc(sizeof(float) * 3 * roi->n);
    s->handle_of = malloc(sizeof(uint32_t) * roi->n);
    if (!s->rest || !s->handle_of) {
        toy_release(s);
        return -1;
    }
    memcpy(s->rest, roi->rest, sizeof(float) * 3 * roi->n);
    for (uint32_t i = 0; i < roi->n; i++)
        s->handle_of[i] = roi->role[i] == MT_SOLVER_HANDLE ? roi->handle_of[i] : UINT32_MAX;
    *state = s;
    return 0;
}

#ifndef VARIANT_NO_SOLVE
static int toy_solve(void *state, const float *t, float *out, char *err, size_t err_len)
{
    const toy_t *s = state;
    for (uint32_t i = 0; i < s->n; i++)
        for (int c = 0; c < 3; c++)
            out[3 * i + c] = s->rest[3 * i + c] + (s->handle_of[i] != UINT32_MAX ? t[3 * s->handle_of[i] + c] : 0.0f);
    return 0;
}
#endif

static const mt_solver_vtable_t vtable = {
    .abi_version = MT_SOLVER_ABI_VERSION,
#ifdef VARIANT_BUILTIN_NAME
    .name = "laplacian",
#else
    .name = "test-translate",
#endif
    .description = "test plugin: handle vertices follow their handle, the rest stays put",
    .bind = toy_bind,
#ifndef VARIANT_NO_SOLVE
    .solve = toy_solve,
#endif
    .release = toy_release,
};

__attribute__((visibility("default"))) const mt_solver_vtable_t *morphtable_solver_entry(uint32_t host_abi_version);

__attribute__((visibility("default"))) const mt_solver_vtable_t *morphtable_solver_entry(uint32_t host_abi_version)
{
#ifdef VARIANT_NULL
    (void)vtable; /* a plugin that has a solver but will not serve this host */
    return NULL;
#else
    return host_abi_version == MT_SOLVER_ABI_VERSION ? &vtable : NULL;
#endif
}
