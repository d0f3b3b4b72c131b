/* Progressive photon mapping (Hachisuka, Ogaki and Jensen 2008) in its stochastic per-pass form
 * (Hachisuka and Jensen 2009), with the global radius schedule of Knaus and Zwicker 2011 as an
 * option. Every pass:
 *   1. draws the pass's wavelength bundle (the paper re-samples wavelengths every pass): eye
 *      paths and photons of a pass share it, so a photon's lanes meet a hit point's lanes;
 *   2. traces one eye path per pixel (jittered) through specular chains (integ_follow, shared
 *      with pt) to its first non-specular hit, the pixel's hit point, adding emission seen
 *      directly or through specular surfaces; at a dispersive interface the eye path splits as
 *      pt's does (one single-lane path per lane up to 16 lanes, else one lane chosen by
 *      contribution with weight 1/p), each lane path with its own hit point;
 *   3. traces `photons` photons from the lights (chosen by power) with Russian roulette,
 *      storing one record at every non-specular hit; at a dispersive interface a photon splits
 *      by spectrum.h's policy (every lane up to 16 lanes, else one chosen lane);
 *   4. hands the pass's photon positions to the photon lookup (photon_lookup.h), which indexes
 *      them, and, in parallel over pixels (one writer each), gathers the photons within the
 *      pixel's radius:
 *          progressive:  N <- N + alpha M,  R <- R sqrt((N + alpha M) / (N + M)),
 *                        tau <- (tau + Phi) (N + alpha M) / (N + M)
 *          global:       one radius r_i = r_1 i^((alpha - 1)/2) for pass i; each pass adds its
 *                        own estimate Phi / (pi r_i^2 photons)
 *      with Phi = sum over the photons of f * power, turned into XYZ with the pass's lane
 *      weights (so accumulators never mix wavelengths of different passes).
 * Pixel value: direct / P + tau / (pi R^2 N_emitted) (progressive) or the mean of the pass
 * estimates (global). Accumulators are double, photon counts 64-bit. Photons are traced in
 * fixed chunks whose records are numbered in chunk order (the global photon index), and the
 * lookup returns the photons within a radius in ascending global index, the order they are
 * summed in, so the image is bit-identical for any thread count. */

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "diag.h"
#include "film.h"
#include "image.h"
#include "integrator.h"
#include "parallel.h"
#include "photon_lookup.h"
#include "render_state.h"
#include "rng.h"
#include "scene.h"

#define PPM_PHOTON_CHUNK 4096
#define PPM_ROWS_PER_CHUNK 1
/* Bounds of initial_radius's K. At least 16 photons keep a first gather's noise moderate. At
 * most 256: a pixel's error per pass is mostly its eye path's (one jittered hit point), so
 * thousands of photons per gather buy little and cost a gather per photon. Measured on cornell
 * at 64x48, 20 passes of 200 000 photons, spectral:16, one thread: K <= 4096 took 54.9 CPU s
 * for RMSE 0.0273, 1024 40.3 s / 0.0273, 256 30.1 s / 0.0284, 64 26.9 s / 0.0329; error x
 * sqrt(time) is lowest at 256 (0.156 against 0.202 at 4096: 1.7x sooner to equal error). */
#define PPM_MIN_RADIUS_PHOTONS 16.0
#define PPM_MAX_RADIUS_PHOTONS 256.0

/* Streams of random numbers (the third seed index keeps them apart). */
enum { STREAM_WAVELENGTHS = 0, STREAM_EYE = 1, STREAM_PHOTON = 2 };

typedef struct PixelStat {
    double n;            /* accumulated photon count N (progressive) */
    double radius;       /* R (progressive) */
    double tau[3];       /* flux, XYZ (progressive: tau; global: sum of pass estimates) */
    double direct[3];    /* emission seen directly or through specular chains, summed */
} PixelStat;

/* A pixel's visible point of the current pass. Its per-lane response (throughput times the
 * Lambertian f, including any split weight) is hp_response[pixel * lanes + i]. */
typedef struct HitPoint {
    bool valid;
    int lane;            /* -1: every lane of the pass bundle; otherwise the one lane kept */
    Vec3 p;
    Vec3 n;              /* unit normal on the eye's side */
} HitPoint;

/* The further hit points of one row's split eye paths. An eye path that splits at a dispersive
 * interface into single-lane paths (spectrum.h's policy: every lane up to 16 lanes) has one hit
 * point per lane: the first is the pixel's HitPoint, the others are appended here, in pixel
 * order (a row is traced left to right by one worker), each with its one lane's response. */
typedef struct LaneHits {
    int count, capacity;
    int *pixel;
    HitPoint *hp;
    float *response;
    bool failed;         /* out of memory (reported after the pass) */
} LaneHits;

/* One stored photon; its position is in the chunk's positions (3 floats), its per-lane power
 * in the chunk's powers (lanes floats, split weights included). Kept small: with 10^6 photons
 * a pass and ~12 records per photon in a white room, every byte is 12 MB. */
