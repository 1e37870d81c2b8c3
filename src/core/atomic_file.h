/* Files written all-or-nothing (temp file in the same folder, fsync, rename) and folder creation: the one mechanism every writer uses. */
#ifndef MT_CORE_ATOMIC_FILE_H
#define MT_CORE_ATOMIC_FILE_H

#include "core/error.h"

#include <stdio.h>

typedef struct atomic_file {
    FILE *f;          /* write here */
    char path[4096];  /* final name */
    char tmp[4200];   /* temporary name, same folder: "<path>.tmp-XXXXXX" */
} atomic_file_t;

/* Creates the temporary file next to `path` (so the rename stays on one file
 * system and a crash leaves at worst a stray "*.tmp-XXXXXX"). Its mode is the
 * mode of the file it will replace, or 0666 less the umask for a new file.
 * Returns 0, MT_ERR_NOENT (the folder does not exist), MT_ERR_RANGE (path too
 * long) or MT_ERR_IO, with `d` naming the path and the reason. */
int atomic_file_open(atomic_file_t *af, const char *path, mt_diag_t *d);
/* Flushes, fsyncs, closes, renames over the final name and syncs the folder;
 * on any failure removes the temporary file, so no partial file is ever left.
 * Returns 0 or MT_ERR_IO / MT_ERR_NOENT. */
int atomic_file_commit(atomic_file_t *af, mt_diag_t *d);
/* Abandons the write (removes the temporary file). Safe after commit. */
void atomic_file_abort(atomic_file_t *af);

/* mkdir -p: creates `dir` and its missing parents with `mode` (less the
 * umask). Returns 0, or MT_ERR_IO / MT_ERR_RANGE with `d` naming the folder. */
int mt_make_dirs(const char *dir, unsigned mode, mt_diag_t *d);
/* The same for the folder part of a file path ("a/b/c.png" -> "a/b"). */
int mt_make_parent_dirs(const char *path, unsigned mode, mt_diag_t *d);

#endif
