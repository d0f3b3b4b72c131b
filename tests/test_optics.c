/* Tests for src/optics.c. Every expectation is computed independently of the code under test:
 * closed-form Fresnel equations in angle form, Born & Wolf's conductor formulas, the literal
 * Airy sum, the frustrated-TIR closed form, and tmm's values in tests/data/thinfilm_golden.csv
 * (scripts/make_thinfilm_golden.py). */
#include <criterion/criterion.h>
#include <complex.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "optics.h"
#include "testutil.h"

#define TEST_PI 3.14159265358979323846

static const char *const GOLDEN_PATH = "tests/data/thinfilm_golden.csv";

static double radians(double deg)
{
    return deg * (TEST_PI / 180.0);
}

static double sq(double x)
{
    return x * x;
}

static double complex cx(double re, double im)
{
    double complex z = re;
    return z + im * (double complex)I;
}

/* ---- dielectric ----------------------------------------------------------------------------- */

/* Textbook Fresnel equations in angle form (Hecht §4.6), Snell's law by asin; valid for real
 * indices below the critical angle and theta_i > 0. */
static void angle_form_fresnel(double theta_i, double n_i, double n_t, double *rs, double *rp)
{
    double theta_t = asin(n_i / n_t * sin(theta_i));
    *rs = sq(sin(theta_i - theta_t) / sin(theta_i + theta_t));
    *rp = sq(tan(theta_i - theta_t) / tan(theta_i + theta_t));
}

Test(optics, dielectric_normal_incidence)
{
    const double pairs[][2] = {{1.0, 1.0001}, {1.0, 1.33}, {1.0, 1.5}, {1.0, 2.42}, {1.0, 4.0},
                               {1.5, 1.0},    {1.33, 1.5}, {2.0, 1.2}, {1.0, 100.0}};
    for (size_t i = 0; i < sizeof(pairs) / sizeof(pairs[0]); i++) {
        double ni = pairs[i][0], nt = pairs[i][1];
        double expect = sq((nt - ni) / (nt + ni));
        double cos_t = -1.0;
        double r = optics_fresnel_dielectric(1.0, ni, nt, &cos_t);
        double rs, rp;
        optics_fresnel_dielectric_sp(1.0, ni, nt, &rs, &rp);
        cr_assert(fabs(r - expect) <= 1e-12, "%g -> %g: R %.17g, expected %.17g", ni, nt, r,
                  expect);
        cr_assert(fabs(rs - expect) <= 1e-12 && fabs(rp - expect) <= 1e-12);
        cr_assert(fabs(cos_t - 1.0) <= 1e-15, "cos_t %.17g", cos_t);
    }
    cr_assert(fabs(optics_fresnel_dielectric(1.0, 1.0, 1.5, NULL) - 0.04) <= 1e-15);
}

Test(optics, dielectric_brewster_angle)
{
    const double pairs[][2] = {{1.0, 1.5}, {1.5, 1.0}, {1.0, 4.0}, {1.33, 1.52}, {1.0, 1.0001}};
    for (size_t i = 0; i < sizeof(pairs) / sizeof(pairs[0]); i++) {
        double ni = pairs[i][0], nt = pairs[i][1];
        double theta_b = atan(nt / ni);
        double m = nt / ni;
        /* At Brewster's angle theta_i + theta_t = 90 deg, so r_s = cos(2 theta_B). */
        double rs_expect = sq((m * m - 1.0) / (m * m + 1.0));
        double rs, rp;
        optics_fresnel_dielectric_sp(cos(theta_b), ni, nt, &rs, &rp);
        cr_assert(rp <= 1e-12, "%g -> %g: Rp %.3g at Brewster", ni, nt, rp);
        cr_assert(fabs(rs - rs_expect) <= 1e-12, "%g -> %g: Rs %.17g, expected %.17g", ni, nt,
                  rs, rs_expect);
        double r = optics_fresnel_dielectric(cos(theta_b), ni, nt, NULL);
        cr_assert(fabs(r - 0.5 * rs_expect) <= 1e-12);
    }
}

