/* Smooth materials in the renderer: refraction per lane (dispersion), the split policy, energy
 * conservation (glass furnace), conductor and thin-film reflectance seen through the whole
 * pipeline, and the cost guard (constant index never splits). */
#include <criterion/criterion.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "arena.h"
#include "color.h"
#include "diag.h"
#include "material.h"
#include "optics.h"
#include "render_util.h"
#include "rng.h"
#include "spectra_builtin.h"
#include "testutil.h"

static Color *load_color(void)
{
    Diag diag;
    diag_init(&diag);
    Color *color = color_create(tu_data_dir(), &diag);
    cr_assert_not_null(color, "%s", diag.error);
    return color;
}

/* SCHOTT N-SF11 from the built-in table, plus the same formula written out here. */
static double sf11(double lambda_nm)
{
    static const double b[3] = {1.73759695, 0.313747346, 1.89878101};
    static const double c[3] = {0.013188707, 0.0623068142, 155.23629};
    double l2 = (lambda_nm * 1e-3) * (lambda_nm * 1e-3);
    double n2 = 1.0;
    for (int i = 0; i < 3; i++) {
        n2 += b[i] * l2 / (l2 - c[i]);
    }
    return sqrt(n2);
}

Test(materials, prism_refracts_each_lane_at_its_snell_angle)
{
    Color *color = load_color();
    Arena arena;
    arena_init(&arena);
    Diag diag;
    diag_init(&diag);
    Curve glass;
    cr_assert(spectra_builtin_load(spectra_builtin_find("SF11"), tu_data_dir(), NULL, &arena,
                                   &glass, &diag), "%s", diag.error);
    /* SCHOTT N-SF11, the catalogue's Sellmeier formula: n(550 nm) = 1.791155. */
    cr_assert_float_eq(curve_eval(&glass, 550.0f), 1.791155f, 2e-6f);
    Material m;
    memset(&m, 0, sizeof(m));
    m.kind = MAT_DIELECTRIC;
    m.ior.spectrum = 0;
    CurveSet set;
    for (int r = 0; r < ROLE_COUNT; r++) {
        set.by_role[r] = &glass;
    }
    WavelengthMode mode;
    WavelengthSampler sampler;
    char why[256];
    cr_assert(wl_mode_parse("spectral:8", &mode, why, sizeof(why)));
    cr_assert(wl_sampler_init(&sampler, &mode, WL_SEQ_RANDOM, 380, 780, color, why, sizeof(why)));
    float u = 0.37f;
    Wavelengths wl;
    wl_sample(&sampler, &u, &wl);
    /* A 45-degree prism: entry face normal (0, 0, -1) seen from z < 0, exit face normal
     * (-sin A, 0, cos A). Light arrives at 40 degrees to the entry normal. */
    double apex = 45.0 * 3.14159265358979 / 180.0;
    double theta1 = 40.0 * 3.14159265358979 / 180.0;
    Vec3 entry_n = v3(0, 0, -1);
    Vec3 wo = v3((float)sin(theta1), 0.0f, (float)-cos(theta1));   /* toward the source */
    Bsdf bsdf;
    mat_bsdf_init(&bsdf, &m, &set, &wl, entry_n, entry_n, wo);
    cr_assert(bsdf.dispersive);   /* the bundle must split here */
    double previous = -1.0;
    for (int lane = 0; lane < wl.count; lane++) {
        /* Each lane on its own: refraction is drawn for u1 >= F (F < 0.2 here). */
        Wavelengths one;
        wl_single_lane(&wl, lane, 1.0f, &one);
        Bsdf in;
        mat_bsdf_init(&in, &m, &set, &one, entry_n, entry_n, wo);
        cr_assert(!in.dispersive);
        BsdfSample bs;
        Spec w;
        cr_assert(mat_sample(&in, wo, 0.999f, 0.5f, TRANSPORT_IMPORTANCE, &bs, &w));
        cr_assert(bs.refracted);
        Vec3 inside = bs.wi;
        double n = sf11((double)wl.lambda[lane]);
        /* Entry: sin(theta2) = sin(theta1) / n. */
        double sin2 = sqrt((double)(inside.x * inside.x + inside.y * inside.y));
        cr_assert_float_eq(sin2, sin(theta1) / n, 2e-6, "lane %d (%g nm)", lane,
                           (double)wl.lambda[lane]);
        /* Photons keep their power across the interface: weight (1 - F) / (1 - P) = 1 for a
         * single lane. */
        cr_assert_float_eq(w.v[0], 1.0f, 1e-6f);
        /* Exit face: leave into air. */
        Vec3 exit_n = v3((float)-sin(apex), 0.0f, (float)cos(apex));
        Vec3 wo2 = v3_neg(inside);
        Bsdf out;
        mat_bsdf_init(&out, &m, &set, &one, exit_n, exit_n, wo2);
        cr_assert(mat_sample(&out, wo2, 0.999f, 0.5f, TRANSPORT_RADIANCE, &bs, &w));
        cr_assert(bs.refracted);
        /* Radiance leaving the glass gains n^2 (it was scaled by 1/n^2 entering). */
        cr_assert_float_eq(bs.eta_scale, (float)(1.0 / (n * n)), 1e-5f);
        /* Prism geometry: theta3 = apex - theta2, sin(theta4) = n sin(theta3). */
        double theta2 = asin(sin(theta1) / n);
        double theta4 = asin(n * sin(apex - theta2));
        double got = acos(fmin(1.0, (double)v3_dot(bs.wi, exit_n)));
        cr_assert_float_eq(got, theta4, 1e-5, "lane %d: %g vs %g rad", lane, got, theta4);
        /* Shorter wavelengths bend more (normal dispersion): lanes ascend in wavelength. */
        if (previous >= 0.0) {
            cr_assert_lt(theta4, previous);
        }
        previous = theta4;
    }
    arena_free(&arena);
    color_destroy(color);
}

