/* Progressive photon mapping: convergence against a path-traced reference, caustics through
 * constant and dispersive glass, energy of the emitted photons, numerical extremes, black
 * scenes and determinism. */
#include <criterion/criterion.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "compare.h"
#include "diag.h"
#include "kdtree.h"
#include "render_util.h"
#include "testutil.h"

typedef struct CurveLog {
    const Image *reference;
    int rows;
    double passes[256];
    double rmse[256];
} CurveLog;

static void log_rmse(const RenderEstimate *cp, void *user)
{
    CurveLog *log = user;
    CmpRect all = cmp_full_rect(log->reference->width, log->reference->height);
    CmpStats st;
    cmp_stats(cp->image, log->reference, &all, &st);
    if (log->rows < 256) {
        log->passes[log->rows] = cp->passes;
        log->rmse[log->rows] = st.rmse;
        log->rows++;
    }
}

/* Options for a ppm render of `scene` with the given mode, passes and photons per pass. */
static RenderOptions ppm_options(const Scene *scene, const char *mode, int passes,
                                 int64_t photons, uint64_t seed)
{
    Diag diag;
    diag_init(&diag);
    RenderOptions opt;
    ru_options(scene, &opt);
    char why[256];
    cr_assert(wl_mode_parse(mode, &opt.wavelengths, why, sizeof(why)), "%s", why);
    opt.integrator = INTEGRATOR_PPM;
    opt.passes = passes;
    opt.photons = photons;
    opt.seed = seed;
    opt.time_s = 0.0;
    return opt;
}

static void render_hooked(RenderContext *ctx, const Scene *scene, const RenderOptions *opt,
                          const RenderHooks *hooks, Image *image, RenderStats *stats)
{
    Diag diag;
    diag_init(&diag);
    cr_assert(render_image(ctx, scene, opt, hooks, image, stats, &diag), "%s", diag.error);
    cr_assert_eq(stats->counters.nonfinite, 0);
}

static void render_with(RenderContext *ctx, const Scene *scene, const RenderOptions *opt,
                        Image *image, RenderStats *stats)
{
    render_hooked(ctx, scene, opt, NULL, image, stats);
}

/* Both ways to count direct light converge to the path tracer: gathered from photons, or
 * sampled at the hit points with photons from their second vertex on. */
static void check_cornell_convergence(RenderContext *ctx, const Scene *scene,
                                      const Image *reference, PpmDirect direct)
{
    RenderOptions opt = ppm_options(scene, "tristimulus:1", 96, 20000, 8);
    opt.ppm_direct = direct;
    opt.width = 32;
    opt.height = 24;
    CurveLog curve = {reference, 0, {0}, {0}};
    RenderHooks hooks = ru_estimate_hooks(log_rmse, &curve);
    Image image;
    RenderStats stats;
    render_hooked(ctx, scene, &opt, &hooks, &image, &stats);
    cr_assert_eq(curve.rows, 96);
    /* Least-squares slope of log RMSE against log passes. */
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (int i = 0; i < curve.rows; i++) {
        double x = log(curve.passes[i]);
        double y = log(curve.rmse[i]);
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
    }
    double slope = (curve.rows * sxy - sx * sy) / (curve.rows * sxx - sx * sx);
    printf("ppm cornell (direct light from %s): rmse %.4f after 1 pass, %.4f after %d; log-log "
           "slope %.3f\n", ppm_direct_names[direct], curve.rmse[0], curve.rmse[curve.rows - 1],
           curve.rows, slope);
    fflush(stdout);
    cr_assert_lt(slope, -0.2);
    cr_assert_lt(curve.rmse[curve.rows - 1], 0.04);
    /* The mean agrees with the path tracer within 2 %. */
    CmpRect all = cmp_full_rect(32, 24);
    CmpStats st;
    cmp_stats(&image, reference, &all, &st);
    cr_assert_lt(st.rel_error[1], 0.02, "%s: mean Y %.4f vs %.4f", ppm_direct_names[direct],
                 st.mean[1], st.mean_ref[1]);
    image_free(&image);
}