Test(optics, dielectric_total_internal_reflection)
{
    const double pairs[][2] = {{1.5, 1.0}, {1.33, 1.0}, {4.0, 1.5}, {1.0001, 1.0}};
    for (size_t i = 0; i < sizeof(pairs) / sizeof(pairs[0]); i++) {
        double ni = pairs[i][0], nt = pairs[i][1];
        double theta_c = asin(nt / ni);
        for (int j = 1; j <= 100; j++) {
            /* From just past the critical angle to grazing. */
            double theta = theta_c + (0.5 * TEST_PI - theta_c) * (j / 100.0);
            double c = j == 100 ? 0.0 : cos(theta);
            if (c >= cos(theta_c) * (1.0 - 1e-12)) {
                continue;
            }
            double cos_t = -1.0;
            double rs, rp, ts, tp;
            double r = optics_fresnel_dielectric(c, ni, nt, &cos_t);
            optics_fresnel_dielectric_sp(c, ni, nt, &rs, &rp);
            optics_transmit_dielectric_sp(c, ni, nt, &ts, &tp);
            cr_assert(r == 1.0 && rs == 1.0 && rp == 1.0, "%g -> %g at cos %.17g: R %.17g", ni,
                      nt, c, r);
            cr_assert(cos_t == 0.0 && ts == 0.0 && tp == 0.0);
        }
    }
    /* Critical angles that are exact in binary: sin = 0.8 = n_t / n_i at cos_i = 0.6. */
    const double exact[][2] = {{1.25, 1.0}, {2.5, 2.0}};
    for (size_t i = 0; i < 2; i++) {
        double cos_t = -1.0;
        double r = optics_fresnel_dielectric(0.6, exact[i][0], exact[i][1], &cos_t);
        cr_assert(r == 1.0 && cos_t == 0.0, "critical angle: R %.17g, cos_t %g", r, cos_t);
    }
}

Test(optics, dielectric_reciprocity)
{
    const double pairs[][2] = {{1.0, 1.5}, {1.0, 1.33}, {1.2, 2.4}, {1.0, 4.0}, {1.5, 1.52}};
    for (size_t i = 0; i < sizeof(pairs) / sizeof(pairs[0]); i++) {
        double n1 = pairs[i][0], n2 = pairs[i][1];
        for (int j = 0; j <= 85; j++) {
            double c = cos(radians((double)j));
            double cos_t;
            double r12 = optics_fresnel_dielectric(c, n1, n2, &cos_t);
            double cos_back;
            double r21 = optics_fresnel_dielectric(cos_t, n2, n1, &cos_back);
            double rs12, rp12, rs21, rp21;
            optics_fresnel_dielectric_sp(c, n1, n2, &rs12, &rp12);
            optics_fresnel_dielectric_sp(cos_t, n2, n1, &rs21, &rp21);
            cr_assert(fabs(r12 - r21) <= 1e-12, "%g <-> %g at %d deg: %.17g vs %.17g", n1, n2, j,
                      r12, r21);
            cr_assert(fabs(rs12 - rs21) <= 1e-12 && fabs(rp12 - rp21) <= 1e-12);
            cr_assert(fabs(cos_back - c) <= 1e-12);
        }
    }
}

Test(optics, dielectric_energy_conservation)
{
    const double ratios[] = {1.0001, 1.05, 1.2, 1.33, 1.5, 1.7, 2.0, 2.42, 3.0, 4.0, 10.0};
    int checked = 0;
    for (size_t i = 0; i < sizeof(ratios) / sizeof(ratios[0]); i++) {
        for (int dir = 0; dir < 2; dir++) {
            double ni = dir == 0 ? 1.0 : ratios[i];
            double nt = dir == 0 ? ratios[i] : 1.0;
            for (int j = 0; j <= 60; j++) {
                /* 61 angles 0..90 deg, plus the grazing end exactly. */
                double c = j == 60 ? 0.0 : cos(radians(1.5 * j));
                double rs, rp, ts, tp;
                optics_fresnel_dielectric_sp(c, ni, nt, &rs, &rp);
                optics_transmit_dielectric_sp(c, ni, nt, &ts, &tp);
                cr_assert(fabs(rs + ts - 1.0) <= 1e-12, "%g -> %g cos %.17g: Rs + Ts = %.17g", ni,
                          nt, c, rs + ts);
                cr_assert(fabs(rp + tp - 1.0) <= 1e-12, "%g -> %g cos %.17g: Rp + Tp = %.17g", ni,
                          nt, c, rp + tp);
                cr_assert(ts >= 0.0 && tp >= 0.0 && rs <= 1.0 && rp <= 1.0);
                checked++;
            }
        }
    }
    cr_assert_geq(checked, 50 * 10 * 2);
}

