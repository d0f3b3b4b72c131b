#include "photon_lookup.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "arena.h"
#include "diag.h"
#include "kdtree.h"
#include "order_stat.h"
#include "parallel.h"

/* A grid query visiting more cells than this scans every point instead. */
#define PLOOK_MAX_CELLS 343
/* The grid's float pre-test (search_grid): squared distances within this relative margin of
 * the squared radius go to the exact test, and it runs only for squared radii in this range. */
#define PLOOK_FLOAT_MARGIN 1e-6f
#define PLOOK_FLOAT_MIN_R2 0x1p-100f
#define PLOOK_FLOAT_MAX_R2 0x1p100f
/* The radius index: a hash grid of cubic cells of side `cell`. A point's cell (ix, iy, iz) is
 * floor((p - origin) / cell) per axis; cells hash into `bucket_count` (a power of two) buckets.
 * The points are stored again in bucket order (counting sort, stable): bucket b's points are
 * the slots start[b] .. start[b + 1), ascending in global index, so a query reads each bucket
 * as one run. A slot holds its point and its payload side by side (`stride` bytes), so the
 * payload of a point the query keeps is read from the lines its position test just loaded, and
 * the sort writes one stream per bucket range, not two. Distinct cells may share a bucket: that
 * only adds candidates, which the exact test drops. */
typedef struct PlookGrid {
    float origin[3];
    float cell;
    uint32_t bucket_count;
    int *start;            /* bucket_count + 1 */
    unsigned char *slots;  /* per slot: x y z (floats), then the payload; stride bytes */
    size_t stride;         /* slot_stride(payload_bytes) */
    size_t capacity;       /* buckets start[] holds room for */
    size_t slot_capacity;  /* bytes slots[] holds */
    float *tree_points;    /* the flann kind: the slots' points alone, 3 floats each */
    int tree_capacity;
    int *bucket_of;        /* build scratch: each point's bucket until the scatter */
    int bucket_of_capacity;
} PlookGrid;

const char *const plook_kind_names[PLOOK_KIND_COUNT] = {
    [PLOOK_GRID] = "grid",
    [PLOOK_FLANN] = "flann",
};

/* The slot order (grid.slots) is built for both kinds; `tree` indexes it for the flann kind. */
struct PhotonLookup {
    PlookGrid grid;
    PlookKind kind;         /* of the builds (plook_set_kind) */
    KdTree *tree;           /* the flann kind's trees over grid.tree_points (empty otherwise) */
    float *points;          /* plook_fill's buffer: 3 floats per point, in global index order */
    unsigned char *payload; /* payload_bytes per point, in global index order */
    size_t payload_bytes;
    int capacity;           /* points the buffer holds */
    size_t payload_capacity;   /* bytes the payload buffer holds */
    int count;              /* points in the current set (0 until built) */
    int filled;             /* points written since plook_fill, awaiting plook_build */
};

/* The buckets of a grid query's cells, as runs of consecutive buckets, ascending: a function
 * of the cells' coordinate range and the bucket count alone (grid_bucket), so a query whose
 * range is the last one's (neighbouring hit points mostly share one) reuses them. */
typedef struct PlookRuns {
    int64_t lo[3], hi[3];  /* the cell range they are of */
    uint32_t bucket_count; /* of the grid they were found in; 0: none yet */
    int count;
    uint32_t first[PLOOK_MAX_CELLS];   /* run r: buckets first[r] .. last[r] */
    uint32_t last[PLOOK_MAX_CELLS];
} PlookRuns;

/* The grid's answer is built in `result`; the trees' lives in `kd`. */
struct PlookScratch {
    int *result;           /* the grid's answer: slots, ascending */
    int result_capacity;
    double *distances;     /* kth_distance_grid: squared distances within the cap */
    int distance_capacity;
    PlookRuns runs;        /* the last grid query's */
    KdScratch *kd;
};