/* Against a 2048-spp spectral:16 pt reference (rendered once, by the release build: see
 * ru_reference). */
static void check_cornell(PpmDirect direct)
{
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_file("scenes/cornell.yaml");
    Image reference;
    ru_reference("cornell-spectral16", "scenes/cornell.yaml",
                 "--wavelengths spectral:16 --wavelength-sequence qmc --spp 2048 --seed 7 "
                 "--resolution 32x24", &reference);
    check_cornell_convergence(ctx, scene, &reference, direct);
    image_free(&reference);
    scene_destroy(scene);
    render_context_destroy(ctx);
}

Test(ppm, converges_to_the_path_traced_cornell_gathering_direct_light, .timeout = 600)
{
    check_cornell(PPM_DIRECT_PHOTONS);
}

Test(ppm, converges_to_the_path_traced_cornell_sampling_direct_light, .timeout = 600)
{
    check_cornell(PPM_DIRECT_SAMPLE);
}

/* Squared error (summed over X, Y, Z) of `image` against `reference` over the pixels whose
 * reference Y is above `y_above`; `pixels` counts them. */
static double bright_squared_error(const Image *image, const Image *reference, float y_above,
                                   int *pixels)
{
    double sum = 0.0;
    *pixels = 0;
    for (int y = 0; y < reference->height; y++) {
        for (int x = 0; x < reference->width; x++) {
            const float *r = ru_pixel(reference, x, y);
            if (r[1] <= y_above) {
                continue;
            }
            const float *a = ru_pixel(image, x, y);
            for (int c = 0; c < 3; c++) {
                double d = (double)a[c] - (double)r[c];
                sum += d * d;
            }
            (*pixels)++;
        }
    }
    return sum;
}

/* A light seen directly is emission at the eye path's first vertex, counted as pt counts it:
 * after N passes its pixels' error is pt's after N samples. A tilted quad light against an
 * empty background, so that its pixels hold only that emission (no gathered light): its edges
 * cut pixels at every coverage, which converges at pt's rate only if a pass's pixel position
 * and its wavelengths are sampled jointly well. Summed over 8 seeds the ratio of RMSEs is
 * 1.04 (tristimulus:1) and 1.10 (hero:3) with the Sobol' sampler, 0.98 with independent
 * samples, and 2.5 when the two took the same dimension of their sequences. */
Test(ppm, lights_in_view_converge_as_in_the_path_tracer, .timeout = 300)
{
    static const char yaml[] =
        "camera: {location: [0, 0, -3], look_at: [0, 0, 0], angle: 40, resolution: [32, 24]}\n"
        "materials: {floor: {type: diffuse, reflectance: 0.5}}\n"
        "objects: [{type: quad, corner: [-3, -1, -3], u: [0, 0, 3], v: [6, 0, 0],"
        " material: floor}]\n"
        "lights: [{type: quad, corner: [-0.32, -0.52, 0], u: [-0.25, 0.75, 0],"
        " v: [0.9, 0.3, 0], emission: D65, scale: 3}]\n";
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_text("ppm_light_in_view.yaml", yaml);
    char path[512];
    tu_tmp_path(path, sizeof(path), "ppm_light_in_view.yaml");
    Image reference;
    ru_reference("ppm_light_in_view", path, "--spp 16384 --seed 99", &reference);
    const char *modes[2] = {"tristimulus:1", "hero:3"};
    for (int m = 0; m < 2; m++) {
        double pt_error = 0.0;
        double ppm_error = 0.0;
        int pixels = 0;
        for (uint64_t seed = 1; seed <= 8; seed++) {
            Image image;
            ru_render(ctx, scene, modes[m], -1, 256, seed, 0, 0, &image);
            pt_error += bright_squared_error(&image, &reference, 1.0f, &pixels);
            image_free(&image);
            RenderOptions opt = ppm_options(scene, modes[m], 256, 200, seed);
            RenderStats stats;
            render_with(ctx, scene, &opt, &image, &stats);
            ppm_error += bright_squared_error(&image, &reference, 1.0f, &pixels);
            image_free(&image);
        }
        double ratio = sqrt(ppm_error / pt_error);
        printf("light in view, %s: %d pixels, rmse after 256 passes / after 256 spp: %.3f\n",
               modes[m], pixels, ratio);
        fflush(stdout);
        cr_assert_gt(pixels, 100);
        cr_assert_leq(ratio, 1.2, "%s: ppm's error over the light is %.2f times pt's",
                      modes[m], ratio);
    }
    image_free(&reference);
    scene_destroy(scene);
    render_context_destroy(ctx);
}

