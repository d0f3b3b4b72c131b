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
    Light l[2];
    memset(l, 0, sizeof(l));
    for (int i = 0; i < 2; i++) {
        l[i].shape.kind = SHAPE_QUAD;
        l[i].shape.corner = v3((float)(3 * i), 5, 0);
        l[i].shape.u = v3(1, 0, 0);
        l[i].shape.v = v3(0, 0, 1);
    }
    l[0].scale = 1.0f;
    l[1].scale = 3.0f;
    Fixture f;
    make_fixture(&f, l, 2, true);
    /* Power = pi A scale Y: the second light is chosen three times as often as the first. */
    float p0 = discrete_pmf(&f.set.select, 0);
    float p1 = discrete_pmf(&f.set.select, 1);
    cr_assert_float_eq(p1 / p0, 3.0f, 1e-5f);
    cr_assert(f.set.has_background);
    float pb = discrete_pmf(&f.set.select, 2);
    cr_assert_float_eq(p0 + p1 + pb, 1.0f, 1e-6f);
    cr_assert_float_eq(light_background_pdf(&f.set), pb / (4.0f * 3.14159265f), 1e-6f);
    /* Irradiance from a uniform background of radiance 1 on a surface is pi (plus the
     * quads, below the horizon here: facing down at y = -1 they are behind the surface). */
    double mean, se;
    estimate_irradiance(&f, v3(0, 10, 0), v3(0, 1, 0), 200000, &mean, &se);
    cr_assert_float_eq(mean, 3.141592653589793, 4.0 * se, "%.5f (se %.2g)", mean, se);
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
