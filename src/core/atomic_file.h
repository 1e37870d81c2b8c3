/* Writing a file all-or-nothing: a temporary file in the same folder, renamed over the target on commit. */
#ifndef MT_CORE_ATOMIC_FILE_H
#define MT_CORE_ATOMIC_FILE_H

#include "core/error.h"

#include <stdio.h>

typedef struct atomic_file {
    FILE *f;          /* write here */
    char path[4096];  /* final name */
    char tmp[4200];   /* temporary name, same folder */
} atomic_file_t;

/* Creates the temporary file. Returns 0 or MT_ERR_IO / MT_ERR_RANGE with `d`
 * naming the path and the reason. */
int atomic_file_open(atomic_file_t *af, const char *path, mt_diag_t *d);
/* Flushes, fsyncs, closes and renames over the final name; on any failure
 * removes the temporary file, so no partial file is ever left. */
int atomic_file_commit(atomic_file_t *af, mt_diag_t *d);
/* Abandons the write (removes the temporary file). Safe after commit. */
void atomic_file_abort(atomic_file_t *af);

#endif
