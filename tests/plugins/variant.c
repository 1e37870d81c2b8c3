/* Test plugins, one per -DVARIANT_*: a NULL vtable, missing functions, a taken name, a valid toy solver, and solvers that misbehave. */
#include "solver/solver_abi.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* VARIANT_GOOD / VARIANT_GOOD_TWIN: a valid toy solver "test-translate" that
 * moves every handle vertex by its handle's translation and leaves all other
 * vertices at rest (two files with the same name test a clash between
 * plugins). VARIANT_NULL returns no vtable. VARIANT_NO_SOLVE lacks solve.
 * VARIANT_BUILTIN_NAME calls itself "laplacian".
 *
 * The misbehaving ones load fine and fail later, each in one way the host
 * must catch (solver_bind_checked / solver_solve_checked, and the deform
 * system's fallback to the built-in default): VARIANT_BIND_ERROR fails bind,
 * VARIANT_SOLVE_ERROR fails every solve with a message, VARIANT_SOLVE_NAN
 * writes a NaN, VARIANT_SOLVE_SHORT writes only the first half of the result,
 * VARIANT_SOLVE_LONG writes 3 floats past its end. VARIANT_CRASH_ON_LOAD
 * aborts in a constructor, before the host can even call the entry point. */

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
#ifdef VARIANT_BIND_ERROR
    snprintf(err, err_len, "test plugin: this bind always fails");
    *state = NULL;
    return -1;
#endif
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
#ifdef VARIANT_SOLVE_ERROR
    snprintf(err, err_len, "test plugin: this solve always fails");
    return -7;
#endif
    uint32_t n = s->n;
#ifdef VARIANT_SOLVE_SHORT
    n /= 2;
#endif
    for (uint32_t i = 0; i < n; i++)
        for (int c = 0; c < 3; c++)
            out[3 * i + c] = s->rest[3 * i + c] + (s->handle_of[i] != UINT32_MAX ? t[3 * s->handle_of[i] + c] : 0.0f);
#ifdef VARIANT_SOLVE_NAN
    if (s->n)
        out[3 * (s->n / 2) + 1] = nanf("");
#endif
#ifdef VARIANT_SOLVE_LONG
    for (int c = 0; c < 3; c++)
        out[3 * s->n + c] = 0.0f;
#endif
    return 0;
}
#endif

#ifdef VARIANT_CRASH_ON_LOAD
__attribute__((constructor)) static void crash_on_load(void)
{
    abort();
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

MT_SOLVER_EXPORT const mt_solver_vtable_t *morphtable_solver_entry(uint32_t host_abi_version)
{
#ifdef VARIANT_NULL
    (void)vtable; /* a plugin that has a solver but will not serve this host */
    return NULL;
#else
    return host_abi_version == MT_SOLVER_ABI_VERSION ? &vtable : NULL;
#endif
}
