#include <criterion/criterion.h>
#include <math.h>

#include "arena.h"
#include "color.h"
#include "diag.h"
#include "rng.h"
#include "spectra_builtin.h"
#include "spectrum.h"
#include "table.h"
#include "testutil.h"

static Color *load_color(void)
{
    Diag diag;
    diag_init(&diag);
    Color *color = color_create(tu_data_dir(), &diag);
    cr_assert_not_null(color, "%s", diag.error);
    return color;
}

static WavelengthSampler make_sampler_seq(const Color *color, const char *mode_text, float lo,
                                          float hi, WavelengthSequence seq)
{
    WavelengthMode mode;
    char why[256];
    cr_assert(wl_mode_parse(mode_text, &mode, why, sizeof(why)), "%s", why);
    WavelengthSampler s;
    cr_assert(wl_sampler_init(&s, &mode, seq, lo, hi, color, why, sizeof(why)), "%s", why);
    return s;
}

static WavelengthSampler make_sampler(const Color *color, const char *mode_text, float lo,
                                      float hi)
{
    return make_sampler_seq(color, mode_text, lo, hi, WL_SEQ_RANDOM);
}

Test(spectrum, lane_arithmetic_at_3_and_400_lanes)
{
    const int counts[2] = {3, 400};
    for (int k = 0; k < 2; k++) {
        int n = counts[k];
        Spec a, b, acc;
        spec_fill(&a, n, 0.0f);
        for (int i = 0; i < n; i++) {
            a.v[i] = (float)(i + 1);
        }
        spec_fill(&b, n, 0.5f);
        cr_assert_eq(a.count, n);
        cr_assert_float_eq(spec_max(&a), (float)n, 0.0f);
        cr_assert_float_eq(spec_average(&a), (float)(n + 1) / 2.0f, 1e-4f);
        spec_mul(&a, &b);
        cr_assert_float_eq(a.v[n - 1], 0.5f * (float)n, 0.0f);
        spec_scale(&a, 4.0f);
        cr_assert_float_eq(a.v[0], 2.0f, 0.0f);
        spec_fill(&acc, n, 1.0f);
        spec_add_product(&acc, &a, &b, 2.0f);     /* 1 + 2 (i+1) * 0.5 * 2 */
        cr_assert_float_eq(acc.v[n - 1], 1.0f + 2.0f * (float)n, 1e-3f);
        Spec c;
        spec_copy(&c, &acc);
        cr_assert_eq(c.count, n);
        cr_assert_float_eq(c.v[1], acc.v[1], 0.0f);
        cr_assert(!spec_is_black(&c));
        spec_fill(&c, n, 0.0f);
        cr_assert(spec_is_black(&c));
    }
}

Test(spectrum, mode_parsing)
{
    WavelengthMode m;
    char why[256];
    cr_assert(wl_mode_parse("tristimulus:5", &m, why, sizeof(why)));
    cr_assert_eq(m.kind, WL_TRISTIMULUS);
    cr_assert_eq(m.n, 5);
    cr_assert_eq(wl_mode_lane_count(&m), 15);
    cr_assert(wl_mode_parse("spectral:400", &m, why, sizeof(why)));
    cr_assert_eq(wl_mode_lane_count(&m), 400);
    char text[32];
    wl_mode_format(&m, text, sizeof(text));
    cr_assert_str_eq(text, "spectral:400");
    cr_assert(wl_mode_parse("rgb", &m, why, sizeof(why)));
    cr_assert_eq(m.kind, WL_RGB);
    cr_assert_eq(wl_mode_lane_count(&m), 3);
    cr_assert_eq(wl_mode_random_count(&m), 0);
    cr_assert(wl_mode_is_channels(&m));
    wl_mode_format(&m, text, sizeof(text));
    cr_assert_str_eq(text, "rgb");
    cr_assert(wl_mode_parse("tristimulus-mis:2", &m, why, sizeof(why)));
    cr_assert_eq(m.kind, WL_TRISTIMULUS_MIS);
    cr_assert_eq(wl_mode_lane_count(&m), 6);
    cr_assert(wl_mode_parse("hero:15", &m, why, sizeof(why)));
    cr_assert_eq(wl_mode_lane_count(&m), 15);
    cr_assert_eq(wl_mode_random_count(&m), 1);
    cr_assert(!wl_mode_is_channels(&m));
    const char *bad[] = {"spectral", "spectral:0", "spectral:-3", "spectral:x", "spectral:4x",
                         "tristimulus:999", "rgbb", "", "spectral:513", "rgb:3", "hero",
                         "tristimulus-mis:171", "xyz:1", "hero:0"};
    for (size_t i = 0; i < ARRAY_LEN(bad); i++) {
        cr_assert(!wl_mode_parse(bad[i], &m, why, sizeof(why)), "accepted '%s'", bad[i]);
        cr_assert_gt(strlen(why), 10);
    }
}

