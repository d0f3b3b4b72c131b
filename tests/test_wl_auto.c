/* wl_auto: the cost model and the choice, and `--wavelengths auto` end to end: on scenes built
 * for it the pilot's choice is the candidate a longer measurement over the fixed modes finds
 * most efficient, or within 15 % of it; the choice and the image are the same for any thread
 * count; a resume keeps the choice. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "color.h"
#include "diag.h"
#include "geometry.h"
#include "image.h"
#include "parallel.h"
#include "render_setup.h"
#include "render_util.h"
#include "scene.h"
#include "testutil.h"
#include "wl_auto.h"
#include "wl_pilot.h"

/* ---- the model ------------------------------------------------------------------------------ */

Test(wl_auto, auto_parses_and_is_never_sampled)
{
    WavelengthMode mode;
    char why[256];
    cr_assert(wl_mode_parse("auto", &mode, why, sizeof(why)), "%s", why);
    cr_assert_eq(mode.kind, WL_AUTO);
    cr_assert(!wl_mode_is_channels(&mode));
    cr_assert(!wl_mode_parse("auto:3", &mode, why, sizeof(why)));
    char text[32];
    wl_mode_format(&mode, text, sizeof(text));
    cr_assert_str_eq(text, "auto");
    Diag diag;
    diag_init(&diag);
    RenderContext *ctx = ru_context(1);
    WavelengthSampler sampler;
    cr_assert(!wl_sampler_init(&sampler, &mode, WL_SEQ_SAMPLER, 380.0f, 780.0f,
                               render_context_color(ctx), why, sizeof(why)));
    cr_assert(strstr(why, "auto") != NULL, "%s", why);
    render_context_destroy(ctx);
}

Test(wl_auto, cost_is_the_weighted_work)
{
    WlCosts costs = wl_auto_costs(0.0);
    cr_assert_float_eq(costs.per_unit.lanes, WL_AUTO_COST_LANE_NS, 1e-12);
    /* 1023 primitives: a BVH of log2(1 + 1023) = 10 levels. Paths, non-finite samples and
     * splits are counted but not priced. */
    PathCounters counts = {.rays = 10, .paths = 1000, .nonfinite = 2, .splits = 5, .lanes = 100,
                           .photons_stored = 3, .lookup_records = 7, .lanes_drawn = 30,
                           .thin_film_lanes = 45, .conductor_lanes = 11};
    WlWork work = wl_auto_work(&counts, 1023);
    cr_assert_float_eq(work.bvh_levels, 10.0, 1e-12);
    double expect = 10 * (WL_AUTO_COST_RAY_NS + 10 * WL_AUTO_COST_RAY_LEVEL_NS) +
                    100 * WL_AUTO_COST_LANE_NS + 3 * WL_AUTO_COST_PHOTON_NS +
                    7 * WL_AUTO_COST_LOOKUP_NS + 30 * WL_AUTO_COST_DRAW_NS +
                    45 * WL_AUTO_COST_THIN_FILM_NS + 11 * WL_AUTO_COST_CONDUCTOR_NS;
    cr_assert_float_eq(wl_auto_cost(&costs, &work), expect, 1e-9);
    /* No primitives (an empty scene): every ray at the base price. */
    work = wl_auto_work(&(PathCounters){.rays = 10}, 0);
    cr_assert_float_eq(wl_auto_cost(&costs, &work), 10 * WL_AUTO_COST_RAY_NS, 1e-9);
    costs = wl_auto_costs(2.5);
    cr_assert_float_eq(costs.per_unit.lanes, 2.5, 1e-12);
}

Test(wl_auto, pair_variance_is_per_sample)
{
    /* Two estimates of 4 samples that differ by d: var(mean) = d^2 / 2, per sample 4 d^2 / 2. */
    float a[3] = {1.0f, 2.0f, 3.0f};
    float b[3] = {1.5f, 1.5f, 3.5f};
    cr_assert_float_eq(wl_auto_pair_variance(a, b, 3, 4), 4.0 * 0.25 / 2.0, 1e-12);
}

