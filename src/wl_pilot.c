#include "wl_pilot.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "diag.h"
#include "image.h"
#include "integrator.h"
#include "render_setup.h"
#include "rng.h"
#include "scene.h"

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
 * pixels (RenderRun's pixel_step), at least PILOT_LATTICE_MIN_PIXELS of them (fewer samples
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
/* Small images (pt, fewer pixels than 160 x 120): 6 % of the render holds a lattice of 48
 * pixels at only a fraction of the render's samples, where few-lane modes still look better
 * than they will be. Where the render is also short (its counted cost, the cheapest round-1
 * candidate's for the whole render, under PILOT_SHORT_NS: the time at stake is small, and
 * the render's set-up, which no count sees, weighs more), the pilot takes a larger share, up
 * to PILOT_SMALL_SHARE: round 1 holds PILOT_SMALL_ROUND1_SHARE of the render's samples (its
 * 2-sample ranking on a handful of pixels is what picks each kind's survivor), round 2 keeps
 * the best of round 1 and the best of the other kind only, and renders them at the render's
 * own sample count on PILOT_SMALL_LATTICE_PIXELS pixels, fewer samples a pixel where the
 * larger share does not stretch to that: a few-lane mode's error on such images can sit in a
 * few highlight pixels, which two dozen pixels mostly miss (docs/measurements.md, auto over
 * counted cost, has the lattice sizes tried). */
#define PILOT_SMALL_FRAME (160 * 120)
#define PILOT_SHORT_NS 3e9
#define PILOT_SMALL_ROUND1_SHARE 0.03
#define PILOT_SMALL_SHARE 0.10
#define PILOT_SMALL_KEEP 1
#define PILOT_SMALL_LATTICE_PIXELS 64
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

/* The options of a candidate's pilot image `half` (0 or 1): `mode`, `shape`'s frame and
 * samples, its own seed. */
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
    return o;
}

WlWork wl_pilot_counted_work(const RenderStats *stats)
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

/* How many pixels an image of `shape` has (render_setup_run's lattice). */
static double shape_pixels(const PilotShape *shape)
{
    PixelLattice lattice = pixel_lattice(shape->width, shape->height, shape->step);
    return (double)lattice.columns * lattice.rows;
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
static bool pilot_round(const RenderSetup *setup, const Scene *scene,
                        const RenderOptions *options, const WavelengthSampler *samplers,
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
            RenderRun run = {&samplers[which[k]], NULL, shape->step, NULL, NULL};
            RenderStats st;
            ok = render_setup_run(setup, scene, &o, &run, &half[h], &st, diag);
            WlWork work = wl_pilot_counted_work(&st);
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

/* Round 1's survivors into which[], best first; returns how many (>= 1): the `keep` most
 * efficient within PILOT_KEEP_FACTOR of the best, and the most efficient mode of the other
 * kind (few-lane or many-lane) if none of them is: round 1's 2-sample variances do not
 * compare the two kinds (above). */
static int pilot_survivors(const WlAutoReport *report, int keep, int *which)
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
    for (int k = 0; k < n && kept < keep; k++) {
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
 * counted work alone, never from a clock), among the candidates the scene rule admits
 * (wl_auto_rule).
 *
 * The pilot's images are discarded: the final render uses its own seed, so its samples are
 * independent of the pilot's, and conditioned on the choice it is the chosen mode's unbiased
 * estimator. Keeping pilot samples would make the image depend on the choice they made. */
bool wl_pilot_choose(const RenderSetup *setup, const Scene *scene, const RenderOptions *options,
                     WlAutoReport *report, Diag *diag)
{
    double cpu_start = clock_now(CLOCK_PROCESS_CPUTIME_ID);
    double wall_start = clock_now(CLOCK_MONOTONIC);
    memset(report, 0, sizeof(*report));
    bool ppm = options->integrator == INTEGRATOR_PPM;
    report->rule =
        wl_auto_rule(ppm, scene_splits_lanes(scene, options->range_lo, options->range_hi));
    WavelengthMode modes[WL_AUTO_MAX_CANDIDATES];
    int count = wl_auto_candidates_under(report->rule, modes);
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
        render_setup_sampler(setup, &modes[c], options, &samplers[c]);
        which[c] = c;
    }
    bool small = !ppm && frame < PILOT_SMALL_FRAME;
    double round1_share = small ? PILOT_SMALL_ROUND1_SHARE : PILOT_ROUND1_SHARE;
    PilotShape first =
        pilot_downscaled(options, round1_share * budget / (2.0 * count * samples), samples);
    double spent = 0.0;
    bool ok = pilot_round(setup, scene, options, samplers, which, count, 1, &first, report,
                          &spent, diag);
    if (!ok) {
        free(samplers);
        return false;
    }
    wl_auto_choose(report);
    double cheapest_all = report->candidates[0].cost_ns;
    for (int c = 1; c < count; c++) {
        cheapest_all = fmin(cheapest_all, report->candidates[c].cost_ns);
    }
    bool small_short = small && cheapest_all * render_samples < PILOT_SHORT_NS;
    int kept = pilot_survivors(report, small_short ? PILOT_SMALL_KEEP : PILOT_KEEP, which);
    double cheapest = report->candidates[which[0]].cost_ns;
    double per_sample = 0.0;   /* ns of one sample of every survivor's two images */
    for (int k = 0; k < kept; k++) {
        cheapest = fmin(cheapest, report->candidates[which[k]].cost_ns);
        per_sample += 2.0 * report->candidates[which[k]].cost_ns;
    }
    double share = PILOT_SHARE;
    double lattice_pixels = PILOT_LATTICE_MIN_PIXELS;
    if (small_short) {
        lattice_pixels = PILOT_SMALL_LATTICE_PIXELS;
        double needed = (spent + per_sample * budget * lattice_pixels) / (cheapest * render_samples);
        share = fmin(PILOT_SMALL_SHARE, fmax(PILOT_SHARE, needed));
    }
    double left = share * cheapest * render_samples - spent;
    double affordable = per_sample > 0.0 ? left / per_sample : 0.0;   /* pixels x samples */
    PilotShape second;
    if (ppm) {
        second = pilot_downscaled(options, affordable / (samples * frame), samples);
    } else {
        /* At the render's sample count where that leaves enough pixels. */
        int at = (int)fmin((double)budget, floor(affordable / lattice_pixels));
        at = at > samples ? at : samples;
        second = pilot_lattice(options, affordable / at, at);
    }
    if (kept > 1 && shape_pixels(&second) * second.samples >=
                        PILOT_MIN_GROWTH * shape_pixels(&first) * first.samples) {
        ok = pilot_round(setup, scene, options, samplers, which, kept, 2, &second, report,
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
    report->pilot_counted_seconds = 1e-9 * spent;
    report->pilot_cpu_seconds = clock_now(CLOCK_PROCESS_CPUTIME_ID) - cpu_start;
    report->pilot_seconds = clock_now(CLOCK_MONOTONIC) - wall_start;
    return true;
}
