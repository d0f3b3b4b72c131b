/* bench: throughput and estimator figures (`make bench`). Not a test: it asserts nothing and
 * its timings depend on the machine; every ratio is measured within one run.
 *
 *   1. The path tracer against bare Embree on the same geometry: camera samples and rays per
 *      second (wall and CPU), next to the raw rtcIntersect1 rate of random rays on the same
 *      Embree scene, on one thread; the ratio of the per-CPU-second rates is the share of bare
 *      ray-casting speed the renderer keeps.
 *   2. Every wavelength mode's cost per camera sample relative to rgb (the paper's "costs about
 *      as much as RGB", measured).
 *   3. The wavelength part of the error alone, per mode, on measured spectra (the worked
 *      simulation behind the README's mode guidance): RMSE of one sample per pixel relative to
 *      tristimulus:1, and the gain of the qmc sequence at 256 samples. */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "arena.h"
#include "color.h"
#include "datadir.h"
#include "diag.h"
#include "geometry.h"
#include "image.h"
#include "render.h"
#include "scene.h"
#include "table.h"

static int fail(const Diag *diag)
{
    fprintf(stderr, "%s\n", diag->error);
    return diag->kind == DIAG_INPUT ? 2 : 1;
}

/* Render at 320x240 with `mode` for `spp` samples; false on error. */
static bool timed_render(RenderContext *ctx, const Scene *scene, const char *mode, int spp,
                         RenderStats *st, Diag *diag)
{
    RenderOptions opt;
    char why[256];
    if (!render_options_init(&opt, scene, diag)) {
        return false;
    }
    if (!wl_mode_parse(mode, &opt.wavelengths, why, sizeof(why))) {
        return diag_input(diag, NULL, "%s", why);
    }
    opt.spp = spp;
    opt.time_s = 0.0;
    opt.width = 320;
    opt.height = 240;
    Image image;
    bool ok = render_image(ctx, scene, &opt, &image, st, diag);
    image_free(&image);
    return ok;
}

static int bench_throughput(RenderContext *ctx, const Scene *scene, const char *scene_path,
                            Diag *diag)
{
    GeomDevice *device = geom_device_create(1, diag);
    Geometry *geom = device ? geom_create(device, scene, diag) : NULL;
    if (!geom) {
        geom_device_destroy(device);
        return fail(diag);
    }
    long hits = 0;
    const long raw_rays = 4000000;
    double raw_rate = geom_bench_raw_rays(geom, raw_rays, 1, &hits);
    printf("== 1. renderer against bare Embree: %s, %d threads\n", scene_path,
           render_context_threads(ctx));
    printf("raw rtcIntersect1, random rays in the scene bounds, 1 thread: %.2f Mrays per "
           "CPU-second (%ld rays, %.0f%% hit)\n", raw_rate * 1e-6, raw_rays,
           100.0 * (double)hits / (double)raw_rays);
    printf("%-16s %6s %6s %12s %14s %12s %12s %8s\n", "mode", "spp", "lanes", "samples/s",
           "samples/cpu-s", "rays/s", "rays/cpu-s", "ratio");
    struct {
        const char *mode;
        int spp;
    } runs[] = {{"tristimulus:1", 16}, {"spectral:400", 6}};
    int status = 0;
    for (size_t i = 0; i < sizeof(runs) / sizeof(runs[0]); i++) {
        RenderStats st;
        if (!timed_render(ctx, scene, runs[i].mode, runs[i].spp, &st, diag)) {
            status = fail(diag);
            break;
        }
        double rays_per_cpu = (double)st.rays / st.cpu_seconds;
        printf("%-16s %6d %6d %12.0f %14.0f %12.0f %12.0f %7.1f%%\n", runs[i].mode, st.passes,
               st.lanes, (double)st.paths / st.seconds, (double)st.paths / st.cpu_seconds,
               (double)st.rays / st.seconds, rays_per_cpu, 100.0 * rays_per_cpu / raw_rate);
    }
    printf("ratio = renderer rays per CPU-second / raw rtcIntersect1 rays per CPU-second\n\n");
    geom_destroy(geom);
    geom_device_destroy(device);
    return status;
}

