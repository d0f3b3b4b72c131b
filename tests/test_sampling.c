#include <criterion/criterion.h>
#include <math.h>

#include "color.h"
#include "diag.h"
#include "rng.h"
#include "sampling.h"
#include "testutil.h"

/* E[1 / pdf(w)] over samples of a warp is the measure of its domain: this checks that the pdf
 * a warp reports integrates to one over the directions it produces. */
Test(sampling, cosine_hemisphere_pdf_integrates_to_one)
{
    Rng rng = rng_seed(11, 0, 0, 0);
    const int n = 400000;
    double inv_pdf = 0.0;
    double cos_sum = 0.0;
    for (int i = 0; i < n; i++) {
        Vec3 w = smp_cosine_hemisphere(rng_uniform(&rng), rng_uniform(&rng));
        cr_assert_geq(w.z, 0.0f);
        cr_assert_float_eq(v3_length(w), 1.0f, 1e-5f);
        float pdf = smp_cosine_hemisphere_pdf(w.z);
        if (pdf > 0.0f) {
            inv_pdf += 1.0 / (double)pdf;
        }
        cos_sum += (double)w.z;
    }
    /* The 1/pdf estimator of a cosine density has infinite variance near the horizon, so
     * compare with a loose bound; E[cos] = 2/3 is tight. */
    cr_assert_lt(fabs(inv_pdf / n / 6.283185307179586 - 1.0), 0.05);
    cr_assert_lt(fabs(cos_sum / n - 2.0 / 3.0), 5.0 * 0.2357 / sqrt(n));
}

Test(sampling, uniform_sphere_moments)
{
    Rng rng = rng_seed(12, 0, 0, 0);
    const int n = 400000;
    double z = 0.0;
    double z2 = 0.0;
    for (int i = 0; i < n; i++) {
        Vec3 w = smp_uniform_sphere(rng_uniform(&rng), rng_uniform(&rng));
        cr_assert_float_eq(v3_length(w), 1.0f, 1e-5f);
        z += (double)w.z;
        z2 += (double)w.z * (double)w.z;
    }
    cr_assert_lt(fabs(z / n), 5.0 * 0.5774 / sqrt(n));
    cr_assert_lt(fabs(z2 / n - 1.0 / 3.0), 5.0 * 0.2981 / sqrt(n));
    cr_assert_float_eq(SMP_UNIFORM_SPHERE_PDF * 4.0f * PI_F, 1.0f, 1e-6f);
}

Test(sampling, cone_stays_inside_and_is_uniform_in_cos)
{
    Rng rng = rng_seed(13, 0, 0, 0);
    const float one_minus_cos = 0.3f;
    const int n = 200000;
    double m = 0.0;
    for (int i = 0; i < n; i++) {
        Vec3 w = smp_uniform_cone(rng_uniform(&rng), rng_uniform(&rng), one_minus_cos);
        cr_assert_geq(w.z, 1.0f - one_minus_cos - 1e-6f);
        cr_assert_float_eq(v3_length(w), 1.0f, 1e-5f);
        m += 1.0 - (double)w.z;
    }
    /* 1 - cos is uniform on [0, 0.3]: mean 0.15, sd 0.3/sqrt(12). */
    cr_assert_lt(fabs(m / n - 0.15), 5.0 * 0.0866 / sqrt(n));
    /* A tiny cone (a distant small light) keeps a finite, tight direction. */
    Vec3 w = smp_uniform_cone(0.999f, 0.3f, 1e-12f);
    cr_assert(isfinite(w.x) && isfinite(w.z));
    cr_assert_gt(w.z, 0.999999f);
}

static void check_inversion_extremes(const LinearDist *d)
{
    double lo = (double)d->x[0];
    double hi = (double)d->x[d->count - 1];
    const double targets[] = {0.0, d->total * 0x1p-24, d->total * (1.0 - 0x1p-24), d->total,
                              -1.0, d->total * 2.0};
    for (size_t i = 0; i < ARRAY_LEN(targets); i++) {
        double x = lindist_invert(d, targets[i]);
        cr_assert(isfinite(x));
        cr_assert_geq(x, lo);
        cr_assert_leq(x, hi);
        if (targets[i] > 0.0 && targets[i] < d->total) {
            /* Never a point where the pdf is zero when the target has mass on both sides. */
            cr_assert_gt(lindist_pdf(d, x) + lindist_pdf(d, x + 1e-3), 0.0);
        }
    }
}

