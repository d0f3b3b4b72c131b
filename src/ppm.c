/* ppm: progressive photon mapping's driver (ppm_internal.h says how the module's files divide
 * the work): the pass loop, the eye paths and their hit points, the per-pixel statistics and
 * radii, the checkpoint and the resolve.
 *
 * Progressive photon mapping (Hachisuka, Ogaki and Jensen 2008) in its stochastic per-pass form
 * (Hachisuka and Jensen 2009), with the global radius schedule of Knaus and Zwicker 2011 as an
 * option. Every pass:
 *   1. draws the pass's wavelength bundle (the paper re-samples wavelengths every pass): eye
 *      paths and photons of a pass share it, so a photon's lanes meet a hit point's lanes;
 *   2. traces one eye path per pixel (jittered) through specular chains (integ_follow, shared
 *      with pt) to its first non-specular hit, the pixel's hit point, adding emission seen
 *      directly or through specular surfaces; at a dispersive interface the eye path splits as
 *      pt's does (one single-lane path per lane up to 16 lanes, else one lane chosen by
 *      contribution with weight 1/p), each lane path with its own hit point;
 *   3. traces `photons` photons from the lights (ppm_trace.c);
 *   4. finds, for every hit point, the records within its radius, through one of two indexes
 *      (render.ppm_index; index_hit_points chooses), both in batches of photons so that a
 *      pass's memory is bounded: the photon index (ppm_gather.c) hands each batch's records to
 *      the photon lookup, and each hit point gathers from it; the hit-point index
 *      (ppm_deposit.c) lists the hit points in a hit grid first, and each record is deposited
 *      into the hit points that hold it as it is traced. Either index is searched by hash
 *      grids or by FLANN's kd-trees (render.ppm_lookup; ppm_lookup_kind), with the same answers
 *      in the same order, so the same image. Then per pixel (ppm_update_pixel):
 *          progressive:  N <- N + alpha M,  R <- R sqrt((N + alpha M) / (N + M)),
 *                        tau <- (tau + Phi) (N + alpha M) / (N + M)
 *          global:       one radius r_i = r_1 i^((alpha - 1)/2) for pass i; each pass adds its
 *                        own estimate Phi / (pi r_i^2 photons)
 *      with Phi = sum over the photons of f * power, turned into XYZ with the pass's lane
 *      weights (so accumulators never mix wavelengths of different passes);
 *   5. with ppm_caustics: connect, adds the pass's camera splats (ppm_trace.c: caustic photons
 *      connected to the camera, which the hit points seen directly leave out of their gathers)
 *      to each pixel's `connected` sum, chunk by chunk.
 * Pixel value: direct / P + tau / (pi R^2 N_emitted) (progressive) or the mean of the pass
 * estimates (global), plus connected / N_emitted, resolved straight into the output image.
 * Accumulators are double, photon counts 64-bit. Photons are traced in fixed chunks whose
 * records are numbered in chunk order, and a pixel sums its photons in an order fixed by the
 * records alone (the lookup's order; chunk order for deposits), so the image is bit-identical
 * for any thread count. */

#include "ppm_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "diag.h"
#include "image.h"
#include "parallel.h"
#include "render_state.h"
#include "rng.h"
#include "scene.h"

/* render.ppm_index auto: the hit points from this many photons per pixel on
 * (index_hit_points). */
#define PPM_HIT_INDEX_PHOTONS 64.0
/* Bounds of the initial radius's K. At least 16 photons keep a first gather's noise moderate.
 * At most 256: a pixel's error per pass is mostly its eye path's (one jittered hit point), so
 * thousands of photons per gather buy little and cost a gather per photon; error x sqrt(time)
 * is lowest near 256 (docs/measurements.md, initial radius photons). */
#define PPM_MIN_RADIUS_PHOTONS 16.0
#define PPM_MAX_RADIUS_PHOTONS 256.0
/* ppm_choose_k counts the photon counts below this many in bins (its median is almost always
 * there) and sorts them only when it is not. */
#define PPM_COUNT_BINS 1024

/* ---- eye pass -------------------------------------------------------------------------------- */

static void add_direct(PixelStat *stat, const Wavelengths *wl, const Spec *L)
{
    double xyz[3];
    spec_to_xyz(wl, L, xyz);
    if (isfinite(xyz[0]) && isfinite(xyz[1]) && isfinite(xyz[2])) {
        for (int c = 0; c < 3; c++) {
            stat->direct[c] += xyz[c];
        }
    }
}

