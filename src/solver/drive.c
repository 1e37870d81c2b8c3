/* Driving a bound solver the way a finger does (drive.h). */
#include "solver/drive.h"

#include "core/error.h"
#include "solver/arap_reach.h"
#include "solver/registry.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static double rest_diagonal(const mt_solver_roi_t *roi)
{
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (uint32_t i = 0; i < roi->n; i++)
        for (int q = 0; q < 3; q++) {
            lo[q] = fmin(lo[q], roi->rest[3 * (size_t)i + q]);
            hi[q] = fmax(hi[q], roi->rest[3 * (size_t)i + q]);
        }
    double d2 = 0.0;
    for (int q = 0; q < 3; q++)
        d2 += roi->n ? (hi[q] - lo[q]) * (hi[q] - lo[q]) : 0.0;
    return sqrt(d2);
}

int solver_drive(const mt_solver_vtable_t *vt, void *state, const mt_solver_roi_t *roi, const float *t,
                 const solver_drive_desc_t *desc, float *out, uint32_t *solves, int *settled, mt_diag_t *d)
{
    if (solves)
        *solves = 0;
    if (settled)
        *settled = 0;
    if (!vt || !state || !roi || !out || (!t && roi->handle_count))
        return mt_diag_set(d, MT_ERR_INVALID, "solver_drive: a required argument is NULL");
    solver_drive_desc_t dd = {0};
    if (desc)
        dd = *desc;
    uint32_t steps = dd.steps ? dd.steps : SOLVER_DRIVE_STEPS;
    uint32_t max_solves = dd.max_solves ? dd.max_solves : SOLVER_DRIVE_MAX_SOLVES;
    double tol = dd.tolerance > 0 ? dd.tolerance : SOLVER_DRIVE_TOLERANCE * rest_diagonal(roi);
    size_t hn = 3 * (size_t)roi->handle_count, n3 = 3 * (size_t)roi->n;
    /* The checked solve wants room for its guard zone: solve into `now`. */
    float *ts = malloc(sizeof(float) * (hn ? hn : 1)), *now = malloc(sizeof(float) * solver_result_floats(roi->n));
    if (!ts || !now) {
        free(ts), free(now);
        return mt_diag_set(d, MT_ERR_NOMEM, "solver_drive: out of memory");
    }
    int rc = 0;
    uint32_t made = 0;
    for (uint32_t s = 1; s <= steps && !rc; s++, made++) {
        for (size_t k = 0; k < hn; k++)
            ts[k] = t[k] * (float)s / (float)steps;
        rc = solver_solve_checked(vt, state, roi->n, ts, now, d);
    }
    if (!rc)
        memcpy(out, now, sizeof(float) * n3);
    for (uint32_t k = 0; k < max_solves && !rc; k++) {
        rc = solver_solve_checked(vt, state, roi->n, t, now, d);
        made++;
        double m2 = 0.0;
        for (size_t i = 0; !rc && i < n3; i += 3) {
            double dx = (double)now[i] - out[i], dy = (double)now[i + 1] - out[i + 1],
                   dz = (double)now[i + 2] - out[i + 2];
            m2 = fmax(m2, dx * dx + dy * dy + dz * dz);
        }
        if (rc)
            break;
        memcpy(out, now, sizeof(float) * n3);
        if (sqrt(m2) <= tol) {
            if (settled)
                *settled = 1;
            break;
        }
    }
    if (solves)
        *solves = made;
    free(ts), free(now);
    return rc;
}

int solver_set_volume_scale(const mt_solver_vtable_t *vt, void *state, double volume)
{
    if (vt == solver_arap_reach())
        return arap_reach_set_volume_scale(state, volume);
    return vt && state && volume >= 0 && isfinite(volume) ? 0 : MT_ERR_INVALID;
}