Test(spectrum, extreme_uniforms_give_finite_in_range_lanes)
{
    Color *color = load_color();
    const char *modes[] = {"spectral:1", "spectral:16", "spectral:400", "tristimulus:1",
                           "tristimulus:5", "tristimulus-mis:1", "tristimulus-mis:3", "hero:1",
                           "hero:15", "rgb", "xyz"};
    const float ranges[3][2] = {{380.0f, 780.0f}, {360.0f, 830.0f}, {500.0f, 501.0f}};
    const float extremes[4] = {0.0f, 1.0f - 0x1p-24f, 1.0f, 0x1p-24f};
    float u[SPEC_MAX_LANES];
    Wavelengths wl;
    for (size_t m = 0; m < ARRAY_LEN(modes); m++) {
        for (int r = 0; r < 3; r++) {
            WavelengthSampler s = make_sampler(color, modes[m], ranges[r][0], ranges[r][1]);
            for (int e = 0; e < 4; e++) {
                for (int i = 0; i < SPEC_MAX_LANES; i++) {
                    u[i] = extremes[e];
                }
                wl_sample(&s, u, &wl);
                cr_assert_eq(wl.count, s.lane_count);
                for (int i = 0; i < wl.count; i++) {
                    cr_assert(isfinite(wl.lambda[i]));
                    if (wl.channels) {
                        continue;   /* channel lanes carry representative wavelengths */
                    }
                    cr_assert_geq(wl.lambda[i], ranges[r][0], "%s", modes[m]);
                    cr_assert_leq(wl.lambda[i], ranges[r][1], "%s", modes[m]);
                    for (int c = 0; c < 3; c++) {
                        cr_assert(isfinite(wl.weight[i][c]) && wl.weight[i][c] >= 0.0f);
                    }
                }
            }
        }
    }
    color_destroy(color);
}

Test(spectrum, tristimulus_weights_are_the_papers_constants)
{
    /* Eq. 9-11: a constant radiance gives exactly (int xbar/k, 1, int zbar/k) for every
     * bundle — zero variance, whatever the wavelengths drawn. */
    Color *color = load_color();
    WavelengthSampler s = make_sampler(color, "tristimulus:1", 380.0f, 780.0f);
    double k = color_cmf_integral(color, COLOR_Y, 380.0f, 780.0f);
    Rng rng = rng_seed(3, 0, 0, 0);
    Wavelengths wl;
    Spec one;
    float u[3];
    for (int trial = 0; trial < 1000; trial++) {
        for (int i = 0; i < 3; i++) {
            u[i] = rng_uniform(&rng);
        }
        wl_sample(&s, u, &wl);
        spec_fill(&one, wl.count, 1.0f);
        double xyz[3];
        spec_to_xyz(&wl, &one, xyz);
        cr_assert_float_eq(xyz[0], color_cmf_integral(color, COLOR_X, 380, 780) / k, 1e-6);
        cr_assert_float_eq(xyz[1], 1.0, 1e-6);
        cr_assert_float_eq(xyz[2], color_cmf_integral(color, COLOR_Z, 380, 780) / k, 1e-6);
    }
    color_destroy(color);
}

