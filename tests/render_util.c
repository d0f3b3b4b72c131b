#include "render_util.h"

#include <criterion/criterion.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "diag.h"
#include "testutil.h"

RenderContext *ru_context(int threads)
{
    Diag diag;
    diag_init(&diag);
    RenderContext *ctx = render_context_create(tu_data_dir(), threads, &diag);
    cr_assert_not_null(ctx, "%s", diag.error);
    return ctx;
}

Scene *ru_load_text(const char *name, const char *yaml)
{
    char path[512];
    tu_tmp_path(path, sizeof(path), name);
    cr_assert(tu_write_file(path, yaml));
    return ru_load_file(path);
}

Scene *ru_load_file(const char *path)
{
    Diag diag;
    diag_init(&diag);
    Scene *scene = scene_load(path, tu_data_dir(), &diag);
    cr_assert_not_null(scene, "%s", diag.error);
    cr_assert_eq(diag.warning_count, 0, "%s", diag.warnings[0]);
    return scene;
}

RenderHooks ru_estimate_hooks(RenderEstimateFn estimate, void *user)
{
    RenderHooks hooks = {0};
    hooks.estimate = estimate;
    hooks.estimate_user = user;
    hooks.estimate_every_s = 0.0;
    return hooks;
}

void ru_options(const Scene *scene, RenderOptions *opt)
{
    Diag diag;
    diag_init(&diag);
    cr_assert(render_options_init(opt, scene, &diag), "%s", diag.error);
    const char *name = getenv("TRISTIM_TEST_SAMPLER");
    if (name && name[0]) {
        int found = -1;
        for (int k = 0; k < SAMPLER_KIND_COUNT; k++) {
            found = strcmp(name, sampler_names[k]) == 0 ? k : found;
        }
        cr_assert_geq(found, 0, "TRISTIM_TEST_SAMPLER=%s: expected sobol or random", name);
        opt->sampler = (SamplerKind)found;
        if (opt->sampler == SAMPLER_RANDOM) {
            opt->sequence = WL_SEQ_QMC;
        }
    }
}

void ru_render(RenderContext *ctx, const Scene *scene, const char *mode, int sequence, int spp,
               uint64_t seed, int width, int height, Image *image)
{
    Diag diag;
    diag_init(&diag);
    RenderOptions opt;
    ru_options(scene, &opt);
    char why[256];
    if (mode) {
        cr_assert(wl_mode_parse(mode, &opt.wavelengths, why, sizeof(why)), "%s", why);
    }
    if (sequence >= 0) {
        opt.sequence = (WavelengthSequence)sequence;
    }
    if (spp) {
        opt.spp = spp;
    }
    opt.seed = seed;
    if (width) {
        opt.width = width;
        opt.height = height;
    }
    RenderStats stats;
    cr_assert(render_image(ctx, scene, &opt, NULL, image, &stats, &diag), "%s", diag.error);
    cr_assert_eq(stats.counters.nonfinite, 0, "%llu non-finite samples",
                 (unsigned long long)stats.counters.nonfinite);
    cr_assert_eq(stats.passes, opt.spp);
}

void ru_blocks(RenderContext *ctx, const Scene *scene, const char *mode, int sequence, int spp,
               int runs, uint64_t seed_base, int width, int height, RuBlocks *out)
{
    out->bx = width / RU_BLOCK;
    out->by = height / RU_BLOCK;
    out->runs = runs;
    int blocks = out->bx * out->by;
    cr_assert_leq(blocks, RU_MAX_BLOCKS);
    cr_assert_geq(runs, 2);
    double sum[RU_MAX_BLOCKS][3] = {{0}};
    double sum2[RU_MAX_BLOCKS][3] = {{0}};
    for (int r = 0; r < runs; r++) {
        Image image;
        ru_render(ctx, scene, mode, sequence, spp, seed_base + (uint64_t)r, width, height, &image);
        for (int b = 0; b < blocks; b++) {
            int x0 = (b % out->bx) * RU_BLOCK;
            int y0 = (b / out->bx) * RU_BLOCK;
            double m[3] = {0, 0, 0};
            for (int y = y0; y < y0 + RU_BLOCK; y++) {
                for (int x = x0; x < x0 + RU_BLOCK; x++) {
                    for (int c = 0; c < 3; c++) {
                        m[c] += (double)ru_pixel(&image, x, y)[c] / (RU_BLOCK * RU_BLOCK);
                    }
                }
            }
            for (int c = 0; c < 3; c++) {
                sum[b][c] += m[c];
                sum2[b][c] += m[c] * m[c];
            }
        }
        image_free(&image);
    }
    for (int b = 0; b < blocks; b++) {
        for (int c = 0; c < 3; c++) {
            double mean = sum[b][c] / runs;
            double var = fmax(sum2[b][c] / runs - mean * mean, 0.0) * runs / (runs - 1);
            out->mean[b][c] = mean;
            out->se[b][c] = sqrt(var / runs);
        }
    }
}