/* Chi-square of 10^6 samples against the exact bin masses (1 nm bins). */
static void check_histogram(const LinearDist *d, uint64_t seed)
{
    int bins = d->count - 1;
    int *counts = calloc((size_t)bins, sizeof(int));
    Rng rng = rng_seed(seed, 0, 0, 0);
    const int n = 1000000;
    for (int i = 0; i < n; i++) {
        double x = lindist_invert(d, (double)rng_uniform(&rng) * d->total);
        int b = (int)floor(x - (double)d->x[0]);
        b = b < 0 ? 0 : (b >= bins ? bins - 1 : b);
        counts[b]++;
    }
    double chi2 = 0.0;
    int dof = 0;
    for (int b = 0; b < bins; b++) {
        double expected = n * (d->cdf[b + 1] - d->cdf[b]) / d->total;
        if (expected >= 5.0) {
            chi2 += (counts[b] - expected) * (counts[b] - expected) / expected;
            dof++;
        } else {
            cr_assert_leq(counts[b], 30, "bin %d: %d samples where %g expected", b, counts[b],
                          expected);
        }
    }
    free(counts);
    /* chi2 ~ dof +- sqrt(2 dof); 6 sigma keeps the false-alarm rate negligible. */
    cr_assert_lt(chi2, dof + 6.0 * sqrt(2.0 * dof), "chi2 %g with %d dof", chi2, dof);
}

Test(sampling, cmf_cdf_inversion_extremes_and_histograms)
{
    Diag diag;
    diag_init(&diag);
    Color *color = color_create(tu_data_dir(), &diag);
    cr_assert_not_null(color, "%s", diag.error);
    for (int c = 0; c < 3; c++) {
        check_inversion_extremes(&color->cmf_dist[c]);
        check_histogram(&color->cmf_dist[c], 100 + (uint64_t)c);
    }
    color_destroy(color);
}

/* lindist_invert with the guide (lindist_init's) and without it (a view of the same tables):
 * the same number, bit for bit, at random targets, at the guide's own entries and their
 * neighbours, and at the ends. */
static void check_guide_changes_nothing(const LinearDist *d)
{
    LinearDist view = lindist_view(d->x, d->f, d->cdf, d->count);
    cr_assert_not_null(d->guide);
    cr_assert_null(view.guide);
    Rng rng = rng_seed(11, 0, 0, 0);
    for (int i = 0; i < 20000; i++) {
        double t = (double)rng_uniform(&rng) * d->total;
        cr_assert(lindist_invert(d, t) == lindist_invert(&view, t), "target %.17g", t);
    }
    for (int k = 0; k <= LINDIST_GUIDE; k++) {
        double t = d->total * k / LINDIST_GUIDE;
        double around[] = {t, nextafter(t, -1.0), nextafter(t, 2.0 * d->total + 1.0),
                           d->cdf[d->guide[k]], d->cdf[d->guide[k] + (k < LINDIST_GUIDE)]};
        for (size_t j = 0; j < sizeof(around) / sizeof(around[0]); j++) {
            cr_assert(lindist_invert(d, around[j]) == lindist_invert(&view, around[j]),
                      "target %.17g", around[j]);
        }
    }
    static const double ends[] = {-1.0, 0.0, 1e300};
    for (size_t j = 0; j < sizeof(ends) / sizeof(ends[0]); j++) {
        cr_assert(lindist_invert(d, ends[j]) == lindist_invert(&view, ends[j]));
    }
}

