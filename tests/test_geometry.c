/* Ray queries on Embree: hit positions and normals, and robustness of spawned rays against
 * self-intersection at scene scales 1e-3, 1 and 1e4. */
#include <criterion/criterion.h>
#include <math.h>

#include "diag.h"
#include "geometry.h"
#include "rng.h"
#include "sampling.h"
#include "scene.h"

static GeomDevice *device;

static void setup(void)
{
    Diag diag;
    diag_init(&diag);
    device = geom_device_create(1, &diag);
    cr_assert_not_null(device, "%s", diag.error);
}

static void teardown(void)
{
    geom_device_destroy(device);
}

static void add_sphere(Scene *scene, Vec3 c, float r)
{
    Diag diag;
    diag_init(&diag);
    Object o = {0};
    o.shape.kind = SHAPE_SPHERE;
    o.shape.center = c;
    o.shape.radius = r;
    cr_assert_geq(scene_add_object(scene, &o, &diag), 0);
}

static void add_quad(Scene *scene, Vec3 corner, Vec3 u, Vec3 v)
{
    Diag diag;
    diag_init(&diag);
    Object o = {0};
    o.shape.kind = SHAPE_QUAD;
    o.shape.corner = corner;
    o.shape.u = u;
    o.shape.v = v;
    cr_assert_geq(scene_add_object(scene, &o, &diag), 0);
}

static void add_box(Scene *scene, Vec3 lo, Vec3 hi)
{
    Diag diag;
    diag_init(&diag);
    Object o = {0};
    o.shape.kind = SHAPE_BOX;
    o.shape.box_min = lo;
    o.shape.box_max = hi;
    cr_assert_geq(scene_add_object(scene, &o, &diag), 0);
}

static Geometry *build(const Scene *scene)
{
    Diag diag;
    diag_init(&diag);
    Geometry *g = geom_create(device, scene, &diag);
    cr_assert_not_null(g, "%s", diag.error);
    return g;
}

static Scene *new_scene(void)
{
    Diag diag;
    diag_init(&diag);
    Scene *s = scene_create(&diag);
    cr_assert_not_null(s);
    return s;
}

TestSuite(geometry, .init = setup, .fini = teardown);

Test(geometry, hits_and_normals)
{
    Scene *scene = new_scene();
    add_quad(scene, v3(-1, -1, 2), v3(2, 0, 0), v3(0, 2, 0));     /* u x v = +z */
    add_sphere(scene, v3(0, 0, 10), 1.0f);
    add_box(scene, v3(-1, -1, 20), v3(1, 1, 22));
    Geometry *g = build(scene);
    Hit hit;
    /* Direction of length 2: t is in units of |dir|. */
    cr_assert(geom_intersect(g, v3(0.25f, 0.5f, 0), v3(0, 0, 2), INFINITY, &hit));
    cr_assert_eq(hit.object, 0);
    cr_assert_eq(hit.light, -1);
    cr_assert_float_eq(hit.t, 1.0f, 1e-6f);
    cr_assert_float_eq(hit.p.x, 0.25f, 1e-6f);
    cr_assert_float_eq(hit.p.y, 0.5f, 1e-6f);
    cr_assert_float_eq(hit.p.z, 2.0f, 1e-6f);
    cr_assert_float_eq(hit.ng.z, 1.0f, 1e-6f);
    /* Behind the quad: the sphere, hit from outside at z = 9, outward normal -z. */
    cr_assert(geom_intersect(g, v3(0, 0, 5), v3(0, 0, 1), INFINITY, &hit));
    cr_assert_eq(hit.object, 1);
    cr_assert_float_eq(hit.t, 4.0f, 1e-5f);
    cr_assert_float_eq(hit.ng.z, -1.0f, 1e-6f);
    /* From inside the sphere: the exit point, normal still outward (+z). */
    cr_assert(geom_intersect(g, v3(0, 0, 10), v3(0, 0, 1), INFINITY, &hit));
    cr_assert_float_eq(hit.p.z, 11.0f, 1e-5f);
    cr_assert_float_eq(hit.ng.z, 1.0f, 1e-6f);
    /* Box faces point outward, seen from inside too. */
    cr_assert(geom_intersect(g, v3(0, 0, 21), v3(1, 0, 0), INFINITY, &hit));
    cr_assert_eq(hit.object, 2);
    cr_assert_float_eq(hit.p.x, 1.0f, 1e-6f);
    cr_assert_float_eq(hit.ng.x, 1.0f, 1e-6f);
    cr_assert(geom_intersect(g, v3(0, 0, 21), v3(0, -1, 0), INFINITY, &hit));
    cr_assert_float_eq(hit.ng.y, -1.0f, 1e-6f);
    cr_assert(geom_intersect(g, v3(0, 0, 30), v3(0, 0, -1), INFINITY, &hit));
    cr_assert_float_eq(hit.p.z, 22.0f, 1e-5f);
    cr_assert_float_eq(hit.ng.z, 1.0f, 1e-6f);
    /* Misses and t_max. */
    cr_assert(!geom_intersect(g, v3(5, 5, 0), v3(0, 0, 1), INFINITY, &hit));
    cr_assert(!geom_intersect(g, v3(0, 0, 0), v3(0, 0, 1), 1.5f, &hit));
    cr_assert(geom_occluded(g, v3(0, 0, 0), v3(0, 0, 1), 2.5f));
    cr_assert(!geom_occluded(g, v3(0, 0, 0), v3(0, 0, 1), 1.5f));
    geom_destroy(g);
    scene_destroy(scene);
}

