/* Light sampling against closed-form irradiance, and pdf consistency for MIS. */
#include <criterion/criterion.h>
#include <math.h>
#include <string.h>

#include "color.h"
#include "diag.h"
#include "light.h"
#include "rng.h"
#include "scene.h"
#include "testutil.h"

typedef struct Fixture {
    Color *color;
    Scene *scene;
    Curve curves[1];
    LightSet set;
} Fixture;

/* A scene whose only spectrum is E (constant 1), with the given lights. */
static void make_fixture(Fixture *f, const Light *lights, int count, bool background)
{
    Diag diag;
    diag_init(&diag);
    f->color = color_create(tu_data_dir(), &diag);
    cr_assert_not_null(f->color, "%s", diag.error);
    f->scene = scene_create(&diag);
    SceneSpectrum e = {0};
    e.name = "E";
    e.curve = curve_constant(1.0f);
    cr_assert_eq(scene_add_spectrum(f->scene, &e, &diag), 0);
    for (int i = 0; i < count; i++) {
        cr_assert_geq(scene_add_light(f->scene, &lights[i], &diag), 0);
    }
    if (background) {
        f->scene->background.emission.spectrum = 0;
        f->scene->background.scale = 1.0f;
    }
    f->curves[0] = curve_constant(1.0f);
    cr_assert(light_set_init(&f->set, f->scene, f->curves, f->color, 380, 780, &diag), "%s",
              diag.error);
}

static void free_fixture(Fixture *f)
{
    light_set_free(&f->set);
    scene_destroy(f->scene);
    color_destroy(f->color);
}

/* A 1 x 1 quad light at `corner`, spanning +x and +z, facing down (u x v = -y). */
static Light unit_quad(Vec3 corner, float scale)
{
    Light l;
    memset(&l, 0, sizeof(l));
    l.shape.kind = SHAPE_QUAD;
    l.shape.corner = corner;
    l.shape.u = v3(1, 0, 0);
    l.shape.v = v3(0, 0, 1);
    l.scale = scale;
    return l;
}

/* Monte Carlo irradiance at p (normal n) from light sampling: mean of Le cos / pdf. */
static void estimate_irradiance(const Fixture *f, Vec3 p, Vec3 n, int samples, double *mean,
                                double *se)
{
    Rng rng = rng_seed(17, 0, 0, 0);
    double sum = 0.0;
    double sum2 = 0.0;
    for (int i = 0; i < samples; i++) {
        LightSample ls;
        double v = 0.0;
        if (light_sample(&f->set, p, rng_uniform(&rng), rng_uniform(&rng), rng_uniform(&rng),
                         &ls)) {
            float c = v3_dot(ls.wi, n);
            float le = ls.emitter >= 0 ? f->scene->lights[ls.emitter].scale : 1.0f;
            v = c > 0.0f ? (double)(le * c / ls.pdf) : 0.0;
            if (ls.emitter >= 0) {
                /* The pdf MIS uses for the same point agrees with the sample's. */
                Vec3 q = ls.target;
                float pdf = light_pdf(&f->set, ls.emitter, p, q);
                cr_assert_float_eq(pdf, ls.pdf, 2e-3f * ls.pdf);
            }
        }
        sum += v;
        sum2 += v * v;
    }
    *mean = sum / samples;
    *se = sqrt(fmax(sum2 / samples - *mean * *mean, 0.0) / samples);
}

/* Differential area to a parallel a x b rectangle with a corner on its normal at distance c:
 * E / L = pi F with F = 1/(2 pi) [X/sqrt(1+X^2) atan(Y/sqrt(1+X^2)) + (X <-> Y)]. */
static double corner_rectangle_irradiance(double a, double b, double c)
{
    double x = a / c;
    double y = b / c;
    double f = (x / sqrt(1 + x * x) * atan(y / sqrt(1 + x * x)) +
                y / sqrt(1 + y * y) * atan(x / sqrt(1 + y * y))) / (2.0 * 3.141592653589793);
    return 3.141592653589793 * f;
}

Test(light, quad_light_irradiance)
{
    Light l = {0};
    l.shape.kind = SHAPE_QUAD;
    l.shape.corner = v3(-1, 2, -0.5f);       /* 2 x 1 rectangle at y = 2, facing down */
    l.shape.u = v3(2, 0, 0);
    l.shape.v = v3(0, 0, 1);
    l.scale = 3.0f;
    Fixture f;
    make_fixture(&f, &l, 1, false);
    double mean, se;
    estimate_irradiance(&f, v3(0, 0, 0), v3(0, 1, 0), 200000, &mean, &se);
    /* Four corner rectangles of 1 x 0.5 at distance 2. */
    double expected = 3.0 * 4.0 * corner_rectangle_irradiance(1.0, 0.5, 2.0);
    cr_assert_float_eq(mean, expected, 4.0 * se + 1e-9, "%.6f vs %.6f (se %.2g)", mean,
                       expected, se);
    /* Above the light (its back side) nothing is sampled. */
    LightSample ls;
    cr_assert(!light_sample(&f.set, v3(0, 3, 0), 0.5f, 0.5f, 0.5f, &ls));
    free_fixture(&f);
}