Test(spectrum, spectral_lanes_are_stratified)
{
    Color *color = load_color();
    WavelengthSampler s = make_sampler(color, "spectral:400", 380.0f, 780.0f);
    float u = 0.25f;
    Wavelengths wl;
    wl_sample(&s, &u, &wl);
    for (int i = 0; i < 400; i++) {
        cr_assert_float_eq(wl.lambda[i], 380.25f + (float)i, 1e-3f);
    }
    color_destroy(color);
}

/* Mean and standard error over `trials` bundles of the XYZ estimate of radiance `curve`,
 * against the exact integral. */
static void check_unbiased(const Color *color, const char *mode, const Curve *curve,
                           uint64_t seed)
{
    WavelengthSampler s = make_sampler(color, mode, 380.0f, 780.0f);
    int randoms = wl_mode_random_count(&s.mode);
    Rng rng = rng_seed(seed, 0, 0, 0);
    const int trials = 200000;
    double sum[3] = {0}, sum2[3] = {0};
    float u[SPEC_MAX_LANES];
    Wavelengths wl;
    Spec L;
    for (int t = 0; t < trials; t++) {
        for (int i = 0; i < randoms; i++) {
            u[i] = rng_uniform(&rng);
        }
        wl_sample(&s, u, &wl);
        spec_from_curve(&L, &wl, curve, 1.0f);
        double xyz[3];
        spec_to_xyz(&wl, &L, xyz);
        for (int c = 0; c < 3; c++) {
            sum[c] += xyz[c];
            sum2[c] += xyz[c] * xyz[c];
        }
    }
    double exact[3];
    color_spectrum_to_xyz(color, curve, 380.0f, 780.0f, exact);
    for (int c = 0; c < 3; c++) {
        double mean = sum[c] / trials;
        double var = fmax(sum2[c] / trials - mean * mean, 0.0);
        double se = sqrt(var / trials);
        /* 4.5 standard errors, plus float rounding of the lanes (1e-6 relative). */
        cr_assert_leq(fabs(mean - exact[c]), 4.5 * se + 1e-6 * fabs(exact[c]),
                      "%s %c: mean %.6g exact %.6g se %.3g", mode, "XYZ"[c], mean, exact[c], se);
    }
}

Test(spectrum, estimators_are_unbiased_on_d65_and_f12, .timeout = 60)
{
    Color *color = load_color();
    Arena arena;
    arena_init(&arena);
    Diag diag;
    diag_init(&diag);
    const char *names[2] = {"D65", "F12"};
    const char *modes[8] = {"spectral:4", "spectral:16", "tristimulus:1", "tristimulus:5",
                            "tristimulus-mis:1", "tristimulus-mis:4", "hero:3", "hero:15"};
    for (int n = 0; n < 2; n++) {
        Curve c;
        cr_assert(spectra_builtin_load(spectra_builtin_find(names[n]), tu_data_dir(), NULL,
                                       &arena, &c, &diag));
        c.scale = 0.01f;
        for (int m = 0; m < 8; m++) {
            check_unbiased(color, modes[m], &c, 1000 + (uint64_t)(10 * n + m));
        }
    }
    arena_free(&arena);
    color_destroy(color);
}

