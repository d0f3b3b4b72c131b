/* Analytic and statistical render tests of the path tracer (small images, under sanitizers). */
#include <criterion/criterion.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "diag.h"
#include "image.h"
#include "render.h"
#include "scene.h"
#include "render_util.h"
#include "testutil.h"

/* ---- white furnace ------------------------------------------------------------------------ */

/* Does the ray from the furnace camera through image point (px, py) hit the unit sphere at the
 * origin? Same pinhole model as camera.c: camera at (0, 0, -4 s) looking at the origin, 40 deg
 * horizontal field of view, right = forward x up = -x. */
static bool furnace_ray_hits(float px, float py, int w, int h)
{
    double t = tan(20.0 * 3.14159265358979 / 180.0);
    double sx = (2.0 * (double)px / w - 1.0) * t;
    double sy = (1.0 - 2.0 * (double)py / h) * t * h / w;
    double d[3] = {-sx, sy, 1.0};
    double len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    double o[3] = {0, 0, -4};
    double b = 0.0;
    double c = -1.0;
    for (int i = 0; i < 3; i++) {
        d[i] /= len;
        b += o[i] * d[i];
        c += o[i] * o[i];
    }
    return b * b - c > 0.0;
}

/* 1: every corner of the pixel hits the sphere, 0: none does, -1: an edge pixel. */
static int furnace_pixel_class(int x, int y, int w, int h)
{
    int hits = 0;
    for (int k = 0; k < 4; k++) {
        hits += furnace_ray_hits((float)(x + (k & 1)), (float)(y + (k >> 1)), w, h);
    }
    return hits == 4 ? 1 : (hits == 0 ? 0 : -1);
}

static const char *furnace_yaml(double s)
{
    static char text[1024];
    snprintf(text, sizeof(text),
             "camera: {location: [0, 0, %.17g], look_at: [0, 0, 0], angle: 40,"
             " resolution: [32, 24]}\n"
             "background: {emission: E, scale: 1}\n"
             "materials: {grey: {type: diffuse, reflectance: {constant: 0.5}}}\n"
             "objects: [{type: sphere, center: [0, 0, 0], radius: %.17g, material: grey}]\n",
             -4.0 * s, s);
    return text;
}

static void check_furnace(const Image *image, const char *mode, double *sphere_mean_out)
{
    double sum = 0.0;
    int count = 0;
    int background = 0;
    for (int y = 0; y < image->height; y++) {
        for (int x = 0; x < image->width; x++) {
            int cls = furnace_pixel_class(x, y, image->width, image->height);
            const float *p = ru_pixel(image, x, y);
            if (cls == 1) {
                sum += (double)p[1];
                count++;
            } else if (cls == 0) {
                /* A camera ray that misses sees the background: Y = 1 exactly for
                 * tristimulus (constant spectrum, eq. 9-11), to stratification noise for
                 * spectral:N. */
                cr_assert_float_eq(p[1], 1.0f, 0.005f, "%s background (%d,%d): Y = %g", mode, x,
                                   y, (double)p[1]);
                background++;
            }
        }
    }
    cr_assert_gt(count, 100);
    cr_assert_gt(background, 100);
    double mean = sum / count;
    /* The convex sphere sees only the background: L = albedo x 1 = 0.5. */
    cr_assert_float_eq(mean, 0.5, 0.5 * 0.005, "%s sphere mean Y = %.5f over %d pixels", mode,
                       mean, count);
    if (sphere_mean_out) {
        *sphere_mean_out = mean;
    }
}

Test(render, white_furnace, .timeout = 120)
{
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_text("furnace.yaml", furnace_yaml(1.0));
    const char *modes[2] = {"spectral:16", "tristimulus:1"};
    for (int m = 0; m < 2; m++) {
        Image image;
        ru_render(ctx, scene, modes[m], -1, 256, 7, 0, 0, &image);
        double mean;
        check_furnace(&image, modes[m], &mean);
        printf("furnace %s: sphere Y = %.5f\n", modes[m], mean);
        image_free(&image);
    }
    scene_destroy(scene);
    render_context_destroy(ctx);
}