Test(light, sphere_light_irradiance_near_and_far)
{
    Light l = {0};
    l.shape.kind = SHAPE_SPHERE;
    l.shape.center = v3(0, 0, 0);
    l.shape.radius = 0.5f;
    l.scale = 2.0f;
    Fixture f;
    make_fixture(&f, &l, 1, false);
    /* Facing the centre at distance d: E = pi L (r / d)^2. */
    const float distances[3] = {0.6f, 3.0f, 5e4f};
    for (int i = 0; i < 3; i++) {
        float d = distances[i];
        double mean, se;
        estimate_irradiance(&f, v3(0, 0, d), v3(0, 0, -1), 100000, &mean, &se);
        double expected = 3.141592653589793 * 2.0 * pow(0.5 / (double)d, 2.0);
        cr_assert_float_eq(mean, expected, 4.0 * se + 2e-5 * expected, "d %g: %.8g vs %.8g", 
                           (double)d, mean, expected);
    }
    /* Inside the sphere nothing is sampled (it emits outward only). */
    LightSample ls;
    cr_assert(!light_sample(&f.set, v3(0.1f, 0, 0), 0.5f, 0.5f, 0.5f, &ls));
    free_fixture(&f);
}

Test(light, background_and_selection_by_power)
{
    Light l[2] = {unit_quad(v3(0, 5, 0), 1.0f), unit_quad(v3(3, 5, 0), 3.0f)};
    Fixture f;
    make_fixture(&f, l, 2, true);
    /* Power = pi A scale Y: the second light is chosen three times as often as the first. */
    float p0 = discrete_pmf(&f.set.select, 0);
    float p1 = discrete_pmf(&f.set.select, 1);
    cr_assert_float_eq(p1 / p0, 3.0f, 1e-5f);
    cr_assert(f.set.has_background);
    float pb = discrete_pmf(&f.set.select, 2);
    cr_assert_float_eq(p0 + p1 + pb, 1.0f, 1e-6f);
    /* Next-event estimation from above the quads (their backs) chooses the background only. */
    Vec3 above = v3(0, 10, 0);
    cr_assert_eq(light_choice_pmf(&f.set, 0, above), 0.0f);
    cr_assert_eq(light_choice_pmf(&f.set, 1, above), 0.0f);
    cr_assert_float_eq(light_background_pdf(&f.set, above), 1.0f / (4.0f * 3.14159265f), 1e-6f);
    /* Irradiance from a uniform background of radiance 1 on a surface is pi (plus the
     * quads, below the horizon here: facing down at y = -1 they are behind the surface). */
    double mean, se;
    estimate_irradiance(&f, v3(0, 10, 0), v3(0, 1, 0), 200000, &mean, &se);
    cr_assert_float_eq(mean, 3.141592653589793, 4.0 * se, "%.5f (se %.2g)", mean, se);
    free_fixture(&f);
}

Test(light, the_choice_follows_what_each_light_gives_the_point)
{
    /* Two equal 1 x 1 quads facing down, at heights 2 and 8 above a corner, and a uniform sky:
     * at the origin the near quad gives more than twice the sky's irradiance and the far one
     * a sixteenth of the near one's. Light sampling there chooses the near quad most, and its
     * estimate of the irradiance (the pdfs include the point's own choice) is the closed
     * form's sum. */
    Light l[2] = {unit_quad(v3(0, 2, 0), 40.0f), unit_quad(v3(0, 8, 0), 40.0f)};
    Fixture f;
    make_fixture(&f, l, 2, true);
    cr_assert(f.set.choose_locally);
    Vec3 p = v3(0, 0, 0);
    float near = light_choice_pmf(&f.set, 0, p);
    float far = light_choice_pmf(&f.set, 1, p);
    float sky = light_choice_pmf(&f.set, 2, p);
    cr_assert_float_eq(near + far + sky, 1.0f, 1e-6f);
    cr_assert_gt(near, sky, "near %g sky %g", (double)near, (double)sky);
    cr_assert_gt(near, 10.0f * far, "near %g far %g", (double)near, (double)far);
    /* By power the two quads would be chosen alike, and the sky (R^2) most. */
    cr_assert_float_eq(discrete_pmf(&f.set.select, 0), discrete_pmf(&f.set.select, 1), 1e-6f);
    double mean, se;
    estimate_irradiance(&f, p, v3(0, 1, 0), 200000, &mean, &se);
    double expected = 40.0 * (corner_rectangle_irradiance(1.0, 1.0, 2.0) +
                              corner_rectangle_irradiance(1.0, 1.0, 8.0)) +
                      3.141592653589793;
    cr_assert_float_eq(mean, expected, 4.0 * se, "%.5f vs %.5f (se %.2g)", mean, expected, se);
    free_fixture(&f);
}

