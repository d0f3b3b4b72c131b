/* ppm_gather: photon mapping's photon-record index kind (ppm_internal.h). A pass traces its
 * photons in batches; each batch's records (position, direction, per-lane power) are stored by
 * the tracing chunks and handed to the photon lookup (photon_lookup.h), and every hit point then
 * gathers the records within its radius, in parallel over pixels (one writer each), into its
 * pixel's sums for the pass; after the last batch the sums go into the pixels' statistics. The
 * pass's first batch also gives new pixels their initial radius (the K-th nearest record) and,
 * in the render's first pass with hit points, K itself. A pixel sums its records in the
 * lookup's order, a function of the records and the query alone. */

#include "ppm_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "diag.h"
#include "parallel.h"
#include "photon_lookup.h"

/* A pass traces its photons in batches whose records, at this many per photon (a white closed
 * box stores about 12), fit in this many bytes with the lookup's copies (photon_batch_chunks),
 * or of at least this many photons a pixel when that is more: every batch is a query for each
 * hit point, so below about half a photon a pixel the queries cost more than the records they
 * find (at 1920x1080 with 10^6 photons a pass, five batches of 256 MB took 15 % more CPU time
 * than one; docs/measurements.md, lookup share as the work grows). The index's memory then
 * grows with the image as the hit points' does. */
#define PPM_PHOTON_INDEX_BYTES (256.0 * 1048576.0)
#define PPM_BATCH_PHOTONS_PER_PIXEL 0.5
#define PPM_RECORDS_PER_PHOTON 16.0
/* The photon index's cells, in largest gather radii: larger cells mean fewer buckets a query
 * visits (each a cache miss), smaller ones fewer records that miss its ball. One radius is
 * clearly slower; from 2 radii on the lookup's share of a pass changes little
 * (docs/measurements.md, photon index cell size). */
#define PPM_CELL_RADII 3.0

/* One stored photon, the photon lookup's payload; its position is the lookup's point.
 * record_bytes(lanes) each: kept small, as with 10^6 photons a pass and ~12 records per photon
 * in a white room every byte is 12 MB. */
typedef struct PhotonRecord {
    int16_t wi[2];       /* toward where it came from, octahedral encoding (~1e-4 rad) */
    int16_t lane;        /* -1: every lane; otherwise the one lane it carries */
    int16_t caustic;     /* 1: a caustic record, left out by connected hit points */
    float power[];       /* per lane, split weights included (0 but for `lane` if single) */
} PhotonRecord;

/* The records one chunk of photons stored, as one worker traced them. */
typedef struct GatherChunk {
    int count, capacity;
    float *positions;
    unsigned char *records;   /* record_bytes each */
    bool failed;         /* out of memory while tracing (reported after the pass) */
} GatherChunk;

/* A pixel's sums over the batches of a pass: the flux of its hit points, their photon count M,
 * and how many hit points it has. */
typedef struct PassSum {
    double phi[3];
    int64_t m;
    int points;
} PassSum;

typedef struct PpmGather {
    Ppm *ppm;
    int workers;
    GatherChunk *chunks;         /* the pass's, ppm->chunk_count */
    int batch_first;             /* the first chunk of the batch in flight */
    PassSum *pass_sums;          /* per pixel: the pass's sums over its batches */
    PlookSpan *spans;            /* a batch's chunks, for the lookup */
    int photon_count;            /* the batch's records */
    PhotonLookup *lookup;        /* the batch's photon positions, by global photon index */
    PhotonLookup *first_lookup;  /* the first batch's (PPM_BATCH_CHUNKS chunks), which set
                                    initial radii, in passes that have new pixels */
    int *first_counts;           /* per pixel, from K's choice (choose_radius_photons) to the
                                    end of that batch's gather: the first lookup's photons
                                    within r0 (-1: not counted); NULL otherwise */
    PlookScratch **scratch;      /* one per worker */
} PpmGather;

static size_t record_bytes(int lanes)
{
    return sizeof(PhotonRecord) + sizeof(float) * (size_t)lanes;
}