static bool lane_hits_reserve(LaneHits *row)
{
    if (row->count < row->capacity) {
        return true;
    }
    int capacity = row->capacity ? 2 * row->capacity : 64;
    int *pixel = realloc(row->pixel, sizeof(int) * (size_t)capacity);
    if (pixel) {
        row->pixel = pixel;
    }
    HitPoint *hp = realloc(row->hp, sizeof(HitPoint) * (size_t)capacity);
    if (hp) {
        row->hp = hp;
    }
    float *response = realloc(row->response, sizeof(float) * (size_t)capacity);
    if (response) {
        row->response = response;
    }
    if (!pixel || !hp || !response) {
        row->failed = true;
        return false;
    }
    row->capacity = capacity;
    return true;
}

/* Records a diffuse hit of pixel `pixel`'s eye path: response_i = beta_i albedo_i / pi (times
 * `scale`, a split's weight), in the pass bundle's lane order (the gather weighs it with the
 * pass bundle's XYZ weights). `lane` is -1 for the whole bundle, else the single lane. */
static void record_hit(Ppm *ppm, int pixel, int lane, float scale, const Hit *hit,
                       const Bsdf *bsdf, const Spec *beta, bool seen_directly, LaneHits *row)
{
    HitPoint point = {true, seen_directly && ppm->connect_caustics, lane, hit->p, bsdf->frame.n};
    HitPoint *hp = &ppm->hits[pixel];
    float *resp = ppm->hp_response + (size_t)pixel * (size_t)ppm->lanes;
    if (lane < 0) {
        *hp = point;
        for (int i = 0; i < beta->count; i++) {
            resp[i] = beta->v[i] * bsdf->albedo.v[i] * INV_PI_F;
        }
        return;
    }
    float response = beta->v[0] * bsdf->albedo.v[0] * INV_PI_F * scale;
    if (!hp->valid) {
        *hp = point;
        resp[lane] = response;
    } else if (lane_hits_reserve(row)) {
        row->pixel[row->count] = pixel;
        row->hp[row->count] = point;
        row->response[row->count] = response;
        row->count++;
    }
}

/* Follows an eye path (lanes `wl`, throughput `beta`, consumed) from `st` to its first diffuse
 * hit, adding emission on the way to the pixel's direct sum. At a dispersive interface it
 * splits as pt does (wl_split_plan): one single-lane path per lane (or one chosen lane past 16
 * lanes), each with its own hit point. `lane` is the pass bundle's lane `wl` carries (-1: all),
 * `scale` its split weight, `known` the hit of the first ray when resuming at a split. */
static void eye_follow(Ppm *ppm, int pixel, const Wavelengths *wl, PathState st, Spec *beta,
                       const Hit *known, int lane, float scale, Sampler *smp,
                       PathCounters *counters, LaneHits *row)
{
    const RenderJob *job = ppm->job;
    Spec L;
    spec_fill(&L, wl->count, 0.0f);
    EmissionMemo memo;
    integ_memo_clear(&memo);
    Hit hit;
    Bsdf bsdf;
    PathEvent event = integ_follow(job, wl, &st, beta, known, TRANSPORT_RADIANCE, smp, &hit,
                                   &bsdf, &L, &memo, counters);
    if (event == PATH_SPLIT) {
        add_direct(&ppm->stats[pixel], wl, &L);
        counters->splits++;
        WlSplit plan;
        if (!wl_split_plan(wl, beta, smp, st.depth, &plan)) {
            return;
        }
        Wavelengths one;
        Spec beta_one;
        for (int i = plan.first; i <= plan.last; i++) {
            if (beta->v[i] == 0.0f) {
                continue;
            }
            wl_single_lane(wl, i, plan.scale, &one);
            spec_single_lane(&beta_one, beta, i, 1.0f);
            eye_follow(ppm, pixel, &one, st, &beta_one, &hit, i, plan.scale, smp, counters, row);
        }
        return;
    }
    if (event == PATH_SURFACE && job->options->ppm_direct == PPM_DIRECT_SAMPLE) {
        /* Direct light as pt's paths take it: a light sample and a BSDF sample that meets
         * emission at once, weighted by MIS. Photons that arrive straight from a light are not
         * stored, so these two are the hit point's whole direct term; light reaching it
         * through specular surfaces is the photons' (a caustic). Light sampling alone finds a
         * large light or the sky poorly: on the dispersion scene's sky-lit floor one light
         * sample a pass left 43 % noise per pixel after 64 passes, where pt has 2 %. */
        Vec3 wo = v3_neg(st.dir);
        integ_sample_light(job, wl, &hit, &bsdf, wo, beta, smp, st.depth, true, counters, &memo,
                           &L);
        integ_emission_by_bsdf(job, wl, &hit, &bsdf, wo, beta, smp, st.depth, counters, &memo,
                               &L);
    }
    add_direct(&ppm->stats[pixel], wl, &L);
    if (event == PATH_SURFACE) {
        /* No specular surface on the way: the camera sees the hit point directly. */
        record_hit(ppm, pixel, lane, scale, &hit, &bsdf, beta, st.depth == 0, row);
    }
}

