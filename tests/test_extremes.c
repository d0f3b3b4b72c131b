/* The extremes sweep: numeric corners of the scene and the options, rendered by every integrator
 * in every wavelength mode, must give finite pixels and finite counters. Where the answer is
 * known (a light scale, which images follow linearly) it is checked too.
 *
 * Renders are tiny (8 x 6 pixels, a few samples or passes; 10^5 passes of one pixel and one
 * photon for the long-run case), so the sweep costs seconds. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "diag.h"
#include "render_util.h"

/* Every kind of wavelength mode, small lane counts (the cost is per lane). */
static const char *const MODES[] = {
    "rgb", "xyz", "tristimulus:1", "tristimulus:3", "tristimulus-mis:2", "hero:4", "spectral:5",
};
#define MODE_COUNT ((int)(sizeof(MODES) / sizeof(MODES[0])))

/* Integrators, as (integrator, ppm_direct): pt, then ppm with both direct-light settings. */
typedef struct Integrator {
    IntegratorKind kind;
    PpmDirect direct;
    const char *name;
} Integrator;

static const Integrator INTEGRATORS[] = {
    {INTEGRATOR_PT, PPM_DIRECT_PHOTONS, "pt"},
    {INTEGRATOR_PPM, PPM_DIRECT_PHOTONS, "ppm"},
    {INTEGRATOR_PPM, PPM_DIRECT_SAMPLE, "ppm+sample"},
};
#define INTEGRATOR_COUNT ((int)(sizeof(INTEGRATORS) / sizeof(INTEGRATORS[0])))

/* What a case changes in the scene text (scene_text) and in the options (render_case). */
typedef struct Case {
    const char *name;
    double scale;            /* scene scale: every length times this */
    double light;            /* every emitter's scale times this */
    double reflectance;      /* the diffuse walls */
    double thickness_nm;     /* the thin film */
    bool grazing;            /* camera along the filmed floor, ~89.98 degrees from its normal */
    float range_lo, range_hi;
    int width, height;
    int samples;             /* spp (pt) or passes (ppm) */
} Case;

static Case base_case(const char *name)
{
    Case c = {name, 1.0, 1.0, 0.5, 300.0, false, 380.0f, 780.0f, 8, 6, 2};
    return c;
}

/* A closed-ish room with every material kind, a quad light, a sphere light and a background;
 * lengths times `scale`. The grazing camera sits 0.001 above the floor looking along it. */
static void scene_text(const Case *c, char *out, size_t out_len)
{
    double s = c->scale;
    double eye_y = c->grazing ? 0.001 : 1.0;
    double target_y = c->grazing ? 0.0 : 0.8;
    double target_z = c->grazing ? 0.573 : 0.0;   /* atan(3.573 / 0.001) ~ 89.98 deg */
    int n = snprintf(
        out, out_len,
        "camera: {location: [0, %.9g, %.9g], look_at: [0, %.9g, %.9g], angle: 50,"
        " resolution: [8, 6]}\n"
        "background: {emission: E, scale: %.9g}\n"
        "materials:\n"
        "  wall: {type: diffuse, reflectance: %.9g}\n"
        "  glass: {type: dielectric, ior: SF11}\n"
        "  metal: {type: conductor, eta: Si_n, k: Si_k}\n"
        "  film: {type: thin_film, film_ior: SiO2, thickness: %.9g, substrate_eta: Si_n,"
        " substrate_k: Si_k}\n"
        "objects:\n"
        "  - {type: quad, corner: [%.9g, 0, %.9g], u: [0, 0, %.9g], v: [%.9g, 0, 0],"
        " material: film}\n"
        "  - {type: box, min: [%.9g, 0, %.9g], max: [%.9g, %.9g, %.9g], material: wall}\n"
        "  - {type: sphere, center: [%.9g, %.9g, 0], radius: %.9g, material: glass}\n"
        "  - {type: sphere, center: [%.9g, %.9g, 0], radius: %.9g, material: metal}\n"
        "lights:\n"
        "  - {type: quad, corner: [%.9g, %.9g, %.9g], u: [%.9g, 0, 0], v: [0, 0, %.9g],"
        " emission: D65, scale: %.9g}\n"
        "  - {type: sphere, center: [%.9g, %.9g, 0], radius: %.9g, emission: A, scale: %.9g}\n",
        eye_y * s, -3.0 * s, target_y * s, target_z * s, 0.1 * c->light, c->reflectance,
        c->thickness_nm, -2.0 * s, -2.0 * s, 6.0 * s, 4.0 * s,          /* film floor */
        1.2 * s, -0.5 * s, 1.8 * s, 0.6 * s, 0.5 * s,                   /* box */
        -0.6 * s, 0.4 * s, 0.4 * s,                                     /* glass ball */
        0.6 * s, 0.3 * s, 0.3 * s,                                      /* metal ball */
        -0.3 * s, 2.5 * s, -0.3 * s, 0.6 * s, 0.6 * s, 5.0 * c->light, /* quad light */
        0.0, 1.6 * s, 0.1 * s, 2.0 * c->light);                         /* sphere light */
    cr_assert(n > 0 && (size_t)n < out_len);
}