size_t ppm_gather_bytes_per_photon(int lanes, PlookKind kind)
{
    return plook_bytes_per_point(kind, record_bytes(lanes));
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

/* The octahedral map's unfolding at scale `one` (1, or 32767 for the encoded integers): the
 * direction (x, y, z) before normalizing, from the encoded (x, y); the lower half folded back. */
static inline Vec3 octahedral_unfold(float x, float y, float one)
{
    Vec3 d = v3(x, y, one - fabsf(x) - fabsf(y));
    if (d.z < 0.0f) {
        d.x = (one - fabsf(y)) * (x >= 0.0f ? 1.0f : -1.0f);
        d.y = (one - fabsf(x)) * (y >= 0.0f ? 1.0f : -1.0f);
    }
    return d;
}

static Vec3 decode_direction(const int16_t in[2])
{
    return v3_normalize(
        octahedral_unfold((float)in[0] / 32767.0f, (float)in[1] / 32767.0f, 1.0f));
}

/* Whether the encoded direction `in` points to n's side: v3_dot(decode_direction(in), n) > 0,
 * the same answer, decided without the divisions and the square root where the sign is clear.
 * The encoded integers are the decoded direction times 32767 (folded the same way; at the fold
 * both forms agree) to within 1e-6 a component, with an L1 norm of 32767, and normalizing only
 * scales the dot by at least 1: where this dot is beyond 1e-3 of its largest magnitude, the
 * decoded one has its sign, far outside its own rounding. The rest (about 0.1 % of the
 * records, and any NaN) take the decoded test itself. */
static bool arrives_on_side(const int16_t in[2], Vec3 n)
{
    Vec3 d = octahedral_unfold((float)in[0], (float)in[1], 32767.0f);   /* exact: integers */
    float dot = d.x * n.x + d.y * n.y + d.z * n.z;
    float clear = 32767.0f * 1e-3f * (fabsf(n.x) + fabsf(n.y) + fabsf(n.z));
    if (dot > clear) {
        return true;
    }
    if (dot < -clear) {
        return false;
    }
    return v3_dot(decode_direction(in), n) > 0.0f;
}

/* ---- storing the records --------------------------------------------------------------------- */

static bool chunk_reserve(GatherChunk *c, int lanes)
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
static void chunk_hand_over(GatherChunk *from, GatherChunk *to)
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

bool ppm_gather_store(GatherChunk *c, int lanes, const Hit *hit, Vec3 dir, int lane,
                      const Spec *power, bool caustic)
{
    if (c->failed || !chunk_reserve(c, lanes)) {
        return false;
    }
    int k = c->count++;
    c->positions[3 * k + 0] = hit->p.x;
    c->positions[3 * k + 1] = hit->p.y;
    c->positions[3 * k + 2] = hit->p.z;
    PhotonRecord *rec = (PhotonRecord *)(void *)(c->records + record_bytes(lanes) * (size_t)k);
    encode_direction(v3_neg(dir), rec->wi);
    rec->lane = (int16_t)lane;
    rec->caustic = caustic;
    if (lane < 0) {
        for (int i = 0; i < lanes; i++) {
            rec->power[i] = power->v[i];
        }
    } else {
        for (int i = 0; i < lanes; i++) {
            rec->power[i] = i == lane ? power->v[0] : 0.0f;
        }
    }
    return true;
}

/* The chunks of the batch in flight, traced and stored. Each is worked on as a local copy,
 * written back at the end, and the worker's counters are kept on its stack: neighbouring
 * workers' chunks and counters share cache lines (written there per record, they would make
 * two threads slower than one). */
static void store_chunks(void *ctx, int begin, int end, int worker)
{
    PpmGather *g = ctx;
    PathCounters counters = {0};
    for (int c = g->batch_first + begin; c < g->batch_first + end; c++) {
        GatherChunk local = g->chunks[c];
        local.count = 0;
        PhotonSink sink = {&local, NULL, local.failed, NULL};
        ppm_trace_chunk(g->ppm, c, &sink, &counters);
        g->chunks[c] = local;
    }
    integ_counters_add(&g->ppm->counters[worker], &counters);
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
 * photon lookup, in chunk order (deterministic for any thread count), into g->spans; and, in
 * the pass's first batch when there are new pixels, the first PPM_BATCH_CHUNKS chunks'
 * positions indexed by the first lookup. */
static bool batch_spans(PpmGather *g, int first_chunk, int chunks)
{
    const Ppm *ppm = g->ppm;
    int64_t total = 0;
    for (int c = first_chunk; c < first_chunk + chunks; c++) {
        if (g->chunks[c].failed) {
            return diag_runtime(ppm->diag, NULL, "out of memory storing photons");
        }
        const GatherChunk *chunk = &g->chunks[c];
        g->spans[c - first_chunk] = (PlookSpan){chunk->positions, chunk->records, chunk->count};
        total += chunk->count;
    }
    if (total > INT32_MAX / 2) {
        return diag_runtime(ppm->diag, NULL, "more than 2^30 photon records in a batch");
    }
    g->photon_count = (int)total;
    if (first_chunk == 0 && new_pixels(ppm)) {
        /* The pass's first PPM_BATCH_CHUNKS chunks (photon batches hold at least as many). */
        PlookSpan first[PPM_BATCH_CHUNKS];
        int n = chunks < PPM_BATCH_CHUNKS ? chunks : PPM_BATCH_CHUNKS;
        for (int c = 0; c < n; c++) {
            first[c] = (PlookSpan){g->chunks[c].positions, NULL, g->chunks[c].count};
        }
        /* Its answers are only counted and ranked (count_rows, initial_radius), so its slot
         * order, and with it the cell size, changes no result: cells as the gather's, of
         * PPM_CELL_RADII largest radii (r0), for a query visits few of them. */
        float cell = (float)(PPM_CELL_RADII * ppm->r0);
        if (!plook_build_spans(g->first_lookup, ppm->job->pool, first, n, 0, cell, ppm->diag)) {
            return false;
        }
    }
    return true;
}

/* ---- the initial radius ---------------------------------------------------------------------- */

/* A pixel's radius, set at its first hit point: the distance to the K-th nearest photon of the
 * pass's first batch (K = ppm->radius_photons, chosen by choose_radius_photons), at most the
 * footprint radius r0 and at least r0 / 1000; r0 itself when K is 0. Where photons crowd (a
 * caustic's focus) the gather starts small, so its blur is small; elsewhere it starts at r0.
 * The K-th photon lies on the radius and is not counted (strictly within), so this pass's
 * estimate is the (K - 1) / area one, unbiased for a uniform density. */
static bool initial_radius(const PpmGather *g, int pixel, const HitPoint *hp, PixelStat *stat,
                           PlookScratch *scratch)
{
    const Ppm *ppm = g->ppm;
    double distance = INFINITY;
    float q[3] = {hp->p.x, hp->p.y, hp->p.z};
    /* Fewer than K photons of the first lookup within r0 (counted by count_rows, the same
     * query): the K-th nearest lies at r0 or beyond, as plook_kth_distance would find. With
     * K twice the median count (the default) that is most pixels. */
    bool too_few = g->first_counts && g->first_counts[pixel] >= 0 &&
                   g->first_counts[pixel] < ppm->radius_photons;
    if (ppm->radius_photons > 0 && !too_few &&
        !plook_kth_distance(g->first_lookup, q, ppm->radius_photons, (float)ppm->r0, scratch,
                            &distance)) {
        return false;
    }
    stat->gather.radius = ppm_radius_from_kth(ppm, distance);
    return true;
}

/* Photons within r0 of each new hit point (one whose pixel has no radius yet; -1 elsewhere). */
static void count_rows(void *ctx, int begin, int end, int worker)
{
    PpmGather *g = ctx;
    Ppm *ppm = g->ppm;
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
            int found = plook_within(g->first_lookup, q, (float)ppm->r0, g->scratch[worker],
                                     &found_index);
            if (found < 0) {
                ppm->failed = true;
                continue;
            }
            ppm->crowd[pixel] = found;
        }
    }
}

