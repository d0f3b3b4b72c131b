#include "photon_lookup.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <flann/flann.h>

#include "diag.h"
#include "order_stat.h"
#include "parallel.h"

/* FLANN is asked for points within radius * (1 + PLOOK_SLACK); the exact test follows. */
#define PLOOK_SLACK 1e-4f
#define PLOOK_FIRST_CAPACITY 256
/* A grid query visiting more cells than this scans every point instead. */
#define PLOOK_MAX_CELLS 343
/* The grid's float pre-test (search_grid): squared distances within this relative margin of
 * the squared radius go to the exact test, and it runs only for squared radii in this range. */
#define PLOOK_FLOAT_MARGIN 1e-6f
#define PLOOK_FLOAT_MIN_R2 0x1p-100f
#define PLOOK_FLOAT_MAX_R2 0x1p100f
/* What FLANN's single kd-tree allocates per point, with a margin of about two: its pointer per
 * point (8 bytes), the reordered copy of the point (12), the index permutation (4) and the nodes
 * (about 8 at leaves of 20). See build_trees. */
#define PLOOK_FLANN_BYTES_PER_POINT 32

/* One consecutive slice [first, first + count) of the points, with its own tree. */
typedef struct PlookPart {
    flann_index_t flann;   /* NULL when the slice is empty (or its build failed) */
    int first;
    int count;
    bool failed;           /* set by the building worker only */
} PlookPart;

/* The radius index: a hash grid of cubic cells of side `cell`. A point's cell (ix, iy, iz) is
 * floor((p - origin) / cell) per axis; cells hash into `bucket_count` (a power of two) buckets.
 * The points are stored again in bucket order (counting sort, stable): bucket b's points are
 * the slots start[b] .. start[b + 1), ascending in global index, with their positions and
 * payloads at those slots, so a query reads each bucket as one run. Distinct cells
 * may share a bucket: that only adds candidates, which the exact test drops. */
typedef struct PlookGrid {
    float origin[3];
    float cell;
    uint32_t bucket_count;
    int *start;            /* bucket_count + 1 */
    float *points;         /* 3 per slot */
    unsigned char *payload; /* payload_bytes per slot */
    size_t capacity;       /* buckets start[] holds room for */
    int slot_capacity;
    size_t payload_capacity;   /* bytes */
    int *bucket_of;        /* build scratch: each point's bucket until the scatter */
    int bucket_of_capacity;
} PlookGrid;

struct PhotonLookup {
    struct FLANNParameters params;
    PlookGrid grid;
    bool have_grid;         /* radius queries use the grid (else the trees) */
    bool have_trees;        /* FLANN trees were built (kNN queries need them) */
    float *points;          /* 3 floats per point, in global index order */
    unsigned char *payload; /* payload_bytes per point, in global index order */
    size_t payload_bytes;
    int capacity;           /* points the buffer holds */
    size_t payload_capacity;   /* bytes the payload buffer holds */
    int count;              /* points in the current set (0 until built) */
    int filled;             /* points written since plook_fill, awaiting plook_build */
    PlookPart *parts;
    int part_count;
    int part_capacity;
};

/* FLANN's C API copies max_nn entries per call whatever it finds, so its buffer is sized for
 * one part's answer (as small as the data allows), apart from the merged result. */
struct PlookScratch {
    int *raw;              /* FLANN's answer for one part (part-local indices) */
    float *dists;          /* its squared distances */
    int raw_capacity;      /* entries in raw and dists */
    int *result;           /* the merged result: global indices, ascending */
    int result_capacity;
    double *distances;     /* plook_kth_distance: every part's k nearest, exact distances */
    int distance_capacity;
};

static struct FLANNParameters lookup_params(void)
{
    struct FLANNParameters p = DEFAULT_FLANN_PARAMETERS;
    p.algorithm = FLANN_INDEX_KDTREE_SINGLE;   /* exact, for low dimensions */
    /* Leaves of 20: for 3-D points, builds and queries are faster and the index smaller than
     * with 10 (docs/measurements.md, FLANN leaf size). */
    p.leaf_max_size = 20;
    p.cores = 1;                               /* 0 would start OpenMP on every query */
    p.sorted = 0;
    p.eps = 0.0f;
    p.max_neighbors = -1;
    p.log_level = FLANN_LOG_NONE;
    p.random_seed = 0;
    return p;
}

PhotonLookup *plook_create(Diag *diag)
{
    PhotonLookup *lookup = calloc(1, sizeof(*lookup));
    if (!lookup) {
        diag_runtime(diag, NULL, "out of memory (photon lookup)");
        return NULL;
    }
    lookup->params = lookup_params();
    return lookup;
}

