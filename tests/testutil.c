#include "testutil.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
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

#define TU_PI 3.14159265358979323846

bool tu_write_uv_sphere(const char *path, int nu, int nv)
{
    int verts = nu * (nv - 1) + 2;
    int tris = 2 * nu * (nv - 1);
    size_t cap = 64 * (size_t)(verts + tris) + 512;
    char *text = malloc(cap);
    if (!text) {
        return false;
    }
    size_t n = (size_t)snprintf(text, cap,
                                "ply\nformat ascii 1.0\nelement vertex %d\nproperty float x\n"
                                "property float y\nproperty float z\nelement face %d\n"
                                "property list uchar int vertex_indices\nend_header\n",
                                verts, tris);
    n += (size_t)snprintf(text + n, cap - n, "0 1 0\n0 -1 0\n");
    for (int j = 1; j < nv; j++) {
        double theta = TU_PI * j / nv;
        for (int i = 0; i < nu; i++) {
            double phi = 2.0 * TU_PI * i / nu;
            n += (size_t)snprintf(text + n, cap - n, "%.9g %.9g %.9g\n",
                                  sin(theta) * cos(phi), cos(theta), sin(theta) * sin(phi));
        }
    }
    /* Vertex of ring j (1-based) and segment i. */
#define RING(j, i) (2 + ((j) - 1) * nu + ((i) % nu))
    for (int i = 0; i < nu; i++) {
        n += (size_t)snprintf(text + n, cap - n, "3 0 %d %d\n", RING(1, i + 1), RING(1, i));
        n += (size_t)snprintf(text + n, cap - n, "3 1 %d %d\n", RING(nv - 1, i),
                              RING(nv - 1, i + 1));
    }
    for (int j = 1; j + 1 < nv; j++) {
        for (int i = 0; i < nu; i++) {
            n += (size_t)snprintf(text + n, cap - n, "3 %d %d %d\n3 %d %d %d\n", RING(j, i),
                                  RING(j, i + 1), RING(j + 1, i + 1), RING(j, i),
                                  RING(j + 1, i + 1), RING(j + 1, i));
        }
    }
#undef RING
    bool ok = n < cap && tu_write_file(path, text);
    free(text);
    return ok;
}