typedef struct PhotonInfo {
    int16_t wi[2];       /* toward where it came from, octahedral encoding (~1e-4 rad) */
    int16_t lane;        /* -1: every lane; otherwise the one lane it carries */
} PhotonInfo;

/* Octahedral encoding of a unit vector into two signed 16-bit numbers (Cigolle et al. 2014). */
static void encode_direction(Vec3 d, int16_t out[2])
{
    float l1 = fabsf(d.x) + fabsf(d.y) + fabsf(d.z);
    float u = d.x / l1;
    float v = d.y / l1;
    if (d.z < 0.0f) {
        float su = u >= 0.0f ? 1.0f : -1.0f;
        float sv = v >= 0.0f ? 1.0f : -1.0f;
        float nu = (1.0f - fabsf(v)) * su;
        float nv = (1.0f - fabsf(u)) * sv;
        u = nu;
        v = nv;
    }
    out[0] = (int16_t)lrintf(clampf(u, -1.0f, 1.0f) * 32767.0f);
    out[1] = (int16_t)lrintf(clampf(v, -1.0f, 1.0f) * 32767.0f);
}

static Vec3 decode_direction(const int16_t in[2])
{
    float u = (float)in[0] / 32767.0f;
    float v = (float)in[1] / 32767.0f;
    Vec3 d = v3(u, v, 1.0f - fabsf(u) - fabsf(v));
    if (d.z < 0.0f) {
        float x = (1.0f - fabsf(v)) * (u >= 0.0f ? 1.0f : -1.0f);
        float y = (1.0f - fabsf(u)) * (v >= 0.0f ? 1.0f : -1.0f);
        d.x = x;
        d.y = y;
    }
    return v3_normalize(d);
}

typedef struct PhotonChunk {
    int count, capacity;
    float *positions;
    PhotonInfo *info;
    float *powers;
    bool failed;         /* out of memory while tracing (reported after the pass) */
} PhotonChunk;

typedef struct Ppm {
    const RenderJob *job;
    int width, height, lanes;
    PixelStat *stats;
    HitPoint *hits;
    float *hp_response;
    LaneHits *lane_hits;         /* one per row */
    PhotonChunk *chunks;
    int chunk_count;
    int *chunk_start;            /* first global photon index of each chunk (+ the total) */
    int photon_count;
    PhotonLookup *lookup;        /* the pass's photon positions, by global photon index */
    PlookScratch **scratch;      /* one per worker */
    PathCounters *counters;      /* one per worker */
    Wavelengths wl;              /* the pass's bundle */
    uint32_t eye_points[SOBOL_DIMS];  /* the pass's unscrambled Sobol' points (eye paths) */
    double r0;                   /* initial radius (progressive with radius_photons: the
                                    largest initial radius) */
    double radius_adapt;         /* radius_adapt option; 0: every pixel starts at r0 */
    int radius_photons;          /* K of initial_radius; 0: not chosen yet, or no adaptation */
    int *crowd;                  /* choose_radius_photons' per-pixel counts (its own buffer) */
    double pass_radius;          /* global schedule: this pass's radius */
    int pass;
    uint64_t photons_emitted;
    uint64_t photons_stored;
    double lookup_seconds;
    size_t peak_bytes;
    bool failed;
    Diag *diag;
} Ppm;

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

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
                       const Bsdf *bsdf, const Spec *beta, LaneHits *row)
{
    HitPoint point = {true, lane, hit->p, bsdf->frame.n};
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
    Hit hit;
    Bsdf bsdf;
    PathEvent event = integ_follow(job, wl, &st, beta, known, TRANSPORT_RADIANCE, smp, &hit,
                                   &bsdf, &L, counters);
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
        /* Direct light by light sampling: photons that arrive straight from a light are not
         * stored, so this sample is the hit point's whole direct term (no MIS). */
        integ_sample_light(job, wl, &hit, &bsdf, v3_neg(st.dir), beta, smp, st.depth, false,
                           counters, &L);
    }
    add_direct(&ppm->stats[pixel], wl, &L);
    if (event == PATH_SURFACE) {
        record_hit(ppm, pixel, lane, scale, &hit, &bsdf, beta, row);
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
                               rng_seed(job->options->seed, (uint64_t)pixel, pass, STREAM_EYE),
                               SAMPLE_DIM_CAMERA_END, ppm->eye_points);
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

static void eye_rows(void *ctx, int begin, int end, int worker)
{
    Ppm *ppm = ctx;
    for (int y = begin; y < end; y++) {
        LaneHits *row = &ppm->lane_hits[y];
        row->count = 0;
        for (int x = 0; x < ppm->width; x++) {
            eye_path(ppm, y * ppm->width + x, x, y, &ppm->counters[worker], row);
        }
    }
}

/* ---- photon pass ------------------------------------------------------------------------------ */

