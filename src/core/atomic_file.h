/* Files written all-or-nothing (temp file in the same folder, fsync, rename), the rule for which paths may be written, and folder creation: the one mechanism every writer uses. */
#ifndef MT_CORE_ATOMIC_FILE_H
#define MT_CORE_ATOMIC_FILE_H

#include "core/error.h"

#include <stddef.h>
#include <stdio.h>

/* The rule for every output (--json, --out, --report, --png, captures,
 * recordings, exports, the partition cache), in one place:
 *   - a regular file, or a path that does not exist yet (in a folder that
 *     does), is replaced atomically: a temporary file in the same folder,
 *     fsync, rename over it, so a reader sees the old file or the new one,
 *     never half of one, and a failure leaves the old one;
 *   - a symbolic link is followed (a chain of them too, also one that points
 *     to a file not there yet) and its target replaced the same way; the link
 *     stays;
 *   - anything else (a folder, FIFO, socket, character or block device such
 *     as /dev/null or /dev/full, or /dev/stdout naming one) is refused with
 *     one line and never written, so an output option cannot turn a device
 *     node into a file or block on a pipe.
 * A command checks all of its outputs with mt_outputs_check before it does
 * any work or writes the first one, so a typo in the second output does not
 * cost the first (or a long replay); atomic_file_open applies the same rule
 * again when it writes. */

/* The file a write to `path` replaces: `path` itself, or the end of its chain
 * of symbolic links, into `target` (cap bytes). Returns 0, or with `d` naming
 * the path: MT_ERR_INVALID (empty path; a folder, FIFO, socket or device; too
 * many links), MT_ERR_NOENT (its folder does not exist or is not a folder),
 * MT_ERR_IO (the folder cannot be written into), MT_ERR_RANGE (too long).
 * Thread-safe. */
int mt_output_resolve(const char *path, char *target, size_t cap, mt_diag_t *d);
/* mt_output_resolve without the result: may `path` be written? */
int mt_output_check(const char *path, mt_diag_t *d);
/* Every output of one command (NULL entries are options not given): each
 * passes mt_output_check, and no two name the same file (after links), which
 * would make one output silently replace the other. Thread-safe. */
int mt_outputs_check(const char *const *paths, size_t n, mt_diag_t *d);

typedef struct atomic_file {
    FILE *f;          /* write here */
    char path[4096];  /* final name: the file replaced (a link's target) */
    char tmp[4200];   /* temporary name, same folder: "<path>.tmp-XXXXXX" */
} atomic_file_t;

/* Resolves `path` by the rule above and creates the temporary file next to
 * the file it replaces (so the rename stays on one file system and a crash
 * leaves at worst a stray "*.tmp-XXXXXX"). Its mode is the mode of the file
 * it will replace, or 0666 less the umask for a new file. Returns 0,
 * mt_output_resolve's errors, or MT_ERR_IO, with `d` naming the path and the
 * reason. */
int atomic_file_open(atomic_file_t *af, const char *path, mt_diag_t *d);
/* Flushes, fsyncs, closes, renames over the final name and syncs the folder;
 * on any failure (also when something other than a regular file took the
 * final name meanwhile) removes the temporary file, so no partial file is
 * ever left. Returns 0 or MT_ERR_IO / MT_ERR_NOENT / MT_ERR_INVALID. */
int atomic_file_commit(atomic_file_t *af, mt_diag_t *d);
/* Abandons the write (removes the temporary file). Safe after commit. */
void atomic_file_abort(atomic_file_t *af);

/* mkdir -p: creates `dir` and its missing parents with `mode` (less the
 * umask). Returns 0, or MT_ERR_IO / MT_ERR_RANGE with `d` naming the folder. */
int mt_make_dirs(const char *dir, unsigned mode, mt_diag_t *d);
/* The same for the folder part of a file path ("a/b/c.png" -> "a/b"). */
int mt_make_parent_dirs(const char *path, unsigned mode, mt_diag_t *d);

#endif