PhotonLookup *plook_create(Diag *diag)
{
    PhotonLookup *lookup = calloc(1, sizeof(*lookup));
    KdTree *tree = lookup ? kdtree_create(diag) : NULL;
    if (!tree) {
        free(lookup);
        if (!lookup) {
            diag_runtime(diag, NULL, "out of memory (photon lookup)");
        }
        return NULL;
    }
    lookup->tree = tree;
    return lookup;
}

/* The current set is gone: every query finds nothing until the next build. */
static void drop_index(PhotonLookup *lookup)
{
    kdtree_clear(lookup->tree);
    lookup->count = 0;
}

void plook_set_kind(PhotonLookup *lookup, PlookKind kind)
{
    ASSERT(kind >= 0 && kind < PLOOK_KIND_COUNT);
    drop_index(lookup);
    lookup->kind = kind;
}

void plook_destroy(PhotonLookup *lookup)
{
    if (!lookup) {
        return;
    }
    kdtree_destroy(lookup->tree);
    free(lookup->points);
    free(lookup->payload);
    free(lookup->grid.start);
    free(lookup->grid.slots);
    free(lookup->grid.tree_points);
    free(lookup->grid.bucket_of);
    free(lookup);
}

float *plook_fill(PhotonLookup *lookup, int count, size_t payload_bytes, void **payload,
                  Diag *diag)
{
    ASSERT(count >= 0);
    drop_index(lookup);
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

/* The bucket of cell (ix, iy, iz): a multiplicative hash of the three coordinates. */
static inline uint32_t grid_bucket(const PlookGrid *grid, int64_t ix, int64_t iy, int64_t iz)
{
    uint64_t h = (uint64_t)(ix >> 2) * 0x9E3779B97F4A7C15u;
    h ^= (uint64_t)(iy >> 2) * 0xC2B2AE3D27D4EB4Fu;
    h ^= (uint64_t)(iz >> 2) * 0x165667B19E3779F9u;
    h ^= h >> 29;
    h = (h << 6) | (uint64_t)((ix & 3) | (iy & 3) << 2 | (iz & 3) << 4);
    return (uint32_t)h & (grid->bucket_count - 1u);
}

/* The cell coordinate of x along one axis, floor((x - origin) / cell) (clamped to +-4e15 far
 * outside the points, where any cell is as good as another: such a query finds nothing nearby
 * anyway; NaN goes to the upper bound). Run per point by the build and six times per query, so
 * the floor and the clamps are comparisons, not library calls. */
static inline int64_t grid_coord(const PlookGrid *grid, float x, int axis)
{
    double c = ((double)x - (double)grid->origin[axis]) / (double)grid->cell;
    if (!(c < 4e15)) {
        return (int64_t)4e15;
    }
    if (!(c > -4e15)) {
        return -(int64_t)4e15;
    }
    int64_t t = (int64_t)c;   /* exact: |c| < 2^53 */
    return (double)t > c ? t - 1 : t;
}

/* A cell coordinate range along one axis that holds [floor((lo - origin) / cell),
 * floor((hi - origin) / cell)] (grid_coord's), by one multiplication each instead of a
 * division: the product's relative error is far below `slack`, so the range is never short;
 * it is one cell longer only where a bound lies within slack of a cell boundary, which adds
 * candidates that the exact test drops. Clamped as grid_coord. */
static inline void query_coords(const PlookGrid *grid, double inverse_cell, float lo, float hi,
                                int axis, int64_t *first, int64_t *last)
{
    double slack = 0x1p-40;
    double origin = (double)grid->origin[axis];
    double c_lo = ((double)lo - origin) * inverse_cell;
    double c_hi = ((double)hi - origin) * inverse_cell;
    c_lo -= slack * (1.0 + fabs(c_lo));
    c_hi += slack * (1.0 + fabs(c_hi));
    double c[2] = {c_lo, c_hi};
    int64_t out[2];
    for (int k = 0; k < 2; k++) {
        if (!(c[k] < 4e15)) {
            out[k] = (int64_t)4e15;
        } else if (!(c[k] > -4e15)) {
            out[k] = -(int64_t)4e15;
        } else {
            int64_t t = (int64_t)c[k];
            out[k] = (double)t > c[k] ? t - 1 : t;
        }
    }
    *first = out[0];
    *last = out[1];
}

static inline uint32_t point_bucket(const PlookGrid *grid, const float *p)
{
    return grid_bucket(grid, grid_coord(grid, p[0], 0), grid_coord(grid, p[1], 1),
                       grid_coord(grid, p[2], 2));
}

/* The bytes of a slot: its point and a payload of `payload_bytes`, rounded up to whole floats
 * (so every slot's point is aligned). */
static size_t slot_stride(size_t payload_bytes)
{
    return 3 * sizeof(float) + (payload_bytes + sizeof(float) - 1) / sizeof(float) * sizeof(float);
}

/* The point of slot `slot` (3 floats) and its payload. */
static inline const float *slot_point(const PlookGrid *grid, int slot)
{
    return (const float *)(const void *)(grid->slots + grid->stride * (size_t)slot);
}

static bool reserve_grid(PlookGrid *grid, uint32_t buckets, int count, size_t payload_bytes)
{
    if ((size_t)buckets + 1 > grid->capacity) {
        free(grid->start);
        grid->start = malloc(sizeof(int) * ((size_t)buckets + 1));
        grid->capacity = grid->start ? (size_t)buckets + 1 : 0;
    }
    grid->stride = slot_stride(payload_bytes);
    size_t bytes = grid->stride * ((size_t)count + 1);   /* + 1: never 0 */
    if (bytes / grid->stride != (size_t)count + 1) {
        return false;
    }
    if (bytes > grid->slot_capacity || !grid->slots) {
        free(grid->slots);
        grid->slots = malloc(bytes);
        grid->slot_capacity = grid->slots ? bytes : 0;
    }
    if (count > grid->bucket_of_capacity || !grid->bucket_of) {
        free(grid->bucket_of);
        grid->bucket_of = malloc(sizeof(int) * ((size_t)count + 1));
        grid->bucket_of_capacity = grid->bucket_of ? count : 0;
    }
    return grid->start && grid->slot_capacity >= bytes &&
           grid->bucket_of_capacity >= count;
}

/* The parallel parts of build_grid: the points' bounds and buckets span by span (plook_build
 * cuts the filled buffers into spans of PLOOK_SEGMENT points, whatever the thread count), then
 * the counts and the scatter per range of buckets (one range per thread). */
#define PLOOK_SEGMENT 16384
/* The scatter's parts: runs of this many consecutive buckets (a power of two). A part's slots
 * are consecutive, so the points can go to their part's slots first (one write stream per
 * part: few enough to stay in cache) and then, part by part, to their own slots (random writes
 * within the part's slots, which are in cache), where one direct scatter would write each
 * point to a random place in the whole copy. */
#define PLOOK_PART_BUCKETS 2048u
/* A part is moved the second time through a per-thread buffer of at most this many bytes;
 * a larger part has its points scattered directly. */
#define PLOOK_PART_BYTES (1u << 20)

typedef struct GridJob {
    PhotonLookup *lookup;
    const PlookSpan *spans;
    int span_count;
    int *first;            /* per span: the global index of its first point */
    float (*lo)[3];        /* per span */
    float (*hi)[3];
    int *bucket_of;        /* per point */
    int count;             /* points in all */
    int ranges;            /* range_counts, range_scatter: part ranges in all */
    uint32_t parts;        /* the scatter's parts: bucket_count / part_buckets */
    uint32_t part_buckets; /* buckets per part (a power of two) */
    int part_points;       /* most points a part moved through a buffer holds */
    int *part_first;       /* per part and one more: its first slot (fixed during the scatter) */
    int *cursor;           /* per part: its next free slot while the points go to the parts,
                              -1 where they go straight to their own slots */
    unsigned char *buffers; /* per worker: part_points points and payloads */
} GridJob;

static void span_bounds(void *ctx, int begin, int end, int worker)
{
    (void)worker;
    GridJob *job = ctx;
    for (int sp = begin; sp < end; sp++) {
        float lo[3] = {FLT_MAX, FLT_MAX, FLT_MAX};
        float hi[3] = {-FLT_MAX, -FLT_MAX, -FLT_MAX};
        const float *points = job->spans[sp].points;
        /* Comparisons, not fminf / fmaxf calls: the same bounds (a NaN is skipped either way;
         * the sign of a zero bound changes no cell), at a fraction of the cost. */
        for (int j = 0; j < job->spans[sp].count; j++) {
            for (int k = 0; k < 3; k++) {
                float v = points[3 * (size_t)j + (size_t)k];
                lo[k] = v < lo[k] ? v : lo[k];
                hi[k] = v > hi[k] ? v : hi[k];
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

/* Range r of `ranges` of the scatter's parts, as buckets: [lo, hi). */
static void bucket_range(const GridJob *job, int r, uint32_t *lo, uint32_t *hi)
{
    uint64_t parts = job->parts;
    *lo = (uint32_t)(parts * (uint64_t)r / (uint64_t)job->ranges) * job->part_buckets;
    *hi = (uint32_t)(parts * (uint64_t)(r + 1) / (uint64_t)job->ranges) * job->part_buckets;
}

/* Writes one slot (`stride` bytes at `to`): a point and its payload (payload_bytes `pb`). */
static void copy_point(unsigned char *to, size_t stride, const float *point,
                       const unsigned char *payload, size_t pb)
{
    memcpy(to, point, 3 * sizeof(float));
    unsigned char *to_payload = to + 3 * sizeof(float);
    if (pb % 4 != 0) {
        memcpy(to_payload, payload, pb);
        memset(to_payload + pb, 0, stride - 3 * sizeof(float) - pb);
        return;
    }
    /* Word by word: inlined moves where a memcpy of a run-time size is a call. */
    for (size_t w = 0; w < pb; w += 4) {
        memcpy(to_payload + w, payload + w, 4);
    }
}

/* Moves one slot (`stride` bytes, a multiple of 4) from `from` to `to`. */
static void move_slot(unsigned char *to, const unsigned char *from, size_t stride)
{
    for (size_t w = 0; w < stride; w += 4) {
        memcpy(to + w, from + w, 4);
    }
}

/* The slots of part `part`: [first, end). */
static void part_slots(const GridJob *job, uint32_t part, int *first, int *end)
{
    *first = job->part_first[part];
    *end = job->part_first[part + 1];
}

/* Range r's share of the counting sort: with `scatter` false, the points per bucket into
 * start[b + 1]; with it, the points in index order to their part's slots (the part's cursor),
 * or, in a part too large for a buffer, to their own slots (start[b] as the cursor). */
static void sort_range(GridJob *job, int r, bool scatter)
{
    PhotonLookup *lookup = job->lookup;
    PlookGrid *grid = &lookup->grid;
    size_t pb = lookup->payload_bytes;
    uint32_t lo;
    uint32_t hi;
    bucket_range(job, r, &lo, &hi);
    uint32_t shift = 0;
    while ((1u << shift) < job->part_buckets) {
        shift++;
    }
    for (int sp = 0; sp < job->span_count; sp++) {
        const PlookSpan *span = &job->spans[sp];
        const unsigned char *payload = span->payload;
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
            int *cursor = &job->cursor[b >> shift];
            int slot = *cursor >= 0 ? (*cursor)++ : grid->start[b]++;
            copy_point(grid->slots + grid->stride * (size_t)slot, grid->stride,
                       span->points + 3 * (size_t)j, payload + pb * (size_t)j, pb);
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

/* The second move of buffered parts [begin, end): each part's points, in index order in its
 * slots, through the worker's buffer to their own slots (start[b] as the cursor). The bucket
 * of a point is found again from its position, as span_buckets found it. */
static void parts_scatter(void *ctx, int begin, int end, int worker)
{
    GridJob *job = ctx;
    PhotonLookup *lookup = job->lookup;
    PlookGrid *grid = &lookup->grid;
    size_t stride = grid->stride;
    unsigned char *buffer = job->buffers + (size_t)worker * (size_t)job->part_points * stride;
    for (uint32_t part = (uint32_t)begin; part < (uint32_t)end; part++) {
        if (job->cursor[part] < 0) {
            continue;
        }
        int first;
        int last;
        part_slots(job, part, &first, &last);
        int n = last - first;
        memcpy(buffer, grid->slots + stride * (size_t)first, stride * (size_t)n);
        for (int j = 0; j < n; j++) {
            const unsigned char *from = buffer + stride * (size_t)j;
            uint32_t b = point_bucket(grid, (const float *)(const void *)from);
            int slot = grid->start[b]++;
            move_slot(grid->slots + stride * (size_t)slot, from, stride);
        }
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

/* The scatter, after the counts and their prefix sums (start[b]: bucket b's first slot): every
 * point to its slot, start[b] left at bucket b's end. The points of parts that fit a buffer go
 * to their part's slots, then on to their own (parts_scatter); the others straight to their
 * own. Either way a point's slot is its bucket's first plus its rank there in index order. */
static bool scatter_parts(GridJob *job, ParPool *pool)
{
    size_t point_bytes = slot_stride(job->lookup->payload_bytes);
    size_t fit = PLOOK_PART_BYTES / point_bytes;
    int fit_points = fit < (size_t)INT32_MAX ? (int)fit : INT32_MAX;
    int workers = pool ? par_thread_count(pool) : 1;
    const PlookGrid *grid = &job->lookup->grid;
    job->part_first = malloc(sizeof(int) * ((size_t)job->parts + 1));
    job->cursor = malloc(sizeof(int) * job->parts);
    job->buffers = NULL;
    bool ok = job->part_first && job->cursor;
    if (ok) {
        for (uint32_t part = 0; part < job->parts; part++) {
            job->part_first[part] = grid->start[part * job->part_buckets];
        }
        job->part_first[job->parts] = job->count;
        /* Buffers as large as the largest part that fits, not the bound: a pass of a few
         * photons then allocates a few bytes, not a megabyte a worker. */
        job->part_points = 0;
        for (uint32_t part = 0; part < job->parts; part++) {
            int first;
            int end;
            part_slots(job, part, &first, &end);
            bool fits = end - first <= fit_points;
            job->cursor[part] = fits ? first : -1;
            if (fits && end - first > job->part_points) {
                job->part_points = end - first;
            }
        }
        if (job->part_points == 0) {
            job->part_points = 1;   /* never a null buffer, even when every part is empty */
        }
        job->buffers = malloc(point_bytes * (size_t)job->part_points * (size_t)workers);
        ok = job->buffers != NULL;
    }
    if (ok) {
        run_segments(pool, job->ranges, range_scatter, job);
        run_segments(pool, (int)job->parts, parts_scatter, job);
    }
    free(job->part_first);
    free(job->cursor);
    free(job->buffers);
    return ok;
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
                   malloc(sizeof(float[3]) * ((size_t)span_count + 1)), NULL, count, 1,
                   0, 0, 0, NULL, NULL, NULL};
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
    job.part_buckets = buckets < PLOOK_PART_BUCKETS ? buckets : PLOOK_PART_BUCKETS;
    job.parts = buckets / job.part_buckets;
    run_segments(pool, ranges, range_counts, &job);
    for (uint32_t b = 0; b < buckets; b++) {
        grid->start[b + 1] += grid->start[b];
    }
    if (!scatter_parts(&job, pool)) {
        free(job.first);
        return diag_runtime(diag, NULL, "out of memory (photon grid over %d points)", count);
    }
    for (uint32_t b = buckets; b > 0; b--) {
        grid->start[b] = grid->start[b - 1];
    }
    grid->start[0] = 0;
    free(job.first);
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

/* The flann kind's trees over the slot order the sort just built: one group, one part per
 * thread of `pool`. */
static bool build_trees(PhotonLookup *lookup, ParPool *pool, Diag *diag)
{
    PlookGrid *grid = &lookup->grid;
    if (lookup->count > grid->tree_capacity || !grid->tree_points) {
        free(grid->tree_points);
        grid->tree_points = malloc(sizeof(float) * 3 * ((size_t)lookup->count + 1));
        grid->tree_capacity = grid->tree_points ? lookup->count : 0;
        if (!grid->tree_points) {
            diag_runtime(diag, NULL, "out of memory (photon trees over %d points)",
                         lookup->count);
            lookup->count = 0;
            return false;
        }
    }
    for (int i = 0; i < lookup->count; i++) {
        memcpy(grid->tree_points + 3 * (size_t)i, slot_point(grid, i), 3 * sizeof(float));
    }
    const int first[2] = {0, lookup->count};
    if (!kdtree_build(lookup->tree, pool, grid->tree_points, first, 1, diag)) {
        lookup->count = 0;
        return false;
    }
    return true;
}

/* The kind's index over the sorted slots, when the sort succeeded. */
static bool finish_build(PhotonLookup *lookup, ParPool *pool, bool sorted, Diag *diag)
{
    if (!sorted) {
        lookup->count = 0;
        return false;
    }
    switch (lookup->kind) {
    case PLOOK_GRID:
        return true;
    case PLOOK_FLANN:
        return build_trees(lookup, pool, diag);
    case PLOOK_KIND_COUNT:
        break;
    }
    ASSERT(false);
    return false;
}

bool plook_build_spans(PhotonLookup *lookup, ParPool *pool, const PlookSpan *spans,
                       int span_count, size_t payload_bytes, float max_radius, Diag *diag)
{
    drop_index(lookup);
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
    bool sorted = build_grid(lookup, pool, spans, span_count, (int)total, cell, diag);
    return finish_build(lookup, pool, sorted, diag);
}

bool plook_build(PhotonLookup *lookup, ParPool *pool, float max_radius, Diag *diag)
{
    drop_index(lookup);
    float cell = max_radius > 0.0f ? max_radius : INFINITY;
    bool sorted = build_grid_filled(lookup, pool, cell, diag);
    return finish_build(lookup, pool, sorted, diag);
}

int plook_count(const PhotonLookup *lookup)
{
    return lookup->count;
}

PlookScratch *plook_scratch_create(Diag *diag)
{
    PlookScratch *scratch = calloc(1, sizeof(*scratch));
    KdScratch *kd = scratch ? kdtree_scratch_create(diag) : NULL;
    if (!kd) {
        free(scratch);
        if (!scratch) {
            diag_runtime(diag, NULL, "out of memory (photon lookup scratch)");
        }
        return NULL;
    }
    scratch->kd = kd;
    return scratch;
}

void plook_scratch_destroy(PlookScratch *scratch)
{
    if (!scratch) {
        return;
    }
    kdtree_scratch_destroy(scratch->kd);
    free(scratch->result);
    free(scratch->distances);
    free(scratch);
}

/* Inline where the buffer is large enough (every bucket of every query asks). */
static inline bool reserve_result(PlookScratch *s, int64_t needed)
{
    return needed <= s->result_capacity ||
           array_grow((void **)&s->result, &s->result_capacity, needed, sizeof(int));
}

/* |point at slot - query|^2 (kdtree_distance2, as the trees' exact test) from the slot-ordered
 * copy both kinds answer from. */
static double distance2(const PhotonLookup *lookup, int slot, const float query[3])
{
    return kdtree_distance2(slot_point(&lookup->grid, slot), query);
}

static bool point_within(const PhotonLookup *lookup, int i, const float query[3], double r2)
{
    return distance2(lookup, i, query) < r2;
}

/* The float pre-test of search_grid: squared distances below `inside` are within the radius,
 * above `outside` beyond it; between them (or NaN) the exact test decides. */
typedef struct FloatTest {
    float q[3];
    float inside, outside;
    double r2;             /* the exact test's squared radius */
} FloatTest;

static inline float float_distance2(const float *pt, const float q[3])
{
    float dx = pt[0] - q[0];
    float dy = pt[1] - q[1];
    float dz = pt[2] - q[2];
    return dx * dx + dy * dy + dz * dz;
}

/* Appends `slot` to result[*total] when it is within the radius, given its float squared
 * distance d2: written always, kept when inside; one branch, on the rare candidate within the
 * margin. */
static inline void keep_within(const PhotonLookup *lookup, const FloatTest *t, int slot,
                               float d2, int *result, int *total)
{
    bool in = d2 < t->inside;
    bool margin = !(d2 < t->inside) & !(d2 > t->outside);
    if (margin) {
        in = point_within(lookup, slot, t->q, t->r2);
    }
    result[*total] = slot;
    *total += in;
}

/* The slots in [first, end) within the radius, ascending, appended at result[total]; returns
 * the new total. Most candidates are clearly outside: four at a time are computed and, when
 * none of them could be within, passed over together. */
static int test_run(const PhotonLookup *lookup, const FloatTest *t, int first, int end,
                    int *result, int total)
{
    const PlookGrid *grid = &lookup->grid;
    size_t step = grid->stride / sizeof(float);   /* floats from one slot's point to the next */
    int slot = first;
    for (; slot + 4 <= end; slot += 4) {
        const float *pt = slot_point(grid, slot);
        float d0 = float_distance2(pt, t->q);
        float d1 = float_distance2(pt + step, t->q);
        float d2 = float_distance2(pt + 2 * step, t->q);
        float d3 = float_distance2(pt + 3 * step, t->q);
        /* Not "<= outside": a NaN goes to the exact test. */
        bool beyond = (d0 > t->outside) & (d1 > t->outside) & (d2 > t->outside) &
                      (d3 > t->outside);
        if (!beyond) {
            keep_within(lookup, t, slot, d0, result, &total);
            keep_within(lookup, t, slot + 1, d1, result, &total);
            keep_within(lookup, t, slot + 2, d2, result, &total);
            keep_within(lookup, t, slot + 3, d3, result, &total);
        }
    }
    for (; slot < end; slot++) {
        keep_within(lookup, t, slot, float_distance2(slot_point(grid, slot), t->q), result,
                    &total);
    }
    return total;
}

/* Whether `runs` are those of the cells lo .. hi (per axis, inclusive) in `grid`. */
static inline bool same_range(const PlookRuns *runs, const PlookGrid *grid, const int64_t lo[3],
                              const int64_t hi[3])
{
    return runs->bucket_count == grid->bucket_count && runs->lo[0] == lo[0] &&
           runs->hi[0] == hi[0] && runs->lo[1] == lo[1] && runs->hi[1] == hi[1] &&
           runs->lo[2] == lo[2] && runs->hi[2] == hi[2];
}

/* The distinct buckets of the cells lo .. hi (at most PLOOK_MAX_CELLS), ascending (so the runs
 * are read in memory order), as runs of consecutive buckets, into `runs`. */
static void find_runs(const PlookGrid *grid, const int64_t lo[3], const int64_t hi[3],
                      PlookRuns *runs)
{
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
    runs->count = 0;
    for (int i = 0; i < n;) {
        /* buckets[i] .. buckets[j - 1]: one run of consecutive (or repeated) buckets. */
        int j = i + 1;
        while (j < n && buckets[j] - buckets[j - 1] <= 1u) {
            j++;
        }
        runs->first[runs->count] = buckets[i];
        runs->last[runs->count] = buckets[j - 1];
        runs->count++;
        i = j;
    }
    memcpy(runs->lo, lo, sizeof(runs->lo));
    memcpy(runs->hi, hi, sizeof(runs->hi));
    runs->bucket_count = grid->bucket_count;
}

/* The grid's answer: every bucket of the cells the query's ball touches, visited once each in
 * ascending bucket order, and within each bucket its slots in order (ascending global index),
 * through the exact test. Runs of consecutive buckets are consecutive slots, read as one. */
static int search_grid(const PhotonLookup *lookup, const float query[3], float radius,
                       PlookScratch *scratch)
{
    const PlookGrid *grid = &lookup->grid;
    int64_t lo[3];
    int64_t hi[3];
    double inverse_cell = 1.0 / (double)grid->cell;
    for (int k = 0; k < 3; k++) {
        query_coords(grid, inverse_cell, query[k] - radius, query[k] + radius, k, &lo[k],
                     &hi[k]);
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
    FloatTest test = {{query[0], query[1], query[2]},
                      r2f * (1.0f - PLOOK_FLOAT_MARGIN),
                      r2f * (1.0f + PLOOK_FLOAT_MARGIN),
                      r2};
    if (!prefilter) {
        /* Every candidate to the exact test. */
        test.inside = -INFINITY;
        test.outside = INFINITY;
    }
    PlookRuns *runs = &scratch->runs;
    if (!same_range(runs, grid, lo, hi)) {
        find_runs(grid, lo, hi, runs);
    }
    for (int r = 0; r < runs->count; r++) {
        int first = grid->start[runs->first[r]];
        int end = grid->start[runs->last[r] + 1];
        if (!reserve_result(scratch, (int64_t)total + (end - first))) {
            return -1;
        }
        total = test_run(lookup, &test, first, end, scratch->result, total);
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
    switch (lookup->kind) {
    case PLOOK_GRID: {
        int found = search_grid(lookup, query, radius, scratch);
        *slots = scratch->result;
        return found;
    }
    case PLOOK_FLANN:
        /* One group over every slot: its answer is ascending in slot. */
        return kdtree_within(lookup->tree, 0, query, radius, scratch->kd, slots);
    case PLOOK_KIND_COUNT:
        break;
    }
    ASSERT(false);
    return 0;
}

/* The grid's k-th nearest: the points within `cap` (the grid's radius query) hold the k nearest
 * whenever the k-th is nearer than `cap`, so their k-th smallest exact distance is the answer;
 * with fewer than k of them the k-th nearest lies at `cap` or beyond. */
static bool kth_distance_grid(const PhotonLookup *lookup, const float query[3], int k,
                              float cap, PlookScratch *scratch, double *distance)
{
    int found = search_grid(lookup, query, cap, scratch);
    if (found < 0 || !array_grow((void **)&scratch->distances, &scratch->distance_capacity, found,
                                 sizeof(double))) {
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

bool plook_kth_distance(const PhotonLookup *lookup, const float query[3], int k, float cap,
                        PlookScratch *scratch, double *distance)
{
    ASSERT(k >= 1);
    *distance = INFINITY;
    if (lookup->count < k || !(cap > 0.0f)) {
        return true;
    }
    bool ok = lookup->kind == PLOOK_GRID
                  ? kth_distance_grid(lookup, query, k, cap, scratch, distance)
                  : kdtree_kth_distance(lookup->tree, 0, query, k, cap, scratch->kd, distance);
    if (ok && !(*distance < (double)cap)) {
        *distance = INFINITY;
    }
    return ok;
}

size_t plook_bytes_per_point(PlookKind kind, size_t payload_bytes)
{
    /* The caller's (or plook_fill's) copy and its payload, the slot-ordered copy of both, a
     * point's bucket while it is sorted and (at most one) bucket start; with the flann kind,
     * the points' copy the trees index and the trees. */
    size_t own = 3 * sizeof(float) + payload_bytes;
    size_t grid = own + slot_stride(payload_bytes) + 2 * sizeof(int);
    return kind == PLOOK_FLANN ? grid + 3 * sizeof(float) + KDTREE_BYTES_PER_POINT : grid;
}

size_t plook_bytes(const PhotonLookup *lookup)
{
    return (size_t)lookup->count * plook_bytes_per_point(lookup->kind, lookup->payload_bytes);
}

const void *plook_payload(const PhotonLookup *lookup, int slot)
{
    return lookup->grid.slots + lookup->grid.stride * (size_t)slot + 3 * sizeof(float);
}
