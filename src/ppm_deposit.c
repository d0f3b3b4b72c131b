/* ppm_deposit: photon mapping's hit-point index kind (ppm_internal.h). Before a pass's photons
 * are traced, its hit points become targets (a pixel's hit point, then its split lanes') whose
 * balls the hit grid (hit_grid.h) indexes; each photon record, as it is traced, is deposited
 * into the targets whose ball holds it, as pairs in per-chunk lists by range of pixels, and no
 * record is kept. After each batch of PPM_BATCH_CHUNKS chunks the pairs are reduced into the
 * targets' sums in chunk order, in parallel over the ranges; a pixel without a radius yet
 * (late) keeps every photon of the first batch within r0, on either side, until the batch
 * settles its radius by the K-th nearest of them, as the photon index's initial radius does.
 * After the last batch the targets' sums go into the pixels' statistics. */

#include "ppm_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "diag.h"
#include "hit_grid.h"
#include "order_stat.h"
#include "parallel.h"

/* Deposits are reduced in this many ranges of pixels, in parallel (a constant: the reduction
 * order must not depend on the thread count). */
#define PPM_RANGES 64
/* One deposit in this many is timed (and counted this many times) for the lookup's share. */
#define PPM_TIMING_STRIDE 16

/* A hit point as a photon's deposit reads it, all in one cache line for three lanes
 * (target_of: PpmDeposit's targets hold target_stride bytes each). Its centre and radius are in
 * PpmDeposit's centres and radii, the arrays the hit grid indexes. */
typedef struct Target {
    Vec3 n;              /* unit normal on the eye's side */
    int16_t lane;        /* -1: every lane; else the one lane */
    bool late;           /* its pixel has no radius yet: the ball is r0 and every photon within
                            it is kept, both sides, until settle_late picks the radius */
    bool connected;      /* the hit point's (HitPoint): caustic records are left out */
    float rw[];          /* per lane (one for a single-lane target), the response times the
                            lane's XYZ weights: 3 floats each */
} Target;

/* One photon record within one target's ball. */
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

/* A target's sums over one pass. */
typedef struct TargetSum {
    double phi[3];
    int64_t m;
} TargetSum;

/* The deposits one chunk of photons made, as one worker traced them. */
typedef struct DepositChunk {
    HgridScratch *scratch;   /* the tracing worker's, for the hit grid's queries
                                (deposit_chunks) */
    int count;           /* records, for the statistics */
    PairList *lists;     /* this chunk's PPM_RANGES pair lists */
    unsigned ticks;      /* deposits so far, for the timing stride */
    double deposit_seconds;
    bool failed;         /* out of memory while tracing (reported after the pass) */
} DepositChunk;

typedef struct PpmDeposit {
    Ppm *ppm;
    int workers;
    DepositChunk *chunks;        /* the pass's, ppm->chunk_count */
    HitGrid *grid;               /* of render.ppm_lookup's kind */
    HgridScratch **scratch;      /* one per worker, for the grid's queries */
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
} PpmDeposit;

static Target *target_of(const PpmDeposit *d, int t)
{
    return (Target *)(void *)(d->targets + (size_t)t * d->target_stride);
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

/* ---- deposits -------------------------------------------------------------------------------- */

/* The photon at `q` (arriving along `dir`, lane `lane`, `power`) into the candidates that hold
 * it: a pair per target whose ball holds it strictly (|q - centre| < radius, in double from
 * the floats, as the photon index's test), arriving on the eye's side or, for a late target,
 * on either side. */
static void deposit_into(const PpmDeposit *d, DepositChunk *chunk, const HgridItem *items,
                         const int *balls, const uint64_t *tags, uint64_t tag, int count,
                         const float q[3], Vec3 dir, int lane, const Spec *power,
                         bool caustic, PathCounters *counters)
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
        const Target *tg = target_of(d, t);
        /* A caustic record at a connected hit point is the camera's splat; a late target keeps
         * it for its radius only, as the photon index's initial radius counts every record. */
        bool front = v3_dot(dir, tg->n) < 0.0f && !(caustic && tg->connected);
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
        if (!pair_list_push(&chunk->lists[d->target_range[t]], &pair)) {
            chunk->failed = true;
            return;
        }
    }
}