Test(render, shipped_furnace_scene, .timeout = 120)
{
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_file("scenes/furnace.yaml");
    Image image;
    ru_render(ctx, scene, NULL, -1, 64, 1, 32, 24, &image);
    check_furnace(&image, "scenes/furnace.yaml", NULL);
    image_free(&image);
    scene_destroy(scene);
    render_context_destroy(ctx);
}

/* The furnace scaled by 1e-3 and 1e4 (camera, centre and radius) gives the same image within
 * noise: spawn offsets scale with the geometry, nothing self-intersects. */
Test(render, furnace_scale_robustness, .timeout = 120)
{
    RenderContext *ctx = ru_context(2);
    const double scales[3] = {1.0, 1e-3, 1e4};
    double means[3];
    for (int i = 0; i < 3; i++) {
        Scene *scene = ru_load_text("furnace_scaled.yaml", furnace_yaml(scales[i]));
        Image image;
        ru_render(ctx, scene, "tristimulus:1", -1, 128, 3, 0, 0, &image);
        check_furnace(&image, "scaled", &means[i]);
        image_free(&image);
        scene_destroy(scene);
    }
    /* Same seed, same random numbers: only rounding differs, so the sphere means agree far
     * tighter than the noise (0.5 %). */
    cr_assert_float_eq(means[1], means[0], 0.002, "1e-3: %.5f vs %.5f", means[1], means[0]);
    cr_assert_float_eq(means[2], means[0], 0.002, "1e4: %.5f vs %.5f", means[2], means[0]);
    render_context_destroy(ctx);
}

/* ---- interreflection: a closed diffuse sphere lit by a concentric sphere light --------------- */

/* A wall point sees the light's cone (sin theta = s = r / R) around its normal and the wall
 * everywhere else, so L_wall = a Le s^2 / (1 - a (1 - s^2)) for albedo a (radiosity balance). */
static double closed_sphere_radiance(double a, double le, double s)
{
    return a * le * s * s / (1.0 - a * (1.0 - s * s));
}

/* The mean Y over the image, and its standard error as a mean of independent pixels. */
static double mean_y(const Image *image, double *se)
{
    double sum = 0.0;
    double sum2 = 0.0;
    int n = image->width * image->height;
    for (int p = 0; p < n; p++) {
        double y = (double)image->xyz[3 * p + 1];
        sum += y;
        sum2 += y * y;
    }
    double mean = sum / n;
    *se = sqrt(fmax(sum2 / n - mean * mean, 0.0) / n);
    return mean;
}

static const char *closed_sphere_yaml(double scale)
{
    static char text[1024];
    snprintf(text, sizeof(text),
             "camera: {location: [0, 0, %.17g], look_at: [0, 0, %.17g], angle: 60,"
             " resolution: [24, 24]}\n"
             "materials: {wall: {type: diffuse, reflectance: {constant: 0.5}}}\n"
             "objects: [{type: sphere, center: [0, 0, 0], radius: %.17g, material: wall}]\n"
             "lights: [{type: sphere, center: [0, 0, 0], radius: %.17g, emission: E,"
             " scale: 1}]\n"
             "render: {max_depth: 64}\n",
             0.5 * scale, 1.0 * scale, scale, 0.25 * scale);
    return text;
}

Test(render, closed_sphere_interreflection_at_three_scales, .timeout = 180)
{
    RenderContext *ctx = ru_context(2);
    const double expected = closed_sphere_radiance(0.5, 1.0, 0.25);
    const double scales[3] = {1.0, 1e-3, 1e4};
    const char *modes[3] = {"tristimulus:1", "spectral:8", "tristimulus:1"};
    for (int i = 0; i < 3; i++) {
        Scene *scene = ru_load_text("closed_sphere.yaml", closed_sphere_yaml(scales[i]));
        Image image;
        ru_render(ctx, scene, modes[i], -1, 128, 11, 0, 0, &image);
        double se;
        double mean = mean_y(&image, &se);
        printf("closed sphere scale %g (%s): Y = %.6f (expected %.6f, pixel se %.2g)\n",
               scales[i], modes[i], mean, expected, se);
        cr_assert_float_eq(mean, expected, 0.005 * expected + 4.0 * se,
                           "scale %g: %.6f vs %.6f", scales[i], mean, expected);
        image_free(&image);
        scene_destroy(scene);
    }
    render_context_destroy(ctx);
}

