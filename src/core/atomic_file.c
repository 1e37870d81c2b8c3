/* All-or-nothing file writes (temp file + fsync + rename) and mkdir -p. */
#include "core/atomic_file.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static int errno_code(int e)
{
    return e == ENOENT || e == ENOTDIR ? MT_ERR_NOENT : e == ENOMEM ? MT_ERR_NOMEM : MT_ERR_IO;
}

int atomic_file_open(atomic_file_t *af, const char *path, mt_diag_t *d)
{
    memset(af, 0, sizeof *af);
    if (!path || !*path)
        return mt_diag_set(d, MT_ERR_INVALID, "empty output path");
    if (snprintf(af->path, sizeof af->path, "%s", path) >= (int)sizeof af->path ||
        snprintf(af->tmp, sizeof af->tmp, "%s.tmp-XXXXXX", path) >= (int)sizeof af->tmp)
        return mt_diag_set(d, MT_ERR_RANGE, "%s: path too long", path);
    int fd = mkstemp(af->tmp);
    if (fd < 0) {
        int e = errno;
        af->tmp[0] = 0;
        return mt_diag_set(d, errno_code(e), "%s: cannot create a file in its folder: %s", path, strerror(e));
    }
    /* mkstemp makes 0600: keep the mode of a file being replaced, else an
     * ordinary file's 0666 less the umask. */
    struct stat st;
    mode_t mode;
    if (stat(path, &st) == 0 && S_ISREG(st.st_mode)) {
        mode = st.st_mode & 07777;
    } else {
        mode_t um = umask(0);
        umask(um);
        mode = 0666 & ~um;
    }
    af->f = fchmod(fd, mode) == 0 ? fdopen(fd, "wb") : NULL;
    if (!af->f) {
        int e = errno;
        close(fd);
        unlink(af->tmp);
        af->tmp[0] = 0;
        return mt_diag_set(d, MT_ERR_IO, "%s: cannot write: %s", path, strerror(e));
    }
    return 0;
}

/* Makes the rename durable; a failure here does not undo a complete write. */
static void sync_parent(const char *path)
{
    char dir[4096];
    snprintf(dir, sizeof dir, "%s", path);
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
}

int atomic_file_commit(atomic_file_t *af, mt_diag_t *d)
{
    if (!af->f)
        return mt_diag_set(d, MT_ERR_USAGE, "%s: not open", af->path);
    errno = 0;
    const char *what = NULL;
    int e = 0;
    if (ferror(af->f) || fflush(af->f) != 0)
        what = "write failed", e = errno;
    else if (fsync(fileno(af->f)) != 0)
        what = "fsync failed", e = errno;
    errno = 0;
    if (fclose(af->f) != 0 && !what)
        what = "close failed", e = errno;
    af->f = NULL;
    if (!what && rename(af->tmp, af->path) != 0)
        what = "cannot rename the temporary file over it", e = errno;
    if (what) {
        if (!e)
            e = EIO;
        unlink(af->tmp);
        af->tmp[0] = 0;
        return mt_diag_set(d, errno_code(e), "%s: %s: %s", af->path, what, strerror(e));
    }
    af->tmp[0] = 0;
    sync_parent(af->path);
    return 0;
}

void atomic_file_abort(atomic_file_t *af)
{
    if (af->f) {
        fclose(af->f);
        af->f = NULL;
    }
    if (af->tmp[0]) {
        unlink(af->tmp);
        af->tmp[0] = 0;
    }
}

int mt_make_dirs(const char *dir, unsigned mode, mt_diag_t *d)
{
    char buf[4096];
    if (!dir || !*dir)
        return mt_diag_set(d, MT_ERR_INVALID, "empty folder name");
    if (snprintf(buf, sizeof buf, "%s", dir) >= (int)sizeof buf)
        return mt_diag_set(d, MT_ERR_RANGE, "%s: path too long", dir);
    for (char *p = buf + 1;; p++) {
        if (*p != '/' && *p != 0)
            continue;
        char c = *p;
        *p = 0;
        if (mkdir(buf, (mode_t)mode) != 0 && errno != EEXIST)
            return mt_diag_set(d, MT_ERR_IO, "%s: cannot create folder: %s", buf, strerror(errno));
        *p = c;
        if (!c)
            break;
    }
    struct stat st;
    if (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode))
        return mt_diag_set(d, MT_ERR_IO, "%s: not a folder", dir);
    return 0;
}

int mt_make_parent_dirs(const char *path, unsigned mode, mt_diag_t *d)
{
    char buf[4096];
    if (!path || snprintf(buf, sizeof buf, "%s", path) >= (int)sizeof buf)
        return mt_diag_set(d, MT_ERR_RANGE, "%s: path too long", path ? path : "");
    char *slash = strrchr(buf, '/');
    if (!slash || slash == buf)
        return 0;
    *slash = 0;
    return mt_make_dirs(buf, mode, d);
}