static const char *caustic_yaml(const char *ior)
{
    static char text[1024];
    snprintf(text, sizeof(text),
             "camera: {location: [0, 1.2, -1.6], look_at: [0, 0, 0.1], angle: 50,"
             " resolution: [32, 24]}\n"
             "materials: {glass: {type: dielectric, ior: %s},"
             " floor: {type: diffuse, reflectance: 0.8}}\n"
             "objects: [{type: sphere, center: [0, 0.45, 0.4], radius: 0.35, material: glass},"
             " {type: quad, corner: [-3, 0, -3], u: [0, 0, 6], v: [6, 0, 0], material: floor}]\n"
             "lights: [{type: sphere, center: [0, 2.2, 0.4], radius: 0.12, emission: D65,"
             " scale: 60}]\n"
             "render: {max_depth: 10}\n", ior);
    return text;
}

/* Mean Y over a rectangle. */
static double region_y(const Image *image, int x0, int y0, int x1, int y1)
{
    double sum = 0.0;
    for (int y = y0; y < y1; y++) {
        for (int x = x0; x < x1; x++) {
            sum += (double)ru_pixel(image, x, y)[1];
        }
    }
    return sum / ((x1 - x0) * (y1 - y0));
}

/* The initial radius adapts where photons crowd (render.radius_adapt, on by default): against
 * `fixed`, the same render with every pixel starting at the footprint radius, the error at the
 * caustic's focus (the pixels above half the reference's brightest) is at most 0.6 times, and
 * the whole image's RMSE no larger. The focus is gathered (ppm_caustics: gather), as it is
 * wherever a caustic is seen through specular surfaces: seen directly, as here, it is by
 * default the camera connection's, which no radius touches. */
static void check_adaptive_radius(RenderContext *ctx, const Scene *scene, const Image *reference,
                                  const char *ior)
{
    RenderOptions opt = ppm_options(scene, "tristimulus:1", 64, 20000, 31);
    opt.ppm_caustics = PPM_CAUSTICS_GATHER;
    Image adapted;
    RenderStats stats;
    render_with(ctx, scene, &opt, &adapted, &stats);
    opt.radius_adapt = 0.0f;
    Image fixed_image;
    render_with(ctx, scene, &opt, &fixed_image, &stats);
    const Image *fixed = &fixed_image;
    float peak = 0.0f;
    for (int i = 0; i < 32 * 24; i++) {
        peak = fmaxf(peak, reference->xyz[3 * i + 1]);
    }
    double focus[2] = {0.0, 0.0};
    double whole[2] = {0.0, 0.0};
    int in_focus = 0;
    const Image *images[2] = {&adapted, fixed};
    for (int i = 0; i < 32 * 24; i++) {
        bool bright = reference->xyz[3 * i + 1] > 0.5f * peak;
        in_focus += bright;
        for (int k = 0; k < 2; k++) {
            double d = (double)images[k]->xyz[3 * i + 1] - (double)reference->xyz[3 * i + 1];
            whole[k] += d * d;
            focus[k] += bright ? d * d : 0.0;
        }
    }
    printf("caustic %s: adaptive radius: focus (%d pixels) rmse %.4f vs %.4f from r0, whole "
           "image %.4f vs %.4f\n", ior, in_focus, sqrt(focus[0] / in_focus),
           sqrt(focus[1] / in_focus), sqrt(whole[0] / (32 * 24)), sqrt(whole[1] / (32 * 24)));
    fflush(stdout);
    cr_assert_lt(focus[0], 0.36 * focus[1], "%s: the adaptive radius does not cut the focus' "
                 "error", ior);
    cr_assert_leq(whole[0], whole[1]);
    image_free(&adapted);
    image_free(&fixed_image);
}

