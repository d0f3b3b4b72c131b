#include "testutil.h"

#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

const char *tu_data_dir(void)
{
    return "cmf";
}

void tu_tmp_path(char *out, size_t out_len, const char *name)
{
    mkdir("build", 0755);
    mkdir("build/tests", 0755);
    mkdir("build/tests/tmp", 0755);
    snprintf(out, out_len, "build/tests/tmp/%s", name);
}

const char *tu_cli(void)
{
    return "build/test/tristim";
}

int tu_run(const char *command, char *out, size_t out_len)
{
    char full[8192];
    snprintf(full, sizeof(full), "(%s) 2>&1", command);
    FILE *pipe = popen(full, "r");
    if (!pipe) {
        return -1;
    }
    size_t used = 0;
    if (out_len > 0) {
        out[0] = '\0';
    }
    char chunk[1024];
    size_t got;
    while ((got = fread(chunk, 1, sizeof(chunk), pipe)) > 0) {
        if (out_len > 0 && used < out_len - 1) {
            size_t take = got < out_len - 1 - used ? got : out_len - 1 - used;
            memcpy(out + used, chunk, take);
            used += take;
            out[used] = '\0';
        }
    }
    int status = pclose(pipe);
    if (status == -1 || !WIFEXITED(status)) {
        return -1;
    }
    return WEXITSTATUS(status);
}

bool tu_file_exists(const char *path)
{
    return access(path, F_OK) == 0;
}

bool tu_write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    if (!f) {
        return false;
    }
    bool ok = fputs(text, f) >= 0;
    return fclose(f) == 0 && ok;
}
