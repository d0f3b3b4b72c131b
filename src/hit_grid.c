#include "hit_grid.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "diag.h"
#include "hit_grid_flann.h"
#include "parallel.h"

/* The median radius is taken over at most this many balls, evenly strided (deterministic). */
#define HGRID_MEDIAN_SAMPLES 4096
/* The cell side in median radii. Larger cells list a ball fewer times (fewer, larger runs to
 * scan, sequentially); smaller ones scan fewer balls that miss. The cost is the cache misses of
 * a photon's first look, not the scan, so large cells win: the time falls steeply up to about 3
 * radii and is flat beyond (docs/measurements.md, hit grid cell size). */
#define HGRID_CELL_RADII 4.0f

/* Both kinds: the cell, origin and wide list. The grid kind: the buckets and their listings.
 * The flann kind: `trees`. */
struct HitGrid {
    PlookKind kind;          /* of the builds (hgrid_set_kind) */
    ParPool *pool;           /* borrowed: the flann kind's builds run on it */
    float origin[3];
    float cell;              /* 0: empty */
    uint32_t bucket_count;   /* a power of two */
    int *start;              /* bucket_count + 1: bucket b lists items[start[b] .. start[b+1]) */
    HgridItem *items;
    int *item_ball;
    uint64_t *item_tag;
    size_t start_capacity;
    size_t item_capacity;
    HgridItem *wide;         /* balls overlapping more than HGRID_MAX_CELLS cells */
    int *wide_ball;
    int wide_count;
    int wide_capacity;
    HgridTrees trees;
};

HitGrid *hgrid_create(Diag *diag)
{
    HitGrid *grid = calloc(1, sizeof(*grid));
    if (!grid) {
        diag_runtime(diag, NULL, "out of memory (hit point grid)");
    }
    return grid;
}

void hgrid_destroy(HitGrid *grid)
{
    if (!grid) {
        return;
    }
    free(grid->start);
    free(grid->items);
    free(grid->item_ball);
    free(grid->item_tag);
    free(grid->wide);
    free(grid->wide_ball);
    hgrid_trees_free(&grid->trees);
    free(grid);
}

/* A 64-bit hash of cell (ix, iy, iz): its low bits pick the bucket; the whole hash tags the
 * cell's listings. */
static uint64_t cell_hash(int64_t ix, int64_t iy, int64_t iz)
{
    uint64_t h = (uint64_t)ix * 0x9E3779B97F4A7C15u;
    h ^= (uint64_t)iy * 0xC2B2AE3D27D4EB4Fu;
    h ^= (uint64_t)iz * 0x165667B19E3779F9u;
    h ^= h >> 29;
    h *= 0xBF58476D1CE4E5B9u;
    h ^= h >> 32;
    return h;
}

static uint32_t bucket_of(const HitGrid *grid, uint64_t hash)
{
    return (uint32_t)hash & (grid->bucket_count - 1u);
}

/* The cell coordinate of x along one axis, clamped far outside the balls (where any cell is as
 * good as another: nothing is listed there). */
static int64_t coord_of(const HitGrid *grid, double x, int axis)
{
    double c = floor((x - (double)grid->origin[axis]) / (double)grid->cell);
    return (int64_t)fmax(fmin(c, 4e15), -4e15);
}

static bool ball_included(const float *centres, const float *radii, int i)
{
    const float *c = centres + 3 * (size_t)i;
    return radii[i] > 0.0f && isfinite(radii[i]) && isfinite(c[0]) && isfinite(c[1]) &&
           isfinite(c[2]);
}

/* The cell range of ball i's bounding box, and how many cells it holds (capped above
 * HGRID_MAX_CELLS, where the ball goes to the wide list, for either kind). */
