/* Every shipped scene renders with both integrators in every wavelength mode (tiny images):
 * finite, not black, nothing dropped. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdio.h>

#include "diag.h"
#include "render_util.h"

static const char *const MODES[] = {"rgb", "xyz", "spectral:16", "spectral:400",
                                    "tristimulus:1", "tristimulus:5", "tristimulus-mis:1",
                                    "hero:4"};

static void render_all_modes(const char *path, IntegratorKind integrator)
{
    RenderContext *ctx = ru_context(2);
    Scene *scene = ru_load_file(path);
    for (size_t m = 0; m < sizeof(MODES) / sizeof(MODES[0]); m++) {
        Diag diag;
        diag_init(&diag);
        RenderOptions opt;
        ru_options(scene, &opt);
        char why[256];
        cr_assert(wl_mode_parse(MODES[m], &opt.wavelengths, why, sizeof(why)));
        opt.integrator = integrator;
        opt.width = 32;
        opt.height = 24;
        opt.spp = 2;
        opt.passes = 2;
        opt.photons = 4000;
        opt.time_s = 0.0;
        Image image;
        RenderStats stats;
        cr_assert(render_image(ctx, scene, &opt, NULL, &image, &stats, &diag), "%s %s: %s", path,
                  MODES[m], diag.error);
        cr_assert_eq(stats.counters.nonfinite, 0, "%s %s", path, MODES[m]);
        double sum = 0.0;
        for (int i = 0; i < 3 * 32 * 24; i++) {
            cr_assert(isfinite(image.xyz[i]), "%s %s", path, MODES[m]);
            sum += (double)image.xyz[i];
        }
        cr_assert_gt(sum, 0.0, "%s %s rendered black", path, MODES[m]);
        image_free(&image);
    }
    scene_destroy(scene);
    render_context_destroy(ctx);
}

Test(scenes, cornell_pt, .timeout = 300)
{
    render_all_modes("scenes/cornell.yaml", INTEGRATOR_PT);
}

Test(scenes, cornell_ppm, .timeout = 300)
{
    render_all_modes("scenes/cornell.yaml", INTEGRATOR_PPM);
}

Test(scenes, dispersion_pt, .timeout = 300)
{
    render_all_modes("scenes/dispersion.yaml", INTEGRATOR_PT);
}

Test(scenes, dispersion_ppm, .timeout = 300)
{
    render_all_modes("scenes/dispersion.yaml", INTEGRATOR_PPM);
}

Test(scenes, thinfilm_pt, .timeout = 300)
{
    render_all_modes("scenes/thinfilm.yaml", INTEGRATOR_PT);
}

Test(scenes, thinfilm_ppm, .timeout = 300)
{
    render_all_modes("scenes/thinfilm.yaml", INTEGRATOR_PPM);
}

Test(scenes, furnace_pt, .timeout = 300)
{
    render_all_modes("scenes/furnace.yaml", INTEGRATOR_PT);
}

Test(scenes, furnace_ppm, .timeout = 300)
{
    render_all_modes("scenes/furnace.yaml", INTEGRATOR_PPM);
}