Test(optics, dielectric_textbook_values)
{
    /* Glass n = 1.5 from air at 45 deg: Rs = 0.0920, Rp = 0.0085 (quoted to 4 decimals). */
    double rs_ref, rp_ref;
    angle_form_fresnel(radians(45.0), 1.0, 1.5, &rs_ref, &rp_ref);
    cr_assert(fabs(rs_ref - 0.0920) <= 5e-5 && fabs(rp_ref - 0.0085) <= 5e-5, "%g %g", rs_ref,
              rp_ref);
    double rs, rp;
    optics_fresnel_dielectric_sp(cos(radians(45.0)), 1.0, 1.5, &rs, &rp);
    cr_assert(fabs(rs - rs_ref) <= 1e-12 && fabs(rp - rp_ref) <= 1e-12, "%.17g %.17g", rs, rp);
    /* The angle form against the library over a grid, both directions below the critical angle. */
    const double pairs[][2] = {{1.0, 1.33}, {1.0, 1.5}, {1.33, 1.0}, {1.5, 1.0}, {1.0, 4.0}};
    for (size_t i = 0; i < sizeof(pairs) / sizeof(pairs[0]); i++) {
        double ni = pairs[i][0], nt = pairs[i][1];
        double limit = ni > nt ? asin(nt / ni) - 1e-3 : radians(89.0);
        for (int j = 1; j <= 40; j++) {
            double theta = limit * j / 40.0;
            angle_form_fresnel(theta, ni, nt, &rs_ref, &rp_ref);
            optics_fresnel_dielectric_sp(cos(theta), ni, nt, &rs, &rp);
            cr_assert(fabs(rs - rs_ref) <= 1e-12 && fabs(rp - rp_ref) <= 1e-12,
                      "%g -> %g at %.6f rad: %.17g %.17g vs %.17g %.17g", ni, nt, theta, rs, rp,
                      rs_ref, rp_ref);
        }
    }
}

Test(optics, identical_media_have_no_interface)
{
    const double cosines[] = {0.0, 1e-9, 0.3, 1.0};
    for (size_t i = 0; i < 4; i++) {
        double c = cosines[i];
        double cos_t, rs, rp, ts, tp;
        cr_assert(optics_fresnel_dielectric(c, 1.5, 1.5, &cos_t) == 0.0 && cos_t == c);
        optics_transmit_dielectric_sp(c, 1.5, 1.5, &ts, &tp);
        cr_assert(ts == 1.0 && tp == 1.0);
        cr_assert(optics_fresnel_conductor(c, 1.5, 1.5, 0.0) == 0.0);
        optics_thin_film_sp(c, 1.5, 1.5, 123.0, 1.5, 0.0, 550.0, &rs, &rp);
        cr_assert(rs == 0.0 && rp == 0.0);
        /* A film matching the substrate is just the substrate. */
        double bare = optics_fresnel_dielectric(c, 1.0, 1.5, NULL);
        cr_assert(fabs(optics_thin_film(c, 1.0, 1.5, 123.0, 1.5, 0.0, 550.0) - bare) <= 1e-12);
    }
}

/* ---- conductor ------------------------------------------------------------------------------ */

/* Born & Wolf §14.4 / Heavens: reflectances of an absorbing medium n + ik seen from vacuum,
 * through a^2, b^2 = (sqrt((n^2 - k^2 - sin^2)^2 + 4 n^2 k^2) +- (n^2 - k^2 - sin^2)) / 2. */
static void born_wolf_conductor(double theta, double n, double k, double *rs, double *rp)
{
    double s = sin(theta), c = cos(theta);
    double w = n * n - k * k - s * s;
    double root = sqrt(w * w + 4.0 * n * n * k * k);
    double a2 = 0.5 * (root + w);
    double b2 = 0.5 * (root - w);
    double a = sqrt(a2);
    *rs = (a2 + b2 - 2.0 * a * c + c * c) / (a2 + b2 + 2.0 * a * c + c * c);
    double st = s * tan(theta);
    *rp = *rs * (a2 + b2 - 2.0 * a * st + st * st) / (a2 + b2 + 2.0 * a * st + st * st);
}

Test(optics, conductor_normal_incidence)
{
    const double cases[][3] = {{1.0, 0.2, 3.4}, {1.0, 1.0728, 6.7839}, {1.0, 4.0, 0.05},
                               {1.5, 0.21, 3.272}, {1.33, 2.0, 1.0}, {1.0, 1.0, 1e3},
                               {1.0, 3.0, 0.0}};
    for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        double ni = cases[i][0], n = cases[i][1], k = cases[i][2];
        double expect = (sq(n - ni) + k * k) / (sq(n + ni) + k * k);
        double rs, rp;
        optics_fresnel_conductor_sp(1.0, ni, n, k, &rs, &rp);
        double r = optics_fresnel_conductor(1.0, ni, n, k);
        cr_assert(fabs(r - expect) <= 1e-12, "%g+%gi: %.17g vs %.17g", n, k, r, expect);
        cr_assert(fabs(rs - expect) <= 1e-12 && fabs(rp - expect) <= 1e-12);
    }
}

Test(optics, conductor_without_absorption_is_dielectric)
{
    const double ratios[] = {1.0001, 1.2, 1.5, 2.4, 4.0, 10.0};
    for (size_t i = 0; i < sizeof(ratios) / sizeof(ratios[0]); i++) {
        for (int dir = 0; dir < 2; dir++) {
            double ni = dir == 0 ? 1.0 : ratios[i];
            double nt = dir == 0 ? ratios[i] : 1.0;
            for (int j = 0; j <= 60; j++) {
                double c = j / 60.0;
                double rs_c, rp_c, rs_d, rp_d;
                optics_fresnel_conductor_sp(c, ni, nt, 0.0, &rs_c, &rp_c);
                optics_fresnel_dielectric_sp(c, ni, nt, &rs_d, &rp_d);
                cr_assert(fabs(rs_c - rs_d) <= 1e-12 && fabs(rp_c - rp_d) <= 1e-12,
                          "%g -> %g cos %g: %.17g %.17g vs %.17g %.17g", ni, nt, c, rs_c, rp_c,
                          rs_d, rp_d);
            }
        }
    }
}