static void destroy_trees(PhotonLookup *lookup)
{
    lookup->have_grid = false;
    lookup->have_trees = false;
    for (int p = 0; p < lookup->part_count; p++) {
        if (lookup->parts[p].flann) {
            struct FLANNParameters params = lookup->params;
            flann_free_index_float(lookup->parts[p].flann, &params);
        }
    }
    lookup->part_count = 0;
    lookup->count = 0;
}

void plook_destroy(PhotonLookup *lookup)
{
    if (!lookup) {
        return;
    }
    destroy_trees(lookup);
    free(lookup->parts);
    free(lookup->points);
    free(lookup->payload);
    free(lookup->grid.start);
    free(lookup->grid.points);
    free(lookup->grid.payload);
    free(lookup->grid.bucket_of);
    free(lookup);
}

float *plook_fill(PhotonLookup *lookup, int count, size_t payload_bytes, void **payload,
                  Diag *diag)
{
    ASSERT(count >= 0);
    destroy_trees(lookup);
    lookup->filled = 0;
    if (count > lookup->capacity || !lookup->points) {
        free(lookup->points);
        lookup->points = NULL;
        lookup->capacity = 0;
        if ((size_t)count + 1 > SIZE_MAX / (3 * sizeof(float))) {
            diag_runtime(diag, NULL, "too many points for the photon lookup (%d)", count);
            return NULL;
        }
        /* One spare point, so a count of 0 still has a buffer. */
        lookup->points = malloc(sizeof(float) * 3 * ((size_t)count + 1));
        if (!lookup->points) {
            diag_runtime(diag, NULL, "out of memory (%d photon records)", count);
            return NULL;
        }
        lookup->capacity = count;
    }
    size_t bytes = payload_bytes * ((size_t)count + 1);
    if (payload_bytes > 0 && bytes / payload_bytes != (size_t)count + 1) {
        diag_runtime(diag, NULL, "too many points for the photon lookup (%d)", count);
        return NULL;
    }
    if (bytes > lookup->payload_capacity || !lookup->payload) {
        free(lookup->payload);
        lookup->payload = malloc(bytes + 1);
        lookup->payload_capacity = lookup->payload ? bytes : 0;
        if (!lookup->payload) {
            diag_runtime(diag, NULL, "out of memory (%d photon records)", count);
            return NULL;
        }
    }
    lookup->payload_bytes = payload_bytes;
    if (payload) {
        *payload = lookup->payload;
    }
    lookup->filled = count;
    return lookup->points;
}

static void build_parts(void *ctx, int begin, int end, int worker)
{
    (void)worker;
    PhotonLookup *lookup = ctx;
    for (int p = begin; p < end; p++) {
        PlookPart *part = &lookup->parts[p];
        if (part->count == 0) {
            continue;
        }
        struct FLANNParameters params = lookup->params;
        float speedup = 0.0f;
        part->flann = flann_build_index_float(lookup->points + 3 * (size_t)part->first,
                                              part->count, 3, &speedup, &params);
        part->failed = part->flann == NULL;
    }
}

static bool build_trees(PhotonLookup *lookup, ParPool *pool, Diag *diag)
{
    destroy_trees(lookup);
    int count = lookup->filled;
    int parts = pool ? par_thread_count(pool) : 1;
    if (parts > lookup->part_capacity) {
        PlookPart *grown = realloc(lookup->parts, sizeof(PlookPart) * (size_t)parts);
        if (!grown) {
            return diag_runtime(diag, NULL, "out of memory (photon lookup parts)");
        }
        lookup->parts = grown;
        lookup->part_capacity = parts;
    }
    /* Consecutive slices of (nearly) equal size: part p holds [count p / parts, count (p+1) /
     * parts). Results are merged in part order, which is global index order. */
    for (int p = 0; p < parts; p++) {
        int first = (int)((int64_t)count * p / parts);
        int next = (int)((int64_t)count * (p + 1) / parts);
        lookup->parts[p] = (PlookPart){NULL, first, next - first, false};
    }
    lookup->part_count = parts;
    /* FLANN's C API catches only std::runtime_error: a std::bad_alloc while building would
     * escape into C and abort the process. So the trees' memory is asked for first, as one
     * block that is released at once; when that fails, the build is an error instead. */
    void *probe = malloc((size_t)count * PLOOK_FLANN_BYTES_PER_POINT + 1);
    if (!probe) {
        return diag_runtime(diag, NULL, "out of memory (photon lookup over %d records)", count);
    }
    free(probe);
    if (pool) {
        par_for(pool, parts, 1, build_parts, lookup);
    } else {
        build_parts(lookup, 0, parts, 0);
    }
    for (int p = 0; p < parts; p++) {
        if (lookup->parts[p].failed) {
            int part_count = lookup->parts[p].count;
            destroy_trees(lookup);
            return diag_runtime(diag, NULL, "FLANN could not build a kd-tree over %d points",
                                part_count);
        }
    }
    lookup->count = count;
    lookup->have_trees = true;
    return true;
}