static const char *glass_furnace_yaml(const char *ior)
{
    static char text[1024];
    snprintf(text, sizeof(text),
             "camera: {location: [0, 0, -4], look_at: [0, 0, 0], angle: 30, resolution: [16, 16]}\n"
             "background: {emission: E, scale: 1}\n"
             "materials: {glass: {type: dielectric, ior: %s}}\n"
             "objects: [{type: sphere, center: [0, 0, 0], radius: 1, material: glass}]\n"
             "render: {max_depth: 400}\n", ior);
    return text;
}

/* A shading normal tilted 40 degrees from the geometric one (a smooth mesh near its terminator)
 * never sends light through the real surface: diffuse and mirror samples leave on wo's side of
 * ng, refraction crosses it, and the diffuse lobe evaluates to 0 below it. Every wo over the
 * geometric hemisphere, grazing included. */
Test(materials, shading_normals_never_cross_the_surface)
{
    Color *color = load_color();
    Curve half = curve_constant(0.5f);
    Curve index = curve_constant(1.5f);
    CurveSet set;
    for (int r = 0; r < ROLE_COUNT; r++) {
        set.by_role[r] = r == ROLE_REFLECTANCE ? &half : &index;
    }
    WavelengthMode mode;
    WavelengthSampler sampler;
    char why[256];
    cr_assert(wl_mode_parse("tristimulus:1", &mode, why, sizeof(why)));
    cr_assert(wl_sampler_init(&sampler, &mode, WL_SEQ_RANDOM, 380, 780, color, why, sizeof(why)));
    float u[3] = {0.3f, 0.5f, 0.7f};
    Wavelengths wl;
    wl_sample(&sampler, u, &wl);
    Vec3 ng = v3(0, 0, 1);
    Vec3 ns = v3((float)sin(40.0 * 3.14159265358979 / 180.0), 0.0f,
                 (float)cos(40.0 * 3.14159265358979 / 180.0));
    const MaterialKind kinds[3] = {MAT_DIFFUSE, MAT_CONDUCTOR, MAT_DIELECTRIC};
    Rng rng = rng_seed(9, 0, 0, 0);
    int produced[3] = {0, 0, 0};
    for (int k = 0; k < 3; k++) {
        Material m;
        memset(&m, 0, sizeof(m));
        m.kind = kinds[k];
        for (int i = 0; i < 20000; i++) {
            /* wo anywhere above the geometric surface, from either side of ng's frame. */
            Vec3 wo = smp_uniform_sphere(rng_uniform(&rng), rng_uniform(&rng));
            wo.z = fabsf(wo.z);
            bool below = i % 2;
            Vec3 g = below ? v3_neg(ng) : ng;
            Vec3 n = below ? v3_neg(ns) : ns;
            if (below) {
                wo.z = -wo.z;
            }
            Bsdf bsdf;
            mat_bsdf_init(&bsdf, &m, &set, &wl, g, n, wo);
            float cos_o = v3_dot(wo, g);
            Spec f;
            Vec3 under = smp_uniform_sphere(rng_uniform(&rng), rng_uniform(&rng));
            if (v3_dot(under, g) * cos_o > 0.0f) {
                under = v3_neg(under);
            }
            mat_eval(&bsdf, wo, under, &f);
            cr_assert(spec_is_black(&f), "eval below the surface is not 0");
            BsdfSample bs;
            Spec weight;
            if (!mat_sample(&bsdf, wo, rng_uniform(&rng), rng_uniform(&rng),
                            TRANSPORT_IMPORTANCE, &bs, &weight)) {
                continue;
            }
            produced[k]++;
            float side = v3_dot(bs.wi, g) * cos_o;
            cr_assert(bs.refracted ? side < 0.0f : side > 0.0f,
                      "kind %d: wi (%g %g %g) on the wrong side of the surface", k,
                      (double)bs.wi.x, (double)bs.wi.y, (double)bs.wi.z);
            for (int l = 0; l < weight.count; l++) {
                cr_assert(isfinite(weight.v[l]) && weight.v[l] >= 0.0f);
            }
        }
        /* Nearly every sample survives: the bent normal keeps mirror directions above. */
        cr_assert_gt(produced[k], 15000, "kind %d: only %d of 20000 samples", k, produced[k]);
    }
    color_destroy(color);
}

