#include <criterion/criterion.h>
#include <math.h>

#include "arena.h"
#include "color.h"
#include "curve.h"
#include "diag.h"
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

/* Plain 1 nm sum of a curve over integer wavelengths [lo, hi], both ends included: the
 * discretisation of the golden numbers below. They were computed, independently of this code,
 * from colour-science 0.4.7's copies of the CIE tables (PyPI: colour-science): the CIE 1931
 * 2-degree observer at 1 nm (colour.MSDS_CMFS) and the illuminants D65, FL12 (F12) and A
 * (colour.SDS_ILLUMINANTS), linearly interpolated to 1 nm. */
static double plain_sum(const Curve *c, int lo, int hi)
{
    double s = 0.0;
    for (int l = lo; l <= hi; l++) {
        s += (double)curve_eval(c, (float)l);
    }
    return s;
}

static double plain_sum_product(const Curve *a, const Curve *b, int lo, int hi)
{
    double s = 0.0;
    for (int l = lo; l <= hi; l++) {
        s += (double)curve_eval(a, (float)l) * (double)curve_eval(b, (float)l);
    }
    return s;
}

Test(color, cmf_table_sums_match_golden)
{
    Color *color = load_color();
    cr_assert_float_eq(color->table_lo, 360.0f, 0.0f);
    cr_assert_float_eq(color->table_hi, 830.0f, 0.0f);
    /* CIE 1931 2 deg, plain 1 nm sums. */
    const double full[3] = {106.865469, 106.856917, 106.892251};
    const double visible[3] = {106.855085, 106.856426, 106.846082};
    for (int c = 0; c < 3; c++) {
        cr_assert_float_eq(plain_sum(&color->cmf[c], 360, 830), full[c], 2e-6);
        cr_assert_float_eq(plain_sum(&color->cmf[c], 380, 780), visible[c], 2e-6);
    }
    color_destroy(color);
}

Test(color, cmf_integrals_are_exact_trapezoid)
{
    Color *color = load_color();
    /* The renderer's CMFs are piecewise linear, so their exact integral is the trapezoid rule:
     * 106.854381 / 106.856399 / 106.842857 over 380-780 nm (from the same tables). */
    const double trapezoid[3] = {106.854381, 106.856399, 106.842857};
    for (int c = 0; c < 3; c++) {
        cr_assert_float_eq(color_cmf_integral(color, c, 380.0f, 780.0f), trapezoid[c], 2e-6);
    }
    /* The paper's constant int f_xi / int ybar that the estimator carries: the ratios of the
     * golden trapezoid integrals (the plain-sum ratios 0.9999875 / 0.9999032 belong to the
     * discrete model). */
    double k = color_cmf_integral(color, COLOR_Y, 380.0f, 780.0f);
    cr_assert_float_eq(color_cmf_integral(color, COLOR_X, 380.0f, 780.0f) / k,
                       106.854381 / 106.856399, 1e-7);
    cr_assert_float_eq(color_cmf_integral(color, COLOR_Z, 380.0f, 780.0f) / k,
                       106.842857 / 106.856399, 1e-7);
    color_destroy(color);
}

static void load_builtin(const char *name, Arena *arena, Curve *curve)
{
    Diag diag;
    diag_init(&diag);
    const BuiltinSpectrum *b = spectra_builtin_find(name);
    cr_assert_not_null(b, "built-in %s", name);
    cr_assert(spectra_builtin_load(b, tu_data_dir(), NULL, arena, curve, &diag), "%s",
              diag.error);
}

Test(color, white_points_match_golden)
{
    Color *color = load_color();
    Arena arena;
    arena_init(&arena);
    struct {
        const char *name;
        double plain[3];        /* plain 1 nm sums over 380-780 nm (above), Y = 100 */
        double tolerance;       /* exact integral vs that sum: see below */
    } cases[] = {
        {"D65", {95.0423, 100.0, 108.8610}, 0.005},
        {"F12", {108.0442, 100.0, 39.2271}, 0.01},
        {"A", {109.8479, 100.0, 35.5873}, 0.005},
    };
    for (size_t i = 0; i < ARRAY_LEN(cases); i++) {
        Curve s;
        load_builtin(cases[i].name, &arena, &s);
        /* 1. The 1 nm plain sum of the loaded tables reproduces the golden column to its
         *    printed digits: data and interpolation are right. */
        double k = 100.0 / plain_sum_product(&s, &color->cmf[COLOR_Y], 380, 780);
        for (int c = 0; c < 3; c++) {
            double v = k * plain_sum_product(&s, &color->cmf[c], 380, 780);
            cr_assert_float_eq(v, cases[i].plain[c], 1e-4, "%s %c: %.6f", cases[i].name,
                               "XYZ"[c], v);
        }
        /* 2. The renderer integrates the piecewise-linear product exactly; that differs from
         *    the plain sum by the discretisation only (measured: D65 X -0.0003, Z -0.0027;
         *    F12 X -0.0062, Z -0.0043), hence the per-illuminant tolerance. */
        double xyz[3];
        color_spectrum_to_xyz(color, &s, 380.0f, 780.0f, xyz);
        for (int c = 0; c < 3; c++) {
            double v = 100.0 * xyz[c] / xyz[1];
            cr_assert_float_eq(v, cases[i].plain[c], cases[i].tolerance, "%s %c: %.6f",
                               cases[i].name, "XYZ"[c], v);
        }
    }
    arena_free(&arena);
    color_destroy(color);
}