/* The bucket of cell (ix, iy, iz): a multiplicative hash of the three coordinates. */
static uint32_t grid_bucket(const PlookGrid *grid, int64_t ix, int64_t iy, int64_t iz)
{
    uint64_t h = (uint64_t)(ix >> 2) * 0x9E3779B97F4A7C15u;
    h ^= (uint64_t)(iy >> 2) * 0xC2B2AE3D27D4EB4Fu;
    h ^= (uint64_t)(iz >> 2) * 0x165667B19E3779F9u;
    h ^= h >> 29;
    h = (h << 6) | (uint64_t)((ix & 3) | (iy & 3) << 2 | (iz & 3) << 4);
    return (uint32_t)h & (grid->bucket_count - 1u);
}

/* The cell coordinate of x along one axis (clamped far outside the points, where any cell is
 * as good as another: such a query finds nothing nearby anyway). */
static int64_t grid_coord(const PlookGrid *grid, float x, int axis)
{
    double c = floor(((double)x - (double)grid->origin[axis]) / (double)grid->cell);
    return (int64_t)fmax(fmin(c, 4e15), -4e15);
}

static uint32_t point_bucket(const PlookGrid *grid, const float *p)
{
    return grid_bucket(grid, grid_coord(grid, p[0], 0), grid_coord(grid, p[1], 1),
                       grid_coord(grid, p[2], 2));
}

static bool reserve_grid(PlookGrid *grid, uint32_t buckets, int count, size_t payload_bytes)
{
    if ((size_t)buckets + 1 > grid->capacity) {
        free(grid->start);
        grid->start = malloc(sizeof(int) * ((size_t)buckets + 1));
        grid->capacity = grid->start ? (size_t)buckets + 1 : 0;
    }
    if (count > grid->slot_capacity || !grid->points) {
        free(grid->points);
        grid->points = malloc(sizeof(float) * 3 * ((size_t)count + 1));   /* + 1: never 0 */
        grid->slot_capacity = grid->points ? count : 0;
    }
    size_t bytes = payload_bytes * (size_t)count;
    if (bytes > grid->payload_capacity || !grid->payload) {
        free(grid->payload);
        grid->payload = malloc(bytes + 1);
        grid->payload_capacity = grid->payload ? bytes : 0;
    }
    if (count > grid->bucket_of_capacity || !grid->bucket_of) {
        free(grid->bucket_of);
        grid->bucket_of = malloc(sizeof(int) * ((size_t)count + 1));
        grid->bucket_of_capacity = grid->bucket_of ? count : 0;
    }
    return grid->start && grid->slot_capacity >= count && grid->payload &&
           grid->bucket_of_capacity >= count;
}

/* The parallel parts of build_grid: the points' bounds and buckets span by span (plook_build
 * cuts the filled buffers into spans of PLOOK_SEGMENT points, whatever the thread count), then
 * the counts and the scatter per range of buckets (one range per thread). */
#define PLOOK_SEGMENT 16384

typedef struct GridJob {
    PhotonLookup *lookup;
    const PlookSpan *spans;
    int span_count;
    int *first;            /* per span: the global index of its first point */
    float (*lo)[3];        /* per span */
    float (*hi)[3];
    int *bucket_of;        /* per point */
    int ranges;            /* range_counts, range_scatter: bucket ranges in all */
} GridJob;

static void span_bounds(void *ctx, int begin, int end, int worker)
{
    (void)worker;
    GridJob *job = ctx;
    for (int sp = begin; sp < end; sp++) {
        float lo[3] = {FLT_MAX, FLT_MAX, FLT_MAX};
        float hi[3] = {-FLT_MAX, -FLT_MAX, -FLT_MAX};
        const float *points = job->spans[sp].points;
        for (int j = 0; j < job->spans[sp].count; j++) {
            for (int k = 0; k < 3; k++) {
                lo[k] = fminf(lo[k], points[3 * (size_t)j + (size_t)k]);
                hi[k] = fmaxf(hi[k], points[3 * (size_t)j + (size_t)k]);
            }
        }
        memcpy(job->lo[sp], lo, sizeof(lo));
        memcpy(job->hi[sp], hi, sizeof(hi));
    }
}