Test(optics, conductor_grazing_tends_to_one)
{
    const double metals[][2] = {{0.21, 3.272}, {1.0728, 6.7839}, {0.05, 4.152}, {4.0, 0.05},
                                {1.0, 1e3}};
    for (size_t i = 0; i < sizeof(metals) / sizeof(metals[0]); i++) {
        double n = metals[i][0], k = metals[i][1];
        cr_assert(optics_fresnel_conductor(0.0, 1.0, n, k) == 1.0);
        double previous = 0.0;
        for (double c = 1e-3; c >= 1e-12; c *= 0.1) {
            double r = optics_fresnel_conductor(c, 1.0, n, k);
            cr_assert(isfinite(r) && r >= previous && r <= 1.0, "%g+%gi cos %g: %.17g", n, k, c,
                      r);
            previous = r;
        }
        cr_assert(1.0 - previous <= 1e-8, "%g+%gi: 1 - R = %g at cos 1e-12", n, k, 1.0 - previous);
    }
}

Test(optics, conductor_published_metals)
{
    /* Gold, Johnson & Christy 1972 (Phys. Rev. B 6, 4370), 616.8 nm: 0.21 + 3.272i.
     * Aluminium, Rakic 1995 (Appl. Opt. 34, 4755), 563.57 nm: 1.0728 + 6.7839i.
     * Both as tabulated on refractiveindex.info (main/Au/Johnson, main/Al/Rakic). */
    const double metals[][2] = {{0.21, 3.272}, {1.0728, 6.7839}};
    /* Normal-incidence reflectances ((n-1)^2 + k^2) / ((n+1)^2 + k^2), worked out by hand. */
    const double normal[] = {0.930978, 0.914718};
    for (size_t i = 0; i < 2; i++) {
        double n = metals[i][0], k = metals[i][1];
        cr_assert(fabs(optics_fresnel_conductor(1.0, 1.0, n, k) - normal[i]) <= 1e-6,
                  "%.9f", optics_fresnel_conductor(1.0, 1.0, n, k));
        for (int deg = 0; deg <= 89; deg += 1) {
            double rs_ref, rp_ref, rs, rp;
            born_wolf_conductor(radians((double)deg), n, k, &rs_ref, &rp_ref);
            optics_fresnel_conductor_sp(cos(radians((double)deg)), 1.0, n, k, &rs, &rp);
            cr_assert(fabs(rs - rs_ref) <= 1e-12 && fabs(rp - rp_ref) <= 1e-12,
                      "%g+%gi at %d deg: %.17g %.17g vs %.17g %.17g", n, k, deg, rs, rp, rs_ref,
                      rp_ref);
        }
    }
    /* From a denser ambient: scale the index (n_i sin = invariant, so N / n_i from vacuum). */
    double rs_ref, rp_ref, rs, rp;
    born_wolf_conductor(radians(50.0), 0.21 / 1.5, 3.272 / 1.5, &rs_ref, &rp_ref);
    optics_fresnel_conductor_sp(cos(radians(50.0)), 1.5, 0.21, 3.272, &rs, &rp);
    cr_assert(fabs(rs - rs_ref) <= 1e-12 && fabs(rp - rp_ref) <= 1e-12);
}

/* ---- thin film ------------------------------------------------------------------------------ */

/* Forward-branch n cos(theta) for a complex index: the root that decays (Im > 0) or, without
 * decay, carries power forward (Re > 0). Formed naively from 1 - cos^2. */
static double complex test_normal_component(double complex index, double n0, double cos0)
{
    double complex q = csqrt(index * index - n0 * n0 * (1.0 - cos0 * cos0));
    if (cimag(q) < 0.0 || (cimag(q) == 0.0 && creal(q) < 0.0)) {
        q = -q;
    }
    return q;
}

/* The literal Airy sum r = (r01 + r12 E) / (1 + r01 r12 E), E = exp(2 i k0 d q1), with tmm's
 * amplitude conventions r_s = (q_i - q_j) / (q_i + q_j), r_p = (N_j^2 q_i - N_i^2 q_j) / (...). */
