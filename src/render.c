#include "render.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "color.h"
#include "diag.h"
#include "geometry.h"
#include "image.h"
#include "integrator.h"
#include "parallel.h"
#include "render_setup.h"
#include "render_state.h"
#include "scene.h"
#include "wl_auto.h"
#include "wl_pilot.h"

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
    /* auto's candidates are all spectral modes: the range checks of one of them hold for
     * every one. */
    WavelengthMode candidates[WL_AUTO_MAX_CANDIDATES];
    wl_auto_candidates(candidates);
    WavelengthMode checked = options->wavelengths.kind == WL_AUTO ? candidates[0]
                                                                   : options->wavelengths;
    WavelengthSampler sampler;
    char why[256];
    if (!wl_sampler_init(&sampler, &checked, options->sequence, options->range_lo,
                         options->range_hi, ctx->color, why, sizeof(why))) {
        return options_error(diag, options, OPT_RANGE, "%s", why);
    }
    return scene_check_range(scene, options->range_lo, options->range_hi, diag);
}

static bool render_fixed(RenderContext *ctx, const Scene *scene, const RenderOptions *options,
                         const RenderHooks *hooks, Image *image, RenderStats *stats, Diag *diag)
{
    RenderSetup setup;
    const WavelengthMode *mode = &options->wavelengths;
    if (!render_setup_init(&setup, ctx->color, ctx->device, ctx->pool, scene, options, mode,
                           diag)) {
        return false;
    }
    WavelengthSampler sampler;
    render_setup_sampler(&setup, mode, options, &sampler);
    RenderRun run = {&sampler, NULL, 1, NULL, hooks};
    bool ok = render_setup_run(&setup, scene, options, &run, image, stats, diag);
    render_setup_free(&setup);
    return ok;
}

bool render_choose_wavelengths(RenderContext *ctx, const Scene *scene,
                               const RenderOptions *options, WlAutoReport *report, Diag *diag)
{
    /* Every candidate is a spectral mode: one setup serves them all. */
    WavelengthMode modes[WL_AUTO_MAX_CANDIDATES];
    wl_auto_candidates(modes);
    RenderSetup setup;
    bool ok = render_setup_init(&setup, ctx->color, ctx->device, ctx->pool, scene, options,
                                &modes[0], diag) &&
              wl_pilot_choose(&setup, scene, options, report, diag);
    render_setup_free(&setup);
    return ok;
}

#define AUTO_TAG "wl_auto"

bool render_image(RenderContext *ctx, const Scene *scene, const RenderOptions *options,
                  const RenderHooks *hooks, Image *image, RenderStats *stats, Diag *diag)
{
    memset(stats, 0, sizeof(*stats));
    memset(image, 0, sizeof(*image));
    if (!render_validate(ctx, scene, options, diag)) {
        return false;
    }
    if (options->wavelengths.kind != WL_AUTO) {
        return render_fixed(ctx, scene, options, hooks, image, stats, diag);
    }
    /* A resumed render keeps the choice its checkpoint recorded (a pilot for the resumed
     * budget might choose otherwise). */
    WlAutoReport report;
    memset(&report, 0, sizeof(report));
    /* The pilot and the render share one setup: all candidates are spectral modes. */
    WavelengthMode modes[WL_AUTO_MAX_CANDIDATES];
    wl_auto_candidates(modes);
    RenderSetup setup;
    bool ok = render_setup_init(&setup, ctx->color, ctx->device, ctx->pool, scene, options,
                                &modes[0], diag);
    const RenderState *resume = hooks ? hooks->resume : NULL;
    if (ok && resume && render_state_find(resume, AUTO_TAG, NULL)) {
        ok = render_state_get(resume, AUTO_TAG, &report, sizeof(report), diag);
    } else if (ok) {
        /* A stop cancels the pilot's renders as it does the render's passes; their
         * measurements are then dropped with the render, which has no whole pass. */
        const volatile sig_atomic_t *stop = hooks ? hooks->stop : NULL;
        par_set_cancel(ctx->pool, stop);
        ok = wl_pilot_choose(&setup, scene, options, &report, diag);
        par_set_cancel(ctx->pool, NULL);
        if (ok && stop && *stop) {
            render_setup_free(&setup);
            stats->stopped = true;
            return image_init(image, options->width, options->height, diag);
        }
    }
    if (ok) {
        /* The render's options say the mode chosen; the checkpoint's identity, auto. */
        RenderOptions final = *options;
        final.wavelengths = *wl_auto_chosen(&report);
        if (final.time_s > 0.0) {
            final.time_s = fmax(final.time_s - report.pilot_seconds, 1e-3);
        }
        WavelengthSampler sampler;
        render_setup_sampler(&setup, &final.wavelengths, &final, &sampler);
        RenderRun run = {&sampler, options, 1, &report, hooks};
        ok = render_setup_run(&setup, scene, &final, &run, image, stats, diag);
        stats->wavelengths_auto = report;
    }
    render_setup_free(&setup);
    return ok;
}
