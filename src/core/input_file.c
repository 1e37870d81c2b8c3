/* Opening input files by the one set of rules (input_file.h): regular file, size cap, never blocking, folder containment by realpath. */
#include "core/input_file.h"

#include "core/atomic_file.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

const char *mt_file_kind(unsigned mode)
{
    switch (mode & S_IFMT) {
    case S_IFREG:
        return "a regular file";
    case S_IFDIR:
        return "a folder";
    case S_IFIFO:
        return "a FIFO (named pipe)";
    case S_IFSOCK:
        return "a socket";
    case S_IFCHR:
        return "a character device";
    case S_IFBLK:
        return "a block device";
    case S_IFLNK:
        return "a symbolic link";
    }
    return "not a regular file";
}

int mt_input_open(const char *path, uint64_t max_bytes, int *fd, uint64_t *size, mt_diag_t *d)
{
    *fd = -1;
    *size = 0;
    if (!path || !*path)
        return mt_diag_set(d, MT_ERR_INVALID, "empty file name");
    /* O_NONBLOCK: opening a FIFO must not wait for a writer (it is refused
     * below); O_NOCTTY: a terminal device never becomes ours. */
    int f = open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
    if (f < 0) {
        int e = errno;
        return mt_diag_set(d, e == ENOENT || e == ENOTDIR ? MT_ERR_NOENT : MT_ERR_IO, "cannot open: %s",
                           strerror(e));
    }
    struct stat st;
    if (fstat(f, &st) != 0) {
        int e = errno;
        close(f);
        return mt_diag_set(d, MT_ERR_IO, "cannot stat: %s", strerror(e));
    }
    if (!S_ISREG(st.st_mode)) {
        close(f);
        return mt_diag_set(d, MT_ERR_INVALID, "is %s, not a regular file", mt_file_kind(st.st_mode));
    }
    if (st.st_size < 0 || (uint64_t)st.st_size > max_bytes) {
        close(f);
        return mt_diag_set(d, MT_ERR_LIMIT, "file is %llu bytes, more than the %llu byte limit",
                           (unsigned long long)st.st_size, (unsigned long long)max_bytes);
    }
    /* Reads of a regular file never block anyway; clear the flag so that
     * nothing downstream sees EAGAIN semantics. */
    int fl = fcntl(f, F_GETFL);
    if (fl >= 0)
        (void)fcntl(f, F_SETFL, fl & ~O_NONBLOCK);
    *fd = f;
    *size = (uint64_t)st.st_size;
    return 0;
}

int mt_input_read(const char *path, uint64_t max_bytes, char **data, size_t *len, mt_diag_t *d)
{
    *data = NULL;
    *len = 0;
    int fd;
    uint64_t size;
    int err = mt_input_open(path, max_bytes, &fd, &size, d);
    if (err)
        return err;
    if (size > (uint64_t)SIZE_MAX - 1) {
        close(fd);
        return mt_diag_set(d, MT_ERR_LIMIT, "file is too large to hold in memory");
    }
    size_t n = (size_t)size;
    char *buf = malloc(n + 1);
    if (!buf) {
        close(fd);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory reading %zu bytes", n);
    }
    size_t got = 0;
    while (got < n) {
        ssize_t r = read(fd, buf + got, n - got);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0) {
            int e = errno;
            free(buf);
            close(fd);
            return r < 0 ? mt_diag_set(d, MT_ERR_IO, "read failed at byte %zu: %s", got, strerror(e))
                         : mt_diag_set(d, MT_ERR_IO, "file shrank while reading (%zu of %zu bytes)", got, n);
        }
        got += (size_t)r;
    }
    close(fd);
    buf[n] = 0;
    *data = buf;
    *len = n;
    return 0;
}

/* The folder part of `path` ("a/b" -> "a", "b" -> ".", "/b" -> "/"). */
static int parent_of(const char *path, char *out, size_t cap)
{
    const char *slash = strrchr(path, '/');
    int n = !slash ? snprintf(out, cap, ".") : slash == path ? snprintf(out, cap, "/")
                                                             : snprintf(out, cap, "%.*s", (int)(slash - path), path);
    return n < 0 || (size_t)n >= cap ? MT_ERR_RANGE : 0;
}

int mt_path_within(const char *dir, const char *path, bool may_be_new, mt_diag_t *d)
{
    if (!dir || !*dir || !path || !*path)
        return mt_diag_set(d, MT_ERR_INVALID, "mt_path_within: empty %s", !dir || !*dir ? "folder" : "path");
    char rdir[PATH_MAX], rpath[PATH_MAX];
    if (!realpath(dir, rdir)) {
        int e = errno;
        return mt_diag_set(d, e == ENOENT || e == ENOTDIR ? MT_ERR_NOENT : MT_ERR_IO, "folder '%s': %s", dir,
                           strerror(e));
    }
    if (may_be_new) {
        /* The file that a write would replace (a symbolic link followed, as
         * atomic_file does), then its folder, which must exist. */
        char target[4096], parent[4096];
        int err = mt_output_resolve(path, target, sizeof target, d);
        if (err)
            return err;
        if (parent_of(target, parent, sizeof parent))
            return mt_diag_set(d, MT_ERR_RANGE, "%s: path too long", path);
        if (!realpath(parent, rpath)) {
            int e = errno;
            return mt_diag_set(d, e == ENOENT || e == ENOTDIR ? MT_ERR_NOENT : MT_ERR_IO,
                               "%s: folder '%s' does not exist (%s)", path, parent, strerror(e));
        }
    } else if (!realpath(path, rpath)) {
        int e = errno;
        return mt_diag_set(d, e == ENOENT || e == ENOTDIR ? MT_ERR_NOENT : MT_ERR_IO, "%s: %s", path, strerror(e));
    }
    size_t n = strlen(rdir);
    bool inside = strncmp(rpath, rdir, n) == 0 && (rpath[n] == 0 || rpath[n] == '/' || (n == 1 && rdir[0] == '/'));
    if (!inside)
        return mt_diag_set(d, MT_ERR_INVALID, "%s resolves to '%s', outside the folder '%s'", path, rpath, rdir);
    return 0;
}