static void airy_sum(double cos_i, double n0, double n1, double d, double n2, double k2,
                     double lambda, double *rs, double *rp)
{
    double complex index[3] = {n0, n1, cx(n2, k2)};
    double complex q[3];
    for (int j = 0; j < 3; j++) {
        q[j] = test_normal_component(index[j], n0, cos_i);
    }
    double complex e = cexp(cx(0.0, 2.0) * (2.0 * TEST_PI / lambda) * d * q[1]);
    for (int pol = 0; pol < 2; pol++) {
        double complex r[2];
        for (int j = 0; j < 2; j++) {
            double complex a = pol == 0 ? q[j] : index[j + 1] * index[j + 1] * q[j];
            double complex b = pol == 0 ? q[j + 1] : index[j] * index[j] * q[j + 1];
            r[j] = (a - b) / (a + b);
        }
        double complex amp = (r[0] + r[1] * e) / (1.0 + r[0] * r[1] * e);
        double refl = sq(cabs(amp));
        if (pol == 0) {
            *rs = refl;
        } else {
            *rp = refl;
        }
    }
}

typedef struct GoldenRow {
    double lambda, theta, thickness, n0, n1, n2, k2, r, rs, rp;
} GoldenRow;

Test(optics, thin_film_matches_tmm_golden)
{
    FILE *f = fopen(GOLDEN_PATH, "r");
    cr_assert_not_null(f, "%s is missing (scripts/make_thinfilm_golden.py writes it)",
                       GOLDEN_PATH);
    char line[1024];
    bool header = false;
    int rows = 0;
    double worst = 0.0;
    while (fgets(line, sizeof(line), f)) {
        if (line[0] == '#' || line[0] == '\n') {
            continue;
        }
        if (!header) {
            cr_assert(strncmp(line, "lambda_nm,theta_deg,thickness_nm,n0,n1,n2,k2,R,Rs,Rp", 52) ==
                          0,
                      "unexpected header: %s", line);
            header = true;
            continue;
        }
        double v[10];
        char *p = line;
        for (int i = 0; i < 10; i++) {
            char *end;
            v[i] = strtod(p, &end);
            cr_assert(end != p && (*end == ',' || (i == 9 && (*end == '\n' || *end == '\0'))),
                      "bad field %d in row %d: %s", i + 1, rows + 1, line);
            p = end + 1;
        }
        GoldenRow g = {v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], v[9]};
        double c = cos(radians(g.theta));
        double rs, rp;
        optics_thin_film_sp(c, g.n0, g.n1, g.thickness, g.n2, g.k2, g.lambda, &rs, &rp);
        double r = optics_thin_film(c, g.n0, g.n1, g.thickness, g.n2, g.k2, g.lambda);
        double err = fmax(fabs(r - g.r), fmax(fabs(rs - g.rs), fabs(rp - g.rp)));
        cr_assert(err <= 1e-5,
                  "row %d (%g nm, %g deg, %g nm, %g/%g/%g+%gi): R %.9f Rs %.9f Rp %.9f, tmm %.9f "
                  "%.9f %.9f",
                  rows + 1, g.lambda, g.theta, g.thickness, g.n0, g.n1, g.n2, g.k2, r, rs, rp,
                  g.r, g.rs, g.rp);
        worst = fmax(worst, err);
        rows++;
    }
    fclose(f);
    cr_assert(header, "%s has no header row", GOLDEN_PATH);
    cr_assert_geq(rows, 300, "%s has only %d rows", GOLDEN_PATH, rows);
    cr_log_info("thin film vs tmm: %d rows, max abs difference %.3g", rows, worst);
}

Test(optics, thin_film_zero_thickness_is_bare_substrate)
{
    const double substrates[][2] = {{1.5, 0.0}, {4.077, 0.027968}, {0.21, 3.272}, {1.0, 1e3},
                                    {1.2, 0.0}};
    const double films[] = {1.0, 1.46, 3.0};
    const double ambients[] = {1.0, 1.5};
    for (size_t s = 0; s < sizeof(substrates) / sizeof(substrates[0]); s++) {
        for (size_t f = 0; f < 3; f++) {
            for (size_t a = 0; a < 2; a++) {
                double n0 = ambients[a], n2 = substrates[s][0], k2 = substrates[s][1];
                for (int j = 0; j <= 50; j++) {
                    double c = j / 50.0;
                    double rs, rp, rs_b, rp_b;
                    optics_thin_film_sp(c, n0, films[f], 0.0, n2, k2, 550.0, &rs, &rp);
                    optics_fresnel_conductor_sp(c, n0, n2, k2, &rs_b, &rp_b);
                    cr_assert(fabs(rs - rs_b) <= 1e-12 && fabs(rp - rp_b) <= 1e-12,
                              "cos %g: %.17g %.17g vs %.17g %.17g", c, rs, rp, rs_b, rp_b);
                    if (k2 == 0.0) {
                        optics_fresnel_dielectric_sp(c, n0, n2, &rs_b, &rp_b);
                        cr_assert(fabs(rs - rs_b) <= 1e-12 && fabs(rp - rp_b) <= 1e-12);
                    }
                }
            }
        }
    }
}

