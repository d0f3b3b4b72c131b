/* dladdr is a GNU extension: it tells which file (executable or shared library) holds a code
 * address, which is how an embedded libtristim.so finds the data installed beside it. */
#define _GNU_SOURCE
#include "datadir.h"

#include <dlfcn.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "color.h"
#include "diag.h"

static bool holds_tables(const char *dir)
{
    char path[2 * PATH_MAX];
    snprintf(path, sizeof(path), "%s/%s", dir, COLOR_CMF_FILE);
    return access(path, R_OK) == 0;
}

/* An object inside this library: dladdr on its address names the file we were loaded from
 * (a data address, because ISO C does not allow converting a function pointer). */
static const char LOCATION_MARKER = 0;

/* Directory of the file (executable or shared library) that contains this code. */
static bool code_directory(char *out, size_t out_len)
{
    Dl_info info;
    char resolved[PATH_MAX];
    const char *file = NULL;
    if (dladdr(&LOCATION_MARKER, &info) && info.dli_fname && strchr(info.dli_fname, '/')) {
        file = info.dli_fname;
    }
    if (file && realpath(file, resolved)) {
        file = resolved;
    } else {
        ssize_t len = readlink("/proc/self/exe", resolved, sizeof(resolved) - 1);
        if (len <= 0) {
            return false;
        }
        resolved[len] = '\0';
        file = resolved;
    }
    const char *slash = strrchr(file, '/');
    if (!slash) {
        return false;
    }
    snprintf(out, out_len, "%.*s", (int)(slash - file), file);
    return true;
}

bool datadir_find(char *out, size_t out_len, Diag *diag)
{
    const char *env = getenv(DATADIR_ENV);
    if (env && env[0]) {
        if (!holds_tables(env)) {
            return diag_input(diag, NULL, "%s='%s' does not hold %s", DATADIR_ENV, env,
                              COLOR_CMF_FILE);
        }
        snprintf(out, out_len, "%s", env);
        return true;
    }
    static const char *const relative[] = {
        "/../share/tristim/cmf", "/../cmf", "/../../cmf", "/../../../cmf",
    };
    char base[PATH_MAX];
    if (code_directory(base, sizeof(base))) {
        for (size_t i = 0; i < ARRAY_LEN(relative); i++) {
            char candidate[PATH_MAX + 64];
            snprintf(candidate, sizeof(candidate), "%s%s", base, relative[i]);
            char resolved[PATH_MAX];
            if (holds_tables(candidate) && realpath(candidate, resolved)) {
                snprintf(out, out_len, "%s", resolved);
                return true;
            }
        }
    }
    if (holds_tables("cmf")) {
        snprintf(out, out_len, "cmf");
        return true;
    }
    return diag_input(diag, NULL,
                      "cannot find the spectral tables (%s): set %s to the directory holding "
                      "them (the source tree's cmf/ or <prefix>/share/tristim/cmf)",
                      COLOR_CMF_FILE, DATADIR_ENV);
}
