#include "render.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "color.h"
#include "diag.h"
#include "film.h"
#include "geometry.h"
#include "image.h"
#include "integrator.h"
#include "light.h"
#include "material.h"
#include "parallel.h"
#include "render_state.h"
#include "rng.h"
#include "scene.h"
#include "wl_auto.h"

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
                    spec_curve_channels(color, &curves[i], role, mode->kind, lo,
                                        hi, converted[i].channel);
            }
            out->set.by_role[role] = converted;
        }
    }
    return true;
}

/* What renders of one scene and range share, whatever their resolution and (spectral) mode:
 * the prepared curves, the Embree geometry and the lights. The pilot builds it once for all its
 * images. */
typedef struct RenderSetup {
    PreparedCurves curves;
    Geometry *geom;
    LightSet lights;
    bool lights_ready;
} RenderSetup;

static bool setup_init(RenderSetup *setup, RenderContext *ctx, const Scene *scene,
                       const RenderOptions *options, const WavelengthMode *mode, Diag *diag)
{
    memset(setup, 0, sizeof(*setup));
    bool ok = prepare_curves(&setup->curves, scene, ctx->color, options, mode, diag);
    if (ok) {
        setup->geom = geom_create(ctx->device, scene, diag);
        ok = setup->geom != NULL;
    }
    if (ok) {
        ok = setup->lights_ready = light_set_init(&setup->lights, scene, setup->curves.plain,
                                                  ctx->color, options->range_lo,
                                                  options->range_hi, diag);
    }
    return ok;
}

static void setup_free(RenderSetup *setup)
{
    if (setup->lights_ready) {
        light_set_free(&setup->lights);
    }
    geom_destroy(setup->geom);
    free(setup->curves.block);
}

/* One render with the sampled mode `mode` on `setup` (made for a mode of the same kind of
 * curves: channels or not). options->wavelengths may say auto: the checkpoint's identity keeps
 * what the user asked for, and `report` then goes into the checkpoint too. The options are
 * valid. */
static bool render_on(RenderContext *ctx, const Scene *scene, const RenderOptions *options,
                      const WavelengthMode *mode, const WlAutoReport *report,
                      const RenderSetup *setup, Image *image, RenderStats *stats, Diag *diag)
{
    memset(stats, 0, sizeof(*stats));
    memset(image, 0, sizeof(*image));
    RenderJob job;
    memset(&job, 0, sizeof(job));
    job.scene = scene;
    job.options = options;
    job.color = ctx->color;
    job.pool = ctx->pool;
    job.wavelengths_auto = report;
    char why[256];
    wl_sampler_init(&job.sampler, mode, options->sequence, options->range_lo,
                    options->range_hi, ctx->color, why, sizeof(why));
    job.camera = cam_create(&scene->camera, options->width, options->height);
    job.curves = setup->curves.set;
    job.geom = setup->geom;
    job.lights = setup->lights;
    Film film;
    memset(&film, 0, sizeof(film));
    /* The output image is allocated with the film, so a render that could not hand its result
     * over fails before it starts, not after it has run. */
    bool ok = film_init(&film, options->width, options->height, diag) &&
              image_init(image, options->width, options->height, diag);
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
    return ok;
}

static bool render_fixed(RenderContext *ctx, const Scene *scene, const RenderOptions *options,
                         const WavelengthMode *mode, const WlAutoReport *report, Image *image,
                         RenderStats *stats, Diag *diag)
{
    memset(stats, 0, sizeof(*stats));
    memset(image, 0, sizeof(*image));
    RenderSetup setup;
    bool ok = setup_init(&setup, ctx, scene, options, mode, diag) &&
              render_on(ctx, scene, options, mode, report, &setup, image, stats, diag);
    setup_free(&setup);
    return ok;
}

/* ---- wavelengths auto: the pilot ---------------------------------------------------------- */

/* Samples (pt) or passes (ppm) of each of a candidate's two pilot images. ppm needs more: its
 * wavelengths are drawn once per pass for the whole image. */
#define PILOT_SAMPLES_PT 2
#define PILOT_SAMPLES_PPM 4
/* The pilot's share of the render's samples (passes), at most: half the 10 %, since the
 * candidates cost up to 1.6 times the cheapest per sample and a pilot that finds the cheap
 * mode best is pure overhead. */
#define PILOT_SHARE 0.05
/* The budget a pilot assumes when only a time limit bounds the render. */
#define PILOT_DEFAULT_BUDGET 64

/* The options of a candidate's pilot image `half` (0 or 1): `mode`, `samples` samples
 * (passes) at width x height, its own seed, no callbacks, no checkpoint. */
static RenderOptions pilot_options(const RenderOptions *options, const WavelengthMode *mode,
                                   int half, int samples, int width, int height)
{
    RenderOptions o = *options;
    o.wavelengths = *mode;
    /* Common random numbers: every candidate's image `half` has the same seed, so their path
     * samples share what the modes do not change and the ranking errs less than each
     * estimate does. */
    o.seed = rng_mix64(options->seed ^ 0x9E3779B97F4A7C15ull ^ ((uint64_t)(half + 1) << 40));
    o.spp = samples;
    o.first_sample = 0;
    o.passes = samples;
    o.first_pass = 0;
    o.time_s = 0.0;
    double pixel_ratio = (double)width * height / ((double)options->width * options->height);
    o.photons = (int64_t)fmax(1.0, floor((double)options->photons * pixel_ratio));
    o.width = width;
    o.height = height;
    o.progress = NULL;
    o.checkpoint = NULL;
    o.checkpoint_save = NULL;
    o.checkpoint_load = NULL;
    o.state_path = NULL;
    o.resume = NULL;
    return o;
}

