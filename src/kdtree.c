#include "kdtree.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <flann/flann.h>

#include "arena.h"
#include "diag.h"
#include "order_stat.h"
#include "parallel.h"

/* FLANN is asked for points within radius * (1 + KDTREE_SLACK); the exact test follows. Its
 * float squared distances are within a relative 4e-7 of the exact ones (a rounded difference,
 * squared and summed) while both stay normal floats, far inside the slack. */
#define KDTREE_SLACK 1e-4f
/* The least max_nn a radius query asks for (see KdScratch). */
#define KDTREE_MIN_ASK 16
/* Answers of up to this many are sorted by insertion, longer ones by radix. */
#define KDTREE_INSERTION_SORT 32

/* One consecutive slice [first, first + count) of a group's points, with its own tree. */
typedef struct KdPart {
    flann_index_t flann;   /* NULL until built (or when the build failed) */
    int first;
    int count;
    bool failed;           /* set by the building worker only */
} KdPart;

/* Where group g starts: its points are [groups[g].point, groups[g + 1].point), its parts
 * [groups[g].part, groups[g + 1].part). */
typedef struct KdGroup {
    int point;
    int part;
} KdGroup;

struct KdTree {
    struct FLANNParameters params;
    const float *points;   /* borrowed from the caller of kdtree_build */
    int count;
    KdPart *parts;
    int part_count;
    int part_capacity;
    KdGroup *groups;       /* group_count + 1 */
    int group_count;
    int group_capacity;
};

/* FLANN's C API allocates, fills and copies max_nn entries per call whatever it finds, so a
 * radius query asks for `ask` entries, about twice the last answer (at least KDTREE_MIN_ASK),
 * not for all that `raw` holds: one large answer does not slow the queries after it. */
struct KdScratch {
    int *raw;              /* FLANN's answer for one part (part-local indices) */
    float *dists;          /* its squared distances */
    int raw_capacity;      /* entries in raw and dists */
    int ask;               /* max_nn of the next radius query, <= raw_capacity */
    int *result;           /* the merged answer: indices into the points, ascending */
    int result_capacity;
    int *sorting;          /* the radix sort's other buffer */
    int sorting_capacity;
    double *values;        /* kdtree_kth_distance: squared distances */
    int value_capacity;
};

static struct FLANNParameters tree_params(void)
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

KdTree *kdtree_create(Diag *diag)
{
    KdTree *tree = calloc(1, sizeof(*tree));
    if (!tree) {
        diag_runtime(diag, NULL, "out of memory (kd-tree)");
        return NULL;
    }
    tree->params = tree_params();
    return tree;
}

void kdtree_clear(KdTree *tree)
{
    for (int p = 0; p < tree->part_count; p++) {
        if (tree->parts[p].flann) {
            struct FLANNParameters params = tree->params;
            flann_free_index_float(tree->parts[p].flann, &params);
        }
    }
    tree->part_count = 0;
    tree->group_count = 0;
    tree->count = 0;
    tree->points = NULL;
}

void kdtree_destroy(KdTree *tree)
{
    if (!tree) {
        return;
    }
    kdtree_clear(tree);
    free(tree->parts);
    free(tree->groups);
    free(tree);
}

static void build_parts(void *ctx, int begin, int end, int worker)
{
    (void)worker;
    KdTree *tree = ctx;
    for (int p = begin; p < end; p++) {
        KdPart *part = &tree->parts[p];
        struct FLANNParameters params = tree->params;
        float speedup = 0.0f;
        /* FLANN's parameter is not const; it copies the points and writes nothing there. */
        float *points = (float *)tree->points + 3 * (size_t)part->first;
        part->flann = flann_build_index_float(points, part->count, 3, &speedup, &params);
        part->failed = part->flann == NULL;
    }
}

/* Group g's part count: its share of the pool's threads by points, at least one (none when
 * empty), at most one per point. */
static int group_parts(int n, int count, int threads)
{
    if (n == 0) {
        return 0;
    }
    int parts = (int)llround((double)threads * (double)n / (double)count);
    parts = parts < 1 ? 1 : parts;
    return parts < n ? parts : n;
}