/* Squared error of Y over the whole image. */
static double squared_error_y(const Image *image, const Image *reference)
{
    double se = 0.0;
    for (int i = 0; i < image->width * image->height; i++) {
        double d = (double)image->xyz[3 * i + 1] - (double)reference->xyz[3 * i + 1];
        se += d * d;
    }
    return se;
}

/* The caustic seen directly, connected to the camera (ppm_caustics: connect, the default)
 * against gathered, same passes, photons and seeds (the connection costs a shadow ray per
 * caustic record, about what the gathers it replaces cost): over 4 seeds the whole image's RMSE
 * against the reference is at most 0.6 times the gather's (about 0.35 measured, most of the
 * rest the 16384-spp reference's own error; against a 524288-spp one, 0.25), and the mean of
 * the connected images is within 5 % of the reference at the focus (the pixels above half the
 * reference's brightest), where the gathers' mean reads low. */
static void check_connection(RenderContext *ctx, const Scene *scene, const Image *reference,
                             const char *ior)
{
    const int seeds = 4;
    int pixels = reference->width * reference->height;
    double se[2] = {0.0, 0.0};
    double *mean = calloc((size_t)pixels, sizeof(double));
    cr_assert_not_null(mean);
    for (int s = 0; s < seeds; s++) {
        for (int k = 0; k < 2; k++) {
            RenderOptions opt = ppm_options(scene, "tristimulus:1", 64, 20000, 41 + (uint64_t)s);
            opt.ppm_caustics = k == 0 ? PPM_CAUSTICS_CONNECT : PPM_CAUSTICS_GATHER;
            Image image;
            RenderStats stats;
            render_with(ctx, scene, &opt, &image, &stats);
            for (int i = 0; i < 3 * pixels; i++) {
                cr_assert(isfinite(image.xyz[i]));
            }
            se[k] += squared_error_y(&image, reference);
            for (int i = 0; k == 0 && i < pixels; i++) {
                mean[i] += (double)image.xyz[3 * i + 1] / seeds;
            }
            image_free(&image);
        }
    }
    float peak = 0.0f;
    for (int i = 0; i < pixels; i++) {
        peak = fmaxf(peak, reference->xyz[3 * i + 1]);
    }
    double focus_mean = 0.0;
    double focus_ref = 0.0;
    for (int i = 0; i < pixels; i++) {
        if (reference->xyz[3 * i + 1] > 0.5f * peak) {
            focus_mean += mean[i];
            focus_ref += (double)reference->xyz[3 * i + 1];
        }
    }
    free(mean);
    double ratio = sqrt(se[0] / se[1]);
    printf("caustic %s: connected to the camera: whole-image rmse %.4f vs %.4f gathered (%.2fx);"
           " focus mean %+.1f %% from the reference\n", ior, sqrt(se[0] / (seeds * pixels)),
           sqrt(se[1] / (seeds * pixels)), ratio, 100.0 * (focus_mean / focus_ref - 1.0));
    fflush(stdout);
    cr_assert_leq(ratio, 0.6, "%s: the connection's error is %.2f times the gather's", ior,
                  ratio);
    cr_assert_float_eq(focus_mean, focus_ref, 0.05 * focus_ref, "%s: focus %.4f vs %.4f", ior,
                       focus_mean, focus_ref);
}

/* The caustic under a glass ball of index `ior` (a number or a catalogue glass), through ppm in
 * three modes, against a 16384-spp pt reference (the caustic through SF11 is slow to converge
 * in pt; rendered once, by the release build, see ru_reference). */
