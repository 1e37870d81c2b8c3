/* All-or-nothing file writes (temp file + fsync + rename), the rule for which paths may be written, and mkdir -p. */
#include "core/atomic_file.h"

#include "core/input_file.h"

#include <assert.h>
#include <limits.h>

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

/* The folder part of `path` into `dir` ("a/b" -> "a", "b" -> ".", "/b" -> "/"). */
static int folder_of(const char *path, char *dir, size_t cap)
{
    const char *slash = strrchr(path, '/');
    int n = !slash ? snprintf(dir, cap, ".") : slash == path ? snprintf(dir, cap, "/")
                                                             : snprintf(dir, cap, "%.*s", (int)(slash - path), path);
    return n < 0 || (size_t)n >= cap ? MT_ERR_RANGE : 0;
}

/* `path` is not there: its folder must be one we can write into. */
static int new_path_ok(const char *path, const char *shown, mt_diag_t *d)
{
    char dir[4096];
    struct stat st;
    if (folder_of(path, dir, sizeof dir))
        return mt_diag_set(d, MT_ERR_RANGE, "%s: path too long", shown);
    if (stat(dir, &st) != 0)
        return mt_diag_set(d, MT_ERR_NOENT, "%s: cannot write: the folder '%s' does not exist", shown, dir);
    if (!S_ISDIR(st.st_mode))
        return mt_diag_set(d, MT_ERR_NOENT, "%s: cannot write: '%s' is not a folder", shown, dir);
    if (access(dir, W_OK | X_OK) != 0)
        return mt_diag_set(d, MT_ERR_IO, "%s: cannot write into the folder '%s': %s", shown, dir, strerror(errno));
    return 0;
}

static int refuse(const char *path, const char *target, unsigned mode, mt_diag_t *d)
{
    if (strcmp(path, target) != 0)
        return mt_diag_set(d, MT_ERR_INVALID,
                           "%s: refusing to write: the symbolic link leads to %s (%s), and outputs are written "
                           "only to regular files or new paths",
                           path, target, mt_file_kind(mode));
    return mt_diag_set(d, MT_ERR_INVALID,
                       "%s: refusing to write: it is %s, and outputs are written only to regular files or new paths",
                       path, mt_file_kind(mode));
}

#define MAX_LINK_HOPS 40 /* as the kernel's own limit (ELOOP) */

int mt_output_resolve(const char *path, char *target, size_t cap, mt_diag_t *d)
{
    if (!path || !*path)
        return mt_diag_set(d, MT_ERR_INVALID, "empty output path");
    char cur[4096];
    if (snprintf(cur, sizeof cur, "%s", path) >= (int)sizeof cur)
        return mt_diag_set(d, MT_ERR_RANGE, "%s: path too long", path);
    for (int hop = 0; hop <= MAX_LINK_HOPS; hop++) {
        struct stat st;
        if (lstat(cur, &st) != 0) {
            int e = errno;
            if (e != ENOENT)
                return mt_diag_set(d, e == ENOTDIR ? MT_ERR_NOENT : MT_ERR_IO, "%s: cannot write: %s", path,
                                   strerror(e));
            int err = new_path_ok(cur, path, d);
            if (err)
                return err;
            break;
        }
        if (S_ISREG(st.st_mode)) {
            int err = new_path_ok(cur, path, d); /* its folder must be writable for the rename */
            if (err)
                return err;
            break;
        }
        if (!S_ISLNK(st.st_mode))
            return refuse(path, cur, st.st_mode, d);
        /* A link whose end exists: what it is decides (this also sees through
         * /proc's magic links such as /dev/stdout, which readlink cannot). */
        struct stat end;
        if (stat(cur, &end) == 0) {
            char real[PATH_MAX];
            if (!S_ISREG(end.st_mode))
                return refuse(path, realpath(cur, real) ? real : cur, end.st_mode, d);
            if (!realpath(cur, real))
                return mt_diag_set(d, MT_ERR_IO, "%s: cannot resolve the symbolic link: %s", path, strerror(errno));
            snprintf(cur, sizeof cur, "%s", real);
            continue; /* a regular file now: checked above */
        }
        /* A link to a file not there yet: follow it by hand, one hop. */
        char link[4096];
        ssize_t n = readlink(cur, link, sizeof link - 1);
        if (n < 0)
            return mt_diag_set(d, MT_ERR_IO, "%s: cannot read the symbolic link: %s", path, strerror(errno));
        link[n] = 0;
        char next[4096], dir[4096];
        int w;
        if (link[0] == '/')
            w = snprintf(next, sizeof next, "%s", link);
        else if (folder_of(cur, dir, sizeof dir) == 0)
            w = snprintf(next, sizeof next, "%s/%s", dir, link);
        else
            w = -1;
        if (w < 0 || (size_t)w >= sizeof next)
            return mt_diag_set(d, MT_ERR_RANGE, "%s: path too long", path);
        memcpy(cur, next, (size_t)w + 1);
        if (hop == MAX_LINK_HOPS)
            return mt_diag_set(d, MT_ERR_INVALID, "%s: too many levels of symbolic links", path);
    }
    if (target) {
        if (snprintf(target, cap, "%s", cur) >= (int)cap)
            return mt_diag_set(d, MT_ERR_RANGE, "%s: path too long", path);
    }
    return 0;
}