Test(spectrum, grid_tables_match_direct_evaluation)
{
    /* Which curves tabulate is test_curve's; here the lane side of a tabulated curve. */
    Color *color = load_color();
    static const float whole_l[4] = {350, 400, 405, 900};
    static const float whole_v[4] = {0.2f, 0.9f, 0.1f, 0.5f};
    float grid[SPEC_GRID_COUNT];
    Curve whole = curve_piecewise(whole_l, whole_v, 4);
    whole.scale = 3.0f;
    cr_assert(curve_tabulate(&whole, grid));
    Curve fast = whole;
    fast.grid = grid;
    /* Every mode and many bundles: lane values through the grid equal direct evaluation. */
    const char *modes[3] = {"spectral:400", "tristimulus:5", "spectral:7"};
    Rng rng = rng_seed(8, 0, 0, 0);
    float u[SPEC_MAX_LANES];
    Wavelengths wl;
    Spec a, b;
    for (int m = 0; m < 3; m++) {
        WavelengthSampler s = make_sampler(color, modes[m], 360.0f, 830.0f);
        for (int trial = 0; trial < 200; trial++) {
            for (int i = 0; i < SPEC_MAX_LANES; i++) {
                u[i] = rng_uniform(&rng);
            }
            wl_sample(&s, u, &wl);
            spec_from_curve(&a, &wl, &whole, 0.5f);
            spec_from_curve(&b, &wl, &fast, 0.5f);
            for (int i = 0; i < wl.count; i++) {
                cr_assert_float_eq(a.v[i], b.v[i], 2e-6f, "%s lane %g nm: %g vs %g", modes[m],
                                   (double)wl.lambda[i], (double)a.v[i], (double)b.v[i]);
            }
        }
    }
    color_destroy(color);
}

Test(spectrum, channel_lanes_and_weights)
{
    Color *color = load_color();
    WavelengthSampler rgb = make_sampler(color, "rgb", 380.0f, 780.0f);
    WavelengthSampler xyz = make_sampler(color, "xyz", 380.0f, 780.0f);
    Wavelengths wl;
    wl_sample(&rgb, NULL, &wl);
    cr_assert(wl.channels);
    cr_assert_eq(wl.count, 3);
    /* Lane c of rgb weighs column c of the inverse of eq. 5: white (1, 1, 1) -> D65 white. */
    Spec one;
    spec_fill(&one, 3, 1.0f);
    double out[3];
    spec_to_xyz(&wl, &one, out);
    cr_assert_float_eq(out[0], 0.950470, 2e-4);
    cr_assert_float_eq(out[1], 1.0, 2e-4);
    cr_assert_float_eq(out[2], 1.088830, 2e-4);
    cr_assert_float_eq(wl.lambda[1], 549.1f, 1e-3f);
    wl_sample(&xyz, NULL, &wl);
    spec_fill(&one, 3, 0.0f);
    one.v[2] = 2.0f;
    spec_to_xyz(&wl, &one, out);
    cr_assert(out[0] == 0.0 && out[1] == 0.0 && out[2] == 2.0);
    /* A curve with channel values reads them on channel lanes, its wavelength values elsewhere. */
    Curve c = curve_constant(0.25f);
    c.has_channels = true;
    c.channel[0] = 0.1f;
    c.channel[1] = 0.2f;
    c.channel[2] = 0.3f;
    Spec v;
    spec_from_curve(&v, &wl, &c, 2.0f);
    cr_assert_float_eq(v.v[2], 0.6f, 1e-7f);
    WavelengthSampler t1 = make_sampler(color, "tristimulus:1", 380.0f, 780.0f);
    float u[3] = {0.3f, 0.5f, 0.7f};
    wl_sample(&t1, u, &wl);
    spec_from_curve(&v, &wl, &c, 2.0f);
    cr_assert_float_eq(v.v[0], 0.5f, 1e-7f);
    color_destroy(color);
}