Test(wl_auto, least_variance_times_cost_wins)
{
    WlAutoReport r;
    memset(&r, 0, sizeof(r));
    WavelengthMode modes[WL_AUTO_MAX_CANDIDATES];
    r.count = wl_auto_candidates(modes);
    cr_assert_geq(r.count, 6);
    for (int i = 0; i < r.count; i++) {
        r.candidates[i].mode = modes[i];
        r.candidates[i].variance = 1.0;
        r.candidates[i].cost_ns = 100.0 + i;
    }
    r.candidates[4].variance = 0.5;   /* 0.5 * 104 = 52: the best */
    wl_auto_choose(&r);
    cr_assert_eq(r.chosen, 4);
    cr_assert_float_eq(r.candidates[4].efficiency, 1.0, 1e-12);
    cr_assert_float_eq(r.candidates[0].efficiency, 52.0 / 100.0, 1e-12);
    /* Exact modes (variance 0): the cheapest of them. */
    r.candidates[2].variance = 0.0;
    r.candidates[5].variance = 0.0;
    wl_auto_choose(&r);
    cr_assert_eq(r.chosen, 2);
    cr_assert_float_eq(r.candidates[5].efficiency, 102.0 / 105.0, 1e-12);
    cr_assert_float_eq(r.candidates[0].efficiency, 0.0, 1e-12);
}

Test(wl_auto, the_latest_round_decides)
{
    WlAutoReport r;
    memset(&r, 0, sizeof(r));
    WavelengthMode modes[WL_AUTO_MAX_CANDIDATES];
    r.count = wl_auto_candidates(modes);
    for (int i = 0; i < r.count; i++) {
        r.candidates[i].mode = modes[i];
        r.candidates[i].round = 1;
        r.candidates[i].variance = 1.0;
        r.candidates[i].cost_ns = 100.0;
    }
    r.candidates[0].variance = 0.5;
    wl_auto_choose(&r);
    cr_assert_eq(r.chosen, 0);
    cr_assert_float_eq(r.candidates[3].efficiency, 0.5, 1e-12);
    /* Round 2 measured 1 and 3 only (another resolution): candidate 0, best in round 1, is no
     * longer compared, and the others keep their round-1 efficiencies. */
    r.candidates[1].round = r.candidates[3].round = 2;
    r.candidates[1].variance = 2.0;
    r.candidates[3].variance = 1.0;
    wl_auto_choose(&r);
    cr_assert_eq(r.chosen, 3);
    cr_assert_float_eq(r.candidates[1].efficiency, 0.5, 1e-12);
    cr_assert_float_eq(r.candidates[0].efficiency, 1.0, 1e-12);
    cr_assert_float_eq(r.candidates[2].efficiency, 0.5, 1e-12);
}

/* ---- on purpose-built scenes ---------------------------------------------------------------- */

/* Options for the scene at width x height with `mode` and `spp` samples of seed `seed`. */
static RenderOptions options_for(const Scene *scene, const char *mode, int spp, uint64_t seed,
                                 int width, int height)
{
    RenderOptions opt;
    ru_options(scene, &opt);
    char why[256];
    cr_assert(wl_mode_parse(mode, &opt.wavelengths, why, sizeof(why)), "%s", why);
    opt.spp = spp;
    opt.time_s = 0.0;
    opt.seed = seed;
    opt.width = width;
    opt.height = height;
    return opt;
}

/* A render's length: `n` samples a pixel in pt, or (photons > 0) n passes of ppm with that
 * many photons a pass. */
typedef struct Length {
    int n;
    int64_t photons;
} Length;

/* options_for with `length`: the scene's integrator, or ppm where the length has photons. */
static RenderOptions options_of_length(const Scene *scene, const char *mode, Length length,
                                       uint64_t seed, int width, int height)
{
    RenderOptions opt = options_for(scene, mode, length.n, seed, width, height);
    if (length.photons > 0) {
        opt.integrator = INTEGRATOR_PPM;
        opt.passes = length.n;
        opt.photons = length.photons;
    }
    return opt;
}

