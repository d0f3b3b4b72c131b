#include "render_setup.h"

#include <stdlib.h>
#include <string.h>

#include "camera.h"
#include "color.h"
#include "diag.h"
#include "geometry.h"
#include "image.h"
#include "integrator.h"
#include "parallel.h"
#include "scene.h"

/* Into `out`; on failure out->block may be set (render_setup_free releases it). */
static bool prepare_curves(PreparedCurves *out, const Scene *scene, const Color *color,
                           const RenderOptions *options, const WavelengthMode *mode, Diag *diag)
{
    float lo = options->range_lo;
    float hi = options->range_hi;
    bool channels = wl_mode_is_channels(mode);
    size_t n = (size_t)scene->spectrum_count;
    /* Array 0 is the plain (per-wavelength) curves; channel modes add one converted array for
     * each of ROLE_EMISSION and ROLE_REFLECTANCE. */
    size_t arrays = channels ? 3 : 1;
    size_t curve_bytes = arrays * (n + 1) * sizeof(Curve);
    out->block = calloc(1, curve_bytes + n * SPEC_GRID_COUNT * sizeof(float));
    if (!out->block) {
        return diag_runtime(diag, NULL, "out of memory");
    }
    Curve *curves = out->block;
    float *grids = (float *)(void *)((unsigned char *)out->block + curve_bytes);
    out->plain = curves;
    for (size_t i = 0; i < n; i++) {
        const SceneSpectrum *s = &scene->spectra[i];
        curves[i] = s->curve;
        if (s->normalize_luminance) {
            double y = color_luminance(color, &s->curve, lo, hi);
            if (!(y > 0.0)) {
                return diag_input(diag, &s->loc,
                                  "spectrum '%s' has no luminance over %g-%g nm and cannot be "
                                  "normalised", s->name ? s->name : "(inline)", (double)lo,
                                  (double)hi);
            }
            curves[i].scale = (float)((double)s->curve.scale / y);
        }
        float *grid = grids + i * SPEC_GRID_COUNT;
        curves[i].grid = curve_tabulate(&curves[i], grid) ? grid : NULL;
    }
    for (int role = 0; role < ROLE_COUNT; role++) {
        out->set.by_role[role] = curves;
    }
    if (channels) {
        const SpectrumRole converted_roles[2] = {ROLE_EMISSION, ROLE_REFLECTANCE};
        for (int r = 0; r < 2; r++) {
            SpectrumRole role = converted_roles[r];
            Curve *converted = curves + (size_t)(r + 1) * (n + 1);
            for (size_t i = 0; i < n; i++) {
                converted[i] = curves[i];
                converted[i].has_channels =
                    spec_curve_channels(color, &curves[i], role, mode->kind, lo,
                                        hi, converted[i].channel);
            }
            out->set.by_role[role] = converted;
        }
    }
    return true;
}

bool render_setup_init(RenderSetup *setup, const Color *color, GeomDevice *device, ParPool *pool,
                       const Scene *scene, const RenderOptions *options,
                       const WavelengthMode *mode, Diag *diag)
{
    memset(setup, 0, sizeof(*setup));
    setup->color = color;
    setup->pool = pool;
    bool ok = prepare_curves(&setup->curves, scene, color, options, mode, diag);
    if (ok) {
        setup->geom = geom_create(device, scene, diag);
        ok = setup->geom != NULL;
    }
    if (ok) {
        ok = setup->lights_ready = light_set_init(&setup->lights, scene, setup->curves.plain,
                                                  color, options->range_lo, options->range_hi,
                                                  diag);
    }
    if (!ok) {
        render_setup_free(setup);
    }
    return ok;
}

void render_setup_free(RenderSetup *setup)
{
    if (setup->lights_ready) {
        light_set_free(&setup->lights);
    }
    geom_destroy(setup->geom);
    free(setup->curves.block);
    memset(setup, 0, sizeof(*setup));
}

void render_setup_sampler(const RenderSetup *setup, const WavelengthMode *mode,
                          const RenderOptions *options, WavelengthSampler *sampler)
{
    char why[256];
    bool ok = wl_sampler_init(sampler, mode, options->sequence, options->range_lo,
                              options->range_hi, setup->color, why, sizeof(why));
    ASSERT(ok);
    (void)ok;
}

bool render_setup_run(const RenderSetup *setup, const Scene *scene, const RenderOptions *options,
                      const RenderRun *run, Image *image, RenderStats *stats, Diag *diag)
{
    static const RenderHooks no_hooks;
    memset(stats, 0, sizeof(*stats));
    memset(image, 0, sizeof(*image));
    RenderJob job;
    memset(&job, 0, sizeof(job));
    job.scene = scene;
    job.options = options;
    job.requested = run->requested ? run->requested : options;
    job.color = setup->color;
    job.pool = setup->pool;
    job.wavelengths_auto = run->wavelengths_auto;
    job.hooks = run->hooks ? run->hooks : &no_hooks;
    job.sampler = *run->sampler;
    job.camera = cam_create(&scene->camera, options->width, options->height);
    job.lattice = pixel_lattice(options->width, options->height, run->pixel_step);
    int width = job.lattice.columns;
    int height = job.lattice.rows;
    job.curves = setup->curves.set;
    job.geom = setup->geom;
    job.lights = setup->lights;
    /* The output image is allocated first, so a render that could not hand its result over
     * fails before it starts, not after it has run. */
    bool ok = image_init(image, width, height, diag);
    if (ok && par_cancelled(setup->pool)) {
        /* Stopped before it began (a pilot's later candidates): no pass, a zero image. */
        stats->stopped = true;
    } else if (ok) {
        stats->threads = par_thread_count(setup->pool);
        stats->lanes = job.sampler.lane_count;
        stats->primitives = geom_primitive_count(setup->geom);
        ok = integrator_find(options->integrator)(&job, image, stats, diag);
    }
    if (!ok) {
        image_free(image);
    }
    return ok;
}