int mt_output_check(const char *path, mt_diag_t *d)
{
    return mt_output_resolve(path, NULL, 0, d);
}

/* The file `target` (resolved, so at worst missing) names, as a comparable
 * string: its folder's real path and its name. */
static void identity(const char *target, char *out, size_t cap)
{
    char dir[4096], real[PATH_MAX];
    const char *slash = strrchr(target, '/');
    const char *name = slash ? slash + 1 : target;
    size_t b = strlen(name), a = 0;
    if (folder_of(target, dir, sizeof dir) || !realpath(dir, real) || (a = strlen(real)) + 1 + b >= cap) {
        snprintf(out, cap, "%s", target);
        return;
    }
    memcpy(out, real, a);
    out[a] = '/';
    memcpy(out + a + 1, name, b + 1);
}

int mt_outputs_check(const char *const *paths, size_t n, mt_diag_t *d)
{
    enum { MAX_OUTPUTS = 16 };
    static_assert(MAX_OUTPUTS >= 8, "room for every output option of one command");
    if (n > MAX_OUTPUTS)
        return mt_diag_set(d, MT_ERR_LIMIT, "mt_outputs_check: more than %d outputs", MAX_OUTPUTS);
    char id[MAX_OUTPUTS][PATH_MAX + 256];
    for (size_t i = 0; i < n; i++) {
        if (!paths[i])
            continue;
        char target[4096];
        int err = mt_output_resolve(paths[i], target, sizeof target, d);
        if (err)
            return err;
        identity(target, id[i], sizeof id[i]);
        for (size_t j = 0; j < i; j++)
            if (paths[j] && !strcmp(id[i], id[j]))
                return mt_diag_set(d, MT_ERR_INVALID, "%s and %s name the same file: one output would replace the other",
                                   paths[j], paths[i]);
    }
    return 0;
}

int atomic_file_open(atomic_file_t *af, const char *path, mt_diag_t *d)
{
    memset(af, 0, sizeof *af);
    int err = mt_output_resolve(path, af->path, sizeof af->path, d);
    if (err)
        return err;
    if (snprintf(af->tmp, sizeof af->tmp, "%s.tmp-XXXXXX", af->path) >= (int)sizeof af->tmp)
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
    if (stat(af->path, &st) == 0 && S_ISREG(st.st_mode)) {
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
    /* The rule once more, right before the rename: something other than a
     * regular file may have taken the name while we wrote. */
    struct stat st;
    if (!what && lstat(af->path, &st) == 0 && !S_ISREG(st.st_mode)) {
        unlink(af->tmp);
        af->tmp[0] = 0;
        return refuse(af->path, af->path, st.st_mode, d);
    }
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
