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
 *      keeping one record at every non-specular hit (from the second vertex on with light
 *      sampling at the hit points); at a dispersive interface a photon splits by spectrum.h's
 *      policy (every lane up to 16 lanes, else one chosen lane);
 *   4. finds, for every hit point, the records within its radius, through one of two indexes
 *      (render.ppm_index; index_hit_points chooses), both in batches of photons so that a
 *      pass's memory is bounded: the photon index (photon_pass) hands each batch's records to
 *      the photon lookup (photon_lookup.h), and each hit point gathers from it, in parallel
 *      over pixels (one writer each); the hit-point index (deposit_pass) lists the hit points
 *      in a hit grid (hit_grid.h) first, and each record is deposited into the hit points that
 *      hold it as it is traced, reduced in chunk order after each batch. Then per pixel:
 *          progressive:  N <- N + alpha M,  R <- R sqrt((N + alpha M) / (N + M)),
 *                        tau <- (tau + Phi) (N + alpha M) / (N + M)
 *          global:       one radius r_i = r_1 i^((alpha - 1)/2) for pass i; each pass adds its
 *                        own estimate Phi / (pi r_i^2 photons)
 *      with Phi = sum over the photons of f * power, turned into XYZ with the pass's lane
 *      weights (so accumulators never mix wavelengths of different passes).
 * Pixel value: direct / P + tau / (pi R^2 N_emitted) (progressive) or the mean of the pass
 * estimates (global). Accumulators are double, photon counts 64-bit. Photons are traced in
 * fixed chunks whose records are numbered in chunk order, and a pixel sums its photons in an
 * order fixed by the records alone (the lookup's order; chunk order for deposits), so the image
 * is bit-identical for any thread count. */

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "diag.h"
#include "film.h"
#include "hit_grid.h"
#include "image.h"
#include "integrator.h"
#include "order_stat.h"
#include "parallel.h"
#include "photon_lookup.h"
#include "ppm_radius.h"
#include "render_state.h"
#include "rng.h"
#include "scene.h"

#define PPM_PHOTON_CHUNK 4096
#define PPM_ROWS_PER_CHUNK 1
/* Passes that index the hit points (deposit passes) trace their photons in batches of this many
 * chunks, reducing the batch's deposits before the next one, so their memory is bounded by a
 * batch whatever the photons per pass. */
#define PPM_BATCH_CHUNKS 8
/* Deposits are reduced in this many ranges of pixels, in parallel (a constant: the reduction
 * order must not depend on the thread count). */
#define PPM_RANGES 64
/* The photon index traces a pass in batches whose records, at this many per photon (a white
 * closed box stores about 12), fit in this many bytes with the lookup's copies
 * (photon_batch_chunks). */
#define PPM_PHOTON_INDEX_BYTES (256.0 * 1048576.0)
#define PPM_RECORDS_PER_PHOTON 16.0
/* render.ppm_index auto: the hit points from this many photons per pixel on
 * (index_hit_points). */
#define PPM_HIT_INDEX_PHOTONS 64.0
/* The photon index's cells, in largest gather radii: larger cells mean fewer buckets a query
 * visits (each a cache miss), smaller ones fewer records that miss its ball. One radius is
 * clearly slower; from 2 radii on the lookup's share of a pass changes little
 * (docs/measurements.md, photon index cell size). */
#define PPM_CELL_RADII 3.0
/* One deposit in this many is timed (and counted this many times) for the lookup's share. */
#define PPM_TIMING_STRIDE 16
/* Bounds of initial_radius's K. At least 16 photons keep a first gather's noise moderate. At
 * most 256: a pixel's error per pass is mostly its eye path's (one jittered hit point), so
 * thousands of photons per gather buy little and cost a gather per photon; error x sqrt(time)
 * is lowest near 256 (docs/measurements.md, initial radius photons). */
#define PPM_MIN_RADIUS_PHOTONS 16.0
#define PPM_MAX_RADIUS_PHOTONS 256.0

/* Streams of random numbers (the third seed index keeps them apart). */
enum { STREAM_WAVELENGTHS = 0, STREAM_EYE = 1, STREAM_PHOTON = 2 };

typedef struct PixelStat {
    PpmProgress gather;  /* N and R (progressive); tau: the flux (progressive) or the sum of
                          * the pass estimates (global) */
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

/* One stored photon (passes that index the photons), the photon lookup's payload; its position
 * is the lookup's point. record_bytes(lanes) each: kept small, as with 10^6 photons a pass and
 * ~12 records per photon in a white room every byte is 12 MB. */
typedef struct PhotonRecord {
    int16_t wi[2];       /* toward where it came from, octahedral encoding (~1e-4 rad) */
    int16_t lane;        /* -1: every lane; otherwise the one lane it carries */
    int16_t unused;
    float power[];       /* per lane, split weights included (0 but for `lane` if single) */
} PhotonRecord;

static size_t record_bytes(int lanes)
{
    return sizeof(PhotonRecord) + sizeof(float) * (size_t)lanes;
}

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

/* A deposit pass's hit point as a photon's deposit reads it, all in one cache line for three
 * lanes (target_of: Ppm's targets hold target_stride bytes each). Its centre and radius are in
 * Ppm's centres and radii, the arrays the hit grid indexes. */
typedef struct Target {
    Vec3 n;              /* unit normal on the eye's side */
    int16_t lane;        /* -1: every lane; else the one lane */
    bool late;           /* its pixel has no radius yet: the ball is r0 and every photon within
                            it is kept, both sides, until settle_late picks the radius */
    float rw[];          /* per lane (one for a single-lane target), the response times the
                            lane's XYZ weights: 3 floats each */
} Target;

/* One photon record within one target's ball, in a deposit pass. */
typedef struct Pair {
    int target;
    double distance2;    /* |photon - hit point|^2, as the photon index computes it */
    float xyz[3];        /* its flux toward the eye (0 for a photon of another single lane) */
    bool front;          /* arriving on the eye's side: counts toward M */
} Pair;

typedef struct PairList {
    int count, capacity;
    Pair *pairs;
} PairList;

/* A pixel's sums over the batches of a photon-index pass: the flux of its hit points, their
 * photon count M, and how many hit points it has. */
typedef struct PassSum {
    double phi[3];
    int64_t m;
    int points;
} PassSum;

/* A target's sums over one pass. */
typedef struct TargetSum {
    double phi[3];
    int64_t m;
} TargetSum;

typedef struct PhotonChunk {
    int count, capacity;
    float *positions;
    unsigned char *records;   /* record_bytes each */
    PairList *lists;     /* deposit passes: this chunk's PPM_RANGES pair lists */
    unsigned ticks;      /* deposits so far, for the timing stride */
    double deposit_seconds;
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
    PassSum *pass_sums;          /* per pixel: a photon-index pass's sums over its batches */
    size_t batch_bytes;          /* the photon index's largest batch, for the peak memory */
    PlookSpan *spans;            /* a photon-index batch's chunks, for the lookup */
    int photon_count;
    PhotonLookup *lookup;        /* the pass's photon positions, by global photon index */
    PhotonLookup *first_lookup;  /* the first batch's (PPM_BATCH_CHUNKS chunks), which set
                                    initial radii, in passes that have new pixels */
    /* Deposit passes (the hit points indexed; see deposit_pass). */
    bool deposit;
    HitGrid *grid;
    int target_count, target_capacity;
    unsigned char *targets;      /* target_stride bytes each (target_of) */
    size_t target_stride;
    float *centres;              /* 3 per target */
    float *radii;
    TargetSum *sums;
    int *target_range;           /* the reduction range of each target's pixel */
    int *pixel_targets;          /* pixels + 1: pixel p's targets are [pt[p], pt[p + 1]) */
    PairList *pair_lists;        /* PPM_BATCH_CHUNKS x PPM_RANGES, reused batch after batch */
    PairList *late_pairs;        /* PPM_RANGES: a batch's pairs of late targets, chunk order */
    int batch_first;             /* the first chunk of the batch in flight */
    size_t batch_pairs;          /* the largest batch's pairs, for the peak memory */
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
    double lookup_seconds;
    int64_t hit_index_passes;    /* passes that indexed the hit points */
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
    unsigned char *records = realloc(c->records, record_bytes(lanes) * (size_t)capacity);
    if (records) {
        c->records = records;
    }
    if (!positions || !records) {
        c->failed = true;
        return false;
    }
    c->capacity = capacity;
    return true;
}

/* After the photon lookup copied chunk `from`'s records: its buffers go to chunk `to`, which
 * is traced next in their place (so a pass allocates, and the kernel zeroes, its record memory
 * once, not every batch and pass; the memory held is what the batch held). */
static void chunk_hand_over(PhotonChunk *from, PhotonChunk *to)
{
    if (from == to) {
        return;
    }
    free(to->positions);
    free(to->records);
    to->positions = from->positions;
    to->records = from->records;
    to->capacity = from->capacity;
    from->positions = NULL;
    from->records = NULL;
    from->capacity = 0;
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
    PhotonRecord *rec = (PhotonRecord *)(void *)(c->records + record_bytes(lanes) * (size_t)k);
    encode_direction(v3_neg(dir), rec->wi);
    rec->lane = (int16_t)lane;
    rec->unused = 0;
    if (lane < 0) {
        for (int i = 0; i < lanes; i++) {
            rec->power[i] = power->v[i];
        }
    } else {
        for (int i = 0; i < lanes; i++) {
            rec->power[i] = i == lane ? power->v[0] : 0.0f;
        }
    }
}

static Target *target_of(const Ppm *ppm, int t)
{
    return (Target *)(void *)(ppm->targets + (size_t)t * ppm->target_stride);
}

static bool pair_list_push(PairList *list, const Pair *pair)
{
    if (list->count == list->capacity) {
        int capacity = list->capacity ? 2 * list->capacity : 256;
        Pair *grown = list->capacity < INT32_MAX / 2
                          ? realloc(list->pairs, sizeof(Pair) * (size_t)capacity) : NULL;
        if (!grown) {
            return false;
        }
        list->pairs = grown;
        list->capacity = capacity;
    }
    list->pairs[list->count++] = *pair;
    return true;
}

/* The photon at `q` (arriving along `dir`, lane `lane`, `power`) into the candidates that hold
 * it: a pair per target whose ball holds it strictly (|q - centre| < radius, in double from
 * the floats, as the photon index's test), arriving on the eye's side or, for a late target,
 * on either side. */
static void deposit_into(Ppm *ppm, PhotonChunk *chunk, const HgridItem *items, const int *balls,
                         const uint64_t *tags, uint64_t tag, int count, const float q[3],
                         Vec3 dir, int lane, const Spec *power, PathCounters *counters)
{
    for (int k = 0; k < count; k++) {
        const HgridItem *item = &items[k];
        double dx = (double)q[0] - (double)item->centre[0];
        double dy = (double)q[1] - (double)item->centre[1];
        double dz = (double)q[2] - (double)item->centre[2];
        double d2 = dx * dx + dy * dy + dz * dz;
        double r = (double)item->radius;
        if (!(d2 < r * r) || (tags && tags[k] != tag)) {
            continue;
        }
        int t = balls[k];
        const Target *tg = target_of(ppm, t);
        bool front = v3_dot(dir, tg->n) < 0.0f;
        if (!front && !tg->late) {
            continue;
        }
        Pair pair = {t, d2, {0.0f, 0.0f, 0.0f}, front};
        if (front) {
            /* The target's response times the XYZ weights, per lane (add_target). */
            const float *rw = tg->rw;
            if (tg->lane >= 0 || lane >= 0) {
                bool other = tg->lane >= 0 && lane >= 0 && tg->lane != lane;
                float pw = lane >= 0 ? power->v[0] : power->v[tg->lane];
                const float *w = tg->lane >= 0 ? rw : rw + 3 * lane;
                for (int ch = 0; ch < 3 && !other; ch++) {
                    pair.xyz[ch] = pw * w[ch];
                }
                counters->lanes += !other;
            } else {
                float x = 0.0f;
                float y = 0.0f;
                float z = 0.0f;
                for (int i = 0; i < power->count; i++) {
                    x += power->v[i] * rw[3 * i + 0];
                    y += power->v[i] * rw[3 * i + 1];
                    z += power->v[i] * rw[3 * i + 2];
                }
                pair.xyz[0] = x;
                pair.xyz[1] = y;
                pair.xyz[2] = z;
                counters->lanes += (uint64_t)power->count;
            }
        }
        counters->lookup_records++;
        if (!pair_list_push(&chunk->lists[ppm->target_range[t]], &pair)) {
            chunk->failed = true;
            return;
        }
    }
}

/* A deposit pass's photon record: straight into the hit points that hold it. */
static void deposit_photon(Ppm *ppm, PhotonChunk *chunk, const Hit *hit, Vec3 dir, int lane,
                           const Spec *power, PathCounters *counters)
{
    chunk->count++;   /* records, for the statistics */
    bool timed = chunk->ticks++ % PPM_TIMING_STRIDE == 0;
    double t0 = timed ? now_seconds() : 0.0;
    float q[3] = {hit->p.x, hit->p.y, hit->p.z};
    HgridCandidates c = hgrid_candidates(ppm->grid, q);
    deposit_into(ppm, chunk, c.cell, c.cell_ball, c.cell_tag, c.tag, c.cell_count, q, dir, lane,
                 power, counters);
    deposit_into(ppm, chunk, c.wide, c.wide_ball, NULL, 0, c.wide_count, q, dir, lane, power,
                 counters);
    if (timed) {
        chunk->deposit_seconds += (now_seconds() - t0) * PPM_TIMING_STRIDE;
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
            if (ppm->deposit) {
                deposit_photon(ppm, chunk, &hit, st.dir, lane, power, counters);
            } else {
                store_photon(chunk, ppm->lanes, &hit, st.dir, lane, power);
            }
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
    PathCounters counters = {0};
    for (int c = begin; c < end; c++) {
        /* Worked on as a local copy, written back at the end: neighbouring workers' chunks
         * share cache lines. */
        PhotonChunk local = ppm->chunks[c];
        PhotonChunk *chunk = &local;
        chunk->count = 0;
        if (ppm->deposit) {
            chunk->lists = ppm->pair_lists + (size_t)(c - ppm->batch_first) * PPM_RANGES;
        }
        int64_t first = (int64_t)c * PPM_PHOTON_CHUNK;
        int64_t last = first + PPM_PHOTON_CHUNK < total ? first + PPM_PHOTON_CHUNK : total;
        /* After a failed allocation the pass fails (batch_spans): the chunk's other photons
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
                         NULL, &smp, &counters);
        }
        ppm->chunks[c] = local;
    }
    integ_counters_add(&ppm->counters[worker], &counters);
}

/* The chunks of the batch in flight (deposit passes). */
static void photon_chunks_batch(void *ctx, int begin, int end, int worker)
{
    const Ppm *ppm = ctx;
    photon_chunks(ctx, ppm->batch_first + begin, ppm->batch_first + end, worker);
}

/* Whether some pixel gets its first hit point this pass with an adaptive initial radius: then
 * the pass's first batch of photons sets its radius (initial_radius). */
static bool new_pixels(const Ppm *ppm)
{
    if (ppm->radius_adapt <= 0.0) {
        return false;
    }
    for (int i = 0; i < ppm->width * ppm->height; i++) {
        if (ppm->hits[i].valid && ppm->stats[i].gather.radius == 0.0) {
            return true;
        }
    }
    return false;
}

/* A batch's photon records (chunks [first_chunk, first_chunk + chunks)) as spans for the
 * photon lookup, in chunk order (deterministic for any thread count), into ppm->spans; and, in
 * the pass's first batch when there are new pixels, the first PPM_BATCH_CHUNKS chunks'
 * positions indexed by the first lookup. */
static bool batch_spans(Ppm *ppm, int first_chunk, int chunks)
{
    int64_t total = 0;
    for (int c = first_chunk; c < first_chunk + chunks; c++) {
        if (ppm->chunks[c].failed) {
            return diag_runtime(ppm->diag, NULL, "out of memory storing photons");
        }
        const PhotonChunk *chunk = &ppm->chunks[c];
        ppm->spans[c - first_chunk] = (PlookSpan){chunk->positions, chunk->records, chunk->count};
        total += chunk->count;
    }
    if (total > INT32_MAX / 2) {
        return diag_runtime(ppm->diag, NULL, "more than 2^30 photon records in a batch");
    }
    ppm->photon_count = (int)total;
    if (first_chunk == 0 && new_pixels(ppm)) {
        /* The pass's first PPM_BATCH_CHUNKS chunks (photon batches hold at least as many). */
        PlookSpan first[PPM_BATCH_CHUNKS];
        int n = chunks < PPM_BATCH_CHUNKS ? chunks : PPM_BATCH_CHUNKS;
        for (int c = 0; c < n; c++) {
            first[c] = (PlookSpan){ppm->chunks[c].positions, NULL, ppm->chunks[c].count};
        }
        if (!plook_build_spans(ppm->first_lookup, ppm->job->pool, first, n, 0, (float)ppm->r0,
                               ppm->diag)) {
            return false;
        }
    }
    return true;
}

/* ---- gather and progressive update ------------------------------------------------------------ */

/* The initial radius for a K-th nearest photon at `distance` (double): at most r0, at least
 * r0 / 1000, and a float (gathers test |p - q| < (float)radius) no larger than the distance, so
 * the K-th photon itself is never counted. Both indexes set radii through here. */
static double radius_from_kth(const Ppm *ppm, double distance)
{
    float r = (float)fmax(fmin(distance, ppm->r0), 1e-3 * ppm->r0);
    if ((double)r > distance) {
        r = nextafterf(r, 0.0f);
    }
    return (double)r;
}

/* A pixel's radius, set at its first hit point: the distance to the K-th nearest photon of the
 * pass's first batch (K = ppm->radius_photons, chosen by choose_radius_photons), at most the
 * footprint radius r0 and at least r0 / 1000; r0 itself when K is 0. Where photons crowd (a
 * caustic's focus) the gather starts small, so its blur is small; elsewhere it starts at r0.
 * The K-th photon lies on the radius and is not counted (strictly within), so this pass's
 * estimate is the (K - 1) / area one, unbiased for a uniform density. */
static bool initial_radius(const Ppm *ppm, const HitPoint *hp, PixelStat *stat,
                           PlookScratch *scratch)
{
    double distance = INFINITY;
    float q[3] = {hp->p.x, hp->p.y, hp->p.z};
    if (ppm->radius_photons > 0 &&
        !plook_kth_distance(ppm->first_lookup, q, ppm->radius_photons, (float)ppm->r0, scratch,
                            &distance)) {
        return false;
    }
    stat->gather.radius = radius_from_kth(ppm, distance);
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
            if (!hp->valid || ppm->stats[pixel].gather.radius != 0.0) {
                continue;
            }
            float q[3] = {hp->p.x, hp->p.y, hp->p.z};
            const int *found_index;
            int found = plook_within(ppm->first_lookup, q, (float)ppm->r0, ppm->scratch[worker],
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

/* K from ppm->crowd (-1: no new hit point at that pixel; its buffer is reordered): radius_adapt
 * times the median count, within [PPM_MIN_RADIUS_PHOTONS, PPM_MAX_RADIUS_PHOTONS]. */
static void choose_k_from_crowds(Ppm *ppm, size_t pixels)
{
    size_t valid = 0;
    for (size_t i = 0; i < pixels; i++) {
        if (ppm->crowd[i] >= 0) {
            ppm->crowd[valid++] = ppm->crowd[i];
        }
    }
    if (valid > 0) {
        qsort(ppm->crowd, valid, sizeof(int), compare_counts);
        double k = ceil(ppm->radius_adapt * (double)ppm->crowd[valid / 2]);
        ppm->radius_photons = (int)fmin(fmax(k, PPM_MIN_RADIUS_PHOTONS), PPM_MAX_RADIUS_PHOTONS);
    }
}

/* K for initial_radius, fixed at the first pass with hit points: radius_adapt times the median
 * count of photons within r0 over that pass's hit points, within [PPM_MIN_RADIUS_PHOTONS,
 * PPM_MAX_RADIUS_PHOTONS], counting the photons of the pass's first batch (PPM_BATCH_CHUNKS
 * chunks) as every initial radius does. So a pixel's first gather holds at most radius_adapt
 * times the typical pixel's photons: where photons crowd well above the image's typical density
 * the radius starts below r0, whatever the photon count per pass; and no gather starts with
 * more than 256 photons. */
static bool choose_radius_photons(Ppm *ppm)
{
    size_t pixels = (size_t)ppm->width * (size_t)ppm->height;
    ppm->crowd = malloc(sizeof(int) * pixels);
    if (!ppm->crowd) {
        return diag_runtime(ppm->diag, NULL, "out of memory choosing the initial radius");
    }
    par_for(ppm->job->pool, ppm->height, PPM_ROWS_PER_CHUNK, count_rows, ppm);
    bool ok = !ppm->failed;
    if (ok) {
        choose_k_from_crowds(ppm, pixels);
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
    /* Summed in the lookup's order, a function of the photons and the query only: the same
     * rounding for any thread count. */
    for (int k = 0; k < found; k++) {
        const PhotonRecord *rec = plook_payload(ppm->lookup, found_index[k]);
        /* A photon counts where the Lambertian f is non-zero: arriving on the eye's side of
         * the surface. */
        if (v3_dot(decode_direction(rec->wi), hp->n) <= 0.0f) {
            continue;
        }
        (*m)++;
        if (hp->lane >= 0 && rec->lane >= 0 && hp->lane != rec->lane) {
            continue;   /* different single lanes: different wavelengths */
        }
        const float *power = rec->power;
        int only = hp->lane >= 0 ? hp->lane : rec->lane;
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

/* A pixel's pass: flux phi (XYZ) and mean photon count mean_m over its hit points, gathered
 * within `radius`, into its statistics. */
static void update_pixel(const Ppm *ppm, PixelStat *stat, const double phi[3], double mean_m,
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

static void gather_rows(void *ctx, int begin, int end, int worker)
{
    Ppm *ppm = ctx;
    const RenderJob *job = ppm->job;
    PlookScratch *scratch = ppm->scratch[worker];
    PathCounters local_counters = {0};
    bool global = job->options->radius_schedule == RADIUS_GLOBAL;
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
            if (!global && stat->gather.radius == 0.0 &&
                !initial_radius(ppm, hp, stat, scratch)) {
                ppm->failed = true;   /* out of memory; reported after the pass */
                continue;
            }
            double radius = global ? ppm->pass_radius : stat->gather.radius;
            PassSum *sum = &ppm->pass_sums[pixel];
            int m = 0;
            const float *resp = ppm->hp_response + (size_t)pixel * (size_t)ppm->lanes;
            PathCounters *counters = &local_counters;
            bool ok = gather_point(ppm, hp, resp, radius, scratch, counters, sum->phi, &m);
            /* A split path's other lanes, in lane order: the pixel's M is the mean over its
             * hit points (each sees the same photon density), its flux their sum. */
            int points = 1;
            float one[SPEC_MAX_LANES];
            for (; ok && next < row->count && row->pixel[next] == pixel; next++) {
                const HitPoint *extra = &row->hp[next];
                one[extra->lane] = row->response[next];
                ok = gather_point(ppm, extra, one, radius, scratch, counters, sum->phi, &m);
                points++;
            }
            if (!ok) {
                ppm->failed = true;   /* out of memory; reported after the pass */
                continue;
            }
            sum->m += m;
            sum->points = points;
        }
    }
    integ_counters_add(&ppm->counters[worker], &local_counters);
}

/* After a photon pass's last batch: each pixel's sums into its statistics. */
static void finish_rows(void *ctx, int begin, int end, int worker)
{
    (void)worker;
    Ppm *ppm = ctx;
    bool global = ppm->job->options->radius_schedule == RADIUS_GLOBAL;
    for (int pixel = begin * ppm->width; pixel < end * ppm->width; pixel++) {
        const PassSum *sum = &ppm->pass_sums[pixel];
        if (!ppm->hits[pixel].valid || sum->points == 0) {
            continue;
        }
        PixelStat *stat = &ppm->stats[pixel];
        double radius = global ? ppm->pass_radius : stat->gather.radius;
        update_pixel(ppm, stat, sum->phi, (double)sum->m / sum->points, radius);
    }
}

/* ---- deposit passes: the hit points indexed, photons deposited as they are traced ---------- */

/* The pixels of reduction range r: [r P / PPM_RANGES, (r + 1) P / PPM_RANGES). */
static int range_first_pixel(const Ppm *ppm, int r)
{
    return (int)((int64_t)ppm->width * ppm->height * r / PPM_RANGES);
}

static bool reserve_targets(Ppm *ppm, int count)
{
    if (count <= ppm->target_capacity && ppm->targets) {
        return true;
    }
    int capacity = count + count / 4 + 16;
    unsigned char *targets = realloc(ppm->targets, ppm->target_stride * (size_t)capacity);
    if (targets) {
        ppm->targets = targets;
    }
    float *centres = realloc(ppm->centres, sizeof(float) * 3 * (size_t)capacity);
    if (centres) {
        ppm->centres = centres;
    }
    float *radii = realloc(ppm->radii, sizeof(float) * (size_t)capacity);
    if (radii) {
        ppm->radii = radii;
    }
    TargetSum *sums = realloc(ppm->sums, sizeof(TargetSum) * (size_t)capacity);
    if (sums) {
        ppm->sums = sums;
    }
    int *range = realloc(ppm->target_range, sizeof(int) * (size_t)capacity);
    if (range) {
        ppm->target_range = range;
    }
    if (!targets || !centres || !radii || !sums || !range) {
        return false;
    }
    ppm->target_capacity = capacity;
    return true;
}

static void add_target(Ppm *ppm, int t, const HitPoint *hp, const float *resp,
                       double radius, bool late, int range)
{
    Target *tg = target_of(ppm, t);
    tg->n = hp->n;
    tg->lane = (int16_t)hp->lane;
    tg->late = late;
    float *rw = tg->rw;
    int lanes = hp->lane >= 0 ? 1 : ppm->wl.count;
    for (int i = 0; i < lanes; i++) {
        const float *w = ppm->wl.weight[hp->lane >= 0 ? hp->lane : i];
        for (int ch = 0; ch < 3; ch++) {
            rw[3 * i + ch] = resp[i] * w[ch];
        }
    }
    ppm->centres[3 * (size_t)t + 0] = hp->p.x;
    ppm->centres[3 * (size_t)t + 1] = hp->p.y;
    ppm->centres[3 * (size_t)t + 2] = hp->p.z;
    ppm->radii[t] = (float)radius;
    ppm->target_range[t] = range;
    memset(&ppm->sums[t], 0, sizeof(TargetSum));
}

/* The pass's targets, pixel by pixel (its hit point, then its split lanes' in lane order), and
 * the grid over their balls: the pixel's radius, the pass's radius (global schedule) or, for a
 * pixel without a radius yet, r0 (late: settle_late picks the radius from the first batch). */
static bool build_targets(Ppm *ppm, size_t lane_hit_count)
{
    size_t pixels = (size_t)ppm->width * (size_t)ppm->height;
    if (pixels + lane_hit_count > INT32_MAX || !reserve_targets(ppm, (int)(pixels +
                                                                           lane_hit_count))) {
        return diag_runtime(ppm->diag, NULL, "out of memory indexing the hit points");
    }
    bool global = ppm->job->options->radius_schedule == RADIUS_GLOBAL;
    int t = 0;
    int range = 0;
    for (int y = 0; y < ppm->height; y++) {
        const LaneHits *row = &ppm->lane_hits[y];
        int next = 0;
        for (int x = 0; x < ppm->width; x++) {
            int pixel = y * ppm->width + x;
            while (range + 1 < PPM_RANGES && pixel >= range_first_pixel(ppm, range + 1)) {
                range++;
            }
            ppm->pixel_targets[pixel] = t;
            const HitPoint *hp = &ppm->hits[pixel];
            if (!hp->valid) {
                continue;
            }
            PixelStat *stat = &ppm->stats[pixel];
            if (!global && stat->gather.radius == 0.0 && ppm->radius_adapt <= 0.0) {
                stat->gather.radius = ppm->r0;   /* initial_radius without adaptation */
            }
            bool late = !global && stat->gather.radius == 0.0;
            double radius = global ? ppm->pass_radius : late ? ppm->r0 : stat->gather.radius;
            const float *resp = ppm->hp_response + (size_t)pixel * (size_t)ppm->lanes;
            add_target(ppm, t++, hp, hp->lane >= 0 ? resp + hp->lane : resp, radius, late,
                       range);
            for (; next < row->count && row->pixel[next] == pixel; next++) {
                add_target(ppm, t++, &row->hp[next], &row->response[next], radius, late,
                           range);
            }
        }
    }
    ppm->pixel_targets[pixels] = t;
    ppm->target_count = t;
    return hgrid_build(ppm->grid, ppm->centres, ppm->radii, t, ppm->diag);
}

/* A batch's pairs of range r, chunk by chunk: a settled target's pairs into its sums; a late
 * one's kept, in order, for settle_late. */
static void reduce_ranges(void *ctx, int begin, int end, int worker)
{
    (void)worker;
    Ppm *ppm = ctx;
    int chunks = ppm->chunk_count - ppm->batch_first;
    chunks = chunks < PPM_BATCH_CHUNKS ? chunks : PPM_BATCH_CHUNKS;
    for (int r = begin; r < end; r++) {
        PairList *late = &ppm->late_pairs[r];
        late->count = 0;
        for (int c = 0; c < chunks; c++) {
            PairList *list = &ppm->pair_lists[(size_t)c * PPM_RANGES + (size_t)r];
            for (int k = 0; k < list->count; k++) {
                const Pair *pair = &list->pairs[k];
                if (target_of(ppm, pair->target)->late) {
                    if (!pair_list_push(late, pair)) {
                        ppm->failed = true;
                    }
                    continue;
                }
                TargetSum *sum = &ppm->sums[pair->target];
                for (int ch = 0; ch < 3; ch++) {
                    sum->phi[ch] += (double)pair->xyz[ch];
                }
                sum->m++;
            }
            list->count = 0;
        }
    }
}

/* Orders range r's late pairs by target, keeping each target's in chunk order (a counting
 * sort): pairs of target t end up in sorted[offset[t - t0] .. offset[t - t0 + 1]). */
static bool sort_late(const Ppm *ppm, int r, Pair **sorted, int **offset, int *t0)
{
    const PairList *late = &ppm->late_pairs[r];
    int first = ppm->pixel_targets[range_first_pixel(ppm, r)];
    int last = ppm->pixel_targets[range_first_pixel(ppm, r + 1)];
    *t0 = first;
    *offset = calloc((size_t)(last - first) + 1, sizeof(int));
    *sorted = malloc(sizeof(Pair) * ((size_t)late->count + 1));
    if (!*offset || !*sorted) {
        return false;
    }
    for (int k = 0; k < late->count; k++) {
        (*offset)[late->pairs[k].target - first + 1]++;
    }
    for (int t = 0; t < last - first; t++) {
        (*offset)[t + 1] += (*offset)[t];
    }
    for (int k = 0; k < late->count; k++) {
        int slot = late->pairs[k].target - first;
        (*sorted)[(*offset)[slot]++] = late->pairs[k];
    }
    for (int t = last - first; t > 0; t--) {
        (*offset)[t] = (*offset)[t - 1];
    }
    (*offset)[0] = 0;
    return true;
}

/* Range r's late pixels: the crowd of each (its first target's pairs: every photon within r0,
 * either side) into ppm->crowd when `count_only`; otherwise its radius (initial_radius's rule,
 * from the same photons: the K-th nearest, within [r0 / 1000, r0]) and, within it, its
 * targets' pairs into their sums. */
static void settle_ranges(Ppm *ppm, int r, bool count_only)
{
    Pair *sorted = NULL;
    int *offset = NULL;
    int t0 = 0;
    double *distances = NULL;
    if (!sort_late(ppm, r, &sorted, &offset, &t0)) {
        ppm->failed = true;
    }
    int end = range_first_pixel(ppm, r + 1);
    for (int pixel = range_first_pixel(ppm, r); !ppm->failed && pixel < end; pixel++) {
        int first = ppm->pixel_targets[pixel];
        int last = ppm->pixel_targets[pixel + 1];
        if (first == last || !target_of(ppm, first)->late) {
            continue;
        }
        const Pair *own = sorted + offset[first - t0];
        int own_count = offset[first - t0 + 1] - offset[first - t0];
        if (count_only) {
            ppm->crowd[pixel] = own_count;
            continue;
        }
        double distance = INFINITY;
        int k = ppm->radius_photons;
        if (k > 0 && own_count >= k) {
            free(distances);
            distances = malloc(sizeof(double) * (size_t)own_count);
            if (!distances) {
                ppm->failed = true;
                break;
            }
            for (int i = 0; i < own_count; i++) {
                distances[i] = own[i].distance2;
            }
            distance = sqrt(order_stat_kth(distances, (size_t)own_count, (size_t)k));
        }
        double radius = radius_from_kth(ppm, distance);
        double r2 = radius * radius;
        ppm->stats[pixel].gather.radius = radius;
        for (int t = first; t < last; t++) {
            target_of(ppm, t)->late = false;
            ppm->radii[t] = (float)radius;
            TargetSum *sum = &ppm->sums[t];
            for (int i = offset[t - t0]; i < offset[t - t0 + 1]; i++) {
                const Pair *pair = &sorted[i];
                if (pair->front && pair->distance2 < r2) {
                    for (int ch = 0; ch < 3; ch++) {
                        sum->phi[ch] += (double)pair->xyz[ch];
                    }
                    sum->m++;
                }
            }
        }
    }
    free(distances);
    free(sorted);
    free(offset);
}

static void count_late(void *ctx, int begin, int end, int worker)
{
    (void)worker;
    for (int r = begin; r < end; r++) {
        settle_ranges(ctx, r, true);
    }
}

static void settle_late(void *ctx, int begin, int end, int worker)
{
    (void)worker;
    for (int r = begin; r < end; r++) {
        settle_ranges(ctx, r, false);
    }
}

/* After a batch: its pairs reduced, and late pixels (the first batch's) settled. */
static bool finish_batch(Ppm *ppm, bool any_late)
{
    par_for(ppm->job->pool, PPM_RANGES, 1, reduce_ranges, ppm);
    if (!ppm->failed && any_late && ppm->radius_adapt > 0.0 && ppm->radius_photons == 0) {
        size_t pixels = (size_t)ppm->width * (size_t)ppm->height;
        ppm->crowd = malloc(sizeof(int) * pixels);
        if (!ppm->crowd) {
            return diag_runtime(ppm->diag, NULL, "out of memory choosing the initial radius");
        }
        for (size_t i = 0; i < pixels; i++) {
            ppm->crowd[i] = -1;
        }
        par_for(ppm->job->pool, PPM_RANGES, 1, count_late, ppm);
        choose_k_from_crowds(ppm, pixels);
        free(ppm->crowd);
        ppm->crowd = NULL;
    }
    if (!ppm->failed && any_late) {
        par_for(ppm->job->pool, PPM_RANGES, 1, settle_late, ppm);
        /* The settled balls shrank from r0: the later batches look them up at their radius. */
        if (!ppm->failed) {
            hgrid_shrink(ppm->grid, ppm->radii);
        }
    }
    return ppm->failed ? diag_runtime(ppm->diag, NULL, "out of memory in the photon deposit")
                       : true;
}

/* The pass's sums into the pixels: flux summed over a pixel's targets in order, M their
 * mean. */
static void combine_rows(void *ctx, int begin, int end, int worker)
{
    (void)worker;
    Ppm *ppm = ctx;
    bool global = ppm->job->options->radius_schedule == RADIUS_GLOBAL;
    for (int pixel = begin * ppm->width; pixel < end * ppm->width; pixel++) {
        int first = ppm->pixel_targets[pixel];
        int last = ppm->pixel_targets[pixel + 1];
        if (first == last) {
            continue;
        }
        double phi[3] = {0.0, 0.0, 0.0};
        int64_t m = 0;
        for (int t = first; t < last; t++) {
            for (int ch = 0; ch < 3; ch++) {
                phi[ch] += ppm->sums[t].phi[ch];
            }
            m += ppm->sums[t].m;
        }
        PixelStat *stat = &ppm->stats[pixel];
        double radius = global ? ppm->pass_radius : stat->gather.radius;
        update_pixel(ppm, stat, phi, (double)m / (last - first), radius);
    }
}

/* A pass that indexes its hit points: photons traced batch by batch, each record deposited into
 * the hit points whose ball holds it; no photon records. Order: a target's sums add its pairs
 * in chunk order and, within a chunk, in tracing order, whatever the thread count. */
static void deposit_pass(Ppm *ppm, size_t lane_hit_count)
{
    const RenderJob *job = ppm->job;
    double t0 = now_seconds();
    if (!build_targets(ppm, lane_hit_count)) {
        ppm->failed = true;
        return;
    }
    bool any_late = false;
    for (int t = 0; t < ppm->target_count && !any_late; t++) {
        any_late = target_of(ppm, t)->late;
    }
    double lookup = now_seconds() - t0;
    for (int c = 0; c < ppm->chunk_count; c++) {
        ppm->chunks[c].deposit_seconds = 0.0;
    }
    for (int first = 0; first < ppm->chunk_count; first += PPM_BATCH_CHUNKS) {
        ppm->batch_first = first;
        int count = ppm->chunk_count - first < PPM_BATCH_CHUNKS ? ppm->chunk_count - first
                                                                 : PPM_BATCH_CHUNKS;
        par_for(job->pool, count, 1, photon_chunks_batch, ppm);
        if (par_cancelled(job->pool)) {
            return;   /* the pass loop restores the last whole pass */
        }
        size_t pairs = 0;
        for (int c = first; c < first + count; c++) {
            if (ppm->chunks[c].failed) {
                ppm->failed = true;
                diag_runtime(ppm->diag, NULL, "out of memory in the photon deposit");
                return;
            }
            for (int r = 0; r < PPM_RANGES; r++) {
                pairs += (size_t)ppm->chunks[c].lists[r].count;
            }
        }
        ppm->batch_pairs = pairs > ppm->batch_pairs ? pairs : ppm->batch_pairs;
        double t1 = now_seconds();
        if (!finish_batch(ppm, any_late)) {
            ppm->failed = true;
            return;
        }
        any_late = false;   /* settled in the first batch */
        lookup += now_seconds() - t1;
    }
    double t2 = now_seconds();
    par_for(job->pool, ppm->height, PPM_ROWS_PER_CHUNK, combine_rows, ppm);
    lookup += now_seconds() - t2;
    /* The deposits' time is summed over the workers that traced in parallel: as wall time, the
     * share of each. */
    double deposits = 0.0;
    for (int c = 0; c < ppm->chunk_count; c++) {
        deposits += ppm->chunks[c].deposit_seconds;
    }
    lookup += deposits / par_thread_count(job->pool);
    ppm->lookup_seconds += lookup;
    ppm->photons_emitted += (uint64_t)job->options->photons;
}

/* ---- the pass -------------------------------------------------------------------------------- */

/* Whether passes index their hit points (deposit_pass) rather than their photon records
 * (photon_pass): render.ppm_index; auto takes the hit points where the photons per pass are at
 * least PPM_HIT_INDEX_PHOTONS times the pixels, the photon records elsewhere. The photon index
 * is faster once the hit points are many (a photon's deposit costs a few cache misses in a
 * large grid, a hit point's gather reads runs of records); with few hit points the two are
 * about as fast and the hit-point index needs far less memory, since it stores no records
 * (docs/measurements.md, ppm index). Both bound their memory by batches. A function of the
 * options alone, so every pass of a render, and of any range of it, decides alike. */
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

/* The chunks per batch of a pass that indexes its photon records: as many as PPM_RECORDS_PER_PHOTON
 * records a photon would fit in PPM_PHOTON_INDEX_BYTES with the lookup's copies, and at least
 * the first batch that sets initial radii. A function of the options alone. */
static int photon_batch_chunks(const Ppm *ppm)
{
    double chunk = PPM_PHOTON_CHUNK * PPM_RECORDS_PER_PHOTON *
                   (double)plook_bytes_per_point(false, record_bytes(ppm->lanes));
    double chunks = floor(PPM_PHOTON_INDEX_BYTES / chunk);
    return chunks > PPM_BATCH_CHUNKS ? (int)fmin(chunks, INT32_MAX) : PPM_BATCH_CHUNKS;
}

/* A pass that indexes its photon records, batch by batch: the batch's photons traced and
 * stored, then each hit point gathers the records within its radius, adding to its pixel's
 * pass sums; the pixels are updated after the last batch. False when the pass failed or was
 * cancelled. */
static bool photon_pass(Ppm *ppm)
{
    const RenderJob *job = ppm->job;
    size_t pixels = (size_t)ppm->width * (size_t)ppm->height;
    memset(ppm->pass_sums, 0, sizeof(PassSum) * pixels);
    int batch = photon_batch_chunks(ppm);
    double lookup = 0.0;
    size_t bytes = 0;
    for (int first = 0; first < ppm->chunk_count; first += batch) {
        ppm->batch_first = first;
        int count = ppm->chunk_count - first < batch ? ppm->chunk_count - first : batch;
        par_for(job->pool, count, 1, photon_chunks_batch, ppm);
        if (par_cancelled(job->pool)) {
            return false;   /* chunks were skipped: the pass loop restores the last whole pass */
        }
        if (!batch_spans(ppm, first, count)) {
            ppm->failed = true;
            return false;
        }
        ppm->counters[0].photons_stored += (uint64_t)ppm->photon_count;
        double t0 = now_seconds();
        /* Cells as large as this pass's largest gather: the global radius, or the largest pixel
         * radius (radii only shrink; a new pixel's is at most r0). */
        bool global = job->options->radius_schedule == RADIUS_GLOBAL;
        double largest = global ? ppm->pass_radius : 0.0;
        for (size_t i = 0; !global && i < pixels; i++) {
            if (ppm->hits[i].valid) {
                double r = ppm->stats[i].gather.radius;
                largest = fmax(largest, r > 0.0 ? r : ppm->r0);
            }
        }
        float max_radius = (float)(PPM_CELL_RADII * largest);
        bool built = plook_build_spans(ppm->lookup, job->pool, ppm->spans, count,
                                       record_bytes(ppm->lanes), max_radius, ppm->diag);
        /* The lookup holds its copies: the chunks' buffers go to the chunks traced next, the
         * next batch's or, after the last batch, the next pass's first. */
        for (int c = first; c < first + count; c++) {
            int next = c + batch < ppm->chunk_count ? c + batch : c - first;
            chunk_hand_over(&ppm->chunks[c], &ppm->chunks[next]);
        }
        if (!built) {
            ppm->failed = true;
            return false;
        }
        if (first == 0 && ppm->radius_adapt > 0.0 && ppm->radius_photons == 0 &&
            !choose_radius_photons(ppm)) {
            ppm->failed = true;
            return false;
        }
        par_for(job->pool, ppm->height, PPM_ROWS_PER_CHUNK, gather_rows, ppm);
        lookup += now_seconds() - t0;
        if (ppm->failed) {
            diag_runtime(ppm->diag, NULL, "out of memory in the photon gather");
            return false;
        }
        size_t batch_bytes = plook_bytes(ppm->lookup);
        bytes = batch_bytes > bytes ? batch_bytes : bytes;
        /* The lookup's buffers are kept for the next batch: with the chunks' they hold what
         * this batch's build held. */
    }
    double t1 = now_seconds();
    par_for(job->pool, ppm->height, PPM_ROWS_PER_CHUNK, finish_rows, ppm);
    ppm->lookup_seconds += lookup + (now_seconds() - t1);
    ppm->photons_emitted += (uint64_t)job->options->photons;
    ppm->batch_bytes = bytes;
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
        ppm->pass_radius = ppm_global_radius(ppm->r0, pass, (double)job->options->alpha);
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
    size_t bytes = (size_t)ppm->width * (size_t)ppm->height *
                       (sizeof(HitPoint) + sizeof(PixelStat) + sizeof(float) * (size_t)ppm->lanes) +
                   lane_hit_count * (sizeof(int) + sizeof(HitPoint) + sizeof(float));
    ppm->deposit = index_hit_points(ppm);
    if (ppm->deposit) {
        ppm->hit_index_passes++;
        ppm->batch_pairs = 0;
        deposit_pass(ppm, lane_hit_count);
        if (ppm->failed || par_cancelled(job->pool)) {
            return;
        }
        for (int c = 0; c < ppm->chunk_count; c++) {
            ppm->counters[0].photons_stored += (uint64_t)ppm->chunks[c].count;
        }
        bytes += (size_t)ppm->target_count * (ppm->target_stride + 5 * sizeof(float) +
                                              sizeof(TargetSum)) +
                 hgrid_bytes(ppm->grid) + ppm->batch_pairs * sizeof(Pair);
    } else {
        if (!photon_pass(ppm)) {
            return;
        }
        bytes += ppm->batch_bytes;
    }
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
    double pass_radius;
    double lookup_seconds;
    uint64_t peak_bytes;
    int64_t radius_photons;      /* the adaptive radius's K, chosen in the first pass */
    int64_t hit_index_passes;
} PpmScalars;

/* The one place that says what a checkpoint of photon mapping holds: the per-pixel statistics
 * (N, R, tau, the direct sums; R = 0 until a pixel's first hit point), the adaptive radius's K,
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
    ppm->pass_radius = sc.pass_radius;
    ppm->lookup_seconds = sc.lookup_seconds;
    ppm->peak_bytes = (size_t)sc.peak_bytes;
    ppm->radius_photons = (int)sc.radius_photons;
    ppm->hit_index_passes = sc.hit_index_passes;
    return true;
}

static void ppm_free(Ppm *ppm, int workers)
{
    for (int c = 0; c < ppm->chunk_count && ppm->chunks; c++) {
        free(ppm->chunks[c].positions);
        free(ppm->chunks[c].records);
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
    plook_destroy(ppm->lookup);
    plook_destroy(ppm->first_lookup);
    hgrid_destroy(ppm->grid);
    free(ppm->targets);
    free(ppm->centres);
    free(ppm->radii);
    free(ppm->sums);
    free(ppm->target_range);
    free(ppm->pixel_targets);
    free(ppm->pass_sums);
    free(ppm->spans);
    for (int i = 0; i < PPM_BATCH_CHUNKS * PPM_RANGES && ppm->pair_lists; i++) {
        free(ppm->pair_lists[i].pairs);
    }
    free(ppm->pair_lists);
    for (int r = 0; r < PPM_RANGES && ppm->late_pairs; r++) {
        free(ppm->late_pairs[r].pairs);
    }
    free(ppm->late_pairs);
}

bool ppm_render(const RenderJob *job, Film *film, RenderStats *stats, Diag *diag)
{
    if (job->lattice.step > 1) {
        /* The eye pass, the hit points' index and the initial radius's footprint are the
         * whole frame's; only pt's pilot renders a lattice (render.c). */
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
    /* Whole cache lines per target, so a deposit's read of one is one line for three lanes. */
    ppm.target_stride = (sizeof(Target) + 3 * sizeof(float) * (size_t)ppm.lanes + 63) / 64 * 64;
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
    ppm.pixel_targets = calloc(pixels + 1, sizeof(int));
    ppm.pass_sums = calloc(pixels, sizeof(PassSum));
    ppm.spans = calloc((size_t)ppm.chunk_count + 1, sizeof(PlookSpan));
    ppm.pair_lists = calloc((size_t)PPM_BATCH_CHUNKS * PPM_RANGES, sizeof(PairList));
    ppm.late_pairs = calloc(PPM_RANGES, sizeof(PairList));
    if (!ppm.stats || !ppm.hits || !ppm.hp_response || !ppm.lane_hits || !ppm.chunks ||
        !ppm.scratch || !ppm.counters || !ppm.pixel_targets ||
        !ppm.pass_sums || !ppm.spans ||
        !ppm.pair_lists || !ppm.late_pairs) {
        ppm_free(&ppm, workers);
        return diag_runtime(diag, NULL, "out of memory for photon mapping at %dx%d",
                            ppm.width, ppm.height);
    }
    ppm.lookup = plook_create(diag);
    ppm.first_lookup = ppm.lookup ? plook_create(diag) : NULL;
    ppm.grid = ppm.first_lookup ? hgrid_create(diag) : NULL;
    bool have_scratch = ppm.grid != NULL;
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
    integ_counters_into_stats(ppm.counters, workers, stats);
    stats->photons = ppm.photons_emitted;
    stats->lookup_seconds = ppm.lookup_seconds;
    stats->hit_index_passes = (int)ppm.hit_index_passes;
    stats->initial_radius = ppm.r0;
    stats->final_min_radius = ppm.pass_radius;
    if (job->options->radius_schedule == RADIUS_PROGRESSIVE) {
        stats->final_min_radius = ppm.r0;
        for (size_t i = 0; i < pixels; i++) {
            if (ppm.stats[i].gather.radius > 0.0) {
                stats->final_min_radius =
                    fmin(stats->final_min_radius, ppm.stats[i].gather.radius);
            }
        }
    }
    stats->bytes_per_hit_point =
        sizeof(HitPoint) + sizeof(PixelStat) + sizeof(float) * (size_t)ppm.lanes;
    stats->bytes_per_photon = plook_bytes_per_point(false, record_bytes(ppm.lanes));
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
