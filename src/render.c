#include "render.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "color.h"
#include "diag.h"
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

/* The wavelength sampler of `mode` for renders with `options` (valid: it cannot fail). Its
 * set-up integrates the colour-matching functions over the range, which costs as much as a
 * few hundred samples: the pilot builds one per candidate, not one per image. */
static void sampler_for(WavelengthSampler *sampler, const WavelengthMode *mode,
                        const RenderOptions *options, const Color *color)
{
    char why[256];
    bool ok = wl_sampler_init(sampler, mode, options->sequence, options->range_lo,
                              options->range_hi, color, why, sizeof(why));
    ASSERT(ok);
    (void)ok;
}

/* One render with `sampler` (a sampled mode) on `setup` (made for a mode of the same kind of
 * curves: channels or not). options->wavelengths may say auto: the checkpoint's identity keeps
 * what the user asked for, and `report` then goes into the checkpoint too. The options are
 * valid. */
static bool render_on(RenderContext *ctx, const Scene *scene, const RenderOptions *options,
                      const WavelengthSampler *sampler, const WlAutoReport *report,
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
    job.sampler = *sampler;
    job.camera = cam_create(&scene->camera, options->width, options->height);
    int width;
    int height;
    job.lattice =
        pixel_lattice(options->width, options->height, options->pixel_step, &width, &height);
    job.width = width;
    job.height = height;
    job.curves = setup->curves.set;
    job.geom = setup->geom;
    job.lights = setup->lights;
    /* The output image is allocated first, so a render that could not hand its result over
     * fails before it starts, not after it has run. */
    bool ok = image_init(image, width, height, diag);
    if (ok) {
        stats->threads = par_thread_count(ctx->pool);
        stats->lanes = job.sampler.lane_count;
        stats->primitives = geom_primitive_count(setup->geom);
        ok = integrator_find(options->integrator)(&job, image, stats, diag);
    }
    if (!ok) {
        image_free(image);
    }
    return ok;
}

static bool render_fixed(RenderContext *ctx, const Scene *scene, const RenderOptions *options,
                         const WavelengthMode *mode, Image *image, RenderStats *stats, Diag *diag)
{
    memset(stats, 0, sizeof(*stats));
    memset(image, 0, sizeof(*image));
    WavelengthSampler sampler;
    sampler_for(&sampler, mode, options, ctx->color);
    RenderSetup setup;
    bool ok = setup_init(&setup, ctx, scene, options, mode, diag) &&
              render_on(ctx, scene, options, &sampler, NULL, &setup, image, stats, diag);
    setup_free(&setup);
    return ok;
}

/* ---- wavelengths auto: the pilot ---------------------------------------------------------- */

/* Samples (pt) or passes (ppm) of each of a candidate's two round-1 images. ppm needs more: its
 * wavelengths are drawn once per pass for the whole image. */
#define PILOT_SAMPLES_PT 2
#define PILOT_SAMPLES_PPM 4
/* The pilot runs in two rounds (successive halving, sized by counted cost):
 *   round 1: every candidate, on a downscaled image of PILOT_SAMPLES_* samples a pixel,
 *            holding PILOT_ROUND1_SHARE of the render's samples (pixels x samples) for all of
 *            them together;
 *   round 2: the PILOT_KEEP most efficient candidates of round 1 within PILOT_KEEP_FACTOR
 *            of its best, and the most efficient of the other kind of mode (few-lane or
 *            many-lane) if none of them is (pilot_survivors), such that both rounds' counted
 *            cost is PILOT_SHARE of the cheapest survivor's counted cost for the whole render.
 *            The render uses a survivor, so that is a lower bound on its cost: the pilot's
 *            counted cost is at most PILOT_SHARE of the render's, unless round 1 alone exceeds
 *            it (candidates dearer per sample than the survivors by more than PILOT_SHARE /
 *            PILOT_ROUND1_SHARE on average), when round 2 is not run; nor is it when it would
 *            not hold at least PILOT_MIN_GROWTH times round 1's samples a candidate.
 * pt's round 2 renders real pixels at the render's own sample count: a lattice of the frame's
 * pixels (RenderOptions' pixel_step), at least PILOT_LATTICE_MIN_PIXELS of them (fewer samples
 * a pixel where the budget does not stretch to that). Sobol' points make a mode's variance per
 * sample fall with the sample count, and faster the more lanes stratify the spectrum per
 * sample (on scenes/thinfilm.yaml spectral:16's falls severalfold from 16 to 64 spp while
 * tristimulus-mis:1's hardly moves), so a 2-sample image ranks few-lane modes first where
 * the render, at its sample count, finds many-lane ones better. ppm's round 2 is round 1's
 * kind of image, larger (its wavelengths are per pass, not per sample).
 * The pilot is to cost at most 10 % of the render; PILOT_SHARE, about half of that, goes to
 * counted cost, and the rest covers the pilot's uncounted work (per image set-up, the variance
 * pass) and the counting model's error (bench section 6 prints each run's predicted over
 * measured time). */