static WlWork work_of(const RenderStats *stats)
{
    WlWork w = {stats->rays, stats->lane_evals, stats->photons_stored, stats->lookup_records,
                stats->lanes_drawn, stats->film_lanes};
    return w;
}

static double clock_now(clockid_t clock)
{
    struct timespec ts;
    clock_gettime(clock, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The pilot's size follows from the options alone: per candidate two images of `samples`
 * samples at a resolution scaled so that all of them together hold at most PILOT_SHARE of the
 * render's samples (pixels times samples).
 *
 * The pilot's images are discarded: the final render uses its own seed, so its samples are
 * independent of the pilot's, and conditioned on the choice it is the chosen mode's unbiased
 * estimator. Keeping pilot samples would make the image depend on the choice they made. */
bool render_choose_wavelengths(RenderContext *ctx, const Scene *scene,
                               const RenderOptions *options, WlAutoReport *report, Diag *diag)
{
    double cpu_start = clock_now(CLOCK_PROCESS_CPUTIME_ID);
    double wall_start = clock_now(CLOCK_MONOTONIC);
    memset(report, 0, sizeof(*report));
    WavelengthMode modes[WL_AUTO_MAX_CANDIDATES];
    int count = wl_auto_candidates(modes);
    bool ppm = options->integrator == INTEGRATOR_PPM;
    int samples = ppm ? PILOT_SAMPLES_PPM : PILOT_SAMPLES_PT;
    int budget = ppm ? options->passes : options->spp;
    if (budget <= 0) {
        budget = PILOT_DEFAULT_BUDGET;
    }
    double fraction = fmin(1.0, PILOT_SHARE * budget / (2.0 * count * samples));
    double side = sqrt(fraction);
    int width = (int)fmax(1.0, floor(options->width * side));
    int height = (int)fmax(1.0, floor(options->height * side));
    report->count = count;
    report->pilot_width = width;
    report->pilot_height = height;
    report->pilot_samples = samples;
    WlCosts costs = wl_auto_costs(options->auto_lane_cost);
    double pilot_cost = 0.0;
    /* Every candidate is a spectral mode: one setup serves them all. */
    RenderSetup setup;
    bool ok = setup_init(&setup, ctx, scene, options, &modes[0], diag);
    for (int c = 0; c < count && ok; c++) {
        Image half[2];
        memset(half, 0, sizeof(half));
        double cost = 0.0;
        for (int h = 0; h < 2 && ok; h++) {
            RenderOptions o = pilot_options(options, &modes[c], h, samples, width, height);
            RenderStats st;
            ok = render_on(ctx, scene, &o, &modes[c], NULL, &setup, &half[h], &st, diag);
            WlWork work = work_of(&st);
            cost += wl_auto_cost(&costs, &work);
        }
        if (ok) {
            size_t values = (size_t)3 * (size_t)width * (size_t)height;
            WlAutoCandidate *cand = &report->candidates[c];
            cand->mode = modes[c];
            cand->variance = wl_auto_pair_variance(half[0].xyz, half[1].xyz, values, samples);
            cand->cost_ns = cost / (2.0 * samples * (double)width * height);
            pilot_cost += cost;
        }
        image_free(&half[0]);
        image_free(&half[1]);
    }
    setup_free(&setup);
    if (!ok) {
        return false;
    }
    wl_auto_choose(report);
    double final_cost = report->candidates[report->chosen].cost_ns * (double)budget *
                        options->width * options->height;
    report->pilot_share = final_cost > 0.0 ? pilot_cost / final_cost : 0.0;
    report->pilot_cpu_seconds = clock_now(CLOCK_PROCESS_CPUTIME_ID) - cpu_start;
    report->pilot_seconds = clock_now(CLOCK_MONOTONIC) - wall_start;
    return true;
}

#define AUTO_TAG "wl_auto"

bool render_image(RenderContext *ctx, const Scene *scene, const RenderOptions *options,
                  Image *image, RenderStats *stats, Diag *diag)
{
    memset(stats, 0, sizeof(*stats));
    memset(image, 0, sizeof(*image));
    if (!render_validate(ctx, scene, options, diag)) {
        return false;
    }
    if (options->wavelengths.kind != WL_AUTO) {
        return render_fixed(ctx, scene, options, &options->wavelengths, NULL, image, stats,
                            diag);
    }
    /* A resumed render keeps the choice its checkpoint recorded (a pilot for the resumed
     * budget might choose otherwise). */
    WlAutoReport report;
    if (options->resume && render_state_find(options->resume, AUTO_TAG, NULL)) {
        if (!render_state_get(options->resume, AUTO_TAG, &report, sizeof(report), diag)) {
            return false;
        }
    } else if (!render_choose_wavelengths(ctx, scene, options, &report, diag)) {
        return false;
    }
    RenderOptions final = *options;
    if (final.time_s > 0.0) {
        final.time_s = fmax(final.time_s - report.pilot_seconds, 1e-3);
    }
    bool ok = render_fixed(ctx, scene, &final, wl_auto_chosen(&report), &report, image, stats,
                           diag);
    stats->wavelengths_auto = report;
    return ok;
}