Test(light, the_choice_is_finite_at_extreme_scales_and_points)
{
    /* A lamp of scale 1e30 beside one of 1e-30 and a sky: every probability stays finite and
     * they sum to 1, also at a point on a quad's plane, at its centre and far away. */
    Light l[2] = {unit_quad(v3(0, 1, 0), 1e30f), unit_quad(v3(3, 1, 0), 1e-30f)};
    Fixture f;
    make_fixture(&f, l, 2, true);
    const Vec3 points[4] = {v3(0.5f, 0, 0.5f), v3(0.5f, 1, 0.5f), v3(0.5f, 1 - 1e-7f, 0.5f),
                            v3(1e20f, -1e20f, 0)};
    for (int k = 0; k < 4; k++) {
        double sum = 0.0;
        for (int e = 0; e < 3; e++) {
            float pmf = light_choice_pmf(&f.set, e, points[k]);
            cr_assert(isfinite(pmf) && pmf >= 0.0f && pmf <= 1.0f, "point %d entry %d: %g", k,
                      e, (double)pmf);
            sum += (double)pmf;
        }
        cr_assert_float_eq(sum, 1.0, 1e-6, "point %d: %g", k, sum);
        LightSample ls;
        for (int i = 0; i < 16; i++) {
            float u = i == 15 ? 0x1.fffffep-1f : (float)i / 15.0f;
            if (light_sample(&f.set, points[k], u, 0.5f, 0.5f, &ls)) {
                cr_assert(isfinite(ls.pdf) && ls.pdf > 0.0f, "point %d u %g: pdf %g", k,
                          (double)u, (double)ls.pdf);
            }
        }
    }
    /* In the bright quad's plane it gives nothing; just below it, nearly everything. */
    cr_assert_eq(light_choice_pmf(&f.set, 0, points[1]), 0.0f);
    cr_assert_gt(light_choice_pmf(&f.set, 0, points[2]), 0.999f);
    for (int e = 0; e < 2; e++) {
        cr_assert_eq(light_reach_at(&f.set.emitters[e], points[1]), 0.0f);
        float reach = light_reach_at(&f.set.emitters[e], points[2]);
        cr_assert(reach >= 0.0f && reach <= 1.0f, "%g", (double)reach);
    }
    free_fixture(&f);
}

Test(light, photons_carry_the_lights_power)
{
    /* Two quads and a sphere light, E emission (luminance = scale): selection by power makes
     * every photon carry the total luminous power, so a pass's photons sum to exactly
     * the lights' power pi A L (Lambertian emitters), whatever photons are drawn. */
    Light l[3];
    memset(l, 0, sizeof(l));
    l[0].shape.kind = SHAPE_QUAD;
    l[0].shape.corner = v3(0, 2, 0);
    l[0].shape.u = v3(1, 0, 0);
    l[0].shape.v = v3(0, 0, 2);
    l[0].scale = 3.0f;
    l[1].shape.kind = SHAPE_QUAD;
    l[1].shape.corner = v3(5, 2, 0);
    l[1].shape.u = v3(0.5f, 0, 0);
    l[1].shape.v = v3(0, 0, 0.5f);
    l[1].scale = 10.0f;
    l[2].shape.kind = SHAPE_SPHERE;
    l[2].shape.center = v3(0, 5, 0);
    l[2].shape.radius = 0.2f;
    l[2].scale = 7.0f;
    Fixture f;
    make_fixture(&f, l, 3, false);
    double power = 3.14159265358979 * (3.0 * 2.0 + 10.0 * 0.25 +
                                       7.0 * 4.0 * 3.14159265358979 * 0.04);
    cr_assert_float_eq(light_set_power(&f.set), power, 1e-6 * power);
    Rng rng = rng_seed(21, 0, 0, 0);
    const int n = 10000;
    double total = 0.0;
    int per_light[3] = {0, 0, 0};
    for (int i = 0; i < n; i++) {
        EmissionSample es;
        cr_assert(light_sample_emission(&f.set, rng_uniform(&rng), rng_uniform(&rng),
                                        rng_uniform(&rng), rng_uniform(&rng), rng_uniform(&rng),
                                        &es));
        /* Radiance (E, luminance = scale) times the power factor. */
        double y = (double)f.scene->lights[es.emitter].scale * (double)es.power_scale;
        cr_assert_float_eq(y, power, 1e-5 * power, "photon %d from light %d", i, es.emitter);
        total += y / n;
        per_light[es.emitter]++;
        /* Directions leave the emitting side. */
        cr_assert_gt(v3_dot(es.dir, es.normal), 0.0f);
    }
    cr_assert_float_eq(total, power, 1e-5 * power);
    /* Each light is chosen in proportion to its power. */
    double share0 = 3.14159265358979 * 6.0 / power;
    cr_assert_lt(fabs(per_light[0] - n * share0), 5.0 * sqrt(n * share0 * (1 - share0)));
    free_fixture(&f);
}