/* The same closed sphere as a smooth-shaded mesh (a 96 x 48 UV sphere, area-weighted vertex
 * normals): interpolated shading normals must neither add nor lose energy over many bounces,
 * in the path tracer and in photon mapping (whose photons carry the shading normal's adjoint
 * factor), and shading flat gives the same. The mesh is inscribed in the sphere, which moves
 * the closed form by under 0.1 %. */
static const char *closed_mesh_yaml(const char *integrator, const char *shading)
{
    static char text[1024];
    snprintf(text, sizeof(text),
             "camera: {location: [0, 0, 0.5], look_at: [0, 0, 1], angle: 60,"
             " resolution: [24, 24]}\n"
             "materials: {wall: {type: diffuse, reflectance: {constant: 0.5}}}\n"
             "objects: [{type: mesh, file: uv_sphere_closed.ply, shading: %s,"
             " material: wall}]\n"
             "lights: [{type: sphere, center: [0, 0, 0], radius: 0.25, emission: E,"
             " scale: 1}]\n"
             "render: {integrator: %s, max_depth: 64, passes: 48, photons: 20000}\n",
             shading, integrator);
    return text;
}

Test(render, smooth_mesh_closed_sphere_conserves_energy, .timeout = 240)
{
    char path[512];
    tu_tmp_path(path, sizeof(path), "uv_sphere_closed.ply");
    cr_assert(tu_write_uv_sphere(path, 96, 48), "cannot write %s", path);
    RenderContext *ctx = ru_context(2);
    const double expected = closed_sphere_radiance(0.5, 1.0, 0.25);
    const char *integrators[2] = {"pt", "ppm"};
    const char *shadings[2] = {"smooth", "flat"};
    for (int i = 0; i < 2; i++) {
        for (int s = 0; s < 2; s++) {
            Scene *scene = ru_load_text("closed_mesh.yaml",
                                        closed_mesh_yaml(integrators[i], shadings[s]));
            Diag diag;
            diag_init(&diag);
            RenderOptions opt;
            ru_options(scene, &opt);
            opt.spp = 128;
            opt.seed = 11;
            Image image;
            RenderStats stats;
            cr_assert(render_image(ctx, scene, &opt, NULL, &image, &stats, &diag), "%s",
                      diag.error);
            cr_assert_eq(stats.counters.nonfinite, 0);
            double se;
            double mean = mean_y(&image, &se);
            printf("closed mesh sphere, %s, %s: Y = %.6f (expected %.6f, pixel se %.2g)\n",
                   integrators[i], shadings[s], mean, expected, se);
            cr_assert_float_eq(mean, expected, 0.01 * expected + 4.0 * se,
                               "%s %s: %.6f vs %.6f", integrators[i], shadings[s], mean,
                               expected);
            image_free(&image);
            scene_destroy(scene);
        }
    }
    render_context_destroy(ctx);
}

/* ---- a uniform emitter seen directly --------------------------------------------------------- */

