/* Plumbing the built-in solvers' vtable entry points share (solver_common.h). */
#include "solver/solver_common.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

int solver_error(char *err, size_t err_len, const mt_diag_t *d, int rc)
{
    if (err && err_len)
        snprintf(err, err_len, "%s", d && d->msg[0] ? d->msg : mt_strerror(rc));
    return rc;
}

int solver_fail(char *err, size_t err_len, int rc, const char *fmt, ...)
{
    mt_diag_t d = {{0}};
    va_list ap;
    va_start(ap, fmt);
    mt_diag_vset(&d, rc, fmt, ap);
    va_end(ap);
    return solver_error(err, err_len, &d, rc);
}

int solver_bind_begin(const char *name, void **state, const mt_solver_options_t *opt,
                      mt_solver_options_t *o, char *err, size_t err_len)
{
    if (!state)
        return solver_fail(err, err_len, MT_ERR_INVALID, "%s bind: state is NULL", name);
    *state = NULL;
    *o = opt ? *opt : (mt_solver_options_t){0};
    return 0;
}

int solver_check_solve(const char *name, const void *state, uint32_t handle_count, const float *t,
                       const float *out, char *err, size_t err_len)
{
    if (!state || !out || (!t && handle_count > 0))
        return solver_fail(err, err_len, MT_ERR_INVALID, "%s solve: %s is NULL", name,
                           !state ? "state" : !out ? "out" : "t");
    return 0;
}

void solver_copy_out(void *out, const void *src, size_t size)
{
    if (!out)
        return;
    if (src)
        memcpy(out, src, size);
    else
        memset(out, 0, size);
}