static void check_caustic(const char *ior)
{
    RenderContext *ctx = ru_context(2);
    const char *modes[3] = {"tristimulus:1", "hero:4", "spectral:16"};
    char name[64];
    snprintf(name, sizeof(name), "caustic-%s.yaml", ior);
    Scene *scene = ru_load_text(name, caustic_yaml(ior));
    char path[512];
    tu_tmp_path(path, sizeof(path), name);
    /* The reference is not what is tested: always the default (Sobol') sampler, whatever
     * TRISTIM_TEST_SAMPLER says, since the caustic through dispersive glass is the path
     * tracer's hardest case. */
    Image reference;
    ru_reference(name, path, "--wavelengths spectral:16 --spp 16384 --seed 1", &reference);
    /* The caustic: the brightest 6x4 block below the sphere's top (which holds the light's
     * reflection). */
    int bx = 0, by = 0;
    double best = -1.0;
    for (int y = 6; y + 4 <= 24; y++) {
        for (int x = 0; x + 6 <= 32; x++) {
            double v = region_y(&reference, x, y, x + 6, y + 4);
            if (v > best) {
                best = v;
                bx = x;
                by = y;
            }
        }
    }
    double floor_y = region_y(&reference, 0, 20, 4, 24);
    cr_assert_gt(best, 2.0 * floor_y, "%s: no caustic in the reference", ior);
    /* The path tracer at a cost like ppm's: how far off it still is. */
    Diag diag;
    diag_init(&diag);
    RenderOptions pt;
    cr_assert(render_options_init(&pt, scene, &diag));
    char why[256];
    cr_assert(wl_mode_parse("spectral:16", &pt.wavelengths, why, sizeof(why)));
    pt.spp = 64;
    Image quick;
    RenderStats quick_stats;
    render_with(ctx, scene, &pt, &quick, &quick_stats);
    double quick_y = region_y(&quick, bx, by, bx + 6, by + 4);
    image_free(&quick);
    for (int m = 0; m < 3; m++) {
        /* The block's floor is seen directly, so its caustic is the camera connection's (the
         * default), and the sphere's pixels gather what they see through the glass. One
         * initial radius everywhere: the gathers then only move light between nearby pixels,
         * so the block's mean is the caustic's flux, blur or not. An adaptive radius makes a
         * focus sharp while its neighbours' wider gathers still take in some of its light,
         * which adds to a block's mean while every pixel's error drops;
         * check_adaptive_radius tests that. */
        RenderOptions opt = ppm_options(scene, modes[m], 64, 20000, 31);
        opt.radius_adapt = 0.0f;
        Image image;
        RenderStats stats;
        render_with(ctx, scene, &opt, &image, &stats);
        double got = region_y(&image, bx, by, bx + 6, by + 4);
        printf("caustic %s %s: ppm %.4f in %.2f s (%+.1f %% from the 16384-spp pt reference "
               "%.4f); pt at 64 spp, %.2f s: %+.1f %%\n", ior, modes[m], got, stats.seconds,
               100.0 * (got / best - 1.0), best, quick_stats.seconds,
               100.0 * (quick_y / best - 1.0));
        fflush(stdout);
        cr_assert_float_eq(got, best, 0.08 * best, "%s %s: caustic %.4f vs pt %.4f", ior,
                           modes[m], got, best);
        if (m == 0) {
            check_adaptive_radius(ctx, scene, &reference, ior);
            check_connection(ctx, scene, &reference, ior);
        }
        image_free(&image);
    }
    image_free(&reference);
    scene_destroy(scene);
    render_context_destroy(ctx);
}

Test(ppm, caustic_through_constant_glass_agrees_with_the_path_tracer, .timeout = 600)
{
    check_caustic("1.5");
}

Test(ppm, caustic_through_dispersive_sf11_agrees_with_the_path_tracer, .timeout = 600)
{
    check_caustic("SF11");
}

