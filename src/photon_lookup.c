#include "photon_lookup.h"

#include <float.h>
#include <stdlib.h>
#include <string.h>

#include <flann/flann.h>

#include "diag.h"
#include "parallel.h"

/* FLANN is asked for points within radius * (1 + PLOOK_SLACK); the exact test follows. */
#define PLOOK_SLACK 1e-4f
#define PLOOK_FIRST_CAPACITY 256
/* What FLANN's single kd-tree allocates per point, with a margin of about two: its pointer per
 * point (8 bytes), the reordered copy of the point (12), the index permutation (4) and the nodes
 * (about 8 at leaves of 20). See plook_build. */
#define PLOOK_FLANN_BYTES_PER_POINT 32

/* One consecutive slice [first, first + count) of the points, with its own tree. */
typedef struct PlookPart {
    flann_index_t flann;   /* NULL when the slice is empty (or its build failed) */
    int first;
    int count;
    bool failed;           /* set by the building worker only */
} PlookPart;

struct PhotonLookup {
    struct FLANNParameters params;
    float *points;          /* 3 floats per point, in global index order */
    int capacity;           /* points the buffer holds */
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
};

static struct FLANNParameters lookup_params(void)
{
    struct FLANNParameters p = DEFAULT_FLANN_PARAMETERS;
    p.algorithm = FLANN_INDEX_KDTREE_SINGLE;   /* exact, for low dimensions */
    p.leaf_max_size = 20;                      /* REFERENCE.md §C: faster builds and queries */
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
    free(lookup);
}

float *plook_fill(PhotonLookup *lookup, int count, Diag *diag)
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

bool plook_build(PhotonLookup *lookup, ParPool *pool, Diag *diag)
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
    return true;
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

static int compare_ints(const void *a, const void *b)
{
    int x = *(const int *)a;
    int y = *(const int *)b;
    return (x > y) - (x < y);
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
        const float *pt = lookup->points + 3 * (size_t)global;
        double dx = (double)pt[0] - (double)query[0];
        double dy = (double)pt[1] - (double)query[1];
        double dz = (double)pt[2] - (double)query[2];
        if (dx * dx + dy * dy + dz * dz < r2) {
            out[kept++] = global;
        }
    }
    if (kept > 1) {
        qsort(out, (size_t)kept, sizeof(int), compare_ints);
    }
    return kept;
}

int plook_within(const PhotonLookup *lookup, const float query[3], float radius,
                 PlookScratch *scratch, const int **indices)
{
    *indices = scratch->result;
    if (lookup->count == 0 || !(radius > 0.0f)) {
        return 0;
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
    *indices = scratch->result;
    return total;
}

size_t plook_bytes_per_point(void)
{
    /* The lookup's copy; FLANN's (reordered) copy, its index permutation and tree nodes (~1 per
     * 10 points). */
    return 3 * sizeof(float) + 3 * sizeof(float) + sizeof(int) + 8;
}

size_t plook_bytes(const PhotonLookup *lookup)
{
    return (size_t)lookup->count * plook_bytes_per_point();
}