/* The work the cost model prices by material: every lane of a smooth conductor's BSDF is
 * counted once where it is set up (conductor_lanes), so the count is a multiple of the mode's
 * lanes, positive on the silicon spheres and 0 where no conductor is; no thin film, no
 * thin-film lanes. */
Test(wl_auto, conductor_lanes_are_counted, .timeout = 60)
{
    RenderContext *ctx = ru_context(2);
    const char *paths[2] = {"tests/scenes/silicon_spheres.yaml", "tests/scenes/grey_box_d65.yaml"};
    const char *modes[2] = {"tristimulus:1", "spectral:16"};
    const uint64_t lanes[2] = {3, 16};
    for (int p = 0; p < 2; p++) {
        Scene *scene = ru_load_file(paths[p]);
        for (int m = 0; m < 2; m++) {
            RenderOptions opt = options_for(scene, modes[m], 2, 1, 16, 12);
            Diag diag;
            diag_init(&diag);
            Image image;
            RenderStats st;
            cr_assert(render_image(ctx, scene, &opt, NULL, &image, &st, &diag), "%s", diag.error);
            printf("%s %s: %llu conductor lanes, %llu lanes shaded\n", paths[p], modes[m],
                   (unsigned long long)st.counters.conductor_lanes,
                   (unsigned long long)st.counters.lanes);
            fflush(stdout);
            cr_assert_eq(st.counters.thin_film_lanes, 0);
            cr_assert_eq(st.counters.conductor_lanes % lanes[m], 0);
            if (p == 0) {
                /* The spheres fill about a third of the frame: more than one conductor
                 * vertex per four pixels. */
                cr_assert_gt(st.counters.conductor_lanes, 16 * 12 * lanes[m] / 4, "%s", modes[m]);
            } else {
                cr_assert_eq(st.counters.conductor_lanes, 0);
            }
            image_free(&image);
        }
        scene_destroy(scene);
    }
    render_context_destroy(ctx);
}

/* The measurement the choice is checked against: per candidate, `runs` renders of `spp`
 * samples with independent seeds; variance per sample = spp * the mean over pixels and X, Y, Z
 * of the variance across runs; cost per sample from counted work (the same model the pilot
 * uses, so the check is of the variance estimate and the choice, not of the clock). */
static void measure_fixed(RenderContext *ctx, const Scene *scene, Length length, int runs,
                          int width, int height, const WlAutoReport *report, double *efficiency)
{
    int spp = length.n;
    size_t values = (size_t)3 * (size_t)width * (size_t)height;
    double *sum = calloc(values, sizeof(double));
    double *sum2 = calloc(values, sizeof(double));
    cr_assert(sum && sum2);
    WlCosts costs = wl_auto_costs(0.0);
    for (int c = 0; c < report->count; c++) {
        char mode[32];
        wl_mode_format(&report->candidates[c].mode, mode, sizeof(mode));
        memset(sum, 0, values * sizeof(double));
        memset(sum2, 0, values * sizeof(double));
        double cost = 0.0;
        for (int r = 0; r < runs; r++) {
            RenderOptions opt =
                options_of_length(scene, mode, length, 5000 + (uint64_t)r, width, height);
            Diag diag;
            diag_init(&diag);
            Image image;
            RenderStats st;
            cr_assert(render_image(ctx, scene, &opt, NULL, &image, &st, &diag), "%s", diag.error);
            for (size_t i = 0; i < values; i++) {
                sum[i] += (double)image.xyz[i];
                sum2[i] += (double)image.xyz[i] * (double)image.xyz[i];
            }
            WlWork work = wl_pilot_counted_work(&st);
            cost += wl_auto_cost(&costs, &work);
            image_free(&image);
        }
        double var = 0.0;
        for (size_t i = 0; i < values; i++) {
            double mean = sum[i] / runs;
            var += fmax(0.0, (sum2[i] - runs * mean * mean) / (runs - 1));
        }
        var = spp * var / (double)values;
        double per_sample = cost / ((double)runs * spp * width * height);
        double product = var * per_sample;
        efficiency[c] = product > 0.0 ? 1.0 / product : HUGE_VAL;
    }
    free(sum);
    free(sum2);
}

