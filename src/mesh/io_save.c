/* Mesh savers (OBJ text, binary little-endian PLY), atomic: temp file, fsync, rename. */
#include "mesh/io.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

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

static int io_error(int e)
{
    return e == ENOENT || e == ENOTDIR ? MT_ERR_NOENT : MT_ERR_IO;
}

/* Makes the rename durable; failures here do not undo a complete save. */
static void sync_parent(const char *path)
{
    char *dir = strdup(path);
    if (!dir)
        return;
    char *slash = strrchr(dir, '/');
    if (slash == dir)
        dir[1] = 0;
    else if (slash)
        *slash = 0;
    else
        strcpy(dir, ".");
    int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) {
        (void)fsync(fd);
        close(fd);
    }
    free(dir);
}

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
    /* The temp file sits next to the target so that rename() is atomic (same
     * file system) and a crash leaves at worst a stray "*.tmp-XXXXXX". */
    size_t len = strlen(path);
    char *tmp = malloc(len + 12);
    if (!tmp)
        return mt_diag_set(d, MT_ERR_NOMEM, "%s: %s", path, mt_strerror(MT_ERR_NOMEM));
    memcpy(tmp, path, len);
    memcpy(tmp + len, ".tmp-XXXXXX", 12);
    int fd = mkstemp(tmp);
    if (fd < 0) {
        int e = errno;
        free(tmp);
        mt_diag_set(d, io_error(e), "cannot create a file in its folder: %s", strerror(e));
        mt_diag_prefix(d, path);
        return io_error(e);
    }
    const char *what = NULL;
    int e = 0;
    /* mkstemp creates 0600; keep the mode of a file being replaced, else 0644. */
    struct stat st;
    mode_t mode = (stat(path, &st) == 0 && S_ISREG(st.st_mode)) ? (st.st_mode & 07777) : 0644;
    FILE *f = NULL;
    if (fchmod(fd, mode) != 0) {
        what = "cannot set permissions";
        e = errno;
    } else if (!(f = fdopen(fd, "wb"))) {
        what = "cannot open the temporary file";
        e = errno;
    }
    if (!f) {
        close(fd);
    } else {
        errno = 0;
        if (w(f, m) != 0 || fflush(f) != 0) {
            what = "write failed";
            e = errno;
        } else if (fsync(fileno(f)) != 0) {
            what = "fsync failed";
            e = errno;
        }
        errno = 0;
        if (fclose(f) != 0 && !what) {
            what = "close failed";
            e = errno;
        }
    }
    if (!what && rename(tmp, path) != 0) {
        what = "cannot rename the temporary file over it";
        e = errno;
    }
    int err = 0;
    if (what) {
        if (!e)
            e = EIO;
        unlink(tmp);
        err = io_error(e);
        mt_diag_set(d, err, "%s: %s", what, strerror(e));
        mt_diag_prefix(d, path);
    } else {
        sync_parent(path);
    }
    free(tmp);
    return err;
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