Test(materials, glass_furnace_is_white_for_every_mode, .timeout = 300)
{
    /* A lossless dielectric in a uniform background of radiance 1: every path leaves to the
     * background, so Y = 1 everywhere, dispersion or not (max_depth 400: internal reflections
     * are not cut short). With at most 16 lanes the split keeps every lane, each choosing
     * reflection or refraction with its own Fresnel weight: tristimulus:K is then exact per
     * sample (its estimate of a constant spectrum is); the other modes estimate even the bare
     * background with some variance, so they get 1024 samples. */
    RenderContext *ctx = ru_context(2);
    const char *iors[2] = {"SF11", "1.5"};
    const char *modes[] = {"tristimulus:1", "tristimulus:5", "tristimulus-mis:1", "hero:4",
                           "hero:15", "spectral:16"};
    for (int g = 0; g < 2; g++) {
        Scene *scene = ru_load_text("glass_furnace.yaml", glass_furnace_yaml(iors[g]));
        for (size_t m = 0; m < ARRAY_LEN(modes); m++) {
            Image image;
            int spp = strncmp(modes[m], "tristimulus:", 12) == 0 ? 4 : 1024;
            ru_render(ctx, scene, modes[m], -1, spp, 5, 0, 0, &image);
            for (int p = 0; p < image.width * image.height; p++) {
                cr_assert_float_eq(image.xyz[3 * p + 1], 1.0f, 0.005f, "%s %s pixel %d: Y %g",
                                   iors[g], modes[m], p, (double)image.xyz[3 * p + 1]);
            }
            image_free(&image);
        }
        scene_destroy(scene);
    }
    render_context_destroy(ctx);
}