static void span_buckets(void *ctx, int begin, int end, int worker)
{
    (void)worker;
    GridJob *job = ctx;
    const PlookGrid *grid = &job->lookup->grid;
    for (int sp = begin; sp < end; sp++) {
        int *out = job->bucket_of + job->first[sp];
        for (int j = 0; j < job->spans[sp].count; j++) {
            out[j] = (int)point_bucket(grid, job->spans[sp].points + 3 * (size_t)j);
        }
    }
}

/* Range r of `ranges` of the grid's buckets: [B r / ranges, B (r + 1) / ranges). */
static void bucket_range(const PlookGrid *grid, int r, int ranges, uint32_t *lo, uint32_t *hi)
{
    *lo = (uint32_t)((uint64_t)grid->bucket_count * (uint64_t)r / (uint64_t)ranges);
    *hi = (uint32_t)((uint64_t)grid->bucket_count * (uint64_t)(r + 1) / (uint64_t)ranges);
}

/* Range r's share of the counting sort: with `scatter` false, the points per bucket into
 * start[b + 1]; with it, the points in index order to their slots (start[b] as the cursor). */
static void sort_range(GridJob *job, int r, bool scatter)
{
    PhotonLookup *lookup = job->lookup;
    PlookGrid *grid = &lookup->grid;
    size_t pb = lookup->payload_bytes;
    uint32_t lo;
    uint32_t hi;
    bucket_range(grid, r, job->ranges, &lo, &hi);
    for (int sp = 0; sp < job->span_count; sp++) {
        const PlookSpan *span = &job->spans[sp];
        const int *bucket_of = job->bucket_of + job->first[sp];
        for (int j = 0; j < span->count; j++) {
            uint32_t b = (uint32_t)bucket_of[j];
            if (b < lo || b >= hi) {
                continue;
            }
            if (!scatter) {
                grid->start[b + 1]++;
                continue;
            }
            int slot = grid->start[b]++;
            memcpy(grid->points + 3 * (size_t)slot, span->points + 3 * (size_t)j,
                   3 * sizeof(float));
            if (pb > 0) {
                memcpy(grid->payload + pb * (size_t)slot,
                       (const unsigned char *)span->payload + pb * (size_t)j, pb);
            }
        }
    }
}

static void range_counts(void *ctx, int begin, int end, int worker)
{
    (void)worker;
    for (int r = begin; r < end; r++) {
        sort_range(ctx, r, false);
    }
}

static void range_scatter(void *ctx, int begin, int end, int worker)
{
    (void)worker;
    for (int r = begin; r < end; r++) {
        sort_range(ctx, r, true);
    }
}

/* Runs fn over `n` items on the pool, or here without one. */
static void run_segments(ParPool *pool, int n, ParFn fn, GridJob *job)
{
    if (pool) {
        par_for(pool, n, 1, fn, job);
    } else {
        fn(job, 0, n, 0);
    }
}

static void release_fill(PhotonLookup *lookup)
{
    free(lookup->points);
    free(lookup->payload);
    lookup->points = NULL;
    lookup->payload = NULL;
    lookup->capacity = 0;
    lookup->payload_capacity = 0;
}

/* Counting sort of the points of `spans` (their concatenation, `count` points, with payloads
 * of lookup->payload_bytes) into bucket order, stable in global index; every step but the
 * prefix sums runs on `pool` (NULL: here): the bounds and buckets span by span, the counts and
 * the scatter per range of buckets. */