/* auto's choice for a render of `budget` is within 15 % of the best candidate's efficiency as
 * measured over `runs` renders of `measured`; `report` gets auto's report. */
static void check_choice_of(const char *path, int width, int height, Length budget,
                            Length measured, int runs, WlAutoReport *out)
{
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_file(path);
    RenderOptions opt = options_of_length(scene, "auto", budget, 1, width, height);
    WlAutoReport report;
    Diag diag;
    diag_init(&diag);
    cr_assert(render_choose_wavelengths(ctx, scene, &opt, &report, &diag), "%s", diag.error);
    /* The pilot's counted cost: at most 10 % of the render's (PILOT_SHARE and, on small images,
     * PILOT_SMALL_SHARE in wl_pilot.c). */
    cr_assert_leq(report.pilot_share, 0.10, "%s: pilot share %.3f", path, report.pilot_share);
    double efficiency[WL_AUTO_MAX_CANDIDATES];
    measure_fixed(ctx, scene, measured, runs, width, height, &report, efficiency);
    int best = 0;
    for (int c = 1; c < report.count; c++) {
        best = efficiency[c] > efficiency[best] ? c : best;
    }
    char table[2048];
    size_t used = 0;
    for (int c = 0; c < report.count && used < sizeof(table); c++) {
        char mode[32];
        wl_mode_format(&report.candidates[c].mode, mode, sizeof(mode));
        int n = snprintf(table + used, sizeof(table) - used,
                         "  %s%-18s predicted %.3f measured %.3f\n", c == report.chosen ? "*" : " ",
                         mode, report.candidates[c].efficiency,
                         isinf(efficiency[best]) ? (isinf(efficiency[c]) ? 1.0 : 0.0)
                                                 : efficiency[c] / efficiency[best]);
        used += n > 0 ? (size_t)n : 0;
    }
    double ratio = isinf(efficiency[best]) ? (isinf(efficiency[report.chosen]) ? 1.0 : 0.0)
                                           : efficiency[report.chosen] / efficiency[best];
    cr_assert_geq(ratio, 0.85, "%s: auto's choice reaches %.2f of the best efficiency\n%s",
                  path, ratio, table);
    *out = report;
    scene_destroy(scene);
    render_context_destroy(ctx);
}

/* check_choice_of in pt: a render of `budget` samples, measured over renders of `spp`. */
static void check_choice(const char *path, int width, int height, int budget, int spp, int runs)
{
    WlAutoReport report;
    check_choice_of(path, width, height, (Length){budget, 0}, (Length){spp, 0}, runs, &report);
    cr_assert_eq(report.rule, WL_AUTO_RULE_NONE);
}

Test(wl_auto, furnace_constant_spectra, .timeout = 300)
{
    check_choice("scenes/furnace.yaml", 24, 18, 128, 128, 8);
}

Test(wl_auto, saturated_patches_under_f12, .timeout = 300)
{
    check_choice("tests/scenes/f12_panels.yaml", 32, 16, 128, 128, 8);
}

Test(wl_auto, grey_box_under_d65, .timeout = 300)
{
    check_choice("tests/scenes/grey_box_d65.yaml", 24, 18, 128, 128, 8);
}

/* ppm on the dispersion scene, whose glass splits lanes: the scene rule leaves auto the
 * many-lane candidates only, and among them its choice is within 15 % of the best measured
 * efficiency. The rule stands for what no variance measure sees, this test's included: the
 * bias of the few-lane modes' larger initial radii (wl_auto.h, WL_AUTO_RULE_PPM_SPLITS;
 * docs/measurements.md, --wavelengths auto, has their error against a reference). Its cause
 * is checked here: a split stores a photon record per lane. */