Test(optics, thin_film_matches_literal_airy_sum)
{
    const double substrates[][2] = {{1.52, 0.0}, {4.0, 0.03}, {0.2, 3.4}, {1.0, 0.0}};
    const double films[] = {1.2, 1.46, 2.3};
    const double ambients[] = {1.0, 1.5};
    const double thicknesses[] = {5.0, 120.0, 777.0, 5000.0};
    const double cosines[] = {1.0, 0.9, 0.7, 0.5, 0.3, 0.1};
    int evanescent = 0;
    for (size_t s = 0; s < 4; s++) {
        for (size_t f = 0; f < 3; f++) {
            for (size_t a = 0; a < 2; a++) {
                for (size_t t = 0; t < 4; t++) {
                    for (size_t c = 0; c < 6; c++) {
                        double n0 = ambients[a], n1 = films[f], d = thicknesses[t];
                        double cos_i = cosines[c];
                        double rs_ref, rp_ref, rs, rp;
                        airy_sum(cos_i, n0, n1, d, substrates[s][0], substrates[s][1], 633.0,
                                 &rs_ref, &rp_ref);
                        optics_thin_film_sp(cos_i, n0, n1, d, substrates[s][0], substrates[s][1],
                                            633.0, &rs, &rp);
                        cr_assert(fabs(rs - rs_ref) <= 1e-11 && fabs(rp - rp_ref) <= 1e-11,
                                  "n0 %g n1 %g d %g sub %g+%gi cos %g: %.17g %.17g vs %.17g %.17g",
                                  n0, n1, d, substrates[s][0], substrates[s][1], cos_i, rs, rp,
                                  rs_ref, rp_ref);
                        evanescent += n0 * sqrt(1.0 - cos_i * cos_i) > n1;
                    }
                }
            }
        }
    }
    cr_assert_gt(evanescent, 0, "the grid should include evanescent films");
}

Test(optics, thin_film_frustrated_total_internal_reflection)
{
    /* Glass / air gap / glass beyond the critical angle. With a = n0 cos, beta = sqrt(n0^2 sin^2
     * - n1^2), kappa = 2 pi beta d / lambda and admittances y0 = a, g = beta (s) or
     * y0 = a / n0^2, g = beta / n1^2 (p):
     *     T = 1 / (1 + ((y0^2 + g^2) / (2 y0 g))^2 sinh^2 kappa),  R = 1 - T. */
    const double n0 = 1.5, n1 = 1.0, lambda = 633.0;
    const double angles[] = {42.0, 45.0, 60.0, 80.0, 89.0};
    const double gaps[] = {0.0, 1.0, 50.0, 200.0, 633.0, 2000.0, 1e4};
    for (size_t i = 0; i < 5; i++) {
        double theta = radians(angles[i]);
        double a = n0 * cos(theta);
        double beta = sqrt(sq(n0 * sin(theta)) - n1 * n1);
        double previous = -1.0;
        for (size_t j = 0; j < 7; j++) {
            double kappa = 2.0 * TEST_PI * beta * gaps[j] / lambda;
            double ys[2] = {a, a / (n0 * n0)};
            double gs[2] = {beta, beta / (n1 * n1)};
            double expect[2];
            for (int pol = 0; pol < 2; pol++) {
                double m = (sq(ys[pol]) + sq(gs[pol])) / (2.0 * ys[pol] * gs[pol]);
                expect[pol] = 1.0 - 1.0 / (1.0 + sq(m * sinh(kappa)));
            }
            double rs, rp;
            optics_thin_film_sp(cos(theta), n0, n1, gaps[j], n0, 0.0, lambda, &rs, &rp);
            cr_assert(fabs(rs - expect[0]) <= 1e-12 && fabs(rp - expect[1]) <= 1e-12,
                      "%g deg, gap %g nm: %.17g %.17g vs %.17g %.17g", angles[i], gaps[j], rs, rp,
                      expect[0], expect[1]);
            double r = 0.5 * (rs + rp);
            cr_assert(r >= previous, "R must grow with the gap");
            previous = r;
        }
        if (2.0 * TEST_PI * beta * gaps[6] / lambda > 20.0) {
            cr_assert(previous >= 1.0 - 1e-12, "a wide gap reflects totally, got %.17g",
                      previous);
        }
    }
}

