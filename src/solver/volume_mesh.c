/* Volume preservation: the closed mesh whose enclosed volume V0 (thesis eq. 3.27) is kept, and the meshes refused. */
#include "solver/volume_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* 6 × the signed volume of `faces` over n×3 double positions already
 * relative to the origin. */
static double faces_volume6_aos(const double *pd, const uint32_t *faces, uint32_t count)
{
    double sum = 0.0;
    for (uint32_t i = 0; i < count; i++) {
        const uint32_t *f = faces + 3 * (size_t)i;
        const double *a = pd + 3 * f[0], *b = pd + 3 * f[1], *c = pd + 3 * f[2];
        double x = b[1] * c[2] - b[2] * c[1];
        double y = b[2] * c[0] - b[0] * c[2];
        double z = b[0] * c[1] - b[1] * c[0];
        sum += a[0] * x + a[1] * y + a[2] * z;
    }
    return sum;
}

void volume_mesh_destroy(volume_mesh_t **pm)
{
    if (!pm || !*pm)
        return;
    volume_mesh_t *m = *pm;
    free(m->faces);
    free(m->vf_offset);
    free(m->vf);
    free(m->positions);
    free(m);
    *pm = NULL;
}

double volume_mesh_rest_volume(const volume_mesh_t *m) { return m ? m->rest_volume : 0.0; }

/* Edges whose two faces run along them in the same direction: the faces
 * are not consistently oriented, and eq. 3.27 then measures nothing. */
static uint32_t misoriented_edges(const mesh_topology_t *t)
{
    uint32_t bad = 0;
    for (uint32_t f = 0; f < t->face_count; f++) {
        const uint32_t *F = t->faces + 3 * f;
        for (int e = 0; e < 3; e++) {
            uint32_t g = t->ff[3 * f + e];
            if (g == MESH_NONE || g < f)
                continue; /* each interior edge once */
            uint32_t a = F[e], b = F[(e + 1) % 3];
            const uint32_t *G = t->faces + 3 * g;
            bool ok = false;
            for (int k = 0; k < 3; k++)
                if (G[k] == b && G[(k + 1) % 3] == a)
                    ok = true;
            bad += !ok;
        }
    }
    return bad;
}

int volume_mesh_create(const volume_mesh_desc_t *desc, volume_mesh_t **out, mt_diag_t *d)
{
    if (out)
        *out = NULL;
    if (!desc || !out)
        return mt_diag_set(d, MT_ERR_INVALID, "volume mesh: NULL %s", desc ? "out" : "desc");
    const mesh_topology_t *t = desc->topology;
    if (!t || !desc->positions)
        return mt_diag_set(d, MT_ERR_INVALID, "volume mesh: desc.%s is NULL",
                           t ? "positions" : "topology");
    if (!t->faces || !t->vf_offset || !t->vf || !t->welded_rep || !t->ff)
        return mt_diag_set(d, MT_ERR_INVALID, "volume mesh: desc.topology is not built");
    double min_rel = desc->min_relative_volume;
    if (!(min_rel >= 0.0) || !isfinite(min_rel))
        return mt_diag_set(d, MT_ERR_INVALID,
                           "volume mesh: desc.min_relative_volume = %g: expected a finite value >= 0",
                           min_rel);
    if (min_rel == 0.0)
        min_rel = VOLUME_DEFAULT_MIN_RELATIVE_VOLUME;
    if (t->boundary_edge_count > 0)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "the mesh is open (%u boundary edge%s): volume preservation needs a closed mesh",
                           t->boundary_edge_count, t->boundary_edge_count == 1 ? "" : "s");
    if (t->nonmanifold_edge_count > 0)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "the mesh has %u non-manifold edge%s: volume preservation needs a closed "
                           "manifold mesh",
                           t->nonmanifold_edge_count, t->nonmanifold_edge_count == 1 ? "" : "s");
    if (t->edge_count == 0)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "the mesh has no edges: volume preservation needs a closed mesh");
    uint32_t bad = misoriented_edges(t);
    if (bad > 0)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "the mesh's faces are not consistently oriented (%u edge%s joins faces "
                           "running the same way): its enclosed volume is undefined",
                           bad, bad == 1 ? "" : "s");

    volume_mesh_t *m = calloc(1, sizeof *m);
    if (!m)
        return mt_diag_set(d, MT_ERR_NOMEM, "volume mesh: out of memory");
    uint32_t nw = t->welded_count, nf = t->face_count, nvf = t->vf_offset[nw];
    m->welded_count = nw;
    m->face_count = nf;
    m->faces = malloc(sizeof(uint32_t) * 3 * (size_t)(nf ? nf : 1));
    m->vf_offset = malloc(sizeof(uint32_t) * ((size_t)nw + 1));
    m->vf = malloc(sizeof(uint32_t) * (size_t)(nvf ? nvf : 1));
    m->positions = malloc(sizeof(float) * 3 * (size_t)(nw ? nw : 1));
    double *pd = malloc(sizeof(double) * 3 * (size_t)(nw ? nw : 1));
    if (!m->faces || !m->vf_offset || !m->vf || !m->positions || !pd) {
        free(pd);
        volume_mesh_destroy(&m);
        return mt_diag_set(d, MT_ERR_NOMEM, "volume mesh: out of memory (%u vertices, %u faces)", nw,
                           nf);
    }
    memcpy(m->faces, t->faces, sizeof(uint32_t) * 3 * (size_t)nf);
    memcpy(m->vf_offset, t->vf_offset, sizeof(uint32_t) * ((size_t)nw + 1));
    memcpy(m->vf, t->vf, sizeof(uint32_t) * (size_t)nvf);
    float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (uint32_t w = 0; w < nw; w++) {
        const float *p = desc->positions + 3 * (size_t)t->welded_rep[w];
        for (int k = 0; k < 3; k++) {
            if (!isfinite(p[k])) {
                free(pd);
                volume_mesh_destroy(&m);
                return mt_diag_set(d, MT_ERR_INVALID,
                                   "volume mesh: welded vertex %u has a non-finite coordinate", w);
            }
            m->positions[3 * w + k] = p[k];
            /* Only vertices that a face uses shape the volume (and its box). */
            if (t->vf_offset[w + 1] > t->vf_offset[w]) {
                lo[k] = fminf(lo[k], p[k]);
                hi[k] = fmaxf(hi[k], p[k]);
            }
        }
    }
    double diag2 = 0.0;
    for (int k = 0; k < 3; k++) {
        m->origin[k] = 0.5 * ((double)lo[k] + (double)hi[k]);
        diag2 += ((double)hi[k] - lo[k]) * ((double)hi[k] - lo[k]);
    }
    m->diagonal = sqrt(diag2);
    for (uint32_t w = 0; w < nw; w++)
        for (int k = 0; k < 3; k++)
            pd[3 * w + k] = (double)m->positions[3 * w + k] - m->origin[k];
    m->rest_volume = faces_volume6_aos(pd, m->faces, nf) / 6.0;
    free(pd);
    double scale = m->diagonal * m->diagonal * m->diagonal;
    if (!(fabs(m->rest_volume) > min_rel * scale)) {
        double v = m->rest_volume, diag = m->diagonal;
        volume_mesh_destroy(&m);
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "the mesh encloses almost no volume (%.3g, %.2g of its bounding-box "
                           "diagonal %.3g cubed): volume preservation would be meaningless",
                           v, scale > 0.0 ? fabs(v) / scale : 0.0, diag);
    }
    *out = m;
    return 0;
}