Test(wl_auto, dispersive_prism, .timeout = 300)
{
    WlAutoReport report;
    check_choice_of("scenes/dispersion.yaml", 32, 24, (Length){32, 4000}, (Length){8, 4000}, 4,
                    &report);
    cr_assert_eq(report.rule, WL_AUTO_RULE_PPM_SPLITS);
    cr_assert_eq(report.count, 4);
    for (int c = 0; c < report.count; c++) {
        cr_assert_geq(wl_mode_lane_count(&report.candidates[c].mode), WL_AUTO_MANY_LANES);
    }
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_file("scenes/dispersion.yaml");
    const char *modes[2] = {"tristimulus:1", "spectral:16"};
    uint64_t records[2];
    for (int m = 0; m < 2; m++) {
        RenderOptions opt = options_of_length(scene, modes[m], (Length){1, 20000}, 1, 8, 6);
        Diag diag;
        diag_init(&diag);
        Image image;
        RenderStats st;
        cr_assert(render_image(ctx, scene, &opt, NULL, &image, &st, &diag), "%s", diag.error);
        cr_assert_gt(st.counters.splits, 0, "%s", modes[m]);
        records[m] = st.counters.photons_stored;
        image_free(&image);
    }
    /* The same photons (one seed), 16 lanes against 3 where they split. */
    cr_assert_gt(records[1], 3 * records[0], "%llu records against %llu",
                 (unsigned long long)records[1], (unsigned long long)records[0]);
    scene_destroy(scene);
    render_context_destroy(ctx);
}

/* The scene rule holds for ppm where an object's material splits lanes, and only then. */
Test(wl_auto, the_scene_rule_keeps_many_lanes_for_ppm_with_splits, .timeout = 30)
{
    cr_assert_eq(wl_auto_rule(true, true), WL_AUTO_RULE_PPM_SPLITS);
    cr_assert_eq(wl_auto_rule(false, true), WL_AUTO_RULE_NONE);
    cr_assert_eq(wl_auto_rule(true, false), WL_AUTO_RULE_NONE);
    WavelengthMode all[WL_AUTO_MAX_CANDIDATES];
    WavelengthMode some[WL_AUTO_MAX_CANDIDATES];
    int count = wl_auto_candidates(all);
    cr_assert_eq(wl_auto_candidates_under(WL_AUTO_RULE_NONE, some), count);
    int many = 0;
    for (int i = 0; i < count; i++) {
        many += wl_mode_lane_count(&all[i]) >= WL_AUTO_MANY_LANES;
    }
    cr_assert_eq(wl_auto_candidates_under(WL_AUTO_RULE_PPM_SPLITS, some), many);
    cr_assert_eq(many, 4);
    Scene *glass = ru_load_file("scenes/dispersion.yaml");
    cr_assert(scene_splits_lanes(glass, 380.0f, 780.0f));
    scene_destroy(glass);
    Scene *grey = ru_load_file("tests/scenes/grey_box_d65.yaml");
    cr_assert(!scene_splits_lanes(grey, 380.0f, 780.0f));
    scene_destroy(grey);
    /* Glass of one index splits nothing (material.c: a bundle splits where lanes' indices
     * differ). */
    Scene *flat = ru_load_text(
        "rule_flat.yaml",
        "camera: {location: [0, 0, -4], look_at: [0, 0, 0], angle: 30, resolution: [8, 8]}\n"
        "background: {emission: E, scale: 1}\n"
        "materials: {glass: {type: dielectric, ior: 1.5}}\n"
        "objects: [{type: sphere, center: [0, 0, 0], radius: 1, material: glass}]\n");
    cr_assert(!scene_splits_lanes(flat, 380.0f, 780.0f));
    scene_destroy(flat);
}

/* ---- the pilot's lattice of pixels ---------------------------------------------------------- */

/* A render of `opt` (a fixed mode) on the lattice of `step` (render_setup_run's, as the pilot
 * renders), on a colour table, device and pool of its own. */
