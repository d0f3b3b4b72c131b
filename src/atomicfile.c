#include "atomicfile.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "diag.h"

/* Directory part of `path` ("." when there is none). */
static void directory_of(const char *path, char *out, size_t out_len)
{
    const char *slash = strrchr(path, '/');
    if (!slash) {
        snprintf(out, out_len, ".");
    } else if (slash == path) {
        snprintf(out, out_len, "/");
    } else {
        snprintf(out, out_len, "%.*s", (int)(slash - path), path);
    }
}

bool atomic_check_writable(const char *path, Diag *diag)
{
    if (strlen(path) + 32 >= ATOMIC_PATH_MAX) {
        return diag_input(diag, NULL, "output path too long: '%s'", path);
    }
    if (path[0] == '\0') {
        return diag_input(diag, NULL, "empty output path");
    }
    struct stat st;
    if (stat(path, &st) == 0 && S_ISDIR(st.st_mode)) {
        return diag_input(diag, NULL, "output path '%s' is a directory", path);
    }
    char dir[ATOMIC_PATH_MAX];
    directory_of(path, dir, sizeof(dir));
    if (stat(dir, &st) != 0) {
        return diag_input(diag, NULL, "cannot write '%s': directory '%s' does not exist", path,
                          dir);
    }
    if (!S_ISDIR(st.st_mode)) {
        return diag_input(diag, NULL, "cannot write '%s': '%s' is not a directory", path, dir);
    }
    if (access(dir, W_OK | X_OK) != 0) {
        return diag_input(diag, NULL, "cannot write '%s': directory '%s' is not writable (%s)",
                          path, dir, strerror(errno));
    }
    return true;
}

bool atomic_begin(AtomicFile *file, const char *path, Diag *diag)
{
    if (!atomic_check_writable(path, diag)) {
        return false;
    }
    snprintf(file->path, sizeof(file->path), "%s", path);
    /* A hidden sibling unique to this process and this object, so concurrent writers of the
     * same destination never share a temporary. */
    const char *slash = strrchr(path, '/');
    const char *base = slash ? slash + 1 : path;
    int dir_len = slash ? (int)(slash - path + 1) : 0;
    snprintf(file->temp_path, sizeof(file->temp_path), "%.*s.%s.tmp-%ld-%lx", dir_len, path,
             base, (long)getpid(), (unsigned long)(uintptr_t)file);
    return true;
}

bool atomic_commit(AtomicFile *file, Diag *diag)
{
    if (rename(file->temp_path, file->path) != 0) {
        int err = errno;
        remove(file->temp_path);
        return diag_runtime(diag, NULL, "cannot write '%s': %s", file->path, strerror(err));
    }
    return true;
}

void atomic_abort(AtomicFile *file)
{
    remove(file->temp_path);
}