/* The eye path of one pixel: emission on the way into `direct`, the first diffuse hit (one per
 * lane after a split) into the pixel's hit points. */
static void eye_path(Ppm *ppm, int pixel, int x, int y, PathCounters *counters, LaneHits *row)
{
    const RenderJob *job = ppm->job;
    uint64_t pass = (uint64_t)ppm->pass;
    Sampler smp = sampler_init(job->options->sampler,
                               integ_sequence_seed(job, (uint64_t)pixel, INTEG_STREAM_EYE), pass,
                               rng_seed(job->options->seed, (uint64_t)pixel, pass,
                                        PPM_STREAM_EYE),
                               integ_first_vertex_dim(job), ppm->eye_points);
    float jx;
    float jy;
    sampler_get2(&smp, SAMPLE_DIM_PIXEL, &jx, &jy);
    float px = (float)x + jx;
    float py = (float)y + jy;
    PathState st = integ_path_start(job->camera.origin, cam_direction(&job->camera, px, py));
    ppm->hits[pixel].valid = false;
    Spec beta;
    spec_fill(&beta, ppm->wl.count, 1.0f);
    counters->paths++;
    eye_follow(ppm, pixel, &ppm->wl, st, &beta, NULL, -1, 1.0f, &smp, counters, row);
}

/* Adds a worker's counters, kept on its stack while it works (neighbouring workers' counters
 * and chunks share cache lines: written there per ray, they would make two threads slower than
 * one). */
static void eye_rows(void *ctx, int begin, int end, int worker)
{
    Ppm *ppm = ctx;
    PathCounters counters = {0};
    for (int y = begin; y < end; y++) {
        LaneHits *row = &ppm->lane_hits[y];
        row->count = 0;
        for (int x = 0; x < ppm->width; x++) {
            eye_path(ppm, y * ppm->width + x, x, y, &counters, row);
        }
    }
    integ_counters_add(&ppm->counters[worker], &counters);
}

/* ---- the radius and the per-pixel statistics ------------------------------------------------- */

/* Both index kinds set a new pixel's radius through here, so they pick the same radii. */
double ppm_radius_from_kth(const Ppm *ppm, double distance)
{
    float r = (float)fmax(fmin(distance, ppm->r0), 1e-3 * ppm->r0);
    if ((double)r > distance) {
        r = nextafterf(r, 0.0f);
    }
    return (double)r;
}

static int compare_counts(const void *a, const void *b)
{
    int x = *(const int *)a;
    int y = *(const int *)b;
    return (x > y) - (x < y);
}

/* The count an ascending sort of counts[0 .. n) (each >= 0, n > rank) would put at index
 * `rank`: from a histogram when that count is below PPM_COUNT_BINS - 1, by the sort otherwise
 * (counts is then sorted). */
static int count_at_rank(int *counts, size_t n, size_t rank)
{
    size_t bins[PPM_COUNT_BINS] = {0};
    for (size_t i = 0; i < n; i++) {
        bins[counts[i] < PPM_COUNT_BINS - 1 ? counts[i] : PPM_COUNT_BINS - 1]++;
    }
    size_t below = 0;   /* counts smaller than b */
    for (int b = 0; b < PPM_COUNT_BINS - 1; b++) {
        below += bins[b];
        if (below > rank) {
            return b;
        }
    }
    qsort(counts, n, sizeof(int), compare_counts);
    return counts[rank];
}