/* K for initial_radius, fixed at the first pass with hit points: radius_adapt times the median
 * count of photons within r0 over that pass's hit points, within [PPM_MIN_RADIUS_PHOTONS,
 * PPM_MAX_RADIUS_PHOTONS] (ppm_choose_k), counting the photons of the pass's first batch
 * (PPM_BATCH_CHUNKS chunks) as every initial radius does. So a pixel's first gather holds at
 * most radius_adapt times the typical pixel's photons: where photons crowd well above the
 * image's typical density the radius starts below r0, whatever the photon count per pass; and
 * no gather starts with more than 256 photons. */
static bool choose_radius_photons(PpmGather *g)
{
    Ppm *ppm = g->ppm;
    size_t pixels = (size_t)ppm->width * (size_t)ppm->height;
    ppm->crowd = malloc(sizeof(int) * pixels);
    if (!ppm->crowd) {
        return diag_runtime(ppm->diag, NULL, "out of memory choosing the initial radius");
    }
    par_for(ppm->job->pool, ppm->height, PPM_ROWS_PER_CHUNK, count_rows, g);
    bool ok = !ppm->failed;
    if (ok && !par_cancelled(ppm->job->pool)) {   /* cancelled: counts are missing */
        /* Kept per pixel for initial_radius (ppm_choose_k reorders ppm->crowd); without the
         * memory for them every initial radius takes its search. */
        g->first_counts = malloc(sizeof(int) * pixels);
        if (g->first_counts) {
            memcpy(g->first_counts, ppm->crowd, sizeof(int) * pixels);
        }
        ppm_choose_k(ppm, pixels);
    }
    free(ppm->crowd);
    ppm->crowd = NULL;
    return ok ? true : diag_runtime(ppm->diag, NULL, "out of memory choosing the initial radius");
}

