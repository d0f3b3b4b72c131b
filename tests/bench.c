/* bench: throughput and estimator figures (`make bench`). Not a test: it asserts nothing and
 * its timings depend on the machine; every ratio is measured within one run.
 *
 *   1. The path tracer against bare Embree on the same geometry: camera samples and rays per
 *      second (wall and CPU), next to the raw rtcIntersect1 rate of random rays on the same
 *      Embree scene, on one thread; the ratio of the per-CPU-second rates is the share of bare
 *      ray-casting speed the renderer keeps, per mode the median over three rounds.
 *   2. Every wavelength mode's cost per camera sample relative to rgb (the paper's "costs about
 *      as much as RGB", measured).
 *   3. The wavelength part of the error alone, per mode, on measured spectra (the worked
 *      simulation behind the README's mode guidance): RMSE of one sample per pixel relative to
 *      tristimulus:1, and the gain of the qmc sequence at 256 samples.
 *   4. Photon mapping: photons per second, the share of pass time spent in the lookup, bytes
 *      per hit point and per photon and the peak working set, on cornell and on the caustic
 *      scene; and the two indexes that pair photons with hit points — photon_lookup over the
 *      photons queried once per hit point (ppm's photon index) and hit_grid over the hit points
 *      queried once per photon (ppm's hit-point index) — each of both kinds, the hash grid and
 *      FLANN's kd-trees (built on one thread and on every CPU, queried on one), at three radii
 *      and with mixed radii: build and query seconds and the index's bytes, on the same data.
 *   `build/bench SCENE N` runs section N alone.
 *   5. The sampler: per wavelength mode, Sobol' against random numbers on cornell and on the
 *      dispersion scene (pt, 128x96): the error of one render as the RMSE between two renders
 *      with different seeds divided by sqrt(2) (no reference needed: for an unbiased estimator
 *      that is its standard deviation), at 32 and 128 spp; error x sqrt(spp); CPU seconds per
 *      sample; and the time to an error of 1 % of the mean Y, extrapolated along the measured
 *      log-log slope.
 *   6. Auto costs: the per-unit weights of `--wavelengths auto`'s cost model (wl_auto.h). On one
 *      thread, pt renders of cornell, the dispersion scene, the F12 panels, the thin-film
 *      scene (every auto candidate) and the furnace and ppm renders of cornell, in modes of 3
 *      to 16 lanes; a least-squares fit of CPU ns = the sum over the path counters the model
 *      prices (path_counters.h: rays, also per BVH level, lanes shaded, lanes drawn by CDF
 *      inversion, thin-film lanes, records stored, records returned by lookups, conductor
 *      lanes), and the camera samples, which it does not, of a weight times the count, next to
 *      the constants in wl_auto.h and each run's predicted / measured time.
 *   7. Photon mapping at scale: 64x48 to 1280x960 and 10^4 to 10^6 photons a pass, photons per
 *      second, lookup share, bytes per hit point and photon, peak memory, 2- over 1-thread
 *      speed.
 *   8. Photon tracing against bare Embree on the dispersion scene: photons and rays per CPU-second
 *      of a ppm render with almost no eye paths, next to the raw rtcIntersect1 rate on its
 *      geometry. */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "arena.h"
#include "color.h"
#include "compare.h"
#include "datadir.h"
#include "diag.h"
#include "geometry.h"
#include "hit_grid.h"
#include "image.h"
#include "render.h"
#include "scene.h"
#include "light.h"
#include "kdtree.h"
#include "order_stat.h"
#include "parallel.h"
#include "photon_lookup.h"
#include "rng.h"
#include "sampling.h"
#include "spectra_builtin.h"
#include "table.h"
#include "wl_auto.h"
#include "wl_pilot.h"
#include <time.h>

static int fail(const Diag *diag)
{
    fprintf(stderr, "%s\n", diag->error);
    return diag->kind == DIAG_INPUT ? 2 : 1;
}

/* A render of `scene` at width x height with `mode`, `sampler`, `spp` (pt) or passes of 20 000
 * photons (ppm) and `seed`; the image goes to `image` (freed here when NULL). */
static bool bench_render(RenderContext *ctx, const Scene *scene, IntegratorKind integrator,
                         const char *mode, SamplerKind sampler, int spp, uint64_t seed, int width,
                         int height, Image *image, RenderStats *st, Diag *diag)
{
    RenderOptions opt;
    char why[256];
    if (!render_options_init(&opt, scene, diag)) {
        return false;
    }
    if (!wl_mode_parse(mode, &opt.wavelengths, why, sizeof(why))) {
        return diag_input(diag, NULL, "%s", why);
    }
    opt.integrator = integrator;
    opt.sampler = sampler;
    opt.spp = spp;
    opt.passes = spp;
    opt.photons = 20000;
    opt.time_s = 0.0;
    opt.seed = seed;
    opt.width = width;
    opt.height = height;
    Image local;
    bool ok = render_image(ctx, scene, &opt, NULL, image ? image : &local, st, diag);
    if (ok && !image) {
        image_free(&local);
    }
    return ok;
}

/* Render at 320x240 with `mode` for `spp` samples (the default sampler); false on error. */
static bool timed_render(RenderContext *ctx, const Scene *scene, const char *mode, int spp,
                         RenderStats *st, Diag *diag)
{
    return bench_render(ctx, scene, INTEGRATOR_PT, mode, SAMPLER_SOBOL, spp, 1, 320, 240, NULL, st,
                        diag);
}

/* `opt` set to a ppm render of `passes` passes of `photons` at width x height, untimed. */
static void ppm_run(RenderOptions *opt, int passes, int64_t photons, int width, int height)
{
    opt->integrator = INTEGRATOR_PPM;
    opt->passes = passes;
    opt->photons = photons;
    opt->time_s = 0.0;
    opt->width = width;
    opt->height = height;
}

/* Bare Embree on `scene`'s geometry (its own 1-thread device): rtcIntersect1 rays per
 * CPU-second of random rays in the scene bounds (`seed` picks them), printed; 0 with a Diag
 * error. */