static int bench_mode_costs(RenderContext *ctx, const Scene *scene, Diag *diag)
{
    static const char *const modes[] = {"rgb", "xyz", "tristimulus:1", "tristimulus-mis:1",
                                        "hero:3", "tristimulus:5", "hero:15", "spectral:16",
                                        "spectral:400"};
    printf("== 2. cost per camera sample relative to rgb (320x240, CPU time)\n");
    printf("%-18s %6s %6s %14s %10s\n", "mode", "spp", "lanes", "us/sample(cpu)", "vs rgb");
    double rgb_cost = 0.0;
    for (size_t i = 0; i < sizeof(modes) / sizeof(modes[0]); i++) {
        int spp = strcmp(modes[i], "spectral:400") == 0 ? 4 : 16;
        RenderStats st;
        if (!timed_render(ctx, scene, modes[i], spp, &st, diag)) {
            return fail(diag);
        }
        double cost = st.cpu_seconds / (double)st.paths;
        if (i == 0) {
            rgb_cost = cost;
        }
        printf("%-18s %6d %6d %14.3f %9.2fx\n", modes[i], st.passes, st.lanes, cost * 1e6,
               cost / rgb_cost);
    }
    printf("\n");
    return 0;
}

/* A piecewise curve equal to a * b on the lane grid (exact where both are linear between
 * whole nanometres, which holds for every table in cmf/). */
static Curve product_on_grid(const Curve *a, const Curve *b, Arena *arena, Diag *diag)
{
    float *l = arena_alloc(arena, SPEC_GRID_COUNT, sizeof(float), diag);
    float *v = arena_alloc(arena, SPEC_GRID_COUNT, sizeof(float), diag);
    if (!l || !v) {
        return curve_constant(0.0f);
    }
    for (int i = 0; i < SPEC_GRID_COUNT; i++) {
        l[i] = (float)(SPEC_GRID_LO + i);
        v[i] = curve_eval(a, l[i]) * curve_eval(b, l[i]);
    }
    return curve_piecewise(l, v, SPEC_GRID_COUNT);
}