static bool chunk_reserve(PhotonChunk *c, int lanes)
{
    if (c->count < c->capacity && c->positions) {
        return true;
    }
    int capacity = c->capacity > c->count ? c->capacity : (c->capacity ? 2 * c->capacity : 1024);
    float *positions = realloc(c->positions, sizeof(float) * 3 * (size_t)capacity);
    if (positions) {
        c->positions = positions;
    }
    PhotonInfo *info = realloc(c->info, sizeof(PhotonInfo) * (size_t)capacity);
    if (info) {
        c->info = info;
    }
    float *powers = realloc(c->powers, sizeof(float) * (size_t)lanes * (size_t)capacity);
    if (powers) {
        c->powers = powers;
    }
    if (!positions || !info || !powers) {
        c->failed = true;
        return false;
    }
    c->capacity = capacity;
    return true;
}

/* Give back what doubling left unused in the info and power arrays, which stay in memory until
 * the gather (the slack of hundreds of chunks adds up). All or nothing: on a failed allocation
 * the larger arrays are kept. Positions are freed after the pass's concatenation anyway. */
static void chunk_shrink(PhotonChunk *c, int lanes)
{
    if (c->failed || c->count == c->capacity || c->count == 0) {
        return;
    }
    PhotonInfo *info = malloc(sizeof(PhotonInfo) * (size_t)c->count);
    float *powers = malloc(sizeof(float) * (size_t)lanes * (size_t)c->count);
    float *positions = malloc(sizeof(float) * 3 * (size_t)c->count);
    if (!info || !powers || !positions) {
        free(info);
        free(powers);
        free(positions);
        return;
    }
    memcpy(info, c->info, sizeof(PhotonInfo) * (size_t)c->count);
    memcpy(powers, c->powers, sizeof(float) * (size_t)lanes * (size_t)c->count);
    memcpy(positions, c->positions, sizeof(float) * 3 * (size_t)c->count);
    free(c->info);
    free(c->powers);
    free(c->positions);
    c->info = info;
    c->powers = powers;
    c->positions = positions;
    c->capacity = c->count;
}

static void store_photon(PhotonChunk *c, int lanes, const Hit *hit, Vec3 dir, int lane,
                         const Spec *power)
{
    if (c->failed || !chunk_reserve(c, lanes)) {
        return;
    }
    int k = c->count++;
    c->positions[3 * k + 0] = hit->p.x;
    c->positions[3 * k + 1] = hit->p.y;
    c->positions[3 * k + 2] = hit->p.z;
    encode_direction(v3_neg(dir), c->info[k].wi);
    c->info[k].lane = (int16_t)lane;
    float *dst = c->powers + (size_t)k * (size_t)lanes;
    if (lane < 0) {
        for (int i = 0; i < lanes; i++) {
            dst[i] = power->v[i];
        }
    } else {
        for (int i = 0; i < lanes; i++) {
            dst[i] = i == lane ? power->v[0] : 0.0f;
        }
    }
}

static void trace_photon(Ppm *ppm, PhotonChunk *chunk, const Wavelengths *wl, int lane,
                         PathState st, Spec *power, const Hit *known, Sampler *smp,
                         PathCounters *counters);

/* A photon bundle at a dispersive interface: every lane (small bundles) or one lane by
 * contribution goes on alone. */
static void split_photon(Ppm *ppm, PhotonChunk *chunk, const Hit *hit, const PathState *st,
                         const Spec *power, Sampler *smp, PathCounters *counters)
{
    const Wavelengths *wl = &ppm->wl;
    counters->splits++;
    WlSplit plan;
    if (!wl_split_plan(wl, power, smp, st->depth, &plan)) {
        return;
    }
    Wavelengths one;
    Spec p;
    for (int lane = plan.first; lane <= plan.last; lane++) {
        if (power->v[lane] == 0.0f) {
            continue;
        }
        /* The gather weighs photons with the pass bundle's weights: the pick's 1/p goes into
         * the power. */
        wl_single_lane(wl, lane, 1.0f, &one);
        spec_single_lane(&p, power, lane, plan.scale);
        trace_photon(ppm, chunk, &one, lane, *st, &p, hit, smp, counters);
    }
}

/* Follow a photon (power per lane in `power`, consumed), storing a record at every non-specular
 * hit. `lane` >= 0 marks a single-lane photon after a split. */
static void trace_photon(Ppm *ppm, PhotonChunk *chunk, const Wavelengths *wl, int lane,
                         PathState st, Spec *power, const Hit *known, Sampler *smp,
                         PathCounters *counters)
{
    const RenderJob *job = ppm->job;
    Spec weight;
    for (;;) {
        Hit hit;
        Bsdf bsdf;
        PathEvent event = integ_follow(job, wl, &st, power, known, TRANSPORT_IMPORTANCE, smp,
                                       &hit, &bsdf, NULL, counters);
        known = NULL;
        if (event == PATH_END) {
            return;
        }
        if (event == PATH_SPLIT) {
            split_photon(ppm, chunk, &hit, &st, power, smp, counters);
            return;
        }
        /* With direct light sampled at the hit points, a photon counts from its second vertex
         * on (after a specular bounce too: caustics come only from photons). */
        if (st.depth > 0 || ppm->job->options->ppm_direct == PPM_DIRECT_PHOTONS) {
            store_photon(chunk, ppm->lanes, &hit, st.dir, lane, power);
        }
        Vec3 wo = v3_neg(st.dir);
        float u1;
        float u2;
        sampler_vertex2(smp, st.depth, SLOT_BSDF_U, &u1, &u2);
        BsdfSample bs;
        if (!mat_sample(&bsdf, wo, u1, u2, TRANSPORT_IMPORTANCE, &bs, &weight) ||
            !integ_continue(&st, power, &hit, &bs, &weight, smp)) {
            return;
        }
    }
}