static bool render_on_lattice(const Scene *scene, const RenderOptions *opt, int step,
                              Image *image, RenderStats *st, Diag *diag)
{
    Color *color = color_create(tu_data_dir(), diag);
    GeomDevice *device = color ? geom_device_create(2, diag) : NULL;
    ParPool *pool = device ? par_create(2, diag) : NULL;
    cr_assert_not_null(pool, "%s", diag->error);
    RenderSetup setup;
    cr_assert(render_setup_init(&setup, color, device, pool, scene, opt, &opt->wavelengths,
                                diag), "%s", diag->error);
    WavelengthSampler sampler;
    render_setup_sampler(&setup, &opt->wavelengths, opt, &sampler);
    RenderRun run = {&sampler, NULL, step, NULL, NULL};
    bool ok = render_setup_run(&setup, scene, opt, &run, image, st, diag);
    render_setup_free(&setup);
    par_destroy(pool);
    geom_device_destroy(device);
    color_destroy(color);
    return ok;
}

/* pt's pilot renders real pixels at a render's sample count: a lattice render's pixel (i, j) is
 * the full render's pixel (s/2 + s i, s/2 + s j), bit for bit (the same frame, seeds, rays). */
Test(wl_auto, a_lattice_render_is_the_full_render_at_its_pixels, .timeout = 120)
{
    Scene *scene = ru_load_file("scenes/thinfilm.yaml");
    RenderOptions opt = options_for(scene, "spectral:16", 6, 3, 29, 17);
    opt.integrator = INTEGRATOR_PT;
    Diag diag;
    diag_init(&diag);
    RenderContext *ctx = ru_context(2);
    Image full;
    RenderStats st;
    cr_assert(render_image(ctx, scene, &opt, NULL, &full, &st, &diag), "%s", diag.error);
    render_context_destroy(ctx);
    const int steps[] = {2, 5, 16, 29, 40};
    for (size_t k = 0; k < sizeof(steps) / sizeof(steps[0]); k++) {
        int s = steps[k];
        Image part;
        cr_assert(render_on_lattice(scene, &opt, s, &part, &st, &diag), "%s", diag.error);
        int x0 = s / 2 < 29 ? s / 2 : 28;
        int y0 = s / 2 < 17 ? s / 2 : 16;
        cr_assert_eq(part.width, (29 - x0 + s - 1) / s, "step %d: width %d", s, part.width);
        cr_assert_eq(part.height, (17 - y0 + s - 1) / s, "step %d: height %d", s, part.height);
        cr_assert_eq(st.counters.paths, (uint64_t)part.width * (uint64_t)part.height * 6u);
        for (int j = 0; j < part.height; j++) {
            for (int i = 0; i < part.width; i++) {
                const float *a = ru_pixel(&part, i, j);
                const float *b = ru_pixel(&full, x0 + s * i, y0 + s * j);
                cr_assert(memcmp(a, b, 3 * sizeof(float)) == 0,
                          "step %d: pixel (%d, %d) %g %g %g, the full render's %g %g %g", s, i,
                          j, (double)a[0], (double)a[1], (double)a[2], (double)b[0],
                          (double)b[1], (double)b[2]);
            }
        }
        image_free(&part);
    }
    image_free(&full);
    /* ppm's eye pass renders the whole frame: a lattice is refused, not half done. */
    opt.integrator = INTEGRATOR_PPM;
    opt.passes = 1;
    opt.photons = 1000;
    Image none;
    cr_assert(!render_on_lattice(scene, &opt, 4, &none, &st, &diag));
    cr_assert(strstr(diag.error, "lattice") != NULL, "%s", diag.error);
    scene_destroy(scene);
}

/* On a scene where many lanes pay at the render's sample count and not at 2 samples a pixel
 * (thin-film interference: Sobol' points stratify 16 lanes' wavelengths much better), the
 * pilot's second round, at the render's samples, picks a 16-lane mode; its first round, at 2
 * samples, would not. The second round sees a lattice of about 70 pixels, and a few pixels
 * (the films' highlights) hold much of a few-lane mode's variance, so one seed's pilot can
 * miss them: measured over the whole frame at 128 spp, spectral:16 reaches an error 2.2x
 * sooner than tristimulus-mis:1, yet one lattice in the seven seeds tried ranked them the
 * other way. So most of three seeds must pick many lanes. */
