#include "photon_lookup.h"

#include <stdlib.h>
#include <string.h>

#include <flann/flann.h>

#include "diag.h"

/* FLANN is asked for points within radius * (1 + PLOOK_SLACK); the exact test follows. */
#define PLOOK_SLACK 1e-4f
#define PLOOK_FIRST_CAPACITY 256

struct PointIndex {
    flann_index_t flann;
    struct FLANNParameters params;
    const float *points;   /* borrowed, for the exact distance test */
    int count;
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

PointIndex *plook_build(const float *points, int count, Diag *diag)
{
    PointIndex *index = calloc(1, sizeof(*index));
    if (!index) {
        diag_runtime(diag, NULL, "out of memory (point index)");
        return NULL;
    }
    index->params = lookup_params();
    index->count = count;
    if (count == 0) {
        return index;
    }
    index->points = points;
    float speedup = 0.0f;
    /* FLANN's C API takes a non-const pointer but only reads the points (it copies them). */
    index->flann = flann_build_index_float((float *)(uintptr_t)points, count, 3, &speedup,
                                           &index->params);
    if (!index->flann) {
        free(index);
        diag_runtime(diag, NULL, "FLANN could not build a kd-tree over %d points", count);
        return NULL;
    }
    return index;
}

void plook_destroy(PointIndex *index)
{
    if (!index) {
        return;
    }
    if (index->flann) {
        struct FLANNParameters p = index->params;
        flann_free_index_float(index->flann, &p);
    }
    free(index);
}

static bool grow(PlookScratch *s, int capacity)
{
    int *indices = realloc(s->indices, sizeof(int) * (size_t)capacity);
    if (!indices) {
        return false;
    }
    s->indices = indices;
    float *dists = realloc(s->dists, sizeof(float) * (size_t)capacity);
    if (!dists) {
        return false;
    }
    s->dists = dists;
    s->capacity = capacity;
    return true;
}

static int compare_ints(const void *a, const void *b)
{
    int x = *(const int *)a;
    int y = *(const int *)b;
    return (x > y) - (x < y);
}

int plook_within(const PointIndex *index, const float query[3], float radius,
                 PlookScratch *scratch)
{
    if (index->count == 0 || !(radius > 0.0f)) {
        return 0;
    }
    if (scratch->capacity == 0 && !grow(scratch, PLOOK_FIRST_CAPACITY)) {
        return -1;
    }
    float wide = radius * (1.0f + PLOOK_SLACK);
    float q[3] = {query[0], query[1], query[2]};
    struct FLANNParameters p = index->params;
    int found;
    for (;;) {
        found = flann_radius_search_float(index->flann, q, scratch->indices, scratch->dists,
                                          scratch->capacity, wide * wide, &p);
        if (found < scratch->capacity) {
            break;
        }
        /* A full buffer may have dropped points: search again with twice the room. */
        if (scratch->capacity > INT32_MAX / 2 || !grow(scratch, 2 * scratch->capacity)) {
            return -1;
        }
    }
    /* The exact test, in double: |point - query| < radius. */
    double r2 = (double)radius * (double)radius;
    int kept = 0;
    for (int i = 0; i < found; i++) {
        const float *pt = index->points + 3 * (size_t)scratch->indices[i];
        double dx = (double)pt[0] - (double)query[0];
        double dy = (double)pt[1] - (double)query[1];
        double dz = (double)pt[2] - (double)query[2];
        if (dx * dx + dy * dy + dz * dz < r2) {
            scratch->indices[kept++] = scratch->indices[i];
        }
    }
    qsort(scratch->indices, (size_t)kept, sizeof(int), compare_ints);
    return kept;
}

void plook_scratch_free(PlookScratch *scratch)
{
    free(scratch->indices);
    free(scratch->dists);
    memset(scratch, 0, sizeof(*scratch));
}

size_t plook_bytes(const PointIndex *index)
{
    /* FLANN's (reordered) point copy, its index permutation and tree nodes (~1 per 10 points). */
    return (size_t)index->count * (3 * sizeof(float) + sizeof(int) + 8);
}