/* The median of the counts of the pixels that have one (-1: no new hit point at that pixel),
 * within [PPM_MIN_RADIUS_PHOTONS, PPM_MAX_RADIUS_PHOTONS]. */
void ppm_choose_k(Ppm *ppm, size_t pixels)
{
    size_t valid = 0;
    for (size_t i = 0; i < pixels; i++) {
        if (ppm->crowd[i] >= 0) {
            ppm->crowd[valid++] = ppm->crowd[i];
        }
    }
    if (valid > 0) {
        int median = count_at_rank(ppm->crowd, valid, valid / 2);
        double k = ceil(ppm->radius_adapt * (double)median);
        ppm->radius_photons = (int)fmin(fmax(k, PPM_MIN_RADIUS_PHOTONS), PPM_MAX_RADIUS_PHOTONS);
    }
}

void ppm_update_pixel(const Ppm *ppm, PixelStat *stat, const double phi[3], double mean_m,
                      double radius)
{
    if (!(isfinite(phi[0]) && isfinite(phi[1]) && isfinite(phi[2]))) {
        return;
    }
    if (ppm->job->options->radius_schedule == RADIUS_GLOBAL) {
        double area = (double)PI_F * radius * radius;
        for (int c = 0; c < 3; c++) {
            stat->gather.tau[c] += phi[c] / area;
        }
    } else {
        ppm_progressive_update(&stat->gather, phi, mean_m, (double)ppm->job->options->alpha);
    }
}

/* ---- the pass -------------------------------------------------------------------------------- */

/* Whether passes index their hit points (ppm_deposit.c) rather than their photon records
 * (ppm_gather.c): render.ppm_index; auto takes the hit points where the photons per pass are at
 * least PPM_HIT_INDEX_PHOTONS times the pixels, the photon records elsewhere. The photon index
 * is faster once the hit points are many (a photon's deposit costs a few cache misses in a
 * large grid, a hit point's gather reads runs of records); with few hit points the two are
 * about as fast and the hit-point index needs far less memory, since it stores no records
 * (docs/measurements.md, ppm index). Both bound their memory by batches. A function of the
 * options alone: a render decides once (ppm_render creates that kind), and every range of it
 * alike. */
static bool index_hit_points(const Ppm *ppm)
{
    switch (ppm->job->options->ppm_index) {
    case PPM_INDEX_HIT_POINTS:
        return true;
    case PPM_INDEX_PHOTONS:
        return false;
    case PPM_INDEX_AUTO:
    case PPM_INDEX_COUNT:
        break;
    }
    double pixels = (double)ppm->width * (double)ppm->height;
    return (double)ppm->job->options->photons >= PPM_HIT_INDEX_PHOTONS * pixels;
}

PlookKind ppm_lookup_kind(const RenderOptions *options)
{
    switch (options->ppm_lookup) {
    case PPM_LOOKUP_FLANN:
        return PLOOK_FLANN;
    case PPM_LOOKUP_GRID:
    case PPM_LOOKUP_COUNT:
        break;
    }
    return PLOOK_GRID;
}

/* The pass's camera splats into the pixels, chunk by chunk in chunk order (the same sums for
 * any thread count); their memory into *bytes. False (with ppm->failed and a Diag error) when a
 * chunk ran out of memory. */
static bool add_splats(Ppm *ppm, size_t *bytes)
{
    for (int c = 0; c < ppm->chunk_count; c++) {
        const SplatList *list = &ppm->splats[c];
        if (list->failed) {
            ppm->failed = true;
            return diag_runtime(ppm->diag, NULL, "out of memory connecting caustics to the "
                                "camera");
        }
        *bytes += sizeof(CameraSplat) * (size_t)list->capacity;
        for (int k = 0; k < list->count; k++) {
            const CameraSplat *sp = &list->splats[k];
            double *sum = ppm->connected + 3 * (size_t)sp->pixel;
            for (int ch = 0; ch < 3; ch++) {
                sum[ch] += (double)sp->xyz[ch];
            }
        }
    }
    return true;
}