bool kdtree_build(KdTree *tree, ParPool *pool, const float *points, const int *first,
                  int group_count, Diag *diag)
{
    kdtree_clear(tree);
    ASSERT(group_count >= 0 && (group_count == 0 || first[0] == 0));
    int count = group_count > 0 ? first[group_count] : 0;
    int threads = pool ? par_thread_count(pool) : 1;
    int64_t parts = 0;
    for (int g = 0; g < group_count; g++) {
        ASSERT(first[g + 1] >= first[g]);
        parts += group_parts(first[g + 1] - first[g], count, threads);
    }
    if (!array_grow((void **)&tree->groups, &tree->group_capacity, (int64_t)group_count + 1,
                    sizeof(KdGroup)) ||
        !array_grow((void **)&tree->parts, &tree->part_capacity, parts, sizeof(KdPart))) {
        return diag_runtime(diag, NULL, "out of memory (kd-tree parts)");
    }
    /* Consecutive slices of (nearly) equal size: part j of a group of n points in J parts
     * holds [n j / J, n (j + 1) / J) of it. Answers are merged in part order, which is index
     * order. */
    int p = 0;
    for (int g = 0; g < group_count; g++) {
        int n = first[g + 1] - first[g];
        int own = group_parts(n, count, threads);
        tree->groups[g] = (KdGroup){first[g], p};
        for (int j = 0; j < own; j++) {
            int lo = first[g] + (int)((int64_t)n * j / own);
            int hi = first[g] + (int)((int64_t)n * (j + 1) / own);
            tree->parts[p++] = (KdPart){NULL, lo, hi - lo, false};
        }
    }
    tree->groups[group_count] = (KdGroup){count, p};
    tree->part_count = p;
    tree->points = points;
    /* FLANN's C API catches only std::runtime_error: a std::bad_alloc while building would
     * escape into C and abort the process. So the trees' memory is asked for first, as one
     * block that is released at once; when that fails, the build is an error instead. */
    void *probe = malloc((size_t)count * KDTREE_BYTES_PER_POINT + 1);
    if (!probe) {
        kdtree_clear(tree);
        return diag_runtime(diag, NULL, "out of memory (kd-trees over %d points)", count);
    }
    free(probe);
    if (pool) {
        par_for(pool, p, 1, build_parts, tree);
    } else {
        build_parts(tree, 0, p, 0);
    }
    for (int j = 0; j < p; j++) {
        if (tree->parts[j].failed) {
            int part_count = tree->parts[j].count;
            kdtree_clear(tree);
            return diag_runtime(diag, NULL, "FLANN could not build a kd-tree over %d points",
                                part_count);
        }
    }
    tree->group_count = group_count;
    tree->count = count;
    return true;
}

int kdtree_count(const KdTree *tree)
{
    return tree->count;
}

KdScratch *kdtree_scratch_create(Diag *diag)
{
    KdScratch *scratch = calloc(1, sizeof(*scratch));
    if (!scratch) {
        diag_runtime(diag, NULL, "out of memory (kd-tree scratch)");
    }
    return scratch;
}

void kdtree_scratch_destroy(KdScratch *scratch)
{
    if (!scratch) {
        return;
    }
    free(scratch->raw);
    free(scratch->dists);
    free(scratch->result);
    free(scratch->sorting);
    free(scratch->values);
    free(scratch);
}

static bool grow_raw(KdScratch *s, int capacity)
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

/* Sorts v[0 .. n), indices in [0, count), ascending: by insertion when short, else by an LSD
 * radix sort, a byte a pass (as many passes as count - 1 has bytes), through tmp[0 .. n). */
static void sort_indices(int *v, int n, int count, int *tmp)
{
    if (n <= KDTREE_INSERTION_SORT) {
        for (int i = 1; i < n; i++) {
            int x = v[i];
            int j = i;
            for (; j > 0 && v[j - 1] > x; j--) {
                v[j] = v[j - 1];
            }
            v[j] = x;
        }
        return;
    }
    int *src = v;
    int *dst = tmp;
    for (int shift = 0; shift < 32 && ((unsigned)(count - 1) >> shift) > 0; shift += 8) {
        int at[257] = {0};
        for (int i = 0; i < n; i++) {
            at[(((unsigned)src[i] >> shift) & 255u) + 1]++;
        }
        for (int d = 0; d < 256; d++) {
            at[d + 1] += at[d];
        }
        for (int i = 0; i < n; i++) {
            dst[at[((unsigned)src[i] >> shift) & 255u]++] = src[i];
        }
        int *t = src;
        src = dst;
        dst = t;
    }
    if (src != v) {
        memcpy(v, src, sizeof(int) * (size_t)n);
    }
}

/* Appends the part's points strictly within `radius` of `query`, ascending, to
 * scratch->result[total ...]; returns how many, or -1 when out of memory. */
