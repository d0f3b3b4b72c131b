#include "hit_grid_flann.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "arena.h"
#include "diag.h"
#include "kdtree.h"
#include "parallel.h"

/* frexpf's exponents of the positive finite floats: -148 (the smallest subnormal) to 128. */
#define HGRID_CLASS_LOW (-148)
#define HGRID_CLASSES (128 - HGRID_CLASS_LOW + 1)
/* A class with at most 1 / HGRID_MERGE_SHARE of the balls of the group of the classes above it
 * (larger radii) joins that group: its own trees would cost a FLANN call per query for few
 * candidates, while in the group its centres add about that share to the group's candidates
 * (a candidate is a centre within the group's radius, whatever its own). */
#define HGRID_MERGE_SHARE 8
/* Candidates sorted by insertion up to this many (a photon's usual few), by qsort beyond. */
#define HGRID_INSERTION_SORT 32

/* The flann kind's candidates: the balls, then their listings in the same order. */
struct HgridScratch {
    KdScratch *kd;
    int *ball;
    int ball_capacity;
    HgridItem *item;
    int item_capacity;
};

HgridScratch *hgrid_scratch_create(Diag *diag)
{
    HgridScratch *scratch = calloc(1, sizeof(*scratch));
    KdScratch *kd = scratch ? kdtree_scratch_create(diag) : NULL;
    if (!kd) {
        free(scratch);
        if (!scratch) {
            diag_runtime(diag, NULL, "out of memory (hit point grid scratch)");
        }
        return NULL;
    }
    scratch->kd = kd;
    return scratch;
}

void hgrid_scratch_destroy(HgridScratch *scratch)
{
    if (!scratch) {
        return;
    }
    kdtree_scratch_destroy(scratch->kd);
    free(scratch->ball);
    free(scratch->item);
    free(scratch);
}

/* The class of a positive finite radius: its index in [0, HGRID_CLASSES). */
static int radius_class(float radius)
{
    int e;
    frexpf(radius, &e);
    return e - HGRID_CLASS_LOW;
}

void hgrid_trees_clear(HgridTrees *trees)
{
    if (trees->tree) {
        kdtree_clear(trees->tree);
    }
    trees->listed = 0;
    trees->group_count = 0;
    trees->item_count = 0;
}

void hgrid_trees_free(HgridTrees *trees)
{
    kdtree_destroy(trees->tree);
    free(trees->centres);
    free(trees->ball);
    free(trees->group_radius);
    free(trees->item);
    memset(trees, 0, sizeof(*trees));
}

static bool reserve_trees(HgridTrees *trees, int n, int groups, int count)
{
    return array_grow((void **)&trees->centres, &trees->centre_capacity, n,
                      3 * sizeof(float)) &&
           array_grow((void **)&trees->ball, &trees->ball_capacity, n, sizeof(int)) &&
           array_grow((void **)&trees->group_radius, &trees->group_capacity, groups,
                      sizeof(float)) &&
           array_grow((void **)&trees->item, &trees->item_capacity, count, sizeof(HgridItem));
}

