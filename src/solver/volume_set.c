/* Volume preservation for several ROIs at once: one λ each, each ROI giving back the volume change of the faces it owns. */
#include "solver/volume_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* 6 × the signed volume of the state's faces `list[0..count-1]` with ROI
 * positions `pos` (n×3), about the mesh origin in double: the same
 * conversion as the face pass, so bind and frames agree bit for bit. */
static double listed_volume6(const volume_state_t *s, const float *pos, const uint32_t *list,
                             uint32_t count)
{
    const double *o = s->mesh->origin;
    double sum = 0.0;
    for (uint32_t i = 0; i < count; i++) {
        const uint32_t *f = s->faces + 3 * (size_t)list[i];
        double p[3][3];
        for (int k = 0; k < 3; k++)
            for (int c = 0; c < 3; c++)
                p[k][c] = (double)pos[3 * (size_t)f[k] + c] - o[c];
        double cx = p[1][1] * p[2][2] - p[1][2] * p[2][1];
        double cy = p[1][2] * p[2][0] - p[1][0] * p[2][2];
        double cz = p[1][0] * p[2][1] - p[1][1] * p[2][0];
        sum += p[0][0] * cx + p[0][1] * cy + p[0][2] * cz;
    }
    return sum;
}

/* ---- several ROIs ------------------------------------------------------------ */

typedef struct foreign {
    uint32_t local; /* in this ROI (a boundary vertex here) */
    uint32_t roi;   /* the ROI that moves it */
    uint32_t other; /* its local id there */
} foreign_t;

typedef struct set_roi {
    volume_state_t *s;
    foreign_t *foreign;
    uint32_t foreign_count;
    uint32_t *not_owned; /* indices into s->faces of faces an earlier ROI moves too */
    uint32_t not_owned_count;
    double owned_rest6;  /* 6 × the bind volume of the faces this ROI owns */
} set_roi_t;

struct volume_set {
    uint32_t count;
    set_roi_t *rois;
    step_t *steps;
    double *excess; /* E_k */
};

void volume_set_destroy(volume_set_t **pset)
{
    if (!pset || !*pset)
        return;
    volume_set_t *set = *pset;
    for (uint32_t k = 0; set->rois && k < set->count; k++) {
        free(set->rois[k].foreign);
        free(set->rois[k].not_owned);
    }
    free(set->rois);
    free(set->steps);
    free(set->excess);
    free(set);
    *pset = NULL;
}

int volume_set_create(volume_state_t *const *states, uint32_t count, volume_set_t **out,
                      mt_diag_t *d)
{
    if (out)
        *out = NULL;
    if (!states || !out || count == 0)
        return mt_diag_set(d, MT_ERR_INVALID, "volume set: %s",
                           !out ? "NULL out" : count == 0 ? "no states" : "NULL states");
    for (uint32_t k = 0; k < count; k++) {
        if (!states[k])
            return mt_diag_set(d, MT_ERR_INVALID, "volume set: state %u is NULL", k);
        if (states[k]->mesh != states[0]->mesh)
            return mt_diag_set(d, MT_ERR_INVALID,
                               "volume set: state %u is bound to another volume mesh than state 0", k);
        for (uint32_t j = 0; j < k; j++)
            if (states[j] == states[k])
                return mt_diag_set(d, MT_ERR_INVALID, "volume set: states %u and %u are the same", j, k);
    }
    const volume_mesh_t *mesh = states[0]->mesh;
    volume_set_t *set = calloc(1, sizeof *set);
    uint32_t *owner = malloc(sizeof(uint32_t) * mesh->welded_count);
    uint32_t *owner_local = malloc(sizeof(uint32_t) * mesh->welded_count);
    int err = 0;
    if (!set || !owner || !owner_local)
        goto nomem;
    set->count = count;
    set->rois = calloc(count, sizeof *set->rois);
    set->steps = calloc(count, sizeof *set->steps);
    set->excess = calloc(count, sizeof *set->excess);
    if (!set->rois || !set->steps || !set->excess)
        goto nomem;
    for (uint32_t w = 0; w < mesh->welded_count; w++)
        owner[w] = UINT32_MAX;
    for (uint32_t k = 0; k < count; k++) {
        const volume_state_t *s = states[k];
        for (uint32_t i = 0; i < s->n; i++) {
            if (!s->moving[i])
                continue;
            uint32_t w = s->welded[i];
            if (owner[w] != UINT32_MAX) {
                err = mt_diag_set(d, MT_ERR_INVALID,
                                  "volume set: welded vertex %u is moved by ROI %u and ROI %u: separate "
                                  "ROIs must not share a free or handle vertex",
                                  w, owner[w], k);
                goto fail;
            }
            owner[w] = k;
            owner_local[w] = i;
        }
    }
    for (uint32_t k = 0; k < count; k++) {
        volume_state_t *s = states[k];
        set_roi_t *sr = &set->rois[k];
        sr->s = s;
        uint32_t nf = 0, no = 0;
        for (uint32_t i = 0; i < s->n; i++) {
            uint32_t o = owner[s->welded[i]];
            nf += o != UINT32_MAX && o != k;
        }
        for (uint32_t t = 0; t < s->face_count; t++) {
            bool earlier = false;
            for (int c = 0; c < 3; c++) {
                uint32_t o = owner[s->welded[s->faces[3 * t + c]]];
                earlier |= o != UINT32_MAX && o < k;
            }
            no += earlier;
        }
        sr->foreign = malloc(sizeof(foreign_t) * (nf ? nf : 1));
        sr->not_owned = malloc(sizeof(uint32_t) * (no ? no : 1));
        if (!sr->foreign || !sr->not_owned)
            goto nomem;
        for (uint32_t i = 0; i < s->n; i++) {
            uint32_t o = owner[s->welded[i]];
            if (o != UINT32_MAX && o != k)
                sr->foreign[sr->foreign_count++] =
                    (foreign_t){.local = i, .roi = o, .other = owner_local[s->welded[i]]};
        }
        for (uint32_t t = 0; t < s->face_count; t++) {
            bool earlier = false;
            for (int c = 0; c < 3; c++) {
                uint32_t o = owner[s->welded[s->faces[3 * t + c]]];
                earlier |= o != UINT32_MAX && o < k;
            }
            if (earlier)
                sr->not_owned[sr->not_owned_count++] = t;
        }
        /* The owned faces' bind volume, summed as a frame will sum it. */
        for (uint32_t i = 0; i < s->n; i++)
            memcpy(s->work + 3 * i, mesh->positions + 3 * (size_t)s->welded[i], sizeof(float) * 3);
        double not_owned6 = listed_volume6(s, s->work, sr->not_owned, sr->not_owned_count);
        sr->owned_rest6 = s->patch_rest6 - not_owned6;
    }
    free(owner);
    free(owner_local);
    *out = set;
    return 0;
nomem:
    err = mt_diag_set(d, MT_ERR_NOMEM, "volume set: out of memory");
fail:
    free(owner);
    free(owner_local);
    volume_set_destroy(&set);
    return err;
}

