/* Mesh arrays: allocation, validation, bounding box and enclosed volume. */
#include "mesh/mesh.h"

#include "core/error.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int mesh_alloc(mesh_t *m, uint32_t vertex_count, uint32_t face_count)
{
    memset(m, 0, sizeof *m);
    if (vertex_count > MESH_MAX_VERTICES || face_count > MESH_MAX_FACES)
        return MT_ERR_LIMIT;
    /* malloc(0) may return NULL; keep one element so an empty mesh is still "allocated". */
    m->positions = malloc(sizeof(float) * 3 * (vertex_count ? vertex_count : 1));
    m->faces = malloc(sizeof(uint32_t) * 3 * (face_count ? face_count : 1));
    if (!m->positions || !m->faces) {
        mesh_free(m);
        return MT_ERR_NOMEM;
    }
    m->vertex_count = vertex_count;
    m->face_count = face_count;
    return 0;
}

void mesh_free(mesh_t *m)
{
    if (!m)
        return;
    free(m->positions);
    free(m->faces);
    memset(m, 0, sizeof *m);
}

int mesh_copy(mesh_t *dst, const mesh_t *src)
{
    int err = mesh_alloc(dst, src->vertex_count, src->face_count);
    if (err)
        return err;
    memcpy(dst->positions, src->positions, sizeof(float) * 3 * src->vertex_count);
    memcpy(dst->faces, src->faces, sizeof(uint32_t) * 3 * src->face_count);
    return 0;
}

int mesh_validate(const mesh_t *m, char *why, size_t why_len)
{
    if (m->vertex_count > MESH_MAX_VERTICES || m->face_count > MESH_MAX_FACES) {
        if (why)
            snprintf(why, why_len, "%u vertices / %u faces exceed the limits (%u / %u)",
                     m->vertex_count, m->face_count, MESH_MAX_VERTICES, MESH_MAX_FACES);
        return MT_ERR_FORMAT;
    }
    for (uint32_t i = 0; i < 3 * m->vertex_count; i++) {
        if (!isfinite(m->positions[i])) {
            if (why)
                snprintf(why, why_len, "vertex %u has a non-finite coordinate", i / 3);
            return MT_ERR_FORMAT;
        }
    }
    for (uint32_t i = 0; i < 3 * m->face_count; i++) {
        if (m->faces[i] >= m->vertex_count) {
            if (why)
                snprintf(why, why_len, "face %u uses vertex %u but there are only %u vertices",
                         i / 3, m->faces[i], m->vertex_count);
            return MT_ERR_FORMAT;
        }
    }
    return 0;
}

void mesh_bbox(const float *p, uint32_t n, float min[3], float max[3])
{
    if (n == 0) {
        min[0] = min[1] = min[2] = max[0] = max[1] = max[2] = 0.0f;
        return;
    }
    for (int k = 0; k < 3; k++)
        min[k] = max[k] = p[k];
    for (uint32_t i = 1; i < n; i++)
        for (int k = 0; k < 3; k++) {
            float v = p[3 * i + k];
            if (v < min[k])
                min[k] = v;
            if (v > max[k])
                max[k] = v;
        }
}

double mesh_bbox_diagonal(const float *p, uint32_t n)
{
    float lo[3], hi[3];
    mesh_bbox(p, n, lo, hi);
    double dx = (double)hi[0] - lo[0], dy = (double)hi[1] - lo[1], dz = (double)hi[2] - lo[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

double mesh_signed_volume(const float *p, const uint32_t *f, uint32_t face_count)
{
    /* Divergence theorem: each triangle with the origin spans a signed
     * tetrahedron of volume a·(b×c)/6 (thesis eq. 3.27; DESIGN §4). Double
     * precision because the terms cancel heavily for meshes far from the origin. */
    double sum = 0.0;
    for (uint32_t t = 0; t < face_count; t++) {
        const float *a = p + 3 * f[3 * t], *b = p + 3 * f[3 * t + 1], *c = p + 3 * f[3 * t + 2];
        double cx = (double)b[1] * c[2] - (double)b[2] * c[1];
        double cy = (double)b[2] * c[0] - (double)b[0] * c[2];
        double cz = (double)b[0] * c[1] - (double)b[1] * c[0];
        sum += a[0] * cx + a[1] * cy + a[2] * cz;
    }
    return sum / 6.0;
}