/* Both indexes (render.ppm_index) give the same image for 1 and 3 threads bit for bit, and the
 * two agree up to rounding (measured ~5e-9 relative): float deposits against double sums, a
 * quantized against an exact photon direction. They choose the same radii and count the same
 * photons. 40 000 photons a pass: two
 * batches of the hit-point index, so new pixels settle their radius in the first and the
 * second deposits within it. Through SF11 (eye paths and photons split per lane), with the
 * adaptive radius and with the global schedule. */
Test(ppm, bit_identical_for_any_thread_count_and_indexes_agree, .timeout = 300)
{
    Scene *scene = ru_load_text("caustic_det.yaml", caustic_yaml("SF11"));
    for (int schedule = 0; schedule < RADIUS_SCHEDULE_COUNT; schedule++) {
        Image images[2][2];
        for (int index = 0; index < 2; index++) {
            for (int t = 0; t < 2; t++) {
                RenderContext *ctx = ru_context(t == 0 ? 1 : 3);
                RenderOptions opt = ppm_options(scene, "tristimulus:1", 6, 40000, 3);
                opt.ppm_index = index == 0 ? PPM_INDEX_PHOTONS : PPM_INDEX_HIT_POINTS;
                opt.radius_schedule = (RadiusSchedule)schedule;
                RenderStats stats;
                render_with(ctx, scene, &opt, &images[index][t], &stats);
                cr_assert_eq(stats.hit_index_passes, index == 0 ? 0 : 6);
                render_context_destroy(ctx);
            }
            cr_assert_eq(memcmp(images[index][0].xyz, images[index][1].xyz,
                                sizeof(float) * 3 * 32 * 24), 0, "%s index, %s schedule",
                         ppm_index_names[index == 0 ? PPM_INDEX_PHOTONS : PPM_INDEX_HIT_POINTS],
                         radius_schedule_names[schedule]);
        }
        CmpRect all = cmp_full_rect(32, 24);
        CmpStats st;
        cmp_stats(&images[1][0], &images[0][0], &all, &st);
        printf("ppm indexes (%s schedule): RMSE %.3g between them, mean Y %.6f vs %.6f\n",
               radius_schedule_names[schedule], st.rmse, st.mean[1], st.mean_ref[1]);
        fflush(stdout);
        cr_assert_gt(st.mean_ref[1], 0.01);
        cr_assert_lt(st.rmse, 1e-6 * st.mean_ref[1]);
        cr_assert_lt(fabs(st.rel_error[1]), 1e-7);
        for (int index = 0; index < 2; index++) {
            image_free(&images[index][0]);
            image_free(&images[index][1]);
        }
    }
    scene_destroy(scene);
}

/* render.ppm_lookup: FLANN's kd-trees give the hash grids' image bit for bit, with either index
 * and either schedule, built on 1 and on 3 threads (the trees' parts follow the threads), on the
 * scene of the test above (split photons, the adaptive radius, late pixels). */
