/* Volume preservation after a solve (von Funck et al. 2008, thesis §3.3.2, DESIGN §4): one ROI's frame, the cubic's λ and v''. */
#include "solver/volume_internal.h"

#include <math.h>
#include <string.h>

/* v'' = v' + λ f on the moving vertices with a field; a straight copy
 * elsewhere (and everywhere when λ = 0), so untouched vertices keep their
 * bits. `in` and `out` may be the same array. */
void volume__apply_field(const volume_state_t *s, const float *in, float *out, double lambda)
{
    if (out != in)
        memcpy(out, in, sizeof(float) * 3 * s->n);
    if (lambda == 0.0)
        return;
    for (uint32_t a = 0; a < s->moving_count; a++) {
        uint32_t i = s->active[a];
        if (s->w[i] == 0.0f)
            continue;
        const float *f = s->blk_f + s->fidx[i];
        for (int k = 0; k < 3; k++)
            out[3 * i + k] = (float)((double)in[3 * i + k] + lambda * f[k * VOLUME_LANES]);
    }
}

void volume__solve_step(const volume_state_t *s, double c3, double fmax2, step_t *st)
{
    st->coef[3] = c3;
    st->lambda = 0.0;
    st->delta = 0.0;
    st->fmax = sqrt(fmax2);
    if (c3 == 0.0) {
        st->status = VOLUME_UNCHANGED;
        return;
    }
    if (s->field_zero || fmax2 == 0.0) {
        st->status = VOLUME_NO_FIELD;
        return;
    }
    double lambda;
    if (cubic_smallest_real_root(st->coef, &lambda) != 0 ||
        fabs(lambda) * st->fmax > s->max_displacement) {
        st->status = VOLUME_NO_ROOT;
        return;
    }
    st->lambda = lambda;
    st->delta = ((st->coef[0] * lambda + st->coef[1]) * lambda + st->coef[2]) * lambda;
    st->status = VOLUME_CORRECTED;
}

void volume__fill_report(volume_report_t *r, double v0, double before, const step_t *st)
{
    if (!r)
        return;
    r->rest = v0;
    r->before = before;
    r->after = before + st->delta;
    r->lambda = st->lambda;
    memcpy(r->coef, st->coef, sizeof r->coef);
    r->max_field = st->fmax;
    r->status = st->status;
}

bool volume__finite4(const double c[4])
{
    return isfinite(c[0]) && isfinite(c[1]) && isfinite(c[2]) && isfinite(c[3]);
}

int volume_correct(volume_state_t *s, const float *roi_positions, float *corrected,
                   volume_report_t *r)
{
    if (r)
        memset(r, 0, sizeof *r);
    if (!s || !roi_positions || !corrected)
        return MT_ERR_INVALID;
    double fmax2 = volume__field_pass(s, roi_positions), k[4];
    volume__face_pass(s, roi_positions, k);
    if (!isfinite(fmax2) || !volume__finite4(k)) {
        volume__apply_field(s, roi_positions, corrected, 0.0);
        return MT_ERR_INVALID;
    }
    step_t st;
    for (int j = 0; j < 3; j++)
        st.coef[j] = k[j] / 6.0;
    double c3 = (k[3] - s->patch_rest6) / 6.0; /* V(v') - V0 */
    volume__solve_step(s, c3, fmax2, &st);
    volume__apply_field(s, roi_positions, corrected, st.lambda);
    volume__fill_report(r, s->mesh->rest_volume, s->mesh->rest_volume + c3, &st);
    return 0;
}