static void assert_finite_stats(const RenderStats *stats, const char *what)
{
    cr_assert_eq(stats->counters.nonfinite, 0, "%s: %llu non-finite samples", what,
                 (unsigned long long)stats->counters.nonfinite);
    cr_assert(isfinite(stats->seconds) && isfinite(stats->cpu_seconds), "%s: time", what);
    cr_assert(isfinite(stats->initial_radius) && isfinite(stats->final_min_radius),
              "%s: radius %g -> %g", what, stats->initial_radius, stats->final_min_radius);
    cr_assert(isfinite(stats->lookup_seconds), "%s: lookup time", what);
}

/* Render `c` with integrator `in` in mode `mode`; asserts success, finite pixels and counters. */
static void render_case(RenderContext *ctx, const Scene *scene, const Case *c,
                        const Integrator *in, const char *mode, Image *image)
{
    char what[256];
    snprintf(what, sizeof(what), "%s, %s, %s", c->name, in->name, mode);
    RenderOptions opt;
    ru_options(scene, &opt);
    char why[256];
    cr_assert(wl_mode_parse(mode, &opt.wavelengths, why, sizeof(why)), "%s", why);
    opt.integrator = in->kind;
    opt.ppm_direct = in->direct;
    opt.range_lo = c->range_lo;
    opt.range_hi = c->range_hi;
    opt.width = c->width;
    opt.height = c->height;
    opt.seed = 7;
    opt.max_depth = 8;
    if (in->kind == INTEGRATOR_PT) {
        opt.spp = c->samples;
    } else {
        opt.passes = c->samples;
        opt.photons = c->samples > 1000 ? 1 : 200;
    }
    Diag diag;
    diag_init(&diag);
    RenderStats stats;
    cr_assert(render_image(ctx, scene, &opt, NULL, image, &stats, &diag), "%s: %s", what,
              diag.error);
    cr_assert_eq(stats.passes, c->samples, "%s", what);
    assert_finite_stats(&stats, what);
    size_t n = 3 * (size_t)image->width * (size_t)image->height;
    for (size_t i = 0; i < n; i++) {
        cr_assert(isfinite(image->xyz[i]), "%s: pixel %zu component %zu is %g", what, i / 3,
                  i % 3, (double)image->xyz[i]);
    }
}

/* Every integrator in every mode; `check` (may be NULL) sees each image. */
typedef void (*CheckFn)(const Case *c, int integrator, int mode, const Image *image, void *user);

static void sweep(RenderContext *ctx, const Case *c, CheckFn check, void *user)
{
    char text[4096];
    scene_text(c, text, sizeof(text));
    char file[128];
    snprintf(file, sizeof(file), "extremes_%s.yaml", c->name);
    Scene *scene = ru_load_text(file, text);
    for (int i = 0; i < INTEGRATOR_COUNT; i++) {
        for (int m = 0; m < MODE_COUNT; m++) {
            Image image;
            render_case(ctx, scene, c, &INTEGRATORS[i], MODES[m], &image);
            if (check) {
                check(c, i, m, &image, user);
            }
            image_free(&image);
        }
    }
    scene_destroy(scene);
}

Test(extremes, reflectance_zero_and_one)
{
    RenderContext *ctx = ru_context(2);
    Case zero = base_case("reflectance_0");
    zero.reflectance = 0.0;
    sweep(ctx, &zero, NULL, NULL);
    Case one = base_case("reflectance_1");
    one.reflectance = 1.0;
    sweep(ctx, &one, NULL, NULL);
    render_context_destroy(ctx);
}

Test(extremes, films_from_0_nm_to_10_um_at_grazing_view)
{
    RenderContext *ctx = ru_context(2);
    static const double thickness[] = {0.0, 1e-3, 10000.0};
    for (int t = 0; t < 3; t++) {
        char name[64];
        snprintf(name, sizeof(name), "film_%g_nm", thickness[t]);
        Case c = base_case(name);
        c.thickness_nm = thickness[t];
        c.grazing = true;
        sweep(ctx, &c, NULL, NULL);
    }
    render_context_destroy(ctx);
}

Test(extremes, wavelength_ranges_of_1_nm_and_360_to_830_nm)
{
    RenderContext *ctx = ru_context(2);
    Case narrow = base_case("range_1nm");
    narrow.range_lo = 555.0f;
    narrow.range_hi = 556.0f;
    sweep(ctx, &narrow, NULL, NULL);
    Case blue = base_case("range_1nm_blue_edge");
    blue.range_lo = 380.0f;
    blue.range_hi = 381.0f;
    sweep(ctx, &blue, NULL, NULL);
    Case wide = base_case("range_wide");
    wide.range_lo = 360.0f;
    wide.range_hi = 830.0f;
    sweep(ctx, &wide, NULL, NULL);
    render_context_destroy(ctx);
}