bool ppm_deposit_photon(const PpmDeposit *d, DepositChunk *chunk, const Hit *hit, Vec3 dir,
                        int lane, const Spec *power, bool caustic, PathCounters *counters)
{
    chunk->count++;   /* records, for the statistics */
    bool timed = chunk->ticks++ % PPM_TIMING_STRIDE == 0;
    double t0 = timed ? ppm_now_seconds() : 0.0;
    float q[3] = {hit->p.x, hit->p.y, hit->p.z};
    HgridCandidates c;
    if (!hgrid_query(d->grid, q, chunk->scratch, &c)) {
        chunk->failed = true;   /* the scratch could not grow */
        return false;
    }
    deposit_into(d, chunk, c.cell, c.cell_ball, c.cell_tag, c.tag, c.cell_count, q, dir, lane,
                 power, caustic, counters);
    deposit_into(d, chunk, c.wide, c.wide_ball, NULL, 0, c.wide_count, q, dir, lane, power,
                 caustic, counters);
    if (timed) {
        chunk->deposit_seconds += (ppm_now_seconds() - t0) * PPM_TIMING_STRIDE;
    }
    return !chunk->failed;
}

/* The chunks of the batch in flight, traced and deposited. Each is worked on as a local copy,
 * written back at the end, and the worker's counters are kept on its stack: neighbouring
 * workers' chunks and counters share cache lines (written there per deposit, they would make
 * two threads slower than one). */
static void deposit_chunks(void *ctx, int begin, int end, int worker)
{
    PpmDeposit *d = ctx;
    PathCounters counters = {0};
    for (int c = d->batch_first + begin; c < d->batch_first + end; c++) {
        DepositChunk local = d->chunks[c];
        local.scratch = d->scratch[worker];
        local.count = 0;
        local.lists = d->pair_lists + (size_t)(c - d->batch_first) * PPM_RANGES;
        PhotonSink sink = {NULL, &local, local.failed, NULL};
        ppm_trace_chunk(d->ppm, c, &sink, &counters);
        d->chunks[c] = local;
    }
    integ_counters_add(&d->ppm->counters[worker], &counters);
}

/* ---- the targets ----------------------------------------------------------------------------- */

/* The pixels of reduction range r: [r P / PPM_RANGES, (r + 1) P / PPM_RANGES). */
static int range_first_pixel(const Ppm *ppm, int r)
{
    return (int)((int64_t)ppm->width * ppm->height * r / PPM_RANGES);
}

static bool reserve_targets(PpmDeposit *d, int count)
{
    if (count <= d->target_capacity && d->targets) {
        return true;
    }
    int capacity = count + count / 4 + 16;
    unsigned char *targets = realloc(d->targets, d->target_stride * (size_t)capacity);
    if (targets) {
        d->targets = targets;
    }
    float *centres = realloc(d->centres, sizeof(float) * 3 * (size_t)capacity);
    if (centres) {
        d->centres = centres;
    }
    float *radii = realloc(d->radii, sizeof(float) * (size_t)capacity);
    if (radii) {
        d->radii = radii;
    }
    TargetSum *sums = realloc(d->sums, sizeof(TargetSum) * (size_t)capacity);
    if (sums) {
        d->sums = sums;
    }
    int *range = realloc(d->target_range, sizeof(int) * (size_t)capacity);
    if (range) {
        d->target_range = range;
    }
    if (!targets || !centres || !radii || !sums || !range) {
        return false;
    }
    d->target_capacity = capacity;
    return true;
}

static void add_target(PpmDeposit *d, int t, const HitPoint *hp, const float *resp,
                       double radius, bool late, int range)
{
    const Wavelengths *wl = &d->ppm->wl;
    Target *tg = target_of(d, t);
    tg->n = hp->n;
    tg->lane = (int16_t)hp->lane;
    tg->late = late;
    tg->connected = hp->connected;
    float *rw = tg->rw;
    int lanes = hp->lane >= 0 ? 1 : wl->count;
    for (int i = 0; i < lanes; i++) {
        const float *w = wl->weight[hp->lane >= 0 ? hp->lane : i];
        for (int ch = 0; ch < 3; ch++) {
            rw[3 * i + ch] = resp[i] * w[ch];
        }
    }
    d->centres[3 * (size_t)t + 0] = hp->p.x;
    d->centres[3 * (size_t)t + 1] = hp->p.y;
    d->centres[3 * (size_t)t + 2] = hp->p.z;
    d->radii[t] = (float)radius;
    d->target_range[t] = range;
    memset(&d->sums[t], 0, sizeof(TargetSum));
}

/* The pass's targets, pixel by pixel (its hit point, then its split lanes' in lane order), and
 * the grid over their balls: the pixel's radius, the pass's radius (global schedule) or, for a
 * pixel without a radius yet, r0 (late: settle_late picks the radius from the first batch). */