Test(materials, spectral400_glass_furnace_is_white_on_average, .timeout = 300)
{
    /* 400 lanes: one lane goes on after a dispersive refraction (chosen by contribution), so
     * a sample is no longer exact but the mean is. */
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_text("glass_furnace_400.yaml", glass_furnace_yaml("SF11"));
    Image image;
    ru_render(ctx, scene, "spectral:400", -1, 64, 6, 0, 0, &image);
    double sum = 0.0;
    for (int p = 0; p < image.width * image.height; p++) {
        sum += (double)image.xyz[3 * p + 1];
    }
    double mean = sum / (image.width * image.height);
    cr_assert_float_eq(mean, 1.0, 0.005, "mean Y %.5f", mean);
    image_free(&image);
    scene_destroy(scene);
    render_context_destroy(ctx);
}

static uint64_t count_splits(RenderContext *ctx, const Scene *scene, const char *mode)
{
    Diag diag;
    diag_init(&diag);
    RenderOptions opt;
    ru_options(scene, &opt);
    char why[256];
    cr_assert(wl_mode_parse(mode, &opt.wavelengths, why, sizeof(why)));
    opt.spp = 4;
    Image image;
    RenderStats stats;
    cr_assert(render_image(ctx, scene, &opt, NULL, &image, &stats, &diag), "%s", diag.error);
    image_free(&image);
    return stats.counters.splits;
}

Test(materials, constant_index_never_splits_a_bundle, .timeout = 120)
{
    RenderContext *ctx = ru_context(2);
    Scene *flat = ru_load_text("split_flat.yaml", glass_furnace_yaml("1.5"));
    Scene *disp = ru_load_text("split_disp.yaml", glass_furnace_yaml("SF11"));
    const char *modes[3] = {"tristimulus:1", "hero:4", "spectral:400"};
    for (int m = 0; m < 3; m++) {
        cr_assert_eq(count_splits(ctx, flat, modes[m]), 0, "%s split a constant-index bundle",
                     modes[m]);
        cr_assert_gt(count_splits(ctx, disp, modes[m]), 0, "%s never split at SF11", modes[m]);
    }
    scene_destroy(flat);
    scene_destroy(disp);
    render_context_destroy(ctx);
}

/* The centre pixel of a sphere seen head-on in a uniform background of radiance 1 sees, at
 * near-normal incidence, the material's reflectance: its XYZ is (1/k) int f_xi R(lambda, 0). */
static void check_normal_reflectance(const char *material_yaml, double (*reflectance)(double))
{
    char text[2048];
    snprintf(text, sizeof(text),
             "camera: {location: [0, 0, -40], look_at: [0, 0, 0], angle: 0.2, resolution: [4, 4]}\n"
             "background: {emission: E, scale: 1}\n"
             "materials: {m: %s}\n"
             "objects: [{type: sphere, center: [0, 0, 0], radius: 1, material: m}]\n",
             material_yaml);
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_text("normal_reflectance.yaml", text);
    Image image;
    ru_render(ctx, scene, "spectral:32", -1, 64, 9, 0, 0, &image);
    Color *color = load_color();
    double expected[3] = {0, 0, 0};
    double k = 0.0;
    for (int l = 380; l <= 780; l++) {
        double r = reflectance((double)l);
        double w = (l == 380 || l == 780) ? 0.5 : 1.0;   /* trapezoid at 1 nm */
        for (int c = 0; c < 3; c++) {
            expected[c] += w * (double)color_cmf(color, c, (float)l) * r;
        }
        k += w * (double)color_cmf(color, COLOR_Y, (float)l);
    }
    const float *px = ru_pixel(&image, 1, 1);
    for (int c = 0; c < 3; c++) {
        cr_assert_float_eq((double)px[c], expected[c] / k, 0.004, "%s %c: %g vs %g",
                           material_yaml, "XYZ"[c], (double)px[c], expected[c] / k);
    }
    color_destroy(color);
    image_free(&image);
    scene_destroy(scene);
    render_context_destroy(ctx);
}

/* Green 2008 silicon, linearly interpolated from the 10 nm table the project ships. */
static double si_n(double l);
static double si_k(double l);

