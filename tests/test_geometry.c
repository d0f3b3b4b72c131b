/* Ray queries on Embree: hit positions and normals, shading normals of smooth meshes, and
 * robustness of spawned rays against self-intersection at scene scales 1e-3, 1 and 1e4. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "camera.h"
#include "diag.h"
#include "geometry.h"
#include "rng.h"
#include "sampling.h"
#include "scene.h"
#include "testutil.h"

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
    /* Two triangles for the quad, one sphere, twelve triangles for the box. */
    cr_assert_eq(geom_primitive_count(g), 15);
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

/* ---- shading normals ------------------------------------------------------------------------ */

#define TEST_PI 3.14159265358979323846

/* Load `path` through mesh_load with `xform` and add it as object 0; `flat` drops the normals
 * as `shading: flat` does. */
static void add_mesh_file(Scene *scene, const char *path, const Xform *xform, bool flat)
{
    Diag diag;
    diag_init(&diag);
    SrcLoc loc = {"test.yaml", 1, 1};
    Mesh mesh = {0};
    cr_assert(mesh_load(path, &loc, xform, &scene->arena, &mesh, &diag), "%s", diag.error);
    if (flat) {
        mesh.normals = NULL;
    }
    Object o = {0};
    o.shape.kind = SHAPE_MESH;
    o.shape.mesh = scene_add_mesh(scene, &mesh, &diag);
    cr_assert_geq(o.shape.mesh, 0);
    cr_assert_geq(scene_add_object(scene, &o, &diag), 0);
}

static float angle_deg(Vec3 a, Vec3 b)
{
    float c = v3_dot(a, b) / (v3_length(a) * v3_length(b));
    return (float)(acos((double)fmaxf(-1.0f, fminf(1.0f, c))) * 180.0 / TEST_PI);
}

/* The area-weighted vertex normals of a fine UV sphere, interpolated, are the analytic normal
 * far closer than its faces are: O(h^2) against O(h). */
Test(geometry, smooth_sphere_mesh_normals_match_the_sphere)
{
    char path[512];
    tu_tmp_path(path, sizeof(path), "uv_sphere.ply");
    cr_assert(tu_write_uv_sphere(path, 96, 48), "cannot write %s", path);
    Scene *scene = new_scene();
    Xform id = xform_identity();
    add_mesh_file(scene, path, &id, false);
    Geometry *g = build(scene);
    Rng rng = rng_seed(11, 0, 0, 0);
    float worst_ns = 0.0f;
    float worst_ng = 0.0f;
    double mean_ns = 0.0;
    double mean_ng = 0.0;
    for (int k = 0; k < 4000; k++) {
        Vec3 dir = smp_uniform_sphere(rng_uniform(&rng), rng_uniform(&rng));
        Vec3 origin = v3_scale(dir, -3.0f);
        Vec3 jitter = v3_scale(smp_uniform_sphere(rng_uniform(&rng), rng_uniform(&rng)), 0.3f);
        Hit hit;
        cr_assert(geom_intersect(g, origin, v3_sub(jitter, origin), INFINITY, &hit));
        Vec3 analytic = v3_normalize(hit.p);
        cr_assert(v3_is_finite(hit.ns));
        cr_assert_float_eq(v3_length(hit.ns), 1.0f, 1e-5f);
        cr_assert_geq(v3_dot(hit.ns, hit.ng), 0.0f);
        worst_ns = fmaxf(worst_ns, angle_deg(hit.ns, analytic));
        worst_ng = fmaxf(worst_ng, angle_deg(hit.ng, analytic));
        mean_ns += (double)angle_deg(hit.ns, analytic) / 4000.0;
        mean_ng += (double)angle_deg(hit.ng, analytic) / 4000.0;
    }
    printf("uv sphere 96x48: angle to the analytic normal, mean %.4f and worst %.4f deg "
           "shading, mean %.3f and worst %.3f deg face\n", mean_ns, (double)worst_ns, mean_ng,
           (double)worst_ng);
    /* Measured: mean 0.047, worst 0.60 deg (by the poles' long thin triangles); the faces
     * mean 1.28, worst 2.62 deg. */
    cr_assert_lt(worst_ns, 1.0f, "shading normal %.4f deg off", (double)worst_ns);
    cr_assert_lt(mean_ns, 0.1 * mean_ng, "shading %.4f vs faces %.4f deg", mean_ns, mean_ng);
    geom_destroy(g);

    /* shading: flat keeps the face normal. */
    Scene *flat = new_scene();
    add_mesh_file(flat, path, &id, true);
    g = build(flat);
    Hit hit;
    cr_assert(geom_intersect(g, v3(0.1f, 0.2f, -3.0f), v3(0, 0, 1), INFINITY, &hit));
    cr_assert(hit.ns.x == hit.ng.x && hit.ns.y == hit.ng.y && hit.ns.z == hit.ng.z);
    geom_destroy(g);
    scene_destroy(flat);
    scene_destroy(scene);
}

/* A planar mesh keeps its face normal; a file's normals are used, transformed by the inverse
 * transpose (here of a non-uniform scale). */
