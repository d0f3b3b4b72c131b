/* replay: runs a fuzz target's LLVMFuzzerTestOneInput on every file named on the command line
 * (directories: every regular file in them), without libFuzzer. Built by the test compiler
 * with the sanitizers, so `make test` shows that no corpus input crashes, leaks or trips UB.
 * Prints the number of inputs; exits 1 when an argument cannot be read or holds no input. */
#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "harness.h"

static bool replay_file(const char *path)
{
    FILE *file = fopen(path, "rb");
    if (!file) {
        return false;
    }
    size_t cap = 4096;
    size_t used = 0;
    uint8_t *data = malloc(cap);
    bool ok = data != NULL;
    while (ok) {
        if (used == cap) {
            uint8_t *grown = realloc(data, cap * 2);
            ok = grown != NULL;
            if (!ok) {
                break;
            }
            data = grown;
            cap *= 2;
        }
        size_t got = fread(data + used, 1, cap - used, file);
        used += got;
        if (got == 0) {
            ok = !ferror(file);
            break;
        }
    }
    fclose(file);
    if (ok) {
        /* A copy of exactly `used` bytes, so reading past the input trips AddressSanitizer as it
         * does under libFuzzer. */
        uint8_t *exact = malloc(used ? used : 1);
        ok = exact != NULL;
        if (ok) {
            memcpy(exact, data, used);
            LLVMFuzzerTestOneInput(exact, used);
            free(exact);
        }
    }
    free(data);
    return ok;
}

static int compare_names(const void *a, const void *b)
{
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

/* Replay every regular file in `dir`, in name order; returns the count, or -1. */
static int replay_dir(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d) {
        return -1;
    }
    char **names = NULL;
    int count = 0;
    int cap = 0;
    bool ok = true;
    struct dirent *entry;
    while (ok && (entry = readdir(d)) != NULL) {
        if (entry->d_name[0] == '.') {
            continue;
        }
        if (count == cap) {
            cap = cap ? 2 * cap : 64;
            char **grown = realloc(names, (size_t)cap * sizeof(*names));
            ok = grown != NULL;
            names = ok ? grown : names;
        }
        if (ok) {
            names[count] = strdup(entry->d_name);
            ok = names[count++] != NULL;
        }
    }
    closedir(d);
    if (ok) {
        qsort(names, (size_t)count, sizeof(*names), compare_names);
    }
    int done = 0;
    for (int i = 0; ok && i < count; i++) {
        char path[4096];
        struct stat st;
        snprintf(path, sizeof(path), "%s/%s", dir, names[i]);
        if (stat(path, &st) == 0 && S_ISREG(st.st_mode)) {
            ok = replay_file(path);
            done += ok;
        }
    }
    for (int i = 0; i < count; i++) {
        free(names[i]);
    }
    free(names);
    return ok ? done : -1;
}

int main(int argc, char **argv)
{
    int total = 0;
    for (int i = 1; i < argc; i++) {
        struct stat st;
        int done = -1;
        if (stat(argv[i], &st) == 0 && S_ISDIR(st.st_mode)) {
            done = replay_dir(argv[i]);
        } else if (stat(argv[i], &st) == 0) {
            done = replay_file(argv[i]) ? 1 : -1;
        }
        if (done < 0) {
            fprintf(stderr, "replay: cannot read '%s'\n", argv[i]);
            return 1;
        }
        total += done;
    }
    printf("replayed %d inputs\n", total);
    return total > 0 ? 0 : 1;
}