#define PILOT_ROUND1_SHARE 0.01
#define PILOT_SHARE 0.06
#define PILOT_KEEP_FACTOR 2.5
#define PILOT_KEEP 3   /* and one more where the kinds need it (pilot_survivors) */
#define PILOT_MIN_GROWTH 2.0
#define PILOT_LATTICE_MIN_PIXELS 48
/* The budget a pilot assumes when only a time limit bounds the render. */
#define PILOT_DEFAULT_BUDGET 64
/* Few-lane modes (at most this many lanes a sample) and many-lane ones: their variances per
 * sample fall differently with the sample count (above), so round 1's 2-sample ranking does not
 * compare the two kinds. */
#define PILOT_FEW_LANES 3

/* One round's images: width x height (the frame, with a lattice of `step` > 1: the image is
 * the lattice's), `samples` samples (passes) a pixel. */
typedef struct PilotShape {
    int width, height, step, samples;
} PilotShape;

/* The options of a candidate's pilot image `half` (0 or 1): `mode`, `shape`, its own seed,
 * no callbacks, no checkpoint. */
static RenderOptions pilot_options(const RenderOptions *options, const WavelengthMode *mode,
                                   int half, const PilotShape *shape)
{
    RenderOptions o = *options;
    o.wavelengths = *mode;
    /* Common random numbers: every candidate's image `half` has the same seed, so their path
     * samples share what the modes do not change and the ranking errs less than each
     * estimate does. */
    o.seed = rng_mix64(options->seed ^ 0x9E3779B97F4A7C15ull ^ ((uint64_t)(half + 1) << 40));
    o.spp = shape->samples;
    o.first_sample = 0;
    o.passes = shape->samples;
    o.first_pass = 0;
    o.time_s = 0.0;
    double pixel_ratio =
        (double)shape->width * shape->height / ((double)options->width * options->height);
    o.photons = (int64_t)fmax(1.0, floor((double)options->photons * pixel_ratio));
    o.width = shape->width;
    o.height = shape->height;
    o.pixel_step = shape->step;
    o.progress = NULL;
    o.checkpoint = NULL;
    o.checkpoint_save = NULL;
    o.checkpoint_load = NULL;
    o.state_path = NULL;
    o.resume = NULL;
    return o;
}

WlWork render_counted_work(const RenderStats *stats)
{
    return wl_auto_work(&stats->counters, stats->primitives);
}