static bool build_targets(PpmDeposit *d, size_t lane_hit_count)
{
    Ppm *ppm = d->ppm;
    size_t pixels = (size_t)ppm->width * (size_t)ppm->height;
    if (pixels + lane_hit_count > INT32_MAX || !reserve_targets(d, (int)(pixels +
                                                                         lane_hit_count))) {
        return diag_runtime(ppm->diag, NULL, "out of memory indexing the hit points");
    }
    bool global = ppm->job->options->radius_schedule == RADIUS_GLOBAL;
    int t = 0;
    int range = 0;
    for (int y = 0; y < ppm->height; y++) {
        if (par_cancelled(ppm->job->pool)) {
            return true;   /* ppm_deposit_pass drops the pass */
        }
        const LaneHits *row = &ppm->lane_hits[y];
        int next = 0;
        for (int x = 0; x < ppm->width; x++) {
            int pixel = y * ppm->width + x;
            while (range + 1 < PPM_RANGES && pixel >= range_first_pixel(ppm, range + 1)) {
                range++;
            }
            d->pixel_targets[pixel] = t;
            const HitPoint *hp = &ppm->hits[pixel];
            if (!hp->valid) {
                continue;
            }
            PixelStat *stat = &ppm->stats[pixel];
            if (!global && stat->gather.radius == 0.0 && ppm->radius_adapt <= 0.0) {
                stat->gather.radius = ppm->r0;   /* the initial radius without adaptation */
            }
            bool late = !global && stat->gather.radius == 0.0;
            double radius = global ? ppm->pass_radius : late ? ppm->r0 : stat->gather.radius;
            const float *resp = ppm->hp_response + (size_t)pixel * (size_t)ppm->lanes;
            add_target(d, t++, hp, hp->lane >= 0 ? resp + hp->lane : resp, radius, late, range);
            for (; next < row->count && row->pixel[next] == pixel; next++) {
                add_target(d, t++, &row->hp[next], &row->response[next], radius, late, range);
            }
        }
    }
    d->pixel_targets[pixels] = t;
    d->target_count = t;
    return hgrid_build(d->grid, d->centres, d->radii, t, ppm->diag);
}

/* ---- reducing a batch ------------------------------------------------------------------------ */

/* A batch's pairs of range r, chunk by chunk: a settled target's pairs into its sums; a late
 * one's kept, in order, for settle_late. */