static int64_t ball_cells(const HitGrid *grid, const float *centres, const float *radii, int i,
                          int64_t lo[3], int64_t hi[3])
{
    const float *c = centres + 3 * (size_t)i;
    int64_t cells = 1;
    for (int k = 0; k < 3; k++) {
        lo[k] = coord_of(grid, (double)c[k] - (double)radii[i], k);
        hi[k] = coord_of(grid, (double)c[k] + (double)radii[i], k);
        if (cells <= HGRID_MAX_CELLS) {
            cells *= hi[k] - lo[k] + 1;
        }
    }
    return cells;
}

/* Whether the build is cancelled (the pool's flag, parallel.h), looked at every
 * HGRID_CANCEL_STRIDE steps of its serial loops, which then stop: hgrid_build leaves no grid. */
#define HGRID_CANCEL_STRIDE 65536
static bool build_cancelled(const HitGrid *grid, size_t step)
{
    return step % HGRID_CANCEL_STRIDE == 0 && grid->pool && par_cancelled(grid->pool);
}

static int compare_floats(const void *a, const void *b)
{
    float x = *(const float *)a;
    float y = *(const float *)b;
    return (x > y) - (x < y);
}

/* The median radius over (a stride of) the included balls; the origin is their lowest centre.
 * False when no ball is included. */
static bool choose_cell(HitGrid *grid, const float *centres, const float *radii, int count)
{
    float sample[HGRID_MEDIAN_SAMPLES];
    int included = 0;
    float lo[3] = {FLT_MAX, FLT_MAX, FLT_MAX};
    for (int i = 0; i < count && !build_cancelled(grid, (size_t)i); i++) {
        if (ball_included(centres, radii, i)) {
            included++;
            for (int k = 0; k < 3; k++) {
                lo[k] = fminf(lo[k], centres[3 * (size_t)i + (size_t)k]);
            }
        }
    }
    if (included == 0) {
        return false;
    }
    int stride = (included + HGRID_MEDIAN_SAMPLES - 1) / HGRID_MEDIAN_SAMPLES;
    int n = 0;
    int seen = 0;
    for (int i = 0; i < count && n < HGRID_MEDIAN_SAMPLES; i++) {
        if (ball_included(centres, radii, i) && seen++ % stride == 0) {
            sample[n++] = radii[i];
        }
    }
    qsort(sample, (size_t)n, sizeof(float), compare_floats);
    memcpy(grid->origin, lo, sizeof(lo));
    grid->cell = HGRID_CELL_RADII * sample[n / 2];
    return true;
}

static int compare_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a;
    uint64_t y = *(const uint64_t *)b;
    return (x > y) - (x < y);
}

/* Sorts a ball's few hashes (insertion sort below 32, the common case). */
static void sort_hashes(uint64_t *h, int n)
{
    if (n > 32) {
        qsort(h, (size_t)n, sizeof(uint64_t), compare_u64);
        return;
    }
    for (int i = 1; i < n; i++) {
        uint64_t v = h[i];
        int j = i;
        for (; j > 0 && h[j - 1] > v; j--) {
            h[j] = h[j - 1];
        }
        h[j] = v;
    }
}

/* The hashes of the cells lo..hi of a ball's box into `out`, ascending and without repeats
 * (two cells with equal hashes are one listing, so no query finds the ball twice); returns how
 * many. */
static int ball_hashes(const int64_t lo[3], const int64_t hi[3], uint64_t *out)
{
    int n = 0;
    for (int64_t z = lo[2]; z <= hi[2]; z++) {
        for (int64_t y = lo[1]; y <= hi[1]; y++) {
            for (int64_t x = lo[0]; x <= hi[0]; x++) {
                out[n++] = cell_hash(x, y, z);
            }
        }
    }
    sort_hashes(out, n);
    int distinct = 0;
    for (int i = 0; i < n; i++) {
        if (distinct == 0 || out[distinct - 1] != out[i]) {
            out[distinct++] = out[i];
        }
    }
    return distinct;
}