static double clock_now(clockid_t clock)
{
    struct timespec ts;
    clock_gettime(clock, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* A downscaled image holding `fraction` (<= 1 is used) of the render's pixels, its aspect. */
static PilotShape pilot_downscaled(const RenderOptions *options, double fraction, int samples)
{
    double side = sqrt(fmin(1.0, fraction));
    PilotShape shape = {(int)fmax(1.0, floor(options->width * side)),
                        (int)fmax(1.0, floor(options->height * side)), 1, samples};
    return shape;
}

/* How many pixels an image of `shape` has (render_on's lattice). */
static double shape_pixels(const PilotShape *shape)
{
    int columns;
    int rows;
    pixel_lattice(shape->width, shape->height, shape->step, &columns, &rows);
    return (double)columns * rows;
}

/* The densest lattice of the frame's pixels with at most `pixels` of them (every pixel when
 * that many fit; one pixel at least), at `samples` samples a pixel. */
static PilotShape pilot_lattice(const RenderOptions *options, double pixels, int samples)
{
    double frame = (double)options->width * options->height;
    PilotShape shape = {options->width, options->height,
                        (int)fmax(1.0, floor(sqrt(frame / fmax(pixels, 1.0)))), samples};
    int longest = options->width > options->height ? options->width : options->height;
    while (shape_pixels(&shape) > pixels && shape.step <= longest) {
        shape.step++;
    }
    return shape;
}

/* One pilot round: candidates `which[0..n)` (report indices, modes set; samplers[i] is
 * candidate i's) measured on images of `shape`; adds the round's counted cost in ns to
 * *spent. */
static bool pilot_round(RenderContext *ctx, const Scene *scene, const RenderOptions *options,
                        const RenderSetup *setup, const WavelengthSampler *samplers,
                        const int *which, int n, int round, const PilotShape *shape,
                        WlAutoReport *report, double *spent, Diag *diag)
{
    WlCosts costs = wl_auto_costs(options->auto_lane_cost);
    int samples = shape->samples;
    report->rounds = round;
    report->pilot_samples[round - 1] = samples;
    report->pilot_step[round - 1] = shape->step;
    bool ok = true;
    for (int k = 0; k < n && ok; k++) {
        WlAutoCandidate *cand = &report->candidates[which[k]];
        Image half[2];
        memset(half, 0, sizeof(half));
        double cost = 0.0;
        for (int h = 0; h < 2 && ok; h++) {
            RenderOptions o = pilot_options(options, &cand->mode, h, shape);
            RenderStats st;
            ok = render_on(ctx, scene, &o, &samplers[which[k]], NULL, setup, &half[h], &st,
                           diag);
            WlWork work = render_counted_work(&st);
            cost += wl_auto_cost(&costs, &work);
        }
        if (ok) {
            size_t pixels = (size_t)half[0].width * (size_t)half[0].height;
            report->pilot_width[round - 1] = half[0].width;
            report->pilot_height[round - 1] = half[0].height;
            cand->round = round;
            cand->variance = wl_auto_pair_variance(half[0].xyz, half[1].xyz, 3 * pixels, samples);
            cand->cost_ns = cost / (2.0 * samples * (double)pixels);
            *spent += cost;
        }
        image_free(&half[0]);
        image_free(&half[1]);
    }
    return ok;
}

/* Whether round 1's candidate `i` is more efficient than `j` (ties: report order). */
static bool ranks_before(const WlAutoReport *report, int i, int j)
{
    double ei = report->candidates[i].efficiency;
    double ej = report->candidates[j].efficiency;
    return ei > ej || (ei == ej && i < j);
}

/* Round 1's survivors into which[], best first; returns how many (>= 1): the PILOT_KEEP most
 * efficient within PILOT_KEEP_FACTOR of the best, and the most efficient mode of the other
 * kind (few-lane or many-lane) if none of them is: round 1's 2-sample variances do not
 * compare the two kinds (above). */
static int pilot_survivors(const WlAutoReport *report, int *which)
{
    int order[WL_AUTO_MAX_CANDIDATES];
    int n = 0;
    for (int i = 0; i < report->count; i++) {
        int at = n;
        while (at > 0 && ranks_before(report, i, order[at - 1])) {
            order[at] = order[at - 1];
            at--;
        }
        order[at] = i;
        n++;
    }
    int kept = 0;
    bool kind_kept[2] = {false, false};   /* [1]: a few-lane mode */
    for (int k = 0; k < n && kept < PILOT_KEEP; k++) {
        if (k == 0 || report->candidates[order[k]].efficiency * PILOT_KEEP_FACTOR >= 1.0) {
            int lanes = wl_mode_lane_count(&report->candidates[order[k]].mode);
            kind_kept[lanes <= PILOT_FEW_LANES] = true;
            which[kept++] = order[k];
        }
    }
    for (int k = 0; k < n; k++) {
        int few = wl_mode_lane_count(&report->candidates[order[k]].mode) <= PILOT_FEW_LANES;
        if (!kind_kept[few]) {
            which[kept++] = order[k];   /* ranks after those kept: best first holds */
            break;
        }
    }
    return kept;
}

/* The pilot on `setup` (see PILOT_SHARE for its size; it follows from the options and the
 * counted work alone, never from a clock).
 *
 * The pilot's images are discarded: the final render uses its own seed, so its samples are
 * independent of the pilot's, and conditioned on the choice it is the chosen mode's unbiased
 * estimator. Keeping pilot samples would make the image depend on the choice they made. */
static bool choose_on(RenderContext *ctx, const Scene *scene, const RenderOptions *options,
                      const RenderSetup *setup, WlAutoReport *report, Diag *diag)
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
    double frame = (double)options->width * options->height;
    double render_samples = (double)budget * frame;
    report->count = count;
    int which[WL_AUTO_MAX_CANDIDATES];
    WavelengthSampler *samplers = calloc((size_t)count, sizeof(*samplers));
    if (!samplers) {
        return diag_runtime(diag, NULL, "out of memory");
    }
    for (int c = 0; c < count; c++) {
        report->candidates[c].mode = modes[c];
        sampler_for(&samplers[c], &modes[c], options, ctx->color);
        which[c] = c;
    }
    PilotShape first =
        pilot_downscaled(options, PILOT_ROUND1_SHARE * budget / (2.0 * count * samples), samples);
    double spent = 0.0;
    bool ok = pilot_round(ctx, scene, options, setup, samplers, which, count, 1, &first, report,
                          &spent, diag);
    if (!ok) {
        free(samplers);
        return false;
    }
    wl_auto_choose(report);
    int kept = pilot_survivors(report, which);
    double cheapest = report->candidates[which[0]].cost_ns;
    double per_sample = 0.0;   /* ns of one sample of every survivor's two images */
    for (int k = 0; k < kept; k++) {
        cheapest = fmin(cheapest, report->candidates[which[k]].cost_ns);
        per_sample += 2.0 * report->candidates[which[k]].cost_ns;
    }
    double left = PILOT_SHARE * cheapest * render_samples - spent;
    double affordable = per_sample > 0.0 ? left / per_sample : 0.0;   /* pixels x samples */
    PilotShape second;
    if (ppm) {
        second = pilot_downscaled(options, affordable / (samples * frame), samples);
    } else {
        /* At the render's sample count where that leaves enough pixels. */
        int at = (int)fmin((double)budget, floor(affordable / PILOT_LATTICE_MIN_PIXELS));
        at = at > samples ? at : samples;
        second = pilot_lattice(options, affordable / at, at);
    }
    if (kept > 1 && shape_pixels(&second) * second.samples >=
                        PILOT_MIN_GROWTH * shape_pixels(&first) * first.samples) {
        ok = pilot_round(ctx, scene, options, setup, samplers, which, kept, 2, &second, report,
                         &spent, diag);
        if (ok) {
            wl_auto_choose(report);
        }
    }
    free(samplers);
    if (!ok) {
        return false;
    }
    double final_cost = report->candidates[report->chosen].cost_ns * render_samples;
    report->pilot_share = final_cost > 0.0 ? spent / final_cost : 0.0;
    report->pilot_cpu_seconds = clock_now(CLOCK_PROCESS_CPUTIME_ID) - cpu_start;
    report->pilot_seconds = clock_now(CLOCK_MONOTONIC) - wall_start;
    return true;
}

bool render_choose_wavelengths(RenderContext *ctx, const Scene *scene,
                               const RenderOptions *options, WlAutoReport *report, Diag *diag)
{
    /* Every candidate is a spectral mode: one setup serves them all. */
    WavelengthMode modes[WL_AUTO_MAX_CANDIDATES];
    wl_auto_candidates(modes);
    RenderSetup setup;
    bool ok = setup_init(&setup, ctx, scene, options, &modes[0], diag) &&
              choose_on(ctx, scene, options, &setup, report, diag);
    setup_free(&setup);
    return ok;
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
        return render_fixed(ctx, scene, options, &options->wavelengths, image, stats, diag);
    }
    /* A resumed render keeps the choice its checkpoint recorded (a pilot for the resumed
     * budget might choose otherwise). */
    WlAutoReport report;
    memset(&report, 0, sizeof(report));
    /* The pilot and the render share one setup: all candidates are spectral modes. */
    WavelengthMode modes[WL_AUTO_MAX_CANDIDATES];
    wl_auto_candidates(modes);
    RenderSetup setup;
    bool ok = setup_init(&setup, ctx, scene, options, &modes[0], diag);
    if (ok && options->resume && render_state_find(options->resume, AUTO_TAG, NULL)) {
        ok = render_state_get(options->resume, AUTO_TAG, &report, sizeof(report), diag);
    } else if (ok) {
        ok = choose_on(ctx, scene, options, &setup, &report, diag);
    }
    RenderOptions final = *options;
    if (final.time_s > 0.0) {
        final.time_s = fmax(final.time_s - report.pilot_seconds, 1e-3);
    }
    if (ok) {
        WavelengthSampler sampler;
        sampler_for(&sampler, wl_auto_chosen(&report), options, ctx->color);
        ok = render_on(ctx, scene, &final, &sampler, &report, &setup, image, stats, diag);
        stats->wavelengths_auto = report;
    }
    setup_free(&setup);
    return ok;
}