Test(wl_auto, thin_film_at_the_render_sample_count_picks_many_lanes, .timeout = 180)
{
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_file("scenes/thinfilm.yaml");
    int many = 0;
    char tables[3][4096];
    for (int seed = 1; seed <= 3; seed++) {
        RenderOptions opt = options_for(scene, "auto", 128, (uint64_t)seed, 160, 120);
        opt.integrator = INTEGRATOR_PT;
        /* Sobol' points are what make many lanes pay (with random numbers 3-lane modes win). */
        opt.sampler = SAMPLER_SOBOL;
        opt.sequence = WL_SEQ_SAMPLER;
        WlAutoReport report;
        Diag diag;
        diag_init(&diag);
        cr_assert(render_choose_wavelengths(ctx, scene, &opt, &report, &diag), "%s", diag.error);
        char *table = tables[seed - 1];
        wl_auto_format_table(&report, table, sizeof(tables[0]));
        cr_assert_eq(report.rounds, 2, "%s", table);
        cr_assert_gt(report.pilot_step[1], 1, "%s", table);
        cr_assert_eq(report.pilot_samples[1], 128, "%s", table);
        cr_assert_leq(report.pilot_share, 0.10, "%s", table);
        many += wl_mode_lane_count(wl_auto_chosen(&report)) >= 15;
    }
    cr_assert_geq(many, 2, "%d of 3 seeds chose many lanes:\n%s\n%s\n%s", many, tables[0],
                  tables[1], tables[2]);
    scene_destroy(scene);
    render_context_destroy(ctx);
}

/* ---- determinism and resume ----------------------------------------------------------------- */

static void render_auto(int threads, IntegratorKind integrator, Image *image, WlAutoReport *out)
{
    RenderContext *ctx = ru_context(threads);
    Scene *scene = ru_load_file("tests/scenes/f12_panels.yaml");
    RenderOptions opt = options_for(scene, "auto", 40, 7, 16, 8);
    opt.integrator = integrator;
    opt.passes = 40;
    opt.photons = 2000;
    Diag diag;
    diag_init(&diag);
    RenderStats st;
    cr_assert(render_image(ctx, scene, &opt, NULL, image, &st, &diag), "%s", diag.error);
    cr_assert_gt(st.wavelengths_auto.count, 0);
    *out = st.wavelengths_auto;
    scene_destroy(scene);
    render_context_destroy(ctx);
}

/* The estimate callback's record: the time of the first estimate. */
typedef struct FirstEstimate {
    int calls;
    double seconds;
} FirstEstimate;

static void note_first_estimate(const RenderEstimate *estimate, void *user)
{
    FirstEstimate *first = user;
    if (first->calls++ == 0) {
        first->seconds = estimate->seconds;
    }
}

/* An error curve's time is what the render has cost: auto's pilot, which ran before the
 * render's first pass, is in it, so auto's curve is not drawn earlier than it was paid for. */
Test(wl_auto, an_error_curve_s_time_holds_the_pilot, .timeout = 60)
{
    RenderContext *ctx = ru_context(1);
    Scene *scene = ru_load_file("tests/scenes/f12_panels.yaml");
    RenderOptions opt = options_for(scene, "auto", 400, 7, 16, 8);
    opt.integrator = INTEGRATOR_PT;
    FirstEstimate first = {0, 0.0};
    RenderHooks hooks = ru_estimate_hooks(note_first_estimate, &first);
    Image image;
    RenderStats st;
    Diag diag;
    diag_init(&diag);
    cr_assert(render_image(ctx, scene, &opt, &hooks, &image, &st, &diag), "%s", diag.error);
    double pilot = st.wavelengths_auto.pilot_seconds;
    printf("auto: pilot %.4f s, first estimate at %.4f s, render %.4f s after the pilot\n",
           pilot, first.seconds, st.seconds);
    fflush(stdout);
    cr_assert_eq(first.calls, 400);
    cr_assert_gt(pilot, 0.0);
    cr_assert_gt(first.seconds, pilot);
    cr_assert_lt(first.seconds, pilot + st.seconds);
    image_free(&image);
    scene_destroy(scene);
    render_context_destroy(ctx);
}

