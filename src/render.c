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

/* Photons per pass: each pass keeps its photons in memory. */
#define RENDER_MAX_PHOTONS ((int64_t)1 << 28)

const char *const radius_schedule_names[RADIUS_SCHEDULE_COUNT] = {
    [RADIUS_PROGRESSIVE] = "progressive",
    [RADIUS_GLOBAL] = "global",
};

/* Resolution limits shared with the scene loader's checks. */
#define RENDER_MAX_SIDE 32768
#define RENDER_MAX_PIXELS ((int64_t)1 << 27)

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

bool render_options_init(RenderOptions *options, const Scene *scene, Diag *diag)
{
    memset(options, 0, sizeof(*options));
    const RenderSettings *rs = &scene->render;
    options->integrator = INTEGRATOR_PT;
    if (rs->has_integrator) {
        int found = -1;
        for (int i = 0; i < INTEGRATOR_KIND_COUNT; i++) {
            if (strcmp(rs->integrator, integrator_names[i]) == 0) {
                found = i;
            }
        }
        if (found < 0) {
            return diag_input(diag, &rs->integrator_loc,
                              "render.integrator: unknown integrator '%s' (expected pt or ppm)",
                              rs->integrator);
        }
        options->integrator = (IntegratorKind)found;
    }
    char why[256];
    const char *mode = rs->has_wavelengths ? rs->wavelengths : RENDER_DEFAULT_WAVELENGTHS;
    if (!wl_mode_parse(mode, &options->wavelengths, why, sizeof(why))) {
        return diag_input(diag, &rs->wavelengths_loc, "render.wavelengths: %s", why);
    }
    options->sequence = rs->has_wavelength_sequence ? rs->wavelength_sequence
                                                    : RENDER_DEFAULT_SEQUENCE;
    options->range_lo = rs->has_range ? rs->range[0] : RENDER_DEFAULT_RANGE_LO;
    options->range_hi = rs->has_range ? rs->range[1] : RENDER_DEFAULT_RANGE_HI;
    options->time_s = rs->has_time ? rs->time_s : 0.0;
    /* Without any limit the render would never end: default to a sample count. */
    options->spp = rs->has_spp ? rs->spp : (rs->has_time ? 0 : RENDER_DEFAULT_SPP);
    options->max_depth = rs->has_max_depth ? rs->max_depth : RENDER_DEFAULT_MAX_DEPTH;
    options->seed = rs->has_seed ? rs->seed : RENDER_DEFAULT_SEED;
    options->width = scene->camera.width;
    options->height = scene->camera.height;
    options->passes = rs->has_passes ? rs->passes : (rs->has_time ? 0 : RENDER_DEFAULT_PASSES);
    options->photons = rs->has_photons ? rs->photons : RENDER_DEFAULT_PHOTONS;
    options->alpha = rs->has_alpha ? rs->alpha : RENDER_DEFAULT_ALPHA;
    options->radius = rs->has_radius ? rs->radius : 0.0f;
    options->radius_schedule =
        rs->has_radius_schedule ? rs->radius_schedule : RADIUS_PROGRESSIVE;
    return true;
}

bool render_validate(const RenderContext *ctx, const Scene *scene, const RenderOptions *options,
                     Diag *diag)
{
    const RenderSettings *rs = &scene->render;
    if (!integrator_find(options->integrator)) {
        return diag_input(diag, rs->has_integrator ? &rs->integrator_loc : NULL,
                          "integrator '%s' is not available yet (only 'pt' is implemented)",
                          integrator_names[options->integrator]);
    }
    if (options->width < 1 || options->height < 1 || options->width > RENDER_MAX_SIDE ||
        options->height > RENDER_MAX_SIDE ||
        (int64_t)options->width * options->height > RENDER_MAX_PIXELS) {
        return diag_input(diag, NULL,
                          "resolution %dx%d is out of range (each side 1..%d, at most %lld "
                          "pixels)", options->width, options->height, RENDER_MAX_SIDE,
                          (long long)RENDER_MAX_PIXELS);
    }
    int limit = options->integrator == INTEGRATOR_PPM ? options->passes : options->spp;
    if (limit < 0 || (limit == 0 && !(options->time_s > 0.0))) {
        return diag_input(diag, NULL, "a render needs a positive %s or time limit",
                          options->integrator == INTEGRATOR_PPM ? "pass count" : "sample count");
    }
    if (options->integrator == INTEGRATOR_PPM) {
        if (options->photons < 1 || options->photons > RENDER_MAX_PHOTONS) {
            return diag_input(diag, NULL, "photons per pass must lie in [1, %lld], got %lld",
                              (long long)RENDER_MAX_PHOTONS, (long long)options->photons);
        }
        if (!(options->alpha > 0.0f && options->alpha < 1.0f)) {
            return diag_input(diag, NULL, "alpha must lie in (0, 1), got %g",
                              (double)options->alpha);
        }
        if (!(options->radius >= 0.0f) || !isfinite(options->radius)) {
            return diag_input(diag, NULL, "the gather radius must be a finite number > 0");
        }
    }
    if (!(options->time_s >= 0.0) || !isfinite(options->time_s)) {
        return diag_input(diag, NULL, "time limit must be a finite number of seconds >= 0");
    }
    if (options->max_depth < 1) {
        return diag_input(diag, NULL, "max_depth must be >= 1, got %d", options->max_depth);
    }
    WavelengthSampler sampler;
    char why[256];
    if (!wl_sampler_init(&sampler, &options->wavelengths, options->sequence, options->range_lo,
                         options->range_hi, ctx->color, why, sizeof(why))) {
        return diag_input(diag, rs->has_range ? &rs->range_loc : NULL, "%s", why);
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
    if (ok) {
        ok = film_init(&film, options->width, options->height, diag);
    }
    if (ok) {
        stats->threads = par_thread_count(ctx->pool);
        stats->lanes = job.sampler.lane_count;
        ok = integrator_find(options->integrator)(&job, &film, stats, diag);
    }
    if (ok) {
        ok = film_resolve(&film, image, diag);
    }
    film_free(&film);
    if (lights_ready) {
        light_set_free(&job.lights);
    }
    geom_destroy(geom);
    free(curves.block);
    return ok;
}
