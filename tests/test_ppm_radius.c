/* ppm_radius: the progressive radius against its closed form and the flux estimate against its
 * invariant over 10^9 passes, the empty pass, and the global schedule's radii. These are the
 * recurrences a render applies once per pixel and pass, run far past any render a test can
 * afford (test_ppm and test_extremes render 10^4 and 10^5 passes through them). */
#include <criterion/criterion.h>
#include <float.h>
#include <math.h>

#include "ppm_radius.h"

#define PI 3.14159265358979323846

/* R_K / R_0 after K passes of m photons each (m constant, any m > 0): the ratio of pass k is
 * k alpha / ((k - 1) alpha + 1), so R_K^2 / R_0^2 = Gamma(K + 1) Gamma(1/alpha) /
 * Gamma(K + 1/alpha). Long double: lgamma of 10^9 is ~2e10, where a double's ulp would be a
 * relative error of 4e-6 in the result. */
static double closed_form_radius(long double passes, long double alpha)
{
    long double log_r2 = lgammal(passes + 1.0L) + lgammal(1.0L / alpha) -
                         lgammal(passes + 1.0L / alpha);
    return (double)expl(0.5L * log_r2);
}

/* `passes` passes of one photon each, checked at every power of ten: R within 1e-6 of the
 * closed form (10^9 roundings are far below that), N = K alpha, R a normal double that still
 * shrinks, tau finite. */
static void check_closed_form(double alpha, long long passes)
{
    const double phi[3] = {1.0, 2.0, 3.0};
    PpmProgress s = {0.0, 1.0, {0.0, 0.0, 0.0}};
    long long next_check = 1;
    double last_radius = 2.0;
    for (long long k = 1; k <= passes; k++) {
        ppm_progressive_update(&s, phi, 1.0, alpha);
        if (k != next_check) {
            continue;
        }
        next_check *= 10;
        double want = closed_form_radius((long double)k, (long double)alpha);
        cr_assert_float_eq(s.radius, want, 1e-6 * want,
                           "alpha %g, %lld passes: R %.17g, closed form %.17g", alpha, k,
                           s.radius, want);
        cr_assert_float_eq(s.n, (double)k * alpha, 1e-6 * (double)k * alpha,
                           "alpha %g, %lld passes: N %.17g", alpha, k, s.n);
        cr_assert(s.radius >= DBL_MIN && s.radius < last_radius,
                  "alpha %g, %lld passes: R %g after %g", alpha, k, s.radius, last_radius);
        for (int c = 0; c < 3; c++) {
            cr_assert(isfinite(s.tau[c]) && s.tau[c] > 0.0, "alpha %g, %lld passes: tau %g",
                      alpha, k, s.tau[c]);
        }
        last_radius = s.radius;
    }
}

/* The default alpha for 10^9 passes (~12 s of one core under the sanitizers), and one that
 * shrinks the radius much faster for 10^8. */
Test(ppm_radius, radius_follows_its_closed_form_for_1e9_passes, .timeout = 120)
{
    check_closed_form(0.7, 1000000000LL);
}

Test(ppm_radius, radius_follows_its_closed_form_with_alpha_0_3, .timeout = 120)
{
    check_closed_form(0.3, 100000000LL);
}

/* Photons of a uniform density rho, each of flux phi_p: a pass sees m = rho pi R^2 of them
 * (fractional, as a mean over hit points is) with flux m phi_p. Then tau / (pi R^2 K) is
 * rho phi_p after every pass K: the estimate neither drifts nor loses precision as R shrinks
 * and m falls far below one photon. 10^8 passes, checked at powers of ten. */
Test(ppm_radius, flux_estimate_is_exact_under_a_uniform_density_for_1e8_passes, .timeout = 120)
{
    const double rho = 4.0;                       /* photons a pass per unit area */
    const double phi_p[3] = {0.25, 0.5, 0.125};   /* flux of one photon, XYZ */
    PpmProgress s = {0.0, 0.3, {0.0, 0.0, 0.0}};
    long long next_check = 1;
    for (long long k = 1; k <= 100000000LL; k++) {
        double m = rho * PI * s.radius * s.radius;
        double phi[3] = {m * phi_p[0], m * phi_p[1], m * phi_p[2]};
        ppm_progressive_update(&s, phi, m, 0.7);
        if (k != next_check) {
            continue;
        }
        next_check *= 10;
        for (int c = 0; c < 3; c++) {
            double estimate = s.tau[c] / (PI * s.radius * s.radius * (double)k);
            cr_assert_float_eq(estimate, rho * phi_p[c], 1e-7 * rho * phi_p[c],
                               "%lld passes, component %d: %.17g, expected %.17g (R %g, "
                               "m %g)", k, c, estimate, rho * phi_p[c], s.radius, m);
        }
    }
    cr_assert_lt(rho * PI * s.radius * s.radius, 0.01, "the photon count fell far below one");
}

/* A pass whose hit points saw no photon changes nothing, also before the first photon (N = 0,
 * where the ratio would be 0 / 0), and a later photon then starts the recurrence as usual. */
Test(ppm_radius, an_empty_pass_changes_nothing)
{
    const double none[3] = {0.0, 0.0, 0.0};
    const double phi[3] = {1.0, 1.0, 1.0};
    PpmProgress s = {0.0, 0.5, {0.0, 0.0, 0.0}};
    for (int k = 0; k < 3; k++) {
        ppm_progressive_update(&s, none, 0.0, 0.7);
        cr_assert(s.n == 0.0 && s.radius == 0.5 && s.tau[0] == 0.0 && s.tau[1] == 0.0 &&
                  s.tau[2] == 0.0, "pass %d: N %g, R %g, tau %g", k, s.n, s.radius, s.tau[0]);
    }
    ppm_progressive_update(&s, phi, 2.0, 0.7);
    cr_assert_float_eq(s.n, 1.4, 1e-15);
    cr_assert_float_eq(s.radius, 0.5 * sqrt(0.7), 1e-15);
    cr_assert_float_eq(s.tau[1], 0.7, 1e-15);
    PpmProgress before = s;
    ppm_progressive_update(&s, none, 0.0, 0.7);
    cr_assert(s.n == before.n && s.radius == before.radius && s.tau[1] == before.tau[1]);
}

/* Pass i (from 1) of the global schedule has radius r_1 i^((alpha - 1) / 2): exactly r_1 first,
 * strictly shrinking, a normal double at pass 10^9 and at the largest pass an int can count. */
Test(ppm_radius, global_radius_follows_its_schedule)
{
    const double alphas[3] = {0.7, 0.3, 0.999};
    for (int a = 0; a < 3; a++) {
        double alpha = alphas[a];
        cr_assert_eq(ppm_global_radius(0.25, 0, alpha), 0.25);
        double last = 0.25;
        const long long passes[4] = {9, 999999, 999999999LL, 2147483646LL};
        for (int i = 0; i < 4; i++) {
            double r = ppm_global_radius(0.25, passes[i], alpha);
            double want = 0.25 * exp((alpha - 1.0) / 2.0 * log((double)passes[i] + 1.0));
            cr_assert_float_eq(r, want, 1e-12 * want, "alpha %g, pass %lld: %.17g vs %.17g",
                               alpha, passes[i], r, want);
            cr_assert(r >= DBL_MIN && r < last, "alpha %g, pass %lld: %g", alpha, passes[i], r);
            last = r;
        }
    }
}