static bool build_grid(PhotonLookup *lookup, ParPool *pool, const PlookSpan *spans,
                       int span_count, int count, float cell, Diag *diag)
{
    PlookGrid *grid = &lookup->grid;
    GridJob job = {lookup, spans, span_count, malloc(sizeof(int) * ((size_t)span_count + 1)),
                   malloc(sizeof(float[3]) * ((size_t)span_count + 1)),
                   malloc(sizeof(float[3]) * ((size_t)span_count + 1)), NULL, 1};
    if (!job.first || !job.lo || !job.hi) {
        free(job.first);
        free(job.lo);
        free(job.hi);
        return diag_runtime(diag, NULL, "out of memory (photon grid over %d points)", count);
    }
    int total = 0;
    for (int sp = 0; sp < span_count; sp++) {
        job.first[sp] = total;
        total += spans[sp].count;
    }
    ASSERT(total == count);
    run_segments(pool, span_count, span_bounds, &job);
    float lo[3] = {FLT_MAX, FLT_MAX, FLT_MAX};
    float hi[3] = {-FLT_MAX, -FLT_MAX, -FLT_MAX};
    for (int sp = 0; sp < span_count; sp++) {
        for (int k = 0; k < 3; k++) {
            lo[k] = fminf(lo[k], job.lo[sp][k]);
            hi[k] = fmaxf(hi[k], job.hi[sp][k]);
        }
    }
    free(job.lo);
    free(job.hi);
    /* Cells no smaller than the extent / 2^20, so coordinates stay well inside the hash's
     * range and a cell is never below float resolution. */
    float extent = 0.0f;
    for (int k = 0; k < 3; k++) {
        grid->origin[k] = count > 0 ? lo[k] : 0.0f;
        extent = fmaxf(extent, count > 0 ? hi[k] - lo[k] : 0.0f);
    }
    float smallest = fmaxf(extent * 0x1p-20f, FLT_MIN);
    grid->cell = isfinite(cell) && cell > smallest ? cell : fmaxf(extent, smallest);
    /* About two points a bucket: cells hold many points each (a cell is larger than any
     * gather), so the buckets stay few and fit in cache. */
    uint32_t buckets = 1;
    while (buckets < (uint32_t)count / 2 && buckets < 0x40000000u) {
        buckets <<= 1;
    }
    grid->bucket_count = buckets;
    if (!reserve_grid(grid, buckets, count, lookup->payload_bytes)) {
        free(job.first);
        return diag_runtime(diag, NULL, "out of memory (photon grid over %d points)", count);
    }
    job.bucket_of = grid->bucket_of;
    run_segments(pool, span_count, span_buckets, &job);
    /* Count, then scatter in index order through a moving cursor (start[b], restored after),
     * each worker for its own range of buckets: a point's slot is fixed by the buckets and the
     * order alone, so the ranges change nothing. */
    memset(grid->start, 0, sizeof(int) * ((size_t)buckets + 1));
    int ranges = pool ? par_thread_count(pool) : 1;
    job.ranges = ranges;
    run_segments(pool, ranges, range_counts, &job);
    for (uint32_t b = 0; b < buckets; b++) {
        grid->start[b + 1] += grid->start[b];
    }
    run_segments(pool, ranges, range_scatter, &job);
    for (uint32_t b = buckets; b > 0; b--) {
        grid->start[b] = grid->start[b - 1];
    }
    grid->start[0] = 0;
    free(job.first);
    lookup->have_grid = true;
    lookup->count = count;
    return true;
}

/* plook_build's grid over the filled buffers: the same sort, over spans of PLOOK_SEGMENT
 * points (so it runs in parallel); the buffers are given back after (the grid holds its
 * copies, and a pass's peak one set of records once built). */
static bool build_grid_filled(PhotonLookup *lookup, ParPool *pool, float cell, Diag *diag)
{
    int count = lookup->filled;
    int span_count = (count + PLOOK_SEGMENT - 1) / PLOOK_SEGMENT;
    PlookSpan *spans = malloc(sizeof(PlookSpan) * ((size_t)span_count + 1));
    if (!spans) {
        return diag_runtime(diag, NULL, "out of memory (photon grid over %d points)", count);
    }
    for (int sp = 0; sp < span_count; sp++) {
        int first = sp * PLOOK_SEGMENT;
        int n = count - first < PLOOK_SEGMENT ? count - first : PLOOK_SEGMENT;
        spans[sp] = (PlookSpan){lookup->points + 3 * (size_t)first,
                                lookup->payload + lookup->payload_bytes * (size_t)first, n};
    }
    bool ok = build_grid(lookup, pool, spans, span_count, count, cell, diag);
    free(spans);
    release_fill(lookup);
    return ok;
}

bool plook_build_spans(PhotonLookup *lookup, ParPool *pool, const PlookSpan *spans,
                       int span_count, size_t payload_bytes, float max_radius, Diag *diag)
{
    destroy_trees(lookup);
    release_fill(lookup);
    int64_t total = 0;
    for (int sp = 0; sp < span_count; sp++) {
        total += spans[sp].count;
    }
    if (total > INT32_MAX - 1) {
        return diag_runtime(diag, NULL, "too many points for the photon lookup (%lld)",
                            (long long)total);
    }
    lookup->payload_bytes = payload_bytes;
    lookup->filled = (int)total;
    float cell = max_radius > 0.0f ? max_radius : INFINITY;
    return build_grid(lookup, pool, spans, span_count, (int)total, cell, diag);
}