static double raw_ray_rate(const Scene *scene, uint64_t seed, bool verbose, Diag *diag)
{
    GeomDevice *device = geom_device_create(1, diag);
    Geometry *geom = device ? geom_create(device, scene, diag) : NULL;
    if (!geom) {
        geom_device_destroy(device);
        return 0.0;
    }
    long hits = 0;
    const long raw_rays = 4000000;
    double raw_rate = geom_bench_raw_rays(geom, raw_rays, seed, &hits);
    if (verbose) {
        printf("raw rtcIntersect1, random rays in the scene bounds, 1 thread: %.2f Mrays per "
               "CPU-second (%ld rays, %.0f%% hit)\n", raw_rate * 1e-6, raw_rays,
               100.0 * (double)hits / (double)raw_rays);
    }
    geom_destroy(geom);
    geom_device_destroy(device);
    return raw_rate;
}

static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a;
    double y = *(const double *)b;
    return (x > y) - (x < y);
}

#define THROUGHPUT_ROUNDS 5

/* Section 1. One timing of bare Embree lasts about half a second on one thread and swings with
 * the machine's other load (on a shared virtual machine by a quarter from one timing to the
 * next), so every mode's render lies between two bare timings and its ratio is against their
 * mean; the section runs THROUGHPUT_ROUNDS rounds of every mode and reports per mode the median
 * of the rounds' ratios and their range. */
static int bench_throughput(RenderContext *ctx, const Scene *scene, const char *scene_path,
                            Diag *diag)
{
    printf("== 1. renderer against bare Embree: %s, %d threads, %d rounds\n", scene_path,
           render_context_threads(ctx), THROUGHPUT_ROUNDS);
    struct {
        const char *mode;
        int spp;
    } runs[] = {{"tristimulus:1", 16}, {"tristimulus:5", 16}, {"hero:3", 16},
                {"spectral:16", 8},    {"spectral:400", 6}};
    enum { MODES = sizeof(runs) / sizeof(runs[0]) };
    double ratio[MODES][THROUGHPUT_ROUNDS];
    uint64_t bare_seed = 1;
    double raw_before = raw_ray_rate(scene, bare_seed++, true, diag);
    for (int round = 0; round < THROUGHPUT_ROUNDS; round++) {
        printf("%-16s %6s %6s %12s %14s %12s %12s %11s %8s\n", "mode", "spp", "lanes",
               "samples/s", "samples/cpu-s", "rays/s", "rays/cpu-s", "bare Mray/s", "ratio");
        for (int i = 0; i < MODES; i++) {
            RenderStats st;
            if (!(raw_before > 0.0) ||
                !timed_render(ctx, scene, runs[i].mode, runs[i].spp, &st, diag)) {
                return fail(diag);
            }
            double raw_after = raw_ray_rate(scene, bare_seed++, false, diag);
            if (!(raw_after > 0.0)) {
                return fail(diag);
            }
            double raw_rate = 0.5 * (raw_before + raw_after);
            double paths = (double)st.counters.paths;
            double rays = (double)st.counters.rays;
            double rays_per_cpu = rays / st.cpu_seconds;
            ratio[i][round] = rays_per_cpu / raw_rate;
            printf("%-16s %6d %6d %12.0f %14.0f %12.0f %12.0f %5.2f-%5.2f %7.1f%%\n",
                   runs[i].mode, st.passes, st.lanes, paths / st.seconds, paths / st.cpu_seconds,
                   rays / st.seconds, rays_per_cpu, 1e-6 * raw_before, 1e-6 * raw_after,
                   100.0 * ratio[i][round]);
            raw_before = raw_after;
        }
    }
    printf("ratio = renderer rays per CPU-second / the mean of the raw rtcIntersect1 rays per "
           "CPU-second just before and just after it; per mode, the median of the rounds "
           "(range):\n");
    for (int i = 0; i < MODES; i++) {
        qsort(ratio[i], THROUGHPUT_ROUNDS, sizeof(double), compare_doubles);
        printf("  %-16s %5.1f%% (%.1f-%.1f%%)\n", runs[i].mode,
               100.0 * ratio[i][THROUGHPUT_ROUNDS / 2], 100.0 * ratio[i][0],
               100.0 * ratio[i][THROUGHPUT_ROUNDS - 1]);
    }
    printf("\n");
    return 0;
}

/* Section 8: photon tracing against bare Embree on the dispersion scene. A ppm render of 8x6
 * pixels, so that nearly all of its time is the photons' paths (emission, bounces, splits at the
 * prism, deposits into the few hit points): photons and rays per CPU-second, rays per photon,
 * and the rays' rate as a share of bare rtcIntersect1 on the same geometry. */
