/* glTF 2.0 readers (.gltf and .glb) on top of the C bridge over tinygltf. */
#include "mesh/io.h"

#include "gltf_bridge.h"

#include <stdio.h>
#include <string.h>

_Static_assert(MT_GLTF_MAX_VERTICES == MESH_MAX_VERTICES, "bridge and mesh vertex limits differ");
_Static_assert(MT_GLTF_MAX_TRIANGLES == MESH_MAX_FACES, "bridge and mesh face limits differ");

static int map_error(int rc)
{
    switch (rc) {
    case MT_GLTF_ERR_INVALID:
        return MT_ERR_INVALID;
    case MT_GLTF_ERR_UNSUPPORTED:
        return MT_ERR_UNSUPPORTED;
    case MT_GLTF_ERR_NOMEM:
        return MT_ERR_NOMEM;
    case MT_GLTF_ERR_LIMIT:
        return MT_ERR_LIMIT;
    case MT_GLTF_ERR_IO:
        return MT_ERR_IO;
    case MT_GLTF_ERR_EMPTY:
        return MT_ERR_EMPTY;
    case MT_GLTF_ERR_FORMAT:
    default:
        return MT_ERR_FORMAT;
    }
}

static int read_any(const char *data, size_t len, int binary, const char *base_dir, mesh_t *out,
                    mt_diag_t *d)
{
    if (!out)
        return mt_diag_set(d, MT_ERR_INVALID, "no output mesh given");
    memset(out, 0, sizeof *out);
    if (!data && len)
        return mt_diag_set(d, MT_ERR_INVALID, "no data given");

    mt_gltf_mesh_t g;
    char msg[sizeof d->msg];
    msg[0] = 0;
    int rc = mt_gltf_load((const unsigned char *)data, len, binary, base_dir, &g, msg, sizeof msg);
    if (rc != MT_GLTF_OK)
        return mt_diag_set(d, map_error(rc), "%s", msg[0] ? msg : "glTF loading failed");

    /* The bridge allocates with malloc, as mesh_t expects: take the arrays over. */
    out->vertex_count = g.vertex_count;
    out->face_count = g.triangle_count;
    out->positions = g.positions;
    out->faces = g.indices;

    /* Belt and braces: the bridge validates everything it reads, but the
     * contract of every reader is a mesh that passes mesh_validate. */
    char why[256];
    int err = mesh_validate(out, why, sizeof why);
    if (err) {
        mesh_free(out);
        return mt_diag_set(d, err, "internal error, loaded mesh is invalid: %s", why);
    }
    return 0;
}

int mesh_read_gltf(const char *data, size_t len, const char *base_dir, mesh_t *out, mt_diag_t *d)
{
    return read_any(data, len, 0, base_dir, out, d);
}

int mesh_read_glb(const char *data, size_t len, const char *base_dir, mesh_t *out, mt_diag_t *d)
{
    return read_any(data, len, 1, base_dir, out, d);
}