Test(color, luminance_normalisation_factors)
{
    Color *color = load_color();
    Arena arena;
    arena_init(&arena);
    /* The scene format's normalisation: s with sum ybar s S = sum ybar (plain 1 nm, 380-780). */
    struct {
        const char *name;
        double factor;
    } cases[] = {{"D65", 0.0101122284}, {"F12", 0.0730000953}, {"A", 0.00990354862}};
    for (size_t i = 0; i < ARRAY_LEN(cases); i++) {
        Curve s;
        load_builtin(cases[i].name, &arena, &s);
        double plain = plain_sum(&color->cmf[COLOR_Y], 380, 780) /
                       plain_sum_product(&s, &color->cmf[COLOR_Y], 380, 780);
        cr_assert_float_eq(plain / cases[i].factor, 1.0, 1e-8, "%s plain", cases[i].name);
        /* The renderer's factor 1 / Y (exact integrals) agrees to the discretisation. */
        double exact = 1.0 / color_luminance(color, &s, 380.0f, 780.0f);
        cr_assert_float_eq(exact / cases[i].factor, 1.0, 3e-5, "%s exact", cases[i].name);
    }
    /* E is 100 at every wavelength: Y = 100, factor 1/100, so normalised E is 1. */
    Curve e;
    load_builtin("E", &arena, &e);
    cr_assert_float_eq(color_luminance(color, &e, 380.0f, 780.0f), 100.0, 1e-9);
    cr_assert_float_eq(curve_eval(&e, 412.3f), 100.0f, 0.0f);
    arena_free(&arena);
    color_destroy(color);
}

Test(color, srgb_matrix_white_and_inverse)
{
    /* Eq. 5 maps the D65 white point (Y = 1) to RGB (1, 1, 1). */
    const double white[3] = {0.950470, 1.0, 1.088830};
    double rgb[3];
    color_xyz_to_linear_srgb(white, rgb);
    for (int c = 0; c < 3; c++) {
        cr_assert_float_eq(rgb[c], 1.0, 2e-4);
    }
    const double probe[3] = {0.2, 0.7, 0.05};
    double xyz[3];
    double back[3];
    color_linear_srgb_to_xyz(probe, xyz);
    color_xyz_to_linear_srgb(xyz, back);
    for (int c = 0; c < 3; c++) {
        cr_assert_float_eq(back[c], probe[c], 1e-12);
    }
    /* Y of linear sRGB primaries are the published luminance coefficients. */
    const double red[3] = {1, 0, 0};
    color_linear_srgb_to_xyz(red, xyz);
    cr_assert_float_eq(xyz[1], 0.2126729, 2e-6);
}

Test(color, channel_conversion_by_quantity)
{
    Color *color = load_color();
    Curve white = curve_constant(1.0f);
    Curve half = curve_constant(0.5f);
    float ch[3];
    for (int mode = 0; mode < 2; mode++) {
        ColorSpace space = mode ? COLOR_SPACE_XYZ : COLOR_SPACE_LINEAR_SRGB;
        /* Reflectance: a perfect white stays (1, 1, 1), a constant 0.5 stays 0.5. */
        color_curve_channels(color, &white, COLOR_REFLECTANCE, space, 380, 780, ch);
        for (int c = 0; c < 3; c++) {
            cr_assert_float_eq(ch[c], 1.0f, 1e-6f);
        }
        color_curve_channels(color, &half, COLOR_REFLECTANCE, space, 380, 780, ch);
        for (int c = 0; c < 3; c++) {
            cr_assert_float_eq(ch[c], 0.5f, 1e-6f);
        }
    }
    /* Emission E (radiance 1) in XYZ: its tristimulus values (int xbar / k, 1, int zbar / k). */
    color_curve_channels(color, &white, COLOR_EMISSION, COLOR_SPACE_XYZ, 380, 780, ch);
    double k = color_cmf_integral(color, COLOR_Y, 380, 780);
    cr_assert_float_eq(ch[0], (float)(color_cmf_integral(color, COLOR_X, 380, 780) / k), 1e-6f);
    cr_assert_float_eq(ch[1], 1.0f, 1e-6f);
    /* D65 at luminance 1 is sRGB (1, 1, 1) (eq. 5's white point), to the table's precision. */
    Curve d65 = color->d65;
    d65.scale = (float)(1.0 / color_luminance(color, &color->d65, 380, 780));
    color_curve_channels(color, &d65, COLOR_EMISSION, COLOR_SPACE_LINEAR_SRGB, 380, 780, ch);
    for (int c = 0; c < 3; c++) {
        cr_assert_float_eq(ch[c], 1.0f, 1e-3f, "channel %d: %g", c, (double)ch[c]);
    }
    /* A saturated reflectance clamps to [0, 1] in sRGB. */
    static const float l[2] = {600.0f, 601.0f};
    static const float v[2] = {0.0f, 1.0f};
    Curve edge = curve_piecewise(l, v, 2);
    color_curve_channels(color, &edge, COLOR_REFLECTANCE, COLOR_SPACE_LINEAR_SRGB, 380, 780, ch);
    for (int c = 0; c < 3; c++) {
        cr_assert(ch[c] >= 0.0f && ch[c] <= 1.0f);
    }
    color_destroy(color);
}

Test(color, missing_data_dir_is_an_input_error)
{
    Diag diag;
    diag_init(&diag);
    Color *color = color_create("/nonexistent/tristim", &diag);
    cr_assert_null(color);
    cr_assert_eq(diag.kind, DIAG_INPUT);
    cr_assert(strstr(diag.error, "cie1931_2deg_1nm.csv") != NULL, "%s", diag.error);
}