static HgridItem item_of(const float *centres, const float *radii, int i)
{
    const float *c = centres + 3 * (size_t)i;
    HgridItem item = {{c[0], c[1], c[2]}, radii[i]};
    return item;
}

/* Ball i at the end of the wide list (reserved). */
static void add_wide(HitGrid *grid, const float *centres, const float *radii, int i)
{
    grid->wide[grid->wide_count] = item_of(centres, radii, i);
    grid->wide_ball[grid->wide_count++] = i;
}

static bool reserve_arrays(HitGrid *grid, size_t buckets, size_t items, int wide)
{
    if (buckets + 1 > grid->start_capacity) {
        free(grid->start);
        grid->start = malloc(sizeof(int) * (buckets + 1));
        grid->start_capacity = grid->start ? buckets + 1 : 0;
    }
    if (items + 1 > grid->item_capacity) {
        free(grid->items);
        free(grid->item_ball);
        free(grid->item_tag);
        grid->items = malloc(sizeof(HgridItem) * (items + 1));
        grid->item_ball = malloc(sizeof(int) * (items + 1));
        grid->item_tag = malloc(sizeof(uint64_t) * (items + 1));
        grid->item_capacity = grid->items && grid->item_ball && grid->item_tag ? items + 1 : 0;
    }
    if (wide + 1 > grid->wide_capacity) {
        free(grid->wide);
        free(grid->wide_ball);
        grid->wide = malloc(sizeof(HgridItem) * ((size_t)wide + 1));
        grid->wide_ball = malloc(sizeof(int) * ((size_t)wide + 1));
        grid->wide_capacity = grid->wide && grid->wide_ball ? wide + 1 : 0;
    }
    return grid->start && grid->item_capacity >= items + 1 && grid->wide_capacity >= wide + 1;
}

/* How many distinct hashes `keys` holds, by a temporary open-addressing set: so the grid can
 * have about two buckets per occupied cell. SIZE_MAX when out of memory. */
static size_t count_distinct(const HitGrid *grid, const uint64_t *keys, size_t n)
{
    size_t slots = 2;
    while (slots < 2 * n) {
        slots <<= 1;
    }
    uint64_t *set = calloc(slots, sizeof(uint64_t));   /* 0: empty (a hash of 0 stands as 1) */
    if (!set) {
        return SIZE_MAX;
    }
    size_t distinct = 0;
    for (size_t i = 0; i < n && !build_cancelled(grid, i); i++) {
        uint64_t key = keys[i] ? keys[i] : 1u;
        size_t at = (size_t)(key ^ (key >> 31)) & (slots - 1);
        while (set[at] != 0 && set[at] != key) {
            at = (at + 1) & (slots - 1);
        }
        if (set[at] == 0) {
            set[at] = key;
            distinct++;
        }
    }
    free(set);
    return distinct;
}

/* Every ball's listings: `keys` the cell hashes, ball by ball (ball i's from first[i] to
 * first[i + 1]; a wide or excluded ball has none), and the wide list. Returns the number of
 * listings, or SIZE_MAX when out of memory. */
static size_t list_balls(HitGrid *grid, const float *centres, const float *radii, int count,
                         uint64_t **keys, int **first)
{
    size_t bound = 0;
    int wide = 0;
    int64_t lo[3];
    int64_t hi[3];
    for (int i = 0; i < count && !build_cancelled(grid, (size_t)i); i++) {
        if (ball_included(centres, radii, i)) {
            int64_t cells = ball_cells(grid, centres, radii, i, lo, hi);
            if (cells > HGRID_MAX_CELLS) {
                wide++;
            } else {
                bound += (size_t)cells;
            }
        }
    }
    *keys = malloc(sizeof(uint64_t) * (bound + 1));
    *first = malloc(sizeof(int) * ((size_t)count + 1));
    if (!*keys || !*first || !reserve_arrays(grid, 0, 0, wide) || bound > INT32_MAX) {
        return SIZE_MAX;
    }
    size_t n = 0;
    for (int i = 0; i < count; i++) {
        (*first)[i] = (int)n;
        if (build_cancelled(grid, (size_t)i)) {
            break;   /* first[] is left incomplete: the build is dropped */
        }
        if (!ball_included(centres, radii, i)) {
            continue;
        }
        if (ball_cells(grid, centres, radii, i, lo, hi) > HGRID_MAX_CELLS) {
            add_wide(grid, centres, radii, i);
            continue;
        }
        n += (size_t)ball_hashes(lo, hi, *keys + n);
    }
    (*first)[count] = (int)n;
    return n;
}