static int search_part(const KdTree *tree, const KdPart *part, const float query[3],
                       float radius, KdScratch *scratch, int total)
{
    if (scratch->ask == 0) {
        if (scratch->raw_capacity < KDTREE_MIN_ASK && !grow_raw(scratch, KDTREE_MIN_ASK)) {
            return -1;
        }
        scratch->ask = KDTREE_MIN_ASK;
    }
    /* FLANN compares float squared distances with radius^2: widen it by the slack, and keep the
     * square a normal float, so a tiny radius whose square would underflow still finds the
     * points at the query (the exact test below decides). */
    float wide = radius * (1.0f + KDTREE_SLACK);
    float wide2 = wide * wide;
    if (!(wide2 >= FLT_MIN)) {
        wide2 = FLT_MIN;
    }
    float q[3] = {query[0], query[1], query[2]};
    struct FLANNParameters params = tree->params;
    int found;
    for (;;) {
        found = flann_radius_search_float(part->flann, q, scratch->raw, scratch->dists,
                                          scratch->ask, wide2, &params);
        if (found < scratch->ask) {
            break;
        }
        /* A full answer may have dropped points: search again with twice the room. */
        if (scratch->ask > INT32_MAX / 2 ||
            (2 * scratch->ask > scratch->raw_capacity && !grow_raw(scratch, 2 * scratch->ask))) {
            return -1;
        }
        scratch->ask *= 2;
    }
    /* The next query asks for about twice this answer. */
    while (scratch->ask > KDTREE_MIN_ASK && scratch->ask / 4 > found) {
        scratch->ask /= 2;
    }
    if (!array_grow((void **)&scratch->result, &scratch->result_capacity, (int64_t)total + found,
                    sizeof(int))) {
        return -1;
    }
    int *out = scratch->result + total;
    double r2 = (double)radius * (double)radius;
    int kept = 0;
    for (int i = 0; i < found; i++) {
        int index = part->first + scratch->raw[i];
        if (kdtree_distance2(tree->points + 3 * (size_t)index, query) < r2) {
            out[kept++] = index;
        }
    }
    if (kept > KDTREE_INSERTION_SORT &&
        !array_grow((void **)&scratch->sorting, &scratch->sorting_capacity, kept, sizeof(int))) {
        return -1;
    }
    sort_indices(out, kept, tree->count, scratch->sorting);
    return kept;
}

int kdtree_within(const KdTree *tree, int group, const float query[3], float radius,
                  KdScratch *scratch, const int **indices)
{
    *indices = scratch->result;
    if (group >= tree->group_count || !(radius > 0.0f)) {
        return 0;
    }
    /* Parts are consecutive slices searched in order, each part's answer ascending: the whole
     * answer is ascending. */
    int total = 0;
    for (int p = tree->groups[group].part; p < tree->groups[group + 1].part; p++) {
        int kept = search_part(tree, &tree->parts[p], query, radius, scratch, total);
        if (kept < 0) {
            return -1;
        }
        total += kept;
    }
    *indices = scratch->result;
    return total;
}

/* The exact k-th nearest in two steps. Any k points bound it: the k-th smallest of the float
 * squared distances FLANN reports for every part's k nearest, f, has at least k points at
 * float distance <= f, hence at exact squared distance <= f (1 + 4e-7), so the exact k-th
 * distance D is below sqrt(f) (1 + KDTREE_SLACK), or below 2^-63 where f is not a normal float
 * (this holds even if FLANN's float pruning missed a neighbour). The exact radius query within
 * that bound (or within `cap`, when smaller) then holds every point at distance <= D when
 * D < cap, and its k-th smallest exact distance is D; fewer than k found means D >= cap. */
bool kdtree_kth_distance(const KdTree *tree, int group, const float query[3], int k, float cap,
                         KdScratch *scratch, double *distance)
{
    ASSERT(k >= 1);
    *distance = INFINITY;
    if (group >= tree->group_count ||
        tree->groups[group + 1].point - tree->groups[group].point < k || !(cap > 0.0f)) {
        return true;
    }
    int first = tree->groups[group].part;
    int parts = tree->groups[group + 1].part - first;
    if ((k > scratch->raw_capacity && !grow_raw(scratch, k)) ||
        !array_grow((void **)&scratch->values, &scratch->value_capacity, (int64_t)k * parts,
                    sizeof(double))) {
        return false;
    }
    float q[3] = {query[0], query[1], query[2]};
    int total = 0;
    for (int p = first; p < first + parts; p++) {
        const KdPart *part = &tree->parts[p];
        int nn = part->count < k ? part->count : k;
        struct FLANNParameters params = tree->params;
        if (flann_find_nearest_neighbors_index_float(part->flann, q, 1, scratch->raw,
                                                     scratch->dists, nn, &params) != 0) {
            return false;
        }
        for (int i = 0; i < nn; i++) {
            scratch->values[total++] = (double)scratch->dists[i];
        }
    }
    double f = order_stat_kth(scratch->values, (size_t)total, (size_t)k);
    float bound = (float)(sqrt(f) * (1.0 + (double)KDTREE_SLACK));
    bound = fmaxf(bound, 0x1p-63f);
    bound = fminf(bound, cap);
    const int *indices;
    int found = kdtree_within(tree, group, query, bound, scratch, &indices);
    if (found < 0) {
        return false;
    }
    if (found < k) {
        return true;
    }
    if (!array_grow((void **)&scratch->values, &scratch->value_capacity, found,
                    sizeof(double))) {
        return false;
    }
    for (int i = 0; i < found; i++) {
        scratch->values[i] = kdtree_distance2(tree->points + 3 * (size_t)indices[i], query);
    }
    /* The square root is monotonic: taken of the k-th alone. */
    double d = sqrt(order_stat_kth(scratch->values, (size_t)found, (size_t)k));
    if (d < (double)cap) {
        *distance = d;
    }
    return true;
}

size_t kdtree_bytes(const KdTree *tree)
{
    return (size_t)tree->count * KDTREE_BYTES_PER_POINT;
}