Test(spectrum, roles_convert_through_the_colour_quantities)
{
    /* Emission and reflectance are color_curve_channels' quantities, in sRGB for rgb and XYZ
     * for xyz, bit for bit; ROLE_VALUE is not converted. */
    Color *color = load_color();
    static const float l[3] = {400.0f, 550.0f, 700.0f};
    static const float v[3] = {0.2f, 0.9f, 0.4f};
    Curve curve = curve_piecewise(l, v, 3);
    const SpectrumRole roles[2] = {ROLE_EMISSION, ROLE_REFLECTANCE};
    const ColorQuantity quantities[2] = {COLOR_EMISSION, COLOR_REFLECTANCE};
    const WavelengthModeKind kinds[2] = {WL_RGB, WL_XYZ};
    const ColorSpace spaces[2] = {COLOR_SPACE_LINEAR_SRGB, COLOR_SPACE_XYZ};
    for (int r = 0; r < 2; r++) {
        for (int k = 0; k < 2; k++) {
            float got[3], want[3];
            cr_assert(spec_curve_channels(color, &curve, roles[r], kinds[k], 380, 780, got));
            color_curve_channels(color, &curve, quantities[r], spaces[k], 380, 780, want);
            for (int c = 0; c < 3; c++) {
                cr_assert_eq(got[c], want[c], "role %d kind %d channel %d", r, k, c);
            }
        }
        float ch[3];
        cr_assert(!spec_curve_channels(color, &curve, ROLE_VALUE, kinds[r], 380, 780, ch));
    }
    color_destroy(color);
}

/* wl_measure_error with an unbiasedness check: the pixels' mean matches the exact XYZ within
 * 4.5 standard errors. */
static double spectral_rmse(const Color *color, const char *mode, WavelengthSequence seq,
                            const Curve *curve, int samples, int pixels, uint64_t seed)
{
    WavelengthSampler s = make_sampler_seq(color, mode, 380.0f, 780.0f, seq);
    double exact[3], mean[3], se[3];
    color_spectrum_to_xyz(color, curve, 380.0f, 780.0f, exact);
    double rmse = wl_measure_error(&s, curve, samples, pixels, seed, mean, se);
    for (int c = 0; c < 3; c++) {
        cr_assert_leq(fabs(mean[c] - exact[c]), 4.5 * se[c] + 1e-6 * fabs(exact[c]),
                      "%s (%s) %c: mean %.7g exact %.7g se %.2g", mode, wl_sequence_names[seq],
                      "XYZ"[c], mean[c], exact[c], se[c]);
    }
    return rmse;
}

static Curve product_curve(const Curve *a, const Curve *b, float *lambda, float *values)
{
    for (int i = 0; i < SPEC_GRID_COUNT; i++) {
        lambda[i] = (float)(SPEC_GRID_LO + i);
        values[i] = curve_eval(a, lambda[i]) * curve_eval(b, lambda[i]);
    }
    return curve_piecewise(lambda, values, SPEC_GRID_COUNT);
}

/* The worked simulation behind the mode guidance (README), measured with tristim's own
 * estimators: which mode has the lower spectral error where. */