int volume_set_correct(volume_set_t *set, const float *const *roi_positions,
                       float *const *corrected, volume_report_t *reports, volume_report_t *total)
{
    if (reports && set)
        memset(reports, 0, sizeof *reports * set->count);
    if (total)
        memset(total, 0, sizeof *total);
    if (!set || !roi_positions || !corrected)
        return MT_ERR_INVALID;
    for (uint32_t k = 0; k < set->count; k++)
        if (!roi_positions[k] || !corrected[k])
            return MT_ERR_INVALID;
    /* In turn (see the header): E_k = what ROI k's owned faces gained since
     * bind; ROI k's cubic gives back E_k plus the debt `carry` that earlier
     * ROIs could not pay, so after the last ROI the whole mesh is at V0. */
    double carry = 0.0;
    int ret = 0;
    for (uint32_t k = 0; k < set->count; k++) {
        set_roi_t *sr = &set->rois[k];
        volume_state_t *s = sr->s;
        const float *pos = roi_positions[k];
        if (sr->foreign_count) {
            memcpy(s->work, pos, sizeof(float) * 3 * s->n);
            for (uint32_t j = 0; j < sr->foreign_count; j++) {
                const foreign_t *fr = &sr->foreign[j];
                const float *src = fr->roi < k ? corrected[fr->roi] : roi_positions[fr->roi];
                memcpy(s->work + 3 * fr->local, src + 3 * fr->other, sizeof(float) * 3);
            }
            pos = s->work;
        }
        double fmax2 = volume__field_pass(s, pos), kk[4];
        volume__face_pass(s, pos, kk);
        double owned6 = kk[3] - listed_volume6(s, pos, sr->not_owned, sr->not_owned_count);
        step_t *st = &set->steps[k];
        if (!isfinite(fmax2) || !volume__finite4(kk) || !isfinite(owned6)) {
            volume__apply_field(s, roi_positions[k], corrected[k], 0.0);
            memset(st, 0, sizeof *st);
            st->status = VOLUME_NO_ROOT;
            set->excess[k] = 0.0;
            ret = MT_ERR_INVALID;
            continue;
        }
        set->excess[k] = (owned6 - sr->owned_rest6) / 6.0;
        for (int j = 0; j < 3; j++)
            st->coef[j] = kk[j] / 6.0;
        volume__solve_step(s, set->excess[k] + carry, fmax2, st);
        volume__apply_field(s, roi_positions[k], corrected[k], st->lambda);
        carry += set->excess[k] + st->delta;
    }
    /* Reports: V(all v') = V0 + Σ E_k, and each step changes the whole
     * mesh's volume by its Δ_k. */
    double v0 = set->rois[0].s->mesh->rest_volume, vol = v0;
    for (uint32_t k = 0; k < set->count; k++)
        vol += set->excess[k];
    if (total) {
        total->rest = v0;
        total->before = vol;
    }
    uint32_t worst = 0;
    for (uint32_t k = 0; k < set->count; k++) {
        const step_t *st = &set->steps[k];
        volume__fill_report(reports ? &reports[k] : NULL, v0, vol, st);
        vol += st->delta;
        if (st->status > worst)
            worst = st->status;
    }
    if (total) {
        total->after = vol;
        total->status = worst;
    }
    return ret;
}