Test(ppm, flann_lookup_gives_the_grids_image_bit_for_bit, .timeout = 300)
{
    Scene *scene = ru_load_text("caustic_det.yaml", caustic_yaml("SF11"));
    for (int schedule = 0; schedule < RADIUS_SCHEDULE_COUNT; schedule++) {
        for (int index = 0; index < 2; index++) {
            Image images[3];
            RenderStats stats[3];
            for (int run = 0; run < 3; run++) {
                RenderContext *ctx = ru_context(run == 2 ? 3 : 1);
                RenderOptions opt = ppm_options(scene, "tristimulus:1", 6, 40000, 3);
                opt.ppm_index = index == 0 ? PPM_INDEX_PHOTONS : PPM_INDEX_HIT_POINTS;
                opt.ppm_lookup = run == 0 ? PPM_LOOKUP_GRID : PPM_LOOKUP_FLANN;
                opt.radius_schedule = (RadiusSchedule)schedule;
                render_with(ctx, scene, &opt, &images[run], &stats[run]);
                render_context_destroy(ctx);
            }
            for (int run = 1; run < 3; run++) {
                /* A record costs the trees' bytes and the copy of its point they index too,
                 * and the index the trees did answer held them (not the grid's buckets or
                 * listings) at its peak. */
                cr_assert_eq(stats[run].bytes_per_photon,
                             stats[0].bytes_per_photon + 3 * sizeof(float) +
                                 KDTREE_BYTES_PER_POINT);
                cr_assert_neq(stats[run].peak_bytes, stats[0].peak_bytes);
                cr_assert_eq(stats[run].hit_index_passes, stats[0].hit_index_passes);
                cr_assert_eq(memcmp(images[0].xyz, images[run].xyz, sizeof(float) * 3 * 32 * 24),
                             0, "%s index, %s schedule, flann on %d threads",
                             ppm_index_names[index == 0 ? PPM_INDEX_PHOTONS
                                                        : PPM_INDEX_HIT_POINTS],
                             radius_schedule_names[schedule], run == 2 ? 3 : 1);
            }
            for (int run = 0; run < 3; run++) {
                image_free(&images[run]);
            }
        }
    }
    scene_destroy(scene);
}

/* Relative RMSE of Y against `value` over the pixels whose Y in `mask` is below `below`. */
static double relative_rmse_below(const Image *image, const Image *mask, float below,
                                  double value, int *pixels)
{
    double se = 0.0;
    *pixels = 0;
    for (int i = 0; i < image->width * image->height; i++) {
        if (mask->xyz[3 * i + 1] < below) {
            double d = (double)image->xyz[3 * i + 1] - value;
            se += d * d;
            (*pixels)++;
        }
    }
    return sqrt(se / *pixels) / value;
}

/* A floor under a uniform sky, every pixel on it (a closed form: every point of it sees the
 * whole upper hemisphere of sky, so its Y is reflectance times the sky's, 0.5) takes its direct
 * light at the hit points as pt's vertices do, a light sample and a BSDF sample with MIS: after
 * 64 passes its relative RMSE is within twice pt's after 64 spp (or 1 %), and its mean within
 * 1 % of the closed form.
 * With the light sample alone (uniform directions over the sky) it was 4.5 times pt's. */
Test(ppm, direct_light_at_the_hit_points_takes_the_sky_as_pt_does, .timeout = 120)
{
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_text(
        "ppm_sky.yaml",
        "camera: {location: [0, 1, -2], look_at: [0, 0, -1], angle: 60, resolution: [32, 24]}\n"
        "background: {emission: D65, scale: 1}\n"
        "materials: {floor: {type: diffuse, reflectance: 0.5}}\n"
        "objects: [{type: quad, corner: [-50, 0, -50], u: [0, 0, 100], v: [100, 0, 0],"
        " material: floor}]\n");
    Image pt;
    /* xyz: with a flat reflectance under one spectrum exact, and free of wavelength noise. */
    ru_render(ctx, scene, "xyz", -1, 64, 3, 0, 0, &pt);
    RenderOptions opt = ppm_options(scene, "xyz", 64, 1000, 3);
    Image ppm;
    RenderStats stats;
    render_with(ctx, scene, &opt, &ppm, &stats);
    int pixels = 0;
    double pt_error = relative_rmse_below(&pt, &pt, 0.75f, 0.5, &pixels);
    double ppm_error = relative_rmse_below(&ppm, &pt, 0.75f, 0.5, &pixels);
    double mean = 0.0;
    for (int i = 0; i < 32 * 24; i++) {
        mean += pt.xyz[3 * i + 1] < 0.75f ? (double)ppm.xyz[3 * i + 1] / pixels : 0.0;
    }
    printf("sky-lit floor (%d pixels): relative rmse after 64 passes %.4f, pt after 64 spp "
           "%.4f; mean Y %.4f\n", pixels, ppm_error, pt_error, mean);
    fflush(stdout);
    cr_assert_eq(pixels, 32 * 24);
    cr_assert_leq(ppm_error, fmax(2.0 * pt_error, 0.01), "ppm %.4f against pt %.4f", ppm_error,
                  pt_error);
    cr_assert_float_eq(mean, 0.5, 0.005);
    image_free(&pt);
    image_free(&ppm);
    scene_destroy(scene);
    render_context_destroy(ctx);
}