static void photon_chunks(void *ctx, int begin, int end, int worker)
{
    Ppm *ppm = ctx;
    const RenderJob *job = ppm->job;
    const LightSet *lights = &job->lights;
    int64_t total = job->options->photons;
    uint64_t sequence = integ_sequence_seed(job, (uint64_t)ppm->pass, INTEG_STREAM_PHOTON);
    for (int c = begin; c < end; c++) {
        PhotonChunk *chunk = &ppm->chunks[c];
        chunk->count = 0;
        int64_t first = (int64_t)c * PPM_PHOTON_CHUNK;
        int64_t last = first + PPM_PHOTON_CHUNK < total ? first + PPM_PHOTON_CHUNK : total;
        /* After a failed allocation the pass fails (number_photons): the chunk's other photons
         * would each retry it, so they are not traced. */
        for (int64_t j = first; j < last && !chunk->failed; j++) {
            /* Photon j of the pass is point j of the pass's own scrambled sequence. */
            Sampler smp = sampler_init(job->options->sampler, sequence, (uint64_t)j,
                                       rng_seed(job->options->seed, (uint64_t)ppm->pass,
                                                (uint64_t)j, STREAM_PHOTON),
                                       SAMPLE_DIM_PHOTON_END, NULL);
            float us = sampler_get(&smp, SAMPLE_DIM_PHOTON_LIGHT);
            float u1;
            float u2;
            sampler_get2(&smp, SAMPLE_DIM_PHOTON_POINT, &u1, &u2);
            float u3;
            float u4;
            sampler_get2(&smp, SAMPLE_DIM_PHOTON_DIR, &u3, &u4);
            EmissionSample es;
            if (!light_sample_emission(lights, us, u1, u2, u3, u4, &es)) {
                continue;
            }
            Spec power;
            if (es.emitter >= 0) {
                light_emission(lights, es.emitter, &job->curves, &ppm->wl, &power);
            } else {
                light_background(lights, &job->curves, &ppm->wl, &power);
            }
            spec_scale(&power, es.power_scale);
            Vec3 origin = v3_madd(es.origin, es.normal, es.offset);
            trace_photon(ppm, chunk, &ppm->wl, -1, integ_path_start(origin, es.dir), &power,
                         NULL, &smp, &ppm->counters[worker]);
        }
        chunk_shrink(chunk, ppm->lanes);
    }
}

/* Number the pass's photon records in chunk order (deterministic for any thread count) and
 * hand their positions to the lookup in that order; the rest of each record stays in its
 * chunk. */
static bool number_photons(Ppm *ppm)
{
    int total = 0;
    for (int c = 0; c < ppm->chunk_count; c++) {
        if (ppm->chunks[c].failed) {
            return diag_runtime(ppm->diag, NULL, "out of memory storing photons");
        }
        if (ppm->chunks[c].count > INT32_MAX - total) {
            return diag_runtime(ppm->diag, NULL, "more than 2^31 photon records in a pass");
        }
        ppm->chunk_start[c] = total;
        total += ppm->chunks[c].count;
    }
    ppm->chunk_start[ppm->chunk_count] = total;
    float *positions = plook_fill(ppm->lookup, total, ppm->diag);
    if (!positions) {
        return false;
    }
    for (int c = 0; c < ppm->chunk_count; c++) {
        PhotonChunk *chunk = &ppm->chunks[c];
        if (chunk->count > 0) {
            memcpy(positions + 3 * (size_t)ppm->chunk_start[c], chunk->positions,
                   sizeof(float) * 3 * (size_t)chunk->count);
        }
        /* The chunk's positions are no longer needed: release them now, so the pass's peak
         * holds one copy. Info and powers stay (the gather reads them in place). */
        free(chunk->positions);
        chunk->positions = NULL;
    }
    ppm->photon_count = total;
    return true;
}

/* The chunk holding global photon index j, given that it is chunk `lo` or a later one (binary
 * search over chunk_start from `lo`). */