bool plook_build(PhotonLookup *lookup, ParPool *pool, float max_radius, bool trees, Diag *diag)
{
    destroy_trees(lookup);
    if (trees || !(max_radius > 0.0f)) {
        return build_trees(lookup, pool, diag);
    }
    return build_grid_filled(lookup, pool, max_radius, diag);
}


int plook_count(const PhotonLookup *lookup)
{
    return lookup->count;
}

PlookScratch *plook_scratch_create(Diag *diag)
{
    PlookScratch *scratch = calloc(1, sizeof(*scratch));
    if (!scratch) {
        diag_runtime(diag, NULL, "out of memory (photon lookup scratch)");
    }
    return scratch;
}

void plook_scratch_destroy(PlookScratch *scratch)
{
    if (!scratch) {
        return;
    }
    free(scratch->raw);
    free(scratch->dists);
    free(scratch->result);
    free(scratch->distances);
    free(scratch);
}

static bool grow_raw(PlookScratch *s, int capacity)
{
    int *raw = realloc(s->raw, sizeof(int) * (size_t)capacity);
    if (!raw) {
        return false;
    }
    s->raw = raw;
    float *dists = realloc(s->dists, sizeof(float) * (size_t)capacity);
    if (!dists) {
        return false;
    }
    s->dists = dists;
    s->raw_capacity = capacity;
    return true;
}

static bool reserve_result(PlookScratch *s, int64_t needed)
{
    if (needed <= s->result_capacity) {
        return true;
    }
    int64_t capacity = 2 * (int64_t)s->result_capacity;
    if (capacity < needed) {
        capacity = needed;
    }
    if (capacity > INT32_MAX) {
        return false;
    }
    int *result = realloc(s->result, sizeof(int) * (size_t)capacity);
    if (!result) {
        return false;
    }
    s->result = result;
    s->result_capacity = (int)capacity;
    return true;
}

static bool reserve_distances(PlookScratch *s, int64_t needed)
{
    if (needed <= s->distance_capacity) {
        return true;
    }
    double *distances = realloc(s->distances, sizeof(double) * (size_t)needed);
    if (!distances) {
        return false;
    }
    s->distances = distances;
    s->distance_capacity = (int)needed;
    return true;
}

static int compare_ints(const void *a, const void *b)
{
    int x = *(const int *)a;
    int y = *(const int *)b;
    return (x > y) - (x < y);
}

/* The position at a slot: the grid's bucket-ordered copy, or the points in global order (the
 * trees, whose slots are global indices). */
static const float *slot_point(const PhotonLookup *lookup, int slot)
{
    return (lookup->have_grid ? lookup->grid.points : lookup->points) + 3 * (size_t)slot;
}

/* |point at slot - query|^2 in double from the stored floats: the one exact distance every
 * answer (grid, trees, k nearest) is decided by. */
static double distance2(const PhotonLookup *lookup, int slot, const float query[3])
{
    const float *pt = slot_point(lookup, slot);
    double dx = (double)pt[0] - (double)query[0];
    double dy = (double)pt[1] - (double)query[1];
    double dz = (double)pt[2] - (double)query[2];
    return dx * dx + dy * dy + dz * dz;
}

static bool point_within(const PhotonLookup *lookup, int i, const float query[3], double r2)
{
    return distance2(lookup, i, query) < r2;
}

/* Appends part `part`'s points strictly within `radius` of `query`, ascending and as global
 * indices, to scratch->result[total...]; returns how many, or -1 when out of memory. */
static int search_part(const PhotonLookup *lookup, const PlookPart *part, const float query[3],
                       float radius, PlookScratch *scratch, int total)
{
    if (scratch->raw_capacity == 0 && !grow_raw(scratch, PLOOK_FIRST_CAPACITY)) {
        return -1;
    }
    /* FLANN compares float squared distances with radius^2: widen it by the slack, and keep the
     * square a normal float, so a tiny radius whose square would underflow still finds the
     * points at the query (the exact test below decides). */
    float wide = radius * (1.0f + PLOOK_SLACK);
    float wide2 = wide * wide;
    if (!(wide2 >= FLT_MIN)) {
        wide2 = FLT_MIN;
    }
    float q[3] = {query[0], query[1], query[2]};
    struct FLANNParameters params = lookup->params;
    int found;
    for (;;) {
        found = flann_radius_search_float(part->flann, q, scratch->raw, scratch->dists,
                                          scratch->raw_capacity, wide2, &params);
        if (found < scratch->raw_capacity) {
            break;
        }
        /* A full buffer may have dropped points: search again with twice the room. */
        if (scratch->raw_capacity > INT32_MAX / 2 ||
            !grow_raw(scratch, 2 * scratch->raw_capacity)) {
            return -1;
        }
    }
    if (!reserve_result(scratch, (int64_t)total + found)) {
        return -1;
    }
    /* The exact test, in double: |point - query| < radius. */
    int *out = scratch->result + total;
    double r2 = (double)radius * (double)radius;
    int kept = 0;
    for (int i = 0; i < found; i++) {
        int global = part->first + scratch->raw[i];
        if (point_within(lookup, global, query, r2)) {
            out[kept++] = global;
        }
    }
    if (kept > 1) {
        qsort(out, (size_t)kept, sizeof(int), compare_ints);
    }
    return kept;
}

