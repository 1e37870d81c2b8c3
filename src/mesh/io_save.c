/* Mesh savers (OBJ text, binary little-endian PLY), atomic: temp file, fsync, rename. */
#include "mesh/io.h"

#include "core/atomic_file.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

typedef int (*write_fn)(FILE *f, const mesh_t *m);

static int write_obj(FILE *f, const mesh_t *m)
{
    if (fprintf(f, "# morphtable: %u vertices, %u triangles\n", m->vertex_count, m->face_count) < 0)
        return -1;
    /* "%.9g" is the shortest fixed precision that round-trips every float. */
    for (uint32_t i = 0; i < m->vertex_count; i++) {
        const float *p = m->positions + 3 * (size_t)i;
        if (fprintf(f, "v %.9g %.9g %.9g\n", p[0], p[1], p[2]) < 0)
            return -1;
    }
    for (uint32_t i = 0; i < m->face_count; i++) {
        const uint32_t *t = m->faces + 3 * (size_t)i;
        if (fprintf(f, "f %u %u %u\n", t[0] + 1, t[1] + 1, t[2] + 1) < 0)
            return -1;
    }
    return 0;
}

static void put_le32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)v;
    p[1] = (unsigned char)(v >> 8);
    p[2] = (unsigned char)(v >> 16);
    p[3] = (unsigned char)(v >> 24);
}

static int write_ply(FILE *f, const mesh_t *m)
{
    if (fprintf(f,
                "ply\nformat binary_little_endian 1.0\ncomment written by morphtable\n"
                "element vertex %u\nproperty float x\nproperty float y\nproperty float z\n"
                "element face %u\nproperty list uchar int vertex_indices\nend_header\n",
                m->vertex_count, m->face_count) < 0)
        return -1;
    /* Explicit byte order, so the file is little endian on any host. */
    unsigned char buf[13 * 256];
    size_t n = 0;
    for (uint32_t i = 0; i < m->vertex_count; i++) {
        for (int k = 0; k < 3; k++) {
            uint32_t u;
            memcpy(&u, &m->positions[3 * (size_t)i + k], sizeof u);
            put_le32(buf + n, u);
            n += 4;
        }
        if (n + 12 > sizeof buf) {
            if (fwrite(buf, 1, n, f) != n)
                return -1;
            n = 0;
        }
    }
    for (uint32_t i = 0; i < m->face_count; i++) {
        buf[n++] = 3;
        for (int k = 0; k < 3; k++) {
            put_le32(buf + n, m->faces[3 * (size_t)i + k]);
            n += 4;
        }
        if (n + 13 > sizeof buf) {
            if (fwrite(buf, 1, n, f) != n)
                return -1;
            n = 0;
        }
    }
    if (n && fwrite(buf, 1, n, f) != n)
        return -1;
    return 0;
}

/* Every save goes through core/atomic_file: temp file next to the target,
 * fsync, rename, folder sync; the replaced file's mode is kept. */
static int save_atomic(const char *path, const mesh_t *m, write_fn w, mt_diag_t *d)
{
    if (!path || !*path)
        return mt_diag_set(d, MT_ERR_INVALID, "mesh_save: empty path");
    char why[256];
    if (mesh_validate(m, why, sizeof why) != 0) {
        mt_diag_set(d, MT_ERR_INVALID, "refusing to save an invalid mesh: %s", why);
        mt_diag_prefix(d, path);
        return MT_ERR_INVALID;
    }
    atomic_file_t af;
    int err = atomic_file_open(&af, path, d);
    if (err)
        return err;
    errno = 0;
    if (w(af.f, m) != 0) {
        int e = errno ? errno : EIO;
        atomic_file_abort(&af);
        return mt_diag_set(d, MT_ERR_IO, "%s: write failed: %s", path, strerror(e));
    }
    return atomic_file_commit(&af, d);
}

int mesh_save_obj(const char *path, const mesh_t *m, mt_diag_t *d)
{
    return save_atomic(path, m, write_obj, d);
}

int mesh_save_ply(const char *path, const mesh_t *m, mt_diag_t *d)
{
    return save_atomic(path, m, write_ply, d);
}

int mesh_save(const char *path, const mesh_t *m, mt_diag_t *d)
{
    const char *slash = path ? strrchr(path, '/') : NULL;
    const char *dot = path ? strrchr(slash ? slash + 1 : path, '.') : NULL;
    if (dot && strcasecmp(dot, ".obj") == 0)
        return mesh_save_obj(path, m, d);
    if (dot && strcasecmp(dot, ".ply") == 0)
        return mesh_save_ply(path, m, d);
    mt_diag_set(d, MT_ERR_UNSUPPORTED, "cannot save this format (use .obj or .ply)");
    mt_diag_prefix(d, path ? path : "(null)");
    return MT_ERR_UNSUPPORTED;
}