static void ppm_pass(void *ctx, int pass)
{
    Ppm *ppm = ctx;
    if (ppm->failed) {
        return;
    }
    const RenderJob *job = ppm->job;
    ppm->pass = pass;
    float u[SPEC_MAX_LANES];
    /* One bundle per pass, shared by its eye paths and photons: point `pass` of one sequence,
     * in the dimensions that follow the eye paths' pixel position (as in pt). Eye path and
     * wavelengths take point `pass` of their sequences, so with the same dimensions the
     * pixel position and the wavelengths would be one permutation of each other: each
     * stratified, the pair not, and the emission at a light's edge would converge only as
     * fast as independent samples. */
    Sampler smp = sampler_init(job->options->sampler,
                               integ_sequence_seed(job, 0, INTEG_STREAM_WAVELENGTHS),
                               (uint64_t)pass,
                               rng_seed(job->options->seed, (uint64_t)pass, 0,
                                        PPM_STREAM_WAVELENGTHS),
                               0, NULL);
    wl_uniforms(&job->sampler, job->options->seed, 0, (uint64_t)pass, &smp,
                SAMPLE_DIM_CAMERA_END, u);
    wl_sample(&job->sampler, u, &ppm->wl);
    sampler_points((uint32_t)pass, ppm->eye_points);
    if (job->options->radius_schedule == RADIUS_GLOBAL) {
        ppm->pass_radius = ppm_global_radius(ppm->r0, pass, (double)job->options->alpha);
    }

    par_for(job->pool, ppm->height, PPM_ROWS_PER_CHUNK, eye_rows, ppm);
    if (par_cancelled(job->pool)) {
        return;   /* rows were skipped: the pass loop restores the last whole pass */
    }
    size_t lane_hit_count = 0;
    for (int y = 0; y < ppm->height; y++) {
        if (ppm->lane_hits[y].failed) {
            ppm->failed = true;
            diag_runtime(ppm->diag, NULL, "out of memory storing split eye paths' hit points");
            return;
        }
        lane_hit_count += (size_t)ppm->lane_hits[y].count;
    }
    size_t bytes = (size_t)ppm->width * (size_t)ppm->height *
                       (sizeof(HitPoint) + sizeof(PixelStat) + sizeof(float) * (size_t)ppm->lanes +
                        (ppm->connected ? 3 * sizeof(double) : 0)) +
                   lane_hit_count * (sizeof(int) + sizeof(HitPoint) + sizeof(float));
    size_t index_bytes = 0;
    if (ppm->deposit) {
        ppm->hit_index_passes++;
        if (!ppm_deposit_pass(ppm->deposit, lane_hit_count, &index_bytes)) {
            return;
        }
    } else if (!ppm_gather_pass(ppm->gather, &index_bytes)) {
        return;
    }
    if (ppm->splats && !add_splats(ppm, &bytes)) {
        return;
    }
    bytes += index_bytes;
    if (bytes > ppm->peak_bytes) {
        ppm->peak_bytes = bytes;
    }
}

static void ppm_resolve(void *ctx, Image *image)
{
    const Ppm *ppm = ctx;
    int passes = ppm->pass + 1 - ppm->job->options->first_pass;
    bool global = ppm->job->options->radius_schedule == RADIUS_GLOBAL;
    double photons = (double)ppm->job->options->photons;
    for (int i = 0; i < ppm->width * ppm->height; i++) {
        const PixelStat *s = &ppm->stats[i];
        for (int c = 0; c < 3; c++) {
            double indirect;
            if (global) {
                indirect = s->gather.tau[c] / (photons * passes);
            } else if (s->gather.radius > 0.0) {
                double area = (double)PI_F * s->gather.radius * s->gather.radius;
                indirect = s->gather.tau[c] / (area * (double)ppm->photons_emitted);
            } else {
                indirect = 0.0;   /* no hit point yet */
            }
            double connected = ppm->connected && ppm->photons_emitted > 0
                                   ? ppm->connected[3 * (size_t)i + (size_t)c] /
                                         (double)ppm->photons_emitted
                                   : 0.0;
            double v = s->direct[c] / passes + indirect + connected;
            image->xyz[3 * (size_t)i + (size_t)c] = isfinite(v) ? (float)v : 0.0f;
        }
    }
}

/* The default initial radius: 3 pixel footprints at the distance from the camera to the centre
 * of the scene's bounds, kept within [1e-5, 0.05] of the bounds' diagonal. */