/* The grid kind: the listings of the balls that are not wide, in their buckets. */
static bool build_buckets(HitGrid *grid, const float *centres, const float *radii, int count,
                          Diag *diag)
{
    uint64_t *keys = NULL;
    int *first = NULL;
    size_t listings = list_balls(grid, centres, radii, count, &keys, &first);
    size_t cells = listings == SIZE_MAX ? SIZE_MAX : count_distinct(grid, keys, listings);
    if (cells != SIZE_MAX && build_cancelled(grid, 0)) {
        free(keys);
        free(first);
        return true;   /* hgrid_build drops it */
    }
    uint32_t buckets = 1;
    while (cells != SIZE_MAX && buckets < 2 * cells && buckets < 0x40000000u) {
        buckets <<= 1;
    }
    if (cells == SIZE_MAX || !reserve_arrays(grid, buckets, listings, grid->wide_count)) {
        free(keys);
        free(first);
        return diag_runtime(diag, NULL, "out of memory (hit point grid over %d points)", count);
    }
    grid->bucket_count = buckets;
    /* Count per bucket, then scatter in ball order (each bucket's list ascending). */
    memset(grid->start, 0, sizeof(int) * ((size_t)buckets + 1));
    for (size_t j = 0; j < listings && !build_cancelled(grid, j); j++) {
        grid->start[bucket_of(grid, keys[j]) + 1]++;
    }
    for (uint32_t b = 0; b < buckets; b++) {
        grid->start[b + 1] += grid->start[b];
    }
    for (int i = 0; i < count && !build_cancelled(grid, (size_t)i); i++) {
        for (int j = first[i]; j < first[i + 1]; j++) {
            int at = grid->start[bucket_of(grid, keys[j])]++;
            grid->items[at] = item_of(centres, radii, i);
            grid->item_ball[at] = i;
            grid->item_tag[at] = keys[j];
        }
    }
    /* The cursors moved each start[b] to the end of bucket b: shift them back. */
    for (uint32_t b = buckets; b > 0; b--) {
        grid->start[b] = grid->start[b - 1];
    }
    grid->start[0] = 0;
    free(keys);
    free(first);
    return true;
}

/* The flann kind: the wide list, and the trees over the other included balls. */
static bool build_trees(HitGrid *grid, ParPool *pool, const float *centres, const float *radii,
                        int count, Diag *diag)
{
    int64_t lo[3];
    int64_t hi[3];
    int wide = 0;
    for (int i = 0; i < count; i++) {
        wide += ball_included(centres, radii, i) &&
                ball_cells(grid, centres, radii, i, lo, hi) > HGRID_MAX_CELLS;
    }
    int *listed = malloc(sizeof(int) * ((size_t)(count - wide) + 1));
    if (!listed || !reserve_arrays(grid, 0, 0, wide)) {
        free(listed);
        return diag_runtime(diag, NULL, "out of memory (hit point trees over %d points)", count);
    }
    int n = 0;
    for (int i = 0; i < count; i++) {
        if (!ball_included(centres, radii, i)) {
            continue;
        }
        if (ball_cells(grid, centres, radii, i, lo, hi) > HGRID_MAX_CELLS) {
            add_wide(grid, centres, radii, i);
        } else {
            listed[n++] = i;
        }
    }
    bool ok = hgrid_trees_build(&grid->trees, pool, centres, radii, count, listed, n, diag);
    free(listed);
    return ok;
}