/* The grid's answer: every bucket of the cells the query's ball touches, visited once each in
 * ascending bucket order, and within each bucket its slots in order (ascending global index),
 * through the exact test. */
static int search_grid(const PhotonLookup *lookup, const float query[3], float radius,
                       PlookScratch *scratch)
{
    const PlookGrid *grid = &lookup->grid;
    int64_t lo[3];
    int64_t hi[3];
    for (int k = 0; k < 3; k++) {
        lo[k] = grid_coord(grid, query[k] - radius, k);
        hi[k] = grid_coord(grid, query[k] + radius, k);
    }
    int64_t cells = 1;
    for (int k = 0; k < 3 && cells <= PLOOK_MAX_CELLS; k++) {
        cells *= hi[k] - lo[k] + 1;
    }
    double r2 = (double)radius * (double)radius;
    int total = 0;
    if (cells > PLOOK_MAX_CELLS) {
        /* A radius far above the cell size: every point is a candidate. */
        for (int i = 0; i < lookup->count; i++) {
            if (point_within(lookup, i, query, r2)) {
                if (!reserve_result(scratch, (int64_t)total + 1)) {
                    return -1;
                }
                scratch->result[total++] = i;
            }
        }
        return total;
    }
    /* Most candidates are far outside or well inside the ball: a float distance decides them
     * (its relative error is below 5 * 2^-24, far inside PLOOK_FLOAT_MARGIN), and only those
     * within the margin of the radius take the exact double test, so the answer is the exact
     * test's. Not where the squares could leave float's normal range. */
    float r2f = (float)r2;
    bool prefilter = r2f > PLOOK_FLOAT_MIN_R2 && r2f < PLOOK_FLOAT_MAX_R2;
    float inside = r2f * (1.0f - PLOOK_FLOAT_MARGIN);
    float outside = r2f * (1.0f + PLOOK_FLOAT_MARGIN);
    /* The distinct buckets of the cells, ascending (so the runs are read in memory order). */
    uint32_t buckets[PLOOK_MAX_CELLS];
    int n = 0;
    for (int64_t z = lo[2]; z <= hi[2]; z++) {
        for (int64_t y = lo[1]; y <= hi[1]; y++) {
            for (int64_t x = lo[0]; x <= hi[0]; x++) {
                uint32_t b = grid_bucket(grid, x, y, z);
                int at = n++;
                for (; at > 0 && buckets[at - 1] > b; at--) {
                    buckets[at] = buckets[at - 1];
                }
                buckets[at] = b;
            }
        }
    }
    for (int i = 0; i < n; i++) {
        uint32_t b = buckets[i];
        if (i > 0 && b == buckets[i - 1]) {
            continue;
        }
        int first = grid->start[b];
        int end = grid->start[b + 1];
        if (!reserve_result(scratch, (int64_t)total + (end - first))) {
            return -1;
        }
        for (int slot = first; slot < end; slot++) {
            const float *pt = grid->points + 3 * (size_t)slot;
            if (prefilter) {
                float dx = pt[0] - query[0];
                float dy = pt[1] - query[1];
                float dz = pt[2] - query[2];
                float d2 = dx * dx + dy * dy + dz * dz;
                if (d2 > outside) {
                    continue;
                }
                if (d2 < inside) {
                    scratch->result[total++] = slot;
                    continue;
                }
            }
            if (point_within(lookup, slot, query, r2)) {
                scratch->result[total++] = slot;
            }
        }
    }
    return total;
}

