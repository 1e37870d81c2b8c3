/* Plumbing the built-in solvers' vtable entry points share: error text into the caller's buffer, argument checks, stats and info copies. */
#ifndef MT_SOLVER_SOLVER_COMMON_H
#define MT_SOLVER_SOLVER_COMMON_H

#include "core/error.h"
#include "solver/solver_abi.h"

#include <stddef.h>
#include <stdint.h>

/* The ABI hands errors back as text in the caller's buffer (solver_abi.h:
 * `err`, `err_len`, either may be 0/NULL) next to a negative MT_ERR_*. The
 * solvers build their sentences in an mt_diag_t, as the rest of the
 * project does, and these turn them into that pair. */

/* Copies d's message, or rc's generic one when d has none, into err and
 * returns rc: `return solver_error(err, err_len, &d, rc);`. */
int solver_error(char *err, size_t err_len, const mt_diag_t *d, int rc);

/* Formats the message straight into err and returns rc:
 * `return solver_fail(err, err_len, MT_ERR_INVALID, "arap bind: ...", ...);`. */
int solver_fail(char *err, size_t err_len, int rc, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* The start of every bind: a NULL `state` is MT_ERR_INVALID ("NAME bind:
 * state is NULL"); else *state = NULL and *o = *opt (zeros for NULL opt). */
int solver_bind_begin(const char *name, void **state, const mt_solver_options_t *opt,
                      mt_solver_options_t *o, char *err, size_t err_len);

/* The start of every solve: a NULL state or out, or a NULL t while the
 * state has handles, is MT_ERR_INVALID ("NAME solve: t is NULL"). Pass
 * handle_count = 0 when state is NULL. */
int solver_check_solve(const char *name, const void *state, uint32_t handle_count, const float *t,
                       const float *out, char *err, size_t err_len);

/* The vtable's stats() and the solvers' get_info(): copies `size` bytes of
 * `src` to `out`, zeros when src is NULL (no state), nothing when out is
 * NULL. */
void solver_copy_out(void *out, const void *src, size_t size);

#endif