Test(ppm, a_scene_no_photon_reaches_renders_black, .timeout = 60)
{
    /* The only light faces away from everything the camera sees. */
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_text(
        "ppm_black.yaml",
        "camera: {location: [0, 1, -3], look_at: [0, 0, 0], resolution: [16, 12]}\n"
        "materials: {floor: {type: diffuse, reflectance: 0.5}}\n"
        "objects: [{type: quad, corner: [-2, 0, -2], u: [0, 0, 4], v: [4, 0, 0],"
        " material: floor}]\n"
        "lights: [{type: quad, corner: [-0.5, 3, -0.5], u: [0, 0, 1], v: [1, 0, 0],"
        " emission: D65, scale: 5}]\n");
    RenderOptions opt = ppm_options(scene, "tristimulus:1", 4, 1000, 1);
    Image image;
    RenderStats stats;
    render_with(ctx, scene, &opt, &image, &stats);
    cr_assert_eq(stats.counters.photons_stored, 0);
    for (int i = 0; i < 3 * 16 * 12; i++) {
        cr_assert_eq(image.xyz[i], 0.0f);
    }
    image_free(&image);
    scene_destroy(scene);
    render_context_destroy(ctx);
}

Test(ppm, many_passes_stay_finite, .timeout = 300)
{
    /* One pixel, one photon a pass: the radius shrinks 10^4 times, through the whole pass, and
     * nothing becomes NaN or Inf (test_ppm_radius runs the recurrences for 10^9 passes). */
    RenderContext *ctx = ru_context(1);
    Scene *scene = ru_load_text(
        "ppm_tiny.yaml",
        "camera: {location: [0, 0.5, -1], look_at: [0, 0, 0], angle: 1, resolution: [1, 1]}\n"
        "materials: {floor: {type: diffuse, reflectance: 0.9}}\n"
        "objects: [{type: quad, corner: [-1, 0, -1], u: [0, 0, 2], v: [2, 0, 0],"
        " material: floor}]\n"
        "lights: [{type: quad, corner: [-0.1, 1, -0.1], u: [0.2, 0, 0], v: [0, 0, 0.2],"
        " emission: E, scale: 1}]\n"
        "render: {radius: 0.5}\n");
    const RadiusSchedule schedules[2] = {RADIUS_PROGRESSIVE, RADIUS_GLOBAL};
    for (int s = 0; s < 2; s++) {
        RenderOptions opt = ppm_options(scene, "tristimulus:1", 10000, 1, 2);
        opt.radius_schedule = schedules[s];
        /* Photons count from their first vertex: on a lone floor under the light nothing
         * reaches a second one, and the radius would never shrink. */
        opt.ppm_direct = PPM_DIRECT_PHOTONS;
        Image image;
        RenderStats stats;
        render_with(ctx, scene, &opt, &image, &stats);
        printf("%s: %d passes, radius %.3g -> %.3g, Y %.5f\n", radius_schedule_names[s],
               stats.passes, stats.initial_radius, stats.final_min_radius,
               (double)image.xyz[1]);
        fflush(stdout);
        cr_assert(isfinite(image.xyz[0]) && isfinite(image.xyz[1]) && isfinite(image.xyz[2]));
        cr_assert_gt(image.xyz[1], 0.0f);
        cr_assert_geq(stats.final_min_radius, (double)FLT_MIN);
        cr_assert_lt(stats.final_min_radius, 0.5 * stats.initial_radius);
        image_free(&image);
    }
    scene_destroy(scene);
    render_context_destroy(ctx);
}