static double default_radius(const RenderJob *job)
{
    Vec3 lo, hi;
    if (!scene_bounds(job->scene, &lo, &hi)) {
        return 1.0;
    }
    double diagonal = (double)v3_length(v3_sub(hi, lo));
    Vec3 centre = v3_scale(v3_add(lo, hi), 0.5f);
    double distance = (double)v3_length(v3_sub(centre, job->camera.origin));
    double footprint = 2.0 * distance * (double)job->camera.tan_half_x / job->camera.width;
    double r = 3.0 * footprint;
    return fmin(fmax(r, 1e-5 * diagonal), 0.05 * diagonal);
}

/* ---- the checkpoint -------------------------------------------------------------------------- */

/* Everything of a render that outlives a pass, apart from the per-pixel statistics. */
typedef struct PpmScalars {
    int64_t pass;                /* the last pass done (first_pass - 1: none) */
    uint64_t photons_emitted;
    double pass_radius;
    double lookup_seconds;
    uint64_t peak_bytes;
    int64_t radius_photons;      /* the adaptive radius's K, chosen in the first pass */
    int64_t hit_index_passes;
} PpmScalars;

/* The one place that says what a checkpoint of photon mapping holds: the per-pixel statistics
 * (N, R, tau, the direct sums; R = 0 until a pixel's first hit point) and, where caustics are
 * connected, the connected sums, the adaptive radius's K,
 * the pass index (the position in every sequence: wavelengths,
 * eye paths and photons are functions of it), the photon totals and the counters. Hit points
 * and photons live within a pass and are not saved. */
static void ppm_state_save(void *ctx, RenderState *state)
{
    const Ppm *ppm = ctx;
    PpmScalars sc = {ppm->pass, ppm->photons_emitted, ppm->pass_radius,
                     ppm->lookup_seconds, (uint64_t)ppm->peak_bytes, ppm->radius_photons,
                     ppm->hit_index_passes};
    size_t pixels = (size_t)ppm->width * (size_t)ppm->height;
    render_state_put(state, "ppm.pixels", ppm->stats, pixels * sizeof(PixelStat));
    render_state_put(state, "ppm.scalars", &sc, sizeof(sc));
    if (ppm->connected) {
        render_state_put(state, "ppm.connected", ppm->connected, 3 * pixels * sizeof(double));
    }
    integ_save_counters(ppm->counters, par_thread_count(ppm->job->pool), "ppm.counters", state);
}

static bool ppm_state_load(void *ctx, const RenderState *state, Diag *diag)
{
    Ppm *ppm = ctx;
    PpmScalars sc;
    size_t pixels = (size_t)ppm->width * (size_t)ppm->height;
    if (!render_state_get(state, "ppm.pixels", ppm->stats, pixels * sizeof(PixelStat), diag) ||
        !render_state_get(state, "ppm.scalars", &sc, sizeof(sc), diag) ||
        (ppm->connected && !render_state_get(state, "ppm.connected", ppm->connected,
                                             3 * pixels * sizeof(double), diag)) ||
        !integ_load_counters(ppm->counters, par_thread_count(ppm->job->pool), "ppm.counters",
                             state, diag)) {
        return false;
    }
    ppm->pass = (int)sc.pass;
    ppm->photons_emitted = sc.photons_emitted;
    ppm->pass_radius = sc.pass_radius;
    ppm->lookup_seconds = sc.lookup_seconds;
    ppm->peak_bytes = (size_t)sc.peak_bytes;
    ppm->radius_photons = (int)sc.radius_photons;
    ppm->hit_index_passes = sc.hit_index_passes;
    return true;
}

static void ppm_free(Ppm *ppm)
{
    for (int c = 0; c < ppm->chunk_count && ppm->splats; c++) {
        free(ppm->splats[c].splats);
    }
    free(ppm->splats);
    free(ppm->connected);
    ppm_gather_destroy(ppm->gather);
    ppm_deposit_destroy(ppm->deposit);
    free(ppm->counters);
    free(ppm->stats);
    free(ppm->hits);
    free(ppm->hp_response);
    for (int y = 0; y < ppm->height && ppm->lane_hits; y++) {
        free(ppm->lane_hits[y].pixel);
        free(ppm->lane_hits[y].hp);
        free(ppm->lane_hits[y].response);
    }
    free(ppm->lane_hits);
}