/* ---- the gather ------------------------------------------------------------------------------ */

/* The photons within `radius` of one hit point: their flux toward the eye, as XYZ, added to
 * phi, and how many arrive on the eye's side (M) added to *m. resp[i] is the hit point's
 * response for pass lane i (only resp[hp->lane] is read for a single-lane hit point). False
 * when out of memory. */
static bool gather_point(const PpmGather *g, const HitPoint *hp, const float *resp,
                         double radius, PlookScratch *scratch, PathCounters *counters,
                         double phi[3], int *m)
{
    const Wavelengths *wl = &g->ppm->wl;
    float q[3] = {hp->p.x, hp->p.y, hp->p.z};
    const int *found_index;
    int found = plook_within(g->lookup, q, (float)radius, scratch, &found_index);
    if (found < 0) {
        return false;
    }
    counters->lookup_records += (uint64_t)found;
    /* Summed in the lookup's order, a function of the photons and the query only: the same
     * rounding for any thread count. */
    for (int k = 0; k < found; k++) {
        const PhotonRecord *rec = plook_payload(g->lookup, found_index[k]);
        /* A photon counts where the Lambertian f is non-zero: arriving on the eye's side of
         * the surface. */
        if (!arrives_on_side(rec->wi, hp->n) || (rec->caustic && hp->connected)) {
            continue;   /* a caustic photon of a surface seen directly: the camera's splat */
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

/* The gather visits the hit points tile by tile: neighbouring pixels' hit points mostly search
 * the same cells, so a tile's queries read the same few buckets while they are in cache (image
 * rows would cycle through a whole row's cells, more than the cache holds). A pixel's sums
 * do not depend on the order of the pixels. */
#define PPM_GATHER_TILE 16

static int tile_columns(const Ppm *ppm)
{
    return (ppm->width + PPM_GATHER_TILE - 1) / PPM_GATHER_TILE;
}

/* The first of a row's further hit points whose pixel is at or after `pixel` (they are in
 * pixel order). */
static int lane_hits_from(const LaneHits *row, int pixel)
{
    int lo = 0;
    int hi = row->count;
    while (lo < hi) {
        int mid = lo + (hi - lo) / 2;
        if (row->pixel[mid] < pixel) {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    return lo;
}

/* One pixel's gather of the batch into its pass sums: its hit point, then its split path's
 * further hit points (from row->hp[*next] on, in lane order). */
static void gather_pixel(PpmGather *g, int pixel, const LaneHits *row, int *next,
                         PlookScratch *scratch, PathCounters *counters)
{
    Ppm *ppm = g->ppm;
    const HitPoint *hp = &ppm->hits[pixel];
    PixelStat *stat = &ppm->stats[pixel];
    if (!hp->valid) {
        return;
    }
    bool global = ppm->job->options->radius_schedule == RADIUS_GLOBAL;
    if (!global && stat->gather.radius == 0.0 && !initial_radius(g, pixel, hp, stat, scratch)) {
        ppm->failed = true;   /* out of memory; reported after the pass */
        return;
    }
    double radius = global ? ppm->pass_radius : stat->gather.radius;
    PassSum *sum = &g->pass_sums[pixel];
    int m = 0;
    const float *resp = ppm->hp_response + (size_t)pixel * (size_t)ppm->lanes;
    bool ok = gather_point(g, hp, resp, radius, scratch, counters, sum->phi, &m);
    /* A split path's other lanes, in lane order: the pixel's M is the mean over its hit
     * points (each sees the same photon density), its flux their sum. */
    int points = 1;
    float one[SPEC_MAX_LANES];
    for (; ok && *next < row->count && row->pixel[*next] == pixel; (*next)++) {
        const HitPoint *extra = &row->hp[*next];
        one[extra->lane] = row->response[*next];
        ok = gather_point(g, extra, one, radius, scratch, counters, sum->phi, &m);
        points++;
    }
    if (!ok) {
        ppm->failed = true;   /* out of memory; reported after the pass */
        return;
    }
    sum->m += m;
    sum->points = points;
}

static void gather_tiles(void *ctx, int begin, int end, int worker)
{
    PpmGather *g = ctx;
    Ppm *ppm = g->ppm;
    PlookScratch *scratch = g->scratch[worker];
    PathCounters counters = {0};
    int columns = tile_columns(ppm);
    for (int t = begin; t < end; t++) {
        int x0 = (t % columns) * PPM_GATHER_TILE;
        int y0 = (t / columns) * PPM_GATHER_TILE;
        int x1 = x0 + PPM_GATHER_TILE < ppm->width ? x0 + PPM_GATHER_TILE : ppm->width;
        int y1 = y0 + PPM_GATHER_TILE < ppm->height ? y0 + PPM_GATHER_TILE : ppm->height;
        for (int y = y0; y < y1; y++) {
            const LaneHits *row = &ppm->lane_hits[y];
            int next = lane_hits_from(row, y * ppm->width + x0);
            for (int x = x0; x < x1; x++) {
                gather_pixel(g, y * ppm->width + x, row, &next, scratch, &counters);
            }
        }
    }
    integ_counters_add(&ppm->counters[worker], &counters);
}

/* Before a pass's first batch: its rows' sums zeroed (on the pool, as it first touches them). */
static void clear_rows(void *ctx, int begin, int end, int worker)
{
    (void)worker;
    const PpmGather *g = ctx;
    size_t width = (size_t)g->ppm->width;
    size_t rows = (size_t)(end - begin);
    memset(g->pass_sums + (size_t)begin * width, 0, sizeof(PassSum) * width * rows);
}

/* After a pass's last batch: each pixel's sums into its statistics. */
static void finish_rows(void *ctx, int begin, int end, int worker)
{
    (void)worker;
    const PpmGather *g = ctx;
    const Ppm *ppm = g->ppm;
    bool global = ppm->job->options->radius_schedule == RADIUS_GLOBAL;
    for (int pixel = begin * ppm->width; pixel < end * ppm->width; pixel++) {
        const PassSum *sum = &g->pass_sums[pixel];
        if (!ppm->hits[pixel].valid || sum->points == 0) {
            continue;
        }
        PixelStat *stat = &ppm->stats[pixel];
        double radius = global ? ppm->pass_radius : stat->gather.radius;
        ppm_update_pixel(ppm, stat, sum->phi, (double)sum->m / sum->points, radius);
    }
}

/* ---- the pass -------------------------------------------------------------------------------- */

/* The chunks per batch: as many as PPM_RECORDS_PER_PHOTON records a photon would fit in
 * PPM_PHOTON_INDEX_BYTES with the grid's copies, or PPM_BATCH_PHOTONS_PER_PIXEL photons a
 * pixel if more, and at least the first batch that sets initial radii. A function of the
 * options alone, and the same for either lookup kind (a
 * batch's sums round the same way, so the images are bit-identical): the flann kind's trees
 * come on top of that bound (plook_bytes counts them in the peak). */
static int photon_batch_chunks(const Ppm *ppm)
{
    double chunk = PPM_PHOTON_CHUNK * PPM_RECORDS_PER_PHOTON *
                   (double)plook_bytes_per_point(PLOOK_GRID, record_bytes(ppm->lanes));
    double chunks = floor(PPM_PHOTON_INDEX_BYTES / chunk);
    double pixels = (double)ppm->width * (double)ppm->height;
    chunks = fmax(chunks, ceil(PPM_BATCH_PHOTONS_PER_PIXEL * pixels / PPM_PHOTON_CHUNK));
    return chunks > PPM_BATCH_CHUNKS ? (int)fmin(chunks, INT32_MAX) : PPM_BATCH_CHUNKS;
}

/* The largest gather radius of the pass so far: the global radius, or the largest pixel
 * radius (radii only shrink; a new pixel's is at most r0). */
static double largest_radius(const Ppm *ppm)
{
    if (ppm->job->options->radius_schedule == RADIUS_GLOBAL) {
        return ppm->pass_radius;
    }
    double largest = 0.0;
    for (int i = 0; i < ppm->width * ppm->height; i++) {
        if (ppm->hits[i].valid) {
            double r = ppm->stats[i].gather.radius;
            r = r > 0.0 ? r : ppm->r0;
            largest = r > largest ? r : largest;
        }
    }
    return largest;
}

bool ppm_gather_pass(PpmGather *g, size_t *bytes_out)
{
    Ppm *ppm = g->ppm;
    const RenderJob *job = ppm->job;
    par_for(job->pool, ppm->height, PPM_ROWS_PER_CHUNK, clear_rows, g);
    int batch = photon_batch_chunks(ppm);
    double lookup = 0.0;
    double largest = 0.0;
    size_t bytes = 0;
    for (int first = 0; first < ppm->chunk_count; first += batch) {
        g->batch_first = first;
        int count = ppm->chunk_count - first < batch ? ppm->chunk_count - first : batch;
        par_for(job->pool, count, 1, store_chunks, g);
        if (par_cancelled(job->pool)) {
            return false;   /* chunks were skipped: the pass loop restores the last whole pass */
        }
        if (!batch_spans(g, first, count)) {
            ppm->failed = true;
            return false;
        }
        ppm->counters[0].photons_stored += (uint64_t)g->photon_count;
        double t0 = ppm_now_seconds();
        /* Cells as large as this pass's largest gather. Radii change within a pass only in its
         * first batch (new pixels get theirs), so it is found before the first two batches. */
        if (first <= batch) {
            largest = largest_radius(ppm);
        }
        float max_radius = (float)(PPM_CELL_RADII * largest);
        bool built = plook_build_spans(g->lookup, job->pool, g->spans, count,
                                       record_bytes(ppm->lanes), max_radius, ppm->diag);
        /* The lookup holds its copies: the chunks' buffers go to the chunks traced next, the
         * next batch's or, after the last batch, the next pass's first. */
        for (int c = first; c < first + count; c++) {
            int next = c + batch < ppm->chunk_count ? c + batch : c - first;
            chunk_hand_over(&g->chunks[c], &g->chunks[next]);
        }
        if (!built) {
            ppm->failed = true;
            return false;
        }
        if (par_cancelled(job->pool)) {
            return false;   /* the index may be incomplete */
        }
        if (first == 0 && ppm->radius_adapt > 0.0 && ppm->radius_photons == 0 &&
            !choose_radius_photons(g)) {
            ppm->failed = true;
            return false;
        }
        int tiles = tile_columns(ppm) * ((ppm->height + PPM_GATHER_TILE - 1) / PPM_GATHER_TILE);
        par_for(job->pool, tiles, 1, gather_tiles, g);
        free(g->first_counts);   /* the initial radii of this pass are set */
        g->first_counts = NULL;
        lookup += ppm_now_seconds() - t0;
        if (ppm->failed) {
            diag_runtime(ppm->diag, NULL, "out of memory in the photon gather");
            return false;
        }
        size_t batch_bytes = plook_bytes(g->lookup);
        bytes = batch_bytes > bytes ? batch_bytes : bytes;
        /* The lookup's buffers are kept for the next batch: with the chunks' they hold what
         * this batch's build held. */
    }
    double t1 = ppm_now_seconds();
    par_for(job->pool, ppm->height, PPM_ROWS_PER_CHUNK, finish_rows, g);
    ppm->lookup_seconds += lookup + (ppm_now_seconds() - t1);
    ppm->photons_emitted += (uint64_t)job->options->photons;
    *bytes_out = bytes;
    return true;
}

/* ---- lifetime -------------------------------------------------------------------------------- */

PpmGather *ppm_gather_create(Ppm *ppm, Diag *diag)
{
    int workers = par_thread_count(ppm->job->pool);
    size_t pixels = (size_t)ppm->width * (size_t)ppm->height;
    PpmGather *g = calloc(1, sizeof(PpmGather));
    if (g) {
        g->ppm = ppm;
        g->workers = workers;
        g->chunks = calloc((size_t)ppm->chunk_count, sizeof(GatherChunk));
        g->pass_sums = calloc(pixels, sizeof(PassSum));
        g->spans = calloc((size_t)ppm->chunk_count + 1, sizeof(PlookSpan));
        g->scratch = calloc((size_t)workers, sizeof(PlookScratch *));
    }
    if (!g || !g->chunks || !g->pass_sums || !g->spans || !g->scratch) {
        ppm_gather_destroy(g);
        diag_runtime(diag, NULL, "out of memory for photon mapping at %dx%d", ppm->width,
                     ppm->height);
        return NULL;
    }
    g->lookup = plook_create(diag);
    g->first_lookup = g->lookup ? plook_create(diag) : NULL;
    bool have_scratch = g->first_lookup != NULL;
    if (have_scratch) {
        PlookKind kind = ppm_lookup_kind(ppm->job->options);
        plook_set_kind(g->lookup, kind);
        plook_set_kind(g->first_lookup, kind);
    }
    for (int w = 0; w < workers && have_scratch; w++) {
        g->scratch[w] = plook_scratch_create(diag);
        have_scratch = g->scratch[w] != NULL;
    }
    if (!have_scratch) {
        ppm_gather_destroy(g);
        return NULL;
    }
    return g;
}

void ppm_gather_destroy(PpmGather *g)
{
    if (!g) {
        return;
    }
    for (int c = 0; c < g->ppm->chunk_count && g->chunks; c++) {
        free(g->chunks[c].positions);
        free(g->chunks[c].records);
    }
    free(g->chunks);
    for (int w = 0; w < g->workers && g->scratch; w++) {
        plook_scratch_destroy(g->scratch[w]);
    }
    free(g->scratch);
    free(g->pass_sums);
    free(g->spans);
    plook_destroy(g->lookup);
    plook_destroy(g->first_lookup);
    free(g->first_counts);
    free(g);
}