Test(optics, thin_film_at_the_film_critical_angle)
{
    /* n0 sin(theta) = n1 exactly (n0 = 1.25, n1 = 1, cos = 0.6, sin = 0.8): the film's normal
     * component q1 is 0, where the Airy sum is 0/0 (r01 = 1, r12 = -1, E = 1). Expanding
     * r01 = 1 - 2 y1 / y0, r12 = -1 + 2 y1 / y2, E = 1 + 2i k0 d g y1 to first order in
     * y1 = q1 / g (g = 1 for s, n1^2 for p) gives the limit
     *     r = (y0 - y2 - i g k0 d y0 y2) / (y0 + y2 - i g k0 d y0 y2). */
    const double n0 = 1.25, n1 = 1.0, c = 0.6, lambda = 550.0;
    const double substrates[][2] = {{1.5, 0.0}, {4.0, 0.05}, {0.2, 3.4}};
    const double thicknesses[] = {10.0, 300.0, 5000.0};
    for (size_t s = 0; s < 3; s++) {
        double complex index = cx(substrates[s][0], substrates[s][1]);
        double complex q2 = test_normal_component(index, n0, c);
        for (size_t t = 0; t < 3; t++) {
            double d = thicknesses[t];
            double k0d = 2.0 * TEST_PI * d / lambda;
            double complex y0[2] = {n0 * c, c / n0};
            double complex y2[2] = {q2, q2 / (index * index)};
            double g[2] = {1.0, n1 * n1};
            double expect[2];
            for (int pol = 0; pol < 2; pol++) {
                double complex x = cx(0.0, g[pol] * k0d) * y0[pol] * y2[pol];
                expect[pol] = sq(cabs((y0[pol] - y2[pol] - x) / (y0[pol] + y2[pol] - x)));
            }
            double rs, rp;
            optics_thin_film_sp(c, n0, n1, d, substrates[s][0], substrates[s][1], lambda, &rs,
                                &rp);
            cr_assert(fabs(rs - expect[0]) <= 1e-12 && fabs(rp - expect[1]) <= 1e-12,
                      "sub %g+%gi d %g: %.17g %.17g vs %.17g %.17g", substrates[s][0],
                      substrates[s][1], d, rs, rp, expect[0], expect[1]);
            /* Continuous across it: the literal sum just inside and just beyond. */
            for (int side = -1; side <= 1; side += 2) {
                double rs_a, rp_a;
                airy_sum(c + side * 1e-9, n0, n1, d, substrates[s][0], substrates[s][1], lambda,
                         &rs_a, &rp_a);
                cr_assert(fabs(rs - rs_a) <= 1e-6 && fabs(rp - rp_a) <= 1e-6,
                          "side %d: %.17g %.17g vs %.17g %.17g", side, rs, rp, rs_a, rp_a);
            }
        }
    }
}

Test(optics, thin_film_quarter_wave_antireflection)
{
    const double ambients[] = {1.0, 1.33};
    const double substrates[] = {1.5, 1.52, 2.0, 4.0};
    const double wavelengths[] = {400.0, 550.0, 700.0};
    for (size_t a = 0; a < 2; a++) {
        for (size_t s = 0; s < 4; s++) {
            for (size_t l = 0; l < 3; l++) {
                double n0 = ambients[a], n2 = substrates[s], lambda = wavelengths[l];
                double n1 = sqrt(n0 * n2);
                double d = lambda / (4.0 * n1);
                double r = optics_thin_film(1.0, n0, n1, d, n2, 0.0, lambda);
                cr_assert(r >= 0.0 && r < 1e-12, "n0 %g n2 %g %g nm: R %.3g", n0, n2, lambda, r);
                /* Off design the coating reflects again, but less than the bare substrate. */
                double off = optics_thin_film(1.0, n0, n1, d, n2, 0.0, 1.3 * lambda);
                double bare = optics_fresnel_dielectric(1.0, n0, n2, NULL);
                cr_assert(off > 1e-6 && off < bare);
            }
        }
    }
}

Test(optics, thin_film_periodic_in_thickness)
{
    const double films[] = {1.38, 1.46, 2.3};
    const double substrates[] = {1.0, 1.52, 4.0};
    const double thicknesses[] = {0.0, 10.0, 100.0, 1000.0, 1e4};
    const double lambda = 550.0;
    for (size_t f = 0; f < 3; f++) {
        for (size_t s = 0; s < 3; s++) {
            for (int deg = 0; deg <= 85; deg += 5) {
                double c = cos(radians((double)deg));
                double n0 = 1.0, n1 = films[f], n2 = substrates[s];
                double cos1 = sqrt(1.0 - sq(n0 / n1) * (1.0 - c * c));
                double period = lambda / (2.0 * n1 * cos1);
                for (size_t t = 0; t < 5; t++) {
                    double d = thicknesses[t];
                    double rs0, rp0, rs1, rp1, rs3, rp3;
                    optics_thin_film_sp(c, n0, n1, d, n2, 0.0, lambda, &rs0, &rp0);
                    optics_thin_film_sp(c, n0, n1, d + period, n2, 0.0, lambda, &rs1, &rp1);
                    optics_thin_film_sp(c, n0, n1, d + 3.0 * period, n2, 0.0, lambda, &rs3, &rp3);
                    cr_assert(fabs(rs0 - rs1) <= 1e-9 && fabs(rp0 - rp1) <= 1e-9 &&
                                  fabs(rs0 - rs3) <= 1e-9 && fabs(rp0 - rp3) <= 1e-9,
                              "n1 %g n2 %g %d deg d %g: %.17g %.17g / %.17g %.17g", n1, n2, deg, d,
                              rs0, rp0, rs1, rp1);
                }
            }
        }
    }
}