double ru_blocks_max_z(const RuBlocks *a, const RuBlocks *b, int *worst_block, int *worst_c)
{
    double worst = 0.0;
    for (int k = 0; k < a->bx * a->by; k++) {
        for (int c = 0; c < 3; c++) {
            double se = sqrt(a->se[k][c] * a->se[k][c] + b->se[k][c] * b->se[k][c]);
            double z = fabs(a->mean[k][c] - b->mean[k][c]) / fmax(se, 1e-12);
            if (z > worst) {
                worst = z;
                *worst_block = k;
                *worst_c = c;
            }
        }
    }
    return worst;
}

void ru_assert_blocks_agree(const RuBlocks *a, const RuBlocks *b, double z_limit,
                            const char *what)
{
    int k = 0;
    int c = 0;
    double z = ru_blocks_max_z(a, b, &k, &c);
    printf("%s: largest block deviation %.2f standard errors\n", what, z);
    fflush(stdout);
    cr_assert_lt(z, z_limit, "%s: block %d %c: %.5f vs %.5f (se %.2g, %.2g)", what, k, "XYZ"[c],
                 a->mean[k][c], b->mean[k][c], a->se[k][c], b->se[k][c]);
}

double ru_mean_variance(RenderContext *ctx, const Scene *scene, const char *mode, int sequence,
                        int spp, int runs, uint64_t seed_base, int width, int height)
{
    size_t n = 3 * (size_t)width * (size_t)height;
    double *sum = calloc(n, sizeof(double));
    double *sum2 = calloc(n, sizeof(double));
    cr_assert(sum && sum2);
    for (int r = 0; r < runs; r++) {
        Image image;
        ru_render(ctx, scene, mode, sequence, spp, seed_base + (uint64_t)r, width, height, &image);
        for (size_t i = 0; i < n; i++) {
            double v = (double)image.xyz[i];
            sum[i] += v;
            sum2[i] += v * v;
        }
        image_free(&image);
    }
    double total = 0.0;
    for (size_t i = 0; i < n; i++) {
        double mean = sum[i] / runs;
        total += fmax(sum2[i] / runs - mean * mean, 0.0) * runs / (runs - 1);
    }
    free(sum);
    free(sum2);
    return total / (double)n;
}

/* FNV-1a, 64 bits: the cache key of a reference. */
static uint64_t fnv1a(uint64_t h, const void *data, size_t n)
{
    const unsigned char *p = data;
    for (size_t i = 0; i < n; i++) {
        h = (h ^ p[i]) * 1099511628211ull;
    }
    return h;
}

void ru_reference(const char *name, const char *scene_path, const char *args, Image *image)
{
    const char *cli = "bin/tristim";
    struct stat st;
    cr_assert(stat(cli, &st) == 0, "%s: no release CLI to render references with (run make)",
              cli);
    FILE *f = fopen(scene_path, "rb");
    cr_assert_not_null(f, "%s: cannot read", scene_path);
    uint64_t key = 14695981039346656037ull;
    char chunk[4096];
    size_t got;
    while ((got = fread(chunk, 1, sizeof(chunk), f)) > 0) {
        key = fnv1a(key, chunk, got);
    }
    fclose(f);
    key = fnv1a(key, args, strlen(args) + 1);
    long long identity[2] = {(long long)st.st_size, (long long)st.st_mtime};
    key = fnv1a(key, identity, sizeof(identity));
    mkdir("build", 0755);
    mkdir("build/tests", 0755);
    mkdir("build/tests/refs", 0755);
    char exr[512];
    snprintf(exr, sizeof(exr), "build/tests/refs/%s-%016llx.exr", name, (unsigned long long)key);
    if (!tu_file_exists(exr)) {
        char command[4096];
        snprintf(command, sizeof(command), "%s render %s %s --threads 2 --quiet -o %s", cli,
                 scene_path, args, exr);
        char out[2048];
        int status = tu_run(command, out, sizeof(out));
        cr_assert_eq(status, 0, "%s: exit %d: %s", command, status, out);
    }
    Diag diag;
    diag_init(&diag);
    cr_assert(exr_read(exr, image, &diag), "%s", diag.error);
}