Test(spectrum, estimator_rankings_on_spectra, .timeout = 120)
{
    Color *color = load_color();
    Arena arena;
    arena_init(&arena);
    Diag diag;
    diag_init(&diag);
    Curve f12, d65, leaf;   /* leaf: a smooth reflectance under D65 */
    cr_assert(spectra_builtin_load(spectra_builtin_find("F12"), tu_data_dir(), NULL, &arena,
                                   &f12, &diag));
    cr_assert(spectra_builtin_load(spectra_builtin_find("D65"), tu_data_dir(), NULL, &arena,
                                   &d65, &diag));
    f12.scale = (float)(1.0 / color_luminance(color, &f12, 380, 780));
    d65.scale = (float)(1.0 / color_luminance(color, &d65, 380, 780));
    Table checker;
    cr_assert(table_load("cmf/colorchecker_ohta.csv", NULL, &arena, &checker, &diag), "%s",
              diag.error);
    float *cl, *cv;
    cr_assert(table_extract(&checker, table_find_column(&checker, "green"), &arena, &cl, &cv,
                            &diag));
    Curve green = curve_piecewise(cl, cv, checker.rows);
    float pl[SPEC_GRID_COUNT], pv[SPEC_GRID_COUNT];
    leaf = product_curve(&green, &d65, pl, pv);
    const int px = 400;
    /* Spiky F12: every lane counting toward X, Y and Z beats the paper's split. */
    double t1_f12 = spectral_rmse(color, "tristimulus:1", WL_SEQ_RANDOM, &f12, 16, px, 1);
    double mis_f12 = spectral_rmse(color, "tristimulus-mis:1", WL_SEQ_RANDOM, &f12, 16, px, 2);
    printf("F12, 16 spp: tristimulus:1 %.5f, tristimulus-mis:1 %.5f\n", t1_f12, mis_f12);
    fflush(stdout);
    cr_assert_lt(mis_f12, 0.9 * t1_f12);
    /* A smooth product (the ColorChecker green patch under D65): hero beats the paper's
     * estimator (measured 1 spp, 4000 pixels: RMSE ratio 0.59). */
    double t1_leaf = spectral_rmse(color, "tristimulus:1", WL_SEQ_RANDOM, &leaf, 16, px, 3);
    double hero3_leaf = spectral_rmse(color, "hero:3", WL_SEQ_RANDOM, &leaf, 16, px, 4);
    double t5_leaf = spectral_rmse(color, "tristimulus:5", WL_SEQ_RANDOM, &leaf, 16, px, 5);
    double hero15_leaf = spectral_rmse(color, "hero:15", WL_SEQ_RANDOM, &leaf, 16, px, 6);
    printf("green x D65, 16 spp: tristimulus:1 %.5f hero:3 %.5f tristimulus:5 %.5f hero:15 "
           "%.5f\n", t1_leaf, hero3_leaf, t5_leaf, hero15_leaf);
    fflush(stdout);
    cr_assert_lt(hero3_leaf, 0.75 * t1_leaf);
    cr_assert_lt(hero15_leaf, t5_leaf);
    /* A constant spectrum: the paper's estimator is exact, the MIS weights are not. */
    Curve flat = curve_constant(0.7f);
    double t1_flat = spectral_rmse(color, "tristimulus:1", WL_SEQ_RANDOM, &flat, 16, px, 7);
    double mis_flat = spectral_rmse(color, "tristimulus-mis:1", WL_SEQ_RANDOM, &flat, 16, px, 8);
    cr_assert_lt(t1_flat, 1e-6);
    cr_assert_gt(mis_flat, 1e-3);
    /* The golden-ratio sequence: unbiased (checked inside) and far lower spectral error. */
    double rnd = spectral_rmse(color, "tristimulus:1", WL_SEQ_RANDOM, &leaf, 256, 100, 9);
    double qmc = spectral_rmse(color, "tristimulus:1", WL_SEQ_QMC, &leaf, 256, 100, 10);
    printf("green x D65, 256 spp, tristimulus:1: random %.6f qmc %.6f (%.1fx)\n", rnd, qmc,
           rnd / qmc);
    fflush(stdout);
    cr_assert_lt(qmc, 0.25 * rnd);
    /* hero:15 beats tristimulus:5 on F12 too; qmc stays unbiased for the other modes. */
    cr_assert_lt(spectral_rmse(color, "hero:15", WL_SEQ_RANDOM, &f12, 4, px, 14),
                 spectral_rmse(color, "tristimulus:5", WL_SEQ_RANDOM, &f12, 4, px, 15));
    double hq = spectral_rmse(color, "hero:4", WL_SEQ_QMC, &f12, 64, 200, 11);
    double sq = spectral_rmse(color, "spectral:4", WL_SEQ_QMC, &f12, 64, 200, 12);
    double mq = spectral_rmse(color, "tristimulus-mis:2", WL_SEQ_QMC, &f12, 64, 200, 13);
    cr_assert(isfinite(hq) && isfinite(sq) && isfinite(mq));
    arena_free(&arena);
    color_destroy(color);
}