int plook_within(const PhotonLookup *lookup, const float query[3], float radius,
                 PlookScratch *scratch, const int **slots)
{
    *slots = scratch->result;
    if (lookup->count == 0 || !(radius > 0.0f)) {
        return 0;
    }
    if (lookup->have_grid) {
        int found = search_grid(lookup, query, radius, scratch);
        *slots = scratch->result;
        return found;
    }
    /* Parts are consecutive slices searched in order, each part's result ascending: the whole
     * result is ascending in global index. */
    int total = 0;
    for (int p = 0; p < lookup->part_count; p++) {
        const PlookPart *part = &lookup->parts[p];
        if (part->count == 0) {
            continue;
        }
        int kept = search_part(lookup, part, query, radius, scratch, total);
        if (kept < 0) {
            return -1;
        }
        total += kept;
    }
    *slots = scratch->result;
    return total;
}

/* The grid's k-th nearest: the points within `cap` (the grid's radius query) hold the k nearest
 * whenever the k-th is nearer than `cap`, so their k-th smallest exact distance is the answer;
 * with fewer than k of them the k-th nearest lies at `cap` or beyond. */
static bool kth_distance_grid(const PhotonLookup *lookup, const float query[3], int k,
                              float cap, PlookScratch *scratch, double *distance)
{
    int found = search_grid(lookup, query, cap, scratch);
    if (found < 0 || !reserve_distances(scratch, found)) {
        return false;
    }
    if (found < k) {
        return true;
    }
    /* Squared distances: the square root is monotonic, so it is taken of the k-th alone. */
    for (int i = 0; i < found; i++) {
        scratch->distances[i] = distance2(lookup, scratch->result[i], query);
    }
    *distance = sqrt(order_stat_kth(scratch->distances, (size_t)found, (size_t)k));
    return true;
}

/* The trees' k-th nearest: each part's k nearest (FLANN's exact kNN); the k-th nearest of the
 * whole set is among them. Their distances are recomputed in double and the k-th smallest of
 * the union taken, so the answer does not depend on how the set is split. */
static bool kth_distance_trees(const PhotonLookup *lookup, const float query[3], int k,
                               PlookScratch *scratch, double *distance)
{
    int64_t needed = (int64_t)k * lookup->part_count;
    if (needed > INT32_MAX || (k > scratch->raw_capacity && !grow_raw(scratch, k)) ||
        !reserve_distances(scratch, needed)) {
        return false;
    }
    float q[3] = {query[0], query[1], query[2]};
    int total = 0;
    for (int p = 0; p < lookup->part_count; p++) {
        const PlookPart *part = &lookup->parts[p];
        int nn = part->count < k ? part->count : k;
        if (nn == 0) {
            continue;
        }
        struct FLANNParameters params = lookup->params;
        if (flann_find_nearest_neighbors_index_float(part->flann, q, 1, scratch->raw,
                                                     scratch->dists, nn, &params) != 0) {
            return false;
        }
        for (int i = 0; i < nn; i++) {
            int global = part->first + scratch->raw[i];
            scratch->distances[total++] = distance2(lookup, global, query);
        }
    }
    *distance = sqrt(order_stat_kth(scratch->distances, (size_t)total, (size_t)k));
    return true;
}

bool plook_kth_distance(const PhotonLookup *lookup, const float query[3], int k, float cap,
                        PlookScratch *scratch, double *distance)
{
    ASSERT(k >= 1);
    *distance = INFINITY;
    if (lookup->count < k || !(cap > 0.0f)) {
        return true;
    }
    bool ok = lookup->have_grid ? kth_distance_grid(lookup, query, k, cap, scratch, distance)
                                : kth_distance_trees(lookup, query, k, scratch, distance);
    if (ok && !(*distance < (double)cap)) {
        *distance = INFINITY;
    }
    return ok;
}

size_t plook_bytes_per_point(bool trees, size_t payload_bytes)
{
    /* The lookup's copy and its payload, then either the grid's bucket-ordered copy of both, a
     * point's bucket while it is sorted and (at most one) bucket start, or FLANN's (reordered)
     * copy, its index permutation and tree nodes (~1 per 10 points). */
    size_t own = 3 * sizeof(float) + payload_bytes;
    return own + (trees ? 3 * sizeof(float) + sizeof(int) + 8 : own + 2 * sizeof(int));
}

size_t plook_bytes(const PhotonLookup *lookup)
{
    return (size_t)lookup->count * plook_bytes_per_point(lookup->have_trees,
                                                         lookup->payload_bytes);
}

const void *plook_payload(const PhotonLookup *lookup, int slot)
{
    const unsigned char *base = lookup->have_grid ? lookup->grid.payload : lookup->payload;
    return base + lookup->payload_bytes * (size_t)slot;
}