/* From points on each surface, rays spawned outward must never hit that surface again, and
 * rays spawned into a closed sphere must reach its far side (not stop at t ~ 0). */
static void check_spawn_robustness(float scale, Vec3 offset)
{
    Scene *scene = new_scene();
    Vec3 c = v3_add(offset, v3(0, 0, 0));
    add_sphere(scene, c, 1.0f * scale);
    add_quad(scene, v3_add(offset, v3(-3 * scale, -2 * scale, -3 * scale)), v3(6 * scale, 0, 0),
             v3(0, 0, 6 * scale));                                 /* floor at y = -2, normal -y */
    Geometry *g = build(scene);
    Rng rng = rng_seed(99, (uint64_t)(scale * 1000), 0, 0);
    int self_hits = 0;
    int short_inner = 0;
    const int n = 20000;
    for (int i = 0; i < n; i++) {
        /* Sphere: hit it from a random outside point toward a random surface point. */
        Vec3 target = v3_madd(c, smp_uniform_sphere(rng_uniform(&rng), rng_uniform(&rng)),
                              scale);
        Vec3 from = v3_madd(c, smp_uniform_sphere(rng_uniform(&rng), rng_uniform(&rng)),
                            3.0f * scale);
        Hit hit;
        if (!geom_intersect(g, from, v3_sub(target, from), INFINITY, &hit) || hit.object != 0) {
            continue;
        }
        Vec3 out = smp_uniform_sphere(rng_uniform(&rng), rng_uniform(&rng));
        if (v3_dot(out, hit.ng) < 0.0f) {
            out = v3_neg(out);
        }
        Hit again;
        if (geom_intersect(g, geom_spawn(&hit, out), out, INFINITY, &again) &&
            again.object == 0) {
            self_hits++;
        }
        Vec3 in = v3_neg(out);
        if (geom_intersect(g, geom_spawn(&hit, in), in, INFINITY, &again)) {
            /* A chord of the sphere: length 2 r cos(angle to the normal). */
            float chord = 2.0f * scale * -v3_dot(in, hit.ng);
            if (again.object != 0 || again.t < 0.5f * chord) {
                short_inner++;
            }
        } else {
            short_inner++;
        }
        /* Floor: spawn upward from a hit point on it; nothing above but the sphere. */
        Vec3 down_from = v3_add(offset, v3((rng_uniform(&rng) - 0.5f) * 5 * scale, 0,
                                           (rng_uniform(&rng) - 0.5f) * 5 * scale));
        down_from = v3_add(down_from, v3(0, -1.5f * scale, 0));
        if (geom_intersect(g, down_from, v3(0.1f, -1, 0.2f), INFINITY, &hit) && hit.object == 1) {
            Vec3 up = smp_uniform_sphere(rng_uniform(&rng), rng_uniform(&rng));
            if (up.y < 0.0f) {
                up.y = -up.y;
            }
            if (geom_intersect(g, geom_spawn(&hit, up), up, INFINITY, &again) &&
                again.object == 1) {
                self_hits++;
            }
            if (geom_occluded(g, geom_spawn(&hit, up), up, 0.001f * scale)) {
                self_hits++;
            }
        }
    }
    cr_assert_eq(self_hits, 0, "scale %g: %d self-intersections", (double)scale, self_hits);
    cr_assert_eq(short_inner, 0, "scale %g: %d inward rays stopped early", (double)scale,
                 short_inner);
    geom_destroy(g);
    scene_destroy(scene);
}

Test(geometry, spawned_rays_never_self_intersect)
{
    check_spawn_robustness(1.0f, v3(0, 0, 0));
    check_spawn_robustness(1e-3f, v3(0, 0, 0));
    check_spawn_robustness(1e4f, v3(0, 0, 0));
    /* Far from the origin the coordinates' magnitude sets the rounding, not the size. */
    check_spawn_robustness(1.0f, v3(3000, -2000, 1000));
    check_spawn_robustness(1e-3f, v3(2, 3, -1));
}

Test(geometry, raw_ray_benchmark_counts_hits)
{
    Scene *scene = new_scene();
    add_box(scene, v3(-1, -1, -1), v3(1, 1, 1));
    Geometry *g = build(scene);
    long hits = 0;
    double rate = geom_bench_raw_rays(g, 10000, 1, &hits);
    /* Every origin lies inside the closed box, so every ray hits. */
    cr_assert_eq(hits, 10000);
    cr_assert_gt(rate, 0.0);
    geom_destroy(g);
    scene_destroy(scene);
}