Test(render, uniform_emitter_has_its_luminance_and_d65_chromaticity, .timeout = 60)
{
    RenderContext *ctx = ru_context(2);
    /* A D65 quad light, scale 3, filling the view and facing the camera (u x v = -z). */
    Scene *scene = ru_load_text("emitter.yaml",
                             "camera: {location: [0, 0, -1], look_at: [0, 0, 0], angle: 30,"
                             " resolution: [16, 16]}\n"
                             "lights: [{type: quad, corner: [-5, -5, 0], u: [0, 10, 0],"
                             " v: [10, 0, 0], emission: D65, scale: 3}]\n");
    const char *modes[3] = {"tristimulus:1", "tristimulus:5", "spectral:16"};
    for (int m = 0; m < 3; m++) {
        Image image;
        ru_render(ctx, scene, modes[m], -1, 256, 5, 0, 0, &image);
        double mean[3] = {0, 0, 0};
        int n = image.width * image.height;
        for (int p = 0; p < n; p++) {
            for (int c = 0; c < 3; c++) {
                mean[c] += (double)image.xyz[3 * p + c] / n;
            }
        }
        /* Y = scale; X/Y and Z/Y of D65 (exact continuous integrals: 0.950420, 1.088583). */
        cr_assert_float_eq(mean[1], 3.0, 3.0 * 0.003, "%s Y %.5f", modes[m], mean[1]);
        cr_assert_float_eq(mean[0] / mean[1], 0.950420, 0.004, "%s x %.5f", modes[m],
                           mean[0] / mean[1]);
        cr_assert_float_eq(mean[2] / mean[1], 1.088583, 0.006, "%s z %.5f", modes[m],
                           mean[2] / mean[1]);
        image_free(&image);
    }
    scene_destroy(scene);
    /* Seen from behind, the one-sided quad is black. */
    scene = ru_load_text("emitter_back.yaml",
                      "camera: {location: [0, 0, 1], look_at: [0, 0, 0], angle: 30,"
                      " resolution: [8, 8]}\n"
                      "lights: [{type: quad, corner: [-5, -5, 0], u: [0, 10, 0],"
                      " v: [10, 0, 0], emission: D65, scale: 3}]\n");
    Image image;
    ru_render(ctx, scene, "tristimulus:1", -1, 4, 5, 0, 0, &image);
    for (int p = 0; p < 3 * image.width * image.height; p++) {
        cr_assert_eq(image.xyz[p], 0.0f);
    }
    image_free(&image);
    scene_destroy(scene);
    render_context_destroy(ctx);
}

/* ---- determinism ------------------------------------------------------------------------------ */

Test(render, bit_identical_for_any_thread_count, .timeout = 120)
{
    Scene *scene = ru_load_file("scenes/cornell.yaml");
    Image images[3];
    const int threads[3] = {1, 2, 3};
    for (int i = 0; i < 3; i++) {
        RenderContext *ctx = ru_context(threads[i]);
        ru_render(ctx, scene, "tristimulus:1", -1, 4, 42, 40, 30, &images[i]);
        render_context_destroy(ctx);
    }
    size_t bytes = 3 * sizeof(float) * 40 * 30;
    cr_assert_eq(memcmp(images[0].xyz, images[1].xyz, bytes), 0, "1 vs 2 threads differ");
    cr_assert_eq(memcmp(images[0].xyz, images[2].xyz, bytes), 0, "1 vs 3 threads differ");
    /* A different seed gives a different image (the test above could not pass vacuously). */
    RenderContext *ctx = ru_context(2);
    Image other;
    ru_render(ctx, scene, "tristimulus:1", -1, 4, 43, 40, 30, &other);
    cr_assert_neq(memcmp(images[0].xyz, other.xyz, bytes), 0);
    image_free(&other);
    render_context_destroy(ctx);
    for (int i = 0; i < 3; i++) {
        image_free(&images[i]);
    }
    scene_destroy(scene);
}

/* ---- unbiasedness of the paper's estimator against spectral:400 --------------------------------- */

Test(render, tristimulus_matches_spectral400_on_cornell, .timeout = 600)
{
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_file("scenes/cornell.yaml");
    static RuBlocks ref, t1, t5;
    ru_blocks(ctx, scene, "spectral:400", WL_SEQ_RANDOM, 4, 32, 1000, 32, 24, &ref);
    ru_blocks(ctx, scene, "tristimulus:1", WL_SEQ_RANDOM, 8, 32, 2000, 32, 24, &t1);
    ru_blocks(ctx, scene, "tristimulus:5", WL_SEQ_RANDOM, 4, 32, 3000, 32, 24, &t5);
    ru_assert_blocks_agree(&t1, &ref, 4.0, "tristimulus:1 vs spectral:400");
    ru_assert_blocks_agree(&t5, &ref, 4.0, "tristimulus:5 vs spectral:400");
    scene_destroy(scene);
    render_context_destroy(ctx);
}
