/* bench: throughput of the path tracer against bare Embree on the same geometry (`make bench`).
 *
 * Not a test: it asserts nothing and its figures depend on the machine. It prints, for a scene
 * (default scenes/cornell.yaml) and each wavelength mode, camera samples per second and rays
 * per second of the renderer (per wall second and per CPU second), the raw rtcIntersect1 rate
 * of random rays on the same Embree scene measured in the same run on one thread, and the ratio
 * of the two per-CPU-second rates: the share of bare ray-casting speed the renderer keeps. */

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "datadir.h"
#include "diag.h"
#include "geometry.h"
#include "image.h"
#include "render.h"
#include "scene.h"

static int fail(const Diag *diag)
{
    fprintf(stderr, "%s\n", diag->error);
    return diag->kind == DIAG_INPUT ? 2 : 1;
}

int main(int argc, char **argv)
{
    const char *scene_path = argc > 1 ? argv[1] : "scenes/cornell.yaml";
    Diag diag;
    diag_init(&diag);
    char data_dir[4096];
    if (!datadir_find(data_dir, sizeof(data_dir), &diag)) {
        return fail(&diag);
    }
    Scene *scene = scene_load(scene_path, data_dir, &diag);
    if (!scene) {
        return fail(&diag);
    }
    RenderContext *ctx = render_context_create(data_dir, 0, &diag);
    GeomDevice *device = ctx ? geom_device_create(1, &diag) : NULL;
    Geometry *geom = device ? geom_create(device, scene, &diag) : NULL;
    if (!geom) {
        return fail(&diag);
    }
    long hits = 0;
    const long raw_rays = 4000000;
    double raw_rate = geom_bench_raw_rays(geom, raw_rays, 1, &hits);
    printf("bench: %s, %d threads\n", scene_path, render_context_threads(ctx));
    printf("raw Embree rtcIntersect1, random rays in the scene bounds, 1 thread: "
           "%.2f Mrays per CPU-second (%ld rays, %.0f%% hit)\n",
           raw_rate * 1e-6, raw_rays, 100.0 * (double)hits / (double)raw_rays);
    printf("%-16s %10s %6s %6s %13s %13s %12s %12s %8s\n", "mode", "resolution", "spp", "lanes",
           "samples/s", "samples/cpu-s", "rays/s", "rays/cpu-s", "ratio");

    struct {
        const char *mode;
        int spp;
    } runs[] = {{"tristimulus:1", 16}, {"tristimulus:5", 8}, {"spectral:400", 6}};
    int status = 0;
    for (size_t i = 0; i < sizeof(runs) / sizeof(runs[0]); i++) {
        RenderOptions opt;
        if (!render_options_init(&opt, scene, &diag)) {
            status = fail(&diag);
            break;
        }
        char why[256];
        if (!wl_mode_parse(runs[i].mode, &opt.wavelengths, why, sizeof(why))) {
            fprintf(stderr, "%s\n", why);
            status = 2;
            break;
        }
        opt.spp = runs[i].spp;
        opt.time_s = 0.0;
        opt.width = 320;
        opt.height = 240;
        Image image;
        RenderStats st;
        if (!render_image(ctx, scene, &opt, &image, &st, &diag)) {
            status = fail(&diag);
            break;
        }
        image_free(&image);
        double rays_per_cpu = (double)st.rays / st.cpu_seconds;
        printf("%-16s %6dx%-3d %6d %6d %13.0f %13.0f %12.0f %12.0f %7.1f%%\n", runs[i].mode,
               opt.width, opt.height, st.passes, st.lanes, (double)st.paths / st.seconds,
               (double)st.paths / st.cpu_seconds, (double)st.rays / st.seconds, rays_per_cpu,
               100.0 * rays_per_cpu / raw_rate);
    }
    printf("ratio = renderer rays per CPU-second / raw rtcIntersect1 rays per CPU-second "
           "(same geometry, same run)\n");
    geom_destroy(geom);
    geom_device_destroy(device);
    render_context_destroy(ctx);
    scene_destroy(scene);
    return status;
}