bool ppm_render(const RenderJob *job, Image *image, RenderStats *stats, Diag *diag)
{
    if (job->lattice.step > 1) {
        /* The eye pass, the hit points' index and the initial radius's footprint are the
         * whole frame's; only pt's pilot renders a lattice (wl_pilot.c). */
        return diag_runtime(diag, NULL, "ppm renders every pixel (a pixel lattice is pt's)");
    }
    int workers = par_thread_count(job->pool);
    Ppm ppm;
    memset(&ppm, 0, sizeof(ppm));
    ppm.job = job;
    ppm.diag = diag;
    ppm.width = job->camera.width;
    ppm.height = job->camera.height;
    ppm.lanes = job->sampler.lane_count;
    size_t pixels = (size_t)ppm.width * (size_t)ppm.height;
    int64_t chunks = (job->options->photons + PPM_PHOTON_CHUNK - 1) / PPM_PHOTON_CHUNK;
    ppm.chunk_count = (int)chunks;
    ppm.stats = calloc(pixels, sizeof(PixelStat));
    ppm.hits = calloc(pixels, sizeof(HitPoint));
    ppm.hp_response = calloc(pixels * (size_t)ppm.lanes, sizeof(float));
    ppm.lane_hits = calloc((size_t)ppm.height, sizeof(LaneHits));
    ppm.counters = calloc((size_t)workers, sizeof(PathCounters));
    ppm.connect_caustics = job->options->ppm_caustics == PPM_CAUSTICS_CONNECT &&
                           scene_has_specular(job->scene);
    if (ppm.connect_caustics) {
        ppm.splats = calloc((size_t)ppm.chunk_count, sizeof(SplatList));
        ppm.connected = calloc(3 * pixels, sizeof(double));
    }
    if (!ppm.stats || !ppm.hits || !ppm.hp_response || !ppm.lane_hits || !ppm.counters ||
        (ppm.connect_caustics && (!ppm.splats || !ppm.connected))) {
        ppm_free(&ppm);
        return diag_runtime(diag, NULL, "out of memory for photon mapping at %dx%d",
                            ppm.width, ppm.height);
    }
    if (index_hit_points(&ppm)) {
        ppm.deposit = ppm_deposit_create(&ppm, diag);
    } else {
        ppm.gather = ppm_gather_create(&ppm, diag);
    }
    if (!ppm.deposit && !ppm.gather) {
        ppm_free(&ppm);
        return false;
    }
    ppm.r0 = job->options->radius > 0.0f ? (double)job->options->radius : default_radius(job);
    /* A radius of 0 is set at the pixel's first hit point (ppm_radius_from_kth). */
    bool derived = job->options->radius <= 0.0f &&
                   job->options->radius_schedule == RADIUS_PROGRESSIVE;
    ppm.radius_adapt = derived ? (double)job->options->radius_adapt : 0.0;
    ppm.pass = job->options->first_pass - 1;
    PassLoop loop = {ppm_pass, ppm_resolve, ppm_state_save, ppm_state_load, &ppm,
                     job->options->first_pass, job->options->passes, pixels,
                     (uint64_t)job->options->photons};
    bool ok = integ_run_passes(job, &loop, stats, diag);
    ok = ok && !ppm.failed;
    integ_counters_into_stats(ppm.counters, workers, stats);
    stats->photons = ppm.photons_emitted;
    stats->lookup_seconds = ppm.lookup_seconds;
    stats->hit_index_passes = (int)ppm.hit_index_passes;
    stats->initial_radius = ppm.r0;
    stats->final_min_radius = ppm.pass_radius;
    if (job->options->radius_schedule == RADIUS_PROGRESSIVE && stats->passes > 0) {
        stats->final_min_radius = ppm.r0;
        for (size_t i = 0; i < pixels; i++) {
            if (ppm.stats[i].gather.radius > 0.0) {
                stats->final_min_radius =
                    fmin(stats->final_min_radius, ppm.stats[i].gather.radius);
            }
        }
    }
    stats->bytes_per_hit_point =
        sizeof(HitPoint) + sizeof(PixelStat) + sizeof(float) * (size_t)ppm.lanes +
        (ppm.connected ? 3 * sizeof(double) : 0);
    stats->bytes_per_photon =
        ppm_gather_bytes_per_photon(ppm.lanes, ppm_lookup_kind(job->options));
    stats->peak_bytes = ppm.peak_bytes;
    if (ok && stats->passes > 0) {
        ppm_resolve(&ppm, image);
    }
    ppm_free(&ppm);
    return ok;
}