static void reduce_ranges(void *ctx, int begin, int end, int worker)
{
    (void)worker;
    PpmDeposit *d = ctx;
    int chunks = d->ppm->chunk_count - d->batch_first;
    chunks = chunks < PPM_BATCH_CHUNKS ? chunks : PPM_BATCH_CHUNKS;
    for (int r = begin; r < end; r++) {
        PairList *late = &d->late_pairs[r];
        late->count = 0;
        for (int c = 0; c < chunks; c++) {
            PairList *list = &d->pair_lists[(size_t)c * PPM_RANGES + (size_t)r];
            for (int k = 0; k < list->count; k++) {
                const Pair *pair = &list->pairs[k];
                if (target_of(d, pair->target)->late) {
                    if (!pair_list_push(late, pair)) {
                        d->ppm->failed = true;
                    }
                    continue;
                }
                TargetSum *sum = &d->sums[pair->target];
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
static bool sort_late(const PpmDeposit *d, int r, Pair **sorted, int **offset, int *t0)
{
    const PairList *late = &d->late_pairs[r];
    int first = d->pixel_targets[range_first_pixel(d->ppm, r)];
    int last = d->pixel_targets[range_first_pixel(d->ppm, r + 1)];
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
 * either side) into ppm->crowd when `count_only`; otherwise its radius (the photon index's
 * initial radius rule, from the same photons: the K-th nearest, within [r0 / 1000, r0]) and,
 * within it, its targets' pairs into their sums. */
static void settle_ranges(PpmDeposit *d, int r, bool count_only)
{
    Ppm *ppm = d->ppm;
    Pair *sorted = NULL;
    int *offset = NULL;
    int t0 = 0;
    double *distances = NULL;
    if (!sort_late(d, r, &sorted, &offset, &t0)) {
        ppm->failed = true;
    }
    int end = range_first_pixel(ppm, r + 1);
    for (int pixel = range_first_pixel(ppm, r); !ppm->failed && pixel < end; pixel++) {
        int first = d->pixel_targets[pixel];
        int last = d->pixel_targets[pixel + 1];
        if (first == last || !target_of(d, first)->late) {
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
        double radius = ppm_radius_from_kth(ppm, distance);
        double r2 = radius * radius;
        ppm->stats[pixel].gather.radius = radius;
        for (int t = first; t < last; t++) {
            target_of(d, t)->late = false;
            d->radii[t] = (float)radius;
            TargetSum *sum = &d->sums[t];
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
static bool finish_batch(PpmDeposit *d, bool any_late)
{
    Ppm *ppm = d->ppm;
    par_for(ppm->job->pool, PPM_RANGES, 1, reduce_ranges, d);
    if (!ppm->failed && any_late && ppm->radius_adapt > 0.0 && ppm->radius_photons == 0) {
        size_t pixels = (size_t)ppm->width * (size_t)ppm->height;
        ppm->crowd = malloc(sizeof(int) * pixels);
        if (!ppm->crowd) {
            return diag_runtime(ppm->diag, NULL, "out of memory choosing the initial radius");
        }
        for (size_t i = 0; i < pixels; i++) {
            ppm->crowd[i] = -1;
        }
        par_for(ppm->job->pool, PPM_RANGES, 1, count_late, d);
        if (!par_cancelled(ppm->job->pool)) {   /* cancelled: counts are missing */
            ppm_choose_k(ppm, pixels);
        }
        free(ppm->crowd);
        ppm->crowd = NULL;
    }
    if (!ppm->failed && any_late) {
        par_for(ppm->job->pool, PPM_RANGES, 1, settle_late, d);
        /* The settled balls shrank from r0: the later batches look them up at their radius. */
        if (!ppm->failed && !par_cancelled(ppm->job->pool)) {
            hgrid_shrink(d->grid, d->radii);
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
    const PpmDeposit *d = ctx;
    const Ppm *ppm = d->ppm;
    bool global = ppm->job->options->radius_schedule == RADIUS_GLOBAL;
    for (int pixel = begin * ppm->width; pixel < end * ppm->width; pixel++) {
        int first = d->pixel_targets[pixel];
        int last = d->pixel_targets[pixel + 1];
        if (first == last) {
            continue;
        }
        double phi[3] = {0.0, 0.0, 0.0};
        int64_t m = 0;
        for (int t = first; t < last; t++) {
            for (int ch = 0; ch < 3; ch++) {
                phi[ch] += d->sums[t].phi[ch];
            }
            m += d->sums[t].m;
        }
        PixelStat *stat = &ppm->stats[pixel];
        double radius = global ? ppm->pass_radius : stat->gather.radius;
        ppm_update_pixel(ppm, stat, phi, (double)m / (last - first), radius);
    }
}

/* ---- the pass -------------------------------------------------------------------------------- */

/* Photons traced batch by batch, each record deposited into the hit points whose ball holds
 * it; no photon records. Order: a target's sums add its pairs in chunk order and, within a
 * chunk, in tracing order, whatever the thread count. */
bool ppm_deposit_pass(PpmDeposit *d, size_t lane_hit_count, size_t *bytes)
{
    Ppm *ppm = d->ppm;
    const RenderJob *job = ppm->job;
    d->batch_pairs = 0;
    double t0 = ppm_now_seconds();
    if (!build_targets(d, lane_hit_count)) {
        ppm->failed = true;
        return false;
    }
    if (par_cancelled(job->pool)) {
        return false;   /* the index may be incomplete: the pass loop restores the last pass */
    }
    bool any_late = false;
    for (int t = 0; t < d->target_count && !any_late; t++) {
        any_late = target_of(d, t)->late;
    }
    double lookup = ppm_now_seconds() - t0;
    for (int c = 0; c < ppm->chunk_count; c++) {
        d->chunks[c].deposit_seconds = 0.0;
    }
    for (int first = 0; first < ppm->chunk_count; first += PPM_BATCH_CHUNKS) {
        d->batch_first = first;
        int count = ppm->chunk_count - first < PPM_BATCH_CHUNKS ? ppm->chunk_count - first
                                                                 : PPM_BATCH_CHUNKS;
        par_for(job->pool, count, 1, deposit_chunks, d);
        if (par_cancelled(job->pool)) {
            return false;   /* the pass loop restores the last whole pass */
        }
        size_t pairs = 0;
        for (int c = first; c < first + count; c++) {
            if (d->chunks[c].failed) {
                ppm->failed = true;
                diag_runtime(ppm->diag, NULL, "out of memory in the photon deposit");
                return false;
            }
            for (int r = 0; r < PPM_RANGES; r++) {
                pairs += (size_t)d->chunks[c].lists[r].count;
            }
        }
        d->batch_pairs = pairs > d->batch_pairs ? pairs : d->batch_pairs;
        double t1 = ppm_now_seconds();
        if (!finish_batch(d, any_late)) {
            ppm->failed = true;
            return false;
        }
        any_late = false;   /* settled in the first batch */
        lookup += ppm_now_seconds() - t1;
    }
    double t2 = ppm_now_seconds();
    par_for(job->pool, ppm->height, PPM_ROWS_PER_CHUNK, combine_rows, d);
    lookup += ppm_now_seconds() - t2;
    /* The deposits' time is summed over the workers that traced in parallel: as wall time, the
     * share of each. */
    double deposits = 0.0;
    for (int c = 0; c < ppm->chunk_count; c++) {
        deposits += d->chunks[c].deposit_seconds;
    }
    lookup += deposits / par_thread_count(job->pool);
    ppm->lookup_seconds += lookup;
    ppm->photons_emitted += (uint64_t)job->options->photons;
    if (par_cancelled(job->pool)) {
        return false;
    }
    for (int c = 0; c < ppm->chunk_count; c++) {
        ppm->counters[0].photons_stored += (uint64_t)d->chunks[c].count;
    }
    *bytes = (size_t)d->target_count * (d->target_stride + 5 * sizeof(float) +
                                        sizeof(TargetSum)) +
             hgrid_bytes(d->grid) + d->batch_pairs * sizeof(Pair);
    return true;
}

/* ---- lifetime -------------------------------------------------------------------------------- */

PpmDeposit *ppm_deposit_create(Ppm *ppm, Diag *diag)
{
    int workers = par_thread_count(ppm->job->pool);
    size_t pixels = (size_t)ppm->width * (size_t)ppm->height;
    PpmDeposit *d = calloc(1, sizeof(PpmDeposit));
    if (d) {
        d->ppm = ppm;
        d->workers = workers;
        /* Whole cache lines per target, so a deposit's read of one is one line for three
         * lanes. */
        d->target_stride =
            (sizeof(Target) + 3 * sizeof(float) * (size_t)ppm->lanes + 63) / 64 * 64;
        d->chunks = calloc((size_t)ppm->chunk_count, sizeof(DepositChunk));
        d->pixel_targets = calloc(pixels + 1, sizeof(int));
        d->pair_lists = calloc((size_t)PPM_BATCH_CHUNKS * PPM_RANGES, sizeof(PairList));
        d->late_pairs = calloc(PPM_RANGES, sizeof(PairList));
        d->scratch = calloc((size_t)workers, sizeof(HgridScratch *));
    }
    if (!d || !d->chunks || !d->pixel_targets || !d->pair_lists || !d->late_pairs ||
        !d->scratch) {
        ppm_deposit_destroy(d);
        diag_runtime(diag, NULL, "out of memory for photon mapping at %dx%d", ppm->width,
                     ppm->height);
        return NULL;
    }
    d->grid = hgrid_create(diag);
    bool have_scratch = d->grid != NULL;
    for (int w = 0; w < workers && have_scratch; w++) {
        d->scratch[w] = hgrid_scratch_create(diag);
        have_scratch = d->scratch[w] != NULL;
    }
    if (!have_scratch) {
        ppm_deposit_destroy(d);
        return NULL;
    }
    hgrid_set_kind(d->grid, ppm_lookup_kind(ppm->job->options), ppm->job->pool);
    return d;
}

void ppm_deposit_destroy(PpmDeposit *d)
{
    if (!d) {
        return;
    }
    free(d->chunks);
    for (int w = 0; w < d->workers && d->scratch; w++) {
        hgrid_scratch_destroy(d->scratch[w]);
    }
    free(d->scratch);
    hgrid_destroy(d->grid);
    free(d->targets);
    free(d->centres);
    free(d->radii);
    free(d->sums);
    free(d->target_range);
    free(d->pixel_targets);
    for (int i = 0; i < PPM_BATCH_CHUNKS * PPM_RANGES && d->pair_lists; i++) {
        free(d->pair_lists[i].pairs);
    }
    free(d->pair_lists);
    for (int r = 0; r < PPM_RANGES && d->late_pairs; r++) {
        free(d->late_pairs[r].pairs);
    }
    free(d->late_pairs);
    free(d);
}