static int chunk_of(const Ppm *ppm, int j, int lo)
{
    int hi = ppm->chunk_count;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (ppm->chunk_start[mid] <= j) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

/* ---- gather and progressive update ------------------------------------------------------------ */

/* A pixel's radius, set at its first hit point: the distance to the K-th nearest photon of this
 * pass (K = ppm->radius_photons, chosen by choose_radius_photons), at most the footprint radius
 * r0 and at least r0 / 1000; r0 itself when K is 0. Where photons crowd (a caustic's focus) the
 * gather starts small, so its blur is small; elsewhere it starts at r0. The K-th photon lies on
 * the radius and is not counted (strictly within), so this pass's estimate is the (K - 1) /
 * area one, unbiased for a uniform density. */
static bool initial_radius(const Ppm *ppm, const HitPoint *hp, PixelStat *stat,
                           PlookScratch *scratch)
{
    double distance = INFINITY;
    float q[3] = {hp->p.x, hp->p.y, hp->p.z};
    if (ppm->radius_photons > 0 &&
        !plook_kth_distance(ppm->lookup, q, ppm->radius_photons, (float)ppm->r0, scratch,
                            &distance)) {
        return false;
    }
    stat->radius = fmax(fmin(distance, ppm->r0), 1e-3 * ppm->r0);
    return true;
}

/* Photons within r0 of each new hit point (one whose pixel has no radius yet; -1 elsewhere). */
static void count_rows(void *ctx, int begin, int end, int worker)
{
    Ppm *ppm = ctx;
    for (int y = begin; y < end; y++) {
        for (int x = 0; x < ppm->width; x++) {
            int pixel = y * ppm->width + x;
            const HitPoint *hp = &ppm->hits[pixel];
            ppm->crowd[pixel] = -1;
            if (!hp->valid || ppm->stats[pixel].radius != 0.0) {
                continue;
            }
            float q[3] = {hp->p.x, hp->p.y, hp->p.z};
            const int *found_index;
            int found = plook_within(ppm->lookup, q, (float)ppm->r0, ppm->scratch[worker],
                                     &found_index);
            if (found < 0) {
                ppm->failed = true;
                continue;
            }
            ppm->crowd[pixel] = found;
        }
    }
}

static int compare_counts(const void *a, const void *b)
{
    int x = *(const int *)a;
    int y = *(const int *)b;
    return (x > y) - (x < y);
}

/* K for initial_radius, fixed at the first pass with hit points: radius_adapt times the median
 * count of photons within r0 over that pass's hit points, within [PPM_MIN_RADIUS_PHOTONS,
 * PPM_MAX_RADIUS_PHOTONS]. So a pixel's first gather holds at most radius_adapt times the
 * typical pixel's photons: where photons crowd well above the image's typical density the
 * radius starts below r0, whatever the photon count per pass; and no gather starts with more
 * than 256 photons. */
static bool choose_radius_photons(Ppm *ppm)
{
    size_t pixels = (size_t)ppm->width * (size_t)ppm->height;
    ppm->crowd = malloc(sizeof(int) * pixels);
    if (!ppm->crowd) {
        return diag_runtime(ppm->diag, NULL, "out of memory choosing the initial radius");
    }
    par_for(ppm->job->pool, ppm->height, PPM_ROWS_PER_CHUNK, count_rows, ppm);
    size_t valid = 0;
    for (size_t i = 0; i < pixels; i++) {
        if (ppm->crowd[i] >= 0) {
            ppm->crowd[valid++] = ppm->crowd[i];
        }
    }
    bool ok = !ppm->failed;
    if (ok && valid > 0) {
        qsort(ppm->crowd, valid, sizeof(int), compare_counts);
        double k = ceil(ppm->radius_adapt * (double)ppm->crowd[valid / 2]);
        ppm->radius_photons = (int)fmin(fmax(k, PPM_MIN_RADIUS_PHOTONS), PPM_MAX_RADIUS_PHOTONS);
    }
    free(ppm->crowd);
    ppm->crowd = NULL;
    return ok ? true : diag_runtime(ppm->diag, NULL, "out of memory choosing the initial radius");
}

/* The photons within `radius` of one hit point: their flux toward the eye, as XYZ, added to
 * phi, and how many arrive on the eye's side (M) added to *m. resp[i] is the hit point's
 * response for pass lane i (only resp[hp->lane] is read for a single-lane hit point). False
 * when out of memory. */
static bool gather_point(const Ppm *ppm, const HitPoint *hp, const float *resp, double radius,
                         PlookScratch *scratch, PathCounters *counters, double phi[3], int *m)
{
    const Wavelengths *wl = &ppm->wl;
    float q[3] = {hp->p.x, hp->p.y, hp->p.z};
    const int *found_index;
    int found = plook_within(ppm->lookup, q, (float)radius, scratch, &found_index);
    if (found < 0) {
        return false;
    }
    counters->lookup_records += (uint64_t)found;
    /* Summed in ascending global index (the lookup's order): the same rounding for any thread
     * count. The chunk of each photon therefore only moves forward. */
    int chunk = 0;
    for (int k = 0; k < found; k++) {
        int j = found_index[k];
        chunk = chunk_of(ppm, j, chunk);
        int local = j - ppm->chunk_start[chunk];
        const PhotonInfo *info = &ppm->chunks[chunk].info[local];
        /* A photon counts where the Lambertian f is non-zero: arriving on the eye's side of
         * the surface. */
        if (v3_dot(decode_direction(info->wi), hp->n) <= 0.0f) {
            continue;
        }
        (*m)++;
        if (hp->lane >= 0 && info->lane >= 0 && hp->lane != info->lane) {
            continue;   /* different single lanes: different wavelengths */
        }
        const float *power = ppm->chunks[chunk].powers + (size_t)local * (size_t)ppm->lanes;
        int only = hp->lane >= 0 ? hp->lane : info->lane;
        int lo = only >= 0 ? only : 0;
        int hi = only >= 0 ? only + 1 : wl->count;
        counters->lanes += (uint64_t)(hi - lo);
        for (int i = lo; i < hi; i++) {
            double contribution = (double)resp[i] * (double)power[i];
            phi[0] += contribution * (double)wl->weight[i][0];
            phi[1] += contribution * (double)wl->weight[i][1];
            phi[2] += contribution * (double)wl->weight[i][2];
        }
    }
    return true;
}

static void gather_rows(void *ctx, int begin, int end, int worker)
{
    Ppm *ppm = ctx;
    const RenderJob *job = ppm->job;
    PlookScratch *scratch = ppm->scratch[worker];
    bool global = job->options->radius_schedule == RADIUS_GLOBAL;
    double alpha = (double)job->options->alpha;
    for (int y = begin; y < end; y++) {
        const LaneHits *row = &ppm->lane_hits[y];
        int next = 0;   /* the row's next further hit point */
        for (int x = 0; x < ppm->width; x++) {
            int pixel = y * ppm->width + x;
            const HitPoint *hp = &ppm->hits[pixel];
            PixelStat *stat = &ppm->stats[pixel];
            if (!hp->valid) {
                continue;
            }
            if (!global && stat->radius == 0.0 && !initial_radius(ppm, hp, stat, scratch)) {
                ppm->failed = true;   /* out of memory; reported after the pass */
                continue;
            }
            double radius = global ? ppm->pass_radius : stat->radius;
            double phi[3] = {0.0, 0.0, 0.0};
            int m = 0;
            const float *resp = ppm->hp_response + (size_t)pixel * (size_t)ppm->lanes;
            PathCounters *counters = &ppm->counters[worker];
            bool ok = gather_point(ppm, hp, resp, radius, scratch, counters, phi, &m);
            /* A split path's other lanes, in lane order: the pixel's M is the mean over its
             * hit points (each sees the same photon density), its flux their sum. */
            int points = 1;
            float one[SPEC_MAX_LANES];
            for (; ok && next < row->count && row->pixel[next] == pixel; next++) {
                const HitPoint *extra = &row->hp[next];
                one[extra->lane] = row->response[next];
                ok = gather_point(ppm, extra, one, radius, scratch, counters, phi, &m);
                points++;
            }
            if (!ok) {
                ppm->failed = true;   /* out of memory; reported after the pass */
                continue;
            }
            if (!(isfinite(phi[0]) && isfinite(phi[1]) && isfinite(phi[2]))) {
                continue;
            }
            double mean_m = (double)m / points;
            if (global) {
                double area = (double)PI_F * radius * radius;
                for (int c = 0; c < 3; c++) {
                    stat->tau[c] += phi[c] / area;
                }
            } else if (mean_m > 0.0) {
                /* Hachisuka et al. 2008, eqs. 6-9. */
                double n_new = stat->n + alpha * mean_m;
                double ratio = n_new / (stat->n + mean_m);
                stat->radius *= sqrt(ratio);
                for (int c = 0; c < 3; c++) {
                    stat->tau[c] = (stat->tau[c] + phi[c]) * ratio;
                }
                stat->n = n_new;
            }
        }
    }
}

/* ---- the pass -------------------------------------------------------------------------------- */

static void ppm_pass(void *ctx, int pass)
{
    Ppm *ppm = ctx;
    if (ppm->failed) {
        return;
    }
    const RenderJob *job = ppm->job;
    ppm->pass = pass;
    float u[SPEC_MAX_LANES];
    /* One bundle per pass, shared by its eye paths and photons: point `pass` of one sequence. */
    Sampler smp = sampler_init(job->options->sampler,
                               integ_sequence_seed(job, 0, INTEG_STREAM_WAVELENGTHS),
                               (uint64_t)pass,
                               rng_seed(job->options->seed, (uint64_t)pass, 0, STREAM_WAVELENGTHS),
                               0, NULL);
    wl_uniforms(&job->sampler, job->options->seed, 0, (uint64_t)pass, &smp, 0, u);
    wl_sample(&job->sampler, u, &ppm->wl);
    sampler_points((uint32_t)pass, ppm->eye_points);
    if (job->options->radius_schedule == RADIUS_GLOBAL) {
        ppm->pass_radius = ppm->r0 * pow((double)(pass + 1),
                                         ((double)job->options->alpha - 1.0) / 2.0);
    }

    par_for(job->pool, ppm->height, PPM_ROWS_PER_CHUNK, eye_rows, ppm);
    size_t lane_hit_count = 0;
    for (int y = 0; y < ppm->height; y++) {
        if (ppm->lane_hits[y].failed) {
            ppm->failed = true;
            diag_runtime(ppm->diag, NULL, "out of memory storing split eye paths' hit points");
            return;
        }
        lane_hit_count += (size_t)ppm->lane_hits[y].count;
    }
    par_for(job->pool, ppm->chunk_count, 1, photon_chunks, ppm);
    if (par_cancelled(job->pool)) {
        return;   /* chunks were skipped: the pass loop restores the last whole pass */
    }
    ppm->photons_emitted += (uint64_t)job->options->photons;

    if (!number_photons(ppm)) {
        ppm->failed = true;
        return;
    }
    int count = ppm->photon_count;
    ppm->photons_stored += (uint64_t)count;
    double t0 = now_seconds();
    /* Radii only shrink, so r0 bounds every query of the progressive schedule, the k-th nearest
     * of initial_radius included. */
    bool global = job->options->radius_schedule == RADIUS_GLOBAL;
    float max_radius = (float)(global ? ppm->pass_radius : ppm->r0);
    if (!plook_build(ppm->lookup, job->pool, max_radius, false, ppm->diag)) {
        ppm->failed = true;
        return;
    }
    if (ppm->radius_adapt > 0.0 && ppm->radius_photons == 0 && !choose_radius_photons(ppm)) {
        ppm->failed = true;
        return;
    }
    par_for(job->pool, ppm->height, PPM_ROWS_PER_CHUNK, gather_rows, ppm);
    ppm->lookup_seconds += now_seconds() - t0;
    if (ppm->failed) {
        diag_runtime(ppm->diag, NULL, "out of memory in the photon gather");
        return;
    }
    size_t bytes = (size_t)count * (sizeof(PhotonInfo) + sizeof(float) * (size_t)ppm->lanes);
    bytes += plook_bytes(ppm->lookup);
    bytes += (size_t)ppm->width * (size_t)ppm->height *
             (sizeof(HitPoint) + sizeof(PixelStat) + sizeof(float) * (size_t)ppm->lanes);
    bytes += lane_hit_count * (sizeof(int) + sizeof(HitPoint) + sizeof(float));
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
                indirect = s->tau[c] / (photons * passes);
            } else if (s->radius > 0.0) {
                double area = (double)PI_F * s->radius * s->radius;
                indirect = s->tau[c] / (area * (double)ppm->photons_emitted);
            } else {
                indirect = 0.0;   /* no hit point yet */
            }
            double v = s->direct[c] / passes + indirect;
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

/* ---- the checkpoint ----------------------------------------------------------------------- */

/* Everything of a render that outlives a pass, apart from the per-pixel statistics. */
typedef struct PpmScalars {
    int64_t pass;                /* the last pass done (first_pass - 1: none) */
    uint64_t photons_emitted;
    uint64_t photons_stored;
    double pass_radius;
    double lookup_seconds;
    uint64_t peak_bytes;
    int64_t radius_photons;      /* the adaptive radius's K, chosen in the first pass */
} PpmScalars;

/* The one place that says what a checkpoint of photon mapping holds: the per-pixel statistics
 * (N, R, tau, the direct sums; R = 0 until a pixel's first hit point), the adaptive radius's K,
 * the pass index (the position in every sequence: wavelengths,
 * eye paths and photons are functions of it), the photon totals and the counters. Hit points
 * and photons live within a pass and are not saved. */
static void ppm_state_save(void *ctx, RenderState *state)
{
    const Ppm *ppm = ctx;
    PpmScalars sc = {ppm->pass, ppm->photons_emitted, ppm->photons_stored, ppm->pass_radius,
                     ppm->lookup_seconds, (uint64_t)ppm->peak_bytes, ppm->radius_photons};
    size_t pixels = (size_t)ppm->width * (size_t)ppm->height;
    render_state_put(state, "ppm.pixels", ppm->stats, pixels * sizeof(PixelStat));
    render_state_put(state, "ppm.scalars", &sc, sizeof(sc));
    integ_save_counters(ppm->counters, par_thread_count(ppm->job->pool), "ppm.counters", state);
}

static bool ppm_state_load(void *ctx, const RenderState *state, Diag *diag)
{
    Ppm *ppm = ctx;
    PpmScalars sc;
    size_t pixels = (size_t)ppm->width * (size_t)ppm->height;
    if (!render_state_get(state, "ppm.pixels", ppm->stats, pixels * sizeof(PixelStat), diag) ||
        !render_state_get(state, "ppm.scalars", &sc, sizeof(sc), diag) ||
        !integ_load_counters(ppm->counters, par_thread_count(ppm->job->pool), "ppm.counters",
                             state, diag)) {
        return false;
    }
    ppm->pass = (int)sc.pass;
    ppm->photons_emitted = sc.photons_emitted;
    ppm->photons_stored = sc.photons_stored;
    ppm->pass_radius = sc.pass_radius;
    ppm->lookup_seconds = sc.lookup_seconds;
    ppm->peak_bytes = (size_t)sc.peak_bytes;
    ppm->radius_photons = (int)sc.radius_photons;
    return true;
}

static void ppm_free(Ppm *ppm, int workers)
{
    for (int c = 0; c < ppm->chunk_count && ppm->chunks; c++) {
        free(ppm->chunks[c].positions);
        free(ppm->chunks[c].info);
        free(ppm->chunks[c].powers);
    }
    free(ppm->chunks);
    for (int w = 0; w < workers && ppm->scratch; w++) {
        plook_scratch_destroy(ppm->scratch[w]);
    }
    free(ppm->scratch);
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
    free(ppm->chunk_start);
    plook_destroy(ppm->lookup);
}

bool ppm_render(const RenderJob *job, Film *film, RenderStats *stats, Diag *diag)
{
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
    ppm.chunks = calloc((size_t)ppm.chunk_count, sizeof(PhotonChunk));
    ppm.scratch = calloc((size_t)workers, sizeof(PlookScratch *));
    ppm.counters = calloc((size_t)workers, sizeof(PathCounters));
    ppm.chunk_start = calloc((size_t)ppm.chunk_count + 1, sizeof(int));
    if (!ppm.stats || !ppm.hits || !ppm.hp_response || !ppm.lane_hits || !ppm.chunks ||
        !ppm.scratch || !ppm.counters || !ppm.chunk_start) {
        ppm_free(&ppm, workers);
        return diag_runtime(diag, NULL, "out of memory for photon mapping at %dx%d",
                            ppm.width, ppm.height);
    }
    ppm.lookup = plook_create(diag);
    bool have_scratch = ppm.lookup != NULL;
    for (int w = 0; w < workers && have_scratch; w++) {
        ppm.scratch[w] = plook_scratch_create(diag);
        have_scratch = ppm.scratch[w] != NULL;
    }
    if (!have_scratch) {
        ppm_free(&ppm, workers);
        return false;
    }
    ppm.r0 = job->options->radius > 0.0f ? (double)job->options->radius : default_radius(job);
    /* A radius of 0 is set at the pixel's first hit point (initial_radius). */
    bool derived = job->options->radius <= 0.0f &&
                   job->options->radius_schedule == RADIUS_PROGRESSIVE;
    ppm.radius_adapt = derived ? (double)job->options->radius_adapt : 0.0;
    ppm.pass = job->options->first_pass - 1;
    PassLoop loop = {ppm_pass, ppm_resolve, ppm_state_save, ppm_state_load, &ppm,
                     job->options->first_pass, job->options->passes, pixels,
                     (uint64_t)job->options->photons};
    bool ok = integ_run_passes(job, &loop, stats, diag);
    ok = ok && !ppm.failed;
    for (int w = 0; w < workers; w++) {
        stats->rays += ppm.counters[w].rays;
        stats->paths += ppm.counters[w].paths;
        stats->splits += ppm.counters[w].splits;
        stats->lane_evals += ppm.counters[w].lanes;
        stats->lookup_records += ppm.counters[w].lookup_records;
    }
    stats->photons = ppm.photons_emitted;
    stats->photons_stored = ppm.photons_stored;
    stats->lookup_seconds = ppm.lookup_seconds;
    stats->initial_radius = ppm.r0;
    stats->final_min_radius = ppm.pass_radius;
    if (job->options->radius_schedule == RADIUS_PROGRESSIVE) {
        stats->final_min_radius = ppm.r0;
        for (size_t i = 0; i < pixels; i++) {
            if (ppm.stats[i].radius > 0.0) {
                stats->final_min_radius = fmin(stats->final_min_radius, ppm.stats[i].radius);
            }
        }
    }
    stats->bytes_per_hit_point =
        sizeof(HitPoint) + sizeof(PixelStat) + sizeof(float) * (size_t)ppm.lanes;
    /* Info and power in the chunk; the position and its index in the lookup. */
    stats->bytes_per_photon = sizeof(PhotonInfo) + sizeof(float) * (size_t)ppm.lanes +
                              plook_bytes_per_point(false);
    stats->peak_bytes = ppm.peak_bytes;
    if (ok) {
        /* The estimate becomes the film's one "sample", so the caller resolves it as usual. */
        Image estimate;
        ok = image_init(&estimate, ppm.width, ppm.height, diag);
        if (ok) {
            ppm_resolve(&ppm, &estimate);
            for (size_t i = 0; i < 3 * pixels; i++) {
                film->sum[i] = (double)estimate.xyz[i];
            }
            film->samples_per_pixel = 1;
            image_free(&estimate);
        }
    }
    ppm_free(&ppm, workers);
    return ok;
}