static void check_thread_counts(IntegratorKind integrator)
{
    Image one;
    Image two;
    WlAutoReport r1;
    WlAutoReport r2;
    render_auto(1, integrator, &one, &r1);
    render_auto(2, integrator, &two, &r2);
    cr_assert_eq(r1.chosen, r2.chosen);
    for (int c = 0; c < r1.count; c++) {
        cr_assert_eq(r1.candidates[c].variance, r2.candidates[c].variance);
        cr_assert_eq(r1.candidates[c].cost_ns, r2.candidates[c].cost_ns);
    }
    size_t n = (size_t)3 * (size_t)one.width * (size_t)one.height;
    cr_assert(memcmp(one.xyz, two.xyz, n * sizeof(float)) == 0, "images differ");
    image_free(&one);
    image_free(&two);
}

Test(wl_auto, pt_is_bit_identical_for_any_thread_count, .timeout = 120)
{
    check_thread_counts(INTEGRATOR_PT);
}

Test(wl_auto, ppm_is_bit_identical_for_any_thread_count, .timeout = 120)
{
    check_thread_counts(INTEGRATOR_PPM);
}

/* The final render is the chosen fixed mode's own render (same seed; the pilot draws its own
 * samples), and a resume keeps the choice its checkpoint recorded, even for a longer budget
 * whose own pilot might choose otherwise. */
static char output[65536];

static void read_exr(const char *path, Image *image)
{
    Diag diag;
    diag_init(&diag);
    cr_assert(exr_read(path, image, &diag), "%s", diag.error);
}

static void assert_same_pixels(const char *a, const char *b)
{
    Image ia;
    Image ib;
    read_exr(a, &ia);
    read_exr(b, &ib);
    cr_assert_eq(ia.width, ib.width);
    size_t n = (size_t)3 * (size_t)ia.width * (size_t)ia.height;
    cr_assert(memcmp(ia.xyz, ib.xyz, n * sizeof(float)) == 0, "%s and %s differ", a, b);
    image_free(&ia);
    image_free(&ib);
}

Test(wl_auto, resume_keeps_the_choice_and_equals_the_fixed_mode, .timeout = 120)
{
    char part[512];
    char fixed[512];
    char state[512];
    char command[8192];
    tu_tmp_path(part, sizeof(part), "auto_part.exr");
    tu_tmp_path(fixed, sizeof(fixed), "auto_fixed.exr");
    tu_tmp_path(state, sizeof(state), "auto.st");
    remove(state);
    const char *base = "tests/scenes/f12_panels.yaml --resolution 16x8 --quiet";
    snprintf(command, sizeof(command), "TRISTIM_DATA_DIR=cmf %s render %s --wavelengths auto "
             "--spp 4 -o %s --checkpoint %s && TRISTIM_DATA_DIR=cmf %s render %s --wavelengths "
             "auto --spp 24 -o %s --resume %s --explain-wavelengths", tu_cli(), base, part,
             state, tu_cli(), base, part, state);
    cr_assert_eq(tu_run(command, output, sizeof(output)), 0, "%s", output);
    cr_assert(strstr(output, "wavelengths auto: pilot") != NULL, "%s", output);
    char chosen[64];
    cr_assert(exr_read_string_attribute(part, "tristim.wavelengths_chosen", chosen,
                                        sizeof(chosen)));
    char table[512];
    cr_assert(exr_read_string_attribute(part, "tristim.wavelengths_auto", table, sizeof(table)));
    cr_assert(strstr(table, chosen) != NULL, "%s: %s", chosen, table);
    /* The table's chosen row (marked '*') names the same mode. */
    char marked[80];
    snprintf(marked, sizeof(marked), "* %s ", chosen);
    cr_assert(strstr(output, marked) != NULL, "%s\n%s", marked, output);
    snprintf(command, sizeof(command), "TRISTIM_DATA_DIR=cmf %s render %s --wavelengths %s "
             "--spp 24 -o %s", tu_cli(), base, chosen, fixed);
    cr_assert_eq(tu_run(command, output, sizeof(output)), 0, "%s", output);
    assert_same_pixels(part, fixed);
}