bool hgrid_trees_build(HgridTrees *trees, ParPool *pool, const float *centres,
                       const float *radii, int count, const int *listed, int n, Diag *diag)
{
    hgrid_trees_clear(trees);
    if (!trees->tree) {
        trees->tree = kdtree_create(diag);
        if (!trees->tree) {
            return false;
        }
    }
    /* The classes' sizes, then the groups: from the largest radii down, a class starts a group
     * unless it is small beside the group above (HGRID_MERGE_SHARE). */
    int size[HGRID_CLASSES] = {0};
    for (int j = 0; j < n; j++) {
        size[radius_class(radii[listed[j]])]++;
    }
    int group_of[HGRID_CLASSES];
    int in_group[HGRID_CLASSES + 1];   /* balls per group */
    int groups = 0;
    for (int c = HGRID_CLASSES - 1; c >= 0; c--) {
        if (size[c] == 0) {
            continue;
        }
        if (groups == 0 || (int64_t)size[c] * HGRID_MERGE_SHARE > in_group[groups - 1]) {
            in_group[groups++] = 0;
        }
        group_of[c] = groups - 1;
        in_group[groups - 1] += size[c];
    }
    /* A counting sort by group, stable in ball index: group g's balls are the positions
     * [first[g], first[g + 1]), at[g] the next free one. */
    int first[HGRID_CLASSES + 1];
    int at[HGRID_CLASSES];
    first[0] = 0;
    for (int g = 0; g < groups; g++) {
        at[g] = first[g];
        first[g + 1] = first[g] + in_group[g];
    }
    if (!reserve_trees(trees, n, groups, count)) {
        hgrid_trees_clear(trees);
        return diag_runtime(diag, NULL, "out of memory (hit point trees over %d points)", n);
    }
    for (int g = 0; g < groups; g++) {
        trees->group_radius[g] = 0.0f;
    }
    for (int j = 0; j < n; j++) {
        int i = listed[j];
        const float *c = centres + 3 * (size_t)i;
        int g = group_of[radius_class(radii[i])];
        int slot = at[g]++;
        memcpy(trees->centres + 3 * (size_t)slot, c, 3 * sizeof(float));
        trees->ball[slot] = i;
        trees->group_radius[g] = fmaxf(trees->group_radius[g], radii[i]);
        trees->item[i] = (HgridItem){{c[0], c[1], c[2]}, radii[i]};
    }
    if (!kdtree_build(trees->tree, pool, trees->centres, first, groups, diag)) {
        hgrid_trees_clear(trees);
        return false;
    }
    trees->listed = n;
    trees->group_count = groups;
    trees->item_count = count;
    return true;
}

void hgrid_trees_shrink(HgridTrees *trees, const float *radii)
{
    for (int slot = 0; slot < trees->listed; slot++) {
        int i = trees->ball[slot];
        trees->item[i].radius = radii[i];
    }
}

static int compare_ints(const void *a, const void *b)
{
    int x = *(const int *)a;
    int y = *(const int *)b;
    return (x > y) - (x < y);
}

static void sort_balls(int *ball, int n)
{
    if (n > HGRID_INSERTION_SORT) {
        qsort(ball, (size_t)n, sizeof(int), compare_ints);
        return;
    }
    for (int i = 1; i < n; i++) {
        int v = ball[i];
        int j = i;
        for (; j > 0 && ball[j - 1] > v; j--) {
            ball[j] = ball[j - 1];
        }
        ball[j] = v;
    }
}

bool hgrid_trees_candidates(const HgridTrees *trees, const float q[3], HgridScratch *scratch,
                            HgridCandidates *out)
{
    out->cell = scratch->item;
    out->cell_ball = scratch->ball;
    out->cell_tag = NULL;
    out->cell_count = 0;
    int total = 0;
    int runs = 0;   /* groups that answered: one run is ascending already */
    for (int g = 0; g < trees->group_count; g++) {
        const int *slots;
        int found = kdtree_within(trees->tree, g, q, trees->group_radius[g], scratch->kd,
                                  &slots);
        if (found < 0 || !array_grow((void **)&scratch->ball, &scratch->ball_capacity,
                                     (int64_t)total + found, sizeof(int))) {
            return false;
        }
        for (int k = 0; k < found; k++) {
            scratch->ball[total + k] = trees->ball[slots[k]];
        }
        total += found;
        runs += found > 0;
    }
    if (runs > 1) {
        sort_balls(scratch->ball, total);
    }
    if (!array_grow((void **)&scratch->item, &scratch->item_capacity, total,
                    sizeof(HgridItem))) {
        return false;
    }
    for (int k = 0; k < total; k++) {
        scratch->item[k] = trees->item[scratch->ball[k]];
    }
    out->cell = scratch->item;
    out->cell_ball = scratch->ball;
    out->cell_count = total;
    return true;
}

size_t hgrid_trees_bytes(const HgridTrees *trees)
{
    if (trees->group_count == 0) {
        return 0;
    }
    return kdtree_bytes(trees->tree) +
           (3 * sizeof(float) + sizeof(int)) * (size_t)trees->listed +
           sizeof(float) * (size_t)trees->group_count +
           sizeof(HgridItem) * (size_t)trees->item_count;
}