Test(optics, thin_film_grazing_tends_to_one)
{
    /* Air / 300 nm SiO2 / Si at 550 nm (SiO2 n = 1.459911 by Malitson 1965's Sellmeier formula,
     * Si 4.077 + 0.027968i from Green 2008's table) and a metal substrate. */
    const double substrates[][2] = {{4.077, 0.027968}, {0.21, 3.272}, {1.52, 0.0}};
    for (size_t s = 0; s < 3; s++) {
        double n2 = substrates[s][0], k2 = substrates[s][1];
        cr_assert(optics_thin_film(0.0, 1.0, 1.459911, 300.0, n2, k2, 550.0) == 1.0);
        double previous = 0.0;
        for (double c = 1e-3; c >= 1e-12; c *= 0.1) {
            double r = optics_thin_film(c, 1.0, 1.459911, 300.0, n2, k2, 550.0);
            cr_assert(isfinite(r) && r >= previous && r <= 1.0, "cos %g: %.17g", c, r);
            previous = r;
        }
        cr_assert(1.0 - previous <= 1e-8, "1 - R = %g at cos 1e-12", 1.0 - previous);
        double r_899 = optics_thin_film(cos(radians(89.9)), 1.0, 1.459911, 300.0, n2, k2, 550.0);
        cr_assert(isfinite(r_899) && r_899 > 0.95 && r_899 <= 1.0, "89.9 deg: %.17g", r_899);
    }
}

Test(optics, thin_film_stability_sweep)
{
    const double cosines[] = {0.0, 1e-9, 1e-4, 0.5, 1.0};
    const double thicknesses[] = {0.0, 1e-6, 1.0, 1e4, 1e5, 1e7};
    const double ks[] = {0.0, 1e-6, 5.0, 1e3};
    const double films[] = {1.0, 1.46, 3.0};
    const double ambients[] = {1.0, 1.5};
    const double substrates[] = {0.2, 1.5, 4.0};
    const double wavelengths[] = {380.0, 550.0, 780.0};
    int count = 0;
    for (size_t ci = 0; ci < 5; ci++) {
        for (size_t ti = 0; ti < 6; ti++) {
            for (size_t ki = 0; ki < 4; ki++) {
                for (size_t fi = 0; fi < 3; fi++) {
                    for (size_t ai = 0; ai < 2; ai++) {
                        for (size_t si = 0; si < 3; si++) {
                            for (size_t li = 0; li < 3; li++) {
                                double c = cosines[ci], d = thicknesses[ti], k2 = ks[ki];
                                double n1 = films[fi], n0 = ambients[ai], n2 = substrates[si];
                                double lambda = wavelengths[li];
                                double rs_u, rp_u, rs, rp;
                                optics_thin_film_sp_unclamped(c, n0, n1, d, n2, k2, lambda, &rs_u,
                                                              &rp_u);
                                optics_thin_film_sp(c, n0, n1, d, n2, k2, lambda, &rs, &rp);
                                double r = optics_thin_film(c, n0, n1, d, n2, k2, lambda);
                                cr_assert(isfinite(rs_u) && isfinite(rp_u),
                                          "non-finite at cos %g d %g k2 %g n1 %g n0 %g n2 %g", c,
                                          d, k2, n1, n0, n2);
                                cr_assert(rs_u >= -1e-12 && rs_u <= 1.0 + 1e-12 &&
                                              rp_u >= -1e-12 && rp_u <= 1.0 + 1e-12,
                                          "unclamped %.17g %.17g at cos %g d %g k2 %g n1 %g n0 %g "
                                          "n2 %g",
                                          rs_u, rp_u, c, d, k2, n1, n0, n2);
                                cr_assert(rs >= 0.0 && rs <= 1.0 && rp >= 0.0 && rp <= 1.0 &&
                                          r >= 0.0 && r <= 1.0);
                                cr_assert(fabs(rs - rs_u) <= 1e-12 && fabs(rp - rp_u) <= 1e-12);
                                /* At grazing every stack reflects totally, except one without
                                 * any interface (no film, substrate = ambient). */
                                bool seamless = d == 0.0 && n2 == n0 && k2 == 0.0;
                                if (c == 0.0) {
                                    cr_assert(fabs(r - (seamless ? 0.0 : 1.0)) <= 1e-9,
                                              "grazing: %.17g at d %g k2 %g n1 %g n0 %g n2 %g", r,
                                              d, k2, n1, n0, n2);
                                }
                                count++;
                            }
                        }
                    }
                }
            }
        }
    }
    cr_assert_eq(count, 5 * 6 * 4 * 3 * 2 * 3 * 3);
}