/* No build: every query finds nothing (the buffers are kept). */
static void discard(HitGrid *grid)
{
    grid->cell = 0.0f;
    grid->wide_count = 0;
    grid->bucket_count = 0;
    hgrid_trees_clear(&grid->trees);
}

void hgrid_set_kind(HitGrid *grid, PlookKind kind, ParPool *pool)
{
    ASSERT(kind >= 0 && kind < PLOOK_KIND_COUNT);
    grid->kind = kind;
    grid->pool = pool;
    discard(grid);
}

bool hgrid_build(HitGrid *grid, const float *centres, const float *radii, int count, Diag *diag)
{
    discard(grid);
    if (!choose_cell(grid, centres, radii, count)) {
        return true;   /* no ball: every query finds nothing */
    }
    bool ok = false;
    switch (grid->kind) {
    case PLOOK_GRID:
        ok = build_buckets(grid, centres, radii, count, diag);
        break;
    case PLOOK_FLANN:
        ok = build_trees(grid, grid->pool, centres, radii, count, diag);
        break;
    case PLOOK_KIND_COUNT:
        ASSERT(false);
        break;
    }
    if (!ok || build_cancelled(grid, 0)) {
        discard(grid);
    }
    return ok;
}

void hgrid_shrink(HitGrid *grid, const float *radii)
{
    if (grid->cell <= 0.0f) {
        return;
    }
    for (int j = 0; j < grid->wide_count; j++) {
        grid->wide[j].radius = radii[grid->wide_ball[j]];
    }
    if (grid->kind == PLOOK_FLANN) {
        hgrid_trees_shrink(&grid->trees, radii);
        return;
    }
    size_t items = (size_t)grid->start[grid->bucket_count];
    for (size_t j = 0; j < items; j++) {
        grid->items[j].radius = radii[grid->item_ball[j]];
    }
}

bool hgrid_query(const HitGrid *grid, const float q[3], HgridScratch *scratch,
                 HgridCandidates *out)
{
    *out = (HgridCandidates){NULL, NULL, NULL, 0, 0, grid->wide, grid->wide_ball,
                             grid->wide_count};
    if (grid->cell <= 0.0f) {
        out->wide_count = 0;
        return true;
    }
    if (grid->kind == PLOOK_FLANN) {
        if (!hgrid_trees_candidates(&grid->trees, q, scratch, out)) {
            *out = (HgridCandidates){NULL, NULL, NULL, 0, 0, NULL, NULL, 0};
            return false;
        }
        return true;
    }
    uint64_t h = cell_hash(coord_of(grid, (double)q[0], 0), coord_of(grid, (double)q[1], 1),
                           coord_of(grid, (double)q[2], 2));
    uint32_t b = bucket_of(grid, h);
    out->tag = h;
    out->cell = grid->items + grid->start[b];
    out->cell_ball = grid->item_ball + grid->start[b];
    out->cell_tag = grid->item_tag + grid->start[b];
    out->cell_count = grid->start[b + 1] - grid->start[b];
    return true;
}

float hgrid_cell(const HitGrid *grid)
{
    return grid->cell;
}

size_t hgrid_bytes(const HitGrid *grid)
{
    if (grid->cell <= 0.0f) {
        return 0;
    }
    if (grid->kind == PLOOK_FLANN) {
        return (sizeof(HgridItem) + sizeof(int)) * (size_t)grid->wide_count +
               hgrid_trees_bytes(&grid->trees);
    }
    /* The listings, the wide list counted as listings. */
    return sizeof(int) * ((size_t)grid->bucket_count + 1) +
           (sizeof(HgridItem) + sizeof(int) + sizeof(uint64_t)) *
               ((size_t)grid->start[grid->bucket_count] + (size_t)grid->wide_count);
}
