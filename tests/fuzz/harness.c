#include "harness.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* mkdir -p for every directory in `path` before its last '/'. */
static bool make_parents(char *path)
{
    for (char *p = path + 1; *p; p++) {
        if (*p != '/') {
            continue;
        }
        *p = '\0';
        bool ok = mkdir(path, 0755) == 0 || errno == EEXIST;
        *p = '/';
        if (!ok) {
            return false;
        }
    }
    return true;
}

bool fuzz_scratch_path(char *out, size_t out_len, const char *target, const char *name)
{
    const char *root = getenv("TRISTIM_FUZZ_SCRATCH");
    if (!root || !root[0]) {
        root = "build/fuzz/scratch";
    }
    int n = snprintf(out, out_len, "%s/%s/%s", root, target, name);
    return n > 0 && (size_t)n < out_len && make_parents(out);
}

bool fuzz_write_file(const char *path, const uint8_t *data, size_t size)
{
    FILE *file = fopen(path, "wb");
    if (!file) {
        return false;
    }
    bool ok = fwrite(data, 1, size, file) == size;
    return fclose(file) == 0 && ok;
}

bool fuzz_copy_once(const char *from, const char *to)
{
    if (access(to, F_OK) == 0) {
        return true;
    }
    FILE *in = fopen(from, "rb");
    if (!in) {
        return false;
    }
    FILE *out = fopen(to, "wb");
    bool ok = out != NULL;
    char buf[4096];
    size_t got;
    while (ok && (got = fread(buf, 1, sizeof(buf), in)) > 0) {
        ok = fwrite(buf, 1, got, out) == got;
    }
    ok = ok && !ferror(in);
    fclose(in);
    if (out) {
        ok = fclose(out) == 0 && ok;
    }
    return ok;
}

void fuzz_fail(const char *what, const char *path)
{
    fprintf(stderr, "fuzz harness: %s '%s': %s\n", what, path, strerror(errno));
    abort();
}
