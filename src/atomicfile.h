/* atomicfile: write-to-temporary-then-rename, so an output path holds either the complete new
 * file or whatever it held before — never a partial file.
 *
 * Contract: atomic_begin picks a unique temporary path in the destination's directory (so the
 * final rename stays on one file system) and checks that the directory is writable; the caller
 * writes the temporary file by any means, then calls atomic_commit (rename over the destination)
 * or atomic_abort (remove the temporary). Thread-safe (no shared state).
 */
#ifndef SRC_ATOMICFILE_H
#define SRC_ATOMICFILE_H

#include "common.h"

struct Diag;

#define ATOMIC_PATH_MAX 4096

typedef struct AtomicFile {
    char path[ATOMIC_PATH_MAX];        /* the destination */
    char temp_path[ATOMIC_PATH_MAX];   /* where the caller writes */
} AtomicFile;

/* Prepare to write `path`. Runtime error when the path is too long; input error when the
 * directory does not exist or is not writable, or when `path` is a directory. */
bool atomic_begin(AtomicFile *file, const char *path, struct Diag *diag);

/* Rename the temporary file over the destination. On failure the temporary is removed. */
bool atomic_commit(AtomicFile *file, struct Diag *diag);

/* Remove the temporary file (if it exists). */
void atomic_abort(AtomicFile *file);

/* Check, without writing anything, that `path` could be written (same checks as
 * atomic_begin). Used to reject a bad output path before a long render starts. */
bool atomic_check_writable(const char *path, struct Diag *diag);

#endif
