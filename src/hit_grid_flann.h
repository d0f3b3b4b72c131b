/* hit_grid_flann: the hit grid's flann kind (hit_grid.h), private to the hit_grid module.
 *
 * HgridTrees indexes the balls hit_grid.c lists (included, not wide) by radius class: class e
 * holds the radii in [2^(e-1), 2^e) (frexpf's exponent). From the largest radii down, a class
 * starts a group, or joins the group above when it holds at most 1 / HGRID_MERGE_SHARE of that
 * group's balls; each group is one group of a KdTree over the balls' centres, stored group by
 * group and, within a group, in ascending ball index. A query asks every group for the centres
 * strictly within the largest radius the group had at the build, maps them to balls and sorts
 * them: ascending ball index, each ball once. Every ball that holds the query is among them:
 * |q - c| < r <= the group's radius, in kdtree_distance2's arithmetic, which is the caller's
 * exact test.
 *
 * Ownership: an HgridTrees is embedded in the HitGrid (zeroed to start; hgrid_trees_free frees
 * what it holds) and owns its copies and trees; the build reads the caller's arrays during the
 * call only. Candidates are borrowed from the HgridScratch until its next query. Threads as for
 * the HitGrid: queries concurrently, each with its own scratch, between builds.
 */
#ifndef SRC_HIT_GRID_FLANN_H
#define SRC_HIT_GRID_FLANN_H

#include "common.h"
#include "hit_grid.h"

struct Diag;
struct KdTree;
struct ParPool;

typedef struct HgridTrees {
    struct KdTree *tree;   /* created at the first build */
    float *centres;        /* 3 per listed ball, group by group */
    int *ball;             /* the ball index of each */
    int listed;            /* balls in the trees */
    int centre_capacity;   /* in balls */
    int ball_capacity;
    float *group_radius;   /* per group: its largest radius at the build */
    int group_count;
    int group_capacity;
    HgridItem *item;       /* per ball index: centre and current radius (listed balls only) */
    int item_count;
    int item_capacity;
} HgridTrees;

/* Indexes the balls listed[0 .. n) (ascending ball indices, each included and not wide) of the
 * `count` balls of centres and radii (hgrid_build's arrays), on the threads of `pool` (NULL:
 * here). False (Diag runtime error) when out of memory or FLANN fails; the trees are then
 * empty. */
bool hgrid_trees_build(HgridTrees *trees, struct ParPool *pool, const float *centres,
                       const float *radii, int count, const int *listed, int n,
                       struct Diag *diag);

/* Empties the trees (they keep their buffers for the next build). */
void hgrid_trees_clear(HgridTrees *trees);

/* Frees everything the trees hold; the struct is then zeroed. */
void hgrid_trees_free(HgridTrees *trees);

/* The listed balls take the shrunk radii[] (indexed by ball, as at the build). */
void hgrid_trees_shrink(HgridTrees *trees, const float *radii);

/* The candidates for `q` into out->cell, out->cell_ball (from `scratch`), cell_tag NULL (see
 * above); the rest of *out is left alone. False when the scratch cannot grow. */
bool hgrid_trees_candidates(const HgridTrees *trees, const float q[3], HgridScratch *scratch,
                            HgridCandidates *out);

/* Bytes the trees hold for the current build. */
size_t hgrid_trees_bytes(const HgridTrees *trees);

#endif