static double table_value(double l, int column)
{
    static float lambda[200], n[200], k[200];
    static int rows = 0;
    if (rows == 0) {
        FILE *f = fopen("cmf/si_green2008.csv", "r");
        cr_assert_not_null(f);
        char line[256];
        while (fgets(line, sizeof(line), f)) {
            if (sscanf(line, "%f,%f,%f", &lambda[rows], &n[rows], &k[rows]) == 3) {
                rows++;
            }
        }
        fclose(f);
    }
    for (int i = 0; i + 1 < rows; i++) {
        if (l >= (double)lambda[i] && l <= (double)lambda[i + 1]) {
            double t = (l - (double)lambda[i]) / (double)(lambda[i + 1] - lambda[i]);
            const float *v = column ? k : n;
            return (double)v[i] + t * (double)(v[i + 1] - v[i]);
        }
    }
    cr_assert_fail("wavelength %g outside the silicon table", l);
    return 0.0;
}

static double si_n(double l)
{
    return table_value(l, 0);
}

static double si_k(double l)
{
    return table_value(l, 1);
}

static double silicon_mirror(double l)
{
    return optics_fresnel_conductor(1.0, 1.0, si_n(l), si_k(l));
}

static double malitson(double l)
{
    static const double b[3] = {0.6961663, 0.4079426, 0.8974794};
    static const double c[3] = {0.0684043, 0.1162414, 9.896161};
    double l2 = (l * 1e-3) * (l * 1e-3);
    double n2 = 1.0;
    for (int i = 0; i < 3; i++) {
        n2 += b[i] * l2 / (l2 - c[i] * c[i]);
    }
    return sqrt(n2);
}

static double coated_silicon(double l)
{
    return optics_thin_film(1.0, 1.0, malitson(l), 300.0, si_n(l), si_k(l), l);
}

Test(materials, conductor_seen_head_on, .timeout = 60)
{
    check_normal_reflectance("{type: conductor, eta: Si_n, k: Si_k}", silicon_mirror);
}

Test(materials, thin_film_seen_head_on, .timeout = 60)
{
    check_normal_reflectance("{type: thin_film, film_ior: SiO2, thickness: 300, substrate_eta: "
                             "Si_n, substrate_k: Si_k}", coated_silicon);
}

Test(materials, split_policy_is_unbiased_on_a_dispersive_scene, .timeout = 600)
{
    /* A dense-flint sphere on a white floor under a small quad light: refraction, dispersion
     * and total internal reflection. Every mode's mean matches spectral:400 (which keeps one
     * lane per split) in every 8x8 block. */
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_text(
        "dispersive_split.yaml",
        "camera: {location: [0, 1.6, -3], look_at: [0, 0.3, 0], angle: 40,"
        " resolution: [32, 24]}\n"
        "materials: {glass: {type: dielectric, ior: SF11},"
        " floor: {type: diffuse, reflectance: 0.8}}\n"
        "objects: [{type: sphere, center: [0, 0.6, 0], radius: 0.6, material: glass},"
        " {type: quad, corner: [-3, 0, -3], u: [0, 0, 6], v: [6, 0, 0], material: floor}]\n"
        "lights: [{type: quad, corner: [-1, 3, -1], u: [2, 0, 0], v: [0, 0, 2], emission: D65,"
        " scale: 3}]\n"
        "render: {max_depth: 12}\n");
    static RuBlocks ref, got;
    ru_blocks(ctx, scene, "spectral:400", WL_SEQ_QMC, 4, 24, 700, 32, 24, &ref);
    const char *modes[3] = {"tristimulus:1", "tristimulus-mis:1", "hero:4"};
    for (int m = 0; m < 3; m++) {
        char what[96];
        snprintf(what, sizeof(what), "%s vs spectral:400 through SF11", modes[m]);
        ru_blocks(ctx, scene, modes[m], WL_SEQ_QMC, 8, 24, 800 + 100 * (uint64_t)m, 32, 24,
                  &got);
        ru_assert_blocks_agree(&got, &ref, 4.0, what);
    }
    scene_destroy(scene);
    render_context_destroy(ctx);
}
