#include "render.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "color.h"
#include "diag.h"
#include "film.h"
#include "geometry.h"
#include "image.h"
#include "integrator.h"
#include "light.h"
#include "material.h"
#include "parallel.h"
#include "scene.h"

struct RenderContext {
    char data_dir[4096];
    Color *color;
    GeomDevice *device;
    ParPool *pool;
};

RenderContext *render_context_create(const char *data_dir, int threads, Diag *diag)
{
    RenderContext *ctx = calloc(1, sizeof(*ctx));
    if (!ctx) {
        diag_runtime(diag, NULL, "out of memory");
        return NULL;
    }
    snprintf(ctx->data_dir, sizeof(ctx->data_dir), "%s", data_dir);
    if (threads <= 0) {
        threads = par_cpu_count();
    }
    ctx->color = color_create(data_dir, diag);
    if (ctx->color) {
        ctx->device = geom_device_create(threads, diag);
    }
    if (ctx->device) {
        ctx->pool = par_create(threads, diag);
    }
    if (!ctx->pool) {
        render_context_destroy(ctx);
        return NULL;
    }
    return ctx;
}

void render_context_destroy(RenderContext *ctx)
{
    if (!ctx) {
        return;
    }
    par_destroy(ctx->pool);
    geom_device_destroy(ctx->device);
    color_destroy(ctx->color);
    free(ctx);
}

const char *render_context_data_dir(const RenderContext *ctx)
{
    return ctx->data_dir;
}

const Color *render_context_color(const RenderContext *ctx)
{
    return ctx->color;
}

int render_context_threads(const RenderContext *ctx)
{
    return par_thread_count(ctx->pool);
}

void render_options_resolve(RenderOptions *options, const Scene *scene,
                            const OptionSet *overrides)
{
    OptionSet set = scene->render;
    if (overrides) {
        options_overlay(&set, overrides);
    }
    options_resolve(&set, options);
    options->scene_hash = scene->source_hash;
    if (!set.given[OPT_RESOLUTION]) {
        options->width = scene->camera.width;
        options->height = scene->camera.height;
        options->origin[OPT_RESOLUTION].source = OPTION_FROM_SCENE;
        options->origin[OPT_RESOLUTION].loc = scene->camera.resolution_loc;
    }
}

bool render_options_init(RenderOptions *options, const Scene *scene, Diag *diag)
{
    (void)diag;
    render_options_resolve(options, scene, NULL);
    return true;
}

bool render_validate(const RenderContext *ctx, const Scene *scene, const RenderOptions *options,
                     Diag *diag)
{
    if (!options_check(options, diag)) {
        return false;
    }
    ASSERT(integrator_find(options->integrator) != NULL);
    WavelengthSampler sampler;
    char why[256];
    if (!wl_sampler_init(&sampler, &options->wavelengths, options->sequence, options->range_lo,
                         options->range_hi, ctx->color, why, sizeof(why))) {
        return options_error(diag, options, OPT_RANGE, "%s", why);
    }
    return scene_check_range(scene, options->range_lo, options->range_hi, diag);
}

/* The scene's curves prepared for one render, one array per role (see SpectrumRole). In the
 * spectral modes the roles share one array; rgb and xyz get channel values per role. Built-in
 * illuminants are scaled to luminance Y = 1 over the render's range (paper eq. 3), so a light's
 * `scale` is its luminance; a curve the lane grid represents exactly gets its table there. One
 * allocation holds everything (`block`, freed by the caller). */
typedef struct PreparedCurves {
    void *block;
    Curve *plain;           /* ROLE_VALUE: evaluated per wavelength */
    CurveSet set;
} PreparedCurves;

static bool prepare_curves(PreparedCurves *out, const Scene *scene, const Color *color,
                           const RenderOptions *options, Diag *diag)
{
    float lo = options->range_lo;
    float hi = options->range_hi;
    bool channels = wl_mode_is_channels(&options->wavelengths);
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
                free(out->block);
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
                    spec_curve_channels(color, &curves[i], role, options->wavelengths.kind, lo,
                                        hi, converted[i].channel);
            }
            out->set.by_role[role] = converted;
        }
    }
    return true;
}

bool render_image(RenderContext *ctx, const Scene *scene, const RenderOptions *options,
                  Image *image, RenderStats *stats, Diag *diag)
{
    memset(stats, 0, sizeof(*stats));
    memset(image, 0, sizeof(*image));
    if (!render_validate(ctx, scene, options, diag)) {
        return false;
    }
    RenderJob job;
    memset(&job, 0, sizeof(job));
    job.scene = scene;
    job.options = options;
    job.color = ctx->color;
    job.pool = ctx->pool;
    char why[256];
    wl_sampler_init(&job.sampler, &options->wavelengths, options->sequence, options->range_lo,
                    options->range_hi, ctx->color, why, sizeof(why));
    job.camera = cam_create(&scene->camera, options->width, options->height);
    PreparedCurves curves = {NULL, NULL, {{NULL}}};
    Geometry *geom = NULL;
    Film film;
    memset(&film, 0, sizeof(film));
    bool lights_ready = false;
    bool ok = prepare_curves(&curves, scene, ctx->color, options, diag);
    if (ok) {
        job.curves = curves.set;
        geom = geom_create(ctx->device, scene, diag);
        ok = geom != NULL;
    }
    if (ok) {
        job.geom = geom;
        ok = lights_ready = light_set_init(&job.lights, scene, curves.plain, ctx->color,
                                           options->range_lo, options->range_hi, diag);
    }
    /* The output image is allocated with the film, so a render that could not hand its result
     * over fails before it starts, not after it has run. */
    if (ok) {
        ok = film_init(&film, options->width, options->height, diag) &&
             image_init(image, options->width, options->height, diag);
    }
    if (ok) {
        stats->threads = par_thread_count(ctx->pool);
        stats->lanes = job.sampler.lane_count;
        ok = integrator_find(options->integrator)(&job, &film, stats, diag);
    }
    if (ok) {
        film_resolve_into(&film, image);
    } else {
        image_free(image);
    }
    film_free(&film);
    if (lights_ready) {
        light_set_free(&job.lights);
    }
    geom_destroy(geom);
    free(curves.block);
    return ok;
}