Test(geometry, planar_mesh_and_file_normals)
{
    char path[512];
    tu_tmp_path(path, sizeof(path), "plane_grid.obj");
    cr_assert(tu_write_file(path, "v 0 0 0\nv 1 0 0\nv 2 0.0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\n"
                                  "f 1 2 5\nf 1 5 4\nf 2 3 6\nf 2 6 5\n"));
    Scene *scene = new_scene();
    Xform id = xform_identity();
    add_mesh_file(scene, path, &id, false);
    Geometry *g = build(scene);
    Rng rng = rng_seed(5, 0, 0, 0);
    for (int k = 0; k < 200; k++) {
        Vec3 target = v3(2.0f * rng_uniform(&rng), rng_uniform(&rng), 0.0f);
        Hit hit;
        cr_assert(geom_intersect(g, v3(1, 0.5f, 2), v3_sub(target, v3(1, 0.5f, 2)), INFINITY,
                                 &hit));
        cr_assert_float_eq(hit.ng.z, 1.0f, 1e-6f);
        cr_assert_float_eq(hit.ns.z, 1.0f, 1e-6f, "ns (%g %g %g)", (double)hit.ns.x,
                           (double)hit.ns.y, (double)hit.ns.z);
    }
    geom_destroy(g);
    scene_destroy(scene);

    tu_tmp_path(path, sizeof(path), "tilted_normals.obj");
    cr_assert(tu_write_file(path, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0.6 0 0.8\n"
                                  "f 1//1 2//1 3//1\nf 1//1 3//1 4//1\n"));
    scene = new_scene();
    Xform stretch = xform_scale(v3(2, 1, 1));
    add_mesh_file(scene, path, &stretch, false);
    g = build(scene);
    Hit hit;
    cr_assert(geom_intersect(g, v3(0.7f, 0.4f, 1), v3(0, 0, -1), INFINITY, &hit));
    /* cof(diag(2, 1, 1)) = diag(1, 2, 2): (0.6, 0, 1.6) / |.|. */
    Vec3 expect = v3_normalize(v3(0.6f, 0.0f, 1.6f));
    cr_assert_lt(angle_deg(hit.ns, expect), 1e-3f, "ns (%g %g %g)", (double)hit.ns.x,
                 (double)hit.ns.y, (double)hit.ns.z);
    geom_destroy(g);
    scene_destroy(scene);
}

/* Vertex normals that are zero or cancel give the face normal, never NaN, and a shading normal
 * is never on the other side of the face. */
Test(geometry, degenerate_vertex_normals_fall_back_to_the_face)
{
    static float positions[3 * 3 + 1] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0};
    static uint32_t indices[3] = {0, 1, 2};
    static float zero[9] = {0};
    static float opposed[9] = {0, 0, 1, 0, 0, -1, 0, 0, -1};
    const float *sets[2] = {zero, opposed};
    for (int s = 0; s < 2; s++) {
        Scene *scene = new_scene();
        Diag diag;
        diag_init(&diag);
        Mesh mesh = {"memory", 3, 1, positions, indices, (float *)sets[s]};
        Object o = {0};
        o.shape.kind = SHAPE_MESH;
        o.shape.mesh = scene_add_mesh(scene, &mesh, &diag);
        cr_assert_geq(scene_add_object(scene, &o, &diag), 0);
        Geometry *g = build(scene);
        Rng rng = rng_seed(3, (uint64_t)s, 0, 0);
        for (int k = 0; k < 500; k++) {
            float u = rng_uniform(&rng);
            float v = rng_uniform(&rng) * (1.0f - u);
            Hit hit;
            cr_assert(geom_intersect(g, v3(u, v, 1), v3(0, 0, -1), INFINITY, &hit));
            cr_assert(v3_is_finite(hit.ns));
            cr_assert_float_eq(v3_length(hit.ns), 1.0f, 1e-5f);
            cr_assert_geq(v3_dot(hit.ns, hit.ng), 0.0f);
            if (s == 0) {
                cr_assert(hit.ns.x == hit.ng.x && hit.ns.y == hit.ng.y && hit.ns.z == hit.ng.z);
            }
        }
        geom_destroy(g);
        scene_destroy(scene);
    }
}

/* cam_pixel_of inverts cam_direction: every point of every pixel's square maps back to that
 * pixel, with the cosine to the view direction; behind the camera and outside the image is no
 * pixel. */
Test(camera, pixel_of_inverts_direction)
{
    SceneCamera sc = {v3(0.3f, 1.2f, -1.6f), v3(0.0f, 0.0f, 0.1f), v3(0.0f, 1.0f, 0.0f), 50.0f,
                      {0}};
    Camera cam = cam_create(&sc, 32, 24);
    const float offsets[3] = {0.01f, 0.5f, 0.99f};
    for (int y = 0; y < 24; y++) {
        for (int x = 0; x < 32; x++) {
            for (int k = 0; k < 9; k++) {
                Vec3 d = cam_direction(&cam, (float)x + offsets[k % 3], (float)y + offsets[k / 3]);
                int px = -1;
                int py = -1;
                float cos_view = 0.0f;
                cr_assert(cam_pixel_of(&cam, d, &px, &py, &cos_view));
                cr_assert_eq(px, x);
                cr_assert_eq(py, y);
                cr_assert_float_eq(cos_view, v3_dot(d, cam.forward), 1e-6f);
            }
        }
    }
    int px;
    int py;
    float cos_view;
    cr_assert_not(cam_pixel_of(&cam, v3_neg(cam.forward), &px, &py, &cos_view));
    cr_assert_not(cam_pixel_of(&cam, cam.right, &px, &py, &cos_view));
    /* The pixels tile the image plane at distance 1. */
    cr_assert_float_eq(cam_pixel_area(&cam) * 32.0f * 24.0f,
                       4.0f * cam.tan_half_x * cam.tan_half_y, 1e-6f);
}