Test(extremes, scene_scales_1e_minus_4_and_1e5)
{
    RenderContext *ctx = ru_context(2);
    Case small = base_case("scale_1e-4");
    small.scale = 1e-4;
    sweep(ctx, &small, NULL, NULL);
    Case large = base_case("scale_1e5");
    large.scale = 1e5;
    sweep(ctx, &large, NULL, NULL);
    render_context_destroy(ctx);
}

Test(extremes, images_of_1x1_and_32768x1)
{
    RenderContext *ctx = ru_context(2);
    Case one = base_case("image_1x1");
    one.width = 1;
    one.height = 1;
    sweep(ctx, &one, NULL, NULL);
    Case wide = base_case("image_32768x1");
    wide.width = 32768;
    wide.height = 1;
    wide.samples = 1;
    sweep(ctx, &wide, NULL, NULL);
    render_context_destroy(ctx);
}

/* `passes` passes of one photon for the one pixel, with ppm_direct `direct`, in every mode. */
static void many_passes(PpmDirect direct, int passes)
{
    RenderContext *ctx = ru_context(1);
    Case c = base_case("passes");
    c.width = 1;
    c.height = 1;
    c.samples = passes;
    char text[4096];
    scene_text(&c, text, sizeof(text));
    Scene *scene = ru_load_text("extremes_passes.yaml", text);
    for (int i = 1; i < INTEGRATOR_COUNT; i++) {
        if (INTEGRATORS[i].direct != direct) {
            continue;
        }
        for (int m = 0; m < MODE_COUNT; m++) {
            Image image;
            render_case(ctx, scene, &c, &INTEGRATORS[i], MODES[m], &image);
            image_free(&image);
        }
    }
    scene_destroy(scene);
    render_context_destroy(ctx);
}

/* 10^5 passes in every mode, for each direct-light setting of ppm: the whole pass (eye paths,
 * photons, gather, update, resolve) run long enough for the radius to shrink and the counts
 * to grow. The recurrences themselves are run for 10^9 passes in test_ppm_radius. */
Test(extremes, a_hundred_thousand_passes_in_every_mode, .timeout = 300)
{
    many_passes(PPM_DIRECT_PHOTONS, 100000);
}

Test(extremes, a_hundred_thousand_light_sampling_passes_in_every_mode, .timeout = 300)
{
    many_passes(PPM_DIRECT_SAMPLE, 100000);
}

/* The images of the reference case (light scale 1), to compare the scaled ones against. */
typedef struct Reference {
    Image images[INTEGRATOR_COUNT][MODE_COUNT];
    double worst;            /* largest |scaled - s ref| / (s max |ref|) seen */
} Reference;

static void keep_image(const Case *c, int integrator, int mode, const Image *image, void *user)
{
    (void)c;
    Reference *ref = user;
    Image *copy = &ref->images[integrator][mode];
    Diag diag;
    diag_init(&diag);
    cr_assert(image_init(copy, image->width, image->height, &diag), "%s", diag.error);
    memcpy(copy->xyz, image->xyz, 3 * sizeof(float) * (size_t)image->width * image->height);
}

/* Same numbers in, so the scaled image is the reference times the scale up to rounding. */
static void check_linear(const Case *c, int integrator, int mode, const Image *image, void *user)
{
    Reference *ref = user;
    const Image *base = &ref->images[integrator][mode];
    size_t n = 3 * (size_t)image->width * (size_t)image->height;
    double peak = 0.0;
    for (size_t i = 0; i < n; i++) {
        peak = fmax(peak, fabs((double)base->xyz[i]));
    }
    cr_assert_gt(peak, 0.0, "%s, %s, %s: black reference", c->name,
                 INTEGRATORS[integrator].name, MODES[mode]);
    for (size_t i = 0; i < n; i++) {
        double expect = c->light * (double)base->xyz[i];
        double err = fabs((double)image->xyz[i] - expect) / (c->light * peak);
        ref->worst = fmax(ref->worst, err);
        cr_assert_leq(err, 1e-4, "%s, %s, %s: pixel %zu component %zu: %g, expected %g",
                      c->name, INTEGRATORS[integrator].name, MODES[mode], i / 3, i % 3,
                      (double)image->xyz[i], expect);
    }
}

Test(extremes, light_scales_1e_minus_6_and_1e6_scale_the_image)
{
    RenderContext *ctx = ru_context(2);
    Reference ref;
    memset(&ref, 0, sizeof(ref));
    Case unit = base_case("light_1");
    sweep(ctx, &unit, keep_image, &ref);
    static const double scales[] = {1e-6, 1e6};
    for (int k = 0; k < 2; k++) {
        char name[64];
        snprintf(name, sizeof(name), "light_%g", scales[k]);
        Case c = base_case(name);
        c.light = scales[k];
        sweep(ctx, &c, check_linear, &ref);
    }
    printf("light scales: largest deviation from linear %.3g of the peak\n", ref.worst);
    for (int i = 0; i < INTEGRATOR_COUNT; i++) {
        for (int m = 0; m < MODE_COUNT; m++) {
            image_free(&ref.images[i][m]);
        }
    }
    render_context_destroy(ctx);
}