static int bench_estimators(const Color *color, const char *data_dir, Diag *diag)
{
    static const char *const modes[] = {"tristimulus:1", "tristimulus-mis:1", "hero:3",
                                        "spectral:3", "tristimulus:5", "tristimulus-mis:5",
                                        "hero:15", "spectral:15"};
    static const char *const labels[] = {"t:1 RMSE", "mis:1", "hero:3", "spec:3", "t:5",
                                         "mis:5", "hero:15", "spec:15"};
    enum { MODES = sizeof(modes) / sizeof(modes[0]), PIXELS = 4000 };
    Arena arena;
    arena_init(&arena);
    Curve ill[3];
    const char *ill_names[3] = {"D65", "F12", "A"};
    for (int i = 0; i < 3; i++) {
        if (!color_load_builtin(color_find_builtin(ill_names[i]), data_dir, NULL, &arena, &ill[i],
                                diag)) {
            arena_free(&arena);
            return fail(diag);
        }
        ill[i].scale = (float)(1.0 / color_luminance(color, &ill[i], 380.0f, 780.0f));
    }
    char path[4200];
    snprintf(path, sizeof(path), "%s/colorchecker_ohta.csv", data_dir);
    Table checker;
    if (!table_load(path, NULL, &arena, &checker, diag)) {
        arena_free(&arena);
        return fail(diag);
    }
    struct {
        char name[48];
        Curve curve;
    } spectra[32];
    int n = 0;
    snprintf(spectra[n].name, sizeof(spectra[n].name), "E (constant)");
    spectra[n++].curve = curve_constant(1.0f);
    for (int i = 0; i < 3; i++) {
        snprintf(spectra[n].name, sizeof(spectra[n].name), "%s", ill_names[i]);
        spectra[n++].curve = ill[i];
    }
    const char *patches[] = {"white_9_5", "foliage", "green", "red", "blue_sky", "yellow",
                             "purple"};
    for (size_t p = 0; p < sizeof(patches) / sizeof(patches[0]); p++) {
        float *l = NULL;
        float *v = NULL;
        if (!table_extract(&checker, table_find_column(&checker, patches[p]), &arena, &l, &v,
                           diag)) {
            arena_free(&arena);
            return fail(diag);
        }
        Curve r = curve_piecewise(l, v, checker.rows);
        for (int k = 0; k < 2; k++) {
            snprintf(spectra[n].name, sizeof(spectra[n].name), "%s x %s", patches[p],
                     ill_names[k]);
            spectra[n++].curve = product_on_grid(&r, &ill[k], &arena, diag);
        }
    }
    printf("== 3. wavelength error alone: RMSE of 1 sample per pixel (random sequence), "
           "relative to tristimulus:1\n");
    printf("(t = tristimulus, mis = tristimulus-mis, spec = spectral; the qmc column is "
           "tristimulus:1's RMSE ratio random / qmc at 256 samples per pixel)\n");
    printf("%-22s", "spectrum");
    for (int m = 0; m < MODES; m++) {
        printf(" %9s", labels[m]);
    }
    printf(" %9s\n", "qmc gain");
    for (int s = 0; s < n; s++) {
        double base = 0.0;
        printf("%-22s", spectra[s].name);
        for (int m = 0; m < MODES; m++) {
            WavelengthMode mode;
            WavelengthSampler sampler;
            char why[256];
            double mean[3], se[3];
            wl_mode_parse(modes[m], &mode, why, sizeof(why));
            wl_sampler_init(&sampler, &mode, WL_SEQ_RANDOM, 380.0f, 780.0f, color, why,
                            sizeof(why));
            double e = wl_measure_error(&sampler, &spectra[s].curve, 1, PIXELS,
                                        100 + (uint64_t)m, mean, se);
            if (m == 0) {
                base = e;
                printf(" %9.5f", e);
            } else if (base > 1e-6) {
                printf(" %9.2f", e / base);
            } else {
                printf(" %9.1e", e);   /* tristimulus:1 is exact here: absolute RMSE */
            }
        }
        /* RMSE ratio random / qmc for tristimulus:1 at 256 samples per pixel. */
        WavelengthMode t1;
        WavelengthSampler rnd, qmc;
        char why[256];
        double mean[3], se[3];
        wl_mode_parse("tristimulus:1", &t1, why, sizeof(why));
        wl_sampler_init(&rnd, &t1, WL_SEQ_RANDOM, 380.0f, 780.0f, color, why, sizeof(why));
        wl_sampler_init(&qmc, &t1, WL_SEQ_QMC, 380.0f, 780.0f, color, why, sizeof(why));
        double er = wl_measure_error(&rnd, &spectra[s].curve, 256, 200, 7, mean, se);
        double eq = wl_measure_error(&qmc, &spectra[s].curve, 256, 200, 8, mean, se);
        if (er > 1e-6) {
            printf(" %8.1fx\n", er / eq);
        } else {
            printf(" %9s\n", "exact");
        }
    }
    printf("(columns after the first: RMSE / tristimulus:1's RMSE, < 1 is better; where "
           "tristimulus:1 is exact, the absolute RMSE)\n");
    arena_free(&arena);
    return 0;
}

int main(int argc, char **argv)
{
    const char *scene_path = argc > 1 ? argv[1] : "scenes/cornell.yaml";
    Diag diag;
    diag_init(&diag);
    char data_dir[4096];
    if (!datadir_find(data_dir, sizeof(data_dir), &diag)) {
        return fail(&diag);
    }
    Scene *scene = scene_load(scene_path, data_dir, &diag);
    if (!scene) {
        return fail(&diag);
    }
    RenderContext *ctx = render_context_create(data_dir, 0, &diag);
    int status = ctx ? 0 : fail(&diag);
    if (status == 0) {
        status = bench_throughput(ctx, scene, scene_path, &diag);
    }
    if (status == 0) {
        status = bench_mode_costs(ctx, scene, &diag);
    }
    if (status == 0) {
        status = bench_estimators(render_context_color(ctx), data_dir, &diag);
    }
    render_context_destroy(ctx);
    scene_destroy(scene);
    return status;
}