static int bench_photon_throughput(RenderContext *ctx, const char *data_dir, Diag *diag)
{
    const char *path = "scenes/dispersion.yaml";
    Scene *scene = scene_load(path, data_dir, diag);
    if (!scene) {
        return fail(diag);
    }
    printf("== 8. photon tracing against bare Embree: %s, %d threads\n", path,
           render_context_threads(ctx));
    double raw_rate = raw_ray_rate(scene, 1, true, diag);
    RenderOptions opt;
    bool ok = raw_rate > 0.0 && render_options_init(&opt, scene, diag);
    RenderStats st;
    if (ok) {
        ppm_run(&opt, 6, 200000, 8, 6);
        Image image;
        ok = render_image(ctx, scene, &opt, NULL, &image, &st, diag);
        image_free(&image);
    }
    scene_destroy(scene);
    if (!ok) {
        return fail(diag);
    }
    double rays = (double)st.counters.rays;
    printf("%-16s %8s %14s %14s %12s %8s\n", "mode", "photons", "photons/cpu-s", "rays/cpu-s",
           "rays/photon", "ratio");
    char mode[64];
    wl_mode_format(&opt.wavelengths, mode, sizeof(mode));
    printf("%-16s %8.0f %14.0f %14.0f %12.2f %7.1f%%\n", mode, (double)st.photons,
           (double)st.photons / st.cpu_seconds, rays / st.cpu_seconds,
           rays / (double)st.photons, 100.0 * rays / st.cpu_seconds / raw_rate);
    printf("ratio = rays per CPU-second / raw rtcIntersect1 rays per CPU-second (8x6 pixels: "
           "the eye paths are a negligible part)\n\n");
    return 0;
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
        double cost = st.cpu_seconds / (double)st.counters.paths;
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
        if (!spectra_builtin_load(spectra_builtin_find(ill_names[i]), data_dir, NULL, &arena,
                                  &ill[i], diag)) {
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

static double wall_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int bench_ppm_render(RenderContext *ctx, const char *path, const char *data_dir,
                            Diag *diag)
{
    Scene *scene = scene_load(path, data_dir, diag);
    if (!scene) {
        return fail(diag);
    }
    RenderOptions opt;
    if (!render_options_init(&opt, scene, diag)) {
        scene_destroy(scene);
        return fail(diag);
    }
    ppm_run(&opt, 8, 200000, 320, 240);
    for (int lookup = 0; lookup < PPM_LOOKUP_COUNT; lookup++) {
        opt.ppm_lookup = (PpmLookup)lookup;
        Image image;
        RenderStats st;
        bool ok = render_image(ctx, scene, &opt, NULL, &image, &st, diag);
        image_free(&image);
        if (!ok) {
            scene_destroy(scene);
            return fail(diag);
        }
        printf("%-28s %6s %8.0f %7.0f%% %10zu %10zu %9.1f %11.2f\n", path,
               ppm_lookup_names[lookup], (double)st.photons / st.seconds,
               100.0 * st.lookup_seconds / st.seconds, st.bytes_per_hit_point,
               st.bytes_per_photon, (double)st.peak_bytes / 1048576.0,
               (double)st.counters.photons_stored / (double)st.photons);
    }
    scene_destroy(scene);
    return 0;
}

/* Section 7: photon mapping across image sizes and photon counts, on cornell with tristimulus:1
 * and the default radius: photons per second, the lookup's share of the pass time, bytes per
 * hit point and per photon record (with the photon index), the pass's peak working set, 1-
 * against 2-thread speed (the same render on a 1-thread context: CPU-bound, so the ratio is the
 * scaling) and which index auto chose. Two passes
 * each (the first sets the adaptive radius); the largest cases take a while. */
static int bench_ppm_scale(const char *data_dir, Diag *diag)
{
    printf("\n== 7. photon mapping at scale (cornell, tristimulus:1, 2 passes)\n");
    printf("%10s %9s %10s %8s %9s %9s %9s %10s %11s\n", "size", "photons", "photons/s", "lookup",
           "B/hit pt", "B/record", "peak MB", "2T/1T", "index");
    Scene *scene = scene_load("scenes/cornell.yaml", data_dir, diag);
    RenderContext *one = render_context_create(data_dir, 1, diag);
    RenderContext *two = render_context_create(data_dir, 2, diag);
    if (!scene || !one || !two) {
        render_context_destroy(one);
        render_context_destroy(two);
        scene_destroy(scene);
        return fail(diag);
    }
    const int sizes[4][2] = {{64, 48}, {320, 240}, {640, 480}, {1280, 960}};
    const int64_t photon_counts[3] = {10000, 100000, 1000000};
    int status = 0;
    for (int r = 0; r < 4 && status == 0; r++) {
        for (int p = 0; p < 3 && status == 0; p++) {
            RenderOptions opt;
            if (!render_options_init(&opt, scene, diag)) {
                status = fail(diag);
                break;
            }
            opt.integrator = INTEGRATOR_PPM;
            opt.passes = 2;
            opt.photons = photon_counts[p];
            opt.time_s = 0.0;
            opt.width = sizes[r][0];
            opt.height = sizes[r][1];
            RenderStats st[2];
            RenderContext *ctx[2] = {one, two};
            for (int t = 0; t < 2 && status == 0; t++) {
                Image image;
                if (!render_image(ctx[t], scene, &opt, NULL, &image, &st[t], diag)) {
                    status = fail(diag);
                    break;
                }
                image_free(&image);
            }
            if (status != 0) {
                break;
            }
            char size[32];
            snprintf(size, sizeof(size), "%dx%d", sizes[r][0], sizes[r][1]);
            /* auto's choice (ppm.c's index_hit_points): the same for every pass here. */
            bool hits = st[1].hit_index_passes == st[1].passes;
            char record[16] = "-";
            if (!hits) {
                snprintf(record, sizeof(record), "%zu", st[1].bytes_per_photon);
            }
            printf("%10s %9lld %10.0f %7.0f%% %9zu %9s %9.1f %9.2fx %11s\n", size,
                   (long long)photon_counts[p], (double)st[1].photons / st[1].seconds,
                   100.0 * st[1].lookup_seconds / st[1].seconds, st[1].bytes_per_hit_point,
                   record, (double)st[1].peak_bytes / 1048576.0, st[0].seconds / st[1].seconds,
                   hits ? "hit points" : "photons");
            fflush(stdout);
        }
    }
    render_context_destroy(one);
    render_context_destroy(two);
    scene_destroy(scene);
    return status;
}

/* One pass's worth of positions from the cornell scene: the first hits of the camera rays
 * (hit points) and the diffuse bounces of photon random walks (photons). */
static void pair_data(const Scene *scene, const Geometry *geom, const LightSet *lights,
                      float **hits, int *hit_count, float **photons, int *photon_count)
{
    int w = 320, h = 240;
    Vec3 origin = scene->camera.location;
    Vec3 fwd = v3_normalize(v3_sub(scene->camera.look_at, origin));
    Vec3 right = v3_normalize(v3_cross(fwd, scene->camera.sky));
    Vec3 up = v3_cross(right, fwd);
    float t = tanf(0.5f * scene->camera.angle_deg * PI_F / 180.0f);
    *hits = malloc(sizeof(float) * 3 * (size_t)(w * h));
    *hit_count = 0;
    for (int y = 0; y < h; y++) {
        for (int x = 0; x < w; x++) {
            float sx = (2.0f * ((float)x + 0.5f) / (float)w - 1.0f) * t;
            float sy = (1.0f - 2.0f * ((float)y + 0.5f) / (float)h) * t * (float)h / (float)w;
            Vec3 d = v3_normalize(v3_add(fwd, v3_add(v3_scale(right, sx), v3_scale(up, sy))));
            Hit hit;
            if (geom_intersect(geom, origin, d, INFINITY, &hit) && hit.object >= 0) {
                float *p = *hits + 3 * (size_t)(*hit_count)++;
                p[0] = hit.p.x;
                p[1] = hit.p.y;
                p[2] = hit.p.z;
            }
        }
    }
    const int emitted = 200000;
    int capacity = emitted * 8;
    *photons = malloc(sizeof(float) * 3 * (size_t)capacity);
    *photon_count = 0;
    Rng rng = rng_seed(5, 0, 0, 0);
    for (int i = 0; i < emitted; i++) {
        EmissionSample es;
        if (!light_sample_emission(lights, rng_uniform(&rng), rng_uniform(&rng),
                                   rng_uniform(&rng), rng_uniform(&rng), rng_uniform(&rng),
                                   &es)) {
            continue;
        }
        Vec3 o = v3_madd(es.origin, es.normal, es.offset);
        Vec3 d = es.dir;
        /* Diffuse bounces with survival 0.8, as walls of albedo ~0.8 give. */
        for (int bounce = 0; bounce < 8 && *photon_count < capacity; bounce++) {
            Hit hit;
            if (!geom_intersect(geom, o, d, INFINITY, &hit) || hit.object < 0) {
                break;
            }
            float *p = *photons + 3 * (size_t)(*photon_count)++;
            p[0] = hit.p.x;
            p[1] = hit.p.y;
            p[2] = hit.p.z;
            if (rng_uniform(&rng) > 0.8f) {
                break;
            }
            Vec3 n = v3_dot(hit.ng, d) < 0.0f ? hit.ng : v3_neg(hit.ng);
            Frame frame = frame_from_normal(n);
            d = frame_to_world(&frame, smp_cosine_hemisphere(rng_uniform(&rng),
                                                             rng_uniform(&rng)));
            o = geom_spawn(&hit, d);
        }
    }
}

/* One index's timings over one pass's data. */
typedef struct PairTiming {
    double build;   /* seconds, wall */
    double query;
    size_t bytes;   /* plook_bytes / hgrid_bytes */
    long pairs;     /* (photon, hit point) pairs found */
} PairTiming;

/* A timing of a build from t0 to t1 and queries from t1 to now; bytes and pairs only when the
 * queries all ran (`ok`), else pairs stays -1. */
static PairTiming pair_timing(double t0, double t1, bool ok, size_t bytes, long pairs)
{
    PairTiming t = {t1 - t0, wall_seconds() - t1, 0, -1};
    if (ok) {
        t.bytes = bytes;
        t.pairs = pairs;
    }
    return t;
}

/* photon_lookup of `kind` over the photons (cells of the largest radius, built on `pool`),
 * queried at every hit point with its radius on this thread. */
static PairTiming time_photon_index(const float *photons, int np, const float *hits,
                                    const float *radii, int nh, float largest, PlookKind kind,
                                    ParPool *pool, Diag *diag)
{
    double t0 = wall_seconds();
    PhotonLookup *lookup = plook_create(diag);
    float *points = lookup ? plook_fill(lookup, np, 0, NULL, diag) : NULL;
    bool built = false;
    if (points) {
        memcpy(points, photons, sizeof(float) * 3 * (size_t)np);
        plook_set_kind(lookup, kind);
        built = plook_build(lookup, pool, largest, diag);
    }
    double t1 = wall_seconds();
    PlookScratch *scratch = built ? plook_scratch_create(diag) : NULL;
    long found = 0;
    for (int i = 0; scratch && i < nh; i++) {
        const int *slots;
        found += plook_within(lookup, hits + 3 * (size_t)i, radii[i], scratch, &slots);
    }
    PairTiming t = pair_timing(t0, t1, scratch != NULL, lookup ? plook_bytes(lookup) : 0, found);
    plook_scratch_destroy(scratch);
    plook_destroy(lookup);
    return t;
}

/* hit_grid of `kind` over the hit points' balls (built on `pool`), queried at every photon on
 * this thread, each candidate through ppm's deposit tests (the exact distance, the tag). */
static PairTiming time_hit_index(const float *hits, const float *radii, int nh,
                                 const float *photons, int np, PlookKind kind, ParPool *pool,
                                 Diag *diag)
{
    double t0 = wall_seconds();
    HitGrid *grid = hgrid_create(diag);
    bool built = false;
    if (grid) {
        hgrid_set_kind(grid, kind, pool);
        built = hgrid_build(grid, hits, radii, nh, diag);
    }
    double t1 = wall_seconds();
    HgridScratch *scratch = built ? hgrid_scratch_create(diag) : NULL;
    long found = 0;
    bool ok = scratch != NULL;
    for (int i = 0; ok && i < np; i++) {
        const float *q = photons + 3 * (size_t)i;
        HgridCandidates c;
        ok = hgrid_query(grid, q, scratch, &c);
        for (int k = 0; ok && k < c.cell_count + c.wide_count; k++) {
            bool wide = k >= c.cell_count;
            const HgridItem *item = wide ? &c.wide[k - c.cell_count] : &c.cell[k];
            double r = (double)item->radius;
            if (kdtree_distance2(item->centre, q) < r * r &&
                (wide || !c.cell_tag || c.cell_tag[k] == c.tag)) {
                found++;
            }
        }
    }
    PairTiming t = pair_timing(t0, t1, ok, ok ? hgrid_bytes(grid) : 0, found);
    hgrid_scratch_destroy(scratch);
    hgrid_destroy(grid);
    return t;
}

static int bench_ppm(RenderContext *ctx, const Scene *cornell, const char *data_dir, Diag *diag)
{
    printf("\n== 4. photon mapping (320x240, 8 passes of 200000 photons, tristimulus:1)\n");
    printf("%-28s %6s %8s %8s %10s %10s %9s %11s\n", "scene", "kind", "photons/s", "lookup",
           "B/hit pt", "B/photon", "peak MB", "stored/emit");
    int status = bench_ppm_render(ctx, "scenes/cornell.yaml", data_dir, diag);
    if (status == 0) {
        status = bench_ppm_render(ctx, "scenes/dispersion.yaml", data_dir, diag);
    }
    if (status != 0) {
        return status;
    }
    /* The two indexes of both kinds on one pass of cornell data. */
    GeomDevice *device = geom_device_create(1, diag);
    Geometry *geom = device ? geom_create(device, cornell, diag) : NULL;
    Curve *curves = calloc((size_t)cornell->spectrum_count + 1, sizeof(Curve));
    LightSet lights;
    bool have_lights = false;
    if (geom && curves) {
        for (int i = 0; i < cornell->spectrum_count; i++) {
            curves[i] = cornell->spectra[i].curve;
        }
        have_lights = light_set_init(&lights, cornell, curves, render_context_color(ctx), 380.0f,
                                     780.0f, diag);
    }
    if (!have_lights) {
        free(curves);
        geom_destroy(geom);
        geom_device_destroy(device);
        return fail(diag);
    }
    float *hits = NULL;
    float *photons = NULL;
    int nh = 0;
    int np = 0;
    pair_data(cornell, geom, &lights, &hits, &nh, &photons, &np);
    printf("pairing photons with hit points, one pass of cornell: %d hit points, %d photons; "
           "builds on the threads shown, queries on one\n", nh, np);
    printf("%8s %7s %-34s %9s %9s %9s %9s %10s\n", "radius", "threads", "index", "build s",
           "query s", "total s", "MB", "pairs");
    float *radii = malloc(sizeof(float) * ((size_t)nh + 1));
    int cpus = par_cpu_count();
    ParPool *pool = cpus > 1 ? par_create(cpus, diag) : NULL;
    status = radii && (cpus == 1 || pool) ? 0 : fail(diag);
    /* Three fixed radii, then mixed ones (each hit point's in [r / 8, r), as progressive radii
     * spread): the hit-point index's radius classes at work. */
    const float scales[4] = {0.04f, 0.015f, 0.005f, 0.04f};
    Rng rng = rng_seed(8, 0, 0, 0);
    for (int r = 0; r < 4 && status == 0; r++) {
        for (int i = 0; i < nh; i++) {
            radii[i] = r < 3 ? scales[r] : scales[r] * exp2f(-3.0f * rng_uniform(&rng));
        }
        char radius[16];
        snprintf(radius, sizeof(radius), "%s%.3f", r < 3 ? "" : "<", (double)scales[r]);
        for (int t = 0; t < (pool ? 2 : 1); t++) {
            ParPool *use = t ? pool : NULL;
            long pairs = -2;
            bool same = true;
            for (int k = 0; k < 2 * PLOOK_KIND_COUNT; k++) {
                PlookKind kind = (PlookKind)(k % PLOOK_KIND_COUNT);
                bool over_photons = k < PLOOK_KIND_COUNT;
                PairTiming pt = over_photons
                                    ? time_photon_index(photons, np, hits, radii, nh, scales[r],
                                                        kind, use, diag)
                                    : time_hit_index(hits, radii, nh, photons, np, kind, use,
                                                     diag);
                if (pt.pairs < 0) {
                    status = fail(diag);
                    break;
                }
                same = same && (pairs == -2 || pt.pairs == pairs);
                pairs = pt.pairs;
                char index[48];
                snprintf(index, sizeof(index), "%s, %s", over_photons ?
                         "photon_lookup over photons" : "hit_grid over hit points",
                         plook_kind_names[kind]);
                printf("%8s %7d %-34s %9.3f %9.3f %9.3f %9.1f %10ld%s\n", radius,
                       use ? par_thread_count(use) : 1, index, pt.build, pt.query,
                       pt.build + pt.query, (double)pt.bytes / 1048576.0, pt.pairs,
                       k + 1 < 2 * PLOOK_KIND_COUNT ? "" : same ? "  (the same all ways)"
                                                               : "  MISMATCH");
                fflush(stdout);
            }
        }
    }
    par_destroy(pool);
    free(radii);
    free(hits);
    free(photons);
    light_set_free(&lights);
    free(curves);
    geom_destroy(geom);
    geom_device_destroy(device);
    return status;
}

/* The error of one render of (mode, sampler, spp): RMSE between two seeds / sqrt(2); also the
 * CPU seconds per sample and the mean Y. */
static bool sampler_error(RenderContext *ctx, const Scene *scene, IntegratorKind integrator,
                          const char *mode, SamplerKind sampler, int spp, double *error,
                          double *cpu_per_sample, double *mean_y, Diag *diag)
{
    Image a;
    Image b;
    RenderStats sa;
    RenderStats sb;
    if (!bench_render(ctx, scene, integrator, mode, sampler, spp, 11, 128, 96, &a, &sa, diag)) {
        return false;
    }
    if (!bench_render(ctx, scene, integrator, mode, sampler, spp, 12, 128, 96, &b, &sb, diag)) {
        image_free(&a);
        return false;
    }
    CmpRect all = cmp_full_rect(a.width, a.height);
    CmpStats st;
    cmp_stats(&a, &b, &all, &st);
    *error = st.rmse / sqrt(2.0);
    *cpu_per_sample =
        (sa.cpu_seconds + sb.cpu_seconds) / (double)(sa.counters.paths + sb.counters.paths);
    *mean_y = 0.5 * (st.mean[1] + st.mean_ref[1]);
    image_free(&a);
    image_free(&b);
    return true;
}

/* One row group of section 5: a scene, its integrator, the modes and the two sample (pass)
 * counts the slope is measured between. */
typedef struct SamplerCase {
    const char *scene;
    IntegratorKind integrator;
    const char *modes[4];
    int counts[2];
} SamplerCase;

static int bench_sampler(RenderContext *ctx, const char *data_dir, Diag *diag)
{
    static const SamplerCase cases[] = {
        {"scenes/cornell.yaml", INTEGRATOR_PT,
         {"tristimulus:1", "tristimulus:5", "hero:4", "spectral:16"}, {32, 128}},
        {"scenes/dispersion.yaml", INTEGRATOR_PPM, {"tristimulus:1", "spectral:16", NULL, NULL},
         {8, 32}},
    };
    printf("\n== 5. sampler: sobol against random (128x96; pt samples or ppm passes of 20000 "
           "photons; error = RMSE of two seeds / sqrt 2)\n");
    printf("%-22s %-4s %-14s %-7s %6s %10s %6s %10s %12s %10s %7s %12s\n", "scene", "int.",
           "mode", "sampler", "n1", "err@n1", "n2", "err@n2", "err*sqrt n2", "us/sample",
           "slope", "s to 1% Y");
    for (size_t c = 0; c < sizeof(cases) / sizeof(cases[0]); c++) {
        const SamplerCase *sc = &cases[c];
        Scene *scene = scene_load(sc->scene, data_dir, diag);
        if (!scene) {
            return fail(diag);
        }
        for (int m = 0; m < 4 && sc->modes[m]; m++) {
            double err[SAMPLER_KIND_COUNT][2];
            for (int k = 0; k < SAMPLER_KIND_COUNT; k++) {
                double cost = 0.0;
                double mean_y = 0.0;
                for (int i = 0; i < 2; i++) {
                    if (!sampler_error(ctx, scene, sc->integrator, sc->modes[m], (SamplerKind)k,
                                       sc->counts[i], &err[k][i], &cost, &mean_y, diag)) {
                        scene_destroy(scene);
                        return fail(diag);
                    }
                }
                /* Time to 1 % of mean Y along the measured slope; the wall time of one
                 * sample (pass) per pixel on all threads is cost * pixels / threads. */
                double slope = log(err[k][1] / err[k][0]) /
                               log((double)sc->counts[1] / sc->counts[0]);
                double needed = sc->counts[1] * pow(0.01 * mean_y / err[k][1], 1.0 / slope);
                double seconds = needed * cost * 128.0 * 96.0 / render_context_threads(ctx);
                printf("%-22s %-4s %-14s %-7s %6d %10.5f %6d %10.5f %12.4f %10.3f %7.2f %12.1f\n",
                       sc->scene, integrator_names[sc->integrator], sc->modes[m],
                       sampler_names[k], sc->counts[0], err[k][0], sc->counts[1], err[k][1],
                       err[k][1] * sqrt((double)sc->counts[1]), cost * 1e6, slope, seconds);
            }
            printf("%-22s %-4s %-14s sobol/random: error %.2f at n2\n", sc->scene,
                   integrator_names[sc->integrator], sc->modes[m],
                   err[SAMPLER_SOBOL][1] / err[SAMPLER_RANDOM][1]);
        }
        scene_destroy(scene);
    }
    printf("(ppm's error here is its noise only: both samplers share the radius's bias; its\n"
           " slope is shallow because the radius shrinks, so its time extrapolation says little)\n");
    return 0;
}

/* Solve the n x n system a x = b in place (Gaussian elimination, partial pivoting); false when
 * singular. */
static bool solve_linear(double a[6][6], double b[6], int n, double x[6])
{
    for (int col = 0; col < n; col++) {
        int pivot = col;
        for (int r = col + 1; r < n; r++) {
            pivot = fabs(a[r][col]) > fabs(a[pivot][col]) ? r : pivot;
        }
        if (!(fabs(a[pivot][col]) > 0.0)) {
            return false;
        }
        for (int c = 0; c < n; c++) {
            double t = a[col][c];
            a[col][c] = a[pivot][c];
            a[pivot][c] = t;
        }
        double t = b[col];
        b[col] = b[pivot];
        b[pivot] = t;
        for (int r = col + 1; r < n; r++) {
            double f = a[r][col] / a[col][col];
            for (int c = col; c < n; c++) {
                a[r][c] -= f * a[col][c];
            }
            b[r] -= f * b[col];
        }
    }
    for (int r = n - 1; r >= 0; r--) {
        double sum = b[r];
        for (int c = r + 1; c < n; c++) {
            sum -= a[r][c] * x[c];
        }
        x[r] = sum / a[r][r];
    }
    return true;
}

/* One run of section 6: `photons` per pass for ppm. */
typedef struct CostRun {
    const char *scene;
    IntegratorKind integrator;
    const char *mode;
    int spp;
    int width, height;
    int64_t photons;
} CostRun;

static bool cost_render(RenderContext *ctx, const char *data_dir, const CostRun *run,
                        RenderStats *st, Diag *diag)
{
    Scene *scene = scene_load(run->scene, data_dir, diag);
    RenderOptions opt;
    char why[256];
    bool ok = scene && render_options_init(&opt, scene, diag);
    if (ok && !wl_mode_parse(run->mode, &opt.wavelengths, why, sizeof(why))) {
        ok = diag_input(diag, NULL, "%s", why);
    }
    if (ok) {
        opt.integrator = run->integrator;
        opt.spp = run->spp;
        opt.passes = run->spp;
        if (run->photons > 0) {
            opt.photons = run->photons;
        }
        opt.time_s = 0.0;
        opt.width = run->width;
        opt.height = run->height;
        Image image;
        ok = render_image(ctx, scene, &opt, NULL, &image, st, diag);
        if (ok) {
            image_free(&image);
        }
    }
    scene_destroy(scene);
    return ok;
}

/* Section 6's columns of counted work: each path counter (path_counters.h, in list order), then
 * each again times the BVH's levels (what a per-level price multiplies); a weight per column. */
enum {
#define COST_COLUMN(name, price_ns, level_price_ns) COLUMN_##name,
    PATH_COUNTERS(COST_COLUMN)
#undef COST_COLUMN
    COUNTERS,
    COLUMNS = 2 * COUNTERS
};

/* The per-level twin of counter column c. */
static int level_column(int c)
{
    return COUNTERS + c;
}

/* A render's work as a row of columns. */
static void work_row(const WlWork *w, double row[COLUMNS])
{
    int c = 0;
#define WORK_COLUMN(name, price_ns, level_price_ns) row[c++] = (double)w->counts.name;
    PATH_COUNTERS(WORK_COLUMN)
#undef WORK_COLUMN
    for (c = 0; c < COUNTERS; c++) {
        row[level_column(c)] = row[c] * w->bvh_levels;
    }
}

/* The cost model's weights as a row of columns. */
static void price_row(const WlCosts *costs, double row[COLUMNS])
{
    int c = 0;
#define PRICE_COLUMN(name, price_ns, level_price_ns)                                          \
    row[c] = costs->per_unit.name;                                                            \
    row[level_column(c++)] = costs->per_level.name;
    PATH_COUNTERS(PRICE_COLUMN)
#undef PRICE_COLUMN
}

/* The work `row` priced by the weights `x`, ns. */
static double predict(const double *x, const double *row)
{
    double ns = 0.0;
    for (int c = 0; c < COLUMNS; c++) {
        ns += x[c] * row[c];
    }
    return ns;
}

/* The name of counter column c. */
static const char *counter_name(int c)
{
#define COUNTER_NAME(name, price_ns, level_price_ns) #name,
    static const char *const NAMES[COUNTERS] = {PATH_COUNTERS(COUNTER_NAME)};
#undef COUNTER_NAME
    return NAMES[c];
}

/* Whether the cost model prices counter c (`prices`: its weights, price_row). */
static bool is_priced(const double *prices, int c)
{
    return prices[c] != 0.0 || prices[level_column(c)] != 0.0;
}

/* One line: `label`, then the weights x of the counters the model prices or x weighs (the fit
 * also weighs the paths, which the model does not price), counter by counter. */
static void print_prices(const char *label, const double *x, const double *prices)
{
    printf("%-12s", label);
    for (int c = 0; c < COUNTERS; c++) {
        if (is_priced(prices, c) || x[c] != 0.0) {
            printf(" %s %.2f", counter_name(c), x[c]);
        }
        if (prices[level_column(c)] != 0.0) {
            printf(" + %.2f a BVH level", x[level_column(c)]);
        }
    }
    printf("\n");
}

/* Least squares for the weights of columns col[0..n) over runs [first, last), into x[col[..]]:
 * CPU ns minus the known part `known` against those columns, relative residuals (each run
 * weighs alike). */
static bool fit_weights(double work[][COLUMNS], const double *ns, const double *known,
                        int first, int last, const int *col, int n, double *x)
{
    double a[6][6] = {{0.0}};
    double b[6] = {0.0};
    double y[6];
    ASSERT(n <= 6);
    for (int i = first; i < last; i++) {
        double w = 1.0 / (ns[i] * ns[i]);
        for (int r = 0; r < n; r++) {
            for (int c = 0; c < n; c++) {
                a[r][c] += w * work[i][col[r]] * work[i][col[c]];
            }
            b[r] += w * work[i][col[r]] * (ns[i] - known[i]);
        }
    }
    if (!solve_linear(a, b, n, y)) {
        return false;
    }
    for (int r = 0; r < n; r++) {
        x[col[r]] = y[r];
    }
    return true;
}

static int bench_auto_costs(const char *data_dir, Diag *diag)
{
    /* pt runs first (rays and lanes), then ppm (photon records and lookup records). */
    static const CostRun runs[] = {
        {"scenes/cornell.yaml", INTEGRATOR_PT, "tristimulus:1", 16, 160, 120, 0},
        {"scenes/cornell.yaml", INTEGRATOR_PT, "tristimulus:5", 16, 160, 120, 0},
        {"scenes/cornell.yaml", INTEGRATOR_PT, "hero:15", 16, 160, 120, 0},
        {"scenes/cornell.yaml", INTEGRATOR_PT, "spectral:16", 16, 160, 120, 0},
        {"scenes/dispersion.yaml", INTEGRATOR_PT, "tristimulus:1", 16, 160, 120, 0},
        {"scenes/dispersion.yaml", INTEGRATOR_PT, "hero:15", 16, 160, 120, 0},
        {"tests/scenes/f12_panels.yaml", INTEGRATOR_PT, "spectral:16", 32, 160, 80, 0},
        {"tests/scenes/f12_panels.yaml", INTEGRATOR_PT, "hero:15", 32, 160, 80, 0},
        {"tests/scenes/f12_panels.yaml", INTEGRATOR_PT, "tristimulus:1", 32, 160, 80, 0},
        {"scenes/thinfilm.yaml", INTEGRATOR_PT, "tristimulus:1", 16, 160, 120, 0},
        {"scenes/thinfilm.yaml", INTEGRATOR_PT, "tristimulus:5", 16, 160, 120, 0},
        {"scenes/thinfilm.yaml", INTEGRATOR_PT, "tristimulus-mis:1", 16, 160, 120, 0},
        {"scenes/thinfilm.yaml", INTEGRATOR_PT, "tristimulus-mis:5", 16, 160, 120, 0},
        {"scenes/thinfilm.yaml", INTEGRATOR_PT, "hero:3", 16, 160, 120, 0},
        {"scenes/thinfilm.yaml", INTEGRATOR_PT, "hero:15", 16, 160, 120, 0},
        {"scenes/thinfilm.yaml", INTEGRATOR_PT, "spectral:16", 16, 160, 120, 0},
        /* The cheapest scene (one sphere): what a camera sample costs besides its rays and
         * lanes weighs most here. */
        {"scenes/furnace.yaml", INTEGRATOR_PT, "tristimulus:1", 16, 160, 120, 0},
        {"scenes/furnace.yaml", INTEGRATOR_PT, "hero:15", 16, 160, 120, 0},
        {"scenes/furnace.yaml", INTEGRATOR_PT, "spectral:16", 16, 160, 120, 0},
        {"scenes/cornell.yaml", INTEGRATOR_PPM, "tristimulus:1", 8, 160, 120, 20000},
        {"scenes/cornell.yaml", INTEGRATOR_PPM, "tristimulus:1", 8, 160, 120, 80000},
        {"scenes/cornell.yaml", INTEGRATOR_PPM, "hero:15", 8, 40, 30, 80000},
        {"scenes/cornell.yaml", INTEGRATOR_PPM, "tristimulus:1", 8, 320, 240, 20000},
        /* Conductors (their lanes' complex Fresnel), pt: the conductor weight on top of the
         * fit of the others. */
        {"tests/scenes/silicon_spheres.yaml", INTEGRATOR_PT, "tristimulus:1", 16, 160, 120, 0},
        {"tests/scenes/silicon_spheres.yaml", INTEGRATOR_PT, "hero:15", 16, 160, 120, 0},
        {"tests/scenes/silicon_spheres.yaml", INTEGRATOR_PT, "spectral:16", 16, 160, 120, 0},
    };
    enum {
        RUNS = sizeof(runs) / sizeof(runs[0]),
        PT_RUNS = 19,
        PPM_RUNS = 4,
        METAL_FIRST = PT_RUNS + PPM_RUNS,
        COST_REPEATS = 3
    };
    RenderContext *ctx = render_context_create(data_dir, 1, diag);
    if (!ctx) {
        return fail(diag);
    }
    WlWork works[RUNS];   /* the same in every round: the counts are deterministic */
    double work[RUNS][COLUMNS];
    double ns[RUNS];
    WlCosts constants = wl_auto_costs(0.0);
    double prices[COLUMNS];
    price_row(&constants, prices);
    printf("== 6. auto costs: CPU ns against counted work (1 thread, least of %d)\n",
           COST_REPEATS);
    printf("%-34s %-4s %-17s", "scene", "int", "mode");
    for (int c = 0; c < COUNTERS; c++) {
        if (is_priced(prices, c)) {
            printf(" %15s", counter_name(c));
        }
    }
    printf(" %8s\n", "cpu s");
    /* Each run's least CPU time over COST_REPEATS rounds of all runs: on a shared machine a run
     * is only ever slowed by its neighbours, and one slow spell then spoils one round of a
     * run, not the fit (single runs of equal work vary by tens of percent there). */
    for (int i = 0; i < RUNS; i++) {
        ns[i] = INFINITY;
    }
    for (int round = 0; round < COST_REPEATS; round++) {
        for (int i = 0; i < RUNS; i++) {
            RenderStats st;
            if (!cost_render(ctx, data_dir, &runs[i], &st, diag)) {
                render_context_destroy(ctx);
                return fail(diag);
            }
            ns[i] = fmin(ns[i], st.cpu_seconds * 1e9);
            works[i] = wl_pilot_counted_work(&st);
        }
    }
    for (int i = 0; i < RUNS; i++) {
        work_row(&works[i], work[i]);
        printf("%-34s %-4s %-17s", runs[i].scene, integrator_names[runs[i].integrator],
               runs[i].mode);
        for (int c = 0; c < COUNTERS; c++) {
            if (is_priced(prices, c)) {
                printf(" %15.0f", work[i][c]);
            }
        }
        printf(" %8.3f\n", ns[i] * 1e-9);
    }
    render_context_destroy(ctx);
    /* The weights fitted, by column: the pt runs' rays (and their levels), lanes, drawn and
     * thin-film lanes; on top of those, the ppm runs' photon records and lookup records, and the
     * conductor runs' conductor lanes. */
    double x[COLUMNS] = {0.0};
    double zero[RUNS] = {0.0};
    double known[RUNS];
    const int pt_cols[] = {COLUMN_rays, level_column(COLUMN_rays), COLUMN_lanes,
                            COLUMN_lanes_drawn, COLUMN_thin_film_lanes, COLUMN_paths};
    const int ppm_cols[] = {COLUMN_photons_stored, COLUMN_lookup_records};
    const int metal_cols[] = {COLUMN_conductor_lanes};
    if (!fit_weights(work, ns, zero, 0, PT_RUNS, pt_cols, (int)ARRAY_LEN(pt_cols), x)) {
        printf("the fit is singular\n\n");
        return 0;
    }
    for (int i = 0; i < RUNS; i++) {
        known[i] = predict(x, work[i]);
    }
    if (!fit_weights(work, ns, known, PT_RUNS, METAL_FIRST, ppm_cols,
                     (int)ARRAY_LEN(ppm_cols), x) ||
        !fit_weights(work, ns, known, METAL_FIRST, RUNS, metal_cols,
                     (int)ARRAY_LEN(metal_cols), x)) {
        printf("the fit is singular\n\n");
        return 0;
    }
    /* The free fit absorbs the machine's speed in this run; wl_auto.h's constants are on the
     * reference run's scale. The conductor weight on that scale: times the median ratio of the
     * constants' prediction to the fit's over the pt runs. */
    double ratio[PT_RUNS];
    for (int i = 0; i < PT_RUNS; i++) {
        ratio[i] = wl_auto_cost(&constants, &works[i]) / known[i];
    }
    double scale = order_stat_kth(ratio, PT_RUNS, PT_RUNS / 2);
    printf("ns per unit:\n");
    print_prices("fit", x, prices);
    print_prices("wl_auto.h", prices, prices);
    printf("fit conductor_lanes on wl_auto.h's scale: %.1f (x %.2f, the constants' median "
           "prediction over the fit's)\n", x[COLUMN_conductor_lanes] * scale, scale);
    printf("%-34s %-17s %12s %12s\n", "run", "mode", "fit/cpu", "const/cpu");
    for (int i = 0; i < RUNS; i++) {
        printf("%-34s %-17s %12.2f %12.2f\n", runs[i].scene, runs[i].mode,
               predict(x, work[i]) / ns[i], wl_auto_cost(&constants, &works[i]) / ns[i]);
    }
    printf("\n");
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
    /* `bench SCENE N` runs section N only. */
    int only = argc > 2 ? atoi(argv[2]) : 0;
    RenderContext *ctx = render_context_create(data_dir, 0, &diag);
    int status = ctx ? 0 : fail(&diag);
    if (status == 0 && (only == 0 || only == 1)) {
        status = bench_throughput(ctx, scene, scene_path, &diag);
    }
    if (status == 0 && (only == 0 || only == 2)) {
        status = bench_mode_costs(ctx, scene, &diag);
    }
    if (status == 0 && (only == 0 || only == 3)) {
        status = bench_estimators(render_context_color(ctx), data_dir, &diag);
    }
    if (status == 0 && (only == 0 || only == 4)) {
        status = bench_ppm(ctx, scene, data_dir, &diag);
    }
    if (status == 0 && (only == 0 || only == 5)) {
        status = bench_sampler(ctx, data_dir, &diag);
    }
    if (status == 0 && (only == 0 || only == 6)) {
        status = bench_auto_costs(data_dir, &diag);
    }
    if (status == 0 && (only == 0 || only == 7)) {
        status = bench_ppm_scale(data_dir, &diag);
    }
    if (status == 0 && (only == 0 || only == 8)) {
        status = bench_photon_throughput(ctx, data_dir, &diag);
    }
    render_context_destroy(ctx);
    scene_destroy(scene);
    return status;
}
