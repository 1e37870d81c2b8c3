/* All-or-nothing file writes (temp file + fsync + rename). */
#include "core/atomic_file.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

int atomic_file_open(atomic_file_t *af, const char *path, mt_diag_t *d)
{
    memset(af, 0, sizeof *af);
    if (snprintf(af->path, sizeof af->path, "%s", path) >= (int)sizeof af->path ||
        snprintf(af->tmp, sizeof af->tmp, "%s.tmp-XXXXXX", path) >= (int)sizeof af->tmp)
        return mt_diag_set(d, MT_ERR_RANGE, "%s: path too long", path);
    int fd = mkstemp(af->tmp);
    if (fd < 0) {
        int e = errno;
        af->tmp[0] = 0;
        return mt_diag_set(d, MT_ERR_IO, "%s: cannot write: %s", path, strerror(e));
    }
    /* mkstemp makes 0600; a normal output file is 0644 (less the umask). */
    mode_t um = umask(0);
    umask(um);
    fchmod(fd, 0666 & ~um);
    af->f = fdopen(fd, "wb");
    if (!af->f) {
        int e = errno;
        close(fd);
        unlink(af->tmp);
        af->tmp[0] = 0;
        return mt_diag_set(d, MT_ERR_IO, "%s: cannot write: %s", path, strerror(e));
    }
    return 0;
}

int atomic_file_commit(atomic_file_t *af, mt_diag_t *d)
{
    if (!af->f)
        return mt_diag_set(d, MT_ERR_USAGE, "%s: not open", af->path);
    int bad = ferror(af->f) || fflush(af->f) != 0 || fsync(fileno(af->f)) != 0;
    int e = errno;
    if (fclose(af->f) != 0 && !bad) {
        bad = 1;
        e = errno;
    }
    af->f = NULL;
    if (!bad && rename(af->tmp, af->path) != 0) {
        bad = 1;
        e = errno;
    }
    if (bad) {
        unlink(af->tmp);
        af->tmp[0] = 0;
        return mt_diag_set(d, MT_ERR_IO, "%s: write failed: %s", af->path, strerror(e));
    }
    af->tmp[0] = 0;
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