Test(sampling, the_inversion_guide_finds_the_same_segment)
{
    Diag diag;
    diag_init(&diag);
    Color *color = color_create(tu_data_dir(), &diag);
    cr_assert_not_null(color, "%s", diag.error);
    for (int c = 0; c < 3; c++) {
        check_guide_changes_nothing(&color->cmf_dist[c]);
    }
    color_destroy(color);
    static const float x[] = {0, 1, 2, 3, 4};
    static const float f[] = {0, 0, 2, 0, 0};
    LinearDist d;
    cr_assert(lindist_init(&d, x, f, 5, &diag));
    check_guide_changes_nothing(&d);
    lindist_free(&d);
}

Test(sampling, linear_dist_with_zero_runs)
{
    /* Mass only on [1, 3]: zero-density runs at both ends must never be returned inside. */
    static const float x[] = {0, 1, 2, 3, 4};
    static const float f[] = {0, 0, 2, 0, 0};
    Diag diag;
    diag_init(&diag);
    LinearDist d;
    cr_assert(lindist_init(&d, x, f, 5, &diag));
    cr_assert_float_eq(d.total, 2.0, 1e-12);
    check_inversion_extremes(&d);
    cr_assert_float_eq(lindist_invert(&d, 0.0), 1.0, 1e-12);
    cr_assert_float_eq(lindist_invert(&d, 2.0), 3.0, 1e-12);
    cr_assert_float_eq(lindist_invert(&d, 1.0), 2.0, 1e-12);
    /* Quadratic CDF on the rising ramp: F(t) = (t - 1)^2 for t in [1, 2]. */
    cr_assert_float_eq(lindist_invert(&d, 0.25), 1.5, 1e-12);
    cr_assert_float_eq(lindist_cdf_at(&d, 1.5), 0.25, 1e-12);
    lindist_free(&d);
}

Test(sampling, discrete_frequencies)
{
    const double w[5] = {1.0, 0.0, 3.0, 0.0, 4.0};
    Diag diag;
    diag_init(&diag);
    DiscreteDist d;
    cr_assert(discrete_init(&d, w, 5, &diag));
    int counts[5] = {0};
    Rng rng = rng_seed(5, 0, 0, 0);
    const int n = 800000;
    for (int i = 0; i < n; i++) {
        float pmf;
        int k = discrete_sample(&d, rng_uniform(&rng), &pmf);
        cr_assert_float_eq(pmf, (float)(w[k] / 8.0), 1e-6f);
        counts[k]++;
    }
    cr_assert_eq(counts[1], 0);
    cr_assert_eq(counts[3], 0);
    for (int k = 0; k < 5; k++) {
        double p = w[k] / 8.0;
        cr_assert_lt(fabs(counts[k] - n * p), 5.0 * sqrt(n * p * (1 - p)) + 1e-9);
        cr_assert_float_eq(discrete_pmf(&d, k), (float)p, 1e-6f);
    }
    /* u just below 1 picks the last entry with weight; u = 0 the first. */
    float pmf;
    cr_assert_eq(discrete_sample(&d, 1.0f - 0x1p-24f, &pmf), 4);
    cr_assert_eq(discrete_sample(&d, 0.0f, &pmf), 0);
    discrete_free(&d);

    const double zeros[2] = {0.0, 0.0};
    cr_assert(discrete_init(&d, zeros, 2, &diag));
    cr_assert_eq(d.count, 0);
    discrete_free(&d);
}

Test(sampling, power_heuristic_limits)
{
    cr_assert_float_eq(smp_power_heuristic(1.0f, 1.0f), 0.5f, 1e-7f);
    cr_assert_float_eq(smp_power_heuristic(3.0f, 1.0f), 0.9f, 1e-7f);
    cr_assert_eq(smp_power_heuristic(0.0f, 1.0f), 0.0f);
    cr_assert_eq(smp_power_heuristic(1.0f, 0.0f), 1.0f);
    cr_assert_float_eq(smp_power_heuristic(1e30f, 1e-30f), 1.0f, 1e-7f);
    cr_assert_float_eq(smp_power_heuristic(1e-30f, 1e30f), 0.0f, 1e-7f);
    cr_assert(isfinite(smp_power_heuristic(3e38f, 3e38f)));
}
